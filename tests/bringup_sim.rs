//! End-to-end bring-up procedures on the in-process simulated robot, one scenario fault at a
//! time (tests/scenarios/*.toml): the procedures run through exactly the code a real bus uses.

use std::path::PathBuf;
use std::time::Duration;

use swerve_bringup::bringup::heading::NavxHeading;
use swerve_bringup::bringup::offsets::{self, OffsetsOptions};
use swerve_bringup::bringup::probe::{self, ProbeOptions, Status};
use swerve_bringup::bringup::rig::Rig;
use swerve_bringup::bringup::safety::{ArmGuard, StopFlag};
use swerve_bringup::bringup::step::{self, StepOptions};
use swerve_bringup::bringup::{Quiet, align, check, configure};
use swerve_bringup::cli::common::sim_spec;
use swerve_bringup::devices::navx::driver::NavxConfig;
use swerve_bringup::profile::{self, Profile};
use swerve_bringup::sim::{self, Corner, InProcessSim, Scenario};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn seed_profile() -> Profile {
    profile::load(&root().join("profiles/a05annex-mk4-2022.toml"))
        .unwrap()
        .profile
}

fn scenario(name: &str) -> Scenario {
    Scenario::load(&root().join("tests/scenarios").join(format!("{name}.toml"))).unwrap()
}

fn robot(p: &Profile, name: &str) -> InProcessSim {
    sim::in_process(sim_spec(p).unwrap(), &scenario(name)).unwrap()
}

/// Runs `f` on a rig over the simulated robot.
fn with_rig<T>(p: &Profile, s: &mut InProcessSim, f: impl FnOnce(&mut Rig<'_>) -> T) -> T {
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
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(p), StopFlag::new());
    let mut rig = Rig::new(guard, p, Some(&mut cc));
    if let Some(h) = navx {
        rig = rig.with_heading(h);
    }
    f(&mut rig)
}

/// Probes the robot after `swerve configure` (the bring-up order: probe, configure, probe
/// again; a factory-fresh robot's drift is `probe_reports_a_factory_fresh_robots_drift`).
fn probe_scenario(name: &str) -> probe::ProbeReport {
    let p = seed_profile();
    let mut s = robot(&p, name);
    with_rig(&p, &mut s, |rig| {
        configure::configure(rig, &configure::ConfigureOptions::default(), &mut Quiet).unwrap();
        probe::probe(rig, &ProbeOptions::default(), &mut Quiet).unwrap()
    })
}

#[test]
fn probe_reports_a_factory_fresh_robots_drift() {
    let p = seed_profile();
    let mut s = robot(&p, "healthy");
    let r = with_rig(&p, &mut s, |rig| {
        probe::probe(rig, &ProbeOptions::default(), &mut Quiet).unwrap()
    });
    assert!(r.devices.iter().all(|d| d.status == Status::Present));
    assert!(!r.ok());
    // REV's factory column: no closed-loop sensor anywhere, no P gain on the spin motors.
    for d in r.devices.iter().filter(|d| d.kind == "REV SPARK") {
        let names: Vec<&str> = d
            .config_drift
            .as_ref()
            .unwrap()
            .iter()
            .map(|e| e.name)
            .collect();
        let spin = d.role.as_deref().unwrap().split('.').nth(1) == Some("spin");
        let want: &[&str] = if spin {
            &["Closed Loop Control Sensor", "P 0"]
        } else {
            &["Closed Loop Control Sensor"]
        };
        assert_eq!(names, want, "{d:#?}");
    }
    assert_eq!(r.problems.len(), 2, "spin and drive: {:#?}", r.problems);
    assert!(r.problems.iter().all(|p| p.contains("swerve configure")));
}

fn device<'r>(r: &'r probe::ProbeReport, role: &str) -> &'r probe::DeviceReport {
    r.devices
        .iter()
        .find(|d| d.role.as_deref() == Some(role))
        .unwrap_or_else(|| panic!("no {role} in {r:#?}"))
}

