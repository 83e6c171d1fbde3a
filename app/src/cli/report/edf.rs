//! `waverad report edf`: per luminaire and SPD, the EDF's ratio against e(L1)/e(L2).

use crate::cli::luminaire::load_edf;
use std::path::PathBuf;
use waverad::quantity::pipeline::{CompressionTarget, compress_to};
use waverad::spectrum::WavelengthGrid;

/// Options of `waverad report edf`.
#[derive(clap::Args, Debug)]
pub struct EdfReportArgs {
    /// IES files.
    #[arg(required = true)]
    files: Vec<PathBuf>,
    /// SPDs (CIE illuminant names, `3000K`, or spectrum files), comma separated.
    #[arg(long, value_delimiter = ',', default_value = "B,C,D65")]
    spd: Vec<String>,
    /// Target ratios.
    #[arg(value_parser = crate::cli::args::ratio, long, value_delimiter = ',', default_value = "2,8,16,32,64")]
    ratios: Vec<f64>,
    /// Subdivision level of the sphere.
    #[arg(value_parser = crate::cli::args::usize_in(0, crate::cli::args::MAX_LEVEL), long, default_value_t = 4)]
    level: usize,
    /// Wavelength grid.
    #[arg(long, default_value = "380:780:5", value_parser = crate::cli::args::grid())]
    grid: WavelengthGrid,
    /// Output directory (edf.md, edf.csv).
    #[arg(long)]
    out: PathBuf,
}

pub fn run(a: EdfReportArgs) -> anyhow::Result<()> {
    let bar = crate::cli::progress_bar(a.files.len() * a.spd.len());
    let mut md = format!(
        "EDF compression: sphere at level {}, spectra on {} ({} samples), non-adaptive generic thresholds; ratio = (triangles × wavelengths) / kept.\n\n| luminaire | SPD | target | ratio | kept | bytes | e(L1) % | e(L2) % |\n|---|---|---:|---:|---:|---:|---:|---:|\n",
        a.level, a.grid, a.grid.len
    );
    let mut csv =
        String::from("luminaire,spd,target_ratio,ratio,kept,bytes,e_l1_percent,e_l2_percent\n");
    for f in &a.files {
        for spd in &a.spd {
            bar.set_message(format!("{} {spd}", f.display()));
            let e = load_edf(f, spd, a.level, a.grid, 0)?;
            for &r in &a.ratios {
                let s = waverad::quantity::pipeline::default_settings(2);
                let c = compress_to(
                    &e.table,
                    &e.transformed,
                    &s,
                    Some(e.plan.clone()),
                    CompressionTarget::Ratio(r),
                );
                md.push_str(&format!(
                    "| {} | {} | {r} | {:.2} | {} | {} | {:.3} | {:.3} |\n",
                    e.name,
                    e.spd.label(),
                    c.stats.ratio,
                    c.stats.kept,
                    c.stats.bytes,
                    c.stats.e_l1_percent,
                    c.stats.e_l2_percent
                ));
                csv.push_str(&format!(
                    "\"{}\",\"{}\",{r},{},{},{},{},{}\n",
                    e.name,
                    e.spd.label(),
                    c.stats.ratio,
                    c.stats.kept,
                    c.stats.bytes,
                    c.stats.e_l1_percent,
                    c.stats.e_l2_percent
                ));
            }
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    std::fs::create_dir_all(&a.out)?;
    waverad::io::write_atomic(&a.out.join("edf.md"), md.as_bytes())?;
    waverad::io::write_atomic(&a.out.join("edf.csv"), csv.as_bytes())?;
    print!("{md}");
    Ok(())
}
