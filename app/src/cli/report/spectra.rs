//! `waverad report spectra`: per spectrum and kept count, the best basis against Haar alone.

use std::path::PathBuf;

use anyhow::Context;
use indicatif::ProgressBar;
use waverad::io::Limits;
use waverad::quantity::spectrum::{
    BasisSpec, SpectrumCompression, SpectrumKind, compress_spectrum,
};
use waverad::spectrum::WavelengthGrid;
use waverad::spectrum::load::load_spectrum;
use waverad::wavelet::Planner;
use waverad::wavelet::compress::Target;

use crate::cli::spectrum::KindArg;

/// Options of `waverad report spectra`.
#[derive(clap::Args, Debug)]
pub struct SpectraArgs {
    /// Spectra: CSV or .spd files (`FILE#COLUMN` picks a column; a file without one gives every
    /// column) `cie:NAME` or `cc:PATCH`.
    #[arg(required = true)]
    inputs: Vec<String>,
    /// Kept coefficient counts, comma separated.
    #[arg(value_parser = crate::cli::args::usize_in(1, 1 << 20), long, default_value = "16,8,4", value_delimiter = ',')]
    keep: Vec<usize>,
    /// Wavelength grid, START:END:STEP nm.
    #[arg(long, default_value = "380:775:5", value_parser = crate::cli::args::grid())]
    grid: WavelengthGrid,
    /// What the spectra are.
    #[arg(long, value_enum, default_value_t = KindArg::Auto)]
    kind: KindArg,
    /// Output directory for spectra.csv and spectra.md.
    #[arg(long)]
    out: PathBuf,
    /// Print JSON rows on stdout instead of the Markdown table.
    #[arg(long)]
    json: bool,
}

/// One row of the report.
#[derive(serde::Serialize, Clone, Debug)]
pub struct Row {
    pub spectrum: String,
    pub kind: SpectrumKind,
    pub keep: usize,
    pub best: SpectrumCompression,
    pub haar: SpectrumCompression,
}

/// Expands inputs: a file without `#COLUMN` stands for all its columns.
pub fn expand_inputs(inputs: &[String]) -> anyhow::Result<Vec<String>> {
    let mut out = Vec::new();
    for i in inputs {
        if i.starts_with("cie:") || i.starts_with("cc:") || i.contains('#') {
            out.push(i.clone());
            continue;
        }
        let cols = waverad::spectrum::file::read(std::path::Path::new(i), &Limits::default())?;
        if cols.len() == 1 {
            out.push(i.clone());
        } else {
            out.extend(cols.iter().map(|c| format!("{i}#{}", c.name)));
        }
    }
    Ok(out)
}

/// Computes the rows (with a progress bar on stderr when `progress`).
pub fn compute(
    inputs: &[String],
    keep: &[usize],
    grid: WavelengthGrid,
    kind: KindArg,
    progress: bool,
) -> anyhow::Result<Vec<Row>> {
    let planner = Planner::new();
    let bar = if progress {
        crate::cli::progress_bar(inputs.len() * keep.len())
    } else {
        ProgressBar::hidden()
    };
    let haar = BasisSpec::Named {
        name: "haar".into(),
        mode: None,
        level: None,
    };
    let mut rows = Vec::new();
    for input in inputs {
        let (name, s) = load_spectrum(input, grid, &Limits::default())
            .with_context(|| format!("loading {input}"))?;
        let k = kind.resolve(&s.values);
        for &n in keep {
            bar.set_message(format!("{name}, N = {n}"));
            let best = compress_spectrum(&planner, &s, k, &BasisSpec::Auto, Target::Keep(n))?;
            let h = compress_spectrum(&planner, &s, k, &haar, Target::Keep(n))?;
            rows.push(Row {
                spectrum: name.clone(),
                kind: k,
                keep: n,
                best,
                haar: h,
            });
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    Ok(rows)
}

/// The Markdown table.
pub fn markdown(rows: &[Row], grid: WavelengthGrid) -> String {
    let mut s = format!(
        "Spectra on {grid} ({} samples); best basis over every basis × mode × level, Haar (best mode and level) beside it.\n\n",
        grid.len
    );
    s.push_str("| spectrum | N | best basis | e(L1) % | e(L2) % | XYZ err % | Haar e(L1) % | Haar e(L2) % | Haar XYZ err % | search ms | eval µs |\n");
    s.push_str("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {} {} L{} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.1} | {:.3} |\n",
            r.spectrum,
            r.keep,
            r.best.basis,
            r.best.mode,
            r.best.level,
            r.best.e_l1_percent,
            r.best.e_l2_percent,
            r.best.xyz_error_percent,
            r.haar.e_l1_percent,
            r.haar.e_l2_percent,
            r.haar.xyz_error_percent,
            r.best.analysis_secs * 1e3,
            r.best.eval_us
        ));
    }
    s
}

/// The CSV table (one row per spectrum × N, keys with units).
pub fn csv(rows: &[Row]) -> String {
    let mut s = String::from(
        "spectrum,kind,keep,basis,mode,level,ratio,e_l1_percent,e_l2_percent,xyz_error_percent,analysis_secs,eval_us,haar_mode,haar_level,haar_e_l1_percent,haar_e_l2_percent,haar_xyz_error_percent\n",
    );
    for r in rows {
        s.push_str(&format!(
            "\"{}\",{:?},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.spectrum.replace('"', "'"),
            r.kind,
            r.keep,
            r.best.basis,
            r.best.mode,
            r.best.level,
            r.best.ratio,
            r.best.e_l1_percent,
            r.best.e_l2_percent,
            r.best.xyz_error_percent,
            r.best.analysis_secs,
            r.best.eval_us,
            r.haar.mode,
            r.haar.level,
            r.haar.e_l1_percent,
            r.haar.e_l2_percent,
            r.haar.xyz_error_percent
        ));
    }
    s
}

pub fn run(a: SpectraArgs) -> anyhow::Result<()> {
    let inputs = expand_inputs(&a.inputs)?;
    let rows = compute(&inputs, &a.keep, a.grid, a.kind, true)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let md = markdown(&rows, a.grid);
    waverad::io::write_atomic(&a.out.join("spectra.md"), md.as_bytes())?;
    waverad::io::write_atomic(&a.out.join("spectra.csv"), csv(&rows).as_bytes())?;
    if a.json {
        return crate::cli::print_json(&rows);
    }
    print!("{md}");
    eprintln!(
        "written {} and {}",
        a.out.join("spectra.md").display(),
        a.out.join("spectra.csv").display()
    );
    Ok(())
}
