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

use crate::wavelet::blocks::{BlockTree, Sums};
use crate::wavelet::compress::ErrorSums;
use crate::wavelet::dwt::Plan;
use crate::wavelet::index::{Indexable, ThresholdIndex};
use crate::wavelet::lifting::{PathScratch, SpaceBasis};
use crate::wavelet::nested::{
    Compressible, FlatTree, SparseSphere, ThresholdMode, VertexRows, compress_quantity,
    effective_eps,
};
use crate::wavelet::space::CoeffSpace;
use crate::wavelet::sphere::SphereCoeffs;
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

pub use crate::wavelet::octa::stratified_points;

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
        coeffs: outer.analyze_owned(rows),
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
    /// e(L2) in percent before the clamp at zero and the albedo scale, from the coefficients
    /// (the threshold index's figure; exact or an estimate as `e_l2_coeff_exact` says).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub e_l2_coeff_percent: Option<f64>,
    /// True when `e_l2_coeff_percent` is exact (orthonormal composite basis).
    #[serde(default)]
    pub e_l2_coeff_exact: bool,
    /// The quantisation step of the stored values (set by the asset writer and reader;
    /// None: f32).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quantisation_step: Option<f64>,
    /// For a table whose leaves are coordinates in a fixed basis (an RGB source, DESIGN §3.3):
    /// the ratio against the same table expanded to the grid's samples (leaf tuples × samples
    /// / kept). None where the leaves are the samples.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ratio_samples: Option<f64>,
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
    /// The basis of each directional space, outer first: Haar on the mesh's triangles, or
    /// a vertex basis one level finer whose reconstruction is averaged onto them
    /// ([`crate::wavelet::lifting::VertexSpace`]).
    pub bases: Vec<SpaceBasis>,
    /// Kept coefficients, flattened for evaluation (one [`crate::wavelet::nested::RankSets`]
    /// per directional space, outer first, then the innermost values).
    pub root: FlatTree,
    /// Global scale that keeps a BRDF's albedo within the input's (1 otherwise).
    pub scale: f64,
    /// The settings used.
    pub settings: Settings,
    /// Statistics.
    pub stats: Stats,
    /// The evaluation layout of `root` ([`BlockTree`]), built on the first evaluation.
    pub(crate) blocks: std::sync::OnceLock<BlockTree>,
    /// The evaluation layout of a one-space vertex quantity ([`VertexRows`]), built on the
    /// first evaluation.
    pub(crate) rows: std::sync::OnceLock<VertexRows>,
    /// The innermost value type (spectrum or scalar).
    pub(crate) value: std::marker::PhantomData<S>,
}

/// Scratch for evaluations (reused across calls; no allocation on the hot path).
#[derive(Clone, Debug)]
pub struct EvalScratch {
    paths: [Vec<PathWeight>; 2],
    vertex: [Option<PathScratch>; 2],
    /// The spectral coefficients in `acc[..len]`; the rest is room the block layout's byte
    /// indices address without bounds checks ([`crate::wavelet::blocks::NARROW`]).
    acc: Vec<f64>,
    len: usize,
    dwt: Vec<f64>,
}

/// Room for a Haar path (at most 3L + 1 ≤ 64 weights).
const HAAR_PATH: usize = 64;

/// Writes the path weights of `d` in space basis `b` on `mesh` into `out`; None outside the
/// domain.
fn space_path(
    mesh: &SphereMesh,
    b: &SpaceBasis,
    d: DVec3,
    out: &mut Vec<PathWeight>,
    vs: &mut Option<PathScratch>,
) -> Option<usize> {
    match b {
        SpaceBasis::Haar => mesh.path_weights(d, haar_path(out)),
        SpaceBasis::Vertex(v) => {
            let s = vs.get_or_insert_with(|| v.mesh.path_scratch());
            v.path_weights(d, out, s)
        }
    }
}

/// `out` sized for a Haar path (grown once, then reused).
fn haar_path(out: &mut Vec<PathWeight>) -> &mut [PathWeight] {
    out.resize(
        HAAR_PATH,
        PathWeight {
            index: 0,
            weight: 0.0,
        },
    );
    out
}

impl<S: Compressible> Compressed<S> {
    /// Number of values per evaluation (wavelengths, or 1).
    #[must_use]
    pub fn value_len(&self) -> usize {
        self.plan.as_ref().map_or(1, |p| p.samples())
    }

    /// Scratch for [`Compressed::eval_with_scratch`].
    #[must_use]
    pub fn scratch(&self) -> EvalScratch {
        let (c, s) = self
            .plan
            .as_ref()
            .map_or((1, 0), |p| (p.coeff_len(), p.scratch_len()));
        EvalScratch {
            paths: [Vec::new(), Vec::new()],
            vertex: [None, None],
            acc: vec![0.0; crate::wavelet::blocks::acc_len_for(c)],
            len: c,
            dwt: vec![0.0; s],
        }
    }

