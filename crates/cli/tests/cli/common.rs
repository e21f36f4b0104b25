//! Helpers shared by the CLI test modules.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `hvrs` binary under test.
pub fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_hvrs")
}

/// Runs `hvrs` with arguments.
pub fn hvrs(args: &[&str]) -> Output {
    Command::new(bin()).args(args).output().expect("run hvrs")
}

/// A fresh empty folder for one test (unique per test binary process).
pub fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hvrs-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("tmp");
    d
}

/// The sorted names in a folder (to prove nothing was left behind).
pub fn listing(d: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(d)
        .map(|r| {
            r.filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Writes one line of the reliability report (`scripts/test.sh` prints them at the end).
pub fn report(name: &str, line: &str) {
    let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("reliability-{name}.txt"));
    let _ = std::fs::write(p, format!("{line}\n"));
}
