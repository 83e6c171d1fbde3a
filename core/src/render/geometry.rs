//! Rays, primitives and a bounding volume hierarchy.
//!
//! The BVH is our own: the scenes waverad renders are small (a Cornell box is 30 triangles, an
//! OBJ a few hundred thousand at most), the primitives are a mix of triangles and analytic
//! spheres in f64 (the crates we looked at are f32 triangle-only or bring their own maths
//! types), and a binned-SAH build with a flattened, depth-first node array is short. Each node
//! stores its bounds; the traversal visits the nearer child first and keeps the closest hit.

use glam::DVec3;

/// A ray `o + t·d`.
#[derive(Clone, Copy, Debug)]
pub struct Ray {
    /// Origin.
    pub o: DVec3,
    /// Direction (unit length).
    pub d: DVec3,
}

impl Ray {
    /// The point at parameter `t`.
    #[must_use]
    pub fn at(&self, t: f64) -> DVec3 {
        self.o + self.d * t
    }
}

/// A primitive: a triangle or a sphere, with the index of its shape in the scene.
#[derive(Clone, Copy, Debug)]
pub enum Primitive {
    /// A triangle `a, b, c` (counter-clockwise seen from the side its normal points to).
    Triangle {
        /// Vertices.
        v: [DVec3; 3],
        /// Index of the scene shape it belongs to.
        shape: usize,
    },
    /// A sphere.
    Sphere {
        /// Centre.
        center: DVec3,
        /// Radius.
        radius: f64,
        /// Index of the scene shape.
        shape: usize,
    },
}

/// A ray–surface intersection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter.
    pub t: f64,
    /// Position.
    pub p: DVec3,
    /// Geometric unit normal (outward for spheres, `(b−a)×(c−a)` for triangles).
    pub n: DVec3,
    /// Index of the primitive.
    pub prim: usize,
    /// Index of the scene shape.
    pub shape: usize,
}

impl Primitive {
    /// Axis-aligned bounds.
    #[must_use]
    pub fn bounds(&self) -> Aabb {
        match *self {
            Primitive::Triangle { v, .. } => Aabb {
                min: v[0].min(v[1]).min(v[2]),
                max: v[0].max(v[1]).max(v[2]),
            },
            Primitive::Sphere { center, radius, .. } => Aabb {
                min: center - DVec3::splat(radius),
                max: center + DVec3::splat(radius),
            },
        }
    }

    /// Surface area.
    #[must_use]
    pub fn area(&self) -> f64 {
        match *self {
            Primitive::Triangle { v, .. } => 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length(),
            Primitive::Sphere { radius, .. } => 4.0 * std::f64::consts::PI * radius * radius,
        }
    }

    /// The scene shape.
    #[must_use]
    pub fn shape(&self) -> usize {
        match *self {
            Primitive::Triangle { shape, .. } | Primitive::Sphere { shape, .. } => shape,
        }
    }

    /// The nearest intersection with `t` in `(t_min, t_max)`.
    #[must_use]
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<(f64, DVec3)> {
        match *self {
            Primitive::Triangle { v, .. } => {
                // Möller–Trumbore.
                let e1 = v[1] - v[0];
                let e2 = v[2] - v[0];
                let pv = ray.d.cross(e2);
                let det = e1.dot(pv);
                if det.abs() < 1e-300 {
                    return None;
                }
                let inv = 1.0 / det;
                let tv = ray.o - v[0];
                let u = tv.dot(pv) * inv;
                if !(0.0..=1.0).contains(&u) {
                    return None;
                }
                let qv = tv.cross(e1);
                let w = ray.d.dot(qv) * inv;
                if w < 0.0 || u + w > 1.0 {
                    return None;
                }
                let t = e2.dot(qv) * inv;
                (t > t_min && t < t_max).then(|| (t, e1.cross(e2).normalize()))
            }
            Primitive::Sphere { center, radius, .. } => {
                let oc = ray.o - center;
                let b = oc.dot(ray.d);
                // Numerically stable discriminant (Hearn and Baker / Ray Tracing Gems ch. 7).
                let f = oc - b * ray.d;
                let disc = radius * radius - f.length_squared();
                if disc < 0.0 {
                    return None;
                }
                let c = oc.length_squared() - radius * radius;
                let q = -b - b.signum() * disc.sqrt();
                let (mut t0, mut t1) = if q == 0.0 { (0.0, 0.0) } else { (c / q, q) };
                if t0 > t1 {
                    std::mem::swap(&mut t0, &mut t1);
                }
                let t = if t0 > t_min && t0 < t_max {
                    t0
                } else if t1 > t_min && t1 < t_max {
                    t1
                } else {
                    return None;
                };
                Some((t, (ray.at(t) - center) / radius))
            }
        }
    }
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Minimum corner.
    pub min: DVec3,
    /// Maximum corner.
    pub max: DVec3,
}

