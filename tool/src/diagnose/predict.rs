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
use super::signal::{segment_of, RowWeights};
use crate::physics::plant::{Disturbance, Plant, PlantOutput, PlantState};
use nalgebra::UnitQuaternion;
use rotormix::rate_control::LagDecay;
use std::ops::Range;

/// Row ranges that a prediction evaluates, each within one segment of the recording, in row order.
/// Their rows are stored one after another: row `k` of range `r` sits at position
/// `start(r) + k − r.start`. Made for the predicted channels at some rows ([`Runs::windows`]),
/// they keep those rows and the derivative's weights there.
#[derive(Clone, Debug, PartialEq)]
pub struct Runs {
    ranges: Vec<Range<usize>>,
    /// The position of each range's first row.
    starts: Vec<usize>,
    /// Rows in all ranges.
    len: usize,
    /// The rows predicted at (none for [`Runs::every_row`]).
    rows: Vec<usize>,
    /// The derivative's weights at `rows`.
    weights: RowWeights,
}

impl Runs {
    fn new(ranges: Vec<Range<usize>>) -> Runs {
        let mut starts = Vec::with_capacity(ranges.len());
        let mut len = 0;
        for r in &ranges {
            starts.push(len);
            len += r.len();
        }
        Runs { ranges, starts, len, rows: Vec::new(), weights: RowWeights::default() }
    }

    /// Every row of the recording: its segments.
    pub fn every_row(s: &Samples) -> Runs {
        Runs::new(s.segments.iter().map(|g| g.start..g.end).collect())
    }

    /// The rows that the predicted channels at `rows` (increasing) need: each row, its derivative
    /// window, and the row before the window (whose midpoint state gives the window's first
    /// lag-state rate), merged where they touch within a segment.
    pub fn windows(s: &Samples, rows: &[usize]) -> Runs {
        let seg_of = |k: usize| segment_of(&s.segments, k);
        let mut wanted: Vec<(usize, Range<usize>)> = rows
            .iter()
            .map(|&k| {
                let (g, w) = (seg_of(k), s.derivative.window(k));
                (g, w.start.min(k).saturating_sub(1).max(s.segments[g].start)..w.end.max(k + 1))
            })
            .collect();
        wanted.sort_by_key(|(g, r)| (*g, r.start));
        let mut ranges: Vec<(usize, Range<usize>)> = Vec::new();
        for (g, r) in wanted {
            match ranges.last_mut() {
                Some((lg, last)) if *lg == g && last.end >= r.start => last.end = last.end.max(r.end),
                _ => ranges.push((g, r)),
            }
        }
        let mut runs = Runs::new(ranges.into_iter().map(|(_, r)| r).collect());
        runs.rows = rows.to_vec();
        runs.weights = s.derivative.at_rows(rows);
        runs
    }

    /// The rows predicted at.
    pub fn rows(&self) -> &[usize] {
        &self.rows
    }

    /// The derivative of `x` (a value per recording row) at [`Runs::rows`].
    pub fn derivative(&self, x: &[f64]) -> Vec<f64> {
        self.weights.apply(x)
    }

    /// Rows in all ranges.
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The range holding row `k` and the position of its first row, if any holds it.
    fn holding(&self, k: usize) -> Option<(&Range<usize>, usize)> {
        let i = self.ranges.partition_point(|r| r.end <= k);
        self.ranges.get(i).filter(|r| r.contains(&k)).map(|r| (r, self.starts[i]))
    }

    /// The ranges with the position of their first row.
    fn iter(&self) -> impl Iterator<Item = (&Range<usize>, usize)> {
        self.ranges.iter().zip(self.starts.iter().copied())
    }
}

/// The rotors' lag states at the rows of `runs` and at the midpoint after each of those rows:
/// `(at_rows[p * N + i], at_mid[p * N + i])`, p the row's position in `runs` (N = rotors; the
/// last row's midpoint is the row itself).
///
/// The fast path of [`crate::physics::motors::MotorLag::advance`] for a whole recording: the
/// command of row j acts from t_j + delay until t_{j+1} + delay; between consecutive event and
/// query times every rotor takes the exact step of eq. (7) ([`rotormix::rate_control::LagDecay`]),
/// its decay factors computed once per interval for all rotors. Rows outside `runs` are not
/// queried, but every command still acts.
pub fn lag_run(plant: &Plant, s: &Samples, runs: &Runs) -> (Vec<f64>, Vec<f64>) {
    let (rows, mid, _) = lag_run_with(plant, s, runs, Steps::Computed);
    (rows, mid)
}

