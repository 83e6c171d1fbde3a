"""The Mitsuba 3 plugins against waverad's own renderer and against their own pdf.

Needs mitsuba (``pip install mitsuba``) and, for the llvm variant, libLLVM ≥ 16 (Debian:
libllvm19, found through DRJIT_LIBLLVM_PATH). Where mitsuba is missing these tests skip,
unless WAVERAD_REQUIRE_MITSUBA=1 (CI sets it), where they fail.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

import waverad
from conftest import ASSETS, ROOT, waverad_bin

if os.environ.get("WAVERAD_REQUIRE_MITSUBA") == "1":
    import mitsuba as mi
else:
    mi = pytest.importorskip("mitsuba")
import drjit as dr  # noqa: E402

sys.path.insert(0, str(ROOT / "tools" / "mitsuba"))
import images  # noqa: E402
import plugin_scenes  # noqa: E402
import scene as mscene  # noqa: E402

import waverad.mitsuba  # noqa: E402

LLVM = "llvm_ad_spectral"


def use(variant: str) -> None:
    mi.set_variant(variant)
    waverad.mitsuba.register()


@pytest.fixture(scope="module")
def gold(tmp_path_factory) -> str:
    p = tmp_path_factory.mktemp("assets") / "gold.wvr"
    asset, _ = waverad.compress("ggx:gold:alpha=0.3", "brdf", level=3, ratio=20.0,
                                timing_evals=0, source_samples=0)
    asset.write(p)
    return str(p)


@pytest.fixture(scope="module")
def plastic(tmp_path_factory) -> str:
    p = tmp_path_factory.mktemp("assets") / "plastic.wvr"
    asset, _ = waverad.compress("plastic:color=cc:red:ks=0.15:n=40", "brdf", level=4,
                                ratio=20.0, timing_evals=0, source_samples=0)
    asset.write(p)
    return str(p)


@pytest.fixture(scope="module")
def downlight(tmp_path_factory) -> str:
    p = tmp_path_factory.mktemp("assets") / "downlight.wvr"
    asset, _ = waverad.compress(str(ASSETS / "luminaires" / "waverad_downlight.ies"), "edf",
                                level=5, ratio=20.0, spd="3000K", timing_evals=0)
    asset.write(p)
    return str(p)


@pytest.mark.parametrize("wi", [[0.0, 0.0, 1.0], [0.5, 0.2, 0.84], [0.9, 0.0, 0.3]])
def test_chi2_the_plugins_samples_follow_its_pdf(gold, wi):
    use(LLVM)
    from mitsuba.chi2 import BSDFAdapter, ChiSquareTest, SphericalDomain

    wi = (np.array(wi) / np.linalg.norm(wi)).tolist()
    sample_func, pdf_func = BSDFAdapter(
        "waverad_bsdf", {"type": "waverad_bsdf", "filename": gold}, wi=wi
    )
    chi2 = ChiSquareTest(domain=SphericalDomain(), sample_func=sample_func,
                         pdf_func=pdf_func, sample_dim=3, sample_count=400_000, res=101, ires=16,
                         seed=3)
    assert chi2.run(), chi2.messages


def test_scalar_and_llvm_variants_give_the_plugins_values(gold):
    """One pair evaluated in scalar_spectral and in llvm_ad_spectral, against the package."""
    asset = waverad.read(gold)
    wi, wo = np.array([0.3, 0.1, 0.95]), np.array([-0.4, 0.2, 0.89])
    wi, wo = wi / np.linalg.norm(wi), wo / np.linalg.norm(wo)
    lam = np.array([450.0, 520.0, 610.0, 700.0])
    want = asset.eval(wi, wo, wavelengths=lam)[0] * wo[2]
    for variant in ("scalar_spectral", LLVM):
        use(variant)
        bsdf = mi.load_dict({"type": "waverad_bsdf", "filename": gold})
        si = dr.zeros(mi.SurfaceInteraction3f)
        si.wi = mi.Vector3f(*map(float, wi))
        si.wavelengths = mi.Spectrum(*map(float, lam))
        got = np.array(bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(*map(float, wo))), dtype=float).ravel()
        np.testing.assert_allclose(got, want, rtol=1e-5, err_msg=variant)
        pdf = float(np.ravel(np.array(bsdf.pdf(mi.BSDFContext(), si, mi.Vector3f(*map(float, wo)))))[0])
        np.testing.assert_allclose(pdf, asset.pdf(wi, wo)[0], rtol=1e-5, err_msg=variant)
        # A sample: its pdf is the plugin's pdf there, its weight f·cos θ / pdf.
        bs, weight = bsdf.sample(mi.BSDFContext(), si, 0.6, mi.Point2f(0.3, 0.7))
        d = np.array(bs.wo, dtype=float).ravel()
        p = float(np.ravel(np.array(bs.pdf))[0])
        np.testing.assert_allclose(p, asset.pdf(wi, d)[0], rtol=1e-5, err_msg=variant)
        f = asset.eval(wi, d, wavelengths=lam)[0] * d[2]
        np.testing.assert_allclose(np.array(weight, dtype=float).ravel(), f / p, rtol=1e-5,
                                   err_msg=variant)


def test_the_luminaire_in_both_variants_gives_intensity_over_distance_squared(downlight):
    """sample_direction at a point, scalar and llvm: I(λ) toward it over d², delta, pdf 1."""
    asset = waverad.read(downlight)
    pos = np.array([0.5, -0.2, 3.0])
    p = np.array([1.0, 0.4, 0.0])
    lam = np.array([420.0, 510.0, 580.0, 690.0])
    d = pos - p
    dist = np.linalg.norm(d)
    # Identity to_world: the IES frame is the world's; the emission direction is -d/|d|.
    want = asset.eval(-d / dist, wavelengths=lam)[0] / dist**2
    assert want.max() > 0
    for variant in ("scalar_spectral", LLVM):
        use(variant)
        lamp = mi.load_dict({"type": "waverad_luminaire", "filename": downlight,
                             "to_world": mi.ScalarTransform4f().translate(pos.tolist())})
        it = dr.zeros(mi.Interaction3f)
        it.p = mi.Point3f(*map(float, p))
        it.wavelengths = mi.Spectrum(*map(float, lam))
        ds, value = lamp.sample_direction(it, mi.Point2f(0.5, 0.5))
        np.testing.assert_allclose(np.array(value, dtype=float).ravel(), want, rtol=1e-5,
                                   err_msg=variant)
        np.testing.assert_allclose(np.array(ds.d, dtype=float).ravel(), d / dist, rtol=1e-6)
        assert bool(np.ravel(np.array(ds.delta))[0])


def render_waverad(scene_path, spp, width, height, tmp):
    exr = tmp / "waverad.exr"
    subprocess.run([waverad_bin(), "render", str(scene_path), "--spp", str(spp), "--exr",
                    str(exr), "--quiet", "--width", str(width), "--height", str(height)],
                   check=True, capture_output=True, timeout=900)
    return images.read_exr(exr)


def render_mitsuba(scene_path, spp, width, height, passes):
    """The mean of `passes` renders of spp each (bounded wavefronts for the numpy plugins)."""
    use(LLVM)
    sc, _ = mscene.build(scene_path, spp=spp, width=width, height=height)
    scene = mi.load_dict(sc)
    acc = None
    for k in range(passes):
        img = np.array(mi.render(scene, spp=spp, seed=17 + k), dtype=np.float64)
        acc = img if acc is None else acc + img
    return acc / passes


def test_a_lamp_lights_a_floor_as_in_waverads_renderer(downlight, tmp_path):
    """Direct light only on a white floor under the compressed downlight: illuminance at 10
    points (5×5-pixel patches) within 1 % of waverad's render."""
    s = plugin_scenes.lit_floor(downlight, 64, 256)
    path = tmp_path / "floor.json"
    path.write_text(json.dumps(s))
    ours = render_waverad(path, 1024, 64, 64, tmp_path)
    theirs = render_mitsuba(path, 256, 64, 64, 4)
    rng = np.random.default_rng(7)
    ys = rng.integers(6, 58, size=10)
    xs = rng.integers(6, 58, size=10)
    a = np.array([ours[y - 2 : y + 3, x - 2 : x + 3, 1].mean() for y, x in zip(ys, xs)])
    b = np.array([theirs[y - 2 : y + 3, x - 2 : x + 3, 1].mean() for y, x in zip(ys, xs)])
    # Printed for the record (pytest -s): the Mitsuba / waverad ratios at the 10 points.
    print("illuminance ratios", " ".join(f"{r:.4f}" for r in b / a))
    assert (a > 0).all()
    assert (np.abs(b / a - 1) < 0.01).all(), (ys, xs, a, b)


