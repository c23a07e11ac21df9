//! `swerve step`: spin-motor step responses.

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use std::path::PathBuf;

use crate::input::{self, limits};

use anyhow::{Result, bail};
use clap::Args;

use super::common::{BusArgs, CornerArgs, Session, print_json, status};
use crate::bringup::step::{self, StepOptions, Thresholds};

/// Step the spin motors and measure the response (moves: needs --arm).
///
/// Step each spin motor through a sequence of module angles with the drive motors at zero,
/// and measure the response against the absolute encoder: rise time, overshoot, settling and
/// final error; the direction (an inverted spin motor or encoder), the ratio (motor rotations
/// per module rotation against the profile) and relative/absolute agreement.
///
/// First the motor controllers are configured from the profile and verified (as swerve
/// configure does, not persisted; --no-configure skips it), then the spin controllers are
/// seeded from a fresh absolute-encoder reading (never a stale one from before the devices
/// booted). THE WHEELS TURN: robot on blocks, hands clear, and
/// pass --arm. Ctrl-C stops at once (neutral setpoints, heartbeat off).
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Examples:\n  swerve step --profile robot.toml --arm\n  swerve step --corner front_left --sequence -45,45,0 --profile robot.toml --arm\n  swerve step --sim --arm --json"
)]
pub struct StepArgs {
    #[command(flatten)]
    pub corners: CornerArgs,

    #[command(flatten)]
    pub bus: BusArgs,

    /// Module angles to step to, degrees, comma-separated (negative ones as written:
    /// --sequence -90,90).
    #[arg(
        long,
        value_name = "DEG,...",
        value_delimiter = ',',
        allow_hyphen_values = true,
        default_value = "0,90,-90,179,-179,0",
        value_parser = input::flag(&limits::STEP_ANGLE_DEG)
    )]
    pub sequence: Vec<f64>,

    /// Seconds to watch each step.
    #[arg(long, value_name = "SECS", default_value_t = 1.0, value_parser = input::flag(&limits::STEP_TIME_S))]
    pub step_time: f64,

    /// Largest final error that passes, degrees.
    #[arg(long, value_name = "DEG", default_value_t = Thresholds::default().final_error_deg, value_parser = input::flag(&limits::STEP_MAX_ERROR_DEG))]
    pub max_error: f64,

    /// Longest settling time that passes, seconds.
    #[arg(long, value_name = "SECS", default_value_t = Thresholds::default().settling_s, value_parser = input::flag(&limits::STEP_MAX_SETTLING_S))]
    pub max_settling: f64,

    /// Allow the wheels to move.
    #[arg(long)]
    pub arm: bool,
    /// Also write the step responses as a WPILib .wpilog (AdvantageScope: per-corner angles
    /// and setpoints, Swerve/ModuleStates arrays).
    #[arg(long, value_name = "FILE")]
    pub wpilog: Option<std::path::PathBuf>,
    /// Don't configure the motor controllers first: for a team whose robot code manages their
    /// configuration. The robot then moves on whatever the controllers hold (see swerve
    /// configure --dry-run), and the report says so.
    #[arg(long)]
    pub no_configure: bool,

    /// Also write a self-contained HTML report to FILE: each module's step response as a plot
    /// (target, absolute and relative angle, the settling band) and the results.
    #[arg(long, value_name = "FILE.html")]
    pub report: Option<PathBuf>,
}

