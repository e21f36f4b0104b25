//! After a sweep: the best configuration per objective and the Pareto front over the
//! objectives (the spec's, default σ z̈_s, σ F_d/G_j, σ s_d lower and recoverable power
//! higher), read back from the output file so that a resumed or merged sweep summarises the
//! same way.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::rc::Rc;

use crate::error::SweepError;
use crate::objectives::Objective;
use crate::status::Status;
use crate::table::{finish_table, LineEncoder, TableReader};

/// A sweep's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Column prefix used: "" (time domain) or "stat_".
    pub prefix: String,
    /// Rows with status ok.
    pub ok: u64,
    /// Rows by failing status kind (invalid, refused, diverged, failed).
    pub failed: Vec<(String, u64)>,
    /// Per objective: (column, index, value, the row's fields).
    pub best: Vec<(String, u64, f64, Vec<String>)>,
    /// Indices on the Pareto front, ascending.
    pub front: Vec<u64>,
    /// The sweep file's first line and header.
    pub head: (String, Vec<String>),
    /// The file summarised.
    pub source: PathBuf,
}

/// The best row so far for one objective: its index, value and (shared) fields.
type Best = (u64, f64, Rc<Vec<String>>);

/// Summarises a complete sweep output over `objectives`.
pub fn summarise(path: &Path, objectives: &[Objective]) -> Result<Summary, SweepError> {
    let reader = TableReader::open(path)?;
    let cols = reader.header.clone();
    let prefix = if cols.iter().any(|c| c == "rms_body_acc") {
        ""
    } else {
        "stat_"
    };
    let objectives: Vec<(&str, bool)> = objectives.iter().map(|o| (o.name(), o.higher)).collect();
    let pos = |name: &str| cols.iter().position(|c| *c == format!("{prefix}{name}"));
    let obj_pos: Vec<usize> = objectives
        .iter()
        .map(|(n, _)| {
            pos(n).ok_or_else(|| SweepError::table(path, format!("lacks column {prefix}{n}")))
        })
        .collect::<Result<_, _>>()?;
    let status_pos = cols.iter().position(|c| *c == "status").unwrap_or(1);
    let k_obj = objectives.len();
    let mut ok = 0;
    let mut failed: Vec<(String, u64)> = Vec::new();
    // The best rows' fields are shared, not copied, while the best moves (it moves on nearly
    // every row of a monotonic sweep).
    let mut best: Vec<Option<Best>> = vec![None; k_obj];
    // Only indices and objectives are kept, flat: memory stays small for millions of rows.
    let mut indices: Vec<u64> = Vec::new();
    let mut keys: Vec<f64> = Vec::new();
    let magic = reader.magic.clone();
    for rec in reader {
        let f = Rc::new(rec?.fields);
        let status = f.get(status_pos).map(String::as_str).unwrap_or_default();
        match Status::parse(status) {
            Some(Status::Ok) => {}
            s => {
                let kind = s.map_or("failed", |s| s.kind()).to_string();
                match failed.iter_mut().find(|(k, _)| *k == kind) {
                    Some(e) => e.1 += 1,
                    None => failed.push((kind, 1)),
                }
                continue;
            }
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
        let key: Vec<f64> = objectives
            .iter()
            .zip(&vals)
            .map(|((_, up), v)| if *up { -v } else { *v })
            .collect();
        for k in 0..k_obj {
            if best[k].as_ref().is_none_or(|b| {
                let bk = if objectives[k].1 { -b.1 } else { b.1 };
                key[k] < bk
            }) {
                best[k] = Some((idx, vals[k], Rc::clone(&f)));
            }
        }
        indices.push(idx);
        keys.extend(key);
    }
    let mask = crate::pareto::front_mask_k(&keys, k_obj);
    let mut front: Vec<u64> = indices
        .iter()
        .zip(mask)
        .filter(|(_, on)| *on)
        .map(|(i, _)| *i)
        .collect();
    front.sort_unstable();
    Ok(Summary {
        prefix: prefix.to_string(),
        ok,
        failed,
        best: objectives
            .iter()
            .zip(best)
            .filter_map(|((n, _), b)| {
                b.map(|(i, v, l)| (format!("{prefix}{n}"), i, v, Rc::unwrap_or_clone(l)))
            })
            .collect(),
        front,
        head: (magic, cols),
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
    let tmp = crate::sink::partial_path(path);
    let werr = |e| SweepError::io("write", &tmp, e);
    let mut w = std::fs::File::create(&tmp).map_err(werr)?;
    let (magic, header) = &summary.head;
    let mut enc = LineEncoder::default();
    enc.push(header);
    let mut want = summary.front.iter().peekable();
    for rec in TableReader::open(&summary.source)? {
        let f = rec?.fields;
        let Some(&&next) = want.peek() else { break };
        if f.first().and_then(|i| i.parse::<u64>().ok()) == Some(next) {
            enc.push(&f);
            want.next();
        }
    }
    let result = w
        .write_all(format!("{magic}\n").as_bytes())
        .and_then(|_| w.write_all(&enc.finish()))
        .and_then(|_| w.sync_all())
        .map_err(werr)
        .and_then(|_| finish_table(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
