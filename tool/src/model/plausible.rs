//! Physical plausibility of a vehicle model: hard ranges outside which a value describes no
//! multirotor (refused by the reader: such values only make the numbers overflow), and softer
//! checks that catch the usual unit mistakes (warnings naming the key and the likely slip). The
//! ranges are in `docs/formats.md`.

use super::{DragSpec, Geometry, VehicleModel};

/// Standard gravity, m/s².
const G: f64 = 9.81;

/// One value out of its range: the key path and what is wrong (with the likely mistake).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Implausible {
    /// Key path in the model file, e.g. `inertia`.
    pub key: &'static str,
    /// What is wrong and what was probably meant.
    pub message: String,
}

fn out(key: &'static str, message: String) -> Implausible {
    Implausible { key, message }
}

/// The hard ranges, SI units: [`MASS_RANGE`] kg, [`INERTIA_RANGE`] kg m², [`LENGTH_RANGE`] m (arm
/// length, rotor distance), [`TIME_CONSTANT_RANGE`] s, thrust at full command up to [`MAX_THRUST`]
/// N, |κ| up to [`MAX_KAPPA`] m, `v_ref` in [`V_REF_RANGE`] V, commands within ±[`MAX_COMMAND`].
pub const MASS_RANGE: (f64, f64) = (1e-3, 1e4);
/// See [`MASS_RANGE`].
pub const INERTIA_RANGE: (f64, f64) = (1e-10, 1e5);
/// See [`MASS_RANGE`].
pub const LENGTH_RANGE: (f64, f64) = (1e-3, 100.0);
/// See [`MASS_RANGE`].
pub const TIME_CONSTANT_RANGE: (f64, f64) = (1e-6, 10.0);
/// See [`MASS_RANGE`].
pub const MAX_THRUST: f64 = 1e6;
/// See [`MASS_RANGE`].
pub const MAX_KAPPA: f64 = 1.0;
/// See [`MASS_RANGE`].
pub const V_REF_RANGE: (f64, f64) = (0.1, 1000.0);
/// See [`MASS_RANGE`].
pub const MAX_COMMAND: f64 = 1e6;

fn within(key: &'static str, x: f64, (lo, hi): (f64, f64), unit: &str) -> Result<(), Implausible> {
    if x >= lo && x <= hi {
        Ok(())
    } else {
        Err(out(key, format!("{x:?} {unit} is outside the physical range [{lo:e}, {hi:e}] {unit} of a multirotor")))
    }
}

fn geometry_key(m: &VehicleModel) -> &'static str {
    match m.geometry {
        Geometry::ArmLength(_) => "arm_length",
        Geometry::Rotors(_) => "rotor",
    }
}

/// Refuses values outside the hard ranges (see [`MASS_RANGE`]), the first one found.
pub fn check_ranges(m: &VehicleModel) -> Result<(), Implausible> {
    within("mass", m.mass, MASS_RANGE, "kg")?;
    for i in m.inertia {
        within("inertia", i, INERTIA_RANGE, "kg m²")?;
    }
    for l in m.rotor_distances() {
        within(geometry_key(m), l, LENGTH_RANGE, "m")?;
    }
    within("motor.alpha_up", m.motor.alpha_up, TIME_CONSTANT_RANGE, "s")?;
    within("motor.alpha_down", m.motor.alpha_down, TIME_CONSTANT_RANGE, "s")?;
    for u in [m.motor.u_min, m.motor.u_max] {
        within("motor.u_max", u, (-MAX_COMMAND, MAX_COMMAND), "")?;
    }
    let f_max = full_thrust(m);
    if !(-MAX_THRUST..=MAX_THRUST).contains(&f_max) {
        return Err(out("motor.thrust", format!("{f_max} N at u_max is beyond {MAX_THRUST:e} N per rotor")));
    }
    if let DragSpec::Kappa(k) = m.motor.drag {
        within("motor.kappa", k.abs(), (0.0, MAX_KAPPA), "m")?;
    }
    if let Some(v) = m.motor.v_ref {
        if v <= 0.0 {
            return Err(out("motor.v_ref", format!("must be a battery voltage > 0 V, got {v:?} V")));
        }
        within("motor.v_ref", v, V_REF_RANGE, "V")?;
    }
    Ok(())
}

