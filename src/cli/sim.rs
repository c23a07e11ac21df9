//! `swerve sim -i IFACE [--profile P] [--scenario S]`: play a simulated robot on a CAN interface.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use anyhow::{Context, Result, anyhow};
use clap::Args;

use super::EXIT_OK;
use crate::can::Bus;
use crate::can::socketcan::SocketCanBus;
use crate::sim::spark::SparkEvent;
use crate::sim::{SetupError, SimEvent, SimHandle, SimRobot, build, run_realtime};

/// The long help of `swerve sim --help`.
pub const LONG_ABOUT: &str = r#"Play a simulated robot on a CAN interface until Ctrl-C (or SIGTERM), printing what it does:
devices coming up, the heartbeat going fresh or stale, setpoints received.

Every SPARK answers as REV's firmware 25+ does (status frames, parameters, firmware
version, identify; outputs only while a heartbeat is fresh), its NEO turns the module, and
the chassis moves. Redux Canandmag/Canandgyro are on the wire. A navX speaks its real USB
serial protocol on a pseudo-terminal with --navx-pty PATH (a symlink to the pty, for the
profile's `[gyro] port = PATH`). CTRE CANcoders have no public CAN protocol, so another process
cannot read them from this simulator (use `--sim` on the other commands for an in-process
robot with all of them).

Examples:
  swerve sim -i vcan0                               ./swerve.toml's robot, else the seed robot
  swerve sim -i vcan0 --profile robot.toml --scenario tests/scenarios/inverted_spin.toml
  swerve sim -i vcan0 --duration 30 --json          stop after 30 s; JSON lines
  swerve sim -i vcan0 --wheels-forward              wheels lined up, ready for `swerve offsets`
  swerve sim -i vcan0 --navx-pty /tmp/navx          the navX on a pty: [gyro] port = "/tmp/navx"

A scenario file sets `seed`, `[true_offset_rotations]` per corner, `[wiring.CORNER]` (drive_id,
spin_id, encoder_id: the IDs physically there, whatever the profile says) and `[[fault]]`
entries: missing, duplicate, inverted_spin, inverted_drive, inverted_encoder, swapped_corners,
swapped_ids, swapped_encoders, wrong_steer_ratio (ratio), offset_180, frozen_encoder,
noisy_encoder (sigma_deg), slipping_magnet (drift_deg_per_s), roborio_present (after_ms),
bus_silent_after_ms (ms), legacy_firmware, navx_unplugged (after_ms), navx_calibrating (ms),
navx_corrupt (fraction); each names its `device` ("spark:7", "encoder:front_left", "gyro") or
`corners`. See tests/scenarios/ for one of each."#;

/// Arguments of `swerve sim`.
#[derive(Debug, Args)]
pub struct SimArgs {
    /// CAN interface to play the robot on (`vcan0`, `can0`).
    #[arg(
        short = 'i',
        long = "iface",
        alias = "interface",
        env = "SWERVE_IFACE",
        value_name = "IFACE",
        value_parser = super::common::iface_name
    )]
    pub interface: String,

    /// Robot profile (TOML) to simulate [default: ./swerve.toml if it exists, else the seed
    /// robot (team 6831's 2022 MK4)].
    #[arg(long, env = "SWERVE_PROFILE", value_name = "PATH", value_parser = super::common::profile_path)]
    pub profile: Option<PathBuf>,

    /// Scenario file: offsets, noise seed and faults (see above).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,

    /// Stop after this many seconds instead of waiting for Ctrl-C.
    #[arg(long, value_name = "SECONDS", value_parser = parse_duration, allow_hyphen_values = true)]
    pub duration: Option<Duration>,

    /// Start with every wheel facing forward, as a person lines them up before `swerve offsets`
    /// (otherwise each module starts at a seeded random angle, as a robot left anyhow).
    #[arg(long)]
    pub wheels_forward: bool,

    /// Print one JSON object per event (`{"t_s":…,"event":…,"message":…}`) instead of text.
    #[arg(long)]
    pub json: bool,

    /// Print devices, heartbeat changes and faults, but not setpoints and parameter writes.
    #[arg(short, long)]
    pub quiet: bool,

    /// Play the robot's navX on a pseudo-terminal, linked at PATH (an existing symlink there is
    /// replaced); point the profile's `[gyro] port` at PATH to read it.
    #[arg(long, value_name = "PATH")]
    pub navx_pty: Option<PathBuf>,
}

