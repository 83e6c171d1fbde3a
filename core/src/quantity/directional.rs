//! Directional quantities in wavelet form: functions of one direction (EDF, reflectance) or two
//! (BRDF, phase function), spectral or monochrome, tabulated as averages over the triangles of
//! the octahedral subdivision, transformed by the generic transform, compressed with per-space
//! thresholds and evaluated from the compressed form.
//!
//! One generic implementation serves every quantity: [`Tabulated<S>`] holds one value of type
//! `S` (`Vec<f64>`: a spectrum; `f64`: monochrome) per leaf triangle (tuple) and a list of
//! meshes, outer first; the transform nests [`SphereCoeffs`] once per mesh.
//!
//! **Physically valid reconstruction.** Reconstructed values are clamped at zero when
//! evaluated (the clamp is part of the representation and is what the errors measure). For
//! BRDFs the clamp can add energy, so after compression the largest reconstructed directional
//! albedo ∫ max(0, f̃) cos θo dωo over all incoming triangles and wavelengths is compared with
//! the input's; if it is larger, the whole compressed BRDF is scaled by the ratio (stored in
//! [`Compressed::scale`]). So a compressed BRDF never reflects more than the input's maximum
//! albedo.

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use crate::wavelet::compress::ErrorSums;
use crate::wavelet::dwt::Plan;
use crate::wavelet::nested::{
    Compressible, FlatTree, ScaleHistogram, SparseSphere, ThresholdMode, compress_quantity,
    critical_histogram,
};
use crate::wavelet::octa::SphericalTriangle;
use crate::wavelet::space::SphereCoeffs;
use crate::wavelet::sphere::{PathWeight, SphereMesh};

/// Which radiometric quantity a table holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum QuantityKind {
    /// Emission per direction (sphere).
    Edf,
    /// Reflectance over one direction (hemisphere).
    Reflectance,
    /// BRDF: incoming × outgoing hemispheres.
    Brdf,
    /// Phase function: sphere × sphere.
    Phase,
}

/// Averages over leaf triangles (tuples, outer index major) of a function of 1 or 2
/// directions whose values are of type `S`.
#[derive(Clone, Debug)]
pub struct Tabulated<S> {
    /// The quantity.
    pub kind: QuantityKind,
    /// One mesh per directional space, outer first.
    pub meshes: Vec<Arc<SphereMesh>>,
    /// Values, `leaves[i_outer * n_inner + i_inner]`.
    pub leaves: Vec<S>,
}

/// Midpoint stratification of a triangle: k×k points of the unit square through Arvo's
/// area-preserving map; their mean is the quadrature of the triangle average (error O(h²)
/// for smooth integrands, h the sub-cell size).
#[must_use]
pub fn stratified_points(t: &SphericalTriangle, k: usize) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(k * k);
    for a in 0..k {
        for b in 0..k {
            out.push(t.sample_uniform([(a as f64 + 0.5) / k as f64, (b as f64 + 0.5) / k as f64]));
        }
    }
    out
}

impl<S: Compressible> Tabulated<S> {
    /// Solid-angle weight of leaf tuple `i` (product of the leaf solid angles).
    #[must_use]
    pub fn weight(&self, i: usize) -> f64 {
        match self.meshes.len() {
            1 => self.meshes[0].leaf_areas()[i],
            _ => {
                let n = self.meshes[1].len();
                self.meshes[0].leaf_areas()[i / n] * self.meshes[1].leaf_areas()[i % n]
            }
        }
    }
}

/// A transformed quantity: one directional space (EDF, reflectance).
pub type Directional<S> = SphereCoeffs<S>;
/// A transformed quantity: two directional spaces (BRDF, phase function).
pub type Bidirectional<S> = SphereCoeffs<SphereCoeffs<S>>;

/// Analysis of a one-direction table.
#[must_use]
pub fn transform1<S: Compressible>(t: &Tabulated<S>) -> Directional<S> {
    assert_eq!(t.meshes.len(), 1);
    SphereCoeffs {
        coeffs: t.meshes[0].analyze(&t.leaves),
        mesh: t.meshes[0].clone(),
    }
}

