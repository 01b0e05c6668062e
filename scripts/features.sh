#!/usr/bin/env bash
# The builds without the default features: the library alone (`--no-default-features`), and the
# command line without plots (`--no-default-features --features cli`), whose commands that plot
# must say so and write everything else. sdfmarch is compiled without optimisation or debug info
# here (the dependencies are the suite's, so only sdfmarch is compiled, twice, ~10-20 s each).
# The binary this builds is run from the side (target/debug/sdfmarch is put back as it was).
# Called by scripts/test.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
root="$PWD"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$PWD/target}"
quick=(--config 'profile.dev.package.sdfmarch.opt-level=0'
       --config 'profile.dev.package.sdfmarch.debug=false')
work="$(mktemp -d "${TMPDIR:-/tmp}/sdfmarch-features.XXXXXX")"
uplifted="$CARGO_TARGET_DIR/debug/sdfmarch"
[ -e "$uplifted" ] && ln "$uplifted" "$work/sdfmarch.kept"
restore() {
    if [ -e "$work/sdfmarch.kept" ]; then ln -f "$work/sdfmarch.kept" "$uplifted"; fi
    rm -rf "$work"
}
trap restore EXIT

cargo build --no-default-features --lib "${quick[@]}"
bin=$(cargo build --no-default-features --features cli --bin sdfmarch "${quick[@]}" \
        --message-format=json-render-diagnostics \
      | sed -n 's/.*"executable":"\([^"]*\)".*/\1/p' | tail -1)
[ -x "$bin" ] || { echo "error: no sdfmarch binary built without plots" >&2; exit 1; }

fail() { echo "error: without the feature plots, $1" >&2; exit 1; }
cd "$work"
out=$("$bin" profile --size 16x16 --workgroups 8x8 --tiles whole --warmup 0 --repeats 1 -o p 2>&1) \
    || fail "profile failed: $out"
grep -q 'no heat map (not drawn' <<<"$out" || fail "profile does not say the heat map is not drawn: $out"
[ -s p.csv ] && [ -s p.json ] && [ ! -e p.png ] || fail "profile wrote $(ls p.*)"
out=$("$bin" tradeoff --size 16x12 --repeats 1 --axes steps --steps 16,32 --no-cache -o t 2>&1) \
    || fail "tradeoff failed: $out"
grep -q 'no plot (not drawn' <<<"$out" || fail "tradeoff does not say the plot is not drawn: $out"
[ -s t.csv ] && [ -s t.json ] && [ ! -e t.png ] && [ ! -e t.svg ] || fail "tradeoff wrote $(ls t.*)"
out=$("$bin" compare --size 16x12 --side cpu:f32 --side cpu:f64 --out c 2>&1) \
    || fail "compare failed: $out"
grep -q 'no contact sheet (not drawn' <<<"$out" || fail "compare does not say the contact sheet is not drawn: $out"
[ -s c/compare.json ] && [ ! -e c/contact-sheet.png ] || fail "compare wrote $(ls c)"
echo "features: the library builds without default features; without plots, profile, tradeoff and compare say so"

# The library's documentation builds without a broken link or another rustdoc warning.
(cd "$root" && RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --lib --quiet)
echo "features: the documentation builds without warnings"
