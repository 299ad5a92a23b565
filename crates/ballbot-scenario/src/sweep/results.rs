//! A sweep's results file: one row per case (`case`, `seed`, a column per
//! swept path named by the path, one per recorded quantity, and `error`
//! for a case that could not run), as Parquet (the sweep file, the base
//! scenario and the versions in its key-value metadata) or CSV. Written
//! to a temporary file beside the output and renamed over it, so that a
//! results file is either whole or absent.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, Write};
use std::path::Path;
use std::sync::Arc;

use parquet::basic::{Compression, ConvertedType, LogicalType, Repetition, Type as Physical, ZstdLevel};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, SerializedFileReader};
use parquet::file::writer::SerializedFileWriter;
use parquet::format::KeyValue;
use parquet::record::Field;
use parquet::schema::types::Type;

use super::cases::Row;
use super::file::Sweep;
use super::record::Value;

/// A results file's format, from its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.parquet`.
    Parquet,
    /// `.csv`.
    Csv,
}

impl Format {
    /// The format `path`'s extension names, or an error listing them.
    pub fn of(path: &Path) -> Result<Self, String> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("parquet") => Ok(Self::Parquet),
            Some("csv") => Ok(Self::Csv),
            _ => Err("unknown results format: expected a file ending in .parquet or .csv".to_owned()),
        }
    }
}

/// Rows per Parquet row group.
const ROW_GROUP: usize = 1 << 16;

/// The metadata keys a results file carries.
pub mod keys {
    /// The sweep file's text.
    pub const SWEEP: &str = "ballbot.sweep";
    /// The base scenario's text.
    pub const BASE: &str = "ballbot.base";
    /// The base scenario's overrides, as `path = value` lines.
    pub const BASE_OVERRIDES: &str = "ballbot.base_overrides";
    /// The versions that wrote it (`ballbot-scenario 0.1.0`).
    pub const VERSION: &str = "ballbot.version";
    /// The grid's axes as JSON: `[{"path": ..., "values": [...]}]`.
    pub const AXES: &str = "ballbot.axes";
    /// The drawn paths as JSON.
    pub const DRAWS: &str = "ballbot.draws";
}

/// The version string of the crates that run sweeps.
pub fn version() -> String {
    format!("ballbot-scenario {}", env!("CARGO_PKG_VERSION"))
}

/// The key-value metadata of `sweep`'s results.
pub fn metadata(sweep: &Sweep) -> Vec<(String, String)> {
    let axes: Vec<serde_json::Value> =
        sweep.axes.iter().map(|a| serde_json::json!({ "path": a.path, "values": a.values })).collect();
    let draws: Vec<&str> = sweep.draws.iter().map(|d| d.path.as_str()).collect();
    let overrides: Vec<String> =
        sweep.base.overrides().iter().map(|o| format!("{} = {}", o.path, o.value)).collect();
    vec![
        (keys::SWEEP.into(), sweep.text.clone()),
        (keys::BASE.into(), sweep.base.text.clone()),
        (keys::BASE_OVERRIDES.into(), overrides.join("\n")),
        (keys::VERSION.into(), version()),
        (keys::AXES.into(), serde_json::Value::from(axes).to_string()),
        (keys::DRAWS.into(), serde_json::to_string(&draws).unwrap_or_default()),
    ]
}

/// The column names of `sweep`'s results, in order.
pub fn columns(sweep: &Sweep) -> Vec<String> {
    ["case", "seed"]
        .into_iter()
        .map(str::to_owned)
        .chain(sweep.paths().into_iter().map(str::to_owned))
        .chain(sweep.record.iter().map(|q| q.name().to_owned()))
        .chain(std::iter::once("error".to_owned()))
        .collect()
}

