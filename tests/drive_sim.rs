//! The drive loop end to end on the in-process simulated robot (manual clock, no sleeping):
//! the safety model (disarmed start, arm, e-stop, stall, roboRIO, input silence and loss,
//! signals, panic, neutral on exit, never 0x01011840) and odometry against the simulator's truth.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::time::Duration;

use swerve_bringup::bringup::Quiet;
use swerve_bringup::bringup::drive::{
    DriveConfig, DriveLoop, DriveReport, DriveSnapshot, INPUT_TIMEOUT, Operator, OperatorSource,
    Script,
};
use swerve_bringup::bringup::heading::{self, NavxHeading};
use swerve_bringup::bringup::rig::Rig;
use swerve_bringup::bringup::safety::{ArmGuard, ArmState, DisarmReason, StopFlag};
use swerve_bringup::can::{Bus, Frame, MemBus};
use swerve_bringup::cli::common::sim_spec;
use swerve_bringup::devices::navx::driver::NavxConfig;
use swerve_bringup::devices::rev::{self, SetpointKind, SparkMessage};
use swerve_bringup::devices::roborio;
use swerve_bringup::profile::{self, Profile};
use swerve_bringup::sim::{self, InProcessSim, Scenario};
use swerve_bringup::swerve::DriverInput;

fn seed_profile() -> Profile {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    profile::load(&root.join("profiles/a05annex-mk4-2022.toml"))
        .unwrap()
        .profile
}

fn robot(p: &Profile, scenario: &str) -> InProcessSim {
    let sc = Scenario::parse("test.toml", scenario).unwrap();
    sim::in_process(sim_spec(p).unwrap(), &sc).unwrap()
}

struct Run {
    report: DriveReport,
    snaps: Vec<DriveSnapshot>,
    frames: Vec<Frame>,
    truth: sim::Truth,
}

fn drain(spy: &mut MemBus) -> Vec<Frame> {
    let mut v = Vec::new();
    while let Ok(Some(f)) = spy.recv(Duration::ZERO) {
        v.push(f);
    }
    v
}

/// Runs the loop on the sim for `cfg.duration` with `source`; `spy` sees every frame.
fn run_with(
    p: &Profile,
    s: &mut InProcessSim,
    cfg: DriveConfig,
    stop: StopFlag,
    source: &mut dyn OperatorSource,
) -> (DriveReport, Vec<DriveSnapshot>) {
    let mut cc = s.sim.cancoders();
    // The simulated navX on its pty, read as a real one is.
    let navx = s.navx.as_ref().map(|port| {
        NavxHeading::new(
            NavxConfig::default(),
            port.make_opener(),
            "sim navX",
            s.clock.now(),
        )
    });
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(p), stop);
    let mut rig = Rig::new(guard, p, Some(&mut cc));
    if let Some(h) = navx {
        rig = rig.with_heading(h);
    }
    let mut dl = DriveLoop::new(p, cfg).unwrap();
    let mut snaps = Vec::new();
    let report = dl
        .run(&mut rig, source, &mut Quiet, &mut |s| snaps.push(s.clone()))
        .unwrap();
    (report, snaps)
}

fn run_script(p: &Profile, scenario: &str, script: &str, secs: f64) -> Run {
    let mut s = robot(p, scenario);
    let mut spy = s.hub.endpoint_with_capacity("spy", 1_000_000);
    let mut src = Script::parse(script, "test-script").unwrap();
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs_f64(secs)),
        ..DriveConfig::default()
    };
    let (report, snaps) = run_with(p, &mut s, cfg, StopFlag::new(), &mut src);
    let frames = drain(&mut spy);
    let truth = s.sim.truth();
    Run {
        report,
        snaps,
        frames,
        truth,
    }
}

fn heartbeat_mask(f: &Frame) -> Option<u64> {
    match rev::decode(f).ok()?.message {
        SparkMessage::SecondaryHeartbeat { enabled_sparks } => Some(enabled_sparks),
        _ => None,
    }
}

fn enabling_heartbeats(frames: &[Frame]) -> usize {
    frames
        .iter()
        .filter(|f| heartbeat_mask(f).is_some_and(|m| m != 0))
        .count()
}

fn motion_setpoints(frames: &[Frame]) -> usize {
    frames
        .iter()
        .filter(|f| {
            matches!(rev::decode(f).map(|d| d.message),
                Ok(SparkMessage::Setpoint(sp)) if sp.kind != SetpointKind::DutyCycle)
        })
        .count()
}

