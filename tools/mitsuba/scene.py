#!/usr/bin/env python3
"""Translate a waverad scene JSON (core/src/io/scene.rs) into a Mitsuba 3 scene dict.

Used by tools/mitsuba/reference.py and tools/mitsuba/compare.py; run alone it prints what was
matched and what was approximated:

    python3 tools/mitsuba/scene.py assets/scenes/cornell_box.json [--check]

`--check` also renders a few probe images to verify the conventions listed below.

Mapping (waverad -> Mitsuba 3, variant scalar_spectral):

* quad `corner + s*edge_u + t*edge_v` (s, t in [0, 1]) -> `rectangle` ([-1, 1]^2 at z = 0,
  normal +z) with to_world columns (edge_u/2, edge_v/2, n, corner + (edge_u + edge_v)/2),
  n = edge_u x edge_v / |edge_u x edge_v|: the local square lands exactly on the parallelogram
  and Mitsuba's normal (the inverse transpose applied to +z) is along edge_u x edge_v.
  Non-orthogonal edges give a sheared rectangle (still exact: Mitsuba intersects in local
  space), but its area sampling would then be wrong, so such quads become a 2-triangle mesh
  (vertex order corner, corner+u, corner+u+v, corner+v: face normal edge_u x edge_v).
* box -> `cube` ([-1, 1]^3) scaled by the half extents and moved to the centre.
* sphere -> `sphere`; obj -> `obj` with the same scale and translation.
* lambertian -> `twosided` `diffuse`: waverad's Cornell box walls have normals pointing out of
  the box (edge_u x edge_v), so a one-sided Mitsuba `diffuse` would be black seen from inside.
  The reflectance is an `irregular` spectrum: the waverad spectrum resolved as the core does
  (cc:PATCH, cie:NAME, FILE[#COLUMN], constant) and resampled onto the scene's render grid
  (Sprague, constant extrapolation: exact table values where the table has the grid's
  wavelengths), given as explicit wavelength:value pairs. Mitsuba interpolates linearly
  between them (as waverad's `Spectrum::at`) and returns 0 outside the grid's range.
* dielectric with a constant index -> `dielectric` (int_ior, ext_ior = 1); index 1 -> `null`.
* asset (a compressed BRDF .wvr) -> `waverad_bsdf` and a luminaire with an `asset` (an EDF
  .wvr) -> `waverad_luminaire`, the waverad Python package's plugins (python/, registered
  with `waverad.mitsuba.register()`): the same asset, evaluated and sampled by the same core.
* area light -> `area` emitter on its shape (one-sided: Mitsuba emits on the side of the
  normal, edge_u x edge_v), radiance = scale x SPD as tabulated (D65 is 100 at 560 nm, the CIE
  table in assets/cie/illuminants/D65.csv, not Mitsuba's `d65` which is normalised to Y = 1),
  as an `irregular` spectrum on the render grid: zero outside it, so light only exists on the
  grid's range (380-780 nm) even though Mitsuba samples wavelengths on 360-830 nm.
* camera -> `perspective`, fov = fov_deg with fov_axis 'y' (waverad's fov is vertical),
  to_world = look_at(position, look_at, up).
* film -> `hdrfilm`, pixel_format 'xyz', box `rfilter` (each sample counts for its pixel only),
  the scene's width and height; integrator `path` with the same max_depth (1 = emitters only,
  2 = direct light) and Mitsuba's default Russian roulette (rr_depth 5); sampler `independent`.
* the medium around everything (scene `medium`) -> `homogeneous` with sigma_t = sigma_a +
  sigma_s and albedo sigma_s / sigma_t, the sensor's medium, integrator `volpath`; its phase
  `hg:g=G` -> `hg`, and a μ-only .wvr asset (one the same at every wavelength: `compress ...
  --kind phase --mu-only`) -> `tabphase` of its values at 4001 cosines, read through the
  waverad Python package (see `tabphase`). Spectral `particles` -> sigma_t and albedo as
  `irregular` spectra on the grid, from the core's Mie cross sections (see
  `particle_sigmas`). A sphere's, a box's or an obj mesh's `interior` medium -> the same,
  the shape's interior (its exterior the medium around everything, if any; a box's `cube`
  has outward normals, as waverad's box triangles do, and an obj's face normals follow its
  winding in both renderers, which waverad checks is outward); an index-matched dielectric (ior 1) -> `null`,
  which Mitsuba's volpath crosses with paths and shadow rays alike, as waverad does.
"""

