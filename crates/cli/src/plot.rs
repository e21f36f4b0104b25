//! `hvrs plot`: SVG figures from hvrs outputs: frequency responses (`hvrs freq --out`), a
//! heatmap of a sweep metric over two swept parameters, the Pareto scatter, run time traces.

use std::path::{Path, PathBuf};

use crate::atomic::AtomicFile;
use crate::svg::{heatmap, line_plot, Axis, Series};
use crate::CliError;

/// What to plot.
#[derive(Debug, clap::Subcommand)]
pub enum PlotKind {
    /// Overlaid responses for one channel: a `hvrs freq --out` file (traditional, free and
    /// stroke-limited HVRS), or a `hvrs freq --sweep` file with the configurations in --index.
    Freq {
        /// The CSV written by `hvrs freq`.
        file: PathBuf,
        /// Configurations to overlay from a sweep's frequency-response file, e.g. 0,12,40.
        #[arg(long)]
        index: Option<String>,
        /// Channel (body_acc, rel_dynamic_load, suspension_deflection, damper_velocity,
        /// inertial_force, hvrs_velocity, hvrs_deflection).
        #[arg(long, default_value = "body_acc")]
        channel: String,
        /// Output SVG.
        #[arg(long)]
        out: PathBuf,
    },
    /// Heatmap of a sweep metric over two swept parameters (other axes fixed with --where).
    Heatmap {
        /// Sweep table (CSV or Parquet).
        file: PathBuf,
        /// Parameter on the x axis.
        #[arg(long)]
        x: String,
        /// Parameter on the y axis.
        #[arg(long)]
        y: String,
        /// Metric column.
        #[arg(long, default_value = "rms_body_acc")]
        metric: String,
        /// Keep rows where COLUMN=VALUE (repeatable), e.g. --where l_h=inf.
        #[arg(long = "where", value_name = "COLUMN=VALUE")]
        filters: Vec<String>,
        /// Output SVG.
        #[arg(long)]
        out: PathBuf,
    },
    /// Scatter of two metrics of every ok row, Pareto-front rows highlighted.
    Pareto {
        /// Sweep table (CSV or Parquet).
        file: PathBuf,
        /// Metric on x.
        #[arg(long, default_value = "rms_body_acc")]
        x: String,
        /// Metric on y.
        #[arg(long, default_value = "rms_rel_dynamic_load")]
        y: String,
        /// Output SVG.
        #[arg(long)]
        out: PathBuf,
    },
    /// Time traces of columns of a `hvrs simulate --out run.csv` file.
    Series {
        /// Run CSV.
        file: PathBuf,
        /// Columns, comma-separated.
        #[arg(long, default_value = "a_s")]
        columns: String,
        /// Output SVG.
        #[arg(long)]
        out: PathBuf,
    },
}

/// A CSV table as read: header and text cells (comment lines skipped).
pub struct Table {
    path: String,
    /// Column names.
    pub header: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<String>>,
}

use hvrs_sweep::table::{split_csv as split, Format, TableLines};

impl Table {
    /// Reads a CSV file, or a Parquet sweep table.
    pub fn read(path: &Path) -> Result<Table, CliError> {
        let p = path.display().to_string();
        if path.is_dir() {
            return Err(CliError::input(format!(
                "{p} is a directory, expected a CSV file"
            )));
        }
        if Format::sniff(path)? == Format::Parquet {
            let mut lines = TableLines::open(path)?.skip(1);
            let header = split(&lines.next().transpose()?.unwrap_or_default());
            let rows = lines
                .map(|l| l.map(|l| split(&l)))
                .collect::<Result<_, _>>()?;
            return Ok(Table {
                path: p,
                header,
                rows,
            });
        }
        let bytes =
            std::fs::read(path).map_err(|e| CliError::input(format!("cannot read {p}: {e}")))?;
        let text = String::from_utf8(bytes)
            .map_err(|_| CliError::input(format!("{p} is not a text file")))?;
        let mut lines = text
            .lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty());
        let header = split(
            lines
                .next()
                .ok_or_else(|| CliError::input(format!("{p} is empty")))?,
        );
        let rows = lines.map(split).collect();
        Ok(Table {
            path: p,
            header,
            rows,
        })
    }

    /// Index of a column, or a message listing the columns there are.
    pub fn col(&self, name: &str) -> Result<usize, CliError> {
        self.header.iter().position(|h| h == name).ok_or_else(|| {
            CliError::input(format!(
                "column '{name}' is not in {} (columns: {})",
                self.path,
                self.header.join(", ")
            ))
        })
    }

    /// A column as numbers (NaN where empty or not numeric).
    pub fn numbers(&self, name: &str) -> Result<Vec<f64>, CliError> {
        let i = self.col(name)?;
        Ok(self
            .rows
            .iter()
            .map(|r| {
                r.get(i)
                    .and_then(|v| hvrs_model::raw::parse_real(v))
                    .unwrap_or(f64::NAN)
            })
            .collect())
    }

    fn require_sweep(&self) -> Result<(), CliError> {
        if self.header.first().map(String::as_str) != Some("index")
            || !self.header.iter().any(|h| h == "status")
        {
            return Err(CliError::input(format!(
                "{} is not an hvrs sweep output (no index/status columns)",
                self.path
            )));
        }
        Ok(())
    }
}

