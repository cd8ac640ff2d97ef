//! The excitation flight: the manoeuvres a system-identification flight flies, as one
//! [`Reference`] for the simulator's high-level controller.
//!
//! Blocks, in order (see `docs/conceal.md`): hover; raw position steps on x, y, z; raw yaw steps and
//! a full smooth yaw turn; vertical bobbing (thrust level changes); a low hover near the ground at
//! 3, 2 and 1.25 rotor radii; figure-eights at rising speed; out-and-back dashes along world x with
//! the vehicle yawed to 0°, 90° and 45° (so body x, body y and both see the speed); optionally fast
//! dashes above 8 m/s (for `body_drag`); a final hover. A long flight (for `battery_sag`) repeats
//! the manoeuvre blocks (not the low hover) until its duration is reached.
//!
//! Everything is built from [`Trajectory`] pieces (smooth up to snap, or raw steps where a step is
//! asked for) plus [`FigureEight`], a lemniscate with a smooth phase ramp whose derivatives up to
//! snap are exact, so the controller's flatness feed-forward sees a consistent reference.

use crate::sim::trajectory::{RefPoint, Reference, Trajectory, SMOOTHSTEP_PEAK_SLOPE};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI, TAU};

/// Peak of the smoothstep's second derivative, S''max ≈ 9.37: a rest-to-rest move of Δ in T s
/// peaks at 9.37 Δ / T² m/s².
pub const SMOOTHSTEP_PEAK_CURVATURE: f64 = 9.372;

/// One named block of the flight, [start, end] in s.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// What the block is (`hover`, `position_steps`, `yaw_steps`, `vertical_bobbing`, `low_hover`,
    /// `figure_eight`, `dashes`, `fast_dashes`).
    pub name: String,
    /// s
    pub start: f64,
    /// s
    pub end: f64,
    /// The block's target speed (m/s) or height (m) where it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level: Option<f64>,
}

/// What the flight plan depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlanOptions {
    /// Horizontal acceleration the references may ask for, m/s².
    pub horizontal_accel: f64,
    /// Vertical acceleration (up and down) the references may ask for, m/s².
    pub vertical_accel: f64,
    /// Top speed of the figure-eights and dashes, m/s.
    pub top_speed: f64,
    /// Include fast dashes at this speed (m/s), if any.
    pub fast_dash_speed: Option<f64>,
    /// The propeller radius, m (the low hover is at multiples of it).
    pub rotor_radius: f64,
    /// Added to the low-hover reference heights, m (the steady height error of the controller in
    /// hover, measured by a pre-flight, so that the vehicle really hovers at the planned heights).
    pub low_hover_offset: f64,
    /// Repeat the manoeuvre blocks until the flight lasts at least this long, s (`battery_sag`).
    pub min_duration: f64,
}

/// Height of the hover and of most manoeuvres, m.
pub const CRUISE_HEIGHT: f64 = 2.0;
/// Low-hover heights in rotor radii (of the rotor plane, taken at the centre of mass).
pub const LOW_HOVER_RADII: [f64; 3] = [3.0, 2.0, 1.25];

/// A lemniscate of Gerono in the horizontal plane, p = c + R_θ (A sin φ, A/2 sin 2φ, 0), yaw held,
/// with a phase rate ramped smoothly (smoothstep) from rest to ω, held for whole laps, and ramped
/// back to rest at the centre. Peak speed √2 A ω, peak acceleration ≈ 2.1 A ω² at cruise.
#[derive(Clone, Debug, PartialEq)]
pub struct FigureEight {
    center: Vector3<f64>,
    amplitude: f64,
    orientation: f64,
    yaw: f64,
    omega: f64,
    ramp: f64,
    cruise: f64,
}

/// Coefficients of the 9th-order smoothstep S and of its integral.
const S: [f64; 10] = [0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0];
const S_INT: [f64; 11] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 21.0, -60.0, 67.5, -35.0, 7.0];

/// The n-th derivative of Σ c_k s^k at s.
fn poly(c: &[f64], s: f64, n: usize) -> f64 {
    let mut acc = 0.0;
    for k in (n..c.len()).rev() {
        let fall: f64 = (0..n).map(|j| (k - j) as f64).product();
        acc = acc * s + c[k] * fall;
    }
    acc
}