import argparse
import json
import math
import pathlib
import re
import sys

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[2]
ASSETS = REPO / "assets"
ILLUMINANTS = [
    "A", "B", "C", "D50", "D55", "D65", "D75", "E",
    "F1", "F2", "F3", "F4", "F5", "F6", "F7", "F8", "F9", "F10", "F11", "F12",
]
# CODATA 2018 radiation constants, as core/src/spectrum/cie.rs uses.
C1_W_M2 = 3.741771852e-16
C2_M_K = 1.438776877e-2


class SceneError(Exception):
    """A scene the translation cannot handle, with the file and field named."""


# ---------------------------------------------------------------------------------------------
# Spectra, resolved as core/src/quantity/spectrum.rs and core/src/spectrum/cie.rs do.


def read_table(path):
    """Read a spectrum file as core/src/io/spectra.rs does: `.spd` pairs or CSV with an
    optional header. Returns [(column name, wavelengths, values)]."""
    text = pathlib.Path(path).read_text(encoding="utf-8-sig")
    if pathlib.Path(path).suffix.lower() == ".spd":
        nums = []
        for line in text.splitlines():
            nums += [float(t) for t in re.split(r"[\s,]+", line.split("#")[0]) if t]
        if not nums or len(nums) % 2:
            raise SceneError(f"{path}: expected wavelength/value pairs")
        return [("value", np.array(nums[0::2]), np.array(nums[1::2]))]
    names, rows = None, []
    for line in text.splitlines():
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        sep = "," if "," in s else ";" if ";" in s else None
        fields = [f.strip() for f in (s.split(sep) if sep else s.split())]
        try:
            rows.append([float(f) for f in fields])
        except ValueError:
            if names is not None or rows:
                raise SceneError(f"{path}: text in a number row: {s!r}") from None
            names = [f.strip('"') for f in fields[1:]]
    if not rows:
        raise SceneError(f"{path}: no data rows")
    data = np.array(rows, dtype=float)
    if names is None:
        names = ["value"] + [f"value{i + 2}" for i in range(data.shape[1] - 2)]
    return [(n, data[:, 0], data[:, i + 1]) for i, n in enumerate(names)]


def illuminant(name):
    """A shipped CIE illuminant by name, with the core's normalisation of the name (case
    ignored, FLn -> Fn, a CIE_ prefix dropped); None when unknown."""
    key = name.upper()
    if key.startswith("FL"):
        key = "F" + key[2:]
    key = key.removeprefix("CIE_")
    if key not in ILLUMINANTS:
        return None
    _, w, v = read_table(ASSETS / "cie" / "illuminants" / f"{key}.csv")[0]
    return f"CIE {key}", w, v


def colorchecker_patch(name):
    """A ColorChecker N Ohta patch: an exact column name, else a unique prefix."""
    cols = read_table(ASSETS / "reflectances" / "colorchecker_n_ohta.csv")
    exact = [c for c in cols if c[0] == name]
    hits = exact or [c for c in cols if c[0].startswith(name)]
    if len(hits) != 1:
        raise SceneError(f"unknown or ambiguous ColorChecker N Ohta patch '{name}'")
    return f"ColorChecker {hits[0][0]}", hits[0][1], hits[0][2]


def tabulated(spec, scene_dir):
    """Resolve `cc:PATCH`, `cie:NAME`, `FILE` or `FILE#COLUMN` to (name, wavelengths, values)."""
    if spec.startswith("cc:"):
        return colorchecker_patch(spec[3:])
    if spec.startswith("cie:"):
        got = illuminant(spec[4:])
        if got is None:
            raise SceneError(f"unknown CIE illuminant '{spec[4:]}'")
        return got
    path, _, column = spec.partition("#")
    p = pathlib.Path(path)
    p = p if p.is_absolute() else scene_dir / p
    cols = read_table(p)
    if column:
        hit = [c for c in cols if c[0] == column]
        if not hit:
            raise SceneError(f"{p}: no column '{column}' (columns: {[c[0] for c in cols]})")
        return f"{p.stem} {column}", hit[0][1], hit[0][2]
    return p.stem, cols[0][1], cols[0][2]


def parse_grid(text):
    """`START:END:STEP` nm -> the grid's wavelengths."""
    try:
        a, b, s = (float(x) for x in text.split(":"))
    except ValueError:
        raise SceneError(f"render.grid '{text}': expected START:END:STEP") from None
    n = (b - a) / s
    if s <= 0 or b < a or abs(n - round(n)) > 1e-9 * max(n, 1):
        raise SceneError(f"render.grid '{text}': not a whole number of positive steps")
    return a + s * np.arange(round(n) + 1)


