#!/usr/bin/env python3
"""Throughput of the waverad_bsdf plugin against Mitsuba's own roughplastic, same scene.

A sphere on a grey floor under an area light (the scene of python/tests/test_mitsuba.py),
rendered in llvm_ad_spectral once with the sphere's material the plugin (a compressed
plastic asset) and once Mitsuba's `roughplastic` (GGX, alpha 0.15, the same diffuse colour),
at the same size and spp, in the same process. Each is rendered once to compile its kernels,
then timed over `--repeat` renders (median). Prints samples per second and the ratio.

    python3 tools/mitsuba/plugin_throughput.py [--size 128] [--spp 64] [--repeat 3]

Needs the waverad package (pip install ./python), mitsuba and, for the llvm variant,
DRJIT_LIBLLVM_PATH pointing at libLLVM >= 16.
"""

import argparse
import json
import pathlib
import statistics
import sys
import tempfile
import time

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--size", type=int, default=128)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()

    import drjit as dr
    import mitsuba as mi

    import waverad
    import waverad.mitsuba

    mi.set_variant("llvm_ad_spectral")
    waverad.mitsuba.register()
    import plugin_scenes
    import scene as mscene

    tmp = pathlib.Path(tempfile.mkdtemp())
    asset, report = waverad.compress("plastic:color=cc:red:ks=0.15:n=40", "brdf", level=4,
                                     ratio=20.0, timing_evals=0, source_samples=0)
    asset.write(tmp / "plastic.wvr")
    s = plugin_scenes.sphere_on_floor(tmp / "plastic.wvr", a.size, a.spp)
    path = tmp / "sphere.json"
    path.write_text(json.dumps(s))
    sc, _ = mscene.build(path)
    results = {}
    for label, bsdf in [
        ("waverad_bsdf", sc["shape_000"]["bsdf"]),
        ("roughplastic", {"type": "roughplastic", "distribution": "ggx", "alpha": 0.15,
                          "diffuse_reflectance": {"type": "srgb", "color": [0.6, 0.1, 0.1]}}),
    ]:
        d = dict(sc)
        d["shape_000"] = dict(sc["shape_000"], bsdf=bsdf)
        scene = mi.load_dict(d)
        mi.render(scene, spp=a.spp, seed=0)  # kernels compiled here
        secs = []
        for k in range(a.repeat):
            t0 = time.perf_counter()
            img = mi.render(scene, spp=a.spp, seed=1 + k)
            dr.eval(img)
            secs.append(time.perf_counter() - t0)
        med = statistics.median(secs)
        results[label] = a.size * a.size * a.spp / med
        print(f"{label:>13}: {med:.3f} s median of {a.repeat} ({results[label] / 1e6:.3f} M "
              f"samples/s), {a.size}x{a.size} at {a.spp} spp, threads {dr.thread_count()}")
    ratio = results["waverad_bsdf"] / results["roughplastic"]
    print(f"waverad_bsdf / roughplastic throughput: {ratio:.3f} (Mitsuba {mi.__version__}, "
          f"asset ratio {report['ratio']:.1f}:1)")


if __name__ == "__main__":
    main()