impl FigureEight {
    /// A figure-eight at `center` reaching `speed` m/s with peak acceleration about `accel` m/s²,
    /// `laps` laps at cruise, its long axis at `orientation` rad from world x, yaw held at `yaw`.
    pub fn new(center: Vector3<f64>, speed: f64, accel: f64, laps: usize, orientation: f64, yaw: f64) -> Self {
        let amplitude = (1.05 * speed * speed / accel).max(1.0);
        let omega = speed / (std::f64::consts::SQRT_2 * amplitude);
        // Tangential acceleration of the ramp: S'max ω √2 A / T = speed 2.46 / T ≤ 0.7 accel.
        let total = TAU * laps.max(1) as f64 / omega;
        let ramp = (SMOOTHSTEP_PEAK_SLOPE * speed / (0.7 * accel)).min(total);
        Self { center, amplitude, orientation, yaw, omega, ramp, cruise: total - ramp }
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        2.0 * self.ramp + self.cruise
    }

    /// φ and its derivatives 1–4 at t.
    fn phase(&self, t: f64) -> [f64; 5] {
        let (w, tr) = (self.omega, self.ramp);
        let t = t.clamp(0.0, self.duration());
        if t < tr {
            let s = t / tr;
            [
                w * tr * poly(&S_INT, s, 0),
                w * poly(&S, s, 0),
                w * poly(&S, s, 1) / tr,
                w * poly(&S, s, 2) / (tr * tr),
                w * poly(&S, s, 3) / (tr * tr * tr),
            ]
        } else if t < tr + self.cruise {
            [w * tr * 0.5 + w * (t - tr), w, 0.0, 0.0, 0.0]
        } else {
            let s = (t - tr - self.cruise) / tr;
            let start = w * tr * 0.5 + w * self.cruise;
            [
                start + w * tr * (s - poly(&S_INT, s, 0)),
                w * (1.0 - poly(&S, s, 0)),
                -w * poly(&S, s, 1) / tr,
                -w * poly(&S, s, 2) / (tr * tr),
                -w * poly(&S, s, 3) / (tr * tr * tr),
            ]
        }
    }
}

/// Derivatives 0–4 in t of g(φ(t)) = a sin(k φ), from φ's derivatives (Faà di Bruno).
fn chain(a: f64, k: f64, p: &[f64; 5]) -> [f64; 5] {
    let g = |n: i32| a * k.powi(n) * (k * p[0] + f64::from(n) * FRAC_PI_2).sin();
    let (g1, g2, g3, g4) = (g(1), g(2), g(3), g(4));
    let (p1, p2, p3, p4) = (p[1], p[2], p[3], p[4]);
    [
        g(0),
        g1 * p1,
        g2 * p1 * p1 + g1 * p2,
        g3 * p1.powi(3) + 3.0 * g2 * p1 * p2 + g1 * p3,
        g4 * p1.powi(4) + 6.0 * g3 * p1 * p1 * p2 + g2 * (3.0 * p2 * p2 + 4.0 * p1 * p3) + g1 * p4,
    ]
}

impl Reference for FigureEight {
    fn sample(&self, t: f64) -> RefPoint {
        let p = self.phase(t);
        let x = chain(self.amplitude, 1.0, &p);
        let y = chain(self.amplitude / 2.0, 2.0, &p);
        let (s, c) = self.orientation.sin_cos();
        let v = |n: usize| Vector3::new(c * x[n] - s * y[n], s * x[n] + c * y[n], 0.0);
        RefPoint {
            position: self.center + v(0),
            velocity: v(1),
            acceleration: v(2),
            jerk: v(3),
            snap: v(4),
            yaw: self.yaw,
            yaw_rate: 0.0,
            yaw_acceleration: 0.0,
        }
    }

    fn end(&self) -> f64 {
        self.duration()
    }
}

enum Part {
    Trajectory(Trajectory),
    Eight(FigureEight),
}

impl Part {
    fn sample(&self, t: f64) -> RefPoint {
        match self {
            Part::Trajectory(p) => p.sample(t),
            Part::Eight(p) => p.sample(t),
        }
    }

    fn end(&self) -> f64 {
        match self {
            Part::Trajectory(p) => p.end(),
            Part::Eight(p) => p.end(),
        }
    }
}

/// The excitation flight: a sequence of parts, each starting where the previous one ended.
pub struct Excitation {
    parts: Vec<(f64, Part)>,
    segments: Vec<Segment>,
    end: f64,
    last: RefPoint,
}

impl Excitation {
    fn new(start: Vector3<f64>, yaw: f64) -> Self {
        Self {
            parts: Vec::new(),
            segments: Vec::new(),
            end: 0.0,
            last: RefPoint { position: start, yaw, ..RefPoint::default() },
        }
    }