    /// Builds now what evaluation otherwise builds on first use: the block layout of Haar
    /// spaces ([`Compressed::blocks`]); a vertex basis reads the flat tree and needs none.
    pub fn prepare_evaluation(&self) {
        if self.bases.iter().all(|b| b.vertex().is_none()) {
            let _ = self.blocks();
        }
    }

    /// The evaluation layout (built on first use from [`Compressed::root`]).
    #[must_use]
    pub fn blocks(&self) -> &BlockTree {
        self.blocks
            .get_or_init(|| BlockTree::new(&self.root, &self.meshes, self.plan.as_deref()))
    }

    /// Sums the kept coefficients along the paths of `dirs` into the dense (spectral
    /// coefficient) accumulator through the block layout; None outside the domain, else what
    /// the layout left outside the accumulator ([`Sums`]).
    fn accumulate(&self, dirs: &[DVec3], s: &mut EvalScratch) -> Option<Sums<'_>> {
        if let (1, Some(v)) = (self.root.depth(), self.basis(0).vertex()) {
            let acc = &mut s.acc[..s.len];
            acc.fill(0.0);
            let rows = self.rows.get_or_init(|| VertexRows::new(v, &self.root));
            return rows
                .accumulate(v, &self.root, self.scale, dirs[0], acc)
                .then_some(Sums::IN_ACC);
        }
        if self.bases.iter().any(|b| b.vertex().is_some()) {
            // The block layout groups Haar paths; a vertex path is read from the flat tree.
            return self.accumulate_by(dirs, s, |paths, acc| {
                self.root.accumulate(self.scale, paths, acc);
                Sums::IN_ACC
            });
        }
        let blocks = self.blocks();
        if let Some(from) = blocks.fine_from() {
            // One space with coarse records: only the fine levels' weights and the cell.
            let p = haar_path(&mut s.paths[0]);
            let (n, cell) = self.meshes[0].fine_path_weights(dirs[0], from, p)?;
            return Some(blocks.accumulate_fine(self.scale, &p[..n], cell, &mut s.acc, s.len));
        }
        self.accumulate_by(dirs, s, |paths, acc| {
            blocks.accumulate(self.scale, paths, acc)
        })
    }

    /// The basis of directional space `k` (Haar for a quantity made before bases were
    /// recorded).
    fn basis(&self, k: usize) -> &SpaceBasis {
        self.bases.get(k).unwrap_or(&SpaceBasis::Haar)
    }

    /// As [`Compressed::accumulate`] through the flat tree itself (the reference of the
    /// block layout's tests).
    #[cfg(test)]
    fn accumulate_flat(&self, dirs: &[DVec3], s: &mut EvalScratch) -> bool {
        self.accumulate_by(dirs, s, |paths, acc| {
            self.root.accumulate(self.scale, paths, acc);
            Sums::IN_ACC
        })
        .is_some()
    }

    /// The path weights of `dirs` (one slice per space) handed to `sum` with the cleared
    /// accumulator; None outside the domain.
    fn accumulate_by<'a>(
        &self,
        dirs: &[DVec3],
        s: &mut EvalScratch,
        sum: impl FnOnce(&[&[PathWeight]], &mut [f64]) -> Sums<'a>,
    ) -> Option<Sums<'a>> {
        // Only the coefficients are ever written: the room above them stays zero.
        s.acc[..s.len].fill(0.0);
        let [p0, p1] = &mut s.paths;
        let [v0, v1] = &mut s.vertex;
        let n0 = space_path(&self.meshes[0], self.basis(0), dirs[0], p0, v0)?;
        if self.root.depth() == 1 {
            Some(sum(&[&p0[..n0]], &mut s.acc))
        } else {
            let n1 = space_path(&self.meshes[1], self.basis(1), dirs[1], p1, v1)?;
            Some(sum(&[&p0[..n0], &p1[..n1]], &mut s.acc))
        }
    }

    /// The value at `dirs` (one direction per space, outer first) into `out`
    /// ([`Compressed::value_len`] values), clamped at zero: O(L) per directional space plus one
    /// 1D synthesis. Zero outside the domain. Allocates nothing.
    pub fn eval_with_scratch(&self, dirs: &[DVec3], out: &mut [f64], s: &mut EvalScratch) {
        let Some(sums) = self.accumulate(dirs, s) else {
            out.fill(0.0);
            return;
        };
        let scale = self.scale;
        match (&self.plan, sums.samples) {
            // No fine entry met: the record is the value (most evaluations of an EDF).
            (Some(_), Some(record)) if !sums.coefficients => {
                for (o, r) in out.iter_mut().zip(record) {
                    *o = (scale * f64::from(*r)).max(0.0);
                }
                return;
            }
            (Some(plan), record) => {
                if sums.coefficients {
                    plan.synthesize_with_scratch(&s.acc[..s.len], out, &mut s.dwt);
                } else {
                    out.fill(0.0);
                }
                if let Some(record) = record {
                    for (o, r) in out.iter_mut().zip(record) {
                        *o += scale * f64::from(*r);
                    }
                }
            }
            (None, _) => out[0] = if sums.coefficients { s.acc[0] } else { 0.0 },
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
        let Some(sums) = self.accumulate(dirs, s) else {
            out.fill(0.0);
            return;
        };
        match &self.plan {
            Some(plan) => {
                // Sample k of the synthesis is row k of the transposed atoms dotted with the
                // accumulated coefficients: no full synthesis.
                let rows = plan.atoms_by_sample();
                let m = s.len;
                for (o, &k) in out.iter_mut().zip(samples) {
                    let row = &rows[k * m..(k + 1) * m];
                    let mut v: f64 = if sums.coefficients {
                        row.iter().zip(&s.acc).map(|(a, c)| a * c).sum()
                    } else {
                        0.0
                    };
                    if let Some(record) = sums.samples {
                        v += self.scale * f64::from(record[k]);
                    }
                    *o = v.max(0.0);
                }
            }
            None => {
                let v = if sums.coefficients { s.acc[0] } else { 0.0 };
                out.iter_mut().for_each(|o| *o = v.max(0.0));
            }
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
        let mut sc = SliceScratch::default();
        let mut out = vec![0.0; self.meshes.last().map_or(0, |m| m.len()) * self.value_len()];
        self.slice_into(outer, scale, &mut sc, &mut out);
        out
    }

    /// Fills `out` (`n_inner × value_len`, leaf-major) with every finest-level value of the
    /// inner space for the outer direction `outer` (ignored with one space), times `scale`,
    /// clamped at zero: the kept coefficients of the inner space summed into one flat buffer,
    /// one flat spherical synthesis, one 1D synthesis per leaf. Allocates only to grow `sc`.
    fn slice_into(&self, outer: Option<DVec3>, scale: f64, sc: &mut SliceScratch, out: &mut [f64]) {
        let m = self.value_len();
        let clen = self.slice_rows(outer, scale, sc);
        match &self.plan {
            Some(plan) => {
                sc.dwt.resize(plan.scratch_len(), 0.0);
                for (o, c) in out.chunks_exact_mut(m).zip(sc.rows.chunks_exact(clen)) {
                    plan.synthesize_with_scratch(c, o, &mut sc.dwt);
                }
            }
            None => out.copy_from_slice(&sc.rows),
        }
        out.iter_mut().for_each(|v| *v = v.max(0.0));
    }

    /// The two linear summaries of the inner slice at the outer direction `outer` that a
    /// sampling lobe needs, without synthesising each inner leaf's spectrum (DESIGN §4): into
    /// `lum` (one per inner leaf) Σ_k c_k · `atom_luminance`[k] over the leaf's spectral
    /// coefficients c (its luminance when `atom_luminance` holds the luminance of each
    /// coefficient's atom), and into `weighted` (coefficients) Σ_leaf `weight`[leaf] · c_leaf,
    /// whose one synthesis is the weighted sum of the leaves' spectra. Times the validity
    /// scale; not clamped (a leaf's clamp at zero is not linear). Allocates its own scratch,
    /// as [`Compressed::slice`] does.
    ///
    /// # Panics
    /// If the lengths do not match: `atom_luminance` and `weighted` one per spectral
    /// coefficient, `lum` and `weight` one per inner leaf.
    pub fn lobe_summaries(
        &self,
        outer: DVec3,
        atom_luminance: &[f64],
        weight: &[f64],
        lum: &mut [f64],
        weighted: &mut [f64],
    ) {
        let mut sc = SliceScratch::default();
        let clen = self.slice_rows(Some(outer), self.scale, &mut sc);
        assert_eq!(atom_luminance.len(), clen, "one luminance per coefficient");
        assert_eq!(weighted.len(), clen, "one weighted sum per coefficient");
        assert_eq!(lum.len(), sc.rows.len() / clen, "one luminance per leaf");
        assert_eq!(weight.len(), lum.len(), "one weight per leaf");
        weighted.fill(0.0);
        for ((row, l), w) in sc.rows.chunks_exact(clen).zip(lum.iter_mut()).zip(weight) {
            *l = row.iter().zip(atom_luminance).map(|(c, a)| c * a).sum();
            for (o, c) in weighted.iter_mut().zip(row) {
                *o += w * c;
            }
        }
    }

    /// The spectral coefficients of every finest-level leaf of the inner space for the outer
    /// direction `outer`, times `scale`, into `sc.rows` (leaf-major); returns the coefficients
    /// per leaf (1 without a spectral plan, the values themselves).
    fn slice_rows(&self, outer: Option<DVec3>, scale: f64, sc: &mut SliceScratch) -> usize {
        let clen = self.plan.as_ref().map_or(1, |p| p.coeff_len());
        let root = &self.root;
        let mesh = self.meshes.last().expect("a directional space");
        let inner = self.basis(self.meshes.len() - 1);
        // Coefficients of the inner space: triangles (Haar) or vertices.
        let n = inner.vertex().map_or(mesh.len(), |v| v.len());
        sc.dense.clear();
        sc.dense.resize(n * clen, 0.0);
        if root.depth() == 1 {
            for (i, leaf) in root.space(0).iter(0) {
                let i = i as usize;
                root.add_leaf(leaf, scale, &mut sc.dense[i * clen..(i + 1) * clen]);
            }
        } else {
            let count = outer
                .and_then(|w| {
                    space_path(
                        &self.meshes[0],
                        self.basis(0),
                        w,
                        &mut sc.paths,
                        &mut sc.vertex,
                    )
                })
                .unwrap_or(0);
            for pw in &sc.paths[..count] {
                if let Some(o) = root.space(0).find(0, pw.index) {
                    for (i, leaf) in root.space(1).iter(o) {
                        let i = i as usize;
                        root.add_leaf(
                            leaf,
                            scale * pw.weight,
                            &mut sc.dense[i * clen..(i + 1) * clen],
                        );
                    }
                }
            }
        }
        let nt = mesh.len();
        sc.rows.resize(nt * clen, 0.0);
        match inner {
            SpaceBasis::Haar => {
                sc.tmp.resize(nt * clen, 0.0);
                mesh.synthesize_rows(&sc.dense, clen, &mut sc.rows, &mut sc.tmp);
            }
            SpaceBasis::Vertex(v) => {
                v.mesh.synthesize_rows(v.basis, &mut sc.dense, clen);
                v.triangle_rows(&sc.dense, clen, &mut sc.rows);
            }
        }
        clen
    }
}

/// Reusable buffers of [`Compressed::slice_into`].
#[derive(Clone, Debug, Default)]
struct SliceScratch {
    paths: Vec<PathWeight>,
    vertex: Option<PathScratch>,
    dense: Vec<f64>,
    rows: Vec<f64>,
    tmp: Vec<f64>,
    dwt: Vec<f64>,
}

/// [`leaf_samples`] into a caller's buffer, for loops over many leaves: a fixed basis's
/// spectrum is written to `buf` (reused), anything else is the leaf itself.
pub fn leaf_samples_into<'a>(
    leaf: &'a [f64],
    plan: Option<&Plan>,
    buf: &'a mut Vec<f64>,
) -> &'a [f64] {
    match plan {
        Some(p) if p.is_fixed() => {
            buf.resize(p.samples(), 0.0);
            p.samples_of(leaf, buf);
            buf
        }
        _ => leaf,
    }
}

