//! The teaching view: a spectrum decomposed step by step in a chosen basis (approximation
//! and the detail each finer level adds), its coefficients (click to remove one and watch the
//! error), and the basis's scaling function and wavelet.

use egui::Color32;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};

use std::sync::Arc;

use glam::DVec3;

use super::{LOG_FLOOR, log_mag};
use crate::gui::app::Command;
use crate::gui::model::{Built, GRID, Outcome};
use crate::gui::sphere::{SphereData, SphereView};
use crate::gui::teaching::{
    Decomposition, NestedLobes, Nesting, SphereLevels, basis_functions, explanation,
    nesting_explanation, sphere_explanation,
};
use waverad::wavelet::index::IndexEntry;
use waverad::wavelet::octa::Domain;
use waverad::wavelet::sphere::SphereMesh;

/// A basis name with its sampled scaling and wavelet functions (x, φ, ψ).
type BasisFunctions = (String, Vec<f64>, Vec<f64>, Vec<f64>);

/// What the teaching view shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TeachMode {
    /// The 1D transform of a spectrum.
    Spectrum,
    /// The octahedral levels of a lobe.
    Sphere,
    /// The generic transform's nesting: outer, inner and spectral coefficients.
    Nesting,
}

/// The teaching view: the decomposition shown, the step, and the coefficients removed by
/// hand.
pub struct TeachingTab {
    /// What is shown.
    pub mode: TeachMode,
    /// The sphere levels' state.
    sphere: SphereTeaching,
    /// The nesting's state.
    nesting: NestingTeaching,
    step: usize,
    removed: Vec<bool>,
    key: Option<(String, String)>,
    decomposition: Option<Decomposition>,
    functions: Option<BasisFunctions>,
    message: Option<String>,
}

/// The octahedral levels of the selected lobe on a sphere widget.
struct SphereTeaching {
    view: Option<SphereView>,
    level: usize,
    detail: bool,
    key: Option<(usize, usize, bool)>,
    levels: Option<(usize, SphereLevels)>,
    /// The finest triangles' solid angles, per (domain, level): a new outcome of the same
    /// quantity reuses them.
    areas: Option<((Domain, usize), Vec<f64>)>,
}

/// What the nesting's figures depend on: the picks and removals (a version) and the incoming
/// direction's bits.
type NestingKey = (u64, [u64; 3]);

/// The nesting of the selected quantity, with what it shows.
#[derive(Default)]
struct NestingTeaching {
    model: Option<Nesting>,
    /// (quantity, adaptive) the model was built for.
    key: Option<(usize, bool)>,
    /// Show the picked outer coefficient's inner function instead of the lobes.
    show_inner: bool,
    /// Show the spectral column's picked spectrum instead of its coefficients.
    show_spectrum: bool,
    /// Bumped on every pick or removal: the sphere data and figures follow it.
    version: u64,
    shown: Option<(u64, [u64; 3], bool)>,
    /// The e(L2) with the removals and the lobes, for the (version, incoming) they are for:
    /// computed once for the figures and the sphere widget.
    computed: Option<(NestingKey, f64, Option<NestedLobes>)>,
}

/// The e(L2) with the removals and the lobes of `n` at `incoming` for `key`, computed when
/// the key changed.
fn computed<'a>(
    cache: &'a mut Option<(NestingKey, f64, Option<NestedLobes>)>,
    key: NestingKey,
    n: &Nesting,
    incoming: DVec3,
) -> (f64, Option<&'a NestedLobes>) {
    if cache.as_ref().map(|c| c.0) != Some(key) {
        *cache = Some((key, n.e_l2_percent(), n.lobes(incoming)));
    }
    let c = cache.as_ref().expect("just set");
    (c.1, c.2.as_ref())
}

impl TeachingTab {
    /// The view, with a sphere widget for the octahedral levels.
    #[must_use]
    pub fn new(view: SphereView) -> TeachingTab {
        let mut t = TeachingTab::default();
        t.sphere.view = Some(view);
        t
    }
}

