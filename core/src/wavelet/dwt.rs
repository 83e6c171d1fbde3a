//! The 1D discrete wavelet transform: single- and multi-level analysis and synthesis of any
//! length n ≥ 1 with an explicit boundary mode, in PyWavelets' coefficient conventions.
//!
//! A [`Plan`] fixes basis, mode, length and level; it knows the coefficient layout
//! (`[cA_L, cD_L, cD_(L-1), …, cD_1]`, the order of `pywt.wavedec`) and, on demand, the norm of
//! every synthesis atom (what dropping one coefficient costs in L2). [`Planner`] caches plans
//! behind `Arc`.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

use super::basis::{Basis, basis};

/// How the signal is extended past its ends: PyWavelets' nine modes (`pywt.Modes.modes`),
/// with its names and coefficient conventions. Every mode but [`Mode::Periodization`] is
/// expansive (⌊(n+F−1)/2⌋ coefficients per band) and differs only in the analysis'
/// extension; their synthesis is one and the same "valid" up-sampling convolution, exact for
/// any extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// Periodic extension with ⌈n/2⌉ coefficients per band (non-expansive; an odd-length
    /// signal is first padded by repeating its last sample). With an orthogonal basis the
    /// transform is orthonormal.
    Periodization,
    /// Half-sample symmetric extension (`… x1 x0 | x0 x1 … xn−1 | xn−1 xn−2 …`).
    Symmetric,
    /// Zero padding.
    Zero,
    /// The edge samples repeated (`… x0 x0 | x0 … xn−1 | xn−1 xn−1 …`).
    Constant,
    /// Periodic with period n (`… xn−1 | x0 … xn−1 | x0 …`), expansive unlike periodization.
    Periodic,
    /// First-derivative extrapolation from the two edge samples (constant for n = 1).
    Smooth,
    /// Whole-sample symmetric extension (`… x2 x1 | x0 x1 … xn−1 | xn−2 …`).
    Reflect,
    /// Half-sample antisymmetric extension (`… −x1 −x0 | x0 … xn−1 | −xn−1 …`).
    Antisymmetric,
    /// Whole-sample antisymmetric extension: the signal turned 180° about each end sample
    /// (`x−k = 2x0 − xk`), continued with the edge offset at every further period.
    Antireflect,
}

impl Mode {
    /// Every mode, for searches, in `pywt.Modes.modes` order but periodization first.
    pub const ALL: [Mode; 9] = [
        Mode::Periodization,
        Mode::Symmetric,
        Mode::Zero,
        Mode::Constant,
        Mode::Periodic,
        Mode::Smooth,
        Mode::Reflect,
        Mode::Antisymmetric,
        Mode::Antireflect,
    ];

    /// The PyWavelets name of the mode.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Mode::Periodization => "periodization",
            Mode::Symmetric => "symmetric",
            Mode::Zero => "zero",
            Mode::Constant => "constant",
            Mode::Periodic => "periodic",
            Mode::Smooth => "smooth",
            Mode::Reflect => "reflect",
            Mode::Antisymmetric => "antisymmetric",
            Mode::Antireflect => "antireflect",
        }
    }

    /// Parses a PyWavelets mode name or its old short form (`per`, `sym`, `zpd`, `cpd`,
    /// `ppd`, `sp1`).
    #[must_use]
    pub fn parse(s: &str) -> Option<Mode> {
        let short = match s {
            "per" => Some(Mode::Periodization),
            "sym" => Some(Mode::Symmetric),
            "zpd" => Some(Mode::Zero),
            "cpd" => Some(Mode::Constant),
            "ppd" => Some(Mode::Periodic),
            "sp1" => Some(Mode::Smooth),
            _ => None,
        };
        short.or_else(|| Mode::ALL.into_iter().find(|m| m.name() == s))
    }

    /// Number of coefficients per band of one analysis step of a length-`n` signal with a
    /// length-`f` filter.
    #[must_use]
    pub fn band_len(self, n: usize, f: usize) -> usize {
        match self {
            Mode::Periodization => n.div_ceil(2),
            _ => (n + f - 1) / 2,
        }
    }

    /// How many analysis steps of a length-`n` signal with a length-`f` filter still shrink
    /// the approximation band: the deepest level that is worth searching. Past it a symmetric
    /// or zero-padded transform goes on forever at ⌊(n+F−1)/2⌋ = F − 1 coefficients, so
    /// this, not PyWavelets' `dwt_max_level` (the last level free of boundary effects), is
    /// where a best-basis search stops. Never deeper than [`deepest_level`]`(n)`.
    #[must_use]
    pub fn shrinking_levels(self, n: usize, f: usize) -> usize {
        let mut len = n;
        let mut levels = 0;
        loop {
            let next = self.band_len(len, f);
            if next >= len {
                return levels;
            }
            len = next;
            levels += 1;
        }
    }
}

impl std::fmt::Display for Mode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Extended sample `x[i]` for `i` anywhere in ℤ under a non-periodization mode (n ≥ 1).
#[inline]
fn extended(x: &[f64], i: isize, mode: Mode) -> f64 {
    let n = x.len() as isize;
    if i >= 0 && i < n {
        return x[i as usize];
    }
    let (first, last) = (x[0], x[n as usize - 1]);
    match mode {
        Mode::Zero => 0.0,
        Mode::Constant => {
            if i < 0 {
                first
            } else {
                last
            }
        }
        Mode::Periodic => x[i.rem_euclid(n) as usize],
        Mode::Smooth => {
            if n == 1 {
                first
            } else if i < 0 {
                first + i as f64 * (x[1] - first)
            } else {
                last + (i - n + 1) as f64 * (last - x[n as usize - 2])
            }
        }
        Mode::Symmetric | Mode::Antisymmetric => {
            // Period 2n: x, then x reversed (negated when antisymmetric).
            let j = i.rem_euclid(2 * n);
            if j < n {
                x[j as usize]
            } else if mode == Mode::Symmetric {
                x[(2 * n - 1 - j) as usize]
            } else {
                -x[(2 * n - 1 - j) as usize]
            }
        }
        Mode::Reflect | Mode::Antireflect => {
            if n == 1 {
                return first;
            }
            // Period 2n − 2 about the end samples; antireflect adds 2(x[n−1] − x[0]) per
            // period and turns the reversed half about x[n−1].
            let p = 2 * n - 2;
            let j = i.rem_euclid(p);
            let periods = i.div_euclid(p) as f64;
            if mode == Mode::Reflect {
                if j < n {
                    x[j as usize]
                } else {
                    x[(p - j) as usize]
                }
            } else {
                let base = periods * 2.0 * (last - first);
                if j < n {
                    base + x[j as usize]
                } else {
                    base + 2.0 * last - x[(p - j) as usize]
                }
            }
        }
        Mode::Periodization => unreachable!("periodization is handled separately"),
    }
}

/// Scratch needed by [`dwt_step`] and [`idwt_step`] for signals of up to `n` samples and
/// filters of length `f`.
#[must_use]
pub fn step_scratch_len(n: usize, f: usize) -> usize {
    4 * (n / 2 + f + 4)
}

/// Fills `e` with the extended signal of one analysis step, so that output `o` of either
/// band is `Σ_k rev(filter)[k] · e[2o + k]`.
fn extend_for_analysis(x: &[f64], mode: Mode, f: usize, k: usize, e: &mut [f64]) {
    let n = x.len();
    let len = 2 * (k - 1) + f;
    match mode {
        Mode::Periodization => {
            // Period m (n rounded up to even; the pad sample repeats x[n-1]); e[t] is sample
            // (t − (F − 1 − F/2)) mod m.
            let m = 2 * k;
            let off = f - 1 - f / 2;
            let mut i = (m * f - off) % m;
            for slot in e[..len].iter_mut() {
                *slot = if i < n { x[i] } else { x[n - 1] };
                i += 1;
                if i == m {
                    i = 0;
                }
            }
        }
        _ => {
            // e[t] is the extended sample t − (F − 2).
            let off = f as isize - 2;
            let lo = (f - 2).min(len);
            for t in 0..lo {
                e[t] = extended(x, t as isize - off, mode);
            }
            let hi = (f - 2 + n).min(len);
            if hi > lo {
                e[lo..hi].copy_from_slice(&x[..hi - lo]);
            }
            for t in hi..len {
                e[t] = extended(x, t as isize - off, mode);
            }
        }
    }
}

