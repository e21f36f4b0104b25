//! `hvrs reproduce`: the paper's results regenerated from simulation into one folder, with a
//! self-contained report.html (figures inline, made from the Markdown by pulldown-cmark), a
//! Markdown copy, tables.json and a manifest of the files written. One function per figure
//! group and per table. The folder is built under a temporary name and moved into place whole;
//! an existing folder is replaced only when it holds nothing but what an earlier run wrote.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hvrs_integrator::freq::{crossings, log_grid, peaks, response, stroke_limited, Response};
use hvrs_integrator::lyapunov::stationary_rms;
use hvrs_integrator::{Engine, Metric, Metrics, RecordError, Sample};
use hvrs_model::config::{Config, Kind};
use hvrs_model::{presets, RawConfig};
use serde_json::json;

use crate::atomic::AtomicDir;
use crate::svg::{line_plot, Axis, Series};
use crate::CliError;

/// Arguments of `hvrs reproduce`.
#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    /// Output folder (created; replaced only if it holds an earlier report and nothing else).
    #[arg(long, default_value = "reproduce")]
    pub out: PathBuf,
}

/// The list of files a report folder holds, written by the run that made it.
const MANIFEST: &str = "manifest.json";

fn cfg(preset: &str, sets: &[(&str, &str)]) -> Result<Config, CliError> {
    let mut raw: RawConfig = presets::preset(preset)?;
    for (k, v) in sets {
        raw.set_str(k, v)?;
    }
    Ok(Config::from_raw(&raw)?)
}

/// One figure of the report.
struct Fig {
    file: String,
    caption: String,
    svg: String,
}

/// The report being assembled.
#[derive(Default)]
struct Report {
    figs: Vec<Fig>,
    /// Markdown sections (tables and notes), in order.
    markdown: String,
    tables: serde_json::Map<String, serde_json::Value>,
}

fn series(name: &str, f: &[f64], v: &[f64]) -> Series {
    Series {
        name: name.into(),
        points: f.iter().copied().zip(v.iter().copied()).collect(),
        scatter: false,
    }
}

fn axis(label: &str, log: bool) -> Axis {
    Axis {
        label: label.into(),
        log,
    }
}

fn freq_fig(
    file: &str,
    title: &str,
    ch: &str,
    unit: &str,
    curves: &[(&str, &Response)],
    marks: &[(f64, String)],
    caption: &str,
) -> Fig {
    let s: Vec<Series> = curves
        .iter()
        .map(|(n, r)| series(n, &r.freq, r.channel(ch).unwrap_or(&[])))
        .collect();
    Fig {
        file: file.into(),
        caption: caption.into(),
        svg: line_plot(
            title,
            &axis("frequency (Hz)", true),
            &axis(&format!("|H| ({unit})"), true),
            &s,
            marks,
        ),
    }
}

fn marks(freqs: &[f64], names: &[&str]) -> Vec<(f64, String)> {
    freqs
        .iter()
        .zip(names)
        .map(|(f, n)| (*f, format!("{n} {f:.2} Hz")))
        .collect()
}

/// The three response channels of Figs. 4 and 6: (channel, unit, panel letter).
const PANELS: [(&str, &str, &str); 3] = [
    ("body_acc", "1/s", "a"),
    ("rel_dynamic_load", "s/m", "b"),
    ("suspension_deflection", "s", "c"),
];

