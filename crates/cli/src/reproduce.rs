//! `hvrs reproduce`: the paper's results regenerated from simulation into one folder, with a
//! self-contained report.html (figures inline), a Markdown copy and tables.json. The folder is
//! built under a temporary name and moved into place whole.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hvrs_integrator::freq::{crossings, log_grid, peaks, response, stroke_limited, Response};
use hvrs_integrator::lyapunov::stationary_rms;
use hvrs_integrator::{Engine, Metrics, Sample};
use hvrs_model::config::{Config, Kind};
use hvrs_model::{presets, RawConfig};
use serde_json::json;

use crate::svg::{line_plot, Axis, Series};
use crate::CliError;

/// Arguments of `hvrs reproduce`.
#[derive(Debug, clap::Args)]
pub struct ReproduceArgs {
    /// Output folder (created; replaced only if it holds an earlier report).
    #[arg(long, default_value = "reproduce")]
    pub out: PathBuf,
}

fn cfg(preset: &str, sets: &[(&str, &str)]) -> Result<Config, CliError> {
    let mut raw: RawConfig = presets::preset(preset)?;
    for (k, v) in sets {
        raw.set_str(k, v)?;
    }
    Ok(Config::from_raw(&raw)?)
}

struct Fig {
    file: String,
    caption: String,
    svg: String,
}

fn series(name: &str, f: &[f64], v: &[f64]) -> Series {
    Series {
        name: name.into(),
        points: f.iter().copied().zip(v.iter().copied()).collect(),
        scatter: false,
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
            &Axis {
                label: "frequency (Hz)".into(),
                log: true,
            },
            &Axis {
                label: format!("|H| ({unit})"),
                log: true,
            },
            &s,
            marks,
        ),
    }
}

/// A run's metrics and its trace of body acceleration, load and deflection.
fn run_traced(c: &Config) -> Result<(Metrics, Vec<[f64; 4]>), CliError> {
    let mut engine = Engine::new(c)?;
    let mut road = hvrs_model::road::source(&c.road, c.sim.dt, c.sim.steps)?;
    let g_j = c.vehicle.static_wheel_load();
    let mut trace = Vec::new();
    let mut rec = |s: &Sample| -> Result<(), String> {
        trace.push([s.t, s.body_acc, s.tyre_load / g_j, s.x[0] - s.x[2]]);
        Ok(())
    };
    let r = engine.run(road.as_mut(), Some(&mut rec), 1)?;
    Ok((r.metrics, trace))
}

fn psd(trace: &[[f64; 4]], k: usize, fs: f64) -> (Vec<f64>, Vec<f64>) {
    let x: Vec<f64> = trace.iter().map(|r| r[k]).collect();
    let (f, p) = hvrs_integrator::spectrum::welch(&x, fs, 4096);
    (f[1..].to_vec(), p[1..].to_vec())
}

fn marks(freqs: &[f64], names: &[&str]) -> Vec<(f64, String)> {
    freqs
        .iter()
        .zip(names)
        .map(|(f, n)| (*f, format!("{n} {f:.2} Hz")))
        .collect()
}

