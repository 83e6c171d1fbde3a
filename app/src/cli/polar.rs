//! Polar candela plots (SVG, and PNG rasterised from the SVG by resvg), drawn as photometric
//! tools draw them: 0° (nadir) at the bottom, C0–C180 on one side of the vertical axis and the
//! opposite plane on the other, radius linear in candela with labelled rings.

use std::fmt::Write;

use crate::svg::xml;

/// One curve: a label, a colour and (angle from nadir in degrees, −180..180, candela) points.
pub struct Curve {
    pub label: String,
    pub colour: &'static str,
    pub points: Vec<(f64, f64)>,
}

fn nice_step(max: f64) -> f64 {
    let raw = max / 4.0;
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

/// The SVG text of a polar plot.
pub fn svg(title: &str, curves: &[Curve]) -> String {
    let (w, h) = (640.0, 680.0);
    let (cx, cy, r) = (320.0, 360.0, 270.0);
    let max = curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.1))
        .fold(0.0f64, f64::max)
        .max(1e-12);
    // A peak beyond f64's range (an IES value near 1.8e308) has no finite ring spacing: the
    // plot then spans the largest finite value, and the ring count below is bounded anyway.
    let max = max.min(f64::MAX / 16.0);
    let step = nice_step(max);
    let rings = (max / step).ceil().clamp(1.0, 64.0) as u32;
    let top = f64::from(rings) * step;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Arial, sans-serif">"#
    );
    let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
    let _ = writeln!(
        s,
        r#"<text x="{cx}" y="30" font-size="18" text-anchor="middle">{}</text>"#,
        xml(title)
    );
    // Rings and spokes.
    for k in 1..=rings {
        let ring = f64::from(k) * step;
        let rr = r * ring / top;
        let _ = writeln!(
            s,
            r##"<circle cx="{cx}" cy="{cy}" r="{rr:.2}" fill="none" stroke="#c8c8c8" stroke-width="1"/>"##
        );
        let _ = writeln!(
            s,
            r##"<text x="{:.1}" y="{:.1}" font-size="11" fill="#555">{} cd</text>"##,
            cx + 4.0,
            cy + rr - 3.0,
            fmt(ring)
        );
    }
    for a in (0..360).step_by(30) {
        let t = (a as f64).to_radians();
        let (x, y) = (cx + r * t.sin(), cy + r * t.cos());
        let _ = writeln!(
            s,
            r##"<line x1="{cx}" y1="{cy}" x2="{x:.2}" y2="{y:.2}" stroke="#dddddd" stroke-width="1"/>"##
        );
        let label = if a <= 180 { a } else { 360 - a };
        let (lx, ly) = (cx + (r + 16.0) * t.sin(), cy + (r + 16.0) * t.cos() + 4.0);
        let _ = writeln!(
            s,
            r##"<text x="{lx:.1}" y="{ly:.1}" font-size="11" text-anchor="middle" fill="#555">{label}°</text>"##
        );
    }
    // Curves: angle measured from nadir (down), positive to the right.
    for c in curves {
        let mut d = String::new();
        for (i, &(a, v)) in c.points.iter().enumerate() {
            let t = a.to_radians();
            let rr = r * v / top;
            let (x, y) = (cx + rr * t.sin(), cy + rr * t.cos());
            let _ = write!(d, "{}{x:.2},{y:.2} ", if i == 0 { "M" } else { "L" });
        }
        let _ = writeln!(
            s,
            r#"<path d="{d}" fill="none" stroke="{}" stroke-width="2"/>"#,
            c.colour
        );
    }
    for (i, c) in curves.iter().enumerate() {
        let y = h - 40.0 + 18.0 * i as f64 - 18.0 * (curves.len() as f64 - 1.0) / 2.0;
        let _ = writeln!(
            s,
            r#"<line x1="40" y1="{y:.1}" x2="70" y2="{y:.1}" stroke="{}" stroke-width="3"/>"#,
            c.colour
        );
        let _ = writeln!(
            s,
            r#"<text x="78" y="{:.1}" font-size="13">{}</text>"#,
            y + 4.0,
            xml(&c.label)
        );
    }
    s.push_str("</svg>\n");
    s
}

fn fmt(v: f64) -> String {
    if v >= 100.0 {
        format!("{v:.0}")
    } else {
        format!("{v}")
    }
}