/// Fig. 4: the traditional layout with m_r = 0 and with β = 1.35 (Table 2).
fn fig4(r: &mut Report, f: &[f64]) -> Result<(), CliError> {
    let t0 = response(
        &cfg("paper-ratios", &[("kind", "traditional"), ("m_r", "0")])?,
        f,
    )?;
    let t1 = response(&cfg("paper-ratios", &[("kind", "traditional")])?, f)?;
    let f1 = peaks(f, t0.channel("body_acc").unwrap_or(&[]))
        .first()
        .map_or(1.0, |p| p.0);
    for (ch, unit, name) in PANELS {
        let x: Vec<f64> = crossings(
            f,
            t0.channel(ch).unwrap_or(&[]),
            t1.channel(ch).unwrap_or(&[]),
        )
        .into_iter()
        .filter(|c| *c > f1)
        .collect();
        r.figs.push(freq_fig(
            &format!("fig4{name}-{ch}.svg"),
            &format!("Fig. 4{name}: {ch} / road velocity, traditional layout"),
            ch,
            unit,
            &[("m_r = 0", &t0), ("β = m_r/m_u = 1.35", &t1)],
            &marks(&x[..x.len().min(1)], &["f_sy"]),
            "The equivalent inertial mass raises the high-frequency response: above f_sy the β = 1.35 curve lies over the m_r = 0 one.",
        ));
    }
    Ok(())
}

/// Figs. 6 and 7: traditional against the stroke-limited HVRS (P(H) weighted).
fn fig6_7(r: &mut Report, f: &[f64]) -> Result<(), CliError> {
    let trad = response(&cfg("paper-ratios", &[("kind", "traditional")])?, f)?;
    let hv = stroke_limited(&cfg("paper-ratios", &[])?, f, 0.1)?.0;
    for (ch, unit, name) in PANELS {
        let x = crossings(
            f,
            hv.channel(ch).unwrap_or(&[]),
            trad.channel(ch).unwrap_or(&[]),
        );
        r.figs.push(freq_fig(
            &format!("fig6{name}-{ch}.svg"),
            &format!("Fig. 6{name}: {ch} / road velocity"),
            ch,
            unit,
            &[("without HVRS", &trad), ("with HVRS (P(H) weighted)", &hv)],
            &marks(&x[..x.len().min(3)], &["f_msy", "f_muy", "f_mhy"]),
            "Crossings of the HVRS and traditional curves, from low to high frequency, are marked as the paper names them.",
        ));
    }
    r.figs.push(freq_fig(
        "fig7-inertial-force.svg",
        "Fig. 7: inertial force / road velocity",
        "inertial_force",
        "N·s/m",
        &[("without HVRS", &trad), ("with HVRS (P(H) weighted)", &hv)],
        &[],
        "The HVRS cuts the inertial force above its own frequency.",
    ));
    Ok(())
}

/// Fig. 9: R_d and c_s against the PWM duty (Eqs. 25–26).
fn fig9(r: &mut Report) -> Result<(), CliError> {
    let a = cfg("paper-bench", &[])?.absorber;
    let duty: Vec<f64> = (1..=100).map(|k| k as f64 / 100.0).collect();
    let curve = |name: &str, v: Vec<f64>| series(name, &duty, &v);
    r.figs.push(Fig {
        file: "fig9a-resistance.svg".into(),
        caption: "Eq. 25: R_d = R_r / d_u.".into(),
        svg: line_plot(
            "Fig. 9a: dissipation resistance",
            &axis("PWM duty d_u (–)", false),
            &axis("R_d (Ω)", true),
            &[curve("R_d", duty.iter().map(|d| a.r_r / d).collect())],
            &[],
        ),
    });
    r.figs.push(Fig {
        file: "fig9b-damping.svg".into(),
        caption: "Eq. 26 through Eq. 25: c_s is nearly linear in the duty.".into(),
        svg: line_plot(
            "Fig. 9b: damping coefficient",
            &axis("PWM duty d_u (–)", false),
            &axis("c_s (N·s/m)", false),
            &[curve(
                "c_s",
                duty.iter().map(|d| a.c_s_at_duty(*d)).collect(),
            )],
            &[],
        ),
    });
    Ok(())
}

