//! The orthonormal spherical Haar transform on the octahedral subdivision (DESIGN §3.2),
//! generic over its coefficient space.
//!
//! **Construction.** A function is piecewise constant over the triangles of the finest level
//! L, each value the average over its triangle. At each parent with children of solid angles
//! a₀..a₃ (sum A), the four children's values live in ℝ⁴ with the inner product
//! ⟨f, g⟩ = Σ aᵢ fᵢ gᵢ. Working with `yᵢ = √aᵢ · fᵢ` makes it Euclidean; the normalised
//! constant is then `u = (√a₀, …, √a₃)/√A`, and the Householder reflection
//! `H = I − 2vvᵀ/vᵀv`, `v = u − e₀`, is a symmetric orthogonal matrix whose first row is `u`.
//! `H·y` gives the parent's scaling coefficient (`√A` times its average) and three wavelet
//! coefficients. The whole transform is orthonormal for the solid-angle-weighted inner
//! product: the norm of a coefficient is exactly the L2 error of dropping it, and synthesis
//! (`H` again, since `H = Hᵀ = H⁻¹`) inverts analysis exactly.
//!
//! **Layout.** For a domain of B base triangles at level L there are B·4^L coefficients:
//! indices `0..B` are the level-0 scaling coefficients; parent `p` of level `l` (0 ≤ l < L,
//! `p` its index at that level) owns indices `B + 3·(B(4^l − 1)/3 + p) + j`, j = 0, 1, 2.

use std::sync::Arc;

use glam::DVec3;
use rayon::prelude::*;

use super::octa::{Domain, SphericalTriangle, TriId, base_triangle, octant};
use super::space::CoeffSpace;

/// Geometry of one subdivision level set: solid angles and the per-parent scaling vectors.
#[derive(Debug)]
pub struct SphereMesh {
    /// The directional domain.
    pub domain: Domain,
    /// The finest level L.
    pub level: usize,
    /// Solid angle of every triangle, per level 0..=L.
    pub areas: Vec<Vec<f64>>,
    /// Projected solid angle ∫|cos θ| dω of every finest-level triangle.
    pub projected: Vec<f64>,
    /// The normalised constant u of every parent, per level 0..L.
    u: Vec<Vec<[f64; 4]>>,
    /// The reflection matrix of every parent, per level 0..L: `hcols[l][p][c][j] = H[j][c]`
    /// (column c, the weights of child c in the parent's scaling coefficient j = 0 and its
    /// wavelets j = 1..3), precomputed for [`SphereMesh::path_weights`].
    hcols: Vec<Vec<[[f64; 4]; 4]>>,
    /// `1/√a` of every finest-level triangle (a its solid angle): the weight of a leaf value
    /// in its scaling coefficient.
    leaf_inv_sqrt_area: Vec<f64>,
    /// The three inner-edge plane normals of every parent, per level 0..L (the tests of
    /// [`super::octa::child_containing`], precomputed for O(L) lookups with 3 dot products a
    /// level).
    planes: Vec<Vec<[DVec3; 3]>>,
}

/// A coefficient position and its weight in the reconstruction at one direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathWeight {
    /// Coefficient index in the transform layout.
    pub index: u32,
    /// Its weight in the value at the direction.
    pub weight: f64,
}

/// Every triangle of `domain` at `level`, in id order (O(B·4^L)).
#[must_use]
pub fn triangles(domain: Domain, level: usize) -> Vec<SphericalTriangle> {
    let mut tris: Vec<SphericalTriangle> =
        (0..domain.base_count() as u32).map(base_triangle).collect();
    for _ in 0..level {
        tris = tris.par_iter().flat_map_iter(|t| t.children()).collect();
    }
    tris
}

/// [`triangles`] of `level`, built once per process and shared: for the loops that need one
/// level's triangles again and again (a sampling tree's leaves, a lobe's outer-leaf centre).
#[must_use]
pub fn shared_triangles(domain: Domain, level: usize) -> Arc<Vec<SphericalTriangle>> {
    static CACHE: crate::memo::Cache<(Domain, usize), Vec<SphericalTriangle>> =
        crate::memo::Cache::new();
    CACHE.get_or_build((domain, level), || triangles(domain, level))
}

