//! The experiments' qualitative claims, at `--quick` size. Run in release mode (CI does).
use rotormix::sim::experiments::{figure_nine, table_one, table_two, FigureNine, Scale};

#[test]
fn quick_experiments_print() {
    let s = Scale::quick();
    let t = std::time::Instant::now();
    let t1 = table_one(&s, &mut |_| {}).unwrap();
    for r in &t1.rows {
        println!("{:?} ex {:?} th {:?} wy {:?} settle {:?} unsettled {}", r.case, r.e_x, r.theta, r.e_wy, r.settle, r.unsettled);
    }
    println!("t1 {:?}", t.elapsed());
    let t2 = table_two(&s, &mut |_| {}).unwrap();
    println!("one-shot {:?} iterative {:?}", t2.one_shot, t2.iterative);
    println!("t2 {:?}", t.elapsed());
    let f9 = figure_nine(&s, &mut |_| {}).unwrap();
    println!("prio {:?}\nclip {:?}", FigureNine::summary(&f9.prioritizing), FigureNine::summary(&f9.clipping));
    println!("t3 {:?}", t.elapsed());
}

#[test]
fn investigate() {
    use rotormix::physics::effects::Effect;
    use rotormix::sim::experiments::{experiment_vehicle, table_one_with};
    let s = Scale::quick();
    for effects in [
        vec![Effect::RotorDrag { dx: 0.4, dy: 0.4, dz: 0.0 }],
        vec![Effect::MotorDelay { delay: 0.01 }],
        vec![Effect::MotorDelay { delay: 0.02 }],
    ] {
        let mut v = experiment_vehicle();
        v.effects = effects.clone();
        let t1 = table_one_with(&v, &s, &mut |_| {}).unwrap();
        println!("{effects:?}");
        for r in &t1.rows {
            println!("  {:?} ex {:.2}/{:.2} th {:.2}/{:.2} wy {:.1}/{:.1} settle {:.3}/{:.3} unsettled {}", r.case, r.e_x.mean, r.e_x.std, r.theta.mean, r.theta.std, r.e_wy.mean, r.e_wy.std, r.settle.mean, r.settle.std, r.unsettled);
        }
    }
}
