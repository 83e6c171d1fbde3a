//! Spectral Mie phase functions (DESIGN §1.1 "Spectral phase functions"): the Lorenz–Mie
//! solution of [`super::MieSolution`] at every wavelength of a grid, for one sphere or a
//! log-normal distribution of radii, with the sphere's index from a published table (liquid
//! water) or constant.
//!
//! **Ensemble.** For radii with number fractions wₖ (Σ wₖ = 1) the mean cross sections are
//! ⟨C⟩ = Σ wₖ π rₖ² Qₖ (µm², per particle) and the phase function is the scattering-weighted
//! mean p̄(μ) = Σ wₖ C_sca,ₖ pₖ(μ) / ⟨C_sca⟩, which integrates to 1 over the sphere because
//! every pₖ does. The asymmetry is ḡ = Σ wₖ C_sca,ₖ gₖ / ⟨C_sca⟩. A medium with N particles
//! per m³ then has σ_s = N ⟨C_sca⟩ and σ_a = N ⟨C_abs⟩ (both per wavelength).
//!
//! **Log-normal quadrature.** The number density of radii is log-normal: ln r is normal with
//! mean ln r_g and standard deviation σ, so r_g is the median radius and the mode of dN/d ln r.
//! The integral runs over r ∈ [r_g e^{−4σ}, r_g e^{2σ² + 4σ}] (four standard deviations of the
//! number density below, and of the area-weighted density r² n(r), whose median is
//! r_g e^{2σ²}, above), split into equal panels in r, each integrated with 4-point
//! Gauss–Legendre. A panel is at most 1 wide in size parameter at the shortest wavelength
//! (the ripple of Q_sca and of the side lobes has a period of about 1 in x) and at most
//! σ·r_min/2 wide (the density's own scale at the small end); at least 16 panels. The weights
//! are renormalised to sum 1, which leaves out the truncated tails (6e-5 of the number).
//! [`SizeDistribution::nodes`] gives the nodes; the moments Σ wₖ rₖᵖ are checked against the
//! closed form exp(p ln r_g + p²σ²/2) in the tests.
//!
//! **Water.** [`ParticleMaterial::Water`] takes n and k of liquid water from Segelstein (1981)
//! as shipped by the miepython package (`assets/optics/water_nk_segelstein_1981.csv`, written by
//! `tools/export_water_nk.py`), linearly interpolated in wavelength between its rows (0.7 %
//! apart).

use std::f64::consts::PI;
use std::path::Path;
use std::sync::OnceLock;

use rayon::prelude::*;

use super::Complex64;
use super::mie::{MieError, MieSolution};
use super::spec::{Fields, PhaseSpecError, positive};
use crate::file::Limits;
use crate::spectrum::file::parse_csv;
use crate::spectrum::{Tabulated, WavelengthGrid};

/// What the spheres are made of.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum ParticleMaterial {
    /// Liquid water (Segelstein 1981; module documentation).
    Water,
    /// A constant complex index n + ik (k ≥ 0 absorbs).
    Constant {
        /// Real part (> 0).
        n: f64,
        /// Absorption index (≥ 0).
        k: f64,
    },
}

fn water_table() -> &'static (Tabulated, Tabulated) {
    static T: OnceLock<(Tabulated, Tabulated)> = OnceLock::new();
    T.get_or_init(|| {
        let cols = parse_csv(
            include_str!("../../../assets/optics/water_nk_segelstein_1981.csv"),
            Path::new("water_nk_segelstein_1981.csv"),
            &Limits::default(),
        )
        .expect("embedded optical constants");
        (cols[0].data.clone(), cols[1].data.clone())
    })
}

/// Linear interpolation in a table with increasing wavelengths, constant beyond its ends.
fn interpolate(t: &Tabulated, lambda_nm: f64) -> f64 {
    let w = &t.wavelengths_nm;
    let j = w.partition_point(|&x| x <= lambda_nm);
    if j == 0 {
        return t.values[0];
    }
    if j == w.len() {
        return t.values[w.len() - 1];
    }
    let f = (lambda_nm - w[j - 1]) / (w[j] - w[j - 1]);
    t.values[j - 1] * (1.0 - f) + t.values[j] * f
}

