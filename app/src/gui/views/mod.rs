//! The inspector's views, one per file (the egui demo pattern): each draws from the state it
//! is handed and returns the [`Command`](super::app::Command)s the user asked for;
//! [`Inspector::apply`](super::app::Inspector::apply) is the one place that changes the state.
//! A view that shows images keeps their texture handles until it draws again.

pub mod compression;
pub mod error;
pub mod menu;
pub mod preview;
pub mod quantities;
pub mod spectrum;
pub mod sphere;
pub mod status;
pub mod teaching;

use std::path::Path;

/// A short label of an input: its file name, or the specification.
pub(crate) fn short(input: &str) -> String {
    Path::new(input)
        .file_name()
        .filter(|_| !input.contains(':') || input.contains('/'))
        .map_or_else(|| input.to_string(), |n| n.to_string_lossy().into_owned())
}

/// The first line of a message, cut at 140 characters.
pub(crate) fn first_line(s: &str) -> String {
    let l = s.lines().next().unwrap_or_default();
    if l.chars().count() > 140 {
        format!("{}…", l.chars().take(140).collect::<String>())
    } else {
        l.to_string()
    }
}

/// The floor of the log-magnitude stem plots (|c| below 1e-8 is drawn there).
pub(crate) const LOG_FLOOR: f64 = -8.0;

/// log10 |c|, floored at [`LOG_FLOOR`].
pub(crate) fn log_mag(c: f64) -> f64 {
    c.abs().max(1e-300).log10().max(LOG_FLOOR)
}

/// Shows an RGBA8 image `side` points wide, keeping its texture in `textures` (the caller
/// clears them when it draws again).
pub(crate) fn image(
    ui: &mut egui::Ui,
    textures: &mut Vec<egui::TextureHandle>,
    name: &str,
    rgba: &[u8],
    size: [usize; 2],
    side: f32,
) {
    let img = egui::ColorImage::from_rgba_unmultiplied(size, rgba);
    let tex = ui
        .ctx()
        .load_texture(name, img, egui::TextureOptions::NEAREST);
    ui.image((
        tex.id(),
        egui::vec2(side, side * size[1] as f32 / size[0] as f32),
    ));
    textures.push(tex);
}
