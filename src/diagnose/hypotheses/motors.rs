//! Motor-dynamics hypotheses: asymmetric time constants (eq. 7) and a transport delay.

use super::{within, Context, Hypothesis};
use crate::physics::effects::Effect;

/// Adds `motor_asymmetry` and `motor_delay`.
pub fn add(ctx: &Context<'_>, hyps: &mut Vec<Hypothesis>) {
    let (up, down) = (ctx.model.motor.alpha_up, ctx.model.motor.alpha_down);
    let nominal = [up, down];
    hyps.push(
        Hypothesis::new("motor_asymmetry", vec![up, down], vec![0.05 * up, 0.05 * down], vec![0.001; 2], vec![0.5; 2])
            .build(|t| Effect::MotorAsymmetry { alpha_up: t[0], alpha_down: t[1] })
            .check(move |t| {
                let dev = (0..2).map(|i| (t[i] / nominal[i] - 1.0).abs()).fold(0.0, f64::max);
                within("largest relative time-constant change", dev, 0.05, 4.0)?;
                (0..2).try_for_each(|i| within("time constant (s)", t[i], 0.002, 0.3))
            })
            .nonlinear(Vec::new()),
    );
    hyps.push(
        Hypothesis::new("motor_delay", vec![0.0], vec![0.001], vec![0.0], vec![0.1])
            .build(|t| Effect::MotorDelay { delay: t[0] })
            .check(|t| within("delay (s)", t[0], 0.001, 0.075))
            .nonlinear(vec![vec![0.005], vec![0.015], vec![0.04]]),
    );
}
