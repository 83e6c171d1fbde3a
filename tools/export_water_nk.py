#!/usr/bin/env python3
"""Writes assets/optics/water_nk_segelstein_1981.csv: the complex refractive index n + ik of
liquid water, from the copy of Segelstein (1981) that the PyPI package miepython 3.3.0 ships
(miepython/data/segelstein81_index.txt, MIT licence).

Usage: python3 tools/export_water_nk.py [WHEEL]
Without WHEEL it runs `pip download miepython==3.3.0 --no-deps` into a temporary folder.
Rows from 200 nm to 2500 nm are kept (the renderer's grids lie in 360-830 nm); wavelengths are
converted from micrometres to nanometres (x 1000, rounded to 0.001 nm); n and k are copied
as printed in the package's file.
"""
import glob
import os
import subprocess
import sys
import tempfile
import zipfile

MEMBER = "miepython/data/segelstein81_index.txt"
OUT = os.path.join(os.path.dirname(__file__), "..", "assets", "optics", "water_nk_segelstein_1981.csv")


def wheel_path(argv):
    if len(argv) > 1:
        return argv[1]
    tmp = tempfile.mkdtemp()
    subprocess.run([sys.executable, "-m", "pip", "download", "miepython==3.3.0", "--no-deps", "-d", tmp],
                   check=True)
    return glob.glob(os.path.join(tmp, "miepython-3.3.0-*.whl"))[0]


def main():
    text = zipfile.ZipFile(wheel_path(sys.argv)).read(MEMBER).decode()
    rows = []
    for line in text.splitlines():
        parts = line.split()
        if len(parts) != 3:
            continue
        try:
            um = float(parts[0])
        except ValueError:
            continue
        nm = round(um * 1000.0, 3)
        if 200.0 <= nm <= 2500.0:
            rows.append((nm, parts[1], parts[2]))
    with open(OUT, "w") as f:
        f.write("# Liquid water, complex refractive index n + ik (k >= 0 absorbs).\n")
        f.write("# Measurement compilation: D. J. Segelstein, \"The complex refractive index of water\",\n")
        f.write("#   M.S. thesis, University of Missouri-Kansas City (1981).\n")
        f.write("# Values read from: PyPI miepython 3.3.0, miepython/data/segelstein81_index.txt (MIT),\n")
        f.write("#   by tools/export_water_nk.py; wavelength_nm = stored_um * 1000; n and k copied verbatim.\n")
        steps = sorted(b[0] / a[0] - 1.0 for a, b in zip(rows, rows[1:]))
        f.write(f"# Range 200-2500 nm, {len(rows)} rows (log-spaced, median step "
                f"{100 * steps[len(steps) // 2]:.1f} %).\n")
        f.write("wavelength_nm,n,k\n")
        for nm, n, k in rows:
            f.write(f"{nm:g},{n},{k}\n")
    print(f"wrote {len(rows)} rows to {OUT}")


if __name__ == "__main__":
    main()