#[test]
fn probe_healthy_robot_finds_every_device() {
    let r = probe_scenario("healthy");
    assert!(r.ok(), "{:#?}", r.problems);
    assert_eq!(
        r.devices.len(),
        13,
        "8 SPARKs + 4 CANcoders + the navX on USB"
    );
    assert!(r.devices.iter().all(|d| d.status == Status::Present));
    let g = device(&r, "gyro");
    assert_eq!(g.kind, "Kauai Labs navX (USB serial)");
    assert!(g.firmware.is_some(), "the board identity answered: {g:?}");
    let fl = device(&r, "front_left.spin");
    assert_eq!(fl.id, 8);
    let fw = fl.firmware.as_deref().unwrap();
    assert!(
        fw.split('.').next().unwrap().parse::<u8>().unwrap() >= 25,
        "{fw}"
    );
    // STATUS_0 every 10 ms plus the slower frames: about 100 Hz.
    let hz = fl.hz.unwrap();
    assert!((95.0..115.0).contains(&hz), "{hz}");
    assert!(!r.roborio);
    assert!(r.bus_load > 0.05 && r.bus_load < 0.5, "{}", r.bus_load);
}

#[test]
fn probe_finds_the_missing_spark() {
    let r = probe_scenario("missing");
    let d = device(&r, "front_left.drive");
    assert_eq!(d.id, 7);
    assert_eq!(d.status, Status::Missing);
    assert!(!r.ok());
    assert_eq!(
        r.devices
            .iter()
            .filter(|d| d.status != Status::Present)
            .count(),
        1
    );
}

#[test]
fn probe_finds_the_duplicate_spark() {
    let r = probe_scenario("duplicate");
    let d = device(&r, "front_left.drive");
    assert_eq!(d.status, Status::Duplicate);
    assert_eq!(d.unique_ids.len(), 2);
    assert!(r.problems.iter().any(|p| p.contains("duplicate")));
}

#[test]
fn probe_finds_the_roborio() {
    let r = probe_scenario("roborio_present");
    assert!(r.roborio);
    assert!(!r.ok());
    let healthy = probe_scenario("healthy");
    assert!(!healthy.roborio);
}

#[test]
fn probe_flags_legacy_firmware() {
    let r = probe_scenario("legacy_firmware");
    let legacy: Vec<_> = r.devices.iter().filter(|d| d.legacy_firmware).collect();
    assert!(!legacy.is_empty(), "{:#?}", r.devices);
    assert!(r.problems.iter().any(|p| p.contains("legacy firmware")));
}

/// A device of another type answers at an expected ID (here: the profile expects a Canandmag
/// at 7 where the robot has a SPARK), and a SPARK the profile does not know is on the bus.
#[test]
fn probe_names_a_wrong_type_and_an_unexpected_device() {
    let robot_p = seed_profile();
    let mut tool_p = robot_p.clone();
    let fl = tool_p
        .corners
        .iter_mut()
        .find(|c| c.name == "front_left")
        .unwrap();
    fl.drive_id = 9;
    fl.encoder = swerve_bringup::profile::Encoder::Canandmag { id: 7 };
    let mut s = robot(&robot_p, "healthy");
    let r = with_rig(&tool_p, &mut s, |rig| {
        probe::probe(rig, &ProbeOptions::default(), &mut Quiet).unwrap()
    });
    let enc = device(&r, "front_left.encoder");
    assert_eq!(enc.status, Status::WrongType, "{enc:#?}");
    assert!(enc.detail.as_deref().unwrap().contains("REV SPARK"));
    assert_eq!(device(&r, "front_left.drive").status, Status::Missing);
    // CANcoder 23 is still answering through the backend, but no longer in the profile: it is
    // not on the wire, so probe cannot see it; SPARK 7 is claimed by the wrong-type line.
    assert!(!r.ok());
}

#[test]
fn probe_lists_sparks_the_profile_does_not_know() {
    let robot_p = seed_profile();
    let mut tool_p = robot_p.clone();
    tool_p.corners.retain(|c| c.name != "back_right");
    let mut s = robot(&robot_p, "healthy");
    let r = with_rig(&tool_p, &mut s, |rig| {
        probe::probe(rig, &ProbeOptions::default(), &mut Quiet).unwrap()
    });
    let mut unexpected: Vec<u8> = r
        .devices
        .iter()
        .filter(|d| d.status == Status::Unexpected)
        .map(|d| d.id)
        .collect();
    unexpected.sort_unstable();
    assert_eq!(unexpected, [3, 4], "{r:#?}");
    assert!(r.devices.iter().all(|d| d.status != Status::Missing));
    assert!(!r.ok());
}

