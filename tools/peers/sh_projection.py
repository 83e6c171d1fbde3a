#!/usr/bin/env python3
"""Spherical-harmonics peer of `waverad report time`: the same directional data, fitted with
real spherical harmonics at equal coefficient counts, with e(L1)/e(L2) against time.

Input: a CSV written by `waverad report time` (sh_<name>.csv), one row per finest-level
triangle of waverad's octahedral subdivision: its centroid direction x,y,z, its solid angle
(sr) and the triangle average of the function. For each kept count K asked for, the degree is
lmax = floor(sqrt(K)) - 1, so the (lmax+1)^2 <= K coefficients of a full expansion; the
expansion is the solid-angle weighted least-squares fit to the triangle values (pyshtools'
LSQ_G kernel, orthonormal harmonics, then numpy lstsq on rows scaled by sqrt(solid angle)):
the best L2 approximation of the data in that space. The reconstruction at each centroid is
clamped at zero as waverad's is (radiometric values are never negative), and compared with
the triangle values with the same solid-angle weights waverad uses (DESIGN 3.5).

Times: analysis = building the kernel and solving (best of up to 3 runs); evaluation = mean
time of pyshtools.expand.MakeGridPoint per direction over 20000 random directions (one
vectorised call: the loop over points runs in compiled code).

Usage: python3 tools/peers/sh_projection.py --input sh_X.csv --name NAME --kept 2048,1024
           --out peer_sh_X.json       (pip install pyshtools numpy)
Writes a JSON list of points shaped like waverad::tradeoff::TradeoffPoint.
"""
import argparse
import json
import sys
import time

try:
    import numpy as np
    import pyshtools as pysh
except ImportError as e:  # the report says so and goes on
    sys.exit(f"pyshtools is not installed ({e}); pip install pyshtools")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--input", required=True)
    ap.add_argument("--name", required=True)
    ap.add_argument("--kept", required=True, help="comma separated coefficient counts")
    ap.add_argument("--out", required=True)
    ap.add_argument("--eval-points", type=int, default=20000)
    a = ap.parse_args()

    d = np.loadtxt(a.input, delimiter=",", skiprows=1, ndmin=2)
    if d.shape[1] != 5:
        sys.exit(f"{a.input}: expected 5 columns x,y,z,solid_angle_sr,value, got {d.shape[1]}")
    x, y, z, w, v = d.T
    lat = np.degrees(np.arcsin(np.clip(z, -1.0, 1.0)))
    lon = np.degrees(np.arctan2(y, x))
    sw = np.sqrt(w)
    n = len(v)
    rng = np.random.default_rng(1)
    u = rng.random((a.eval_points, 2))
    e_lat = np.degrees(np.arcsin(1.0 - 2.0 * u[:, 0]))
    e_lon = 360.0 * u[:, 1] - 180.0

    # Warm-up: the first call of the compiled library pays one-time costs.
    pysh.expand.LSQ_G(lat[:16], lon[:16], 1, norm=4)
    pysh.expand.MakeGridPoint(np.zeros((2, 2, 2)), e_lat[:16], e_lon[:16], norm=4)
    points = []
    for k in sorted({int(s) for s in a.kept.split(",") if s.strip()}, reverse=True):
        lmax = max(0, int(np.floor(np.sqrt(k))) - 1)
        while (lmax + 1) ** 2 > n and lmax > 0:
            lmax -= 1
        ncoef = (lmax + 1) ** 2
        best, spent = float("inf"), 0.0
        for _ in range(3):  # best of 3, or of what fits in about a second
            t0 = time.perf_counter()
            g = pysh.expand.LSQ_G(lat, lon, lmax, norm=4)
            c, *_ = np.linalg.lstsq(g * sw[:, None], v * sw, rcond=None)
            dt = time.perf_counter() - t0
            best, spent = min(best, dt), spent + dt
            if spent > 1.0:
                break
        r = np.maximum(g @ c, 0.0)
        diff = r - v
        e1 = 100.0 * np.sum(w * np.abs(diff)) / np.sum(w * np.abs(v))
        e2 = 100.0 * np.sqrt(np.sum(w * diff * diff) / np.sum(w * v * v))
        cilm = pysh.shio.SHVectorToCilm(c)
        t_eval = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            pysh.expand.MakeGridPoint(cilm, e_lat, e_lon, norm=4)
            t_eval = min(t_eval, time.perf_counter() - t0)
        points.append({
            "quantity": "directional",
            "input": a.name,
            "method": "sh-pyshtools",
            "setting": f"lmax {lmax}",
            "target_ratio": n / k,
            "ratio": n / ncoef,
            "kept": ncoef,
            "bytes": 8 * ncoef,
            "e_l1_percent": float(e1),
            "e_l2_percent": float(e2),
            "xyz_error_percent": None,
            "analysis_secs": best,
            "eval_us": 1e6 * t_eval / a.eval_points,
        })
    with open(a.out, "w") as f:
        json.dump(points, f, indent=1)
    print(f"pyshtools {pysh.__version__}: {len(points)} points for {a.name}", file=sys.stderr)


if __name__ == "__main__":
    main()
