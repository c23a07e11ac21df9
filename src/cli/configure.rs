//! `swerve configure`: write the profile's motor-controller configuration, verify it, and
//! optionally persist it.

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use anyhow::{Result, bail};
use clap::Args;

use super::common::{BusArgs, Session, print_json, status};
use crate::bringup::configure::{self, ConfigureOptions, ConfigureReport, ParamStatus};

/// Configure every motor controller from the profile, and verify it (nothing moves).
///
/// For each SPARK of the profile, read the current value of every parameter the tool sets
/// (the [spin] and [drive] tables of the profile: gains, idle mode, current limits, ramp,
/// voltage compensation, status period; and what the tool's arithmetic depends on: motor type,
/// the primary encoder as the closed-loop sensor, conversion factors 1, no PID wrapping,
/// Inverted off because the tool inverts in software), write the ones that differ (each write
/// waits for the SPARK's response and its result code), read everything back and verify.
///
/// Without --persist the SPARKs keep this until they are powered off (step, align, check --arm
/// and drive do the same before they move). With --persist each SPARK then writes it to flash:
/// it survives power cycles, and it is what the robot code will find at the next boot (unless
/// the robot code sets its own). --dry-run only reads and shows what would change.
///
/// Exit 0: every SPARK holds the configuration (--dry-run: already held it); 1: a read, write,
/// verify or persist failed, with which and why (no response, result code, legacy firmware,
/// locked to a roboRIO), or --dry-run found differences; 2: could not run.
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Examples:\n  swerve configure --profile robot.toml --dry-run\n  swerve configure --profile robot.toml\n  swerve configure --profile robot.toml --persist\n  swerve configure --sim --scenario tests/scenarios/persisted_params.toml --dry-run --json"
)]
pub struct ConfigureArgs {
    #[command(flatten)]
    pub bus: BusArgs,

    /// Only read the SPARKs and show what differs from the profile; write nothing.
    #[arg(long, conflicts_with = "persist")]
    pub dry_run: bool,

    /// After verifying, make each SPARK keep the configuration in flash: it survives power
    /// cycles and is what the robot code finds.
    #[arg(long)]
    pub persist: bool,
}

pub fn run(args: &ConfigureArgs) -> Result<u8> {
    if args.dry_run && args.persist {
        bail!("--dry-run writes nothing, so it cannot --persist");
    }
    let mut s = Session::open_moving(&args.bus, "configure")?;
    let mut progress = s.progress();
    let opts = ConfigureOptions {
        dry_run: args.dry_run,
        persist: args.persist,
    };
    let report = s.with_rig(|rig| configure::configure(rig, &opts, &mut progress))?;
    if s.output.is_json() {
        print_json(&report)?;
    } else {
        print_text(&report, opts);
    }
    Ok(status(report.ok()))
}

fn print_text(report: &ConfigureReport, opts: ConfigureOptions) {
    for c in &report.sparks {
        let verdict = if c.ok {
            if opts.dry_run {
                "holds the configuration".to_string()
            } else {
                "OK, verified".to_string()
            }
        } else if opts.dry_run && c.problems.is_empty() {
            "differs (dry run: nothing written)".to_string()
        } else {
            "FAILED".to_string()
        };
        println!("{} ({} {}): {verdict}", c.role, c.kind, c.id);
        if !c.params.is_empty() {
            println!("  {:<28} {:>20}    {:<20}", "PARAMETER", "BEFORE", "AFTER");
        }
        for p in &c.params {
            let show = |v: Option<_>| v.map_or_else(|| "?".to_string(), |v| p.setting.describe(v));
            let after = match p.status {
                ParamStatus::Differs => p.setting.describe(p.wanted),
                _ => show(p.after),
            };
            let what = match p.status {
                ParamStatus::Unchanged => "unchanged".to_string(),
                ParamStatus::Written => "written, verified".to_string(),
                ParamStatus::Differs => "would write".to_string(),
                ParamStatus::Failed => format!(
                    "FAILED: {}",
                    p.problem.as_deref().unwrap_or("does not hold it")
                ),
            };
            println!(
                "  {:<28} {:>20} -> {:<20} {what}",
                p.name,
                show(p.before),
                after
            );
        }
        for problem in &c.problems {
            println!("  problem: {problem}");
        }
    }
    let n = report.sparks.len();
    let ok = report.sparks.iter().filter(|c| c.ok).count();
    if opts.dry_run {
        println!(
            "dry run: {ok} of {n} motor controllers already hold the profile's configuration; \
             nothing was written (swerve configure writes it)"
        );
    } else {
        println!(
            "{ok} of {n} motor controllers hold the profile's configuration ({} settings \
             written) in {:.0} ms",
            report.written,
            report.duration_s * 1000.0
        );
        if report.persisted {
            println!(
                "persisted: every SPARK wrote it to flash, so it survives power cycles and is \
                 what the robot code will find"
            );
        } else if opts.persist {
            println!("NOT persisted everywhere: see the problems above");
        } else {
            println!(
                "not persisted: the SPARKs keep it until they are powered off (--persist keeps \
                 it across power cycles, for the robot code too)"
            );
        }
    }
}