/// The reflection `H = I − k·v·vᵀ` of a parent: `v = u − e₀`, `k = 1/(1 − u₀)`.
#[inline]
fn householder(u: &[f64; 4]) -> ([f64; 4], f64) {
    ([u[0] - 1.0, u[1], u[2], u[3]], 1.0 / (1.0 - u[0]))
}

/// `H[j][c]` of the Householder construction for the parent's `u`.
#[inline]
fn h(u: &[f64; 4], j: usize, c: usize) -> f64 {
    let vj = if j == 0 { u[0] - 1.0 } else { u[j] };
    let vc = if c == 0 { u[0] - 1.0 } else { u[c] };
    let delta = if j == c { 1.0 } else { 0.0 };
    delta - vj * vc / (1.0 - u[0])
}

impl SphereMesh {
    /// Builds the geometry for `domain` down to `level` (memory and time O(B·4^L)).
    ///
    /// # Panics
    /// If `level > 12` (more than 134 million triangles).
    #[must_use]
    pub fn new(domain: Domain, level: usize) -> SphereMesh {
        assert!(
            level <= 12,
            "subdivision level {level} is too deep for a mesh"
        );
        let mut tris: Vec<SphericalTriangle> =
            (0..domain.base_count() as u32).map(base_triangle).collect();
        let mut areas = vec![
            tris.par_iter()
                .map(|t| t.solid_angle())
                .collect::<Vec<f64>>(),
        ];
        let mut u = Vec::with_capacity(level);
        let mut planes = Vec::with_capacity(level);
        for _ in 0..level {
            planes.push(
                tris.par_iter()
                    .map(|t| {
                        let [m01, m12, m20] = t.midpoints();
                        [m01.cross(m20), m12.cross(m01), m20.cross(m12)]
                    })
                    .collect::<Vec<_>>(),
            );
            let next: Vec<SphericalTriangle> =
                tris.par_iter().flat_map_iter(|t| t.children()).collect();
            let a: Vec<f64> = next.par_iter().map(|t| t.solid_angle()).collect();
            let us: Vec<[f64; 4]> = a
                .chunks_exact(4)
                .map(|c| {
                    let total: f64 = c.iter().sum();
                    [0, 1, 2, 3].map(|i| (c[i] / total).sqrt())
                })
                .collect();
            u.push(us);
            areas.push(a);
            tris = next;
        }
        let projected = tris.par_iter().map(|t| t.projected_solid_angle()).collect();
        let hcols = u
            .iter()
            .map(|us| {
                us.iter()
                    .map(|u| [0, 1, 2, 3].map(|c| [0, 1, 2, 3].map(|j| h(u, j, c))))
                    .collect()
            })
            .collect();
        let leaf_inv_sqrt_area = areas[level].iter().map(|a| 1.0 / a.sqrt()).collect();
        SphereMesh {
            domain,
            level,
            areas,
            projected,
            u,
            hcols,
            leaf_inv_sqrt_area,
            planes,
        }
    }

    /// A shared mesh (cached per domain and level).
    #[must_use]
    pub fn shared(domain: Domain, level: usize) -> Arc<SphereMesh> {
        static CACHE: crate::memo::Cache<(Domain, usize), SphereMesh> = crate::memo::Cache::new();
        CACHE.get_or_build((domain, level), || SphereMesh::new(domain, level))
    }

    /// Number of finest-level triangles (= number of coefficients).
    #[must_use]
    pub fn len(&self) -> usize {
        self.domain.count(self.level)
    }

    /// Always false.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Solid angles of the finest-level triangles.
    #[must_use]
    pub fn leaf_areas(&self) -> &[f64] {
        &self.areas[self.level]
    }

    /// Number of parents (triangles that have children) on the levels before `level`.
    #[must_use]
    pub fn parents_before(&self, level: usize) -> usize {
        self.domain.base_count() * ((1usize << (2 * level)) - 1) / 3
    }

    /// Index of wavelet `j` (0..3) of parent `p` at level `l`.
    #[must_use]
    pub fn wavelet_index(&self, l: usize, p: usize, j: usize) -> usize {
        self.domain.base_count() + 3 * (self.parents_before(l) + p) + j
    }

