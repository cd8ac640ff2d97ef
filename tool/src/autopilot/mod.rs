//! Autopilot parameters from a thrust curve: PX4, ArduPilot and Betaflight settings, each in the
//! autopilot's own curve form ([`forms`]), with the fitted range and how closely the form follows
//! the measured curve.
//!
//! The input is a [`ThrustCurve`]: thrust samples against the command u (normalized over the
//! declared command range, e.g. 1000–2000 µs → 0–1), the eq. (3) fit f(u) of those samples with its
//! residual, and, where measured, the drag-torque ratio κ (eq. 5, constant least squares) and the
//! battery-sag exponent. Each autopilot's form is fitted to the samples; the form is then compared
//! with the eq. (3) fit over the measured command span, and where it departs by more than twice
//! the fit's RMS residual (the band the measurement itself supports), the report says over which
//! commands and by how much.
//!
//! Frames: PX4's `CA_ROTORn_KM` is positive for a rotor spinning counter-clockwise seen from above
//! (PX4's `ActuatorEffectivenessRotors`: the moment −CT·KM·axis with the thrust axis (0, 0, −1) in
//! FRD is a positive, clockwise-from-above yaw moment: the reaction to a counter-clockwise rotor).

pub mod files;
pub mod forms;

use crate::model::{Geometry, VehicleModel};
use crate::stand::StandFit;
use forms::{Form, FormFit, Shape};
use rotormix::rotor::Quadratic;
use std::fmt::Write as _;

/// A rotor's direction of rotation seen from above.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spin {
    /// Counter-clockwise seen from above.
    CounterClockwise,
    /// Clockwise seen from above.
    Clockwise,
}

impl Spin {
    /// `ccw` or `cw`.
    pub fn parse(s: &str) -> Option<Spin> {
        match s.trim().to_ascii_lowercase().as_str() {
            "ccw" => Some(Spin::CounterClockwise),
            "cw" => Some(Spin::Clockwise),
            _ => None,
        }
    }

    /// +1 for counter-clockwise, −1 for clockwise: PX4's sign of `CA_ROTORn_KM`.
    pub fn px4_sign(self) -> f64 {
        match self {
            Spin::CounterClockwise => 1.0,
            Spin::Clockwise => -1.0,
        }
    }
}

/// The battery-sag fit: thrust at a fixed command ∝ (V / v_ref)^exponent over the voltages measured.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VoltageDependence {
    /// The exponent n.
    pub exponent: f64,
    /// Its standard error.
    pub std_error: f64,
    /// The lowest and highest voltage measured, V.
    pub volts: (f64, f64),
}

/// One rotor's thrust curve, as measured on a stand or fitted from a flight.
#[derive(Clone, Debug, PartialEq)]
pub struct ThrustCurve {
    /// (u, thrust N): the measured rows, or points of a flight's fitted map.
    pub samples: Vec<(f64, f64)>,
    /// f(u) of eq. (3) fitted to them, N.
    pub reference: Quadratic<f64>,
    /// The RMS residual of that fit, N (`None` for a map without measured rows).
    pub residual: Option<f64>,
    /// The command span measured: lowest command with thrust (spin-up) and highest command.
    pub span: (f64, f64),
    /// Constant drag-torque ratio κ = τ / f, m, where torque was measured.
    pub kappa: Option<f64>,
    /// The battery-sag fit, where voltage was measured and varies at fixed commands.
    pub voltage: Option<VoltageDependence>,
}

