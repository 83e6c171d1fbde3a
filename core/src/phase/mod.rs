//! Phase functions of participating media.
//!
//! Every phase function here is a function of the scattering-angle cosine `mu` = cos θ, θ the
//! angle between the incident and the scattered propagation directions (μ = 1 is forward
//! scattering), normalised over the sphere: `2π ∫₋₁¹ p(μ) dμ = 1`, so values are in 1/sr.
//! Rotational symmetry about the incident direction is assumed (unpolarised light, randomly
//! oriented or spherical scatterers).
//!
//! - analytic: [`rayleigh`], [`henyey_greenstein`], [`double_hg`], [`schlick`] (with
//!   [`schlick_k_from_g`]), [`cornette_shanks`], [`hazy_mie`], [`murky_mie`];
//! - exact Lorenz–Mie scattering by a sphere: [`MieSolution`] (S₁, S₂, Q_ext, Q_sca, Q_back,
//!   g) and its fast tabulated form [`MieTable`];
//! - measured tables read from CSV: [`PhaseTable`];
//! - one closed set for renderers, [`PhaseFunction`], with the command-line specifications
//!   ([`PhaseFunction::parse`]), evaluation and importance sampling.
//!
//! Sampling is exact for every variant: [`PhaseFunction::sample`] draws μ from exactly the
//! function that [`PhaseFunction::eval`] evaluates, so [`PhaseFunction::pdf`] equals `eval`.
//! It inverts the CDF in closed form for Rayleigh (Cardano), Henyey–Greenstein and Schlick;
//! by safeguarded Newton on the closed-form CDF for Cornette–Shanks, and within one segment of
//! the exact tabulated CDF for Mie and measured tables; the mixtures (two-lobe HG, and hazy and
//! murky, each half isotropic and half a ((1+μ)/2)ⁿ lobe) choose a lobe with `u[0]` and invert
//! that lobe's CDF with `u[0]` rescaled.
//!
//! ```
//! use waverad::phase::PhaseFunction;
//!
//! let p = PhaseFunction::parse("hg:g=0.8").unwrap();
//! let s = p.sample([0.3, 0.7]).unwrap();
//! assert!((s.pdf - p.eval(s.mu)).abs() < 1e-12);
//! assert!((p.mean_cosine() - 0.8).abs() < 1e-15);
//! ```

mod analytic;
mod angular;
mod complex;
mod mie;
#[cfg(test)]
mod quad;
mod spec;
mod spectral;
mod tabulated;

use std::f64::consts::PI;

use glam::DVec3;

pub use analytic::{
    SCHLICK_G_MAX, cornette_shanks, cornette_shanks_mean_cosine, double_hg, hazy_mie,
    henyey_greenstein, murky_mie, rayleigh, schlick, schlick_k_from_g, schlick_mean_cosine,
};
pub use complex::Complex64;
pub use mie::{MieAmplitudes, MieError, MieParticle, MieSolution, MieTable, mie_terms};
pub use spec::{MODELS as PHASE_MODELS, PhaseSpecError};
pub use spectral::{
    MAX_SIZE_PARAMETER, MieAtWavelength, ParticleMaterial, RadiusNode, SizeDistribution,
    SpectralMie, angular_functions, phase_matrix,
};
pub use tabulated::{PhaseTable, PhaseTableError};

/// One importance-sampled scattering direction, relative to the incident direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhaseSample {
    /// Cosine of the scattering angle, in [−1, 1] (1 = forward).
    pub mu: f64,
    /// Azimuth about the incident direction, in [0, 2π) radians (uniform).
    pub phi: f64,
    /// Density of the sampled direction with respect to solid angle, 1/sr (equals
    /// [`PhaseFunction::eval`] at `mu`).
    pub pdf: f64,
}

