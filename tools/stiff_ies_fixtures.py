#!/usr/bin/env python3
"""Writes the degenerate IES LM-63-2002 fixtures of the stiff suite (tests/data/stiff):

- one_plane_cosine_2002.ies: type C, one horizontal plane (axial symmetry), vertical angles
  0-180 every 5 degrees, I(V) = 1000 cos V below the horizon and 0 above (a Lambertian
  downlight: total flux pi * 1000 lm);
- one_plane_one_angle_2002.ies: type C, one plane and one vertical angle (V = 0, 500 cd);
- all_zero_2002.ies: type C, full symmetry 0-360 every 90 degrees, V 0-180 every 45, every
  candela value 0.

Run from the repository root: python3 tools/stiff_ies_fixtures.py
"""
import math
import os

OUT = os.path.join("tests", "data", "stiff")


def write(name, vertical, horizontal, planes, note):
    lines = [
        "IESNA:LM-63-2002",
        "[TEST] waverad stiff-suite fixture",
        "[MANUFAC] waverad",
        f"[OTHER] {note}",
        "TILT=NONE",
        f"1 -1 1 {len(vertical)} {len(horizontal)} 1 2 0 0 0",
        "1 1 10",
        " ".join(f"{v:g}" for v in vertical),
        " ".join(f"{h:g}" for h in horizontal),
    ]
    for p in planes:
        lines.append(" ".join(f"{c:.6f}" for c in p))
    with open(os.path.join(OUT, name), "w", newline="\n") as f:
        f.write("\n".join(lines) + "\n")


def main():
    os.makedirs(OUT, exist_ok=True)
    v = [5.0 * i for i in range(37)]
    cosine = [1000.0 * math.cos(math.radians(a)) if a < 90.0 else 0.0 for a in v]
    write("one_plane_cosine_2002.ies", v, [0.0], [cosine],
          "one plane, I = 1000 cos V below the horizon")
    write("one_plane_one_angle_2002.ies", [0.0], [0.0], [[500.0]],
          "one plane and one vertical angle")
    vz = [0.0, 45.0, 90.0, 135.0, 180.0]
    hz = [0.0, 90.0, 180.0, 270.0, 360.0]
    write("all_zero_2002.ies", vz, hz, [[0.0] * len(vz) for _ in hz],
          "every candela value is zero")


if __name__ == "__main__":
    main()
