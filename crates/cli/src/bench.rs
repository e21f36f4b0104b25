//! `hvrs bench`: throughput on this machine, per model and method, with the threads used and
//! the instruction set the run-time dispatch chose.

use std::io::Write;

use crate::CliError;

/// Arguments of `hvrs bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Configurations per figure.
    #[arg(long, default_value_t = 2048)]
    pub configs: usize,
    /// Also measure with one thread and report the scaling.
    #[arg(long)]
    pub scaling: bool,
    /// Simulated time per configuration, s.
    #[arg(long, default_value = "20")]
    pub t_end: String,
}

/// Runs the command.
pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    if args.configs < 64 {
        return Err(CliError::input(format!(
            "--configs = {} is out of range: must be ≥ 64",
            args.configs
        )));
    }
    let t: f64 = args.t_end.parse().unwrap_or(f64::NAN);
    if !(0.1..=3600.0).contains(&t) {
        return Err(CliError::input(format!(
            "--t-end = {} is out of range: 0.1..=3600 s",
            args.t_end
        )));
    }
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "hvrs bench: {} configurations, {} s at dt = 1 ms, instruction set {}, {} threads",
        args.configs,
        args.t_end,
        hvrs_integrator::kernel::instruction_set(),
        rayon::current_num_threads()
    );
    let many = hvrs_sweep::bench::all(args.configs, &args.t_end);
    let one = if args.scaling {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .map_err(|e| CliError::input(e.to_string()))?;
        Some(pool.install(|| hvrs_sweep::bench::all(args.configs, &args.t_end)))
    } else {
        None
    };
    for (k, f) in many.iter().enumerate() {
        let scale = one.as_ref().map_or(String::new(), |o| {
            format!("  ({:.2}× one thread)", f.rate / o[k].rate)
        });
        let _ = writeln!(
            o,
            "  {:<44} {:>12.3e} {}  [{} threads]{scale}",
            f.name, f.rate, f.unit, f.threads
        );
    }
    Ok(())
}
