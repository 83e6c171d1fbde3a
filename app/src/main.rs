//! `waverad`: the desktop inspector (`gui`, what `waverad` with no subcommand opens) and the
//! command line (`cli`), both over the waverad library.

mod cli;
mod gui;
mod svg;

use clap::Parser;

fn main() -> std::process::ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
