//! The native part of the `waverad` Python package: assets read, written, evaluated and
//! sampled over numpy arrays, and compression through the same core job as `waverad
//! compress` (`waverad::quantity::job`). The Python layer (`pysrc/waverad/__init__.py`) adds
//! the dictionaries, colour-science conversions and the Mitsuba plugins.

// Python functions take the command line's options as keyword arguments.
#![allow(clippy::too_many_arguments)]

use std::sync::{Arc, OnceLock};

use glam::DVec3;
use numpy::ndarray::{Array1, Array2, ArrayView2, Axis};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3,
    PyReadonlyArrayDyn,
};
use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use rayon::prelude::*;
use waverad::quantity::asset::{self, Asset, Header};
use waverad::quantity::directional::{Compressed, QuantityKind, Tabulated};
use waverad::quantity::job::{self, CompressJob, JobKind};
use waverad::quantity::pipeline::{BrdfTable, CompressionTarget};
use waverad::render::material::{BsdfSampling, MaterialModel};
use waverad::render::medium::MuSampler;
use waverad::render::spectral::Wavelengths;
use waverad::sampling::SamplingTree;
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::Mode;
use waverad::wavelet::nested::ThresholdMode;
use waverad::wavelet::octa::Domain;
use waverad::wavelet::sphere::SphereMesh;

create_exception!(
    _waverad,
    WaveradError,
    PyValueError,
    "An error from waverad's core: a bad file, specification, setting or array, with the \
     core's message (which names the file, field or value)."
);

fn err(e: impl std::fmt::Display) -> PyErr {
    WaveradError::new_err(e.to_string())
}

/// Directions (N, 3) and their densities (N,), as numpy arrays.
type Drawn<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);
/// Cosines (N,) and their densities (N,).
type DrawnMu<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// Stop level and defensive share of an EDF's emission-sampling tree (the renderer's).
const EDF_TREE_STOP: usize = 5;
const EDF_TREE_DEFENSIVE: f64 = 0.1;

/// A decoded asset, with the bytes it was read from and its samplers built on first use.
struct Inner {
    header: Header,
    asset: Asset,
    bytes: Vec<u8>,
    material: OnceLock<MaterialModel>,
    edf_tree: OnceLock<SamplingTree>,
    mu_sampler: OnceLock<Result<MuSampler, String>>,
}

/// A waverad asset (`.wvr`): a compressed spectrum, EDF, BRDF or phase function.
#[pyclass(module = "waverad._waverad", name = "Asset", frozen)]
struct PyAsset {
    inner: Arc<Inner>,
}

impl PyAsset {
    fn from_bytes(bytes: Vec<u8>, name: &str) -> PyResult<PyAsset> {
        let (header, asset) = asset::decode_with_header(&bytes, name).map_err(err)?;
        Ok(PyAsset {
            inner: Arc::new(Inner {
                header,
                asset,
                bytes,
                material: OnceLock::new(),
                edf_tree: OnceLock::new(),
                mu_sampler: OnceLock::new(),
            }),
        })
    }

    fn grid(&self) -> Option<WavelengthGrid> {
        match &self.inner.asset {
            Asset::Spectrum(s) => Some(s.grid),
            Asset::PhaseMu(c) => Some(c.grid),
            _ => self.inner.header.grid,
        }
    }

    fn spectral(&self) -> PyResult<&Compressed<Vec<f64>>> {
        match &self.inner.asset {
            Asset::Spectral(c) => Ok(c),
            _ => Err(err(format!(
                "this is a {} asset, not a spectral directional one",
                self.inner.header.kind.word()
            ))),
        }
    }
}

/// Unit directions from an (N, 3) array; an error names the first row that is not finite
/// or has zero length.
fn directions(a: ArrayView2<'_, f64>, what: &str) -> PyResult<Vec<DVec3>> {
    if a.ncols() != 3 {
        return Err(err(format!(
            "{what}: expected an array of shape (N, 3), got (N, {})",
            a.ncols()
        )));
    }
    a.outer_iter()
        .enumerate()
        .map(|(i, r)| {
            let d = DVec3::new(r[0], r[1], r[2]);
            let l = d.length();
            if l.is_finite() && l > 0.0 {
                Ok(d / l)
            } else {
                Err(err(format!(
                    "{what}[{i}] = ({}, {}, {}): not a direction",
                    r[0], r[1], r[2]
                )))
            }
        })
        .collect()
}

/// Wavelengths per row at most this many are read from the two grid samples each needs
/// (`Compressed::eval_at_with_scratch`), not from the whole synthesised spectrum: the
/// renderer's hero-wavelength evaluation, and Mitsuba's four wavelengths per lane.
const FEW_WAVELENGTHS: usize = 4;

/// The values at a few wavelengths per row without the full synthesis, or None when the
/// rows ask for more (or the grid has one sample).
fn eval_rows_at(
    c: &Compressed<Vec<f64>>,
    grid: WavelengthGrid,
    dirs: &[Vec<DVec3>],
    at: &At,
) -> Option<Array2<f64>> {
    let (values, per_row, shared) = match at {
        At::Shared(w) => (w.as_slice(), w.len(), true),
        At::PerRow { values, per_row } => (values.as_slice(), *per_row, false),
        At::All => return None,
    };
    if per_row > FEW_WAVELENGTHS || grid.len < 2 {
        return None;
    }
    let rows: Vec<f64> = dirs
        .par_iter()
        .enumerate()
        .map_init(
            || (c.scratch(), Vec::new(), Vec::new()),
            |(s, samples, vals), (r, d)| {
                let w = if shared {
                    values
                } else {
                    &values[r * per_row..(r + 1) * per_row]
                };
                samples.clear();
                let mut frac = [0.0; FEW_WAVELENGTHS];
                for (f, l) in frac.iter_mut().zip(w) {
                    let (i, t) = grid.position(*l);
                    *f = t;
                    samples.extend([i, i + 1]);
                }
                vals.resize(samples.len(), 0.0);
                c.eval_at_with_scratch(d, samples, vals, s);
                (0..w.len())
                    .map(|j| vals[2 * j] * (1.0 - frac[j]) + vals[2 * j + 1] * frac[j])
                    .collect::<Vec<f64>>()
            },
        )
        .flatten()
        .collect();
    Some(Array2::from_shape_vec((dirs.len(), per_row), rows).expect("rows of equal length"))
}

