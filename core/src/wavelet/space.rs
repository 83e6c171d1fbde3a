//! Coefficient spaces: what a wavelet transform needs of its coefficients (DESIGN §3.3).
//!
//! A transform only needs its coefficients to form a vector space with an inner product. So
//! the spherical transform is generic over [`CoeffSpace`]: with `f64` coefficients it
//! transforms a monochrome function of direction, with spectra (`Vec<f64>` on a wavelength
//! grid) a spectral function of direction, and with
//! [`SphereCoeffs`](super::sphere::SphereCoeffs) of spectra — itself a coefficient space — a
//! function of two directions (a BRDF or phase function). This module names no other part of
//! the transform: the spherical one is built on it.

/// A real vector space with an inner product, whose elements represent functions.
pub trait CoeffSpace: Clone + Send + Sync {
    /// The zero element of the same shape as `self`.
    #[must_use]
    fn zero_like(&self) -> Self;
    /// `self += a · x`.
    fn axpy(&mut self, a: f64, x: &Self);
    /// `self *= a`.
    fn scale(&mut self, a: f64);
    /// The inner product (the L2 inner product of the represented functions, sample-wise for
    /// spectra and solid-angle weighted for directional functions).
    fn dot(&self, other: &Self) -> f64;
    /// The norm induced by [`CoeffSpace::dot`].
    fn norm(&self) -> f64 {
        self.dot(self).sqrt()
    }
    /// |max − min| of the represented function's values (0 for a scalar): the `d` of the
    /// adaptive thresholds ε·d (DESIGN §3.4).
    fn range(&self) -> f64;
    /// (min, max) of the represented function's values.
    fn extrema(&self) -> (f64, f64);

    /// Applies the Householder reflection `y ← y − k·v·(vᵀy)` across four elements in place
    /// (the per-parent step of the spherical transform). The default allocates one
    /// temporary; implementations override it to work element by element.
    fn reflect4(ys: &mut [Self], v: [f64; 4], k: f64) {
        let mut t = ys[0].zero_like();
        for (c, y) in ys.iter().enumerate() {
            t.axpy(v[c], y);
        }
        for (c, y) in ys.iter_mut().enumerate() {
            y.axpy(-k * v[c], &t);
        }
    }

    /// An empty placeholder (cheap to create) used when moving values out of a vector.
    #[must_use]
    fn placeholder() -> Self;
}

impl CoeffSpace for f64 {
    fn zero_like(&self) -> f64 {
        0.0
    }
    fn axpy(&mut self, a: f64, x: &f64) {
        *self += a * x;
    }
    fn scale(&mut self, a: f64) {
        *self *= a;
    }
    fn dot(&self, o: &f64) -> f64 {
        self * o
    }
    fn range(&self) -> f64 {
        0.0
    }
    fn extrema(&self) -> (f64, f64) {
        (*self, *self)
    }
    fn reflect4(ys: &mut [f64], v: [f64; 4], k: f64) {
        let t = v[0] * ys[0] + v[1] * ys[1] + v[2] * ys[2] + v[3] * ys[3];
        for c in 0..4 {
            ys[c] -= k * v[c] * t;
        }
    }
    fn placeholder() -> f64 {
        0.0
    }
}

impl CoeffSpace for Vec<f64> {
    fn zero_like(&self) -> Self {
        vec![0.0; self.len()]
    }
    fn axpy(&mut self, a: f64, x: &Self) {
        for (s, v) in self.iter_mut().zip(x) {
            *s += a * v;
        }
    }
    fn scale(&mut self, a: f64) {
        for s in self.iter_mut() {
            *s *= a;
        }
    }
    fn dot(&self, o: &Self) -> f64 {
        self.iter().zip(o).map(|(a, b)| a * b).sum()
    }
    fn range(&self) -> f64 {
        let (lo, hi) = self.extrema();
        hi - lo
    }
    fn extrema(&self) -> (f64, f64) {
        self.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }
    fn reflect4(ys: &mut [Vec<f64>], v: [f64; 4], k: f64) {
        let [a, b, c, d] = ys else {
            panic!("reflect4 takes four elements")
        };
        for i in 0..a.len() {
            let t = v[0] * a[i] + v[1] * b[i] + v[2] * c[i] + v[3] * d[i];
            a[i] -= k * v[0] * t;
            b[i] -= k * v[1] * t;
            c[i] -= k * v[2] * t;
            d[i] -= k * v[3] * t;
        }
    }
    fn placeholder() -> Vec<f64> {
        Vec::new()
    }
}
