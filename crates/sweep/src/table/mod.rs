//! Sweep tables on disk, CSV or Parquet chosen by the file's extension and recognised by its
//! content. A table is the sweep's first line (`# hvrs-sweep v1 spec=… configs=…`), a header
//! and one record per configuration. Rows are always streamed as CSV to `FILE.partial` (a kill
//! keeps every finished row); a Parquet output is made from that text when the sweep completes
//! and reads back as the same records. Every read is bounded: a line longer than
//! [`MAX_LINE`] bytes is refused, never buffered.

mod csv;
mod parquet;

use std::fs::File;
use std::path::Path;

pub use self::csv::{encode_line, Bounded, LineEncoder, SpanReader, MAX_LINE};
pub use self::parquet::{csv_to_parquet, writing_path, ROW_GROUP};

use crate::error::SweepError;

/// Key of the Parquet key-value metadata entry holding the sweep's first line.
pub const MAGIC_KEY: &str = "hvrs.sweep";

/// What every sweep table's first line starts with.
pub const MAGIC_PREFIX: &str = "# hvrs-sweep v1 ";

/// Table file formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Comma-separated text: the sweep's first line, a header, one row per line.
    Csv,
    /// Apache Parquet, Snappy-compressed columns.
    Parquet,
}

impl Format {
    /// The format an output path asks for, or a message naming the allowed extensions.
    pub fn of(path: &Path) -> Result<Format, SweepError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        match ext.as_str() {
            "csv" => Ok(Format::Csv),
            "parquet" | "pq" => Ok(Format::Parquet),
            _ => Err(SweepError::table(
                path,
                format!("extension '{ext}' is not a table format: use .csv or .parquet"),
            )),
        }
    }

    /// The format of an existing file, by its first bytes (`PAR1` for Parquet).
    pub fn sniff(path: &Path) -> Result<Format, SweepError> {
        let mut head = [0u8; 4];
        let n = File::open(path)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
            .map_err(|e| SweepError::io("read", path, e))?;
        Ok(if n == 4 && &head == b"PAR1" {
            Format::Parquet
        } else {
            Format::Csv
        })
    }
}

/// One row of a table as read back.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// The fields, unquoted.
    pub fields: Vec<String>,
    /// Where the row is: its line number in a CSV file, its row number in a Parquet file.
    pub line: u64,
    /// CSV: the byte offset just past the row (where a resumed file is cut); Parquet: 0.
    pub end: u64,
    /// CSV: false for a last line without its line break (a row cut by a kill or a full disk).
    pub complete: bool,
}

enum Rows {
    Csv(Box<self::csv::CsvRows>),
    Parquet(Box<self::parquet::ParquetRows>),
}

/// A sweep table read back: its first line, its header, then its rows one at a time.
pub struct TableReader {
    /// The sweep's first line (`# hvrs-sweep v1 spec=… configs=…`).
    pub magic: String,
    /// The column names.
    pub header: Vec<String>,
    /// CSV: the byte offset where the rows start (after the header); Parquet: 0.
    pub header_end: u64,
    rows: Rows,
}

impl TableReader {
    /// Opens a CSV or Parquet sweep table (recognised by its content, not its name); refuses a
    /// file that is not one.
    pub fn open(path: &Path) -> Result<TableReader, SweepError> {
        if path.is_dir() {
            return Err(SweepError::table(
                path,
                "is a directory, expected a sweep table",
            ));
        }
        let (magic, header, header_end, rows) = match Format::sniff(path)? {
            Format::Csv => {
                let (magic, header, rows) = self::csv::CsvRows::open(path)?;
                (magic, header, rows.start(), Rows::Csv(Box::new(rows)))
            }
            Format::Parquet => {
                let (magic, header, rows) = self::parquet::ParquetRows::open(path)?;
                (magic, header, 0, Rows::Parquet(Box::new(rows)))
            }
        };
        if !magic.starts_with(MAGIC_PREFIX) || header.first().map(String::as_str) != Some("index") {
            return Err(SweepError::table(path, "is not an hvrs sweep output"));
        }
        Ok(TableReader {
            magic,
            header,
            header_end,
            rows,
        })
    }

    /// The number of configurations the first line announces.
    pub fn configs(&self) -> Option<u64> {
        self.magic
            .split_whitespace()
            .find_map(|w| w.strip_prefix("configs="))
            .and_then(|v| v.parse().ok())
    }

    /// Calls `visit` with every row and (CSV) the byte offset just past it, 0 for Parquet:
    /// the rows lent, not copied, for a pass that reads a few fields of each (a summary).
    pub fn for_each_row(
        self,
        mut visit: impl FnMut(RowRef<'_>, u64) -> Result<(), SweepError>,
    ) -> Result<(), SweepError> {
        match self.rows {
            Rows::Csv(mut r) => {
                while let Some(row) = r.next_borrowed() {
                    let (record, end) = row?;
                    visit(RowRef::Csv(record), end)?;
                }
            }
            Rows::Parquet(r) => {
                for row in *r {
                    let rec = row?;
                    visit(RowRef::Fields(&rec.fields), rec.end)?;
                }
            }
        }
        Ok(())
    }
}

impl Iterator for TableReader {
    type Item = Result<Record, SweepError>;

    fn next(&mut self) -> Option<Self::Item> {
        match &mut self.rows {
            Rows::Csv(r) => r.next(),
            Rows::Parquet(r) => r.next(),
        }
    }
}

/// A row lent by [`TableReader::for_each_row`]: the CSV parser's record (nothing copied) or a
/// Parquet row's fields.
pub enum RowRef<'a> {
    /// A CSV row as the parser holds it.
    Csv(&'a ::csv::StringRecord),
    /// A row already split into fields.
    Fields(&'a [String]),
}

impl RowRef<'_> {
    /// Field `i`, if the row has it.
    pub fn get(&self, i: usize) -> Option<&str> {
        match self {
            RowRef::Csv(r) => r.get(i),
            RowRef::Fields(f) => f.get(i).map(String::as_str),
        }
    }

    /// Every field, copied.
    pub fn to_vec(&self) -> Vec<String> {
        match self {
            RowRef::Csv(r) => r.iter().map(String::from).collect(),
            RowRef::Fields(f) => f.to_vec(),
        }
    }
}

/// Puts a finished CSV table `csv` in place as `out` in the format `out`'s extension asks for:
/// renamed for CSV, converted (then the CSV removed) for Parquet.
pub fn finish_table(csv: &Path, out: &Path) -> Result<(), SweepError> {
    match Format::of(out)? {
        Format::Csv => std::fs::rename(csv, out).map_err(|e| SweepError::io("create", out, e)),
        Format::Parquet => {
            csv_to_parquet(csv, out)?;
            std::fs::remove_file(csv).map_err(|e| SweepError::io("remove", csv, e))
        }
    }
}
