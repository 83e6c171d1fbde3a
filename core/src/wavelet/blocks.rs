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
//! of entries and values. For one space a block is one group. Values are stored as f32.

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
    /// Entries of block k are `entry_code[block_start[k]..block_start[k + 1]]`; blocks are
    /// numbered outer group major.
    block_start: Vec<u32>,
    /// Member code of each entry: `m_outer · 3 + m_inner` (or `m` for one space).
    entry_code: Vec<u8>,
    /// Values of entry e are `index[entry_start[e]..entry_start[e + 1]]`, `value[..]`.
    entry_start: Vec<u32>,
    /// Spectral coefficient index of each value (0 for monochrome).
    index: Vec<u16>,
    /// Values.
    value: Vec<f32>,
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
    /// Values per record: the highest inner index kept, plus one.
    width: usize,
    /// Records, outer cell major.
    values: Vec<f32>,
}

/// The coarse groups of one cell: (group number, member weights), finest first.
type CellGroups = Vec<(usize, [f64; 3])>;

/// Bytes the coarse partial sums may take.
pub const COARSE_BUDGET: usize = 2 << 20;

impl BlockTree {
    /// The block layout of a flattened compressed quantity over `meshes` (one mesh per
    /// directional space of `flat`, outer first; one or two spaces).
    ///
    /// # Panics
    /// If `meshes` does not match `flat`'s spaces, or there are more than two.
    #[must_use]
    pub fn new(flat: &FlatTree, meshes: &[std::sync::Arc<SphereMesh>]) -> BlockTree {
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
        let blocks: usize = groups.iter().product();
        let mut t = BlockTree {
            groups,
            base,
            block_start: Vec::with_capacity(blocks + 1),
            entry_code: Vec::with_capacity(items.len()),
            entry_start: Vec::with_capacity(items.len() + 1),
            index: Vec::with_capacity(flat.kept_scalars()),
            value: Vec::with_capacity(flat.kept_scalars()),
            coarse: None,
        };
        t.entry_start.push(0);
        let mut next = 0usize;
        for k in 0..blocks as u32 {
            t.block_start.push(t.entry_code.len() as u32);
            while next < items.len() && items[next].0 == k {
                let (_, code, leaf) = items[next];
                let (idx, val) = flat.leaf(leaf);
                t.entry_code.push(code);
                t.index.extend_from_slice(idx);
                t.value.extend_from_slice(val);
                t.entry_start.push(t.value.len() as u32);
                next += 1;
            }
        }
        t.block_start.push(t.entry_code.len() as u32);
        t.coarse = t.coarse_sums(meshes);
        t
    }

