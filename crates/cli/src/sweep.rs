//! `hvrs sweep` and `hvrs merge`: a sweep spec (or the embedded default) run in parallel to a
//! CSV, with progress on stderr, Ctrl-C that keeps every finished row, resume, shards, and a
//! summary of the best configurations and the Pareto front.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use hvrs_sweep::driver::{run_to_file, Options};
use hvrs_sweep::objectives::Objective;
use hvrs_sweep::summary::{pareto_path, summarise, write_front};
use hvrs_sweep::{parse_shard, Sweep};

use crate::settings::read_toml_file;
use crate::CliError;

/// Arguments of `hvrs sweep`.
#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// Sweep spec (TOML); without it, the embedded default sweep (paper bench, k_h × c_h × L_h).
    pub spec: Option<String>,
    /// Output table: `.csv` or `.parquet` (rows stream to OUT.partial until the sweep completes).
    #[arg(long, default_value = "sweep.csv")]
    pub out: PathBuf,
    /// Run only slice i of n (0-based), e.g. --shard 2/8, for array jobs.
    #[arg(long)]
    pub shard: Option<String>,
    /// Continue an interrupted run from OUT.partial.
    #[arg(long)]
    pub resume: bool,
    /// Worker threads (default: RAYON_NUM_THREADS or all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Configurations per parallel task.
    #[arg(long, default_value_t = 64)]
    pub chunk: u64,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Print the embedded default spec and exit.
    #[arg(long)]
    pub print_default: bool,
}

/// Arguments of `hvrs merge`.
#[derive(Debug, clap::Args)]
pub struct MergeArgs {
    /// Shard outputs of one sweep (CSV or Parquet, mixed as you like).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// Merged output: `.csv` or `.parquet`.
    #[arg(long)]
    pub out: PathBuf,
    /// The summary's objectives, comma-separated metric names, each optionally `max:` or
    /// `min:` (default: the schema's four, as a spec without `objectives`).
    #[arg(long, value_delimiter = ',')]
    pub objectives: Vec<String>,
}

/// Objectives from the command line (empty: the defaults).
pub fn objectives_arg(names: &[String]) -> Result<Vec<Objective>, CliError> {
    if names.is_empty() {
        return Ok(hvrs_sweep::objectives::defaults());
    }
    hvrs_sweep::objectives::parse(names, hvrs_sweep::spec::Analysis::Both)
        .map_err(|e| CliError::input(e.to_string().replacen("objectives", "--objectives", 1)))
}

fn progress_printer(quiet: bool, banner: String) -> impl FnMut(u64, u64) {
    let tty = std::io::stderr().is_terminal();
    let start = Instant::now();
    let mut last = Instant::now();
    let mut drawn: Option<Instant> = None;
    let mut first_done = None;
    let mut finished = false;
    move |done: u64, total: u64| {
        if quiet || finished {
            return;
        }
        finished = done == total;
        // A terminal line is redrawn at most ten times a second, and once at the end.
        if tty && !finished && drawn.is_some_and(|d| d.elapsed().as_millis() < 100) {
            return;
        }
        drawn = Some(Instant::now());
        if first_done.is_none() {
            // Only now is the output accepted: a refused run prints its error alone.
            let _ = writeln!(std::io::stderr(), "{banner}");
        }
        let base = *first_done.get_or_insert(done);
        let el = start.elapsed().as_secs_f64().max(1e-9);
        let rate = (done - base) as f64 / el;
        let eta = if rate > 0.0 {
            (total - done) as f64 / rate
        } else {
            f64::NAN
        };
        let pct = if total > 0 {
            100.0 * done as f64 / total as f64
        } else {
            100.0
        };
        let mut err = std::io::stderr().lock();
        if first_done == Some(done) && done == 0 && !finished {
            // The first call, before any row: the banner alone.
            return;
        }
        if tty {
            let width = 30;
            let fill = ((pct / 100.0) * width as f64) as usize;
            let _ = write!(
                err,
                "\r[{}{}] {done}/{total} configs  {rate:.0} configs/s  ETA {eta:.0} s ",
                "#".repeat(fill),
                " ".repeat(width - fill)
            );
            if done == total {
                let _ = writeln!(err);
            }
        } else if last.elapsed().as_secs_f64() >= 5.0 || done == total {
            last = Instant::now();
            let _ = writeln!(err, "progress: {done}/{total} configs ({pct:.1} %), {rate:.0} configs/s, ETA {eta:.0} s");
        }
    }
}

