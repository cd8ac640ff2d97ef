//! The model's prediction: what a vehicle model says the accelerometer and the angular
//! acceleration should be, for the recorded commands and states — the equation error of the one
//! plant evaluation ([`Plant::evaluate`]) along the recording.
//!
//! Per row and halfway between rows: the rotor lag states of eq. (7) run exactly through the
//! recorded command history (commands held between samples, acting `motor_delay` late;
//! [`lag_run`]), the recorded attitude, velocity, rates (minus the gyro offset), height, battery
//! voltage and rotor speeds, evaluated by the plant; the angular acceleration is then integrated
//! within each segment (Simpson) and differentiated like the gyro, and the accelerometer offset
//! (`acc_bias`) added to the specific force.

use super::samples::Samples;
use crate::physics::plant::{Disturbance, Plant, PlantState};
use nalgebra::{UnitQuaternion, Vector3};

/// Rotor lag states (N) of every rotor at every row and at the midpoint after every row:
/// `(at_rows[row * N + i], at_mid[row * N + i])` (N = rotors; the last midpoint repeats the last row).
///
/// The fast path of [`crate::physics::motors::MotorLag::advance`] for a whole recording: the
/// command of row j acts from t_j + delay until t_{j+1} + delay; between consecutive event and
/// query times every rotor takes the exact step of eq. (7) ([`rotormix::rate_control::LagDecay`]),
/// its decay factors computed once per interval for all rotors.
pub fn lag_run(plant: &Plant, s: &Samples) -> (Vec<f64>, Vec<f64>) {
    let (n, nr) = (s.len(), plant.rotors());
    let (motor, delay) = (plant.vehicle().motor(), plant.delay());
    let mut rows = vec![0.0; n * nr];
    let mut mid = vec![0.0; n * nr];
    let f_des: Vec<f64> = (0..n * nr).map(|k| plant.vehicle().steady_thrust(k % nr, s.u[k % nr][k / nr])).collect();
    let mut f: Vec<f64> = f_des[..nr].to_vec();
    let (mut cur, mut time) = (0usize, s.t[0] + delay);
    let advance = |tq: f64, f: &mut [f64], cur: &mut usize, time: &mut f64| loop {
        let next_event = if *cur + 1 < n { s.t[*cur + 1] + delay } else { f64::INFINITY };
        let until = next_event.min(tq);
        let dt = until - *time;
        if dt > 0.0 {
            let decay = motor.decay(dt);
            for (f, &f_des) in f.iter_mut().zip(&f_des[*cur * nr..(*cur + 1) * nr]) {
                *f = decay.relax(*f, f_des);
            }
            *time = until;
        }
        if next_event <= tq {
            *cur += 1;
        } else {
            break;
        }
    };
    for k in 0..n {
        advance(s.t[k], &mut f, &mut cur, &mut time);
        rows[k * nr..(k + 1) * nr].copy_from_slice(&f);
        let tm = if k + 1 < n { 0.5 * (s.t[k] + s.t[k + 1]) } else { s.t[k] };
        advance(tm, &mut f, &mut cur, &mut time);
        mid[k * nr..(k + 1) * nr].copy_from_slice(&f);
    }
    (rows, mid)
}

/// The rotors' lag states along a recording ([`lag_run`]), at every row and midpoint
/// (`[row * N + i]`): the one sequential part of a prediction, computed before the plant
/// evaluations (which are independent of each other once it is known).
#[derive(Clone, Debug)]
pub struct RotorRun {
    rows: Vec<f64>,
    mid: Vec<f64>,
}

impl RotorRun {
    /// The rotors of `plant` along `s`.
    pub fn new(plant: &Plant, s: &Samples) -> RotorRun {
        let (rows, mid) = lag_run(plant, s);
        RotorRun { rows, mid }
    }
}

/// The model's prediction along a recording.
#[derive(Clone, Debug)]
pub struct Prediction {
    /// Predicted accelerometer reading (specific force plus offset), m/s², body, per row.
    pub acc: [Vec<f64>; 3],
    /// Predicted angular acceleration passed through the same zero-phase derivative as the gyro
    /// (derivative of its Simpson integral), rad/s², body, per row.
    pub dw: [Vec<f64>; 3],
    /// Predicted angular acceleration at each row, unfiltered, rad/s².
    pub dw_raw: [Vec<f64>; 3],
    /// Collective thrust over mass, m/s², per row.
    pub collective: Vec<f64>,
    /// Simpson integral of the predicted angular acceleration within each segment, rad/s.
    pub integral: [Vec<f64>; 3],
}