def resample(w, v, grid):
    """Sprague resampling with constant extrapolation (the core's `load_spectrum`); exact table
    values at grid wavelengths that the table holds (Sprague interpolates its nodes)."""
    out = np.empty(len(grid))
    hit = np.isclose(grid[:, None], w[None, :], rtol=0, atol=1e-9)
    missing = ~hit.any(axis=1)
    out[~missing] = v[hit.argmax(axis=1)[~missing]]
    if missing.any():
        import colour  # only needed for tables off the grid

        steps = np.diff(w)
        if len(w) < 6 or not np.allclose(steps, steps[0]):
            raise SceneError("Sprague resampling needs ≥ 6 uniformly spaced samples")
        inner = missing & (grid >= w[0]) & (grid <= w[-1])
        if inner.any():
            out[inner] = colour.SpragueInterpolator(w, v)(grid[inner])
        out[missing & (grid < w[0])] = v[0]
        out[missing & (grid > w[-1])] = v[-1]
    return out


def blackbody(grid, temperature_k):
    """Planck's law on the grid, normalised to 1 at 560 nm (core `cie::blackbody`)."""
    def planck(lambda_nm):
        lam = lambda_nm * 1e-9
        return C1_W_M2 / (lam**5 * np.expm1(C2_M_K / (lam * temperature_k)))
    return planck(grid) / planck(560.0)


def resolve_reflectance(ref, grid, scene_dir):
    """A material spectrum (number or specification) on the grid: (name, values)."""
    if isinstance(ref, (int, float)):
        return f"constant {ref}", np.full(len(grid), float(ref))
    name, w, v = tabulated(ref, scene_dir)
    return name, resample(w, v, grid)


def resolve_spd(spd, grid, scene_dir):
    """A light's SPD as scene.rs reads it: an illuminant name, `NNNNK`, or a specification."""
    got = illuminant(spd)
    if got is not None:
        return got[0], resample(got[1], got[2], grid)
    m = re.fullmatch(r"([0-9.eE+-]+)K", spd)
    if m:
        return f"blackbody {m.group(1)} K (1 at 560 nm)", blackbody(grid, float(m.group(1)))
    name, w, v = tabulated(spd, scene_dir)
    return name, resample(w, v, grid)


def irregular(grid, values):
    """A Mitsuba `irregular` spectrum with explicit wavelength/value pairs (zero outside the
    grid); an all-zero one is Mitsuba's `uniform` 0 (`irregular` refuses a zero integral)."""
    if not np.any(values):
        return {"type": "uniform", "value": 0.0}
    return {
        "type": "irregular",
        "wavelengths": ", ".join(f"{x:.6g}" for x in grid),
        "values": ", ".join(f"{x:.9g}" for x in values),
    }


# ---------------------------------------------------------------------------------------------
# Geometry.


def quad_shape(corner, eu, ev, bsdf, emitter=None):
    """A Mitsuba shape covering corner + s*eu + t*ev (s, t in [0, 1]) with normal eu x ev,
    carrying the given BSDF (and emitter) dicts; returns (shape, description)."""
    import mitsuba as mi

    c, u, v = (np.asarray(x, dtype=float) for x in (corner, eu, ev))
    n = np.cross(u, v)
    if not np.linalg.norm(n) > 0:
        raise SceneError("degenerate quad")
    n /= np.linalg.norm(n)
    if abs(np.dot(u, v)) <= 1e-9 * np.linalg.norm(u) * np.linalg.norm(v):
        m = np.eye(4)
        m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = u / 2, v / 2, n, c + (u + v) / 2
        shape = {"type": "rectangle", "to_world": mi.ScalarTransform4f(m.tolist()), "bsdf": bsdf}
        if emitter is not None:
            shape["emitter"] = emitter
        return shape, "rectangle"
    props = mi.Properties()
    props["bsdf"] = mi.load_dict(bsdf)
    if emitter is not None:
        props["emitter"] = mi.load_dict(emitter)
    mesh = mi.Mesh("quad", 4, 2, props=props)
    params = mi.traverse(mesh)
    params["vertex_positions"] = np.concatenate([c, c + u, c + u + v, c + v]).tolist()
    params["faces"] = [0, 1, 2, 0, 2, 3]
    params.update()
    return mesh, "2-triangle mesh (non-orthogonal edges)"


def box_shape(lo, hi):
    """A Mitsuba `cube` covering the axis-aligned box [lo, hi]."""
    import mitsuba as mi

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    t = mi.ScalarTransform4f().translate(((lo + hi) / 2).tolist()) @ mi.ScalarTransform4f().scale(
        ((hi - lo) / 2).tolist()
    )
    return {"type": "cube", "to_world": t}


# ---------------------------------------------------------------------------------------------
# The scene.