/// The last frames sent are neutral: duty 0 to every SPARK and a zero heartbeat.
fn ends_neutral(p: &Profile, frames: &[Frame]) {
    let last_hb = frames.iter().rev().find_map(heartbeat_mask);
    assert_eq!(last_hb, Some(0), "the last heartbeat disables every SPARK");
    let mut neutral: Vec<u8> = frames
        .iter()
        .rev()
        .take(20)
        .filter_map(|f| match rev::decode(f).ok()? {
            rev::SparkFrame {
                device,
                message: SparkMessage::Setpoint(sp),
            } if sp.kind == SetpointKind::DutyCycle && sp.value == 0.0 => Some(device),
            _ => None,
        })
        .collect();
    neutral.sort_unstable();
    neutral.dedup();
    let mut want = Rig::profile_sparks(p);
    want.sort_unstable();
    assert_eq!(neutral, want, "neutral duty to every SPARK at the end");
}

fn no_roborio_heartbeat_sent(frames: &[Frame]) {
    assert!(
        frames.iter().all(|f| !roborio::is_heartbeat_frame(f)),
        "the tool must never transmit 0x01011840"
    );
}

const FORWARD: &str = "0 arm\n0.3 drive 0.8 0 0\n";

#[test]
fn starts_disarmed_and_nothing_moves_without_arming() {
    let p = seed_profile();
    let r = run_script(&p, "seed = 1", "0 drive 1 0 0\n", 1.5);
    assert_eq!(
        enabling_heartbeats(&r.frames),
        0,
        "no heartbeat while disarmed"
    );
    assert_eq!(motion_setpoints(&r.frames), 0, "no setpoint while disarmed");
    assert!(r.truth.pose.x.abs() < 1e-6 && r.truth.pose.y.abs() < 1e-6);
    assert_eq!(r.report.arms, 0);
    assert!(
        r.snaps
            .iter()
            .all(|s| s.state == ArmState::Disarmed(DisarmReason::NotArmed))
    );
    no_roborio_heartbeat_sent(&r.frames);
}

#[test]
fn armed_drive_forward_moves_the_robot_and_odometry_follows_the_truth() {
    let p = seed_profile();
    let script = "0 arm\n0.3 drive 0.8 0 0\n2.0 drive 0 0.6 0.4\n3.5 stop\n";
    let r = run_script(&p, "seed = 1", script, 4.5);
    assert_eq!(r.report.arms, 1);
    assert!(r.report.fault.is_none(), "{:?}", r.report.events);
    // Driving forward at 0.8 stick for 1.7 s: more than half a metre forward.
    assert!(r.truth.pose.x > 0.5, "truth {:?}", r.truth.pose);
    let odo = r.report.pose.expect("a valid pose");
    let truth = &r.truth.pose;
    let err = (odo[0] - truth.x).hypot(odo[1] - truth.y);
    assert!(err < 0.05, "odometry {odo:?} vs truth {truth:?}");
    let dh = (odo[2] - truth.heading).sin().abs().asin().to_degrees();
    assert!(dh < 2.0, "heading: odometry {odo:?} vs truth {truth:?}");
    // At 50 Hz: period 20 ms, and the simulated bus never makes the loop late.
    assert!((r.report.timing.mean_period_ms - 20.0).abs() < 0.5);
    assert_eq!(r.report.timing.overruns, 0);
    assert!(r.report.bus_load_max > 0.05 && r.report.bus_load_max < 0.9);
    assert!(enabling_heartbeats(&r.frames) > 150);
    ends_neutral(&p, &r.frames);
    no_roborio_heartbeat_sent(&r.frames);
}

#[test]
fn field_relative_drives_in_field_axes_after_turning() {
    let p = seed_profile();
    // Turn about 90° in place, then push "forward" field-relative: the robot must go +x on the
    // field although it faces +y.
    let script = "0 arm\n0.3 drive 0 0 0.6\n";
    let mut s = robot(&p, "seed = 2");
    let mut src = Script::parse(script, "s").unwrap();
    let sim = s.sim.clone();
    let mut turned = false;
    let mut source = move |now: Duration| {
        let mut ops = src.poll(now);
        if !turned && sim.truth().pose.heading > std::f64::consts::FRAC_PI_2 {
            turned = true;
        }
        if turned {
            ops.retain(|o| !matches!(o, Operator::Sticks(_)));
            ops.push(Operator::Sticks(DriverInput {
                forward: 0.6,
                left: 0.0,
                rotate_ccw: 0.0,
            }));
        }
        ops
    };
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(5)),
        ..DriveConfig::default()
    };
    let before = s.sim.truth().pose;
    let (report, _) = run_with(&p, &mut s, cfg, StopFlag::new(), &mut source);
    let t = s.sim.truth();
    assert!(report.fault.is_none(), "{:?}", report.events);
    assert!(
        t.pose.heading > 1.3,
        "robot turned left: {}",
        t.pose.heading
    );
    let (dx, dy) = (t.pose.x - before.x, t.pose.y - before.y);
    assert!(dx > 0.4, "field +x: moved ({dx:.2}, {dy:.2})");
    assert!(
        dy.abs() < 0.35 * dx,
        "mostly along field x: ({dx:.2}, {dy:.2})"
    );
}