/// Where the decay factors of a lag run's steps come from.
enum Steps<'a> {
    /// Computed, not kept.
    Computed,
    /// Computed and kept, in step order (for a [`DecayCache`]).
    Recorded(Vec<LagDecay<f64>>),
    /// Those of a run of the same recording and rows with the same time constants and delay
    /// ([`Decays::fits`]), and the next step's index.
    Known(&'a [LagDecay<f64>], usize),
}

/// [`lag_run`] with the decay factors of its steps from `steps`; the recorded ones are returned.
fn lag_run_with(plant: &Plant, s: &Samples, runs: &Runs, steps: Steps<'_>) -> (Vec<f64>, Vec<f64>, Option<Decays>) {
    let mut lag = LagRunner::new(plant, s, steps);
    let mut run = RotorRun::starting_at(0, plant.rotors(), runs.len());
    lag.run_positions(runs, runs.len(), &mut run);
    (run.rows, run.mid, lag.recorded())
}

/// The decay factors of eq. (7) of every step a lag run takes, in order. They depend on the
/// step lengths only (the rows queried and the command events), so on the motor's time
/// constants and delay and not on the thrusts: predictions along the same rows that share those
/// reuse them ([`DecayCache`]) instead of taking two exponentials per step.
#[derive(Debug)]
pub struct Decays {
    /// α_up, α_down and the delay, as bits.
    key: [u64; 3],
    steps: Vec<LagDecay<f64>>,
}

impl Decays {
    fn key(plant: &Plant) -> [u64; 3] {
        let m = plant.vehicle().motor();
        // + 0.0 makes a −0 delay +0: the same steps.
        [m.alpha_up.to_bits(), m.alpha_down.to_bits(), (plant.delay() + 0.0).to_bits()]
    }

    /// `true` when these are the decays of `plant`'s lag run (along the rows they were made on).
    fn fits(&self, plant: &Plant) -> bool {
        self.key == Decays::key(plant)
    }
}

/// The [`Decays`] of the last few time constants and delays that the predictions along one set of
/// rows used twice (the nominal ones, and those of a fitted delay), shared between threads.
#[derive(Debug, Default)]
pub struct DecayCache(std::sync::Mutex<DecaySets>);

/// The sets a [`DecayCache`] keeps, most recently used first, and the keys ([`Decays::key`]) of
/// the last lag runs that found none and were not recorded.
#[derive(Debug, Default)]
struct DecaySets {
    kept: Vec<std::sync::Arc<Decays>>,
    seen: Vec<[u64; 3]>,
}

/// How many [`Decays`] a [`DecayCache`] keeps (each 16 B per step, a step per command event and
/// per row queried: 3.7 MB on a 10-minute flight at 250 Hz). Replayed on the keys of the 120 lag
/// runs of `diagnose_timing 10` in the order they ran, 41 find their decays with four kept, 39
/// with two, 33 with one (44, 38 and 33 when every miss recorded its decays, [`SEEN_KEYS`]); the
/// misses cost no measurable time against the memory of the sets kept.
const CACHED_DECAYS: usize = 2;

/// How many keys of lag runs that found no decays a [`DecayCache`] remembers. A lag run records
/// its decays only when its key is among them: most time constants and delays are tried once (a
/// trial step of a fit, a finite difference), and recording theirs would only take memory and
/// push out the sets used again. In the same replay, 9 lag runs record their decays instead of 82.
const SEEN_KEYS: usize = 8;

impl DecayCache {
    /// Keeps the decays a lag run recorded (the least recently used ones leave).
    fn keep(&self, d: Decays) {
        if let Ok(mut c) = self.0.lock() {
            c.kept.insert(0, std::sync::Arc::new(d));
            c.kept.truncate(CACHED_DECAYS);
        }
    }

