//! ULog topics → a spec recording: topic selection, units, frames, timestamps and resampling.

use super::frames::{frd_to_flu, nlerp, px4_attitude_to_spec};
use super::{Topic, ULogData, ULogError};
use crate::recording::Recording;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The clock the recording is sampled on.
#[derive(Clone, Debug, PartialEq)]
pub enum Clock {
    /// The motor-command topic's own timestamps (commands exact, sensors interpolated).
    Motors,
    /// A uniform rate, Hz (commands held, sensors interpolated).
    Uniform(f64),
}

/// What `pos_z` (height above the ground plane z = 0) is measured from.
#[derive(Clone, Debug, PartialEq)]
pub enum HeightReference {
    /// `−z` of `vehicle_local_position` relative to its value on the ground before take-off
    /// (median while `vehicle_land_detected.landed` before the first take-off; the first valid
    /// sample when the log has no land detector).
    Takeoff,
    /// `dist_bottom` of `vehicle_local_position` (range finder or terrain estimate), missing where
    /// `dist_bottom_valid` is false.
    DistBottom,
    /// `−z` of `vehicle_local_position` as logged (height above the estimator's origin).
    Origin,
}

/// Where gyro and accelerometer come from.
#[derive(Clone, Debug, PartialEq)]
pub enum ImuSource {
    /// `sensor_combined` when logged, else `vehicle_angular_velocity` / `vehicle_acceleration`.
    Auto,
    /// `sensor_combined` (`gyro_rad`, `accelerometer_m_s2`): calibrated, not low-pass filtered,
    /// not bias-corrected by the estimator.
    SensorCombined,
    /// `vehicle_angular_velocity` and `vehicle_acceleration`: bias-corrected by the estimator and
    /// low-pass filtered by the firmware (IMU_GYRO_CUTOFF, IMU_ACCEL_CUTOFF).
    VehicleTopics,
}

/// Where the motor commands come from.
#[derive(Clone, Debug, PartialEq)]
pub enum MotorSource {
    /// `actuator_motors` when logged, else `actuator_outputs` instance 0.
    Auto,
    /// `actuator_motors` instance 0 (PX4 ≥ 1.13): `control[i]`, normalised to [0, 1].
    ActuatorMotors,
    /// `actuator_outputs` (PWM, µs), normalised by the PWM range of the log's parameters.
    ActuatorOutputs {
        /// Multi-instance id of the topic (0: usually the main outputs).
        instance: u8,
        /// Output channels, 0-based, one per rotor in rotor order; `None`: the channels whose
        /// `PWM_MAIN_FUNCn` is a motor function (PX4 ≥ 1.13), else channels 0..N−1.
        channels: Option<Vec<usize>>,
    },
}

/// Options of [`convert`].
#[derive(Clone, Debug, PartialEq)]
pub struct ConvertOptions {
    /// The recording's clock.
    pub clock: Clock,
    /// What `pos_z` is measured from.
    pub height: HeightReference,
    /// Gyro and accelerometer source.
    pub imu: ImuSource,
    /// Motor command source.
    pub motors: MotorSource,
    /// Number of rotors; `None`: `CA_ROTOR_COUNT`, else the channels of `actuator_motors` that are
    /// ever finite, else 4.
    pub rotors: Option<usize>,
    /// A sensor value is interpolated only between samples at most this many median sample
    /// periods of its topic apart; rows that would need a longer gap for a required channel are
    /// dropped, optional channels are left missing there.
    pub max_gap_factor: f64,
    /// Keep only the rows where the vehicle is airborne (see [`airborne`]); every PX4 log starts
    /// and ends on the ground, where the flight model does not hold.
    pub airborne_only: bool,
}

impl Default for ConvertOptions {
    fn default() -> Self {
        ConvertOptions {
            clock: Clock::Motors,
            height: HeightReference::Takeoff,
            imu: ImuSource::Auto,
            motors: MotorSource::Auto,
            rotors: None,
            max_gap_factor: 5.0,
            airborne_only: false,
        }
    }
}

/// A converted recording and what the conversion did.
#[derive(Clone, Debug, PartialEq)]
pub struct Converted {
    /// The recording, spec frames and units, `t` in s from the first row.
    pub recording: Recording,
    /// The command range of `u` (`u_min`, `u_max`), for the model.
    pub command_range: (f64, f64),
    /// Boot time of the first row, µs (t = 0).
    pub t0_us: f64,
    /// One line per choice made (topics, fields, ranges, dropped rows), for the user.
    pub notes: Vec<String>,
}

