//! The threshold index: a quantity's full analysis kept sorted, so that any per-space
//! thresholds (or a ratio or error target) are applied without touching the coefficients they
//! drop, and without reconstructing anything (DESIGN §3.4, §3.4b).
//!
//! **What it holds.** The generic compression keeps an innermost scalar when every coefficient
//! on its chain (outer directional coefficient, inner directional coefficient, spectral
//! coefficient) passes its space's threshold. Each test compares a magnitude with ε·s, where ε
//! is the space's relative threshold and s a scale fixed by the analysis: the quantity's range
//! D (non-adaptive), or the range d of the enclosing coefficient function (adaptive). So every
//! entry has a *relative magnitude* m = magnitude / s, and an entry passes iff m ≥ ε. The index
//! stores the entries of every space grouped by parent (the kept coefficient they belong to),
//! each group sorted by decreasing m: the kept part of a group is a prefix, found by a binary
//! search. Innermost values are stored as f32 with a 16-bit index (six bytes a scalar; the
//! relative magnitude is recomputed from the value, the atom norm and the group's scale).
//!
//! **Errors without reconstruction.** Dropping innermost scalar c removes (|c|·‖ψ‖)² of
//! squared error when the composite basis is orthonormal (spherical Haar and an orthogonal 1D
//! basis in periodization mode whose atoms are orthonormal), so e(L2) before the clamp at zero
//! and the albedo scale is √(Σ dropped / Σ all), summed over the kept prefixes only. With a
//! biorthogonal or expansive spectral basis the same sum is an estimate (cross terms between
//! atoms are ignored); [`Selection::exact`] says which.
//!
//! **Cost.** A selection visits the kept groups only: O(kept nodes · log group size) for the
//! counts, plus O(kept scalars) for the energy and for building the evaluation form.

use std::sync::Arc;

use rayon::prelude::*;

use super::dwt::Plan;
use super::nested::{
    Compressible, DIRECTIONAL_COEFF_BYTES, FlatPart, FlatTree, PartSize, SPECTRAL_COEFF_BYTES,
    ThresholdMode,
};
use super::space::CoeffSpace;
use super::sphere::SphereCoeffs;

/// Bytes of a kept monochrome directional scalar (its directional item and its value), as
/// [`Compressible::stored_bytes`] counts it.
const SCALAR_LEAF_BYTES: usize = DIRECTIONAL_COEFF_BYTES + 4;

/// Context of an index build (opaque outside this module).
pub struct BuildCtx<'a> {
    adaptive: bool,
    /// 1/D, D the range of the whole quantity.
    root_inv: f64,
    plan: Option<&'a Plan>,
    /// Synthesis atom norms of the spectral plan (empty for monochrome).
    weights: &'a [f64],
}

/// The entries of one directional space that own children (all spaces but the innermost).
#[derive(Clone, Debug, Default)]
struct NodeLevel {
    /// Relative magnitude m of each entry.
    m: Vec<f64>,
    /// Coefficient index in its space.
    index: Vec<u32>,
    /// Children of entry e are entries `child[e]..child[e + 1]` of the next level (one more
    /// element than entries once the index is complete).
    child: Vec<u32>,
    /// Inverse threshold scale of the entry's children (1/d adaptive, 1/D otherwise).
    child_inv: Vec<f64>,
}

/// The innermost scalars.
#[derive(Clone, Debug, Default)]
struct LeafLevel {
    value: Vec<f32>,
    /// Low 16 bits of the coefficient index.
    index: Vec<u16>,
    /// High 16 bits, only for a directional innermost space of more than 65,536 coefficients.
    index_hi: Vec<u16>,
}

impl LeafLevel {
    #[inline]
    fn index_of(&self, e: usize) -> u32 {
        let lo = u32::from(self.index[e]);
        match self.index_hi.get(e) {
            Some(&hi) => lo | (u32::from(hi) << 16),
            None => lo,
        }
    }
}

/// A subtree of an index under construction: node levels (absolute numbering) and leaves
/// (opaque outside this module).
#[derive(Debug, Default)]
pub struct Part {
    nodes: Vec<NodeLevel>,
    leaf: LeafLevel,
    wide: bool,
}

impl Part {
    fn new(node_levels: usize, wide: bool) -> Part {
        Part {
            nodes: vec![NodeLevel::default(); node_levels],
            leaf: LeafLevel::default(),
            wide,
        }
    }

    /// Number of entries of level `lvl` (a node level, or the leaves past the last).
    fn level_len(&self, lvl: usize) -> usize {
        self.nodes
            .get(lvl)
            .map_or(self.leaf.value.len(), |n| n.index.len())
    }

    fn push_leaf(&mut self, value: f64, index: u32) {
        self.leaf.value.push(value as f32);
        self.leaf.index.push(index as u16);
        if self.wide {
            self.leaf.index_hi.push((index >> 16) as u16);
        }
    }

    /// Appends `o` (a part filled from level `from` on) after this one's entries.
    fn append(&mut self, o: Part, from: usize) {
        for lvl in from..self.nodes.len() {
            let shift = self.level_len(lvl + 1) as u32;
            let src = &o.nodes[lvl];
            let dst = &mut self.nodes[lvl];
            dst.m.extend_from_slice(&src.m);
            dst.index.extend_from_slice(&src.index);
            dst.child.extend(src.child.iter().map(|c| c + shift));
            dst.child_inv.extend_from_slice(&src.child_inv);
        }
        self.leaf.value.extend_from_slice(&o.leaf.value);
        self.leaf.index.extend_from_slice(&o.leaf.index);
        self.leaf.index_hi.extend_from_slice(&o.leaf.index_hi);
    }
}

/// A coefficient space that can be entered into a [`ThresholdIndex`].
pub trait Indexable: Compressible {
    /// True for a scalar (an innermost value of a directional space).
    const SCALAR: bool;

    /// The scalar value (for [`Indexable::SCALAR`] types).
    fn scalar(&self) -> f64 {
        0.0
    }

