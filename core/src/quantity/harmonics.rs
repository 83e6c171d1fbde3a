//! Real spherical harmonics, and a BRDF in a double spherical-harmonics expansion: the
//! comparison basis of the evaluation benchmark (`bench all`'s `brdf_eval_vs_sh`, DESIGN
//! §3.5). Spherical harmonics are the classic global basis for directional functions (Westin
//! et al. 1992 for BRDFs; Sloan et al. 2002 for precomputed transfer). A BRDF in SH,
//!
//! ```text
//! f(ωi, ωo, λ) ≈ Σ_{k,k'} c_{k k'}(λ) Y_k(ωi) Y_k'(ωo),
//! ```
//!
//! costs `K² · n_λ` multiply-adds per spectrum (K = (L+1)² harmonics of order ≤ L) however
//! sparse the function is, where the wavelet form pays only for the coefficients on two
//! paths. The fit projects the piecewise-constant table (extended by zero below the horizon,
//! so the basis is orthonormal on the whole sphere and Parseval gives every order's error).

use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use rayon::prelude::*;

use super::dense::EvalTiming;
use super::directional::{Compressed, Samples, Tabulated, leaf_samples, stratified_points};
use crate::wavelet::Plan;
use crate::wavelet::sphere::SphereMesh;

/// Real orthonormal spherical harmonics up to order `lmax`, indexed `l² + l + m`
/// (m = −l..=l): `Y_l^m = √2 K_l^m P_l^m(cos θ) cos(mφ)` for m > 0, `√2 K_l^|m| P_l^|m|(cos θ)
/// sin(|m|φ)` for m < 0, `K_l^0 P_l^0(cos θ)` for m = 0, with `K_l^m = √((2l+1)/(4π) ·
/// (l−m)!/(l+m)!)` and the Legendre functions without the Condon–Shortley phase (the real
/// forms of the usual tables: `Y_1^1 = √(3/4π) x`).
#[derive(Clone, Debug)]
pub struct ShBasis {
    lmax: usize,
    /// `√2 K_l^m` (or `K_l^0`), indexed `l(l+1)/2 + m` for m ≥ 0.
    norm: Vec<f64>,
}

impl ShBasis {
    /// The harmonics of order ≤ `lmax`.
    #[must_use]
    pub fn new(lmax: usize) -> ShBasis {
        let mut norm = Vec::with_capacity((lmax + 1) * (lmax + 2) / 2);
        for l in 0..=lmax {
            for m in 0..=l {
                // (l−m)!/(l+m)! as a product, which stays finite for any order used here.
                let ratio: f64 = ((l - m + 1)..=(l + m)).map(|j| 1.0 / j as f64).product();
                let k = ((2 * l + 1) as f64 / (4.0 * std::f64::consts::PI) * ratio).sqrt();
                norm.push(if m == 0 {
                    k
                } else {
                    std::f64::consts::SQRT_2 * k
                });
            }
        }
        ShBasis { lmax, norm }
    }

    /// The highest order.
    #[must_use]
    pub fn lmax(&self) -> usize {
        self.lmax
    }

    /// The number of harmonics, `(lmax + 1)²`.
    #[must_use]
    pub fn len(&self) -> usize {
        (self.lmax + 1) * (self.lmax + 1)
    }

    /// Always false: order 0 has one harmonic.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Every harmonic at the unit direction `d` into `out` ([`ShBasis::len`] values), by the
    /// associated Legendre recurrences in `cos θ = z` and `(x + iy)^m = sin^m θ · e^{imφ}`
    /// (no trigonometric calls).
    ///
    /// # Panics
    /// If `out` is shorter than [`ShBasis::len`].
    pub fn eval(&self, d: DVec3, out: &mut [f64]) {
        let out = &mut out[..self.len()];
        let z = d.z;
        // (x + iy)^m, the sin^m θ e^{imφ} factor.
        let (mut cr, mut ci) = (1.0f64, 0.0f64);
        // P_m^m / sin^m θ = (2m − 1)!!.
        let mut pmm = 1.0;
        for m in 0..=self.lmax {
            if m > 0 {
                pmm *= (2 * m - 1) as f64;
                let r = cr * d.x - ci * d.y;
                ci = cr * d.y + ci * d.x;
                cr = r;
            }
            // Q_l^m = P_l^m / sin^m θ for l = m, m+1, …
            let (mut q2, mut q1) = (0.0, pmm);
            for l in m..=self.lmax {
                let q = if l == m {
                    pmm
                } else if l == m + 1 {
                    z * (2 * m + 1) as f64 * pmm
                } else {
                    ((2 * l - 1) as f64 * z * q1 - (l + m - 1) as f64 * q2) / (l - m) as f64
                };
                if l > m {
                    q2 = q1;
                    q1 = q;
                }
                let n = self.norm[l * (l + 1) / 2 + m] * q;
                let base = l * l + l;
                if m == 0 {
                    out[base] = n;
                } else {
                    out[base + m] = n * cr;
                    out[base - m] = n * ci;
                }
            }
        }
    }
}

