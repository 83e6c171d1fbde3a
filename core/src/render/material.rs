//! Materials as the renderer sees them: spectral evaluation, sampling and densities in a local
//! shading frame (z = normal), and the spectral albedo used by Russian roulette.
//!
//! A wavelet-compressed BRDF is evaluated from its compressed form and sampled through the
//! wavelet hierarchy (DESIGN §4): for the outer (fixed) direction ωo the renderer takes the
//! sampling tree of the outer leaf that contains ωo — built lazily from the reconstructed lobe
//! at that leaf's centre and cached — so the density used for sampling and for MIS is the
//! same piecewise function. Reciprocity lets the camera-side direction be the outer one:
//! f(ωo, ωi) is looked up as `[ωo, ωi]` and the tree samples f·cos θi over ωi.

use std::sync::{Arc, OnceLock};

use glam::DVec3;

use crate::brdf::AnalyticBrdf;
use crate::quantity::directional::{Compressed, EvalScratch};
use crate::sampling::{
    Fallback, SamplingTree, luminance, luminance_weights, sample_cosine_hemisphere,
};
use crate::spectrum::WavelengthGrid;
use crate::wavelet::octa::Domain;
use crate::wavelet::sphere::SphereMesh;

use super::spectral::{SpectralSampler, Wavelengths};

/// Defensive share of cosine sampling mixed into the wavelet sampling trees.
pub const DEFENSIVE: f64 = 0.1;

/// How glossy BRDFs are sampled.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum BsdfSampling {
    /// Through the wavelet hierarchy (with a defensive cosine share).
    Wavelet,
    /// Cosine-weighted hemisphere.
    Cosine,
}

/// An orthonormal frame around a normal (Duff et al. 2017, "Building an orthonormal basis,
/// revisited").
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    /// Tangent.
    pub s: DVec3,
    /// Bitangent.
    pub t: DVec3,
    /// Normal.
    pub n: DVec3,
}

impl Frame {
    /// The frame of a unit normal.
    #[must_use]
    pub fn new(n: DVec3) -> Frame {
        let sign = 1.0f64.copysign(n.z);
        let a = -1.0 / (sign + n.z);
        let b = n.x * n.y * a;
        Frame {
            s: DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
            t: DVec3::new(b, sign + n.y * n.y * a, -n.y),
            n,
        }
    }

