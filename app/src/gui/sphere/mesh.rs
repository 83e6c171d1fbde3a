//! CPU geometry of the sphere view: tessellated lobes and colour-mapped spheres, the
//! subdivision wireframe, reference axes and the incoming-direction gizmo, and picking.

use std::collections::HashMap;

use glam::DVec3;
use waverad::wavelet::octa::{Domain, SphericalTriangle, locate};
use waverad::wavelet::sphere::triangles;

use super::SphereData;

/// One vertex as the shader reads it: position, normal (zero for lines), RGBA colour in
/// [0, 1] (sRGB-encoded, as egui's colours are).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Vertex {
    /// World position.
    pub pos: [f32; 3],
    /// Shading normal (either sign: lighting is two-sided).
    pub normal: [f32; 3],
    /// Colour.
    pub colour: [f32; 4],
}

/// Bytes of one [`Vertex`] in the vertex buffer.
pub(super) const VERTEX_BYTES: u64 = 40;

/// Packs vertices for a vertex buffer (native endianness, 10 f32 each).
pub(super) fn vertex_bytes(v: &[Vertex]) -> Vec<u8> {
    let mut out = Vec::with_capacity(v.len() * VERTEX_BYTES as usize);
    for x in v {
        for f in x.pos.iter().chain(&x.normal).chain(&x.colour) {
            out.extend_from_slice(&f.to_ne_bytes());
        }
    }
    out
}

/// Triangles (a triangle list) and lines (a line list) of one view.
#[derive(Clone, Debug, Default)]
pub(super) struct Geometry {
    /// Triangle-list vertices.
    pub tris: Vec<Vertex>,
    /// Line-list vertices.
    pub lines: Vec<Vertex>,
}

/// Sub-divisions per triangle side so that a patch side spans at most ~3° (level 5 and
/// finer: 1).
pub(super) fn tessellation(level: usize) -> usize {
    1 << 5usize.saturating_sub(level)
}

/// The unit point of barycentric grid position (i, j) of `n` steps in `t`.
fn grid_point(t: &SphericalTriangle, n: usize, i: usize, j: usize) -> DVec3 {
    let k = n - i - j;
    (t.v[0] * k as f64 + t.v[1] * i as f64 + t.v[2] * j as f64).normalize()
}

fn v3(p: DVec3) -> [f32; 3] {
    p.as_vec3().to_array()
}

/// The surface of per-triangle data: each triangle of `data` (in
/// [`triangles`]`(domain, level)` order) drawn as the patch of the sphere of radius
/// `radius[i]`, tessellated `n` times per side, coloured `colour[i]`; with `walls`, radial
/// quads close the steps between neighbours whose radii differ and, on the hemisphere's
/// rim, the step down to the origin.
pub(super) fn surface(
    domain: Domain,
    level: usize,
    radius: &[f32],
    colour: &[[f32; 4]],
    walls: bool,
) -> Vec<Vertex> {
    let tris = triangles(domain, level);
    let n = tessellation(level);
    let mut out = Vec::with_capacity(tris.len() * n * n * 3);
    // Patches.
    for (idx, t) in tris.iter().enumerate() {
        let r = radius[idx] as f64;
        let c = colour[idx];
        let mut push = |p: DVec3| {
            out.push(Vertex {
                pos: v3(p * r),
                normal: v3(p),
                colour: c,
            })
        };
        for i in 0..n {
            for j in 0..n - i {
                push(grid_point(t, n, i, j));
                push(grid_point(t, n, i + 1, j));
                push(grid_point(t, n, i, j + 1));
                if i + j + 1 < n {
                    push(grid_point(t, n, i + 1, j));
                    push(grid_point(t, n, i + 1, j + 1));
                    push(grid_point(t, n, i, j + 1));
                }
            }
        }
    }
    if !walls {
        return out;
    }
    // Walls: pair each edge with its twin in the neighbour.
    let key = |p: DVec3| (p * 1e6).round().as_i64vec3().to_array();
    let mut edges: HashMap<([i64; 3], [i64; 3]), usize> = HashMap::new();
    for (idx, t) in tris.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (t.v[e], t.v[(e + 1) % 3]);
            let (ka, kb) = (key(a), key(b));
            let k = if ka < kb { (ka, kb) } else { (kb, ka) };
            match edges.remove(&k) {
                Some(other) => wall(&mut out, a, b, n, [idx, other], radius, colour),
                None => {
                    edges.insert(k, idx);
                }
            }
        }
    }
    // What is left has no neighbour: the rim of the hemisphere.
    for ((ka, kb), idx) in edges {
        let a = DVec3::from_array(ka.map(|x| x as f64)).normalize();
        let b = DVec3::from_array(kb.map(|x| x as f64)).normalize();
        let c = colour[idx];
        let r = radius[idx] as f64;
        let nrm = v3(a.cross(b).normalize_or_zero());
        for s in 0..n {
            let p0 = slerp_grid(a, b, n, s);
            let p1 = slerp_grid(a, b, n, s + 1);
            for p in [p0 * r, p1 * r, DVec3::ZERO] {
                out.push(Vertex {
                    pos: v3(p),
                    normal: nrm,
                    colour: c,
                });
            }
        }
    }
    out
}

