//! The 3D sphere view: per-triangle data on the octahedral subdivision of the sphere or the
//! hemisphere, drawn with wgpu through an `egui_wgpu` paint callback, and a 2D polar plot.
//!
//! # What it shows
//! - **Lobe**: each finest-level spherical triangle drawn as a patch of the sphere of radius
//!   equal to its value (scaled by the largest value shown, so the biggest lobe has radius 1),
//!   with radial walls between neighbouring patches, so the piecewise-constant data is shown
//!   as it is. Each patch is tessellated finely enough to look round. Optionally
//!   ([`SphereOptions::smooth`]) the radius is interpolated between the triangles' corners.
//! - **Colour-mapped sphere**: the unit sphere (or hemisphere), each triangle coloured by its
//!   value through a perceptual colour map (viridis or magma, from matplotlib's tables by
//!   Stéfan van der Walt and Nathaniel Smith, as shipped by the `colorous` crate), with a
//!   labelled colour bar; linear or logarithmic scale.
//! - The **original** and the **compressed** data toggled or side by side (one shared camera
//!   and one shared scale), and the **per-triangle relative error** as colours.
//! - The **subdivision wireframe** at a chosen level (0 = octahedron).
//! - The **incoming direction** as a draggable gizmo (BRDFs, phase functions): drag its
//!   handle; [`SphereResponse::incoming_changed`] carries the new direction.
//! - A **polar plot** of a chosen plane ([`PolarPlane`]): C0–C180 / C90–C270 for
//!   luminaires (0° = nadir at the bottom, as photometric tools draw it), the incidence plane
//!   for BRDFs (0° = the normal at the top, as BRDF Explorer draws it); [`polar_plot`] is also
//!   usable on its own.
//!
//! # Frames and conventions
//! Directions are unit vectors of the quantity's own frame (z up: the surface normal of a
//! BRDF, the luminaire's up axis of an EDF, so nadir is −z). Values are given per
//! finest-level triangle in the order of [`waverad::wavelet::sphere::triangles`].
//!
//! # Use
//! ```ignore
//! let mut view = SphereView::new(cc.wgpu_render_state.as_ref());
//! view.set_data(original, Some(compressed));
//! view.set_error(Some(rel_error));
//! view.set_incoming(Some(wi));
//! // each frame:
//! let r = view.ui(ui);
//! if let Some(wi) = r.incoming_changed { /* recompute the lobe for the new wi */ }
//! if let Some(d) = r.picked { /* show the spectrum at d */ }
//! ```
//! Without a wgpu render state (`None`: the glow backend, or a test without `.wgpu()`), the
//! view shows the controls, the colour bar and the polar plot, and a note in place of the 3D
//! image.

use glam::DVec3;
use waverad::wavelet::octa::Domain;

/// Per-triangle data on the octahedral subdivision.
#[derive(Clone, Debug, PartialEq)]
pub struct SphereData {
    /// The directional domain (sphere or upper hemisphere).
    pub domain: Domain,
    /// The finest subdivision level the values are given at.
    pub level: usize,
    /// One value per finest-level triangle, in the order of
    /// [`waverad::wavelet::sphere::triangles`]`(domain, level)` (length `domain.count(level)`).
    pub values: Vec<f32>,
    /// What the values are (shown on the colour bar and in tooltips), e.g. "radiance at 550 nm".
    pub label: String,
    /// Their unit, e.g. "1/sr" or "" for a ratio (use characters egui's default fonts have:
    /// Latin, Greek, common symbols; no superscripts).
    pub unit: String,
}

/// A curve of a polar plot.
#[derive(Clone, Debug, PartialEq)]
pub struct PolarCurve {
    /// The legend entry.
    pub name: String,
    /// Signed angles in degrees from the plot's zero axis (see [`PolarZero`]); positive
    /// angles are drawn to the right of it.
    pub angles_deg: Vec<f64>,
    /// The value at each angle (same length as `angles_deg`); drawn as the radius, so values
    /// below 0 are drawn at 0.
    pub values: Vec<f64>,
}

/// Where the 0° axis of a polar plot points.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum PolarZero {
    /// 0° at the bottom (nadir), as photometric tools draw luminaires.
    #[default]
    Down,
    /// 0° at the top (the surface normal), as BRDF Explorer draws the incidence plane.
    Up,
}

