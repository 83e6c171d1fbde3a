//! Wavelength sampling for spectral rendering and the conversion of sampled radiance to XYZ.
//!
//! Two modes (see [`SpectralMode`]): hero-wavelength sampling (Wilkie et al. 2014, as pbrt-v4
//! uses it: one uniformly drawn hero wavelength and `HERO_COUNT − 1` companions rotated by equal
//! steps over the range, so the set is stratified) or the full spectrum on the render grid (the
//! seed method: every path carries every grid wavelength). Spectra on the grid are read at a
//! sampled wavelength by linear interpolation; in full mode the sampled wavelengths are the grid
//! wavelengths themselves.

use crate::spectrum::WavelengthGrid;
use crate::spectrum::cie::{ObserverKind, observer};

/// Wavelengths per path in hero mode.
pub const HERO_COUNT: usize = 4;

/// How paths carry wavelengths.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum SpectralMode {
    /// Hero wavelength with stratified companions.
    Hero,
    /// Every wavelength of the render grid.
    Full,
}

/// A set of sampled wavelengths and where they fall on the render grid.
#[derive(Clone, Debug)]
pub struct Wavelengths {
    /// Wavelengths in nm.
    pub lambda: Vec<f64>,
    /// Lower grid index of each.
    pub index: Vec<usize>,
    /// Interpolation weight of the upper neighbour.
    pub frac: Vec<f64>,
    /// Weight of each wavelength in the XYZ estimate: colour-matching values times
    /// 1 / (pdf · count) (hero) or the quadrature weight (full), divided by ∫ȳ dλ.
    pub xyz_weight: Vec<[f64; 3]>,
    /// Whether the companions were terminated (after a dispersive interface): only the hero
    /// (index 0) carries on, its weight multiplied by the count.
    pub single: bool,
}

/// The render grid with precomputed colour-matching tables.
#[derive(Clone, Debug)]
pub struct SpectralSampler {
    /// The render grid.
    pub grid: WavelengthGrid,
    /// The mode.
    pub mode: SpectralMode,
    /// x̄, ȳ, z̄ on the grid, already divided by ∫ȳ dλ over the grid and multiplied by the
    /// trapezoid step: Σ L·w = XYZ with Y = 1 for a flat unit spectrum.
    grid_weights: Vec<[f64; 3]>,
    /// ∫ȳ dλ over the range (nm).
    y_integral: f64,
}

/// The CIE 1931 2° colour-matching functions at `lambda_nm` (linear interpolation of the 1 nm
/// table; zero outside it).
#[must_use]
pub fn cmf(lambda_nm: f64) -> [f64; 3] {
    let o = observer(ObserverKind::Cie1931TwoDegree);
    [
        o.x_bar.at(lambda_nm),
        o.y_bar.at(lambda_nm),
        o.z_bar.at(lambda_nm),
    ]
}

impl SpectralSampler {
    /// A sampler over `grid` (at least two wavelengths).
    #[must_use]
    pub fn new(grid: WavelengthGrid, mode: SpectralMode) -> SpectralSampler {
        let n = grid.len;
        let step = grid.step_nm;
        // Trapezoid weights on the grid.
        let w = |i: usize| {
            if n == 1 {
                step
            } else if i == 0 || i == n - 1 {
                0.5 * step
            } else {
                step
            }
        };
        let raw: Vec<[f64; 3]> = (0..n).map(|i| cmf(grid.wavelength(i))).collect();
        let y_grid: f64 = (0..n).map(|i| raw[i][1] * w(i)).sum();
        let grid_weights = (0..n)
            .map(|i| {
                let k = w(i) / y_grid;
                [raw[i][0] * k, raw[i][1] * k, raw[i][2] * k]
            })
            .collect();
        // The continuous integral for hero sampling, on a fine 0.1 nm trapezoid.
        let (a, b) = (grid.start_nm, grid.end_nm());
        let m = (((b - a) / 0.1).round() as usize).max(1);
        let h = (b - a) / m as f64;
        let y_integral = (0..=m)
            .map(|k| {
                let wk = if k == 0 || k == m { 0.5 } else { 1.0 };
                wk * cmf(a + k as f64 * h)[1]
            })
            .sum::<f64>()
            * h;
        SpectralSampler {
            grid,
            mode,
            grid_weights,
            y_integral,
        }
    }

