//! Exact Lorenz–Mie scattering by a homogeneous sphere, after Bohren & Huffman (1983),
//! "Absorption and Scattering of Light by Small Particles", ch. 4 and appendix A, with the
//! truncation and recurrence choices of Wiscombe (1980), "Improved Mie scattering algorithms",
//! Applied Optics 19(9), 1505–1509.
//!
//! Conventions (Bohren & Huffman): time dependence e^{−iωt}, so an absorbing sphere has a
//! relative refractive index m = n + ik with k ≥ 0 (an index given as n − ik is conjugated);
//! size parameter x = 2π r n_medium / λ_vacuum = k_medium r; m is the sphere's index divided by
//! the (real) index of the medium.
//!
//! Algorithm:
//! - number of terms N = ⌊x + 4x^{1/3} + 2⌋ (Wiscombe's criterion);
//! - logarithmic derivative Dₙ(mx) = ψₙ'(mx)/ψₙ(mx) by downward recurrence
//!   D_{n−1} = n/y − 1/(Dₙ + n/y), y = mx, started from D_N computed by its continued fraction
//!   (Lentz 1976), as Wiscombe does (the zero start at max(N, |y|) + 15 of Bohren & Huffman's
//!   BHMIE loses digits when |y| > N: 2e-3 relative in D_N at x = 100, m = 1.33);
//! - Riccati–Bessel ψₙ(x) = x jₙ(x) and χₙ(x) = −x yₙ(x) by upward recurrence
//!   f_{n} = (2n − 1)/x f_{n−1} − f_{n−2} from ψ₋₁ = cos x, ψ₀ = sin x, χ₋₁ = −sin x,
//!   χ₀ = cos x; ξₙ = ψₙ − iχₙ;
//! - aₙ = ((Dₙ/m + n/x)ψₙ − ψₙ₋₁)/((Dₙ/m + n/x)ξₙ − ξₙ₋₁),
//!   bₙ = ((mDₙ + n/x)ψₙ − ψₙ₋₁)/((mDₙ + n/x)ξₙ − ξₙ₋₁);
//! - angular functions π₁ = 1, π₀ = 0, πₙ = ((2n−1)μπₙ₋₁ − nπₙ₋₂)/(n−1), τₙ = nμπₙ − (n+1)πₙ₋₁;
//! - S₁ = Σ (2n+1)/(n(n+1)) (aₙπₙ + bₙτₙ), S₂ = Σ (2n+1)/(n(n+1)) (aₙτₙ + bₙπₙ).
//!
//! Normalisation of the phase function: for unpolarised light the differential scattering
//! cross section is dC_sca/dΩ = (|S₁|² + |S₂|²)/(2k²), and C_sca = Q_sca π r². Dividing,
//! p(μ) = (|S₁|² + |S₂|²) / (2π x² Q_sca), which integrates to 1 over the sphere. With
//! Q_sca = (2/x²) Σ (2n+1)(|aₙ|² + |bₙ|²) summed over the same N terms, the orthogonality of πₙ
//! and τₙ makes this exact for the truncated series too. It is miepython's
//! `i_unpolarized(m, x, mu, norm='one')`.

use std::f64::consts::PI;

use rayon::prelude::*;

use super::Complex64;
use super::angular::AngularTable;

/// The largest modulus of a relative refractive index a Mie solution accepts. Real
/// particles in real media lie far below it (metals in the visible reach about 10); above it,
/// the continued fraction for Dₙ(mx) needs about |m|·x terms.
pub const MAX_RELATIVE_INDEX: f64 = 1000.0;

