//! The fleet's summary tables, built from the per-flight folders one flight at a time:
//!
//! * `flights.csv`: one row per flight (vehicle, recording, status, verdict, findings);
//! * `findings.csv` and `findings.parquet`: one row per flight × finding: flight, vehicle, effect,
//!   parameters and their one-sigma uncertainties (JSON objects, the report's names and units),
//!   the windows where it is significant (s, JSON, `null` for throughout), explains, summary;
//! * `discovered.csv`: one row per flight × `discovered` entry (structure outside the catalogue,
//!   never a finding): flight, vehicle, channel, terms (JSON: feature, coefficient, uncertainty),
//!   windows, explains, held-out rms before and after, what it resembles;
//! * `errors.csv`: one row per flight that could not be diagnosed, with the message.
//!
//! The Parquet file is written in row groups of [`ROW_GROUP`] findings, so memory stays bounded.

use super::discover::FlightSource;
use super::run::flight_dir;
use crate::report::{Discovered, Finding, Param, Report, Verdict};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::parser::parse_message_type;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Findings per Parquet row group.
pub const ROW_GROUP: usize = 4096;

/// The Parquet schema of `findings.parquet`.
const SCHEMA: &str = "message finding {
    REQUIRED BYTE_ARRAY flight (UTF8);
    REQUIRED BYTE_ARRAY vehicle (UTF8);
    REQUIRED BYTE_ARRAY effect (UTF8);
    REQUIRED BYTE_ARRAY parameters (UTF8);
    REQUIRED BYTE_ARRAY uncertainty (UTF8);
    REQUIRED BYTE_ARRAY windows (UTF8);
    REQUIRED DOUBLE explains;
    REQUIRED BYTE_ARRAY summary (UTF8);
}";

/// One finding row.
#[derive(Clone, Debug, PartialEq)]
pub struct FindingRow {
    /// Flight id.
    pub flight: String,
    /// Vehicle.
    pub vehicle: String,
    /// Effect id.
    pub effect: String,
    /// Parameters as a JSON object.
    pub parameters: String,
    /// Uncertainties as a JSON object.
    pub uncertainty: String,
    /// Windows as JSON (`null`: throughout).
    pub windows: String,
    /// Explained fraction of the held-out residual variance.
    pub explains: f64,
    /// The report's sentence.
    pub summary: String,
}

/// One point of a per-vehicle trend: a scalar parameter of a finding in one flight.
#[derive(Clone, Debug, PartialEq)]
pub struct TrendPoint {
    /// Flight id (the order of the trend).
    pub flight: String,
    /// Value.
    pub value: f64,
    /// One-sigma uncertainty.
    pub sigma: f64,
}

/// Per vehicle, per series (`effect.parameter` or `effect.parameter[i]`), its points in flight order.
pub type Trends = BTreeMap<String, BTreeMap<String, Vec<TrendPoint>>>;

/// What the tables hold.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TableSummary {
    /// Flights with a report.
    pub reports: usize,
    /// Findings over all flights.
    pub findings: usize,
    /// `discovered` entries over all flights.
    pub discovered: usize,
    /// Flights with an error.
    pub errors: usize,
    /// The trend series, for the plots.
    pub trends: Trends,
}

/// A CSV field, quoted when it holds a comma, a quote or a line break (RFC 4180).
pub(crate) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

fn csv_line(w: &mut impl Write, fields: &[&str]) -> std::io::Result<()> {
    let line: Vec<String> = fields.iter().map(|f| csv_field(f)).collect();
    writeln!(w, "{}", line.join(","))
}

fn json_of(map: &BTreeMap<String, Param>) -> String {
    serde_json::to_string(map).unwrap_or_else(|_| "{}".into())
}

/// The rows of one report.
fn rows(f: &FlightSource, r: &Report) -> Vec<FindingRow> {
    r.findings
        .iter()
        .map(|x: &Finding| FindingRow {
            flight: f.id.clone(),
            vehicle: f.vehicle.clone(),
            effect: x.effect.clone(),
            parameters: json_of(&x.parameters),
            uncertainty: json_of(&x.uncertainty),
            windows: serde_json::to_string(&x.windows).unwrap_or_else(|_| "null".into()),
            explains: x.explains,
            summary: x.summary.clone(),
        })
        .collect()
}