#[test]
fn estop_is_latched_sends_neutral_and_broadcast_disable() {
    let p = seed_profile();
    let script = format!("{FORWARD}1.0 estop\n1.5 arm\n1.6 drive 1 0 0\n");
    let r = run_script(&p, "seed = 3", &script, 2.5);
    assert!(r.report.estop);
    assert_eq!(r.report.arms, 1);
    assert_eq!(
        r.report.refused_arms, 1,
        "arming after an e-stop is refused"
    );
    assert_eq!(r.report.disarm_reason, Some(DisarmReason::EStop));
    let first = r.snaps.iter().position(|s| s.estop).expect("e-stop seen");
    assert!(r.snaps[first - 1].state.is_armed(), "it was driving");
    let after = &r.snaps[first..];
    assert!(after.len() > 40, "{}", after.len());
    assert!(after.iter().all(|s| !s.state.is_armed() && s.estop));
    // Everything after the e-stop frame: no enabling heartbeat, no motion setpoint.
    let i = r
        .frames
        .iter()
        .position(|f| f.id() == 0 && f.is_extended() && f.is_empty())
        .expect("FRC broadcast Disable sent");
    assert_eq!(enabling_heartbeats(&r.frames[i..]), 0);
    assert_eq!(motion_setpoints(&r.frames[i..]), 0);
    // The robot stops: wheels at rest at the end.
    assert!(r.truth.speeds.vx.abs() < 0.05, "{:?}", r.truth.speeds);
    ends_neutral(&p, &r.frames);
}

#[test]
fn a_stalled_loop_disarms_itself() {
    let p = seed_profile();
    let mut s = robot(&p, "seed = 4");
    let mut spy = s.hub.endpoint_with_capacity("spy", 1_000_000);
    let clock = s.clock.clone();
    let mut script = Script::parse(FORWARD, "s").unwrap();
    let mut stalled = false;
    let mut source = move |now: Duration| {
        // At 1 s the loop body hangs for 80 ms (the clock moves on without the loop).
        if !stalled && now >= Duration::from_secs(1) {
            stalled = true;
            clock.advance(Duration::from_millis(80));
        }
        script.poll(now)
    };
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(2)),
        ..DriveConfig::default()
    };
    let (report, snaps) = run_with(&p, &mut s, cfg, StopFlag::new(), &mut source);
    assert_eq!(
        report.fault,
        Some(DisarmReason::Stalled),
        "{:?}",
        report.events
    );
    assert!(report.timing.max_period_ms > 60.0);
    let last = snaps.last().unwrap();
    assert_eq!(last.state, ArmState::Disarmed(DisarmReason::Stalled));
    let frames = drain(&mut spy);
    ends_neutral(&p, &frames);
}

#[test]
fn late_wakeups_skip_missed_periods_instead_of_bursting() {
    let p = seed_profile();
    let mut s = robot(&p, "seed = 5");
    let clock = s.clock.clone();
    let mut n = 0u32;
    let mut source = move |_now: Duration| {
        n += 1;
        if n == 20 {
            // A 50 ms hiccup while disarmed: two and a half periods lost.
            clock.advance(Duration::from_millis(50));
        }
        Vec::new()
    };
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(1)),
        ..DriveConfig::default()
    };
    let (report, snaps) = run_with(&p, &mut s, cfg, StopFlag::new(), &mut source);
    // The period begun at T ran until T+50 ms: the T+20 and T+40 deadlines are skipped and the
    // next period is back on the grid at T+60 (WPILib TimedRobot's rule).
    assert_eq!(report.timing.overruns, 2);
    // No burst: never two periods back to back to catch up.
    for w in snaps.windows(2) {
        let dt = w[1].t_s - w[0].t_s;
        assert!(dt > 0.009, "burst: {dt}");
    }
}

#[test]
fn a_roborio_appearing_disarms_and_refuses_rearming() {
    let p = seed_profile();
    let scenario = "seed = 6\n[[fault]]\nkind = \"roborio_present\"\nafter_ms = 1500\n";
    let script = format!("{FORWARD}2.0 arm\n");
    let r = run_script(&p, scenario, &script, 2.5);
    assert_eq!(r.report.arms, 1);
    assert_eq!(
        r.report.fault,
        Some(DisarmReason::Roborio),
        "{:?}",
        r.report.events
    );
    assert_eq!(r.report.refused_arms, 1);
    assert!(
        r.snaps
            .iter()
            .filter(|s| s.t_s > 1.6)
            .all(|s| !s.state.is_armed())
    );
    no_roborio_heartbeat_sent(
        &r.frames
            .iter()
            .filter(|f| f.id() != roborio::HEARTBEAT_ID)
            .copied()
            .collect::<Vec<_>>(),
    );
    ends_neutral(&p, &r.frames);
}