    /// The level of a coefficient: 0 for the level-0 scaling coefficients, `l + 1` for the
    /// wavelets of parents at level `l` (finer detail, larger number).
    #[must_use]
    pub fn coefficient_level(&self, index: usize) -> usize {
        let b = self.domain.base_count();
        if index < b {
            return 0;
        }
        let parent = (index - b) / 3;
        (0..self.level)
            .find(|&l| parent < self.parents_before(l + 1))
            .map_or(self.level, |l| l + 1)
    }

    /// Analysis: `leaves` are the per-triangle averages at the finest level (in triangle-id
    /// order); returns the coefficients in the layout of the module doc.
    ///
    /// # Panics
    /// If `leaves.len() != self.len()`.
    #[must_use]
    pub fn analyze<C: CoeffSpace>(&self, leaves: &[C]) -> Vec<C> {
        self.analyze_owned(leaves.to_vec())
    }

    /// As [`SphereMesh::analyze`], consuming the leaves and working in place (no copies of the
    /// coefficient functions).
    ///
    /// # Panics
    /// If `leaves.len() != self.len()`.
    #[must_use]
    pub fn analyze_owned<C: CoeffSpace>(&self, mut cur: Vec<C>) -> Vec<C> {
        assert_eq!(cur.len(), self.len(), "leaf count");
        // y = √a · f at the finest level.
        cur.par_iter_mut()
            .zip(self.leaf_areas())
            .for_each(|(y, &a)| y.scale(a.sqrt()));
        let mut out: Vec<C> = (0..self.len()).map(|_| C::placeholder()).collect();
        for l in (0..self.level).rev() {
            let us = &self.u[l];
            cur.par_chunks_exact_mut(4)
                .zip(us.par_iter())
                .for_each(|(kids, u)| {
                    let (v, k) = householder(u);
                    C::reflect4(kids, v, k);
                });
            // Child slot 0 now holds the parent's scaling coefficient, slots 1..3 its wavelets.
            let mut next = Vec::with_capacity(cur.len() / 4);
            for (p, chunk) in cur.chunks_exact_mut(4).enumerate() {
                for j in 0..3 {
                    out[self.wavelet_index(l, p, j)] =
                        std::mem::replace(&mut chunk[j + 1], C::placeholder());
                }
                next.push(std::mem::replace(&mut chunk[0], C::placeholder()));
            }
            cur = next;
        }
        for (i, s) in cur.into_iter().enumerate() {
            out[i] = s;
        }
        out
    }

    /// The analysis as linear functionals: for every coefficient j (in the layout of the
    /// module doc) the (leaf, weight) pairs with `c_j = Σ weight · leaf value`, the leaves of
    /// its support only (a scaling coefficient's base triangle, a wavelet's parent). The
    /// columns of [`SphereMesh::analyze`] applied to unit leaves; `(3L + 1) · len` pairs in
    /// all. Lets one coefficient of a large quantity be computed without the others.
    #[must_use]
    pub fn analysis_weights(&self) -> Vec<Vec<(u32, f64)>> {
        let n = self.len();
        let columns: Vec<Vec<f64>> = (0..n)
            .into_par_iter()
            .map(|i| {
                let mut unit = vec![0.0; n];
                unit[i] = 1.0;
                self.analyze_owned(unit)
            })
            .collect();
        let mut out: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        for (i, col) in columns.iter().enumerate() {
            for (j, &w) in col.iter().enumerate() {
                if w != 0.0 {
                    out[j].push((i as u32, w));
                }
            }
        }
        out
    }