/// Converts with [`ConvertOptions::default`] and returns the recording only.
pub fn to_recording(data: &ULogData) -> Result<Recording, ULogError> {
    convert(data, &ConvertOptions::default()).map(|c| c.recording)
}

/// Maps the log's topics to a spec recording (see `docs/real-data.md` for the mapping).
pub fn convert(data: &ULogData, opts: &ConvertOptions) -> Result<Converted, ULogError> {
    if data.topics.is_empty() {
        let why = data.incomplete.as_deref().map_or(String::new(), |w| format!(" ({w})"));
        return Err(ULogError::new(format!(
            "the log holds no logged topic at all{why}: a truncated or empty log (only its header and definitions?)"
        )));
    }
    let mut notes = Vec::new();
    let gap = opts.max_gap_factor;
    let (motors, command_range) = motor_series(data, opts, &mut notes)?;
    let n = motors.v.len();
    let (gyro, acc) = imu_series(data, &opts.imu, gap, &mut notes)?;
    let att = data
        .topic("vehicle_attitude", 0)
        .ok_or_else(|| ULogError::new("the log has no vehicle_attitude topic (attitude is required)"))?;
    let t_att = att.sample_time_us()?.to_vec();
    let qs: Vec<&[f64]> = (0..4).map(|i| att.require(&format!("q[{i}]"))).collect::<Result<_, _>>()?;
    let mut qcols: Vec<Vec<f64>> = (0..4).map(|_| Vec::with_capacity(t_att.len())).collect();
    for (((&w, &x), &y), &z) in qs[0].iter().zip(qs[1]).zip(qs[2]).zip(qs[3]) {
        let q = px4_attitude_to_spec(&Quaternion::new(w, x, y, z)).map_or([f64::NAN; 4], |q| [q.w, q.i, q.j, q.k]);
        for (col, c) in qcols.iter_mut().zip(q) {
            col.push(c);
        }
    }
    let q = Series::new("vehicle_attitude.q", t_att, qcols, Interp::Quaternion, gap)?;
    notes.push(format!("attitude: vehicle_attitude[0].q (FRD→NED) as (w, x, −y, −z) (FLU→NWU), {}", time_note(att)));

    let (pos, vel) = local_position_series(data, &opts.height, gap, &mut notes)?;
    let vbat = battery_series(data, gap, &mut notes)?;
    let w = esc_series(data, n, gap, &mut notes)?;

    // The clock, restricted to where every required channel has data.
    let required = [&motors, &gyro, &acc, &q];
    let start = required.iter().map(|s| s.t[0]).fold(f64::MIN, f64::max);
    let end = required.iter().map(|s| *s.t.last().unwrap_or(&f64::MIN)).fold(f64::MAX, f64::min);
    if end <= start {
        return Err(ULogError::new("motor commands, gyro, accelerometer and attitude do not overlap in time"));
    }
    let clock: Vec<f64> = match opts.clock {
        Clock::Motors => motors.t.iter().copied().filter(|&t| t >= start && t <= end).collect(),
        Clock::Uniform(hz) => {
            if !(hz.is_finite() && hz > 0.0) {
                return Err(ULogError::new(format!("uniform clock rate must be positive, got {hz}")));
            }
            let dt = 1e6 / hz;
            let count = ((end - start) / dt).floor() as usize + 1;
            (0..count).map(|k| start + k as f64 * dt).collect()
        }
    };
    notes.push(match opts.clock {
        Clock::Motors => format!("clock: the motor-command timestamps ({:.1} Hz median)", 1e6 / motors.median_dt),
        Clock::Uniform(hz) => format!("clock: uniform {hz} Hz"),
    });

    let mut rec = Recording { u: vec![Vec::new(); n], ..Recording::default() };
    let mut pos_cols: [Vec<f64>; 3] = Default::default();
    let mut vel_cols: [Vec<f64>; 3] = Default::default();
    let mut vbat_col = Vec::new();
    let mut w_cols = vec![Vec::new(); n];
    let mut dropped = 0usize;
    let mut last_t = f64::NEG_INFINITY;
    for &t in &clock {
        let (Some(u), Some(g), Some(a), Some(qq)) = (motors.at(t), gyro.at(t), acc.at(t), q.at(t)) else {
            dropped += 1;
            continue;
        };
        if [&u, &g, &a, &qq].iter().any(|v| v.iter().any(|x| !x.is_finite())) || t <= last_t {
            dropped += 1;
            continue;
        }
        last_t = t;
        rec.t.push(t);
        for (i, col) in rec.u.iter_mut().enumerate() {
            col.push(u[i]);
        }
        for c in 0..3 {
            rec.gyro[c].push(g[c]);
            rec.acc[c].push(a[c]);
        }
        for (col, &x) in rec.q.iter_mut().zip(&qq) {
            col.push(x);
        }
        let p = pos.as_ref().and_then(|s| s.at(t)).unwrap_or(vec![f64::NAN; 3]);
        let v = vel.as_ref().and_then(|s| s.at(t)).unwrap_or(vec![f64::NAN; 3]);
        for c in 0..3 {
            pos_cols[c].push(p[c]);
            vel_cols[c].push(v[c]);
        }
        vbat_col.push(vbat.as_ref().and_then(|s| s.at(t)).map_or(f64::NAN, |v| v[0]));
        let ww = w.as_ref().and_then(|s| s.at(t)).unwrap_or(vec![f64::NAN; n]);
        for (i, col) in w_cols.iter_mut().enumerate() {
            col.push(ww[i]);
        }
    }
    if rec.t.len() < 2 {
        return Err(ULogError::new("fewer than two rows have motor commands, gyro, accelerometer and attitude"));
    }
    let t0 = rec.t[0];
    for t in rec.t.iter_mut() {
        *t = (*t - t0) * 1e-6;
    }
    if dropped > 0 {
        notes.push(format!(
            "dropped {dropped} of {} clock ticks where a required channel had no sample within its gap limit",
            clock.len()
        ));
    }
    let any = |cols: &[Vec<f64>]| cols.iter().any(|c| c.iter().any(|x| x.is_finite()));
    rec.pos = any(&pos_cols).then_some(pos_cols);
    rec.vel = any(&vel_cols).then_some(vel_cols);
    rec.vbat = any(std::slice::from_ref(&vbat_col)).then_some(vbat_col);
    rec.w = any(&w_cols).then_some(w_cols);
    let idle = (0..rec.len()).filter(|&k| rec.u.iter().all(|c| c[k] <= command_range.0)).count();
    if idle > 0 {
        notes.push(format!("{idle} rows have every motor at u_min (disarmed, stopped or idle on the ground)"));
    }
    let mut t0 = t0;
    if opts.airborne_only {
        t0 += keep_airborne(data, &mut rec, t0, command_range, &mut notes)?;
    }
    crate::recording::glitch::screen(&mut rec).map_err(|r| {
        let (row, column) = r.place();
        ULogError::new(format!("{column} at t = {:.3} s: {r}", rec.t.get(row).copied().unwrap_or(0.0)))
    })?;
    rec.shrink_to_fit();
    if !rec.glitches.is_empty() {
        notes.push(format!(
            "{} single-sample glitch{} repaired (listed in the diagnosis notes)",
            rec.glitches.len(),
            if rec.glitches.len() == 1 { "" } else { "es" }
        ));
    }
    if let Some(why) = &data.incomplete {
        notes.push(format!("the log ends early ({why}); its valid part was used"));
    }
    if data.dropouts.0 > 0 {
        notes.push(format!("the logger reported {} dropouts, {:.0} ms in total", data.dropouts.0, data.dropouts.1));
    }
    Ok(Converted { recording: rec, command_range, t0_us: t0, notes })
}

