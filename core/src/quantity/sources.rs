//! Building tabulated directional quantities from their sources: analytic spectral BRDFs,
//! measured BRDFs (any `Fn(ωi, ωo) -> spectrum`), phase functions and emission functions.
//!
//! **Quadrature.** A leaf value is the average of the function over its triangle (tuple).
//! Each triangle is split into k×k cells of equal solid angle by Arvo's area-preserving map and
//! the function is taken at the cell midpoints (a midpoint rule in the map's parameters: error
//! O(h²) for smooth functions, h = 1/k; the tests measure it against k = 8). For a pair of
//! triangles the rule is the product of the two. For conductors the Fresnel factor is taken at
//! the lobe-weighted mean of μ = ωi·h over the pair (it varies slowly across a pair; measured
//! in the tests).

use std::sync::Arc;

use glam::DVec3;
use rayon::prelude::*;

use super::directional::{QuantityKind, Tabulated, stratified_points};
use crate::brdf::{AnalyticBrdf, Parts};
use crate::wavelet::octa::Domain;
use crate::wavelet::sphere::SphereMesh;

/// Sub-samples per triangle side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct Quadrature {
    /// k for the outer (incoming) triangles: k² points each.
    pub k_outer: usize,
    /// k for the inner (outgoing) triangles.
    pub k_inner: usize,
}

impl Default for Quadrature {
    /// 2×2 incoming and 3×3 outgoing points per triangle.
    fn default() -> Self {
        Quadrature {
            k_outer: 2,
            k_inner: 3,
        }
    }
}

/// The quadrature points of every leaf triangle of `mesh`, k×k each.
pub(crate) fn leaf_points(mesh: &SphereMesh, k: usize) -> Vec<Vec<DVec3>> {
    mesh.leaf_triangles()
        .iter()
        .map(|t| stratified_points(t, k))
        .collect()
}

/// One value per (incoming leaf, outgoing leaf) pair, incoming-major, from the two leaves'
/// quadrature points; pairs are computed in parallel over incoming leaves.
fn over_pairs<T: Send>(
    mesh_in: &SphereMesh,
    mesh_out: &SphereMesh,
    quad: Quadrature,
    cell: impl Fn(&[DVec3], &[DVec3]) -> T + Sync,
) -> Vec<T> {
    let pin = leaf_points(mesh_in, quad.k_outer);
    let pout = leaf_points(mesh_out, quad.k_inner);
    let cell = &cell;
    pin.par_iter()
        .flat_map_iter(|wis| pout.iter().map(move |wos| cell(wis, wos)))
        .collect()
}

/// The mean of equally long vectors.
fn mean_of(values: impl Iterator<Item = Vec<f64>>) -> Vec<f64> {
    let mut acc: Vec<f64> = Vec::new();
    let mut count = 0usize;
    for v in values {
        if acc.is_empty() {
            acc = vec![0.0; v.len()];
        }
        for (a, x) in acc.iter_mut().zip(&v) {
            *a += x;
        }
        count += 1;
    }
    acc.iter_mut().for_each(|a| *a /= count.max(1) as f64);
    acc
}

/// Tabulates an analytic spectral BRDF on hemisphere × hemisphere meshes.
#[must_use]
pub fn brdf_from_analytic(
    model: &AnalyticBrdf,
    level_in: usize,
    level_out: usize,
    quad: Quadrature,
) -> Tabulated<Vec<f64>> {
    let mesh_in = SphereMesh::shared(Domain::Hemisphere, level_in);
    let mesh_out = SphereMesh::shared(Domain::Hemisphere, level_out);
    let n = model.grid().len;
    let leaves = over_pairs(&mesh_in, &mesh_out, quad, |wis, wos| {
        let (mut a, mut b, mut mu_b) = (0.0, 0.0, 0.0);
        for wi in wis {
            for wo in wos {
                let p = model.parts(*wi, *wo);
                a += p.a;
                b += p.b;
                mu_b += p.b * p.mu;
            }
        }
        let count = (wis.len() * wos.len()) as f64;
        let mu = if b > 0.0 { mu_b / b } else { 1.0 };
        let mut out = vec![0.0; n];
        model.combine(
            Parts {
                a: a / count,
                b: b / count,
                mu,
            },
            &mut out,
        );
        out
    });
    Tabulated {
        kind: QuantityKind::Brdf,
        meshes: vec![mesh_in, mesh_out],
        leaves,
    }
}