    /// Synthesis: the per-triangle averages at the finest level from coefficients.
    ///
    /// # Panics
    /// If `coeffs.len() != self.len()`.
    #[must_use]
    pub fn synthesize<C: CoeffSpace>(&self, coeffs: &[C]) -> Vec<C> {
        assert_eq!(coeffs.len(), self.len(), "coefficient count");
        let b = self.domain.base_count();
        let mut cur: Vec<C> = coeffs[..b].to_vec();
        for l in 0..self.level {
            let us = &self.u[l];
            let mut next: Vec<C> = Vec::with_capacity(cur.len() * 4);
            for (p, s) in cur.into_iter().enumerate() {
                next.push(s);
                for j in 0..3 {
                    next.push(coeffs[self.wavelet_index(l, p, j)].clone());
                }
            }
            next.par_chunks_exact_mut(4)
                .zip(us.par_iter())
                .for_each(|(kids, u)| {
                    let (v, k) = householder(u);
                    C::reflect4(kids, v, k);
                });
            cur = next;
        }
        cur.par_iter_mut()
            .zip(self.leaf_areas())
            .for_each(|(y, &a)| y.scale(1.0 / a.sqrt()));
        cur
    }

    /// Synthesis of `width` values per coefficient stored flat (`coeffs[i·width..]` is
    /// coefficient i, in the layout of the module doc): the same sums as
    /// [`SphereMesh::synthesize`] on `Vec<f64>` coefficients, without an allocation per
    /// coefficient. `out` receives the finest-level values (`out[t·width..]` for triangle t);
    /// `tmp` is scratch of the same length.
    ///
    /// # Panics
    /// If a slice is not `len() · width` long.
    pub fn synthesize_rows(&self, coeffs: &[f64], width: usize, out: &mut [f64], tmp: &mut [f64]) {
        let n = self.len() * width;
        assert!(
            coeffs.len() == n && out.len() == n && tmp.len() == n,
            "flat lengths"
        );
        let b = self.domain.base_count();
        // After `level` swaps the values must lie in `out`.
        let (mut cur, mut next): (&mut [f64], &mut [f64]) = if self.level.is_multiple_of(2) {
            (out, tmp)
        } else {
            (tmp, out)
        };
        cur[..b * width].copy_from_slice(&coeffs[..b * width]);
        for l in 0..self.level {
            for (p, u) in self.u[l].iter().enumerate() {
                let base = 4 * p * width;
                next[base..base + width].copy_from_slice(&cur[p * width..(p + 1) * width]);
                for j in 0..3 {
                    let c = self.wavelet_index(l, p, j) * width;
                    let dst = base + (j + 1) * width;
                    next[dst..dst + width].copy_from_slice(&coeffs[c..c + width]);
                }
                let (v, k) = householder(u);
                let rows = &mut next[base..base + 4 * width];
                let (r0, rest) = rows.split_at_mut(width);
                let (r1, rest) = rest.split_at_mut(width);
                let (r2, r3) = rest.split_at_mut(width);
                for i in 0..width {
                    let t = v[0] * r0[i] + v[1] * r1[i] + v[2] * r2[i] + v[3] * r3[i];
                    r0[i] -= k * v[0] * t;
                    r1[i] -= k * v[1] * t;
                    r2[i] -= k * v[2] * t;
                    r3[i] -= k * v[3] * t;
                }
            }
            std::mem::swap(&mut cur, &mut next);
        }
        for (row, s) in cur.chunks_exact_mut(width).zip(&self.leaf_inv_sqrt_area) {
            row.iter_mut().for_each(|x| *x *= s);
        }
    }

    /// The triangle containing `d` at `level` ≤ the mesh level, by the precomputed edge planes
    /// (3 dot products a level; the same decisions as [`super::octa::locate`]).
    #[must_use]
    pub fn locate_at(&self, d: DVec3, level: usize) -> Option<usize> {
        if !d.is_finite() || d == DVec3::ZERO || !self.domain.contains(d) || level > self.level {
            return None;
        }
        let mut index = octant(d) as usize;
        for l in 0..level {
            let c = self.child_of(l, index, d);
            index = index * 4 + c;
        }
        Some(index)
    }

    /// Which child of triangle `index` at level `l` contains `d`: the three inner-edge tests
    /// of [`super::octa::child_containing`] on the precomputed planes (ties to the middle).
    /// Branch-free: the three tests are evaluated and combined arithmetically (the child of
    /// a random direction is unpredictable, so branches on it mispredict often).
    #[inline]
    fn child_of(&self, l: usize, index: usize, d: DVec3) -> usize {
        let [n0, n1, n2] = &self.planes[l][index];
        let not0 = 1 - usize::from(n0.dot(d) > 0.0);
        let not1 = 1 - usize::from(n1.dot(d) > 0.0);
        let not2 = 1 - usize::from(n2.dot(d) > 0.0);
        // 0 if the first test passes, else 1 if the second, else 2 if the third, else 3.
        not0 * (1 + not1 * (1 + not2))
    }

