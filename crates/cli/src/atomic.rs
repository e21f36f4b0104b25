//! Output files and folders that appear whole or not at all, and never replace what the
//! command reads: written under a hidden temporary name in the same folder, then renamed.
//! Temporary names are registered so that a signal (Ctrl-C, SIGTERM, SIGHUP) removes them;
//! ones left by a killed earlier run of the same output are recognised by their dead pid and
//! removed on the next run.

use std::collections::BTreeSet;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use crate::CliError;

/// Temporary files and folders of this process, removed on a fatal signal.
static TEMPORARY: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

fn register(p: &Path) {
    if let Ok(mut t) = TEMPORARY.lock() {
        t.insert(p.to_path_buf());
    }
}

fn unregister(p: &Path) {
    if let Ok(mut t) = TEMPORARY.lock() {
        t.remove(p);
    }
}

/// Removes every registered temporary file and folder. The main thread may still be writing
/// into a staging folder: the folder is first renamed aside, so that no new file can appear
/// under its name, and its removal is retried until it is gone.
fn remove_temporary() {
    if let Ok(t) = TEMPORARY.lock() {
        for p in t.iter() {
            if p.is_dir() {
                let mut aside = p.as_os_str().to_owned();
                aside.push("-gone");
                let aside = PathBuf::from(aside);
                let target = if std::fs::rename(p, &aside).is_ok() {
                    aside
                } else {
                    p.clone()
                };
                for _ in 0..100 {
                    if std::fs::remove_dir_all(&target).is_ok() || !target.exists() {
                        break;
                    }
                }
            } else {
                let _ = std::fs::remove_file(p);
            }
        }
    }
}

/// Installs the handling of SIGINT, SIGTERM, SIGHUP and SIGXFSZ. With `graceful`, the first
/// of SIGINT, SIGTERM or SIGHUP sets it (a sweep then stops with its rows on disk) and a second
/// ends the process; without, the signal removes this process's temporary files and ends it
/// with 128 + the signal number. SIGXFSZ (a file-size limit) is caught so the write fails with
/// an error, which takes the normal clean-up path.
pub fn handle_signals(graceful: Option<Arc<AtomicBool>>) {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM, SIGXFSZ};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP, SIGXFSZ])
    else {
        return;
    };
    std::thread::spawn(move || {
        for sig in signals.forever() {
            if sig == SIGXFSZ {
                continue;
            }
            if let Some(flag) = &graceful {
                if !flag.swap(true, Ordering::SeqCst) {
                    continue;
                }
            }
            remove_temporary();
            std::process::exit(128 + sig);
        }
    });
}

/// True when a process with this pid is running (Linux: /proc).
fn alive(pid: u32) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
}

/// The hidden temporary name of `path` for this process.
fn temporary_name(path: &Path) -> Result<(PathBuf, PathBuf), CliError> {
    let dir = existing_folder(path)?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    // Leftovers of the same output by a process that no longer runs (killed with SIGKILL).
    let prefix = format!(".{name}.tmp-");
    if let Ok(entries) = std::fs::read_dir(&dir) {
        for e in entries.flatten() {
            let f = e.file_name().to_string_lossy().into_owned();
            if let Some(pid) = f.strip_prefix(&prefix).and_then(|p| p.parse::<u32>().ok()) {
                if pid != std::process::id() && !alive(pid) {
                    let p = e.path();
                    let _ = if p.is_dir() {
                        std::fs::remove_dir_all(&p)
                    } else {
                        std::fs::remove_file(&p)
                    };
                }
            }
        }
    }
    let tmp = dir.join(format!("{prefix}{}", std::process::id()));
    Ok((dir, tmp))
}

