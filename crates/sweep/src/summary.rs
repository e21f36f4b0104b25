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
use crate::table::{finish_table, LineEncoder, SpanReader, TableReader};

/// A sweep's summary.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Column prefix used: "" (time domain) or "stat_".
    pub prefix: String,
    /// Rows with status ok.
    pub ok: u64,
    /// Rows with status ok but not every objective's value (an optional metric that does not
    /// apply): ranked by the objectives they have, left out of the Pareto front.
    pub unranked: u64,
    /// Rows by failing status kind (invalid, refused, diverged, failed).
    pub failed: Vec<(String, u64)>,
    /// Per objective: (column, index, value, the row's fields).
    pub best: Vec<(String, u64, f64, Vec<String>)>,
    /// Indices on the Pareto front, ascending.
    pub front: Vec<u64>,
    /// CSV: where each front row is in `source` (its bytes, in the order of `front`), so that
    /// the front is copied without reading the file again; None for Parquet.
    pub front_spans: Option<Vec<(u64, u64)>>,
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
    let mut unranked = 0;
    let mut failed: Vec<(String, u64)> = Vec::new();
    // The best rows' fields are copied only when a best moves, once per row however many
    // objectives it leads, and shared between those.
    let mut best: Vec<Option<Best>> = vec![None; k_obj];
    // Only indices and objectives are kept, flat: memory stays small for millions of rows.
    let mut indices: Vec<u64> = Vec::new();
    let mut keys: Vec<f64> = Vec::new();
    let magic = reader.magic.clone();
    // CSV: each row's bytes run from the end of the row before (the header's for the first).
    let csv = reader.header_end > 0;
    let mut start = reader.header_end;
    let mut spans: Vec<(u64, u64)> = Vec::new();
    let mut vals: Vec<f64> = Vec::with_capacity(k_obj);
    let mut key: Vec<f64> = Vec::with_capacity(k_obj);
    reader.for_each_row(|f, end| {
        let span = (start, end);
        start = end;
        let status = f.get(status_pos).unwrap_or_default();
        match Status::parse(status) {
            Some(Status::Ok) => {}
            s => {
                let kind = s.map_or("failed", |s| s.kind()).to_string();
                match failed.iter_mut().find(|(k, _)| *k == kind) {
                    Some(e) => e.1 += 1,
                    None => failed.push((kind, 1)),
                }
                return Ok(());
            }
        }
        let idx: u64 = f.get(0).and_then(|i| i.parse().ok()).unwrap_or(0);
        vals.clear();
        vals.extend(
            obj_pos
                .iter()
                .map(|&p| f.get(p).and_then(|v| v.parse().ok()).unwrap_or(f64::NAN)),
        );
        ok += 1;
        key.clear();
        key.extend(
            objectives
                .iter()
                .zip(&vals)
                .map(|((_, up), v)| if *up { -v } else { *v }),
        );
        let mut fields: Option<Rc<Vec<String>>> = None;
        for k in 0..k_obj {
            // Each objective ranks the rows that have its value.
            if !vals[k].is_finite() {
                continue;
            }
            if best[k].as_ref().is_none_or(|b| {
                let bk = if objectives[k].1 { -b.1 } else { b.1 };
                key[k] < bk
            }) {
                let shared = fields.get_or_insert_with(|| Rc::new(f.to_vec()));
                best[k] = Some((idx, vals[k], Rc::clone(shared)));
            }
        }
        // The front compares rows on every objective: only rows that have them all.
        if vals.iter().any(|v| !v.is_finite()) {
            unranked += 1;
            return Ok(());
        }
        indices.push(idx);
        if csv {
            spans.push(span);
        }
        keys.extend_from_slice(&key);
        Ok(())
    })?;
    let mask = crate::pareto::front_mask_k(&keys, k_obj);
    let mut on_front: Vec<(u64, Option<(u64, u64)>)> = indices
        .iter()
        .zip(mask)
        .enumerate()
        .filter(|(_, (_, on))| *on)
        .map(|(r, (i, _))| (*i, spans.get(r).copied()))
        .collect();
    on_front.sort_unstable_by_key(|(i, _)| *i);
    let front: Vec<u64> = on_front.iter().map(|(i, _)| *i).collect();
    let front_spans = on_front.iter().map(|(_, s)| *s).collect();
    Ok(Summary {
        prefix: prefix.to_string(),
        ok,
        unranked,
        failed,
        best: objectives
            .iter()
            .zip(best)
            .filter_map(|((n, _), b)| {
                b.map(|(i, v, l)| (format!("{prefix}{n}"), i, v, Rc::unwrap_or_clone(l)))
            })
            .collect(),
        front,
        front_spans,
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
    let enc = match front_by_spans(summary)? {
        Some(enc) => enc,
        None => front_by_scan(summary)?,
    };
    let tmp = crate::sink::partial_path(path);
    let werr = |e| SweepError::io("write", &tmp, e);
    let mut w = std::fs::File::create(&tmp).map_err(werr)?;
    let magic = &summary.head.0;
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

/// The header and front rows read from their spans alone; None when the summary has no
/// spans (Parquet) or a span no longer holds its row (the file changed since the summary).
fn front_by_spans(summary: &Summary) -> Result<Option<LineEncoder>, SweepError> {
    let Some(spans) = &summary.front_spans else {
        return Ok(None);
    };
    let mut file = SpanReader::open(&summary.source)?;
    let mut enc = LineEncoder::default();
    enc.push(&summary.head.1);
    // A few hundred rows at a time: one parser each, the memory of a few hundred rows.
    for (indices, spans) in summary.front.chunks(256).zip(spans.chunks(256)) {
        let Some(rows) = file.rows_at(spans)? else {
            return Ok(None);
        };
        for (&index, f) in indices.iter().zip(&rows) {
            if f.first().and_then(|i| i.parse::<u64>().ok()) != Some(index) {
                return Ok(None);
            }
            enc.push(f);
        }
    }
    Ok(Some(enc))
}

/// The header and front rows found by reading the sweep file until every front row is seen
/// (in any order of the file's rows), written by ascending index.
fn front_by_scan(summary: &Summary) -> Result<LineEncoder, SweepError> {
    let want: std::collections::HashSet<u64> = summary.front.iter().copied().collect();
    let mut found: std::collections::BTreeMap<u64, Vec<String>> = Default::default();
    for rec in TableReader::open(&summary.source)? {
        if found.len() == want.len() {
            break;
        }
        let f = rec?.fields;
        if let Some(i) = f.first().and_then(|i| i.parse::<u64>().ok()) {
            if want.contains(&i) {
                found.entry(i).or_insert(f);
            }
        }
    }
    let mut enc = LineEncoder::default();
    enc.push(&summary.head.1);
    for f in found.values() {
        enc.push(f);
    }
    Ok(enc)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sweep table by hand: quoted fields with commas, quotes and line breaks, a failed row,
    /// and rows out of index order.
    fn table(dir: &Path) -> PathBuf {
        let objectives = crate::objectives::defaults();
        let names: Vec<&str> = objectives.iter().map(|o| o.name()).collect();
        let mut enc = LineEncoder::default();
        let mut header = vec!["index", "status", "note"];
        header.extend(&names);
        enc.push(&header);
        let rows: [(u64, &str, &str, [f64; 4]); 6] = [
            (0, "ok", "plain", [1.0, 1.0, 1.0, 1.0]),
            (3, "ok", "a, comma", [0.5, 2.0, 1.0, 1.0]),
            (
                1,
                "invalid: k_h = -1 is out of range",
                "x",
                [0.1, 0.1, 0.1, 9.0],
            ),
            (2, "ok", "two\nlines \"quoted\"", [2.0, 0.5, 1.0, 1.0]),
            (5, "ok", "dominated", [3.0, 3.0, 3.0, 0.5]),
            (4, "ok", "", [1.0, 1.0, 0.25, 2.0]),
        ];
        for (i, status, note, v) in rows {
            let mut f = vec![i.to_string(), status.to_string(), note.to_string()];
            f.extend(v.iter().map(|x| x.to_string()));
            enc.push(&f);
        }
        let path = dir.join("t.csv");
        let mut bytes = b"# hvrs-sweep v1 spec=0 configs=6\n".to_vec();
        bytes.extend(enc.finish());
        std::fs::write(&path, bytes).expect("write the table");
        path
    }

    fn dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hvrs-summary-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        d
    }

    #[test]
    fn the_front_from_its_spans_is_the_front_from_a_scan() {
        let d = dir("spans");
        let path = table(&d);
        let s = summarise(&path, &crate::objectives::defaults()).expect("summary");
        // Row 4 dominates row 0 (equal in two, better in the others); 5 is dominated.
        assert_eq!(s.front, vec![2, 3, 4]);
        let spans = s.front_spans.as_ref().expect("a CSV table has spans");
        assert_eq!(spans.len(), s.front.len());
        let by_spans = front_by_spans(&s)
            .expect("read")
            .expect("the spans hold their rows");
        let by_scan = front_by_scan(&s).expect("scan");
        assert_eq!(by_spans.finish(), by_scan.finish());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn an_ok_row_without_an_objective_is_counted_and_ranked_by_the_others() {
        let d = dir("unranked");
        let path = table(&d);
        // An ok row with the lowest σ z̈_s but an empty recoverable power (an optional metric
        // that does not apply): it had been counted nowhere and ranked by nothing.
        let mut text = std::fs::read_to_string(&path).expect("read");
        text.push_str("6,ok,no power,0.05,5,5,\n");
        std::fs::write(&path, text).expect("rewrite");
        let s = summarise(&path, &crate::objectives::defaults()).expect("summary");
        assert_eq!((s.ok, s.unranked), (6, 1));
        let body = s.best.iter().find(|b| b.0 == "rms_body_acc").expect("best");
        assert_eq!((body.1, body.2), (6, 0.05));
        // The front needs every objective: it stays that of the complete rows.
        assert_eq!(s.front, vec![2, 3, 4]);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_table_changed_after_its_summary_is_scanned_again() {
        let d = dir("changed");
        let path = table(&d);
        let s = summarise(&path, &crate::objectives::defaults()).expect("summary");
        // Rewritten with a longer first line: every span now points elsewhere.
        let text = std::fs::read_to_string(&path).expect("read");
        let moved = text.replacen("configs=6", "configs=6 inputs=abcdefgh", 1);
        std::fs::write(&path, moved).expect("rewrite");
        assert!(front_by_spans(&s).expect("read").is_none());
        let out = d.join("t.pareto.csv");
        write_front(&s, &out).expect("front");
        let kept: Vec<String> = TableReader::open(&out)
            .expect("front file")
            .map(|r| r.expect("row").fields[0].clone())
            .collect();
        // Every front row, from a file whose rows are not in index order.
        assert_eq!(kept, vec!["2", "3", "4"]);
        let _ = std::fs::remove_dir_all(&d);
    }
}
