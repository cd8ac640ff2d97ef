//! # rotormix-tool
//!
//! The std-only layers of rotormix, built on the `no_std` core crate [`rotormix`] and never the
//! other way round: the spec's file formats (recording CSV, vehicle model TOML, diagnosis report
//! JSON), the catalogue of physical effects, a 6-DOF simulator that flies the core, the diagnosis of
//! a recording against its model, the blind generator and scoreboard, PX4 ULog input, thrust-stand
//! import, and the `rotormix` command line.
//!
//! Conventions are the core's: SI units; body frame x forward, y left, z up (the paper's Fig. 2);
//! world frame z up, gravity (0, 0, −9.81) m/s²; rotors numbered and signed as in eq. (1).
#![warn(missing_docs)]

pub mod autopilot;
pub mod cli;
pub mod conceal;
pub mod diagnose;
pub mod fleet;
pub mod io;
pub mod model;
pub mod physics;
pub mod recording;
pub mod report;
pub mod score;
pub mod sim;
pub mod stand;
pub mod ulog;
