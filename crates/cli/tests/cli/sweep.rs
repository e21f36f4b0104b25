//! `hvrs sweep`, `merge`, `freq` and `plot` as a user drives them, kills included.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{bin, hvrs, report, tmpdir};

/// About 1500 stroke-limited 20 s runs: a few seconds, long enough to be killed mid-way.
const LONG: &str = r#"
[baseline]
preset = "paper-bench"
[[axis]]
param = "k_h"
start = 15000.0
stop = 60000.0
count = 30
[[axis]]
param = "c_h"
start = 100.0
stop = 1500.0
count = 50
"#;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn killed_sweeps_resume_to_the_uninterrupted_file() {
    kill_and_resume("csv", 3);
}

#[test]
fn killed_parquet_sweeps_resume_to_the_uninterrupted_file() {
    kill_and_resume("parquet", 2);
}

/// Kills a sweep with SIGKILL at `tries` random moments, resuming each time, and checks the
/// final file (of format `ext`) equals the uninterrupted one byte for byte.
fn kill_and_resume(ext: &str, tries: usize) {
    let d = tmpdir(&format!("kill-{ext}"));
    let spec = d.join("long.toml");
    std::fs::write(&spec, LONG).expect("spec");
    let whole = d.join(format!("whole.{ext}"));
    let o = hvrs(&[
        "sweep",
        s(&spec),
        "--out",
        s(&whole),
        "--quiet",
        "--chunk",
        "8",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want = std::fs::read(&whole).expect("whole");
    let out = d.join(format!("cut.{ext}"));
    let partial = d.join(format!("cut.{ext}.partial"));
    // Kill with SIGKILL at three different moments, resuming each time.
    let mut kills = 0;
    // Random moments: a different draw each run (seeded from the clock), printed for replay.
    let mut seed = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(1, |d| d.as_nanos() as u64)
        | 1;
    let delays: Vec<u64> = (0..tries)
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            150 + seed % 550
        })
        .collect();
    println!("kill delays (ms): {delays:?}");
    for (k, delay_ms) in delays.into_iter().enumerate() {
        let mut args = vec![
            "sweep",
            s(&spec),
            "--out",
            s(&out),
            "--quiet",
            "--chunk",
            "8",
        ];
        if k > 0 {
            args.push("--resume");
        }
        let mut child = Command::new(bin())
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn");
        std::thread::sleep(Duration::from_millis(delay_ms));
        if child.try_wait().expect("wait").is_none() {
            child.kill().expect("SIGKILL");
            kills += 1;
        }
        let _ = child.wait();
        if out.exists() {
            break;
        }
        assert!(partial.exists(), "finished rows stay on disk after a kill");
    }
    assert!(kills >= 1, "the sweep must have been killed at least once");
    if !out.exists() {
        let o = hvrs(&[
            "sweep",
            s(&spec),
            "--out",
            s(&out),
            "--quiet",
            "--chunk",
            "8",
            "--resume",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(
        std::fs::read(&out).expect("out"),
        want,
        "resumed file equals the uninterrupted one"
    );
    assert!(!partial.exists());
    report(
        &format!("kills-{ext}"),
        &format!(
            "kills survived ({ext}): {kills} SIGKILL + resume, file byte-identical to an uninterrupted run"
        ),
    );
}

#[test]
fn sigint_flushes_finished_rows_and_exits_cleanly() {
    let d = tmpdir("int");
    let spec = d.join("long.toml");
    std::fs::write(&spec, LONG).expect("spec");
    let out = d.join("int.csv");
    let child = Command::new(bin())
        .args([
            "sweep",
            s(&spec),
            "--out",
            s(&out),
            "--quiet",
            "--chunk",
            "8",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    std::thread::sleep(Duration::from_millis(500));
    let pid = child.id().to_string();
    let sent = Instant::now();
    let _ = Command::new("kill").args(["-INT", &pid]).status();
    let o = child.wait_with_output().expect("wait");
    if o.status.success() {
        return; // finished before the signal arrived: nothing to check
    }
    assert_eq!(
        o.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(sent.elapsed() < Duration::from_secs(5));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--resume"), "{err}");
    let text = std::fs::read_to_string(d.join("int.csv.partial")).expect("partial");
    assert!(
        text.ends_with('\n') && text.lines().count() > 2,
        "complete rows flushed"
    );
    let o = hvrs(&[
        "sweep",
        s(&spec),
        "--out",
        s(&out),
        "--quiet",
        "--chunk",
        "8",
        "--resume",
    ]);
    assert!(o.status.success());
}

#[test]
fn freq_and_plots_produce_figures_with_their_series() {
    let d = tmpdir("plot");
    let f = d.join("f.csv");
    let o = hvrs(&["freq", "--out", s(&f)]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && text.contains("main frequencies") && text.contains("crossings"),
        "{text}"
    );
    // The first line describes the vehicle alone: a response relative to road velocity has
    // no method, step or road (freq refuses them, and its help does not list them).
    let first = text.lines().next().unwrap_or_default();
    assert!(
        first.starts_with("HVRS layout, c_s = ")
            && !first.contains("method")
            && !first.contains("road"),
        "{first}"
    );
    let help = String::from_utf8_lossy(&hvrs(&["freq", "--help"]).stdout).to_string();
    assert!(
        help.contains("--sweep") && !help.contains("--dt") && !help.contains("--method"),
        "{help}"
    );
    let fig = d.join("f.svg");
    assert!(hvrs(&["plot", "freq", s(&f), "--out", s(&fig)])
        .status
        .success());
    let svg = std::fs::read_to_string(&fig).expect("svg");
    for want in [
        "traditional",
        "HVRS free",
        "HVRS stroke-limited",
        "frequency (Hz)",
        "<polyline",
    ] {
        assert!(svg.contains(want), "freq figure lacks {want}");
    }
    assert_eq!(svg.matches("<polyline").count(), 3);
    let png = std::fs::read(d.join("f.png")).expect("png twin");
    assert!(
        png.starts_with(b"\x89PNG") && png.len() > 10_000,
        "a real PNG"
    );
    let sw = d.join("s.csv");
    let spec = d.join("s.toml");
    std::fs::write(&spec, "[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 1.0\n[[axis]]\nparam = \"k_h\"\nvalues = [20000.0, 30000.0, 40000.0]\n[[axis]]\nparam = \"c_h\"\nvalues = [100.0, 300.0]\n").expect("w");
    assert!(hvrs(&["sweep", s(&spec), "--out", s(&sw), "--quiet"])
        .status
        .success());
    let fs = d.join("fs.csv");
    assert!(hvrs(&[
        "freq",
        "--sweep",
        s(&spec),
        "--points",
        "50",
        "--out",
        s(&fs)
    ])
    .status
    .success());
    let over = d.join("over.svg");
    let o = hvrs(&[
        "plot",
        "freq",
        s(&fs),
        "--index",
        "0,5",
        "--channel",
        "suspension_deflection",
        "--out",
        s(&over),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(&over).expect("svg");
    assert!(
        svg.contains("configuration #0")
            && svg.contains("configuration #5")
            && svg.matches("<polyline").count() == 2
    );
    let o = hvrs(&[
        "plot",
        "freq",
        s(&fs),
        "--index",
        "99",
        "--out",
        s(&d.join("x.svg")),
    ]);
    assert!(
        o.status.code() == Some(2)
            && String::from_utf8_lossy(&o.stderr).contains("no such configuration")
    );
    // A figure of `plot KIND args…` written to `name`, its SVG text.
    let figure = |kind: &str, args: &[&str], name: &str| {
        let out = d.join(name);
        let mut argv = vec!["plot", kind, s(&sw)];
        argv.extend(args);
        argv.extend(["--out", s(&out)]);
        let o = hvrs(&argv);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(&out).expect("svg")
    };
    let svg = figure("heatmap", &["--x", "k_h", "--y", "c_h"], "h.svg");
    assert_eq!(
        svg.matches("<title>").count(),
        6,
        "one cell per configuration"
    );
    // A column asked for twice (the x axis fixed by --where too) is read once: it had
    // doubled, and the rows past the status column's end panicked.
    let fixed = ["--x", "k_h", "--y", "c_h", "--where", "k_h=30000"];
    let svg = figure("heatmap", &fixed, "h1.svg");
    assert_eq!(
        svg.matches("<title>").count(),
        2,
        "the two cells at k_h = 30000"
    );
    let same = ["--x", "rms_body_acc", "--y", "rms_body_acc"];
    assert!(figure("pareto", &same, "same.svg").contains("Pareto front"));
    assert!(figure("pareto", &[], "p.svg").contains("Pareto front"));
    // A table whose every row failed has nothing to draw: said, no empty figure.
    let text = std::fs::read_to_string(&sw).expect("sweep");
    let failed: String = text
        .lines()
        .enumerate()
        .map(|(i, l)| {
            // The status and, as a failed row has them, empty metric cells.
            let l = if i >= 2 {
                let (head, tail) = l.split_once(",ok,").expect("ok row");
                let empty = vec![""; tail.split(',').count()].join(",");
                format!("{head},diverged: at t = 1 s,{empty}")
            } else {
                l.to_string()
            };
            l + "\n"
        })
        .collect();
    let all_failed = d.join("failed.csv");
    std::fs::write(&all_failed, failed).expect("failed");
    let none = d.join("none.svg");
    let o = hvrs(&["plot", "pareto", s(&all_failed), "--out", s(&none)]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2)
            && e.contains("no row to plot")
            && e.contains("'diverged: at t = 1 s'"),
        "{e}"
    );
    assert!(!none.exists(), "no empty figure");
    // A damaged table (a NaN, which hvrs never writes) is refused as resume and merge refuse it.
    let at = text.find(",ok,").expect("an ok row") + 4;
    let end = at + text[at..].find(',').expect("more fields");
    let damaged = d.join("nan.csv");
    std::fs::write(&damaged, format!("{}NaN{}", &text[..at], &text[end..])).expect("nan");
    let o = hvrs(&["plot", "pareto", s(&damaged), "--out", s(&none)]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2) && e.contains("data row 1:") && e.contains("'NaN'"),
        "{e}"
    );
    assert!(!none.exists(), "no figure of a damaged table");
    let run = d.join("r.csv");
    assert!(hvrs(&["simulate", "--t-end", "1", "--out", s(&run)])
        .status
        .success());
    let ser = d.join("t.svg");
    assert!(hvrs(&[
        "plot",
        "series",
        s(&run),
        "--columns",
        "a_s,f_d_rel",
        "--out",
        s(&ser)
    ])
    .status
    .success());
    assert_eq!(
        std::fs::read_to_string(&ser)
            .expect("svg")
            .matches("<polyline")
            .count(),
        2
    );
    // Bad requests: a column the file lacks, a file that is not a sweep, a non-SVG output.
    for (args, want) in [
        (
            vec![
                "plot",
                "heatmap",
                s(&sw),
                "--x",
                "k_h",
                "--y",
                "nope",
                "--out",
                s(&d.join("x.svg")),
            ],
            "column 'nope' is not in",
        ),
        (
            vec![
                "plot",
                "heatmap",
                s(&run),
                "--x",
                "t",
                "--y",
                "a_s",
                "--out",
                s(&d.join("x.svg")),
            ],
            "not an hvrs sweep output",
        ),
        (
            vec!["plot", "freq", s(&f), "--out", s(&d.join("x.png"))],
            "extension must be .svg",
        ),
        (
            vec![
                "plot",
                "series",
                s(&run),
                "--columns",
                "zz",
                "--out",
                s(&d.join("x.svg")),
            ],
            "column 'zz'",
        ),
    ] {
        let o = hvrs(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
    assert!(!d.join("x.svg").exists() && !d.join("x.png").exists());
}

#[test]
fn a_million_configurations_of_exact_rms_stay_under_256_mb() {
    let d = tmpdir("load");
    let spec = d.join("m.toml");
    std::fs::write(
        &spec,
        "analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.hvrs]\nl_h = inf\n[[axis]]\nparam = \"k_h\"\nstart = 10000.0\nstop = 100000.0\ncount = 1000\n[[axis]]\nparam = \"c_h\"\nstart = 50.0\nstop = 2000.0\ncount = 1000\nscale = \"log\"\n",
    )
    .expect("spec");
    let out = d.join("m.csv");
    let o = hvrs(&["sweep", s(&spec), "--out", s(&out), "--quiet"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("1000000 configurations computed"), "{text}");
    let mb: f64 = text
        .lines()
        .find_map(|l| l.strip_prefix("peak memory (VmHWM): "))
        .and_then(|v| v.trim_end_matches(" MB").parse().ok())
        .expect("peak memory line");
    println!("load test: 1000000 configurations, peak memory {mb:.1} MB");
    report(
        "load",
        &format!("load: 1000000 configurations (exact RMS), peak memory {mb:.1} MB (limit 256 MB)"),
    );
    assert!(mb < 256.0, "peak memory {mb} MB");
    let rows = std::fs::read_to_string(&out).expect("csv").lines().count();
    assert_eq!(rows, 1_000_002);
}

#[test]
fn the_same_spec_gives_the_same_bytes_with_one_and_two_threads() {
    let d = tmpdir("threads");
    let spec = d.join("t.toml");
    std::fs::write(
        &spec,
        "analysis = \"both\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 2.0\n[reference]\nkind = \"traditional\"\n[[axis]]\nparam = \"k_h\"\nvalues = [20000.0, 30000.0, 40000.0]\n[[axis]]\nparam = \"l_h\"\nvalues = [\"inf\", 0.008]\n[[axis]]\nparam = \"control.law\"\nvalues = [\"passive\", \"skyhook\"]\n",
    )
    .expect("spec");
    let (one, two) = (d.join("one.csv"), d.join("two.csv"));
    for (out, threads) in [(&one, "1"), (&two, "2")] {
        let o = hvrs(&[
            "sweep",
            s(&spec),
            "--out",
            s(out),
            "--quiet",
            "--threads",
            threads,
            "--chunk",
            "3",
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_eq!(
        std::fs::read(&one).expect("one"),
        std::fs::read(&two).expect("two")
    );
}

#[test]
fn a_semi_active_row_has_no_stationary_or_frequency_numbers_and_a_passive_one_has_them() {
    let d = tmpdir("semi_stat");
    let spec = d.join("s.toml");
    std::fs::write(
        &spec,
        "analysis = \"both\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 0.5\n[[axis]]\nparam = \"control.law\"\nvalues = [\"passive\", \"skyhook\"]\n[[axis]]\nparam = \"control.c_sky\"\nvalues = [1000.0, 4000.0]\n",
    )
    .expect("spec");
    let out = d.join("s.csv");
    let o = hvrs(&["sweep", s(&spec), "--out", s(&out), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).expect("csv");
    let mut lines = text.lines().skip(1);
    let head: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| head.iter().position(|h| *h == name).expect(name);
    let (law, status, stat) = (col("control.law"), col("status"), col("stat_rms_body_acc"));
    let (f1, peak1) = (col("f1_body_acc_hz"), col("peak1_body_acc"));
    let mut seen = 0;
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f[status], "ok", "{line}");
        // The skyhook's damping switches: no linear system, so no stationary RMS (it had been
        // the passive setting's, the same for every c_sky).
        assert_eq!(f[stat].is_empty(), f[law] == "skyhook", "{line}");
        // Nor a frequency response: its main frequency had been the passive setting's too.
        for c in [f1, peak1] {
            assert_eq!(f[c].is_empty(), f[law] == "skyhook", "{line}");
        }
        seen += 1;
    }
    assert_eq!(seen, 4);
    // `hvrs freq --sweep` leaves the semi-active configurations out, and says so.
    let fr = d.join("f.csv");
    let o = hvrs(&[
        "freq",
        "--sweep",
        s(&spec),
        "--points",
        "20",
        "--out",
        s(&fr),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("of 2 configurations") && said.contains("left out: 2 semi-active"),
        "{said}"
    );
    let text = std::fs::read_to_string(&fr).expect("csv");
    assert_eq!(text.lines().count(), 1 + 2 * 20, "{text}");
}

/// A spec with word axes, an infinite stop, refused configurations (RK4 beyond its limit,
/// with a comma in the reason) and both analyses.
const MIXED: &str = "analysis = \"both\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 1.0\n[reference]\nkind = \"traditional\"\n[[axis]]\nparam = \"sim.method\"\nvalues = [\"exact\", \"rk4\"]\n[[axis]]\nparam = \"sim.dt\"\nvalues = [0.001, 0.05]\n[[axis]]\nparam = \"l_h\"\nvalues = [\"inf\", 0.008]\n[[axis]]\nparam = \"control.law\"\nvalues = [\"passive\", \"skyhook\"]\n";

#[test]
fn parquet_tables_hold_the_csv_rows_and_merge_across_formats() {
    let d = tmpdir("parquet");
    let spec = d.join("m.toml");
    std::fs::write(&spec, MIXED).expect("spec");
    let run = |out: &Path, extra: &[&str]| {
        let mut a = vec!["sweep", s(&spec), "--out", s(out), "--quiet"];
        a.extend_from_slice(extra);
        let o = hvrs(&a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let merge = |inputs: &[&Path], out: &Path| {
        let mut a = vec!["merge"];
        a.extend(inputs.iter().map(|p| s(p)));
        a.extend(["--out", s(out)]);
        let o = hvrs(&a);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let (csv, pq) = (d.join("a.csv"), d.join("a.parquet"));
    run(&csv, &[]);
    run(&pq, &[]);
    let bytes = std::fs::read(&pq).expect("parquet");
    assert_eq!(&bytes[..4], b"PAR1", "a Parquet file");
    assert!(
        d.join("a.pareto.parquet").exists(),
        "front in the sweep's format"
    );
    let text = std::fs::read_to_string(&csv).expect("csv");
    assert!(
        text.contains(",\"refused: "),
        "the refused rows are kept: {text}"
    );
    // Parquet read back as CSV gives the CSV run to the byte.
    let back = d.join("back.csv");
    merge(&[&pq], &back);
    assert_eq!(std::fs::read_to_string(&back).expect("back"), text);
    // Shards in mixed formats merge into the single run's file, in either format.
    let (p0, p1) = (d.join("p0.parquet"), d.join("p1.csv"));
    run(&p0, &["--shard", "0/2"]);
    run(&p1, &["--shard", "1/2"]);
    let (m_pq, m_csv) = (d.join("m.parquet"), d.join("m.csv"));
    merge(&[&p1, &p0], &m_pq);
    merge(&[&p0, &p1], &m_csv);
    assert_eq!(std::fs::read(&m_pq).expect("m.parquet"), bytes);
    assert_eq!(std::fs::read_to_string(&m_csv).expect("m.csv"), text);
    // A resume against a complete Parquet file checks its spec and has nothing to do.
    let o = hvrs(&["sweep", s(&spec), "--out", s(&pq), "--resume", "--quiet"]);
    assert!(
        o.status.success() && String::from_utf8_lossy(&o.stdout).contains("already complete"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // Figures read Parquet tables too.
    let fig = d.join("front.svg");
    let o = hvrs(&["plot", "pareto", s(&pq), "--out", s(&fig)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let left: Vec<_> = std::fs::read_dir(&d)
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".partial") || n.ends_with(".writing"))
        .collect();
    assert!(left.is_empty(), "no working files left: {left:?}");
}