/// The samples a table leaf stands for under `plan`: the leaf itself, or a fixed basis's
/// coordinates (an RGB measurement's) expanded to their spectrum ([`Plan::samples_of`]).
#[must_use]
pub fn leaf_samples<'a>(leaf: &'a [f64], plan: Option<&Plan>) -> std::borrow::Cow<'a, [f64]> {
    match plan {
        Some(p) if p.is_fixed() => {
            let mut out = vec![0.0; p.samples()];
            p.samples_of(leaf, &mut out);
            std::borrow::Cow::Owned(out)
        }
        _ => std::borrow::Cow::Borrowed(leaf),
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
    let mut c = unfinished(table, root, kept, bytes, settings, plan);
    finish(table, &mut c, None);
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
}

/// A compressed quantity from its evaluation form, with the counts filled in and the exact
/// statistics still to be computed by [`finish`].
pub(crate) fn unfinished<S: Compressible + Samples>(
    table: &Tabulated<S>,
    root: FlatTree,
    kept: usize,
    bytes: usize,
    settings: &Settings,
    plan: Option<Arc<Plan>>,
) -> Compressed<S> {
    let values = table.leaves.first().map_or(1, |v| v.samples().len());
    let initial = table.leaves.len() * values;
    let ratio = initial as f64 / kept.max(1) as f64;
    let ratio_samples = plan
        .as_ref()
        .filter(|p| p.is_fixed())
        .map(|p| (table.leaves.len() * p.samples()) as f64 / kept.max(1) as f64);
    Compressed {
        kind: table.kind,
        bases: vec![SpaceBasis::Haar; table.meshes.len()],
        meshes: table.meshes.clone(),
        plan,
        root,
        scale: 1.0,
        settings: settings.clone(),
        stats: Stats {
            initial,
            kept,
            bytes,
            ratio,
            rate_percent: 100.0 * (1.0 - 1.0 / ratio),
            ratio_samples,
            ..Stats::default()
        },
        blocks: std::sync::OnceLock::new(),
        rows: std::sync::OnceLock::new(),
        value: std::marker::PhantomData,
    }
}

