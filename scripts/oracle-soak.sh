#!/usr/bin/env bash
# Soaks the oracle and the metamorphic relations (docs/correctness.md) for a time budget:
# scripts/oracle-soak.sh [SECONDS] [FIRST_SEED]. Every relation of every shipped scene on Vulkan
# first (f32, f64), then fresh random seeds from FIRST_SEED (default 10000) for the rest of the
# budget: each on the CPU reference (f32, f64), every fourth also on Vulkan, all under the
# validation layer. Failing scenes are reduced and saved to target/oracle-soak/; the script exits
# non-zero when any failed or the validation layer reported a problem.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-600}"
first="${2:-10000}"
for v in "$seconds" "$first"; do
    if ! [[ "$v" =~ ^[0-9]+$ ]]; then
        echo "usage: scripts/oracle-soak.sh [SECONDS] [FIRST_SEED] (whole numbers; got '$v')" >&2
        exit 2
    fi
done
start=$(date +%s)
log="$(mktemp "${TMPDIR:-/tmp}/sdfmarch-soak-validation.XXXXXX")"
trap 'rm -f "$log"' EXIT
export SDFMARCH_VALIDATION=1 SDFMARCH_VALIDATION_LOG="$log"
cargo test --test relations --no-run --quiet
cargo test --test relations --quiet -- --ignored --nocapture shipped_scenes_hold_every_relation_on_vulkan
left=$(( seconds - ($(date +%s) - start) ))
if [ "$left" -gt 0 ]; then
    SDFMARCH_SOAK_SECONDS="$left" SDFMARCH_SOAK_START="$first" \
        cargo test --test relations --quiet -- --ignored --nocapture --exact soak
fi
problems=$(grep -c '^problem: ' "$log" || true)
echo "oracle soak: $(( $(date +%s) - start )) s in all; validation: $problems warnings or errors"
[ "$problems" -eq 0 ]
