//! The command line's numeric arguments, checked against what each one means: a proptest
//! feeds every numeric flag of every subcommand arbitrary text (finite and non-finite
//! numbers, negatives, zero, huge integers, words) and asserts that parsing accepts exactly
//! the meaningful values, decided by a naive oracle written from the flag's documented
//! range, and that every refusal names the flag. Parsing is all that runs: no file is read.

use clap::Parser;
use proptest::prelude::*;

use super::Cli;

/// What a flag's value must be.
#[derive(Clone, Copy, Debug)]
enum Meaning {
    /// A finite number ≥ 1.
    Ratio,
    /// A finite percentage in [0, 100].
    ErrorPercent,
    /// A finite number ≥ 0.
    Threshold,
    /// A finite number > 0.
    Positive,
    /// Any finite number.
    Finite,
    /// A finite percentage in [0, 100).
    Rate,
    /// An integer in `lo..=hi`.
    Int(u64, u64),
}

impl Meaning {
    /// The oracle: whether `text` is a meaningful value.
    fn accepts(self, text: &str) -> bool {
        let float = || text.trim().parse::<f64>().ok().filter(|v| v.is_finite());
        match self {
            Meaning::Ratio => float().is_some_and(|v| v >= 1.0),
            Meaning::ErrorPercent => float().is_some_and(|v| (0.0..=100.0).contains(&v)),
            Meaning::Threshold => float().is_some_and(|v| v >= 0.0),
            Meaning::Positive => float().is_some_and(|v| v > 0.0),
            Meaning::Finite => float().is_some(),
            Meaning::Rate => float().is_some_and(|v| (0.0..100.0).contains(&v)),
            Meaning::Int(lo, hi) => text.parse::<u64>().is_ok_and(|v| (lo..=hi).contains(&v)),
        }
    }
}

