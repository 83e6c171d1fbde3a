"""Mitsuba 3 plugins for waverad assets.

``register()`` (after ``mitsuba.set_variant(...)``) adds two plugins:

- ``{"type": "waverad_bsdf", "filename": "x.wvr"}``: a compressed spectral BRDF, evaluated,
  sampled and given its pdf through the wavelet tree (the sampling waverad's renderer uses:
  f·cos θ per outgoing triangle, with a 10 % cosine-weighted defensive share). One-sided:
  zero below the surface, as a measured reflectance is.
- ``{"type": "waverad_luminaire", "filename": "lamp.wvr", "to_world": T, "scale": s}``: a
  point luminaire emitting the compressed spectral EDF (W·sr⁻¹·nm⁻¹, from an IES file), so
  IES data reaches Mitsuba. The EDF's directions are in the IES frame (nadir −z, C0 plane
  along +x); ``to_world`` places and turns it. Path tracers reach it by ``sample_direction``
  (a delta light); light tracers (``ptracer``) start rays with ``sample_ray``, directions
  drawn from the EDF's luminance tree.

Both work in the ``*_spectral`` variants, scalar and vectorised (``llvm_ad_spectral``,
``cuda_ad_spectral``). The plugins call into numpy, so vectorised variants need evaluated,
not symbolic, loops and calls: ``register()`` sets ``dr.JitFlag.SymbolicLoops`` and
``dr.JitFlag.SymbolicCalls`` off (Dr.Jit's documented flags). In a vectorised variant each
call evaluates a whole wavefront at once on all cores.

Wavelengths outside an asset's grid read its first or last sample (as waverad's renderer
does), so render over the asset's grid.
"""

from __future__ import annotations

import numpy as np

from . import WaveradError, read

__all__ = ["register", "WAVERAD_BSDF", "WAVERAD_LUMINAIRE"]

WAVERAD_BSDF = "waverad_bsdf"
WAVERAD_LUMINAIRE = "waverad_luminaire"

_registered: set[str] = set()


def _np3(v) -> np.ndarray:
    """A Dr.Jit 3-vector (scalar or wide) as an (N, 3) float64 array."""
    a = np.array(v, dtype=np.float64)
    if a.ndim == 1:
        return a.reshape(1, 3)
    return np.ascontiguousarray(a.reshape(3, -1).T)


def _np_spec(w) -> np.ndarray:
    """Dr.Jit wavelengths (4 per lane) as an (N, 4) array."""
    a = np.array(w, dtype=np.float64)
    if a.ndim == 1:
        return a.reshape(1, -1)
    return np.ascontiguousarray(a.reshape(a.shape[0], -1).T)


def _lambdas(w, grid: np.ndarray) -> np.ndarray:
    """The interaction's wavelengths (N, 4); unset ones (0, as Mitsuba's chi² adapters leave
    them) read the grid's first sample."""
    lam = _np_spec(w)
    return np.where(lam > 0, lam, grid[0])


def _np1(v) -> np.ndarray:
    return np.atleast_1d(np.array(v, dtype=np.float64)).ravel()


