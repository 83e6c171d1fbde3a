//! The status line: running jobs with their times, and the last message.

use egui::{Color32, RichText};

use super::{first_line, short};
use crate::gui::app::{Command, Item};

/// The status line (no state of its own).
#[derive(Default)]
pub struct StatusLine;

impl StatusLine {
    /// Draws the running jobs of `items` and the last of `messages` (error = true).
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        items: &[Item],
        messages: &[(String, bool)],
    ) -> Vec<Command> {
        let mut cmds = Vec::new();
        ui.horizontal(|ui| {
            let jobs: Vec<String> = items
                .iter()
                .filter(|i| i.busy())
                .map(|i| {
                    let (what, secs) = i.job_state();
                    format!("{what} {} ({secs:.1} s)", short(&i.input))
                })
                .collect();
            if !jobs.is_empty() {
                ui.spinner();
                ui.label(jobs.join(", "));
                if ui
                    .small_button("Cancel")
                    .on_hover_text("Cancel the running jobs (a step in progress finishes and its result is dropped)")
                    .clicked()
                {
                    cmds.push(Command::CancelJobs);
                }
                ui.separator();
            }
            if let Some((m, err)) = messages.last() {
                let t = RichText::new(first_line(m));
                ui.label(if *err { t.color(Color32::LIGHT_RED) } else { t })
                    .on_hover_text(m.as_str());
                if ui
                    .small_button("x")
                    .on_hover_text("Dismiss the message")
                    .clicked()
                {
                    cmds.push(Command::DismissMessage);
                }
            } else {
                ui.label(RichText::new("Drop files onto the window to open them.").weak());
            }
        });
        cmds
    }
}
