#!/usr/bin/env bash
# Puts two more Vulkan drivers beside the system's Mesa lavapipe, without installing or upgrading
# any system package: SwiftShader (libvk_swiftshader.so from Debian's chromium-common) and a second
# Mesa lavapipe (mesa-vulkan-drivers from bookworm-backports). Each package is fetched with
# `apt-get download` and unpacked with `dpkg -x` into the drivers folder, and each driver gets an
# ICD manifest that names its library by absolute path (the packaged manifests name it without a
# path, which makes the loader silently load the *system* driver instead).
#
#   scripts/install-drivers.sh [DIR]      DIR defaults to $SDFMARCH_DRIVERS_DIR or ./.drivers
#
# Afterwards DIR holds one manifest per driver (DIR/<name>.json) and DIR/drivers.txt, one line per
# driver: `<name> <manifest> <package version>`. The tests and `sdfmarch compare` use them with
# VK_DRIVER_FILES=<manifest>. Running it again does nothing when both drivers are in place.
# Every download is bounded by a timeout; a driver that cannot be fetched is reported and the
# script exits 1 (CI requires SwiftShader), leaving what it could install.
set -euo pipefail
cd "$(dirname "$0")/.."

dir="${1:-${SDFMARCH_DRIVERS_DIR:-$PWD/.drivers}}"
mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
timeout_s="${SDFMARCH_DRIVERS_TIMEOUT:-300}"

say() { echo "install-drivers: $*" >&2; }

if ! command -v apt-get >/dev/null 2>&1 || ! command -v dpkg >/dev/null 2>&1; then
    say "needs apt-get and dpkg (Debian/Ubuntu); install SwiftShader and a second Mesa by hand and"
    say "write manifests with absolute library paths into $dir"
    exit 1
fi

# A private apt state, so the system's package lists and sources are never touched.
apt_root="$dir/.apt"
mkdir -p "$apt_root/lists/partial" "$apt_root/cache/archives/partial" "$apt_root/parts"
apt_opts=(
    -o "Dir::Etc::SourceParts=$apt_root/parts"
    -o "Dir::State::Lists=$apt_root/lists"
    -o "Dir::Cache=$apt_root/cache"
    -o "Acquire::Retries=2"
    -o "Acquire::http::Timeout=60"
    -o "APT::Sandbox::User=root"
)

# The distribution's code name, for the backports suite.
codename="$(. /etc/os-release 2>/dev/null && echo "${VERSION_CODENAME:-}")"
mirror="${SDFMARCH_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
security_mirror="${SDFMARCH_DEBIAN_SECURITY_MIRROR:-http://deb.debian.org/debian-security}"