/// A BRDF (or any function of two directions, spectral) as a double SH expansion of order
/// ≤ L in each direction: coefficients `c[k_in][k_out][λ]`, f32.
#[derive(Clone, Debug)]
pub struct ShBrdf {
    basis: ShBasis,
    /// Values per evaluation (wavelengths).
    values: usize,
    coeffs: Vec<f32>,
    /// `Σ w f²` of the table the fit came from (the Parseval reference).
    table_energy: f64,
}

/// Scratch of [`ShBrdf::eval`].
#[derive(Clone, Debug)]
pub struct ShScratch {
    yi: Vec<f64>,
    yo: Vec<f64>,
    partial: Vec<f64>,
}

impl ShBrdf {
    /// Projects a two-direction table (leaf averages, extended by zero outside its domains)
    /// onto the harmonics of order ≤ `lmax` in each direction: `c_{kk'} = Σ_{i,o} f_io ·
    /// ∫_{T_i} Y_k · ∫_{T_o} Y_k'`, each triangle integral a 3 × 3 stratified quadrature.
    /// `plan` expands an RGB table's coordinates ([`leaf_samples`]). Parallel over the
    /// outer leaves; `K · n_in · n_out · n_λ` multiply-adds.
    ///
    /// # Panics
    /// If the table does not have two directional spaces.
    #[must_use]
    pub fn fit<S: Samples + crate::wavelet::nested::Compressible>(
        table: &Tabulated<S>,
        plan: Option<&Plan>,
        lmax: usize,
    ) -> ShBrdf {
        assert_eq!(table.meshes.len(), 2, "a function of two directions");
        let basis = ShBasis::new(lmax);
        let k = basis.len();
        let integrals = |mesh: &Arc<SphereMesh>| -> Vec<f64> {
            let mut y = vec![0.0; k];
            let mut out = vec![0.0; mesh.len() * k];
            for ((t, area), row) in mesh
                .leaf_triangles()
                .iter()
                .zip(mesh.leaf_areas())
                .zip(out.chunks_exact_mut(k))
            {
                let pts = stratified_points(t, 3);
                for p in &pts {
                    basis.eval(*p, &mut y);
                    for (r, v) in row.iter_mut().zip(&y) {
                        *r += v * area / pts.len() as f64;
                    }
                }
            }
            out
        };
        let (yi, yo) = (integrals(&table.meshes[0]), integrals(&table.meshes[1]));
        let (n_in, n_out) = (table.meshes[0].len(), table.meshes[1].len());
        let values = plan.map_or_else(
            || table.leaves.first().map_or(1, |l| l.samples().len()),
            Plan::samples,
        );
        let (coeffs, table_energy) = (0..n_in)
            .into_par_iter()
            .fold(
                || (vec![0.0f64; k * k * values], 0.0f64),
                |(mut acc, mut energy), i| {
                    // g[k'][λ] = Σ_o f_io(λ) ∫_{T_o} Y_k'.
                    let mut g = vec![0.0; k * values];
                    let wi = table.meshes[0].leaf_areas()[i];
                    for o in 0..n_out {
                        let f = leaf_samples(table.leaves[i * n_out + o].samples(), plan);
                        let wo = table.meshes[1].leaf_areas()[o];
                        energy += wi * wo * f.iter().map(|v| v * v).sum::<f64>();
                        if f.iter().all(|v| *v == 0.0) {
                            continue;
                        }
                        for (kk, y) in yo[o * k..(o + 1) * k].iter().enumerate() {
                            for (gv, fv) in g[kk * values..(kk + 1) * values].iter_mut().zip(&*f) {
                                *gv += y * fv;
                            }
                        }
                    }
                    for (ki, y) in yi[i * k..(i + 1) * k].iter().enumerate() {
                        for (a, gv) in acc[ki * k * values..(ki + 1) * k * values]
                            .iter_mut()
                            .zip(&g)
                        {
                            *a += y * gv;
                        }
                    }
                    (acc, energy)
                },
            )
            .reduce(
                || (vec![0.0f64; k * k * values], 0.0),
                |(mut a, ea), (b, eb)| {
                    a.iter_mut().zip(&b).for_each(|(x, y)| *x += y);
                    (a, ea + eb)
                },
            );
        ShBrdf {
            basis,
            values,
            coeffs: coeffs.into_iter().map(|c| c as f32).collect(),
            table_energy,
        }
    }