/// One analysis step of `x` into `approx` and `detail` (each `mode.band_len(x.len(), F)`
/// long), in PyWavelets' conventions. `scratch` holds at least
/// [`step_scratch_len`]`(x.len(), F)` values. Polyphase form: each filter tap is one
/// vectorisable multiply-add over all outputs.
pub fn dwt_step(
    b: &Basis,
    mode: Mode,
    x: &[f64],
    approx: &mut [f64],
    detail: &mut [f64],
    scratch: &mut [f64],
) {
    let f = b.filter_len();
    let k = mode.band_len(x.len(), f);
    debug_assert!(approx.len() == k && detail.len() == k);
    let len = 2 * (k - 1) + f;
    let half = len.div_ceil(2);
    let (ext, rest) = scratch.split_at_mut(2 * half);
    extend_for_analysis(x, mode, f, k, ext);
    let (even, odd) = rest.split_at_mut(half);
    ext[len..2 * half].fill(0.0);
    for ((e, o), pair) in even.iter_mut().zip(odd.iter_mut()).zip(ext.chunks_exact(2)) {
        *e = pair[0];
        *o = pair[1];
    }
    approx.fill(0.0);
    detail.fill(0.0);
    let (lo, hi) = (&b.dec_lo, &b.dec_hi);
    for q in 0..f / 2 {
        // rev(filter)[2q] = filter[F − 1 − 2q] meets the even phase, [2q + 1] the odd one.
        let (l0, l1) = (lo[f - 1 - 2 * q], lo[f - 2 - 2 * q]);
        let (h0, h1) = (hi[f - 1 - 2 * q], hi[f - 2 - 2 * q]);
        if l0 == 0.0 && l1 == 0.0 && h0 == 0.0 && h1 == 0.0 {
            continue; // zero padding of biorthogonal banks
        }
        let e = &even[q..q + k];
        let o = &odd[q..q + k];
        for i in 0..k {
            approx[i] += l0 * e[i] + l1 * o[i];
            detail[i] += h0 * e[i] + h1 * o[i];
        }
    }
}

/// One synthesis step: reconstructs `out.len()` samples (the length of the signal that
/// [`dwt_step`] analysed) from `approx` and `detail`; `scratch` as for [`dwt_step`].
pub fn idwt_step(
    b: &Basis,
    mode: Mode,
    approx: &[f64],
    detail: &[f64],
    out: &mut [f64],
    scratch: &mut [f64],
) {
    let f = b.filter_len();
    let k = approx.len();
    let h = f / 2;
    let (lo, hi) = (&b.rec_lo, &b.rec_hi);
    match mode {
        Mode::Periodization => {
            // Transpose of the analysis: coefficient o with tap j lands on sample
            // (2o + j − (F − 1 − F/2)) mod m of the period m = 2k (the last of an odd-length
            // signal's period is its pad sample, dropped), into a period-long buffer: for the
            // common lengths with the filter length a constant and the samples a coefficient
            // touches in registers.
            let m = 2 * k;
            let period: &mut [f64] = if m == out.len() {
                out
            } else {
                &mut scratch[..m]
            };
            if f == 2 {
                // Two taps and no shift: every sample receives exactly one coefficient pair.
                for ((pair, &a), &d) in period.chunks_exact_mut(2).zip(approx).zip(detail) {
                    pair[0] = lo[0] * a + hi[0] * d;
                    pair[1] = lo[1] * a + hi[1] * d;
                }
                if m != out.len() {
                    let n = out.len();
                    out.copy_from_slice(&scratch[..n]);
                }
                return;
            }
            match f {
                4 => periodic_slide::<4>(lo, hi, approx, detail, period),
                6 => periodic_slide::<6>(lo, hi, approx, detail, period),
                8 => periodic_slide::<8>(lo, hi, approx, detail, period),
                10 => periodic_slide::<10>(lo, hi, approx, detail, period),
                12 => periodic_slide::<12>(lo, hi, approx, detail, period),
                _ => {
                    period.fill(0.0);
                    periodic_scatter_any(lo, hi, approx, detail, period);
                }
            }
            if m != out.len() {
                let n = out.len();
                out.copy_from_slice(&scratch[..n]);
            }
        }
        _ => {
            // PyWavelets' "valid" up-sampling convolution: out[2p + r] =
            // Σ_{q < F/2} f[2(F/2 − 1 − q) + r] · c[p + q]; every index is in range. With
            // the filter length a constant for the common lengths.
            match h {
                1 => valid_upsample::<1>(lo, hi, approx, detail, out),
                2 => valid_upsample::<2>(lo, hi, approx, detail, out),
                3 => valid_upsample::<3>(lo, hi, approx, detail, out),
                4 => valid_upsample::<4>(lo, hi, approx, detail, out),
                5 => valid_upsample::<5>(lo, hi, approx, detail, out),
                6 => valid_upsample::<6>(lo, hi, approx, detail, out),
                _ => valid_upsample_any(lo, hi, approx, detail, out, scratch),
            }
        }
    }
}

/// The "valid" up-sampling convolution of [`idwt_step`] for filters of length 2`H`: each
/// output pair from `H` approximation and detail coefficients, summed in the order of
/// [`valid_upsample_any`] (so both give the same bits).
#[inline]
fn valid_upsample<const H: usize>(
    lo: &[f64],
    hi: &[f64],
    approx: &[f64],
    detail: &[f64],
    out: &mut [f64],
) {
    let n = out.len();
    let (ne, no) = (n.div_ceil(2), n / 2);
    let tap = |f: &[f64], q: usize, r: usize| f[2 * (H - 1 - q) + r];
    let mut l = [[0.0; 2]; H];
    let mut g = [[0.0; 2]; H];
    for q in 0..H {
        l[q] = [tap(lo, q, 0), tap(lo, q, 1)];
        g[q] = [tap(hi, q, 0), tap(hi, q, 1)];
    }
    let (a, d) = (&approx[..ne + H - 1], &detail[..ne + H - 1]);
    for (p, pair) in out[..2 * no].chunks_exact_mut(2).enumerate() {
        let a: &[f64; H] = a[p..p + H].try_into().expect("H coefficients");
        let d: &[f64; H] = d[p..p + H].try_into().expect("H coefficients");
        let (mut e, mut o) = (0.0, 0.0);
        for q in 0..H {
            e += l[q][0] * a[q] + g[q][0] * d[q];
            o += l[q][1] * a[q] + g[q][1] * d[q];
        }
        pair[0] = e;
        pair[1] = o;
    }
    if ne > no {
        let p = no;
        let mut e = 0.0;
        for q in 0..H {
            e += l[q][0] * a[p + q] + g[q][0] * d[p + q];
        }
        out[2 * p] = e;
    }
}

/// [`valid_upsample`] for any filter length, through `scratch` (at least `out.len()`).
fn valid_upsample_any(
    lo: &[f64],
    hi: &[f64],
    approx: &[f64],
    detail: &[f64],
    out: &mut [f64],
    scratch: &mut [f64],
) {
    let h = lo.len() / 2;
    let n = out.len();
    let ne = n.div_ceil(2);
    let no = n / 2;
    let (ev, rest) = scratch.split_at_mut(ne);
    let od = &mut rest[..no];
    ev.fill(0.0);
    od.fill(0.0);
    for q in 0..h {
        let j = h - 1 - q;
        let (l0, l1, h0, h1) = (lo[2 * j], lo[2 * j + 1], hi[2 * j], hi[2 * j + 1]);
        let a = &approx[q..q + ne];
        let d = &detail[q..q + ne];
        for p in 0..ne {
            ev[p] += l0 * a[p] + h0 * d[p];
        }
        let a = &approx[q..q + no];
        let d = &detail[q..q + no];
        for p in 0..no {
            od[p] += l1 * a[p] + h1 * d[p];
        }
    }
    for p in 0..ne {
        out[2 * p] = ev[p];
    }
    for p in 0..no {
        out[2 * p + 1] = od[p];
    }
}

/// The periodization synthesis of [`idwt_step`] for filters of length `F` with the F samples
/// a coefficient pair touches held in registers: coefficient o adds `rec_lo[j]·a[o] +
/// rec_hi[j]·d[o]` to linear sample e = 2o + j − (F − 1 − F/2), after which samples 2o − off
/// and 2o − off + 1 are complete and leave the window. Samples outside the period wrap
/// (`period` is zeroed and added to). Each sample's terms are summed in coefficient order,
/// as a scatter through memory would, but without its read-modify-write of overlapping
/// samples (a stall on every coefficient).
#[inline]
fn periodic_slide<const F: usize>(
    lo: &[f64],
    hi: &[f64],
    approx: &[f64],
    detail: &[f64],
    period: &mut [f64],
) {
    let lo: &[f64; F] = lo.try_into().expect("filter length");
    let hi: &[f64; F] = hi.try_into().expect("filter length");
    let m = period.len() as isize;
    let off = (F - 1 - F / 2) as isize;
    period.fill(0.0);
    let mut emit = |e: isize, v: f64| {
        let s = if (0..m).contains(&e) {
            e
        } else {
            e.rem_euclid(m)
        };
        period[s as usize] += v;
    };
    // Taps and window in pairs (samples 2i, 2i + 1 of the window), which vectorise.
    let h = F / 2;
    let mut lp = [[0.0f64; 2]; 6];
    let mut hp = [[0.0f64; 2]; 6];
    for t in 0..h {
        lp[t] = [lo[2 * t], lo[2 * t + 1]];
        hp[t] = [hi[2 * t], hi[2 * t + 1]];
    }
    let mut w = [[0.0f64; 2]; 6];
    let mut e = -off;
    for (&a, &d) in approx.iter().zip(detail) {
        for t in 0..h {
            w[t][0] += lp[t][0] * a + hp[t][0] * d;
            w[t][1] += lp[t][1] * a + hp[t][1] * d;
        }
        emit(e, w[0][0]);
        emit(e + 1, w[0][1]);
        for t in 0..h - 1 {
            w[t] = w[t + 1];
        }
        w[h - 1] = [0.0; 2];
        e += 2;
    }
    for (t, pair) in w[..h - 1].iter().enumerate() {
        emit(e + 2 * t as isize, pair[0]);
        emit(e + 2 * t as isize + 1, pair[1]);
    }
}