impl Aabb {
    /// The empty box.
    pub const EMPTY: Aabb = Aabb {
        min: DVec3::splat(f64::INFINITY),
        max: DVec3::splat(f64::NEG_INFINITY),
    };

    /// The union.
    #[must_use]
    pub fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// Half the surface area (enough for SAH ratios).
    #[must_use]
    pub fn half_area(&self) -> f64 {
        let e = (self.max - self.min).max(DVec3::ZERO);
        e.x * e.y + e.y * e.z + e.z * e.x
    }

    /// The centre.
    #[must_use]
    pub fn center(&self) -> DVec3 {
        0.5 * (self.min + self.max)
    }

    /// Slab test against a ray with precomputed reciprocal direction; the entry distance.
    fn hit(&self, o: DVec3, inv_d: DVec3, t_max: f64) -> Option<f64> {
        let t0 = (self.min - o) * inv_d;
        let t1 = (self.max - o) * inv_d;
        let tmin = t0.min(t1).max_element().max(0.0);
        let tmax = t0.max(t1).min_element().min(t_max);
        (tmin <= tmax).then_some(tmin)
    }
}

#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    /// Leaf: first primitive index; interior: index of the second child (the first child
    /// follows the node).
    offset: u32,
    /// Leaf: primitive count (> 0); interior: 0.
    count: u16,
    axis: u8,
}

/// A bounding volume hierarchy over primitives.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    prims: Vec<Primitive>,
}

const BINS: usize = 12;
const LEAF_MAX: usize = 4;

