//! Plots of a [`Diagnosis`] as SVG text (plotters' SVG backend), for `rotormix diagnose --out` and
//! the HTML report:
//!
//! 1. [`residuals`]: the residual of every channel over time, nominal model (before) and corrected
//!    model (after), thin raw traces under a 0.3 s moving average, located windows shaded;
//! 2. [`finding`]: for one finding, the residual against the effect's own regressor (e.g. `acc_x`
//!    against body velocity x), before and after, as a thinned scatter with binned means;
//! 3. [`resimulation`]: the diagnosis' open-loop re-simulation ([`crate::sim::resimulate`]) over a
//!    few of its windows with the nominal and the corrected model against the recorded states.
//!
//! Long series are reduced before drawing (min/max envelopes, even thinning) so that a 10-minute
//! recording still gives SVGs of a few hundred kB.

use super::{Channel, Diagnosis};
use crate::model::VehicleModel;
use crate::physics::effects::EffectKind;
use crate::recording::Recording;
use crate::sim::{resimulate, ResimOptions, Resimulated};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::error::Error;

/// What a plot shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlotKind {
    /// Residuals over time, before and after.
    Residuals,
    /// The residual against the regressor of finding `n` (index into `Diagnosis::findings`).
    Finding(usize),
    /// Re-simulation over short windows.
    Resimulation,
}

/// One plot: SVG text and what it is.
#[derive(Clone, Debug, PartialEq)]
pub struct Plot {
    /// What it shows.
    pub kind: PlotKind,
    /// File name to write it under, e.g. `residuals.svg`.
    pub file: String,
    /// Title.
    pub title: String,
    /// One or two sentences on how to read it.
    pub caption: String,
    /// The SVG document.
    pub svg: String,
}

type Drawn = Result<(), Box<dyn Error>>;

const BEFORE: RGBColor = RGBColor(31, 119, 180);
const AFTER: RGBColor = RGBColor(230, 110, 0);
const RECORDED: RGBColor = RGBColor(30, 30, 30);
const SHADE: RGBColor = RGBColor(214, 39, 40);

/// Every plot of `d`: residuals, one per finding, and the re-simulation when the diagnosis
/// re-simulated. `rec` and `nominal` are the recording and model the diagnosis ran on. A plot that
/// cannot be drawn is left out and its error returned beside the others.
pub fn all(d: &Diagnosis, rec: &Recording, nominal: &VehicleModel) -> (Vec<Plot>, Vec<String>) {
    let mut plots = Vec::new();
    let mut errors = Vec::new();
    let mut keep = |r: Result<Option<Plot>, String>| match r {
        Ok(Some(p)) => plots.push(p),
        Ok(None) => {}
        Err(e) => errors.push(e),
    };
    keep(residuals(d).map(Some));
    for i in 0..d.findings.len() {
        keep(finding(d, i));
    }
    keep(resimulation(d, rec, nominal));
    (plots, errors)
}

