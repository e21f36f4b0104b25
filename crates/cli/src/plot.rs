//! `hvrs plot`: SVG figures (with PNG twins) from hvrs outputs, one function per kind:
//! frequency responses (`hvrs freq --out`), a heatmap of a sweep metric over two swept
//! parameters, the Pareto scatter, run time traces. Tables are read through `csv` (or the
//! sweep's Parquet reader), only the columns a figure needs, and with a bound on their size.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use hvrs_model::raw::parse_real;
use hvrs_sweep::table::{Format, TableReader};

use crate::atomic::{check_output, AtomicFile};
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
    /// Scatter of two metrics of every ok row, Pareto-front rows highlighted: a sweep table,
    /// or an `hvrs optimize` front with every evaluation of FRONT.evals.csv behind it.
    Pareto {
        /// Sweep table (CSV or Parquet) or `hvrs optimize` front.
        file: PathBuf,
        /// Metric on x.
        #[arg(long, default_value = "rms_body_acc")]
        x: String,
        /// Metric on y.
        #[arg(long, default_value = "rms_rel_dynamic_load")]
        y: String,
        /// The front's objectives, comma-separated, each optionally `max:` or `min:` (default:
        /// the sweep's own front file when it is there, else the schema's four).
        #[arg(long, value_delimiter = ',')]
        objectives: Vec<String>,
        /// Output SVG.
        #[arg(long)]
        out: PathBuf,
    },
    /// Hypervolume of an `hvrs optimize` front against evaluations, from FRONT.history.csv.
    Convergence {
        /// The front written by `hvrs optimize --out` (or its .history.csv).
        file: PathBuf,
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

/// Most rows a figure reads: more points than pixels many times over.
pub const MAX_ROWS: usize = 5_000_000;

/// The rows of a table being read, as text fields.
type Rows = Box<dyn Iterator<Item = Result<Vec<String>, CliError>>>;

/// Some columns of a table, as text, with the header to name what is missing.
pub struct Columns {
    path: String,
    header: Vec<String>,
    cols: HashMap<String, Vec<String>>,
}

impl Columns {
    /// Reads the columns `wanted` of a CSV file (`#` lines are comments) or a sweep table
    /// (CSV or Parquet); a column that is not there is an error listing those that are.
    pub fn read(path: &Path, wanted: &[&str]) -> Result<Columns, CliError> {
        Columns::read_checked(path, wanted, false)
    }

    /// [`Columns::read`] of a sweep table, refusing any other file before looking for columns.
    pub fn read_sweep(path: &Path, wanted: &[&str]) -> Result<Columns, CliError> {
        Columns::read_checked(path, wanted, true)
    }

    fn read_checked(path: &Path, wanted: &[&str], sweep: bool) -> Result<Columns, CliError> {
        let p = path.display().to_string();
        if path.is_dir() {
            return Err(CliError::input(format!(
                "{p} is a directory, expected a CSV file"
            )));
        }
        let sweep_table = Format::sniff(path)? == Format::Parquet || first_line_is_magic(path);
        let (header, rows): (Vec<String>, Rows) = if sweep_table {
            let r = TableReader::open(path)?;
            let header = r.header.clone();
            (
                header,
                Box::new(r.map(|x| x.map(|r| r.fields).map_err(CliError::from))),
            )
        } else {
            let file = std::fs::File::open(path)
                .map_err(|e| CliError::input(format!("cannot read {p}: {e}")))?;
            let mut r = csv::ReaderBuilder::new()
                .comment(Some(b'#'))
                .flexible(true)
                .from_reader(hvrs_sweep::table::Bounded::new(std::io::BufReader::new(
                    file,
                )));
            let header: Vec<String> = r
                .headers()
                .map_err(|e| CliError::input(format!("{p}: {e}")))?
                .iter()
                .map(String::from)
                .collect();
            if header.is_empty() || header.iter().all(String::is_empty) {
                return Err(CliError::input(format!("{p} is empty")));
            }
            let q = p.clone();
            (
                header,
                Box::new(r.into_records().map(move |x| {
                    x.map(|r| r.iter().map(String::from).collect())
                        .map_err(|e| CliError::input(format!("{q}: {e}")))
                })),
            )
        };
        if sweep && (!sweep_table || !header.iter().any(|h| h == "status")) {
            return Err(CliError::input(format!(
                "{p} is not an hvrs sweep output (no index/status columns)"
            )));
        }
        // Each column once, however often it is asked for (--x and --where the same column):
        // every column read then has one entry per row.
        let mut at: Vec<(String, usize)> = Vec::new();
        for w in wanted {
            if at.iter().any(|(name, _)| name == w) {
                continue;
            }
            let k = header.iter().position(|h| h == w).ok_or_else(|| {
                CliError::input(format!(
                    "column '{w}' is not in {p} (columns: {})",
                    header.join(", ")
                ))
            })?;
            at.push((w.to_string(), k));
        }
        let mut cols: HashMap<String, Vec<String>> =
            at.iter().map(|(w, _)| (w.clone(), Vec::new())).collect();
        for (n, row) in rows.enumerate() {
            if n >= MAX_ROWS {
                return Err(CliError::input(format!(
                    "{p} has more than {MAX_ROWS} rows: too many to plot; write it with --decimate"
                )));
            }
            let row = row?;
            // A sweep table's row as hvrs wrote it, as resume and merge check it: a figure of
            // a damaged table would show what no run computed.
            if let Some(why) = sweep
                .then(|| hvrs_sweep::columns::row_problem(&header, &row))
                .flatten()
            {
                return Err(CliError::input(format!("{p}: data row {}: {why}", n + 1)));
            }
            for (w, k) in &at {
                if let Some(c) = cols.get_mut(w) {
                    c.push(row.get(*k).cloned().unwrap_or_default());
                }
            }
        }
        Ok(Columns {
            path: p,
            header,
            cols,
        })
    }

    fn text(&self, name: &str) -> &[String] {
        self.cols.get(name).map_or(&[], Vec::as_slice)
    }

    /// A column as numbers (NaN where empty or not numeric).
    pub fn numbers(&self, name: &str) -> Vec<f64> {
        self.text(name)
            .iter()
            .map(|v| parse_real(v).unwrap_or(f64::NAN))
            .collect()
    }

    /// A column as numbers, refused when it holds no number at all (a word column).
    pub fn numeric(&self, name: &str) -> Result<Vec<f64>, CliError> {
        let v = self.numbers(name);
        if !v.iter().any(|x| x.is_finite()) {
            return Err(CliError::input(format!(
                "column '{name}' of {} holds no numbers: choose a numeric column",
                self.path
            )));
        }
        Ok(v)
    }
}

/// What every value of a plotted column must be, as hvrs writes it: a time or frequency axis
/// rises, a magnitude is never negative, a configuration index is a whole number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Must {
    /// A finite number.
    Finite,
    /// A finite number ≥ 0.
    NonNegative,
    /// A finite number > 0.
    Positive,
    /// A whole number ≥ 0.
    Whole,
    /// Finite and above the row before (`positive`: and > 0, for a log axis).
    Rise { positive: bool },
}

