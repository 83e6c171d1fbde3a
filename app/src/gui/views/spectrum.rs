//! The spectrum view: a picked direction's spectrum, original against reconstructed, its
//! wavelet coefficient magnitudes per level (kept filled), and the error curve.

use egui::Color32;
use egui_plot::{Legend, Line, Plot, PlotPoints, Points};

use super::{LOG_FLOOR, log_mag};
use crate::gui::app::Command;
use crate::gui::model::{Curve, Outcome, Packed};
use crate::gui::sphere::ColourMap;

/// The spectrum view (no state of its own).
#[derive(Default)]
pub struct SpectrumTab;

impl SpectrumTab {
    /// Draws the spectrum of outcome `o` at the picked direction, its wavelet coefficients and
    /// its error curve (a monochrome quantity: its polar-plane curves).
    pub fn ui(&mut self, ui: &mut egui::Ui, o: &Outcome) -> Vec<Command> {
        let h = (ui.available_height() / 3.0 - 24.0).max(110.0);
        let at = o.picked.map_or(String::new(), |d| {
            format!(
                " at θ {:.0}°, φ {:.0}°",
                d.z.clamp(-1.0, 1.0).acos().to_degrees(),
                d.y.atan2(d.x).to_degrees()
            )
        });
        let pts = |c: &Curve| -> PlotPoints<'static> {
            c.x.iter().zip(&c.y).map(|(a, b)| [*a, *b]).collect()
        };
        if matches!(o.packed, Packed::PhaseMu(_)) {
            ui.label("A μ-only phase function: log10 p(θ) at three wavelengths of its grid (θ the scattering angle, 0° forward)");
            Plot::new("mu-curves")
                .height(1.5 * h)
                .legend(Legend::default())
                .x_axis_label("scattering angle θ (degrees)")
                .y_axis_label(o.lobe_label.1.clone())
                .show(ui, |p| {
                    for c in &o.polar {
                        p.line(Line::new(c.name.clone(), pts(c)));
                    }
                });
            ui.label("Its spectra at fixed scattering angles, each over its mean across the grid");
            Plot::new("mu-spectra")
                .height(1.5 * h)
                .legend(Legend::default())
                .x_axis_label("wavelength (nm)")
                .y_axis_label("p(λ) / mean")
                .include_y(0.0)
                .include_y(1.25)
                .show(ui, |p| {
                    for c in &o.spectra {
                        p.line(Line::new(c.name.clone(), pts(c)));
                    }
                });
            return Vec::new();
        }
        if o.spectrum_compressed.is_none() {
            ui.label(
                "A monochrome quantity: its curve in the plot plane (original and compressed).",
            );
            Plot::new("mono-curve")
                .height(2.0 * h)
                .legend(Legend::default())
                .x_axis_label("angle (degrees)")
                .show(ui, |p| {
                    for c in &o.polar {
                        p.line(Line::new(c.name.clone(), pts(c)));
                    }
                });
            return Vec::new();
        }
        ui.label(format!(
            "Spectrum{at} (click a direction on the sphere to pick another)"
        ));
        Plot::new("spectrum")
            .height(h)
            .legend(Legend::default())
            .x_axis_label("wavelength (nm)")
            .show(ui, |p| {
                if let Some(c) = &o.spectrum_original {
                    p.line(Line::new("original", pts(c)).width(2.0));
                }
                if let Some(c) = &o.spectrum_compressed {
                    p.line(Line::new("reconstructed", pts(c)).width(1.5));
                }
            });
        ui.label("Wavelet coefficient magnitudes log10 |c| per level (stems; filled = kept)")
        .on_hover_text("|c| of the original's spectral coefficients, coloured by level (0 = approximation band)");
        Plot::new("coefficients")
            .height(h)
            .legend(Legend::default())
            .x_axis_label("coefficient index (wavedec order)")
            .show(ui, |p| {
                let levels = o.coefficients.iter().map(|c| c.2).max().unwrap_or(0);
                for l in 0..=levels {
                    let kept: Vec<[f64; 2]> = o
                        .coefficients
                        .iter()
                        .filter(|c| c.2 == l && c.3)
                        .map(|c| [c.0 as f64, log_mag(c.1)])
                        .collect();
                    let dropped: Vec<[f64; 2]> = o
                        .coefficients
                        .iter()
                        .filter(|c| c.2 == l && !c.3)
                        .map(|c| [c.0 as f64, log_mag(c.1)])
                        .collect();
                    let col = ColourMap::Viridis.rgb(l as f64 / levels.max(1) as f64 * 0.85);
                    let col = Color32::from_rgb(col[0], col[1], col[2]);
                    let name = if l == 0 {
                        "approximation".to_string()
                    } else {
                        format!("level {l}")
                    };
                    p.points(
                        Points::new(name.clone(), kept)
                            .stems(LOG_FLOOR as f32)
                            .radius(2.5)
                            .filled(true)
                            .color(col),
                    );
                    p.points(
                        Points::new(name, dropped)
                            .stems(LOG_FLOOR as f32)
                            .radius(2.5)
                            .filled(false)
                            .color(col),
                    );
                }
            });
        ui.label("Error curve: reconstructed − original");
        Plot::new("error-curve")
            .height(h)
            .x_axis_label("wavelength (nm)")
            .show(ui, |p| {
                if let (Some(a), Some(b)) = (&o.spectrum_original, &o.spectrum_compressed) {
                    let d: PlotPoints<'static> =
                        a.x.iter()
                            .zip(a.y.iter().zip(&b.y))
                            .map(|(x, (o, r))| [*x, r - o])
                            .collect();
                    p.line(Line::new("error", d).color(Color32::from_rgb(214, 39, 40)));
                }
            });
        Vec::new()
    }
}
