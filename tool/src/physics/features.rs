//! Physics outside the catalogue: the residual channels and the feature vocabulary of discovered
//! terms (`../shared/spec/formats.md` sections 3 and 5).
//!
//! A discovered term adds `coefficient × feature` to one residual channel: to the specific force
//! (`acc_*`, m/s², body) or to the angular acceleration (`dw_*`, rad/s², body). The simulator flies
//! it as the body force m·coefficient·feature or the body torque J·(coefficient·feature)
//! ([`super::effects::Effect::Discovered`]); the diagnosis fits it where a channel stays structured
//! after the catalogue's findings (`diagnose::discover`). Both evaluate the features here, on the
//! same state, so a fitted term means the same thing to both.
//!
//! Frames and units: body x forward, y left, z up; world z up; SI units.

use nalgebra::Vector3;
use std::fmt;

/// The six residual channels of the spec.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Channel {
    /// Specific-force residual along body x, m/s².
    AccX,
    /// Specific-force residual along body y, m/s².
    AccY,
    /// Specific-force residual along body z, m/s².
    AccZ,
    /// Angular-acceleration residual about body x, rad/s².
    DwX,
    /// Angular-acceleration residual about body y, rad/s².
    DwY,
    /// Angular-acceleration residual about body z, rad/s².
    DwZ,
}

impl Channel {
    /// All channels in spec order.
    pub const ALL: [Channel; 6] =
        [Channel::AccX, Channel::AccY, Channel::AccZ, Channel::DwX, Channel::DwY, Channel::DwZ];