/// Analysis of a two-direction table: the inner (outgoing) transform of every outer leaf, then
/// the outer transform of those coefficient functions.
#[must_use]
pub fn transform2<S: Compressible>(t: &Tabulated<S>) -> Bidirectional<S> {
    assert_eq!(t.meshes.len(), 2);
    let (outer, inner) = (&t.meshes[0], &t.meshes[1]);
    let n = inner.len();
    let rows: Vec<SphereCoeffs<S>> = t
        .leaves
        .par_chunks_exact(n)
        .map(|row| SphereCoeffs {
            coeffs: inner.analyze(row),
            mesh: inner.clone(),
        })
        .collect();
    SphereCoeffs {
        coeffs: outer.analyze(&rows),
        mesh: outer.clone(),
    }
}

/// Compression statistics (DESIGN §3.5).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Stats {
    /// Initial number of coefficients (leaf tuples × wavelengths).
    pub initial: usize,
    /// Kept innermost coefficients.
    pub kept: usize,
    /// initial / kept.
    pub ratio: f64,
    /// Compression rate τ = 100(1 − 1/r), percent.
    pub rate_percent: f64,
    /// Bytes of the stored sparse form.
    pub bytes: usize,
    /// e(L1), percent, solid-angle weighted.
    pub e_l1_percent: f64,
    /// e(L2), percent, solid-angle weighted.
    pub e_l2_percent: f64,
    /// Seconds of compression (thresholding, search and validity pass; not the transform).
    pub analysis_secs: f64,
}

/// The settings of a compression.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Settings {
    /// Relative thresholds, one per space, outer first (the absolute threshold of the
    /// outermost space is ε₀ times the quantity's range).
    pub eps: Vec<f64>,
    /// Adaptive local thresholds ε·d.
    pub adaptive: bool,
    /// Generic (nested) or global thresholding.
    pub mode: ThresholdMode,
}

/// A compressed quantity with everything needed to evaluate it.
#[derive(Clone, Debug)]
pub struct Compressed<S: Compressible> {
    /// The quantity.
    pub kind: QuantityKind,
    /// One mesh per directional space, outer first.
    pub meshes: Vec<Arc<SphereMesh>>,
    /// The spectral transform (None for monochrome).
    pub plan: Option<Arc<Plan>>,
    /// Kept coefficients, flattened for evaluation (one [`crate::wavelet::nested::RankSets`]
    /// per directional space, outer first, then the innermost values).
    pub root: FlatTree,
    /// Global scale that keeps a BRDF's albedo within the input's (1 otherwise).
    pub scale: f64,
    /// The settings used.
    pub settings: Settings,
    /// Statistics.
    pub stats: Stats,
    /// The innermost value type (spectrum or scalar).
    pub(crate) value: std::marker::PhantomData<S>,
}

/// Scratch for evaluations (reused across calls; no allocation on the hot path).
#[derive(Clone, Debug)]
pub struct EvalScratch {
    paths: [[PathWeight; 64]; 2],
    acc: Vec<f64>,
    dwt: Vec<f64>,
}

impl<S: Compressible> Compressed<S> {
    /// Number of values per evaluation (wavelengths, or 1).
    #[must_use]
    pub fn value_len(&self) -> usize {
        self.plan.as_ref().map_or(1, |p| p.len())
    }

    /// Scratch for [`Compressed::eval_with_scratch`].
    #[must_use]
    pub fn scratch(&self) -> EvalScratch {
        let (c, s) = self
            .plan
            .as_ref()
            .map_or((1, 0), |p| (p.coeff_len(), p.scratch_len()));
        EvalScratch {
            paths: [[PathWeight {
                index: 0,
                weight: 0.0,
            }; 64]; 2],
            acc: vec![0.0; c],
            dwt: vec![0.0; s],
        }
    }

    /// Sums the kept coefficients along the paths of `dirs` into the dense (spectral
    /// coefficient) accumulator; false outside the domain.
    fn accumulate(&self, dirs: &[DVec3], s: &mut EvalScratch) -> bool {
        s.acc.fill(0.0);
        let [p0, p1] = &mut s.paths;
        let Some(n0) = self.meshes[0].path_weights(dirs[0], p0) else {
            return false;
        };
        if self.root.depth() == 1 {
            self.root.accumulate(self.scale, &[&p0[..n0]], &mut s.acc);
        } else {
            let Some(n1) = self.meshes[1].path_weights(dirs[1], p1) else {
                return false;
            };
            self.root
                .accumulate(self.scale, &[&p0[..n0], &p1[..n1]], &mut s.acc);
        }
        true
    }