/// Cuts `rec` to its airborne rows and re-zeroes its time; returns the shift of the first row, µs.
fn keep_airborne(
    data: &ULogData,
    rec: &mut Recording,
    t0_us: f64,
    range: (f64, f64),
    notes: &mut Vec<String>,
) -> Result<f64, ULogError> {
    let air = super::airborne::airborne(data, rec, t0_us, range);
    let total = rec.duration();
    let Some(first) = air.flags.iter().position(|&a| a) else {
        return Err(ULogError::new(format!(
            "the log never flew: {} says the vehicle is on the ground for all {total:.1} s",
            air.source
        )));
    };
    let shift = rec.t[first];
    let f = &air.flags;
    let kept: f64 = (1..rec.len()).filter(|&k| f[k] && f[k - 1]).map(|k| rec.t[k] - rec.t[k - 1]).sum();
    super::airborne::retain_rows(rec, f);
    rec.t.iter_mut().for_each(|t| *t -= shift);
    notes.push(format!(
        "airborne rows only ({}): kept {kept:.1} of {total:.1} s in {} segment(s), cut {:.1} s on the ground; \
         t = 0 is the first airborne row",
        air.source,
        super::airborne::runs(f),
        total - kept
    ));
    Ok(1e6 * shift)
}

fn time_note(topic: &Topic) -> String {
    if topic.field("timestamp_sample").is_some() {
        "timed by timestamp_sample".into()
    } else {
        "timed by timestamp (the topic has no timestamp_sample)".into()
    }
}

