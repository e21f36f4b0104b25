//! Sweep guarantees: same bits whatever the threads, chunking, batching or shards; resume and
//! merge give the file one run gives; bad specs refused; failing configurations become rows.

use std::sync::atomic::{AtomicBool, Ordering};

use hvrs_integrator::simulate;
use hvrs_sweep::driver::{run_to_file, shard_range, Options, Prepared};
use hvrs_sweep::merge::merge;
use hvrs_sweep::rows::Row;
use hvrs_sweep::sink::partial_path;
use hvrs_sweep::summary::summarise;
use hvrs_sweep::{Status, Sweep};

const SMALL: &str = r#"
name = "test grid"
analysis = "both"
[baseline]
preset = "paper-bench"
[baseline.sim]
t_end = 2.0
[reference]
kind = "traditional"
[[axis]]
param = "k_h"
values = [20000.0, 30000.0, 45000.0]
[[axis]]
param = "c_h"
start = 100.0
stop = 1000.0
count = 5
scale = "log"
[[axis]]
param = "l_h"
values = ["inf", 0.01, 0.004]
"#;

fn tmp(name: &str) -> hvrs_model::files::ScratchDir {
    hvrs_model::files::ScratchDir::new(&format!("sweep-{name}")).expect("tmp")
}

fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .expect("pool")
}

/// Every row of a sweep in memory, on `threads` threads in chunks of `chunk`.
fn collect(sweep: &Sweep, threads: usize, chunk: u64) -> Vec<Row> {
    pool(threads).install(|| {
        Prepared::new(sweep)
            .expect("prepared")
            .rows(0..sweep.count, chunk)
    })
}