def _usable(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Directions with the unusable rows (zero or not finite: Mitsuba's inactive lanes)
    replaced by +z, and the mask of the usable ones."""
    ok = np.isfinite(d).all(axis=1) & (np.einsum("ij,ij->i", d, d) > 0)
    return np.where(ok[:, None], d, [[0.0, 0.0, 1.0]]), ok


def _rows(n: int, *arrays: np.ndarray) -> list[np.ndarray]:
    """Arrays with one row (a broadcast literal) repeated to n rows."""
    return [np.repeat(a, n, axis=0) if len(a) == 1 and n > 1 else a for a in arrays]


def register() -> None:
    """Registers ``waverad_bsdf`` and ``waverad_luminaire`` with the current Mitsuba variant."""
    import drjit as dr
    import mitsuba as mi

    variant = mi.variant()
    if variant is None or "spectral" not in variant:
        raise WaveradError(
            f"waverad's plugins need a spectral Mitsuba variant (scalar_spectral, "
            f"llvm_ad_spectral); the variant is {variant}"
        )
    if variant in _registered:
        return
    wide = not variant.startswith("scalar")
    if wide:
        dr.set_flag(dr.JitFlag.SymbolicLoops, False)
        dr.set_flag(dr.JitFlag.SymbolicCalls, False)

    def spectrum(values: np.ndarray):
        """(N, 4) values as the variant's Spectrum."""
        if wide:
            return mi.Spectrum(np.ascontiguousarray(values.T.astype(np.float32)))
        return mi.Spectrum(*[float(x) for x in values[0]])

    def floats(values: np.ndarray):
        if wide:
            return mi.Float(np.ascontiguousarray(values.astype(np.float32)))
        return mi.Float(float(values[0]))

    def vector(values: np.ndarray):
        if wide:
            return mi.Vector3f(np.ascontiguousarray(values.T.astype(np.float32)))
        return mi.Vector3f(*[float(x) for x in values[0]])

    class WaveradBSDF(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.filename = str(props["filename"])
            self.asset = read(self.filename)
            if self.asset.kind != "brdf":
                raise WaveradError(f"{self.filename}: a {self.asset.kind} asset, not a BRDF")
            self.grid = self.asset.wavelengths
            flags = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
            self.m_flags = flags
            self.m_components = [flags]

        def eval(self, ctx, si, wo, active=True):
            wi_l, wo_l, lam = _np3(si.wi), _np3(wo), _lambdas(si.wavelengths, self.grid)
            act = _np1(active).astype(bool)
            n = max(len(wi_l), len(wo_l), len(lam), len(act))
            wi_l, wo_l, lam, act = _rows(n, wi_l, wo_l, lam, act)
            (wi_l, a), (wo_l, b) = _usable(wi_l), _usable(wo_l)
            ok = (wi_l[:, 2] > 0) & (wo_l[:, 2] > 0) & act & a & b
            f = self.asset.eval(wi_l, wo_l, wavelengths=lam) * np.maximum(wo_l[:, 2], 0)[:, None]
            f[~ok] = 0.0
            return spectrum(f)

        def pdf(self, ctx, si, wo, active=True):
            wi_l, wo_l, act = _np3(si.wi), _np3(wo), _np1(active).astype(bool)
            n = max(len(wi_l), len(wo_l), len(act))
            wi_l, wo_l, act = _rows(n, wi_l, wo_l, act)
            (wi_l, a), (wo_l, b) = _usable(wi_l), _usable(wo_l)
            p = self.asset.pdf(wi_l, wo_l)
            p[~(act & a & b) | (wi_l[:, 2] <= 0)] = 0.0
            return floats(p)

        def eval_pdf(self, ctx, si, wo, active=True):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            wi_l, lam = _np3(si.wi), _lambdas(si.wavelengths, self.grid)
            s1, act = _np1(sample1), _np1(active).astype(bool)
            s2 = _np3(mi.Vector3f(sample2.x, sample2.y, 0.0))
            n = max(len(wi_l), len(lam), len(s1), len(s2), len(act))
            wi_l, lam, s1, s2, act = _rows(n, wi_l, lam, s1, s2, act)
            u = np.nan_to_num(np.column_stack([s1, s2[:, 0], s2[:, 1]]))
            wi_l, a = _usable(wi_l)
            ok = (wi_l[:, 2] > 0) & act & a
            up = np.array([[0.0, 0.0, 1.0]])
            wo_l, pdf = self.asset.sample(u, np.where(ok[:, None], wi_l, up))
            ok &= (pdf > 0) & (wo_l[:, 2] > 0)
            wi_s, wo_s = np.where(ok[:, None], wi_l, up), np.where(ok[:, None], wo_l, up)
            f = self.asset.eval(wi_s, wo_s, wavelengths=lam)
            weight = np.zeros_like(f)
            weight[ok] = f[ok] * (wo_l[ok, 2] / pdf[ok])[:, None]
            pdf[~ok] = 0.0
            bs = dr.zeros(mi.BSDFSample3f, n) if wide else dr.zeros(mi.BSDFSample3f)
            bs.wo = vector(wo_s)
            bs.pdf = floats(pdf)
            bs.eta = 1.0
            bs.sampled_type = +mi.BSDFFlags.GlossyReflection
            bs.sampled_component = 0
            return bs, spectrum(weight)

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"WaveradBSDF[filename={self.filename}, {self.asset!r}]"

    class WaveradLuminaire(mi.Emitter):
        def __init__(self, props):
            mi.Emitter.__init__(self, props)
            self.filename = str(props["filename"])
            self.asset = read(self.filename)
            if self.asset.kind != "edf":
                raise WaveradError(f"{self.filename}: a {self.asset.kind} asset, not an EDF")
            self.grid = self.asset.wavelengths
            self.scale = float(props.get("scale", 1.0))
            to_world = props.get("to_world", mi.ScalarTransform4f())
            self.to_world = np.array(to_world.matrix, dtype=np.float64).reshape(4, 4)
            self.position = self.to_world[:3, 3].copy()
            self.to_local = np.linalg.inv(self.to_world[:3, :3])
            self.m_flags = mi.EmitterFlags.DeltaPosition
            self.m_needs_sample_3 = False

        def sample_direction(self, it, sample, active=True):
            p, lam, act = _np3(it.p), _lambdas(it.wavelengths, self.grid), _np1(active).astype(bool)
            n = max(len(p), len(lam), len(act))
            p, lam, act = _rows(n, p, lam, act)
            act &= np.isfinite(p).all(axis=1)
            p = np.where(act[:, None], p, 0.0)
            d = self.position[None, :] - p
            dist = np.linalg.norm(d, axis=1)
            act &= dist > 0
            dist = np.where(dist > 0, dist, 1.0)
            d /= dist[:, None]
            d = np.where(act[:, None], d, [[0.0, 0.0, 1.0]])
            # Emission direction (luminaire -> point) in the luminaire's frame.
            local = (-d) @ self.to_local.T
            value = self.asset.eval(local, wavelengths=lam) * (self.scale / dist**2)[:, None]
            value[~act] = 0.0
            ds = dr.zeros(mi.DirectionSample3f, n) if wide else mi.DirectionSample3f()
            ds.p = vector(np.broadcast_to(self.position, p.shape))
            ds.n = vector(np.zeros_like(p))
            ds.d = vector(d)
            ds.dist = floats(dist)
            ds.pdf = floats(np.ones(n))
            ds.delta = True
            ds.emitter = mi.EmitterPtr(self) if wide else self
            return ds, spectrum(value)

        def pdf_direction(self, it, ds, active=True):
            return floats(np.zeros(len(_np3(it.p))))

        def eval_direction(self, it, ds, active=True):
            return spectrum(np.zeros((len(_np3(it.p)), 4)))

        def sample_ray(self, time, sample1, sample2, sample3, active=True):
            # Light tracing (ptracer): wavelengths as Mitsuba samples them for spectral
            # emitters without a spectrum of their own, the direction from the EDF's
            # luminance tree (its third number from the unused position sample).
            lam, lam_weight = mi.sample_rgb_spectrum(mi.sample_shifted(sample1))
            s3 = _np3(mi.Vector3f(sample3.x, sample3.y, 0.0))
            s2 = _np3(mi.Vector3f(sample2.x, sample2.y, 0.0))
            lam_np, lw, act = _lambdas(lam, self.grid), _np_spec(lam_weight), _np1(active)
            n = max(len(s3), len(s2), len(lam_np), len(lw), len(act))
            s3, s2, lam_np, lw, act = _rows(n, s3, s2, lam_np, lw, act.astype(bool))
            u = np.nan_to_num(np.column_stack([s2[:, 0], s3[:, 0], s3[:, 1]]))
            local, pdf = self.asset.sample(u)
            ok = act & (pdf > 0)
            local = np.where(ok[:, None], local, [[0.0, 0.0, -1.0]])
            value = self.asset.eval(local, wavelengths=lam_np) * self.scale
            weight = np.zeros_like(value)
            weight[ok] = value[ok] / pdf[ok, None] * lw[ok]
            d = local @ self.to_world[:3, :3].T
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            o = np.broadcast_to(self.position, d.shape)
            ray = mi.Ray3f(vector(o), vector(d), time, lam)
            return ray, spectrum(weight)

        def bbox(self):
            return mi.ScalarBoundingBox3f(mi.ScalarPoint3f(*self.position))

        def traverse(self, callback):
            pass

        def to_string(self):
            return f"WaveradLuminaire[filename={self.filename}, {self.asset!r}]"

    mi.register_bsdf(WAVERAD_BSDF, lambda props: WaveradBSDF(props))
    mi.register_emitter(WAVERAD_LUMINAIRE, lambda props: WaveradLuminaire(props))
    _registered.add(variant)