#[test]
fn probe_notices_a_bus_gone_silent() {
    let r = probe_scenario("bus_silent_after_ms");
    let sparks: Vec<_> = r.devices.iter().filter(|d| d.kind == "REV SPARK").collect();
    assert_eq!(sparks.len(), 8, "{:#?}", r.devices);
    for d in sparks {
        assert_eq!(d.status, Status::Missing, "{d:#?}");
        assert!(
            d.detail.as_deref().unwrap().contains("then silent"),
            "{d:#?}"
        );
    }
    assert!(!r.ok());
}

/// A slipping magnet moves the absolute reading against the motor's own count: the step test's
/// relative/absolute agreement catches it on that corner only.
#[test]
fn step_catches_a_slipping_magnet() {
    let p = calibrated_profile("slipping_magnet");
    let r = step_on(&p, &p, "slipping_magnet");
    let fr = corner_step(&r, "front_right");
    assert!(!fr.passed, "{fr:#?}");
    assert!(
        fr.steps
            .iter()
            .any(|s| s.problems.iter().any(|p| p.contains("disagree"))),
        "{fr:#?}"
    );
    assert!(corner_step(&r, "front_left").passed);
}

#[test]
fn step_reports_a_silent_bus_as_an_error() {
    let p = calibrated_profile("bus_silent_after_ms");
    let mut s = robot(&p, "bus_silent_after_ms");
    s.clock.advance(Duration::from_secs(2));
    let opts = StepOptions {
        arm: true,
        ..StepOptions::default()
    };
    // Configuring comes first, and nothing answers it.
    let e = with_rig(&p, &mut s, |rig| {
        step::step(rig, &opts, &mut Quiet).unwrap_err()
    });
    let e = e.to_string();
    assert!(
        e.contains("refusing to move") && e.contains("no response"),
        "{e}"
    );
    assert!(e.contains("READ_PARAMETER_2_AND_3"), "{e}");
    // Without configuring, seeding finds no motor-encoder status.
    let opts = StepOptions {
        no_configure: true,
        ..opts
    };
    let e = with_rig(&p, &mut s, |rig| {
        step::step(rig, &opts, &mut Quiet).unwrap_err()
    });
    assert!(e.to_string().contains("STATUS_2"), "{e}");
}

/// Devices the profile does not list: a CANcoder (a drivetrain kind: an ID mistake, a problem)
/// and a REV power distribution hub (listed, not a problem).
#[test]
fn probe_lists_other_devices_and_flags_only_drivetrain_kinds() {
    use swerve_bringup::can::{Bus, Frame, FrcId};
    let p = seed_profile();
    let mut s = robot(&p, "healthy");
    with_rig(&p, &mut s, |rig| {
        configure::configure(rig, &configure::ConfigureOptions::default(), &mut Quiet).unwrap()
    });
    let mut other = s.hub.endpoint("other-devices");
    for _ in 0..5 {
        // REV PDH: device type 8 (power distribution), manufacturer 5; CTRE CANcoder: 7, 4.
        let pdh = Frame::frc(FrcId::with_api(8, 5, 0x190, 1), &[0; 8]).unwrap();
        let cc = Frame::frc(FrcId::with_api(7, 4, 0x050, 40), &[0; 8]).unwrap();
        other.send(&pdh).unwrap();
        other.send(&cc).unwrap();
    }
    let r = with_rig(&p, &mut s, |rig| {
        probe::probe(rig, &ProbeOptions::default(), &mut Quiet).unwrap()
    });
    let unexpected: Vec<_> = r
        .devices
        .iter()
        .filter(|d| d.status == Status::Unexpected)
        .collect();
    assert_eq!(unexpected.len(), 2, "{unexpected:#?}");
    assert_eq!(r.problems.len(), 1, "{:#?}", r.problems);
    assert!(r.problems[0].contains("#40"), "{:#?}", r.problems);
}

#[test]
fn probe_json_shape_is_the_issues() {
    let r = probe_scenario("healthy");
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(v["schema"], 1);
    assert!(v["roborio"].is_boolean());
    assert!(v["bus_load"].is_number());
    let d = &v["devices"][0];
    for k in ["role", "id", "vendor", "status", "firmware", "hz"] {
        assert!(d.get(k).is_some(), "missing {k} in {d}");
    }
    assert_eq!(d["status"], "present");
}

/// A person turns every wheel to face forward (the simulator's truth says where forward is).
fn align_by_hand(s: &InProcessSim) {
    let truth = s.sim.truth();
    let mut r = s.sim.lock();
    for m in &truth.modules {
        r.turn_module_by_hand(m.corner, -m.angle_rad);
    }
}