fn svg_of(size: (u32, u32), draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Drawn) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        draw(&root).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Plot 1: residual per channel over time, before and after, located windows shaded.
pub fn residuals(d: &Diagnosis) -> Result<Plot, String> {
    let s = &d.series;
    let svg = svg_of((1000, 6 * 170 + 40), |root| {
        let root =
            root.titled("Residual per channel: nominal (before) and corrected model (after)", ("sans-serif", 18))?;
        let (strip, root) = root.split_vertically(24);
        legend(
            &strip,
            &[
                ("before (nominal)", Key::Line(BEFORE)),
                ("after (corrected)", Key::Line(AFTER)),
                ("located departure", Key::Band(SHADE)),
            ],
        )?;
        let t0 = s.t.first().copied().unwrap_or(0.0);
        let t1 = s.t.last().copied().unwrap_or(1.0).max(t0 + 1e-6);
        for (c, area) in root.split_evenly((6, 1)).iter().enumerate() {
            let ch = Channel::ALL[c];
            let (lo, hi) = robust_range([&s.before[c][..], &s.after[c][..]], 0.002);
            let mut chart = ChartBuilder::on(area)
                .margin_left(8)
                .margin_right(16)
                .margin_top(6)
                .x_label_area_size(if c == 5 { 32 } else { 18 })
                .y_label_area_size(70)
                .build_cartesian_2d(t0..t1, lo..hi)?;
            chart
                .configure_mesh()
                .light_line_style(WHITE.mix(0.0))
                .x_desc(if c == 5 { "t [s]" } else { "" })
                .y_desc(format!("{} [{}]", ch.name(), ch.unit()))
                .label_style(("sans-serif", 12))
                .draw()?;
            for w in &d.located.windows[c] {
                chart
                    .draw_series(std::iter::once(Rectangle::new([(w[0], lo), (w[1], hi)], SHADE.mix(0.13).filled())))?;
            }
            let clamp = |y: f64| y.clamp(lo, hi);
            for (y, color) in [(&s.before[c], BEFORE), (&s.after[c], AFTER)] {
                for run in finite_runs(&envelope(&s.t, y, 700)) {
                    chart.draw_series(LineSeries::new(run.into_iter().map(|(x, y)| (x, clamp(y))), color.mix(0.25)))?;
                }
                let smooth = moving_average(&s.t, y, 0.3);
                for run in finite_runs(&thin(&s.t, &smooth, 900)) {
                    chart.draw_series(LineSeries::new(
                        run.into_iter().map(|(x, y)| (x, clamp(y))),
                        color.stroke_width(2),
                    ))?;
                }
            }
        }
        Ok(())
    })?;
    Ok(Plot {
        kind: PlotKind::Residuals,
        file: "residuals.svg".into(),
        title: "Residuals over time".into(),
        caption: "Measured minus predicted specific force and angular acceleration, per channel. Thin lines: raw \
                  residual (min/max envelope); thick lines: 0.3 s moving average. Blue: nominal model; orange: \
                  corrected model. Shaded: where the nominal residual departs from its noise floor."
            .into(),
        svg,
    })
}

/// The (channel, regressor) pairs that show an effect's signature, in order of preference.
pub fn signature(kind: EffectKind) -> &'static [(Channel, &'static str)] {
    use Channel::*;
    use EffectKind as K;
    match kind {
        K::RotorDrag | K::BodyDrag => {
            &[(AccX, "body velocity x"), (AccY, "body velocity y"), (AccZ, "body velocity z")]
        }
        K::DragTorqueCurve => &[(DwZ, "thrust level")],
        K::ThrustCurve | K::Mass => &[(AccZ, "thrust level")],
        K::MotorAsymmetry | K::MotorDelay => &[(AccZ, "sign of the thrust change")],
        K::RotorInertia => &[(DwZ, "sign of the thrust change")],
        K::RotorFitness | K::ComOffset => &[(DwX, "thrust level"), (DwY, "thrust level"), (DwZ, "thrust level")],
        K::RotorFault => &[(DwX, "time"), (DwY, "time"), (AccZ, "time")],
        K::BatterySag => &[(AccZ, "battery voltage")],
        K::GroundEffect => &[(AccZ, "1/height²")],
        K::ExternalForce | K::AccBias => &[(AccX, "time"), (AccY, "time"), (AccZ, "time")],
        K::GyroBias => &[(DwX, "time"), (DwY, "time"), (DwZ, "time")],
        K::RotorMoment => &[(DwX, "body velocity y"), (DwY, "body velocity x")],
        // Its residual follows the commanded torque, which is not a regressor of the series: the
        // panels use what the locate stage found.
        K::Inertia => &[],
        // Never a finding (the report's `discovered` list has its own terms).
        K::Discovered => &[],
    }
}

/// The panels of finding `i`'s plot: its channels (at most three) each against the effect's
/// regressor for that channel, else the regressor the locate stage found the channel follows, else
/// time. Only regressors the series carries are used.
pub fn finding_panels(d: &Diagnosis, i: usize) -> Vec<(Channel, &'static str)> {
    let f = &d.findings[i];
    let has = |name: &str| d.series.regressors.iter().any(|(n, _)| *n == name);
    let sig = signature(f.effect.kind());
    let mut out = Vec::new();
    for &c in &f.channels {
        let r = sig
            .iter()
            .find(|(sc, r)| *sc == c && has(r))
            .map(|(_, r)| *r)
            .or_else(|| d.located.structure.iter().find(|s| s.channel == c && has(s.regressor)).map(|s| s.regressor))
            .or_else(|| sig.iter().find(|(_, r)| has(r)).map(|(_, r)| *r))
            .unwrap_or("time");
        out.push((c, r));
    }
    out.truncate(3);
    out
}

