//! The stiff and extreme cases of issue 8 (`waverad::stiff`), one test per family: every row
//! the report prints is asserted here against its stated bound, with no NaN or infinity and no
//! negative radiance. The suite itself is in the core so that `waverad report stiff` prints
//! exactly what these tests check.

use std::path::PathBuf;

use waverad::stiff::{self, Family, StiffRow};

mod common;

fn shared() -> Option<PathBuf> {
    common::shared_data_dir()
}

fn fixtures() -> PathBuf {
    common::fixture_path("stiff")
}

/// Prints the rows, asserts each, and that the family produced `at_least` rows.
fn assert_family(f: &Family, at_least: usize) {
    for s in &f.skipped {
        eprintln!("{s}");
    }
    assert!(
        f.rows.len() >= at_least,
        "expected at least {at_least} rows, got {}",
        f.rows.len()
    );
    let failures: Vec<String> = f
        .rows
        .iter()
        .inspect(|r| print_row(r))
        .filter_map(|r| r.check().err())
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

fn print_row(r: &StiffRow) {
    println!(
        "{:<12} {:<44} max {:.3e} mean {:.3e} nan {} neg {} bound {:.3e} {:.3}s  [{}]",
        r.family,
        r.case,
        r.max_error,
        r.mean_error,
        r.nan_inf,
        r.negative,
        r.bound,
        r.secs,
        r.setting
    );
}

#[test]
fn line_spectra() {
    let f = stiff::line_spectra(shared().as_deref());
    if shared().is_none() {
        common::skip_data("the measured LPS lamp (../shared/data is absent)");
    }
    assert_family(&f, 19);
    // Known answers: a single-sample spike is exactly representable by Haar with one
    // coefficient per level plus the approximation (8 at level 7 for 80 samples).
    let spike = f
        .rows
        .iter()
        .find(|r| r.case == "spike at sample 40" && r.setting.starts_with("haar"))
        .unwrap();
    assert!(spike.max_error <= 1e-12, "{spike:?}");
}

#[test]
fn dynamic_range_zero_and_constant() {
    let f = stiff::dynamic_range();
    assert_family(&f, 5);
    let zero = f
        .rows
        .iter()
        .find(|r| r.case == "all-zero spectrum")
        .unwrap();
    assert_eq!(zero.max_error, 0.0);
}

#[test]
fn mirror_like_brdf_peaks() {
    assert_family(&stiff::mirror_brdfs(), 8);
}

#[test]
fn peaked_phase_functions() {
    assert_family(&stiff::phase_peaks(), 8);
}

#[test]
fn grazing_incidence() {
    assert_family(&stiff::grazing(), 8);
}

#[test]
fn subdivision_levels_0_to_8() {
    assert_family(&stiff::subdivision(8), 9);
}

#[test]
fn f32_against_f64_accumulation() {
    let f = stiff::f32_drift();
    assert_family(&f, 5);
    // The drift is real (f32 sums of 10^6 terms differ from f64) and grows with the count.
    let drift: Vec<f64> = f.rows[..3].iter().map(|r| r.max_error).collect();
    assert!(drift[2] > 0.0 && drift[2] > drift[0], "{drift:?}");
}

#[test]
fn lengths_1_2_3_and_primes() {
    assert_family(&stiff::lengths(), 12);
}

#[test]
fn ies_one_plane_and_all_zero() {
    let f = stiff::ies_degenerate(&fixtures()).unwrap();
    assert_family(&f, 9);
}

#[test]
fn rows_serialise_to_csv_and_markdown() {
    let f = stiff::dynamic_range();
    let csv = stiff::to_csv(&f.rows);
    assert_eq!(csv.lines().count(), f.rows.len() + 1);
    assert!(csv.lines().skip(1).all(|l| l.ends_with(",true")));
    let md = stiff::to_markdown(&f.rows, &["SKIPPED: x".into()]);
    assert!(md.contains("| 1 | range |") && md.contains("SKIPPED: x"));
    // A failing row is reported as such.
    let mut bad = f.rows[0].clone();
    bad.negative = 2;
    assert!(bad.check().unwrap_err().contains("2 negative values"));
    bad.negative = 0;
    bad.max_error = bad.bound * 2.0 + 1.0;
    assert!(bad.check().is_err());
}