/// Links `path` to `target`, replacing a symlink already there (never a file).
fn link_pty(path: &std::path::Path, target: &std::path::Path) -> Result<()> {
    match std::fs::symlink_metadata(path) {
        Ok(m) if m.file_type().is_symlink() => std::fs::remove_file(path)
            .with_context(|| format!("cannot replace the old link {}", path.display()))?,
        Ok(_) => anyhow::bail!(
            "--navx-pty {}: something that is not a symlink is there; give another path",
            path.display()
        ),
        Err(_) => {}
    }
    std::os::unix::fs::symlink(target, path)
        .with_context(|| format!("--navx-pty: cannot create the link {}", path.display()))
}

fn parse_duration(s: &str) -> Result<Duration, String> {
    let l = &crate::input::limits::RUN_DURATION_S;
    l.parse(s).and_then(|v| l.duration(v))
}

/// Loads what to simulate: the profile's robot (or the seed robot) with the scenario.
fn load(args: &SimArgs) -> Result<(SimRobot, String, Vec<String>)> {
    // The one profile rule (`common::choose_profile`); `swerve sim` is a simulated robot, so
    // without any profile it plays the seed robot.
    let choice = super::common::choose_profile(args.profile.as_deref(), true)?;
    super::common::announce_profile(&choice);
    let path = choice.path().map(Path::to_path_buf);
    let loaded = match &path {
        Some(p) => {
            let l = crate::profile::load(p).map_err(|e| super::common::load_error(p, &e))?;
            super::common::show_warnings(p, &l.report, false);
            Some(l)
        }
        None => None,
    };
    let name = match &loaded {
        Some(l) => format!("{} (profile {})", l.profile.robot.name, l.path.display()),
        None => {
            "the seed robot (team 6831's 2022 MK4; no profile given, no ./swerve.toml)".to_string()
        }
    };
    let (robot, warnings) = build(
        loaded.as_ref().map(|l| &l.profile),
        args.scenario.as_deref(),
        Duration::ZERO,
    )
    .map_err(|e| match (&e, &path) {
        (SetupError::Unsupported(_), Some(p)) => anyhow!("{}: {e}", p.display()),
        _ => anyhow!("{e}"),
    })?;
    Ok((robot, name, warnings))
}

fn kind(e: &SimEvent) -> &'static str {
    match e {
        SimEvent::DeviceUp(_) => "device_up",
        SimEvent::OutputsEnabled(_) => "outputs_enabled",
        SimEvent::Spark(_, SparkEvent::Setpoint(_)) => "setpoint",
        SimEvent::Spark(_, _) => "spark",
        SimEvent::RoborioAppeared => "roborio_present",
        SimEvent::Silent(_) => "silent",
        SimEvent::CancoderConfigured { .. } => "cancoder_configured",
        SimEvent::Stalled(_) => "stalled",
    }
}

/// Machine-readable fields of an event, added to its JSON object.
fn details(e: &SimEvent, v: &mut serde_json::Value) {
    use serde_json::json;
    let extra = match e {
        SimEvent::OutputsEnabled(ids) => json!({ "enabled_sparks": ids }),
        SimEvent::Spark(id, se) => {
            let mut m = json!({ "device": format!("spark:{id}") });
            match se {
                SparkEvent::Setpoint(sp) => {
                    m["control"] = json!(sp.control.name());
                    m["value"] = json!(sp.value);
                    m["pid_slot"] = json!(sp.slot);
                    m["arbitrary_feedforward"] = json!(sp.arb_ff);
                }
                SparkEvent::ParameterWritten { param, result } => {
                    m["parameter"] = json!(param);
                    m["result"] = json!(result);
                }
                SparkEvent::StatusesEnabled(bits) => m["enabled_statuses"] = json!(bits),
                SparkEvent::CanIdChanged { from, to } => {
                    m["from"] = json!(from);
                    m["to"] = json!(to);
                }
                _ => {}
            }
            m
        }
        SimEvent::CancoderConfigured {
            id,
            offset_rotations,
        } => {
            json!({ "device": format!("cancoder:{id}"), "magnet_offset_rotations": offset_rotations })
        }
        SimEvent::Stalled(lag) => json!({ "lag_ms": lag.as_millis() }),
        _ => return,
    };
    if let (Some(obj), serde_json::Value::Object(extra)) = (v.as_object_mut(), extra) {
        obj.extend(extra);
    }
}

/// Setpoints arrive every control cycle: print one per SPARK per this interval (and always
/// when the control type changes).
const SETPOINT_PRINT_INTERVAL: Duration = Duration::from_millis(500);