    /// The value at `dirs` (one direction per space, outer first) into `out`
    /// ([`Compressed::value_len`] values), clamped at zero: O(L) per directional space plus one
    /// 1D synthesis. Zero outside the domain. Allocates nothing.
    pub fn eval_with_scratch(&self, dirs: &[DVec3], out: &mut [f64], s: &mut EvalScratch) {
        if !self.accumulate(dirs, s) {
            out.fill(0.0);
            return;
        }
        match &self.plan {
            Some(plan) => plan.synthesize_with_scratch(&s.acc, out, &mut s.dwt),
            None => out[0] = s.acc[0],
        }
        for v in out.iter_mut() {
            *v = v.max(0.0);
        }
    }

    /// The value at chosen wavelength indices only (sum of the kept coefficients' synthesis
    /// atoms at those samples), clamped at zero.
    pub fn eval_at_with_scratch(
        &self,
        dirs: &[DVec3],
        samples: &[usize],
        out: &mut [f64],
        s: &mut EvalScratch,
    ) {
        if !self.accumulate(dirs, s) {
            out.fill(0.0);
            return;
        }
        match &self.plan {
            Some(plan) => {
                let atoms = plan.atoms();
                let n = plan.len();
                for (o, &k) in out.iter_mut().zip(samples) {
                    let mut v = 0.0;
                    for (c, a) in s.acc.iter().enumerate() {
                        if *a != 0.0 {
                            v += a * atoms[c * n + k];
                        }
                    }
                    *o = v.max(0.0);
                }
            }
            None => out.iter_mut().for_each(|o| *o = s.acc[0].max(0.0)),
        }
    }

    /// Every finest-level value of the inner space for a fixed outer direction (a BRDF's
    /// lobe for one ωi, or all of an EDF), clamped: `n_inner × value_len` values, leaf-major.
    #[must_use]
    pub fn slice(&self, outer: Option<DVec3>) -> Vec<f64> {
        self.slice_scaled(outer, self.scale)
    }

    /// [`Compressed::slice`] with `scale` in place of the validity scale.
    fn slice_scaled(&self, outer: Option<DVec3>, scale: f64) -> Vec<f64> {
        let m = self.value_len();
        let clen = self.plan.as_ref().map_or(1, |p| p.coeff_len());
        // Dense coefficient functions (in the spectral coefficient space) of the last sphere.
        let root = &self.root;
        let (mesh, dense): (&SphereMesh, Vec<Vec<f64>>) = if root.depth() == 1 {
            let mut d = vec![vec![0.0; clen]; self.meshes[0].len()];
            for (i, n) in root.space(0).iter(0) {
                root.add_leaf(n, scale, &mut d[i as usize]);
            }
            (&self.meshes[0], d)
        } else {
            let mut p = [PathWeight {
                index: 0,
                weight: 0.0,
            }; 64];
            let n = outer
                .and_then(|w| self.meshes[0].path_weights(w, &mut p))
                .unwrap_or(0);
            let mut d = vec![vec![0.0; clen]; self.meshes[1].len()];
            for pw in &p[..n] {
                if let Some(o) = root.space(0).find(0, pw.index) {
                    for (i, leaf) in root.space(1).iter(o) {
                        root.add_leaf(leaf, scale * pw.weight, &mut d[i as usize]);
                    }
                }
            }
            (&self.meshes[1], d)
        };
        let leaves = mesh.synthesize(&dense);
        let mut out = vec![0.0; leaves.len() * m];
        out.par_chunks_exact_mut(m).zip(&leaves).for_each(|(o, c)| {
            match &self.plan {
                Some(plan) => o.copy_from_slice(&plan.synthesize(c)),
                None => o[0] = c[0],
            }
            o.iter_mut().for_each(|v| *v = v.max(0.0));
        });
        out
    }
}

/// Flattens a leaf value into samples.
pub trait Samples {
    /// The samples of the value.
    fn samples(&self) -> &[f64];
}
impl Samples for Vec<f64> {
    fn samples(&self) -> &[f64] {
        self
    }
}
impl Samples for f64 {
    fn samples(&self) -> &[f64] {
        std::slice::from_ref(self)
    }
}

