//! `waverad render` and `waverad pack`. Scaffold: filled in by issue 6.

/// Options of `waverad render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// The scene file (JSON).
    pub scene: std::path::PathBuf,
}

/// Options of `waverad pack`.
#[derive(clap::Args, Debug)]
pub struct PackArgs {
    /// The scene file (JSON).
    pub scene: std::path::PathBuf,
}

pub fn render(_a: RenderArgs) -> anyhow::Result<()> {
    anyhow::bail!("render is not built yet")
}

pub fn pack(_a: PackArgs) -> anyhow::Result<()> {
    anyhow::bail!("pack is not built yet")
}