/// What the widget reports after a frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SphereResponse {
    /// The incoming direction (unit, in the data's domain) when the user dragged the gizmo
    /// this frame.
    pub incoming_changed: Option<DVec3>,
    /// The direction (unit) the user clicked on this frame, if the click hit the surface.
    pub picked: Option<DVec3>,
}

mod camera;
mod colour;
mod gpu;
mod mesh;
mod polar;
#[cfg(test)]
mod tests;

pub use colour::ColourMap;
pub use polar::{PolarPlane, plane_curve, polar_plot, polar_plot_with};

use camera::OrbitCamera;
use colour::ColourScale;

/// How the data is drawn.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub enum Shape {
    /// Radius = value (the lobe), coloured by value or error.
    #[default]
    Lobe,
    /// The unit sphere, coloured by value or error.
    Sphere,
}

/// What the colours show.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub enum Colouring {
    /// The value shown.
    #[default]
    Value,
    /// The per-triangle relative error given by [`SphereView::set_error`].
    RelativeError,
}

/// Which data is shown.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub enum Compare {
    /// The original only.
    Original,
    /// The compressed reconstruction only (the original when there is none).
    Compressed,
    /// Both side by side, one camera (the original alone when there is no compressed data).
    #[default]
    SideBySide,
}

/// Which plane the polar plot cuts.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub enum PlaneChoice {
    /// Sphere: C0–C180 (x–z); hemisphere: the φ = 0°/180° plane.
    #[default]
    First,
    /// Sphere: C90–C270 (y–z); hemisphere: the φ = 90°/270° plane.
    Second,
    /// The plane through +z and the incoming direction (the incidence plane of a BRDF).
    Incoming,
}

/// The view's display options (persist them with serde if you like; all have defaults).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SphereOptions {
    /// Lobe or colour-mapped sphere.
    pub shape: Shape,
    /// Colour by value or by relative error.
    pub colouring: Colouring,
    /// Original, compressed, or both.
    pub compare: Compare,
    /// The colour map.
    pub map: ColourMap,
    /// Logarithmic colour scale (spanning at most 4 decades).
    pub log_scale: bool,
    /// Lobe only: interpolate the radius between the triangles' corners (a smooth lobe, but
    /// a peak confined to one triangle is flattened); off (the default), each triangle is
    /// drawn at its own value with walls between (the exact piecewise-constant data).
    pub smooth: bool,
    /// Draw the subdivision wireframe.
    pub wireframe: bool,
    /// The wireframe's level (clamped to the data's level).
    pub wire_level: usize,
    /// Show the polar plot.
    pub polar: bool,
    /// The polar plot's plane.
    pub plane: PlaneChoice,
}

impl Default for SphereOptions {
    fn default() -> Self {
        SphereOptions {
            shape: Shape::Lobe,
            colouring: Colouring::Value,
            compare: Compare::SideBySide,
            map: ColourMap::Viridis,
            log_scale: false,
            smooth: false,
            wireframe: false,
            wire_level: 1,
            polar: true,
            plane: PlaneChoice::First,
        }
    }
}

/// Cached corner radii: (data generation, slot content, radii).
type CornerCache = (u64, Which, std::rc::Rc<Vec<[f32; 3]>>);

/// Which data a view slot shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Which {
    Original,
    Compressed,
}

/// The sphere view widget: owns its view state (camera, display options) and, with wgpu,
/// its GPU resources. See the module documentation.
pub struct SphereView {
    gpu: Option<gpu::Gpu>,
    /// The captions of the two data sets (`original`, `compressed`; A/B when pinned).
    captions: [String; 2],
    original: Option<SphereData>,
    compressed: Option<SphereData>,
    error: Option<SphereData>,
    incoming: Option<DVec3>,
    options: SphereOptions,
    camera: OrbitCamera,
    /// Bumped whenever the data changes (keys the GPU geometry).
    data_generation: u64,
    dragging_gizmo: bool,
    picked: Option<DVec3>,
    /// Where the 3D views were drawn last frame (points).
    last_rects: Vec<egui::Rect>,
    /// The lobe's unit: the largest positive value shown (radius 1).
    lobe_unit: f64,
    /// A number unique to this view, keeping its widget ids apart from other views'.
    instance: u64,
    /// Corner radii of the smooth lobes, keyed by data generation and slot content.
    corners: std::cell::RefCell<Vec<CornerCache>>,
}

/// Grey of the wireframe.
const WIRE_COLOUR: [f32; 4] = [0.82, 0.82, 0.82, 1.0];

