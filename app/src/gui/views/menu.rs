//! The menu bar: File (open, recent, save, export, quit), Edit (undo, redo), View (tabs).

use super::short;
use crate::gui::app::{Command, Tab};
use crate::gui::export::What;
use crate::gui::model::History;

/// The menu bar (no state of its own).
#[derive(Default)]
pub struct MenuBar;

impl MenuBar {
    /// Draws the menu bar; `recent` are the recently opened inputs, `history` the selected
    /// quantity's undo history, `tab` the current view.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        recent: &[String],
        history: Option<&History>,
        tab: Tab,
    ) -> Vec<Command> {
        let mut cmds = Vec::new();
        egui::MenuBar::new().ui(ui, |ui| {
        ui.menu_button("File", |ui| {
            if ui
                .button("Open…")
                .on_hover_text("Open spectra (.csv, .spd), luminaires (.ies), measured BRDFs (.bsdf, .binary) or waverad assets (.wvr)")
                .clicked()
            {
                cmds.push(Command::OpenDialog);
                ui.close();
            }
            ui.menu_button("Open recent", |ui| {
                if recent.is_empty() {
                    ui.label("(none)");
                }
                for r in recent.iter().cloned() {
                    if ui.button(short(&r)).on_hover_text(&r).clicked() {
                        cmds.push(Command::Open(r));
                        ui.close();
                    }
                }
            });
            ui.separator();
            if ui
                .button("Save asset…")
                .on_hover_text("Save the compressed quantity in waverad's binary format (.wvr)")
                .clicked()
            {
                cmds.push(Command::ExportDialog(What::Asset));
                ui.close();
            }
            ui.menu_button("Export", |ui| {
                for (w, label, tip) in [
                    (What::Plot, "Plot (PNG, SVG)…", "The spectral plot as an SVG or PNG image"),
                    (What::Stats, "Statistics (JSON, CSV)…", "The live statistics as JSON or CSV"),
                    (What::Preview, "Preview (PNG)…", "The current preview render"),
                ] {
                    if ui.button(label).on_hover_text(tip).clicked() {
                        cmds.push(Command::ExportDialog(w));
                        ui.close();
                    }
                }
            });
            ui.separator();
            if ui.button("Quit").on_hover_text("Close the window").clicked() {
                ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
            }
        });
        ui.menu_button("Edit", |ui| {
            let (u, r) = history.map_or((false, false), |h| (h.can_undo(), h.can_redo()));
            if ui
                .add_enabled(u, egui::Button::new("Undo"))
                .on_hover_text("Undo the last threshold change (Ctrl+Z)")
                .clicked()
            {
                cmds.push(Command::Undo);
                ui.close();
            }
            if ui
                .add_enabled(r, egui::Button::new("Redo"))
                .on_hover_text("Redo (Ctrl+Shift+Z)")
                .clicked()
            {
                cmds.push(Command::Redo);
                ui.close();
            }
        });
        ui.menu_button("View", |ui| {
            for (t, name, tip) in Tab::ALL {
                if ui
                    .selectable_label(tab == t, name)
                    .on_hover_text(tip)
                    .clicked()
                {
                    cmds.push(Command::Tab(t));
                    ui.close();
                }
            }
            ui.separator();
            if ui
                .button("Maximise / restore the view (F11)")
                .on_hover_text("Hide or show the quantity list and the compression panel")
                .clicked()
            {
                cmds.push(Command::ToggleMaximise);
                ui.close();
            }
        });
    });
        cmds
    }
}