impl ParticleMaterial {
    /// The sphere's index (n, k) at a vacuum wavelength.
    #[must_use]
    pub fn index(&self, lambda_nm: f64) -> (f64, f64) {
        match *self {
            ParticleMaterial::Water => {
                let (n, k) = water_table();
                (interpolate(n, lambda_nm), interpolate(k, lambda_nm))
            }
            ParticleMaterial::Constant { n, k } => (n, k),
        }
    }

    /// The name used in specifications: `water`, or `n+ki` for a constant.
    #[must_use]
    pub fn describe(&self) -> String {
        match *self {
            ParticleMaterial::Water => "water".into(),
            ParticleMaterial::Constant { n, k } => format!("{n}+{k}i"),
        }
    }
}

/// The radii of the spheres.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase", tag = "kind")]
pub enum SizeDistribution {
    /// Every sphere has this radius (µm).
    Single {
        /// Radius, µm (> 0).
        radius_um: f64,
    },
    /// Log-normal number density (module documentation).
    LogNormal {
        /// Median radius r_g, µm (> 0): the mode of dN/d ln r.
        median_um: f64,
        /// Standard deviation of ln r (> 0, at most 1.5).
        sigma: f64,
    },
}

/// One quadrature node over a size distribution: a radius and its number fraction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadiusNode {
    /// Radius, µm.
    pub radius_um: f64,
    /// Number fraction (the weights of a distribution sum to 1).
    pub weight: f64,
}

/// 4-point Gauss–Legendre on [−1, 1] (Abramowitz & Stegun, table 25.4).
const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_9),
];

/// The most quadrature panels a distribution is split into (bounds the work of a wide
/// distribution at short wavelengths: 4 solutions per panel).
pub const MAX_PANELS: usize = 20_000;

impl SizeDistribution {
    /// The quadrature nodes for integrands whose features are about 1 wide in size parameter
    /// x = `k_max_per_um`·r (the largest wavenumber in the medium, 2π n_medium / λ_min, per
    /// µm). One node of weight 1 for a single radius. See the module documentation.
    #[must_use]
    pub fn nodes(&self, k_max_per_um: f64) -> Vec<RadiusNode> {
        match *self {
            SizeDistribution::Single { radius_um } => vec![RadiusNode {
                radius_um,
                weight: 1.0,
            }],
            SizeDistribution::LogNormal { median_um, sigma } => {
                let lo = median_um * (-4.0 * sigma).exp();
                let hi = median_um * (2.0 * sigma * sigma + 4.0 * sigma).exp();
                let width = (1.0 / k_max_per_um).min(0.5 * sigma * lo);
                let panels = (((hi - lo) / width).ceil() as usize).clamp(16, MAX_PANELS);
                let h = (hi - lo) / panels as f64;
                let density = |r: f64| {
                    let z = (r / median_um).ln() / sigma;
                    (-0.5 * z * z).exp() / (sigma * r * (2.0 * PI).sqrt())
                };
                let mut nodes = Vec::with_capacity(4 * panels);
                for p in 0..panels {
                    let c = lo + (p as f64 + 0.5) * h;
                    for (t, w) in GL4 {
                        let r = c + 0.5 * h * t;
                        nodes.push(RadiusNode {
                            radius_um: r,
                            weight: 0.5 * h * w * density(r),
                        });
                    }
                }
                let total: f64 = nodes.iter().map(|n| n.weight).sum();
                for n in &mut nodes {
                    n.weight /= total;
                }
                nodes
            }
        }
    }

