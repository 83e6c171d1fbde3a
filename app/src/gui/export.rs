//! Exports: the compressed asset, the spectral plot (SVG, and PNG rasterised from it), the
//! statistics (JSON, CSV) and the preview image (PNG). Every file is written atomically.

use std::path::Path;

use crate::svg::xml;
use anyhow::{Context, bail};

use super::model::{Built, Curve, Outcome, asset_bytes};

/// What to export.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum What {
    /// The compressed asset (`.wvr`).
    Asset,
    /// The spectral plot (`.svg` or `.png` by the extension).
    Plot,
    /// The statistics (`.json` or `.csv` by the extension).
    Stats,
    /// The preview render (`.png`).
    Preview,
}

impl What {
    /// The file-dialog filter: name and extensions.
    #[must_use]
    pub fn filter(self) -> (&'static str, &'static [&'static str]) {
        match self {
            What::Asset => ("waverad asset", &["wvr"]),
            What::Plot => ("plot", &["svg", "png"]),
            What::Stats => ("statistics", &["json", "csv"]),
            What::Preview => ("PNG image", &["png"]),
        }
    }
}

fn ext(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase()
}

/// Writes `what` of the selected quantity to `path`.
///
/// # Errors
/// Nothing to export yet, a wrong extension, I/O errors (naming the file).
pub fn export(
    what: What,
    path: &Path,
    built: &Built,
    outcome: &Outcome,
    preview: Option<&super::preview::Frame>,
) -> anyhow::Result<()> {
    let bytes = match what {
        What::Asset => asset_bytes(built, &outcome.packed),
        What::Stats => match ext(path).as_str() {
            "json" => serde_json::to_string_pretty(&outcome.stats)?.into_bytes(),
            "csv" => outcome.stats.to_csv().into_bytes(),
            e => bail!(
                "{}: statistics are written as .json or .csv (not .{e})",
                path.display()
            ),
        },
        What::Plot => {
            let svg = plot_svg(outcome);
            match ext(path).as_str() {
                "svg" => svg.into_bytes(),
                "png" => crate::svg::png(&svg)?,
                e => bail!(
                    "{}: plots are written as .svg or .png (not .{e})",
                    path.display()
                ),
            }
        }
        What::Preview => {
            let f = preview.context("no preview render yet")?;
            png_rgba(&f.rgba, f.size)?
        }
    };
    waverad::io::write_atomic(path, &bytes).with_context(|| format!("writing {}", path.display()))
}

/// PNG bytes of an RGBA8 image (opaque).
///
/// # Errors
/// A size that does not match the data.
pub fn png_rgba(rgba: &[u8], size: [usize; 2]) -> anyhow::Result<Vec<u8>> {
    let s = resvg::tiny_skia::IntSize::from_wh(size[0] as u32, size[1] as u32)
        .context("empty image")?;
    let pm = resvg::tiny_skia::Pixmap::from_vec(rgba.to_vec(), s).context("image size")?;
    Ok(pm.encode_png()?)
}

/// The spectral plot of an outcome as SVG: original and reconstructed spectra (or the
/// polar-plane curves of a monochrome quantity) with axes, ticks and a legend.
#[must_use]
pub fn plot_svg(o: &Outcome) -> String {
    let mut curves: Vec<&Curve> = Vec::new();
    let (xlabel, ylabel) = if o.spectrum_compressed.is_some() {
        curves.extend(o.spectrum_original.iter());
        curves.extend(o.spectrum_compressed.iter());
        ("wavelength (nm)", "value")
    } else {
        curves.extend(o.polar.iter());
        ("angle (degrees)", o.lobe_label.1.as_str())
    };
    let title = format!(
        "{}: {} of {} kept, e(L2) {:.3} %",
        o.stats.name, o.stats.kept, o.stats.initial, o.stats.e_l2_percent
    );
    svg_lines(&title, xlabel, ylabel, &curves)
}

/// A line plot as SVG.
#[must_use]
pub fn svg_lines(title: &str, xlabel: &str, ylabel: &str, curves: &[&Curve]) -> String {
    let (w, h) = (720.0, 440.0);
    let (l, r, t, b) = (70.0, 20.0, 40.0, 60.0);
    let all = curves.iter().flat_map(|c| c.x.iter().zip(&c.y));
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, 0.0f64, f64::NEG_INFINITY);
    for (x, y) in all {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    if x1.partial_cmp(&x0) != Some(std::cmp::Ordering::Greater) {
        (x0, x1) = (0.0, 1.0);
    }
    if y1.partial_cmp(&y0) != Some(std::cmp::Ordering::Greater) {
        y1 = y0 + 1.0;
    }
    let sx = |x: f64| l + (x - x0) / (x1 - x0) * (w - l - r);
    let sy = |y: f64| h - b - (y - y0) / (y1 - y0) * (h - t - b);
    let mut s = format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="DejaVu Sans, Arial, sans-serif"><rect width="100%" height="100%" fill="white"/>"#
    );
    s.push_str(&format!(
        r#"<text x="{}" y="24" font-size="15" text-anchor="middle">{}</text>"#,
        w / 2.0,
        xml(title)
    ));
    // Axes and ticks (5 divisions each).
    s.push_str(&format!(
        r##"<path d="M{l} {t} V{} H{}" fill="none" stroke="#333"/>"##,
        h - b,
        w - r
    ));
    for i in 0..=5 {
        let fx = x0 + (x1 - x0) * i as f64 / 5.0;
        let fy = y0 + (y1 - y0) * i as f64 / 5.0;
        s.push_str(&format!(
            r##"<text x="{:.1}" y="{}" font-size="11" text-anchor="middle" fill="#444">{}</text><text x="{}" y="{:.1}" font-size="11" text-anchor="end" fill="#444">{}</text>"##,
            sx(fx),
            h - b + 16.0,
            tick(fx),
            l - 6.0,
            sy(fy) + 4.0,
            tick(fy)
        ));
    }
    s.push_str(&format!(
        r#"<text x="{}" y="{}" font-size="12" text-anchor="middle">{}</text><text x="16" y="{}" font-size="12" text-anchor="middle" transform="rotate(-90 16 {})">{}</text>"#,
        (l + w - r) / 2.0,
        h - 18.0,
        xml(xlabel),
        (t + h - b) / 2.0,
        (t + h - b) / 2.0,
        xml(ylabel)
    ));
    let colours = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e"];
    for (k, c) in curves.iter().enumerate() {
        let col = colours[k % colours.len()];
        let pts: Vec<String> =
            c.x.iter()
                .zip(&c.y)
                .map(|(x, y)| format!("{:.2},{:.2}", sx(*x), sy(*y)))
                .collect();
        s.push_str(&format!(
            r#"<polyline points="{}" fill="none" stroke="{col}" stroke-width="1.6"/>"#,
            pts.join(" ")
        ));
        let ly = t + 14.0 + 16.0 * k as f64;
        s.push_str(&format!(
            r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{col}" stroke-width="2"/><text x="{}" y="{}" font-size="12">{}</text>"#,
            w - r - 190.0,
            w - r - 165.0,
            w - r - 160.0,
            ly + 4.0,
            xml(&c.name)
        ));
    }
    s.push_str("</svg>\n");
    s
}

