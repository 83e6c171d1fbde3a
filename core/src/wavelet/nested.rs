//! Generic compression of nested coefficient spaces (DESIGN §3.3–3.4) and evaluation of the
//! compressed form in O(L) per direction.
//!
//! A quantity is a [`CoeffSpace`] value whose coefficients may themselves be coefficient
//! spaces: `Vec<f64>` (a spectrum, compressed by the 1D DWT), `f64` (monochrome), and
//! [`SphereCoeffs`] of either (a directional function), nested once more for BRDFs and phase
//! functions. [`Compressible::compress_with`] thresholds the outermost space first — dropping
//! coefficients whose norm (the L2 norm of the coefficient *function*) is below its threshold
//! — and then compresses every kept coefficient with the next space's threshold, down to the
//! spectra. With adaptive thresholds each kept coefficient is compressed with ε·d, d the range
//! |max − min| of that coefficient function; otherwise with ε·D, D the range of the whole
//! quantity. The global mode for comparison keeps every outer coefficient and thresholds only
//! the innermost scalars, with one threshold (all outer transforms are orthonormal, so an
//! innermost coefficient's contribution to the total L2 error is its own).

use std::sync::Arc;

use super::dwt::Plan;
use super::lifting::{VertexCoeffs, VertexSpace};
use super::line::LineCoeffs;
use super::space::CoeffSpace;
use super::sphere::PathWeight;
use super::sphere::SphereCoeffs;

/// Context shared by a whole compression.
#[derive(Clone, Debug)]
pub struct CompressCtx {
    /// Adaptive local thresholds ε·d.
    pub adaptive: bool,
    /// The range D of the whole quantity (non-adaptive scale).
    pub global_range: f64,
    /// The 1D transform of the spectral space (None for monochrome quantities).
    pub plan: Option<Arc<Plan>>,
}

/// A sparse spectrum: kept 1D wavelet coefficients (index in wavedec order, value).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseSpectrum {
    /// Kept coefficients, sorted by index.
    pub kept: Vec<(u16, f64)>,
}

/// A sparse directional function: the kept coefficients of a spherical transform, each a
/// compressed inner quantity, with a dense index for O(1) lookup.
#[derive(Clone, Debug, PartialEq)]
pub struct SparseSphere<K> {
    /// `slot[i]` is the position in `items` of coefficient i, or `u32::MAX` if dropped.
    pub(crate) slot: Vec<u32>,
    /// Kept coefficients (coefficient index, compressed inner value), sorted by index.
    pub items: Vec<(u32, K)>,
}

impl<K> SparseSphere<K> {
    /// The kept coefficient at `index`, if any.
    #[inline]
    #[must_use]
    pub fn get(&self, index: u32) -> Option<&K> {
        match self.slot.get(index as usize) {
            Some(&s) if s != u32::MAX => Some(&self.items[s as usize].1),
            _ => None,
        }
    }

    /// Builds from kept items over a transform of `len` coefficients.
    #[must_use]
    pub fn from_items(len: usize, items: Vec<(u32, K)>) -> Self {
        let mut slot = vec![u32::MAX; len];
        for (s, (i, _)) in items.iter().enumerate() {
            slot[*i as usize] = s as u32;
        }
        SparseSphere { slot, items }
    }
}

/// Bytes of the stored form per kept item: a spectral coefficient is a u16 index and an f32
/// value; a directional coefficient a u32 index and a u32 child count.
pub const SPECTRAL_COEFF_BYTES: usize = 6;
/// See [`SPECTRAL_COEFF_BYTES`].
pub const DIRECTIONAL_COEFF_BYTES: usize = 8;

/// A coefficient space that knows how to compress itself and be evaluated compressed.
pub trait Compressible: CoeffSpace {
    /// The compressed form.
    type Sparse: Clone + Send + Sync + std::fmt::Debug;
    /// Number of nested spaces (thresholds it takes): 0 for a scalar, 1 for a spectrum, 2 for
    /// a spectral directional function, 3 for a spectral BRDF.
    const DEPTH: usize;

    /// Compresses with the absolute threshold `thr` in this space and the relative thresholds
    /// `inner` (ε, outer first) in the spaces inside it. `None` when nothing is kept.
    fn compress_with(&self, thr: f64, inner: &[f64], ctx: &CompressCtx) -> Option<Self::Sparse>;

    /// Number of innermost scalars stored.
    fn kept_scalars(s: &Self::Sparse) -> usize;

    /// Bytes of the stored form.
    fn stored_bytes(s: &Self::Sparse) -> usize;

    /// Records, for every innermost scalar that [`Compressible::compress_with`] could keep,
    /// the largest factor s by which all thresholds can be multiplied with the scalar still
    /// kept (the minimum over its chain of magnitude / threshold), into `hist`. `thr` and
    /// `inner` are as for `compress_with` at s = 1; `bound` is the chain minimum so far.
    fn critical_scales(
        &self,
        thr: f64,
        inner: &[f64],
        ctx: &CompressCtx,
        bound: f64,
        hist: &mut ScaleHistogram,
    );

    /// As [`Compressible::critical_scales`], in parallel over this space's coefficients
    /// (used for the outermost space only).
    fn critical_scales_par(
        &self,
        thr: f64,
        inner: &[f64],
        ctx: &CompressCtx,
        bound: f64,
        hist: &mut ScaleHistogram,
    ) {
        self.critical_scales(thr, inner, ctx, bound, hist);
    }

    /// Adds `w` times the compressed value at the directions whose path weights are `paths`
    /// (one slice per nested directional space, outer first) to `acc` (the dense spectral
    /// coefficient vector, or one scalar for monochrome).
    fn accumulate(s: &Self::Sparse, w: f64, paths: &[&[PathWeight]], acc: &mut [f64]);

    /// Appends the compressed form to a flat evaluation tree: a directional node adds the set
    /// of its kept coefficients to space `depth` of `flat` and recurses into them in index
    /// order; an innermost value adds one leaf. See [`FlatTree::new`].
    fn flatten(s: &Self::Sparse, depth: usize, flat: &mut FlatTree);
}

impl Compressible for f64 {
    type Sparse = f64;
    const DEPTH: usize = 0;
    fn compress_with(&self, _thr: f64, _inner: &[f64], _ctx: &CompressCtx) -> Option<f64> {
        Some(*self)
    }
    fn kept_scalars(_: &f64) -> usize {
        1
    }
    fn critical_scales(
        &self,
        _thr: f64,
        _inner: &[f64],
        _ctx: &CompressCtx,
        bound: f64,
        hist: &mut ScaleHistogram,
    ) {
        hist.add(bound);
    }
    fn stored_bytes(_: &f64) -> usize {
        4
    }
    #[inline]
    fn accumulate(s: &f64, w: f64, _paths: &[&[PathWeight]], acc: &mut [f64]) {
        // Rounded to f32 as the flat tree stores it.
        acc[0] += w * f64::from(*s as f32);
    }
    fn flatten(s: &f64, _depth: usize, flat: &mut FlatTree) {
        flat.push_leaf([(0, *s)]);
    }
}

