//! Command-line subcommands, one file each.

mod args;
mod bases;
mod bench;
mod demo;
mod dwt;
mod export;
mod luminaire;
mod polar;
mod quantity;
mod render;
mod report;
mod spectrum;
#[cfg(test)]
mod tests;

use clap::{Parser, Subcommand};

/// waverad: measured radiometric data in a sparse wavelet space.
#[derive(Parser, Debug)]
#[command(name = "waverad", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// List every wavelet basis with its family, filter length and source.
    Bases(bases::Args),
    /// One-dimensional wavelet transform of a column of numbers (PyWavelets' wavedec order).
    Dwt(dwt::Args),
    /// Spectra: information and compression.
    #[command(subcommand)]
    Spectrum(spectrum::Command),
    /// Batch reports (CSV and Markdown tables).
    #[command(subcommand)]
    Report(report::Command),
    /// Speed figures to compare with peers (see tools/bench_vs_pywt.py).
    #[command(subcommand)]
    Bench(bench::Command),
    /// Compress a BRDF, phase function, EDF or spectrum into a waverad asset.
    Compress(quantity::CompressArgs),
    /// Evaluate an asset at a direction (pair): a spectrum (CSV) or a value.
    Eval(quantity::EvalArgs),
    /// Describe an asset (or an IES file).
    Info(quantity::InfoArgs),
    /// Export an asset for other tools: spectra as CSV/.spd, phase functions for Mitsuba's
    /// tabphase, EDF and BRDF slices as CSV.
    Export(export::ExportArgs),
    /// Polar candela curves of an IES file (C0–C180 and C90–C270), as SVG or PNG.
    Plot(luminaire::PlotArgs),
    /// The spectral report on bundled data.
    Demo(demo::Args),
    /// Render a scene: spectral path tracing or photon mapping.
    Render(render::RenderArgs),
    /// Write only what a scene uses, cut to what it can reach.
    Pack(render::pack::PackArgs),
    /// Open the desktop inspector (what `waverad` with no command runs).
    Gui(crate::gui::Args),
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        None => crate::gui::run(crate::gui::Args::default()),
        Some(Command::Bases(a)) => bases::run(a),
        Some(Command::Dwt(a)) => dwt::run(a),
        Some(Command::Spectrum(c)) => spectrum::run(c),
        Some(Command::Report(c)) => report::run(c),
        Some(Command::Demo(a)) => demo::run(a),
        Some(Command::Bench(c)) => bench::run(c),
        Some(Command::Compress(a)) => quantity::compress(a),
        Some(Command::Eval(a)) => quantity::eval(a),
        Some(Command::Info(a)) => quantity::info(a),
        Some(Command::Plot(a)) => luminaire::plot(a),
        Some(Command::Export(a)) => export::run(a),
        Some(Command::Render(a)) => render::render(a),
        Some(Command::Pack(a)) => render::pack::pack(a),
        Some(Command::Gui(a)) => crate::gui::run(a),
    }
}

/// Parses a boundary mode name.
pub(crate) fn parse_mode(s: &str) -> Result<waverad::wavelet::Mode, String> {
    waverad::wavelet::Mode::parse(s)
        .ok_or_else(|| format!("unknown mode '{s}' (periodization, symmetric, zero)"))
}

/// Prints a value as pretty JSON on stdout.
pub(crate) fn print_json<T: serde::Serialize>(v: &T) -> anyhow::Result<()> {
    println!("{}", serde_json::to_string_pretty(v)?);
    Ok(())
}

/// A progress bar on stderr with waverad's style (hidden when stderr is not a terminal).
pub(crate) fn progress_bar(n: usize) -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(n as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} {msg}").expect("template"),
    );
    b
}

/// A stage of a long command on stderr: a spinner with the stage's name and its elapsed
/// time, ticking while the stage runs, left as `name: N.N s` when it is done
/// ([`Stage::done`]). Hidden when stderr is not a terminal (indicatif's default), so JSON
/// output and logs stay clean.
pub(crate) struct Stage(indicatif::ProgressBar);

impl Stage {
    pub(crate) fn start(name: &str) -> Stage {
        let b = indicatif::ProgressBar::new_spinner();
        b.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {msg} {elapsed_precise}")
                .expect("template"),
        );
        b.set_message(name.to_string());
        b.enable_steady_tick(std::time::Duration::from_millis(100));
        Stage(b)
    }

    /// Ends the stage, leaving its name and time on the line.
    pub(crate) fn done(self) {
        let secs = self.0.elapsed().as_secs_f64();
        self.0
            .set_style(indicatif::ProgressStyle::with_template("✓ {msg}").expect("template"));
        self.0
            .finish_with_message(format!("{} ({secs:.1} s)", self.0.message()));
    }
}

/// Provenance for an asset made from `input` (a file, whose bytes are checksummed, or an
/// analytic specification, whose text is) by this command line.
pub(crate) fn asset_metadata(input: &str) -> waverad::quantity::asset::Metadata {
    waverad::quantity::job::metadata_for(input, &std::env::args().collect::<Vec<_>>().join(" "))
}
