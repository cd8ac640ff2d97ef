//! How much of a concealed case's residual the recording's own command sampling makes.
//!
//! ```text
//! cargo run --release -p rotormix-tool --example sampling_error -- CASE_DIR
//! ```
//!
//! `CASE_DIR` holds a case written by `rotormix conceal` (its `answer.json` fixes the seed). The
//! case is flown again and its recording predicted with the true model, so that what remains is
//! sensor noise and what the recording cannot know: a row keeps one command per rotor while the
//! controller ran faster (`RECORD_EVERY` ticks per row), and the prediction holds each recorded
//! command until the next row. D is the difference between that prediction and the one with
//! every command acting one median row interval earlier (the other extreme). Per channel:
//!
//! * φ, the least-squares coefficient of the high-passed residual on the high-passed D (0 for
//!   commands really held between rows; a fraction of the interval when the change came earlier),
//!   with its standard error;
//! * the residual's mean square, in units of the noise floor σ², in bins of D² / σ² (the lower
//!   half of the rows, then the 50–90 %, 90–99 % and top 1 %), as recorded and after φ D is
//!   taken out: what is left after that is the part of the sampling error that changes from row
//!   to row.
//!
//! Then, per body axis, the apparent relative change of the inertia that the residual holds: the
//! least-squares ε of the angular-acceleration residual on −(predicted angular acceleration),
//! J(1 + ε) being what a fit of the inertia alone would find. The same case is flown again with
//! the controller computing a command every `RECORD_EVERY` ticks (the motors hold it), so that
//! the recording holds every command the motors saw, and the same figures are printed for it:
//! what differs between the two flights is what the commands between rows do.
//!
//! Last, the case is flown once more and recorded at every 1 kHz tick. From that recording it
//! takes the case's own rows (every `RECORD_EVERY`-th tick: the same flight as recorded) and
//! prints ε per axis with three commands per row: the row's command (as recorded), the mean of
//! the commands the motors saw until the next row, and the best linear estimate of that mean from
//! the recorded commands (least squares on the row's and its three neighbours' commands on each
//! side, fitted to the means: what any filter of the recorded commands could do at best). It also
//! prints the least-squares slope of the prediction change that the means make on the measured
//! angular acceleration: the part of the commands between rows that acts as an inertia.
use rotormix_tool::conceal::{generate, read_answer, Case, ConcealSpec, Selection, RECORD_EVERY};
use rotormix_tool::diagnose::predict::predict;
use rotormix_tool::diagnose::residuals::{measured, residuals, valid_rows};
use rotormix_tool::diagnose::samples::Samples;
use rotormix_tool::diagnose::signal::{high_pass, median_interval};
use rotormix_tool::diagnose::{Channel, Options};
use rotormix_tool::physics::plant::Plant;
use rotormix_tool::recording::Recording;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::path::PathBuf::from(std::env::args().nth(1).ok_or("usage: sampling_error CASE_DIR")?);
    let answer = read_answer(&dir.join("answer.json"))?;
    let kinds: Vec<_> = answer.effects.iter().map(|e| e.effect).collect();
    let effects = if kinds.is_empty() { Selection::Null } else { Selection::Effects(kinds) };
    let unmodelled = answer.unmodelled.iter().map(|u| u.effect).collect();
    let spec = ConcealSpec { unmodelled, ..ConcealSpec::new(effects, answer.seed, answer.noise) };
    for (label, command_every) in [("as recorded", 1), ("commands held between rows", RECORD_EVERY)] {
        println!("\n{}, {label}:", dir.display());
        report(&generate(&ConcealSpec { command_every, ..spec.clone() })?)?;
    }
    println!("\n{}, recorded at every tick:", dir.display());
    interval_means(&generate(&ConcealSpec { record_every: 1, ..spec })?)
}

