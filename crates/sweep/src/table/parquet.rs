//! Parquet sweep tables (parquet crate, Snappy, no Arrow): written from the streamed CSV when
//! a sweep completes, each column typed (INT64 index, DOUBLE numbers with nulls for empty
//! cells, UTF-8 words) and the sweep's first line kept in the key-value metadata, so that
//! reading it back gives the records of the CSV, number texts included.

use std::collections::VecDeque;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use parquet::basic::{Compression, LogicalType, Repetition, Type as Physical};
use parquet::column::reader::ColumnReader;
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use super::csv::CsvRows;
use super::{Record, MAGIC_KEY};
use crate::error::SweepError;

/// Rows per Parquet row group: bounds the memory of writing and reading (≈ 0.5 MB per column).
pub const ROW_GROUP: usize = 65_536;

fn read_err(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::table(path, format!("cannot be read as Parquet: {e}"))
}

fn write_err(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::Io {
        action: "write",
        path: path.to_path_buf(),
        source: std::sync::Arc::new(std::io::Error::other(e.to_string())),
    }
}

/// The rows of a Parquet table, decoded one row group at a time.
pub(super) struct ParquetRows {
    reader: SerializedFileReader<File>,
    path: PathBuf,
    group: usize,
    row: u64,
    pending: VecDeque<Vec<String>>,
    failed: bool,
}

/// One column's decoded values as CSV fields.
fn column_fields(
    reader: ColumnReader,
    rows: usize,
    nullable: bool,
) -> parquet::errors::Result<Vec<String>> {
    let mut defs: Vec<i16> = Vec::with_capacity(rows);
    fn spread<T>(
        values: Vec<T>,
        defs: &[i16],
        nullable: bool,
        text: impl Fn(&T) -> String,
    ) -> Vec<String> {
        if !nullable {
            return values.iter().map(text).collect();
        }
        let mut it = values.iter();
        defs.iter()
            .map(|&d| {
                if d > 0 {
                    it.next().map(&text).unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .collect()
    }
    let d = if nullable { Some(&mut defs) } else { None };
    Ok(match reader {
        ColumnReader::Int64ColumnReader(mut r) => {
            let mut v = Vec::with_capacity(rows);
            r.read_records(rows, d, None, &mut v)?;
            spread(v, &defs, nullable, |x| x.to_string())
        }
        ColumnReader::DoubleColumnReader(mut r) => {
            let mut v = Vec::with_capacity(rows);
            r.read_records(rows, d, None, &mut v)?;
            spread(v, &defs, nullable, |x| hvrs_model::fmt::num(*x))
        }
        ColumnReader::ByteArrayColumnReader(mut r) => {
            let mut v = Vec::with_capacity(rows);
            r.read_records(rows, d, None, &mut v)?;
            spread(v, &defs, nullable, |x: &ByteArray| {
                String::from_utf8_lossy(x.data()).into_owned()
            })
        }
        _ => {
            return Err(parquet::errors::ParquetError::General(
                "column type is not one hvrs writes (INT64, DOUBLE, UTF-8)".into(),
            ))
        }
    })
}

impl ParquetRows {
    /// Opens a Parquet table: (first line, header, rows).
    pub(super) fn open(path: &Path) -> Result<(String, Vec<String>, ParquetRows), SweepError> {
        let f = File::open(path).map_err(|e| read_err(path, e))?;
        let reader = SerializedFileReader::new(f).map_err(|e| read_err(path, e))?;
        let meta = reader.metadata().file_metadata();
        let magic = meta
            .key_value_metadata()
            .and_then(|kv| kv.iter().find(|k| k.key == MAGIC_KEY))
            .and_then(|k| k.value.clone())
            .unwrap_or_default();
        let header: Vec<String> = meta
            .schema_descr()
            .columns()
            .iter()
            .map(|c| c.name().to_string())
            .collect();
        Ok((
            magic,
            header,
            ParquetRows {
                reader,
                path: path.to_path_buf(),
                group: 0,
                row: 0,
                pending: VecDeque::new(),
                failed: false,
            },
        ))
    }

    fn decode_group(&mut self) -> Result<(), SweepError> {
        let rg = self
            .reader
            .get_row_group(self.group)
            .map_err(|e| read_err(&self.path, e))?;
        let rows = rg.metadata().num_rows().max(0) as usize;
        if rows > 4 * ROW_GROUP {
            return Err(read_err(
                &self.path,
                format!(
                    "row group {} holds {rows} rows; hvrs writes at most {ROW_GROUP}",
                    self.group
                ),
            ));
        }
        let ncol = rg.num_columns();
        let mut cols = Vec::with_capacity(ncol);
        for i in 0..ncol {
            let nullable = rg.metadata().column(i).column_descr().max_def_level() > 0;
            let r = rg
                .get_column_reader(i)
                .map_err(|e| read_err(&self.path, e))?;
            let f = column_fields(r, rows, nullable).map_err(|e| {
                read_err(
                    &self.path,
                    format!("row group {}, column {i}: {e}", self.group),
                )
            })?;
            if f.len() != rows {
                return Err(read_err(
                    &self.path,
                    format!(
                        "row group {}, column {i} holds {} of {rows} rows",
                        self.group,
                        f.len()
                    ),
                ));
            }
            cols.push(f);
        }
        let mut iters: Vec<_> = cols.into_iter().map(|c| c.into_iter()).collect();
        for _ in 0..rows {
            let fields: Vec<String> = iters
                .iter_mut()
                .map(|c| c.next().unwrap_or_default())
                .collect();
            self.pending.push_back(fields);
        }
        self.group += 1;
        Ok(())
    }
}

impl Iterator for ParquetRows {
    type Item = Result<Record, SweepError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(fields) = self.pending.pop_front() {
                self.row += 1;
                return Some(Ok(Record {
                    fields,
                    line: self.row,
                    end: 0,
                    complete: true,
                }));
            }
            if self.failed || self.group >= self.reader.num_row_groups() {
                return None;
            }
            if let Err(e) = self.decode_group() {
                self.failed = true;
                return Some(Err(e));
            }
        }
    }
}

/// How a column is stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    /// The configuration index (INT64, required).
    Index,
    /// Numbers whose shortest text gives back the cell (DOUBLE, nullable).
    Number,
    /// Anything else (UTF-8, nullable).
    Text,
}

