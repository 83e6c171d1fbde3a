"""The package against the command line (same inputs, same JSON numbers), round trips, the
vectorised evaluation and sampling, and bad input raising WaveradError."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

import waverad
from conftest import ASSETS, ROOT, cli_json, run_cli

DOWNLIGHT = ASSETS / "luminaires" / "waverad_downlight.ies"

# Timings differ between runs, and the asset's header records how it was made (the command
# line's argv, or the Python call), so its size differs by that text: every other key of the
# report must be equal, and the payloads are compared byte for byte below.
TIMES = {"tabulate_secs", "transform_secs", "analysis_secs", "eval_us", "bytes_written"}

CASES = [
    # (input, kind, python options, command-line options)
    (
        "ggx:gold:alpha=0.3",
        "brdf",
        dict(level=2, grid="400:700:20", ratio=8.0),
        ["--level", "2", "--grid", "400:700:20", "--ratio", "8"],
    ),
    (
        "hg:g=0.8",
        "phase",
        dict(level=3, ratio=16.0),
        ["--level", "3", "--ratio", "16"],
    ),
    (
        str(DOWNLIGHT),
        "edf",
        dict(level=3, grid="400:700:10", ratio=20.0, spd="3000K"),
        ["--level", "3", "--grid", "400:700:10", "--ratio", "20", "--spd", "3000K"],
    ),
    (
        "fog",
        "phase",
        dict(angle_level=7, grid="400:700:20", ratio=16.0),
        ["--angle-level", "7", "--grid", "400:700:20", "--ratio", "16"],
    ),
    (
        "plastic:color=0.4:ks=0.2",
        "brdf",
        dict(level=2, grid="400:700:25", eps_in=0.01, eps_out=0.02, eps_spec=0.05,
             adaptive=True),
        ["--level", "2", "--grid", "400:700:25", "--eps-in", "0.01", "--eps-out", "0.02",
         "--eps-spec", "0.05", "--adaptive"],
    ),
]


def same(a, b, path="") -> None:
    """Equal JSON values (floats to the last bit, NaN equal to NaN/null)."""
    if isinstance(a, dict):
        assert set(a) == set(b), f"{path}: keys {sorted(set(a) ^ set(b))}"
        for k in a:
            if k not in TIMES:
                same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{path}[{i}]")
    elif isinstance(a, float) and math.isnan(a):
        assert b is None or (isinstance(b, float) and math.isnan(b)), path
    else:
        assert a == b, f"{path}: {a!r} != {b!r}"


@pytest.mark.parametrize("input,kind,py,cli", CASES, ids=[c[0][-24:] for c in CASES])
def test_compress_reports_what_the_command_line_reports(input, kind, py, cli, tmp_path):
    out = tmp_path / "cli.wvr"
    want = cli_json("compress", input, "--kind", kind, *cli, "--timing-evals", "0",
                    "--source-samples", "0", "--json", "-o", str(out))
    asset, got = waverad.compress(input, kind, timing_evals=0, source_samples=0, **py)
    same(got, want)
    # The same coefficients: the payloads are equal (the headers differ only in how the
    # asset was made).
    cli_asset = waverad.read(out)
    same(cli_asset.stats, asset.stats)
    assert cli_asset.header["spaces"] == asset.header["spaces"]
    assert got["bytes_written"] == len(asset.to_bytes())
    assert want["bytes_written"] == out.stat().st_size
    sys.path.insert(0, str(ROOT / "tools"))
    import wvr_reader

    _, mine, _ = wvr_reader.read_container(asset.to_bytes())
    _, theirs, _ = wvr_reader.read_container(out.read_bytes())
    assert mine == theirs


def test_spectrum_from_an_array_matches_the_command_line_on_the_same_file(tmp_path):
    wl = np.arange(380.0, 781.0, 5.0)
    values = 0.2 + 0.6 / (1 + np.exp(-(wl - 560.0) / 18.0))  # a smooth orange reflectance
    csv = tmp_path / "refl.csv"
    csv.write_text("wavelength,value\n" + "".join(f"{w},{float(v)!r}\n" for w, v in zip(wl, values)))
    want = cli_json("compress", str(csv), "--kind", "spectrum", "--grid", "380:780:5",
                    "--ratio", "6", "--json")
    asset, got = waverad.compress_spectrum(values, wl, ratio=6.0)
    for k in ("basis", "mode", "level", "kept", "n_samples", "ratio", "e_l1_percent",
              "e_l2_percent", "xyz_error_percent", "delta_e2000", "coefficients"):
        assert got[k] == want[k], k
    # The reconstruction is the kept coefficients' synthesis: the reported e(L2), to the f32
    # the asset stores its coefficients in.
    rec = asset.spectrum()
    e2 = 100 * np.linalg.norm(rec - values) / np.linalg.norm(values)
    assert abs(e2 - got["e_l2_percent"]) < 1e-5
    np.testing.assert_array_equal(asset.wavelengths, wl)


def test_read_write_round_trip_and_eval_match_the_command_line(tmp_path):
    asset, _ = waverad.compress("ggx:copper:alpha=0.2", "brdf", level=2, grid="400:700:20",
                                ratio=10.0, timing_evals=0, source_samples=0)
    p = tmp_path / "cu.wvr"
    asset.write(p)
    back = waverad.read(p)
    assert back.to_bytes() == asset.to_bytes() == p.read_bytes()
    assert waverad.decode(p.read_bytes()).header == asset.header
    for theta_i, phi_i, theta_o, phi_o in [(10, 20, 30, 200), (60, 0, 45, 90), (5, 300, 80, 10)]:
        ti, pi_, to, po = map(math.radians, (theta_i, phi_i, theta_o, phi_o))
        wi = [math.sin(ti) * math.cos(pi_), math.sin(ti) * math.sin(pi_), math.cos(ti)]
        wo = [math.sin(to) * math.cos(po), math.sin(to) * math.sin(po), math.cos(to)]
        text = run_cli("eval", str(p), "--wi", f"{theta_i},{phi_i}", "--wo", f"{theta_o},{phi_o}")
        rows = [r.split(",") for r in text.strip().splitlines()[1:]]
        want = np.array([float(v) for _, v in rows])
        got = back.eval(wi, wo)[0]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-15)


def test_eval_is_vectorised_and_reads_wavelengths_between_samples(rng):
    asset, _ = waverad.compress("ggx:gold:alpha=0.3", "brdf", level=2, grid="400:700:20",
                                ratio=8.0, timing_evals=0, source_samples=0)
    n = 257
    wi = rng.normal(size=(n, 3))
    wi[:, 2] = np.abs(wi[:, 2])
    wo = rng.normal(size=(n, 3))
    wo[:, 2] = np.abs(wo[:, 2])
    full = asset.eval(wi, wo)
    assert full.shape == (n, 16)
    # Row by row gives the same values.
    for i in (0, 100, 256):
        np.testing.assert_array_equal(asset.eval(wi[i], wo[i])[0], full[i])
    lam = np.array([400.0, 437.5, 555.0, 700.0, 350.0, 800.0])
    at = asset.eval(wi, wo, wavelengths=lam)
    grid = asset.wavelengths
    want = np.stack([np.interp(lam, grid, row) for row in full])
    np.testing.assert_allclose(at, want, rtol=1e-12, atol=1e-15)
    assert (full >= 0).all()
    # Four wavelengths per row (Mitsuba's lanes) take the two-samples-each path: the same
    # values as the full spectrum read there.
    lam4 = rng.uniform(380.0, 720.0, size=(n, 4))
    at4 = asset.eval(wi, wo, wavelengths=lam4)
    want4 = np.stack([np.interp(l, grid, row) for l, row in zip(lam4, full)])
    np.testing.assert_allclose(at4, want4, rtol=1e-9, atol=1e-12)


def test_brdf_from_an_array_reproduces_a_lambertian(tmp_path):
    lvl = 2
    n = len(waverad.leaf_directions("hemisphere", lvl))
    assert n == 64
    wl = np.linspace(400.0, 700.0, 16)
    rho = 0.3 + 0.4 * (wl - 400) / 300
    values = np.broadcast_to(rho / np.pi, (n, n, len(wl))).copy()
    asset, report = waverad.compress_brdf(values, wl, ratio=100.0)
    assert report["kind"] == "brdf" and report["levels"] == [lvl, lvl]
    d = waverad.leaf_directions("hemisphere", lvl)
    f = asset.eval(d[:10], d[10:20])
    np.testing.assert_allclose(f, np.broadcast_to(rho / np.pi, f.shape), rtol=1e-3)


def test_a_phase_function_from_samples_equals_its_specification():
    """Henyey-Greenstein sampled at 2001 cosines compresses like `hg:g=0.6` itself."""
    g = 0.6
    mu = np.linspace(-1, 1, 2001)
    p = (1 - g * g) / (4 * np.pi * (1 + g * g - 2 * g * mu) ** 1.5)
    asset, report = waverad.compress_phase(mu, p, level=3, ratio=16.0)
    spec, want = waverad.compress("hg:g=0.6", "phase", level=3, ratio=16.0, timing_evals=0)
    assert report["kind"] == "phase" and report["levels"] == [3, 3]
    assert abs(report["ratio"] - want["ratio"]) < 0.02 * want["ratio"]
    # Kept whole (zero thresholds), the two tables are the same to the interpolation.
    full, _ = waverad.compress_phase(mu, p, level=3, eps_in=0.0, eps_out=0.0)
    exact, _ = waverad.compress("hg:g=0.6", "phase", level=3, eps_in=0.0, eps_out=0.0,
                                timing_evals=0)
    d = waverad.leaf_directions("sphere", 3)
    np.testing.assert_allclose(full.eval(d[:40], d[40:80]), exact.eval(d[:40], d[40:80]),
                               rtol=1e-4)
    with pytest.raises(waverad.WaveradError, match="increase"):
        waverad.compress_phase([0.5, 0.2], [1.0, 1.0])
    with pytest.raises(waverad.WaveradError, match=r"p\[1\]"):
        waverad.compress_phase([-1.0, 1.0], [1.0, -1.0])


def test_sampling_densities_agree_with_pdf_and_integrate_to_one(rng):
    brdf, _ = waverad.compress("ggx:gold:alpha=0.3", "brdf", level=3, grid="400:700:20",
                               ratio=20.0, timing_evals=0, source_samples=0)
    n = 4000
    wi = np.tile([[0.3, 0.1, 0.95]], (n, 1))
    wo, pdf = brdf.sample(rng.random((n, 3)), wi)
    ok = pdf > 0
    assert ok.mean() > 0.95
    np.testing.assert_allclose(brdf.pdf(wi[ok], wo[ok]), pdf[ok], rtol=1e-9)
    assert (wo[ok, 2] > 0).all()
    # ∫ pdf dω over the hemisphere = 1 (midpoint rule on a fine θ, φ grid).
    t = (np.arange(256) + 0.5) / 256 * np.pi / 2
    p = (np.arange(512) + 0.5) / 512 * 2 * np.pi
    tt, pp = np.meshgrid(t, p, indexing="ij")
    d = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1)
    d = d.reshape(-1, 3)
    dens = brdf.pdf(np.tile([[0.3, 0.1, 0.95]], (len(d), 1)), d)
    integral = (dens * np.sin(tt).ravel()).sum() * (np.pi / 2 / 256) * (2 * np.pi / 512)
    assert abs(integral - 1.0) < 0.01, integral

    edf, _ = waverad.compress(str(DOWNLIGHT), "edf", level=3, grid="400:700:20", ratio=10.0,
                              timing_evals=0)
    dirs, pdf = edf.sample(rng.random((2000, 3)))
    np.testing.assert_allclose(edf.pdf(dirs), pdf, rtol=1e-9)

    fog, _ = waverad.compress("fog", "phase", angle_level=7, grid="400:700:20", ratio=8.0,
                              timing_evals=0)
    mu, pdf = fog.sample_mu(550.0, rng.random(3000))
    np.testing.assert_allclose(fog.pdf_mu(550.0, mu), pdf, rtol=1e-9)
    assert fog.mu_only and fog.eval_mu([1.0, 0.0, -1.0]).shape == (3, 16)


def test_a_compressed_edf_keeps_its_flux():
    edf, report = waverad.compress(str(DOWNLIGHT), "edf", level=4, grid="380:780:5",
                                   ratio=20.0, timing_evals=0)
    # Luminous flux by quadrature over the sphere against the flux the report states.
    import re

    flux = float(re.search(r"\(([\d.]+) lm", report["input"]).group(1))
    t = (np.arange(180) + 0.5) / 180 * np.pi
    p = (np.arange(360) + 0.5) / 360 * 2 * np.pi
    tt, pp = np.meshgrid(t, p, indexing="ij")
    d = np.stack([np.sin(tt) * np.cos(pp), np.sin(tt) * np.sin(pp), np.cos(tt)], -1)
    spectra = edf.eval(d.reshape(-1, 3))
    from conftest import ROOT

    # CIE 1924 V(λ), as shipped with waverad (assets/cie, exported from colour-science).
    cie = np.loadtxt(ROOT / "assets/cie/lef_cie1924_photopic.csv", delimiter=",", skiprows=1)
    v = np.interp(edf.wavelengths, cie[:, 0], cie[:, 1])
    iv = 683.0 * (spectra * v).sum(1) * 5.0
    got = (iv * np.sin(tt).ravel()).sum() * (np.pi / 180) * (2 * np.pi / 360)
    assert abs(got / flux - 1) < 0.01, (got, flux)


def test_an_edf_from_an_array_compresses_like_its_ies_file():
    """The downlight's table, read back losslessly at the leaf centroids and given as an
    array, compresses as `compress(DOWNLIGHT, "edf")` does: same ratio, error and values."""
    grid = "400:700:10"
    common = dict(level=3, grid=grid, timing_evals=0, sphere_basis="haar")
    exact, _ = waverad.compress(str(DOWNLIGHT), "edf", eps_out=0.0, eps_spec=0.0, **common)
    d = waverad.leaf_directions("sphere", 3)
    table = exact.eval(d)
    asset, report = waverad.compress_edf(table, exact.wavelengths, ratio=20.0)
    spec, want = waverad.compress(str(DOWNLIGHT), "edf", ratio=20.0, **common)
    assert report["kind"] == "edf" and report["levels"] == [3]
    assert abs(report["ratio"] - want["ratio"]) < 1e-6 * want["ratio"]
    assert abs(report["e_l2_percent"] - want["e_l2_percent"]) < 1e-4 * want["e_l2_percent"]
    np.testing.assert_allclose(asset.eval(d), spec.eval(d), rtol=1e-5, atol=1e-9)
    with pytest.raises(waverad.WaveradError, match="axis 0"):
        waverad.compress_edf(np.ones((100, 31)), exact.wavelengths)
    with pytest.raises(waverad.WaveradError, match=r"values\[2, 0\]"):
        bad = table.copy()
        bad[2, 0] = np.inf
        waverad.compress_edf(bad, exact.wavelengths)


@pytest.mark.parametrize(
    "call,needle",
    [
        (lambda: waverad.compress("ggx:unobtainium", "brdf", level=2), "unobtainium"),
        (lambda: waverad.compress("hg:g=1.5", "phase", level=2), "g"),
        (lambda: waverad.compress("hg:g=0.5", "phase", level=9), "level 9"),
        (lambda: waverad.compress("x", "texture"), "kind 'texture'"),
        (lambda: waverad.compress("lambert", "brdf", grid="700:400:5"), "grid"),
        (lambda: waverad.compress("lambert", "brdf", ratio=0.5), "ratio"),
        (lambda: waverad.compress("/nonexistent/lamp.ies", "edf"), "/nonexistent/lamp.ies"),
        (lambda: waverad.read("/nonexistent.wvr"), "/nonexistent.wvr"),
        (lambda: waverad.decode(b"WAVERAD\0garbage"), ""),
        (lambda: waverad.compress_spectrum([1.0, 2.0, 3.0], [400, 410, 430]), "uniform"),
        (lambda: waverad.compress_spectrum([1.0, np.nan], [400, 410]), "not finite"),
        (lambda: waverad.compress_brdf(np.zeros((5, 64, 8)), np.arange(8) * 10 + 400.0),
         "axis 0"),
    ],
)
def test_bad_input_raises_with_the_core_message(call, needle):
    with pytest.raises(waverad.WaveradError) as e:
        call()
    assert needle in str(e.value)
    assert isinstance(e.value, ValueError)


def test_bad_arrays_raise_and_never_crash():
    asset, _ = waverad.compress("lambert:albedo=0.5", "brdf", level=1, grid="400:700:50",
                                ratio=2.0, timing_evals=0, source_samples=0)
    good = np.array([[0.0, 0.0, 1.0]])
    with pytest.raises(waverad.WaveradError, match="wi"):
        asset.eval(np.zeros((2, 4)), good)
    with pytest.raises(waverad.WaveradError, match="two directions"):
        asset.eval(good)
    with pytest.raises(waverad.WaveradError, match=r"wi\[0\]"):
        asset.eval([[np.nan, 0, 1]], good)
    with pytest.raises(waverad.WaveradError, match="rows"):
        asset.eval(np.tile(good, (3, 1)), np.tile(good, (2, 1)))
    with pytest.raises(waverad.WaveradError, match="wavelengths"):
        asset.eval(good, good, wavelengths=[-5.0])
    with pytest.raises(waverad.WaveradError, match="empty"):
        asset.eval(good, good, wavelengths=np.zeros((1, 0)))
    with pytest.raises(waverad.WaveradError, match="shape"):
        asset.eval(good, good, wavelengths=np.full((2, 3), 500.0))
    with pytest.raises(waverad.WaveradError, match=r"brdf asset.*eval\(\)"):
        asset.spectrum()
    with pytest.raises(waverad.WaveradError, match="μ-only"):
        asset.eval_mu([0.5])
    data = bytearray(asset.to_bytes())
    data[len(data) // 2] ^= 0xFF
    with pytest.raises(waverad.WaveradError):
        waverad.decode(bytes(data))
    # Below the surface a BRDF is zero, not an error.
    assert (asset.eval([[0, 0, -1.0]], good) == 0).all()


def test_colour_science_round_trip():
    colour = pytest.importorskip("colour")
    sd = colour.SDS_ILLUMINANTS["D65"].copy().align(colour.SpectralShape(380, 780, 5))
    asset, report = waverad.from_colour(sd, ratio=4.0)
    back = waverad.to_colour(asset)
    assert isinstance(back, colour.SpectralDistribution)
    np.testing.assert_array_equal(back.wavelengths, sd.wavelengths)
    e2 = 100 * np.linalg.norm(back.values - sd.values) / np.linalg.norm(sd.values)
    assert abs(e2 - report["e_l2_percent"]) < 1e-5
    # Colour of the compressed spectrum against the original, by colour-science itself.
    xyz_a = colour.sd_to_XYZ(sd)
    xyz_b = colour.sd_to_XYZ(back)
    assert np.abs(xyz_a - xyz_b).max() / xyz_a[1] < 0.02