/// Writes `rows` (in case order) of `sweep` to `path` in `format`,
/// replacing what is there only once the file is whole.
pub fn write(path: &Path, sweep: &Sweep, rows: &[Row], format: Format) -> io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let mut tmp = tempfile::Builder::new().prefix(".ballbot-sweep-").suffix(".tmp").tempfile_in(dir)?;
    match format {
        Format::Parquet => write_parquet(tmp.as_file_mut(), sweep, rows)?,
        Format::Csv => write_csv(tmp.as_file_mut(), sweep, rows)?,
    }
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

fn other(e: impl std::fmt::Display) -> io::Error {
    io::Error::other(e.to_string())
}

fn column(name: &str, physical: Physical, repetition: Repetition, text: bool) -> Arc<Type> {
    let mut b = Type::primitive_type_builder(name, physical).with_repetition(repetition);
    if text {
        b = b.with_logical_type(Some(LogicalType::String)).with_converted_type(ConvertedType::UTF8);
    }
    Arc::new(b.build().expect("a valid column type"))
}

fn write_parquet(file: &mut File, sweep: &Sweep, rows: &[Row]) -> io::Result<()> {
    let names = columns(sweep);
    let paths = sweep.paths().len();
    let mut fields = vec![
        column(&names[0], Physical::INT64, Repetition::REQUIRED, false),
        column(&names[1], Physical::INT64, Repetition::REQUIRED, false),
    ];
    fields
        .extend(names[2..2 + paths].iter().map(|n| column(n, Physical::DOUBLE, Repetition::REQUIRED, false)));
    for (q, n) in sweep.record.iter().zip(&names[2 + paths..]) {
        fields.push(match q.is_text() {
            true => column(n, Physical::BYTE_ARRAY, Repetition::REQUIRED, true),
            false => column(n, Physical::DOUBLE, Repetition::OPTIONAL, false),
        });
    }
    fields.push(column("error", Physical::BYTE_ARRAY, Repetition::OPTIONAL, true));
    let schema = Arc::new(Type::group_type_builder("sweep").with_fields(fields).build().map_err(other)?);
    let kv = metadata(sweep).into_iter().map(|(k, v)| KeyValue::new(k, v)).collect();
    let props = WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::default()))
        .set_key_value_metadata(Some(kv))
        .set_created_by(format!("ballbot sweep ({})", version()))
        .build();
    let mut writer = SerializedFileWriter::new(file, schema, Arc::new(props)).map_err(other)?;
    for group in rows.chunks(ROW_GROUP) {
        let mut rg = writer.next_row_group().map_err(other)?;
        let mut k = 0;
        while let Some(mut col) = rg.next_column().map_err(other)? {
            match k {
                0 | 1 => {
                    let v: Vec<i64> = group
                        .iter()
                        .map(|r| if k == 0 { r.case.index } else { r.case.seed } as i64)
                        .collect();
                    col.typed::<Int64Type>().write_batch(&v, None, None).map_err(other)?;
                }
                _ if k < 2 + paths => {
                    let v: Vec<f64> = group.iter().map(|r| r.case.values[k - 2]).collect();
                    col.typed::<DoubleType>().write_batch(&v, None, None).map_err(other)?;
                }
                _ if k < names.len() - 1 => {
                    let q = k - 2 - paths;
                    if sweep.record[q].is_text() {
                        let v: Vec<ByteArray> = group.iter().map(|r| text(&r.recorded[q]).into()).collect();
                        col.typed::<ByteArrayType>().write_batch(&v, None, None).map_err(other)?;
                    } else {
                        let cells: Vec<Option<f64>> = group.iter().map(|r| number(&r.recorded[q])).collect();
                        let levels: Vec<i16> = cells.iter().map(|c| i16::from(c.is_some())).collect();
                        let v: Vec<f64> = cells.into_iter().flatten().collect();
                        col.typed::<DoubleType>().write_batch(&v, Some(&levels), None).map_err(other)?;
                    }
                }
                _ => {
                    let levels: Vec<i16> = group.iter().map(|r| i16::from(r.error.is_some())).collect();
                    let v: Vec<ByteArray> =
                        group.iter().filter_map(|r| r.error.as_deref().map(ByteArray::from)).collect();
                    col.typed::<ByteArrayType>().write_batch(&v, Some(&levels), None).map_err(other)?;
                }
            }
            col.close().map_err(other)?;
            k += 1;
        }
        rg.close().map_err(other)?;
    }
    writer.close().map_err(other)?;
    Ok(())
}