impl ThrustCurve {
    /// The curve of a thrust-stand fit: its rows, eq. (3), the constant κ and the battery sag
    /// (where it was applied to the fits).
    pub fn from_stand(fit: &StandFit) -> ThrustCurve {
        let volts = fit
            .used
            .iter()
            .filter_map(|r| r.voltage)
            .fold(None, |acc: Option<(f64, f64)>, v| Some(acc.map_or((v, v), |(lo, hi)| (lo.min(v), hi.max(v)))));
        let voltage = match (fit.battery_sag.filter(|_| fit.voltage_normalised), volts) {
            (Some(b), Some(volts)) => Some(VoltageDependence { exponent: b.exponent, std_error: b.std_error, volts }),
            _ => None,
        };
        ThrustCurve {
            samples: fit.used.iter().map(|r| (r.u, r.thrust)).collect(),
            reference: fit.thrust.poly,
            residual: Some(fit.thrust.rms),
            span: fit.u_span,
            kappa: fit.kappa_constant.map(|(k, _)| k),
            voltage,
        }
    }
}

impl ThrustCurve {
    /// The curve of a vehicle model's `[motor]` table with its parameter-replacing effects applied
    /// (a fitted `thrust_curve` or `drag_torque_curve`), sampled at 41 commands over [u_min, u_max];
    /// κ is the least-squares constant over those commands. There are no measured rows, so no
    /// residual. With the model's rotors (eq. 1 order and signs: direction +1 is a drag torque
    /// about +z, a clockwise rotor seen from above) and fitness factors.
    pub fn from_model(model: &VehicleModel) -> Result<(ThrustCurve, Vec<RotorSetup>), rotormix::Error> {
        let m = model.effective();
        let rotor = m.rotor_model()?;
        let (u0, u1) = (m.motor.u_min, m.motor.u_max);
        let samples: Vec<(f64, f64)> =
            (0..=40).map(|k| u0 + (u1 - u0) * k as f64 / 40.0).map(|u| (u, rotor.thrust(u))).collect();
        let (tf, ff) = samples
            .iter()
            .filter(|s| s.1 > 0.0)
            .fold((0.0, 0.0), |(a, b), &(_, f)| (a + rotor.kappa(f) * f * f, b + f * f));
        let directions: Vec<f64> = match &m.geometry {
            Geometry::ArmLength(_) => m.airframe()?.directions().to_vec(),
            Geometry::Rotors(r) => r.iter().map(|r| r.direction).collect(),
        };
        let fitness = m.motor.fitness.clone().unwrap_or_else(|| vec![1.0; directions.len()]);
        let rotors = directions
            .iter()
            .zip(fitness)
            .map(|(&d, fitness)| RotorSetup {
                spin: if d > 0.0 { Spin::Clockwise } else { Spin::CounterClockwise },
                fitness,
            })
            .collect();
        let curve = ThrustCurve {
            samples,
            reference: Quadratic::from_array(m.motor.thrust),
            residual: None,
            span: (u0, u1),
            kappa: (ff > 0.0).then(|| tf / ff),
            voltage: None,
        };
        Ok((curve, rotors))
    }
}

impl ThrustCurve {
    /// The command where the thrust starts: the increasing root f(u) = 0 of eq. (3), within
    /// [0, lowest command measured] (ArduPilot's `MOT_SPIN_MIN`, "the point at which the thrust
    /// starts"; the output minimum of PX4 and Betaflight's idle for their forms' g(0) = 0).
    pub fn thrust_start(&self) -> f64 {
        let u = self.reference.increasing_root(0.0);
        let u = if u.is_finite() { u } else { self.span.0 };
        round_down(u.clamp(0.0, self.span.0.max(0.0)), 3) + 0.0
    }
}

/// An autopilot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Autopilot {
    /// PX4 (control allocator, `THR_MDL_FAC`).
    Px4,
    /// ArduPilot Copter (`MOT_THST_EXPO`).
    ArduPilot,
    /// Betaflight 4.3 and later (`thrust_linear`).
    Betaflight,
}

impl Autopilot {
    /// The name as the autopilot spells it.
    pub fn name(self) -> &'static str {
        match self {
            Autopilot::Px4 => "PX4",
            Autopilot::ArduPilot => "ArduPilot",
            Autopilot::Betaflight => "Betaflight",
        }
    }
}

