//! Inputs of the N-rotor allocation benchmarks (`benches/multirotor.rs`, `examples/icount.rs`):
//! the reference rotor on a quad X (N = 4), hexa X (6), octo X (8) and a 12-rotor X frame (rotors
//! at 15° − k 30°, signs alternating), healthy or with rotor 1 failed, and two tables of desired
//! wrenches per N, fixed by [`super::SEED`]:
//! * **unsat**: hover thrust ±10 %, roll and pitch torque within ±0.02 N m and yaw torque within
//!   ±0.002 N m per four rotors (every entry within the healthy frame's limits);
//! * **sat**: 1.15 × hover thrust, roll and pitch within ±0.3 N m and yaw within ±0.06 N m per four
//!   rotors (all but a few entries saturate the healthy frame; the benchmark prints how many).

use super::{Rng, TABLE};
use nalgebra::Vector3;
use rotormix::airframe::Wrench;
use rotormix::multirotor::{Multirotor, Preset, MAX_ROTORS};
use rotormix::reference::paper_rotor_model;
use rotormix::Real;

/// The rotor counts benchmarked.
pub const ROTOR_COUNTS: [usize; 4] = [4, 6, 8, 12];

/// Arm length, m.
const ARM: f64 = 0.17;

/// The frame of `n` rotors (4, 6, 8 or 12), with rotor 1 failed if `failed`.
pub fn frame<T: Real>(n: usize, failed: bool) -> Multirotor<T> {
    let model = paper_rotor_model().expect("reference rotor");
    let mut f = match n {
        4 => Multirotor::preset(Preset::QuadX, T::lit(ARM), model),
        6 => Multirotor::preset(Preset::HexaX, T::lit(ARM), model),
        8 => Multirotor::preset(Preset::OctoX, T::lit(ARM), model),
        _ => {
            let mut p = [[T::zero(); 2]; MAX_ROTORS];
            let mut s = [T::zero(); MAX_ROTORS];
            for (i, (p, s)) in p.iter_mut().zip(s.iter_mut()).enumerate() {
                let (sin, cos) = <f64 as nalgebra::ComplexField>::sin_cos((15.0 - 30.0 * i as f64).to_radians());
                *p = [T::lit(ARM * cos), T::lit(ARM * sin)];
                *s = T::lit(if i % 2 == 0 { 1.0 } else { -1.0 });
            }
            Multirotor::new(&p, &s, model)
        }
    }
    .expect("benchmark frame");
    if failed {
        f.set_failed(0, true).expect("rotor 1");
    }
    f
}

/// The table of desired wrenches for `n` rotors (see the module documentation).
pub fn demands<T: Real>(n: usize, saturating: bool) -> [Wrench<T>; TABLE] {
    let mut rng = Rng::new(super::SEED ^ (n as u64) ^ ((saturating as u64) << 8));
    let scale = n as f64 / 4.0;
    let hover = 0.503 * rotormix::GRAVITY * scale;
    let (thrust, roll_pitch, yaw) = if saturating { (1.15 * hover, 0.3, 0.06) } else { (hover, 0.02, 0.002) };
    core::array::from_fn(|_| {
        let mut u = || 2.0 * rng.uniform() - 1.0;
        let f = if saturating { thrust } else { thrust * (1.0 + 0.1 * u()) };
        let torque = Vector3::new(u() * roll_pitch * scale, u() * roll_pitch * scale, u() * yaw * scale);
        Wrench::new(torque.map(T::lit), T::lit(f))
    })
}
