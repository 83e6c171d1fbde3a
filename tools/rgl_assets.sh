#!/usr/bin/env bash
# The compressed form of every RGL file in ../shared/data/brdf/rgl at e(L2) ≤ 2 % against its
# level-4×4 table: source and asset bytes, e(L1)/e(L2) against the table (before and after
# writing: the asset's values are quantised) and against the source (RGL's own evaluation at
# random direction pairs, plain and weighted by cos θi·cos θo), and the rendered ΔE2000 of a sphere with the asset against the same
# sphere with the uncompressed table (the `table` scene material), same seed, same (cosine)
# sampling, so the ΔE is the compression's and not noise of two samplers; and the throughput
# ratio, the fastest of three renders of each taking turns.
# Usage: tools/rgl_assets.sh [ERROR_PERCENT] [SPP] [NAME_GLOB]. Needs a release build
# (cargo build --workspace --release), or WAVERAD_BIN naming another binary.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
data="$root/../shared/data/brdf/rgl"
[ -d "$data" ] || { echo "SKIPPED: $data is absent"; exit 0; }
W="${WAVERAD_BIN:-$root/target/release/waverad}"
err="${1:-2}"
spp="${2:-64}"
pattern="${3:-*}"
dir="$(mktemp -d)"
trap 'rm -rf "$dir"' EXIT
scene() { # material json, output
    cat > "$2" <<JSON
{"camera":{"position":[0.0,1.6,4.2],"look_at":[0.0,0.9,0.0],"fov_deg":30},
"materials":{"floor":{"type":"lambertian","reflectance":0.4},"emitter":{"type":"lambertian","reflectance":0.0},"m":$1},
"shapes":[{"type":"quad","corner":[-6,0,6],"edge_u":[12,0,0],"edge_v":[0,0,-12],"material":"floor"},
{"type":"sphere","center":[0,1,0],"radius":1,"material":"m"},
{"type":"quad","corner":[-0.75,4,-0.75],"edge_u":[1.5,0,0],"edge_v":[0,0,1.5],"material":"emitter"}],
"lights":[{"type":"area","shape":2,"spd":"D65","scale":0.08}],
"render":{"width":128,"height":96,"spp":$spp,"grid":"380:775:5","max_depth":6}}
JSON
}
echo "| file | source bytes | asset bytes | asset / source | ratio (80-λ equiv.) | e(L1) table | e(L2) table | e(L2) asset | e(L1) src: table / asset | e(L2) src: table / asset | cos-weighted e(L1) / e(L2) src: table / asset | ΔE2000 mean (p99) | paths/s asset / table |"
echo "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
for f in "$data"/$pattern.bsdf; do
    n="$(basename "$f" .bsdf)"
    "$W" compress "$f" --kind brdf --level 4 --error "$err" --timing-evals 0 --source-samples 100000 \
        -o "$dir/$n.wvr" --json > "$dir/$n.json"
    cp "$f" "$dir/$n.bsdf"
    scene "{\"type\":\"asset\",\"path\":\"$n.wvr\"}" "$dir/a.json"
    scene "{\"type\":\"table\",\"path\":\"$n.bsdf\",\"level\":4}" "$dir/t.json"
    "$W" render "$dir/t.json" --seed 1 --sampling cosine --exr "$dir/t.exr" --quiet \
        --stats-json "$dir/t_stats.json"
    "$W" render "$dir/a.json" --seed 1 --sampling cosine --exr "$dir/a.exr" --quiet \
        --reference "$dir/t.exr" --stats-json "$dir/a_stats.json"
    # Throughput: each render is about a second here, so the machine's load moves one pair
    # by up to 2×; three more pairs, taking turns, and the fastest of each kind.
    for turn in 1 2 3; do
        "$W" render "$dir/t.json" --seed 1 --sampling cosine --quiet --stats-json "$dir/t_$turn.json"
        "$W" render "$dir/a.json" --seed 1 --sampling cosine --quiet --stats-json "$dir/a_$turn.json"
    done
    python3 - "$dir/$n.json" "$dir/a_stats.json" "$n" "$dir/t_stats.json" "$dir" <<'PY'
import json, sys
r = json.load(open(sys.argv[1])); s = json.load(open(sys.argv[2])); ts = json.load(open(sys.argv[4]))
best = lambda k: max(json.load(open(f"{sys.argv[5]}/{k}_{t}.json"))["paths_per_second"] for t in (1, 2, 3))
de = s.get("reference") or {}
src = r.get("against_source") or {}
t, c = src.get("table", {}), src.get("compressed", {})
tc, cc = src.get("table_cos", {}), src.get("compressed_cos", {})
a = r.get("asset_errors") or {}
print(f"| {sys.argv[3]} | {r['source_bytes']} | {r['bytes_written']} | {r['bytes_written'] / r['source_bytes']:.3f} "
      f"| {r['ratio']:.0f}:1 ({r.get('ratio_samples') or r['ratio']:.0f}:1) | {r['e_l1_percent']:.2f} % | {r['e_l2_percent']:.2f} % | {a.get('e_l2_percent', float('nan')):.2f} % "
      f"| {t.get('e_l1_percent', float('nan')):.1f} / {c.get('e_l1_percent', float('nan')):.1f} % "
      f"| {t.get('e_l2_percent', float('nan')):.1f} / {c.get('e_l2_percent', float('nan')):.1f} % "
      f"| {tc.get('e_l1_percent', float('nan')):.1f} / {cc.get('e_l1_percent', float('nan')):.1f} %, "
      f"{tc.get('e_l2_percent', float('nan')):.1f} / {cc.get('e_l2_percent', float('nan')):.1f} % "
      f"| {de.get('mean_2000', float('nan')):.3f} ({de.get('p99_2000', float('nan')):.2f}) "
      f"| {best('a') / best('t'):.2f} |")
PY
done
