//! The command-line tool's subcommands, one module each; `src/main.rs` only dispatches.

pub mod conceal;
pub mod convert;
pub mod demo;
pub mod diagnose;
pub mod experiments;
pub mod fit_rotor;
pub mod score;
