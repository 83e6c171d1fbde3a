//! The error view: the per-triangle relative error on the sphere, and the ΔE2000 map of the
//! preview against its uncompressed render.

use egui::{Color32, RichText};

use super::image;
use crate::gui::app::Command;
use crate::gui::model::Outcome;
use crate::gui::preview::Frame;
use crate::gui::sphere::{ColourMap, SphereView};

/// The error view around its sphere widget.
pub struct ErrorTab {
    /// The error sphere (the app sets its data when the outcome changes).
    pub view: SphereView,
    textures: Vec<egui::TextureHandle>,
}

impl ErrorTab {
    /// The view around `view`.
    pub fn new(view: SphereView) -> ErrorTab {
        ErrorTab {
            view,
            textures: Vec::new(),
        }
    }

    /// Draws the per-triangle error of outcome `o` and the ΔE map of `frame`, the preview
    /// (`heatmap` its colour map).
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        o: &Outcome,
        frame: Option<&Frame>,
        heatmap: ColourMap,
    ) -> Vec<Command> {
        let mut cmds = Vec::new();
        self.textures.clear();
        let avail = ui.available_size();
        ui.label(RichText::new("Per-triangle relative error").strong());
        match &o.error {
            Some(e) => {
                let max = e.values.iter().fold(0.0f32, |m, v| m.max(*v));
                let mean = e.values.iter().sum::<f32>() / e.values.len().max(1) as f32;
                ui.label(format!(
                    "|f~ - f| / |f| over the values of each triangle: mean {:.3} %, max {:.3} %{}",
                    100.0 * mean,
                    100.0 * max,
                    if o.refined { "" } else { " (refining: before the albedo scale)" }
                ))
                .on_hover_text("Computed by the core's error_map; for a BRDF at the current incoming direction");
                ui.allocate_ui(egui::vec2(avail.x, avail.y * 0.55), |ui| {
                    let _ = self.view.ui(ui);
                });
            }
            None => {
                ui.label("No per-triangle error for this quantity (no directions, or no original table).");
            }
        }
        ui.separator();
        ui.label(RichText::new("ΔE2000 of the preview against its uncompressed render").strong());
        let Some(f) = frame else {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label("The preview is rendering…");
            });
            return cmds;
        };
        let (Some(de), Some((mean, max))) = (&f.delta_e, f.delta_e_stats) else {
            ui.label("This preview has no uncompressed reference.");
            return cmds;
        };
        let side = (ui.available_height() - 8.0).clamp(120.0, 320.0);
        ui.horizontal_top(|ui| {
            let scale = max.max(1.0);
            let rgba: Vec<u8> = de
                .iter()
                .flat_map(|v| {
                    let c = heatmap.rgb(f64::from(*v) / scale);
                    [c[0], c[1], c[2], 255]
                })
                .collect();
            image(ui, &mut self.textures, "delta-e", &rgba, f.size, side);
            ui.vertical(|ui| {
                ui.label(format!(
                    "after {} passes: mean {mean:.3}, max {max:.3}\n(ΔE ≈ 1 is the visibility threshold)",
                    f.passes
                ));
                let mut chosen = heatmap;
                egui::ComboBox::from_label("colour map")
                    .selected_text(heatmap.name())
                    .show_ui(ui, |ui| {
                        for c in [ColourMap::Magma, ColourMap::Viridis] {
                            ui.selectable_value(&mut chosen, c, c.name());
                        }
                    })
                    .response
                    .on_hover_text("Perceptual colour map of the ΔE heatmap (matplotlib's, through colorous)");
                if chosen != heatmap {
                    cmds.push(Command::SetHeatmap(chosen));
                }
                colour_bar(ui, heatmap, 0.0, scale, "ΔE2000");
            });
        });
        cmds
    }
}

fn colour_bar(ui: &mut egui::Ui, cm: ColourMap, lo: f64, hi: f64, label: &str) {
    let (rect, _) = ui.allocate_exact_size(egui::vec2(260.0, 14.0), egui::Sense::hover());
    let n = 64;
    for i in 0..n {
        let t = i as f64 / (n - 1) as f64;
        let c = cm.rgb(t);
        let x0 = rect.left() + rect.width() * i as f32 / n as f32;
        let x1 = rect.left() + rect.width() * (i + 1) as f32 / n as f32;
        ui.painter().rect_filled(
            egui::Rect::from_min_max(egui::pos2(x0, rect.top()), egui::pos2(x1, rect.bottom())),
            0.0,
            Color32::from_rgb(c[0], c[1], c[2]),
        );
    }
    ui.horizontal(|ui| {
        ui.label(format!("{lo:.2}"));
        ui.add_space(70.0);
        ui.label(label);
        ui.add_space(70.0);
        ui.label(format!("{hi:.2}"));
    });
}