/// The exact pass over the final result, done once: every leaf is reconstructed (with the
/// clamp at zero), a BRDF's albedo scale is set (module doc), and e(L1) and e(L2) against the
/// table are computed. Parallel over the outer leaves, one inner slice at a time (nothing of
/// the table's size is allocated); a second pass recomputes the errors only when the albedo
/// scale is below 1.
pub(crate) fn finish<S: Compressible + Samples>(
    table: &Tabulated<S>,
    c: &mut Compressed<S>,
    table_albedo: Option<f64>,
) {
    let (a_out, mut sums) = exact_pass(table, c, 1.0);
    c.scale = 1.0;
    if table.kind == QuantityKind::Brdf {
        let a_in = table_albedo.unwrap_or_else(|| max_table_albedo(table, c.plan.as_deref()));
        if a_out > a_in && a_out > 0.0 {
            c.scale = a_in / a_out;
            sums = exact_pass(table, c, c.scale).1;
        }
    }
    let e = sums.finish();
    c.stats.e_l1_percent = e.e_l1_percent;
    c.stats.e_l2_percent = e.e_l2_percent;
}

/// e(L1) and e(L2) of a compressed quantity as it evaluates (with its own scale and the clamp)
/// against the table it was made from: what a decoded asset's quantised values give.
///
/// # Panics
/// If `c` does not have the table's meshes and value count.
#[must_use]
pub fn errors_against_table<S: Compressible + Samples>(
    table: &Tabulated<S>,
    c: &Compressed<S>,
) -> crate::wavelet::compress::RelativeErrors {
    exact_pass(table, c, c.scale).1.finish()
}

