//! Perceptual colour maps (matplotlib's viridis and magma, by Stéfan van der Walt and
//! Nathaniel Smith, through the `colorous` crate) and the labelled colour bar.

/// A perceptual colour map.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize,
)]
pub enum ColourMap {
    /// Matplotlib's viridis (dark blue → green → yellow).
    #[default]
    Viridis,
    /// Matplotlib's magma (black → purple → orange → light yellow).
    Magma,
}

impl ColourMap {
    /// The colour at `t` in [0, 1] (clamped; NaN maps to 0), as linear-free sRGB bytes.
    #[must_use]
    pub fn rgb(self, t: f64) -> [u8; 3] {
        let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
        let c = match self {
            ColourMap::Viridis => colorous::VIRIDIS.eval_continuous(t),
            ColourMap::Magma => colorous::MAGMA.eval_continuous(t),
        };
        [c.r, c.g, c.b]
    }

    /// The map's name.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ColourMap::Viridis => "viridis",
            ColourMap::Magma => "magma",
        }
    }
}

/// The mapping of values to [0, 1] for the colour map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct ColourScale {
    /// The value mapped to 0.
    pub lo: f64,
    /// The value mapped to 1.
    pub hi: f64,
    /// Logarithmic (then `0 < lo < hi`).
    pub log: bool,
}

/// Decades a logarithmic scale spans at most below its largest value.
pub(super) const LOG_DECADES: f64 = 4.0;

impl ColourScale {
    /// A scale covering `values` (non-finite ones ignored): linear from min(0, smallest) to
    /// the largest; logarithmic from the smallest positive value (but at most
    /// [`LOG_DECADES`] decades below the largest) to the largest.
    #[must_use]
    pub fn covering<'a>(values: impl Iterator<Item = &'a f32> + Clone, log: bool) -> ColourScale {
        let finite = values.filter(|v| v.is_finite()).map(|&v| v as f64);
        let hi = finite.clone().fold(f64::NEG_INFINITY, f64::max);
        if log {
            let hi = if hi > 0.0 { hi } else { 1.0 };
            let min_pos = finite.filter(|&v| v > 0.0).fold(f64::INFINITY, f64::min);
            let lo = min_pos.max(hi * 10f64.powf(-LOG_DECADES)).min(hi * 0.1);
            ColourScale { lo, hi, log }
        } else {
            let lo = finite.fold(0.0, f64::min);
            let hi = if hi > lo { hi } else { lo + 1.0 };
            ColourScale { lo, hi, log }
        }
    }

    /// The position of `v` in [0, 1] (clamped).
    #[must_use]
    pub fn t(&self, v: f64) -> f64 {
        let t = if self.log {
            if v <= 0.0 {
                0.0
            } else {
                (v / self.lo).ln() / (self.hi / self.lo).ln()
            }
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) }
    }

    /// Tick values with their positions: the decades inside a logarithmic scale, or 4–7
    /// round values of a linear one.
    #[must_use]
    pub fn ticks(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        if self.log {
            let (a, b) = (
                self.lo.log10().ceil() as i32,
                self.hi.log10().floor() as i32,
            );
            for e in a..=b {
                let v = 10f64.powi(e);
                out.push((v, self.t(v)));
            }
        } else {
            let step = nice_step((self.hi - self.lo) / 5.0);
            let mut v = (self.lo / step).ceil() * step;
            while v <= self.hi + 1e-9 * step {
                out.push((v, self.t(v)));
                v += step;
            }
        }
        out
    }
}

/// The round number (1, 2 or 5 × 10ᵏ) nearest above `raw`.
pub(super) fn nice_step(raw: f64) -> f64 {
    if !raw.is_finite() || raw <= 0.0 {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let n = raw / mag;
    let f = if n <= 1.0 {
        1.0
    } else if n <= 2.0 {
        2.0
    } else if n <= 5.0 {
        5.0
    } else {
        10.0
    };
    f * mag
}

/// A short label of a tick value.
pub(super) fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e4).contains(&a) {
        format!("{v:.0e}")
    } else if a >= 10.0 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    }
}

/// Draws a horizontal colour bar into `rect`: the gradient, tick marks with their values,
/// and the title "label [unit] (scale, map)" above.
pub(super) fn colour_bar(
    ui: &egui::Ui,
    rect: egui::Rect,
    map: ColourMap,
    scale: &ColourScale,
    label: &str,
    unit: &str,
) {
    let painter = ui.painter_at(rect);
    let text = ui.visuals().text_color();
    let font = egui::FontId::proportional(11.0);
    let title = format!(
        "{label}{} — {} scale, {}",
        if unit.is_empty() {
            String::new()
        } else {
            format!(" [{unit}]")
        },
        if scale.log { "log" } else { "linear" },
        map.name()
    );
    painter.text(
        rect.left_top() + egui::vec2(4.0, 0.0),
        egui::Align2::LEFT_TOP,
        title,
        font.clone(),
        text,
    );
    let bar = egui::Rect::from_min_max(
        egui::pos2(rect.left() + 10.0, rect.top() + 16.0),
        egui::pos2(rect.right() - 10.0, rect.top() + 30.0),
    );
    let mut mesh = egui::Mesh::default();
    let n = 64;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let [r, g, b] = map.rgb(t);
        let c = egui::Color32::from_rgb(r, g, b);
        let x = bar.left() + bar.width() * t as f32;
        mesh.colored_vertex(egui::pos2(x, bar.top()), c);
        mesh.colored_vertex(egui::pos2(x, bar.bottom()), c);
        if k > 0 {
            let i = 2 * k as u32;
            mesh.add_triangle(i - 2, i - 1, i);
            mesh.add_triangle(i - 1, i + 1, i);
        }
    }
    painter.add(mesh);
    painter.rect_stroke(
        bar,
        0.0,
        egui::Stroke::new(1.0, text),
        egui::StrokeKind::Outside,
    );
    for (v, t) in scale.ticks() {
        let x = bar.left() + bar.width() * t as f32;
        painter.line_segment(
            [
                egui::pos2(x, bar.bottom()),
                egui::pos2(x, bar.bottom() + 4.0),
            ],
            egui::Stroke::new(1.0, text),
        );
        painter.text(
            egui::pos2(x, bar.bottom() + 5.0),
            egui::Align2::CENTER_TOP,
            tick_label(v),
            font.clone(),
            text,
        );
    }
}
