//! The sweep's CSV: a comment line with the spec hash and size, a header, then one row per
//! configuration in index order. Rows go to `FILE.partial` as windows finish (a kill keeps every
//! finished row), the file is renamed to FILE when complete; `--resume` continues the partial
//! file after checking its hash, and `merge` joins shard files into the file one run would give.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use hvrs_integrator::lyapunov::StationaryRms;
use hvrs_integrator::Metrics;

use crate::error::SweepError;
use crate::run::{Reference, Row};
use crate::spec::{Analysis, Sweep};
use crate::table::{finish_table, quote, Format, TableLines};

/// Time-domain metric columns, in order.
pub const TIME_COLUMNS: &[&str] = &[
    "rms_body_acc",
    "rms_rel_dynamic_load",
    "rms_suspension_deflection",
    "rms_inertial_force",
    "peak_inertial_force",
    "rms_damper_velocity",
    "rms_hvrs_deflection",
    "stop_time_fraction",
    "impacts",
    "impact_impulse",
    "impact_energy",
    "mean_power",
    "mean_recoverable_power",
    "mean_winding_loss",
    "recoverable_energy",
    "duty_mean",
    "duty_std",
    "duty_switches",
    "c_s_mean",
];

/// Metrics whose relative change against the reference is reported (the paper's "Changed").
pub const CHANGED: &[&str] = &[
    "rms_body_acc",
    "rms_rel_dynamic_load",
    "rms_suspension_deflection",
    "mean_recoverable_power",
];

/// Stationary columns (prefixed `stat_` in the file).
pub const STAT_COLUMNS: &[&str] = &[
    "rms_body_acc",
    "rms_rel_dynamic_load",
    "rms_suspension_deflection",
    "rms_inertial_force",
    "rms_damper_velocity",
    "rms_hvrs_deflection",
    "mean_power",
    "mean_recoverable_power",
];

fn time_value(m: &Metrics, name: &str) -> f64 {
    match name {
        "rms_body_acc" => m.rms_body_acc,
        "rms_rel_dynamic_load" => m.rms_rel_dynamic_load,
        "rms_suspension_deflection" => m.rms_suspension_deflection,
        "rms_inertial_force" => m.rms_inertial_force,
        "peak_inertial_force" => m.peak_inertial_force,
        "rms_damper_velocity" => m.rms_damper_velocity,
        "rms_hvrs_deflection" => m.rms_hvrs_deflection,
        "stop_time_fraction" => m.stop_time_fraction,
        "impacts" => m.impacts as f64,
        "impact_impulse" => m.impact_impulse,
        "impact_energy" => m.impact_energy,
        "mean_power" => m.mean_power,
        "mean_recoverable_power" => m.mean_recoverable_power,
        "mean_winding_loss" => m.mean_winding_loss,
        "recoverable_energy" => m.recoverable_energy,
        "duty_mean" => m.duty_mean,
        "duty_std" => m.duty_std,
        "duty_switches" => m.duty_switches as f64,
        "c_s_mean" => m.c_s_mean,
        _ => f64::NAN,
    }
}

fn stat_value(s: &StationaryRms, name: &str) -> f64 {
    match name {
        "rms_body_acc" => s.rms_body_acc,
        "rms_rel_dynamic_load" => s.rms_rel_dynamic_load,
        "rms_suspension_deflection" => s.rms_suspension_deflection,
        "rms_inertial_force" => s.rms_inertial_force,
        "rms_damper_velocity" => s.rms_damper_velocity,
        "rms_hvrs_deflection" => s.rms_hvrs_deflection,
        "mean_power" => s.mean_power,
        "mean_recoverable_power" => s.mean_recoverable_power,
        _ => f64::NAN,
    }
}

/// The first line of every output of this sweep.
pub fn magic_line(sweep: &Sweep) -> String {
    format!(
        "# hvrs-sweep v1 spec={:016x} configs={}",
        sweep.hash, sweep.count
    )
}

