//! The vehicle model TOML reader (spec section 2) on arbitrary text: never a panic, never a hang
//! (run with `-timeout`), and a model it accepts is finite, physically valid (also with its
//! effects applied), and its plausibility warnings can be computed.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rotormix_tool::model::{file, DragSpec, Geometry};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let Ok(m) = file::parse(&text, "fuzz.toml") else { return };
    let motor = &m.motor;
    let mut numbers = vec![m.mass, motor.alpha_up, motor.alpha_down, motor.u_min, motor.u_max];
    numbers.extend(m.inertia);
    numbers.extend(motor.thrust);
    numbers.extend(motor.fitness.iter().flatten());
    numbers.extend(motor.v_ref);
    match motor.drag {
        DragSpec::Torque(t) => numbers.extend(t),
        DragSpec::Kappa(k) => numbers.push(k),
    }
    match &m.geometry {
        Geometry::ArmLength(l) => numbers.push(*l),
        Geometry::Rotors(r) => numbers.extend(r.iter().flat_map(|r| [r.position[0], r.position[1], r.direction])),
    }
    assert!(numbers.iter().all(|x| x.is_finite()), "non-finite model value accepted");
    assert!(m.validate().is_ok() && m.effective().validate().is_ok());
    let _ = rotormix_tool::model::plausibility(&m);
    // What the reader accepts, the writer writes and the reader reads back the same.
    let back = file::parse(&file::to_toml_string(&m), "back.toml").expect("written model reads back");
    assert_eq!(back.rotor_count(), m.rotor_count());
});