fn true_offset(s: &InProcessSim, corner: &str) -> f64 {
    s.sim
        .truth()
        .modules
        .iter()
        .find(|m| m.corner == Corner::parse(corner).unwrap())
        .unwrap()
        .true_offset_rot
}

fn circ_diff_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(1.0);
    (if d > 0.5 { d - 1.0 } else { d }) * 360.0
}

fn offsets_scenario(name: &str) -> (offsets::OffsetsReport, InProcessSim) {
    let p = seed_profile();
    let mut s = robot(&p, name);
    align_by_hand(&s);
    let r = with_rig(&p, &mut s, |rig| {
        offsets::offsets(rig, &OffsetsOptions::default(), &mut Quiet).unwrap()
    });
    (r, s)
}

#[test]
fn offsets_recover_the_true_offsets_within_a_tenth_of_a_degree() {
    for name in [
        "healthy",
        "inverted_spin",
        "inverted_drive",
        "swapped_corners",
        "duplicate",
        "roborio_present",
    ] {
        let (r, s) = offsets_scenario(name);
        assert!(r.errors.is_empty(), "{name}: {:?}", r.errors);
        assert_eq!(r.corners.len(), 4);
        for c in &r.corners {
            let truth = true_offset(&s, &c.corner);
            let err = circ_diff_deg(c.offset_rotations, truth);
            assert!(err.abs() < 0.1, "{name} {}: {err}°", c.corner);
            assert_eq!(c.samples, 50);
            assert!((c.offset_deg - c.offset_rotations * 360.0).abs() < 1e-9);
        }
    }
}

/// The noisy encoder (σ = 3°) can only be pinned down by many samples: the median's standard
/// error is about 1.25 σ / √n (0.08° for n = 2000), so 0.3° is a 3.5σ bound.
#[test]
fn offsets_average_a_noisy_encoder_down_with_more_samples() {
    let p = seed_profile();
    let mut s = robot(&p, "noisy_encoder");
    align_by_hand(&s);
    let opts = OffsetsOptions {
        samples: 2000,
        corners: vec!["front_left".into(), "back_left".into()],
    };
    let r = with_rig(&p, &mut s, |rig| {
        offsets::offsets(rig, &opts, &mut Quiet).unwrap()
    });
    assert_eq!(r.corners.len(), 2);
    let fl = &r.corners[0];
    assert_eq!(fl.corner, "front_left");
    let err = circ_diff_deg(fl.offset_rotations, true_offset(&s, "front_left"));
    assert!(err.abs() < 0.3, "{err}°");
    assert!(fl.spread_deg > 5.0, "{}", fl.spread_deg);
    let bl = &r.corners[1];
    assert!(circ_diff_deg(bl.offset_rotations, true_offset(&s, "back_left")).abs() < 0.1);
}

#[test]
fn offsets_warn_on_a_noisy_encoder_and_not_on_a_healthy_one() {
    let (r, _) = offsets_scenario("noisy_encoder");
    let noisy: Vec<_> = r
        .corners
        .iter()
        .filter(|c| c.warnings.iter().any(|w| w.contains("spread")))
        .collect();
    assert!(!noisy.is_empty(), "{r:#?}");
    let (r, _) = offsets_scenario("healthy");
    assert_eq!(r.corners.len(), 4);
    // The scenario's offsets differ from the profile's, so only "from the profile" warnings.
    for c in &r.corners {
        assert!(
            c.warnings.iter().all(|w| w.contains("from the profile")),
            "{:?}",
            c.warnings
        );
        assert!(c.spread_deg < 1.0);
    }
}

#[test]
fn offsets_write_round_trips_through_the_profile() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("robot.toml");
    std::fs::copy(root().join("profiles/a05annex-mk4-2022.toml"), &path).unwrap();
    let before = std::fs::read_to_string(&path).unwrap();
    let (r, s) = offsets_scenario("healthy");
    let w = offsets::write_offsets(&path, &r).unwrap();
    assert!(w.changed);
    assert_eq!(w.corners.len(), 4);
    let after = std::fs::read_to_string(&path).unwrap();
    // Comments survive, history is appended.
    assert!(after.contains("# The calibration belongs to the module"));
    assert_eq!(
        after.matches("[[modules.").count(),
        before.matches("[[modules.").count() + 4
    );
    let p = profile::load(&path).unwrap().profile;
    for c in &p.corners {
        let got = c.calibration.offset_rotations().unwrap();
        let err = circ_diff_deg(got, true_offset(&s, &c.name));
        assert!(err.abs() < 0.1, "{}: {err}", c.name);
    }
    // Measuring again with the written profile: no change warnings at all.
    let mut s2 = robot(&p, "healthy");
    align_by_hand(&s2);
    let r2 = with_rig(&p, &mut s2, |rig| {
        offsets::offsets(rig, &OffsetsOptions::default(), &mut Quiet).unwrap()
    });
    assert!(r2.ok(), "{r2:#?}");
}