/// Plot 2 for finding `i`: the residual against the effect's own regressor, before and after.
/// `None` when the finding has no channel to show.
pub fn finding(d: &Diagnosis, i: usize) -> Result<Option<Plot>, String> {
    let panels = finding_panels(d, i);
    if panels.is_empty() {
        return Ok(None);
    }
    let f = &d.findings[i];
    let s = &d.series;
    let id = f.effect.id();
    let width = 430 * panels.len() as u32;
    let svg = svg_of((width.max(560), 400), |root| {
        let root = root.titled(&format!("{id}: residual against its regressor"), ("sans-serif", 18))?;
        let (strip, root) = root.split_vertically(24);
        legend(
            &strip,
            &[
                ("before (nominal): rows", Key::Dot(BEFORE)),
                ("binned mean", Key::Line(BEFORE)),
                ("after (corrected): rows", Key::Dot(AFTER)),
                ("binned mean", Key::Line(AFTER)),
            ],
        )?;
        for (area, &(c, reg)) in root.split_evenly((1, panels.len())).iter().zip(&panels) {
            let x: &[f64] = if reg == "time" {
                &s.t
            } else {
                s.regressors.iter().find(|(n, _)| *n == reg).map(|(_, v)| &v[..]).unwrap_or(&s.t)
            };
            let (b, a) = (&s.before[c as usize], &s.after[c as usize]);
            let rows: Vec<usize> = (0..x.len().min(b.len()).min(a.len()))
                .filter(|&k| x[k].is_finite() && b[k].is_finite() && a[k].is_finite())
                .collect();
            let xs: Vec<f64> = rows.iter().map(|&k| x[k]).collect();
            let (x0, x1) = robust_range([&xs[..], &[]], 0.005);
            let bs: Vec<f64> = rows.iter().map(|&k| b[k]).collect();
            let as_: Vec<f64> = rows.iter().map(|&k| a[k]).collect();
            let (lo, hi) = robust_range([&bs[..], &as_[..]], 0.005);
            let mut chart = ChartBuilder::on(area)
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(64)
                .build_cartesian_2d(x0..x1, lo..hi)?;
            chart
                .configure_mesh()
                .light_line_style(WHITE.mix(0.0))
                .x_desc(reg)
                .y_desc(format!("{} [{}]", c.name(), c.unit()))
                .label_style(("sans-serif", 12))
                .draw()?;
            let step = (rows.len() / 1200).max(1);
            let inside = |x: f64, y: f64| (x0..=x1).contains(&x) && (lo..=hi).contains(&y);
            for (ys, color) in [(&bs, BEFORE), (&as_, AFTER)] {
                chart.draw_series(
                    (0..rows.len())
                        .step_by(step)
                        .filter(|&j| inside(xs[j], ys[j]))
                        .map(|j| Circle::new((xs[j], ys[j]), 1, color.mix(0.35).filled())),
                )?;
            }
            for (ys, color) in [(&bs, BEFORE), (&as_, AFTER)] {
                let means = binned_means(&xs, ys, x0, x1, 24);
                let clamp = |y: f64| y.clamp(lo, hi);
                chart.draw_series(LineSeries::new(means.iter().map(|&(x, y)| (x, clamp(y))), color.stroke_width(3)))?;
            }
        }
        Ok(())
    })?;
    let list: Vec<String> = panels.iter().map(|(c, r)| format!("{} against {r}", c.name())).collect();
    Ok(Some(Plot {
        kind: PlotKind::Finding(i),
        file: format!("finding{}_{id}.svg", i + 1),
        title: format!("Finding {}: {id}", i + 1),
        caption: format!(
            "{}. Dots: rows (thinned); lines: mean residual per bin of the regressor. Blue: nominal model; orange: \
             corrected model. A trend in blue that the orange removes is the effect's signature.",
            list.join("; ")
        ),
        svg,
    }))
}

