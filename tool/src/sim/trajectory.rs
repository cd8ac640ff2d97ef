//! Reference trajectories: piecewise polynomials in position and yaw, continuous up to snap where
//! the pieces are built to be (rest-to-rest moves, velocity ramps), and deliberate jumps where a raw
//! step is asked for.
//!
//! Smoothing: rest-to-rest moves and velocity ramps use the 9th-order smoothstep
//! S(s) = 126 s⁵ − 420 s⁶ + 540 s⁷ − 315 s⁸ + 70 s⁹ (S(0) = 0, S(1) = 1, derivatives 1–4 zero at both
//! ends), so consecutive pieces join with continuous velocity, acceleration, jerk and snap. Its
//! peak slope is S'(½) = 630/256 ≈ 2.46.

use nalgebra::Vector3;

/// One sample of a reference: position and its derivatives up to snap (world frame) and yaw with
/// two derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RefPoint {
    /// m
    pub position: Vector3<f64>,
    /// m/s
    pub velocity: Vector3<f64>,
    /// m/s²
    pub acceleration: Vector3<f64>,
    /// m/s³
    pub jerk: Vector3<f64>,
    /// m/s⁴
    pub snap: Vector3<f64>,
    /// rad
    pub yaw: f64,
    /// rad/s
    pub yaw_rate: f64,
    /// rad/s²
    pub yaw_acceleration: f64,
}

/// Anything the high-level controller can track.
pub trait Reference {
    /// The reference at time `t`, s.
    fn sample(&self, t: f64) -> RefPoint;
    /// The time the reference ends, s (the flight's default duration).
    fn end(&self) -> f64;
}

/// A polynomial Σ c_k s^k in the normalized time s = (t − t0)/T of its piece.
#[derive(Clone, Debug, PartialEq)]
struct Poly(Vec<f64>);

impl Poly {
    fn constant(c: f64) -> Self {
        Poly(vec![c])
    }

    /// c0 + scale · p.
    fn affine(c0: f64, scale: f64, p: &Poly) -> Self {
        let mut c: Vec<f64> = p.0.iter().map(|x| x * scale).collect();
        c[0] += c0;
        Poly(c)
    }

    /// The n-th derivative with respect to s at s.
    fn eval(&self, s: f64, n: usize) -> f64 {
        let mut acc = 0.0;
        for k in (n..self.0.len()).rev() {
            let fall: f64 = (0..n).map(|j| (k - j) as f64).product();
            acc = acc * s + self.0[k] * fall;
        }
        acc
    }
}

fn smoothstep() -> Poly {
    Poly(vec![0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0])
}

/// ∫₀ˢ S, the position of a smoothstep velocity ramp.
fn smoothstep_integral() -> Poly {
    Poly(vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 21.0, -60.0, 67.5, -35.0, 7.0])
}

/// s − ∫₀ˢ S, the position of a smoothstep velocity ramp down.
fn smoothstep_complement_integral() -> Poly {
    let mut p = smoothstep_integral();
    for c in &mut p.0 {
        *c = -*c;
    }
    p.0[1] = 1.0;
    p
}

/// Peak slope of the smoothstep, S'(½).
pub const SMOOTHSTEP_PEAK_SLOPE: f64 = 630.0 / 256.0;

#[derive(Clone, Debug, PartialEq)]
struct Piece {
    t0: f64,
    duration: f64,
    axes: [Poly; 3],
    yaw: Poly,
}

impl Piece {
    fn sample(&self, t: f64) -> RefPoint {
        let s = ((t - self.t0) / self.duration).clamp(0.0, 1.0);
        let d = |p: &Poly, n: usize| p.eval(s, n) / self.duration.powi(n as i32);
        let v = |n: usize| Vector3::new(d(&self.axes[0], n), d(&self.axes[1], n), d(&self.axes[2], n));
        RefPoint {
            position: v(0),
            velocity: v(1),
            acceleration: v(2),
            jerk: v(3),
            snap: v(4),
            yaw: d(&self.yaw, 0),
            yaw_rate: d(&self.yaw, 1),
            yaw_acceleration: d(&self.yaw, 2),
        }
    }
}

/// A piecewise-polynomial trajectory, built piece by piece from a start pose. After its last
/// piece it holds the final pose.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pieces: Vec<Piece>,
    end_position: Vector3<f64>,
    end_yaw: f64,
    end_time: f64,
}

impl Trajectory {
    /// Starts at rest at `position` (m, world) with `yaw` (rad) at t = 0.
    pub fn start(position: Vector3<f64>, yaw: f64) -> Self {
        Self { pieces: Vec::new(), end_position: position, end_yaw: yaw, end_time: 0.0 }
    }

    /// Hover at `position` with `yaw` for `duration` s.
    pub fn hover(position: Vector3<f64>, yaw: f64, duration: f64) -> Self {
        Self::start(position, yaw).hold(duration)
    }

    fn push(&mut self, duration: f64, axes: [Poly; 3], yaw: Poly) {
        let piece = Piece { t0: self.end_time, duration, axes, yaw };
        let end = piece.sample(self.end_time + duration);
        self.end_position = end.position;
        self.end_yaw = end.yaw;
        self.end_time += duration;
        self.pieces.push(piece);
    }

    /// Holds the current pose for `duration` s.
    pub fn hold(mut self, duration: f64) -> Self {
        let p = self.end_position;
        let axes = [Poly::constant(p.x), Poly::constant(p.y), Poly::constant(p.z)];
        self.push(duration, axes, Poly::constant(self.end_yaw));
        self
    }

    /// Jumps to `position` and `yaw` (a raw step: the reference is discontinuous here, its
    /// derivatives are zero).
    pub fn jump(mut self, position: Vector3<f64>, yaw: f64) -> Self {
        self.end_position = position;
        self.end_yaw = yaw;
        self
    }