/// The `discovered.csv` fields of one entry of a report.
fn discovered_fields(f: &FlightSource, d: &Discovered) -> [String; 9] {
    [
        f.id.clone(),
        f.vehicle.clone(),
        d.channel.clone(),
        serde_json::to_string(&d.terms).unwrap_or_else(|_| "[]".into()),
        serde_json::to_string(&d.windows).unwrap_or_else(|_| "null".into()),
        format!("{:.4}", d.explains),
        format!("{}", d.rms_before),
        format!("{}", d.rms_after),
        d.interpretation.clone(),
    ]
}

/// Adds the scalar parameters of a report's findings to the trends.
fn add_trends(trends: &mut Trends, f: &FlightSource, r: &Report) {
    for x in &r.findings {
        for (name, p) in &x.parameters {
            let sigma = x.uncertainty.get(name);
            let values: Vec<(String, f64, f64)> = match (p, sigma) {
                (Param::Number(v), s) => {
                    vec![(
                        format!("{}.{name}", x.effect),
                        *v,
                        if let Some(Param::Number(s)) = s { *s } else { f64::NAN },
                    )]
                }
                (Param::Array(v), s) => v
                    .iter()
                    .enumerate()
                    .map(|(i, v)| {
                        let s = if let Some(Param::Array(s)) = s {
                            s.get(i).copied().unwrap_or(f64::NAN)
                        } else {
                            f64::NAN
                        };
                        (format!("{}.{name}[{}]", x.effect, i + 1), *v, s)
                    })
                    .collect(),
            };
            for (series, value, sigma) in values {
                trends.entry(f.vehicle.clone()).or_default().entry(series).or_default().push(TrendPoint {
                    flight: f.id.clone(),
                    value,
                    sigma,
                });
            }
        }
    }
}

/// A Parquet writer of finding rows, one row group per [`ROW_GROUP`] rows.
struct ParquetFindings {
    writer: SerializedFileWriter<File>,
    pending: Vec<FindingRow>,
}

impl ParquetFindings {
    fn create(path: &Path) -> Result<Self, String> {
        let err = |e: parquet::errors::ParquetError| format!("{}: {e}", path.display());
        let schema = Arc::new(parse_message_type(SCHEMA).map_err(err)?);
        let file = File::create(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let writer =
            SerializedFileWriter::new(file, schema, Arc::new(WriterProperties::builder().build())).map_err(err)?;
        Ok(Self { writer, pending: Vec::new() })
    }

    fn push(&mut self, row: FindingRow) -> Result<(), parquet::errors::ParquetError> {
        self.pending.push(row);
        if self.pending.len() >= ROW_GROUP {
            self.flush()?;
        }
        Ok(())
    }

    fn flush(&mut self) -> Result<(), parquet::errors::ParquetError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let rows = std::mem::take(&mut self.pending);
        let text =
            |f: fn(&FindingRow) -> &str| -> Vec<ByteArray> { rows.iter().map(|r| ByteArray::from(f(r))).collect() };
        let columns: [Vec<ByteArray>; 6] = [
            text(|r| &r.flight),
            text(|r| &r.vehicle),
            text(|r| &r.effect),
            text(|r| &r.parameters),
            text(|r| &r.uncertainty),
            text(|r| &r.windows),
        ];
        let explains: Vec<f64> = rows.iter().map(|r| r.explains).collect();
        let summary = text(|r| &r.summary);
        let mut group = self.writer.next_row_group()?;
        let mut index = 0;
        while let Some(mut col) = group.next_column()? {
            match index {
                0..=5 => {
                    col.typed::<ByteArrayType>().write_batch(&columns[index], None, None)?;
                }
                6 => {
                    col.typed::<DoubleType>().write_batch(&explains, None, None)?;
                }
                _ => {
                    col.typed::<ByteArrayType>().write_batch(&summary, None, None)?;
                }
            }
            col.close()?;
            index += 1;
        }
        group.close()?;
        Ok(())
    }

    fn finish(mut self) -> Result<(), parquet::errors::ParquetError> {
        self.flush()?;
        self.writer.close().map(drop)
    }
}

/// A file written under a temporary name and renamed into place when complete.
struct Pending {
    temp: PathBuf,
    path: PathBuf,
}

impl Pending {
    fn new(path: PathBuf) -> Self {
        let name = path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        Self { temp: path.with_file_name(format!(".{name}.tmp-{}", std::process::id())), path }
    }

