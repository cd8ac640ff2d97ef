//! A nominal vehicle model from a log's own parameters, with the list of what had to be assumed.

use crate::model::{DragSpec, Geometry, MotorSpec, RotorSpec, VehicleModel};
use rotormix::GRAVITY;
use std::collections::BTreeMap;

/// What the user knows beyond the log.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NominalOptions {
    /// Vehicle mass, kg (PX4 has no mass parameter).
    pub mass: Option<f64>,
    /// Hover thrust in PX4's normalised thrust (0..1), overriding `MPC_THR_HOVER` (e.g. the
    /// median of `hover_thrust_estimate.hover_thrust`).
    pub hover_thrust: Option<f64>,
    /// Rotor count when the log has no `CA_ROTOR_COUNT`.
    pub rotors: Option<usize>,
}

/// Mass assumed when none is given, kg. Specific force (thrust / mass) and angular acceleration
/// (torque / inertia) of the nominal model do not depend on it, because the thrust scale is
/// derived from the hover thrust and the inertia is scaled with the mass.
pub const ASSUMED_MASS: f64 = 1.0;
/// Arm length assumed when the log has no rotor geometry, m.
pub const ASSUMED_ARM: f64 = 0.25;
/// Motor time constant assumed (PX4 has no parameter for it), s.
pub const ASSUMED_ALPHA: f64 = 0.03;
/// PX4's default `CA_ROTORi_KM`, m.
pub const PX4_DEFAULT_KM: f64 = 0.05;

/// [`nominal_model_with`] without user knowledge.
pub fn nominal_model(params: &BTreeMap<String, f64>) -> (VehicleModel, Vec<String>) {
    nominal_model_with(params, &NominalOptions::default())
}