fn check_wavelengths(w: &[f64]) -> PyResult<()> {
    match w.iter().position(|l| !l.is_finite() || *l <= 0.0) {
        Some(i) => Err(err(format!(
            "wavelengths[{i}] = {}: not a wavelength in nm",
            w[i]
        ))),
        None => Ok(()),
    }
}

/// Wavelengths to read an evaluation at: one set for every row, or one set per row.
enum At {
    All,
    Shared(Vec<f64>),
    PerRow { values: Vec<f64>, per_row: usize },
}

impl At {
    /// From an optional 1-D (K,) or 2-D (N, K) array; `rows` is N.
    fn new(w: Option<PyReadonlyArrayDyn<'_, f64>>, rows: usize) -> PyResult<At> {
        let Some(w) = w else { return Ok(At::All) };
        let a = w.as_array();
        let values: Vec<f64> = a.iter().copied().collect();
        check_wavelengths(&values)?;
        if a.shape().last() == Some(&0) {
            return Err(err("wavelengths: empty; give at least one wavelength (nm)"));
        }
        match a.shape() {
            [_] => Ok(At::Shared(values)),
            [n, k] if *n == rows => Ok(At::PerRow {
                values,
                per_row: *k,
            }),
            shape => Err(err(format!(
                "wavelengths: expected shape (K,) or ({rows}, K), got {shape:?}"
            ))),
        }
    }
}

/// The rows of an evaluation: the full spectrum per direction (pair), or its values at
/// the wavelengths asked for.
fn finish_rows(rows: Vec<Vec<f64>>, grid: Option<WavelengthGrid>, at: &At) -> Array2<f64> {
    let rows: Vec<Vec<f64>> = match (grid, at) {
        (Some(g), At::Shared(w)) => rows
            .iter()
            .map(|r| w.iter().map(|l| g.read(r, *l)).collect())
            .collect(),
        (Some(g), At::PerRow { values, per_row }) => rows
            .iter()
            .zip(values.chunks_exact(*per_row))
            .map(|(r, w)| w.iter().map(|l| g.read(r, *l)).collect())
            .collect(),
        _ => rows,
    };
    let m = rows.first().map_or(0, Vec::len);
    let flat: Vec<f64> = rows.into_iter().flatten().collect();
    Array2::from_shape_vec((flat.len().checked_div(m).unwrap_or(0), m), flat)
        .expect("rows of equal length")
}

#[pymethods]
impl PyAsset {
    /// Reads an asset from `.wvr` bytes (`name` appears in error messages).
    #[staticmethod]
    #[pyo3(signature = (data, name = "(bytes)"))]
    fn decode(data: &[u8], name: &str) -> PyResult<PyAsset> {
        PyAsset::from_bytes(data.to_vec(), name)
    }

    /// The asset's header as JSON text (kind, grid, spaces, settings, statistics, metadata).
    fn header_json(&self) -> PyResult<String> {
        serde_json::to_string(&self.inner.header).map_err(err)
    }

