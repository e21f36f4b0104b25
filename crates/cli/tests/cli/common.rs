//! Helpers shared by the CLI test modules.
#![allow(dead_code)]

use std::path::Path;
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
pub fn tmpdir(name: &str) -> hvrs_model::files::ScratchDir {
    hvrs_model::files::ScratchDir::new(&format!("test-{name}")).expect("tmp")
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