/// Figs. 12–13: the damper rig, with a gear dead band, loaded and open.
fn fig12_13(r: &mut Report) -> Result<(), CliError> {
    let bench = cfg("paper-bench", &[])?;
    let (l0, l1) = crate::dyno::loops(&bench, 0.05, 1.0, 0.0005, false)?;
    let (d12, v12) = crate::dyno::figures(
        "Fig. 12, 1 Hz × 50 mm, R_d = 60 Ω, 0.5 mm backlash",
        &l0,
        &l1,
    );
    r.figs.push(Fig {
        file: "fig12a-force-displacement.svg".into(),
        caption: format!(
            "Peak inertial force without / with HVRS: {:.0} / {:.0} N.",
            l0.peak_inertial(),
            l1.peak_inertial()
        ),
        svg: d12,
    });
    r.figs.push(Fig {
        file: "fig12b-force-velocity.svg".into(),
        caption: "The dead band makes the force oscillate without HVRS; the HVRS smooths it."
            .into(),
        svg: v12,
    });
    let (m0, m1) = crate::dyno::loops(&bench, 0.01, 10.0, 0.0005, true)?;
    let (d13, v13) = crate::dyno::figures("Fig. 13, 10 Hz × 10 mm, load open", &m0, &m1);
    r.figs.push(Fig {
        file: "fig13a-inertial-displacement.svg".into(),
        caption: format!(
            "Open circuit: the force is inertial only; peak without / with HVRS {:.0} / {:.0} N.",
            m0.peak_inertial(),
            m1.peak_inertial()
        ),
        svg: d13,
    });
    r.figs.push(Fig {
        file: "fig13b-inertial-velocity.svg".into(),
        caption: "Inertial force against velocity at 10 Hz.".into(),
        svg: v13,
    });
    Ok(())
}

/// One of the runs behind Tables 6–7: its metrics, its trace (t, z̈_s, F_d/G_j, s_d) and the
/// stationary RMS of its free linear system.
struct TableRun {
    name: &'static str,
    metrics: Metrics,
    trace: Vec<[f64; 4]>,
    stationary: Option<Metrics>,
}

fn run_traced(name: &'static str, c: &Config) -> Result<TableRun, CliError> {
    let mut engine = Engine::new(c)?;
    let mut road = hvrs_model::road::source(&c.road, c.sim.dt, c.sim.steps)?;
    let g_j = c.vehicle.static_wheel_load();
    let mut trace = Vec::new();
    let mut rec = |s: &Sample| -> Result<(), RecordError> {
        trace.push([s.t, s.body_acc, s.tyre_load / g_j, s.x[0] - s.x[2]]);
        Ok(())
    };
    let metrics = engine.run(road.as_mut(), Some(&mut rec), 1)?.metrics;
    let mut free = c.clone();
    if free.kind == Kind::Hvrs {
        free.hvrs.l_h = f64::INFINITY;
    }
    Ok(TableRun {
        name,
        metrics,
        trace,
        stationary: stationary_rms(&free).ok(),
    })
}

/// The runs of Tables 6 and 7: class C at 60 km/h for 20 s.
fn table_runs() -> Result<[TableRun; 3], CliError> {
    Ok([
        run_traced("without HVRS", &cfg("paper-bench-traditional", &[])?)?,
        run_traced("with HVRS", &cfg("paper-bench", &[])?)?,
        run_traced("skyhook", &cfg("paper-bench-skyhook", &[])?)?,
    ])
}

/// The metrics of Tables 6 and 7, in their column order.
const TABLE_METRICS: [Metric; 3] = [
    Metric::rms_body_acc,
    Metric::rms_rel_dynamic_load,
    Metric::rms_suspension_deflection,
];

fn values(m: &Metrics) -> [f64; 3] {
    TABLE_METRICS.map(|k| m.get(k))
}

fn changed(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|k| (b[k] - a[k]) / a[k])
}

