//! CSV sweep tables through the `csv` crate: records written with its quoting (fields holding a
//! comma, a quote or a line break are quoted), read back with a bound on every line.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use super::Record;
use crate::error::SweepError;

/// The longest line a table may have, bytes: a row of a sweep is a few hundred bytes, so a
/// longer "line" is not a sweep table (`/dev/zero`, a binary file) and is refused unread.
pub const MAX_LINE: usize = 1 << 20;

/// Longest first line (`# hvrs-sweep v1 spec=… configs=… inputs=…`), bytes.
const MAX_FIRST_LINE: u64 = 64 << 10;

/// Reads through `inner`, failing once a line grows past [`MAX_LINE`] bytes: what bounds the
/// memory of a CSV parser on any file (it holds one record, and a record is at most a line).
pub struct Bounded<R> {
    inner: R,
    since_newline: usize,
}

impl<R> Bounded<R> {
    /// `inner`, read with the bound.
    pub fn new(inner: R) -> Self {
        Bounded {
            inner,
            since_newline: 0,
        }
    }
}

impl<R: Read> Read for Bounded<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        match buf[..n].iter().rposition(|&b| b == b'\n') {
            Some(p) => self.since_newline = n - p - 1,
            None => self.since_newline += n,
        }
        if self.since_newline > MAX_LINE {
            return Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("a line longer than {} MiB", MAX_LINE >> 20),
            ));
        }
        Ok(n)
    }
}

/// Encodes many rows as CSV lines into one buffer.
pub struct LineEncoder {
    w: ::csv::Writer<Vec<u8>>,
}

impl Default for LineEncoder {
    fn default() -> Self {
        LineEncoder {
            w: ::csv::WriterBuilder::new()
                .flexible(true)
                .buffer_capacity(4096)
                .from_writer(Vec::new()),
        }
    }
}

impl LineEncoder {
    /// Adds one row.
    pub fn push<I, T>(&mut self, fields: I)
    where
        I: IntoIterator<Item = T>,
        T: AsRef<[u8]>,
    {
        // Writing into memory cannot fail.
        let _ = self.w.write_record(fields);
    }

    /// The encoded lines, each ending in a line break.
    pub fn finish(self) -> Vec<u8> {
        self.w.into_inner().unwrap_or_default()
    }
}

/// One row as a CSV line with its line break.
pub fn encode_line<I, T>(fields: I) -> Vec<u8>
where
    I: IntoIterator<Item = T>,
    T: AsRef<[u8]>,
{
    let mut e = LineEncoder::default();
    e.push(fields);
    e.finish()
}

/// The rows of a CSV table after its first line and header.
pub(super) struct CsvRows {
    reader: ::csv::Reader<Bounded<BufReader<File>>>,
    record: ::csv::StringRecord,
    path: PathBuf,
    /// Bytes before the CSV reader's first byte (the first line).
    base: u64,
    len: u64,
    ends_with_newline: bool,
    failed: bool,
}

impl CsvRows {
    /// Opens a CSV table: (first line, header, rows).
    pub(super) fn open(path: &Path) -> Result<(String, Vec<String>, CsvRows), SweepError> {
        let rerr = |e| SweepError::io("read", path, e);
        let mut f = File::open(path).map_err(rerr)?;
        let len = f.metadata().map_err(rerr)?.len();
        let ends_with_newline = len > 0 && {
            let mut last = [0u8; 1];
            f.seek(SeekFrom::End(-1))
                .and_then(|_| f.read_exact(&mut last))
                .and_then(|_| f.seek(SeekFrom::Start(0)))
                .map_err(rerr)?;
            last[0] == b'\n'
        };
        let mut buf = BufReader::new(f);
        let mut first = Vec::new();
        (&mut buf)
            .take(MAX_FIRST_LINE)
            .read_until(b'\n', &mut first)
            .map_err(rerr)?;
        if first.last() != Some(&b'\n') {
            return Err(SweepError::table(
                path,
                "is not an hvrs sweep output (no first line)",
            ));
        }
        let magic = String::from_utf8(first.clone())
            .map_err(|_| SweepError::table(path, "is not an hvrs sweep output (not text)"))?
            .trim_end()
            .to_string();
        let mut reader = ::csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(Bounded::new(buf));
        let mut record = ::csv::StringRecord::new();
        let has_header = reader
            .read_record(&mut record)
            .map_err(|e| SweepError::table(path, format!("line 2: {e}")))?;
        if !has_header {
            return Err(SweepError::table(path, "has no header line"));
        }
        let header = record.iter().map(String::from).collect();
        Ok((
            magic,
            header,
            CsvRows {
                reader,
                record,
                path: path.to_path_buf(),
                base: first.len() as u64,
                len,
                ends_with_newline,
                failed: false,
            },
        ))
    }
}

/// A CSV sweep file read at the byte spans of chosen rows (as [`Record::end`] values delimit
/// them), buffered: spans in file order cost no seek beyond the buffer.
pub struct SpanReader {
    file: BufReader<File>,
    path: PathBuf,
    /// The byte offset `file` reads next.
    at: u64,
}

impl SpanReader {
    /// Opens `path` for reading spans.
    pub fn open(path: &Path) -> Result<SpanReader, SweepError> {
        let file = File::open(path).map_err(|e| SweepError::io("read", path, e))?;
        Ok(SpanReader {
            file: BufReader::with_capacity(64 << 10, file),
            path: path.to_path_buf(),
            at: 0,
        })
    }