impl Columns {
    /// A column as numbers that must all be `must` (every cell, none empty), else an error
    /// naming the row, the value and what it must be: a figure is never drawn from numbers
    /// hvrs cannot have written.
    pub fn checked(&self, name: &str, must: Must) -> Result<Vec<f64>, CliError> {
        // A word column is named as such first.
        self.numeric(name)?;
        let cells = self.text(name);
        let mut out = Vec::with_capacity(cells.len());
        for (k, cell) in cells.iter().enumerate() {
            let v = parse_real(cell).unwrap_or(f64::NAN);
            let ok = v.is_finite()
                && match must {
                    Must::Finite => true,
                    Must::NonNegative => v >= 0.0,
                    Must::Positive => v > 0.0,
                    Must::Whole => v >= 0.0 && v.fract() == 0.0,
                    Must::Rise { positive } => {
                        (!positive || v > 0.0) && out.last().is_none_or(|&b: &f64| v > b)
                    }
                };
            if !ok {
                let what = match must {
                    Must::Finite => "a finite number".to_string(),
                    Must::NonNegative => "a finite number ≥ 0".to_string(),
                    Must::Positive => "a finite number > 0".to_string(),
                    Must::Whole => "a whole number ≥ 0".to_string(),
                    Must::Rise { positive } => format!(
                        "a finite number{} above the row before ({})",
                        if positive { " > 0 and" } else { "" },
                        out.last().map_or("none".to_string(), |b| b.to_string())
                    ),
                };
                return Err(CliError::input(format!(
                    "{}: row {} of column '{name}' is '{cell}', expected {what}",
                    self.path,
                    k + 1
                )));
            }
            out.push(v);
        }
        Ok(out)
    }
}

