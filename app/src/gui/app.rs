//! The eframe application: the asset list, the compression panel, the views, the menus, and
//! the one place ([`Inspector::apply`]) where commands change the state.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};

use egui::Color32;
use glam::DVec3;

use super::export::{self, What};
use super::jobs::{Priority, Slot};
use super::model::{
    Built, DEFAULT_INPUTS, History, JobEstimate, Kind, Lobe, Outcome, Params, TargetMode, ViewDirs,
    compute_live, load, refine,
};
use super::preview::{self, Frame};
use super::sphere::{ColourMap, Colouring, Compare, Shape, SphereData, SphereOptions, SphereView};
use super::views::compression::CompressionPanel;
use super::views::error::ErrorTab;
use super::views::menu::MenuBar;
use super::views::preview::PreviewTab;
use super::views::quantities::QuantityList;
use super::views::spectrum::SpectrumTab;
use super::views::sphere::SphereTab;
use super::views::status::StatusLine;
use super::views::teaching::TeachingTab;

/// The storage key of the persisted settings.
const STORAGE_KEY: &str = "waverad-inspector";

/// The views of the central area.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Tab {
    /// The 3D sphere view and the polar plot.
    Sphere,
    /// Spectra, coefficients and the error curve.
    Spectrum,
    /// Error heatmaps.
    Error,
    /// The progressive preview.
    Preview,
    /// Teaching mode.
    Teaching,
}

impl Tab {
    pub(crate) const ALL: [(Tab, &'static str, &'static str); 5] = [
        (
            Tab::Sphere,
            "Sphere",
            "The reconstructed lobe on the octahedral sphere and a polar plot of one plane",
        ),
        (
            Tab::Spectrum,
            "Spectrum",
            "Original and reconstructed spectrum at the picked direction, the wavelet coefficients per level and the error curve",
        ),
        (
            Tab::Error,
            "Error",
            "Per-triangle relative error on the sphere and the per-pixel ΔE2000 of the preview",
        ),
        (
            Tab::Preview,
            "Preview",
            "A progressive spectral render with the compressed quantity beside the uncompressed one",
        ),
        (
            Tab::Teaching,
            "Teaching",
            "Step through the levels of a wavelet decomposition and remove coefficients by hand",
        ),
    ];
}

/// Settings kept between runs (eframe storage).
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Persisted {
    /// Recently opened inputs, newest first.
    pub recent: Vec<String>,
    /// The view shown.
    pub tab: Tab,
    /// Teaching mode's basis.
    pub teaching_basis: String,
    /// Colour map of the ΔE heatmap.
    pub heatmap: ColourMap,
    /// Passes of the preview.
    pub preview_passes: u32,
    /// The sphere view's display options.
    pub sphere: SphereOptions,
    /// Whether the central view fills the window (the side panels hidden).
    pub maximised: bool,
    /// The CIE illuminant a spectrum's swatches are seen under.
    pub preview_illuminant: String,
}

impl Default for Persisted {
    fn default() -> Self {
        Persisted {
            recent: Vec::new(),
            tab: Tab::Sphere,
            teaching_basis: "db4".into(),
            heatmap: ColourMap::Magma,
            preview_passes: 64,
            sphere: SphereOptions::default(),
            maximised: false,
            preview_illuminant: "D65".into(),
        }
    }
}

/// A command from a panel, applied once per frame by [`Inspector::apply`].
#[derive(Clone, Debug)]
pub enum Command {
    /// Open a file or specification.
    Open(String),
    /// Maximise the central view (hide the side panels), or restore them.
    ToggleMaximise,
    /// Ask before a large rebuild (the parameters it would use and its estimate).
    AskLarge(Params, JobEstimate),
    /// Cancel every running job (loads, compressions, refinements, the preview).
    CancelJobs,
    /// Pin the selected quantity's current setting as "A" for A/B comparison.
    Pin,
    /// Drop the pinned setting.
    Unpin,
    /// The illuminant of a spectrum's swatches.
    SetPreviewIlluminant(String),
    /// Select a quantity.
    Select(usize),
    /// Close a quantity.
    Close(usize),
    /// New parameters for the selected quantity (`record`: add an undo step).
    SetParams {
        /// The new parameters.
        params: Params,
        /// Whether this is an undo step.
        record: bool,
    },
    /// Undo a parameter change.
    Undo,
    /// Redo it.
    Redo,
    /// New incoming direction.
    SetIncoming(DVec3),
    /// New picked direction.
    Pick(DVec3),
    /// Export to a path.
    Export(What, PathBuf),
    /// Show a file dialog for an export.
    ExportDialog(What),
    /// Show the open dialog.
    OpenDialog,
    /// Switch the view.
    Tab(Tab),
    /// Record these parameters (a slider drag's start) as one undo step.
    RecordUndo(Params),
    /// Dismiss the last status message.
    DismissMessage,
    /// The colour map of the ΔE heatmap.
    SetHeatmap(ColourMap),
    /// The passes the preview accumulates.
    SetPreviewPasses(u32),
    /// The basis of the teaching view.
    SetTeachingBasis(String),
}

