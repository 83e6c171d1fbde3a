//! The evaluation layout of a compressed directional quantity: kept coefficients grouped by
//! the path groups they belong to, so that one evaluation reads a few contiguous blocks
//! instead of chasing one coefficient at a time (DESIGN §3.3, "reconstructing the spectrum for
//! one pair of directions only walks the two directional trees along the paths").
//!
//! **Path groups.** In the spherical Haar layout ([`super::sphere`]) the value at a direction
//! is a weighted sum of one scaling coefficient (its base triangle's) and, at every level l, the
//! three wavelets of the parent triangle the direction falls in. Call each such set a *group*:
//! group b < B is base triangle b's scaling coefficient (one member); group B + q is the q-th
//! parent (in the layout's order) with its three wavelets (members 0, 1, 2). A path visits
//! exactly L + 1 groups, one per level, and uses every member of each.
//!
//! **Blocks.** For two directional spaces a block is a pair of groups (outer, inner): up to
//! 3 × 3 coefficient pairs, each a sparse spectrum (or a scalar). An evaluation at (ωo, ωi)
//! visits (L₀ + 1)(L₁ + 1) blocks, found in a dense table of block starts; the coarse blocks
//! are shared by every evaluation and stay in cache, and each fine block is one contiguous run
//! of words holding its entries, each entry a header, its spectral indices and its values, so
//! that a block costs one cache-miss stream, not one per array. For one space a block is one
//! group. Values are stored as f32.
//!
//! **Entry words** (DESIGN §3.3). An entry is a header word (member code in bits 0–7, a dense
//! flag in bit 8, the tail count n above), then, for a dense entry, one f32 value per dense
//! index (the spectral indices at least half of the leaves keep, zero where this entry does
//! not), then its n other spectral indices packed 4 to a word as bytes (2 to a word as u16
//! when the kept indices reach past 256), then their n values as f32 bits. Dense values are
//! summed as a vectorised axpy into slots of their own, folded into their indices once per
//! evaluation; with byte indices the accumulator's room is a fixed 256-slot array, so the
//! scatter of the tails has no bounds check.

use super::Plan;
use super::nested::FlatTree;
use super::sphere::{PathWeight, SphereMesh};

/// Group number and member of coefficient `index` of a space with `base` base triangles.
#[inline]
fn group_of(index: u32, base: u32) -> (usize, usize) {
    if index < base {
        (index as usize, 0)
    } else {
        let w = index - base;
        ((base + w / 3) as usize, (w % 3) as usize)
    }
}

/// Number of path groups of a mesh: base scaling coefficients plus one per parent.
fn group_count(mesh: &SphereMesh) -> usize {
    let base = mesh.domain.base_count();
    base + (mesh.len() - base) / 3
}

/// A compressed quantity in block layout (see the module documentation).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BlockTree {
    /// Groups per directional space, outer first (one or two spaces).
    groups: Vec<usize>,
    /// Base triangles per space.
    base: Vec<u32>,
    /// The entries of block k are `words[block_start[k]..block_start[k + 1]]` (see the module
    /// documentation); blocks are numbered outer group major.
    block_start: Vec<u32>,
    /// Entry words.
    words: Vec<u32>,
    /// Spectral indices are u16, 2 to a word (more than [`NARROW`] coefficients), else bytes.
    wide: bool,
    /// The highest spectral index kept, plus one.
    width: usize,
    /// The spectral indices most leaves keep, in the order of a dense entry's values.
    dense: Vec<u16>,
    /// The coarse blocks summed ahead of time (see [`Coarse`]), when they fit the budget.
    coarse: Option<Coarse>,
}

/// The blocks of the `k` coarsest groups of every path, summed ahead of time. Those groups
/// (a base scaling coefficient and the wavelets of the parents at levels below k − 1) are
/// constant on each triangle ("cell") of level k − 1, so their part of an evaluation depends
/// only on the cell of each direction: one record of partial sums per cell (pair) replaces
/// k (or k²) blocks, and the densest ones, since coarse coefficients are the ones every
/// threshold keeps. "Coarse levels hot in cache": the table is at most [`COARSE_BUDGET`]
/// bytes and at most as large as the layout's values (or 256 KiB).
#[derive(Clone, Debug, Default, PartialEq)]
struct Coarse {
    /// Groups per path summed here.
    k: usize,
    /// Group number of the first parent at level k − 1, per space (its cell number is the
    /// group number minus this).
    first: Vec<usize>,
    /// Cells (level k − 1 triangles) per space.
    cells: Vec<usize>,
    /// Values per record: the highest inner index kept, plus one; or the samples.
    width: usize,
    /// The records hold synthesized samples, not spectral coefficients (one space with a
    /// spectral plan: most paths then meet no fine entry and need no synthesis at all).
    samples: bool,
    /// Records, outer cell major.
    values: Vec<f32>,
}