    /// The finest-level triangle containing `d` (`None` outside the domain).
    #[must_use]
    pub fn locate(&self, d: DVec3) -> Option<TriId> {
        self.locate_at(d, self.level).map(|i| TriId {
            level: self.level as u8,
            index: i as u32,
        })
    }

    /// The coefficients (at most 3L + 1) whose weighted sum is the function's value at the
    /// finest-level triangle containing `d`, written into `out`; returns how many, or `None`
    /// outside the domain. O(L).
    pub fn path_weights(&self, d: DVec3, out: &mut [PathWeight]) -> Option<usize> {
        let (n, g, b) = self.weights_from(d, 0, out)?;
        out[n] = PathWeight {
            index: b as u32,
            weight: g,
        };
        Some(n + 1)
    }

    /// The first 3(L − `from`) weights of [`SphereMesh::path_weights`] (the wavelets of the
    /// parents at levels `from..L` on the path of `d`, finest first, three a level) and the
    /// level-`from` triangle containing `d`; `None` outside the domain. What an evaluation
    /// needs when the coarser levels' part is kept per level-`from` triangle (DESIGN §3.3).
    ///
    /// # Panics
    /// If `from` exceeds the mesh level, or `out` is shorter than 3(L − `from`).
    pub fn fine_path_weights(
        &self,
        d: DVec3,
        from: usize,
        out: &mut [PathWeight],
    ) -> Option<(usize, usize)> {
        self.weights_from(d, from, out).map(|(n, _, t)| (n, t))
    }

    /// The wavelet weights of levels `from..L` into `out` (finest first), the weight of the
    /// level-`from` scaling coefficient, and the level-`from` triangle.
    #[inline]
    fn weights_from(
        &self,
        d: DVec3,
        from: usize,
        out: &mut [PathWeight],
    ) -> Option<(usize, f64, usize)> {
        assert!(
            from <= self.level,
            "level {from} above the mesh's {}",
            self.level
        );
        if !d.is_finite() || d == DVec3::ZERO || !self.domain.contains(d) {
            return None;
        }
        // Descend once, recording the child digit and the parent index at every level.
        let mut index = octant(d) as usize;
        let mut digits = [0u8; 16];
        let mut parents = [0usize; 16];
        for l in 0..self.level {
            let c = self.child_of(l, index, d);
            parents[l] = index;
            digits[l] = c as u8;
            index = index * 4 + c;
        }
        // Ascend: g is the weight of the current scaling coefficient.
        let mut g = self.leaf_inv_sqrt_area[index];
        let mut n = 0;
        for l in (from..self.level).rev() {
            let col = &self.hcols[l][parents[l]][digits[l] as usize];
            let first = self.wavelet_index(l, parents[l], 0) as u32;
            for j in 0..3 {
                out[n] = PathWeight {
                    index: first + j as u32,
                    weight: g * col[j + 1],
                };
                n += 1;
            }
            g *= col[0];
        }
        let cell = if from < self.level {
            parents[from]
        } else {
            index
        };
        Some((n, g, cell))
    }

    /// The leaf triangles in id order (built on demand, O(B·4^L)).
    #[must_use]
    pub fn leaf_triangles(&self) -> Vec<SphericalTriangle> {
        triangles(self.domain, self.level)
    }
}

/// The coefficients of a spherical wavelet transform, themselves a coefficient space
/// (orthonormal transform: the inner product of coefficient vectors is that of the functions).
#[derive(Clone, Debug)]
pub struct SphereCoeffs<C> {
    /// One coefficient per position of the transform layout.
    pub coeffs: Vec<C>,
    /// Synthesis of the coefficients is needed for [`CoeffSpace::range`]; this is the mesh
    /// the coefficients belong to.
    pub mesh: std::sync::Arc<SphereMesh>,
}

