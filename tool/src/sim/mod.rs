//! The multirotor simulator: a simulated vehicle that integrates the one plant
//! ([`crate::physics::plant`]) of any vehicle model of the spec with its `[effects.*]`, sensors and
//! controller timing, a high-level controller, reference trajectories, the closed loop around the
//! rotormix [`rotormix::pipeline::Pipeline`] (quadrotors) or the simulator's N-rotor low-level
//! controller ([`multirotor`], N ≠ 4), open-loop re-simulation for the diagnosis, and the paper's
//! experiments.
//!
//! Frames and units as in the crate docs: SI, world z up, body x forward / y left / z up,
//! quaternions rotate body into world.
//!
//! Entry points:
//! * [`flight::fly`] with a [`flight::FlightConfig`] and a [`trajectory::Reference`]: a closed-loop
//!   flight returning the spec's [`crate::recording::Recording`] plus a ground-truth log.
//! * [`resim::resimulate`]: start from a recorded row and drive the simulated vehicle open loop
//!   with the recorded commands (the diagnosis' re-simulation windows and their plots).
//! * [`plant::Simulator`]: the vehicle itself, steppable by hand.
//! * [`experiments`]: Tables I–II and Fig. 9 of the paper.

pub mod battery;
pub mod experiments;
pub mod flight;
pub mod health;
pub mod high_level;
pub mod multirotor;
pub mod noise;
pub mod plant;
pub mod resim;
pub mod sensors;
pub mod trajectory;
pub mod unmodelled;

pub use flight::{
    fly, ControllerConfig, Flight, FlightConfig, Hit, LogRow, Mixing, RateControl, RotorHealth, SaturationMode,
    Turbulence,
};
pub use plant::{Crash, PlantOptions, SimOutputs, SimState, Simulator};
pub use resim::{resimulate, ResimOptions, Resimulated};
pub use trajectory::{RefPoint, Reference, Trajectory};

use std::fmt;

/// Why a simulation could not run.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// The vehicle model or the controller configuration is invalid for the core.
    Model(rotormix::Error),
    /// The recording does not fit the request.
    Recording(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Model(e) => write!(f, "invalid model or controller: {}", e.describe()),
            SimError::Recording(s) => write!(f, "recording: {s}"),
        }
    }
}

impl std::error::Error for SimError {}

impl From<rotormix::Error> for SimError {
    fn from(e: rotormix::Error) -> Self {
        SimError::Model(e)
    }
}