/// One parameter value.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The parameter's name.
    pub name: String,
    /// Its value.
    pub value: f64,
    /// Decimals to print (0 for an integer parameter).
    pub decimals: usize,
    /// What it means or assumes.
    pub note: String,
}

impl Setting {
    fn new(name: impl Into<String>, value: f64, decimals: usize, note: impl Into<String>) -> Setting {
        Setting { name: name.into(), value, decimals, note: note.into() }
    }

    /// The value as the parameter takes it.
    pub fn value_text(&self) -> String {
        format!("{:.*}", self.decimals, self.value)
    }
}

/// How closely a fitted form follows the eq. (3) fit over the measured commands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Agreement {
    /// The largest |T_form(u) − f(u)|, N, and the command where it is.
    pub max_deviation: (f64, f64),
    /// Twice the eq. (3) fit's RMS residual, N (`None`: no measured residual to judge by).
    pub band: Option<f64>,
    /// The commands where the deviation exceeds the band (first and last), if any.
    pub outside: Option<(f64, f64)>,
}

/// One autopilot's settings for a thrust curve.
#[derive(Clone, Debug, PartialEq)]
pub struct AutopilotSettings {
    /// The autopilot.
    pub autopilot: Autopilot,
    /// The curve form fitted.
    pub fit: FormFit,
    /// How it follows the measured curve.
    pub agreement: Agreement,
    /// The parameters, in the order to set them.
    pub settings: Vec<Setting>,
    /// Further remarks (what the form cannot express).
    pub remarks: Vec<String>,
}

/// One rotor of the vehicle, in the autopilot's rotor order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotorSetup {
    /// Its direction of rotation.
    pub spin: Spin,
    /// Its fitness factor γ (thrust relative to the curve), 1 for a healthy rotor.
    pub fitness: f64,
}

/// The settings of every autopilot for `curve`; `rotors` (in the autopilot's rotor order) gives
/// PX4's per-rotor `CA_ROTORn_KM` and `CA_ROTORn_CT` (CT scaled by each rotor's fitness), without
/// it they are stated for one rotor. `None` if the curve has fewer than three samples in a form's
/// span.
pub fn settings(curve: &ThrustCurve, rotors: Option<&[RotorSetup]>) -> Option<Vec<AutopilotSettings>> {
    Some(vec![px4(curve, rotors)?, ardupilot(curve)?, betaflight(curve)?])
}

/// PX4: `THR_MDL_FAC` over the whole output range, CT the thrust at full output, KM = ±κ.
fn px4(curve: &ThrustCurve, rotors: Option<&[RotorSetup]>) -> Option<AutopilotSettings> {
    let start = curve.thrust_start();
    let fit = Form { shape: Shape::Quadratic, range: (0.0, 1.0), span: (start, 1.0) }.fit(&curve.samples)?;
    let mut settings = vec![Setting::new(
        "THR_MDL_FAC",
        fit.p,
        3,
        "thrust = CT·((1 − f)·s + f·s²), s the output between its minimum and maximum",
    )];
    let ct_note = "N at full output; PX4 uses the rotors' CT relative to each other";
    match rotors {
        Some(rotors) => {
            for (n, r) in rotors.iter().enumerate() {
                settings.push(Setting::new(format!("CA_ROTOR{n}_CT"), r.fitness * fit.t_max, 3, ct_note));
                if let Some(k) = curve.kappa {
                    let sign = r.spin.px4_sign();
                    let dir = if sign > 0.0 { "counter-clockwise rotor" } else { "clockwise rotor" };
                    settings.push(Setting::new(
                        format!("CA_ROTOR{n}_KM"),
                        sign * k,
                        4,
                        format!("drag torque / thrust, m ({dir})"),
                    ));
                }
            }
        }
        None => {
            settings.push(Setting::new("CA_ROTORn_CT", fit.t_max, 3, ct_note));
            if let Some(k) = curve.kappa {
                settings.push(Setting::new(
                    "CA_ROTORn_KM",
                    k,
                    4,
                    "drag torque / thrust, m: +value for counter-clockwise rotors (seen from above), −value for clockwise",
                ));
            }
        }
    }
    let mut remarks = Vec::new();
    if start > 0.0 {
        remarks.push(format!(
            "fitted with the output minimum (PWM_MAIN_MINn, or the DShot minimum) at u = {start:.3} of the command \
             range, where the thrust starts"
        ));
    }
    if curve.span.1 < 0.99 {
        remarks.push(format!(
            "CT is the form's thrust at full output, beyond the highest command measured (u = {:.3})",
            curve.span.1
        ));
    }
    if curve.kappa.is_none() {
        remarks.push("CA_ROTORn_KM needs a drag-torque column (not measured)".to_string());
    }
    Some(finish(Autopilot::Px4, curve, fit, settings, remarks))
}