/// The radius at each corner of each triangle of `domain` at `level`: the solid-angle
/// weighted mean of `radius` over the triangles sharing that vertex (so a surface
/// interpolating them is continuous).
pub(super) fn corner_radii(domain: Domain, level: usize, radius: &[f32]) -> Vec<[f32; 3]> {
    let tris = triangles(domain, level);
    let key = |p: DVec3| (p * 1e6).round().as_i64vec3().to_array();
    let mut sums: HashMap<[i64; 3], (f64, f64)> = HashMap::new();
    for (t, &r) in tris.iter().zip(radius) {
        let a = t.solid_angle();
        for v in t.v {
            let e = sums.entry(key(v)).or_insert((0.0, 0.0));
            e.0 += a * r as f64;
            e.1 += a;
        }
    }
    tris.iter()
        .map(|t| {
            t.v.map(|v| {
                let (s, w) = sums[&key(v)];
                (s / w) as f32
            })
        })
        .collect()
}

/// The smooth surface through `corners` (see [`corner_radii`]): each triangle tessellated
/// `n` times per side, the radius interpolated linearly in the barycentric grid, flat
/// colours per triangle, face normals.
pub(super) fn smooth_surface(
    domain: Domain,
    level: usize,
    corners: &[[f32; 3]],
    colour: &[[f32; 4]],
) -> Vec<Vertex> {
    let tris = triangles(domain, level);
    let n = tessellation(level);
    let mut out = Vec::with_capacity(tris.len() * n * n * 3);
    for (idx, t) in tris.iter().enumerate() {
        let [r0, r1, r2] = corners[idx].map(f64::from);
        let c = colour[idx];
        let at = |i: usize, j: usize| {
            let k = n - i - j;
            grid_point(t, n, i, j) * ((k as f64 * r0 + i as f64 * r1 + j as f64 * r2) / n as f64)
        };
        let mut face = |a: DVec3, b: DVec3, d: DVec3| {
            let nrm = v3((b - a).cross(d - a).normalize_or(a.normalize_or_zero()));
            for p in [a, b, d] {
                out.push(Vertex {
                    pos: v3(p),
                    normal: nrm,
                    colour: c,
                });
            }
        };
        for i in 0..n {
            for j in 0..n - i {
                face(at(i, j), at(i + 1, j), at(i, j + 1));
                if i + j + 1 < n {
                    face(at(i + 1, j), at(i + 1, j + 1), at(i, j + 1));
                }
            }
        }
    }
    out
}

