//! Issue 17 item 6: a device silent while armed disarms, naming it — in `drive`, `step`,
//! `align` and `check` — and odometry from a silent module is never reported as a pose. Run
//! in-process against the simulator's `bus_silent_after_ms` and `missing` scenarios (the bus
//! clock is simulated: no sleeping, no timing assumptions about the host).

use std::path::PathBuf;
use std::time::Duration;

use assert_cmd::Command;
use serde_json::Value;
use swerve_bringup::bringup::Quiet;
use swerve_bringup::bringup::drive::{DriveConfig, DriveLoop, DriveReport, DriveSnapshot, Script};
use swerve_bringup::bringup::rig::Rig;
use swerve_bringup::bringup::safety::{
    ArmGuard, ArmState, DisarmReason, STALE_FLOOR, StopFlag, stale_limit,
};
use swerve_bringup::can::{Bus, Frame, MemBus};
use swerve_bringup::cli::common::sim_spec;
use swerve_bringup::devices::rev::{self, SetpointKind, SparkMessage};
use swerve_bringup::profile::{self, Profile};
use swerve_bringup::sim::{self, InProcessSim, Scenario};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn seed_profile() -> Profile {
    profile::load(&root().join("profiles/a05annex-mk4-2022.toml"))
        .unwrap()
        .profile
}

fn scenario_file(name: &str) -> String {
    let path = root().join("tests/scenarios").join(format!("{name}.toml"));
    std::fs::read_to_string(path).unwrap()
}

fn robot(p: &Profile, scenario: &str) -> InProcessSim {
    let sc = Scenario::parse("test.toml", scenario).unwrap();
    sim::in_process(sim_spec(p).unwrap(), &sc).unwrap()
}

fn drain(spy: &mut MemBus) -> Vec<Frame> {
    let mut v = Vec::new();
    while let Ok(Some(f)) = spy.recv(Duration::ZERO) {
        v.push(f);
    }
    v
}

struct Run {
    report: DriveReport,
    snaps: Vec<DriveSnapshot>,
    frames: Vec<Frame>,
}

fn drive(p: &Profile, scenario: &str, script: &str, secs: f64, no_configure: bool) -> Run {
    let mut s = robot(p, scenario);
    let mut spy = s.hub.endpoint_with_capacity("spy", 1_000_000);
    let mut cc = s.sim.cancoders();
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(p), StopFlag::new());
    let mut rig = Rig::new(guard, p, Some(&mut cc));
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs_f64(secs)),
        no_configure,
        ..DriveConfig::default()
    };
    let mut dl = DriveLoop::new(p, cfg).unwrap();
    let mut src = Script::parse(script, "test-script").unwrap();
    let mut snaps = Vec::new();
    let report = dl
        .run(&mut rig, &mut src, &mut Quiet, &mut |s| {
            snaps.push(s.clone());
        })
        .unwrap();
    drop(rig);
    Run {
        report,
        snaps,
        frames: drain(&mut spy),
    }
}

fn heartbeat_mask(f: &Frame) -> Option<u64> {
    match rev::decode(f).ok()?.message {
        SparkMessage::SecondaryHeartbeat { enabled_sparks } => Some(enabled_sparks),
        _ => None,
    }
}

/// The last heartbeat disables every SPARK, and every SPARK got a neutral duty after the last
/// enabling heartbeat.
fn ends_neutral(p: &Profile, frames: &[Frame]) {
    assert_eq!(frames.iter().rev().find_map(heartbeat_mask), Some(0));
    let last_enable = frames
        .iter()
        .rposition(|f| heartbeat_mask(f).is_some_and(|m| m != 0))
        .expect("it was armed");
    let mut neutral: Vec<u8> = frames[last_enable..]
        .iter()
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
    assert_eq!(neutral, want);
}

const FORWARD: &str = "0 arm\n0.3 drive 0.5 0 0\n";