#[test]
fn a_roborio_already_on_the_bus_refuses_arming() {
    let p = seed_profile();
    let scenario = "seed = 7\n[[fault]]\nkind = \"roborio_present\"\n";
    let r = run_script(&p, scenario, FORWARD, 1.0);
    assert_eq!(r.report.arms, 0);
    assert_eq!(r.report.refused_arms, 1);
    assert_eq!(enabling_heartbeats(&r.frames), 0);
    assert!(r.report.events.iter().any(|e| e.contains("roboRIO")));
}

#[test]
fn input_silence_stops_motion_but_keeps_the_wheels_held() {
    let p = seed_profile();
    let mut s = robot(&p, "seed = 8");
    let mut sent_until = None;
    let mut source = move |now: Duration| {
        let start = *sent_until.get_or_insert(now);
        let mut ops = Vec::new();
        if now == start {
            ops.push(Operator::Arm);
        }
        // Sticks forward for one second, then the operator goes silent.
        if now > start + Duration::from_millis(300) && now < start + Duration::from_millis(1300) {
            ops.push(Operator::Sticks(DriverInput {
                forward: 0.8,
                left: 0.0,
                rotate_ccw: 0.0,
            }));
        }
        ops
    };
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(3)),
        ..DriveConfig::default()
    };
    let (report, snaps) = run_with(&p, &mut s, cfg, StopFlag::new(), &mut source);
    assert!(report.fault.is_none(), "{:?}", report.events);
    let silent_at = snaps
        .iter()
        .filter(|s| s.input_fresh)
        .map(|s| s.t_s)
        .fold(0.0, f64::max);
    let stale: Vec<&DriveSnapshot> = snaps.iter().filter(|s| s.t_s > silent_at + 0.001).collect();
    assert!(!stale.is_empty());
    assert!(
        stale
            .iter()
            .all(|s| s.chassis.iter().all(|v| v.abs() < 1e-12) && s.state.is_armed()),
        "silence stops motion, stays armed"
    );
    assert!(
        stale[0].t_s - silent_at <= INPUT_TIMEOUT.as_secs_f64() + 0.021,
        "stopped within 250 ms + one period"
    );
    let t = s.sim.truth();
    assert!(t.speeds.vx.abs() < 0.05, "robot at rest: {:?}", t.speeds);
}

#[test]
fn input_lost_disarms() {
    let p = seed_profile();
    let mut src = Script::parse(FORWARD, "s").unwrap();
    let mut s = robot(&p, "seed = 9");
    let mut source = move |now: Duration| {
        let mut ops = src.poll(now);
        if now >= Duration::from_secs(1) {
            ops.push(Operator::InputLost("gamepad disconnected".into()));
        }
        ops
    };
    let cfg = DriveConfig {
        duration: Some(Duration::from_millis(1500)),
        ..DriveConfig::default()
    };
    let (report, snaps) = run_with(&p, &mut s, cfg, StopFlag::new(), &mut source);
    assert_eq!(report.fault, Some(DisarmReason::InputLost));
    assert!(!snaps.last().unwrap().state.is_armed());
}

#[test]
fn a_signal_while_disarmed_still_ends_the_session_as_a_fault() {
    let p = seed_profile();
    let stop = StopFlag::new();
    let flag = stop.clone();
    let mut source = move |now: Duration| {
        if now >= Duration::from_millis(500) {
            flag.set();
        }
        Vec::new()
    };
    let mut s = robot(&p, "seed = 19");
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(5)),
        ..DriveConfig::default()
    };
    let (report, _) = run_with(&p, &mut s, cfg, stop, &mut source);
    assert_eq!(report.arms, 0);
    assert_eq!(report.fault, Some(DisarmReason::Signal));
    assert!(report.duration_s < 0.7, "{}", report.duration_s);
}

#[test]
fn a_bus_that_fails_before_the_session_starts_is_an_error() {
    use swerve_bringup::can::fault::{Failure, FaultBus, Faults};
    let p = seed_profile();
    let s = robot(&p, "seed = 20");
    let sim = s.sim.clone();
    let mut bus = FaultBus::new(
        s.bus,
        Faults::seeded(5).fail_after(Duration::ZERO, Failure::Down),
    );
    let err = run_on(&p, &sim, &mut bus, 1.0, FORWARD).unwrap_err();
    assert!(
        err.to_string().contains("sim"),
        "names the interface: {err}"
    );
}

