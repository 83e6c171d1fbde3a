//! The compression panel: the target (thresholds, ratio or error), the thresholds per
//! space, adaptivity and mode, the 1D basis and level; undo and redo; the live statistics and
//! the error-against-run-time curve of every setting tried.

use egui::{Color32, RichText};
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};
use waverad::quantity::spectrum::Criterion;

use crate::gui::app::{Command, Item};
use crate::gui::model::{Kind, LARGE_JOB_BYTES, Outcome, Params, Source, TargetMode};

/// The compression panel; it remembers the parameters a slider drag started from, which
/// become one undo step when the drag ends.
#[derive(Default)]
pub struct CompressionPanel {
    drag_origin: Option<Params>,
    /// Whether the enlarged error-against-run-time plot is open.
    pub tradeoff_open: bool,
}

impl CompressionPanel {
    /// Draws the parameters and statistics of `item`, the selected quantity
    /// (`snapshot_mode` hides the times).
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        item: Option<&Item>,
        snapshot_mode: bool,
    ) -> Vec<Command> {
        let mut cmds = Vec::new();
        ui.heading("Compression");
        let Some(it) = item else {
            ui.label("Nothing loaded.");
            return cmds;
        };
        let Some(kind) = it.kind() else {
            if let Some(e) = &it.error {
                ui.colored_label(Color32::LIGHT_RED, e);
            } else {
                ui.spinner();
            }
            return cmds;
        };
        let is_asset = matches!(
            it.built.as_deref().map(|b| &b.source),
            Some(Source::Asset(_))
        );
        let mut p = it.params.clone();
        let mut dragging = false;
        let mut changed = false;
        ui.add_enabled_ui(!is_asset, |ui| {
            ui.label("Target");
            ui.horizontal(|ui| {
                for (m, name, tip) in [
                    (TargetMode::Thresholds, "thresholds", "Use the thresholds below as set"),
                    (TargetMode::Ratio, "ratio", "Search the thresholds that meet a compression ratio (initial / kept)"),
                    (TargetMode::Error, "error", "Search the largest thresholds with e(L2) within a target"),
                ] {
                    changed |= ui.radio_value(&mut p.target, m, name).on_hover_text(tip).changed();
                }
            });
            // Both target sliders stay in place (a stable layout while dragging); moving one
            // selects its target.
            let r = ui
                .add(
                    egui::Slider::new(&mut p.ratio, 1.0..=2000.0)
                        .logarithmic(true)
                        .text("ratio"),
                )
                .on_hover_text(
                    "Target compression ratio: initial coefficients / kept coefficients",
                );
            if r.changed() {
                p.target = TargetMode::Ratio;
                changed = true;
            }
            dragging |= r.dragged();
            let r = ui
                .add(
                    egui::Slider::new(&mut p.error_percent, 0.01..=50.0)
                        .logarithmic(true)
                        .text("e(L2) %"),
                )
                .on_hover_text("Target relative L2 error in percent (solid-angle weighted)");
            if r.changed() {
                p.target = TargetMode::Error;
                changed = true;
            }
            dragging |= r.dragged();
            ui.separator();
            ui.label("Thresholds (relative, per space)");
            for (k, space) in kind.spaces().iter().enumerate() {
                if k >= p.eps.len() {
                    break;
                }
                let mut v = p.eps[k].max(1e-8);
                let r = ui
                    .add(
                        egui::Slider::new(&mut v, 1e-8..=1.0)
                            .logarithmic(true)
                            .custom_formatter(|x, _| format!("{x:.2e}"))
                            .text(*space),
                    )
                    .on_hover_text(format!(
                        "Threshold of the {space} space, relative to the range of the function it applies to; moving it switches to the 'thresholds' target"
                    ));
                if r.changed() {
                    p.eps[k] = v;
                    p.target = TargetMode::Thresholds;
                    changed = true;
                }
                dragging |= r.dragged();
            }
            if kind != Kind::Spectrum {
                changed |= ui
                    .checkbox(&mut p.adaptive, "adaptive")
                    .on_hover_text("Adaptive local thresholds ε·d, d the range of each coefficient function: uniform relative accuracy across the domain")
                    .changed();
                ui.horizontal(|ui| {
                    changed |= ui
                        .radio_value(&mut p.global, false, "generic")
                        .on_hover_text("Generic (nested) thresholding: outer space first, then inside every kept coefficient")
                        .changed();
                    changed |= ui
                        .radio_value(&mut p.global, true, "global")
                        .on_hover_text("One global threshold on the innermost coefficients, for comparison")
                        .changed();
                });
            }
            if kind != Kind::Phase {
                egui::ComboBox::from_label("1D basis")
                    .selected_text(p.basis.clone())
                    .show_ui(ui, |ui| {
                        changed |= ui
                            .selectable_value(&mut p.basis, "auto".to_string(), "auto")
                            .on_hover_text("Try every basis and keep the one with the lowest error")
                            .changed();
                        for b in waverad::wavelet::all_bases() {
                            changed |= ui
                                .selectable_value(&mut p.basis, b.name.clone(), &b.name)
                                .changed();
                        }
                    })
                    .response
                    .on_hover_text("The wavelet basis of the wavelength space ('auto' searches the best)");
            }
            if kind == Kind::Edf && !is_asset {
                egui::ComboBox::from_label("sphere basis")
                    .selected_text(p.sphere.clone())
                    .show_ui(ui, |ui| {
                        for (name, tip) in SPHERE_BASES {
                            changed |= ui
                                .selectable_value(&mut p.sphere, name.to_string(), name)
                                .on_hover_text(tip)
                                .changed();
                        }
                    })
                    .response
                    .on_hover_text("The wavelet basis of the directions (`--sphere-basis`): spherical Haar on the triangles, or a lifted vertex basis one level finer; the vertex bases compress without the threshold index, so each change takes a full compression");
            }
            if kind == Kind::Spectrum && p.basis == "auto" {
                egui::ComboBox::from_label("chosen by")
                    .selected_text(criterion_label(p.criterion))
                    .show_ui(ui, |ui| {
                        for c in Criterion::ALL {
                            changed |= ui
                                .selectable_value(&mut p.criterion, c, criterion_label(c))
                                .changed();
                        }
                    })
                    .response
                    .on_hover_text("What the basis search minimises: e(L2) of the samples, the relative XYZ error, or CIEDE2000 (the same choice as `spectrum compress --criterion`)");
                egui::ComboBox::from_label("light")
                    .selected_text(p.illuminant.clone())
                    .show_ui(ui, |ui| {
                        for name in waverad::spectrum::cie::illuminant_names() {
                            changed |= ui
                                .selectable_value(&mut p.illuminant, name.to_string(), name)
                                .changed();
                        }
                    })
                    .response
                    .on_hover_text("The CIE illuminant a reflectance's XYZ error and ΔE2000 are taken under (`--illuminant`); an emitter is judged against its own white");
            }
            let (lo, hi, tip) = if kind == Kind::Spectrum {
                (0, 6, "Decomposition level of the 1D transform (0 = the basis's deepest; with 'auto' the search chooses)")
            } else if kind == Kind::Edf {
                (1, 6, "Subdivision level of the sphere (8·4^L triangles); changing it rebuilds the quantity (a large rebuild asks first)")
            } else {
                (1, 5, "Subdivision level of both directional spaces; changing it rebuilds the quantity (a large rebuild, such as level 5×5, asks first)")
            };
            let r = ui
                .add(egui::Slider::new(&mut p.level, lo..=hi).text("level"))
                .on_hover_text(tip);
            // The level rebuilds: only on release.
            if r.drag_stopped() || (r.changed() && !r.dragged()) {
                changed = true;
            } else if r.dragged() {
                p.level = it.params.level;
            }
        });
        if is_asset {
            ui.label(RichText::new("A loaded asset: its compression is fixed.").weak());
        }
        egui::CollapsingHeader::new("Why these defaults")
            .id_salt("defaults")
            .show(ui, |ui| {
                for (what, why) in Params::reasons() {
                    ui.label(RichText::new(format!("{what}: {why}")).small());
                }
                ui.label(
                    RichText::new("The same defaults as `waverad compress`.")
                        .small()
                        .weak(),
                );
            });
        // A rebuild that will be large asks first, with its estimate.
        if changed
            && p.level != it.params.level
            && let Some(e) = it.built.as_ref().and_then(|b| b.estimate(p.level))
            && e.bytes > LARGE_JOB_BYTES
        {
            cmds.push(Command::AskLarge(p, e));
            return cmds;
        }
        if changed && p != it.params {
            if dragging && self.drag_origin.is_none() {
                self.drag_origin = Some(it.params.clone());
            }
            let record = !dragging && self.drag_origin.is_none();
            cmds.push(Command::SetParams { params: p, record });
        }
        // A drag ends: its starting parameters become one undo step.
        if !dragging
            && !ui.input(|i| i.pointer.any_down())
            && let Some(origin) = self.drag_origin.take()
        {
            cmds.push(Command::RecordUndo(origin));
        }
        ui.horizontal(|ui| {
            if ui
                .add_enabled(it.history.can_undo(), egui::Button::new("Undo"))
                .on_hover_text("Undo the last change of the parameters")
                .clicked()
            {
                cmds.push(Command::Undo);
            }
            if ui
                .add_enabled(it.history.can_redo(), egui::Button::new("Redo"))
                .on_hover_text("Redo the change undone last")
                .clicked()
            {
                cmds.push(Command::Redo);
            }
            if it.pinned.is_some() {
                if ui
                    .button("Unpin A")
                    .on_hover_text("Stop comparing with the pinned setting")
                    .clicked()
                {
                    cmds.push(Command::Unpin);
                }
            } else if ui
                .add_enabled(it.outcome.is_some(), egui::Button::new("Pin as A"))
                .on_hover_text("Keep this setting as A: change the thresholds and compare the new setting B with it (lobes, statistics, preview and the ΔE2000 map between them)")
                .clicked()
            {
                cmds.push(Command::Pin);
            }
            if it.busy() {
                ui.spinner()
                    .on_hover_text("A compression runs in the background");
            }
        });
        ui.separator();
        ui.label("Statistics");
        match &it.outcome {
            Some(o) => {
                stats_grid(ui, o, it.pinned.as_deref(), snapshot_mode);
                // Timings differ from run to run: snapshots leave the curve out.
                if !snapshot_mode && tradeoff_plot(ui, &it.curve, false) {
                    self.tradeoff_open = true;
                }
                if self.tradeoff_open {
                    let mut open = true;
                    egui::Window::new("Error against run time")
                        .open(&mut open)
                        .default_size([760.0, 500.0])
                        .resizable(true)
                        .show(ui.ctx(), |ui| {
                            ui.label(format!(
                                "{}: {} settings tried; the line is the Pareto front (lowest e(L2) for its time)",
                                o.stats.name,
                                it.curve.len()
                            ));
                            tradeoff_plot(ui, &it.curve, true);
                        });
                    self.tradeoff_open = open;
                }
            }
            None => {
                ui.spinner();
            }
        }
        if let Some(e) = &it.error {
            ui.colored_label(Color32::LIGHT_RED, e);
        }
        cmds
    }
}