/// Rotor speeds, accelerations and lag-state rates at one evaluation point.
#[derive(Clone, Copy, Debug)]
pub struct RotorState<'a> {
    /// Rotor speeds Ω_i, rad/s (empty when not recorded).
    pub speeds: &'a [f64],
    /// Rotor accelerations Ω̇_i, rad/s² (empty when not recorded).
    pub accelerations: &'a [f64],
    /// Lag-state rates df_i/dt, N/s.
    pub thrust_rates: &'a [f64],
}

/// The plant state at row `k` of the recording (the true rate removes the plant's gyro offset).
pub fn state_at<'a>(plant: &Plant, s: &Samples, k: usize, rotors: RotorState<'a>) -> PlantState<'a> {
    PlantState {
        t: s.t[k],
        attitude: s.q[k],
        velocity: s.vel.as_ref().map_or(Vector3::zeros(), |v| v[k]),
        rate: s.gyro[k] - plant.gyro_offset(),
        height: s.height.as_ref().map_or(f64::INFINITY, |h| h[k]),
        vbat: s.vbat.as_ref().map(|v| v[k]),
        rotor_speeds: rotors.speeds,
        rotor_accelerations: rotors.accelerations,
        thrust_rates: rotors.thrust_rates,
    }
}

/// The state halfway between rows `k` and `k + 1`.
fn state_mid<'a>(plant: &Plant, s: &Samples, k: usize, rotors: RotorState<'a>) -> PlantState<'a> {
    let (a, b) = (k, k + 1);
    let avg = |x: f64, y: f64| 0.5 * (x + y);
    PlantState {
        t: avg(s.t[a], s.t[b]),
        attitude: nlerp(&s.q[a], &s.q[b]),
        velocity: s.vel.as_ref().map_or(Vector3::zeros(), |v| 0.5 * (v[a] + v[b])),
        rate: 0.5 * (s.gyro[a] + s.gyro[b]) - plant.gyro_offset(),
        height: s.height.as_ref().map_or(f64::INFINITY, |h| avg(h[a], h[b])),
        vbat: s.vbat.as_ref().map(|v| avg(v[a], v[b])),
        rotor_speeds: rotors.speeds,
        rotor_accelerations: rotors.accelerations,
        thrust_rates: rotors.thrust_rates,
    }
}

/// Lag-state rates df_i/dt (N/s) at row `k` (`mid` false: the central difference of the
/// midpoint states around it) or halfway to row `k + 1` (`mid` true: the difference of the row
/// states), written to `out`; zero at a segment's first row.
fn thrust_rates_at(s: &Samples, rows: &[f64], mid: &[f64], k: usize, at_mid: bool, first: bool, out: &mut [f64]) {
    let nr = out.len();
    let (a, b, dt) = if at_mid {
        (&rows[k * nr..(k + 1) * nr], &rows[(k + 1) * nr..(k + 2) * nr], s.t[k + 1] - s.t[k])
    } else if first {
        out.fill(0.0);
        return;
    } else {
        // The midpoint state after row j is at (t_j + t_{j+1}) / 2 (the last row's at t_j).
        let t_mid = |j: usize| if j + 1 < s.len() { 0.5 * (s.t[j] + s.t[j + 1]) } else { s.t[j] };
        (&mid[(k - 1) * nr..k * nr], &mid[k * nr..(k + 1) * nr], t_mid(k) - t_mid(k - 1))
    };
    for ((o, a), b) in out.iter_mut().zip(a).zip(b) {
        *o = if dt > 0.0 { (b - a) / dt } else { 0.0 };
    }
}

/// The normalised average of two nearby attitudes (halfway, to second order).
pub fn nlerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    let (qa, qb) = (a.quaternion(), b.quaternion());
    let qb = if qa.dot(qb) < 0.0 { -*qb } else { *qb };
    UnitQuaternion::new_normalize(qa + qb)
}

/// Runs the plant along the recording: the equation-error prediction of every channel.
pub fn predict(plant: &Plant, s: &Samples) -> Prediction {
    predict_with(plant, s, true)
}

