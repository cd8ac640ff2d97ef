//! Rotor health in flight: a recursive estimator of each rotor's fitness γ_i (the paper's rotor
//! fitness factor: rotor i produces γ_i f(u_i), eq. 3, and the drag torque γ_i τ(u_i), eq. 4) from
//! the gyro, the accelerometer's z axis and the motor commands, with a change detector that names
//! a rotor that suddenly lost thrust. See `docs/multirotor.md`, "Rotor health in flight".
//!
//! No heap, fixed-size storage for N ≤ [`MAX_ROTORS`], bounded cost per tick (O(N²)).
//!
//! # Model
//! Frames and units: body frame x forward, y left, z up; ω in rad/s (body), specific force in
//! m/s² (body, +9.81 on z in hover), torques in N m, thrusts in N, J in kg m² (diagonal), m in kg.
//!
//! Per rotor the *nominal thrust* φ_i is the thrust the commands would give a healthy rotor: f(u_i)
//! of eq. (3), passed through the first-order lag of eq. (7) (α_up rising, α_down falling, stepped
//! exactly as [`crate::rate_control::LagDecay`]). The rotor really gives γ_i φ_i, so with the
//! columns of eq. (1N) evaluated at the nominal thrusts,
//!
//! `b_i = (y_i φ_i, −x_i φ_i, φ_i, s_i κ(φ_i) φ_i)` (roll, pitch, collective thrust, yaw rows),
//!
//! the rigid body gives `y = Σ_i γ_i b_i = H γ`, with the measured
//!
//! * torque rows: `J ω̇ + ω × Jω` (eq. 6 rearranged), ω̇ the finite difference (ω_k − ω_{k−1}) / Ts
//!   and ω the mean of the two samples, against the columns at the mean nominal thrust over the
//!   interval;
//! * thrust row (only when an accelerometer z is given): `m a_z`, against the columns at the
//!   nominal thrust of the sample.
//!
//! Both sides are low-passed by the same first-order filter (time constant
//! [`HealthConfig::filter_time`]; the model is linear in γ, so for constant γ filtered y = filtered
//! H γ exactly): the derivative is a filtered derivative, `s / (τ_f s + 1)` of ω in discrete form.
//! The innovation `e = y − H γ̂ = τ_meas − τ_pred(γ̂)` is linear in the thrust deficits:
//! `e = Σ_i (γ_i − γ̂_i) b_i`.
//!
//! # Estimator
//! A Kalman filter with random-walk γ (process noise [`HealthConfig::random_walk`]² Ts per tick and
//! rotor), updated row by row (scalar updates, O(N²) each), the measurement variance of each row the
//! long-run variance of its filtered noise (see [`HealthConfig`]). After each update γ̂ is clamped to
//! [0, [`GAMMA_MAX`]] and the covariance is bounded: symmetrized, its diagonal kept within
//! [[`P_MIN`], [`P_MAX`]] (a too large variance is brought down by scaling its row and column,
//! which keeps P positive semi-definite), and reset to `P0 I` if anything in it is not finite.
//! A non-finite input skips the step (the estimates stay; the motor model follows the held commands; the
//! next finite sample restarts the rate difference) and is counted ([`RotorHealthEstimator::skipped`]).
//!
//! # Detector
//! One one-sided CUSUM per rotor for a sudden loss of at least [`HealthConfig::smallest_loss`] (δ):
//! with the whitened innovation ẽ and rotor i's whitened column b̃_i, the log-likelihood ratio of
//! "rotor i lost δ" against "healthy" is `λ_i = −δ b̃_iᵀ ẽ − δ² ‖b̃_i‖² / 2`, and
//! `g_i ← max(0, g_i + λ_i)`. An alarm is raised when some `g_i` exceeds
//! [`HealthConfig::alarm_threshold`] h (nats: the mean time between false alarms on a healthy
//! vehicle is about e^h ticks when the noise model holds). The rotor is the one of largest `g_i`; its
//! new fitness is the maximum-likelihood jump over the samples since its `g_i` was last zero,
//! `γ̂_i − δ̂`, `δ̂ = −Σ b̃_iᵀ ẽ / Σ ‖b̃_i‖²`. On an alarm γ̂_i is set to it, rotor i's variance is
//! reopened to [`P_MAX`] (its covariances zeroed) so that the Kalman filter refines it, and every
//! CUSUM restarts. The estimator is armed after five times the slowest start-up transient (the
//! filter's τ_f, the motors' α_up and α_down: the nominal thrusts start at the steady state of the
//! first commands, which the motors need not be at). Until then the CUSUMs are held at zero and the
//! Kalman filter does not update: the rows do not yet follow the model, and on six or more rotors
//! an early error in a direction the flight hardly excites would stay for seconds.
//!
//! # What can and cannot be observed
//! The measurement has 3 rows (torques only) or 4 (with the accelerometer z). γ is observable
//! only in the directions the columns span:
//! * without the accelerometer a uniform loss (all γ_i scaled alike) changes no torque at hover and
//!   is not observable (on a quad the torque rows at hover are 3 equations for 4 unknowns);
//! * a quad with the accelerometer: the four columns at hover are independent, every γ_i is
//!   observable;
//! * six or more rotors: 4 rows cannot separate N > 4 fitness factors from one tick, nor from
//!   steady hover; only excitation (changing thrusts) separates them. Where the data says nothing,
//!   γ̂ stays at its last estimate (the random walk adds variance, bounded by [`P_MAX`]), which
//!   starts at the prior 1. A *single* rotor's loss is still detected and named, because any two
//!   columns of a frame with distinct rotor positions are independent: the detector tests one rotor
//!   at a time, which needs only that.
//!
//! Only losses are detected (one-sided); a slow drift is followed by the Kalman filter alone.
//!
//! The estimator only estimates: handing γ̂ to the allocator ([`crate::multirotor::Multirotor::set_fitness`],
//! and [`crate::multirotor::Multirotor::set_failed`] below [`HealthConfig::failed_below`]) is the
//! caller's.