/// One loaded (or loading) quantity.
pub struct Item {
    /// The input it came from.
    pub input: String,
    /// The built quantity, once loaded.
    pub built: Option<Arc<Built>>,
    /// Its parameters.
    pub params: Params,
    /// Undo/redo of the parameters.
    pub history: History,
    /// The last outcome.
    pub outcome: Option<Arc<Outcome>>,
    /// Every outcome's (reconstruction µs, e(L2) %, ratio) for the error-against-run-time
    /// curve, in arrival order.
    pub curve: Vec<[f64; 3]>,
    /// The view directions.
    pub view: ViewDirs,
    /// An error (load or compression) to show.
    pub error: Option<String>,
    load: Slot<Built>,
    job: Slot<(Outcome, Option<Outcome>)>,
    /// The pinned setting "A" for A/B comparison (its view data follows the view).
    pub pinned: Option<Arc<Outcome>>,
    /// The exact pass of the last live outcome (background; cancelled by the next change).
    refine: Slot<Outcome>,
    /// Whether the sphere widget needs new data.
    sphere_dirty: bool,
}

impl Item {
    /// The kind, once known.
    #[must_use]
    pub fn kind(&self) -> Option<Kind> {
        self.built.as_ref().map(|b| b.kind)
    }

    /// Whether a job of this item runs.
    #[must_use]
    pub fn busy(&self) -> bool {
        self.load.busy() || self.job.busy() || self.refine.busy()
    }

    /// What the item's job does (`loading`, `compressing` or `refining`: the exact pass in
    /// the background) and for how many seconds.
    #[must_use]
    pub fn job_state(&self) -> (&'static str, f64) {
        let what = if self.load.busy() {
            "loading"
        } else if self.job.busy() {
            "compressing"
        } else {
            "refining"
        };
        let secs = self
            .load
            .progress()
            .or(self.job.progress())
            .or(self.refine.progress())
            .map_or(0.0, |p| p.1);
        (what, secs)
    }
}

/// The application.
pub struct Inspector {
    /// Persisted settings.
    pub settings: Persisted,
    /// The quantities.
    pub items: Vec<Item>,
    /// The selected one.
    pub selected: usize,
    /// Messages for the status line (error = true).
    pub messages: Vec<(String, bool)>,
    /// Hide measured times (for reproducible snapshot images).
    pub snapshot_mode: bool,
    commands: Vec<Command>,
    ctx: egui::Context,
    preview: Slot<()>,
    preview_rx: Option<Receiver<Frame>>,
    /// The last preview frame.
    pub preview_frame: Option<Frame>,
    preview_key: Option<(usize, usize, usize)>,
    /// A large rebuild waiting for the user's answer.
    large_job: Option<(Params, JobEstimate)>,
    dialogs: (Sender<Command>, Receiver<Command>),
    menu_bar: MenuBar,
    quantity_list: QuantityList,
    compression_panel: CompressionPanel,
    status_line: StatusLine,
    spectrum_tab: SpectrumTab,
    sphere_tab: SphereTab,
    error_tab: ErrorTab,
    preview_tab: PreviewTab,
    pub(crate) teaching_tab: TeachingTab,
}

/// Resolves a bundled input relative to the working directory, else to the source tree.
fn resolve(input: &str) -> String {
    if input.contains(':') || Path::new(input).exists() {
        return input.to_string();
    }
    let alt = Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(input);
    if alt.exists() {
        alt.to_string_lossy().into_owned()
    } else {
        input.to_string()
    }
}