impl Bvh {
    /// Builds the hierarchy (binned surface area heuristic).
    #[must_use]
    pub fn build(prims: Vec<Primitive>) -> Bvh {
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * prims.len().max(1)),
            prims: Vec::new(),
        };
        if prims.is_empty() {
            return bvh;
        }
        let mut items: Vec<(Aabb, DVec3, usize)> = prims
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let b = p.bounds();
                (b, b.center(), i)
            })
            .collect();
        let mut order = Vec::with_capacity(prims.len());
        bvh.build_node(&mut items, &mut order);
        bvh.prims = order.into_iter().map(|i| prims[i]).collect();
        bvh
    }

    fn build_node(&mut self, items: &mut [(Aabb, DVec3, usize)], order: &mut Vec<usize>) {
        let bounds = items.iter().fold(Aabb::EMPTY, |a, it| a.union(it.0));
        let me = self.nodes.len();
        self.nodes.push(Node {
            bounds,
            offset: 0,
            count: 0,
            axis: 0,
        });
        let leaf = |s: &mut Bvh, items: &[(Aabb, DVec3, usize)], order: &mut Vec<usize>| {
            s.nodes[me].offset = order.len() as u32;
            s.nodes[me].count = items.len() as u16;
            order.extend(items.iter().map(|it| it.2));
        };
        if items.len() <= LEAF_MAX {
            leaf(self, items, order);
            return;
        }
        let cb = items.iter().fold(Aabb::EMPTY, |a, it| Aabb {
            min: a.min.min(it.1),
            max: a.max.max(it.1),
        });
        let ext = cb.max - cb.min;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        if ext[axis] <= 0.0 {
            // All centroids coincide: split in the middle of the list.
            if items.len() > u16::MAX as usize / 2 || items.len() > 2 * LEAF_MAX {
                let mid = items.len() / 2;
                self.split_children(me, axis, items, mid, order);
            } else {
                leaf(self, items, order);
            }
            return;
        }
        let bin_of = |c: DVec3| {
            (((c[axis] - cb.min[axis]) / ext[axis] * BINS as f64) as usize).min(BINS - 1)
        };
        let mut bins = [(Aabb::EMPTY, 0usize); BINS];
        for it in items.iter() {
            let b = &mut bins[bin_of(it.1)];
            b.0 = b.0.union(it.0);
            b.1 += 1;
        }
        // Sweep from both sides for the SAH cost of each of the BINS − 1 planes.
        let mut right = [(0.0f64, 0usize); BINS];
        let (mut acc, mut cnt) = (Aabb::EMPTY, 0);
        for i in (1..BINS).rev() {
            acc = acc.union(bins[i].0);
            cnt += bins[i].1;
            right[i] = (acc.half_area(), cnt);
        }
        let (mut best, mut best_cost) = (0, f64::INFINITY);
        let (mut acc, mut cnt) = (Aabb::EMPTY, 0);
        for i in 0..BINS - 1 {
            acc = acc.union(bins[i].0);
            cnt += bins[i].1;
            let (ra, rc) = right[i + 1];
            if cnt == 0 || rc == 0 {
                continue;
            }
            let cost = acc.half_area() * cnt as f64 + ra * rc as f64;
            if cost < best_cost {
                best_cost = cost;
                best = i;
            }
        }
        let leaf_cost = bounds.half_area() * items.len() as f64;
        if best_cost >= leaf_cost && items.len() <= 2 * LEAF_MAX {
            leaf(self, items, order);
            return;
        }
        let mut mid = 0;
        for i in 0..items.len() {
            if bin_of(items[i].1) <= best {
                items.swap(i, mid);
                mid += 1;
            }
        }
        if mid == 0 || mid == items.len() {
            mid = items.len() / 2;
        }
        self.split_children(me, axis, items, mid, order);
    }

    fn split_children(
        &mut self,
        me: usize,
        axis: usize,
        items: &mut [(Aabb, DVec3, usize)],
        mid: usize,
        order: &mut Vec<usize>,
    ) {
        let (l, r) = items.split_at_mut(mid);
        self.build_node(l, order);
        self.nodes[me].offset = self.nodes.len() as u32;
        self.nodes[me].axis = axis as u8;
        self.build_node(r, order);
    }

    /// The primitives, in BVH order (a [`Hit::prim`] indexes this).
    #[must_use]
    pub fn primitives(&self) -> &[Primitive] {
        &self.prims
    }

    /// The closest hit with `t` in `(t_min, t_max)`.
    #[must_use]
    pub fn intersect(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<Hit> {
        let mut best: Option<(f64, DVec3, usize)> = None;
        let mut t_far = t_max;
        self.traverse(ray, t_far, |i, p| {
            if let Some((t, n)) = p.intersect(ray, t_min, t_far) {
                t_far = t;
                best = Some((t, n, i));
            }
            t_far
        });
        best.map(|(t, n, i)| Hit {
            t,
            p: ray.at(t),
            n,
            prim: i,
            shape: self.prims[i].shape(),
        })
    }

    /// Whether anything lies on the ray with `t` in `(t_min, t_max)`.
    #[must_use]
    pub fn occluded(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        let mut hit = false;
        self.traverse(ray, t_max, |_, p| {
            if !hit && p.intersect(ray, t_min, t_max).is_some() {
                hit = true;
            }
            if hit { -1.0 } else { t_max }
        });
        hit
    }

    /// Visits candidate primitives; `f` returns the current far distance (negative stops).
    fn traverse<F: FnMut(usize, &Primitive) -> f64>(&self, ray: &Ray, t_max: f64, mut f: F) {
        if self.nodes.is_empty() {
            return;
        }
        let inv_d = ray.d.recip();
        let neg = [inv_d.x < 0.0, inv_d.y < 0.0, inv_d.z < 0.0];
        let mut stack = [0u32; 64];
        let mut sp = 0usize;
        // Deeper trees spill here (allocates only if ever used).
        let mut spill: Vec<u32> = Vec::new();
        let mut node = 0usize;
        let mut far = t_max;
        loop {
            let n = &self.nodes[node];
            if n.bounds.hit(ray.o, inv_d, far).is_some() {
                if n.count > 0 {
                    let start = n.offset as usize;
                    for i in start..start + n.count as usize {
                        far = f(i, &self.prims[i]);
                        if far < 0.0 {
                            return;
                        }
                    }
                } else {
                    // Near child first.
                    let (first, second) = if neg[n.axis as usize] {
                        (n.offset as usize, node + 1)
                    } else {
                        (node + 1, n.offset as usize)
                    };
                    if sp < stack.len() {
                        stack[sp] = second as u32;
                        sp += 1;
                    } else {
                        spill.push(second as u32);
                    }
                    node = first;
                    continue;
                }
            }
            if let Some(n) = spill.pop() {
                node = n as usize;
                continue;
            }
            if sp == 0 {
                return;
            }
            sp -= 1;
            node = stack[sp] as usize;
        }
    }
}

/// A point nudged off a surface with normal `n` to the side of direction `d` (relative to
/// the scene's scale), so that a ray leaving there does not hit the surface again.
#[must_use]
pub fn offset_point(p: DVec3, n: DVec3, d: DVec3) -> DVec3 {
    let eps = 1e-6 * (1.0 + p.abs().max_element());
    if d.dot(n) >= 0.0 {
        p + n * eps
    } else {
        p - n * eps
    }
}

