#!/usr/bin/env python3
"""PyWavelets peer of `waverad report time`: the same spectra, compressed by keeping the N
largest wavelet coefficients, with e(L1)/e(L2) against time.

Input: peer_spectra.json written by `waverad report time` (the spectra resampled on its grid).
For each spectrum, basis, level and ratio r: N = max(1, round(n / r)) coefficients are kept,
the N largest |c| of pywt.wavedec(x, basis, mode="periodization", level) (the plain
PyWavelets practice; for orthogonal bases in periodization this is also the L2-optimal
choice), the others zeroed, and pywt.waverec reconstructs. Errors as DESIGN 3.5.

Times, one thread, mean over at least 200 runs: analysis = wavedec + selection of the kept
coefficients; evaluation = waverec of one spectrum from its (zeroed) coefficient arrays
(what waverad's eval_us measures: one spectrum's reconstruction).

Usage: python3 tools/peers/pywt_spectra.py --input peer_spectra.json --ratios 2,4,8
           --bases haar,db4 --levels 2,3 --out peer_pywavelets.json   (pip install pywavelets)
Writes a JSON list of points shaped like waverad::tradeoff::TradeoffPoint.
"""
import argparse
import json
import os
import sys
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
try:
    import numpy as np
    import pywt
except ImportError as e:
    sys.exit(f"PyWavelets is not installed ({e}); pip install pywavelets")


def mean_time(f, min_runs=200, min_secs=0.02):
    runs, t0 = 0, time.perf_counter()
    while runs < min_runs or time.perf_counter() - t0 < min_secs:
        f()
        runs += 1
    return (time.perf_counter() - t0) / runs


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--input", required=True)
    ap.add_argument("--ratios", required=True)
    ap.add_argument("--bases", required=True)
    ap.add_argument("--levels", required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    # Levels deeper than pywt.dwt_max_level are fine in periodization; waverad accepts them.
    warnings.simplefilter("ignore", UserWarning)
    with open(a.input) as f:
        data = json.load(f)
    ratios = [float(r) for r in a.ratios.split(",")]
    levels = [int(v) for v in a.levels.split(",")]
    points = []
    for s in data["spectra"]:
        x = np.asarray(s["values"], dtype=np.float64)
        n = len(x)
        for b in a.bases.split(","):
            w = pywt.Wavelet(b)
            for level in levels:
                for r in ratios:
                    keep = max(1, round(n / r))

                    def analyse():
                        cs = pywt.wavedec(x, w, mode="periodization", level=level)
                        flat, slices = pywt.coeffs_to_array(cs)
                        kept = np.zeros_like(flat)
                        if keep >= flat.size:
                            kept[:] = flat
                        else:
                            idx = np.argpartition(np.abs(flat), flat.size - keep)[flat.size - keep:]
                            kept[idx] = flat[idx]
                        return pywt.array_to_coeffs(kept, slices, output_format="wavedec")

                    sparse = analyse()
                    rec = pywt.waverec(sparse, w, mode="periodization")[:n]
                    diff = rec - x
                    e1 = 100.0 * np.sum(np.abs(diff)) / np.sum(np.abs(x))
                    e2 = 100.0 * np.sqrt(np.sum(diff * diff) / np.sum(x * x))
                    t_an = mean_time(analyse)
                    t_ev = mean_time(lambda: pywt.waverec(sparse, w, mode="periodization"))
                    total = sum(c.size for c in sparse)
                    points.append({
                        "quantity": "spectrum",
                        "input": s["input"],
                        "method": "pywavelets",
                        "setting": f"{b} periodization L{level}",
                        "target_ratio": r,
                        "ratio": n / min(keep, total),
                        "kept": min(keep, total),
                        "bytes": None,
                        "e_l1_percent": float(e1),
                        "e_l2_percent": float(e2),
                        "xyz_error_percent": None,
                        "analysis_secs": t_an,
                        "eval_us": 1e6 * t_ev,
                    })
    with open(a.out, "w") as f:
        json.dump(points, f, indent=1)
    print(f"PyWavelets {pywt.__version__}: {len(points)} points", file=sys.stderr)


if __name__ == "__main__":
    main()
