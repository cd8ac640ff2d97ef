//! Aerodynamic hypotheses: rotor drag, body drag, an external (world-fixed) force, ground effect.

use super::{within, Context, Hypothesis};
use crate::physics::effects::{ground_effect_factor, Effect, EffectKind, Window};
use rotormix::GRAVITY;

/// Adds the aerodynamic hypotheses the recording can test.
pub fn add(ctx: &Context<'_>, hyps: &mut Vec<Hypothesis>, notes: &mut Vec<String>) {
    if ctx.samples.vel.is_some() && ctx.max_speed >= 1.0 {
        hyps.push(rotor_drag());
        hyps.push(body_drag(ctx));
        hyps.push(rotor_moment(ctx));
    } else {
        notes.push("no velocity or no speed above 1 m/s: rotor_drag, body_drag and rotor_moment not tested".into());
    }
    hyps.push(external_force(ctx, None));
    if ctx.min_height < 1.0 {
        hyps.push(ground_effect(ctx));
    } else {
        notes.push("no height below 1 m recorded: ground_effect not tested".into());
    }
}

/// `rotor_drag`: θ = (dx, dy, dz), 1/s.
pub fn rotor_drag() -> Hypothesis {
    Hypothesis::new(EffectKind::RotorDrag, vec![0.0; 3], vec![0.1; 3], vec![0.0; 3], vec![5.0; 3])
        .physical_bounds()
        .build(|t| Effect::RotorDrag { dx: t[0], dy: t[1], dz: t[2] })
        .check(|t| {
            let m = t.iter().fold(0.0f64, |a, &b| a.max(b));
            within("largest drag coefficient (1/s)", m, 0.02, 1.8)?;
            within("dz (1/s)", t[2], 0.0, 1.0)
        })
}

/// `rotor_moment`: θ = (kx, ky), N m s/m. Plausible: |k| per kg of vehicle within the catalogue's
/// typical range (about 7e-4–2e-2 N m s/m per kg, effects.md) widened about three-fold; the
/// sign is free (a rotor plane below the centre of mass reverses it).
pub fn rotor_moment(ctx: &Context<'_>) -> Hypothesis {
    let m = ctx.model.mass;
    Hypothesis::new(EffectKind::RotorMoment, vec![0.0; 2], vec![1e-3 * m; 2], vec![-0.2 * m; 2], vec![0.2 * m; 2])
        .build(|t| Effect::RotorMoment { kx: t[0], ky: t[1] })
        .check(move |t| {
            within("largest rotor-moment coefficient per kg (N m s/m/kg)", t[0].abs().max(t[1].abs()) / m, 2.5e-4, 0.06)
        })
}

/// `body_drag`: θ = cd, kg/m.
pub fn body_drag(ctx: &Context<'_>) -> Hypothesis {
    let m = ctx.model.mass;
    let v2 = ctx.max_speed * ctx.max_speed;
    Hypothesis::new(EffectKind::BodyDrag, vec![0.0], vec![0.002 * m], vec![0.0], vec![0.2 * m])
        .physical_bounds()
        .build(|t| Effect::BodyDrag { cd: t[0] })
        .check(move |t| within("drag acceleration at the top speed (m/s²)", t[0] * v2 / m, 0.02, 0.03 * 100.0))
}

/// `external_force`: θ = (Fx, Fy, Fz), N, world; within `windows` when given.
pub fn external_force(ctx: &Context<'_>, windows: Option<Vec<Window>>) -> Hypothesis {
    let w = ctx.model.mass * GRAVITY;
    let ws = windows.clone();
    let mut h = Hypothesis::new(EffectKind::ExternalForce, vec![0.0; 3], vec![0.05 * w; 3], vec![-w; 3], vec![w; 3])
        .build(move |t| Effect::ExternalForce { force: [t[0], t[1], t[2]], windows: ws.clone() })
        .check(move |t| within("force / weight", (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt() / w, 0.003, 0.45));
    if windows.is_some() {
        h.label = format!("{} (windowed)", h.kind);
    }
    h.windows = windows;
    h
}

/// `ground_effect`: θ = R², m² (the effect is linear in R² near the no-effect point R = 0).
pub fn ground_effect(ctx: &Context<'_>) -> Hypothesis {
    let arm = ctx.arm;
    let zmin = ctx.min_height;
    let rmax = 3.0 * arm;
    let radius = |t: &[f64]| t[0].max(1e-12).sqrt();
    Hypothesis::new(EffectKind::GroundEffect, vec![0.0], vec![(0.2 * arm).powi(2)], vec![0.0], vec![rmax * rmax])
        .physical_bounds()
        .build(move |t| Effect::GroundEffect { rotor_radius: radius(t) })
        .check(move |t| {
            let r = radius(t);
            within("thrust gain at the lowest height", ground_effect_factor(r, zmin) - 1.0, 0.005, 0.5)?;
            within("rotor radius (m)", r, 0.0, 2.0 * arm)
        })
        .nonlinear(vec![])
}