# Points of a translated `tabphase`, regularly spaced in μ from −1 to 1. Mitsuba interpolates
# linearly between them; the asset is constant on θ cells of 180°/2^J (0.18° at J = 10), so
# 4001 points (Δμ = 5e-4) resolve every cell but the few nearest μ = ±1.
TABPHASE_POINTS = 4001


def tabphase(path, grid, field):
    """A μ-only phase asset (`waverad compress ... --kind phase --mu-only`) as Mitsuba's
    `tabphase`: the asset's values through the waverad Python package (the same core that
    renders it), at TABPHASE_POINTS cosines (μ = 1 forward, Mitsuba's convention: its `hg` and
    `tabphase` agree this way), averaged over the scene grid's wavelengths. Mitsuba's tabphase
    has no wavelength dependence, so an asset that varies by more than 0.1 % across the grid
    is refused. Mitsuba normalises the table itself."""
    try:
        import waverad
    except ImportError as e:
        raise SceneError(f"{field}: a .wvr phase needs the waverad Python package ({e})")
    if not pathlib.Path(path).is_file():
        raise SceneError(f"{field}: {path}: no such file")
    a = waverad.read(str(path))
    if not a.mu_only:
        raise SceneError(f"{field}: {path} is not a μ-only phase function")
    mus = np.linspace(-1.0, 1.0, TABPHASE_POINTS)
    v = np.asarray(a.eval_mu(mus, np.asarray(grid, dtype=float)), dtype=float)
    mean = v.mean(axis=1)
    spread = float(np.max((v.max(axis=1) - v.min(axis=1)) / np.maximum(mean, 1e-300)))
    if spread > 1e-3:
        raise SceneError(
            f"{field}: {path} varies by {100 * spread:.3g} % across the grid's wavelengths; "
            "Mitsuba's tabphase has none (compress a monochrome phase with --mu-only)"
        )
    integral = float(2 * np.pi * np.trapezoid(mean, mus))
    note = (f"tabphase of {path.name} ({TABPHASE_POINTS} points in mu, largest spread across "
            f"wavelengths {100 * spread:.2g} %, 2 pi int p dmu = {integral:.5f})")
    return {"type": "tabphase", "values": ", ".join(f"{x:.9e}" for x in mean)}, note


def medium_dict(s, k, mid, grid, scene_path, scene_dir):
    """Scene medium `k` as a Mitsuba `homogeneous` medium with id `mid`: grey coefficients as
    sigma_t and albedo, `particles` as `irregular` spectra; its phase function `hg:g=G` as
    `hg`, a μ-only .wvr asset as `tabphase`. Returns (dict, note)."""
    m = s["media"][k]
    phase = m["phase"]
    field = f"{scene_path}: field 'media[{k}].phase'"
    if phase.startswith("hg:g="):
        mphase = {"type": "hg", "g": float(phase.split("=", 1)[1])}
        pnote = f"hg g {mphase['g']}"
    elif phase.endswith(".wvr"):
        mphase, pnote = tabphase(scene_dir / phase, grid, field)
    else:
        raise SceneError(f"{field}: only hg:g=G and μ-only .wvr assets are translated")
    sa, ss = float(m.get("sigma_a", 0.0)), float(m.get("sigma_s", 0.0))
    if m.get("particles") is None:
        sigma_t, albedo = sa + ss, (ss / (sa + ss) if sa + ss > 0 else 0.0)
        note = f"sigma_t {sigma_t}, albedo {albedo:.6g}, {pnote}"
    else:
        sig_a, sig_s = particle_sigmas(m, grid, f"{scene_path}: field 'media[{k}]'")
        sig_a, sig_s = sig_a + sa, sig_s + ss
        sig_t = sig_a + sig_s
        alb = np.where(sig_t > 0, sig_s / np.maximum(sig_t, 1e-300), 0.0)
        # Mitsuba samples wavelengths on 360-830 nm; an `irregular` spectrum is zero outside
        # its points, and a zero sigma_t in a sampled channel gives NaN. The coefficients are
        # held at their end values there (no light exists outside the grid, so they change
        # nothing else).
        wide = np.concatenate([[360.0], grid, [830.0]])
        held = lambda v: np.concatenate([[v[0]], v, [v[-1]]])  # noqa: E731
        sigma_t, albedo = irregular(wide, held(sig_t)), irregular(wide, held(alb))
        note = (f"particles {m['particles']} at {m['density_per_cm3']} per cm3: spectral "
                f"sigma_t {sig_t.min():.4g}..{sig_t.max():.4g} /m, albedo "
                f"{alb.min():.4g}..{alb.max():.4g} (irregular spectra on the grid), {pnote}")
    out = {"type": "homogeneous", "id": mid, "sigma_t": sigma_t, "albedo": albedo,
           "phase": mphase}
    return out, note


