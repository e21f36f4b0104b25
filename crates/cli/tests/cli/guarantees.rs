//! The guarantees of issue 12, one test per class, each with several cases, as a hostile user
//! would try them: nothing overwritten, finished rows on disk within a second, resume and merge
//! that verify, no silent nonsense, bounded resources, nothing left behind, messages a user can
//! read. Each test writes its counts to the reliability report.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::common::{bin, hvrs, listing, report, tmpdir};

fn s(p: &Path) -> String {
    p.to_str().expect("utf-8 path").to_string()
}

fn run(args: &[String]) -> Output {
    Command::new(bin()).args(args).output().expect("run hvrs")
}

fn args(list: &[&str]) -> Vec<String> {
    list.iter().map(|a| a.to_string()).collect()
}

/// The arguments of a command line written as one string (no argument holds a blank).
fn words(line: &str) -> Vec<String> {
    line.split_whitespace().map(str::to_string).collect()
}

/// A road profile of `n` metres.
fn profile(n: usize) -> String {
    let mut t = String::from("distance,height\n");
    for i in 0..=n {
        t.push_str(&format!("{i},{}\n", 0.002 * (i as f64 / 3.0).sin()));
    }
    t
}

/// A command that must be refused with exit code 2, a message containing `want`, and every
/// file it was pointed at left byte for byte as it was.
fn refused(what: &str, a: &[String], want: &str, keep: &[&Path]) {
    let before: Vec<Option<Vec<u8>>> = keep.iter().map(|p| std::fs::read(p).ok()).collect();
    let o = run(a);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{what}: {a:?}: {err}");
    assert!(err.contains(want), "{what}: expected '{want}' in {err}");
    assert!(!err.contains("panicked"), "{what}: {err}");
    for (p, b) in keep.iter().zip(before) {
        assert_eq!(std::fs::read(p).ok(), b, "{what}: {} changed", p.display());
    }
}