#[test]
fn a_signal_disarms_and_ends_the_session() {
    let p = seed_profile();
    let stop = StopFlag::new();
    let flag = stop.clone();
    let mut src = Script::parse(FORWARD, "s").unwrap();
    let mut source = move |now: Duration| {
        if now >= Duration::from_secs(1) {
            flag.set(); // what the SIGTERM / Ctrl-C handler does
        }
        src.poll(now)
    };
    let mut s = robot(&p, "seed = 10");
    let mut spy = s.hub.endpoint_with_capacity("spy", 1_000_000);
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(5)),
        ..DriveConfig::default()
    };
    let (report, _) = run_with(&p, &mut s, cfg, stop, &mut source);
    assert_eq!(report.fault, Some(DisarmReason::Signal));
    assert!(report.duration_s < 1.2, "{}", report.duration_s);
    ends_neutral(&p, &drain(&mut spy));
}

#[test]
fn a_panic_while_armed_still_sends_neutral() {
    let p = seed_profile();
    let mut s = robot(&p, "seed = 11");
    let mut spy = s.hub.endpoint_with_capacity("spy", 1_000_000);
    let result = catch_unwind(AssertUnwindSafe(|| {
        let mut src = Script::parse(FORWARD, "s").unwrap();
        let mut source = move |now: Duration| {
            assert!(now < Duration::from_secs(1), "face crashed");
            src.poll(now)
        };
        run_with(
            &p,
            &mut s,
            DriveConfig::default(),
            StopFlag::new(),
            &mut source,
        )
    }));
    assert!(result.is_err());
    let frames = drain(&mut spy);
    assert!(enabling_heartbeats(&frames) > 10, "it was driving");
    ends_neutral(&p, &frames);
}

#[test]
fn an_uncalibrated_module_refuses_arming() {
    let mut p = seed_profile();
    p.corners[2].calibration.offset_rad = None;
    let name = p.corners[2].name.clone();
    let r = run_script(&p, "seed = 12", FORWARD, 1.0);
    assert_eq!(r.report.arms, 0);
    assert_eq!(r.report.refused_arms, 1);
    assert!(
        r.report
            .events
            .iter()
            .any(|e| e.contains("arming refused") && e.contains(&name)),
        "{:?}",
        r.report.events
    );
    assert_eq!(enabling_heartbeats(&r.frames), 0);
}

#[test]
fn arming_seeds_spin_motors_from_a_fresh_absolute_sample() {
    // Turn a module by hand while disarmed: arming must read where it is now, so the first
    // commanded spin target keeps the wheel where it is instead of snapping.
    let p = seed_profile();
    let mut s = robot(&p, "seed = 13");
    let sim = s.sim.clone();
    let mut n = 0;
    let mut source = move |_now: Duration| {
        n += 1;
        match n {
            10 => {
                sim.lock()
                    .turn_module_by_hand(sim::Corner::FrontLeft, 40f64.to_radians());
                Vec::new()
            }
            20 => vec![Operator::Arm],
            _ => Vec::new(),
        }
    };
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(2)),
        ..DriveConfig::default()
    };
    let before = s
        .sim
        .truth()
        .modules
        .iter()
        .find(|m| m.corner == sim::Corner::FrontLeft)
        .unwrap()
        .angle_rad;
    let (report, snaps) = run_with(&p, &mut s, cfg, StopFlag::new(), &mut source);
    assert_eq!(report.arms, 1, "{:?}", report.events);
    let after = s
        .sim
        .truth()
        .modules
        .iter()
        .find(|m| m.corner == sim::Corner::FrontLeft)
        .unwrap()
        .angle_rad;
    let moved = (after - before).to_degrees();
    assert!(
        (moved - 40.0).abs() < 2.0,
        "the wheel stays where the hand left it: turned {moved:.1}°"
    );
    let fl = snaps
        .last()
        .unwrap()
        .modules
        .iter()
        .find(|m| m.corner == "front_left")
        .cloned();
    let seen = fl.unwrap().angle_rad.unwrap();
    assert!(
        (seen - after).abs().to_degrees() < 2.0,
        "loop's module angle {seen} vs truth {after}"
    );
}