impl PhaseSample {
    /// The sampled direction in world space, about the unit incident propagation direction
    /// `forward` (an orthonormal frame of Duff et al. 2017 is built around it). The result
    /// is a unit vector when `forward` is; a non-unit `forward` gives a meaningless direction.
    #[must_use]
    pub fn direction(&self, forward: DVec3) -> DVec3 {
        let sign = 1.0_f64.copysign(forward.z);
        let a = -1.0 / (sign + forward.z);
        let b = forward.x * forward.y * a;
        let t = DVec3::new(
            1.0 + sign * forward.x * forward.x * a,
            sign * b,
            -sign * forward.x,
        );
        let s = DVec3::new(b, sign + forward.y * forward.y * a, -forward.y);
        let sin_theta = (1.0 - self.mu * self.mu).max(0.0).sqrt();
        let (sp, cp) = self.phi.sin_cos();
        t * (sin_theta * cp) + s * (sin_theta * sp) + forward * self.mu
    }
}

/// A phase function from the closed set renderers use; see the [module documentation](self)
/// for the conventions (μ = cos θ, 1 = forward; normalised to 1 over the sphere, 1/sr).
///
/// Build it with [`PhaseFunction::parse`] (checked), or directly and then
/// [`PhaseFunction::validate`]; evaluation never panics, but parameters outside their domain
/// give meaningless values.
#[derive(Clone, Debug)]
pub enum PhaseFunction {
    /// [`rayleigh`].
    Rayleigh,
    /// [`henyey_greenstein`], g ∈ (−1, 1).
    HenyeyGreenstein {
        /// Asymmetry (mean cosine).
        g: f64,
    },
    /// [`double_hg`]: `w·HG(g1) + (1 − w)·HG(g2)`.
    DoubleHg {
        /// First lobe's asymmetry, in (−1, 1).
        g1: f64,
        /// Second lobe's asymmetry, in (−1, 1).
        g2: f64,
        /// First lobe's weight, in [0, 1].
        w: f64,
    },
    /// [`schlick`], k ∈ (−1, 1).
    Schlick {
        /// Schlick's k (see [`schlick_k_from_g`]).
        k: f64,
    },
    /// [`cornette_shanks`], g ∈ (−1, 1).
    CornetteShanks {
        /// Shape parameter (not the mean cosine).
        g: f64,
    },
    /// [`hazy_mie`].
    HazyMie,
    /// [`murky_mie`].
    MurkyMie,
    /// Exact Mie scattering, tabulated ([`MieTable`]).
    Mie(Box<MieTable>),
    /// A measured table ([`PhaseTable`]).
    Tabulated(Box<PhaseTable>),
}

impl PhaseFunction {
    /// Parses a command-line specification: `rayleigh`, `hg:g=0.8`,
    /// `dhg:g1=0.8:g2=-0.3:w=0.9`, `schlick:g=0.7` (mapped by [`schlick_k_from_g`]) or
    /// `schlick:k=0.9`, `cornette:g=0.7`, `hazy`, `murky`,
    /// `mie:radius=1um:n=1.33[:k=0.0]:lambda=550nm[:medium=1.0]` (lengths need a unit: nm,
    /// um/µm, mm or m; n + ik is the sphere's index, `medium` the medium's real index, lambda
    /// the vacuum wavelength) and `table:PATH` (a CSV file, see [`PhaseTable`]; everything
    /// after `table:` is the path).
    ///
    /// A `mie:` specification solves and tabulates the sphere: O(x²) work, x the size
    /// parameter (milliseconds for cloud droplets in the visible, seconds at x ~ 10⁴).
    ///
    /// # Errors
    /// A [`PhaseSpecError`] naming the kind and the bad field: unknown kind or field, a field
    /// twice, a missing field, a value that is not a number or is outside its domain (|g| < 1,
    /// 0 ≤ w ≤ 1, radius, n, lambda, medium > 0, k ≥ 0), a length without unit; or the Mie
    /// or table error.
    ///
    /// ```
    /// use waverad::phase::{PhaseFunction, PhaseSpecError};
    ///
    /// assert!(matches!(PhaseFunction::parse("dhg:g1=0.8:g2=-0.3:w=0.9"),
    ///                  Ok(PhaseFunction::DoubleHg { .. })));
    /// let e = PhaseFunction::parse("hg:g=1.5").unwrap_err();
    /// assert!(matches!(e, PhaseSpecError::OutOfRange { field: "g", .. }));
    /// ```
    pub fn parse(spec: &str) -> Result<PhaseFunction, PhaseSpecError> {
        spec::parse(spec)
    }

