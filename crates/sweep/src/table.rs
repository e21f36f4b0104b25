//! Sweep tables on disk, CSV or Parquet chosen by the file's extension. Rows are always
//! streamed as CSV text to `FILE.partial` (a kill keeps every finished row); a Parquet output
//! is made from that text when the sweep completes, with each column typed (INT64 index,
//! DOUBLE numbers with nulls for empty cells, UTF-8 words) and the sweep's first line kept in
//! the file's key-value metadata, so that reading it back gives the CSV text to the byte.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{BufRead, BufReader, Lines};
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

use crate::error::SweepError;

/// Key of the Parquet key-value metadata entry holding the sweep's first line.
pub const MAGIC_KEY: &str = "hvrs.sweep";

/// Rows per Parquet row group: bounds the memory of writing and reading (≈ 0.5 MB per column).
pub const ROW_GROUP: usize = 65_536;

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
            _ => Err(SweepError::Output(format!(
                "--out {}: extension '{ext}' is not a table format: use .csv or .parquet",
                path.display()
            ))),
        }
    }

    /// The format of an existing file, by its first bytes (`PAR1` for Parquet).
    pub fn sniff(path: &Path) -> Result<Format, SweepError> {
        let mut head = [0u8; 4];
        let n = File::open(path)
            .and_then(|mut f| std::io::Read::read(&mut f, &mut head))
            .map_err(|e| read_err(path, e))?;
        Ok(if n == 4 && &head == b"PAR1" {
            Format::Parquet
        } else {
            Format::Csv
        })
    }
}

fn read_err(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::Output(format!("cannot read {}: {e}", path.display()))
}

fn write_err(path: &Path, e: impl std::fmt::Display) -> SweepError {
    SweepError::Output(format!("cannot write {}: {e}", path.display()))
}

/// Splits one CSV line into fields (double quotes protect commas; `""` is a quote).
pub fn split_csv(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

/// Quotes a CSV field when it holds a comma, a quote or a line break.
pub fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
    } else {
        s.to_string()
    }
}

/// The lines of a table file (first line, header, rows) whatever its format.
pub enum TableLines {
    /// A CSV file, read line by line.
    Csv(Lines<BufReader<File>>, PathBuf),
    /// A Parquet file, decoded one row group at a time.
    Parquet(Box<ParquetLines>),
}

impl TableLines {
    /// Opens a CSV or Parquet table (recognised by its content, not its name).
    pub fn open(path: &Path) -> Result<TableLines, SweepError> {
        if path.is_dir() {
            return Err(SweepError::Output(format!(
                "{} is a directory, expected a sweep table",
                path.display()
            )));
        }
        match Format::sniff(path)? {
            Format::Csv => {
                let f = File::open(path).map_err(|e| read_err(path, e))?;
                Ok(TableLines::Csv(
                    BufReader::new(f).lines(),
                    path.to_path_buf(),
                ))
            }
            Format::Parquet => Ok(TableLines::Parquet(Box::new(ParquetLines::open(path)?))),
        }
    }
}

impl Iterator for TableLines {
    type Item = Result<String, SweepError>;

    fn next(&mut self) -> Option<Self::Item> {
        match self {
            TableLines::Csv(lines, path) => lines.next().map(|l| l.map_err(|e| read_err(path, e))),
            TableLines::Parquet(p) => p.next(),
        }
    }
}

/// A Parquet table read back as the CSV lines it was made from.
pub struct ParquetLines {
    reader: SerializedFileReader<File>,
    path: PathBuf,
    group: usize,
    pending: VecDeque<String>,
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
            spread(v, &defs, nullable, |x| format!("{x}"))
        }
        ColumnReader::ByteArrayColumnReader(mut r) => {
            let mut v = Vec::with_capacity(rows);
            r.read_records(rows, d, None, &mut v)?;
            spread(v, &defs, nullable, |x: &ByteArray| {
                quote(&String::from_utf8_lossy(x.data()))
            })
        }
        _ => {
            return Err(parquet::errors::ParquetError::General(
                "column type is not one hvrs writes (INT64, DOUBLE, UTF-8)".into(),
            ))
        }
    })
}

impl ParquetLines {
    /// Opens a Parquet file; the first two lines are the sweep's first line and the header.
    pub fn open(path: &Path) -> Result<ParquetLines, SweepError> {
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
        Ok(ParquetLines {
            reader,
            path: path.to_path_buf(),
            group: 0,
            pending: VecDeque::from([magic, header.join(",")]),
            failed: false,
        })
    }

    fn decode_group(&mut self) -> Result<(), SweepError> {
        let rg = self
            .reader
            .get_row_group(self.group)
            .map_err(|e| read_err(&self.path, e))?;
        let rows = rg.metadata().num_rows().max(0) as usize;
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
            self.pending.push_back(fields.join(","));
        }
        self.group += 1;
        Ok(())
    }
}

