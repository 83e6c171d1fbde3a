//! The photon map's kd-tree (DESIGN §5, "the compact photon map"): an implicit, balanced
//! kd-tree over positions quantised to 16 bits per axis, with no per-photon overhead.
//!
//! **Quantisation.** Positions are stored as `u16` coordinates on one isotropic grid over the
//! photons' bounding box (one array per axis, so that a leaf's distances are computed in a
//! vectorised loop): `q = round((p − lo) / step)` with `step` = the box's largest extent
//! / 65535. Distances are computed in grid units and scaled by `step²`, so the k nearest by
//! the quantised positions are exact for those positions.
//!
//! **Layout.** The photons are permuted into tree order: a range of the array is a subtree,
//! its middle element is the node's splitting photon, the elements before it lie at or below
//! the split plane and the ones after it at or above. Ranges of at most [`LEAF`] photons are
//! leaves, scanned linearly. The only stored structure is each node's split axis (the axis of
//! largest spread of its photons), one byte per node in heap numbering: a few thousandths of a
//! byte per photon. No index array, no bounding boxes, no pointers.
//!
//! **Leaf size.** 64 photons: with the distances vectorised, a big leaf costs little more to
//! scan than a small one and saves the descent's node visits. On the photon-map protocol
//! (100,000 photons, k = 500, 512²; the gathers alone timed by a throwaway probe, best of
//! three runs here) the k-nearest search took 0.50 s at 8 photons a leaf with scalar
//! distances, 0.41 s at 64, and 0.34 s at 64 with the vectorised scan; 32 and 128 were slower.
//!
//! **Search.** Exact k nearest: descend to the side of the query first, offer every visited
//! photon to a bounded max-heap of the k best, and visit the far side only when the split
//! plane is nearer than the current k-th distance (or fewer than k were found).

use std::collections::BinaryHeap;

use glam::Vec3;

/// Photons per leaf range (see the module documentation).
pub const LEAF: usize = 64;

/// Largest quantised coordinate.
const QMAX: f32 = 65_535.0;

/// A candidate of the k-nearest search: squared distance in grid units and array slot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Candidate {
    /// Squared distance in grid units².
    pub dist_sq: f32,
    /// The photon's slot in tree order.
    pub slot: u32,
}

/// A candidate as one ordered key: the bits of a non-negative f32 order as the value does,
/// so (distance bits, slot) compares as (distance, slot) in one integer comparison.
#[inline]
fn key(dist_sq: f32, slot: u32) -> u64 {
    (u64::from(dist_sq.to_bits()) << 32) | u64::from(slot)
}

#[inline]
fn unkey(k: u64) -> Candidate {
    Candidate {
        dist_sq: f32::from_bits((k >> 32) as u32),
        slot: k as u32,
    }
}

/// Scratch and result of a k-nearest search, reused across searches (one per thread).
///
/// A search first collects every photon within a radius (the last search's k-th distance,
/// a little enlarged: neighbouring queries of a render have similar densities) and selects
/// the k nearest of them; it widens the radius when fewer than k fall inside and narrows it
/// when far more do. The result is exact whatever the radius; only the work depends on it.
/// Without a usable radius it runs the classic search with a bounded max-heap.
#[derive(Clone, Debug, Default)]
pub struct KnnHeap {
    keys: Vec<u64>,
    /// The radius search's candidates (kept between searches, never cleared).
    buf: Vec<u64>,
    heap: BinaryHeap<u64>,
    /// The squared radius to try first (grid units²), 0 when none.
    hint: f32,
    /// The largest squared distance found (grid units²).
    kth: f32,
}

impl KnnHeap {
    /// Forgets the last search's radius. The k nearest do not depend on it, but the order in
    /// which [`KnnHeap::found`] lists them does, and so the last bits of a sum over them: a
    /// renderer that starts each unit of work (an image row) with this gets the same image on
    /// any number of threads.
    pub fn forget_radius(&mut self) {
        self.hint = 0.0;
    }

    /// The candidates found, in no particular order.
    pub fn found(&self) -> impl Iterator<Item = Candidate> + '_ {
        self.keys.iter().map(|&k| unkey(k))
    }

    /// The largest squared distance among the candidates found (grid units²; 0 when none).
    #[must_use]
    pub fn kth_dist_sq(&self) -> f32 {
        self.kth
    }

    /// Number of candidates found.
    #[must_use]
    pub fn len(&self) -> usize {
        self.keys.len()
    }

    /// True when nothing was found.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.keys.is_empty()
    }
}