def test_light_tracing_from_the_luminaire_agrees_with_path_tracing(downlight, tmp_path):
    """ptracer (rays started by the plugin's sample_ray, directions from the EDF's tree)
    against path (the plugin's sample_direction) on the lit floor: the mean luminance
    within 1 %."""
    use(LLVM)
    s = plugin_scenes.lit_floor(downlight, 32, 64)
    path = tmp_path / "floor.json"
    path.write_text(json.dumps(s))
    sc, _ = mscene.build(path)
    y = {}
    for integrator in ("path", "ptracer"):
        d = dict(sc, integrator={"type": integrator, "max_depth": 2})
        scene = mi.load_dict(d)
        img = sum(np.array(mi.render(scene, spp=512, seed=k), dtype=float) for k in range(2))
        y[integrator] = img[..., 1].mean()
    print("ptracer / path mean luminance", y["ptracer"] / y["path"])
    assert y["path"] > 0
    assert abs(y["ptracer"] / y["path"] - 1) < 0.01, y


def test_scalar_spectral_renders_what_llvm_renders(downlight, plastic, tmp_path):
    """Whole renders through both plugins in scalar_spectral (one Python call per ray) and
    llvm_ad_spectral: the lit floor and the sphere, mean luminance within 2 %."""
    for name, s, scalar_spp in [("floor", plugin_scenes.lit_floor(downlight, 12, 16), 64),
                                ("sphere", plugin_scenes.sphere_on_floor(plastic, 12, 16), 256)]:
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps(s))
        y = {}
        for variant in ("scalar_spectral", LLVM):
            use(variant)
            sc, _ = mscene.build(path)
            scene = mi.load_dict(sc)
            spp = 1024 if variant == LLVM else scalar_spp
            y[variant] = np.array(mi.render(scene, spp=spp, seed=5), dtype=float)[..., 1].mean()
        assert y[LLVM] > 0
        assert abs(y["scalar_spectral"] / y[LLVM] - 1) < 0.02, (name, y)


def test_a_compressed_sphere_renders_as_in_waverad(plastic, tmp_path):
    """A compressed plastic sphere on a grey floor under an area light: mean ΔE2000 ≤ 1
    between Mitsuba with the plugin and waverad's renderer."""
    s = plugin_scenes.sphere_on_floor(plastic, 48, 64)
    path = tmp_path / "sphere.json"
    path.write_text(json.dumps(s))
    ours = render_waverad(path, 4096, 48, 48, tmp_path)
    theirs = render_mitsuba(path, 256, 48, 48, 8)
    # Lit (a black pair of images would agree trivially).
    assert ours[..., 1].mean() > 0.02 and theirs[..., 1].mean() > 0.02
    assert ours[..., 1].max() > 0.1 and theirs[..., 1].max() > 0.1
    de = images.delta_e2000(theirs, ours)
    print(f"sphere mean ΔE2000 {de.mean():.3f}, p95 {np.percentile(de, 95):.2f}, "
          f"Y ratio {theirs[..., 1].mean() / ours[..., 1].mean():.4f}")
    assert de.mean() <= 1.0, de.mean()