/// Runs a sweep into a file on `threads` threads.
fn to_file(
    sweep: &Sweep,
    out: &std::path::Path,
    opts: &Options,
    threads: usize,
    cancel: &AtomicBool,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<hvrs_sweep::driver::Report, hvrs_sweep::SweepError> {
    run_to_file(sweep, out, opts, &pool(threads), cancel, progress)
}

#[test]
fn rows_are_identical_whatever_threads_and_chunking() {
    let sweep = Sweep::from_toml(SMALL).expect("spec");
    let a = collect(&sweep, 1, 64);
    let b = collect(&sweep, 2, 7);
    let c = collect(&sweep, 2, 1);
    assert_eq!(a, b);
    assert_eq!(
        a, c,
        "chunk 1 means no batching: scalar and batched lanes agree to the bit"
    );
    assert_eq!(a.len(), 45);
}

#[test]
fn a_batched_row_equals_the_single_run_of_its_configuration() {
    let sweep = Sweep::from_toml(SMALL).expect("spec");
    let rows = collect(&sweep, 2, 64);
    for row in rows.iter().filter(|r| r.index % 3 == 0) {
        // l_h = inf rows: linear, batched across lanes in the sweep.
        let single = simulate(&sweep.config_at(row.index).expect("cfg"))
            .expect("run")
            .metrics;
        assert_eq!(row.time, Some(single), "row {}", row.index);
    }
}

#[test]
fn shards_merged_give_the_single_run_file_byte_for_byte() {
    let d = tmp("shards");
    let sweep = Sweep::from_toml(SMALL).expect("spec");
    let no = AtomicBool::new(false);
    let whole = d.join("whole.csv");
    to_file(&sweep, &whole, &Options::default(), 2, &no, &mut |_, _| {}).expect("whole");
    let mut parts = vec![];
    for i in 0..4 {
        let p = d.join(format!("part{i}.csv"));
        let opts = Options {
            shard: Some((i, 4)),
            ..Options::default()
        };
        to_file(&sweep, &p, &opts, 2, &no, &mut |_, _| {}).expect("shard");
        parts.push(p);
    }
    parts.reverse();
    let merged = d.join("merged.csv");
    merge(&parts, &merged).expect("merge");
    assert_eq!(
        std::fs::read(&whole).expect("w"),
        std::fs::read(&merged).expect("m")
    );
    // A missing shard, a shard given twice and overlapping shards are named as such.
    let e = merge(&parts[..3], &d.join("bad.csv")).expect_err("incomplete");
    assert!(
        e.to_string()
            .contains("rows 0..11 are in none of the inputs"),
        "{e}"
    );
    let twice = [parts.clone(), vec![parts[0].clone()]].concat();
    let e = merge(&twice, &d.join("bad.csv")).expect_err("twice");
    assert!(e.to_string().contains("hold the same rows"), "{e}");
    let e = merge(&[parts[0].clone(), whole.clone()], &d.join("bad.csv")).expect_err("overlap");
    assert!(e.to_string().contains("overlap"), "{e}");
    // The merged table replaces only this sweep's: another sweep's table or front (its rows had
    // been replaced without a word), and rows a run is still writing or may continue, stay.
    let other =
        Sweep::from_toml(&SMALL.replace("t_end = ", "t_warmup = 0.0\nt_end = ")).expect("spec");
    assert_ne!(other.magic(), sweep.magic());
    let theirs = d.join("theirs.csv");
    to_file(&other, &theirs, &Options::default(), 2, &no, &mut |_, _| {}).expect("other");
    let kept = std::fs::read(&theirs).expect("theirs");
    let e = merge(&parts, &theirs).expect_err("another sweep's table");
    assert!(
        e.to_string().contains("holds the rows of another sweep"),
        "{e}"
    );
    assert_eq!(std::fs::read(&theirs).expect("theirs"), kept);
    let front = d.join("front_of_theirs.pareto.csv");
    std::fs::copy(&theirs, &front).expect("copy");
    let e = merge(&parts, &d.join("front_of_theirs.csv")).expect_err("another sweep's front");
    assert!(
        e.to_string()
            .contains("front_of_theirs.pareto.csv: holds the rows of another sweep"),
        "{e}"
    );
    let live = d.join("live.csv");
    std::fs::write(d.join("live.csv.partial"), "# rows being written\n").expect("partial");
    let e = merge(&parts, &live).expect_err("a partial file");
    assert!(
        e.to_string()
            .contains("holds the rows of an interrupted run"),
        "{e}"
    );
    assert!(!live.exists());
    // The same sweep's table is made again, to the same bytes.
    merge(&parts, &merged).expect("the same sweep's table");
    assert_eq!(
        std::fs::read(&whole).expect("w"),
        std::fs::read(&merged).expect("m")
    );
    // Every row is checked: a shard cut inside its last number, a row with a field more,
    // text in a metric.
    let text = std::fs::read_to_string(&parts[0]).expect("part");
    let damaged = [
        (
            "cut",
            text.trim_end_matches('\n')[..text.trim_end().len() - 3].to_string(),
        ),
        ("field", text.replacen(",ok,", ",ok,1,", 1)),
        ("nan", {
            let at = text.find(",ok,").expect("an ok row") + 4;
            let end = at + text[at..].find(',').expect("more fields");
            format!("{}NaN{}", &text[..at], &text[end..])
        }),
        ("word", {
            let mut lines: Vec<String> = text.lines().map(String::from).collect();
            let last = lines.len() - 1;
            let f: Vec<&str> = lines[last].split(',').collect();
            let mut g: Vec<String> = f.iter().map(|s| s.to_string()).collect();
            let n = g.len();
            g[n - 8] = "fast".into();
            lines[last] = g.join(",");
            lines.join("\n") + "\n"
        }),
    ];
    for (what, bad) in damaged {
        let p = d.join(format!("damaged-{what}.csv"));
        std::fs::write(&p, bad).expect("damaged");
        let mut inputs = parts.clone();
        inputs[3] = p;
        let e = merge(&inputs, &d.join("bad.csv")).expect_err(what);
        let m = e.to_string();
        assert!(
            m.contains("cut short")
                || m.contains("fields where the header has")
                || m.contains("is not a number")
                || m.contains("none of the words"),
            "{what}: {m}"
        );
    }
    assert!(!d.join("bad.csv").exists(), "nothing written on refusal");
    // The output may not be one of the inputs.
    let e = merge(&parts, &parts[1]).expect_err("overwrite");
    assert!(e.to_string().contains("which this command reads"), "{e}");
    assert_eq!(shard_range(10, Some((3, 4))), 7..10);
}

#[test]
fn resume_after_interruption_gives_the_uninterrupted_file() {
    let d = tmp("resume");
    let sweep = Sweep::from_toml(SMALL).expect("spec");
    let no = AtomicBool::new(false);
    let whole = d.join("whole.csv");
    let opts = Options {
        chunk: 2,
        ..Options::default()
    };
    to_file(&sweep, &whole, &opts, 1, &no, &mut |_, _| {}).expect("whole");
    let whole_bytes = std::fs::read(&whole).expect("w");
    let cut = d.join("cut.csv");
    let stop = AtomicBool::new(false);
    let r = to_file(&sweep, &cut, &opts, 1, &stop, &mut |done, _| {
        if done > 0 {
            stop.store(true, Ordering::Relaxed);
        }
    });
    assert!(r.is_err(), "interrupted");
    let partial = partial_path(&cut);
    assert!(partial.exists() && !cut.exists());
    let kept = std::fs::read(&partial).expect("p");
    // Resuming without --resume is refused rather than overwriting finished rows.
    assert!(to_file(&sweep, &cut, &opts, 1, &no, &mut |_, _| {}).is_err());
    let resumed = Options {
        resume: true,
        ..opts.clone()
    };
    // Damage of every kind is dropped and recomputed, never copied: a torn last line, a stray
    // quote, a changed value, a row out of order, a NaN (hvrs writes a value it did not
    // compute as an empty cell) and an empty metric in an ok row.
    let text = String::from_utf8(kept.clone()).expect("utf8");
    let rows = text.lines().count() - 2;
    assert!(rows >= 1, "{text}");
    let last = text.lines().last().expect("row").to_string();
    let first_metric = |with: &str| {
        let at = text.find(",ok,").expect("an ok row") + 4;
        let end = at + text[at..].find(',').expect("more fields");
        format!("{}{with}{}", &text[..at], &text[end..]).into_bytes()
    };
    for (what, damaged) in [
        ("torn", [kept.clone(), b"17,2000".to_vec()].concat()),
        ("quote", [kept.clone(), b"\"1,2\n".to_vec()].concat()),
        ("value", text.replacen(",ok,", ",ok,9", 1).into_bytes()),
        ("order", format!("{text}{last}\n").into_bytes()),
        ("nan", first_metric("NaN")),
        ("empty", first_metric("")),
    ] {
        std::fs::write(&partial, &damaged).expect("damaged");
        let rep = to_file(&sweep, &cut, &resumed, 2, &no, &mut |_, _| {}).expect(what);
        assert_eq!(std::fs::read(&cut).expect("c"), whole_bytes, "{what}");
        assert!(rep.dropped.is_some(), "{what}: the damage is reported");
        std::fs::remove_file(&cut).expect("rm");
    }
    // A complete, valid file is reported as such; a truncated one is explained.
    std::fs::write(&cut, &whole_bytes).expect("complete");
    let rep = to_file(&sweep, &cut, &resumed, 1, &no, &mut |_, _| {}).expect("complete");
    assert!(rep.already_complete && rep.computed == 0);
    std::fs::write(&cut, &whole_bytes[..whole_bytes.len() - 40]).expect("truncated");
    let e = to_file(&sweep, &cut, &resumed, 1, &no, &mut |_, _| {}).expect_err("truncated");
    assert!(
        e.to_string()
            .contains("is not a complete output of this sweep"),
        "{e}"
    );
    std::fs::remove_file(&cut).expect("rm");
    // A partial file from another spec is refused and left as it is.
    let other = Sweep::from_toml(&SMALL.replace("45000.0", "46000.0")).expect("spec");
    std::fs::write(&partial, &kept).expect("copy");
    let e = to_file(&other, &cut, &resumed, 1, &no, &mut |_, _| {}).expect_err("other spec");
    assert!(e.to_string().contains("different sweep spec"), "{e}");
    assert_eq!(std::fs::read(&partial).expect("kept"), kept);
    // A partial of the whole sweep is never resumed as a shard (rows outside it refused).
    std::fs::write(&partial, &whole_bytes[..]).expect("whole as partial");
    for shard in [(0, 2), (1, 2)] {
        let as_shard = Options {
            shard: Some(shard),
            ..resumed.clone()
        };
        let e = to_file(&sweep, &cut, &as_shard, 1, &no, &mut |_, _| {}).expect_err("shard");
        assert!(
            e.to_string()
                .contains("another shard or to the whole sweep")
                || e.to_string().contains("belongs to the whole sweep"),
            "{e}"
        );
    }
}

#[test]
fn one_process_writes_an_output_and_a_changed_road_file_is_noticed() {
    let d = tmp("lock");
    let sweep = Sweep::from_toml(SMALL).expect("spec");
    let out = d.join("o.csv");
    let lock = hvrs_sweep::sink::OutputLock::acquire(&out).expect("lock");
    let no = AtomicBool::new(false);
    let e = to_file(&sweep, &out, &Options::default(), 1, &no, &mut |_, _| {}).expect_err("locked");
    assert!(
        e.to_string().contains(&format!(
            "another hvrs process (pid {})",
            std::process::id()
        )),
        "{e}"
    );
    drop(lock);
    assert!(!hvrs_sweep::sink::lock_path(&out).exists());
    // The spec's road file is part of the first line: another profile, another sweep.
    let road = d.join("road.csv");
    let profile = |amp: f64| {
        (0..=400)
            .map(|i| format!("{i},{}\n", amp * (i as f64 / 3.0).sin()))
            .collect::<String>()
    };
    std::fs::write(&road, profile(0.002)).expect("road");
    let spec = format!(
        "[baseline]\npreset = \"paper-bench\"\n[baseline.road]\nkind = \"csv\"\nfile = \"{}\"\n[baseline.sim]\nt_end = 1.0\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n",
        road.display()
    );
    let a = Sweep::from_toml(&spec).expect("spec");
    std::fs::write(&road, profile(0.003)).expect("road");
    let b = Sweep::from_toml(&spec).expect("spec");
    // The spec's hash takes the road by its contents (not its path as spelled), so it moves
    // too.
    assert_ne!(a.hash, b.hash, "the road's contents are in the spec's hash");
    assert_ne!(
        a.magic(),
        b.magic(),
        "the road's contents are in the first line"
    );
    assert!(a.magic().contains(" inputs="));
    assert!(!Sweep::default_sweep().magic().contains("inputs="));
    // The output may not be the road it reads.
    let e = to_file(
        &b,
        &road.with_extension("csv"),
        &Options::default(),
        1,
        &no,
        &mut |_, _| {},
    )
    .expect_err("overwrite");
    assert!(e.to_string().contains("which this command reads"), "{e}");
}

#[test]
fn failing_configurations_are_rows_with_a_reason() {
    let spec = r#"
[baseline]
preset = "paper-bench"
[baseline.sim]
t_end = 1.0
method = "rk4"
[[axis]]
param = "m_r"
values = [58.78, 0.0]
[[axis]]
param = "road.kind"
values = ["iso-filtered", "csv"]
"#;
    let sweep = Sweep::from_toml(spec).expect("spec");
    let no = AtomicBool::new(false);
    let rows = collect(&sweep, 2, 64);
    let status: Vec<&str> = rows.iter().map(|r| r.status.kind()).collect();
    assert_eq!(
        status,
        vec!["ok", "invalid", "refused", "invalid"],
        "{rows:?}"
    );
    assert!(matches!(&rows[2].status, Status::Refused(r) if r.contains("RK4 stability limit")));
    let d = tmp("failing");
    let out = d.join("f.csv");
    to_file(&sweep, &out, &Options::default(), 2, &no, &mut |_, _| {}).expect("file");
    let s = summarise(&out, &sweep.objectives).expect("summary");
    assert_eq!(s.ok, 1);
    assert!(
        s.failed.contains(&("invalid".to_string(), 2))
            && s.failed.contains(&("refused".to_string(), 1))
    );
}

#[test]
fn a_row_that_never_reaches_its_obstacle_is_invalid_not_the_best_comfort() {
    // A bump 10 m along the road in a 1 s run: at 20 km/h the car stops 5.6 m short of it.
    // That row had every metric zero and `ok`, and the summary named it the best comfort.
    let spec = r#"
[baseline]
preset = "paper-bench"
[baseline.road]
kind = "bump"
height = 0.05
length = 0.5
[baseline.sim]
t_end = 1.0
[[axis]]
param = "speed_kmh"
values = [20.0, 40.0, 60.0]
"#;
    let sweep = Sweep::from_toml(spec).expect("spec");
    let rows = collect(&sweep, 2, 64);
    let status: Vec<&str> = rows.iter().map(|r| r.status.kind()).collect();
    assert_eq!(status, vec!["invalid", "ok", "ok"], "{rows:?}");
    assert!(
        matches!(&rows[0].status, Status::Invalid(r) if r.starts_with("sim.t_end = 1 is out of range: must be ≥ 1.89 s, to drive the bump")),
        "{:?}",
        rows[0].status
    );
    let d = tmp("unreached");
    let out = d.join("u.csv");
    let no = AtomicBool::new(false);
    to_file(&sweep, &out, &Options::default(), 2, &no, &mut |_, _| {}).expect("file");
    let s = summarise(&out, &sweep.objectives).expect("summary");
    assert_eq!(
        (s.ok, s.failed.clone()),
        (2, vec![("invalid".to_string(), 1)])
    );
    for (column, index, value, _) in &s.best {
        assert!(*index > 0 && *value > 0.0, "{column}: #{index} = {value}");
    }
}

#[test]
fn an_objective_no_row_has_is_refused_unless_an_axis_decides_it() {
    let spec = |objective: &str, sim: &str, axis: &str| {
        Sweep::from_toml(&format!(
            "objectives = [\"{objective}\", \"rms_body_acc\"]\n[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\n{sim}\n[[axis]]\n{axis}\n"
        ))
    };
    let k_h = "param = \"k_h\"\nvalues = [2e4, 3e4]";
    // Every row had been computed and none ranked: an empty front, exit 0.
    let e = spec("settling_time", "t_end = 2.0", k_h)
        .expect_err("no obstacle")
        .to_string();
    assert!(
        e.contains("objectives[0]: settling_time is never measured in this sweep: the road (road.kind = iso-filtered) has no obstacle"),
        "{e}"
    );
    let e = spec("max:vdv_wk", "comfort = false", k_h)
        .expect_err("comfort off")
        .to_string();
    assert!(
        e.contains(
            "objectives[0]: vdv_wk is never measured in this sweep: the comfort metrics are off"
        ),
        "{e}"
    );
    // An axis over what decides it: some rows may have it.
    let kinds = "param = \"road.kind\"\nvalues = [\"iso-filtered\", \"flat\"]";
    assert!(spec("settling_time", "t_end = 2.0", kinds).is_ok());
    assert!(spec("vdv_wk", "t_end = 2.0", k_h).is_ok());
}

#[test]
fn an_output_is_replaced_only_by_the_same_rows() {
    let spec = |k: &str| {
        Sweep::from_toml(&format!(
            "[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 0.5\n[[axis]]\nparam = \"k_h\"\nvalues = [{k}]\n"
        ))
        .expect("spec")
    };
    let (a, b) = (spec("2e4, 3e4"), spec("2e4, 4e4"));
    let d = tmp("replace");
    let no = AtomicBool::new(false);
    let run = |sweep: &Sweep, out: &std::path::Path, opts: &Options| {
        to_file(sweep, out, opts, 2, &no, &mut |_, _| {}).map_err(|e| e.to_string())
    };
    for name in ["r.csv", "r.parquet"] {
        let out = d.join(name);
        run(&a, &out, &Options::default()).expect("first");
        let first = std::fs::read(&out).expect("out");
        // The same sweep again: the same bytes.
        run(&a, &out, &Options::default()).expect("again");
        assert_eq!(std::fs::read(&out).expect("out"), first);
        // Another spec's rows, or another shard of this one: refused, the file untouched.
        let e = run(&b, &out, &Options::default()).expect_err("another sweep");
        assert!(e.contains("holds the rows of another sweep"), "{e}");
        let shard = Options {
            shard: Some((1, 2)),
            ..Options::default()
        };
        let e = run(&a, &out, &shard).expect_err("another shard");
        assert!(
            e.contains("holds this sweep's rows from 0 on (another shard), not from 1"),
            "{e}"
        );
        assert_eq!(std::fs::read(&out).expect("out"), first);
    }
    // A file hvrs did not write, as the output or as its Pareto front: refused, untouched.
    let mine = d.join("mine.csv");
    std::fs::write(&mine, "time,my measurement\n0,1\n").expect("mine");
    let e = run(&a, &mine, &Options::default()).expect_err("a user's file");
    assert!(
        e.contains("mine.csv: exists and is not a file hvrs wrote (it begins 'time,my measurement"),
        "{e}"
    );
    assert_eq!(
        std::fs::read_to_string(&mine).expect("mine"),
        "time,my measurement\n0,1\n"
    );
    let front = d.join("f.pareto.csv");
    std::fs::write(&front, "my notes\n").expect("notes");
    let e = hvrs_sweep::sink::check_front(&d.join("f.csv"), &[])
        .expect_err("front")
        .to_string();
    assert!(
        e.contains("f.pareto.csv: exists and is not a file hvrs wrote"),
        "{e}"
    );
    // An empty file holds nothing to lose.
    let empty = d.join("empty.csv");
    std::fs::write(&empty, "").expect("empty");
    run(&a, &empty, &Options::default()).expect("empty file replaced");
}

#[test]
fn bad_specs_are_refused_naming_the_field() {
    let base = "[baseline]\npreset = \"paper-bench\"\n";
    let cases = [
        ("[[axis]]\nparam = \"k_x\"\nvalues = [1.0]\n", "unknown parameter 'k_x'"),
        ("[[axis]]\nparam = \"k_h\"\nvalues = []\n", "axis[0].values: is empty"),
        ("[[axis]]\nparam = \"k_h\"\nstart = 1.0\nstop = 2.0\ncount = 0\n", "axis[0].count = 0"),
        ("[[axis]]\nparam = \"k_h\"\nstart = 2.0\nstop = 1.0\nstep = 0.5\n", "the range would be empty"),
        ("[[axis]]\nparam = \"k_h\"\nstart = -1000.0\nstop = 1000.0\ncount = 3\n", "hvrs.k_h = -1000"),
        ("[[axis]]\nparam = \"k_h\"\nstart = 0.0\nstop = 1000.0\ncount = 3\nscale = \"log\"\n", "needs start, stop > 0"),
        (
            "[[axis]]\nparam = \"k_h\"\nstart = 1.0\nstop = 2.0\ncount = 1000\n[[axis]]\nparam = \"c_h\"\nstart = 1.0\nstop = 2.0\ncount = 1000\n[[axis]]\nparam = \"l_h\"\nstart = 0.001\nstop = 0.01\ncount = 1000\n",
            "1000000000 configurations",
        ),
        ("combine = \"zip\"\n[[axis]]\nparam = \"k_h\"\nvalues = [1.0, 2.0]\n[[axis]]\nparam = \"c_h\"\nvalues = [1.0]\n", "zip needs equal lengths"),
        ("typo = 3\n", "unknown field `typo`"),
        ("[[axis]]\nparam = \"d_u\"\nvalues = [0.5, 1.5]\n", "absorber.d_u = 1.5"),
        (
            "[[axis]]\nparam = \"k_h\"\nvalues = [1e4]\n[[axis]]\nparam = \"hvrs.k_h\"\nvalues = [2e4]\n",
            "hvrs.k_h is already swept by axis[0]",
        ),
        (
            "[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4, 20000]\n",
            "axis[0] (k_h): the value 20000 is given twice (values #0 and #2)",
        ),
        (
            "[[axis]]\nparam = \"road.class\"\nvalues = [\"C\", \"D\", \" c\"]\n",
            "the value  c is given twice (values #0 and #2)",
        ),
        (
            "[[axis]]\nparam = \"l_h\"\nvalues = [\"inf\", 0.01, inf]\n",
            "the value inf is given twice",
        ),
        (
            "[[axis]]\nparam = \"k_h\"\nstart = 1e4\nstop = 10000.00000000001\ncount = 100\n",
            "axis[0] (k_h): the value 10000",
        ),
        (
            "combine = \"zip\"\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 2e4, 3e4, 2e4]\n[[axis]]\nparam = \"c_h\"\nvalues = [300, 600, 300, 600.0]\n",
            "zipped configurations #1 and #3 are the same (k_h = 20000, c_h = 600)",
        ),
    ];
    for (extra, want) in cases {
        let text = if extra.starts_with("combine") || extra.starts_with("typo") {
            format!("{extra}{base}")
        } else {
            format!("{base}{extra}")
        };
        let e = Sweep::from_toml(&text).expect_err(extra);
        assert!(
            e.to_string().contains(want),
            "{extra}: expected '{want}' in '{e}'"
        );
    }
    // A zipped value may repeat where the points differ, and replicates on their own roads
    // may repeat whole configurations.
    let zip = format!("combine = \"zip\"\n{base}[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 2e4]\n[[axis]]\nparam = \"c_h\"\nvalues = [300, 600]\n");
    assert_eq!(Sweep::from_toml(&zip).expect("distinct points").count, 2);
    let replicates =
        format!("road_per_config = true\n{base}[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 2e4]\n");
    assert_eq!(Sweep::from_toml(&replicates).expect("replicates").count, 2);
    for bad in ["3/2", "1/0", "a/b", "2"] {
        assert!(hvrs_sweep::parse_shard(bad).is_err(), "{bad}");
    }
}

#[test]
fn axis_forms_give_the_values_a_designer_expects() {
    let spec = |axis: &str| {
        Sweep::from_toml(&format!(
            "[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"c_h\"\n{axis}"
        ))
        .expect("spec")
    };
    let s = spec("start = 0.0\nstop = 1.0\nstep = 0.1\n");
    assert_eq!(s.count, 11, "0..1 step 0.1 is exactly 11 points");
    let s = spec("start = 10.0\nstop = 1000.0\ncount = 3\nscale = \"log\"\n");
    let v: Vec<String> = s.axes[0].values.iter().map(|v| v.to_string()).collect();
    assert_eq!(v, vec!["10", "100", "1000"]);
    let s = spec("start = 0.0\nstop = 100.0\ncount = 10\nsample = \"lhs\"\n");
    let mut strata: Vec<usize> = s.axes[0]
        .values
        .iter()
        .map(|v| match v {
            hvrs_sweep::spec::AxisValue::Num(x) => (*x / 10.0) as usize,
            _ => 99,
        })
        .collect();
    strata.sort();
    assert_eq!(
        strata,
        (0..10).collect::<Vec<_>>(),
        "one LHS draw per stratum"
    );
    let again = spec("start = 0.0\nstop = 100.0\ncount = 10\nsample = \"lhs\"\n");
    assert_eq!(s.axes[0].values, again.axes[0].values, "seeded");
}

#[test]
fn the_default_sweep_is_the_documented_grid() {
    let s = Sweep::default_sweep();
    assert_eq!(s.count, 12 * 12 * 12);
    // The spec's hash (in every output's first line) is what earlier versions wrote.
    assert_eq!(
        s.magic(),
        "# hvrs-sweep v1 spec=7ca884cd07622d96 configs=1728"
    );
    assert_eq!(
        s.axes.iter().map(|a| a.name.as_str()).collect::<Vec<_>>(),
        vec!["k_h", "c_h", "l_h"]
    );
}

#[test]
fn rows_carry_main_frequencies_and_crossings_with_the_reference() {
    let sweep = Sweep::from_toml(SMALL).expect("spec");
    let rows = collect(&sweep, 2, 64);
    // l_h = inf rows are the free HVRS: main frequencies near 1.2 and 11.6 Hz (SPEC §3 modes).
    let free = rows[0].freq.expect("summary");
    assert!(
        (free[0] - 1.24).abs() < 0.1 && (free[2] - 11.5).abs() < 1.0,
        "{free:?}"
    );
    assert!(
        free[4].is_finite(),
        "the HVRS curve crosses the traditional reference"
    );
    let cols = hvrs_sweep::columns::columns(&sweep);
    assert!(
        cols.iter().any(|c| c == "f1_body_acc_hz")
            && cols.iter().any(|c| c == "cross3_body_acc_hz")
    );
    // A stationary-only screening skips them unless asked for.
    let stat = Sweep::from_toml("analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4]\n").expect("spec");
    assert!(!hvrs_sweep::columns::columns(&stat)
        .iter()
        .any(|c| c.starts_with("f1_")));
}

#[test]
fn a_spec_s_objectives_make_its_front_and_best_rows() {
    // Two objectives, comfort against power: the front is the 2-D front of the file's rows.
    let spec = r#"
objectives = ["rms_body_acc_wk", "max:mean_recoverable_power"]
[baseline]
preset = "paper-bench"
[baseline.hvrs]
l_h = inf
[baseline.sim]
t_end = 2.0
t_warmup = 0.5
[[axis]]
param = "k_h"
start = 10000.0
stop = 120000.0
count = 6
[[axis]]
param = "c_h"
start = 50.0
stop = 1500.0
count = 5
"#;
    let sweep = Sweep::from_toml(spec).expect("spec");
    // The objectives do not change the rows: the hash is that of the spec without them.
    let plain = Sweep::from_toml(&spec.replace(
        "objectives = [\"rms_body_acc_wk\", \"max:mean_recoverable_power\"]\n",
        "",
    ))
    .expect("spec");
    assert_eq!(sweep.hash, plain.hash);
    let bad = Sweep::from_toml(&format!(
        "objectives = [\"bogus\"]\n{}",
        &spec[spec.find("[baseline]").unwrap_or(0)..]
    ));
    let e = bad.expect_err("refused").to_string();
    assert!(
        e.contains("objectives[0]") && e.contains("'bogus' is not a metric"),
        "{e}"
    );
    let d = tmp("objectives");
    let out = d.join("o.csv");
    let no = AtomicBool::new(false);
    to_file(&sweep, &out, &Options::default(), 2, &no, &mut |_, _| {}).expect("file");
    let s = summarise(&out, &sweep.objectives).expect("summary");
    let rows = collect(&sweep, 2, 64);
    let pts: Vec<(u64, f64, f64)> = rows
        .iter()
        .map(|r| {
            let m = r.time.expect("time");
            (r.index, m.rms_body_acc_wk, m.mean_recoverable_power)
        })
        .collect();
    let want: Vec<u64> = pts
        .iter()
        .filter(|(i, a, p)| {
            !pts.iter()
                .any(|(j, b, q)| j != i && b <= a && q >= p && (b < a || q > p))
        })
        .map(|(i, _, _)| *i)
        .collect();
    assert_eq!(s.front, want);
    assert!(want.len() > 1 && want.len() < pts.len());
    assert_eq!(s.best.len(), 2);
    let best_aw = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    assert_eq!(s.best[0].2, best_aw);
    assert_eq!(s.best[0].0, "rms_body_acc_wk");
}

/// A sweep of `axes` (TOML) on the bench baseline plus `baseline` lines, 1 s runs.
fn spec_of(baseline: &str, axes: &str) -> Result<Sweep, hvrs_sweep::SweepError> {
    Sweep::from_toml(&format!(
        "analysis = \"time\"\n[baseline]\npreset = \"paper-bench\"\nsim.t_end = 1.0\n{baseline}\n{axes}"
    ))
}

#[test]
fn a_value_some_configuration_reads_is_swept_and_one_none_reads_is_refused() {
    // The bump's height and length are read by the bump rows of a road.kind axis.
    let kinds = "[[axis]]\nparam = \"road.kind\"\nvalues = [\"iso-filtered\", \"bump\"]\n";
    let s = spec_of("road.height = 0.05\nroad.length = 1.0", kinds).expect("read by bump rows");
    let rows = collect(&s, 1, 1);
    assert!(
        rows.iter().all(|r| r.status.is_ok()),
        "{:?}",
        rows[1].status
    );
    let acc = |r: &Row| r.time.as_ref().map(|m| m.rms_body_acc.to_bits());
    assert_ne!(acc(&rows[0]), acc(&rows[1]));
    // A stop's stiffness under an end-stop axis; the law's coefficient under a law axis.
    let stops = "[[axis]]\nparam = \"end_stop\"\nvalues = [\"rigid\", \"compliant\"]\n[[axis]]\nparam = \"k_stop\"\nvalues = [1e6, 2e6]\n";
    spec_of("", stops).expect("compliant rows read k_stop");
    let laws = "[[axis]]\nparam = \"law\"\nvalues = [\"passive\", \"skyhook\"]\n[[axis]]\nparam = \"c_sky\"\nvalues = [1e3, 2e3]\n";
    spec_of("", laws).expect("skyhook rows read c_sky");
    // Without the deciding axis, nothing reads them: refused, naming the field and why.
    let refused = |baseline: &str, axes: &str, want: &str| {
        let e = spec_of(baseline, axes).expect_err(want).to_string();
        assert!(e.contains(want), "{e}");
    };
    let kh = "[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n";
    refused(
        "road.height = 0.05",
        kh,
        "baseline.road.height = 0.05 is read by no configuration: the iso-filtered road",
    );
    refused(
        "",
        "[[axis]]\nparam = \"k_stop\"\nvalues = [1e6, 2e6]\n",
        "axis[0].param: hvrs.k_stop is read by no configuration: the end stops are rigid",
    );
    // Zipped: the compliant end stop only where the stroke is unlimited reads nothing.
    let zip = |axes: &str| {
        Sweep::from_toml(&format!(
            "combine = \"zip\"\n[baseline]\npreset = \"paper-bench\"\n{axes}"
        ))
    };
    let e = zip("[[axis]]\nparam = \"l_h\"\nvalues = [\"inf\", 0.01]\n[[axis]]\nparam = \"end_stop\"\nvalues = [\"compliant\", \"rigid\"]\n[[axis]]\nparam = \"c_stop\"\nvalues = [100, 200]\n")
    .expect_err("c_stop unread")
    .to_string();
    assert!(
        e.contains("axis[2].param: hvrs.c_stop is read by no configuration"),
        "{e}"
    );
    // A whole written-out baseline (no preset) may hold what it does not read.
    let whole = hvrs_model::presets::preset("paper-bench")
        .expect("bench")
        .to_toml();
    let mut raw: hvrs_sweep::spec::RawSweep =
        toml::from_str(&format!("analysis = \"time\"\n[baseline]\n{kh}")).expect("spec");
    raw.baseline = hvrs_model::RawConfig::from_toml(&whole).expect("whole");
    raw.baseline.set_str("road.height", "0.05").expect("set");
    Sweep::from_raw(raw).expect("a whole baseline is not checked for unread fields");
}