impl Inspector {
    /// Builds the app; opens `files`, or the bundled defaults when there are none.
    #[must_use]
    pub fn new(cc: &eframe::CreationContext<'_>, files: &[PathBuf]) -> Inspector {
        let settings: Persisted = cc
            .storage
            .and_then(|s| eframe::get_value(s, STORAGE_KEY))
            .unwrap_or_default();
        let rs = cc.wgpu_render_state.as_ref();
        let mut app = Inspector {
            settings,
            items: Vec::new(),
            selected: 0,
            messages: Vec::new(),
            snapshot_mode: false,
            commands: Vec::new(),
            ctx: cc.egui_ctx.clone(),
            preview: Slot::background("preview", Priority::Preview, Some(cc.egui_ctx.clone())),
            preview_rx: None,
            preview_frame: None,
            preview_key: None,
            large_job: None,
            dialogs: channel(),
            menu_bar: MenuBar,
            quantity_list: QuantityList,
            compression_panel: CompressionPanel::default(),
            status_line: StatusLine,
            spectrum_tab: SpectrumTab,
            sphere_tab: SphereTab {
                view: SphereView::new(rs),
            },
            error_tab: ErrorTab::new(SphereView::new(rs)),
            preview_tab: PreviewTab::default(),
            teaching_tab: TeachingTab::new(SphereView::new(rs)),
        };
        *app.sphere_tab.view.options_mut() = app.settings.sphere.clone();
        let e = app.error_tab.view.options_mut();
        e.shape = Shape::Sphere;
        e.colouring = Colouring::RelativeError;
        e.compare = Compare::Compressed;
        e.map = ColourMap::Magma;
        e.polar = false;
        if files.is_empty() {
            for d in DEFAULT_INPUTS {
                app.commands.push(Command::Open(resolve(d)));
            }
        } else {
            for f in files {
                app.commands
                    .push(Command::Open(f.to_string_lossy().into_owned()));
            }
        }
        app.commands.push(Command::Select(0));
        app.apply_commands();
        app
    }

    /// Whether the enlarged error-against-run-time plot is open (tests).
    #[cfg(test)]
    #[must_use]
    pub fn compression_open_tradeoff(&self) -> bool {
        self.compression_panel.tradeoff_open
    }

    /// Queues a command (as a panel would; tests).
    #[cfg(test)]
    pub fn send(&mut self, c: Command) {
        self.commands.push(c);
    }

    /// Whether any background job runs.
    #[must_use]
    pub fn busy(&self) -> bool {
        self.items.iter().any(Item::busy)
    }

    /// Whether the preview is still rendering.
    #[cfg(test)]
    #[must_use]
    pub fn preview_busy(&self) -> bool {
        self.preview.busy()
    }

    fn item(&self) -> Option<&Item> {
        self.items.get(self.selected)
    }

    fn open(&mut self, input: String) {
        if let Some(i) = self.items.iter().position(|it| it.input == input) {
            self.selected = i;
            return;
        }
        let kind = guess_kind(&input);
        let params = Params::default_for(kind);
        let mut item = Item {
            input: input.clone(),
            built: None,
            params: params.clone(),
            history: History::default(),
            outcome: None,
            curve: Vec::new(),
            view: ViewDirs::default(),
            error: None,
            load: Slot::new("load", Some(self.ctx.clone())),
            job: Slot::new("compress", Some(self.ctx.clone())),
            refine: Slot::background("refine", Priority::Refine, Some(self.ctx.clone())),
            pinned: None,
            sphere_dirty: true,
        };
        start_load(&mut item);
        self.items.push(item);
        self.selected = self.items.len() - 1;
        self.settings.recent.retain(|r| r != &input);
        self.settings.recent.insert(0, input);
        self.settings.recent.truncate(10);
    }

    fn apply_commands(&mut self) {
        let cmds = std::mem::take(&mut self.commands);
        for c in cmds {
            self.apply(c);
        }
    }