impl<C: CoeffSpace> CoeffSpace for SphereCoeffs<C> {
    fn zero_like(&self) -> Self {
        SphereCoeffs {
            coeffs: self.coeffs.iter().map(C::zero_like).collect(),
            mesh: self.mesh.clone(),
        }
    }
    fn axpy(&mut self, a: f64, x: &Self) {
        for (s, v) in self.coeffs.iter_mut().zip(&x.coeffs) {
            s.axpy(a, v);
        }
    }
    fn scale(&mut self, a: f64) {
        for s in &mut self.coeffs {
            s.scale(a);
        }
    }
    fn dot(&self, o: &Self) -> f64 {
        self.coeffs
            .iter()
            .zip(&o.coeffs)
            .map(|(a, b)| a.dot(b))
            .sum()
    }
    fn range(&self) -> f64 {
        let (lo, hi) = self.extrema();
        hi - lo
    }
    fn reflect4(ys: &mut [Self], v: [f64; 4], k: f64) {
        let [a, b, c, d] = ys else {
            panic!("reflect4 takes four elements")
        };
        for i in 0..a.coeffs.len() {
            let mut four = [
                std::mem::replace(&mut a.coeffs[i], C::placeholder()),
                std::mem::replace(&mut b.coeffs[i], C::placeholder()),
                std::mem::replace(&mut c.coeffs[i], C::placeholder()),
                std::mem::replace(&mut d.coeffs[i], C::placeholder()),
            ];
            C::reflect4(&mut four, v, k);
            let [x0, x1, x2, x3] = four;
            a.coeffs[i] = x0;
            b.coeffs[i] = x1;
            c.coeffs[i] = x2;
            d.coeffs[i] = x3;
        }
    }
    fn placeholder() -> Self {
        // Called for every element moved during a transform: no lock, one shared empty mesh.
        static EMPTY: std::sync::OnceLock<std::sync::Arc<SphereMesh>> = std::sync::OnceLock::new();
        SphereCoeffs {
            coeffs: Vec::new(),
            mesh: EMPTY
                .get_or_init(|| std::sync::Arc::new(SphereMesh::new(Domain::Hemisphere, 0)))
                .clone(),
        }
    }
    fn extrema(&self) -> (f64, f64) {
        let leaves = self.mesh.synthesize(&self.coeffs);
        leaves
            .iter()
            .map(C::extrema)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (a, b)| {
                (lo.min(a), hi.max(b))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_values(n: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        (0..n).map(|_| rng.random_range(-1.0..1.0)).collect()
    }

    #[test]
    fn analysis_weights_give_the_coefficients_on_their_supports() {
        for domain in [Domain::Sphere, Domain::Hemisphere] {
            for level in 0..=3 {
                let mesh = SphereMesh::new(domain, level);
                let f = random_values(mesh.len(), 40 + level as u64);
                let c = mesh.analyze(&f);
                let w = mesh.analysis_weights();
                let pairs: usize = w.iter().map(Vec::len).sum();
                // At most the supports' leaves: a base triangle's for a scaling coefficient,
                // a parent's for each of its three wavelets.
                assert!(pairs <= (3 * level + 1) * mesh.len(), "{domain:?} L{level}");
                for (j, wj) in w.iter().enumerate() {
                    let got: f64 = wj.iter().map(|&(i, x)| x * f[i as usize]).sum();
                    assert!((got - c[j]).abs() < 1e-12, "{domain:?} L{level} c{j}");
                }
            }
        }
    }

    #[test]
    fn round_trip_and_parseval() {
        for domain in [Domain::Sphere, Domain::Hemisphere] {
            for level in 0..=5 {
                let mesh = SphereMesh::new(domain, level);
                let f = random_values(mesh.len(), level as u64);
                let c = mesh.analyze(&f);
                let back = mesh.synthesize(&c);
                let err = f
                    .iter()
                    .zip(&back)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(err < 1e-12, "{domain:?} L{level}: {err}");
                // Parseval with the solid-angle-weighted inner product.
                let ef: f64 = f
                    .iter()
                    .zip(mesh.leaf_areas())
                    .map(|(v, a)| v * v * a)
                    .sum();
                let ec: f64 = c.iter().map(|v| v * v).sum();
                assert!((ef - ec).abs() < 1e-12 * ef.max(1.0));
            }
        }
    }

    #[test]
    fn flat_row_synthesis_equals_the_generic_one_bitwise() {
        for (domain, level, width) in [
            (Domain::Sphere, 0, 3),
            (Domain::Hemisphere, 3, 5),
            (Domain::Sphere, 2, 1),
        ] {
            let mesh = SphereMesh::new(domain, level);
            let flat = random_values(mesh.len() * width, 40 + level as u64);
            let rows: Vec<Vec<f64>> = flat.chunks(width).map(<[f64]>::to_vec).collect();
            let want: Vec<f64> = mesh.synthesize(&rows).concat();
            let mut out = vec![f64::NAN; flat.len()];
            let mut tmp = vec![f64::NAN; flat.len()];
            mesh.synthesize_rows(&flat, width, &mut out, &mut tmp);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&out), bits(&want), "{domain:?} L{level}");
        }
    }

