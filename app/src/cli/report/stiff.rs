//! `waverad report stiff`: the stiff and extreme cases of issue 8 (line spectra, 1e-30 … 1e30
//! ranges, zero and constant spectra, mirror-like BRDF peaks, HG g = ±0.999 and a 5 µm Mie
//! droplet, grazing incidence, subdivision levels 0–8, f32 against f64 accumulation, lengths 1,
//! 2, 3 and primes, IES files with one plane or all-zero values). The suite is
//! [`waverad::stiff`]; `tests/stiff_cases.rs` asserts every row this prints.

use std::path::PathBuf;

use anyhow::Context;
use waverad::stiff::{SuiteOptions, run_all, to_csv, to_markdown};

/// Options of `waverad report stiff`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory (stiff.csv, stiff.md).
    #[arg(long)]
    pub out: PathBuf,
    /// Third-party data directory (for the measured low-pressure sodium lamp); skipped when
    /// absent.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/data"))]
    pub shared: PathBuf,
    /// Directory of the IES fixtures (one plane, all zero).
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/data/stiff"))]
    pub fixtures: PathBuf,
    /// Print JSON rows instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs the suite, writes `stiff.csv` and `stiff.md` (atomically) and prints the table; fails
/// (after writing) when a row misses its bound.
pub fn run(a: Args) -> anyhow::Result<()> {
    let opts = SuiteOptions {
        shared_data: a.shared.is_dir().then(|| a.shared.clone()),
        fixtures: a.fixtures.clone(),
    };
    let suite = run_all(&opts)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let md = format!(
        "# Stiff and extreme cases\n\nmax error: peak-normalised L∞ of a reconstruction (or the \
         row's stated measure), bounded; mean error: its relative L2 (reported). Every row is \
         asserted by tests/stiff_cases.rs.\n\n{}",
        to_markdown(&suite.rows, &suite.skipped)
    );
    waverad::io::write_atomic(&a.out.join("stiff.md"), md.as_bytes())
        .with_context(|| format!("writing {}", a.out.join("stiff.md").display()))?;
    waverad::io::write_atomic(&a.out.join("stiff.csv"), to_csv(&suite.rows).as_bytes())
        .with_context(|| format!("writing {}", a.out.join("stiff.csv").display()))?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&suite.rows)?);
    } else {
        print!("{md}");
    }
    let failed: Vec<String> = suite.rows.iter().filter_map(|r| r.check().err()).collect();
    if !failed.is_empty() {
        anyhow::bail!(
            "{} case(s) missed their bound:\n{}",
            failed.len(),
            failed.join("\n")
        );
    }
    Ok(())
}
