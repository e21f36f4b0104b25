//! `hvrs reproduce` and `hvrs dyno`: every figure there with its series, the tables in the
//! direction the paper reports, nothing half-written on bad input.

use crate::common::{hvrs, tmpdir};

#[test]
fn reproduce_writes_every_figure_and_the_tables() {
    let d = tmpdir("ok");
    let out = d.join("report");
    let o = hvrs(&["reproduce", "--out", out.to_str().expect("p")]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let expect: &[(&str, &[&str])] = &[
        (
            "fig4a-body_acc.svg",
            &["m_r = 0", "β = m_r/m_u = 1.35", "f_sy"],
        ),
        ("fig4b-rel_dynamic_load.svg", &["m_r = 0"]),
        ("fig4c-suspension_deflection.svg", &["m_r = 0"]),
        (
            "fig6a-body_acc.svg",
            &[
                "without HVRS",
                "with HVRS (P(H) weighted)",
                "f_msy",
                "f_muy",
                "f_mhy",
            ],
        ),
        ("fig6b-rel_dynamic_load.svg", &["without HVRS"]),
        ("fig6c-suspension_deflection.svg", &["without HVRS"]),
        ("fig7-inertial-force.svg", &["without HVRS", "with HVRS"]),
        ("fig9a-resistance.svg", &["R_d (Ω)"]),
        ("fig9b-damping.svg", &["c_s (N·s/m)"]),
        (
            "fig12a-force-displacement.svg",
            &["without HVRS", "with HVRS", "displacement (m)"],
        ),
        ("fig12b-force-velocity.svg", &["velocity (m/s)"]),
        ("fig13a-inertial-displacement.svg", &["with HVRS"]),
        ("fig13b-inertial-velocity.svg", &["with HVRS"]),
        (
            "fig14-body_acceleration.svg",
            &["without HVRS", "with HVRS"],
        ),
        ("fig15-body_acceleration.svg", &["PSD"]),
        ("fig16-body_acceleration.svg", &["with HVRS", "skyhook"]),
    ];
    for (file, wants) in expect {
        let svg =
            std::fs::read_to_string(out.join(file)).unwrap_or_else(|_| panic!("{file} missing"));
        assert!(
            svg.starts_with("<svg") && svg.contains("<polyline"),
            "{file} has no curve"
        );
        let png = std::fs::read(out.join(file.replace(".svg", ".png")))
            .unwrap_or_else(|_| panic!("{file}: PNG missing"));
        assert!(
            png.starts_with(b"\x89PNG") && png.len() > 5_000,
            "{file}: PNG empty"
        );
        for w in *wants {
            assert!(svg.contains(w), "{file} lacks '{w}'");
        }
    }
    let html = std::fs::read_to_string(out.join("report.html")).expect("html");
    assert!(
        html.matches("<svg").count() >= 22,
        "figures embedded in the report"
    );
    assert!(std::fs::read_to_string(out.join("report.md"))
        .expect("md")
        .contains("Where simulation and bench differ"));
    let t: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("tables.json")).expect("json"))
            .expect("parse");
    let sim = &t["table6"]["simulated"];
    let (without, with) = (&sim["without_hvrs"], &sim["with_hvrs"]);
    for k in 0..2 {
        assert!(
            with[k].as_f64() < without[k].as_f64(),
            "Table 6: the HVRS must lower column {k}: {sim}"
        );
    }
    // Run again into the same folder: an earlier report is replaced whole.
    assert!(hvrs(&["reproduce", "--out", out.to_str().expect("p")])
        .status
        .success());
    let left: Vec<_> = std::fs::read_dir(&d)
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert_eq!(left.len(), 1, "no staging folder left: {left:?}");
}

#[test]
fn reproduce_refuses_a_foreign_folder_and_a_missing_parent() {
    let d = tmpdir("bad");
    let foreign = d.join("mine");
    std::fs::create_dir_all(&foreign).expect("mkdir");
    std::fs::write(foreign.join("thesis.tex"), "precious").expect("w");
    let o = hvrs(&["reproduce", "--out", foreign.to_str().expect("p")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("is not an earlier hvrs report"));
    assert_eq!(
        std::fs::read_to_string(foreign.join("thesis.tex")).expect("kept"),
        "precious"
    );
    let o = hvrs(&[
        "reproduce",
        "--out",
        d.join("no/such/dir").to_str().expect("p"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("does not exist"));
}

#[test]
fn dyno_reports_loops_and_the_hvrs_damps_the_backlash_oscillation() {
    let d = tmpdir("dyno");
    let csv = d.join("loops.csv");
    let fig = d.join("dyno");
    let o = hvrs(&[
        "dyno",
        "--backlash",
        "0.0005",
        "--out",
        csv.to_str().expect("p"),
        "--figure",
        fig.to_str().expect("p"),
    ]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let peaks: Vec<f64> = text
        .lines()
        .filter(|l| l.contains("peak force"))
        .filter_map(|l| {
            l.split("peak force")
                .nth(1)?
                .split_whitespace()
                .next()?
                .parse()
                .ok()
        })
        .collect();
    assert_eq!(peaks.len(), 2, "{text}");
    assert!(
        peaks[1] < 0.5 * peaks[0],
        "with HVRS the dead-band impacts are softened: {peaks:?}"
    );
    let rows = std::fs::read_to_string(&csv).expect("csv");
    assert!(rows.starts_with("t,displacement,velocity,force_without,force_with"));
    assert!(std::fs::read_to_string(d.join("dyno-displacement.svg"))
        .expect("svg")
        .contains("with HVRS"));
    let o = hvrs(&["dyno", "--backlash", "0.2"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--backlash = 0.2"));
    // A semi-active configuration's damper is tested at its passive setting, and the header
    // says so; a passive one's says nothing of it.
    let o = hvrs(&["dyno", "--preset", "paper-bench-skyhook"]);
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success() && text.contains("(the passive setting: 'skyhook' switches"),
        "{text}"
    );
    assert!(!hvrs(&["dyno"]).stdout.windows(7).any(|w| w == b"passive"));
    // That passive setting is the rig's to read (a run under the law would not read it), and
    // so is the node of a traditional layout's file: the rig runs without and with it.
    let file = d.join("traditional.toml");
    std::fs::write(
        &file,
        "preset = \"paper-bench-traditional\"\n[hvrs]\nk_h = 40000.0\n",
    )
    .expect("file");
    for args in [
        vec![
            "dyno",
            "--preset",
            "paper-bench-skyhook",
            "--set",
            "d_u=0.3",
        ],
        vec!["dyno", file.to_str().expect("p")],
    ] {
        let o = hvrs(&args);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // What the rig has not, it refuses: the HVRS stroke limit, the damping with the load
    // resistor disconnected.
    for (args, want) in [
        (
            vec!["dyno", "--set", "l_h=0.005"],
            "--set hvrs.l_h: dyno does not use it",
        ),
        (
            vec!["dyno", "--open-circuit", "--set", "r_d=80"],
            "--set absorber.r_d: dyno does not use it (--open-circuit",
        ),
    ] {
        let o = hvrs(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            o.status.code() == Some(2) && err.contains(want),
            "{args:?}: {err}"
        );
    }
}