/// Background of the 3D views: a mid grey, so that the dark ends of the colour maps show.
const VIEW_BACKGROUND: egui::Color32 = egui::Color32::from_rgb(52, 54, 60);

/// Why `d` cannot be shown, if it cannot.
fn check(d: &SphereData) -> Result<(), String> {
    if d.level > 8 {
        return Err(format!(
            "{}: level {} is too fine to draw (at most 8)",
            d.label, d.level
        ));
    }
    let want = d.domain.count(d.level);
    if d.values.len() != want {
        return Err(format!(
            "{}: {} values, but a {:?} at level {} has {want} triangles",
            d.label,
            d.values.len(),
            d.domain,
            d.level
        ));
    }
    Ok(())
}

impl SphereView {
    /// A view with no data yet. Pass the eframe creation context's `wgpu_render_state`; with
    /// `None` the 3D image is not drawn (see the module documentation).
    #[must_use]
    pub fn new(render_state: Option<&eframe::egui_wgpu::RenderState>) -> Self {
        SphereView {
            gpu: render_state.map(gpu::Gpu::new),
            captions: ["original".into(), "compressed".into()],
            original: None,
            compressed: None,
            error: None,
            incoming: None,
            options: SphereOptions::default(),
            camera: OrbitCamera::default(),
            data_generation: 0,
            dragging_gizmo: false,
            picked: None,
            last_rects: Vec::new(),
            corners: std::cell::RefCell::new(Vec::new()),
            lobe_unit: 1.0,
            instance: {
                static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
                NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
            },
        }
    }

    /// Sets the captions of the two data sets (the views and the polar plot's legend).
    pub fn set_captions(&mut self, first: &str, second: &str) {
        self.captions = [first.into(), second.into()];
    }

    /// Sets the data shown: the original and, if any, its compressed reconstruction (same
    /// domain; the levels may differ). Cheap when the data did not change, so it may be
    /// called every frame. Data whose length does not match its domain and level is not
    /// drawn; the view says why.
    pub fn set_data(&mut self, original: SphereData, compressed: Option<SphereData>) {
        if self.original.as_ref() != Some(&original) || self.compressed != compressed {
            self.original = Some(original);
            self.compressed = compressed;
            self.lobe_unit = self.compute_lobe_unit();
            self.data_generation += 1;
        }
    }

    /// Sets the per-triangle relative error (as the caller defines it, e.g.
    /// |compressed − original| / max |original|) shown when colouring by error; `None`
    /// disables that choice. Its level may differ from the data's (it is looked up by
    /// direction).
    pub fn set_error(&mut self, per_triangle_relative_error: Option<SphereData>) {
        if self.error != per_triangle_relative_error {
            self.error = per_triangle_relative_error;
            self.data_generation += 1;
        }
    }

    /// Sets the incoming direction shown as a draggable gizmo (a unit vector of the data's
    /// frame; normalised here); `None` hides the gizmo.
    pub fn set_incoming(&mut self, dir: Option<DVec3>) {
        self.incoming = dir.map(|d| d.normalize_or(DVec3::Z));
    }

    /// The display options.
    #[must_use]
    pub fn options(&self) -> &SphereOptions {
        &self.options
    }

    /// The display options, to change (e.g. restored from storage).
    pub fn options_mut(&mut self) -> &mut SphereOptions {
        &mut self.options
    }

    fn data(&self, w: Which) -> Option<&SphereData> {
        match w {
            Which::Original => self.original.as_ref(),
            Which::Compressed => self.compressed.as_ref().or(self.original.as_ref()),
        }
    }

    /// The slots shown under the current options.
    fn slots(&self) -> Vec<Which> {
        let has_c = self.compressed.is_some();
        match self.options.compare {
            Compare::Original => vec![Which::Original],
            Compare::Compressed => vec![Which::Compressed],
            Compare::SideBySide if has_c => vec![Which::Original, Which::Compressed],
            Compare::SideBySide => vec![Which::Original],
        }
    }

    /// The colouring in effect (error only when there is error data).
    fn colouring(&self) -> Colouring {
        if self.error.is_some() {
            self.options.colouring
        } else {
            Colouring::Value
        }
    }

    /// The largest positive value of the original and compressed data (the lobe's unit),
    /// computed when the data is set.
    fn lobe_scale(&self) -> f64 {
        self.lobe_unit
    }

    fn compute_lobe_unit(&self) -> f64 {
        let m = [&self.original, &self.compressed]
            .into_iter()
            .flatten()
            .flat_map(|d| d.values.iter())
            .filter(|v| v.is_finite())
            .fold(0.0f32, |a, &b| a.max(b)) as f64;
        if m > 0.0 { m } else { 1.0 }
    }