    fn push(&mut self, name: &str, level: Option<f64>, part: Part) {
        let start = self.end;
        let duration = part.end();
        self.last = part.sample(duration + 1.0);
        self.parts.push((start, part));
        self.end += duration;
        match self.segments.last_mut() {
            Some(s) if s.name == name && s.level == level && s.end == start => s.end = self.end,
            _ => self.segments.push(Segment { name: name.to_string(), start, end: self.end, level }),
        }
    }

    fn trajectory(&mut self, name: &str, build: impl FnOnce(Trajectory, Vector3<f64>, f64) -> Trajectory) {
        let (p, y) = (self.last.position, self.last.yaw);
        self.push(name, None, Part::Trajectory(build(Trajectory::start(p, y), p, y)));
    }

    /// The named blocks.
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        self.end
    }
}

impl Reference for Excitation {
    fn sample(&self, t: f64) -> RefPoint {
        let i = self.parts.partition_point(|(t0, _)| *t0 <= t);
        match i.checked_sub(1).map(|k| &self.parts[k]) {
            Some((t0, p)) => p.sample(t - t0),
            None => self.parts.first().map_or(self.last, |(_, p)| p.sample(0.0)),
        }
    }

    fn end(&self) -> f64 {
        self.end
    }
}

/// Duration of a rest-to-rest move over `distance` m at peak acceleration `accel` m/s², s.
fn move_time(distance: f64, accel: f64) -> f64 {
    (SMOOTHSTEP_PEAK_CURVATURE * distance.abs() / accel).sqrt().max(0.3)
}

/// Builds the excitation flight.
pub fn plan(o: &PlanOptions) -> Excitation {
    let home = Vector3::new(0.0, 0.0, CRUISE_HEIGHT);
    let mut e = Excitation::new(home, 0.0);
    e.trajectory("hover", |t, _, _| t.hold(3.0));
    low_hover(&mut e, o);
    loop {
        manoeuvres(&mut e, o);
        if e.duration() + 3.0 >= o.min_duration {
            break;
        }
    }
    e.trajectory("hover", |t, _, _| t.hold(3.0));
    e
}

fn manoeuvres(e: &mut Excitation, o: &PlanOptions) {
    let (ah, av) = (o.horizontal_accel, o.vertical_accel);
    e.trajectory("position_steps", |t, p, y| {
        let mut t = t;
        for d in [Vector3::x(), Vector3::y(), Vector3::z() * 0.5] {
            t = t.jump(p + d, y).hold(1.2).jump(p, y).hold(1.2);
        }
        t
    });
    e.trajectory("yaw_steps", |t, p, y| {
        let (step, hold) = (FRAC_PI_4, 1.6);
        t.jump(p, y + step)
            .hold(hold)
            .jump(p, y)
            .hold(hold)
            .jump(p, y - step)
            .hold(hold)
            .jump(p, y)
            .hold(hold)
            .move_to(p, y + PI, YAW_TURN_SECONDS)
            .hold(1.0)
    });
    e.trajectory("vertical_bobbing", |t, p, y| {
        let (up, down) = (1.0, 0.8);
        let a = av;
        let mut t = t;
        for _ in 0..2 {
            t = t.move_to(p + Vector3::z() * up, y, move_time(up, a)).move_to(
                p - Vector3::z() * down,
                y,
                move_time(up + down, a),
            );
        }
        t.move_to(p, y, move_time(down, a)).hold(1.0)
    });
    for (k, frac) in [0.5, 1.0].into_iter().enumerate() {
        let v = o.top_speed * frac;
        let (p, y) = (e.last.position, e.last.yaw);
        let eight = FigureEight::new(p, v, ah, 1, k as f64 * FRAC_PI_2, y);
        e.push("figure_eight", Some(v), Part::Eight(eight));
    }
    dashes(e, "dashes", o.top_speed, ah, &DASH_YAWS);
    if let Some(v) = o.fast_dash_speed {
        dashes(e, "fast_dashes", v, ah, &DASH_YAWS[..2]);
    }
}

/// Yaw of the dash legs relative to the yaw before the dashes; the legs alternate between world +x
/// and −x, so the body sees the speed along +x, +y, (−x −y)/√2 and (−x +y)/√2.
pub const DASH_YAWS: [f64; 4] = [0.0, FRAC_PI_2, 3.0 * FRAC_PI_4, FRAC_PI_4];