impl Compressible for Vec<f64> {
    type Sparse = SparseSpectrum;
    const DEPTH: usize = 1;
    fn compress_with(&self, thr: f64, _inner: &[f64], ctx: &CompressCtx) -> Option<SparseSpectrum> {
        let plan = ctx
            .plan
            .as_ref()
            .expect("a spectral quantity needs a spectral plan");
        let coeffs = plan.analyze(self);
        let norms = plan.atom_norms();
        let kept: Vec<(u16, f64)> = coeffs
            .iter()
            .zip(norms)
            .enumerate()
            .filter(|(_, (c, n))| **c != 0.0 && c.abs() * **n >= thr)
            .map(|(i, (c, _))| (i as u16, *c))
            .collect();
        (!kept.is_empty()).then_some(SparseSpectrum { kept })
    }
    fn kept_scalars(s: &SparseSpectrum) -> usize {
        s.kept.len()
    }
    fn critical_scales(
        &self,
        thr: f64,
        _inner: &[f64],
        ctx: &CompressCtx,
        bound: f64,
        hist: &mut ScaleHistogram,
    ) {
        let plan = ctx
            .plan
            .as_ref()
            .expect("a spectral quantity needs a spectral plan");
        let coeffs = plan.analyze(self);
        for (c, n) in coeffs.iter().zip(plan.atom_norms()) {
            if *c != 0.0 {
                let m = c.abs() * n;
                hist.add(bound.min(if thr > 0.0 { m / thr } else { f64::INFINITY }));
            }
        }
    }
    fn stored_bytes(s: &SparseSpectrum) -> usize {
        SPECTRAL_COEFF_BYTES * s.kept.len()
    }
    #[inline]
    fn accumulate(s: &SparseSpectrum, w: f64, _paths: &[&[PathWeight]], acc: &mut [f64]) {
        for &(i, v) in &s.kept {
            acc[i as usize] += w * f64::from(v as f32);
        }
    }
    fn flatten(s: &SparseSpectrum, _depth: usize, flat: &mut FlatTree) {
        flat.push_leaf(s.kept.iter().copied());
    }
}

/// The directional half of [`Compressible`], shared by the Haar ([`SphereCoeffs`]) and the
/// vertex ([`VertexCoeffs`]) spaces: coefficient i is kept when the norm of its coefficient
/// function times `weight(i)` (the norm of its basis function: 1 for the orthonormal Haar
/// basis) reaches the threshold.
fn compress_directional<C: Compressible>(
    coeffs: &[C],
    weight: impl Fn(usize) -> f64 + Sync,
    thr: f64,
    inner: &[f64],
    ctx: &CompressCtx,
) -> Option<SparseSphere<C::Sparse>> {
    use rayon::prelude::*;
    let items: Vec<(u32, C::Sparse)> = coeffs
        .par_iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let n = c.norm() * weight(i);
            if n == 0.0 || n < thr {
                return None;
            }
            let (inner_thr, rest) = inner_threshold(c, inner, ctx);
            c.compress_with(inner_thr, rest, ctx).map(|s| (i as u32, s))
        })
        .collect();
    (!items.is_empty()).then(|| SparseSphere::from_items(coeffs.len(), items))
}

/// [`Compressible::critical_scales`] of a directional space (see [`compress_directional`]),
/// in parallel when `par`.
fn critical_directional<C: Compressible>(
    coeffs: &[C],
    weight: impl Fn(usize) -> f64 + Sync,
    args: (f64, &[f64], &CompressCtx, f64),
    par: bool,
    hist: &mut ScaleHistogram,
) {
    use rayon::prelude::*;
    let (thr, inner, ctx, bound) = args;
    let one = |i: usize, h: &mut ScaleHistogram| {
        critical_of_coefficient(&coeffs[i], weight(i), thr, inner, ctx, bound, h);
    };
    if !par {
        (0..coeffs.len()).for_each(|i| one(i, hist));
        return;
    }
    let merged = (0..coeffs.len())
        .into_par_iter()
        .with_min_len(64)
        .fold(ScaleHistogram::new, |mut h, i| {
            one(i, &mut h);
            h
        })
        .reduce(ScaleHistogram::new, |mut a, b| {
            a.merge(&b);
            a
        });
    hist.merge(&merged);
}

