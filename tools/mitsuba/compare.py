#!/usr/bin/env python3
"""Side-by-side speed and image comparison of waverad's renderer and Mitsuba 3 `scalar_spectral`.

    cargo build --release -p waverad-app
    python3 tools/mitsuba/compare.py [--scene assets/scenes/cornell_box.json] [--spp 16]
        [--size 256] [--repeat 3] [--reference tests/data/mitsuba/cornell_256.exr] [--mitsuba-only]

In one run, on one machine: Mitsuba renders the scene (translated by tools/mitsuba/scene.py)
at the given spp and size; the time counted is `mi.render` alone, after the scene is loaded and
after a 1-spp warm-up render (scalar variants compile nothing, the warm-up only absorbs first-use
costs). Mitsuba uses all cores (its thread pool: drjit's thread count, printed). Then

    target/release/waverad render SCENE --spp N --exr OUT.exr --quiet --stats-json STATS.json

runs (with --width/--height when --size differs from the scene's) and its own render time is
read from STATS.json. For both, paths/s = width × height × spp / render seconds. Printed: both
paths/s, the ratio waverad / Mitsuba, and the mean and max CIEDE2000 between the two images
(tools/mitsuba/images.py: CIELAB from raw XYZ with the D65 white at Yn = 1). At low spp that ΔE
is mostly the two renderers' noise; --reference adds the ΔE of each against a converged image.
"""

import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import images  # noqa: E402
import scene as wscene  # noqa: E402

NOT_BUILT = 3


def de_line(label, a, b):
    """One line of mean / max CIEDE2000 between XYZ images a and b."""
    de = images.delta_e2000(a, b)
    return f"{label}: mean {de.mean():.4f}, max {de.max():.3f}", de


def run_mitsuba(scene_path, spp, width, height, seed, repeat):
    """Render with Mitsuba `repeat` times (seeds seed, seed + 1, ...); returns (first image,
    median render seconds, all render seconds, threads, load seconds, version)."""
    import drjit as dr
    import mitsuba as mi

    mi.set_variant("scalar_spectral")
    d, notes = wscene.build(scene_path, spp=spp, width=width, height=height)
    for n in notes:
        print("  " + n)
    t0 = time.perf_counter()
    sc = mi.load_dict(d)
    load_s = time.perf_counter() - t0
    mi.render(sc, spp=1, seed=seed + 1000)  # warm-up, not timed
    img, secs = None, []
    for k in range(repeat):
        t0 = time.perf_counter()
        out = mi.render(sc, spp=spp, seed=seed + k)
        secs.append(time.perf_counter() - t0)
        img = np.array(out, dtype=np.float64) if img is None else img
    return img, float(np.median(secs)), secs, dr.thread_count(), load_s, mi.__version__