#[test]
fn no_command_writes_over_a_file_it_reads() {
    let d = tmpdir("overwrite");
    let road = d.join("road.csv");
    std::fs::write(&road, profile(600)).expect("road");
    std::os::unix::fs::symlink(&road, d.join("link.csv")).expect("symlink");
    std::fs::hard_link(&road, d.join("hard.csv")).expect("hard link");
    // A configuration and a sweep spec under table names, as a careless user might keep them.
    let cfg = d.join("cfg.csv");
    std::fs::write(&cfg, "preset = \"paper-bench\"\n[sim]\nt_end = 1.0\n").expect("cfg");
    let spec = d.join("spec.csv");
    std::fs::write(
        &spec,
        "[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 0.5\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4]\n",
    )
    .expect("spec");
    let road_spec = d.join("roadspec.toml");
    std::fs::write(
        &road_spec,
        format!("[baseline]\npreset = \"paper-bench\"\n[baseline.road]\nkind = \"csv\"\nfile = \"{}\"\n[baseline.sim]\nt_end = 1.0\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n", s(&road)),
    )
    .expect("road spec");
    let part = d.join("part.csv");
    assert!(
        run(&args(&["sweep", &s(&spec), "--out", &s(&part), "--quiet"]))
            .status
            .success()
    );
    let set_road = format!("road.file={}", s(&road));
    let reads_road = |out: &Path| {
        args(&[
            "simulate",
            "--set",
            "road.kind=csv",
            "--set",
            &set_road,
            "--t-end",
            "1",
            "--out",
            &s(out),
        ])
    };
    let mut cases: Vec<(&str, Vec<String>, &str, Vec<&Path>)> = vec![
        (
            "road as time series",
            reads_road(&road),
            "which this command reads",
            vec![&road],
        ),
        (
            "road through a symlink",
            reads_road(&d.join("link.csv")),
            "which this command reads",
            vec![&road],
        ),
        (
            "road through a hard link",
            reads_road(&d.join("hard.csv")),
            "which this command reads",
            vec![&road],
        ),
        (
            "config as time series",
            args(&["simulate", &s(&cfg), "--out", &s(&cfg)]),
            "which this command reads",
            vec![&cfg],
        ),
        (
            "spec as sweep table",
            args(&["sweep", &s(&spec), "--out", &s(&spec)]),
            "which this command reads",
            vec![&spec],
        ),
        (
            "road as sweep table",
            args(&["sweep", &s(&road_spec), "--out", &s(&road)]),
            "which this command reads",
            vec![&road],
        ),
        (
            "config as frequency table",
            args(&["freq", &s(&cfg), "--out", &s(&cfg)]),
            "which this command reads",
            vec![&cfg],
        ),
        (
            "config as rig loops",
            args(&["dyno", &s(&cfg), "--out", &s(&cfg)]),
            "which this command reads",
            vec![&cfg],
        ),
        (
            "shard as merged table",
            args(&["merge", &s(&part), "--out", &s(&part)]),
            "which this command reads",
            vec![&part],
        ),
        (
            "freq into a .toml",
            args(&["freq", "--out", &s(&d.join("x.toml"))]),
            "extension must be .csv",
            vec![],
        ),
        (
            "dyno into a .txt",
            args(&["dyno", "--out", &s(&d.join("x.txt"))]),
            "extension must be .csv",
            vec![],
        ),
        (
            "simulate into a .toml",
            args(&["simulate", "--out", &s(&d.join("cfg.toml"))]),
            "extension must be .csv or .mcap",
            vec![],
        ),
        (
            "plot into a .csv",
            args(&["plot", "series", &s(&part), "--out", &s(&part)]),
            "extension must be .svg",
            vec![&part],
        ),
    ];
    // A folder with files of the user's is never replaced by a report.
    let mine = d.join("mine");
    std::fs::create_dir_all(&mine).expect("mkdir");
    std::fs::write(mine.join("thesis.tex"), "precious").expect("w");
    let thesis = mine.join("thesis.tex");
    cases.push((
        "report over a user folder",
        args(&["reproduce", "--out", &s(&mine)]),
        "is not an earlier hvrs report",
        vec![&thesis],
    ));
    let n = cases.len();
    for (what, a, want, keep) in &cases {
        refused(what, a, want, keep);
    }
    assert!(!d.join("x.toml").exists() && !d.join("x.txt").exists());
    report(
        "overwrite",
        &format!("overwrite attempts refused: {n} (outputs naming an input by path, symlink or hard link; wrong extensions; a user's folder), every input unchanged"),
    );
}

/// About 3000 stroke-limited 40 s runs: a few seconds, long enough to watch.
const LONG: &str = "[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 40.0\n[[axis]]\nparam = \"k_h\"\nstart = 15000.0\nstop = 60000.0\ncount = 60\n[[axis]]\nparam = \"c_h\"\nstart = 100.0\nstop = 1500.0\ncount = 50\n";

/// Rows in a table file (lines after the first line and the header).
fn rows_in(p: &Path) -> usize {
    std::fs::read(p)
        .map(|b| b.iter().filter(|&&c| c == b'\n').count().saturating_sub(2))
        .unwrap_or(0)
}

#[test]
fn finished_rows_reach_the_disk_within_a_second_whatever_the_chunk() {
    let d = tmpdir("latency");
    let spec = d.join("long.toml");
    std::fs::write(&spec, LONG).expect("spec");
    let mut worst: f64 = 0.0;
    // A chunk far larger than a second of work: rows must still stream.
    for chunk in ["512", "8"] {
        let out = d.join(format!("o{chunk}.csv"));
        let partial = PathBuf::from(format!("{}.partial", s(&out)));
        let mut child = Command::new(bin())
            .args([
                "sweep",
                &s(&spec),
                "--out",
                &s(&out),
                "--quiet",
                "--chunk",
                chunk,
            ])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn");
        let (mut last_rows, mut last_change, mut gap) = (0usize, None::<Instant>, 0.0f64);
        loop {
            std::thread::sleep(Duration::from_millis(20));
            let n = rows_in(&partial);
            let now = Instant::now();
            if n > last_rows {
                if let Some(t) = last_change {
                    gap = gap.max((now - t).as_secs_f64());
                }
                last_rows = n;
                last_change = Some(now);
            }
            if child.try_wait().expect("wait").is_some() {
                break;
            }
        }
        assert!(out.exists(), "chunk {chunk}: the sweep finished");
        println!("chunk {chunk}: longest time without new rows on disk {gap:.2} s");
        worst = worst.max(gap);
    }
    assert!(worst <= 1.0, "rows waited {worst:.2} s in memory");
    report(
        "latency",
        &format!("rows on disk: the longest time a running sweep went without writing finished rows was {worst:.2} s (limit 1 s; chunks of 512 and 8)"),
    );
}

