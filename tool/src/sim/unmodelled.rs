//! Physics the catalogue does not name, which the simulator can fly on top of the one plant: what
//! the blind suite conceals to check that the diagnosis reports structure it has no effect for as
//! `discovered` or `unexplained`, never as a wrong catalogue finding. The diagnosis does not use
//! this module (its plant is [`crate::physics::plant`]); only the simulator and the scorer do.
//!
//! | id | parameter | model |
//! |---|---|---|
//! | `axial_inflow` | `k` (s/m) | climbing along its thrust axis a rotor meets faster inflow, its blades a smaller angle of attack: at a fixed command the collective thrust is × (1 − k v_z) (v_z the body-frame velocity along body z; blade-element momentum theory at fixed rotor speed, away from the vortex-ring state) |
//! | `rate_damping` | `d` [dx, dy, dz] (1/s) | aerodynamic damping of the body rates: rotor flapping and the airframe's rotational drag give the angular acceleration −diag(d) ω |
//!
//! Frames and units: body x forward, y left, z up; SI.

use crate::physics::features::{Channel, Feature};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The un-catalogued physics the simulator flies (zero: none).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Unmodelled {
    /// `axial_inflow` k, s/m.
    pub axial_inflow: f64,
    /// `rate_damping` d, 1/s per body axis.
    pub rate_damping: [f64; 3],
}

/// One kind of un-catalogued physics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum UnmodelledKind {
    /// `axial_inflow`.
    AxialInflow,
    /// `rate_damping`.
    RateDamping,
}

impl UnmodelledKind {
    /// Every kind.
    pub const ALL: [UnmodelledKind; 2] = [UnmodelledKind::AxialInflow, UnmodelledKind::RateDamping];

    /// The id (`axial_inflow`, `rate_damping`).
    pub fn id(self) -> &'static str {
        match self {
            UnmodelledKind::AxialInflow => "axial_inflow",
            UnmodelledKind::RateDamping => "rate_damping",
        }
    }

    /// The kind of an id.
    pub fn from_id(id: &str) -> Option<UnmodelledKind> {
        UnmodelledKind::ALL.into_iter().find(|k| k.id() == id)
    }

    /// Where it shows and which features of the vocabulary express it there: what a discovery of
    /// it must name (for the scorer).
    pub fn signature(self) -> &'static [(Channel, Feature)] {
        match self {
            UnmodelledKind::AxialInflow => &[(Channel::AccZ, Feature::CVZ), (Channel::AccZ, Feature::VZ)],
            UnmodelledKind::RateDamping => {
                &[(Channel::DwX, Feature::WX), (Channel::DwY, Feature::WY), (Channel::DwZ, Feature::WZ)]
            }
        }
    }
}

impl std::fmt::Display for UnmodelledKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.id())
    }
}

impl Unmodelled {
    /// The specific force (m/s², body) and angular acceleration (rad/s², body) it adds at body
    /// velocity `v_body` (m/s), body rates `rate` (rad/s) and collective specific thrust `c`
    /// (m/s²).
    pub fn accelerations(&self, v_body: &Vector3<f64>, rate: &Vector3<f64>, c: f64) -> (Vector3<f64>, Vector3<f64>) {
        let force = Vector3::new(0.0, 0.0, -self.axial_inflow * v_body.z * c);
        let d = Vector3::from(self.rate_damping);
        (force, -d.component_mul(rate))
    }

    /// `true` when it adds nothing.
    pub fn is_none(&self) -> bool {
        *self == Unmodelled::default()
    }

    /// The kinds present.
    pub fn kinds(&self) -> Vec<UnmodelledKind> {
        let mut out = Vec::new();
        if self.axial_inflow != 0.0 {
            out.push(UnmodelledKind::AxialInflow);
        }
        if self.rate_damping.iter().any(|&d| d != 0.0) {
            out.push(UnmodelledKind::RateDamping);
        }
        out
    }

    /// The parameters of `kind` by name (for the answer of a blind case).
    pub fn parameters(&self, kind: UnmodelledKind) -> BTreeMap<String, Vec<f64>> {
        match kind {
            UnmodelledKind::AxialInflow => BTreeMap::from([("k".to_string(), vec![self.axial_inflow])]),
            UnmodelledKind::RateDamping => BTreeMap::from([("d".to_string(), self.rate_damping.to_vec())]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_checkable_accelerations() {
        let u = Unmodelled { axial_inflow: 0.05, rate_damping: [1.0, 2.0, 0.5] };
        let (f, dw) = u.accelerations(&Vector3::new(3.0, 0.0, 2.0), &Vector3::new(1.0, -1.0, 4.0), 10.0);
        // Climbing 2 m/s along body z at c = 10 m/s²: 10 % less thrust, −1 m/s².
        assert!((f - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        assert!((dw - Vector3::new(-1.0, 2.0, -2.0)).norm() < 1e-12);
        assert_eq!(u.kinds(), UnmodelledKind::ALL.to_vec());
        assert!(Unmodelled::default().is_none() && Unmodelled::default().kinds().is_empty());
        for k in UnmodelledKind::ALL {
            assert_eq!(UnmodelledKind::from_id(k.id()), Some(k));
        }
    }
}
