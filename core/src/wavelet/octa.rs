//! The octahedral subdivision of the sphere (DESIGN §2).
//!
//! Level 0 is the octahedron inscribed in the unit sphere: 8 spherical triangles, one per
//! octant. Each triangle splits into 4 by the midpoints of its edges pushed onto the sphere.
//!
//! **Triangle ids.** A triangle is a [`TriId`] `{ level, index }`. At level 0 the index is the
//! octant number `b = [x<0] + 2·[y<0] + 4·[z<0]` (so the upper hemisphere is 0..4). The children
//! of index `i` at level `l` are `4i + c` at level `l + 1`, `c` = 0, 1, 2 for the corner
//! triangles at vertices 0, 1, 2 of the parent and 3 for the middle one; so the index of a
//! level-`L` triangle is `b·4^L` plus its path digits. Vertices are kept counter-clockwise seen
//! from outside: a parent `(v0, v1, v2)` with edge midpoints `m01, m12, m20` has children
//! `(v0, m01, m20)`, `(m01, v1, m12)`, `(m20, m12, v2)` and `(m12, m20, m01)`.
//!
//! A direction exactly on an edge or vertex belongs to exactly one triangle at every level:
//! level 0 decides by the sign bits (so `-0.0` counts as negative), and each descent tests the
//! three inner edges with `>` for the corner children, so ties go to the middle child.

use glam::DVec3;

/// The directional domain of a quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Domain {
    /// The whole sphere (8 base triangles): EDFs, phase functions.
    Sphere,
    /// The upper hemisphere z ≥ 0 (4 base triangles): reflection.
    Hemisphere,
}

impl Domain {
    /// The direction of `u ∈ [0, 1)²` under the uniform (solid-angle) measure of the domain.
    #[must_use]
    pub fn sample_uniform(self, u: [f64; 2]) -> DVec3 {
        let z = match self {
            Domain::Sphere => 1.0 - 2.0 * u[0],
            Domain::Hemisphere => 1.0 - u[0],
        };
        let r = (1.0 - z * z).max(0.0).sqrt();
        let phi = std::f64::consts::TAU * u[1];
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    /// Number of level-0 triangles.
    #[must_use]
    pub fn base_count(self) -> usize {
        match self {
            Domain::Sphere => 8,
            Domain::Hemisphere => 4,
        }
    }

    /// Number of triangles at `level`.
    #[must_use]
    pub fn count(self, level: usize) -> usize {
        self.base_count() << (2 * level)
    }

    /// Total solid angle (4π or 2π).
    #[must_use]
    pub fn solid_angle(self) -> f64 {
        match self {
            Domain::Sphere => 4.0 * std::f64::consts::PI,
            Domain::Hemisphere => 2.0 * std::f64::consts::PI,
        }
    }

    /// Whether a direction belongs to the domain (the hemisphere takes z = +0.0, not −0.0).
    #[must_use]
    pub fn contains(self, d: DVec3) -> bool {
        match self {
            Domain::Sphere => true,
            Domain::Hemisphere => !d.z.is_sign_negative(),
        }
    }
}

/// A triangle of the subdivision.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct TriId {
    /// Subdivision level (0 = octahedron).
    pub level: u8,
    /// Index within the level (see the module doc).
    pub index: u32,
}

impl TriId {
    /// The parent (None at level 0).
    #[must_use]
    pub fn parent(self) -> Option<TriId> {
        (self.level > 0).then(|| TriId {
            level: self.level - 1,
            index: self.index >> 2,
        })
    }

    /// The child `c` (0..4).
    #[must_use]
    pub fn child(self, c: u32) -> TriId {
        TriId {
            level: self.level + 1,
            index: self.index * 4 + c,
        }
    }

    /// The level-0 ancestor's octant number.
    #[must_use]
    pub fn base(self) -> u32 {
        self.index >> (2 * self.level as u32)
    }
}

/// A spherical triangle given by its three unit vertices (counter-clockwise from outside).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphericalTriangle {
    /// The vertices.
    pub v: [DVec3; 3],
}

/// Solid angle of the spherical triangle (a, b, c) by the formula of Van Oosterom and
/// Strackee (1983): tan(Ω/2) = |a·(b×c)| / (1 + a·b + b·c + c·a).
#[must_use]
pub fn solid_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let num = a.dot(b.cross(c)).abs();
    let den = 1.0 + a.dot(b) + b.dot(c) + c.dot(a);
    2.0 * num.atan2(den)
}