    /// The cached decays of `plant`, moved to the front, if some are kept; without them, whether
    /// its lag run is to record them (its key was seen before; else it is remembered).
    fn look_up(&self, plant: &Plant) -> (Option<std::sync::Arc<Decays>>, bool) {
        let Ok(mut c) = self.0.lock() else { return (None, false) };
        if let Some(i) = c.kept.iter().position(|d| d.fits(plant)) {
            let d = c.kept.remove(i);
            c.kept.insert(0, d.clone());
            return (Some(d), false);
        }
        let key = Decays::key(plant);
        if let Some(i) = c.seen.iter().position(|k| *k == key) {
            c.seen.remove(i);
            return (None, true);
        }
        c.seen.insert(0, key);
        c.seen.truncate(SEEN_KEYS);
        (None, false)
    }
}

/// The lag states of [`lag_run`] as they advance through the recorded commands.
struct LagRunner<'a> {
    plant: &'a Plant,
    s: &'a Samples<'a>,
    /// The row whose command is acting.
    cur: usize,
    /// The time the states are at, s.
    time: f64,
    /// Lag states, N.
    f: Vec<f64>,
    /// The steady thrusts γ_i f(u_i) of row `cur`'s commands, N.
    desired: Vec<f64>,
    /// Where the steps' decay factors come from.
    steps: Steps<'a>,
}

impl<'a> LagRunner<'a> {
    /// At the first command's onset, in its steady state.
    fn new(plant: &'a Plant, s: &'a Samples<'a>, steps: Steps<'a>) -> LagRunner<'a> {
        let desired = vec![0.0; plant.rotors()];
        let mut r = LagRunner { plant, s, cur: 0, time: s.t[0] + plant.delay(), f: Vec::new(), desired, steps };
        r.command(0);
        r.f = r.desired.clone();
        r
    }

    fn command(&mut self, k: usize) {
        let v = self.plant.vehicle();
        for (i, d) in self.desired.iter_mut().enumerate() {
            *d = v.steady_thrust(i, self.s.u[i][k]);
        }
        self.cur = k;
    }

    /// Runs the positions of `runs` after those `run` holds, up to `end`: each row's lag states
    /// and its midpoint's (the last row's midpoint is the row itself) are appended to `run`.
    fn run_positions(&mut self, runs: &Runs, end: usize, run: &mut RotorRun) {
        let (s, from) = (self.s, run.end());
        for (r, p0) in runs.iter() {
            for p in from.max(p0)..end.min(p0 + r.len()) {
                let k = r.start + p - p0;
                self.advance(s.t[k]);
                run.rows.extend_from_slice(&self.f);
                self.advance(if k + 1 < s.len() { 0.5 * (s.t[k] + s.t[k + 1]) } else { s.t[k] });
                run.mid.extend_from_slice(&self.f);
            }
        }
    }

    /// The decay factors recorded, if they were.
    fn recorded(self) -> Option<Decays> {
        match self.steps {
            Steps::Recorded(steps) => Some(Decays { key: Decays::key(self.plant), steps }),
            _ => None,
        }
    }

    /// Advances the states to time `tq` (s), taking every command that acts before it.
    fn advance(&mut self, tq: f64) {
        let (n, delay, motor) = (self.s.len(), self.plant.delay(), self.plant.vehicle().motor());
        loop {
            let next_event = if self.cur + 1 < n { self.s.t[self.cur + 1] + delay } else { f64::INFINITY };
            let until = next_event.min(tq);
            let dt = until - self.time;
            if dt > 0.0 {
                let decay = match &mut self.steps {
                    Steps::Computed => motor.decay(dt),
                    Steps::Recorded(kept) => {
                        let d = motor.decay(dt);
                        kept.push(d);
                        d
                    }
                    Steps::Known(known, next) => {
                        *next += 1;
                        known.get(*next - 1).copied().unwrap_or_else(|| motor.decay(dt))
                    }
                };
                for (f, &f_des) in self.f.iter_mut().zip(&self.desired) {
                    *f = decay.relax(*f, f_des);
                }
                self.time = until;
            }
            if next_event <= tq {
                self.command(self.cur + 1);
            } else {
                break;
            }
        }
    }
}