/// Prints the timing fractions, the binned mean squares and the apparent inertia change of one
/// flown case, predicted with its true model.
fn report(case: &Case) -> Result<(), Box<dyn std::error::Error>> {
    let opts = Options::default();
    let s = Samples::new(&case.recording, case.truth.rotor_count(), &opts)?;
    let plant = case.truth.plant()?;
    let valid = valid_rows(&s, &plant, &opts);
    let res = residuals(&s, &plant, &measured(&s), &valid, &opts);
    let dt = median_interval(s.t);
    let (held, early) = (predict(&plant, &s), predict(&plant.clone().with_delay(plant.delay() - dt), &s));
    let hp = |x: &[f64]| high_pass(s.t, x, &s.segments, opts.noise_window_s);
    println!("{} rows, row interval {:.2} ms", s.len(), 1e3 * dt);
    println!(
        "channel   phi ± se        mean r²/σ² by D²/σ² bin: <50 %, 50-90 %, 90-99 %, top 1 % (recorded -> phi D out)"
    );
    for c in 0..6 {
        let d: Vec<f64> = early.channel(c).iter().zip(held.channel(c)).map(|(e, h)| e - h).collect();
        let (r, dh) = (hp(&res.residual[c]), hp(&d));
        let rows: Vec<usize> = (0..s.len()).filter(|&k| valid[k] && r[k].is_finite() && dh[k].is_finite()).collect();
        let (rd, dd) = rows.iter().fold((0.0, 0.0), |(a, b), &k| (a + r[k] * dh[k], b + dh[k] * dh[k]));
        let s2 = res.noise[c].powi(2);
        let phi = if dd > 0.0 { rd / dd } else { 0.0 };
        let mut by_d: Vec<(f64, f64, f64)> =
            rows.iter().map(|&k| (d[k] * d[k] / s2, r[k] * r[k] / s2, (r[k] - phi * dh[k]).powi(2) / s2)).collect();
        by_d.sort_by(|a, b| a.0.total_cmp(&b.0));
        let m = by_d.len();
        let bins = [(0, m / 2), (m / 2, m * 9 / 10), (m * 9 / 10, m * 99 / 100), (m * 99 / 100, m)];
        let cells: Vec<String> = bins
            .iter()
            .map(|&(a, b)| {
                let n = (b - a).max(1) as f64;
                let mean = |f: fn(&(f64, f64, f64)) -> f64| by_d[a..b].iter().map(f).sum::<f64>() / n;
                format!("D² {:7.2}: {:6.2} -> {:5.2}", mean(|x| x.0), mean(|x| x.1), mean(|x| x.2))
            })
            .collect();
        let phi = if dd > 0.0 {
            format!("{phi:6.3} ± {:5.3}", res.noise[c] / dd.sqrt())
        } else {
            format!("{:>14}", "(no D)")
        };
        println!("{:8} {phi}   {}", Channel::ALL[c].name(), cells.join(" | "));
    }
    // ε alone, and jointly with a timing fraction (the residual on −predicted and on D).
    let eps: Vec<(f64, f64)> = (3..6)
        .map(|c| {
            let (p, e) = (held.channel(c), early.channel(c));
            let (mut a, mut b, mut cc, mut rp, mut rd) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for k in (0..s.len()).filter(|&k| valid[k] && res.residual[c][k].is_finite()) {
                let (x, d, r) = (-p[k], e[k] - p[k], res.residual[c][k]);
                (a, b, cc, rp, rd) = (a + x * x, b + x * d, cc + d * d, rp + r * x, rd + r * d);
            }
            let det = a * cc - b * b;
            let alone = if a > 0.0 { rp / a } else { 0.0 };
            let joint = if det > 0.0 { (rp * cc - rd * b) / det } else { alone };
            (100.0 * alone, 100.0 * joint)
        })
        .collect();
    let show = |f: fn(&(f64, f64)) -> f64| eps.iter().map(|e| format!("{:+.2} %", f(e))).collect::<Vec<_>>().join(", ");
    println!(
        "apparent inertia change (x, y, z): {}; with a timing fraction fitted too: {}",
        show(|e| e.0),
        show(|e| e.1)
    );
    Ok(())
}

/// ε per axis for a 1 kHz recording's rows with three choices of the row command, and the slope
/// of the means' prediction change on the measured angular acceleration.
fn interval_means(case: &Case) -> Result<(), Box<dyn std::error::Error>> {
    let (fine, m) = (&case.recording, RECORD_EVERY);
    let plant = case.truth.plant()?;
    let rows: Vec<usize> = (0..fine.len()).step_by(m).filter(|&k| k + m <= fine.len()).collect();
    let mean = |u: &[f64], k: usize| u[k..k + m].iter().sum::<f64>() / m as f64;
    let filters: Vec<Vec<f64>> = fine.u.iter().map(|u| best_filter(u, &rows, m, &mean)).collect();
    let sampled = rows_of(fine, &rows, |_, u, k| u[k]);
    let means = rows_of(fine, &rows, |_, u, k| mean(u, k));
    let filtered = rows_of(fine, &rows, |i, u, k| filtered_at(u, k, m, &filters[i]));
    let opts = Options::default();
    let rotors = case.truth.rotor_count();
    let (s, s_mean, s_filtered) = (
        Samples::new(&sampled, rotors, &opts)?,
        Samples::new(&means, rotors, &opts)?,
        Samples::new(&filtered, rotors, &opts)?,
    );
    let valid = valid_rows(&s, &plant, &opts);
    let pct = |e: [f64; 3]| e.map(|v| format!("{:+.2} %", 100.0 * v)).join(", ");
    println!("apparent inertia change (x, y, z), with each row's command: {}", pct(epsilon(&s, &plant, &valid)));
    println!("  with the mean command until the next row: {}", pct(epsilon(&s_mean, &plant, &valid)));
    println!(
        "  with the best linear estimate of that mean from the recorded commands: {}",
        pct(epsilon(&s_filtered, &plant, &valid))
    );
    let (p, p_mean, meas) = (predict(&plant, &s), predict(&plant, &s_mean), measured(&s));
    let slopes: Vec<String> = (3..6)
        .map(|c| {
            let (mut dw, mut ww) = (0.0, 0.0);
            for k in (0..s.len()).filter(|&k| valid[k]) {
                let (d, w) = (p_mean.channel(c)[k] - p.channel(c)[k], meas.at(c, k));
                if d.is_finite() && w.is_finite() {
                    (dw, ww) = (dw + d * w, ww + w * w);
                }
            }
            format!("{:+.4}", dw / ww)
        })
        .collect();
    println!(
        "slope of (prediction with the means − as recorded) on the measured angular acceleration: {}",
        slopes.join(", ")
    );
    Ok(())
}