/// ArduPilot: `MOT_THST_EXPO` between `MOT_SPIN_MIN` and `MOT_SPIN_MAX`, and the battery voltage
/// compensation range where a voltage dependence was fitted.
fn ardupilot(curve: &ThrustCurve) -> Option<AutopilotSettings> {
    let (spin_min, spin_max) = (round_down(curve.thrust_start(), 2) + 0.0, round_down(curve.span.1, 2));
    let fit = Form { shape: Shape::Quadratic, range: (-1.0, 1.0), span: (spin_min, spin_max) }.fit(&curve.samples)?;
    let mut settings = vec![
        Setting::new("MOT_THST_EXPO", fit.p, 2, "thrust = (1 − a)·x + a·x², x between MOT_SPIN_MIN and MOT_SPIN_MAX"),
        Setting::new("MOT_SPIN_MIN", spin_min, 2, "where the thrust starts (eq. 3 at zero), of the PWM range"),
        Setting::new("MOT_SPIN_MAX", spin_max, 2, "the highest command measured, of the PWM range"),
    ];
    let mut remarks = Vec::new();
    if !(0.25..=0.8).contains(&fit.p) {
        remarks.push(format!("MOT_THST_EXPO {:.2} is outside ArduPilot's documented range 0.25–0.8", fit.p));
    }
    if let Some(v) = curve.voltage {
        settings.push(Setting::new("MOT_BAT_VOLT_MAX", v.volts.1, 2, "the highest voltage measured, V"));
        settings.push(Setting::new("MOT_BAT_VOLT_MIN", v.volts.0, 2, "the lowest voltage measured, V"));
        // ArduPilot scales the thrust by (1 − a)·v + a·v², v = V / MOT_BAT_VOLT_MAX: a local exponent
        // d ln T / d ln V = 1 + a at full voltage.
        remarks.push(format!(
            "ArduPilot's voltage compensation assumes a thrust exponent of 1 + a = {:.2} at full voltage; the stand \
             measured {:.2} ± {:.2}",
            1.0 + fit.p,
            v.exponent,
            v.std_error
        ));
    }
    Some(finish(Autopilot::ArduPilot, curve, fit, settings, remarks))
}

/// Betaflight: `thrust_linear` (percent) over idle to full output.
fn betaflight(curve: &ThrustCurve) -> Option<AutopilotSettings> {
    let idle = curve.thrust_start();
    let fit = Form { shape: Shape::BetaflightInverse, range: (0.0, 1.5), span: (idle, 1.0) }.fit(&curve.samples)?;
    let settings = vec![Setting::new(
        "thrust_linear",
        (100.0 * fit.p).round(),
        0,
        "percent; motor output c = t·(1 + L·(1 − t)²) for demand t, from idle to full",
    )];
    let remarks = vec![format!(
        "fitted from u = {idle:.3} of the command range, where the thrust starts: Betaflight's idle output \
         (dshot_idle_value) at or just above it"
    )];
    Some(finish(Autopilot::Betaflight, curve, fit, settings, remarks))
}

