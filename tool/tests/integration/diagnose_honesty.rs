//! Honesty: confounded hypotheses are reported as such, a mismatch outside the catalogue is
//! reported as unexplained, and combinations of effects are separated.
use super::flight_support;
use flight_support::*;
use rotormix_tool::diagnose::Verdict;
use rotormix_tool::physics::effects::{Effect, EffectKind};

fn confounded(d: &rotormix_tool::diagnose::Diagnosis, a: EffectKind, b: EffectKind) -> bool {
    d.confounded.iter().any(|c| c.effects.contains(&a) && c.effects.contains(&b))
}

#[test]
fn mass_and_thrust_scale_are_confounded_in_a_still_hover() {
    let mut f = Flight::new(CLEAN, 31);
    f.plan = Plan::Hover;
    let d = run_flight(&[Effect::Mass { mass: 0.55 }], &f);
    assert_eq!(d.verdict, Verdict::Mismatch);
    assert!(
        confounded(&d, EffectKind::Mass, EffectKind::ThrustCurve)
            || confounded(&d, EffectKind::Mass, EffectKind::RotorFitness),
        "{:?}",
        d.confounded
    );
    assert!(d.confounded.iter().all(|c| !c.summary.is_empty()));
}

#[test]
fn rotor_drag_and_wind_are_confounded_on_one_straight_leg() {
    let mut f = Flight::new(CLEAN, 32);
    f.plan = Plan::StraightLeg;
    let d = run_flight(&[Effect::RotorDrag { dx: 0.4, dy: 0.4, dz: 0.0 }], &f);
    assert_eq!(d.verdict, Verdict::Mismatch);
    assert!(confounded(&d, EffectKind::RotorDrag, EffectKind::ExternalForce), "{:?}", d.confounded);
}

fn with_torque_disturbance(noise: Noise, seed: u64) -> rotormix_tool::diagnose::Diagnosis {
    let f = Flight::new(noise, seed);
    let mut rec = fly(&[], &f);
    // A 3 Hz roll oscillation between 30 and 33 s that no catalogue effect produces.
    for k in 0..rec.len() {
        let t = rec.t[k];
        if (30.0..33.0).contains(&t) {
            let env = (std::f64::consts::PI * (t - 30.0) / 3.0).sin().powi(2);
            rec.gyro[0][k] += 0.08 * env * (2.0 * std::f64::consts::PI * 3.0 * t).sin();
        }
    }
    run_recording(&rec, &f)
}

#[test]
fn an_uncatalogued_disturbance_is_unexplained_not_forced_onto_an_effect() {
    for (noise, seed) in [(CLEAN, 41), (VIBRATING, 42)] {
        let d = with_torque_disturbance(noise, seed);
        assert_eq!(d.verdict, Verdict::Mismatch);
        assert!(d.findings.is_empty(), "{:?}", d.findings);
        let u = d
            .unexplained
            .iter()
            .find(|u| u.channels.contains(&rotormix_tool::diagnose::Channel::DwX))
            .expect("dw_x unexplained");
        assert!(u.windows.iter().any(|w| w[0] < 33.0 && w[1] > 30.0), "{:?}", u.windows);
    }
}

#[test]
fn two_effects_at_once_are_both_recovered() {
    for (noise, seed) in [(CLEAN, 51), (VIBRATING, 52)] {
        let d =
            run(&[Effect::RotorDrag { dx: 0.4, dy: 0.35, dz: 0.0 }, Effect::MotorDelay { delay: 0.012 }], noise, seed);
        let drag = finding(&d, "rotor_drag").expect("rotor_drag");
        let delay = finding(&d, "motor_delay").expect("motor_delay");
        assert!((number(drag, "dx") - 0.4).abs() < 0.08 && (number(drag, "dy") - 0.35).abs() < 0.07);
        assert!((number(delay, "delay") - 0.012).abs() < 0.003);
        assert_eq!(d.findings.len(), 2, "{:?}", d.findings);
    }
}