/// The smooth surface's radius in direction `d` (any length): the corner radii of the
/// triangle containing `d` weighted by `d`'s barycentric coordinates in it.
pub(super) fn smooth_radius(
    domain: Domain,
    level: usize,
    corners: &[[f32; 3]],
    d: DVec3,
) -> Option<f64> {
    let id = locate(domain, d, level)?;
    let t = waverad::wavelet::octa::triangle(domain, id);
    let m = glam::DMat3::from_cols(t.v[0], t.v[1], t.v[2]);
    let w = m.inverse() * d;
    let s = w.x + w.y + w.z;
    let w = if s.abs() > 1e-12 {
        w / s
    } else {
        DVec3::splat(1.0 / 3.0)
    };
    let c = corners.get(id.index as usize)?.map(f64::from);
    Some(w.x * c[0] + w.y * c[1] + w.z * c[2])
}

/// Point `s` of `n` steps on the arc a→b, as the patches place their edge points.
fn slerp_grid(a: DVec3, b: DVec3, n: usize, s: usize) -> DVec3 {
    (a * (n - s) as f64 + b * s as f64).normalize()
}

fn wall(
    out: &mut Vec<Vertex>,
    a: DVec3,
    b: DVec3,
    n: usize,
    pair: [usize; 2],
    radius: &[f32],
    colour: &[[f32; 4]],
) {
    let (r0, r1) = (radius[pair[0]] as f64, radius[pair[1]] as f64);
    if (r0 - r1).abs() <= 1e-6 * r0.max(r1) {
        return;
    }
    // The wall takes the colour of the higher patch, a little darker.
    let hi = if r0 > r1 { pair[0] } else { pair[1] };
    let c = colour[hi];
    let c = [c[0] * 0.85, c[1] * 0.85, c[2] * 0.85, c[3]];
    let nrm = v3(a.cross(b).normalize_or_zero());
    for s in 0..n {
        let p0 = slerp_grid(a, b, n, s);
        let p1 = slerp_grid(a, b, n, s + 1);
        for p in [p0 * r0, p1 * r0, p1 * r1, p0 * r0, p1 * r1, p0 * r1] {
            out.push(Vertex {
                pos: v3(p),
                normal: nrm,
                colour: c,
            });
        }
    }
}

/// The value of `data` in direction `d` (any length), `None` outside its domain.
pub(super) fn value_at(data: &SphereData, d: DVec3) -> Option<f32> {
    let id = locate(data.domain, d, data.level)?;
    data.values.get(id.index as usize).copied()
}

/// The wireframe of the subdivision of `domain` at `level`: every edge once, as great arcs
/// of `steps` segments lifted to `radius_at(direction)` (which may see the point from either
/// side of the edge; see [`lobe_radius_across`]).
pub(super) fn wireframe(
    domain: Domain,
    level: usize,
    steps: usize,
    colour: [f32; 4],
    radius_at: impl Fn(DVec3, DVec3) -> f64,
) -> Vec<Vertex> {
    let tris = triangles(domain, level);
    let key = |p: DVec3| (p * 1e6).round().as_i64vec3().to_array();
    let mut seen = std::collections::HashSet::new();
    let mut out = Vec::new();
    for t in &tris {
        for e in 0..3 {
            let (a, b) = (t.v[e], t.v[(e + 1) % 3]);
            let (ka, kb) = (key(a), key(b));
            if !seen.insert(if ka < kb { (ka, kb) } else { (kb, ka) }) {
                continue;
            }
            let across = a.cross(b).normalize_or_zero();
            let pts: Vec<DVec3> = (0..=steps)
                .map(|s| {
                    let p = slerp_grid(a, b, steps, s);
                    p * radius_at(p, across)
                })
                .collect();
            for w in pts.windows(2) {
                for p in w {
                    out.push(Vertex {
                        pos: v3(*p),
                        normal: [0.0; 3],
                        colour,
                    });
                }
            }
        }
    }
    out
}

