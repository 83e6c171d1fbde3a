//! `waverad report sampling`: variance and time of uniform, cosine-weighted and wavelet
//! sampling for a shiny plastic BRDF, and of photon emission from an IES EDF against uniform
//! sphere sampling.

use std::path::PathBuf;

use anyhow::Context;
use glam::DVec3;
use rand::{RngExt, SeedableRng};
use waverad::quantity::pipeline::{
    CompressionTarget, build_analytic_brdf, compress_to, default_settings,
};
use waverad::sampling::report::{StrategyRow, trees_by_level, variance_study};
use waverad::sampling::{Fallback, luminance};
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::Mode;
use waverad::wavelet::octa::Domain;

/// Options of `waverad report sampling`.
#[derive(clap::Args, Debug)]
pub struct SamplingArgs {
    /// The BRDF (analytic specification).
    #[arg(long, default_value = "plastic:color=0.5:ks=0.5:n=200")]
    brdf: String,
    /// An IES file for the photon-emission study (default: skipped when none is given and
    /// none is found in ../shared/data/ies).
    #[arg(long)]
    ies: Option<PathBuf>,
    /// Samples per estimate.
    #[arg(value_parser = crate::cli::args::usize_in(1, crate::cli::args::MAX_COUNT), long, default_value_t = 10_000)]
    samples: usize,
    /// Estimates per strategy.
    #[arg(value_parser = crate::cli::args::usize_in(2, 1_000_000), long, default_value_t = 100)]
    runs: usize,
    /// Seed of the random incidence and of the samplers.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory (sampling.md, sampling.csv).
    #[arg(long)]
    out: PathBuf,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Report {
    brdf: String,
    theta_i_deg: f64,
    phi_i_deg: f64,
    brdf_rows: Vec<StrategyRow>,
    ies: Option<String>,
    emission_rows: Vec<StrategyRow>,
}

fn table(title: &str, rows: &[StrategyRow], reference: &str) -> String {
    let mut s = format!(
        "{title}\n\n| strategy | mean | variance | variance / {reference} | ms per estimate | samples/s (draw) |\n|---|---:|---:|---:|---:|---:|\n"
    );
    for r in rows {
        s.push_str(&format!(
            "| {} | {:.6} | {:.3e} | {:.4} | {:.3} | {:.3e} |\n",
            r.strategy,
            r.mean,
            r.variance,
            r.variance_ratio,
            r.secs_per_run * 1e3,
            r.samples_per_sec
        ));
    }
    s
}

pub fn run(a: SamplingArgs) -> anyhow::Result<()> {
    let grid = WavelengthGrid::VISIBLE_80;
    // A random incidence (seeded).
    let mut rng = rand_pcg::Pcg64::seed_from_u64(a.seed);
    let mut next = || rng.random::<f64>();
    let (ti, pi) = ((next() * 80.0).to_radians(), next() * std::f64::consts::TAU);
    let wi = DVec3::new(ti.sin() * pi.cos(), ti.sin() * pi.sin(), ti.cos());
    let b = build_analytic_brdf(&a.brdf, grid, 4, 4, "auto", Mode::Periodization)?;
    let c = compress_to(
        &b.table,
        &b.transformed,
        &default_settings(3),
        Some(b.plan.clone()),
        CompressionTarget::Ratio(20.0),
    );
    let mesh = c.meshes[1].clone();
    let lum = luminance(&c.slice(Some(wi)), Some(grid));
    let weights: Vec<f64> = lum
        .iter()
        .zip(&mesh.projected)
        .map(|(l, p)| l * p)
        .collect();
    let trees = trees_by_level(&mesh, &weights, Fallback::Cosine, 0.05);
    // The integrand: the compressed BRDF's luminance at (ωi, ω), under unit radiance.
    let f = |d: DVec3| mesh.locate(d).map_or(0.0, |t| lum[t.index as usize]);
    let brdf_rows = variance_study(
        &f,
        Domain::Hemisphere,
        true,
        &trees,
        a.samples,
        a.runs,
        a.seed,
    );
    let ies = a.ies.clone().or_else(|| {
        let p = PathBuf::from(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../shared/data/ies/erco_33519000_37x73_2002.ies"
        ));
        p.exists().then_some(p)
    });
    let mut emission_rows = Vec::new();
    if let Some(path) = &ies {
        let edf = crate::cli::luminaire::load_edf(path, "D65", 4, grid, 0)?;
        let m = edf.table.meshes[0].clone();
        let lum: Vec<f64> = luminance(&edf.table.leaves.concat(), Some(grid));
        let w: Vec<f64> = lum.iter().zip(m.leaf_areas()).map(|(l, a)| l * a).collect();
        let trees = trees_by_level(&m, &w, Fallback::Uniform, 0.05);
        let f = |d: DVec3| m.locate(d).map_or(0.0, |t| lum[t.index as usize]);
        emission_rows =
            variance_study(&f, Domain::Sphere, false, &trees, a.samples, a.runs, a.seed);
    }
    let r = Report {
        brdf: a.brdf.clone(),
        theta_i_deg: ti.to_degrees(),
        phi_i_deg: pi.to_degrees(),
        brdf_rows,
        ies: ies.as_ref().map(|p| p.display().to_string()),
        emission_rows,
    };
    let mut md = table(
        &format!(
            "Reflected radiance of `{}` (level 4 × 4, 20:1) under unit radiance at θi = {:.1}°, φi = {:.1}°: {} samples per estimate, {} estimates.",
            r.brdf, r.theta_i_deg, r.phi_i_deg, a.samples, a.runs
        ),
        &r.brdf_rows,
        "cosine",
    );
    if let Some(p) = &r.ies {
        md.push('\n');
        md.push_str(&table(&format!("Emitted luminous power of `{p}` (D65, level 4): photon emission by EDF tree vs uniform sphere."), &r.emission_rows, "uniform"));
    } else {
        md.push_str("\nPhoton emission study skipped: no IES file given (--ies) and ../shared/data is absent.\n");
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    waverad::io::write_atomic(&a.out.join("sampling.md"), md.as_bytes())?;
    let mut csv =
        String::from("study,strategy,mean,variance,variance_ratio,secs_per_run,samples_per_sec\n");
    for (study, rows) in [("brdf", &r.brdf_rows), ("emission", &r.emission_rows)] {
        for x in rows {
            csv.push_str(&format!(
                "{study},{},{},{},{},{},{}\n",
                x.strategy, x.mean, x.variance, x.variance_ratio, x.secs_per_run, x.samples_per_sec
            ));
        }
    }
    waverad::io::write_atomic(&a.out.join("sampling.csv"), csv.as_bytes())?;
    if a.json {
        return crate::cli::print_json(&r);
    }
    print!("{md}");
    Ok(())
}