// Per-rotor arrays are indexed side by side over 0..N with N provably at most 12.
#![allow(clippy::needless_range_loop)]

use crate::error::{check_finite, Error};
use crate::multirotor::{Multirotor, PerRotor, MAX_ROTORS};
use crate::rate_control::{validate_inertia, LagDecay, MotorTimeConstants};
use crate::rotor::RotorModel;
use crate::scalar::{all_finite, clamp, finite, max};
use crate::Real;
use nalgebra::Vector3;

/// The largest fitness the estimate may take (a rotor stronger than its model by 10 %).
pub const GAMMA_MAX: f64 = 1.1;
/// The prior variance of γ (and of a reset covariance).
pub const P0: f64 = 0.01;
/// The largest variance of γ the covariance may hold (σ = 0.5).
pub const P_MAX: f64 = 0.25;
/// The smallest variance of γ the covariance may hold (keeps the filter able to move).
pub const P_MIN: f64 = 1e-8;

/// The rows of the measurement, in the order of eq. (1N).
const ROWS: usize = 4;
const THRUST_ROW: usize = 2;

/// The estimator's parameters (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HealthConfig<T: Real> {
    /// Mass m, kg.
    pub mass: T,
    /// Diagonal inertia J, kg m².
    pub inertia: Vector3<T>,
    /// Motor time constants of eq. (7).
    pub motor: MotorTimeConstants<T>,
    /// Sample time Ts, s (one [`RotorHealthEstimator::step`] per sample).
    pub sample_time: T,
    /// Time constant τ_f of the low-pass on both sides of the model, s.
    pub filter_time: T,
    /// Gyro white-noise standard deviation per sample, rad/s.
    pub gyro_noise: T,
    /// Accelerometer white-noise standard deviation per sample, m/s².
    pub acc_noise: T,
    /// The model error of the torque rows as white noise per sample, N m (unmodelled rotor and
    /// airframe dynamics; added in quadrature to the gyro's share).
    pub torque_floor: T,
    /// The model error of the thrust row as white noise per sample, N.
    pub thrust_floor: T,
    /// Random-walk intensity of γ, 1/√s.
    pub random_walk: T,
    /// The smallest sudden loss of fitness the detector tests for, δ (dimensionless, > 0).
    pub smallest_loss: T,
    /// The CUSUM alarm threshold h, nats (> 0).
    pub alarm_threshold: T,
    /// Below this estimated fitness the caller should treat the rotor as failed.
    pub failed_below: T,
}

