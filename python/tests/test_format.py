"""docs/FORMAT.md is enough to read an asset: the independent reader (tools/wvr_reader.py,
numpy and zstandard, no Rust) decodes assets and evaluates them to the Rust values."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import waverad
from conftest import ASSETS, ROOT

pytest.importorskip("zstandard")
sys.path.insert(0, str(ROOT / "tools"))
import wvr_reader  # noqa: E402


def directions(rng, n, hemisphere):
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    if hemisphere:
        d[:, 2] = np.abs(d[:, 2])
    return d


CASES = [
    ("ggx:gold:alpha=0.3", "brdf", dict(level=3, ratio=20.0, source_samples=0)),
    ("plastic:color=cc:red:ks=0.2:n=60", "brdf",
     dict(level=2, grid="400:700:10", basis="db3", mode="periodization", ratio=12.0,
          source_samples=0)),
    ("plastic:color=0.5", "brdf",
     dict(level=2, grid="400:700:20", basis="bior2.2", mode="symmetric", ratio=10.0,
          source_samples=0)),
    (str(ASSETS / "luminaires" / "waverad_spot.ies"), "edf", dict(level=4, ratio=20.0)),
    ("hg:g=0.7", "phase", dict(level=3, ratio=16.0)),
]


@pytest.mark.parametrize("input,kind,opts", CASES, ids=[c[0][-20:] for c in CASES])
def test_the_independent_reader_evaluates_to_the_rust_values(input, kind, opts, rng):
    asset, _ = waverad.compress(input, kind, timing_evals=0, **opts)
    mine = wvr_reader.Asset(asset.to_bytes())
    assert mine.header == asset.header
    hemi = kind == "brdf"
    a = directions(rng, 12, hemi)
    b = directions(rng, 12, hemi)
    if asset.directional_spaces == 2:
        want = asset.eval(a, b)
        got = np.stack([mine.eval(x, y) for x, y in zip(a, b)])
    else:
        want = asset.eval(a)
        got = np.stack([mine.eval(x) for x in a])
    scale = np.abs(want).max()
    assert scale > 0
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-6 * scale)


def test_the_independent_reader_reads_a_spectrum_and_checks_the_container():
    asset, _ = waverad.compress("cie:D65", "spectrum", ratio=4.0)
    mine = wvr_reader.Asset(asset.to_bytes())
    np.testing.assert_allclose(mine.spectrum(), asset.spectrum(), rtol=1e-6,
                               atol=1e-6 * asset.spectrum().max())
    data = bytearray(asset.to_bytes())
    data[-5] ^= 1
    with pytest.raises(wvr_reader.FormatError, match="checksum"):
        wvr_reader.Asset(bytes(data))