/// The periodization synthesis of [`idwt_step`] for any filter length, as a scatter: adds
/// `rec_lo[j]·a[o] + rec_hi[j]·d[o]` to `period[(2o + j − (F − 1 − F/2)) mod m]`.
fn periodic_scatter_any(
    lo: &[f64],
    hi: &[f64],
    approx: &[f64],
    detail: &[f64],
    period: &mut [f64],
) {
    let f = lo.len();
    let m = period.len();
    let off = f - 1 - f / 2;
    let mut base = (m * f - off) % m;
    for (&a, &d) in approx.iter().zip(detail) {
        let mut i = base;
        for j in 0..f {
            period[i] += lo[j] * a + hi[j] * d;
            i += 1;
            if i == m {
                i = 0;
            }
        }
        base += 2;
        if base >= m {
            base -= m;
        }
    }
}

/// The adjoint of [`idwt_step`]: given `y` (the `y.len()` samples a synthesis step would
/// produce), adds `Σ_samples y · ∂sample/∂approx[i]` to `approx[i]` and likewise to
/// `detail` (each `k` long). Row k of a synthesis matrix is the adjoint applied to the k-th
/// unit sample, which is how [`Plan::atom_norms`] gets every atom's norm in n passes rather
/// than one synthesis per coefficient.
fn idwt_step_adjoint(b: &Basis, mode: Mode, y: &[f64], approx: &mut [f64], detail: &mut [f64]) {
    let f = b.filter_len();
    let k = approx.len();
    let (lo, hi) = (&b.rec_lo, &b.rec_hi);
    approx.fill(0.0);
    detail.fill(0.0);
    match mode {
        Mode::Periodization => {
            // Coefficient o with tap j wrote sample (2o + j − (F − 1 − F/2)) mod 2k; samples
            // past y's end (an odd signal's pad) were dropped, so read zero there.
            // Scattered sample by sample (the unit samples of `atom_norms` touch F taps each):
            // sample t met tap j of coefficient o where 2o ≡ t + off − j (mod m).
            let m = 2 * k;
            let off = f - 1 - f / 2;
            for (t, &v) in y.iter().enumerate() {
                if v == 0.0 {
                    continue;
                }
                let mut idx = (t + off + m * f) % m; // j = 0
                for j in 0..f {
                    if idx.is_multiple_of(2) {
                        approx[idx / 2] += lo[j] * v;
                        detail[idx / 2] += hi[j] * v;
                    }
                    idx = if idx == 0 { m - 1 } else { idx - 1 };
                }
            }
        }
        _ => {
            // out[2p + r] = Σ_{q < F/2} f[2(F/2 − 1 − q) + r] · c[p + q].
            let h = f / 2;
            for (t, &v) in y.iter().enumerate() {
                if v == 0.0 {
                    continue;
                }
                let (p, r) = (t / 2, t % 2);
                for q in 0..h {
                    let j = 2 * (h - 1 - q) + r;
                    approx[p + q] += lo[j] * v;
                    detail[p + q] += hi[j] * v;
                }
            }
        }
    }
}

/// The layout of a multi-level decomposition.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Layout {
    /// Signal length at each level: `lens[0] = n`, `lens[j]` the approximation after j steps.
    pub signal_lens: Vec<usize>,
    /// Band lengths in wavedec order: `[len(cA_L), len(cD_L), …, len(cD_1)]`.
    pub band_lens: Vec<usize>,
    /// Start offset of each band in wavedec order.
    pub starts: Vec<usize>,
    /// The level [`Layout::level_of`] gives each band: `[0, L, L−1, …, 1]` for a wavedec
    /// layout; for a wavelet packet, each leaf's depth (0 for the all-low-pass leaf).
    pub band_levels: Vec<usize>,
}

impl Layout {
    /// Total number of coefficients.
    #[must_use]
    pub fn total(&self) -> usize {
        self.band_lens.iter().sum()
    }

    /// The level (1 = finest detail, L = coarsest; 0 for the approximation band) and band
    /// index of each coefficient position, in wavedec order.
    #[must_use]
    pub fn level_of(&self, index: usize) -> usize {
        let mut start = 0;
        for (band, &len) in self.band_lens.iter().enumerate() {
            if index < start + len {
                return self.band_levels[band];
            }
            start += len;
        }
        panic!("coefficient index {index} out of range");
    }
}

/// A planned multi-level transform of length-`n` signals.
#[derive(Debug)]
pub struct Plan {
    basis: Arc<Basis>,
    mode: Mode,
    level: usize,
    layout: Layout,
    atom_norms: OnceLock<Vec<f64>>,
    atoms: OnceLock<Vec<f64>>,
    /// [`Plan::atoms`] transposed, computed on first use.
    atoms_by_sample: OnceLock<Vec<f64>>,
    /// A fixed basis in place of the wavelet transform ([`Plan::fixed`]).
    fixed: Option<FixedBasis>,
    /// A wavelet-packet tree in place of the wavedec one ([`Plan::packet`]).
    packet: Option<Packet>,
}

/// The tree of a wavelet-packet plan.
#[derive(Debug)]
struct Packet {
    /// `wp:BASIS:CODE`.
    name: String,
    /// The code: pre-order split flags.
    splits: Vec<bool>,
}

/// A fixed spectral basis of `k` atoms on `samples` samples (the sRGB-to-spectrum basis of an
/// RGB measurement, say), orthonormalised: the atoms `b_i` are `Q R` with `Q`'s rows
/// orthonormal, so coordinates `x` in the atoms are `R x` in `Q` and the L2 error of dropped
/// coordinates is exact in coefficient space, as for an orthonormal wavelet.
#[derive(Debug)]
struct FixedBasis {
    name: String,
    samples: usize,
    /// `Q`, k rows of `samples` values (row j is the j-th orthonormal atom).
    q: Vec<f64>,
    /// `R`, k × k row-major, upper triangular: the atoms' coordinates in `Q`.
    r: Vec<f64>,
}

/// Why a plan cannot be made.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum PlanError {
    /// The signal is empty.
    #[error("cannot transform an empty signal")]
    Empty,
    /// No basis of that name.
    #[error("unknown wavelet basis '{0}' (see `waverad bases`)")]
    UnknownBasis(String),
    /// The atoms of a fixed basis are of different lengths or linearly dependent.
    #[error("the atoms of basis '{0}' are not linearly independent vectors of one length")]
    DependentAtoms(String),
    /// A wavelet-packet code that is not a complete binary tree of the plan's depth.
    #[error(
        "wavelet-packet tree '{0}' is not a complete pre-order tree of 0s and 1s of the given level"
    )]
    BadPacket(String),
    /// Too many levels.
    #[error("level {level} is too deep for {n} samples (at most {max})")]
    TooDeep {
        /// Requested level.
        level: usize,
        /// Signal length.
        n: usize,
        /// Deepest level allowed.
        max: usize,
    },
}

/// The deepest level a plan accepts for `n` samples: the number of halvings before the
/// approximation reaches one sample (any filter length).
#[must_use]
pub fn deepest_level(n: usize) -> usize {
    if n <= 1 {
        return 0;
    }
    (usize::BITS - (n - 1).leading_zeros()) as usize
}

impl Plan {
    /// Plans a `level`-level transform of `n` samples.
    ///
    /// ```
    /// use waverad::wavelet::{Mode, Planner};
    /// let plan = Planner::global().plan("db4", Mode::Symmetric, 80, 3).unwrap();
    /// assert_eq!(plan.layout().band_lens, vec![16, 16, 25, 43]); // as pywt.wavedec
    /// let x: Vec<f64> = (0..80).map(|i| (i as f64 * 0.1).sin()).collect();
    /// let back = plan.synthesize(&plan.analyze(&x));
    /// assert!(x.iter().zip(&back).all(|(a, b)| (a - b).abs() < 1e-12));
    /// ```
    ///
    /// # Errors
    /// [`PlanError::Empty`] for `n == 0`, [`PlanError::TooDeep`] when `level` exceeds
    /// [`deepest_level`]`(n)` (each level must at least halve the approximation).
    pub fn new(basis: Arc<Basis>, mode: Mode, n: usize, level: usize) -> Result<Plan, PlanError> {
        if n == 0 {
            return Err(PlanError::Empty);
        }
        let max = deepest_level(n).max(1);
        if level > max {
            return Err(PlanError::TooDeep { level, n, max });
        }
        let f = basis.filter_len();
        let mut signal_lens = vec![n];
        let mut details = Vec::with_capacity(level);
        let mut len = n;
        for _ in 0..level {
            let k = mode.band_len(len, f);
            details.push(k);
            signal_lens.push(k);
            len = k;
        }
        let mut band_lens = vec![len];
        band_lens.extend(details.iter().rev());
        let starts = band_lens
            .iter()
            .scan(0, |acc, &l| {
                let o = *acc;
                *acc += l;
                Some(o)
            })
            .collect();
        Ok(Plan {
            basis,
            mode,
            level,
            layout: Layout {
                signal_lens,
                band_levels: (0..=level)
                    .map(|b| if b == 0 { 0 } else { level + 1 - b })
                    .collect(),
                band_lens,
                starts,
            },
            atom_norms: OnceLock::new(),
            atoms: OnceLock::new(),
            atoms_by_sample: OnceLock::new(),
            fixed: None,
            packet: None,
        })
    }