/// The rotors' lag states at the rows of a [`Runs`] and at their midpoints ([`lag_run`]), from
/// position `first` on: the one sequential part of a prediction, computed ahead of the plant
/// evaluations of a block (which are independent of each other once it is known).
#[derive(Clone, Debug)]
pub struct RotorRun {
    first: usize,
    rotors: usize,
    rows: Vec<f64>,
    mid: Vec<f64>,
}

impl RotorRun {
    /// The rotors of `plant` along `s`, at the rows of `runs`.
    pub fn new(plant: &Plant, s: &Samples, runs: &Runs) -> RotorRun {
        let (rows, mid) = lag_run(plant, s, runs);
        RotorRun { first: 0, rotors: plant.rotors(), rows, mid }
    }

    /// No positions yet, the first to come being `first`, with room for `positions`.
    fn starting_at(first: usize, rotors: usize, positions: usize) -> RotorRun {
        let room = || Vec::with_capacity(positions * rotors);
        RotorRun { first, rotors, rows: room(), mid: room() }
    }

    /// The position after the last one held.
    fn end(&self) -> usize {
        self.first + self.rows.len() / self.rotors.max(1)
    }

    /// The lag states at the row of position `p`, N.
    fn at_row(&self, p: usize) -> &[f64] {
        let i = (p - self.first) * self.rotors;
        &self.rows[i..i + self.rotors]
    }

    /// The lag states at the midpoint after the row of position `p`, N.
    fn at_mid(&self, p: usize) -> &[f64] {
        let i = (p - self.first) * self.rotors;
        &self.mid[i..i + self.rotors]
    }

    /// Forgets the positions before `first`.
    fn forget_before(&mut self, first: usize) {
        let n = (first.max(self.first) - self.first) * self.rotors;
        self.rows.drain(..n);
        self.mid.drain(..n);
        self.first = first.max(self.first);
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
    /// Collective thrust over mass, m/s², per row.
    pub collective: Vec<f64>,
    /// Simpson integral of the predicted angular acceleration within each segment, rad/s.
    pub integral: [Vec<f64>; 3],
}

impl Prediction {
    /// Residual channel `c` (acc_x..z, then dw_x..z: the order of [`super::lsq::CH`]) per row.
    pub fn channel(&self, c: usize) -> &[f64] {
        if c < 3 {
            &self.acc[c]
        } else {
            &self.dw[c - 3]
        }
    }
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
        velocity: s.velocity(k),
        rate: s.gyro_at(k) - plant.gyro_offset(),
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
        velocity: 0.5 * (s.velocity(a) + s.velocity(b)),
        rate: 0.5 * (s.gyro_at(a) + s.gyro_at(b)) - plant.gyro_offset(),
        height: s.height.as_ref().map_or(f64::INFINITY, |h| avg(h[a], h[b])),
        vbat: s.vbat.as_ref().map(|v| avg(v[a], v[b])),
        rotor_speeds: rotors.speeds,
        rotor_accelerations: rotors.accelerations,
        thrust_rates: rotors.thrust_rates,
    }
}