/// What the step table's columns mean, printed under it.
pub const STEP_LEGEND: &str = "\
TARGET     the module angle asked for.
COMMANDED  where the wheel was steered: a target more than 90° from the wheel is reached by
           pointing it the opposite way and driving backwards (the seed's Step 3), so -90° may be
           commanded as 90°, with TURN 0° when the wheel already points there.
TURN       how far the wheel turned to get there, degrees.
RISE       time from 10% to 90% of TURN; OVERSHOOT past the commanded angle, % of TURN
           (both \"-\" for a turn too small to time).
SETTLING   time until it stayed near the commanded angle (0 ms: it was already there).
ERROR      final error against the absolute encoder; FAIL past --max-error or --max-settling.
";

pub fn run(args: &StepArgs) -> Result<u8> {
    if !args.arm {
        bail!("step turns the wheels: put the robot on blocks, stand clear, and pass --arm");
    }
    let mut s = Session::open_moving(&args.bus, "step")?;
    let mut progress = s.progress();
    let opts = StepOptions {
        corners: args.corners.corners(),
        sequence: args.sequence.clone(),
        step_time: limits::STEP_TIME_S
            .duration(args.step_time)
            .map_err(|e| anyhow::anyhow!("--step-time: {e}"))?,
        thresholds: Thresholds {
            final_error_deg: args.max_error,
            settling_s: args.max_settling,
            ..Thresholds::default()
        },
        arm: args.arm,
        no_configure: args.no_configure,
    };
    let interactive = s.output.interactive();
    let mut motion_log = crate::bringup::wpilog::MotionLog::new("step");
    let title = format!("swerve step — {}", s.profile.robot.name);
    let mut traces = std::collections::BTreeMap::new();
    // The live response plot on a terminal (its Ctrl-C, Space, Esc and q set the session's stop
    // flag: raw mode makes Ctrl-C a key, not SIGINT); progress lines otherwise.
    let report = crate::tui::procedures::observe(
        interactive,
        crate::tui::procedures::Procedure::Step,
        &title,
        &mut progress,
        |obs| {
            let mut rec = super::report::Recorder::new(obs);
            let mut tee = crate::bringup::wpilog::Tee {
                inner: &mut rec,
                log: &mut motion_log,
            };
            let r = s.with_rig(|rig| step::step(rig, &opts, &mut tee));
            traces = std::mem::take(&mut rec.traces);
            r
        },
        |_, _| {},
    )??;
    if let Some(path) = &args.wpilog {
        super::characterize::write_file(path, motion_log.finish().bytes())?;
    }
    if let Some(path) = &args.report {
        super::report::write(
            path,
            &super::report::step_html(&s.profile, &report, &traces),
        )?;
    }
    if s.output.is_json() {
        print_json(&report)?;
    } else {
        for c in &report.corners {
            println!(
                "{} ({}): {}  seeded at {:.1}°, ratio {} (profile {:.2}), direction {}",
                c.corner,
                c.module,
                if c.passed { "PASS" } else { "FAIL" },
                c.seed_deg,
                c.measured_ratio
                    .map_or_else(|| "-".into(), |r| format!("{r:.2}")),
                c.profile_ratio,
                match c.direction_ok {
                    Some(true) => "ok",
                    Some(false) => "WRONG",
                    None => "-",
                }
            );
            println!(
                "  {:>7} {:>9} {:>7} {:>8} {:>9} {:>9} {:>9}",
                "TARGET", "COMMANDED", "TURN", "RISE", "OVERSHOOT", "SETTLING", "ERROR"
            );
            for st in &c.steps {
                println!(
                    "  {:>6.0}° {:>8.1}° {:>6.1}° {:>8} {:>9} {:>9} {:>+8.2}°{}",
                    st.target_deg,
                    st.commanded_deg,
                    st.turn_deg,
                    st.rise_time_s
                        .map_or_else(|| "-".into(), |t| format!("{:.0} ms", t * 1000.0)),
                    st.overshoot_pct
                        .map_or_else(|| "-".into(), |o| format!("{o:.0}%")),
                    st.settling_time_s
                        .map_or_else(|| "never".into(), |t| format!("{:.0} ms", t * 1000.0)),
                    st.final_error_deg,
                    if st.passed { "" } else { "  FAIL" }
                );
            }
            for p in &c.problems {
                println!("  problem: {p}");
            }
        }
        print!("{STEP_LEGEND}");
    }
    Ok(status(report.ok()))
}