fn tick(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1e4 || v.abs() < 1e-2 {
        format!("{v:.2e}")
    } else {
        format!("{}", (v * 1000.0).round() / 1000.0)
    }
}

/// Statistics from JSON, checked for the main fields (what the tests read back).
#[cfg(test)]
///
/// # Errors
/// Not the statistics JSON.
pub fn stats_from_json(text: &str) -> anyhow::Result<serde_json::Value> {
    let v: serde_json::Value = serde_json::from_str(text)?;
    for k in ["kept", "ratio", "e_l2_percent"] {
        if v.get(k).is_none() {
            bail!("statistics JSON without '{k}'");
        }
    }
    Ok(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_plots_map_the_data_range_to_the_axes() {
        let c = Curve {
            name: "a < b".into(),
            x: vec![400.0, 500.0, 700.0],
            y: vec![0.0, 2.0, 1.0],
        };
        let s = svg_lines("t", "x", "y", &[&c]);
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"));
        assert!(s.contains("a &lt; b"));
        // First point at the left axis and the bottom, the maximum at the top margin.
        assert!(s.contains("70.00,380.00"), "{s}");
        assert!(s.contains(",40.00"), "{s}");
        let png = crate::svg::png(&s).unwrap();
        assert_eq!(&png[1..4], b"PNG");
    }

    #[test]
    fn png_of_rgba_round_trips_its_size() {
        let img = vec![255u8; 4 * 6 * 3];
        let p = png_rgba(&img, [6, 3]).unwrap();
        assert_eq!(&p[1..4], b"PNG");
        // IHDR width and height (big-endian) follow the 16-byte signature and chunk header.
        assert_eq!(u32::from_be_bytes(p[16..20].try_into().unwrap()), 6);
        assert_eq!(u32::from_be_bytes(p[20..24].try_into().unwrap()), 3);
    }
}