impl<T: Real> HealthConfig<T> {
    /// The defaults for a vehicle of mass `mass` kg and inertia `inertia` kg m², motors `motor`,
    /// sampled every `sample_time` s with gyro and accelerometer noise `gyro_noise` rad/s and
    /// `acc_noise` m/s² per sample: τ_f = 10 Ts, model-error floors of 2 % of the hover thrust
    /// (thrust row) and that times 5 mm (torque rows) per sample, random walk 0.01/√s, δ = 0.1,
    /// h = ln(10⁶ s / Ts) (a false alarm per 10⁶ s of flight when the noise model holds),
    /// failed below 0.05.
    pub fn new(
        mass: T,
        inertia: Vector3<T>,
        motor: MotorTimeConstants<T>,
        sample_time: T,
        gyro_noise: T,
        acc_noise: T,
    ) -> Self {
        let floor = T::lit(0.02) * mass * T::lit(crate::GRAVITY);
        Self {
            mass,
            inertia,
            motor,
            sample_time,
            filter_time: T::lit(10.0) * sample_time,
            gyro_noise,
            acc_noise,
            torque_floor: floor * T::lit(0.005),
            thrust_floor: floor,
            random_walk: T::lit(0.01),
            smallest_loss: T::lit(0.1),
            alarm_threshold: (T::lit(1e6) / sample_time).ln(),
            failed_below: T::lit(0.05),
        }
    }

    fn validate(&self) -> Result<(), Error> {
        let values = [
            self.mass,
            self.sample_time,
            self.filter_time,
            self.gyro_noise,
            self.acc_noise,
            self.torque_floor,
            self.thrust_floor,
            self.random_walk,
            self.smallest_loss,
            self.alarm_threshold,
            self.failed_below,
        ];
        check_finite(&values)?;
        validate_inertia(&self.inertia)?;
        if self.mass <= T::zero() {
            return Err(Error::InvalidMass);
        }
        if self.sample_time <= T::zero() || self.filter_time < T::zero() {
            return Err(Error::InvalidSampleTime);
        }
        let noise = [self.gyro_noise, self.acc_noise, self.torque_floor, self.thrust_floor, self.random_walk];
        if noise.iter().any(|&x| x < T::zero())
            || self.smallest_loss <= T::zero()
            || self.alarm_threshold <= T::zero()
            || !(T::zero()..=T::one()).contains(&self.failed_below)
        {
            return Err(Error::InvalidGain);
        }
        Ok(())
    }

    /// The time from the first sample after which the estimator is armed (Kalman updates and
    /// CUSUMs), s: five times the slowest of the start-up transients, the filters' τ_f and the
    /// nominal thrusts' α_up, α_down (eq. 7; they start at the steady state of the first commands,
    /// which the motors need not be at).
    fn arming_time(&self) -> T {
        let slowest = self.filter_time.max(self.motor.alpha_up).max(self.motor.alpha_down);
        T::lit(5.0) * slowest
    }

    /// The filter coefficient a = Ts / (τ_f + Ts) of `x ← x + a (raw − x)`.
    fn filter_gain(&self) -> T {
        self.sample_time / (self.filter_time + self.sample_time)
    }

    /// The variance given to each filtered row per sample. The filter correlates the noise over
    /// about 1/a samples, so a white share is given its unfiltered (long-run) variance: n
    /// correlated samples then weigh as n raw ones, not as n independent ones of the smaller
    /// filtered variance: torque rows `2 a (J σ_g / Ts)² + σ_τ²`, thrust row `(m σ_a)² + σ_F²`. The gyro's
    /// share is the filtered derivative of white noise, which has no long-run variance (it
    /// telescopes), so it gets about its per-sample variance, 2a/(2 − a) (J σ_g / Ts)² ≤ 2a (J σ_g / Ts)².
    fn row_variance(&self) -> [T; ROWS] {
        let a = self.filter_gain();
        let j = self.inertia;
        let gyro = |ji: T| {
            let s = ji * self.gyro_noise / self.sample_time;
            T::lit(2.0) * a * s * s + self.torque_floor * self.torque_floor
        };
        let m = self.mass * self.acc_noise;
        let thrust = m * m + self.thrust_floor * self.thrust_floor;
        // A zero variance (perfect sensors, no floor) is kept strictly positive.
        let tiny = T::lit(1e-12);
        [max(gyro(j.x), tiny), max(gyro(j.y), tiny), max(thrust, tiny), max(gyro(j.z), tiny)]
    }
}

