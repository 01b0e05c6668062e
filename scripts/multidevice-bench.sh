#!/usr/bin/env bash
# Times `sdfmarch render` on one device against the same render shared among several (`--device
# all`), for docs/scale.md: the system lavapipe alone, two instances of it (its manifest listed
# twice), lavapipe with the second Mesa and with SwiftShader of scripts/install-drivers.sh
# (`--allow-mixed`). Prints one line per run: the case, the render time (compile excluded) and
# each device's tiles and Mrays/s, from `render --json`; the load average before each case.
#
#   scripts/multidevice-bench.sh [SIZE] [TILE] [RUNS]    defaults: 1024x768 128x128 3
#
# SDFMARCH (default target/debug/sdfmarch) is the binary. Timings on a shared machine vary with
# its load: report the spread and the load with them.
set -euo pipefail
cd "$(dirname "$0")/.."

size="${1:-1024x768}"
tile="${2:-128x128}"
runs="${3:-3}"
bin="${SDFMARCH:-target/debug/sdfmarch}"
drivers="${SDFMARCH_DRIVERS_DIR:-$PWD/.drivers}"
lvp=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
cp "$lvp" "$work/lvp_icd.copy.json"
export SDFMARCH_CACHE_DIR="$work/cache"

# case NAME ICDS ARGS...: RUNS renders on the drivers of ICDS (colon-separated manifests).
case_() {
    local name="$1" icds="$2"
    shift 2
    echo "# $name: load $(cut -d' ' -f1-3 /proc/loadavg)"
    # One untimed render first: the kernel cache and the drivers' shader caches warm.
    VK_DRIVER_FILES="$icds" "$bin" render --size "$size" --tile "$tile" "$@" -o "$work/x.png" >/dev/null
    for _ in $(seq "$runs"); do
        VK_DRIVER_FILES="$icds" "$bin" render --size "$size" --tile "$tile" "$@" \
            -o "$work/x.png" --json "$work/r.json" >/dev/null
        python3 - "$name" "$work/r.json" <<'EOF'
import json, sys
name, path = sys.argv[1], sys.argv[2]
r = json.load(open(path))
devs = r.get("devices") or [{"device": r["device"], "tiles": r["tiles"], "mrays_per_s": r["mrays_per_s"]}]
parts = ", ".join(
    f"{(d['device']['driver_info'] or d['device']['driver_name']).split(' (')[0].strip()}: "
    f"{d['tiles']} tiles {d['mrays_per_s']:.2f} Mrays/s"
    for d in devs
)
print(f"{name}: render {r['render_s']:.3f} s, {r['mrays_per_s']:.2f} Mrays/s ({parts})")
EOF
    done
}

case_ "one lavapipe" "$lvp" --device 0
case_ "one lavapipe, through the tile queue" "$lvp" --device all
case_ "two lavapipe instances" "$lvp:$work/lvp_icd.copy.json" --device all
if [ -f "$drivers/mesa-backports.json" ]; then
    case_ "lavapipe 22 + lavapipe 25" "$lvp:$drivers/mesa-backports.json" --device all --allow-mixed
fi
if [ -f "$drivers/swiftshader.json" ]; then
    case_ "lavapipe + SwiftShader" "$lvp:$drivers/swiftshader.json" --device all --allow-mixed
fi
