#!/usr/bin/env bash
# Fuzzes the scene parser and validator for a time budget: scripts/fuzz.sh [SECONDS] [SEED].
# Inputs that panic are saved to tests/fuzz-corpus/, which `cargo test` replays as regression tests.
set -euo pipefail
cd "$(dirname "$0")/.."
exec cargo run --release --quiet --example fuzz_scenes -- "${1:-60}" ${2:+"$2"}