def particle_sigmas(m, grid, field):
    """A medium's particle coefficients on the grid (m^-1): sigma_a = N<C_abs>, sigma_s =
    N<C_sca>, with the mean cross sections of `waverad report phase-spectral --json` (the core's
    spectral Mie solution, as the renderer computes them) and N = density_per_cm3 * 1e6 m^-3.
    The waverad binary is REPO/target/release/waverad, or $WAVERAD_BIN."""
    import os
    import subprocess

    exe = os.environ.get("WAVERAD_BIN", str(REPO / "target" / "release" / "waverad"))
    if not pathlib.Path(exe).is_file():
        raise SceneError(f"{field}.particles: needs the waverad binary ({exe}: not built; "
                         "cargo build --release -p waverad-app)")
    g = np.asarray(grid, dtype=float)
    step = g[1] - g[0] if len(g) > 1 else 1.0
    spec = f"{g[0]:g}:{g[-1]:g}:{step:g}"
    run = subprocess.run(
        [exe, "report", "phase-spectral", m["particles"], "--grid", spec, "--ratios", "2",
         "--angle-level", "4", "--json"],
        capture_output=True, text=True,
    )
    if run.returncode != 0:
        raise SceneError(f"{field}.particles: waverad: {run.stderr.strip()}")
    media = json.loads(run.stdout)["media"][0]
    lam = np.asarray(media["lambda_nm"], dtype=float)
    if lam.shape != g.shape or np.max(np.abs(lam - g)) > 1e-6:
        raise SceneError(f"{field}.particles: waverad solved on another grid")
    n = float(m["density_per_cm3"])
    # N per cm^3 x <C> in um^2: N 1e6 m^-3 x C 1e-12 m^2 = N C 1e-6 m^-1.
    return (n * np.asarray(media["c_abs_um2"]) * 1e-6,
            n * np.asarray(media["c_sca_um2"]) * 1e-6)


def load(scene_path):
    """Read the waverad scene JSON."""
    p = pathlib.Path(scene_path)
    try:
        return json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise SceneError(f"{p}: {e}") from None