    /// `spectrum`, `edf`, `reflectance`, `brdf` or `phase`.
    #[getter]
    fn kind(&self) -> &'static str {
        self.inner.header.kind.word()
    }

    /// Number of directional spaces (0 for a spectrum and a μ-only phase function).
    #[getter]
    fn directional_spaces(&self) -> usize {
        match &self.inner.asset {
            Asset::Spectral(c) => c.meshes.len(),
            Asset::Mono(c) => c.meshes.len(),
            Asset::Spectrum(_) | Asset::PhaseMu(_) => 0,
        }
    }

    /// Whether the asset is a μ-only phase function (a function of the scattering cosine).
    #[getter]
    fn mu_only(&self) -> bool {
        matches!(self.inner.asset, Asset::PhaseMu(_))
    }

    /// The grid's wavelengths in nm, or None for a monochrome asset.
    fn wavelengths<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.grid().map(|g| {
            (0..g.len)
                .map(|i| g.wavelength(i))
                .collect::<Vec<_>>()
                .into_pyarray(py)
        })
    }

    /// The encoded asset.
    fn to_bytes<'py>(&self, py: Python<'py>) -> Bound<'py, PyBytes> {
        PyBytes::new(py, &self.inner.bytes)
    }

    /// Writes the asset to `path` atomically (a temporary file renamed over it).
    fn write(&self, path: std::path::PathBuf) -> PyResult<()> {
        asset::write(&path, &self.inner.bytes).map_err(err)
    }

    /// A spectrum asset's values on its grid.
    fn spectrum<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        match &self.inner.asset {
            Asset::Spectrum(s) => Ok(s.reconstruct().into_pyarray(py)),
            _ => Err(err(format!(
                "this is a {} asset: evaluate it at directions with eval()",
                self.kind()
            ))),
        }
    }

    /// Values at direction (pairs): `wi` (N, 3) for an EDF, `wi` and `wo` for a BRDF or a
    /// sphere × sphere phase function; returns (N, len(grid)) spectra, or (N, 1) for a
    /// monochrome asset, or the values at `wavelengths` (nm, linear between grid samples).
    #[pyo3(signature = (wi, wo = None, wavelengths = None))]
    fn eval<'py>(
        &self,
        py: Python<'py>,
        wi: PyReadonlyArray2<'py, f64>,
        wo: Option<PyReadonlyArray2<'py, f64>>,
        wavelengths: Option<PyReadonlyArrayDyn<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let spaces = self.directional_spaces();
        if spaces == 0 {
            return Err(err(format!(
                "this {} asset has no directional space: use {}",
                self.kind(),
                if self.mu_only() {
                    "eval_mu()"
                } else {
                    "spectrum()"
                }
            )));
        }
        let a = directions(wi.as_array(), "wi")?;
        let b = match (&wo, spaces) {
            (Some(w), 2) => Some(directions(w.as_array(), "wo")?),
            (None, 2) => {
                return Err(err(
                    "this asset is a function of two directions: give wi and wo",
                ));
            }
            (Some(_), _) => return Err(err("this asset has one directional space: give wi only")),
            (None, _) => None,
        };
        if let Some(b) = &b
            && b.len() != a.len()
        {
            return Err(err(format!(
                "wi has {} rows and wo {}: give one pair per row",
                a.len(),
                b.len()
            )));
        }
        let at = At::new(wavelengths, a.len())?;
        let dirs: Vec<Vec<DVec3>> = (0..a.len())
            .map(|i| match &b {
                Some(b) => vec![a[i], b[i]],
                None => vec![a[i]],
            })
            .collect();
        if let (Asset::Spectral(c), Some(g)) = (&self.inner.asset, self.grid())
            && let Some(a) = py.detach(|| eval_rows_at(c, g, &dirs, &at))
        {
            return Ok(a.into_pyarray(py));
        }
        let inner = self.inner.clone();
        let rows = py.detach(move || match &inner.asset {
            Asset::Spectral(c) => eval_rows(c, &dirs),
            Asset::Mono(c) => eval_rows(c, &dirs),
            _ => unreachable!("directional"),
        });
        Ok(finish_rows(rows, self.grid(), &at).into_pyarray(py))
    }

    /// A μ-only phase function's values at scattering cosines `mu` (N,): (N, len(grid)), or
    /// at `wavelengths` (nm).
    #[pyo3(signature = (mu, wavelengths = None))]
    fn eval_mu<'py>(
        &self,
        py: Python<'py>,
        mu: PyReadonlyArray1<'py, f64>,
        wavelengths: Option<PyReadonlyArrayDyn<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let Asset::PhaseMu(c) = &self.inner.asset else {
            return Err(err(format!(
                "this {} asset is not a μ-only phase function",
                self.kind()
            )));
        };
        let mu = mu.as_array().to_vec();
        if let Some(i) = mu.iter().position(|m| !(-1.0..=1.0).contains(m)) {
            return Err(err(format!("mu[{i}] = {}: not a cosine in [-1, 1]", mu[i])));
        }
        let at = At::new(wavelengths, mu.len())?;
        let rows: Vec<Vec<f64>> = py.detach(|| mu.par_iter().map(|m| c.eval(*m)).collect());
        Ok(finish_rows(rows, Some(c.grid), &at).into_pyarray(py))
    }

    /// Draws directions by the asset's importance sampling, with their densities per unit
    /// solid angle. A BRDF: the second direction given the first, `wi` (N, 3) and `u` (N, 3)
    /// uniform numbers, from f·cos θ through the wavelet tree with a defensive cosine share
    /// (the renderer's sampling); rows that draw nothing get a zero direction and pdf 0. An
    /// EDF: emission directions from `u` alone (luminance × solid angle, uniform defensive
    /// share).
    #[pyo3(signature = (u, wi = None))]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        u: PyReadonlyArray2<'py, f64>,
        wi: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Drawn<'py>> {
        let u = u.as_array();
        if u.ncols() != 3 {
            return Err(err(format!(
                "u: expected an array of shape (N, 3), got (N, {})",
                u.ncols()
            )));
        }
        let us: Vec<[f64; 3]> = u
            .outer_iter()
            .map(|r| [r[0], r[1], r[2]].map(|x| x.clamp(0.0, 1.0 - f64::EPSILON / 2.0)))
            .collect();
        let out: Vec<Option<(DVec3, f64)>> = match (self.directional_spaces(), wi) {
            (2, Some(wi)) => {
                let wi = directions(wi.as_array(), "wi")?;
                if wi.len() != us.len() {
                    return Err(err("wi and u must have the same number of rows"));
                }
                let m = self.material()?;
                py.detach(|| {
                    wi.par_iter()
                        .zip(&us)
                        .map(|(w, u)| {
                            let mut weight = [0.0];
                            m.sample(
                                *w,
                                *u,
                                BsdfSampling::Wavelet,
                                &one_wavelength(),
                                &mut weight,
                            )
                            .map(|s| (s.wi, s.pdf))
                        })
                        .collect()
                })
            }
            (1, None) => {
                let t = self.edf_tree()?;
                py.detach(|| {
                    us.par_iter()
                        .map(|u| t.sample(*u).map(|s| (s.dir, s.pdf)))
                        .collect()
                })
            }
            (2, None) => return Err(err("a BRDF is sampled given wi: give wi (N, 3)")),
            _ => {
                return Err(err(format!(
                    "sample() takes a BRDF or an EDF; this is a {} asset{}",
                    self.kind(),
                    if self.mu_only() {
                        " (use sample_mu())"
                    } else {
                        ""
                    }
                )));
            }
        };
        let mut dirs = Array2::<f64>::zeros((out.len(), 3));
        let mut pdf = Array1::<f64>::zeros(out.len());
        for (i, o) in out.iter().enumerate() {
            if let Some((d, p)) = o {
                dirs[[i, 0]] = d.x;
                dirs[[i, 1]] = d.y;
                dirs[[i, 2]] = d.z;
                pdf[i] = *p;
            }
        }
        Ok((dirs.into_pyarray(py), pdf.into_pyarray(py)))
    }

    /// The density of [`sample`] per unit solid angle: a BRDF's at (wi, wo) pairs, an EDF's
    /// at directions `wi`.
    #[pyo3(signature = (wi, wo = None))]
    fn pdf<'py>(
        &self,
        py: Python<'py>,
        wi: PyReadonlyArray2<'py, f64>,
        wo: Option<PyReadonlyArray2<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let a = directions(wi.as_array(), "wi")?;
        let out: Vec<f64> = match (self.directional_spaces(), wo) {
            (2, Some(wo)) => {
                let b = directions(wo.as_array(), "wo")?;
                if b.len() != a.len() {
                    return Err(err("wi and wo must have the same number of rows"));
                }
                let m = self.material()?;
                py.detach(|| {
                    a.par_iter()
                        .zip(&b)
                        .map(|(x, y)| m.pdf(*x, *y, BsdfSampling::Wavelet))
                        .collect()
                })
            }
            (1, None) => {
                let t = self.edf_tree()?;
                a.iter().map(|d| t.pdf(*d)).collect()
            }
            _ => {
                return Err(err(
                    "pdf() takes a BRDF's (wi, wo) pairs or an EDF's directions wi",
                ));
            }
        };
        Ok(out.into_pyarray(py))
    }

    /// A μ-only phase function's sampling at one of its grid's wavelengths (the nearest to
    /// `wavelength` nm): scattering cosines drawn from uniform `u` (N,), and their densities
    /// per unit solid angle (the sampled cell's share over its solid angle, exact).
    fn sample_mu<'py>(
        &self,
        py: Python<'py>,
        wavelength: f64,
        u: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<DrawnMu<'py>> {
        let (s, i) = self.mu_sampler(wavelength)?;
        let us = u.as_array();
        let mu: Vec<f64> = us
            .iter()
            .map(|u| s.sample_at(i, u.clamp(0.0, 1.0 - f64::EPSILON / 2.0)))
            .collect();
        let pdf: Vec<f64> = mu.iter().map(|m| s.pdf_at(*m, i)).collect();
        Ok((mu.into_pyarray(py), pdf.into_pyarray(py)))
    }

    /// The density of [`sample_mu`] at cosines `mu` for the grid wavelength nearest to
    /// `wavelength` nm.
    fn pdf_mu<'py>(
        &self,
        py: Python<'py>,
        wavelength: f64,
        mu: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (s, i) = self.mu_sampler(wavelength)?;
        Ok(mu
            .as_array()
            .iter()
            .map(|m| s.pdf_at(m.clamp(-1.0, 1.0), i))
            .collect::<Vec<_>>()
            .into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        let h = &self.inner.header;
        let levels: Vec<String> = h.directional.iter().map(|d| d.level.to_string()).collect();
        format!(
            "<waverad.Asset {}{}{}, {} bytes>",
            h.kind.word(),
            if levels.is_empty() {
                String::new()
            } else {
                format!(" level {}", levels.join("×"))
            },
            self.grid()
                .map(|g| format!(", {} λ from {} nm", g.len, g.start_nm))
                .unwrap_or_default(),
            self.inner.bytes.len()
        )
    }
}

