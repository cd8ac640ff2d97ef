//! Rotor hypotheses: thrust and drag-torque maps, rotor fitness and faults, battery sag, a
//! centre-of-mass offset (which acts like a moved rotor layout) and rotor inertia.

use super::{within, Context, Hypothesis};
use crate::model::DragSpec;
use crate::physics::effects::{Effect, EffectKind};
use rotormix::rotor::Quadratic;

/// Adds the rotor hypotheses the recording can test.
pub fn add(ctx: &Context<'_>, hyps: &mut Vec<Hypothesis>, notes: &mut Vec<String>) {
    hyps.push(thrust_curve(ctx));
    hyps.push(drag_torque_curve(ctx));
    hyps.push(rotor_fitness(ctx));
    hyps.push(com_offset(ctx));
    match ctx.vbat {
        Some((lo, med, hi)) if hi - lo >= 0.01 * med => hyps.push(battery_sag(ctx)),
        Some(_) => notes.push("battery voltage nearly constant: battery_sag not tested".into()),
        None => notes.push("no vbat: battery_sag not tested".into()),
    }
    if ctx.samples.w.is_some() {
        hyps.push(rotor_inertia(ctx));
    } else {
        notes.push("no rotor speeds: rotor_inertia not tested".into());
    }
}

/// `thrust_curve`: θ = [k2, k1, k0] of the true thrust map, N.
pub fn thrust_curve(ctx: &Context<'_>) -> Hypothesis {
    let k = ctx.model.motor.thrust;
    let nominal = Quadratic::from_array(k);
    let scale = nominal.eval(ctx.model.motor.u_max).abs().max(1e-9);
    let flown: Vec<f64> = ctx.flown_commands(9);
    let range = ctx.u_range;
    Hypothesis::new(
        EffectKind::ThrustCurve,
        k.to_vec(),
        vec![0.01 * scale; 3],
        vec![-10.0 * scale; 3],
        vec![10.0 * scale; 3],
    )
    .build(|t| Effect::ThrustCurve { thrust: [t[0], t[1], t[2]] })
    .check(move |t| {
        let q = Quadratic::new(t[0], t[1], t[2]);
        // Relative to the largest nominal thrust over the flown commands, not to the thrust at
        // each command: near zero thrust any change would look large.
        let largest = flown.iter().map(|&u| nominal.eval(u).abs()).fold(0.0, f64::max).max(1e-300);
        let dev = flown.iter().map(|&u| (q.eval(u) - nominal.eval(u)).abs()).fold(0.0, f64::max) / largest;
        if q.slope(range.0) <= 0.0 || q.slope(range.1) <= 0.0 {
            return Err("thrust map not increasing over the flown commands".into());
        }
        within(
            "largest thrust-map change over the flown commands, relative to the largest thrust there",
            dev,
            0.01,
            0.45,
        )
    })
}

/// The nominal drag-torque map as a polynomial in u (κ f(u) for a constant κ).
pub fn nominal_torque(ctx: &Context<'_>) -> Quadratic<f64> {
    match ctx.model.motor.drag {
        DragSpec::Torque(t) => Quadratic::from_array(t),
        DragSpec::Kappa(kappa) => {
            let f = ctx.model.motor.thrust;
            Quadratic::new(kappa * f[0], kappa * f[1], kappa * f[2])
        }
    }
}

/// `drag_torque_curve`: θ = (k2, k1) of τ(u); k0 stays nominal because Σ s_i = 0 makes a constant
/// torque offset invisible in yaw (it cancels between the rotors).
pub fn drag_torque_curve(ctx: &Context<'_>) -> Hypothesis {
    let nominal = nominal_torque(ctx);
    let scale = nominal.eval(ctx.model.motor.u_max).abs().max(1e-12);
    let k0 = nominal.k0;
    let flown = ctx.flown_commands(9);
    Hypothesis::new(
        EffectKind::DragTorqueCurve,
        vec![nominal.k2, nominal.k1],
        vec![0.02 * scale; 2],
        vec![-20.0 * scale; 2],
        vec![20.0 * scale; 2],
    )
    .build(move |t| Effect::DragTorqueCurve { torque: [t[0], t[1], k0] })
    .check(move |t| {
        let q = Quadratic::new(t[0], t[1], k0);
        // Relative to the largest nominal slope over the flown commands, not to the slope at each
        // command: near the vertex of τ(u) the slope vanishes and any change would look large.
        let largest = flown.iter().map(|&u| nominal.slope(u).abs()).fold(0.0, f64::max).max(1e-300);
        let dev = flown.iter().map(|&u| (q.slope(u) - nominal.slope(u)).abs()).fold(0.0, f64::max) / largest;
        if flown.iter().any(|&u| q.eval(u) <= 0.0) {
            return Err("drag torque not positive over the flown commands".into());
        }
        within("largest change of dτ/du over the flown commands, relative to its largest value there", dev, 0.03, 2.0)
    })
}