/// Lag-state rates df_i/dt (N/s) at row `k` (`at_mid` false: the central difference of the
/// midpoint states around it) or halfway to row `k + 1` (`at_mid` true: the difference of the row
/// states), written to `out`; zero at the first row of a range (`first`). `p` is row `k`'s
/// position in the [`RotorRun`].
fn thrust_rates_at(s: &Samples, run: &RotorRun, p: usize, k: usize, at_mid: bool, first: bool, out: &mut [f64]) {
    let (a, b, dt) = if at_mid {
        (run.at_row(p), run.at_row(p + 1), s.t[k + 1] - s.t[k])
    } else if first {
        out.fill(0.0);
        return;
    } else {
        // The midpoint state after row j is at (t_j + t_{j+1}) / 2 (the last row's at t_j).
        let t_mid = |j: usize| if j + 1 < s.len() { 0.5 * (s.t[j] + s.t[j + 1]) } else { s.t[j] };
        (run.at_mid(p - 1), run.at_mid(p), t_mid(k) - t_mid(k - 1))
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
pub fn predict_with(plant: &Plant, s: &Samples, with_dw: bool) -> Prediction {
    // The segments cover every row in order, so positions are rows.
    let at = evaluate(plant, s, &Runs::every_row(s), None);
    let dw = if with_dw {
        let [x, y, z] = &at.integral;
        s.derivative.apply_all([x, y, z])
    } else {
        Default::default()
    };
    Prediction { acc: at.acc, dw, collective: at.collective, integral: at.integral }
}

/// The predicted channels at the rows of `runs` ([`Runs::windows`]), flattened `[i * 6 + c]` for
/// the i-th row: acc_x..z, then dw_x..z. The plant is evaluated on the rows of `runs` only, and
/// each range's Simpson integral starts at its first row (the zero-phase derivative does not see
/// the constant).
pub fn predict_rows(plant: &Plant, s: &Samples, runs: &Runs, decays: &DecayCache) -> Vec<f64> {
    let at = evaluate(plant, s, runs, Some(decays));
    let mut out = Vec::with_capacity(runs.rows.len() * 6);
    for (i, &k) in runs.rows.iter().enumerate() {
        let Some((r, p0)) = runs.holding(k) else {
            out.extend([f64::NAN; 6]);
            continue;
        };
        let p = p0 + k - r.start;
        out.extend(at.acc.iter().map(|a| a[p]));
        out.extend(at.integral.iter().map(|x| runs.weights.apply_in(&x[p0..p0 + r.len()], r.start, i)));
    }
    out
}

/// The plant's outputs at the rows of `runs` (by position), and the Simpson integral of the
/// angular acceleration within each range.
///
/// The plant evaluations are independent once the rotors' [`RotorRun`] is known, so those of a
/// block ([`BLOCK`]) run on two halves of its positions at once when a core is free, each giving
/// the Simpson increments of its rows; the integral then sums them in row order.
fn evaluate(plant: &Plant, s: &Samples, runs: &Runs, decays: Option<&DecayCache>) -> RowOutputs {
    evaluate_in_blocks(plant, s, runs, decays, BLOCK)
}

/// The positions of a [`Runs`] whose lag states an evaluation keeps at a time (with the two
/// before and the one after, which their Simpson increments and lag-state rates read): 2 MB for
/// four rotors, against 9.6 MB for every row of a 10-minute flight at 250 Hz.
const BLOCK: usize = 32_768;

/// [`evaluate`] with the lag run advanced `block` positions at a time, each block's plant
/// evaluations done before the lag run goes on; the decays come from `decays` when they are
/// cached there, and are recorded into it when it asks for them ([`DecayCache::look_up`]).
fn evaluate_in_blocks(
    plant: &Plant,
    s: &Samples,
    runs: &Runs,
    decays: Option<&DecayCache>,
    block: usize,
) -> RowOutputs {
    let (cached, record) = decays.map_or((None, false), |c| c.look_up(plant));
    // At most a step per command event and per row queried (twice: the row and its midpoint).
    let steps = match (&cached, record) {
        (Some(d), _) => Steps::Known(&d.steps, 0),
        (None, true) => Steps::Recorded(Vec::with_capacity(s.len() + 2 * runs.len())),
        (None, false) => Steps::Computed,
    };
    let (mut lag, n) = (LagRunner::new(plant, s, steps), runs.len());
    let mut run = RotorRun::starting_at(0, plant.rotors(), n.min(block.saturating_add(3)));
    let mut at = RowOutputs::with_capacity(n);
    for first in (0..n).step_by(block.max(1)) {
        let end = first.saturating_add(block).min(n);
        run.forget_before(first.saturating_sub(2));
        lag.run_positions(runs, (end + 1).min(n), &mut run);
        let parts = super::engine::par_ranges(end - first, |r| {
            evaluate_rows(plant, s, &run, runs, first + r.start..first + r.end)
        });
        for part in parts {
            at.append(part);
        }
    }
    if let (Some(cache), Some(d)) = (decays, lag.recorded()) {
        cache.keep(d);
    }
    for (r, p0) in runs.iter() {
        for p in p0 + 1..p0 + r.len() {
            for c in 0..3 {
                at.integral[c][p] += at.integral[c][p - 1];
            }
        }
    }
    at
}

/// The plant's outputs at a range of positions of a [`Runs`].
struct RowOutputs {
    /// Predicted accelerometer reading, m/s², body.
    acc: [Vec<f64>; 3],
    /// Collective thrust over mass, m/s².
    collective: Vec<f64>,
    /// The Simpson increment of the angular acceleration from the row before (zero at the first
    /// row of a range), rad/s, body; summed into the integral within each range from its first
    /// row by [`evaluate`].
    integral: [Vec<f64>; 3],
}

impl RowOutputs {
    fn zeros(len: usize) -> RowOutputs {
        let z = || [vec![0.0; len], vec![0.0; len], vec![0.0; len]];
        RowOutputs { acc: z(), collective: vec![0.0; len], integral: z() }
    }

    /// No positions yet, with room for `len`.
    fn with_capacity(len: usize) -> RowOutputs {
        let room = || Vec::with_capacity(len);
        RowOutputs { acc: [room(), room(), room()], collective: room(), integral: [room(), room(), room()] }
    }

    /// The positions of `next` after these.
    fn append(&mut self, mut next: RowOutputs) {
        for c in 0..3 {
            self.acc[c].append(&mut next.acc[c]);
            self.integral[c].append(&mut next.integral[c]);
        }
        self.collective.append(&mut next.collective);
    }
}

/// The plant at the positions `range` of `runs`, and halfway to the next row of each range; the
/// Simpson increment of a row needs the row before, which is evaluated again when it lies before
/// `range`.
fn evaluate_rows(plant: &Plant, s: &Samples, run: &RotorRun, runs: &Runs, range: Range<usize>) -> RowOutputs {
    let mut out = RowOutputs::zeros(range.len());
    let mut at = PlantAt::new(plant, s, run);
    for (r, p0) in runs.iter() {
        let (first, end) = (p0.max(range.start), (p0 + r.len()).min(range.end));
        if first >= end {
            continue;
        }
        // raw + 4 mid of the row before, the first part of the Simpson sum.
        let mut before = (first > p0).then(|| at.simpson_part(r, p0, first - 1));
        for p in first..end {
            let (k, i) = (r.start + p - p0, p - range.start);
            let o = at.row(r, p0, p);
            for c in 0..3 {
                out.acc[c][i] = o.acc[c];
            }
            out.collective[i] = o.collective;
            if let Some(part) = before {
                let dt = s.t[k] - s.t[k - 1];
                for (x, (part, raw)) in out.integral.iter_mut().zip(part.iter().zip(&o.raw)) {
                    x[i] = dt / 6.0 * (part + raw);
                }
            }
            let mid = if k + 1 < r.end { at.mid(r, p0, p) } else { [0.0; 3] };
            before = Some(core::array::from_fn(|c| o.raw[c] + 4.0 * mid[c]));
        }
    }
    out
}

/// The plant's outputs at one row.
struct RowOutput {
    /// Predicted accelerometer reading, m/s², body.
    acc: [f64; 3],
    /// Angular acceleration, rad/s², body.
    raw: [f64; 3],
    /// Collective thrust over mass, m/s².
    collective: f64,
}

/// The plant evaluated at positions of a [`Runs`], with its buffers.
struct PlantAt<'a> {
    plant: &'a Plant,
    s: &'a Samples<'a>,
    run: &'a RotorRun,
    /// The plant's thrust buffer, N.
    thrusts: Vec<f64>,
    rotor: RotorBuffers,
}

/// Rotor speeds (rad/s), accelerations (rad/s²) and lag-state rates (N/s) at one evaluation point.
struct RotorBuffers {
    speeds: Vec<f64>,
    accels: Vec<f64>,
    rates: Vec<f64>,
}

impl RotorBuffers {
    /// The rotor state of the buffers (no speeds when none are recorded, `has_w` false).
    fn state(&self, has_w: bool) -> RotorState<'_> {
        let (speeds, accelerations) = if has_w { (&self.speeds[..], &self.accels[..]) } else { (&[][..], &[][..]) };
        RotorState { speeds, accelerations, thrust_rates: &self.rates }
    }
}