/// Compresses a transformed table, computes the validity scale and the errors.
///
/// # Panics
/// If `settings.eps` does not have one threshold per space.
pub fn compress_table<S: Compressible + Samples>(
    table: &Tabulated<S>,
    transformed: &Transformed<S>,
    settings: &Settings,
    plan: Option<Arc<Plan>>,
) -> Compressed<S> {
    let t0 = Instant::now();
    let (root, kept, bytes) = match transformed {
        Transformed::One(q) => {
            let r = compress_quantity(
                q,
                &settings.eps,
                settings.adaptive,
                settings.mode,
                plan.clone(),
            )
            .unwrap_or_else(|| SparseSphere::from_items(q.coeffs.len(), Vec::new()));
            (
                FlatTree::new::<SphereCoeffs<S>>(&r),
                <SphereCoeffs<S> as Compressible>::kept_scalars(&r),
                <SphereCoeffs<S> as Compressible>::stored_bytes(&r),
            )
        }
        Transformed::Two(q) => {
            let r = compress_quantity(
                q,
                &settings.eps,
                settings.adaptive,
                settings.mode,
                plan.clone(),
            )
            .unwrap_or_else(|| SparseSphere::from_items(q.coeffs.len(), Vec::new()));
            (
                FlatTree::new::<SphereCoeffs<SphereCoeffs<S>>>(&r),
                <SphereCoeffs<SphereCoeffs<S>> as Compressible>::kept_scalars(&r),
                <SphereCoeffs<SphereCoeffs<S>> as Compressible>::stored_bytes(&r),
            )
        }
    };
    let values = table.leaves.first().map_or(1, |v| v.samples().len());
    let initial = table.leaves.len() * values;
    let mut c = Compressed {
        kind: table.kind,
        meshes: table.meshes.clone(),
        plan,
        root,
        scale: 1.0,
        settings: settings.clone(),
        stats: Stats {
            initial,
            kept,
            bytes,
            ratio: initial as f64 / kept.max(1) as f64,
            ..Stats::default()
        },
        value: std::marker::PhantomData,
    };
    c.stats.rate_percent = 100.0 * (1.0 - 1.0 / c.stats.ratio);
    let recon = reconstruct_all(&c);
    if table.kind == QuantityKind::Brdf {
        let a_in = max_albedo(table, |i| table.leaves[i].samples().to_vec());
        let a_out = max_albedo(table, |i| recon[i * values..(i + 1) * values].to_vec());
        if a_out > a_in && a_out > 0.0 {
            c.scale = a_in / a_out;
        }
    }
    let mut sums = ErrorSums::default();
    for (i, leaf) in table.leaves.iter().enumerate() {
        let w = table.weight(i);
        for (k, &v) in leaf.samples().iter().enumerate() {
            sums.add(v, c.scale * recon[i * values + k], w);
        }
    }
    let e = sums.finish();
    c.stats.e_l1_percent = e.e_l1_percent;
    c.stats.e_l2_percent = e.e_l2_percent;
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
}

/// The largest directional albedo Σ_o max(0, f)·projected solid angle over outer leaves and
/// wavelengths, for a BRDF table whose leaf `i` values are given by `value(i)` (the exact
/// albedo of the piecewise-constant representation).
pub fn max_albedo<S: Compressible>(
    table: &Tabulated<S>,
    value: impl Fn(usize) -> Vec<f64> + Sync,
) -> f64 {
    let n_in = table.meshes[0].len();
    let n_out = table.meshes[1].len();
    let psa = &table.meshes[1].projected;
    (0..n_in)
        .into_par_iter()
        .map(|i| {
            let mut acc: Vec<f64> = Vec::new();
            for o in 0..n_out {
                let v = value(i * n_out + o);
                if acc.is_empty() {
                    acc = vec![0.0; v.len()];
                }
                for (a, x) in acc.iter_mut().zip(&v) {
                    *a += x.max(0.0) * psa[o];
                }
            }
            acc.into_iter().fold(0.0, f64::max)
        })
        .reduce(|| 0.0, f64::max)
}

