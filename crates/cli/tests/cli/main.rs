//! The command line as a user drives it, one module per topic in one test binary: simulate
//! and its outputs, sweeps (kills, resume, shards, Parquet, plots), reproduce and dyno, and the
//! reliability suite (every bad input, fuzzing, resource limits).

mod common;
mod guarantees;
mod optimize;
mod reliability;
mod reproduce;
mod simulate;
mod sweep;
