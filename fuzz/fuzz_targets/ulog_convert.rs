//! The PX4 ULog reader and converter on arbitrary bytes: never a panic, never a hang (run with
//! `-timeout`), and a conversion it accepts is a recording with finite required cells and a
//! nominal model with finite values.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rotormix_tool::ulog;
use std::io::Write as _;

fuzz_target!(|data: &[u8]| {
    // `ulog::read` reads a file: one scratch file per process.
    let path = std::env::temp_dir().join(format!("rotormix-fuzz-{}.ulg", std::process::id()));
    {
        let mut f = std::fs::File::create(&path).expect("scratch file");
        f.write_all(data).expect("scratch write");
    }
    let Ok(log) = ulog::read(&path) else { return };
    for airborne_only in [false, true] {
        let opts = ulog::ConvertOptions { airborne_only, ..ulog::ConvertOptions::default() };
        if let Ok(c) = ulog::convert(&log, &opts) {
            let r = &c.recording;
            let required = r.u.iter().chain(&r.gyro).chain(&r.acc).chain(&r.q).chain(std::iter::once(&r.t));
            assert!(required.flatten().all(|x| x.is_finite()), "non-finite required cell");
            assert!(r.t.windows(2).all(|w| w[1] > w[0]), "time not increasing");
        }
    }
    let (model, _) = ulog::nominal_model(&log.params);
    assert!(model.mass.is_finite() && model.inertia.iter().all(|x| x.is_finite()));
    assert!(model.motor.thrust.iter().all(|x| x.is_finite()));
});
