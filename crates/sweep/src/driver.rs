//! Runs a sweep (or one shard of it) in parallel and streams the rows to disk in index order.
//! Chunks of configurations run on the thread pool, at most a few per thread in flight; each
//! row is encoded by its worker as soon as its batch finishes and handed to the writing
//! thread, which writes the rows that can go in index order within a quarter of a second
//! ([`crate::sink::FLUSH_EVERY`]). Memory stays bounded by the chunks in flight, and a kill
//! loses only rows still being computed.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use rayon::prelude::*;

use crate::columns::{cells, layout, Column};
use crate::error::SweepError;
use crate::rows::{compute_rows, compute_rows_into, reference, Reference, Row, SharedRoad};
use crate::sink::{check_target, Resumed, Sink};
use crate::spec::{Analysis, Sweep};
use crate::table::LineEncoder;

/// How to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Shard (i, n): the i-th of n contiguous slices.
    pub shard: Option<(u64, u64)>,
    /// Continue `FILE.partial`.
    pub resume: bool,
    /// Configurations per parallel task.
    pub chunk: u64,
    /// Files the command reads besides the spec's road files (the spec itself): the output
    /// may be none of them.
    pub reads: Vec<PathBuf>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            shard: None,
            resume: false,
            chunk: 64,
            reads: Vec::new(),
        }
    }
}

/// Parses `i/n` (0-based i < n).
pub fn parse_shard(s: &str) -> Result<(u64, u64), SweepError> {
    let bad = |m: &str| SweepError::spec("--shard", format!("'{s}': {m}"));
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| bad("expected i/n, e.g. 0/4"))?;
    let i: u64 = i
        .trim()
        .parse()
        .map_err(|_| bad("i must be a whole number ≥ 0"))?;
    let n: u64 = n
        .trim()
        .parse()
        .map_err(|_| bad("n must be a whole number ≥ 1"))?;
    check_shard(i, n).map_err(|m| bad(&m))
}

/// Checks a shard (i, n): n ≥ 1 and i < n.
pub fn check_shard(i: u64, n: u64) -> Result<(u64, u64), String> {
    if n == 0 {
        return Err("n must be ≥ 1".into());
    }
    if i >= n {
        return Err(format!(
            "i = {i} is out of range: must be < n = {n} (shards are 0..{n})"
        ));
    }
    Ok((i, n))
}

/// The index range of a shard.
pub fn shard_range(count: u64, shard: Option<(u64, u64)>) -> Range<u64> {
    match shard {
        None => 0..count,
        Some((i, n)) => {
            let at = |k: u64| ((count as u128 * k as u128) / n as u128) as u64;
            at(i)..at(i + 1)
        }
    }
}

/// What a finished (or interrupted) sweep reports.
#[derive(Debug, Clone)]
pub struct Report {
    /// The reference row's metrics.
    pub reference: Reference,
    /// Rows this invocation computed.
    pub computed: u64,
    /// Rows of the range on disk.
    pub range: Range<u64>,
    /// Seconds spent computing.
    pub seconds: f64,
    /// Rows of an earlier run kept by `--resume`.
    pub reused: u64,
    /// Damaged rows `--resume` dropped (to be recomputed), with the reason for the first.
    pub dropped: Option<(u64, String)>,
    /// The output was already complete and valid: nothing was computed.
    pub already_complete: bool,
}

/// A sweep ready to compute rows: its shared road and its reference row, computed once.
pub struct Prepared<'a> {
    /// The sweep.
    pub sweep: &'a Sweep,
    /// The baseline's road, shared by every configuration on it.
    pub shared: Option<SharedRoad>,
    /// The reference's metrics.
    pub reference: Reference,
}

