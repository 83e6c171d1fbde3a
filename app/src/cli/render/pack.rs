//! `waverad pack`: a scene cut to what it uses.

use std::path::PathBuf;

/// Options of `waverad pack`.
#[derive(clap::Args, Debug)]
pub struct PackArgs {
    /// The scene file (JSON).
    pub scene: PathBuf,
    /// Output directory.
    #[arg(short, long)]
    pub out: PathBuf,
}

pub fn pack(a: PackArgs) -> anyhow::Result<()> {
    let report = waverad::render::pack::pack(&a.scene, &a.out)?;
    print!("{}", report.text());
    Ok(())
}