    /// Wavelengths per path.
    #[must_use]
    pub fn count(&self) -> usize {
        match self.mode {
            SpectralMode::Hero => HERO_COUNT,
            SpectralMode::Full => self.grid.len,
        }
    }

    /// An empty set to be filled by [`SpectralSampler::sample`].
    #[must_use]
    pub fn empty(&self) -> Wavelengths {
        let m = self.count();
        Wavelengths {
            lambda: vec![0.0; m],
            index: vec![0; m],
            frac: vec![0.0; m],
            xyz_weight: vec![[0.0; 3]; m],
            single: false,
        }
    }

    /// Draws the wavelengths of a path from one uniform number (ignored in full mode).
    pub fn sample(&self, u: f64, out: &mut Wavelengths) {
        out.single = false;
        match self.mode {
            SpectralMode::Full => {
                for i in 0..self.grid.len {
                    out.lambda[i] = self.grid.wavelength(i);
                    out.index[i] = i;
                    out.frac[i] = 0.0;
                    out.xyz_weight[i] = self.grid_weights[i];
                }
            }
            SpectralMode::Hero => {
                let (a, b) = (self.grid.start_nm, self.grid.end_nm());
                let range = b - a;
                let inv = range / (HERO_COUNT as f64 * self.y_integral);
                for j in 0..HERO_COUNT {
                    let v = (u + j as f64 / HERO_COUNT as f64).fract();
                    let l = a + v * range;
                    out.lambda[j] = l;
                    let x = ((l - a) / self.grid.step_nm).clamp(0.0, (self.grid.len - 1) as f64);
                    let i = (x.floor() as usize).min(self.grid.len.saturating_sub(2));
                    out.index[j] = i;
                    out.frac[j] = (x - i as f64).clamp(0.0, 1.0);
                    let c = cmf(l);
                    out.xyz_weight[j] = [c[0] * inv, c[1] * inv, c[2] * inv];
                }
            }
        }
    }

    /// Reads a grid spectrum at the sampled wavelengths.
    pub fn lookup(values: &[f64], w: &Wavelengths, out: &mut [f64]) {
        for j in 0..w.lambda.len() {
            let i = w.index[j];
            let t = w.frac[j];
            out[j] = if t == 0.0 || i + 1 >= values.len() {
                values[i.min(values.len() - 1)]
            } else {
                values[i] * (1.0 - t) + values[i + 1] * t
            };
        }
    }

    /// Terminates the companion wavelengths (after a wavelength-dependent specular event).
    pub fn terminate_secondary(w: &mut Wavelengths) {
        if w.single {
            return;
        }
        w.single = true;
        let m = w.lambda.len() as f64;
        w.xyz_weight[0] = w.xyz_weight[0].map(|c| c * m);
        for j in 1..w.lambda.len() {
            w.xyz_weight[j] = [0.0; 3];
        }
    }