    /// A wavelet-packet plan: the tree `code` (pre-order, `1` a node split into its low- and
    /// high-pass halves, `0` a leaf; the root first) over `level`-deep one-step transforms of
    /// `basis` in `mode`. Its coefficients are the leaves' in pre-order (low-pass child
    /// first), each leaf as long as every band of its depth; `level` `1`s followed by
    /// `level + 1` `0`s (the low-pass side split again and again) is [`Plan::new`]'s wavedec. The name
    /// [`Plan::basis_name`] gives is `wp:BASIS:CODE`, which [`Planner::plan`] reads back.
    ///
    /// ```
    /// use waverad::wavelet::{Mode, Planner};
    /// // Root split, both halves split again: four depth-2 leaves.
    /// let p = Planner::global().plan("wp:db2:1100100", Mode::Symmetric, 32, 2).unwrap();
    /// assert_eq!(p.layout().band_lens, vec![10, 10, 10, 10]);
    /// let x: Vec<f64> = (0..32).map(|i| (i as f64 * 0.3).sin()).collect();
    /// let back = p.synthesize(&p.analyze(&x));
    /// assert!(x.iter().zip(&back).all(|(a, b)| (a - b).abs() < 1e-12));
    /// ```
    ///
    /// # Errors
    /// [`PlanError::BadPacket`] for a code that is not a complete tree of depth `level`,
    /// and [`Plan::new`]'s errors.
    pub fn packet(
        basis: Arc<Basis>,
        mode: Mode,
        n: usize,
        level: usize,
        code: &str,
    ) -> Result<Plan, PlanError> {
        let bad = || PlanError::BadPacket(code.into());
        let splits: Vec<bool> = code
            .chars()
            .map(|c| match c {
                '1' => Ok(true),
                '0' => Ok(false),
                _ => Err(bad()),
            })
            .collect::<Result<_, _>>()?;
        // Walk the pre-order: leaf depths (and whether each is the all-low-pass leaf).
        let mut leaves: Vec<(usize, bool)> = Vec::new();
        let mut stack = vec![(0usize, true)];
        let mut at = 0;
        while let Some((depth, low)) = stack.pop() {
            let split = *splits.get(at).ok_or_else(bad)?;
            at += 1;
            if split {
                if depth == level {
                    return Err(bad());
                }
                stack.push((depth + 1, false));
                stack.push((depth + 1, low));
            } else {
                leaves.push((depth, low));
            }
        }
        let depth = leaves.iter().map(|l| l.0).max().unwrap_or(0);
        if at != splits.len() || depth != level {
            return Err(bad());
        }
        let mut plan = Plan::new(basis, mode, n, level)?;
        let lens = &plan.layout.signal_lens;
        let band_lens: Vec<usize> = leaves.iter().map(|&(d, _)| lens[d]).collect();
        let band_levels = leaves
            .iter()
            .map(|&(d, low)| if low { 0 } else { d })
            .collect();
        plan.layout.starts = band_lens
            .iter()
            .scan(0, |acc, &l| {
                let o = *acc;
                *acc += l;
                Some(o)
            })
            .collect();
        plan.layout.band_lens = band_lens;
        plan.layout.band_levels = band_levels;
        plan.packet = Some(Packet {
            name: format!("wp:{}:{code}", plan.basis.name),
            splits,
        });
        Ok(plan)
    }

    /// A plan whose coefficients are coordinates in a fixed basis of `atoms` (each of the
    /// same number of samples) rather than wavelet coefficients: the input is `k` coordinates
    /// (`k` = the number of atoms), the synthesis the `samples` values `Σ x_i·atom_i`. The
    /// analysis maps the coordinates to the orthonormalised atoms (Gram–Schmidt), so the
    /// coefficients of a plan with `k` inputs are `k` orthonormal coordinates and every error
    /// sum of the orthonormal wavelets holds. An RGB measurement keeps its 3-dimensional
    /// spectral space this way (DESIGN §3.3).
    ///
    /// # Errors
    /// [`PlanError::Empty`] for no atoms or empty atoms, [`PlanError::DependentAtoms`] when
    /// they differ in length or are linearly dependent.
    pub fn fixed(name: &str, atoms: &[Vec<f64>]) -> Result<Plan, PlanError> {
        let k = atoms.len();
        let n = atoms.first().map_or(0, Vec::len);
        if k == 0 || n == 0 {
            return Err(PlanError::Empty);
        }
        if atoms.iter().any(|a| a.len() != n) || k > n {
            return Err(PlanError::DependentAtoms(name.into()));
        }
        // Modified Gram–Schmidt: atom i = Σ_{j ≤ i} r[j][i] q_j.
        let mut q = vec![0.0; k * n];
        let mut r = vec![0.0; k * k];
        let scale = atoms
            .iter()
            .map(|a| a.iter().map(|v| v * v).sum::<f64>().sqrt())
            .fold(0.0, f64::max);
        for i in 0..k {
            let mut v = atoms[i].clone();
            for j in 0..i {
                let qj = &q[j * n..(j + 1) * n];
                let d: f64 = qj.iter().zip(&v).map(|(a, b)| a * b).sum();
                r[j * k + i] = d;
                for (x, y) in v.iter_mut().zip(qj) {
                    *x -= d * y;
                }
            }
            let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
            if norm.is_nan() || norm <= 1e-12 * scale {
                return Err(PlanError::DependentAtoms(name.into()));
            }
            r[i * k + i] = norm;
            for (dst, x) in q[i * n..(i + 1) * n].iter_mut().zip(&v) {
                *dst = x / norm;
            }
        }
        let mut plan = Plan::new(
            basis("haar").expect("haar is shipped"),
            Mode::Periodization,
            k,
            0,
        )?;
        plan.fixed = Some(FixedBasis {
            name: name.into(),
            samples: n,
            q,
            r,
        });
        Ok(plan)
    }

    /// The name of the transform's basis: the wavelet's, or the fixed basis's.
    #[must_use]
    pub fn basis_name(&self) -> &str {
        match (&self.fixed, &self.packet) {
            (Some(f), _) => &f.name,
            (None, Some(p)) => &p.name,
            (None, None) => &self.basis.name,
        }
    }

    /// True for a plan made by [`Plan::packet`].
    #[must_use]
    pub fn is_packet(&self) -> bool {
        self.packet.is_some()
    }

    /// True for a plan made by [`Plan::fixed`].
    #[must_use]
    pub fn is_fixed(&self) -> bool {
        self.fixed.is_some()
    }

    /// The plan in words: `db4 symmetric L3`, or `srgb (3 atoms)` for a fixed basis.
    #[must_use]
    pub fn describe(&self) -> String {
        match &self.fixed {
            Some(f) => format!("{} ({} atoms)", f.name, self.len()),
            None => match &self.packet {
                Some(_) => format!(
                    "{} {} packet ({} leaves, depth {})",
                    self.basis.name,
                    self.mode,
                    self.layout.band_lens.len(),
                    self.level
                ),
                None => format!("{} {} L{}", self.basis.name, self.mode, self.level),
            },
        }
    }

    /// The number of samples a synthesis produces: [`Plan::len`] for a wavelet transform,
    /// the atoms' length for a fixed basis.
    #[must_use]
    pub fn samples(&self) -> usize {
        self.fixed.as_ref().map_or(self.len(), |f| f.samples)
    }

    /// The samples an input of [`Plan::len`] values stands for, into `out`
    /// ([`Plan::samples`] values): the input itself for a wavelet transform, `Σ x_i·atom_i`
    /// for a fixed basis.
    ///
    /// # Panics
    /// If a slice has the wrong length.
    pub fn samples_of(&self, x: &[f64], out: &mut [f64]) {
        assert_eq!(x.len(), self.len(), "signal length");
        assert_eq!(out.len(), self.samples(), "sample count");
        match &self.fixed {
            None => out.copy_from_slice(x),
            Some(f) => {
                let k = self.len();
                out.fill(0.0);
                for j in 0..k {
                    let c: f64 = (j..k).map(|i| f.r[j * k + i] * x[i]).sum();
                    for (o, q) in out.iter_mut().zip(&f.q[j * f.samples..(j + 1) * f.samples]) {
                        *o += c * q;
                    }
                }
            }
        }
    }

    /// The coefficients of `x`, given as [`Plan::samples`] samples (a spectrum as evaluated):
    /// [`Plan::analyze`] for a wavelet transform; for a fixed basis the orthogonal projection
    /// onto its orthonormalised atoms, `Qᵀ x` (exact for a spectrum in their span, the
    /// least-squares coordinates otherwise).
    ///
    /// # Panics
    /// If `x` does not have [`Plan::samples`] values.
    #[must_use]
    pub fn analyze_samples(&self, x: &[f64]) -> Vec<f64> {
        match &self.fixed {
            None => self.analyze(x),
            Some(f) => {
                assert_eq!(x.len(), f.samples, "sample count");
                f.q.chunks_exact(f.samples)
                    .map(|q| q.iter().zip(x).map(|(a, b)| a * b).sum())
                    .collect()
            }
        }
    }

