//! Luminaires: `waverad info FILE.ies`, `waverad plot FILE.ies`, `waverad compress FILE.ies
//! --kind edf`, `waverad report edf`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use glam::DVec3;
use waverad::io::Limits;
use waverad::io::ies::Ies;
use waverad::spectrum::WavelengthGrid;

use crate::cli::polar::{Curve, svg};
use crate::svg::png;

pub use waverad::quantity::edf::BuiltEdf;

/// Reads an IES file and builds its spectral EDF (see [`waverad::quantity::edf::build_from_ies`]).
pub fn load_edf(
    path: &Path,
    spd: &str,
    level: usize,
    grid: WavelengthGrid,
    basis_level: usize,
) -> anyhow::Result<BuiltEdf> {
    // Level 0 searches the bases; any other level is Haar at that level.
    let (basis, level_of_basis) = if basis_level == 0 {
        ("auto", None)
    } else {
        ("haar", Some(basis_level))
    };
    Ok(waverad::quantity::edf::build_from_ies(
        path,
        spd,
        level,
        grid,
        basis,
        waverad::wavelet::Mode::Periodization,
        level_of_basis,
    )?)
}

/// Options of `waverad plot`.
#[derive(clap::Args, Debug)]
pub struct PlotArgs {
    /// An IES file.
    file: PathBuf,
    /// Output image: `.svg` or `.png`.
    #[arg(long)]
    out: PathBuf,
}

/// The candela curves in the C0–C180 and C90–C270 planes (1° steps), as `(angle, cd)` with
/// the angle from nadir, negative on the C180 (C270) side.
pub fn plane_curves(ies: &Ies) -> [Vec<(f64, f64)>; 2] {
    let curve = |plane: fn(f64) -> DVec3| {
        (-180..=180)
            .map(|a| (a as f64, ies.candela(plane((a as f64).to_radians()))))
            .collect()
    };
    [
        curve(|a| DVec3::new(a.sin(), 0.0, -a.cos())),
        curve(|a| DVec3::new(0.0, a.sin(), -a.cos())),
    ]
}

pub fn plot(a: PlotArgs) -> anyhow::Result<()> {
    let (ies, _) = waverad::io::ies::read(&a.file, &Limits::default())?;
    let [c0, c90] = plane_curves(&ies);
    let name = a
        .file
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let text = svg(
        &format!("{name}: luminous intensity"),
        &[
            Curve {
                label: "C0 – C180".into(),
                colour: "#c0392b",
                points: c0,
            },
            Curve {
                label: "C90 – C270".into(),
                colour: "#2471a3",
                points: c90,
            },
        ],
    );
    let ext = a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or_default()
        .to_ascii_lowercase();
    let bytes = match ext.as_str() {
        "svg" => text.into_bytes(),
        "png" => png(&text)?,
        _ => anyhow::bail!(
            "--out {}: the image type must be .svg or .png",
            a.out.display()
        ),
    };
    waverad::io::write_atomic(&a.out, &bytes)
        .with_context(|| format!("writing {}", a.out.display()))?;
    println!("written {}", a.out.display());
    Ok(())
}

#[derive(serde::Serialize)]
struct IesInfo {
    file: String,
    version: String,
    photometric_type: String,
    symmetry: String,
    units: String,
    lamps: u32,
    lumens_per_lamp: f64,
    candela_multiplier: f64,
    ballast_factor: f64,
    input_watts: f64,
    vertical_angles_deg: Vec<f64>,
    horizontal_angles_deg: Vec<f64>,
    max_candela_cd: f64,
    flux_lm: f64,
    declared_lm: Option<f64>,
    tilt: String,
    lint: Vec<String>,
}

/// `waverad info FILE.ies`.
pub fn info(path: &Path, json: bool) -> anyhow::Result<()> {
    let (ies, lint) = waverad::io::ies::read(path, &Limits::default())?;
    let i = IesInfo {
        file: path.display().to_string(),
        version: format!("{:?}", ies.version),
        photometric_type: format!("{:?}", ies.photometric_type),
        symmetry: format!("{:?}", ies.symmetry),
        units: format!("{:?}", ies.units),
        lamps: ies.lamp_count,
        lumens_per_lamp: ies.lumens_per_lamp,
        candela_multiplier: ies.candela_multiplier,
        ballast_factor: ies.ballast_factor,
        input_watts: ies.input_watts,
        vertical_angles_deg: ies.table.vertical_deg.clone(),
        horizontal_angles_deg: ies.table.horizontal_deg.clone(),
        max_candela_cd: ies.table.candela_cd.iter().copied().fold(0.0, f64::max),
        flux_lm: ies.flux_lm(),
        declared_lm: ies.declared_lumens(),
        tilt: format!("{:?}", ies.tilt).chars().take(60).collect(),
        lint: lint.iter().map(ToString::to_string).collect(),
    };
    if json {
        return crate::cli::print_json(&i);
    }
    let grid = |v: &[f64]| match v {
        [] => "none".to_string(),
        [a] => format!("1 angle ({a}°)"),
        _ => format!("{} angles, {}°…{}°", v.len(), v[0], v[v.len() - 1]),
    };
    println!("{}", i.file);
    println!("  version     {}", i.version);
    println!(
        "  type        {}, symmetry {}",
        i.photometric_type, i.symmetry
    );
    println!("  vertical    {}", grid(&i.vertical_angles_deg));
    println!("  horizontal  {}", grid(&i.horizontal_angles_deg));
    println!(
        "  lamps       {} × {} lm{}",
        i.lamps,
        i.lumens_per_lamp,
        if i.lumens_per_lamp < 0.0 {
            " (absolute photometry)"
        } else {
            ""
        }
    );
    println!(
        "  multipliers candela {}, ballast {}; {} W input; units {}",
        i.candela_multiplier, i.ballast_factor, i.input_watts, i.units
    );
    println!("  peak        {:.1} cd", i.max_candela_cd);
    println!(
        "  flux        {:.2} lm (trapezoid integration){}",
        i.flux_lm,
        i.declared_lm
            .map(|d| format!(", declared {d:.1} lm"))
            .unwrap_or_default()
    );
    for l in &i.lint {
        println!("  lint        {l}");
    }
    Ok(())
}