/// `rotor_fitness`: θ = (γ_1 … γ_N).
pub fn rotor_fitness(ctx: &Context<'_>) -> Hypothesis {
    let g0 = ctx.model.fitness();
    let n = g0.len();
    let base = g0.clone();
    Hypothesis::new(EffectKind::RotorFitness, g0, vec![0.02; n], vec![0.2; n], vec![2.0; n])
        .build(|t| Effect::RotorFitness { fitness: t.to_vec() })
        .check(move |t| {
            let dev = t.iter().zip(&base).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            within("largest fitness change", dev, 0.01, 0.45)?;
            t.iter().try_for_each(|&g| within("fitness", g, 0.55, 1.45))?;
            rotors_differ(t, &base)
        })
}

/// The rotors' common thrust scale relative to the model: the median of γ_i / γ_i,model.
pub fn common_scale(fitness: &[f64], base: &[f64]) -> f64 {
    let mut r: Vec<f64> = fitness.iter().zip(base).map(|(g, b)| g / b).collect();
    r.sort_by(f64::total_cmp);
    let n = r.len();
    if n == 0 {
        1.0
    } else if n % 2 == 1 {
        r[n / 2]
    } else {
        0.5 * (r[n / 2 - 1] + r[n / 2])
    }
}

/// A fitness pattern is a per-rotor finding only when the rotors differ from their common scale
/// by more than that scale differs from the model: a change shared by all rotors is a thrust-scale
/// change (thrust_curve, battery_sag; mass, which only the torque channels separate from it), never
/// one "weak" rotor.
fn rotors_differ(fitness: &[f64], base: &[f64]) -> Result<(), String> {
    let s = common_scale(fitness, base);
    let spread = fitness.iter().zip(base).map(|(g, b)| (g / b - s).abs()).fold(0.0, f64::max);
    if spread > (s - 1.0).abs() {
        Ok(())
    } else {
        Err(format!(
            "a change shared by all rotors (common scale {:.1} %, the rotors differ from it by at most {:.1} %): a \
             thrust-scale change, not a per-rotor one",
            100.0 * (s - 1.0),
            100.0 * spread
        ))
    }
}

/// `rotor_fault` of rotor `rotor` (1-based) from `onset` s: θ = γ (remaining thrust fraction).
pub fn rotor_fault(rotor: usize, onset: f64, t_end: f64) -> Hypothesis {
    let mut h = Hypothesis::new(EffectKind::RotorFault, vec![1.0], vec![0.02], vec![0.0], vec![1.5])
        .build(move |t| Effect::RotorFault { rotor, onset, gamma: t[0] })
        .check(|t| within("thrust loss", 1.0 - t[0], 0.03, 0.75));
    h.label = format!("{} (rotor {rotor} from {onset:.2} s)", h.kind);
    h.windows = Some(vec![[onset, t_end]]);
    h
}

/// `battery_sag`: θ = exponent; v_ref is the model's, else the median recorded voltage.
pub fn battery_sag(ctx: &Context<'_>) -> Hypothesis {
    let (lo, med, hi) = ctx.vbat.unwrap_or((1.0, 1.0, 1.0));
    let v_ref = ctx.model.motor.v_ref.unwrap_or(med);
    let span = (hi / v_ref).ln().abs().max((lo / v_ref).ln().abs());
    Hypothesis::new(EffectKind::BatterySag, vec![0.0], vec![0.1], vec![-3.0], vec![8.0])
        .build(move |t| Effect::BatterySag { v_ref, exponent: t[0] })
        .check(move |t| {
            within("thrust change over the voltage range", (t[0] * span).abs(), 0.005, 1.0)?;
            within("exponent", t[0], 0.3, 5.5)
        })
        .relinearised()
}

/// `com_offset`: θ = (x, y), m.
pub fn com_offset(ctx: &Context<'_>) -> Hypothesis {
    let arm = ctx.arm;
    Hypothesis::new(EffectKind::ComOffset, vec![0.0; 2], vec![0.01 * arm; 2], vec![-arm; 2], vec![arm; 2])
        .build(|t| Effect::ComOffset { x: t[0], y: t[1] })
        .check(move |t| within("offset / arm length", t[0].hypot(t[1]) / arm, 0.002, 0.25))
}

/// `rotor_inertia`: θ = J_r, kg m².
pub fn rotor_inertia(ctx: &Context<'_>) -> Hypothesis {
    let jz = ctx.model.inertia[2];
    Hypothesis::new(EffectKind::RotorInertia, vec![0.0], vec![0.002 * jz], vec![0.0], vec![0.2 * jz])
        .physical_bounds()
        .build(|t| Effect::RotorInertia { j_rotor: t[0] })
        .check(move |t| within("rotor inertia / Jzz", t[0] / jz, 1e-4, 0.05))
}
