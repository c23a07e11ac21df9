//! `swerve probe`: who is on the bus.

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use crate::input::{self, limits};

use anyhow::Result;
use clap::Args;

use super::common::{BusArgs, Session, print_json, status};
use crate::bringup::probe::{self, ProbeOptions, Status};

/// Find every device on the bus: present, missing, duplicate, legacy firmware, roboRIO.
///
/// Listen passively, then ask every seen or expected REV device its firmware; report each
/// expected device as present / missing / wrong type / duplicate, every unexpected device,
/// legacy firmware, a roboRIO heartbeat, per-device frame rates and the bus load. Then read
/// each motor controller's configuration and report drift: anything that would change what
/// the tool's setpoints mean (conversion factors, Inverted, the closed-loop sensor, motor type,
/// PID wrapping, a spin P gain of 0, as a SPARK comes from the factory), fixed by swerve
/// configure.
///
/// Nothing is enabled and nothing moves. Exit 0: every expected device present and healthy;
/// 1: problems found; 2: the probe could not run.
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Examples:\n  swerve probe --profile robot.toml\n  swerve probe --sim --scenario tests/scenarios/duplicate.toml --json"
)]
pub struct ProbeArgs {
    #[command(flatten)]
    pub bus: BusArgs,

    /// Seconds to listen before asking. Duplicate SPARKs show only in their unique-ID
    /// broadcast, sent every 2 s, so keep this above 2.
    #[arg(long, value_name = "SECS", default_value_t = 2.5, value_parser = input::flag(&limits::PROBE_LISTEN_S))]
    pub listen: f64,
}

#[allow(clippy::too_many_lines)] // the report table, then the CANcoder lines and the problems
pub fn run(args: &ProbeArgs) -> Result<u8> {
    let mut s = Session::open(&args.bus)?;
    let mut progress = s.progress();
    let opts = ProbeOptions {
        listen: limits::PROBE_LISTEN_S
            .duration(args.listen)
            .map_err(|e| anyhow::anyhow!("--listen: {e}"))?,
    };
    let interactive = s.output.interactive();
    let title = format!("swerve probe — {}", s.profile.robot.name);
    // The live view (src/tui/procedures.rs) on a terminal; progress lines otherwise.
    let report = crate::tui::procedures::observe(
        interactive,
        crate::tui::procedures::Procedure::Probe,
        &title,
        &mut progress,
        |obs| s.with_rig(|rig| probe::probe(rig, &opts, obs)),
        |r, view| view.probe = r.as_ref().ok().cloned(),
    )??;
    if s.output.is_json() {
        print_json(&report)?;
    } else {
        println!(
            "{} on {}: {} frames in {:.1} s, bus load {:.1}%{}",
            s.profile.robot.name,
            report.interface,
            report.frames,
            report.listen_s,
            report.bus_load * 100.0,
            if report.roborio {
                ", roboRIO PRESENT"
            } else {
                ""
            }
        );
        println!(
            "{:<20} {:>3}  {:<18} {:<10} {:<14} {:>6}  {:<9}",
            "ROLE", "ID", "DEVICE", "STATUS", "FIRMWARE", "HZ", "CONFIG"
        );
        for d in &report.devices {
            println!(
                "{:<20} {:>3}  {:<18} {:<10} {:<14} {:>6}  {:<9}{}",
                d.role.as_deref().unwrap_or("-"),
                d.id,
                d.kind,
                d.status.name(),
                d.firmware.as_deref().unwrap_or("-"),
                d.hz.map_or_else(|| "-".into(), |h| format!("{h:.0}")),
                match &d.config_drift {
                    Some(v) if v.is_empty() => "ok".to_string(),
                    Some(v) => format!("drift ({})", v.len()),
                    None => "-".to_string(),
                },
                match (&d.detail, d.status) {
                    (Some(x), st) if st != Status::Present => format!("  {x}"),
                    _ => String::new(),
                }
            );
        }
        // CANcoders read through CTRE's runtime: their own offset and direction vs the profile.
        for d in &report.devices {
            if let Some(c) = &d.cancoder {
                println!(
                    "{}: MagnetOffset {:+.4} rot ({}), offset_convention {}, SensorDirection {}, \
                     inversion applied by {}",
                    d.role.as_deref().unwrap_or("-"),
                    c.magnet_offset_rotations,
                    match (c.offset_agrees, c.expected_magnet_offset_rotations) {
                        (Some(true), _) => "agrees with the profile".to_string(),
                        (Some(false), Some(e)) => format!("DISAGREES: the profile expects {e:+.4}"),
                        _ => "nothing to check it against".to_string(),
                    },
                    c.offset_convention,
                    c.sensor_direction,
                    match c.inversion {
                        "both" => "BOTH (they cancel)",
                        "software" => "software (encoder_inverted)",
                        "device" => "the device (SensorDirection)",
                        _ => "neither",
                    }
                );
            }
        }
        // Talon FXs: the FRC lock (a locked Talon obeys only a Driver Station).
        for d in &report.devices {
            if let Some(l) = &d.frc_lock {
                println!(
                    "{}: FRC lock: {} (by {}): {}{}",
                    d.role.as_deref().unwrap_or("-"),
                    l.state,
                    l.by,
                    l.detail,
                    l.fix.map(|f| format!("\n  fix: {f}")).unwrap_or_default()
                );
            }
        }
        let all_present = report
            .devices
            .iter()
            .filter(|d| d.role.is_some())
            .all(|d| d.status == Status::Present);
        print_gyro(&report);
        if report.problems.is_empty() {
            println!("ok: every expected device is present");
        } else {
            if all_present {
                println!("every expected device is present");
            }
            println!("{} problem(s):", report.problems.len());
            for p in &report.problems {
                println!("  - {p}");
            }
        }
    }
    Ok(status(report.ok()))
}

/// The gyro through its heading source (the one drive and check read), one line.
fn print_gyro(report: &probe::ProbeReport) {
    for d in &report.devices {
        if let Some(g) = &d.gyro {
            println!(
                "gyro: {}: {}{}{}, {} samples, {} bad packets{}{}",
                g.source,
                g.state.name(),
                g.update_hz
                    .map_or_else(String::new, |h| format!(", {h:.0} Hz")),
                g.heading_deg
                    .map_or_else(String::new, |h| format!(", heading {h:+.1}°")),
                g.samples,
                g.bad_packets,
                g.mount_pose
                    .as_ref()
                    .map_or_else(String::new, |m| format!(", mount pose {m}")),
                if g.faults.is_empty() {
                    String::new()
                } else {
                    format!(", FAULTS {}", g.faults.join(", "))
                }
            );
        }
    }
}