/// A Markdown table of rows of the three table metrics, with their units from the schema.
fn md_table(title: &str, rows: &[(String, [f64; 3], bool)]) -> String {
    let names = ["σ z̈_s", "σ F_d/G_j", "σ s_d"];
    let head: Vec<String> = TABLE_METRICS
        .iter()
        .zip(names)
        .map(|(m, n)| match m.def().unit {
            "–" => n.to_string(),
            u => format!("{n} ({u})"),
        })
        .collect();
    let mut md = format!(
        "## {title}\n\n| | {} |\n|---|---|---|---|\n",
        head.join(" | ")
    );
    for (name, v, pct) in rows {
        let cells: Vec<String> = v
            .iter()
            .map(|x| {
                if *pct {
                    format!("{:+.1} %", 100.0 * x)
                } else {
                    format!("{x:.4}")
                }
            })
            .collect();
        let _ = writeln!(md, "| {name} | {} |", cells.join(" | "));
    }
    md.push('\n');
    md
}

/// Comfort as ISO 2631-1 reports it (not in the paper): the W_k-weighted a_w, VDV, MTVV and
/// crest factor of the Table 6 and 7 runs, with the exact stationary a_w of the free systems
/// and the standard's comfort band (Annex C).
fn comfort_table(r: &mut Report, sims: &[TableRun; 3]) {
    use hvrs_model::comfort::comfort_band;
    let mut md = String::from(
        "## Comfort (ISO 2631-1, W_k, seated, vertical)\n\n\
Not in the paper: the frequency-weighted acceleration the standard asks for, from the same runs (the filter's states are integrated with the vehicle; impacts reach it as shocks).\n\n\
| | a_w (m/s²) | VDV (m/s^1.75) | MTVV (m/s²) | crest factor | comfort (Annex C) |\n|---|---|---|---|---|---|\n",
    );
    let mut json_rows = serde_json::Map::new();
    for t in sims {
        let m = &t.metrics;
        let _ = writeln!(
            md,
            "| simulated, {} | {:.4} | {:.4} | {:.4} | {:.2} | {} |",
            t.name,
            m.rms_body_acc_wk,
            m.vdv_wk,
            m.mtvv_wk,
            m.crest_factor_wk,
            comfort_band(m.rms_body_acc_wk)
        );
        json_rows.insert(
            t.name.replace(' ', "_"),
            json!({"a_w": m.rms_body_acc_wk, "vdv": m.vdv_wk, "mtvv": m.mtvv_wk,
                   "crest_factor": m.crest_factor_wk, "comfort": comfort_band(m.rms_body_acc_wk)}),
        );
    }
    let (a, b) = (
        sims[0].metrics.rms_body_acc_wk,
        sims[1].metrics.rms_body_acc_wk,
    );
    let _ = writeln!(
        md,
        "| simulated, changed (with vs without HVRS) | {:+.1} % | | | | |",
        100.0 * (b - a) / a
    );
    for (k, what) in [(0usize, "without HVRS"), (1, "free HVRS")] {
        if let Some(st) = &sims[k].stationary {
            let _ = writeln!(
                md,
                "| stationary (exact), {what} | {:.4} | | | | {} |",
                st.rms_body_acc_wk,
                comfort_band(st.rms_body_acc_wk)
            );
            json_rows.insert(
                format!("stationary_{}", what.replace(' ', "_")),
                json!({"a_w": st.rms_body_acc_wk}),
            );
        }
    }
    md.push('\n');
    r.markdown.push_str(&md);
    r.tables.insert(
        "comfort_iso2631".into(),
        serde_json::Value::Object(json_rows),
    );
}