fn finish(
    autopilot: Autopilot,
    curve: &ThrustCurve,
    fit: FormFit,
    settings: Vec<Setting>,
    remarks: Vec<String>,
) -> AutopilotSettings {
    AutopilotSettings { autopilot, fit, agreement: agreement(curve, &fit), settings, remarks }
}

/// Compares the fitted form with the eq. (3) fit at 201 commands over the measured span within the
/// form's own span.
fn agreement(curve: &ThrustCurve, fit: &FormFit) -> Agreement {
    let (a, b) = (curve.span.0.max(fit.form.span.0), curve.span.1.min(fit.form.span.1));
    let band = curve.residual.map(|r| 2.0 * r);
    let mut max_deviation = (0.0, a);
    let mut outside: Option<(f64, f64)> = None;
    for k in 0..=200 {
        let u = a + (b - a) * k as f64 / 200.0;
        let d = (fit.thrust(u) - curve.reference.eval(u)).abs();
        if d > max_deviation.0 {
            max_deviation = (d, u);
        }
        if band.is_some_and(|band| d > band) {
            outside = Some(outside.map_or((u, u), |(lo, _)| (lo, u)));
        }
    }
    Agreement { max_deviation, band, outside }
}

fn round_down(x: f64, decimals: i32) -> f64 {
    let s = 10f64.powi(decimals);
    (x * s + 1e-9).floor() / s
}

/// The settings as text: per autopilot the values, the fitted range, and the agreement.
pub fn report(all: &[AutopilotSettings]) -> String {
    let mut s = String::from("autopilot settings (u: the command normalized over the declared range):\n");
    for a in all {
        let _ = writeln!(
            s,
            "  {} (form fitted for u in [{:.3}, {:.3}], RMS residual {:.4} N):",
            a.autopilot.name(),
            a.fit.form.span.0,
            a.fit.form.span.1,
            a.fit.rms
        );
        for set in &a.settings {
            let _ = writeln!(s, "    {:<17} = {:<9}  {}", set.name, set.value_text(), set.note);
        }
        let _ = writeln!(s, "    {}", agreement_text(&a.agreement, a.fit.t_max));
        for r in &a.remarks {
            let _ = writeln!(s, "    note: {r}");
        }
    }
    s
}

