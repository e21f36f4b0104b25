//! Time-series writers for `hvrs simulate --out`: CSV (through the `csv` crate), or MCAP with
//! JSON messages and a JSON schema per channel whose fields carry their units (what Foxglove
//! plots), log time in ns, one channel per signal group.

use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::Path;

use hvrs_integrator::{RecordError, Sample, SERIES, SERIES_COLUMNS};
use serde_json::{json, Value};

use crate::atomic::AtomicFile;
use crate::CliError;

/// MCAP channels: topic and the signals of [`SERIES`] each message carries; `/hvrs` also
/// carries the mode and whether the node is at its stop.
pub const MCAP_CHANNELS: &[(&str, &[&str])] = &[
    ("/body", &["z_s", "v_s", "a_s", "a_w"]),
    ("/wheel", &["z_u", "v_u", "f_d", "f_d_rel"]),
    ("/damper", &["s_d", "v_d", "c_s", "f_r"]),
    ("/hvrs", &["z_h", "v_h", "s_h"]),
    ("/road", &["z_r", "v_r"]),
    ("/electrical", &["p_elec", "p_recoverable"]),
    ("/control", &["duty", "c_s"]),
];

/// Something a run can write its samples to.
pub trait SeriesWriter {
    /// Writes one sample.
    fn write(&mut self, s: &Sample) -> Result<(), RecordError>;
    /// Finishes and moves the file into place.
    fn finish(self: Box<Self>) -> Result<(), CliError>;
}

/// Largest time series a run writes, bytes (estimated before the run): a typo in t_end must
/// not fill the disk (2·10⁹ steps would be about 900 GB of CSV).
pub const MAX_SERIES_BYTES: u64 = 20_000_000_000;

/// Bytes one sample takes in the file at `path`, about (measured on the paper bench: 444 per
/// CSV row, 1 012 per MCAP sample, its messages' framing and index included).
fn bytes_per_sample(path: &Path) -> u64 {
    match path.extension().and_then(|e| e.to_str()) {
        Some(e) if e.eq_ignore_ascii_case("mcap") => 1_000,
        _ => 450,
    }
}

/// Refuses the series of a run of `steps` steps kept every `decimate`-th (samples at steps 0,
/// N, 2N, … below `steps`) that would take more than [`MAX_SERIES_BYTES`] in the file at
/// `path`, naming the smallest decimation that fits.
pub fn check_size(path: &Path, steps: u64, decimate: u64) -> Result<(), CliError> {
    let each = bytes_per_sample(path);
    let max_samples = MAX_SERIES_BYTES / each;
    let samples = steps.div_ceil(decimate.max(1));
    if samples <= max_samples {
        return Ok(());
    }
    let fits = steps.div_ceil(max_samples);
    Err(CliError::input(format!(
        "--out {}: the time series would have {samples} samples, about {:.0} GB; at most {} GB ({max_samples} samples): pass --decimate {fits} or more, or a shorter sim.t_end",
        path.display(),
        samples as f64 * each as f64 / 1e9,
        MAX_SERIES_BYTES / 1_000_000_000
    )))
}

/// Opens the writer for a path by its extension (.csv or .mcap), the tyre load normalised by
/// G_j (N).
pub fn open(path: &Path, g_j: f64) -> Result<Box<dyn SeriesWriter>, CliError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "mcap" => Ok(Box::new(McapSeries::new(path, g_j)?)),
        _ => Ok(Box::new(CsvSeries::new(path, g_j)?)),
    }
}

struct CsvSeries {
    file: AtomicFile,
    csv: csv::Writer<std::fs::File>,
    g_j: f64,
}

impl CsvSeries {
    fn new(path: &Path, g_j: f64) -> Result<Self, CliError> {
        let mut file = AtomicFile::create(path)?;
        let mut csv = csv::WriterBuilder::new()
            .buffer_capacity(1 << 16)
            .from_writer(file.take_inner()?);
        let mut head: Vec<&str> = SERIES_COLUMNS.to_vec();
        head.push("mode");
        csv.write_record(&head)
            .map_err(|e| CliError::input(format!("cannot write {}: {e}", path.display())))?;
        Ok(CsvSeries { file, csv, g_j })
    }
}

