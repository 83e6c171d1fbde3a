//! What a user names as an input — on the command line, in the inspector's file list, in a
//! report — parsed once, the same way everywhere ([`Input::parse`]).
//!
//! The rules, in order:
//! 1. an explicit kind, `KIND=REST` or `KIND:REST` with KIND one of `spectrum`, `brdf`,
//!    `phase`, `edf` (a `.csv` BRDF table needs `brdf=`, since a plain `.csv` is a spectrum);
//! 2. the file extension, case-insensitively: `.wvr` an asset, `.ies` a luminaire, `.bsdf`
//!    (RGL), `.binary` / `.merl` (MERL) a measured BRDF, `.csv` / `.spd` a spectrum;
//! 3. `cc:PATCH` and `cie:NAME`, the shipped spectra;
//! 4. the model name of an analytic phase function (`hg:g=0.8`, `mie:…`, `table:FILE`), then
//!    of an analytic BRDF (`ggx:gold:alpha=0.2`, `plastic:…`); the fields are checked when the
//!    input is built, so parsing never solves a Mie series or reads a file;
//! 5. anything else is an [`InputError`] that lists the forms.

use std::path::{Path, PathBuf};

/// A parsed input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Input {
    /// A spectrum: a file (`FILE`, `FILE#COLUMN`), `cc:PATCH` or `cie:NAME`, as
    /// [`crate::spectrum::load::load_spectrum`] reads it.
    Spectrum(String),
    /// A BRDF: a measured file ([`is_brdf_file`]) or an analytic specification.
    Brdf(String),
    /// A phase function specification ([`crate::phase::PhaseFunction::parse`]).
    Phase(String),
    /// An IES LM-63 luminaire.
    Edf(PathBuf),
    /// A waverad asset.
    Asset(PathBuf),
}

/// An input string none of the rules recognise.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
#[error(
    "input '{input}': not a spectrum (FILE.csv, FILE.spd, cc:PATCH, cie:NAME), a BRDF \
     (FILE.bsdf, FILE.binary, an analytic specification), a phase function, an IES file or a \
     .wvr asset; name the kind with spectrum=, brdf=, phase= or edf= ({why})"
)]
pub struct InputError {
    /// The input as given.
    pub input: String,
    /// Why no rule applies.
    pub why: String,
}

/// The BRDF file extensions (lower case): RGL, MERL (two spellings), tabulated CSV.
const BRDF_FILES: [&str; 4] = ["bsdf", "binary", "merl", "csv"];

/// The lower-case extension of `s` read as a path (before a `#COLUMN`), or "".
fn extension(s: &str) -> String {
    let path = s.split_once('#').map_or(s, |(p, _)| p);
    Path::new(path)
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase()
}

/// Whether a BRDF input names a measured file (by its extension) rather than an analytic
/// specification. An analytic specification has no such extension: `plastic:ks=0.5` reads as
/// extension `5`.
#[must_use]
pub fn is_brdf_file(s: &str) -> bool {
    BRDF_FILES.contains(&extension(s).as_str())
}

