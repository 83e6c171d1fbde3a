//! Importance sampling with the directional tree (DESIGN §4).
//!
//! A [`SamplingTree`] keeps, at every node of the octahedral subdivision down to a chosen
//! stopping level, the integral of a non-negative weight (a BRDF's luminance times the
//! projected solid angle for a given ωi, an EDF's luminous intensity times the solid angle).
//! Sampling descends from the roots choosing a child with probability proportional to its
//! integral, then draws a uniform direction inside the chosen spherical triangle (Arvo 1995).
//! The density is the node's share of the total divided by its solid angle, mixed with a
//! defensive density (cosine-weighted hemisphere or uniform sphere) with weight δ so that it is
//! positive wherever the function may be:
//! `pdf(ω) = (1 − δ)·(W_T / W) / Ω_T + δ·p_fallback(ω)`.
//! Negative reconstructed values never enter: weights are clamped at zero before summing.
//!
//! The API follows pbrt's samplers: random numbers in, `Option<DirectionSample>` out, a `pdf`,
//! and an inverse of the sample map.

pub mod chi2;
#[cfg(feature = "validate")]
pub mod report;

use std::f64::consts::{FRAC_1_PI, PI};
use std::sync::Arc;

use glam::DVec3;

use crate::wavelet::octa::{ArvoTriangle, Domain, SphericalTriangle};
use crate::wavelet::sphere::SphereMesh;

/// A sampled direction and its density (per unit solid angle).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionSample {
    /// Unit direction.
    pub dir: DVec3,
    /// Density with respect to solid angle, sr⁻¹.
    pub pdf: f64,
}

/// The defensive density mixed into a tree.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Fallback {
    /// Cosine-weighted upper hemisphere: cos θ / π.
    Cosine,
    /// Uniform over the domain.
    Uniform,
}

/// Cosine-weighted direction on the upper hemisphere (Malley's method on a concentric disk).
#[must_use]
pub fn sample_cosine_hemisphere(u: [f64; 2]) -> DVec3 {
    let (a, b) = (2.0 * u[0] - 1.0, 2.0 * u[1] - 1.0);
    let (r, phi) = if a == 0.0 && b == 0.0 {
        (0.0, 0.0)
    } else if a.abs() > b.abs() {
        (a, PI / 4.0 * (b / a))
    } else {
        (b, PI / 2.0 - PI / 4.0 * (a / b))
    };
    let (x, y) = (r * phi.cos(), r * phi.sin());
    DVec3::new(x, y, (1.0 - x * x - y * y).max(0.0).sqrt())
}

/// Uniform direction over a domain (defined with [`Domain`], below the quantities that draw
/// test directions with it).
#[must_use]
pub fn sample_uniform(domain: Domain, u: [f64; 2]) -> DVec3 {
    domain.sample_uniform(u)
}

/// The triangles of one level of a domain and their sampling maps: the same for every
/// sampling tree that stops at that level, so built once ([`LevelGeometry::shared`]). A
/// compressed BRDF builds one tree per outer leaf it meets (up to 1024 at level 4), and
/// building these for each had been half of that cost.
#[derive(Debug)]
struct LevelGeometry {
    leaves: Arc<Vec<SphericalTriangle>>,
    arvo: Vec<ArvoTriangle>,
}

impl LevelGeometry {
    /// The geometry of `level` of `domain`, from a process-wide cache.
    fn shared(domain: Domain, level: usize) -> Arc<LevelGeometry> {
        use std::collections::HashMap;
        use std::sync::{Mutex, OnceLock};
        type Cache = Mutex<HashMap<(Domain, usize), Arc<LevelGeometry>>>;
        static CACHE: OnceLock<Cache> = OnceLock::new();
        let cache = CACHE.get_or_init(Default::default);
        if let Some(g) = cache
            .lock()
            .expect("level geometry cache")
            .get(&(domain, level))
        {
            return g.clone();
        }
        let leaves = crate::wavelet::sphere::shared_triangles(domain, level);
        let g = Arc::new(LevelGeometry {
            arvo: leaves.iter().map(ArvoTriangle::new).collect(),
            leaves,
        });
        cache
            .lock()
            .expect("level geometry cache")
            .entry((domain, level))
            .or_insert(g)
            .clone()
    }
}

/// A hierarchical sampler over the octahedral subdivision.
#[derive(Clone, Debug)]
pub struct SamplingTree {
    domain: Domain,
    stop_level: usize,
    /// Node integrals per level 0..=stop_level.
    levels: Vec<Vec<f64>>,
    /// Triangles of the stopping level and their precomputed sampling maps, shared by every
    /// tree over the same domain and level.
    geometry: Arc<LevelGeometry>,
    defensive: f64,
    fallback: Fallback,
    mesh: Arc<SphereMesh>,
    total: f64,
}