/// The seed profile with the offsets the scenario's robot really has (as if `offsets --write`
/// had been run on it).
fn calibrated_profile(name: &str) -> Profile {
    let mut p = seed_profile();
    let sc = scenario(name);
    for c in &mut p.corners {
        // A scenario without [true_offset_rotations] is the robot as the profile records it.
        if let Some(t) = sc
            .true_offset_rotations
            .get(&Corner::parse(&c.name).unwrap())
        {
            c.calibration.offset_rad = Some(t * std::f64::consts::TAU);
        }
    }
    p
}

fn step_on(robot_profile: &Profile, tool_profile: &Profile, name: &str) -> step::StepReport {
    let mut s = robot(robot_profile, name);
    let opts = StepOptions {
        arm: true,
        ..StepOptions::default()
    };
    with_rig(tool_profile, &mut s, |rig| {
        step::step(rig, &opts, &mut Quiet).unwrap()
    })
}

fn corner_step<'r>(r: &'r step::StepReport, name: &str) -> &'r step::CornerStep {
    r.corners.iter().find(|c| c.corner == name).unwrap()
}

#[test]
fn step_passes_on_a_healthy_robot() {
    let p = calibrated_profile("healthy");
    let r = step_on(&p, &p, "healthy");
    assert_eq!(r.corners.len(), 4);
    for c in &r.corners {
        assert!(c.passed, "{c:#?}");
        assert_eq!(c.direction_ok, Some(true));
        let ratio = c.measured_ratio.unwrap();
        assert!((ratio - 12.8).abs() < 0.3, "{ratio}");
        assert_eq!(c.steps.len(), 6);
        // Step 3: no commanded turn exceeds 90°.
        assert!(c.steps.iter().all(|s| s.turn_deg.abs() <= 90.0 + 1e-9));
    }
    assert!(r.ok());
}

#[test]
fn step_flags_the_inverted_spin_motor() {
    let p = calibrated_profile("inverted_spin");
    let r = step_on(&p, &p, "inverted_spin");
    let fl = corner_step(&r, "front_left");
    assert_eq!(fl.direction_ok, Some(false), "{fl:#?}");
    assert!(!fl.passed);
    assert!(fl.problems.iter().any(|p| p.contains("opposite way")));
    for other in ["front_right", "back_left", "back_right"] {
        assert!(corner_step(&r, other).passed, "{other}");
    }
    assert!(!r.ok());
}

#[test]
fn step_flags_a_wrong_ratio() {
    let robot_p = calibrated_profile("healthy");
    let mut tool_p = robot_p.clone();
    tool_p.drivetrain.steer_ratio = 150.0 / 7.0; // an MK4i's ratio on an MK4 robot
    let r = step_on(&robot_p, &tool_p, "healthy");
    assert_eq!(r.corners.len(), 4);
    for c in &r.corners {
        assert_eq!(c.ratio_ok, Some(false), "{c:#?}");
        let m = c.measured_ratio.unwrap();
        assert!((m - 12.8).abs() < 0.5, "{m}");
        assert!(!c.passed);
    }
}

#[test]
fn step_refuses_without_arm_and_moves_nothing() {
    let p = calibrated_profile("healthy");
    let mut s = robot(&p, "healthy");
    let before = s.sim.truth();
    let e = with_rig(&p, &mut s, |rig| {
        step::step(rig, &StepOptions::default(), &mut Quiet).unwrap_err()
    });
    assert!(e.to_string().contains("--arm"), "{e}");
    let after = s.sim.truth();
    for (a, b) in before.modules.iter().zip(&after.modules) {
        assert!((a.angle_rad - b.angle_rad).abs() < 1e-9);
    }
}