/// One exact pass: every leaf reconstructed without the scale (clamped), its largest
/// directional albedo (BRDFs; 0 otherwise) and the error sums of `scale` times the
/// reconstruction against the table. Parallel over the outer leaves, one inner slice at a time.
fn exact_pass<S: Compressible + Samples>(
    table: &Tabulated<S>,
    c: &Compressed<S>,
    scale: f64,
) -> (f64, ErrorSums) {
    let m = c.value_len();
    let n_inner = table.meshes.last().map_or(0, |mesh| mesh.len());
    let outer_dirs: Vec<Option<DVec3>> = if table.meshes.len() == 1 {
        vec![None]
    } else {
        table.meshes[0]
            .leaf_triangles()
            .iter()
            .map(|t| Some(t.centroid()))
            .collect()
    };
    let brdf = table.kind == QuantityKind::Brdf;
    outer_dirs
        .par_iter()
        .enumerate()
        .map_init(
            || (SliceScratch::default(), vec![0.0; n_inner * m], Vec::new()),
            |(sc, vals, buf), (i, dir)| {
                c.slice_into(*dir, 1.0, sc, vals);
                let mut albedo = 0.0f64;
                if brdf {
                    let psa = &table.meshes[1].projected;
                    for k in 0..m {
                        let a: f64 = (0..n_inner).map(|o| vals[o * m + k] * psa[o]).sum();
                        albedo = albedo.max(a);
                    }
                }
                let mut sums = ErrorSums::default();
                for o in 0..n_inner {
                    let leaf = i * n_inner + o;
                    let w = table.weight(leaf);
                    let want =
                        leaf_samples_into(table.leaves[leaf].samples(), c.plan.as_deref(), buf);
                    for (k, &v) in want.iter().enumerate() {
                        sums.add(v, scale * vals[o * m + k], w);
                    }
                }
                (albedo, sums)
            },
        )
        // Collected and summed in order: a float reduction in rayon's split order would give
        // the same compression errors that differ in the last bit from run to run.
        .collect::<Vec<_>>()
        .into_iter()
        .fold((0.0, ErrorSums::default()), |(a, mut s), (b, t)| {
            s.merge(&t);
            (a.max(b), s)
        })
}

/// The threshold index of a transformed table for `settings`' adaptivity and mode (see
/// [`ThresholdIndex`]): built once, it serves every later threshold, ratio or error target.
#[must_use]
pub fn index_for<S: Compressible + Indexable>(
    transformed: &Transformed<S>,
    settings: &Settings,
    plan: Option<Arc<Plan>>,
) -> ThresholdIndex {
    match transformed {
        Transformed::One(q) => ThresholdIndex::for_mode(q, settings.adaptive, settings.mode, plan),
        Transformed::Two(q) => ThresholdIndex::for_mode(q, settings.adaptive, settings.mode, plan),
    }
}

