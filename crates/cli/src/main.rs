//! `hvrs`: simulate and sweep energy-regenerative suspensions with an HVRS.

mod atomic;
mod bench;
mod dyno;
mod freq;
mod plot;
mod reproduce;
mod settings;
mod simulate;
mod svg;
mod sweep;
mod timeseries;

use clap::{Parser, Subcommand};
use hvrs_integrator::SimError;
use hvrs_model::ModelError;

/// A user-facing failure: one line and an exit code (2 for bad input).
#[derive(Debug)]
pub struct CliError {
    /// Exit code.
    pub code: i32,
    /// One-line message.
    pub message: String,
}

impl CliError {
    /// Bad input: exit code 2.
    pub fn input(message: String) -> Self {
        CliError { code: 2, message }
    }
}

impl From<ModelError> for CliError {
    fn from(e: ModelError) -> Self {
        CliError::input(e.to_string())
    }
}

impl From<SimError> for CliError {
    fn from(e: SimError) -> Self {
        CliError::input(e.to_string())
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "hvrs",
    version,
    about = "Energy-regenerative suspensions with a high-frequency vibration reduction structure: simulate, sweep, analyse"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one configuration and print its metrics.
    Simulate(Box<simulate::SimulateArgs>),
    /// Run a parameter sweep (the embedded default without a spec) into a CSV.
    Sweep(Box<sweep::SweepArgs>),
    /// Join shard outputs of one sweep into the file a single run would give.
    Merge(sweep::MergeArgs),
    /// Frequency responses relative to road velocity (one configuration or a sweep).
    Freq(Box<freq::FreqArgs>),
    /// SVG figures from sweep, frequency-response and run files.
    #[command(subcommand)]
    Plot(plot::PlotKind),
    /// The damper test rig of Section 5.4 (force loops, peak inertial force).
    Dyno(Box<dyno::DynoArgs>),
    /// Regenerate the paper's figures and tables into a folder with report.html.
    Reproduce(reproduce::ReproduceArgs),
    /// Measure throughput on this machine.
    Bench(bench::BenchArgs),
    /// List the built-in parameter sets.
    Presets,
}

fn main() {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Merge(a) => sweep::merge(a),
        Command::Freq(a) => freq::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Plot(k) => plot::run(k),
        Command::Dyno(a) => dyno::run(a),
        Command::Reproduce(a) => reproduce::run(a),
        Command::Presets => {
            for (name, what) in hvrs_model::presets::PRESETS {
                println!("{name:<26} {what}");
            }
            Ok(())
        }
    };
    if let Err(e) = result {
        eprintln!("hvrs: error: {}", e.message);
        std::process::exit(e.code);
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn clap_definition_is_consistent() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