#[test]
fn step_refuses_to_arm_with_a_roborio_on_the_bus() {
    let p = calibrated_profile("roborio_present");
    let mut s = robot(&p, "roborio_present");
    // Let the roboRIO appear (after 500 ms) before stepping.
    s.clock.advance(Duration::from_millis(600));
    let opts = StepOptions {
        arm: true,
        ..StepOptions::default()
    };
    let e = with_rig(&p, &mut s, |rig| {
        step::step(rig, &opts, &mut Quiet).unwrap_err()
    });
    assert!(e.to_string().contains("roboRIO"), "{e}");
}

fn check_on(p: &Profile, name: &str, aligned: bool) -> check::CheckReport {
    let mut s = robot(p, name);
    if aligned {
        align_by_hand(&s);
    }
    let mut plan = check::Plan::default();
    plan.offsets.aligned = aligned;
    let opts = check::CheckOptions {
        plan,
        arm: true,
        ..check::CheckOptions::default()
    };
    with_rig(p, &mut s, |rig| {
        check::check(rig, &opts, &mut Quiet).unwrap()
    })
}

fn status_of(r: &check::CheckReport, name: &str) -> check::CheckStatus {
    r.checks
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no check {name} in {r:#?}"))
        .status
}

#[test]
fn check_passes_on_a_healthy_calibrated_robot() {
    let p = calibrated_profile("healthy");
    let r = check_on(&p, "healthy", true);
    assert!(r.ok(), "{r:#?}");
    // configure + probe + 4 offsets + 4 wiring + 4 steps + 4 drive directions + module order +
    // gyro sign.
    assert_eq!(r.checks.len(), 20, "{r:#?}");
    assert!(r.checks.iter().all(|c| c.fix.is_none()), "nothing to fix");
    assert_eq!(
        r.checks[0].name, "configure",
        "configured before anything else"
    );
    assert!(
        r.checks
            .iter()
            .all(|c| c.status == check::CheckStatus::Pass),
        "{r:#?}"
    );
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(v["schema"], 1);
    assert_eq!(v["checks"][1]["name"], "probe");
    assert_eq!(v["checks"][1]["status"], "pass");
    assert!(v["checks"][1]["detail"].is_string());
}

#[test]
fn check_flags_swapped_corners() {
    let p = calibrated_profile("swapped_corners");
    let r = check_on(&p, "swapped_corners", true);
    assert_eq!(status_of(&r, "module_order"), check::CheckStatus::Fail);
    let d = &r
        .checks
        .iter()
        .find(|c| c.name == "module_order")
        .unwrap()
        .detail;
    assert!(d.contains("front_left") && d.contains("front_right"), "{d}");
    // The wiring map names the fault (module_order depends on it, so it advises nothing).
    assert!(d.contains("depends on wiring.front_left"), "{d}");
    let w = &r
        .checks
        .iter()
        .find(|c| c.name == "wiring.front_left")
        .unwrap();
    assert_eq!(w.status, check::CheckStatus::Fail);
    assert!(
        w.detail
            .starts_with("swapped_corners between front_left and front_right"),
        "{}",
        w.detail
    );
    assert_eq!(status_of(&r, "probe"), check::CheckStatus::Pass);
    assert!(!r.ok());
}

#[test]
fn check_flags_an_inverted_drive() {
    let p = calibrated_profile("inverted_drive");
    let r = check_on(&p, "inverted_drive", true);
    assert_eq!(
        status_of(&r, "drive_direction.back_right"),
        check::CheckStatus::Fail,
        "{r:#?}"
    );
    for c in ["front_left", "front_right", "back_left"] {
        assert_eq!(
            status_of(&r, &format!("drive_direction.{c}")),
            check::CheckStatus::Pass,
            "{c}: {r:#?}"
        );
    }
    assert_eq!(status_of(&r, "module_order"), check::CheckStatus::Pass);
}

#[test]
fn check_flags_wrong_offsets_when_aligned() {
    // The encoders were remounted since the seed profile was calibrated.
    let r = check_on(&seed_profile(), "stale_offsets", true);
    assert_eq!(
        status_of(&r, "offsets.front_left"),
        check::CheckStatus::Fail
    );
    assert!(!r.ok());
}

#[test]
fn check_without_arm_skips_motion_and_moves_nothing() {
    let p = calibrated_profile("healthy");
    let mut s = robot(&p, "healthy");
    let before = s.sim.truth();
    let opts = check::CheckOptions::default();
    // Not armed, check configures nothing: on factory-fresh SPARKs the probe finds the drift.
    let r = with_rig(&p, &mut s, |rig| {
        check::check(rig, &opts, &mut Quiet).unwrap()
    });
    assert_eq!(status_of(&r, "probe"), check::CheckStatus::Fail);
    assert!(r.checks.iter().all(|c| c.name != "configure"), "{r:#?}");
    // Configured (as `swerve configure` leaves it), everything that runs passes.
    let r = with_rig(&p, &mut s, |rig| {
        configure::configure(rig, &configure::ConfigureOptions::default(), &mut Quiet).unwrap();
        check::check(rig, &opts, &mut Quiet).unwrap()
    });
    for name in ["step", "drive_direction", "module_order", "gyro_sign"] {
        assert_eq!(status_of(&r, name), check::CheckStatus::Skip);
    }
    assert!(r.ok(), "{r:#?}");
    let after = s.sim.truth();
    for (a, b) in before.modules.iter().zip(&after.modules) {
        assert!((a.angle_rad - b.angle_rad).abs() < 1e-9);
    }
}

#[test]
fn check_flags_the_roborio_and_refuses_motion() {
    let p = calibrated_profile("roborio_present");
    let r = check_on(&p, "roborio_present", false);
    assert_eq!(status_of(&r, "probe"), check::CheckStatus::Fail);
    assert_eq!(status_of(&r, "step"), check::CheckStatus::Skip);
}

#[test]
fn check_catches_a_frozen_encoder_in_the_step_test() {
    let p = calibrated_profile("frozen_encoder");
    let r = check_on(&p, "frozen_encoder", false);
    assert_eq!(
        status_of(&r, "step.back_left"),
        check::CheckStatus::Fail,
        "{r:#?}"
    );
    assert_eq!(status_of(&r, "step.front_left"), check::CheckStatus::Pass);
}

#[test]
fn align_brings_every_wheel_to_zero() {
    let p = calibrated_profile("healthy");
    let mut s = robot(&p, "healthy");
    let opts = align::AlignOptions {
        arm: true,
        ..align::AlignOptions::default()
    };
    let r = with_rig(&p, &mut s, |rig| {
        align::align(rig, &opts, &mut Quiet).unwrap()
    });
    assert!(r.ok(), "{r:#?}");
    // The truth agrees: every wheel's front faces forward (not backward).
    for m in &s.sim.truth().modules {
        assert!(m.angle_rad.to_degrees().abs() < 2.0, "{m:?}");
    }
}

#[test]
fn identify_blinks_the_named_spark() {
    let p = calibrated_profile("healthy");
    let mut s = robot(&p, "healthy");
    let id = with_rig(&p, &mut s, |rig| {
        align::identify(rig, "front_left.spin", &mut Quiet).unwrap()
    });
    assert_eq!(id.id, 8);
    assert!(id.heard);
    let now = s.sim.truth().time;
    assert!(s.sim.lock().spark(8).unwrap().identifying(now));
    assert!(!s.sim.lock().spark(7).unwrap().identifying(now));
    let e = with_rig(&p, &mut s, |rig| {
        align::identify(rig, "front_left.encoder", &mut Quiet).unwrap_err()
    });
    assert!(e.to_string().contains("Tuner X"), "{e}");
    let e = with_rig(&p, &mut s, |rig| {
        align::identify(rig, "front_middle.spin", &mut Quiet).unwrap_err()
    });
    assert!(e.to_string().contains("no corner"), "{e}");
}

/// A shipped profile, calibrated to the scenario's robot.
fn shipped_calibrated(file: &str, name: &str) -> Profile {
    let mut p = profile::load(&root().join("profiles").join(file))
        .unwrap()
        .profile;
    let sc = scenario(name);
    for c in &mut p.corners {
        // A scenario without [true_offset_rotations] is the robot as the profile records it.
        if let Some(t) = sc
            .true_offset_rotations
            .get(&Corner::parse(&c.name).unwrap())
        {
            c.calibration.offset_rad = Some(t * std::f64::consts::TAU);
        }
    }
    p
}

/// The procedures work the same with encoders on the wire (Redux Canandmag, a Canandgyro) and on
/// the SPARK's data port (a `MAXSwerve`'s Through Bore, read from `STATUS_6`), not only CANcoders.
#[test]
fn every_shipped_profile_brings_up_cleanly() {
    for file in ["redux-mk4i-example.toml", "rev-maxswerve-example.toml"] {
        let p = shipped_calibrated(file, "healthy");
        let r = check_on(&p, "healthy", true);
        assert!(r.ok(), "{file}: {r:#?}");
        let fails: Vec<_> = r
            .checks
            .iter()
            .filter(|c| c.status != check::CheckStatus::Pass)
            .map(|c| (&c.name, c.status, &c.detail))
            .collect();
        // Only the gyro check may be skipped (a NavX is not readable off the robot).
        assert!(
            fails.iter().all(|f| f.0 == "gyro_sign"),
            "{file}: {fails:#?}"
        );
        let (o, s) = {
            let mut s = robot(&p, "healthy");
            align_by_hand(&s);
            let o = with_rig(&p, &mut s, |rig| {
                offsets::offsets(rig, &OffsetsOptions::default(), &mut Quiet).unwrap()
            });
            (o, s)
        };
        assert_eq!(o.corners.len(), 4, "{file}: {o:#?}");
        for c in &o.corners {
            let err = circ_diff_deg(c.offset_rotations, true_offset(&s, &c.corner));
            assert!(err.abs() < 0.1, "{file} {}: {err}°", c.corner);
        }
    }
}

/// Ctrl-C / SIGTERM (the stop flag) in the middle of a step: the procedure stops at once, sends
/// neutral setpoints to every SPARK and an all-zero heartbeat, and the simulated SPARKs' outputs
/// go dead.
#[test]
fn a_stop_mid_step_sends_neutral_and_disables_outputs() {
    use swerve_bringup::bringup::Event;
    use swerve_bringup::sim::spark::ControlType;
    let p = calibrated_profile("healthy");
    let mut s = robot(&p, "healthy");
    let stop = StopFlag::new();
    let mut cc = s.sim.cancoders();
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(&p), stop.clone());
    let mut rig = Rig::new(guard, &p, Some(&mut cc));
    let mut samples = 0;
    let trigger = stop.clone();
    let mut obs = |e: &Event<'_>| {
        if let Event::StepSample { .. } = e {
            samples += 1;
            if samples == 40 {
                trigger.set();
            }
        }
    };
    let opts = StepOptions {
        arm: true,
        ..StepOptions::default()
    };
    let e = step::step(&mut rig, &opts, &mut obs).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("interrupted") || msg.contains("stopped"),
        "{msg}"
    );
    assert!(!rig.guard.is_armed());
    drop(rig);
    // Let the simulated robot read what was sent last (it runs while the tool's bus waits).
    {
        use swerve_bringup::can::Bus;
        let until = s.bus.now() + Duration::from_millis(3);
        while s.bus.now() < until {
            let _ = s.bus.recv(until.saturating_sub(s.bus.now()));
        }
    }
    let r = s.sim.lock();
    for c in &p.corners {
        for id in [c.drive_id, c.spin_id] {
            let sp = r.spark(id).unwrap().setpoint().unwrap();
            assert_eq!(sp.control, ControlType::DutyCycle, "SPARK {id}");
            assert!(sp.value.abs() < 1e-12, "SPARK {id}: {}", sp.value);
            assert!(
                !r.spark(id).unwrap().heartbeat_fresh(r.truth().time),
                "SPARK {id}"
            );
        }
    }
}

