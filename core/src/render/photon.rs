//! Spectral photon mapping with wavelet-compressed photon spectra (DESIGN §5).
//!
//! A [`PhotonBatch`] collects photons as the tracer stores them: a position, the direction the
//! photon came from (`wi`, pointing away from the surface) and its spectral power on the render
//! grid (W/nm per sample, already divided by every pdf on its path). [`PhotonMap::build`] puts
//! the positions in a kiddo kd-tree and stores every spectrum either
//! - **densely** (compression 0 %): the `n` samples as `f32`, the uncompressed reference; or
//! - **sparsely** in the wavelet space: the spectrum is analysed with a 1D [`Plan`] and only
//!   the `K = round(n · (1 − τ/100))` coefficients of largest contribution `|c_i|·‖atom_i‖`
//!   are kept (the same ranking as [`crate::wavelet::compress`]), as `u8`/`u16` indices and
//!   `f32` values in one arena of exactly `K` slots per photon (no per-photon `Vec`, no
//!   offsets).
//!
//! The radiance estimate ([`PhotonMap::gather_with_scratch`]) finds the k nearest photons,
//! keeps those arriving from the front of the receiver (`wi · n > 0`), and, because the
//! transform is linear, sums their sparse coefficients into one dense coefficient accumulator
//! and synthesises **once**. The kernel is the constant disk kernel: the estimate is the
//! irradiance `E(λ) = Σ_p Φ_p(λ) / (π r²)`, `r` the distance to the k-th nearest photon; a
//! Lambertian receiver of reflectance ρ reflects `L(λ) = ρ(λ)/π · E(λ)`.
//!
//! Default spectral plan: `sym4` in periodization mode, 4 levels. Periodization with an
//! orthogonal basis is orthonormal for even lengths; for odd lengths (the 81-sample render
//! grid 380–780 nm) the plan first pads the signal by repeating its last sample, so it has a
//! few more coefficients than samples (86 for 81 at 4 levels), the sums stay exact (the
//! transform is linear) and the L2 error of a reconstruction is at most the norm of the
//! dropped coefficients (Parseval on the padded signal, then truncation).

use std::num::NonZero;
use std::sync::Arc;
use std::time::Instant;

use glam::{DVec3, Vec2, Vec3};
use kiddo::SquaredEuclidean;
use kiddo::immutable::float::kdtree::ImmutableKdTree;
use rayon::prelude::*;

use crate::wavelet::{Mode, Plan, PlanError, Planner};

mod trace;
pub use trace::{
    DirectLighting, PhotonImage, PhotonOptions, PhotonRow, gather_points, ratio_report,
    render_photons, render_with_map, time_gathers, trace_photons,
};

/// The kd-tree: `f32` positions, `u32` photon indices, buckets of 32.
type Tree = ImmutableKdTree<f32, u32, 3, 32>;

/// The bucket size of [`Tree`] (for memory accounting).
const BUCKET: usize = 32;

/// The default number of photons a radiance estimate gathers.
pub const DEFAULT_K: usize = 500;

/// Why a photon map cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PhotonError {
    /// The compression rate is outside [0, 100).
    #[error("photon-ratio {0}: expected a compression rate in percent, 0 ≤ τ < 100")]
    BadRatio(f64),
    /// The spectral plan cannot be made.
    #[error("photon spectra plan: {0}")]
    Plan(#[from] PlanError),
    /// A spectrum has the wrong number of samples.
    #[error("photon spectrum has {got} samples, the map's grid has {expected}")]
    Length {
        /// Samples given.
        got: usize,
        /// Samples expected.
        expected: usize,
    },
    /// A photon has a non-finite position, direction or power.
    #[error("photon {index}: non-finite {field}")]
    NonFinite {
        /// The photon's index in the batch.
        index: usize,
        /// `position`, `wi` or `power`.
        field: &'static str,
    },
    /// More photons than the `u32` indices of the tree can name.
    #[error("{0} photons: at most 2^32 − 1 fit in one map")]
    TooMany(usize),
}

/// Photons as the tracer stores them, before the map is built.
#[derive(Clone, Debug, Default)]
pub struct PhotonBatch {
    n_samples: usize,
    positions: Vec<Vec3>,
    wi: Vec<Vec3>,
    power: Vec<f64>,
}

impl PhotonBatch {
    /// An empty batch for spectra of `n_samples` samples.
    #[must_use]
    pub fn new(n_samples: usize) -> PhotonBatch {
        PhotonBatch {
            n_samples,
            ..PhotonBatch::default()
        }
    }