#[test]
fn damaged_partials_and_shards_are_refused_or_repaired() {
    let d = tmpdir("damage");
    let spec = d.join("s.toml");
    std::fs::write(
        &spec,
        "analysis = \"both\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 1.0\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4, 4e4]\n[[axis]]\nparam = \"l_h\"\nvalues = [0.01, \"inf\"]\n[[axis]]\nparam = \"c_h\"\nvalues = [100.0, 300.0]\n",
    )
    .expect("spec");
    let sweep = |out: &Path, extra: &[&str]| {
        let mut a = args(&["sweep", &s(&spec), "--out", &s(out), "--quiet"]);
        a.extend(extra.iter().map(|x| x.to_string()));
        run(&a)
    };
    let whole = d.join("whole.csv");
    assert!(sweep(&whole, &[]).status.success());
    let text = std::fs::read_to_string(&whole).expect("whole");
    // --resume with nothing to resume computes everything, and says so.
    let fresh = d.join("fresh.csv");
    let o = sweep(&fresh, &["--resume"]);
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && said.contains("no rows of an earlier run to reuse"),
        "{said}"
    );
    assert_eq!(std::fs::read_to_string(&fresh).expect("fresh"), text);
    let lines: Vec<&str> = text.lines().collect();
    let head = format!("{}\n{}\n", lines[0], lines[1]);
    let partial_of = |n: usize, tail: &str| {
        format!(
            "{head}{}{tail}",
            lines[2..2 + n]
                .iter()
                .map(|l| format!("{l}\n"))
                .collect::<String>()
        )
    };
    // Repaired: the damaged tail is dropped, recomputed and reported.
    let damaged = [
        ("a truncated line", partial_of(4, "4,30000,0.01,1")),
        ("a stray quote", partial_of(4, "\"4,30000\n")),
        (
            "a changed value",
            partial_of(6, "").replacen(",ok,", ",ok,7", 1),
        ),
        (
            "a renamed header column",
            partial_of(5, "").replacen(",status,", ",Status,", 1),
        ),
        (
            "a row out of order",
            partial_of(5, &format!("{}\n", lines[3])),
        ),
        (
            "a row with a field more",
            partial_of(5, &format!("{},1\n", lines[7])),
        ),
    ];
    let mut repaired = 0;
    for (what, bytes) in &damaged {
        let out = d.join("cut.csv");
        let _ = std::fs::remove_file(&out);
        std::fs::write(d.join("cut.csv.partial"), bytes).expect("partial");
        let o = sweep(&out, &["--resume"]);
        assert!(
            o.status.success(),
            "{what}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert_eq!(std::fs::read_to_string(&out).expect("out"), text, "{what}");
        let said = String::from_utf8_lossy(&o.stdout);
        assert!(
            said.contains("rows of the earlier run reused") && said.contains("dropped"),
            "{what}: {said}"
        );
        repaired += 1;
    }
    // Refused, with the way out: a truncated final file, another spec's partial, a whole
    // sweep's partial resumed as a shard.
    let cut = d.join("cut.csv");
    std::fs::write(&cut, &text[..text.len() - 30]).expect("truncated");
    refused(
        "truncated final file",
        &[&sweep_args(&spec, &cut)[..], &args(&["--resume"])].concat(),
        "is not a complete output of this sweep",
        &[&cut],
    );
    std::fs::remove_file(&cut).expect("rm");
    let other = d.join("other.toml");
    std::fs::write(
        &other,
        std::fs::read_to_string(&spec)
            .expect("spec")
            .replace("4e4", "5e4"),
    )
    .expect("other");
    let p = d.join("cut.csv.partial");
    std::fs::write(&p, partial_of(3, "")).expect("partial");
    refused(
        "another spec's partial",
        &[&sweep_args(&other, &cut)[..], &args(&["--resume"])].concat(),
        "different sweep spec",
        &[&p],
    );
    std::fs::write(&p, &text).expect("whole as partial");
    refused(
        "a whole sweep's partial as shard 1/2",
        &[
            &sweep_args(&spec, &cut)[..],
            &args(&["--resume", "--shard", "1/2"]),
        ]
        .concat(),
        "the whole sweep",
        &[&p],
    );
    refused(
        "a whole sweep's partial as shard 0/2",
        &[
            &sweep_args(&spec, &cut)[..],
            &args(&["--resume", "--shard", "0/2"]),
        ]
        .concat(),
        "the whole sweep",
        &[&p],
    );
    std::fs::remove_file(&p).expect("rm");
    // A complete valid file resumed: exit 0, nothing to do.
    let o = run(&[&sweep_args(&spec, &whole)[..], &args(&["--resume"])].concat());
    assert!(o.status.success() && String::from_utf8_lossy(&o.stdout).contains("already complete"));
    // Shards: damaged, overlapping, duplicated and missing ones named as such.
    let (a, b) = (d.join("a.csv"), d.join("b.csv"));
    assert!(sweep(&a, &["--shard", "0/2"]).status.success());
    assert!(sweep(&b, &["--shard", "1/2"]).status.success());
    let m = d.join("m.csv");
    let bt = std::fs::read_to_string(&b).expect("b");
    let bad = d.join("bad.csv");
    let shard_cases: Vec<(&str, String, Vec<PathBuf>, &str)> = vec![
        (
            "cut inside its last number",
            bt[..bt.len() - 4].to_string(),
            vec![a.clone(), bad.clone()],
            "cut short",
        ),
        (
            "a field less",
            bt.replacen(",ok,", ",ok", 1),
            vec![a.clone(), bad.clone()],
            "fields where the header has",
        ),
        (
            "text in a metric",
            {
                let mut l: Vec<String> = bt.lines().map(String::from).collect();
                let k = l.len() - 1;
                let mut f: Vec<String> = l[k].split(',').map(String::from).collect();
                let n = f.len();
                f[n - 9] = "n/a".into();
                l[k] = f.join(",");
                l.join("\n") + "\n"
            },
            vec![a.clone(), bad.clone()],
            "is not a number",
        ),
        (
            "a shard given twice",
            bt.clone(),
            vec![a.clone(), b.clone(), bad.clone()],
            "hold the same rows",
        ),
        (
            "overlapping shards",
            text.clone(),
            vec![a.clone(), bad.clone()],
            "overlap",
        ),
        (
            "a missing shard",
            String::new(),
            vec![a.clone()],
            "are in none of the inputs",
        ),
    ];
    let mut shards = 0;
    for (what, content, inputs, want) in shard_cases {
        if !content.is_empty() {
            std::fs::write(&bad, content).expect("bad shard");
        }
        let mut a2 = args(&["merge"]);
        a2.extend(inputs.iter().map(|p| s(p)));
        a2.extend(args(&["--out", &s(&m)]));
        refused(what, &a2, want, &[]);
        assert!(!m.exists(), "{what}: nothing written");
        shards += 1;
    }
    report(
        "damage",
        &format!("damaged partials repaired: {repaired} (tail dropped and recomputed, file byte-identical); refused with the way out: 4 (truncated final file, another spec, a whole sweep as a shard); damaged or mismatched shards refused by merge: {shards}"),
    );
}