    /// Applies one command.
    pub fn apply(&mut self, c: Command) {
        match c {
            Command::Open(input) => {
                self.open(input);
                self.preview_key = None;
            }
            Command::Select(i) => {
                if i < self.items.len() {
                    self.selected = i;
                    if let Some(it) = self.items.get_mut(i) {
                        it.sphere_dirty = true;
                    }
                    self.preview_key = None;
                }
            }
            Command::Close(i) => {
                if i < self.items.len() {
                    self.items.remove(i);
                    self.selected = self.selected.min(self.items.len().saturating_sub(1));
                    self.preview_key = None;
                    if let Some(it) = self.items.get_mut(self.selected) {
                        it.sphere_dirty = true;
                    }
                }
            }
            Command::SetParams { params, record } => {
                let Some(it) = self.items.get_mut(self.selected) else {
                    return;
                };
                if params == it.params {
                    return;
                }
                if record {
                    it.history.record(it.params.clone());
                }
                let rebuild = it.params.needs_rebuild(&params);
                it.params = params;
                if rebuild {
                    start_load(it);
                } else {
                    start_compute(it);
                }
            }
            Command::Undo | Command::Redo => {
                let Some(it) = self.items.get_mut(self.selected) else {
                    return;
                };
                let cur = it.params.clone();
                let p = if matches!(c, Command::Undo) {
                    it.history.undo(cur)
                } else {
                    it.history.redo(cur)
                };
                if let Some(p) = p {
                    let rebuild = it.params.needs_rebuild(&p);
                    it.params = p;
                    if rebuild {
                        start_load(it);
                    } else {
                        start_compute(it);
                    }
                }
            }
            Command::SetIncoming(d) => {
                if let Some(it) = self.items.get_mut(self.selected) {
                    let d = DVec3::new(d.x, d.y, d.z.max(1e-3)).normalize();
                    it.view.incoming = d;
                    it.view.picked = None;
                    start_compute(it);
                }
            }
            Command::Pick(d) => {
                if let Some(it) = self.items.get_mut(self.selected) {
                    it.view.picked = Some(d);
                    start_compute(it);
                }
            }
            Command::Export(what, path) => {
                let r = match self.item() {
                    Some(Item {
                        built: Some(b),
                        outcome: Some(o),
                        ..
                    }) => export::export(what, &path, b, o, self.preview_frame.as_ref()),
                    _ => Err(anyhow::anyhow!("nothing to export yet")),
                };
                match r {
                    Ok(()) => self
                        .messages
                        .push((format!("written {}", path.display()), false)),
                    Err(e) => self.messages.push((format!("{e:#}"), true)),
                }
            }
            Command::ExportDialog(what) => {
                let (name, exts) = what.filter();
                let stem = self
                    .item()
                    .and_then(|i| i.built.as_ref())
                    .map(|b| sanitize(&b.name))
                    .unwrap_or_else(|| "waverad".into());
                let tx = self.dialogs.0.clone();
                let ctx = self.ctx.clone();
                let exts: Vec<String> = exts.iter().map(|e| (*e).to_string()).collect();
                spawn_dialog(move || {
                    let f = rfd::FileDialog::new()
                        .add_filter(name, &exts)
                        .set_file_name(format!("{stem}.{}", exts[0]))
                        .save_file();
                    if let Some(p) = f {
                        let _ = tx.send(Command::Export(what, p));
                        ctx.request_repaint();
                    }
                });
            }
            Command::OpenDialog => {
                let tx = self.dialogs.0.clone();
                let ctx = self.ctx.clone();
                spawn_dialog(move || {
                    let files = rfd::FileDialog::new()
                        .add_filter(
                            "waverad inputs",
                            &["ies", "wvr", "csv", "spd", "bsdf", "binary"],
                        )
                        .pick_files();
                    for p in files.unwrap_or_default() {
                        let _ = tx.send(Command::Open(p.to_string_lossy().into_owned()));
                    }
                    ctx.request_repaint();
                });
            }
            Command::Tab(t) => self.settings.tab = t,
            Command::ToggleMaximise => self.settings.maximised = !self.settings.maximised,
            Command::AskLarge(p, e) => self.large_job = Some((p, e)),
            Command::CancelJobs => {
                for it in &mut self.items {
                    let loading = it.load.busy() && it.built.is_none();
                    it.load.cancel();
                    it.job.cancel();
                    it.refine.cancel();
                    if loading {
                        it.error = Some("cancelled before it loaded".into());
                    }
                }
                self.preview.cancel();
                self.messages
                    .push(("cancelled the running jobs".into(), false));
            }
            Command::Pin | Command::Unpin => {
                if let Some(it) = self.items.get_mut(self.selected) {
                    it.pinned = match c {
                        Command::Pin => it.outcome.clone(),
                        _ => None,
                    };
                    it.sphere_dirty = true;
                    self.preview_key = None;
                }
            }
            Command::SetPreviewIlluminant(n) => {
                self.settings.preview_illuminant = n;
                self.preview_key = None;
            }
            Command::RecordUndo(origin) => {
                if let Some(it) = self.items.get_mut(self.selected) {
                    it.history.record(origin);
                }
            }
            Command::DismissMessage => {
                self.messages.pop();
            }
            Command::SetHeatmap(c) => self.settings.heatmap = c,
            Command::SetPreviewPasses(n) => {
                self.settings.preview_passes = n;
                self.preview_key = None;
            }
            Command::SetTeachingBasis(b) => self.settings.teaching_basis = b,
        }
    }