/// The threshold index of a two-space spectral table (a BRDF) built straight from the table,
/// for `settings`' adaptivity and mode: each outer coefficient's inner function is formed
/// from the table rows under its support ([`SphereMesh::analysis_weights`]) and transformed
/// when the index asks for it, so the whole transform never exists beside the table (a
/// level-4×4 80-λ table and its transform are 0.68 GB each). The same index as
/// [`index_for`] of [`transform`]`(table)`, to rounding.
///
/// # Panics
/// If the table does not have two directional spaces.
#[must_use]
pub fn index_from_table(
    table: &Tabulated<Vec<f64>>,
    settings: &Settings,
    plan: Option<Arc<Plan>>,
) -> ThresholdIndex {
    assert_eq!(table.meshes.len(), 2, "two directional spaces");
    let (outer, inner) = (&table.meshes[0], &table.meshes[1]);
    let functionals = outer.analysis_weights();
    let (n_in, m) = (inner.len(), table.leaves.first().map_or(0, Vec::len));
    // The inner function of outer coefficient j, rows of the inner leaves.
    let rows = |j: usize| -> Vec<Vec<f64>> {
        let mut rows = vec![vec![0.0; m]; n_in];
        for &(i, w) in &functionals[j] {
            let base = i as usize * n_in;
            for (o, r) in rows.iter_mut().enumerate() {
                for (x, v) in r.iter_mut().zip(&table.leaves[base + o]) {
                    *x += w * v;
                }
            }
        }
        rows
    };
    let areas = inner.leaf_areas();
    // The inner transform is orthonormal in the solid-angle weighted inner product.
    let norm = |j: usize| -> f64 {
        rows(j)
            .iter()
            .zip(areas)
            .map(|(r, a)| a * r.iter().map(|v| v * v).sum::<f64>())
            .sum::<f64>()
            .sqrt()
    };
    let coeff = |j: usize| -> std::borrow::Cow<'_, SphereCoeffs<Vec<f64>>> {
        std::borrow::Cow::Owned(SphereCoeffs {
            coeffs: inner.analyze_owned(rows(j)),
            mesh: inner.clone(),
        })
    };
    let (lo, hi) = table.leaves.par_iter().map(|l| l.extrema()).reduce(
        || (f64::INFINITY, f64::NEG_INFINITY),
        |a, b| (a.0.min(b.0), a.1.max(b.1)),
    );
    let adaptive = settings.adaptive && settings.mode == ThresholdMode::Generic;
    ThresholdIndex::build_from(
        vec![outer.len(), n_in],
        hi - lo,
        norm,
        coeff,
        adaptive,
        plan,
    )
}

/// A quick re-threshold: the compression at `settings`' thresholds from a kept index (built
/// by [`index_for`] with the same adaptivity and mode), with kept, ratio, bytes and e(L2)
/// before the clamp ([`Stats::e_l2_coeff_percent`]) but without the exact pass: no albedo
/// scale yet and no e(L1) / exact e(L2) (left at zero; [`finish_exact`] fills them in).
///
/// # Panics
/// If `settings.eps` does not have one threshold per space.
#[must_use]
pub fn rethreshold<S: Compressible + Samples>(
    table: &Tabulated<S>,
    index: &ThresholdIndex,
    settings: &Settings,
    plan: Option<Arc<Plan>>,
) -> Compressed<S> {
    let t0 = Instant::now();
    let eps = effective_eps(&settings.eps, settings.mode);
    let sel = index.select(&eps);
    let mut c = unfinished(table, sel.root, sel.kept, sel.bytes, settings, plan);
    c.stats.e_l2_coeff_percent = Some(sel.e_l2_percent);
    c.stats.e_l2_coeff_exact = sel.exact;
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
}

/// The exact pass of a [`rethreshold`] result: the albedo scale and e(L1), e(L2) against the
/// table, after the clamp at zero.
pub fn finish_exact<S: Compressible + Samples>(table: &Tabulated<S>, c: &mut Compressed<S>) {
    finish_exact_with(table, c, None);
}

/// [`finish_exact`] given the table's [`max_table_albedo`] (a caller that finishes many
/// compressions of one BRDF table computes it once); None computes it.
pub fn finish_exact_with<S: Compressible + Samples>(
    table: &Tabulated<S>,
    c: &mut Compressed<S>,
    table_albedo: Option<f64>,
) {
    let t0 = Instant::now();
    c.scale = 1.0;
    finish(table, c, table_albedo);
    c.stats.analysis_secs += t0.elapsed().as_secs_f64();
}