fn first_line_is_magic(path: &Path) -> bool {
    first_line(path).starts_with(hvrs_sweep::table::MAGIC_PREFIX)
}

/// A file's first line without its line end (at most 4 KiB of it; empty if unreadable).
fn first_line(path: &Path) -> String {
    use std::io::{BufRead, Read};
    let mut first = String::new();
    let _ = std::fs::File::open(path)
        .map(|f| std::io::BufReader::new(f.take(4096)).read_line(&mut first));
    first.trim_end().to_string()
}

/// Writes a figure as `NAME.svg` and `NAME.png` (both atomically; nothing if either fails).
pub fn save_figure(out: &Path, svg: &str, reads: &[PathBuf]) -> Result<PathBuf, CliError> {
    check_output(out, reads, &["svg"])?;
    let png_path = out.with_extension("png");
    check_output(&png_path, reads, &["png"])?;
    let png = crate::svg::to_png(svg).map_err(CliError::input)?;
    let mut f = AtomicFile::create(out)?;
    let mut g = AtomicFile::create(&png_path)?;
    f.write_all(svg.as_bytes())?;
    g.write_all(&png)?;
    f.commit()?;
    g.commit()?;
    Ok(png_path)
}

fn save(out: &Path, svg: &str, input: &Path) -> Result<(), CliError> {
    let png = save_figure(out, svg, &[input.to_path_buf()])?;
    println_out(&format!(
        "figure written to {} and {}",
        out.display(),
        png.display()
    ));
    Ok(())
}

fn println_out(s: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stdout(), "{s}");
}

/// Label with unit for a metric, parameter or signal column, from the schemas.
pub fn label(name: &str) -> String {
    if name.starts_with("chg_") || name.starts_with("stat_chg_") {
        return format!("{name} (relative change)");
    }
    match (unit_of_column(name), name.starts_with("stat_")) {
        ("", _) => name.to_string(),
        (u, true) => format!("{name} ({u}, stationary)"),
        (u, false) => format!("{name} ({u})"),
    }
}

/// The unit of a column name: a metric (also `stat_…`), a parameter, a time-series signal or
/// a frequency-summary value.
fn unit_of_column(name: &str) -> &'static str {
    let bare = name.strip_prefix("stat_").unwrap_or(name);
    if let Some(m) = hvrs_integrator::Metric::lookup(bare) {
        return m.def().unit;
    }
    if let Some(s) = hvrs_integrator::SERIES.iter().find(|s| s.name == name) {
        return s.unit;
    }
    if let Some(f) = hvrs_sweep::freqsum::FREQ_SUMMARY
        .iter()
        .find(|f| f.name == name)
    {
        return f.unit;
    }
    hvrs_model::Param::lookup(name).map_or("", |p| p.def().unit)
}

fn unit_of_channel(channel: &str) -> &'static str {
    hvrs_integrator::freq::CHANNELS
        .iter()
        .find(|c| c.0 == channel)
        .map_or("", |c| c.1)
}

/// Runs `hvrs plot`.
pub fn run(kind: &PlotKind) -> Result<(), CliError> {
    // The output is checked before anything is read.
    let (file, out) = match kind {
        PlotKind::Freq { file, out, .. }
        | PlotKind::Heatmap { file, out, .. }
        | PlotKind::Pareto { file, out, .. }
        | PlotKind::Convergence { file, out }
        | PlotKind::Series { file, out, .. } => (file, out),
    };
    check_output(out, std::slice::from_ref(file), &["svg"])?;
    match kind {
        PlotKind::Freq {
            file,
            index,
            channel,
            out,
        } => plot_freq(file, index.as_deref(), channel, out),
        PlotKind::Heatmap {
            file,
            x,
            y,
            metric,
            filters,
            out,
        } => plot_heatmap(file, x, y, metric, filters, out),
        PlotKind::Pareto {
            file,
            x,
            y,
            objectives,
            out,
        } => plot_pareto(file, x, y, objectives, out),
        PlotKind::Convergence { file, out } => plot_convergence(file, out),
        PlotKind::Series { file, columns, out } => plot_series(file, columns, out),
    }
}