    /// Collects finished jobs.
    fn poll_jobs(&mut self) {
        for (idx, it) in self.items.iter_mut().enumerate() {
            if let Some(r) = it.load.poll() {
                match r {
                    Ok(b) => {
                        it.built = Some(Arc::new(b));
                        it.outcome = None;
                        it.error = None;
                        start_compute(it);
                    }
                    Err(e) => {
                        it.error = Some(format!("{e:#}"));
                        self.messages.push((format!("{}: {e:#}", it.input), true));
                    }
                }
            }
            // A refined outcome replaces the live one it finishes (a newer change cancels
            // the refinement, so one that lands belongs to the shown parameters and view).
            if let Some(Ok(o)) = it.refine.poll()
                && it
                    .outcome
                    .as_ref()
                    .is_some_and(|cur| cur.params_in == o.params_in && !cur.refined)
            {
                let st = &o.stats;
                if st.reconstruction_us.is_finite() && st.e_l2_percent.is_finite() {
                    it.curve
                        .push([st.reconstruction_us, st.e_l2_percent, st.ratio]);
                }
                let o = Arc::new(o);
                // A setting pinned before its exact pass landed gets the exact figures too.
                if it
                    .pinned
                    .as_ref()
                    .is_some_and(|a| !a.refined && a.params_in == o.params_in)
                {
                    it.pinned = Some(o.clone());
                }
                it.outcome = Some(o);
                it.sphere_dirty = true;
                if idx == self.selected {
                    self.preview_key = None;
                }
            }
            if let Some(r) = it.job.poll() {
                match r {
                    Ok((o, pinned)) => {
                        if let Some(p) = pinned {
                            it.pinned = Some(Arc::new(p));
                        }
                        // Show the thresholds the target search found; no undo step.
                        if it.params.target != TargetMode::Thresholds && o.params_in == it.params {
                            it.params.eps = o.params.eps.clone();
                        }
                        let st = &o.stats;
                        if st.reconstruction_us.is_finite() && st.e_l2_percent.is_finite() {
                            it.curve
                                .push([st.reconstruction_us, st.e_l2_percent, st.ratio]);
                        }
                        let o = Arc::new(o);
                        if !o.refined
                            && let Some(b) = it.built.clone()
                        {
                            let (live, view) = (o.clone(), it.view);
                            it.refine.request(move |ctx| {
                                let r = refine(&b, &live, view)?;
                                if ctx.cancelled() { None } else { Some(Ok(r)) }
                            });
                        }
                        it.outcome = Some(o);
                        it.error = None;
                        it.sphere_dirty = true;
                        if idx == self.selected {
                            self.preview_key = None;
                        }
                    }
                    Err(e) => {
                        it.error = Some(format!("{e:#}"));
                        self.messages.push((format!("{e:#}"), true));
                    }
                }
            }
        }
        // The preview's frames.
        if let Some(rx) = &self.preview_rx
            && let Some(f) = rx.try_iter().last()
        {
            self.preview_frame = Some(f);
        }
        if let Some(Err(e)) = self.preview.poll() {
            self.messages.push((format!("preview: {e:#}"), true));
        }
        while let Ok(c) = self.dialogs.1.try_recv() {
            self.commands.push(c);
        }
        if self.messages.len() > 50 {
            self.messages.drain(..self.messages.len() - 50);
        }
    }