impl SphericalTriangle {
    /// Exact solid angle in sr.
    #[must_use]
    pub fn solid_angle(&self) -> f64 {
        solid_angle(self.v[0], self.v[1], self.v[2])
    }

    /// Projected solid angle ∫_T |cos θ| dω in sr (θ from +z), exactly, by Lambert's
    /// polygon formula ½ |Σ_edges γ_e (n_e · z)| with γ_e the arc length of an edge and n_e the
    /// unit normal of its great-circle plane. Every triangle of the subdivision lies in one
    /// octant, so cos θ has one sign over it.
    #[must_use]
    pub fn projected_solid_angle(&self) -> f64 {
        let mut s = 0.0;
        for i in 0..3 {
            let (a, b) = (self.v[i], self.v[(i + 1) % 3]);
            let n = a.cross(b);
            let len = n.length();
            if len == 0.0 {
                continue;
            }
            let gamma = len.atan2(a.dot(b));
            s += gamma * n.z / len;
        }
        0.5 * s.abs()
    }

    /// Edge midpoints pushed onto the sphere: (m01, m12, m20).
    #[must_use]
    pub fn midpoints(&self) -> [DVec3; 3] {
        let [a, b, c] = self.v;
        [
            (a + b).normalize(),
            (b + c).normalize(),
            (c + a).normalize(),
        ]
    }

    /// The four children in id order (see the module doc).
    #[must_use]
    pub fn children(&self) -> [SphericalTriangle; 4] {
        let [a, b, c] = self.v;
        let [m01, m12, m20] = self.midpoints();
        [
            SphericalTriangle { v: [a, m01, m20] },
            SphericalTriangle { v: [m01, b, m12] },
            SphericalTriangle { v: [m20, m12, c] },
            SphericalTriangle { v: [m12, m20, m01] },
        ]
    }

    /// The centroid direction (normalised vertex mean).
    #[must_use]
    pub fn centroid(&self) -> DVec3 {
        (self.v[0] + self.v[1] + self.v[2]).normalize()
    }

    /// Whether `d` lies inside or on the boundary (within `eps` of each edge plane).
    #[must_use]
    pub fn contains(&self, d: DVec3, eps: f64) -> bool {
        (0..3).all(|i| self.v[i].cross(self.v[(i + 1) % 3]).dot(d) >= -eps)
    }

    /// A uniformly distributed direction inside the triangle from `u` ∈ [0,1)², by Arvo's
    /// (1995) area-preserving map; the density is 1 / [`SphericalTriangle::solid_angle`].
    ///
    /// ```
    /// use waverad::wavelet::octa::{Domain, TriId, triangle};
    /// let t = triangle(Domain::Sphere, TriId { level: 3, index: 100 });
    /// let d = t.sample_uniform([0.3, 0.7]);
    /// assert!(t.contains(d, 1e-12));
    /// let u = t.invert_sample(d);
    /// assert!((u[0] - 0.3).abs() < 1e-9 && (u[1] - 0.7).abs() < 1e-9);
    /// ```
    #[must_use]
    pub fn sample_uniform(&self, u: [f64; 2]) -> DVec3 {
        ArvoTriangle::new(self).sample(u)
    }

    /// The `u` that [`SphericalTriangle::sample_uniform`] maps to `d` (for `d` inside).
    #[must_use]
    pub fn invert_sample(&self, d: DVec3) -> [f64; 2] {
        let [a, b, c] = self.v;
        let area = self.solid_angle();
        // Ĉ: where the great circle through b and d meets the arc a–c.
        let n_bd = b.cross(d);
        let n_ac = a.cross(c);
        let mut c_hat = n_bd.cross(n_ac);
        if c_hat.length_squared() < 1e-300 {
            return [0.0, 0.0];
        }
        c_hat = c_hat.normalize();
        if c_hat.dot(a + c) < 0.0 {
            c_hat = -c_hat;
        }
        let u0 = solid_angle(a, b, c_hat) / area;
        let den = 1.0 - c_hat.dot(b);
        let u1 = if den <= 0.0 {
            0.0
        } else {
            (1.0 - d.dot(b)) / den
        };
        [u0.clamp(0.0, 1.0), u1.clamp(0.0, 1.0)]
    }
}

