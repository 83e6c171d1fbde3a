//! Tabulated BRDFs as CSV: `theta_i,phi_i,theta_o,phi_o,wavelength_nm,value` (angles in
//! degrees, value f_r in sr⁻¹), one row per sample of a full regular grid over the five
//! coordinates (any order of rows; header optional; `#` comments).
//!
//! Evaluation is multilinear in (θi, φi, θo, φo) and linear in λ, with θ clamped to the
//! tabulated range and φ periodic when its axis spans a full turn (last − first + step = 360°).
//! A table with a single φi (an isotropic measurement) is evaluated at φo − φi.

use std::path::Path;

use glam::DVec3;

use super::{Limits, read_text};

/// Why a BRDF table could not be read.
#[derive(Debug, thiserror::Error)]
pub enum BrdfCsvError {
    /// I/O.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        source: std::io::Error,
    },
    /// Content (line 0: the whole file).
    #[error("{path}{}: {message}", if *line > 0 { format!(":{line}") } else { String::new() })]
    Parse {
        /// The file.
        path: String,
        /// 1-based line (0 for the whole file).
        line: usize,
        /// What is wrong and what was expected.
        message: String,
    },
}

/// A regular grid table of a spectral BRDF.
#[derive(Clone, Debug)]
pub struct BrdfTable {
    axes: [Vec<f64>; 5],
    values: Vec<f64>,
}

fn axis_index(axis: &[f64], x: f64, periodic: bool) -> (usize, usize, f64) {
    let n = axis.len();
    if n == 1 {
        return (0, 0, 0.0);
    }
    if periodic {
        let step = axis[1] - axis[0];
        let span = step * n as f64;
        let t = ((x - axis[0]).rem_euclid(span)) / step;
        let i = (t.floor() as usize).min(n - 1);
        return (i, (i + 1) % n, t - i as f64);
    }
    if x <= axis[0] {
        return (0, 0, 0.0);
    }
    if x >= axis[n - 1] {
        return (n - 1, n - 1, 0.0);
    }
    let hi = axis.partition_point(|&a| a <= x).min(n - 1);
    let lo = hi - 1;
    (lo, hi, (x - axis[lo]) / (axis[hi] - axis[lo]))
}