    /// Samples per spectrum.
    #[must_use]
    pub fn n_samples(&self) -> usize {
        self.n_samples
    }

    /// Number of photons.
    #[must_use]
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// True when no photon is stored.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }

    /// Stores a photon at `position` (world space, metres) that arrived from direction
    /// `wi_world` (unit, pointing away from the surface) with spectral power `power` (W/nm per
    /// grid sample).
    ///
    /// # Errors
    /// [`PhotonError::Length`] when `power` does not have [`PhotonBatch::n_samples`] values;
    /// [`PhotonError::NonFinite`] for a non-finite value.
    pub fn push(
        &mut self,
        position: DVec3,
        wi_world: DVec3,
        power: &[f64],
    ) -> Result<(), PhotonError> {
        let index = self.len();
        if power.len() != self.n_samples {
            return Err(PhotonError::Length {
                got: power.len(),
                expected: self.n_samples,
            });
        }
        let nonfinite = |field| PhotonError::NonFinite { index, field };
        if !position.is_finite() {
            return Err(nonfinite("position"));
        }
        if !wi_world.is_finite() || wi_world.length_squared() == 0.0 {
            return Err(nonfinite("wi"));
        }
        if !power.iter().all(|v| v.is_finite()) {
            return Err(nonfinite("power"));
        }
        self.positions.push(position.as_vec3());
        self.wi.push(wi_world.normalize().as_vec3());
        self.power.extend_from_slice(power);
        Ok(())
    }

    /// Appends every photon of `other` (same grid).
    ///
    /// # Errors
    /// [`PhotonError::Length`] when the grids differ in length.
    pub fn append(&mut self, other: &PhotonBatch) -> Result<(), PhotonError> {
        if other.n_samples != self.n_samples {
            return Err(PhotonError::Length {
                got: other.n_samples,
                expected: self.n_samples,
            });
        }
        self.positions.extend_from_slice(&other.positions);
        self.wi.extend_from_slice(&other.wi);
        self.power.extend_from_slice(&other.power);
        Ok(())
    }

    /// Photon `i`'s position (as stored, `f32`).
    ///
    /// # Panics
    /// If `i` is out of range.
    #[must_use]
    pub fn position(&self, i: usize) -> Vec3 {
        self.positions[i]
    }

    /// Photon `i`'s incoming direction (unit, `f32`).
    ///
    /// # Panics
    /// If `i` is out of range.
    #[must_use]
    pub fn wi(&self, i: usize) -> Vec3 {
        self.wi[i]
    }

    /// Reorders the photons along a Morton curve of their positions, so that photons close in
    /// space sit close in memory (the gathers then touch few cache lines). Deterministic.
    pub fn sort_spatially(&mut self) {
        let len = self.len();
        let (lo, hi) = self.positions.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let inv_extent = (hi - lo).max(Vec3::splat(1e-12)).recip();
        let mut order: Vec<(u64, u32)> = self
            .positions
            .par_iter()
            .enumerate()
            .map(|(i, p)| (morton(*p, lo, inv_extent), i as u32))
            .collect();
        order.par_sort_unstable();
        let n = self.n_samples;
        let positions = order
            .iter()
            .map(|&(_, i)| self.positions[i as usize])
            .collect();
        let wi = order.iter().map(|&(_, i)| self.wi[i as usize]).collect();
        let mut power = Vec::with_capacity(len * n);
        for &(_, i) in &order {
            power.extend_from_slice(self.power(i as usize));
        }
        self.positions = positions;
        self.wi = wi;
        self.power = power;
    }

    /// Photon `i`'s spectral power.
    ///
    /// # Panics
    /// If `i` is out of range.
    #[must_use]
    pub fn power(&self, i: usize) -> &[f64] {
        &self.power[i * self.n_samples..(i + 1) * self.n_samples]
    }
}

/// How photon spectra are stored.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectralCompression {
    /// Compression rate τ in percent (DESIGN §3.5), 0 ≤ τ < 100: each photon keeps
    /// `max(1, round(n · (1 − τ/100)))` coefficients. 0 stores the full spectra densely.
    pub ratio_percent: f64,
    /// Wavelet basis name (see `waverad bases`); an orthogonal one keeps errors Parseval.
    pub basis: String,
    /// Boundary mode of the plan.
    pub mode: Mode,
    /// Decomposition levels (clamped to the deepest the grid allows).
    pub level: usize,
}