fn freq_axis() -> Axis {
    Axis {
        label: "frequency (Hz)".into(),
        log: true,
    }
}

/// Responses of one channel: the three layouts of a `hvrs freq --out` file, or chosen
/// configurations of a `hvrs freq --sweep` file.
fn plot_freq(file: &Path, index: Option<&str>, channel: &str, out: &Path) -> Result<(), CliError> {
    let head = Columns::read(file, &["freq_hz"])?;
    let mut series = vec![];
    if head.header.first().map(String::as_str) == Some("index") {
        let t = Columns::read(file, &["freq_hz", "index", channel])?;
        let (idx, v) = (
            t.checked("index", Must::Whole)?,
            t.checked(channel, Must::NonNegative)?,
        );
        let f = t.checked("freq_hz", Must::Positive)?;
        // Each configuration's rows in a block, its frequencies rising.
        for k in 1..f.len() {
            if idx[k] == idx[k - 1] && f[k] <= f[k - 1] || idx[k] < idx[k - 1] {
                return Err(CliError::input(format!(
                    "{}: row {} (index {}, freq_hz {}) does not follow row {} (index {}, freq_hz {}): a sweep's responses come configuration by configuration, each at rising frequencies",
                    file.display(),
                    k + 1,
                    idx[k],
                    f[k],
                    k,
                    idx[k - 1],
                    f[k - 1]
                )));
            }
        }
        let list = index.ok_or_else(|| {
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
            let points: Vec<(f64, f64)> = (0..f.len())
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
        // One configuration's responses: nothing to choose, and a choice would be ignored.
        if let Some(list) = index {
            return Err(CliError::input(format!(
                "--index {list}: {} holds one configuration's responses (traditional, HVRS free and stroke-limited), not a sweep's; leave it out",
                file.display()
            )));
        }
        let names: Vec<String> = ["trad", "hvrs", "limited"]
            .iter()
            .map(|p| format!("{p}_{channel}"))
            .collect();
        let mut wanted = vec!["freq_hz"];
        wanted.extend(names.iter().map(String::as_str));
        let t = Columns::read(file, &wanted)?;
        let f = t.checked("freq_hz", Must::Rise { positive: true })?;
        for (col, name) in names
            .iter()
            .zip(["traditional", "HVRS free", "HVRS stroke-limited"])
        {
            series.push(Series {
                name: name.into(),
                points: f
                    .iter()
                    .copied()
                    .zip(t.checked(col, Must::NonNegative)?)
                    .collect(),
                scatter: false,
            });
        }
    }
    let svg = line_plot(
        &format!("|{channel} / road velocity|"),
        &freq_axis(),
        &Axis {
            label: format!("|H| ({})", unit_of_channel(channel)),
            log: true,
        },
        &series,
        &[],
    );
    save(out, &svg, file)
}

/// A sweep metric over two swept parameters, the others fixed by `--where`.
fn plot_heatmap(
    file: &Path,
    x: &str,
    y: &str,
    metric: &str,
    filters: &[String],
    out: &Path,
) -> Result<(), CliError> {
    if x == y {
        return Err(CliError::input(format!(
            "--x and --y are both {x}: choose two different swept parameters"
        )));
    }
    let mut keep: Vec<(String, String)> = vec![];
    for f in filters {
        let (c, v) = f
            .split_once('=')
            .ok_or_else(|| CliError::input(format!("--where '{f}': expected COLUMN=VALUE")))?;
        if keep.iter().any(|(k, _)| k == c) {
            return Err(CliError::input(format!(
                "--where {c} is given twice: fix each swept parameter once"
            )));
        }
        keep.push((c.to_string(), v.to_string()));
    }
    let mut wanted = vec![x, y, metric, "status"];
    wanted.extend(keep.iter().map(|(c, _)| c.as_str()));
    let t = Columns::read_sweep(file, &wanted)?;
    check_heatmap_columns(&t, (x, y, metric), &keep)?;
    let (vx, vy, vm) = (t.numbers(x), t.numbers(y), t.numeric(metric)?);
    let num = |s: &str| parse_real(s).unwrap_or(f64::NAN);
    let matches = |c: &str, v: &str, k: usize| {
        let cell = &t.text(c)[k];
        cell == v || (num(cell) == num(v) && num(v).is_finite())
    };
    for (c, v) in &keep {
        if !(0..vx.len()).any(|k| matches(c, v, k)) {
            let mut taken: Vec<f64> = t.numbers(c).into_iter().filter(|v| v.is_finite()).collect();
            taken.sort_by(f64::total_cmp);
            taken.dedup();
            let shown: Vec<String> = taken.iter().take(12).map(|v| v.to_string()).collect();
            return Err(CliError::input(format!(
                "--where {c}={v} matches no row of {}: {c} takes {}{}",
                file.display(),
                shown.join(", "),
                if taken.len() > 12 { ", …" } else { "" }
            )));
        }
    }
    let rows: Vec<usize> = (0..vx.len())
        .filter(|&k| keep.iter().all(|(c, v)| matches(c, v, k)))
        .collect();
    // Only an ok row's metric is drawn; the others leave their cell empty.
    let status = t.text("status");
    let vm: Vec<f64> = (0..vm.len())
        .map(|k| if status[k] == "ok" { vm[k] } else { f64::NAN })
        .collect();
    let axis_values = |v: &[f64]| {
        let mut u: Vec<f64> = rows
            .iter()
            .map(|&k| v[k])
            .filter(|v| v.is_finite())
            .collect();
        u.sort_by(f64::total_cmp);
        u.dedup();
        u
    };
    let (xs, ys) = (axis_values(&vx), axis_values(&vy));
    if xs.is_empty() || ys.is_empty() {
        return Err(CliError::input(format!(
            "no rows of {} have finite {x} and {y} (check --where)",
            file.display()
        )));
    }
    let mut z = vec![vec![f64::NAN; xs.len()]; ys.len()];
    let mut seen = vec![vec![false; xs.len()]; ys.len()];
    let mut dup = 0;
    for &k in &rows {
        if let (Some(a), Some(b)) = (
            xs.iter().position(|v| *v == vx[k]),
            ys.iter().position(|v| *v == vy[k]),
        ) {
            if seen[b][a] {
                dup += 1;
            }
            seen[b][a] = true;
            z[b][a] = vm[k];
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
    save(out, &svg, file)
}

/// Refuses a heatmap whose axes or `--where` columns are not the sweep's swept parameters
/// (the columns between `index` and `status`), or whose metric is one of them. (`--where` may
/// fix an axis too: a slice of the map.)
fn check_heatmap_columns(
    t: &Columns,
    (x, y, metric): (&str, &str, &str),
    keep: &[(String, String)],
) -> Result<(), CliError> {
    let end = t.header.iter().position(|h| h == "status").unwrap_or(0);
    let params: Vec<&str> = t.header[..end].iter().skip(1).map(String::as_str).collect();
    let swept = |c: &str| params.contains(&c);
    let list = params.join(", ");
    for (flag, c) in [("--x", x), ("--y", y)] {
        if !swept(c) {
            return Err(CliError::input(format!(
                "{flag} {c} is not a swept parameter of {} (its swept parameters: {list})",
                t.path
            )));
        }
    }
    for (c, _) in keep {
        if !swept(c) {
            return Err(CliError::input(format!(
                "--where {c} is not a swept parameter of {} (its swept parameters: {list})",
                t.path
            )));
        }
    }
    if swept(metric) || metric == "index" {
        return Err(CliError::input(format!(
            "--metric {metric} is a swept parameter of {}: choose a metric",
            t.path
        )));
    }
    Ok(())
}

/// Two metrics of every ok row, the rows of the sweep's Pareto front highlighted.
fn plot_pareto(
    file: &Path,
    x: &str,
    y: &str,
    objectives: &[String],
    out: &Path,
) -> Result<(), CliError> {
    if is_optimize_front(file) {
        if !objectives.is_empty() {
            return Err(CliError::input(format!(
                "--objectives {}: {} is the front of an optimisation, whose objectives are its problem's; leave it out",
                objectives.join(","),
                file.display()
            )));
        }
        return plot_optimize_front(file, x, y, out);
    }
    let t = Columns::read_sweep(file, &[x, y, "status", "index"])?;
    // No ok row at all is said as such (their metric cells are empty, not a word column).
    let ok = t.text("status").iter().filter(|s| *s == "ok").count();
    nothing_to_draw(file, x, y, t.text("status"), ok)?;
    let (vx, vy) = (t.numeric(x)?, t.numeric(y)?);
    let front_file = hvrs_sweep::summary::pareto_path(file);
    // The sweep's own front (its spec's objectives) unless others are asked for.
    let front: std::collections::HashSet<u64> = if objectives.is_empty() && front_file.is_file() {
        check_side_first_line(&front_file, file, &table_magic(file)?)?;
        let front = Columns::read_sweep(&front_file, &[x, y, "status", "index"])?;
        check_front_rows(&front, &t, &front_file, (x, y))?;
        front.numbers("index").iter().map(|v| *v as u64).collect()
    } else {
        let objectives = crate::sweep::objectives_arg(objectives)?;
        let summary = hvrs_sweep::summary::summarise(file, &objectives)?;
        summary.front.iter().copied().collect()
    };
    let idx = t.numbers("index");
    let status = t.text("status");
    let (mut all, mut fr) = (vec![], vec![]);
    for k in drawable(status, &vx, &vy) {
        all.push((vx[k], vy[k]));
        if front.contains(&(idx[k] as u64)) {
            fr.push((vx[k], vy[k]));
        }
    }
    nothing_to_draw(file, x, y, status, all.len())?;
    let title = format!("{} configurations, Pareto front highlighted", all.len());
    save(out, &scatter(&title, x, y, all, fr, "all ok"), file)
}

/// The rows a scatter draws: ok, with a finite value on both axes.
fn drawable<'a>(
    status: &'a [String],
    vx: &'a [f64],
    vy: &'a [f64],
) -> impl Iterator<Item = usize> + 'a {
    (0..vx.len().min(vy.len())).filter(|&k| {
        status.get(k).is_some_and(|s| s == "ok") && vx[k].is_finite() && vy[k].is_finite()
    })
}

/// An error when a scatter would draw no point (every row failed, or none has both values),
/// rather than an empty figure.
fn nothing_to_draw(
    file: &Path,
    x: &str,
    y: &str,
    status: &[String],
    drawn: usize,
) -> Result<(), CliError> {
    if drawn > 0 {
        return Ok(());
    }
    let ok = status.iter().filter(|s| *s == "ok").count();
    let first = status.iter().find(|s| *s != "ok");
    Err(CliError::input(format!(
        "{}: no row to plot: none of its {} rows is ok with a finite {x} and {y} ({ok} ok{})",
        file.display(),
        status.len(),
        first.map_or(String::new(), |s| format!("; the first that is not: '{s}'"))
    )))
}

/// Whether a table is the front written by `hvrs optimize` (its first line says so).
fn is_optimize_front(path: &Path) -> bool {
    let first = first_line(path);
    first.starts_with("# hvrs-sweep v1 optimize ") && first.ends_with(" front")
}

/// A sweep table's first line (CSV or Parquet: [`TableReader::magic`]).
fn table_magic(path: &Path) -> Result<String, CliError> {
    Ok(TableReader::open(path)?.magic)
}

/// Refuses a side file (an optimiser's evaluations, a sweep's Pareto front) that is not of
/// the run that wrote `of`: its first line is not `want` (another spec, another sweep).
fn check_side_first_line(side: &Path, of: &Path, want: &str) -> Result<(), CliError> {
    let theirs = table_magic(side)?;
    if theirs == want {
        return Ok(());
    }
    Err(CliError::input(format!(
        "{}: not of the run that wrote {} (its first line is '{theirs}', expected '{want}'): keep a table and the files beside it together",
        side.display(),
        of.display()
    )))
}

/// Refuses a front with a row that `all` lacks or holds with other `x`, `y` values (`side`
/// is the file of the two that came beside the other).
fn check_front_rows(
    front: &Columns,
    all: &Columns,
    side: &Path,
    (x, y): (&str, &str),
) -> Result<(), CliError> {
    let key = |t: &Columns| -> Result<Vec<(u64, u64, u64)>, CliError> {
        let (i, vx, vy) = (t.numeric("index")?, t.numbers(x), t.numbers(y));
        Ok((0..i.len())
            .map(|k| (i[k].to_bits(), vx[k].to_bits(), vy[k].to_bits()))
            .collect())
    };
    let rows: std::collections::HashSet<(u64, u64, u64)> = key(all)?.into_iter().collect();
    if let Some(missing) = key(front)?.into_iter().find(|k| !rows.contains(k)) {
        return Err(CliError::input(format!(
            "{}: the front's row #{} is not among the rows with the same {x} and {y}: keep a table and the files beside it together",
            side.display(),
            f64::from_bits(missing.0)
        )));
    }
    Ok(())
}

/// An optimiser's front over every evaluation it made (FRONT.evals.csv when it is there).
fn plot_optimize_front(file: &Path, x: &str, y: &str, out: &Path) -> Result<(), CliError> {
    let ok_points = |t: &Columns| -> Result<Vec<(f64, f64)>, CliError> {
        let (vx, vy) = (t.numeric(x)?, t.numeric(y)?);
        let status = t.text("status");
        Ok(drawable(status, &vx, &vy).map(|k| (vx[k], vy[k])).collect())
    };
    let wanted = [x, y, "status", "index"];
    let table = Columns::read_sweep(file, &wanted)?;
    let front = ok_points(&table)?;
    let (evals_file, _) = hvrs_sweep::optimize::side_files(file);
    let all = if evals_file.is_file() {
        let want = format!("{} evals", table_magic(file)?.trim_end_matches(" front"));
        check_side_first_line(&evals_file, file, &want)?;
        let evals = Columns::read_sweep(&evals_file, &wanted)?;
        check_front_rows(&table, &evals, &evals_file, (x, y))?;
        ok_points(&evals)?
    } else {
        Vec::new()
    };
    if all.is_empty() {
        nothing_to_draw(file, x, y, table.text("status"), front.len())?;
    }
    let title = format!(
        "{} evaluations, the optimiser's front of {} designs highlighted",
        all.len(),
        front.len()
    );
    save(out, &scatter(&title, x, y, all, front, "evaluated"), file)
}

/// A scatter of all points with the front's points over them.
fn scatter(
    title: &str,
    x: &str,
    y: &str,
    all: Vec<(f64, f64)>,
    front: Vec<(f64, f64)>,
    all_name: &str,
) -> String {
    line_plot(
        title,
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
                name: all_name.into(),
                points: all,
                scatter: true,
            },
            Series {
                name: "Pareto front".into(),
                points: front,
                scatter: true,
            },
        ],
        &[],
    )
}