fn sweep_args(spec: &Path, out: &Path) -> Vec<String> {
    args(&["sweep", &s(spec), "--out", &s(out), "--quiet"])
}

#[test]
fn nonsense_is_refused_or_marked_never_reported_ok() {
    let d = tmpdir("nonsense");
    let w = |n: &str, t: &str| {
        let p = d.join(n);
        std::fs::write(&p, t).expect("fixture");
        s(&p)
    };
    let repeated = w("repeated.toml", "[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nvalues = [1e4, 2e4, 10000]\n");
    let twice = w("twice.toml", "[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nvalues = [1e4, 2e4]\n[[axis]]\nparam = \"hvrs.k_h\"\nvalues = [3e4]\n");
    let comma = w(
        "comma.csv",
        "distance;height\n0,0;0,001\n0,5;0,002\n1,0;0,0\n",
    );
    let third = w("third.csv", "0,0,9\n1,0.001,9\n2,0,9\n");
    let table = d.join("t.csv");
    let spec = w("t.toml", "[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 0.5\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n[[axis]]\nparam = \"c_h\"\nvalues = [1e2, 2e2]\n");
    assert!(
        run(&args(&["sweep", &spec, "--out", &s(&table), "--quiet"]))
            .status
            .success()
    );
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            args(&["sweep", &twice, "--out", &s(&d.join("o.csv"))]),
            "hvrs.k_h is already swept by axis[0]",
        ),
        (
            args(&["sweep", &repeated, "--out", &s(&d.join("o.csv"))]),
            "the value 10000 is given twice (values #0 and #2)",
        ),
        (
            args(&[
                "simulate",
                "--set",
                "road.kind=bump",
                "--set",
                "road.height=0",
                "--set",
                "road.length=0.5",
            ]),
            "road.height = 0 is out of range: must be ≠ 0 m",
        ),
        (
            args(&[
                "simulate",
                "--set",
                "road.kind=csv",
                "--set",
                &format!("road.file={comma}"),
            ]),
            "decimal comma",
        ),
        (
            args(&[
                "simulate",
                "--set",
                "road.kind=csv",
                "--set",
                &format!("road.file={third}"),
            ]),
            "expected 2 columns",
        ),
        (
            args(&[
                "plot",
                "heatmap",
                &s(&table),
                "--x",
                "k_h",
                "--y",
                "c_h",
                "--metric",
                "status",
                "--out",
                &s(&d.join("h.svg")),
            ]),
            "holds no numbers",
        ),
        (
            args(&["dyno", "--dt", "0.001"]),
            "--dt: dyno does not use it",
        ),
        (
            args(&["dyno", "--seed", "3"]),
            "--seed: dyno does not use it",
        ),
        (
            args(&["dyno", "--method", "rk4"]),
            "--method: dyno does not use it",
        ),
        (
            args(&["dyno", "--set", "road.class=D"]),
            "does not use [road] parameters",
        ),
        (
            args(&["dyno", "--amplitude", "1e10"]),
            "--amplitude = 10000000000 is out of range: must be in (0, 1] m",
        ),
        (
            args(&["freq", "--f-max", "1e300"]),
            "--f-max = 1e300 is out of range: must be ≤ 1000000 Hz",
        ),
    ];
    let n = cases.len();
    for (a, want) in &cases {
        refused(want, a, want, &[]);
    }
    // The stationary RMS of systems that have none is a status with the reason, not a number.
    let st = w("st.toml", "analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[baseline.hvrs]\nl_h = inf\n[[axis]]\nparam = \"k_h\"\nvalues = [3e4, 1e12]\n[[axis]]\nparam = \"c_s\"\nvalues = [1274.7, 0.0]\n[[axis]]\nparam = \"c_u\"\nvalues = [54.8, 0.0]\n[[axis]]\nparam = \"c_h\"\nvalues = [268.0, 0.0]\n");
    let out = d.join("st.csv");
    let o = run(&args(&["sweep", &st, "--out", &s(&out), "--quiet"]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(&out).expect("csv");
    let row = |i: usize| csv.lines().nth(2 + i).expect("row").to_string();
    assert!(row(0).contains(",ok,"), "{}", row(0));
    assert!(
        row(7).contains("unstable: the free linear system has an undamped mode"),
        "{}",
        row(7)
    );
    for i in 8..16 {
        let r = row(i);
        assert!(
            r.contains("ill-conditioned: ") || r.contains("unstable: "),
            "k_h = 1e12 is never reported ok: {r}"
        );
        assert!(
            r.ends_with(",,,,,,,,,,,,"),
            "no numbers beside the reason: {r}"
        );
    }
    // A configuration a hair from the reference crosses its response nowhere (the signs of
    // differences of a few ulp had been reported as three crossings), and an RK4 step the W_k
    // filter cannot take is a refused row, not one with an empty a_w and MTVV = inf; so is a
    // stable step that misstates the filter's transition (beyond RK4's accuracy limit).
    let hair = w("hair.toml", "[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 0.5\nmethod = \"rk4\"\n[[axis]]\nparam = \"k_h\"\nvalues = [30000.000000001, 30001]\n[[axis]]\nparam = \"dt\"\nvalues = [0.0005, 0.0025, 0.005]\n");
    let out = d.join("hair.csv");
    let o = run(&args(&["sweep", &hair, "--out", &s(&out), "--quiet"]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(&out).expect("csv");
    let header: Vec<&str> = csv.lines().nth(1).expect("header").split(',').collect();
    let cells = |i: usize| -> Vec<String> {
        csv.lines()
            .nth(2 + i)
            .expect("row")
            .split(',')
            .map(str::to_string)
            .collect()
    };
    let cross = |i: usize| -> Vec<String> {
        let r = cells(i);
        header
            .iter()
            .zip(r)
            .filter(|(h, _)| h.starts_with("cross"))
            .map(|(_, c)| c)
            .collect()
    };
    assert_eq!(cells(0)[3], "ok");
    assert_eq!(cross(0), ["", "", ""], "a hair from the reference");
    assert!(
        cross(3).iter().all(|c| c.parse::<f64>().is_ok()),
        "{:?}",
        cross(3)
    );
    for (rows, why) in [
        (
            [1, 4],
            ",\"refused: sim.dt = 0.0025 s is beyond the RK4 accuracy limit 1.6924e-3 s",
        ),
        (
            [2, 5],
            ",\"refused: sim.dt = 0.005 s is beyond the RK4 stability limit 4.3041e-3 s",
        ),
    ] {
        for i in rows {
            let line = csv.lines().nth(2 + i).expect("row");
            assert!(line.contains(why), "{line}");
        }
    }
    report(
        "nonsense",
        &format!("silent nonsense refused: {n} (duplicate axes and values, zero-height obstacles, decimal commas, extra road columns, word metrics, options dyno ignores, ranges stated as they are, frequencies without a finite response); stationary RMS without trustworthy digits marked unstable or ill-conditioned: 9 of 9 rows; crossings of a response equal to rounding: none; RK4 beyond the W_k filter's stability or accuracy limit: refused rows"),
    );
}

#[test]
fn resources_are_bounded_and_no_panic_reaches_a_user() {
    let d = tmpdir("resources");
    let spec = d.join("big.toml");
    std::fs::write(&spec, "[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 2000000.0\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4]\n").expect("spec");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            args(&[
                "simulate",
                "--set",
                "road.kind=csv",
                "--set",
                "road.file=/dev/zero",
            ]),
            "larger than 64 MB",
        ),
        (
            args(&["merge", "/dev/zero", "--out", &s(&d.join("m.csv"))]),
            "is not an hvrs sweep output",
        ),
        (
            args(&["bench", "--configs", "100000000000"]),
            "--configs = 100000000000 is out of range",
        ),
        (
            args(&["bench", "--repeat", "1000000"]),
            "--repeat = 1000000 is out of range",
        ),
        (
            args(&["sweep", &s(&spec), "--out", &s(&d.join("o.csv"))]),
            "GB asked",
        ),
        (
            args(&[
                "simulate",
                "--set",
                "road.kind=sine",
                "--set",
                "amplitude=0.01",
                "--set",
                "frequency=1",
                "--t-end",
                "2000000",
            ]),
            "GB asked",
        ),
        (
            args(&["freq", "--points", "100000000"]),
            "--points = 100000000 is out of range",
        ),
    ];
    let mut n = 0;
    for (a, want) in &cases {
        let o = run(a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert!(err.contains(want), "{a:?}: expected '{want}' in {err}");
        assert!(
            !err.contains("panicked") && !err.contains("memory allocation"),
            "{err}"
        );
        n += 1;
    }
    assert!(
        listing(&d).iter().all(|f| f == "big.toml"),
        "{:?}",
        listing(&d)
    );
    let mut py = 0;
    if let Ok(python) = std::env::var("HVRS_PYTHON") {
        for (call, want) in [
            ("hvrs.simulate(dt=1e-8)", "pass record=False"),
            ("hvrs.road_profile(t_end=2e6, road__kind='sine', road__amplitude=0.01, road__frequency=1.0)", "GB asked"),
            ("hvrs.sweep('[baseline]\\npreset = \"paper-bench\"\\n[[axis]]\\nparam = \"k_h\"\\nstart = 1e4\\nstop = 1e5\\ncount = 10000\\n[[axis]]\\nparam = \"c_h\"\\nstart = 1e2\\nstop = 1e3\\ncount = 10000\\n')", "GB asked"),
        ] {
            let code = format!("import hvrs\ntry:\n    {call}\nexcept hvrs.HvrsError as e:\n    print(e); raise SystemExit(2)\n");
            let o = Command::new(&python).arg("-c").arg(&code).current_dir(&d).output().expect("python");
            let msg = String::from_utf8_lossy(&o.stdout);
            assert_eq!(o.status.code(), Some(2), "{call}: {msg} {}", String::from_utf8_lossy(&o.stderr));
            assert!(msg.contains(want), "{call}: expected '{want}' in {msg}");
            py += 1;
        }
    }
    report(
        "resources",
        &format!("resource limits hit without an abort: {} ({n} CLI, {py} Python: /dev/zero as road and as table, sizes that would not fit in memory, each refused with its estimate and the way around)", n + py),
    );
}

/// Starts a command, sends it `signal` after `delay`, and returns its listing afterwards.
fn signalled(a: &[String], signal: &str, delay: Duration) -> Output {
    let child = Command::new(bin())
        .args(a)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    std::thread::sleep(delay);
    let _ = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status();
    child.wait_with_output().expect("wait")
}

#[test]
fn nothing_is_left_behind_by_signals_refusals_or_a_full_disk() {
    let d = tmpdir("leftovers");
    let mut n = 0;
    // Signals while a long time series is being written: no temporary file stays.
    for sig in ["TERM", "HUP", "INT"] {
        let out = d.join(format!("run-{sig}.csv"));
        let o = signalled(
            &args(&["simulate", "--t-end", "400", "--out", &s(&out)]),
            sig,
            Duration::from_millis(400),
        );
        assert!(!o.status.success(), "SIG{sig} stops the run");
        let left: Vec<String> = listing(&d)
            .into_iter()
            .filter(|f| f.contains(".tmp-"))
            .collect();
        assert!(left.is_empty(), "SIG{sig} left {left:?}");
        assert!(!out.exists());
        n += 1;
    }
    // A report interrupted at any moment (computing, staging, rendering) leaves no staging
    // folder and no report.
    for ms in [300, 900, 1500, 2100] {
        let _ = signalled(
            &args(&["reproduce", "--out", &s(&d.join("rep"))]),
            "TERM",
            Duration::from_millis(ms),
        );
        let left: Vec<String> = listing(&d)
            .into_iter()
            .filter(|f| f.contains(".tmp-"))
            .collect();
        assert!(left.is_empty(), "SIGTERM after {ms} ms left {left:?}");
        let _ = std::fs::remove_dir_all(d.join("rep"));
        n += 1;
    }
    // Leftovers of a killed earlier run (a dead pid) are removed by the next run of the output.
    let stale = d.join(".again.csv.tmp-999999999");
    std::fs::write(&stale, "half a file").expect("stale");
    assert!(hvrs(&[
        "simulate",
        "--t-end",
        "0.1",
        "--out",
        &s(&d.join("again.csv"))
    ])
    .status
    .success());
    assert!(!stale.exists(), "stale temporary file removed");
    n += 1;
    // A sweep refused for its reference (a diverging road) leaves no partial to resume.
    let bad = d.join("bad.csv");
    let mut t = String::from("distance,height\n");
    for i in 0..=400 {
        t.push_str(&format!("{i},{}\n", if i > 20 { 1e300 } else { 0.0 }));
    }
    std::fs::write(&bad, t).expect("road");
    let spec = d.join("ref.toml");
    std::fs::write(&spec, format!("[baseline]\npreset = \"paper-bench\"\n[baseline.road]\nkind = \"csv\"\nfile = \"{}\"\n[baseline.sim]\nt_end = 5.0\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4]\n", s(&bad))).expect("spec");
    let out = d.join("ref.csv");
    let o = hvrs(&["sweep", &s(&spec), "--out", &s(&out)]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("reference"));
    assert!(!d.join("ref.csv.partial").exists() && !d.join("ref.csv.lock").exists());
    let again = hvrs(&["sweep", &s(&spec), "--out", &s(&out)]);
    assert!(
        !String::from_utf8_lossy(&again.stderr).contains("--resume"),
        "the real error again, not a resume hint"
    );
    n += 1;
    // A full disk (a file-size limit) while the header is written: no empty partial.
    let full = d.join("full.csv");
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "trap '' XFSZ; ulimit -f 0; exec '{}' sweep --quiet --out '{}'",
            bin(),
            s(&full)
        ))
        .output()
        .expect("sh");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("cannot write") && err.trim_end().lines().count() == 1,
        "{err}"
    );
    assert!(
        !PathBuf::from(format!("{}.partial", s(&full))).exists(),
        "no empty partial"
    );
    assert!(
        !PathBuf::from(format!("{}.lock", s(&full))).exists(),
        "no lock file"
    );
    n += 1;
    report(
        "leftovers",
        &format!("nothing left behind: {n} cases (SIGTERM, SIGHUP, SIGINT mid-write; a report stopped at four moments; a dead run's temporary file; a refused sweep; a full disk at the header)"),
    );
}