impl Default for SpectralCompression {
    fn default() -> SpectralCompression {
        SpectralCompression {
            ratio_percent: 90.0,
            basis: "sym4".into(),
            mode: Mode::Periodization,
            level: 4,
        }
    }
}

impl SpectralCompression {
    /// The default plan at rate `ratio_percent`.
    #[must_use]
    pub fn at_ratio(ratio_percent: f64) -> SpectralCompression {
        SpectralCompression {
            ratio_percent,
            ..SpectralCompression::default()
        }
    }

    /// Coefficients kept per photon for spectra of `n` samples (`n` for 0 %).
    #[must_use]
    pub fn kept_count(&self, n: usize) -> usize {
        ((n as f64 * (1.0 - self.ratio_percent / 100.0)).round() as usize).clamp(1, n.max(1))
    }
}

/// How a photon record stores its spectrum.
#[derive(Clone, Debug)]
enum Storage {
    /// `n` f32 samples.
    Dense,
    /// `kept` coefficient indices (packed four `u8` or two `u16` per word, ascending) then
    /// their `kept` f32 values.
    Sparse {
        plan: Arc<Plan>,
        kept: usize,
        wide: bool,
        index_words: usize,
    },
}

/// Bytes a photon map occupies, by part.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MemoryUse {
    /// The kd-tree: positions (3 × f32), photon indices (u32), leaf extents and stems.
    pub tree_bytes: usize,
    /// The incoming directions (2 × u16 octahedral per photon).
    pub record_bytes: usize,
    /// The spectra: dense samples, or sparse indices and values (with the padding of the
    /// packed indices to whole 32-bit words).
    pub spectra_bytes: usize,
}

impl MemoryUse {
    /// Total bytes.
    #[must_use]
    pub fn total(&self) -> usize {
        self.tree_bytes + self.record_bytes + self.spectra_bytes
    }
}

/// Time spent in gathers, accumulated by [`GatherScratch`].
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct GatherTiming {
    /// Number of estimates.
    pub queries: u64,
    /// Seconds in the k-nearest search.
    pub knn_secs: f64,
    /// Seconds summing spectra (or coefficients) and reconstructing.
    pub accumulate_secs: f64,
}

impl GatherTiming {
    /// Total gathering seconds.
    #[must_use]
    pub fn total_secs(&self) -> f64 {
        self.knn_secs + self.accumulate_secs
    }

    /// Adds another timing (from another thread's scratch).
    pub fn add(&mut self, other: &GatherTiming) {
        self.queries += other.queries;
        self.knn_secs += other.knn_secs;
        self.accumulate_secs += other.accumulate_secs;
    }
}

/// Buffers reused across gathers (one per thread) and the time they have spent.
#[derive(Clone, Debug, Default)]
pub struct GatherScratch {
    coeffs: Vec<f64>,
    synth: Vec<f64>,
    /// Time spent in the gathers made with this scratch.
    pub timing: GatherTiming,
}

impl GatherScratch {
    /// Empty buffers; they grow on first use.
    #[must_use]
    pub fn new() -> GatherScratch {
        GatherScratch::default()
    }
}

/// One radiance-estimate query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GatherQuery {
    /// Where to estimate (world space).
    pub position: DVec3,
    /// The receiver's shading normal: photons with `wi · normal ≤ 0` are skipped. `None`
    /// keeps every photon.
    pub normal: Option<DVec3>,
    /// Photons to gather (k ≥ 1).
    pub k: usize,
}

/// What a gather found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GatherStats {
    /// Squared distance to the farthest of the k nearest photons (the disk radius², m²).
    pub radius_sq: f64,
    /// Photons summed (those of the k nearest that passed the normal test).
    pub used: usize,
}

/// A photon map: positions in a kd-tree, and one arena of fixed-size records (`stride`
/// 32-bit words per photon: the octahedral incoming direction, then the spectrum as
/// [`Storage`] says), so that a gathered photon costs one contiguous read.
#[derive(Clone, Debug)]
pub struct PhotonMap {
    n_samples: usize,
    len: usize,
    tree: Option<Tree>,
    storage: Storage,
    stride: usize,
    records: Vec<u32>,
    ratio_percent: f64,
}