#[test]
fn three_effects_at_once_are_all_recovered() {
    let truth = [
        Effect::Mass { mass: 0.55 },
        Effect::ComOffset { x: 0.01, y: -0.006 },
        Effect::AccBias { bias: [0.15, -0.1, 0.0] },
    ];
    let d = run(&truth, CLEAN, 61);
    assert!((number(finding(&d, "mass").expect("mass"), "mass") - 0.55).abs() < 0.55 * 0.03);
    let com = finding(&d, "com_offset").expect("com_offset");
    assert!((number(com, "x") - 0.01).abs() < 0.002 && (number(com, "y") + 0.006).abs() < 0.002);
    let b = array(finding(&d, "acc_bias").expect("acc_bias"), "bias");
    assert!((b[0] - 0.15).abs() < 0.03 && (b[1] + 0.1).abs() < 0.03);
    assert_eq!(d.findings.len(), 3, "{:?}", d.findings);
}

/// A change shared by all rotors: every finding is a thrust-scale or mass finding, none a rotor.
fn scale_not_rotor(d: &rotormix_tool::diagnose::Diagnosis) {
    use EffectKind::*;
    assert_eq!(d.verdict, Verdict::Mismatch);
    let kinds: Vec<EffectKind> = d.findings.iter().map(|f| f.effect.kind()).collect();
    assert!(kinds.iter().any(|k| [Mass, ThrustCurve, BatterySag].contains(k)), "{kinds:?}");
    assert!(!kinds.contains(&RotorFitness) && !kinds.contains(&RotorFault), "{kinds:?}");
}

#[test]
fn a_payload_is_mass_or_thrust_scale_never_a_weak_rotor() {
    let d = run(&[Effect::Mass { mass: 1.2 * 0.503 }], CLEAN, 33);
    scale_not_rotor(&d);
}

#[test]
fn a_uniform_thrust_loss_is_a_scale_finding_not_rotor_fitness() {
    let d = run(&[Effect::RotorFitness { fitness: vec![0.85; 4] }], CLEAN, 34);
    scale_not_rotor(&d);
}

#[test]
fn a_constant_imbalance_is_a_fitness_not_a_fault() {
    for (noise, seed) in [(CLEAN, 35), (VIBRATING, 36)] {
        let d = run(&[Effect::RotorFitness { fitness: vec![1.0, 1.0, 1.0, 0.88] }], noise, seed);
        let kinds: Vec<EffectKind> = d.findings.iter().map(|f| f.effect.kind()).collect();
        assert_eq!(kinds, [EffectKind::RotorFitness], "{:?}", d.findings);
    }
}

#[test]
fn a_term_outside_the_catalogue_is_discovered_refitted_and_flown() {
    use rotormix_tool::diagnose::Channel;
    use rotormix_tool::physics::features::{Feature, Term};
    // Rate damping about x the catalogue has no effect for: dw_x += −2 ω_x (1/s).
    let truth = Term { channel: Channel::DwX, feature: Feature::WX, coefficient: -2.0 };
    let d = run(&[Effect::Discovered { terms: vec![truth] }], CLEAN, 43);
    assert!(d.findings.is_empty(), "no catalogue effect must take it: {:?}", d.findings);
    let x = d.discovered.iter().find(|x| x.channel == Channel::DwX).expect("dw_x discovered");
    let t = x.terms.iter().find(|t| t.feature == Feature::WX).expect("w_x among the terms");
    assert!((t.coefficient + 2.0).abs() < 0.3, "coefficient {} (truth -2)", t.coefficient);
    assert!(x.explains > 0.5 && x.rms_after < 0.7 * x.rms_before, "{x:?}");
    assert!(x.uncertainty.iter().all(|u| u.is_finite() && *u > 0.0), "{:?}", x.uncertainty);
    // The corrected model carries the terms and leaves nothing unexplained in dw_x.
    assert!(matches!(d.corrected.effect(EffectKind::Discovered), Some(Effect::Discovered { .. })));
    assert!(!d.unexplained.iter().any(|u| u.channels.contains(&Channel::DwX)), "{:?}", d.unexplained);
}