    /// The highest order.
    #[must_use]
    pub fn lmax(&self) -> usize {
        self.basis.lmax
    }

    /// Coefficients stored (`K² · n_λ`).
    #[must_use]
    pub fn coefficients(&self) -> usize {
        self.coeffs.len()
    }

    /// The same expansion cut to order ≤ `l` in both directions.
    ///
    /// # Panics
    /// If `l` exceeds [`ShBrdf::lmax`].
    #[must_use]
    pub fn truncated(&self, l: usize) -> ShBrdf {
        assert!(l <= self.basis.lmax, "order {l} above {}", self.basis.lmax);
        let (k0, k) = (self.basis.len(), (l + 1) * (l + 1));
        let v = self.values;
        let mut coeffs = Vec::with_capacity(k * k * v);
        for ki in 0..k {
            coeffs.extend_from_slice(&self.coeffs[(ki * k0) * v..(ki * k0 + k) * v]);
        }
        ShBrdf {
            basis: ShBasis::new(l),
            values: v,
            coeffs,
            table_energy: self.table_energy,
        }
    }

    /// e(L2) in percent of the expansion cut to order ≤ `l` against the table it was fitted
    /// to, by Parseval on the whole sphere (the harmonics are orthonormal there and the table
    /// is zero outside its domains): `100 · √(1 − Σ_{kept} c² / Σ w f²)`. Exact up to the
    /// quadrature of the projection (it reads the error of the projection, which is below
    /// the error over the table's own domain only by what the expansion puts outside it).
    #[must_use]
    pub fn e_l2_percent(&self, l: usize) -> f64 {
        let (k0, v) = (self.basis.len(), self.values);
        let k = (l + 1) * (l + 1);
        let mut kept = 0.0;
        for ki in 0..k.min(k0) {
            for ko in 0..k.min(k0) {
                let s = &self.coeffs[(ki * k0 + ko) * v..(ki * k0 + ko + 1) * v];
                kept += s.iter().map(|c| f64::from(*c).powi(2)).sum::<f64>();
            }
        }
        if self.table_energy <= 0.0 {
            return 0.0;
        }
        100.0 * (1.0 - kept / self.table_energy).max(0.0).sqrt()
    }

    /// Scratch for [`ShBrdf::eval`].
    #[must_use]
    pub fn scratch(&self) -> ShScratch {
        ShScratch {
            yi: vec![0.0; self.basis.len()],
            yo: vec![0.0; self.basis.len()],
            partial: vec![0.0; self.basis.len() * self.values],
        }
    }

    /// The spectrum at (ωi, ωo) into `out` (the expansion's value, clamped at zero as the
    /// wavelet form's is): `K² · n_λ` multiply-adds, no allocation.
    pub fn eval(&self, wi: DVec3, wo: DVec3, out: &mut [f64], s: &mut ShScratch) {
        let (k, v) = (self.basis.len(), self.values);
        self.basis.eval(wi, &mut s.yi);
        self.basis.eval(wo, &mut s.yo);
        // partial[k'][λ] = Σ_k Y_k(ωi) c[k][k'][λ].
        s.partial.fill(0.0);
        for (ki, y) in s.yi.iter().enumerate() {
            for (p, c) in s
                .partial
                .iter_mut()
                .zip(&self.coeffs[ki * k * v..(ki + 1) * k * v])
            {
                *p += y * f64::from(*c);
            }
        }
        out[..v].fill(0.0);
        for (ko, y) in s.yo.iter().enumerate() {
            for (o, p) in out.iter_mut().zip(&s.partial[ko * v..(ko + 1) * v]) {
                *o += y * p;
            }
        }
        for o in out[..v].iter_mut() {
            *o = o.max(0.0);
        }
    }
}

