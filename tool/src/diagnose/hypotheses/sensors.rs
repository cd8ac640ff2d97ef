//! Sensor hypotheses fitted on the residual channels: the accelerometer bias. (The gyro bias is
//! invisible in the angular-acceleration residual; it is fitted on attitude drift, see
//! [`super::gyro_bias`].)

use super::{within, Context, Hypothesis};
use crate::physics::effects::{Effect, EffectKind};

/// Adds `acc_bias`.
pub fn add(_ctx: &Context<'_>, hyps: &mut Vec<Hypothesis>) {
    hyps.push(
        Hypothesis::new(EffectKind::AccBias, vec![0.0; 3], vec![0.05; 3], vec![-3.0; 3], vec![3.0; 3])
            .build(|t| Effect::AccBias { bias: [t[0], t[1], t[2]] })
            .check(|t| {
                within("largest bias component (m/s²)", t.iter().fold(0.0f64, |a, b| a.max(b.abs())), 0.01, 1.0)
            }),
    );
}