/// Interpolation of a series between its samples.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Interp {
    /// Linear per channel.
    Linear,
    /// Zero-order hold (commands).
    Hold,
    /// Normalised linear interpolation of a (w, x, y, z) quaternion.
    Quaternion,
}

/// One topic's channels on its own time axis (µs, strictly increasing).
#[derive(Clone, Debug)]
struct Series {
    t: Vec<f64>,
    v: Vec<Vec<f64>>,
    kind: Interp,
    median_dt: f64,
    max_gap: f64,
}

impl Series {
    fn new(name: &str, t: Vec<f64>, v: Vec<Vec<f64>>, kind: Interp, gap_factor: f64) -> Result<Series, ULogError> {
        let mut order: Vec<usize> = (0..t.len()).filter(|&k| t[k].is_finite() && t[k] > 0.0).collect();
        order.sort_by(|&a, &b| t[a].total_cmp(&t[b]));
        order.dedup_by(|b, a| t[*a] == t[*b]);
        if order.len() < 2 {
            return Err(ULogError::new(format!("{name}: fewer than two samples")));
        }
        let ts: Vec<f64> = order.iter().map(|&k| t[k]).collect();
        let vs: Vec<Vec<f64>> = v.iter().map(|col| order.iter().map(|&k| col[k]).collect()).collect();
        let mut dts: Vec<f64> = ts.windows(2).map(|w| w[1] - w[0]).collect();
        dts.sort_by(f64::total_cmp);
        let median_dt = dts[dts.len() / 2];
        Ok(Series { t: ts, v: vs, kind, median_dt, max_gap: (gap_factor * median_dt).max(1.0) })
    }

    /// The channels at time `t` (µs), or `None` outside the series or across a gap.
    fn at(&self, t: f64) -> Option<Vec<f64>> {
        let n = self.t.len();
        let i = self.t.partition_point(|&x| x <= t); // first index with t_i > t
        if i == 0 {
            return None;
        }
        let a = i - 1;
        if self.t[a] == t {
            return Some(self.v.iter().map(|c| c[a]).collect());
        }
        match self.kind {
            Interp::Hold => (t - self.t[a] <= self.max_gap).then(|| self.v.iter().map(|c| c[a]).collect()),
            _ if i == n => None,
            _ if self.t[i] - self.t[a] > self.max_gap => None,
            Interp::Linear => {
                let s = (t - self.t[a]) / (self.t[i] - self.t[a]);
                Some(self.v.iter().map(|c| c[a] + s * (c[i] - c[a])).collect())
            }
            Interp::Quaternion => {
                let s = (t - self.t[a]) / (self.t[i] - self.t[a]);
                let at = |k: usize| {
                    UnitQuaternion::new_unchecked(Quaternion::new(
                        self.v[0][k],
                        self.v[1][k],
                        self.v[2][k],
                        self.v[3][k],
                    ))
                };
                let q = nlerp(&at(a), &at(i), s);
                Some(vec![q.w, q.i, q.j, q.k])
            }
        }
    }
}