fn text(v: &Value) -> &str {
    match v {
        Value::Text(s) => s,
        Value::Number(_) => "",
    }
}

fn number(v: &Value) -> Option<f64> {
    match v {
        Value::Number(n) => *n,
        Value::Text(_) => None,
    }
}

fn write_csv(file: &mut File, sweep: &Sweep, rows: &[Row]) -> io::Result<()> {
    let mut w = csv::Writer::from_writer(io::BufWriter::new(file));
    w.write_record(columns(sweep)).map_err(other)?;
    for r in rows {
        let mut record: Vec<String> = vec![r.case.index.to_string(), r.case.seed.to_string()];
        record.extend(r.case.values.iter().map(f64::to_string));
        record.extend(r.recorded.iter().map(|v| match v {
            Value::Text(s) => s.clone(),
            Value::Number(Some(x)) => x.to_string(),
            Value::Number(None) => String::new(),
        }));
        record.push(r.error.clone().unwrap_or_default());
        w.write_record(&record).map_err(other)?;
    }
    w.into_inner().map_err(other)?.flush()
}

/// A cell of a results file read back.
#[derive(Clone, Debug, PartialEq)]
pub enum Cell {
    /// A whole number (`case`, `seed`).
    Integer(i64),
    /// A number.
    Number(f64),
    /// Text.
    Text(String),
    /// No value.
    Null,
}

impl Cell {
    /// The cell as a number, if it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Self::Integer(i) => Some(i as f64),
            Self::Number(x) => Some(x),
            _ => None,
        }
    }
}

/// A Parquet results file read back: its metadata, columns and rows.
#[derive(Clone, Debug)]
pub struct Results {
    /// The key-value metadata.
    pub metadata: BTreeMap<String, String>,
    /// The column names.
    pub columns: Vec<String>,
    /// The rows, each a cell per column.
    pub rows: Vec<Vec<Cell>>,
}

impl Results {
    /// The Parquet results file at `path`; an error naming the problem if
    /// it is none.
    pub fn read(path: &Path) -> Result<Self, String> {
        let file = File::open(path).map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        let reader = SerializedFileReader::new(file)
            .map_err(|e| format!("{} is not a Parquet file: {e}", path.display()))?;
        let meta = reader.metadata().file_metadata();
        let metadata: BTreeMap<String, String> = meta
            .key_value_metadata()
            .into_iter()
            .flatten()
            .filter_map(|kv| Some((kv.key.clone(), kv.value.clone()?)))
            .collect();
        if !metadata.contains_key(keys::SWEEP) {
            return Err(format!(
                "{}: a Parquet file, but not the results of a ballbot sweep",
                path.display()
            ));
        }
        let columns: Vec<String> =
            meta.schema_descr().columns().iter().map(|c| c.name().to_owned()).collect();
        let mut rows = Vec::new();
        let iter = reader.get_row_iter(None).map_err(|e| format!("{}: {e}", path.display()))?;
        for row in iter {
            let row = row.map_err(|e| format!("{}: {e}", path.display()))?;
            let cells = row
                .get_column_iter()
                .map(|(_, field)| match field {
                    Field::Long(i) => Cell::Integer(*i),
                    Field::Double(x) => Cell::Number(*x),
                    Field::Str(s) => Cell::Text(s.clone()),
                    _ => Cell::Null,
                })
                .collect();
            rows.push(cells);
        }
        Ok(Self { metadata, columns, rows })
    }

    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c == name)
    }
}
