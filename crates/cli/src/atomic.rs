//! Output files that appear whole or not at all: written to a hidden temporary file in the
//! same folder, then renamed; dropped without `commit` the temporary file is removed.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

/// A file being written; becomes `path` on [`AtomicFile::commit`].
pub struct AtomicFile {
    tmp: PathBuf,
    path: PathBuf,
    file: Option<BufWriter<File>>,
}

/// One-line description of an I/O failure on a path.
pub fn io_msg(path: &Path, what: &str, e: &std::io::Error) -> String {
    format!("{what} {}: {e}", path.display())
}

impl AtomicFile {
    /// Creates the temporary file beside `path`; fails early on a missing or unwritable folder.
    pub fn create(path: &Path) -> Result<AtomicFile, String> {
        if path.is_dir() {
            return Err(format!(
                "output {} is a directory, expected a file name",
                path.display()
            ));
        }
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(format!("output folder {} does not exist", dir.display()));
        }
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
        let file = File::create(&tmp).map_err(|e| io_msg(&dir, "cannot write in folder", &e))?;
        Ok(AtomicFile {
            tmp,
            path: path.to_path_buf(),
            file: Some(BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// The buffered writer.
    pub fn writer(&mut self) -> &mut BufWriter<File> {
        self.file.as_mut().expect("writer used after commit")
    }

    /// Flushes, syncs and renames onto the final path.
    pub fn commit(mut self) -> Result<(), String> {
        let mut w = self.file.take().expect("commit once");
        w.flush()
            .map_err(|e| io_msg(&self.path, "cannot write", &e))?;
        let f = w
            .into_inner()
            .map_err(|e| io_msg(&self.path, "cannot write", e.error()))?;
        f.sync_all()
            .map_err(|e| io_msg(&self.path, "cannot write", &e))?;
        std::fs::rename(&self.tmp, &self.path).map_err(|e| io_msg(&self.path, "cannot create", &e))
    }

    /// Gives the underlying file for writers that need `Seek` (MCAP).
    pub fn take_inner(&mut self) -> Result<File, String> {
        let w = self.file.take().expect("take once");
        w.into_inner()
            .map_err(|e| io_msg(&self.path, "cannot write", e.error()))
    }

    /// Renames a file obtained by `take_inner` onto the final path, after syncing it.
    pub fn commit_file(self, f: File) -> Result<(), String> {
        f.sync_all()
            .map_err(|e| io_msg(&self.path, "cannot write", &e))?;
        std::fs::rename(&self.tmp, &self.path).map_err(|e| io_msg(&self.path, "cannot create", &e))
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.tmp.exists() && !self.path.exists() || self.file.is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}