/// The tree (see the module documentation).
#[derive(Clone, Debug, Default)]
pub struct KdTree {
    lo: Vec3,
    step: f32,
    /// The quantised coordinates, one array per axis (the leaves' scans vectorise over them).
    coords: [Vec<u16>; 3],
    axis: Vec<u8>,
}

impl KdTree {
    /// Builds the tree over `points`; returns it with the permutation `order` (tree slot `s`
    /// holds point `order[s]`). Deterministic.
    ///
    /// # Panics
    /// If there are more than 2³² − 1 points, or a point is not finite.
    #[must_use]
    pub fn build(points: &[Vec3]) -> (KdTree, Vec<u32>) {
        assert!(
            u32::try_from(points.len()).is_ok(),
            "at most 2^32 − 1 points"
        );
        assert!(points.iter().all(|p| p.is_finite()), "finite points");
        let (lo, hi) = points.iter().fold(
            (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let lo = if points.is_empty() { Vec3::ZERO } else { lo };
        let extent = if points.is_empty() {
            0.0
        } else {
            (hi - lo).max_element()
        };
        let step = if extent > 0.0 { extent / QMAX } else { 1.0 };
        let mut items: Vec<([u16; 3], u32)> = points
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let q = ((*p - lo) / step)
                    .round()
                    .clamp(Vec3::ZERO, Vec3::splat(QMAX));
                ([q.x as u16, q.y as u16, q.z as u16], i as u32)
            })
            .collect();
        let mut axis = vec![0u8; node_bound(points.len())];
        split(&mut items, 1, &mut axis);
        let coords = [0, 1, 2].map(|a| items.iter().map(|(p, _)| p[a]).collect());
        let order = items.into_iter().map(|(_, i)| i).collect();
        (
            KdTree {
                lo,
                step,
                coords,
                axis,
            },
            order,
        )
    }

    /// Number of photons.
    #[must_use]
    pub fn len(&self) -> usize {
        self.coords[0].len()
    }

