//! `waverad spectrum info|compress`.

use std::path::PathBuf;

use anyhow::Context;
use waverad::io::Limits;
use waverad::quantity::spectrum::{
    BasisSpec, Criterion, SearchOptions, SpectrumKind, compress_spectrum_with,
};
use waverad::spectrum::WavelengthGrid;
use waverad::spectrum::cie::{ObserverKind, illuminant};
use waverad::spectrum::colour::{
    srgb_encode, uv_to_cct, white_point, xyz_to_lab, xyz_to_linear_srgb, xyz_to_uv1960,
};
use waverad::spectrum::load::load_spectrum;
use waverad::wavelet::compress::Target;
use waverad::wavelet::{Mode, Planner};

/// `waverad spectrum …`
#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Grid, range, XYZ and xy; CCT and Duv for emitters; CIELAB and sRGB for reflectances.
    Info(InfoArgs),
    /// Compress a spectrum: basis, kept coefficients, e(L1), e(L2), XYZ error and timings.
    Compress(CompressArgs),
}

/// What a spectrum is, for colour computations.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum KindArg {
    /// Decide from the values (all within [0, 1.5] → reflectance).
    Auto,
    /// A light source.
    Emitter,
    /// A reflectance or transmittance (viewed under D65).
    Reflectance,
}

impl KindArg {
    pub fn resolve(self, values: &[f64]) -> SpectrumKind {
        match self {
            KindArg::Auto => SpectrumKind::guess(values),
            KindArg::Emitter => SpectrumKind::Emitter,
            KindArg::Reflectance => SpectrumKind::Reflectance,
        }
    }
}

/// `--criterion` of a basis search.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum CriterionArg {
    /// e(L2) of the samples.
    L2,
    /// The relative XYZ error.
    Xyz,
    /// CIEDE2000.
    De2000,
}

impl From<CriterionArg> for Criterion {
    fn from(c: CriterionArg) -> Criterion {
        match c {
            CriterionArg::L2 => Criterion::L2,
            CriterionArg::Xyz => Criterion::Xyz,
            CriterionArg::De2000 => Criterion::De2000,
        }
    }
}