/// Runs `hvrs sweep`.
pub fn run(args: &SweepArgs) -> Result<(), CliError> {
    if let (true, Some(path)) = (args.print_default, &args.spec) {
        return Err(CliError::input(format!(
            "--print-default prints the embedded default spec, not {path}: leave one of them out"
        )));
    }
    if args.print_default {
        print!("{}", hvrs_sweep::spec::DEFAULT_SWEEP);
        return Ok(());
    }
    let sweep = match &args.spec {
        Some(path) => {
            let text = read_toml_file(path)?;
            Sweep::from_toml(&text).map_err(|e| CliError::from(e).context(path))?
        }
        None => Sweep::default_sweep(),
    };
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    if args.chunk == 0 {
        return Err(CliError::input("--chunk = 0 is out of range: must be ≥ 1"));
    }
    let cancel = Arc::new(AtomicBool::new(false));
    crate::atomic::handle_signals(Some(Arc::clone(&cancel)));
    let pool = hvrs_sweep::threads::pool(args.threads, "--threads")?;
    let opts = Options {
        shard,
        resume: args.resume,
        chunk: args.chunk,
        reads: args.spec.iter().map(PathBuf::from).collect(),
    };
    let banner = format!(
        "hvrs sweep '{}': {} configurations{} on {} ({}) -> {}",
        sweep.name,
        sweep.count,
        shard.map_or(String::new(), |(i, n)| format!(", shard {i}/{n}")),
        hvrs_sweep::threads::counted(pool.current_num_threads()),
        hvrs_integrator::kernel::instruction_set(),
        args.out.display()
    );
    hvrs_sweep::sink::check_front(&args.out, &opts.reads)?;
    let mut progress = progress_printer(args.quiet, banner);
    let report = run_to_file(&sweep, &args.out, &opts, &pool, &cancel, &mut progress)?;
    let mut out = std::io::stdout().lock();
    if report.already_complete {
        let _ = writeln!(
            out,
            "{} is already complete: every row of {}..{} checked against the spec; nothing to do",
            args.out.display(),
            report.range.start,
            report.range.end
        );
        return Ok(());
    }
    if opts.resume && report.reused == 0 && report.dropped.is_none() {
        // A run started with --resume where nothing was interrupted: said, not silent.
        let _ = writeln!(
            out,
            "resumed: no rows of an earlier run to reuse (no {} with rows), computed from the start",
            hvrs_sweep::sink::partial_path(&args.out).display()
        );
    } else if opts.resume {
        let _ = writeln!(
            out,
            "resumed: {} rows of the earlier run reused{}",
            report.reused,
            report
                .dropped
                .as_ref()
                .map_or(String::new(), |(n, why)| format!(
                    ", {n} damaged rows dropped and recomputed (first: {why})"
                ))
        );
    }
    let rate = report.computed as f64 / report.seconds.max(1e-9);
    let _ = writeln!(
        out,
        "{} configurations computed in {:.2} s ({rate:.0} configs/s); rows {}..{} in {}",
        report.computed,
        report.seconds,
        report.range.start,
        report.range.end,
        args.out.display()
    );
    for (what, m) in [
        ("time domain", &report.reference.time),
        ("stationary", &report.reference.stationary),
    ] {
        if let Some(m) = m {
            let _ = writeln!(
                out,
                "reference ({what}): {}",
                objective_values(m, &sweep.objectives)
            );
        }
    }
    if shard.is_none() {
        print_summary(&args.out, &sweep.objectives, &mut out)?;
    }
    if let Some(kb) = peak_rss_kb() {
        let _ = writeln!(out, "peak memory (VmHWM): {:.1} MB", kb as f64 / 1024.0);
    }
    Ok(())
}

/// The process's peak resident set size, from /proc (Linux), in kB.
fn peak_rss_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
}

fn print_summary(
    path: &std::path::Path,
    objectives: &[Objective],
    out: &mut dyn Write,
) -> Result<(), CliError> {
    let s = summarise(path, objectives)?;
    let failed: Vec<String> = s.failed.iter().map(|(k, n)| format!("{n} {k}")).collect();
    let _ = writeln!(
        out,
        "{} ok{}{}",
        s.ok,
        if s.unranked > 0 {
            format!(
                " ({} without a value for every objective: not on the Pareto front)",
                s.unranked
            )
        } else {
            String::new()
        },
        if failed.is_empty() {
            String::new()
        } else {
            format!(", {}", failed.join(", "))
        }
    );
    let cols = &s.head.1;
    for (name, idx, value, fields) in &s.best {
        let status = cols.iter().position(|c| c == "status").unwrap_or(1);
        let params: Vec<String> = (1..status)
            .map(|k| {
                format!(
                    "{}={}",
                    cols[k],
                    fields.get(k).map(String::as_str).unwrap_or("")
                )
            })
            .collect();
        let _ = writeln!(
            out,
            "best {name:<32} {value:>12.5}  at #{idx} ({})",
            params.join(", ")
        );
    }
    let front = pareto_path(path);
    write_front(&s, &front)?;
    let names: Vec<String> = objectives.iter().map(|o| o.spelled()).collect();
    let _ = writeln!(
        out,
        "Pareto front over ({}): {} configurations -> {}",
        names.join(", "),
        s.front.len(),
        front.display()
    );
    Ok(())
}

/// The objectives of a row's metrics, as label = value unit.
fn objective_values(m: &hvrs_integrator::Metrics, objectives: &[Objective]) -> String {
    objectives
        .iter()
        .map(|o| o.metric)
        .filter(|id| !m.get(*id).is_nan())
        .map(|id| {
            let d = id.def();
            format!(
                "{} = {}",
                d.label.trim(),
                hvrs_model::fmt::with_unit(m.get(id), 5, d.unit)
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Runs `hvrs merge`.
pub fn merge(args: &MergeArgs) -> Result<(), CliError> {
    hvrs_sweep::sink::check_front(&args.out, &args.inputs)?;
    let n = hvrs_sweep::merge::merge(&args.inputs, &args.out)?;
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "merged {} files: {n} rows -> {}",
        args.inputs.len(),
        args.out.display()
    );
    print_summary(&args.out, &objectives_arg(&args.objectives)?, &mut out)
}