impl Coarse {
    /// Replaces each record of spectral coefficients by its synthesis (f32 samples).
    fn synthesize(&mut self, plan: &Plan) {
        let mut coeffs = vec![0.0; plan.coeff_len()];
        let mut out = vec![0.0; plan.samples()];
        let mut scratch = vec![0.0; plan.scratch_len()];
        let mut values = Vec::with_capacity(self.values.len() / self.width * out.len());
        for rec in self.values.chunks_exact(self.width) {
            for (c, v) in coeffs.iter_mut().zip(rec) {
                *c = f64::from(*v);
            }
            plan.synthesize_with_scratch(&coeffs, &mut out, &mut scratch);
            values.extend(out.iter().map(|v| *v as f32));
        }
        self.values = values;
        self.width = out.len();
        self.samples = true;
    }
}

/// What [`BlockTree::accumulate`] leaves outside the coefficient accumulator.
#[derive(Clone, Copy, Debug)]
pub struct Sums<'a> {
    /// The accumulator holds something (false: it is all zero, nothing to synthesize).
    pub coefficients: bool,
    /// The path's coarse record as samples, to be added (times the scale) to the synthesis.
    pub samples: Option<&'a [f32]>,
}

impl Sums<'static> {
    /// Everything is in the accumulator (the flat tree's and the vertex rows' sums).
    pub const IN_ACC: Sums<'static> = Sums {
        coefficients: true,
        samples: None,
    };
}

/// An accumulator length that serves the block layout of any quantity with `coeffs` spectral
/// coefficients: at least [`BlockTree::acc_len`] (room for the indices plus at most one dense
/// slot per coefficient).
#[must_use]
pub fn acc_len_for(coeffs: usize) -> usize {
    coeffs.max(NARROW) + coeffs
}

/// The coarse groups of one cell: (group number, member weights), finest first.
type CellGroups = Vec<(usize, [f64; 3])>;

/// Spectral coefficients an accumulator of byte indices covers: [`BlockTree::accumulate`]
/// needs an accumulator at least this long (or the coefficient count, when larger).
pub const NARROW: usize = 256;

/// Bytes the coarse partial sums may take.
pub const COARSE_BUDGET: usize = 2 << 20;

impl BlockTree {
    /// The block layout of a flattened compressed quantity over `meshes` (one mesh per
    /// directional space of `flat`, outer first; one or two spaces), with its spectral `plan`
    /// (then a one-space layout keeps its coarse records as samples, [`Sums::samples`]).
    ///
    /// # Panics
    /// If `meshes` does not match `flat`'s spaces, or there are more than two.
    #[must_use]
    pub fn new(
        flat: &FlatTree,
        meshes: &[std::sync::Arc<SphereMesh>],
        plan: Option<&Plan>,
    ) -> BlockTree {
        assert!(
            meshes.len() == flat.depth() && (1..=2).contains(&meshes.len()),
            "one or two directional spaces"
        );
        let groups: Vec<usize> = meshes.iter().map(|m| group_count(m)).collect();
        let base: Vec<u32> = meshes
            .iter()
            .map(|m| m.domain.base_count() as u32)
            .collect();
        // (block, code, leaf) of every kept coefficient (pair).
        let mut items: Vec<(u32, u8, u32)> = Vec::with_capacity(flat.leaves());
        if meshes.len() == 1 {
            for (i, leaf) in flat.space(0).iter(0) {
                let (g, m) = group_of(i, base[0]);
                items.push((g as u32, m as u8, leaf));
            }
        } else {
            for (i, o) in flat.space(0).iter(0) {
                let (go, mo) = group_of(i, base[0]);
                for (j, leaf) in flat.space(1).iter(o) {
                    let (gi, mi) = group_of(j, base[1]);
                    items.push(((go * groups[1] + gi) as u32, (mo * 3 + mi) as u8, leaf));
                }
            }
        }
        items.sort_unstable_by_key(|&(b, c, _)| (b, c));
        let wide = flat.spectral_len() > NARROW;
        let per_word = if wide { 2 } else { 4 };
        let dense = dense_indices(flat);
        let mut slot = vec![u16::MAX; flat.spectral_len()];
        for (j, &i) in dense.iter().enumerate() {
            slot[usize::from(i)] = j as u16;
        }
        let blocks: usize = groups.iter().product();
        let mut words = Vec::with_capacity(2 * items.len() + flat.kept_scalars() * 5 / 4);
        let mut block_start = Vec::with_capacity(blocks + 1);
        let mut next = 0usize;
        let (mut tail_idx, mut tail_val) = (Vec::new(), Vec::new());
        for k in 0..blocks as u32 {
            block_start.push(words.len() as u32);
            while next < items.len() && items[next].0 == k {
                let (_, code, leaf) = items[next];
                let (idx, val) = flat.leaf(leaf);
                let in_dense = idx
                    .iter()
                    .filter(|&&i| slot[usize::from(i)] != u16::MAX)
                    .count();
                let use_dense = !dense.is_empty() && in_dense * 5 >= dense.len() * 3;
                tail_idx.clear();
                tail_val.clear();
                let header = words.len();
                words.push(0);
                if use_dense {
                    let first = words.len();
                    words.resize(first + dense.len(), 0f32.to_bits());
                    for (&i, &v) in idx.iter().zip(val) {
                        match slot[usize::from(i)] {
                            u16::MAX => {
                                tail_idx.push(i);
                                tail_val.push(v);
                            }
                            j => words[first + usize::from(j)] = v.to_bits(),
                        }
                    }
                } else {
                    tail_idx.extend_from_slice(idx);
                    tail_val.extend_from_slice(val);
                }
                words[header] =
                    u32::from(code) | u32::from(use_dense) << 8 | (tail_idx.len() as u32) << 9;
                for chunk in tail_idx.chunks(per_word) {
                    let mut w = 0u32;
                    for (t, &i) in chunk.iter().enumerate() {
                        w |= u32::from(i) << (t * 32 / per_word);
                    }
                    words.push(w);
                }
                words.extend(tail_val.iter().map(|v| v.to_bits()));
                next += 1;
            }
        }
        block_start.push(words.len() as u32);
        let mut t = BlockTree {
            groups,
            base,
            block_start,
            words,
            wide,
            width: flat.spectral_len(),
            dense,
            coarse: None,
        };
        t.coarse = t.coarse_sums(meshes);
        if let (1, Some(plan), Some(c)) = (meshes.len(), plan, t.coarse.as_mut()) {
            c.synthesize(plan);
        }
        t
    }

