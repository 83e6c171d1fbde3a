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

use std::sync::{Arc, OnceLock};

use glam::DVec3;
use rayon::prelude::*;

use super::octa::solid_angle;
use super::space::CoeffSpace;
use super::sphere::PathWeight;
use crate::memo::Cache;

/// `v[dst] += a · v[src]` for elements of one vector (dst ≠ src).
#[inline]
fn axpy_in<C: CoeffSpace>(v: &mut [C], dst: usize, a: f64, src: usize) {
    let mut t = std::mem::replace(&mut v[dst], C::placeholder());
    t.axpy(a, &v[src]);
    v[dst] = t;
}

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
    /// Per vertex, the new vertices whose butterfly stencil reads it, as (vertex, role:
    /// 0 an edge end, 1 an opposite vertex, 2 a wing); linear reads the edge ends only.
    predicted_by: Vec<Vec<(u32, u8)>>,
    /// The triangle mesh of the same level, for point location (built on first use).
    locator: OnceLock<Arc<super::sphere::SphereMesh>>,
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
        let mut predicted_by = vec![Vec::new(); positions.len()];
        for (i, st) in stencils.iter().enumerate() {
            let m = counts[0] as u32 + i as u32;
            let roles = st.e.iter().map(|&k| (k, 0u8));
            let roles = roles.chain(st.f.iter().map(|&k| (k, 1u8)));
            for (k, role) in roles.chain(st.w.iter().map(|&k| (k, 2u8))) {
                predicted_by[k as usize].push((m, role));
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
            predicted_by,
            locator: OnceLock::new(),
        };
        for b in VertexBasis::ALL {
            mesh.update[b as usize] = mesh.update_weights(b);
        }
        mesh
    }

    /// A shared hierarchy (cached per level).
    #[must_use]
    pub fn shared(level: usize) -> Arc<VertexMesh> {
        static CACHE: Cache<usize, VertexMesh> = Cache::new();
        CACHE.get_or_build(level, || VertexMesh::new(level))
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

    /// The weights `(vertex, p)` of the prediction of stencil `s`: the first `n` entries of
    /// the array (2 for linear, 8 for butterfly).
    #[inline]
    fn predict_weights(b: VertexBasis, s: &Stencil) -> ([(u32, f64); 8], usize) {
        let mut w = [(0u32, 0.0f64); 8];
        w[0] = (s.e[0], 0.5);
        w[1] = (s.e[1], 0.5);
        if b == VertexBasis::Linear {
            return (w, 2);
        }
        w[2] = (s.f[0], 0.125);
        w[3] = (s.f[1], 0.125);
        for (k, &x) in s.w.iter().enumerate() {
            w[4 + k] = (x, -0.0625);
        }
        (w, 8)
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
                let (w, n) = Self::predict_weights(b, s);
                for &(k, p) in &w[..n] {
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

    /// The analysis steps, finest level first, as `axpy(dst, a, src)`: `x[dst] += a·x[src]`
    /// (the shared driver of every analysis form; module doc).
    fn analysis_steps(&self, b: VertexBasis, mut axpy: impl FnMut(usize, f64, usize)) {
        let base = self.counts[0];
        let upd = &self.update[b as usize];
        for j in (0..self.level).rev() {
            let (lo, hi) = (self.counts[j], self.counts[j + 1]);
            // Predict: every new vertex reads coarse ones only, so the order is free.
            for m in lo..hi {
                let (w, n) = Self::predict_weights(b, &self.stencils[m - base]);
                for &(k, p) in &w[..n] {
                    axpy(m, -p, k as usize);
                }
            }
            for m in lo..hi {
                let s = &self.stencils[m - base];
                let u = upd[m - base];
                axpy(s.e[0] as usize, u[0], m);
                axpy(s.e[1] as usize, u[1], m);
            }
        }
    }

    /// The synthesis steps (the analysis undone in reverse order), as for
    /// [`VertexMesh::analysis_steps`].
    fn synthesis_steps(&self, b: VertexBasis, mut axpy: impl FnMut(usize, f64, usize)) {
        let base = self.counts[0];
        let upd = &self.update[b as usize];
        for j in 0..self.level {
            let (lo, hi) = (self.counts[j], self.counts[j + 1]);
            for m in lo..hi {
                let s = &self.stencils[m - base];
                let u = upd[m - base];
                axpy(s.e[0] as usize, -u[0], m);
                axpy(s.e[1] as usize, -u[1], m);
            }
            for m in lo..hi {
                let (w, n) = Self::predict_weights(b, &self.stencils[m - base]);
                for &(k, p) in &w[..n] {
                    axpy(m, p, k as usize);
                }
            }
        }
    }

    /// The transform of level-J vertex values (one per vertex, by id) into coefficients in
    /// the same index space (module doc).
    ///
    /// # Panics
    /// If `values.len() != self.len()`.
    #[must_use]
    pub fn analyze(&self, b: VertexBasis, values: &[f64]) -> Vec<f64> {
        self.analyze_values(b, values.to_vec())
    }

    /// [`VertexMesh::analyze`] of values in any coefficient space (spectra, or the
    /// coefficient functions of an inner space), in place.
    ///
    /// # Panics
    /// If `values.len() != self.len()`.
    #[must_use]
    pub fn analyze_values<C: CoeffSpace>(&self, b: VertexBasis, mut v: Vec<C>) -> Vec<C> {
        assert_eq!(v.len(), self.len(), "one value per vertex");
        self.analysis_steps(b, |dst, a, src| axpy_in(&mut v, dst, a, src));
        v
    }

    /// The inverse of [`VertexMesh::analyze`]: vertex values from coefficients.
    ///
    /// # Panics
    /// If `coeffs.len() != self.len()`.
    #[must_use]
    pub fn synthesize(&self, b: VertexBasis, coeffs: &[f64]) -> Vec<f64> {
        self.synthesize_values(b, coeffs.to_vec())
    }

    /// [`VertexMesh::synthesize`] in any coefficient space, in place.
    ///
    /// # Panics
    /// If `coeffs.len() != self.len()`.
    #[must_use]
    pub fn synthesize_values<C: CoeffSpace>(&self, b: VertexBasis, mut v: Vec<C>) -> Vec<C> {
        assert_eq!(v.len(), self.len(), "one coefficient per vertex");
        self.synthesis_steps(b, |dst, a, src| axpy_in(&mut v, dst, a, src));
        v
    }

    /// [`VertexMesh::synthesize`] of `width` values per vertex stored flat
    /// (`rows[k·width..]` is vertex k), in place: the same sums without an allocation per
    /// vertex.
    ///
    /// # Panics
    /// If `rows.len() != self.len() · width`.
    pub fn synthesize_rows(&self, b: VertexBasis, rows: &mut [f64], width: usize) {
        assert_eq!(rows.len(), self.len() * width, "flat length");
        self.synthesis_steps(b, |dst, a, src| {
            let (d, s) = (dst * width, src * width);
            for i in 0..width {
                rows[d + i] += a * rows[s + i];
            }
        });
    }

    /// The L2 norm of every basis function (the vertex values a unit coefficient
    /// synthesises, weighted by [`VertexMesh::vertex_areas`]): what dropping a coefficient
    /// alone costs, for N-term selection. Each unit is synthesised sparsely, over its support
    /// only (O(J·V) in all, in parallel; 30 ms at level 6).
    #[must_use]
    pub fn atom_norms(&self, b: VertexBasis) -> Vec<f64> {
        let n = self.len();
        (0..n)
            .into_par_iter()
            .map_init(
                || (vec![0.0; n], vec![u32::MAX; n], Vec::new()),
                |(v, seen, touched), i| self.unit_norm(b, i, v, seen, touched),
            )
            .collect()
    }

    /// The norm of basis function `i` by a synthesis restricted to its support: `v` holds
    /// values (zero on entry and on return), `seen[k] == i` marks vertex k touched.
    fn unit_norm(
        &self,
        b: VertexBasis,
        i: usize,
        v: &mut [f64],
        seen: &mut [u32],
        touched: &mut Vec<u32>,
    ) -> f64 {
        let base = self.counts[0];
        let upd = &self.update[b as usize];
        let tag = i as u32;
        let touch = |k: usize, seen: &mut [u32], touched: &mut Vec<u32>| {
            if seen[k] != tag {
                seen[k] = tag;
                touched.push(k as u32);
            }
        };
        touched.clear();
        v[i] = 1.0;
        touch(i, seen, touched);
        let first = self.vertex_level(i);
        if first > 0 {
            // The update undone at the level where vertex i appears.
            let s = &self.stencils[i - base];
            let u = upd[i - base];
            for (e, ue) in s.e.iter().zip(u) {
                v[*e as usize] -= ue;
                touch(*e as usize, seen, touched);
            }
        }
        // The predictions from the level where i appears down: only vertices whose stencil
        // reads a touched one change.
        let mut new = Vec::new();
        for j in first.saturating_sub(1)..self.level {
            let (lo, hi) = (self.counts[j], self.counts[j + 1]);
            new.clear();
            for &t in touched.iter() {
                for &(m, role) in &self.predicted_by[t as usize] {
                    let m = m as usize;
                    if (lo..hi).contains(&m) && (role == 0 || b == VertexBasis::Butterfly) {
                        new.push(m as u32);
                    }
                }
            }
            new.sort_unstable();
            new.dedup();
            for &m in &new {
                let (w, n) = Self::predict_weights(b, &self.stencils[m as usize - base]);
                let p: f64 = w[..n].iter().map(|&(k, p)| p * v[k as usize]).sum();
                v[m as usize] += p;
            }
            for &m in &new {
                touch(m as usize, seen, touched);
            }
        }
        let mut sum = 0.0;
        for &t in touched.iter() {
            let x = v[t as usize];
            sum += self.vertex_areas[t as usize] * x * x;
            v[t as usize] = 0.0;
        }
        sum.sqrt()
    }

    /// The coefficients whose weighted sum is the value at direction `d` (the function
    /// [`VertexMesh::eval_at`] evaluates), written into `out` (cleared first); returns how
    /// many, or `None` for a direction that is not finite and non-zero. The rows of the
    /// synthesis for the three corners of the level-J triangle containing `d`, blended by
    /// their barycentric weights, by propagating the weights back through the lifting steps
    /// (the adjoint of the synthesis): O(L) levels, a stencil-sized neighbourhood per level.
    pub fn path_weights(
        &self,
        b: VertexBasis,
        d: DVec3,
        out: &mut Vec<PathWeight>,
        s: &mut PathScratch,
    ) -> Option<usize> {
        out.clear();
        let (t, bary) = self.corners(d)?;
        let start = [(t[0], bary[0]), (t[1], bary[1]), (t[2], bary[2])];
        Some(self.synthesis_rows(b, &start, out, s))
    }

    /// The level-J triangle holding direction `d` (its corner ids) and the planar
    /// barycentric weights of `d` in it; None for a direction that is not finite and non-zero.
    #[must_use]
    pub fn corners(&self, d: DVec3) -> Option<([u32; 3], [f64; 3])> {
        if !d.is_finite() || d == DVec3::ZERO {
            return None;
        }
        // The triangle mesh of the same level locates by precomputed edge planes (the same
        // decisions as `octa::locate`, without building the triangles on the way down).
        let locator = self.locator.get_or_init(|| {
            super::sphere::SphereMesh::shared(super::octa::Domain::Sphere, self.level)
        });
        let id = locator.locate_at(d, self.level)?;
        let t = self.triangles[id];
        Some((
            t,
            planar_barycentric(t.map(|v| self.positions[v as usize]), d),
        ))
    }

    /// The row of the synthesis for the blend `start` of finest-level vertex values
    /// (vertex id, weight): the (coefficient, weight) pairs with value = Σ weight ·
    /// coefficient, written into `out` (cleared first); returns how many. The adjoint of the
    /// synthesis, run from the finest level up (see [`VertexMesh::path_weights`]).
    pub fn synthesis_rows(
        &self,
        b: VertexBasis,
        start: &[(u32, f64)],
        out: &mut Vec<PathWeight>,
        s: &mut PathScratch,
    ) -> usize {
        out.clear();
        assert_eq!(s.w.len(), self.len(), "this mesh's path scratch");
        s.generation = s.generation.wrapping_add(1);
        if s.generation == 0 {
            s.wstamp.fill(0);
            s.estamp.fill(0);
            s.generation = 1;
        }
        let g = s.generation;
        s.active.clear();
        s.emitted.clear();
        let PathScratch {
            w,
            wstamp,
            e,
            estamp,
            active,
            emitted,
            ..
        } = s;
        // Adds x to entry k of a stamped accumulator, listing k when first written.
        fn add(vals: &mut [f64], stamp: &mut [u32], g: u32, list: &mut Vec<u32>, k: usize, x: f64) {
            if stamp[k] != g {
                stamp[k] = g;
                vals[k] = 0.0;
                list.push(k as u32);
            }
            vals[k] += x;
        }
        for &(v, x) in start {
            add(w, wstamp, g, active, v as usize, x);
        }
        let base = self.counts[0];
        let upd = &self.update[b as usize];
        for j in (0..self.level).rev() {
            let (lo, hi) = (self.counts[j], self.counts[j + 1]);
            // The prediction's adjoint: a new vertex's value is its coefficient plus the
            // prediction from coarse values.
            let mut a = 0;
            while a < active.len() {
                let m = active[a] as usize;
                a += 1;
                if (lo..hi).contains(&m) {
                    let wm = w[m];
                    add(e, estamp, g, emitted, m, wm);
                    let (st, n) = Self::predict_weights(b, &self.stencils[m - base]);
                    for &(k, p) in &st[..n] {
                        add(w, wstamp, g, active, k as usize, p * wm);
                    }
                }
            }
            active.retain(|&k| (k as usize) < lo);
            // The update's adjoint: a coarse value lost the lifted details of its edges.
            for &k in active.iter() {
                let wk = w[k as usize];
                for &(m, end) in &self.lifted_by[k as usize] {
                    let m = m as usize;
                    if (lo..hi).contains(&m) {
                        add(e, estamp, g, emitted, m, -upd[m - base][end as usize] * wk);
                    }
                }
            }
        }
        for &k in active.iter() {
            add(e, estamp, g, emitted, k as usize, w[k as usize]);
        }
        out.extend(emitted.iter().map(|&m| PathWeight {
            index: m,
            weight: e[m as usize],
        }));
        out.len()
    }

    /// The scratch [`VertexMesh::path_weights`] needs.
    #[must_use]
    pub fn path_scratch(&self) -> PathScratch {
        let n = self.len();
        PathScratch {
            w: vec![0.0; n],
            wstamp: vec![0; n],
            e: vec![0.0; n],
            estamp: vec![0; n],
            active: Vec::new(),
            emitted: Vec::new(),
            generation: 0,
        }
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

/// The scratch of [`VertexMesh::path_weights`]: per vertex a propagated weight and an
/// emitted coefficient weight, each with the evaluation that wrote it.
#[derive(Clone, Debug)]
pub struct PathScratch {
    w: Vec<f64>,
    wstamp: Vec<u32>,
    e: Vec<f64>,
    estamp: Vec<u32>,
    active: Vec<u32>,
    emitted: Vec<u32>,
    generation: u32,
}

/// One vertex-based directional space of the generic transform: the level-J vertex
/// hierarchy, the construction, its atom norms, and the pairing with the level-(J − 1)
/// triangle table it is compared with (DESIGN §3.2).
///
/// A vertex space stands for a triangle table one level coarser: the table's triangle T of
/// level J − 1 is split into four level-J triangles, and the reconstruction's average over
/// T is the area-weighted mean of the four children's corner means (the piecewise-linear
/// interpolant's average, with the lumped hat integrals of [`VertexMesh::vertex_areas`]).
/// So the errors, the slices and the sampling trees of a vertex space are on the same
/// triangles as Haar's at level J − 1.
#[derive(Debug)]
pub struct VertexSpace {
    /// The vertex hierarchy (level J ≥ 1).
    pub mesh: Arc<VertexMesh>,
    /// The construction.
    pub basis: VertexBasis,
    norms: Vec<f64>,
    /// Per level-(J − 1) triangle, its six vertices (three corners, three midpoints) and
    /// their weights in its average.
    coarse: Vec<[(u32, f64); 6]>,
}

impl VertexSpace {
    /// The space of `basis` on the level-`level` vertices (cached per level and basis).
    ///
    /// # Panics
    /// If `level` is 0 or above 9.
    #[must_use]
    pub fn shared(level: usize, basis: VertexBasis) -> Arc<VertexSpace> {
        static CACHE: Cache<(usize, VertexBasis), VertexSpace> = Cache::new();
        assert!(
            level >= 1,
            "a vertex space pairs with a coarser triangle table"
        );
        CACHE.get_or_build((level, basis), || VertexSpace::build(level, basis))
    }

    /// [`VertexSpace::shared`], built.
    fn build(level: usize, basis: VertexBasis) -> VertexSpace {
        let mesh = VertexMesh::shared(level);
        let norms = mesh.atom_norms(basis);
        let tris = mesh.triangle_vertices();
        let areas = mesh.triangle_areas();
        let coarse = (0..tris.len() / 4)
            .map(|t| {
                let kids = 4 * t..4 * t + 4;
                let total: f64 = areas[kids.clone()].iter().sum();
                // The middle child (slot 3) holds the three midpoints; the others one corner
                // and two midpoints each.
                let [m12, m20, m01] = tris[4 * t + 3];
                let mut w = [
                    (tris[4 * t][0], 0.0),
                    (tris[4 * t + 1][1], 0.0),
                    (tris[4 * t + 2][2], 0.0),
                    (m01, 0.0),
                    (m12, 0.0),
                    (m20, 0.0),
                ];
                for k in kids {
                    for v in tris[k] {
                        let slot = w
                            .iter_mut()
                            .find(|(id, _)| *id == v)
                            .expect("a child corner");
                        slot.1 += areas[k] / (3.0 * total);
                    }
                }
                w
            })
            .collect();
        VertexSpace {
            mesh,
            basis,
            norms,
            coarse,
        }
    }

    /// Number of coefficients (vertices).
    #[must_use]
    pub fn len(&self) -> usize {
        self.mesh.len()
    }

    /// Never empty.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The level of the triangle table it pairs with (J − 1).
    #[must_use]
    pub fn table_level(&self) -> usize {
        self.mesh.level() - 1
    }

    /// The L2 norm of every basis function ([`VertexMesh::atom_norms`]).
    #[must_use]
    pub fn atom_norms(&self) -> &[f64] {
        &self.norms
    }

    /// The level-(J − 1) triangle averages of `width` values per vertex (flat, vertex-major)
    /// into `out` (flat, triangle-major).
    ///
    /// # Panics
    /// If the lengths do not match.
    pub fn triangle_rows(&self, vertex_rows: &[f64], width: usize, out: &mut [f64]) {
        assert_eq!(vertex_rows.len(), self.len() * width, "vertex rows");
        assert_eq!(out.len(), self.coarse.len() * width, "triangle rows");
        for (o, w) in out.chunks_exact_mut(width).zip(&self.coarse) {
            o.fill(0.0);
            for &(v, x) in w {
                let r = &vertex_rows[v as usize * width..(v as usize + 1) * width];
                for (a, b) in o.iter_mut().zip(r) {
                    *a += x * b;
                }
            }
        }
    }

    /// The six vertices (corners and midpoints) whose values make up the average over
    /// table triangle `t` ([`VertexSpace::triangle_rows`]).
    #[must_use]
    pub fn triangle_support(&self, t: usize) -> [u32; 6] {
        self.coarse[t].map(|(v, _)| v)
    }

    /// [`VertexMesh::path_weights`] with this space's construction.
    pub fn path_weights(
        &self,
        d: DVec3,
        out: &mut Vec<PathWeight>,
        s: &mut PathScratch,
    ) -> Option<usize> {
        self.mesh.path_weights(self.basis, d, out, s)
    }
}

/// What a choice among spherical bases weighs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SphereCriterion {
    /// Accuracy alone.
    Accuracy,
    /// Accuracy per µs of evaluation.
    AccuracyPerUs,
}

impl SphereCriterion {
    /// The score to minimise of a basis with error `e_l2` (percent) that evaluates in
    /// `eval_us`: e(L2), or e(L2) × µs.
    #[must_use]
    pub fn score(self, e_l2: f64, eval_us: f64) -> f64 {
        match self {
            SphereCriterion::Accuracy => e_l2,
            SphereCriterion::AccuracyPerUs => e_l2 * eval_us,
        }
    }
}

/// The basis asked for a directional space.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SphereChoice {
    /// Spherical Haar.
    Haar,
    /// A lifted vertex basis.
    Vertex(VertexBasis),
    /// The best of Haar, linear and butterfly by a criterion.
    Auto(SphereCriterion),
}

impl std::str::FromStr for SphereChoice {
    type Err = String;
    fn from_str(s: &str) -> Result<SphereChoice, String> {
        Ok(match s {
            "haar" => SphereChoice::Haar,
            "linear" => SphereChoice::Vertex(VertexBasis::Linear),
            "butterfly" => SphereChoice::Vertex(VertexBasis::Butterfly),
            "auto" => SphereChoice::Auto(SphereCriterion::Accuracy),
            "auto-per-us" => SphereChoice::Auto(SphereCriterion::AccuracyPerUs),
            other => {
                return Err(format!(
                    "spherical basis '{other}' (haar, linear, butterfly, auto, auto-per-us)"
                ));
            }
        })
    }
}

/// The basis of one directional space of the generic transform.
#[derive(Clone, Debug)]
pub enum SpaceBasis {
    /// The orthonormal spherical Haar basis on the triangles ([`super::sphere`]).
    Haar,
    /// A lifted vertex basis one level finer than the triangle table.
    Vertex(Arc<VertexSpace>),
}

impl SpaceBasis {
    /// The name in assets and reports: `haar`, `linear` or `butterfly`.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            SpaceBasis::Haar => "haar",
            SpaceBasis::Vertex(v) => v.basis.name(),
        }
    }

    /// The vertex space, if any.
    #[must_use]
    pub fn vertex(&self) -> Option<&Arc<VertexSpace>> {
        match self {
            SpaceBasis::Haar => None,
            SpaceBasis::Vertex(v) => Some(v),
        }
    }
}