/// Every leaf value of the compressed quantity, without the validity scale (leaf-major,
/// values contiguous).
#[must_use]
pub fn reconstruct_all<S: Compressible>(c: &Compressed<S>) -> Vec<f64> {
    match c.meshes.len() {
        1 => c.slice_scaled(None, 1.0),
        _ => c.meshes[0]
            .leaf_triangles()
            .par_iter()
            .flat_map_iter(|t| c.slice_scaled(Some(t.centroid()), 1.0))
            .collect(),
    }
}

/// A transformed table.
#[derive(Clone, Debug)]
pub enum Transformed<S> {
    /// One directional space.
    One(Directional<S>),
    /// Two directional spaces.
    Two(Bidirectional<S>),
}

/// Transforms a table (one or two directional spaces).
#[must_use]
pub fn transform<S: Compressible>(t: &Tabulated<S>) -> Transformed<S> {
    match t.meshes.len() {
        1 => Transformed::One(transform1(t)),
        _ => Transformed::Two(transform2(t)),
    }
}

/// Compresses with every threshold of `base` multiplied by `scale`.
fn compress_scaled<S: Compressible + Samples>(
    table: &Tabulated<S>,
    transformed: &Transformed<S>,
    base: &Settings,
    plan: Option<Arc<Plan>>,
    scale: f64,
) -> Compressed<S> {
    let mut st = base.clone();
    st.eps = base.eps.iter().map(|e| e * scale).collect();
    compress_table(table, transformed, &st, plan)
}

/// Finds the scale s of `base.eps` whose compression meets `target_ratio` (initial / kept)
/// within 1 % when the coefficient counts allow it. Every innermost coefficient has a
/// critical scale (the largest s at which it is still kept), so one pass builds their
/// histogram, the scale for the target count is read off it, and one compression at that
/// scale follows (a short bisection refines it in the rare case the histogram bin was too
/// coarse).
pub fn compress_to_ratio<S: Compressible + Samples>(
    table: &Tabulated<S>,
    transformed: &Transformed<S>,
    base: &Settings,
    plan: Option<Arc<Plan>>,
    target_ratio: f64,
) -> Compressed<S> {
    let t0 = Instant::now();
    let with_scale = |s: f64| compress_scaled(table, transformed, base, plan.clone(), s);
    let values = table.leaves.first().map_or(1, |v| v.samples().len());
    let initial = table.leaves.len() * values;
    let target = ((initial as f64 / target_ratio).round() as usize).max(1);
    let hist = match transformed {
        Transformed::One(q) => {
            critical_histogram(q, &base.eps, base.adaptive, base.mode, plan.clone())
        }
        Transformed::Two(q) => {
            critical_histogram(q, &base.eps, base.adaptive, base.mode, plan.clone())
        }
    };
    if hist.count() <= target {
        // Every non-zero coefficient is needed for the target: the lossless compression is
        // the closest reachable ratio (higher than the target).
        let mut best = with_scale(ScaleHistogram::edge(0));
        best.stats.analysis_secs = t0.elapsed().as_secs_f64();
        return best;
    }
    let (scale, _) = hist.scale_for_count(target);
    let mut best = with_scale(scale);
    let within = |c: &Compressed<S>| (c.stats.ratio - target_ratio).abs() <= 0.01 * target_ratio;
    if !within(&best) {
        // Refine by bisection on log s around the histogram's answer.
        let (mut lo, mut hi) = ((scale / 1.01).ln(), (scale * 1.01).ln());
        for _ in 0..20 {
            let mid = 0.5 * (lo + hi);
            let c = with_scale(mid.exp());
            if (c.stats.ratio / target_ratio).ln().abs()
                < (best.stats.ratio / target_ratio).ln().abs()
            {
                best = c.clone();
            }
            if within(&best) {
                break;
            }
            if c.stats.ratio < target_ratio {
                lo = mid;
            } else {
                hi = mid;
            }
        }
    }
    best.stats.analysis_secs = t0.elapsed().as_secs_f64();
    best
}

