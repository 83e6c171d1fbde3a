//! Homogeneous media in the renderer (DESIGN §5 "media"): spectral σ_s and σ_a, and a phase
//! function that is analytic, tabulated, or a compressed μ-only spectral asset.
//!
//! **Spectral free flight.** A path carries several wavelengths, and a spectral σ_t gives each
//! its own transmittance. One distance serves them all by one-sample multiple importance
//! sampling over the path's wavelengths (the "hero wavelength" estimator of Wilkie et al.
//! 2014 applied to distances): a wavelength j is chosen uniformly, t is drawn from
//! σ_t,j e^{−σ_t,j t}, and every wavelength k is weighted against the mixture of all of them,
//! p̄(t) = (1/m)Σⱼ σ_t,j e^{−σ_t,j t}: by σ_s,k e^{−σ_t,k t}/p̄(t) at a scattering event, by
//! e^{−σ_t,k d}/P̄(d), P̄(d) = (1/m)Σⱼ e^{−σ_t,j d}, when the flight reaches the surface at d.
//! With a grey σ_t this is the classic estimator (albedo at an event, 1 through).
//!
//! **Spectral phase sampling.** The same mixture over the path's wavelengths: one is chosen,
//! a direction is drawn from its (interpolated) phase function, and each wavelength k is
//! weighted by p(μ, λ_k)/p̄(μ), p̄ the mixture of the normalised densities. A compressed
//! μ-only phase function ([`MuSampler`]) is sampled through its cells exactly: the
//! reconstruction at each render-grid wavelength (clamped at zero, what the asset evaluates)
//! gives a CDF over the 2^J cells; a cell is drawn from it, μ uniformly within the cell's band
//! and φ uniformly, so the density of the direction is p̃(cell, λ)/Z(λ), Z = Σ p̃ ΔΩ, exactly.
//! Between grid wavelengths the density is the linear blend of its two neighbours', sampled as
//! that two-component mixture.

use std::f64::consts::PI;
use std::sync::Arc;

use super::spectral::Wavelengths;
use crate::phase::{PhaseFunction, PhaseSample};
use crate::quantity::phase_mu::MuPhase;
use crate::spectrum::WavelengthGrid;
use crate::wavelet::line::LineSpace;

/// A compressed μ-only phase function cut to the render grid, with one CDF per wavelength.
#[derive(Debug)]
pub struct MuSampler {
    space: Arc<LineSpace>,
    /// `values[i * cells + c]`: p̃ at render-grid wavelength i in cell c (1/sr, ≥ 0).
    values: Vec<f64>,
    /// `cdf[i * (cells + 1) + c]`: Σ_{c' < c} p̃ ΔΩ / Z(i).
    cdf: Vec<f64>,
    /// Z(i) = Σ p̃ ΔΩ (1 for an uncompressed normalised function).
    integrals: Vec<f64>,
    cells: usize,
}

impl MuSampler {
    /// The reconstruction of `c` at every wavelength of `grid` (linear in λ between the
    /// asset's own samples, constant beyond its ends).
    ///
    /// # Errors
    /// A message when the function is zero at some render wavelength (nothing to sample).
    pub fn new(c: &MuPhase, grid: WavelengthGrid) -> Result<MuSampler, String> {
        let cells = c.space.cells();
        let recon = c.reconstruct();
        let src = c.grid;
        let mut values = vec![0.0; grid.len * cells];
        for i in 0..grid.len {
            let t = ((grid.wavelength(i) - src.start_nm) / src.step_nm)
                .clamp(0.0, (src.len - 1) as f64);
            let lo = (t.floor() as usize).min(src.len - 1);
            let hi = (lo + 1).min(src.len - 1);
            let f = t - lo as f64;
            for (cell, spec) in recon.iter().enumerate() {
                values[i * cells + cell] = spec[lo] * (1.0 - f) + spec[hi] * f;
            }
        }
        let mut cdf = vec![0.0; grid.len * (cells + 1)];
        let mut integrals = vec![0.0; grid.len];
        for i in 0..grid.len {
            let row = &mut cdf[i * (cells + 1)..(i + 1) * (cells + 1)];
            let mut acc = 0.0;
            for cell in 0..cells {
                row[cell] = acc;
                acc += values[i * cells + cell] * c.space.solid_angles()[cell];
            }
            if !(acc > 0.0 && acc.is_finite()) {
                return Err(format!(
                    "the phase function is zero at {} nm: nothing to sample",
                    grid.wavelength(i)
                ));
            }
            for v in row.iter_mut() {
                *v /= acc;
            }
            row[cells] = 1.0;
            integrals[i] = acc;
        }
        Ok(MuSampler {
            space: c.space.clone(),
            values,
            cdf,
            integrals,
            cells,
        })
    }