    /// Restarts the preview when the selected outcome changed and the preview is shown.
    fn maybe_start_preview(&mut self) {
        if self.settings.tab != Tab::Preview && self.settings.tab != Tab::Error {
            return;
        }
        let Some(it) = self.items.get(self.selected) else {
            return;
        };
        let (Some(b), Some(o)) = (&it.built, &it.outcome) else {
            return;
        };
        let key = (
            self.selected,
            Arc::as_ptr(o) as usize,
            it.pinned.as_ref().map_or(0, |a| Arc::as_ptr(a) as usize),
        );
        if self.preview_key == Some(key) {
            return;
        }
        self.preview_key = Some(key);
        self.preview_frame = None;
        if !preview::has_preview(b.kind) {
            self.preview.cancel();
            return;
        }
        let (tx, rx) = channel();
        self.preview_rx = Some(rx);
        let (b, p) = (b.clone(), o.packed.clone());
        let against = it.pinned.as_ref().map(|a| a.packed.clone());
        let passes = self.settings.preview_passes.max(1);
        let illuminant = self.settings.preview_illuminant.clone();
        self.preview
            .request(move |ctx| preview::render(b, p, against, passes, &illuminant, ctx, &tx));
    }

    /// The question before a large rebuild: its estimated size and time, build or keep.
    fn large_job_dialog(&mut self, ctx: &egui::Context) {
        let Some((p, e)) = self.large_job.clone() else {
            return;
        };
        let current = self.item().map_or(0, |i| i.params.level);
        egui::Window::new("A large rebuild")
            .collapsible(false)
            .resizable(false)
            .anchor(egui::Align2::CENTER_CENTER, [0.0, 0.0])
            .show(ctx, |ui| {
                ui.label(format!(
                    "Level {} holds {:.2} G values: about {:.1} GB of memory for the table, and about {:.0} s to tabulate (scaled from this quantity's build at level {current}); the first threshold index takes longer.",
                    p.level,
                    e.values as f64 / 1e9,
                    e.bytes as f64 / 1e9,
                    e.secs
                ));
                ui.label("It can be cancelled from the status bar while it runs.");
                ui.horizontal(|ui| {
                    if ui.button(format!("Build level {}", p.level)).clicked() {
                        self.large_job = None;
                        self.commands.push(Command::SetParams {
                            params: p.clone(),
                            record: true,
                        });
                    }
                    if ui.button(format!("Keep level {current}")).clicked() {
                        self.large_job = None;
                    }
                });
            });
    }

    fn update_sphere(&mut self) {
        let Some(it) = self.items.get_mut(self.selected) else {
            return;
        };
        if !it.sphere_dirty {
            return;
        }
        it.sphere_dirty = false;
        let Some(o) = &it.outcome else {
            return;
        };
        let (label, unit) = o.lobe_label.clone();
        let data = |l: &Lobe| SphereData {
            domain: l.domain,
            level: l.level,
            values: l.values.clone(),
            label: label.clone(),
            unit: unit.clone(),
        };
        let err = o.error.as_ref().map(|l| SphereData {
            domain: l.domain,
            level: l.level,
            values: l.values.clone(),
            label: "relative error per triangle".into(),
            unit: String::new(),
        });
        // A/B: the pinned setting's lobe beside the current one, and their relative
        // difference per triangle in place of the error.
        let pinned = it.pinned.as_ref().and_then(|p| p.lobe_compressed.as_ref());
        match (pinned, &o.lobe_compressed) {
            (Some(a), Some(b)) if a.values.len() == b.values.len() => {
                self.sphere_tab
                    .view
                    .set_captions("A (pinned)", "B (current)");
                self.sphere_tab.view.set_data(data(a), Some(data(b)));
                let max = a.values.iter().fold(0.0f32, |m, v| m.max(v.abs()));
                self.sphere_tab.view.set_error(Some(SphereData {
                    domain: b.domain,
                    level: b.level,
                    values: a
                        .values
                        .iter()
                        .zip(&b.values)
                        .map(|(x, y)| if max > 0.0 { (y - x).abs() / max } else { 0.0 })
                        .collect(),
                    label: "|B − A| per triangle, relative to max |A|".into(),
                    unit: String::new(),
                }));
            }
            _ => {
                self.sphere_tab.view.set_captions("original", "compressed");
                match (&o.lobe_original, &o.lobe_compressed) {
                    (Some(a), b) => self.sphere_tab.view.set_data(data(a), b.as_ref().map(data)),
                    (None, Some(b)) => self.sphere_tab.view.set_data(data(b), None),
                    _ => {}
                }
                self.sphere_tab.view.set_error(err.clone());
            }
        }
        match (&o.lobe_original, &o.lobe_compressed) {
            (Some(a), b) => self.error_tab.view.set_data(data(a), b.as_ref().map(data)),
            (None, Some(b)) => self.error_tab.view.set_data(data(b), None),
            _ => {}
        }
        self.error_tab.view.set_error(err);
        let inc = it
            .kind()
            .filter(|k| k.has_incoming())
            .map(|_| it.view.incoming);
        self.sphere_tab.view.set_incoming(inc);
    }