    /// True for an empty tree.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.coords[0].is_empty()
    }

    /// Metres per grid unit.
    #[must_use]
    pub fn step(&self) -> f32 {
        self.step
    }

    /// The position of slot `s` as stored (dequantised, metres).
    ///
    /// # Panics
    /// If `s` is out of range.
    #[must_use]
    pub fn position(&self, s: usize) -> Vec3 {
        let [x, y, z] = self.coords.each_ref().map(|c| f32::from(c[s]));
        self.lo + Vec3::new(x, y, z) * self.step
    }

    /// Bytes of the positions and the split axes.
    #[must_use]
    pub fn bytes(&self) -> usize {
        self.len() * 6 + self.axis.len()
    }

    /// The `k` photons nearest `p` into `knn` (squared distances in grid units; multiply by
    /// [`KdTree::step`]² for m²). Fewer when the tree has fewer photons. Exact: ties at the
    /// k-th distance go to the lower slot.
    pub fn nearest(&self, p: Vec3, k: usize, knn: &mut KnnHeap) {
        knn.keys.clear();
        knn.kth = 0.0;
        if k == 0 || self.coords[0].is_empty() {
            return;
        }
        let q = ((p - self.lo) / self.step).to_array();
        let k = k.min(self.len());
        // Every point lies within the grid's diagonal of any query inside it.
        let mut r2 = knn.hint;
        for _ in 0..8 {
            if !(r2 > 0.0 && r2.is_finite()) {
                break;
            }
            // Room for the cap and one leaf beyond it: `within` writes a candidate before
            // deciding whether it counts, and stops once more than the cap count.
            let cap = 16 * k;
            if knn.buf.len() < cap + LEAF + 1 {
                knn.buf.resize(cap + LEAF + 1, 0);
            }
            let mut n = 0;
            let complete = self.within(1, 0, self.len(), q, r2, cap, &mut knn.buf, &mut n);
            if !complete {
                // Far more than needed: narrow.
                r2 *= 0.25;
            } else if n < k {
                // Too few: widen, by the shortfall on a surface (count ∝ r²).
                r2 *= if n == 0 {
                    16.0
                } else {
                    (1.5 * k as f32 / n as f32).clamp(1.5, 16.0)
                };
            } else {
                let found = &mut knn.buf[..n];
                found.select_nth_unstable(k - 1);
                knn.keys.clear();
                knn.keys.extend_from_slice(&found[..k]);
                knn.kth = knn.keys.iter().max().map_or(0.0, |&m| unkey(m).dist_sq);
                knn.hint = knn.kth * 1.2;
                return;
            }
        }
        // No usable radius: the bounded max-heap search.
        knn.heap.clear();
        self.search(1, 0, self.len(), q, k, &mut knn.heap);
        knn.keys.clear();
        knn.keys.extend(knn.heap.drain());
        knn.kth = knn.keys.iter().max().map_or(0.0, |&m| unkey(m).dist_sq);
        knn.hint = knn.kth * 1.2;
    }

    #[inline]
    fn dist_sq(&self, s: usize, q: [f32; 3]) -> f32 {
        let [x, y, z] = self.coords.each_ref().map(|c| f32::from(c[s]));
        let (dx, dy, dz) = (q[0] - x, q[1] - y, q[2] - z);
        dx * dx + dy * dy + dz * dz
    }

    /// Collects into `out[*n..]` the keys of every photon within squared distance `r2` of `q`
    /// in the subtree of `node` over `lo..hi`, advancing `*n`; false (and stops) when more
    /// than `cap` are found. `out` holds at least `cap + LEAF + 1` keys. Every photon visited
    /// is written at `out[*n]` and counted only when it is inside, without a branch: whether
    /// a photon near the radius is inside is a coin toss the branch predictor loses.
    #[allow(clippy::too_many_arguments)]
    fn within(
        &self,
        node: usize,
        lo: usize,
        hi: usize,
        q: [f32; 3],
        r2: f32,
        cap: usize,
        out: &mut [u64],
        n: &mut usize,
    ) -> bool {
        let len = hi - lo;
        if len <= LEAF {
            // The distances first, in a loop the compiler vectorises, then the keys.
            let mut d = [0.0f32; LEAF];
            let [xs, ys, zs] = self.coords.each_ref().map(|c| &c[lo..hi]);
            for (((d, x), y), z) in d.iter_mut().zip(xs).zip(ys).zip(zs) {
                let (dx, dy, dz) = (
                    q[0] - f32::from(*x),
                    q[1] - f32::from(*y),
                    q[2] - f32::from(*z),
                );
                *d = dx * dx + dy * dy + dz * dz;
            }
            let mut m = *n;
            for (i, &d) in d[..len].iter().enumerate() {
                out[m] = key(d, (lo + i) as u32);
                m += usize::from(d <= r2);
            }
            *n = m;
            return m <= cap;
        }
        let mid = lo + len / 2;
        let a = self.axis[node] as usize;
        let d = q[a] - f32::from(self.coords[a][mid]);
        let dm = self.dist_sq(mid, q);
        out[*n] = key(dm, mid as u32);
        *n += usize::from(dm <= r2);
        if *n > cap {
            return false;
        }
        // The left range lies at or below the split, the right at or above.
        if (d <= 0.0 || d * d <= r2) && !self.within(2 * node, lo, mid, q, r2, cap, out, n) {
            return false;
        }
        if (d >= 0.0 || d * d <= r2) && !self.within(2 * node + 1, mid + 1, hi, q, r2, cap, out, n)
        {
            return false;
        }
        *n <= cap
    }

    /// The classic k-nearest descent with a bounded max-heap of keys.
    fn search(
        &self,
        node: usize,
        lo: usize,
        hi: usize,
        q: [f32; 3],
        k: usize,
        heap: &mut BinaryHeap<u64>,
    ) {
        let offer = |heap: &mut BinaryHeap<u64>, c: u64| {
            if heap.len() < k {
                heap.push(c);
            } else if let Some(mut top) = heap.peek_mut()
                && c < *top
            {
                *top = c;
            }
        };
        let len = hi - lo;
        if len <= LEAF {
            for s in lo..hi {
                offer(heap, key(self.dist_sq(s, q), s as u32));
            }
            return;
        }
        let mid = lo + len / 2;
        let a = self.axis[node] as usize;
        let d = q[a] - f32::from(self.coords[a][mid]);
        offer(heap, key(self.dist_sq(mid, q), mid as u32));
        let (near, far) = if d < 0.0 {
            ((2 * node, lo, mid), (2 * node + 1, mid + 1, hi))
        } else {
            ((2 * node + 1, mid + 1, hi), (2 * node, lo, mid))
        };
        self.search(near.0, near.1, near.2, q, k, heap);
        let bound = if heap.len() < k {
            f32::INFINITY
        } else {
            heap.peek().map_or(f32::INFINITY, |&t| unkey(t).dist_sq)
        };
        if d * d < bound {
            self.search(far.0, far.1, far.2, q, k, heap);
        }
    }
}

/// Heap numbers needed by a tree over `n` points (root 1): one past the largest node number.
fn node_bound(n: usize) -> usize {
    let mut depth = 0;
    let mut len = n;
    while len > LEAF {
        len /= 2;
        depth += 1;
    }
    1 << (depth + 1)
}

