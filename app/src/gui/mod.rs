//! The waverad inspector and editor (egui/eframe desktop app). Scaffold: filled in by issue 7.

pub mod sphere;

/// Options of `waverad gui`.
#[derive(clap::Args, Debug, Default)]
pub struct Args {
    /// Files to open (spectra, BRDFs, IES files, phase functions, waverad assets).
    pub files: Vec<std::path::PathBuf>,
}

/// Opens the window.
pub fn run(_a: Args) -> anyhow::Result<()> {
    anyhow::bail!("the desktop inspector is not built yet")
}