/// One sample for the estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HealthInput<T: Real> {
    /// The gyro's body rates ω at this tick, rad/s.
    pub rate: Vector3<T>,
    /// The accelerometer's specific force along body z at this tick, m/s²; `None`: the thrust row
    /// is not used (a uniform loss is then not observable).
    pub specific_force_z: Option<T>,
    /// The motor commands u_i sent at this tick (held until the next one); entries ≥ N ignored.
    pub commands: PerRotor<T>,
}

/// A detected sudden loss.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection<T: Real> {
    /// The rotor index (0..N).
    pub rotor: usize,
    /// The tick of the alarm, counted from the first step after the last reset (tick 0).
    pub tick: u64,
    /// The alarm time, `tick · Ts` s.
    pub time: T,
    /// The fitness estimated at the alarm.
    pub gamma: T,
}

/// The recursive rotor-health estimator (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorHealthEstimator<T: Real> {
    config: HealthConfig<T>,
    count: usize,
    /// Rotor positions x_i, y_i, m.
    px: PerRotor<T>,
    py: PerRotor<T>,
    directions: PerRotor<T>,
    model: RotorModel<T>,
    decay: LagDecay<T>,
    gain: T,
    variance: [T; ROWS],
    gamma: PerRotor<T>,
    p: [PerRotor<T>; MAX_ROTORS],
    state: Track<T>,
    cusum: PerRotor<T>,
    jump_num: PerRotor<T>,
    jump_den: PerRotor<T>,
    tick: u64,
    skipped: u64,
    last: Option<Detection<T>>,
}

/// The signals carried from one tick to the next.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Track<T: Real> {
    /// The nominal thrusts are initialized (a first finite sample was seen).
    started: bool,
    /// The last sample's rate, `None` after a skipped sample.
    rate: Option<Vector3<T>>,
    commands: PerRotor<T>,
    nominal: PerRotor<T>,
    /// Filtered measurement y and columns b_i (per row).
    y: [T; ROWS],
    h: [PerRotor<T>; ROWS],
    filtered: bool,
}

impl<T: Real> Track<T> {
    fn new() -> Self {
        let z = [T::zero(); MAX_ROTORS];
        Self {
            started: false,
            rate: None,
            commands: z,
            nominal: z,
            y: [T::zero(); ROWS],
            h: [z; ROWS],
            filtered: false,
        }
    }
}

impl<T: Real> RotorHealthEstimator<T> {
    /// An estimator for the rotors of `frame` (positions, drag-torque signs and motor model; the
    /// frame's fitness is the starting estimate, its failed rotors start at 0). Refused when a
    /// parameter is out of range ([`Error::InvalidMass`], [`Error::InvalidInertia`],
    /// [`Error::InvalidSampleTime`], [`Error::InvalidGain`] for a negative noise or a non-positive
    /// δ or h, [`Error::NonFiniteParameter`]).
    pub fn new(frame: &Multirotor<T>, config: HealthConfig<T>) -> Result<Self, Error> {
        config.validate()?;
        let n = frame.len().min(MAX_ROTORS);
        let mut px = [T::zero(); MAX_ROTORS];
        let mut py = [T::zero(); MAX_ROTORS];
        for i in 0..n {
            let p = frame.position(i).unwrap_or([T::zero(); 2]);
            (px[i], py[i]) = (p[0], p[1]);
        }
        let mut e = Self {
            config,
            count: n,
            px,
            py,
            directions: *frame.directions(),
            model: *frame.model(),
            decay: config.motor.decay(config.sample_time),
            gain: config.filter_gain(),
            variance: config.row_variance(),
            gamma: [T::zero(); MAX_ROTORS],
            p: [[T::zero(); MAX_ROTORS]; MAX_ROTORS],
            state: Track::new(),
            cusum: [T::zero(); MAX_ROTORS],
            jump_num: [T::zero(); MAX_ROTORS],
            jump_den: [T::zero(); MAX_ROTORS],
            tick: 0,
            skipped: 0,
            last: None,
        };
        let start: PerRotor<T> =
            core::array::from_fn(|i| if frame.working(i) { frame.fitness()[i] } else { T::zero() });
        e.reset(&start);
        Ok(e)
    }