/// As [`predict`]; without `with_dw` the filtered angular acceleration `dw` is left empty (apply
/// the sample's derivative to `integral` at the rows needed).
///
/// The plant evaluations of every row are independent once the rotors' [`RotorRun`] is known, so
/// they run on two row ranges at once when a core is free; the Simpson integral then sums them in
/// row order.
pub fn predict_with(plant: &Plant, s: &Samples, with_dw: bool) -> Prediction {
    let (n, run) = (s.len(), RotorRun::new(plant, s));
    let mut parts = super::engine::par_ranges(n, |range| evaluate_rows(plant, s, &run, range)).into_iter();
    let mut at = parts.next().unwrap_or_else(|| RowOutputs::zeros(0));
    for part in parts {
        at.append(part);
    }
    let mut integral: [Vec<f64>; 3] = Default::default();
    for i in &mut integral {
        *i = vec![0.0; n];
    }
    let (raw, mid) = (&at.raw, &at.mid);
    for seg in &s.segments {
        for k in seg.start + 1..seg.end {
            let dt = s.t[k] - s.t[k - 1];
            for c in 0..3 {
                integral[c][k] = integral[c][k - 1] + dt / 6.0 * (raw[c][k - 1] + 4.0 * mid[c][k - 1] + raw[c][k]);
            }
        }
    }
    let dw = if with_dw { integral.clone().map(|i| s.derivative.apply(&i)) } else { Default::default() };
    Prediction { acc: at.acc, dw, dw_raw: at.raw, collective: at.collective, integral }
}

/// The plant's outputs at a range of rows (zero outside the recording's segments).
struct RowOutputs {
    /// Predicted accelerometer reading, m/s², body.
    acc: [Vec<f64>; 3],
    /// Angular acceleration at each row, rad/s², body.
    raw: [Vec<f64>; 3],
    /// Angular acceleration halfway to the next row of the segment, rad/s² (zero at its last row).
    mid: [Vec<f64>; 3],
    /// Collective thrust over mass, m/s².
    collective: Vec<f64>,
}

impl RowOutputs {
    fn zeros(len: usize) -> RowOutputs {
        let z = || [vec![0.0; len], vec![0.0; len], vec![0.0; len]];
        RowOutputs { acc: z(), raw: z(), mid: z(), collective: vec![0.0; len] }
    }

    /// The rows of `next` after these.
    fn append(&mut self, mut next: RowOutputs) {
        for c in 0..3 {
            self.acc[c].append(&mut next.acc[c]);
            self.raw[c].append(&mut next.raw[c]);
            self.mid[c].append(&mut next.mid[c]);
        }
        self.collective.append(&mut next.collective);
    }
}

/// The plant at the rows `range` of the recording and halfway to the next row of each segment.
fn evaluate_rows(plant: &Plant, s: &Samples, run: &RotorRun, range: std::ops::Range<usize>) -> RowOutputs {
    let nr = plant.rotors();
    let (rows, mid) = (&run.rows, &run.mid);
    let mut out = RowOutputs::zeros(range.len());
    let mut thrusts = vec![0.0; nr];
    let none = Disturbance::default();
    let (mut speeds, mut accels, mut rates) = (vec![0.0; nr], vec![0.0; nr], vec![0.0; nr]);
    let has_w = s.w.is_some();
    for seg in &s.segments {
        for k in seg.start.max(range.start)..seg.end.min(range.end) {
            let i = k - range.start;
            rotor_speeds_at(s, k, None, &mut speeds, &mut accels);
            thrust_rates_at(s, rows, mid, k, false, k == seg.start, &mut rates);
            let (sp, ac) = if has_w { (&speeds[..], &accels[..]) } else { (&[][..], &[][..]) };
            let st = state_at(plant, s, k, RotorState { speeds: sp, accelerations: ac, thrust_rates: &rates });
            let at = k * nr..(k + 1) * nr;
            let o = plant.evaluate(&st, &rows[at], &none, &mut thrusts);
            let a = o.specific_force + plant.acc_offset();
            for c in 0..3 {
                out.acc[c][i] = a[c];
                out.raw[c][i] = o.angular_acceleration[c];
            }
            out.collective[i] = o.collective_thrust / plant.vehicle().mass();
            if k + 1 < seg.end {
                rotor_speeds_at(s, k, Some(k + 1), &mut speeds, &mut accels);
                thrust_rates_at(s, rows, mid, k, true, false, &mut rates);
                let (sp, ac) = if has_w { (&speeds[..], &accels[..]) } else { (&[][..], &[][..]) };
                let st = state_mid(plant, s, k, RotorState { speeds: sp, accelerations: ac, thrust_rates: &rates });
                let at = k * nr..(k + 1) * nr;
                let dw = plant.evaluate(&st, &mid[at], &none, &mut thrusts);
                for c in 0..3 {
                    out.mid[c][i] = dw.angular_acceleration[c];
                }
            }
        }
    }
    out
}

