//! The integration tests of the tool, one module per command or layer, in one test binary (one link
//! instead of thirty keeps a cold `cargo test --release` short).

mod flight_support;

mod blind_suite;
mod cli_diagnose;
mod conceal_cli;
mod conceal_generate;
mod diagnose_honesty;
mod diagnose_null;
mod diagnose_real;
mod diagnose_recovery;
mod diagnose_short;
mod diagnose_sim_catalogue;
mod diagnose_sim_closed_loop;
mod fleet_cli;
mod formats_csv;
mod formats_io;
mod formats_model;
mod formats_real;
mod formats_report;
mod html_report;
mod sim_cli;
mod sim_effects;
mod sim_experiments;
mod sim_multirotor;
mod sim_physics;
mod sim_resim;
mod stand_fit;
mod stand_real;
mod ulog_fixture;
mod ulog_frames;
