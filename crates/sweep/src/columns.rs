//! The columns of a sweep table, derived from the metric schema ([`hvrs_integrator::METRICS`])
//! and the sweep's axes: one definition serves the CSV and Parquet header, every row's cells,
//! the Python dictionaries, the units of plots and the check of rows read back.

use hvrs_integrator::metrics::{CHANGED, OPTIONAL, STAT, TIME};
use hvrs_integrator::{Metric, METRICS};
use hvrs_model::comfort::{comfort_band, COMFORT_WORDS};
use hvrs_model::fmt::num;

use crate::freqsum::FREQ_SUMMARY;
use crate::rows::{Reference, Row};
use crate::spec::{Analysis, AxisValue, Sweep};
use crate::status::Status;

/// One value of a row, typed (the CSV writes its text, Python keeps the number).
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A number.
    Num(f64),
    /// A word (status, a word-valued axis).
    Text(String),
    /// No value (a failed configuration's metrics, an undefined change).
    Empty,
}

impl Cell {
    /// The cell's text in a CSV file (index as a whole number, numbers as [`num`]).
    pub fn text(&self) -> String {
        match self {
            Cell::Num(v) => num(*v),
            Cell::Text(s) => s.clone(),
            Cell::Empty => String::new(),
        }
    }
}

/// A column of a sweep table.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// The configuration's index.
    Index,
    /// The value of axis k.
    Axis(usize),
    /// The [`Status`].
    Status,
    /// A time-domain metric.
    Time(Metric),
    /// Its relative change against the reference's (`chg_*`).
    TimeChange(Metric),
    /// A stationary metric (`stat_*`).
    Stat(Metric),
    /// Its relative change (`stat_chg_*`).
    StatChange(Metric),
    /// Frequency-summary value k (main frequencies, peaks, crossings).
    Freq(usize),
    /// The ISO 2631-1 Annex C comfort reaction to the time-domain a_w, in words.
    Comfort,
    /// The same for the stationary a_w.
    StatComfort,
}

/// The columns of a sweep's table, in order.
pub fn layout(sweep: &Sweep) -> Vec<Column> {
    let mut c = vec![Column::Index];
    c.extend((0..sweep.axes.len()).map(Column::Axis));
    c.push(Column::Status);
    let of = |flags: u8| METRICS.iter().filter(move |d| d.has(flags)).map(|d| d.id);
    if matches!(sweep.analysis, Analysis::Time | Analysis::Both) {
        c.extend(of(TIME).map(Column::Time));
        c.extend(of(TIME | CHANGED).map(Column::TimeChange));
        c.push(Column::Comfort);
    }
    if matches!(sweep.analysis, Analysis::Stationary | Analysis::Both) {
        c.extend(of(STAT).map(Column::Stat));
        c.extend(of(STAT | CHANGED).map(Column::StatChange));
        c.push(Column::StatComfort);
    }
    if sweep.frequencies {
        c.extend((0..FREQ_SUMMARY.len()).map(Column::Freq));
    }
    c
}

impl Column {
    /// The header name.
    pub fn name(&self, sweep: &Sweep) -> String {
        match *self {
            Column::Index => "index".into(),
            Column::Axis(k) => sweep.axes[k].name.clone(),
            Column::Status => "status".into(),
            Column::Time(m) => m.def().name.into(),
            Column::TimeChange(m) => format!("chg_{}", m.def().name),
            Column::Stat(m) => format!("stat_{}", m.def().name),
            Column::StatChange(m) => format!("stat_chg_{}", m.def().name),
            Column::Freq(k) => FREQ_SUMMARY[k].name.into(),
            Column::Comfort => "comfort".into(),
            Column::StatComfort => "stat_comfort".into(),
        }
    }

