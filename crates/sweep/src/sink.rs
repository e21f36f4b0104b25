//! A sweep's output being written: rows stream to `FILE.partial` in index order and reach the
//! operating system within a quarter of a second of being handed over, so a kill loses at most
//! the rows still being computed; the file is renamed (or converted to Parquet) into place when
//! complete. One process at a time writes an output (a lock file holds its pid). `--resume`
//! verifies every row it reuses against the spec and drops a damaged tail; a complete output is
//! verified whole before it is called complete.

use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::columns::{layout, Column};
use crate::error::SweepError;
use crate::spec::Sweep;
use crate::table::{encode_line, finish_table, Format, Record, TableReader};

/// Longest time a finished row waits in memory before it is written.
pub const FLUSH_EVERY: Duration = Duration::from_millis(250);

/// The working file of an output.
pub fn partial_path(out: &Path) -> PathBuf {
    suffixed(out, ".partial")
}

/// The lock file of an output, holding the writer's pid.
pub fn lock_path(out: &Path) -> PathBuf {
    suffixed(out, ".lock")
}

fn suffixed(out: &Path, suffix: &str) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// The exclusive right to write an output, held for the life of the value.
#[derive(Debug)]
pub struct OutputLock {
    file: File,
    path: PathBuf,
}

impl OutputLock {
    /// Takes the lock of `out`, or says which process holds it.
    pub fn acquire(out: &Path) -> Result<OutputLock, SweepError> {
        let path = lock_path(out);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| SweepError::io("create", &path, e))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut pid = String::new();
                let _ = (&mut file).take(32).read_to_string(&mut pid);
                return Err(SweepError::Locked {
                    path: out.to_path_buf(),
                    pid: match pid.trim() {
                        "" => "unknown".into(),
                        p => p.to_string(),
                    },
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(SweepError::io("lock", &path, e)),
        }
        let lock = OutputLock { file, path };
        let mut f = &lock.file;
        f.set_len(0)
            .and_then(|_| f.seek(SeekFrom::Start(0)))
            .and_then(|_| write!(f, "{}", std::process::id()))
            .and_then(|_| f.flush())
            // Dropping the lock removes its file: a full disk leaves nothing behind.
            .map_err(|e| SweepError::io("write", &lock.path, e))?;
        Ok(lock)
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // Removed while still held, so no other process sees a free lock on a stale file.
        let _ = std::fs::remove_file(&self.path);
        let _ = self.file.unlock();
    }
}

/// Refuses an output that would replace a file the command reads (compared by device and
/// inode, after symbolic links) through itself, its working file or its lock file, that is
/// not a place a table can be written, or that is a file hvrs did not write.
pub fn check_target(out: &Path, reads: &[PathBuf]) -> Result<(), SweepError> {
    if out.is_dir() {
        return Err(SweepError::table(
            out,
            "is a directory, expected a file name for --out",
        ));
    }
    Format::of(out)?;
    let dir = hvrs_model::files::folder_of(out);
    if !dir.is_dir() {
        return Err(SweepError::table(&dir, "output folder does not exist"));
    }
    match overwritten(
        &[out.to_path_buf(), partial_path(out), lock_path(out)],
        reads,
    ) {
        Some(r) => Err(SweepError::table(
            out,
            format!(
                "--out would write over {}, which this command reads; choose another output name",
                r.display()
            ),
        )),
        None => existing_table(out).map(drop),
    }
}

/// An existing file at a table output must be a table hvrs wrote (a user's CSV or Parquet
/// file would be lost); an empty one holds nothing to lose. The table, opened, when there is
/// one with a sweep's first line.
fn existing_table(out: &Path) -> Result<Option<TableReader>, SweepError> {
    if std::fs::metadata(out).map_or(true, |m| !m.is_file() || m.len() == 0) {
        return Ok(None);
    }
    hvrs_model::files::check_replaceable(out).map_err(|e| SweepError::table(out, e))?;
    // An optimisation's hypervolume history is the one table without a sweep's first line.
    let history =
        hvrs_model::files::begins_with(out, hvrs_model::files::HISTORY_FIRST_LINE.as_bytes());
    match TableReader::open(out) {
        Ok(reader) => Ok(Some(reader)),
        Err(_) if history => Ok(None),
        Err(_) => Err(SweepError::table(
            out,
            "exists and is not a table hvrs wrote (no sweep or optimisation table's first line); it would be replaced: choose another name, or remove it first",
        )),
    }
}