    /// Restarts from the fitness estimates `gamma` (clamped to [0, [`GAMMA_MAX`]]; a non-finite
    /// entry becomes 1) with covariance `P0 I`, no history, no detection, tick 0.
    pub fn reset(&mut self, gamma: &PerRotor<T>) {
        for i in 0..MAX_ROTORS {
            let g = if finite(gamma[i]) { gamma[i] } else { T::one() };
            self.gamma[i] = if i < self.n() { clamp(g, T::zero(), T::lit(GAMMA_MAX)) } else { T::zero() };
        }
        self.reset_covariance();
        self.state = Track::new();
        self.restart_cusum();
        (self.tick, self.skipped, self.last) = (0, 0, None);
    }

    /// The number of rotors N.
    pub fn len(&self) -> usize {
        self.count
    }

    /// N, provably at most [`MAX_ROTORS`] (so that loops up to it index the arrays without checks).
    fn n(&self) -> usize {
        self.count.min(MAX_ROTORS)
    }

    /// Always `false` (a frame has at least four rotors).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The parameters.
    pub fn config(&self) -> &HealthConfig<T> {
        &self.config
    }

    /// The fitness estimates γ̂_i in [0, [`GAMMA_MAX`]] (entries ≥ N are 0).
    pub fn gamma(&self) -> &PerRotor<T> {
        &self.gamma
    }

    /// The variance of each γ̂_i, in [[`P_MIN`], [`P_MAX`]].
    pub fn variance(&self) -> PerRotor<T> {
        core::array::from_fn(|i| self.p[i][i])
    }

    /// `true` when γ̂_i is below [`HealthConfig::failed_below`] (`false` for an index ≥ N).
    pub fn failed(&self, rotor: usize) -> bool {
        rotor < self.n() && self.gamma.get(rotor).is_some_and(|&g| g < self.config.failed_below)
    }

    /// The CUSUM statistics g_i, nats.
    pub fn cusum(&self) -> &PerRotor<T> {
        &self.cusum
    }

    /// The last detection since the reset, if any.
    pub fn detection(&self) -> Option<Detection<T>> {
        self.last
    }

    /// Steps taken since the reset (skipped ones included).
    pub fn ticks(&self) -> u64 {
        self.tick
    }

    /// Steps skipped for a non-finite input since the reset.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }

    /// One sample. Returns the detection raised at this tick, if any. A non-finite rate,
    /// specific force or command (of rotors 0..N) skips the step, counts it and returns
    /// [`Error::NonFiniteInput`]: the estimates, covariance and CUSUMs stay as they are, the nominal
    /// thrusts follow the last finite commands (held, as the motors hold them), and the next finite
    /// sample restarts the rate difference instead of differencing across the gap.
    pub fn step(&mut self, input: &HealthInput<T>) -> Result<Option<Detection<T>>, Error> {
        let n = self.n();
        let tick = self.tick;
        self.tick += 1;
        let acc_ok = input.specific_force_z.is_none_or(finite);
        if !all_finite(input.rate.as_slice()) || !acc_ok || !all_finite(&input.commands[..n]) {
            self.skipped += 1;
            if self.state.started {
                self.advance();
            }
            self.state.rate = None;
            return Err(Error::NonFiniteInput);
        }
        if !self.state.started {
            self.start(input);
            return Ok(None);
        }
        let Some(previous) = self.state.rate else {
            self.advance();
            self.hold(input);
            return Ok(None);
        };
        let (raw_y, raw_h) = self.measure(input, previous);
        let rows = self.filter(&raw_y, &raw_h, input.specific_force_z.is_some());
        self.predict();
        let armed = T::lit(tick as f64) * self.config.sample_time >= self.config.arming_time();
        let alarm = self.detect(rows, armed);
        if armed {
            self.update(rows);
        }
        self.hold(input);
        let detection = alarm.map(|rotor| self.raise(rotor, tick));
        Ok(detection)
    }

    /// The first sample: nominal thrusts at the steady state of the commands.
    fn start(&mut self, input: &HealthInput<T>) {
        self.state.started = true;
        for i in 0..self.n() {
            self.state.nominal[i] = self.model.thrust(input.commands[i]);
        }
        self.hold(input);
    }

    /// Keeps this sample's rate and commands (held until the next sample).
    fn hold(&mut self, input: &HealthInput<T>) {
        self.state.rate = Some(input.rate);
        self.state.commands = input.commands;
    }