/// Finds the largest threshold scale whose e(L2) stays within `target_percent` (bisection on
/// log s); returns that compression.
pub fn compress_to_error<S: Compressible + Samples>(
    table: &Tabulated<S>,
    transformed: &Transformed<S>,
    base: &Settings,
    plan: Option<Arc<Plan>>,
    target_percent: f64,
) -> Compressed<S> {
    let t0 = Instant::now();
    let with_scale = |s: f64| compress_scaled(table, transformed, base, plan.clone(), s);
    let (mut lo, mut hi) = (1e-9f64.ln(), 10f64.ln());
    let mut best = with_scale(lo.exp());
    for _ in 0..30 {
        let mid = 0.5 * (lo + hi);
        let c = with_scale(mid.exp());
        if c.stats.e_l2_percent <= target_percent {
            if c.stats.kept <= best.stats.kept {
                best = c;
            }
            lo = mid;
        } else {
            hi = mid;
        }
    }
    best.stats.analysis_secs = t0.elapsed().as_secs_f64();
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::octa::Domain;
    use crate::wavelet::{Mode, Planner};

    fn lobe_table(level: usize) -> Tabulated<Vec<f64>> {
        let mesh = SphereMesh::shared(Domain::Hemisphere, level);
        let leaves = mesh
            .leaf_triangles()
            .iter()
            .map(|t| {
                let pts = stratified_points(t, 3);
                (0..16)
                    .map(|k| {
                        pts.iter()
                            .map(|d| 0.1 + (k as f64 / 16.0) * d.z.max(0.0).powi(20))
                            .sum::<f64>()
                            / pts.len() as f64
                    })
                    .collect()
            })
            .collect();
        Tabulated {
            kind: QuantityKind::Reflectance,
            meshes: vec![mesh],
            leaves,
        }
    }

    #[test]
    fn lossless_settings_reproduce_the_table() {
        let t = lobe_table(3);
        let plan = Planner::global()
            .plan("haar", Mode::Periodization, 16, 4)
            .unwrap();
        let q = transform(&t);
        let s = Settings {
            eps: vec![0.0, 0.0],
            adaptive: false,
            mode: ThresholdMode::Generic,
        };
        let c = compress_table(&t, &q, &s, Some(plan));
        assert!(c.stats.e_l2_percent < 1e-10, "{}", c.stats.e_l2_percent);
        let mut sc = c.scratch();
        let mut out = vec![0.0; 16];
        for (i, tri) in t.meshes[0].leaf_triangles().iter().enumerate().step_by(13) {
            c.eval_with_scratch(&[tri.centroid()], &mut out, &mut sc);
            for (a, b) in out.iter().zip(&t.leaves[i]) {
                assert!((a - b).abs() < 1e-12);
            }
            let mut some = [0.0; 2];
            c.eval_at_with_scratch(&[tri.centroid()], &[3, 15], &mut some, &mut sc);
            assert!(
                (some[0] - t.leaves[i][3]).abs() < 1e-12
                    && (some[1] - t.leaves[i][15]).abs() < 1e-12
            );
        }
    }

    #[test]
    fn ratio_target_is_met_within_one_percent() {
        let t = lobe_table(4);
        let plan = Planner::global()
            .plan("haar", Mode::Periodization, 16, 4)
            .unwrap();
        let q = transform(&t);
        let base = Settings {
            eps: vec![1.0, 1.0],
            adaptive: true,
            mode: ThresholdMode::Generic,
        };
        for r in [4.0, 16.0, 64.0] {
            let c = compress_to_ratio(&t, &q, &base, Some(plan.clone()), r);
            assert!(
                (c.stats.ratio - r).abs() <= 0.01 * r,
                "target {r}: got {}",
                c.stats.ratio
            );
        }
        let e = compress_to_error(&t, &q, &base, Some(plan), 1.0);
        assert!(e.stats.e_l2_percent <= 1.0);
    }
}

/// Per-triangle relative L2 error (over the values of each triangle) of a compressed quantity
/// against its table, over the inner directional space for the outer leaf containing `outer`
/// (or over the only space): `‖f̃_T − f_T‖ / ‖f_T‖`, 0 where both vanish. The GUI's error
/// heatmap.
#[must_use]
pub fn error_map<S: Compressible + Samples>(
    table: &Tabulated<S>,
    c: &Compressed<S>,
    outer: Option<DVec3>,
) -> Vec<f64> {
    let m = c.value_len();
    let recon = c.slice(outer);
    let (offset, n) = match (table.meshes.len(), outer) {
        (1, _) => (0, table.meshes[0].len()),
        (_, Some(w)) => {
            let leaf = table.meshes[0].locate(w).map_or(0, |t| t.index as usize);
            (leaf * table.meshes[1].len(), table.meshes[1].len())
        }
        (_, None) => (0, table.meshes[1].len()),
    };
    (0..n)
        .map(|i| {
            let orig = table.leaves[offset + i].samples();
            let r = &recon[i * m..(i + 1) * m];
            let num: f64 = orig.iter().zip(r).map(|(a, b)| (a - b).powi(2)).sum();
            let den: f64 = orig.iter().map(|a| a * a).sum();
            if num == 0.0 {
                0.0
            } else if den == 0.0 {
                f64::INFINITY
            } else {
                (num / den).sqrt()
            }
        })
        .collect()
}