/// The nominal model, the catalogue's hypothesis of `kind` built for a clean null flight of it, and
/// the flight's flown commands (the points its plausibility checks evaluate).
fn hypothesis_on_a_null_flight(
    kind: EffectKind,
) -> (rotormix_tool::model::VehicleModel, rotormix_tool::diagnose::hypotheses::Hypothesis, Vec<f64>) {
    use rotormix_tool::diagnose::hypotheses::{catalogue, Context};
    use rotormix_tool::diagnose::{samples::Samples, Options};
    let f = Flight::new(CLEAN, 33);
    let rec = fly(&[], &f);
    let model = f.nominal();
    let s = Samples::new(&rec, 4, &Options::default()).unwrap();
    let ctx = Context::new(&model, &s, 0.17);
    let h = catalogue(&ctx).0.into_iter().find(|h| h.kind == kind).unwrap();
    let flown = ctx.flown_commands(9);
    (model, h, flown)
}

/// `motor_asymmetry`'s artefact region: motors that look faster than the model's by no more than
/// the recording's own command-timing uncertainty (half a row interval, 2 ms at 250 Hz), once the
/// fit's uncertainty is counted, are not a finding; motors clearly faster, clearly slower, or
/// faster by more than that are.
#[test]
fn motors_faster_only_by_the_recordings_timing_are_indistinct() {
    let (model, h, _) = hypothesis_on_a_null_flight(EffectKind::MotorAsymmetry);
    let test = h.indistinct.as_ref().expect("motor_asymmetry tests the timing region");
    let (up, down) = (model.motor.alpha_up, model.motor.alpha_down);
    let at = |d_up: f64, d_down: f64, s_up: f64, s_down: f64| test(&[up + d_up, down + d_down], &[s_up, s_down]);
    // Both 1.8 ms shorter, well resolved: inside [-2, 0] ms.
    assert!(at(-1.8e-3, -1.8e-3, 0.1e-3, 0.1e-3).is_some());
    // One 2.2 ms shorter, but with 1.1 ms uncertainty: consistent with the region.
    assert!(at(-1.8e-3, -2.2e-3, 0.3e-3, 1.1e-3).is_some());
    // 2.5 ms shorter with 0.1 ms uncertainty: beyond what the timing can make.
    assert!(at(-1.8e-3, -2.5e-3, 0.1e-3, 0.1e-3).is_none());
    // Slower motors are never the timing's artefact.
    assert!(at(1.0e-3, 1.0e-3, 0.1e-3, 0.1e-3).is_none());
}

/// A thrust-map change is measured against the largest thrust over the flown commands: a shift of
/// 0.5 % of that is negligible even where the thrust itself is small (at the lowest flown command
/// it is a far larger share of the thrust there), and a shift of 5 % of it is a finding.
#[test]
fn a_thrust_map_change_is_sized_against_the_largest_flown_thrust() {
    let (model, h, flown) = hypothesis_on_a_null_flight(EffectKind::ThrustCurve);
    let k = model.motor.thrust;
    let thrust = |u: f64| k[0] * u * u + k[1] * u + k[2];
    let largest = flown.iter().map(|&u| thrust(u)).fold(0.0, f64::max);
    let smallest = flown.iter().map(|&u| thrust(u)).fold(f64::INFINITY, f64::min);
    let shifted = |share: f64| [k[0], k[1], k[2] + share * largest];
    // The same shift is more than 1 % of the thrust at the lowest flown command.
    assert!(0.005 * largest > 0.01 * smallest, "flight too narrow for this test: {smallest} .. {largest} N");
    let small = (h.check)(&shifted(0.005));
    assert!(small.as_ref().is_err_and(|e| e.contains("negligible")), "{small:?}");
    assert!((h.check)(&shifted(0.05)).is_ok());
}
