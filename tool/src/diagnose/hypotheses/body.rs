//! Rigid-body hypotheses: mass and inertia.

use super::{within, Context, Hypothesis};
use crate::physics::effects::{Effect, EffectKind};

/// Adds `mass` and `inertia`.
pub fn add(ctx: &Context<'_>, hyps: &mut Vec<Hypothesis>) {
    let m = ctx.model.mass;
    hyps.push(
        Hypothesis::new(EffectKind::Mass, vec![m], vec![0.01 * m], vec![0.4 * m], vec![2.5 * m])
            .build(|t| Effect::Mass { mass: t[0] })
            .check(move |t| within("relative mass change", (t[0] / m - 1.0).abs(), 0.01, 0.45))
            .relinearised(),
    );
    let j = ctx.model.inertia;
    hyps.push(
        Hypothesis::new(
            EffectKind::Inertia,
            j.to_vec(),
            j.iter().map(|v| 0.02 * v).collect(),
            j.map(|v| 0.2 * v).to_vec(),
            j.map(|v| 5.0 * v).to_vec(),
        )
        .build(|t| Effect::Inertia { inertia: [t[0], t[1], t[2]] })
        .check(move |t| {
            let dev = (0..3).map(|i| (t[i] / j[i] - 1.0).abs()).fold(0.0, f64::max);
            // Below 6 % an inertia change is within what the command sampling of the recording
            // (intermediate commands the plant saw but the log lacks, which shift and smear the
            // torque timing) explains; a change worth reporting is larger.
            within("largest relative inertia change", dev, 0.06, 1.0)?;
            (0..3).try_for_each(|i| within("inertia ratio", t[i] / j[i], 0.35, 2.0))
        })
        .relinearised(),
    );
}
