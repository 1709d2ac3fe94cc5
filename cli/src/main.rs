//! `granular`: check and run scenarios, benchmark the engine, and compute soil-mechanics
//! predictions. Bad input exits with code 2 and a message naming the key, the value and what was
//! expected; failures of a run exit with code 1.

use clap::{Parser, Subcommand};
use granular_cli::{analyse, bench, calibrate, compare, inspect, runner, soil, validate, CliError};
use std::process::ExitCode;

/// The granular command-line tool.
#[derive(Parser)]
#[command(
    name = "granular",
    version,
    about = "2D DEM for earthmoving and tillage tools"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Time the engine on a standard system (particle-steps per second).
    Bench(bench::BenchArgs),
    /// Classical soil-mechanics predictions for a blade (Rankine, Coulomb, Perumpral,
    /// log-spiral, characteristics, dynamic), charts and slip-line fields.
    Soil(soil::SoilArgs),
    /// Parse and validate a scenario file and summarise what it would run.
    Check(runner::CheckArgs),
    /// Run a scenario: its stages with a progress bar; results in the output directory.
    Run(runner::RunArgs),
    /// Continue an interrupted run from its last checkpoint (bitwise as if never stopped).
    Resume(runner::ResumeArgs),
    /// Print what a run directory or run.h5 holds.
    Inspect(inspect::InspectArgs),
    /// Write the rig analyses of a run with a blade or bucket into RUN_DIR/analysis/ (again):
    /// forces per part, energies, application point, transducer, psi, PDR maps, rupture line,
    /// velocity field, force chains, BVR, fill, shear zones.
    Analyse(analyse::AnalyseArgs),
    /// Put a finished blade run beside the soil-mechanics predictions (Coulomb,
    /// characteristics, log-spiral, Rankine where valid): table or JSON, CSV and PNG.
    Compare(compare::CompareArgs),
    /// The calibration lab on a material file: bulk density (with the density iteration),
    /// oedometer, shear box (grain and steel) and angle of repose; a report directory with
    /// calibration.json, report.md, the tests' scenarios, series, samples and plots.
    Calibrate(calibrate::CalibrateArgs),
    /// The thesis's numeric claims beside this project's stored results (calibration reports,
    /// thesis runs) and the theories: DIR/validate.json and report.md. Without --quick the
    /// short runs the results lack (the corn lab) are made first.
    Validate(validate::ValidateArgs),
}

/// How `println!` panics when standard output fails (std's message): a closed pipe
/// (`granular check ... | head -1`) or a full device (`> /dev/full`).
const STDOUT_FAILED: &str = "failed printing to stdout";

/// The text of a panic's payload.
fn panic_text(payload: &(dyn std::any::Any + Send)) -> &str {
    payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("")
}

fn dispatch(command: Command) -> Result<(), CliError> {
    match command {
        Command::Bench(args) => bench::run(&args),
        Command::Soil(args) => soil::run(&args).map_err(|e| CliError::Input(e.to_string())),
        Command::Check(args) => runner::check(&args),
        Command::Run(args) => runner::run(&args),
        Command::Resume(args) => runner::resume(&args),
        Command::Inspect(args) => inspect::run(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Analyse(args) => analyse::run(&args),
        Command::Calibrate(args) => calibrate::run(&args),
        Command::Validate(args) => validate::run(&args),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // A failed write to stdout is an outcome, not a crash: no panic message for it.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !panic_text(info.payload()).starts_with(STDOUT_FAILED) {
            default_hook(info);
        }
    }));
    let result =
        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| dispatch(cli.command))) {
            Ok(result) => result,
            Err(payload) => {
                let text = panic_text(&*payload);
                if !text.starts_with(STDOUT_FAILED) {
                    std::panic::resume_unwind(payload);
                }
                // The reader has gone (`| head`): end quietly with the status a process killed by
                // SIGPIPE has, as Unix tools do.
                if text.contains("Broken pipe") {
                    return ExitCode::from(141);
                }
                let reason = text
                    .trim_start_matches(STDOUT_FAILED)
                    .trim_start_matches(": ");
                Err(CliError::Run(format!(
                    "writing to standard output: {reason}"
                )))
            }
        };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(CliError::Input(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(2)
        }
        Err(CliError::Run(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(1)
        }
    }
}