def build(scene_path, spp=None, width=None, height=None, max_depth=None, sampler="independent"):
    """The Mitsuba scene dict for a waverad scene, and the list of notes on what was matched.

    spp, width, height, max_depth override the scene's render settings. The Mitsuba variant
    must already be set (any spectral variant).
    """
    import mitsuba as mi

    scene_path = pathlib.Path(scene_path).resolve()
    scene_dir = scene_path.parent
    s = load(scene_path)
    r = {"width": 256, "height": 256, "spp": 64, "grid": "380:780:5", "max_depth": 8}
    r.update(s.get("render", {}))
    width, height = width or r["width"], height or r["height"]
    spp, max_depth = spp or r["spp"], max_depth or r["max_depth"]
    grid = parse_grid(r["grid"])
    notes = [f"scene {scene_path}", f"grid {r['grid']} ({len(grid)} wavelengths)"]
    # The medium around everything (scene field `medium`): a homogeneous medium with grey
    # coefficients and a Henyey-Greenstein phase function, the sensor's medium and every
    # shape's exterior.
    fog = None
    if s.get("medium") is not None:
        fog, note = medium_dict(s, s["medium"], "fog", grid, scene_path, scene_dir)
        notes.append(f"medium around everything: homogeneous {note}")
    # Media inside shapes (a shape's `interior`): one Mitsuba medium per scene medium used.
    inner = {}
    for i, sh in enumerate(s.get("shapes", [])):
        k = sh.get("interior")
        if k is not None and k not in inner:
            inner[k], note = medium_dict(s, k, f"medium_{k}", grid, scene_path, scene_dir)
            notes.append(f"medium {k} (inside shape {i}): homogeneous {note}")
    media = ([fog] if fog else []) + list(inner.values())

    # A medium whose coefficients vary with wavelength needs Mitsuba's spectral MIS
    # (`volpathmis`): `volpath` left NaN in 22 of the 4096 pixels of the haze reference
    # (5 at 4096 spp, against none with `volpathmis`, whose mean agreed to 0.2 %).
    chromatic = any(isinstance(md["sigma_t"], dict) for md in media)
    integrator = ("volpathmis" if chromatic else "volpath") if media else "path"
    if media:
        notes.append(f"{integrator} integrator")
    cam = s["camera"]
    fov = cam.get("fov_deg", 40.0)
    up = cam.get("up", [0, 1, 0])
    out = {
        "type": "scene",
        "integrator": {"type": integrator, "max_depth": int(max_depth)},
        "sensor": {
            "type": "perspective",
            "fov": float(fov),
            "fov_axis": "y",
            # Mitsuba starts camera rays at the near clip plane (default 1 cm), so in a medium
            # it drops the first centimetre's attenuation: e^{-0.01 sigma_t}, 1 % at sigma_t =
            # 1/m. waverad's rays start at the eye; 1e-6 m leaves 1e-6 sigma_t.
            "near_clip": 1e-6,
            "to_world": mi.ScalarTransform4f().look_at(
                origin=cam["position"], target=cam["look_at"], up=up
            ),
            "film": {
                "type": "hdrfilm",
                "width": int(width),
                "height": int(height),
                "pixel_format": "xyz",
                "component_format": "float32",
                "rfilter": {"type": "box"},
            },
            "sampler": {"type": sampler, "sample_count": int(spp)},
        },
    }
    notes.append(
        f"camera perspective fov {fov}° on y, eye {cam['position']} target {cam['look_at']} "
        f"up {up}; film {width}x{height} xyz box filter; path max_depth {max_depth}; "
        f"{sampler} sampler {spp} spp"
    )

    if fog is not None:
        out["fog"] = fog
        out["sensor"]["medium"] = {"type": "ref", "id": "fog"}
    for md in inner.values():
        out[md["id"]] = md

    bsdfs = {}
    for name, m in s.get("materials", {}).items():
        kind = m.get("type")
        if kind == "lambertian":
            label, values = resolve_reflectance(m["reflectance"], grid, scene_dir)
            bsdfs[name] = {
                "type": "twosided",
                "bsdf": {"type": "diffuse", "reflectance": irregular(grid, values)},
            }
            notes.append(
                f"material {name}: two-sided diffuse, {label} "
                f"(min {values.min():.4g}, max {values.max():.4g})"
            )
        elif kind == "asset":
            # A compressed BRDF through the waverad package's plugin (waverad.mitsuba): the
            # same asset, evaluated and sampled by the same core.
            path = (scene_dir / m["path"]).resolve()
            bsdfs[name] = {"type": "waverad_bsdf", "filename": str(path)}
            notes.append(f"material {name}: waverad_bsdf {path} (the waverad package's plugin)")
        elif kind == "dielectric" and isinstance(m.get("ior"), (int, float)):
            if float(m["ior"]) == 1.0:
                # Index-matched: no bend, no reflection, a medium's boundary. Mitsuba's `null`
                # passes paths and shadow rays alike, as waverad does (DESIGN §5 "media").
                bsdfs[name] = {"type": "null"}
                notes.append(f"material {name}: dielectric ior 1 -> null (index-matched)")
            else:
                bsdfs[name] = {"type": "dielectric", "int_ior": float(m["ior"]), "ext_ior": 1.0}
                notes.append(f"material {name}: dielectric ior {m['ior']}")
        else:
            raise SceneError(
                f"{scene_path}: field 'materials.{name}': type {kind!r} is not translated "
                "(only lambertian and dielectric with a constant ior)"
            )

    emitters = {}
    for i, light in enumerate(s.get("lights", [])):
        if light.get("type") == "luminaire" and light.get("asset"):
            # An EDF asset through the waverad package's point luminaire, placed as waverad
            # places it (core/src/render/scene.rs `luminaire_frame`: the photometric nadir
            # down the world's -y, then rotation_deg about x, y, z in that order).
            rx, ry, rz = (math.radians(a) for a in light.get("rotation_deg", [0, 0, 0]))
            def rot(axis, a):
                c, s_ = math.cos(a), math.sin(a)
                m = np.eye(3)
                j, k = [(1, 2), (2, 0), (0, 1)][axis]
                m[j, j], m[j, k], m[k, j], m[k, k] = c, -s_, s_, c
                return m
            frame = rot(2, rz) @ rot(1, ry) @ rot(0, rx) @ np.array(
                [[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]
            )
            m4 = np.eye(4)
            m4[:3, :3], m4[:3, 3] = frame, light["position"]
            path = (scene_dir / light["asset"]).resolve()
            out[f"luminaire_{i:03d}"] = {
                "type": "waverad_luminaire",
                "filename": str(path),
                "scale": float(light.get("scale", 1.0)),
                "to_world": mi.ScalarTransform4f(m4.tolist()),
            }
            notes.append(f"light {i}: waverad_luminaire {path} at {light['position']}")
            continue
        if light.get("type") != "area":
            raise SceneError(
                f"{scene_path}: field 'lights[{i}]': only area lights and luminaires with an "
                "asset are translated"
            )
        label, values = resolve_spd(light["spd"], grid, scene_dir)
        scale = float(light.get("scale", 1.0))
        emitters[light["shape"]] = {"type": "area", "radiance": irregular(grid, scale * values)}
        notes.append(
            f"light {i} on shape {light['shape']}: one-sided area emitter, "
            f"radiance {scale} x {label} (at 560 nm: {scale * np.interp(560, grid, values):.6g})"
        )

    for i, sh in enumerate(s.get("shapes", [])):
        kind = sh.get("type")
        field = f"shapes[{i}]"
        if sh.get("material") not in bsdfs:
            raise SceneError(f"{scene_path}: field '{field}.material': no such material")
        bsdf, emitter = bsdfs[sh["material"]], emitters.get(i)
        if kind == "quad":
            shape, how = quad_shape(sh["corner"], sh["edge_u"], sh["edge_v"], bsdf, emitter)
            n = np.cross(sh["edge_u"], sh["edge_v"])
            n = n / np.linalg.norm(n)
            desc = f"quad -> {how}, normal {np.round(n, 6).tolist()}"
        else:
            if kind == "box":
                shape, desc = box_shape(sh["min"], sh["max"]), "box -> cube"
            elif kind == "sphere":
                shape = {"type": "sphere", "center": sh["center"], "radius": float(sh["radius"])}
                desc = "sphere"
            elif kind == "obj":
                sc, tr = float(sh.get("scale", 1.0)), sh.get("translate", [0, 0, 0])
                shape = {
                    "type": "obj",
                    "filename": str(scene_dir / sh["path"]),
                    "face_normals": True,
                    "to_world": mi.ScalarTransform4f().translate(tr)
                    @ mi.ScalarTransform4f().scale(sc),
                }
                desc = "obj (face normals)"
            else:
                raise SceneError(f"{scene_path}: field '{field}': type {kind!r} is not translated")
            shape["bsdf"] = bsdf
            if emitter is not None:
                shape["emitter"] = emitter
        k = sh.get("interior")
        if k is not None and kind not in ("sphere", "box", "obj"):
            raise SceneError(f"{scene_path}: field '{field}.interior': a medium inside a {kind} is not translated (spheres, boxes and obj meshes only)")
        if fog is not None or k is not None:
            if not isinstance(shape, dict):
                raise SceneError(f"{scene_path}: field '{field}': a mesh quad in a medium is not translated")
            # Both sides in the fog, unless the shape holds a medium of its own: a two-sided
            # wall's normal may point either way, and the light it reflects travels in the fog
            # on whichever side it leaves.
            if fog is not None:
                shape["exterior"] = {"type": "ref", "id": "fog"}
            inside = f"medium_{k}" if k is not None else "fog"
            shape["interior"] = {"type": "ref", "id": inside}
        out[f"shape_{i:03d}"] = shape
        notes.append(f"shape {i}: {desc}, material {sh['material']}" + (" + emitter" if i in emitters else ""))

    for i, light in enumerate(s.get("lights", [])):
        if light.get("type") != "area":
            continue
        sh = s["shapes"][light["shape"]]
        if sh.get("type") == "quad":
            n = np.cross(sh["edge_u"], sh["edge_v"])
            n = n / np.linalg.norm(n)
            notes.append(
                f"light {i}: emits along edge_u x edge_v = {np.round(n, 6).tolist()}"
                + (" (down, into the box)" if n[1] < 0 else "")
            )
    return out, notes


def check(scene_path):
    """Probe the conventions the translation relies on and print what was found."""
    import drjit as dr
    import mitsuba as mi

    # 1. Every quad: points inside the parallelogram are hit, points just outside are not,
    #    and the geometric normal is edge_u x edge_v.
    s = load(scene_path)
    d, _ = build(scene_path, width=16, height=16, spp=16)
    scene = mi.load_dict(d)
    rng = np.random.default_rng(7)
    worst = 0.0
    for i, sh in enumerate(s["shapes"]):
        if sh["type"] != "quad":
            continue
        c, u, v = (np.asarray(sh[k], float) for k in ("corner", "edge_u", "edge_v"))
        n = np.cross(u, v)
        n /= np.linalg.norm(n)
        for st in np.vstack([rng.uniform(0.02, 0.98, (64, 2)), [[0.001, 0.001], [0.999, 0.999]]]):
            p = c + st[0] * u + st[1] * v
            ray = mi.Ray3f(mi.Point3f(*(p + 1e-3 * n)), mi.Vector3f(*(-n)))
            si = scene.ray_intersect(ray)
            if not si.is_valid():
                raise SceneError(f"shape {i}: no hit at s, t = {st}")
            worst = max(worst, float(np.linalg.norm(np.array(si.p) - p)))
            if float(np.dot(np.array(si.n), n)) < 1 - 1e-5:
                raise SceneError(f"shape {i}: normal {si.n} is not edge_u x edge_v {n}")
        for st in [[-0.01, 0.5], [1.01, 0.5], [0.5, -0.01], [0.5, 1.01]]:
            p = c + st[0] * u + st[1] * v
            ray = mi.Ray3f(mi.Point3f(*(p + 1e-4 * n)), mi.Vector3f(*(-n)), 2e-4)
            si = scene.ray_intersect(ray)
            if si.is_valid() and np.linalg.norm(np.array(si.p) - p) < 1e-5:
                raise SceneError(f"shape {i}: hit outside the quad at s, t = {st}")
    print(f"check: quads cover corner + s·edge_u + t·edge_v (worst hit error {worst:.2e}) "
          "and their normals are edge_u × edge_v")

    # 2. The emitter's sidedness: radiance seen along -n (from the box) vs along +n.
    for li, light in enumerate(s.get("lights", [])):
        sh = s["shapes"][light["shape"]]
        if sh["type"] != "quad":
            continue
        c, u, v = (np.asarray(sh[k], float) for k in ("corner", "edge_u", "edge_v"))
        n = np.cross(u, v)
        n /= np.linalg.norm(n)
        mid = c + (u + v) / 2
        got = []
        for side in (1.0, -1.0):
            ray = mi.Ray3f(mi.Point3f(*(mid + side * 1e-4 * n)), mi.Vector3f(*(-side * n)))
            ray.wavelengths = mi.Spectrum([560.0] * 4)
            si = scene.ray_intersect(ray)
            em = si.emitter(scene)
            got.append(float(em.eval(si)[0]) if em is not None else 0.0)
        print(f"check: light {li} radiance at 560 nm seen from the normal side {got[0]:.6g}, "
              f"from behind {got[1]:.6g}")

    # 3. XYZ normalisation of the film: constant environments, emitters only.
    def env_xyz(radiance, spp=4096):
        sc = mi.load_dict({
            "type": "scene",
            "integrator": {"type": "path", "max_depth": 1},
            "sensor": {"type": "perspective", "film": {
                "type": "hdrfilm", "width": 8, "height": 8, "pixel_format": "xyz",
                "rfilter": {"type": "box"}}, "sampler": {"type": "independent"}},
            "env": {"type": "constant", "radiance": radiance},
        })
        return np.array(mi.render(sc, spp=spp)).reshape(-1, 3).mean(0)

    grid = parse_grid(s.get("render", {}).get("grid", "380:780:5"))
    flat = env_xyz({"type": "uniform", "value": 1.0})
    flat_grid = env_xyz(irregular(grid, np.ones(len(grid))))
    _, d65 = resolve_spd("D65", grid, pathlib.Path(scene_path).parent)
    explicit = env_xyz(irregular(grid, d65))
    builtin = env_xyz({"type": "d65"})
    print(f"check: flat unit radiance on 360-830 nm -> XYZ {[round(float(x), 4) for x in flat]} "
          f"(Y = 1 means Mitsuba divides by the integral of y-bar)")
    print(f"check: flat unit radiance on the grid {grid[0]:g}-{grid[-1]:g} nm -> XYZ "
          f"{[round(float(x), 4) for x in flat_grid]}")
    print(f"check: explicit D65 table (100 at 560 nm) -> Y {explicit[1]:.4f}; Mitsuba's d65 -> "
          f"Y {builtin[1]:.4f} (ratio {explicit[1] / builtin[1]:.3f})")

    # 4. Orientation (Cornell box): the red wall (x = 0) should be on the image's left.
    if {"red", "green"} <= set(s.get("materials", {})):
        d, _ = build(scene_path, width=32, height=32, spp=16, max_depth=2)
        img = np.array(mi.render(mi.load_dict(d)))
        left, right = img[12:20, :3].mean((0, 1)), img[12:20, -3:].mean((0, 1))
        print(f"check: X/Y at the image's left edge {left[0] / left[1]:.3f}, right edge "
              f"{right[0] / right[1]:.3f} (the red wall should be left: larger X/Y)")
    del dr


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene", nargs="?", default=str(ASSETS / "scenes" / "cornell_box.json"))
    ap.add_argument("--check", action="store_true", help="render probes that verify conventions")
    a = ap.parse_args()
    import mitsuba as mi

    mi.set_variant("scalar_spectral")
    try:
        _, notes = build(a.scene)
    except SceneError as e:
        sys.exit(f"error: {e}")
    print(f"Mitsuba {mi.__version__}, variant {mi.variant()}")
    for n in notes:
        print("  " + n)
    if a.check:
        check(a.scene)


if __name__ == "__main__":
    main()