impl PyAsset {
    fn material(&self) -> PyResult<&MaterialModel> {
        let c = self.spectral()?;
        if c.kind != QuantityKind::Brdf {
            return Err(err(format!(
                "this {} asset is not a BRDF",
                self.inner.header.kind.word()
            )));
        }
        let grid = self
            .grid()
            .ok_or_else(|| err("a BRDF asset without a grid"))?;
        Ok(self
            .inner
            .material
            .get_or_init(|| MaterialModel::compressed(Arc::new(c.clone()), grid)))
    }

    fn edf_tree(&self) -> PyResult<&SamplingTree> {
        let c = self.spectral()?;
        let grid = self
            .grid()
            .ok_or_else(|| err("an EDF asset without a grid"))?;
        let stop = EDF_TREE_STOP.min(c.meshes[0].level);
        Ok(self
            .inner
            .edf_tree
            .get_or_init(|| waverad::sampling::edf_tree(c, grid, stop, EDF_TREE_DEFENSIVE)))
    }

    fn mu_sampler(&self, wavelength: f64) -> PyResult<(&MuSampler, usize)> {
        let Asset::PhaseMu(c) = &self.inner.asset else {
            return Err(err(format!(
                "this {} asset is not a μ-only phase function",
                self.kind()
            )));
        };
        let g = c.grid;
        if !wavelength.is_finite() {
            return Err(err("wavelength: not a number"));
        }
        let i = (((wavelength - g.start_nm) / g.step_nm).round().max(0.0) as usize).min(g.len - 1);
        match self.inner.mu_sampler.get_or_init(|| MuSampler::new(c, g)) {
            Ok(s) => Ok((s, i)),
            Err(e) => Err(err(e)),
        }
    }
}

/// One wavelength for the material calls that need one (none of a BRDF's sampling does).
fn one_wavelength() -> Wavelengths {
    Wavelengths {
        lambda: vec![550.0],
        index: vec![0],
        frac: vec![0.0],
        xyz_weight: vec![[0.0; 3]],
        single: false,
    }
}

fn eval_rows<S: waverad::wavelet::nested::Compressible>(
    c: &Compressed<S>,
    dirs: &[Vec<DVec3>],
) -> Vec<Vec<f64>> {
    dirs.par_iter()
        .map_init(
            || c.scratch(),
            |s, d| {
                let mut out = vec![0.0; c.value_len()];
                c.eval_with_scratch(d, &mut out, s);
                out
            },
        )
        .collect()
}