#[cfg(test)]
mod error_map_tests {
    use super::*;
    use crate::wavelet::octa::Domain;
    use crate::wavelet::{Mode, Planner};

    #[test]
    fn error_map_is_zero_lossless_and_grows_with_compression() {
        let mesh = SphereMesh::shared(Domain::Hemisphere, 3);
        let leaves: Vec<Vec<f64>> = mesh
            .leaf_triangles()
            .iter()
            .map(|t| {
                let d = t.centroid();
                (0..8)
                    .map(|k| 0.2 + d.z.powi(10) * (1.0 + k as f64 * 0.1))
                    .collect()
            })
            .collect();
        let t = Tabulated {
            kind: QuantityKind::Reflectance,
            meshes: vec![mesh],
            leaves,
        };
        let plan = Planner::global()
            .plan("haar", Mode::Periodization, 8, 3)
            .unwrap();
        let q = transform(&t);
        let exact = compress_table(
            &t,
            &q,
            &Settings {
                eps: vec![0.0, 0.0],
                adaptive: false,
                mode: ThresholdMode::Generic,
            },
            Some(plan.clone()),
        );
        assert!(error_map(&t, &exact, None).iter().all(|e| *e < 1e-12));
        let lossy = compress_to_ratio(
            &t,
            &q,
            &Settings {
                eps: vec![1.0, 1.0],
                adaptive: true,
                mode: ThresholdMode::Generic,
            },
            Some(plan),
            16.0,
        );
        let map = error_map(&t, &lossy, None);
        assert_eq!(map.len(), t.meshes[0].len());
        assert!(map.iter().any(|e| *e > 1e-6));
        // The weighted mean square of the map is consistent with the global e(L2).
        let (num, den): (f64, f64) = t
            .leaves
            .iter()
            .zip(&map)
            .zip(t.meshes[0].leaf_areas())
            .fold((0.0, 0.0), |(n, d), ((leaf, e), a)| {
                let s2: f64 = leaf.iter().map(|v| v * v).sum();
                (n + e * e * s2 * a, d + s2 * a)
            });
        let global = 100.0 * (num / den).sqrt();
        assert!(
            (global - lossy.stats.e_l2_percent).abs() < 1e-6 * global.max(1.0),
            "{global} vs {}",
            lossy.stats.e_l2_percent
        );
    }
}

#[cfg(test)]
mod flat_tests {
    use super::*;
    use crate::wavelet::octa::Domain;
    use crate::wavelet::{Mode, Planner};
    use rand::{RngExt, SeedableRng};

    fn random_dir(rng: &mut rand_pcg::Pcg64) -> DVec3 {
        DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
    }

    /// A table of seeded random values (a smooth part plus noise, so that thresholds keep a
    /// mixture of dense and sparse nodes).
    fn random_table<S: Compressible>(
        kind: QuantityKind,
        meshes: Vec<Arc<SphereMesh>>,
        rng: &mut rand_pcg::Pcg64,
        value: impl Fn(&mut rand_pcg::Pcg64, f64) -> S,
    ) -> Tabulated<S> {
        let n: usize = meshes.iter().map(|m| m.len()).product();
        let leaves = (0..n)
            .map(|i| {
                let smooth = 1.0 + (i as f64 * 0.37).sin();
                value(rng, smooth)
            })
            .collect();
        Tabulated {
            kind,
            meshes,
            leaves,
        }
    }

