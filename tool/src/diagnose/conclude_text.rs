//! The sentences of the report: one per finding, in a flight engineer's words, and which manoeuvre
//! separates two confounded hypotheses.

use super::hypotheses::Context;
use crate::physics::effects::{ground_effect_factor, Effect, EffectKind};
use rotormix::rotor::Quadratic;
use rotormix::GRAVITY;

/// One sentence describing a fitted effect.
pub fn summary(e: &Effect, ctx: &Context<'_>) -> String {
    let m = ctx.model;
    match e {
        Effect::RotorDrag { dx, dy, dz } => format!(
            "rotor drag: the specific force opposes the body-frame velocity (dx {dx:.3}, dy {dy:.3}, dz {dz:.3} 1/s; \
             {:.2} m/s² at the top speed of {:.1} m/s); the model has no drag",
            dx.max(*dy) * ctx.max_speed,
            ctx.max_speed
        ),
        Effect::BodyDrag { cd } => format!(
            "quadratic body drag cd = {cd:.4} kg/m: {:.2} m/s² at the top speed of {:.1} m/s",
            cd * ctx.max_speed.powi(2) / m.mass,
            ctx.max_speed
        ),
        Effect::ExternalForce { force, windows } => {
            let f = (force[0].powi(2) + force[1].powi(2) + force[2].powi(2)).sqrt();
            let when = match windows {
                Some(w) => format!(" within {} window(s) from {:.1} s", w.len(), w.first().map_or(0.0, |w| w[0])),
                None => " throughout the flight".to_string(),
            };
            format!(
                "a world-fixed force of ({:.3}, {:.3}, {:.3}) N ({:.1} % of the weight){when}, as from wind or a tether",
                force[0],
                force[1],
                force[2],
                100.0 * f / (m.mass * GRAVITY)
            )
        }
        Effect::GroundEffect { rotor_radius } => format!(
            "ground effect: extra thrust close to the ground as Cheeseman–Bennett with rotor radius {rotor_radius:.3} m \
             (+{:.1} % at the lowest height of {:.2} m)",
            100.0 * (ground_effect_factor(*rotor_radius, ctx.min_height) - 1.0),
            ctx.min_height
        ),
        Effect::ThrustCurve { thrust } => format!(
            "the thrust map differs from the model's: f(u) = {:.4} u² + {:.4} u + {:.4} N, up to {:.1} % off over the \
             flown commands",
            thrust[0],
            thrust[1],
            thrust[2],
            100.0 * max_rel(ctx, Quadratic::from_array(*thrust), Quadratic::from_array(m.motor.thrust))
        ),
        Effect::DragTorqueCurve { torque } => format!(
            "the drag-torque map differs from the model's: τ(u) = {:.5} u² + {:.5} u + {:.5} N m (yaw torque per \
             command changes by up to {:.0} % over the flown commands; the constant term is not observable)",
            torque[0],
            torque[1],
            torque[2],
            100.0 * slope_change(ctx, Quadratic::from_array(*torque))
        ),
        Effect::MotorAsymmetry { alpha_up, alpha_down } => format!(
            "motor time constants differ from the model's: α_up {:.1} ms, α_down {:.1} ms (model {:.1} / {:.1} ms)",
            1e3 * alpha_up,
            1e3 * alpha_down,
            1e3 * m.motor.alpha_up,
            1e3 * m.motor.alpha_down
        ),
        Effect::MotorDelay { delay } => format!(
            "the rotors respond {:.1} ms late: a transport delay (or a time offset between log topics, or sensor \
             filtering delay, which look the same)",
            1e3 * delay
        ),
        Effect::RotorFitness { fitness } => {
            let base = m.fitness();
            let scale = super::hypotheses::rotors::common_scale(fitness, &base);
            let (i, g) = fitness.iter().zip(&base).map(|(g, b)| g / b).enumerate().min_by(|a, b| a.1.total_cmp(&b.1)).unwrap_or((0, 1.0));
            format!(
                "rotor fitness: rotor {} gives {:.1} % less thrust than the other rotors' common scale ({:+.1} % against \
                 the map; γ = {})",
                i + 1,
                100.0 * (1.0 - g / scale),
                100.0 * (scale - 1.0),
                list(fitness)
            )
        }
        Effect::RotorFault { rotor, onset, gamma } => {
            format!("rotor {rotor} lost {:.1} % of its thrust at t = {onset:.2} s", 100.0 * (1.0 - gamma))
        }
        Effect::BatterySag { v_ref, exponent } => format!(
            "thrust follows the battery voltage as (vbat / {v_ref:.2} V)^{exponent:.2}: {:.1} % less thrust at the lowest voltage",
            100.0 * (1.0 - (ctx.vbat.map_or(*v_ref, |v| v.0) / v_ref).powf(*exponent))
        ),
        Effect::ComOffset { x, y } => format!(
            "the centre of mass sits ({:.1}, {:.1}) mm from where the rotor layout assumes it: a constant roll/pitch \
             torque proportional to thrust, no yaw part",
            1e3 * x,
            1e3 * y
        ),
        Effect::Mass { mass } => format!(
            "the vehicle is {:.1} % {} than modelled ({mass:.4} kg against {:.4} kg); only thrust over mass is \
             observable in the specific force, so a mass change is told from a thrust-scale change only through the \
             torque channels (a thrust scale also scales the torques); this assumes the thrust map is right",
            100.0 * (mass / m.mass - 1.0).abs(),
            if *mass > m.mass { "heavier" } else { "lighter" },
            m.mass
        ),
        Effect::Inertia { inertia } => format!(
            "the inertia differs from the model's: [{:.3e}, {:.3e}, {:.3e}] kg m² ({:.0} %, {:.0} %, {:.0} % of the model)",
            inertia[0],
            inertia[1],
            inertia[2],
            100.0 * inertia[0] / m.inertia[0],
            100.0 * inertia[1] / m.inertia[1],
            100.0 * inertia[2] / m.inertia[2]
        ),
        Effect::GyroBias { bias } => format!(
            "gyro bias ({:.4}, {:.4}, {:.4}) rad/s: the integrated gyro drifts against the recorded attitude",
            bias[0], bias[1], bias[2]
        ),
        Effect::AccBias { bias } => {
            format!("accelerometer bias ({:.3}, {:.3}, {:.3}) m/s², fixed in the body frame", bias[0], bias[1], bias[2])
        }
        Effect::RotorInertia { j_rotor } => {
            format!("rotor inertia J_r = {j_rotor:.2e} kg m²: yaw reaction torque of rotor acceleration and gyroscopic torque")
        }
        Effect::Discovered { terms } => format!(
            "terms outside the catalogue: {}",
            terms.iter().map(ToString::to_string).collect::<Vec<_>>().join("; ")
        ),
        Effect::RotorMoment { kx, ky } => format!(
            "rotor moment: a roll/pitch moment proportional to the body-frame velocity (kx {kx:.2e}, ky {ky:.2e} N m s/m; \
             {:.1} rad/s² of angular acceleration at the top speed of {:.1} m/s); the model has none",
            (kx / m.inertia[0]).abs().max((ky / m.inertia[1]).abs()) * ctx.max_speed,
            ctx.max_speed
        ),
    }
}

