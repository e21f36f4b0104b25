//! Runs a sweep (or one shard of it) in parallel and streams the rows to disk in index order:
//! windows of chunks are computed by rayon, then written and flushed before the next window,
//! so memory stays bounded and a kill loses at most the window in flight.

use std::ops::Range;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;

use crate::error::SweepError;
use crate::output::{format_row, CsvSink};
use crate::run::{compute_rows, reference, Reference, Row, SharedRoad};
use crate::spec::{Analysis, Sweep};

/// How to run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Shard (i, n): the i-th of n contiguous slices.
    pub shard: Option<(u64, u64)>,
    /// Continue `FILE.partial`.
    pub resume: bool,
    /// Configurations per parallel task.
    pub chunk: u64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            shard: None,
            resume: false,
            chunk: 64,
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
        .map_err(|_| bad("i must be a whole number"))?;
    let n: u64 = n
        .trim()
        .parse()
        .map_err(|_| bad("n must be a whole number"))?;
    if n == 0 {
        return Err(bad("n must be ≥ 1"));
    }
    if i >= n {
        return Err(bad(&format!(
            "i = {i} is out of range: must be < n = {n} (shards are 0..{n})"
        )));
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
}

/// The shared paired road, when the analysis needs time-domain runs.
pub fn shared_road(sweep: &Sweep) -> Result<Option<SharedRoad>, SweepError> {
    if sweep.analysis == Analysis::Stationary {
        return Ok(None);
    }
    let base = hvrs_model::Config::from_raw(&sweep.baseline)?;
    Ok(Some(SharedRoad::new(&base)?))
}

/// Computes rows of a range in parallel, in order (for in-memory use, e.g. from Python).
pub fn collect(
    sweep: &Sweep,
    range: Range<u64>,
    chunk: u64,
    cancel: &AtomicBool,
) -> Result<(Reference, Vec<Row>), SweepError> {
    let shared = shared_road(sweep)?;
    let reference = reference(sweep, shared.as_ref())
        .map_err(|e| SweepError::spec("reference", e.to_string()))?;
    let starts: Vec<u64> = (range.start..range.end)
        .step_by(chunk.max(1) as usize)
        .collect();
    let parts: Vec<Vec<Row>> = starts
        .par_iter()
        .map(|&a| {
            if cancel.load(Ordering::Relaxed) {
                return Vec::new();
            }
            compute_rows(sweep, shared.as_ref(), a..(a + chunk).min(range.end))
        })
        .collect();
    if cancel.load(Ordering::Relaxed) {
        return Err(SweepError::Interrupted {
            done: 0,
            total: range.end - range.start,
        });
    }
    Ok((reference, parts.into_iter().flatten().collect()))
}

/// Runs the sweep into `out` (CSV), calling `progress(done, total)` after each window.
pub fn run_to_file(
    sweep: &Sweep,
    out: &Path,
    opts: Options,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Report, SweepError> {
    let range = shard_range(sweep.count, opts.shard);
    let mut sink = if opts.resume {
        CsvSink::resume(out, sweep, &range)?
    } else {
        CsvSink::create(out, sweep, &range)?
    };
    let shared = shared_road(sweep)?;
    let reference = reference(sweep, shared.as_ref())
        .map_err(|e| SweepError::spec("reference", e.to_string()))?;
    let chunk = opts.chunk.max(1);
    let window = chunk * 8 * rayon::current_num_threads().max(1) as u64;
    let total = range.end - range.start;
    let t0 = Instant::now();
    let mut computed = 0;
    progress(sink.next - range.start, total);
    while sink.next < range.end {
        if cancel.load(Ordering::Relaxed) {
            return Err(SweepError::Interrupted {
                done: sink.next - range.start,
                total,
            });
        }
        let end = (sink.next + window).min(range.end);
        let starts: Vec<u64> = (sink.next..end).step_by(chunk as usize).collect();
        let lines: Vec<Vec<String>> = starts
            .par_iter()
            .map(|&a| {
                compute_rows(sweep, shared.as_ref(), a..(a + chunk).min(end))
                    .iter()
                    .map(|r| format_row(sweep, r, &reference))
                    .collect()
            })
            .collect();
        let flat: Vec<String> = lines.into_iter().flatten().collect();
        computed += flat.len() as u64;
        sink.write_rows(&flat)?;
        progress(sink.next - range.start, total);
    }
    sink.finish()?;
    Ok(Report {
        reference,
        computed,
        range,
        seconds: t0.elapsed().as_secs_f64(),
    })
}