/// Reads a `.wvr` asset (checked: length, checksum, header, every count and index).
#[pyfunction]
fn read(path: std::path::PathBuf) -> PyResult<PyAsset> {
    let limits = waverad::io::Limits::for_assets();
    let bytes = asset::read_bytes(&path, &limits).map_err(err)?;
    PyAsset::from_bytes(bytes, &path.display().to_string())
}

fn parse_grid(g: &str) -> PyResult<WavelengthGrid> {
    WavelengthGrid::parse(g).map_err(|e| err(format!("grid '{g}': {e}")))
}

fn parse_mode(s: &str, what: &str) -> PyResult<Mode> {
    Mode::parse(s).ok_or_else(|| {
        err(format!(
            "{what} '{s}': not a boundary mode (periodization, symmetric, zero, …)"
        ))
    })
}

fn target_of(ratio: Option<f64>, error: Option<f64>, any_eps: bool) -> PyResult<CompressionTarget> {
    match (ratio, error) {
        (Some(_), Some(_)) => Err(err("give a ratio or an error, not both")),
        (Some(r), None) if r.is_finite() && r >= 1.0 => Ok(CompressionTarget::Ratio(r)),
        (Some(r), None) => Err(err(format!("ratio {r}: expected a number ≥ 1"))),
        (None, Some(e)) if (0.0..=100.0).contains(&e) => Ok(CompressionTarget::ErrorL2Percent(e)),
        (None, Some(e)) => Err(err(format!("error {e}: expected a percentage in [0, 100]"))),
        (None, None) if any_eps => Ok(CompressionTarget::Thresholds),
        (None, None) => Ok(CompressionTarget::Ratio(32.0)),
    }
}

fn check_eps(v: Option<f64>, what: &str) -> PyResult<Option<f64>> {
    match v {
        Some(e) if !(e.is_finite() && e >= 0.0) => {
            Err(err(format!("{what} {e}: expected a threshold ≥ 0")))
        }
        v => Ok(v),
    }
}

/// The thresholds and target of a job from the keyword arguments every `compress` takes.
struct Thresholds {
    ratio: Option<f64>,
    error: Option<f64>,
    eps: [Option<f64>; 3],
    adaptive: bool,
    global: bool,
}

impl Thresholds {
    /// Checks the values and sets them on `j` (incoming, outgoing, spectral ε).
    fn apply(self, j: &mut CompressJob) -> PyResult<()> {
        let [a, b, c] = self.eps;
        j.target = target_of(self.ratio, self.error, self.eps.iter().any(Option::is_some))?;
        j.eps_in = check_eps(a, "eps_in")?;
        j.eps_out = check_eps(b, "eps_out")?;
        j.eps_spec = check_eps(c, "eps_spec")?;
        j.adaptive = self.adaptive;
        j.mode = if self.global {
            ThresholdMode::Global
        } else {
            ThresholdMode::Generic
        };
        Ok(())
    }
}

/// A finished job's asset (decoded from its bytes) and its report as JSON.
fn asset_and_report(
    bytes: Vec<u8>,
    name: &str,
    report: &impl serde::Serialize,
) -> PyResult<(PyAsset, String)> {
    Ok((
        PyAsset::from_bytes(bytes, name)?,
        serde_json::to_string(report).map_err(err)?,
    ))
}

/// Compresses a directional quantity given as the command line takes it (`waverad
/// compress INPUT --kind KIND …`): the asset and the report's JSON (the command line's
/// `--json`, key for key).
#[pyfunction]
#[pyo3(signature = (input, kind, *, level = 4, level_in = None, grid = "380:775:5", ratio = None,
    error = None, eps_in = None, eps_out = None, eps_spec = None, adaptive = false,
    global_thresholds = false, generic = false, basis = "auto", mode = "periodization",
    spd = "D65", sphere_basis = "haar", angle_level = 10, angle_basis = "db2",
    angle_mode = "periodization", timing_evals = 1_000_000, source_samples = 100_000))]
fn compress_job(
    py: Python<'_>,
    input: &str,
    kind: &str,
    level: usize,
    level_in: Option<usize>,
    grid: &str,
    ratio: Option<f64>,
    error: Option<f64>,
    eps_in: Option<f64>,
    eps_out: Option<f64>,
    eps_spec: Option<f64>,
    adaptive: bool,
    global_thresholds: bool,
    generic: bool,
    basis: &str,
    mode: &str,
    spd: &str,
    sphere_basis: &str,
    angle_level: usize,
    angle_basis: &str,
    angle_mode: &str,
    timing_evals: usize,
    source_samples: usize,
) -> PyResult<(PyAsset, String)> {
    let kind = match kind {
        "brdf" => JobKind::Brdf,
        "phase" => JobKind::Phase,
        "edf" => JobKind::Edf,
        other => {
            return Err(err(format!(
                "kind '{other}': expected brdf, phase, edf or spectrum"
            )));
        }
    };
    let mut j = CompressJob::new(input, kind);
    j.level = level;
    j.level_in = level_in;
    j.grid = parse_grid(grid)?;
    Thresholds {
        ratio,
        error,
        eps: [eps_in, eps_out, eps_spec],
        adaptive,
        global: global_thresholds,
    }
    .apply(&mut j)?;
    j.generic_requested = generic;
    j.basis = basis.to_string();
    j.spectral_mode = parse_mode(mode, "mode")?;
    j.spd = spd.to_string();
    j.sphere_basis = sphere_basis.parse().map_err(err)?;
    if !(1..=14).contains(&angle_level) {
        return Err(err(format!("angle_level {angle_level}: expected 1 to 14")));
    }
    j.angle_level = angle_level;
    j.angle_basis = angle_basis.to_string();
    j.angle_mode = parse_mode(angle_mode, "angle_mode")?;
    j.timing_evals = timing_evals;
    j.source_samples = source_samples;
    j.settings_text = format!("waverad (Python) compress {input} --kind {}", kind.name());
    let (report, bytes) = py.detach(|| job::run(&j, &mut ())).map_err(err)?;
    asset_and_report(bytes, input, &report)
}