/// Every numeric flag: the command line it belongs to (which parses as it is), the flag, and
/// its meaning.
fn flags() -> Vec<(&'static [&'static str], &'static str, Meaning)> {
    use Meaning::*;
    const COMPRESS: &[&str] = &["compress", "plastic", "--kind", "brdf"];
    const SPECTRUM: &[&str] = &["spectrum", "compress", "cie:D65"];
    const EVAL: &[&str] = &["eval", "a.wvr"];
    const EXPORT: &[&str] = &["export", "a.wvr", "--format", "csv", "--output", "o.csv"];
    const RENDER: &[&str] = &["render", "scene.json"];
    const REPORT_BRDF: &[&str] = &["report", "brdf", "--out", "o", "plastic"];
    const REPORT_EDF: &[&str] = &["report", "edf", "--out", "o", "a.ies"];
    const REPORT_TIME: &[&str] = &["report", "time", "--out", "o"];
    const REPORT_SAMPLING: &[&str] = &["report", "sampling", "--out", "o"];
    const REPORT_SPECTRA: &[&str] = &["report", "spectra", "--out", "o", "cie:D65"];
    const BENCH_DWT: &[&str] = &["bench", "dwt"];
    const BENCH_READ: &[&str] = &["bench", "read", "a.wvr"];
    const BENCH_ALL: &[&str] = &["bench", "all"];
    const DWT: &[&str] = &["dwt", "--basis", "haar", "--mode", "zero"];
    let level = Int(0, 8);
    vec![
        (COMPRESS, "--level", level),
        (COMPRESS, "--level-in", level),
        (COMPRESS, "--ratio", Ratio),
        (COMPRESS, "--error", ErrorPercent),
        (COMPRESS, "--eps-in", Threshold),
        (COMPRESS, "--eps-out", Threshold),
        (COMPRESS, "--eps-spec", Threshold),
        (COMPRESS, "--timing-evals", Int(0, 1_000_000_000)),
        (COMPRESS, "--source-samples", Int(0, 10_000_000)),
        (COMPRESS, "--angle-level", Int(1, 14)),
        (EXPORT, "--lambda", Positive),
        (SPECTRUM, "--keep", Int(1, 1 << 20)),
        (SPECTRUM, "--ratio", Ratio),
        (SPECTRUM, "--error", ErrorPercent),
        (SPECTRUM, "--level", Int(0, 32)),
        (EVAL, "--lambda", Positive),
        (EXPORT, "--samples", Int(2, 1_000_000)),
        (RENDER, "--spp", Int(1, 1 << 20)),
        (RENDER, "--time", Positive),
        (RENDER, "--pass-spp", Int(1, 1024)),
        (RENDER, "--width", Int(1, 16_384)),
        (RENDER, "--height", Int(1, 16_384)),
        (RENDER, "--max-depth", Int(1, 1024)),
        (RENDER, "--exposure", Finite),
        (RENDER, "--photons", Int(0, 50_000_000)),
        (RENDER, "--photon-ratio", Rate),
        (RENDER, "--k", Int(1, 10_000)),
        (REPORT_BRDF, "--ratios", Ratio),
        (REPORT_BRDF, "--level", level),
        (REPORT_BRDF, "--timing-evals", Int(1, 1_000_000_000)),
        (REPORT_EDF, "--ratios", Ratio),
        (REPORT_EDF, "--level", level),
        (REPORT_TIME, "--ratios", Ratio),
        (REPORT_TIME, "--spectrum-ratios", Ratio),
        (REPORT_TIME, "--spectral-levels", Int(1, 32)),
        (REPORT_TIME, "--levels", level),
        (REPORT_TIME, "--sh-level", Int(0, 64)),
        (REPORT_TIME, "--sh-ratios", Ratio),
        (REPORT_TIME, "--timing-evals", Int(1, 1_000_000_000)),
        (REPORT_TIME, "--sampling-samples", Int(1, 1_000_000_000)),
        (REPORT_TIME, "--sampling-runs", Int(2, 1_000_000)),
        (REPORT_TIME, "--spp", Int(1, 1 << 20)),
        (REPORT_TIME, "--target-de", Positive),
        (REPORT_SAMPLING, "--samples", Int(1, 1_000_000_000)),
        (REPORT_SAMPLING, "--runs", Int(2, 1_000_000)),
        (REPORT_SPECTRA, "--keep", Int(1, 1 << 20)),
        (BENCH_DWT, "--level", Int(0, 64)),
        (BENCH_DWT, "--samples", Int(1, 65_535)),
        (BENCH_DWT, "--count", Int(1, 10_000_000)),
        (BENCH_DWT, "--repeat", Int(1, 1_000_000)),
        (BENCH_READ, "--repeat", Int(1, 1_000_000)),
        (BENCH_ALL, "--level", level),
        (BENCH_ALL, "--ratio", Ratio),
        (BENCH_ALL, "--timing-evals", Int(1, 1_000_000_000)),
        (BENCH_ALL, "--sh-order", Int(1, 24)),
        (BENCH_ALL, "--dwt-count", Int(1, 10_000_000)),
        (BENCH_ALL, "--samples", Int(1, 1_000_000_000)),
        (BENCH_ALL, "--render-spp", Int(1, 1 << 20)),
        (BENCH_ALL, "--render-size", Int(1, 16_384)),
        (BENCH_ALL, "--timeout", Int(1, 86_400)),
        (DWT, "--level", Int(0, 64)),
        (DWT, "--len", Int(1, 1 << 32)),
    ]
}

/// The flags that take a comma-separated list.
const LIST_FLAGS: &[&str] = &[
    "--ratios",
    "--spectrum-ratios",
    "--spectral-levels",
    "--levels",
    "--sh-ratios",
    "--photon-ratio",
    "--keep",
];

fn parse(argv: &[&str]) -> Result<Cli, clap::Error> {
    Cli::try_parse_from(std::iter::once("waverad").chain(argv.iter().copied()))
}