/// ε per body axis: the least-squares coefficient of the angular-acceleration residual on
/// −(predicted angular acceleration) over the valid rows.
fn epsilon(s: &Samples, plant: &Plant, valid: &[bool]) -> [f64; 3] {
    let (meas, p) = (measured(s), predict(plant, s));
    core::array::from_fn(|axis| {
        let (c, (mut pp, mut rp)) = (axis + 3, (0.0, 0.0));
        for k in (0..s.len()).filter(|&k| valid[k]) {
            let (x, r) = (p.channel(c)[k], meas.at(c, k) - p.channel(c)[k]);
            if r.is_finite() {
                (pp, rp) = (pp + x * x, rp - r * x);
            }
        }
        rp / pp
    })
}

/// The recording's rows `rows`, each rotor's command replaced by `command(rotor, u, row)`.
fn rows_of(rec: &Recording, rows: &[usize], command: impl Fn(usize, &[f64], usize) -> f64) -> Recording {
    let pick = |x: &Vec<f64>| rows.iter().map(|&k| x[k]).collect::<Vec<f64>>();
    Recording {
        t: pick(&rec.t),
        u: rec.u.iter().enumerate().map(|(i, u)| rows.iter().map(|&k| command(i, u, k)).collect()).collect(),
        gyro: rec.gyro.each_ref().map(pick),
        acc: rec.acc.each_ref().map(pick),
        q: rec.q.each_ref().map(pick),
        pos: rec.pos.as_ref().map(|p| p.each_ref().map(pick)),
        vel: rec.vel.as_ref().map(|p| p.each_ref().map(pick)),
        vbat: rec.vbat.as_ref().map(pick),
        w: rec.w.as_ref().map(|w| w.iter().map(pick).collect()),
        ..rec.clone()
    }
}

/// Row lags of the linear estimate of the mean command: the row and three on each side.
const LAGS: std::ops::RangeInclusive<isize> = -3..=3;

/// The least-squares weights of the commands at the row lags [`LAGS`] (every `m`-th tick of
/// `u`) that best give `mean(u, row)` over the rows `rows` away from the ends.
fn best_filter(u: &[f64], rows: &[usize], m: usize, mean: &dyn Fn(&[f64], usize) -> f64) -> Vec<f64> {
    let p = LAGS.count();
    let (mut ata, mut atb) = (nalgebra::DMatrix::<f64>::zeros(p, p), nalgebra::DVector::<f64>::zeros(p));
    for &k in rows.iter().filter(|&&k| k >= 3 * m && k + 4 * m <= u.len()) {
        let x: Vec<f64> = LAGS.map(|l| u[(k as isize + l * m as isize) as usize]).collect();
        for a in 0..p {
            atb[a] += x[a] * mean(u, k);
            for b in 0..p {
                ata[(a, b)] += x[a] * x[b];
            }
        }
    }
    ata.lu().solve(&atb).map_or_else(|| vec![0.0; p], |w| w.iter().copied().collect())
}

/// The linear estimate of the mean command at tick `k` with weights `w` (rows clamped at the
/// ends).
fn filtered_at(u: &[f64], k: usize, m: usize, w: &[f64]) -> f64 {
    LAGS.zip(w).map(|(l, w)| w * u[(k as isize + l * m as isize).clamp(0, u.len() as isize - 1) as usize]).sum()
}
