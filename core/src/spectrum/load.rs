//! A spectrum named on the command line, in a scene or in the GUI: a file (`path.csv`,
//! `path.csv#column`, `.spd`), a ColorChecker patch (`cc:NAME`) or a CIE illuminant
//! (`cie:NAME`), read with [`super::file`] and the shipped tables of [`super::cie`].

use std::path::Path;

use super::cie::illuminant;
use super::file as spectra;
use super::{Extrapolation, Interpolation, Spectrum, Tabulated, WavelengthGrid};
use crate::file::Limits;

/// Why a spectrum could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    /// The file is wrong.
    #[error(transparent)]
    Read(#[from] spectra::SpectrumReadError),
    /// No column of that name.
    #[error("{path}: no column '{column}' (columns: {available})")]
    NoColumn {
        /// The file.
        path: String,
        /// The column asked for.
        column: String,
        /// The columns present.
        available: String,
    },
    /// Not a ColorChecker patch.
    #[error(
        "unknown or ambiguous ColorChecker N Ohta patch '{0}' (e.g. 'light skin', 'neutral 3.5')"
    )]
    UnknownPatch(String),
    /// Not a shipped illuminant.
    #[error("unknown CIE illuminant '{0}' (shipped: A, B, C, D50, D55, D65, D75, E, F1-F12)")]
    UnknownIlluminant(String),
    /// A non-uniform spectrum whose range cannot be resampled at 1 nm.
    #[error("{name}: cannot resample {lo} … {hi} nm at 1 nm for colorimetry: {why}")]
    Range {
        /// The spectrum's display name.
        name: String,
        /// First wavelength, nm.
        lo: f64,
        /// Last wavelength, nm.
        hi: f64,
        /// Why (e.g. more than 10⁷ samples).
        why: String,
    },
}

/// Resolves a spectrum specification to its samples as tabulated: `PATH` (first value column),
/// `PATH#COLUMN`, `cie:NAME` (a shipped CIE illuminant: `cie:D65`, `cie:F11`) or `cc:PATCH`
/// (a ColorChecker N Ohta patch: `cc:foliage`). Returns a display name.
///
/// # Errors
/// See [`LoadError`].
pub fn load_tabulated(spec: &str, limits: &Limits) -> Result<(String, Tabulated), LoadError> {
    let tab = |s: &Spectrum| Tabulated {
        wavelengths_nm: s.grid.wavelengths(),
        values: s.values.clone(),
    };
    if let Some(name) = spec.strip_prefix("cc:") {
        let s = crate::spectrum::cie::colorchecker_patch(name)
            .ok_or_else(|| LoadError::UnknownPatch(name.into()))?;
        return Ok((format!("ColorChecker {name}"), tab(s)));
    }
    if let Some(name) = spec.strip_prefix("cie:") {
        let s = illuminant(name).ok_or_else(|| LoadError::UnknownIlluminant(name.into()))?;
        return Ok((format!("CIE {}", name.to_ascii_uppercase()), tab(s)));
    }
    let (path, column) = match spec.split_once('#') {
        Some((p, c)) => (p, Some(c)),
        None => (spec, None),
    };
    let cols = spectra::read(Path::new(path), limits)?;
    let index = match column {
        None => 0,
        Some(c) => cols
            .iter()
            .position(|s| s.name == c)
            .ok_or_else(|| LoadError::NoColumn {
                path: path.into(),
                column: c.into(),
                available: cols
                    .iter()
                    .map(|s| s.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            })?,
    };
    let stem = Path::new(path)
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let several = cols.len() > 1;
    let chosen = cols
        .into_iter()
        .nth(index)
        .expect("a read table has a column");
    let name = if column.is_some() || several {
        format!("{stem} {}", chosen.name)
    } else {
        stem
    };
    Ok((name, chosen.data))
}

/// Loads one spectrum (see [`load_tabulated`]) and resamples it onto `grid` (Sprague,
/// constant extrapolation, as colour-science aligns spectra).
///
/// # Errors
/// See [`LoadError`].
pub fn load_spectrum(
    spec: &str,
    grid: WavelengthGrid,
    limits: &Limits,
) -> Result<(String, Spectrum), LoadError> {
    let (name, t) = load_tabulated(spec, limits)?;
    Ok((
        name,
        t.resample(grid, Interpolation::Sprague, Extrapolation::Constant),
    ))
}

/// Loads one spectrum on its own grid: as tabulated when uniformly spaced, else linearly
/// resampled at 1 nm over its range (for colorimetry of the data as given).
///
/// # Errors
/// See [`LoadError`].
pub fn load_native_spectrum(spec: &str, limits: &Limits) -> Result<(String, Spectrum), LoadError> {
    let (name, t) = load_tabulated(spec, limits)?;
    if let Some(s) = t.to_spectrum() {
        return Ok((name, s));
    }
    let w = &t.wavelengths_nm;
    let (lo, hi) = (w[0].ceil(), w[w.len() - 1].floor().max(w[0].ceil()));
    let grid = WavelengthGrid::from_range(lo, hi, 1.0).map_err(|e| LoadError::Range {
        name: name.clone(),
        lo,
        hi,
        why: e.to_string(),
    })?;
    Ok((
        name,
        t.resample(grid, Interpolation::Linear, Extrapolation::Constant),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_huge_non_uniform_range_is_an_error_not_a_panic() {
        let dir = std::env::temp_dir().join(format!("waverad-native-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("wide.csv");
        std::fs::write(&p, "wavelength_nm,value\n300,1\n301.5,1\n20000000,1\n").unwrap();
        let e = load_native_spectrum(p.to_str().unwrap(), &Limits::default()).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("10^7") && msg.contains("wide"), "{msg}");
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn unknown_illuminants_and_patches_are_named() {
        assert!(matches!(
            load_spectrum("cie:Q1", WavelengthGrid::VISIBLE_80, &Limits::default()),
            Err(LoadError::UnknownIlluminant(_))
        ));
        assert!(matches!(
            load_spectrum(
                "cc:no such patch",
                WavelengthGrid::VISIBLE_80,
                &Limits::default()
            ),
            Err(LoadError::UnknownPatch(_))
        ));
    }
}