/// Arranges `items` as the subtree of heap node `node`, recording split axes.
fn split(items: &mut [([u16; 3], u32)], node: usize, axis: &mut [u8]) {
    if items.len() <= LEAF {
        return;
    }
    let (mut lo, mut hi) = ([u16::MAX; 3], [0u16; 3]);
    for (p, _) in items.iter() {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let a = (0..3).max_by_key(|&a| (hi[a] - lo[a], 2 - a)).unwrap_or(0);
    axis[node] = a as u8;
    let mid = items.len() / 2;
    items.select_nth_unstable_by_key(mid, |(p, i)| (p[a], *i));
    let (left, rest) = items.split_at_mut(mid);
    split(left, 2 * node, axis);
    split(&mut rest[1..], 2 * node + 1, axis);
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The k nearest against a full scan of the quantised positions, on clustered and planar
    /// point sets (ties compared by distance).
    #[test]
    fn nearest_equals_a_full_scan() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        for set in 0..3 {
            let points: Vec<Vec3> = (0..5000)
                .map(|i| {
                    let (u, v, w): (f32, f32, f32) = (rng.random(), rng.random(), rng.random());
                    match set {
                        0 => Vec3::new(u, v, w) * 2.0,
                        // Two planes, as photons on walls.
                        1 if i % 2 == 0 => Vec3::new(u, 0.0, v),
                        1 => Vec3::new(0.0, u, v),
                        // Duplicated points.
                        _ => Vec3::new((u * 4.0).floor(), v, 0.5),
                    }
                })
                .collect();
            let (tree, order) = KdTree::build(&points);
            let mut seen = order.clone();
            seen.sort_unstable();
            assert!(seen.iter().enumerate().all(|(i, &o)| o as usize == i));
            let mut heap = KnnHeap::default();
            for t in 0..300 {
                let q = Vec3::new(rng.random(), rng.random(), rng.random()) * 2.0 - 0.2;
                // Counts in an order that makes the radius of the last search too small, too
                // large and absent (a fresh scratch every seventh query).
                let k = [1, 5, 64, 500, 6000, 40, 2][t % 7];
                if t % 7 == 6 {
                    heap = KnnHeap::default();
                }
                tree.nearest(q, k, &mut heap);
                let mut got: Vec<f32> = heap.found().map(|c| c.dist_sq).collect();
                got.sort_by(f32::total_cmp);
                assert_eq!(got.last().copied().unwrap_or(0.0), heap.kth_dist_sq());
                // The same photons as the heap search from scratch, ties included.
                let mut fresh = KnnHeap::default();
                tree.nearest(q, k, &mut fresh);
                let (mut a, mut b): (Vec<u32>, Vec<u32>) = (
                    heap.found().map(|c| c.slot).collect(),
                    fresh.found().map(|c| c.slot).collect(),
                );
                a.sort_unstable();
                b.sort_unstable();
                assert_eq!(a, b, "set {set} query {t} k {k}");
                let qg = ((q - tree.lo) / tree.step).to_array();
                let mut all: Vec<f32> = (0..tree.len()).map(|s| tree.dist_sq(s, qg)).collect();
                all.sort_by(f32::total_cmp);
                all.truncate(k);
                assert_eq!(got, all, "set {set} query {t} k {k}");
                // The distance in grid units is the distance of the dequantised positions.
                for c in heap.found().take(5) {
                    let d = tree.position(c.slot as usize).distance_squared(q);
                    let g = c.dist_sq * tree.step * tree.step;
                    assert!((d - g).abs() <= 1e-4 * d.max(1e-6), "{d} vs {g}");
                }
            }
        }
    }

    #[test]
    fn quantisation_error_is_half_a_step() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        let points: Vec<Vec3> = (0..1000)
            .map(|_| Vec3::new(rng.random(), rng.random(), rng.random()) * 5.5 - 1.0)
            .collect();
        let (tree, order) = KdTree::build(&points);
        for (s, &o) in order.iter().enumerate() {
            let e = (tree.position(s) - points[o as usize]).abs().max_element();
            assert!(
                e <= 0.5 * tree.step * 1.001 + 1e-6,
                "{e} vs step {}",
                tree.step
            );
        }
        assert!((tree.step - 5.5 / 65_535.0).abs() < 1e-3 * tree.step);
        // Empty and single-point trees.
        let (empty, _) = KdTree::build(&[]);
        let mut heap = KnnHeap::default();
        empty.nearest(Vec3::ZERO, 3, &mut heap);
        assert!(heap.is_empty());
        let (one, _) = KdTree::build(&[Vec3::ONE]);
        one.nearest(Vec3::ZERO, 3, &mut heap);
        assert_eq!(heap.len(), 1);
        assert_eq!(one.position(0), Vec3::ONE);
    }
}
