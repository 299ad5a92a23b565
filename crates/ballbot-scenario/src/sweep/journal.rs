//! The rows of a sweep written so far, beside its results file
//! (`RESULTS.parquet.partial`): one JSON line per case, every number as its
//! bits, after a header naming the sweep. A sweep interrupted and started
//! again with the same files reads it back and runs only the cases it
//! lacks; a torn last line (the process killed mid-write) is dropped and
//! its case run again. Removed once the results file is whole.

use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::{self, BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::cases::{Case, Row};
use super::file::Sweep;
use super::record::Value;
use super::results::version;

/// The journal's path for the results file `output`.
pub fn path_for(output: &Path) -> PathBuf {
    let mut name = output.as_os_str().to_owned();
    name.push(".partial");
    PathBuf::from(name)
}

/// What the first line holds: rows are reused only for the same sweep.
#[derive(Serialize, Deserialize, PartialEq)]
struct Header {
    ballbot_sweep_journal: u32,
    version: String,
    sweep: String,
    base: String,
    overrides: Vec<String>,
}

impl Header {
    fn of(sweep: &Sweep) -> Self {
        Self {
            ballbot_sweep_journal: 1,
            version: version(),
            sweep: sweep.text.clone(),
            base: sweep.base.text.clone(),
            overrides: sweep.base.overrides().iter().map(|o| format!("{} = {}", o.path, o.value)).collect(),
        }
    }
}

/// A row as a line: numbers as their bits, so that every value (NaN too)
/// reads back exactly.
#[derive(Serialize, Deserialize)]
struct Line {
    case: u64,
    seed: u64,
    values: Vec<u64>,
    outcome: String,
    recorded: Vec<Cell>,
    error: Option<String>,
}

#[derive(Serialize, Deserialize)]
#[serde(untagged)]
enum Cell {
    Text(String),
    Number(Option<u64>),
}

impl Line {
    fn of(row: &Row) -> Self {
        Self {
            case: row.case.index,
            seed: row.case.seed,
            values: row.case.values.iter().map(|v| v.to_bits()).collect(),
            outcome: row.outcome.clone(),
            recorded: row
                .recorded
                .iter()
                .map(|v| match v {
                    Value::Text(s) => Cell::Text(s.clone()),
                    Value::Number(n) => Cell::Number(n.map(f64::to_bits)),
                })
                .collect(),
            error: row.error.clone(),
        }
    }

    fn row(self) -> Row {
        Row {
            case: Case {
                index: self.case,
                seed: self.seed,
                values: self.values.into_iter().map(f64::from_bits).collect(),
            },
            outcome: self.outcome,
            recorded: self
                .recorded
                .into_iter()
                .map(|c| match c {
                    Cell::Text(s) => Value::Text(s),
                    Cell::Number(n) => Value::Number(n.map(f64::from_bits)),
                })
                .collect(),
            error: self.error,
        }
    }
}

/// `rows` as the journal's lines: how rows travel from a worker to the
/// process that keeps them, every number exactly.
pub fn encode(rows: &[Row]) -> String {
    let mut text = String::new();
    for row in rows {
        // A line of numbers and strings always serialises.
        text.push_str(&serde_json::to_string(&Line::of(row)).unwrap_or_default());
        text.push('\n');
    }
    text
}

/// The rows of `text` ([`encode`]'s lines), each checked to be a case of
/// `sweep`; an error names the first line that is not.
pub fn decode(text: &str, sweep: &Sweep) -> Result<Vec<Row>, String> {
    text.lines()
        .enumerate()
        .map(|(k, line)| {
            let row = serde_json::from_str::<Line>(line).map_err(|e| format!("row {k}: {e}"))?.row();
            fits(&row, sweep).then_some(row).ok_or_else(|| format!("row {k}: not a case of this sweep"))
        })
        .collect()
}

/// Whether `row` can be a row of `sweep`.
fn fits(row: &Row, sweep: &Sweep) -> bool {
    row.case.index < sweep.cases()
        && row.case.values.len() == sweep.paths().len()
        && row.recorded.len() == sweep.record.len()
}

/// The journal open for appending.
pub struct Journal {
    file: File,
    path: PathBuf,
}

impl Journal {
    /// Opens the journal at `path` for `sweep`, with the rows it already
    /// holds by case; a journal of another sweep (or none) starts empty.
    pub fn open(path: &Path, sweep: &Sweep) -> io::Result<(Self, BTreeMap<u64, Row>)> {
        let header = Header::of(sweep);
        let mut rows = BTreeMap::new();
        let mut valid_len = None;
        if let Ok(file) = File::open(path) {
            let mut reader = BufReader::new(file);
            let mut line = String::new();
            let mut len = reader.read_line(&mut line)? as u64;
            if line.ends_with('\n') && serde_json::from_str::<Header>(&line).is_ok_and(|h| h == header) {
                loop {
                    line.clear();
                    let n = reader.read_line(&mut line)? as u64;
                    let Some(Ok(l)) = line.strip_suffix('\n').map(serde_json::from_str::<Line>) else {
                        break;
                    };
                    let row = l.row();
                    if !fits(&row, sweep) {
                        break;
                    }
                    rows.insert(row.case.index, row);
                    len += n;
                }
                valid_len = Some(len);
            }
        }
        let file = match valid_len {
            Some(len) => {
                let file = OpenOptions::new().append(true).open(path)?;
                // Drops a torn or foreign tail; appends go after what is kept.
                file.set_len(len)?;
                file
            }
            None => {
                rows.clear();
                let mut file = File::create(path)?;
                let mut text = serde_json::to_string(&header).map_err(io::Error::other)?;
                text.push('\n');
                file.write_all(text.as_bytes())?;
                file.sync_data()?;
                file
            }
        };
        Ok((Self { file, path: path.to_owned() }, rows))
    }

    /// Appends `rows` and makes them durable.
    pub fn append(&mut self, rows: &[Row]) -> io::Result<()> {
        self.file.write_all(encode(rows).as_bytes())?;
        self.file.sync_data()
    }

    /// Removes the journal (the results are whole).
    pub fn remove(self) -> io::Result<()> {
        drop(self.file);
        std::fs::remove_file(&self.path)
    }
}
