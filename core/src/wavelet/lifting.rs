//! Smooth spherical wavelets on the octahedral subdivision, by the lifting scheme (Schröder &
//! Sweldens 1995, "Spherical wavelets: efficiently representing functions on the sphere",
//! SIGGRAPH '95): the vertex-based **linear** and **butterfly** constructions beside the
//! triangle-based Haar basis of [`super::sphere`].
//!
//! **Vertex ids.** The data are values at the vertices of the level-J subdivision (the corners
//! of the level-J triangles of [`super::octa`], the same points). Ids run by the level at
//! which a vertex appears: 0..6 are the octahedron's corners (+x, −x, +y, −y, +z, −z), and
//! the vertices new at level j + 1, one per edge of level j, follow those of level j, in the
//! order their edges are met walking the level-j triangles in [`TriId`](super::octa::TriId)
//! order, each triangle's edges (v0 v1), (v1 v2), (v2 v0). A level-j triangle `(v0, v1, v2)`
//! of triangle id i has the children of [`super::octa`]: its corner vertices are the
//! triangle's, and its midpoints m01, m12, m20 are the new vertices of its edges. So a
//! vertex-based coefficient is paired with the triangle ids through
//! [`VertexMesh::triangle_vertices`], and vertex values become triangle averages through
//! [`VertexMesh::triangle_averages`].
//!
//! **Transform.** Coefficient k of the transform of level-J vertex values is the coarse
//! scaling coefficient of corner k for k < 6, and the wavelet coefficient of vertex k, new at
//! some level j + 1, otherwise. Analysis runs from the finest level up. At each level it first
//! *predicts* every new vertex from the coarser ones and keeps the difference,
//! `γ_m = v_m − Σ p_k v_k`, then *lifts* (updates) the two edge ends,
//! `λ_e += s_{e,m} γ_m` with `s_{e,m} = I_{j+1,m} / (2 I_{j,e})`, so every wavelet has a
//! vanishing integral. Here `I_{j,k}` is the integral of scaling function k of level j, from
//! the vertex areas (a third of the solid angle of each triangle around it) up through the
//! refinement relation. The predictions:
//!
//! - linear: `(v_e1 + v_e2) / 2`;
//! - butterfly (Dyn, Levin & Gregory 1990): `1/2 (e1 + e2) + 1/8 (f1 + f2) − 1/16 (w1 + … + w4)`,
//!   f the vertices opposite the edge in its two triangles, w the four wing vertices beyond.
//!
//! Synthesis undoes the steps in reverse order. Both schemes reproduce constants, so a
//! constant function has no wavelet coefficients.

use glam::DVec3;
use rayon::prelude::*;

use super::octa::solid_angle;

/// A vertex-based spherical wavelet construction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum VertexBasis {
    /// Linear interpolating prediction, lifted to zero-integral wavelets.
    Linear,
    /// Butterfly prediction, lifted to zero-integral wavelets.
    Butterfly,
}

impl VertexBasis {
    /// Both constructions.
    pub const ALL: [VertexBasis; 2] = [VertexBasis::Linear, VertexBasis::Butterfly];

    /// The name in reports.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            VertexBasis::Linear => "linear",
            VertexBasis::Butterfly => "butterfly",
        }
    }
}

/// The stencil of a vertex new at some level: its edge's ends, the two vertices opposite the
/// edge, and the four wing vertices (opposite the edges (e1 f1), (e2 f1), (e1 f2), (e2 f2)).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stencil {
    /// The edge's ends.
    pub e: [u32; 2],
    /// The vertices opposite the edge.
    pub f: [u32; 2],
    /// The wing vertices.
    pub w: [u32; 4],
}

/// The vertex hierarchy of the octahedral subdivision down to a level, with the lifting
/// weights of both constructions.
#[derive(Clone, Debug)]
pub struct VertexMesh {
    level: usize,
    /// Vertex positions (unit vectors), by id.
    positions: Vec<DVec3>,
    /// Vertices up to level j: `counts[j]`.
    counts: Vec<usize>,
    /// The stencil of vertex `counts[0] + i` (every vertex but the corners).
    stencils: Vec<Stencil>,
    /// The level-J triangles as vertex-id triples, in triangle-id order.
    triangles: Vec<[u32; 3]>,
    /// Solid angle of each level-J triangle.
    areas: Vec<f64>,
    /// Integral of each level-J vertex's hat (a third of the solid angle around it).
    vertex_areas: Vec<f64>,
    /// Update weights per construction: `update[b][i]` for the stencil i's two edge ends.
    update: [Vec<[f64; 2]>; 2],
    /// Per vertex, the vertices whose edge it ends, as (vertex, which end), by level.
    lifted_by: Vec<Vec<(u32, u8)>>,
}