/// Why a Mie solution could not be computed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MieError {
    /// The size parameter is not a finite number in (0, 1e5].
    #[error("size parameter x = {x} is out of range (expected 0 < x <= 100000)")]
    SizeParameter {
        /// The value given.
        x: f64,
    },
    /// The relative refractive index is not finite, has a non-positive real part, or is larger
    /// in modulus than [`MAX_RELATIVE_INDEX`].
    #[error(
        "relative refractive index {re}{im:+}i is not usable (expected finite, real part > 0, \
         modulus at most 1000)"
    )]
    RefractiveIndex {
        /// Real part.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// The sphere does not scatter (index matched to the medium): no phase function exists.
    #[error("the sphere does not scatter (Q_sca = {q_sca}); is m equal to the medium's index?")]
    NoScattering {
        /// The scattering efficiency found.
        q_sca: f64,
    },
}

/// The two complex scattering amplitudes at one angle (Bohren & Huffman's S₁, S₂;
/// dimensionless, e^{−iωt} convention).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MieAmplitudes {
    /// Perpendicular amplitude S₁ (incident field normal to the scattering plane).
    pub s1: Complex64,
    /// Parallel amplitude S₂ (incident field in the scattering plane).
    pub s2: Complex64,
}

/// A solved Mie problem: the series coefficients aₙ, bₙ of one sphere and its efficiencies.
///
/// See the module documentation for the algorithm, conventions and normalisation.
#[derive(Clone, Debug, PartialEq)]
pub struct MieSolution {
    m: Complex64,
    x: f64,
    a: Vec<Complex64>,
    b: Vec<Complex64>,
    q_ext: f64,
    q_sca: f64,
    q_back: f64,
    g: f64,
}

/// Dₙ(z) = ψₙ'(z)/ψₙ(z) = −n/z + J_{n−1/2}(z)/J_{n+1/2}(z), the Bessel ratio by its continued
/// fraction b₀ − 1/(b₁ − 1/(b₂ − …)), bₖ = (2n + 1 + 2k)/z, evaluated with the modified Lentz
/// algorithm (Lentz 1976, Applied Optics 15(3), 668–671) until a factor is within 1e-15 of 1.
fn log_derivative_cf(n: usize, z: Complex64) -> Complex64 {
    const TINY: f64 = 1e-300;
    let nudge = |v: Complex64| {
        if v.abs() < TINY {
            Complex64::real(TINY)
        } else {
            v
        }
    };
    let b = |k: usize| Complex64::real((2 * n + 1 + 2 * k) as f64) / z;
    let mut f = nudge(b(0));
    let mut c = f;
    let mut dd = Complex64::ZERO;
    // Converges after about |z| terms; the cap only guards against a bug.
    let cap = 100_000usize.saturating_add((z.abs() as usize).saturating_mul(10));
    for k in 1..cap {
        let bk = b(k);
        dd = nudge(bk - dd).recip();
        c = nudge(bk - c.recip());
        let delta = c * dd;
        f = f * delta;
        if (delta - Complex64::ONE).abs() < 1e-15 {
            break;
        }
    }
    f - Complex64::real(n as f64) / z
}

/// Wiscombe's number of terms, ⌊x + 4x^{1/3} + 2⌋ (at least 1).
#[must_use]
pub fn mie_terms(x: f64) -> usize {
    ((x + 4.0 * x.cbrt() + 2.0).floor() as usize).max(1)
}

