//! `waverad report time`. Scaffold: filled in by issue 8.

/// Options of `waverad report time`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory.
    #[arg(long)]
    pub out: std::path::PathBuf,
}

pub fn run(_a: Args) -> anyhow::Result<()> {
    anyhow::bail!("report time is not built yet")
}
