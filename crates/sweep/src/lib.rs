//! hvrs-sweep: thousands of configurations in parallel, exact stationary RMS, streamed to disk.
//! Rows are bit-identical whatever the thread count, chunking or shard split.
//!
//! Layout, by job: [`spec`] (the sweep spec and its axes), [`rows`] (one row per
//! configuration, batched where the engine can), [`status`] and [`columns`] (what a row holds,
//! derived from the metric schema), [`table`] (CSV and Parquet files), [`sink`] (the output
//! being written, resumed and locked), [`driver`] (parallel runs streamed in order),
//! [`merge`], [`summary`] and [`pareto`], [`freqsum`], [`bench`], [`threads`] (worker pools).
#![warn(missing_docs)]

pub mod analysis;
pub mod bench;
pub mod columns;
pub mod driver;
pub mod error;
pub mod evaluate;
pub mod freqsum;
pub mod merge;
pub mod objectives;
pub mod optimize;
pub mod pareto;
pub mod reads;
pub mod rows;
pub mod sink;
pub mod spec;
pub mod status;
pub mod summary;
pub mod table;
pub mod threads;

pub use driver::{parse_shard, run_to_file, Options, Prepared};
pub use error::SweepError;
pub use spec::Sweep;
pub use status::Status;