impl MieSolution {
    /// Solves the series for relative index `m` (either sign convention for the imaginary
    /// part; it is stored as n + ik with k ≥ 0) and size parameter `x`.
    ///
    /// Cost O(N) with N ≈ x + 4x^{1/3} terms; memory 2N complex numbers.
    ///
    /// ```
    /// use waverad::phase::{Complex64, MieSolution};
    ///
    /// // Bohren & Huffman's appendix A sphere: m = 1.55, r = 0.525 µm, λ = 0.6328 µm.
    /// let x = 2.0 * std::f64::consts::PI * 0.525 / 0.6328;
    /// let s = MieSolution::new(Complex64::real(1.55), x).unwrap();
    /// assert!((s.q_ext() - 3.10543).abs() < 1e-5 && (s.q_back() - 2.92534).abs() < 1e-5);
    /// ```
    ///
    /// # Errors
    /// [`MieError::SizeParameter`] unless 0 < x ≤ 1e5; [`MieError::RefractiveIndex`] unless m
    /// is finite with Re m > 0 and |m| ≤ [`MAX_RELATIVE_INDEX`]; [`MieError::NoScattering`] when the sphere scatters nothing
    /// (m = 1).
    pub fn new(m: Complex64, x: f64) -> Result<MieSolution, MieError> {
        if !(x > 0.0 && x <= 1e5) {
            return Err(MieError::SizeParameter { x });
        }
        if !m.is_finite() || m.re <= 0.0 || m.abs() > MAX_RELATIVE_INDEX {
            return Err(MieError::RefractiveIndex { re: m.re, im: m.im });
        }
        let m = Complex64::new(m.re, m.im.abs());
        if (m - Complex64::ONE).abs() < 1e-12 {
            return Err(MieError::NoScattering { q_sca: 0.0 });
        }
        let n_terms = mie_terms(x);
        let y = m * x;

        // Step 1: Dₙ(mx), n = 0..=N, by downward recurrence from D_N given by its continued
        // fraction (a zero start at N + 15 is not accurate enough when |mx| > N).
        let mut d = vec![Complex64::ZERO; n_terms + 1];
        let mut dn = log_derivative_cf(n_terms, y);
        d[n_terms] = dn;
        for n in (1..=n_terms).rev() {
            let n_over_y = (n as f64) / y;
            dn = n_over_y - (dn + n_over_y).recip();
            d[n - 1] = dn;
        }

        // Step 2: aₙ, bₙ with ψₙ, χₙ by upward recurrence.
        let (sin_x, cos_x) = x.sin_cos();
        let (mut psi_prev, mut psi) = (cos_x, sin_x);
        let (mut chi_prev, mut chi) = (-sin_x, cos_x);
        let mut a = Vec::with_capacity(n_terms);
        let mut b = Vec::with_capacity(n_terms);
        for n in 1..=n_terms {
            let nf = n as f64;
            let f = (2.0 * nf - 1.0) / x;
            let psi_n = f * psi - psi_prev;
            let chi_n = f * chi - chi_prev;
            let xi_n = Complex64::new(psi_n, -chi_n);
            let xi_nm1 = Complex64::new(psi, -chi);
            let n_over_x = Complex64::real(nf / x);
            let ta = d[n] / m + n_over_x;
            a.push((ta * psi_n - Complex64::real(psi)) / (ta * xi_n - xi_nm1));
            let tb = m * d[n] + n_over_x;
            b.push((tb * psi_n - Complex64::real(psi)) / (tb * xi_n - xi_nm1));
            psi_prev = psi;
            psi = psi_n;
            chi_prev = chi;
            chi = chi_n;
        }

        // Step 3: efficiencies and asymmetry.
        let mut ext = 0.0;
        let mut sca = 0.0;
        let mut back = Complex64::ZERO;
        let mut asym = 0.0;
        for i in 0..n_terms {
            let nf = (i + 1) as f64;
            let c = 2.0 * nf + 1.0;
            ext += c * (a[i].re + b[i].re);
            sca += c * (a[i].norm_sqr() + b[i].norm_sqr());
            let sign = if (i + 1) % 2 == 0 { 1.0 } else { -1.0 };
            back += (a[i] - b[i]) * (c * sign);
            asym += c / (nf * (nf + 1.0)) * (a[i] * b[i].conj()).re;
            if i + 1 < n_terms {
                asym += nf * (nf + 2.0) / (nf + 1.0)
                    * (a[i] * a[i + 1].conj() + b[i] * b[i + 1].conj()).re;
            }
        }
        let x2 = x * x;
        let q_ext = 2.0 * ext / x2;
        let q_sca = 2.0 * sca / x2;
        let q_back = back.norm_sqr() / x2;
        if !(q_sca > 0.0 && q_sca.is_finite()) {
            return Err(MieError::NoScattering { q_sca });
        }
        let g = 4.0 * asym / (x2 * q_sca);
        Ok(MieSolution {
            m,
            x,
            a,
            b,
            q_ext,
            q_sca,
            q_back,
            g,
        })
    }