    /// The basis.
    #[must_use]
    pub fn basis(&self) -> &Arc<Basis> {
        &self.basis
    }
    /// The boundary mode.
    #[must_use]
    pub fn mode(&self) -> Mode {
        self.mode
    }
    /// The number of levels.
    #[must_use]
    pub fn level(&self) -> usize {
        self.level
    }
    /// The signal length.
    #[must_use]
    pub fn len(&self) -> usize {
        self.layout.signal_lens[0]
    }
    /// Always false: plans have at least one sample.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }
    /// The coefficient layout.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }
    /// Total number of coefficients.
    #[must_use]
    pub fn coeff_len(&self) -> usize {
        self.layout.total()
    }
    /// Scratch length needed by the `*_with_scratch` calls.
    #[must_use]
    pub fn scratch_len(&self) -> usize {
        let step = step_scratch_len(self.buffer_len(), self.basis.filter_len());
        match &self.packet {
            None => 2 * self.buffer_len() + step,
            Some(_) => step + self.packet_slots().last().copied().unwrap_or(0),
        }
    }

    /// Offsets of a packet's per-depth slots after the step scratch: depth d has two slots
    /// (low- and high-pass child of the node being processed) of `signal_lens[d]` values at
    /// `[off[d], off[d + 1])`; the root at depth 0 has one.
    fn packet_slots(&self) -> Vec<usize> {
        let lens = &self.layout.signal_lens;
        let mut off = vec![0];
        for (d, &l) in lens.iter().enumerate() {
            let slots = if d == 0 { 1 } else { 2 };
            off.push(off[d] + slots * l);
        }
        off
    }

    /// Packet analysis of the node in `scratch[src..src + len]` at `depth`, pre-order from
    /// split flag `*at`, its leaves written at `coeffs[*c..]`.
    #[allow(clippy::too_many_arguments)]
    fn packet_analyze(
        &self,
        splits: &[bool],
        at: &mut usize,
        depth: usize,
        src: usize,
        coeffs: &mut [f64],
        c: &mut usize,
        slots: &[usize],
        step: &mut [f64],
        scratch: &mut [f64],
    ) {
        let len = self.layout.signal_lens[depth];
        let split = splits[*at];
        *at += 1;
        if !split {
            coeffs[*c..*c + len].copy_from_slice(&scratch[src..src + len]);
            *c += len;
            return;
        }
        let k = self.layout.signal_lens[depth + 1];
        let (lo, hi) = scratch.split_at_mut(slots[depth + 1]);
        let (a, rest) = hi.split_at_mut(k);
        dwt_step(
            &self.basis,
            self.mode,
            &lo[src..src + len],
            a,
            &mut rest[..k],
            step,
        );
        let (a_at, d_at) = (slots[depth + 1], slots[depth + 1] + k);
        self.packet_analyze(splits, at, depth + 1, a_at, coeffs, c, slots, step, scratch);
        self.packet_analyze(splits, at, depth + 1, d_at, coeffs, c, slots, step, scratch);
    }

    /// Packet synthesis of the subtree at split flag `*at` (depth `depth`) into
    /// `scratch[dst..dst + len]`, reading its leaves from `coeffs[*c..]`.
    #[allow(clippy::too_many_arguments)]
    fn packet_synthesize(
        &self,
        splits: &[bool],
        at: &mut usize,
        depth: usize,
        dst: usize,
        coeffs: &[f64],
        c: &mut usize,
        slots: &[usize],
        step: &mut [f64],
        scratch: &mut [f64],
    ) {
        let len = self.layout.signal_lens[depth];
        let split = splits[*at];
        *at += 1;
        if !split {
            scratch[dst..dst + len].copy_from_slice(&coeffs[*c..*c + len]);
            *c += len;
            return;
        }
        let k = self.layout.signal_lens[depth + 1];
        let (a_at, d_at) = (slots[depth + 1], slots[depth + 1] + k);
        self.packet_synthesize(splits, at, depth + 1, a_at, coeffs, c, slots, step, scratch);
        self.packet_synthesize(splits, at, depth + 1, d_at, coeffs, c, slots, step, scratch);
        let (lo, hi) = scratch.split_at_mut(slots[depth + 1]);
        idwt_step(
            &self.basis,
            self.mode,
            &hi[..k],
            &hi[k..2 * k],
            &mut lo[dst..dst + len],
            step,
        );
    }

    /// Longest signal any level sees: expansive modes can grow short signals up to F − 1.
    fn buffer_len(&self) -> usize {
        self.layout.signal_lens.iter().copied().max().unwrap_or(1) + 2
    }

    /// Multi-level analysis of `x` (length [`Plan::len`]) into `coeffs` (length
    /// [`Plan::coeff_len`], wavedec order), using `scratch` ([`Plan::scratch_len`]); allocates
    /// nothing.
    ///
    /// # Panics
    /// If a slice has the wrong length.
    pub fn analyze_with_scratch(&self, x: &[f64], coeffs: &mut [f64], scratch: &mut [f64]) {
        assert_eq!(x.len(), self.len(), "signal length");
        assert_eq!(coeffs.len(), self.coeff_len(), "coefficient length");
        assert!(scratch.len() >= self.scratch_len(), "scratch length");
        if let Some(f) = &self.fixed {
            let k = x.len();
            for (j, c) in coeffs.iter_mut().enumerate() {
                *c = (j..k).map(|i| f.r[j * k + i] * x[i]).sum();
            }
            return;
        }
        if let Some(p) = &self.packet {
            let slots = self.packet_slots();
            let (step, rest) =
                scratch.split_at_mut(step_scratch_len(self.buffer_len(), self.basis.filter_len()));
            rest[..x.len()].copy_from_slice(x);
            let (mut at, mut c) = (0, 0);
            self.packet_analyze(&p.splits, &mut at, 0, 0, coeffs, &mut c, &slots, step, rest);
            return;
        }
        let bl = self.buffer_len();
        let (cur, rest) = scratch.split_at_mut(bl);
        let (next, step) = rest.split_at_mut(bl);
        cur[..x.len()].copy_from_slice(x);
        let mut cur_len = x.len();
        let (mut cur, mut next) = (cur, next);
        for s in 0..self.level {
            let k = self.layout.signal_lens[s + 1];
            // Detail of step s (0-based) sits at band index L − s.
            let d0 = self.layout.starts[self.level - s];
            dwt_step(
                &self.basis,
                self.mode,
                &cur[..cur_len],
                &mut next[..k],
                &mut coeffs[d0..d0 + k],
                step,
            );
            std::mem::swap(&mut cur, &mut next);
            cur_len = k;
        }
        coeffs[..cur_len].copy_from_slice(&cur[..cur_len]);
    }

    /// Multi-level synthesis of `coeffs` into `out` (exactly [`Plan::samples`] samples);
    /// allocates nothing.
    ///
    /// # Panics
    /// If a slice has the wrong length.
    pub fn synthesize_with_scratch(&self, coeffs: &[f64], out: &mut [f64], scratch: &mut [f64]) {
        assert_eq!(out.len(), self.samples(), "signal length");
        assert_eq!(coeffs.len(), self.coeff_len(), "coefficient length");
        assert!(scratch.len() >= self.scratch_len(), "scratch length");
        if let Some(f) = &self.fixed {
            out.fill(0.0);
            for (c, q) in coeffs.iter().zip(f.q.chunks_exact(f.samples)) {
                for (o, a) in out.iter_mut().zip(q) {
                    *o += c * a;
                }
            }
            return;
        }
        if self.level == 0 {
            out.copy_from_slice(coeffs);
            return;
        }
        if let Some(p) = &self.packet {
            let slots = self.packet_slots();
            let (step, rest) =
                scratch.split_at_mut(step_scratch_len(self.buffer_len(), self.basis.filter_len()));
            let (mut at, mut c) = (0, 0);
            self.packet_synthesize(&p.splits, &mut at, 0, 0, coeffs, &mut c, &slots, step, rest);
            out.copy_from_slice(&rest[..out.len()]);
            return;
        }
        let bl = self.buffer_len();
        let (a, rest) = scratch.split_at_mut(bl);
        let (b, step) = rest.split_at_mut(bl);
        let (mut cur, mut next) = (a, b);
        let top = self.layout.band_lens[0];
        cur[..top].copy_from_slice(&coeffs[..top]);
        let mut start = top;
        for band in 1..=self.level {
            let k = self.layout.band_lens[band];
            let m = self.layout.signal_lens[self.level - band];
            let detail = &coeffs[start..start + k];
            if band == self.level {
                idwt_step(&self.basis, self.mode, &cur[..k], detail, out, step);
            } else {
                idwt_step(
                    &self.basis,
                    self.mode,
                    &cur[..k],
                    detail,
                    &mut next[..m],
                    step,
                );
                std::mem::swap(&mut cur, &mut next);
            }
            start += k;
        }
    }