/// The hypervolume of an optimiser's front after each generation, against evaluations.
fn plot_convergence(file: &Path, out: &Path) -> Result<(), CliError> {
    let history = if file.to_string_lossy().ends_with(".history.csv") {
        file.to_path_buf()
    } else {
        hvrs_sweep::optimize::side_files(file).1
    };
    if !history.is_file() {
        return Err(CliError::input(format!(
            "{} is not there: give the front written by hvrs optimize --out (its history is read beside it)",
            history.display()
        )));
    }
    let generations = hvrs_sweep::optimize::history::read(&history)?;
    let points: Vec<(f64, f64)> = generations
        .iter()
        .filter_map(|p| Some((p.evaluations as f64, p.hypervolume?)))
        .collect();
    if points.is_empty() {
        return Err(CliError::input(format!(
            "{}: no generation has a hypervolume (it is left empty with more than four objectives and a large front): nothing to plot",
            history.display()
        )));
    }
    let svg = line_plot(
        &format!(
            "hypervolume after each of {} generations",
            generations.len()
        ),
        &Axis {
            label: "evaluations".into(),
            log: false,
        },
        &Axis {
            label: "hypervolume of the front".into(),
            log: false,
        },
        &[Series {
            name: "front".into(),
            points,
            scatter: false,
        }],
        &[],
    );
    save(out, &svg, file)
}

/// Time traces of a run's signals.
fn plot_series(file: &Path, columns: &str, out: &Path) -> Result<(), CliError> {
    let names: Vec<&str> = columns.split(',').map(str::trim).collect();
    let mut wanted = vec!["t"];
    wanted.extend(&names);
    let t = Columns::read(file, &wanted)?;
    let time = t.checked("t", Must::Rise { positive: false })?;
    let mut series = vec![];
    for c in &names {
        series.push(Series {
            name: c.to_string(),
            points: time
                .iter()
                .copied()
                .zip(t.checked(c, Must::Finite)?)
                .collect(),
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
    save(out, &svg, file)
}