impl Default for TeachingTab {
    fn default() -> Self {
        TeachingTab {
            mode: TeachMode::Spectrum,
            nesting: NestingTeaching::default(),
            sphere: SphereTeaching {
                view: None,
                level: 0,
                detail: false,
                key: None,
                levels: None,
                areas: None,
            },
            step: usize::MAX,
            removed: Vec::new(),
            key: None,
            decomposition: None,
            functions: None,
            message: None,
        }
    }
}

impl TeachingTab {
    /// Draws the teaching view of outcome `o` (of quantity `built`, at incoming direction
    /// `incoming`); the 1D decomposition uses `basis`.
    pub fn ui(
        &mut self,
        ui: &mut egui::Ui,
        o: &Outcome,
        built: Option<&Arc<Built>>,
        incoming: DVec3,
        basis: &str,
    ) -> Vec<Command> {
        let mut cmds = Vec::new();
        let before = self.mode;
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.mode, TeachMode::Spectrum, "Spectrum (1D)")
                .on_hover_text("The wavelength space: a spectrum decomposed level by level");
            ui.selectable_value(&mut self.mode, TeachMode::Sphere, "Sphere (octahedral levels)")
                .on_hover_text(
                    "The directional space: the lobe on the octahedron's triangles, level by level",
                );
            ui.selectable_value(&mut self.mode, TeachMode::Nesting, "Nesting (generic transform)")
                .on_hover_text(
                    "How the spaces nest: outer coefficients whose values are inner spheres of coefficients, whose values are wavelet spectra",
                );
        });
        if self.mode != before {
            // The sphere widget is shared: whichever mode shows next sets its data again.
            self.sphere.key = None;
            self.nesting.shown = None;
        }
        match self.mode {
            TeachMode::Sphere => {
                self.sphere_ui(ui, o);
                return cmds;
            }
            TeachMode::Nesting => {
                self.nesting_ui(ui, o, built, incoming, &mut cmds);
                return cmds;
            }
            TeachMode::Spectrum => {}
        }
        let Some(signal) = o
            .spectrum_original
            .as_ref()
            .or(o.spectrum_compressed.as_ref())
            .cloned()
        else {
            ui.label("Teaching mode works on a spectrum: select a spectral quantity (a spectrum, an EDF or a BRDF).");
            return cmds;
        };
        let t = self;
        ui.horizontal(|ui| {
            let mut chosen = basis.to_string();
            egui::ComboBox::from_label("basis")
                .selected_text(basis)
                .show_ui(ui, |ui| {
                    for b in waverad::wavelet::all_bases() {
                        ui.selectable_value(&mut chosen, b.name.clone(), &b.name);
                    }
                })
                .response
                .on_hover_text(
                    "The 1D wavelet basis to decompose the spectrum with (periodization)",
                );
            if chosen != basis {
                cmds.push(Command::SetTeachingBasis(chosen));
            }
            ui.label(format!(
                "signal: {} at the picked direction ({} samples)",
                o.stats.name,
                signal.y.len()
            ));
        });
        let key = (
            format!("{}{:?}", o.stats.name, signal.y.first()),
            basis.to_string(),
        );
        if t.key.as_ref() != Some(&key) {
            t.key = Some(key);
            match Decomposition::new(&signal.y, basis) {
                Ok(d) => {
                    t.removed = vec![false; d.coeffs.len()];
                    t.step = d.levels();
                    t.decomposition = Some(d);
                    t.message = None;
                }
                Err(e) => {
                    t.decomposition = None;
                    t.message = Some(format!("{e:#}"));
                }
            }
            t.functions = basis_functions(basis)
                .ok()
                .map(|(x, a, b)| (basis.to_string(), x, a, b));
        }
        if let Some(m) = &t.message {
            ui.colored_label(Color32::LIGHT_RED, m);
        }
        let Some(d) = &t.decomposition else {
            return cmds;
        };
        let levels = d.levels();
        t.step = t.step.min(levels);
        ui.horizontal(|ui| {
            if ui
                .add_enabled(t.step < levels, egui::Button::new("< coarser"))
                .on_hover_text("Back one step: remove the finest detail band added")
                .clicked()
            {
                t.step += 1;
            }
            if ui
                .add_enabled(t.step > 0, egui::Button::new("finer >"))
                .on_hover_text("Next step: add the detail coefficients of the next finer level")
                .clicked()
            {
                t.step -= 1;
            }
            if ui
                .button("restore coefficients")
                .on_hover_text("Put back every coefficient removed by hand")
                .clicked()
            {
                t.removed.iter_mut().for_each(|r| *r = false);
            }
            let e = d.errors(&t.removed);
            let n_removed = t.removed.iter().filter(|r| **r).count();
            ui.label(format!(
                "{n_removed} removed by hand: e(L2) {:.3} %, e(L1) {:.3} %",
                e.e_l2_percent, e.e_l1_percent
            ));
        });
        ui.label(explanation(t.step, levels));
        let x = &signal.x;
        let approx = d.approximation(t.step, &t.removed);
        let detail = (t.step < levels).then(|| d.detail(t.step + 1, &t.removed));
        let h = (ui.available_height() / 2.0 - 30.0).max(120.0);
        let pts =
            |y: &[f64]| -> PlotPoints<'static> { x.iter().zip(y).map(|(a, b)| [*a, *b]).collect() };
        Plot::new("teach-approx")
            .height(h)
            .legend(Legend::default())
            .x_axis_label("wavelength (nm)")
            .show(ui, |p| {
                p.line(Line::new("signal", pts(&d.signal)).color(Color32::GRAY));
                p.line(
                    Line::new(
                        format!("approximation (step {})", levels + 1 - t.step),
                        pts(&approx),
                    )
                    .width(2.0),
                );
                if let Some(det) = &detail {
                    p.line(
                        Line::new("detail added", pts(det)).color(Color32::from_rgb(255, 140, 0)),
                    );
                }
            });
        ui.columns(2, |cols| {
            let ui = &mut cols[0];
            ui.label("Coefficients, log10 |c| (click a stem to remove or restore it)")
                .on_hover_text("Magnitudes |c| by position in wavedec order; grey = removed by hand, hollow = not yet added at this step");
            let removed = t.removed.clone();
            let step = t.step;
            let r = Plot::new("teach-coeffs")
                .height(h - 20.0)
                .allow_drag(false)
                .allow_zoom(false)
                .show(ui, |p| {
                    let mut on = Vec::new();
                    let mut off = Vec::new();
                    let mut later = Vec::new();
                    for (i, c) in d.coeffs.iter().enumerate() {
                        let l = d.level_of(i);
                        let pt = [i as f64, log_mag(*c)];
                        if removed[i] {
                            off.push(pt);
                        } else if l != 0 && l <= step {
                            later.push(pt);
                        } else {
                            on.push(pt);
                        }
                    }
                    p.points(Points::new("in use", on).stems(LOG_FLOOR as f32).radius(3.0).filled(true));
                    p.points(Points::new("not added yet", later).stems(LOG_FLOOR as f32).radius(3.0).filled(false));
                    p.points(Points::new("removed", off).stems(LOG_FLOOR as f32).radius(3.0).color(Color32::DARK_GRAY));
                    p.pointer_coordinate()
                });
            if r.response.clicked()
                && let Some(pc) = r.inner
            {
                let i = pc.x.round().clamp(0.0, (t.removed.len() - 1) as f64) as usize;
                t.removed[i] = !t.removed[i];
            }
            let ui = &mut cols[1];
            if let Some((name, fx, phi, psi)) = &t.functions {
                ui.label(format!("Scaling function φ and wavelet ψ of {name}"));
                let pts2 = |y: &[f64]| -> PlotPoints<'static> {
                    fx.iter().zip(y).map(|(a, b)| [*a, *b]).collect()
                };
                Plot::new("teach-functions")
                    .height(h - 20.0)
                    .legend(Legend::default())
                    .show(ui, |p| {
                        p.line(Line::new("φ (scaling)", pts2(phi)));
                        p.line(Line::new("ψ (wavelet)", pts2(psi)));
                    });
            }
        });
        cmds
    }
}

