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

mod error;
mod optimize;
mod parameters;

use std::io::Write;

use clap::{Parser, Subcommand};

pub use error::CliError;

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
    /// Search a design space for the best designs (NSGA-II or CMA-ES) through the sweep engine.
    Optimize(Box<optimize::OptimizeArgs>),
    /// Frequency responses relative to road velocity (one configuration or a sweep).
    // The run settings it refuses stay out of its help.
    #[command(mut_arg("dt", |a| a.hide(true)), mut_arg("t_end", |a| a.hide(true)),
        mut_arg("seed", |a| a.hide(true)), mut_arg("method", |a| a.hide(true)))]
    Freq(Box<freq::FreqArgs>),
    /// SVG figures from sweep, frequency-response and run files.
    #[command(subcommand)]
    Plot(plot::PlotKind),
    /// The damper test rig of Section 5.4 (force loops, peak inertial force).
    #[command(mut_arg("dt", |a| a.hide(true)), mut_arg("t_end", |a| a.hide(true)),
        mut_arg("seed", |a| a.hide(true)), mut_arg("method", |a| a.hide(true)))]
    Dyno(Box<dyno::DynoArgs>),
    /// Regenerate the paper's figures and tables into a folder with report.html.
    Reproduce(reproduce::ReproduceArgs),
    /// Measure throughput on this machine.
    Bench(bench::BenchArgs),
    /// List the built-in parameter sets.
    Presets,
    /// List every parameter: section, unit, allowed range, paper-bench value, meaning.
    Parameters(parameters::ParametersArgs),
}

fn main() {
    let cli = Cli::parse();
    // A sweep stops gracefully on the first signal; every other command removes its temporary
    // files and ends.
    if !matches!(cli.command, Command::Sweep(_) | Command::Optimize(_)) {
        atomic::handle_signals(None);
    }
    let result = match &cli.command {
        Command::Simulate(a) => simulate::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Merge(a) => sweep::merge(a),
        Command::Optimize(a) => optimize::run_cli(a),
        Command::Freq(a) => freq::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Plot(k) => plot::run(k),
        Command::Dyno(a) => dyno::run(a),
        Command::Reproduce(a) => reproduce::run(a),
        Command::Presets => {
            let mut o = std::io::stdout().lock();
            for p in hvrs_model::presets::PRESETS {
                // A closed pipe (`hvrs presets | head -1`) is not an error.
                let _ = writeln!(o, "{:<26} {}", p.name, p.doc);
            }
            Ok(())
        }
        Command::Parameters(a) => parameters::run(a),
    };
    if let Err(e) = result {
        let mut err = std::io::stderr().lock();
        let _ = writeln!(err, "hvrs: error: {}", e.message);
        if !e.excerpt.is_empty() {
            let _ = writeln!(err, "{}", e.excerpt);
        }
        std::process::exit(e.code());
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