/// Values around every bound above, and text that is no number.
fn edge_values() -> Vec<String> {
    let mut v: Vec<String> = [
        "nan",
        "NaN",
        "inf",
        "-inf",
        "infinity",
        "1e400",
        "-1e400",
        "",
        " ",
        "abc",
        "1,5",
        "0x10",
        "1e-320",
        "0.0",
        "0",
        "1",
        "2",
        "0.5",
        "0.999999",
        "1.000001",
        "99.99",
        "100",
        "100.0001",
        "-1",
        "-0.5",
        "18446744073709551615",
        "18446744073709551616",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for bound in [
        8u64,
        32,
        64,
        1024,
        10_000,
        16_384,
        65_535,
        1_000_000,
        1 << 20,
        10_000_000,
    ] {
        for d in [bound - 1, bound, bound + 1] {
            v.push(d.to_string());
        }
    }
    for b in [50_000_000u64, 1_000_000_000, 1 << 32, 86_400] {
        v.push(b.to_string());
        v.push((b + 1).to_string());
    }
    v
}

fn check(argv: &[&str], flag: &str, meaning: Meaning, value: &str) -> Result<(), TestCaseError> {
    let arg = format!("{flag}={value}");
    let mut full: Vec<&str> = argv.to_vec();
    full.push(&arg);
    let got = parse(&full);
    // List flags (`--ratios 8,16,32`) take comma-separated values, each meaningful.
    // (`spectrum compress --keep` is one count; `report spectra --keep` a list.)
    let list = LIST_FLAGS.contains(&flag) && !(flag == "--keep" && argv[0] == "spectrum");
    let want = if list {
        value.split(',').all(|v| meaning.accepts(v))
    } else {
        meaning.accepts(value)
    };
    prop_assert_eq!(
        got.is_ok(),
        want,
        "{:?} {}: parse gave {:?}, the oracle says {}",
        argv,
        arg,
        got.as_ref().err().map(|e| e.to_string()),
        if want { "meaningful" } else { "meaningless" }
    );
    if let Err(e) = got {
        let msg = e.to_string();
        prop_assert!(
            msg.contains(flag),
            "the refusal does not name {}: {}",
            flag,
            msg
        );
    }
    Ok(())
}

#[test]
fn every_base_command_line_parses() {
    for (argv, flag, _) in flags() {
        assert!(
            parse(argv).is_ok(),
            "{argv:?} (base of {flag}) does not parse"
        );
    }
}

#[test]
fn numeric_flags_accept_exactly_their_meaningful_values_at_the_edges() {
    for (argv, flag, meaning) in flags() {
        for v in edge_values() {
            check(argv, flag, meaning, &v).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:e}")),
        (-1000.0f64..1000.0).prop_map(|v| v.to_string()),
        any::<u64>().prop_map(|v| v.to_string()),
        (0u64..100_000).prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        "[a-z]{1,6}",
        "[0-9.eE+-]{1,8}",
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, rng_seed: proptest::test_runner::RngSeed::Fixed(0x5eed), ..ProptestConfig::default() })]

    #[test]
    fn numeric_flags_accept_exactly_their_meaningful_values(i in 0usize..1000, v in value()) {
        let all = flags();
        let (argv, flag, meaning) = all[i % all.len()];
        check(argv, flag, meaning, &v)?;
    }
}

#[test]
fn a_grid_of_more_samples_than_an_asset_indexes_is_refused() {
    let e = parse(&[
        "compress",
        "plastic",
        "--kind",
        "brdf",
        "--grid",
        "380:780:0.001",
    ])
    .expect_err("refused");
    assert!(
        e.to_string().contains("--grid") && e.to_string().contains("65535"),
        "{e}"
    );
    assert!(
        parse(&[
            "compress",
            "plastic",
            "--kind",
            "brdf",
            "--grid",
            "380:780:5"
        ])
        .is_ok()
    );
    assert!(parse(&["compress", "plastic", "--kind", "brdf", "--grid", "0:780:5"]).is_err());
}