    /// Appends this value's own coefficients as one group at level `lvl` of `part` (with
    /// threshold scale 1/`inv`), sorted by decreasing relative magnitude, and their groups
    /// below.
    fn push_group(&self, lvl: usize, inv: f64, ctx: &BuildCtx<'_>, part: &mut Part);

    /// Coefficient count of each directional space from this one inward.
    fn space_lens(&self, out: &mut Vec<usize>);
}

/// Inverse threshold scale of the children of `c`.
fn child_inv<C: CoeffSpace>(c: &C, ctx: &BuildCtx<'_>) -> f64 {
    if ctx.adaptive {
        1.0 / c.range()
    } else {
        ctx.root_inv
    }
}

impl Indexable for f64 {
    const SCALAR: bool = true;
    fn scalar(&self) -> f64 {
        *self
    }
    fn push_group(&self, _lvl: usize, _inv: f64, _ctx: &BuildCtx<'_>, _part: &mut Part) {}
    fn space_lens(&self, _out: &mut Vec<usize>) {}
}

impl Indexable for Vec<f64> {
    const SCALAR: bool = false;
    fn push_group(&self, _lvl: usize, inv: f64, ctx: &BuildCtx<'_>, part: &mut Part) {
        let plan = ctx.plan.expect("a spectral quantity needs a spectral plan");
        let coeffs = plan.analyze(self);
        let mut e: Vec<(f64, u16, f64)> = coeffs
            .iter()
            .zip(ctx.weights)
            .enumerate()
            .filter(|(_, (c, _))| **c != 0.0)
            .map(|(i, (c, w))| (c.abs() * w * inv, i as u16, *c))
            .collect();
        e.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        for (_, i, c) in e {
            part.push_leaf(c, u32::from(i));
        }
    }
    fn space_lens(&self, _out: &mut Vec<usize>) {}
}

impl<C: Indexable> Indexable for SphereCoeffs<C> {
    const SCALAR: bool = false;
    fn push_group(&self, lvl: usize, inv: f64, ctx: &BuildCtx<'_>, part: &mut Part) {
        let mut e: Vec<(f64, u32)> = self
            .coeffs
            .iter()
            .enumerate()
            .filter_map(|(i, c)| {
                let n = c.norm();
                (n != 0.0).then_some((n * inv, i as u32))
            })
            .collect();
        e.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        if C::SCALAR {
            for (_, i) in e {
                part.push_leaf(self.coeffs[i as usize].scalar(), i);
            }
            return;
        }
        for (m, i) in e {
            let c = &self.coeffs[i as usize];
            let start = part.level_len(lvl + 1) as u32;
            let node = &mut part.nodes[lvl];
            node.m.push(m);
            node.index.push(i);
            node.child.push(start);
            node.child_inv.push(child_inv(c, ctx));
            c.push_group(lvl + 1, node.child_inv[node.child_inv.len() - 1], ctx, part);
        }
    }
    fn space_lens(&self, out: &mut Vec<usize>) {
        out.push(self.coeffs.len());
        if let Some(c) = self.coeffs.first() {
            c.space_lens(out);
        }
    }
}

/// What a selection keeps: the evaluation form and its statistics (before the clamp at zero
/// and any albedo scale).
#[derive(Clone, Debug)]
pub struct Selection {
    /// The kept coefficients in evaluation form.
    pub root: FlatTree,
    /// Kept innermost scalars.
    pub kept: usize,
    /// Bytes of the stored sparse form (as [`Compressible::stored_bytes`]).
    pub bytes: usize,
    /// e(L2) in percent before the clamp and the albedo scale.
    pub e_l2_percent: f64,
    /// True when `e_l2_percent` is exact (orthonormal composite basis), false for an estimate.
    pub exact: bool,
}

/// Counts of a selection without its evaluation form.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Tally {
    /// Kept innermost scalars.
    pub kept: usize,
    /// Bytes of the stored sparse form.
    pub bytes: usize,
    /// Squared norm of the kept scalars (0 when not asked for).
    pub kept_energy: f64,
}

impl std::ops::Add for Tally {
    type Output = Tally;
    fn add(self, o: Tally) -> Tally {
        Tally {
            kept: self.kept + o.kept,
            bytes: self.bytes + o.bytes,
            kept_energy: self.kept_energy + o.kept_energy,
        }
    }
}

/// One entry of a [`ThresholdIndex`], as a reader walks the nesting from the outer space in
/// (the teaching view's nested picks).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IndexEntry {
    /// The coefficient's index in its space: the directional layout
    /// ([`crate::wavelet::sphere`]), or wavedec order for a spectral coefficient.
    pub index: u32,
    /// The entry's position in its level: the handle that [`ThresholdIndex::entries`]
    /// descends with.
    pub at: usize,
    /// The squared contribution of every innermost scalar below it (its own, for a scalar):
    /// the squared L2 error of dropping it, exact when [`ThresholdIndex::exact`].
    pub energy: f64,
    /// The value of an innermost scalar (None for an entry with entries below it).
    pub value: Option<f64>,
}

/// A quantity's analysis sorted for thresholding (see the module documentation).
#[derive(Clone, Debug)]
pub struct ThresholdIndex {
    nodes: Vec<NodeLevel>,
    leaf: LeafLevel,
    /// True when the innermost scalars are spectral coefficients (a group is one spectrum).
    spectral: bool,
    adaptive: bool,
    root_inv: f64,
    /// Atom norm per spectral index (empty: all 1).
    weights: Vec<f64>,
    /// Coefficient count of each directional space, outer first.
    space_lens: Vec<usize>,
    total_energy: f64,
    exact: bool,
}

/// Puts the kept entries of a group (sorted by magnitude in the index) in increasing
/// coefficient order for the tree: a bit set over the space's coefficients when it is small
/// (one pass and a scan of `len / 64` words instead of a sort), a sort otherwise.
struct IndexOrder {
    bits: Vec<u64>,
    slot: Vec<u32>,
    out: Vec<(u32, u32)>,
}

impl IndexOrder {
    /// Spaces up to this many coefficients are ordered by bit set.
    const BITSET_MAX: usize = 1 << 14;

    fn new(len: usize) -> IndexOrder {
        let small = len <= Self::BITSET_MAX;
        IndexOrder {
            bits: vec![0; if small { len.div_ceil(64) } else { 0 }],
            slot: vec![0; if small { len } else { 0 }],
            out: Vec::new(),
        }
    }

    /// The (index, entry) pairs in increasing index (indices distinct).
    fn sort(&mut self, items: impl Iterator<Item = (u32, u32)>) -> &[(u32, u32)] {
        self.out.clear();
        if self.bits.is_empty() {
            self.out.extend(items);
            self.out.sort_unstable_by_key(|p| p.0);
            return &self.out;
        }
        let (mut lo, mut hi) = (usize::MAX, 0);
        for (i, e) in items {
            let w = i as usize / 64;
            self.bits[w] |= 1 << (i % 64);
            self.slot[i as usize] = e;
            lo = lo.min(w);
            hi = hi.max(w);
        }
        if lo == usize::MAX {
            return &self.out;
        }
        for w in lo..=hi {
            let mut bits = std::mem::take(&mut self.bits[w]);
            while bits != 0 {
                let i = w * 64 + bits.trailing_zeros() as usize;
                self.out.push((i as u32, self.slot[i]));
                bits &= bits - 1;
            }
        }
        &self.out
    }
}