/// A ray leaving `p` along `d`, nudged off the surface (see [`offset_point`]).
#[must_use]
pub fn offset_ray(p: DVec3, n: DVec3, d: DVec3) -> Ray {
    Ray {
        o: offset_point(p, n, d),
        d,
    }
}

/// Triangles of a parallelogram `corner + s·u + t·v` (normal `u × v`).
#[must_use]
pub fn quad_triangles(corner: DVec3, u: DVec3, v: DVec3) -> [[DVec3; 3]; 2] {
    [
        [corner, corner + u, corner + u + v],
        [corner, corner + u + v, corner + v],
    ]
}

/// The twelve triangles of an axis-aligned box, normals outward.
#[must_use]
pub fn box_triangles(min: DVec3, max: DVec3) -> Vec<[DVec3; 3]> {
    let e = max - min;
    let (x, y, z) = (DVec3::X * e.x, DVec3::Y * e.y, DVec3::Z * e.z);
    let faces = [
        (min, z, y),     // −x
        (min + x, y, z), // +x
        (min, x, z),     // −y
        (min + y, z, x), // +y
        (min, y, x),     // −z
        (min + z, x, y), // +z
    ];
    faces
        .iter()
        .flat_map(|&(c, u, v)| quad_triangles(c, u, v))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn random_prims(n: usize, seed: u64) -> Vec<Primitive> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        let mut r = || DVec3::new(rng.random(), rng.random(), rng.random());
        (0..n)
            .map(|i| {
                if i % 5 == 0 {
                    Primitive::Sphere {
                        center: r() * 4.0,
                        radius: 0.05 + 0.2 * r().x,
                        shape: i,
                    }
                } else {
                    let a = r() * 4.0;
                    Primitive::Triangle {
                        v: [a, a + r() * 0.5, a + r() * 0.5],
                        shape: i,
                    }
                }
            })
            .collect()
    }

    /// The BVH finds exactly the closest hit a brute-force loop finds, and agrees on occlusion.
    #[test]
    fn bvh_matches_brute_force() {
        let prims = random_prims(700, 1);
        let bvh = Bvh::build(prims.clone());
        let mut rng = rand_pcg::Pcg64::seed_from_u64(2);
        let mut hits = 0;
        for _ in 0..3000 {
            let o = DVec3::new(rng.random(), rng.random(), rng.random()) * 6.0 - 1.0;
            let d = (DVec3::new(rng.random(), rng.random(), rng.random()) - 0.5).normalize();
            let ray = Ray { o, d };
            let brute = prims
                .iter()
                .filter_map(|p| {
                    p.intersect(&ray, 1e-9, f64::INFINITY)
                        .map(|h| (h.0, p.shape()))
                })
                .min_by(|a, b| a.0.total_cmp(&b.0));
            let got = bvh.intersect(&ray, 1e-9, f64::INFINITY);
            match (brute, got) {
                (None, None) => {}
                (Some((t, s)), Some(h)) => {
                    hits += 1;
                    assert!((t - h.t).abs() < 1e-12, "{t} vs {}", h.t);
                    assert_eq!(s, h.shape);
                    assert!(bvh.occluded(&ray, 1e-9, t * 1.001));
                    assert!(!bvh.occluded(&ray, 1e-9, t * 0.999));
                }
                (b, g) => panic!("brute {b:?} vs bvh {g:?}"),
            }
        }
        assert!(
            hits > 300,
            "only {hits} hits: the test would not exercise the tree"
        );
    }

    #[test]
    fn sphere_and_box_normals_point_outward() {
        let s = Primitive::Sphere {
            center: DVec3::ZERO,
            radius: 2.0,
            shape: 0,
        };
        let ray = Ray {
            o: DVec3::new(0.0, 0.0, 5.0),
            d: -DVec3::Z,
        };
        let (t, n) = s.intersect(&ray, 1e-9, f64::INFINITY).unwrap();
        assert!((t - 3.0).abs() < 1e-12 && (n - DVec3::Z).length() < 1e-12);
        // From inside, the far side.
        let inside = Ray {
            o: DVec3::ZERO,
            d: DVec3::X,
        };
        let (t, n) = s.intersect(&inside, 1e-9, f64::INFINITY).unwrap();
        assert!((t - 2.0).abs() < 1e-12 && (n - DVec3::X).length() < 1e-12);
        let (min, max) = (DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0));
        let c = (min + max) * 0.5;
        for t in box_triangles(min, max) {
            let n = (t[1] - t[0]).cross(t[2] - t[0]);
            let centroid = (t[0] + t[1] + t[2]) / 3.0;
            assert!(n.dot(centroid - c) > 0.0, "inward face {t:?}");
        }
    }
}
