//! The inspector's views, one per file (the egui demo pattern): each draws from the state it
//! is handed and returns the [`Command`](super::app::Command)s the user asked for;
//! [`Inspector::apply`](super::app::Inspector::apply) is the one place that changes the state.
//! The sphere, error, preview and teaching views are drawn by `app.rs` still (they hold GPU
//! and job state).

pub mod compression;
pub mod menu;
pub mod quantities;
pub mod spectrum;
pub mod status;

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
