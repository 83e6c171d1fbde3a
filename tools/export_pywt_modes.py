#!/usr/bin/env python3
"""Export PyWavelets `wavedec`/`waverec` for every mode, to the deepest shrinking level.

For a representative basis of each family x every mode of pywt.Modes.modes x length in LENGTHS,
the signal x[i] = sin(0.37 i) + 0.01 i^1.5 + cos(0.01 i^2) (regenerated in the Rust test) is
decomposed with pywt.wavedec at the deepest level whose approximation band is still shorter
than the one before (pywt.dwt_coeff_len), which is past pywt.dwt_max_level for most lengths:
the levels a best-basis search tries. Stored: the band lengths, every coefficient in wavedec
order, and the waverec of the coefficients with every detail band but the coarsest zeroed
(a reconstruction that depends on the synthesis, not only on perfect reconstruction).
Wavelet packets ("packets"): pywt.WaveletPacket leaves of a few pre-order trees, and the
reconstruction from those leaves with the second one zeroed.

Usage: python3 tools/export_pywt_modes.py   (from the repository root; pip install pywavelets)
"""
import json
import math
import os
import warnings

import numpy as np
import pywt

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LENGTHS = [1, 2, 3, 5, 11, 80, 81]
BASES = ["haar", "db2", "db4", "db10", "sym3", "sym8", "coif2", "bior2.2", "bior3.9", "rbio1.5"]


def signal(n):
    return [math.sin(0.37 * i) + 0.01 * i ** 1.5 + math.cos(0.01 * i * i) for i in range(n)]


def shrinking_levels(n, f, mode):
    levels, length = 0, n
    while True:
        nxt = pywt.dwt_coeff_len(length, f, mode)
        if nxt >= length:
            return levels
        length, levels = nxt, levels + 1


# Pre-order packet trees (1 = split, 0 = leaf; low-pass child first), depth <= 3.
PACKET_CODES = ["1100100", "1010100", "111000100", "11001100100"]


def leaf_paths(code):
    """pywt node paths ('a' low-pass, 'd' high-pass) of the leaves of a pre-order code."""
    paths, at = [], 0

    def walk(path):
        nonlocal at
        split = code[at] == "1"
        at += 1
        if split:
            walk(path + "a")
            walk(path + "d")
        else:
            paths.append(path)
    walk("")
    assert at == len(code)
    return paths


def main():
    warnings.simplefilter("ignore")
    cases = []
    for name in BASES:
        w = pywt.Wavelet(name)
        for mode in pywt.Modes.modes:
            for n in LENGTHS:
                level = max(shrinking_levels(n, w.dec_len, mode), 1)
                try:
                    coeffs = pywt.wavedec(signal(n), w, mode=mode, level=level)
                except ValueError:
                    continue  # pywt refuses one sample in reflect and antireflect modes
                partial = [coeffs[0], coeffs[1]] + [np.zeros_like(c) for c in coeffs[2:]]
                rec = pywt.waverec(partial, w, mode=mode)[:n]
                cases.append({"basis": name, "mode": mode, "n": n, "level": level,
                              "lens": [len(c) for c in coeffs],
                              "coeffs": [float(f"{v:.17g}") for c in coeffs for v in c],
                              "coarse_rec": [float(f"{v:.17g}") for v in rec]})
    packets = []
    for name in ["db2", "sym4", "bior2.2", "coif1"]:
        for mode in ["periodization", "symmetric", "smooth", "reflect", "antisymmetric"]:
            for n in [40, 81]:
                for code in PACKET_CODES:
                    wp = pywt.WaveletPacket(signal(n), name, mode=mode, maxlevel=3)
                    paths = leaf_paths(code)
                    leaves = [wp[p].data.copy() for p in paths]
                    # Zero the second leaf and reconstruct from the leaves alone.
                    wp[paths[1]].data = np.zeros_like(leaves[1])
                    rec = wp.reconstruct(update=False)[:n]
                    packets.append({"basis": name, "mode": mode, "n": n, "code": code,
                                    "paths": paths,
                                    "coeffs": [float(f"{v:.17g}") for c in leaves for v in c],
                                    "rec_without_second": [float(f"{v:.17g}") for v in rec]})
    out = {"pywavelets_version": pywt.__version__,
           "signal": "sin(0.37 i) + 0.01 i^1.5 + cos(0.01 i^2)", "cases": cases,
           "packets": packets}
    with open(os.path.join(ROOT, "tests/data/pywt_wavedec_modes.json"), "w") as f:
        json.dump(out, f, separators=(",", ":"))
    print(len(cases), "cases")


if __name__ == "__main__":
    main()