/// Plot 3: the re-simulation with nominal and corrected model against the recorded states, over
/// three of the diagnosis's re-simulation windows (ranked by the nominal model's error: the worst,
/// the upper quartile and the median). `None` when the diagnosis did not re-simulate.
pub fn resimulation(d: &Diagnosis, rec: &Recording, nominal: &VehicleModel) -> Result<Option<Plot>, String> {
    let Some(rs) = &d.resim else { return Ok(None) };
    if rs.windows.is_empty() {
        return Ok(None);
    }
    let has_vel = rec.vel.as_ref().is_some_and(|v| v[0].iter().all(|x| x.is_finite()));
    let err = |w: &super::resim::ResimWindow| if has_vel { w.nominal.velocity } else { w.nominal.rate };
    let mut order: Vec<usize> = (0..rs.windows.len()).filter(|&k| err(&rs.windows[k]).is_finite()).collect();
    order.sort_by(|&a, &b| err(&rs.windows[b]).total_cmp(&err(&rs.windows[a])));
    let mut picks: Vec<usize> =
        [0, order.len() / 4, order.len() / 2].iter().filter_map(|&r| order.get(r).copied()).collect();
    picks.dedup();
    picks.sort_by(|a, b| rs.windows[*a].window[0].total_cmp(&rs.windows[*b].window[0]));
    let opt = ResimOptions::default();
    let mut cols = Vec::new();
    for &k in &picks {
        let w = rs.windows[k].window;
        let a = rec.t.partition_point(|&t| t < w[0]);
        let b = rec.t.partition_point(|&t| t <= w[1]);
        if b <= a + 1 {
            continue;
        }
        let pn = resimulate(nominal, rec, a..b, &opt).map_err(|e| format!("re-simulation plot: {e}"))?;
        let pc = resimulate(&d.corrected, rec, a..b, &opt).map_err(|e| format!("re-simulation plot: {e}"))?;
        cols.push((a, b, pn, pc));
    }
    if cols.is_empty() {
        return Ok(None);
    }
    type Quantity<'q> = (String, Box<dyn Fn(&Resimulated, usize) -> f64 + 'q>, Box<dyn Fn(usize) -> f64 + 'q>);
    let deg = 180.0 / std::f64::consts::PI;
    let mut rows: Vec<Quantity<'_>> = Vec::new();
    for i in 0..3 {
        let axis = ["x", "y", "z"][i];
        if has_vel {
            let vel = rec.vel.as_ref().expect("checked");
            rows.push((
                format!("v_{axis} [m/s]"),
                Box::new(move |p: &Resimulated, j: usize| p.velocity[j][i]),
                Box::new(move |k: usize| vel[i][k]),
            ));
        } else {
            let q = &rec.q;
            rows.push((
                format!("{} [°]", ["roll", "pitch", "yaw"][i]),
                Box::new(move |p: &Resimulated, j: usize| euler(&p.attitude[j])[i] * deg),
                Box::new(move |k: usize| {
                    let u = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                        q[0][k], q[1][k], q[2][k], q[3][k],
                    ));
                    euler(&u)[i] * deg
                }),
            ));
        }
    }
    for i in 0..3 {
        let axis = ["x", "y", "z"][i];
        let gyro = &rec.gyro;
        rows.push((
            format!("ω_{axis} [rad/s]"),
            Box::new(move |p: &Resimulated, j: usize| p.gyro[j][i]),
            Box::new(move |k: usize| gyro[i][k]),
        ));
    }
    let n_cols = cols.len();
    let svg = svg_of((330 * n_cols as u32 + 40, 6 * 150 + 50), |root| {
        let root = root.titled(
            &format!("Open-loop re-simulation over {:.1} s windows from recorded states", rs.window_s),
            ("sans-serif", 18),
        )?;
        let (strip, root) = root.split_vertically(24);
        legend(
            &strip,
            &[
                ("recorded", Key::Line(RECORDED)),
                ("nominal model", Key::Line(BEFORE)),
                ("corrected model", Key::Line(AFTER)),
            ],
        )?;
        let areas = root.split_evenly((rows.len(), n_cols));
        for (r, (label, pred, recd)) in rows.iter().enumerate() {
            for (c, (a, b, pn, pc)) in cols.iter().enumerate() {
                let area = &areas[r * n_cols + c];
                let t: Vec<f64> = (*a..*b).map(|k| rec.t[k]).collect();
                let yr: Vec<f64> = (*a..*b).map(recd).collect();
                let yn: Vec<f64> = (0..t.len()).map(|j| pred(pn, j)).collect();
                let yc: Vec<f64> = (0..t.len()).map(|j| pred(pc, j)).collect();
                let (lo, hi) = robust_range([&yr[..], &[yn.clone(), yc.clone()].concat()[..]], 0.0);
                let mut chart = ChartBuilder::on(area)
                    .margin(6)
                    .x_label_area_size(if r + 1 == rows.len() { 30 } else { 16 })
                    .y_label_area_size(if c == 0 { 62 } else { 44 })
                    .build_cartesian_2d(t[0]..t[t.len() - 1].max(t[0] + 1e-6), lo..hi)?;
                chart
                    .configure_mesh()
                    .light_line_style(WHITE.mix(0.0))
                    .x_labels(3)
                    .y_labels(4)
                    .x_desc(if r + 1 == rows.len() { "t [s]" } else { "" })
                    .y_desc(if c == 0 { label.as_str() } else { "" })
                    .label_style(("sans-serif", 11))
                    .draw()?;
                for (y, color) in [(&yr, RECORDED), (&yn, BEFORE), (&yc, AFTER)] {
                    chart.draw_series(LineSeries::new(
                        t.iter().zip(y.iter()).map(|(&x, &y)| (x, y.clamp(lo, hi))),
                        color.stroke_width(2),
                    ))?;
                }
            }
        }
        Ok(())
    })?;
    Ok(Some(Plot {
        kind: PlotKind::Resimulation,
        file: "resimulation.svg".into(),
        title: "Re-simulation".into(),
        caption: format!(
            "Each column is one {:.1} s window, started from the recorded state and driven open loop by the recorded \
             motor commands (the simulator's plant), with the nominal (blue) and the corrected (orange) model; black: \
             recorded. Columns: of the {} re-simulated windows ranked by the nominal model's {} error, the worst, the \
             upper quartile and the median.",
            rs.window_s,
            rs.windows.len(),
            if has_vel { "velocity" } else { "body-rate" }
        ),
        svg,
    }))
}