    /// The colour scale in effect, with the label and unit of what it shows.
    fn colour_scale(&self) -> (ColourScale, String, String) {
        let log = self.options.log_scale;
        match (self.colouring(), &self.error) {
            (Colouring::RelativeError, Some(e)) => (
                ColourScale::covering(e.values.iter(), log),
                e.label.clone(),
                e.unit.clone(),
            ),
            _ => {
                let both = [&self.original, &self.compressed];
                let vals = both.into_iter().flatten().flat_map(|d| d.values.iter());
                let (label, unit) = self
                    .original
                    .as_ref()
                    .map(|d| (d.label.clone(), d.unit.clone()))
                    .unwrap_or_default();
                (ColourScale::covering(vals, log), label, unit)
            }
        }
    }

    /// The radius of the drawn surface of slot `w` in direction `d` (`None` outside the
    /// domain).
    fn radius_at(&self, w: Which, d: DVec3) -> Option<f64> {
        let data = self.data(w)?;
        let v = mesh::value_at(data, d)?;
        Some(match self.options.shape {
            Shape::Lobe if self.options.smooth => {
                let c = self.corner_radii(w);
                mesh::smooth_radius(data.domain, data.level, &c, d)?
            }
            Shape::Lobe => (v.max(0.0) as f64) / self.lobe_scale(),
            Shape::Sphere => 1.0,
        })
    }

    /// The lobe radii of slot `w`'s triangles.
    fn lobe_radii(&self, w: Which) -> Vec<f32> {
        let unit = self.lobe_scale();
        self.data(w)
            .map(|d| {
                d.values
                    .iter()
                    .map(|&v| (v.max(0.0) as f64 / unit) as f32)
                    .collect()
            })
            .unwrap_or_default()
    }

    /// The corner radii of slot `w`'s smooth lobe (cached per data generation).
    fn corner_radii(&self, w: Which) -> std::rc::Rc<Vec<[f32; 3]>> {
        let mut cache = self.corners.borrow_mut();
        cache.retain(|(g, _, _)| *g == self.data_generation);
        if let Some((_, _, c)) = cache.iter().find(|(_, x, _)| *x == w) {
            return c.clone();
        }
        let c = std::rc::Rc::new(match self.data(w) {
            Some(d) if check(d).is_ok() => {
                mesh::corner_radii(d.domain, d.level, &self.lobe_radii(w))
            }
            _ => Vec::new(),
        });
        cache.push((self.data_generation, w, c.clone()));
        c
    }

    /// The key of slot `w`'s geometry: changes whenever what it draws changes.
    fn geometry_key(&self, w: Which) -> u64 {
        use std::hash::{Hash, Hasher};
        let mut h = std::hash::DefaultHasher::new();
        (
            self.data_generation,
            w,
            self.options.shape,
            self.colouring(),
            self.options.map,
            self.options.log_scale,
            self.options.smooth,
            self.options.wireframe,
            self.options.wire_level,
        )
            .hash(&mut h);
        h.finish()
    }

    /// Builds slot `w`'s surface and wireframe.
    fn geometry(&self, w: Which) -> mesh::Geometry {
        let Some(data) = self.data(w) else {
            return mesh::Geometry::default();
        };
        if check(data).is_err() {
            return mesh::Geometry::default();
        }
        let (scale, _, _) = self.colour_scale();
        let map = self.options.map;
        let tris = waverad::wavelet::sphere::triangles(data.domain, data.level);
        let colour_value = |i: usize| -> f32 {
            match (self.colouring(), &self.error) {
                (Colouring::RelativeError, Some(e)) => {
                    if e.domain == data.domain && e.level == data.level {
                        e.values.get(i).copied().unwrap_or(0.0)
                    } else {
                        mesh::value_at(e, tris[i].centroid()).unwrap_or(0.0)
                    }
                }
                _ => data.values[i],
            }
        };
        let colours: Vec<[f32; 4]> = (0..tris.len())
            .map(|i| {
                let [r, g, b] = map.rgb(scale.t(colour_value(i) as f64));
                [r as f32 / 255.0, g as f32 / 255.0, b as f32 / 255.0, 1.0]
            })
            .collect();
        let lobe = self.options.shape == Shape::Lobe;
        let tris_v = if lobe && self.options.smooth {
            mesh::smooth_surface(data.domain, data.level, &self.corner_radii(w), &colours)
        } else if lobe {
            mesh::surface(data.domain, data.level, &self.lobe_radii(w), &colours, true)
        } else {
            let ones = vec![1.0; data.values.len()];
            mesh::surface(data.domain, data.level, &ones, &colours, false)
        };
        let lines = if self.options.wireframe {
            let wl = self.options.wire_level.min(data.level);
            let steps = ((1usize << (data.level - wl)) * 2).clamp(8, 256);
            mesh::wireframe(data.domain, wl, steps, WIRE_COLOUR, |p, across| {
                let r = if lobe {
                    mesh::lobe_radius_across(p, across, |d| self.radius_at(w, d))
                } else {
                    1.0
                };
                r * 1.004 + 0.003
            })
        } else {
            Vec::new()
        };
        mesh::Geometry {
            tris: tris_v,
            lines,
        }
    }

