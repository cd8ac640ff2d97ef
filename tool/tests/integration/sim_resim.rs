//! Open-loop re-simulation from a recorded row reproduces the flight it came from.
use nalgebra::Vector3;
use rotormix_tool::model::VehicleModel;
use rotormix_tool::physics::effects::Effect;
use rotormix_tool::sim::sensors::SensorNoise;
use rotormix_tool::sim::{fly, resimulate, FlightConfig, ResimOptions, Trajectory};

#[test]
fn resimulating_a_window_with_the_true_model_matches_the_recording() {
    let mut model = VehicleModel::paper_reference();
    model.effects = vec![
        Effect::MotorDelay { delay: 0.004 },
        Effect::RotorDrag { dx: 0.4, dy: 0.4, dz: 0.0 },
        Effect::GyroBias { bias: [0.01, 0.0, 0.0] },
        Effect::RotorFitness { fitness: vec![1.0, 0.95, 1.0, 1.0] },
    ];
    let mut cfg = FlightConfig::new(model.clone());
    cfg.noise = SensorNoise::none();
    let tr = Trajectory::hover(Vector3::new(0.0, 0.0, 1.0), 0.0, 0.5).move_to(Vector3::new(2.0, 1.0, 1.5), 1.0, 1.5);
    let flight = fly(&cfg, &tr).unwrap();
    let rec = &flight.recording;
    let start = 900;
    let p = resimulate(&model, rec, start..start + 100, &ResimOptions::default()).unwrap();
    for k in [0, 50, 99] {
        let row = start + k;
        let recorded = Vector3::new(rec.gyro[0][row], rec.gyro[1][row], rec.gyro[2][row]);
        assert!((p.gyro[k] - recorded).norm() < 1e-3, "gyro at {k}: {} vs {}", p.gyro[k], recorded);
        let acc = Vector3::new(rec.acc[0][row], rec.acc[1][row], rec.acc[2][row]);
        assert!((p.acc[k] - acc).norm() < 1e-2, "acc at {k}: {} vs {}", p.acc[k], acc);
    }
    // The nominal model (no effects) predicts worse.
    let nominal = resimulate(&model.nominal(), rec, start..start + 100, &ResimOptions::default()).unwrap();
    let err = |q: &rotormix_tool::sim::Resimulated| (q.gyro[99] - p.gyro[99]).norm();
    assert!(err(&nominal) > 1e-2);
    assert!(resimulate(&model, rec, rec.len()..rec.len() + 10, &ResimOptions::default()).is_err());
}