    /// The coarse partial sums for the largest k (2 ≤ k ≤ every space's level) within the
    /// budget, or None.
    fn coarse_sums(&self, meshes: &[std::sync::Arc<SphereMesh>]) -> Option<Coarse> {
        use rayon::prelude::*;
        let width = self.width;
        let budget = COARSE_BUDGET.min((self.words.len() * 4).max(256 << 10));
        let max_k = meshes.iter().map(|m| m.level).min()?;
        let cells_at = |m: &SphereMesh, k: usize| m.domain.base_count() << (2 * (k - 1));
        let k = (2..=max_k).rev().find(|&k| {
            meshes.iter().map(|m| cells_at(m, k)).product::<usize>() * width * 4 <= budget
        })?;
        // The coarse groups of a direction in each cell, and the cell numbering.
        let mut groups: Vec<Vec<CellGroups>> = Vec::new();
        let mut first = Vec::new();
        let mut cells = Vec::new();
        for (s, m) in meshes.iter().enumerate() {
            let mut path = [PathWeight {
                index: 0,
                weight: 0.0,
            }; 64];
            let per_cell: Vec<CellGroups> = super::sphere::triangles(m.domain, k - 1)
                .iter()
                .map(|t| {
                    let n = m
                        .path_weights(t.centroid(), &mut path)
                        .expect("a cell's centroid lies in the domain");
                    let mut g = [(0usize, [0.0f64; 3]); 16];
                    let count = to_groups(&path[..n], self.base[s], &mut g);
                    g[count - k..count].to_vec()
                })
                .collect();
            first.push(group_of(m.wavelet_index(k - 1, 0, 0) as u32, self.base[s]).0);
            cells.push(per_cell.len());
            groups.push(per_cell);
        }
        let mut values = vec![0.0f32; cells.iter().product::<usize>() * width];
        let n1 = self.groups.get(1).copied().unwrap_or(0);
        values
            .par_chunks_mut(width * cells.get(1).copied().unwrap_or(1))
            .enumerate()
            .for_each(|(co, row)| {
                let mut room = vec![0.0f64; self.acc_len()];
                for (ci, rec) in row.chunks_exact_mut(width).enumerate() {
                    room.fill(0.0);
                    let (acc, dacc) = room.split_at_mut(self.room());
                    if meshes.len() == 1 {
                        for &(go, w) in &groups[0][co] {
                            let (a, b) = (
                                self.block_start[go] as usize,
                                self.block_start[go + 1] as usize,
                            );
                            self.add_block(a, b, |c| w[c as usize], acc, dacc);
                        }
                    } else {
                        for &(go, wo) in &groups[0][co] {
                            for &(gi, wi) in &groups[1][ci] {
                                let kk = go * n1 + gi;
                                let (a, b) = (
                                    self.block_start[kk] as usize,
                                    self.block_start[kk + 1] as usize,
                                );
                                self.add_block(
                                    a,
                                    b,
                                    |c| wo[(c / 3) as usize] * wi[(c % 3) as usize],
                                    acc,
                                    dacc,
                                );
                            }
                        }
                    }
                    self.fold_dense(acc, dacc);
                    for (r, v) in rec.iter_mut().zip(acc.iter()) {
                        *r = *v as f32;
                    }
                }
            });
        Some(Coarse {
            k,
            first,
            cells,
            width,
            samples: false,
            values,
        })
    }