/// The [`Compressible`] implementation of a directional coefficient type: `$t<C>` with a
/// `coeffs` field, and `$weights` the expression giving, from `self`, the norm of each
/// coefficient's basis function as `Option<&[f64]>` (None: orthonormal, all 1).
macro_rules! directional_compressible {
    ($(#[$doc:meta])* $t:ident, |$s:ident| $weights:expr) => {
        impl<C: Compressible> $t<C> {
            /// The norm of each coefficient's basis function (None: all 1).
            fn atom_weights(&self) -> Option<&[f64]> {
                let $s = self;
                $weights
            }

            /// The weight of coefficient i in the thresholds.
            fn atom_weight(&self, i: usize) -> f64 {
                self.atom_weights().map_or(1.0, |w| w[i])
            }
        }

        $(#[$doc])*
        impl<C: Compressible> Compressible for $t<C> {
            type Sparse = SparseSphere<C::Sparse>;
            const DEPTH: usize = 1 + C::DEPTH;
            fn compress_with(
                &self,
                thr: f64,
                inner: &[f64],
                ctx: &CompressCtx,
            ) -> Option<Self::Sparse> {
                compress_directional(&self.coeffs, |i| self.atom_weight(i), thr, inner, ctx)
            }
            fn kept_scalars(s: &Self::Sparse) -> usize {
                s.items.iter().map(|(_, k)| C::kept_scalars(k)).sum()
            }
            fn critical_scales(
                &self,
                thr: f64,
                inner: &[f64],
                ctx: &CompressCtx,
                bound: f64,
                hist: &mut ScaleHistogram,
            ) {
                let weight = |i: usize| self.atom_weight(i);
                critical_directional(&self.coeffs, weight, (thr, inner, ctx, bound), false, hist);
            }
            fn critical_scales_par(
                &self,
                thr: f64,
                inner: &[f64],
                ctx: &CompressCtx,
                bound: f64,
                hist: &mut ScaleHistogram,
            ) {
                let weight = |i: usize| self.atom_weight(i);
                critical_directional(&self.coeffs, weight, (thr, inner, ctx, bound), true, hist);
            }
            fn stored_bytes(s: &Self::Sparse) -> usize {
                s.items
                    .iter()
                    .map(|(_, k)| DIRECTIONAL_COEFF_BYTES + C::stored_bytes(k))
                    .sum()
            }
            #[inline]
            fn accumulate(s: &Self::Sparse, w: f64, paths: &[&[PathWeight]], acc: &mut [f64]) {
                let (here, rest) = paths.split_first().expect("one path per directional space");
                for pw in *here {
                    if let Some(k) = s.get(pw.index) {
                        C::accumulate(k, w * pw.weight, rest, acc);
                    }
                }
            }
            fn flatten(s: &Self::Sparse, depth: usize, flat: &mut FlatTree) {
                flat.push_set(depth, s.slot.len(), s.items.iter().map(|(i, _)| *i));
                for (_, k) in &s.items {
                    C::flatten(k, depth + 1, flat);
                }
            }
        }
    };
}

directional_compressible!(
    /// The spherical Haar space (orthonormal: every basis function has norm 1).
    SphereCoeffs,
    |_s| None
);
directional_compressible!(
    /// The angular space of a μ-only phase function (module [`super::line`]): each
    /// coefficient weighted by the solid-angle norm of its atom.
    LineCoeffs,
    |s| Some(s.space.atom_norms())
);
directional_compressible!(
    /// A vertex space (DESIGN §3.2): as the Haar space, with each coefficient weighted by the
    /// norm of its basis function (the lifted bases are not orthonormal).
    VertexCoeffs,
    |s| Some(s.space.atom_norms())
);

/// The evaluation layout of a compressed function of one direction in a vertex space: for
/// every vertex, the kept coefficients its synthesised value reads (the synthesis row of
/// [`super::lifting::VertexMesh::synthesis_rows`] restricted to the kept set), as (leaf number of the flat
/// tree, weight). A point value is then three short rows blended barycentrically, instead of
/// the whole adjoint propagation per evaluation: thresholding leaves most of a row's
/// coefficients out. Built once per compressed quantity (one propagation per vertex, in
/// parallel).
#[derive(Clone, Debug, Default)]
pub struct VertexRows {
    starts: Vec<u32>,
    leaf: Vec<u32>,
    weight: Vec<f64>,
}

impl VertexRows {
    /// The rows of the one-space flat tree `root` over `space`.
    ///
    /// # Panics
    /// If `root` does not have one directional space of `space`'s coefficient count.
    #[must_use]
    pub fn new(space: &VertexSpace, root: &FlatTree) -> VertexRows {
        assert_eq!(root.depth(), 1, "one directional space");
        assert_eq!(root.space(0).len(), space.len(), "the space's coefficients");
        use rayon::prelude::*;
        let rows: Vec<Vec<(u32, f64)>> = (0..space.len() as u32)
            .into_par_iter()
            .map_init(
                || (space.mesh.path_scratch(), Vec::new()),
                |(s, out), v| {
                    space.mesh.synthesis_rows(space.basis, &[(v, 1.0)], out, s);
                    let mut row: Vec<(u32, f64)> = out
                        .iter()
                        .filter_map(|p| root.space(0).find(0, p.index).map(|n| (n, p.weight)))
                        .collect();
                    row.sort_unstable_by_key(|r| r.0);
                    row
                },
            )
            .collect();
        let mut r = VertexRows {
            starts: Vec::with_capacity(rows.len() + 1),
            ..VertexRows::default()
        };
        r.starts.push(0);
        for row in rows {
            for (n, w) in row {
                r.leaf.push(n);
                r.weight.push(w);
            }
            r.starts.push(r.leaf.len() as u32);
        }
        r
    }

    /// Adds `w` times the value at direction `d` to `acc` (the dense innermost coefficient
    /// vector); false for a direction that is not finite and non-zero.
    #[inline]
    pub fn accumulate(
        &self,
        space: &VertexSpace,
        root: &FlatTree,
        w: f64,
        d: glam::DVec3,
        acc: &mut [f64],
    ) -> bool {
        let Some((t, bary)) = space.mesh.corners(d) else {
            return false;
        };
        // The three rows are sorted by leaf and share most coarse coefficients: a three-way
        // merge adds each leaf once, with its blended weight.
        let row = |v: u32| {
            let (a, z) = (
                self.starts[v as usize] as usize,
                self.starts[v as usize + 1] as usize,
            );
            (&self.leaf[a..z], &self.weight[a..z])
        };
        let rows = [row(t[0]), row(t[1]), row(t[2])];
        let mut at = [0usize; 3];
        loop {
            let mut n = u32::MAX;
            for (k, (leaf, _)) in rows.iter().enumerate() {
                if let Some(&m) = leaf.get(at[k]) {
                    n = n.min(m);
                }
            }
            if n == u32::MAX {
                break;
            }
            let mut x = 0.0;
            for (k, (leaf, weight)) in rows.iter().enumerate() {
                if leaf.get(at[k]) == Some(&n) {
                    x += bary[k] * weight[at[k]];
                    at[k] += 1;
                }
            }
            root.add_leaf(n, w * x, acc);
        }
        true
    }
}

/// One 64-coefficient word of a [`RankSets`] set: which coefficients are kept, and the global
/// number of the first kept one in the word.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
struct RankWord {
    bits: u64,
    first: u32,
}

/// The kept coefficients of every node of one directional space in a [`FlatTree`], as bit sets
/// with O(1) rank: one set per node of the enclosing space (set s belongs to the enclosing
/// space's kept coefficient number s), and the kept coefficients of all sets numbered
/// consecutively, set after set, in index order. A lookup reads one 16-byte word.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RankSets {
    /// Coefficient count of the space.
    len: usize,
    /// 64-bit words per set, ⌈len / 64⌉.
    words_per_set: usize,
    /// Set s occupies `words[s·W .. (s + 1)·W]`.
    words: Vec<RankWord>,
    /// Kept coefficients over all sets so far.
    count: u32,
}

impl RankSets {
    fn new(len: usize) -> RankSets {
        RankSets {
            len,
            words_per_set: len.div_ceil(64),
            words: Vec::new(),
            count: 0,
        }
    }

    /// Appends a set with the given strictly increasing indices (below `len`).
    fn push(&mut self, indices: impl Iterator<Item = u32>) {
        let set = self.open();
        for i in indices {
            self.mark(set, i);
        }
        self.close(set);
    }

    /// Appends an empty set; returns its number.
    fn open(&mut self) -> u32 {
        let set = self.sets() as u32;
        self.words
            .resize(self.words.len() + self.words_per_set, RankWord::default());
        set
    }

    /// Marks coefficient `index` (below `len`) kept in the open set `set`.
    #[inline]
    fn mark(&mut self, set: u32, index: u32) {
        debug_assert!(
            (index as usize) < self.len,
            "index below the coefficient count"
        );
        mark_in(&mut self.words, self.words_per_set, set, index);
    }

    /// Numbers the kept coefficients of the last set, after those of every earlier set.
    fn close(&mut self, set: u32) {
        close_in(&mut self.words, self.words_per_set, set, &mut self.count);
    }

    /// Coefficient count of the space.
    #[must_use]
    pub fn len(&self) -> usize {
        self.len
    }

    /// True for a space without coefficients.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of kept coefficients of set `set`.
    #[must_use]
    pub fn kept_in(&self, set: u32) -> usize {
        self.set_words(set)
            .iter()
            .map(|w| w.bits.count_ones() as usize)
            .sum()
    }

    /// The kept coefficients of set `set`, in index order: (coefficient index, global number).
    pub fn iter(&self, set: u32) -> impl Iterator<Item = (u32, u32)> + '_ {
        self.set_words(set).iter().enumerate().flat_map(|(w, rw)| {
            let mut bits = rw.bits;
            let mut n = rw.first;
            std::iter::from_fn(move || {
                (bits != 0).then(|| {
                    let b = bits.trailing_zeros();
                    bits &= bits - 1;
                    n += 1;
                    ((w * 64) as u32 + b, n - 1)
                })
            })
        })
    }

    fn set_words(&self, set: u32) -> &[RankWord] {
        let base = set as usize * self.words_per_set;
        &self.words[base..base + self.words_per_set]
    }

    /// Number of sets.
    #[must_use]
    pub fn sets(&self) -> usize {
        self.words
            .len()
            .checked_div(self.words_per_set)
            .unwrap_or(0)
    }

    /// Total kept coefficients over all sets.
    #[must_use]
    pub fn kept(&self) -> usize {
        self.count as usize
    }

    /// The global number of coefficient `index` in set `set` if it is kept.
    ///
    /// # Panics
    /// If `set` is not below [`RankSets::sets`] or `index` not below the coefficient count.
    #[inline]
    #[must_use]
    pub fn find(&self, set: u32, index: u32) -> Option<u32> {
        debug_assert!((index as usize) < self.len);
        let w = self.words[set as usize * self.words_per_set + index as usize / 64];
        let bit = 1u64 << (index % 64);
        (w.bits & bit != 0).then(|| w.first + (w.bits & (bit - 1)).count_ones())
    }
}

