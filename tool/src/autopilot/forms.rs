//! The thrust curves the autopilots assume, each in its own form, and the least-squares fit of its
//! shape parameter to a measured or fitted curve.
//!
//! Every form is T(u) = T_max · g(x(u); p): a normalized shape g with g(0) = 0 and g(1) = 1 of one
//! shape parameter p, over a normalized output x. The fit chooses p in the autopilot's range by a
//! grid and a golden-section refinement, and T_max, for each p, by linear least squares.
//!
//! * **PX4** `THR_MDL_FAC` (module `motor_params`, "thrust = (1 − factor)·PWM + factor·PWM²" on the
//!   normalized output between `PWM_MIN`/`PWM_MAX`): g = (1 − f) x + f x², x = u, f ∈ [0, 1].
//! * **ArduPilot** `MOT_THST_EXPO` (`AP_Motors_Thrust_Linearization`, "thrust = (1 − a)·throttle +
//!   a·throttle²", the throttle normalized between `MOT_SPIN_MIN` and `MOT_SPIN_MAX` of the output
//!   range): g = (1 − a) x + a x², x = (u − spin_min) / (spin_max − spin_min), a ∈ [−1, 1].
//! * **Betaflight** `thrust_linear` (`pid.c`, `pidApplyThrustLinearization`, 4.3 and later: the
//!   motor output c = t · (1 + L (1 − t)²) for the linear demand t, L = thrust_linear / 100 ∈
//!   [0, 1.5], the output spanning idle to full): g = t(x), the inverse of that map, x = (u −
//!   idle) / (1 − idle). The map is increasing for L < 3 (dc/dt ≥ 1 − L/3), so the inverse is
//!   found by bisection.

/// How a form maps a command to a normalized shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    /// g = (1 − p) x + p x² (PX4 `THR_MDL_FAC`, ArduPilot `MOT_THST_EXPO`).
    Quadratic,
    /// g = t with x = t (1 + p (1 − t)²) (Betaflight `thrust_linear` / 100).
    BetaflightInverse,
}

impl Shape {
    /// g(x; p) for x in [0, 1] (x is clamped to it).
    pub fn eval(self, x: f64, p: f64) -> f64 {
        let x = x.clamp(0.0, 1.0);
        match self {
            Shape::Quadratic => (1.0 - p) * x + p * x * x,
            Shape::BetaflightInverse => {
                let c = |t: f64| t * (1.0 + p * (1.0 - t) * (1.0 - t));
                let (mut lo, mut hi) = (0.0, 1.0);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if c(mid) < x {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                0.5 * (lo + hi)
            }
        }
    }
}

/// One autopilot's curve form: its shape, the shape parameter's range, and the normalized output.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Form {
    /// The shape g.
    pub shape: Shape,
    /// The range the autopilot accepts for the shape parameter.
    pub range: (f64, f64),
    /// The command u at x = 0 and at x = 1 (u normalized over the declared command range).
    pub span: (f64, f64),
}

/// The fitted form.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FormFit {
    /// The form.
    pub form: Form,
    /// The shape parameter.
    pub p: f64,
    /// The thrust at x = 1, N.
    pub t_max: f64,
    /// RMS residual of the form against the samples it was fitted to, N.
    pub rms: f64,
}

impl FormFit {
    /// The thrust of the fitted form at command u, N.
    pub fn thrust(&self, u: f64) -> f64 {
        self.t_max * self.form.shape.eval(self.form.x(u), self.p)
    }
}

impl Form {
    /// The normalized output x of command u.
    pub fn x(&self, u: f64) -> f64 {
        (u - self.span.0) / (self.span.1 - self.span.0)
    }

    /// The best T_max for shape parameter p and its RMS residual over `samples` (u, thrust N).
    fn scale(&self, samples: &[(f64, f64)], p: f64) -> (f64, f64) {
        let (gt, gg) = samples.iter().fold((0.0, 0.0), |(a, b), &(u, t)| {
            let g = self.shape.eval(self.x(u), p);
            (a + g * t, b + g * g)
        });
        let t_max = if gg > 0.0 { gt / gg } else { 0.0 };
        let sse: f64 = samples.iter().map(|&(u, t)| (t - t_max * self.shape.eval(self.x(u), p)).powi(2)).sum();
        (t_max, (sse / samples.len().max(1) as f64).sqrt())
    }