# fetch NAME SOURCES_LINES PACKAGE: downloads the newest PACKAGE those sources offer into
# $dir/NAME/pkg and unpacks it into $dir/NAME/root; prints the version.
fetch() {
    local name="$1" sources="$2" package="$3"
    local work="$dir/$name"
    local list="$apt_root/$name.list"
    printf '%s\n' "$sources" >"$list"
    local opts=("${apt_opts[@]}" -o "Dir::Etc::SourceList=$list")
    timeout "$timeout_s" apt-get "${opts[@]}" -q update >"$apt_root/$name.update.log" 2>&1 || {
        say "$name: apt-get update failed (see $apt_root/$name.update.log)"
        return 1
    }
    local version
    version="$(apt-cache "${opts[@]}" policy "$package" 2>/dev/null |
        awk '/Version table:/ {t=1; next} t && /^ +(\*\*\* )?[0-9]/ {sub(/\*\*\* /, ""); print $1; exit}')"
    if [ -z "$version" ]; then
        say "$name: no $package in: $sources"
        return 1
    fi
    rm -rf "$work.tmp"
    mkdir -p "$work.tmp/pkg"
    (cd "$work.tmp/pkg" && timeout "$timeout_s" apt-get "${opts[@]}" -q download "$package=$version") \
        >"$apt_root/$name.download.log" 2>&1 || {
        say "$name: download of $package=$version failed (see $apt_root/$name.download.log)"
        rm -rf "$work.tmp"
        return 1
    }
    dpkg -x "$work.tmp"/pkg/*.deb "$work.tmp/root"
    rm -rf "$work"
    mv "$work.tmp" "$work"
    echo "$version"
}

# manifest NAME LIBRARY API_VERSION: writes $dir/NAME.json naming LIBRARY by absolute path.
manifest() {
    local name="$1" lib="$2" api="$3"
    cat >"$dir/$name.json.tmp" <<EOF
{
    "file_format_version": "1.0.0",
    "ICD": {
        "library_path": "$lib",
        "api_version": "$api"
    }
}
EOF
    mv "$dir/$name.json.tmp" "$dir/$name.json"
}

# installed NAME LIBRARY: true when the driver is in place from an earlier run.
installed() {
    [ -f "$dir/$1.json" ] && [ -f "$2" ] && [ -f "$dir/$1.version" ]
}

failed=0
lines=()

# SwiftShader, from chromium-common (bookworm-security carries the current Chromium).
sw_lib="$dir/swiftshader/root/usr/lib/chromium/libvk_swiftshader.so"
if ! installed swiftshader "$sw_lib"; then
    say "fetching SwiftShader (Debian chromium-common, ~32 MB)"
    sources="deb $mirror $codename main
deb $security_mirror $codename-security main"
    if version="$(fetch swiftshader "$sources" chromium-common)" && [ -f "$sw_lib" ]; then
        rm -f "$dir"/swiftshader/pkg/*.deb
        echo "$version" >"$dir/swiftshader.version"
        manifest swiftshader "$sw_lib" "1.0.5"
    else
        say "SwiftShader: not installed"
        failed=1
    fi
fi
[ -f "$dir/swiftshader.json" ] &&
    lines+=("swiftshader $dir/swiftshader.json chromium-common=$(cat "$dir/swiftshader.version")")

# A second Mesa lavapipe, from backports (unpacked only; it links the system's libLLVM).
mesa_lib="$dir/mesa-backports/root/usr/lib/x86_64-linux-gnu/libvulkan_lvp.so"
if ! installed mesa-backports "$mesa_lib"; then
    say "fetching a second Mesa (mesa-vulkan-drivers from $codename-backports)"
    if version="$(fetch mesa-backports "deb $mirror $codename-backports main" mesa-vulkan-drivers)" &&
        [ -f "$mesa_lib" ]; then
        rm -f "$dir"/mesa-backports/pkg/*.deb
        echo "$version" >"$dir/mesa-backports.version"
        api="$(sed -n 's/.*"api_version": *"\([0-9.]*\)".*/\1/p' \
            "$dir"/mesa-backports/root/usr/share/vulkan/icd.d/lvp_icd*.json | head -1)"
        manifest mesa-backports "$mesa_lib" "${api:-1.3.0}"
    else
        say "second Mesa: not installed"
        failed=1
    fi
fi
[ -f "$dir/mesa-backports.json" ] &&
    lines+=("mesa-backports $dir/mesa-backports.json mesa-vulkan-drivers=$(cat "$dir/mesa-backports.version")")

printf '%s\n' "${lines[@]}" >"$dir/drivers.txt.tmp"
mv "$dir/drivers.txt.tmp" "$dir/drivers.txt"

# Check that each manifest loads its own driver (and not the system's).
if command -v vulkaninfo >/dev/null 2>&1; then
    for line in "${lines[@]}"; do
        set -- $line
        info="$(VK_DRIVER_FILES="$2" timeout 60 vulkaninfo --summary 2>/dev/null |
            sed -n 's/^[[:space:]]*driverInfo *= *//p; s/^[[:space:]]*driverVersion *= *//p' | tr '\n' ' ')"
        say "$1: ${info:-no device (check $2)}"
        [ -n "$info" ] || failed=1
    done
fi
exit "$failed"
