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

/// A road profile (distance, height) of 100 m: a sine of amplitude `k` m, every 5 cm.
pub fn sine_profile(k: f64) -> String {
    let mut s = String::from("x,z\n");
    for i in 0..=2000 {
        let x = i as f64 * 0.05;
        s.push_str(&format!("{x},{}\n", k * (x * 2.1).sin()));
    }
    s
}
