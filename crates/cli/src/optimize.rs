//! `hvrs optimize`: an optimisation problem (or the embedded default) run generation by
//! generation through the sweep engine, with a progress line per generation (evaluations,
//! front size, hypervolume), Ctrl-C that keeps every finished evaluation, `--resume`, and a
//! summary of the front, the hypervolume per generation and the best per objective.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Instant;

use hvrs_sweep::optimize::spec::{Problem, DEFAULT_PROBLEM};
use hvrs_sweep::optimize::{run, side_files, Progress};

use crate::settings::read_toml_file;
use crate::CliError;

/// Arguments of `hvrs optimize`.
#[derive(Debug, clap::Args)]
pub struct OptimizeArgs {
    /// Problem (TOML: [[variable]], [[objective]], [[constraint]]); without it, the embedded
    /// default (k_h, c_h, L_h against the default sweep's four objectives, 600 evaluations).
    pub spec: Option<String>,
    /// The front (CSV); every evaluation goes to FRONT.evals.csv, the hypervolume per
    /// generation to FRONT.history.csv.
    #[arg(long, default_value = "front.csv")]
    pub out: PathBuf,
    /// Continue an interrupted run from FRONT.evals.csv (the same bytes as without the break).
    #[arg(long)]
    pub resume: bool,
    /// Worker threads (default: RAYON_NUM_THREADS or all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress output.
    #[arg(long)]
    pub quiet: bool,
    /// Print the embedded default problem and exit.
    #[arg(long)]
    pub print_default: bool,
    /// Also report the front and hypervolume of this sweep table's rows (same objectives,
    /// constraints and reference point): what a grid of the design space reaches.
    #[arg(long)]
    pub compare: Option<PathBuf>,
}

/// Runs `hvrs optimize`.
pub fn run_cli(args: &OptimizeArgs) -> Result<(), CliError> {
    if let (true, Some(path)) = (args.print_default, &args.spec) {
        return Err(CliError::input(format!(
            "--print-default prints the embedded default problem, not {path}: leave one of them out"
        )));
    }
    if args.print_default {
        print!("{DEFAULT_PROBLEM}");
        return Ok(());
    }
    let problem = match &args.spec {
        Some(path) => {
            let text = read_toml_file(path)?;
            Problem::from_toml(&text).map_err(|e| CliError::from(e).context(path))?
        }
        None => Problem::default_problem(),
    };
    let mut reads: Vec<PathBuf> = args.spec.iter().map(PathBuf::from).collect();
    reads.extend(args.compare.iter().cloned());
    let (evals, history) = side_files(&args.out);
    for target in [&args.out, &evals, &history] {
        hvrs_sweep::sink::check_target(target, &reads)?;
    }
    hvrs_sweep::optimize::check_front(&problem, &args.out)?;
    if let Some(table) = &args.compare {
        hvrs_sweep::optimize::check_comparable(&problem, table)?;
    }
    let cancel = Arc::new(AtomicBool::new(false));
    crate::atomic::handle_signals(Some(Arc::clone(&cancel)));
    let pool = hvrs_sweep::threads::pool(args.threads, "--threads")?;
    let start = Instant::now();
    if !args.quiet {
        banner(&problem, pool.current_num_threads(), args);
    }
    let mut progress = progress_printer(args.quiet, start);
    let outcome = pool.install(|| run(&problem, &args.out, args.resume, &cancel, &mut progress))?;
    summary(&problem, &outcome, args, start, &evals, &history)?;
    Ok(())
}

/// The first line: the problem, its size and where it goes.
fn banner(problem: &Problem, threads: usize, args: &OptimizeArgs) {
    let _ = writeln!(
        std::io::stderr(),
        "hvrs optimize '{}': {}, {} variables, {} objectives, {} constraints, {} candidates × {} generations on {} -> {}",
        problem.name,
        problem.algorithm,
        problem.variables.len(),
        problem.objectives.len(),
        problem.constraints.len(),
        problem.population,
        problem.generations + 1,
        hvrs_sweep::threads::counted(threads),
        args.out.display()
    );
}