def run_waverad(binary, scene_path, spp, width, height, scene_size, tmp):
    """Run `waverad render`; returns (image, stats dict, wall seconds) or exits when the
    command is missing."""
    if not binary.exists():
        print(f"waverad: {binary} does not exist; build it with "
              "`cargo build --release -p waverad-app`", file=sys.stderr)
        sys.exit(NOT_BUILT)
    exr, stats = tmp / "waverad.exr", tmp / "stats.json"
    cmd = [str(binary), "render", str(scene_path), "--spp", str(spp), "--exr", str(exr),
           "--quiet", "--stats-json", str(stats)]
    if (width, height) != scene_size:
        cmd += ["--width", str(width), "--height", str(height)]
    print("$ " + " ".join(cmd), flush=True)
    t0 = time.perf_counter()
    p = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        msg = (p.stderr or p.stdout).strip()
        missing = any(s in msg for s in ("unrecognized subcommand", "not built yet",
                                         "unexpected argument"))
        print(f"waverad render {'is not available yet' if missing else 'failed'} "
              f"(exit {p.returncode}): {msg[-2000:]}", file=sys.stderr)
        sys.exit(NOT_BUILT if missing else 1)
    try:
        st = json.loads(stats.read_text())
        for k in ("seconds", "spp", "width", "height"):
            float(st[k])
    except (OSError, ValueError, KeyError, TypeError) as e:
        sys.exit(f"waverad: {stats} lacks the expected fields (seconds, spp, width, height, "
                 f"paths_per_second): {e}")
    return images.read_exr(exr), st, wall


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default=str(wscene.ASSETS / "scenes" / "cornell_box.json"))
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--size", type=int, default=None, help="width = height (default: scene's)")
    ap.add_argument("--seed", type=int, default=0, help="Mitsuba's seed")
    ap.add_argument("--binary", default=str(wscene.REPO / "target" / "release" / "waverad"))
    ap.add_argument("--reference", default=None, help="a converged XYZ .exr to compare both to")
    ap.add_argument("--mitsuba-only", action="store_true", help="skip waverad")
    ap.add_argument("--repeat", type=int, default=1,
                    help="render each side this many times and use the median time")
    ap.add_argument("--save", default=None, help="folder to keep both images in")
    a = ap.parse_args()

    scene_path = pathlib.Path(a.scene).resolve()
    r = wscene.load(scene_path).get("render", {})
    scene_size = (r.get("width", 256), r.get("height", 256))
    width, height = (a.size, a.size) if a.size else scene_size

    print(f"Mitsuba scalar_spectral: {scene_path.name} {width}x{height}, {a.spp} spp", flush=True)
    try:
        m_img, m_s, m_all, threads, load_s, version = run_mitsuba(
            scene_path, a.spp, width, height, a.seed, max(a.repeat, 1))
    except wscene.SceneError as e:
        sys.exit(f"error: {e}")
    m_pps = width * height * a.spp / m_s
    print(f"Mitsuba {version}: {threads} threads, scene load {load_s:.3f} s, render {m_s:.3f} s"
          + (f" (median of {[round(x, 3) for x in m_all]})" if len(m_all) > 1 else "") + ", "
          f"{m_pps:.4g} paths/s; mean XYZ {m_img.reshape(-1, 3).mean(0).round(5).tolist()}")
    ref = images.read_exr(a.reference) if a.reference else None
    if ref is not None:
        if ref.shape != m_img.shape:
            sys.exit(f"error: {a.reference} is {ref.shape[1]}x{ref.shape[0]}, "
                     f"the render {width}x{height}")
        print(de_line("ΔE2000 Mitsuba vs reference", m_img, ref)[0])
    if a.mitsuba_only:
        return

    with tempfile.TemporaryDirectory() as tmp:
        runs = [run_waverad(pathlib.Path(a.binary), scene_path, a.spp, width, height,
                            scene_size, pathlib.Path(tmp)) for _ in range(max(a.repeat, 1))]
        w_img, _, wall = runs[0]
        w_all = [float(r[1]["seconds"]) for r in runs]
        st = dict(runs[0][1], seconds=float(np.median(w_all)))
        if a.save:
            out = pathlib.Path(a.save)
            images.write_exr(out / "mitsuba.exr", m_img)
            images.write_exr(out / "waverad.exr", w_img)
    w_pixels = int(st["width"]) * int(st["height"])
    if (int(st["width"]), int(st["height"]), int(st["spp"])) != (width, height, a.spp):
        print(f"warning: waverad reports {st['width']}x{st['height']} at {st['spp']} spp, "
              f"asked {width}x{height} at {a.spp}", file=sys.stderr)
    w_pps = w_pixels * int(st["spp"]) / float(st["seconds"])
    extra = ""
    if "paths_per_second" in st and abs(float(st["paths_per_second"]) / w_pps - 1) > 0.01:
        extra = f" (its stats say {float(st['paths_per_second']):.4g})"
    print(f"waverad: render {float(st['seconds']):.3f} s"
          + (f" (median of {[round(x, 3) for x in w_all]})" if len(w_all) > 1 else "")
          + f" (wall {wall:.2f} s with loading), "
          f"{w_pps:.4g} paths/s{extra}"
          + (f", {st['threads']} threads" if "threads" in st else "")
          + f"; mean XYZ {w_img.reshape(-1, 3).mean(0).round(5).tolist()}")
    print(f"ratio waverad / Mitsuba paths/s: {w_pps / m_pps:.3f}")
    if w_img.shape != m_img.shape:
        sys.exit(f"error: waverad's image is {w_img.shape[1]}x{w_img.shape[0]}, "
                 f"Mitsuba's {width}x{height}")
    print(de_line("ΔE2000 waverad vs Mitsuba (same spp)", w_img, m_img)[0])
    if ref is not None:
        print(de_line("ΔE2000 waverad vs reference", w_img, ref)[0])


if __name__ == "__main__":
    main()
