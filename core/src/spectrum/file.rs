//! Spectra as text: CSV as colour-science writes it (a wavelength column then one or more value
//! columns, header optional, `#` comments) and Mitsuba/pbrt `.spd` files (whitespace-separated
//! wavelength/value pairs, any number per line).

use std::path::{Path, PathBuf};

use crate::file::{Limits, read_text};
use crate::spectrum::{Spectrum, Tabulated, WavelengthGrid};

/// Why a spectrum file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum SpectrumReadError {
    /// The file could not be opened or read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The content is wrong at a given place.
    #[error("{path}:{line}{}: {message}", column.map(|c| format!(", column {c}")).unwrap_or_default())]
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
    /// A wavelength column problem found after reading (order, duplicates).
    #[error("{path}: no data rows (expected lines of `wavelength_nm,value`)")]
    Empty {
        /// The file.
        path: PathBuf,
    },
}

/// One named value column of a spectral table.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedSpectrum {
    /// Column name from the header (`value` when there is none; `value2`, … for more).
    pub name: String,
    /// The samples.
    pub data: Tabulated,
}

impl NamedSpectrum {
    /// The samples on a uniform grid: as they are when uniformly spaced, else resampled
    /// linearly onto `fallback`.
    #[must_use]
    pub fn to_uniform(&self, fallback: WavelengthGrid) -> Spectrum {
        self.data.to_spectrum().unwrap_or_else(|| {
            self.data.resample(
                fallback,
                crate::spectrum::Interpolation::Linear,
                crate::spectrum::Extrapolation::Constant,
            )
        })
    }
}

fn parse_err(
    path: &Path,
    line: usize,
    column: Option<usize>,
    message: String,
) -> SpectrumReadError {
    SpectrumReadError::Parse {
        path: path.to_path_buf(),
        line,
        column,
        message,
    }
}

fn number(
    path: &Path,
    line: usize,
    column: usize,
    tok: &str,
    what: &str,
) -> Result<f64, SpectrumReadError> {
    let t = tok.trim();
    let v: f64 = t.parse().map_err(|_| {
        parse_err(
            path,
            line,
            Some(column),
            format!("'{t}' is not a number (expected {what})"),
        )
    })?;
    if !v.is_finite() {
        return Err(parse_err(
            path,
            line,
            Some(column),
            format!("'{t}' is not finite (expected {what})"),
        ));
    }
    Ok(v)
}

fn check_wavelengths(path: &Path, wl: &[(usize, f64)]) -> Result<(), SpectrumReadError> {
    for pair in wl.windows(2) {
        let ((_, a), (line, b)) = (pair[0], pair[1]);
        if b == a {
            return Err(parse_err(
                path,
                line,
                Some(1),
                format!("duplicate wavelength {b} nm"),
            ));
        }
        if b < a {
            return Err(parse_err(
                path,
                line,
                Some(1),
                format!("wavelength {b} nm after {a} nm (expected increasing wavelengths)"),
            ));
        }
    }
    if let Some(&(line, w)) = wl.iter().find(|(_, w)| *w <= 0.0) {
        return Err(parse_err(
            path,
            line,
            Some(1),
            format!("wavelength {w} nm is not positive"),
        ));
    }
    Ok(())
}

