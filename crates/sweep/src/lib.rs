//! hvrs-sweep: thousands of configurations in parallel, exact stationary RMS, streamed to disk.
//! Rows are bit-identical whatever the thread count, chunking or shard split.
#![warn(missing_docs)]

pub mod batch;
pub mod bench;
pub mod driver;
pub mod error;
pub mod freqsum;
pub mod output;
pub mod pareto;
pub mod run;
pub mod spec;
pub mod summary;
pub mod table;

pub use driver::{parse_shard, run_to_file, Options};
pub use error::SweepError;
pub use spec::Sweep;
