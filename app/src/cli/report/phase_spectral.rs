//! `waverad report phase-spectral`: spectral Mie phase functions of isotropic media (fog,
//! cloud, or any `smie:` specification) in the μ-only form (1D angular space × spectral
//! space, `waverad::quantity::phase_mu`): ratio against e(L1) and e(L2), overall and per
//! wavelength, with the time to solve, tabulate and compress.

use std::path::PathBuf;
use std::time::Instant;

use waverad::phase::SpectralMie;
use waverad::quantity::phase_mu::{self, MuTable};
use waverad::quantity::pipeline::named_spectral_plan;
use waverad::spectrum::WavelengthGrid;
use waverad::wavelet::Mode;
use waverad::wavelet::line::LineSpace;

/// Options of `waverad report phase-spectral`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Media: `fog`, `cloud` or `smie:material=water:median=2um:sigma=0.3` (see
    /// `SpectralMie::parse`).
    #[arg(default_values_t = ["fog".to_string(), "cloud".to_string()])]
    media: Vec<String>,
    /// Wavelength grid.
    #[arg(long, default_value = "380:780:10", value_parser = crate::cli::args::grid())]
    grid: WavelengthGrid,
    /// Angular level J: 2^J cells uniform in θ.
    #[arg(value_parser = crate::cli::args::usize_in(1, 14), long, default_value_t = 10)]
    angle_level: usize,
    /// Basis of the angular space.
    #[arg(long, default_value = "db2")]
    angle_basis: String,
    /// Extension mode of the angular space (periodization: with an orthogonal basis the
    /// weighted space is orthonormal over the sphere).
    #[arg(long, default_value = "periodization", value_parser = crate::cli::parse_mode)]
    angle_mode: Mode,
    /// Transform the cell averages p̄ without the √ΔΩ weight (for comparison; DESIGN §3.3).
    #[arg(long)]
    angle_unweighted: bool,
    /// Basis of the spectral space.
    #[arg(long, default_value = "db2")]
    spectral_basis: String,
    /// Extension mode of the spectral space.
    #[arg(long, default_value = "symmetric", value_parser = crate::cli::parse_mode)]
    spectral_mode: Mode,
    /// Thresholds: `global` (one threshold on the spectral coefficients of every angular
    /// coefficient: L2-optimal when both spaces are orthonormal) or `generic` (angular space
    /// first, then each kept coefficient's spectrum).
    #[arg(long, default_value = "global", value_parser = ["generic", "global"])]
    thresholds: String,
    /// Non-adaptive inner thresholds (ε·D, D the range of the whole function, instead of
    /// ε·d, d the range of each kept coefficient function).
    #[arg(long)]
    no_adaptive: bool,
    /// Target ratios.
    #[arg(value_parser = crate::cli::args::ratio, long, value_delimiter = ',', default_value = "2,4,8,16,32,64,128")]
    ratios: Vec<f64>,
    /// Output directory (phase_spectral.md, phase_spectral.csv with the overall errors,
    /// phase_spectral_per_wavelength.csv).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print `{"rows": [...], "per_wavelength": [...], "media": [...]}` as JSON instead of
    /// the tables (`media`: each medium's mean cross sections per particle and asymmetry g at
    /// every grid wavelength, from which a medium's σ follow for a number density).
    #[arg(long)]
    json: bool,
}

/// One compression of one medium.
#[derive(serde::Serialize, Clone, Debug)]
pub struct Row {
    pub medium: String,
    pub target_ratio: f64,
    pub ratio: f64,
    pub kept: usize,
    pub bytes: usize,
    pub e_l1_percent: f64,
    pub e_l2_percent: f64,
    /// Smallest, median and largest per-wavelength e(L2).
    pub e_l2_min_percent: f64,
    pub e_l2_median_percent: f64,
    pub e_l2_max_percent: f64,
    pub compress_secs: f64,
}