/// A spherical triangle with the per-triangle constants of Arvo's map precomputed, for
/// samplers that draw many directions from the same triangles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArvoTriangle {
    a: DVec3,
    b: DVec3,
    c_perp: DVec3,
    area: f64,
    alpha: f64,
    sin_alpha: f64,
    cos_alpha: f64,
    cos_c: f64,
}

impl ArvoTriangle {
    /// Precomputes the constants of `t`.
    #[must_use]
    pub fn new(t: &SphericalTriangle) -> ArvoTriangle {
        let [a, b, c] = t.v;
        let alpha = vertex_angle(a, b, c);
        ArvoTriangle {
            a,
            b,
            c_perp: orthonormal_part(c, a),
            area: t.solid_angle(),
            alpha,
            sin_alpha: alpha.sin(),
            cos_alpha: alpha.cos(),
            cos_c: a.dot(b),
        }
    }

    /// The solid angle.
    #[must_use]
    pub fn solid_angle(&self) -> f64 {
        self.area
    }

    /// Arvo's (1995) area-preserving map of `u` ∈ [0,1)² into the triangle.
    #[must_use]
    pub fn sample(&self, u: [f64; 2]) -> DVec3 {
        let (a, b) = (self.a, self.b);
        let sub = u[0] * self.area;
        let (s, t) = (sub - self.alpha).sin_cos();
        let uu = t - self.cos_alpha;
        let vv = s + self.sin_alpha * self.cos_c;
        let q = ((vv * t - uu * s) * self.cos_alpha - vv) / ((vv * s + uu * t) * self.sin_alpha);
        let q = q.clamp(-1.0, 1.0);
        let c_hat = q * a + (1.0 - q * q).max(0.0).sqrt() * self.c_perp;
        let z = 1.0 - u[1] * (1.0 - c_hat.dot(b));
        let z = z.clamp(-1.0, 1.0);
        (z * b + (1.0 - z * z).max(0.0).sqrt() * orthonormal_part(c_hat, b)).normalize()
    }
}

/// The interior angle at vertex `a` of the spherical triangle (a, b, c).
fn vertex_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let nb = a.cross(b);
    let nc = a.cross(c);
    nb.cross(nc).length().atan2(nb.dot(nc))
}

/// The unit vector along the part of `x` orthogonal to unit `n`.
fn orthonormal_part(x: DVec3, n: DVec3) -> DVec3 {
    let p = x - x.dot(n) * n;
    let l = p.length();
    if l > 0.0 { p / l } else { DVec3::ZERO }
}

/// Midpoint stratification of a triangle: k×k points of the unit square through Arvo's
/// area-preserving map; their mean is the quadrature of the triangle average (error O(h²)
/// for smooth integrands, h the sub-cell size).
#[must_use]
pub fn stratified_points(t: &SphericalTriangle, k: usize) -> Vec<DVec3> {
    let mut out = Vec::with_capacity(k * k);
    for a in 0..k {
        for b in 0..k {
            out.push(t.sample_uniform([(a as f64 + 0.5) / k as f64, (b as f64 + 0.5) / k as f64]));
        }
    }
    out
}

/// The level-0 triangle of octant `b` (bit 0: x < 0, bit 1: y < 0, bit 2: z < 0).
#[must_use]
pub fn base_triangle(b: u32) -> SphericalTriangle {
    let sx = if b & 1 != 0 { -1.0 } else { 1.0 };
    let sy = if b & 2 != 0 { -1.0 } else { 1.0 };
    let sz = if b & 4 != 0 { -1.0 } else { 1.0 };
    let (x, y, z) = (DVec3::X * sx, DVec3::Y * sy, DVec3::Z * sz);
    // (x, y, z) is counter-clockwise from outside iff sx·sy·sz > 0.
    if sx * sy * sz > 0.0 {
        SphericalTriangle { v: [x, y, z] }
    } else {
        SphericalTriangle { v: [y, x, z] }
    }
}

/// The octant of a direction (sign bits; −0.0 counts as negative).
#[must_use]
pub fn octant(d: DVec3) -> u32 {
    (d.x.is_sign_negative() as u32)
        | ((d.y.is_sign_negative() as u32) << 1)
        | ((d.z.is_sign_negative() as u32) << 2)
}

