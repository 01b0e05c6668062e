#!/usr/bin/env bash
# Builds and runs examples/downstream: a crate of its own that depends on sdfmarch by path
# without the default features and with no configuration of its own, as a user's crate does
# (so sdfmarch must link from its own build script alone). Its two programs render a scene
# built in code on the CPU and a scene file on the Vulkan device, and check them. The crate
# shares sdfmarch's target folder (CARGO_TARGET_DIR, default target/) and profile, so only
# sdfmarch without its default features and the two programs are compiled; the lock file is
# sdfmarch's, so the dependencies are the same versions. Called by scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$root/target}"
cp Cargo.lock examples/downstream/Cargo.lock
out="$(mktemp -d "${TMPDIR:-/tmp}/sdfmarch-downstream.XXXXXX")"
trap 'rm -rf "$out"' EXIT
(cd examples/downstream && cargo build --bins)
"$CARGO_TARGET_DIR/debug/downstream_cpu" "$out/cpu.png"
"$CARGO_TARGET_DIR/debug/downstream_vulkan" scenes/seed.ron "$out/vulkan.png"
for f in cpu.png vulkan.png; do
    [ -s "$out/$f" ] || { echo "error: examples/downstream wrote no $f" >&2; exit 1; }
done
echo "downstream: examples/downstream built against sdfmarch (no default features) and ran"