fn list(v: &[f64]) -> String {
    let s: Vec<String> = v.iter().map(|g| format!("{g:.3}")).collect();
    format!("[{}]", s.join(", "))
}

fn max_rel(ctx: &Context<'_>, a: Quadratic<f64>, b: Quadratic<f64>) -> f64 {
    ctx.flown_commands(9)
        .iter()
        .map(|&u| ((a.eval(u) - b.eval(u)) / b.eval(u).abs().max(1e-12)).abs())
        .fold(0.0, f64::max)
}

fn slope_change(ctx: &Context<'_>, q: Quadratic<f64>) -> f64 {
    let nominal = super::hypotheses::rotors::nominal_torque(ctx);
    ctx.flown_commands(9).iter().map(|&u| (q.slope(u) / nominal.slope(u) - 1.0).abs()).fold(0.0, f64::max)
}

/// Which manoeuvre would separate two hypotheses that explain this recording equally well.
pub fn separating_manoeuvre(a: EffectKind, b: EffectKind) -> String {
    use EffectKind::*;
    let pair = |x: EffectKind, y: EffectKind| (a == x && b == y) || (a == y && b == x);
    let (how, why) = if pair(Mass, ThrustCurve) || pair(Mass, RotorFitness) {
        (
            "roll and pitch doublets at several thrust levels",
            "a thrust-map error also scales the torques, a mass error does not",
        )
    } else if pair(Mass, AccBias) || pair(ThrustCurve, AccBias) {
        (
            "thrust changes and tilted flight",
            "a mass or thrust error scales with thrust, an accelerometer bias is constant in the body frame",
        )
    } else if pair(Mass, ExternalForce) || pair(ThrustCurve, ExternalForce) {
        ("thrust changes and tilted flight", "a mass or thrust error scales with thrust, a world-fixed force does not")
    } else if pair(RotorDrag, ExternalForce) {
        (
            "out-and-back legs, or a yaw turn at speed",
            "drag follows the velocity, a wind force stays fixed in the world",
        )
    } else if pair(RotorDrag, BodyDrag) {
        ("flight over a wider speed range (above about 8 m/s)", "body drag grows with v², rotor drag with v")
    } else if pair(ComOffset, RotorFitness) {
        ("yaw manoeuvres", "a weak rotor also loses drag torque, a centre-of-mass offset has no yaw part")
    } else if pair(RotorMoment, ComOffset) || pair(RotorMoment, RotorFitness) || pair(RotorMoment, Inertia) {
        (
            "horizontal flight at several speeds, forward and sideways, without sharp turns",
            "the rotor moment follows the body velocity, a centre-of-mass offset or a weak rotor is constant per \
             thrust level and an inertia error follows the angular acceleration",
        )
    } else if pair(ExternalForce, AccBias) {
        ("yaw turns in hover", "a world-fixed force rotates in the body frame, a sensor bias does not")
    } else if pair(BatterySag, Mass) || pair(BatterySag, ThrustCurve) {
        ("a whole battery pack with throttle punches", "sag tracks the voltage, a mass or map error does not")
    } else if pair(GroundEffect, ThrustCurve) || pair(GroundEffect, Mass) {
        ("hover at several heights, close to the ground and above two rotor radii", "ground effect fades with height")
    } else if pair(MotorDelay, MotorAsymmetry) {
        (
            "square-wave commands in both directions",
            "a delay shifts rises and falls alike, asymmetry changes their shapes",
        )
    } else if pair(DragTorqueCurve, RotorInertia) || pair(DragTorqueCurve, Inertia) {
        ("yaw steps at several thrust levels", "the drag-torque slope changes with thrust, inertia does not")
    } else if pair(RotorFault, ExternalForce) {
        ("(already in the data) the torque channels", "a rotor fault changes the torques, an external force does not")
    } else {
        ("a manoeuvre that excites their regressors differently", "see docs/diagnosis.md")
    };
    format!("{a} and {b} explain this recording about equally well; {how} would separate them ({why})")
}