fn spectrum_target(
    ratio: Option<f64>,
    error: Option<f64>,
    keep: Option<usize>,
) -> PyResult<waverad::wavelet::compress::Target> {
    use waverad::wavelet::compress::Target;
    Ok(match (keep, ratio, error) {
        (Some(k), None, None) => Target::Keep(k),
        (None, Some(r), None) if r.is_finite() && r >= 1.0 => Target::Ratio(r),
        (None, Some(r), None) => return Err(err(format!("ratio {r}: expected a number ≥ 1"))),
        (None, None, Some(e)) if (0.0..=100.0).contains(&e) => Target::ErrorL2Percent(e),
        (None, None, Some(e)) => {
            return Err(err(format!("error {e}: expected a percentage in [0, 100]")));
        }
        (None, None, None) => Target::Ratio(5.0),
        _ => return Err(err("give one of keep, ratio or error")),
    })
}

fn spectrum_options(
    criterion: &str,
    illuminant: &str,
) -> PyResult<waverad::quantity::spectrum::SearchOptions> {
    use waverad::quantity::spectrum::{Criterion, SearchOptions};
    let c = match criterion {
        "l2" => Criterion::L2,
        "xyz" => Criterion::Xyz,
        "de2000" => Criterion::De2000,
        other => {
            return Err(err(format!(
                "criterion '{other}': expected l2, xyz or de2000"
            )));
        }
    };
    SearchOptions::new(c, illuminant).map_err(err)
}

fn basis_spec(basis: &str, mode: Option<&str>) -> PyResult<waverad::quantity::spectrum::BasisSpec> {
    use waverad::quantity::spectrum::BasisSpec;
    Ok(if basis == "auto" {
        BasisSpec::Auto
    } else {
        BasisSpec::Named {
            name: basis.to_string(),
            mode: mode.map(|m| parse_mode(m, "mode")).transpose()?,
            level: None,
        }
    })
}

/// Compresses a spectrum: values on a uniform grid (`values`, `start_nm`, `step_nm`), or a
/// specification or file as `waverad compress --kind spectrum` takes it (`input`, resampled
/// to `grid`). The asset and the report's JSON.
#[pyfunction]
#[pyo3(signature = (*, values = None, start_nm = None, step_nm = None, input = None,
    grid = "380:775:5", ratio = None, error = None, keep = None, basis = "auto", mode = None,
    criterion = "l2", illuminant = "D65", name = "(array)"))]
fn compress_spectrum(
    py: Python<'_>,
    values: Option<PyReadonlyArray1<'_, f64>>,
    start_nm: Option<f64>,
    step_nm: Option<f64>,
    input: Option<&str>,
    grid: &str,
    ratio: Option<f64>,
    error: Option<f64>,
    keep: Option<usize>,
    basis: &str,
    mode: Option<&str>,
    criterion: &str,
    illuminant: &str,
    name: &str,
) -> PyResult<(PyAsset, String)> {
    let (name, s) = match (values, input) {
        (Some(v), None) => {
            let v = v.as_array().to_vec();
            let (start, step) = match (start_nm, step_nm) {
                (Some(a), Some(b)) if a.is_finite() && a > 0.0 && b.is_finite() && b > 0.0 => {
                    (a, b)
                }
                _ => {
                    return Err(err(
                        "values need start_nm and step_nm (positive, in nm) for their grid",
                    ));
                }
            };
            if v.len() < 2 {
                return Err(err(format!(
                    "values: {} samples; a spectrum needs at least 2",
                    v.len()
                )));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(err(format!("values[{i}] = {}: not finite", v[i])));
            }
            let g = WavelengthGrid {
                start_nm: start,
                step_nm: step,
                len: v.len(),
            };
            (
                name.to_string(),
                waverad::spectrum::Spectrum { grid: g, values: v },
            )
        }
        (None, Some(i)) => {
            let (_, s) = waverad::spectrum::load::load_spectrum(
                i,
                parse_grid(grid)?,
                &waverad::io::Limits::default(),
            )
            .map_err(err)?;
            (i.to_string(), s)
        }
        _ => return Err(err("give either values (with start_nm, step_nm) or input")),
    };
    let target = spectrum_target(ratio, error, keep)?;
    let options = spectrum_options(criterion, illuminant)?;
    let spec = basis_spec(basis, mode)?;
    let settings = format!("waverad (Python) compress_spectrum {name}");
    let (r, bytes) = py
        .detach(|| job::spectrum_asset(&name, &s, target, &spec, &options, &settings))
        .map_err(err)?;
    asset_and_report(bytes, &name, &r)
}

/// The level L whose finest triangles of `domain` number `n` (rows of an array's axis
/// `what`), at most [`job::MAX_JOB_LEVEL`].
fn leaf_level(domain: Domain, n: usize, what: &str) -> PyResult<usize> {
    (0..=job::MAX_JOB_LEVEL)
        .find(|&l| domain.count(l) == n)
        .ok_or_else(|| {
            let (name, b) = match domain {
                Domain::Hemisphere => ("a hemisphere", 4),
                Domain::Sphere => ("the sphere", 8),
            };
            err(format!(
                "{what}: {n} rows; {name} at level L has {b}·4^L triangles ({}, {}, {}, …), \
                 L ≤ {}",
                domain.count(0),
                domain.count(1),
                domain.count(2),
                job::MAX_JOB_LEVEL
            ))
        })
}

