//! A walk through thrust mixing and Algorithm 1 on the paper's Fig. 9 case: the 503 g vehicle with
//! its rotor thrusts artificially limited to [0.8 N, 1.6 N] (hover 1.23 N per rotor), asked for a
//! climb and a fast yaw at once, with the assured yaw torque η_z,assured = 0.01 N m.
//!
//! Run: `cargo run --release --example fig9_walkthrough`

use nalgebra::Vector3;
use rotormix::airframe::Wrench;
use rotormix::mixer::{IterativeMixer, OneShotMixer};
use rotormix::reference::paper_quadrotor;
use rotormix::rotor::RotorSet;
use rotormix::saturation::{collective_thrust_saturation, thrust_clipping, yaw_torque_saturation, Saturation, Stages};

fn row(label: &str, f: &[f64; 4]) {
    println!("  {label:<34} {:>7.4} {:>7.4} {:>7.4} {:>7.4}", f[0], f[1], f[2], f[3]);
}

fn wrench(label: &str, w: &Wrench<f64>) {
    println!(
        "  {label:<34} eta = ({:+.4}, {:+.4}, {:+.4}) N m, F = {:.4} N",
        w.torque.x, w.torque.y, w.torque.z, w.collective_thrust
    );
}

fn main() -> Result<(), rotormix::Error> {
    let v = paper_quadrotor::<f64>()?;
    let model = v.rotors.model().with_thrust_limits(0.8, 1.6)?;
    let rotors = RotorSet::new(model, [1.0, 0.97, 1.0, 1.0])?;
    println!("Vehicle: 503 g quad X, arm 0.17 m; rotor 2 has fitness 0.97; thrust limits 0.8-1.6 N (x gamma_i).");
    println!("kappa(f) (eq. 5) from 0.8 N to 1.6 N: {:.5} .. {:.5} m", model.kappa(0.8), model.kappa(1.6));

    // Climb at 2 m/s² above hover while the yaw controller asks for a fast turn and the attitude
    // controller for a small roll correction.
    let desired = Wrench::new(Vector3::new(0.02, 0.0, 0.06), v.mass * (rotormix::GRAVITY + 2.0));
    println!("\nMixer inputs (eqs. 1-2):");
    wrench("desired", &desired);

    let hover_kappa = model.kappa(v.hover_thrust_per_rotor());
    let one_shot = OneShotMixer::new(&v.airframe, hover_kappa)?.mix(&v.airframe, &rotors, &desired);
    let iterative = IterativeMixer::default().always_iterate().mix(&v.airframe, &rotors, &desired);
    println!("\nThrust mixing, rotor thrusts f_1..f_4 [N]:");
    row("one-shot (kappa at hover)", &one_shot.mix.thrusts);
    row("iterative, 3 iterations (eq. 13)", &iterative.mix.thrusts);
    row("upper limits gamma_i f_max", rotors.upper());
    row("lower limits gamma_i f_min", rotors.lower());
    wrench("one-shot achieves", &one_shot.achieved);
    wrench("iterative achieves", &iterative.achieved);

    // Algorithm 1 as the pipeline runs it: the mixer stops iterating once a rotor saturates.
    let mix = IterativeMixer::default().solve(&v.airframe, &rotors, &desired);
    println!("\nAlgorithm 1 (the mixer stopped after {} iteration(s): a rotor saturated):", mix.iterations);
    let assured = 0.01;
    let after_yaw = match yaw_torque_saturation(&v.airframe, &rotors, desired.torque.z, assured, &mix) {
        Some((f, imposed)) => {
            row(if imposed { "1. yaw saturation (assured imposed)" } else { "1. yaw saturation" }, &f);
            f
        }
        None => mix.thrusts,
    };
    let after_thrust = match collective_thrust_saturation(&v.airframe, &rotors, &after_yaw) {
        Some(f) => {
            row("2. collective-thrust saturation", &f);
            f
        }
        None => {
            println!("  2. collective-thrust saturation: not needed");
            after_yaw
        }
    };
    let (clipped, acted) = thrust_clipping(&rotors, &after_thrust);
    if acted {
        row("3. clipping", &clipped);
    } else {
        println!("  3. clipping: not needed");
    }

    let prioritized = Saturation::prioritizing(assured)?.apply(&v.airframe, &rotors, &desired, &mix);
    let clipping = Saturation::Clipping.apply(&v.airframe, &rotors, &desired, &mix);
    println!("\nResult:");
    wrench("prioritizing saturation achieves", &prioritized.achieved);
    wrench("plain clipping achieves", &clipping.achieved);
    let names = [
        (Stages::YAW, "yaw"),
        (Stages::ASSURED_YAW, "assured yaw"),
        (Stages::COLLECTIVE_THRUST, "collective thrust"),
        (Stages::CLIPPING, "clipping"),
    ];
    let acted: Vec<&str> = names.iter().filter(|(f, _)| prioritized.stages.has(*f)).map(|(_, n)| *n).collect();
    println!("  stages that acted: {}", acted.join(", "));
    println!("  motor commands u_i: {:?}", rotors.commands(&prioritized.thrusts).map(|u| (u * 1e4).round() / 1e4));
    let s = prioritized.stages;
    let verdict = if s.has(Stages::CLIPPING) {
        "thrusts were clipped: no mixer input is met exactly"
    } else if s.has(Stages::COLLECTIVE_THRUST) {
        "roll and pitch are met exactly; collective thrust and yaw gave way"
    } else if s.has(Stages::YAW) {
        "roll, pitch and collective thrust are met exactly; only yaw gave way"
    } else {
        "no saturation: every mixer input is met"
    };
    println!("\nWith prioritizing saturation {verdict}.");
    Ok(())
}