/// Writes a figure as `NAME.svg` and `NAME.png` (both atomically; nothing if either fails).
pub fn save_figure(out: &Path, svg: &str) -> Result<PathBuf, CliError> {
    if out.extension().and_then(|e| e.to_str()) != Some("svg") {
        return Err(CliError::input(format!(
            "--out {}: give a .svg name (a .png twin is written beside it)",
            out.display()
        )));
    }
    let png_path = out.with_extension("png");
    let png = crate::svg::to_png(svg).map_err(CliError::input)?;
    let mut f = AtomicFile::create(out).map_err(CliError::input)?;
    let mut g = AtomicFile::create(&png_path).map_err(CliError::input)?;
    std::io::Write::write_all(f.writer(), svg.as_bytes())
        .map_err(|e| CliError::input(format!("cannot write {}: {e}", out.display())))?;
    std::io::Write::write_all(g.writer(), &png)
        .map_err(|e| CliError::input(format!("cannot write {}: {e}", png_path.display())))?;
    f.commit().map_err(CliError::input)?;
    g.commit().map_err(CliError::input)?;
    Ok(png_path)
}

fn save(out: &Path, svg: &str) -> Result<(), CliError> {
    let png = save_figure(out, svg)?;
    println!("figure written to {} and {}", out.display(), png.display());
    Ok(())
}

fn unit_of(channel: &str) -> &'static str {
    hvrs_integrator::freq::CHANNELS
        .iter()
        .find(|c| c.0 == channel)
        .map_or("", |c| c.1)
}

/// Label with unit for a metric or parameter column.
pub fn label(name: &str) -> String {
    let unit = match name {
        "rms_body_acc" | "a_s" => "m/s²",
        "rms_suspension_deflection"
        | "rms_hvrs_deflection"
        | "s_d"
        | "s_h"
        | "z_s"
        | "z_u"
        | "z_h"
        | "z_r"
        | "l_h" => "m",
        "rms_inertial_force" | "peak_inertial_force" | "f_r" | "f_d" => "N",
        "mean_power"
        | "mean_recoverable_power"
        | "mean_winding_loss"
        | "p_elec"
        | "p_recoverable" => "W",
        "k_h" | "k_s" | "k_u" | "k_stop" => "N/m",
        "c_h" | "c_s" | "c_u" | "c_sky" | "c_stop" => "N·s/m",
        "m_r" | "m_h" | "m_s" | "m_u" => "kg",
        "v_s" | "v_u" | "v_h" | "v_d" | "v_r" | "rms_damper_velocity" => "m/s",
        "t" => "s",
        "rms_rel_dynamic_load" | "f_d_rel" | "stop_time_fraction" | "duty" => "–",
        n if n.starts_with("chg_") || n.starts_with("stat_chg_") => "relative change",
        n if n.starts_with("stat_") => return label(&n[5..]).replace(')', ", stationary)"),
        _ => "",
    };
    if unit.is_empty() {
        name.to_string()
    } else {
        format!("{name} ({unit})")
    }
}