/// Marks coefficient `index` kept in set `set` of `words` (`wps` words a set).
#[inline]
fn mark_in(words: &mut [RankWord], wps: usize, set: u32, index: u32) {
    words[set as usize * wps + index as usize / 64].bits |= 1u64 << (index % 64);
}

/// Numbers the kept coefficients of set `set` of `words` from `count` on (advanced past them).
fn close_in(words: &mut [RankWord], wps: usize, set: u32, count: &mut u32) {
    let base = set as usize * wps;
    for w in &mut words[base..base + wps] {
        w.first = *count;
        *count += w.bits.count_ones();
    }
}

/// A compressed quantity flattened for evaluation: per directional space, outer first, the
/// kept sets of its nodes as [`RankSets`]; then every innermost value (a sparse spectrum, or
/// one scalar with index 0) as a run of (index, value) pairs in three flat arrays, in the
/// numbering of the last space. Values are stored as f32. [`FlatTree::accumulate`] adds
/// exactly the same products in the same order as [`Compressible::accumulate`] on the nested
/// form (which rounds its values to f32 as it adds them), so the two agree bitwise, but it
/// chases no pointers and reads a few contiguous arrays instead of one small
/// allocation per node and a 4-byte slot per coefficient of every node.
#[derive(Clone, Default, PartialEq)]
pub struct FlatTree {
    spaces: Vec<RankSets>,
    /// Leaf n's pairs are `index[starts[n]..starts[n + 1]]`, `value[..]` likewise.
    starts: Vec<u32>,
    index: Vec<u16>,
    /// Stored as f32 (DESIGN §3.4b): half the bytes of a selection to write and of a
    /// path's leaves to read; sums are formed in f64.
    value: Vec<f32>,
}

impl std::fmt::Debug for FlatTree {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FlatTree")
            .field(
                "kept_per_space",
                &self.spaces.iter().map(RankSets::kept).collect::<Vec<_>>(),
            )
            .field("leaf_values", &self.value.len())
            .finish()
    }
}

impl FlatTree {
    /// Flattens the compressed form `s` of a quantity of type `Q` (at least one directional
    /// space).
    ///
    /// ```
    /// use std::sync::Arc;
    /// use waverad::wavelet::nested::{Compressible, FlatTree, compress_quantity, ThresholdMode};
    /// use waverad::wavelet::octa::Domain;
    /// use waverad::wavelet::sphere::SphereCoeffs;
    /// use waverad::wavelet::sphere::{PathWeight, SphereMesh};
    /// let mesh = SphereMesh::shared(Domain::Sphere, 2);
    /// let f: Vec<f64> = (0..mesh.len()).map(|i| (i % 7) as f64).collect();
    /// let q = SphereCoeffs { coeffs: mesh.analyze(&f), mesh: mesh.clone() };
    /// let s = compress_quantity(&q, &[0.0], false, ThresholdMode::Generic, None).unwrap();
    /// let flat = FlatTree::new::<SphereCoeffs<f64>>(&s);
    /// let mut w = [PathWeight { index: 0, weight: 0.0 }; 16];
    /// let n = mesh.path_weights(mesh.leaf_triangles()[5].centroid(), &mut w).unwrap();
    /// let (mut a, mut b) = ([0.0], [0.0]);
    /// flat.accumulate(1.0, &[&w[..n]], &mut a);
    /// SphereCoeffs::<f64>::accumulate(&s, 1.0, &[&w[..n]], &mut b);
    /// assert_eq!(a, b);
    /// // Exact up to the f32 rounding of the stored coefficients.
    /// assert!((a[0] - f[5]).abs() < 1e-5);
    /// ```
    #[must_use]
    pub fn new<Q: Compressible>(s: &Q::Sparse) -> FlatTree {
        let mut flat = FlatTree {
            starts: vec![0],
            ..FlatTree::default()
        };
        Q::flatten(s, 0, &mut flat);
        flat
    }

    /// Number of directional spaces.
    #[must_use]
    pub fn depth(&self) -> usize {
        self.spaces.len()
    }