#[test]
fn runs_at_250_hz() {
    let p = seed_profile();
    let mut s = robot(&p, "seed = 14");
    let mut src = Script::parse(FORWARD, "s").unwrap();
    let cfg = DriveConfig {
        rate_hz: 250.0,
        duration: Some(Duration::from_secs(2)),
        ..DriveConfig::default()
    };
    let (report, _) = run_with(&p, &mut s, cfg, StopFlag::new(), &mut src);
    assert!(report.fault.is_none(), "{:?}", report.events);
    assert!(
        (report.timing.mean_period_ms - 4.0).abs() < 0.1,
        "{:?}",
        report.timing
    );
    assert_eq!(report.timing.overruns, 0);
    // About 250 heartbeats a second while armed.
    let per_s = report.heartbeats as f64 / report.armed_s;
    assert!((240.0..=260.0).contains(&per_s), "{per_s}");
    assert!(s.sim.truth().pose.x > 0.5);
}

#[test]
fn without_a_gyro_it_drives_robot_relative_and_odometry_integrates_the_modules() {
    let mut p = seed_profile();
    p.gyro.kind = profile::GyroKind::None;
    let script = "0 field-relative\n0 arm\n0.3 drive 0.6 0 0.5\n2.5 stop\n";
    let mut s = robot(&p, "seed = 15");
    let mut src = Script::parse(script, "s").unwrap();
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(3)),
        ..DriveConfig::default()
    };
    let (report, snaps) = run_with(&p, &mut s, cfg, StopFlag::new(), &mut src);
    assert!(report.fault.is_none(), "{:?}", report.events);
    assert!(snaps.iter().all(|s| !s.gyro && !s.field_relative));
    assert!(
        report
            .events
            .iter()
            .any(|e| e.contains("field-relative needs a gyro"))
    );
    let t = s.sim.truth().pose;
    assert!(t.heading.abs() > 0.5, "it turned: {t:?}");
    let odo = report.pose.expect("a valid pose");
    assert!(
        (odo[0] - t.x).hypot(odo[1] - t.y) < 0.08,
        "{odo:?} vs {t:?}"
    );
    let dh = (odo[2] - t.heading).sin().abs().asin().to_degrees();
    assert!(dh < 3.0, "heading from the modules {odo:?} vs truth {t:?}");
}

#[test]
fn arming_with_a_stick_held_does_not_move_until_it_is_centred() {
    let p = seed_profile();
    let mut s = robot(&p, "seed = 16");
    let push = Operator::Sticks(DriverInput {
        forward: 0.8,
        left: 0.0,
        rotate_ccw: 0.0,
    });
    let mut n = 0u32;
    let mut source = move |_now: Duration| {
        n += 1;
        // Holding forward while arming and for a second after, then centre, then forward again.
        match n {
            6 => vec![push.clone(), Operator::Arm],
            57..=60 => vec![Operator::Sticks(DriverInput::default())],
            _ => vec![push.clone()],
        }
    };
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(3)),
        ..DriveConfig::default()
    };
    let (report, snaps) = run_with(&p, &mut s, cfg, StopFlag::new(), &mut source);
    assert_eq!(report.arms, 1, "{:?}", report.events);
    assert!(report.events.iter().any(|e| e.contains("centre them")));
    let armed: Vec<&DriveSnapshot> = snaps.iter().filter(|s| s.state.is_armed()).collect();
    assert!(armed.len() > 100);
    // The first 50 armed periods: deflected but ignored.
    assert!(
        armed[..45]
            .iter()
            .all(|s| s.chassis.iter().all(|v| v.abs() < 1e-12))
    );
    // After centring, pushing forward drives.
    assert!(armed.last().unwrap().chassis[0] > 0.3);
    assert!(s.sim.truth().pose.x > 0.3);
}

/// Runs the loop over `bus` (the sim's endpoint wrapped in faults).
fn run_on(
    p: &Profile,
    sim: &sim::SimHandle,
    bus: &mut dyn Bus,
    secs: f64,
    script: &str,
) -> Result<DriveReport, swerve_bringup::bringup::drive::DriveError> {
    let mut cc = sim.cancoders();
    let h = sim.clone();
    let guard = ArmGuard::new(bus, &Rig::profile_sparks(p), StopFlag::new());
    // An ideal gyro: this test is about the bus, not the gyro.
    let mut rig = Rig::new(guard, p, Some(&mut cc))
        .with_heading(heading::ideal(move || h.navx().map(|n| n.heading_rad)));
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs_f64(secs)),
        ..DriveConfig::default()
    };
    let mut dl = DriveLoop::new(p, cfg).unwrap();
    let mut src = Script::parse(script, "s").unwrap();
    dl.run(&mut rig, &mut src, &mut Quiet, &mut |_| {})
}

