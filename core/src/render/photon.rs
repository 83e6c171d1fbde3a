//! Spectral photon mapping with wavelet-compressed photon spectra (DESIGN §5).
//!
//! A [`PhotonBatch`] collects photons as the tracer stores them: a position, the direction the
//! photon came from (`wi`, pointing away from the surface) and its spectral power on the render
//! grid (W/nm per sample, already divided by every pdf on its path). [`PhotonMap::build`]
//! permutes them into the order of an implicit kd-tree over positions quantised to 16 bits
//! per axis ([`kdtree`]), stores each incoming direction in 2 bytes (octahedral, 8 bits per
//! coordinate) and each spectrum either
//! - **densely** (compression 0 %): the `n` samples as `f32`, the uncompressed reference; or
//! - **sparsely** in the wavelet space: the spectrum is analysed with a 1D [`Plan`] and
//!   `K = round(n · (1 − τ/100))` coefficients are kept, sampled without bias in proportion
//!   to their contribution `|c_i|·‖atom_i‖` ([`Selection::Unbiased`], the default) or the K
//!   of largest contribution ([`Selection::Largest`], the ranking of
//!   [`crate::wavelet::compress`]), each as one 16-bit code: the
//!   coefficient index in the high bits and the value, log-quantised, in the low ones
//!   ([`CoeffCodec`]). One arena of exactly `K` codes per photon: no per-photon `Vec`, no
//!   offsets. A plan of more than 128 coefficients takes two 16-bit words per coefficient.
//!
//! At 90 % on a 10 nm grid (41 samples, 4 kept coefficients) a photon costs 6 bytes of
//! position, 2 of direction, 8 of spectrum and a few hundredths of a byte of tree: 16 bytes,
//! where the dense reference of issue 15 (f32 position, 4-byte direction, 41 f32 samples)
//! takes 180 ([`MemoryUse::dense_reference`]).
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

use std::sync::Arc;
use std::time::Instant;

use glam::{DVec3, Vec2, Vec3};
use rayon::prelude::*;

use crate::wavelet::{Mode, Plan, PlanError, Planner};