    fn push_set(&mut self, depth: usize, len: usize, indices: impl Iterator<Item = u32>) {
        if self.spaces.len() == depth {
            self.spaces.push(RankSets::new(len));
        }
        self.spaces[depth].push(indices);
    }

    /// An empty tree over directional spaces of `lens` coefficients (outer first), to be
    /// filled depth first (what a decoder does): [`FlatTree::open_set`], then per kept
    /// coefficient in increasing index order [`FlatTree::mark`] followed by its inner node
    /// (a set one space further in, or a leaf), then [`FlatTree::close_set`].
    #[must_use]
    pub fn with_spaces(lens: &[usize]) -> FlatTree {
        FlatTree {
            spaces: lens.iter().map(|&l| RankSets::new(l)).collect(),
            starts: vec![0],
            index: Vec::new(),
            value: Vec::new(),
        }
    }

    /// Appends parts filled in place and in parallel: part p opens `sizes[p].sets[d − from]`
    /// sets of space d (for each space from `from` on) and adds `sizes[p].leaves` leaves of
    /// `sizes[p].values` pairs in all, through the [`FlatPart`] that `fill(scratch, p, …)` is
    /// given (`scratch` made by `init`, one per parallel job, as rayon's `map_init`).
    /// The parts come after everything already here, in order: the same tree as filling them
    /// one after another with [`FlatTree::open_set`], [`FlatTree::mark`],
    /// [`FlatTree::close_set`] and [`FlatTree::push_leaf`], but every array is allocated once
    /// at its final size and nothing is copied.
    /// Returns what each `fill` returned, in part order.
    ///
    /// # Panics
    /// If `from` is above the depth, a size has not one set count per space from `from` on,
    /// or a part does not fill exactly its size.
    pub(crate) fn fill_parts<T, S, I, F>(
        &mut self,
        from: usize,
        sizes: &[PartSize],
        init: I,
        fill: F,
    ) -> Vec<T>
    where
        T: Send,
        I: Fn() -> S + Sync + Send,
        F: Fn(&mut S, usize, &mut FlatPart<'_>) -> T + Sync + Send,
    {
        use rayon::prelude::*;
        let depth = self.spaces.len();
        assert!(
            from <= depth,
            "parts start inside the tree or at its leaves"
        );
        assert!(
            sizes.iter().all(|s| s.sets.len() == depth - from),
            "one set count per space from {from} on"
        );
        // Kept coefficients of space d in a part: the sets of space d + 1 it opens, or its
        // leaves for the innermost space.
        let kept = |s: &PartSize, d: usize| -> usize {
            if d + 1 < depth {
                s.sets[d + 1 - from]
            } else {
                s.leaves
            }
        };
        let total_leaves: usize = sizes.iter().map(|s| s.leaves).sum();
        let total_values: usize = sizes.iter().map(|s| s.values).sum();
        let leaf0 = self.starts.len();
        let value0 = self.value.len();
        self.starts.resize(leaf0 + total_leaves, 0);
        // Fresh pair arrays come zeroed from the allocator: their pages are first touched by
        // the parallel fill, not here.
        if self.index.is_empty() {
            self.index = vec![0; total_values];
            self.value = vec![0.0; total_values];
        } else {
            self.index.resize(value0 + total_values, 0);
            self.value.resize(value0 + total_values, 0.0);
        }
        // Each space's new words, split per part, with the part's first global number.
        let mut space_parts: Vec<Vec<PartSpace<'_>>> =
            (0..sizes.len()).map(|_| Vec::new()).collect();
        for (d, rs) in self.spaces.iter_mut().enumerate().skip(from) {
            let wps = rs.words_per_set;
            let sets: usize = sizes.iter().map(|s| s.sets[d - from]).sum();
            let old = rs.words.len();
            rs.words.resize(old + sets * wps, RankWord::default());
            let mut rest = &mut rs.words[old..];
            let mut count = rs.count;
            for (p, s) in sizes.iter().enumerate() {
                let (mine, tail) = rest.split_at_mut(s.sets[d - from] * wps);
                rest = tail;
                space_parts[p].push(PartSpace {
                    words: mine,
                    words_per_set: wps,
                    len: rs.len,
                    next_set: 0,
                    count,
                });
                count += kept(s, d) as u32;
            }
            rs.count = count;
        }
        let mut parts = Vec::with_capacity(sizes.len());
        let (mut starts, mut index, mut value) = (
            &mut self.starts[leaf0..],
            &mut self.index[value0..],
            &mut self.value[value0..],
        );
        let mut base = value0;
        for (s, spaces) in sizes.iter().zip(space_parts) {
            let (st, st_rest) = starts.split_at_mut(s.leaves);
            let (ix, ix_rest) = index.split_at_mut(s.values);
            let (va, va_rest) = value.split_at_mut(s.values);
            (starts, index, value) = (st_rest, ix_rest, va_rest);
            parts.push(FlatPart {
                from,
                spaces,
                starts: st,
                leaf: 0,
                index: ix,
                value: va,
                base: base as u32,
                at: 0,
            });
            base += s.values;
        }
        parts
            .par_iter_mut()
            .enumerate()
            .map_init(init, |scratch, (p, part)| {
                let t = fill(scratch, p, part);
                part.assert_full();
                t
            })
            .collect()
    }

    /// Reserves room for `values` more leaf pairs.
    pub fn reserve_leaf_values(&mut self, values: usize) {
        self.index.reserve(values);
        self.value.reserve(values);
    }

    /// Opens the next set of space `depth`; returns its number.
    ///
    /// # Panics
    /// If the tree has no space `depth`.
    pub(crate) fn open_set(&mut self, depth: usize) -> u32 {
        self.spaces[depth].open()
    }

    /// Marks coefficient `index` kept in the open set `set` of space `depth`. Indices must be
    /// marked in increasing order, each before its inner node is added.
    ///
    /// # Panics
    /// If `index` is not below the space's coefficient count.
    #[inline]
    pub(crate) fn mark(&mut self, depth: usize, set: u32, index: u32) {
        assert!(
            (index as usize) < self.spaces[depth].len,
            "coefficient index {index} out of range"
        );
        self.spaces[depth].mark(set, index);
    }

    /// Closes set `set` of space `depth` (the last one opened there).
    pub fn close_set(&mut self, depth: usize, set: u32) {
        self.spaces[depth].close(set);
    }

    /// The leaf index array, for a decoder that appends one leaf's indices directly and then
    /// ends it with [`FlatTree::end_leaf_indices`] (no iterator per leaf).
    pub(crate) fn leaf_indices(&mut self) -> &mut Vec<u16> {
        &mut self.index
    }

    /// Ends a leaf whose indices were appended through [`FlatTree::leaf_indices`] and whose
    /// values come later ([`FlatTree::values_mut`]): a decoder that reads the structure
    /// first and every value afterwards in one pass.
    pub(crate) fn end_leaf_indices(&mut self) {
        self.starts.push(self.index.len() as u32);
    }

    /// The value array, for a decoder that fills it after the structure
    /// ([`FlatTree::end_leaf_indices`]): resized to one value per stored index.
    pub(crate) fn values_mut(&mut self) -> &mut Vec<f32> {
        &mut self.value
    }

    /// Number of stored (index, value) pairs, counted by their indices.
    pub(crate) fn stored_indices(&self) -> usize {
        self.index.len()
    }

    /// Reserves room for `leaves` more leaves.
    pub(crate) fn reserve_leaves(&mut self, leaves: usize) {
        self.starts.reserve(leaves);
    }

    /// Appends one innermost value: (spectral coefficient index, value) pairs, each index once
    /// (in increasing order from a nested form; a selection writes them by decreasing
    /// magnitude, see [`FlatTree::leaf_sorted`]), or one pair (0, value) for a monochrome
    /// quantity.
    pub fn push_leaf(&mut self, pairs: impl IntoIterator<Item = (u16, f64)>) {
        for (i, v) in pairs {
            self.index.push(i);
            self.value.push(v as f32);
        }
        self.starts.push(self.value.len() as u32);
    }

    /// The directional space `depth` (outer first).
    ///
    /// # Panics
    /// If there is no such space.
    #[must_use]
    pub fn space(&self, depth: usize) -> &RankSets {
        &self.spaces[depth]
    }

    /// Number of leaves (kept coefficients of the innermost directional space).
    #[must_use]
    pub fn leaves(&self) -> usize {
        self.starts.len() - 1
    }

    /// Leaf `n`: its (index, value) pairs as two parallel slices.
    ///
    /// # Panics
    /// If `n` is not below [`FlatTree::leaves`].
    #[must_use]
    pub fn leaf(&self, n: u32) -> (&[u16], &[f32]) {
        let (a, b) = (
            self.starts[n as usize] as usize,
            self.starts[n as usize + 1] as usize,
        );
        (&self.index[a..b], &self.value[a..b])
    }

    /// Leaf `n`'s pairs in increasing index order, into `out`. A leaf holds each index once
    /// but in no fixed order: evaluation adds every pair into its own slot, so the order
    /// changes no sum, and a re-threshold writes a leaf as the index keeps it (by decreasing
    /// magnitude) without sorting it. What needs the order (the asset encoders) reads it here.
    pub fn leaf_sorted(&self, n: u32, out: &mut Vec<(u16, f32)>) {
        let (index, value) = self.leaf(n);
        out.clear();
        out.extend(index.iter().copied().zip(value.iter().copied()));
        if !index.is_sorted() {
            out.sort_unstable_by_key(|p| p.0);
        }
    }

    /// The highest spectral index of any kept value, plus one (1 with none).
    #[must_use]
    pub fn spectral_len(&self) -> usize {
        self.index.iter().max().map_or(1, |m| usize::from(*m) + 1)
    }

    /// Number of innermost scalars stored.
    #[must_use]
    pub fn kept_scalars(&self) -> usize {
        self.value.len()
    }

    /// Adds `w` times leaf `n` to the dense coefficient vector `acc` (as
    /// [`Compressible::accumulate`] adds an innermost value).
    ///
    /// # Panics
    /// If `n` is not below [`FlatTree::leaves`] or `acc` is too short.
    #[inline]
    pub fn add_leaf(&self, n: u32, w: f64, acc: &mut [f64]) {
        let (index, value) = self.leaf(n);
        for (&i, &v) in index.iter().zip(value) {
            acc[i as usize] += w * f64::from(v);
        }
    }

    /// Adds `w` times the value at the directions whose path weights are `paths` (one slice
    /// per directional space, outer first) to `acc`, as [`Compressible::accumulate`] does on
    /// the nested form (the same sums in the same order). Allocates nothing.
    ///
    /// # Panics
    /// If `paths` has fewer slices than the tree has spaces, a path index is out of range, or
    /// `acc` is shorter than the innermost coefficient count.
    #[inline]
    pub fn accumulate(&self, w: f64, paths: &[&[PathWeight]], acc: &mut [f64]) {
        match (self.spaces.as_slice(), paths) {
            ([outer], [p0, ..]) => {
                for pw in *p0 {
                    if let Some(n) = outer.find(0, pw.index) {
                        self.add_leaf(n, w * pw.weight, acc);
                    }
                }
            }
            ([outer, inner], [p0, p1, ..]) => {
                for pw in *p0 {
                    if let Some(o) = outer.find(0, pw.index) {
                        let wo = w * pw.weight;
                        for qw in *p1 {
                            if let Some(n) = inner.find(o, qw.index) {
                                self.add_leaf(n, wo * qw.weight, acc);
                            }
                        }
                    }
                }
            }
            _ => self.accumulate_from(0, 0, w, paths, acc),
        }
    }

    /// The general recursion of [`FlatTree::accumulate`] from node `set` of space `depth`.
    fn accumulate_from(
        &self,
        depth: usize,
        set: u32,
        w: f64,
        paths: &[&[PathWeight]],
        acc: &mut [f64],
    ) {
        let last = depth + 1 == self.spaces.len();
        for pw in paths[depth] {
            if let Some(n) = self.spaces[depth].find(set, pw.index) {
                if last {
                    self.add_leaf(n, w * pw.weight, acc);
                } else {
                    self.accumulate_from(depth + 1, n, w * pw.weight, paths, acc);
                }
            }
        }
    }
}

/// The size of one part of a [`FlatTree`] filled in place ([`FlatTree::fill_parts`]).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub(crate) struct PartSize {
    /// Sets opened in each space, from the part's first space on.
    pub sets: Vec<usize>,
    /// Leaves added.
    pub leaves: usize,
    /// Leaf pairs added.
    pub values: usize,
}

