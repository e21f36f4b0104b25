//! `hvrs optimize` as a user drives it: the same front whatever the thread count, a killed
//! run resumed to the same bytes, no evaluation file overwritten, bad problems named by field.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::common::{bin, hvrs, listing, tmpdir};

/// A small problem: three variables, two objectives and a constraint, 2 s runs,
/// 16 candidates × 6 generations.
const SMALL: &str = r#"
name = "small"
seed = 7
population = 16
generations = 5
[baseline]
preset = "paper-bench"
sim.t_end = 2.0
[[variable]]
param = "k_h"
min = 10000.0
max = 120000.0
scale = "log"
[[variable]]
param = "c_h"
min = 50.0
max = 2000.0
scale = "log"
[[variable]]
param = "l_h"
values = [0.005, 0.01, 0.02]
[[objective]]
metric = "rms_body_acc"
[[objective]]
metric = "mean_recoverable_power"
sense = "max"
[[constraint]]
expr = "rms_suspension_deflection <= 0.02"
"#;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Runs the small problem into `dir/name.csv` with `threads`, returning the three files.
fn optimise(dir: &Path, name: &str, threads: &str, extra: &[&str]) -> [Vec<u8>; 3] {
    let spec = dir.join("small.toml");
    std::fs::write(&spec, SMALL).expect("spec");
    let out = dir.join(format!("{name}.csv"));
    let mut args = vec![
        "optimize",
        s(&spec),
        "--out",
        s(&out),
        "--threads",
        threads,
        "--quiet",
    ];
    args.extend_from_slice(extra);
    let o = hvrs(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    [
        read(&out),
        read(&dir.join(format!("{name}.evals.csv"))),
        read(&dir.join(format!("{name}.history.csv"))),
    ]
}

#[test]
fn the_front_is_the_same_bytes_on_one_and_two_threads_and_satisfies_its_constraint() {
    let d = tmpdir("opt-threads");
    let one = optimise(&d, "one", "1", &[]);
    let two = optimise(&d, "two", "2", &[]);
    assert!(one == two, "files differ between 1 and 2 threads");
    let front = String::from_utf8_lossy(&one[0]).into_owned();
    let evals = String::from_utf8_lossy(&one[1]).into_owned();
    // 16 × 6 evaluations, each a row (after the comment and header lines).
    let rows = evals.lines().filter(|l| !l.starts_with('#')).count() - 1;
    assert_eq!(rows, 96, "{evals}");
    let mut lines = front.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no {name} in {header:?}"))
    };
    let (sd, lh) = (col("rms_suspension_deflection"), col("l_h"));
    let mut n = 0;
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let v: f64 = f[sd].parse().expect("number");
        assert!(v <= 0.02, "infeasible design on the front: {l}");
        let l_h: f64 = f[lh].parse().expect("number");
        assert!(
            [0.005, 0.01, 0.02].contains(&l_h),
            "l_h {l_h} not a listed value"
        );
        n += 1;
    }
    assert!(n >= 3, "front of {n} designs");
    let history = String::from_utf8_lossy(&one[2]).into_owned();
    let hv: Vec<f64> = history
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(2).and_then(|v| v.parse().ok()))
        .collect();
    assert_eq!(hv.len(), 6, "{history}");
    assert!(
        hv.windows(2).all(|w| w[1] >= w[0]),
        "hypervolume fell: {hv:?}"
    );
}

