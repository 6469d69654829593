//! MCAP logs that Foxglove plots directly: one JSON-schema channel `/hafc`
//! carrying the chosen signals ([`crate::record::signals::Signals`], by default every
//! signal of every sample, [`crate::runs::experiment::Sample`]), log time in ns,
//! zstd-compressed chunks.

use crate::control::map::FrictionMap;
use crate::error::SimError;
use crate::record::signals::Signals;
use crate::runs::experiment::Sample;
use mcap::records::MessageHeader;
use mcap::{WriteOptions, Writer};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// The MCAP topic of the samples.
pub const TOPIC: &str = "/hafc";

/// JSON schema of a value's shape (numbers, booleans, arrays, objects).
fn schema_of(v: &Value) -> Value {
    match v {
        Value::Object(m) => {
            let props: serde_json::Map<String, Value> =
                m.iter().map(|(k, v)| (k.clone(), schema_of(v))).collect();
            json!({"type": "object", "properties": props})
        }
        Value::Array(a) => {
            json!({"type": "array", "items": a.first().map(schema_of).unwrap_or(json!({}))})
        }
        Value::Bool(_) => json!({"type": "boolean"}),
        Value::Number(n) if n.is_u64() || n.is_i64() => json!({"type": "integer"}),
        Value::Number(_) => json!({"type": "number"}),
        Value::String(_) => json!({"type": "string"}),
        Value::Null => json!({}),
    }
}

/// The name of the metadata record that describes the run a log comes from.
pub const RUN_RECORD: &str = "hafc.run";

/// What produced a log, as its `hafc.run` metadata record holds it: enough
/// to run it again ([`read_run`], `hafc reproduce --from-log`).
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// The hafc version that wrote the log.
    pub version: String,
    /// The scheme of this log.
    pub scheme: String,
    /// The complete testbed, events included, as TOML.
    pub testbed: String,
    /// The friction map the observers started from.
    pub map: FrictionMap,
    /// Sensor noise seed.
    pub seed: u64,
    /// Executions of the run.
    pub executions: u32,
}

impl RunRecord {
    fn to_map(&self) -> BTreeMap<String, String> {
        BTreeMap::from([
            ("version".into(), self.version.clone()),
            ("scheme".into(), self.scheme.clone()),
            ("testbed".into(), self.testbed.clone()),
            (
                "identified_map".into(),
                serde_json::to_string(&self.map).expect("serialisable"),
            ),
            ("seed".into(), self.seed.to_string()),
            ("executions".into(), self.executions.to_string()),
        ])
    }

    fn from_map(m: &BTreeMap<String, String>, path: &Path) -> Result<Self, SimError> {
        let bad = |key: &str, reason: String| SimError::Log {
            path: path.to_path_buf(),
            message: format!("{RUN_RECORD}.{key}: {reason}"),
        };
        let get = |key: &str| m.get(key).ok_or_else(|| bad(key, "missing".into()));
        Ok(RunRecord {
            version: get("version")?.clone(),
            scheme: get("scheme")?.clone(),
            testbed: get("testbed")?.clone(),
            map: serde_json::from_str(get("identified_map")?)
                .map_err(|e| bad("identified_map", e.to_string()))?,
            seed: get("seed")?
                .parse()
                .map_err(|e| bad("seed", format!("{e}")))?,
            executions: get("executions")?
                .parse()
                .map_err(|e| bad("executions", format!("{e}")))?,
        })
    }
}

/// The run record of the MCAP log `path` (written by `hafc reproduce`).
pub fn read_run(path: &Path) -> Result<RunRecord, SimError> {
    let bytes = std::fs::read(path).map_err(|source| SimError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let err = |message: String| SimError::Log {
        path: path.to_path_buf(),
        message,
    };
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| err(format!("not a complete MCAP file: {e}")))?
        .ok_or_else(|| err("not a complete MCAP file: it has no summary".into()))?;
    for index in &summary.metadata_indexes {
        if index.name == RUN_RECORD {
            let m = mcap::read::metadata(&bytes, index).map_err(|e| err(e.to_string()))?;
            return RunRecord::from_map(&m.metadata, path);
        }
    }
    Err(err(format!(
        "no {RUN_RECORD} metadata record: not a log of hafc reproduce, or one written before logs described their run"
    )))
}

/// A log being written.
pub struct McapLog {
    writer: Writer<BufWriter<File>>,
    channel: u16,
    sequence: u32,
    path: PathBuf,
    buf: Vec<u8>,
    signals: Signals,
    samples: u64,
}

impl McapLog {
    /// Creates `path` and writes the header, schema and channel of the
    /// `signals` kept.
    pub fn create(path: &Path, run: &RunRecord, signals: &Signals) -> Result<Self, SimError> {
        let err = |e: mcap::McapError| SimError::Log {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let file = File::create(path).map_err(|source| SimError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut writer = WriteOptions::new()
            .profile("")
            .create(BufWriter::new(file))
            .map_err(err)?;
        let mut schema = schema_of(
            &signals.prune(serde_json::to_value(Sample::default()).expect("serialisable")),
        );
        schema["title"] = json!("hafc.Sample");
        let schema = writer
            .add_schema(
                "hafc.Sample",
                "jsonschema",
                &serde_json::to_vec(&schema).expect("serialisable"),
            )
            .map_err(err)?;
        let channel_metadata = BTreeMap::from([
            ("scheme".to_string(), run.scheme.clone()),
            ("seed".to_string(), run.seed.to_string()),
        ]);
        let channel = writer
            .add_channel(schema, TOPIC, "json", &channel_metadata)
            .map_err(err)?;
        writer
            .write_metadata(&mcap::records::Metadata {
                name: RUN_RECORD.into(),
                metadata: run.to_map(),
            })
            .map_err(err)?;
        Ok(McapLog {
            writer,
            channel,
            sequence: 0,
            path: path.to_path_buf(),
            buf: Vec::with_capacity(2048),
            signals: signals.clone(),
            samples: 0,
        })
    }

    /// Offers one sample (logged at its time `t` if the decimation keeps it).
    pub fn write(&mut self, s: &Sample) -> Result<(), SimError> {
        let k = self.samples;
        self.samples += 1;
        if !self.signals.keeps(k) {
            return Ok(());
        }
        self.buf.clear();
        let written = if self.signals.keeps_every_field() {
            serde_json::to_writer(&mut self.buf, s)
        } else {
            let v = serde_json::to_value(s).expect("serialisable");
            serde_json::to_writer(&mut self.buf, &self.signals.prune(v))
        };
        written.map_err(|e| SimError::Log {
            path: self.path.clone(),
            message: e.to_string(),
        })?;
        let ns = (s.t * 1e9).round() as u64;
        self.writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: self.channel,
                    sequence: self.sequence,
                    log_time: ns,
                    publish_time: ns,
                },
                &self.buf,
            )
            .map_err(|e| SimError::Log {
                path: self.path.clone(),
                message: e.to_string(),
            })?;
        self.sequence = self.sequence.wrapping_add(1);
        Ok(())
    }

    /// Writes the summary section and flushes.
    pub fn finish(mut self) -> Result<(), SimError> {
        self.writer.finish().map(drop).map_err(|e| SimError::Log {
            path: self.path.clone(),
            message: e.to_string(),
        })
    }
}