fn is_number(s: &str) -> bool {
    s.parse::<f64>().is_ok_and(|v| hvrs_model::fmt::num(v) == s)
}

/// Column kinds of a CSV table, from one pass over its rows.
fn infer_kinds(csv: &Path, ncol: usize) -> Result<Vec<Kind>, SweepError> {
    let mut kinds = vec![Kind::Number; ncol];
    kinds[0] = Kind::Index;
    let (_, _, rows) = CsvRows::open(csv)?;
    for r in rows {
        let r = r?;
        let f = &r.fields;
        if f.len() != ncol {
            return Err(SweepError::table(
                csv,
                format!("line {}: {} fields, the header has {ncol}", r.line, f.len()),
            ));
        }
        if f[0].parse::<i64>().is_err() {
            return Err(SweepError::table(
                csv,
                format!("line {}: index '{}' is not a whole number", r.line, f[0]),
            ));
        }
        for (k, v) in kinds.iter_mut().zip(f).skip(1) {
            if *k == Kind::Number && !v.is_empty() && !is_number(v) {
                *k = Kind::Text;
            }
        }
    }
    Ok(kinds)
}

fn schema(header: &[String], kinds: &[Kind]) -> parquet::errors::Result<Type> {
    let fields = header
        .iter()
        .zip(kinds)
        .map(|(name, kind)| {
            let b = match kind {
                Kind::Index => Type::primitive_type_builder(name, Physical::INT64)
                    .with_repetition(Repetition::REQUIRED),
                Kind::Number => Type::primitive_type_builder(name, Physical::DOUBLE)
                    .with_repetition(Repetition::OPTIONAL),
                Kind::Text => Type::primitive_type_builder(name, Physical::BYTE_ARRAY)
                    .with_repetition(Repetition::OPTIONAL)
                    .with_logical_type(Some(LogicalType::String)),
            };
            b.build().map(Arc::new)
        })
        .collect::<parquet::errors::Result<Vec<_>>>()?;
    Type::group_type_builder("hvrs_sweep")
        .with_fields(fields)
        .build()
}

/// Column buffers of one row group.
enum Buffer {
    Index(Vec<i64>),
    Number(Vec<f64>, Vec<i16>),
    Text(Vec<ByteArray>, Vec<i16>),
}