    /// The polar plot's plane under the current options.
    fn plane(&self) -> PolarPlane {
        let hemi = self
            .original
            .as_ref()
            .is_some_and(|d| d.domain == Domain::Hemisphere);
        let phi_in = self.incoming.map(|d| {
            if d.x == 0.0 && d.y == 0.0 {
                0.0
            } else {
                d.y.atan2(d.x)
            }
        });
        match (self.options.plane, hemi) {
            (PlaneChoice::Incoming, _) if phi_in.is_some() => PolarPlane::Incidence {
                phi_rad: phi_in.unwrap_or(0.0),
            },
            (PlaneChoice::Second, false) => PolarPlane::C90C270,
            (PlaneChoice::Second, true) => PolarPlane::Incidence {
                phi_rad: std::f64::consts::FRAC_PI_2,
            },
            (_, false) => PolarPlane::C0C180,
            (_, true) => PolarPlane::Incidence { phi_rad: 0.0 },
        }
    }

    fn plane_name(&self, c: PlaneChoice) -> &'static str {
        let hemi = self
            .original
            .as_ref()
            .is_some_and(|d| d.domain == Domain::Hemisphere);
        match (c, hemi) {
            (PlaneChoice::First, false) => "C0–C180",
            (PlaneChoice::Second, false) => "C90–C270",
            (PlaneChoice::First, true) => "φ = 0°–180°",
            (PlaneChoice::Second, true) => "φ = 90°–270°",
            (PlaneChoice::Incoming, _) => "incidence plane of ω_i",
        }
    }

    /// Draws the controls and the view into `ui`, and reports what the user did.
    pub fn ui(&mut self, ui: &mut egui::Ui) -> SphereResponse {
        let mut response = SphereResponse::default();
        // The width is taken before the controls, which may overflow it when narrow.
        let width = ui.available_width();
        self.controls(ui);
        let problems: Vec<String> = [&self.original, &self.compressed, &self.error]
            .into_iter()
            .flatten()
            .filter_map(|d| check(d).err())
            .collect();
        for p in &problems {
            ui.colored_label(ui.visuals().error_fg_color, p);
        }
        if self.original.is_none() {
            ui.label("No directional data to show.");
            return response;
        }
        // The views fill what is left of the panel; the polar plot sits beside them in a
        // split whose divider can be dragged (below them when the panel is narrow).
        let side_polar = self.options.polar && width >= 640.0;
        let bar_h = 46.0;
        if side_polar {
            egui::Panel::right(("sphere_polar_split", self.instance))
                .resizable(true)
                .default_size((width * 0.38).min(480.0))
                .size_range(200.0..=(width * 0.7))
                .show(ui, |ui| self.polar(ui));
        } else if self.options.polar {
            egui::Panel::bottom(("sphere_polar_below", self.instance))
                .resizable(true)
                .default_size(ui.available_height() * 0.4)
                .show(ui, |ui| self.polar(ui));
        }
        let view_w = ui.available_width();
        let view_h = (ui.available_height() - bar_h - 8.0).max(180.0);
        ui.vertical(|ui| {
            self.views(ui, egui::vec2(view_w, view_h), &mut response);
            let (scale, label, unit) = self.colour_scale();
            let (bar, _) = ui.allocate_exact_size(egui::vec2(view_w, bar_h), egui::Sense::hover());
            colour::colour_bar(ui, bar, self.options.map, &scale, &label, &unit);
        });
        response
    }

    fn polar(&self, ui: &mut egui::Ui) {
        let plane = self.plane();
        let mut curves = Vec::new();
        if let Some(o) = &self.original
            && check(o).is_ok()
        {
            curves.push(plane_curve(o, plane, &self.captions[0]));
        }
        if let Some(c) = &self.compressed
            && check(c).is_ok()
        {
            curves.push(plane_curve(c, plane, &self.captions[1]));
        }
        let unit = self
            .original
            .as_ref()
            .map(|d| d.unit.clone())
            .unwrap_or_default();
        ui.label(format!(
            "{} [{}]",
            self.plane_name(self.options.plane),
            if unit.is_empty() { "—" } else { &unit }
        ))
        .on_hover_text(
            "The data cut by the chosen plane: radius = value; 0° is the nadir (bottom) \
             for luminaires, the normal (top) for BRDFs. Drag to pan, scroll with Ctrl to \
             zoom, double-click to reset.",
        );
        let id = format!("sphere_polar_{}", self.instance);
        match plane.zero() {
            PolarZero::Down => polar_plot(ui, &id, &curves),
            zero => polar_plot_with(ui, &id, &curves, zero),
        }
    }

    fn controls(&mut self, ui: &mut egui::Ui) {
        let has_c = self.compressed.is_some();
        let has_e = self.error.is_some();
        let max_level = self.original.as_ref().map_or(0, |d| d.level.min(8));
        let o = &mut self.options;
        ui.horizontal_wrapped(|ui| {
            ui.selectable_value(&mut o.shape, Shape::Lobe, "Lobe")
                .on_hover_text("Draw each triangle at radius = its value (largest = 1).");
            ui.selectable_value(&mut o.shape, Shape::Sphere, "Sphere")
                .on_hover_text("Draw the unit sphere coloured by value or error.");
            ui.separator();
            ui.selectable_value(&mut o.colouring, Colouring::Value, "Value")
                .on_hover_text("Colour by the value shown.");
            ui.add_enabled_ui(has_e, |ui| {
                ui.selectable_value(&mut o.colouring, Colouring::RelativeError, "Rel. error")
                    .on_hover_text(
                        "Colour by the per-triangle relative error of the compressed data.",
                    )
                    .on_disabled_hover_text("No error data: compress the quantity first.");
            });
            ui.separator();
            ui.selectable_value(&mut o.compare, Compare::Original, "Original")
                .on_hover_text("Show the original data.");
            ui.add_enabled_ui(has_c, |ui| {
                ui.selectable_value(&mut o.compare, Compare::Compressed, "Compressed")
                    .on_hover_text("Show the compressed reconstruction.")
                    .on_disabled_hover_text("No compressed data yet.");
                ui.selectable_value(&mut o.compare, Compare::SideBySide, "Side by side")
                    .on_hover_text("Original (left) and compressed (right), one camera.")
                    .on_disabled_hover_text("No compressed data yet.");
            });
            ui.separator();
            egui::ComboBox::from_id_salt(("sphere_colour_map", self.instance))
                .selected_text(o.map.name())
                .show_ui(ui, |ui| {
                    for m in [ColourMap::Viridis, ColourMap::Magma] {
                        ui.selectable_value(&mut o.map, m, m.name());
                    }
                })
                .response
                .on_hover_text("Perceptual colour map (matplotlib's viridis or magma).");
            ui.add_enabled(
                o.shape == Shape::Lobe,
                egui::Checkbox::new(&mut o.smooth, "Smooth"),
            )
            .on_hover_text(
                "Interpolate the lobe's radius between triangle corners; off, each \
                     triangle is drawn at its own value (the exact piecewise-constant data).",
            );
            ui.checkbox(&mut o.log_scale, "Log").on_hover_text(
                "Logarithmic colour scale over at most 4 decades below the maximum.",
            );
            ui.separator();
            ui.checkbox(&mut o.wireframe, "Wireframe")
                .on_hover_text("Draw the octahedral subdivision's edges at the chosen level.");
            ui.add_enabled(
                o.wireframe,
                egui::DragValue::new(&mut o.wire_level)
                    .range(0..=max_level)
                    .prefix("level "),
            )
            .on_hover_text("Subdivision level of the wireframe (0 = octahedron).");
            ui.separator();
            ui.checkbox(&mut o.polar, "Polar plot")
                .on_hover_text("Show the data cut by a plane as a 2D polar plot.");
        });
        if self.options.polar {
            let names = [
                PlaneChoice::First,
                PlaneChoice::Second,
                PlaneChoice::Incoming,
            ]
            .map(|c| (c, self.plane_name(c)));
            let has_in = self.incoming.is_some();
            let mut plane = self.options.plane;
            ui.horizontal(|ui| {
                ui.label("Plane:");
                for (c, n) in names {
                    ui.add_enabled_ui(c != PlaneChoice::Incoming || has_in, |ui| {
                        ui.selectable_value(&mut plane, c, n)
                            .on_hover_text(format!("Cut the data by the {n} for the polar plot."))
                            .on_disabled_hover_text("No incoming direction for this quantity.");
                    });
                }
                if ui
                    .button("Reset view")
                    .on_hover_text("Put the 3D camera back where it started.")
                    .clicked()
                {
                    self.camera = OrbitCamera::default();
                }
            });
            self.options.plane = plane;
        } else if ui
            .button("Reset view")
            .on_hover_text("Put the 3D camera back where it started.")
            .clicked()
        {
            self.camera = OrbitCamera::default();
        }
    }

    /// The 3D views side by side in `size`.
    fn views(&mut self, ui: &mut egui::Ui, size: egui::Vec2, response: &mut SphereResponse) {
        let slots = self.slots();
        let n = slots.len() as f32;
        let w = (size.x - 6.0 * (n - 1.0)) / n;
        self.last_rects.clear();
        ui.horizontal(|ui| {
            for (k, which) in slots.into_iter().enumerate() {
                let (rect, resp) =
                    ui.allocate_exact_size(egui::vec2(w, size.y), egui::Sense::click_and_drag());
                self.last_rects.push(rect);
                self.interact(ui, k, which, rect, &resp, response);
                self.paint(ui, k, which, rect);
            }
        });
    }

    fn gizmo_screen(&self, rect: egui::Rect) -> Option<egui::Pos2> {
        self.incoming
            .and_then(|d| self.camera.project(d * mesh::GIZMO_RADIUS, rect))
    }

    fn interact(
        &mut self,
        ui: &egui::Ui,
        _slot: usize,
        which: Which,
        rect: egui::Rect,
        resp: &egui::Response,
        out: &mut SphereResponse,
    ) {
        if resp.drag_started()
            && let (Some(p), Some(h)) = (resp.interact_pointer_pos(), self.gizmo_screen(rect))
        {
            self.dragging_gizmo = p.distance(h) <= 14.0;
        }
        if resp.dragged() {
            if self.dragging_gizmo {
                if let Some(p) = resp.interact_pointer_pos() {
                    let ray = self.camera.ray(p, rect);
                    let t = ray
                        .hit_sphere(mesh::GIZMO_RADIUS)
                        .unwrap_or_else(|| ray.closest_to_origin());
                    let mut d = ray.at(t);
                    if self
                        .original
                        .as_ref()
                        .is_some_and(|o| o.domain == Domain::Hemisphere)
                    {
                        d.z = d.z.max(0.0);
                    }
                    if d.length() > 1e-9 {
                        let d = d.normalize();
                        self.incoming = Some(d);
                        out.incoming_changed = Some(d);
                    }
                }
            } else {
                let delta = resp.drag_delta();
                self.camera.orbit(delta.x, delta.y, rect.height());
            }
        }
        if resp.drag_stopped() {
            self.dragging_gizmo = false;
        }
        if resp.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y + (i.zoom_delta() - 1.0) * 200.0);
            if scroll != 0.0 {
                self.camera.zoom(scroll / 50.0);
            }
        }
        if resp.double_clicked() {
            self.camera = OrbitCamera::default();
        } else if resp.clicked()
            && let Some(p) = resp.interact_pointer_pos()
            && let Some(d) = self.pick(which, p, rect)
        {
            self.picked = Some(d);
            out.picked = Some(d);
        }
        let hover = resp.hover_pos().and_then(|p| self.pick(which, p, rect));
        let value = hover.and_then(|d| {
            let data = self.data(which)?;
            let v = mesh::value_at(data, d)?;
            let e = self.error.as_ref().and_then(|e| mesh::value_at(e, d));
            Some((d, v, e, data.unit.clone()))
        });
        resp.clone().on_hover_ui_at_pointer(|ui| {
            if let Some((d, v, e, unit)) = value {
                let theta = d.z.clamp(-1.0, 1.0).acos().to_degrees();
                let phi = d.y.atan2(d.x).to_degrees().rem_euclid(360.0);
                ui.label(format!("θ = {theta:.1}°, φ = {phi:.1}°: {v:.4} {unit}"));
                if let Some(e) = e {
                    ui.label(format!("relative error {e:.3e}"));
                }
            }
            ui.weak(
                "Drag to orbit, scroll to zoom, double-click to reset, click to pick a \
                 direction; drag the yellow handle to move the incoming direction.",
            );
        });
    }

    /// The direction under screen point `p`, on slot `which`'s surface.
    fn pick(&self, which: Which, p: egui::Pos2, rect: egui::Rect) -> Option<DVec3> {
        let ray = self.camera.ray(p, rect);
        let data = self.data(which)?;
        match self.options.shape {
            Shape::Sphere => {
                let t = ray.hit_sphere(1.0)?;
                let d = ray.at(t).normalize();
                if data.domain.contains(d) {
                    Some(d)
                } else {
                    // The back of the hemisphere seen through its open side.
                    let b = ray.origin.dot(ray.dir);
                    let far = -b + (b * b - ray.origin.length_squared() + 1.0).max(0.0).sqrt();
                    let d = ray.at(far).normalize();
                    data.domain.contains(d).then_some(d)
                }
            }
            Shape::Lobe => mesh::pick_star(&ray, 1.001, |d| self.radius_at(which, d)),
        }
    }

    fn paint(&mut self, ui: &egui::Ui, slot: usize, which: Which, rect: egui::Rect) {
        let painter = ui.painter_at(rect);
        let visuals = ui.visuals();
        painter.rect_filled(rect, 4.0, VIEW_BACKGROUND);
        let ppp = ui.ctx().pixels_per_point();
        let size_px = [
            (rect.width() * ppp).round().max(1.0) as u32,
            (rect.height() * ppp).round().max(1.0) as u32,
        ];
        let key = self.geometry_key(which);
        let mut overlay = mesh::axes();
        if let Some(d) = self.incoming {
            overlay.extend(mesh::gizmo(d));
        }
        let clip_from_world = self.camera.clip_from_world(rect.aspect_ratio());
        let eye = self.camera.eye();
        // The GPU state is taken out for the call so the geometry closure may borrow self.
        if let Some(mut gpu) = self.gpu.take() {
            let surface = || self.geometry(which);
            let frame = gpu::Frame {
                size_px,
                generation: key,
                surface: &surface,
                overlay: &overlay,
                clip_from_world,
                eye,
            };
            let (texture, cb) = gpu.frame(slot, &frame);
            painter.add(eframe::egui_wgpu::Callback::new_paint_callback(rect, cb));
            painter.image(
                texture,
                rect,
                egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                egui::Color32::WHITE,
            );
            self.gpu = Some(gpu);
        } else {
            painter.text(
                rect.center(),
                egui::Align2::CENTER_CENTER,
                "The 3D view needs the wgpu renderer.",
                egui::FontId::proportional(13.0),
                visuals.weak_text_color(),
            );
        }
        // Overlays: caption, gizmo handle, picked direction.
        let caption = match (which, self.compressed.is_some()) {
            (Which::Original, _) | (Which::Compressed, false) => self.captions[0].as_str(),
            (Which::Compressed, true) => self.captions[1].as_str(),
        };
        let text = visuals.text_color();
        painter.text(
            rect.left_top() + egui::vec2(6.0, 4.0),
            egui::Align2::LEFT_TOP,
            caption,
            egui::FontId::proportional(13.0),
            text,
        );
        if let Some(h) = self.gizmo_screen(rect) {
            painter.circle(
                h,
                7.0,
                egui::Color32::from_rgb(255, 204, 26),
                egui::Stroke::new(1.5, egui::Color32::BLACK),
            );
            // The label goes on the side of the handle facing the view's centre.
            let (offset, align) = if h.x > rect.center().x {
                (egui::vec2(-9.0, -9.0), egui::Align2::RIGHT_BOTTOM)
            } else {
                (egui::vec2(9.0, -9.0), egui::Align2::LEFT_BOTTOM)
            };
            painter.text(
                h + offset,
                align,
                "ω_i",
                egui::FontId::proportional(13.0),
                text,
            );
        }
        if let Some(d) = self.picked
            && let Some(r) = self.radius_at(which, d)
            && let Some(p) = self.camera.project(d * r, rect)
        {
            let s = egui::Stroke::new(2.0, egui::Color32::WHITE);
            painter.circle_stroke(p, 5.0, egui::Stroke::new(4.0, egui::Color32::BLACK));
            painter.circle_stroke(p, 5.0, s);
        }
    }
}
