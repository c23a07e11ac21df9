//! The command-line face: clap parsing, one file per subcommand, text or `--json` output.
//!
//! Exit status, for every subcommand (RUST.md §5.2):
//! * 0 — done, nothing wrong found;
//! * 1 — the procedure ran and found problems (a missing device, a failed check);
//! * 2 — usage, profile, or bus error: the procedure could not run.
//! * 141 — stdout or stderr's reader went away ([`EXIT_BROKEN_PIPE`]): ended quietly.
//!
//! A `--record` log that could not be written in full raises 0 to 1 (and says how much was lost).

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
pub mod report;
pub mod sim;
pub mod step;

use std::io::Write as _;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit status: success.
pub const EXIT_OK: u8 = 0;
/// Exit status: the procedure ran and found problems.
pub const EXIT_PROBLEMS: u8 = 1;
/// Exit status: usage, profile or bus error.
pub const EXIT_ERROR: u8 = 2;
/// Exit status when the reader of stdout or stderr went away (`swerve dump --log L | head`, a
/// closed terminal): 128 + SIGPIPE, what a shell reports for a program SIGPIPE ended. The
/// process ends quietly — after anything that moved was stopped (unwinding drops the guard,
/// which sends neutral) — never with a panic message.
pub const EXIT_BROKEN_PIPE: u8 = 141;

/// Whether a write failed because its reader is gone: a closed pipe (`EPIPE`) or a hung-up
/// terminal (`EIO`).
#[must_use]
pub fn is_gone(e: &std::io::Error) -> bool {
    e.kind() == std::io::ErrorKind::BrokenPipe || e.raw_os_error() == Some(5)
}

/// Whether a panic is the standard library's "failed printing to stdout/stderr" for a reader
/// that went away (`println!` and `eprintln!` panic on a write error).
fn is_gone_panic(payload: &(dyn std::any::Any + Send)) -> bool {
    let msg = payload
        .downcast_ref::<String>()
        .map(String::as_str)
        .or_else(|| payload.downcast_ref::<&str>().copied())
        .unwrap_or("");
    msg.starts_with("failed printing to std")
        && (msg.contains("os error 32") || msg.contains("os error 5)"))
}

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
/// A write to stdout or stderr whose reader went away ends the run quietly with
/// [`EXIT_BROKEN_PIPE`]: the panic `println!` raises unwinds as any panic does (so a guard
/// that armed anything sends neutral on the way), but prints nothing.
#[must_use]
pub fn run() -> ExitCode {
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if !is_gone_panic(info.payload()) {
            previous(info);
        }
    }));
    match std::panic::catch_unwind(run_inner) {
        Ok(code) => code,
        Err(p) if is_gone_panic(&*p) => ExitCode::from(EXIT_BROKEN_PIPE),
        Err(p) => std::panic::resume_unwind(p),
    }
}

fn run_inner() -> ExitCode {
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
    // A `--record` that failed is an incomplete run whatever else happened: say how much was
    // lost, exit 1 at least.
    let outcome = match (outcome, common::recording_failure()) {
        (Ok(code), Some(lost)) => {
            let _ = writeln!(std::io::stderr(), "error: {lost}");
            Ok(code.max(EXIT_PROBLEMS))
        }
        (Err(e), Some(lost)) => Err(e.context(lost)),
        (o, None) => o,
    };
    match outcome {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            // stderr may be gone too (`2>&1 | head`): never a panic for it.
            let _ = writeln!(std::io::stderr(), "{}", error_line(&format!("{e:#}")));
            // A device that went silent while armed is a finding about the robot (the
            // procedure ran, disarmed, and names it), not a failure to run.
            if matches!(
                e.downcast_ref::<crate::bringup::rig::RigError>(),
                Some(crate::bringup::rig::RigError::Silent(_))
            ) {
                ExitCode::from(EXIT_PROBLEMS)
            } else {
                ExitCode::from(EXIT_ERROR)
            }
        }
    }
}