    /// The relative refractive index, as n + ik with k ≥ 0.
    #[must_use]
    pub fn relative_index(&self) -> Complex64 {
        self.m
    }

    /// The size parameter x = 2π r n_medium / λ.
    #[must_use]
    pub fn size_parameter(&self) -> f64 {
        self.x
    }

    /// Number of series terms N.
    #[must_use]
    pub fn n_terms(&self) -> usize {
        self.a.len()
    }

    /// The electric coefficients a₁..a_N (index 0 holds a₁).
    #[must_use]
    pub fn a(&self) -> &[Complex64] {
        &self.a
    }

    /// The magnetic coefficients b₁..b_N (index 0 holds b₁).
    #[must_use]
    pub fn b(&self) -> &[Complex64] {
        &self.b
    }

    /// Extinction efficiency Q_ext = C_ext/(π r²) = (2/x²) Σ (2n+1) Re(aₙ + bₙ).
    #[must_use]
    pub fn q_ext(&self) -> f64 {
        self.q_ext
    }

    /// Scattering efficiency Q_sca = (2/x²) Σ (2n+1)(|aₙ|² + |bₙ|²).
    #[must_use]
    pub fn q_sca(&self) -> f64 {
        self.q_sca
    }

    /// Absorption efficiency Q_abs = Q_ext − Q_sca (≈ 0, to rounding, for real m).
    #[must_use]
    pub fn q_abs(&self) -> f64 {
        self.q_ext - self.q_sca
    }

    /// Backscattering efficiency Q_back = |Σ (2n+1)(−1)ⁿ(aₙ − bₙ)|² / x² (Bohren & Huffman's
    /// definition: 4π/(π r²) times the differential cross section at θ = π).
    #[must_use]
    pub fn q_back(&self) -> f64 {
        self.q_back
    }

    /// Single-scattering albedo Q_sca / Q_ext, in (0, 1].
    #[must_use]
    pub fn albedo(&self) -> f64 {
        self.q_sca / self.q_ext
    }

    /// Asymmetry parameter g = ⟨cos θ⟩ = (4/(x² Q_sca)) Σ [n(n+2)/(n+1) Re(aₙa*ₙ₊₁ + bₙb*ₙ₊₁)
    /// + (2n+1)/(n(n+1)) Re(aₙb*ₙ)], exact for the truncated series.
    #[must_use]
    pub fn asymmetry(&self) -> f64 {
        self.g
    }

    /// S₁ and S₂ at the scattering-angle cosine `mu` (clamped to [−1, 1]). Cost O(N), no
    /// allocation.
    #[must_use]
    pub fn amplitudes(&self, mu: f64) -> MieAmplitudes {
        let mu = mu.clamp(-1.0, 1.0);
        let mut s1 = Complex64::ZERO;
        let mut s2 = Complex64::ZERO;
        let (mut pi_prev, mut pi) = (0.0, 1.0);
        for i in 0..self.a.len() {
            let nf = (i + 1) as f64;
            if i > 0 {
                let next = ((2.0 * nf - 1.0) * mu * pi - nf * pi_prev) / (nf - 1.0);
                pi_prev = pi;
                pi = next;
            }
            let tau = nf * mu * pi - (nf + 1.0) * pi_prev;
            let c = (2.0 * nf + 1.0) / (nf * (nf + 1.0));
            let (a, b) = (self.a[i], self.b[i]);
            s1 += (a * pi + b * tau) * c;
            s2 += (a * tau + b * pi) * c;
        }
        MieAmplitudes { s1, s2 }
    }

    /// The normalised phase function p(μ) = (|S₁|² + |S₂|²)/(2π x² Q_sca) in 1/sr:
    /// `2π ∫₋₁¹ p dμ = 1`. Cost O(N) per call; [`MieTable`] is the fast form.
    #[must_use]
    pub fn phase(&self, mu: f64) -> f64 {
        let s = self.amplitudes(mu);
        (s.s1.norm_sqr() + s.s2.norm_sqr()) / (2.0 * PI * self.x * self.x * self.q_sca)
    }
}

