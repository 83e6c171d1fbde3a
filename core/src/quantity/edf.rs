//! Spectral emission distributions (EDFs) of luminaires.
//!
//! An IES file gives luminous intensity I_v(ω) in candela; the EDF is radiometric, so a
//! relative spectral distribution S(λ) is assumed for every direction (a CIE illuminant, a
//! blackbody at a CCT, or a spectrum file) and scaled so that its luminous intensity is the
//! candela value:
//!
//! `I_e(ω, λ) = I_v(ω) · S(λ) / (K_m · Σ_λ S(λ) V(λ) Δλ)`  [W·sr⁻¹·nm⁻¹],
//!
//! with K_m = 683 lm/W and V(λ) the CIE 1924 photopic luminous efficiency on the grid. The
//! total radiant power on the grid is then Φ_e = Φ_v · Σ S Δλ / (K_m Σ S V Δλ).

use glam::DVec3;

use super::directional::{QuantityKind, Tabulated};
use super::sources::directional_from_fn;
use crate::spectrum::cie::{blackbody, illuminant, photopic_v};
use crate::spectrum::colour::KM_LM_PER_W;
use crate::spectrum::{Extrapolation, Interpolation, Spectrum, WavelengthGrid};
use crate::wavelet::octa::Domain;

/// Why a spectral EDF could not be built.
#[derive(Debug, thiserror::Error)]
pub enum EdfError {
    /// The IES file is unreadable or malformed.
    #[error(transparent)]
    Ies(#[from] crate::io::ies::IesError),
    /// A CIE illuminant name that is not shipped.
    #[error("unknown illuminant {0} (shipped: A, B, C, D50, D55, D65, D75, E, F1-F12)")]
    UnknownIlluminant(String),
    /// A blackbody temperature that is not a positive number.
    #[error("blackbody temperature {0} K is not positive")]
    Temperature(f64),
    /// An SPD file or name that could not be loaded.
    #[error("spd {spd}: {source}")]
    Spd {
        /// The SPD as given.
        spd: String,
        /// Why.
        source: crate::spectrum::load::LoadError,
    },
    /// The SPD is zero wherever the eye sees: no candela can be converted.
    #[error("the SPD has no luminous content on the wavelength grid")]
    NoLuminousContent,
    /// The spectral basis could not be planned.
    #[error(transparent)]
    Plan(#[from] super::pipeline::PipelineError),
}

/// The spectral distribution assumed for a luminaire.
#[derive(Clone, Debug, PartialEq)]
pub enum SpdChoice {
    /// A shipped CIE illuminant (`A`, `D65`, `F11` …).
    Illuminant(String),
    /// A blackbody at this temperature in kelvin.
    Blackbody(f64),
    /// A spectrum specification (file, `FILE#COLUMN`, `cc:`…), see
    /// [`crate::spectrum::load::load_spectrum`].
    File(String),
}

impl SpdChoice {
    /// Parses `D65`, `A`, `cie:F11`, `3000K` / `bb:3000` (blackbody), or a file path.
    #[must_use]
    pub fn parse(s: &str) -> SpdChoice {
        let t = s.trim();
        if let Some(k) = t
            .strip_suffix('K')
            .or_else(|| t.strip_suffix('k'))
            .or_else(|| t.strip_prefix("bb:"))
            && let Ok(v) = k.parse::<f64>()
        {
            return SpdChoice::Blackbody(v);
        }
        let name = t.strip_prefix("cie:").unwrap_or(t);
        if illuminant(name).is_some() {
            return SpdChoice::Illuminant(name.to_string());
        }
        SpdChoice::File(t.to_string())
    }

    /// A short label.
    #[must_use]
    pub fn label(&self) -> String {
        match self {
            SpdChoice::Illuminant(n) => n.to_ascii_uppercase(),
            SpdChoice::Blackbody(t) => format!("{t} K"),
            SpdChoice::File(f) => f.clone(),
        }
    }

    /// The relative SPD on `grid`.
    ///
    /// # Errors
    /// An unreadable file, a non-positive temperature.
    pub fn spectrum(&self, grid: WavelengthGrid) -> Result<Spectrum, EdfError> {
        match self {
            SpdChoice::Illuminant(n) => Ok(illuminant(n)
                .ok_or_else(|| EdfError::UnknownIlluminant(n.clone()))?
                .resample(grid, Interpolation::Sprague, Extrapolation::Constant)),
            SpdChoice::Blackbody(t) => {
                if !(t.is_finite() && *t > 0.0) {
                    return Err(EdfError::Temperature(*t));
                }
                Ok(blackbody(grid, *t))
            }
            SpdChoice::File(f) => {
                crate::spectrum::load::load_spectrum(f, grid, &crate::io::Limits::default())
                    .map(|(_, s)| s)
                    .map_err(|source| EdfError::Spd {
                        spd: f.clone(),
                        source,
                    })
            }
        }
    }
}

/// The photometric-to-radiometric factor of a relative SPD on its grid: the spectral radiant
/// intensity per candela, `S(λ) / (K_m Σ S V Δλ)`, in W·sr⁻¹·nm⁻¹ per cd.
///
/// # Errors
/// When the SPD has no luminous content on the grid.
pub fn per_candela(spd: &Spectrum) -> Result<Vec<f64>, EdfError> {
    let g = spd.grid;
    let v = photopic_v();
    let lum: f64 = (0..g.len)
        .map(|i| spd.values[i].max(0.0) * v.at(g.wavelength(i)))
        .sum::<f64>()
        * g.step_nm;
    if lum.is_nan() || lum <= 0.0 {
        return Err(EdfError::NoLuminousContent);
    }
    Ok(spd
        .values
        .iter()
        .map(|s| s.max(0.0) / (KM_LM_PER_W * lum))
        .collect())
}

/// Tabulates a spectral EDF on the sphere at `level` from an intensity function in candela
/// (luminaire frame) and an SPD: each triangle holds the average of I_v over it (k×k
/// stratified points, see [`crate::quantity::sources`]) times the per-candela spectrum.
///
/// # Errors
/// See [`per_candela`].
pub fn edf_from_candela<F: Fn(DVec3) -> f64 + Sync>(
    candela: F,
    spd: &Spectrum,
    level: usize,
    k: usize,
) -> Result<Tabulated<Vec<f64>>, EdfError> {
    let shape = per_candela(spd)?;
    let mono = directional_from_fn(QuantityKind::Edf, Domain::Sphere, level, k, |d| {
        vec![candela(d)]
    });
    let leaves = mono
        .leaves
        .iter()
        .map(|c| shape.iter().map(|s| s * c[0]).collect())
        .collect();
    Ok(Tabulated {
        kind: QuantityKind::Edf,
        meshes: mono.meshes,
        leaves,
    })
}

/// Total radiant power (W) of a spectral EDF table on `grid`: Σ_T Σ_λ I_e Ω_T Δλ.
#[must_use]
pub fn radiant_power_w(t: &Tabulated<Vec<f64>>, grid: WavelengthGrid) -> f64 {
    t.leaves
        .iter()
        .zip(t.meshes[0].leaf_areas())
        .map(|(s, a)| s.iter().sum::<f64>() * a)
        .sum::<f64>()
        * grid.step_nm
}

/// Luminous flux (lm) of a spectral EDF table: K_m Σ_T Σ_λ I_e V Ω_T Δλ.
#[must_use]
pub fn luminous_flux_lm(t: &Tabulated<Vec<f64>>, grid: WavelengthGrid) -> f64 {
    let v = photopic_v();
    let vw: Vec<f64> = (0..grid.len).map(|i| v.at(grid.wavelength(i))).collect();
    KM_LM_PER_W
        * t.leaves
            .iter()
            .zip(t.meshes[0].leaf_areas())
            .map(|(s, a)| s.iter().zip(&vw).map(|(x, w)| x * w).sum::<f64>() * a)
            .sum::<f64>()
        * grid.step_nm
}

/// Luminous intensity (cd) of a spectral intensity I_e(λ) on `grid` (W·sr⁻¹·nm⁻¹):
/// K_m Σ_λ I_e V Δλ, the inverse of the scaling [`build_from_ies`] applies.
#[must_use]
pub fn luminous_intensity_cd(spectrum: &[f64], grid: WavelengthGrid) -> f64 {
    let v = photopic_v();
    KM_LM_PER_W
        * spectrum
            .iter()
            .enumerate()
            .map(|(i, x)| x * v.at(grid.wavelength(i)))
            .sum::<f64>()
        * grid.step_nm
}

/// The most sub-samples per angle of an IES grid point's cell in [`cell_means`].
const CELL_SAMPLES: usize = 16;

/// Sub-samples across a cell `extent_deg` wide for an EDF whose triangles are about
/// `triangle_deg` across: four per triangle (the EDF is constant on each), 2 to
/// [`CELL_SAMPLES`].
fn cell_samples(extent_deg: f64, triangle_deg: f64) -> usize {
    ((4.0 * extent_deg.abs() / triangle_deg).ceil() as usize).clamp(2, CELL_SAMPLES)
}

/// The cell of grid point `i` of increasing `angles` (degrees): from the midpoint with the
/// previous angle to the midpoint with the next, the ends closed at the first and last angle;
/// a single angle spans `whole` (an axially symmetric file's one plane).
fn cell_of(angles: &[f64], i: usize, whole: (f64, f64)) -> (f64, f64) {
    if angles.len() == 1 {
        return whole;
    }
    let lo = if i == 0 {
        angles[0]
    } else {
        0.5 * (angles[i - 1] + angles[i])
    };
    let hi = if i + 1 == angles.len() {
        angles[i]
    } else {
        0.5 * (angles[i] + angles[i + 1])
    };
    (lo, hi)
}

/// The candela table of a compressed EDF at the angles of an IES file: what `waverad export
/// --format ies` writes, so that reading the file back gives the EDF again (DESIGN §6,
/// "Exports").
///
/// Reading a file is linear in its values: [`crate::io::ies::Ies::candela`] interpolates them
/// bilinearly ([`crate::io::ies::Ies::table_weights`]), and [`build_from_ies`] averages that
/// over each leaf triangle at [`IES_QUADRATURE_K`]² points. The table written minimises
///
///   Σ_T Ω_T (a_T·x − b_T)² + μ Σ_j Ω_j (x_j − m_j)²,
///
/// a_T·x the triangle average that reading x gives, b_T the compressed EDF's mean luminous
/// intensity over the same points (each spectrum evaluated, clamped and converted by
/// K_m Σ I_e V Δλ), Ω the solid angles of triangle T and of grid point j's cell. m_j is the
/// EDF's mean over that cell ([`cell_means`]) and μ = [`EXPORT_PULL`].
/// - Where the file's grid is coarser than the triangles, the first term determines x: an EDF
///   read from the file gives back the file's values up to the compression's error, and so
///   its LM-63 trapezoid flux. The cell means alone smooth a 10° grid: a beam's node is well
///   above the mean over its cell, and that file's flux missed the source's by up to 1.4 %.
/// - Where the grid is finer than the triangles, the triangles do not determine x; the
///   second term keeps x at the cell means there, which resolve it.
///
/// Solved by conjugate gradients on the normal equations, Jacobi-preconditioned, from x = m;
/// the values are clamped at zero.
#[must_use]
pub fn candela_at_source_angles(
    c: &super::directional::Compressed<Vec<f64>>,
    grid: WavelengthGrid,
    source: &crate::io::ies::Ies,
) -> crate::io::ies::CandelaTable {
    use rayon::prelude::*;
    let t = &source.table;
    let cells = cell_means(c, grid, source);
    let planes = source.plane_sources();
    let mesh = &c.meshes[0];
    let points = super::sources::leaf_points(mesh, IES_QUADRATURE_K);
    // One row per leaf triangle: the weights reading the table gives there, and the EDF's.
    let rows: Vec<SparseRow> = points
        .par_iter()
        .zip(mesh.leaf_areas())
        .map_init(
            || (c.scratch(), vec![0.0; c.value_len()], Vec::new()),
            |(sc, out, w), (pts, &area)| {
                let inv = 1.0 / pts.len() as f64;
                let (mut row, mut b) = (Vec::new(), 0.0);
                for &d in pts {
                    source.table_weights(&planes, d, w);
                    row.extend(w.iter().map(|&(k, x)| (k as u32, x * inv)));
                    c.eval_with_scratch(&[d], out, sc);
                    b += inv * luminous_intensity_cd(out, grid);
                }
                row.sort_unstable_by_key(|e| e.0);
                row.dedup_by(|next, kept| {
                    let same = next.0 == kept.0;
                    if same {
                        kept.1 += next.1;
                    }
                    same
                });
                SparseRow {
                    row,
                    b,
                    weight: area,
                }
            },
        )
        .collect();
    let pull: Vec<f64> = cells.iter().map(|c| EXPORT_PULL * c.1).collect();
    let m: Vec<f64> = cells.iter().map(|c| c.0).collect();
    let x = least_squares(&rows, &pull, &m);
    crate::io::ies::CandelaTable {
        horizontal_deg: t.horizontal_deg.clone(),
        vertical_deg: t.vertical_deg.clone(),
        candela_cd: x.into_iter().map(|v| v.max(0.0)).collect(),
    }
}

/// μ of [`candela_at_source_angles`]: the weight of the pull towards the cell means, per
/// steradian, against the triangles' fit.
pub const EXPORT_PULL: f64 = 1e-2;

/// One equation of a weighted least-squares problem: weight · (row · x − b)².
struct SparseRow {
    row: Vec<(u32, f64)>,
    b: f64,
    weight: f64,
}

/// argmin_x Σ w (a·x − b)² + Σ_j pull_j (x_j − x0_j)² over `rows`: preconditioned conjugate
/// gradients on the normal equations, from x0, to a relative residual of 1e-12 or 4n + 50
/// iterations.
fn least_squares(rows: &[SparseRow], pull: &[f64], x0: &[f64]) -> Vec<f64> {
    let n = x0.len();
    // M y = Aᵀ W (A y) + P y, for the correction y = x − x0.
    let apply = |y: &[f64], out: &mut [f64]| {
        for (o, (p, v)) in out.iter_mut().zip(pull.iter().zip(y)) {
            *o = p * v;
        }
        for r in rows {
            let ay: f64 = r.row.iter().map(|&(j, a)| a * y[j as usize]).sum();
            for &(j, a) in &r.row {
                out[j as usize] += r.weight * a * ay;
            }
        }
    };
    // The diagonal of M, and the right-hand side Aᵀ W (b − A x0).
    let mut diag = pull.to_vec();
    let mut r = vec![0.0; n];
    for e in rows {
        let res = e.b - e.row.iter().map(|&(j, a)| a * x0[j as usize]).sum::<f64>();
        for &(j, a) in &e.row {
            diag[j as usize] += e.weight * a * a;
            r[j as usize] += e.weight * a * res;
        }
    }
    let precond: Vec<f64> = diag
        .iter()
        .map(|&d| if d > 0.0 { 1.0 / d } else { 0.0 })
        .collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut y = vec![0.0; n];
    let mut z: Vec<f64> = r.iter().zip(&precond).map(|(a, p)| a * p).collect();
    let mut p = z.clone();
    let mut mp = vec![0.0; n];
    let mut rz = dot(&r, &z);
    let stop = 1e-24 * rz;
    for _ in 0..4 * n + 50 {
        if rz <= stop || rz == 0.0 {
            break;
        }
        apply(&p, &mut mp);
        let alpha = rz / dot(&p, &mp);
        for i in 0..n {
            y[i] += alpha * p[i];
            r[i] -= alpha * mp[i];
            z[i] = r[i] * precond[i];
        }
        let next = dot(&r, &z);
        let beta = next / rz;
        rz = next;
        for i in 0..n {
            p[i] = z[i] + beta * p[i];
        }
    }
    x0.iter().zip(&y).map(|(a, b)| a + b).collect()
}

/// The EDF's mean luminous intensity over the cell of each grid point of `source`'s table (as
/// read, horizontal-major), with the cell's solid angle: the cell runs from the midpoints with
/// its neighbours ([`cell_of`]); a grid of points per cell ([`cell_samples`]: four per
/// triangle width along each angle) weighted by the photometric type's solid-angle element
/// (type C sin V, type A cos V, type B cos H).
fn cell_means(
    c: &super::directional::Compressed<Vec<f64>>,
    grid: WavelengthGrid,
    source: &crate::io::ies::Ies,
) -> Vec<(f64, f64)> {
    use crate::io::ies::{PhotometricAngles, PhotometricType};
    use rayon::prelude::*;
    let t = &source.table;
    let (nh, nv) = (t.horizontal_deg.len(), t.vertical_deg.len());
    let ty = source.photometric_type;
    let leaves = c.meshes[0].len() as f64;
    let triangle_deg = (4.0 * std::f64::consts::PI / leaves).sqrt().to_degrees();
    (0..nh * nv)
        .into_par_iter()
        .map_init(
            || (c.scratch(), vec![0.0; c.value_len()]),
            |(sc, out), k| {
                let (hi, vi) = (k / nv, k % nv);
                let (h0, h1) = cell_of(&t.horizontal_deg, hi, (0.0, 360.0));
                let (v0, v1) = cell_of(&t.vertical_deg, vi, (t.vertical_deg[0], t.vertical_deg[0]));
                let (na, nb) = (
                    cell_samples(h1 - h0, triangle_deg),
                    cell_samples(v1 - v0, triangle_deg),
                );
                let (mut sum, mut weight) = (0.0, 0.0);
                for a in 0..na {
                    let h = h0 + (h1 - h0) * (a as f64 + 0.5) / na as f64;
                    for b in 0..nb {
                        let v = v0 + (v1 - v0) * (b as f64 + 0.5) / nb as f64;
                        let w = match ty {
                            PhotometricType::C => v.to_radians().sin().abs(),
                            PhotometricType::A => v.to_radians().cos().abs(),
                            PhotometricType::B => h.to_radians().cos().abs(),
                        }
                        .max(1e-12);
                        let d = source.direction(PhotometricAngles {
                            horizontal_deg: h,
                            vertical_deg: v,
                        });
                        c.eval_with_scratch(&[d], out, sc);
                        sum += w * luminous_intensity_cd(out, grid);
                        weight += w;
                    }
                }
                let area = weight * ((h1 - h0) * (v1 - v0)).abs().to_radians().to_radians()
                    / (na * nb) as f64;
                (sum / weight, area)
            },
        )
        .collect()
}

/// Quadrature points per triangle side when an EDF is tabulated from an IES file
/// ([`build_from_ies`]; k² points per leaf triangle).
pub const IES_QUADRATURE_K: usize = 4;

/// A luminaire's EDF, tabulated and transformed, ready for compression.
pub struct BuiltEdf {
    /// The file name.
    pub name: String,
    /// The SPD assumed.
    pub spd: SpdChoice,
    /// The table.
    pub table: Tabulated<Vec<f64>>,
    /// Its transform.
    pub transformed: super::directional::Transformed<Vec<f64>>,
    /// The spectral plan.
    pub plan: std::sync::Arc<crate::wavelet::dwt::Plan>,
    /// Luminous flux on the grid, lm.
    pub flux_lm: f64,
    /// Radiant power on the grid, W.
    pub radiant_power_w: f64,
    /// The luminaire, for the vertex spaces' samples ([`BuiltEdf::vertex_values`]).
    pub ies: crate::io::ies::Ies,
    /// The spectrum per candela ([`per_candela`]).
    pub shape: Vec<f64>,
}

impl BuiltEdf {
    /// The spectral EDF's hat-weighted averages at the vertices of `table level + 1`
    /// (3 × 3 stratified points per vertex-level triangle): the input of a vertex space.
    #[must_use]
    pub fn vertex_values(&self) -> Vec<Vec<f64>> {
        let mesh = crate::wavelet::lifting::VertexMesh::shared(self.table.meshes[0].level + 1);
        mesh.hat_averages(|d| self.ies.candela(d), 3)
            .iter()
            .map(|c| self.shape.iter().map(|s| s * c).collect())
            .collect()
    }

    /// Compresses to `target` in the spherical basis `choice` (an automatic choice tries
    /// Haar, linear and butterfly; DESIGN §3.2), with the figures of every basis tried.
    #[must_use]
    pub fn compress(
        &self,
        settings: &super::directional::Settings,
        target: super::pipeline::CompressionTarget,
        choice: super::sphere_basis::SphereChoice,
    ) -> (
        super::directional::Compressed<Vec<f64>>,
        Vec<super::sphere_basis::Candidate>,
    ) {
        use super::sphere_basis::{ALL_BASES, SphereChoice, SphereCriterion, best_sphere_basis};
        let (bases, criterion): (&[SphereChoice], SphereCriterion) = match choice {
            SphereChoice::Auto(c) => (&ALL_BASES, c),
            _ => (std::slice::from_ref(&choice), SphereCriterion::Accuracy),
        };
        // The hat averages are the same for every vertex basis: sampled once.
        let values = std::cell::OnceCell::new();
        best_sphere_basis(bases, target, criterion, |b| match b {
            SphereChoice::Vertex(v) => {
                let space =
                    crate::wavelet::lifting::VertexSpace::shared(self.table.meshes[0].level + 1, v);
                let values = values.get_or_init(|| self.vertex_values()).clone();
                let q = super::sphere_basis::transform_vertices(values, &space);
                super::sphere_basis::compress_vertex_to(
                    &self.table,
                    &q,
                    settings,
                    Some(self.plan.clone()),
                    target,
                )
            }
            _ => super::pipeline::compress_to(
                &self.table,
                &self.transformed,
                settings,
                Some(self.plan.clone()),
                target,
            ),
        })
    }
}

/// Reads an IES file and builds its spectral EDF at `level` (k = 4 sub-samples per triangle
/// side) with the SPD `spd`, and its spectral plan: `basis` `"auto"` searches the bases
/// ([`super::pipeline::best_spectral_plan`]), a name plans that basis in `mode` at `level`
/// (`None`: the deepest). The command line, the GUI and the renderer all build EDFs here.
///
/// # Errors
/// Unreadable or malformed files, bad SPDs, a basis that cannot be planned.
pub fn build_from_ies(
    path: &std::path::Path,
    spd: &str,
    level: usize,
    grid: WavelengthGrid,
    basis: &str,
    mode: crate::wavelet::Mode,
    basis_level: Option<usize>,
) -> Result<BuiltEdf, EdfError> {
    let (ies, _lint) = crate::io::ies::read(path, &crate::io::Limits::default())?;
    let choice = SpdChoice::parse(spd);
    let s = choice.spectrum(grid)?;
    let table = edf_from_candela(|d| ies.candela(d), &s, level, IES_QUADRATURE_K)?;
    let shape = per_candela(&s)?;
    let plan = super::pipeline::spectral_plan(&table, basis, mode, basis_level)?;
    let transformed = super::directional::transform(&table);
    Ok(BuiltEdf {
        name: path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        flux_lm: luminous_flux_lm(&table, grid),
        radiant_power_w: radiant_power_w(&table, grid),
        spd: choice,
        table,
        transformed,
        plan,
        ies,
        shape,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn photometry_is_preserved() {
        // An isotropic 100 cd source emits 400π lm; the spectral EDF gives it back, for
        // several SPDs, and its radiant power follows the stated formula.
        let grid = WavelengthGrid::VISIBLE_80;
        for spd in ["D65", "A", "3000K", "F11"] {
            let s = SpdChoice::parse(spd).spectrum(grid).unwrap();
            let t = edf_from_candela(|_| 100.0, &s, 2, 2).unwrap();
            let flux = luminous_flux_lm(&t, grid);
            assert!(
                (flux - 400.0 * std::f64::consts::PI).abs() < 1e-9 * flux,
                "{spd}: {flux}"
            );
            let shape = per_candela(&s).unwrap();
            let want = 400.0 * std::f64::consts::PI * shape.iter().sum::<f64>() * grid.step_nm;
            assert!((radiant_power_w(&t, grid) - want).abs() < 1e-9 * want);
        }
        assert_eq!(SpdChoice::parse("2700K"), SpdChoice::Blackbody(2700.0));
        assert_eq!(
            SpdChoice::parse("cie:D65"),
            SpdChoice::Illuminant("D65".into())
        );
        assert!(SpdChoice::parse("-5K").spectrum(grid).is_err());
    }

    /// The export inverts the import: a quadrant-symmetric type C file with a sharp beam on a
    /// 10° grid, tabulated at level 4 and kept losslessly, is written back at its own angles
    /// with its own values (0.2 % of the peak) and its own LM-63 flux (0.05 %), read back by
    /// the parser. The cell means alone, the starting point, miss that flux by over 0.5 %.
    #[test]
    fn export_gives_back_a_coarse_files_values_and_flux() {
        use crate::io::ies::{IesOut, parse, write_lm63_2019};
        use crate::quantity::directional::{Settings, compress_table, transform};
        use crate::wavelet::nested::ThresholdMode;
        use crate::wavelet::{Mode, Planner};
        let v: Vec<f64> = (0..=18).map(|i| f64::from(i) * 10.0).collect();
        let h = [0.0, 30.0, 60.0, 90.0];
        let beam = |hh: f64, vv: f64| {
            let r = vv / (20.0 + 5.0 * (2.0 * hh.to_radians()).cos());
            5000.0 * (-r * r).exp() + 40.0 * (vv.to_radians().cos()).max(0.0)
        };
        let mut text = format!(
            "IESNA:LM-63-2002\n[TEST] unit\nTILT=NONE\n1 -1 1 {} {} 1 2 0 0 0\n1 1 10\n",
            v.len(),
            h.len()
        );
        let join = |xs: &mut dyn Iterator<Item = f64>| {
            xs.map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(" ")
        };
        text += &format!(
            "{}\n{}\n",
            join(&mut v.iter().copied()),
            join(&mut h.iter().copied())
        );
        for &hh in &h {
            text += &format!("{}\n", join(&mut v.iter().map(|&vv| beam(hh, vv))));
        }
        let path = std::path::Path::new("beam.ies");
        let limits = crate::io::Limits::default();
        let (ies, _) = parse(text.as_bytes(), path, &limits).unwrap();
        let grid = WavelengthGrid::from_range(400.0, 700.0, 20.0).unwrap();
        let spd = SpdChoice::parse("D65").spectrum(grid).unwrap();
        let table = edf_from_candela(|d| ies.candela(d), &spd, 4, IES_QUADRATURE_K).unwrap();
        let plan = Planner::global()
            .plan("haar", Mode::Periodization, grid.len, 2)
            .unwrap();
        let lossless = Settings {
            eps: vec![0.0; 2],
            adaptive: false,
            mode: ThresholdMode::Generic,
        };
        let c = compress_table(&table, &transform(&table), &lossless, Some(plan));
        let out = candela_at_source_angles(&c, grid, &ies);
        let peak = ies.table.candela_cd.iter().copied().fold(0.0, f64::max);
        for (x, y) in out.candela_cd.iter().zip(&ies.table.candela_cd) {
            assert!((x - y).abs() <= 2e-3 * peak, "{x} vs {y}");
        }
        let written = write_lm63_2019(&IesOut::like(
            &ies,
            out,
            vec![("TEST".into(), "export".into())],
        ));
        let (back, _) = parse(written.as_bytes(), path, &limits).unwrap();
        let (want, got) = (ies.flux_lm(), back.flux_lm());
        assert!((got / want - 1.0).abs() < 5e-4, "flux {got} vs {want}");
        // The cell means alone would not do.
        let mut means = ies.clone();
        means.table.candela_cd = cell_means(&c, grid, &ies).iter().map(|m| m.0).collect();
        let off = means.flux_lm() / want - 1.0;
        assert!(off.abs() > 5e-3, "cell means' flux off by {off}");
    }
}