    /// World → local.
    #[must_use]
    pub fn to_local(&self, v: DVec3) -> DVec3 {
        DVec3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    /// Local → world.
    #[must_use]
    pub fn to_world(&self, v: DVec3) -> DVec3 {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// A sampled direction.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    /// Local direction.
    pub wi: DVec3,
    /// Density per solid angle (1 for delta events, which carry their weight in `f`).
    pub pdf: f64,
    /// A specular (delta) event.
    pub delta: bool,
}

/// Grid samples of a hero-wavelength evaluation of a compressed BRDF (two per wavelength);
/// more wavelengths synthesise the whole spectrum.
const HERO_SAMPLES: usize = 8;

/// Per-thread scratch for material evaluation.
#[derive(Clone, Debug, Default)]
pub struct MaterialScratch {
    full: Vec<f64>,
    eval: Option<EvalScratch>,
    /// Grid samples a hero-wavelength evaluation needs (two neighbours per wavelength).
    samples: Vec<usize>,
}

/// A lazily built sampling tree and spectral albedo per outer leaf.
#[derive(Debug)]
struct LobeCache {
    mesh: Arc<SphereMesh>,
    entries: Vec<OnceLock<(SamplingTree, Vec<f64>)>>,
    /// For a compressed BRDF with a spectral plan: the luminance of each spectral
    /// coefficient's atom on the grid (Σ_λ atom_k(λ) ȳ(λ) over the samples), so a lobe's
    /// leaf luminances come from the leaves' coefficients ([`Compressed::lobe_summaries`]).
    /// Empty otherwise.
    atom_luminance: Vec<f64>,
}

impl LobeCache {
    fn new(mesh: Arc<SphereMesh>) -> LobeCache {
        LobeCache {
            entries: (0..mesh.len()).map(|_| OnceLock::new()).collect(),
            mesh,
            atom_luminance: Vec::new(),
        }
    }

    fn leaf(&self, wo: DVec3) -> Option<usize> {
        self.mesh.locate_at(wo, self.mesh.level)
    }
}

/// A material.
#[derive(Debug)]
pub enum MaterialModel {
    /// Spectral Lambertian reflectance on the render grid.
    Lambertian {
        /// ρ(λ) on the grid.
        reflectance: Vec<f64>,
    },
    /// An analytic spectral BRDF (evaluated exactly; sampled through a tabulated tree).
    Analytic {
        /// The model.
        model: AnalyticBrdf,
        /// Sampling trees per outer leaf (level 3) over a level-4 inner mesh.
        cache: Box<LobeCacheHandle>,
    },
    /// A wavelet-compressed spectral BRDF.
    Compressed {
        /// The compressed BRDF (outer and inner hemispheres).
        brdf: Arc<Compressed<Vec<f64>>>,
        /// Its wavelength grid.
        grid: WavelengthGrid,
        /// Sampling trees per outer leaf.
        cache: Box<LobeCacheHandle>,
    },
    /// A smooth dielectric interface.
    Dielectric {
        /// Index of refraction on the render grid.
        ior: Vec<f64>,
    },
    /// A BRDF given by a function (e.g. an uncompressed table held elsewhere), sampled by
    /// cosine.
    Function(Arc<dyn SpectralBrdf>),
}

/// A spectral BRDF as a function, for [`MaterialModel::Function`].
pub trait SpectralBrdf: Send + Sync + std::fmt::Debug {
    /// The wavelength grid of [`SpectralBrdf::eval`]'s values.
    fn grid(&self) -> WavelengthGrid;
    /// f(ωo, ωi) on the grid (local directions, upper hemisphere), into `out`.
    fn eval(&self, wo: DVec3, wi: DVec3, out: &mut [f64]);
    /// The directional albedo ∫ f(ωo, ωi) cos θi dωi on the grid, if known (Russian roulette
    /// then uses it, as for compressed BRDFs; otherwise the throughput alone).
    fn albedo(&self, _wo: DVec3) -> Option<&[f64]> {
        None
    }
}

/// The lazily built per-leaf sampling data of a glossy material (opaque).
#[derive(Debug)]
pub struct LobeCacheHandle(LobeCache);

/// Inner mesh level of the tabulated trees of analytic BRDFs.
const ANALYTIC_INNER_LEVEL: usize = 4;
/// Outer key level of the tabulated trees of analytic BRDFs.
const ANALYTIC_OUTER_LEVEL: usize = 3;

/// Reads grid values at sampled wavelengths for any grid ([`WavelengthGrid::read`]).
fn lookup_any(values: &[f64], grid: WavelengthGrid, w: &Wavelengths, out: &mut [f64]) {
    for (o, l) in out.iter_mut().zip(&w.lambda) {
        *o = grid.read(values, *l);
    }
}

/// Exact unpolarised Fresnel reflectance of a dielectric interface for cos θi (> 0 on the
/// side the normal points to) and relative index η = n_transmitted / n_incident... given as
/// `eta` = n_inside / n_outside; returns (R, cos θt) with cos θt = 0 on total internal
/// reflection (R = 1).
#[must_use]
pub fn fresnel_dielectric(cos_i: f64, eta: f64) -> (f64, f64) {
    let (cos_i, eta) = if cos_i < 0.0 {
        (-cos_i, 1.0 / eta)
    } else {
        (cos_i, eta)
    };
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return (1.0, 0.0);
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    let rs = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    let rp = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    (0.5 * (rs * rs + rp * rp), cos_t)
}

impl MaterialModel {
    /// A Lambertian.
    #[must_use]
    pub fn lambertian(reflectance: Vec<f64>) -> MaterialModel {
        MaterialModel::Lambertian { reflectance }
    }

    /// An analytic BRDF.
    #[must_use]
    pub fn analytic(model: AnalyticBrdf) -> MaterialModel {
        MaterialModel::Analytic {
            model,
            cache: Box::new(LobeCacheHandle(LobeCache::new(SphereMesh::shared(
                Domain::Hemisphere,
                ANALYTIC_OUTER_LEVEL,
            )))),
        }
    }

    /// A compressed BRDF on `grid`. Its evaluation layout is built here, with the material
    /// ([`Compressed::prepare_evaluation`]), as a table material is tabulated with its own: a
    /// render's time then counts evaluations, not the layout's construction on the first.
    #[must_use]
    pub fn compressed(brdf: Arc<Compressed<Vec<f64>>>, grid: WavelengthGrid) -> MaterialModel {
        brdf.prepare_evaluation();
        let mut cache = LobeCache::new(brdf.meshes[0].clone());
        if let Some(plan) = &brdf.plan
            && plan.samples() == grid.len
        {
            let y = luminance_weights(grid);
            let mut unit = vec![0.0; plan.coeff_len()];
            cache.atom_luminance = (0..plan.coeff_len())
                .map(|k| {
                    unit.fill(0.0);
                    unit[k] = 1.0;
                    plan.synthesize(&unit)
                        .iter()
                        .zip(&y)
                        .map(|(a, w)| a * w)
                        .sum()
                })
                .collect();
        }
        MaterialModel::Compressed {
            brdf,
            grid,
            cache: Box::new(LobeCacheHandle(cache)),
        }
    }

    /// Whether the material is a specular interface (no NEE, no photon storage).
    #[must_use]
    pub fn is_specular(&self) -> bool {
        matches!(self, MaterialModel::Dielectric { .. })
    }

    /// Whether the material is an index-matched interface: a dielectric of index 1 at every
    /// grid wavelength, which neither reflects nor bends light (the boundary of a medium).
    #[must_use]
    pub fn index_matched(&self) -> bool {
        matches!(self, MaterialModel::Dielectric { ior }
            if ior.iter().all(|v| (v - 1.0).abs() <= 1e-12))
    }

    /// Whether the material transmits (two-sided interface of a volume).
    #[must_use]
    pub fn transmits(&self) -> bool {
        self.is_specular()
    }

    /// Whether the index of refraction varies over the grid (dispersion).
    #[must_use]
    pub fn dispersive(&self) -> bool {
        match self {
            MaterialModel::Dielectric { ior } => ior
                .iter()
                .any(|v| (v - ior[0]).abs() > 1e-12 * ior[0].abs()),
            _ => false,
        }
    }

    /// f(ωo, ωi) at the sampled wavelengths (local directions, upper hemisphere; zero
    /// otherwise), without the cosine. Delta materials return zero.
    pub fn eval(
        &self,
        wo: DVec3,
        wi: DVec3,
        w: &Wavelengths,
        out: &mut [f64],
        s: &mut MaterialScratch,
    ) {
        let m = w.lambda.len();
        if wo.z <= 0.0 || wi.z <= 0.0 {
            out[..m].fill(0.0);
            return;
        }
        match self {
            MaterialModel::Lambertian { reflectance } => {
                SpectralSampler::lookup(reflectance, w, out);
                for v in &mut out[..m] {
                    *v *= std::f64::consts::FRAC_1_PI;
                }
            }
            MaterialModel::Analytic { model, .. } => {
                let g = model.grid();
                s.full.resize(g.len, 0.0);
                model.eval(wi, wo, &mut s.full);
                lookup_any(&s.full, g, w, out);
            }
            MaterialModel::Compressed { brdf, grid, .. } => {
                let scratch = s.eval.get_or_insert_with(|| brdf.scratch());
                let n = grid.len;
                if m > HERO_SAMPLES / 2 || n < 2 {
                    s.full.resize(n, 0.0);
                    brdf.eval_with_scratch(&[wo, wi], &mut s.full, scratch);
                    lookup_any(&s.full, *grid, w, out);
                    return;
                }
                // Only the two grid samples each sampled wavelength interpolates, without the
                // full synthesis (`Compressed::eval_at_with_scratch`): the values `lookup_any`
                // reads from the whole clamped spectrum.
                let mut frac = [0.0; HERO_SAMPLES / 2];
                s.samples.clear();
                for (j, t) in frac.iter_mut().enumerate().take(m) {
                    let (i, f) = grid.position(w.lambda[j]);
                    *t = f;
                    s.samples.extend([i, i + 1]);
                }
                s.full.resize(s.samples.len(), 0.0);
                brdf.eval_at_with_scratch(&[wo, wi], &s.samples, &mut s.full, scratch);
                for j in 0..m {
                    out[j] = s.full[2 * j] * (1.0 - frac[j]) + s.full[2 * j + 1] * frac[j];
                }
            }
            MaterialModel::Dielectric { .. } => out[..m].fill(0.0),
            MaterialModel::Function(f) => {
                let g = f.grid();
                s.full.resize(g.len, 0.0);
                f.eval(wo, wi, &mut s.full);
                lookup_any(&s.full, g, w, out);
            }
        }
    }

    /// The lobe for sampling: built only when `sampling` uses it (a cosine-sampled material
    /// never pays for its trees).
    fn sampling_lobe(
        &self,
        wo: DVec3,
        sampling: BsdfSampling,
    ) -> Option<&(SamplingTree, Vec<f64>)> {
        match sampling {
            BsdfSampling::Wavelet => self.lobe(wo),
            _ => None,
        }
    }

    fn lobe(&self, wo: DVec3) -> Option<&(SamplingTree, Vec<f64>)> {
        match self {
            MaterialModel::Analytic { model, cache } => {
                let c = &cache.0;
                let leaf = c.leaf(wo)?;
                Some(c.entries[leaf].get_or_init(|| {
                    let centre =
                        crate::wavelet::sphere::shared_triangles(c.mesh.domain, c.mesh.level)[leaf]
                            .centroid();
                    let inner = SphereMesh::shared(Domain::Hemisphere, ANALYTIC_INNER_LEVEL);
                    let g = model.grid();
                    let mut vals = vec![0.0; inner.len() * g.len];
                    for (t, o) in
                        crate::wavelet::sphere::shared_triangles(inner.domain, inner.level)
                            .iter()
                            .zip(vals.chunks_exact_mut(g.len))
                    {
                        model.eval(t.centroid(), centre, o);
                    }
                    lobe_from_values(inner, &vals, g)
                }))
            }
            MaterialModel::Compressed { brdf, grid, cache } => {
                let c = &cache.0;
                let leaf = c.leaf(wo)?;
                Some(c.entries[leaf].get_or_init(|| {
                    let centre =
                        crate::wavelet::sphere::shared_triangles(c.mesh.domain, c.mesh.level)[leaf]
                            .centroid();
                    let inner = brdf.meshes[1].clone();
                    match &brdf.plan {
                        Some(plan) if !c.atom_luminance.is_empty() => {
                            // From the leaves' coefficients: no spectrum synthesised per leaf.
                            let mut lum = vec![0.0; inner.len()];
                            let mut weighted = vec![0.0; plan.coeff_len()];
                            brdf.lobe_summaries(
                                centre,
                                &c.atom_luminance,
                                &inner.projected,
                                &mut lum,
                                &mut weighted,
                            );
                            let albedo = plan.synthesize(&weighted);
                            lobe_from_summaries(inner, &lum, albedo)
                        }
                        _ => lobe_from_values(inner, &brdf.slice(Some(centre)), *grid),
                    }
                }))
            }
            _ => None,
        }
    }

    /// Density of [`MaterialModel::sample`] choosing `wi` given `wo` (local).
    #[must_use]
    pub fn pdf(&self, wo: DVec3, wi: DVec3, sampling: BsdfSampling) -> f64 {
        if wo.z <= 0.0 || wi.z <= 0.0 {
            return 0.0;
        }
        match self {
            MaterialModel::Dielectric { .. } => 0.0,
            MaterialModel::Lambertian { .. } => wi.z * std::f64::consts::FRAC_1_PI,
            _ => match (sampling, self.sampling_lobe(wo, sampling)) {
                (BsdfSampling::Wavelet, Some((tree, _))) => tree.pdf(wi),
                _ => wi.z * std::f64::consts::FRAC_1_PI,
            },
        }
    }

    /// Samples ωi given ωo (local). Opaque materials need ωo above the surface (`wo.z > 0`,
    /// else `None`); for a dielectric the sign of `wo.z` says which side the ray is on. For
    /// delta events the returned sample has `delta` set and `weight` receives f·|cos|/pdf per
    /// wavelength (for a refraction that is 1/η², radiance being scaled across the interface);
    /// otherwise `weight` is untouched and the caller evaluates f.
    pub fn sample(
        &self,
        wo: DVec3,
        u: [f64; 3],
        sampling: BsdfSampling,
        w: &Wavelengths,
        weight: &mut [f64],
    ) -> Option<BsdfSample> {
        match self {
            MaterialModel::Dielectric { ior } => {
                // The hero wavelength's index (companions are terminated by the caller when
                // the material is dispersive).
                let mut eta = [0.0];
                let hero = Wavelengths {
                    lambda: vec![w.lambda[0]],
                    index: vec![w.index[0]],
                    frac: vec![w.frac[0]],
                    xyz_weight: vec![[0.0; 3]],
                    single: true,
                };
                SpectralSampler::lookup(ior, &hero, &mut eta);
                let eta = eta[0];
                let (r, cos_t) = fresnel_dielectric(wo.z, eta);
                let m = w.lambda.len();
                if u[0] < r {
                    weight[..m].fill(1.0);
                    Some(BsdfSample {
                        wi: DVec3::new(-wo.x, -wo.y, wo.z),
                        pdf: 1.0,
                        delta: true,
                    })
                } else {
                    // Refraction: η relative to the side ωo is on.
                    let (e, n_sign) = if wo.z > 0.0 {
                        (eta, 1.0)
                    } else {
                        (1.0 / eta, -1.0)
                    };
                    let wi = (-wo / e) + DVec3::Z * n_sign * (wo.z.abs() / e - cos_t);
                    // Radiance is scaled by 1/η² across the interface (Veach 1997, §5.2).
                    weight[..m].fill(1.0 / (e * e));
                    Some(BsdfSample {
                        wi: DVec3::new(wi.x, wi.y, -n_sign * cos_t).normalize(),
                        pdf: 1.0,
                        delta: true,
                    })
                }
            }
            MaterialModel::Lambertian { .. } => {
                if wo.z <= 0.0 {
                    return None;
                }
                let wi = sample_cosine_hemisphere([u[1], u[2]]);
                Some(BsdfSample {
                    pdf: wi.z * std::f64::consts::FRAC_1_PI,
                    wi,
                    delta: false,
                })
            }
            _ => {
                if wo.z <= 0.0 {
                    return None;
                }
                match (sampling, self.sampling_lobe(wo, sampling)) {
                    (BsdfSampling::Wavelet, Some((tree, _))) => {
                        let s = tree.sample(u)?;
                        (s.pdf > 0.0 && s.dir.z > 0.0).then_some(BsdfSample {
                            wi: s.dir,
                            pdf: s.pdf,
                            delta: false,
                        })
                    }
                    _ => {
                        let wi = sample_cosine_hemisphere([u[1], u[2]]);
                        (wi.z > 0.0).then_some(BsdfSample {
                            pdf: wi.z * std::f64::consts::FRAC_1_PI,
                            wi,
                            delta: false,
                        })
                    }
                }
            }
        }
    }

    /// A non-specular scattering: samples ωi given ωo and multiplies `beta` by
    /// f·cos θi / (pdf·`q`) at the sampled wavelengths (`q` a Russian-roulette survival
    /// probability, 1 for none); `f` receives f. None when no direction is drawn or every
    /// wavelength's throughput is zero.
    #[allow(clippy::too_many_arguments)]
    pub fn scatter(
        &self,
        wo: DVec3,
        u: [f64; 3],
        sampling: BsdfSampling,
        w: &Wavelengths,
        q: f64,
        beta: &mut [f64],
        f: &mut [f64],
        weight: &mut [f64],
        s: &mut MaterialScratch,
    ) -> Option<BsdfSample> {
        let bs = self.sample(wo, u, sampling, w, weight)?;
        self.eval(wo, bs.wi, w, f, s);
        let k = bs.wi.z / (bs.pdf * q);
        let mut alive = false;
        for j in 0..w.lambda.len() {
            beta[j] *= f[j] * k;
            alive |= beta[j] > 0.0;
        }
        alive.then_some(bs)
    }

    /// The spectral directional albedo ∫ f cos θi dωi for ωo at the sampled wavelengths
    /// (precomputed per outer leaf for glossy materials), for Russian roulette.
    pub fn albedo(&self, wo: DVec3, w: &Wavelengths, out: &mut [f64]) {
        let m = w.lambda.len();
        match self {
            MaterialModel::Lambertian { reflectance } => {
                SpectralSampler::lookup(reflectance, w, out)
            }
            MaterialModel::Dielectric { .. } => out[..m].fill(1.0),
            MaterialModel::Analytic { model, .. } => match self.lobe(wo) {
                Some((_, a)) => lookup_any(a, model.grid(), w, out),
                None => out[..m].fill(0.0),
            },
            MaterialModel::Compressed { grid, .. } => match self.lobe(wo) {
                Some((_, a)) => lookup_any(a, *grid, w, out),
                None => out[..m].fill(0.0),
            },
            // Unknown: roulette on the throughput alone.
            MaterialModel::Function(f) => match f.albedo(wo) {
                Some(a) => lookup_any(a, f.grid(), w, out),
                None => out[..m].fill(1.0),
            },
        }
    }
}

/// A sampling tree (luminance of f·projected solid angle, cosine defensive share) and the
/// spectral albedo from leaf values of one lobe.
fn lobe_from_values(
    mesh: Arc<SphereMesh>,
    vals: &[f64],
    grid: WavelengthGrid,
) -> (SamplingTree, Vec<f64>) {
    let lum = luminance(vals, Some(grid));
    let mut albedo = vec![0.0; grid.len];
    for (v, p) in vals.chunks_exact(grid.len).zip(&mesh.projected) {
        for (a, x) in albedo.iter_mut().zip(v) {
            *a += x.max(0.0) * p;
        }
    }
    lobe_from_summaries(mesh, &lum, albedo)
}

/// A lobe from the luminance of f on every inner leaf (negative values count as zero) and
/// its spectral albedo Σ_leaf f · projected solid angle (clamped at zero here): the sampling
/// tree of luminance × projected solid angle, and the albedo.
fn lobe_from_summaries(
    mesh: Arc<SphereMesh>,
    lum: &[f64],
    mut albedo: Vec<f64>,
) -> (SamplingTree, Vec<f64>) {
    let weights: Vec<f64> = lum
        .iter()
        .zip(&mesh.projected)
        .map(|(l, p)| l.max(0.0) * p)
        .collect();
    albedo.iter_mut().for_each(|a| *a = a.max(0.0));
    let level = mesh.level;
    (
        SamplingTree::new(mesh, &weights, level, DEFENSIVE, Fallback::Cosine),
        albedo,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::spectral::SpectralMode;

    /// A compressed BRDF's lobe built from its leaves' coefficients (the atoms' luminances,
    /// one synthesis of the weighted coefficients) equals the lobe built from its
    /// reconstructed spectra, leaf by leaf, where those are non-negative: the albedo and the
    /// sampling tree's pdf, for a lossless GGX gold in two spectral plans.
    #[test]
    fn a_lobe_from_the_coefficients_equals_the_lobe_from_the_spectra() {
        use crate::quantity::pipeline::{
            CompressionTarget, build_analytic_brdf, compress_to, default_settings,
        };
        let grid = WavelengthGrid::parse("400:700:10").unwrap();
        for basis in ["db2", "haar"] {
            let b = build_analytic_brdf(
                "ggx:gold:alpha=0.3",
                grid,
                2,
                3,
                basis,
                crate::wavelet::Mode::Periodization,
            )
            .unwrap();
            let mut lossless = default_settings(3);
            lossless.eps = vec![0.0; 3];
            let c = Arc::new(compress_to(
                &b.table,
                &b.transformed,
                &lossless,
                Some(b.plan.clone()),
                CompressionTarget::Thresholds,
            ));
            let m = MaterialModel::compressed(c.clone(), grid);
            let MaterialModel::Compressed { cache, .. } = &m else {
                unreachable!()
            };
            assert_eq!(cache.0.atom_luminance.len(), b.plan.coeff_len());
            let outer = crate::wavelet::sphere::triangles(Domain::Hemisphere, c.meshes[0].level);
            for (k, t) in outer.iter().enumerate().step_by(5) {
                let centre = t.centroid();
                let (tree, albedo) = m.lobe(centre).unwrap();
                assert_eq!(cache.0.leaf(centre), Some(k));
                let (want_tree, want_albedo) =
                    lobe_from_values(c.meshes[1].clone(), &c.slice(Some(centre)), grid);
                for (a, w) in albedo.iter().zip(&want_albedo) {
                    assert!(
                        (a - w).abs() <= 1e-9 * w.abs().max(1e-9),
                        "{basis} leaf {k}: {a} vs {w}"
                    );
                }
                for j in 0..20 {
                    let x = j as f64 * 0.31;
                    let d =
                        DVec3::new(x.cos() * 0.7, x.sin() * 0.7, 0.4 + 0.02 * j as f64).normalize();
                    let (p, q) = (tree.pdf(d), want_tree.pdf(d));
                    assert!(
                        (p - q).abs() <= 1e-9 * q.max(1e-9),
                        "{basis} leaf {k}: pdf {p} vs {q}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_compressed_brdf_at_sampled_wavelengths_reads_what_the_full_spectrum_gives() {
        use crate::quantity::pipeline::{
            CompressionTarget, build_analytic_brdf, compress_to, default_settings,
        };
        use crate::render::spectral::SpectralSampler;
        let grid = WavelengthGrid::parse("400:700:10").unwrap();
        let b = build_analytic_brdf(
            "ggx:gold:alpha=0.3",
            grid,
            2,
            2,
            "db2",
            crate::wavelet::Mode::Periodization,
        )
        .unwrap();
        let c = Arc::new(compress_to(
            &b.table,
            &b.transformed,
            &default_settings(3),
            Some(b.plan.clone()),
            CompressionTarget::Ratio(8.0),
        ));
        let m = MaterialModel::compressed(c.clone(), grid);
        let sampler = SpectralSampler::new(WavelengthGrid::VISIBLE_80, SpectralMode::Hero);
        let mut w = sampler.empty();
        let (mut s, mut es) = (MaterialScratch::default(), c.scratch());
        let mut full = vec![0.0; grid.len];
        let (mut got, mut want) = (vec![0.0; 8], vec![0.0; 8]);
        let mut checked = 0;
        for k in 0..200 {
            let u = (k as f64 + 0.5) / 200.0;
            sampler.sample(u, &mut w);
            let a = (k as f64 * 0.37).sin() * 0.8;
            let wo = DVec3::new(a, 0.2, 1.0).normalize();
            let wi = DVec3::new(-0.3, a * 0.5, 0.9).normalize();
            m.eval(wo, wi, &w, &mut got, &mut s);
            // Reference: the whole clamped spectrum, then the linear interpolation.
            c.eval_with_scratch(&[wo, wi], &mut full, &mut es);
            lookup_any(&full, grid, &w, &mut want);
            for j in 0..w.lambda.len() {
                assert!(
                    (got[j] - want[j]).abs() <= 1e-9 * want[j].abs().max(1e-9),
                    "{j}: {} vs {}",
                    got[j],
                    want[j]
                );
                checked += usize::from(want[j] > 0.0);
            }
        }
        assert!(checked > 100, "{checked} non-zero values");
    }

    #[test]
    fn frame_is_orthonormal() {
        for n in [
            DVec3::Z,
            -DVec3::Z,
            DVec3::new(0.3, -0.5, 0.8).normalize(),
            DVec3::X,
        ] {
            let f = Frame::new(n);
            assert!(f.s.dot(f.t).abs() < 1e-12 && f.s.dot(f.n).abs() < 1e-12);
            assert!((f.s.cross(f.t) - f.n).length() < 1e-12);
            let v = DVec3::new(0.2, 0.7, -0.1);
            assert!((f.to_world(f.to_local(v)) - v).length() < 1e-12);
        }
    }

    /// Fresnel against the closed form at normal incidence and energy conservation of the
    /// refracted direction (Snell's law).
    #[test]
    fn dielectric_fresnel_and_snell() {
        let (r0, _) = fresnel_dielectric(1.0, 1.5);
        assert!((r0 - 0.04).abs() < 1e-12);
        let (r, ct) = fresnel_dielectric(-0.1, 1.5);
        assert_eq!((r, ct), (1.0, 0.0)); // total internal reflection from inside at grazing
        let grid = WavelengthGrid::parse("400:700:10").unwrap();
        let sampler = SpectralSampler::new(grid, SpectralMode::Hero);
        let mut w = sampler.empty();
        sampler.sample(0.25, &mut w);
        let glass = MaterialModel::Dielectric {
            ior: vec![1.5; grid.len],
        };
        let wo = DVec3::new(0.6, 0.0, 0.8);
        let mut weight = vec![0.0; 4];
        let s = glass
            .sample(wo, [0.99, 0.0, 0.0], BsdfSampling::Cosine, &w, &mut weight)
            .unwrap();
        assert!(s.delta && s.wi.z < 0.0);
        let sin_i = (1.0f64 - 0.64).sqrt();
        let sin_t = (1.0 - s.wi.z * s.wi.z).sqrt();
        assert!((sin_i - 1.5 * sin_t).abs() < 1e-12, "Snell");
        assert!(s.wi.x < 0.0, "refracted to the other side of the normal");
        assert!((weight[0] - 1.0 / 2.25).abs() < 1e-12);
    }
}