    /// Checks the parameters of a directly built value against the domains [`parse`] enforces.
    ///
    /// # Errors
    /// [`PhaseSpecError::OutOfRange`] naming the field.
    ///
    /// [`parse`]: PhaseFunction::parse
    pub fn validate(&self) -> Result<(), PhaseSpecError> {
        spec::validate(self)
    }

    /// A short name of the kind (`"hg"`, `"mie"`, …, as in the specifications).
    #[must_use]
    pub fn kind(&self) -> &'static str {
        match self {
            PhaseFunction::Rayleigh => "rayleigh",
            PhaseFunction::HenyeyGreenstein { .. } => "hg",
            PhaseFunction::DoubleHg { .. } => "dhg",
            PhaseFunction::Schlick { .. } => "schlick",
            PhaseFunction::CornetteShanks { .. } => "cornette",
            PhaseFunction::HazyMie => "hazy",
            PhaseFunction::MurkyMie => "murky",
            PhaseFunction::Mie(_) => "mie",
            PhaseFunction::Tabulated(_) => "table",
        }
    }

    /// The phase function at `mu` ∈ [−1, 1] (clamped; NaN gives NaN), in 1/sr, normalised to 1
    /// over the sphere. Mie is evaluated from its table ([`MieTable::eval`]); the exact series
    /// is [`MieSolution::phase`].
    #[must_use]
    pub fn eval(&self, mu: f64) -> f64 {
        match self {
            PhaseFunction::Rayleigh => rayleigh(mu),
            PhaseFunction::HenyeyGreenstein { g } => henyey_greenstein(mu, *g),
            PhaseFunction::DoubleHg { g1, g2, w } => double_hg(mu, *g1, *g2, *w),
            PhaseFunction::Schlick { k } => schlick(mu, *k),
            PhaseFunction::CornetteShanks { g } => cornette_shanks(mu, *g),
            PhaseFunction::HazyMie => hazy_mie(mu),
            PhaseFunction::MurkyMie => murky_mie(mu),
            PhaseFunction::Mie(t) => t.eval(mu),
            PhaseFunction::Tabulated(t) => t.eval(mu),
        }
    }

    /// The density, with respect to solid angle (1/sr), of the directions
    /// [`PhaseFunction::sample`] draws, at scattering cosine `mu`. Every sampler here is
    /// exact, so this equals [`PhaseFunction::eval`].
    #[must_use]
    pub fn pdf(&self, mu: f64) -> f64 {
        self.eval(mu)
    }

    /// The mean cosine ⟨μ⟩ = 2π ∫ μ p(μ) dμ (the asymmetry parameter): exact closed forms for
    /// the analytic kinds, the series value [`MieSolution::asymmetry`] for Mie, and the exact
    /// value of the interpolant for tables.
    #[must_use]
    pub fn mean_cosine(&self) -> f64 {
        match self {
            PhaseFunction::Rayleigh => 0.0,
            PhaseFunction::HenyeyGreenstein { g } => *g,
            PhaseFunction::DoubleHg { g1, g2, w } => w * g1 + (1.0 - w) * g2,
            PhaseFunction::Schlick { k } => schlick_mean_cosine(*k),
            PhaseFunction::CornetteShanks { g } => cornette_shanks_mean_cosine(*g),
            PhaseFunction::HazyMie => 0.4,
            PhaseFunction::MurkyMie => 8.0 / 17.0,
            PhaseFunction::Mie(t) => t.solution().asymmetry(),
            PhaseFunction::Tabulated(t) => t.mean_cosine(),
        }
    }

    /// Draws a scattering direction from two uniform numbers `u` ∈ [0, 1)²: `u[0]` sets μ by
    /// the inverse CDF (see the [module documentation](self)), `u[1]` the azimuth φ = 2π u[1].
    /// Deterministic in `u`; the u ↦ μ map is monotone except for the mixtures (`DoubleHg`,
    /// `HazyMie`, `MurkyMie`), which are monotone on each lobe's share of `u[0]`.
    ///
    /// Returns `None` when `u` is not finite or the density at the drawn direction is not a
    /// positive finite number (only for parameters outside their domain).
    ///
    /// ```
    /// use waverad::phase::PhaseFunction;
    /// use glam::DVec3;
    ///
    /// let p = PhaseFunction::parse("cornette:g=0.7").unwrap();
    /// let s = p.sample([0.5, 0.25]).unwrap();
    /// let d = s.direction(DVec3::Z);
    /// assert!((d.z - s.mu).abs() < 1e-12 && (d.length() - 1.0).abs() < 1e-12);
    /// ```
    #[must_use]
    pub fn sample(&self, u: [f64; 2]) -> Option<PhaseSample> {
        if !(u[0].is_finite() && u[1].is_finite()) {
            return None;
        }
        let u0 = u[0].clamp(0.0, 1.0);
        let mu = match self {
            PhaseFunction::Rayleigh => analytic::rayleigh_mu(u0),
            PhaseFunction::HenyeyGreenstein { g } => analytic::hg_mu(u0, *g),
            PhaseFunction::DoubleHg { g1, g2, w } => {
                // Pick the lobe with u0, then reuse u0 rescaled within the lobe's share.
                if u0 < *w || *w >= 1.0 {
                    analytic::hg_mu((u0 / w).min(1.0), *g1)
                } else {
                    analytic::hg_mu(((u0 - w) / (1.0 - w)).min(1.0), *g2)
                }
            }
            PhaseFunction::Schlick { k } => analytic::schlick_mu(u0, *k),
            PhaseFunction::CornetteShanks { g } => analytic::cornette_shanks_mu(u0, *g),
            PhaseFunction::HazyMie => analytic::nishita_mu(u0, 8),
            PhaseFunction::MurkyMie => analytic::nishita_mu(u0, 32),
            PhaseFunction::Mie(t) => t.sample_mu(u0),
            PhaseFunction::Tabulated(t) => t.sample_mu(u0),
        };
        let pdf = self.pdf(mu);
        (pdf > 0.0 && pdf.is_finite()).then(|| PhaseSample {
            mu,
            phi: 2.0 * PI * u[1].rem_euclid(1.0),
            pdf,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::quad::{cone_integral, sphere_integral};
    use super::*;

    #[test]
    fn every_listed_model_is_one_the_parser_knows() {
        for m in PHASE_MODELS {
            assert!(
                !matches!(
                    PhaseFunction::parse(m),
                    Err(PhaseSpecError::UnknownKind { .. })
                ),
                "{m}"
            );
        }
        assert!(matches!(
            PhaseFunction::parse("wobble"),
            Err(PhaseSpecError::UnknownKind { .. })
        ));
    }
    use rand::{RngExt, SeedableRng};
    use std::path::Path;

    fn petzold_like() -> PhaseFunction {
        // A steep synthetic table in the Petzold style (log-spaced forward angles).
        let mut text = String::from("angle_deg,value\n");
        for i in 0..30 {
            let a = 0.1 * 10f64.powf(f64::from(i) / 10.0);
            if a > 180.0 {
                break;
            }
            text.push_str(&format!("{a},{}\n", 1000.0 * a.powf(-1.4)));
        }
        text.push_str("180,0.003\n");
        PhaseFunction::Tabulated(Box::new(
            PhaseTable::parse(&text, Path::new("synthetic.csv")).unwrap(),
        ))
    }

    fn all() -> Vec<PhaseFunction> {
        let mie = MieTable::new(MieSolution::new(Complex64::real(1.333), 20.0).unwrap());
        let mut v = vec![
            PhaseFunction::Rayleigh,
            PhaseFunction::HazyMie,
            PhaseFunction::MurkyMie,
            PhaseFunction::DoubleHg {
                g1: 0.8,
                g2: -0.3,
                w: 0.9,
            },
            PhaseFunction::Mie(Box::new(mie)),
            petzold_like(),
        ];
        for g in [-0.999, -0.5, 0.0, 0.3, 0.9, 0.999] {
            v.push(PhaseFunction::HenyeyGreenstein { g });
            v.push(PhaseFunction::Schlick { k: g });
            v.push(PhaseFunction::CornetteShanks { g });
        }
        v.push(PhaseFunction::Schlick {
            k: schlick_k_from_g(0.7),
        });
        v
    }

    #[test]
    fn every_phase_function_integrates_to_one() {
        for p in all() {
            let total = sphere_integral(|mu| p.eval(mu));
            assert!((total - 1.0).abs() < 1e-6, "{p:?}: {total}");
            let mc = sphere_integral(|mu| mu * p.eval(mu));
            // Mie: the table's mean cosine against the series g; tables: the reference
            // quadrature itself is good to ~1e-8 across their kinks.
            let tol = match p {
                PhaseFunction::Mie(_) => 1e-4,
                PhaseFunction::Tabulated(_) => 1e-7,
                _ => 1e-9,
            };
            assert!((mc - p.mean_cosine()).abs() < tol, "{}: {mc}", p.kind());
        }
    }

    /// Wilson–Hilferty upper quantile of χ²(dof) at the standard-normal quantile z.
    fn chi2_critical(dof: f64, z: f64) -> f64 {
        let a = 2.0 / (9.0 * dof);
        dof * (1.0 - a + z * a.sqrt()).powi(3)
    }

    #[test]
    fn sampling_matches_pdf_chi_square() {
        // Bins in θ: geometric towards both poles, uniform between; expected counts from
        // adaptive quadrature of `pdf`, bins with fewer than 5 expected merged.
        let mut edges = vec![0.0];
        let mut t = 1e-4;
        while t < 0.3 {
            edges.push(t);
            t *= 1.6;
        }
        for i in 1..24 {
            edges.push(PI * f64::from(i) / 24.0);
        }
        let mut t = 1e-4;
        while t < 0.3 {
            edges.push(PI - t);
            t *= 1.6;
        }
        edges.push(PI);
        edges.sort_by(f64::total_cmp);
        edges.dedup();
        let n = 40_000usize;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(0x5eed_9a5e);
        for p in all() {
            let mut counts = vec![0usize; edges.len() - 1];
            let mut phi_sum = 0.0;
            for _ in 0..n {
                let u = [rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)];
                let s = p.sample(u).expect("a sample");
                assert!((s.pdf - p.pdf(s.mu)).abs() <= 1e-12 * s.pdf, "{}", p.kind());
                assert!((0.0..2.0 * PI).contains(&s.phi));
                phi_sum += s.phi;
                let th = s.mu.clamp(-1.0, 1.0).acos();
                let b = edges
                    .partition_point(|&e| e <= th)
                    .clamp(1, edges.len() - 1)
                    - 1;
                counts[b] += 1;
            }
            let mut chi2 = 0.0;
            let mut dof = 0usize;
            let (mut obs, mut exp) = (0.0, 0.0);
            for b in 0..counts.len() {
                obs += counts[b] as f64;
                exp += n as f64 * cone_integral(&|m| p.pdf(m), edges[b], edges[b + 1]);
                if exp >= 5.0 || b + 1 == counts.len() {
                    chi2 += (obs - exp) * (obs - exp) / exp.max(1e-300);
                    dof += 1;
                    obs = 0.0;
                    exp = 0.0;
                }
            }
            let dof = (dof - 1) as f64;
            let crit = chi2_critical(dof.max(1.0), 4.75); // p ≈ 1e-6
            assert!(chi2 < crit, "{p:?}: chi2 {chi2} > {crit} (dof {dof})");
            let phi_mean = phi_sum / n as f64;
            assert!((phi_mean / PI - 1.0).abs() < 0.02, "{}", p.kind());
        }
    }

    #[test]
    fn sample_rejects_non_finite_u_and_direction_is_unit() {
        let p = PhaseFunction::HenyeyGreenstein { g: 0.5 };
        assert!(p.sample([f64::NAN, 0.0]).is_none());
        assert!(p.sample([0.5, f64::INFINITY]).is_none());
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for _ in 0..200 {
            let f = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
            )
            .normalize();
            let s = p
                .sample([rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)])
                .unwrap();
            let d = s.direction(f);
            assert!((d.length() - 1.0).abs() < 1e-12);
            assert!((d.dot(f) - s.mu).abs() < 1e-12);
        }
    }

    #[test]
    fn parse_accepts_the_documented_specs() {
        let ok = [
            ("rayleigh", "rayleigh"),
            ("hg:g=0.8", "hg"),
            (" dhg:g1=0.8:g2=-0.3:w=0.9 ", "dhg"),
            ("schlick:g=0.7", "schlick"),
            ("schlick:k=0.9", "schlick"),
            ("cornette:g=0.7", "cornette"),
            ("hazy", "hazy"),
            ("murky", "murky"),
            ("mie:radius=1um:n=1.33:lambda=550nm", "mie"),
            (
                "mie:radius=0.1µm:n=1.75:k=0.44:lambda=0.55um:medium=1.0",
                "mie",
            ),
        ];
        for (s, kind) in ok {
            let p = PhaseFunction::parse(s).unwrap_or_else(|e| panic!("{s}: {e}"));
            assert_eq!(p.kind(), kind);
            p.validate().unwrap();
        }
        match PhaseFunction::parse("schlick:g=0.7").unwrap() {
            PhaseFunction::Schlick { k } => assert!((k - schlick_k_from_g(0.7)).abs() < 1e-15),
            other => panic!("{other:?}"),
        }
        let PhaseFunction::Mie(t) =
            PhaseFunction::parse("mie:radius=1um:n=1.59:lambda=550nm:medium=1.333").unwrap()
        else {
            panic!("not mie")
        };
        let x = 2.0 * PI * 1000.0 * 1.333 / 550.0;
        assert!((t.solution().size_parameter() / x - 1.0).abs() < 1e-14);
        assert!((t.solution().relative_index().re - 1.59 / 1.333).abs() < 1e-15);
    }

    #[test]
    fn parse_errors_name_the_bad_field() {
        let cases: [(&str, &str); 17] = [
            ("", "empty"),
            ("fog:g=1", "unknown phase function `fog`"),
            ("hg", "missing field `g`"),
            ("hg:g=abc", "field `g` = `abc` is not a finite number"),
            ("hg:g=1.0", "field `g` = 1 is out of range"),
            ("hg:g=0.1:g=0.2", "field `g` is given twice"),
            ("hg:q=0.1", "unknown field `q`"),
            ("hg:0.5", "`0.5` is not a `field=value` pair"),
            (
                "dhg:g1=0.8:g2=-0.3:w=1.5",
                "field `w` = 1.5 is out of range",
            ),
            ("dhg:g1=0.8:w=0.5", "missing field `g2`"),
            ("schlick:g=0.5:k=0.5", "either `g` or `k`"),
            ("schlick:g=0.95", "field `g` = 0.95 is out of range"),
            ("rayleigh:g=0.5", "unknown field `g`"),
            (
                "mie:radius=1:n=1.33:lambda=550nm",
                "field `radius` = `1` needs a length unit",
            ),
            ("mie:radius=1um:n=1.33:lambda=550parsec", "field `lambda`"),
            (
                "mie:radius=1um:n=1.33:k=-0.1:lambda=550nm",
                "field `k` = -0.1",
            ),
            ("table:", "missing path"),
        ];
        for (s, needle) in cases {
            let e = PhaseFunction::parse(s).expect_err(s);
            assert!(
                e.to_string().contains(needle),
                "{s}: `{e}` lacks `{needle}`"
            );
        }
        let e = PhaseFunction::parse("table:/nonexistent/petzold.csv").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/petzold.csv"), "{e}");
        let e = PhaseFunction::DoubleHg {
            g1: 0.2,
            g2: 1.2,
            w: 0.5,
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("`g2`"), "{e}");
    }
}
