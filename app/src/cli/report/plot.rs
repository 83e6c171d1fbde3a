//! Scatter charts with a Pareto front, drawn with plotters on logarithmic axes, written as
//! SVG and PNG (atomically). plotters draws text with its pure-Rust `ab_glyph` backend from
//! a sans-serif system font found by fontdb (the font scan resvg uses: no fontconfig library
//! needed), e.g. Debian's `fonts-dejavu-core`; without one the charts are drawn again without
//! text and [`write`] says so.

use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;

/// One series: a label and its (x, y) points.
pub struct Series {
    /// Legend label; labels of peers (`pywavelets …`, `sh-…`) get triangles.
    pub label: String,
    /// Points; those with a non-positive or non-finite coordinate are not drawn.
    pub points: Vec<(f64, f64)>,
}

/// A chart: series as markers, the front as a black line.
pub struct Chart {
    /// Title.
    pub title: String,
    /// X axis label with unit.
    pub x_label: String,
    /// Y axis label with unit.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
    /// The Pareto front (drawn sorted by x).
    pub front: Vec<(f64, f64)>,
}

const SIZE: (u32, u32) = (1000, 600);

fn drawable(p: &(f64, f64)) -> bool {
    p.0.is_finite() && p.1.is_finite() && p.0 > 0.0 && p.1 > 0.0
}

fn colour(i: usize) -> RGBColor {
    const C: [RGBColor; 12] = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(255, 127, 14),
        RGBColor(148, 103, 189),
        RGBColor(140, 86, 75),
        RGBColor(227, 119, 194),
        RGBColor(127, 127, 127),
        RGBColor(188, 189, 34),
        RGBColor(23, 190, 207),
        RGBColor(57, 59, 121),
        RGBColor(173, 73, 74),
    ];
    C[i % C.len()]
}

/// A compact tick label: three significant digits, powers of ten outside 0.01..1000.
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(0.01..1000.0).contains(&a) {
        format!("{v:.0e}")
    } else {
        let digits = (2 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    }
}

/// A legend label cut to 40 characters.
fn short(label: &str) -> String {
    if label.chars().count() > 40 {
        label.chars().take(39).chain(['…']).collect()
    } else {
        label.to_string()
    }
}

/// Labelled ticks of a log axis over [lo, hi]: 1, 2, 5 per decade, or every digit when
/// that gives fewer than three.
fn keys(lo: f64, hi: f64) -> Vec<f64> {
    let pick = |mantissas: &[f64]| -> Vec<f64> {
        let (a, b) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        (a..=b)
            .flat_map(|k| mantissas.iter().map(move |m| m * 10f64.powi(k)))
            .filter(|v| (lo..=hi).contains(v))
            .collect()
    };
    let k = pick(&[1.0, 2.0, 5.0]);
    if k.len() >= 3 {
        k
    } else {
        pick(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    }
}

/// The label without a peer's name.
fn setting_of(label: &str) -> &str {
    label.strip_prefix("pywavelets ").unwrap_or(label)
}

fn is_peer(label: &str) -> bool {
    label.starts_with("pywavelets") || label.starts_with("sh-")
}

/// Log range covering `v` with a margin (a decade around a single value).
fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v.fold((f64::INFINITY, 0.0f64), |(l, h), x| (l.min(x), h.max(x)));
    if !lo.is_finite() {
        return (0.1, 10.0);
    }
    let (lo, hi) = (lo / 1.6, hi * 1.6);
    if hi / lo < 10.0 {
        let mid = (lo * hi).sqrt();
        (mid / 3.2, mid * 3.2)
    } else {
        (lo, hi)
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    c: &Chart,
    text: bool,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(e)?;
    let (w, _) = root.dim_in_pixel();
    let (plot_area, legend) = root.split_horizontally((w as f64 * 0.7) as u32);
    let all = || {
        c.series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|p| drawable(p))
    };
    let hidden = c.series.iter().map(|s| s.points.len()).sum::<usize>() - all().count();
    let (x0, x1) = range(all().map(|p| p.0));
    let (y0, y1) = range(all().map(|p| p.1));
    let mut b = ChartBuilder::on(&plot_area);
    b.margin(14);
    if text {
        let title = if hidden > 0 {
            format!("{} ({hidden} at zero not shown)", c.title)
        } else {
            c.title.clone()
        };
        b.caption(title, ("sans-serif", 17))
            .x_label_area_size(48)
            .y_label_area_size(72);
    } else {
        b.x_label_area_size(6).y_label_area_size(6);
    }
    let mut chart = b
        .build_cartesian_2d(
            (x0..x1).log_scale().with_key_points(keys(x0, x1)),
            (y0..y1).log_scale().with_key_points(keys(y0, y1)),
        )
        .map_err(e)?;
    let mut mesh = chart.configure_mesh();
    if text {
        mesh.x_desc(c.x_label.as_str())
            .y_desc(c.y_label.as_str())
            .x_labels(8)
            .y_labels(8)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .label_style(("sans-serif", 13));
    } else {
        mesh.x_labels(0).y_labels(0);
    }
    mesh.draw().map_err(e)?;
    let mut front: Vec<(f64, f64)> = c.front.iter().copied().filter(drawable).collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    chart
        .draw_series(LineSeries::new(front, BLACK.stroke_width(2)))
        .map_err(e)?;
    // One colour per setting: a peer at the same setting as waverad shares its colour.
    let settings: Vec<&str> = c.series.iter().map(|s| setting_of(&s.label)).collect();
    let colour_of = |i: usize| {
        colour(
            settings
                .iter()
                .position(|x| *x == settings[i])
                .map_or(i, |first| {
                    settings[..first]
                        .iter()
                        .enumerate()
                        .filter(|(k, x)| settings[..*k].iter().all(|y| y != *x))
                        .count()
                }),
        )
    };
    for (i, s) in c.series.iter().enumerate() {
        let col = colour_of(i);
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(drawable).collect();
        if is_peer(&s.label) {
            chart
                .draw_series(pts.iter().map(|&p| TriangleMarker::new(p, 6, col.filled())))
                .map_err(e)?;
        } else {
            chart
                .draw_series(pts.iter().map(|&p| Circle::new(p, 4, col.filled())))
                .map_err(e)?;
        }
    }
    if text {
        let mut y = 30;
        legend
            .draw(&Text::new(
                "front (black line); ▲ peers",
                (8, y - 16),
                ("sans-serif", 13),
            ))
            .map_err(e)?;
        for (i, s) in c.series.iter().enumerate() {
            let col = colour_of(i);
            y += 20;
            if is_peer(&s.label) {
                legend
                    .draw(&TriangleMarker::new((16, y), 6, col.filled()))
                    .map_err(e)?;
            } else {
                legend
                    .draw(&Circle::new((16, y), 4, col.filled()))
                    .map_err(e)?;
            }
            legend
                .draw(&Text::new(short(&s.label), (28, y - 7), ("sans-serif", 13)))
                .map_err(e)?;
        }
    }
    root.present().map_err(e)
}