impl TeachingTab {
    /// The sphere levels of outcome `o`'s lobe: a level slider, approximation or detail on
    /// the sphere widget, the energy per level, and the explanation.
    fn sphere_ui(&mut self, ui: &mut egui::Ui, o: &Outcome) {
        let Some(lobe) = o.lobe_original.as_ref().or(o.lobe_compressed.as_ref()) else {
            ui.label("A spectrum has no directions: select an EDF, a BRDF or a phase function.");
            return;
        };
        let t = &mut self.sphere;
        let key = std::ptr::from_ref(lobe) as usize;
        if t.levels.as_ref().map(|l| l.0) != Some(key) {
            let at = (lobe.domain, lobe.level);
            if t.areas.as_ref().map(|a| a.0) != Some(at) {
                let mesh = SphereMesh::new(lobe.domain, lobe.level);
                t.areas = Some((at, mesh.leaf_areas().to_vec()));
            }
            let areas = &t.areas.as_ref().expect("just set").1;
            let values: Vec<f64> = lobe.values.iter().map(|v| f64::from(*v)).collect();
            let l = SphereLevels::new(&values, areas, lobe.domain.base_count());
            t.level = t.level.min(l.levels());
            t.levels = Some((key, l));
            t.key = None;
        }
        let Some((_, l)) = &t.levels else {
            return;
        };
        let levels = l.levels();
        ui.horizontal(|ui| {
            ui.add(egui::Slider::new(&mut t.level, 0..=levels).text("level"))
                .on_hover_text("The octahedral subdivision level shown: 0 is the octahedron's faces");
            ui.selectable_value(&mut t.detail, false, "approximation")
                .on_hover_text("The lobe averaged over each triangle of this level");
            ui.add_enabled_ui(t.level > 0, |ui| {
                ui.selectable_value(&mut t.detail, true, "detail added")
                    .on_hover_text("What this level adds to the one before: each child's mean minus its parent's");
            });
            ui.label(format!("{} ({})", o.lobe_label.0, o.stats.name));
        });
        if t.level == 0 {
            t.detail = false;
        }
        ui.label(sphere_explanation(t.level, levels));
        let show = (key, t.level, t.detail);
        if t.key != Some(show)
            && let Some(view) = &mut t.view
        {
            t.key = Some(show);
            let values = if t.detail {
                l.detail(t.level)
            } else {
                l.approx[t.level].clone()
            };
            view.set_captions(
                &format!(
                    "level {} {}",
                    t.level,
                    if t.detail { "detail" } else { "approximation" }
                ),
                "",
            );
            view.set_data(
                SphereData {
                    domain: lobe.domain,
                    level: t.level,
                    values: values.iter().map(|v| *v as f32).collect(),
                    label: format!(
                        "{} at level {}{}",
                        o.lobe_label.0,
                        t.level,
                        if t.detail { " (detail)" } else { "" }
                    ),
                    unit: o.lobe_label.1.clone(),
                },
                None,
            );
            view.set_error(None);
        }
        let total: f64 = l.energy.iter().sum();
        let h = ui.available_height();
        ui.horizontal_top(|ui| {
            ui.vertical(|ui| {
                ui.set_width(ui.available_width() * 0.62);
                ui.set_height(h);
                if let Some(view) = &mut t.view {
                    let _ = view.ui(ui);
                }
            });
            ui.vertical(|ui| {
                ui.label("Energy per level (share of Σ area·value²)")
                    .on_hover_text("Level 0: the coarse approximation's energy; level k: the energy of the detail it adds. They sum to the lobe's energy (Parseval: the levels are orthogonal).");
                let pts: Vec<[f64; 2]> = l
                    .energy
                    .iter()
                    .enumerate()
                    .map(|(k, e)| [k as f64, if total > 0.0 { 100.0 * e / total } else { 0.0 }])
                    .collect();
                Plot::new("sphere_energy")
                    .height(220.0)
                    .x_axis_label("level")
                    .y_axis_label("% of the energy")
                    .show(ui, |p| {
                        for q in &pts {
                            p.line(Line::new("", PlotPoints::from(vec![[q[0], 0.0], *q])).color(Color32::GRAY));
                        }
                        p.points(Points::new("energy", PlotPoints::from(pts.clone())).radius(4.0));
                        p.points(
                            Points::new("shown", PlotPoints::from(vec![pts[t.level]]))
                                .radius(6.0)
                                .color(Color32::from_rgb(250, 200, 40)),
                        );
                    });
                for (k, q) in pts.iter().enumerate() {
                    ui.label(format!("level {k}: {:.3} %", q[1]));
                }
            });
        });
    }
}

