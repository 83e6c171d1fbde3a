#!/usr/bin/env python3
"""An independent reader of waverad `.wvr` assets, written from docs/FORMAT.md alone.

It uses numpy and, for the version-2 payload's entropy coding, the `zstandard` package; no
Rust and not the waverad package. It is the check that the format document is enough to read
and evaluate an asset (python/tests/test_format.py compares it with the Rust values).

What it reads: the container (magic, version, header, payload, CRC-32), version-1 spectrum
payloads and version-2 zstd payloads (structure and values streams, quantised or f32). What it
evaluates: spectra, and directional quantities whose directional spaces are spherical Haar
on triangles (`hemisphere`/`sphere`) with a wavelength space of a 1D PyWavelets wavelet in any
of the nine modes (or a monochrome quantity). Anything else (vertex bases, μ-only angle
spaces, the sRGB atoms, wavelet packets) is refused by name.

    python3 tools/wvr_reader.py ASSET.wvr --wi THETA,PHI [--wo THETA,PHI]
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import struct
import zlib

import numpy as np

# The filter table docs/FORMAT.md names: PyWavelets' dec_lo and rec_lo per wavelet.
FILTERS = pathlib.Path(__file__).resolve().parents[1] / "core/src/wavelet/pywt_filters.in"


class FormatError(ValueError):
    """The file does not follow docs/FORMAT.md."""


# --- container --------------------------------------------------------------------------


def read_container(data: bytes) -> tuple[dict, bytes, int]:
    if len(data) < 28 or data[:8] != b"WAVERAD\0":
        raise FormatError("not a waverad asset (magic)")
    version, _reserved, hlen = struct.unpack_from("<HHI", data, 8)
    if version not in (1, 2):
        raise FormatError(f"format version {version}")
    header = json.loads(data[16 : 16 + hlen].decode("utf-8"))
    (plen,) = struct.unpack_from("<Q", data, 16 + hlen)
    start = 24 + hlen
    payload = data[start : start + plen]
    if start + plen + 4 != len(data):
        raise FormatError("lengths do not match the file")
    (crc,) = struct.unpack_from("<I", data, start + plen)
    if zlib.crc32(data[: start + plen]) & 0xFFFFFFFF != crc:
        raise FormatError("checksum mismatch")
    return header, payload, version


def varint(buf: bytes, pos: int) -> tuple[int, int]:
    v, shift = 0, 0
    while True:
        b = buf[pos]
        pos += 1
        v |= (b & 0x7F) << shift
        if b < 0x80:
            return v, pos
        shift += 7


# --- the kept-coefficient tree ------------------------------------------------------------


def decode_tree(raw: bytes, depth: int, spectral: bool, step: float | None):
    """The v2 payload as nested dicts {index: inner} over `depth` directional spaces, leaves
    {index: value} (spectral) or a float (monochrome)."""
    slen, pos = varint(raw, 0)
    structure, values = raw[pos : pos + slen], raw[pos + slen :]
    sp, vp = 0, 0

    def value() -> float:
        nonlocal vp
        if step is None:
            (v,) = struct.unpack_from("<f", values, vp)
            vp += 4
            return float(v)
        z, vp = varint(values, vp)
        return ((z >> 1) ^ -(z & 1)) * step

    def indices() -> list[int]:
        nonlocal sp
        count, sp = varint(structure, sp)
        out, prev = [], -1
        for _ in range(count):
            gap, sp = varint(structure, sp)
            prev += gap + 1
            out.append(prev)
        return out

    # Values follow the whole structure, in structure order: read the structure first.
    def node(d: int):
        nonlocal sp
        if d == depth:
            return indices() if spectral else None
        count, sp = varint(structure, sp)
        kids, prev = {}, -1
        for _ in range(count):
            gap, sp = varint(structure, sp)
            prev += gap + 1
            kids[prev] = node(d + 1)
        return kids

    shape = node(0)

    def fill(n, d: int):
        if d == depth:
            return {i: value() for i in n} if spectral else value()
        return {k: fill(v, d + 1) for k, v in n.items()}

    return fill(shape, 0)


# --- the octahedral subdivision and spherical Haar (docs/FORMAT.md, DESIGN §2, §3.2) -------


def base_triangle(b: int) -> list[np.ndarray]:
    sx = -1.0 if b & 1 else 1.0
    sy = -1.0 if b & 2 else 1.0
    sz = -1.0 if b & 4 else 1.0
    x, y, z = np.array([sx, 0, 0.0]), np.array([0, sy, 0.0]), np.array([0, 0, sz])
    return [x, y, z] if sx * sy * sz > 0 else [y, x, z]


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def children(t):
    a, b, c = t
    m01, m12, m20 = unit(a + b), unit(b + c), unit(c + a)
    return [[a, m01, m20], [m01, b, m12], [m20, m12, c], [m12, m20, m01]]


def solid_angle(t) -> float:
    a, b, c = t
    num = abs(np.dot(a, np.cross(b, c)))
    den = 1 + np.dot(a, b) + np.dot(b, c) + np.dot(c, a)
    return 2 * math.atan2(num, den)


def child_containing(t, d: np.ndarray) -> int:
    a, b, c = t
    m01, m12, m20 = unit(a + b), unit(b + c), unit(c + a)
    if np.dot(np.cross(m01, m20), d) > 0:
        return 0
    if np.dot(np.cross(m12, m01), d) > 0:
        return 1
    if np.dot(np.cross(m20, m12), d) > 0:
        return 2
    return 3


def householder(areas: list[float]) -> np.ndarray:
    u = np.sqrt(np.array(areas)) / math.sqrt(sum(areas))
    v = u - np.array([1.0, 0, 0, 0])
    return np.eye(4) - np.outer(v, v) / (1 - u[0])


def haar_path(d: np.ndarray, domain: str, level: int) -> dict[int, float] | None:
    """{coefficient index: weight} of the Haar path of direction d; None outside."""
    d = unit(np.asarray(d, dtype=float))
    if domain == "hemisphere" and (d[2] < 0 or (d[2] == 0 and math.copysign(1, d[2]) < 0)):
        return None
    nb = 8 if domain == "sphere" else 4
    b = (d[0] < 0 or (d[0] == 0 and math.copysign(1, d[0]) < 0)) \
        | (d[1] < 0 or (d[1] == 0 and math.copysign(1, d[1]) < 0)) << 1 \
        | (d[2] < 0 or (d[2] == 0 and math.copysign(1, d[2]) < 0)) << 2
    t = base_triangle(b)
    index = b
    steps = []  # (parent index at level l, child digit, H)
    for _ in range(level):
        kids = children(t)
        c = child_containing(t, d)
        steps.append((index, c, householder([solid_angle(k) for k in kids])))
        index = index * 4 + c
        t = kids[c]
    g = 1.0 / math.sqrt(solid_angle(t))
    out: dict[int, float] = {}
    for l in range(level - 1, -1, -1):
        p, c, h = steps[l]
        # Parent p (its id at level l) has its wavelets after the B scaling coefficients and
        # the three wavelets of each of the B(4^l - 1)/3 parents of coarser levels.
        base = nb + 3 * (nb * (4**l - 1) // 3 + p)
        for j in range(3):
            out[base + j] = g * h[c, j + 1]
        g *= h[c, 0]
    out[b] = g
    return out


# --- the 1D synthesis over wavelength (DESIGN §3.1) ----------------------------------------


def filters(name: str) -> tuple[np.ndarray, np.ndarray]:
    """rec_lo and rec_hi of a PyWavelets wavelet: rec_hi[k] = (-1)^k dec_lo[k]."""
    lines = [l for l in FILTERS.read_text().splitlines() if not l.startswith("#")]
    for i in range(0, len(lines), 3):
        if lines[i].split("\t")[0] == name:
            dec_lo = np.array([float(x) for x in lines[i + 1].split()])
            rec_lo = np.array([float(x) for x in lines[i + 2].split()])
            return rec_lo, dec_lo * (-1.0) ** np.arange(len(dec_lo))
    raise FormatError(f"wavelet {name!r} is not in {FILTERS.name}")


def band_lengths(n: int, level: int, mode: str, f: int) -> list[int]:
    """Signal lengths n_0 = n, n_1, …, n_level."""
    lens = [n]
    for _ in range(level):
        m = lens[-1]
        lens.append((m + 1) // 2 if mode == "periodization" else (m + f - 1) // 2)
    return lens


def synthesize(coeffs: np.ndarray, n: int, basis: str, mode: str, level: int) -> np.ndarray:
    if level == 0:
        return coeffs[:n].copy()
    lo, hi = filters(basis)
    f = len(lo)
    lens = band_lengths(n, level, mode, f)
    a = coeffs[: lens[level]]
    pos = lens[level]
    for l in range(level, 0, -1):
        k = lens[l]
        d = coeffs[pos : pos + k]
        pos += k
        m = lens[l - 1]
        if mode == "periodization":
            period = np.zeros(2 * k)
            off = f - 1 - f // 2
            for o in range(k):
                for j in range(f):
                    t = (2 * o + j - off) % (2 * k)
                    period[t] += lo[j] * a[o] + hi[j] * d[o]
            a = period[:m]
        else:
            # One "valid" up-sampling convolution: out[2p + r] = Σ_q f[2(F/2−1−q) + r] c[p + q].
            h = f // 2
            out = np.zeros(m)
            for t in range(m):
                p, r = divmod(t, 2)
                for q in range(h):
                    if p + q < k:
                        j = 2 * (h - 1 - q) + r
                        out[t] += lo[j] * a[p + q] + hi[j] * d[p + q]
            a = out
    return a


# --- the asset ------------------------------------------------------------------------------


class Asset:
    def __init__(self, data: bytes):
        self.header, payload, self.version = read_container(data)
        h = self.header
        self.grid = h.get("grid")
        self.spectral = h.get("spectral")
        self.directional = h.get("directional", [])
        for s in h.get("spaces", []):
            if s["space"] in ("hemisphere", "sphere") and (s["support"], s["basis"]) != (
                "triangles", "haar"):
                raise FormatError(f"space {s}: this reader evaluates spherical Haar only")
            if s["space"] == "angle":
                raise FormatError("μ-only angle spaces are not read by this reader")
            if s["space"] == "wavelength" and s["support"] != "samples":
                raise FormatError(f"wavelength support {s['support']!r} is not read")
        if self.spectral and self.spectral["basis"].startswith("wp:"):
            raise FormatError("wavelet packets are not read by this reader")
        if h.get("codec") == "zstd":
            import zstandard

            raw = zstandard.ZstdDecompressor().decompress(payload)
            self.tree = decode_tree(raw, len(self.directional), self.spectral is not None,
                                    h.get("quantisation_step"))
        elif not self.directional:
            # Version-1 spectrum: count u16, then (index u16, value f32) pairs.
            (count,) = struct.unpack_from("<H", payload, 0)
            self.tree = {}
            for i in range(count):
                idx, val = struct.unpack_from("<Hf", payload, 2 + 6 * i)
                self.tree[idx] = float(val)
        else:
            raise FormatError("version-1 directional payloads are not read by this reader")

    def coeff_len(self) -> int:
        s = self.spectral
        n = self.grid["len"]
        if s["level"] == 0:
            return n
        f = len(filters(s["basis"])[0])
        lens = band_lengths(n, s["level"], s["mode"], f)
        return lens[-1] + sum(lens[1:])

    def _finish(self, acc: dict[int, float]) -> np.ndarray:
        if self.spectral is None:
            return np.array([max(acc.get(0, 0.0), 0.0)])
        c = np.zeros(self.coeff_len())
        for i, v in acc.items():
            c[i] = v
        s = self.spectral
        return np.maximum(synthesize(c, self.grid["len"], s["basis"], s["mode"], s["level"]), 0)

    def spectrum(self) -> np.ndarray:
        return self._finish(self.tree)

    def eval(self, *dirs) -> np.ndarray:
        """Clamped values at one direction per directional space, outer first."""
        paths = []
        for d, space in zip(dirs, self.directional):
            p = haar_path(np.asarray(d, float), space["domain"], space["level"])
            if p is None:
                return self._finish({})
            paths.append(p)
        acc: dict[int, float] = {}
        scale = self.header["scale"]

        def walk(node, depth: int, w: float):
            for idx, wt in paths[depth].items():
                inner = node.get(idx)
                if inner is None:
                    continue
                if depth + 1 == len(paths):
                    if self.spectral is None:
                        acc[0] = acc.get(0, 0.0) + w * wt * inner
                    else:
                        for k, v in inner.items():
                            acc[k] = acc.get(k, 0.0) + w * wt * v
                else:
                    walk(inner, depth + 1, w * wt)

        walk(self.tree, 0, scale)
        return self._finish(acc)


def read(path) -> Asset:
    return Asset(pathlib.Path(path).read_bytes())


def _angles(s: str) -> np.ndarray:
    t, p = (math.radians(float(x)) for x in s.split(","))
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("asset")
    ap.add_argument("--wi")
    ap.add_argument("--wo")
    a = ap.parse_args()
    asset = read(a.asset)
    dirs = [_angles(x) for x in (a.wi, a.wo) if x]
    values = asset.eval(*dirs) if asset.directional else asset.spectrum()
    g = asset.grid
    for i, v in enumerate(values):
        print(f"{g['start_nm'] + i * g['step_nm'] if g else 0},{v}")


if __name__ == "__main__":
    main()