    /// The adjoint (transpose) of [`Plan::synthesize`]: the coefficient vector `c` with
    /// `⟨synthesize(d), y⟩ = ⟨d, c⟩` for every `d`, so `c[i]` is the inner product of atom i
    /// with `y`. Not defined for a fixed basis (whose atoms are orthonormal anyway).
    ///
    /// # Panics
    /// If `y` does not have [`Plan::len`] samples, or for a fixed basis.
    #[must_use]
    pub fn synthesize_adjoint(&self, y: &[f64]) -> Vec<f64> {
        assert_eq!(y.len(), self.len(), "signal length");
        assert!(self.fixed.is_none(), "the adjoint of a fixed basis");
        let mut c = vec![0.0; self.coeff_len()];
        if self.level == 0 {
            c.copy_from_slice(y);
            return c;
        }
        let lens = &self.layout.signal_lens;
        match &self.packet {
            None => {
                // Fine to coarse: step s (0-based) made signal s from signal s + 1 and the
                // detail at band L − s.
                let mut cur = y.to_vec();
                for s in 0..self.level {
                    let k = lens[s + 1];
                    let d0 = self.layout.starts[self.level - s];
                    let mut a = vec![0.0; k];
                    idwt_step_adjoint(&self.basis, self.mode, &cur, &mut a, &mut c[d0..d0 + k]);
                    cur = a;
                }
                let top = self.layout.band_lens[0];
                c[..top].copy_from_slice(&cur);
            }
            Some(p) => {
                fn walk(
                    plan: &Plan,
                    splits: &[bool],
                    at: &mut usize,
                    depth: usize,
                    y: &[f64],
                    c: &mut [f64],
                    ci: &mut usize,
                ) {
                    let split = splits[*at];
                    *at += 1;
                    if !split {
                        c[*ci..*ci + y.len()].copy_from_slice(y);
                        *ci += y.len();
                        return;
                    }
                    let k = plan.layout.signal_lens[depth + 1];
                    let (mut a, mut d) = (vec![0.0; k], vec![0.0; k]);
                    idwt_step_adjoint(&plan.basis, plan.mode, y, &mut a, &mut d);
                    walk(plan, splits, at, depth + 1, &a, c, ci);
                    walk(plan, splits, at, depth + 1, &d, c, ci);
                }
                walk(self, &p.splits, &mut 0, 0, y, &mut c, &mut 0);
            }
        }
        c
    }

    /// Allocating convenience: analysis.
    #[must_use]
    pub fn analyze(&self, x: &[f64]) -> Vec<f64> {
        let mut c = vec![0.0; self.coeff_len()];
        let mut s = vec![0.0; self.scratch_len()];
        self.analyze_with_scratch(x, &mut c, &mut s);
        c
    }

    /// Allocating convenience: synthesis.
    #[must_use]
    pub fn synthesize(&self, coeffs: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.samples()];
        let mut s = vec![0.0; self.scratch_len()];
        self.synthesize_with_scratch(coeffs, &mut out, &mut s);
        out
    }

    /// The L2 norm of every synthesis atom (the signal rebuilt from one unit coefficient), in
    /// wavedec order. Dropping coefficient i changes the signal by exactly `c_i` times atom i,
    /// so `|c_i| · atom_norms()[i]` is the L2 error of dropping it alone. All ones for an
    /// orthogonal basis in periodization mode; computed once per plan (O(coeffs · n · F) time,
    /// O(coeffs + n) memory: the atoms are synthesised one at a time, not kept, unless
    /// [`Plan::atoms`] already holds them).
    pub fn atom_norms(&self) -> &[f64] {
        self.atom_norms.get_or_init(|| {
            let m = self.coeff_len();
            let even = self.layout.signal_lens[..self.level]
                .iter()
                .all(|l| l.is_multiple_of(2));
            if self.fixed.is_some()
                || (self.basis.orthogonal
                    && self.mode == Mode::Periodization
                    && even
                    && self.basis.family != super::basis::Family::DiscreteMeyer)
            {
                // Orthonormal transform (PyWavelets' tables are orthonormal to ~1e-15; dmey's
                // FIR approximation is not, so it is measured like the others). An odd length
                // at any step pads a sample that the synthesis drops, so it is measured too.
                return vec![1.0; m];
            }
            let n = self.samples();
            let norm = |a: &[f64]| a.iter().map(|v| v * v).sum::<f64>().sqrt();
            if let Some(atoms) = self.atoms.get() {
                return (0..m).map(|i| norm(&atoms[i * n..(i + 1) * n])).collect();
            }
            // Row by row: sample k of every atom is the adjoint applied to the k-th unit
            // sample, so n adjoint passes give every norm without holding the coeffs · n
            // atoms (128 MB at n = 4001), and cost less than one synthesis per coefficient
            // wherever the expansive modes or packets make coeffs > n.
            let mut sq = vec![0.0; m];
            let mut unit = vec![0.0; n];
            for k in 0..n {
                unit[k] = 1.0;
                for (s, v) in sq.iter_mut().zip(self.synthesize_adjoint(&unit)) {
                    *s += v * v;
                }
                unit[k] = 0.0;
            }
            sq.into_iter().map(f64::sqrt).collect()
        })
    }

    /// The synthesis atoms by sample: row k (coefficient-count values) holds sample k of every
    /// atom, so that sample k of a synthesis is the dot product of row k with the coefficients
    /// (what an evaluation at a few wavelengths reads). Computed once per plan.
    pub fn atoms_by_sample(&self) -> &[f64] {
        self.atoms_by_sample.get_or_init(|| {
            let (m, n) = (self.coeff_len(), self.samples());
            let atoms = self.atoms();
            let mut t = vec![0.0; m * n];
            for i in 0..m {
                for k in 0..n {
                    t[k * m + i] = atoms[i * n + k];
                }
            }
            t
        })
    }

    /// The synthesis atoms: row i (n values, row-major) is the signal rebuilt from a unit
    /// coefficient i. Computed once per plan (O(coeffs · n · F) time, coeffs · n memory).
    pub fn atoms(&self) -> &[f64] {
        self.atoms.get_or_init(|| {
            let m = self.coeff_len();
            let n = self.samples();
            let mut unit = vec![0.0; m];
            let mut out = vec![0.0; n];
            let mut scratch = vec![0.0; self.scratch_len()];
            let mut all = Vec::with_capacity(m * n);
            for i in 0..m {
                unit[i] = 1.0;
                self.synthesize_with_scratch(&unit, &mut out, &mut scratch);
                unit[i] = 0.0;
                all.extend_from_slice(&out);
            }
            all
        })
    }
}

/// A plan's cache key: basis name, mode, length, level.
type PlanKey = (String, Mode, usize, usize);

/// Builds and caches plans per (basis, mode, length, level).
#[derive(Default)]
pub struct Planner {
    cache: Mutex<HashMap<PlanKey, Arc<Plan>>>,
}

impl Planner {
    /// An empty planner.
    #[must_use]
    pub fn new() -> Planner {
        Planner::default()
    }

    /// The plan for `basis_name` × `mode` × `n` × `level`, built once.
    ///
    /// # Errors
    /// See [`Plan::new`]; [`PlanError::UnknownBasis`] for an unknown name.
    pub fn plan(
        &self,
        basis_name: &str,
        mode: Mode,
        n: usize,
        level: usize,
    ) -> Result<Arc<Plan>, PlanError> {
        let key = (basis_name.to_string(), mode, n, level);
        if let Some(p) = self.cache.lock().expect("planner lock").get(&key) {
            return Ok(p.clone());
        }
        let plan = match basis_name.strip_prefix("wp:") {
            Some(rest) => {
                let (name, code) = rest
                    .split_once(':')
                    .ok_or_else(|| PlanError::BadPacket(basis_name.into()))?;
                let b = basis(name).ok_or_else(|| PlanError::UnknownBasis(name.into()))?;
                Arc::new(Plan::packet(b, mode, n, level, code)?)
            }
            None => {
                let b =
                    basis(basis_name).ok_or_else(|| PlanError::UnknownBasis(basis_name.into()))?;
                Arc::new(Plan::new(b, mode, n, level)?)
            }
        };
        self.cache
            .lock()
            .expect("planner lock")
            .insert(key, plan.clone());
        Ok(plan)
    }

    /// The process-wide planner.
    pub fn global() -> &'static Planner {
        static P: OnceLock<Planner> = OnceLock::new();
        P.get_or_init(Planner::new)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::basis::all_bases;
    use rand::{RngExt, SeedableRng};

