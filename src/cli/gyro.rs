//! `swerve gyro`: the gyro alone — live, or `--json` for scripts, or `--expect-turn` to check
//! its sign and size.

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use crate::input::{self, limits};
use std::time::Duration;

use anyhow::{Result, bail};
use clap::Args;

use super::common::{BusArgs, Session, print_json, status};
use crate::bringup::gyro::{self, GyroOptions, GyroReport};
use crate::devices::navx::driver::NavxConfig;

/// Watch the gyro while you turn the robot by hand: heading, rate, update rate, state.
///
/// Reads the profile's gyro through the same heading source `drive` and `check` use: a Kauai
/// Labs navX on USB serial (the profile's gyro.port, or found by its USB IDs 0483:5740), a
/// CTRE Pigeon 2 through CTRE's Phoenix 6 runtime, or a Redux Canandgyro on CAN. Nothing is
/// enabled and nothing moves. On a terminal it shows a dial (forward up, turning the robot
/// counter-clockwise seen from above turns the needle counter-clockwise) until q or Esc;
/// otherwise, or with --json, it watches for --duration seconds (default 5) and prints
/// {"schema":1,"kind":…,"samples":…,"rate_hz":…,"heading_deg":…,"min_deg":…,"max_deg":…,
/// "bad_packets":…,"status":…}. Headings are degrees, counter-clockwise positive, continuous,
/// with gyro.yaw_inverted applied.
///
/// --expect-turn 90 asks you to turn the robot a quarter turn counter-clockwise by hand and
/// hold it: the gyro must read about +90°. A turn read backwards (−90°) is the most common gyro
/// mistake and the report names the fix (gyro.yaw_inverted); a turn of the wrong size means
/// the gyro is not mounted flat (navX OmniMount, Pigeon 2 MountPose).
///
/// Exit 0: the gyro answered, fresh and calibrated (and the turn checked out); 1: it is stale,
/// calibrating, disconnected or missing, or the turn was wrong; 2: usage or profile errors.
#[derive(Debug, Clone, Args)]
#[command(after_help = "Examples:
  swerve gyro --profile robot.toml                       live dial; q to quit
  swerve gyro --profile robot.toml --expect-turn 90      turn it left a quarter turn by hand
  swerve gyro --profile robot.toml --json --duration 2
  swerve gyro --sim --expect-turn 90 --json              the simulated robot (turned for you)")]
pub struct GyroArgs {
    #[command(flatten)]
    pub bus: BusArgs,

    /// Seconds to watch [default: until q/Esc on a terminal, else 5; with --expect-turn, the
    /// most to wait for the turn: 30].
    #[arg(long, value_name = "SECS", value_parser = input::flag(&limits::RUN_DURATION_S))]
    pub duration: Option<f64>,

    /// Ask for a counter-clockwise turn of DEG degrees by hand (negative: clockwise) and check
    /// the gyro's sign and size.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true, value_parser = input::flag(&limits::GYRO_TURN_DEG))]
    pub expect_turn: Option<f64>,

    /// How far the measured turn may be from --expect-turn, degrees.
    #[arg(long, value_name = "DEG", default_value_t = gyro::DEFAULT_TURN_TOLERANCE_DEG, value_parser = input::flag(&limits::GYRO_TOLERANCE_DEG))]
    pub tolerance: f64,

    /// The navX's update rate to ask for, Hz (4–200; 100 and 200 are exact).
    #[arg(long, value_name = "HZ", default_value_t = 100, value_parser = input::flag_u8(&limits::NAVX_RATE_HZ))]
    pub navx_rate: u8,
}