    /// The spec name (`acc_x`, …, `dw_z`).
    pub fn name(self) -> &'static str {
        ["acc_x", "acc_y", "acc_z", "dw_x", "dw_y", "dw_z"][self as usize]
    }

    /// The channel of a spec name.
    pub fn from_name(name: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.name() == name)
    }

    /// The channel's unit.
    pub fn unit(self) -> &'static str {
        if self.is_acc() {
            "m/s²"
        } else {
            "rad/s²"
        }
    }

    /// `true` for the specific-force channels `acc_*`.
    pub fn is_acc(self) -> bool {
        (self as usize) < 3
    }

    /// The body axis (0 = x, 1 = y, 2 = z).
    pub fn axis(self) -> usize {
        self as usize % 3
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One feature of the vocabulary (spec section 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Feature {
    /// A constant, 1.
    One,
    /// Body-frame velocity x, m/s.
    VX,
    /// Body-frame velocity y, m/s.
    VY,
    /// Body-frame velocity z, m/s.
    VZ,
    /// |v| v_x, m²/s².
    SpeedVX,
    /// |v| v_y, m²/s².
    SpeedVY,
    /// |v| v_z, m²/s².
    SpeedVZ,
    /// Body rate x, rad/s.
    WX,
    /// Body rate y, rad/s.
    WY,
    /// Body rate z, rad/s.
    WZ,
    /// ω_x ω_y, rad²/s².
    WXY,
    /// ω_y ω_z, rad²/s².
    WYZ,
    /// ω_z ω_x, rad²/s².
    WZX,
    /// Collective specific thrust c = Σ f_i / m, m/s².
    C,
    /// c v_x, m²/s³.
    CVX,
    /// c v_y, m²/s³.
    CVY,
    /// c v_z, m²/s³.
    CVZ,
    /// dc/dt, m/s³.
    CDot,
    /// 1 / height², 1/m².
    InvH2,
    /// vbat − v_ref, V.
    Dvbat,
}

/// What the features are evaluated on: the true state (velocities relative to the air).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureInputs {
    /// Body-frame velocity, m/s.
    pub v_body: Vector3<f64>,
    /// Body rates, rad/s.
    pub rate: Vector3<f64>,
    /// Collective specific thrust Σ f_i / m, m/s².
    pub c: f64,
    /// Its rate of change, m/s³ (0 where the caller has no rotor-thrust rates).
    pub c_dot: f64,
    /// Height above the ground plane, m (∞ when unknown).
    pub height: f64,
    /// vbat − v_ref, V (0 without a voltage).
    pub dvbat: f64,
}

/// Heights below this are evaluated at this height by `inv_h2` (the feature diverges at 0), m.
pub const INV_H2_MIN_HEIGHT: f64 = 0.02;

impl Feature {
    /// The whole vocabulary, in the spec's order.
    pub const ALL: [Feature; 20] = [
        Feature::One,
        Feature::VX,
        Feature::VY,
        Feature::VZ,
        Feature::SpeedVX,
        Feature::SpeedVY,
        Feature::SpeedVZ,
        Feature::WX,
        Feature::WY,
        Feature::WZ,
        Feature::WXY,
        Feature::WYZ,
        Feature::WZX,
        Feature::C,
        Feature::CVX,
        Feature::CVY,
        Feature::CVZ,
        Feature::CDot,
        Feature::InvH2,
        Feature::Dvbat,
    ];

    /// The spec name (`one`, `v_x`, …, `dvbat`).
    pub fn name(self) -> &'static str {
        [
            "one",
            "v_x",
            "v_y",
            "v_z",
            "speed_v_x",
            "speed_v_y",
            "speed_v_z",
            "w_x",
            "w_y",
            "w_z",
            "w_xy",
            "w_yz",
            "w_zx",
            "c",
            "c_v_x",
            "c_v_y",
            "c_v_z",
            "c_dot",
            "inv_h2",
            "dvbat",
        ][self as usize]
    }

    /// The feature of a spec name.
    pub fn from_name(name: &str) -> Option<Feature> {
        Feature::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The list of names, for error messages.
    pub fn name_list() -> String {
        Feature::ALL.map(Feature::name).join(", ")
    }

    /// The feature's unit.
    pub fn unit(self) -> &'static str {
        use Feature::*;
        match self {
            One => "",
            VX | VY | VZ => "m/s",
            SpeedVX | SpeedVY | SpeedVZ => "m²/s²",
            WX | WY | WZ => "rad/s",
            WXY | WYZ | WZX => "rad²/s²",
            C => "m/s²",
            CVX | CVY | CVZ => "m²/s³",
            CDot => "m/s³",
            InvH2 => "1/m²",
            Dvbat => "V",
        }
    }

    /// The feature's value.
    pub fn value(self, x: &FeatureInputs) -> f64 {
        use Feature::*;
        let (v, w) = (x.v_body, x.rate);
        match self {
            One => 1.0,
            VX => v.x,
            VY => v.y,
            VZ => v.z,
            SpeedVX => v.norm() * v.x,
            SpeedVY => v.norm() * v.y,
            SpeedVZ => v.norm() * v.z,
            WX => w.x,
            WY => w.y,
            WZ => w.z,
            WXY => w.x * w.y,
            WYZ => w.y * w.z,
            WZX => w.z * w.x,
            C => x.c,
            CVX => x.c * v.x,
            CVY => x.c * v.y,
            CVZ => x.c * v.z,
            CDot => x.c_dot,
            InvH2 if x.height.is_finite() => 1.0 / x.height.max(INV_H2_MIN_HEIGHT).powi(2),
            InvH2 => 0.0,
            Dvbat => x.dvbat,
        }
    }

    /// The catalogue effect whose signature in `channel` this feature resembles most (physics that
    /// produce `coefficient × feature` there), or `None`.
    pub fn resembles(self, channel: Channel) -> Option<&'static str> {
        use Channel::*;
        use Feature::*;
        Some(match (channel, self) {
            (DwX, VY) | (DwY, VX) => "a roll/pitch moment proportional to speed: rotor drag acting above the centre of mass or blade flapping (rotor_moment)",
            (AccX, VX) | (AccY, VY) => "a drag force proportional to speed (rotor_drag)",
            (AccX, SpeedVX) | (AccY, SpeedVY) | (AccZ, SpeedVZ) => "a drag force quadratic in speed (body_drag)",
            (AccZ, C) => "a thrust scale error (thrust_curve, mass)",
            (AccZ, InvH2) => "extra thrust near the ground (ground_effect)",
            (AccZ, Dvbat) => "thrust following the battery voltage (battery_sag)",
            (_, One) => "a constant offset (acc_bias, external_force, com_offset)",
            (DwX, C) | (DwY, C) => "a roll/pitch torque growing with thrust (com_offset, rotor_fitness)",
            (DwZ, CDot) => "a yaw torque following thrust changes (rotor_inertia)",
            (AccZ, CDot) => {
                "thrust leading or lagging the model's: a timing error (motor_delay, motor_asymmetry, or commands held between recorded samples)"
            }
            (DwX, WY) | (DwY, WX) | (DwX, WZ) | (DwY, WZ) => "a torque following body rates (rotor_inertia gyroscopic torque, inertia)",
            (DwX, WYZ) | (DwY, WZX) | (DwZ, WXY) => "a gyroscopic coupling of body rates (inertia)",
            (AccX, WXY) | (AccY, WXY) | (AccX, WZX) | (AccZ, WZX) | (AccY, WYZ) | (AccZ, WYZ) => {
                "a centripetal acceleration: the accelerometer away from the centre of mass"
            }
            (AccX | AccY, WX | WY | WZ) => "a force following body rates: the accelerometer away from the centre of mass",
            (AccZ, CVZ) => "thrust changing with climb rate (axial inflow through the rotors)",
            (AccZ, VZ) => "thrust changing with climb rate (axial inflow through the rotors) or a vertical drag (rotor_drag dz)",
            (AccZ, CVX | CVY) => "thrust changing with forward speed (translational lift)",
            _ => return None,
        })
    }
}