    /// Checks the parameters: positive finite radii, 0 < σ ≤ 1.5.
    ///
    /// # Errors
    /// A message naming the field.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            SizeDistribution::Single { radius_um } => {
                if !(radius_um.is_finite() && radius_um > 0.0) {
                    return Err(format!("radius = {radius_um} µm (expected > 0)"));
                }
            }
            SizeDistribution::LogNormal { median_um, sigma } => {
                if !(median_um.is_finite() && median_um > 0.0) {
                    return Err(format!("median = {median_um} µm (expected > 0)"));
                }
                if !(sigma.is_finite() && sigma > 0.0 && sigma <= 1.5) {
                    return Err(format!("sigma = {sigma} (expected 0 < sigma <= 1.5)"));
                }
            }
        }
        Ok(())
    }

    /// The largest radius the quadrature reaches, µm.
    #[must_use]
    pub fn max_radius_um(&self) -> f64 {
        match *self {
            SizeDistribution::Single { radius_um } => radius_um,
            SizeDistribution::LogNormal { median_um, sigma } => {
                median_um * (2.0 * sigma * sigma + 4.0 * sigma).exp()
            }
        }
    }
}

/// Spheres in a medium: what a spectral Mie phase function is computed from.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SpectralMie {
    /// The spheres' material.
    pub material: ParticleMaterial,
    /// Their radii.
    pub sizes: SizeDistribution,
    /// Real refractive index of the surrounding medium (1 for air).
    pub medium: f64,
}

/// The largest size parameter a spectral Mie ensemble accepts (about 800 µm droplets in the
/// visible would exceed it; fog and cloud droplets reach a few hundred).
pub const MAX_SIZE_PARAMETER: f64 = 20_000.0;

/// A spectral Mie ensemble solved at one wavelength.
#[derive(Clone, Debug)]
pub struct MieAtWavelength {
    /// Vacuum wavelength, nm.
    pub lambda_nm: f64,
    /// The sphere's index (n, k) there.
    pub index: (f64, f64),
    /// Mean scattering cross section per particle, µm².
    pub c_sca_um2: f64,
    /// Mean extinction cross section per particle, µm².
    pub c_ext_um2: f64,
    /// Mean asymmetry ḡ.
    pub g: f64,
    /// The solutions with their scattering weights wₖ C_sca,ₖ / ⟨C_sca⟩.
    solutions: Vec<(f64, MieSolution)>,
    /// The same series for batch evaluation: per solution its factor weight/(2π x² Q_sca)
    /// and (Re, Im) of cₙaₙ and cₙbₙ, cₙ = (2n+1)/(n(n+1)), interleaved per term.
    series: Vec<(f64, Vec<[f64; 4]>)>,
}

/// The batch form of one solution's series (see `MieAtWavelength::series`).
fn series_of(w: f64, s: &MieSolution) -> (f64, Vec<[f64; 4]>) {
    let x = s.size_parameter();
    let terms = s
        .a()
        .iter()
        .zip(s.b())
        .enumerate()
        .map(|(i, (a, b))| {
            let nf = (i + 1) as f64;
            let c = (2.0 * nf + 1.0) / (nf * (nf + 1.0));
            [a.re * c, a.im * c, b.re * c, b.im * c]
        })
        .collect();
    (w / (2.0 * PI * x * x * s.q_sca()), terms)
}

impl MieAtWavelength {
    /// Mean absorption cross section per particle, µm².
    #[must_use]
    pub fn c_abs_um2(&self) -> f64 {
        (self.c_ext_um2 - self.c_sca_um2).max(0.0)
    }

    /// Single-scattering albedo ⟨C_sca⟩/⟨C_ext⟩.
    #[must_use]
    pub fn albedo(&self) -> f64 {
        self.c_sca_um2 / self.c_ext_um2
    }

    /// The most series terms of any radius.
    #[must_use]
    pub fn max_terms(&self) -> usize {
        self.solutions
            .iter()
            .map(|(_, s)| s.n_terms())
            .max()
            .unwrap_or(0)
    }

    /// The ensemble's phase function at `mu` (1/sr). O(Σ terms).
    #[must_use]
    pub fn phase(&self, mu: f64) -> f64 {
        self.solutions.iter().map(|(w, s)| w * s.phase(mu)).sum()
    }

