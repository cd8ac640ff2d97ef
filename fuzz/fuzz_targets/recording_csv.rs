//! The recording CSV reader (spec section 1) on arbitrary text: never a panic, never a hang (run
//! with `-timeout`), and a recording it accepts holds only what the spec allows: finite required
//! cells, strictly increasing time, commands inside the model's range, unit quaternions, optional
//! cells finite or NaN (missing), never infinite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rotormix_tool::recording::{csv, Recording};

fn check(rec: &Recording, range: (f64, f64)) {
    let required = rec.u.iter().chain(&rec.gyro).chain(&rec.acc).chain(&rec.q).chain(std::iter::once(&rec.t));
    for col in required {
        assert_eq!(col.len(), rec.len());
        assert!(col.iter().all(|x| x.is_finite()), "non-finite required cell");
    }
    assert!(rec.t.windows(2).all(|w| w[1] > w[0]), "time not increasing");
    assert!(rec.u.iter().flatten().all(|&u| u >= range.0 && u <= range.1), "command outside range");
    for k in 0..rec.len() {
        let n = rec.q.iter().map(|c| c[k] * c[k]).sum::<f64>().sqrt();
        assert!((n - 1.0).abs() < 0.02, "quaternion norm {n}");
    }
    let optional = rec.pos.iter().flatten().chain(rec.vel.iter().flatten()).chain(rec.vbat.iter());
    for col in optional.chain(rec.w.iter().flatten()) {
        assert!(col.iter().all(|x| !x.is_infinite()), "infinite optional cell");
    }
    assert!(rec.glitches.iter().all(|g| g.row < rec.len()));
}

fuzz_target!(|data: &[u8]| {
    let Some((&first, rest)) = data.split_first() else { return };
    let rotors = 4 + (first % 5) as usize;
    let range = if first & 0x80 == 0 { (-1.0, 1.0) } else { (1000.0, 2000.0) };
    let text = String::from_utf8_lossy(rest);
    if let Ok(rec) = csv::parse(&text, "fuzz.csv", rotors, range) {
        check(&rec, range);
    }
});