/// The triangle with id `id`, built by descending from its octant (O(level)).
///
/// # Panics
/// If the index is out of range for the domain and level.
#[must_use]
pub fn triangle(domain: Domain, id: TriId) -> SphericalTriangle {
    assert!(
        (id.index as usize) < domain.count(id.level as usize),
        "triangle index {} out of range at level {}",
        id.index,
        id.level
    );
    let mut t = base_triangle(id.base());
    for l in (0..id.level as u32).rev() {
        let c = (id.index >> (2 * l)) & 3;
        t = t.children()[c as usize];
    }
    t
}

/// Which child of `t` contains `d` (ties on inner edges go to the middle child).
#[inline]
#[must_use]
pub fn child_containing(t: &SphericalTriangle, d: DVec3) -> (u32, SphericalTriangle) {
    let kids = t.children();
    let [m01, m12, m20] = [kids[3].v[2], kids[3].v[0], kids[3].v[1]];
    // Corner child 0 lies strictly inside its inner edge m01→m20, etc.
    if m01.cross(m20).dot(d) > 0.0 {
        (0, kids[0])
    } else if m12.cross(m01).dot(d) > 0.0 {
        (1, kids[1])
    } else if m20.cross(m12).dot(d) > 0.0 {
        (2, kids[2])
    } else {
        (3, kids[3])
    }
}

