//! A recording (spec section 1) as plain data: one column of samples per channel.
//! Reading it from CSV lives in [`csv`].

pub mod csv;
pub mod glitch;

pub use glitch::Glitch;

/// A recording: time, motor commands, IMU and attitude, and the optional channels. Every vector
/// has one entry per row; optional channels hold `NaN` where a row has no value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recording {
    /// Sample times, s, strictly increasing.
    pub t: Vec<f64>,
    /// Motor commands u_i per rotor: `u[i][row]`.
    pub u: Vec<Vec<f64>>,
    /// Gyro, rad/s, body: `[x, y, z][row]`.
    pub gyro: [Vec<f64>; 3],
    /// Accelerometer specific force, m/s², body.
    pub acc: [Vec<f64>; 3],
    /// Attitude quaternion (w, x, y, z), body into world.
    pub q: [Vec<f64>; 4],
    /// Position, m, world (pos_z = height above ground), if recorded.
    pub pos: Option<[Vec<f64>; 3]>,
    /// Velocity, m/s, world, if recorded.
    pub vel: Option<[Vec<f64>; 3]>,
    /// Battery voltage under load, V, if recorded.
    pub vbat: Option<Vec<f64>>,
    /// Measured rotor speeds, rad/s, per rotor, if recorded.
    pub w: Option<Vec<Vec<f64>>>,
    /// Columns of the file that the spec does not know (ignored, listed in the report).
    pub ignored_columns: Vec<String>,
    /// Single-sample glitches found and repaired when the recording was read ([`glitch`]); the
    /// diagnosis keeps their rows out of every fit and noise floor.
    pub glitches: Vec<Glitch>,
}

impl Recording {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// `true` when there are no rows.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Gives back the capacity that building the columns row by row left over (up to as much
    /// again as the rows take).
    pub fn shrink_to_fit(&mut self) {
        let optional = self.pos.iter_mut().chain(self.vel.iter_mut()).flat_map(|c| c.iter_mut());
        let per_rotor = self.u.iter_mut().chain(self.w.iter_mut().flatten());
        let fixed = self.gyro.iter_mut().chain(&mut self.acc).chain(&mut self.q);
        for c in std::iter::once(&mut self.t).chain(self.vbat.iter_mut()).chain(optional).chain(per_rotor).chain(fixed)
        {
            c.shrink_to_fit();
        }
    }

    /// Duration, s.
    pub fn duration(&self) -> f64 {
        match (self.t.first(), self.t.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }
}