/// Table 6 (passive, without and with HVRS) and Table 7 (passive and skyhook HVRS) beside the
/// paper's numbers, with the "Changed" rows.
fn tables_6_7(r: &mut Report, sims: &[TableRun; 3]) {
    let paper6 = [[2.7963, 0.3791, 0.0161], [1.8912, 0.1936, 0.0156]];
    let paper7 = [[1.8912, 0.1936, 0.0156], [1.7781, 0.1796, 0.0160]];
    let t6 = [values(&sims[0].metrics), values(&sims[1].metrics)];
    let t7 = [values(&sims[1].metrics), values(&sims[2].metrics)];
    let stat = |k: usize| sims[k].stationary.as_ref().map(values);
    let mut rows6 = vec![
        ("simulated, without HVRS".to_string(), t6[0], false),
        ("simulated, with HVRS".into(), t6[1], false),
        ("simulated, changed".into(), changed(t6[0], t6[1]), true),
        ("paper, without HVRS".into(), paper6[0], false),
        ("paper, with HVRS".into(), paper6[1], false),
        ("paper, changed".into(), changed(paper6[0], paper6[1]), true),
    ];
    if let (Some(a), Some(b)) = (stat(0), stat(1)) {
        rows6.push(("stationary (exact RMS), without HVRS".into(), a, false));
        rows6.push(("stationary (exact RMS), free HVRS".into(), b, false));
    }
    r.markdown.push_str(&md_table("Table 6 (passive)", &rows6));
    r.markdown.push_str(&md_table(
        "Table 7 (HVRS)",
        &[
            ("simulated, passive".into(), t7[0], false),
            ("simulated, skyhook".into(), t7[1], false),
            ("simulated, changed".into(), changed(t7[0], t7[1]), true),
            ("paper, passive".into(), paper7[0], false),
            ("paper, skyhook".into(), paper7[1], false),
            ("paper, changed".into(), changed(paper7[0], paper7[1]), true),
        ],
    ));
    let with = &sims[1].metrics;
    let _ = write!(
        r.markdown,
        "## Where simulation and bench differ\n\n\
- The paper's Tables 6 and 7 are bench measurements. The exact stationary RMS of the linear models reproduces their accelerations (within 0.5 %), which is what the unit-intensity road convention predicts; a single 20 s run differs from it by its statistical error (several per cent).\n\
- σ F_d/G_j comes out higher in simulation than on the bench: the tyre damping c_u passes the white part of the road velocity straight into F_d, so its value depends on how the noise is held over a step (here: one step); the bench's tyre and sensors filter it.\n\
- With the 10 mm stroke limit as a rigid plastic stop the HVRS spends {:.1} % of the time locked and sees {} impacts in 20 s; the stop lowers σ z̈_s below the free HVRS value. The bench's rubber buffer is softer (try `end_stop = \"compliant\"`).\n\
- The paper gives no skyhook gain or PWM limits: here c_sky = 2500 N·s/m, 1000 PWM levels, duty 0..1, 1 ms control period. With these the skyhook does not reproduce the paper's improvement over the passive HVRS; the direction depends on the gain and the duty range.\n\
- The dead band in Figs. 12–13 (0.5 mm) is an assumption: the paper shows the oscillation but not its size.\n\n",
        100.0 * with.stop_time_fraction,
        with.impacts
    );
    let t = &mut r.tables;
    t.insert("conditions".into(), json!("ISO class C filtered noise (unit intensity), 60 km/h, 20 s, dt = 1 ms, seed 1; HVRS with L_h = 10 mm rigid stop"));
    t.insert("table6".into(), json!({
        "simulated": { "without_hvrs": t6[0], "with_hvrs": t6[1], "changed": changed(t6[0], t6[1]) },
        "paper": { "without_hvrs": paper6[0], "with_hvrs": paper6[1], "changed": changed(paper6[0], paper6[1]) },
        "stationary_free": { "without_hvrs": stat(0), "with_hvrs": stat(1) },
    }));
    t.insert("table7".into(), json!({
        "simulated": { "passive": t7[0], "skyhook": t7[1], "changed": changed(t7[0], t7[1]) },
        "paper": { "passive": paper7[0], "skyhook": paper7[1], "changed": changed(paper7[0], paper7[1]) },
    }));
    t.insert("impacts_with_hvrs".into(), json!(with.impacts));
    t.insert(
        "stop_time_fraction_with_hvrs".into(),
        json!(with.stop_time_fraction),
    );
}

/// The signals of the traces: (column of the trace, name, unit).
const TRACED: [(usize, &str, &str); 3] = [
    (1, "body acceleration", "m/s²"),
    (2, "F_d/G_j", "–"),
    (3, "s_d", "m"),
];

