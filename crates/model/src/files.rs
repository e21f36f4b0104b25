//! Reading the files a configuration names, within bounds, and telling whether two paths are
//! one file: no reader buffers more than its limit (`/dev/zero` is refused, not swallowed), and
//! no command writes over a file it reads. Also the scratch folders tests work in.

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::error::ModelError;

/// Largest road profile read, bytes (a million distance–height rows is about 40 MB).
pub const MAX_ROAD_FILE: u64 = 64 << 20;

/// Reads a whole file of at most `limit` bytes; a directory, an unreadable file or a longer
/// stream is an error naming the path.
pub fn read_limited(path: &Path, limit: u64) -> Result<Vec<u8>, ModelError> {
    if path.is_dir() {
        return Err(ModelError::RoadFile {
            path: path.into(),
            message: "is a directory, expected a file".into(),
        });
    }
    let f = File::open(path).map_err(|e| ModelError::io(path, e))?;
    let mut bytes = Vec::new();
    f.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| ModelError::io(path, e))?;
    if bytes.len() as u64 > limit {
        return Err(ModelError::RoadFile {
            path: path.into(),
            message: format!(
                "is larger than {} MB, the most hvrs reads (is it a data file?)",
                limit >> 20
            ),
        });
    }
    Ok(bytes)
}

/// FNV-1a hash of some bytes.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The content hash of a file the run reads (None when it cannot be read: the run then says
/// why).
pub fn content_hash(path: &Path) -> Option<u64> {
    read_limited(path, MAX_ROAD_FILE).ok().map(|b| fnv1a(&b))
}

/// For a spec's hash: the road file a configuration names, replaced by its contents' hash.
/// The CLI makes a spec's relative paths relative to its folder, so one spec names its road
/// `road.csv`, `sub/road.csv` or an absolute path depending on where it is run from, and its
/// outputs could not be resumed or merged from another folder; the rows depend on the
/// contents alone. An unreadable file keeps its path (its runs fail and say why).
pub fn road_by_content(raw: &mut crate::RawConfig) {
    use crate::raw::Value;
    let named = match raw.get(crate::Param::File) {
        Some(Value::Text(p)) => contents_word(p),
        _ => None,
    };
    if let Some(c) = named {
        raw.set(crate::Param::File, Value::Text(c.into()));
    }
}

/// [`road_by_content`] for the values of an axis or variable over parameter `param` (nothing
/// changes unless it is `road.file`).
pub fn roads_by_content<'a>(param: &str, values: impl Iterator<Item = &'a mut toml::Value>) {
    if crate::RawConfig::resolve_key(param).ok() != Some(crate::Param::File) {
        return;
    }
    for v in values {
        if let Some(c) = v.as_str().and_then(contents_word) {
            *v = toml::Value::String(c);
        }
    }
}

/// "contents <hash>" of a readable file.
fn contents_word(path: &str) -> Option<String> {
    content_hash(Path::new(path)).map(|h| format!("contents {h:016x}"))
}

/// The folder a file named `path` goes in (`.` for a bare file name).
pub fn folder_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// True when two paths name the same file (after symbolic links; by device and inode where
/// both exist, so hard links count too).
pub fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => {
            // A file that does not exist yet: compare its folder and name.
            let norm = |p: &Path| {
                let dir = folder_of(p).canonicalize();
                dir.ok().map(|d| d.join(p.file_name().unwrap_or_default()))
            };
            matches!((norm(a), norm(b)), (Some(x), Some(y)) if x == y)
        }
    }
}

/// A scratch folder, `<temp>/hvrs-<name>-<process id>`, created empty and removed when
/// dropped (kept when the thread is panicking, to look at after a failed test): where the
/// tests write, so that a test run leaves nothing behind.
#[derive(Debug)]
pub struct ScratchDir(PathBuf);