impl<'a> PlantAt<'a> {
    fn new(plant: &'a Plant, s: &'a Samples<'a>, run: &'a RotorRun) -> PlantAt<'a> {
        let z = vec![0.0; plant.rotors()];
        let rotor = RotorBuffers { speeds: z.clone(), accels: z.clone(), rates: z.clone() };
        PlantAt { plant, s, run, thrusts: z, rotor }
    }

    /// At position `p` of range `r` (its first row at position `p0`).
    fn row(&mut self, r: &Range<usize>, p0: usize, p: usize) -> RowOutput {
        let (plant, o) = (self.plant, self.evaluate(r, p0, p, false));
        let a = o.specific_force + plant.acc_offset();
        RowOutput {
            acc: [a[0], a[1], a[2]],
            raw: [o.angular_acceleration[0], o.angular_acceleration[1], o.angular_acceleration[2]],
            collective: o.collective_thrust / plant.vehicle().mass(),
        }
    }

    /// The angular acceleration halfway from position `p` of range `r` to the next row, rad/s².
    fn mid(&mut self, r: &Range<usize>, p0: usize, p: usize) -> [f64; 3] {
        let o = self.evaluate(r, p0, p, true);
        [o.angular_acceleration[0], o.angular_acceleration[1], o.angular_acceleration[2]]
    }

    /// The plant at position `p` of range `r`, or halfway to the next row (`at_mid`).
    fn evaluate(&mut self, r: &Range<usize>, p0: usize, p: usize, at_mid: bool) -> PlantOutput {
        let (plant, s) = (self.plant, self.s);
        let k = r.start + p - p0;
        let b = &mut self.rotor;
        rotor_speeds_at(s, k, at_mid.then_some(k + 1), &mut b.speeds, &mut b.accels);
        thrust_rates_at(s, self.run, p, k, at_mid, !at_mid && k == r.start, &mut b.rates);
        let rotors = self.rotor.state(s.w.is_some());
        let (st, lag) = if at_mid {
            (state_mid(plant, s, k, rotors), self.run.at_mid(p))
        } else {
            (state_at(plant, s, k, rotors), self.run.at_row(p))
        };
        plant.evaluate(&st, lag, &Disturbance::default(), &mut self.thrusts)
    }

    /// raw + 4 mid at position `p` (not the last of its range), the first part of the next row's
    /// Simpson increment.
    fn simpson_part(&mut self, r: &Range<usize>, p0: usize, p: usize) -> [f64; 3] {
        let raw = self.row(r, p0, p).raw;
        let mid = self.mid(r, p0, p);
        core::array::from_fn(|c| raw[c] + 4.0 * mid[c])
    }
}

