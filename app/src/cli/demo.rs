//! `waverad demo` (and `waverad` with no command): the spectral report on bundled data.

use waverad::spectrum::WavelengthGrid;

use crate::cli::report::spectra as report;
use crate::cli::spectrum::KindArg;

/// Options of `waverad demo`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// Also write spectra.csv and spectra.md here.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
}

/// Bundled inputs: five ColorChecker N Ohta patches and seven CIE illuminants.
pub fn bundled_inputs() -> Vec<String> {
    let mut v: Vec<String> = ["light skin", "blue sky", "foliage", "red", "neutral 3.5"]
        .iter()
        .map(|p| format!("cc:{p}"))
        .collect();
    v.extend(
        ["A", "B", "C", "D65", "F2", "F7", "F11"]
            .iter()
            .map(|i| format!("cie:{i}")),
    );
    v
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let grid = WavelengthGrid::VISIBLE_80;
    println!(
        "waverad demo: wavelet compression of bundled spectra (ColorChecker N Ohta patches, CIE illuminants)"
    );
    println!("keeping 16, 8 and 4 of 80 coefficients; `waverad --help` lists the commands.\n");
    let rows = report::compute(&bundled_inputs(), &[16, 8, 4], grid, KindArg::Auto, true)?;
    let md = report::markdown(&rows, grid);
    print!("{md}");
    if let Some(out) = a.out {
        std::fs::create_dir_all(&out)?;
        waverad::io::write_atomic(&out.join("spectra.md"), md.as_bytes())?;
        waverad::io::write_atomic(&out.join("spectra.csv"), report::csv(&rows).as_bytes())?;
    }
    Ok(())
}