    /// Bytes of the layout's arrays.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.block_start.len() * 4
            + self.words.len() * 4
            + self.coarse.as_ref().map_or(0, |c| c.values.len() * 4)
    }

    /// The accumulator length [`BlockTree::accumulate`] needs: room for the spectral indices
    /// ([`NARROW`] with byte indices, else the highest index plus one), then one slot per
    /// dense index. At most twice the coefficient count, or [`NARROW`] plus it.
    #[must_use]
    pub fn acc_len(&self) -> usize {
        self.room() + self.dense.len()
    }

    /// How many entries are [dense, sparse].
    #[cfg(test)]
    fn entry_kinds(&self) -> [usize; 2] {
        let mut k = [0; 2];
        let mut count = |_: u8, dense: &[u32], _: &[u32], _: &[u32]| {
            k[usize::from(dense.is_empty())] += 1;
        };
        if self.wide {
            for_entries::<2>(&self.words, self.dense.len(), &mut count);
        } else {
            for_entries::<4>(&self.words, self.dense.len(), &mut count);
        }
        k
    }

    /// Slots addressed by spectral index at the start of the accumulator.
    fn room(&self) -> usize {
        if self.wide { self.width } else { NARROW }
    }

    /// Adds the dense slots into their spectral indices.
    #[inline]
    fn fold_dense(&self, acc: &mut [f64], dacc: &[f64]) {
        for (&i, &v) in self.dense.iter().zip(dacc) {
            acc[usize::from(i)] += v;
        }
    }

    /// The coarse record of the cells the paths' groups `g` fall in, with how many groups per
    /// path it covers and whether it holds samples; None when there is none (the blocks do it
    /// all).
    #[inline]
    fn coarse_record(
        &self,
        g: &[[(usize, [f64; 3]); 16]; 2],
        counts: [usize; 2],
    ) -> Option<(usize, &[f32], bool)> {
        let c = self.coarse.as_ref()?;
        let mut rec = 0usize;
        for s in 0..self.groups.len() {
            if counts[s] <= c.k {
                return None;
            }
            // The level k − 1 parent of the path: its group number gives the cell.
            rec = rec * c.cells[s] + (g[s][counts[s] - 1 - c.k].0 - c.first[s]);
        }
        Some((
            c.k,
            &c.values[rec * c.width..(rec + 1) * c.width],
            c.samples,
        ))
    }

    /// `acc += scale · record`.
    #[inline]
    fn add_record(scale: f64, record: &[f32], acc: &mut [f64]) {
        for (a, v) in acc.iter_mut().zip(record) {
            *a += scale * f64::from(*v);
        }
    }

    /// Adds the entries of words `a..b` (whole entries of one block) to `acc` (the room) and
    /// `dacc` (the dense slots), member weights from `w`.
    #[inline(always)]
    fn add_block(
        &self,
        a: usize,
        b: usize,
        w: impl Fn(u8) -> f64,
        acc: &mut [f64],
        dacc: &mut [f64],
    ) {
        let words = &self.words[a..b];
        let d = self.dense.len();
        if self.wide {
            for_entries::<2>(words, d, |code, dense, idx, val| {
                let we = w(code);
                add_dense(we, dense, dacc);
                for (iw, vw) in idx.iter().zip(val.chunks(2)) {
                    for (t, &v) in vw.iter().enumerate() {
                        let i = (iw >> (16 * t)) & 0xffff;
                        acc[i as usize] += we * f64::from(f32::from_bits(v));
                    }
                }
            });
        } else {
            let acc: &mut [f64; NARROW] = acc.try_into().expect("NARROW slots of room");
            for_entries::<4>(words, d, |code, dense, idx, val| {
                let we = w(code);
                add_dense(we, dense, dacc);
                for (iw, vw) in idx.iter().zip(val.chunks(4)) {
                    for (&i, &v) in iw.to_le_bytes().iter().zip(vw) {
                        acc[usize::from(i)] += we * f64::from(f32::from_bits(v));
                    }
                }
            });
        }
    }

    /// Adds `scale` times the value at the directions whose path weights are `paths` (one
    /// slice per space, outer first, as [`SphereMesh::path_weights`] writes them) to `acc`
    /// (the dense spectral coefficient vector, or one scalar). The same sum as
    /// [`FlatTree::accumulate`], in block order, from f32 values, except a coarse record kept
    /// as samples, which is returned to be added after the synthesis. Allocates nothing.
    ///
    /// # Panics
    /// If a path has more than 16 groups, or `acc` is shorter than [`BlockTree::acc_len`].
    // Not `#[inline]`: compiled once here, with its helpers inlined into it, rather than
    // again in each calling crate, where the closures of `add_block` were left as calls.
    pub fn accumulate<'s>(
        &'s self,
        scale: f64,
        paths: &[&[PathWeight]],
        acc: &mut [f64],
    ) -> Sums<'s> {
        let mut g = [[(0usize, [0.0f64; 3]); 16]; 2];
        let mut counts = [0usize; 2];
        for (s, p) in paths.iter().enumerate().take(self.groups.len()) {
            counts[s] = to_groups(p, self.base[s], &mut g[s]);
        }
        let coarse = self.coarse_record(&g, counts);
        let skip = coarse.map_or(0, |(k, _, _)| k);
        if self.groups.len() == 1 {
            // The coarsest `skip` groups are the last ones of the path.
            let fine = g[0][..counts[0] - skip].iter().copied();
            return self.sum_one(scale, fine, coarse.map(|(_, r, s)| (r, s)), acc, 0);
        }
        let (acc, dacc) = acc.split_at_mut(self.room());
        let dacc = &mut dacc[..self.dense.len()];
        dacc.fill(0.0);
        let n1 = self.groups[1];
        let (fine0, fine1) = (counts[0] - skip, counts[1] - skip);
        // Two passes per batch of blocks. First every block's word range, touching each of
        // its cache lines (and the coarse record's), so that the misses of all the path's
        // blocks overlap instead of following one another; then the sums.
        const BATCH: usize = 32;
        let mut todo = [(0u32, 0u32, 0u8, 0u8); BATCH];
        let mut n = 0;
        let mut sink = 0u32;
        let flush = |todo: &[(u32, u32, u8, u8)], acc: &mut [f64], dacc: &mut [f64]| {
            for &(a, b, p, q) in todo {
                let (wo, wi) = (g[0][p as usize].1, g[1][q as usize].1);
                let wo = [scale * wo[0], scale * wo[1], scale * wo[2]];
                self.add_block(
                    a as usize,
                    b as usize,
                    |c| wo[(c / 3) as usize] * wi[(c % 3) as usize],
                    acc,
                    dacc,
                );
            }
        };
        for (p, &(go, _)) in g[0][..counts[0]].iter().enumerate() {
            let row = go * n1;
            // A coarse outer group meets only the fine inner groups here.
            let inner = if p < fine0 { counts[1] } else { fine1 };
            for (q, &(gi, _)) in g[1][..inner].iter().enumerate() {
                let k = row + gi;
                let (a, b) = (self.block_start[k], self.block_start[k + 1]);
                if a == b {
                    continue;
                }
                for w in self.words[a as usize..b as usize].iter().step_by(16) {
                    sink = sink.wrapping_add(*w);
                }
                todo[n] = (a, b, p as u8, q as u8);
                n += 1;
                if n == BATCH {
                    flush(&todo, acc, dacc);
                    n = 0;
                }
            }
        }
        // Two spaces keep their records in coefficients.
        if let Some((_, record, _)) = coarse {
            for v in record.iter().step_by(16) {
                sink = sink.wrapping_add(v.to_bits());
            }
            Self::add_record(scale, record, acc);
        }
        std::hint::black_box(sink);
        flush(&todo[..n], acc, dacc);
        self.fold_dense(acc, dacc);
        Sums {
            coefficients: true,
            samples: None,
        }
    }

    /// For a one-space layout with coarse records: the level of the records' cells (k − 1),
    /// from which [`BlockTree::accumulate_fine`] needs path weights; else None.
    #[must_use]
    pub fn fine_from(&self) -> Option<usize> {
        match &self.coarse {
            Some(c) if self.groups.len() == 1 => Some(c.k - 1),
            _ => None,
        }
    }

    /// [`BlockTree::accumulate`] for one space from the fine part of the path alone: `fine`
    /// holds the weights [`SphereMesh::fine_path_weights`] gives from level
    /// [`BlockTree::fine_from`], `cell` the triangle it gives (the record's cell). Nothing
    /// is cleared beforehand: `acc[..len]` (the coefficients the caller reads) is zeroed
    /// before the first value is added to it, and left untouched when the sums return
    /// `coefficients: false` (most evaluations of an EDF). The same sum, in the same order.
    ///
    /// # Panics
    /// If the layout is not one space with coarse records, `fine` is not whole groups of
    /// three, or `acc` is shorter than [`BlockTree::acc_len`] or `len`.
    pub fn accumulate_fine<'s>(
        &'s self,
        scale: f64,
        fine: &[PathWeight],
        cell: usize,
        acc: &mut [f64],
        len: usize,
    ) -> Sums<'s> {
        let c = self.coarse.as_ref().expect("a layout with coarse records");
        assert!(
            self.groups.len() == 1 && fine.len().is_multiple_of(3),
            "one space, whole groups"
        );
        let record = &c.values[cell * c.width..(cell + 1) * c.width];
        let groups = fine.chunks_exact(3).map(|t| {
            let (g, _) = group_of(t[0].index, self.base[0]);
            (g, [t[0].weight, t[1].weight, t[2].weight])
        });
        self.sum_one(scale, groups, Some((record, c.samples)), acc, len)
    }

    /// The one-space sum: a coefficient record first, then the blocks of `groups`; a sample
    /// record is returned. `acc[..clear]` and the dense slots are zeroed before the first
    /// value is added.
    #[inline(always)]
    fn sum_one<'s>(
        &'s self,
        scale: f64,
        groups: impl Iterator<Item = (usize, [f64; 3])>,
        record: Option<(&'s [f32], bool)>,
        acc: &mut [f64],
        clear: usize,
    ) -> Sums<'s> {
        let (acc, dacc) = acc.split_at_mut(self.room());
        let dacc = &mut dacc[..self.dense.len()];
        let mut sums = Sums {
            coefficients: false,
            samples: None,
        };
        let start = |sums: &mut Sums<'_>, acc: &mut [f64], dacc: &mut [f64]| {
            if !sums.coefficients {
                acc[..clear].fill(0.0);
                dacc.fill(0.0);
                sums.coefficients = true;
            }
        };
        match record {
            Some((record, true)) => sums.samples = Some(record),
            Some((record, false)) => {
                start(&mut sums, acc, dacc);
                Self::add_record(scale, record, acc);
            }
            None => {}
        }
        for (go, w) in groups {
            let (a, b) = (
                self.block_start[go] as usize,
                self.block_start[go + 1] as usize,
            );
            if a < b {
                start(&mut sums, acc, dacc);
                self.add_block(a, b, |c| scale * w[c as usize], acc, dacc);
            }
        }
        if sums.coefficients {
            self.fold_dense(acc, dacc);
        }
        sums
    }
}

