//! The list of loaded quantities: name, kind, size, state; select, open, close.

use egui::{Color32, RichText};

use super::{first_line, short};
use crate::gui::app::{Command, Item};
use crate::gui::model::Kind;

/// The quantity list (no state of its own).
#[derive(Default)]
pub struct QuantityList;

impl QuantityList {
    /// Draws the list of `items` (`selected` highlighted; `snapshot_mode` hides build times).
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        items: &[Item],
        selected: usize,
        snapshot_mode: bool,
    ) -> Vec<Command> {
        ui.heading("Quantities");
        ui.add_space(4.0);
        let mut cmds = Vec::new();
        egui::ScrollArea::vertical().show(ui, |ui| {
            for (i, it) in items.iter().enumerate() {
                let name = it
                    .built
                    .as_ref()
                    .map_or_else(|| short(&it.input), |b| b.name.clone());
                let kind = it.kind().map_or("…", Kind::label);
                let state = if let Some(e) = &it.error {
                    RichText::new(format!("error: {}", first_line(e))).color(Color32::LIGHT_RED)
                } else if it.busy() && it.built.is_none() {
                    RichText::new("loading…").weak()
                } else if let Some(o) = &it.outcome {
                    RichText::new(format!(
                        "{:.1}:1, e(L2) {:.2} %",
                        o.stats.ratio, o.stats.e_l2_percent
                    ))
                    .weak()
                } else {
                    RichText::new("compressing…").weak()
                };
                let size = it.built.as_ref().map_or(String::new(), |b| {
                    let l = b.levels();
                    let lv = if l.is_empty() {
                        String::new()
                    } else {
                        format!(
                            " L{}",
                            l.iter()
                                .map(|x| x.to_string())
                                .collect::<Vec<_>>()
                                .join("×L")
                        )
                    };
                    if snapshot_mode {
                        format!("{} coefficients{lv}", b.size())
                    } else {
                        format!(
                            "{} coefficients{lv}, built in {:.1} s",
                            b.size(),
                            b.build_secs
                        )
                    }
                });
                ui.horizontal(|ui| {
                    let r = ui
                        .selectable_label(i == selected, format!("{name}  [{kind}]"))
                        .on_hover_text(format!("{}\n{size}", it.input));
                    if r.clicked() {
                        cmds.push(Command::Select(i));
                    }
                });
                ui.label(RichText::new(size).small().weak());
                ui.label(state.small());
                ui.separator();
            }
        });
        if ui
            .button("Open…")
            .on_hover_text("Open more files (or drop them onto the window)")
            .clicked()
        {
            cmds.push(Command::OpenDialog);
        }
        if !items.is_empty()
            && ui
                .button("Close selected")
                .on_hover_text("Remove the selected quantity from the list")
                .clicked()
        {
            cmds.push(Command::Close(selected));
        }
        cmds
    }
}