/// Rotor speeds and accelerations at row `k`, or halfway to row `next`.
fn rotor_speeds_at(s: &Samples, k: usize, next: Option<usize>, speeds: &mut [f64], accels: &mut [f64]) {
    let (Some(w), Some(wd)) = (&s.w, &s.w_dot) else { return };
    for i in 0..speeds.len().min(w.len()) {
        match next {
            None => {
                speeds[i] = w[i][k];
                accels[i] = wd[i][k];
            }
            Some(b) => {
                speeds[i] = 0.5 * (w[i][k] + w[i][b]);
                accels[i] = (w[i][b] - w[i][k]) / (s.t[b] - s.t[k]);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::Options;
    use crate::model::VehicleModel;
    use crate::physics::effects::Effect;
    use crate::recording::Recording;

    fn recording(n: usize) -> Recording {
        let mut r = Recording { u: vec![Vec::new(); 4], ..Default::default() };
        let mut t = 0.0;
        for k in 0..n {
            r.t.push(t);
            t += 0.004 * (1.0 + 0.3 * ((k * 7919 % 17) as f64 / 17.0 - 0.5));
            for i in 0..4 {
                r.u[i].push(0.6 * (((k / 9 + 3 * i) % 5) as f64 / 4.0 - 0.5));
            }
            for c in 0..3 {
                r.gyro[c].push(0.0);
                r.acc[c].push(0.0);
            }
            r.q[0].push(1.0);
            for c in 1..4 {
                r.q[c].push(0.0);
            }
        }
        r
    }

    #[test]
    fn batch_lag_run_matches_the_incremental_motor_lag_with_delay() {
        let mut m = VehicleModel::paper_reference();
        m.effects.push(Effect::MotorDelay { delay: 0.007 });
        m.effects.push(Effect::RotorFitness { fitness: vec![1.0, 0.9, 1.0, 1.1] });
        let plant = m.plant().unwrap();
        let rec = recording(300);
        let s = Samples::new(&rec, 4, &Options::default()).unwrap();
        let (rows, _) = lag_run(&plant, &s);
        let u = |k: usize| (0..4).map(|i| rec.u[i][k]).collect::<Vec<f64>>();
        let mut f = plant.steady_thrusts(&u(0));
        let mut lag = plant.motor_lag(f.clone());
        for k in 0..rec.len() {
            if k > 0 {
                lag.advance(&mut f, rec.t[k - 1], rec.t[k]);
            }
            for i in 0..4 {
                assert!((f[i] - rows[k * 4 + i]).abs() < 1e-12, "row {k} rotor {i}");
            }
            lag.command(rec.t[k], plant.steady_thrusts(&u(k)));
        }
    }

    #[test]
    fn rows_evaluated_in_two_ranges_are_those_of_one_range() {
        let mut m = VehicleModel::paper_reference();
        m.effects.push(Effect::MotorDelay { delay: 0.005 });
        m.effects.push(Effect::RotorDrag { dx: 0.3, dy: 0.2, dz: 0.1 });
        let plant = m.plant().unwrap();
        let s = Samples::new(&recording(300), 4, &Options::default()).unwrap();
        let run = RotorRun::new(&plant, &s);
        let whole = evaluate_rows(&plant, &s, &run, 0..s.len());
        let mut split = evaluate_rows(&plant, &s, &run, 0..137);
        split.append(evaluate_rows(&plant, &s, &run, 137..s.len()));
        assert_eq!((&whole.acc, &whole.raw, &whole.mid), (&split.acc, &split.raw, &split.mid));
        assert_eq!(whole.collective, split.collective);
        assert!(whole.mid[0].iter().any(|&x| x != 0.0), "the midpoints were evaluated");
    }

    #[test]
    fn hover_prediction_is_one_g_and_no_rotation() {
        let m = VehicleModel::paper_reference();
        let plant = m.plant().unwrap();
        let u = plant.vehicle().rotor().command(m.mass * rotormix::GRAVITY / 4.0);
        let mut rec = recording(200);
        rec.u = vec![vec![u; 200]; 4];
        let s = Samples::new(&rec, 4, &Options::default()).unwrap();
        let p = predict(&plant, &s);
        assert!((p.acc[2][100] - rotormix::GRAVITY).abs() < 1e-9);
        assert!(p.dw_raw.iter().all(|c| c[100].abs() < 1e-9));
    }
}
