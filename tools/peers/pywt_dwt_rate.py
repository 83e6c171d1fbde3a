#!/usr/bin/env python3
"""PyWavelets peer of `waverad bench all`: decomposition + reconstruction throughput of a batch
of spectra, one thread, in PyWavelets' fastest form (wavedec/waverec of the whole 2D batch
along axis -1, the loop over rows in C). The same work as `waverad bench dwt`.

Usage: python3 tools/peers/pywt_dwt_rate.py --bases haar,db4,bior4.4 [--count 100000]
           [--samples 80] [--level 3] [--mode periodization]      (pip install pywavelets)
Prints JSON {"pywt_version": ..., "rates": {basis: spectra per second}} on stdout.
"""
import argparse
import json
import os
import sys
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
try:
    import numpy as np
    import pywt
except ImportError as e:
    sys.exit(f"PyWavelets is not installed ({e}); pip install pywavelets")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--bases", required=True)
    ap.add_argument("--count", type=int, default=100_000)
    ap.add_argument("--samples", type=int, default=80)
    ap.add_argument("--level", type=int, default=3)
    ap.add_argument("--mode", default="periodization")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    data = np.random.default_rng(1).random((a.count, a.samples))
    rates = {}
    for b in a.bases.split(","):
        w = pywt.Wavelet(b)
        best = float("inf")
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            c = pywt.wavedec(data, w, mode=a.mode, level=a.level, axis=-1)
            pywt.waverec(c, w, mode=a.mode, axis=-1)
            best = min(best, time.perf_counter() - t0)
        rates[b] = a.count / best
    print(json.dumps({"pywt_version": pywt.__version__, "rates": rates}))


if __name__ == "__main__":
    main()
