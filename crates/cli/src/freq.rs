//! `hvrs freq`: frequency responses relative to road velocity of one configuration (free and
//! stroke-limited, beside the traditional layout) or of every configuration of a sweep, written
//! as CSV through the `csv` crate.

use std::io::Write;
use std::path::PathBuf;

use hvrs_integrator::freq::{
    check_grid, crossings, log_grid, peaks, response, stroke_limited, uses_section, Response,
    CHANNELS, USES_NO_RUN,
};
use hvrs_model::config::{Config, Kind};
use hvrs_model::fmt::num;

use crate::atomic::{check_output, AtomicFile};
use crate::settings::{read_toml_file, ConfigArgs};
use crate::CliError;

/// Arguments of `hvrs freq`.
#[derive(Debug, clap::Args)]
pub struct FreqArgs {
    #[command(flatten)]
    /// Configuration.
    pub cfg: ConfigArgs,
    /// Responses of every configuration of this sweep spec instead (long format).
    #[arg(long)]
    pub sweep: Option<String>,
    /// Lowest frequency, Hz.
    #[arg(long, default_value_t = 0.1)]
    pub f_min: f64,
    /// Highest frequency, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub f_max: f64,
    /// Points on the log grid.
    #[arg(long, default_value_t = 400)]
    pub points: usize,
    /// Suspension stroke L_s for P(H), m.
    #[arg(long, default_value_t = 0.1)]
    pub l_s: f64,
    /// Output CSV.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// A CSV file being written row by row.
struct Table {
    file: AtomicFile,
    csv: csv::Writer<Vec<u8>>,
}

impl Table {
    fn create(path: &std::path::Path, header: &[String]) -> Result<Table, CliError> {
        let mut t = Table {
            file: AtomicFile::create(path)?,
            csv: csv::Writer::from_writer(Vec::new()),
        };
        t.row(header.iter().cloned())?;
        Ok(t)
    }

    fn row(&mut self, cells: impl IntoIterator<Item = String>) -> Result<(), CliError> {
        self.csv
            .write_record(cells)
            .map_err(|e| CliError::internal(e.to_string()))?;
        if self.csv.get_ref().len() >= 1 << 16 {
            self.drain()?;
        }
        Ok(())
    }

    fn drain(&mut self) -> Result<(), CliError> {
        let old = std::mem::replace(&mut self.csv, csv::Writer::from_writer(Vec::new()));
        let bytes = old
            .into_inner()
            .map_err(|e| CliError::internal(e.to_string()))?;
        self.file.write_all(&bytes)
    }