impl fmt::Display for Feature {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One discovered term: `coefficient × feature` added to `channel` (channel unit per feature unit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Term {
    /// The residual channel it adds to.
    pub channel: Channel,
    /// The feature.
    pub feature: Feature,
    /// Channel unit per feature unit.
    pub coefficient: f64,
}

impl Term {
    /// Its contribution to the specific force (m/s², body) and to the angular acceleration
    /// (rad/s², body).
    pub fn contribution(&self, x: &FeatureInputs) -> (Vector3<f64>, Vector3<f64>) {
        let mut out = (Vector3::zeros(), Vector3::zeros());
        let value = self.coefficient * self.feature.value(x);
        if self.channel.is_acc() {
            out.0[self.channel.axis()] = value;
        } else {
            out.1[self.channel.axis()] = value;
        }
        out
    }
}

impl fmt::Display for Term {
    /// `dw_y += -12.3 × v_x` (coefficient in channel unit per feature unit).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.feature {
            Feature::One => write!(f, "{} += {:.4}", self.channel, self.coefficient),
            feature => write!(f, "{} += {:.4} × {feature}", self.channel, self.coefficient),
        }
    }
}

/// The terms of `terms` merged with `more`: a term on the same channel and feature adds its
/// coefficient to the existing one (what a model that already carries discovered terms gets
/// from a new discovery on its residual).
pub fn merge_terms(terms: &[Term], more: &[Term]) -> Vec<Term> {
    let mut out = terms.to_vec();
    for t in more {
        match out.iter_mut().find(|o| o.channel == t.channel && o.feature == t.feature) {
            Some(o) => o.coefficient += t.coefficient,
            None => out.push(*t),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs() -> FeatureInputs {
        FeatureInputs {
            v_body: Vector3::new(3.0, -4.0, 0.0),
            rate: Vector3::new(1.0, 2.0, -3.0),
            c: 9.81,
            c_dot: 2.0,
            height: 0.5,
            dvbat: -0.3,
        }
    }

    #[test]
    fn names_round_trip_and_features_are_hand_checkable() {
        for f in Feature::ALL {
            assert_eq!(Feature::from_name(f.name()), Some(f));
        }
        for c in Channel::ALL {
            assert_eq!(Channel::from_name(c.name()), Some(c));
        }
        let x = inputs();
        assert_eq!(Feature::SpeedVY.value(&x), -20.0);
        assert_eq!(Feature::WZX.value(&x), -3.0);
        assert_eq!(Feature::CVX.value(&x), 3.0 * 9.81);
        assert_eq!(Feature::InvH2.value(&x), 4.0);
        assert_eq!(Feature::InvH2.value(&FeatureInputs { height: f64::INFINITY, ..x }), 0.0);
        assert_eq!(Feature::InvH2.value(&FeatureInputs { height: 0.0, ..x }), 2500.0);
    }

    #[test]
    fn a_term_adds_to_its_own_channel_only() {
        let t = Term { channel: Channel::DwY, feature: Feature::VX, coefficient: -2.0 };
        let (acc, dw) = t.contribution(&inputs());
        assert_eq!(acc, Vector3::zeros());
        assert_eq!(dw, Vector3::new(0.0, -6.0, 0.0));
    }
}
