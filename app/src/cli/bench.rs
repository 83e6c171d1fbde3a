//! `waverad bench dwt`: the throughput figure that `tools/bench_vs_pywt.py` compares with
//! PyWavelets (one thread, the same work: decomposition + reconstruction of a batch of
//! spectra).

use std::time::Instant;

use waverad::wavelet::{Mode, Planner};

/// `waverad bench …`
#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Decompose and reconstruct a batch of spectra, single-threaded; prints spectra per second.
    Dwt(DwtArgs),
    /// Read (from the page cache) and fully validate and decode an asset; prints MB/s.
    Read(ReadArgs),
    /// Every speed figure against its peer or target, as a ratio (the targets of the earlier issues, PyWavelets, Mitsuba).
    All(all::AllArgs),
}

/// Options of `waverad bench read`.
#[derive(clap::Args, Debug)]
pub struct ReadArgs {
    /// A waverad asset.
    asset: std::path::PathBuf,
    /// Repetitions (the best is reported).
    #[arg(value_parser = crate::cli::args::usize_in(1, 1_000_000), long, default_value_t = 10)]
    repeat: usize,
}

fn read(a: ReadArgs) -> anyhow::Result<()> {
    let size = std::fs::metadata(&a.asset)?.len() as f64;
    let _ = waverad::quantity::asset::read(&a.asset, &waverad::io::Limits::for_assets())?; // warm the page cache
    let (mut best_read, mut best_all) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..a.repeat.max(1) {
        let t = Instant::now();
        let bytes = std::fs::read(&a.asset)?;
        let t_read = t.elapsed().as_secs_f64();
        let asset = waverad::quantity::asset::decode(&bytes, &a.asset.display().to_string())?;
        std::hint::black_box(&asset);
        best_read = best_read.min(t_read);
        best_all = best_all.min(t.elapsed().as_secs_f64());
    }
    println!(
        "{}: {:.1} MB; read {:.0} MB/s; read + checksum + validate + decode {:.0} MB/s",
        a.asset.display(),
        size / 1e6,
        size / 1e6 / best_read,
        size / 1e6 / best_all
    );
    Ok(())
}

/// Options of `waverad bench dwt`.
#[derive(clap::Args, Debug)]
pub struct DwtArgs {
    /// Bases, comma separated.
    #[arg(long, value_delimiter = ',', default_value = "haar,db4,bior4.4,cdf9/7")]
    bases: Vec<String>,
    /// Boundary mode.
    #[arg(long, value_parser = crate::cli::parse_mode, default_value = "periodization")]
    mode: Mode,
    /// Decomposition level.
    #[arg(value_parser = crate::cli::args::usize_in(0, 64), long, default_value_t = 3)]
    level: usize,
    /// Samples per spectrum.
    #[arg(value_parser = crate::cli::args::usize_in(1, 65_535), long, default_value_t = 80)]
    samples: usize,
    /// Spectra per batch (their product with --samples is at most 10⁹ values).
    #[arg(value_parser = crate::cli::args::usize_in(1, 10_000_000), long, default_value_t = 100_000)]
    count: usize,
    /// Repetitions (the best is reported).
    #[arg(value_parser = crate::cli::args::usize_in(1, 1_000_000), long, default_value_t = 5)]
    repeat: usize,
    /// Print JSON.
    #[arg(long)]
    json: bool,
}

#[derive(serde::Serialize)]
struct Figure {
    basis: String,
    mode: Mode,
    level: usize,
    samples: usize,
    count: usize,
    best_secs: f64,
    spectra_per_sec: f64,
}