/// Builds the level-0 corner ids of the octahedron: +x, −x, +y, −y, +z, −z.
fn corner_id(p: DVec3) -> u32 {
    let axis = if p.x.abs() > 0.5 {
        0
    } else if p.y.abs() > 0.5 {
        1
    } else {
        2
    };
    let c = [p.x, p.y, p.z][axis];
    2 * axis as u32 + u32::from(c < 0.0)
}

impl VertexMesh {
    /// The hierarchy down to `level` (≤ 9: 4·4^9 + 2 ≈ 1 M vertices).
    ///
    /// # Panics
    /// If `level > 9`.
    #[must_use]
    pub fn new(level: usize) -> VertexMesh {
        assert!(level <= 9, "vertex level {level} is too deep (at most 9)");
        let mut positions: Vec<DVec3> = vec![
            DVec3::X,
            -DVec3::X,
            DVec3::Y,
            -DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
        ];
        let mut tris: Vec<[u32; 3]> = (0..8)
            .map(|b| super::octa::base_triangle(b).v.map(corner_id))
            .collect();
        let mut counts = vec![6];
        let mut stencils = Vec::new();
        for _ in 0..level {
            // Edge → (its new vertex, the vertices opposite it), in first-met order.
            let mut edges: std::collections::HashMap<(u32, u32), (u32, Vec<u32>)> =
                std::collections::HashMap::with_capacity(tris.len() * 3 / 2);
            let mut order: Vec<(u32, u32)> = Vec::with_capacity(tris.len() * 3 / 2);
            let key = |a: u32, b: u32| (a.min(b), a.max(b));
            for t in &tris {
                for k in 0..3 {
                    let (a, b, opp) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                    let e = edges.entry(key(a, b)).or_insert_with(|| {
                        order.push(key(a, b));
                        (0, Vec::new())
                    });
                    e.1.push(opp);
                }
            }
            let first = positions.len() as u32;
            for (i, &(a, b)) in order.iter().enumerate() {
                let id = first + i as u32;
                edges.get_mut(&(a, b)).expect("edge").0 = id;
                positions.push((positions[a as usize] + positions[b as usize]).normalize());
            }
            let opposite = |a: u32, b: u32, not: u32| -> u32 {
                let o = &edges[&key(a, b)].1;
                if o[0] == not { o[1] } else { o[0] }
            };
            for &(a, b) in &order {
                let o = &edges[&(a, b)].1;
                let (f1, f2) = (o[0], o[1]);
                stencils.push(Stencil {
                    e: [a, b],
                    f: [f1, f2],
                    w: [
                        opposite(a, f1, b),
                        opposite(b, f1, a),
                        opposite(a, f2, b),
                        opposite(b, f2, a),
                    ],
                });
            }
            let mid = |a: u32, b: u32| edges[&key(a, b)].0;
            tris = tris
                .iter()
                .flat_map(|&[v0, v1, v2]| {
                    let (m01, m12, m20) = (mid(v0, v1), mid(v1, v2), mid(v2, v0));
                    [
                        [v0, m01, m20],
                        [m01, v1, m12],
                        [m20, m12, v2],
                        [m12, m20, m01],
                    ]
                })
                .collect();
            counts.push(positions.len());
        }
        let areas: Vec<f64> = tris
            .iter()
            .map(|t| {
                solid_angle(
                    positions[t[0] as usize],
                    positions[t[1] as usize],
                    positions[t[2] as usize],
                )
            })
            .collect();
        let mut vertex_areas = vec![0.0; positions.len()];
        for (t, a) in tris.iter().zip(&areas) {
            for &v in t {
                vertex_areas[v as usize] += a / 3.0;
            }
        }
        let mut lifted_by = vec![Vec::new(); positions.len()];
        for (i, st) in stencils.iter().enumerate() {
            for (end, &e) in st.e.iter().enumerate() {
                lifted_by[e as usize].push((counts[0] as u32 + i as u32, end as u8));
            }
        }
        let mut mesh = VertexMesh {
            level,
            positions,
            counts,
            stencils,
            triangles: tris,
            areas,
            vertex_areas,
            update: [Vec::new(), Vec::new()],
            lifted_by,
        };
        for b in VertexBasis::ALL {
            mesh.update[b as usize] = mesh.update_weights(b);
        }
        mesh
    }