#[test]
fn short_enobufs_bursts_skip_a_heartbeat_but_do_not_disarm() {
    use swerve_bringup::can::fault::{FaultBus, Faults};
    let p = seed_profile();
    let s = robot(&p, "seed = 17");
    let sim = s.sim.clone();
    let mut bus = FaultBus::new(s.bus, Faults::seeded(3).enobufs_bursts(0.003, 3));
    let report = run_on(&p, &sim, &mut bus, 3.0, FORWARD).unwrap();
    // Several bursts of three refused sends: each costs one period's heartbeat (20 ms), never
    // the 60 ms that would disarm — unless the loop gave up the rest of a period at the first
    // refusal, which stretches one burst over three periods.
    assert!(
        bus.stats().queue_full >= 9,
        "bursts happened: {:?}",
        bus.stats()
    );
    assert!(report.fault.is_none(), "{:?}", report.events);
    assert!(sim.truth().pose.x > 0.5);
}

#[test]
fn the_adapter_unplugged_while_armed_disarms_and_ends_the_session_with_a_bus_fault() {
    use swerve_bringup::can::fault::{Failure, FaultBus, Faults};
    let p = seed_profile();
    let s = robot(&p, "seed = 18");
    let sim = s.sim.clone();
    let mut bus = FaultBus::new(
        s.bus,
        Faults::seeded(4).fail_after(Duration::from_millis(1500), Failure::Gone),
    );
    let report = run_on(&p, &sim, &mut bus, 3.0, FORWARD).unwrap();
    assert_eq!(
        report.fault,
        Some(DisarmReason::BusError),
        "{:?}",
        report.events
    );
    assert_eq!(report.disarm_reason, Some(DisarmReason::BusError));
    // It ended at the failure, not at the configured 3 s.
    assert!(report.duration_s < 1.7, "{}", report.duration_s);
    assert!(
        report
            .events
            .iter()
            .any(|e| e.contains("bus error") && e.contains("sim")),
        "names the interface: {:?}",
        report.events
    );
    // The simulated SPARKs stop on their own: no fresh heartbeat reaches them.
    let moving_at_fail = sim.truth().speeds.vx;
    let mut s2 = sim.lock();
    let t = s2.now() + Duration::from_millis(400);
    s2.advance_to(t);
    drop(s2);
    assert!(
        sim.truth().speeds.vx.abs() < moving_at_fail.abs() * 0.5 + 0.01,
        "the drive coasts down after the heartbeat stops"
    );
}

/// Issue 12: `drive --sim --arm --script` on the CTRE robot (Talon FX drive and spin motors
/// through the motor seam, CANcoders, a Pigeon 2) ends where the simulator's true pose says,
/// field-relative through the Pigeon 2: after turning in place, "forward" on the stick is still
/// the field's +x. Every Talon ends disabled.
#[test]
fn a_talon_robot_drives_field_relative_through_the_pigeon2_to_the_true_pose() {
    use swerve_bringup::bringup::heading::Pigeon2Heading;
    use swerve_bringup::devices::ctre_phoenix::talonfx::TalonFxBackend;
    let p = profile::load(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("profiles/mk4i-kraken-pigeon2.toml"),
    )
    .unwrap()
    .profile;
    let profile::GyroKind::Pigeon2 { id } = p.gyro.kind else {
        panic!("the CTRE robot has a Pigeon 2");
    };
    let mut s = robot(&p, "seed = 3");
    let mut cc = s.sim.cancoders();
    let mut talons = s.sim.talons();
    let pigeon = Pigeon2Heading::new(id, Box::new(s.sim.pigeon2()));
    let script = "0 arm\n0.3 drive 0.6 0 0\n1.5 drive 0 0 0.5\n3.0 drive 0.6 0 0\n4.2 stop\n";
    let mut src = Script::parse(script, "test-script").unwrap();
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs_f64(5.0)),
        ..DriveConfig::default()
    };
    let report = {
        let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(&p), StopFlag::new())
            .with_talons(&mut talons, &Rig::profile_talons(&p));
        let mut rig = Rig::new(guard, &p, Some(&mut cc)).with_heading(pigeon);
        let mut dl = DriveLoop::new(&p, cfg).unwrap();
        dl.run(&mut rig, &mut src, &mut Quiet, &mut |_| {}).unwrap()
    };
    assert_eq!(report.arms, 1, "{:?}", report.events);
    assert!(report.fault.is_none(), "{:?}", report.events);
    assert!(report.field_relative, "{:?}", report.events);
    let truth = s.sim.truth().pose;
    // It turned (more than 30°) and drove on along the field's +x, not the robot's.
    assert!(truth.heading.to_degrees() > 30.0, "truth {truth:?}");
    assert!(truth.x > 1.0, "truth {truth:?}");
    assert!(truth.y.abs() < 0.15 * truth.x, "field-relative: {truth:?}");
    let odo = report.pose.expect("a valid pose");
    let err = (odo[0] - truth.x).hypot(odo[1] - truth.y);
    assert!(err < 0.05, "odometry {odo:?} vs truth {truth:?}");
    let dh = (odo[2] - truth.heading).sin().abs().asin().to_degrees();
    assert!(dh < 2.0, "heading: odometry {odo:?} vs truth {truth:?}");
    assert!(!talons.enable_fed(), "the Talons' enable is off at the end");
}

