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
            // Within the torque-gain floor an inertia change is what the command sampling of
            // the recording can make ([`torque_gain_floor`]); a change worth reporting is larger.
            within("largest relative inertia change", dev, TORQUE_GAIN_FLOOR, 1.0)?;
            (0..3).try_for_each(|i| within("inertia ratio", t[i] / j[i], 0.35, 2.0))
        })
        .relinearised(),
    );
}

/// The largest apparent relative inertia increase that the recording's command sampling is taken
/// to make ([`torque_gain_floor`]); an `inertia` finding must change some axis by more.
pub const TORQUE_GAIN_FLOOR: f64 = 0.06;

/// The recording's torque-gain floor: an apparent inertia, kg m² (θ = (Jxx, Jyy, Jzz)), from the
/// nominal up to [`TORQUE_GAIN_FLOOR`] above it. A recording that keeps one command per row of a
/// controller that ran faster lacks the commands between rows, with which the controller had
/// already answered the angular acceleration; the rows' commands then predict more torque than
/// acted, in proportion to the angular acceleration, as a larger inertia would (never a smaller
/// one: the answer of a stabilising controller opposes the acceleration). See docs/diagnosis.md,
/// Limitations. It is never a finding: it is the nuisance against which
/// [`super::super::select`] checks the selection's entries.
pub fn torque_gain_floor(ctx: &Context<'_>) -> Hypothesis {
    let j = ctx.model.inertia;
    let mut h = Hypothesis::new(
        EffectKind::Inertia,
        j.to_vec(),
        j.iter().map(|v| 0.02 * v).collect(),
        j.map(|v| (1.0 - TORQUE_GAIN_FLOOR) * v).to_vec(),
        j.map(|v| (1.0 + TORQUE_GAIN_FLOOR) * v).to_vec(),
    )
    .build(|t| Effect::Inertia { inertia: [t[0], t[1], t[2]] })
    .relinearised();
    h.label = "torque-gain floor".into();
    h
}