/// Figs. 14 and 16: the first 5 s of the traces (passive without/with HVRS, passive/skyhook).
fn fig14_16(r: &mut Report, sims: &[TableRun; 3]) {
    for (k, ch, unit) in TRACED {
        for (fig, title, pair) in [
            ("fig14", "Fig. 14:", [0usize, 1]),
            ("fig16", "Fig. 16:", [1, 2]),
        ] {
            let s: Vec<Series> = pair
                .iter()
                .map(|&i| Series {
                    name: sims[i].name.into(),
                    points: sims[i]
                        .trace
                        .iter()
                        .filter(|p| p[0] <= 5.0)
                        .map(|p| (p[0], p[k]))
                        .collect(),
                    scatter: false,
                })
                .collect();
            r.figs.push(Fig {
                file: format!("{fig}-{}.svg", ch.replace([' ', '/'], "_")),
                caption: format!("{ch}, first 5 s of the 20 s run."),
                svg: line_plot(
                    &format!("{title} {ch}"),
                    &axis("t (s)", false),
                    &axis(&format!("{ch} ({unit})"), false),
                    &s,
                    &[],
                ),
            });
        }
    }
}

/// Fig. 15: power spectral densities of the passive runs (Welch).
fn fig15(r: &mut Report, sims: &[TableRun; 3]) {
    for (k, ch, unit) in TRACED {
        let s: Vec<Series> = sims[..2]
            .iter()
            .map(|run| {
                let x: Vec<f64> = run.trace.iter().map(|p| p[k]).collect();
                let (fr, p) = hvrs_integrator::spectrum::welch(&x, 1000.0, 4096);
                Series {
                    name: run.name.into(),
                    points: fr[1..]
                        .iter()
                        .copied()
                        .zip(p[1..].iter().copied())
                        .filter(|(f, _)| *f <= 50.0)
                        .collect(),
                    scatter: false,
                }
            })
            .collect();
        r.figs.push(Fig {
            file: format!("fig15-{}.svg", ch.replace([' ', '/'], "_")),
            caption: format!("Power spectral density of {ch} (Welch, 4096-sample Hann segments)."),
            svg: line_plot(
                &format!("Fig. 15: PSD of {ch}"),
                &axis("frequency (Hz)", true),
                &axis(&format!("PSD ({unit}²/Hz)"), true),
                &s,
                &[],
            ),
        });
    }
}

