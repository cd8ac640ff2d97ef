//! The thrust-stand importer and fit on arbitrary text: never a panic, never a hang (run with
//! `-timeout`), and a fit it accepts has finite coefficients and residuals, and a `[motor]` table
//! the model reader accepts.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rotormix_tool::stand::{self, StandOptions};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let opts = StandOptions::default();
    let Ok(table) = stand::parse(&text, "fuzz.csv", &opts) else { return };
    assert!(table.rows.iter().all(|r| r.u.is_finite() && r.thrust.is_finite()));
    let Ok(fit) = stand::fit(&table, &opts) else { return };
    let t = fit.thrust;
    assert!(t.poly.to_array().iter().chain([&t.rms, &t.max_abs]).all(|x| x.is_finite()), "non-finite fit");
    if let Some(q) = fit.torque {
        assert!(q.poly.to_array().iter().all(|x| x.is_finite()), "non-finite torque fit");
    }
    assert!(fit.motor_check().is_ok(), "fit accepted with an unusable [motor] table");
});