/// The larger lobe radius on the two sides of an edge at point `p` (`across` the unit
/// normal of the edge's plane), from `radius(direction)`; 0 where neither side is in the
/// domain.
pub(super) fn lobe_radius_across(
    p: DVec3,
    across: DVec3,
    radius: impl Fn(DVec3) -> Option<f64>,
) -> f64 {
    let eps = 1e-5;
    let a = radius(p + across * eps);
    let b = radius(p - across * eps);
    a.into_iter().chain(b).fold(0.0, f64::max)
}

/// A line from `a` to `b`.
pub(super) fn line(out: &mut Vec<Vertex>, a: DVec3, b: DVec3, colour: [f32; 4]) {
    for p in [a, b] {
        out.push(Vertex {
            pos: v3(p),
            normal: [0.0; 3],
            colour,
        });
    }
}

/// The reference frame: x (red), y (green), z (blue) axes of length 1.3 and the circle of
/// the x–y plane.
pub(super) fn axes() -> Vec<Vertex> {
    let mut out = Vec::new();
    let l = 1.3;
    line(&mut out, DVec3::ZERO, DVec3::X * l, [0.85, 0.25, 0.25, 1.0]);
    line(&mut out, DVec3::ZERO, DVec3::Y * l, [0.25, 0.75, 0.3, 1.0]);
    line(&mut out, DVec3::ZERO, DVec3::Z * l, [0.3, 0.45, 0.95, 1.0]);
    let m = 96;
    for k in 0..m {
        let (a0, a1) = (
            k as f64 / m as f64 * std::f64::consts::TAU,
            (k + 1) as f64 / m as f64 * std::f64::consts::TAU,
        );
        line(
            &mut out,
            DVec3::new(a0.cos(), a0.sin(), 0.0),
            DVec3::new(a1.cos(), a1.sin(), 0.0),
            [0.55, 0.55, 0.55, 1.0],
        );
    }
    out
}

/// Radius of the incoming-direction gizmo's handle.
pub(super) const GIZMO_RADIUS: f64 = 1.3;

/// The incoming-direction gizmo's shaft: a line from the origin to the handle and a small
/// cone of lines at its tip.
pub(super) fn gizmo(dir: DVec3) -> Vec<Vertex> {
    let mut out = Vec::new();
    let c = [1.0, 0.8, 0.1, 1.0];
    let tip = dir * GIZMO_RADIUS;
    line(&mut out, DVec3::ZERO, tip, c);
    let (u, v) = dir.any_orthonormal_pair();
    for k in 0..8 {
        let a = k as f64 / 8.0 * std::f64::consts::TAU;
        let base = dir * (GIZMO_RADIUS - 0.12) + (u * a.cos() + v * a.sin()) * 0.05;
        line(&mut out, base, tip, c);
    }
    out
}

/// The first point where `ray` meets the star-shaped solid `{p : |p| ≤ radius(p̂)}` inside
/// the ball of radius `bound`, by marching 512 steps and bisecting; `radius` is `None`
/// outside the domain. Returns the direction of the hit.
pub(super) fn pick_star(
    ray: &super::camera::Ray,
    bound: f64,
    radius: impl Fn(DVec3) -> Option<f64>,
) -> Option<DVec3> {
    let inside = |t: f64| {
        let p = ray.at(t);
        radius(p).is_some_and(|r| p.length() <= r)
    };
    let t0 = ray.hit_sphere(bound).unwrap_or(0.0).max(0.0);
    let b = ray.origin.dot(ray.dir);
    let c = ray.origin.length_squared() - bound * bound;
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let t1 = -b + disc.sqrt();
    let steps = 512;
    let mut prev = t0;
    for k in 1..=steps {
        let t = t0 + (t1 - t0) * k as f64 / steps as f64;
        if inside(t) {
            let (mut lo, mut hi) = (prev, t);
            for _ in 0..30 {
                let mid = 0.5 * (lo + hi);
                if inside(mid) { hi = mid } else { lo = mid }
            }
            let p = ray.at(hi);
            return (p.length() > 0.0).then(|| p.normalize());
        }
        prev = t;
    }
    None
}