    /// p̃ at cosine `mu` and render-grid wavelength `i` (1/sr).
    #[must_use]
    pub fn eval_at(&self, mu: f64, i: usize) -> f64 {
        self.values[i * self.cells + self.space.cell_of(mu)]
    }

    /// The normalised density p̃/Z at `mu` for render-grid wavelength `i` (1/sr).
    #[must_use]
    pub fn pdf_at(&self, mu: f64, i: usize) -> f64 {
        self.eval_at(mu, i) / self.integrals[i]
    }

    /// ∫ p̃ dΩ at render-grid wavelength `i` (1 before compression, to the cell quadrature).
    #[must_use]
    pub fn integral(&self, i: usize) -> f64 {
        self.integrals[i]
    }

    /// A cosine drawn from the density at render-grid wavelength `i` with one uniform `u`: a
    /// cell by its CDF, then μ uniform within the cell's band from `u` rescaled within the
    /// cell's share.
    #[must_use]
    pub fn sample_at(&self, i: usize, u: f64) -> f64 {
        let row = &self.cdf[i * (self.cells + 1)..(i + 1) * (self.cells + 1)];
        let u = u.clamp(0.0, 1.0);
        // The cell whose CDF interval holds u (an empty cell never does: its interval has
        // zero width and the search moves past it).
        let c = row[1..].partition_point(|&v| v <= u).min(self.cells - 1);
        let (a, b) = (row[c], row[c + 1]);
        let f = if b > a {
            ((u - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let (hi, lo) = self.space.cell_mu(c);
        (hi + (lo - hi) * f).clamp(-1.0, 1.0)
    }
}

/// A medium's phase function.
#[derive(Debug)]
pub enum MediumPhase {
    /// The same at every wavelength (analytic, Mie at one wavelength, a measured table).
    Grey(PhaseFunction),
    /// A compressed μ-only spectral phase function.
    Spectral(MuSampler),
}

/// A homogeneous medium on the render grid.
#[derive(Debug)]
pub struct MediumModel {
    /// Absorption coefficient per render-grid wavelength, m⁻¹.
    pub sigma_a: Vec<f64>,
    /// Scattering coefficient per render-grid wavelength, m⁻¹.
    pub sigma_s: Vec<f64>,
    /// Phase function.
    pub phase: MediumPhase,
}

/// `value(i)` of a render-grid quantity (`len` grid samples) read at the path's wavelength
/// j: linear between its two grid neighbours, the last sample beyond the end.
#[inline]
fn blend(w: &Wavelengths, j: usize, len: usize, value: impl Fn(usize) -> f64) -> f64 {
    let (i, t) = (w.index[j], w.frac[j]);
    if t == 0.0 || i + 1 >= len {
        value(i.min(len - 1))
    } else {
        value(i) * (1.0 - t) + value(i + 1) * t
    }
}

/// A render-grid array at the path's wavelength j.
#[inline]
fn at(values: &[f64], w: &Wavelengths, j: usize) -> f64 {
    blend(w, j, values.len(), |i| values[i])
}

/// How many of the path's wavelengths are alive (1 after a dispersive event).
#[inline]
fn alive(w: &Wavelengths) -> usize {
    if w.single { 1 } else { w.lambda.len() }
}

/// The outcome of one free flight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Flight {
    /// A scattering event at distance `t`; the throughputs were weighted.
    Scatter(f64),
    /// The flight reached the surface; the throughputs were weighted.
    Through,
}

impl MediumModel {
    /// A grey medium (the same coefficients at every render-grid wavelength).
    #[must_use]
    pub fn grey(n: usize, sigma_a: f64, sigma_s: f64, phase: PhaseFunction) -> MediumModel {
        MediumModel {
            sigma_a: vec![sigma_a; n],
            sigma_s: vec![sigma_s; n],
            phase: MediumPhase::Grey(phase),
        }
    }

    /// σ_t at the path's wavelength j.
    #[must_use]
    pub fn sigma_t(&self, w: &Wavelengths, j: usize) -> f64 {
        at(&self.sigma_a, w, j) + at(&self.sigma_s, w, j)
    }

    /// σ_s at the path's wavelength j.
    #[must_use]
    pub fn sigma_s_at(&self, w: &Wavelengths, j: usize) -> f64 {
        at(&self.sigma_s, w, j)
    }

    /// One free flight towards a surface at distance `t_hit` (∞ when none): `u` chooses the
    /// wavelength and the distance. `beta` (one throughput per path wavelength) is weighted
    /// as the module documentation says.
    pub fn fly(&self, w: &Wavelengths, t_hit: f64, u: [f64; 2], beta: &mut [f64]) -> Flight {
        let m = alive(w);
        let j = ((u[0] * m as f64) as usize).min(m - 1);
        let sj = self.sigma_t(w, j);
        let t = if sj > 0.0 {
            -(1.0 - u[1]).ln() / sj
        } else {
            f64::INFINITY
        };
        if t < t_hit {
            let mut mix = 0.0;
            for k in 0..m {
                let s = self.sigma_t(w, k);
                mix += s * (-s * t).exp();
            }
            mix /= m as f64;
            for (k, b) in beta.iter_mut().enumerate().take(m) {
                let s = self.sigma_t(w, k);
                *b *= at(&self.sigma_s, w, k) * (-s * t).exp() / mix;
            }
            Flight::Scatter(t)
        } else {
            if t_hit.is_finite() {
                let mut mix = 0.0;
                for k in 0..m {
                    mix += (-self.sigma_t(w, k) * t_hit).exp();
                }
                mix /= m as f64;
                for (k, b) in beta.iter_mut().enumerate().take(m) {
                    *b *= (-self.sigma_t(w, k) * t_hit).exp() / mix;
                }
            }
            Flight::Through
        }
    }

    /// The phase function at `mu` for each live path wavelength into `out`, and the density
    /// with which [`MediumModel::scatter`] samples that cosine (for MIS).
    pub fn phase_values(&self, w: &Wavelengths, mu: f64, out: &mut [f64]) -> f64 {
        match &self.phase {
            MediumPhase::Grey(p) => {
                out.fill(p.eval(mu));
                p.pdf(mu)
            }
            MediumPhase::Spectral(s) => {
                let m = alive(w);
                for (k, o) in out.iter_mut().enumerate() {
                    *o = if k < m {
                        spectral_eval(s, w, k, mu)
                    } else {
                        0.0
                    };
                }
                mixture_pdf(s, w, m, mu)
            }
        }
    }

    /// Samples a scattering direction (relative to the propagation direction) with `u` and
    /// weights `beta` by p(μ, λ_k)/p̄(μ) (1 for a grey phase function, whose sampling is
    /// exact). None when nothing can be sampled.
    pub fn scatter(&self, w: &Wavelengths, u: [f64; 3], beta: &mut [f64]) -> Option<PhaseSample> {
        match &self.phase {
            MediumPhase::Grey(p) => p.sample([u[1], u[2]]),
            MediumPhase::Spectral(s) => {
                let m = alive(w);
                // u[0] picks the wavelength and, rescaled, the grid neighbour.
                let x = u[0] * m as f64;
                let j = (x as usize).min(m - 1);
                let r = x - j as f64;
                let (i, t) = (w.index[j], w.frac[j]);
                let g = if t > 0.0 && r < t { i + 1 } else { i };
                let g = g.min(s.integrals.len() - 1);
                let mu = s.sample_at(g, u[1]);
                let pdf = self::mixture_pdf(s, w, m, mu);
                if !(pdf > 0.0 && pdf.is_finite()) {
                    return None;
                }
                for (k, b) in beta.iter_mut().enumerate().take(m) {
                    *b *= spectral_eval(s, w, k, mu) / pdf;
                }
                Some(PhaseSample {
                    mu,
                    phi: 2.0 * PI * u[2],
                    pdf,
                })
            }
        }
    }
}

/// p̃(μ) at the path's wavelength k (linear between grid wavelengths).
fn spectral_eval(s: &MuSampler, w: &Wavelengths, k: usize, mu: f64) -> f64 {
    blend(w, k, s.integrals.len(), |i| s.eval_at(mu, i))
}

/// The density of [`MediumModel::scatter`]'s direction: the mixture over the `m` live
/// wavelengths of each one's two-neighbour blend of normalised grid densities.
#[must_use]
pub fn mixture_pdf(s: &MuSampler, w: &Wavelengths, m: usize, mu: f64) -> f64 {
    let p: f64 = (0..m)
        .map(|k| blend(w, k, s.integrals.len(), |i| s.pdf_at(mu, i)))
        .sum();
    p / m as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quantity::phase_mu::{self, MuTable};
    use crate::render::spectral::{SpectralMode, SpectralSampler};
    use crate::sampling::chi2::{chi2_test, sidak};
    use crate::wavelet::{Mode, Planner};
    use glam::DVec3;
    use rand::{RngExt, SeedableRng};

    /// A compressed spectral HG lobe (g from 0.3 to 0.85 over the grid) and its sampler on a
    /// render grid finer than the asset's.
    fn sampler() -> (MuSampler, WavelengthGrid) {
        let grid = WavelengthGrid::from_range(400.0, 700.0, 25.0).unwrap();
        let space = LineSpace::new(7, "db2", Mode::Periodization).unwrap();
        let g = |lambda: f64| 0.3 + 0.55 * (lambda - 400.0) / 300.0;
        let table = MuTable::from_batch(&space, grid, |mus| {
            mus.iter()
                .map(|&mu| {
                    (0..grid.len)
                        .map(|j| crate::phase::henyey_greenstein(mu, g(grid.wavelength(j))))
                        .collect()
                })
                .collect()
        });
        let plan = Planner::global()
            .plan("db2", Mode::Symmetric, grid.len, 2)
            .unwrap();
        let q = phase_mu::transform(&table, &space);
        let c = phase_mu::compress_to_ratio(&table, &q, &plan, &phase_mu::default_settings(), 6.0);
        let render = WavelengthGrid::from_range(400.0, 700.0, 10.0).unwrap();
        (MuSampler::new(&c, render).unwrap(), render)
    }

    #[test]
    fn cell_sampling_passes_chi2_at_several_wavelengths() {
        let (s, grid) = sampler();
        let tests = 4;
        for i in [0, 7, 19, grid.len - 1] {
            let r = chi2_test(
                |u| {
                    let mu = s.sample_at(i, u[0]);
                    let st = (1.0 - mu * mu).max(0.0).sqrt();
                    let phi = 2.0 * PI * u[1];
                    Some(DVec3::new(st * phi.cos(), st * phi.sin(), mu))
                },
                |d| s.pdf_at(d.z, i),
                PI,
                32,
                8,
                200_000,
                0xC41 + i as u64,
            );
            assert_eq!(r.failures, 0, "λ {i}");
            assert!(
                r.p_value > sidak(0.01, tests),
                "λ index {i}: χ² {} dof {} p {}",
                r.statistic,
                r.dof,
                r.p_value
            );
        }
    }

    #[test]
    fn spectral_scatter_weights_are_unbiased() {
        // E[β_k] = ∫ p̃_k dΩ for every path wavelength, whichever wavelength was sampled, and
        // E[β_k · 1{μ > 0.5}] = ∫_{μ > 0.5} p̃_k dΩ (a plain quadrature over the cells).
        let (s, grid) = sampler();
        let sp = SpectralSampler::new(grid, SpectralMode::Hero);
        let mut w = sp.empty();
        sp.sample(0.123, &mut w);
        let m = w.lambda.len();
        let medium = MediumModel {
            sigma_a: vec![0.0; grid.len],
            sigma_s: vec![1.0; grid.len],
            phase: MediumPhase::Spectral(s),
        };
        let MediumPhase::Spectral(s) = &medium.phase else {
            unreachable!()
        };
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let n = 400_000;
        let (mut all, mut fwd) = (vec![0.0; m], vec![0.0; m]);
        for _ in 0..n {
            let mut beta = vec![1.0; m];
            let u = [rng.random(), rng.random(), rng.random()];
            let ps = medium.scatter(&w, u, &mut beta).unwrap();
            for k in 0..m {
                all[k] += beta[k] / n as f64;
                if ps.mu > 0.5 {
                    fwd[k] += beta[k] / n as f64;
                }
            }
        }
        for k in 0..m {
            let (mut z, mut zf) = (0.0, 0.0);
            for c in 0..s.space.cells() {
                let (hi, lo) = s.space.cell_mu(c);
                let v = spectral_eval(s, &w, k, 0.5 * (hi + lo));
                z += v * s.space.solid_angles()[c];
                // The part of the cell above μ = 0.5.
                let part = (hi.min(1.0) - lo.max(0.5)).max(0.0) * 2.0 * PI;
                zf += v * part;
            }
            assert!((all[k] / z - 1.0).abs() < 0.01, "{k}: {} vs {z}", all[k]);
            assert!((fwd[k] / zf - 1.0).abs() < 0.01, "{k}: {} vs {zf}", fwd[k]);
        }
    }

    #[test]
    fn spectral_free_flight_is_unbiased() {
        // A slab of depth d: E[β_k 1{through}] = e^{−σ_t,k d} and
        // E[β_k 1{scatter}] = σ_s,k/σ_t,k (1 − e^{−σ_t,k d}).
        let grid = WavelengthGrid::from_range(400.0, 700.0, 10.0).unwrap();
        let n = grid.len;
        let medium = MediumModel {
            sigma_a: (0..n).map(|i| 0.1 + 0.02 * i as f64).collect(),
            sigma_s: (0..n).map(|i| 2.0 - 0.05 * i as f64).collect(),
            phase: MediumPhase::Grey(PhaseFunction::HenyeyGreenstein { g: 0.5 }),
        };
        let sp = SpectralSampler::new(grid, SpectralMode::Hero);
        let mut w = sp.empty();
        sp.sample(0.61, &mut w);
        let m = w.lambda.len();
        let d = 0.8;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let trials = 400_000;
        let (mut through, mut scatter) = (vec![0.0; m], vec![0.0; m]);
        for _ in 0..trials {
            let mut beta = vec![1.0; m];
            let f = medium.fly(&w, d, [rng.random(), rng.random()], &mut beta);
            let acc = match f {
                Flight::Through => &mut through,
                Flight::Scatter(t) => {
                    assert!(t < d);
                    &mut scatter
                }
            };
            for k in 0..m {
                acc[k] += beta[k] / trials as f64;
            }
        }
        for k in 0..m {
            let st = medium.sigma_t(&w, k);
            let ss = at(&medium.sigma_s, &w, k);
            let want_t = (-st * d).exp();
            let want_s = ss / st * (1.0 - want_t);
            assert!((through[k] / want_t - 1.0).abs() < 0.01, "{k}");
            assert!((scatter[k] / want_s - 1.0).abs() < 0.01, "{k}");
        }
        // A grey medium gives the classic weights exactly.
        let grey = MediumModel::grey(n, 0.5, 1.5, PhaseFunction::Rayleigh);
        let mut beta = vec![1.0; m];
        assert!(matches!(
            grey.fly(&w, 10.0, [0.3, 0.2], &mut beta),
            Flight::Scatter(_)
        ));
        assert!(beta.iter().all(|b| (b - 0.75).abs() < 1e-12), "{beta:?}");
    }
}