/// The column names.
pub fn columns(sweep: &Sweep) -> Vec<String> {
    let mut c = vec!["index".to_string()];
    c.extend(sweep.axes.iter().map(|a| a.param.clone()));
    c.push("status".into());
    if matches!(sweep.analysis, Analysis::Time | Analysis::Both) {
        c.extend(TIME_COLUMNS.iter().map(|s| s.to_string()));
        c.extend(CHANGED.iter().map(|s| format!("chg_{s}")));
    }
    if matches!(sweep.analysis, Analysis::Stationary | Analysis::Both) {
        c.extend(STAT_COLUMNS.iter().map(|s| format!("stat_{s}")));
        c.extend(CHANGED.iter().map(|s| format!("stat_chg_{s}")));
    }
    if sweep.frequencies {
        c.extend(crate::freqsum::FREQ_COLUMNS.iter().map(|s| s.to_string()));
    }
    c
}

fn num(v: f64) -> String {
    // Rust's shortest round-trip form: the text gives back the same bits.
    format!("{v}")
}

/// One value of a row, typed (the CSV writes its text, Python keeps the number).
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number.
    Num(f64),
    /// A word (status, a word-valued axis).
    Text(String),
    /// No value (a failed configuration's metrics, an undefined change).
    Empty,
}

fn change_cell(v: f64, r: f64) -> Cell {
    if r == 0.0 || !r.is_finite() {
        Cell::Empty
    } else {
        Cell::Num((v - r) / r)
    }
}

/// The values of one row, in [`columns`] order.
pub fn cells(sweep: &Sweep, row: &Row, reference: &Reference) -> Vec<Cell> {
    let mut f: Vec<Cell> = vec![Cell::Num(row.index as f64)];
    f.extend(sweep.values_at(row.index).iter().map(|v| match v {
        crate::spec::AxisValue::Num(x) => Cell::Num(*x),
        crate::spec::AxisValue::Text(s) => Cell::Text(s.clone()),
    }));
    f.push(Cell::Text(row.status.clone()));
    if matches!(sweep.analysis, Analysis::Time | Analysis::Both) {
        match &row.time {
            Some(m) => {
                f.extend(TIME_COLUMNS.iter().map(|c| Cell::Num(time_value(m, c))));
                for c in CHANGED {
                    f.push(reference.time.map_or(Cell::Empty, |r| {
                        change_cell(time_value(m, c), time_value(&r, c))
                    }));
                }
            }
            None => f.extend(std::iter::repeat_n(
                Cell::Empty,
                TIME_COLUMNS.len() + CHANGED.len(),
            )),
        }
    }
    if matches!(sweep.analysis, Analysis::Stationary | Analysis::Both) {
        match &row.stationary {
            Some(s) => {
                f.extend(STAT_COLUMNS.iter().map(|c| Cell::Num(stat_value(s, c))));
                for c in CHANGED {
                    f.push(reference.stationary.map_or(Cell::Empty, |r| {
                        change_cell(stat_value(s, c), stat_value(&r, c))
                    }));
                }
            }
            None => f.extend(std::iter::repeat_n(
                Cell::Empty,
                STAT_COLUMNS.len() + CHANGED.len(),
            )),
        }
    }
    if sweep.frequencies {
        match &row.freq {
            Some(v) => f.extend(v.iter().map(|x| {
                if x.is_finite() {
                    Cell::Num(*x)
                } else {
                    Cell::Empty
                }
            })),
            None => f.extend(std::iter::repeat_n(
                Cell::Empty,
                crate::freqsum::FREQ_COLUMNS.len(),
            )),
        }
    }
    f
}

/// Formats one row as a CSV line (without newline).
pub fn format_row(sweep: &Sweep, row: &Row, reference: &Reference) -> String {
    let text: Vec<String> = cells(sweep, row, reference)
        .into_iter()
        .enumerate()
        .map(|(k, c)| match c {
            Cell::Num(v) if k == 0 => format!("{}", v as u64),
            Cell::Num(v) => num(v),
            Cell::Text(s) => quote(&s),
            Cell::Empty => String::new(),
        })
        .collect();
    text.join(",")
}

/// The working file of an output.
pub fn partial_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".partial");
    PathBuf::from(s)
}

/// A sweep output being written.
pub struct CsvSink {
    file: File,
    partial: PathBuf,
    out: PathBuf,
    /// Next index expected.
    pub next: u64,
}