    fn commit(self) -> Result<(), String> {
        std::fs::rename(&self.temp, &self.path).map_err(|e| format!("{}: {e}", self.path.display()))
    }
}

/// Writes the tables into `out` from the flights' folders, reading one report at a time. Every
/// table is written under a temporary name and renamed when complete (removed on failure).
pub fn write(flights: &[FlightSource], out: &Path) -> Result<TableSummary, String> {
    let files = ["flights.csv", "findings.csv", "errors.csv", "findings.parquet", "discovered.csv"]
        .map(|n| Pending::new(out.join(n)));
    let result = write_into(flights, out, &files);
    match result {
        Ok(summary) => {
            for f in files {
                f.commit()?;
            }
            Ok(summary)
        }
        Err(e) => {
            for f in &files {
                let _ = std::fs::remove_file(&f.temp);
            }
            Err(e)
        }
    }
}

fn write_into(flights: &[FlightSource], out: &Path, files: &[Pending; 5]) -> Result<TableSummary, String> {
    let create = |p: &Pending| -> Result<BufWriter<File>, String> {
        File::create(&p.temp).map(BufWriter::new).map_err(|e| format!("{}: {e}", p.path.display()))
    };
    let io_err = |e: std::io::Error| format!("{}: {e}", out.display());
    let pq_err = |e: parquet::errors::ParquetError| format!("{}: {e}", files[3].path.display());
    let (mut fl, mut fi, mut er) = (create(&files[0])?, create(&files[1])?, create(&files[2])?);
    let mut di = create(&files[4])?;
    let mut pq = ParquetFindings::create(&files[3].temp)?;
    csv_line(&mut fl, &["flight", "vehicle", "recording", "status", "verdict", "findings"]).map_err(io_err)?;
    csv_line(&mut fi, &["flight", "vehicle", "effect", "parameters", "uncertainty", "windows", "explains", "summary"])
        .map_err(io_err)?;
    csv_line(&mut er, &["flight", "vehicle", "recording", "error"]).map_err(io_err)?;
    let discovered_header =
        ["flight", "vehicle", "channel", "terms", "windows", "explains", "rms_before", "rms_after", "resembles"];
    csv_line(&mut di, &discovered_header).map_err(io_err)?;
    let mut summary = TableSummary::default();
    for f in flights {
        let dir = flight_dir(out, &f.id);
        let recording = f.recording.display().to_string();
        let report = dir.join("report.json");
        if report.is_file() {
            let r = Report::read(&report).map_err(|e| e.to_string())?;
            let verdict = match r.verdict {
                Verdict::Consistent => "consistent",
                Verdict::Mismatch => "mismatch",
            };
            let n = r.findings.len().to_string();
            csv_line(&mut fl, &[&f.id, &f.vehicle, &recording, "diagnosed", verdict, &n]).map_err(io_err)?;
            for row in rows(f, &r) {
                let explains = format!("{:.4}", row.explains);
                csv_line(
                    &mut fi,
                    &[
                        &row.flight,
                        &row.vehicle,
                        &row.effect,
                        &row.parameters,
                        &row.uncertainty,
                        &row.windows,
                        &explains,
                        &row.summary,
                    ],
                )
                .map_err(io_err)?;
                pq.push(row).map_err(pq_err)?;
                summary.findings += 1;
            }
            for d in &r.discovered {
                let fields = discovered_fields(f, d);
                csv_line(&mut di, &fields.each_ref().map(String::as_str)).map_err(io_err)?;
                summary.discovered += 1;
            }
            add_trends(&mut summary.trends, f, &r);
            summary.reports += 1;
        } else {
            let error = std::fs::read_to_string(dir.join("error.txt"))
                .map_or_else(|_| "not diagnosed (interrupted run?)".to_string(), |s| s.trim().to_string());
            csv_line(&mut fl, &[&f.id, &f.vehicle, &recording, "error", "", ""]).map_err(io_err)?;
            csv_line(&mut er, &[&f.id, &f.vehicle, &recording, &error]).map_err(io_err)?;
            summary.errors += 1;
        }
    }
    pq.finish().map_err(pq_err)?;
    for mut w in [fl, fi, er, di] {
        w.flush().map_err(io_err)?;
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_fields_are_quoted_only_when_needed() {
        assert_eq!(csv_field("plain"), "plain");
        assert_eq!(csv_field("a,b"), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\""), "\"say \"\"hi\"\"\"");
    }
}