    /// Advances the nominal thrusts over one sample with the held commands (eq. 7, exact step).
    fn advance(&mut self) {
        for i in 0..self.n() {
            let target = self.model.thrust(self.state.commands[i]);
            self.state.nominal[i] = self.decay.relax(self.state.nominal[i], target);
        }
    }

    /// The unfiltered measurement (J ω̇ + ω × Jω, m a_z) of the interval from the sample with rate
    /// `previous` to this one, and the columns b_i (module documentation), advancing the nominal
    /// thrusts by eq. (7).
    fn measure(&mut self, input: &HealthInput<T>, previous: Vector3<T>) -> ([T; ROWS], [PerRotor<T>; ROWS]) {
        let c = &self.config;
        let w = (input.rate + previous) * T::lit(0.5);
        let jw = c.inertia.component_mul(&w);
        let torque = c.inertia.component_mul(&((input.rate - previous) / c.sample_time)) + w.cross(&jw);
        let thrust = input.specific_force_z.map_or(T::zero(), |a| c.mass * a);
        let y = [torque.x, torque.y, thrust, torque.z];
        let before = self.state.nominal;
        self.advance();
        let mut h = [[T::zero(); MAX_ROTORS]; ROWS];
        for i in 0..self.n() {
            let after = self.state.nominal[i];
            let mid = (before[i] + after) * T::lit(0.5);
            h[0][i] = self.py[i] * mid;
            h[1][i] = -self.px[i] * mid;
            h[THRUST_ROW][i] = after;
            h[3][i] = self.directions[i] * self.model.fitted_kappa(mid) * mid;
        }
        (y, h)
    }

    /// Low-passes y and the columns (the first sample initializes the filters); returns how many
    /// rows are used (4 with the thrust row, else the three torque rows, in the order 0, 1, 3).
    fn filter(&mut self, y: &[T; ROWS], h: &[PerRotor<T>; ROWS], thrust: bool) -> Rows {
        let a = if self.state.filtered { self.gain } else { T::one() };
        self.state.filtered = true;
        for r in 0..ROWS {
            self.state.y[r] += a * (y[r] - self.state.y[r]);
            for i in 0..self.n() {
                self.state.h[r][i] += a * (h[r][i] - self.state.h[r][i]);
            }
        }
        Rows { thrust }
    }

    /// The random walk: P_ii += q² Ts.
    fn predict(&mut self) {
        let q = self.config.random_walk * self.config.random_walk * self.config.sample_time;
        for i in 0..self.n() {
            self.p[i][i] += q;
        }
    }

    /// The whitened innovation of row r and its column, ẽ_r and b̃_r,i.
    fn innovation(&self, r: usize) -> (T, T) {
        let mut predicted = T::zero();
        for i in 0..self.n() {
            predicted += self.state.h[r][i] * self.gamma[i];
        }
        let scale = T::one() / self.variance[r].sqrt();
        ((self.state.y[r] - predicted) * scale, scale)
    }

    /// The CUSUMs (module documentation); the rotor of the largest one above h. Before the
    /// detector is armed the CUSUMs are held at zero, so that the start-up transient of the filters
    /// and of the Kalman filter is not accumulated into an alarm at the arming tick.
    fn detect(&mut self, rows: Rows, armed: bool) -> Option<usize> {
        if !armed {
            self.restart_cusum();
            return None;
        }
        let d = self.config.smallest_loss;
        let mut corr = [T::zero(); MAX_ROTORS];
        let mut norm = [T::zero(); MAX_ROTORS];
        for r in rows.iter() {
            let (e, scale) = self.innovation(r);
            for i in 0..self.n() {
                let b = self.state.h[r][i] * scale;
                corr[i] += b * e;
                norm[i] += b * b;
            }
        }
        let mut best: Option<usize> = None;
        for i in 0..self.n() {
            let llr = -d * corr[i] - d * d * norm[i] * T::lit(0.5);
            let g = self.cusum[i] + llr;
            if g <= T::zero() || !finite(g) {
                (self.cusum[i], self.jump_num[i], self.jump_den[i]) = (T::zero(), T::zero(), T::zero());
                continue;
            }
            self.cusum[i] = g;
            self.jump_num[i] += corr[i];
            self.jump_den[i] += norm[i];
            let above = g > self.config.alarm_threshold && self.gamma[i] >= self.config.failed_below;
            if above && best.is_none_or(|b| self.cusum.get(b).is_none_or(|&gb| g > gb)) {
                best = Some(i);
            }
        }
        best
    }

