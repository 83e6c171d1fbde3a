//! Wavelength grids, sampled spectra, resampling, CIE observers and illuminants, colour.

pub mod cie;
pub mod colour;
pub mod file;
mod interp;
pub mod load;

pub use interp::{Extrapolation, Interpolation};

use serde::{Deserialize, Serialize};

/// A uniform wavelength grid: `len` samples from `start_nm` every `step_nm`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WavelengthGrid {
    /// First wavelength, in nanometres.
    pub start_nm: f64,
    /// Spacing, in nanometres (> 0).
    pub step_nm: f64,
    /// Number of samples (≥ 1).
    pub len: usize,
}

/// Why a grid specification is wrong.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GridError {
    /// Not `start:end:step`.
    #[error("grid '{0}' is not START:END:STEP in nm (e.g. 380:775:5)")]
    Syntax(String),
    /// Non-positive step, end before start, non-finite numbers or a non-integral count.
    #[error("grid '{0}': {1}")]
    Invalid(String, &'static str),
}

impl WavelengthGrid {
    /// The grid 380..775 nm every 5 nm (80 samples), waverad's default.
    pub const VISIBLE_80: WavelengthGrid = WavelengthGrid {
        start_nm: 380.0,
        step_nm: 5.0,
        len: 80,
    };

    /// Where `lambda_nm` falls on a grid of at least two samples: the lower sample `i` and
    /// the linear weight `t` of sample `i + 1`, clamped to the grid's ends.
    #[must_use]
    pub fn position(&self, lambda_nm: f64) -> (usize, f64) {
        let n = self.len;
        let x = ((lambda_nm - self.start_nm) / self.step_nm).clamp(0.0, (n - 1) as f64);
        let i = (x.floor() as usize).min(n.saturating_sub(2));
        (i, x - i as f64)
    }

    /// `values` (one per sample) read at `lambda_nm`: linear between samples, the end values
    /// beyond them; a one-sample grid's value everywhere. How the renderer reads a spectrum
    /// at its sampled wavelengths.
    #[must_use]
    pub fn read(&self, values: &[f64], lambda_nm: f64) -> f64 {
        if self.len == 1 {
            return values[0];
        }
        let (i, t) = self.position(lambda_nm);
        values[i] * (1.0 - t) + values[i + 1] * t
    }

    /// A grid from its first and last wavelengths and step.
    ///
    /// # Errors
    /// When the step is not positive, `end < start`, a value is not finite, or
    /// `(end − start)/step` is not a whole number (to 1e-9), or the grid would exceed
    /// 10⁷ samples.
    pub fn from_range(start_nm: f64, end_nm: f64, step_nm: f64) -> Result<Self, GridError> {
        let spec = format!("{start_nm}:{end_nm}:{step_nm}");
        if !(start_nm.is_finite() && end_nm.is_finite() && step_nm.is_finite()) {
            return Err(GridError::Invalid(spec, "values must be finite"));
        }
        if step_nm <= 0.0 {
            return Err(GridError::Invalid(spec, "step must be positive"));
        }
        if end_nm < start_nm {
            return Err(GridError::Invalid(spec, "end is before start"));
        }
        let count = (end_nm - start_nm) / step_nm;
        if (count - count.round()).abs() > 1e-9 * count.max(1.0) {
            return Err(GridError::Invalid(
                spec,
                "end − start is not a whole number of steps",
            ));
        }
        if count > 1e7 {
            return Err(GridError::Invalid(spec, "more than 10^7 samples"));
        }
        Ok(WavelengthGrid {
            start_nm,
            step_nm,
            len: count.round() as usize + 1,
        })
    }

    /// Parses `START:END:STEP` (nm), e.g. `380:775:5`.
    ///
    /// # Errors
    /// See [`WavelengthGrid::from_range`].
    pub fn parse(spec: &str) -> Result<Self, GridError> {
        let parts: Vec<&str> = spec.split(':').collect();
        if parts.len() != 3 {
            return Err(GridError::Syntax(spec.into()));
        }
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| GridError::Syntax(spec.into()))
        };
        Self::from_range(num(parts[0])?, num(parts[1])?, num(parts[2])?)
    }

    /// The index of the grid wavelength nearest `lambda_nm` (the ends beyond the grid).
    #[must_use]
    pub fn nearest(&self, lambda_nm: f64) -> usize {
        let i = ((lambda_nm - self.start_nm) / self.step_nm).round();
        if i > 0.0 {
            (i as usize).min(self.len.saturating_sub(1))
        } else {
            0
        }
    }

    /// The i-th wavelength.
    #[must_use]
    pub fn wavelength(&self, i: usize) -> f64 {
        self.start_nm + self.step_nm * i as f64
    }

    /// The last wavelength.
    #[must_use]
    pub fn end_nm(&self) -> f64 {
        self.wavelength(self.len - 1)
    }

    /// All wavelengths.
    #[must_use]
    pub fn wavelengths(&self) -> Vec<f64> {
        (0..self.len).map(|i| self.wavelength(i)).collect()
    }
}

