//! `waverad export`: interoperable text forms of an asset. Spectra as CSV or `.spd`; phase
//! functions as the `values` list of Mitsuba 3's `tabphase` (regularly spaced in μ from −1
//! to 1, μ = 1 forward, the convention waverad's phase tables share; a μ-only spectral one at
//! `--lambda`) or as CSV (`mu,value`, or `mu` and one column per wavelength);
//! EDF and BRDF slices (at `--wi`) as CSV, one row per finest-level triangle with its centroid
//! direction and the reconstructed values; an EDF as an IES LM-63-2019 file at the angles of
//! its source IES file.

use std::fmt::Write;
use std::path::PathBuf;

use anyhow::{Context, bail};
use glam::DVec3;
use waverad::quantity::asset::{self, Asset};

/// Output formats.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated values.
    Csv,
    /// `wavelength value` pairs (spectra).
    Spd,
    /// Mitsuba 3 `tabphase` (phase functions).
    Tabphase,
    /// IES LM-63-2019 (EDFs), at the angles of the source IES file.
    Ies,
}

/// Options of `waverad export`.
#[derive(clap::Args, Debug)]
pub struct ExportArgs {
    /// A waverad asset.
    asset: PathBuf,
    /// Output format.
    #[arg(long, value_enum)]
    format: Format,
    /// Outer direction THETA,PHI (degrees) of a BRDF slice.
    #[arg(long, value_parser = crate::cli::quantity::parse_angles_arg)]
    wi: Option<DVec3>,
    /// Table points for `tabphase` and phase CSV.
    #[arg(value_parser = crate::cli::args::usize_in(2, 1_000_000), long, default_value_t = 181)]
    samples: usize,
    /// The wavelength (nm, the nearest grid sample) of a spectral phase function's tabphase.
    #[arg(value_parser = crate::cli::args::positive, long)]
    lambda: Option<f64>,
    /// The IES file whose angles an EDF is written at (default: the asset's source, as its
    /// header names it).
    #[arg(long)]
    source: Option<PathBuf>,
    /// Output file.
    #[arg(short = 'o', long)]
    output: PathBuf,
}

/// An EDF asset as an LM-63-2019 file at the angles of its source IES file (absolute
/// photometry: candela from the compressed spectra by K_m Σ I_e V Δλ).
fn ies_text(
    c: &waverad::quantity::directional::Compressed<Vec<f64>>,
    header: &asset::Header,
    asset_path: &std::path::Path,
    source: Option<&std::path::Path>,
) -> anyhow::Result<String> {
    use waverad::io::ies::{IesOut, write_lm63_2019};
    let grid = header
        .grid
        .context("an EDF asset without a wavelength grid")?;
    let src = source.map_or_else(|| PathBuf::from(&header.metadata.source), PathBuf::from);
    let (ies, _) =
        waverad::io::ies::read(&src, &waverad::io::Limits::default()).with_context(|| {
            format!(
                "the source IES file gives the angles to write at; give --source FILE.ies \
                 (the asset names {})",
                header.metadata.source
            )
        })?;
    let table = waverad::quantity::edf::candela_at_source_angles(c, grid, &ies);
    let mut keywords: Vec<(String, String)> = ies
        .keywords
        .iter()
        .filter(|k| !k.key.is_empty() && !k.key.eq_ignore_ascii_case("OTHER"))
        .map(|k| (k.key.clone(), k.value.replace('\n', " ")))
        .collect();
    let stats = header.stats.as_ref();
    keywords.push((
        "OTHER".into(),
        format!(
            "Written by waverad {} from the compressed EDF {} ({}; source {})",
            env!("CARGO_PKG_VERSION"),
            asset_path.display(),
            stats.map_or_else(String::new, |s| format!(
                "ratio {:.1}:1, e(L2) {:.3} %",
                s.ratio, s.e_l2_percent
            )),
            src.display()
        ),
    ));
    Ok(write_lm63_2019(&IesOut::like(&ies, table, keywords)))
}

/// The Mitsuba 3 `tabphase` element of `(μ, p)` pairs regularly spaced from −1 to 1. Its
/// regular grid in μ resolves a forward lobe only with enough `--samples` (the lobe of a
/// droplet of size parameter x is ~1/x² wide in μ).
fn tabphase(vals: &[(f64, f64)], source: &str, at: &str) -> String {
    let list = vals
        .iter()
        .map(|(_, p)| format!("{p:.9e}"))
        .collect::<Vec<_>>()
        .join(", ");
    format!(
        "<!-- Mitsuba 3 tabphase from {source}{at} ({} points, mu = -1..1, mu = 1 forward) -->\n\
         <phase type=\"tabphase\">\n    <string name=\"values\" value=\"{list}\"/>\n</phase>\n",
        vals.len()
    )
}

fn angles(d: DVec3) -> (f64, f64) {
    (
        d.z.clamp(-1.0, 1.0).acos().to_degrees(),
        d.y.atan2(d.x).to_degrees().rem_euclid(360.0),
    )
}