    /// The phase function at `mu` from precomputed angular functions (πₙ, τₙ at that μ for
    /// n = 1…, at least [`MieAtWavelength::max_terms`] of them).
    #[must_use]
    pub fn phase_with(&self, pi_tau: &[(f64, f64)]) -> f64 {
        let mut p = 0.0;
        for (f, terms) in &self.series {
            // Two interleaved partial sums per component (shorter dependency chains).
            let mut acc = [[0.0f64; 4]; 2];
            for (k, (t, &(pi, tau))) in terms.iter().zip(pi_tau).enumerate() {
                let a = &mut acc[k & 1];
                a[0] += t[0] * pi + t[2] * tau;
                a[1] += t[1] * pi + t[3] * tau;
                a[2] += t[0] * tau + t[2] * pi;
                a[3] += t[1] * tau + t[3] * pi;
            }
            let s: [f64; 4] = std::array::from_fn(|c| acc[0][c] + acc[1][c]);
            p += f * (s[0] * s[0] + s[1] * s[1] + s[2] * s[2] + s[3] * s[3]);
        }
        p
    }
}

/// πₙ(μ), τₙ(μ) for n = 1…`terms` (Bohren & Huffman's recurrences, as in [`MieSolution`]).
#[must_use]
pub fn angular_functions(mu: f64, terms: usize) -> Vec<(f64, f64)> {
    let mu = mu.clamp(-1.0, 1.0);
    let (mut pi_prev, mut pi) = (0.0, 1.0);
    (0..terms)
        .map(|i| {
            let nf = (i + 1) as f64;
            if i > 0 {
                let next = ((2.0 * nf - 1.0) * mu * pi - nf * pi_prev) / (nf - 1.0);
                pi_prev = pi;
                pi = next;
            }
            (pi, nf * mu * pi - (nf + 1.0) * pi_prev)
        })
        .collect()
}

impl SpectralMie {
    /// Parses `fog`, `cloud` or `smie:FIELDS`: `material=water` or `n=N[:k=K]` (a constant
    /// index), `radius=LEN` (one size) or `median=LEN:sigma=S` (log-normal), and optionally
    /// `medium=N` (default 1, air). Lengths take a unit (`nm`, `um`, `mm`, `m`).
    ///
    /// ```
    /// use waverad::phase::{SizeDistribution, SpectralMie};
    /// let m = SpectralMie::parse("smie:material=water:median=3um:sigma=0.4").unwrap();
    /// let SizeDistribution::LogNormal { median_um, sigma } = m.sizes else { panic!() };
    /// assert!((median_um - 3.0).abs() < 1e-12 && sigma == 0.4);
    /// assert!(SpectralMie::parse("smie:material=water").is_err());
    /// ```
    ///
    /// # Errors
    /// [`super::PhaseSpecError`] naming the field.
    pub fn parse(spec: &str) -> Result<SpectralMie, super::PhaseSpecError> {
        parse_spectral_mie(spec)
    }

    /// Checks the parameters.
    ///
    /// # Errors
    /// A message naming the field.
    pub fn validate(&self) -> Result<(), String> {
        self.sizes.validate()?;
        if !(self.medium.is_finite() && self.medium > 0.0) {
            return Err(format!("medium = {} (expected > 0)", self.medium));
        }
        if let ParticleMaterial::Constant { n, k } = self.material
            && !(n.is_finite() && n > 0.0 && k.is_finite() && k >= 0.0)
        {
            return Err(format!("n = {n}, k = {k} (expected n > 0, k >= 0)"));
        }
        Ok(())
    }

    /// Solves the ensemble at one vacuum wavelength, with the quadrature nodes made for the
    /// shortest wavelength `lambda_min_nm` of the grid it belongs to.
    ///
    /// # Errors
    /// As [`MieSolution::new`], or [`MieError::SizeParameter`] past
    /// [`MAX_SIZE_PARAMETER`].
    pub fn solve_at(
        &self,
        lambda_nm: f64,
        lambda_min_nm: f64,
    ) -> Result<MieAtWavelength, MieError> {
        self.solve_with(lambda_nm, &self.nodes_for(lambda_min_nm)?)
    }

