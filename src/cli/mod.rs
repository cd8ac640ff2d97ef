//! The command-line tool's subcommands, one module each; `src/main.rs` only dispatches.
pub mod experiments;