fn euler(q: &nalgebra::UnitQuaternion<f64>) -> [f64; 3] {
    let (r, p, y) = q.euler_angles();
    [r, p, y]
}

/// A legend key.
enum Key {
    Line(RGBColor),
    Dot(RGBColor),
    Band(RGBColor),
}

/// A one-line legend centred in `strip` (above the panels, so it never hides data).
fn legend(strip: &DrawingArea<SVGBackend<'_>, Shift>, items: &[(&str, Key)]) -> Drawn {
    let (w, h) = strip.dim_in_pixel();
    let font = ("sans-serif", 13).into_font();
    let widths: Vec<i32> = items.iter().map(|(l, _)| 30 + 7 * l.chars().count() as i32).collect();
    let mut x = (w as i32 - widths.iter().sum::<i32>()) / 2;
    let y = h as i32 / 2;
    for ((label, key), width) in items.iter().zip(widths) {
        match key {
            Key::Line(c) => strip.draw(&PathElement::new([(x, y), (x + 20, y)], c.stroke_width(3)))?,
            Key::Dot(c) => strip.draw(&Circle::new((x + 10, y), 3, c.mix(0.6).filled()))?,
            Key::Band(c) => strip.draw(&Rectangle::new([(x, y - 6), (x + 20, y + 6)], c.mix(0.25).filled()))?,
        }
        strip.draw(&Text::new(label.to_string(), (x + 25, y - 7), font.clone()))?;
        x += width;
    }
    Ok(())
}

/// A range holding all but the `tail` fraction at each end of the finite values, padded by 5 %.
fn robust_range(sets: [&[f64]; 2], tail: f64) -> (f64, f64) {
    let mut v: Vec<f64> = sets.iter().flat_map(|s| s.iter().copied()).filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (-1.0, 1.0);
    }
    v.sort_by(f64::total_cmp);
    let at = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    let (lo, hi) = (at(tail), at(1.0 - tail));
    let pad = ((hi - lo) * 0.05).max(1e-9 * (1.0 + lo.abs().max(hi.abs())));
    (lo - pad, hi + pad)
}