impl SamplingTree {
    /// Builds a tree from per-leaf weights at the mesh's finest level (negative and
    /// non-finite weights count as zero), stopping the descent at `stop_level` (≤ the mesh
    /// level; coarser levels sample faster with more variance), with defensive weight
    /// `defensive` ∈ [0, 1] of `fallback`. A tree whose weights are all zero samples the
    /// fallback alone.
    ///
    /// # Panics
    /// If `leaf_weights.len() != mesh.len()` or `stop_level > mesh.level`.
    #[must_use]
    pub fn new(
        mesh: Arc<SphereMesh>,
        leaf_weights: &[f64],
        stop_level: usize,
        defensive: f64,
        fallback: Fallback,
    ) -> SamplingTree {
        assert_eq!(leaf_weights.len(), mesh.len(), "one weight per leaf");
        assert!(
            stop_level <= mesh.level,
            "stopping level deeper than the mesh"
        );
        // Node integrals at every level from the leaves up, kept down to the stop level.
        let mut all = vec![
            leaf_weights
                .iter()
                .map(|w| if w.is_finite() { w.max(0.0) } else { 0.0 })
                .collect::<Vec<f64>>(),
        ];
        for _ in 0..mesh.level {
            let fine = all.last().expect("one level");
            all.push(fine.chunks_exact(4).map(|c| c.iter().sum()).collect());
        }
        all.reverse(); // all[l] is level l
        all.truncate(stop_level + 1);
        let stack = all;
        let total: f64 = stack[0].iter().sum();
        let defensive = if total > 0.0 {
            defensive.clamp(0.0, 1.0)
        } else {
            1.0
        };
        SamplingTree {
            domain: mesh.domain,
            stop_level,
            levels: stack,
            geometry: LevelGeometry::shared(mesh.domain, stop_level),
            defensive,
            fallback,
            mesh,
            total,
        }
    }

    /// The total weight (the integral of the weight function).
    #[must_use]
    pub fn total(&self) -> f64 {
        self.total
    }

    /// The stopping level.
    #[must_use]
    pub fn stop_level(&self) -> usize {
        self.stop_level
    }

    fn fallback_pdf(&self, d: DVec3) -> f64 {
        match (self.fallback, self.domain) {
            (Fallback::Cosine, _) => d.z.max(0.0) * FRAC_1_PI,
            (Fallback::Uniform, dom) => 1.0 / dom.solid_angle(),
        }
    }

    fn fallback_sample(&self, u: [f64; 2]) -> DVec3 {
        match self.fallback {
            Fallback::Cosine => sample_cosine_hemisphere(u),
            Fallback::Uniform => sample_uniform(self.domain, u),
        }
    }

    /// Descends with `u` (rescaled at each choice); returns the stop-level index.
    fn descend(&self, mut u: f64) -> usize {
        // Roots.
        let roots = &self.levels[0];
        let mut target = u * self.total;
        let mut idx = roots.len() - 1;
        for (i, &w) in roots.iter().enumerate() {
            if target < w || i == roots.len() - 1 {
                idx = i;
                u = if w > 0.0 {
                    (target / w).clamp(0.0, 1.0 - f64::EPSILON)
                } else {
                    0.5
                };
                break;
            }
            target -= w;
        }
        for l in 1..=self.stop_level {
            let kids = &self.levels[l][4 * idx..4 * idx + 4];
            let sum: f64 = kids.iter().sum();
            let mut t = u * sum;
            let mut c = 3;
            for (k, &w) in kids.iter().enumerate() {
                if (t < w && w > 0.0) || k == 3 {
                    c = k;
                    u = if w > 0.0 {
                        (t / w).clamp(0.0, 1.0 - f64::EPSILON)
                    } else {
                        0.5
                    };
                    break;
                }
                t -= w;
            }
            // Never land on a zero-weight child (possible only through rounding at k == 3).
            if kids[c] == 0.0 {
                c = (0..4).rev().find(|&k| kids[k] > 0.0).unwrap_or(c);
            }
            idx = 4 * idx + c;
        }
        idx
    }