/// The nominal model a PX4 user has from the log's parameters:
/// * N rotors from `CA_ROTOR_COUNT` (else [`NominalOptions::rotors`], else 4), their geometry from
///   `CA_ROTORi_PX/PY` (FRD → FLU: y negated; `PZ` is not used by the planar model);
/// * drag-torque directions from the sign of `CA_ROTORi_KM` (PX4: KM > 0 for a rotor spinning
///   counter-clockwise seen from above, whose reaction torque is +KM·f about FRD z, i.e. −KM·f
///   about FLU z: spec `direction = −sign(KM)`) and `kappa` = mean |KM|, m;
/// * thrust shape from PX4's thrust model `THR_MDL_FAC` = a: f(u) = F (a u² + (1 − a) u);
/// * thrust scale F (thrust of one rotor at u = 1, N) from the hover thrust `MPC_THR_HOVER` = h
///   (normalised thrust, the space in which PX4 applies the thrust model): N h F = m g;
/// * mass, inertia and motor time constants assumed (see the returned list);
/// * u in [0, 1] (`actuator_motors`, or PWM normalised by its range).
///
/// Returns the model and one sentence per value that had to be assumed.
pub fn nominal_model_with(params: &BTreeMap<String, f64>, opts: &NominalOptions) -> (VehicleModel, Vec<String>) {
    let p = |name: &str| params.get(name).copied().filter(|v| v.is_finite());
    let mut assumed = Vec::new();

    let n = match p("CA_ROTOR_COUNT").filter(|&n| n >= 1.0) {
        Some(n) => n as usize,
        None => {
            let n = opts.rotors.unwrap_or(4);
            assumed.push(format!("rotor count {n}: the log has no CA_ROTOR_COUNT (PX4 < 1.13 mixer files)"));
            n
        }
    };

    // Geometry and yaw moment ratios where the log has none: PX4's quad X for four rotors, else
    // the rotors evenly on a circle counter-clockwise from the front, directions alternating.
    let default_rotor = |i: usize| -> ([f64; 2], f64) {
        if n == 4 {
            // PX4 quad X order: 1 front right CCW, 2 back left CCW, 3 front left CW, 4 back right CW.
            let a = ASSUMED_ARM / std::f64::consts::SQRT_2;
            let frd = [[a, a], [-a, -a], [a, -a], [-a, a]][i];
            let km = [PX4_DEFAULT_KM, PX4_DEFAULT_KM, -PX4_DEFAULT_KM, -PX4_DEFAULT_KM][i];
            return ([frd[0], -frd[1]], km);
        }
        let angle = std::f64::consts::TAU * i as f64 / n as f64;
        let km = if i.is_multiple_of(2) { PX4_DEFAULT_KM } else { -PX4_DEFAULT_KM };
        ([ASSUMED_ARM * angle.cos(), ASSUMED_ARM * angle.sin()], km)
    };
    let mut rotors = Vec::with_capacity(n);
    let mut kms = Vec::with_capacity(n);
    let (mut missing_pos, mut missing_km) = (false, false);
    for i in 0..n {
        let (default_pos, default_km) = default_rotor(i);
        let pos = match (p(&format!("CA_ROTOR{i}_PX")), p(&format!("CA_ROTOR{i}_PY"))) {
            (Some(x), Some(y)) => [x, -y],
            _ => {
                missing_pos = true;
                default_pos
            }
        };
        let km = match p(&format!("CA_ROTOR{i}_KM")) {
            Some(k) => k,
            None => {
                missing_km = true;
                default_km
            }
        };
        kms.push(km);
        rotors.push(RotorSpec { position: pos, direction: if km > 0.0 { -1.0 } else { 1.0 } });
    }
    match (missing_pos, n == 4) {
        (true, true) => assumed.push(format!(
            "rotor positions: PX4 quad X order (1 front right, 2 back left, 3 front left, 4 back right) with arm length {ASSUMED_ARM} m (no CA_ROTORi_PX/PY parameters)"
        )),
        (true, false) => assumed.push(format!(
            "rotor positions: {n} rotors evenly on a circle of radius {ASSUMED_ARM} m, rotor 1 in front, numbered counter-clockwise seen from above (no CA_ROTORi_PX/PY parameters; check against the airframe)"
        )),
        (false, _) => {}
    }
    match (missing_km, n == 4) {
        (true, true) => assumed.push(format!(
            "rotor directions: PX4 quad X (1, 2 counter-clockwise; 3, 4 clockwise) with |KM| = {PX4_DEFAULT_KM} m (no CA_ROTORi_KM parameters)"
        )),
        (true, false) => assumed.push(format!(
            "rotor directions: alternating, rotor 1 counter-clockwise, with |KM| = {PX4_DEFAULT_KM} m (no CA_ROTORi_KM parameters)"
        )),
        (false, _) => {}
    }
    let kappa = kms.iter().map(|k| k.abs()).sum::<f64>() / n as f64;
    if kms.iter().any(|k| (k.abs() - kappa).abs() > 0.01 * kappa) {
        assumed.push(format!("kappa = {kappa:.4} m, the mean |CA_ROTORi_KM| (the rotors' values differ)"));
    }
    if kms.iter().any(|&k| k != 0.0) && (kappa - PX4_DEFAULT_KM).abs() < 1e-9 && !missing_km {
        assumed.push(format!(
            "kappa = {PX4_DEFAULT_KM} m is PX4's default CA_ROTORi_KM, usually not measured (real propellers: 0.005–0.02 m)"
        ));
    }

    // Thrust map.
    let a = match p("THR_MDL_FAC") {
        Some(a) => a.clamp(0.0, 1.0),
        None => {
            assumed.push("THR_MDL_FAC = 0 (linear thrust model, PX4's default): the log has no THR_MDL_FAC".into());
            0.0
        }
    };
    let in_range = |h: &f64| *h > 0.0 && *h < 1.0;
    let (hover, source) = match (opts.hover_thrust.filter(in_range), p("MPC_THR_HOVER").filter(in_range)) {
        (Some(h), _) => (h, "the median of hover_thrust_estimate.hover_thrust (valid samples)"),
        (None, Some(h)) => (h, "MPC_THR_HOVER (no valid hover_thrust_estimate)"),
        (None, None) => (0.5, "an assumed 0.5 (no MPC_THR_HOVER, no valid hover_thrust_estimate)"),
    };
    assumed.push(format!(
        "thrust scale: hover thrust {hover:.3} (normalised) from {source}, so that N rotors at it carry the weight"
    ));
    let mass = match opts.mass.filter(|&m| m.is_finite() && m > 0.0) {
        Some(m) => m,
        None => {
            assumed.push(format!(
                "mass {ASSUMED_MASS} kg (PX4 has no mass parameter); the thrust scale and inertia are scaled with it, so predicted specific force and angular acceleration do not depend on it"
            ));
            ASSUMED_MASS
        }
    };
    let f_max = mass * GRAVITY / (n as f64 * hover);
    if (a - 0.0).abs() < 1e-12 && p("THR_MDL_FAC").is_some() {
        assumed.push(
            "THR_MDL_FAC = 0 in the log: PX4 treats thrust as linear in u; real rotors are closer to quadratic (fit a thrust stand)"
                .into(),
        );
    }

    // Inertia: 40 % of the mass as point masses at the rotors, 60 % as a solid sphere of radius
    // arm/3 (a rough estimate; ≈ the Crazyflie's measured inertia at its mass and arm length).
    let arm = rotors.iter().map(|r| r.position[0].hypot(r.position[1])).sum::<f64>() / n as f64;
    let (mut jxx, mut jyy) = (0.0, 0.0);
    for r in &rotors {
        jxx += 0.4 * mass / n as f64 * r.position[1] * r.position[1];
        jyy += 0.4 * mass / n as f64 * r.position[0] * r.position[0];
    }
    let sphere = 0.6 * mass * 0.4 * (arm / 3.0).powi(2);
    let inertia = [jxx + sphere, jyy + sphere, 0.4 * mass * arm * arm + sphere];
    assumed.push(format!(
        "inertia [{:.3e}, {:.3e}, {:.3e}] kg m²: estimated from the mass and rotor positions (40 % of the mass at the rotors, the rest a sphere of radius arm/3)",
        inertia[0], inertia[1], inertia[2]
    ));
    assumed.push(format!(
        "alpha_up = alpha_down = {ASSUMED_ALPHA} s (PX4 logs no motor time constant; MOT_SLEW_MAX / CA_Ri_SLEW only limit the command rate)"
    ));
    if p("MC_BAT_SCALE_EN").is_some_and(|v| v != 0.0) {
        assumed.push("MC_BAT_SCALE_EN is on: PX4 already scales thrust commands for battery voltage, so battery_sag should look weaker than on a stand".into());
    }

    let model = VehicleModel {
        mass,
        inertia,
        motor: MotorSpec {
            thrust: [f_max * a, f_max * (1.0 - a), 0.0],
            drag: DragSpec::Kappa(kappa),
            alpha_up: ASSUMED_ALPHA,
            alpha_down: ASSUMED_ALPHA,
            u_min: 0.0,
            u_max: 1.0,
            fitness: None,
            v_ref: None,
        },
        geometry: Geometry::Rotors(rotors),
        effects: Vec::new(),
    };
    (model, assumed)
}