/// Progress after each generation: a bar redrawn in place on a terminal (generations done,
/// evaluations, front, hypervolume, ETA), a line per generation otherwise.
fn progress_printer(quiet: bool, start: Instant) -> impl FnMut(&Progress) {
    let tty = std::io::stderr().is_terminal();
    move |p: &Progress| {
        if quiet {
            return;
        }
        let el = start.elapsed().as_secs_f64();
        let done = p.generation + 1;
        let eta = el / done as f64 * (p.generations - done) as f64;
        let hv = p
            .hypervolume
            .map_or("–".into(), |v| hvrs_model::fmt::significant(v, 6));
        let mut err = std::io::stderr().lock();
        if tty {
            let width = 30;
            let fill = done * width / p.generations.max(1);
            let _ = write!(
                err,
                "\r[{}{}] generation {done}/{}  {} evaluations  front {}  hypervolume {hv}  ETA {eta:.0} s ",
                "#".repeat(fill),
                " ".repeat(width - fill),
                p.generations,
                p.evaluations,
                p.front,
            );
            if done == p.generations {
                let _ = writeln!(err);
            }
        } else {
            let _ = writeln!(
                err,
                "generation {done}/{}: {} evaluations, front {}, hypervolume {hv} ({el:.1} s)",
                p.generations, p.evaluations, p.front,
            );
        }
    }
}

/// The summary on stdout: evaluations, the front, the hypervolume per generation, the
/// comparison with a sweep table, the best of each objective.
fn summary(
    problem: &Problem,
    outcome: &hvrs_sweep::optimize::Outcome,
    args: &OptimizeArgs,
    start: Instant,
    evals: &std::path::Path,
    history: &std::path::Path,
) -> Result<(), CliError> {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "{} evaluations in {:.2} s ({} replayed from {}, {} screened out by the stationary RMS)",
        outcome.evaluations,
        start.elapsed().as_secs_f64(),
        outcome.reused,
        evals.display(),
        outcome.screened
    );
    if let Some((n, why)) = &outcome.dropped {
        let _ = writeln!(
            out,
            "{n} damaged rows of {} dropped and computed again (first: {why})",
            evals.display()
        );
    }
    let names: Vec<String> = problem
        .objectives
        .iter()
        .map(|g| {
            format!(
                "{} {}",
                if g.higher { "max" } else { "min" },
                g.quantity.column()
            )
        })
        .collect();
    let hv: Vec<String> = outcome
        .history
        .iter()
        .map(|h| {
            h.hypervolume
                .map_or("–".into(), |v| hvrs_model::fmt::significant(v, 4))
        })
        .collect();
    let _ = writeln!(
        out,
        "front: {} feasible designs over ({}) -> {}",
        outcome.front.len(),
        names.join(", "),
        args.out.display()
    );
    if outcome.front.is_empty() {
        // An empty front says why, and where to look.
        let n = &outcome.infeasible;
        let least = n.least.map_or(String::new(), |(i, v)| {
            format!(
                " (nearest: evaluation #{i}, Σ excess/|bound| = {})",
                hvrs_model::fmt::significant(v, 3)
            )
        });
        let _ = writeln!(
            out,
            "  no design is feasible: {} violate a constraint{least}, {} failed or lack an objective's or constraint's value; see {}",
            n.violating,
            n.unusable,
            evals.display()
        );
    }
    let rp: Vec<String> = outcome
        .reference_point
        .iter()
        .map(|v| hvrs_model::fmt::significant(*v, 5))
        .collect();
    let _ = writeln!(
        out,
        "hypervolume per generation (reference point {}): {} -> {}",
        rp.join(", "),
        hv.join(", "),
        history.display()
    );
    if let Some(table) = &args.compare {
        let (rows, front, hv) =
            hvrs_sweep::optimize::table_front(problem, table, &outcome.reference_point)?;
        let last = outcome.history.last().and_then(|h| h.hypervolume);
        let _ = writeln!(
            out,
            "{}: {rows} rows, front {front}, hypervolume {} (this run: {} after {} evaluations{})",
            table.display(),
            hv.map_or("–".into(), |v| hvrs_model::fmt::significant(v, 6)),
            last.map_or("–".into(), |v| hvrs_model::fmt::significant(v, 6)),
            outcome.evaluations,
            match (hv, last) {
                (Some(a), Some(b)) if a > 0.0 => format!(", {:.3} × the table's", b / a),
                _ => String::new(),
            }
        );
    }
    for (col, v, i) in &outcome.best {
        let _ = writeln!(
            out,
            "best {col:<32} {:>12}  at evaluation #{i}",
            hvrs_model::fmt::significant(*v, 6)
        );
    }
    Ok(())
}