#[test]
fn the_front_and_its_convergence_are_plotted() {
    let d = tmpdir("opt-plot");
    optimise(&d, "p", "2", &[]);
    let front = d.join("p.csv");
    for (kind, svg) in [("pareto", "pareto.svg"), ("convergence", "conv.svg")] {
        let out = d.join(svg);
        let o = hvrs(&["plot", kind, s(&front), "--out", s(&out)]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let text = std::fs::read_to_string(&out).expect("svg");
        assert!(text.contains("<svg"), "{kind}: {text}");
    }
    let pareto = std::fs::read_to_string(d.join("pareto.svg")).expect("svg");
    assert!(pareto.contains("96 evaluations"), "{pareto}");
    let conv = std::fs::read_to_string(d.join("conv.svg")).expect("svg");
    assert!(conv.contains("each of 6 generations"), "{conv}");
    // The front's objectives are its problem's: others asked for would be ignored.
    let o = hvrs(&[
        "plot",
        "pareto",
        s(&front),
        "--objectives",
        "min:rms_body_acc,max:mean_recoverable_power",
        "--out",
        s(&d.join("p2.svg")),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2)
            && err.contains("is the front of an optimisation, whose objectives are its problem's"),
        "{err}"
    );
    assert!(!d.join("p2.svg").exists());
    // A sweep table is not an optimiser's history.
    std::fs::remove_file(d.join("p.history.csv")).expect("rm");
    let o = hvrs(&[
        "plot",
        "convergence",
        s(&front),
        "--out",
        s(&d.join("c2.svg")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("history"));
}

#[test]
fn a_killed_or_truncated_run_resumes_to_the_same_bytes() {
    let d = tmpdir("opt-resume");
    let whole = optimise(&d, "whole", "2", &[]);
    // Truncated evaluations (cut inside a row), then --resume.
    let evals = d.join("cut.evals.csv");
    let cut = &whole[1][..whole[1].len() * 3 / 5];
    std::fs::write(&evals, cut).expect("write");
    let resumed = optimise(&d, "cut", "1", &["--resume"]);
    assert!(
        resumed == whole,
        "resumed files differ from the uninterrupted ones"
    );
    // Killed while it runs (once some generations are on disk), then resumed.
    let spec = d.join("small.toml");
    let long = SMALL
        .replace("generations = 5", "generations = 60")
        .replace("sim.t_end = 2.0", "sim.t_end = 10.0");
    std::fs::write(&spec, &long).expect("spec");
    let full = d.join("full.csv");
    let o = hvrs(&["optimize", s(&spec), "--out", s(&full), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let killed = d.join("killed.csv");
    let killed_evals = d.join("killed.evals.csv");
    let mut child = Command::new(bin())
        .args(["optimize", s(&spec), "--out", s(&killed), "--quiet"])
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let rows = |p: &Path| {
        std::fs::read_to_string(p)
            .map(|t| t.lines().count())
            .unwrap_or(0)
    };
    let waited = std::time::Instant::now();
    while rows(&killed_evals) < 40 && waited.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
    assert!(!killed.exists(), "the run finished before it was killed");
    let o = hvrs(&[
        "optimize",
        s(&spec),
        "--out",
        s(&killed),
        "--quiet",
        "--resume",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for ext in ["csv", "evals.csv", "history.csv"] {
        let a = read(&d.join(format!("full.{ext}")));
        let b = read(&d.join(format!("killed.{ext}")));
        assert!(a == b, "killed.{ext} differs after --resume");
    }
}

#[test]
fn damaged_evaluations_are_computed_again_never_replayed() {
    let d = tmpdir("opt-damaged");
    let whole = optimise(&d, "whole", "2", &[]);
    let text = String::from_utf8(whole[1].clone()).expect("utf8");
    let lines: Vec<&str> = text.lines().collect();
    // Row `k` (0-based after the two header lines) with its first metric replaced by `with`,
    // or its status, or a field added.
    let edit = |k: usize, f: &dyn Fn(&str) -> String| {
        let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
        l[2 + k] = f(&l[2 + k]);
        l.join("\n") + "\n"
    };
    let metric = |with: &'static str| {
        move |row: &str| {
            let at = row.find(",ok,").expect("an ok row") + 4;
            let end = at + row[at..].find(',').expect("more fields");
            format!("{}{with}{}", &row[..at], &row[end..])
        }
    };
    let without_row_4 = {
        let mut l: Vec<&str> = lines.clone();
        l.remove(2 + 4);
        l.join("\n") + "\n"
    };
    let cases: [(&str, String, &str); 5] = [
        ("order", without_row_4, "index '5' where 4 belongs"),
        (
            "nan",
            edit(3, &metric("NaN")),
            "= 'NaN' is not a number as hvrs writes it",
        ),
        ("empty", edit(3, &metric("")), "is empty in an ok row"),
        (
            "status",
            edit(5, &|r| r.replacen(",ok,", ",fine,", 1)),
            "status 'fine'",
        ),
        (
            "field",
            edit(7, &|r| r.replacen(",ok,", ",ok,1,", 1)),
            "fields where the header has",
        ),
    ];
    // `--resume` of the small problem into `name`.csv with `evals` as its evaluations file.
    let resume = |name: &str, evals: &str| {
        std::fs::write(d.join(format!("{name}.evals.csv")), evals).expect("write");
        let out = d.join(format!("{name}.csv"));
        let spec = d.join("small.toml");
        let o = hvrs(&[
            "optimize",
            s(&spec),
            "--out",
            s(&out),
            "--quiet",
            "--resume",
        ]);
        (o, out)
    };
    for (what, damaged, why) in cases {
        assert_ne!(damaged.as_bytes(), &whole[1][..], "{what}: nothing damaged");
        let (o, out) = resume(what, &damaged);
        assert!(
            o.status.success(),
            "{what}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let said = String::from_utf8_lossy(&o.stdout);
        assert!(
            said.contains("damaged rows of") && said.contains(why),
            "{what}: {said}"
        );
        let again = [
            read(&out),
            read(&d.join(format!("{what}.evals.csv"))),
            read(&d.join(format!("{what}.history.csv"))),
        ];
        assert!(
            again == whole,
            "{what}: the files differ from the undamaged run's"
        );
    }
    // A changed variable (or an earlier value that changed the optimiser's later candidates)
    // cannot be told from a damaged row: refused, the file left as it is.
    let changed = edit(4, &|r| {
        let f: Vec<&str> = r.splitn(4, ',').collect();
        format!("{},{},{}1,{}", f[0], f[1], f[2], f[3])
    });
    let (o, out) = resume("changed", &changed);
    let evals = d.join("changed.evals.csv");
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        o.status.code() == Some(2) && e.contains("evaluation 4 is not the candidate"),
        "{e}"
    );
    assert_eq!(std::fs::read_to_string(&evals).expect("kept"), changed);
    assert!(!out.exists());
}

#[test]
fn existing_evaluations_are_never_overwritten_and_a_changed_problem_is_refused() {
    let d = tmpdir("opt-refuse");
    let first = optimise(&d, "f", "2", &[]);
    let spec = d.join("small.toml");
    let o = hvrs(&[
        "optimize",
        s(&spec),
        "--out",
        s(&d.join("f.csv")),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--resume"), "{err}");
    assert_eq!(
        read(&d.join("f.evals.csv")),
        first[1],
        "evaluations changed"
    );
    // The same file resumed under another problem: refused, nothing changed.
    std::fs::write(&spec, SMALL.replace("seed = 7", "seed = 8")).expect("spec");
    let o = hvrs(&[
        "optimize",
        s(&spec),
        "--out",
        s(&d.join("f.csv")),
        "--quiet",
        "--resume",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(
        read(&d.join("f.evals.csv")),
        first[1],
        "evaluations changed"
    );
    // The problem itself as --out: refused before anything runs.
    let o = hvrs(&["optimize", s(&spec), "--out", s(&spec)]);
    assert_eq!(o.status.code(), Some(2));
    let before = listing(&d);
    assert!(before.iter().all(|n| !n.contains(".tmp")), "{before:?}");
}

#[test]
fn a_stationary_screen_runs_fewer_time_domain_runs_and_resumes_to_the_same_bytes() {
    let d = tmpdir("opt-screen");
    let screened = SMALL
        .replace(
            "population = 16",
            "population = 16\nscreen = \"stationary\"",
        )
        .replace("values = [0.005, 0.01, 0.02]", "values = [\"inf\"]");
    let spec = d.join("small.toml");
    std::fs::write(&spec, &screened).expect("spec");
    let out = d.join("s.csv");
    let o = hvrs(&["optimize", s(&spec), "--out", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let line = text
        .lines()
        .find(|l| l.contains("screened out"))
        .expect("summary");
    let count = |what: &str| -> usize {
        let i = line.find(what).expect(what);
        line[..i]
            .split_whitespace()
            .last()
            .and_then(|v| v.trim_start_matches('(').parse().ok())
            .unwrap_or_else(|| panic!("{line}"))
    };
    let (runs, skipped) = (count("evaluations in"), count("screened out"));
    assert!(skipped > 0, "nothing screened: {line}");
    assert_eq!(runs + skipped, 96, "{line}");
    let evals = read(&d.join("s.evals.csv"));
    let rows = String::from_utf8_lossy(&evals)
        .lines()
        .filter(|l| !l.starts_with('#'))
        .count()
        - 1;
    assert_eq!(rows, runs, "every time-domain run is a row");
    // Cut and resumed: the same files (the screen is recomputed, not stored).
    std::fs::write(d.join("s.evals.csv"), &evals[..evals.len() / 2]).expect("cut");
    let o = hvrs(&[
        "optimize",
        s(&spec),
        "--out",
        s(&out),
        "--resume",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        read(&d.join("s.evals.csv")) == evals,
        "resumed evaluations differ"
    );
    // An objective without a stationary value cannot be screened by.
    let bad = screened.replace("metric = \"rms_body_acc\"", "metric = \"vdv_wk\"");
    std::fs::write(&spec, bad).expect("spec");
    let o = hvrs(&["optimize", s(&spec), "--out", s(&d.join("b.csv"))]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("objective[0].metric") && err.contains("vdv_wk"),
        "{err}"
    );
}

#[test]
fn bad_problems_name_the_field_the_value_and_the_range() {
    let d = tmpdir("opt-bad");
    let cases: [(&str, &str, &str); 7] = [
        ("population = 16", "population = 2", "population"),
        ("min = 50.0", "min = -50.0", "c_h"),
        (
            "scale = \"log\"\n[[variable]]\nparam = \"c_h\"",
            "scale = \"cubic\"\n[[variable]]\nparam = \"c_h\"",
            "cubic",
        ),
        (
            "metric = \"rms_body_acc\"",
            "metric = \"rms_body_ac\"",
            "rms_body_ac",
        ),
        ("sense = \"max\"", "sense = \"most\"", "sense"),
        ("<= 0.02", "<= zero", "constraint"),
        ("param = \"l_h\"", "param = \"k_h\"", "k_h"),
    ];
    for (i, (from, to, field)) in cases.iter().enumerate() {
        assert!(SMALL.contains(from), "case {i}: {from}");
        let spec = d.join(format!("bad{i}.toml"));
        std::fs::write(&spec, SMALL.replacen(from, to, 1)).expect("spec");
        let out = d.join(format!("bad{i}.csv"));
        let o = hvrs(&["optimize", s(&spec), "--out", s(&out), "--quiet"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {i}: {err}");
        // One line of message (a TOML syntax error adds the source line under it).
        let first = err.lines().next().unwrap_or_default();
        assert!(first.contains(field), "case {i} should name {field}: {err}");
        assert!(!out.exists(), "case {i} wrote {}", out.display());
    }
}

/// Writes `problem` as NAME.toml in `dir` and runs `hvrs optimize` on it into NAME.csv.
fn optimise_problem(dir: &Path, name: &str, problem: &str) -> std::process::Output {
    let spec = dir.join(format!("{name}.toml"));
    std::fs::write(&spec, problem).expect("spec");
    let out = dir.join(format!("{name}.csv"));
    hvrs(&["optimize", s(&spec), "--out", s(&out), "--quiet"])
}

/// A problem of 8 candidates × 2 generations over one variable of the paper bench, 1 s runs.
fn one_variable(analysis: &str, param: &str, (lo, hi): (&str, &str), goals: &str) -> String {
    format!(
        "analysis = \"{analysis}\"\npopulation = 8\ngenerations = 1\n[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 1.0\n[[variable]]\nparam = \"{param}\"\nmin = {lo}\nmax = {hi}\n{goals}"
    )
}

#[test]
fn a_variable_no_objective_depends_on_is_refused() {
    let d = tmpdir("opt-tie");
    let stat = "[[objective]]\nmetric = \"stat_rms_body_acc\"\n[[objective]]\nmetric = \"stat_rms_suspension_deflection\"\n";
    let time =
        "[[objective]]\nmetric = \"rms_body_acc\"\n[[objective]]\nmetric = \"peak_tyre_load\"\n";
    let refused = |name: &str, problem: String, want: &str| {
        let o = optimise_problem(&d, name, &problem);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            o.status.code() == Some(2) && err.contains(want),
            "{name}: {err}"
        );
        // Refused before anything is written.
        let left: Vec<String> = listing(&d)
            .into_iter()
            .filter(|f| f.starts_with(name) && !f.ends_with(".toml"))
            .collect();
        assert!(left.is_empty(), "{name}: {left:?}");
    };
    // The stroke limit is not in the free linear system: every candidate would tie.
    refused(
        "lh",
        one_variable("stationary", "l_h", ("0.005", "0.02"), stat),
        "variable[0]: l_h changes no objective between 0.005 and 0.02: the stationary RMS is the free linear system's",
    );
    // A bump stop's stiffness without bump stops is read by no candidate at all.
    refused(
        "bump",
        one_variable("time", "k_bump", ("1e5", "1e6"), time),
        "variable[0].param: vehicle.k_bump is read by no configuration: the car has no bump stops",
    );
    // Bump stops the wheel never reaches in 1 s: read, but the objectives tie.
    refused(
        "unreached",
        one_variable("time", "k_bump", ("1e5", "1e6"), time)
            .replace("[baseline.sim]", "[baseline.vehicle]\nbump_stops = true\nl_s = 0.5\n[baseline.sim]"),
        "k_bump changes no objective between 100000 and 1000000: the objectives have the same bits at both",
    );
    // k_h is in both: the problems run.
    for (name, analysis, goals) in [("kh_stat", "stationary", stat), ("kh_time", "time", time)] {
        let o = optimise_problem(
            &d,
            name,
            &one_variable(analysis, "k_h", ("1e4", "1e5"), goals),
        );
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}

#[test]
fn an_empty_front_says_why() {
    let d = tmpdir("opt-empty");
    // A deflection no design reaches: every evaluation violates the constraint.
    let tight = "[[objective]]\nmetric = \"rms_body_acc\"\n[[constraint]]\nexpr = \"rms_suspension_deflection <= 0.0001\"\n";
    let o = optimise_problem(
        &d,
        "tight",
        &one_variable("time", "k_h", ("1e4", "1e5"), tight),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(
        said.contains("front: 0 feasible designs")
            && said
                .contains("no design is feasible: 16 violate a constraint (nearest: evaluation #")
            && said.contains("0 failed or lack"),
        "{said}"
    );
}

#[test]
fn a_table_to_compare_with_is_of_the_same_design_space() {
    let d = tmpdir("opt-compare");
    let w = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).expect("fixture");
        p
    };
    let grid = w(
        "grid.toml",
        "[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = 0.5\n[[axis]]\nparam = \"k_h\"\nstart = 2e4\nstop = 4e4\ncount = 5\n",
    );
    let table = d.join("grid.csv");
    let o = hvrs(&["sweep", s(&grid), "--out", s(&table), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let problem = |name: &str, t_end: &str, param: &str| {
        w(
            name,
            &format!("population = 4\ngenerations = 1\n[baseline]\npreset = \"paper-bench\"\n[baseline.sim]\nt_end = {t_end}\n[[variable]]\nparam = \"{param}\"\nmin = 2e2\nmax = 4e4\n[[objective]]\nmetric = \"rms_body_acc\"\n[[objective]]\nmetric = \"mean_recoverable_power\"\n"),
        )
    };
    let run = |spec: &Path, out: &str| {
        hvrs(&[
            "optimize",
            s(spec),
            "--out",
            s(&d.join(out)),
            "--quiet",
            "--compare",
            s(&table),
        ])
    };
    // The same baseline over the same variable: compared.
    let o = run(&problem("same.toml", "0.5", "k_h"), "same.csv");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("grid.csv: 5 rows, front "),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // Another run length (not in the table's rows), or another variable: refused before
    // anything runs or is written.
    let before = listing(&d);
    for (spec, want) in [
        (
            problem("longer.toml", "1.0", "k_h"),
            "grid.csv: row 0 is not what this problem computes for its parameters (rms_body_acc = ",
        ),
        (
            problem("other.toml", "0.5", "c_h"),
            "grid.csv: varies k_h, which is not a variable of this problem (c_h)",
        ),
    ] {
        let o = run(&spec, "x.csv");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(want), "{err}");
        let mut now = listing(&d);
        now.retain(|f| !f.ends_with(".toml"));
        let mut was = before.clone();
        was.retain(|f| !f.ends_with(".toml"));
        assert_eq!(now, was, "nothing written");
    }
}

#[test]
fn a_problem_on_a_road_file_resumes_from_any_folder_and_not_after_the_road_changed() {
    // problems/p.toml names road.csv beside it. Its hash had held the path as spelled from
    // the working directory (and not the road's contents): resumed from another folder it was
    // "another optimisation", resumed after the road changed it went on with the old road's
    // evaluations.
    let d = tmpdir("opt-road");
    let problems = d.join("problems");
    std::fs::create_dir_all(&problems).expect("problems");
    let profile = crate::common::sine_profile;
    std::fs::write(problems.join("road.csv"), profile(0.005)).expect("road");
    let problem = "name = \"road\"\nseed = 1\npopulation = 8\ngenerations = 1\n[baseline]\npreset = \"paper-bench\"\n[baseline.road]\nkind = \"csv\"\nfile = \"road.csv\"\n[baseline.sim]\nt_end = 1.0\n[[variable]]\nparam = \"k_h\"\nmin = 10000.0\nmax = 120000.0\n[[objective]]\nmetric = \"rms_body_acc\"\n[[objective]]\nmetric = \"mean_recoverable_power\"\nsense = \"max\"\n";
    std::fs::write(problems.join("p.toml"), problem).expect("problem");
    let run = |cwd: &Path, args: &[&str]| {
        Command::new(bin())
            .args(args)
            .current_dir(cwd)
            .output()
            .expect("run")
    };
    let o = run(
        &d,
        &["optimize", "problems/p.toml", "--quiet", "--out", "f.csv"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let front = std::fs::read(d.join("f.csv")).expect("front");
    let o = run(
        &problems,
        &[
            "optimize", "p.toml", "--quiet", "--resume", "--out", "../f.csv",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read(d.join("f.csv")).expect("front"), front);
    std::fs::write(problems.join("road.csv"), profile(0.01)).expect("rougher");
    let o = run(
        &d,
        &[
            "optimize",
            "problems/p.toml",
            "--quiet",
            "--resume",
            "--out",
            "f.csv",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("another optimisation"), "{err}");
    assert_eq!(std::fs::read(d.join("f.csv")).expect("front"), front);
}