/// Thrust of one rotor at full command, f(u_max), N.
fn full_thrust(m: &VehicleModel) -> f64 {
    let [k2, k1, k0] = m.motor.thrust;
    let u = m.motor.u_max;
    k2 * u * u + k1 * u + k0
}

/// The softer checks, each a likely unit mistake: thrust-to-weight below 1 (cannot hover) or above
/// 30; inertia far from m l² (ratio outside [0.01, 20]: g·cm² is ×10⁷, g·m² ×10³ the SI value);
/// a mass above 100 kg (grams?); time constants above 0.5 s (milliseconds?); arms above 5 m (mm or
/// cm?); a principal moment larger than the other two together (not a rigid body).
pub fn plausibility(m: &VehicleModel) -> Vec<Implausible> {
    let mut w = Vec::new();
    let n = m.rotor_count() as f64;
    let ratio = n * full_thrust(m) / (m.mass * G);
    if ratio < 1.0 {
        w.push(out(
            "motor.thrust",
            format!(
                "thrust-to-weight {ratio:.3} < 1: the vehicle cannot hover at full command (thrust in gram-force \
                 instead of newtons, or mass in grams instead of kilograms?)"
            ),
        ));
    } else if ratio > 30.0 {
        w.push(out("motor.thrust", format!("thrust-to-weight {ratio:.1} > 30: thrust in newtons and mass in kg?")));
    }
    let distances = m.rotor_distances();
    let l = distances.iter().sum::<f64>() / distances.len().max(1) as f64;
    let scale = m.mass * l * l;
    let (lo, hi) = m.inertia.iter().fold((f64::MAX, 0.0_f64), |(a, b), &i| (a.min(i / scale), b.max(i / scale)));
    if hi > 20.0 {
        w.push(out(
            "inertia",
            format!(
                "up to {hi:.3e} × mass × arm²: a multirotor has 0.05–2; given in g·cm² (10⁷ × kg m²) or g·m² \
                 (10³ ×) instead of kg m²?"
            ),
        ));
    } else if lo < 0.01 {
        w.push(out(
            "inertia",
            format!("down to {lo:.3e} × mass × arm²: a multirotor has 0.05–2; given in kg cm² read as kg m²?"),
        ));
    }
    let [a, b, c] = m.inertia;
    if a > b + c || b > a + c || c > a + b {
        w.push(out("inertia", "one principal moment exceeds the sum of the other two: no rigid body has this".into()));
    }
    if m.mass > 100.0 {
        w.push(out("mass", format!("{} kg: given in grams?", m.mass)));
    }
    for (key, alpha) in [("motor.alpha_up", m.motor.alpha_up), ("motor.alpha_down", m.motor.alpha_down)] {
        if alpha > 0.5 {
            w.push(out(key, format!("{alpha} s: motor time constants are 5–100 ms; given in milliseconds?")));
        }
    }
    if l > 5.0 {
        w.push(out(geometry_key(m), format!("{l} m from the centre of mass: given in mm or cm?")));
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_vehicle_is_plausible() {
        let m = VehicleModel::paper_reference();
        assert_eq!(check_ranges(&m), Ok(()));
        assert!(plausibility(&m).is_empty(), "{:?}", plausibility(&m));
    }

    #[test]
    fn unit_slips_are_named() {
        let mut m = VehicleModel::paper_reference();
        m.inertia = m.inertia.map(|i| i * 1e7);
        let w = plausibility(&m);
        assert!(w.iter().any(|w| w.key == "inertia" && w.message.contains("g·cm²")), "{w:?}");
        let mut m = VehicleModel::paper_reference();
        m.motor.thrust = m.motor.thrust.map(|k| k * 0.001);
        let w = plausibility(&m);
        assert!(w.iter().any(|w| w.key == "motor.thrust" && w.message.contains("cannot hover")), "{w:?}");
        let mut m = VehicleModel::paper_reference();
        m.mass = 1e308;
        assert_eq!(check_ranges(&m).unwrap_err().key, "mass");
        m.mass = 1e-300;
        assert_eq!(check_ranges(&m).unwrap_err().key, "mass");
        let mut m = VehicleModel::paper_reference();
        m.motor.v_ref = Some(0.0);
        assert_eq!(check_ranges(&m).unwrap_err().key, "motor.v_ref");
    }
}