    /// Fits the shape parameter (in [`Form::range`]) and T_max to `samples` (u, thrust N) with u in
    /// the form's span; `None` without at least three such samples.
    pub fn fit(self, samples: &[(f64, f64)]) -> Option<FormFit> {
        let inside: Vec<(f64, f64)> = samples
            .iter()
            .copied()
            .filter(|&(u, t)| u.is_finite() && t.is_finite() && u >= self.span.0 && u <= self.span.1)
            .collect();
        if inside.len() < 3 || self.span.1 <= self.span.0 {
            return None;
        }
        let cost = |p: f64| self.scale(&inside, p).1;
        let (lo, hi) = self.range;
        const GRID: usize = 40;
        let step = (hi - lo) / GRID as f64;
        let best = (0..=GRID).map(|k| lo + step * k as f64).min_by(|a, b| cost(*a).total_cmp(&cost(*b)))?;
        let p = golden_section(cost, (best - step).max(lo), (best + step).min(hi));
        let (t_max, rms) = self.scale(&inside, p);
        Some(FormFit { form: self, p, t_max, rms })
    }
}

/// The minimum of a unimodal `f` on [a, b] by golden-section search (60 steps: 10⁻¹² of the bracket).
fn golden_section(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let r = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..60 {
        if fc < fd {
            (b, d, fd) = (d, c, fc);
            c = b - r * (b - a);
            fc = f(c);
        } else {
            (a, c, fc) = (c, d, fd);
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples(f: impl Fn(f64) -> f64, span: (f64, f64)) -> Vec<(f64, f64)> {
        (0..=50).map(|k| span.0 + (span.1 - span.0) * k as f64 / 50.0).map(|u| (u, f(u))).collect()
    }

    #[test]
    fn recovers_each_forms_own_curve() {
        let span = (0.1, 0.95);
        for (shape, range, p) in [
            (Shape::Quadratic, (0.0, 1.0), 0.37),
            (Shape::Quadratic, (-1.0, 1.0), -0.2),
            (Shape::BetaflightInverse, (0.0, 1.5), 0.8),
        ] {
            let form = Form { shape, range, span };
            let truth = FormFit { form, p, t_max: 7.5, rms: 0.0 };
            let fit = form.fit(&samples(|u| truth.thrust(u), span)).unwrap();
            assert!((fit.p - p).abs() < 1e-6, "{shape:?}: {} against {p}", fit.p);
            assert!((fit.t_max - 7.5).abs() < 1e-6 && fit.rms < 1e-6, "{fit:?}");
        }
    }

    #[test]
    fn betaflight_inverse_inverts_its_map() {
        for &p in &[0.0, 0.4, 1.5] {
            for k in 0..=20 {
                let t = k as f64 / 20.0;
                let c = t * (1.0 + p * (1.0 - t) * (1.0 - t));
                assert!((Shape::BetaflightInverse.eval(c, p) - t).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn parameter_stays_in_the_autopilots_range() {
        // A curve more convex than x² asks for f > 1; PX4 accepts at most 1.
        let form = Form { shape: Shape::Quadratic, range: (0.0, 1.0), span: (0.0, 1.0) };
        let fit = form.fit(&samples(|u| 5.0 * u.powi(3), (0.0, 1.0))).unwrap();
        assert!(fit.p <= 1.0 && fit.p > 0.95, "{fit:?}");
        assert!(fit.rms > 0.05, "the cubic is not followed: {fit:?}");
    }

    #[test]
    fn too_few_samples_in_the_span_give_none() {
        let form = Form { shape: Shape::Quadratic, range: (0.0, 1.0), span: (0.5, 1.0) };
        assert!(form.fit(&[(0.1, 1.0), (0.2, 2.0), (0.6, 3.0), (0.7, 4.0)]).is_none());
    }
}