/// Registers a sans-serif system font with plotters once; the font's name, or why none.
fn register_font() -> &'static Result<String, String> {
    static FONT: OnceLock<Result<String, String>> = OnceLock::new();
    FONT.get_or_init(|| {
        use resvg::usvg::fontdb::{Database, Family, Query};
        let mut db = Database::new();
        db.load_system_fonts();
        let id = db
            .query(&Query {
                families: &[Family::SansSerif, Family::Name("DejaVu Sans")],
                ..Query::default()
            })
            .or_else(|| db.faces().next().map(|f| f.id))
            .ok_or_else(|| "no system font found".to_string())?;
        let name = db
            .face(id)
            .and_then(|f| f.families.first().map(|n| n.0.clone()))
            .unwrap_or_default();
        let bytes = db
            .with_face_data(id, |data, _| data.to_vec())
            .ok_or_else(|| format!("font {name} unreadable"))?;
        // plotters keeps fonts for the life of the program.
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("font {name} is not a usable OpenType font"))?;
        Ok(name)
    })
}

fn render(c: &Chart, text: bool) -> Result<(String, Vec<u8>), String> {
    if text {
        register_font().clone()?;
    }
    let mut svg = String::new();
    draw(
        &SVGBackend::with_string(&mut svg, SIZE).into_drawing_area(),
        c,
        text,
    )?;
    let mut rgb = vec![0u8; (SIZE.0 * SIZE.1 * 3) as usize];
    draw(
        &BitMapBackend::with_buffer(&mut rgb, SIZE).into_drawing_area(),
        c,
        text,
    )?;
    let mut pixmap =
        resvg::tiny_skia::Pixmap::new(SIZE.0, SIZE.1).ok_or_else(|| "empty image".to_string())?;
    for (px, p) in pixmap
        .data_mut()
        .chunks_exact_mut(4)
        .zip(rgb.chunks_exact(3))
    {
        px.copy_from_slice(&[p[0], p[1], p[2], 255]);
    }
    let png = pixmap.encode_png().map_err(|e| e.to_string())?;
    Ok((svg, png))
}

/// Writes `stem.svg` and `stem.png`. Returns a note when the charts had to be drawn
/// without text (no usable font).
///
/// # Errors
/// When even the charts without text cannot be drawn, or a file cannot be written.
pub fn write(c: &Chart, stem: &Path) -> anyhow::Result<Option<String>> {
    let (svg, png, note) = match render(c, true) {
        Ok((s, p)) => (s, p, None),
        Err(why) => {
            let (s, p) =
                render(c, false).map_err(|e| anyhow::anyhow!("drawing {}: {e}", stem.display()))?;
            (
                s,
                p,
                Some(format!(
                    "the plots have no text: plotters found no usable font ({why}); install one (Debian: apt-get install fonts-dejavu-core) and run again"
                )),
            )
        }
    };
    let with = |ext: &str| std::path::PathBuf::from(format!("{}.{ext}", stem.display()));
    waverad::io::write_atomic(&with("svg"), svg.as_bytes())?;
    waverad::io::write_atomic(&with("png"), &png)?;
    Ok(note)
}