/// One space's share of a [`FlatPart`].
struct PartSpace<'a> {
    words: &'a mut [RankWord],
    words_per_set: usize,
    len: usize,
    /// The next set this part opens (numbered within the part).
    next_set: usize,
    /// Global number of the next kept coefficient.
    count: u32,
}

/// One part of a [`FlatTree`] filled in place ([`FlatTree::fill_parts`]): the same calls as
/// on the tree, writing into the part's own slices of its final arrays.
pub(crate) struct FlatPart<'a> {
    from: usize,
    spaces: Vec<PartSpace<'a>>,
    /// The end offsets of this part's leaves (the tree's `starts[1..]` share).
    starts: &'a mut [u32],
    leaf: usize,
    index: &'a mut [u16],
    value: &'a mut [f32],
    /// Global position of this part's first pair.
    base: u32,
    at: usize,
}

impl FlatPart<'_> {
    /// Opens the next set of space `depth`; returns its number within the part.
    pub(crate) fn open_set(&mut self, depth: usize) -> u32 {
        let s = &mut self.spaces[depth - self.from];
        s.next_set += 1;
        (s.next_set - 1) as u32
    }

    /// Marks coefficient `index` kept in the part's open set `set` of space `depth`
    /// (increasing order, as [`FlatTree::mark`]).
    ///
    /// # Panics
    /// If `index` is not below the space's coefficient count.
    #[inline]
    pub(crate) fn mark(&mut self, depth: usize, set: u32, index: u32) {
        let s = &mut self.spaces[depth - self.from];
        assert!(
            (index as usize) < s.len,
            "coefficient index {index} out of range"
        );
        mark_in(s.words, s.words_per_set, set, index);
    }

    /// Closes set `set` of space `depth` (the last one opened there).
    pub(crate) fn close_set(&mut self, depth: usize, set: u32) {
        let s = &mut self.spaces[depth - self.from];
        close_in(s.words, s.words_per_set, set, &mut s.count);
    }

    /// Adds a leaf of `n` pairs and returns their index and value slots (each index once, in
    /// any order, as [`FlatTree::push_leaf`]'s pairs).
    #[inline]
    pub(crate) fn leaf_slots(&mut self, n: usize) -> (&mut [u16], &mut [f32]) {
        let a = self.at;
        self.at += n;
        self.starts[self.leaf] = self.base + self.at as u32;
        self.leaf += 1;
        (&mut self.index[a..self.at], &mut self.value[a..self.at])
    }

    /// Panics unless the part was filled exactly to its size.
    fn assert_full(&self) {
        assert!(
            self.leaf == self.starts.len()
                && self.at == self.value.len()
                && self
                    .spaces
                    .iter()
                    .all(|s| s.next_set * s.words_per_set == s.words.len()),
            "a part of a flat tree filled to its size"
        );
    }
}