/// The wavelength grid of an array's spectral axis `axis` (`m` samples from `start_nm` in
/// steps of `step_nm`), checked.
fn array_grid(axis: usize, m: usize, start_nm: f64, step_nm: f64) -> PyResult<WavelengthGrid> {
    if m < 2 || !(start_nm.is_finite() && start_nm > 0.0 && step_nm.is_finite() && step_nm > 0.0) {
        return Err(err(format!(
            "axis {axis} holds the spectra: at least 2 samples, on a grid with positive start_nm and step_nm"
        )));
    }
    Ok(WavelengthGrid {
        start_nm,
        step_nm,
        len: m,
    })
}

/// The settings an array compression shares with the command line's: thresholds or target,
/// spectral basis and boundary mode, timing, and the provenance text naming `function`.
fn array_settings(
    j: &mut CompressJob,
    thresholds: Thresholds,
    basis: &str,
    mode: &str,
    timing_evals: usize,
    function: &str,
) -> PyResult<()> {
    thresholds.apply(j)?;
    j.basis = basis.to_string();
    j.spectral_mode = parse_mode(mode, "mode")?;
    j.timing_evals = timing_evals;
    j.settings_text = format!("waverad (Python) {function} {}", j.input);
    Ok(())
}

/// Compresses a BRDF tabulated on the finest triangles of two hemispheres: `values` of shape
/// (n_in, n_out, len) where n = 4·4^L ([`leaf_directions`] gives the triangles' centroids in
/// this order), on the grid `start_nm`, `step_nm`. The asset and the report's JSON.
#[pyfunction]
#[pyo3(signature = (values, start_nm, step_nm, *, ratio = None, error = None, eps_in = None,
    eps_out = None, eps_spec = None, adaptive = false, global_thresholds = false,
    basis = "auto", mode = "periodization", timing_evals = 0, name = "(array)"))]
fn compress_brdf_array(
    py: Python<'_>,
    values: PyReadonlyArray3<'_, f64>,
    start_nm: f64,
    step_nm: f64,
    ratio: Option<f64>,
    error: Option<f64>,
    eps_in: Option<f64>,
    eps_out: Option<f64>,
    eps_spec: Option<f64>,
    adaptive: bool,
    global_thresholds: bool,
    basis: &str,
    mode: &str,
    timing_evals: usize,
    name: &str,
) -> PyResult<(PyAsset, String)> {
    let v = values.as_array();
    let (ni, no, m) = v.dim();
    let (li, lo) = (
        leaf_level(Domain::Hemisphere, ni, "axis 0")?,
        leaf_level(Domain::Hemisphere, no, "axis 1")?,
    );
    let grid = array_grid(2, m, start_nm, step_nm)?;
    waverad::quantity::pipeline::check_brdf_table_size(li, lo, m).map_err(err)?;
    if let Some(((i, o, k), x)) = v.indexed_iter().find(|(_, x)| !x.is_finite()) {
        return Err(err(format!("values[{i}, {o}, {k}] = {x}: not finite")));
    }
    let leaves: Vec<Vec<f64>> = v
        .axis_iter(Axis(0))
        .flat_map(|a| a.axis_iter(Axis(0)).map(|s| s.to_vec()).collect::<Vec<_>>())
        .collect();
    let table = Tabulated {
        kind: QuantityKind::Brdf,
        meshes: vec![
            SphereMesh::shared(Domain::Hemisphere, li),
            SphereMesh::shared(Domain::Hemisphere, lo),
        ],
        leaves,
    };
    let mut j = CompressJob::new(name, JobKind::Brdf);
    j.level = lo;
    j.level_in = Some(li);
    j.grid = grid;
    j.source_samples = 0;
    let t = Thresholds {
        ratio,
        error,
        eps: [eps_in, eps_out, eps_spec],
        adaptive,
        global: global_thresholds,
    };
    array_settings(&mut j, t, basis, mode, timing_evals, "compress_brdf_array")?;
    let (report, bytes) = py
        .detach(|| -> Result<_, job::JobError> {
            let plan = waverad::quantity::pipeline::spectral_plan(
                &table,
                &j.basis,
                j.spectral_mode,
                None,
            )?;
            let b = BrdfTable {
                name: name.to_string(),
                table,
                plan,
                tabulate_secs: 0.0,
                source: None,
            };
            job::brdf_table(&j, &b, job::metadata_for(name, &j.settings_text), &mut ())
        })
        .map_err(err)?;
    asset_and_report(bytes, name, &report)
}

/// Compresses a phase function given as samples p(μ) (1/sr) at increasing cosines `mu`
/// (from −1 to 1; linear between them), tabulated sphere × sphere at `level` as
/// `waverad compress --kind phase` tabulates a specification. The asset and the report's
/// JSON.
#[pyfunction]
#[pyo3(signature = (mu, p, *, level = 4, ratio = None, error = None, eps_in = None,
    eps_out = None, adaptive = false, global_thresholds = false, timing_evals = 0,
    name = "(array)"))]