impl Buffer {
    fn new(kind: Kind) -> Buffer {
        match kind {
            Kind::Index => Buffer::Index(Vec::new()),
            Kind::Number => Buffer::Number(Vec::new(), Vec::new()),
            Kind::Text => Buffer::Text(Vec::new(), Vec::new()),
        }
    }

    fn push(&mut self, cell: String) {
        match self {
            Buffer::Index(v) => v.push(cell.parse().unwrap_or_default()),
            Buffer::Number(_, d) | Buffer::Text(_, d) if cell.is_empty() => d.push(0),
            Buffer::Number(v, d) => {
                v.push(cell.parse().unwrap_or(f64::NAN));
                d.push(1);
            }
            Buffer::Text(v, d) => {
                v.push(ByteArray::from(cell.into_bytes()));
                d.push(1);
            }
        }
    }

    fn clear(&mut self) {
        match self {
            Buffer::Index(v) => v.clear(),
            Buffer::Number(v, d) => {
                v.clear();
                d.clear()
            }
            Buffer::Text(v, d) => {
                v.clear();
                d.clear()
            }
        }
    }
}

fn flush_group(
    w: &mut SerializedFileWriter<File>,
    bufs: &mut [Buffer],
) -> parquet::errors::Result<()> {
    let mut rg = w.next_row_group()?;
    for b in bufs.iter_mut() {
        let Some(mut col) = rg.next_column()? else {
            break;
        };
        match b {
            Buffer::Index(v) => {
                col.typed::<Int64Type>().write_batch(v, None, None)?;
            }
            Buffer::Number(v, d) => {
                col.typed::<DoubleType>().write_batch(v, Some(d), None)?;
            }
            Buffer::Text(v, d) => {
                col.typed::<ByteArrayType>().write_batch(v, Some(d), None)?;
            }
        }
        col.close()?;
        b.clear();
    }
    rg.close()?;
    Ok(())
}

/// The temporary name a table is written under before it is renamed into place.
pub fn writing_path(out: &Path) -> PathBuf {
    let mut s = out.as_os_str().to_owned();
    s.push(".writing");
    PathBuf::from(s)
}