impl CsvSink {
    /// Starts a new output (refusing to overwrite a partial one without resume).
    pub fn create(out: &Path, sweep: &Sweep, range: &Range<u64>) -> Result<CsvSink, SweepError> {
        check_target(out)?;
        let partial = partial_path(out);
        if partial.exists() {
            return Err(SweepError::Output(format!(
                "{} holds the rows of an interrupted run: continue it with --resume, or delete it",
                partial.display()
            )));
        }
        let mut file = File::create(&partial)
            .map_err(|e| SweepError::Output(format!("cannot write {}: {e}", partial.display())))?;
        let head = format!("{}\n{}\n", magic_line(sweep), columns(sweep).join(","));
        file.write_all(head.as_bytes())
            .and_then(|_| file.flush())
            .map_err(|e| SweepError::Output(format!("cannot write {}: {e}", partial.display())))?;
        Ok(CsvSink {
            file,
            partial,
            out: out.to_path_buf(),
            next: range.start,
        })
    }

    /// Continues `FILE.partial` (or starts anew if there is none); refuses a file made by another spec.
    pub fn resume(out: &Path, sweep: &Sweep, range: &Range<u64>) -> Result<CsvSink, SweepError> {
        let partial = partial_path(out);
        if !partial.exists() {
            if out.exists() {
                // Already complete: check it is ours, then nothing to do.
                check_header(out, sweep)?;
                return Err(SweepError::Output(format!(
                    "{} is already complete",
                    out.display()
                )));
            }
            return CsvSink::create(out, sweep, range);
        }
        check_header(&partial, sweep)?;
        let (keep, next) = complete_prefix(&partial, range.start)?;
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&partial)
            .map_err(|e| SweepError::Output(format!("cannot open {}: {e}", partial.display())))?;
        file.set_len(keep)
            .and_then(|_| file.seek(SeekFrom::End(0)).map(|_| ()))
            .map_err(|e| SweepError::Output(format!("cannot resume {}: {e}", partial.display())))?;
        Ok(CsvSink {
            file,
            partial,
            out: out.to_path_buf(),
            next,
        })
    }

    /// Appends rows (in index order) and flushes them to the OS.
    pub fn write_rows(&mut self, lines: &[String]) -> Result<(), SweepError> {
        let mut buf = String::with_capacity(lines.iter().map(|l| l.len() + 1).sum());
        for l in lines {
            buf.push_str(l);
            buf.push('\n');
        }
        self.file
            .write_all(buf.as_bytes())
            .and_then(|_| self.file.flush())
            .map_err(|e| {
                SweepError::Output(format!("cannot write {}: {e}", self.partial.display()))
            })?;
        self.next += lines.len() as u64;
        Ok(())
    }

    /// Syncs and renames the finished file into place.
    pub fn finish(self) -> Result<(), SweepError> {
        self.file.sync_all().map_err(|e| {
            SweepError::Output(format!("cannot write {}: {e}", self.partial.display()))
        })?;
        finish_table(&self.partial, &self.out)
    }
}

fn check_target(out: &Path) -> Result<(), SweepError> {
    if out.is_dir() {
        return Err(SweepError::Output(format!(
            "--out {} is a directory, expected a file name",
            out.display()
        )));
    }
    Format::of(out)?;
    let dir = match out.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(SweepError::Output(format!(
            "output folder {} does not exist",
            dir.display()
        )));
    }
    Ok(())
}

fn check_header(path: &Path, sweep: &Sweep) -> Result<(), SweepError> {
    let first = TableLines::open(path)?
        .next()
        .transpose()?
        .unwrap_or_default();
    let want = magic_line(sweep);
    if first.trim_end() != want {
        return Err(SweepError::Output(format!(
            "{} was made by a different sweep spec (its header '{}' ≠ '{}'); refusing to resume",
            path.display(),
            first.trim_end(),
            want
        )));
    }
    Ok(())
}

