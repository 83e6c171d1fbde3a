"""XYZ images for the Mitsuba comparison: OpenEXR in and out (through Mitsuba's Bitmap, which
needs no system OpenEXR library) and the CIEDE2000 convention of issue 6.

ΔE convention: CIELAB from the raw XYZ with the CIE 1931 2° D65 white point (x, y) =
(0.3127, 0.3290) scaled to Yn = 1 (colour-science's `XYZ_to_Lab` with that illuminant), then
colour-science's `delta_E(method="CIE 2000")` per pixel.
"""

import pathlib
import warnings

import numpy as np


def write_exr(path, xyz):
    """Write an H×W×3 XYZ array as float32 OpenEXR with channels X, Y, Z, atomically (a
    temporary file in the same folder, then a rename)."""
    import mitsuba as mi

    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    bmp = mi.Bitmap(np.ascontiguousarray(xyz, dtype=np.float32), mi.Bitmap.PixelFormat.XYZ)
    bmp.write(str(tmp))
    tmp.replace(path)


def read_exr(path):
    """Read an OpenEXR image with channels X, Y, Z (any order) as an H×W×3 float64 array."""
    import mitsuba as mi

    bmp = mi.Bitmap(str(path))
    names = [f.name for f in bmp.struct_()]
    arr = np.array(bmp, dtype=np.float64)
    if arr.ndim == 2:
        arr = arr[:, :, None]
    try:
        idx = [names.index(c) for c in ("X", "Y", "Z")]
    except ValueError:
        raise ValueError(f"{path}: expected channels X, Y, Z, found {names}") from None
    return arr[:, :, idx]


def delta_e2000(xyz_a, xyz_b):
    """Per-pixel CIEDE2000 between two XYZ images (the convention in the module doc)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour

        white = colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]
        lab_a = colour.XYZ_to_Lab(np.asarray(xyz_a, float), white)
        lab_b = colour.XYZ_to_Lab(np.asarray(xyz_b, float), white)
        return colour.delta_E(lab_a, lab_b, method="CIE 2000")