/// The rotor count from the options, `CA_ROTOR_COUNT`, or `fallback`.
fn rotor_count(data: &ULogData, opts: &ConvertOptions, fallback: Option<usize>, notes: &mut Vec<String>) -> usize {
    if let Some(n) = opts.rotors {
        return n;
    }
    if let Some(n) = data.param("CA_ROTOR_COUNT").filter(|&n| n >= 1.0) {
        return n as usize;
    }
    match fallback {
        Some(n) => n,
        None => {
            notes.push("rotor count: 4 assumed (no CA_ROTOR_COUNT parameter; give --rotors)".into());
            4
        }
    }
}

fn motor_series(
    data: &ULogData,
    opts: &ConvertOptions,
    notes: &mut Vec<String>,
) -> Result<(Series, (f64, f64)), ULogError> {
    let source = match &opts.motors {
        MotorSource::Auto if data.topic("actuator_motors", 0).is_some() => MotorSource::ActuatorMotors,
        MotorSource::Auto => MotorSource::ActuatorOutputs { instance: 0, channels: None },
        s => s.clone(),
    };
    match source {
        MotorSource::ActuatorMotors => {
            let topic = data
                .topic("actuator_motors", 0)
                .ok_or_else(|| ULogError::new("the log has no actuator_motors topic"))?;
            let used = (0..16).take_while(|i| topic.field(&format!("control[{i}]")).is_some()).count();
            let finite = (0..used)
                .filter(|i| topic.field(&format!("control[{i}]")).is_some_and(|c| c.iter().any(|x| x.is_finite())))
                .count();
            let n = rotor_count(data, opts, Some(finite.max(1)), notes);
            if n > used {
                return Err(ULogError::new(format!("actuator_motors has {used} channels, {n} rotors asked for")));
            }
            let reversible =
                topic.field("reversible_flags").map_or(0u32, |f| f.iter().fold(0u32, |m, &x| m | x as u32));
            let range: (f64, f64) = if (0..n).any(|i| reversible & (1 << i) != 0) { (-1.0, 1.0) } else { (0.0, 1.0) };
            let mut stopped = 0usize;
            let cols: Vec<Vec<f64>> = (0..n)
                .map(|i| {
                    topic.require(&format!("control[{i}]")).map(|c| {
                        c.iter()
                            .map(|&x| {
                                if x.is_nan() {
                                    stopped += 1;
                                    range.0.max(0.0)
                                } else {
                                    x.clamp(range.0, range.1)
                                }
                            })
                            .collect()
                    })
                })
                .collect::<Result<_, _>>()?;
            let t = topic.require("timestamp")?.to_vec();
            notes.push(format!(
                "motor commands: actuator_motors[0].control[0..{n}] as u in [{}, {}] (NaN = stopped → 0: {stopped} values), timed by timestamp (publication: when the command was sent)",
                range.0, range.1
            ));
            Ok((Series::new("actuator_motors", t, cols, Interp::Hold, opts.max_gap_factor)?, range))
        }
        MotorSource::ActuatorOutputs { instance, channels } => {
            let topic = data.topic("actuator_outputs", instance).ok_or_else(|| {
                ULogError::new(format!("the log has neither actuator_motors nor actuator_outputs[{instance}]"))
            })?;
            let (channels, how) = match channels {
                Some(c) => (c, "channels given"),
                None => match motor_functions(data) {
                    Some(c) => (c, "channels from PWM_MAIN_FUNCn (motor functions 101…)"),
                    None => {
                        let n = rotor_count(data, opts, None, notes);
                        ((0..n).collect(), "channels 0..N−1 assumed (give --motor-channels)")
                    }
                },
            };
            let mut cols = Vec::new();
            let mut ranges = Vec::new();
            let mut clamped = 0usize;
            for &ch in &channels {
                let (lo, hi, from) = pwm_range(data, ch);
                ranges.push(format!("ch{}: {lo}–{hi} µs ({from})", ch + 1));
                let c = topic.require(&format!("output[{ch}]"))?;
                cols.push(
                    c.iter()
                        .map(|&pwm| {
                            let u = (pwm - lo) / (hi - lo);
                            if !(0.0..=1.0).contains(&u) {
                                clamped += 1;
                            }
                            u.clamp(0.0, 1.0)
                        })
                        .collect(),
                );
            }
            let t = topic.require("timestamp")?.to_vec();
            notes.push(format!(
                "motor commands: actuator_outputs[{instance}] ({how}), u = (pwm − min)/(max − min) clamped to [0, 1] ({clamped} values clamped, e.g. disarmed PWM below min): {}",
                ranges.join(", ")
            ));
            Ok((Series::new("actuator_outputs", t, cols, Interp::Hold, opts.max_gap_factor)?, (0.0, 1.0)))
        }
        MotorSource::Auto => unreachable!("resolved above"),
    }
}