fn agreement_text(a: &Agreement, t_max: f64) -> String {
    let (d, u) = a.max_deviation;
    let pct = 100.0 * d / t_max.abs().max(f64::MIN_POSITIVE);
    match (a.band, a.outside) {
        (Some(band), None) => format!(
            "follows the eq. (3) fit within twice its residual: at most {d:.4} N ({pct:.2} % of full thrust), band {band:.4} N"
        ),
        (Some(band), Some((lo, hi))) => format!(
            "cannot follow the measured curve for u in [{lo:.3}, {hi:.3}]: up to {d:.4} N ({pct:.1} % of full \
             thrust) at u = {u:.3}, beyond twice the eq. (3) residual ({band:.4} N)"
        ),
        (None, _) => {
            format!("differs from the fitted map by at most {d:.4} N ({pct:.1} % of full thrust) at u = {u:.3}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A measured-like curve: f(u) = k2 u² + k1 u + k0 on [u0, 1] with a stated residual.
    fn curve(k: (f64, f64, f64), u0: f64, residual: f64) -> ThrustCurve {
        let reference = Quadratic::new(k.0, k.1, k.2);
        let samples = (0..=40).map(|i| u0 + (1.0 - u0) * i as f64 / 40.0).map(|u| (u, reference.eval(u))).collect();
        ThrustCurve { samples, reference, residual: Some(residual), span: (u0, 1.0), kappa: Some(0.016), voltage: None }
    }

    fn find<'a>(all: &'a [AutopilotSettings], who: Autopilot, name: &str) -> &'a Setting {
        let a = all.iter().find(|a| a.autopilot == who).unwrap();
        a.settings.iter().find(|s| s.name == name).unwrap()
    }

    #[test]
    fn a_curve_in_px4s_own_form_gives_its_factor_and_is_followed() {
        // thrust = 8 ((1 − 0.4) u + 0.4 u²) = 3.2 u² + 4.8 u.
        let all = settings(&curve((3.2, 4.8, 0.0), 0.0, 0.01), None).unwrap();
        let px4 = &all[0];
        assert!((px4.fit.p - 0.4).abs() < 1e-6 && (px4.fit.t_max - 8.0).abs() < 1e-6, "{:?}", px4.fit);
        assert!(px4.agreement.outside.is_none(), "{:?}", px4.agreement);
        assert_eq!(find(&all, Autopilot::Px4, "CA_ROTORn_KM").value, 0.016);
        assert!(report(&all).contains("THR_MDL_FAC       = 0.400"));
    }

    #[test]
    fn an_idle_thrust_px4_cannot_express_is_located() {
        // 1 N at u = 0: PX4's form has no thrust at zero output.
        let all = settings(&curve((3.2, 4.8, 1.0), 0.0, 0.01), None).unwrap();
        let (lo, _) = all[0].agreement.outside.expect("PX4 cannot follow an idle thrust");
        assert!(lo < 0.05, "{:?}", all[0].agreement);
        assert!(report(&all).contains("cannot follow the measured curve for u in [0.000"));
    }

    #[test]
    fn ardupilot_spin_range_starts_where_the_thrust_starts() {
        // f(u) = 5 u² + 3 u − 0.5 is zero at u = 0.1359; measured from u = 0.2 on, 0.46 N there.
        let all = settings(&curve((5.0, 3.0, -0.5), 0.2, 0.02), None).unwrap();
        assert_eq!(find(&all, Autopilot::ArduPilot, "MOT_SPIN_MIN").value, 0.13);
        // Measured from below that root: the lowest command measured bounds it.
        let all = settings(&curve((5.0, 3.0, -0.5), 0.1, 0.02), None).unwrap();
        assert_eq!(find(&all, Autopilot::ArduPilot, "MOT_SPIN_MIN").value, 0.1);
        assert_eq!(find(&all, Autopilot::ArduPilot, "MOT_SPIN_MAX").value, 1.0);
        let expo = find(&all, Autopilot::ArduPilot, "MOT_THST_EXPO").value;
        assert!((0.0..=1.0).contains(&expo), "{expo}");
    }

    #[test]
    fn per_rotor_km_takes_px4s_sign() {
        let rotors = [Spin::CounterClockwise, Spin::CounterClockwise, Spin::Clockwise, Spin::Clockwise]
            .map(|spin| RotorSetup { spin, fitness: 1.0 });
        let mut weak = rotors;
        weak[1].fitness = 0.8;
        let all = settings(&curve((3.2, 4.8, 0.0), 0.0, 0.01), Some(&weak)).unwrap();
        assert_eq!(find(&all, Autopilot::Px4, "CA_ROTOR0_KM").value, 0.016);
        assert_eq!(find(&all, Autopilot::Px4, "CA_ROTOR3_KM").value, -0.016);
        assert!((find(&all, Autopilot::Px4, "CA_ROTOR2_CT").value - 8.0).abs() < 1e-6);
        assert!((find(&all, Autopilot::Px4, "CA_ROTOR1_CT").value - 6.4).abs() < 1e-6);
    }

    #[test]
    fn betaflight_value_is_a_percent_in_range() {
        let all = settings(&curve((6.0, 2.0, 0.0), 0.05, 0.02), None).unwrap();
        let tl = find(&all, Autopilot::Betaflight, "thrust_linear").value;
        assert!((0.0..=150.0).contains(&tl) && tl.fract() == 0.0, "{tl}");
        assert!(tl > 10.0, "a convex curve needs linearization: {tl}");
    }
}
