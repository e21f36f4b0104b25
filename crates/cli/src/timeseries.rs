//! Time-series writers for `hvrs simulate --out`: CSV, or MCAP with JSON messages and a JSON
//! schema per channel (what Foxglove plots), log time in ns, one channel per signal group.

use std::collections::BTreeMap;
use std::io::{BufWriter, Write};
use std::path::Path;

use hvrs_integrator::{Sample, SERIES_COLUMNS};
use serde_json::{json, Value};

use crate::atomic::AtomicFile;

/// MCAP channels: topic and the fields each message carries (all numbers except `mode`).
pub const MCAP_CHANNELS: &[(&str, &[&str])] = &[
    ("/body", &["z_s", "v_s", "a_s"]),
    ("/wheel", &["z_u", "v_u", "f_d", "f_d_rel"]),
    ("/damper", &["s_d", "v_d", "c_s", "f_r"]),
    ("/hvrs", &["z_h", "v_h", "s_h", "at_stop"]),
    ("/road", &["z_r", "v_r"]),
    ("/electrical", &["p_total", "p_recoverable", "p_winding"]),
    ("/control", &["duty", "c_s"]),
];

/// Something a run can write its samples to.
pub trait SeriesWriter {
    /// Writes one sample.
    fn write(&mut self, s: &Sample) -> Result<(), String>;
    /// Finishes and moves the file into place.
    fn finish(self: Box<Self>) -> Result<(), String>;
}

/// Opens the writer for a path by its extension (.csv or .mcap).
pub fn open(path: &Path, g_j: f64) -> Result<Box<dyn SeriesWriter>, String> {
    if path.is_dir() {
        return Err(format!(
            "output {} is a directory, expected a file name",
            path.display()
        ));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "csv" => Ok(Box::new(CsvSeries::new(path, g_j)?)),
        "mcap" => Ok(Box::new(McapSeries::new(path, g_j)?)),
        _ => Err(format!(
            "--out {}: extension must be .csv or .mcap",
            path.display()
        )),
    }
}

fn values(s: &Sample, g_j: f64) -> [f64; 20] {
    s.values(g_j)
}

fn mode_name(s: &Sample) -> String {
    format!("{:?}", s.mode).to_lowercase()
}

struct CsvSeries {
    file: AtomicFile,
    g_j: f64,
    path: String,
}

impl CsvSeries {
    fn new(path: &Path, g_j: f64) -> Result<Self, String> {
        let mut file = AtomicFile::create(path)?;
        writeln!(file.writer(), "{},mode", SERIES_COLUMNS.join(",")).map_err(|e| e.to_string())?;
        Ok(CsvSeries {
            file,
            g_j,
            path: path.display().to_string(),
        })
    }
}

impl SeriesWriter for CsvSeries {
    fn write(&mut self, s: &Sample) -> Result<(), String> {
        let w = self.file.writer();
        let v = values(s, self.g_j);
        let mut line = String::with_capacity(400);
        for x in v {
            line.push_str(&format!("{x:e},"));
        }
        line.push_str(&mode_name(s));
        writeln!(w, "{line}").map_err(|e| format!("cannot write {}: {e}", self.path))
    }
    fn finish(self: Box<Self>) -> Result<(), String> {
        self.file.commit()
    }
}

struct McapSeries {
    file: AtomicFile,
    writer: mcap::Writer<BufWriter<std::fs::File>>,
    channels: Vec<u16>,
    g_j: f64,
    seq: u32,
}

fn schema(fields: &[&str]) -> Vec<u8> {
    let mut props = serde_json::Map::new();
    props.insert(
        "t".into(),
        json!({"type": "number", "description": "time, s"}),
    );
    for f in fields {
        let ty = if *f == "at_stop" { "boolean" } else { "number" };
        props.insert((*f).into(), json!({ "type": ty }));
    }
    if fields.contains(&"at_stop") {
        props.insert("mode".into(), json!({"type": "string"}));
    }
    serde_json::to_vec(&json!({"type": "object", "properties": props})).unwrap_or_default()
}

impl McapSeries {
    fn new(path: &Path, g_j: f64) -> Result<Self, String> {
        let mut file = AtomicFile::create(path)?;
        let inner = file.take_inner()?;
        let me = |e: mcap::McapError| format!("cannot write {}: {e}", path.display());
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
    fn write(&mut self, s: &Sample) -> Result<(), String> {
        let v = values(s, self.g_j);
        let at = |name: &str| -> Value {
            match name {
                "at_stop" => json!(s.mode.at_stop()),
                "p_total" => json!(s.power),
                "p_winding" => json!(s.power - s.recoverable_power),
                "p_recoverable" => json!(s.recoverable_power),
                other => {
                    let i = SERIES_COLUMNS.iter().position(|c| *c == other).unwrap_or(0);
                    json!(v[i])
                }
            }
        };
        let log_time = (s.t * 1e9).round() as u64;
        for ((_, fields), &ch) in MCAP_CHANNELS.iter().zip(&self.channels) {
            let mut msg = serde_json::Map::new();
            msg.insert("t".into(), json!(s.t));
            for f in *fields {
                msg.insert((*f).into(), at(f));
            }
            if fields.contains(&"at_stop") {
                msg.insert("mode".into(), json!(mode_name(s)));
            }
            let data = serde_json::to_vec(&Value::Object(msg)).map_err(|e| e.to_string())?;
            self.writer
                .write_to_known_channel(
                    &mcap::records::MessageHeader {
                        channel_id: ch,
                        sequence: self.seq,
                        log_time,
                        publish_time: log_time,
                    },
                    &data,
                )
                .map_err(|e| format!("cannot write MCAP: {e}"))?;
        }
        self.seq += 1;
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<(), String> {
        let mut this = *self;
        this.writer
            .finish()
            .map_err(|e| format!("cannot write MCAP: {e}"))?;
        let w = this.writer.into_inner();
        let f = w
            .into_inner()
            .map_err(|e| format!("cannot write MCAP: {}", e.error()))?;
        this.file.commit_file(f)
    }
}