#[test]
fn drive_against_bus_silent_after_ms_disarms_within_the_stale_limit_naming_every_device() {
    let p = seed_profile();
    let r = drive(
        &p,
        &scenario_file("bus_silent_after_ms"),
        FORWARD,
        4.0,
        false,
    );
    assert_eq!(r.report.arms, 1, "{:#?}", r.report.events);
    assert_eq!(r.report.fault, Some(DisarmReason::DeviceSilent));
    // The bus goes quiet 1.5 s after power-up (the simulator's clock starts with the session).
    let silent_from = 1.5;
    let first_disarmed = r
        .snaps
        .iter()
        .find(|s| s.state == ArmState::Disarmed(DisarmReason::DeviceSilent))
        .expect("a snapshot shows the silent disarm");
    let limit = stale_limit(Duration::from_millis(20)).as_secs_f64();
    let late = first_disarmed.t_s - silent_from;
    // Within the stale limit plus the status period the last frame could have been early by and
    // one loop period to notice.
    assert!(
        late > limit - 0.02 && late <= limit + 0.02 + 0.02 + 1e-9,
        "disarmed {late:.3} s after the bus went quiet (limit {limit} s)"
    );
    let mut named: Vec<String> = r.report.silent.iter().map(|d| d.device.clone()).collect();
    named.sort();
    let mut want: Vec<String> = p
        .corners
        .iter()
        .flat_map(|c| {
            let profile::Encoder::Cancoder { id } = c.encoder else {
                panic!("the seed robot's encoders are CANcoders")
            };
            [
                format!("{}.drive (SPARK {})", c.name, c.drive_id),
                format!("{}.spin (SPARK {})", c.name, c.spin_id),
                format!("{}.encoder (CANcoder {id})", c.name),
            ]
        })
        .collect();
    want.sort();
    // All 12: the simulator's CANcoders fall silent with the bus too (issue 12's simulator), and
    // the rig judges each encoder from its last good sample, like the SPARKs.
    assert_eq!(named, want, "every silent device is named");
    assert!(r.report.silent.iter().all(|d| d.heard && d.limit_ms == 250));
    // Odometry from silent modules is invalid: no pose, and the reason.
    assert_eq!(r.report.pose, None);
    let why = r.report.odometry_invalid.as_deref().unwrap();
    assert!(why.contains("silent for"), "{why}");
    assert!(r.snaps.last().unwrap().odometry_invalid.is_some());
    ends_neutral(&p, &r.frames);
}

#[test]
fn a_healthy_session_is_never_flagged_and_keeps_a_pose() {
    let p = seed_profile();
    let r = drive(&p, "seed = 3", FORWARD, 3.0, false);
    assert_eq!(r.report.fault, None, "{:#?}", r.report.events);
    assert!(r.report.silent.is_empty());
    assert!(r.report.odometry_invalid.is_none());
    let pose = r.report.pose.expect("a valid pose");
    assert!(pose[0] > 0.2, "{pose:?}");
}

#[test]
fn one_silent_drive_motor_disarms_naming_only_it() {
    let p = seed_profile();
    let sc =
        "seed = 4\n[[fault]]\nkind = \"bus_silent_after_ms\"\ndevice = \"spark:7\"\nms = 1500\n";
    let r = drive(&p, sc, FORWARD, 3.0, false);
    assert_eq!(r.report.fault, Some(DisarmReason::DeviceSilent));
    let named: Vec<&str> = r.report.silent.iter().map(|d| d.device.as_str()).collect();
    assert_eq!(named, ["front_left.drive (SPARK 7)"]);
    assert_eq!(r.report.silent[0].corner.as_deref(), Some("front_left"));
    assert!(
        r.report
            .events
            .iter()
            .any(|e| e.contains("front_left.drive (SPARK 7) silent for")),
        "{:#?}",
        r.report.events
    );
    assert_eq!(r.report.pose, None);
    ends_neutral(&p, &r.frames);
}

