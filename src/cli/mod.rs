//! The command-line tool's subcommands, one module each; `src/main.rs` only dispatches.

pub mod convert;
pub mod diagnose;
pub mod experiments;
pub mod fit_rotor;