/// Parses CSV text (see the module doc). `path` only names the source in errors.
///
/// # Errors
/// Ragged rows, text in numbers, NaN/Inf, non-increasing or duplicate wavelengths, no data,
/// more rows or columns than `limits` allows.
pub fn parse_csv(
    text: &str,
    path: &Path,
    limits: &Limits,
) -> Result<Vec<NamedSpectrum>, SpectrumReadError> {
    let mut names: Option<Vec<String>> = None;
    let mut width: Option<usize> = None;
    let mut wl: Vec<(usize, f64)> = Vec::new();
    let mut cols: Vec<Vec<f64>> = Vec::new();
    let mut first_row = true;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let s = raw.trim().trim_start_matches('\u{feff}');
        if s.is_empty() || s.starts_with('#') {
            continue;
        }
        let sep = if s.contains(',') {
            ','
        } else if s.contains(';') {
            ';'
        } else {
            '\t'
        };
        let fields: Vec<&str> = if sep == '\t' && !s.contains('\t') {
            s.split_whitespace().collect()
        } else {
            s.split(sep).collect()
        };
        if first_row {
            first_row = false;
            if fields[0].trim().parse::<f64>().is_err() {
                if fields.len() < 2 {
                    return Err(parse_err(
                        path,
                        line,
                        None,
                        "header has no value column (expected `wavelength_nm,value`)".into(),
                    ));
                }
                if fields.len() - 1 > limits.max_columns {
                    return Err(parse_err(
                        path,
                        line,
                        None,
                        format!(
                            "{} value columns, more than the limit of {}",
                            fields.len() - 1,
                            limits.max_columns
                        ),
                    ));
                }
                names = Some(
                    fields[1..]
                        .iter()
                        .map(|f| f.trim().trim_matches('"').to_string())
                        .collect(),
                );
                width = Some(fields.len());
                cols = vec![Vec::new(); fields.len() - 1];
                continue;
            }
        }
        let w = *width.get_or_insert_with(|| {
            cols = vec![Vec::new(); fields.len().saturating_sub(1)];
            fields.len()
        });
        if w < 2 {
            return Err(parse_err(
                path,
                line,
                None,
                "a single field (expected `wavelength,value`)".into(),
            ));
        }
        if w - 1 > limits.max_columns {
            return Err(parse_err(
                path,
                line,
                None,
                format!(
                    "{} value columns, more than the limit of {}",
                    w - 1,
                    limits.max_columns
                ),
            ));
        }
        if fields.len() != w {
            return Err(parse_err(
                path,
                line,
                None,
                format!("{} fields, expected {w} like the first row", fields.len()),
            ));
        }
        if wl.len() >= limits.max_samples {
            return Err(parse_err(
                path,
                line,
                None,
                format!("more than {} rows", limits.max_samples),
            ));
        }
        wl.push((
            line,
            number(path, line, 1, fields[0], "a wavelength in nm")?,
        ));
        for (c, f) in fields[1..].iter().enumerate() {
            cols[c].push(number(path, line, c + 2, f, "a value")?);
        }
    }
    if wl.is_empty() {
        return Err(SpectrumReadError::Empty {
            path: path.to_path_buf(),
        });
    }
    check_wavelengths(path, &wl)?;
    let names = names.unwrap_or_else(|| {
        (0..cols.len())
            .map(|i| {
                if i == 0 {
                    "value".to_string()
                } else {
                    format!("value{}", i + 1)
                }
            })
            .collect()
    });
    let wavelengths: Vec<f64> = wl.iter().map(|p| p.1).collect();
    Ok(names
        .into_iter()
        .zip(cols)
        .map(|(name, values)| NamedSpectrum {
            name,
            data: Tabulated {
                wavelengths_nm: wavelengths.clone(),
                values,
            },
        })
        .collect())
}

/// Parses `.spd` text: whitespace- or comma-separated numbers read as wavelength/value pairs,
/// any number of pairs per line, `#` comments.
///
/// # Errors
/// As [`parse_csv`], plus an odd count of numbers.
pub fn parse_spd(
    text: &str,
    path: &Path,
    limits: &Limits,
) -> Result<NamedSpectrum, SpectrumReadError> {
    let mut nums: Vec<(usize, usize, f64)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let s = raw.split('#').next().unwrap_or("");
        for (c, tok) in s
            .split(|ch: char| ch.is_whitespace() || ch == ',')
            .filter(|t| !t.is_empty())
            .enumerate()
        {
            if nums.len() >= 2 * limits.max_samples {
                return Err(parse_err(
                    path,
                    line,
                    None,
                    format!("more than {} samples", limits.max_samples),
                ));
            }
            let what = if nums.len().is_multiple_of(2) {
                "a wavelength in nm"
            } else {
                "a value"
            };
            nums.push((line, c + 1, number(path, line, c + 1, tok, what)?));
        }
    }
    if nums.is_empty() {
        return Err(SpectrumReadError::Empty {
            path: path.to_path_buf(),
        });
    }
    if !nums.len().is_multiple_of(2) {
        let (line, col, _) = nums[nums.len() - 1];
        return Err(parse_err(
            path,
            line,
            Some(col),
            "a wavelength without a value (expected pairs)".into(),
        ));
    }
    let wl: Vec<(usize, f64)> = nums.chunks(2).map(|p| (p[0].0, p[0].2)).collect();
    check_wavelengths(path, &wl)?;
    Ok(NamedSpectrum {
        name: "value".into(),
        data: Tabulated {
            wavelengths_nm: wl.iter().map(|p| p.1).collect(),
            values: nums.chunks(2).map(|p| p[1].2).collect(),
        },
    })
}

