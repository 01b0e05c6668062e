#!/usr/bin/env bash
# The whole test suite under the Vulkan validation layer, then the suite-wide check: every
# validated Vulkan instance the tests created (in-process and in the CLI children) appended its
# summary to one log ($SDFMARCH_VALIDATION_LOG, see src/gpu/instance.rs); the run fails when any
# reported a warning or an error (other than those a test provoked on purpose and marked), or
# when no instance was validated at all (the layer is missing). Arguments go to `cargo test`;
# without arguments, the crate is also built and used as a dependency of another crate
# (scripts/downstream.sh) and without its default features (scripts/features.sh), validated too.
set -euo pipefail
cd "$(dirname "$0")/.."
log="$(mktemp "${TMPDIR:-/tmp}/sdfmarch-validation.XXXXXX")"
trap 'rm -f "$log"' EXIT
export SDFMARCH_VALIDATION=1
export SDFMARCH_VALIDATION_LOG="$log"
cargo test "$@"
if [ $# -eq 0 ]; then
    scripts/downstream.sh
    scripts/features.sh
fi
instances=$(grep -c '^instance ' "$log" || true)
problems=$(grep -c '^problem: ' "$log" || true)
expected=$(awk '/^instance /{for(i=1;i<=NF;i++) if ($i ~ /^expected=/) {split($i,a,"="); s+=a[2]}} END{print s+0}' "$log")
messages=$(awk '/^instance /{for(i=1;i<=NF;i++) if ($i ~ /^messages=/) {split($i,a,"="); s+=a[2]}} END{print s+0}' "$log")
echo "validation: $instances validated Vulkan instances, $messages messages, $problems warnings or errors ($expected more provoked on purpose by the leak tests)"
if [ "$problems" -ne 0 ]; then
    grep '^problem: ' "$log" | sort | uniq -c | sort -rn | head -40
    echo "error: the validation layer reported warnings or errors during the test suite" >&2
    exit 1
fi
if [ "$instances" -eq 0 ]; then
    echo "error: no Vulkan instance ran under the validation layer (is it installed? scripts/install-deps.sh)" >&2
    exit 1
fi