/// Refuses an output path that names a file the command reads (by device and inode, after
/// symbolic links), a directory, a file hvrs did not write (a user's data would be replaced),
/// or whose extension is not one of `extensions`.
pub fn check_output(path: &Path, reads: &[PathBuf], extensions: &[&str]) -> Result<(), CliError> {
    if path.is_dir() {
        return Err(CliError::input(format!(
            "output {} is a directory, expected a file name",
            path.display()
        )));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    if !extensions.contains(&ext.as_str()) {
        let list: Vec<String> = extensions.iter().map(|e| format!(".{e}")).collect();
        return Err(CliError::input(format!(
            "--out {}: extension must be {}",
            path.display(),
            list.join(" or ")
        )));
    }
    existing_folder(path)?;
    for r in reads {
        if hvrs_model::files::same_file(path, r) {
            return Err(CliError::input(format!(
                "--out {} would write over {}, which this command reads; choose another output name",
                path.display(),
                r.display()
            )));
        }
    }
    // A sweep's or an optimisation's table is hvrs's but no output of these commands: hours
    // of rows would be replaced by a time series or a figure's data.
    let table = [
        hvrs_sweep::table::MAGIC_PREFIX.as_bytes(),
        hvrs_model::files::HISTORY_FIRST_LINE.as_bytes(),
    ]
    .iter()
    .any(|m| hvrs_model::files::begins_with(path, m));
    if table {
        return Err(CliError::input(format!(
            "--out {}: holds the rows of a sweep or an optimisation, which this command's output would replace; choose another output name, or remove it first",
            path.display()
        )));
    }
    hvrs_model::files::check_replaceable(path)
        .map_err(|e| CliError::input(format!("--out {}: {e}", path.display())))
}

/// The folder `path` goes in, if it exists (a clear error before any work if not).
pub fn existing_folder(path: &Path) -> Result<PathBuf, CliError> {
    let dir = hvrs_model::files::folder_of(path);
    if dir.is_dir() {
        Ok(dir)
    } else {
        Err(CliError::input(format!(
            "output folder {} does not exist",
            dir.display()
        )))
    }
}

/// A file being written; becomes `path` on [`AtomicFile::commit`], vanishes otherwise.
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
    pub fn create(path: &Path) -> Result<AtomicFile, CliError> {
        if path.is_dir() {
            return Err(CliError::input(format!(
                "output {} is a directory, expected a file name",
                path.display()
            )));
        }
        let (dir, tmp) = temporary_name(path)?;
        // Registered first: a signal between creating and registering would leave it.
        register(&tmp);
        let file = File::create(&tmp).map_err(|e| {
            unregister(&tmp);
            CliError::input(io_msg(&dir, "cannot write in folder", &e))
        })?;
        Ok(AtomicFile {
            tmp,
            path: path.to_path_buf(),
            file: Some(BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// Writes the whole of `bytes` to `path` atomically.
    pub fn write(path: &Path, bytes: &[u8]) -> Result<(), CliError> {
        let mut f = AtomicFile::create(path)?;
        f.write_all(bytes)?;
        f.commit()
    }

    /// Writes bytes; the message names the output.
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), CliError> {
        let path = self.path.clone();
        self.writer()?
            .write_all(bytes)
            .map_err(|e| CliError::input(io_msg(&path, "cannot write", &e)))
    }

    /// The buffered writer.
    pub fn writer(&mut self) -> Result<&mut BufWriter<File>, CliError> {
        self.file
            .as_mut()
            .ok_or_else(|| CliError::internal("output written after it was finished"))
    }

    /// Flushes, syncs and renames onto the final path.
    pub fn commit(mut self) -> Result<(), CliError> {
        let w = self
            .file
            .take()
            .ok_or_else(|| CliError::internal("output committed twice"))?;
        let f = w
            .into_inner()
            .map_err(|e| CliError::input(io_msg(&self.path, "cannot write", e.error())))?;
        self.commit_file(f)
    }

    /// Gives the underlying file for writers that need `Seek` (MCAP).
    pub fn take_inner(&mut self) -> Result<File, CliError> {
        let w = self
            .file
            .take()
            .ok_or_else(|| CliError::internal("output taken twice"))?;
        w.into_inner()
            .map_err(|e| CliError::input(io_msg(&self.path, "cannot write", e.error())))
    }

    /// Renames a file obtained by `take_inner` onto the final path, after syncing it.
    pub fn commit_file(self, f: File) -> Result<(), CliError> {
        f.sync_all()
            .map_err(|e| CliError::input(io_msg(&self.path, "cannot write", &e)))?;
        std::fs::rename(&self.tmp, &self.path)
            .map_err(|e| CliError::input(io_msg(&self.path, "cannot create", &e)))?;
        unregister(&self.tmp);
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        // Not committed (an error, a panic unwinding): the temporary file goes.
        if self.tmp.exists() {
            let _ = std::fs::remove_file(&self.tmp);
        }
        unregister(&self.tmp);
    }
}

/// A folder being filled; becomes `path` on [`AtomicDir::commit`], vanishes otherwise.
pub struct AtomicDir {
    tmp: PathBuf,
    path: PathBuf,
    committed: bool,
}

impl AtomicDir {
    /// Creates the temporary folder beside `path`.
    pub fn create(path: &Path) -> Result<AtomicDir, CliError> {
        let (_, tmp) = temporary_name(path)?;
        // Registered first, as a file.
        register(&tmp);
        std::fs::create_dir_all(&tmp).map_err(|e| {
            unregister(&tmp);
            CliError::input(io_msg(&tmp, "cannot create", &e))
        })?;
        Ok(AtomicDir {
            tmp,
            path: path.to_path_buf(),
            committed: false,
        })
    }

    /// Where the files go while it is being filled.
    pub fn staging(&self) -> &Path {
        &self.tmp
    }

    /// Moves the folder into place; `replace` is removed first (an earlier report).
    pub fn commit(mut self, replace: bool) -> Result<(), CliError> {
        if replace && self.path.exists() {
            std::fs::remove_dir_all(&self.path)
                .map_err(|e| CliError::input(io_msg(&self.path, "cannot replace", &e)))?;
        }
        std::fs::rename(&self.tmp, &self.path)
            .map_err(|e| CliError::input(io_msg(&self.path, "cannot create", &e)))?;
        unregister(&self.tmp);
        self.committed = true;
        Ok(())
    }
}

impl Drop for AtomicDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp);
        }
        unregister(&self.tmp);
    }
}