impl Iterator for ParquetLines {
    type Item = Result<String, SweepError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(l) = self.pending.pop_front() {
                return Some(Ok(l));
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
    s.parse::<f64>().is_ok_and(|v| format!("{v}") == s)
}

/// Column kinds of a CSV table, from one pass over its rows.
fn infer_kinds(csv: &Path, ncol: usize) -> Result<Vec<Kind>, SweepError> {
    let mut kinds = vec![Kind::Number; ncol];
    kinds[0] = Kind::Index;
    for (n, l) in TableLines::open(csv)?.enumerate().skip(2) {
        let l = l?;
        let f = split_csv(&l);
        if f.len() != ncol {
            return Err(SweepError::Output(format!(
                "{} line {}: {} fields, the header has {ncol}",
                csv.display(),
                n + 1,
                f.len()
            )));
        }
        if f[0].parse::<i64>().is_err() {
            return Err(SweepError::Output(format!(
                "{} line {}: index '{}' is not a whole number",
                csv.display(),
                n + 1,
                f[0]
            )));
        }
        for (k, v) in kinds.iter_mut().zip(&f).skip(1) {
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
    let mut lines = TableLines::open(csv)?;
    let magic = lines.next().transpose()?.unwrap_or_default();
    let header: Vec<String> = split_csv(&lines.next().transpose()?.unwrap_or_default());
    if header.len() < 2 || header[0] != "index" {
        return Err(SweepError::Output(format!(
            "{} has no sweep header (index, ...)",
            csv.display()
        )));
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
    for l in lines {
        for (b, cell) in bufs.iter_mut().zip(split_csv(&l?)) {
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

/// Puts a finished CSV table `csv` in place as `out` in the format `out`'s extension asks for:
/// renamed for CSV, converted (then the CSV removed) for Parquet.
pub fn finish_table(csv: &Path, out: &Path) -> Result<(), SweepError> {
    match Format::of(out)? {
        Format::Csv => std::fs::rename(csv, out).map_err(|e| write_err(out, e)),
        Format::Parquet => {
            csv_to_parquet(csv, out)?;
            std::fs::remove_file(csv).map_err(|e| write_err(csv, e))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("hvrs-table-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("tmp");
        d
    }

    fn lines(path: &Path) -> Vec<String> {
        TableLines::open(path)
            .expect("open")
            .collect::<Result<_, _>>()
            .expect("lines")
    }

    #[test]
    fn parquet_gives_back_the_csv_text_to_the_byte() {
        let d = tmp("roundtrip");
        let mut text = String::from("# hvrs-sweep v1 spec=0123456789abcdef configs=5\n");
        text.push_str("index,law,l_h,status,rms,chg\n");
        text.push_str("0,passive,inf,ok,1.25,-0\n");
        text.push_str("1,skyhook,0.008,\"refused: dt, \"\"quoted\"\"\",,\n");
        // The CSV writer's shortest round-trip text (Rust's `{}`), extremes included.
        text.push_str(&format!("2,1e3,-inf,ok,NaN,{}\n", 5e-324));
        text.push_str(&format!("3,,0.1,ok,0.30000000000000004,{}\n", f64::MIN));
        text.push_str("4,passive,2,ok,3,\n");
        let csv = d.join("t.csv");
        std::fs::write(&csv, &text).expect("csv");
        let pq = d.join("t.parquet");
        csv_to_parquet(&csv, &pq).expect("convert");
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
        let mut text = String::from("# first\nindex,x,status\n");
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
        let text = "# x\nindex,x\n0,1\n1,2\n";
        let csv = d.join("a.csv");
        std::fs::write(&csv, text).expect("csv");
        let pq = d.join("a.parquet");
        csv_to_parquet(&csv, &pq).expect("convert");
        let bytes = std::fs::read(&pq).expect("read");
        for cut in [4, bytes.len() / 2, bytes.len() - 9, bytes.len() - 1] {
            let bad = d.join(format!("cut{cut}.parquet"));
            std::fs::write(&bad, &bytes[..cut]).expect("w");
            let got: Result<Vec<String>, SweepError> =
                TableLines::open(&bad).and_then(|l| l.collect());
            assert!(got.is_err(), "a file cut at {cut} bytes is refused");
        }
        let short = d.join("short.csv");
        std::fs::write(&short, "# x\nindex,x\n0\n").expect("w");
        let e = csv_to_parquet(&short, &d.join("s.parquet")).expect_err("short row");
        assert!(e.to_string().contains("1 fields, the header has 2"), "{e}");
        assert!(!d.join("s.parquet").exists() && !writing_path(&d.join("s.parquet")).exists());
    }
}