/// Seeded uniform [0, 1) data: `count` spectra of `samples` values.
fn bench_data(count: usize, samples: usize) -> Vec<f64> {
    let mut state: u64 = 12345;
    (0..count * samples)
        .map(|_| {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}

/// Single-thread dec+rec of every spectrum of `data` with one basis, best of `repeat`.
fn dwt_figure(
    planner: &Planner,
    name: &str,
    mode: Mode,
    level: usize,
    samples: usize,
    data: &[f64],
    repeat: usize,
) -> anyhow::Result<Figure> {
    let plan = planner.plan(name, mode, samples, level)?;
    let mut coeffs = vec![0.0; plan.coeff_len()];
    let mut out = vec![0.0; samples];
    let mut scratch = vec![0.0; plan.scratch_len()];
    let mut best = f64::INFINITY;
    for _ in 0..repeat.max(1) {
        let t = Instant::now();
        for x in data.chunks_exact(samples) {
            plan.analyze_with_scratch(x, &mut coeffs, &mut scratch);
            plan.synthesize_with_scratch(&coeffs, &mut out, &mut scratch);
            std::hint::black_box(&out);
        }
        best = best.min(t.elapsed().as_secs_f64());
    }
    let count = data.len() / samples;
    Ok(Figure {
        basis: name.to_string(),
        mode,
        level,
        samples,
        count,
        best_secs: best,
        spectra_per_sec: count as f64 / best,
    })
}

fn dwt(a: DwtArgs) -> anyhow::Result<()> {
    let planner = Planner::new();
    let data = bench_data(a.count, a.samples);
    let mut figures = Vec::new();
    for name in &a.bases {
        figures.push(dwt_figure(
            &planner, name, a.mode, a.level, a.samples, &data, a.repeat,
        )?);
    }
    if a.json {
        return crate::cli::print_json(&figures);
    }
    for f in &figures {
        println!(
            "{:<8} {} L{}: {} x {} samples in {:.4} s = {:.3e} spectra/s (dec+rec, one thread)",
            f.basis, f.mode, f.level, f.count, f.samples, f.best_secs, f.spectra_per_sec
        );
    }
    Ok(())
}

pub fn run(c: Command) -> anyhow::Result<()> {
    match c {
        Command::Dwt(a) => dwt(a),
        Command::Read(a) => read(a),
        Command::All(a) => all::run(a),
    }
}

/// `waverad bench all`: every speed figure against its peer (measured in the same run where
/// installed) or against the target of the earlier issues, as a ratio.
mod all {
    use std::path::PathBuf;
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    use anyhow::Context;
    use glam::DVec3;
    use waverad::quantity::dense::{DenseTable, EvalTiming, EvalWhat, time_against_dense};
    use waverad::quantity::directional::{index_for, ratio_from_index, rethreshold};
    use waverad::quantity::pipeline::{
        CompressionTarget, compress_to, default_settings, time_eval_us,
    };
    use waverad::quantity::spectrum::{BasisSpec, SpectrumKind, compress_spectrum};
    use waverad::sampling::{brdf_tree, edf_tree};
    use waverad::spectrum::WavelengthGrid;
    use waverad::spectrum::load::load_spectrum;
    use waverad::wavelet::compress::Target;
    use waverad::wavelet::{Mode, Planner};

    /// Options of `waverad bench all`.
    #[derive(clap::Args, Debug)]
    pub struct AllArgs {
        /// The BRDF of the evaluation, transform, sampling and decode figures.
        #[arg(long, default_value = "ggx:gold:alpha=0.2")]
        brdf: String,
        /// Its subdivision level (each hemisphere; the targets are stated at 4).
        #[arg(value_parser = crate::cli::args::usize_in(0, crate::cli::args::MAX_LEVEL), long, default_value_t = 4)]
        level: usize,
        /// The luminaire of the EDF figure (default: the shipped demo luminaire).
        #[arg(long)]
        ies: Option<PathBuf>,
        /// Compression ratio of the evaluated quantities (20:1 = 95 % compressed).
        #[arg(value_parser = crate::cli::args::ratio, long, default_value_t = 20.0)]
        ratio: f64,
        /// Evaluations per timing (DESIGN §3.5: at least 10⁶).
        #[arg(value_parser = crate::cli::args::usize_in(1, crate::cli::args::MAX_COUNT), long, default_value_t = 1_000_000)]
        timing_evals: usize,
        /// Highest spherical-harmonics order fitted for `brdf_eval_vs_sh` (the comparison
        /// uses the lowest order whose e(L2) reaches the wavelet form's).
        #[arg(value_parser = crate::cli::args::usize_in(1, 24), long, default_value_t = 16)]
        sh_order: usize,
        /// Spectra in the DWT batch.
        #[arg(value_parser = crate::cli::args::usize_in(1, 10_000_000), long, default_value_t = 100_000)]
        dwt_count: usize,
        /// Samples drawn for the sampling rates.
        #[arg(value_parser = crate::cli::args::usize_in(1, crate::cli::args::MAX_COUNT), long, default_value_t = 4_000_000)]
        samples: usize,
        /// A scene for the render figures.
        #[arg(long, default_value = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/scenes/cornell_box.json"))]
        scene: PathBuf,
        /// Samples per pixel and image size of the Mitsuba comparison.
        #[arg(value_parser = crate::cli::args::usize_in(1, 1 << 20), long, default_value_t = 16)]
        render_spp: usize,
        /// Image size (width = height) of the Mitsuba comparison.
        #[arg(value_parser = crate::cli::args::usize_in(1, 16_384), long, default_value_t = 128)]
        render_size: usize,
        /// Python interpreter for the peers.
        #[arg(long, default_value = "python3")]
        python: String,
        /// Seconds allowed to each external command.
        #[arg(value_parser = clap::value_parser!(u64).range(1..=86_400), long, default_value_t = 600)]
        timeout: u64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Only the compressed-form figures (BRDF, EDF and phase evaluation, re-threshold,
        /// sampling, decode): no 1D transform batch, no renders, no peers.
        #[arg(long)]
        quantities_only: bool,
    }

    /// Which way a figure is better.
    #[derive(serde::Serialize, Clone, Copy, Debug, PartialEq, Eq)]
    #[serde(rename_all = "snake_case")]
    enum Better {
        Higher,
        Lower,
    }

    /// One figure against its peer or target.
    #[derive(serde::Serialize, Debug)]
    struct Line {
        /// A stable key for the figures that checks read (absent for the others).
        #[serde(skip_serializing_if = "Option::is_none")]
        key: Option<String>,
        figure: String,
        value: Option<f64>,
        unit: String,
        /// What it is compared with.
        against: String,
        /// The ratio that is compared with `target_ratio`: value / peer (or value / target
        /// for higher-is-better figures, target / value for lower-is-better ones).
        ratio: Option<f64>,
        /// The ratio needed.
        target_ratio: Option<f64>,
        better: Better,
        meets: Option<bool>,
        note: String,
    }

    impl Line {
        fn measured(
            figure: impl Into<String>,
            value: f64,
            unit: &str,
            against: String,
            ratio: Option<f64>,
            target_ratio: Option<f64>,
            better: Better,
        ) -> Line {
            let meets = ratio.zip(target_ratio).map(|(r, t)| r >= t);
            Line {
                key: None,
                figure: figure.into(),
                value: Some(value),
                unit: unit.into(),
                against,
                ratio,
                target_ratio,
                better,
                meets,
                note: String::new(),
            }
        }

        /// A figure against a fixed target (`value ≥ target` or `value ≤ target`).
        fn target(
            figure: impl Into<String>,
            value: f64,
            unit: &str,
            target: f64,
            better: Better,
        ) -> Line {
            let (ratio, sign) = match better {
                Better::Higher => (value / target, "≥"),
                Better::Lower => (target / value, "≤"),
            };
            Line::measured(
                figure,
                value,
                unit,
                format!("target {sign} {target} {unit}"),
                Some(ratio),
                Some(1.0),
                better,
            )
        }

        fn not_measured(figure: impl Into<String>, why: String) -> Line {
            Line {
                key: None,
                figure: figure.into(),
                value: None,
                unit: String::new(),
                against: String::new(),
                ratio: None,
                target_ratio: None,
                better: Better::Higher,
                meets: None,
                note: format!("not measured: {why}"),
            }
        }

        /// The line with a stable key.
        fn keyed(mut self, key: &str) -> Line {
            self.key = Some(key.into());
            self
        }

        /// A time ratio compressed / reference from the same run, against a ceiling.
        fn time_ratio(key: &str, figure: String, t: EvalTiming, ceiling: f64, what: &str) -> Line {
            let mut l = Line::measured(
                figure,
                t.ratio,
                "×",
                format!("{what} ≤ {ceiling}×"),
                Some(ceiling / t.ratio),
                Some(1.0),
                Better::Lower,
            )
            .keyed(key);
            l.note = format!(
                "compressed {:.3} µs, reference {:.3} µs",
                t.compressed_us, t.dense_us
            );
            l
        }

        fn print(&self) {
            match self.value {
                None => println!("{:<46} {}", self.figure, self.note),
                Some(v) => println!(
                    "{:<46} {:>11} {:<10} vs {:<34} ratio {:>7} (needs ≥ {}){}{}",
                    self.figure,
                    format!("{v:.4}"),
                    self.unit,
                    self.against,
                    self.ratio.map_or("–".into(), |r| format!("{r:.2}")),
                    self.target_ratio.map_or("–".into(), |t| format!("{t}")),
                    match self.meets {
                        Some(true) => "  meets",
                        Some(false) => "  MISSES",
                        None => "",
                    },
                    if self.note.is_empty() {
                        String::new()
                    } else {
                        format!("  [{}]", self.note)
                    }
                ),
            }
        }
    }

    fn tools_dir() -> PathBuf {
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../tools"))
    }

    /// Runs a command with a time limit; stdout and stderr go through temporary files (no
    /// pipe can fill up). `Err` with the reason when it cannot start, times out or fails.
    fn run_limited(cmd: &mut Command, secs: u64, tag: &str) -> Result<(String, String), String> {
        let dir = std::env::temp_dir();
        let pid = std::process::id();
        let (po, pe) = (
            dir.join(format!("waverad-bench-{pid}-{tag}.out")),
            dir.join(format!("waverad-bench-{pid}-{tag}.err")),
        );
        let files = || -> std::io::Result<(std::fs::File, std::fs::File)> {
            Ok((std::fs::File::create(&po)?, std::fs::File::create(&pe)?))
        };
        let (fo, fe) = files().map_err(|e| e.to_string())?;
        let mut child = cmd
            .stdout(Stdio::from(fo))
            .stderr(Stdio::from(fe))
            .spawn()
            .map_err(|e| format!("cannot start: {e}"))?;
        let t0 = Instant::now();
        let status = loop {
            match child.try_wait() {
                Ok(Some(s)) => break s,
                Ok(None) if t0.elapsed() > Duration::from_secs(secs) => {
                    let _ = child.kill();
                    let _ = child.wait();
                    return Err(format!("timed out after {secs} s"));
                }
                Ok(None) => std::thread::sleep(Duration::from_millis(50)),
                Err(e) => return Err(e.to_string()),
            }
        };
        let out = std::fs::read_to_string(&po).unwrap_or_default();
        let err = std::fs::read_to_string(&pe).unwrap_or_default();
        let _ = (std::fs::remove_file(&po), std::fs::remove_file(&pe));
        if status.success() {
            Ok((out, err))
        } else {
            // The panic or error line if there is one, else the last line.
            let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
            let last = lines
                .iter()
                .position(|l| {
                    l.contains("panicked at") || l.starts_with("Error") || l.starts_with("error")
                })
                .map(|i| {
                    lines[i..]
                        .iter()
                        .take(2)
                        .copied()
                        .collect::<Vec<_>>()
                        .join(" ")
                })
                .or_else(|| lines.last().map(|l| l.to_string()))
                .unwrap_or_default()
                .trim()
                .to_string();
            Err(format!("exited with {status}: {last}"))
        }
    }

    fn dwt_lines(a: &AllArgs, out: &mut Vec<Line>) -> anyhow::Result<()> {
        let planner = Planner::new();
        let (samples, level) = (80, 3);
        let data = super::bench_data(a.dwt_count, samples);
        // waverad's basis, and PyWavelets' (CDF 9/7 against its nearest, bior4.4, as
        // tools/bench_vs_pywt.py does).
        let bases = [
            ("haar", "haar"),
            ("db4", "db4"),
            ("bior4.4", "bior4.4"),
            ("cdf9/7", "bior4.4"),
        ];
        let peer = run_limited(
            Command::new(&a.python)
                .arg(tools_dir().join("peers/pywt_dwt_rate.py"))
                .args(["--bases", "haar,db4,bior4.4", "--count"])
                .arg(a.dwt_count.to_string()),
            a.timeout,
            "pywt",
        )
        .and_then(|(o, _)| {
            serde_json::from_str::<serde_json::Value>(&o).map_err(|e| e.to_string())
        });
        for (ours, theirs) in bases {
            let f = super::dwt_figure(
                &planner,
                ours,
                Mode::Periodization,
                level,
                samples,
                &data,
                3,
            )?;
            let name = format!("1D DWT dec+rec {ours} (80 samples, L3)");
            match &peer {
                Ok(v) => {
                    let rate = v["rates"][theirs].as_f64().unwrap_or(f64::NAN);
                    out.push(Line::measured(
                        name,
                        f.spectra_per_sec,
                        "spectra/s",
                        format!("PyWavelets {theirs} batched {rate:.3e}/s"),
                        Some(f.spectra_per_sec / rate),
                        Some(5.0),
                        Better::Higher,
                    ));
                }
                Err(why) => {
                    let mut l = Line::not_measured(name, format!("PyWavelets: {why}"));
                    l.note = format!("{:.3e} spectra/s; PyWavelets {}", f.spectra_per_sec, l.note);
                    out.push(l);
                }
            }
        }
        Ok(())
    }

    fn spd_line(a: &AllArgs, out: &mut Vec<Line>) -> anyhow::Result<()> {
        let planner = Planner::new();
        let (_, s) = load_spectrum("cie:D65", WavelengthGrid::VISIBLE_80, &Default::default())?;
        let basis = BasisSpec::Named {
            name: "db4".into(),
            mode: Some(Mode::Periodization),
            level: Some(3),
        };
        let c = compress_spectrum(
            &planner,
            &s,
            SpectrumKind::Emitter,
            &basis,
            Target::Keep(16),
        )?;
        let name = "SPD reconstruction (D65, db4 L3, 16 of 80 kept)";
        // PyWavelets: waverec of the same spectrum, same basis, level and kept count.
        let dir = std::env::temp_dir();
        let input = dir.join(format!("waverad-bench-{}-spd.json", std::process::id()));
        let output = dir.join(format!("waverad-bench-{}-spd-out.json", std::process::id()));
        waverad::io::write_atomic(
            &input,
            serde_json::json!({"grid": "380:775:5", "spectra": [{"input": "cie:D65", "name": "D65", "values": s.values}]})
                .to_string()
                .as_bytes(),
        )?;
        let peer = run_limited(
            Command::new(&a.python)
                .arg(tools_dir().join("peers/pywt_spectra.py"))
                .arg("--input")
                .arg(&input)
                .args(["--ratios", "5", "--bases", "db4", "--levels", "3", "--out"])
                .arg(&output),
            a.timeout,
            "spd",
        )
        .and_then(|_| std::fs::read_to_string(&output).map_err(|e| e.to_string()))
        .and_then(|t| {
            serde_json::from_str::<Vec<waverad::tradeoff::TradeoffPoint>>(&t)
                .map_err(|e| e.to_string())
        });
        let _ = (std::fs::remove_file(&input), std::fs::remove_file(&output));
        match peer {
            Ok(p) if !p.is_empty() => out.push(Line::measured(
                name,
                c.eval_us,
                "µs",
                format!("PyWavelets waverec {:.3} µs", p[0].eval_us),
                Some(p[0].eval_us / c.eval_us),
                None,
                Better::Lower,
            )),
            Ok(_) => out.push(Line::not_measured(name, "PyWavelets gave no point".into())),
            Err(why) => {
                let mut l = Line::not_measured(name, format!("PyWavelets: {why}"));
                l.note = format!("{:.3} µs; PyWavelets {}", c.eval_us, l.note);
                out.push(l);
            }
        }
        if let Some(l) = out.last_mut() {
            l.note = if l.note.is_empty() {
                "no target stated for spectra; ratio = PyWavelets time / ours".into()
            } else {
                l.note.clone()
            };
        }
        Ok(())
    }

    /// The compressed BRDF's evaluation against a double spherical-harmonics expansion of
    /// the same table at equal e(L2) (`brdf_eval_vs_sh`): the lowest order whose Parseval
    /// e(L2) is within the wavelet form's, or the highest fitted when none is (then SH is
    /// still less accurate and the ratio flatters it).
    fn sh_line(
        a: &AllArgs,
        b: &waverad::quantity::pipeline::BuiltBrdf,
        c: &waverad::quantity::directional::Compressed<Vec<f64>>,
    ) -> Line {
        use waverad::quantity::harmonics::{ShBrdf, time_against_sh};
        eprintln!("fitting spherical harmonics up to order {} …", a.sh_order);
        let t0 = Instant::now();
        let sh = ShBrdf::fit(&b.table, Some(&b.plan), a.sh_order);
        let fit_secs = t0.elapsed().as_secs_f64();
        let want = c.stats.e_l2_percent;
        let found = (0..=a.sh_order).find(|&l| sh.e_l2_percent(l) <= want);
        let order = found.unwrap_or(a.sh_order);
        let cut = sh.truncated(order);
        let evals_sh = (a.timing_evals / 1000).clamp(200, 20_000);
        let t = time_against_sh(c, &cut, a.timing_evals, evals_sh, 3);
        let mut l = Line::measured(
            format!(
                "BRDF spectrum (80 λ) vs spherical harmonics at equal e(L2), {:.0}:1",
                c.stats.ratio
            ),
            t.ratio,
            "×",
            format!(
                "double SH order {order} ({} coefficients), same run",
                cut.coefficients()
            ),
            None,
            None,
            Better::Lower,
        )
        .keyed("brdf_eval_vs_sh");
        let curve: Vec<String> = (1..=a.sh_order)
            .filter(|l| l % 4 == 0 || *l == a.sh_order)
            .map(|l| format!("L{l} {:.1} %", sh.e_l2_percent(l)))
            .collect();
        l.note = format!(
            "compressed {:.3} µs (e(L2) {want:.2} %), SH {:.1} µs (e(L2) {:.2} %, Parseval){}; \
             SH e(L2) by order: {}; fit to order {} in {fit_secs:.1} s",
            t.compressed_us,
            t.dense_us,
            cut.e_l2_percent(order),
            if found.is_none() {
                ": SH does not reach the wavelet error by this order, so the ratio flatters SH"
            } else {
                ""
            },
            curve.join(", "),
            a.sh_order
        );
        l
    }

    fn quantity_lines(a: &AllArgs, out: &mut Vec<Line>) -> anyhow::Result<()> {
        let grid = WavelengthGrid::VISIBLE_80;
        let rate = 100.0 * (1.0 - 1.0 / a.ratio);
        eprintln!("tabulating {} at level {} × {} …", a.brdf, a.level, a.level);
        let b = crate::cli::quantity::build_brdf(
            &a.brdf,
            grid,
            a.level,
            a.level,
            "auto",
            Mode::Periodization,
        )?;
        out.push(Line::target(
            format!("spherical transform, BRDF level {}×{}", a.level, a.level),
            b.transform_secs,
            "s",
            1.0,
            Better::Lower,
        ));
        let c = compress_to(
            &b.table,
            &b.transformed,
            &default_settings(3),
            Some(b.plan.clone()),
            CompressionTarget::Ratio(a.ratio),
        );
        let us = time_eval_us(&c, a.timing_evals);
        let mut l = Line::target(
            format!("BRDF eval, {rate:.0} % compressed, L{} 80 λ", a.level),
            us,
            "µs",
            0.25,
            Better::Lower,
        );
        l.note = format!("{}, ratio {:.1}:1", a.brdf, c.stats.ratio);
        out.push(l);
        // Against the dense f32 table of the same tabulated quantity, same run, same
        // directions.
        let dense = DenseTable::from_table(&b.table, Some(&b.plan));
        let t = time_against_dense(&c, &dense, EvalWhat::Full, a.timing_evals, 3);
        out.push(Line::time_ratio(
            "brdf_eval_vs_dense",
            format!(
                "BRDF spectrum (80 λ) vs dense f32 lookup, {:.0}:1",
                c.stats.ratio
            ),
            t,
            3.0,
            "dense lookup",
        ));
        let hero = [7usize, 27, 47, 67];
        let t = time_against_dense(&c, &dense, EvalWhat::At(&hero), a.timing_evals, 3);
        out.push(Line::time_ratio(
            "brdf_hero_eval_vs_dense",
            "BRDF at 4 hero wavelengths vs dense 80-λ lookup".into(),
            t,
            2.0,
            "dense lookup",
        ));
        drop(dense);
        out.push(sh_line(a, &b, &c));
        // Re-thresholding from a kept index: median over thresholds from 8:1 to 64:1.
        let settings = default_settings(3);
        let t_index = Instant::now();
        let index = index_for(&b.transformed, &settings, Some(b.plan.clone()));
        let index_secs = t_index.elapsed().as_secs_f64();
        let mut times = Vec::new();
        let mut per_ratio = Vec::new();
        for r in [8.0, 12.0, 16.0, 20.0, 24.0, 32.0, 40.0, 48.0, 56.0, 64.0] {
            let probe = ratio_from_index(&b.table, &index, &settings, Some(b.plan.clone()), r);
            let t = Instant::now();
            let again = rethreshold(&b.table, &index, &probe.settings, Some(b.plan.clone()));
            let ms = t.elapsed().as_secs_f64() * 1e3;
            times.push(ms);
            per_ratio.push(format!("{r}:1 {ms:.0}"));
            std::hint::black_box(&again);
        }
        times.sort_by(f64::total_cmp);
        let median = 0.5 * (times[4] + times[5]);
        let mut l = Line::target(
            format!(
                "re-threshold from the index, BRDF L{}×{} 80 λ (8:1–64:1)",
                a.level, a.level
            ),
            median,
            "ms",
            50.0,
            Better::Lower,
        )
        .keyed("rethreshold_brdf_l4_ms");
        l.note = format!(
            "median of 10, max {:.1} ms (ms per ratio: {}); index built in {index_secs:.2} s, {:.0} MB",
            times[9],
            per_ratio.join(", "),
            index.memory_bytes() as f64 / 1e6
        );
        out.push(l);
        drop(index);
        // Sampling: the BRDF's tree for θi = 45°, down to the finest level.
        let wi = DVec3::new(45f64.to_radians().sin(), 0.0, 45f64.to_radians().cos());
        let tree = brdf_tree(&c, grid, wi, a.level, 0.05);
        out.push(Line::target(
            format!("wavelet sampling, BRDF tree L{}", a.level),
            draw_rate(a.samples, |u| tree.sample(u).map(|s| s.dir)),
            "samples/s",
            10e6,
            Better::Higher,
        ));
        // Decode of the compressed BRDF asset (from memory: checksum + validate + decode).
        let bytes = waverad::quantity::asset::encode_directional(
            &c,
            Some(grid),
            crate::cli::asset_metadata(&a.brdf),
        );
        let mut best = f64::INFINITY;
        for _ in 0..5 {
            let t = Instant::now();
            let asset = waverad::quantity::asset::decode(&bytes, "bench")?;
            std::hint::black_box(&asset);
            best = best.min(t.elapsed().as_secs_f64());
        }
        // Decoded data: the kept tree in the uncompressed (version 1) layout, what the
        // decoder rebuilds from the entropy-coded file.
        let decoded = c.stats.bytes as f64;
        let mut l = Line::target(
            "asset decode (checksum + zstd + validate + decode)",
            decoded / 1e9 / best,
            "GB/s",
            1.0,
            Better::Higher,
        );
        l.note = format!(
            "{:.1} MB of decoded data from a {:.2} MB v2 BRDF asset, in memory",
            decoded / 1e6,
            bytes.len() as f64 / 1e6
        );
        out.push(l);
        drop(b);
        // EDF.
        let ies = a.ies.clone().unwrap_or_else(|| {
            PathBuf::from(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../assets/luminaires/waverad_downlight.ies"
            ))
        });
        let e = crate::cli::luminaire::load_edf(&ies, "D65", a.level, grid, 0)?;
        let c = compress_to(
            &e.table,
            &e.transformed,
            &default_settings(2),
            Some(e.plan.clone()),
            CompressionTarget::Ratio(a.ratio),
        );
        let mut l = Line::target(
            format!("EDF eval, {rate:.0} % compressed, L{} 80 λ", a.level),
            time_eval_us(&c, a.timing_evals),
            "µs",
            0.15,
            Better::Lower,
        );
        l.note = format!("{}, ratio {:.1}:1", e.name, c.stats.ratio);
        out.push(l);
        let dense = DenseTable::from_table(&e.table, Some(&e.plan));
        let t = time_against_dense(&c, &dense, EvalWhat::Full, a.timing_evals, 3);
        out.push(Line::time_ratio(
            "edf_eval_vs_dense",
            format!("EDF spectrum vs dense f32 lookup, {:.0}:1", c.stats.ratio),
            t,
            2.0,
            "dense lookup",
        ));
        let tree = edf_tree(&c, grid, a.level, 0.05);
        out.push(Line::target(
            format!("photon emission sampling, EDF tree L{}", a.level),
            draw_rate(a.samples, |u| tree.sample(u).map(|s| s.dir)),
            "samples/s",
            10e6,
            Better::Higher,
        ));
        // Phase function: HG g = 0.8, monochrome, sphere × sphere.
        let ph = crate::cli::quantity::build_phase_fn("hg:g=0.8", a.level)?;
        let c = compress_to(
            &ph.table,
            &ph.transformed,
            &default_settings(2),
            None,
            CompressionTarget::Ratio(a.ratio),
        );
        let dense = DenseTable::from_table(&ph.table, None);
        let t = time_against_dense(&c, &dense, EvalWhat::Full, a.timing_evals, 3);
        out.push(Line::time_ratio(
            "phase_eval_vs_dense",
            format!(
                "phase value (HG g=0.8, L{}) vs dense f32 lookup, {:.0}:1",
                a.level, c.stats.ratio
            ),
            t,
            4.0,
            "dense lookup",
        ));
        Ok(())
    }

    /// Samples per second of `draw` over `n` seeded random triples (one thread, the random
    /// numbers included).
    fn draw_rate(n: usize, draw: impl Fn([f64; 3]) -> Option<DVec3>) -> f64 {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
        let mut next = || rng.random::<f64>();
        let t = Instant::now();
        let mut acc = 0.0;
        for _ in 0..n {
            let u = [next(), next(), next()];
            if let Some(d) = draw(u) {
                acc += d.z;
            }
        }
        std::hint::black_box(acc);
        n as f64 / t.elapsed().as_secs_f64()
    }

    fn render_help() -> String {
        std::env::current_exe()
            .ok()
            .and_then(|exe| Command::new(exe).args(["render", "--help"]).output().ok())
            .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
            .unwrap_or_default()
    }

    fn render_lines(a: &AllArgs, out: &mut Vec<Line>) {
        let name = "render throughput vs Mitsuba 3 (paths/s)";
        let compare = tools_dir().join("mitsuba/compare.py");
        if !compare.exists() {
            out.push(Line::not_measured(
                name,
                format!("{} is absent", compare.display()),
            ));
        } else {
            let exe = std::env::current_exe().unwrap_or_default();
            let r = run_limited(
                Command::new(&a.python)
                    .arg(&compare)
                    .arg("--scene")
                    .arg(&a.scene)
                    .args(["--spp", &a.render_spp.to_string()])
                    .args(["--size", &a.render_size.to_string()])
                    .arg("--binary")
                    .arg(&exe),
                a.timeout,
                "mitsuba",
            );
            match r {
                Ok((text, _)) => {
                    let ratio = text.lines().find_map(|l| {
                        l.strip_prefix("ratio waverad / Mitsuba paths/s:")
                            .and_then(|v| v.trim().parse::<f64>().ok())
                    });
                    let pps = |who: &str| {
                        text.lines()
                            .find(|l| l.starts_with(who) && l.contains(" paths/s"))
                            .and_then(|l| l.split(" paths/s").next())
                            .and_then(|l| l.rsplit(' ').next())
                            .and_then(|v| v.parse::<f64>().ok())
                    };
                    match ratio {
                        Some(r) => {
                            let mut l = Line::measured(
                                name,
                                pps("waverad:").unwrap_or(f64::NAN),
                                "paths/s",
                                format!(
                                    "Mitsuba {:.4e} paths/s",
                                    pps("Mitsuba ").unwrap_or(f64::NAN)
                                ),
                                Some(r),
                                Some(1.0),
                                Better::Higher,
                            );
                            // Mitsuba's thread count and the ΔE between the two images.
                            l.note = text
                                .lines()
                                .filter(|t| {
                                    t.starts_with("Mitsuba 3")
                                        || t.starts_with("ΔE2000 waverad vs Mitsuba")
                                })
                                .map(|t| t.split(';').next().unwrap_or(t).trim())
                                .collect::<Vec<_>>()
                                .join("; ");
                            out.push(l);
                        }
                        None => out.push(Line::not_measured(
                            name,
                            "compare.py printed no ratio line".into(),
                        )),
                    }
                }
                Err(why) => out.push(Line::not_measured(name, format!("compare.py {why}"))),
            }
        }
        photon_lines(a, out);
    }

    /// Issue 15's photon protocol: the Cornell box, 100,000 photons emitted, 10 nm spectra
    /// (41 samples), the 500 nearest photons, 512 × 512, one sample per pixel; maps at 0, 90
    /// and 95 % from one photon batch, rendered with the same camera paths.
    fn photon_lines(a: &AllArgs, out: &mut Vec<Line>) {
        let name = "photon map at 90 %";
        let help = render_help();
        if !(help.contains("--photon-ratio") && help.contains("--grid")) {
            out.push(Line::not_measured(
                name,
                "`waverad render` has no --integrator photon --photon-ratio --grid yet".into(),
            ));
            return;
        }
        let stats =
            std::env::temp_dir().join(format!("waverad-bench-{}-photon.json", std::process::id()));
        let scene = a.scene.with_file_name("cornell_box.json");
        let scene = if scene.exists() {
            scene
        } else {
            a.scene.clone()
        };
        let exe = std::env::current_exe().unwrap_or_default();
        // Run in the temporary folder: the renderer writes its images there.
        let r = run_limited(
            Command::new(exe)
                .current_dir(std::env::temp_dir())
                .arg("render")
                .arg(std::path::absolute(&scene).unwrap_or(scene.clone()))
                .args([
                    "--integrator",
                    "photon",
                    "--photon-ratio",
                    "0,90,95",
                    "--photons",
                    "100000",
                    "--k",
                    "500",
                    "--grid",
                    "380:780:10",
                    "--width",
                    "512",
                    "--height",
                    "512",
                    "--spp",
                    "1",
                    "--quiet",
                ])
                .arg("--stats-json")
                .arg(&stats),
            a.timeout,
            "photon",
        )
        .and_then(|_| std::fs::read_to_string(&stats).map_err(|e| e.to_string()))
        .and_then(|t| {
            serde_json::from_str::<waverad::tradeoff::RenderStats>(&t).map_err(|e| e.to_string())
        });
        let _ = std::fs::remove_file(&stats);
        let s = match r {
            Ok(s) => s,
            Err(why) => {
                out.push(Line::not_measured(name, format!("waverad render: {why}")));
                return;
            }
        };
        let at = |p: f64| s.photon.iter().find(|r| (r.ratio_percent - p).abs() < 1e-9);
        let (Some(r0), Some(r90)) = (at(0.0), at(90.0)) else {
            out.push(Line::not_measured(
                name,
                "the stats have no photon rows at 0 % and 90 %".into(),
            ));
            return;
        };
        let where_ = format!(
            "{}, {} photons stored, 41 samples, k = 500, 512 × 512",
            scene.display(),
            r90.photons_stored
        );
        let mut l = Line::measured(
            "photon map memory at 90 %, against the dense reference",
            r90.memory_ratio,
            "×",
            format!(
                "dense reference {:.1} MB (f32 positions, 4-byte directions, f32 samples) ≥ 8×",
                r90.reference_bytes / 1e6
            ),
            Some(r90.memory_ratio / 8.0),
            Some(1.0),
            Better::Higher,
        )
        .keyed("photon_memory_ratio_90");
        l.note = format!(
            "{:.2} bytes per photon ({} B tree, {} B directions, {} B spectra); {where_}",
            r90.memory_bytes / r90.photons_stored.max(1) as f64,
            r90.memory.tree_bytes,
            r90.memory.record_bytes,
            r90.memory.spectra_bytes
        );
        out.push(l);
        let gather = r0.gather_seconds / r90.gather_seconds.max(1e-12);
        // The ceiling: the k-nearest search costs the same at every rate.
        let ceiling = r0.gather_seconds / r0.knn_seconds.max(1e-12);
        let mut l = Line::measured(
            "photon gathering at 90 %, against the dense map (same tree, same search)",
            gather,
            "×",
            "dense gather ≥ 1.3×".into(),
            Some(gather / 1.3),
            Some(1.0),
            Better::Higher,
        )
        .keyed("photon_gather_ratio_90");
        l.note = format!(
            "dense {:.3} s (k-nearest {:.3} s), 90 % {:.3} s (k-nearest {:.3} s); ceiling {ceiling:.2}× with the search unchanged",
            r0.gather_seconds, r0.knn_seconds, r90.gather_seconds, r90.knn_seconds
        );
        out.push(l);
        let mut l = Line::target(
            "photon render at 90 %, mean ΔE2000 against the dense map's",
            r90.mean_de2000,
            "ΔE2000",
            1.0,
            Better::Lower,
        )
        .keyed("photon_mean_de2000_90");
        l.note = format!("max {:.2}; {where_}", r90.max_de2000);
        out.push(l);
    }

    pub fn run(a: AllArgs) -> anyhow::Result<()> {
        let mut lines = Vec::new();
        if !a.quantities_only {
            eprintln!("1D transform …");
            dwt_lines(&a, &mut lines)?;
            spd_line(&a, &mut lines)?;
        }
        quantity_lines(&a, &mut lines).context("the BRDF and EDF figures")?;
        if !a.quantities_only {
            eprintln!("renders …");
            render_lines(&a, &mut lines);
        }
        if a.json {
            return crate::cli::print_json(&lines);
        }
        println!(
            "waverad bench all: one thread unless stated; ratio ≥ needed means the target is met"
        );
        for l in &lines {
            l.print();
        }
        let missed: Vec<&str> = lines
            .iter()
            .filter(|l| l.meets == Some(false))
            .map(|l| l.figure.as_str())
            .collect();
        if !missed.is_empty() {
            println!("missed: {}", missed.join("; "));
        }
        Ok(())
    }
}
