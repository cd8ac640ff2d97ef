//! Which rows of a PX4 log are airborne. Every PX4 log starts and ends on the ground, where the
//! ground carries the weight and the flight model does not hold. The evidence, best first: the
//! land detector (`vehicle_land_detected`), else the arming state (`vehicle_status.arming_state`),
//! and in any case the rows themselves (every motor near idle with a still IMU is on the ground).

use super::ULogData;
use crate::recording::Recording;
use rotormix::GRAVITY;

/// `vehicle_status.arming_state` of an armed vehicle (PX4's `ARMING_STATE_ARMED`).
const ARMED: f64 = 2.0;
/// A motor command below this share of the command range above `u_min` is idle.
const IDLE_SHARE: f64 = 0.15;
/// A still IMU: body rates below this, rad/s …
const STILL_RATE: f64 = 0.1;
/// … and a specific force within this of g, m/s².
const STILL_ACC: f64 = 0.3;

/// Per-row airborne flags and what they were taken from.
#[derive(Clone, Debug, PartialEq)]
pub struct Airborne {
    /// `true` on rows in the air.
    pub flags: Vec<bool>,
    /// The evidence used, for the notes.
    pub source: &'static str,
}

/// The value of a logged topic field held from its last sample at or before `t` (the first
/// sample before it starts).
fn held(t_log: &[f64], v: &[f64], t: f64) -> f64 {
    let i = t_log.partition_point(|&x| x <= t);
    v[i.saturating_sub(1).min(v.len() - 1)]
}

fn topic_field<'a>(data: &'a ULogData, topic: &str, field: &str) -> Option<(&'a [f64], &'a [f64])> {
    let tp = data.topic(topic, 0)?;
    let (t, v) = (tp.field("timestamp")?, tp.field(field)?);
    (!t.is_empty() && t.len() == v.len()).then_some((t, v))
}

/// Airborne rows of `rec`, whose row `k` was logged at `t0_us + 1e6 t[k]` µs of boot time;
/// `range` is the command range (u_min, u_max). A row with every motor near idle and a still IMU
/// is on the ground whatever the topics say.
pub fn airborne(data: &ULogData, rec: &Recording, t0_us: f64, range: (f64, f64)) -> Airborne {
    let boot = |k: usize| t0_us + 1e6 * rec.t[k];
    let idle = |k: usize| rec.u.iter().all(|c| c[k] <= range.0 + IDLE_SHARE * (range.1 - range.0));
    let still = |k: usize| {
        let g = (0..3).map(|c| rec.gyro[c][k].powi(2)).sum::<f64>().sqrt();
        let a = (0..3).map(|c| rec.acc[c][k].powi(2)).sum::<f64>().sqrt();
        g < STILL_RATE && (a - GRAVITY).abs() < STILL_ACC
    };
    let (logged, source): (Box<dyn Fn(usize) -> bool>, &'static str) = if let Some((t, landed)) =
        topic_field(data, "vehicle_land_detected", "landed")
    {
        // The detector clears `landed` as the throttle rises; `maybe_landed` and
        // `ground_contact` (where logged) stay set while the ground still carries weight.
        let contact: Vec<(&[f64], &[f64])> = ["maybe_landed", "ground_contact"]
            .iter()
            .filter_map(|f| topic_field(data, "vehicle_land_detected", f))
            .collect();
        let clear =
            move |k: usize| held(t, landed, boot(k)) == 0.0 && contact.iter().all(|(t, v)| held(t, v, boot(k)) == 0.0);
        (Box::new(clear), "vehicle_land_detected: landed, maybe_landed and ground_contact all clear")
    } else if let Some((t, state)) = topic_field(data, "vehicle_status", "arming_state") {
        (Box::new(move |k| held(t, state, boot(k)) == ARMED), "vehicle_status.arming_state (armed)")
    } else {
        (Box::new(|_| true), "the rows alone")
    };
    let flags = (0..rec.len()).map(|k| logged(k) && !(idle(k) && still(k))).collect();
    Airborne { flags, source }
}

/// Keeps the rows where `keep` holds, in every column.
pub fn retain_rows(rec: &mut Recording, keep: &[bool]) {
    let pick = |c: &mut Vec<f64>| {
        let mut k = 0;
        c.retain(|_| {
            k += 1;
            keep[k - 1]
        });
    };
    pick(&mut rec.t);
    rec.u.iter_mut().chain(rec.gyro.iter_mut()).chain(rec.acc.iter_mut()).chain(rec.q.iter_mut()).for_each(pick);
    let optional = rec.pos.iter_mut().chain(rec.vel.iter_mut()).flat_map(|c| c.iter_mut());
    optional.chain(rec.vbat.iter_mut()).chain(rec.w.iter_mut().flat_map(|w| w.iter_mut())).for_each(pick);
}

/// Number of runs of `true`.
pub fn runs(flags: &[bool]) -> usize {
    (0..flags.len()).filter(|&k| flags[k] && (k == 0 || !flags[k - 1])).count()
}
