//! `hvrs bench`: throughput on this machine, per model and method, over several rounds. Each
//! figure is printed with its ratio to the passive figure of the same round (what reproduces
//! on another machine, or on this one when it is busy), with the range over the rounds.

use std::io::Write;

use crate::CliError;

/// Arguments of `hvrs bench`.
#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    /// Configurations per figure.
    #[arg(long, default_value_t = 2048)]
    pub configs: usize,
    /// Rounds: every figure is measured once per round, the rounds one after another.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Worker threads (default: RAYON_NUM_THREADS or all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Also measure with one thread and report the scaling.
    #[arg(long)]
    pub scaling: bool,
    /// Simulated time per configuration, s.
    #[arg(long, default_value = "20")]
    pub t_end: String,
}

/// Most configurations per figure (memory and time stay those of a coffee break).
const MAX_CONFIGS: usize = 65_536;
/// Most rounds.
const MAX_REPEAT: usize = 50;

fn check(args: &BenchArgs) -> Result<(), CliError> {
    if !(64..=MAX_CONFIGS).contains(&args.configs) {
        return Err(CliError::input(format!(
            "--configs = {} is out of range: 64..={MAX_CONFIGS}",
            args.configs
        )));
    }
    if !(1..=MAX_REPEAT).contains(&args.repeat) {
        return Err(CliError::input(format!(
            "--repeat = {} is out of range: 1..={MAX_REPEAT}",
            args.repeat
        )));
    }
    if args.threads == Some(0) {
        return Err(CliError::input(
            "--threads = 0 is out of range: must be ≥ 1",
        ));
    }
    let t: f64 = args.t_end.parse().unwrap_or(f64::NAN);
    if !(0.1..=3600.0).contains(&t) {
        return Err(CliError::input(format!(
            "--t-end = {} is out of range: 0.1..=3600 s",
            args.t_end
        )));
    }
    Ok(())
}

/// The figures' (name, unit), and their rates, one row per round.
type Measured = (Vec<(String, &'static str)>, Vec<Vec<f64>>);

/// Rates of every figure, one row per round (figure order as `workloads` gives them).
fn rounds(args: &BenchArgs, threads: usize) -> Result<Measured, CliError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| CliError::internal(format!("cannot start threads: {e}")))?;
    pool.install(|| {
        let work = hvrs_sweep::bench::workloads(args.configs, &args.t_end);
        let names = work.iter().map(|(n, u, _)| (n.to_string(), *u)).collect();
        let rates = (0..args.repeat)
            .map(|_| work.iter().map(|(_, _, w)| w.rate()).collect())
            .collect();
        Ok((names, rates))
    })
}

fn range(v: &[f64]) -> (f64, f64) {
    v.iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        })
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// Runs the command.
pub fn run(args: &BenchArgs) -> Result<(), CliError> {
    check(args)?;
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "hvrs bench: {} configurations, {} s at dt = 1 ms, instruction set {}, {threads} threads, {} rounds",
        args.configs,
        args.t_end,
        hvrs_integrator::kernel::instruction_set(),
        args.repeat
    );
    let (names, many) = rounds(args, threads)?;
    let one = if args.scaling {
        Some(rounds(args, 1)?.1)
    } else {
        None
    };
    let _ = writeln!(
        o,
        "  {:<54} {:>10} {:<15} {:<21} {:<17}{}",
        "figure",
        "median",
        "unit",
        "range over rounds",
        "× passive (range)",
        if one.is_some() { " × one thread" } else { "" }
    );
    for (k, (name, unit)) in names.iter().enumerate() {
        let rates: Vec<f64> = many.iter().map(|r| r[k]).collect();
        let ratios: Vec<f64> = many.iter().map(|r| r[k] / r[0]).collect();
        let (lo, hi) = range(&rates);
        let (rlo, rhi) = range(&ratios);
        let scale = one.as_ref().map_or(String::new(), |o1| {
            let s: Vec<f64> = many.iter().zip(o1).map(|(m, s)| m[k] / s[k]).collect();
            let (a, b) = range(&s);
            format!("   {a:.2}–{b:.2}")
        });
        let _ = writeln!(
            o,
            "  {name:<54} {:>10.3e} {unit:<15} {:<21} {:<17}{scale}",
            median(&rates),
            format!("{lo:.3e}–{hi:.3e}"),
            format!("{}–{}", short(rlo), short(rhi))
        );
    }
    Ok(())
}

/// A ratio in three significant digits (scientific for the small stationary one).
fn short(v: f64) -> String {
    if v >= 1e-2 {
        format!("{v:.3}")
    } else {
        format!("{v:.2e}")
    }
}