pub fn run(a: ExportArgs) -> anyhow::Result<()> {
    let (header, asset) = asset::read(&a.asset, &waverad::io::Limits::for_assets())?;
    let mut out = String::new();
    match (&asset, a.format) {
        (Asset::Spectrum(s), Format::Csv | Format::Spd) => {
            let sp = waverad::spectrum::Spectrum::new(s.grid, s.reconstruct());
            out = if a.format == Format::Csv {
                waverad::spectrum::file::to_csv(&[("value", &sp)])
            } else {
                waverad::spectrum::file::to_spd(&sp)
            };
        }
        (Asset::Mono(c), Format::Tabphase | Format::Csv)
            if header.kind == waverad::quantity::asset::AssetKind::Phase =>
        {
            if a.samples < 2 {
                bail!("--samples must be at least 2");
            }
            let mut sc = c.scratch();
            let mut v = [0.0];
            let vals: Vec<(f64, f64)> = (0..a.samples)
                .map(|i| {
                    let mu = -1.0 + 2.0 * i as f64 / (a.samples - 1) as f64;
                    let wo = DVec3::new((1.0 - mu * mu).max(0.0).sqrt(), 0.0, mu);
                    c.eval_with_scratch(&[DVec3::Z, wo], &mut v, &mut sc);
                    (mu, v[0])
                })
                .collect();
            if a.format == Format::Tabphase {
                out = tabphase(&vals, &a.asset.display().to_string(), "");
            } else {
                out.push_str("mu,value\n");
                for (mu, p) in vals {
                    let _ = writeln!(out, "{mu},{p}");
                }
            }
        }
        (Asset::PhaseMu(c), Format::Tabphase | Format::Csv) => {
            let mus: Vec<f64> = (0..a.samples)
                .map(|i| -1.0 + 2.0 * i as f64 / (a.samples - 1) as f64)
                .collect();
            let spectra: Vec<Vec<f64>> = mus.iter().map(|&mu| c.eval(mu)).collect();
            if a.format == Format::Tabphase {
                // Mitsuba's tabphase has no wavelength dependence: one wavelength of the grid.
                let l = a
                    .lambda
                    .context("a spectral phase function exports to tabphase at one --lambda NM")?;
                let g = c.grid;
                let (lo, hi) = (g.start_nm, g.wavelength(g.len - 1));
                if !(l >= lo - 0.5 * g.step_nm && l <= hi + 0.5 * g.step_nm) {
                    bail!("--lambda {l}: outside the asset's grid {lo}…{hi} nm");
                }
                let j = (((l - lo) / g.step_nm).round().max(0.0) as usize).min(g.len - 1);
                let vals: Vec<(f64, f64)> = mus
                    .iter()
                    .zip(&spectra)
                    .map(|(&mu, s)| (mu, s[j]))
                    .collect();
                out = tabphase(
                    &vals,
                    &a.asset.display().to_string(),
                    &format!(" at {} nm", g.wavelength(j)),
                );
            } else {
                out.push_str("mu");
                for j in 0..c.grid.len {
                    let _ = write!(out, ",{}", c.grid.wavelength(j));
                }
                out.push('\n');
                for (mu, sp) in mus.iter().zip(&spectra) {
                    let _ = write!(out, "{mu}");
                    for v in sp {
                        let _ = write!(out, ",{v}");
                    }
                    out.push('\n');
                }
            }
        }
        (Asset::Spectral(c), Format::Ies)
            if header.kind == waverad::quantity::asset::AssetKind::Edf =>
        {
            out = ies_text(c, &header, &a.asset, a.source.as_deref())?;
        }
        (Asset::Spectral(c), Format::Csv) => {
            let outer = match header.directional.len() {
                1 => None,
                _ => Some(a.wi.context("a BRDF slice needs --wi THETA,PHI")?),
            };
            let slice = c.slice(outer);
            let m = c.value_len();
            let mesh = c.meshes.last().expect("a mesh");
            let g = header.grid.context("the asset has no wavelength grid")?;
            out.push_str("theta_deg,phi_deg,solid_angle_sr");
            for i in 0..g.len {
                let _ = write!(out, ",{}", g.wavelength(i));
            }
            out.push('\n');
            for (t, (tri, area)) in mesh
                .leaf_triangles()
                .iter()
                .zip(mesh.leaf_areas())
                .enumerate()
            {
                let (th, ph) = angles(tri.centroid());
                let _ = write!(out, "{th:.4},{ph:.4},{area:.6e}");
                for v in &slice[t * m..(t + 1) * m] {
                    let _ = write!(out, ",{v:.6e}");
                }
                out.push('\n');
            }
        }
        _ => bail!(
            "{}: a {} asset cannot be exported as {:?} (spectra: csv, spd; phase: tabphase, csv; EDF: csv, ies; BRDF: csv)",
            a.asset.display(),
            header.kind,
            a.format
        ),
    }
    waverad::io::write_atomic(&a.output, out.as_bytes())
        .with_context(|| format!("writing {}", a.output.display()))?;
    println!("written {}", a.output.display());
    Ok(())
}