    #[test]
    fn dropping_one_coefficient_costs_its_magnitude() {
        let mesh = SphereMesh::new(Domain::Sphere, 3);
        let f = random_values(mesh.len(), 9);
        let c = mesh.analyze(&f);
        for i in (0..c.len()).step_by(7) {
            let mut d = c.clone();
            d[i] = 0.0;
            let g = mesh.synthesize(&d);
            let err: f64 = f
                .iter()
                .zip(&g)
                .zip(mesh.leaf_areas())
                .map(|((a, b), w)| (a - b).powi(2) * w)
                .sum::<f64>()
                .sqrt();
            assert!((err - c[i].abs()).abs() < 1e-12, "i={i}");
        }
    }

    #[test]
    fn constant_has_only_scaling_coefficients() {
        let mesh = SphereMesh::new(Domain::Hemisphere, 4);
        let c = mesh.analyze(&vec![2.5; mesh.len()]);
        for (i, v) in c.iter().enumerate() {
            if i < 4 {
                assert!((v - 2.5 * (std::f64::consts::FRAC_PI_2).sqrt()).abs() < 1e-12);
            } else {
                assert!(v.abs() < 1e-12, "{i}: {v}");
            }
        }
    }

    #[test]
    fn path_weights_reconstruct_point_values() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(4);
        for domain in [Domain::Sphere, Domain::Hemisphere] {
            let mesh = SphereMesh::new(domain, 4);
            let f = random_values(mesh.len(), 5);
            let c = mesh.analyze(&f);
            let mut w = [PathWeight {
                index: 0,
                weight: 0.0,
            }; 64];
            for _ in 0..2000 {
                let d = DVec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                let Some(n) = mesh.path_weights(d, &mut w) else {
                    assert!(!domain.contains(d));
                    continue;
                };
                assert_eq!(n, 3 * 4 + 1);
                let v: f64 = w[..n].iter().map(|p| p.weight * c[p.index as usize]).sum();
                // The reference descent of the octa module, independent of the mesh's planes.
                let leaf = crate::wavelet::octa::locate(domain, d, 4).unwrap().index as usize;
                assert_eq!(mesh.locate(d).unwrap().index as usize, leaf);
                assert!((v - f[leaf]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn generic_over_spectra_matches_per_wavelength() {
        // Transforming spectra equals transforming each wavelength separately (linearity of
        // the generic transform).
        let mesh = SphereMesh::new(Domain::Sphere, 2);
        let spectra: Vec<Vec<f64>> = (0..mesh.len())
            .map(|i| random_values(5, 100 + i as u64))
            .collect();
        let c = mesh.analyze(&spectra);
        for k in 0..5 {
            let mono: Vec<f64> = spectra.iter().map(|s| s[k]).collect();
            let cm = mesh.analyze(&mono);
            for (a, b) in c.iter().zip(&cm) {
                assert!((a[k] - b).abs() < 1e-13);
            }
        }
        assert_eq!(mesh.coefficient_level(0), 0);
        assert_eq!(mesh.coefficient_level(8), 1);
        assert_eq!(mesh.coefficient_level(8 + 3 * 8), 2);
        assert_eq!(mesh.coefficient_level(mesh.len() - 1), 2);
    }
}