/// True when the plan's synthesis atoms are orthonormal to 1e-9 (then dropping a coefficient
/// costs exactly its square in squared error).
#[must_use]
pub fn plan_is_orthonormal(plan: &Plan) -> bool {
    let (m, n) = (plan.coeff_len(), plan.samples());
    if m > n {
        return false;
    }
    let atoms = plan.atoms();
    (0..m).all(|i| {
        (i..m).all(|j| {
            let d: f64 = (0..n).map(|k| atoms[i * n + k] * atoms[j * n + k]).sum();
            (d - if i == j { 1.0 } else { 0.0 }).abs() < 1e-9
        })
    })
}

impl ThresholdIndex {
    /// Builds the index of a transformed quantity `q` (a spherical transform whose
    /// coefficients are spectra, scalars or spherical transforms of those), for adaptive or
    /// non-adaptive thresholds, with the spectral plan of its innermost space (None for
    /// monochrome). Work is parallel over the outermost coefficients.
    ///
    /// # Panics
    /// If a spectral quantity has no plan.
    #[must_use]
    pub fn build<C: Indexable>(
        q: &SphereCoeffs<C>,
        adaptive: bool,
        plan: Option<Arc<Plan>>,
    ) -> ThresholdIndex {
        let mut space_lens = Vec::new();
        q.space_lens(&mut space_lens);
        let node_levels = space_lens.len() - usize::from(plan.is_none());
        if node_levels == 0 {
            // One monochrome space: the whole quantity is one group of scalars.
            let range = q.range();
            let weights = Vec::new();
            let ctx = BuildCtx {
                adaptive,
                root_inv: 1.0 / range,
                plan: None,
                weights: &weights,
            };
            let wide = space_lens.last().is_some_and(|&l| l > 1 << 16);
            let mut root = Part::new(0, wide);
            q.push_group(0, ctx.root_inv, &ctx, &mut root);
            return ThresholdIndex::finish(root, space_lens, adaptive, ctx.root_inv, weights, None);
        }
        ThresholdIndex::build_from(
            space_lens,
            q.range(),
            |i| q.coeffs[i].norm(),
            |i| std::borrow::Cow::Borrowed(&q.coeffs[i]),
            adaptive,
            plan,
        )
    }

    /// [`ThresholdIndex::build`] from the outer coefficients one at a time, so that a large
    /// quantity need not be transformed whole first: `space_lens` are the coefficient counts
    /// of every directional space (outer first), `range` the quantity's range (max − min of
    /// its values), `norm(i)` the norm of outer coefficient i and `coeff(i)` the coefficient
    /// itself (its inner transform), asked for at most once per non-zero coefficient, a
    /// batch at a time in parallel. The same index as `build` on the whole transform.
    ///
    /// # Panics
    /// If a spectral quantity has no plan, or a monochrome one has a single space (use
    /// [`ThresholdIndex::build`]).
    #[must_use]
    pub fn build_from<'a, C: Indexable + 'a>(
        space_lens: Vec<usize>,
        range: f64,
        norm: impl Fn(usize) -> f64 + Sync,
        coeff: impl Fn(usize) -> std::borrow::Cow<'a, C> + Sync,
        adaptive: bool,
        plan: Option<Arc<Plan>>,
    ) -> ThresholdIndex {
        let weights: Vec<f64> = plan
            .as_ref()
            .map(|p| p.atom_norms().to_vec())
            .unwrap_or_default();
        let ctx = BuildCtx {
            adaptive,
            root_inv: 1.0 / range,
            plan: plan.as_deref(),
            weights: &weights,
        };
        let wide = space_lens.last().is_some_and(|&l| l > 1 << 16) && plan.is_none();
        let spectral = plan.is_some();
        // Node levels: every directional space but the innermost when monochrome, all of them
        // when spectral.
        let node_levels = space_lens.len() - usize::from(!spectral);
        assert!(
            node_levels > 0,
            "an outer space with coefficients of its own"
        );
        let mut root = Part::new(node_levels, wide);
        // The root group, sorted, then each entry's subtree in parallel.
        let norms: Vec<f64> = (0..space_lens[0]).into_par_iter().map(&norm).collect();
        let mut e: Vec<(f64, u32)> = norms
            .iter()
            .enumerate()
            .filter_map(|(i, &n)| (n != 0.0).then_some((n * ctx.root_inv, i as u32)))
            .collect();
        e.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        // Subtrees are built in parallel a batch at a time and appended in order, so that at
        // most one batch of parts (and of coefficients asked for) exists beside the growing
        // index.
        const BATCH: usize = 64;
        for batch in e.chunks(BATCH) {
            let parts: Vec<(f64, Part)> = batch
                .par_iter()
                .map(|&(_, i)| {
                    let c = coeff(i as usize);
                    let inv = child_inv(&*c, &ctx);
                    let mut p = Part::new(node_levels, wide);
                    c.push_group(1, inv, &ctx, &mut p);
                    (inv, p)
                })
                .collect();
            for ((m, i), (inv, p)) in batch.iter().zip(parts) {
                let start = root.level_len(1) as u32;
                let n0 = &mut root.nodes[0];
                n0.m.push(*m);
                n0.index.push(*i);
                n0.child.push(start);
                n0.child_inv.push(inv);
                root.append(p, 1);
            }
        }
        let root_inv = ctx.root_inv;
        ThresholdIndex::finish(
            root,
            space_lens,
            adaptive,
            root_inv,
            weights,
            plan.as_deref(),
        )
    }

    /// Closes every node level and computes the total energy.
    fn finish(
        mut root: Part,
        space_lens: Vec<usize>,
        adaptive: bool,
        root_inv: f64,
        weights: Vec<f64>,
        plan: Option<&Plan>,
    ) -> ThresholdIndex {
        let node_levels = root.nodes.len();
        // Close every node level with its end sentinel.
        for lvl in 0..node_levels {
            let end = root.level_len(lvl + 1) as u32;
            root.nodes[lvl].child.push(end);
        }
        let exact = plan.is_none_or(plan_is_orthonormal);
        let mut index = ThresholdIndex {
            nodes: root.nodes,
            leaf: root.leaf,
            spectral: plan.is_some(),
            adaptive,
            root_inv,
            weights,
            space_lens,
            total_energy: 0.0,
            exact,
        };
        index.total_energy = index.walk(&vec![0.0; index.depth()], true).kept_energy;
        index
    }

    /// Builds the index for `mode`: the global mode thresholds only the innermost scalars, on
    /// the non-adaptive scale.
    #[must_use]
    pub fn for_mode<C: Indexable>(
        q: &SphereCoeffs<C>,
        adaptive: bool,
        mode: ThresholdMode,
        plan: Option<Arc<Plan>>,
    ) -> ThresholdIndex {
        ThresholdIndex::build(q, adaptive && mode == ThresholdMode::Generic, plan)
    }