/// Bytes to keep (header + complete consecutive rows) and the next index.
fn complete_prefix(path: &Path, start: u64) -> Result<(u64, u64), SweepError> {
    let mut bytes = Vec::new();
    File::open(path)
        .and_then(|mut f| f.read_to_end(&mut bytes))
        .map_err(|e| SweepError::Output(format!("cannot read {}: {e}", path.display())))?;
    let mut pos = 0usize;
    let mut line_no = 0;
    let mut next = start;
    let mut keep = 0u64;
    while let Some(nl) = bytes[pos..].iter().position(|&b| b == b'\n') {
        let line = &bytes[pos..pos + nl];
        if line_no >= 2 {
            let idx = line
                .split(|&b| b == b',')
                .next()
                .and_then(|f| std::str::from_utf8(f).ok())
                .and_then(|f| f.parse::<u64>().ok());
            if idx != Some(next) {
                break;
            }
            next += 1;
        }
        pos += nl + 1;
        line_no += 1;
        keep = pos as u64;
    }
    if line_no < 2 {
        return Err(SweepError::Output(format!(
            "{} has no complete header; delete it to start over",
            path.display()
        )));
    }
    Ok((keep, next))
}

/// Joins complete shard files of one sweep into `out`, checking every index appears once.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<u64, SweepError> {
    let mut parts: Vec<(u64, u64, PathBuf)> = Vec::new();
    let mut head: Option<(String, String)> = None;
    for p in inputs {
        let mut lines = TableLines::open(p)?;
        let mut next_line = || lines.next().transpose();
        let magic = next_line()?.unwrap_or_default();
        if !magic.starts_with("# hvrs-sweep v1 ") {
            return Err(SweepError::Output(format!(
                "{} is not an hvrs sweep output",
                p.display()
            )));
        }
        let cols = next_line()?.unwrap_or_default();
        match &head {
            None => head = Some((magic.clone(), cols.clone())),
            Some((m, c)) if *m != magic || *c != cols => {
                return Err(SweepError::Output(format!(
                    "{} belongs to a different sweep ({magic})",
                    p.display()
                )))
            }
            _ => {}
        }
        let (mut first, mut last) = (None, 0);
        while let Some(l) = next_line()? {
            let idx: u64 = l
                .split(',')
                .next()
                .and_then(|f| f.parse().ok())
                .ok_or_else(|| {
                    SweepError::Output(format!("{}: malformed row '{l}'", p.display()))
                })?;
            if let Some(_f) = first {
                if idx != last + 1 {
                    return Err(SweepError::Output(format!(
                        "{}: index {idx} follows {last}",
                        p.display()
                    )));
                }
            } else {
                first = Some(idx);
            }
            last = idx;
        }
        if let Some(f) = first {
            parts.push((f, last + 1, p.clone()));
        }
    }
    let (magic, cols) =
        head.ok_or_else(|| SweepError::Output("merge needs at least one input".into()))?;
    let total: u64 = magic
        .split_whitespace()
        .find_map(|w| w.strip_prefix("configs="))
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| SweepError::Output(format!("bad header '{magic}'")))?;
    parts.sort();
    let mut expect = 0;
    for (a, b, p) in &parts {
        if *a != expect {
            return Err(SweepError::Output(format!(
                "rows {expect}..{a} are missing (next file {} starts at {a})",
                p.display()
            )));
        }
        expect = *b;
    }
    if expect != total {
        return Err(SweepError::Output(format!(
            "rows {expect}..{total} are missing: the shards do not cover the sweep"
        )));
    }
    check_target(out)?;
    let partial = partial_path(out);
    let mut w = std::io::BufWriter::new(
        File::create(&partial)
            .map_err(|e| SweepError::Output(format!("cannot write {}: {e}", partial.display())))?,
    );
    let werr =
        |e: std::io::Error| SweepError::Output(format!("cannot write {}: {e}", partial.display()));
    writeln!(w, "{magic}\n{cols}").map_err(werr)?;
    for (_, _, p) in &parts {
        for l in TableLines::open(p)?.skip(2) {
            writeln!(w, "{}", l?).map_err(werr)?;
        }
    }
    let f = w.into_inner().map_err(|e| werr(e.into_error()))?;
    f.sync_all().map_err(werr)?;
    finish_table(&partial, out)?;
    Ok(total)
}
