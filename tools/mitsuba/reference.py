#!/usr/bin/env python3
"""Render a converged Mitsuba 3 `scalar_spectral` reference of a waverad scene as OpenEXR XYZ.

Two renders with independent seeds are made; their mean CIEDE2000 (tools/mitsuba/images.py
convention) measures Mitsuba's own noise, and the file written is their average (its error
against the converged image is about half the seed-to-seed ΔE). A JSON sidecar beside the
image records how it was made.

    python3 tools/mitsuba/reference.py --size 64 --spp 4096 -o tests/data/mitsuba/cornell_64.exr
    python3 tools/mitsuba/reference.py --size 256 --spp 1024 -o tests/data/mitsuba/cornell_256.exr

The scene defaults to assets/scenes/cornell_box.json; --size sets width = height, --spp is
per seed (the file holds 2 x spp samples per pixel).
"""

import argparse
import json
import os
import pathlib
import platform
import sys
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import images  # noqa: E402
import scene as wscene  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default=str(wscene.ASSETS / "scenes" / "cornell_box.json"))
    ap.add_argument("--size", type=int, default=64, help="width = height in pixels")
    ap.add_argument("--spp", type=int, required=True, help="samples per pixel per seed")
    ap.add_argument("--seeds", type=int, nargs=2, default=[1, 2], help="the two seeds")
    ap.add_argument("--sampler", default="independent",
                    help="Mitsuba sampler (independent, stratified, multijitter, ldsampler ...)")
    ap.add_argument("--max-depth", type=int, default=None, help="override the scene's")
    ap.add_argument("-o", "--out", required=True, help="output .exr")
    a = ap.parse_args()

    import drjit as dr
    import mitsuba as mi

    mi.set_variant("scalar_spectral")
    try:
        d, notes = wscene.build(a.scene, spp=a.spp, width=a.size, height=a.size,
                                max_depth=a.max_depth, sampler=a.sampler)
    except wscene.SceneError as e:
        sys.exit(f"error: {e}")
    print(f"Mitsuba {mi.__version__} {mi.variant()}, {dr.thread_count()} threads")
    for n in notes:
        print("  " + n)
    sc = mi.load_dict(d)
    renders, secs = [], []
    for seed in a.seeds:
        t0 = time.perf_counter()
        img = np.array(mi.render(sc, spp=a.spp, seed=seed), dtype=np.float64)
        secs.append(time.perf_counter() - t0)
        renders.append(img)
        print(f"seed {seed}: {a.spp} spp in {secs[-1]:.1f} s "
              f"({a.size * a.size * a.spp / secs[-1]:.4g} paths/s)", flush=True)
    de = images.delta_e2000(renders[0], renders[1])
    mean = (renders[0] + renders[1]) / 2
    print(f"seed-to-seed CIEDE2000: mean {de.mean():.4f}, median {np.median(de):.4f}, "
          f"p99 {np.percentile(de, 99):.4f}, max {de.max():.4f}")
    print(f"image mean XYZ {mean.reshape(-1, 3).mean(0).round(5).tolist()}")
    out = pathlib.Path(a.out)
    images.write_exr(out, mean)
    meta = {
        "scene": os.path.relpath(pathlib.Path(a.scene).resolve(), wscene.REPO),
        "mitsuba": mi.__version__,
        "drjit": dr.__version__,
        "variant": mi.variant(),
        "threads": dr.thread_count(),
        "cpu": platform.processor() or platform.machine(),
        "width": a.size,
        "height": a.size,
        "spp_per_seed": a.spp,
        "seeds": a.seeds,
        "spp_total": 2 * a.spp,
        "max_depth": d["integrator"]["max_depth"],
        "sampler": d["sensor"]["sampler"]["type"],
        "render_seconds_per_seed": [round(s, 2) for s in secs],
        "seed_to_seed_de2000_mean": round(float(de.mean()), 5),
        "seed_to_seed_de2000_max": round(float(de.max()), 5),
        "command": "python3 tools/mitsuba/reference.py " + " ".join(sys.argv[1:]),
    }
    side = out.with_suffix(".json")
    tmp = side.with_name(f".{side.name}.tmp")
    tmp.write_text(json.dumps(meta, indent=1) + "\n")
    tmp.replace(side)
    back = images.read_exr(out)
    err = np.abs(back - mean).max() / max(np.abs(mean).max(), 1e-30)
    print(f"wrote {out} ({out.stat().st_size} bytes; read back with relative error {err:.1e}) "
          f"and {side}")


if __name__ == "__main__":
    main()
