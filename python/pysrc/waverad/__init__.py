"""waverad: compressed radiometric data in a sparse wavelet space.

Read, write, evaluate and sample waverad assets (``.wvr``: spectra, luminaire EDFs, spectral
BRDFs and phase functions) over numpy arrays, and compress new ones with the same core, the
same settings and the same targets as the ``waverad compress`` command line.

>>> import numpy as np, waverad
>>> asset, stats = waverad.compress("lambert:albedo=0.5", "brdf", level=2, ratio=8,
...                                 grid="400:700:20", timing_evals=0, source_samples=0)
>>> asset.eval(np.array([[0, 0, 1.0]]), np.array([[0, 0, 1.0]])).shape
(1, 16)

Every error from the core is raised as :class:`WaveradError` (a ``ValueError``) with the
core's message, which names the file, field or value at fault.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from . import _waverad
from ._waverad import WaveradError, leaf_directions

__all__ = [
    "Asset",
    "WaveradError",
    "read",
    "decode",
    "compress",
    "compress_spectrum",
    "compress_brdf",
    "compress_edf",
    "compress_phase",
    "leaf_directions",
    "to_colour",
    "from_colour",
]

__version__ = _waverad.__version__


def _dirs(a: Any, name: str) -> np.ndarray:
    """An (N, 3) float64 array from one direction (3,) or many (N, 3)."""
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 1:
        arr = arr.reshape(1, -1)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise WaveradError(f"{name}: expected shape (3,) or (N, 3), got {arr.shape}")
    return np.ascontiguousarray(arr)


def _wavelengths(a: Any) -> np.ndarray | None:
    """Wavelengths (K,) for every row, or (N, K) one set per row."""
    if a is None:
        return None
    arr = np.asarray(a, dtype=np.float64)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim > 2:
        raise WaveradError(f"wavelengths: expected shape (K,) or (N, K), got {arr.shape}")
    return np.ascontiguousarray(arr)


def _vec(a: Any, name: str) -> np.ndarray:
    arr = np.atleast_1d(np.asarray(a, dtype=np.float64))
    if arr.ndim != 1:
        raise WaveradError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    return np.ascontiguousarray(arr)


class Asset:
    """A compressed quantity: a spectrum, an EDF, a BRDF or a phase function.

    Made by :func:`read`, :func:`decode` or the ``compress`` functions. Evaluation and
    sampling are vectorised over rows of numpy arrays and run on all cores.
    """

    __slots__ = ("_native", "_header")

    def __init__(self, native: _waverad.Asset):
        self._native = native
        self._header: dict[str, Any] | None = None

    # --- what it is -------------------------------------------------------------------
    @property
    def kind(self) -> str:
        """``spectrum``, ``edf``, ``reflectance``, ``brdf`` or ``phase``."""
        return self._native.kind

    @property
    def header(self) -> dict[str, Any]:
        """The asset's JSON header as a dict (kind, grid, spaces, settings, stats, metadata)."""
        if self._header is None:
            self._header = json.loads(self._native.header_json())
        return self._header

    @property
    def stats(self) -> dict[str, Any] | None:
        """The statistics recorded at compression time (kept, ratio, bytes, e(L1), e(L2), …)."""
        return self.header.get("stats")

    @property
    def directional_spaces(self) -> int:
        """Number of directional spaces: 2 for a BRDF, 1 for an EDF, 0 for a spectrum."""
        return self._native.directional_spaces

    @property
    def mu_only(self) -> bool:
        """True for a μ-only spectral phase function (a function of the scattering cosine)."""
        return self._native.mu_only

    @property
    def wavelengths(self) -> np.ndarray | None:
        """The grid's wavelengths in nm (None for a monochrome asset)."""
        return self._native.wavelengths()

    # --- bytes ------------------------------------------------------------------------
    def to_bytes(self) -> bytes:
        """The encoded asset (what :meth:`write` writes)."""
        return self._native.to_bytes()

    def write(self, path: str | os.PathLike[str]) -> None:
        """Writes the asset to ``path`` atomically (a temporary file renamed over it)."""
        self._native.write(os.fspath(path))

    # --- values -----------------------------------------------------------------------
    def spectrum(self) -> np.ndarray:
        """A spectrum asset's values on its grid."""
        return self._native.spectrum()

    def eval(self, wi: Any, wo: Any = None, wavelengths: Any = None) -> np.ndarray:
        """Values at directions ``wi`` (EDF) or direction pairs ``(wi, wo)`` (BRDF, sphere ×
        sphere phase function), each (N, 3) or (3,), unit or not (they are normalised).

        Returns (N, len(grid)) spectra (a monochrome asset: (N, 1)), or the values at
        ``wavelengths`` in nm, (K,) for every row or (N, K) one set per row, read linearly
        between grid samples as waverad's renderer reads them. A BRDF's directions are in its local frame (z the normal); an EDF's in
        the luminaire's (the IES frame: nadir is −z). Values are clamped at zero.
        """
        w = _wavelengths(wavelengths)
        return self._native.eval(
            _dirs(wi, "wi"), None if wo is None else _dirs(wo, "wo"), w
        )

    def eval_mu(self, mu: Any, wavelengths: Any = None) -> np.ndarray:
        """A μ-only phase function at scattering cosines ``mu`` (N,): (N, len(grid)) or at
        ``wavelengths`` (nm)."""
        w = _wavelengths(wavelengths)
        return self._native.eval_mu(_vec(mu, "mu"), w)

    # --- sampling ---------------------------------------------------------------------
    def sample(self, u: Any, wi: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Importance-sampled directions and their densities per unit solid angle.

        A BRDF: the second direction given ``wi`` (N, 3), from ``u`` (N, 3) uniform numbers,
        drawn through the wavelet tree from f·cos θ with a defensive cosine share (waverad's
        renderer's sampling). An EDF: emission directions from ``u`` alone. Rows that draw
        nothing get a zero direction and a zero pdf.
        """
        u = np.ascontiguousarray(np.asarray(u, dtype=np.float64).reshape(-1, 3))
        return self._native.sample(u, None if wi is None else _dirs(wi, "wi"))

    def pdf(self, wi: Any, wo: Any = None) -> np.ndarray:
        """The density of :meth:`sample`: a BRDF's at pairs (wi, wo), an EDF's at ``wi``."""
        return self._native.pdf(_dirs(wi, "wi"), None if wo is None else _dirs(wo, "wo"))

    def sample_mu(self, wavelength: float, u: Any) -> tuple[np.ndarray, np.ndarray]:
        """A μ-only phase function's cosines drawn at the grid wavelength nearest to
        ``wavelength`` (nm) from uniform ``u`` (N,), with their densities per solid angle."""
        return self._native.sample_mu(float(wavelength), _vec(u, "u"))

    def pdf_mu(self, wavelength: float, mu: Any) -> np.ndarray:
        """The density of :meth:`sample_mu` at cosines ``mu``."""
        return self._native.pdf_mu(float(wavelength), _vec(mu, "mu"))

    def __repr__(self) -> str:
        return repr(self._native)


def read(path: str | os.PathLike[str]) -> Asset:
    """Reads a ``.wvr`` asset (checked: length, checksum, header, every count and index)."""
    return Asset(_waverad.read(os.fspath(path)))


def decode(data: bytes, name: str = "(bytes)") -> Asset:
    """Decodes ``.wvr`` bytes."""
    return Asset(_waverad.Asset.decode(bytes(data), name))


def _report(native_and_json: tuple[_waverad.Asset, str]) -> tuple[Asset, dict[str, Any]]:
    native, text = native_and_json
    return Asset(native), json.loads(text)


def compress(input: str, kind: str, **options: Any) -> tuple[Asset, dict[str, Any]]:
    """Compresses what ``waverad compress INPUT --kind KIND`` compresses, with its options.

    ``input`` is a file (an RGL ``.bsdf``, a MERL ``.binary``, a BRDF ``.csv``, an IES file,
    a spectrum file) or an analytic specification (``ggx:gold:alpha=0.3``, ``hg:g=0.8``,
    ``fog``, ``cie:D65`` …). ``kind`` is ``brdf``, ``phase``, ``edf`` or ``spectrum``. The
    options are the command line's, with underscores: ``level``, ``level_in``, ``grid``
    (``"START:END:STEP"`` nm), ``ratio`` or ``error`` (the target), ``eps_in``, ``eps_out``,
    ``eps_spec``, ``adaptive``, ``global_thresholds``, ``generic``, ``basis``, ``mode``,
    ``spd``, ``sphere_basis``, ``angle_level``, ``angle_basis``, ``angle_mode``,
    ``timing_evals``, ``source_samples``; for spectra ``ratio``, ``error``, ``keep``,
    ``basis``, ``mode``, ``criterion`` and ``illuminant``.

    Returns the asset and the report as a dict with the command line's ``--json`` keys.
    """
    if kind == "spectrum":
        return _report(_waverad.compress_spectrum(input=input, **options))
    return _report(_waverad.compress_job(input, kind, **options))


def _grid_of(wavelengths: Any) -> tuple[float, float]:
    w = _vec(wavelengths, "wavelengths")
    if len(w) < 2:
        raise WaveradError("wavelengths: at least 2 samples")
    step = (w[-1] - w[0]) / (len(w) - 1)
    if not step > 0 or not np.allclose(np.diff(w), step, rtol=1e-6, atol=1e-9):
        raise WaveradError(
            "wavelengths: a uniform increasing grid is needed (resample first, e.g. with "
            "colour's SpectralDistribution.align)"
        )
    return float(w[0]), float(step)


def compress_spectrum(
    values: Any, wavelengths: Any, **options: Any
) -> tuple[Asset, dict[str, Any]]:
    """Compresses one spectrum sampled at uniformly spaced ``wavelengths`` (nm).

    Options: ``ratio``, ``error`` (e(L2) in percent) or ``keep`` (coefficients), ``basis``
    (``auto`` or a wavelet name), ``mode``, ``criterion`` (``l2``, ``xyz``, ``de2000``),
    ``illuminant``, ``name``. Returns the asset and the report dict of ``waverad compress
    --kind spectrum --json``.
    """
    v = _vec(values, "values")
    start, step = _grid_of(wavelengths)
    if len(v) != len(_vec(wavelengths, "wavelengths")):
        raise WaveradError("values and wavelengths must have the same length")
    return _report(
        _waverad.compress_spectrum(values=v, start_nm=start, step_nm=step, **options)
    )


def _spectral_array(
    values: Any, wavelengths: Any, axes: tuple[str, ...]
) -> tuple[Any, float, float]:
    """``values`` as a contiguous float64 array with one axis per name in ``axes`` (spectra
    on the last) and the grid of ``wavelengths``, checked against each other."""
    arr = np.ascontiguousarray(np.asarray(values, dtype=np.float64))
    if arr.ndim != len(axes):
        raise WaveradError(f"values: expected shape ({', '.join(axes)}), got {arr.shape}")
    start, step = _grid_of(wavelengths)
    if arr.shape[-1] != len(_vec(wavelengths, "wavelengths")):
        raise WaveradError("values' last axis and wavelengths must have the same length")
    return arr, start, step


def compress_brdf(
    values: Any, wavelengths: Any, **options: Any
) -> tuple[Asset, dict[str, Any]]:
    """Compresses a BRDF tabulated on the finest triangles of two hemispheres.

    ``values`` has shape (n_in, n_out, len(wavelengths)), n = 4·4^L; row i of axis 0 (1) is
    the triangle whose centroid is ``leaf_directions("hemisphere", L)[i]``. Options:
    ``ratio``, ``error``, ``eps_in``, ``eps_out``, ``eps_spec``, ``adaptive``,
    ``global_thresholds``, ``basis``, ``mode``, ``timing_evals``, ``name``.
    """
    arr, start, step = _spectral_array(values, wavelengths, ("n_in", "n_out", "n_lambda"))
    return _report(_waverad.compress_brdf_array(arr, start, step, **options))


def compress_edf(
    values: Any, wavelengths: Any, **options: Any
) -> tuple[Asset, dict[str, Any]]:
    """Compresses an EDF tabulated on the finest triangles of the sphere.

    ``values`` has shape (n, len(wavelengths)), n = 8·4^L: the spectral radiant intensity
    (W·sr⁻¹·nm⁻¹) of the triangle whose centroid is ``leaf_directions("sphere", L)[i]``.
    Haar on the sphere (the vertex bases need point values). Options: ``ratio``, ``error``,
    ``eps_out`` (directional), ``eps_spec``, ``adaptive``, ``global_thresholds``, ``basis``,
    ``mode``, ``timing_evals``, ``name``.
    """
    arr, start, step = _spectral_array(values, wavelengths, ("n", "n_lambda"))
    return _report(_waverad.compress_edf_array(arr, start, step, **options))


def compress_phase(mu: Any, p: Any, **options: Any) -> tuple[Asset, dict[str, Any]]:
    """Compresses a phase function given as samples ``p`` (1/sr) at strictly increasing
    scattering cosines ``mu`` in [−1, 1] (μ = 1 forward; linear between samples), tabulated
    sphere × sphere at ``level`` (default 4). Options: ``level``, ``ratio``, ``error``,
    ``eps_in``, ``eps_out``, ``adaptive``, ``global_thresholds``, ``timing_evals``, ``name``.
    """
    return _report(_waverad.compress_phase_array(_vec(mu, "mu"), _vec(p, "p"), **options))


def to_colour(asset: Asset, name: str | None = None):
    """A spectrum asset (or any asset's spectrum given as values) as a
    ``colour.SpectralDistribution`` (needs colour-science)."""
    import colour

    if asset.kind != "spectrum":
        raise WaveradError(f"a {asset.kind} asset is not one spectrum: evaluate it first")
    return colour.SpectralDistribution(
        dict(zip(asset.wavelengths.tolist(), asset.spectrum().tolist())),
        name=name or asset.header["metadata"]["source"],
    )


def from_colour(sd: Any, **options: Any) -> tuple[Asset, dict[str, Any]]:
    """Compresses a ``colour.SpectralDistribution``; a non-uniform one is first aligned to
    its own range at its smallest interval (colour's interpolation). Options as for
    :func:`compress_spectrum`."""
    import colour

    w = np.asarray(sd.wavelengths, dtype=np.float64)
    steps = np.diff(w)
    if len(w) > 1 and not np.allclose(steps, steps[0]):
        shape = colour.SpectralShape(w[0], w[-1], float(steps.min()))
        sd = sd.copy().align(shape)
        w = np.asarray(sd.wavelengths, dtype=np.float64)
    options.setdefault("name", sd.name)
    return compress_spectrum(np.asarray(sd.values, dtype=np.float64), w, **options)