/// Output channels (0-based) of motors 1..N from `PWM_MAIN_FUNCn` = 100 + motor (PX4 ≥ 1.13).
fn motor_functions(data: &ULogData) -> Option<Vec<usize>> {
    let mut motors: Vec<(usize, usize)> = (1..=16)
        .filter_map(|ch| {
            let f = data.param(&format!("PWM_MAIN_FUNC{ch}"))?;
            (101.0..=112.0).contains(&f).then(|| (f as usize - 100, ch - 1))
        })
        .collect();
    if motors.is_empty() {
        return None;
    }
    motors.sort();
    Some(motors.into_iter().map(|(_, ch)| ch).collect())
}

/// The PWM range (µs) of main output channel `ch` (0-based) from the log's parameters.
fn pwm_range(data: &ULogData, ch: usize) -> (f64, f64, &'static str) {
    let set = |name: String| data.param(&name).filter(|&v| v > 0.0);
    let n = ch + 1;
    match (set(format!("PWM_MAIN_MIN{n}")), set(format!("PWM_MAIN_MAX{n}"))) {
        (Some(lo), Some(hi)) if hi > lo => return (lo, hi, "PWM_MAIN_MINn/MAXn"),
        (Some(lo), None) => {
            if let Some(hi) = set("PWM_MAX".into()).filter(|&h| h > lo) {
                return (lo, hi, "PWM_MAIN_MINn/PWM_MAX");
            }
        }
        (None, Some(hi)) => {
            if let Some(lo) = set("PWM_MIN".into()).filter(|&l| l < hi) {
                return (lo, hi, "PWM_MIN/PWM_MAIN_MAXn");
            }
        }
        _ => {}
    }
    match (set("PWM_MIN".into()), set("PWM_MAX".into())) {
        (Some(lo), Some(hi)) if hi > lo => (lo, hi, "PWM_MIN/PWM_MAX"),
        _ => (1000.0, 2000.0, "assumed: no PWM range parameters"),
    }
}

fn vec3(topic: &Topic, names: [&str; 3]) -> Result<Vec<Vec<f64>>, ULogError> {
    names.iter().map(|n| topic.require(n).map(<[f64]>::to_vec)).collect()
}

/// FRD/NED columns → FLU/NWU columns.
fn flip(mut cols: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    for c in cols.iter_mut().skip(1) {
        for x in c.iter_mut() {
            *x = -*x;
        }
    }
    debug_assert_eq!(frd_to_flu(&Vector3::repeat(1.0)), Vector3::new(1.0, -1.0, -1.0));
    cols
}

