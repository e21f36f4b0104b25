//! `hvrs parameters`: every parameter of the table in `hvrs-model` — name, unit, allowed range,
//! paper-bench value and meaning — as a table or as JSON for tools.

use std::io::Write;

use hvrs_model::params::{Bench, TABLE};
use serde_json::json;

use crate::CliError;

/// Arguments of `hvrs parameters`.
#[derive(Debug, clap::Args)]
pub struct ParametersArgs {
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// How to print the list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned columns for reading.
    Table,
    /// A JSON list of objects with name, section, unit, range, default, doc.
    Json,
}

fn bench_json(b: Bench) -> serde_json::Value {
    match b {
        Bench::Unset => serde_json::Value::Null,
        Bench::Real(v) if v.is_finite() => json!(v),
        Bench::Real(v) => json!(hvrs_model::fmt::num(v)),
        Bench::Whole(v) => json!(v),
        Bench::Word(w) => json!(w),
        Bench::Flag(f) => json!(f),
    }
}

fn bench_text(b: Bench) -> String {
    match b {
        Bench::Unset => "–".into(),
        Bench::Real(v) => hvrs_model::fmt::num(v),
        Bench::Whole(v) => v.to_string(),
        Bench::Word(w) => w.into(),
        Bench::Flag(f) => f.to_string(),
    }
}

/// Runs the command.
pub fn run(args: &ParametersArgs) -> Result<(), CliError> {
    let mut o = std::io::stdout().lock();
    match args.format {
        Format::Json => {
            let list: Vec<_> = TABLE
                .iter()
                .map(|d| {
                    json!({
                        "name": d.dotted(),
                        "section": d.section.name(),
                        "unit": d.unit,
                        "range": d.kind.describe(),
                        "default": bench_json(d.bench),
                        "doc": d.doc,
                    })
                })
                .collect();
            let _ = writeln!(
                o,
                "{}",
                serde_json::to_string_pretty(&list).unwrap_or_default()
            );
        }
        Format::Table => {
            let _ = writeln!(
                o,
                "{:<24} {:<10} {:<14} {:<32} meaning",
                "parameter", "unit", "paper-bench", "allowed"
            );
            for d in TABLE {
                let _ = writeln!(
                    o,
                    "{:<24} {:<10} {:<14} {:<32} {}",
                    d.dotted(),
                    if d.unit.is_empty() { "–" } else { d.unit },
                    bench_text(d.bench),
                    d.kind.describe(),
                    d.doc
                );
            }
        }
    }
    Ok(())
}