/// Refuses a sweep table `out` whose Pareto front ([`crate::summary::pareto_path`], written
/// through its own working file) would replace a file the command reads; the table itself is
/// [`check_target`]'s.
pub fn check_front(out: &Path, reads: &[PathBuf]) -> Result<(), SweepError> {
    let front = crate::summary::pareto_path(out);
    match overwritten(&[front.clone(), partial_path(&front)], reads) {
        Some(r) => Err(SweepError::table(
            out,
            format!(
                "its Pareto front {} would write over {}, which this command reads; choose another output name",
                front.display(),
                r.display()
            ),
        )),
        None => existing_table(&front).map(drop),
    }
}

/// The first of `reads` that one of `writes` would replace.
fn overwritten<'a>(writes: &[PathBuf], reads: &'a [PathBuf]) -> Option<&'a PathBuf> {
    reads
        .iter()
        .find(|r| writes.iter().any(|w| hvrs_model::files::same_file(w, r)))
}

/// What checking a table's rows against a sweep found.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    /// Rows that are what the spec gives, from the range's start on.
    pub good: u64,
    /// Byte offset just past the last good row (CSV), or past the header if none.
    pub keep: u64,
    /// Why the row after the good ones was not accepted (None: the rows ended).
    pub first_bad: Option<String>,
    /// Rows after the good ones (dropped on resume).
    pub rest: u64,
}

/// Checks the rows of a table of `sweep` against the spec, from `range.start` on: every field
/// (index, axis values, status, numbers) and the line break after it.
fn check_rows(
    sweep: &Sweep,
    columns: &[Column],
    reader: TableReader,
    range: &Range<u64>,
) -> Checked {
    let mut c = Checked {
        good: 0,
        keep: reader.header_end,
        first_bad: None,
        rest: 0,
    };
    let names: Vec<String> = columns.iter().map(|c| c.name(sweep)).collect();
    for rec in reader {
        if c.first_bad.is_some() {
            c.rest += 1;
            continue;
        }
        let checked = rec
            .map_err(|e| e.to_string())
            .and_then(|r| row_end(sweep, (columns, &names), &r, range.start + c.good, range));
        match checked {
            Ok(end) => {
                c.good += 1;
                c.keep = end;
            }
            Err(why) => {
                c.first_bad = Some(why);
                c.rest += 1;
            }
        }
    }
    c
}

/// The end offset of a record that is row `want` of the sweep (its columns and their names),
/// or why it is not.
fn row_end(
    sweep: &Sweep,
    (columns, names): (&[Column], &[String]),
    r: &Record,
    want: u64,
    range: &Range<u64>,
) -> Result<u64, String> {
    let at = |m: String| format!("line {}: {m}", r.line);
    if !r.complete {
        return Err(at("cut short (no line break after it)".into()));
    }
    if want >= range.end {
        return Err(at(format!(
            "a row beyond this run's rows ({}..{})",
            range.start, range.end
        )));
    }
    if let Some(why) = crate::columns::row_problem(names, &r.fields) {
        return Err(at(why));
    }
    for (c, text) in columns.iter().zip(&r.fields) {
        c.check_place(sweep, want, text).map_err(at)?;
    }
    Ok(r.end)
}

/// How `Sink::resume` found the output.
pub enum Resumed {
    /// Rows to compute remain; `reused` were kept, `dropped` damaged ones removed.
    Continue {
        /// The sink, positioned after the kept rows.
        sink: Sink,
        /// Rows kept.
        reused: u64,
        /// Rows dropped (a damaged tail), with the reason for the first.
        dropped: Option<(u64, String)>,
    },
    /// The output is complete and valid: nothing to do.
    Complete,
}

/// A sweep output being written.
pub struct Sink {
    file: File,
    partial: PathBuf,
    out: PathBuf,
    pending: Vec<u8>,
    last_flush: Instant,
    /// Next index expected.
    pub next: u64,
    _lock: OutputLock,
}

impl Sink {
    /// Starts a new output. Refuses a partial file left by an interrupted run (it may be
    /// resumed) and an output another process is writing; writes the first line and header.
    pub fn create(out: &Path, sweep: &Sweep, range: &Range<u64>) -> Result<Sink, SweepError> {
        let lock = OutputLock::acquire(out)?;
        remove_stale(out);
        let partial = partial_path(out);
        check_no_partial(&partial)?;
        check_replaced(out, sweep, range)?;
        let mut file = File::create(&partial).map_err(|e| SweepError::io("create", &partial, e))?;
        let mut head = sweep.magic().into_bytes();
        head.push(b'\n');
        head.extend(encode_line(crate::columns::columns(sweep)));
        if let Err(e) = file.write_all(&head).and_then(|_| file.flush()) {
            // Nothing of value is in it: a later run must not offer to resume it.
            drop(file);
            let _ = std::fs::remove_file(&partial);
            return Err(SweepError::io("write", &partial, e));
        }
        Ok(Sink {
            file,
            partial,
            out: out.to_path_buf(),
            pending: Vec::new(),
            last_flush: Instant::now(),
            next: range.start,
            _lock: lock,
        })
    }