/// Duration of the smooth half turn in yaw of the yaw block, s (peak rate 2.46 π / 4 ≈ 1.9 rad/s).
pub const YAW_TURN_SECONDS: f64 = 4.0;

/// Dash legs along world x at `speed`, alternating +x and −x, the vehicle yawed by `yaws[k]`
/// (relative to the current yaw) on leg k.
fn dashes(e: &mut Excitation, name: &str, speed: f64, accel: f64, yaws: &[f64]) {
    let ramp = SMOOTHSTEP_PEAK_SLOPE * speed / accel;
    let y0 = e.last.yaw;
    for (k, &dy) in yaws.iter().enumerate() {
        let direction = if k % 2 == 0 { 1.0 } else { -1.0 };
        e.trajectory(name, |t, p, _| {
            t.move_to(p, y0 + dy, 1.2).dash(Vector3::x() * (direction * speed), ramp, 0.4).hold(0.2)
        });
    }
    if let Some(s) = e.segments.last_mut() {
        s.level = Some(speed);
    }
}

fn low_hover(e: &mut Excitation, o: &PlanOptions) {
    let (p0, y) = (e.last.position, e.last.yaw);
    let mut z_prev = p0.z;
    let mut t = Trajectory::start(p0, y);
    for (k, radii) in LOW_HOVER_RADII.into_iter().enumerate() {
        let z = radii * o.rotor_radius + o.low_hover_offset;
        let dz = (z_prev - z).abs();
        let duration = if k == 0 { (dz / 0.8).max(2.0) } else { 1.5 };
        t = t.move_to(Vector3::new(p0.x, p0.y, z), y, duration).hold(2.0);
        z_prev = z;
    }
    t = t.move_to(p0, y, ((p0.z - z_prev) / 1.0).max(1.5)).hold(0.5);
    e.push("low_hover", Some(LOW_HOVER_RADII[2] * o.rotor_radius), Part::Trajectory(t));
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> PlanOptions {
        PlanOptions {
            horizontal_accel: 6.0,
            vertical_accel: 6.0,
            top_speed: 7.0,
            fast_dash_speed: Some(11.0),
            rotor_radius: 0.07,
            low_hover_offset: 0.0,
            min_duration: 0.0,
        }
    }

    #[test]
    fn figure_eight_derivatives_are_consistent_and_it_returns_to_rest() {
        let f = FigureEight::new(Vector3::new(1.0, 2.0, 3.0), 6.0, 6.0, 1, 0.7, 0.3);
        let h = 1e-4;
        let mut vmax: f64 = 0.0;
        let mut t = 0.0;
        while t < f.duration() {
            let (a, b) = (f.sample(t), f.sample(t + h));
            vmax = vmax.max(a.velocity.norm());
            for (lo, hi, d) in [
                (a.position, b.position, a.velocity),
                (a.velocity, b.velocity, a.acceleration),
                (a.acceleration, b.acceleration, a.jerk),
                (a.jerk, b.jerk, a.snap),
            ] {
                let fd = (hi - lo) / h;
                assert!((fd - d).norm() < 1e-2 * (1.0 + d.norm()), "t {t}: {fd} vs {d}");
            }
            t += 0.01;
        }
        assert!((vmax - 6.0).abs() < 0.05, "{vmax}");
        let end = f.sample(f.duration());
        assert!((end.position - Vector3::new(1.0, 2.0, 3.0)).norm() < 1e-9);
        assert!(end.velocity.norm() < 1e-9);
    }

    #[test]
    fn plan_is_continuous_between_parts_and_has_every_block() {
        let e = plan(&options());
        let names: Vec<&str> = e.segments().iter().map(|s| s.name.as_str()).collect();
        for n in ["hover", "position_steps", "yaw_steps", "vertical_bobbing", "low_hover", "figure_eight", "dashes"] {
            assert!(names.contains(&n), "{n} missing: {names:?}");
        }
        assert!(names.contains(&"fast_dashes"));
        // Jumps are the only discontinuities: position changes by at most the step size.
        let mut t = 0.0;
        let mut prev = e.sample(0.0);
        while t < e.duration() {
            let r = e.sample(t);
            assert!((r.position - prev.position).norm() < 1.01, "t {t}");
            assert!(r.velocity.norm() < 11.5);
            prev = r;
            t += 0.01;
        }
        let d = e.duration();
        assert!((60.0..200.0).contains(&d), "{d}");
        let long = plan(&PlanOptions { min_duration: 240.0, fast_dash_speed: None, ..options() });
        assert!(long.duration() >= 240.0);
    }
}