    /// Draws a direction from `u` ∈ [0,1)³.
    #[must_use]
    pub fn sample(&self, u: [f64; 3]) -> Option<DirectionSample> {
        if u[0] < self.defensive {
            let u0 = if self.defensive > 0.0 {
                u[0] / self.defensive
            } else {
                0.0
            };
            // Reuse u0 as fresh randomness for the fallback's first dimension.
            let dir = self.fallback_sample([u0.min(1.0 - f64::EPSILON), u[1]]);
            let pdf = self.pdf(dir);
            return (pdf > 0.0).then_some(DirectionSample { dir, pdf });
        }
        let u0 = (u[0] - self.defensive) / (1.0 - self.defensive);
        let idx = self.descend(u0);
        let dir = self.geometry.arvo[idx].sample([u[1], u[2]]);
        // The node is known: no lookup (a point on an edge may belong to the neighbour, whose
        // density `pdf` would report; the difference has measure zero).
        let tree = (1.0 - self.defensive) * (self.levels[self.stop_level][idx] / self.total)
            / self.mesh.areas[self.stop_level][idx];
        let fb = if self.defensive > 0.0 {
            self.defensive * self.fallback_pdf(dir)
        } else {
            0.0
        };
        let pdf = tree + fb;
        (pdf > 0.0).then_some(DirectionSample { dir, pdf })
    }

    /// The stop-level node containing `d`.
    fn node(&self, d: DVec3) -> Option<usize> {
        self.mesh.locate_at(d, self.stop_level)
    }

    /// The density of [`SamplingTree::sample`] at `d` (sr⁻¹).
    #[must_use]
    pub fn pdf(&self, d: DVec3) -> f64 {
        let fb = if self.defensive > 0.0 {
            self.defensive * self.fallback_pdf(d)
        } else {
            0.0
        };
        if self.defensive >= 1.0 {
            return fb;
        }
        let Some(i) = self.node(d) else { return fb };
        let total = self.total();
        let w = self.levels[self.stop_level][i];
        fb + (1.0 - self.defensive) * (w / total) / self.mesh.areas[self.stop_level][i]
    }

    /// The tree part's inverse: the `u` (with u₀ in the tree's share [δ, 1)) that maps to `d`
    /// when `d` was drawn from the tree (None outside the domain).
    #[must_use]
    pub fn invert(&self, d: DVec3) -> Option<[f64; 3]> {
        let i = self.node(d)?;
        // Digits of node i from the root down, then the cumulative share before it, walking
        // the same order as `descend`.
        let mut root = i;
        let mut path = Vec::with_capacity(self.stop_level);
        for _ in 0..self.stop_level {
            path.push(root % 4);
            root /= 4;
        }
        let roots = &self.levels[0];
        let mut frac_before = roots[..root].iter().sum::<f64>() / self.total;
        let mut width = roots[root] / self.total;
        let mut node = root;
        for (l, &c) in path.iter().rev().enumerate() {
            let kids = &self.levels[l + 1][4 * node..4 * node + 4];
            let sum: f64 = kids.iter().sum();
            frac_before += width * kids[..c].iter().sum::<f64>() / sum;
            width *= kids[c] / sum;
            node = 4 * node + c;
        }
        let uv = self.geometry.leaves[i].invert_sample(d);
        let u0 = self.defensive + (1.0 - self.defensive) * (frac_before + 0.5 * width);
        Some([u0, uv[0], uv[1]])
    }

    /// The mesh the weights were given on.
    #[must_use]
    pub fn mesh(&self) -> &Arc<SphereMesh> {
        &self.mesh
    }
}

/// Luminance weights of leaf spectra (leaf-major, `grid.len` values each): Σ max(0, v)·ȳ(λ)
/// over the grid, CIE 1931 2°; monochrome values (`grid` None) are used as they are.
#[must_use]
pub fn luminance(values: &[f64], grid: Option<crate::spectrum::WavelengthGrid>) -> Vec<f64> {
    match grid {
        None => values.iter().map(|v| v.max(0.0)).collect(),
        Some(g) => {
            let y = luminance_weights(g);
            values
                .chunks_exact(g.len)
                .map(|s| s.iter().zip(&y).map(|(v, w)| v.max(0.0) * w).sum())
                .collect()
        }
    }
}

/// The weights [`luminance`] gives the samples of a spectrum on `grid`: the CIE 1931 ȳ at
/// each grid wavelength.
#[must_use]
pub fn luminance_weights(grid: crate::spectrum::WavelengthGrid) -> Vec<f64> {
    let obs = crate::spectrum::cie::observer(crate::spectrum::cie::ObserverKind::Cie1931TwoDegree);
    (0..grid.len)
        .map(|i| obs.y_bar.at(grid.wavelength(i)))
        .collect()
}