/// Options of `waverad spectrum info`.
#[derive(clap::Args, Debug)]
pub struct InfoArgs {
    /// A CSV or .spd file (`FILE#COLUMN` picks a column) `cie:NAME` (a shipped illuminant) or `cc:PATCH` (a ColorChecker N Ohta patch).
    input: String,
    /// What the spectrum is.
    #[arg(long, value_enum, default_value_t = KindArg::Auto)]
    kind: KindArg,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Info {
    name: String,
    kind: SpectrumKind,
    samples: usize,
    start_nm: f64,
    end_nm: f64,
    step_nm: Option<f64>,
    min_value: f64,
    max_value: f64,
    xyz: [f64; 3],
    xy: [f64; 2],
    cct_k: Option<f64>,
    duv: Option<f64>,
    lab_d65: Option<[f64; 3]>,
    srgb_d65: Option<[f64; 3]>,
}

fn info(a: InfoArgs) -> anyhow::Result<()> {
    // Native samples (grid and range as the file has them).
    let (name, native) =
        waverad::spectrum::load::load_native_spectrum(&a.input, &Limits::default())?;
    let kind = a.kind.resolve(&native.values);
    let obs = ObserverKind::Cie1931TwoDegree;
    let d65 = illuminant("D65").expect("shipped");
    let xyz = kind.xyz(&native);
    let cct = (kind == SpectrumKind::Emitter)
        .then(|| uv_to_cct(xyz_to_uv1960(xyz)))
        .flatten();
    let (lab, srgb) = if kind == SpectrumKind::Reflectance {
        let l = xyz_to_lab(xyz, white_point(d65, obs));
        let rgb = xyz_to_linear_srgb([xyz.x / 100.0, xyz.y / 100.0, xyz.z / 100.0]);
        (
            Some([l.l, l.a, l.b]),
            Some(rgb.map(|c| srgb_encode(c.clamp(0.0, 1.0)))),
        )
    } else {
        (None, None)
    };
    let min = native.values.iter().copied().fold(f64::INFINITY, f64::min);
    let max = native
        .values
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    let i = Info {
        name,
        kind,
        samples: native.grid.len,
        start_nm: native.grid.start_nm,
        end_nm: native.grid.end_nm(),
        step_nm: Some(native.grid.step_nm),
        min_value: min,
        max_value: max,
        xyz: xyz.to_array(),
        xy: xyz.chromaticity(),
        cct_k: cct.map(|c| c.cct_k),
        duv: cct.map(|c| c.duv),
        lab_d65: lab,
        srgb_d65: srgb,
    };
    if a.json {
        return crate::cli::print_json(&i);
    }
    println!("{}", i.name);
    println!("  kind      {:?}", i.kind);
    println!(
        "  grid      {} samples, {}–{} nm every {} nm",
        i.samples, i.start_nm, i.end_nm, native.grid.step_nm
    );
    println!("  values    {:.6} … {:.6}", i.min_value, i.max_value);
    let label = if kind == SpectrumKind::Reflectance {
        "XYZ (D65)"
    } else {
        "XYZ (Y=100 for E)"
    };
    println!(
        "  {label:<9} {:.4} {:.4} {:.4}",
        i.xyz[0], i.xyz[1], i.xyz[2]
    );
    println!("  xy        {:.6} {:.6}", i.xy[0], i.xy[1]);
    match (i.cct_k, i.duv) {
        (Some(t), Some(d)) => println!("  CCT       {t:.1} K, Duv {d:+.5}"),
        _ if kind == SpectrumKind::Emitter => {
            println!("  CCT       none (more than 0.05 from the Planckian locus)")
        }
        _ => {}
    }
    if let (Some(l), Some(rgb)) = (i.lab_d65, i.srgb_d65) {
        println!(
            "  CIELAB    L* {:.3} a* {:.3} b* {:.3} (D65 white)",
            l[0], l[1], l[2]
        );
        println!(
            "  sRGB      {:.4} {:.4} {:.4} (encoded, clipped)",
            rgb[0], rgb[1], rgb[2]
        );
    }
    Ok(())
}

/// Options of `waverad spectrum compress`.
#[derive(clap::Args, Debug)]
pub struct CompressArgs {
    /// A CSV or .spd file (`FILE#COLUMN` picks a column) `cie:NAME` or `cc:PATCH`.
    input: String,
    /// Keep this many coefficients.
    #[arg(value_parser = crate::cli::args::usize_in(1, 1 << 20), long, conflicts_with_all = ["ratio", "error"])]
    keep: Option<usize>,
    /// Target compression ratio (samples / kept).
    #[arg(value_parser = crate::cli::args::ratio, long, conflicts_with = "error")]
    ratio: Option<f64>,
    /// Target e(L2) in percent (fewest coefficients meeting it).
    #[arg(value_parser = crate::cli::args::error_percent, long)]
    error: Option<f64>,
    /// `auto` (search every basis, mode and level) or a basis name.
    #[arg(long, default_value = "auto")]
    basis: String,
    /// Boundary mode (with a named basis; searched when absent).
    #[arg(long, value_parser = crate::cli::parse_mode)]
    mode: Option<Mode>,
    /// Decomposition level (with a named basis; searched when absent).
    #[arg(value_parser = crate::cli::args::usize_in(0, 32), long)]
    level: Option<usize>,
    /// Wavelength grid the spectrum is resampled onto (Sprague), START:END:STEP nm.
    #[arg(long, default_value = "380:775:5", value_parser = crate::cli::args::grid())]
    grid: WavelengthGrid,
    /// What the spectrum is (decides how the XYZ error is computed).
    #[arg(long, value_enum, default_value_t = KindArg::Auto)]
    kind: KindArg,
    /// What the basis search minimises: e(L2), the XYZ error, or ΔE2000 (a reflectance under
    /// --illuminant, an emitter against its own white at Y = 100).
    #[arg(long, value_enum, default_value_t = CriterionArg::L2)]
    criterion: CriterionArg,
    /// The light a reflectance's colour is judged under (a shipped CIE illuminant: D65, A,
    /// F2, …).
    #[arg(long, default_value = "D65")]
    illuminant: String,
    /// Write the compressed spectrum (JSON: grid, basis, mode, level, kept coefficients).
    #[arg(short = 'o', long)]
    output: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

pub fn target_of(
    keep: Option<usize>,
    ratio: Option<f64>,
    error: Option<f64>,
) -> anyhow::Result<Target> {
    Ok(match (keep, ratio, error) {
        (Some(k), _, _) => Target::Keep(k),
        // The parsers refused ratios below 1 and errors outside [0, 100] (`cli::args`).
        (_, Some(r), _) => Target::Ratio(r),
        (_, _, Some(e)) => Target::ErrorL2Percent(e),
        _ => Target::Ratio(5.0),
    })
}

pub fn basis_spec(name: &str, mode: Option<Mode>, level: Option<usize>) -> BasisSpec {
    if name == "auto" {
        BasisSpec::Auto
    } else {
        BasisSpec::Named {
            name: name.to_string(),
            mode,
            level,
        }
    }
}

#[derive(serde::Serialize)]
struct Saved<'a> {
    format: &'static str,
    name: &'a str,
    grid: WavelengthGrid,
    #[serde(flatten)]
    result: &'a waverad::quantity::SpectrumCompression,
}

fn compress(a: CompressArgs) -> anyhow::Result<()> {
    let (name, s) = load_spectrum(&a.input, a.grid, &Limits::default())?;
    let kind = a.kind.resolve(&s.values);
    let target = target_of(a.keep, a.ratio, a.error)?;
    let spec = basis_spec(&a.basis, a.mode, a.level);
    let options =
        SearchOptions::new(a.criterion.into(), &a.illuminant).map_err(anyhow::Error::msg)?;
    let r = compress_spectrum_with(Planner::global(), &s, kind, &spec, target, &options)?;
    if let Some(out) = &a.output {
        let saved = Saved {
            format: "waverad-spectrum-json-1",
            name: &name,
            grid: s.grid,
            result: &r,
        };
        let text = serde_json::to_string_pretty(&saved)?;
        waverad::io::write_atomic(out, text.as_bytes())
            .with_context(|| format!("writing {}", out.display()))?;
    }
    if a.json {
        return crate::cli::print_json(&r);
    }
    println!("{name} ({} samples, {})", r.n_samples, s.grid);
    println!(
        "  basis      {} {} level {} ({} candidates)",
        r.basis, r.mode, r.level, r.candidates
    );
    println!(
        "  kept       {} coefficients, ratio {:.2}:1",
        r.kept, r.ratio
    );
    println!("  e(L1)      {:.4} %", r.e_l1_percent);
    println!("  e(L2)      {:.4} %", r.e_l2_percent);
    let under = r
        .illuminant
        .as_ref()
        .map_or(String::new(), |i| format!(" (under {i})"));
    println!("  XYZ error  {:.4} %{under}", r.xyz_error_percent);
    println!("  ΔE2000     {:.4}{under}", r.delta_e2000);
    println!("  chosen by  {}", r.criterion.name());
    println!("  analysis   {:.3} ms", r.analysis_secs * 1e3);
    println!("  eval       {:.3} µs per spectrum", r.eval_us);
    if let Some(out) = &a.output {
        println!("  written    {}", out.display());
    }
    Ok(())
}

pub fn run(c: Command) -> anyhow::Result<()> {
    match c {
        Command::Info(a) => info(a),
        Command::Compress(a) => compress(a),
    }
}

/// `waverad compress SPECTRUM --kind spectrum`: compress and write a binary spectrum asset.
pub fn compress_to_asset(
    input: &str,
    grid: WavelengthGrid,
    target: Target,
    basis: &str,
    options: &SearchOptions,
    output: Option<&std::path::Path>,
    json: bool,
) -> anyhow::Result<()> {
    use waverad::quantity::asset;
    let (name, s) = load_spectrum(input, grid, &Limits::default())?;
    let spec = basis_spec(basis, None, None);
    let argv = std::env::args().collect::<Vec<_>>().join(" ");
    let (r, bytes) =
        waverad::quantity::job::spectrum_asset(input, &s, target, &spec, options, &argv)?;
    if let Some(out) = output {
        asset::write(out, &bytes)?;
    }
    if json {
        return crate::cli::print_json(&r);
    }
    println!(
        "{name}: {} {} L{}, kept {} of {}, ratio {:.2}:1, e(L1) {:.4} %, e(L2) {:.4} %, XYZ {:.4} %, ΔE2000 {:.4} (chosen by {})",
        r.basis,
        r.mode,
        r.level,
        r.kept,
        r.n_samples,
        r.ratio,
        r.e_l1_percent,
        r.e_l2_percent,
        r.xyz_error_percent,
        r.delta_e2000,
        r.criterion.name()
    );
    if let Some(out) = output {
        println!("written {} ({} bytes)", out.display(), bytes.len());
    }
    Ok(())
}