impl std::fmt::Display for WavelengthGrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}:{}:{}", self.start_nm, self.end_nm(), self.step_nm)
    }
}

/// A spectrum sampled on a uniform grid (radiometric units are the caller's: W·sr⁻¹·m⁻²·nm⁻¹
/// for emitters, unitless for reflectances).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spectrum {
    /// The grid.
    pub grid: WavelengthGrid,
    /// One value per grid wavelength.
    pub values: Vec<f64>,
}

impl Spectrum {
    /// A spectrum from values on a grid.
    ///
    /// # Panics
    /// If `values.len() != grid.len`.
    #[must_use]
    pub fn new(grid: WavelengthGrid, values: Vec<f64>) -> Spectrum {
        assert_eq!(grid.len, values.len(), "spectrum length");
        Spectrum { grid, values }
    }

    /// A constant spectrum.
    #[must_use]
    pub fn constant(grid: WavelengthGrid, value: f64) -> Spectrum {
        Spectrum::new(grid, vec![value; grid.len])
    }

    /// Resamples onto another uniform grid.
    #[must_use]
    pub fn resample(
        &self,
        grid: WavelengthGrid,
        interp: Interpolation,
        extrap: Extrapolation,
    ) -> Spectrum {
        let tab = Tabulated {
            wavelengths_nm: self.grid.wavelengths(),
            values: self.values.clone(),
        };
        tab.resample(grid, interp, extrap)
    }

    /// Value at a wavelength by linear interpolation, constant beyond the ends.
    #[must_use]
    pub fn at(&self, lambda_nm: f64) -> f64 {
        let t = (lambda_nm - self.grid.start_nm) / self.grid.step_nm;
        if t <= 0.0 {
            return self.values[0];
        }
        let last = self.grid.len - 1;
        if t >= last as f64 {
            return self.values[last];
        }
        let i = t.floor() as usize;
        let f = t - i as f64;
        self.values[i] * (1.0 - f) + self.values[i + 1] * f
    }
}

/// A spectrum as read from a file: strictly increasing wavelengths (any spacing) and values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tabulated {
    /// Strictly increasing wavelengths in nm.
    pub wavelengths_nm: Vec<f64>,
    /// One value per wavelength.
    pub values: Vec<f64>,
}

impl Tabulated {
    /// True when the wavelengths are uniformly spaced (to 1e-9 nm relative).
    #[must_use]
    pub fn uniform_grid(&self) -> Option<WavelengthGrid> {
        let w = &self.wavelengths_nm;
        if w.len() == 1 {
            return Some(WavelengthGrid {
                start_nm: w[0],
                step_nm: 1.0,
                len: 1,
            });
        }
        let step = w[1] - w[0];
        let ok = w
            .windows(2)
            .all(|p| ((p[1] - p[0]) - step).abs() <= 1e-9 * step.abs().max(1.0));
        ok.then_some(WavelengthGrid {
            start_nm: w[0],
            step_nm: step,
            len: w.len(),
        })
    }

    /// The samples as a [`Spectrum`] when they lie on a uniform grid.
    #[must_use]
    pub fn to_spectrum(&self) -> Option<Spectrum> {
        self.uniform_grid()
            .map(|g| Spectrum::new(g, self.values.clone()))
    }