/// Reads a spectrum file, choosing the format by extension (`.spd` → pairs, anything else →
/// CSV).
///
/// # Errors
/// See [`parse_csv`] and [`parse_spd`].
pub fn read(path: &Path, limits: &Limits) -> Result<Vec<NamedSpectrum>, SpectrumReadError> {
    let text = read_text(path, limits).map_err(|source| SpectrumReadError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let spd = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("spd"));
    if spd {
        Ok(vec![parse_spd(&text, path, limits)?])
    } else {
        parse_csv(&text, path, limits)
    }
}

/// Writes a spectrum as colour-science style CSV (`wavelength_nm,<name>`).
#[must_use]
pub fn to_csv(spectra: &[(&str, &Spectrum)]) -> String {
    use std::fmt::Write;
    let mut s = String::from("wavelength_nm");
    for (name, _) in spectra {
        s.push(',');
        s.push_str(name);
    }
    s.push('\n');
    if let Some((_, first)) = spectra.first() {
        for i in 0..first.grid.len {
            let _ = write!(s, "{}", first.grid.wavelength(i));
            for (_, sp) in spectra {
                let _ = write!(s, ",{}", sp.values[i]);
            }
            s.push('\n');
        }
    }
    s
}

/// Writes a spectrum as `.spd` (one `wavelength value` pair per line).
#[must_use]
pub fn to_spd(sp: &Spectrum) -> String {
    (0..sp.grid.len)
        .map(|i| format!("{} {}\n", sp.grid.wavelength(i), sp.values[i]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn csv(text: &str) -> Result<Vec<NamedSpectrum>, SpectrumReadError> {
        parse_csv(text, Path::new("t.csv"), &Limits::default())
    }

    fn err_text(r: Result<Vec<NamedSpectrum>, SpectrumReadError>) -> String {
        r.unwrap_err().to_string()
    }

    #[test]
    fn reads_header_and_columns() {
        let t = csv("# comment\nwavelength_nm,a,b\n400,1,2\n410,3,4\n").unwrap();
        assert_eq!(t.len(), 2);
        assert_eq!(t[1].name, "b");
        assert_eq!(t[1].data.values, vec![2.0, 4.0]);
        let t = csv("400,1\n410,3\r\n").unwrap();
        assert_eq!(t[0].name, "value");
    }

    #[test]
    fn errors_name_line_and_column() {
        assert_eq!(
            err_text(csv("w,v\n400,1\n410,x\n")),
            "t.csv:3, column 2: 'x' is not a number (expected a value)"
        );
        assert_eq!(
            err_text(csv("w,v\n400,1\n410,NaN\n")),
            "t.csv:3, column 2: 'NaN' is not finite (expected a value)"
        );
        assert_eq!(
            err_text(csv("w,v\n400,1\n400,2\n")),
            "t.csv:3, column 1: duplicate wavelength 400 nm"
        );
        assert_eq!(
            err_text(csv("w,v\n410,1\n400,2\n")),
            "t.csv:3, column 1: wavelength 400 nm after 410 nm (expected increasing wavelengths)"
        );
        assert_eq!(
            err_text(csv("w,a,b\n400,1,2\n410,3\n")),
            "t.csv:3: 2 fields, expected 3 like the first row"
        );
        assert!(err_text(csv("# nothing\n")).contains("no data rows"));
        assert!(err_text(csv("w,v\n400,inf\n")).contains("not finite"));
    }

    #[test]
    fn limits_refuse_before_allocating() {
        let lim = Limits {
            max_samples: 2,
            ..Limits::default()
        };
        let r = parse_csv("400,1\n410,2\n420,3\n", Path::new("t.csv"), &lim);
        assert!(r.unwrap_err().to_string().contains("more than 2 rows"));
    }

    #[test]
    fn spd_pairs() {
        let s = parse_spd(
            "400 1 410 2\n# c\n420, 3\n",
            Path::new("a.spd"),
            &Limits::default(),
        )
        .unwrap();
        assert_eq!(s.data.wavelengths_nm, vec![400.0, 410.0, 420.0]);
        let e = parse_spd("400 1 410\n", Path::new("a.spd"), &Limits::default()).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.spd:1, column 3: a wavelength without a value (expected pairs)"
        );
    }

    #[test]
    fn round_trip_writers() {
        let g = WavelengthGrid::from_range(400.0, 420.0, 10.0).unwrap();
        let sp = Spectrum::new(g, vec![0.5, 0.25, 0.125]);
        let back = csv(&to_csv(&[("r", &sp)])).unwrap();
        assert_eq!(back[0].data.values, sp.values);
        let back = parse_spd(&to_spd(&sp), Path::new("x.spd"), &Limits::default()).unwrap();
        assert_eq!(back.data.values, sp.values);
    }
}