#[test]
fn a_silent_absolute_encoder_disarms_naming_it() {
    let p = seed_profile();
    let sc = "seed = 5\n[[fault]]\nkind = \"bus_silent_after_ms\"\ndevice = \"encoder:back_right\"\nms = 1500\n";
    let r = drive(&p, sc, FORWARD, 3.0, false);
    assert_eq!(
        r.report.fault,
        Some(DisarmReason::DeviceSilent),
        "{:#?}",
        r.report.events
    );
    let named: Vec<&str> = r.report.silent.iter().map(|d| d.device.as_str()).collect();
    assert_eq!(named.len(), 1, "{named:?}");
    assert!(named[0].starts_with("back_right.encoder ("), "{named:?}");
}

#[test]
fn a_missing_drive_motor_refuses_arming_even_unconfigured() {
    let p = seed_profile();
    // With configuration the missing SPARK already refuses (it does not take it); without,
    // the watch refuses: nothing was ever heard from it.
    let r = drive(&p, &scenario_file("missing"), FORWARD, 1.0, true);
    assert_eq!(r.report.arms, 0);
    assert!(r.report.refused_arms >= 1);
    assert!(
        r.report.events.iter().any(|e| e.contains("arming refused")
            && e.contains("front_left.drive (SPARK 7): nothing heard from it")),
        "{:#?}",
        r.report.events
    );
    assert!(
        r.frames
            .iter()
            .all(|f| heartbeat_mask(f).is_none_or(|m| m == 0)),
        "never enabled"
    );
}

#[test]
fn stale_limits_follow_the_profiles_status_period() {
    let mut p = seed_profile();
    p.drive.status_period_ms = 100;
    let mut s = robot(&p, "seed = 6");
    let mut cc = s.sim.cancoders();
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(&p), StopFlag::new());
    let mut rig = Rig::new(guard, &p, Some(&mut cc));
    rig.enable_telemetry().unwrap();
    rig.pump(Duration::from_millis(100)).unwrap();
    let corners: Vec<_> = p.corners.iter().collect();
    let already = rig.watch(&corners, false);
    assert!(already.is_empty(), "{already:?}");
    assert_eq!(
        rig.stale_limit_of("front_left.drive"),
        Some(Duration::from_millis(500))
    );
    assert_eq!(rig.stale_limit_of("front_left.spin"), Some(STALE_FLOOR));
    assert_eq!(rig.stale_limit_of("front_left.encoder"), Some(STALE_FLOOR));
    assert!(rig.silent_devices().is_empty());
}

fn swerve() -> Command {
    let mut c = Command::cargo_bin("swerve").unwrap();
    c.env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .env("SWERVE_QUIET", "1");
    c
}

fn scenario_path(name: &str) -> String {
    root()
        .join("tests/scenarios")
        .join(format!("{name}.toml"))
        .display()
        .to_string()
}

#[test]
fn cli_drive_against_bus_silent_after_ms_exits_1_and_names_the_devices() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("s.txt");
    std::fs::write(&script, "0 arm\n0.2 drive 0.5 0 0\n4 stop\n5 quit\n").unwrap();
    let out = swerve()
        .args(["drive", "--sim", "--arm", "--json", "--script"])
        .arg(&script)
        .args(["--scenario", &scenario_path("bus_silent_after_ms")])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["fault"], "device_silent");
    assert_eq!(v["pose"], Value::Null);
    assert!(v["odometry_invalid"].is_string());
    let silent = v["silent"].as_array().unwrap();
    // 8 SPARKs and 4 CANcoders, each heard before and silent past its 250 ms limit.
    assert_eq!(silent.len(), 12, "{silent:?}");
    assert!(
        silent
            .iter()
            .all(|d| d["heard"] == true && d["limit_ms"] == 250),
        "{silent:?}"
    );
    assert!(
        silent
            .iter()
            .any(|d| d["device"] == "front_left.encoder (CANcoder 23)"),
        "{silent:?}"
    );
    assert!(
        silent
            .iter()
            .any(|d| d["device"] == "front_left.drive (SPARK 7)")
    );
    // And in text: the safety stop, each device, and no pose.
    let out = swerve()
        .args(["drive", "--sim", "--arm", "--script"])
        .arg(&script)
        .args(["--scenario", &scenario_path("bus_silent_after_ms")])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("safety stop: a device went silent"), "{text}");
    assert!(
        text.contains("silent: back_right.spin (SPARK 4) silent for"),
        "{text}"
    );
    assert!(text.contains("odometry: INVALID"), "{text}");
    assert!(!text.contains("ended normally"), "{text}");
}