/// Turns simulator events into output lines: text or JSON, setpoints rate-limited per SPARK,
/// setpoints and parameter writes left out when quiet.
struct EventPrinter {
    json: bool,
    quiet: bool,
    last_setpoint: HashMap<u8, (Duration, &'static str)>,
}

impl EventPrinter {
    fn new(json: bool, quiet: bool) -> Self {
        Self {
            json,
            quiet,
            last_setpoint: HashMap::new(),
        }
    }

    /// The line to print for `e` at `t`, or `None` to say nothing.
    fn line(&mut self, t: Duration, e: &SimEvent) -> Option<String> {
        match e {
            SimEvent::Spark(id, SparkEvent::Setpoint(sp)) => {
                if self.quiet {
                    return None;
                }
                let name = sp.control.name();
                if let Some((at, control)) = self.last_setpoint.get(id)
                    && *control == name
                    && t.saturating_sub(*at) < SETPOINT_PRINT_INTERVAL
                {
                    return None;
                }
                self.last_setpoint.insert(*id, (t, name));
            }
            SimEvent::Spark(_, SparkEvent::ParameterWritten { .. }) if self.quiet => return None,
            _ => {}
        }
        Some(if self.json {
            let mut v = serde_json::json!({
                "t_s": t.as_secs_f64(),
                "event": kind(e),
                "message": e.to_string(),
            });
            details(e, &mut v);
            v.to_string()
        } else {
            format!("{:9.3}s  {e}", t.as_secs_f64())
        })
    }
}

pub fn run(args: &SimArgs) -> Result<u8> {
    let (mut robot, name, warnings) = load(args)?;
    if args.wheels_forward {
        robot.align_wheels_forward_by_hand();
    }
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let mut bus = SocketCanBus::open(&args.interface)
        .with_context(|| format!("cannot play the simulated robot on `{}`", args.interface))?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst))
            .context("cannot install the Ctrl-C/SIGTERM handler")?;
    }
    let scenario = robot.scenario().source.clone();
    let description = robot.scenario().description.clone();
    let handle = SimHandle::new(robot);
    if !args.json {
        let scenario = if args.scenario.is_some() {
            format!(
                "scenario {scenario}{}",
                description.map(|d| format!(": {d}")).unwrap_or_default()
            )
        } else {
            "no scenario: a healthy robot".to_string()
        };
        let wheels = if args.wheels_forward {
            "; wheels lined up forward"
        } else {
            ""
        };
        println!(
            "swerve sim: playing {name} on {} ({scenario}{wheels}); Ctrl-C to stop",
            bus.name()
        );
    }
    let navx_thread = match &args.navx_pty {
        Some(path) => Some(start_navx_pty(&handle, path, &stop)?),
        None => None,
    };
    let end = args.duration.map(|d| bus.now() + d);
    let mut printer = EventPrinter::new(args.json, args.quiet);
    let mut print = |t: Duration, e: &SimEvent| {
        if let Some(line) = printer.line(t, e) {
            println!("{line}");
        }
    };
    let result = run_realtime(&handle, &mut bus, &stop, end, &mut print);
    stop.store(true, Ordering::SeqCst);
    if let Some((t, path)) = navx_thread {
        let served = t.join();
        // The link goes with the simulator (it may already be gone: unplugged).
        let _ = std::fs::remove_file(&path);
        match served {
            Ok(Err(e)) => eprintln!("warning: the simulated navX's pty failed: {e}"),
            Err(_) => eprintln!("warning: the simulated navX's thread crashed"),
            Ok(Ok(())) => {}
        }
    }
    result.with_context(|| format!("the simulated robot lost `{}`", args.interface))?;
    if !args.json {
        let t = handle.lock().now();
        println!("swerve sim: stopped after {:.1} s", t.as_secs_f64());
    }
    Ok(EXIT_OK)
}

type NavxThread = (
    std::thread::JoinHandle<std::result::Result<(), crate::serial::SerialError>>,
    PathBuf,
);