/// The absolute threshold inside kept coefficient `c` (ε·d adaptive, ε·D otherwise) and the
/// relative thresholds of the spaces further in.
fn inner_threshold<'a, C: CoeffSpace>(
    c: &C,
    inner: &'a [f64],
    ctx: &CompressCtx,
) -> (f64, &'a [f64]) {
    match inner.split_first() {
        None => (0.0, inner),
        Some((&e, rest)) if ctx.adaptive => (e * c.range(), rest),
        Some((&e, rest)) => (e * ctx.global_range, rest),
    }
}

fn critical_of_coefficient<C: Compressible>(
    c: &C,
    weight: f64,
    thr: f64,
    inner: &[f64],
    ctx: &CompressCtx,
    bound: f64,
    hist: &mut ScaleHistogram,
) {
    let n = c.norm() * weight;
    if n == 0.0 {
        return;
    }
    let here = bound.min(if thr > 0.0 { n / thr } else { f64::INFINITY });
    let (inner_thr, rest) = inner_threshold(c, inner, ctx);
    c.critical_scales(inner_thr, rest, ctx, here, hist);
}

/// A histogram of critical threshold scales on a logarithmic axis (10⁻¹⁸ … 10⁸, 5,000 bins
/// per decade: a bin is 0.046 % wide), with a separate count for scalars kept at any scale.
#[derive(Clone, Debug)]
pub struct ScaleHistogram {
    bins: Vec<u64>,
    infinite: u64,
}

const HIST_LO: f64 = -18.0;
const HIST_DECADES: f64 = 26.0;
const HIST_PER_DECADE: f64 = 5_000.0;

impl ScaleHistogram {
    /// An empty histogram.
    #[must_use]
    pub fn new() -> ScaleHistogram {
        ScaleHistogram {
            bins: vec![0; (HIST_DECADES * HIST_PER_DECADE) as usize],
            infinite: 0,
        }
    }
    fn bin(s: f64) -> usize {
        let x = (s.log10() - HIST_LO) * HIST_PER_DECADE;
        (x.max(0.0) as usize).min((HIST_DECADES * HIST_PER_DECADE) as usize - 1)
    }
    /// The lower edge of bin `b`.
    #[must_use]
    pub fn edge(b: usize) -> f64 {
        10f64.powf(HIST_LO + b as f64 / HIST_PER_DECADE)
    }
    /// Records one critical scale.
    pub fn add(&mut self, s: f64) {
        if s.is_infinite() {
            self.infinite += 1;
        } else if s >= Self::edge(0) {
            // Scales below the histogram's range are dropped at every scale it can return.
            self.bins[Self::bin(s)] += 1;
        }
    }
    /// Number of scalars recorded (kept at the smallest scale).
    #[must_use]
    pub fn count(&self) -> usize {
        (self.bins.iter().sum::<u64>() + self.infinite) as usize
    }

    /// Adds another histogram.
    pub fn merge(&mut self, o: &ScaleHistogram) {
        for (a, b) in self.bins.iter_mut().zip(&o.bins) {
            *a += b;
        }
        self.infinite += o.infinite;
    }
    /// The scale whose kept count (scalars with critical scale ≥ it) is nearest to `target`:
    /// (scale, count at that scale).
    #[must_use]
    pub fn scale_for_count(&self, target: usize) -> (f64, usize) {
        let mut cum = self.infinite as usize;
        let mut best = (Self::edge(self.bins.len() - 1) * 10.0, cum);
        for b in (0..self.bins.len()).rev() {
            let next = cum + self.bins[b] as usize;
            if next.abs_diff(target) < best.1.abs_diff(target) {
                best = (Self::edge(b), next);
            }
            cum = next;
            if cum > target && best.1 != 0 && cum.abs_diff(target) > best.1.abs_diff(target) {
                break;
            }
        }
        best
    }
}

impl Default for ScaleHistogram {
    fn default() -> Self {
        Self::new()
    }
}

/// The histogram of critical scales of a whole quantity for relative thresholds `eps`.
#[must_use]
pub fn critical_histogram<Q: Compressible>(
    q: &Q,
    eps: &[f64],
    adaptive: bool,
    mode: ThresholdMode,
    plan: Option<Arc<Plan>>,
) -> ScaleHistogram {
    let range = q.range();
    let ctx = CompressCtx {
        adaptive: adaptive && mode == ThresholdMode::Generic,
        global_range: range,
        plan,
    };
    let e = effective_eps(eps, mode);
    let mut h = ScaleHistogram::new();
    q.critical_scales_par(e[0] * range, &e[1..], &ctx, f64::INFINITY, &mut h);
    h
}