#[test]
fn cli_step_and_align_exit_1_when_a_device_goes_silent_mid_run() {
    let out = swerve()
        .args(["step", "--sim", "--arm", "--scenario"])
        .arg(scenario_path("bus_silent_after_ms"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("silent while armed") && err.contains("front_left.spin (SPARK 8) silent for"),
        "{err}"
    );
    let out = swerve()
        .args(["align", "--sim", "--arm", "--no-configure", "--scenario"])
        .arg(scenario_path("missing"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("front_left.drive (SPARK 7): nothing heard from it"),
        "{err}"
    );
}

#[test]
fn cli_check_fails_the_motion_checks_a_silent_device_stopped() {
    // spin SPARK 8 goes quiet during the motion checks (after probe, offsets and the first
    // steps): the check run disarms and the checks it could not finish fail naming it.
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("late_silence.toml");
    std::fs::write(
        &sc,
        "seed = 8\n[[fault]]\nkind = \"bus_silent_after_ms\"\ndevice = \"spark:8\"\nms = 6000\n",
    )
    .unwrap();
    let out = swerve()
        .args([
            "check",
            "--sim",
            "--arm",
            "--no-configure",
            "--json",
            "--scenario",
        ])
        .arg(&sc)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let failed: Vec<String> = v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["status"] == "fail")
        .map(|c| format!("{}: {}", c["name"], c["detail"]))
        .collect();
    assert!(
        failed
            .iter()
            .any(|f| f.contains("front_left.spin (SPARK 8) silent for")),
        "{failed:#?}"
    );
}

#[test]
fn cli_check_watches_the_gyro_it_measures_by() {
    // The navX unplugs during the motion checks: they disarm, and fail naming it.
    let dir = tempfile::tempdir().unwrap();
    let sc = dir.path().join("navx_late.toml");
    std::fs::write(
        &sc,
        "seed = 9\n[[fault]]\nkind = \"navx_unplugged\"\nafter_ms = 9000\n",
    )
    .unwrap();
    let out = swerve()
        .args(["check", "--sim", "--arm", "--json", "--scenario"])
        .arg(&sc)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let checks = v["checks"].as_array().unwrap();
    let gyro_sign = checks.iter().find(|c| c["name"] == "gyro_sign").unwrap();
    assert_eq!(gyro_sign["status"], "fail");
    assert!(
        gyro_sign["detail"]
            .as_str()
            .unwrap()
            .contains("gyro (navx) silent for"),
        "{gyro_sign}"
    );
    // The steps before it passed: the watch does not trip on a healthy robot.
    assert!(
        checks
            .iter()
            .filter(|c| c["name"].as_str().unwrap().starts_with("step."))
            .all(|c| c["status"] == "pass"),
        "{checks:#?}"
    );
}

/// A CANcoder backend that answers like the simulator's until `fail` is set, then every read
/// fails (a CANcoder unplugged mid-run: CTRE's runtime says `NotResponding`).
struct Failing<'a> {
    inner: &'a mut dyn swerve_bringup::devices::ctre_phoenix::CancoderBackend,
    fail: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl swerve_bringup::devices::ctre_phoenix::CancoderBackend for Failing<'_> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn now(&self) -> Duration {
        self.inner.now()
    }
    fn read(
        &mut self,
        id: u8,
    ) -> Result<
        swerve_bringup::devices::ctre_phoenix::CancoderReading,
        swerve_bringup::devices::ctre_phoenix::CtreError,
    > {
        if self.fail.load(std::sync::atomic::Ordering::SeqCst) {
            return Err(
                swerve_bringup::devices::ctre_phoenix::CtreError::NotResponding {
                    device: "CANcoder",
                    id,
                    bus: "sim".into(),
                    detail: "unplugged by the test".into(),
                },
            );
        }
        self.inner.read(id)
    }
    fn config(
        &mut self,
        id: u8,
    ) -> Result<
        swerve_bringup::devices::ctre_phoenix::MagnetConfig,
        swerve_bringup::devices::ctre_phoenix::CtreError,
    > {
        self.inner.config(id)
    }
    fn write_config(
        &mut self,
        id: u8,
        c: &swerve_bringup::devices::ctre_phoenix::MagnetConfig,
    ) -> Result<(), swerve_bringup::devices::ctre_phoenix::CtreError> {
        self.inner.write_config(id, c)
    }
    fn firmware(
        &mut self,
        id: u8,
    ) -> Result<
        swerve_bringup::devices::ctre_phoenix::FirmwareVersion,
        swerve_bringup::devices::ctre_phoenix::CtreError,
    > {
        self.inner.firmware(id)
    }
}