/// Times `count` evaluations of the compressed BRDF `c` and `count_sh` of the SH expansion
/// `sh` over the same seeded random direction pairs (those of
/// [`super::dense::time_against_dense`]), best of `repeats` alternating runs: the
/// [`EvalTiming`] ratio is compressed / SH (the `dense_us` field holds the SH time).
#[must_use]
pub fn time_against_sh(
    c: &Compressed<Vec<f64>>,
    sh: &ShBrdf,
    count: usize,
    count_sh: usize,
    repeats: usize,
) -> EvalTiming {
    let dirs = super::dense::random_dirs(&c.meshes, count.clamp(1, 1 << 16), 0x2545_F491_4F6C_DD1D);
    let mut s = c.scratch();
    let mut ss = sh.scratch();
    let mut out = vec![0.0; c.value_len()];
    let (mut best_c, mut best_s) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        for i in 0..count {
            c.eval_with_scratch(&dirs[i % dirs.len()], &mut out, &mut s);
            std::hint::black_box(&out);
        }
        best_c = best_c.min(t.elapsed().as_secs_f64() / count.max(1) as f64);
        let t = Instant::now();
        for i in 0..count_sh {
            let d = &dirs[i % dirs.len()];
            sh.eval(d[0], d[1], &mut out, &mut ss);
            std::hint::black_box(&out);
        }
        best_s = best_s.min(t.elapsed().as_secs_f64() / count_sh.max(1) as f64);
    }
    EvalTiming {
        compressed_us: best_c * 1e6,
        dense_us: best_s * 1e6,
        ratio: best_c / best_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantity::directional::QuantityKind;
    use crate::wavelet::octa::Domain;
    use std::f64::consts::PI;

    #[test]
    fn low_orders_match_the_closed_forms() {
        // The real forms of the standard table (e.g. Sloan, "Stupid spherical harmonics
        // tricks", 2008, appendix), l ≤ 2.
        let b = ShBasis::new(2);
        let mut y = vec![0.0; 9];
        for d in [
            DVec3::new(0.3, -0.5, 0.8).normalize(),
            DVec3::new(-0.9, 0.2, -0.1).normalize(),
            DVec3::Z,
        ] {
            b.eval(d, &mut y);
            let (x, yy, z) = (d.x, d.y, d.z);
            let want = [
                0.5 * (1.0 / PI).sqrt(),
                (3.0 / (4.0 * PI)).sqrt() * yy,
                (3.0 / (4.0 * PI)).sqrt() * z,
                (3.0 / (4.0 * PI)).sqrt() * x,
                0.5 * (15.0 / PI).sqrt() * x * yy,
                0.5 * (15.0 / PI).sqrt() * yy * z,
                0.25 * (5.0 / PI).sqrt() * (3.0 * z * z - 1.0),
                0.5 * (15.0 / PI).sqrt() * x * z,
                0.25 * (15.0 / PI).sqrt() * (x * x - yy * yy),
            ];
            for (k, (g, w)) in y.iter().zip(want).enumerate() {
                assert!((g - w).abs() < 1e-12, "{k}: {g} vs {w} at {d}");
            }
        }
    }

    #[test]
    fn harmonics_are_orthonormal_on_the_sphere() {
        // Quadrature over a fine mesh (4 × 4 points per level-5 triangle).
        let b = ShBasis::new(8);
        let k = b.len();
        let mesh = SphereMesh::shared(Domain::Sphere, 5);
        let mut gram = vec![0.0; k * k];
        let mut y = vec![0.0; k];
        for (t, area) in mesh.leaf_triangles().iter().zip(mesh.leaf_areas()) {
            let pts = stratified_points(t, 4);
            for p in &pts {
                b.eval(*p, &mut y);
                let w = area / pts.len() as f64;
                for i in 0..k {
                    for j in 0..k {
                        gram[i * k + j] += w * y[i] * y[j];
                    }
                }
            }
        }
        for i in 0..k {
            for j in 0..k {
                let want = if i == j { 1.0 } else { 0.0 };
                assert!(
                    (gram[i * k + j] - want).abs() < 2e-3,
                    "({i}, {j}): {}",
                    gram[i * k + j]
                );
            }
        }
    }

    #[test]
    fn a_band_limited_function_is_fitted_exactly_and_parseval_reads_its_error() {
        // f(ωi, ωo, λ) = (1 + λ) · Y_1^0(ωi)-like smooth product on the full sphere × sphere:
        // order 1 holds it, so the order-1 expansion evaluates to it and its Parseval error
        // is ~0, while order 0 keeps only the constant.
        let mi = SphereMesh::shared(Domain::Sphere, 2);
        let mo = SphereMesh::shared(Domain::Sphere, 2);
        let f = |wi: DVec3, wo: DVec3, l: usize| {
            (1.0 + l as f64) * (1.0 + 0.5 * wi.z) * (1.0 + 0.3 * wo.x)
        };
        let tri_i = mi.leaf_triangles();
        let tri_o = mo.leaf_triangles();
        let mut leaves = Vec::new();
        for ti in &tri_i {
            for to in &tri_o {
                // Leaf averages by the same quadrature as the fit's.
                let pi = stratified_points(ti, 3);
                let po = stratified_points(to, 3);
                let v: Vec<f64> = (0..2)
                    .map(|l| {
                        pi.iter()
                            .flat_map(|a| po.iter().map(move |b| (a, b)))
                            .map(|(a, b)| f(*a, *b, l))
                            .sum::<f64>()
                            / (pi.len() * po.len()) as f64
                    })
                    .collect();
                leaves.push(v);
            }
        }
        let t = Tabulated {
            kind: QuantityKind::Brdf,
            meshes: vec![mi, mo],
            leaves,
        };
        let sh = ShBrdf::fit(&t, None, 3);
        let one = sh.truncated(1);
        let mut s = one.scratch();
        // Parseval's e(L2) against a direct one: the expansion against the piecewise-constant
        // table on the sphere × sphere, by a finer (4 × 4 per triangle) quadrature. What is
        // left at order 1 is the table's steps, which no smooth basis holds.
        let (mut num, mut den) = (0.0, 0.0);
        let mut v = [0.0; 2];
        let (ai, ao) = (t.meshes[0].leaf_areas(), t.meshes[1].leaf_areas());
        for (i, ti) in tri_i.iter().enumerate() {
            let pi = stratified_points(ti, 4);
            for (o, to) in tri_o.iter().enumerate() {
                let po = stratified_points(to, 4);
                let leaf = &t.leaves[i * tri_o.len() + o];
                let w = ai[i] * ao[o] / (pi.len() * po.len()) as f64;
                for a in &pi {
                    for b in &po {
                        one.eval(*a, *b, &mut v, &mut s);
                        for l in 0..2 {
                            num += w * (v[l] - leaf[l]).powi(2);
                            den += w * leaf[l] * leaf[l];
                        }
                    }
                }
            }
        }
        let direct = 100.0 * (num / den).sqrt();
        let parseval = sh.e_l2_percent(1);
        assert!(direct < 10.0, "{direct}");
        assert!(
            (parseval - direct).abs() < 0.1 * direct,
            "{parseval} vs {direct}"
        );
        assert!(
            sh.e_l2_percent(0) > 3.0 * parseval,
            "{}",
            sh.e_l2_percent(0)
        );
        assert!(sh.e_l2_percent(3) <= parseval);
        let mut out = [0.0; 2];
        for (wi, wo) in [
            (DVec3::Z, DVec3::X),
            (DVec3::new(0.6, 0.0, -0.8), DVec3::new(0.0, -0.6, 0.8)),
        ] {
            one.eval(wi, wo, &mut out, &mut s);
            for (l, o) in out.iter().enumerate() {
                let want = f(wi, wo, l);
                assert!((o - want).abs() < 0.02 * want, "{o} vs {want}");
            }
        }
    }
}