/// Min/max envelope of `y` over about `buckets` equal index ranges, in time order; a bucket with
/// no finite value yields a NaN (a break in the line).
fn envelope(t: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    let size = n.div_ceil(buckets.max(1)).max(1);
    let mut out = Vec::with_capacity(2 * buckets + 2);
    for a in (0..n).step_by(size) {
        let b = (a + size).min(n);
        let (mut kmin, mut kmax) = (None::<usize>, None::<usize>);
        for k in a..b {
            if !y[k].is_finite() {
                continue;
            }
            if kmin.is_none_or(|m| y[k] < y[m]) {
                kmin = Some(k);
            }
            if kmax.is_none_or(|m| y[k] > y[m]) {
                kmax = Some(k);
            }
        }
        match (kmin, kmax) {
            (Some(p), Some(q)) => {
                let (p, q) = if p <= q { (p, q) } else { (q, p) };
                out.push((t[p], y[p]));
                out.push((t[q], y[q]));
            }
            _ => out.push((t[a], f64::NAN)),
        }
    }
    out
}

/// Evenly thinned (t, y) points, at most about `max`.
fn thin(t: &[f64], y: &[f64], max: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    let step = n.div_ceil(max.max(1)).max(1);
    (0..n).step_by(step).map(|k| (t[k], y[k])).collect()
}

/// Centered moving average over `width` s of the finite values (NaN where `y` is NaN).
fn moving_average(t: &[f64], y: &[f64], width: f64) -> Vec<f64> {
    let n = t.len().min(y.len());
    let mut sum = vec![0.0; n + 1];
    let mut cnt = vec![0usize; n + 1];
    for k in 0..n {
        let ok = y[k].is_finite();
        sum[k + 1] = sum[k] + if ok { y[k] } else { 0.0 };
        cnt[k + 1] = cnt[k] + usize::from(ok);
    }
    let (mut a, mut b) = (0, 0);
    (0..n)
        .map(|k| {
            while t[a] < t[k] - 0.5 * width {
                a += 1;
            }
            while b < n && t[b] <= t[k] + 0.5 * width {
                b += 1;
            }
            let c = cnt[b] - cnt[a];
            if !y[k].is_finite() || c == 0 {
                f64::NAN
            } else {
                (sum[b] - sum[a]) / c as f64
            }
        })
        .collect()
}

/// Contiguous runs of finite points.
fn finite_runs(p: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for &(x, y) in p {
        if x.is_finite() && y.is_finite() {
            out.last_mut().expect("non-empty").push((x, y));
        } else if !out.last().expect("non-empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|r| r.len() > 1);
    out
}

/// Mean of `y` per bin of `x` over [x0, x1] (bins with at least 5 rows), at the bins' mean x.
fn binned_means(x: &[f64], y: &[f64], x0: f64, x1: f64, bins: usize) -> Vec<(f64, f64)> {
    let mut acc = vec![(0.0, 0.0, 0usize); bins];
    for (&xv, &yv) in x.iter().zip(y) {
        if xv < x0 || xv > x1 {
            continue;
        }
        let b = (((xv - x0) / (x1 - x0)) * bins as f64).floor().clamp(0.0, (bins - 1) as f64) as usize;
        acc[b].0 += xv;
        acc[b].1 += yv;
        acc[b].2 += 1;
    }
    acc.iter().filter(|a| a.2 >= 5).map(|a| (a.0 / a.2 as f64, a.1 / a.2 as f64)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn envelope_keeps_extremes_and_breaks_on_gaps() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let y = [0.0, 5.0, -3.0, 1.0, f64::NAN, f64::NAN, 2.0, 2.0, 9.0, 0.0];
        let e = envelope(&t, &y, 5);
        assert!(e.contains(&(1.0, 5.0)) && e.contains(&(2.0, -3.0)) && e.contains(&(8.0, 9.0)));
        assert_eq!(finite_runs(&e).len(), 2);
    }

    #[test]
    fn moving_average_ignores_nan() {
        let t: Vec<f64> = (0..5).map(f64::from).collect();
        let m = moving_average(&t, &[1.0, f64::NAN, 3.0, 3.0, 3.0], 2.1);
        assert_eq!(m[0], 1.0);
        assert!(m[1].is_nan());
        assert_eq!(m[2], 3.0);
    }
}