pub mod kdtree;
mod trace;
use kdtree::{KdTree, KnnHeap};
pub use trace::{
    DirectLighting, PhotonImage, PhotonMaps, PhotonOptions, PhotonRow, Photons, gather_points,
    ratio_report, render_photons, render_with_map, time_gathers, trace_photons,
};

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
    /// The wavelengths of the samples, when known (the automatic choice of plan then weighs
    /// errors by the colour-matching functions).
    grid: Option<crate::spectrum::WavelengthGrid>,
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

    /// An empty batch for spectra on `grid`.
    #[must_use]
    pub fn on_grid(grid: crate::spectrum::WavelengthGrid) -> PhotonBatch {
        PhotonBatch {
            n_samples: grid.len,
            grid: Some(grid),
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
        // Stored as f32 (and quantised by the tree): a position past f32's range is refused
        // here, not met as an infinity when the map is built.
        if !position.as_vec3().is_finite() {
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
    /// Which coefficients each photon keeps.
    pub selection: Selection,
}

impl Default for SpectralCompression {
    fn default() -> SpectralCompression {
        SpectralCompression {
            ratio_percent: 90.0,
            basis: "sym4".into(),
            mode: Mode::Periodization,
            level: 4,
            selection: Selection::default(),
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

/// The 16-bit code of a kept coefficient (see [`CoeffCodec`]).
///
/// **Values.** A magnitude is stored as one of `L = 2^(b−1) − 1` levels spaced evenly in
/// log₂ over [`LOG_RANGE`] octaves below the map's largest kept magnitude `M` (level `L` is
/// `M`, level 1 is `M · 2^−LOG_RANGE`, level 0 is zero), plus a sign bit; `b` is what the
/// index leaves of 16 bits (10 for the ≤ 64 coefficients of a 10 nm grid: 511 levels, steps of
/// 0.039 octave). A value between two levels is rounded to one of them at random with the
/// probability that makes the rounding unbiased (stochastic rounding, from a hash of the
/// photon and the slot: deterministic). Unbiased matters here: photons from one light carry
/// nearly the same coefficients, and rounding them all the same way would bias the sum of a
/// gather by up to the level spacing, where random rounding averages out over the k photons.
#[derive(Clone, Debug, PartialEq)]
pub struct CoeffCodec {
    /// Bits of the coefficient index.
    index_bits: u32,
    /// Bits of the value (sign + level); 16 − `index_bits`, or 16 with two words.
    value_bits: u32,
    /// Two 16-bit words per coefficient (index, value) for plans of more than 128.
    wide: bool,
    /// Octaves between levels.
    step: f64,
    /// The signed value of every value code (2^`value_bits` entries): decoding is one load.
    /// The codes without the sign bit are the levels' magnitudes ([`CoeffCodec::levels`]).
    values: Vec<f32>,
}

/// Coefficients a narrow code can index (7 index bits).
const NARROW_COEFFS: usize = 128;

/// Octaves below the largest kept magnitude that the value codes cover.
pub const LOG_RANGE: f64 = 20.0;

impl CoeffCodec {
    /// The codec for coefficients `0..coeff_len` whose largest kept magnitude is `top`.
    #[must_use]
    pub fn new(coeff_len: usize, top: f64) -> CoeffCodec {
        let index_bits = usize::BITS - coeff_len.saturating_sub(1).max(1).leading_zeros();
        let wide = index_bits > 7;
        let value_bits = if wide { 16 } else { 16 - index_bits };
        let l = (1usize << (value_bits - 1)) - 1;
        let step = LOG_RANGE / (l - 1) as f64;
        let top = if top > 0.0 && top.is_finite() {
            top
        } else {
            1.0
        };
        let level = |c: usize| -> f32 {
            if c == 0 {
                0.0
            } else {
                (top * (-((l - c) as f64) * step).exp2()) as f32
            }
        };
        // Codes 0..=l are the magnitudes, codes with the sign bit (l + 1 = the sign bit) their
        // negatives.
        let values = (0..1usize << value_bits)
            .map(|code| {
                let m = level(code & l);
                if code > l { -m } else { m }
            })
            .collect();
        CoeffCodec {
            index_bits,
            value_bits,
            wide,
            step,
            values,
        }
    }

    /// The magnitude of each level, 0 first.
    fn levels(&self) -> &[f32] {
        &self.values[..1 << (self.value_bits - 1)]
    }

    /// 16-bit words per coefficient.
    #[must_use]
    pub fn words(&self) -> usize {
        if self.wide { 2 } else { 1 }
    }

    /// The largest relative error of a stored magnitude above the lowest level: one level
    /// spacing, `2^step − 1` (stochastic rounding picks one of the two levels around it).
    #[must_use]
    pub fn max_relative_error(&self) -> f64 {
        self.step.exp2() - 1.0
    }

    /// The lowest non-zero level: smaller magnitudes are stored as zero or as it (unbiased).
    #[must_use]
    pub fn floor(&self) -> f64 {
        f64::from(self.levels()[1])
    }

    /// The value code of `v`, rounding up with probability `u`'s share (`u` ∈ [0, 1)).
    fn encode_value(&self, v: f64, u: f64) -> u32 {
        let levels = self.levels();
        let l = levels.len() - 1;
        let m = v.abs();
        let top = f64::from(levels[l]);
        let level = if m >= top {
            l
        } else {
            // The levels below and above m.
            let t = l as f64 - (top / m).log2() / self.step;
            let below = if t < 1.0 {
                0
            } else {
                (t.floor() as usize).min(l - 1)
            };
            let (a, b) = (f64::from(levels[below]), f64::from(levels[below + 1]));
            let p = ((m - a) / (b - a)).clamp(0.0, 1.0);
            if u < p { below + 1 } else { below }
        };
        let sign = u32::from(v < 0.0 && level > 0);
        (sign << (self.value_bits - 1)) | level as u32
    }

    #[inline]
    fn decode_value(&self, code: u32) -> f32 {
        self.values[code as usize]
    }

    /// Adds the coefficients coded in `words` into `acc` at their indices.
    #[inline]
    fn add(&self, words: &[u16], acc: &mut [f64]) {
        if self.wide {
            for c in words.chunks_exact(2) {
                acc[c[0] as usize] += f64::from(self.values[c[1] as usize]);
            }
        } else {
            // One shift, one mask, one load per coefficient.
            let (vb, mask) = (self.value_bits, (1u16 << self.value_bits) - 1);
            for &c in words {
                acc[(c >> vb) as usize] += f64::from(self.values[(c & mask) as usize]);
            }
        }
    }

    /// [`CoeffCodec::add`] for a narrow codec, into an accumulator of every index it can code
    /// (no bounds check per addition).
    #[inline]
    fn add_narrow(&self, words: &[u16], acc: &mut [f64; NARROW_COEFFS]) {
        let (vb, mask) = (self.value_bits, (1u16 << self.value_bits) - 1);
        for &c in words {
            acc[usize::from(c >> vb) & (NARROW_COEFFS - 1)] +=
                f64::from(self.values[usize::from(c & mask)]);
        }
    }

    /// [`CoeffCodec::add_narrow`] for the records `ids` of `K` codes each in `codes` (record
    /// `s` at `s·K`); returns how many were added.
    #[inline]
    fn add_narrow_records<const K: usize>(
        &self,
        codes: &[u16],
        ids: impl Iterator<Item = usize>,
        acc: &mut [f64; NARROW_COEFFS],
    ) -> usize {
        let mut used = 0;
        for s in ids {
            used += 1;
            let words: &[u16; K] = codes[s * K..][..K].try_into().expect("a record of K codes");
            self.add_narrow(words, acc);
        }
        used
    }

    /// Adds `w` times the coefficients coded in `words` into `acc` at their indices.
    #[inline]
    fn add_scaled(&self, words: &[u16], w: f64, acc: &mut [f64]) {
        for c in words.chunks_exact(self.words()) {
            let (i, v) = self.decode(c);
            acc[i] += w * f64::from(v);
        }
    }

    /// Writes coefficient (`index`, `value`) into `out` ([`CoeffCodec::words`] words).
    fn encode(&self, index: u16, value: f64, u: f64, out: &mut [u16]) {
        let v = self.encode_value(value, u);
        if self.wide {
            out[0] = index;
            out[1] = v as u16;
        } else {
            out[0] = ((u32::from(index) << self.value_bits) | v) as u16;
        }
    }

    /// The (index, value) of the coefficient at the start of `words`.
    #[inline]
    fn decode(&self, words: &[u16]) -> (usize, f32) {
        if self.wide {
            (words[0] as usize, self.decode_value(u32::from(words[1])))
        } else {
            let w = u32::from(words[0]);
            (
                (w >> self.value_bits) as usize,
                self.decode_value(w & ((1 << self.value_bits) - 1)),
            )
        }
    }
}

/// A uniform number in [0, 1) from photon `i` and slot `t` (splitmix64): the stochastic
/// rounding's draw, the same on every run and thread.
fn rounding_draw(i: usize, t: usize) -> f64 {
    let mut z = (i as u64)
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(t as u64 + 1)
        .wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// How a photon map stores its spectra.
#[derive(Clone, Debug)]
enum Storage {
    /// `n` f32 samples per photon.
    Dense { samples: Vec<f32> },
    /// `kept` coefficient codes per photon.
    Sparse {
        plan: Arc<Plan>,
        kept: usize,
        codec: CoeffCodec,
        codes: Vec<u16>,
    },
}

/// Bytes a photon map occupies, by part.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MemoryUse {
    /// The kd-tree: quantised positions (3 × u16 per photon) and one split axis byte per
    /// node.
    pub tree_bytes: usize,
    /// The incoming directions (2 bytes per photon).
    pub record_bytes: usize,
    /// The spectra: dense f32 samples, or the 16-bit coefficient codes.
    pub spectra_bytes: usize,
}

impl MemoryUse {
    /// Total bytes.
    #[must_use]
    pub fn total(&self) -> usize {
        self.tree_bytes + self.record_bytes + self.spectra_bytes
    }

    /// Bytes of issue 15's dense reference map of `photons` photons with `samples`-sample
    /// spectra: an f32 position, a 4-byte direction and `samples` f32 values per photon (no
    /// tree overhead counted). The memory ratios of the reports divide this by
    /// [`MemoryUse::total`].
    #[must_use]
    pub fn dense_reference(photons: usize, samples: usize) -> usize {
        photons * (12 + 4 + 4 * samples)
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
    /// The slots a gather sums.
    ids: Vec<u32>,
    /// A volume gather's phase weights and one photon's spectrum (grid samples).
    weights: Vec<f64>,
    photon: Vec<f64>,
    heap: KnnHeap,
    /// Time spent in the gathers made with this scratch.
    pub timing: GatherTiming,
}

impl GatherScratch {
    /// Empty buffers; they grow on first use.
    #[must_use]
    pub fn new() -> GatherScratch {
        GatherScratch::default()
    }

    /// Starts an independent unit of work (see [`KnnHeap::forget_radius`]): the gathers that
    /// follow sum their photons in an order that does not depend on earlier gathers.
    pub fn start_unit(&mut self) {
        self.heap.forget_radius();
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

/// The phase function a volume gather weights each photon with, at the cosine μ between the
/// photon's direction of travel and the direction the estimate is for
/// ([`PhotonMap::gather_volume_with_scratch`]).
#[derive(Clone, Copy)]
pub enum VolumePhase<'a> {
    /// The same at every wavelength: one weight per photon, so a sparse map still sums its
    /// coefficients and synthesises once.
    Grey(&'a dyn Fn(f64) -> f64),
    /// One value per grid sample, written into the slice: each photon's spectrum is then
    /// reconstructed on its own and weighted sample by sample.
    Spectral(&'a dyn Fn(f64, &mut [f64])),
}

/// What a gather found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GatherStats {
    /// Squared distance to the farthest of the k nearest photons (the disk radius², m²).
    pub radius_sq: f64,
    /// Photons summed (those of the k nearest that passed the normal test).
    pub used: usize,
}

/// A photon map: the kd-tree of quantised positions, and per photon in tree order its
/// 2-byte incoming direction and its spectrum as [`Storage`] says.
#[derive(Clone, Debug)]
pub struct PhotonMap {
    n_samples: usize,
    tree: KdTree,
    dirs: Vec<u16>,
    storage: Storage,
    ratio_percent: f64,
}

/// Octahedral encoding of a unit vector into two 8-bit numbers (2 bytes): within 0.9° (the
/// map only tests which side of a receiver a photon came from).
fn encode_oct(d: Vec3) -> u16 {
    let d = d / (d.x.abs() + d.y.abs() + d.z.abs());
    let mut p = Vec2::new(d.x, d.y);
    if d.z < 0.0 {
        p = (Vec2::ONE - Vec2::new(p.y.abs(), p.x.abs())) * Vec2::new(sign(p.x), sign(p.y));
    }
    let q = |v: f32| ((v.clamp(-1.0, 1.0) * 0.5 + 0.5) * 255.0).round() as u16;
    q(p.x) | (q(p.y) << 8)
}

/// Inverse of [`encode_oct`] (unit vector).
fn decode_oct(e: u16) -> Vec3 {
    decode_oct_unnormalized(e).normalize()
}

/// [`decode_oct`] without the normalisation: the right direction, for sign tests. The lower
/// hemisphere's fold without a branch (Stubbe's form): with t = max(−z, 0), x − t·sign(x) is
/// (1 − |y|)·sign(x) where z < 0 and x itself elsewhere, and likewise for y. A gather tests
/// the photons' sides in no predictable order, so a branch here would be mispredicted often.
#[inline]
fn decode_oct_unnormalized(e: u16) -> Vec3 {
    let p = Vec2::new(f32::from(e & 0xff), f32::from(e >> 8)) * (2.0 / 255.0) - Vec2::ONE;
    let z = 1.0 - p.x.abs() - p.y.abs();
    let t = (-z).max(0.0);
    Vec3::new(p.x - t.copysign(p.x), p.y - t.copysign(p.y), z)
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

/// Which coefficients a photon keeps in its K slots.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Selection {
    /// The K of largest contribution |c_i|·‖atom_i‖ (the ranking of
    /// [`crate::wavelet::compress`]): the least error per photon, but what every photon of
    /// one colour drops is the same, so a gather of hundreds of them keeps that error whole.
    Largest,
    /// Unbiased sampling of K coefficients (threshold sampling with exactly K kept,
    /// DESIGN §5): coefficient i is kept with probability p_i = min(1, |c_i|·‖atom_i‖ / τ),
    /// τ such that Σ p_i = K, and stored as c_i / p_i; the coefficients of p < 1 are chosen
    /// by one systematic draw over their cumulated probabilities, so exactly K are kept.
    /// Every photon's stored spectrum equals its own on average, and a gather's sum of
    /// hundreds of photons averages what each one drops instead of adding it up.
    #[default]
    Unbiased,
}

/// [`Selection::Unbiased`]: K = `idx_out.len()` coefficients of `coeffs` drawn with `u` ∈
/// [0, 1), indices ascending; `order` is scratch of the coefficients' length. Fewer than K
/// non-zero contributions: all of them are kept as they are, the other slots hold zeros.
fn select_unbiased(
    coeffs: &[f64],
    norms: &[f64],
    u: f64,
    order: &mut [u16],
    idx_out: &mut [u16],
    val_out: &mut [f32],
) {
    let kept = idx_out.len();
    let score = |i: usize| coeffs[i].abs() * norms[i];
    for (i, o) in order.iter_mut().enumerate() {
        *o = i as u16;
    }
    // Descending contributions.
    order.sort_unstable_by(|a, b| {
        score(*b as usize)
            .total_cmp(&score(*a as usize))
            .then(a.cmp(b))
    });
    let nonzero = order
        .iter()
        .take_while(|&&i| score(i as usize) > 0.0)
        .count();
    if nonzero <= kept {
        select_largest(coeffs, norms, order, idx_out, val_out);
        return;
    }
    // The j largest are certain; τ = (the rest's sum) / (K − j) for the smallest j at which
    // the (j+1)-th is below τ.
    let mut rest: f64 = order[..nonzero].iter().map(|&i| score(i as usize)).sum();
    let mut certain = 0;
    let tau = loop {
        let t = rest / (kept - certain) as f64;
        if certain + 1 == kept || score(order[certain] as usize) < t {
            break t;
        }
        rest -= score(order[certain] as usize);
        certain += 1;
    };
    let mut slot = 0;
    for &i in &order[..certain] {
        idx_out[slot] = i;
        val_out[slot] = coeffs[i as usize] as f32;
        slot += 1;
    }
    // Systematic sampling of the rest in index order: K − j points u, u + 1, … over their
    // cumulated probabilities s_i / τ (each ≤ 1, so each is met at most once).
    let uncertain = &mut order[certain..nonzero];
    uncertain.sort_unstable();
    let (mut cum, mut next) = (0.0, u);
    for &i in uncertain.iter() {
        let p = score(i as usize) / tau;
        cum += p;
        if cum > next && slot < kept {
            idx_out[slot] = i;
            val_out[slot] = (coeffs[i as usize] / p) as f32;
            slot += 1;
            next += 1.0;
        }
    }
    // Rounding can leave the last point just past the end: the last coefficient takes it.
    if slot < kept {
        let i = *uncertain
            .last()
            .expect("more non-zero contributions than slots");
        if idx_out[..slot].last() != Some(&i) {
            let p = score(i as usize) / tau;
            idx_out[slot] = i;
            val_out[slot] = (coeffs[i as usize] / p) as f32;
            slot += 1;
        }
    }
    for t in slot..kept {
        // Unreachable but for rounding: harmless zero slots, on an index not used yet.
        let free = (0..coeffs.len() as u16)
            .find(|c| !idx_out[..t].contains(c))
            .unwrap_or(0);
        idx_out[t] = free;
        val_out[t] = 0.0;
    }
    // Indices ascending (the certain ones came first, by contribution): an insertion sort of
    // the K pairs in place, no allocation per photon.
    for t in 1..kept {
        let mut u = t;
        while u > 0 && idx_out[u - 1] > idx_out[u] {
            idx_out.swap(u - 1, u);
            val_out.swap(u - 1, u);
            u -= 1;
        }
    }
}

/// Photons compressed per parallel task.
const CHUNK: usize = 1024;

impl PhotonMap {
    /// Builds the map of `batch` with spectra stored as `compression` says.
    ///
    /// The photons are permuted into the kd-tree's order ([`PhotonMap::build_with_order`]
    /// returns the permutation); the spectra are compressed on all cores, deterministically.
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
    /// assert!(out.iter().all(|v| (v - expected).abs() < 1e-3 * expected));
    /// ```
    ///
    /// # Errors
    /// [`PhotonError::BadRatio`] for a rate outside [0, 100), [`PhotonError::Plan`] when the
    /// basis is unknown, [`PhotonError::TooMany`] past 2³² − 1 photons.
    pub fn build(
        batch: &PhotonBatch,
        compression: &SpectralCompression,
    ) -> Result<PhotonMap, PhotonError> {
        Ok(PhotonMap::build_with_order(batch, compression)?.0)
    }

    /// [`PhotonMap::build`], with the permutation: photon `s` of the map (its slot in tree
    /// order) is photon `order[s]` of the batch.
    ///
    /// # Errors
    /// As [`PhotonMap::build`].
    pub fn build_with_order(
        batch: &PhotonBatch,
        compression: &SpectralCompression,
    ) -> Result<(PhotonMap, Vec<u32>), PhotonError> {
        let tau = compression.ratio_percent;
        if !(0.0..100.0).contains(&tau) {
            return Err(PhotonError::BadRatio(tau));
        }
        let n = batch.n_samples;
        let len = batch.len();
        if len >= u32::MAX as usize {
            return Err(PhotonError::TooMany(len));
        }
        let plan = if tau == 0.0 {
            None
        } else if compression.basis == AUTO_BASIS {
            Some(auto_plan(
                batch,
                compression.mode,
                compression.kept_count(n),
            )?)
        } else {
            let level = compression
                .level
                .min(crate::wavelet::dwt::deepest_level(n.max(1)));
            Some(Planner::global().plan(&compression.basis, compression.mode, n, level)?)
        };
        let (tree, order) = KdTree::build(&batch.positions);
        let dirs: Vec<u16> = order
            .iter()
            .map(|&i| encode_oct(batch.wi[i as usize]))
            .collect();
        let storage = match plan {
            None => {
                let mut samples = Vec::with_capacity(len * n);
                for &i in &order {
                    samples.extend(batch.power(i as usize).iter().map(|v| *v as f32));
                }
                Storage::Dense { samples }
            }
            Some(plan) => sparse_storage(
                batch,
                &order,
                plan,
                compression.kept_count(n),
                compression.selection,
            ),
        };
        Ok((
            PhotonMap {
                n_samples: n,
                tree,
                dirs,
                storage,
                ratio_percent: tau,
            },
            order,
        ))
    }

    /// Number of photons.
    #[must_use]
    pub fn len(&self) -> usize {
        self.dirs.len()
    }

    /// True for a map without photons.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.dirs.is_empty()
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
            Storage::Dense { .. } => self.n_samples,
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
            Storage::Dense { .. } => None,
            Storage::Sparse { plan, .. } => Some(plan),
        }
    }

    /// The coefficient codec of a sparse map (`None` when dense).
    #[must_use]
    pub fn codec(&self) -> Option<&CoeffCodec> {
        match &self.storage {
            Storage::Dense { .. } => None,
            Storage::Sparse { codec, .. } => Some(codec),
        }
    }

    /// Bytes of the map, by part (what its arrays hold).
    #[must_use]
    pub fn memory(&self) -> MemoryUse {
        MemoryUse {
            tree_bytes: self.tree.bytes(),
            record_bytes: self.dirs.len() * 2,
            spectra_bytes: match &self.storage {
                Storage::Dense { samples } => samples.len() * 4,
                Storage::Sparse { codes, .. } => codes.len() * 2,
            },
        }
    }

    /// Photon `s`'s position as stored (quantised to the tree's grid).
    ///
    /// # Panics
    /// If `s` is out of range.
    #[must_use]
    pub fn position(&self, s: usize) -> Vec3 {
        self.tree.position(s)
    }

    /// Metres per step of the position grid (half of it is the largest position error).
    #[must_use]
    pub fn position_step(&self) -> f32 {
        self.tree.step()
    }

    /// Photon `s`'s incoming direction as stored (octahedral, 8 bits per coordinate).
    ///
    /// # Panics
    /// If `s` is out of range.
    #[must_use]
    pub fn wi(&self, s: usize) -> Vec3 {
        decode_oct(self.dirs[s])
    }

    /// Photon `s`'s spectrum as stored, reconstructed (no clamping), into `out` (`n` values).
    ///
    /// # Panics
    /// If `s` is out of range or `out` has the wrong length.
    pub fn spectrum_into(&self, s: usize, out: &mut [f64]) {
        assert_eq!(out.len(), self.n_samples, "spectrum length");
        match &self.storage {
            Storage::Dense { samples } => {
                let n = self.n_samples;
                for (o, v) in out.iter_mut().zip(&samples[s * n..(s + 1) * n]) {
                    *o = f64::from(*v);
                }
            }
            Storage::Sparse { plan, .. } => {
                let mut coeffs = vec![0.0; plan.coeff_len()];
                self.add_coefficients(s, &mut coeffs);
                plan.synthesize_with_scratch(&coeffs, out, &mut vec![0.0; plan.scratch_len()]);
            }
        }
    }

    /// Photon `s`'s kept coefficients as stored (index in wavedec order, decoded value),
    /// indices ascending; empty when dense.
    ///
    /// # Panics
    /// If `s` is out of range.
    #[must_use]
    pub fn coefficients(&self, s: usize) -> Vec<(usize, f32)> {
        match &self.storage {
            Storage::Dense { .. } => Vec::new(),
            Storage::Sparse {
                kept, codec, codes, ..
            } => {
                let w = codec.words();
                codes[s * kept * w..(s + 1) * kept * w]
                    .chunks_exact(w)
                    .map(|c| codec.decode(c))
                    .collect()
            }
        }
    }

    /// Adds photon `s`'s sparse coefficients into `acc` (a sparse map only).
    fn add_coefficients(&self, s: usize, acc: &mut [f64]) {
        if let Storage::Sparse {
            kept, codec, codes, ..
        } = &self.storage
        {
            let words = kept * codec.words();
            codec.add(&codes[s * words..(s + 1) * words], acc);
        }
    }

    /// The k photons nearest `position` by their stored positions, as (slot in map order,
    /// squared distance in m²), in no particular order. Fewer when the map is smaller.
    #[must_use]
    pub fn k_nearest(&self, position: DVec3, k: usize) -> Vec<(usize, f32)> {
        let mut heap = KnnHeap::default();
        self.tree.nearest(position.as_vec3(), k, &mut heap);
        let s2 = self.tree.step() * self.tree.step();
        heap.found()
            .map(|c| (c.slot as usize, c.dist_sq * s2))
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
            Storage::Dense { samples } => {
                let n = self.n_samples;
                for s in ids {
                    used += 1;
                    for (o, v) in out.iter_mut().zip(&samples[s * n..(s + 1) * n]) {
                        *o += f64::from(*v);
                    }
                }
            }
            Storage::Sparse {
                plan,
                kept,
                codec,
                codes,
            } => {
                let (m, kept) = (plan.coeff_len(), *kept);
                scratch.coeffs.clear();
                scratch.coeffs.resize(m, 0.0);
                scratch.synth.resize(plan.scratch_len(), 0.0);
                let words = kept * codec.words();
                if codec.wide {
                    for s in ids {
                        used += 1;
                        codec.add(&codes[s * words..(s + 1) * words], &mut scratch.coeffs);
                    }
                } else {
                    // Narrow codes index at most 128 coefficients: a fixed accumulator of that
                    // many needs no bounds check per addition.
                    scratch.coeffs.resize(NARROW_COEFFS, 0.0);
                    let acc: &mut [f64; NARROW_COEFFS] = (&mut scratch.coeffs[..NARROW_COEFFS])
                        .try_into()
                        .expect("room for every narrow index");
                    // A fixed count of codes per photon unrolls the inner loop and checks
                    // each record's bounds once.
                    used = match kept {
                        1 => codec.add_narrow_records::<1>(codes, ids, acc),
                        2 => codec.add_narrow_records::<2>(codes, ids, acc),
                        3 => codec.add_narrow_records::<3>(codes, ids, acc),
                        4 => codec.add_narrow_records::<4>(codes, ids, acc),
                        _ => {
                            let mut used = 0;
                            for s in ids {
                                used += 1;
                                codec.add_narrow(&codes[s * kept..(s + 1) * kept], acc);
                            }
                            used
                        }
                    };
                }
                plan.synthesize_with_scratch(&scratch.coeffs[..m], out, &mut scratch.synth);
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
        if self.is_empty() {
            return None;
        }
        let t0 = Instant::now();
        let mut heap = std::mem::take(&mut scratch.heap);
        self.tree
            .nearest(query.position.as_vec3(), query.k, &mut heap);
        let t1 = Instant::now();
        let step = f64::from(self.tree.step());
        let radius_sq = f64::from(heap.kth_dist_sq()) * step * step;
        // The photons from the front of the receiver, compacted without a branch (whether a
        // neighbour lies on the receiver's side is unpredictable near edges), then summed.
        let mut ids = std::mem::take(&mut scratch.ids);
        ids.clear();
        match query.normal.map(|n| n.as_vec3()) {
            None => ids.extend(heap.found().map(|c| c.slot)),
            Some(n) => {
                ids.resize(heap.len(), 0);
                let mut m = 0;
                for c in heap.found() {
                    ids[m] = c.slot;
                    m += usize::from(
                        decode_oct_unnormalized(self.dirs[c.slot as usize]).dot(n) > 0.0,
                    );
                }
                ids.truncate(m);
            }
        }
        let used = self.sum_spectra(ids.iter().map(|&s| s as usize), scratch, out);
        scratch.ids = ids;
        scratch.heap = heap;
        let area = std::f64::consts::PI * radius_sq;
        Some(finish_gather(area, radius_sq, used, [t0, t1], scratch, out))
    }
}

/// The end of a gather: `out` divided by the kernel's `size` (area or volume; zero when it is
/// zero) and clamped at zero, the time since `t[0]` (k-nearest search until `t[1]`) added to
/// the scratch's timing.
fn finish_gather(
    size: f64,
    radius_sq: f64,
    used: usize,
    t: [Instant; 2],
    scratch: &mut GatherScratch,
    out: &mut [f64],
) -> GatherStats {
    let scale = if size > 0.0 { 1.0 / size } else { 0.0 };
    for o in out.iter_mut() {
        *o = (*o * scale).max(0.0);
    }
    let t2 = Instant::now();
    scratch.timing.queries += 1;
    scratch.timing.knn_secs += (t[1] - t[0]).as_secs_f64();
    scratch.timing.accumulate_secs += (t2 - t[1]).as_secs_f64();
    GatherStats { radius_sq, used }
}

impl PhotonMap {
    /// The in-scattering estimate at a point of a medium, for light leaving along `-view`
    /// (`view` the unit direction the camera ray travels):
    /// `S(λ) = Σ_p p(μ_p, λ) Φ_p(λ) / (4/3 π r³)` over the `k` nearest photons (every one, there
    /// is no receiver side), `r` the distance to the k-th, `μ_p = wi_p · view` the cosine
    /// between photon p's direction of travel (−wi_p) and the light's (−view), into `out` (`n`
    /// values), negative reconstructed values clamped to 0. A map of photons stored at
    /// scattering events with the weights of [`crate::render::medium::MediumModel::fly`]
    /// (which include σ_s) estimates σ_s(λ) · ∫ p L dω this way (DESIGN §5, "photons in
    /// media"). Returns `None` (and zeros) when the map is empty.
    ///
    /// # Panics
    /// If `out` does not have [`PhotonMap::n_samples`] values or `k == 0`.
    pub fn gather_volume_with_scratch(
        &self,
        position: DVec3,
        view: DVec3,
        k: usize,
        phase: VolumePhase<'_>,
        scratch: &mut GatherScratch,
        out: &mut [f64],
    ) -> Option<GatherStats> {
        assert_eq!(out.len(), self.n_samples, "estimate length");
        assert!(k > 0, "k must be at least 1");
        out.fill(0.0);
        if self.is_empty() {
            return None;
        }
        let t0 = Instant::now();
        let mut heap = std::mem::take(&mut scratch.heap);
        self.tree.nearest(position.as_vec3(), k, &mut heap);
        let t1 = Instant::now();
        let step = f64::from(self.tree.step());
        let radius_sq = f64::from(heap.kth_dist_sq()) * step * step;
        let n = self.n_samples;
        let mu =
            |s: usize| f64::from(decode_oct(self.dirs[s]).dot(view.as_vec3())).clamp(-1.0, 1.0);
        let mut used = 0;
        match (phase, &self.storage) {
            (VolumePhase::Grey(p), Storage::Dense { samples }) => {
                for c in heap.found() {
                    let s = c.slot as usize;
                    let w = p(mu(s));
                    for (o, v) in out.iter_mut().zip(&samples[s * n..(s + 1) * n]) {
                        *o += w * f64::from(*v);
                    }
                    used += 1;
                }
            }
            (
                VolumePhase::Grey(p),
                Storage::Sparse {
                    plan,
                    kept,
                    codec,
                    codes,
                },
            ) => {
                scratch.coeffs.clear();
                scratch.coeffs.resize(plan.coeff_len(), 0.0);
                scratch.synth.resize(plan.scratch_len(), 0.0);
                let words = kept * codec.words();
                for c in heap.found() {
                    let s = c.slot as usize;
                    codec.add_scaled(
                        &codes[s * words..(s + 1) * words],
                        p(mu(s)),
                        &mut scratch.coeffs,
                    );
                    used += 1;
                }
                plan.synthesize_with_scratch(&scratch.coeffs, out, &mut scratch.synth);
            }
            (VolumePhase::Spectral(p), storage) => {
                scratch.weights.resize(n, 0.0);
                scratch.photon.resize(n, 0.0);
                for c in heap.found() {
                    let s = c.slot as usize;
                    p(mu(s), &mut scratch.weights);
                    match storage {
                        Storage::Dense { samples } => {
                            for (o, v) in scratch.photon.iter_mut().zip(&samples[s * n..]) {
                                *o = f64::from(*v);
                            }
                        }
                        Storage::Sparse {
                            plan,
                            kept,
                            codec,
                            codes,
                        } => {
                            // Sample j is row j of the transposed atoms dotted with the kept
                            // coefficients: a few products per sample, no synthesis.
                            let (m, words) = (plan.coeff_len(), kept * codec.words());
                            let rows = plan.atoms_by_sample();
                            scratch.photon.fill(0.0);
                            for cw in codes[s * words..(s + 1) * words].chunks_exact(codec.words())
                            {
                                let (i, v) = codec.decode(cw);
                                for (j, o) in scratch.photon.iter_mut().enumerate() {
                                    *o += f64::from(v) * rows[j * m + i];
                                }
                            }
                        }
                    }
                    for ((o, w), v) in out.iter_mut().zip(&scratch.weights).zip(&scratch.photon) {
                        *o += w * v;
                    }
                    used += 1;
                }
            }
        }
        scratch.heap = heap;
        let volume = 4.0 / 3.0 * std::f64::consts::PI * radius_sq * radius_sq.sqrt();
        Some(finish_gather(
            volume,
            radius_sq,
            used,
            [t0, t1],
            scratch,
            out,
        ))
    }
}

/// The basis name that asks [`PhotonMap::build`] to choose the plan from the photons
/// ([`auto_plan`]).
pub const AUTO_BASIS: &str = "auto";

/// Photons the automatic choice of plan tries every candidate on.
const AUTO_SAMPLE: usize = 256;

/// The plan for the photon spectra of `batch` at `kept` coefficients: every basis (except
/// `dmey`) at every level from 1 to the deepest its filter allows, in boundary mode `mode`,
/// is tried on [`AUTO_SAMPLE`] photons spread evenly over the batch, each keeping its `kept`
/// coefficients of largest contribution (the map's own selection), and the plan with the
/// lowest total error wins (ties to the earlier candidate in the registry's order). The error
/// of a reconstruction is the squared CIE 1931 XYZ of its difference from the spectrum when
/// the batch knows its grid (what a render sees), the squared L2 difference otherwise.
/// Spectral L2 alone is a poor guide here: on the Cornell box at 10 nm it prefers Haar, whose
/// render is further from the uncompressed one than sym4's. Neither criterion is the image's:
/// at 10 nm the XYZ one picks coif1 at 3 levels (mean ΔE2000 1.07 at 90 %), where bior2.2 at
/// 4 levels renders at 0.67 (DESIGN §5).
///
/// # Errors
/// [`PlanError`] when a plan cannot be made (an empty grid).
fn auto_plan(batch: &PhotonBatch, mode: Mode, kept: usize) -> Result<Arc<Plan>, PlanError> {
    let n = batch.n_samples;
    // x̄, ȳ, z̄ at the grid's samples.
    let cmf: Option<Vec<[f64; 3]>> = batch.grid.map(|g| {
        let o =
            crate::spectrum::cie::observer(crate::spectrum::cie::ObserverKind::Cie1931TwoDegree);
        (0..g.len)
            .map(|i| {
                let l = g.start_nm + g.step_nm * i as f64;
                [o.x_bar.at(l), o.y_bar.at(l), o.z_bar.at(l)]
            })
            .collect()
    });
    let stride = batch.len().div_ceil(AUTO_SAMPLE).max(1);
    let sample: Vec<&[f64]> = (0..batch.len())
        .step_by(stride)
        .map(|i| batch.power(i))
        .collect();
    let deepest = crate::wavelet::dwt::deepest_level(n.max(1)).max(1);
    let mut candidates = Vec::new();
    for b in crate::wavelet::all_bases()
        .iter()
        .filter(|b| b.name != "dmey")
    {
        for level in 1..=b.max_level(n).clamp(1, deepest) {
            candidates.push(Planner::global().plan(&b.name, mode, n, level)?);
        }
    }
    let errors: Vec<f64> = candidates
        .par_iter()
        .map(|plan| {
            let m = plan.coeff_len();
            let (mut coeffs, mut scratch, mut rank) =
                (vec![0.0; m], vec![0.0; plan.scratch_len()], vec![0u16; m]);
            let k = kept.min(m);
            let (mut idx, mut val) = (vec![0u16; k], vec![0.0f32; k]);
            let mut sparse = vec![0.0; m];
            let mut recon = vec![0.0; n];
            let mut err = 0.0;
            for x in &sample {
                plan.analyze_with_scratch(x, &mut coeffs, &mut scratch);
                select_largest(&coeffs, plan.atom_norms(), &mut rank, &mut idx, &mut val);
                sparse.fill(0.0);
                for (&i, &v) in idx.iter().zip(&val) {
                    sparse[i as usize] = f64::from(v);
                }
                plan.synthesize_with_scratch(&sparse, &mut recon, &mut scratch);
                err += match &cmf {
                    Some(cmf) => {
                        let mut e = [0.0; 3];
                        for ((a, b), w) in x.iter().zip(&recon).zip(cmf) {
                            for c in 0..3 {
                                e[c] += (a - b) * w[c];
                            }
                        }
                        e.iter().map(|v| v * v).sum::<f64>()
                    }
                    None => x
                        .iter()
                        .zip(&recon)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>(),
                };
            }
            err
        })
        .collect();
    let best = errors
        .iter()
        .enumerate()
        .fold(None::<(usize, f64)>, |best, (i, &e)| match best {
            Some((_, b)) if b <= e => best,
            _ => Some((i, e)),
        })
        .map_or(0, |(i, _)| i);
    candidates.into_iter().nth(best).ok_or(PlanError::Empty)
}

/// The sparse spectra of the photons of `batch` in tree `order`: each analysed with `plan`,
/// its `kept` largest-contribution coefficients coded with one codec for the whole map.
fn sparse_storage(
    batch: &PhotonBatch,
    order: &[u32],
    plan: Arc<Plan>,
    kept: usize,
    selection: Selection,
) -> Storage {
    let m = plan.coeff_len();
    let kept = kept.min(m);
    // Pass 1, in parallel chunks: every photon's kept (index, value) pairs.
    let mut idx = vec![0u16; order.len() * kept];
    let mut val = vec![0.0f32; order.len() * kept];
    idx.par_chunks_mut(kept * CHUNK)
        .zip(val.par_chunks_mut(kept * CHUNK))
        .enumerate()
        .for_each(|(c, (ic, vc))| {
            let (mut coeffs, mut scratch, mut rank) =
                (vec![0.0; m], vec![0.0; plan.scratch_len()], vec![0u16; m]);
            for (j, (i_out, v_out)) in ic
                .chunks_exact_mut(kept)
                .zip(vc.chunks_exact_mut(kept))
                .enumerate()
            {
                let i = order[c * CHUNK + j] as usize;
                plan.analyze_with_scratch(batch.power(i), &mut coeffs, &mut scratch);
                match selection {
                    Selection::Largest => {
                        select_largest(&coeffs, plan.atom_norms(), &mut rank, i_out, v_out);
                    }
                    Selection::Unbiased => {
                        // A draw of its own per photon (slot numbers past the codes').
                        let u = rounding_draw(c * CHUNK + j, usize::from(u16::MAX) + 1);
                        let norms = plan.atom_norms();
                        select_unbiased(&coeffs, norms, u, &mut rank, i_out, v_out);
                    }
                }
            }
        });
    // Pass 2: the codes, against the largest kept magnitude.
    let top = val.iter().fold(0.0f64, |m, v| m.max(f64::from(v.abs())));
    let codec = CoeffCodec::new(m, top);
    let w = codec.words();
    let mut codes = vec![0u16; order.len() * kept * w];
    codes
        .par_chunks_mut(kept * w * CHUNK)
        .enumerate()
        .for_each(|(c, chunk)| {
            for (j, rec) in chunk.chunks_exact_mut(kept * w).enumerate() {
                let s = c * CHUNK + j;
                for (t, code) in rec.chunks_exact_mut(w).enumerate() {
                    let e = s * kept + t;
                    codec.encode(idx[e], f64::from(val[e]), rounding_draw(s, t), code);
                }
            }
        });
    Storage::Sparse {
        plan,
        kept,
        codec,
        codes,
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

    /// Unbiased selection against its definition, on coefficients of many sizes: exactly K
    /// distinct indices, ascending; the coefficients at or above τ kept as they are; and the
    /// mean of the stored vectors over 20,000 draws equal to the coefficients (each one's
    /// standard error allowed 5 times), where keeping the largest would be off by the
    /// dropped ones.
    #[test]
    fn unbiased_selection_keeps_k_and_is_right_on_average() {
        let mut rng = Pcg64::seed_from_u64(5);
        let m = 24;
        for kept in [1, 3, 4, 8] {
            let coeffs: Vec<f64> = (0..m)
                .map(|i| rng.random_range(-1.0..1.0) * (-(i as f64) / 6.0).exp())
                .collect();
            let norms: Vec<f64> = (0..m).map(|i| 1.0 + 0.1 * (i % 3) as f64).collect();
            let (mut order, mut idx, mut val) = (vec![0u16; m], vec![0u16; kept], vec![0f32; kept]);
            let draws = 20_000;
            let (mut sum, mut sum_sq) = (vec![0.0; m], vec![0.0; m]);
            for d in 0..draws {
                let u = (d as f64 + 0.5) / draws as f64;
                select_unbiased(&coeffs, &norms, u, &mut order, &mut idx, &mut val);
                assert!(idx.windows(2).all(|w| w[0] < w[1]), "{idx:?}");
                let mut x = vec![0.0; m];
                for (&i, &v) in idx.iter().zip(&val) {
                    x[usize::from(i)] = f64::from(v);
                }
                for i in 0..m {
                    sum[i] += x[i];
                    sum_sq[i] += x[i] * x[i];
                }
            }
            for i in 0..m {
                let mean = sum[i] / draws as f64;
                let var = (sum_sq[i] / draws as f64 - mean * mean).max(0.0);
                let se = (var / draws as f64).sqrt();
                assert!(
                    (mean - coeffs[i]).abs() <= 5.0 * se + 1e-6 * coeffs[i].abs().max(1e-3),
                    "K = {kept}, coefficient {i}: mean {mean} vs {} (se {se})",
                    coeffs[i]
                );
            }
        }
        // Fewer non-zero coefficients than slots: all kept as they are.
        let coeffs = [0.0, 2.0, 0.0, -1.0, 0.0, 0.0];
        let (mut order, mut idx, mut val) = (vec![0u16; 6], vec![0u16; 3], vec![0f32; 3]);
        select_unbiased(&coeffs, &[1.0; 6], 0.3, &mut order, &mut idx, &mut val);
        let got: Vec<(u16, f32)> = idx.iter().copied().zip(val.iter().copied()).collect();
        assert!(
            got.contains(&(1, 2.0)) && got.contains(&(3, -1.0)),
            "{got:?}"
        );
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
        // The chord length ≈ the angle; 8-bit octahedral steps are 2/255 wide in the
        // octahedral square: 0.016 rad (0.9°) at worst on the sphere.
        assert!(worst < 0.02, "worst chord {worst}");
    }

    /// The branch-free fold of the decode equals the folding written out with a branch, for
    /// every one of the 65,536 codes.
    #[test]
    fn octahedral_decode_matches_the_branching_fold() {
        for e in 0..=u16::MAX {
            let p = Vec2::new(f32::from(e & 0xff), f32::from(e >> 8)) * (2.0 / 255.0) - Vec2::ONE;
            let z = 1.0 - p.x.abs() - p.y.abs();
            let (x, y) = if z < 0.0 {
                ((1.0 - p.y.abs()) * sign(p.x), (1.0 - p.x.abs()) * sign(p.y))
            } else {
                (p.x, p.y)
            };
            let got = decode_oct_unnormalized(e);
            assert!(
                (got - Vec3::new(x, y, z)).abs().max_element() < 1e-6,
                "code {e}: {got}"
            );
        }
    }

    /// Every coded value is within one level spacing of the value, the sign is kept, the
    /// index is exact, and the stochastic rounding is unbiased: the mean of many codings of
    /// one value is the value.
    #[test]
    fn coefficient_codes_round_within_a_level_and_without_bias() {
        let mut rng = Pcg64::seed_from_u64(12);
        for (coeff_len, index_bits, wide) in [
            (41, 6, false),
            (64, 6, false),
            (86, 7, false),
            (300, 9, true),
        ] {
            let codec = CoeffCodec::new(coeff_len, 3.0);
            assert_eq!((codec.index_bits, codec.wide), (index_bits, wide));
            let rel = codec.max_relative_error();
            let mut words = [0u16; 2];
            for t in 0..4000 {
                let index = rng.random_range(0..coeff_len) as u16;
                let v: f64 = rng.random_range(-3.0..3.0) * (-rng.random_range(0.0..12.0f64)).exp2();
                codec.encode(index, v, rounding_draw(t, 0), &mut words);
                let (j, got) = codec.decode(&words);
                assert_eq!(j, index as usize);
                let got = f64::from(got);
                // Below the lowest level, between zero and it.
                let floor = codec.floor();
                let tol = if v.abs() >= floor {
                    rel * v.abs() * (1.0 + 1e-6)
                } else {
                    floor
                };
                assert!((got - v).abs() <= tol, "{v} → {got}");
                assert!(got == 0.0 || got.signum() == v.signum());
            }
            // Unbiased: a value between two levels, coded with 20,000 draws.
            let v = -0.37;
            let mean = (0..20_000)
                .map(|t| {
                    codec.encode(1, v, rounding_draw(t, 3), &mut words);
                    f64::from(codec.decode(&words).1)
                })
                .sum::<f64>()
                / 20_000.0;
            assert!(
                (mean - v).abs() < 0.02 * rel * v.abs() + 1e-6,
                "{mean} vs {v}"
            );
        }
        // 10 bits of value for the ≤ 64 coefficients of a 10 nm grid: 511 levels over 20
        // octaves, 2.7 % between levels.
        let c = CoeffCodec::new(41, 1.0);
        assert!((c.max_relative_error() - (LOG_RANGE / 510.0).exp2() + 1.0).abs() < 1e-12);
        assert!(c.max_relative_error() < 0.028);
    }

    /// The automatic plan has the lowest summed error over its sample among the candidates,
    /// by an independent count: the library's own N-term compression of each sampled
    /// spectrum, for every basis and level (L2 here: the batch has no grid).
    #[test]
    fn the_automatic_plan_is_the_best_candidate_on_its_sample() {
        let batch = random_batch(21, 3000, 41);
        let kept = 4;
        let chosen = auto_plan(&batch, Mode::Periodization, kept).unwrap();
        let stride = batch.len().div_ceil(AUTO_SAMPLE);
        let error = |plan: &Arc<Plan>| -> f64 {
            (0..batch.len())
                .step_by(stride)
                .map(|i| {
                    let x = batch.power(i);
                    let r = compress(plan, x, Target::Keep(kept)).reconstruct();
                    x.iter()
                        .zip(&r)
                        .map(|(a, b)| (a - b) * (a - b))
                        .sum::<f64>()
                })
                .sum()
        };
        let best = error(&chosen);
        for name in ["haar", "db2", "sym4", "coif1", "bior2.2", "rbio2.2"] {
            for level in 1..=3 {
                let p = Planner::global()
                    .plan(name, Mode::Periodization, 41, level)
                    .unwrap();
                // f32 values in the map's selection: a relative 1e-6 of slack.
                assert!(
                    best <= error(&p) * (1.0 + 1e-6),
                    "{name} L{level} beats the choice"
                );
            }
        }
        // A photon map built with it stores that plan.
        let c = SpectralCompression {
            basis: AUTO_BASIS.into(),
            ..SpectralCompression::at_ratio(90.0)
        };
        let map = PhotonMap::build(&batch, &c).unwrap();
        let p = map.plan().unwrap();
        assert_eq!(
            (p.basis_name(), p.level()),
            (chosen.basis_name(), chosen.level())
        );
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
