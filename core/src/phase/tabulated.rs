//! A phase function tabulated against the scattering angle in a CSV file.
//!
//! Format: one `angle_deg,value` pair per line (comma-separated, or whitespace-separated when a
//! line has no comma); an optional header line before the data (its first field is not a
//! number, e.g. `angle_deg,phase_function_per_sr`); `#` comment lines and blank lines are
//! skipped. Angles in degrees, strictly increasing, within [0, 180]; values finite and > 0 (any
//! scale: the table is renormalised). This is the layout of
//! `mobley1993_table2_petzold_phase_function.csv` (Mobley et al. 1993, Applied Optics 32(36),
//! table 2: the Petzold San Diego Harbor particle phase function).
//!
//! Interpolation: linear in log(value) over θ (in radians) between tabulated angles, which is
//! exact for exponential decay and keeps the interpolant positive; constant extrapolation from
//! the first angle down to 0 and from the last angle up to 180°.
//!
//! Normalisation: the interpolant p̃ is divided by its integral 2π ∫₀^π p̃(θ) sin θ dθ,
//! computed exactly segment by segment (∫₀^Δ e^{βs} sin(θ₀ + s) ds in closed form), so no
//! quadrature error remains; sampling inverts the exact CDF of the same interpolant.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use super::angular::AngularTable;
use crate::file::{Limits, read_text};

/// Why a tabulated phase function could not be read.
#[derive(Debug, thiserror::Error)]
pub enum PhaseTableError {
    /// The file could not be opened or read.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The content is wrong at a given place.
    #[error("{}:{line}{}: {message}", path.display(), column.map(|c| format!(", column {c}")).unwrap_or_default())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column (field), where it applies.
        column: Option<usize>,
        /// What is wrong and what was expected.
        message: String,
    },
    /// The rows are each valid but the table as a whole is not.
    #[error("{}: {message}", path.display())]
    Table {
        /// The file.
        path: PathBuf,
        /// What is wrong and what was expected.
        message: String,
    },
    /// Fewer than two data rows.
    #[error("{}: {rows} data row(s); a phase table needs at least 2 lines of `angle_deg,value`", path.display())]
    TooFewRows {
        /// The file.
        path: PathBuf,
        /// Rows found.
        rows: usize,
    },
}

/// A tabulated phase function: the samples as read and the normalised interpolant (see the
/// module documentation for format, interpolation and normalisation).
#[derive(Clone, Debug)]
pub struct PhaseTable {
    path: PathBuf,
    angles_deg: Vec<f64>,
    values: Vec<f64>,
    table: AngularTable,
}

fn parse_err(path: &Path, line: usize, column: Option<usize>, message: String) -> PhaseTableError {
    PhaseTableError::Parse {
        path: path.to_path_buf(),
        line,
        column,
        message,
    }
}