/// Rotor speeds and accelerations at row `k`, or halfway to row `next`.
fn rotor_speeds_at(s: &Samples, k: usize, next: Option<usize>, speeds: &mut [f64], accels: &mut [f64]) {
    let Some(w) = &s.w else { return };
    if next.is_none() {
        s.rotor_accelerations(k, accels);
    }
    for i in 0..speeds.len().min(w.len()) {
        match next {
            None => speeds[i] = w[i][k],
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
    use crate::physics::features::{Channel, Feature, Term};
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
        let (rows, _) = lag_run(&plant, &s, &Runs::every_row(&s));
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

    /// The paper's reference vehicle with a 5 ms command delay and rotor drag: a plant whose lag
    /// run and evaluations read every kind of state.
    fn delayed_plant_with_drag() -> Plant {
        let mut m = VehicleModel::paper_reference();
        m.effects.push(Effect::MotorDelay { delay: 0.005 });
        m.effects.push(Effect::RotorDrag { dx: 0.3, dy: 0.2, dz: 0.1 });
        m.plant().unwrap()
    }

    #[test]
    fn rows_evaluated_in_two_ranges_are_those_of_one_range() {
        let plant = delayed_plant_with_drag();
        let rec = recording(300);
        let s = Samples::new(&rec, 4, &Options::default()).unwrap();
        let runs = Runs::every_row(&s);
        let run = RotorRun::new(&plant, &s, &runs);
        let whole = evaluate_rows(&plant, &s, &run, &runs, 0..s.len());
        let mut split = evaluate_rows(&plant, &s, &run, &runs, 0..137);
        split.append(evaluate_rows(&plant, &s, &run, &runs, 137..s.len()));
        // The second part evaluates the row before it again for its first Simpson increment.
        assert_eq!((&whole.acc, &whole.integral), (&split.acc, &split.integral));
        assert_eq!(whole.collective, split.collective);
        assert!(whole.integral[0][1..].iter().all(|&x| x != 0.0), "every increment was evaluated");
    }

    #[test]
    fn rows_evaluated_in_blocks_are_those_of_one_block() {
        let plant = delayed_plant_with_drag();
        let rec = recording(300);
        let s = Samples::new(&rec, 4, &Options::default()).unwrap();
        let rows: Vec<usize> = (20..280).filter(|k| k % 23 == 0 || (100..140).contains(k)).collect();
        for runs in [Runs::every_row(&s), Runs::windows(&s, &rows)] {
            let one = evaluate_in_blocks(&plant, &s, &runs, None, usize::MAX);
            for block in [1, 2, 7, 64] {
                // Each block reads the lag states of the two positions before it and the one after.
                let b = evaluate_in_blocks(&plant, &s, &runs, None, block);
                let outputs = |o: &RowOutputs| (o.acc.clone(), o.collective.clone(), o.integral.clone());
                assert_eq!(outputs(&b), outputs(&one), "blocks of {block}");
            }
        }
    }

    #[test]
    fn rows_predicted_from_their_windows_are_those_of_the_whole_prediction() {
        let mut m = VehicleModel::paper_reference();
        m.effects.push(Effect::MotorDelay { delay: 0.006 });
        m.effects.push(Effect::RotorDrag { dx: 0.3, dy: 0.2, dz: 0.1 });
        // A term of the lag-state rate, which needs the midpoint state before a window.
        let term = |channel| Term { channel, feature: Feature::CDot, coefficient: 0.05 };
        m.effects.push(Effect::Discovered { terms: vec![term(Channel::DwX), term(Channel::AccZ)] });
        let plant = m.plant().unwrap();
        let mut rec = recording(600);
        // A logging gap, so that windows meet a segment boundary.
        for t in &mut rec.t[300..] {
            *t += 0.1;
        }
        let s = Samples::new(&rec, 4, &Options::default()).unwrap();
        assert_eq!(s.segments.len(), 2);
        let full = predict(&plant, &s);
        // Sparse rows (separate windows), dense rows (merged windows), both segments' edges.
        let rows: Vec<usize> = (20..580).filter(|k| k % 37 == 0 || (250..320).contains(k)).collect();
        let runs = Runs::windows(&s, &rows);
        assert!(runs.len() < s.len() && runs.ranges.len() > 3, "{runs:?}");
        let cache = DecayCache::default();
        let got = predict_rows(&plant, &s, &runs, &cache);
        // Again, recording the decays (their key was looked up before) and then with them cached,
        // and another delay (which must not take them): the same as without a cache, to the bit.
        for _ in 0..2 {
            assert_eq!(predict_rows(&plant, &s, &runs, &cache), got);
        }
        assert_eq!(cache.0.lock().unwrap().kept.len(), 1, "recorded on the second look-up");
        m.effects[0] = Effect::MotorDelay { delay: 0.009 };
        let other = m.plant().unwrap();
        let fresh = predict_rows(&other, &s, &runs, &DecayCache::default());
        for _ in 0..3 {
            assert_eq!(predict_rows(&other, &s, &runs, &cache), fresh);
        }
        assert_ne!(fresh, got);
        for (i, &k) in rows.iter().enumerate() {
            // Equal to rounding: the lag run takes other steps between queried rows, and each
            // range's integral has its own origin.
            for c in 0..3 {
                let (a, b) = (got[i * 6 + c], full.acc[c][k]);
                assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "acc {c} row {k}: {a} against {b}");
                let (a, b) = (got[i * 6 + 3 + c], full.dw[c][k]);
                assert!((a - b).abs() <= 1e-9 * (1.0 + b.abs()), "dw {c} row {k}: {a} against {b}");
            }
        }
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
        assert!(p.dw.iter().all(|c| c[100].abs() < 1e-9));
    }
}