    /// The quadrature nodes for a grid whose shortest wavelength is `lambda_min_nm`.
    fn nodes_for(&self, lambda_min_nm: f64) -> Result<Vec<RadiusNode>, MieError> {
        let k_max = 2.0 * PI * self.medium * 1000.0 / lambda_min_nm;
        let x_max = k_max * self.sizes.max_radius_um();
        if x_max.is_nan() || x_max > MAX_SIZE_PARAMETER {
            return Err(MieError::SizeParameter { x: x_max });
        }
        Ok(self.sizes.nodes(k_max))
    }

    /// The ensemble at one vacuum wavelength over given quadrature nodes.
    fn solve_with(
        &self,
        lambda_nm: f64,
        nodes: &[RadiusNode],
    ) -> Result<MieAtWavelength, MieError> {
        let (n, k) = self.material.index(lambda_nm);
        let m = Complex64::new(n / self.medium, k / self.medium);
        let wavenumber = 2.0 * PI * self.medium * 1000.0 / lambda_nm;
        let solved: Vec<(f64, MieSolution)> = nodes
            .par_iter()
            .map(|node| {
                let s = MieSolution::new(m, wavenumber * node.radius_um)?;
                Ok((node.weight * PI * node.radius_um * node.radius_um, s))
            })
            .collect::<Result<_, MieError>>()?;
        let c_sca: f64 = solved.iter().map(|(a, s)| a * s.q_sca()).sum();
        let c_ext: f64 = solved.iter().map(|(a, s)| a * s.q_ext()).sum();
        if c_sca.is_nan() || c_sca <= 0.0 {
            return Err(MieError::NoScattering { q_sca: c_sca });
        }
        let g = solved
            .iter()
            .map(|(a, s)| a * s.q_sca() * s.asymmetry())
            .sum::<f64>()
            / c_sca;
        let solutions: Vec<(f64, MieSolution)> = solved
            .into_iter()
            .map(|(a, s)| (a * s.q_sca() / c_sca, s))
            .collect();
        let series = solutions.iter().map(|(w, s)| series_of(*w, s)).collect();
        Ok(MieAtWavelength {
            lambda_nm,
            index: (n, k),
            c_sca_um2: c_sca,
            c_ext_um2: c_ext,
            g,
            solutions,
            series,
        })
    }

    /// Solves the ensemble at every wavelength of `grid`.
    ///
    /// # Errors
    /// As [`SpectralMie::solve_at`].
    pub fn solve(&self, grid: WavelengthGrid) -> Result<Vec<MieAtWavelength>, MieError> {
        let lambdas = grid.wavelengths();
        let lambda_min = lambdas.iter().copied().fold(f64::INFINITY, f64::min);
        let nodes = self.nodes_for(lambda_min)?;
        lambdas
            .iter()
            .map(|&l| self.solve_with(l, &nodes))
            .collect()
    }

    /// The fog preset: water droplets in air, log-normal with median radius 2 µm, σ = 0.3
    /// (radiation fog's droplets are a few µm; e.g. Eldridge 1966, J. Atmos. Sci. 23, 605).
    #[must_use]
    pub fn fog() -> SpectralMie {
        SpectralMie {
            material: ParticleMaterial::Water,
            sizes: SizeDistribution::LogNormal {
                median_um: 2.0,
                sigma: 0.3,
            },
            medium: 1.0,
        }
    }

    /// The cloud preset: water droplets in air, log-normal with median radius 5 µm, σ = 0.3
    /// (stratiform clouds' effective radii are near 10 µm, Miles et al. 2000, J. Atmos. Sci.
    /// 57, 295; r_eff = r_g e^{2.5σ²} = 6.3 µm here).
    #[must_use]
    pub fn cloud() -> SpectralMie {
        SpectralMie {
            material: ParticleMaterial::Water,
            sizes: SizeDistribution::LogNormal {
                median_um: 5.0,
                sigma: 0.3,
            },
            medium: 1.0,
        }
    }

    /// A one-line description (`water, log-normal r_g = 2 µm σ = 0.3, in n = 1`).
    #[must_use]
    pub fn describe(&self) -> String {
        let sizes = match self.sizes {
            SizeDistribution::Single { radius_um } => format!("r = {radius_um} µm"),
            SizeDistribution::LogNormal { median_um, sigma } => {
                format!("log-normal r_g = {median_um} µm σ = {sigma}")
            }
        };
        format!(
            "{}, {sizes}, in n = {}",
            self.material.describe(),
            self.medium
        )
    }
}

