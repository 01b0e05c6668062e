#!/usr/bin/env bash
# Installs the Debian/Ubuntu packages sdfmarch needs to build and run, if any are missing:
# shaderc/glslang static libraries (linked into the binary), the Vulkan loader, Mesa's lavapipe
# software driver (a Vulkan device on any machine) and the validation layer used by the tests.
set -euo pipefail

packages=(
  build-essential pkg-config
  libshaderc-dev glslang-dev glslang-tools spirv-tools
  libvulkan1 libvulkan-dev mesa-vulkan-drivers vulkan-tools vulkan-validationlayers
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  if ! command -v apt-get >/dev/null 2>&1; then
    echo "install-deps: missing packages (${missing[*]}) and no apt-get: install them by hand" >&2
    exit 1
  fi
  sudo=""
  if [ "$(id -u)" != 0 ]; then sudo="sudo"; fi
  echo "install-deps: installing ${missing[*]}" >&2
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

if ! command -v cargo >/dev/null 2>&1; then
  echo "install-deps: cargo not found: install a Rust toolchain (https://rustup.rs), Rust 1.85 or newer" >&2
  exit 1
fi
