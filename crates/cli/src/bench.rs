//! `hvrs bench`: throughput on this machine, per model and method, over several rounds. Each
//! figure is printed with its ratio to the passive figure (what reproduces on another machine,
//! or on this one when it is busy), with the range over the rounds. Within a round the passive
//! workload runs before and after every other figure, and a figure's ratio is to the geometric
//! mean of those two neighbours: on a shared host the speed drifts over seconds, and a ratio to
//! one passive run at the round's start took that drift into the ratio.

use std::io::Write;

use hvrs_sweep::bench::Workload;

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
    let t: f64 = args.t_end.parse().unwrap_or(f64::NAN);
    if !(0.1..=3600.0).contains(&t) {
        return Err(CliError::input(format!(
            "--t-end = {} is out of range: 0.1..=3600 s",
            args.t_end
        )));
    }
    Ok(())
}

/// One figure in one round: its rate, and its ratio to the passive figure measured next to it.
#[derive(Debug, Clone, Copy)]
struct Sample {
    rate: f64,
    ratio: f64,
}

/// The figures' (name, unit), and their samples, one row per round.
type Measured = (Vec<(String, &'static str)>, Vec<Vec<Sample>>);

/// Every figure's samples, one row per round (figure order as `workloads` gives them, the
/// passive figure first). `neighbours`: time the passive workload before and after each other
/// figure for its ratio (else the ratio is to the round's one passive run).
fn rounds(args: &BenchArgs, pool: &rayon::ThreadPool, neighbours: bool) -> Measured {
    pool.install(|| {
        let work = hvrs_sweep::bench::workloads(args.configs, &args.t_end);
        let names = work.iter().map(|(n, u, _)| (n.to_string(), *u)).collect();
        let samples = (0..args.repeat)
            .map(|_| one_round(&work, neighbours))
            .collect();
        (names, samples)
    })
}

/// One round over the workloads (the first is the passive one).
fn one_round(work: &[(&str, &str, Box<dyn Workload>)], neighbours: bool) -> Vec<Sample> {
    let Some((_, _, passive)) = work.first() else {
        return Vec::new();
    };
    let mut before = passive.rate();
    let mut passives = vec![before];
    let mut out = vec![Sample {
        rate: before,
        ratio: 1.0,
    }];
    for (_, _, w) in &work[1..] {
        let rate = w.rate();
        let reference = if neighbours {
            let after = passive.rate();
            passives.push(after);
            let r = (before * after).sqrt();
            before = after;
            r
        } else {
            before
        };
        out.push(Sample {
            rate,
            ratio: rate / reference,
        });
    }
    // The passive figure of the round: the middle of its runs.
    out[0].rate = median(&passives);
    out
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
    let pool = hvrs_sweep::threads::pool(args.threads, "--threads")?;
    let mut o = std::io::stdout().lock();
    let _ = writeln!(
        o,
        "hvrs bench: {} configurations, {} s at dt = 1 ms, instruction set {}, {}, {} rounds",
        args.configs,
        args.t_end,
        hvrs_integrator::kernel::instruction_set(),
        hvrs_sweep::threads::counted(pool.current_num_threads()),
        args.repeat
    );
    let (names, many) = rounds(args, &pool, true);
    // One thread only for the scaling: its ratios are not printed.
    let one = if args.scaling {
        let single = hvrs_sweep::threads::pool(Some(1), "--threads")?;
        Some(rounds(args, &single, false).1)
    } else {
        None
    };
    let _ = write!(o, "{}", table(&names, &many, one.as_deref()));
    Ok(())
}

/// The figures as a table: median, range and ratio per figure, the name column as wide as the
/// longest name; `one`: the one-thread rounds, for the scaling column.
fn table(names: &[(String, &str)], many: &[Vec<Sample>], one: Option<&[Vec<Sample>]>) -> String {
    let w = names
        .iter()
        .map(|(n, _)| n.chars().count())
        .chain(std::iter::once("figure".len()))
        .max()
        .unwrap_or(0);
    let mut out = format!(
        "  {:<w$} {:>10} {:<15} {:<21} {:<17}{}\n",
        "figure",
        "median",
        "unit",
        "range over rounds",
        "× passive (range)",
        if one.is_some() { " × one thread" } else { "" }
    );
    for (k, (name, unit)) in names.iter().enumerate() {
        let rates: Vec<f64> = many.iter().map(|r| r[k].rate).collect();
        let ratios: Vec<f64> = many.iter().map(|r| r[k].ratio).collect();
        let (lo, hi) = range(&rates);
        let (rlo, rhi) = range(&ratios);
        let scale = one.map_or(String::new(), |o1| {
            let s: Vec<f64> = many
                .iter()
                .zip(o1)
                .map(|(m, s)| m[k].rate / s[k].rate)
                .collect();
            let (a, b) = range(&s);
            format!("   {a:.2}–{b:.2}")
        });
        out += &format!(
            "  {name:<w$} {:>10.3e} {unit:<15} {:<21} {:<17}{scale}\n",
            median(&rates),
            format!("{lo:.3e}–{hi:.3e}"),
            format!("{}–{}", short(rlo), short(rhi))
        );
    }
    out
}

/// A ratio in three significant digits (scientific for the small stationary one).
fn short(v: f64) -> String {
    if v >= 1e-2 {
        format!("{v:.3}")
    } else {
        format!("{v:.2e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A workload whose "measured" rates are given in advance, one per call.
    struct Scripted {
        rates: Vec<f64>,
        next: AtomicUsize,
    }

    impl Scripted {
        fn boxed(rates: &[f64]) -> Box<dyn Workload> {
            Box::new(Scripted {
                rates: rates.to_vec(),
                next: AtomicUsize::new(0),
            })
        }
    }

    impl Workload for Scripted {
        fn run(&self) {}
        fn units(&self) -> u64 {
            1
        }
        fn rate(&self) -> f64 {
            self.rates[self.next.fetch_add(1, Ordering::Relaxed)]
        }
    }

    #[test]
    fn a_ratio_is_to_the_passive_runs_on_either_side() {
        // The host halves its speed during the round: passive 100, 50, 25 around two figures
        // that ran at a fifth of the speed of their neighbours.
        let work: Vec<(&str, &str, Box<dyn Workload>)> = vec![
            ("passive", "u", Scripted::boxed(&[100.0, 50.0, 25.0])),
            ("a", "u", Scripted::boxed(&[14.142135623730951])),
            ("b", "u", Scripted::boxed(&[7.0710678118654755])),
        ];
        let s = one_round(&work, true);
        assert_eq!(s.len(), 3);
        assert_eq!(
            s[0].rate, 50.0,
            "the passive figure is the middle of its runs"
        );
        for f in &s[1..] {
            assert!((f.ratio - 0.2).abs() < 1e-12, "{f:?}");
        }
        // Without neighbours the ratio is to the round's first passive run, drift and all.
        let work: Vec<(&str, &str, Box<dyn Workload>)> = vec![
            ("passive", "u", Scripted::boxed(&[100.0])),
            ("a", "u", Scripted::boxed(&[14.142135623730951])),
        ];
        let s = one_round(&work, false);
        assert!(
            (s[1].ratio - 0.141_421_356_237_309_5).abs() < 1e-12,
            "{:?}",
            s[1]
        );
    }

    #[test]
    fn the_table_columns_line_up_whatever_the_names() {
        let names = vec![
            ("passive".to_string(), "config-steps/s"),
            (
                "a figure with a name longer than fifty-four characters, lift-off".to_string(),
                "u",
            ),
        ];
        let round = |r: f64| {
            vec![
                Sample {
                    rate: 2e8,
                    ratio: 1.0,
                },
                Sample {
                    rate: r,
                    ratio: r / 2e8,
                },
            ]
        };
        let many = vec![round(3e7), round(4e7)];
        let t = table(&names, &many, Some(&many));
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 3, "{t}");
        // Every row's median ends in the column where the header's "median" ends.
        let end = lines[0][..lines[0].find("median").expect("header")]
            .chars()
            .count()
            + "median".len();
        for l in &lines[1..] {
            let chars: Vec<char> = l.chars().collect();
            let field: String = chars[end - 10..end].iter().collect();
            assert!(field.trim().parse::<f64>().is_ok(), "{field:?} in {t}");
            assert_eq!(chars[end], ' ', "{t}");
        }
        assert!(
            lines[2].contains("4.000e7"),
            "the median of 3e7 and 4e7 is the upper one: {t}"
        );
        assert!(lines[2].contains("0.150–0.200"), "the ratios' range: {t}");
        assert!(
            lines[2].ends_with("1.00–1.00"),
            "the scaling against itself: {t}"
        );
    }
}
