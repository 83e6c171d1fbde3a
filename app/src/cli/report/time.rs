//! `waverad report time`: error against run time for each quantity and setting, with the
//! Pareto front, beside the peers measured in the same run where they are installed
//! (PyWavelets for spectra, a spherical-harmonics projection through pyshtools for
//! directional data, Mitsuba for renders). Writes `time.md`, `points.csv`, `points.json`,
//! `sampling.csv` and plots (PNG and SVG) under `--out`.
//!
//! The sweeps and the front are `waverad::tradeoff`; the peers are the scripts under
//! `tools/peers/`, which read the data this command exports (`peer_spectra.json`,
//! `sh_<name>.csv`) and answer with points of the same shape (JSON).

use std::collections::BTreeMap;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::process::Command;

use anyhow::{Context, bail};
use glam::DVec3;
use indicatif::ProgressBar;
use waverad::brdf::AnalyticBrdf;
use waverad::io::Limits;
use waverad::quantity::directional::{QuantityKind, Tabulated, transform};
use waverad::quantity::input::Input;
use waverad::quantity::pipeline::{CompressionTarget, compress_to, default_settings};
use waverad::quantity::sources::directional_from_fn;
use waverad::quantity::spectrum::SpectrumKind;
use waverad::sampling::report::{trees_by_level, variance_study};
use waverad::sampling::{Fallback, luminance};
use waverad::spectrum::WavelengthGrid;
use waverad::spectrum::load::load_spectrum;
use waverad::tradeoff::{
    DirectionalSweep, ErrorAxis, QuantityClass, RenderStats, SamplingPoint, SpectrumSetting,
    TimeAxis, TradeoffPoint, Variant, XyzSpec, pareto_front, pareto_points, sampling_points,
    sweep_directional, sweep_spectrum, time_to_de,
};
use waverad::wavelet::octa::Domain;
use waverad::wavelet::{Mode, Planner};

use super::plot::{self, Chart, Series};

/// Options of `waverad report time`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Inputs: spectra (`cie:NAME`, `cc:PATCH`, `.csv`/`.spd` files), BRDFs (analytic
    /// specifications, `.bsdf`, MERL `.binary`), phase functions (`hg:g=0.8` …) and
    /// luminaires (`.ies`); `spectrum=`, `brdf=`, `phase=` or `edf=` before an input says
    /// what it is. Default: CIE D65, A, F11 and four ColorChecker patches, `ggx:gold:alpha=0.2`,
    /// `hg:g=0.8` and the shipped demo luminaire.
    pub inputs: Vec<String>,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Target ratios of the directional quantities.
    #[arg(value_parser = crate::cli::args::ratio, long, value_delimiter = ',', default_value = "4,8,16,32,64")]
    pub ratios: Vec<f64>,
    /// Target ratios of the spectra (80 samples: keep 40, 20, 10, 8, 5, 4).
    #[arg(value_parser = crate::cli::args::ratio, long, value_delimiter = ',', default_value = "2,4,8,10,16,20")]
    pub spectrum_ratios: Vec<f64>,
    /// Spectral bases swept (periodization, at each of --spectral-levels), besides `auto`.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "haar,db4,sym6,bior4.4,cdf9/7"
    )]
    pub bases: Vec<String>,
    /// Decomposition levels of the named spectral bases.
    #[arg(value_parser = crate::cli::args::usize_in(1, 32), long, value_delimiter = ',', default_value = "2,3")]
    pub spectral_levels: Vec<usize>,
    /// Subdivision levels of the directional quantities (each directional space).
    #[arg(value_parser = crate::cli::args::usize_in(0, crate::cli::args::MAX_LEVEL), long, value_delimiter = ',', default_value = "3")]
    pub levels: Vec<usize>,
    /// Subdivision level of the monochrome functions compared with spherical harmonics.
    #[arg(value_parser = crate::cli::args::usize_in(0, 64), long, default_value_t = 5)]
    pub sh_level: usize,
    /// Ratios of the spherical-harmonics comparison.
    #[arg(value_parser = crate::cli::args::ratio, long, value_delimiter = ',', default_value = "4,8,16,32,64,128")]
    pub sh_ratios: Vec<f64>,
    /// Wavelength grid, START:END:STEP nm.
    #[arg(long, default_value = "380:775:5", value_parser = crate::cli::args::grid())]
    pub grid: WavelengthGrid,
    /// Evaluations timed per directional point (DESIGN §3.5: at least 10⁶).
    #[arg(value_parser = crate::cli::args::usize_in(1, crate::cli::args::MAX_COUNT), long, default_value_t = 1_000_000)]
    pub timing_evals: usize,
    /// Samples per estimate of the sampling study.
    #[arg(value_parser = crate::cli::args::usize_in(1, crate::cli::args::MAX_COUNT), long, default_value_t = 10_000)]
    pub sampling_samples: usize,
    /// Estimates per strategy of the sampling study.
    #[arg(value_parser = crate::cli::args::usize_in(2, 1_000_000), long, default_value_t = 50)]
    pub sampling_runs: usize,
    /// Render figures (boxed: they are seldom given).
    #[command(flatten)]
    pub render: Box<RenderOptions>,
    /// The peers.
    #[command(flatten)]
    pub peers: Box<PeerOptions>,
    /// Skip the plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Print the points as JSON on stdout.
    #[arg(long)]
    pub json: bool,
}

