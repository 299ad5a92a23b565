//! MCAP logs that Foxglove and the standard MCAP tools open without plugins.
//!
//! Every message is JSON with a JSON Schema. Log time and publish time are
//! the simulation time in nanoseconds from the start of the run. The file
//! is written as `<path>.partial` and renamed to `<path>` only once it is
//! complete (summary and footer written), so a log at `<path>` is always a
//! valid MCAP file, also when the run ended early.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use serde_json::Value;

use crate::error::RunError;

/// The log's channels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topic {
    /// The model's state: `/ballbot/state` (`ballbot.State`) or
    /// `/cart/state` (`cart.State`).
    State,
    /// `/ballbot/control` (`ballbot.Control`).
    Control,
    /// `/ballbot/events` (`ballbot.Event`).
    Events,
    /// `/tf` (`foxglove.FrameTransform`).
    Transforms,
    /// `/scene` (`foxglove.SceneUpdate`).
    Scene,
}

impl Topic {
    /// Every topic, in channel order.
    pub const ALL: [Topic; 5] =
        [Topic::State, Topic::Control, Topic::Events, Topic::Transforms, Topic::Scene];

    /// Topic name, schema name and JSON Schema text of the channels that
    /// are the same for every model; `None` for the model's own state.
    fn common(self) -> Option<(&'static str, &'static str, &'static str)> {
        Some(match self {
            Topic::State => return None,
            Topic::Control => {
                ("/ballbot/control", "ballbot.Control", include_str!("../schemas/ballbot.Control.json"))
            }
            Topic::Events => {
                ("/ballbot/events", "ballbot.Event", include_str!("../schemas/ballbot.Event.json"))
            }
            Topic::Transforms => (
                "/tf",
                "foxglove.FrameTransform",
                include_str!("../schemas/foxglove/foxglove.FrameTransform.json"),
            ),
            Topic::Scene => (
                "/scene",
                "foxglove.SceneUpdate",
                include_str!("../schemas/foxglove/foxglove.SceneUpdate.json"),
            ),
        })
    }
}

/// An MCAP log being written.
pub struct Log {
    writer: Writer<BufWriter<File>>,
    channels: [u16; Topic::ALL.len()],
    sequence: u32,
    partial: PathBuf,
    path: PathBuf,
    bytes: Vec<u8>,
}

fn log_error(path: &Path, e: impl std::fmt::Display) -> RunError {
    RunError::Log { path: path.to_owned(), message: e.to_string() }
}

impl Log {
    /// Starts a log at `path` (written as `path.partial` until finished),
    /// with the model's state channel `(topic, schema name, JSON Schema)`
    /// and a metadata record `scenario` holding `metadata`.
    pub fn create(
        path: &Path,
        state: (&str, &str, &str),
        metadata: BTreeMap<String, String>,
    ) -> Result<Self, RunError> {
        let mut partial = path.as_os_str().to_owned();
        partial.push(".partial");
        let partial = PathBuf::from(partial);
        let file = File::create(&partial).map_err(|e| log_error(path, e))?;
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .compression_level(3)
            .compression_threads(0)
            .profile("")
            .library(concat!("ballbot-scenario ", env!("CARGO_PKG_VERSION")));
        let result = (|| {
            let mut writer = options.create(BufWriter::new(file))?;
            let mut channels = [0u16; Topic::ALL.len()];
            for (id, topic) in channels.iter_mut().zip(Topic::ALL) {
                let (topic, name, schema) = topic.common().unwrap_or(state);
                let schema_id = writer.add_schema(name, "jsonschema", schema.as_bytes())?;
                *id = writer.add_channel(schema_id, topic, "json", &BTreeMap::new())?;
            }
            writer.write_metadata(&Metadata { name: "scenario".to_owned(), metadata })?;
            Ok::<_, mcap::McapError>((writer, channels))
        })();
        match result {
            Ok((writer, channels)) => {
                Ok(Self { writer, channels, sequence: 0, partial, path: path.to_owned(), bytes: Vec::new() })
            }
            Err(e) => {
                let _ = std::fs::remove_file(&partial);
                Err(log_error(path, e))
            }
        }
    }

    /// Writes `message` on `topic` at simulation time `t` (s).
    pub fn write(&mut self, topic: Topic, t: f64, message: &Value) -> Result<(), RunError> {
        self.bytes.clear();
        serde_json::to_writer(&mut self.bytes, message).map_err(|e| log_error(&self.path, e))?;
        let ns = (t * 1e9).round() as u64;
        let channel = self.channels[Topic::ALL.iter().position(|&x| x == topic).unwrap_or(0)];
        let header =
            MessageHeader { channel_id: channel, sequence: self.sequence, log_time: ns, publish_time: ns };
        self.sequence = self.sequence.wrapping_add(1);
        self.writer.write_to_known_channel(&header, &self.bytes).map_err(|e| log_error(&self.path, e))
    }

    /// Completes the file and moves it to its final path; returns that path
    /// and its size (bytes).
    pub fn finish(mut self) -> Result<(PathBuf, u64), RunError> {
        let done = self.writer.finish().map_err(|e| log_error(&self.path, e));
        if let Err(e) = done {
            let _ = std::fs::remove_file(&self.partial);
            return Err(e);
        }
        std::fs::rename(&self.partial, &self.path).map_err(|e| log_error(&self.path, e))?;
        let size = std::fs::metadata(&self.path).map_err(|e| log_error(&self.path, e))?.len();
        Ok((self.path.clone(), size))
    }
}
