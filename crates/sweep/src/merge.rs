//! `merge`: shard outputs of one sweep joined into the file a single run gives. Every row of
//! every input is checked (its line break, its field count, its index, its status, its numbers)
//! and the shards must tile the sweep exactly: a gap, an overlap or a shard given twice is
//! named as such.

use std::path::{Path, PathBuf};

use crate::error::SweepError;
use crate::sink::{check_target, partial_path};
use crate::table::{finish_table, LineEncoder, Record, TableReader};

/// One input's rows.
struct Part {
    first: u64,
    end: u64,
    path: PathBuf,
}

/// Why a record is not a well-formed row of a table with this header.
fn malformed(header: &[String], r: &Record) -> Option<String> {
    let at = |m: String| Some(format!("line {}: {m}", r.line));
    if !r.complete {
        return at("cut short (no line break after it)".into());
    }
    if let Some(why) = crate::columns::row_problem(header, &r.fields) {
        return at(why);
    }
    if r.fields[0].parse::<u64>().is_err() {
        return at(format!("index '{}' is not a whole number", r.fields[0]));
    }
    None
}

/// Scans one input: its rows must be well formed and consecutive.
fn scan(
    path: &Path,
    magic: &mut Option<(String, Vec<String>)>,
) -> Result<Option<Part>, SweepError> {
    let reader = TableReader::open(path)?;
    match magic {
        None => *magic = Some((reader.magic.clone(), reader.header.clone())),
        Some((m, h)) if *m != reader.magic || *h != reader.header => {
            return Err(SweepError::table(
                path,
                format!(
                    "belongs to a different sweep ({}) than the first input ({m})",
                    reader.magic
                ),
            ))
        }
        Some(_) => {}
    }
    let header = reader.header.clone();
    let mut range: Option<(u64, u64)> = None;
    for rec in reader {
        let rec = rec?;
        if let Some(m) = malformed(&header, &rec) {
            return Err(SweepError::table(path, m));
        }
        let idx: u64 = rec.fields[0].parse().unwrap_or(u64::MAX);
        range = match range {
            None => Some((idx, idx + 1)),
            Some((a, b)) if idx == b => Some((a, b + 1)),
            Some((_, b)) => {
                return Err(SweepError::table(
                    path,
                    format!("line {}: index {idx} follows {}", rec.line, b - 1),
                ))
            }
        };
    }
    Ok(range.map(|(first, end)| Part {
        first,
        end,
        path: path.to_path_buf(),
    }))
}

/// Joins complete shard files of one sweep into `out`, checking every row and that the shards
/// cover every index exactly once; returns the number of rows.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<u64, SweepError> {
    check_target(out, inputs)?;
    let mut head: Option<(String, Vec<String>)> = None;
    let mut parts = Vec::new();
    for p in inputs {
        if let Some(part) = scan(p, &mut head)? {
            parts.push(part);
        }
    }
    let (magic, header) =
        head.ok_or_else(|| SweepError::spec("merge", "needs at least one input"))?;
    let total: u64 = magic
        .split_whitespace()
        .find_map(|w| w.strip_prefix("configs="))
        .and_then(|v| v.parse().ok())
        .ok_or_else(|| SweepError::table(&inputs[0], format!("bad first line '{magic}'")))?;
    parts.sort_by_key(|p| (p.first, p.end));
    let mut expect = 0;
    let mut last: Option<&Part> = None;
    for p in &parts {
        if let Some(prev) = last.filter(|prev| p.first < prev.end) {
            let what = if (p.first, p.end) == (prev.first, prev.end) {
                "hold the same rows (a shard given twice?)".to_string()
            } else {
                format!(
                    "overlap: rows {}..{} are in both",
                    p.first,
                    prev.end.min(p.end)
                )
            };
            return Err(SweepError::table(
                &p.path,
                format!("and {} {what}", prev.path.display()),
            ));
        }
        if p.first != expect {
            return Err(SweepError::table(
                &p.path,
                format!(
                    "starts at row {}: rows {expect}..{} are in none of the inputs",
                    p.first, p.first
                ),
            ));
        }
        expect = p.end;
        last = Some(p);
    }
    if expect != total {
        return Err(SweepError::spec(
            "merge",
            format!("rows {expect}..{total} are in none of the inputs: the shards do not cover the sweep"),
        ));
    }
    // As a sweep's output: not while a run writes it (its partial file would be cut), nor
    // over another sweep's table or front, or rows an interrupted run may still continue.
    let _lock = crate::sink::OutputLock::acquire(out)?;
    let partial = partial_path(out);
    crate::sink::check_no_partial(&partial)?;
    crate::sink::check_replaced_by(out, &magic, Some(0))?;
    crate::sink::check_front_replaced(out, &magic)?;
    let werr = |e| SweepError::io("write", &partial, e);
    let mut f = std::fs::File::create(&partial).map_err(werr)?;
    let result = (|| {
        use std::io::Write;
        let mut head = format!("{magic}\n").into_bytes();
        head.extend(crate::table::encode_line(&header));
        f.write_all(&head).map_err(werr)?;
        for p in &parts {
            let mut enc = LineEncoder::default();
            let mut n = 0;
            for rec in TableReader::open(&p.path)? {
                enc.push(rec?.fields);
                n += 1;
                if n % 4096 == 0 {
                    f.write_all(&std::mem::take(&mut enc).finish())
                        .map_err(werr)?;
                }
            }
            f.write_all(&enc.finish()).map_err(werr)?;
        }
        f.sync_all().map_err(werr)?;
        finish_table(&partial, out)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    result.map(|_| total)
}