/// Issue 12 review: an absolute encoder whose reads start failing was heard before, so it is
/// judged like every device — silent for its time since the last good sample, at its stale
/// limit — not as "nothing heard from it" the moment one read fails.
#[test]
fn a_failing_encoder_read_is_silence_since_its_last_good_sample() {
    let p = seed_profile();
    assert!(
        p.corners
            .iter()
            .any(|c| matches!(c.encoder, profile::Encoder::Cancoder { .. })),
        "the seed robot has CANcoders"
    );
    let mut s = robot(&p, "seed = 6");
    let mut cc = s.sim.cancoders();
    let fail = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let mut failing = Failing {
        inner: &mut cc,
        fail: fail.clone(),
    };
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(&p), StopFlag::new());
    let mut rig = Rig::new(guard, &p, Some(&mut failing));
    rig.enable_telemetry().unwrap();
    rig.pump(Duration::from_millis(100)).unwrap();
    let corners: Vec<_> = p.corners.iter().collect();
    assert!(rig.watch(&corners, false).is_empty());
    let limit = rig.stale_limit_of("front_left.encoder").unwrap();
    // Sample once more, then unplug.
    assert!(rig.silent_devices().is_empty());
    let unplugged = rig.now();
    fail.store(true, std::sync::atomic::Ordering::SeqCst);
    // One failing read is not silence yet.
    rig.pump(Duration::from_millis(20)).unwrap();
    let early: Vec<_> = rig
        .silent_devices()
        .into_iter()
        .filter(|d| d.device.contains("encoder"))
        .collect();
    assert!(early.is_empty(), "judged before its stale limit: {early:?}");
    let silent = loop {
        rig.pump(Duration::from_millis(10)).unwrap();
        let s: Vec<_> = rig
            .silent_devices()
            .into_iter()
            .filter(|d| d.device.contains("encoder"))
            .collect();
        if !s.is_empty() {
            break s;
        }
        assert!(
            rig.now().saturating_sub(unplugged) < limit * 4,
            "a failing encoder was never judged silent"
        );
    };
    assert!(silent.iter().all(|d| d.heard), "{silent:?}");
    assert!(
        silent.iter().all(|d| d.silent_ms > d.limit_ms),
        "{silent:?}"
    );
    assert!(rig.now().saturating_sub(unplugged) >= limit.saturating_sub(Duration::from_millis(20)));
    assert!(
        silent[0].to_string().contains("silent for"),
        "{}",
        silent[0]
    );
}