/// Writes the CSV table `csv` (first line, header, rows) as the Parquet file `out`, atomically:
/// into `out.writing`, synced, then renamed. Memory is one row group whatever the row count.
pub fn csv_to_parquet(csv: &Path, out: &Path) -> Result<(), SweepError> {
    let (magic, header, rows) = CsvRows::open(csv)?;
    if header.len() < 2 || header[0] != "index" {
        return Err(SweepError::table(csv, "has no sweep header (index, …)"));
    }
    let kinds = infer_kinds(csv, header.len())?;
    let tmp = writing_path(out);
    let perr = |e: parquet::errors::ParquetError| write_err(&tmp, e);
    let schema = Arc::new(schema(&header, &kinds).map_err(perr)?);
    let props = WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_created_by(format!("hvrs {}", env!("CARGO_PKG_VERSION")))
        .set_key_value_metadata(Some(vec![KeyValue::new(MAGIC_KEY.to_string(), magic)]))
        .set_max_row_group_row_count(Some(ROW_GROUP))
        .build();
    let file = File::create(&tmp).map_err(|e| write_err(&tmp, e))?;
    let mut w = SerializedFileWriter::new(file, schema, Arc::new(props)).map_err(perr)?;
    let mut bufs: Vec<Buffer> = kinds.iter().map(|&k| Buffer::new(k)).collect();
    let mut in_group = 0;
    for r in rows {
        for (b, cell) in bufs.iter_mut().zip(r?.fields) {
            b.push(cell);
        }
        in_group += 1;
        if in_group == ROW_GROUP {
            flush_group(&mut w, &mut bufs).map_err(perr)?;
            in_group = 0;
        }
    }
    if in_group > 0 {
        flush_group(&mut w, &mut bufs).map_err(perr)?;
    }
    let file = w.into_inner().map_err(perr)?;
    file.sync_all().map_err(|e| write_err(&tmp, e))?;
    std::fs::rename(&tmp, out).map_err(|e| write_err(out, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> hvrs_model::files::ScratchDir {
        hvrs_model::files::ScratchDir::new(&format!("table-{name}")).expect("tmp")
    }

    fn lines(path: &Path) -> Vec<String> {
        let line = |f: &[String]| {
            String::from_utf8(super::super::encode_line(f))
                .expect("utf8")
                .trim_end_matches('\n')
                .to_string()
        };
        let r = super::super::TableReader::open(path).expect("open");
        let mut out = vec![r.magic.clone(), line(&r.header)];
        for rec in r {
            out.push(line(&rec.expect("row").fields));
        }
        out
    }

    #[test]
    fn parquet_gives_back_the_csv_text_to_the_byte() {
        let d = tmp("roundtrip");
        let mut text = String::from("# hvrs-sweep v1 spec=0123456789abcdef configs=5\n");
        text.push_str("index,law,l_h,status,rms,chg\n");
        text.push_str("0,passive,inf,ok,1.25,-0\n");
        text.push_str("1,skyhook,0.008,\"refused: dt, \"\"quoted\"\"\",,\n");
        // The CSV writer's shortest round-trip text (Rust's `{}`), extremes included.
        text.push_str(&format!(
            "2,1e3,-inf,ok,NaN,{}\n",
            hvrs_model::fmt::num(5e-324)
        ));
        text.push_str(&format!(
            "3,,0.1,ok,0.30000000000000004,{}\n",
            hvrs_model::fmt::num(f64::MIN)
        ));
        text.push_str("4,passive,2,ok,3,\n");
        let csv = d.join("t.csv");
        std::fs::write(&csv, &text).expect("csv");
        let pq = d.join("t.parquet");
        csv_to_parquet(&csv, &pq).expect("convert");
        use super::super::Format;
        assert_eq!(Format::sniff(&pq).expect("sniff"), Format::Parquet);
        assert_eq!(lines(&pq).join("\n") + "\n", text);
        // "1e3" is not the shortest form of 1000, so the word column stays text.
        let r = SerializedFileReader::new(File::open(&pq).expect("f")).expect("reader");
        let types: Vec<Physical> = r
            .metadata()
            .file_metadata()
            .schema_descr()
            .columns()
            .iter()
            .map(|c| c.physical_type())
            .collect();
        use Physical::*;
        assert_eq!(
            types,
            vec![INT64, BYTE_ARRAY, DOUBLE, BYTE_ARRAY, DOUBLE, DOUBLE]
        );
        assert!(!writing_path(&pq).exists());
    }

    #[test]
    fn many_row_groups_read_back_in_order() {
        let d = tmp("groups");
        let n = ROW_GROUP * 2 + 17;
        let mut text = String::from("# hvrs-sweep v1 spec=0 configs=9\nindex,x,status\n");
        for i in 0..n {
            text.push_str(&format!("{i},{},ok\n", i as f64 * 0.1));
        }
        let csv = d.join("g.csv");
        std::fs::write(&csv, &text).expect("csv");
        let pq = d.join("g.parquet");
        csv_to_parquet(&csv, &pq).expect("convert");
        let r = SerializedFileReader::new(File::open(&pq).expect("f")).expect("reader");
        assert_eq!(r.num_row_groups(), 3);
        assert_eq!(lines(&pq).join("\n") + "\n", text);
    }

    #[test]
    fn damaged_tables_are_errors_not_panics() {
        let d = tmp("damaged");
        let text = "# hvrs-sweep v1 spec=0 configs=2\nindex,x\n0,1\n1,2\n";
        let csv = d.join("a.csv");
        std::fs::write(&csv, text).expect("csv");
        let pq = d.join("a.parquet");
        csv_to_parquet(&csv, &pq).expect("convert");
        let bytes = std::fs::read(&pq).expect("read");
        for cut in [4, bytes.len() / 2, bytes.len() - 9, bytes.len() - 1] {
            let bad = d.join(format!("cut{cut}.parquet"));
            std::fs::write(&bad, &bytes[..cut]).expect("w");
            let got: Result<Vec<Record>, SweepError> =
                super::super::TableReader::open(&bad).and_then(|l| l.collect());
            assert!(got.is_err(), "a file cut at {cut} bytes is refused");
        }
        let short = d.join("short.csv");
        std::fs::write(&short, "# hvrs-sweep v1 spec=0 configs=1\nindex,x\n0\n").expect("w");
        let e = csv_to_parquet(&short, &d.join("s.parquet")).expect_err("short row");
        assert!(e.to_string().contains("1 fields, the header has 2"), "{e}");
        assert!(!d.join("s.parquet").exists() && !writing_path(&d.join("s.parquet")).exists());
    }
}