    /// The nested form's evaluation (the reference): path weights, the generic
    /// [`Compressible::accumulate`], one synthesis, the clamp.
    fn eval_nested<Q: Compressible>(
        sparse: &Q::Sparse,
        c: &Compressed<impl Compressible>,
        dirs: &[DVec3; 2],
        acc: &mut [f64],
    ) -> Option<Vec<f64>> {
        let mut p = [[PathWeight {
            index: 0,
            weight: 0.0,
        }; 64]; 2];
        let mut paths: Vec<&[PathWeight]> = Vec::new();
        for ((m, d), p) in c.meshes.iter().zip(dirs).zip(&mut p) {
            let n = m.path_weights(*d, p)?;
            paths.push(&p[..n]);
        }
        acc.fill(0.0);
        Q::accumulate(sparse, c.scale, &paths, acc);
        let mut out = match &c.plan {
            Some(plan) => plan.synthesize(acc),
            None => vec![acc[0]],
        };
        out.iter_mut().for_each(|v| *v = v.max(0.0));
        Some(out)
    }

    /// The flat form sums exactly what the nested form sums: bitwise equal accumulators and
    /// evaluations at seeded random directions (inside and outside the domain), for one and
    /// two spaces, spectral and monochrome, lossless and lossy.
    fn check<S: Compressible + Samples>(t: &Tabulated<S>, plan: Option<Arc<Plan>>, seed: u64) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let q = transform(t);
        for eps in [0.0, 0.05, 0.3] {
            let settings = Settings {
                eps: vec![eps; t.meshes.len() + usize::from(plan.is_some())],
                adaptive: true,
                mode: ThresholdMode::Generic,
            };
            let c = compress_table(t, &q, &settings, plan.clone());
            let mut sc = c.scratch();
            let mut got = vec![f64::NAN; c.value_len()];
            let mut acc = vec![f64::NAN; sc.acc.len()];
            let (a, m) = (settings.adaptive, settings.mode);
            let one = match &q {
                Transformed::One(q) => compress_quantity(q, &settings.eps, a, m, plan.clone()),
                Transformed::Two(_) => None,
            };
            let two = match &q {
                Transformed::Two(q) => compress_quantity(q, &settings.eps, a, m, plan.clone()),
                Transformed::One(_) => None,
            };
            for _ in 0..500 {
                let dirs = [random_dir(&mut rng), random_dir(&mut rng)];
                let inside = c.accumulate(&dirs, &mut sc);
                let want = match (&one, &two) {
                    (Some(r), _) => eval_nested::<SphereCoeffs<S>>(r, &c, &dirs, &mut acc),
                    (_, Some(r)) => {
                        eval_nested::<SphereCoeffs<SphereCoeffs<S>>>(r, &c, &dirs, &mut acc)
                    }
                    _ => panic!("a kept coefficient at these thresholds"),
                };
                assert_eq!(inside, want.is_some());
                let Some(want) = want else { continue };
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&sc.acc), bits(&acc), "eps {eps}");
                c.eval_with_scratch(&dirs, &mut got, &mut sc);
                assert_eq!(bits(&got), bits(&want), "eps {eps}");
            }
        }
    }

    #[test]
    fn flat_form_matches_nested_form_bitwise() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(21);
        let plan = Planner::global()
            .plan("db2", Mode::Periodization, 12, 2)
            .unwrap();
        let spectral = |r: &mut rand_pcg::Pcg64, s: f64| -> Vec<f64> {
            (0..12)
                .map(|k| s * (1.0 + 0.1 * k as f64) + r.random_range(-0.3..0.3))
                .collect()
        };
        let mono = |r: &mut rand_pcg::Pcg64, s: f64| s + r.random_range(-0.3..0.3);
        let sphere = SphereMesh::shared(Domain::Sphere, 3);
        let hemi = SphereMesh::shared(Domain::Hemisphere, 2);
        let edf = random_table(QuantityKind::Edf, vec![sphere.clone()], &mut rng, spectral);
        check(&edf, Some(plan.clone()), 1);
        let brdf = random_table(
            QuantityKind::Brdf,
            vec![hemi.clone(), hemi.clone()],
            &mut rng,
            spectral,
        );
        check(&brdf, Some(plan), 2);
        let edf_mono = random_table(QuantityKind::Edf, vec![sphere.clone()], &mut rng, mono);
        check(&edf_mono, None, 3);
        let phase_mono = random_table(
            QuantityKind::Phase,
            vec![SphereMesh::shared(Domain::Sphere, 1), hemi],
            &mut rng,
            mono,
        );
        check(&phase_mono, None, 4);
    }
}