/// The triangle containing `d` at `level` (O(level)); `None` when `d` is outside the domain
/// or not finite. `d` need not be normalised.
#[must_use]
pub fn locate(domain: Domain, d: DVec3, level: usize) -> Option<TriId> {
    if !d.is_finite() || d == DVec3::ZERO || !domain.contains(d) {
        return None;
    }
    let b = octant(d);
    let mut t = base_triangle(b);
    let mut index = b;
    for _ in 0..level {
        let (c, child) = child_containing(&t, d);
        index = index * 4 + c;
        t = child;
    }
    Some(TriId {
        level: level as u8,
        index,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_dir(rng: &mut impl rand::Rng) -> DVec3 {
        let z: f64 = rng.random_range(-1.0..1.0);
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let r = (1.0 - z * z).sqrt();
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    }

    fn all(domain: Domain, level: usize) -> Vec<SphericalTriangle> {
        let mut tris: Vec<SphericalTriangle> =
            (0..domain.base_count() as u32).map(base_triangle).collect();
        for _ in 0..level {
            tris = tris.iter().flat_map(|t| t.children()).collect();
        }
        tris
    }

    #[test]
    fn solid_angles_sum_exactly() {
        for domain in [Domain::Sphere, Domain::Hemisphere] {
            for level in 0..=7 {
                let tris = all(domain, level);
                assert_eq!(tris.len(), domain.count(level));
                let sum: f64 = tris.iter().map(|t| t.solid_angle()).sum();
                assert!(
                    (sum - domain.solid_angle()).abs() < 1e-12,
                    "{domain:?} L{level}: {sum}"
                );
                if domain == Domain::Hemisphere {
                    let p: f64 = tris.iter().map(|t| t.projected_solid_angle()).sum();
                    assert!((p - std::f64::consts::PI).abs() < 1e-12, "L{level}: {p}");
                }
            }
        }
    }

    #[test]
    fn levels_up_to_ten_by_descent() {
        // Levels 8..10 are too many to enumerate here; the ids built by descent partition
        // their level-0 ancestor: sum the solid angles of all children of one level-9 parent.
        for level in [8usize, 9, 10] {
            let id = TriId {
                level: level as u8,
                index: 12345,
            };
            let parent = triangle(Domain::Sphere, id.parent().unwrap());
            let kids: f64 = (0..4)
                .map(|c| triangle(Domain::Sphere, id.parent().unwrap().child(c)).solid_angle())
                .sum();
            assert!(
                (kids - parent.solid_angle()).abs() < 1e-15 * 4f64.powi(level as i32),
                "L{level}"
            );
            let c = triangle(Domain::Sphere, id).centroid();
            assert_eq!(locate(Domain::Sphere, c, level), Some(id));
        }
    }

    #[test]
    fn locate_agrees_with_brute_force() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        for level in [0usize, 1, 2, 3, 4, 5] {
            let tris = all(Domain::Sphere, level);
            let n = if level <= 3 { 200_000 } else { 20_000 };
            for _ in 0..n {
                let d = random_dir(&mut rng);
                let id = locate(Domain::Sphere, d, level).unwrap();
                // The located triangle contains d, and it is the only one that contains it
                // strictly (random points are almost surely interior).
                assert!(tris[id.index as usize].contains(d, 1e-12));
                let strict: Vec<usize> = (0..tris.len())
                    .filter(|&i| tris[i].contains(d, -1e-12))
                    .collect();
                if strict.len() == 1 {
                    assert_eq!(strict[0], id.index as usize);
                }
            }
        }
        // 10^6 random directions at level 6: the located triangle contains each of them.
        let tris = all(Domain::Sphere, 6);
        for _ in 0..1_000_000 {
            let d = random_dir(&mut rng);
            let id = locate(Domain::Sphere, d, 6).unwrap();
            assert!(tris[id.index as usize].contains(d, 1e-12));
        }
    }

    #[test]
    fn locate_on_edges_vertices_poles_and_signed_zeros() {
        let tris = all(Domain::Sphere, 4);
        let mut special = vec![
            DVec3::X,
            -DVec3::X,
            DVec3::Y,
            -DVec3::Y,
            DVec3::Z,
            -DVec3::Z,
            DVec3::new(0.0, -0.0, 1.0),
            DVec3::new(-0.0, 1.0, -0.0),
            DVec3::new(-0.0, -0.0, 1.0),
            DVec3::new(1.0, 1.0, 0.0).normalize(),
            DVec3::new(1.0, -0.0, 1.0).normalize(),
        ];
        // Every vertex and edge midpoint of the level-4 mesh.
        for t in &tris {
            special.extend(t.v);
            special.extend(t.midpoints());
        }
        for d in special {
            for level in 0..=4 {
                let id = locate(Domain::Sphere, d, level).unwrap();
                assert!(
                    triangle(Domain::Sphere, id).contains(d, 1e-12),
                    "{d:?} L{level}"
                );
            }
        }
        assert_eq!(
            locate(Domain::Hemisphere, DVec3::new(0.0, 0.0, -1.0), 2),
            None
        );
        assert!(locate(Domain::Hemisphere, DVec3::new(1.0, 0.0, 0.0), 2).is_some());
        assert_eq!(
            locate(Domain::Sphere, DVec3::new(f64::NAN, 0.0, 1.0), 2),
            None
        );
        assert_eq!(locate(Domain::Sphere, DVec3::ZERO, 2), None);
    }

    #[test]
    fn arvo_sampling_is_uniform_and_invertible() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(2);
        for level in [0usize, 3, 6, 10] {
            for _ in 0..50 {
                let id = TriId {
                    level: level as u8,
                    index: rng.random_range(0..Domain::Sphere.count(level) as u32),
                };
                let t = triangle(Domain::Sphere, id);
                for _ in 0..20 {
                    let u = [rng.random_range(0.01..0.99), rng.random_range(0.01..0.99)];
                    let d = t.sample_uniform(u);
                    assert!((d.length() - 1.0).abs() < 1e-12);
                    assert!(t.contains(d, 1e-12));
                    let back = t.invert_sample(d);
                    let tol = if level >= 10 { 1e-4 } else { 1e-7 };
                    assert!(
                        (back[0] - u[0]).abs() < tol && (back[1] - u[1]).abs() < tol,
                        "L{level} {u:?} -> {back:?}"
                    );
                }
            }
        }
        // Uniformity: the sub-triangle split of a level-1 triangle receives samples in
        // proportion to solid angle (χ² with 3 dof, p = 0.001 bound 16.27).
        let t = triangle(Domain::Sphere, TriId { level: 1, index: 5 });
        let kids = t.children();
        let mut counts = [0f64; 4];
        let n = 200_000;
        for _ in 0..n {
            let d = t.sample_uniform([rng.random(), rng.random()]);
            counts[child_containing(&t, d).0 as usize] += 1.0;
        }
        let chi2: f64 = (0..4)
            .map(|i| {
                let e = n as f64 * kids[i].solid_angle() / t.solid_angle();
                (counts[i] - e).powi(2) / e
            })
            .sum();
        assert!(chi2 < 16.27, "χ² = {chi2}");
    }
}