    /// The rows stored at `spans` (byte ranges `start..end`), in the order given. None when a
    /// span is empty, longer than [`MAX_LINE`] or past the file's end, or the spans do not
    /// hold exactly one row each. One parser reads them all, from their bytes put end to end.
    pub fn rows_at(
        &mut self,
        spans: &[(u64, u64)],
    ) -> Result<Option<Vec<Vec<String>>>, SweepError> {
        let mut bytes = Vec::new();
        for &(start, end) in spans {
            match end.checked_sub(start) {
                Some(n) if n > 0 && n <= MAX_LINE as u64 => {}
                _ => return Ok(None),
            }
            if !self.read_span(start, end, &mut bytes)? {
                return Ok(None);
            }
        }
        let mut reader = ::csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .from_reader(&bytes[..]);
        let mut rows = Vec::with_capacity(spans.len());
        let mut record = ::csv::StringRecord::new();
        // Each span must end where a row ends: the parser's position after row k is the sum
        // of the first k + 1 span lengths.
        let mut at = 0u64;
        for &(start, end) in spans {
            if !reader.read_record(&mut record).unwrap_or(false) {
                return Ok(None);
            }
            at += end - start;
            if reader.position().byte() != at {
                return Ok(None);
            }
            rows.push(record.iter().map(String::from).collect());
        }
        if reader.read_record(&mut record).unwrap_or(true) {
            return Ok(None);
        }
        Ok(Some(rows))
    }

    /// Appends bytes `start..end` of the file to `out`; false past the file's end.
    fn read_span(&mut self, start: u64, end: u64, out: &mut Vec<u8>) -> Result<bool, SweepError> {
        let rerr = |e| SweepError::io("read", &self.path, e);
        match start
            .checked_sub(self.at)
            .and_then(|d| i64::try_from(d).ok())
        {
            Some(ahead) => self.file.seek_relative(ahead).map_err(rerr)?,
            None => {
                self.file.seek(SeekFrom::Start(start)).map_err(rerr)?;
            }
        }
        let from = out.len();
        out.resize(from + (end - start) as usize, 0);
        if self.file.read_exact(&mut out[from..]).is_err() {
            // Past the end: the position is unknown, so the next span seeks.
            self.at = u64::MAX;
            return Ok(false);
        }
        self.at = end;
        Ok(true)
    }
}

impl CsvRows {
    /// The byte offset of the first row (just past the header).
    pub(super) fn start(&self) -> u64 {
        self.base + self.reader.position().byte()
    }

    /// The next row as the parser holds it (no field copied) and the byte offset just past it;
    /// None at the end or after an error.
    pub(super) fn next_borrowed(
        &mut self,
    ) -> Option<Result<(&::csv::StringRecord, u64), SweepError>> {
        let (_, end) = match self.advance()? {
            Ok(at) => at,
            Err(e) => return Some(Err(e)),
        };
        Some(Ok((&self.record, end)))
    }

    /// Reads the next row into `self.record`: its line number and the byte offset past it.
    fn advance(&mut self) -> Option<Result<(u64, u64), SweepError>> {
        if self.failed {
            return None;
        }
        let line = self.reader.position().line() + 1;
        match self.reader.read_record(&mut self.record) {
            Ok(false) => None,
            Ok(true) => Some(Ok((line, self.base + self.reader.position().byte()))),
            Err(e) => {
                self.failed = true;
                let what = match e.kind() {
                    ::csv::ErrorKind::Utf8 { .. } => "is not text (invalid UTF-8)".to_string(),
                    ::csv::ErrorKind::Io(io) => io.to_string(),
                    _ => e.to_string(),
                };
                Some(Err(SweepError::table(
                    &self.path,
                    format!("line {line}: {what}"),
                )))
            }
        }
    }
}

impl Iterator for CsvRows {
    type Item = Result<Record, SweepError>;

    fn next(&mut self) -> Option<Self::Item> {
        let (line, end) = match self.advance()? {
            Ok(at) => at,
            Err(e) => return Some(Err(e)),
        };
        Some(Ok(Record {
            fields: self.record.iter().map(String::from).collect(),
            line,
            end,
            complete: end < self.len || self.ends_with_newline,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_with_commas_quotes_and_breaks_are_quoted_and_read_back() {
        let fields = ["0", "ok", "refused: dt, \"big\"", "", "a\nb", "1e-300"];
        let line = encode_line(fields);
        assert_eq!(
            String::from_utf8_lossy(&line),
            "0,ok,\"refused: dt, \"\"big\"\"\",,\"a\nb\",1e-300\n"
        );
        let d = hvrs_model::files::ScratchDir::new("csv").expect("dir");
        let p = d.join("t.csv");
        let mut text = b"# hvrs-sweep v1 spec=0 configs=2\nindex,a,b,c,d,e\n".to_vec();
        text.extend_from_slice(&line);
        text.extend_from_slice(b"1,ok,x,,y,2");
        std::fs::write(&p, &text).expect("write");
        let (magic, header, rows) = CsvRows::open(&p).expect("open");
        assert!(magic.ends_with("configs=2") && header.len() == 6);
        let rows: Vec<Record> = rows.collect::<Result<_, _>>().expect("rows");
        assert_eq!(rows[0].fields, fields);
        assert!(
            rows[0].complete && !rows[1].complete,
            "the cut last line is incomplete"
        );
        assert_eq!(rows[0].end as usize, text.len() - "1,ok,x,,y,2".len());
        std::fs::write(
            &p,
            [b"# x\nindex\n".as_slice(), &vec![b'0'; MAX_LINE + 10]].concat(),
        )
        .expect("write");
        let (_, _, mut rows) = CsvRows::open(&p).expect("open");
        let e = rows.next().expect("an error").expect_err("too long");
        assert!(e.to_string().contains("longer than 1 MiB"), "{e}");
    }
}