    /// The level.
    #[must_use]
    pub fn level(&self) -> usize {
        self.level
    }

    /// Number of vertices (and of coefficients).
    #[must_use]
    pub fn len(&self) -> usize {
        self.positions.len()
    }

    /// Never empty: the octahedron has six corners.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Vertex positions, by id.
    #[must_use]
    pub fn positions(&self) -> &[DVec3] {
        &self.positions
    }

    /// The level at which vertex `id` appears (0 for the corners).
    #[must_use]
    pub fn vertex_level(&self, id: usize) -> usize {
        self.counts
            .iter()
            .position(|&c| id < c)
            .unwrap_or(self.level)
    }

    /// The stencil of vertex `id` (`None` for a corner).
    #[must_use]
    pub fn stencil(&self, id: usize) -> Option<&Stencil> {
        id.checked_sub(self.counts[0]).map(|i| &self.stencils[i])
    }

    /// The level-J triangles as vertex ids, in triangle-id order (the pairing of the vertex
    /// and triangle index spaces).
    #[must_use]
    pub fn triangle_vertices(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Solid angles of the level-J triangles.
    #[must_use]
    pub fn triangle_areas(&self) -> &[f64] {
        &self.areas
    }

    /// The integral of each level-J vertex's hat function (the quadrature weight of a value).
    #[must_use]
    pub fn vertex_areas(&self) -> &[f64] {
        &self.vertex_areas
    }

    /// The prediction of stencil `s` from the values `v`.
    #[inline]
    fn predict(b: VertexBasis, s: &Stencil, v: &[f64]) -> f64 {
        let at = |i: u32| v[i as usize];
        let edge = 0.5 * (at(s.e[0]) + at(s.e[1]));
        match b {
            VertexBasis::Linear => edge,
            VertexBasis::Butterfly => {
                edge + 0.125 * (at(s.f[0]) + at(s.f[1]))
                    - 0.0625 * (at(s.w[0]) + at(s.w[1]) + at(s.w[2]) + at(s.w[3]))
            }
        }
    }

    /// The weights `(vertex, p)` of the prediction of stencil `s`.
    fn predict_weights(b: VertexBasis, s: &Stencil) -> Vec<(u32, f64)> {
        let mut w = vec![(s.e[0], 0.5), (s.e[1], 0.5)];
        if b == VertexBasis::Butterfly {
            w.extend(s.f.iter().map(|&f| (f, 0.125)));
            w.extend(s.w.iter().map(|&x| (x, -0.0625)));
        }
        w
    }

    /// The update weights `s_{e,m} = I_{j+1,m} / (2 I_{j,e})` of every stencil.
    fn update_weights(&self, b: VertexBasis) -> Vec<[f64; 2]> {
        let mut integral = self.vertex_areas.clone();
        let mut out = vec![[0.0; 2]; self.stencils.len()];
        for j in (0..self.level).rev() {
            let (lo, hi) = (self.counts[j], self.counts[j + 1]);
            // I_j: the scaling function of a coarse vertex gains p times each new vertex's.
            let mut coarse: Vec<f64> = integral[..lo].to_vec();
            for m in lo..hi {
                let s = &self.stencils[m - self.counts[0]];
                for (k, p) in Self::predict_weights(b, s) {
                    coarse[k as usize] += p * integral[m];
                }
            }
            for m in lo..hi {
                let s = &self.stencils[m - self.counts[0]];
                out[m - self.counts[0]] = s.e.map(|e| integral[m] / (2.0 * coarse[e as usize]));
            }
            integral.truncate(lo);
            integral.copy_from_slice(&coarse);
        }
        out
    }

    /// The transform of level-J vertex values (one per vertex, by id) into coefficients in
    /// the same index space (module doc).
    ///
    /// # Panics
    /// If `values.len() != self.len()`.
    #[must_use]
    pub fn analyze(&self, b: VertexBasis, values: &[f64]) -> Vec<f64> {
        assert_eq!(values.len(), self.len(), "one value per vertex");
        let mut v = values.to_vec();
        let base = self.counts[0];
        let upd = &self.update[b as usize];
        for j in (0..self.level).rev() {
            let (lo, hi) = (self.counts[j], self.counts[j + 1]);
            for m in lo..hi {
                let p = Self::predict(b, &self.stencils[m - base], &v);
                v[m] -= p;
            }
            for m in lo..hi {
                let s = &self.stencils[m - base];
                let u = upd[m - base];
                v[s.e[0] as usize] += u[0] * v[m];
                v[s.e[1] as usize] += u[1] * v[m];
            }
        }
        v
    }

    /// The inverse of [`VertexMesh::analyze`]: vertex values from coefficients.
    ///
    /// # Panics
    /// If `coeffs.len() != self.len()`.
    #[must_use]
    pub fn synthesize(&self, b: VertexBasis, coeffs: &[f64]) -> Vec<f64> {
        assert_eq!(coeffs.len(), self.len(), "one coefficient per vertex");
        let mut v = coeffs.to_vec();
        let base = self.counts[0];
        let upd = &self.update[b as usize];
        for j in 0..self.level {
            let (lo, hi) = (self.counts[j], self.counts[j + 1]);
            for m in lo..hi {
                let s = &self.stencils[m - base];
                let u = upd[m - base];
                v[s.e[0] as usize] -= u[0] * v[m];
                v[s.e[1] as usize] -= u[1] * v[m];
            }
            for m in lo..hi {
                let p = Self::predict(b, &self.stencils[m - base], &v);
                v[m] += p;
            }
        }
        v
    }

    /// The L2 norm of every basis function (the vertex values a unit coefficient
    /// synthesises, weighted by [`VertexMesh::vertex_areas`]): what dropping a coefficient
    /// alone costs, for N-term selection. One synthesis per coefficient, in parallel
    /// (O(V²); about a second at level 6).
    #[must_use]
    pub fn atom_norms(&self, b: VertexBasis) -> Vec<f64> {
        let n = self.len();
        (0..n)
            .into_par_iter()
            .map_init(
                || vec![0.0; n],
                |unit, i| {
                    unit[i] = 1.0;
                    let a = self.synthesize(b, unit);
                    unit[i] = 0.0;
                    a.iter()
                        .zip(&self.vertex_areas)
                        .map(|(v, w)| w * v * v)
                        .sum::<f64>()
                        .sqrt()
                },
            )
            .collect()
    }

    /// The value at direction `d` of the function with coefficients `coeffs`: the three
    /// corner values of the level-J triangle containing `d`, each synthesised from only the
    /// coefficients it depends on (memoised per level: O(L) work, with a stencil-sized
    /// neighbourhood per level), interpolated linearly (planar barycentric coordinates), as
    /// [`VertexMesh::triangle_averages`] assumes.
    ///
    /// `scratch` ([`VertexMesh::scratch`]) holds the memo between calls, so nothing is
    /// allocated or cleared per evaluation.
    ///
    /// # Panics
    /// If `coeffs.len() != self.len()`, `d` is not a finite non-zero direction, or the
    /// scratch is another mesh's.
    #[must_use]
    pub fn eval_at(
        &self,
        b: VertexBasis,
        coeffs: &[f64],
        d: DVec3,
        scratch: &mut VertexScratch,
    ) -> f64 {
        assert_eq!(coeffs.len(), self.len(), "one coefficient per vertex");
        assert_eq!(
            scratch.stamp.len(),
            self.len() * (self.level + 1),
            "this mesh's scratch"
        );
        let id = super::octa::locate(super::octa::Domain::Sphere, d, self.level)
            .expect("a finite non-zero direction");
        let t = self.triangles[id.index as usize];
        let w = planar_barycentric(t.map(|v| self.positions[v as usize]), d);
        // A new generation: every memo entry of an earlier evaluation is stale.
        scratch.generation = scratch.generation.wrapping_add(1);
        if scratch.generation == 0 {
            scratch.stamp.fill(0);
            scratch.generation = 1;
        }
        t.iter()
            .zip(w)
            .map(|(&v, wv)| wv * self.value(b, coeffs, self.level, v, scratch))
            .sum()
    }

    /// The memo [`VertexMesh::eval_at`] needs: one slot per (level, vertex).
    #[must_use]
    pub fn scratch(&self) -> VertexScratch {
        let n = self.len() * (self.level + 1);
        VertexScratch {
            stamp: vec![0; n],
            value: vec![0.0; n],
            generation: 0,
        }
    }

    /// The value of vertex `k` after synthesising up to level `j` (its lifted level-j
    /// scaling coefficient while `j` is below the finest level).
    fn value(&self, b: VertexBasis, c: &[f64], j: usize, k: u32, memo: &mut VertexScratch) -> f64 {
        if j == 0 {
            return c[k as usize];
        }
        let slot = j * self.len() + k as usize;
        if memo.stamp[slot] == memo.generation {
            return memo.value[slot];
        }
        let (lo, hi) = (self.counts[j - 1], self.counts[j]);
        let base = self.counts[0];
        let v = if (k as usize) < lo {
            // Undo the updates of level j from the details of the vertices k ends.
            let mut v = self.value(b, c, j - 1, k, memo);
            for &(m, end) in &self.lifted_by[k as usize] {
                if (lo..hi).contains(&(m as usize)) {
                    v -= self.update[b as usize][m as usize - base][end as usize] * c[m as usize];
                }
            }
            v
        } else {
            let s = self.stencils[k as usize - base];
            let mut at = |i: u32| self.value(b, c, j, i, memo);
            let edge = 0.5 * (at(s.e[0]) + at(s.e[1]));
            let p = match b {
                VertexBasis::Linear => edge,
                VertexBasis::Butterfly => {
                    let f = at(s.f[0]) + at(s.f[1]);
                    let w = at(s.w[0]) + at(s.w[1]) + at(s.w[2]) + at(s.w[3]);
                    edge + 0.125 * f - 0.0625 * w
                }
            };
            c[k as usize] + p
        };
        memo.stamp[slot] = memo.generation;
        memo.value[slot] = v;
        v
    }

    /// The vertex values of `f` as hat-weighted averages, `v_k = ∫ f·φ_k / ∫ φ_k` with φ_k
    /// the piecewise-linear hat of vertex k on the level-J triangles, each triangle's share
    /// by an `n × n` stratified quadrature ([`super::octa::stratified_points`]).
    /// Unlike point samples they follow a peak narrower than a triangle, or a step (the
    /// horizon of a BRDF lobe), as the triangle averages a table holds do.
    #[must_use]
    pub fn hat_averages<F: Fn(DVec3) -> f64 + Sync>(&self, f: F, n: usize) -> Vec<f64> {
        let parts: Vec<[(u32, f64, f64); 3]> = self
            .triangles
            .par_iter()
            .zip(&self.areas)
            .map(|(t, &area)| {
                let p = t.map(|v| self.positions[v as usize]);
                let tri = super::octa::SphericalTriangle { v: p };
                let pts = super::octa::stratified_points(&tri, n);
                let w = area / pts.len() as f64;
                let mut acc = [(0u32, 0.0, 0.0); 3];
                for (slot, &v) in acc.iter_mut().zip(t) {
                    slot.0 = v;
                }
                for d in pts {
                    let b = planar_barycentric(p, d);
                    let value = f(d);
                    for (slot, bk) in acc.iter_mut().zip(b) {
                        slot.1 += w * bk * value;
                        slot.2 += w * bk;
                    }
                }
                acc
            })
            .collect();
        let (mut num, mut den) = (vec![0.0; self.len()], vec![0.0; self.len()]);
        for part in parts {
            for (v, a, b) in part {
                num[v as usize] += a;
                den[v as usize] += b;
            }
        }
        num.iter()
            .zip(&den)
            .map(|(a, b)| if *b > 0.0 { a / b } else { 0.0 })
            .collect()
    }

    /// The average over each level-J triangle of the function interpolated linearly from
    /// the vertex values (the mean of its three corners).
    #[must_use]
    pub fn triangle_averages(&self, values: &[f64]) -> Vec<f64> {
        self.triangles
            .iter()
            .map(|t| t.iter().map(|&v| values[v as usize]).sum::<f64>() / 3.0)
            .collect()
    }
}

/// The memo of [`VertexMesh::eval_at`]: per (level, vertex) a value and the evaluation that
/// wrote it.
#[derive(Clone, Debug)]
pub struct VertexScratch {
    stamp: Vec<u32>,
    value: Vec<f64>,
    generation: u32,
}

/// Planar barycentric coordinates of the projection of direction `d` (from the centre) onto
/// the plane of the triangle with corners `p`.
fn planar_barycentric(p: [DVec3; 3], d: DVec3) -> [f64; 3] {
    let [p0, p1, p2] = p;
    let n = (p1 - p0).cross(p2 - p0);
    let hit = d * (n.dot(p0) / n.dot(d));
    let area = |a: DVec3, b: DVec3, c: DVec3| (b - a).cross(c - a).dot(n);
    let whole = area(p0, p1, p2);
    [
        area(hit, p1, p2) / whole,
        area(p0, hit, p2) / whole,
        area(p0, p1, hit) / whole,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavelet::octa::{Domain, TriId, triangle};

    fn smooth(d: DVec3) -> f64 {
        1.0 + 0.5 * d.x * d.y + 0.3 * d.z * d.z - 0.2 * (3.0 * d.x).sin()
    }

    #[test]
    fn vertices_are_the_corners_of_the_octa_triangles_in_id_order() {
        let m = VertexMesh::new(3);
        assert_eq!(m.len(), 4 * 4usize.pow(3) + 2);
        assert_eq!(m.triangle_vertices().len(), 8 * 4usize.pow(3));
        for (i, t) in m.triangle_vertices().iter().enumerate() {
            let tri = triangle(
                Domain::Sphere,
                TriId {
                    level: 3,
                    index: i as u32,
                },
            );
            for (k, &v) in t.iter().enumerate() {
                assert!(
                    (m.positions()[v as usize] - tri.v[k]).length() < 1e-14,
                    "{i} {k}"
                );
            }
        }
        let total: f64 = m.vertex_areas().iter().sum();
        assert!((total - 4.0 * std::f64::consts::PI).abs() < 1e-9);
        // Every stencil, on the mesh of the level it refines: the edge is one, the opposite
        // vertices neighbour both its ends, each wing one end and one opposite vertex.
        let meshes: Vec<VertexMesh> = (0..3).map(VertexMesh::new).collect();
        for id in m.counts[0]..m.len() {
            let s = m.stencil(id).unwrap();
            let up = &meshes[m.vertex_level(id) - 1];
            let adj = |a: u32, b: u32| {
                up.triangle_vertices()
                    .iter()
                    .any(|t| t.contains(&a) && t.contains(&b))
            };
            assert!(adj(s.e[0], s.e[1]), "edge of {id}");
            assert_ne!(s.f[0], s.f[1]);
            for f in s.f {
                assert!(adj(f, s.e[0]) && adj(f, s.e[1]), "opposite of {id}");
            }
            for (k, w) in s.w.iter().enumerate() {
                let (e, f) = (s.e[k % 2], s.f[k / 2]);
                assert!(
                    adj(*w, e) && adj(*w, f) && !s.e.contains(w),
                    "wing {k} of {id}"
                );
            }
            // The new vertex is the edge's midpoint.
            let mid = (m.positions()[s.e[0] as usize] + m.positions()[s.e[1] as usize]).normalize();
            assert!((mid - m.positions()[id]).length() < 1e-15);
        }
    }

    #[test]
    fn round_trip_constants_and_vanishing_integrals() {
        let m = VertexMesh::new(4);
        let values: Vec<f64> = m.positions().iter().map(|&d| smooth(d)).collect();
        for b in VertexBasis::ALL {
            let c = m.analyze(b, &values);
            let back = m.synthesize(b, &c);
            assert!(
                values.iter().zip(&back).all(|(a, z)| (a - z).abs() < 1e-12),
                "{b:?}"
            );
            // A constant has only coarse coefficients.
            let k = m.analyze(b, &vec![2.5; m.len()]);
            assert!(k[6..].iter().all(|v| v.abs() < 1e-12), "{b:?}");
            // Every wavelet integrates to zero on the vertex quadrature.
            for id in [6, 17, 100, m.len() - 1] {
                let mut unit = vec![0.0; m.len()];
                unit[id] = 1.0;
                let psi = m.synthesize(b, &unit);
                let integral: f64 = psi.iter().zip(m.vertex_areas()).map(|(v, w)| v * w).sum();
                assert!(integral.abs() < 1e-12, "{b:?} wavelet {id}: {integral}");
            }
        }
    }

    #[test]
    fn point_evaluation_is_the_synthesis_interpolated() {
        // At the vertices it is the dense synthesis; inside a triangle, its barycentric blend.
        let m = VertexMesh::new(4);
        let values: Vec<f64> = m.positions().iter().map(|&d| smooth(d)).collect();
        let mut scratch = m.scratch();
        for b in VertexBasis::ALL {
            let mut c = m.analyze(b, &values);
            // Sparse, as after thresholding.
            for (i, v) in c.iter_mut().enumerate() {
                if i % 3 == 1 {
                    *v = 0.0;
                }
            }
            let dense = m.synthesize(b, &c);
            for id in [0usize, 7, 40, 300, m.len() - 1] {
                let got = m.eval_at(b, &c, m.positions()[id] * 2.0, &mut scratch);
                assert!((got - dense[id]).abs() < 1e-12, "{b:?} vertex {id}");
            }
            for (i, t) in m.triangle_vertices().iter().enumerate().step_by(97) {
                let centre = t.iter().map(|&v| m.positions()[v as usize]).sum::<DVec3>();
                let want = t.iter().map(|&v| dense[v as usize]).sum::<f64>() / 3.0;
                let got = m.eval_at(b, &c, centre.normalize(), &mut scratch);
                assert!((got - want).abs() < 1e-12, "{b:?} triangle {i}");
            }
        }
    }

    #[test]
    fn hat_averages_are_exact_for_constants_and_follow_a_narrow_peak() {
        let m = VertexMesh::new(3);
        assert!(
            m.hat_averages(|_| 2.0, 3)
                .iter()
                .all(|v| (v - 2.0).abs() < 1e-12)
        );
        // A smooth function: close to its point values (O(h²): 0.03 at level 3).
        let h = m.hat_averages(smooth, 5);
        for (v, d) in h.iter().zip(m.positions()) {
            assert!((v - smooth(*d)).abs() < 0.05, "{v} vs {}", smooth(*d));
        }
        // A spike inside one triangle: invisible to point samples, carried by the hats of
        // that triangle's corners, and the integral kept: Σ v_k ∫φ_k = ∫ f (to the
        // difference between the planar hats' quadrature and a third of each solid angle).
        let t = m.triangle_vertices()[37];
        let centre = t
            .iter()
            .map(|&v| m.positions()[v as usize])
            .sum::<DVec3>()
            .normalize();
        let spike = |d: DVec3| if d.dot(centre) > 0.9999 { 1.0 } else { 0.0 };
        assert!(m.positions().iter().all(|&d| spike(d) == 0.0));
        let h = m.hat_averages(spike, 21);
        assert!(t.iter().all(|&v| h[v as usize] > 0.0));
        let kept: f64 = h.iter().zip(m.vertex_areas()).map(|(v, w)| v * w).sum();
        let direct: f64 = m
            .triangle_vertices()
            .iter()
            .zip(m.triangle_areas())
            .map(|(t, &a)| {
                let tri = crate::wavelet::octa::SphericalTriangle {
                    v: t.map(|v| m.positions()[v as usize]),
                };
                let pts = crate::wavelet::octa::stratified_points(&tri, 21);
                a * pts.iter().map(|&d| spike(d)).sum::<f64>() / pts.len() as f64
            })
            .sum();
        assert!(
            direct > 0.0 && (kept - direct).abs() < 0.02 * direct,
            "{kept} vs {direct}"
        );
    }

    #[test]
    fn butterfly_predicts_a_smooth_function_better_than_linear() {
        // The finest details of a smooth function: the butterfly's are 2.5 times smaller
        // (a stencil with misplaced wings would not be).
        let m = VertexMesh::new(5);
        let values: Vec<f64> = m.positions().iter().map(|&d| smooth(d)).collect();
        let finest = m.counts[4]..m.len();
        let energy = |b: VertexBasis| -> f64 {
            let c = m.analyze(b, &values);
            c[finest.clone()].iter().map(|v| v * v).sum()
        };
        let (lin, bfly) = (energy(VertexBasis::Linear), energy(VertexBasis::Butterfly));
        assert!(bfly < 0.5 * lin, "butterfly {bfly:e}, linear {lin:e}");
    }
}
