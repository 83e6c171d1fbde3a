//! `waverad report …`: batch reports (CSV and Markdown tables), one file per report.

pub mod directional;
pub mod edf;
pub mod phase_spectral;
pub mod plot;
pub mod sampling;
pub mod spectra;
pub mod sphere_bases;
pub mod stiff;
pub mod time;

/// `waverad report …`
#[derive(clap::Subcommand, Debug)]
pub enum Command {
    /// Spectra: best basis vs Haar at each kept count; e(L1), e(L2), XYZ error, timings.
    Spectra(spectra::SpectraArgs),
    /// BRDFs: ratio vs e(L1)/e(L2), compression time and µs per evaluation, generic vs global
    /// and adaptive vs not.
    Brdf(directional::DirArgs),
    /// Phase functions (one wavelength, sphere × sphere): as `report brdf`.
    Phase(directional::DirArgs),
    /// Spectral phase functions of isotropic media (fog, cloud, any `smie:`), μ-only form:
    /// ratio vs e(L1)/e(L2), overall and per wavelength.
    PhaseSpectral(phase_spectral::Args),
    /// Luminaires: EDF ratio vs e(L1)/e(L2) for several SPDs.
    Edf(edf::EdfReportArgs),
    /// Sampling: variance and time of uniform, cosine and wavelet sampling.
    Sampling(sampling::SamplingArgs),
    /// Error against run time for each quantity and setting, with the Pareto front.
    Time(time::Args),
    /// Stiff and extreme cases: NaN/Inf, negatives, errors and times.
    Stiff(stiff::Args),
    /// Spherical bases at equal kept terms: Haar, lifted linear and butterfly, and spherical
    /// harmonics; e(L2), e(L1) and µs per point evaluation.
    SphereBases(sphere_bases::Args),
}

pub fn run(c: Command) -> anyhow::Result<()> {
    match c {
        Command::Spectra(a) => spectra::run(a),
        Command::Brdf(a) => directional::brdf(a),
        Command::Phase(a) => directional::phase(a),
        Command::PhaseSpectral(a) => phase_spectral::run(a),
        Command::Edf(a) => edf::run(a),
        Command::Sampling(a) => sampling::run(a),
        Command::Time(a) => time::run(a),
        Command::Stiff(a) => stiff::run(a),
        Command::SphereBases(a) => sphere_bases::run(a),
    }
}