/// Runs the command.
pub fn run(args: &ReproduceArgs) -> Result<(), CliError> {
    let out = &args.out;
    if out.exists()
        && !(out.is_dir()
            && (out.join("report.html").exists()
                || std::fs::read_dir(out)
                    .map(|mut d| d.next().is_none())
                    .unwrap_or(false)))
    {
        return Err(CliError::input(format!(
            "--out {} exists and is not an earlier hvrs report; choose another folder",
            out.display()
        )));
    }
    let parent = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !parent.is_dir() {
        return Err(CliError::input(format!(
            "output folder {} does not exist",
            parent.display()
        )));
    }
    let mut figs: Vec<Fig> = Vec::new();
    let f = log_grid(0.1, 50.0, 1200);

    // Fig. 4: m_r = 0 vs β = 1.35 (Tables 2), traditional layout.
    let t0 = response(
        &cfg("paper-ratios", &[("kind", "traditional"), ("m_r", "0")])?,
        &f,
    );
    let t1 = response(&cfg("paper-ratios", &[("kind", "traditional")])?, &f);
    let f1 = peaks(&f, t0.channel("body_acc").unwrap_or(&[]))
        .first()
        .map_or(1.0, |p| p.0);
    for (ch, unit, name) in [
        ("body_acc", "1/s", "a"),
        ("rel_dynamic_load", "s/m", "b"),
        ("suspension_deflection", "s", "c"),
    ] {
        let x: Vec<f64> = crossings(
            &f,
            t0.channel(ch).unwrap_or(&[]),
            t1.channel(ch).unwrap_or(&[]),
        )
        .into_iter()
        .filter(|c| *c > f1)
        .collect();
        figs.push(freq_fig(
            &format!("fig4{name}-{ch}.svg"),
            &format!("Fig. 4{name}: {ch} / road velocity, traditional layout"),
            ch,
            unit,
            &[("m_r = 0", &t0), ("β = m_r/m_u = 1.35", &t1)],
            &marks(&x[..x.len().min(1)], &["f_sy"]),
            "The equivalent inertial mass raises the high-frequency response: above f_sy the β = 1.35 curve lies over the m_r = 0 one.",
        ));
    }
    // Fig. 6 and 7: traditional vs stroke-limited HVRS (P(H) weighted).
    let trad = response(&cfg("paper-ratios", &[("kind", "traditional")])?, &f);
    let hv = stroke_limited(&cfg("paper-ratios", &[])?, &f, 0.1).0;
    for (ch, unit, name) in [
        ("body_acc", "1/s", "a"),
        ("rel_dynamic_load", "s/m", "b"),
        ("suspension_deflection", "s", "c"),
    ] {
        let x = crossings(
            &f,
            hv.channel(ch).unwrap_or(&[]),
            trad.channel(ch).unwrap_or(&[]),
        );
        figs.push(freq_fig(
            &format!("fig6{name}-{ch}.svg"),
            &format!("Fig. 6{name}: {ch} / road velocity"),
            ch,
            unit,
            &[("without HVRS", &trad), ("with HVRS (P(H) weighted)", &hv)],
            &marks(&x[..x.len().min(3)], &["f_msy", "f_muy", "f_mhy"]),
            "Crossings of the HVRS and traditional curves, from low to high frequency, are marked as the paper names them.",
        ));
    }
    figs.push(freq_fig(
        "fig7-inertial-force.svg",
        "Fig. 7: inertial force / road velocity",
        "inertial_force",
        "N·s/m",
        &[("without HVRS", &trad), ("with HVRS (P(H) weighted)", &hv)],
        &[],
        "The HVRS cuts the inertial force above its own frequency.",
    ));
    // Fig. 9: R_d and c_s against the PWM duty (Eqs. 25–26).
    let a = cfg("paper-bench", &[])?.absorber;
    let duty: Vec<f64> = (1..=100).map(|k| k as f64 / 100.0).collect();
    figs.push(Fig {
        file: "fig9a-resistance.svg".into(),
        caption: "Eq. 25: R_d = R_r / d_u.".into(),
        svg: line_plot(
            "Fig. 9a: dissipation resistance",
            &Axis {
                label: "PWM duty d_u (–)".into(),
                log: false,
            },
            &Axis {
                label: "R_d (Ω)".into(),
                log: true,
            },
            &[series(
                "R_d",
                &duty,
                &duty.iter().map(|d| a.r_r / d).collect::<Vec<_>>(),
            )],
            &[],
        ),
    });
    figs.push(Fig {
        file: "fig9b-damping.svg".into(),
        caption: "Eq. 26 through Eq. 25: c_s is nearly linear in the duty.".into(),
        svg: line_plot(
            "Fig. 9b: damping coefficient",
            &Axis {
                label: "PWM duty d_u (–)".into(),
                log: false,
            },
            &Axis {
                label: "c_s (N·s/m)".into(),
                log: false,
            },
            &[series(
                "c_s",
                &duty,
                &duty.iter().map(|d| a.c_s_at_duty(*d)).collect::<Vec<_>>(),
            )],
            &[],
        ),
    });
    // Figs. 12–13: the rig.
    let bench = cfg("paper-bench", &[])?;
    let (l0, l1) = crate::dyno::loops(&bench, 0.05, 1.0, 0.0005, false);
    let (d12, v12) = crate::dyno::figures(
        "Fig. 12, 1 Hz × 50 mm, R_d = 60 Ω, 0.5 mm backlash",
        &l0,
        &l1,
    );
    figs.push(Fig {
        file: "fig12a-force-displacement.svg".into(),
        caption: format!(
            "Peak inertial force without / with HVRS: {:.0} / {:.0} N.",
            l0.peak_inertial(),
            l1.peak_inertial()
        ),
        svg: d12,
    });
    figs.push(Fig {
        file: "fig12b-force-velocity.svg".into(),
        caption: "The dead band makes the force oscillate without HVRS; the HVRS smooths it."
            .into(),
        svg: v12,
    });
    let (m0, m1) = crate::dyno::loops(&bench, 0.01, 10.0, 0.0005, true);
    let (d13, v13) = crate::dyno::figures("Fig. 13, 10 Hz × 10 mm, load open", &m0, &m1);
    figs.push(Fig {
        file: "fig13a-inertial-displacement.svg".into(),
        caption: format!(
            "Open circuit: the force is inertial only; peak without / with HVRS {:.0} / {:.0} N.",
            m0.peak_inertial(),
            m1.peak_inertial()
        ),
        svg: d13,
    });
    figs.push(Fig {
        file: "fig13b-inertial-velocity.svg".into(),
        caption: "Inertial force against velocity at 10 Hz.".into(),
        svg: v13,
    });

    // Tables 6 and 7 by time-domain simulation, class C at 60 km/h for 20 s.
    let cases = [
        ("without HVRS", cfg("paper-bench-traditional", &[])?),
        ("with HVRS", cfg("paper-bench", &[])?),
        ("skyhook", cfg("paper-bench-skyhook", &[])?),
    ];
    let mut sims = Vec::new();
    for (name, c) in &cases {
        let (m, trace) = run_traced(c)?;
        let st = if c.kind == Kind::Hvrs {
            let mut free = c.clone();
            free.hvrs.l_h = f64::INFINITY;
            stationary_rms(&free).ok()
        } else {
            stationary_rms(c).ok()
        };
        sims.push((*name, m, trace, st));
    }
    let paper6 = [[2.7963, 0.3791, 0.0161], [1.8912, 0.1936, 0.0156]];
    let paper7 = [[1.8912, 0.1936, 0.0156], [1.7781, 0.1796, 0.0160]];
    let val = |m: &Metrics| {
        [
            m.rms_body_acc,
            m.rms_rel_dynamic_load,
            m.rms_suspension_deflection,
        ]
    };
    let chg =
        |a: [f64; 3], b: [f64; 3]| -> [f64; 3] { std::array::from_fn(|k| (b[k] - a[k]) / a[k]) };
    let t6 = [val(&sims[0].1), val(&sims[1].1)];
    let t7 = [val(&sims[1].1), val(&sims[2].1)];
    let tables = json!({
        "conditions": "ISO class C filtered noise (unit intensity), 60 km/h, 20 s, dt = 1 ms, seed 1; HVRS with L_h = 10 mm rigid stop",
        "table6": { "simulated": { "without_hvrs": t6[0], "with_hvrs": t6[1], "changed": chg(t6[0], t6[1]) },
                     "paper": { "without_hvrs": paper6[0], "with_hvrs": paper6[1], "changed": chg(paper6[0], paper6[1]) },
                     "stationary_free": { "without_hvrs": sims[0].3.map(|s| [s.rms_body_acc, s.rms_rel_dynamic_load, s.rms_suspension_deflection]),
                                          "with_hvrs": sims[1].3.map(|s| [s.rms_body_acc, s.rms_rel_dynamic_load, s.rms_suspension_deflection]) } },
        "table7": { "simulated": { "passive": t7[0], "skyhook": t7[1], "changed": chg(t7[0], t7[1]) },
                     "paper": { "passive": paper7[0], "skyhook": paper7[1], "changed": chg(paper7[0], paper7[1]) } },
        "impacts_with_hvrs": sims[1].1.impacts, "stop_time_fraction_with_hvrs": sims[1].1.stop_time_fraction,
    });
    // Fig. 14/16 time traces (first 5 s) and Fig. 15 spectra.
    for (k, ch, unit) in [
        (1usize, "body acceleration", "m/s²"),
        (2, "F_d/G_j", "–"),
        (3, "s_d", "m"),
    ] {
        for (fig, pair) in [("fig14", [0usize, 1]), ("fig16", [1, 2])] {
            let s: Vec<Series> = pair
                .iter()
                .map(|&i| Series {
                    name: sims[i].0.into(),
                    points: sims[i]
                        .2
                        .iter()
                        .filter(|r| r[0] <= 5.0)
                        .map(|r| (r[0], r[k]))
                        .collect(),
                    scatter: false,
                })
                .collect();
            figs.push(Fig {
                file: format!("{fig}-{}.svg", ch.replace([' ', '/'], "_")),
                caption: format!("{ch}, first 5 s of the 20 s run."),
                svg: line_plot(
                    &format!(
                        "{} {ch}",
                        if fig == "fig14" {
                            "Fig. 14:"
                        } else {
                            "Fig. 16:"
                        }
                    ),
                    &Axis {
                        label: "t (s)".into(),
                        log: false,
                    },
                    &Axis {
                        label: format!("{ch} ({unit})"),
                        log: false,
                    },
                    &s,
                    &[],
                ),
            });
        }
        let s: Vec<Series> = [0usize, 1]
            .iter()
            .map(|&i| {
                let (fr, p) = psd(&sims[i].2, k, 1000.0);
                Series {
                    name: sims[i].0.into(),
                    points: fr.into_iter().zip(p).filter(|(f, _)| *f <= 50.0).collect(),
                    scatter: false,
                }
            })
            .collect();
        figs.push(Fig {
            file: format!("fig15-{}.svg", ch.replace([' ', '/'], "_")),
            caption: format!("Power spectral density of {ch} (Welch, 4096-sample Hann segments)."),
            svg: line_plot(
                &format!("Fig. 15: PSD of {ch}"),
                &Axis {
                    label: "frequency (Hz)".into(),
                    log: true,
                },
                &Axis {
                    label: format!("PSD ({unit}²/Hz)"),
                    log: true,
                },
                &s,
                &[],
            ),
        });
    }

    // The report.
    let row =
        |name: &str, v: [f64; 3]| format!("| {name} | {:.4} | {:.4} | {:.4} |", v[0], v[1], v[2]);
    let pct = |name: &str, v: [f64; 3]| {
        format!(
            "| {name} | {:+.1} % | {:+.1} % | {:+.1} % |",
            100.0 * v[0],
            100.0 * v[1],
            100.0 * v[2]
        )
    };
    let mut md = String::new();
    let _ = writeln!(md, "# hvrs: the paper reproduced by simulation\n");
    let _ = writeln!(
        md,
        "Conditions: {}.\n",
        tables["conditions"].as_str().unwrap_or("")
    );
    let _ = writeln!(
        md,
        "## Table 6 (passive)\n\n| | σ z̈_s (m/s²) | σ F_d/G_j | σ s_d (m) |\n|---|---|---|---|"
    );
    for l in [
        row("simulated, without HVRS", t6[0]),
        row("simulated, with HVRS", t6[1]),
        pct("simulated, changed", chg(t6[0], t6[1])),
        row("paper, without HVRS", paper6[0]),
        row("paper, with HVRS", paper6[1]),
        pct("paper, changed", chg(paper6[0], paper6[1])),
    ] {
        let _ = writeln!(md, "{l}");
    }
    if let (Some(a), Some(b)) = (sims[0].3, sims[1].3) {
        let _ = writeln!(
            md,
            "{}",
            row(
                "stationary (exact RMS), without HVRS",
                [
                    a.rms_body_acc,
                    a.rms_rel_dynamic_load,
                    a.rms_suspension_deflection
                ]
            )
        );
        let _ = writeln!(
            md,
            "{}",
            row(
                "stationary (exact RMS), free HVRS",
                [
                    b.rms_body_acc,
                    b.rms_rel_dynamic_load,
                    b.rms_suspension_deflection
                ]
            )
        );
    }
    let _ = writeln!(
        md,
        "\n## Table 7 (HVRS)\n\n| | σ z̈_s (m/s²) | σ F_d/G_j | σ s_d (m) |\n|---|---|---|---|"
    );
    for l in [
        row("simulated, passive", t7[0]),
        row("simulated, skyhook", t7[1]),
        pct("simulated, changed", chg(t7[0], t7[1])),
        row("paper, passive", paper7[0]),
        row("paper, skyhook", paper7[1]),
        pct("paper, changed", chg(paper7[0], paper7[1])),
    ] {
        let _ = writeln!(md, "{l}");
    }
    let _ = writeln!(
        md,
        "\n## Where simulation and bench differ\n\n\
- The paper's Tables 6 and 7 are bench measurements. The exact stationary RMS of the linear models reproduces their accelerations (within 0.5 %), which is what the unit-intensity road convention predicts; a single 20 s run differs from it by its statistical error (several per cent).\n\
- σ F_d/G_j comes out higher in simulation than on the bench: the tyre damping c_u passes the white part of the road velocity straight into F_d, so its value depends on how the noise is held over a step (here: one step); the bench's tyre and sensors filter it.\n\
- With the 10 mm stroke limit as a rigid plastic stop the HVRS spends {:.1} % of the time locked and sees {} impacts in 20 s; the stop lowers σ z̈_s below the free HVRS value. The bench's rubber buffer is softer (try `end_stop = \"compliant\"`).\n\
- The paper gives no skyhook gain or PWM limits: here c_sky = 2500 N·s/m, 1000 PWM levels, duty 0..1, 1 ms control period. With these the skyhook does not reproduce the paper's improvement over the passive HVRS; the direction depends on the gain and the duty range.\n\
- The dead band in Figs. 12–13 (0.5 mm) is an assumption: the paper shows the oscillation but not its size.\n",
        100.0 * sims[1].1.stop_time_fraction,
        sims[1].1.impacts
    );
    let mut html = String::from("<!doctype html><html><head><meta charset=\"utf-8\"><title>hvrs: the paper reproduced</title><style>body{font-family:sans-serif;max-width:900px;margin:2em auto}table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px}figure{margin:1.5em 0}</style></head><body>\n");
    let mut in_table = false;
    for l in md.lines() {
        if let Some(h) = l.strip_prefix("## ") {
            let _ = writeln!(html, "<h2>{h}</h2>");
        } else if let Some(h) = l.strip_prefix("# ") {
            let _ = writeln!(html, "<h1>{h}</h1>");
        } else if l.starts_with('|') {
            if l.starts_with("|---") {
                continue;
            }
            if !in_table {
                html.push_str("<table>");
                in_table = true;
            }
            let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            let _ = writeln!(
                html,
                "<tr>{}</tr>",
                cells
                    .iter()
                    .map(|c| format!("<td>{c}</td>"))
                    .collect::<String>()
            );
            continue;
        } else if let Some(item) = l.strip_prefix("- ") {
            let _ = writeln!(html, "<p>• {item}</p>");
        } else if !l.is_empty() {
            let _ = writeln!(html, "<p>{l}</p>");
        }
        if in_table && !l.starts_with('|') {
            html.push_str("</table>");
            in_table = false;
        }
    }
    if in_table {
        html.push_str("</table>");
    }
    let _ = writeln!(md, "\n## Figures\n");
    html.push_str("<h2>Figures</h2>\n");
    for fig in &figs {
        let _ = writeln!(md, "![{}]({})\n\n*{}*\n", fig.file, fig.file, fig.caption);
        let _ = writeln!(
            html,
            "<figure>{}<figcaption>{}</figcaption></figure>",
            fig.svg, fig.caption
        );
    }
    html.push_str("</body></html>\n");

    // Write into a staging folder, then move it into place.
    let stage = parent.join(format!(
        ".{}.tmp-{}",
        out.file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default(),
        std::process::id()
    ));
    let werr =
        |p: &Path, e: std::io::Error| CliError::input(format!("cannot write {}: {e}", p.display()));
    std::fs::create_dir_all(&stage).map_err(|e| werr(&stage, e))?;
    let result = (|| -> Result<(), CliError> {
        for fig in &figs {
            std::fs::write(stage.join(&fig.file), &fig.svg)
                .map_err(|e| werr(&stage.join(&fig.file), e))?;
            let png = crate::svg::to_png(&fig.svg).map_err(CliError::input)?;
            let png_path = stage.join(fig.file.replace(".svg", ".png"));
            std::fs::write(&png_path, png).map_err(|e| werr(&png_path, e))?;
        }
        std::fs::write(stage.join("report.md"), &md).map_err(|e| werr(&stage, e))?;
        std::fs::write(stage.join("report.html"), &html).map_err(|e| werr(&stage, e))?;
        std::fs::write(
            stage.join("tables.json"),
            serde_json::to_string_pretty(&tables).unwrap_or_default(),
        )
        .map_err(|e| werr(&stage, e))?;
        if out.exists() {
            std::fs::remove_dir_all(out).map_err(|e| werr(out, e))?;
        }
        std::fs::rename(&stage, out).map_err(|e| werr(out, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&stage);
    }
    result?;
    println!(
        "{} figures (SVG and PNG), report.html, report.md and tables.json written to {}",
        figs.len(),
        out.display()
    );
    println!("Table 6 simulated: σ z̈_s {:.4} → {:.4} m/s², σ F_d/G_j {:.4} → {:.4} (paper 2.7963 → 1.8912, 0.3791 → 0.1936)", t6[0][0], t6[1][0], t6[0][1], t6[1][1]);
    Ok(())
}
