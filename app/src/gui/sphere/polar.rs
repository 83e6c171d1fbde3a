//! The 2D polar plot of a plane through the data, drawn with egui_plot.

use glam::DVec3;

use super::{PolarCurve, PolarZero, SphereData};

/// A plane through the origin in which to cut the data for a polar plot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PolarPlane {
    /// The photometric C0–C180 plane (the x–z plane); angles from nadir (−z), positive
    /// towards C0 (+x). Drawn with [`PolarZero::Down`].
    C0C180,
    /// The photometric C90–C270 plane (the y–z plane); angles from nadir, positive towards
    /// C90 (+y). Drawn with [`PolarZero::Down`].
    C90C270,
    /// The plane through the normal (+z) and azimuth `phi_rad`; angles from the normal,
    /// positive towards that azimuth. For a BRDF's incidence plane pass the incoming
    /// direction's azimuth. Drawn with [`PolarZero::Up`].
    Incidence {
        /// Azimuth of the plane's positive side, radians from +x towards +y.
        phi_rad: f64,
    },
}

impl PolarPlane {
    /// The unit direction at signed angle `angle_deg` in this plane.
    #[must_use]
    pub fn direction(self, angle_deg: f64) -> DVec3 {
        let a = angle_deg.to_radians();
        match self {
            PolarPlane::C0C180 => DVec3::new(a.sin(), 0.0, -a.cos()),
            PolarPlane::C90C270 => DVec3::new(0.0, a.sin(), -a.cos()),
            PolarPlane::Incidence { phi_rad } => {
                DVec3::new(a.sin() * phi_rad.cos(), a.sin() * phi_rad.sin(), a.cos())
            }
        }
    }

    /// Where the plot of this plane puts 0°.
    #[must_use]
    pub fn zero(self) -> PolarZero {
        match self {
            PolarPlane::Incidence { .. } => PolarZero::Up,
            _ => PolarZero::Down,
        }
    }
}

/// The curve of `data` in `plane` at 1° steps (−180..=180°, only the directions inside the
/// data's domain), named `name`.
#[must_use]
pub fn plane_curve(data: &SphereData, plane: PolarPlane, name: &str) -> PolarCurve {
    let mut angles_deg = Vec::new();
    let mut values = Vec::new();
    for a in -180..=180 {
        let d = plane.direction(a as f64);
        if let Some(id) = waverad::wavelet::octa::locate(data.domain, d, data.level)
            && let Some(&v) = data.values.get(id.index as usize)
        {
            angles_deg.push(a as f64);
            values.push(v as f64);
        }
    }
    PolarCurve {
        name: name.to_owned(),
        angles_deg,
        values,
    }
}

/// Draws a polar plot with 0° at the bottom (photometric convention); see
/// [`polar_plot_with`].
pub fn polar_plot(ui: &mut egui::Ui, id: &str, curves: &[PolarCurve]) {
    polar_plot_with(ui, id, curves, PolarZero::Down);
}

/// Draws a polar plot of `curves` (radius linear in the value, labelled rings at round
/// values, spokes every 30° labelled 0–180° on both sides) with its 0° axis pointing `zero`;
/// `id` keeps its zoom state apart from other plots. The plot is square, as wide as the
/// space available (at most 420 points), and shows each curve's value under the pointer.
pub fn polar_plot_with(ui: &mut egui::Ui, id: &str, curves: &[PolarCurve], zero: PolarZero) {
    use egui_plot::{Legend, Line, Plot, PlotPoint, PlotPoints, Text};
    let max = curves
        .iter()
        .flat_map(|c| c.values.iter().copied())
        .filter(|v| v.is_finite())
        .fold(0.0f64, f64::max);
    let step = ring_step(if max > 0.0 { max } else { 1.0 });
    let top = ((if max > 0.0 { max } else { 1.0 }) / step).ceil() * step;
    let sign = match zero {
        PolarZero::Down => -1.0,
        PolarZero::Up => 1.0,
    };
    // Screen position of (angle from the zero axis, radius).
    let xy = move |a_deg: f64, r: f64| {
        let a = a_deg.to_radians();
        [r * a.sin(), sign * r * a.cos()]
    };
    let grid = ui.visuals().weak_text_color().gamma_multiply(0.5);
    let label = ui.visuals().weak_text_color();
    let palette = [
        egui::Color32::from_rgb(31, 119, 180),
        egui::Color32::from_rgb(255, 127, 14),
        egui::Color32::from_rgb(44, 160, 44),
        egui::Color32::from_rgb(214, 39, 40),
    ];
    let side = ui.available_width().min(ui.available_height()).max(160.0);
    Plot::new(id)
        .width(side)
        .height(side)
        .data_aspect(1.0)
        .show_axes(false)
        .show_grid(false)
        .allow_scroll(false)
        .include_x(-1.15 * top)
        .include_x(1.15 * top)
        .include_y(-1.15 * top)
        .include_y(1.15 * top)
        .legend(Legend::default())
        .label_formatter(move |hover| {
            let p = match hover {
                egui_plot::HoverPosition::NearDataPoint { position, .. }
                | egui_plot::HoverPosition::Elsewhere { position } => *position,
            };
            let r = p.x.hypot(p.y);
            let a = p.x.atan2(sign * p.y).to_degrees();
            Some(format!("{a:.0}°, {}", tick(r)))
        })
        .show(ui, |plot| {
            let mut ring = step;
            while ring <= top + 1e-9 * step {
                let pts: PlotPoints = (0..=180).map(|k| xy(k as f64 * 2.0, ring)).collect();
                plot.line(Line::new("", pts).color(grid).width(1.0));
                plot.text(
                    // On the 180° side, away from most lobes (nadir or normal).
                    Text::new("", PlotPoint::new(0.02 * top, -sign * ring), tick(ring))
                        .color(label)
                        .anchor(egui::Align2::LEFT_BOTTOM),
                );
                ring += step;
            }
            for k in 0..12 {
                let a = k as f64 * 30.0;
                let pts: PlotPoints = vec![[0.0, 0.0], xy(a, top)].into();
                plot.line(Line::new("", pts).color(grid).width(1.0));
                let shown = if a <= 180.0 { a } else { 360.0 - a };
                let [x, y] = xy(a, 1.08 * top);
                plot.text(Text::new("", PlotPoint::new(x, y), format!("{shown:.0}°")).color(label));
            }
            for (i, c) in curves.iter().enumerate() {
                let pts: PlotPoints = c
                    .angles_deg
                    .iter()
                    .zip(&c.values)
                    .map(|(&a, &v)| xy(a, if v.is_finite() { v.max(0.0) } else { 0.0 }))
                    .collect();
                plot.line(
                    Line::new(c.name.clone(), pts)
                        .color(palette[i % palette.len()])
                        .width(2.0),
                );
            }
        });
}

/// The ring spacing: a round number giving 3–5 rings up to `max`.
fn ring_step(max: f64) -> f64 {
    super::colour::nice_step(max / 4.0)
}

fn tick(v: f64) -> String {
    super::colour::tick_label(v)
}
