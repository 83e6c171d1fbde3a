#!/usr/bin/env bash
# Per-pixel variance of wavelet against cosine BRDF sampling at equal spp on a sphere with a
# glossy measured BRDF (RGL cc_ibiza_sunset, compressed 20:1 at levels 4×4) under an area
# light. Variance per pixel is estimated from two independent seeds: ½ E[(a − b)²] of Y.
# Needs ../shared/data, a release build (cargo build --release) and `pip install mitsuba`
# (only for reading the EXR files in Python).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bsdf="$root/../shared/data/brdf/rgl/cc_ibiza_sunset_rgb.bsdf"
[ -f "$bsdf" ] || { echo "SKIPPED: $bsdf is absent"; exit 0; }
W="$root/target/release/waverad"
dir="$(mktemp -d)"
cd "$dir"
"$W" compress "$bsdf" --kind brdf --level 4 --ratio 20 -o m.wvr > /dev/null
cat > s.json <<'JSON'
{"camera":{"position":[0.0,1.6,4.2],"look_at":[0.0,0.9,0.0],"fov_deg":30},
"materials":{"floor":{"type":"lambertian","reflectance":0.4},"emitter":{"type":"lambertian","reflectance":0.0},"m":{"type":"asset","path":"m.wvr"}},
"shapes":[{"type":"quad","corner":[-6,0,6],"edge_u":[12,0,0],"edge_v":[0,0,-12],"material":"floor"},
{"type":"sphere","center":[0,1,0],"radius":1,"material":"m"},
{"type":"quad","corner":[-0.75,4,-0.75],"edge_u":[1.5,0,0],"edge_v":[0,0,1.5],"material":"emitter"}],
"lights":[{"type":"area","shape":2,"spd":"D65","scale":0.08}],
"render":{"width":128,"height":96,"spp":32,"grid":"380:780:5","max_depth":6}}
JSON
for s in 1 2; do "$W" render s.json --seed $s --sampling wavelet --exr w$s.exr --quiet --stats-json w$s.json; done
for s in 3 4; do "$W" render s.json --seed $s --sampling cosine --exr c$s.exr --quiet --stats-json c$s.json; done
PYTHONPATH="$root/tools/mitsuba" python3 - <<'PY' 2>/dev/null
import json
import numpy as np
import images
w1, w2, c1, c2 = [images.read_exr(f)[..., 1] for f in ["w1.exr", "w2.exr", "c3.exr", "c4.exr"]]
h, w = w1.shape
yy, xx = np.mgrid[0:h, 0:w]
disc = (xx - w / 2) ** 2 + (yy - 0.40 * h) ** 2 < (0.33 * h) ** 2
vw, vc = 0.5 * (w1 - w2) ** 2, 0.5 * (c1 - c2) ** 2
t = [json.load(open(f))["seconds"] for f in ["w1.json", "w2.json", "c3.json", "c4.json"]]
print(f"whole image: variance wavelet {vw.mean():.3e}, cosine {vc.mean():.3e}: {vc.mean() / vw.mean():.2f}x lower")
print(f"sphere ({disc.sum()} px): variance wavelet {vw[disc].mean():.3e}, cosine {vc[disc].mean():.3e}: "
      f"{vc[disc].mean() / vw[disc].mean():.2f}x lower; mean Y {w1[disc].mean():.4f} vs {c1[disc].mean():.4f}")
print(f"seconds per render: wavelet {np.mean(t[:2]):.2f}, cosine {np.mean(t[2:]):.2f}")
PY
rm -rf "$dir"