/// e(L2) against reconstruction time for every setting tried on this quantity, with the
/// Pareto front ([`waverad::tradeoff::pareto_front`], as `waverad report time` draws it) and
/// the current setting.
/// The error-against-run-time plot of `curve`: a thumbnail in the panel (returns whether it
/// was clicked, to enlarge it) or, `large`, the whole window's plot with axes to read.
fn tradeoff_plot(ui: &mut egui::Ui, curve: &[[f64; 3]], large: bool) -> bool {
    if curve.is_empty() {
        return false;
    }
    if !large {
        ui.separator();
        ui.label("Error against run time (click to enlarge)")
            .on_hover_text("e(L2) against the time to reconstruct one spectrum, for every setting tried on this quantity; the line is the Pareto front (waverad report time draws the same)");
    }
    let xy: Vec<[f64; 2]> = curve.iter().map(|p| [p[0], p[1]]).collect();
    let mut front: Vec<[f64; 2]> = waverad::tradeoff::pareto_front(&xy)
        .into_iter()
        .map(|i| xy[i])
        .collect();
    front.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let last = *xy.last().expect("not empty");
    let plot = if large {
        Plot::new("tradeoff_large")
            .height(ui.available_height().max(240.0))
            .x_axis_label("reconstruction time per spectrum (µs, random directions)")
            .y_axis_label("e(L2) (%)")
    } else {
        Plot::new("tradeoff")
            .height(125.0)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .allow_boxed_zoom(false)
            .x_axis_label("µs per spectrum")
            .y_axis_label("e(L2) %")
    };
    plot.legend(Legend::default())
        .show(ui, |p| {
            p.points(
                Points::new("settings tried", PlotPoints::from(xy.clone()))
                    .radius(2.5)
                    .color(Color32::GRAY),
            );
            p.line(Line::new("Pareto front", PlotPoints::from(front)));
            p.points(
                Points::new("current", PlotPoints::from(vec![last]))
                    .radius(4.5)
                    .color(Color32::from_rgb(250, 200, 40)),
            );
        })
        .response
        .clicked()
}