impl PhaseTable {
    /// Reads and normalises the table in `path` (at most `limits.max_file_bytes` bytes and
    /// `limits.max_samples` rows).
    ///
    /// # Errors
    /// [`PhaseTableError::Io`] when the file cannot be read; otherwise as [`PhaseTable::parse`].
    pub fn read(path: &Path, limits: &Limits) -> Result<PhaseTable, PhaseTableError> {
        let text = read_text(path, limits).map_err(|source| PhaseTableError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse_rows(&text, path, limits.max_samples)
    }

    /// Parses table text; `path` only names the source in errors and in [`PhaseTable::path`].
    ///
    /// ```
    /// use std::path::Path;
    /// use waverad::phase::PhaseTable;
    ///
    /// let t = PhaseTable::parse("angle_deg,value\n0,2\n90,1\n180,2\n", Path::new("t.csv")).unwrap();
    /// let u = t.sample_mu(0.5); // the CDF's median
    /// assert!(u.abs() < 1e-12 && t.eval(1.0) > t.eval(0.0));
    /// let e = PhaseTable::parse("0,1\n5,-2\n", Path::new("t.csv")).unwrap_err();
    /// assert_eq!(e.to_string(), "t.csv:2, column 2: value -2 must be > 0 (the table is interpolated in log(value))");
    /// ```
    ///
    /// # Errors
    /// [`PhaseTableError::Parse`] naming line and column for a field that is not a finite
    /// number, an angle outside [0, 180] or not above the previous one, a value ≤ 0, a row
    /// without exactly two fields, a header after data, or more rows than
    /// [`Limits::default`] allows; [`PhaseTableError::TooFewRows`] for fewer than two rows;
    /// [`PhaseTableError::Table`] when the interpolant has no finite integral.
    pub fn parse(text: &str, path: &Path) -> Result<PhaseTable, PhaseTableError> {
        Self::parse_rows(text, path, Limits::default().max_samples)
    }

    fn parse_rows(text: &str, path: &Path, max_rows: usize) -> Result<PhaseTable, PhaseTableError> {
        let mut angles: Vec<f64> = Vec::new();
        let mut values: Vec<f64> = Vec::new();
        let mut seen_header = false;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let trimmed = raw.trim().trim_start_matches('\u{feff}');
            if trimmed.is_empty() || trimmed.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = if trimmed.contains(',') {
                trimmed.split(',').map(str::trim).collect()
            } else {
                trimmed.split_whitespace().collect()
            };
            let first_is_number = fields[0].parse::<f64>().is_ok();
            if !first_is_number && angles.is_empty() && !seen_header {
                seen_header = true;
                continue;
            }
            if fields.len() != 2 {
                let column = if fields.len() > 2 { Some(3) } else { None };
                return Err(parse_err(
                    path,
                    line,
                    column,
                    format!(
                        "expected 2 fields `angle_deg,value`, found {}",
                        fields.len()
                    ),
                ));
            }
            let number = |col: usize, what: &str| -> Result<f64, PhaseTableError> {
                let tok = fields[col - 1];
                match tok.parse::<f64>() {
                    Ok(v) if v.is_finite() => Ok(v),
                    Ok(_) => Err(parse_err(
                        path,
                        line,
                        Some(col),
                        format!("'{tok}' is not finite (expected {what})"),
                    )),
                    Err(_) => Err(parse_err(
                        path,
                        line,
                        Some(col),
                        format!("'{tok}' is not a number (expected {what})"),
                    )),
                }
            };
            let angle = number(1, "a scattering angle in degrees")?;
            let value = number(2, "a phase function value")?;
            if !(0.0..=180.0).contains(&angle) {
                return Err(parse_err(
                    path,
                    line,
                    Some(1),
                    format!("angle {angle} is outside [0, 180] degrees"),
                ));
            }
            if let Some(&prev) = angles.last()
                && angle <= prev
            {
                return Err(parse_err(
                    path,
                    line,
                    Some(1),
                    format!("angle {angle} is not greater than the previous angle {prev}"),
                ));
            }
            // Distinct in radians too: two angles that round to one node leave a zero-width
            // segment, whose log-linear slope is infinite.
            if let Some(&prev) = angles.last()
                && angle.to_radians() <= prev.to_radians()
            {
                return Err(parse_err(
                    path,
                    line,
                    Some(1),
                    format!(
                        "angle {angle:e}° is the same node in radians as the previous angle \
                         {prev:e}° (expected angles that differ after conversion)"
                    ),
                ));
            }
            if value <= 0.0 {
                return Err(parse_err(
                    path,
                    line,
                    Some(2),
                    format!("value {value} must be > 0 (the table is interpolated in log(value))"),
                ));
            }
            if angles.len() >= max_rows {
                return Err(parse_err(
                    path,
                    line,
                    None,
                    format!("more than {max_rows} rows"),
                ));
            }
            angles.push(angle);
            values.push(value);
        }
        if angles.len() < 2 {
            return Err(PhaseTableError::TooFewRows {
                path: path.to_path_buf(),
                rows: angles.len(),
            });
        }
        // Nodes in radians, with constant caps to 0 and π.
        let mut theta = Vec::with_capacity(angles.len() + 2);
        let mut raw = Vec::with_capacity(angles.len() + 2);
        if angles[0] > 0.0 {
            theta.push(0.0);
            raw.push(values[0]);
        }
        for (&a, &v) in angles.iter().zip(&values) {
            theta.push(if a == 180.0 { PI } else { a.to_radians() });
            raw.push(v);
        }
        if *angles.last().unwrap_or(&180.0) < 180.0 {
            theta.push(PI);
            raw.push(*values.last().unwrap_or(&1.0));
        }
        if theta.windows(2).any(|w| w[1] <= w[0]) {
            // Only a first angle within a rounding of 0° can do this (later ones are checked).
            return Err(PhaseTableError::Table {
                path: path.to_path_buf(),
                message: format!(
                    "the first angle {}° is too close to 0° to form a segment with it \
                     (expected 0 or an angle whose radians are > 0)",
                    angles[0]
                ),
            });
        }
        let table = AngularTable::new(theta, &raw, false);
        if !(table.raw_integral().is_finite() && table.raw_integral() > 0.0) {
            return Err(PhaseTableError::Table {
                path: path.to_path_buf(),
                message: format!(
                    "the table's integral 2π∫p dμ is {} (expected a finite positive number: the \
                     values change too steeply between neighbouring angles)",
                    table.raw_integral()
                ),
            });
        }
        Ok(PhaseTable {
            path: path.to_path_buf(),
            angles_deg: angles,
            values,
            table,
        })
    }