    // ---- panels -------------------------------------------------------------------------

    fn central(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            for (t, name, tip) in Tab::ALL {
                if ui
                    .selectable_label(self.settings.tab == t, name)
                    .on_hover_text(tip)
                    .clicked()
                {
                    self.commands.push(Command::Tab(t));
                }
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                let (label, tip) = if self.settings.maximised {
                    (
                        "Restore panels",
                        "Show the quantity list and the compression panel again (F11)",
                    )
                } else {
                    (
                        "Maximise",
                        "Let this view fill the window, hiding the side panels (F11)",
                    )
                };
                if ui
                    .selectable_label(self.settings.maximised, label)
                    .on_hover_text(tip)
                    .clicked()
                {
                    self.commands.push(Command::ToggleMaximise);
                }
            });
        });
        ui.separator();
        let outcome = self.item().and_then(|i| i.outcome.clone());
        let Some(o) = outcome else {
            ui.centered_and_justified(|ui| {
                match self.item().and_then(|i| i.error.clone()) {
                    Some(e) => ui.colored_label(Color32::LIGHT_RED, e),
                    None => ui.spinner(),
                };
            });
            return;
        };
        let item = self.items.get(self.selected);
        let item_kind = item.and_then(Item::kind);
        let kind = item_kind.unwrap_or(Kind::Spectrum);
        let c = match self.settings.tab {
            Tab::Sphere => {
                let incoming = item.map_or(DVec3::Z, |i| i.view.incoming);
                self.sphere_tab.ui(ui, &o, kind, incoming)
            }
            Tab::Spectrum => self.spectrum_tab.ui(ui, &o),
            Tab::Error => {
                self.error_tab
                    .ui(ui, &o, self.preview_frame.as_ref(), self.settings.heatmap)
            }
            Tab::Preview => self.preview_tab.ui(
                ui,
                item_kind,
                self.preview_frame.as_ref(),
                self.preview.busy(),
                self.preview.progress().map(|p| p.0),
                self.settings.preview_passes,
                &self.settings.preview_illuminant,
                self.snapshot_mode,
            ),
            Tab::Teaching => self.teaching_tab.ui(
                ui,
                &o,
                item.and_then(|i| i.built.as_ref()),
                item.map_or(DVec3::Z, |i| i.view.incoming),
                &self.settings.teaching_basis,
            ),
        };
        self.commands.extend(c);
    }
}

/// The kind an input will load as (`Input::parse`, the core's one parser); an input that
/// does not parse gets a spectrum's defaults, and loading it reports why.
pub(crate) fn guess_kind(input: &str) -> Kind {
    waverad::quantity::input::Input::parse(input).map_or(Kind::Spectrum, |i| Kind::of(&i))
}

fn start_load(it: &mut Item) {
    let (input, params) = (it.input.clone(), it.params.clone());
    it.job.cancel();
    it.load.request(move |ctx| {
        let r = load(&input, &params);
        if ctx.cancelled() { None } else { Some(r) }
    });
}