    /// Continues `FILE.partial` after checking every row it holds; starts anew when there is
    /// none; says so when `FILE` is complete and valid; refuses a file of another spec, of
    /// other input files, or of another shard.
    pub fn resume(out: &Path, sweep: &Sweep, range: &Range<u64>) -> Result<Resumed, SweepError> {
        let lock = OutputLock::acquire(out)?;
        remove_stale(out);
        let partial = partial_path(out);
        let columns = layout(sweep);
        if !partial.exists() {
            if !out.exists() {
                drop(lock);
                return Sink::create(out, sweep, range).map(|sink| Resumed::Continue {
                    sink,
                    reused: 0,
                    dropped: None,
                });
            }
            let reader = open_ours(out, sweep)?;
            let c = check_rows(sweep, &columns, reader, range);
            if c.good == range.end - range.start && c.first_bad.is_none() {
                return Ok(Resumed::Complete);
            }
            let why = c.first_bad.unwrap_or_else(|| {
                format!(
                    "it ends after {} of {} rows",
                    c.good,
                    range.end - range.start
                )
            });
            return Err(SweepError::table(
                out,
                format!(
                    "is not a complete output of this sweep ({why}); move it away or delete it, then run the sweep again"
                ),
            ));
        }
        let reader = open_ours(&partial, sweep)?;
        let header_ok = reader.header == crate::columns::columns(sweep);
        let c = if header_ok {
            check_rows(sweep, &columns, reader, range)
        } else {
            Checked {
                good: 0,
                keep: 0,
                first_bad: Some("its header is not this sweep's columns".into()),
                rest: 0,
            }
        };
        // Rows of another shard (or of the whole sweep) are never mixed in or thrown away.
        if c.good == 0 && c.rest > 0 && header_ok {
            if let Some(first) = first_index(&partial) {
                if first != range.start {
                    return Err(SweepError::table(
                        &partial,
                        format!(
                            "starts at row {first}, but this run's rows are {}..{}: it belongs to another shard or to the whole sweep; resume it with the --shard it was started with, or choose another --out",
                            range.start, range.end
                        ),
                    ));
                }
            }
        }
        if c.good == range.end - range.start && c.rest > 0 {
            return Err(SweepError::table(
                &partial,
                format!(
                    "holds rows beyond this run's rows ({}..{}): it belongs to the whole sweep or another shard; resume it without --shard, or choose another --out",
                    range.start, range.end
                ),
            ));
        }
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&partial)
            .map_err(|e| SweepError::io("open", &partial, e))?;
        let mut keep = c.keep;
        if !header_ok {
            let mut head = sweep.magic().into_bytes();
            head.push(b'\n');
            head.extend(encode_line(crate::columns::columns(sweep)));
            file.set_len(0)
                .and_then(|_| file.write_all(&head))
                .map_err(|e| SweepError::io("write", &partial, e))?;
            keep = head.len() as u64;
        }
        file.set_len(keep)
            .and_then(|_| file.seek(SeekFrom::End(0)).map(|_| ()))
            .map_err(|e| SweepError::io("write", &partial, e))?;
        let dropped = c.first_bad.map(|w| (c.rest, w));
        Ok(Resumed::Continue {
            sink: Sink {
                file,
                partial,
                out: out.to_path_buf(),
                pending: Vec::new(),
                last_flush: Instant::now(),
                next: range.start + c.good,
                _lock: lock,
            },
            reused: c.good,
            dropped,
        })
    }

    /// Takes encoded rows (in index order, `rows` of them); writes them out once
    /// [`FLUSH_EVERY`] has passed since the last write.
    pub fn write(&mut self, lines: &[u8], rows: u64) -> Result<(), SweepError> {
        self.pending.extend_from_slice(lines);
        self.next += rows;
        if self.last_flush.elapsed() >= FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes every row taken so far to the operating system.
    pub fn flush(&mut self) -> Result<(), SweepError> {
        if !self.pending.is_empty() {
            self.file
                .write_all(&self.pending)
                .and_then(|_| self.file.flush())
                .map_err(|e| SweepError::io("write", &self.partial, e))?;
            self.pending.clear();
        }
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Syncs and puts the finished file in place (renamed, or converted to Parquet).
    pub fn finish(mut self) -> Result<(), SweepError> {
        self.flush()?;
        self.file
            .sync_all()
            .map_err(|e| SweepError::io("write", &self.partial, e))?;
        finish_table(&self.partial, &self.out)
    }
}

/// Removes what a killed earlier run of the same output left (a Parquet conversion cut short);
/// only the lock holder calls this, so no other process is writing it.
fn remove_stale(out: &Path) {
    let _ = std::fs::remove_file(crate::table::writing_path(out));
}

/// An existing output is replaced only by the same rows: a file hvrs did not write, another
/// sweep's table (hours of rows, lost to a quick run of another spec named alike) or another
/// shard's rows of this sweep are refused, with the way out. The same sweep's table (the same
/// first line and first row) is computed again to the same bytes.
pub fn check_replaced(out: &Path, sweep: &Sweep, range: &Range<u64>) -> Result<(), SweepError> {
    let want = sweep.magic();
    check_replaced_by(out, &want, Some(range.start))?;
    check_front_replaced(out, &want)
}

/// Refuses to start an output whose partial file exists: an interrupted run left rows there
/// that `--resume` may continue (or a live run is writing them).
pub fn check_no_partial(partial: &Path) -> Result<(), SweepError> {
    if partial.exists() {
        return Err(SweepError::table(
            partial,
            "holds the rows of an interrupted run: continue it with --resume, or delete it",
        ));
    }
    Ok(())
}

/// [`check_replaced`] for rows of the sweep whose first line is `want`, from row `first` on
/// (None: a Pareto front, a selection of rows).
pub fn check_replaced_by(out: &Path, want: &str, first: Option<u64>) -> Result<(), SweepError> {
    let Some(mut reader) = existing_table(out)? else {
        return Ok(());
    };
    if reader.magic != want {
        let optimisation = |m: &str| m.contains(" optimize ");
        let what = if optimisation(&reader.magic) {
            "holds another optimisation's rows"
        } else if optimisation(want) {
            "holds the rows of a sweep"
        } else if same_spec(&reader.magic, want) {
            "holds this sweep's rows made from road files that have changed since"
        } else {
            "holds the rows of another sweep"
        };
        return Err(SweepError::table(
            out,
            format!(
                "{what} (its first line '{}'); it would be replaced: choose another --out, or remove it first",
                crate::columns::shown(&reader.magic)
            ),
        ));
    }
    match (first_row_index(&mut reader), first) {
        (Some(found), Some(start)) if found != start => Err(SweepError::table(
            out,
            format!(
                "holds this sweep's rows from {found} on (another shard), not from {start}; it would be replaced: choose another --out, or remove it first"
            ),
        )),
        _ => Ok(()),
    }
}

/// The Pareto front beside `out` is replaced only by this sweep's (first line `want`): the
/// front of another sweep's table is refused as that table is.
pub fn check_front_replaced(out: &Path, want: &str) -> Result<(), SweepError> {
    check_replaced_by(&crate::summary::pareto_path(out), want, None)
}

/// Opens a table and checks it is this sweep's (its first line), with the way out if not.
fn open_ours(path: &Path, sweep: &Sweep) -> Result<TableReader, SweepError> {
    let reader = TableReader::open(path)?;
    let want = sweep.magic();
    if reader.magic != want {
        let why = if same_spec(&reader.magic, &want) {
            "the files it reads (road profiles) have changed since it was made"
        } else {
            "it was made by a different sweep spec"
        };
        return Err(SweepError::table(
            path,
            format!(
                "{why} (its first line '{}' ≠ '{want}'); refusing to resume: choose another --out, or delete it to start over",
                reader.magic
            ),
        ));
    }
    Ok(reader)
}

/// True when two first lines name the same spec (`spec=`), whatever their input files' hash:
/// a table of this sweep made from road files that have changed since.
fn same_spec(found: &str, want: &str) -> bool {
    fn spec(m: &str) -> Option<&str> {
        m.split_whitespace().find(|w| w.starts_with("spec="))
    }
    spec(found) == spec(want)
}

/// The index of a table's first row, if it has one that reads as a number.
fn first_index(path: &Path) -> Option<u64> {
    first_row_index(&mut TableReader::open(path).ok()?)
}

/// The index of the next row of an open table, if it reads as a number.
fn first_row_index(reader: &mut TableReader) -> Option<u64> {
    reader.next()?.ok()?.fields.first()?.parse().ok()
}
