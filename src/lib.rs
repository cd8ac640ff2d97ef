//! # rotormix
//!
//! Thrust mixing, prioritizing motor saturation and LQR body-rate control for aggressive
//! multirotors, after Faessler, Falanga & Scaramuzza, *Thrust Mixing, Saturation, and Body-Rate
//! Control for Accurate Aggressive Quadrotor Flight*, IEEE RA-L 2017. Equation numbers in these docs
//! are the paper's.
//!
//! ## Conventions (everywhere in this crate)
//! * SI units: N, N m, kg, kg m², s, rad, rad/s, m/s². Motor commands are dimensionless in the
//!   model's `[u_min, u_max]` (the paper's normalized ESC input `[-1, 1]`).
//! * Body frame x forward, y left, z up (the paper's Fig. 2); world frame z up, gravity
//!   (0, 0, −9.81) m/s².
//! * Rotors numbered 1..4 (indices 0..3) and signed as in eq. (1); N-rotor presets number
//!   clockwise from rotor 1 of eq. (1) ([`multirotor::Preset`]).
//!
//! ## Layers
//! The core modules below are `no_std` (without the default `std` feature) and never allocate:
//!
//! | module | paper | holds |
//! |---|---|---|
//! | [`rotor`] | eqs. 3–5, Figs. 3–4 | thrust/torque polynomials, u(f), κ(f), rotor fitness, limits, thrust-stand fit |
//! | [`airframe`] | eqs. 1–2 | rotor positions and drag-torque signs, allocation as a function of κ_i |
//! | [`mixer`] | eq. 13, Table II | one-shot and iterative thrust mixers, achieved wrench |
//! | [`saturation`] | Alg. 1, Fig. 9 | yaw-torque and collective-thrust saturation, clipping, assured yaw torque |
//! | [`multirotor`] | eqs. 1–2, 13 and Alg. 1 for N rotors | 4 to 12 rotors, presets, failed rotors, prioritized allocation (docs/multirotor.md) |
//! | [`lqr`] | eqs. 9–11 | continuous and discrete Riccati solvers, body-rate gain synthesis |
//! | [`rate_control`] | eqs. 6–8, 12 | LQR and proportional body-rate controllers, torque estimator |
//! | [`health`] | rotor fitness γ_i (section II) | rotor health in flight: recursive γ_i estimate from gyro, accelerometer and commands, sudden-loss detector (docs/multirotor.md) |
//! | [`pipeline`] | sections II–V | one control tick: rates in, motor commands out, with status |
//!
//! [`mod@reference`] holds the paper's vehicle; `ffi` (feature `ffi`) is the C ABI over these
//! modules, and the `firmware/` crate of the workspace builds it into a freestanding static library.
//! The std-only layers (formats, simulator, diagnosis, command-line tool) are the `rotormix-tool`
//! crate beside this one: they build on the core, never the other way round, and a dependency on
//! `rotormix` compiles none of them.
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

// The test harness always has std; the no_std core's tests use its println!, Vec and friends.
#[cfg(all(test, not(feature = "std")))]
#[macro_use]
extern crate std;

pub mod airframe;
pub mod error;
#[cfg(feature = "ffi")]
pub mod ffi;
pub mod health;
pub mod lqr;
pub mod mixer;
pub mod multirotor;
pub mod pipeline;
pub mod rate_control;
pub mod reference;
pub mod rotor;
pub mod saturation;
pub mod scalar;

/// The README's examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;

pub use error::Error;
pub use scalar::Real;

/// Standard gravity, m/s² (the spec's world-frame gravity is (0, 0, −GRAVITY)).
pub const GRAVITY: f64 = 9.81;