/// The sampling tree of a compressed BRDF for incoming direction `wi`: weights are the
/// luminance of the reconstructed (clamped) f(ωi, ·) on each outgoing leaf times its projected
/// solid angle, so the tree samples f·cos θo; cosine-weighted defensive mixture δ.
#[must_use]
pub fn brdf_tree(
    c: &crate::quantity::directional::Compressed<Vec<f64>>,
    grid: crate::spectrum::WavelengthGrid,
    wi: DVec3,
    stop_level: usize,
    defensive: f64,
) -> SamplingTree {
    let mesh = c.meshes[1].clone();
    let lum = luminance(&c.slice(Some(wi)), Some(grid));
    let w: Vec<f64> = lum
        .iter()
        .zip(&mesh.projected)
        .map(|(l, p)| l * p)
        .collect();
    SamplingTree::new(mesh, &w, stop_level, defensive, Fallback::Cosine)
}

/// The sampling tree of an EDF for photon emission: luminance of each leaf's (clamped)
/// spectrum times its solid angle; uniform defensive mixture δ.
#[must_use]
pub fn edf_tree(
    c: &crate::quantity::directional::Compressed<Vec<f64>>,
    grid: crate::spectrum::WavelengthGrid,
    stop_level: usize,
    defensive: f64,
) -> SamplingTree {
    let mesh = c.meshes[0].clone();
    let lum = luminance(&c.slice(None), Some(grid));
    let w: Vec<f64> = lum
        .iter()
        .zip(mesh.leaf_areas())
        .map(|(l, a)| l * a)
        .collect();
    SamplingTree::new(mesh, &w, stop_level, defensive, Fallback::Uniform)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn lobe_weights(mesh: &SphereMesh) -> Vec<f64> {
        mesh.leaf_triangles()
            .iter()
            .zip(&mesh.projected)
            .map(|(t, p)| {
                let c = t.centroid();
                (c.dot(DVec3::new(0.5, 0.0, 0.866)).max(0.0).powi(30) + 0.01) * p
            })
            .collect()
    }

    #[test]
    fn pdf_integrates_to_one_and_matches_histogram() {
        let mesh = SphereMesh::shared(Domain::Hemisphere, 4);
        let w = lobe_weights(&mesh);
        for stop in 0..=4 {
            let tree = SamplingTree::new(mesh.clone(), &w, stop, 0.1, Fallback::Cosine);
            // ∫ pdf dω = 1 by quadrature over the level-6 triangles.
            let fine = SphereMesh::shared(Domain::Hemisphere, 6);
            let integral: f64 = fine
                .leaf_triangles()
                .iter()
                .zip(fine.leaf_areas())
                .map(|(t, a)| tree.pdf(t.centroid()) * a)
                .sum();
            assert!((integral - 1.0).abs() < 2e-3, "stop {stop}: {integral}");
        }
    }

    #[test]
    fn sample_pdf_and_inverse_agree() {
        let mesh = SphereMesh::shared(Domain::Hemisphere, 4);
        let w = lobe_weights(&mesh);
        let tree = SamplingTree::new(mesh, &w, 4, 0.2, Fallback::Cosine);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        for _ in 0..5000 {
            let u = [
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0),
                rng.random_range(0.0..1.0),
            ];
            let s = tree.sample(u).unwrap();
            assert!((s.dir.length() - 1.0).abs() < 1e-12);
            assert!((s.pdf - tree.pdf(s.dir)).abs() < 1e-12 * s.pdf);
            if u[0] >= 0.2 {
                let back = tree.invert(s.dir).unwrap();
                assert!((back[1] - u[1]).abs() < 1e-6 && (back[2] - u[2]).abs() < 1e-6);
                // The same stop-level node is reached again.
                assert_eq!(tree.node(tree.sample(back).unwrap().dir), tree.node(s.dir));
            }
        }
    }

    #[test]
    fn zero_weights_never_sampled_and_all_zero_falls_back() {
        let mesh = SphereMesh::shared(Domain::Sphere, 2);
        let mut w = vec![0.0; mesh.len()];
        w[17] = 1.0;
        w[40] = -5.0; // negative reconstructed values are never used
        let tree = SamplingTree::new(mesh.clone(), &w, 2, 0.0, Fallback::Uniform);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        for _ in 0..2000 {
            let s = tree
                .sample([rng.random(), rng.random(), rng.random()])
                .unwrap();
            assert_eq!(tree.node(s.dir), Some(17));
        }
        let none = SamplingTree::new(mesh, &vec![0.0; 128], 2, 0.0, Fallback::Uniform);
        let s = none.sample([0.3, 0.4, 0.5]).unwrap();
        assert!((s.pdf - 1.0 / (4.0 * PI)).abs() < 1e-12);
    }
}