    /// Resamples onto `grid`. [`Interpolation::Sprague`] needs uniformly spaced input with at
    /// least 6 samples and falls back to linear otherwise (as colour-science falls back to
    /// another interpolator); outside the data, `extrap` decides.
    ///
    /// A non-negative input gives a non-negative spectrum (DESIGN §3.4): Sprague's quintic
    /// swings below zero beside a narrow emission line (a lamp line next to zeros), and those
    /// values are clamped at 0; elsewhere the values are colour-science's.
    #[must_use]
    pub fn resample(
        &self,
        grid: WavelengthGrid,
        interp: Interpolation,
        extrap: Extrapolation,
    ) -> Spectrum {
        let non_negative = self.values.iter().all(|v| *v >= 0.0);
        let uniform = self.uniform_grid();
        let values = (0..grid.len)
            .map(|i| {
                let v = interp::evaluate_on(self, uniform, grid.wavelength(i), interp, extrap);
                if non_negative { v.max(0.0) } else { v }
            })
            .collect();
        Spectrum::new(grid, values)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The nearest grid wavelength is the one a scan of every wavelength finds, beyond the
    /// grid's ends too (the wavelengths tried stay off the midpoints, where both are nearest).
    #[test]
    fn nearest_is_the_closest_by_a_scan() {
        let g = WavelengthGrid::parse("380:780:10").unwrap();
        for k in 0..=5000 {
            let l = 300.0 + 0.1 * f64::from(k) + 0.013;
            let scan = (0..g.len)
                .min_by(|&a, &b| {
                    (g.wavelength(a) - l)
                        .abs()
                        .total_cmp(&(g.wavelength(b) - l).abs())
                })
                .unwrap();
            assert_eq!(g.nearest(l), scan, "{l} nm");
        }
    }

    #[test]
    fn grid_parse() {
        let g = WavelengthGrid::parse("380:775:5").unwrap();
        assert_eq!(g, WavelengthGrid::VISIBLE_80);
        assert_eq!(WavelengthGrid::parse("360:830:5").unwrap().len, 95);
        assert!(WavelengthGrid::parse("380:775").is_err());
        assert!(WavelengthGrid::parse("380:776:5").is_err());
        assert!(WavelengthGrid::parse("380:775:0").is_err());
        assert!(WavelengthGrid::parse("780:380:5").is_err());
        assert!(WavelengthGrid::parse("nan:380:5").is_err());
        assert!(WavelengthGrid::parse("0:1e9:1").is_err());
    }

    #[test]
    fn resampled_line_spectra_stay_non_negative() {
        // A single emission line on a 5 nm grid (as the measured low-pressure sodium lamp is
        // tabulated) interpolated to 1 nm: Sprague's raw values ring below zero around the
        // line; the resampled spectrum is their positive part and keeps the nodes.
        let w: Vec<f64> = (0..21).map(|i| 560.0 + 5.0 * i as f64).collect();
        let mut v = vec![0.0; w.len()];
        v[6] = 1.0; // 590 nm
        let tab = Tabulated {
            wavelengths_nm: w,
            values: v.clone(),
        };
        let fine = WavelengthGrid::from_range(560.0, 660.0, 1.0).unwrap();
        let s = tab.resample(fine, Interpolation::Sprague, Extrapolation::Constant);
        let raw: Vec<f64> = (0..fine.len)
            .map(|i| {
                interp::evaluate(
                    &tab,
                    fine.wavelength(i),
                    Interpolation::Sprague,
                    Extrapolation::Constant,
                )
            })
            .collect();
        assert!(raw.iter().any(|x| *x < -1e-3));
        for (got, r) in s.values.iter().zip(&raw) {
            assert_eq!(*got, r.max(0.0));
        }
        for (k, want) in v.iter().enumerate() {
            assert_eq!(s.values[5 * k], *want);
        }
        // Signed data is interpolated as it is.
        let signed = Tabulated {
            wavelengths_nm: tab.wavelengths_nm.clone(),
            values: v.iter().map(|x| x - 0.5).collect(),
        };
        let t = signed.resample(fine, Interpolation::Sprague, Extrapolation::Constant);
        assert!(
            t.values
                .iter()
                .zip(&raw)
                .all(|(a, b)| (a - (b - 0.5)).abs() < 1e-12)
        );
    }

    #[test]
    fn linear_at() {
        let s = Spectrum::new(
            WavelengthGrid::from_range(400.0, 420.0, 10.0).unwrap(),
            vec![1.0, 3.0, 2.0],
        );
        assert_eq!(s.at(405.0), 2.0);
        assert_eq!(s.at(300.0), 1.0);
        assert_eq!(s.at(500.0), 2.0);
        assert_eq!(s.at(420.0), 2.0);
    }
}
