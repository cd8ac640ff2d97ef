//! The `rotormix` command-line tool: parses the command line ([`args`]) and dispatches to
//! `rotormix_tool::cli`.
mod args;

use clap::{Parser, Subcommand};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "rotormix", version, about = "Thrust mixing, saturation and body-rate control tools")]
struct Cli {
    #[command(subcommand)]
    /// Without a subcommand: the demo (conceal an effect, diagnose it blind, compare with the answer).
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Rerun the paper's experiments (Tables I-II, Fig. 9) in the simulator.
    Experiments {
        /// Directory for the plots.
        #[arg(long, default_value = "experiments")]
        out: PathBuf,
        /// CI-sized run (a few seconds).
        #[arg(long)]
        quick: bool,
        /// Airframe: quad-x (the paper's), quad-plus, hexa-x, hexa-plus, hexa-ppnnpn, octo-x or coaxial-x8.
        #[arg(long, default_value = "quad-x", value_parser = rotormix_tool::cli::experiments::airframe)]
        airframe: rotormix::multirotor::Preset,
    },
    /// Convert a PX4 ULog into a recording CSV (and a nominal model from its parameters).
    Convert(args::Convert),
    /// Generate a blind case: a simulated flight with effects concealed, its nominal model and a sealed answer.
    Conceal(args::Conceal),
    /// Diagnose a recording against its vehicle model: what differs, where, which physics, fitted.
    Diagnose(args::Diagnose),
    /// Fit the rotor thrust and drag-torque polynomials (eqs. 3-4) to thrust-stand data.
    FitRotor(args::FitRotor),
    /// Diagnose many recordings and ULogs in one batch: per-flight reports, summary tables, trends.
    Fleet(args::Fleet),
    /// Diagnose concealed cases blind and compare with their sealed answers.
    Score(args::Score),
    /// Generate the blind suite (rotormix conceal) and score it.
    Suite(args::Suite),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        None => rotormix_tool::cli::demo::run(std::path::Path::new("target/rotormix-demo")).map_err(Into::into),
        Some(Command::Experiments { out, quick, airframe }) => {
            rotormix_tool::cli::experiments::run(&out, quick, airframe).map(|_| ())
        }
        Some(Command::Convert(a)) => rotormix_tool::cli::convert::run(&a.into()).map_err(Into::into),
        Some(Command::Conceal(a)) => rotormix_tool::cli::conceal::run(&a.into()).map_err(Into::into),
        Some(Command::Diagnose(a)) => rotormix_tool::cli::diagnose::run(&a.into()).map_err(Into::into),
        Some(Command::FitRotor(a)) => rotormix_tool::cli::fit_rotor::run(&a.into()).map_err(Into::into),
        Some(Command::Fleet(a)) => rotormix_tool::cli::fleet::run(&a.into()).map_err(Into::into),
        Some(Command::Score(a)) => rotormix_tool::cli::score::run(&a.into()).map_err(Into::into),
        Some(Command::Suite(a)) => rotormix_tool::cli::score::run_suite_cmd(&a.into()).map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