impl TeachingTab {
    /// The nesting's last figures: (e(L2) of the whole quantity, change of the lobe shown),
    /// percent.
    #[cfg(test)]
    #[must_use]
    pub fn nesting_figures(&self) -> Option<(f64, f64)> {
        self.nesting
            .computed
            .as_ref()
            .map(|c| (c.1, c.2.as_ref().map_or(0.0, |l| l.change_percent)))
    }
}

/// The bits of a direction, for keys.
fn dir_key(d: DVec3) -> [u64; 3] {
    [d.x.to_bits(), d.y.to_bits(), d.z.to_bits()]
}

impl TeachingTab {
    /// The nesting of the generic transform: one column per space (outer first) with its
    /// coefficients, a pick and a removal in each, and the lobe at the incoming direction
    /// as tabulated and with the removals.
    fn nesting_ui(
        &mut self,
        ui: &mut egui::Ui,
        o: &Outcome,
        built: Option<&Arc<Built>>,
        incoming: DVec3,
        cmds: &mut Vec<Command>,
    ) {
        let t = &mut self.nesting;
        let Some(built) = built else {
            ui.label("Loading…");
            return;
        };
        let key = (Arc::as_ptr(built) as usize, o.params.adaptive);
        if t.key != Some(key) {
            t.key = Some(key);
            t.model = Nesting::new(built.clone(), &o.params);
            if let Some(n) = &mut t.model {
                n.pick_on_path(incoming);
            }
            t.version += 1;
        }
        let Some(n) = &mut t.model else {
            ui.label(
                "A spectrum has one space: its nesting is the 1D view. Select an EDF, a BRDF or a phase function (a loaded asset keeps no full analysis).",
            );
            return;
        };
        ui.add(egui::Label::new(nesting_explanation(built.kind)).wrap());
        let dk = dir_key(incoming);
        let figures = {
            let (e, lobes) = computed(&mut t.computed, (t.version, dk), n, incoming);
            (e, lobes.map_or(0.0, |l| l.change_percent))
        };
        ui.horizontal_wrapped(|ui| {
            ui.label(format!(
                "{} removed by hand: e(L2) of the whole {} {:.3} % (exact, before the clamp at zero); the lobe shown changes by {:.3} %",
                n.removed_count(),
                built.kind.label(),
                figures.0,
                figures.1
            ));
            if ui
                .add_enabled(n.removed_count() > 0, egui::Button::new("restore all"))
                .on_hover_text("Put back every coefficient removed by hand")
                .clicked()
            {
                n.restore_all();
                t.version += 1;
            }
        });
        let depth = n.depth();
        let mut changed = false;
        let spectrum = &mut t.show_spectrum;
        ui.columns(depth, |cols| {
            for (lvl, ui) in cols.iter_mut().enumerate() {
                changed |= nesting_column(ui, n, lvl, incoming, spectrum);
            }
        });
        if changed {
            t.version += 1;
        }
        // The lobes, or the picked outer coefficient's inner function.
        if n.has_outer() {
            ui.horizontal(|ui| {
                ui.selectable_value(&mut t.show_inner, false, "the lobe: as tabulated | with the removals");
                ui.selectable_value(&mut t.show_inner, true, "the picked outer coefficient's inner function")
                    .on_hover_text("What the outer wavelet multiplies: its inner sphere of coefficients synthesised over the outgoing direction");
            });
        } else {
            t.show_inner = false;
        }
        let show = (t.version, dk, t.show_inner);
        if t.shown != Some(show)
            && let Some(view) = &mut self.sphere.view
        {
            t.shown = Some(show);
            let mesh = n.lobe_mesh();
            let data = |values: &[f64], label: String| SphereData {
                domain: mesh.domain,
                level: mesh.level,
                values: values.iter().map(|v| *v as f32).collect(),
                label,
                unit: o.lobe_label.1.clone(),
            };
            if t.show_inner {
                if let Some(f) = n.inner_function() {
                    let what = n
                        .picked
                        .first()
                        .map_or(String::new(), |e| n.describe(0, e.index));
                    view.set_captions(&format!("inner function of {what}"), "");
                    view.set_data(data(&f, format!("inner function of outer {what}")), None);
                }
            } else if let (_, Some(l)) = computed(&mut t.computed, (t.version, dk), n, incoming) {
                view.set_captions(
                    "as tabulated",
                    &format!("with {} removed", n.removed_count()),
                );
                view.set_data(
                    data(&l.original, o.lobe_label.0.clone()),
                    Some(data(
                        &l.removed,
                        format!("{} with the removals", o.lobe_label.0),
                    )),
                );
            }
            view.set_error(None);
            view.set_incoming(built.kind.has_incoming().then_some(incoming));
        }
        if let Some(view) = &mut self.sphere.view {
            let r = view.ui(ui);
            if let Some(d) = r.incoming_changed {
                cmds.push(Command::SetIncoming(d));
            }
        }
    }
}