    /// A rest-to-rest move to `position` and `yaw` in `duration` s along the smoothstep
    /// (continuous up to snap at both ends). Peak speed 2.46 |Δp| / duration.
    pub fn move_to(mut self, position: Vector3<f64>, yaw: f64, duration: f64) -> Self {
        let (p0, s) = (self.end_position, smoothstep());
        let d = position - p0;
        let axes = [Poly::affine(p0.x, d.x, &s), Poly::affine(p0.y, d.y, &s), Poly::affine(p0.z, d.z, &s)];
        let yaw = Poly::affine(self.end_yaw, yaw - self.end_yaw, &s);
        self.push(duration, axes, yaw);
        self
    }

    /// Accelerates from rest to `velocity` (m/s, world) in `duration` s (smoothstep velocity,
    /// peak acceleration 2.46 |v| / duration), then — with `cruise` s at constant velocity — ramps
    /// back down to rest in another `duration` s. Yaw is held.
    pub fn dash(mut self, velocity: Vector3<f64>, duration: f64, cruise: f64) -> Self {
        let ramp = |s: &Poly, tr: &mut Self, dur: f64| {
            let p0 = tr.end_position;
            let k = |v: f64| v * dur;
            let axes = [
                Poly::affine(p0.x, k(velocity.x), s),
                Poly::affine(p0.y, k(velocity.y), s),
                Poly::affine(p0.z, k(velocity.z), s),
            ];
            tr.push(dur, axes, Poly::constant(tr.end_yaw));
        };
        ramp(&smoothstep_integral(), &mut self, duration);
        if cruise > 0.0 {
            ramp(&Poly(vec![0.0, 1.0]), &mut self, cruise);
        }
        ramp(&smoothstep_complement_integral(), &mut self, duration);
        self
    }

    /// The back-and-forth motion of the paper's Fig. 6 along world x: `repetitions` times out by
    /// a dash reaching `v_max` (m/s) with peak acceleration `a_max` (m/s²), `cruise` s at `v_max`,
    /// and back the same way, starting from and ending at the current pose.
    pub fn back_and_forth(mut self, v_max: f64, a_max: f64, cruise: f64, repetitions: usize) -> Self {
        let ramp = back_and_forth_ramp(v_max, a_max);
        for _ in 0..repetitions {
            self = self.dash(Vector3::new(v_max, 0.0, 0.0), ramp, cruise);
            self = self.dash(Vector3::new(-v_max, 0.0, 0.0), ramp, cruise);
        }
        self
    }

    /// Time at which the trajectory ends, s.
    pub fn duration(&self) -> f64 {
        self.end_time
    }
}

/// Ramp time of a smoothstep velocity ramp to `v_max` with peak acceleration `a_max`, s.
pub fn back_and_forth_ramp(v_max: f64, a_max: f64) -> f64 {
    SMOOTHSTEP_PEAK_SLOPE * v_max / a_max
}

impl Reference for Trajectory {
    fn sample(&self, t: f64) -> RefPoint {
        let i = self.pieces.partition_point(|p| p.t0 <= t);
        match i.checked_sub(1).map(|k| &self.pieces[k]) {
            Some(p) if t <= p.t0 + p.duration => p.sample(t),
            _ if i == 0 && !self.pieces.is_empty() => self.pieces[0].sample(self.pieces[0].t0),
            _ => RefPoint { position: self.end_position, yaw: self.end_yaw, ..RefPoint::default() },
        }
    }

    fn end(&self) -> f64 {
        self.end_time
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn back_and_forth_meets_its_limits_and_is_smooth() {
        let tr = Trajectory::hover(Vector3::new(0.0, 0.0, 1.0), 0.0, 0.5).back_and_forth(5.7, 12.0, 0.2, 1);
        let (mut vmax, mut amax, mut prev): (f64, f64, Option<RefPoint>) = (0.0, 0.0, None);
        let dt = 1e-4;
        let mut t = 0.0;
        while t < tr.duration() {
            let r = tr.sample(t);
            vmax = vmax.max(r.velocity.x.abs());
            amax = amax.max(r.acceleration.x.abs());
            if let Some(p) = prev {
                // Continuity of every derivative up to snap (no jumps at piece joints).
                assert!((r.snap - p.snap).norm() < 1.0, "snap jump at {t}");
                assert!((r.acceleration - p.acceleration).norm() < 1e-2, "acc jump at {t}");
                assert!((r.position - p.position).norm() < 1e-3);
            }
            prev = Some(r);
            t += dt;
        }
        assert_relative_eq!(vmax, 5.7, epsilon = 1e-3);
        assert_relative_eq!(amax, 12.0, epsilon = 1e-2);
        let end = tr.sample(tr.duration() + 1.0);
        assert_relative_eq!(end.position, Vector3::new(0.0, 0.0, 1.0), epsilon = 1e-9);
    }

    #[test]
    fn moves_and_jumps_reach_their_targets() {
        let to = Vector3::new(1.0, 2.0, 3.0);
        let tr = Trajectory::start(Vector3::zeros(), 0.0)
            .move_to(to, 1.0, 2.0)
            .hold(1.0)
            .jump(Vector3::zeros(), 0.0)
            .hold(1.0);
        assert_relative_eq!(tr.sample(2.0).position, to, epsilon = 1e-12);
        assert_relative_eq!(tr.sample(1.0).velocity, to * SMOOTHSTEP_PEAK_SLOPE / 2.0, epsilon = 1e-9);
        assert_eq!(tr.sample(1.0).yaw, 0.5);
        assert_eq!(tr.sample(3.5).position, Vector3::zeros());
        assert_eq!(tr.sample(-1.0).position, Vector3::zeros());
    }
}