/// The statistics of outcome `o`, with a column for the pinned setting `a` (A/B) when there
/// is one; `hide_times` leaves the run-dependent times out.
fn stats_grid(ui: &mut egui::Ui, o: &Outcome, a: Option<&Outcome>, hide_times: bool) {
    let cols = if a.is_some() { 3 } else { 2 };
    egui::Grid::new("stats")
        .num_columns(cols)
        .striped(true)
        .show(ui, |ui| {
            if a.is_some() {
                ui.label("");
                ui.label(RichText::new("B (current)").strong());
                ui.label(RichText::new("A (pinned)").strong());
                ui.end_row();
            }
            let rows_b = stat_rows(o, hide_times);
            let rows_a = a.map(|a| stat_rows(a, hide_times));
            for (k, (key, value, tip)) in rows_b.into_iter().enumerate() {
                ui.label(key).on_hover_text(tip);
                ui.label(value).on_hover_text(tip);
                if let Some(ra) = &rows_a {
                    ui.label(ra.get(k).map_or(String::new(), |r| r.1.clone()));
                }
                ui.end_row();
            }
        });
}

/// The rows of the statistics grid: (name, value, tooltip), every figure from the core.
fn stat_rows(o: &Outcome, hide_times: bool) -> Vec<(&'static str, String, &'static str)> {
    let s = &o.stats;
    let time = |v: String| if hide_times { "—".to_string() } else { v };
    // A live outcome's exact figures come from the background pass (`Outcome::refined`).
    let refining = !o.refined;
    let mut rows = vec![
        (
            "kept",
            format!("{} of {}", s.kept, s.initial),
            "Kept innermost coefficients of the initial count",
        ),
        (
            "ratio",
            format!("{:.2}:1", s.ratio),
            "Compression ratio initial / kept",
        ),
        (
            "bytes",
            format!("{}", s.bytes),
            "Bytes of the stored sparse form",
        ),
        (
            "e(L1)",
            if refining {
                "refining…".into()
            } else {
                format!("{:.4} %", s.e_l1_percent)
            },
            "Relative L1 error, solid-angle weighted (exact pass: refines in the background after a change)",
        ),
        (
            "e(L2)",
            if refining {
                format!("≈ {:.4} % (refining)", s.e_l2_percent)
            } else {
                format!("{:.4} %", s.e_l2_percent)
            },
            "Relative L2 error, solid-angle weighted; while refining, the threshold index's figure from the dropped coefficients (Parseval, before the clamp at zero)",
        ),
        (
            "XYZ error",
            match s.xyz_error_percent {
                None => "—".into(),
                Some(v) if refining => format!("{v:.4} % (refining)"),
                Some(v) => format!("{v:.4} %"),
            },
            "Relative CIE XYZ error of the spectrum (at the picked direction for directional quantities)",
        ),
    ];
    // Spectra only.
    if let Some(v) = s.delta_e2000 {
        rows.push((
            "ΔE2000",
            format!("{v:.4}"),
            "CIEDE2000 between the colours of the spectrum and its reconstruction: a reflectance under the chosen light, an emitter against its own white (Y = 100)",
        ));
    }
    rows.extend([
        (
            "analysis",
            time(format!("{:.1} ms", s.analysis_secs * 1e3)),
            "Time of the compression: thresholding, target search, validity pass",
        ),
        (
            "reconstruction",
            if refining && !hide_times {
                "refining…".into()
            } else {
                time(format!("{:.2} µs", s.reconstruction_us))
            },
            "Mean time to reconstruct one spectrum (or value) at a random direction (pair)",
        ),
        (
            "job",
            time(format!("{:.1} ms", o.job_secs * 1e3)),
            "Time of the whole background job: compression and view data",
        ),
    ]);
    if let Some(b) = &s.basis {
        rows.push((
            "basis",
            b.clone(),
            "The 1D basis of the wavelength space, its boundary mode and level",
        ));
    }
    rows.push((
        "thresholds",
        s.eps
            .iter()
            .map(|e| format!("{e:.2e}"))
            .collect::<Vec<_>>()
            .join(", "),
        "The relative thresholds used, outer space first",
    ));
    rows
}

/// The spherical bases of an EDF's directions, with what each is.
const SPHERE_BASES: [(&str, &str); 4] = [
    (
        "haar",
        "Spherical Haar on the triangles: piecewise constant, orthonormal, re-thresholded from the index",
    ),
    (
        "linear",
        "Lifted linear vertex wavelets: piecewise linear on the next level's triangles",
    ),
    (
        "butterfly",
        "Lifted butterfly vertex wavelets: smooth interpolating subdivision",
    ),
    (
        "auto",
        "The most accurate of Haar, linear and butterfly at the target",
    ),
];

/// The name of a search criterion in the compression panel.
fn criterion_label(c: Criterion) -> &'static str {
    match c {
        Criterion::L2 => "e(L2)",
        Criterion::Xyz => "XYZ error",
        Criterion::De2000 => "ΔE2000",
    }
}