/// One space's column of the nesting: its coefficients as stems (log10 of the L2 norm each
/// carries; click one to pick it), the picked one's description, and buttons to step
/// through them by size and to remove or restore it. Returns whether a pick or a removal
/// changed.
fn nesting_column(
    ui: &mut egui::Ui,
    n: &mut Nesting,
    lvl: usize,
    incoming: DVec3,
    spectrum: &mut bool,
) -> bool {
    let entries = n.entries(lvl);
    let name = n.space_name(lvl);
    let mut changed = false;
    ui.label(format!("{name}: {} coefficients", entries.len()))
        .on_hover_text(if lvl == 0 {
            "The outermost space's coefficients: log10 of the L2 norm each carries (everything below it)"
        } else {
            "The coefficients of the entry picked in the column to the left"
        });
    if entries.is_empty() {
        ui.label("Pick a coefficient in the column to the left.");
        return false;
    }
    let picked = n.picked.get(lvl).copied();
    let above = n.removed_above(lvl);
    let (mut on, mut off, mut sel) = (Vec::new(), Vec::new(), Vec::new());
    for e in &entries {
        let pt = [f64::from(e.index), log_mag(e.energy.sqrt())];
        if Some(e.at) == picked.map(|p| p.at) {
            sel.push(pt);
        }
        if above || n.is_removed(lvl, *e) {
            off.push(pt);
        } else {
            on.push(pt);
        }
    }
    let spectral = n.is_spectral(lvl);
    if spectral {
        ui.horizontal(|ui| {
            ui.selectable_value(spectrum, false, "coefficients");
            ui.selectable_value(spectrum, true, "spectrum")
                .on_hover_text("The picked directional coefficient's wavelet spectrum synthesised: as analysed, and with the coefficients removed here");
        });
    }
    let show_spectrum = spectral && *spectrum;
    if show_spectrum && let Some((all, left)) = n.picked_spectrum() {
        let x = GRID.wavelengths();
        let pts =
            |y: &[f64]| -> PlotPoints<'static> { x.iter().zip(y).map(|(a, b)| [*a, *b]).collect() };
        Plot::new(("nesting_spectrum", lvl))
            .height(110.0)
            .legend(Legend::default())
            .x_axis_label("wavelength (nm)")
            .show(ui, |p| {
                p.line(Line::new("as analysed", pts(&all)).color(Color32::GRAY));
                p.line(Line::new("with the removals", pts(&left)).width(2.0));
            });
    }
    let r = (!show_spectrum).then(|| {
        Plot::new(("nesting_column", lvl))
            .height(110.0)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .x_axis_label("coefficient")
            .show(ui, |p| {
                p.points(
                    Points::new("kept", on)
                        .stems(LOG_FLOOR as f32)
                        .radius(2.0)
                        .filled(true),
                );
                p.points(
                    Points::new("removed", off)
                        .stems(LOG_FLOOR as f32)
                        .radius(2.0)
                        .color(Color32::DARK_GRAY),
                );
                p.points(
                    Points::new("picked", sel)
                        .radius(5.0)
                        .color(Color32::from_rgb(250, 200, 40)),
                );
                p.pointer_coordinate()
            })
    });
    if let Some(r) = r
        && r.response.clicked()
        && let Some(pc) = r.inner
        && let Some(e) = entries
            .iter()
            .min_by(|a, b| {
                (f64::from(a.index) - pc.x)
                    .abs()
                    .total_cmp(&(f64::from(b.index) - pc.x).abs())
            })
            .copied()
    {
        n.pick(lvl, e);
        changed = true;
    }
    let Some(p) = n.picked.get(lvl).copied() else {
        return changed;
    };
    let rank = entries.iter().position(|e| e.at == p.at).unwrap_or(0);
    let total: f64 = entries.iter().map(|e| e.energy).sum();
    let mut text = format!(
        "{}; rank {} of {}, {:.2} % of the column's energy",
        n.describe(lvl, p.index),
        rank + 1,
        entries.len(),
        if total > 0.0 {
            100.0 * p.energy / total
        } else {
            0.0
        }
    );
    if let Some(v) = p.value {
        text.push_str(&format!(", value {v:.4e}"));
    }
    if lvl == 0 && n.has_outer() && !n.on_path(p.index, incoming) {
        text.push_str(
            ". Its support does not contain the incoming direction: removing it leaves the lobe shown unchanged, not the quantity",
        );
    }
    ui.add(egui::Label::new(text).wrap());
    ui.horizontal_wrapped(|ui| {
        let step = |ui: &mut egui::Ui, label: &str, hover: &str, to: Option<IndexEntry>| {
            ui.add_enabled(to.is_some(), egui::Button::new(label))
                .on_hover_text(hover)
                .clicked()
                .then_some(to)
                .flatten()
        };
        let larger = rank.checked_sub(1).map(|r| entries[r]);
        let smaller = entries.get(rank + 1).copied();
        let up = step(
            ui,
            "<",
            "Pick the next larger coefficient of this column",
            larger,
        );
        let down = step(
            ui,
            ">",
            "Pick the next smaller coefficient of this column",
            smaller,
        );
        if let Some(e) = up.or(down) {
            n.pick(lvl, e);
            changed = true;
        }
        let p = n.picked[lvl];
        let removed = n.is_removed(lvl, p);
        let label = if removed {
            format!("restore #{}", p.index)
        } else {
            format!("remove #{}", p.index)
        };
        if ui
            .add_enabled(!above, egui::Button::new(label))
            .on_hover_text("Take this coefficient out (and everything below it), or put it back")
            .clicked()
        {
            n.toggle(lvl, p);
            changed = true;
        }
    });
    if above {
        ui.label("(gone with a removed coefficient to the left)");
    }

    changed
}