fn start_compute(it: &mut Item) {
    let Some(b) = it.built.clone() else {
        return;
    };
    let (p, v, prev) = (it.params.clone(), it.view, it.outcome.clone());
    let pinned = it.pinned.clone();
    it.refine.cancel();
    it.job.request(move |ctx| {
        if ctx.cancelled() {
            return None;
        }
        let r = compute_live(&b, &p, v, prev.as_deref()).map(|o| {
            // The pinned setting's view data at the same view (its compression is reused).
            let a = pinned.and_then(|a| compute_live(&b, &a.params_in, v, Some(&a)).ok());
            (o, a)
        });
        if ctx.cancelled() { None } else { Some(r) }
    });
}

fn spawn_dialog(f: impl FnOnce() + Send + 'static) {
    let _ = std::thread::Builder::new()
        .name("waverad-dialog".into())
        .spawn(f);
}

fn sanitize(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

impl eframe::App for Inspector {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        // Dropped files.
        let dropped: Vec<String> = ui.ctx().input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_string_lossy().into_owned())
                .filter(|p| !p.is_empty())
                .collect()
        });
        for d in dropped {
            self.commands.push(Command::Open(d));
        }
        // Shortcuts.
        let (undo, redo) = ui.ctx().input_mut(|i| {
            let redo = i.consume_key(
                egui::Modifiers::COMMAND | egui::Modifiers::SHIFT,
                egui::Key::Z,
            );
            let undo = i.consume_key(egui::Modifiers::COMMAND, egui::Key::Z);
            (undo, redo)
        });
        if redo {
            self.commands.push(Command::Redo);
        } else if undo {
            self.commands.push(Command::Undo);
        }
        if ui
            .ctx()
            .input_mut(|i| i.consume_key(egui::Modifiers::NONE, egui::Key::F11))
        {
            self.commands.push(Command::ToggleMaximise);
        }
        // Ctrl+1..5 switch the view, Ctrl+Up / Ctrl+Down select the previous / next quantity.
        let keys = [
            egui::Key::Num1,
            egui::Key::Num2,
            egui::Key::Num3,
            egui::Key::Num4,
            egui::Key::Num5,
        ];
        let (tab, step) = ui.ctx().input_mut(|i| {
            let tab = keys
                .iter()
                .position(|k| i.consume_key(egui::Modifiers::COMMAND, *k));
            let step = if i.consume_key(egui::Modifiers::COMMAND, egui::Key::ArrowDown) {
                1
            } else if i.consume_key(egui::Modifiers::COMMAND, egui::Key::ArrowUp) {
                -1
            } else {
                0
            };
            (tab, step)
        });
        if let Some(t) = tab {
            self.commands.push(Command::Tab(Tab::ALL[t].0));
        }
        if step != 0 && !self.items.is_empty() {
            let n = self.items.len() as i64;
            let next = (self.selected as i64 + step).rem_euclid(n) as usize;
            self.commands.push(Command::Select(next));
        }
        self.poll_jobs();
        self.apply_commands();
        self.update_sphere();
        self.maybe_start_preview();

        let selected = self.items.get(self.selected);
        egui::Panel::top("menu").show(ui, |ui| {
            let c = self.menu_bar.ui(
                ui,
                &self.settings.recent,
                selected.map(|i| &i.history),
                self.settings.tab,
            );
            self.commands.extend(c);
        });
        egui::Panel::bottom("status").show(ui, |ui| {
            let c = self.status_line.ui(ui, &self.items, &self.messages);
            self.commands.extend(c);
        });
        if !self.settings.maximised {
            egui::Panel::left("assets")
                .resizable(true)
                .default_size(230.0)
                .show(ui, |ui| {
                    let c =
                        self.quantity_list
                            .ui(ui, &self.items, self.selected, self.snapshot_mode);
                    self.commands.extend(c);
                });
            egui::Panel::right("compression")
                .resizable(true)
                .default_size(330.0)
                .show(ui, |ui| {
                    egui::ScrollArea::vertical().show(ui, |ui| {
                        let c = self.compression_panel.ui(ui, selected, self.snapshot_mode);
                        self.commands.extend(c);
                    });
                });
        }
        egui::CentralPanel::default().show(ui, |ui| self.central(ui));
        self.large_job_dialog(ui.ctx());
        self.apply_commands();
        if self.busy() || self.preview.busy() {
            ui.ctx()
                .request_repaint_after(std::time::Duration::from_millis(50));
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        self.settings.sphere = self.sphere_tab.view.options().clone();
        eframe::set_value(storage, STORAGE_KEY, &self.settings);
    }
}