#[test]
fn messages_are_short_and_name_what_is_wrong() {
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            args(&["simulate", "--dt", "1e-300"]),
            "sim.t_end = 20 is out of range: must be at most 2000000000 steps of dt = 1e-300 s",
        ),
        (
            args(&[
                "simulate",
                "--set",
                "l_h=1e-300",
                "--set",
                "k_stop=-1",
                "--set",
                "end_stop=compliant",
            ]),
            "hvrs.k_stop = -1",
        ),
        // Without the comfort metrics the contact mode limits RK4; with them the W_k filter's
        // limit (4.3 ms) is the stricter one, and the step named is the one that does for both.
        (
            words("simulate --method rk4 --set end_stop=compliant --set comfort=false --dt 0.01"),
            "contact-upper mode",
        ),
        (
            words("simulate --method rk4 --set end_stop=compliant --dt 0.01"),
            "dt ≤ 4.3041e-3 s",
        ),
        (
            args(&["simulate", "--set", "nonsense=1"]),
            "road.kind, road.class",
        ),
    ];
    for (a, want) in &cases {
        let o = run(a);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{a:?}: {err}");
        assert!(err.contains(want), "{a:?}: expected '{want}' in {err}");
        assert!(
            err.len() < 2000 && !err.contains("0000000000000000000000"),
            "{err}"
        );
    }
    let mut py = 0;
    if let Ok(python) = std::env::var("HVRS_PYTHON") {
        for (call, want) in [
            (
                "hvrs.simulate(decimate=-5)",
                "decimate = -5 is out of range",
            ),
            (
                "hvrs.sweep(None, threads=-1)",
                "threads = -1 is out of range",
            ),
            (
                "hvrs.sweep(None, shard=(-1, 2))",
                "shard[0] = -1 is out of range",
            ),
            (
                "hvrs.sweep(None, shard=(0, 2**70))",
                "shard[1] = 1180591620717411303424 is out of range",
            ),
        ] {
            let code = format!("import hvrs\ntry:\n    {call}\nexcept hvrs.ArgumentError as e:\n    print(e); raise SystemExit(2)\n");
            let o = Command::new(&python)
                .arg("-c")
                .arg(&code)
                .output()
                .expect("python");
            let msg = String::from_utf8_lossy(&o.stdout);
            assert_eq!(
                o.status.code(),
                Some(2),
                "{call}: {msg} {}",
                String::from_utf8_lossy(&o.stderr)
            );
            assert!(msg.contains(want), "{call}: expected '{want}' in {msg}");
            py += 1;
        }
    }
    report(
        "messages",
        &format!("messages: {} cases ({} CLI, {py} Python) read as one line with the field, the value in short form and the range; Python integers out of range raise ArgumentError, never OverflowError", cases.len() + py, cases.len()),
    );
}
