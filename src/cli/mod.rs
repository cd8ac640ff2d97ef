//! Subcommands of the `rotormix` tool (wired into the clap dispatcher of `src/main.rs`).

pub mod convert;
pub mod fit_rotor;
