//! The command-line tool's subcommands, one module each, with plain argument structs; the binary
//! (`src/main.rs`, `src/args.rs`) parses the command line into them and dispatches.

pub mod conceal;
pub mod convert;
pub mod demo;
pub mod diagnose;
pub mod experiments;
pub mod fit_rotor;
pub mod fleet;
pub mod score;