fn print_text(r: &GyroReport) {
    let deg = |v: Option<f64>| v.map_or_else(|| "—".to_string(), |v| format!("{v:+.2}°"));
    println!(
        "gyro: {} — {} ({})",
        r.kind,
        r.status.name(),
        r.detail.as_deref().unwrap_or("fresh and calibrated")
    );
    println!("  source:     {}", r.source);
    println!(
        "  heading:    {} (range {} … {}), {} samples in {:.1} s, {}",
        deg(r.heading_deg),
        deg(r.min_deg),
        deg(r.max_deg),
        r.samples,
        r.duration_s,
        r.rate_hz
            .map_or_else(|| "rate —".to_string(), |h| format!("{h:.1} Hz"))
    );
    if r.bad_packets > 0 {
        println!("  bad packets: {}", r.bad_packets);
    }
    if let Some(t) = &r.expect_turn {
        if t.passed {
            println!(
                "  turn:       ok: {:+.0}° read {}",
                t.expected_deg,
                deg(t.measured_deg)
            );
        } else {
            println!(
                "  turn:       PROBLEM: {}",
                t.problem.as_deref().unwrap_or("-")
            );
        }
    }
}

/// Runs `swerve gyro`.
pub fn run(args: &GyroArgs) -> Result<u8> {
    if let Some(t) = args.expect_turn
        && !(t.is_finite() && t.abs() >= 30.0 && t.abs() <= 360.0)
    {
        bail!("--expect-turn {t}: a turn of 30 to 360 degrees (negative: clockwise)");
    }
    if !(args.tolerance.is_finite() && args.tolerance > 0.0 && args.tolerance < 90.0) {
        bail!("--tolerance {}: degrees in (0, 90)", args.tolerance);
    }
    if !(crate::devices::navx::MIN_RATE_HZ..=crate::devices::navx::MAX_RATE_HZ)
        .contains(&args.navx_rate)
    {
        bail!(
            "--navx-rate {}: the navX streams at 4–200 Hz",
            args.navx_rate
        );
    }
    let navx = NavxConfig {
        update_hz: args.navx_rate,
        ..NavxConfig::default()
    };
    let mut s = Session::open_with(&args.bus, navx, false)?;
    if s.profile.gyro.kind == crate::profile::GyroKind::None {
        bail!(
            "{}: the profile has no gyro (`[gyro] kind = \"none\"`): set its kind (navx, \
             pigeon2, canandgyro)",
            s.profile_name
        );
    }
    let interactive = s.output.interactive();
    let live = interactive && std::io::IsTerminal::is_terminal(&std::io::stdin());
    let duration = limits::RUN_DURATION_S
        .duration(args.duration.unwrap_or(match (args.expect_turn, live) {
            (Some(_), _) => 30.0,
            (None, true) => 86_400.0,
            (None, false) => 5.0,
        }))
        .map_err(|e| anyhow::anyhow!("--duration: {e}"))?;
    let opts = GyroOptions {
        duration,
        expect_turn_deg: args.expect_turn,
        tolerance_deg: args.tolerance,
    };
    let sim = s.sim.clone();
    // Under --sim, the person at the robot: half a second after being asked, turns it by the
    // expected amount over a second, then lets go.
    let mut turned = 0.0f64;
    let want = args.expect_turn.unwrap_or(0.0).to_radians();
    let mut person = move |since: Duration| {
        if let Some(sim) = &sim {
            let f = ((since.as_secs_f64() - 0.5) / 1.0).clamp(0.0, 1.0);
            let target = want * f;
            sim.lock().turn_robot_by_hand(target - turned);
            turned = target;
        }
    };
    let mut progress = s.progress();
    let title = format!("swerve gyro — {}", s.profile.robot.name);
    let report = crate::tui::procedures::observe(
        interactive,
        crate::tui::procedures::Procedure::Gyro,
        &title,
        &mut progress,
        |obs| s.with_rig(|rig| gyro::watch(rig, &opts, obs, &mut person)),
        |_, _| {},
    )??;
    if s.output.is_json() {
        print_json(&report)?;
    } else {
        print_text(&report);
    }
    Ok(status(report.ok()))
}