impl SeriesWriter for CsvSeries {
    fn write(&mut self, s: &Sample) -> Result<(), RecordError> {
        let v = s.values(self.g_j);
        for x in v {
            self.csv.write_field(format!("{x:e}"))?;
        }
        self.csv.write_field(s.mode.to_string())?;
        self.csv.write_record(None::<&[u8]>)?;
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<(), CliError> {
        let this = *self;
        let me = |e: String| CliError::input(format!("cannot write: {e}"));
        let f = this
            .csv
            .into_inner()
            .map_err(|e| me(e.error().to_string()))?;
        this.file.commit_file(f)
    }
}

struct McapSeries {
    file: AtomicFile,
    writer: mcap::Writer<BufWriter<std::fs::File>>,
    channels: Vec<u16>,
    g_j: f64,
    seq: u32,
}

/// The JSON schema of a channel: every field a number with its unit and meaning.
fn schema(fields: &[&str]) -> Vec<u8> {
    let mut props = serde_json::Map::new();
    props.insert(
        "t".into(),
        json!({"type": "number", "unit": "s", "description": "time"}),
    );
    for f in fields {
        if let Some(d) = SERIES.iter().find(|d| d.name == *f) {
            props.insert(
                (*f).into(),
                json!({"type": "number", "unit": d.unit, "description": d.doc}),
            );
        }
    }
    if fields.contains(&"s_h") {
        props.insert(
            "at_stop".into(),
            json!({"type": "boolean", "description": "HVRS at (or in) its end stop"}),
        );
        props.insert(
            "mode".into(),
            json!({"type": "string", "description": "free, locked-upper, locked-lower, contact-upper or contact-lower"}),
        );
    }
    serde_json::to_vec(&json!({"type": "object", "properties": props})).unwrap_or_default()
}

impl McapSeries {
    fn new(path: &Path, g_j: f64) -> Result<Self, CliError> {
        let mut file = AtomicFile::create(path)?;
        let inner = file.take_inner()?;
        let me =
            |e: mcap::McapError| CliError::input(format!("cannot write {}: {e}", path.display()));
        let mut writer = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .create(BufWriter::new(inner))
            .map_err(me)?;
        let mut channels = Vec::new();
        for (topic, fields) in MCAP_CHANNELS {
            let name = format!("hvrs{}", topic.replace('/', "."));
            let sid = writer
                .add_schema(&name, "jsonschema", &schema(fields))
                .map_err(me)?;
            channels.push(
                writer
                    .add_channel(sid, topic, "json", &BTreeMap::new())
                    .map_err(me)?,
            );
        }
        Ok(McapSeries {
            file,
            writer,
            channels,
            g_j,
            seq: 0,
        })
    }
}

impl SeriesWriter for McapSeries {
    fn write(&mut self, s: &Sample) -> Result<(), RecordError> {
        let v = s.values(self.g_j);
        let log_time = (s.t * 1e9).round() as u64;
        for ((_, fields), &ch) in MCAP_CHANNELS.iter().zip(&self.channels) {
            let mut msg = serde_json::Map::new();
            msg.insert("t".into(), json!(s.t));
            for f in *fields {
                let i = SERIES_COLUMNS.iter().position(|c| c == f).unwrap_or(0);
                msg.insert((*f).into(), json!(v[i]));
            }
            if fields.contains(&"s_h") {
                msg.insert("at_stop".into(), json!(s.mode.at_stop()));
                msg.insert("mode".into(), json!(s.mode.to_string()));
            }
            let data = serde_json::to_vec(&Value::Object(msg))?;
            self.writer.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: self.seq,
                    log_time,
                    publish_time: log_time,
                },
                &data,
            )?;
        }
        self.seq += 1;
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<(), CliError> {
        let mut this = *self;
        let me = |e: String| CliError::input(format!("cannot write MCAP: {e}"));
        this.writer.finish().map_err(|e| me(e.to_string()))?;
        let w = this.writer.into_inner();
        let f = w.into_inner().map_err(|e| me(e.error().to_string()))?;
        this.file.commit_file(f)
    }
}