/// The largest directional albedo of a BRDF table ([`max_albedo`] of its leaves' samples,
/// an RGB table's expanded by `plan`): the bound the albedo scale keeps a compression within.
#[must_use]
pub fn max_table_albedo<S: Compressible + Samples>(
    table: &Tabulated<S>,
    plan: Option<&Plan>,
) -> f64 {
    max_albedo(table, |i| {
        leaf_samples(table.leaves[i].samples(), plan).into_owned()
    })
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
        _ => {
            let per = c.meshes[1].len() * c.value_len();
            let mut out = vec![0.0; c.meshes[0].len() * per];
            let tris = c.meshes[0].leaf_triangles();
            out.par_chunks_mut(per)
                .zip(&tris)
                .for_each_init(SliceScratch::default, |sc, (o, t)| {
                    c.slice_into(Some(t.centroid()), 1.0, sc, o)
                });
            out
        }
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

/// Finds the scale s of `base.eps` whose compression meets `target_ratio` (initial / kept)
/// within 1 % when the coefficient counts allow it, from the threshold index (a bisection on
/// the kept count, which the index gives without reconstructing anything), then runs the
/// exact pass once.
pub fn compress_to_ratio<S: Compressible + Samples + Indexable>(
    table: &Tabulated<S>,
    transformed: &Transformed<S>,
    base: &Settings,
    plan: Option<Arc<Plan>>,
    target_ratio: f64,
) -> Compressed<S> {
    let t0 = Instant::now();
    let index = index_for(transformed, base, plan.clone());
    let mut c = ratio_from_index(table, &index, base, plan, target_ratio);
    finish_exact(table, &mut c);
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
}

/// [`rethreshold`] at every threshold of `base` multiplied by `scale`.
fn rethreshold_scaled<S: Compressible + Samples>(
    table: &Tabulated<S>,
    index: &ThresholdIndex,
    base: &Settings,
    plan: Option<Arc<Plan>>,
    scale: f64,
) -> Compressed<S> {
    let mut st = base.clone();
    st.eps = base.eps.iter().map(|e| e * scale).collect();
    rethreshold(table, index, &st, plan)
}

/// The [`rethreshold`] result nearest to `target_ratio` along `base.eps` scaled (no exact
/// pass).
#[must_use]
pub fn ratio_from_index<S: Compressible + Samples>(
    table: &Tabulated<S>,
    index: &ThresholdIndex,
    base: &Settings,
    plan: Option<Arc<Plan>>,
    target_ratio: f64,
) -> Compressed<S> {
    let values = table.leaves.first().map_or(1, |v| v.samples().len());
    let initial = table.leaves.len() * values;
    let target = ((initial as f64 / target_ratio).round() as usize).max(1);
    let eff = effective_eps(&base.eps, base.mode);
    let scale = if index.scalars() <= target {
        // Every non-zero coefficient is needed for the target: the lossless compression is
        // the closest reachable ratio (higher than the target).
        0.0
    } else {
        index.scale_for_count(&eff, target)
    };
    rethreshold_scaled(table, index, base, plan, scale)
}

/// The [`rethreshold`] result with the largest scale of `base.eps` whose e(L2) before the
/// clamp is within `target_percent` (exact for an orthonormal composite basis, an estimate
/// otherwise; no exact pass).
#[must_use]
pub fn error_from_index<S: Compressible + Samples>(
    table: &Tabulated<S>,
    index: &ThresholdIndex,
    base: &Settings,
    plan: Option<Arc<Plan>>,
    target_percent: f64,
) -> Compressed<S> {
    let eff = effective_eps(&base.eps, base.mode);
    let scale = index.scale_for_error(&eff, target_percent);
    rethreshold_scaled(table, index, base, plan, scale)
}

/// Finds the largest threshold scale whose e(L2) stays within `target_percent`: the search
/// runs on the threshold index (module [`crate::wavelet::index`]); the exact pass follows
/// once. Where the exact e(L2) after the clamp and the albedo scale still exceeds the target
/// (the estimate of a non-orthonormal basis, or the scale), the scale shrinks by steps of
/// 0.7, each checked exactly, at most 8 times.
pub fn compress_to_error<S: Compressible + Samples + Indexable>(
    table: &Tabulated<S>,
    transformed: &Transformed<S>,
    base: &Settings,
    plan: Option<Arc<Plan>>,
    target_percent: f64,
) -> Compressed<S> {
    let t0 = Instant::now();
    let index = index_for(transformed, base, plan.clone());
    let mut c = error_target_exact(table, &index, base, plan, target_percent);
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
}

/// The error target from a kept index, with the exact pass and the refinement of
/// [`compress_to_error`].
#[must_use]
pub fn error_target_exact<S: Compressible + Samples>(
    table: &Tabulated<S>,
    index: &ThresholdIndex,
    base: &Settings,
    plan: Option<Arc<Plan>>,
    target_percent: f64,
) -> Compressed<S> {
    let t0 = Instant::now();
    let mut c = error_from_index(table, index, base, plan.clone(), target_percent);
    finish_exact(table, &mut c);
    for _ in 0..8 {
        if c.stats.e_l2_percent <= target_percent {
            break;
        }
        let settings = c.settings.clone();
        c = rethreshold_scaled(table, index, &settings, plan.clone(), 0.7);
        finish_exact(table, &mut c);
    }
    c.stats.analysis_secs = t0.elapsed().as_secs_f64();
    c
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
        // The tree stores f32 values: lossless to their rounding (~1e-7 relative).
        assert!(c.stats.e_l2_percent < 1e-4, "{}", c.stats.e_l2_percent);
        // Evaluation reads the f32 values of the block layout: exact to f32 rounding.
        let mut sc = c.scratch();
        let mut out = vec![0.0; 16];
        for (i, tri) in t.meshes[0].leaf_triangles().iter().enumerate().step_by(13) {
            c.eval_with_scratch(&[tri.centroid()], &mut out, &mut sc);
            for (a, b) in out.iter().zip(&t.leaves[i]) {
                assert!((a - b).abs() < 1e-6, "{a} vs {b}");
            }
            let mut some = [0.0; 2];
            c.eval_at_with_scratch(&[tri.centroid()], &[3, 15], &mut some, &mut sc);
            assert!(
                (some[0] - t.leaves[i][3]).abs() < 1e-6 && (some[1] - t.leaves[i][15]).abs() < 1e-6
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
            let orig = leaf_samples(table.leaves[offset + i].samples(), c.plan.as_deref());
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
mod index_from_table_tests {
    use super::*;
    use crate::wavelet::octa::Domain;
    use crate::wavelet::{Mode, Planner};

    /// The index built from the table one outer coefficient at a time selects what the index
    /// of the whole transform selects, for adaptive and non-adaptive thresholds.
    #[test]
    fn the_streamed_index_is_the_index_of_the_transform() {
        let (mo, mi) = (
            SphereMesh::shared(Domain::Hemisphere, 2),
            SphereMesh::shared(Domain::Hemisphere, 3),
        );
        let leaves: Vec<Vec<f64>> = (0..mo.len() * mi.len())
            .map(|t| {
                (0..16)
                    .map(|k| 1.0 + (((t * 31 + k * 7) % 23) as f64 * 0.13).sin() * (k as f64 * 0.1))
                    .collect()
            })
            .collect();
        let t = Tabulated {
            kind: QuantityKind::Brdf,
            meshes: vec![mo, mi],
            leaves,
        };
        let plan = Planner::global()
            .plan("db2", Mode::Periodization, 16, 2)
            .unwrap();
        let tr = transform(&t);
        for adaptive in [false, true] {
            let settings = Settings {
                eps: vec![0.01, 0.02, 0.05],
                adaptive,
                mode: ThresholdMode::Generic,
            };
            let a = index_for(&tr, &settings, Some(plan.clone()));
            let b = index_from_table(&t, &settings, Some(plan.clone()));
            assert_eq!(a.scalars(), b.scalars());
            for s in [0.1, 1.0, 10.0] {
                let eps: Vec<f64> = settings.eps.iter().map(|e| e * s).collect();
                let (x, y) = (a.select(&eps), b.select(&eps));
                assert_eq!(
                    (x.kept, x.bytes),
                    (y.kept, y.bytes),
                    "adaptive {adaptive}, ×{s}"
                );
                assert!((x.e_l2_percent - y.e_l2_percent).abs() < 1e-9 * (1.0 + x.e_l2_percent));
            }
        }
    }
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
        // Lossless up to the f32 rounding of the stored values.
        assert!(error_map(&t, &exact, None).iter().all(|e| *e < 1e-6));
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
            let mut acc = vec![f64::NAN; sc.len];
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
                let inside = c.accumulate_flat(&dirs, &mut sc);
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
                assert_eq!(bits(&sc.acc[..sc.len]), bits(&acc), "eps {eps}");
                // The evaluation goes through the block layout (f32 values): equal to f32
                // rounding.
                c.eval_with_scratch(&dirs, &mut got, &mut sc);
                // The test values are of order 1.
                let top = want.iter().fold(1.0f64, |m, v| m.max(v.abs()));
                for (g, w) in got.iter().zip(&want) {
                    assert!((g - w).abs() <= 1e-6 * top, "eps {eps}: {g} vs {w}");
                }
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