/// Tabulates any BRDF given as a function `f(ωi, ωo) -> values` (measured data).
#[must_use]
pub fn brdf_from_fn<F>(
    f: F,
    level_in: usize,
    level_out: usize,
    quad: Quadrature,
) -> Tabulated<Vec<f64>>
where
    F: Fn(DVec3, DVec3) -> Vec<f64> + Sync,
{
    let mesh_in = SphereMesh::shared(Domain::Hemisphere, level_in);
    let mesh_out = SphereMesh::shared(Domain::Hemisphere, level_out);
    let leaves = over_pairs(&mesh_in, &mesh_out, quad, |wis, wos| {
        mean_of(wis.iter().flat_map(|wi| wos.iter().map(|wo| f(*wi, *wo))))
    });
    Tabulated {
        kind: QuantityKind::Brdf,
        meshes: vec![mesh_in, mesh_out],
        leaves,
    }
}

/// Tabulates a monochrome phase function p(μ), μ = ωi·ωo the cosine between the propagation
/// directions, on sphere × sphere meshes (the pair average of p).
#[must_use]
pub fn phase_from_fn<F>(p: F, level: usize, quad: Quadrature) -> Tabulated<f64>
where
    F: Fn(f64) -> f64 + Sync,
{
    let mesh = SphereMesh::shared(Domain::Sphere, level);
    let leaves = over_pairs(&mesh, &mesh, quad, |wis, wos| {
        let s: f64 = wis
            .iter()
            .flat_map(|wi| wos.iter().map(|wo| p(wi.dot(*wo).clamp(-1.0, 1.0))))
            .sum();
        s / (wis.len() * wos.len()) as f64
    });
    Tabulated {
        kind: QuantityKind::Phase,
        meshes: vec![mesh.clone(), mesh],
        leaves,
    }
}

/// Tabulates a spectral function of one direction (an EDF on the sphere, a reflectance on the
/// hemisphere): the triangle average of `f(ω)`.
#[must_use]
pub fn directional_from_fn<F>(
    kind: QuantityKind,
    domain: Domain,
    level: usize,
    k: usize,
    f: F,
) -> Tabulated<Vec<f64>>
where
    F: Fn(DVec3) -> Vec<f64> + Sync,
{
    let mesh: Arc<SphereMesh> = SphereMesh::shared(domain, level);
    let leaves = leaf_points(&mesh, k)
        .par_iter()
        .map(|pts| mean_of(pts.iter().map(|d| f(*d))))
        .collect();
    Tabulated {
        kind,
        meshes: vec![mesh],
        leaves,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectrum::WavelengthGrid;

    #[test]
    fn quadrature_error_is_small_and_falls_with_k() {
        // Pair averages of a glossy plastic at level 2×2: k = (2, 3) against k = (8, 8).
        let g = WavelengthGrid::from_range(400.0, 700.0, 100.0).unwrap();
        let m = AnalyticBrdf::parse("plastic:ks=0.3:n=50", g).unwrap();
        let fine = brdf_from_analytic(
            &m,
            2,
            2,
            Quadrature {
                k_outer: 8,
                k_inner: 8,
            },
        );
        let mut last = f64::INFINITY;
        for (ko, ki) in [(1, 1), (2, 3), (4, 4)] {
            let t = brdf_from_analytic(
                &m,
                2,
                2,
                Quadrature {
                    k_outer: ko,
                    k_inner: ki,
                },
            );
            let (mut num, mut den) = (0.0, 0.0);
            for (a, b) in t.leaves.iter().zip(&fine.leaves) {
                for (x, y) in a.iter().zip(b) {
                    num += (x - y).powi(2);
                    den += y * y;
                }
            }
            let rel = (num / den).sqrt();
            eprintln!("quadrature k=({ko},{ki}) vs (8,8): relative L2 difference {rel:.3e}");
            assert!(rel < last, "k=({ko},{ki}): {rel} not below {last}");
            last = rel;
        }
        assert!(last < 0.05, "{last}");
    }

    #[test]
    fn lambertian_table_is_constant() {
        let g = WavelengthGrid::from_range(400.0, 700.0, 100.0).unwrap();
        let m = AnalyticBrdf::parse("lambert:albedo=0.5", g).unwrap();
        let t = brdf_from_analytic(&m, 1, 1, Quadrature::default());
        for leaf in &t.leaves {
            for v in leaf {
                assert!((v - 0.5 / std::f64::consts::PI).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn phase_table_integrates_to_one() {
        // Rayleigh: 3/(16π)(1 + μ²); for each incoming leaf Σ_out p·Ω_out ≈ 1.
        let t = phase_from_fn(
            |mu| 3.0 / (16.0 * std::f64::consts::PI) * (1.0 + mu * mu),
            2,
            Quadrature::default(),
        );
        let n = t.meshes[1].len();
        for i in 0..t.meshes[0].len() {
            let s: f64 = (0..n)
                .map(|o| t.leaves[i * n + o] * t.meshes[1].leaf_areas()[o])
                .sum();
            assert!((s - 1.0).abs() < 1e-2, "{s}");
        }
    }
}