/// Calls `f(code, dense value words, tail index words, tail value words)` for each entry of
/// `words` (whole entries), with `d` dense slots and `PER` tail indices to an index word.
#[inline]
fn for_entries<const PER: usize>(
    words: &[u32],
    d: usize,
    mut f: impl FnMut(u8, &[u32], &[u32], &[u32]),
) {
    let mut e = 0;
    while e < words.len() {
        let h = words[e];
        let nd = if h & 0x100 != 0 { d } else { 0 };
        let n = (h >> 9) as usize;
        let ni = n.div_ceil(PER);
        let (dense, rest) = words[e + 1..].split_at(nd);
        let (idx, rest) = rest.split_at(ni);
        f(h as u8, dense, idx, &rest[..n]);
        e += 1 + nd + ni + n;
    }
}

/// `dacc += w · values` over a dense entry's slots (none for a sparse entry).
#[inline]
fn add_dense(w: f64, values: &[u32], dacc: &mut [f64]) {
    for (a, &v) in dacc.iter_mut().zip(values) {
        *a += w * f64::from(f32::from_bits(v));
    }
}

/// The spectral indices that at least half of `flat`'s leaves keep, ascending: the slots of a
/// dense entry.
fn dense_indices(flat: &FlatTree) -> Vec<u16> {
    let mut count = vec![0usize; flat.spectral_len()];
    for n in 0..flat.leaves() as u32 {
        for &i in flat.leaf(n).0 {
            count[usize::from(i)] += 1;
        }
    }
    (0..count.len() as u16)
        .filter(|&i| count[usize::from(i)] * 2 >= flat.leaves().max(1))
        .collect()
}

