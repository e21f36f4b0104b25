//! Sweep guarantees: same bits whatever the threads, chunking, batching or shards; resume and
//! merge give the file one run gives; bad specs refused; failing configurations become rows.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

use hvrs_integrator::simulate;
use hvrs_sweep::driver::{collect, run_to_file, shard_range, Options};
use hvrs_sweep::output::merge;
use hvrs_sweep::summary::summarise;
use hvrs_sweep::Sweep;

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

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hvrs-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("tmp");
    d
}

fn pool(n: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .expect("pool")
}

#[test]
fn rows_are_identical_whatever_threads_and_chunking() {
    let sweep = Sweep::from_toml(SMALL).expect("spec");
    let no = AtomicBool::new(false);
    let a = pool(1)
        .install(|| collect(&sweep, 0..sweep.count, 64, &no))
        .expect("1 thread");
    let b = pool(2)
        .install(|| collect(&sweep, 0..sweep.count, 7, &no))
        .expect("2 threads");
    let c = pool(2)
        .install(|| collect(&sweep, 0..sweep.count, 1, &no))
        .expect("chunk 1");
    assert_eq!(a.1, b.1);
    assert_eq!(
        a.1, c.1,
        "chunk 1 means no batching: scalar and batched lanes agree to the bit"
    );
    assert_eq!(a.1.len(), 45);
}

#[test]
fn a_batched_row_equals_the_single_run_of_its_configuration() {
    let sweep = Sweep::from_toml(SMALL).expect("spec");
    let no = AtomicBool::new(false);
    let (_, rows) = collect(&sweep, 0..sweep.count, 64, &no).expect("rows");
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
    run_to_file(&sweep, &whole, Options::default(), &no, &mut |_, _| {}).expect("whole");
    let mut parts = vec![];
    for i in 0..4 {
        let p = d.join(format!("part{i}.csv"));
        let opts = Options {
            shard: Some((i, 4)),
            ..Options::default()
        };
        run_to_file(&sweep, &p, opts, &no, &mut |_, _| {}).expect("shard");
        parts.push(p);
    }
    parts.reverse();
    let merged = d.join("merged.csv");
    merge(&parts, &merged).expect("merge");
    assert_eq!(
        std::fs::read(&whole).expect("w"),
        std::fs::read(&merged).expect("m")
    );
    // Missing shard is refused.
    let e = merge(&parts[..3], &d.join("bad.csv")).expect_err("incomplete");
    assert!(e.to_string().contains("missing"), "{e}");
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
    pool(1)
        .install(|| run_to_file(&sweep, &whole, opts, &no, &mut |_, _| {}))
        .expect("whole");
    let cut = d.join("cut.csv");
    let stop = AtomicBool::new(false);
    let r = pool(1).install(|| {
        run_to_file(&sweep, &cut, opts, &stop, &mut |done, _| {
            if done > 0 {
                stop.store(true, Ordering::Relaxed);
            }
        })
    });
    assert!(r.is_err(), "interrupted");
    let partial = hvrs_sweep::output::partial_path(&cut);
    assert!(partial.exists() && !cut.exists());
    // A torn last line, as a kill mid-write leaves it.
    let mut bytes = std::fs::read(&partial).expect("p");
    bytes.extend_from_slice(b"17,2000");
    std::fs::write(&partial, bytes).expect("torn");
    // Resuming without --resume is refused rather than overwriting finished rows.
    assert!(run_to_file(&sweep, &cut, opts, &no, &mut |_, _| {}).is_err());
    let resumed = Options {
        resume: true,
        ..opts
    };
    pool(2)
        .install(|| run_to_file(&sweep, &cut, resumed, &no, &mut |_, _| {}))
        .expect("resume");
    assert_eq!(
        std::fs::read(&whole).expect("w"),
        std::fs::read(&cut).expect("c")
    );
    // A partial file from another spec is refused.
    let other = Sweep::from_toml(&SMALL.replace("45000.0", "46000.0")).expect("spec");
    std::fs::write(&partial, std::fs::read(&whole).expect("w")).expect("copy");
    let e = run_to_file(&other, &cut, resumed, &no, &mut |_, _| {}).expect_err("other spec");
    assert!(e.to_string().contains("different sweep spec"), "{e}");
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
    let (_, rows) = collect(&sweep, 0..sweep.count, 64, &no).expect("rows");
    let status: Vec<&str> = rows
        .iter()
        .map(|r| r.status.split(':').next().unwrap_or(""))
        .collect();
    assert_eq!(
        status,
        vec!["ok", "invalid", "refused", "invalid"],
        "{rows:?}"
    );
    assert!(rows[2].status.contains("RK4 stability limit"));
    let d = tmp("failing");
    let out = d.join("f.csv");
    run_to_file(&sweep, &out, Options::default(), &no, &mut |_, _| {}).expect("file");
    let s = summarise(&out).expect("summary");
    assert_eq!(s.ok, 1);
    assert!(
        s.failed.contains(&("invalid".to_string(), 2))
            && s.failed.contains(&("refused".to_string(), 1))
    );
}

#[test]
fn bad_specs_are_refused_naming_the_field() {
    let base = "[baseline]\npreset = \"paper-bench\"\n";
    let cases = [
        ("[[axis]]\nparam = \"k_x\"\nvalues = [1.0]\n", "unknown parameter 'k_x'"),
        ("[[axis]]\nparam = \"k_h\"\nvalues = []\n", "axis[0].values: is empty"),
        ("[[axis]]\nparam = \"k_h\"\nstart = 1.0\nstop = 2.0\ncount = 0\n", "axis[0].count: = 0"),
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
    assert_eq!(
        s.axes.iter().map(|a| a.param.as_str()).collect::<Vec<_>>(),
        vec!["k_h", "c_h", "l_h"]
    );
}

#[test]
fn rows_carry_main_frequencies_and_crossings_with_the_reference() {
    let sweep = Sweep::from_toml(SMALL).expect("spec");
    let no = AtomicBool::new(false);
    let (_, rows) = collect(&sweep, 0..sweep.count, 64, &no).expect("rows");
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
    let cols = hvrs_sweep::output::columns(&sweep);
    assert!(
        cols.iter().any(|c| c == "f1_body_acc_hz")
            && cols.iter().any(|c| c == "cross3_body_acc_hz")
    );
    // A stationary-only screening skips them unless asked for.
    let stat = Sweep::from_toml("analysis = \"stationary\"\n[baseline]\npreset = \"paper-bench\"\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4]\n").expect("spec");
    assert!(!hvrs_sweep::output::columns(&stat)
        .iter()
        .any(|c| c.starts_with("f1_")));
}