impl Input {
    /// Parses an input by the rules of the module documentation.
    ///
    /// ```
    /// use waverad::quantity::input::Input;
    /// assert_eq!(Input::parse("cie:D65").unwrap(), Input::Spectrum("cie:D65".into()));
    /// assert_eq!(Input::parse("lamp.IES").unwrap(), Input::Edf("lamp.IES".into()));
    /// assert_eq!(Input::parse("brdf=t.csv").unwrap(), Input::Brdf("t.csv".into()));
    /// assert_eq!(Input::parse("hg:g=0.8").unwrap(), Input::Phase("hg:g=0.8".into()));
    /// assert!(Input::parse("nonsense").is_err());
    /// ```
    ///
    /// # Errors
    /// [`InputError`] when no rule applies.
    pub fn parse(s: &str) -> Result<Input, InputError> {
        for (kind, sep) in [
            ("spectrum", '='),
            ("spectrum", ':'),
            ("brdf", '='),
            ("brdf", ':'),
            ("phase", '='),
            ("phase", ':'),
            ("edf", '='),
            ("edf", ':'),
        ] {
            if let Some(rest) = s
                .strip_prefix(kind)
                .and_then(|r| r.strip_prefix(sep))
                .filter(|r| !r.is_empty())
            {
                return Ok(match kind {
                    "spectrum" => Input::Spectrum(rest.into()),
                    "brdf" => Input::Brdf(rest.into()),
                    "phase" => Input::Phase(rest.into()),
                    _ => Input::Edf(rest.into()),
                });
            }
        }
        match extension(s).as_str() {
            "wvr" => return Ok(Input::Asset(s.into())),
            "ies" => return Ok(Input::Edf(s.into())),
            "bsdf" | "binary" | "merl" => return Ok(Input::Brdf(s.into())),
            "csv" | "spd" => return Ok(Input::Spectrum(s.into())),
            _ => {}
        }
        if s.starts_with("cc:") || s.starts_with("cie:") {
            return Ok(Input::Spectrum(s.into()));
        }
        // By the model's name alone: a full parse would solve a Mie series or read a table
        // file here (on the inspector's UI thread, and again when the input is built); the
        // builder reports what is wrong with the fields.
        let model = s
            .split(':')
            .next()
            .unwrap_or_default()
            .trim()
            .to_ascii_lowercase();
        if crate::phase::PHASE_MODELS.contains(&model.as_str()) {
            return Ok(Input::Phase(s.into()));
        }
        if crate::brdf::MODELS.contains(&model.as_str()) {
            return Ok(Input::Brdf(s.into()));
        }
        Err(InputError {
            input: s.into(),
            why: format!(
                "'{model}' is no phase function ({}) and no BRDF model ({})",
                crate::phase::PHASE_MODELS.join(", "),
                crate::brdf::MODELS.join(", ")
            ),
        })
    }

    /// The kind's word, as the command line's `--kind` and the asset header spell it.
    #[must_use]
    pub fn kind_word(&self) -> &'static str {
        match self {
            Input::Spectrum(_) => "spectrum",
            Input::Brdf(_) => "brdf",
            Input::Phase(_) => "phase",
            Input::Edf(_) => "edf",
            Input::Asset(_) => "asset",
        }
    }

    /// The text the input's reader takes (the part after an explicit `KIND=`).
    #[must_use]
    pub fn spec(&self) -> String {
        match self {
            Input::Spectrum(s) | Input::Brdf(s) | Input::Phase(s) => s.clone(),
            Input::Edf(p) | Input::Asset(p) => p.display().to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_form_is_recognised() {
        let cases = [
            ("cie:D65", Input::Spectrum("cie:D65".into())),
            ("cc:dark skin", Input::Spectrum("cc:dark skin".into())),
            ("a/b.csv#x", Input::Spectrum("a/b.csv#x".into())),
            ("lamp.spd", Input::Spectrum("lamp.spd".into())),
            ("spectrum=odd.txt", Input::Spectrum("odd.txt".into())),
            ("x/lamp.IES", Input::Edf("x/lamp.IES".into())),
            ("edf:lamp.dat", Input::Edf("lamp.dat".into())),
            ("m.bsdf", Input::Brdf("m.bsdf".into())),
            ("m.binary", Input::Brdf("m.binary".into())),
            ("m.merl", Input::Brdf("m.merl".into())),
            ("brdf=table.csv", Input::Brdf("table.csv".into())),
            ("brdf:plastic", Input::Brdf("plastic".into())),
            (
                "ggx:gold:alpha=0.2",
                Input::Brdf("ggx:gold:alpha=0.2".into()),
            ),
            (
                "plastic:color=0.5:ks=0.5",
                Input::Brdf("plastic:color=0.5:ks=0.5".into()),
            ),
            ("hg:g=0.8", Input::Phase("hg:g=0.8".into())),
            ("phase:rayleigh", Input::Phase("rayleigh".into())),
            ("a.WVR", Input::Asset("a.WVR".into())),
        ];
        for (s, want) in cases {
            assert_eq!(Input::parse(s).as_ref(), Ok(&want), "{s}");
        }
        let e = Input::parse("wobble:3").unwrap_err();
        assert!(e.to_string().contains("'wobble:3'") && e.to_string().contains("brdf="));
        // An empty explicit input is no input.
        assert!(Input::parse("brdf=").is_err());
        assert!(is_brdf_file("a/B.CSV") && !is_brdf_file("plastic:ks=0.5"));
    }
}