/// Regroups a path into its groups with the weights of their members; returns the count.
#[inline]
fn to_groups(path: &[PathWeight], base: u32, out: &mut [(usize, [f64; 3]); 16]) -> usize {
    let mut n = 0;
    for pw in path {
        let (g, m) = group_of(pw.index, base);
        if n > 0 && out[n - 1].0 == g {
            out[n - 1].1[m] = pw.weight;
        } else {
            let mut w = [0.0; 3];
            w[m] = pw.weight;
            out[n] = (g, w);
            n += 1;
        }
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::nested::{ThresholdMode, compress_quantity};
    use crate::wavelet::octa::Domain;
    use crate::wavelet::sphere::SphereCoeffs;
    use crate::wavelet::{Mode, Planner};
    use glam::DVec3;
    use rand::{RngExt, SeedableRng};

    fn dir(rng: &mut rand_pcg::Pcg64) -> DVec3 {
        DVec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
    }

    /// A level-`level` hemisphere BRDF-like quantity with `n`-sample spectra: smooth ones on
    /// even rows, one spike on odd rows (so that some entries keep the common spectral
    /// indices and some do not).
    fn two_space(level: usize, n: usize) -> SphereCoeffs<SphereCoeffs<Vec<f64>>> {
        let hemi = SphereMesh::shared(Domain::Hemisphere, level);
        let rows: Vec<SphereCoeffs<Vec<f64>>> = (0..hemi.len())
            .map(|r| {
                let leaves: Vec<Vec<f64>> = (0..hemi.len())
                    .map(|c| {
                        (0..n)
                            .map(|k| {
                                if r % 2 == 0 {
                                    1.0 + ((r * 7 + c * 3 + k) % 11) as f64 * 0.1
                                } else {
                                    f64::from(u8::from(k == (r + c) % n)) * 3.0
                                }
                            })
                            .collect()
                    })
                    .collect();
                SphereCoeffs {
                    coeffs: hemi.analyze(&leaves),
                    mesh: hemi.clone(),
                }
            })
            .collect();
        SphereCoeffs {
            coeffs: hemi.analyze(&rows),
            mesh: hemi,
        }
    }

    /// A one-space spectral layout (an EDF's) keeps its coarse records as samples and is read
    /// from the fine levels of the path: its records plus the synthesis of what the fine
    /// blocks add equal the synthesis of the flat tree's whole sum; paths that meet no fine
    /// entry leave the accumulator alone (one accumulator, never cleared by the test, serves
    /// every direction), and both kinds of path occur.
    #[test]
    fn one_space_sample_records_are_the_flat_sum() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let n = 24;
        let plan = Planner::global()
            .plan("db2", Mode::Periodization, n, 2)
            .unwrap();
        let sphere = SphereMesh::shared(Domain::Sphere, 4);
        // Smooth spectra, with a spike in a few leaves so that some fine wavelets are kept.
        let leaves: Vec<Vec<f64>> = (0..sphere.len())
            .map(|i| {
                (0..n)
                    .map(|k| {
                        let spike = if i % 37 == 0 && k == i % n { 4.0 } else { 0.0 };
                        1.0 + 0.3 * ((i as f64 * 0.05).sin() + (k as f64 * 0.2).cos()) + spike
                    })
                    .collect()
            })
            .collect();
        let q = SphereCoeffs {
            coeffs: sphere.analyze(&leaves),
            mesh: sphere.clone(),
        };
        let s = compress_quantity(
            &q,
            &[0.02, 0.02],
            false,
            ThresholdMode::Generic,
            Some(plan.clone()),
        )
        .unwrap();
        let flat = FlatTree::new::<SphereCoeffs<Vec<f64>>>(&s);
        let blocks = BlockTree::new(&flat, std::slice::from_ref(&sphere), Some(&plan));
        assert!(blocks.coarse.as_ref().is_some_and(|c| c.samples));
        let from = blocks.fine_from().expect("coarse records");
        let len = plan.coeff_len();
        let mut acc = vec![f64::NAN; blocks.acc_len()];
        let mut p = [PathWeight {
            index: 0,
            weight: 0.0,
        }; 64];
        let (mut sc, mut want, mut got) = (
            vec![0.0; plan.scratch_len()],
            vec![0.0; plan.samples()],
            vec![0.0; plan.samples()],
        );
        let mut met = [0usize; 2];
        for _ in 0..400 {
            let d = dir(&mut rng);
            let Some(np) = sphere.path_weights(d, &mut p) else {
                continue;
            };
            let mut x = vec![0.0; len];
            flat.accumulate(0.7, &[&p[..np]], &mut x);
            plan.synthesize_with_scratch(&x, &mut want, &mut sc);
            let (m, cell) = sphere.fine_path_weights(d, from, &mut p).unwrap();
            let sums = blocks.accumulate_fine(0.7, &p[..m], cell, &mut acc, len);
            let record = sums.samples.expect("a sample record");
            met[usize::from(sums.coefficients)] += 1;
            if sums.coefficients {
                plan.synthesize_with_scratch(&acc[..len], &mut got, &mut sc);
            } else {
                got.fill(0.0);
            }
            let top = want.iter().map(|v| v.abs()).fold(0.0, f64::max);
            for (k, (w, g)) in want.iter().zip(&got).enumerate() {
                let v = g + 0.7 * f64::from(record[k]);
                assert!((w - v).abs() <= 1e-5 * top, "sample {k}: {w} vs {v}");
            }
        }
        assert!(
            met[0] > 0 && met[1] > 0,
            "paths without and with fine entries: {met:?}"
        );
    }

    /// The block layout sums what the flat tree sums (to f32 rounding of the values), for
    /// one and two spaces, spectral and monochrome, with byte and u16 spectral indices, dense
    /// and sparse entries, at seeded random directions.
    #[test]
    fn blocks_sum_what_the_flat_tree_sums() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(77);
        let sphere = SphereMesh::shared(Domain::Sphere, 2);
        type Q = SphereCoeffs<SphereCoeffs<Vec<f64>>>;
        // (level, samples, basis, level of the 1D transform, whether indices are u16)
        for (level, n, basis, j, wide) in [(3, 12, "db2", 2, false), (2, 300, "haar", 3, true)] {
            let plan = Planner::global()
                .plan(basis, Mode::Periodization, n, j)
                .unwrap();
            let q = two_space(level, n);
            let hemi = q.mesh.clone();
            let mut kinds = [0usize; 2];
            let mut saw_wide = false;
            for eps in [0.0, 0.01, 0.1] {
                let s = compress_quantity(
                    &q,
                    &[eps, eps, eps],
                    false,
                    ThresholdMode::Generic,
                    Some(plan.clone()),
                )
                .unwrap();
                let flat = FlatTree::new::<Q>(&s);
                let blocks = BlockTree::new(&flat, &[hemi.clone(), hemi.clone()], Some(&plan));
                // u16 indices when the kept ones reach past 256.
                assert_eq!(blocks.wide, flat.spectral_len() > NARROW);
                saw_wide |= blocks.wide;
                // The coarse partial sums are in use (the `level` coarsest groups per path).
                assert_eq!(blocks.coarse.as_ref().map(|c| c.k), Some(level));
                let k = blocks.entry_kinds();
                kinds = [kinds[0] + k[0], kinds[1] + k[1]];
                let mut p = [[PathWeight {
                    index: 0,
                    weight: 0.0,
                }; 64]; 2];
                assert!(acc_len_for(plan.coeff_len()) >= blocks.acc_len());
                let mut y = vec![f64::NAN; blocks.acc_len()];
                for _ in 0..300 {
                    let (a, b) = (dir(&mut rng), dir(&mut rng));
                    let (Some(n0), Some(n1)) = (
                        hemi.path_weights(a, &mut p[0]),
                        hemi.path_weights(b, &mut p[1]),
                    ) else {
                        continue;
                    };
                    let mut x = vec![0.0; plan.coeff_len()];
                    y.fill(0.0);
                    flat.accumulate(0.7, &[&p[0][..n0], &p[1][..n1]], &mut x);
                    blocks.accumulate(0.7, &[&p[0][..n0], &p[1][..n1]], &mut y);
                    let scale = x.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-30);
                    // The room holds every kept index; above it are the dense slots.
                    let m = x.len().min(blocks.room());
                    assert!(x[m..].iter().all(|v| *v == 0.0));
                    for (u, v) in x.iter().zip(&y[..m]) {
                        assert!((u - v).abs() <= 1e-6 * scale, "{u} vs {v}");
                    }
                    // Nothing is left above the coefficients but the room's zeros.
                    assert!(y[m..blocks.room()].iter().all(|v| *v == 0.0));
                }
            }
            assert!(
                kinds[0] > 0 && kinds[1] > 0,
                "dense and sparse entries: {kinds:?}"
            );
            assert_eq!(saw_wide, wide);
        }
        // One space, monochrome.
        let f: Vec<f64> = (0..sphere.len())
            .map(|i| (i as f64 * 0.7).sin() + 2.0)
            .collect();
        let q1 = SphereCoeffs {
            coeffs: sphere.analyze(&f),
            mesh: sphere.clone(),
        };
        let s = compress_quantity(&q1, &[0.01], false, ThresholdMode::Generic, None).unwrap();
        let flat = FlatTree::new::<SphereCoeffs<f64>>(&s);
        let blocks = BlockTree::new(&flat, std::slice::from_ref(&sphere), None);
        assert_eq!(blocks.coarse.as_ref().map(|c| c.k), Some(2));
        let mut p = [PathWeight {
            index: 0,
            weight: 0.0,
        }; 64];
        for _ in 0..300 {
            let Some(n) = sphere.path_weights(dir(&mut rng), &mut p) else {
                continue;
            };
            let (mut x, mut y) = ([0.0], vec![0.0; blocks.acc_len()]);
            flat.accumulate(1.0, &[&p[..n]], &mut x);
            blocks.accumulate(1.0, &[&p[..n]], &mut y);
            assert!((x[0] - y[0]).abs() <= 1e-6 * x[0].abs().max(1.0));
        }
        // From the fine levels and the cell alone: the same sum, bitwise, into an
        // accumulator it clears itself.
        let from = blocks.fine_from().expect("one space with coarse records");
        assert_eq!(from, 1);
        let mut fine = p;
        for _ in 0..300 {
            let d = dir(&mut rng);
            let Some(n) = sphere.path_weights(d, &mut p) else {
                continue;
            };
            let (m, cell) = sphere.fine_path_weights(d, from, &mut fine).unwrap();
            assert_eq!(&fine[..m], &p[..m]);
            assert_eq!(Some(cell), sphere.locate_at(d, from));
            let mut y = vec![0.0; blocks.acc_len()];
            let mut z = vec![f64::NAN; blocks.acc_len()];
            blocks.accumulate(1.0, &[&p[..n]], &mut y);
            let sums = blocks.accumulate_fine(1.0, &fine[..m], cell, &mut z, 1);
            assert!(sums.coefficients && sums.samples.is_none());
            assert_eq!(y[0].to_bits(), z[0].to_bits());
        }
    }
}