/// The report as Markdown (figures as file links) and as HTML (figures inline).
fn render(r: &Report) -> (String, String) {
    let mut md = format!(
        "# hvrs: the paper reproduced by simulation\n\nConditions: {}.\n\n{}",
        r.tables
            .get("conditions")
            .and_then(|c| c.as_str())
            .unwrap_or(""),
        r.markdown
    );
    let mut opts = pulldown_cmark::Options::empty();
    opts.insert(pulldown_cmark::Options::ENABLE_TABLES);
    let mut body = String::new();
    pulldown_cmark::html::push_html(&mut body, pulldown_cmark::Parser::new_ext(&md, opts));
    let mut html = String::from("<!doctype html><html><head><meta charset=\"utf-8\"><title>hvrs: the paper reproduced</title><style>body{font-family:sans-serif;max-width:900px;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px}figure{margin:1.5em 0}</style></head><body>\n");
    html.push_str(&body);
    md.push_str("## Figures\n\n");
    html.push_str("<h2>Figures</h2>\n");
    for fig in &r.figs {
        let _ = writeln!(md, "![{}]({})\n\n*{}*\n", fig.file, fig.file, fig.caption);
        let _ = writeln!(
            html,
            "<figure>{}<figcaption>{}</figcaption></figure>",
            fig.svg,
            html_escape(&fig.caption)
        );
    }
    html.push_str("</body></html>\n");
    (md, html)
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Checks the output folder: absent, empty, or an earlier report holding only the files its
/// manifest lists (true: it is to be replaced).
fn check_folder(out: &Path) -> Result<bool, CliError> {
    if !out.exists() {
        crate::atomic::existing_folder(out)?;
        return Ok(false);
    }
    let foreign = |why: String| {
        CliError::input(format!(
            "--out {} exists and is not an earlier hvrs report ({why}); choose another folder",
            out.display()
        ))
    };
    if !out.is_dir() {
        return Err(foreign("it is a file".into()));
    }
    let entries: Vec<String> = std::fs::read_dir(out)
        .map_err(|e| CliError::input(format!("cannot read {}: {e}", out.display())))?
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    if entries.is_empty() {
        return Ok(true);
    }
    let listed: Vec<String> = std::fs::read(out.join(MANIFEST))
        .ok()
        .and_then(|b| serde_json::from_slice(&b).ok())
        .ok_or_else(|| foreign(format!("it has no {MANIFEST}")))?;
    let extra: Vec<&String> = entries
        .iter()
        .filter(|e| *e != MANIFEST && !listed.contains(e))
        .collect();
    if !extra.is_empty() {
        let names: Vec<&str> = extra.iter().take(5).map(|s| s.as_str()).collect();
        return Err(foreign(format!(
            "it holds files hvrs did not write: {}",
            names.join(", ")
        )));
    }
    Ok(true)
}

/// Writes every file of the report into a staging folder, then moves it into place.
fn write_folder(out: &Path, replace: bool, r: &Report) -> Result<(), CliError> {
    let (md, html) = render(r);
    let dir = AtomicDir::create(out)?;
    let stage = dir.staging().to_path_buf();
    let mut written: Vec<String> = Vec::new();
    let put = |written: &mut Vec<String>, name: &str, bytes: &[u8]| -> Result<(), CliError> {
        let p = stage.join(name);
        std::fs::write(&p, bytes)
            .map_err(|e| CliError::input(format!("cannot write {}: {e}", p.display())))?;
        written.push(name.to_string());
        Ok(())
    };
    for fig in &r.figs {
        put(&mut written, &fig.file, fig.svg.as_bytes())?;
        let png = crate::svg::to_png(&fig.svg).map_err(CliError::input)?;
        put(&mut written, &fig.file.replace(".svg", ".png"), &png)?;
    }
    put(&mut written, "report.md", md.as_bytes())?;
    put(&mut written, "report.html", html.as_bytes())?;
    let tables = serde_json::Value::Object(r.tables.clone());
    put(
        &mut written,
        "tables.json",
        serde_json::to_string_pretty(&tables)
            .unwrap_or_default()
            .as_bytes(),
    )?;
    let manifest = serde_json::to_string_pretty(&written).unwrap_or_default();
    let p = stage.join(MANIFEST);
    std::fs::write(&p, manifest)
        .map_err(|e| CliError::input(format!("cannot write {}: {e}", p.display())))?;
    dir.commit(replace)
}

/// Runs the command.
pub fn run(args: &ReproduceArgs) -> Result<(), CliError> {
    let replace = check_folder(&args.out)?;
    let mut r = Report::default();
    let f = log_grid(0.1, 50.0, 1200);
    fig4(&mut r, &f)?;
    fig6_7(&mut r, &f)?;
    fig9(&mut r)?;
    fig12_13(&mut r)?;
    let sims = table_runs()?;
    tables_6_7(&mut r, &sims);
    comfort_table(&mut r, &sims);
    fig14_16(&mut r, &sims);
    fig15(&mut r, &sims);
    write_folder(&args.out, replace, &r)?;
    let mut o = std::io::stdout().lock();
    use std::io::Write;
    let _ = writeln!(
        o,
        "{} figures (SVG and PNG), report.html, report.md and tables.json written to {}",
        r.figs.len(),
        args.out.display()
    );
    let (a, b) = (values(&sims[0].metrics), values(&sims[1].metrics));
    let _ = writeln!(o, "Table 6 simulated: σ z̈_s {:.4} → {:.4} m/s², σ F_d/G_j {:.4} → {:.4} (paper 2.7963 → 1.8912, 0.3791 → 0.1936)", a[0], b[0], a[1], b[1]);
    Ok(())
}
