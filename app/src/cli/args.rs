//! Value parsers for the command line's numeric arguments: each refuses, while the command
//! line is parsed and before any work starts, the values that have no meaning (a ratio below
//! 1:1, a NaN error, a zero-pixel image, a level deeper than any mesh waverad builds, a count
//! that could only exhaust memory), with a message that says what was expected. clap names
//! the argument.
//!
//! The bounds are the product's, not the machine's: a value inside them may still be slow
//! (a level-6 BRDF), but it means something and it is bounded.

use clap::builder::{RangedU64ValueParser, TypedValueParser};

/// The deepest octahedral subdivision level an argument may ask for: the deepest an asset
/// may declare (`quantity::asset::MAX_ASSET_LEVEL`).
pub(crate) const MAX_LEVEL: u64 = waverad::quantity::asset::MAX_ASSET_LEVEL as u64;
/// The widest or tallest image, in pixels.
pub(crate) const MAX_IMAGE_SIDE: u32 = 16_384;
/// The most bounces of a path.
pub(crate) const MAX_DEPTH: u32 = 1024;
/// The most samples per pixel (2²⁰).
pub(crate) const MAX_SPP: u32 = 1 << 20;
/// The most photons a map is traced with (each keeps a spectrum).
pub(crate) const MAX_PHOTONS: u64 = 50_000_000;
/// The most neighbours one photon-map gather reads.
pub(crate) const MAX_K: u64 = 10_000;
/// The most evaluations, samples or runs a timing or sampling figure asks for.
pub(crate) const MAX_COUNT: u64 = 1_000_000_000;
/// The most random direction pairs an error estimate draws (48 bytes each).
pub(crate) const MAX_SOURCE_SAMPLES: u64 = 10_000_000;
/// The most samples a 1D signal or an export curve has.
pub(crate) const MAX_SIGNAL_LEN: u64 = 1 << 32;

/// An integer in `lo..=hi`, as a `usize`.
pub(crate) fn usize_in(lo: u64, hi: u64) -> RangedU64ValueParser<usize> {
    RangedU64ValueParser::<usize>::new().range(lo..=hi)
}

/// A finite number, checked by `ok`, with `expected` saying what `ok` wants.
fn float(s: &str, ok: impl Fn(f64) -> bool, expected: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number (expected {expected})"))?;
    if v.is_finite() && ok(v) {
        Ok(v)
    } else {
        Err(format!("{v} has no meaning here (expected {expected})"))
    }
}

/// A compression ratio: finite, ≥ 1 (1:1 keeps everything).
pub(crate) fn ratio(s: &str) -> Result<f64, String> {
    float(s, |v| v >= 1.0, "a ratio ≥ 1, e.g. 20 for 20:1")
}

/// A relative error target in percent: finite, in [0, 100].
pub(crate) fn error_percent(s: &str) -> Result<f64, String> {
    float(
        s,
        |v| (0.0..=100.0).contains(&v),
        "a relative L2 error in percent, 0 to 100",
    )
}

/// A relative threshold ε: finite, ≥ 0.
pub(crate) fn threshold(s: &str) -> Result<f64, String> {
    float(s, |v| v >= 0.0, "a relative threshold ≥ 0")
}

/// A strictly positive finite number (a time, a ΔE target, a wavelength).
pub(crate) fn positive(s: &str) -> Result<f64, String> {
    float(s, |v| v > 0.0, "a finite number > 0")
}

/// Any finite number (an exposure in EV may be negative).
pub(crate) fn finite(s: &str) -> Result<f64, String> {
    float(s, |_| true, "a finite number")
}

/// A compression rate τ in percent: 0 ≤ τ < 100 (100 % would keep no coefficient).
pub(crate) fn rate_percent(s: &str) -> Result<f64, String> {
    float(
        s,
        |v| (0.0..100.0).contains(&v),
        "a rate in percent, 0 ≤ τ < 100",
    )
}

/// A wavelength grid `START:END:STEP` of at most 65,535 samples (the asset stores spectral
/// indices as 16-bit numbers, and no renderer needs more).
pub(crate) fn grid() -> impl TypedValueParser<Value = waverad::spectrum::WavelengthGrid> {
    clap::builder::StringValueParser::new().try_map(|s: String| {
        let g = waverad::spectrum::WavelengthGrid::parse(&s).map_err(|e| e.to_string())?;
        if g.len > u16::MAX as usize {
            return Err(format!(
                "the grid {s} has {} samples (expected at most {})",
                g.len,
                u16::MAX
            ));
        }
        if g.start_nm <= 0.0 {
            return Err(format!(
                "the grid {s} starts at {} nm (expected a wavelength > 0)",
                g.start_nm
            ));
        }
        Ok(g)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn float_parsers_refuse_what_has_no_meaning() {
        for bad in ["nan", "inf", "-inf", "0.5", "-3", "x", ""] {
            assert!(ratio(bad).is_err(), "ratio {bad}");
        }
        assert_eq!(ratio("20").unwrap(), 20.0);
        assert_eq!(ratio(" 1 ").unwrap(), 1.0);
        for bad in ["nan", "-0.1", "100.5", "inf"] {
            assert!(error_percent(bad).is_err(), "error {bad}");
        }
        assert_eq!(error_percent("0").unwrap(), 0.0);
        assert!(threshold("-1e-9").is_err() && threshold("0").is_ok());
        assert!(positive("0").is_err() && positive("1e-9").is_ok());
        assert!(finite("-2.5").is_ok() && finite("nan").is_err());
        assert!(rate_percent("100").is_err() && rate_percent("99.9").is_ok());
        let e = ratio("0.5").unwrap_err();
        assert!(e.contains("0.5") && e.contains("ratio ≥ 1"), "{e}");
    }
}