fn compress_phase_array(
    py: Python<'_>,
    mu: PyReadonlyArray1<'_, f64>,
    p: PyReadonlyArray1<'_, f64>,
    level: usize,
    ratio: Option<f64>,
    error: Option<f64>,
    eps_in: Option<f64>,
    eps_out: Option<f64>,
    adaptive: bool,
    global_thresholds: bool,
    timing_evals: usize,
    name: &str,
) -> PyResult<(PyAsset, String)> {
    let (mu, p) = (mu.as_array().to_vec(), p.as_array().to_vec());
    if mu.len() != p.len() || mu.len() < 2 {
        return Err(err(format!(
            "mu and p: {} and {} samples; give at least 2 of each, as many of one as of the other",
            mu.len(),
            p.len()
        )));
    }
    if let Some(i) = (0..mu.len()).find(|&i| {
        !mu[i].is_finite() || !(-1.0..=1.0).contains(&mu[i]) || (i > 0 && mu[i] <= mu[i - 1])
    }) {
        return Err(err(format!(
            "mu[{i}] = {}: cosines must increase strictly within [-1, 1]",
            mu[i]
        )));
    }
    if let Some(i) = p.iter().position(|v| !v.is_finite() || *v < 0.0) {
        return Err(err(format!(
            "p[{i}] = {}: expected a finite value ≥ 0",
            p[i]
        )));
    }
    waverad::quantity::pipeline::check_phase_table_size(level).map_err(err)?;
    let mut j = CompressJob::new(name, JobKind::Phase);
    j.level = level;
    Thresholds {
        ratio,
        error,
        eps: [eps_in, eps_out, None],
        adaptive,
        global: global_thresholds,
    }
    .apply(&mut j)?;
    j.timing_evals = timing_evals;
    j.settings_text = format!("waverad (Python) compress_phase_array {name}");
    let (report, bytes) = py
        .detach(|| {
            let f = move |m: f64| {
                let k = mu.partition_point(|x| *x <= m).clamp(1, mu.len() - 1);
                let t = ((m - mu[k - 1]) / (mu[k] - mu[k - 1])).clamp(0.0, 1.0);
                p[k - 1] + t * (p[k] - p[k - 1])
            };
            let b = waverad::quantity::pipeline::build_phase(name.to_string(), f, level);
            job::phase_table(&j, &b, job::metadata_for(name, &j.settings_text), &mut ())
        })
        .map_err(err)?;
    asset_and_report(bytes, name, &report)
}

/// Compresses an EDF tabulated on the finest triangles of the sphere: `values` (n, K), the
/// spectral radiant intensity (W·sr⁻¹·nm⁻¹) of triangle i (the order of `leaf_directions`,
/// `sphere`) at the K wavelengths of the grid `start_nm`, `step_nm`; n = 8·4^L. Haar on the
/// sphere. The asset and the report's JSON.
#[pyfunction]
#[pyo3(signature = (values, start_nm, step_nm, *, ratio = None, error = None, eps_out = None,
    eps_spec = None, adaptive = false, global_thresholds = false, basis = "auto",
    mode = "periodization", timing_evals = 0, name = "(array)"))]
fn compress_edf_array(
    py: Python<'_>,
    values: PyReadonlyArray2<'_, f64>,
    start_nm: f64,
    step_nm: f64,
    ratio: Option<f64>,
    error: Option<f64>,
    eps_out: Option<f64>,
    eps_spec: Option<f64>,
    adaptive: bool,
    global_thresholds: bool,
    basis: &str,
    mode: &str,
    timing_evals: usize,
    name: &str,
) -> PyResult<(PyAsset, String)> {
    let v = values.as_array();
    let (n, m) = v.dim();
    let level = leaf_level(Domain::Sphere, n, "axis 0")?;
    let grid = array_grid(1, m, start_nm, step_nm)?;
    if let Some(((i, k), x)) = v.indexed_iter().find(|(_, x)| !x.is_finite()) {
        return Err(err(format!("values[{i}, {k}] = {x}: not finite")));
    }
    let table = Tabulated {
        kind: QuantityKind::Edf,
        meshes: vec![SphereMesh::shared(Domain::Sphere, level)],
        leaves: v.axis_iter(Axis(0)).map(|s| s.to_vec()).collect(),
    };
    let mut j = CompressJob::new(name, JobKind::Edf);
    j.level = level;
    j.grid = grid;
    let t = Thresholds {
        ratio,
        error,
        eps: [None, eps_out, eps_spec],
        adaptive,
        global: global_thresholds,
    };
    array_settings(&mut j, t, basis, mode, timing_evals, "compress_edf_array")?;
    let (report, bytes) = py
        .detach(|| {
            job::edf_table(
                &j,
                &table,
                job::metadata_for(name, &j.settings_text),
                &mut (),
            )
        })
        .map_err(err)?;
    asset_and_report(bytes, name, &report)
}

/// The centroids (N, 3) of the finest triangles of a `domain` (`hemisphere` or `sphere`) at
/// `level`, in the order of a table's rows.
#[pyfunction]
fn leaf_directions<'py>(
    py: Python<'py>,
    domain: &str,
    level: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let d = match domain {
        "hemisphere" => Domain::Hemisphere,
        "sphere" => Domain::Sphere,
        other => {
            return Err(err(format!(
                "domain '{other}': expected hemisphere or sphere"
            )));
        }
    };
    if level > 7 {
        return Err(err(format!("level {level}: at most 7")));
    }
    let mesh = SphereMesh::shared(d, level);
    let t = mesh.leaf_triangles();
    let mut a = Array2::<f64>::zeros((t.len(), 3));
    for (i, tri) in t.iter().enumerate() {
        let c = tri.centroid();
        a[[i, 0]] = c.x;
        a[[i, 1]] = c.y;
        a[[i, 2]] = c.z;
    }
    Ok(a.into_pyarray(py))
}

/// The native module.
#[pymodule]
fn _waverad(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("WaveradError", m.py().get_type::<WaveradError>())?;
    m.add_class::<PyAsset>()?;
    m.add_function(wrap_pyfunction!(read, m)?)?;
    m.add_function(wrap_pyfunction!(compress_job, m)?)?;
    m.add_function(wrap_pyfunction!(compress_spectrum, m)?)?;
    m.add_function(wrap_pyfunction!(compress_brdf_array, m)?)?;
    m.add_function(wrap_pyfunction!(compress_phase_array, m)?)?;
    m.add_function(wrap_pyfunction!(compress_edf_array, m)?)?;
    m.add_function(wrap_pyfunction!(leaf_directions, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