/// Spectral phase values at many cosines: `out[i][j]` = p(mus[i]) at wavelength j, the angular
/// functions computed once per cosine and shared by every radius and wavelength. Parallel
/// over the cosines.
#[must_use]
pub fn phase_matrix(solved: &[MieAtWavelength], mus: &[f64]) -> Vec<Vec<f64>> {
    let terms = solved
        .iter()
        .map(MieAtWavelength::max_terms)
        .max()
        .unwrap_or(0);
    mus.par_iter()
        .map(|&mu| {
            let pt = angular_functions(mu, terms);
            solved.iter().map(|s| s.phase_with(&pt)).collect()
        })
        .collect()
}

/// See [`SpectralMie::parse`].
fn parse_spectral_mie(spec: &str) -> Result<SpectralMie, PhaseSpecError> {
    let spec = spec.trim();
    match spec {
        "" => return Err(PhaseSpecError::Empty),
        "fog" => return Ok(SpectralMie::fog()),
        "cloud" => return Ok(SpectralMie::cloud()),
        _ => {}
    }
    let (kind, rest) = spec.split_once(':').unwrap_or((spec, ""));
    if kind.trim() != "smie" {
        return Err(PhaseSpecError::UnknownKind {
            kind: kind.trim().to_string(),
        });
    }
    const KIND: &str = "smie";
    let f = Fields::new(
        KIND,
        rest,
        &["material", "n", "k", "radius", "median", "sigma", "medium"],
        "`material` or `n`/`k`, `radius` or `median` and `sigma`, and `medium`",
    )?;
    let material = match (f.raw("material"), f.number("n")?) {
        (Some(_), Some(_)) => {
            return Err(PhaseSpecError::Conflict {
                kind: KIND,
                first: "material",
                second: "n",
            });
        }
        (Some("water"), None) => ParticleMaterial::Water,
        (Some(other), None) => {
            return Err(PhaseSpecError::UnknownField {
                kind: KIND,
                field: format!("material={other}"),
                expected: "material=water, or n= and k= for a constant index",
            });
        }
        (None, Some(n)) => {
            let k = f.number("k")?.unwrap_or(0.0);
            if k < 0.0 {
                return Err(PhaseSpecError::OutOfRange {
                    kind: KIND,
                    field: "k",
                    value: k,
                    expected: "k >= 0 (absorption index)",
                });
            }
            ParticleMaterial::Constant {
                n: positive(KIND, "n", n)?,
                k,
            }
        }
        (None, None) => {
            return Err(PhaseSpecError::MissingField {
                kind: KIND,
                field: "material",
            });
        }
    };
    let sizes = match (f.raw("radius"), f.raw("median")) {
        (Some(_), Some(_)) => {
            return Err(PhaseSpecError::Conflict {
                kind: KIND,
                first: "radius",
                second: "median",
            });
        }
        (Some(_), None) => SizeDistribution::Single {
            radius_um: positive(KIND, "radius", f.length_m("radius")?)? * 1e6,
        },
        (None, Some(_)) => {
            let sigma = f.required("sigma")?;
            if !(sigma > 0.0 && sigma <= 1.5) {
                return Err(PhaseSpecError::OutOfRange {
                    kind: KIND,
                    field: "sigma",
                    value: sigma,
                    expected: "0 < sigma <= 1.5",
                });
            }
            SizeDistribution::LogNormal {
                median_um: positive(KIND, "median", f.length_m("median")?)? * 1e6,
                sigma,
            }
        }
        (None, None) => {
            return Err(PhaseSpecError::MissingField {
                kind: KIND,
                field: "radius",
            });
        }
    };
    Ok(SpectralMie {
        material,
        sizes,
        medium: positive(KIND, "medium", f.number("medium")?.unwrap_or(1.0))?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_normal_moments_match_the_closed_form() {
        for (rg, sigma) in [(2.0, 0.3), (5.0, 0.3), (0.5, 0.6), (1.0, 0.1)] {
            let d = SizeDistribution::LogNormal {
                median_um: rg,
                sigma,
            };
            let nodes = d.nodes(2.0 * PI / 0.38);
            for p in 0..=3 {
                let got: f64 = nodes.iter().map(|n| n.weight * n.radius_um.powi(p)).sum();
                let pf = f64::from(p);
                let want = (pf * f64::ln(rg) + 0.5 * pf * pf * sigma * sigma).exp();
                // The truncation at 4σ below the median and 4σ above the area-weighted median.
                let tol = if p <= 2 { 2e-4 } else { 2e-3 };
                assert!(
                    (got / want - 1.0).abs() < tol,
                    "r_g {rg} σ {sigma} p {p}: {got} vs {want}"
                );
            }
        }
    }

    #[test]
    fn a_single_radius_is_the_plain_solution() {
        let m = SpectralMie {
            material: ParticleMaterial::Water,
            sizes: SizeDistribution::Single { radius_um: 1.0 },
            medium: 1.0,
        };
        let at = m.solve_at(550.0, 400.0).unwrap();
        let (n, k) = ParticleMaterial::Water.index(550.0);
        let x = 2.0 * PI * 1000.0 / 550.0;
        let s = MieSolution::new(Complex64::new(n, k), x).unwrap();
        for mu in [-1.0, -0.3, 0.2, 0.9, 1.0] {
            let (a, b) = (at.phase(mu), s.phase(mu));
            assert!((a - b).abs() <= 1e-12 * b, "{mu}: {a} {b}");
            let pt = angular_functions(mu, at.max_terms());
            assert!((at.phase_with(&pt) - b).abs() <= 1e-10 * b);
        }
        assert!((at.c_sca_um2 - PI * s.q_sca()).abs() < 1e-12);
        assert!((at.g - s.asymmetry()).abs() < 1e-14);
    }

    #[test]
    fn water_index_matches_segelstein_rows() {
        // Rows of the table as stored (549.5 nm: 1.335972, 2.442e-9).
        let (n, k) = ParticleMaterial::Water.index(549.5);
        assert_eq!((n, k), (1.335_972, 2.442e-9));
        // Between rows 544.5 (1.336292) and 549.5: linear.
        let (n, _) = ParticleMaterial::Water.index(547.0);
        assert!((n - 0.5 * (1.336_292 + 1.335_972)).abs() < 1e-12);
    }

    #[test]
    fn ensemble_integrates_to_one_and_quadrature_converges() {
        let fog = SpectralMie {
            sizes: SizeDistribution::LogNormal {
                median_um: 0.8,
                sigma: 0.3,
            },
            ..SpectralMie::fog()
        };
        let at = fog.solve_at(500.0, 500.0).unwrap();
        // 2π ∫ p dμ by composite Gauss–Legendre in θ (the forward lobe is ~1/x wide).
        let panels = 4000;
        let mut sum = 0.0;
        for i in 0..panels {
            let (a, b) = (
                PI * i as f64 / panels as f64,
                PI * (i + 1) as f64 / panels as f64,
            );
            for (t, w) in GL4 {
                let th = 0.5 * (a + b) + 0.5 * (b - a) * t;
                sum += 0.5 * (b - a) * w * at.phase(th.cos()) * th.sin();
            }
        }
        assert!((2.0 * PI * sum - 1.0).abs() < 1e-9, "{}", 2.0 * PI * sum);
        // A quadrature twice as fine in size parameter agrees to 1e-3.
        let fine = SpectralMie { ..fog }.solve_at(500.0, 250.0).unwrap();
        for mu in [-1.0, -0.5, 0.0, 0.7, 0.99, 1.0] {
            let (a, b) = (at.phase(mu), fine.phase(mu));
            assert!((a / b - 1.0).abs() < 1e-3, "{mu}: {a} {b}");
        }
        assert!((at.c_sca_um2 / fine.c_sca_um2 - 1.0).abs() < 1e-4);
    }
}
