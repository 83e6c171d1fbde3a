#!/usr/bin/env bash
# The flux of `waverad export --format ies` against each source IES file: compress at
# LEVEL (default 5) and 20:1, export at the source's angles, compare `flux_lm` of both files
# (`waverad info --json`, LM-63 trapezoids). One line per file: source lm, exported lm, %.
#   tools/ies_export_flux.sh [LEVEL] [FILES…]   (default: assets/luminaires and ../shared/data/ies)
set -euo pipefail
cd "$(dirname "$0")/.."
W=${WAVERAD:-target/release/waverad}
level=${1:-5}
shift || true
files=("$@")
[ "${#files[@]}" -gt 0 ] || files=(assets/luminaires/*.ies ../shared/data/ies/*.ies)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
flux() { "$W" info "$1" --json | python3 -c 'import json,sys; print(json.load(sys.stdin)["flux_lm"])'; }
for f in "${files[@]}"; do
    "$W" compress "$f" --kind edf --level "$level" --ratio 20 --timing-evals 0 -o "$tmp/x.wvr" >/dev/null
    "$W" export "$tmp/x.wvr" --format ies -o "$tmp/x.ies" >/dev/null
    a=$(flux "$f"); b=$(flux "$tmp/x.ies")
    python3 -c "import sys; a, b = float('$a'), float('$b'); print('%-50s %10.1f %10.1f %+7.3f %%' % ('$(basename "$f")', a, b, 100 * (b / a - 1)))"
done