/// The thresholds a mode applies: as given (generic), or only the innermost (global).
#[must_use]
pub fn effective_eps(eps: &[f64], mode: ThresholdMode) -> Vec<f64> {
    match mode {
        ThresholdMode::Generic => eps.to_vec(),
        ThresholdMode::Global => {
            let mut e = vec![0.0; eps.len()];
            if let (Some(l), Some(last)) = (e.last_mut(), eps.last()) {
                *l = *last;
            }
            e
        }
    }
}

/// How the per-space thresholds are applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ThresholdMode {
    /// Outer space first, then inside every kept coefficient (DESIGN §3.4).
    Generic,
    /// One threshold on the innermost scalars only (for comparison).
    Global,
}

/// Compresses a quantity with relative thresholds `eps` (one per space, outer first; the
/// absolute threshold of the outermost space is ε₀·D, D the range of the quantity).
///
/// # Panics
/// If `eps.len() != Q::DEPTH`.
#[must_use]
pub fn compress_quantity<Q: Compressible>(
    q: &Q,
    eps: &[f64],
    adaptive: bool,
    mode: ThresholdMode,
    plan: Option<Arc<Plan>>,
) -> Option<Q::Sparse> {
    assert_eq!(eps.len(), Q::DEPTH, "one threshold per space");
    let range = q.range();
    let ctx = CompressCtx {
        adaptive: adaptive && mode == ThresholdMode::Generic,
        global_range: range,
        plan,
    };
    let e = effective_eps(eps, mode);
    q.compress_with(e[0] * range, &e[1..], &ctx)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::octa::Domain;
    use crate::wavelet::sphere::SphereMesh;
    use crate::wavelet::{Mode, Planner};
    use glam::DVec3;

    fn reflectance(
        mesh: &Arc<SphereMesh>,
        n_lambda: usize,
    ) -> (Vec<Vec<f64>>, SphereCoeffs<Vec<f64>>) {
        let tris = mesh.leaf_triangles();
        let leaves: Vec<Vec<f64>> = tris
            .iter()
            .map(|t| {
                let d = t.centroid();
                (0..n_lambda)
                    .map(|k| {
                        let l = k as f64 / n_lambda as f64;
                        (0.2 + 0.8 * d.z.max(0.0).powi(8)) * (0.5 + 0.5 * l) + 0.05 * d.x
                    })
                    .collect()
            })
            .collect();
        let coeffs = mesh.analyze(&leaves);
        (
            leaves,
            SphereCoeffs {
                coeffs,
                mesh: mesh.clone(),
            },
        )
    }

    fn reconstruct(
        sparse: &SparseSphere<SparseSpectrum>,
        mesh: &SphereMesh,
        plan: &Plan,
        d: DVec3,
    ) -> Vec<f64> {
        let mut w = [PathWeight {
            index: 0,
            weight: 0.0,
        }; 64];
        let n = mesh.path_weights(d, &mut w).unwrap();
        let mut acc = vec![0.0; plan.coeff_len()];
        <SphereCoeffs<Vec<f64>> as Compressible>::accumulate(sparse, 1.0, &[&w[..n]], &mut acc);
        plan.synthesize(&acc)
    }

    #[test]
    fn zero_thresholds_are_lossless_and_eval_is_pointwise() {
        let mesh = SphereMesh::shared(Domain::Sphere, 3);
        let plan = Planner::global()
            .plan("db2", Mode::Periodization, 16, 2)
            .unwrap();
        let (leaves, q) = reflectance(&mesh, 16);
        let s = compress_quantity(
            &q,
            &[0.0, 0.0],
            false,
            ThresholdMode::Generic,
            Some(plan.clone()),
        )
        .unwrap();
        let tris = mesh.leaf_triangles();
        for (t, leaf) in tris.iter().zip(&leaves).step_by(17) {
            let got = reconstruct(&s, &mesh, &plan, t.centroid());
            // Values are added as the f32 the flat tree stores.
            for (a, b) in got.iter().zip(leaf) {
                assert!((a - b).abs() < 1e-6 * b.abs().max(1.0), "{a} vs {b}");
            }
        }
    }

    #[test]
    fn larger_thresholds_keep_fewer_and_err_more() {
        // Haar periodization and the spherical Haar are orthonormal and the kept sets are
        // nested as ε grows (adaptive or not), so kept counts fall and e(L2) rises.
        let mesh = SphereMesh::shared(Domain::Sphere, 3);
        let plan = Planner::global()
            .plan("haar", Mode::Periodization, 16, 3)
            .unwrap();
        let (leaves, q) = reflectance(&mesh, 16);
        let tris = mesh.leaf_triangles();
        let error = |s: &SparseSphere<SparseSpectrum>| {
            let (mut num, mut den) = (0.0, 0.0);
            for ((t, leaf), a) in tris.iter().zip(&leaves).zip(mesh.leaf_areas()) {
                let r = reconstruct(s, &mesh, &plan, t.centroid());
                num += a * r
                    .iter()
                    .zip(leaf)
                    .map(|(x, y)| (x - y).powi(2))
                    .sum::<f64>();
                den += a * leaf.iter().map(|y| y * y).sum::<f64>();
            }
            (num / den).sqrt()
        };
        for adaptive in [false, true] {
            let (mut last_k, mut last_e) = (usize::MAX, -1.0);
            for eps in [1e-4, 1e-3, 1e-2, 1e-1] {
                let s = compress_quantity(
                    &q,
                    &[eps, eps],
                    adaptive,
                    ThresholdMode::Generic,
                    Some(plan.clone()),
                )
                .unwrap();
                let k = <SphereCoeffs<Vec<f64>> as Compressible>::kept_scalars(&s);
                let e = error(&s);
                assert!(k <= last_k, "adaptive={adaptive} eps {eps}: {k} > {last_k}");
                assert!(
                    e >= last_e - 1e-12,
                    "adaptive={adaptive} eps {eps}: error {e} < {last_e}"
                );
                (last_k, last_e) = (k, e);
            }
            assert!(last_e > 0.0);
        }
        // The global mode sets the outer thresholds to zero: it keeps at least every outer
        // coefficient the generic mode keeps with the same innermost threshold.
        let generic = compress_quantity(
            &q,
            &[1e-2, 1e-2],
            false,
            ThresholdMode::Generic,
            Some(plan.clone()),
        )
        .unwrap();
        let global =
            compress_quantity(&q, &[0.5, 1e-2], false, ThresholdMode::Global, Some(plan)).unwrap();
        assert!(global.items.len() >= generic.items.len());
        assert!(generic.items.iter().all(|(i, _)| global.get(*i).is_some()));
    }
}