/// Short ENOBUFS bursts (a full transmit queue) while stepping: the dropped setpoints are sent
/// again next cycle and the step test still passes; nothing is treated as a bus failure.
#[test]
fn step_rides_out_short_enobufs_bursts() {
    use swerve_bringup::can::fault::{FaultBus, Faults};
    let p = calibrated_profile("healthy");
    let s = robot(&p, "healthy");
    let mut bus = FaultBus::new(s.bus, Faults::seeded(3).enobufs_bursts(0.003, 3));
    let mut cc = s.sim.cancoders();
    let guard = ArmGuard::new(&mut bus, &Rig::profile_sparks(&p), StopFlag::new());
    let mut rig = Rig::new(guard, &p, Some(&mut cc));
    let opts = StepOptions {
        arm: true,
        ..StepOptions::default()
    };
    let r = step::step(&mut rig, &opts, &mut Quiet).unwrap();
    drop(rig);
    assert!(r.ok(), "{r:#?}");
    assert!(
        bus.stats().queue_full > 0,
        "the fault injector refused no frame"
    );
}

#[test]
#[ignore = "prints a report for a person to read"]
fn print_step_report() {
    let p = calibrated_profile("healthy");
    let r = step_on(&p, &p, "healthy");
    println!("{}", serde_json::to_string_pretty(&r.corners[0]).unwrap());
}
