//! The command-line face: clap parsing, one file per subcommand, text or `--json` output.
//!
//! Exit status, for every subcommand (RUST.md §5.2):
//! * 0 — done, nothing wrong found;
//! * 1 — the procedure ran and found problems (a missing device, a failed check);
//! * 2 — usage, profile, or bus error: the procedure could not run.

pub mod align;
pub mod characterize;
pub mod check;
pub mod common;
pub mod completions;
pub mod configure;
pub mod doctor;
pub mod drive;
pub mod dump;
pub mod gyro;
pub mod identify;
pub mod kinematics;
pub mod man;
pub mod offsets;
pub mod probe;
pub mod profile;
pub mod sim;
pub mod step;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit status: success.
pub const EXIT_OK: u8 = 0;
/// Exit status: the procedure ran and found problems.
pub const EXIT_PROBLEMS: u8 = 1;
/// Exit status: usage, profile or bus error.
pub const EXIT_ERROR: u8 = 2;

/// Bring up an FRC swerve drive over SocketCAN: find the devices, read the absolute-encoder
/// offsets, step the spin motors, and drive — against a real robot or the built-in simulator.
#[derive(Debug, Parser)]
#[allow(clippy::doc_markdown)] // the doc comment is the --help text: no Markdown backticks
#[command(
    name = "swerve",
    version,
    propagate_version = true,
    arg_required_else_help = true
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    // The help text of doctor, completions and man is on their Args structs.
    Doctor(doctor::DoctorArgs),
    /// Inspect the swerve math: module speeds and angles for a chassis command, or back.
    Kinematics(kinematics::KinematicsArgs),
    // The help text is on `profile::ProfileArgs`.
    Profile(profile::ProfileArgs),
    Dump(dump::DumpArgs),
    // The help text of the bring-up commands is on their Args structs.
    Probe(probe::ProbeArgs),
    Configure(configure::ConfigureArgs),
    Identify(identify::IdentifyArgs),
    Offsets(offsets::OffsetsArgs),
    Step(step::StepArgs),
    Align(align::AlignArgs),
    Check(check::CheckArgs),
    Characterize(characterize::CharacterizeArgs),
    Gyro(gyro::GyroArgs),
    /// Drive the robot (live screen on a terminal, or headless from a script).
    #[command(long_about = drive::LONG_ABOUT)]
    Drive(drive::DriveArgs),
    /// Play a simulated robot on a CAN interface (vcan0) until Ctrl-C, with a scenario's faults.
    #[command(long_about = sim::LONG_ABOUT)]
    Sim(sim::SimArgs),
    Completions(completions::CompletionsArgs),
    Man(man::ManArgs),
}

/// `error: MESSAGE`, once: a message that already begins with `error:` (a rendered profile
/// report) is not prefixed again.
#[must_use]
pub fn error_line(message: &str) -> String {
    if message.starts_with("error:") {
        message.to_string()
    } else {
        format!("error: {message}")
    }
}

/// Parses the command line and runs the subcommand, mapping every outcome to an exit status.
#[must_use]
pub fn run() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // `--help` and `--version` are not errors; every usage error exits 2.
            let code = if e.use_stderr() { EXIT_ERROR } else { EXIT_OK };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let outcome = match &cli.command {
        Command::Kinematics(args) => kinematics::run(args),
        // Prints its own errors (text or JSON) and picks its exit status.
        Command::Profile(args) => return profile::run(args),
        Command::Probe(args) => probe::run(args),
        Command::Configure(args) => configure::run(args),
        Command::Identify(args) => identify::run(args),
        Command::Offsets(args) => offsets::run(args),
        Command::Step(args) => step::run(args),
        Command::Align(args) => align::run(args),
        Command::Check(args) => check::run(args),
        Command::Characterize(args) => characterize::run(args),
        Command::Gyro(args) => gyro::run(args),
        Command::Drive(args) => drive::run(args),
        Command::Dump(args) => return ExitCode::from(dump::run(args)),
        Command::Sim(args) => sim::run(args),
        Command::Doctor(args) => doctor::run(args),
        Command::Completions(args) => completions::run(args),
        Command::Man(args) => man::run(args),
    };
    match outcome {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("{}", error_line(&format!("{e:#}")));
            ExitCode::from(EXIT_ERROR)
        }
    }
}
