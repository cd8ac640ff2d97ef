//! The `rotormix` command-line tool: a thin dispatcher over `rotormix_tool::cli`.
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
    },
    /// Convert a PX4 ULog into a recording CSV (and a nominal model from its parameters).
    Convert(rotormix_tool::cli::convert::ConvertArgs),
    /// Generate a blind case: a simulated flight with effects concealed, its nominal model and a sealed answer.
    Conceal(rotormix_tool::cli::conceal::ConcealArgs),
    /// Diagnose a recording against its vehicle model: what differs, where, which physics, fitted.
    Diagnose(rotormix_tool::cli::diagnose::DiagnoseArgs),
    /// Fit the rotor thrust and drag-torque polynomials (eqs. 3-4) to thrust-stand data.
    FitRotor(rotormix_tool::cli::fit_rotor::FitRotorArgs),
    /// Diagnose concealed cases blind and compare with their sealed answers.
    Score(rotormix_tool::cli::score::ScoreArgs),
    /// Generate the blind suite (rotormix conceal) and score it.
    Suite(rotormix_tool::cli::score::SuiteArgs),
}

fn main() -> ExitCode {
    let result = match Cli::parse().command {
        None => rotormix_tool::cli::demo::run(std::path::Path::new("target/rotormix-demo")).map_err(Into::into),
        Some(Command::Experiments { out, quick }) => rotormix_tool::cli::experiments::run(&out, quick).map(|_| ()),
        Some(Command::Convert(args)) => rotormix_tool::cli::convert::run(&args).map_err(Into::into),
        Some(Command::Conceal(args)) => rotormix_tool::cli::conceal::run(&args).map_err(Into::into),
        Some(Command::Diagnose(args)) => rotormix_tool::cli::diagnose::run(&args).map_err(Into::into),
        Some(Command::FitRotor(args)) => rotormix_tool::cli::fit_rotor::run(&args).map_err(Into::into),
        Some(Command::Score(args)) => rotormix_tool::cli::score::run(&args).map_err(Into::into),
        Some(Command::Suite(args)) => rotormix_tool::cli::score::run_suite_cmd(&args).map_err(Into::into),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