    /// Number of thresholds a selection takes (spaces, outer first).
    #[must_use]
    pub fn depth(&self) -> usize {
        self.nodes.len() + 1
    }

    /// True when the index was built for adaptive thresholds.
    #[must_use]
    pub fn adaptive(&self) -> bool {
        self.adaptive
    }

    /// Number of non-zero innermost scalars (kept at zero thresholds).
    #[must_use]
    pub fn scalars(&self) -> usize {
        self.leaf.value.len()
    }

    /// Bytes the index holds.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        let nodes: usize = self
            .nodes
            .iter()
            .map(|n| n.m.len() * 8 + n.index.len() * 4 + n.child.len() * 4 + n.child_inv.len() * 8)
            .sum();
        nodes + self.leaf.value.len() * 4 + (self.leaf.index.len() + self.leaf.index_hi.len()) * 2
    }

    /// Relative magnitude of leaf `e` in a group of inverse scale `inv`.
    #[inline]
    fn leaf_m(&self, e: usize, inv: f64) -> f64 {
        let w = if self.spectral {
            self.weights
                .get(self.leaf.index[e] as usize)
                .copied()
                .unwrap_or(1.0)
        } else {
            1.0
        };
        f64::from(self.leaf.value[e]).abs() * w * inv
    }

    /// Squared contribution of leaf `e`.
    #[inline]
    fn leaf_energy(&self, e: usize) -> f64 {
        let w = if self.spectral {
            self.weights
                .get(self.leaf.index[e] as usize)
                .copied()
                .unwrap_or(1.0)
        } else {
            1.0
        };
        let v = f64::from(self.leaf.value[e]) * w;
        v * v
    }

    /// Length of the kept prefix of leaf group `a..b` at threshold `eps`.
    #[inline]
    fn leaf_prefix(&self, a: usize, b: usize, inv: f64, eps: f64) -> usize {
        let (mut lo, mut hi) = (a, b);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if self.leaf_m(mid, inv) >= eps {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo - a
    }

    /// [`ThresholdIndex::leaf_prefix`] and the kept prefix's energy, in one scan from the
    /// front: whole fours while the fourth of them is kept (the group is sorted by decreasing
    /// magnitude, so then all four are), then one at a time. The energy is summed in four
    /// interleaved partial sums (entry j of the prefix to sum j mod 4 up to the last full
    /// four, the rest to the first, then (s0 + s1) + (s2 + s3)), kept in locals: as an array
    /// they lived on the stack, each addition waiting on the store before it. `walk` and
    /// `select` both sum a group's energy here, so a count and its selection agree on every
    /// group; a selection copies the entries the scan has just read, from the cache.
    #[inline]
    fn leaf_kept(&self, a: usize, b: usize, inv: f64, eps: f64) -> (usize, f64) {
        let (mut s0, mut s1, mut s2, mut s3) = (0.0, 0.0, 0.0, 0.0);
        let mut e = a;
        while e + 4 <= b && self.leaf_m(e + 3, inv) >= eps {
            s0 += self.leaf_energy(e);
            s1 += self.leaf_energy(e + 1);
            s2 += self.leaf_energy(e + 2);
            s3 += self.leaf_energy(e + 3);
            e += 4;
        }
        while e < b && self.leaf_m(e, inv) >= eps {
            s0 += self.leaf_energy(e);
            e += 1;
        }
        (e - a, (s0 + s1) + (s2 + s3))
    }

    /// Length of the kept prefix of node group `a..b` of level `lvl`.
    #[inline]
    fn node_prefix(&self, lvl: usize, a: usize, b: usize, eps: f64) -> usize {
        self.nodes[lvl].m[a..b].partition_point(|&m| m >= eps)
    }

    fn walk_group(
        &self,
        lvl: usize,
        a: usize,
        b: usize,
        inv: f64,
        eps: &[f64],
        energy: bool,
    ) -> Tally {
        if lvl == self.nodes.len() {
            let (k, kept_energy) = if energy {
                self.leaf_kept(a, b, inv, eps[lvl])
            } else {
                (self.leaf_prefix(a, b, inv, eps[lvl]), 0.0)
            };
            let bytes = k * if self.spectral {
                SPECTRAL_COEFF_BYTES
            } else {
                SCALAR_LEAF_BYTES
            };
            return Tally {
                kept: k,
                bytes,
                kept_energy,
            };
        }
        let n = &self.nodes[lvl];
        let k = self.node_prefix(lvl, a, b, eps[lvl]);
        let mut t = Tally::default();
        for e in a..a + k {
            let sub = self.walk_group(
                lvl + 1,
                n.child[e] as usize,
                n.child[e + 1] as usize,
                n.child_inv[e],
                eps,
                energy,
            );
            if sub.kept > 0 {
                t = t + sub;
                t.bytes += DIRECTIONAL_COEFF_BYTES;
            }
        }
        t
    }

    /// Counts what thresholds `eps` (relative, one per space, outer first) keep; with
    /// `energy` also the kept squared norm (O(kept scalars) more). Parallel over the
    /// outermost group.
    ///
    /// # Panics
    /// If `eps` does not have [`ThresholdIndex::depth`] thresholds.
    #[must_use]
    pub fn walk(&self, eps: &[f64], energy: bool) -> Tally {
        assert_eq!(eps.len(), self.depth(), "one threshold per space");
        if self.nodes.is_empty() {
            return self.walk_group(0, 0, self.leaf.value.len(), self.root_inv, eps, energy);
        }
        let n = &self.nodes[0];
        let k = self.node_prefix(0, 0, n.index.len(), eps[0]);
        (0..k)
            .into_par_iter()
            .map(|e| {
                let sub = self.walk_group(
                    1,
                    n.child[e] as usize,
                    n.child[e + 1] as usize,
                    n.child_inv[e],
                    eps,
                    energy,
                );
                if sub.kept > 0 {
                    Tally {
                        bytes: sub.bytes + DIRECTIONAL_COEFF_BYTES,
                        ..sub
                    }
                } else {
                    sub
                }
            })
            // Summed in coefficient order: the energy is a float sum, and rayon's split order
            // would make it differ in the last bit between runs.
            .collect::<Vec<_>>()
            .into_iter()
            .fold(Tally::default(), |a, b| a + b)
    }

    /// e(L2) in percent of a tally (before the clamp and the albedo scale).
    #[must_use]
    pub fn e_l2_percent(&self, t: &Tally) -> f64 {
        if self.total_energy <= 0.0 {
            return 0.0;
        }
        100.0 * ((self.total_energy - t.kept_energy).max(0.0) / self.total_energy).sqrt()
    }

    /// True when [`ThresholdIndex::e_l2_percent`] is exact (orthonormal composite basis).
    #[must_use]
    pub fn exact(&self) -> bool {
        self.exact
    }

    /// The squared norm of the whole analysis (every innermost scalar's contribution).
    #[must_use]
    pub fn total_energy(&self) -> f64 {
        self.total_energy
    }

    /// The innermost scalars below entries `a..b` of level `lvl`: a contiguous range, since
    /// each level stores its groups in their parents' order.
    fn leaf_range(&self, lvl: usize, (mut a, mut b): (usize, usize)) -> (usize, usize) {
        for n in &self.nodes[lvl.min(self.nodes.len())..] {
            (a, b) = (n.child[a] as usize, n.child[b] as usize);
        }
        (a, b)
    }

    /// The entries of level `lvl` (0 = the outermost space; [`ThresholdIndex::depth`] − 1
    /// = the innermost scalars) that belong to entry `parent` of level `lvl − 1`, or the whole
    /// outermost group when `parent` is None; sorted by decreasing relative magnitude, each
    /// with the energy below it. O(scalars below the group).
    ///
    /// # Panics
    /// If `lvl` is not below [`ThresholdIndex::depth`], `parent` is None for `lvl > 0` or
    /// names no entry of level `lvl − 1`.
    #[must_use]
    pub fn entries(&self, lvl: usize, parent: Option<usize>) -> Vec<IndexEntry> {
        assert!(
            lvl < self.depth(),
            "level {lvl} of a {}-level index",
            self.depth()
        );
        let (a, b) = match (lvl, parent) {
            (0, None) => (0, self.level_len(0)),
            (l, Some(p)) if l > 0 => {
                let n = &self.nodes[l - 1];
                (n.child[p] as usize, n.child[p + 1] as usize)
            }
            _ => panic!(
                "an entry of level {lvl} needs a parent of level {}",
                lvl.wrapping_sub(1)
            ),
        };
        if lvl == self.nodes.len() {
            return (a..b)
                .map(|e| IndexEntry {
                    index: self.leaf.index_of(e),
                    at: e,
                    energy: self.leaf_energy(e),
                    value: Some(f64::from(self.leaf.value[e])),
                })
                .collect();
        }
        let n = &self.nodes[lvl];
        (a..b)
            .map(|e| {
                let (la, lb) = self.leaf_range(lvl, (e, e + 1));
                IndexEntry {
                    index: n.index[e],
                    at: e,
                    energy: (la..lb).map(|x| self.leaf_energy(x)).sum(),
                    value: None,
                }
            })
            .collect()
    }

    /// Entries of level `lvl` (a node level, or the innermost scalars).
    fn level_len(&self, lvl: usize) -> usize {
        self.nodes
            .get(lvl)
            .map_or(self.leaf.value.len(), |n| n.index.len())
    }

    /// True when entry `e` of node level `lvl` keeps at least one scalar under `eps`.
    fn node_nonempty(&self, lvl: usize, e: usize, eps: &[f64]) -> bool {
        let n = &self.nodes[lvl];
        let (a, b) = (n.child[e] as usize, n.child[e + 1] as usize);
        if lvl + 1 == self.nodes.len() {
            return a < b && self.leaf_m(a, n.child_inv[e]) >= eps[lvl + 1];
        }
        let k = self.node_prefix(lvl + 1, a, b, eps[lvl + 1]);
        (a..a + k).any(|c| self.node_nonempty(lvl + 1, c, eps))
    }

    /// Emission scratch: one [`IndexOrder`] per directional space.
    fn emit_scratch(&self) -> Vec<IndexOrder> {
        self.space_lens
            .iter()
            .map(|&l| IndexOrder::new(l))
            .collect()
    }

    /// What [`ThresholdIndex::emit`] of group `a..b` of level `lvl` adds, into `size` (whose
    /// set counts start at space `from`).
    fn size_group(
        &self,
        lvl: usize,
        (a, b): (usize, usize),
        inv: f64,
        eps: &[f64],
        from: usize,
        size: &mut PartSize,
    ) {
        if lvl == self.nodes.len() {
            let k = self.leaf_prefix(a, b, inv, eps[lvl]);
            if self.spectral {
                size.leaves += 1;
            } else {
                size.sets[lvl - from] += 1;
                size.leaves += k;
            }
            size.values += k;
            return;
        }
        let n = &self.nodes[lvl];
        size.sets[lvl - from] += 1;
        let k = self.node_prefix(lvl, a, b, eps[lvl]);
        for e in (a..a + k).filter(|&e| self.node_nonempty(lvl, e, eps)) {
            let range = (n.child[e] as usize, n.child[e + 1] as usize);
            self.size_group(lvl + 1, range, n.child_inv[e], eps, from, size);
        }
    }

    /// Emits group `a..b` of level `lvl` as a set of directional space `lvl` (or, at the leaf
    /// level of a spectral quantity, as one leaf) into `part`, depth first, and counts what it
    /// keeps (what [`ThresholdIndex::size_group`] sized). `order` is reused scratch.
    fn emit(
        &self,
        lvl: usize,
        (a, b): (usize, usize),
        inv: f64,
        eps: &[f64],
        part: &mut FlatPart<'_>,
        order: &mut [IndexOrder],
    ) -> Tally {
        if lvl == self.nodes.len() {
            let (k, energy) = self.leaf_kept(a, b, inv, eps[lvl]);
            return self.emit_leaf(lvl, a, k, energy, part, order);
        }
        let n = &self.nodes[lvl];
        let k = self.node_prefix(lvl, a, b, eps[lvl]);
        let range = |e: usize| (n.child[e] as usize, n.child[e + 1] as usize);
        let set = part.open_set(lvl);
        let mut t = Tally::default();
        // Above the leaves, each group's kept length and energy are found as its entry passes
        // the filter (a group is non-empty when its kept length is positive, which is
        // `node_nonempty`'s test there), and carried through the sort by index.
        let leafy = lvl + 1 == self.nodes.len();
        let mut lens = vec![(0usize, 0.0); if leafy { k } else { 0 }];
        let kept = order[lvl]
            .sort((a..a + k).filter_map(|e| {
                let nonempty = if leafy {
                    let (la, lb) = range(e);
                    lens[e - a] = self.leaf_kept(la, lb, n.child_inv[e], eps[lvl + 1]);
                    lens[e - a].0 > 0
                } else {
                    self.node_nonempty(lvl, e, eps)
                };
                nonempty.then_some((n.index[e], e as u32))
            }))
            .to_vec();
        for (i, e) in kept {
            let e = e as usize;
            part.mark(lvl, set, i);
            t = t + if leafy {
                let (m, energy) = lens[e - a];
                self.emit_leaf(lvl + 1, range(e).0, m, energy, part, order)
            } else {
                self.emit(lvl + 1, range(e), n.child_inv[e], eps, part, order)
            };
            t.bytes += DIRECTIONAL_COEFF_BYTES;
        }
        part.close_set(lvl, set);
        t
    }

    /// Emits the kept prefix (`k` entries, of energy `kept_energy`) of the leaf group starting
    /// at entry `a`: one leaf of a spectral quantity, or a set of innermost scalars.
    fn emit_leaf(
        &self,
        lvl: usize,
        a: usize,
        k: usize,
        kept_energy: f64,
        part: &mut FlatPart<'_>,
        order: &mut [IndexOrder],
    ) -> Tally {
        let bytes = if self.spectral {
            // A spectrum goes in as the index keeps it, by decreasing magnitude: a leaf's
            // order changes no sum ([`FlatTree::leaf_sorted`]).
            let (index, value) = part.leaf_slots(k);
            index.copy_from_slice(&self.leaf.index[a..a + k]);
            value.copy_from_slice(&self.leaf.value[a..a + k]);
            k * SPECTRAL_COEFF_BYTES
        } else {
            // The group's entries are sorted by magnitude; the set takes them by index.
            let items = (a..a + k).map(|e| (self.leaf.index_of(e), e as u32));
            let set = part.open_set(lvl);
            for &(i, e) in order[lvl].sort(items) {
                part.mark(lvl, set, i);
                let (index, value) = part.leaf_slots(1);
                index[0] = 0;
                value[0] = self.leaf.value[e as usize];
            }
            part.close_set(lvl, set);
            k * SCALAR_LEAF_BYTES
        };
        Tally {
            kept: k,
            bytes,
            kept_energy,
        }
    }

    /// The compression at relative thresholds `eps` (one per space, outer first): the
    /// evaluation form, kept scalars, stored bytes and e(L2) before the clamp. Equivalent to
    /// [`super::nested::compress_quantity`] with the same thresholds and adaptivity (values
    /// rounded to f32). Two passes over the kept groups: one sizes every outer coefficient's
    /// subtree, the other writes them in parallel into the tree's final arrays.
    ///
    /// # Panics
    /// If `eps` does not have [`ThresholdIndex::depth`] thresholds.
    #[must_use]
    pub fn select(&self, eps: &[f64]) -> Selection {
        assert_eq!(eps.len(), self.depth(), "one threshold per space");
        let mut flat = FlatTree::with_spaces(&self.space_lens);
        let depth = self.space_lens.len();
        let t = match self.nodes.first() {
            None => {
                let len = self.leaf.value.len();
                let mut size = PartSize {
                    sets: vec![0; depth],
                    ..PartSize::default()
                };
                self.size_group(0, (0, len), self.root_inv, eps, 0, &mut size);
                flat.fill_parts(
                    0,
                    &[size],
                    || self.emit_scratch(),
                    |order, _, part| self.emit(0, (0, len), self.root_inv, eps, part, order),
                )
                .into_iter()
                .fold(Tally::default(), |a, b| a + b)
            }
            Some(n) => {
                // The outermost set here; each kept outer coefficient's subtree sized, then
                // written in parallel, in index order.
                let k = self.node_prefix(0, 0, n.index.len(), eps[0]);
                let mut kept: Vec<usize> =
                    (0..k).filter(|&e| self.node_nonempty(0, e, eps)).collect();
                kept.sort_unstable_by_key(|&e| n.index[e]);
                let set = flat.open_set(0);
                for &e in &kept {
                    flat.mark(0, set, n.index[e]);
                }
                flat.close_set(0, set);
                let range = |e: usize| (n.child[e] as usize, n.child[e + 1] as usize);
                let sizes: Vec<PartSize> = kept
                    .par_iter()
                    .map(|&e| {
                        let mut size = PartSize {
                            sets: vec![0; depth - 1],
                            ..PartSize::default()
                        };
                        self.size_group(1, range(e), n.child_inv[e], eps, 1, &mut size);
                        size
                    })
                    .collect();
                let tallies = flat.fill_parts(
                    1,
                    &sizes,
                    || self.emit_scratch(),
                    |order, p, part| {
                        let e = kept[p];
                        self.emit(1, range(e), n.child_inv[e], eps, part, order)
                    },
                );
                let mut t = Tally::default();
                for sub in tallies {
                    t = t + sub;
                    t.bytes += DIRECTIONAL_COEFF_BYTES;
                }
                t
            }
        };
        Selection {
            root: flat,
            kept: t.kept,
            bytes: t.bytes,
            e_l2_percent: self.e_l2_percent(&t),
            exact: self.exact,
        }
    }

    /// The scale s of the thresholds `s·base` whose kept count is nearest to `target` (the
    /// count falls as s grows): bisection on log s over 10⁻¹² … 10⁶, 60 steps.
    ///
    /// # Panics
    /// If `base` does not have [`ThresholdIndex::depth`] thresholds.
    #[must_use]
    pub fn scale_for_count(&self, base: &[f64], target: usize) -> f64 {
        let at = |s: f64| -> usize {
            let eps: Vec<f64> = base.iter().map(|b| b * s).collect();
            self.walk(&eps, false).kept
        };
        let (mut lo, mut hi) = (1e-12f64.ln(), 1e6f64.ln());
        let mut best = (lo.exp(), at(lo.exp()));
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            let k = at(mid.exp());
            if k.abs_diff(target) < best.1.abs_diff(target) {
                best = (mid.exp(), k);
            }
            if k == target {
                break;
            }
            if k > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        best.0
    }

    /// The largest scale s of the thresholds `s·base` whose e(L2) (before the clamp, exact or
    /// estimated as [`ThresholdIndex::exact`] says) is at most `target_percent`: bisection on
    /// log s, 50 steps.
    ///
    /// # Panics
    /// If `base` does not have [`ThresholdIndex::depth`] thresholds.
    #[must_use]
    pub fn scale_for_error(&self, base: &[f64], target_percent: f64) -> f64 {
        let at = |s: f64| -> f64 {
            let eps: Vec<f64> = base.iter().map(|b| b * s).collect();
            self.e_l2_percent(&self.walk(&eps, true))
        };
        let (mut lo, mut hi) = (1e-12f64.ln(), 1e6f64.ln());
        for _ in 0..50 {
            let mid = 0.5 * (lo + hi);
            if at(mid.exp()) <= target_percent {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo.exp()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::nested::{compress_quantity, critical_histogram};
    use crate::wavelet::octa::Domain;
    use crate::wavelet::sphere::{PathWeight, SphereMesh};
    use crate::wavelet::{Mode, Planner};
    use rand::{RngExt, SeedableRng};

    /// A seeded spectral BRDF-like transform: a smooth lobe plus noise over two hemispheres.
    fn spectral2(
        level: usize,
        n: usize,
        seed: u64,
    ) -> (SphereCoeffs<SphereCoeffs<Vec<f64>>>, Vec<Vec<f64>>) {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mesh = SphereMesh::shared(Domain::Hemisphere, level);
        let tris = mesh.leaf_triangles();
        let mut leaves = Vec::new();
        for ti in &tris {
            for to in &tris {
                let (a, b) = (ti.centroid(), to.centroid());
                let lobe = (a.x * b.x + a.y * b.y + a.z * b.z).max(0.0).powi(6);
                leaves.push(
                    (0..n)
                        .map(|k| {
                            0.1 + lobe * (1.0 + 0.3 * (k as f64 * 0.4).sin())
                                + rng.random_range(0.0..0.02)
                        })
                        .collect::<Vec<f64>>(),
                );
            }
        }
        let m = mesh.len();
        let rows: Vec<SphereCoeffs<Vec<f64>>> = leaves
            .chunks(m)
            .map(|r| SphereCoeffs {
                coeffs: mesh.analyze(r),
                mesh: mesh.clone(),
            })
            .collect();
        (
            SphereCoeffs {
                coeffs: mesh.analyze(&rows),
                mesh: mesh.clone(),
            },
            leaves,
        )
    }

    /// The squared error of a flat tree against the original leaves (no clamp), weighted by
    /// solid angle: the direct reference for the index's e(L2).
    fn direct_e_l2(flat: &FlatTree, mesh: &SphereMesh, plan: &Plan, leaves: &[Vec<f64>]) -> f64 {
        let tris = mesh.leaf_triangles();
        let areas = mesh.leaf_areas();
        let (mut num, mut den) = (0.0, 0.0);
        let mut p0 = [PathWeight {
            index: 0,
            weight: 0.0,
        }; 64];
        let mut p1 = p0;
        for (i, ti) in tris.iter().enumerate() {
            let n0 = mesh.path_weights(ti.centroid(), &mut p0).unwrap();
            for (o, to) in tris.iter().enumerate() {
                let n1 = mesh.path_weights(to.centroid(), &mut p1).unwrap();
                let mut acc = vec![0.0; plan.coeff_len()];
                flat.accumulate(1.0, &[&p0[..n0], &p1[..n1]], &mut acc);
                let r = plan.synthesize(&acc);
                let w = areas[i] * areas[o];
                let leaf = &leaves[i * tris.len() + o];
                num += w * r
                    .iter()
                    .zip(leaf)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>();
                den += w * leaf.iter().map(|v| v * v).sum::<f64>();
            }
        }
        100.0 * (num / den).sqrt()
    }

    #[test]
    fn selection_keeps_what_the_nested_compression_keeps() {
        let (q, _) = spectral2(2, 16, 7);
        for (basis, mode) in [("haar", Mode::Periodization), ("bior2.2", Mode::Symmetric)] {
            let plan = Planner::global().plan(basis, mode, 16, 2).unwrap();
            for adaptive in [false, true] {
                let index = ThresholdIndex::build(&q, adaptive, Some(plan.clone()));
                for eps in [[0.0, 0.0, 0.0], [1e-3, 1e-2, 1e-2], [0.02, 0.05, 0.1]] {
                    assert_selects_as_nested(&index, &q, &eps, adaptive, Some(plan.clone()));
                }
            }
        }
    }

    /// `index.select(eps)` keeps what `compress_quantity` of `q` keeps: counts, bytes, tree.
    fn assert_selects_as_nested<Q: Compressible>(
        index: &ThresholdIndex,
        q: &Q,
        eps: &[f64],
        adaptive: bool,
        plan: Option<Arc<Plan>>,
    ) {
        let want = compress_quantity(q, eps, adaptive, ThresholdMode::Generic, plan).unwrap();
        let sel = index.select(eps);
        // The count's walk and the selection keep the same scalars and energy (summed over
        // the groups in different orders, so to rounding).
        let walk = index.walk(eps, true);
        assert_eq!(sel.kept, walk.kept);
        let e = index.e_l2_percent(&walk);
        assert!(
            (sel.e_l2_percent - e).abs() <= 1e-9 * e + 1e-5,
            "{} vs {e}",
            sel.e_l2_percent
        );
        assert_eq!(sel.kept, Q::kept_scalars(&want));
        assert_eq!(sel.bytes, Q::stored_bytes(&want));
        assert_same_tree(&sel.root, &FlatTree::new::<Q>(&want));
    }

    /// The same tree: equal sets in every space, equal leaves (as sets of pairs: a leaf's
    /// order is free), values equal to f32 rounding.
    fn assert_same_tree(got: &FlatTree, want: &FlatTree) {
        assert_eq!(got.depth(), want.depth());
        for d in 0..want.depth() {
            assert_eq!(got.space(d), want.space(d), "space {d}");
        }
        assert_eq!(got.leaves(), want.leaves());
        assert_eq!(got.kept_scalars(), want.kept_scalars());
        let (mut a, mut b) = (Vec::new(), Vec::new());
        for n in 0..want.leaves() as u32 {
            got.leaf_sorted(n, &mut a);
            want.leaf_sorted(n, &mut b);
            assert_eq!(a.len(), b.len(), "leaf {n}");
            for (&(ia, va), &(ib, vb)) in a.iter().zip(&b) {
                assert_eq!(ia, ib, "leaf {n}");
                assert!((va - vb).abs() <= 1e-6 * vb.abs(), "{va} vs {vb}");
            }
        }
    }

    #[test]
    fn one_space_spectral_selection_keeps_what_the_nested_compression_keeps() {
        // An EDF-like quantity: one directional space (the sphere), 16 spectral values.
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let mesh = SphereMesh::shared(Domain::Sphere, 2);
        let rows: Vec<Vec<f64>> = mesh
            .leaf_triangles()
            .iter()
            .map(|t| {
                let lobe = t.centroid().z.max(0.0).powi(4);
                (0..16)
                    .map(|k| 0.05 + lobe * (1.0 + 0.2 * k as f64) + rng.random_range(0.0..0.01))
                    .collect()
            })
            .collect();
        let q = SphereCoeffs {
            coeffs: mesh.analyze(&rows),
            mesh: mesh.clone(),
        };
        let plan = Planner::global()
            .plan("haar", Mode::Periodization, 16, 2)
            .unwrap();
        for adaptive in [false, true] {
            let index = ThresholdIndex::build(&q, adaptive, Some(plan.clone()));
            for eps in [[0.0, 0.0], [1e-3, 1e-2], [0.05, 0.1]] {
                assert_selects_as_nested(&index, &q, &eps, adaptive, Some(plan.clone()));
            }
        }
    }

    #[test]
    fn error_is_exact_for_an_orthonormal_basis_and_counts_fall_with_scale() {
        let (q, leaves) = spectral2(2, 16, 11);
        let plan = Planner::global()
            .plan("db2", Mode::Periodization, 16, 2)
            .unwrap();
        assert!(plan_is_orthonormal(&plan));
        let mesh = q.mesh.clone();
        let index = ThresholdIndex::build(&q, false, Some(plan.clone()));
        assert!(index.exact());
        let mut last = usize::MAX;
        for s in [0.0, 1e-3, 3e-3, 1e-2, 3e-2] {
            let sel = index.select(&[s, s, s]);
            let direct = direct_e_l2(&sel.root, &mesh, &plan, &leaves);
            // Exact up to the f32 storage of the values (about 1e-5 % here).
            assert!(
                (sel.e_l2_percent - direct).abs() <= 1e-4 * direct + 1e-4,
                "s {s}: index {} vs direct {direct}",
                sel.e_l2_percent
            );
            assert!(sel.kept <= last);
            last = sel.kept;
        }
        // The symmetric mode is expansive: not exact.
        let sym = Planner::global()
            .plan("db2", Mode::Symmetric, 16, 2)
            .unwrap();
        assert!(!plan_is_orthonormal(&sym));
    }

    #[test]
    fn targets_are_found_from_the_index() {
        let (q, _) = spectral2(2, 16, 3);
        let plan = Planner::global()
            .plan("haar", Mode::Periodization, 16, 4)
            .unwrap();
        let index = ThresholdIndex::build(&q, true, Some(plan.clone()));
        let base = [1.0, 1.0, 1.0];
        let total = index.scalars();
        for ratio in [4.0, 16.0] {
            let target = (total as f64 / ratio) as usize;
            let s = index.scale_for_count(&base, target);
            let k = index.walk(&[s, s, s], false).kept;
            assert!(
                k.abs_diff(target) as f64 <= 0.01 * target as f64,
                "{k} vs {target}"
            );
            // The critical-scale histogram of the nested form agrees on the count at s.
            let h = critical_histogram(&q, &base, true, ThresholdMode::Generic, Some(plan.clone()));
            let (_, hk) = h.scale_for_count(target);
            assert!(hk.abs_diff(k) as f64 <= 0.02 * target as f64);
        }
        let s = index.scale_for_error(&base, 1.0);
        let e = index.e_l2_percent(&index.walk(&[s, s, s], true));
        assert!(e <= 1.0 && e > 0.9, "{e}");
    }

    #[test]
    fn entries_walk_the_nested_transform() {
        let (q, leaves) = spectral2(2, 16, 7);
        let plan = Planner::global()
            .plan("db2", Mode::Periodization, 16, 2)
            .unwrap();
        let mesh = q.mesh.clone();
        for adaptive in [false, true] {
            let index = ThresholdIndex::build(&q, adaptive, Some(plan.clone()));
            let outer = index.entries(0, None);
            // Every non-zero outer coefficient, once.
            let nonzero = q.coeffs.iter().filter(|c| c.norm() != 0.0).count();
            assert_eq!(outer.len(), nonzero);
            let total: f64 = outer.iter().map(|e| e.energy).sum();
            assert!((total - index.total_energy()).abs() <= 1e-12 * total);
            for o in outer.iter().take(6) {
                // The energy below an outer coefficient is its inner function's squared norm
                // (the transform is orthonormal), up to the f32 storage.
                let want = q.coeffs[o.index as usize].norm().powi(2);
                assert!(
                    (o.energy - want).abs() <= 1e-5 * want,
                    "{} vs {want}",
                    o.energy
                );
                let inner = index.entries(1, Some(o.at));
                let sum: f64 = inner.iter().map(|e| e.energy).sum();
                assert!((sum - o.energy).abs() <= 1e-12 * o.energy);
                for i in inner.iter().take(4) {
                    // The innermost scalars are the spectral analysis of the inner
                    // coefficient's samples.
                    let samples = &q.coeffs[o.index as usize].coeffs[i.index as usize];
                    let want = plan.analyze(samples);
                    let scalars = index.entries(2, Some(i.at));
                    assert_eq!(scalars.len(), want.iter().filter(|c| **c != 0.0).count());
                    for s in &scalars {
                        let w = want[s.index as usize];
                        let v = s.value.expect("a scalar");
                        assert!((v - w).abs() <= 1e-6 * w.abs().max(1e-3), "{v} vs {w}");
                        assert!((s.energy - w * w).abs() <= 1e-5 * w * w + 1e-12);
                    }
                }
            }
            // Dropping an outer coefficient costs its energy: the direct e(L2) of the
            // selection without it agrees with √(energy / total).
            let o = outer[outer.len() / 2];
            let mut dropped = q.clone();
            for c in &mut dropped.coeffs[o.index as usize].coeffs {
                c.iter_mut().for_each(|x| *x = 0.0);
            }
            let areas = mesh.leaf_areas();
            let (mut num, mut den) = (0.0, 0.0);
            for (i, row) in mesh.synthesize(&dropped.coeffs).iter().enumerate() {
                for (k, r) in mesh.synthesize(&row.coeffs).iter().enumerate() {
                    let a = areas[i] * areas[k];
                    let l = &leaves[i * mesh.len() + k];
                    num += a * r.iter().zip(l).map(|(x, y)| (x - y).powi(2)).sum::<f64>();
                    den += a * l.iter().map(|y| y * y).sum::<f64>();
                }
            }
            let direct = 100.0 * (num / den).sqrt();
            let want = 100.0 * (o.energy / index.total_energy()).sqrt();
            assert!(
                (direct - want).abs() <= 1e-3 * want + 1e-4,
                "{direct} vs {want}"
            );
        }
    }

    #[test]
    fn monochrome_one_and_two_spaces() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let mesh = SphereMesh::shared(Domain::Sphere, 3);
        let f: Vec<f64> = (0..mesh.len())
            .map(|i| 1.0 + (i as f64 * 0.3).sin() + rng.random_range(0.0..0.1))
            .collect();
        let q1 = SphereCoeffs {
            coeffs: mesh.analyze(&f),
            mesh: mesh.clone(),
        };
        let small = SphereMesh::shared(Domain::Sphere, 1);
        let rows: Vec<SphereCoeffs<f64>> = (0..small.len())
            .map(|r| SphereCoeffs {
                coeffs: mesh.analyze(&f.iter().map(|v| v * (1.0 + r as f64)).collect::<Vec<f64>>()),
                mesh: mesh.clone(),
            })
            .collect();
        let q2 = SphereCoeffs {
            coeffs: small.analyze(&rows),
            mesh: small.clone(),
        };
        for adaptive in [false, true] {
            let i1 = ThresholdIndex::build(&q1, adaptive, None);
            assert_selects_as_nested(&i1, &q1, &[0.01], adaptive, None);
            let i2 = ThresholdIndex::build(&q2, adaptive, None);
            assert_selects_as_nested(&i2, &q2, &[0.01, 0.02], adaptive, None);
        }
    }
}