/// The render options of `waverad report time`.
#[derive(clap::Args, Debug)]
pub struct RenderOptions {
    /// Render statistics files (`waverad render … --stats-json S.json`) to read.
    #[arg(long)]
    pub render_stats: Vec<PathBuf>,
    /// A scene to render here (with --reference) for the render-time figures.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// The converged reference image (EXR) of --scene.
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// Samples per pixel of the render of --scene.
    #[arg(value_parser = crate::cli::args::usize_in(1, 1 << 20), long, default_value_t = 64)]
    pub spp: usize,
    /// The mean ΔE2000 a render must reach.
    #[arg(value_parser = crate::cli::args::positive, long, default_value_t = 1.0)]
    pub target_de: f64,
}

/// The peer options of `waverad report time`.
#[derive(clap::Args, Debug)]
pub struct PeerOptions {
    /// Skip the peers (PyWavelets, spherical harmonics, Mitsuba).
    #[arg(long)]
    pub no_peers: bool,
    /// Python interpreter for the peers.
    #[arg(long, default_value = "python3")]
    pub python: String,
    /// Folder of the peer scripts.
    #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../tools/peers"))]
    pub peers_dir: PathBuf,
}

/// An input of the report (`Input::parse`, the core's one parser); assets are refused, since
/// the report compresses each quantity from its source.
fn classify(s: &str) -> anyhow::Result<Input> {
    match Input::parse(s)? {
        Input::Asset(p) => bail!(
            "{}: the report compresses quantities from their sources; give the source, not an asset",
            p.display()
        ),
        i => Ok(i),
    }
}

fn default_inputs() -> Vec<String> {
    [
        "cie:D65",
        "cie:A",
        "cie:F11",
        "cc:dark skin",
        "cc:blue sky",
        "cc:foliage",
        "cc:red",
        "ggx:gold:alpha=0.2",
        "hg:g=0.8",
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../assets/luminaires/waverad_downlight.ies"
        ),
    ]
    .map(String::from)
    .to_vec()
}

/// A line of the report about something not measured, printed and kept for time.md.
struct Notes(Vec<String>);

impl Notes {
    fn add(&mut self, s: String) {
        eprintln!("{s}");
        self.0.push(s);
    }
}

/// Short name for file names.
pub(super) fn slug(s: &str) -> String {
    let name = Path::new(s)
        .file_stem()
        .filter(|_| s.contains('/'))
        .map_or_else(|| s.to_string(), |n| n.to_string_lossy().into_owned());
    let mut out = String::new();
    for c in name.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.truncate(48);
    out.trim_matches('_').to_string()
}

/// A monochrome function of one direction on the sphere, for the SH comparison.
struct MonoFn {
    name: String,
    table: Tabulated<f64>,
}

fn mono_table<F: Fn(DVec3) -> f64 + Sync>(level: usize, f: F) -> Tabulated<f64> {
    let t = directional_from_fn(QuantityKind::Edf, Domain::Sphere, level, 3, |d| vec![f(d)]);
    Tabulated {
        kind: QuantityKind::Edf,
        meshes: t.meshes,
        leaves: t.leaves.into_iter().map(|v| v[0]).collect(),
    }
}

/// The tilted direction θ = `theta_deg`, φ = 0.
pub(super) fn tilted(theta_deg: f64) -> DVec3 {
    let t = theta_deg.to_radians();
    DVec3::new(t.sin(), 0.0, t.cos())
}

/// Runs a peer script; `Ok(None)` (with a note) when Python or its packages are absent.
fn run_peer(
    a: &Args,
    script: &str,
    args: &[String],
    out: &Path,
    what: &str,
    notes: &mut Notes,
) -> Option<Vec<TradeoffPoint>> {
    let path = a.peers.peers_dir.join(script);
    if !path.exists() {
        notes.add(format!(
            "{what}: not measured: {} does not exist",
            path.display()
        ));
        return None;
    }
    let r = Command::new(&a.peers.python).arg(&path).args(args).output();
    let r = match r {
        Ok(r) => r,
        Err(e) => {
            notes.add(format!(
                "{what}: not measured: cannot run {}: {e}",
                a.peers.python
            ));
            return None;
        }
    };
    if !r.status.success() {
        let msg = String::from_utf8_lossy(&r.stderr);
        let last = msg.lines().last().unwrap_or("").trim().to_string();
        notes.add(format!(
            "{what}: not measured: {script} exited with {} ({last})",
            r.status
        ));
        return None;
    }
    let text = match std::fs::read_to_string(out) {
        Ok(t) => t,
        Err(e) => {
            notes.add(format!(
                "{what}: not measured: {} unreadable: {e}",
                out.display()
            ));
            return None;
        }
    };
    match serde_json::from_str::<Vec<TradeoffPoint>>(&text) {
        Ok(p) => Some(p),
        Err(e) => {
            notes.add(format!(
                "{what}: not measured: {} is not a list of points: {e}",
                out.display()
            ));
            None
        }
    }
}

/// Everything the report measured.
#[derive(serde::Serialize, Default)]
struct Report {
    points: Vec<TradeoffPoint>,
    sampling: Vec<SamplingPoint>,
    renders: Vec<RenderFigures>,
    notes: Vec<String>,
}

/// One render statistics file read.
#[derive(serde::Serialize)]
struct RenderFigures {
    source: String,
    target_de2000: f64,
    seconds_to_target: Option<f64>,
    stats: RenderStats,
}