/// The coefficients of a vertex-based transform, themselves a coefficient space (the inner
/// product is that of the represented functions: both syntheses, weighted by the hat
/// integrals).
#[derive(Clone, Debug)]
pub struct VertexCoeffs<C> {
    /// One coefficient per vertex id.
    pub coeffs: Vec<C>,
    /// The space the coefficients belong to.
    pub space: Arc<VertexSpace>,
}

impl<C: CoeffSpace> VertexCoeffs<C> {
    /// The represented values at the vertices.
    #[must_use]
    pub fn values(&self) -> Vec<C> {
        self.space
            .mesh
            .synthesize_values(self.space.basis, self.coeffs.clone())
    }
}

impl<C: CoeffSpace> CoeffSpace for VertexCoeffs<C> {
    fn zero_like(&self) -> Self {
        VertexCoeffs {
            coeffs: self.coeffs.iter().map(C::zero_like).collect(),
            space: self.space.clone(),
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
        let (a, b) = (self.values(), o.values());
        a.iter()
            .zip(&b)
            .zip(self.space.mesh.vertex_areas())
            .map(|((x, y), w)| w * x.dot(y))
            .sum()
    }
    fn range(&self) -> f64 {
        let (lo, hi) = self.extrema();
        hi - lo
    }
    fn extrema(&self) -> (f64, f64) {
        self.values()
            .iter()
            .map(C::extrema)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), (a, b)| {
                (lo.min(a), hi.max(b))
            })
    }
    fn placeholder() -> Self {
        static EMPTY: OnceLock<Arc<VertexSpace>> = OnceLock::new();
        VertexCoeffs {
            coeffs: Vec::new(),
            space: EMPTY
                .get_or_init(|| VertexSpace::shared(1, VertexBasis::Linear))
                .clone(),
        }
    }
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
    fn path_weights_are_the_rows_of_the_point_evaluation() {
        // Σ weight · coefficient equals the memoised point evaluation (itself checked against
        // the dense synthesis above) at random directions, for both constructions; and the
        // weights of a direction reproduce constants (they sum the corner scaling
        // functions' weights to 1).
        use rand::{RngExt, SeedableRng};
        let m = VertexMesh::new(4);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let c: Vec<f64> = (0..m.len()).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut memo = m.scratch();
        let mut ps = m.path_scratch();
        let mut out = Vec::new();
        for b in VertexBasis::ALL {
            let mut longest = 0;
            for _ in 0..300 {
                let d = Domain::Sphere.sample_uniform([rng.random(), rng.random()]);
                let n = m.path_weights(b, d, &mut out, &mut ps).unwrap();
                longest = longest.max(n);
                let got: f64 = out.iter().map(|p| p.weight * c[p.index as usize]).sum();
                let want = m.eval_at(b, &c, d, &mut memo);
                assert!((got - want).abs() < 1e-12, "{b:?}: {got} vs {want}");
                let mut ids: Vec<u32> = out.iter().map(|p| p.index).collect();
                ids.sort_unstable();
                ids.dedup();
                assert_eq!(ids.len(), n, "each coefficient once");
                let corners: f64 = out.iter().filter(|p| p.index < 6).map(|p| p.weight).sum();
                let k = m.analyze(b, &vec![1.0; m.len()]);
                let one: f64 = out.iter().map(|p| p.weight * k[p.index as usize]).sum();
                assert!((one - 1.0).abs() < 1e-12 && corners.is_finite());
            }
            assert!(longest > 3 * 4, "{b:?}: {longest}");
        }
        assert!(
            m.path_weights(VertexBasis::Linear, DVec3::ZERO, &mut out, &mut ps)
                .is_none()
        );
    }

    #[test]
    fn paths_stay_short_at_the_render_level() {
        // At J = 6 (a level-5 EDF table): the mean path length per construction, printed
        // (`--nocapture`) and bounded, so that a stencil bookkeeping error that spreads the
        // propagation over the sphere fails here.
        use rand::{RngExt, SeedableRng};
        let m = VertexMesh::new(6);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let mut ps = m.path_scratch();
        let mut out = Vec::new();
        for (b, bound) in [
            (VertexBasis::Linear, 150.0),
            (VertexBasis::Butterfly, 900.0),
        ] {
            let n = 2000;
            let total: usize = (0..n)
                .map(|_| {
                    let d = Domain::Sphere.sample_uniform([rng.random(), rng.random()]);
                    m.path_weights(b, d, &mut out, &mut ps).unwrap()
                })
                .sum();
            let mean = total as f64 / n as f64;
            println!("{b:?} at J = 6: {mean:.1} weights per path (Haar at L = 5: 16)");
            assert!(mean > 19.0 && mean < bound, "{b:?}: {mean}");
        }
    }

    #[test]
    fn sparse_atom_norms_match_dense_unit_syntheses() {
        let m = VertexMesh::new(4);
        for b in VertexBasis::ALL {
            let fast = m.atom_norms(b);
            for (i, f) in fast.iter().enumerate() {
                let mut unit = vec![0.0; m.len()];
                unit[i] = 1.0;
                let v = m.synthesize(b, &unit);
                let want: f64 = v
                    .iter()
                    .zip(m.vertex_areas())
                    .map(|(x, w)| w * x * x)
                    .sum::<f64>()
                    .sqrt();
                assert!(
                    (f - want).abs() < 1e-12 * want.max(1.0),
                    "{b:?} {i}: {f} vs {want}"
                );
            }
        }
    }

    #[test]
    fn generic_and_flat_forms_agree_and_triangle_rows_average() {
        let m = VertexMesh::new(3);
        let values: Vec<Vec<f64>> = m
            .positions()
            .iter()
            .map(|&d| vec![smooth(d), 2.0 * smooth(-d), 1.0])
            .collect();
        for b in VertexBasis::ALL {
            let c = m.analyze_values(b, values.clone());
            for k in 0..3 {
                let one: Vec<f64> = values.iter().map(|v| v[k]).collect();
                let ck = m.analyze(b, &one);
                assert!(c.iter().zip(&ck).all(|(a, z)| (a[k] - z).abs() < 1e-13));
            }
            let mut flat: Vec<f64> = c.iter().flatten().copied().collect();
            m.synthesize_rows(b, &mut flat, 3);
            let back = m.synthesize_values(b, c);
            assert!(
                flat.iter()
                    .zip(back.iter().flatten())
                    .all(|(a, z)| (a - z).abs() < 1e-13)
            );
            assert!(
                flat.iter()
                    .zip(values.iter().flatten())
                    .all(|(a, z)| (a - z).abs() < 1e-12)
            );
        }
        // The triangle average of the level-2 table: a constant stays, and a linear
        // function's is the mean of the four children's corner means.
        let space = VertexSpace::shared(3, VertexBasis::Linear);
        let rows: Vec<f64> = m.positions().iter().map(|d| d.x).collect();
        let mut tri = vec![0.0; 8 * 16];
        space.triangle_rows(&rows, 1, &mut tri);
        let t = m.triangle_vertices();
        let a = m.triangle_areas();
        for (i, got) in tri.iter().enumerate() {
            let kids = 4 * i..4 * i + 4;
            let want: f64 = kids
                .clone()
                .map(|k| a[k] * t[k].iter().map(|&v| rows[v as usize]).sum::<f64>() / 3.0)
                .sum::<f64>()
                / a[kids].iter().sum::<f64>();
            assert!((got - want).abs() < 1e-14);
        }
        let ones = vec![1.0; m.len()];
        space.triangle_rows(&ones, 1, &mut tri);
        assert!(tri.iter().all(|v| (v - 1.0).abs() < 1e-14));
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