/// Morton key of a point quantised to 21 bits per axis inside `[lo, lo + extent]`.
fn morton(p: Vec3, lo: Vec3, inv_extent: Vec3) -> u64 {
    fn spread(v: u64) -> u64 {
        let mut x = v & 0x1f_ffff;
        x = (x | (x << 32)) & 0x1f_0000_0000_ffff;
        x = (x | (x << 16)) & 0x1f_0000_ff00_00ff;
        x = (x | (x << 8)) & 0x100f_00f0_0f00_f00f;
        x = (x | (x << 4)) & 0x10c3_0c30_c30c_30c3;
        x = (x | (x << 2)) & 0x1249_2492_4924_9249;
        x
    }
    let q = ((p - lo) * inv_extent).clamp(Vec3::ZERO, Vec3::ONE) * 2_097_151.0;
    spread(q.x as u64) | (spread(q.y as u64) << 1) | (spread(q.z as u64) << 2)
}

/// Octahedral encoding of a unit vector into two 16-bit numbers packed in a word.
fn encode_oct(d: Vec3) -> u32 {
    let d = d / (d.x.abs() + d.y.abs() + d.z.abs());
    let mut p = Vec2::new(d.x, d.y);
    if d.z < 0.0 {
        p = (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * Vec2::new(sign(p.x), sign(p.y));
    }
    let q = |v: f32| ((v.clamp(-1.0, 1.0) * 0.5 + 0.5) * 65535.0).round() as u16;
    u32::from(q(p.x)) | (u32::from(q(p.y)) << 16)
}

/// Inverse of [`encode_oct`] (unit vector).
fn decode_oct(e: u32) -> Vec3 {
    decode_oct_unnormalized(e).normalize()
}

/// [`decode_oct`] without the normalisation: the right direction, for sign tests.
#[inline]
fn decode_oct_unnormalized(e: u32) -> Vec3 {
    let p = Vec2::new((e & 0xffff) as f32, (e >> 16) as f32) * (2.0 / 65535.0) - Vec2::ONE;
    let z = 1.0 - p.x.abs() - p.y.abs();
    let (x, y) = if z < 0.0 {
        ((1.0 - p.y.abs()) * sign(p.x), (1.0 - p.x.abs()) * sign(p.y))
    } else {
        (p.x, p.y)
    };
    Vec3::new(x, y, z)
}

fn sign(v: f32) -> f32 {
    if v >= 0.0 { 1.0 } else { -1.0 }
}

/// The `kept` largest-contribution coefficients of `coeffs` into `idx_out`/`val_out`, indices
/// ascending. `order` is scratch of `coeffs.len()` entries. Ranking: contribution descending,
/// ties by index ascending (as [`crate::wavelet::compress`]).
fn select_largest(
    coeffs: &[f64],
    norms: &[f64],
    order: &mut [u16],
    idx_out: &mut [u16],
    val_out: &mut [f32],
) {
    let kept = idx_out.len();
    for (i, o) in order.iter_mut().enumerate() {
        *o = i as u16;
    }
    let contribution = |i: u16| coeffs[i as usize].abs() * norms[i as usize];
    let cmp = |a: &u16, b: &u16| contribution(*b).total_cmp(&contribution(*a)).then(a.cmp(b));
    if kept < order.len() {
        order.select_nth_unstable_by(kept, cmp);
    }
    let top = &mut order[..kept];
    top.sort_unstable();
    for (slot, &i) in top.iter().enumerate() {
        idx_out[slot] = i;
        val_out[slot] = coeffs[i as usize] as f32;
    }
}

/// Photons compressed per parallel task.
const CHUNK: usize = 1024;

impl PhotonMap {
    /// Builds the map of `batch` with spectra stored as `compression` says.
    ///
    /// Photon `i` of the map is photon `i` of the batch (call [`PhotonBatch::sort_spatially`]
    /// first for memory locality); the spectra are compressed on all cores, deterministically.
    ///
    /// ```
    /// use glam::DVec3;
    /// use waverad::render::photon::{GatherQuery, GatherScratch, PhotonBatch, PhotonMap,
    ///     SpectralCompression};
    /// let mut batch = PhotonBatch::new(81);
    /// for i in 0..200 {
    ///     let p = DVec3::new((i % 20) as f64 * 0.05, 0.0, (i / 20) as f64 * 0.1);
    ///     batch.push(p, DVec3::Y, &[1.0; 81]).unwrap();
    /// }
    /// let map = PhotonMap::build(&batch, &SpectralCompression::at_ratio(90.0)).unwrap();
    /// assert_eq!(map.kept_per_photon(), 8);
    /// let mut out = vec![0.0; 81];
    /// let q = GatherQuery { position: DVec3::new(0.5, 0.0, 0.5), normal: Some(DVec3::Y), k: 50 };
    /// let stats = map.gather_with_scratch(&q, &mut GatherScratch::new(), &mut out).unwrap();
    /// let expected = 50.0 / (std::f64::consts::PI * stats.radius_sq);
    /// assert!(out.iter().all(|v| (v - expected).abs() < 1e-4 * expected));
    /// ```
    ///
    /// # Errors
    /// [`PhotonError::BadRatio`] for a rate outside [0, 100), [`PhotonError::Plan`] when the
    /// basis is unknown, [`PhotonError::TooMany`] past 2³² − 1 photons.
    pub fn build(
        batch: &PhotonBatch,
        compression: &SpectralCompression,
    ) -> Result<PhotonMap, PhotonError> {
        let tau = compression.ratio_percent;
        if !(0.0..100.0).contains(&tau) {
            return Err(PhotonError::BadRatio(tau));
        }
        let n = batch.n_samples;
        let len = batch.len();
        if len >= u32::MAX as usize {
            return Err(PhotonError::TooMany(len));
        }
        let plan = if tau > 0.0 {
            let level = compression
                .level
                .min(crate::wavelet::dwt::deepest_level(n.max(1)));
            Some(Planner::global().plan(&compression.basis, compression.mode, n, level)?)
        } else {
            None
        };

        let positions: Vec<[f32; 3]> = batch.positions.iter().map(|p| p.to_array()).collect();
        let tree = (len > 0).then(|| Tree::new_from_slice(&positions));
        let storage = match plan {
            None => Storage::Dense,
            Some(plan) => {
                let kept = compression.kept_count(n).min(plan.coeff_len());
                let wide = plan.coeff_len() > 256;
                let index_words = if wide {
                    kept.div_ceil(2)
                } else {
                    kept.div_ceil(4)
                };
                Storage::Sparse {
                    plan,
                    kept,
                    wide,
                    index_words,
                }
            }
        };
        let stride = 1 + match &storage {
            Storage::Dense => n,
            Storage::Sparse {
                kept, index_words, ..
            } => index_words + kept,
        };
        let mut records = vec![0u32; len * stride];
        let fill = |chunk: &mut [u32], first: usize| {
            let mut work = match &storage {
                Storage::Sparse { plan, kept, .. } => Some((
                    vec![0.0; plan.coeff_len()],
                    vec![0.0; plan.scratch_len()],
                    vec![0u16; plan.coeff_len()],
                    vec![0u16; *kept],
                    vec![0.0f32; *kept],
                )),
                Storage::Dense => None,
            };
            for (j, rec) in chunk.chunks_exact_mut(stride).enumerate() {
                let i = first + j;
                rec[0] = encode_oct(batch.wi[i]);
                let power = batch.power(i);
                match (&storage, work.as_mut()) {
                    (
                        Storage::Sparse {
                            plan,
                            wide,
                            index_words,
                            ..
                        },
                        Some((coeffs, scratch, rank, idx, val)),
                    ) => {
                        plan.analyze_with_scratch(power, coeffs, scratch);
                        select_largest(coeffs, plan.atom_norms(), rank, idx, val);
                        let (iw, vw) = rec[1..].split_at_mut(*index_words);
                        iw.fill(0);
                        for (t, &x) in idx.iter().enumerate() {
                            if *wide {
                                iw[t / 2] |= u32::from(x) << (16 * (t % 2));
                            } else {
                                iw[t / 4] |= u32::from(x) << (8 * (t % 4));
                            }
                        }
                        for (w, v) in vw.iter_mut().zip(val.iter()) {
                            *w = v.to_bits();
                        }
                    }
                    _ => {
                        for (w, v) in rec[1..].iter_mut().zip(power) {
                            *w = (*v as f32).to_bits();
                        }
                    }
                }
            }
        };
        records
            .par_chunks_mut(stride * CHUNK)
            .enumerate()
            .for_each(|(c, chunk)| fill(chunk, c * CHUNK));
        Ok(PhotonMap {
            n_samples: n,
            len,
            tree,
            storage,
            stride,
            records,
            ratio_percent: tau,
        })
    }

    /// Photon `i`'s record.
    #[inline]
    fn record(&self, i: usize) -> &[u32] {
        &self.records[i * self.stride..(i + 1) * self.stride]
    }

    /// Number of photons.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True for a map without photons.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Samples per reconstructed spectrum.
    #[must_use]
    pub fn n_samples(&self) -> usize {
        self.n_samples
    }

    /// The compression rate the map was built with, in percent.
    #[must_use]
    pub fn ratio_percent(&self) -> f64 {
        self.ratio_percent
    }

    /// Values stored per photon spectrum: `n` (dense) or the kept coefficients.
    #[must_use]
    pub fn kept_per_photon(&self) -> usize {
        match &self.storage {
            Storage::Dense => self.n_samples,
            Storage::Sparse { kept, .. } => *kept,
        }
    }

    /// Kept values over samples: 1 for dense storage.
    #[must_use]
    pub fn kept_fraction(&self) -> f64 {
        self.kept_per_photon() as f64 / self.n_samples.max(1) as f64
    }

    /// The spectral plan of a sparse map (`None` when dense).
    #[must_use]
    pub fn plan(&self) -> Option<&Arc<Plan>> {
        match &self.storage {
            Storage::Dense => None,
            Storage::Sparse { plan, .. } => Some(plan),
        }
    }

    /// Bytes of the map. The tree's share follows kiddo 5.3's `ImmutableKdTree` layout:
    /// 3 × f32 + u32 per photon, 8 bytes of extents per leaf of ≤ 32 photons and one f32 stem
    /// per leaf rounded up to a power of two.
    #[must_use]
    pub fn memory(&self) -> MemoryUse {
        let leaves = self.len.div_ceil(BUCKET);
        let stems = if leaves < 2 {
            0
        } else {
            leaves.next_power_of_two()
        };
        MemoryUse {
            tree_bytes: self.len * (3 * 4 + 4) + leaves * 8 + stems * 4,
            record_bytes: self.len * 4,
            spectra_bytes: self.len * (self.stride - 1) * 4,
        }
    }

    /// Photon `i`'s incoming direction as stored (octahedral, ~5e-5 rad).
    ///
    /// # Panics
    /// If `i` is out of range.
    #[must_use]
    pub fn wi(&self, i: usize) -> Vec3 {
        decode_oct(self.record(i)[0])
    }

    /// Photon `i`'s spectrum as stored, reconstructed (no clamping), into `out` (`n` values).
    ///
    /// # Panics
    /// If `i` is out of range or `out` has the wrong length.
    pub fn spectrum_into(&self, i: usize, out: &mut [f64]) {
        assert_eq!(out.len(), self.n_samples, "spectrum length");
        match &self.storage {
            Storage::Dense => {
                for (o, w) in out.iter_mut().zip(&self.record(i)[1..]) {
                    *o = f64::from(f32::from_bits(*w));
                }
            }
            Storage::Sparse { plan, .. } => {
                let mut coeffs = vec![0.0; plan.coeff_len()];
                self.add_coefficients(self.record(i), &mut coeffs);
                plan.synthesize_with_scratch(&coeffs, out, &mut vec![0.0; plan.scratch_len()]);
            }
        }
    }

    /// Photon `i`'s kept coefficients as (index in wavedec order, value), indices ascending;
    /// empty when dense.
    ///
    /// # Panics
    /// If `i` is out of range.
    #[must_use]
    pub fn coefficients(&self, i: usize) -> Vec<(usize, f32)> {
        let mut acc = Vec::new();
        if let Storage::Sparse {
            kept,
            wide,
            index_words,
            ..
        } = &self.storage
        {
            let rec = self.record(i);
            for t in 0..*kept {
                let j = if *wide {
                    (rec[1 + t / 2] >> (16 * (t % 2))) & 0xffff
                } else {
                    (rec[1 + t / 4] >> (8 * (t % 4))) & 0xff
                };
                acc.push((j as usize, f32::from_bits(rec[1 + index_words + t])));
            }
        }
        acc
    }

    /// Adds the sparse coefficients of record `rec` into `acc` (a sparse map only).
    #[inline]
    fn add_coefficients(&self, rec: &[u32], acc: &mut [f64]) {
        if let Storage::Sparse {
            wide, index_words, ..
        } = &self.storage
        {
            let (iw, vw) = rec[1..].split_at(*index_words);
            if *wide {
                for (t, v) in vw.iter().enumerate() {
                    let j = (iw[t / 2] >> (16 * (t % 2))) & 0xffff;
                    acc[j as usize] += f64::from(f32::from_bits(*v));
                }
            } else {
                for (t, v) in vw.iter().enumerate() {
                    let j = (iw[t / 4] >> (8 * (t % 4))) & 0xff;
                    acc[j as usize] += f64::from(f32::from_bits(*v));
                }
            }
        }
    }

    /// The k photons nearest `position`, as (photon index in map order, squared distance in
    /// m² as kiddo computes it in f32), in no particular order. Fewer when the map is smaller.
    #[must_use]
    pub fn k_nearest(&self, position: DVec3, k: usize) -> Vec<(usize, f32)> {
        let (Some(tree), Some(k)) = (&self.tree, NonZero::new(k)) else {
            return Vec::new();
        };
        tree.nearest_n_within::<SquaredEuclidean>(
            &position.as_vec3().to_array(),
            f32::INFINITY,
            k,
            false,
        )
        .into_iter()
        .map(|nn| (nn.item as usize, nn.distance))
        .collect()
    }

    /// The unweighted sum of the spectra of photons `ids` into `out` (zeroed first, `n`
    /// values), unclamped: dense maps add the samples, sparse maps add the kept coefficients
    /// into one accumulator and synthesise once. Returns how many photons were summed.
    fn sum_spectra(
        &self,
        ids: impl Iterator<Item = usize>,
        scratch: &mut GatherScratch,
        out: &mut [f64],
    ) -> usize {
        out.fill(0.0);
        let mut used = 0;
        match &self.storage {
            Storage::Dense => {
                for i in ids {
                    used += 1;
                    for (o, w) in out.iter_mut().zip(&self.record(i)[1..]) {
                        *o += f64::from(f32::from_bits(*w));
                    }
                }
            }
            Storage::Sparse { plan, .. } => {
                scratch.coeffs.clear();
                scratch.coeffs.resize(plan.coeff_len(), 0.0);
                scratch.synth.resize(plan.scratch_len(), 0.0);
                for i in ids {
                    used += 1;
                    self.add_coefficients(self.record(i), &mut scratch.coeffs);
                }
                plan.synthesize_with_scratch(&scratch.coeffs, out, &mut scratch.synth);
            }
        }
        used
    }

    /// The irradiance estimate `E(λ) = Σ_p Φ_p(λ) / (π r²)` at `query` (constant disk kernel,
    /// r the distance to the k-th nearest photon; photons with `wi · normal ≤ 0` are not
    /// summed) into `out` (`n` values, W/m²/nm), negative reconstructed values clamped to 0.
    /// Sparse maps sum the kept coefficients of the photons into one accumulator and
    /// synthesise once. The time spent is added to `scratch.timing`. Returns `None` (and
    /// zeros) when the map is empty.
    ///
    /// # Panics
    /// If `out` does not have [`PhotonMap::n_samples`] values or `k == 0`.
    pub fn gather_with_scratch(
        &self,
        query: &GatherQuery,
        scratch: &mut GatherScratch,
        out: &mut [f64],
    ) -> Option<GatherStats> {
        assert_eq!(out.len(), self.n_samples, "estimate length");
        assert!(query.k > 0, "k must be at least 1");
        out.fill(0.0);
        let tree = self.tree.as_ref()?;
        let t0 = Instant::now();
        let found = tree.nearest_n_within::<SquaredEuclidean>(
            &query.position.as_vec3().to_array(),
            f32::INFINITY,
            NonZero::new(query.k).expect("k ≥ 1"),
            false,
        );
        let t1 = Instant::now();
        let radius_sq = found.iter().fold(0.0f32, |m, nn| m.max(nn.distance)) as f64;
        let normal = query.normal.map(|n| n.as_vec3());
        let front = |i: usize| {
            normal
                .is_none_or(|n| decode_oct_unnormalized(self.records[i * self.stride]).dot(n) > 0.0)
        };
        let ids = found
            .iter()
            .map(|nn| nn.item as usize)
            .filter(|&i| front(i));
        let used = self.sum_spectra(ids, scratch, out);
        let scale = if radius_sq > 0.0 {
            1.0 / (std::f64::consts::PI * radius_sq)
        } else {
            0.0
        };
        for o in out.iter_mut() {
            *o = (*o * scale).max(0.0);
        }
        let t2 = Instant::now();
        scratch.timing.queries += 1;
        scratch.timing.knn_secs += (t1 - t0).as_secs_f64();
        scratch.timing.accumulate_secs += (t2 - t1).as_secs_f64();
        Some(GatherStats { radius_sq, used })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::{Target, compress};
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    /// A smooth positive spectrum with a random peak, offset and slope.
    fn random_spectrum(rng: &mut Pcg64, n: usize) -> Vec<f64> {
        let peak = rng.random_range(0.0..n as f64);
        let width = rng.random_range(3.0..30.0);
        let (a, b, c) = (
            rng.random_range(0.0..2.0),
            rng.random_range(0.0..1.0),
            rng.random_range(-0.5..0.5),
        );
        (0..n)
            .map(|i| {
                let t = i as f64;
                let x = (t - peak) / width;
                a * (-0.5 * x * x).exp() + b + c * t / n as f64 + 0.5
            })
            .collect()
    }

    fn random_batch(seed: u64, count: usize, n: usize) -> PhotonBatch {
        let mut rng = Pcg64::seed_from_u64(seed);
        let mut b = PhotonBatch::new(n);
        for _ in 0..count {
            let p = DVec3::new(rng.random(), rng.random(), rng.random());
            let wi = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            );
            let s = random_spectrum(&mut rng, n);
            b.push(p, wi, &s).unwrap();
        }
        b
    }

    #[test]
    fn octahedral_directions_round_trip() {
        let mut rng = Pcg64::seed_from_u64(7);
        let mut worst = 0.0f32;
        for _ in 0..20_000 {
            let d = Vec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize();
            let back = decode_oct(encode_oct(d));
            worst = worst.max((back - d).length());
        }
        for d in [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z] {
            worst = worst.max((decode_oct(encode_oct(d)) - d).length());
        }
        // The chord length ≈ the angle; 16-bit octahedral steps are ~3e-5 wide.
        assert!(worst < 1e-4, "worst chord {worst}");
    }

    #[test]
    fn selection_matches_the_library_compression() {
        // Independent reference: waverad::wavelet::compress with Target::Keep ranks with the
        // same rule but sorts the whole list.
        let mut rng = Pcg64::seed_from_u64(11);
        for (basis, n, level) in [("sym4", 81, 4), ("db2", 80, 3), ("haar", 95, 6)] {
            let plan = Planner::global()
                .plan(basis, Mode::Periodization, n, level)
                .unwrap();
            let m = plan.coeff_len();
            for kept in [1, 4, 8, 17, m - 1, m] {
                let x = random_spectrum(&mut rng, n);
                let reference = compress(&plan, &x, Target::Keep(kept));
                let coeffs = plan.analyze(&x);
                let mut order = vec![0u16; m];
                let mut idx = vec![0u16; kept];
                let mut val = vec![0.0f32; kept];
                select_largest(&coeffs, plan.atom_norms(), &mut order, &mut idx, &mut val);
                let expected: Vec<(u16, f32)> = reference
                    .kept
                    .iter()
                    .map(|&(i, v)| (i as u16, v as f32))
                    .collect();
                let got: Vec<(u16, f32)> = idx.into_iter().zip(val).collect();
                assert_eq!(got, expected, "{basis} n={n} kept={kept}");
            }
        }
    }

    #[test]
    fn one_synthesis_of_the_summed_coefficients_equals_the_summed_reconstructions() {
        for ratio in [50.0, 90.0, 95.0] {
            let batch = random_batch(3, 2000, 81);
            let map = PhotonMap::build(&batch, &SpectralCompression::at_ratio(ratio)).unwrap();
            let mut rng = Pcg64::seed_from_u64(5);
            let mut scratch = GatherScratch::new();
            for _ in 0..20 {
                let ids: Vec<usize> = (0..500).map(|_| rng.random_range(0..map.len())).collect();
                let mut once = vec![0.0; 81];
                let used = map.sum_spectra(ids.iter().copied(), &mut scratch, &mut once);
                assert_eq!(used, ids.len());
                let mut summed = vec![0.0; 81];
                let mut one = vec![0.0; 81];
                for &i in &ids {
                    map.spectrum_into(i, &mut one);
                    for (s, v) in summed.iter_mut().zip(&one) {
                        *s += v;
                    }
                }
                let scale = summed.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                for (a, b) in once.iter().zip(&summed) {
                    assert!((a - b).abs() <= 1e-10 * scale, "{ratio}%: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn a_constant_spectrum_survives_any_rate() {
        // The approximation band of sym4 at 4 levels holds 6 coefficients: a constant needs
        // no detail, so keeping ≥ 6 reconstructs it to f32 precision.
        let mut b = PhotonBatch::new(81);
        b.push(DVec3::ZERO, DVec3::Z, &[2.5; 81]).unwrap();
        let map = PhotonMap::build(&b, &SpectralCompression::at_ratio(90.0)).unwrap();
        let mut out = vec![0.0; 81];
        map.spectrum_into(0, &mut out);
        assert!(out.iter().all(|v| (v - 2.5).abs() < 1e-5), "{out:?}");
    }
}