fn list(v: &[f64]) -> String {
    v.iter()
        .map(|r| r.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

fn spectra_section(
    a: &Args,
    specs: &[String],
    notes: &mut Notes,
    bar: &ProgressBar,
) -> anyhow::Result<Vec<TradeoffPoint>> {
    let planner = Planner::new();
    let mut settings = vec![SpectrumSetting::auto()];
    for b in &a.bases {
        for &l in &a.spectral_levels {
            settings.push(SpectrumSetting::periodized(b, l));
        }
    }
    let mut points = Vec::new();
    let mut export = Vec::new();
    for spec in specs {
        bar.set_message(format!("spectrum {spec}"));
        let (name, s) = load_spectrum(spec, a.grid, &Limits::default())
            .with_context(|| format!("loading {spec}"))?;
        let kind = SpectrumKind::guess(&s.values);
        points.extend(sweep_spectrum(
            &planner,
            spec,
            &s,
            kind,
            &a.spectrum_ratios,
            &settings,
        )?);
        export.push(serde_json::json!({"input": spec, "name": name, "values": s.values}));
        bar.inc(1);
    }
    if a.peers.no_peers || specs.is_empty() {
        return Ok(points);
    }
    bar.set_message("PyWavelets on the same spectra");
    let input = a.out.join("peer_spectra.json");
    waverad::io::write_atomic(
        &input,
        serde_json::to_string(&serde_json::json!({
            "grid": a.grid.to_string(), "spectra": export
        }))?
        .as_bytes(),
    )?;
    let out = a.out.join("peer_pywavelets.json");
    // PyWavelets has every basis here but CDF 9/7 (its bior4.4 has other taps' scaling).
    let bases: Vec<String> = a.bases.iter().filter(|b| *b != "cdf9/7").cloned().collect();
    let args = vec![
        "--input".into(),
        input.display().to_string(),
        "--ratios".into(),
        list(&a.spectrum_ratios),
        "--bases".into(),
        bases.join(","),
        "--levels".into(),
        a.spectral_levels
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(","),
        "--out".into(),
        out.display().to_string(),
    ];
    if let Some(p) = run_peer(a, "pywt_spectra.py", &args, &out, "PyWavelets", notes) {
        points.extend(p);
    }
    Ok(points)
}

fn directional_section(
    a: &Args,
    inputs: &[Input],
    bar: &ProgressBar,
) -> anyhow::Result<Vec<TradeoffPoint>> {
    let sweep = DirectionalSweep {
        ratios: a.ratios.clone(),
        variants: Variant::standard(),
        timing_evals: a.timing_evals,
    };
    let mut points = Vec::new();
    let tick = |p: &TradeoffPoint| {
        bar.set_message(format!("{} {}:1 {}", p.input, p.target_ratio, p.setting));
        bar.inc(1);
        ControlFlow::Continue(())
    };
    for input in inputs {
        for &level in &a.levels {
            match input {
                Input::Brdf(spec) => {
                    bar.set_message(format!("tabulating {spec} at level {level}"));
                    let b = crate::cli::quantity::build_brdf(
                        spec,
                        a.grid,
                        level,
                        level,
                        "auto",
                        Mode::Periodization,
                    )?;
                    let xyz = XyzSpec {
                        grid: a.grid,
                        kind: SpectrumKind::Reflectance,
                    };
                    points.extend(sweep_directional(
                        QuantityClass::Brdf,
                        spec,
                        &b.table,
                        &b.transformed,
                        Some(b.plan.clone()),
                        Some(xyz),
                        &sweep,
                        tick,
                    ));
                }
                Input::Phase(spec) => {
                    bar.set_message(format!("tabulating {spec} at level {level}"));
                    let b = crate::cli::quantity::build_phase_fn(spec, level)?;
                    points.extend(sweep_directional(
                        QuantityClass::Phase,
                        spec,
                        &b.table,
                        &b.transformed,
                        None,
                        None,
                        &sweep,
                        tick,
                    ));
                }
                Input::Edf(path) => {
                    bar.set_message(format!("tabulating {} at level {level}", path.display()));
                    let e = crate::cli::luminaire::load_edf(path, "D65", level, a.grid, 0)?;
                    let xyz = XyzSpec {
                        grid: a.grid,
                        kind: SpectrumKind::Emitter,
                    };
                    let name = format!("{} (D65)", e.name);
                    points.extend(sweep_directional(
                        QuantityClass::Edf,
                        &name,
                        &e.table,
                        &e.transformed,
                        Some(e.plan.clone()),
                        Some(xyz),
                        &sweep,
                        tick,
                    ));
                }
                // Spectra are swept on their own; assets were refused by `classify`.
                Input::Spectrum(_) | Input::Asset(_) => {}
            }
        }
    }
    Ok(points)
}

/// The monochrome functions of the SH comparison: each luminaire's candela distribution, each
/// analytic BRDF's luminance lobe at θi = 45° (zero below the horizon), each phase function
/// about a direction at θ = 30°.
fn mono_functions(a: &Args, inputs: &[Input]) -> anyhow::Result<Vec<MonoFn>> {
    let mut out = Vec::new();
    for input in inputs {
        match input {
            Input::Edf(path) => {
                let (ies, _) = waverad::io::ies::read(path, &Limits::default())?;
                let name = path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                out.push(MonoFn {
                    name: format!("{name} candela"),
                    table: mono_table(a.sh_level, |d| ies.candela(d)),
                });
            }
            Input::Brdf(spec) => {
                let Ok(model) = AnalyticBrdf::parse(spec, a.grid) else {
                    continue; // measured files: the spectral sweep covers them
                };
                let wi = tilted(45.0);
                let grid = a.grid;
                out.push(MonoFn {
                    name: format!("{spec} luminance lobe θi=45°"),
                    table: mono_table(a.sh_level, |d| {
                        if d.z <= 0.0 {
                            return 0.0;
                        }
                        let mut s = vec![0.0; grid.len];
                        model.eval(wi, d, &mut s);
                        luminance(&s, Some(grid))[0]
                    }),
                });
            }
            Input::Phase(spec) => {
                let p = waverad::phase::PhaseFunction::parse(spec)?;
                let axis = tilted(30.0);
                out.push(MonoFn {
                    name: format!("{spec} about θ=30°"),
                    table: mono_table(a.sh_level, |d| p.eval(d.dot(axis).clamp(-1.0, 1.0))),
                });
            }
            Input::Spectrum(_) | Input::Asset(_) => {}
        }
    }
    Ok(out)
}

fn sh_section(
    a: &Args,
    inputs: &[Input],
    notes: &mut Notes,
    bar: &ProgressBar,
) -> anyhow::Result<Vec<TradeoffPoint>> {
    let sweep = DirectionalSweep {
        ratios: a.sh_ratios.clone(),
        variants: vec![Variant {
            adaptive: false,
            mode: waverad::wavelet::nested::ThresholdMode::Generic,
        }],
        timing_evals: a.timing_evals,
    };
    let mut points = Vec::new();
    for f in mono_functions(a, inputs)? {
        bar.set_message(format!("{} (SH comparison)", f.name));
        let tr = transform(&f.table);
        let ours = sweep_directional(
            QuantityClass::Directional,
            &f.name,
            &f.table,
            &tr,
            None,
            None,
            &sweep,
            |_| ControlFlow::Continue(()),
        );
        if !a.peers.no_peers {
            // The same data for the peer: one row per finest triangle.
            let mut csv = String::from("x,y,z,solid_angle_sr,value\n");
            let mesh = &f.table.meshes[0];
            for ((t, w), v) in mesh
                .leaf_triangles()
                .iter()
                .zip(mesh.leaf_areas())
                .zip(&f.table.leaves)
            {
                let c = t.centroid();
                csv.push_str(&format!("{},{},{},{w},{v}\n", c.x, c.y, c.z));
            }
            let data = a.out.join(format!("sh_{}.csv", slug(&f.name)));
            waverad::io::write_atomic(&data, csv.as_bytes())?;
            let out = a.out.join(format!("peer_sh_{}.json", slug(&f.name)));
            let kept: Vec<String> = ours.iter().map(|p| p.kept.to_string()).collect();
            let args = vec![
                "--input".into(),
                data.display().to_string(),
                "--name".into(),
                f.name.clone(),
                "--kept".into(),
                kept.join(","),
                "--out".into(),
                out.display().to_string(),
            ];
            if let Some(p) = run_peer(
                a,
                "sh_projection.py",
                &args,
                &out,
                "spherical harmonics (pyshtools)",
                notes,
            ) {
                points.extend(p);
            }
        }
        points.extend(ours);
        bar.inc(1);
    }
    Ok(points)
}

fn sampling_section(a: &Args, inputs: &[Input]) -> anyhow::Result<Vec<SamplingPoint>> {
    let mut out = Vec::new();
    let level = a.levels.iter().copied().max().unwrap_or(3);
    if let Some(Input::Brdf(spec)) = inputs.iter().find(|i| matches!(i, Input::Brdf(_))) {
        let b = crate::cli::quantity::build_brdf(
            spec,
            a.grid,
            level,
            level,
            "auto",
            Mode::Periodization,
        )?;
        let c = compress_to(
            &b.table,
            &b.transformed,
            &default_settings(3),
            Some(b.plan.clone()),
            CompressionTarget::Ratio(20.0),
        );
        let wi = tilted(45.0);
        let mesh = c.meshes[1].clone();
        let lum = luminance(&c.slice(Some(wi)), Some(a.grid));
        let w: Vec<f64> = lum
            .iter()
            .zip(&mesh.projected)
            .map(|(l, p)| l * p)
            .collect();
        let trees = trees_by_level(&mesh, &w, Fallback::Cosine, 0.05);
        let f = |d: DVec3| mesh.locate(d).map_or(0.0, |t| lum[t.index as usize]);
        let rows = variance_study(
            &f,
            Domain::Hemisphere,
            true,
            &trees,
            a.sampling_samples,
            a.sampling_runs,
            1,
        );
        out.extend(sampling_points(
            &format!("brdf {spec} 20:1, θi=45°"),
            &rows,
            a.sampling_samples,
        ));
    }
    if let Some(Input::Edf(path)) = inputs.iter().find(|i| matches!(i, Input::Edf(_))) {
        let e = crate::cli::luminaire::load_edf(path, "D65", level, a.grid, 0)?;
        let m = e.table.meshes[0].clone();
        let lum = luminance(&e.table.leaves.concat(), Some(a.grid));
        let w: Vec<f64> = lum.iter().zip(m.leaf_areas()).map(|(l, s)| l * s).collect();
        let trees = trees_by_level(&m, &w, Fallback::Uniform, 0.05);
        let f = |d: DVec3| m.locate(d).map_or(0.0, |t| lum[t.index as usize]);
        let rows = variance_study(
            &f,
            Domain::Sphere,
            false,
            &trees,
            a.sampling_samples,
            a.sampling_runs,
            1,
        );
        out.extend(sampling_points(
            &format!("emission {}", e.name),
            &rows,
            a.sampling_samples,
        ));
    }
    Ok(out)
}

/// Whether this binary's `render` writes `--stats-json` (the renderer is being written).
fn render_supports_stats() -> Result<(), String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let help = Command::new(&exe)
        .args(["render", "--help"])
        .output()
        .map_err(|e| e.to_string())?;
    let text = String::from_utf8_lossy(&help.stdout);
    if text.contains("--stats-json") {
        Ok(())
    } else {
        Err("`waverad render` has no --stats-json yet".into())
    }
}

fn render_section(a: &Args, notes: &mut Notes) -> anyhow::Result<Vec<RenderFigures>> {
    let mut files = a.render.render_stats.clone();
    if let Some(scene) = &a.render.scene {
        match (render_supports_stats(), &a.render.reference) {
            (Err(why), _) => notes.add(format!("render: not measured: {why}")),
            (Ok(()), None) => notes
                .add("render: not measured: --scene needs --reference REF.exr for ΔE2000".into()),
            (Ok(()), Some(r)) => {
                let exe = std::env::current_exe()?;
                for (file, extra) in [
                    ("render_stats.json", vec![]),
                    (
                        "photon_stats.json",
                        vec!["--integrator", "photon", "--photon-ratio", "0,90,95"],
                    ),
                ] {
                    let s = a.out.join(file);
                    // Run in the output folder: the renderer writes its images beside it.
                    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
                    let s = abs(&s);
                    let st = Command::new(&exe)
                        .current_dir(&a.out)
                        .arg("render")
                        .arg(abs(scene))
                        .args(["--spp", &a.render.spp.to_string(), "--reference"])
                        .arg(abs(r))
                        .arg("--stats-json")
                        .arg(&s)
                        .args(extra)
                        .status()?;
                    if st.success() {
                        files.push(s);
                    } else {
                        notes.add(format!(
                            "render: not measured: waverad render exited with {st}"
                        ));
                    }
                }
            }
        }
    } else if files.is_empty() {
        notes.add(format!(
            "render: not measured: no --scene (with --reference) or --render-stats given{}",
            render_supports_stats()
                .err()
                .map(|w| format!("; {w}"))
                .unwrap_or_default()
        ));
    }
    let mut out = Vec::new();
    for f in files {
        let text =
            std::fs::read_to_string(&f).with_context(|| format!("reading {}", f.display()))?;
        let stats: RenderStats = serde_json::from_str(&text).with_context(|| {
            format!(
                "{}: expected {{\"passes\": [{{elapsed_s, spp, mean_de2000}}], \"photon\": [...]}}",
                f.display()
            )
        })?;
        out.push(RenderFigures {
            source: f.display().to_string(),
            target_de2000: a.render.target_de,
            seconds_to_target: time_to_de(&stats.passes, a.render.target_de),
            stats,
        });
    }
    if a.peers.no_peers {
        return Ok(out);
    }
    let compare = a.peers.peers_dir.join("../mitsuba/compare.py");
    match &a.render.scene {
        None => notes.add("Mitsuba: not measured: no --scene given".into()),
        Some(scene) if compare.exists() => {
            let r = Command::new(&a.peers.python)
                .arg(&compare)
                .arg("--scene")
                .arg(scene)
                .args(["--spp", &a.render.spp.to_string()])
                .output();
            match r {
                Ok(r) if r.status.success() => {
                    let text = String::from_utf8_lossy(&r.stdout).into_owned();
                    notes.add(format!(
                        "Mitsuba (tools/mitsuba/compare.py):\n{}",
                        text.trim()
                    ));
                }
                Ok(r) => notes.add(format!(
                    "Mitsuba: not measured: compare.py exited with {}: {}",
                    r.status,
                    String::from_utf8_lossy(&r.stderr)
                        .lines()
                        .last()
                        .unwrap_or("")
                )),
                Err(e) => notes.add(format!("Mitsuba: not measured: {e}")),
            }
        }
        Some(_) => notes.add(format!(
            "Mitsuba: not measured: {} does not exist",
            compare.display()
        )),
    }
    Ok(out)
}

/// The group a point is plotted in: spectra share one chart (means over the spectra),
/// directional points one chart per input.
fn chart_key(p: &TradeoffPoint) -> String {
    match p.quantity {
        QuantityClass::Spectrum => "spectra".into(),
        q => format!("{}_{}", q.name(), slug(&p.input)),
    }
}

/// A series label: the method and the setting without what varies per input.
fn series_key(p: &TradeoffPoint) -> String {
    let setting = p.setting.split(" (").next().unwrap_or(&p.setting);
    if p.method == "waverad" {
        setting.to_string()
    } else {
        format!("{} {setting}", p.method)
    }
}

/// Spectra: the mean of each figure over the spectra, per (series, target ratio).
fn mean_over_spectra(points: &[TradeoffPoint]) -> Vec<TradeoffPoint> {
    let mut groups: BTreeMap<(String, String), Vec<&TradeoffPoint>> = BTreeMap::new();
    for p in points
        .iter()
        .filter(|p| p.quantity == QuantityClass::Spectrum)
    {
        groups
            .entry((series_key(p), format!("{:012.4}", p.target_ratio)))
            .or_default()
            .push(p);
    }
    groups
        .into_values()
        .map(|g| {
            let n = g.len() as f64;
            let mean = |f: &dyn Fn(&TradeoffPoint) -> f64| g.iter().map(|p| f(p)).sum::<f64>() / n;
            let xyz: Vec<f64> = g.iter().filter_map(|p| p.xyz_error_percent).collect();
            TradeoffPoint {
                quantity: QuantityClass::Spectrum,
                input: format!("mean of {} spectra", g.len()),
                method: g[0].method.clone(),
                setting: series_key(g[0])
                    .trim_start_matches(&format!("{} ", g[0].method))
                    .to_string(),
                target_ratio: g[0].target_ratio,
                ratio: mean(&|p| p.ratio),
                kept: g[0].kept,
                bytes: None,
                e_l1_percent: mean(&|p| p.e_l1_percent),
                e_l2_percent: mean(&|p| p.e_l2_percent),
                xyz_error_percent: (xyz.len() == g.len()).then(|| xyz.iter().sum::<f64>() / n),
                analysis_secs: mean(&|p| p.analysis_secs),
                eval_us: mean(&|p| p.eval_us),
            }
        })
        .collect()
}

fn chart_of(title: String, points: &[TradeoffPoint], x: TimeAxis, y: ErrorAxis) -> Chart {
    let mut by: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for p in points {
        by.entry(series_key(p))
            .or_default()
            .push((p.time(x), p.error(y)));
    }
    let front = pareto_points(points, x, y)
        .into_iter()
        .map(|i| (points[i].time(x), points[i].error(y)))
        .collect();
    Chart {
        title,
        x_label: x.label().into(),
        y_label: y.label().into(),
        series: by
            .into_iter()
            .map(|(label, points)| Series { label, points })
            .collect(),
        front,
    }
}

/// The kept-count chart of an SH comparison (error against coefficients).
fn kept_chart(title: String, points: &[TradeoffPoint]) -> Chart {
    let mut by: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for p in points {
        by.entry(p.method.clone())
            .or_default()
            .push((p.kept as f64, p.e_l2_percent));
    }
    let c: Vec<[f64; 2]> = points
        .iter()
        .map(|p| [p.kept as f64, p.e_l2_percent])
        .collect();
    Chart {
        title,
        x_label: "coefficients kept".into(),
        y_label: "e(L2) (%)".into(),
        series: by
            .into_iter()
            .map(|(label, points)| Series { label, points })
            .collect(),
        front: pareto_front(&c)
            .into_iter()
            .map(|i| (c[i][0], c[i][1]))
            .collect(),
    }
}

/// A target ratio: as given when whole, else two decimals.
fn fmt_ratio(r: f64) -> String {
    if r.fract() == 0.0 {
        format!("{r}")
    } else {
        format!("{r:.2}")
    }
}

fn fmt_opt(v: Option<f64>) -> String {
    v.map_or_else(|| "–".into(), |x| format!("{x:.3}"))
}

fn point_table(title: &str, points: &[TradeoffPoint]) -> String {
    let f_eval = pareto_points(points, TimeAxis::EvalUs, ErrorAxis::L2);
    let f_an = pareto_points(points, TimeAxis::AnalysisSecs, ErrorAxis::L2);
    let mut s = format!(
        "### {title}\n\n| method | setting | target | ratio | kept | e(L1) % | e(L2) % | XYZ % | analysis s | eval µs | front (eval, analysis) |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---|\n"
    );
    for (i, p) in points.iter().enumerate() {
        let mark = |f: &[usize]| if f.contains(&i) { "●" } else { "·" };
        s.push_str(&format!(
            "| {} | {} | {} | {:.2} | {} | {:.4} | {:.4} | {} | {:.3e} | {:.3} | {} {} |\n",
            p.method,
            p.setting,
            fmt_ratio(p.target_ratio),
            p.ratio,
            p.kept,
            p.e_l1_percent,
            p.e_l2_percent,
            fmt_opt(p.xyz_error_percent),
            p.analysis_secs,
            p.eval_us,
            mark(&f_eval),
            mark(&f_an)
        ));
    }
    s.push('\n');
    s
}

fn points_csv(points: &[TradeoffPoint]) -> String {
    // Fronts within each (quantity, input) group, on e(L2) against each time.
    let mut groups: BTreeMap<(String, String), Vec<usize>> = BTreeMap::new();
    for (i, p) in points.iter().enumerate() {
        groups
            .entry((p.quantity.name().into(), p.input.clone()))
            .or_default()
            .push(i);
    }
    let mut on = vec![[false; 2]; points.len()];
    for idx in groups.values() {
        let sub: Vec<TradeoffPoint> = idx.iter().map(|&i| points[i].clone()).collect();
        for (k, t) in [TimeAxis::EvalUs, TimeAxis::AnalysisSecs]
            .into_iter()
            .enumerate()
        {
            for j in pareto_points(&sub, t, ErrorAxis::L2) {
                on[idx[j]][k] = true;
            }
        }
    }
    let mut s = String::from(
        "quantity,input,method,setting,target_ratio,ratio,kept,bytes,e_l1_percent,e_l2_percent,xyz_error_percent,analysis_secs,eval_us,front_eval_l2,front_analysis_l2\n",
    );
    for (p, f) in points.iter().zip(&on) {
        s.push_str(&format!(
            "{},\"{}\",{},\"{}\",{},{},{},{},{},{},{},{},{},{},{}\n",
            p.quantity.name(),
            p.input.replace('"', "'"),
            p.method,
            p.setting.replace('"', "'"),
            p.target_ratio,
            p.ratio,
            p.kept,
            p.bytes.map(|b| b.to_string()).unwrap_or_default(),
            p.e_l1_percent,
            p.e_l2_percent,
            p.xyz_error_percent
                .map(|b| b.to_string())
                .unwrap_or_default(),
            p.analysis_secs,
            p.eval_us,
            f[0],
            f[1]
        ));
    }
    s
}

pub fn run(a: Args) -> anyhow::Result<()> {
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let raw = if a.inputs.is_empty() {
        default_inputs()
    } else {
        a.inputs.clone()
    };
    let inputs: Vec<Input> = raw
        .iter()
        .map(|s| classify(s))
        .collect::<anyhow::Result<_>>()?;
    let spectra: Vec<String> = inputs
        .iter()
        .filter_map(|i| match i {
            Input::Spectrum(s) => Some(s.clone()),
            _ => None,
        })
        .collect();
    let n_dir = inputs.len() - spectra.len();
    let total = spectra.len() + n_dir * a.levels.len() * a.ratios.len() * 3 + n_dir;
    let bar = crate::cli::progress_bar(total);
    let mut notes = Notes(Vec::new());
    let mut rep = Report::default();
    rep.points
        .extend(spectra_section(&a, &spectra, &mut notes, &bar)?);
    rep.points.extend(directional_section(&a, &inputs, &bar)?);
    rep.points
        .extend(sh_section(&a, &inputs, &mut notes, &bar)?);
    bar.set_message("sampling study");
    rep.sampling = sampling_section(&a, &inputs)?;
    bar.finish_and_clear();
    rep.renders = render_section(&a, &mut notes)?;
    rep.notes = notes.0;

    // Tables.
    let mut md = format!(
        "# Error against run time\n\nGrid {} ({} samples); directional levels {:?}; {} evaluations per timing (DESIGN §3.5: mean reconstruction time of one spectrum at a random direction (pair)); analysis = basis search and thresholding (spectra), threshold search and compression (directional, not the transform). ● marks the Pareto front of e(L2) against evaluation time and against analysis time.\n\n",
        a.grid, a.grid.len, a.levels, a.timing_evals
    );
    let spectra_mean = mean_over_spectra(&rep.points);
    if !spectra_mean.is_empty() {
        md.push_str(&point_table(
            "Spectra (means over the spectra; every spectrum in points.csv)",
            &spectra_mean,
        ));
    }
    let mut charts: Vec<(String, Chart)> = Vec::new();
    let mut groups: BTreeMap<String, Vec<TradeoffPoint>> = BTreeMap::new();
    for p in rep
        .points
        .iter()
        .filter(|p| p.quantity != QuantityClass::Spectrum)
    {
        groups.entry(chart_key(p)).or_default().push(p.clone());
    }
    if !spectra_mean.is_empty() {
        charts.push((
            "spectra_eval".into(),
            chart_of(
                "Spectra: e(L2) against reconstruction time (means)".into(),
                &spectra_mean,
                TimeAxis::EvalUs,
                ErrorAxis::L2,
            ),
        ));
        charts.push((
            "spectra_analysis".into(),
            chart_of(
                "Spectra: e(L2) against analysis time (means)".into(),
                &spectra_mean,
                TimeAxis::AnalysisSecs,
                ErrorAxis::L2,
            ),
        ));
    }
    for (key, pts) in &groups {
        let title = format!("{} {}", pts[0].quantity.name(), pts[0].input);
        md.push_str(&point_table(&title, pts));
        if pts[0].quantity == QuantityClass::Directional {
            charts.push((
                format!("{key}_kept"),
                kept_chart(format!("{title}: e(L2) against coefficients"), pts),
            ));
        }
        charts.push((
            format!("{key}_eval"),
            chart_of(
                format!("{title}: e(L2) against evaluation time"),
                pts,
                TimeAxis::EvalUs,
                ErrorAxis::L2,
            ),
        ));
        charts.push((
            format!("{key}_analysis"),
            chart_of(
                format!("{title}: e(L2) against analysis time"),
                pts,
                TimeAxis::AnalysisSecs,
                ErrorAxis::L2,
            ),
        ));
    }
    if !rep.sampling.is_empty() {
        md.push_str("### Sampling (relative standard deviation of one estimate against its time)\n\n| study | strategy | samples | rel. σ % | ms per estimate | samples/s (draw) | front |\n|---|---|---:|---:|---:|---:|---|\n");
        let mut by_study: BTreeMap<String, Vec<&SamplingPoint>> = BTreeMap::new();
        for p in &rep.sampling {
            by_study.entry(p.study.clone()).or_default().push(p);
        }
        for (study, pts) in &by_study {
            let c: Vec<[f64; 2]> = pts
                .iter()
                .map(|p| [p.secs_per_estimate, p.rel_std_percent])
                .collect();
            let front = pareto_front(&c);
            for (i, p) in pts.iter().enumerate() {
                md.push_str(&format!(
                    "| {} | {} | {} | {:.4} | {:.3} | {:.3e} | {} |\n",
                    p.study,
                    p.strategy,
                    p.samples,
                    p.rel_std_percent,
                    p.secs_per_estimate * 1e3,
                    p.samples_per_sec,
                    if front.contains(&i) { "●" } else { "·" }
                ));
            }
            charts.push((
                format!("sampling_{}", slug(study)),
                Chart {
                    title: format!("Sampling, {study}"),
                    x_label: "time per estimate (s)".into(),
                    y_label: "relative σ of one estimate (%)".into(),
                    series: pts
                        .iter()
                        .map(|p| Series {
                            label: p.strategy.clone(),
                            points: vec![(p.secs_per_estimate, p.rel_std_percent)],
                        })
                        .collect(),
                    front: front.iter().map(|&i| (c[i][0], c[i][1])).collect(),
                },
            ));
        }
        md.push('\n');
    }
    for r in &rep.renders {
        md.push_str(&format!(
            "### Render {}\n\nTime to mean ΔE2000 ≤ {}: {}; paths/s {}.\n\n",
            r.source,
            r.target_de2000,
            r.seconds_to_target
                .map_or_else(|| "not reached".into(), |s| format!("{s:.2} s")),
            fmt_opt(r.stats.paths_per_second)
        ));
        if !r.stats.passes.is_empty() {
            md.push_str("| elapsed s | spp | mean ΔE2000 |\n|---:|---:|---:|\n");
            for p in &r.stats.passes {
                md.push_str(&format!(
                    "| {:.3} | {} | {:.4} |\n",
                    p.elapsed_s, p.spp, p.mean_de2000
                ));
            }
            let c: Vec<(f64, f64)> = r
                .stats
                .passes
                .iter()
                .map(|p| (p.elapsed_s, p.mean_de2000))
                .collect();
            charts.push((
                format!("render_{}", slug(&r.source)),
                Chart {
                    title: format!("Render {}: ΔE2000 against time", r.source),
                    x_label: "render time (s)".into(),
                    y_label: "mean ΔE2000".into(),
                    series: vec![Series {
                        label: "waverad passes".into(),
                        points: c.clone(),
                    }],
                    front: c,
                },
            ));
        }
        if !r.stats.photon.is_empty() {
            md.push_str("\n| photon compression % | memory bytes | gather s | mean ΔE2000 | max ΔE2000 |\n|---:|---:|---:|---:|---:|\n");
            for p in &r.stats.photon {
                md.push_str(&format!(
                    "| {} | {} | {:.4} | {:.4} | {:.3} |\n",
                    p.ratio_percent, p.memory_bytes, p.gather_seconds, p.mean_de2000, p.max_de2000
                ));
            }
        }
        md.push('\n');
    }
    if !rep.notes.is_empty() {
        md.push_str("### Not measured\n\n");
        for n in &rep.notes {
            md.push_str(&format!("- {}\n", n.replace('\n', "\n  ")));
        }
    }
    // Plots.
    if !a.no_plots {
        let mut font_note = None;
        for (name, chart) in &charts {
            let written = plot::write(chart, &a.out.join(name))?;
            if let Some(n) = written {
                font_note.get_or_insert(n);
            }
        }
        if let Some(n) = font_note {
            eprintln!("{n}");
            md.push_str(&format!("\nNote: {n}\n"));
        }
        md.push_str(&format!(
            "\nPlots (PNG and SVG): {}\n",
            charts
                .iter()
                .map(|(n, _)| format!("`{n}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    waverad::io::write_atomic(&a.out.join("time.md"), md.as_bytes())?;
    waverad::io::write_atomic(
        &a.out.join("points.csv"),
        points_csv(&rep.points).as_bytes(),
    )?;
    waverad::io::write_atomic(
        &a.out.join("points.json"),
        serde_json::to_string_pretty(&rep)?.as_bytes(),
    )?;
    let mut scsv =
        String::from("study,strategy,samples,rel_std_percent,secs_per_estimate,samples_per_sec\n");
    for p in &rep.sampling {
        scsv.push_str(&format!(
            "\"{}\",{},{},{},{},{}\n",
            p.study,
            p.strategy,
            p.samples,
            p.rel_std_percent,
            p.secs_per_estimate,
            p.samples_per_sec
        ));
    }
    waverad::io::write_atomic(&a.out.join("sampling.csv"), scsv.as_bytes())?;
    if a.json {
        return crate::cli::print_json(&rep);
    }
    print!("{md}");
    eprintln!("written {}", a.out.join("time.md").display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inputs_are_classified_by_the_core_and_assets_refused() {
        assert_eq!(
            classify("brdf=table.csv").unwrap(),
            Input::Brdf("table.csv".into())
        );
        let e = classify("a.wvr").unwrap_err().to_string();
        assert!(e.contains("a.wvr") && e.contains("not an asset"), "{e}");
        let e = classify("nonsense").unwrap_err().to_string();
        assert!(e.contains("'nonsense'") && e.contains("brdf="), "{e}");
    }

    #[derive(clap::Parser)]
    struct Cli {
        #[command(flatten)]
        a: Args,
    }

    /// A tiny run end to end (no peers): every file is written, and the fronts in points.csv
    /// are those of the points beside them.
    #[test]
    fn tiny_report_writes_consistent_tables() {
        use clap::Parser;
        let dir = std::env::temp_dir().join(format!("waverad-report-time-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let cli = Cli::parse_from([
            "t",
            "cie:D65",
            "hg:g=0.5",
            "--levels",
            "1",
            "--sh-level",
            "2",
            "--ratios",
            "4,16",
            "--sh-ratios",
            "4",
            "--spectrum-ratios",
            "4,8",
            "--bases",
            "haar",
            "--spectral-levels",
            "2",
            "--timing-evals",
            "1000",
            "--sampling-runs",
            "3",
            "--sampling-samples",
            "100",
            "--no-peers",
            "--out",
            dir.to_str().unwrap(),
        ]);
        run(cli.a).unwrap();
        for f in ["time.md", "points.csv", "points.json", "sampling.csv"] {
            assert!(dir.join(f).exists(), "{f} missing");
        }
        let rep: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("points.json")).unwrap())
                .unwrap();
        let points: Vec<TradeoffPoint> = serde_json::from_value(rep["points"].clone()).unwrap();
        // Spectra: auto + haar L2 at 2 ratios; phase: 3 variants × 2 ratios; SH sweep: 1.
        assert_eq!(points.len(), 4 + 6 + 1);
        let csv = std::fs::read_to_string(dir.join("points.csv")).unwrap();
        let rows: Vec<&str> = csv.lines().skip(1).collect();
        assert_eq!(rows.len(), points.len());
        let phase: Vec<TradeoffPoint> = points
            .iter()
            .filter(|p| p.quantity == QuantityClass::Phase)
            .cloned()
            .collect();
        let front = pareto_points(&phase, TimeAxis::EvalUs, ErrorAxis::L2);
        let flagged: Vec<usize> = rows
            .iter()
            .filter(|r| r.starts_with("phase,"))
            .enumerate()
            .filter(|(_, r)| r.split(',').nth_back(1) == Some("true"))
            .map(|(i, _)| i)
            .collect();
        assert_eq!(flagged, front);
        let md = std::fs::read_to_string(dir.join("time.md")).unwrap();
        assert!(md.contains("### phase hg:g=0.5") && md.contains("render: not measured"));
        assert!(dir.join("phase_hg_g_0_5_eval.png").exists());
        assert!(dir.join("phase_hg_g_0_5_eval.svg").exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
