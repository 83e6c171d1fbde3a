//! `waverad report brdf|phase`: ratio against error and timings, generic vs global and
//! adaptive vs non-adaptive side by side.

use std::path::PathBuf;

use anyhow::Context;
use indicatif::ProgressBar;
use waverad::quantity::directional::{Samples, Settings, Tabulated, Transformed};
use waverad::quantity::pipeline::{CompressionTarget, compress_to, time_eval_us};
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::Mode;
use waverad::wavelet::dwt::Plan;
use waverad::wavelet::nested::{Compressible, ThresholdMode};

use crate::cli::quantity::{build_brdf, build_phase_fn};

/// Options shared by `report brdf` and `report phase`.
#[derive(clap::Args, Debug)]
pub struct DirArgs {
    /// Inputs (analytic specifications or files).
    #[arg(required = true)]
    inputs: Vec<String>,
    /// Target ratios.
    #[arg(value_parser = crate::cli::args::ratio, long, value_delimiter = ',', default_value = "2,8,16,32,64,128,256")]
    ratios: Vec<f64>,
    /// Subdivision level of each directional space.
    #[arg(value_parser = crate::cli::args::usize_in(0, crate::cli::args::MAX_LEVEL), long, default_value_t = 4)]
    level: usize,
    /// Wavelength grid (BRDFs).
    #[arg(long, default_value = "380:775:5", value_parser = crate::cli::args::grid())]
    grid: WavelengthGrid,
    /// Spectral basis (BRDFs): `auto` or a name.
    #[arg(long, default_value = "auto")]
    basis: String,
    /// Evaluations timed per row.
    #[arg(value_parser = crate::cli::args::usize_in(1, crate::cli::args::MAX_COUNT), long, default_value_t = 100_000)]
    timing_evals: usize,
    /// Output directory.
    #[arg(long)]
    out: PathBuf,
    /// Print JSON rows.
    #[arg(long)]
    json: bool,
}

/// One row.
#[derive(serde::Serialize, Clone, Debug)]
pub struct Row {
    pub input: String,
    pub target_ratio: f64,
    pub mode: ThresholdMode,
    pub adaptive: bool,
    pub ratio: f64,
    pub kept: usize,
    pub bytes: usize,
    pub e_l1_percent: f64,
    pub e_l2_percent: f64,
    pub analysis_secs: f64,
    pub eval_us: f64,
}

fn rows_for<S: Compressible + Samples + waverad::wavelet::index::Indexable>(
    name: &str,
    table: &Tabulated<S>,
    tr: &Transformed<S>,
    plan: Option<std::sync::Arc<Plan>>,
    depth: usize,
    a: &DirArgs,
    bar: &ProgressBar,
) -> Vec<Row> {
    let mut rows = Vec::new();
    for &r in &a.ratios {
        for mode in [ThresholdMode::Generic, ThresholdMode::Global] {
            for adaptive in [true, false] {
                if mode == ThresholdMode::Global && adaptive {
                    continue; // the global mode has no local thresholds
                }
                bar.set_message(format!("{name} {r}:1 {mode:?} adaptive={adaptive}"));
                let s = Settings {
                    eps: vec![1.0; depth],
                    adaptive,
                    mode,
                };
                let c = compress_to(table, tr, &s, plan.clone(), CompressionTarget::Ratio(r));
                rows.push(Row {
                    input: name.to_string(),
                    target_ratio: r,
                    mode,
                    adaptive,
                    ratio: c.stats.ratio,
                    kept: c.stats.kept,
                    bytes: c.stats.bytes,
                    e_l1_percent: c.stats.e_l1_percent,
                    e_l2_percent: c.stats.e_l2_percent,
                    analysis_secs: c.stats.analysis_secs,
                    eval_us: time_eval_us(&c, a.timing_evals),
                });
                bar.inc(1);
            }
        }
    }
    rows
}

fn markdown(kind: &str, rows: &[Row], a: &DirArgs) -> String {
    let mut s = format!(
        "{kind} compression, level {} × {}{}; ratios met within 1 % where the coefficient counts allow.\n\n",
        a.level,
        a.level,
        if kind == "BRDF" {
            format!(" × {} wavelengths ({})", a.grid.len, a.grid)
        } else {
            ", one wavelength".to_string()
        }
    );
    s.push_str("| input | target | thresholds | adaptive | ratio | kept | bytes | e(L1) % | e(L2) % | compress s | eval µs |\n");
    s.push_str("|---|---:|---|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {:.2} | {} | {} | {:.3} | {:.3} | {:.2} | {:.3} |\n",
            r.input,
            r.target_ratio,
            match r.mode {
                ThresholdMode::Generic => "generic",
                ThresholdMode::Global => "global",
            },
            if r.adaptive { "yes" } else { "no" },
            r.ratio,
            r.kept,
            r.bytes,
            r.e_l1_percent,
            r.e_l2_percent,
            r.analysis_secs,
            r.eval_us
        ));
    }
    s
}

fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "input,target_ratio,mode,adaptive,ratio,kept,bytes,e_l1_percent,e_l2_percent,analysis_secs,eval_us\n",
    );
    for r in rows {
        s.push_str(&format!(
            "\"{}\",{},{:?},{},{},{},{},{},{},{},{}\n",
            r.input.replace('"', "'"),
            r.target_ratio,
            r.mode,
            r.adaptive,
            r.ratio,
            r.kept,
            r.bytes,
            r.e_l1_percent,
            r.e_l2_percent,
            r.analysis_secs,
            r.eval_us
        ));
    }
    s
}

fn write(kind: &str, file: &str, rows: Vec<Row>, a: &DirArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let md = markdown(kind, &rows, a);
    waverad::io::write_atomic(&a.out.join(format!("{file}.md")), md.as_bytes())?;
    waverad::io::write_atomic(&a.out.join(format!("{file}.csv")), csv(&rows).as_bytes())?;
    if a.json {
        return crate::cli::print_json(&rows);
    }
    print!("{md}");
    Ok(())
}

pub fn brdf(a: DirArgs) -> anyhow::Result<()> {
    let b = crate::cli::progress_bar(a.inputs.len() * a.ratios.len() * 3);
    let mut rows = Vec::new();
    for input in &a.inputs {
        b.set_message(format!("tabulating {input}"));
        let built = build_brdf(
            input,
            a.grid,
            a.level,
            a.level,
            &a.basis,
            Mode::Periodization,
        )?;
        rows.extend(rows_for(
            input,
            &built.table,
            &built.transformed,
            Some(built.plan.clone()),
            3,
            &a,
            &b,
        ));
    }
    b.finish_and_clear();
    write("BRDF", "brdf", rows, &a)
}

pub fn phase(a: DirArgs) -> anyhow::Result<()> {
    let b = crate::cli::progress_bar(a.inputs.len() * a.ratios.len() * 3);
    let mut rows = Vec::new();
    for input in &a.inputs {
        b.set_message(format!("tabulating {input}"));
        let built = build_phase_fn(input, a.level)?;
        rows.extend(rows_for(
            input,
            &built.table,
            &built.transformed,
            None,
            2,
            &a,
            &b,
        ));
    }
    b.finish_and_clear();
    write("Phase function", "phase", rows, &a)
}
