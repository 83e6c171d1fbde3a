//! `waverad render --integrator photon`: the photon-mapping table.

use std::sync::Arc;

use waverad::render::RenderScene;

use super::render::RenderArgs;

pub fn run(_a: &RenderArgs, _scene: Arc<RenderScene>) -> anyhow::Result<()> {
    anyhow::bail!("the photon integrator is being wired")
}