impl<'a> Prepared<'a> {
    /// Generates the shared road and runs the reference (a failing reference refuses the
    /// sweep, before any file is written).
    pub fn new(sweep: &'a Sweep) -> Result<Prepared<'a>, SweepError> {
        let shared = if sweep.analysis == Analysis::Stationary {
            None
        } else {
            let base = hvrs_model::Config::from_raw(&sweep.baseline)?;
            Some(SharedRoad::new(&base)?)
        };
        let reference = reference(sweep, shared.as_ref())?;
        Ok(Prepared {
            sweep,
            shared,
            reference,
        })
    }

    /// The rows of `range` in index order, computed in parallel on the current thread pool in
    /// chunks of `chunk` (for in-memory use, e.g. from Python).
    pub fn rows(&self, range: Range<u64>, chunk: u64) -> Vec<Row> {
        let chunk = chunk.max(1);
        let starts: Vec<u64> = (range.start..range.end).step_by(chunk as usize).collect();
        starts
            .par_iter()
            .map(|&a| {
                compute_rows(
                    self.sweep,
                    self.shared.as_ref(),
                    a..(a + chunk).min(range.end),
                )
            })
            .collect::<Vec<_>>()
            .into_iter()
            .flatten()
            .collect()
    }
}

/// Seconds a chunk of configurations should take (see `stream`).
const CHUNK_SECONDS: f64 = 0.25;

/// A message from a worker to the writing thread.
enum Msg {
    /// Finished rows of a chunk: index and encoded line.
    Rows(Vec<(u64, Vec<u8>)>),
    /// A chunk is done (Err: it panicked, a bug), with its rows and the seconds it took.
    Done(Result<(), String>, u64, f64),
}

/// How long a worker holds finished rows before sending them on: one message per batch of
/// rows instead of one per row (a fast row costs a few µs, a message and a wake-up about as
/// much), and still on their way to the file within a fraction of a second.
const ROWS_HELD: Duration = Duration::from_millis(50);

/// Runs the sweep into `out` on `pool`, calling `progress(done, total)` as rows are written
/// (the caller throttles what it prints). `cancel` (Ctrl-C) stops it with every finished row on disk.
pub fn run_to_file(
    sweep: &Sweep,
    out: &Path,
    opts: &Options,
    pool: &rayon::ThreadPool,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Report, SweepError> {
    let range = shard_range(sweep.count, opts.shard);
    let mut reads = opts.reads.clone();
    reads.extend(sweep.inputs.iter().map(|(p, _)| PathBuf::from(p)));
    check_target(out, &reads)?;
    let prepared = Prepared::new(sweep)?;
    let (sink, reused, dropped) = if opts.resume {
        match Sink::resume(out, sweep, &range)? {
            Resumed::Complete => {
                return Ok(Report {
                    reference: prepared.reference,
                    computed: 0,
                    range,
                    seconds: 0.0,
                    reused: 0,
                    dropped: None,
                    already_complete: true,
                })
            }
            Resumed::Continue {
                sink,
                reused,
                dropped,
            } => (sink, reused, dropped),
        }
    } else {
        (Sink::create(out, sweep, &range)?, 0, None)
    };
    let t0 = Instant::now();
    let mut sink = sink;
    let start = sink.next;
    stream(
        &prepared,
        &mut sink,
        start..range.end,
        opts.chunk,
        pool,
        cancel,
        &mut |done| progress(done - range.start, range.end - range.start),
    )?;
    if sink.next < range.end {
        return Err(SweepError::Interrupted {
            done: sink.next - range.start,
            total: range.end - range.start,
        });
    }
    let computed = sink.next - start;
    sink.finish()?;
    Ok(Report {
        reference: prepared.reference,
        computed,
        range,
        seconds: t0.elapsed().as_secs_f64(),
        reused,
        dropped,
        already_complete: false,
    })
}

/// Computes `todo` on the pool and writes the rows through `sink` in index order (all of them
/// unless `cancel` stops it: `sink.next` says how far it got).
fn stream(
    prepared: &Prepared<'_>,
    sink: &mut Sink,
    todo: Range<u64>,
    chunk: u64,
    pool: &rayon::ThreadPool,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(u64),
) -> Result<(), SweepError> {
    let sweep = prepared.sweep;
    let columns = layout(sweep);
    let chunk = chunk.max(1);
    let in_flight_max = 4 * pool.current_num_threads().max(1);
    // Chunks shrink when configurations are slow, so that a chunk takes about a quarter of a
    // second and its rows reach the file within a second, whatever `chunk` asks (the rows are
    // the same bits for any chunking). Multiples of the lane width keep batches full.
    let mut seconds_per_config = 0.0f64;
    let size = |spc: f64| -> u64 {
        if spc <= 0.0 {
            return chunk.min(16);
        }
        let fit = ((CHUNK_SECONDS / spc) as u64 / 8 * 8).max(8);
        fit.min(chunk)
    };
    // Set on Ctrl-C or a write error: workers stop between batches.
    let stop = AtomicBool::new(false);
    let mut result = Ok(());
    pool.in_place_scope(|s| {
        let (tx, rx) = mpsc::channel::<Msg>();
        let mut next_chunk = todo.start;
        let mut in_flight = 0usize;
        let mut ready: BTreeMap<u64, Vec<u8>> = BTreeMap::new();
        let mut last_progress = Instant::now();
        progress(sink.next);
        loop {
            if cancel.load(Ordering::Relaxed) {
                stop.store(true, Ordering::Relaxed);
            }
            while !stop.load(Ordering::Relaxed)
                && in_flight < in_flight_max
                && next_chunk < todo.end
            {
                let a = next_chunk;
                let b = (a + size(seconds_per_config)).min(todo.end);
                next_chunk = b;
                in_flight += 1;
                let (tx, columns, stop) = (tx.clone(), &columns, &stop);
                s.spawn(move |_| run_chunk(prepared, columns, a..b, stop, &tx));
            }
            if in_flight == 0 {
                break;
            }
            match rx.recv_timeout(Duration::from_millis(50)) {
                Ok(Msg::Rows(rows)) => ready.extend(rows),
                Ok(Msg::Done(r, rows, secs)) => {
                    in_flight -= 1;
                    if rows > 0 {
                        let spc = secs / rows as f64;
                        seconds_per_config = if seconds_per_config > 0.0 {
                            0.5 * (seconds_per_config + spc)
                        } else {
                            spc
                        };
                    }
                    if let Err(m) = r {
                        stop.store(true, Ordering::Relaxed);
                        result = Err(SweepError::Internal(m));
                    }
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
            }
            // The rows that can go in index order go now.
            let before = sink.next;
            while let Some(line) = ready.remove(&sink.next) {
                if let Err(e) = sink.write(&line, 1) {
                    stop.store(true, Ordering::Relaxed);
                    if result.is_ok() {
                        result = Err(e);
                    }
                    break;
                }
            }
            if sink.next > before {
                progress(sink.next);
            }
            if last_progress.elapsed() >= Duration::from_millis(100) {
                let _ = sink.flush();
                last_progress = Instant::now();
            }
        }
    });
    sink.flush()?;
    progress(sink.next);
    result
}

/// One chunk on a worker: rows encoded as they finish and sent to the writing thread in
/// batches ([`ROWS_HELD`]); a panic (a bug) is caught and reported, after the rows finished
/// before it, instead of tearing the process down.
fn run_chunk(
    prepared: &Prepared<'_>,
    columns: &[Column],
    range: Range<u64>,
    stop: &AtomicBool,
    tx: &mpsc::Sender<Msg>,
) {
    let sweep = prepared.sweep;
    let t0 = Instant::now();
    let mut rows = Vec::new();
    let mut held_since = Instant::now();
    let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        compute_rows_into(
            sweep,
            prepared.shared.as_ref(),
            range.clone(),
            stop,
            &mut |row| {
                let mut enc = LineEncoder::default();
                enc.push(
                    cells(sweep, columns, &row, &prepared.reference)
                        .iter()
                        .map(|c| c.text()),
                );
                rows.push((row.index, enc.finish()));
                if held_since.elapsed() >= ROWS_HELD {
                    let _ = tx.send(Msg::Rows(std::mem::take(&mut rows)));
                    held_since = Instant::now();
                }
            },
        )
    }));
    let r = run.map_err(|p| {
        let what = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default();
        format!(
            "a worker failed on rows {}..{}: {what}",
            range.start, range.end
        )
    });
    if !rows.is_empty() {
        let _ = tx.send(Msg::Rows(rows));
    }
    let _ = tx.send(Msg::Done(
        r,
        range.end - range.start,
        t0.elapsed().as_secs_f64(),
    ));
}
