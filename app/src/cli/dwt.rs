//! `waverad dwt`: a column of numbers in, coefficients out in PyWavelets' `wavedec` order.

use std::io::Read;

use anyhow::{Context, bail};
use waverad::wavelet::{Mode, Planner};

/// Options of `waverad dwt`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Basis name (see `waverad bases`).
    #[arg(long)]
    basis: String,
    /// Boundary mode: periodization, symmetric or zero.
    #[arg(long, value_parser = crate::cli::parse_mode)]
    mode: Mode,
    /// Decomposition level (default: PyWavelets' dwt_max_level, at least 1).
    #[arg(value_parser = crate::cli::args::usize_in(0, 64), long)]
    level: Option<usize>,
    /// Synthesis: read coefficients (wavedec order) and write the signal; needs --len.
    #[arg(long)]
    inverse: bool,
    /// Length of the original signal (with --inverse).
    #[arg(value_parser = crate::cli::args::usize_in(1, crate::cli::args::MAX_SIGNAL_LEN), long)]
    len: Option<usize>,
    /// Print the band lengths to stderr.
    #[arg(long)]
    verbose: bool,
    /// Input file, one number per line (whitespace or commas also separate); `-` or none for stdin.
    file: Option<String>,
}

fn read_numbers(file: Option<&str>) -> anyhow::Result<Vec<f64>> {
    let (name, text) = match file {
        None | Some("-") => {
            let mut s = String::new();
            std::io::stdin().read_to_string(&mut s)?;
            ("<stdin>".to_string(), s)
        }
        Some(p) => (
            p.to_string(),
            std::fs::read_to_string(p).with_context(|| format!("reading {p}"))?,
        ),
    };
    let mut out = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_s = line.split('#').next().unwrap_or("");
        for (c, tok) in line_s
            .split(|ch: char| ch.is_whitespace() || ch == ',')
            .filter(|t| !t.is_empty())
            .enumerate()
        {
            let v: f64 = tok.parse().map_err(|_| {
                anyhow::anyhow!("{name}:{}, field {}: '{tok}' is not a number", i + 1, c + 1)
            })?;
            if !v.is_finite() {
                bail!("{name}:{}, field {}: '{tok}' is not finite", i + 1, c + 1);
            }
            out.push(v);
        }
    }
    if out.is_empty() {
        bail!("{name}: no numbers");
    }
    Ok(out)
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let input = read_numbers(a.file.as_deref())?;
    let planner = Planner::new();
    let n = if a.inverse {
        a.len
            .context("--inverse needs --len N, the length of the original signal")?
    } else {
        input.len()
    };
    let b = waverad::wavelet::basis(&a.basis)
        .with_context(|| format!("unknown basis '{}' (see `waverad bases`)", a.basis))?;
    let level = a.level.unwrap_or_else(|| b.max_level(n).max(1));
    let plan = planner.plan(&a.basis, a.mode, n, level)?;
    if a.verbose {
        eprintln!(
            "band lengths (wavedec order): {:?}",
            plan.layout().band_lens
        );
    }
    let out = if a.inverse {
        if input.len() != plan.coeff_len() {
            bail!(
                "{} coefficients given, but {} {} at level {level} of {n} samples has {} (bands {:?})",
                input.len(),
                a.basis,
                a.mode,
                plan.coeff_len(),
                plan.layout().band_lens
            );
        }
        plan.synthesize(&input)
    } else {
        plan.analyze(&input)
    };
    let mut s = String::with_capacity(out.len() * 24);
    for v in out {
        s.push_str(&format!("{v:e}\n"));
    }
    print!("{s}");
    Ok(())
}
