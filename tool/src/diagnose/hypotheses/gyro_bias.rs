//! `gyro_bias` from attitude drift: over short windows the gyro, integrated from the recorded
//! attitude at the window start, drifts away from the recorded attitude at its end. A constant
//! bias b gives the body-frame error e = log(q_int⁻¹ ⊗ q_rec) = −[∫ R(t_end)ᵀ R(s) ds] b, which is
//! linear in b. (A gyro bias is invisible in the angular-acceleration residual: the derivative
//! removes constants.)

use crate::diagnose::samples::Samples;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// The drift fit.
#[derive(Clone, Debug, PartialEq)]
pub struct DriftFit {
    /// Bias, rad/s, body.
    pub bias: [f64; 3],
    /// One-sigma uncertainty, rad/s.
    pub sd: [f64; 3],
    /// Number of windows used.
    pub windows: usize,
    /// Held-out whitened improvement over no bias, and the significance threshold it must beat.
    pub gain: f64,
    /// Threshold for `gain`.
    pub threshold: f64,
    /// Fraction of the held-out drift variance the bias removes.
    pub explains: f64,
    /// Folds (of 5) in which the held-out drift improved.
    pub folds_improved: usize,
}

struct Window {
    a: Matrix3<f64>,
    e: Vector3<f64>,
    fold: usize,
}

/// Fits a constant gyro bias to the attitude drift over windows of `window_s` s, scored by
/// blocked cross-validation over `folds` folds; `None` with fewer than 10 windows.
pub fn fit(s: &Samples, window_s: f64, folds: usize) -> Option<DriftFit> {
    let wins = drift_windows(s, window_s, folds);
    if wins.len() < 10 {
        return None;
    }
    let solve = |use_w: &dyn Fn(&Window) -> bool| -> Vector3<f64> {
        let (mut g, mut b) = (Matrix3::zeros(), Vector3::zeros());
        for w in wins.iter().filter(|w| use_w(w)) {
            g += w.a.transpose() * w.a;
            b += w.a.transpose() * w.e;
        }
        g.try_inverse().map_or(Vector3::zeros(), |gi| gi * b)
    };
    let all = solve(&|_| true);
    let mut res: Vec<f64> = wins.iter().flat_map(|w| (w.e - w.a * all).iter().copied().collect::<Vec<_>>()).collect();
    let sigma = crate::diagnose::signal::robust_sd(res.iter().copied()).max(1e-12);
    res.clear();
    let (mut sse0, mut sse1, mut improved) = (0.0, 0.0, 0);
    for f in 0..folds {
        let bf = solve(&|w| w.fold != f);
        let (mut a, mut b) = (0.0, 0.0);
        for w in wins.iter().filter(|w| w.fold == f) {
            a += w.e.norm_squared();
            b += (w.e - w.a * bf).norm_squared();
        }
        improved += usize::from(b < a);
        sse0 += a;
        sse1 += b;
    }
    let (mut g, mut ss) = (Matrix3::zeros(), 0.0);
    for w in &wins {
        g += w.a.transpose() * w.a;
        ss += (w.e - w.a * all).norm_squared();
    }
    let ratio = (ss / (3 * wins.len() - 3) as f64 / (sigma * sigma)).max(1.0);
    let cov = g.try_inverse().unwrap_or_else(Matrix3::zeros) * sigma * sigma * ratio;
    let n = 3.0 * wins.len() as f64;
    Some(DriftFit {
        bias: [all.x, all.y, all.z],
        sd: core::array::from_fn(|i| cov[(i, i)].max(0.0).sqrt()),
        windows: wins.len(),
        gain: (sse0 - sse1) / (sigma * sigma),
        threshold: 3.0 * 2.0 * n.ln(),
        explains: if sse0 > 0.0 { (1.0 - sse1 / sse0).max(0.0) } else { 0.0 },
        folds_improved: improved,
    })
}

fn drift_windows(s: &Samples, window_s: f64, folds: usize) -> Vec<Window> {
    let (t0, t1) = (s.t[0], s.t[s.len() - 1]);
    let mut out = Vec::new();
    for seg in &s.segments {
        let mut a = seg.start;
        while a + 2 < seg.end {
            let mut b = a + 1;
            while b + 1 < seg.end && s.t[b] - s.t[a] < window_s {
                b += 1;
            }
            if s.t[b] - s.t[a] < 0.5 * window_s {
                break;
            }
            let (am, e) = window_drift(s, a, b);
            let mid = 0.5 * (s.t[a] + s.t[b]);
            let fold = (((mid - t0) / (t1 - t0).max(1e-9)) * folds as f64).floor().clamp(0.0, folds as f64 - 1.0);
            out.push(Window { a: am, e, fold: fold as usize });
            a = b;
        }
    }
    out
}

/// Regressor A and error e of the window of rows [a, b].
fn window_drift(s: &Samples, a: usize, b: usize) -> (Matrix3<f64>, Vector3<f64>) {
    let mut q = s.q[a];
    let rb = s.q[b].to_rotation_matrix().into_inner().transpose();
    let mut am = Matrix3::zeros();
    for k in a..b {
        let dt = s.t[k + 1] - s.t[k];
        let w = 0.5 * (s.gyro_at(k) + s.gyro_at(k + 1));
        let rk = s.q[k].slerp(&s.q[k + 1], 0.5).to_rotation_matrix().into_inner();
        am -= rb * rk * dt;
        q *= UnitQuaternion::from_scaled_axis(w * dt);
    }
    let e = (q.inverse() * s.q[b]).scaled_axis();
    (am, e)
}