/// A medium's mean cross sections per particle (µm²) and asymmetry at every grid
/// wavelength: σ_s = N⟨C_sca⟩ and σ_a = N⟨C_abs⟩ for N particles per unit volume, as the
/// renderer computes them (tools/mitsuba/scene.py translates a scene's `particles` from them).
#[derive(serde::Serialize, Clone, Debug)]
pub struct CrossSections {
    pub medium: String,
    pub lambda_nm: Vec<f64>,
    pub c_sca_um2: Vec<f64>,
    pub c_abs_um2: Vec<f64>,
    pub g: Vec<f64>,
}

/// The per-wavelength errors of one compression.
#[derive(serde::Serialize, Clone, Debug)]
pub struct WavelengthRow {
    pub medium: String,
    pub target_ratio: f64,
    pub lambda_nm: f64,
    pub e_l1_percent: f64,
    pub e_l2_percent: f64,
}

/// `waverad report phase-spectral`.
pub fn run(a: Args) -> anyhow::Result<()> {
    let space = if a.angle_unweighted {
        LineSpace::unweighted(a.angle_level, &a.angle_basis, a.angle_mode)?
    } else {
        LineSpace::new(a.angle_level, &a.angle_basis, a.angle_mode)?
    };
    let plan = named_spectral_plan(&a.spectral_basis, a.spectral_mode, a.grid.len, None)?;
    let mut md = format!(
        "Spectral phase functions, μ-only form: {} cells uniform in θ ({} {}, {} coefficients) × \
         {} wavelengths on {} ({}); {} thresholds; ratio = (cells × wavelengths) / kept; \
         errors against the cell averages, solid-angle weighted, clamp included (DESIGN §3.5).\n",
        space.cells(),
        a.angle_basis,
        a.angle_mode.name(),
        space.coeff_len(),
        a.grid.len,
        a.grid,
        plan.describe(),
        match (a.thresholds.as_str(), a.no_adaptive) {
            ("global", _) => "global",
            (_, true) => "non-adaptive generic",
            _ => "adaptive generic",
        },
    );
    let mut settings = phase_mu::default_settings();
    settings.adaptive = !a.no_adaptive;
    if a.thresholds == "global" {
        settings.mode = waverad::wavelet::nested::ThresholdMode::Global;
    }
    let mut rows = Vec::new();
    let mut per_wl = Vec::new();
    let mut media = Vec::new();
    for spec in &a.media {
        let mie = SpectralMie::parse(spec).map_err(|e| anyhow::anyhow!("medium `{spec}`: {e}"))?;
        mie.validate()
            .map_err(|e| anyhow::anyhow!("medium `{spec}`: {e}"))?;
        let t0 = Instant::now();
        let solved = mie.solve(a.grid)?;
        let solve_secs = t0.elapsed().as_secs_f64();
        media.push(CrossSections {
            medium: spec.clone(),
            lambda_nm: solved.iter().map(|s| s.lambda_nm).collect(),
            c_sca_um2: solved.iter().map(|s| s.c_sca_um2).collect(),
            c_abs_um2: solved.iter().map(|s| s.c_abs_um2()).collect(),
            g: solved.iter().map(|s| s.g).collect(),
        });
        let t1 = Instant::now();
        let table = MuTable::from_mie(&space, a.grid, &solved);
        let tab_secs = t1.elapsed().as_secs_f64();
        let integrals = table.integrals(&space);
        let worst = integrals
            .iter()
            .map(|v| (v - 1.0).abs())
            .fold(0.0, f64::max);
        let (g_lo, g_hi) = solved
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                (lo.min(s.g), hi.max(s.g))
            });
        let terms = solved.iter().map(|s| s.max_terms()).max().unwrap_or(0);
        let t2 = Instant::now();
        let q = phase_mu::transform(&table, &space);
        let transform_secs = t2.elapsed().as_secs_f64();
        md.push_str(&format!(
            "\n**{spec}**: {}. Solved at {} wavelengths in {solve_secs:.2} s (up to {terms} series terms), \
             tabulated in {tab_secs:.2} s, transformed in {transform_secs:.3} s; g from {g_lo:.4} to {g_hi:.4}; \
             |2π∫p dμ − 1| ≤ {worst:.1e} over the cells; ⟨C_sca⟩ at {} nm = {:.3} µm².\n\n\
             | target | ratio | kept | bytes | e(L1) % | e(L2) % | e(L2) per λ: min | median | max | s |\n\
             |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
            mie.describe(),
            a.grid.len,
            solved[solved.len() / 2].lambda_nm,
            solved[solved.len() / 2].c_sca_um2,
        ));
        for &r in &a.ratios {
            let c = phase_mu::compress_to_ratio(&table, &q, &plan, &settings, r);
            let mut per: Vec<f64> = c.per_wavelength.iter().map(|e| e.e_l2_percent).collect();
            per.sort_by(f64::total_cmp);
            let row = Row {
                medium: spec.clone(),
                target_ratio: r,
                ratio: c.stats.ratio,
                kept: c.stats.kept,
                bytes: c.stats.bytes,
                e_l1_percent: c.stats.e_l1_percent,
                e_l2_percent: c.stats.e_l2_percent,
                e_l2_min_percent: per[0],
                e_l2_median_percent: per[per.len() / 2],
                e_l2_max_percent: per[per.len() - 1],
                compress_secs: c.stats.analysis_secs,
            };
            md.push_str(&format!(
                "| {r} | {:.2} | {} | {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |\n",
                row.ratio,
                row.kept,
                row.bytes,
                row.e_l1_percent,
                row.e_l2_percent,
                row.e_l2_min_percent,
                row.e_l2_median_percent,
                row.e_l2_max_percent,
                row.compress_secs
            ));
            for (j, e) in c.per_wavelength.iter().enumerate() {
                per_wl.push(WavelengthRow {
                    medium: spec.clone(),
                    target_ratio: r,
                    lambda_nm: a.grid.wavelength(j),
                    e_l1_percent: e.e_l1_percent,
                    e_l2_percent: e.e_l2_percent,
                });
            }
            rows.push(row);
        }
    }
    if let Some(out) = &a.out {
        std::fs::create_dir_all(out)?;
        let mut csv = String::from(
            "medium,target_ratio,ratio,kept,bytes,e_l1_percent,e_l2_percent,e_l2_min_percent,e_l2_median_percent,e_l2_max_percent,compress_secs\n",
        );
        for r in &rows {
            csv.push_str(&format!(
                "\"{}\",{},{},{},{},{},{},{},{},{},{}\n",
                r.medium,
                r.target_ratio,
                r.ratio,
                r.kept,
                r.bytes,
                r.e_l1_percent,
                r.e_l2_percent,
                r.e_l2_min_percent,
                r.e_l2_median_percent,
                r.e_l2_max_percent,
                r.compress_secs
            ));
        }
        let mut wl = String::from("medium,target_ratio,lambda_nm,e_l1_percent,e_l2_percent\n");
        for r in &per_wl {
            wl.push_str(&format!(
                "\"{}\",{},{},{},{}\n",
                r.medium, r.target_ratio, r.lambda_nm, r.e_l1_percent, r.e_l2_percent
            ));
        }
        waverad::io::write_atomic(&out.join("phase_spectral.md"), md.as_bytes())?;
        waverad::io::write_atomic(&out.join("phase_spectral.csv"), csv.as_bytes())?;
        waverad::io::write_atomic(
            &out.join("phase_spectral_per_wavelength.csv"),
            wl.as_bytes(),
        )?;
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "rows": rows,
                "per_wavelength": per_wl,
                "media": media,
            }))?
        );
    } else {
        print!("{md}");
    }
    Ok(())
}