impl BrdfTable {
    /// Parses the CSV text; `path` names it in errors.
    ///
    /// # Errors
    /// Wrong field counts, non-numbers, non-finite or negative values, an incomplete or
    /// duplicated grid, more rows than `limits.max_samples`.
    pub fn parse(text: &str, path: &Path, limits: &Limits) -> Result<BrdfTable, BrdfCsvError> {
        let p = path.display().to_string();
        let err = |line: usize, message: String| BrdfCsvError::Parse {
            path: p.clone(),
            line,
            message,
        };
        let mut rows: Vec<[f64; 6]> = Vec::new();
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let s = raw.trim();
            if s.is_empty() || s.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = s.split(',').map(str::trim).collect();
            if rows.is_empty() && fields[0].parse::<f64>().is_err() {
                continue; // header
            }
            if fields.len() != 6 {
                return Err(err(
                    line,
                    format!(
                        "{} fields, expected 6 (theta_i,phi_i,theta_o,phi_o,wavelength_nm,value)",
                        fields.len()
                    ),
                ));
            }
            if rows.len() >= limits.max_samples {
                return Err(err(line, format!("more than {} rows", limits.max_samples)));
            }
            let mut r = [0.0; 6];
            for (k, f) in fields.iter().enumerate() {
                let v: f64 = f
                    .parse()
                    .map_err(|_| err(line, format!("column {}: '{f}' is not a number", k + 1)))?;
                if !v.is_finite() {
                    return Err(err(line, format!("column {}: '{f}' is not finite", k + 1)));
                }
                r[k] = v;
            }
            if r[5] < 0.0 {
                return Err(err(line, format!("column 6: negative BRDF value {}", r[5])));
            }
            if !(0.0..=90.0).contains(&r[0]) || !(0.0..=90.0).contains(&r[2]) {
                return Err(err(line, "theta must be within 0..90 degrees".into()));
            }
            rows.push(r);
        }
        if rows.is_empty() {
            return Err(err(0, "no data rows".into()));
        }
        let axes: [Vec<f64>; 5] = std::array::from_fn(|k| {
            let mut v: Vec<f64> = rows.iter().map(|r| r[k]).collect();
            v.sort_by(f64::total_cmp);
            v.dedup();
            v
        });
        // The grid's size, or None when it overflows (then it cannot equal the row count).
        let count = axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.len()))
            .filter(|&n| n == rows.len());
        let Some(count) = count else {
            return Err(err(
                0,
                format!(
                    "{} rows do not form a full grid: the axes have {:?} distinct values, {} rows expected",
                    rows.len(),
                    axes.iter().map(Vec::len).collect::<Vec<_>>(),
                    axes.iter()
                        .try_fold(1u128, |n, a| n.checked_mul(a.len() as u128))
                        .map_or_else(|| "more than 2^128".into(), |n| n.to_string())
                ),
            ));
        };
        let mut values = vec![f64::NAN; count];
        for r in &rows {
            let mut idx = 0;
            for k in 0..5 {
                let i = axes[k].partition_point(|&a| a < r[k]);
                idx = idx * axes[k].len() + i;
            }
            if !values[idx].is_nan() {
                return Err(err(0, format!("duplicate sample at {:?}", &r[..5])));
            }
            values[idx] = r[5];
        }
        Ok(BrdfTable { axes, values })
    }

    /// Reads a table file.
    ///
    /// # Errors
    /// See [`BrdfTable::parse`].
    pub fn read(path: &Path, limits: &Limits) -> Result<BrdfTable, BrdfCsvError> {
        let text = read_text(path, limits).map_err(|source| BrdfCsvError::Io {
            path: path.display().to_string(),
            source,
        })?;
        BrdfTable::parse(&text, path, limits)
    }

    /// The tabulated wavelengths.
    #[must_use]
    pub fn wavelengths_nm(&self) -> &[f64] {
        &self.axes[4]
    }

    fn periodic(axis: &[f64]) -> bool {
        axis.len() > 1
            && ((axis[axis.len() - 1] - axis[0] + (axis[1] - axis[0])) - 360.0).abs() < 1e-6
    }

    /// f_r at a direction pair (local frame) for every tabulated wavelength, into `out`.
    pub fn eval(&self, wi: DVec3, wo: DVec3, out: &mut [f64]) {
        if wi.z <= 0.0 || wo.z <= 0.0 {
            out.fill(0.0);
            return;
        }
        let angles = |d: DVec3| {
            (
                d.z.clamp(-1.0, 1.0).acos().to_degrees(),
                d.y.atan2(d.x).to_degrees().rem_euclid(360.0),
            )
        };
        let (ti, pi) = angles(wi);
        let (to, mut po) = angles(wo);
        if self.axes[1].len() == 1 {
            po = (po - pi + self.axes[1][0]).rem_euclid(360.0);
        }
        let q = [ti, pi, to, po];
        let idx: [(usize, usize, f64); 4] = std::array::from_fn(|k| {
            axis_index(
                &self.axes[k],
                q[k],
                k % 2 == 1 && Self::periodic(&self.axes[k]),
            )
        });
        let nl = self.axes[4].len();
        let dims = [
            self.axes[0].len(),
            self.axes[1].len(),
            self.axes[2].len(),
            self.axes[3].len(),
        ];
        out.fill(0.0);
        for corner in 0..16u32 {
            let mut w = 1.0;
            let mut flat = 0;
            for k in 0..4 {
                let (lo, hi, t) = idx[k];
                let bit = (corner >> k) & 1 == 1;
                w *= if bit { t } else { 1.0 - t };
                flat = flat * dims[k] + if bit { hi } else { lo };
            }
            if w == 0.0 {
                continue;
            }
            for (l, o) in out.iter_mut().enumerate().take(nl) {
                *o += w * self.values[flat * nl + l];
            }
        }
    }

    /// f_r at a direction pair resampled linearly onto `grid` wavelengths.
    #[must_use]
    pub fn eval_on(&self, wi: DVec3, wo: DVec3, grid: crate::spectrum::WavelengthGrid) -> Vec<f64> {
        let mut v = vec![0.0; self.axes[4].len()];
        self.eval(wi, wo, &mut v);
        let t = crate::spectrum::Tabulated {
            wavelengths_nm: self.axes[4].clone(),
            values: v,
        };
        t.resample(
            grid,
            crate::spectrum::Interpolation::Linear,
            crate::spectrum::Extrapolation::Constant,
        )
        .values
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_grid_whose_size_overflows_is_an_error_not_a_panic() {
        // 7200 rows, every column distinct: the axes' product is 7200⁵ > 2⁶⁴.
        let mut text = String::new();
        for i in 0..7200 {
            let x = f64::from(i) * 1e-3;
            text.push_str(&format!("{x},{x},{x},{x},{},0.1\n", 400.0 + x));
        }
        let e = BrdfTable::parse(&text, Path::new("wide.csv"), &Limits::default()).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("wide.csv") && msg.contains("do not form a full grid"),
            "{msg}"
        );
    }

    fn table_text(f: impl Fn(f64, f64, f64, f64, f64) -> f64) -> String {
        let mut s = String::from("theta_i,phi_i,theta_o,phi_o,wavelength_nm,value\n");
        for ti in [0.0, 30.0, 60.0, 90.0] {
            for pi in [0.0] {
                for to in [0.0, 30.0, 60.0, 90.0] {
                    for po in (0..12).map(|k| k as f64 * 30.0) {
                        for l in [400.0, 700.0] {
                            s.push_str(&format!(
                                "{ti},{pi},{to},{po},{l},{}\n",
                                f(ti, pi, to, po, l)
                            ));
                        }
                    }
                }
            }
        }
        s
    }

    #[test]
    fn reproduces_nodes_and_multilinear_functions() {
        // A function linear in each coordinate is reproduced exactly between nodes.
        let f = |ti: f64, _pi: f64, to: f64, _po: f64, l: f64| {
            0.1 + 0.001 * ti + 0.002 * to + 0.0001 * (l - 400.0)
        };
        let t = BrdfTable::parse(&table_text(f), Path::new("t.csv"), &Limits::default()).unwrap();
        let dir = |th: f64, ph: f64| {
            let (th, ph) = (th.to_radians(), ph.to_radians());
            DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos())
        };
        let mut out = [0.0; 2];
        t.eval(dir(45.0, 0.0), dir(20.0, 75.0), &mut out);
        assert!((out[0] - f(45.0, 0.0, 20.0, 75.0, 400.0)).abs() < 1e-12);
        assert!((out[1] - f(45.0, 0.0, 20.0, 75.0, 700.0)).abs() < 1e-12);
    }

    #[test]
    fn errors() {
        let lim = Limits::default();
        let e = BrdfTable::parse("0,0,0,0,400\n", Path::new("b.csv"), &lim)
            .unwrap_err()
            .to_string();
        assert!(e.contains("b.csv:1") && e.contains("expected 6"), "{e}");
        let e = BrdfTable::parse("0,0,0,0,400,x\n", Path::new("b.csv"), &lim)
            .unwrap_err()
            .to_string();
        assert!(e.contains("column 6"), "{e}");
        let e = BrdfTable::parse(
            "0,0,0,0,400,1\n0,0,10,0,400,1\n0,0,0,0,500,1\n",
            Path::new("b.csv"),
            &lim,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("full grid"), "{e}");
        let e = BrdfTable::parse("0,0,0,0,400,-1\n", Path::new("b.csv"), &lim)
            .unwrap_err()
            .to_string();
        assert!(e.contains("negative"), "{e}");
    }
}