    /// The file the table came from.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The tabulated angles (degrees), as read.
    #[must_use]
    pub fn angles_deg(&self) -> &[f64] {
        &self.angles_deg
    }

    /// The tabulated values, as read (their own scale).
    #[must_use]
    pub fn raw_values(&self) -> &[f64] {
        &self.values
    }

    /// `2π ∫ p̃ dμ` of the interpolated raw values: the factor that [`PhaseTable::eval`]
    /// divides by (≈ 1 for a table that was already normalised over 4π sr).
    #[must_use]
    pub fn raw_integral(&self) -> f64 {
        self.table.raw_integral()
    }

    /// The normalised, interpolated phase function at `mu` (clamped to [−1, 1]), 1/sr.
    #[must_use]
    pub fn eval(&self, mu: f64) -> f64 {
        self.table.eval(mu)
    }

    /// The mean cosine of the normalised interpolant (exact for it).
    #[must_use]
    pub fn mean_cosine(&self) -> f64 {
        self.table.mean_cosine()
    }

    /// Maps u ∈ [0, 1] to a scattering cosine with density 2π·eval(μ) over μ.
    #[must_use]
    pub fn sample_mu(&self, u: f64) -> f64 {
        self.table.sample_mu(u)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::phase::quad::sphere_integral;

    fn parse(text: &str) -> Result<PhaseTable, PhaseTableError> {
        PhaseTable::parse(text, Path::new("t.csv"))
    }

    #[test]
    fn parses_header_comments_and_whitespace_rows() {
        let t = parse("# a comment\nangle_deg,phase_function_per_sr\n0.5, 40\n\n10,2\n90 0.1\n")
            .unwrap();
        assert_eq!(t.angles_deg(), &[0.5, 10.0, 90.0]);
        let total = sphere_integral(|mu| t.eval(mu));
        assert!((total - 1.0).abs() < 1e-9, "{total}");
        // Log-linear between 10° and 90°: the midpoint (50°) is the geometric mean.
        let r = t.eval(50f64.to_radians().cos()) / t.eval(10f64.to_radians().cos());
        assert!((r - (0.1f64 / 2.0).sqrt()).abs() < 1e-12);
        // Constant beyond the ends.
        assert_eq!(t.eval(1.0), t.eval(0.5f64.to_radians().cos()));
        assert!((t.eval(-1.0) - t.eval(90f64.to_radians().cos())).abs() < 1e-15);
    }

    #[test]
    fn malformed_tables_name_line_and_column() {
        let cases = [
            ("angle,value\n1,2\nx,3\n", 3, Some(1), "not a number"),
            ("1,2\n2,abc\n", 2, Some(2), "not a number"),
            ("1,2\n2,-1\n", 2, Some(2), "must be > 0"),
            ("1,2\n1,3\n", 2, Some(1), "not greater"),
            ("1,2\n200,3\n", 2, Some(1), "outside [0, 180]"),
            ("1,2\n2,3,4\n", 2, Some(3), "expected 2 fields"),
            ("1,2\n2,inf\n", 2, Some(2), "not finite"),
            ("1,2\nangle,value\n", 2, Some(1), "not a number"),
        ];
        for (text, line, column, needle) in cases {
            match parse(text) {
                Err(e @ PhaseTableError::Parse { .. }) => {
                    let msg = e.to_string();
                    let PhaseTableError::Parse {
                        line: l, column: c, ..
                    } = e
                    else {
                        unreachable!()
                    };
                    assert_eq!((l, c), (line, column), "{msg}");
                    assert!(msg.contains(needle) && msg.starts_with("t.csv:"), "{msg}");
                }
                other => panic!("{text:?}: {other:?}"),
            }
        }
        assert!(matches!(
            parse("angle,value\n5,1\n"),
            Err(PhaseTableError::TooFewRows { rows: 1, .. })
        ));
        let e =
            PhaseTable::read(Path::new("/nonexistent/phase.csv"), &Limits::default()).unwrap_err();
        assert!(e.to_string().starts_with("/nonexistent/phase.csv: "), "{e}");
    }
}
