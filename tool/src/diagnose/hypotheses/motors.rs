//! Motor-dynamics hypotheses: asymmetric time constants (eq. 7) and a transport delay.

use super::{within, Context, Hypothesis};
use crate::physics::effects::{Effect, EffectKind};

/// Adds `motor_asymmetry` and `motor_delay`.
pub fn add(ctx: &Context<'_>, hyps: &mut Vec<Hypothesis>) {
    let (up, down) = (ctx.model.motor.alpha_up, ctx.model.motor.alpha_down);
    let nominal = [up, down];
    // The recording holds the motor commands only at its rows, and the prediction holds each one
    // until the next row (zero-order hold): when the controller ran faster than the recording,
    // the plant saw intermediate commands up to one row interval earlier, so the predicted rotor
    // response lags by up to half a row interval. Fitted motors that are merely faster than the
    // model's by no more than that timing uncertainty (both time constants shorter by at most
    // half a row interval, within their uncertainties) may be an artefact of the command
    // sampling, and are not a finding.
    let t = &ctx.samples.t;
    let mut dts: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).filter(|d| d.is_finite() && *d > 0.0).collect();
    dts.sort_by(f64::total_cmp);
    let timing = 0.5 * dts.get(dts.len() / 2).copied().unwrap_or(0.0);
    hyps.push(
        Hypothesis::new(
            EffectKind::MotorAsymmetry,
            vec![up, down],
            vec![0.05 * up, 0.05 * down],
            vec![0.001; 2],
            vec![0.5; 2],
        )
        .build(|t| Effect::MotorAsymmetry { alpha_up: t[0], alpha_down: t[1] })
        .check(move |t| {
            let dev = (0..2).map(|i| (t[i] / nominal[i] - 1.0).abs()).fold(0.0, f64::max);
            within("largest relative time-constant change", dev, 0.05, 4.0)?;
            (0..2).try_for_each(|i| within("time constant (s)", t[i], 0.002, 0.3))
        })
        .indistinct(move |t, sigma| {
            let shift = [t[0] - nominal[0], t[1] - nominal[1]];
            let k = super::INDISTINCT_SIGMAS;
            let consistent = (0..2).all(|i| shift[i] - k * sigma[i] <= 0.0 && shift[i] + k * sigma[i] >= -timing);
            consistent.then(|| {
                format!(
                    "time constants shorter by {:.1} ± {:.1} / {:.1} ± {:.1} ms: consistent with the command-timing \
                     uncertainty of the recording (both shorter by at most half its row interval, {:.1} ms)",
                    -1e3 * shift[0],
                    1e3 * sigma[0],
                    -1e3 * shift[1],
                    1e3 * sigma[1],
                    1e3 * timing
                )
            })
        })
        .nonlinear(Vec::new()),
    );
    hyps.push(
        Hypothesis::new(EffectKind::MotorDelay, vec![0.0], vec![0.001], vec![0.0], vec![0.1])
            .physical_bounds()
            .build(|t| Effect::MotorDelay { delay: t[0] })
            .check(|t| within("delay (s)", t[0], 0.001, 0.075))
            .nonlinear(vec![vec![0.005], vec![0.015], vec![0.04]]),
    );
}