    /// The coarse partial sums for the largest k (2 ≤ k ≤ every space's level) within the
    /// budget, or None.
    fn coarse_sums(&self, meshes: &[std::sync::Arc<SphereMesh>]) -> Option<Coarse> {
        use rayon::prelude::*;
        let width = self.index.iter().max().map_or(1, |m| *m as usize + 1);
        let budget = COARSE_BUDGET.min((self.value.len() * 4).max(256 << 10));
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
                let mut acc = vec![0.0f64; width];
                for (ci, rec) in row.chunks_exact_mut(width).enumerate() {
                    acc.fill(0.0);
                    if meshes.len() == 1 {
                        for &(go, w) in &groups[0][co] {
                            let (a, b) = (
                                self.block_start[go] as usize,
                                self.block_start[go + 1] as usize,
                            );
                            self.add_block(a, b, |c| w[c as usize], &mut acc);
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
                                    &mut acc,
                                );
                            }
                        }
                    }
                    for (r, v) in rec.iter_mut().zip(&acc) {
                        *r = *v as f32;
                    }
                }
            });
        Some(Coarse {
            k,
            first,
            cells,
            width,
            values,
        })
    }

    /// Bytes of the layout's arrays.
    #[must_use]
    pub fn memory_bytes(&self) -> usize {
        self.block_start.len() * 4
            + self.entry_code.len()
            + self.entry_start.len() * 4
            + self.index.len() * 2
            + self.value.len() * 4
            + self.coarse.as_ref().map_or(0, |c| c.values.len() * 4)
    }

    /// Adds `scale` times the coarse record of the cells the paths' groups `g` fall in to
    /// `acc`; returns how many groups per path it covered (0: none, the blocks do it all).
    #[inline]
    fn add_coarse(
        &self,
        scale: f64,
        g: &[[(usize, [f64; 3]); 16]; 2],
        counts: [usize; 2],
        acc: &mut [f64],
    ) -> usize {
        let Some(c) = &self.coarse else {
            return 0;
        };
        let mut rec = 0usize;
        for s in 0..self.groups.len() {
            if counts[s] <= c.k {
                return 0;
            }
            // The level k − 1 parent of the path: its group number gives the cell.
            rec = rec * c.cells[s] + (g[s][counts[s] - 1 - c.k].0 - c.first[s]);
        }
        let values = &c.values[rec * c.width..(rec + 1) * c.width];
        for (a, v) in acc.iter_mut().zip(values) {
            *a += scale * f64::from(*v);
        }
        c.k
    }

    /// Adds entry range `a..b` of one block to `acc`, member weights from `w`.
    #[inline]
    fn add_block(&self, a: usize, b: usize, w: impl Fn(u8) -> f64, acc: &mut [f64]) {
        for e in a..b {
            let we = w(self.entry_code[e]);
            let (s, t) = (
                self.entry_start[e] as usize,
                self.entry_start[e + 1] as usize,
            );
            for (&i, &v) in self.index[s..t].iter().zip(&self.value[s..t]) {
                acc[i as usize] += we * f64::from(v);
            }
        }
    }

    /// Adds `scale` times the value at the directions whose path weights are `paths` (one
    /// slice per space, outer first, as [`SphereMesh::path_weights`] writes them) to `acc`
    /// (the dense spectral coefficient vector, or one scalar). The same sum as
    /// [`FlatTree::accumulate`], in block order, from f32 values. Allocates nothing.
    ///
    /// # Panics
    /// If a path has more than 16 groups, or `acc` is too short.
    #[inline]
    pub fn accumulate(&self, scale: f64, paths: &[&[PathWeight]], acc: &mut [f64]) {
        let mut g = [[(0usize, [0.0f64; 3]); 16]; 2];
        let mut counts = [0usize; 2];
        for (s, p) in paths.iter().enumerate().take(self.groups.len()) {
            counts[s] = to_groups(p, self.base[s], &mut g[s]);
        }
        let skip = self.add_coarse(scale, &g, counts, acc);
        if self.groups.len() == 1 {
            // The coarsest `skip` groups are the last ones of the path.
            for &(go, w) in &g[0][..counts[0] - skip] {
                let (a, b) = (
                    self.block_start[go] as usize,
                    self.block_start[go + 1] as usize,
                );
                self.add_block(a, b, |c| scale * w[c as usize], acc);
            }
            return;
        }
        let n1 = self.groups[1];
        let (fine0, fine1) = (counts[0] - skip, counts[1] - skip);
        // Two passes per batch of blocks: first every block's entry range (independent
        // loads of scattered block starts, so their cache misses overlap), then the sums.
        const BATCH: usize = 16;
        let mut todo = [(0u32, 0u32, 0u8, 0u8); BATCH];
        let mut n = 0;
        let flush = |todo: &[(u32, u32, u8, u8)], acc: &mut [f64]| {
            for &(a, b, p, q) in todo {
                let (wo, wi) = (g[0][p as usize].1, g[1][q as usize].1);
                let wo = [scale * wo[0], scale * wo[1], scale * wo[2]];
                self.add_block(
                    a as usize,
                    b as usize,
                    |c| wo[(c / 3) as usize] * wi[(c % 3) as usize],
                    acc,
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
                todo[n] = (a, b, p as u8, q as u8);
                n += 1;
                if n == BATCH {
                    flush(&todo, acc);
                    n = 0;
                }
            }
        }
        flush(&todo[..n], acc);
    }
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

    /// The block layout sums what the flat tree sums (to f32 rounding of the values), for
    /// one and two spaces, spectral and monochrome, at seeded random directions.
    #[test]
    fn blocks_sum_what_the_flat_tree_sums() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(77);
        let hemi = SphereMesh::shared(Domain::Hemisphere, 3);
        let sphere = SphereMesh::shared(Domain::Sphere, 2);
        let plan = Planner::global()
            .plan("db2", Mode::Periodization, 12, 2)
            .unwrap();
        // Two spaces, spectral.
        let rows: Vec<SphereCoeffs<Vec<f64>>> = (0..hemi.len())
            .map(|r| {
                let leaves: Vec<Vec<f64>> = (0..hemi.len())
                    .map(|c| {
                        (0..12)
                            .map(|k| 1.0 + ((r * 7 + c * 3 + k) % 11) as f64 * 0.1)
                            .collect()
                    })
                    .collect();
                SphereCoeffs {
                    coeffs: hemi.analyze(&leaves),
                    mesh: hemi.clone(),
                }
            })
            .collect();
        let q = SphereCoeffs {
            coeffs: hemi.analyze(&rows),
            mesh: hemi.clone(),
        };
        type Q = SphereCoeffs<SphereCoeffs<Vec<f64>>>;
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
            let blocks = BlockTree::new(&flat, &[hemi.clone(), hemi.clone()]);
            // The coarse partial sums are in use (level 3: the 3 coarsest groups per path).
            assert_eq!(blocks.coarse.as_ref().map(|c| c.k), Some(3));
            let mut p = [[PathWeight {
                index: 0,
                weight: 0.0,
            }; 64]; 2];
            for _ in 0..300 {
                let (a, b) = (dir(&mut rng), dir(&mut rng));
                let (Some(n0), Some(n1)) = (
                    hemi.path_weights(a, &mut p[0]),
                    hemi.path_weights(b, &mut p[1]),
                ) else {
                    continue;
                };
                let (mut x, mut y) = (vec![0.0; 12], vec![0.0; 12]);
                flat.accumulate(0.7, &[&p[0][..n0], &p[1][..n1]], &mut x);
                blocks.accumulate(0.7, &[&p[0][..n0], &p[1][..n1]], &mut y);
                let scale = x.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-30);
                for (u, v) in x.iter().zip(&y) {
                    assert!((u - v).abs() <= 1e-6 * scale, "{u} vs {v}");
                }
            }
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
        let blocks = BlockTree::new(&flat, std::slice::from_ref(&sphere));
        assert_eq!(blocks.coarse.as_ref().map(|c| c.k), Some(2));
        let mut p = [PathWeight {
            index: 0,
            weight: 0.0,
        }; 64];
        for _ in 0..300 {
            let Some(n) = sphere.path_weights(dir(&mut rng), &mut p) else {
                continue;
            };
            let (mut x, mut y) = ([0.0], [0.0]);
            flat.accumulate(1.0, &[&p[..n]], &mut x);
            blocks.accumulate(1.0, &[&p[..n]], &mut y);
            assert!((x[0] - y[0]).abs() <= 1e-6 * x[0].abs().max(1.0));
        }
    }
}
