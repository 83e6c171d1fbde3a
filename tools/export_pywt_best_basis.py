#!/usr/bin/env python3
"""An exhaustive PyWavelets best-basis search, the peer of `waverad spectrum compress --basis auto`.

For each of the 24 ColorChecker N Ohta patches (reflectances, seen under D65) and the 20 shipped
CIE illuminants (emitters), sampled at 380:775:5 nm (80 samples, the shipped 5 nm tables as they
are), and for N = 4, 8 and 16 kept coefficients: every discrete wavelet of pywt.wavelist but
dmey x every mode of pywt.Modes.modes x every level from 1 to the last one that still shrinks the
approximation (pywt.dwt_coeff_len) is tried. Each candidate keeps its N coefficients of largest
magnitude (pywt.wavedec, then pywt.waverec of the rest zeroed), as a PyWavelets user would. The
winner under each criterion is stored with its reconstruction:

  l2      e(L2) = ||s' - s|| / ||s||, in percent;
  xyz     the relative Euclidean XYZ error, in percent (CIE 1931 2 deg, summed at 5 nm over the
          ASTM E308 range 360-780 nm, the spectrum held constant past its ends, as waverad does);
  de2000  CIEDE2000 (colour.delta_E, method "CIE 2000"): a reflectance under D65 against the
          D65 white, an emitter normalised to its own white (Y = 100).

The Rust test (tests/best_basis_peer.rs) recomputes every criterion of the stored reconstructions
with waverad's colour functions and requires waverad's search to be at or below them.

Usage: python3 tools/export_pywt_best_basis.py   (pip install pywavelets colour-science numpy)
"""
import csv
import json
import os
import warnings

import colour
import numpy as np
import pywt

from export_pywt_modes import shrinking_levels  # tools/, beside this script

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GRID = np.arange(380, 776, 5)
PRACTICE = np.arange(360, 781, 5)  # ASTM E308 practice range
KEEP = [4, 8, 16]


def read_columns(path, grid=GRID):
    with open(path) as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    table = {float(r[0]): [float(v) for v in r[1:]] for r in body}
    return header[1:], np.array([table[float(w)] for w in grid])


def extension():
    """The matrix holding an 80-sample spectrum constant past its ends over PRACTICE."""
    e = np.zeros((len(PRACTICE), len(GRID)))
    for i, w in enumerate(PRACTICE):
        e[i, int(np.clip((w - GRID[0]) // 5, 0, len(GRID) - 1))] = 1.0
    return e


def spectra():
    names, cc = read_columns(os.path.join(ROOT, "assets/reflectances/colorchecker_n_ohta.csv"))
    out = [(f"cc:{n}", "reflectance", cc[:, i]) for i, n in enumerate(names)]
    ill_dir = os.path.join(ROOT, "assets/cie/illuminants")
    for f in sorted(os.listdir(ill_dir)):
        _, v = read_columns(os.path.join(ill_dir, f))
        out.append((f"cie:{f[:-4]}", "emitter", v[:, 0]))
    return out


def main():
    warnings.simplefilter("ignore")
    _, cmf = read_columns(os.path.join(ROOT, "assets/cie/cmf_cie1931_2deg.csv"), PRACTICE)
    _, d65 = read_columns(os.path.join(ROOT, "assets/cie/illuminants/D65.csv"), PRACTICE)
    d65 = d65[:, 0]
    ext = extension()
    wavelets = [w for w in pywt.wavelist(kind="discrete") if w != "dmey"]
    cases = []
    for name, kind, s in spectra():
        n = len(s)
        if kind == "reflectance":
            k = 100.0 / (d65 @ cmf[:, 1])
            practice = (d65[:, None] * cmf) * k
        else:
            practice = cmf * (100.0 / cmf[:, 1].sum())
        weight = ext.T @ practice  # 80 x 3: XYZ = s @ weight
        xyz_ref = s @ weight
        scale = 1.0 if kind == "reflectance" else 100.0 / xyz_ref[1]
        white = practice.sum(axis=0) if kind == "reflectance" else xyz_ref * scale
        lab_ref = colour.XYZ_to_Lab(xyz_ref * scale / 100.0, colour.XYZ_to_xy(white / 100.0))
        labels, recs = {N: [] for N in KEEP}, {N: [] for N in KEEP}
        for wname in wavelets:
            w = pywt.Wavelet(wname)
            for mode in pywt.Modes.modes:
                for level in range(1, max(shrinking_levels(n, w.dec_len, mode), 1) + 1):
                    coeffs = pywt.wavedec(s, w, mode=mode, level=level)
                    flat, slices = pywt.coeffs_to_array(coeffs)
                    order = np.argsort(-np.abs(flat), kind="stable")
                    for N in KEEP:
                        kept = np.zeros_like(flat)
                        kept[order[:N]] = flat[order[:N]]
                        c = pywt.array_to_coeffs(kept, slices, output_format="wavedec")
                        recs[N].append(pywt.waverec(c, w, mode=mode)[:n])
                        labels[N].append((wname, mode, level))
        for N in KEEP:
            r = np.array(recs[N])
            e_l2 = 100.0 * np.linalg.norm(r - s, axis=1) / np.linalg.norm(s)
            xyz = r @ weight
            e_xyz = 100.0 * np.linalg.norm(xyz - xyz_ref, axis=1) / np.linalg.norm(xyz_ref)
            lab = colour.XYZ_to_Lab(xyz * scale / 100.0, colour.XYZ_to_xy(white / 100.0))
            de = colour.delta_E(lab, np.broadcast_to(lab_ref, lab.shape), method="CIE 2000")
            for criterion, values in [("l2", e_l2), ("xyz", e_xyz), ("de2000", de)]:
                i = int(np.argmin(values))
                wname, mode, level = labels[N][i]
                cases.append({"spectrum": name, "kind": kind, "keep": N, "criterion": criterion,
                              "basis": wname, "mode": mode, "level": level,
                              "value": float(values[i]), "candidates": len(values),
                              "reconstruction": [float(f"{v:.12g}") for v in r[i]]})
        print(name, [f"{c['criterion']}/{c['keep']}: {c['value']:.4g}" for c in cases[-9:]],
              flush=True)
    out = {"pywavelets_version": pywt.__version__, "colour_version": colour.__version__,
           "grid": "380:775:5",
           "spectra": {name: [float(v) for v in s] for name, _, s in spectra()},
           "cases": cases}
    with open(os.path.join(ROOT, "tests/data/pywt_best_basis.json"), "w") as f:
        json.dump(out, f, separators=(",", ":"))
    print(len(cases), "cases")


if __name__ == "__main__":
    main()
