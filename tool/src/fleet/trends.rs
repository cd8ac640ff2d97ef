//! Per-vehicle trends across flights: every scalar parameter of a finding that a vehicle shows in
//! at least two flights (rotor fitness drifting, a thrust scale, a battery-sag exponent), in flight
//! order (by id), as `trends.csv` and one SVG per vehicle under `trends/` (value ± one sigma).

use super::tables::{csv_field, TrendPoint, Trends};
use crate::io;
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Panel height per series, px.
const PANEL: u32 = 170;

/// The series with at least two flights.
fn series(points: &std::collections::BTreeMap<String, Vec<TrendPoint>>) -> Vec<(&String, &Vec<TrendPoint>)> {
    points.iter().filter(|(_, p)| p.len() >= 2).collect()
}

/// Writes `trends.csv` (every point) and `trends/VEHICLE.svg` (series with two flights or more);
/// returns the files written.
pub fn write(trends: &Trends, out: &Path) -> Result<Vec<PathBuf>, String> {
    let mut csv = String::from("vehicle,series,flight,value,sigma\n");
    for (vehicle, by_series) in trends {
        for (name, points) in by_series {
            for p in points {
                let _ = writeln!(csv, "{},{name},{},{},{}", csv_field(vehicle), csv_field(&p.flight), p.value, p.sigma);
            }
        }
    }
    let csv_path = out.join("trends.csv");
    io::write_atomic(&csv_path, csv.as_bytes()).map_err(|e| e.to_string())?;
    let mut written = vec![csv_path];
    let dir = out.join("trends");
    for (vehicle, by_series) in trends {
        let shown = series(by_series);
        if shown.is_empty() {
            continue;
        }
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let path = dir.join(format!("{vehicle}.svg"));
        io::write_atomic(&path, svg(vehicle, &shown)?.as_bytes()).map_err(|e| e.to_string())?;
        written.push(path);
    }
    Ok(written)
}

/// A plotting error as text.
fn e(err: impl std::fmt::Display) -> String {
    err.to_string()
}

/// One panel per series: value ± sigma against the flight's place in the fleet.
fn svg(vehicle: &str, shown: &[(&String, &Vec<TrendPoint>)]) -> Result<String, String> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, (900, 40 + PANEL * shown.len() as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let (title, body) = root.split_vertically(40);
        title.titled(&format!("{vehicle}: findings across flights"), ("sans-serif", 20)).map_err(e)?;
        for ((name, points), area) in shown.iter().zip(body.split_evenly((shown.len(), 1))) {
            let lo = points.iter().map(|p| p.value - p.sigma.max(0.0)).fold(f64::INFINITY, f64::min);
            let hi = points.iter().map(|p| p.value + p.sigma.max(0.0)).fold(f64::NEG_INFINITY, f64::max);
            let pad = ((hi - lo).abs() * 0.1).max(1e-9 + hi.abs() * 1e-3);
            let mut chart = ChartBuilder::on(&area)
                .caption(name.as_str(), ("sans-serif", 14))
                .margin(6)
                .x_label_area_size(26)
                .y_label_area_size(70)
                .build_cartesian_2d(-0.5..points.len() as f64 - 0.5, (lo - pad)..(hi + pad))
                .map_err(e)?;
            chart.configure_mesh().x_desc("flight (in id order)").draw().map_err(e)?;
            let xy: Vec<(f64, f64)> = points.iter().enumerate().map(|(i, p)| (i as f64, p.value)).collect();
            chart.draw_series(LineSeries::new(xy.iter().copied(), BLUE)).map_err(e)?;
            chart.draw_series(xy.iter().map(|&(x, y)| Circle::new((x, y), 3, BLUE.filled()))).map_err(e)?;
            chart
                .draw_series(points.iter().enumerate().filter(|(_, p)| p.sigma.is_finite()).map(|(i, p)| {
                    PathElement::new(vec![(i as f64, p.value - p.sigma), (i as f64, p.value + p.sigma)], BLUE)
                }))
                .map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    Ok(text)
}