    /// The SI unit ("–" for ratios and relative changes, "" for words).
    pub fn unit(&self, sweep: &Sweep) -> &'static str {
        match *self {
            Column::Index | Column::Status | Column::Comfort | Column::StatComfort => "",
            Column::Axis(k) => sweep.axes[k].param.def().unit,
            Column::Time(m) | Column::Stat(m) => m.def().unit,
            Column::TimeChange(_) | Column::StatChange(_) => "–",
            Column::Freq(k) => FREQ_SUMMARY[k].unit,
        }
    }

    /// The cell of a row.
    pub fn cell(&self, sweep: &Sweep, row: &Row, reference: &Reference) -> Cell {
        // A metric not computed (NaN: the comfort metrics switched off) has no cell.
        let metric = |m: Option<&hvrs_integrator::Metrics>, id| {
            m.map(|m| m.get(id))
                .filter(|v| !v.is_nan())
                .map_or(Cell::Empty, Cell::Num)
        };
        let comfort = |m: Option<&hvrs_integrator::Metrics>| {
            m.map(|m| comfort_band(m.rms_body_acc_wk))
                .filter(|w| !w.is_empty())
                .map_or(Cell::Empty, |w| Cell::Text(w.into()))
        };
        let change = |m: Option<&hvrs_integrator::Metrics>,
                      r: Option<&hvrs_integrator::Metrics>,
                      id| match (m, r) {
            (Some(m), Some(r)) => change(m.get(id), r.get(id)),
            _ => Cell::Empty,
        };
        match *self {
            Column::Index => Cell::Num(row.index as f64),
            Column::Axis(k) => match sweep.value_at(row.index, k) {
                AxisValue::Num(x) => Cell::Num(*x),
                AxisValue::Text(s) => Cell::Text(s.clone()),
            },
            Column::Status => Cell::Text(row.status.to_string()),
            Column::Time(m) => metric(row.time.as_ref(), m),
            Column::TimeChange(m) => change(row.time.as_ref(), reference.time.as_ref(), m),
            Column::Stat(m) => metric(row.stationary.as_ref(), m),
            Column::StatChange(m) => {
                change(row.stationary.as_ref(), reference.stationary.as_ref(), m)
            }
            Column::Freq(k) => match row.freq.map(|f| f[k]) {
                Some(v) if v.is_finite() => Cell::Num(v),
                _ => Cell::Empty,
            },
            Column::Comfort => comfort(row.time.as_ref()),
            Column::StatComfort => comfort(row.stationary.as_ref()),
        }
    }

    /// Checks a cell read back from a file for the row's place in the sweep: the index and
    /// each axis value against what the spec gives for `row_index` (the other cells are
    /// [`row_problem`]'s); the message says what is wrong.
    pub fn check_place(&self, sweep: &Sweep, row_index: u64, text: &str) -> Result<(), String> {
        match *self {
            Column::Index => (text == row_index.to_string())
                .then_some(())
                .ok_or_else(|| format!("index '{text}' where {row_index} belongs")),
            Column::Axis(k) => {
                let want = match sweep.value_at(row_index, k) {
                    AxisValue::Num(x) => num(*x),
                    AxisValue::Text(s) => s.clone(),
                };
                (text == want).then_some(()).ok_or_else(|| {
                    format!(
                        "{} = '{text}' where the spec gives {want}",
                        sweep.axes[k].name
                    )
                })
            }
            _ => Ok(()),
        }
    }
}

/// Why a row read back from a table is not one hvrs writes under `header`: its field count,
/// its status, or a cell after the status ([`check_value`]). Its index and axis values are
/// for the caller, who knows which row it should be.
pub fn row_problem(header: &[String], fields: &[String]) -> Option<String> {
    if fields.len() != header.len() {
        return Some(format!(
            "{} fields where the header has {}",
            fields.len(),
            header.len()
        ));
    }
    let at = header.iter().position(|h| h == "status")?;
    if Status::parse(&fields[at]).is_none() {
        return Some(format!(
            "status '{}' is not one hvrs writes",
            shown(&fields[at])
        ));
    }
    let ok = fields[at] == "ok";
    header
        .iter()
        .zip(fields)
        .skip(at + 1)
        .find_map(|(h, f)| check_value(h, f, ok).err())
}

/// A cell's text for a message: at most 40 characters, cut with "…" (a damaged row can hold a
/// field as long as the rest of its file).
pub fn shown(text: &str) -> String {
    match text.char_indices().nth(40) {
        Some((at, _)) => format!("{}…", &text[..at]),
        None => text.to_string(),
    }
}

/// A cell's number as hvrs writes it ([`num`]: the shortest text that gives back its bits);
/// None for any other text, and for NaN, which hvrs never writes (a value not computed is an
/// empty cell).
pub fn written_number(text: &str) -> Option<f64> {
    text.parse::<f64>()
        .ok()
        .filter(|v| !v.is_nan() && num(*v) == text)
}

/// Checks a cell after the status column, by its column's name, read back from a table (a
/// resumed sweep, shards to merge, a replayed optimisation): a word of its column, or a
/// number as [`written_number`] reads it, or empty, but never empty in an `ok` row for a
/// time-domain metric every run computes. The message names the column and the cell.
pub fn check_value(name: &str, text: &str, ok: bool) -> Result<(), String> {
    if let Some(words) = words_of(name) {
        return (text.is_empty() || words.contains(&text))
            .then_some(())
            .ok_or_else(|| {
                format!(
                    "{name} = '{}' is none of the words this column holds",
                    shown(text)
                )
            });
    }
    if written_number(text).is_some() {
        return Ok(());
    }
    if !text.is_empty() {
        return Err(format!(
            "{name} = '{}' is not a number as hvrs writes it",
            shown(text)
        ));
    }
    let always = Metric::lookup(name).is_some_and(|m| m.def().has(TIME) && !m.def().has(OPTIONAL));
    if ok && always {
        return Err(format!(
            "{name} is empty in an ok row, where every run writes a number"
        ));
    }
    Ok(())
}

fn change(v: f64, r: f64) -> Cell {
    if r == 0.0 || !r.is_finite() {
        Cell::Empty
    } else {
        Cell::Num((v - r) / r)
    }
}

/// The words a word-valued metric column (after the status) may hold, by its name.
pub fn words_of(name: &str) -> Option<&'static [&'static str]> {
    matches!(name, "comfort" | "stat_comfort").then_some(&COMFORT_WORDS[..])
}

/// The column names of a sweep's table.
pub fn columns(sweep: &Sweep) -> Vec<String> {
    layout(sweep).iter().map(|c| c.name(sweep)).collect()
}

/// The cells of one row, in [`layout`] order.
pub fn cells(sweep: &Sweep, layout: &[Column], row: &Row, reference: &Reference) -> Vec<Cell> {
    layout
        .iter()
        .map(|c| c.cell(sweep, row, reference))
        .collect()
}
