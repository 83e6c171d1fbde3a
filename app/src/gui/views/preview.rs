//! The preview view: the progressive render with the compressed quantity beside the
//! uncompressed one, their ΔE2000, and the number of passes.

use super::image;
use crate::gui::app::Command;
use crate::gui::model::Kind;
use crate::gui::preview::{Frame, SWATCH_ILLUMINANTS};

/// The preview view (the textures of the frame it shows).
#[derive(Default)]
pub struct PreviewTab {
    textures: Vec<egui::TextureHandle>,
}

impl PreviewTab {
    /// Draws the preview `frame` of a `kind` quantity (`busy`: rendering, `progress` the
    /// fraction of `passes` done; `snapshot_mode` hides times).
    #[allow(clippy::too_many_arguments)]
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        kind: Option<Kind>,
        frame: Option<&Frame>,
        busy: bool,
        progress: Option<f32>,
        passes: u32,
        illuminant: &str,
        snapshot_mode: bool,
    ) -> Vec<Command> {
        let mut cmds = Vec::new();
        self.textures.clear();
        if kind == Some(Kind::Phase) {
            ui.label("A phase function is previewed in single scattering (a pencil beam through a thin medium), compressed beside the uncompressed table; the renderer's media take the same assets (a scene file's \"phase\" field).");
        }
        if kind == Some(Kind::Spectrum) {
            ui.horizontal(|ui| {
                ui.label("illuminant");
                for name in SWATCH_ILLUMINANTS {
                    if ui
                        .selectable_label(illuminant == name, name)
                        .on_hover_text(format!("See a reflectance's swatches under CIE {name}"))
                        .clicked()
                        && illuminant != name
                    {
                        cmds.push(Command::SetPreviewIlluminant(name.to_string()));
                    }
                }
            });
        }
        let Some(f) = frame else {
            ui.spinner();
            ui.label("starting the preview…");
            return cmds;
        };
        ui.label(format!(
            "{}: {} passes, {} samples per pixel, {}{}",
            f.caption,
            f.passes,
            f.samples,
            if snapshot_mode { "—".to_string() } else { format!("{:.2} s", f.secs) },
            if busy { " (rendering…)" } else { "" }
        ))
        .on_hover_text("The compressed quantity beside the uncompressed one; it restarts when the thresholds change (and again when the exact pass lands)");
        if let Some(p) = progress {
            ui.add(egui::ProgressBar::new(p).desired_width(300.0))
                .on_hover_text("Passes done of the passes asked for");
        }
        let side = (ui.available_width() / 2.0 - 16.0).clamp(120.0, 420.0);
        ui.horizontal(|ui| {
            ui.vertical(|ui| {
                ui.label(if f.ab { "B (current)" } else { "compressed" });
                image(ui, &mut self.textures, "preview", &f.rgba, f.size, side);
            });
            if let Some(r) = &f.reference {
                ui.vertical(|ui| {
                    ui.label(if f.ab {
                        "A (pinned)"
                    } else if kind == Some(Kind::Spectrum) {
                        "original"
                    } else {
                        "uncompressed"
                    });
                    image(ui, &mut self.textures, "reference", r, f.size, side);
                });
            }
        });
        if let Some((mean, max)) = f.delta_e_stats {
            ui.label(format!(
                "ΔE2000 mean {mean:.3}, max {max:.3} (see the Error view for the map)"
            ));
        }
        let mut passes = passes;
        if kind != Some(Kind::Spectrum)
            && ui
                .add(
                    egui::Slider::new(&mut passes, 1..=512)
                        .logarithmic(true)
                        .text("passes"),
                )
                .on_hover_text("Passes to accumulate (one sample per pixel each)")
                .changed()
        {
            cmds.push(Command::SetPreviewPasses(passes));
        }
        cmds
    }
}