/// Gives the robot's navX a pty linked at `path` and serves it in a thread until `stop`.
fn start_navx_pty(
    handle: &SimHandle,
    path: &std::path::Path,
    stop: &Arc<AtomicBool>,
) -> Result<NavxThread> {
    if !handle.lock().has_navx() {
        anyhow::bail!(
            "--navx-pty: the simulated robot has no navX (the profile's gyro is not `kind = \"navx\"`, \
             or the scenario makes it missing)"
        );
    }
    let pair = crate::serial::pty::PtyPair::open().map_err(|e| anyhow!("--navx-pty: {e}"))?;
    link_pty(path, pair.slave_path())?;
    handle.lock().note(SimEvent::DeviceUp(format!(
        "navx (USB serial) on {} → {}",
        path.display(),
        pair.slave_path().display()
    )));
    let waker = handle
        .navx_waker()
        .map_err(|e| anyhow!("--navx-pty: {e}"))?;
    let (h, stop, link) = (handle.clone(), Arc::clone(stop), path.to_path_buf());
    let thread = std::thread::Builder::new()
        .name("swerve-sim-navx".into())
        .spawn(move || {
            let r = crate::sim::navx::serve_pty(pair, &stop, &waker, |f| {
                let mut robot = h.lock();
                robot.with_navx(|d, now, heading| f(d, now, heading));
            });
            if r.is_ok() && !stop.load(Ordering::SeqCst) {
                // Unplugged (scenario): the port disappears.
                let _ = std::fs::remove_file(&link);
                h.lock().note(SimEvent::Silent(format!(
                    "navx (unplugged: {} removed)",
                    link.display()
                )));
            }
            r
        })
        .context("cannot start the navX's thread")?;
    Ok((thread, path.to_path_buf()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::spark::{ControlType, Setpoint};

    fn sp(control: ControlType, value: f64) -> SimEvent {
        SimEvent::Spark(
            3,
            SparkEvent::Setpoint(Setpoint {
                control,
                value,
                arb_ff: 0.0,
                arb_ff_is_duty: false,
                slot: 0,
            }),
        )
    }

    #[test]
    fn setpoints_are_rate_limited_per_spark_but_mode_changes_always_print() {
        let mut p = EventPrinter::new(false, false);
        let ms = Duration::from_millis;
        assert!(p.line(ms(0), &sp(ControlType::Position, 1.0)).is_some());
        assert!(p.line(ms(20), &sp(ControlType::Position, 1.1)).is_none());
        assert!(
            p.line(ms(40), &sp(ControlType::Velocity, 5.0)).is_some(),
            "mode change"
        );
        assert!(
            p.line(ms(540), &sp(ControlType::Velocity, 6.0)).is_some(),
            "after 500 ms"
        );
        let other = SimEvent::Spark(
            4,
            SparkEvent::Setpoint(Setpoint {
                control: ControlType::Velocity,
                value: 1.0,
                arb_ff: 0.0,
                arb_ff_is_duty: false,
                slot: 0,
            }),
        );
        assert!(p.line(ms(541), &other).is_some(), "another SPARK");
        let line = p.line(ms(1500), &SimEvent::OutputsEnabled(vec![]));
        assert_eq!(
            line.as_deref(),
            Some("    1.500s  heartbeat stale: all SPARK outputs neutral")
        );
    }

    #[test]
    fn quiet_drops_setpoints_and_parameter_writes_json_is_one_object_per_line() {
        let mut p = EventPrinter::new(true, true);
        assert!(
            p.line(Duration::ZERO, &sp(ControlType::DutyCycle, 0.1))
                .is_none()
        );
        let w = SimEvent::Spark(
            3,
            SparkEvent::ParameterWritten {
                param: 6,
                result: 0,
            },
        );
        assert!(p.line(Duration::ZERO, &w).is_none());
        let line = p
            .line(Duration::from_millis(250), &SimEvent::RoborioAppeared)
            .unwrap();
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["event"], "roborio_present");
        assert_eq!(v["t_s"], 0.25);
        assert!(v["message"].as_str().unwrap().contains("0x01011840"));
        assert!(!line.contains('\n'));
        let mut p = EventPrinter::new(true, false);
        let line = p
            .line(Duration::ZERO, &sp(ControlType::Position, 2.5))
            .unwrap();
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(
            (v["event"].as_str(), v["device"].as_str()),
            (Some("setpoint"), Some("spark:3"))
        );
        assert_eq!(
            (v["control"].as_str(), v["value"].as_f64()),
            (Some("position"), Some(2.5))
        );
        let line = p
            .line(Duration::ZERO, &SimEvent::OutputsEnabled(vec![1, 2]))
            .unwrap();
        let v: serde_json::Value = serde_json::from_str(&line).unwrap();
        assert_eq!(v["enabled_sparks"], serde_json::json!([1, 2]));
    }
}