/// Runs `hvrs plot`.
pub fn run(kind: &PlotKind) -> Result<(), CliError> {
    match kind {
        PlotKind::Freq {
            file,
            index,
            channel,
            out,
        } => {
            let t = Table::read(file)?;
            let f = t.numbers("freq_hz")?;
            let mut series = vec![];
            if t.header.first().map(String::as_str) == Some("index") {
                let idx = t.numbers("index")?;
                let v = t.numbers(channel)?;
                let list = index.as_ref().ok_or_else(|| {
                    CliError::input(format!(
                        "{} holds a sweep's responses: choose configurations with --index",
                        file.display()
                    ))
                })?;
                for x in list.split(',') {
                    let w: u64 = x.trim().parse().map_err(|_| {
                        CliError::input(format!(
                            "--index '{x}': expected whole numbers, e.g. 0,12,40"
                        ))
                    })?;
                    let points: Vec<(f64, f64)> = (0..t.rows.len())
                        .filter(|&k| idx[k] as u64 == w)
                        .map(|k| (f[k], v[k]))
                        .collect();
                    if points.is_empty() {
                        return Err(CliError::input(format!(
                            "--index {w}: no such configuration in {}",
                            file.display()
                        )));
                    }
                    series.push(Series {
                        name: format!("configuration #{w}"),
                        points,
                        scatter: false,
                    });
                }
            } else {
                for (pre, name) in [
                    ("trad", "traditional"),
                    ("hvrs", "HVRS free"),
                    ("limited", "HVRS stroke-limited"),
                ] {
                    let v = t.numbers(&format!("{pre}_{channel}"))?;
                    series.push(Series {
                        name: name.into(),
                        points: f.iter().copied().zip(v).collect(),
                        scatter: false,
                    });
                }
            }
            let svg = line_plot(
                &format!("|{channel} / road velocity|"),
                &Axis {
                    label: "frequency (Hz)".into(),
                    log: true,
                },
                &Axis {
                    label: format!("|H| ({})", unit_of(channel)),
                    log: true,
                },
                &series,
                &[],
            );
            save(out, &svg)
        }
        PlotKind::Heatmap {
            file,
            x,
            y,
            metric,
            filters,
            out,
        } => {
            let t = Table::read(file)?;
            t.require_sweep()?;
            let (ix, iy, im) = (t.col(x)?, t.col(y)?, t.col(metric)?);
            let mut keep: Vec<(usize, String)> = vec![];
            for f in filters {
                let (c, v) = f.split_once('=').ok_or_else(|| {
                    CliError::input(format!("--where '{f}': expected COLUMN=VALUE"))
                })?;
                keep.push((t.col(c)?, v.to_string()));
            }
            let num = |s: &str| hvrs_model::raw::parse_real(s).unwrap_or(f64::NAN);
            let rows: Vec<&Vec<String>> = t
                .rows
                .iter()
                .filter(|r| {
                    keep.iter().all(|(c, v)| {
                        r.get(*c)
                            .is_some_and(|x| x == v || (num(x) == num(v) && num(v).is_finite()))
                    })
                })
                .collect();
            let mut xs: Vec<f64> = rows
                .iter()
                .map(|r| num(&r[ix]))
                .filter(|v| v.is_finite())
                .collect();
            let mut ys: Vec<f64> = rows
                .iter()
                .map(|r| num(&r[iy]))
                .filter(|v| v.is_finite())
                .collect();
            xs.sort_by(f64::total_cmp);
            xs.dedup();
            ys.sort_by(f64::total_cmp);
            ys.dedup();
            if xs.is_empty() || ys.is_empty() {
                return Err(CliError::input(format!(
                    "no rows of {} have finite {x} and {y} (check --where)",
                    file.display()
                )));
            }
            let mut z = vec![vec![f64::NAN; xs.len()]; ys.len()];
            let mut dup = 0;
            for r in rows {
                let (vx, vy) = (num(&r[ix]), num(&r[iy]));
                if let (Some(a), Some(b)) = (
                    xs.iter().position(|v| *v == vx),
                    ys.iter().position(|v| *v == vy),
                ) {
                    if z[b][a].is_finite() {
                        dup += 1;
                    }
                    z[b][a] = num(r.get(im).map_or("", String::as_str));
                }
            }
            if dup > 0 {
                return Err(CliError::input(format!(
                    "{dup} cells have more than one row: fix the other swept parameters with --where COLUMN=VALUE"
                )));
            }
            let log = |v: &[f64]| v.len() > 2 && v[0] > 0.0 && v[v.len() - 1] / v[0] > 5.0;
            let svg = heatmap(
                &format!("{metric} over {x} × {y}"),
                &Axis {
                    label: label(x),
                    log: log(&xs),
                },
                &Axis {
                    label: label(y),
                    log: log(&ys),
                },
                &label(metric),
                &xs,
                &ys,
                &z,
            );
            save(out, &svg)
        }
        PlotKind::Pareto { file, x, y, out } => {
            let t = Table::read(file)?;
            t.require_sweep()?;
            let (vx, vy) = (t.numbers(x)?, t.numbers(y)?);
            let st = t.col("status")?;
            let summary = hvrs_sweep::summary::summarise(file)?;
            let front: std::collections::HashSet<u64> = summary.front.iter().copied().collect();
            let idx = t.numbers("index")?;
            let (mut all, mut fr) = (vec![], vec![]);
            for k in 0..t.rows.len() {
                if t.rows[k].get(st).map(String::as_str) != Some("ok") {
                    continue;
                }
                all.push((vx[k], vy[k]));
                if front.contains(&(idx[k] as u64)) {
                    fr.push((vx[k], vy[k]));
                }
            }
            let svg = line_plot(
                &format!("{} configurations, Pareto front highlighted", all.len()),
                &Axis {
                    label: label(x),
                    log: false,
                },
                &Axis {
                    label: label(y),
                    log: false,
                },
                &[
                    Series {
                        name: "all ok".into(),
                        points: all,
                        scatter: true,
                    },
                    Series {
                        name: "Pareto front".into(),
                        points: fr,
                        scatter: true,
                    },
                ],
                &[],
            );
            save(out, &svg)
        }
        PlotKind::Series { file, columns, out } => {
            let t = Table::read(file)?;
            let time = t.numbers("t")?;
            let mut series = vec![];
            for c in columns.split(',').map(str::trim) {
                let v = t.numbers(c)?;
                series.push(Series {
                    name: c.to_string(),
                    points: time.iter().copied().zip(v).collect(),
                    scatter: false,
                });
            }
            let ylabel = if series.len() == 1 {
                label(&series[0].name)
            } else {
                "value (SI)".into()
            };
            let svg = line_plot(
                "time traces",
                &Axis {
                    label: "t (s)".into(),
                    log: false,
                },
                &Axis {
                    label: ylabel,
                    log: false,
                },
                &series,
                &[],
            );
            save(out, &svg)
        }
    }
}
