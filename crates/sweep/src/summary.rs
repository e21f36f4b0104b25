//! After a sweep: the best configuration per metric and the Pareto front over (σ z̈_s,
//! σ F_d/G_j, σ s_d: lower is better; recoverable power: higher is better), read back from the
//! output file so that a resumed or merged sweep summarises the same way.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::SweepError;
use crate::table::{split_csv, TableLines};

/// Objectives: (column, true when larger is better).
pub const OBJECTIVES: [(&str, bool); 4] = [
    ("rms_body_acc", false),
    ("rms_rel_dynamic_load", false),
    ("rms_suspension_deflection", false),
    ("mean_recoverable_power", true),
];

/// A sweep's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Column prefix used: "" (time domain) or "stat_".
    pub prefix: String,
    /// Rows with status ok.
    pub ok: u64,
    /// Rows by failing status kind (invalid, refused, diverged, failed).
    pub failed: Vec<(String, u64)>,
    /// Per objective: (column, index, value, whole row).
    pub best: Vec<(String, u64, f64, String)>,
    /// Indices on the Pareto front, ascending.
    pub front: Vec<u64>,
    /// The sweep file's first line and header.
    pub head: (String, String),
    /// The file summarised.
    pub source: PathBuf,
}

/// Summarises a complete sweep output.
pub fn summarise(path: &Path) -> Result<Summary, SweepError> {
    let mut lines = TableLines::open(path)?;
    let magic = lines.next().transpose()?.unwrap_or_default();
    if !magic.starts_with("# hvrs-sweep v1 ") {
        return Err(SweepError::Output(format!(
            "{} is not an hvrs sweep output",
            path.display()
        )));
    }
    let header = lines.next().transpose()?.unwrap_or_default();
    let cols: Vec<&str> = header.split(',').collect();
    let prefix = if cols.contains(&"rms_body_acc") {
        ""
    } else {
        "stat_"
    };
    let pos = |name: &str| cols.iter().position(|c| *c == format!("{prefix}{name}"));
    let obj_pos: Vec<usize> = OBJECTIVES
        .iter()
        .map(|(n, _)| {
            pos(n).ok_or_else(|| {
                SweepError::Output(format!("{} lacks column {prefix}{n}", path.display()))
            })
        })
        .collect::<Result<_, _>>()?;
    let status_pos = cols.iter().position(|c| *c == "status").unwrap_or(1);
    let mut ok = 0;
    let mut failed: Vec<(String, u64)> = Vec::new();
    let mut best: Vec<Option<(u64, f64, String)>> = vec![None; 4];
    // Only indices and objectives are kept: memory stays small for millions of rows.
    let mut points: Vec<(u64, [f64; 4])> = Vec::new();
    for l in lines {
        let l = l?;
        let f = split_csv(&l);
        let status = f.get(status_pos).cloned().unwrap_or_default();
        if status != "ok" {
            let kind = status.split(':').next().unwrap_or("failed").to_string();
            match failed.iter_mut().find(|(k, _)| *k == kind) {
                Some(e) => e.1 += 1,
                None => failed.push((kind, 1)),
            }
            continue;
        }
        let idx: u64 = f[0].parse().unwrap_or(0);
        let vals: Vec<f64> = obj_pos
            .iter()
            .map(|&p| f.get(p).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN))
            .collect();
        if vals.iter().any(|v| !v.is_finite()) {
            continue;
        }
        ok += 1;
        let key: [f64; 4] =
            std::array::from_fn(|k| if OBJECTIVES[k].1 { -vals[k] } else { vals[k] });
        for k in 0..4 {
            if best[k].as_ref().is_none_or(|b| {
                let bk = if OBJECTIVES[k].1 { -b.1 } else { b.1 };
                key[k] < bk
            }) {
                best[k] = Some((idx, vals[k], l.clone()));
            }
        }
        points.push((idx, key));
    }
    let keys: Vec<[f64; 4]> = points.iter().map(|p| p.1).collect();
    let mask = crate::pareto::front_mask(&keys);
    let mut front: Vec<u64> = points
        .iter()
        .zip(mask)
        .filter(|(_, on)| *on)
        .map(|(p, _)| p.0)
        .collect();
    front.sort_unstable();
    Ok(Summary {
        prefix: prefix.to_string(),
        ok,
        failed,
        best: OBJECTIVES
            .iter()
            .zip(best)
            .filter_map(|((n, _), b)| b.map(|(i, v, l)| (format!("{prefix}{n}"), i, v, l)))
            .collect(),
        front,
        head: (magic, header),
        source: path.to_path_buf(),
    })
}

/// `FILE.pareto.csv` (or `.pareto.parquet`, in the sweep's own format) beside a sweep output.
pub fn pareto_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = match crate::table::Format::of(out) {
        Ok(crate::table::Format::Parquet) => "parquet",
        _ => "csv",
    };
    out.with_file_name(format!("{stem}.pareto.{ext}"))
}

/// Writes the front rows (same columns as the sweep, copied from it) atomically.
pub fn write_front(summary: &Summary, path: &Path) -> Result<(), SweepError> {
    let werr =
        |e: std::io::Error| SweepError::Output(format!("cannot write {}: {e}", path.display()));
    let tmp = crate::output::partial_path(path);
    let mut w = std::io::BufWriter::new(File::create(&tmp).map_err(werr)?);
    let (magic, header) = &summary.head;
    writeln!(w, "{magic}\n{header}").map_err(werr)?;
    let mut want = summary.front.iter().peekable();
    for l in TableLines::open(&summary.source)?.skip(2) {
        let l = l?;
        let Some(&&next) = want.peek() else { break };
        let idx: u64 = l
            .split(',')
            .next()
            .and_then(|f| f.parse().ok())
            .unwrap_or(u64::MAX);
        if idx == next {
            writeln!(w, "{l}").map_err(werr)?;
            want.next();
        }
    }
    let f = w.into_inner().map_err(|e| werr(e.into_error()))?;
    f.sync_all().map_err(werr)?;
    crate::table::finish_table(&tmp, path)
}