    fn commit(mut self) -> Result<(), CliError> {
        self.drain()?;
        self.file.commit()
    }
}

fn check_args(args: &FreqArgs) -> Result<Vec<f64>, CliError> {
    if !(args.f_min > 0.0 && args.f_max > args.f_min && args.f_max.is_finite()) {
        return Err(CliError::input(format!(
            "--f-min = {} / --f-max = {} out of range: need 0 < f_min < f_max",
            num(args.f_min),
            num(args.f_max)
        )));
    }
    let top = hvrs_integrator::freq::MAX_FREQUENCY;
    if args.f_max > top {
        return Err(CliError::input(format!(
            "--f-max = {} is out of range: must be ≤ {} Hz",
            num(args.f_max),
            num(top)
        )));
    }
    if !(2..=1_000_000).contains(&args.points) {
        return Err(CliError::input(format!(
            "--points = {} is out of range: 2..=1000000",
            args.points
        )));
    }
    if !(args.l_s > 0.0 && args.l_s.is_finite()) {
        return Err(CliError::input(format!(
            "--l-s = {} is out of range: must be finite and > 0",
            num(args.l_s)
        )));
    }
    let f = log_grid(args.f_min, args.f_max, args.points);
    check_grid(&f).map_err(|m| CliError::input(format!("--f-max: {m}")))?;
    Ok(f)
}

/// A response whose every value is finite, or the frequency where it is not.
fn finite(r: Response, what: &str) -> Result<Response, CliError> {
    match r.first_non_finite() {
        None => Ok(r),
        Some(f) => Err(CliError::input(format!(
            "{what}: the response at {} Hz is not finite (the system is singular there)",
            num(f)
        ))),
    }
}

/// Runs the command.
pub fn run(args: &FreqArgs) -> Result<(), CliError> {
    let f = check_args(args)?;
    if let Some(spec) = &args.sweep {
        let c = &args.cfg;
        let given = [
            ("a configuration file", c.config.is_some()),
            ("--preset", c.preset.is_some()),
            ("--set", !c.sets.is_empty()),
        ];
        if let Some((what, _)) = given.iter().find(|(_, g)| *g) {
            return Err(CliError::input(format!(
                "{what} with --sweep: the sweep spec gives every configuration (set its [baseline] there); leave it out"
            )));
        }
        c.refuse_unused("freq", USES_NO_RUN, |_| false)?;
        return run_sweep(args, spec, &f);
    }
    args.cfg.refuse_unused("freq", USES_NO_RUN, uses_section)?;
    let cfg = args.cfg.config_reading(|raw, cfg, p| {
        if hvrs_integrator::freq::beyond_linear(p, raw.get(p)) {
            return Some(hvrs_integrator::freq::LINEAR_ONLY.to_string());
        }
        hvrs_model::uses::ignored(raw, cfg, p)
    })?;
    if let Some(out) = &args.out {
        check_output(out, &args.cfg.reads(&cfg), &["csv"])?;
    }
    let (lim, p) = stroke_limited(&cfg, &f, args.l_s)?;
    let lim = finite(lim, "stroke-limited HVRS")?;
    let free = finite(response(&cfg, &f)?, "free HVRS")?;
    let mut trad_cfg = cfg.clone();
    trad_cfg.kind = Kind::Traditional;
    let trad = finite(response(&trad_cfg, &f)?, "traditional layout")?;
    print_summary(&cfg, &trad, &free, &lim, &f);
    if let Some(out) = &args.out {
        let mut head = vec!["freq_hz".to_string()];
        for pre in ["trad", "hvrs", "limited"] {
            head.extend(CHANNELS.iter().map(|c| format!("{pre}_{}", c.0)));
        }
        head.push("p_h".into());
        let mut t = Table::create(out, &head)?;
        for k in 0..f.len() {
            let mut row = vec![format!("{}", f[k])];
            for r in [&trad, &free, &lim] {
                row.extend(r.mag.iter().map(|m| format!("{}", m[k])));
            }
            row.push(format!("{}", p[k]));
            t.row(row)?;
        }
        t.commit()?;
        let _ = writeln!(
            std::io::stdout(),
            "  responses written to {}",
            out.display()
        );
    }
    Ok(())
}

/// The main frequencies and crossings a user reads first.
fn print_summary(cfg: &Config, trad: &Response, free: &Response, lim: &Response, f: &[f64]) {
    let mut o = std::io::stdout().lock();
    let _ = writeln!(o, "{}", cfg.describe_vehicle());
    let show = |o: &mut dyn Write, label: &str, r: &Response| {
        let acc = r.channel("body_acc").unwrap_or(&[]);
        let pk: Vec<String> = peaks(&r.freq, acc)
            .iter()
            .take(3)
            .map(|(f, v)| format!("{f:.2} Hz (|H| = {v:.2} 1/s)"))
            .collect();
        let _ = writeln!(
            o,
            "  {label:<28} main frequencies of z̈_s/ż_r: {}",
            pk.join(", ")
        );
    };
    show(&mut o, "traditional", trad);
    if cfg.kind == Kind::Hvrs {
        show(&mut o, "HVRS free", free);
        show(&mut o, "HVRS stroke-limited (P(H))", lim);
        for (ch, label) in [
            ("body_acc", "z̈_s"),
            ("rel_dynamic_load", "F_d/G_j"),
            ("suspension_deflection", "s_d"),
        ] {
            let (a, b) = (
                lim.channel(ch).unwrap_or(&[]),
                trad.channel(ch).unwrap_or(&[]),
            );
            let x: Vec<String> = crossings(f, a, b)
                .iter()
                .map(|f| format!("{f:.2}"))
                .collect();
            let _ = writeln!(
                o,
                "  crossings of {label:<8} HVRS vs traditional, Hz: {}",
                x.join(", ")
            );
        }
    }
}

/// Most rows of `hvrs freq --sweep` (configurations × frequencies), as many as a sweep may
/// have configurations: about 20 GB of CSV.
const MAX_SWEEP_ROWS: u64 = 100_000_000;

/// The responses of every configuration of a sweep, in long format.
fn run_sweep(args: &FreqArgs, spec: &str, f: &[f64]) -> Result<(), CliError> {
    let sweep = hvrs_sweep::Sweep::from_toml(&read_toml_file(spec)?)
        .map_err(|e| CliError::from(e).context(spec))?;
    // An axis over what a response leaves out would give the same responses on every row.
    if let Some((i, a)) = sweep
        .axes
        .iter()
        .enumerate()
        .find(|(_, a)| hvrs_integrator::freq::beyond_linear(a.param, None))
    {
        return Err(CliError::input(format!(
            "{spec}: axis[{i}].param: {} does not enter a frequency response ({}): its configurations' responses would repeat; leave it out, or run hvrs sweep",
            a.param.def().dotted(),
            hvrs_integrator::freq::LINEAR_ONLY
        )));
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("freq.csv"));
    let mut reads = vec![PathBuf::from(spec)];
    reads.extend(sweep.inputs.iter().map(|(p, _)| PathBuf::from(p)));
    check_output(&out, &reads, &["csv"])?;
    // One row per configuration and frequency: bounded as a sweep's rows are.
    let rows = sweep.count.saturating_mul(f.len() as u64);
    if rows > MAX_SWEEP_ROWS {
        return Err(CliError::input(format!(
            "--points = {} × {} configurations = {rows} rows is out of range: at most {MAX_SWEEP_ROWS} (fewer points, or split the sweep)",
            f.len(),
            sweep.count
        )));
    }
    let mut head = vec!["index".to_string(), "freq_hz".to_string()];
    head.extend(CHANNELS.iter().map(|c| c.0.to_string()));
    head.push("p_h".into());
    let mut t = Table::create(&out, &head)?;
    // Configurations left out: invalid, semi-active (no linear system), singular.
    let mut skipped = [0u64; 3];
    for i in 0..sweep.count {
        let Ok(cfg) = sweep.config_at(i) else {
            skipped[0] += 1;
            continue;
        };
        let Ok((r, p)) = stroke_limited(&cfg, f, args.l_s) else {
            skipped[1] += 1;
            continue;
        };
        if r.first_non_finite().is_some() {
            skipped[2] += 1;
            continue;
        }
        for k in 0..f.len() {
            let mut row = vec![i.to_string(), format!("{}", f[k])];
            row.extend(r.mag.iter().map(|m| format!("{}", m[k])));
            row.push(format!("{}", p[k]));
            t.row(row)?;
        }
    }
    t.commit()?;
    let left_out: Vec<String> = skipped
        .iter()
        .zip(["invalid", "semi-active (no linear system)", "singular"])
        .filter(|(n, _)| **n > 0)
        .map(|(n, why)| format!("{n} {why}"))
        .collect();
    let _ = writeln!(
        std::io::stdout(),
        "frequency responses of {} configurations -> {}{}",
        sweep.count - skipped.iter().sum::<u64>(),
        out.display(),
        if left_out.is_empty() {
            String::new()
        } else {
            format!(" (left out: {})", left_out.join(", "))
        }
    );
    Ok(())
}
