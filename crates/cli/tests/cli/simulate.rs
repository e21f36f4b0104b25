//! The command line as a user meets it: outputs, files, and every bad input answered with one
//! line, exit code 2 and no file left behind.

use crate::common::{hvrs, listing, tmpdir};

#[test]
fn simulate_prints_the_metrics_table_for_the_built_in_paper_set() {
    let o = hvrs(&["simulate", "--t-end", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s = String::from_utf8_lossy(&o.stdout);
    for want in [
        "σ body acceleration",
        "F_d/G_j",
        "impacts",
        "mean recoverable power",
        "HVRS layout",
    ] {
        assert!(s.contains(want), "missing {want} in\n{s}");
    }
}

#[test]
fn simulate_json_is_machine_readable_and_reflects_overrides() {
    let a = hvrs(&["simulate", "--json", "--t-end", "2"]);
    let b = hvrs(&["simulate", "--json", "--t-end", "2", "--set", "k_h=60000"]);
    let va: serde_json::Value = serde_json::from_slice(&a.stdout).expect("json");
    let vb: serde_json::Value = serde_json::from_slice(&b.stdout).expect("json");
    let acc = |v: &serde_json::Value| v["metrics"]["rms_body_acc"].as_f64().expect("number");
    assert!(acc(&va) > 0.0);
    assert_ne!(acc(&va), acc(&vb), "--set k_h must change the result");
}

#[test]
fn csv_time_series_has_every_signal_and_decimation() {
    let d = tmpdir("csv");
    let out = d.join("run.csv");
    let o = hvrs(&[
        "simulate",
        "--t-end",
        "1",
        "--decimate",
        "10",
        "--out",
        out.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&out).expect("csv");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("t,z_s,z_h,z_u") && header.ends_with("mode"));
    assert_eq!(lines.count(), 100, "1000 steps decimated by 10");
    assert_eq!(
        listing(&d),
        vec!["run.csv".to_string()],
        "no temporary file left"
    );
}

#[test]
fn mcap_is_read_back_by_an_independent_reader() {
    let d = tmpdir("mcap");
    let out = d.join("run.mcap");
    let o = hvrs(&[
        "simulate",
        "--t-end",
        "0.5",
        "--decimate",
        "5",
        "--out",
        out.to_str().expect("path"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&out).expect("mcap");
    let mut per_topic = std::collections::BTreeMap::<String, usize>::new();
    let mut last_time = std::collections::BTreeMap::<String, u64>::new();
    for m in mcap::MessageStream::new(&bytes).expect("stream") {
        let m = m.expect("message");
        let schema = m.channel.schema.as_ref().expect("schema");
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(m.channel.message_encoding, "json");
        let js: serde_json::Value = serde_json::from_slice(&schema.data).expect("schema json");
        let msg: serde_json::Value = serde_json::from_slice(&m.data).expect("message json");
        for key in js["properties"].as_object().expect("props").keys() {
            assert!(msg.get(key).is_some(), "{} lacks {key}", m.channel.topic);
        }
        let prev = last_time.insert(m.channel.topic.clone(), m.log_time);
        assert!(
            prev.is_none_or(|p| p < m.log_time),
            "log time in ns must increase"
        );
        *per_topic.entry(m.channel.topic.clone()).or_default() += 1;
    }
    assert_eq!(per_topic.len(), 7, "{per_topic:?}");
    assert!(per_topic.values().all(|&n| n == 100), "{per_topic:?}");
    assert_eq!(last_time["/body"], 495_000_000);
}

#[test]
fn measured_profile_drives_the_run() {
    let d = tmpdir("profile");
    let f = d.join("road.csv");
    let mut s = String::from("distance_m,height_m\n");
    for i in 0..=4000 {
        let x = i as f64 * 0.1;
        s.push_str(&format!(
            "{x},{}\n",
            0.005 * (2.0 * std::f64::consts::PI * x / 3.0).sin()
        ));
    }
    std::fs::write(&f, s).expect("w");
    let file = format!("road.file={}", f.display());
    let o = hvrs(&[
        "simulate",
        "--json",
        "--set",
        "road.kind=csv",
        "--set",
        &file,
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert!(v["metrics"]["rms_body_acc"].as_f64().expect("acc") > 0.01);
}

#[test]
fn a_file_reads_the_road_beside_it_from_any_working_directory() {
    // specs/run.toml names road.csv, a rough road beside it; the working directory above holds
    // a flat road.csv. Run from above, the file had read the flat one: σ z̈_s = 0, `ok`.
    let d = tmpdir("relative");
    let specs = d.join("specs");
    std::fs::create_dir_all(&specs).expect("specs");
    let profile = crate::common::sine_profile;
    std::fs::write(specs.join("road.csv"), profile(0.005)).expect("rough");
    std::fs::write(d.join("road.csv"), profile(0.0)).expect("flat");
    let config = "preset = \"paper-bench\"\n[road]\nkind = \"csv\"\nfile = \"road.csv\"\n[sim]\nt_end = 2.0\n";
    std::fs::write(specs.join("run.toml"), config).expect("config");
    let sweep = "[baseline]\npreset = \"paper-bench\"\n[baseline.road]\nkind = \"csv\"\nfile = \"road.csv\"\n[baseline.sim]\nt_end = 2.0\n[[axis]]\nparam = \"k_h\"\nvalues = [2e4, 3e4]\n";
    std::fs::write(specs.join("sweep.toml"), sweep).expect("sweep");
    let run = |cwd: &std::path::Path, args: &[&str]| {
        let o = std::process::Command::new(crate::common::bin())
            .args(args)
            .current_dir(cwd)
            .output()
            .expect("run");
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        o.stdout
    };
    let acc = |out: Vec<u8>| {
        let v: serde_json::Value = serde_json::from_slice(&out).expect("json");
        v["metrics"]["rms_body_acc"].as_f64().expect("acc")
    };
    let inside = acc(run(&specs, &["simulate", "run.toml", "--json"]));
    let above = acc(run(&d, &["simulate", "specs/run.toml", "--json"]));
    assert!(inside > 0.05, "{inside}");
    assert_eq!(inside.to_bits(), above.to_bits());
    // A path given on the command line is the shell's: from the working directory.
    let flat = acc(run(
        &d,
        &[
            "simulate",
            "specs/run.toml",
            "--json",
            "--set",
            "road.file=road.csv",
        ],
    ));
    assert_eq!(flat, 0.0);
    // A sweep spec too: the same rows from either folder.
    run(
        &specs,
        &["sweep", "sweep.toml", "--quiet", "--out", "../in.csv"],
    );
    run(
        &d,
        &["sweep", "specs/sweep.toml", "--quiet", "--out", "above.csv"],
    );
    let rows = |name: &str| {
        let text = std::fs::read_to_string(d.join(name)).expect("table");
        text.lines().skip(2).map(str::to_string).collect::<Vec<_>>()
    };
    assert_eq!(rows("in.csv"), rows("above.csv"));
    // And the same first line (spec and road hashes): the road's path as spelled from each
    // folder had entered both, so a table run from one folder could not be resumed or merged
    // from the other ("belongs to a different sweep").
    let first = |name: &str| {
        let text = std::fs::read_to_string(d.join(name)).expect("table");
        text.lines().next().unwrap_or_default().to_string()
    };
    assert_eq!(first("in.csv"), first("above.csv"));
    run(
        &specs,
        &[
            "sweep",
            "sweep.toml",
            "--quiet",
            "--shard",
            "0/2",
            "--out",
            "../s0.csv",
        ],
    );
    run(
        &d,
        &[
            "sweep",
            "specs/sweep.toml",
            "--quiet",
            "--shard",
            "1/2",
            "--out",
            "s1.csv",
        ],
    );
    run(&d, &["merge", "s0.csv", "s1.csv", "--out", "merged.csv"]);
    assert_eq!(rows("merged.csv"), rows("above.csv"));
    // Other contents under the same name are another sweep's rows.
    std::fs::write(specs.join("road.csv"), profile(0.006)).expect("rougher");
    run(
        &d,
        &["sweep", "specs/sweep.toml", "--quiet", "--out", "other.csv"],
    );
    assert_ne!(first("other.csv"), first("above.csv"));
}

#[test]
fn unwritable_output_folder_is_refused_cleanly() {
    let d = tmpdir("ro");
    let ro = d.join("ro");
    std::fs::create_dir_all(&ro).expect("mkdir");
    let mut perm = std::fs::metadata(&ro).expect("meta").permissions();
    std::os::unix::fs::PermissionsExt::set_mode(&mut perm, 0o555);
    std::fs::set_permissions(&ro, perm).expect("chmod");
    // Root ignores permission bits: whether the folder is writable decides what is right.
    let writable = std::fs::write(ro.join("probe"), b"x").is_ok();
    let _ = std::fs::remove_file(ro.join("probe"));
    let o = hvrs(&[
        "simulate",
        "--t-end",
        "0.1",
        "--out",
        ro.join("x.csv").to_str().expect("p"),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    if writable {
        assert!(
            o.status.success(),
            "a writable folder takes the output: {err}"
        );
    } else {
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains("cannot write in folder"), "{err}");
    }
}