    /// The constant-length "valid" up-sampling gives the same bits as the general one, for
    /// filters of 2 to 12 taps and even and odd outputs.
    #[test]
    fn the_fixed_length_upsampling_equals_the_general_one_bitwise() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(12);
        for h in 1..=6 {
            let lo: Vec<f64> = (0..2 * h).map(|_| rng.random_range(-1.0..1.0)).collect();
            let hi: Vec<f64> = (0..2 * h).map(|_| rng.random_range(-1.0..1.0)).collect();
            for n in [1usize, 2, 7, 10, 33] {
                let k = n.div_ceil(2) + h - 1;
                let a: Vec<f64> = (0..k).map(|_| rng.random_range(-2.0..2.0)).collect();
                let d: Vec<f64> = (0..k).map(|_| rng.random_range(-2.0..2.0)).collect();
                let mut want = vec![f64::NAN; n];
                let mut scratch = vec![0.0; n + 1];
                valid_upsample_any(&lo, &hi, &a, &d, &mut want, &mut scratch);
                let mut got = vec![f64::NAN; n];
                match h {
                    1 => valid_upsample::<1>(&lo, &hi, &a, &d, &mut got),
                    2 => valid_upsample::<2>(&lo, &hi, &a, &d, &mut got),
                    3 => valid_upsample::<3>(&lo, &hi, &a, &d, &mut got),
                    4 => valid_upsample::<4>(&lo, &hi, &a, &d, &mut got),
                    5 => valid_upsample::<5>(&lo, &hi, &a, &d, &mut got),
                    _ => valid_upsample::<6>(&lo, &hi, &a, &d, &mut got),
                }
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "{} taps, {n} samples", 2 * h);
            }
        }
    }

    #[test]
    fn a_fixed_basis_synthesises_the_atoms_combination_from_orthonormal_coefficients() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let atoms: Vec<Vec<f64>> = (0..3)
            .map(|_| (0..17).map(|_| rng.random_range(-1.0..2.0)).collect())
            .collect();
        let plan = Plan::fixed("test", &atoms).unwrap();
        assert_eq!((plan.len(), plan.coeff_len(), plan.samples()), (3, 3, 17));
        assert_eq!(plan.basis_name(), "test");
        let x = [0.3, -1.2, 2.5];
        // Naive reference: Σ x_i · atom_i.
        let want: Vec<f64> = (0..17)
            .map(|s| (0..3).map(|i| x[i] * atoms[i][s]).sum())
            .collect();
        let c = plan.analyze(&x);
        let got = plan.synthesize(&c);
        // From the samples back to the coefficients (the projection onto the atoms).
        for (a, b) in plan.analyze_samples(&got).iter().zip(&c) {
            assert!((a - b).abs() < 1e-12);
        }
        let mut direct = vec![0.0; 17];
        plan.samples_of(&x, &mut direct);
        for s in 0..17 {
            assert!((got[s] - want[s]).abs() < 1e-12);
            assert!((direct[s] - want[s]).abs() < 1e-12);
        }
        // The coefficients are orthonormal coordinates: their energy is the samples'.
        let e_c: f64 = c.iter().map(|v| v * v).sum();
        let e_s: f64 = want.iter().map(|v| v * v).sum();
        assert!((e_c - e_s).abs() < 1e-10 * e_s);
        assert!(crate::wavelet::index::plan_is_orthonormal(&plan));
        assert!(plan.atom_norms().iter().all(|&n| (n - 1.0).abs() < 1e-12));
    }

    #[test]
    fn a_fixed_basis_refuses_dependent_or_ragged_atoms() {
        let a = vec![1.0, 2.0, 3.0];
        let b: Vec<f64> = a.iter().map(|v| 2.0 * v).collect();
        assert_eq!(
            Plan::fixed("dep", &[a.clone(), b]).unwrap_err(),
            PlanError::DependentAtoms("dep".into())
        );
        assert!(Plan::fixed("ragged", &[a, vec![1.0]]).is_err());
        assert_eq!(Plan::fixed("none", &[]).unwrap_err(), PlanError::Empty);
    }

    /// Naive reference: the analysis matrix applied column by column, built from the
    /// definition of each mode's extension (an independent re-derivation of `dwt_step`).
    fn naive_dwt(b: &Basis, mode: Mode, x: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let n = x.len();
        let f = b.filter_len();
        let k = mode.band_len(n, f);
        let mut ext: Vec<f64> = x.to_vec();
        if mode == Mode::Periodization && n % 2 == 1 {
            ext.push(x[n - 1]);
        }
        let m = ext.len();
        let ni = n as isize;
        // Antireflect by its definition, turning about whichever end is nearer, recursively.
        fn antireflect(x: &[f64], i: isize) -> f64 {
            let n = x.len() as isize;
            if n == 1 {
                x[0]
            } else if i < 0 {
                2.0 * x[0] - antireflect(x, -i)
            } else if i >= n {
                2.0 * x[n as usize - 1] - antireflect(x, 2 * (n - 1) - i)
            } else {
                x[i as usize]
            }
        }
        let sample = |i: isize| -> f64 {
            if (0..ni).contains(&i) && mode != Mode::Periodization {
                return x[i as usize];
            }
            match mode {
                Mode::Constant => x[i.clamp(0, ni - 1) as usize],
                Mode::Periodic => x[i.rem_euclid(ni) as usize],
                Mode::Smooth if n == 1 => x[0],
                Mode::Smooth if i < 0 => x[0] - (i as f64) * (x[0] - x[1]),
                Mode::Smooth => x[n - 1] + (i - ni + 1) as f64 * (x[n - 1] - x[n - 2]),
                Mode::Reflect => {
                    let mut j = i;
                    while n > 1 && !(0..ni).contains(&j) {
                        j = if j < 0 { -j } else { 2 * (ni - 1) - j };
                    }
                    x[j.clamp(0, ni - 1) as usize]
                }
                Mode::Antisymmetric => {
                    let (mut j, mut sign) = (i, 1.0);
                    while !(0..ni).contains(&j) {
                        j = if j < 0 { -1 - j } else { 2 * ni - 1 - j };
                        sign = -sign;
                    }
                    sign * x[j as usize]
                }
                Mode::Antireflect => antireflect(x, i),
                Mode::Periodization => ext[i.rem_euclid(m as isize) as usize],
                Mode::Zero => {
                    if i < 0 || i >= n as isize {
                        0.0
                    } else {
                        x[i as usize]
                    }
                }
                Mode::Symmetric => {
                    // reflect repeatedly: ... x1 x0 | x0 x1 ... x(n-1) | x(n-1) ...
                    let mut j = i;
                    loop {
                        if j < 0 {
                            j = -1 - j;
                        } else if j >= n as isize {
                            j = 2 * n as isize - 1 - j;
                        } else {
                            break x[j as usize];
                        }
                    }
                }
            }
        };
        let shift = if mode == Mode::Periodization {
            f / 2
        } else {
            1
        };
        let mut a = vec![0.0; k];
        let mut d = vec![0.0; k];
        for o in 0..k {
            for j in 0..f {
                let v = sample((shift + 2 * o) as isize - j as isize);
                a[o] += b.dec_lo[j] * v;
                d[o] += b.dec_hi[j] * v;
            }
        }
        (a, d)
    }

    /// The periodization synthesis step as first written (zero-padded polyphase bands, then
    /// a fold modulo the period): the reference for the scatter kernels.
    fn idwt_periodization_reference(
        b: &Basis,
        approx: &[f64],
        detail: &[f64],
        out: &mut [f64],
        scratch: &mut [f64],
    ) {
        let f = b.filter_len();
        let k = approx.len();
        let h = f / 2;
        let (lo, hi) = (&b.rec_lo, &b.rec_hi);
        // Transpose of the analysis: ext[2o + j] += rec[j]·c[o] (j = 0..F), then ext is
        // folded modulo the period. Polyphase with zero-padded bands: ext_even[p] =
        // Σ_q rec[2q]·c[p − q], ext_odd[p] = Σ_q rec[2q + 1]·c[p − q], p = 0..k + h − 1.
        let m = 2 * k;
        let plen = k + 2 * (h - 1);
        let outs = k + h - 1;
        let (pa, rest) = scratch.split_at_mut(plen);
        let (pd, rest) = rest.split_at_mut(plen);
        let (ev, od) = rest.split_at_mut(outs);
        let od = &mut od[..outs];
        pa.fill(0.0);
        pd.fill(0.0);
        pa[h - 1..h - 1 + k].copy_from_slice(approx);
        pd[h - 1..h - 1 + k].copy_from_slice(detail);
        ev.fill(0.0);
        od.fill(0.0);
        for q in 0..h {
            let (l0, l1, h0, h1) = (lo[2 * q], lo[2 * q + 1], hi[2 * q], hi[2 * q + 1]);
            if l0 == 0.0 && l1 == 0.0 && h0 == 0.0 && h1 == 0.0 {
                continue;
            }
            // c[p − q] = padded[p − q + h − 1]
            let a = &pa[h - 1 - q..h - 1 - q + outs];
            let d = &pd[h - 1 - q..h - 1 - q + outs];
            for p in 0..outs {
                ev[p] += l0 * a[p] + h0 * d[p];
                od[p] += l1 * a[p] + h1 * d[p];
            }
        }
        // ext[t] lands on sample (t − (F − 1 − F/2)) mod m; j runs reversed relative to
        // the analysis, so position t = 2o + j carries rec[j] with t ↔ F − 1 − (F−1−j).
        out.fill(0.0);
        let n = out.len();
        let off = f - 1 - f / 2;
        let mut i = (m * f - off) % m;
        for p in 0..outs {
            for v in [ev[p], od[p]] {
                if i < n {
                    out[i] += v;
                }
                i += 1;
                if i == m {
                    i = 0;
                }
            }
        }
    }

    #[test]
    fn periodization_synthesis_matches_the_reference() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(17);
        for b in all_bases() {
            for n in [1usize, 2, 3, 4, 5, 7, 10, 16, 33, 80, 95] {
                let k = Mode::Periodization.band_len(n, b.filter_len());
                let a: Vec<f64> = (0..k).map(|_| rng.random_range(-1.0..1.0)).collect();
                let d: Vec<f64> = (0..k).map(|_| rng.random_range(-1.0..1.0)).collect();
                let len = step_scratch_len(n, b.filter_len());
                let (mut got, mut want) = (vec![f64::NAN; n], vec![f64::NAN; n]);
                idwt_step(
                    b,
                    Mode::Periodization,
                    &a,
                    &d,
                    &mut got,
                    &mut vec![f64::NAN; len],
                );
                idwt_periodization_reference(b, &a, &d, &mut want, &mut vec![f64::NAN; len]);
                for (x, y) in got.iter().zip(&want) {
                    assert!(
                        (x - y).abs() <= 1e-12 * y.abs().max(1.0),
                        "{} n={n}: {x} vs {y}",
                        b.name
                    );
                }
            }
        }
    }

    #[test]
    fn step_matches_naive_reference() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for b in all_bases().iter().step_by(5) {
            for mode in Mode::ALL {
                for n in [1usize, 2, 3, 4, 7, 16, 33] {
                    let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                    let k = mode.band_len(n, b.filter_len());
                    let (mut a, mut d) = (vec![f64::NAN; k], vec![f64::NAN; k]);
                    let mut scratch = vec![f64::NAN; step_scratch_len(n, b.filter_len())];
                    dwt_step(b, mode, &x, &mut a, &mut d, &mut scratch);
                    let (ra, rd) = naive_dwt(b, mode, &x);
                    for i in 0..k {
                        assert!((a[i] - ra[i]).abs() < 1e-12, "{} {mode} n={n}", b.name);
                        assert!((d[i] - rd[i]).abs() < 1e-12, "{} {mode} n={n}", b.name);
                    }
                }
            }
        }
    }

    #[test]
    fn round_trip_every_basis_mode_length() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        for b in all_bases() {
            for mode in Mode::ALL {
                for n in [1usize, 2, 3, 5, 13, 80, 81, 91, 95, 97] {
                    let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                    for level in 1..=deepest_level(n).clamp(1, 4) {
                        let plan = Plan::new(b.clone(), mode, n, level).unwrap();
                        let mut scratch = vec![f64::NAN; plan.scratch_len()];
                        let mut c = vec![f64::NAN; plan.coeff_len()];
                        plan.analyze_with_scratch(&x, &mut c, &mut scratch);
                        let mut y = vec![f64::NAN; n];
                        plan.synthesize_with_scratch(&c, &mut y, &mut scratch);
                        let num: f64 = x.iter().zip(&y).map(|(a, b)| (a - b).powi(2)).sum();
                        let den: f64 = x.iter().map(|a| a * a).sum();
                        let rel = (num / den).sqrt();
                        // Exact to 1e-12 beyond what the filter table itself carries (PyWavelets'
                        // tables deviate from perfect reconstruction by up to 1.4e-11, dmey 2e-3),
                        // relative to the coefficients' energy: the extrapolating modes (smooth,
                        // antireflect) extend a short signal far past its own range.
                        let gain = (c.iter().map(|v| v * v).sum::<f64>() / den).sqrt().max(1.0);
                        let tol = gain * (1e-12 + 8.0 * b.reconstruction_defect());
                        assert!(rel <= tol, "{} {mode} n={n} L={level}: {rel:e}", b.name);
                    }
                }
            }
        }
    }

    #[test]
    fn orthogonal_periodization_is_parseval() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        for name in ["haar", "db4", "sym8", "coif3", "db20"] {
            let b = basis(name).unwrap();
            for n in [16usize, 80, 95] {
                let x: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                let plan = Plan::new(b.clone(), Mode::Periodization, n, 3).unwrap();
                let c = plan.analyze(&x);
                let ex: f64 = x.iter().map(|v| v * v).sum();
                let ec: f64 = c.iter().map(|v| v * v).sum();
                if n % 2 == 0 && (n / 2) % 2 == 0 && (n / 4) % 2 == 0 {
                    assert!((ex - ec).abs() < 1e-12 * ex, "{name} n={n}");
                }
            }
        }
    }

    #[test]
    fn the_adjoint_is_the_transpose_of_synthesis_for_every_mode_and_packet() {
        // ⟨S d, y⟩ = ⟨d, Sᵀ y⟩ for random d and y, and the atom norms the adjoint gives equal
        // the norms of atoms synthesised one unit coefficient at a time.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(17);
        for name in ["haar", "db3", "sym5", "bior3.5", "coif2"] {
            let b = basis(name).unwrap();
            for mode in Mode::ALL {
                for n in [1usize, 2, 7, 16, 41] {
                    let mut plans =
                        vec![Plan::new(b.clone(), mode, n, deepest_level(n).clamp(1, 3)).unwrap()];
                    if n >= 7 {
                        plans.push(Plan::packet(b.clone(), mode, n, 2, "1100100").unwrap());
                    }
                    for plan in plans {
                        let m = plan.coeff_len();
                        let d: Vec<f64> = (0..m).map(|_| rng.random_range(-1.0..1.0)).collect();
                        let y: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
                        let lhs: f64 = plan.synthesize(&d).iter().zip(&y).map(|(a, b)| a * b).sum();
                        let rhs: f64 = d
                            .iter()
                            .zip(plan.synthesize_adjoint(&y))
                            .map(|(a, b)| a * b)
                            .sum();
                        let what = plan.describe();
                        assert!(
                            (lhs - rhs).abs() < 1e-10 * (1.0 + lhs.abs()),
                            "{what} n={n}"
                        );
                        let mut unit = vec![0.0; m];
                        for (i, &norm) in plan.atom_norms().iter().enumerate() {
                            unit[i] = 1.0;
                            let a = plan.synthesize(&unit);
                            unit[i] = 0.0;
                            let want = a.iter().map(|v| v * v).sum::<f64>().sqrt();
                            assert!(
                                (norm - want).abs() < 1e-10 * (1.0 + want),
                                "{what} n={n} atom {i}"
                            );
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn atom_norms_predict_single_drop_error() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        for name in [
            "haar", "db4", "sym5", "bior4.4", "rbio2.8", "cdf9/7", "coif2",
        ] {
            let b = basis(name).unwrap();
            for mode in Mode::ALL {
                let n = 80;
                let x: Vec<f64> = (0..n).map(|_| rng.random_range(0.0..1.0)).collect();
                let plan = Plan::new(b.clone(), mode, n, 3).unwrap();
                let c = plan.analyze(&x);
                let norms = plan.atom_norms().to_vec();
                for i in (0..c.len()).step_by(3) {
                    let mut d = c.clone();
                    d[i] = 0.0;
                    let y = plan.synthesize(&d);
                    let err = x
                        .iter()
                        .zip(&y)
                        .map(|(a, b)| (a - b).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    let pred = c[i].abs() * norms[i];
                    assert!(
                        (err - pred).abs() < 1e-9,
                        "{name} {mode} i={i}: {err} vs {pred}"
                    );
                }
            }
        }
    }

    #[test]
    fn atom_norms_do_not_keep_the_dense_atoms() {
        // A long signal's norms without the coeffs × n atom matrix; the same norms (to
        // rounding) as from the atoms when those exist.
        let b = basis("bior4.4").unwrap();
        let long = Plan::new(b.clone(), Mode::Symmetric, 4001, 6).unwrap();
        assert_eq!(long.atom_norms().len(), long.coeff_len());
        assert!(long.atoms.get().is_none());
        let fresh = Plan::new(b.clone(), Mode::Zero, 97, 4).unwrap();
        let streamed = fresh.atom_norms().to_vec();
        let dense = Plan::new(b, Mode::Zero, 97, 4).unwrap();
        let n = dense.len();
        let from_atoms: Vec<f64> = (0..dense.coeff_len())
            .map(|i| {
                dense.atoms()[i * n..(i + 1) * n]
                    .iter()
                    .map(|v| v * v)
                    .sum::<f64>()
                    .sqrt()
            })
            .collect();
        assert_eq!(dense.atom_norms(), &from_atoms[..]);
        for (a, b) in streamed.iter().zip(&from_atoms) {
            assert!((a - b).abs() <= 1e-15 * b.max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn planner_caches() {
        let p = Planner::new();
        let a = p.plan("db4", Mode::Symmetric, 80, 3).unwrap();
        let b = p.plan("db4", Mode::Symmetric, 80, 3).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        assert_eq!(
            p.plan("nope", Mode::Zero, 8, 1).unwrap_err(),
            PlanError::UnknownBasis("nope".into())
        );
        assert!(matches!(
            p.plan("haar", Mode::Zero, 8, 9),
            Err(PlanError::TooDeep { .. })
        ));
        assert_eq!(
            p.plan("haar", Mode::Zero, 0, 1).unwrap_err(),
            PlanError::Empty
        );
    }
}