/// A sphere in a medium, in physical units, as the `mie:` phase specification gives it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MieParticle {
    /// Sphere radius in micrometres (> 0).
    pub radius_um: f64,
    /// Real part of the sphere's refractive index (> 0).
    pub n: f64,
    /// Imaginary part (absorption index, ≥ 0) of the sphere's refractive index.
    pub k: f64,
    /// Vacuum wavelength in nanometres (> 0).
    pub lambda_nm: f64,
    /// Real refractive index of the surrounding medium (> 0; 1 for air/vacuum).
    pub medium: f64,
}

impl MieParticle {
    /// Size parameter x = 2π r n_medium / λ (dimensionless).
    #[must_use]
    pub fn size_parameter(&self) -> f64 {
        2.0 * PI * self.radius_um * 1000.0 * self.medium / self.lambda_nm
    }

    /// Relative index m = (n + ik)/n_medium.
    #[must_use]
    pub fn relative_index(&self) -> Complex64 {
        Complex64::new(self.n / self.medium, self.k / self.medium)
    }

    /// Solves the Mie series for this particle.
    ///
    /// # Errors
    /// As [`MieSolution::new`].
    pub fn solve(&self) -> Result<MieSolution, MieError> {
        MieSolution::new(self.relative_index(), self.size_parameter())
    }
}

/// A Mie phase function precomputed for fast evaluation and exact sampling.
///
/// The exact p(θ) is evaluated at `segments + 1` angles uniform in θ ∈ [0, π] (default
/// 720·clamp(⌈x/2⌉, 4, 360), at most 259 200: about 130 nodes per forward-lobe width 1/x),
/// interpolated linearly in log p over θ, and renormalised by the exact integral of that
/// interpolant, so [`MieTable::eval`] integrates to 1 to rounding and
/// [`MieTable::sample_mu`] inverts its CDF exactly. Every 0.25° is a node, where eval equals
/// the exact value divided by that integral (which is within ~5e-6 of 1 by default for the
/// cloud droplets of the tests). Build cost O(segments·N) evaluations of the series, in
/// parallel (milliseconds at x ~ 50, seconds at x ~ 10⁴); memory 4 f64 per segment.
#[derive(Clone, Debug)]
pub struct MieTable {
    solution: MieSolution,
    particle: Option<MieParticle>,
    table: AngularTable,
}

impl MieTable {
    /// The default number of θ segments for size parameter `x` (a multiple of 720).
    #[must_use]
    pub fn default_segments(x: f64) -> usize {
        720 * ((x / 2.0).ceil() as usize).clamp(4, 360)
    }

    /// Tabulates `solution` with [`MieTable::default_segments`].
    #[must_use]
    pub fn new(solution: MieSolution) -> MieTable {
        let segments = Self::default_segments(solution.size_parameter());
        Self::with_segments(solution, segments)
    }

    /// Tabulates `solution` on `segments` (≥ 2, raised to 2 if less) uniform θ segments.
    #[must_use]
    pub fn with_segments(solution: MieSolution, segments: usize) -> MieTable {
        let segments = segments.max(2);
        let h = PI / segments as f64;
        let theta: Vec<f64> = (0..=segments)
            .map(|i| if i == segments { PI } else { i as f64 * h })
            .collect();
        let raw: Vec<f64> = theta.par_iter().map(|t| solution.phase(t.cos())).collect();
        let table = AngularTable::new(theta, &raw, true);
        MieTable {
            solution,
            particle: None,
            table,
        }
    }

    /// Solves and tabulates a particle given in physical units.
    ///
    /// # Errors
    /// As [`MieSolution::new`].
    pub fn for_particle(particle: MieParticle) -> Result<MieTable, MieError> {
        let mut t = MieTable::new(particle.solve()?);
        t.particle = Some(particle);
        Ok(t)
    }