    /// The Kalman measurement update, one row at a time, then the bounds.
    fn update(&mut self, rows: Rows) {
        let n = self.n();
        for r in rows.iter() {
            let (e, scale) = self.innovation(r);
            let mut h = [T::zero(); MAX_ROTORS];
            for i in 0..n {
                h[i] = self.state.h[r][i] * scale;
            }
            // Ph, hᵀPh + 1 (the whitened row has unit variance).
            let mut ph = [T::zero(); MAX_ROTORS];
            for i in 0..n {
                for j in 0..n {
                    ph[i] += self.p[i][j] * h[j];
                }
            }
            let mut s = T::one();
            for i in 0..n {
                s += h[i] * ph[i];
            }
            let inv = T::one() / s;
            for i in 0..n {
                self.gamma[i] += ph[i] * inv * e;
                for j in 0..n {
                    self.p[i][j] -= ph[i] * ph[j] * inv;
                }
            }
        }
        self.bound();
    }

    /// γ̂ into [0, γ_max]; P symmetric, its diagonal within [P_MIN, P_MAX], reset if not finite.
    fn bound(&mut self) {
        let n = self.n();
        let finite_p = (0..n).all(|i| all_finite(&self.p[i][..n]));
        if !finite_p || !all_finite(&self.gamma[..n]) {
            self.reset_covariance();
        }
        for i in 0..n {
            let g = if finite(self.gamma[i]) { self.gamma[i] } else { T::one() };
            self.gamma[i] = clamp(g, T::zero(), T::lit(GAMMA_MAX));
        }
        for i in 0..n {
            for j in 0..i {
                let m = (self.p[i][j] + self.p[j][i]) * T::lit(0.5);
                (self.p[i][j], self.p[j][i]) = (m, m);
            }
        }
        for i in 0..n {
            if self.p[i][i] < T::lit(P_MIN) {
                self.p[i][i] = T::lit(P_MIN);
            }
            if self.p[i][i] > T::lit(P_MAX) {
                let s = (T::lit(P_MAX) / self.p[i][i]).sqrt();
                for j in 0..n {
                    self.p[i][j] *= s;
                    self.p[j][i] *= s;
                }
                self.p[i][i] = T::lit(P_MAX);
            }
        }
    }

    fn reset_covariance(&mut self) {
        self.p = [[T::zero(); MAX_ROTORS]; MAX_ROTORS];
        for i in 0..self.n() {
            self.p[i][i] = T::lit(P0);
        }
    }

    fn restart_cusum(&mut self) {
        self.cusum = [T::zero(); MAX_ROTORS];
        self.jump_num = [T::zero(); MAX_ROTORS];
        self.jump_den = [T::zero(); MAX_ROTORS];
    }

    /// The alarm on `rotor` at `tick`: its maximum-likelihood jump, its variance reopened, every
    /// CUSUM restarted.
    fn raise(&mut self, rotor: usize, tick: u64) -> Detection<T> {
        let r = rotor.min(MAX_ROTORS - 1);
        let jump = if self.jump_den[r] > T::zero() { -self.jump_num[r] / self.jump_den[r] } else { T::zero() };
        let g = clamp(self.gamma[r] - jump, T::zero(), T::lit(GAMMA_MAX));
        self.gamma[r] = if finite(g) { g } else { self.gamma[r] };
        for j in 0..self.n() {
            self.p[r][j] = T::zero();
            self.p[j][r] = T::zero();
        }
        self.p[r][r] = T::lit(P_MAX);
        self.restart_cusum();
        let d = Detection { rotor: r, tick, time: T::lit(tick as f64) * self.config.sample_time, gamma: self.gamma[r] };
        self.last = Some(d);
        d
    }
}

/// The rows a step uses.
#[derive(Clone, Copy, Debug)]
struct Rows {
    thrust: bool,
}

impl Rows {
    fn iter(self) -> impl Iterator<Item = usize> {
        (0..ROWS).filter(move |&r| r != THRUST_ROW || self.thrust)
    }
}

#[cfg(test)]
mod tests;