fn imu_series(
    data: &ULogData,
    src: &ImuSource,
    gap: f64,
    notes: &mut Vec<String>,
) -> Result<(Series, Series), ULogError> {
    let combined = data.topic("sensor_combined", 0);
    let use_combined = match src {
        ImuSource::Auto => combined.is_some(),
        ImuSource::SensorCombined => true,
        ImuSource::VehicleTopics => false,
    };
    if use_combined {
        let sc = combined.ok_or_else(|| ULogError::new("the log has no sensor_combined topic"))?;
        let ts = sc.require("timestamp")?;
        let half = |field: &str| sc.field(field).map_or(vec![0.0; ts.len()], |dt| dt.iter().map(|d| 0.5 * d).collect());
        let g_half = half("gyro_integral_dt");
        let a_half = half("accelerometer_integral_dt");
        let rel = sc.field("accelerometer_timestamp_relative");
        let t_gyro: Vec<f64> = ts.iter().zip(&g_half).map(|(t, h)| t - h).collect();
        let t_acc: Vec<f64> = (0..ts.len())
            .map(|k| {
                let r = rel.map_or(0.0, |r| r[k]);
                // RELATIVE_TIMESTAMP_INVALID = INT32_MAX marks a missing accelerometer sample.
                if r >= i32::MAX as f64 {
                    f64::NAN
                } else {
                    ts[k] + r - a_half[k]
                }
            })
            .collect();
        let g = flip(vec3(sc, ["gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]"])?);
        let a = flip(vec3(sc, ["accelerometer_m_s2[0]", "accelerometer_m_s2[1]", "accelerometer_m_s2[2]"])?);
        notes.push("gyro, accelerometer: sensor_combined[0].gyro_rad / accelerometer_m_s2 (calibrated, not estimator-bias-corrected) FRD→FLU (x, −y, −z); timed at the middle of each integration interval (timestamp [+ accelerometer_timestamp_relative] − integral_dt/2)".to_string());
        Ok((
            Series::new("sensor_combined.gyro_rad", t_gyro, g, Interp::Linear, gap)?,
            Series::new("sensor_combined.accelerometer_m_s2", t_acc, a, Interp::Linear, gap)?,
        ))
    } else {
        let av = data
            .topic("vehicle_angular_velocity", 0)
            .ok_or_else(|| ULogError::new("the log has neither sensor_combined nor vehicle_angular_velocity"))?;
        let va = data
            .topic("vehicle_acceleration", 0)
            .ok_or_else(|| ULogError::new("the log has neither sensor_combined nor vehicle_acceleration"))?;
        let g = flip(vec3(av, ["xyz[0]", "xyz[1]", "xyz[2]"])?);
        let a = flip(vec3(va, ["xyz[0]", "xyz[1]", "xyz[2]"])?);
        notes.push(format!(
            "gyro, accelerometer: vehicle_angular_velocity[0].xyz ({}) and vehicle_acceleration[0].xyz ({}): estimator-bias-corrected, firmware-filtered specific force including gravity, FRD→FLU (x, −y, −z)",
            time_note(av),
            time_note(va)
        ));
        Ok((
            Series::new("vehicle_angular_velocity", av.sample_time_us()?.to_vec(), g, Interp::Linear, gap)?,
            Series::new("vehicle_acceleration", va.sample_time_us()?.to_vec(), a, Interp::Linear, gap)?,
        ))
    }
}

/// Marks values NaN where a validity flag column is 0.
fn mask(cols: &mut [Vec<f64>], valid: Option<&[f64]>) {
    if let Some(v) = valid {
        for c in cols.iter_mut() {
            for (x, ok) in c.iter_mut().zip(v) {
                if *ok == 0.0 {
                    *x = f64::NAN;
                }
            }
        }
    }
}

fn local_position_series(
    data: &ULogData,
    height: &HeightReference,
    gap: f64,
    notes: &mut Vec<String>,
) -> Result<(Option<Series>, Option<Series>), ULogError> {
    let Some(lp) = data.topic("vehicle_local_position", 0) else {
        notes.push("position, velocity: not in the log (no vehicle_local_position)".into());
        return Ok((None, None));
    };
    let t = lp.sample_time_us()?.to_vec();
    let mut pos = vec3(lp, ["x", "y", "z"])?;
    let mut vel = vec3(lp, ["vx", "vy", "vz"])?;
    mask(&mut pos[..2], lp.field("xy_valid"));
    mask(&mut pos[2..], lp.field("z_valid"));
    mask(&mut vel[..2], lp.field("v_xy_valid"));
    mask(&mut vel[2..], lp.field("v_z_valid"));
    let z_ned = pos[2].clone();
    let mut pos = flip(pos);
    let vel = flip(vel);
    let how = match height {
        HeightReference::Origin => "pos_z = −z (height above the estimator origin)".to_string(),
        HeightReference::DistBottom => {
            let mut d = vec![lp.require("dist_bottom")?.to_vec()];
            mask(&mut d, lp.field("dist_bottom_valid"));
            pos[2] = d.pop().unwrap_or_default();
            "pos_z = dist_bottom where dist_bottom_valid".to_string()
        }
        HeightReference::Takeoff => {
            let (z0, how) = ground_level(data, &t, &z_ned);
            for z in pos[2].iter_mut() {
                *z += z0; // −z_ned − (−z0)
            }
            format!("pos_z = −(z − z_ground), z_ground = {z0:.3} m NED from {how}")
        }
    };
    notes.push(format!(
        "position, velocity: vehicle_local_position[0] x, y, z / vx, vy, vz NED→NWU (x, −y, −z), missing where the *_valid flags are false, {}; {how}",
        time_note(lp)
    ));
    Ok((
        Some(Series::new("vehicle_local_position.xyz", t.clone(), pos, Interp::Linear, gap)?),
        Some(Series::new("vehicle_local_position.v", t, vel, Interp::Linear, gap)?),
    ))
}