/// Issue 12: `drive --sim --arm --script` on the CTRE robot with `talonfx/inverted_spin.toml`
/// (`front_left`'s spin Talon FX turns the module the other way; its `PositionVoltage` loop on
/// the CANcoder is positive feedback). The drive loop's runaway stop (`motion::RunawayWatch`,
/// following the target every period) sees the module turn away from its target and disarms at
/// once: the fault is `runaway`, the report names `front_left` and the fix, and the module's
/// true angle (the simulator's, sampled every period) stays bounded: the stop fires 30° past
/// the watch's start and the module coasts after neutral (measured: the number printed).
#[test]
fn a_talon_spin_loop_running_away_in_drive_disarms_naming_the_corner() {
    use swerve_bringup::bringup::heading::Pigeon2Heading;
    use swerve_bringup::bringup::rig::wrap_pi;
    use swerve_bringup::devices::ctre_phoenix::talonfx::TalonFxBackend;
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let p = profile::load(&root.join("profiles/mk4i-kraken-pigeon2.toml"))
        .unwrap()
        .profile;
    let profile::GyroKind::Pigeon2 { id } = p.gyro.kind else {
        panic!("the CTRE robot has a Pigeon 2");
    };
    let sc = Scenario::load(&root.join("tests/scenarios/talonfx/inverted_spin.toml")).unwrap();
    let mut s = sim::in_process(sim_spec(&p).unwrap(), &sc).unwrap();
    let mut cc = s.sim.cancoders();
    let mut talons = s.sim.talons();
    let pigeon = Pigeon2Heading::new(id, Box::new(s.sim.pigeon2()));
    let script = "0 arm\n0.3 drive 0.4 0.4 0\n2.0 drive 0 0.6 0\n3.0 stop\n";
    let mut src = Script::parse(script, "test-script").unwrap();
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs_f64(3.5)),
        ..DriveConfig::default()
    };
    let truth = s.sim.clone();
    let fl_angle = move || {
        truth
            .truth()
            .modules
            .iter()
            .find(|m| m.corner.name() == "front_left")
            .expect("front_left")
            .angle_rad
    };
    // (start, latest unwrapped, farthest from the start), radians.
    let mut at: Option<(f64, f64, f64)> = None;
    let mut sample = |a: f64| {
        at = Some(match at {
            None => (a, a, 0.0),
            Some((start, last, far)) => {
                let now = last + wrap_pi(a - wrap_pi(last));
                (start, now, far.max((now - start).abs()))
            }
        });
    };
    sample(fl_angle());
    let report = {
        let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(&p), StopFlag::new())
            .with_talons(&mut talons, &Rig::profile_talons(&p));
        let mut rig = Rig::new(guard, &p, Some(&mut cc)).with_heading(pigeon);
        let mut dl = DriveLoop::new(&p, cfg).unwrap();
        dl.run(&mut rig, &mut src, &mut Quiet, &mut |_| sample(fl_angle()))
            .unwrap()
    };
    // Coasting after the stop, to the end of the session and 0.5 s more.
    let mut s2 = s.sim.lock();
    let t = s2.now() + Duration::from_millis(500);
    s2.advance_to(t);
    drop(s2);
    sample(fl_angle());
    assert_eq!(report.arms, 1, "{:?}", report.events);
    assert_eq!(
        report.fault,
        Some(DisarmReason::Runaway),
        "{:?}",
        report.events
    );
    let why = report.runaway.as_deref().expect("the runaway in words");
    assert!(why.starts_with("runaway at front_left"), "{why}");
    assert!(
        why.contains("spin_inverted") && why.contains("encoder_inverted"),
        "{why}"
    );
    assert!(
        report
            .events
            .iter()
            .any(|e| e.contains("runaway at front_left")),
        "{:?}",
        report.events
    );
    // Disarmed at once: armed for much less than the script's driving.
    assert!(
        report.armed_s < 2.0,
        "armed {} s: {:?}",
        report.armed_s,
        report.events
    );
    assert!(!talons.enable_fed(), "the Talons' enable is off at the end");
    let farthest = at.map_or(0.0, |x| x.2.to_degrees());
    eprintln!("front_left truly turned at most {farthest:.0}° from its start");
    assert!(
        farthest < 150.0,
        "front_left truly turned {farthest:.0}° away"
    );
}