impl ScratchDir {
    /// Creates the folder empty (a leftover of an earlier process with the same id goes).
    pub fn new(name: &str) -> std::io::Result<ScratchDir> {
        let d = std::env::temp_dir().join(format!("hvrs-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d)?;
        Ok(ScratchDir(d))
    }
}

impl std::ops::Deref for ScratchDir {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl AsRef<Path> for ScratchDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Longest configuration, sweep-spec or problem file read (TOML), bytes.
pub const MAX_SPEC_FILE: u64 = 4 << 20;

/// Reads a TOML file (at most [`MAX_SPEC_FILE`] bytes) as text, with a one-line error naming
/// the file, its relative road profile paths taken from the file's folder
/// ([`paths_from_folder`]): the CLI and the Python module read configuration, sweep and
/// problem files through this (Python had read a path without a limit: `/dev/zero` filled
/// the memory).
pub fn read_spec_file(path: &Path) -> Result<String, String> {
    read_limited_text(path).map(|text| paths_from_folder(&text, &folder_of(path)))
}

/// The text of a TOML file of at most [`MAX_SPEC_FILE`] bytes.
fn read_limited_text(path: &Path) -> Result<String, String> {
    let shown = path.display();
    if path.is_dir() {
        return Err(format!("{shown} is a directory, expected a TOML file"));
    }
    let mut bytes = Vec::new();
    File::open(path)
        .and_then(|f| f.take(MAX_SPEC_FILE + 1).read_to_end(&mut bytes))
        .map_err(|e| format!("cannot read {shown}: {e}"))?;
    if bytes.len() as u64 > MAX_SPEC_FILE {
        return Err(format!(
            "{shown} is larger than {} MB: not a configuration file",
            MAX_SPEC_FILE >> 20
        ));
    }
    String::from_utf8(bytes).map_err(|_| format!("{shown} is not a text file (invalid UTF-8)"))
}

/// A TOML configuration, sweep spec or optimisation problem found in folder `dir`, with every
/// relative `road.file` it names (at its top, in `[baseline]` and `[reference]`, and the values
/// of an axis or variable over it) made relative to `dir` instead of the working directory: a
/// spec read the road beside it only when run from its own folder, and another file of the same
/// name (or none) from anywhere else. Only those strings change, in place: every other byte,
/// and so the line an error names, stays as written. The text is given back unchanged when
/// nothing moves (or it does not parse: its own errors then name its own lines).
pub fn paths_from_folder(text: &str, dir: &Path) -> String {
    use serde::Deserialize;
    use toml::{Spanned, Value};

    /// The parts of a file that can name a road file (every other key is ignored here).
    #[derive(Deserialize, Default)]
    #[serde(default)]
    struct Doc {
        road: Road,
        baseline: Section,
        reference: Section,
        axis: Vec<Item>,
        variable: Vec<Item>,
    }
    #[derive(Deserialize, Default)]
    #[serde(default)]
    struct Section {
        road: Road,
    }
    #[derive(Deserialize, Default)]
    #[serde(default)]
    struct Road {
        file: Option<Spanned<Value>>,
    }
    #[derive(Deserialize, Default)]
    #[serde(default)]
    struct Item {
        param: Option<Value>,
        values: Vec<Spanned<Value>>,
    }

    if dir.as_os_str().is_empty() || dir == Path::new(".") {
        return text.to_string();
    }
    let Ok(doc) = toml::from_str::<Doc>(text) else {
        return text.to_string();
    };
    let mut paths: Vec<&Spanned<Value>> = [&doc.road, &doc.baseline.road, &doc.reference.road]
        .into_iter()
        .filter_map(|r| r.file.as_ref())
        .collect();
    for item in doc.axis.iter().chain(&doc.variable) {
        let over_file = item
            .param
            .as_ref()
            .and_then(Value::as_str)
            .is_some_and(|p| crate::RawConfig::resolve_key(p).ok() == Some(crate::Param::File));
        if over_file {
            paths.extend(&item.values);
        }
    }
    // Each relative path's string, replaced from the last to the first so that the earlier
    // spans stay where they are.
    let mut edits: Vec<(std::ops::Range<usize>, String)> = paths
        .into_iter()
        .filter_map(|v| {
            let s = v.get_ref().as_str()?;
            let span = v.span();
            // The span must be the string as written, or nothing is edited.
            let written = text.get(span.clone())?;
            let reads_back = format!("x = {written}")
                .parse::<toml::Table>()
                .ok()
                .and_then(|t| t.get("x").and_then(|x| x.as_str().map(|x| x == s)))
                == Some(true);
            (Path::new(s).is_relative() && reads_back).then(|| {
                let moved = dir.join(s).to_string_lossy().into_owned();
                (span, Value::String(moved).to_string())
            })
        })
        .collect();
    edits.sort_by_key(|(span, _)| std::cmp::Reverse(span.start));
    let mut out = text.to_string();
    for (span, with) in edits {
        out.replace_range(span, &with);
    }
    out
}

/// How an optimisation's hypervolume history begins (its first line goes on with the
/// objectives and the reference point).
pub const HISTORY_FIRST_LINE: &str = "# hypervolume of the front";

/// How much of an existing output is read to tell whether hvrs wrote it.
const SIGNATURE_BYTES: u64 = 512;

/// The beginnings of the files hvrs writes: sweep tables and optimisation files, time series
/// (CSV and MCAP), frequency responses, damper-rig loops, hypervolume histories, figures (SVG
/// as its writer starts them, PNG with its `Software: hvrs` text chunk) and Parquet tables.
const SIGNATURES: [&[u8]; 10] = [
    b"# hvrs-sweep ",
    HISTORY_FIRST_LINE.as_bytes(),
    b"t,z_s,",
    b"freq_hz,",
    b"index,freq_hz,",
    b"t,displacement,",
    b"\x89MCAP0\r\n",
    b"<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"",
    b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR",
    b"PAR1",
];

/// The PNG text chunk hvrs puts in its figures (after the header chunk), to know them again.
pub const PNG_MARK: &[u8] = b"tEXtSoftware\0hvrs";

/// True when `head`, the first bytes of a file, is how a file hvrs writes begins.
pub fn written_by_hvrs(head: &[u8]) -> bool {
    SIGNATURES.iter().any(|s| head.starts_with(s))
        && (!head.starts_with(b"\x89PNG") || head.windows(PNG_MARK.len()).any(|w| w == PNG_MARK))
        && (!head.starts_with(b"<svg") || head.windows(11).any(|w| w == b"DejaVu Sans"))
}

/// True when the file at `path` begins with `prefix` (false when it cannot be read).
pub fn begins_with(path: &Path, prefix: &[u8]) -> bool {
    let mut head = Vec::new();
    File::open(path)
        .and_then(|f| f.take(prefix.len() as u64).read_to_end(&mut head))
        .is_ok()
        && head == prefix
}

/// Refuses to replace an existing file that hvrs did not write (a user's own data named as an
/// output by mistake would be lost without a word); an empty file holds nothing to lose. The
/// message says how the file begins (the caller names the file).
pub fn check_replaceable(path: &Path) -> Result<(), String> {
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(());
    };
    if !meta.is_file() || meta.len() == 0 {
        return Ok(());
    }
    let mut head = Vec::new();
    let read = File::open(path).and_then(|f| f.take(SIGNATURE_BYTES).read_to_end(&mut head));
    if read.is_err() {
        return Err(
            "exists and cannot be read to check that hvrs wrote it; it would be replaced: choose another name, or remove it first".into(),
        );
    }
    if written_by_hvrs(&head) {
        return Ok(());
    }
    let text: String = String::from_utf8_lossy(&head[..head.len().min(40)])
        .chars()
        .map(|c| if c.is_control() { '·' } else { c })
        .collect();
    Err(format!(
        "exists and is not a file hvrs wrote (it begins '{text}'); it would be replaced: choose another name, or remove it first"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hvrs_files_are_known_by_their_first_bytes_and_others_are_not() {
        for (head, ours) in [
            (&b"# hvrs-sweep v1 spec=0123 configs=2\nindex"[..], true),
            (b"t,z_s,z_h,z_u", true),
            (b"freq_hz,trad_body_acc", true),
            (b"\x89MCAP0\r\n\x01", true),
            (b"<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"760\" font-family=\"DejaVu Sans\">", true),
            (b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR0123456789abcdefg\0\0\0\rtEXtSoftware\0hvrs", true),
            (b"time,value\n", false),
            (b"<?xml version=\"1.0\"?><svg", false),
            (b"<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\"><text>mine</text>", false),
            (b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR0123456789abcdefg\0\0\0\x10tEXtSoftware\0gimp", false),
            (b"# hvrs notes", false),
        ] {
            assert_eq!(written_by_hvrs(head), ours, "{}", String::from_utf8_lossy(head));
        }
    }

    #[test]
    fn a_file_s_relative_road_paths_are_read_from_its_folder() {
        let dir = Path::new("specs");
        let moved = |text: &str| paths_from_folder(text, dir);
        let file_of = |text: &str, path: &[&str]| {
            let doc: toml::Table = text.parse().expect("toml");
            let mut v = &toml::Value::Table(doc);
            for k in path {
                v = &v[*k];
            }
            v.clone()
        };
        let joined = |p: &str| toml::Value::String(dir.join(p).to_string_lossy().into_owned());
        // A configuration, a sweep's baseline and reference, an axis and a variable over it.
        let config = moved("preset = \"paper-bench\"\n[road]\nkind = \"csv\"\nfile = \"r.csv\"\n");
        assert_eq!(file_of(&config, &["road", "file"]), joined("r.csv"));
        let sweep = moved("[baseline]\nroad.file = \"a.csv\"\n[reference]\nroad.file = \"b.csv\"\n[[axis]]\nparam = \"road.file\"\nvalues = [\"c.csv\", \"/abs/d.csv\"]\n[[axis]]\nparam = \"k_h\"\nvalues = [1.0]\n");
        assert_eq!(
            file_of(&sweep, &["baseline", "road", "file"]),
            joined("a.csv")
        );
        assert_eq!(
            file_of(&sweep, &["reference", "road", "file"]),
            joined("b.csv")
        );
        let axis = file_of(&sweep, &["axis"]);
        assert_eq!(axis[0]["values"][0], joined("c.csv"));
        assert_eq!(axis[0]["values"][1].as_str(), Some("/abs/d.csv"));
        assert_eq!(axis[1]["values"][0].as_float(), Some(1.0));
        let problem = moved("[[variable]]\nparam = \"file\"\nvalues = [\"e.csv\"]\n");
        assert_eq!(
            file_of(&problem, &["variable"])[0]["values"][0],
            joined("e.csv")
        );
        // Only the paths change, in place: comments, layout and so every line an error names
        // stay as written (the file had been written out again, its lines renumbered). A
        // literal string, an inline table and a quote in a name read back as given.
        let written = "# my sweep\n\n[baseline]  # the bench\npreset = \"paper-bench\"\nroad = { kind = \"csv\", file = 'we\"ird.csv' }\n\n[[axis]]\nparam = \"road.file\"\nvalues = [\n  \"c.csv\",  # first\n  \"d.csv\",\n]\n";
        let edited = moved(written);
        assert_eq!(
            file_of(&edited, &["baseline", "road", "file"]),
            joined("we\"ird.csv")
        );
        assert_eq!(file_of(&edited, &["axis"])[0]["values"][1], joined("d.csv"));
        let lines: Vec<(&str, &str)> = written.lines().zip(edited.lines()).collect();
        assert_eq!(lines.len(), written.lines().count());
        assert_eq!(edited.lines().count(), written.lines().count());
        for (a, b) in lines {
            assert!(a == b || a.contains(".csv"), "{a:?} became {b:?}");
        }
        // Nothing to move, a file in the working directory, or text that does not parse: as given.
        for text in [
            "[road]\nfile = \"/abs/r.csv\"\n",
            "[hvrs]\nk_h = 1e4\n",
            "[road\nfile = \"r.csv\"",
        ] {
            assert_eq!(moved(text), text);
        }
        let here = "[road]\nfile = \"r.csv\"\n";
        assert_eq!(paths_from_folder(here, Path::new(".")), here);
    }

    #[test]
    fn links_and_spellings_of_one_file_are_the_same_file() {
        let d = ScratchDir::new("files").expect("dir");
        std::fs::create_dir_all(d.join("sub")).expect("dir");
        let a = d.join("a.csv");
        std::fs::write(&a, "0,0\n1,0\n").expect("write");
        #[cfg(unix)]
        std::os::unix::fs::symlink(&a, d.join("link.csv")).expect("symlink");
        assert!(same_file(&a, &d.join("sub/../a.csv")));
        #[cfg(unix)]
        assert!(same_file(&a, &d.join("link.csv")));
        assert!(!same_file(&a, &d.join("b.csv")));
        assert!(same_file(&d.join("new.csv"), &d.join("sub/../new.csv")));
        let e = read_limited(&a, 4).expect_err("too long");
        assert!(e.to_string().contains("larger than"), "{e}");
        assert_eq!(read_limited(&a, 100).expect("read").len(), 8);
    }
}