    /// XYZ of sampled radiance `l` (one value per sampled wavelength).
    #[must_use]
    pub fn to_xyz(l: &[f64], w: &Wavelengths) -> [f64; 3] {
        let mut xyz = [0.0; 3];
        for j in 0..l.len() {
            let wj = w.xyz_weight[j];
            xyz[0] += l[j] * wj[0];
            xyz[1] += l[j] * wj[1];
            xyz[2] += l[j] * wj[2];
        }
        xyz
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// A flat unit spectrum gives Y = 1 in both modes (hero on average, exactly in full).
    #[test]
    fn flat_unit_spectrum_has_unit_luminance() {
        let grid = WavelengthGrid::parse("380:780:5").unwrap();
        let full = SpectralSampler::new(grid, SpectralMode::Full);
        let mut w = full.empty();
        full.sample(0.3, &mut w);
        let ones = vec![1.0; w.lambda.len()];
        let y = SpectralSampler::to_xyz(&ones, &w)[1];
        assert!((y - 1.0).abs() < 1e-12, "{y}");
        let hero = SpectralSampler::new(grid, SpectralMode::Hero);
        let mut w = hero.empty();
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        let n = 200_000;
        let mut acc = [0.0; 3];
        for _ in 0..n {
            hero.sample(rng.random(), &mut w);
            let xyz = SpectralSampler::to_xyz(&[1.0; HERO_COUNT], &w);
            for c in 0..3 {
                acc[c] += xyz[c] / n as f64;
            }
        }
        assert!((acc[1] - 1.0).abs() < 2e-3, "{acc:?}");
        // Against the full-grid estimate of the same flat spectrum (x̄, z̄ too).
        let mut wf = full.empty();
        full.sample(0.0, &mut wf);
        let f = SpectralSampler::to_xyz(&vec![1.0; grid.len], &wf);
        for c in 0..3 {
            assert!(
                (acc[c] - f[c]).abs() < 5e-3 * f[c].max(1.0),
                "{acc:?} vs {f:?}"
            );
        }
    }

    /// Hero estimates of a smooth spectrum converge to its continuous XYZ (a 0.01 nm
    /// trapezoid of the interpolated spectrum times the 1 nm CMF table, over ∫ȳ), and the
    /// companions are stratified; the 5 nm grid quadrature of full mode agrees to its own
    /// discretisation error (z̄ is the sharpest: 0.3 %).
    #[test]
    fn hero_matches_quadrature_for_a_smooth_spectrum() {
        let grid = WavelengthGrid::parse("380:780:5").unwrap();
        let s: Vec<f64> = (0..grid.len)
            .map(|i| 1.0 + 0.8 * (grid.wavelength(i) / 40.0).sin())
            .collect();
        let spectrum = crate::spectrum::Spectrum::new(grid, s.clone());
        let (a, b) = (grid.start_nm, grid.end_nm());
        let m = 40_000;
        let h = (b - a) / m as f64;
        let (mut num, mut ybar) = ([0.0; 3], 0.0);
        for k in 0..=m {
            let wk = if k == 0 || k == m { 0.5 } else { 1.0 } * h;
            let l = a + k as f64 * h;
            let c = cmf(l);
            for j in 0..3 {
                num[j] += wk * c[j] * spectrum.at(l);
            }
            ybar += wk * c[1];
        }
        let reference = num.map(|v| v / ybar);
        let full = SpectralSampler::new(grid, SpectralMode::Full);
        let mut wf = full.empty();
        full.sample(0.0, &mut wf);
        let quadrature = SpectralSampler::to_xyz(&s, &wf);
        for c in 0..3 {
            assert!(
                (quadrature[c] - reference[c]).abs() < 4e-3 * reference[c],
                "{quadrature:?} vs {reference:?}"
            );
        }
        let hero = SpectralSampler::new(grid, SpectralMode::Hero);
        let mut w = hero.empty();
        let mut l = [0.0; HERO_COUNT];
        let mut acc = [0.0; 3];
        let n = 100_000;
        for k in 0..n {
            hero.sample((k as f64 + 0.5) / n as f64, &mut w);
            let mut sorted = w.lambda.clone();
            sorted.sort_by(f64::total_cmp);
            for p in sorted.windows(2) {
                assert!((p[1] - p[0] - 100.0).abs() < 1e-9);
            }
            SpectralSampler::lookup(&s, &w, &mut l);
            let xyz = SpectralSampler::to_xyz(&l, &w);
            for c in 0..3 {
                acc[c] += xyz[c] / n as f64;
            }
        }
        for c in 0..3 {
            assert!(
                (acc[c] - reference[c]).abs() < 5e-4 * reference[c],
                "{acc:?} vs {reference:?}"
            );
        }
    }
}