    /// The exact solution behind the table.
    #[must_use]
    pub fn solution(&self) -> &MieSolution {
        &self.solution
    }

    /// The particle in physical units, when the table was made from one.
    #[must_use]
    pub fn particle(&self) -> Option<&MieParticle> {
        self.particle.as_ref()
    }

    /// Number of θ segments.
    #[must_use]
    pub fn segments(&self) -> usize {
        self.table.theta().len() - 1
    }

    /// `2π ∫ p dμ` of the interpolated exact values before renormalisation (≈ 1; its distance
    /// from 1 measures the interpolation error).
    #[must_use]
    pub fn interpolant_integral(&self) -> f64 {
        self.table.raw_integral()
    }

    /// The tabulated, normalised phase function at `mu` (clamped to [−1, 1]), 1/sr.
    /// O(1): one acos and one exp.
    #[must_use]
    pub fn eval(&self, mu: f64) -> f64 {
        self.table.eval(mu)
    }

    /// The mean cosine of the tabulated function (≈ [`MieSolution::asymmetry`]).
    #[must_use]
    pub fn mean_cosine(&self) -> f64 {
        self.table.mean_cosine()
    }

    /// Maps u ∈ [0, 1] to a scattering cosine distributed with density 2π·eval(μ) over μ.
    #[must_use]
    pub fn sample_mu(&self, u: f64) -> f64 {
        self.table.sample_mu(u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phase::quad::sphere_integral;

    fn solve(m: Complex64, x: f64) -> MieSolution {
        MieSolution::new(m, x).unwrap()
    }

    #[test]
    fn bohren_huffman_appendix_a_case() {
        // B&H appendix A: m = 1.55, r = 0.525 µm, λ = 0.6328 µm (x = 5.213):
        // Q_ext = Q_sca = 3.10543, Q_back = 2.92534, g = 0.63314.
        let s = solve(Complex64::real(1.55), 2.0 * PI * 0.525 / 0.6328);
        assert!((s.q_ext() - 3.10543).abs() < 1e-5, "{}", s.q_ext());
        assert!((s.q_sca() - 3.10543).abs() < 1e-5, "{}", s.q_sca());
        assert!((s.q_back() - 2.92534).abs() < 1e-5, "{}", s.q_back());
        assert!((s.asymmetry() - 0.63314).abs() < 1e-5, "{}", s.asymmetry());
    }

    #[test]
    fn wiscombe_miev0_cases() {
        // Wiscombe (1979) NCAR/TN-140 test cases, as tabulated in miepython's test suite:
        // (m, x, Q_sca, g). The imaginary part is given there as n − ik.
        let cases = [
            (Complex64::new(0.75, 0.0), 10.0, 2.232265, 0.896473),
            (Complex64::new(0.75, 0.0), 1000.0, 1.997908, 0.844944),
            (Complex64::new(1.33, -1e-5), 1.0, 0.093923, 0.184517),
            (Complex64::new(1.33, -1e-5), 100.0, 2.096594, 0.868959),
            (Complex64::new(1.5, -1.0), 1.0, 0.6634538, 0.192136),
            (Complex64::new(10.0, -10.0), 1.0, 2.049405, -0.110664),
            (Complex64::new(10.0, -10.0), 100.0, 1.836785, 0.556215),
        ];
        for (m, x, qsca, g) in cases {
            let s = solve(m, x);
            assert!(
                (s.q_sca() - qsca).abs() < 2e-6,
                "{m:?} {x}: Qsca {}",
                s.q_sca()
            );
            assert!(
                (s.asymmetry() - g).abs() < 2e-6,
                "{m:?} {x}: g {}",
                s.asymmetry()
            );
        }
        // An absorbing case with more digits (miepython test_09): m = 1.5 − 0.5i, x = 2.5.
        let s = solve(Complex64::new(1.5, -0.5), 2.5);
        assert!((s.q_ext() - 2.562873497454734).abs() < 1e-10);
        assert!((s.q_sca() - 1.097071819088392).abs() < 1e-10);
        assert!((s.q_back() - 0.123586468179818).abs() < 1e-10);
        assert!((s.asymmetry() - 0.748905978948507).abs() < 1e-10);
    }

    #[test]
    fn optical_theorem_and_lossless_identity() {
        for (m, x) in [
            (Complex64::real(1.33), 57.0),
            (Complex64::new(1.75, 0.44), 1.14),
            (Complex64::real(1.2), 15.2),
        ] {
            let s = solve(m, x);
            let f = s.amplitudes(1.0);
            // S₁(0) = S₂(0) and Q_ext = (4/x²) Re S(0).
            assert!((f.s1 - f.s2).abs() < 1e-12 * f.s1.abs());
            assert!((4.0 / (x * x) * f.s1.re / s.q_ext() - 1.0).abs() < 1e-12);
            // Q_back = 4|S₁(π)|²/x², from the amplitudes.
            let b = s.amplitudes(-1.0);
            assert!((4.0 * b.s1.norm_sqr() / (x * x) / s.q_back() - 1.0).abs() < 1e-9);
            if m.im == 0.0 {
                assert!((s.q_abs() / s.q_ext()).abs() < 1e-12, "{}", s.q_abs());
            } else {
                assert!(s.q_abs() > 0.0);
            }
        }
    }

    #[test]
    fn phase_is_normalised_and_g_is_its_mean_cosine() {
        for (m, x) in [
            (Complex64::real(1.333), 5.712),
            (Complex64::new(1.75, 0.44), 1.1424),
            (Complex64::real(1.333), 57.12),
        ] {
            let s = solve(m, x);
            let total = sphere_integral(|mu| s.phase(mu));
            assert!((total - 1.0).abs() < 1e-9, "x={x}: {total}");
            let g = sphere_integral(|mu| mu * s.phase(mu));
            assert!(
                (g - s.asymmetry()).abs() < 1e-9,
                "x={x}: {g} vs {}",
                s.asymmetry()
            );
        }
    }

    #[test]
    fn small_spheres_scatter_like_rayleigh() {
        let s = solve(Complex64::real(1.5), 0.01);
        for i in 0..=20 {
            let mu = -1.0 + 0.1 * f64::from(i);
            let r = s.phase(mu) / crate::phase::rayleigh(mu);
            assert!((r - 1.0).abs() < 1e-3, "mu={mu}: ratio {r}");
        }
        // Q_sca → (8/3) x⁴ |(m² − 1)/(m² + 2)|².
        let lorentz = (1.5f64 * 1.5 - 1.0) / (1.5 * 1.5 + 2.0);
        let q = 8.0 / 3.0 * 0.01f64.powi(4) * lorentz * lorentz;
        assert!((s.q_sca() / q - 1.0).abs() < 1e-3);
    }

    #[test]
    fn table_matches_exact_and_is_normalised() {
        let s = solve(Complex64::real(1.331), 48.33);
        let t = MieTable::new(s.clone());
        assert!((t.interpolant_integral() - 1.0).abs() < 1e-4);
        let total = sphere_integral(|mu| t.eval(mu));
        assert!((total - 1.0).abs() < 1e-9, "{total}");
        assert!((t.mean_cosine() - s.asymmetry()).abs() < 1e-4);
        for i in 0..=180 {
            let mu = (PI * f64::from(i) / 180.0).cos();
            let exact = s.phase(mu) / t.interpolant_integral();
            assert!((t.eval(mu) / exact - 1.0).abs() < 1e-9, "node {i}");
        }
    }

    #[test]
    fn invalid_inputs_are_errors() {
        assert!(matches!(
            MieSolution::new(Complex64::real(1.5), 0.0),
            Err(MieError::SizeParameter { .. })
        ));
        assert!(matches!(
            MieSolution::new(Complex64::real(-1.5), 1.0),
            Err(MieError::RefractiveIndex { .. })
        ));
        assert!(matches!(
            MieSolution::new(Complex64::real(1.0), 1.0),
            Err(MieError::NoScattering { .. })
        ));
    }
}