/// The NED z of the ground: median of z while landed before the first take-off, else the first
/// valid z.
fn ground_level(data: &ULogData, t: &[f64], z: &[f64]) -> (f64, &'static str) {
    let first_valid = z.iter().copied().find(|x| x.is_finite()).unwrap_or(0.0);
    let Some(ld) = data.topic("vehicle_land_detected", 0) else {
        return (first_valid, "the first valid sample (no land detector in the log)");
    };
    let (Some(tl), Some(landed)) = (ld.field("timestamp"), ld.field("landed")) else {
        return (first_valid, "the first valid sample (land detector without `landed`)");
    };
    let takeoff = tl.iter().zip(landed).find(|(_, &l)| l == 0.0).map(|(&t, _)| t);
    // Landed periods before the take-off (or the whole log when it never takes off).
    let mut ground: Vec<f64> = Vec::new();
    for (&tk, &zk) in t.iter().zip(z) {
        if !zk.is_finite() || takeoff.is_some_and(|to| tk >= to) {
            continue;
        }
        let i = tl.partition_point(|&x| x <= tk);
        if i > 0 && landed[i - 1] != 0.0 {
            ground.push(zk);
        }
    }
    if ground.is_empty() {
        return (first_valid, "the first valid sample (no landed samples before take-off)");
    }
    ground.sort_by(f64::total_cmp);
    (ground[ground.len() / 2], "the median while landed before take-off")
}

fn battery_series(data: &ULogData, gap: f64, notes: &mut Vec<String>) -> Result<Option<Series>, ULogError> {
    let Some(b) = data.topic("battery_status", 0) else {
        notes.push("vbat: not in the log (no battery_status)".into());
        return Ok(None);
    };
    let Some(volts) = b.field("voltage_v") else {
        notes.push("vbat: battery_status[0] has no voltage_v field; left out".into());
        return Ok(None);
    };
    let v: Vec<f64> = volts.iter().map(|&v| if v > 0.0 { v } else { f64::NAN }).collect();
    if !v.iter().any(|x| x.is_finite()) {
        notes.push("vbat: battery_status[0].voltage_v is never positive; left out".into());
        return Ok(None);
    }
    notes.push(format!("vbat: battery_status[0].voltage_v (unfiltered, under load), {}", time_note(b)));
    // An optional channel: a battery topic that cannot be used is left out, never a refusal.
    let series =
        b.sample_time_us().and_then(|t| Series::new("battery_status", t.to_vec(), vec![v], Interp::Linear, gap));
    match series {
        Ok(s) => Ok(Some(s)),
        Err(e) => {
            notes.push(format!("vbat: battery_status[0] left out ({e})"));
            Ok(None)
        }
    }
}

fn esc_series(data: &ULogData, n: usize, gap: f64, notes: &mut Vec<String>) -> Result<Option<Series>, ULogError> {
    let Some(e) = data.topic("esc_status", 0) else {
        return Ok(None);
    };
    let len = e.len();
    let mut cols = vec![vec![f64::NAN; len]; n];
    let mut mapped = 0;
    for i in 0..8 {
        let Some(rpm) = e.field(&format!("esc[{i}].esc_rpm")) else { continue };
        let func = e.field(&format!("esc[{i}].actuator_function"));
        for k in 0..len {
            let motor = match func {
                Some(f) if (101.0..=112.0).contains(&f[k]) => f[k] as usize - 101,
                Some(_) => continue,
                None => i,
            };
            if motor < n {
                cols[motor][k] = rpm[k].abs() * std::f64::consts::TAU / 60.0;
                mapped += 1;
            }
        }
    }
    if mapped == 0 {
        return Ok(None);
    }
    notes.push(
        "w: esc_status[0].esc[i].esc_rpm · 2π/60 (|rpm|, assumed mechanical), motor from esc[i].actuator_function where logged, else esc i = motor i"
            .into(),
    );
    Ok(Some(Series::new("esc_status", e.require("timestamp")?.to_vec(), cols, Interp::Linear, gap)?))
}
