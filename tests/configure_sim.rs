//! `configure` and configuration before motion, on the in-process simulated robot whose SPARKs
//! power up as REV ships them (SparkParameters-v0.1.2's default column) or as earlier robot code
//! left them (`tests/scenarios/persisted_params.toml`): what is written, verified and persisted,
//! what survives a power cycle, what `probe` calls drift, and that the moving procedures behave
//! on a drifted robot exactly as on a clean one once they have configured it.
#![allow(clippy::float_cmp)] // parameter values compared as the f32 bits the SPARK stores
#![allow(clippy::many_single_char_names)] // p profile, s sim, r report, c controller, v JSON

use std::path::PathBuf;
use std::time::Duration;

use swerve_bringup::bringup::align::{self, AlignOptions, AlignReport};
use swerve_bringup::bringup::configure::{
    self, ConfigureOptions, ConfigureReport, ParamStatus, SettingValue,
};
use swerve_bringup::bringup::drive::{DriveConfig, DriveLoop, DriveReport, Script};
use swerve_bringup::bringup::heading::NavxHeading;
use swerve_bringup::bringup::probe::{self, ProbeOptions};
use swerve_bringup::bringup::rig::Rig;
use swerve_bringup::bringup::safety::{ArmGuard, StopFlag};
use swerve_bringup::bringup::step::{self, StepOptions, StepReport};
use swerve_bringup::bringup::{Quiet, check};
use swerve_bringup::cli::common::sim_spec;
use swerve_bringup::devices::navx::driver::NavxConfig;
use swerve_bringup::profile::{self, Profile};
use swerve_bringup::sim::spark::param;
use swerve_bringup::sim::{self, InProcessSim, Scenario};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The seed robot's shipped profile. The `healthy` and `persisted_params` scenarios have no
/// `[true_offset_rotations]`: each encoder reads the offset the profile records with its wheel
/// forward, so the wheels point where the tool thinks and every check can pass.
fn seed_profile() -> Profile {
    profile::load(&root().join("profiles/a05annex-mk4-2022.toml"))
        .unwrap()
        .profile
}

fn robot(p: &Profile, name: &str) -> InProcessSim {
    let sc = Scenario::load(&root().join(format!("tests/scenarios/{name}.toml"))).unwrap();
    sim::in_process(sim_spec(p).unwrap(), &sc).unwrap()
}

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

fn configure_on(p: &Profile, s: &mut InProcessSim, opts: ConfigureOptions) -> ConfigureReport {
    with_rig(p, s, |rig| configure::configure(rig, &opts, &mut Quiet)).unwrap()
}

const DRY_RUN: ConfigureOptions = ConfigureOptions {
    dry_run: true,
    persist: false,
};
const PERSIST: ConfigureOptions = ConfigureOptions {
    dry_run: false,
    persist: true,
};

fn controller<'r>(r: &'r ConfigureReport, role: &str) -> &'r configure::ControllerReport {
    r.sparks
        .iter()
        .find(|c| c.role == role)
        .unwrap_or_else(|| panic!("no {role} in {r:#?}"))
}

fn param<'r>(c: &'r configure::ControllerReport, name: &str) -> &'r configure::ParamReport {
    c.params
        .iter()
        .find(|p| p.name == name)
        .unwrap_or_else(|| panic!("no {name} in {c:#?}"))
}

fn f32_bits(v: f64) -> u32 {
    (v as f32).to_bits()
}

#[test]
fn configure_writes_what_differs_verifies_and_leaves_nothing_to_write() {
    let p = seed_profile();
    let mut s = robot(&p, "healthy");
    let r = configure_on(&p, &mut s, ConfigureOptions::default());
    assert!(r.ok(), "{r:#?}");
    assert_eq!(r.sparks.len(), 8);
    assert!(!r.persisted);
    // From REV's factory column: the sensor, the gain, brake, the limits.
    let spin = controller(&r, "front_left.spin");
    assert_eq!(spin.id, 8);
    for name in [
        "Closed Loop Control Sensor",
        "P 0",
        "Idle Mode",
        "Smart Current Stall Limit",
    ] {
        assert_eq!(param(spin, name).status, ParamStatus::Written, "{name}");
    }
    assert_eq!(param(spin, "P 0").before, Some(SettingValue::Float(0.0)));
    assert_eq!(param(spin, "P 0").after, Some(SettingValue::Float(0.25)));
    assert_eq!(
        param(spin, "Position Conversion Factor").status,
        ParamStatus::Unchanged
    );
    let written: usize = r
        .sparks
        .iter()
        .map(|c| {
            c.params
                .iter()
                .filter(|p| p.status == ParamStatus::Written)
                .count()
        })
        .sum();
    assert_eq!(written, r.written);
    // What the simulated SPARKs now hold, read from the simulator itself.
    {
        let robot = s.sim.lock();
        let fl_spin = robot.spark(8).unwrap();
        assert_eq!(fl_spin.param(param::P0), f32_bits(0.25));
        assert_eq!(fl_spin.param(param::CLOSED_LOOP_SENSOR), 1);
        assert_eq!(fl_spin.param(param::IDLE_MODE), 1);
        assert_eq!(fl_spin.param(param::SMART_CURRENT_STALL_LIMIT), 20);
        let fl_drive = robot.spark(7).unwrap();
        assert_eq!(fl_drive.param(param::P0 + 3), f32_bits(p.drive.kv / 60.0));
        assert_eq!(fl_drive.param(param::P0), f32_bits(p.drive.kp / 60.0));
        assert_eq!(fl_drive.param(param::SMART_CURRENT_STALL_LIMIT), 50);
        // Volatile: nothing reached flash.
        assert_eq!(fl_spin.persisted_param(param::P0), 0);
    }
    let again = configure_on(&p, &mut s, ConfigureOptions::default());
    assert!(again.ok(), "{again:#?}");
    assert_eq!(again.written, 0);
    assert!(
        again
            .sparks
            .iter()
            .all(|c| { c.params.iter().all(|p| p.status == ParamStatus::Unchanged) })
    );
}

#[test]
fn persist_survives_a_power_cycle_and_without_it_the_configuration_is_gone() {
    let p = seed_profile();
    // Without --persist: a power cycle brings back REV's defaults.
    let mut s = robot(&p, "healthy");
    assert!(configure_on(&p, &mut s, ConfigureOptions::default()).ok());
    assert!(
        configure_on(&p, &mut s, DRY_RUN).ok(),
        "held before the cycle"
    );
    s.sim.lock().power_cycle();
    let after = configure_on(&p, &mut s, DRY_RUN);
    assert!(!after.ok());
    let spin = controller(&after, "front_left.spin");
    assert_eq!(param(spin, "P 0").status, ParamStatus::Differs);
    assert_eq!(param(spin, "P 0").before, Some(SettingValue::Float(0.0)));
    // With --persist: it comes back after the cycle.
    let mut s = robot(&p, "healthy");
    let r = configure_on(&p, &mut s, PERSIST);
    assert!(r.ok() && r.persisted, "{r:#?}");
    assert!(r.sparks.iter().all(|c| c.persisted));
    assert_eq!(
        s.sim.lock().spark(8).unwrap().persisted_param(param::P0),
        f32_bits(0.25)
    );
    s.sim.lock().power_cycle();
    let after = configure_on(&p, &mut s, DRY_RUN);
    assert!(after.ok(), "{after:#?}");
    assert_eq!(after.written, 0);
}

#[test]
fn dry_run_lists_what_earlier_robot_code_left_and_writes_nothing() {
    let p = seed_profile();
    let mut s = robot(&p, "persisted_params");
    let r = configure_on(&p, &mut s, DRY_RUN);
    assert!(!r.ok());
    assert_eq!(r.written, 0);
    let spin = controller(&r, "back_left.spin");
    let factor = param(spin, "Position Conversion Factor");
    assert_eq!(factor.before, Some(SettingValue::Float(28.125)));
    assert_eq!(factor.wanted, SettingValue::Float(1.0));
    assert_eq!(factor.status, ParamStatus::Differs);
    assert_eq!(factor.after, None);
    let inv = param(spin, "Inverted");
    assert_eq!(
        (inv.before, inv.wanted, inv.status),
        (
            Some(SettingValue::Bool(true)),
            SettingValue::Bool(false),
            ParamStatus::Differs
        )
    );
    let drive = controller(&r, "back_left.drive");
    assert_eq!(
        param(drive, "Velocity Conversion Factor").status,
        ParamStatus::Differs
    );
    assert_eq!(
        param(drive, "Closed Loop Control Sensor").status,
        ParamStatus::Unchanged,
        "the robot code had set the main encoder already"
    );
    // Nothing changed on the device.
    assert_eq!(
        s.sim.lock().spark(6).unwrap().param(param::POSITION_FACTOR),
        f32_bits(28.125)
    );
    // The JSON the issue specifies.
    let v = serde_json::to_value(&r).unwrap();
    assert_eq!(v["schema"], 1);
    assert_eq!(v["persisted"], false);
    assert!(v["duration_s"].is_number());
    let sp = v["sparks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["role"] == "back_left.spin")
        .unwrap();
    assert_eq!(sp["id"], 6);
    let f = sp["params"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "Position Conversion Factor")
        .unwrap();
    assert_eq!(f["id"], 112);
    assert_eq!(f["before"], 28.125);
    assert_eq!(f["wanted"], 1.0);
    assert!(f["after"].is_null());
    assert_eq!(f["status"], "differs");
}

#[test]
fn probe_names_the_drift_and_configure_removes_it() {
    let p = seed_profile();
    let mut s = robot(&p, "persisted_params");
    let r = with_rig(&p, &mut s, |rig| {
        probe::probe(rig, &ProbeOptions::default(), &mut Quiet)
    })
    .unwrap();
    assert!(!r.ok());
    let fl = r
        .devices
        .iter()
        .find(|d| d.role.as_deref() == Some("front_left.spin"))
        .unwrap();
    let drift = fl.config_drift.as_ref().unwrap();
    let names: Vec<&str> = drift.iter().map(|d| d.name).collect();
    for n in [
        "Position Conversion Factor",
        "Inverted",
        "Closed Loop Control Sensor",
        "P 0",
    ] {
        assert!(names.contains(&n), "{n} not in {names:?}");
    }
    let factor = drift
        .iter()
        .find(|d| d.name == "Position Conversion Factor")
        .unwrap();
    assert_eq!(
        (factor.value, factor.expected),
        (SettingValue::Float(28.125), SettingValue::Float(1.0))
    );
    assert!(
        r.problems.iter().any(|p| p.contains("front_left.spin")
            && p.contains("Position Conversion Factor is 28.125")
            && p.contains("swerve configure")),
        "{:#?}",
        r.problems
    );
    // JSON: {"id","name","value","expected"} per entry.
    let v = serde_json::to_value(fl).unwrap();
    let e = &v["config_drift"].as_array().unwrap()[0];
    for k in ["id", "name", "value", "expected"] {
        assert!(!e[k].is_null(), "{k} in {e}");
    }
    // Once configured, probe is clean.
    assert!(configure_on(&p, &mut s, ConfigureOptions::default()).ok());
    let r = with_rig(&p, &mut s, |rig| {
        probe::probe(rig, &ProbeOptions::default(), &mut Quiet)
    })
    .unwrap();
    assert!(r.ok(), "{:#?}", r.problems);
    assert!(
        r.devices
            .iter()
            .filter(|d| d.kind == "REV SPARK")
            .all(|d| d.config_drift.as_ref().is_some_and(Vec::is_empty))
    );
}

fn step_on(p: &Profile, scenario: &str, no_configure: bool) -> StepReport {
    let mut s = robot(p, scenario);
    let opts = StepOptions {
        arm: true,
        no_configure,
        ..StepOptions::default()
    };
    with_rig(p, &mut s, |rig| step::step(rig, &opts, &mut Quiet)).unwrap()
}

#[test]
fn a_factory_fresh_robot_steps_only_once_configured() {
    let p = seed_profile();
    let fresh = step_on(&p, "healthy", true);
    assert!(
        !fresh.ok(),
        "factory-fresh SPARKs must not reach their targets"
    );
    assert!(!fresh.configuration.applied);
    assert!(
        fresh
            .corners
            .iter()
            .all(|c| c.problems.iter().any(|p| p.contains("swerve configure"))),
        "{:#?}",
        fresh.corners
    );
    let configured = step_on(&p, "healthy", false);
    assert!(configured.ok(), "{:#?}", configured.corners);
    assert!(configured.configuration.applied);
    assert!(configured.configuration.written > 0);
}

#[test]
fn step_on_a_robot_left_configured_by_robot_code_is_the_clean_robots_step() {
    let p = seed_profile();
    let clean = step_on(&p, "healthy", false);
    let drifted = step_on(&p, "persisted_params", false);
    assert!(drifted.ok(), "{:#?}", drifted.corners);
    assert_eq!(drifted.corners, clean.corners);
    assert!(drifted.configuration.written > clean.configuration.written);
    // Not configured, the drifted robot fails (no gain, degrees for rotations, inverted).
    assert!(!step_on(&p, "persisted_params", true).ok());
}

fn align_on(p: &Profile, scenario: &str, no_configure: bool) -> (AlignReport, sim::Truth) {
    let mut s = robot(p, scenario);
    let opts = AlignOptions {
        arm: true,
        no_configure,
        ..AlignOptions::default()
    };
    let r = with_rig(p, &mut s, |rig| align::align(rig, &opts, &mut Quiet)).unwrap();
    (r, s.sim.truth())
}

#[test]
fn align_configures_first_so_a_drifted_robot_aligns_as_the_clean_one() {
    let p = seed_profile();
    let (clean, _) = align_on(&p, "healthy", false);
    let (drifted, truth) = align_on(&p, "persisted_params", false);
    assert!(drifted.ok(), "{drifted:#?}");
    assert!(drifted.configuration.applied);
    assert!(drifted.configuration.written > clean.configuration.written);
    assert_eq!(drifted.corners, clean.corners);
    assert_eq!(truth.modules.len(), 4);
    for m in &truth.modules {
        assert!(m.angle_rad.to_degrees().abs() < 2.0, "{m:?}");
    }
    // --no-configure on the drifted robot: P 0 = 0, so no wheel is brought to 0 (the
    // scenario's modules power up away from it) and the report says it did not configure.
    let (wild, _) = align_on(&p, "persisted_params", true);
    assert!(!wild.configuration.applied);
    assert_eq!(wild.configuration.written, 0);
    assert!(!wild.ok(), "{wild:#?}");
}

fn check_on(p: &Profile, scenario: &str) -> check::CheckReport {
    let mut s = robot(p, scenario);
    let opts = check::CheckOptions {
        arm: true,
        ..check::CheckOptions::default()
    };
    with_rig(p, &mut s, |rig| check::check(rig, &opts, &mut Quiet)).unwrap()
}

#[test]
fn check_arm_on_a_drifted_robot_is_the_clean_robots_check() {
    let p = seed_profile();
    let clean = check_on(&p, "healthy");
    let drifted = check_on(&p, "persisted_params");
    assert!(drifted.ok(), "{drifted:#?}");
    let shape = |r: &check::CheckReport| -> Vec<(String, check::CheckStatus, String)> {
        r.checks
            .iter()
            .map(|c| {
                // The configure check says how much it wrote: that is the difference.
                let detail = if c.name == "configure" {
                    String::new()
                } else {
                    c.detail.clone()
                };
                (c.name.clone(), c.status, detail)
            })
            .collect()
    };
    assert_eq!(shape(&drifted), shape(&clean));
    assert_eq!(drifted.checks[0].name, "configure");
}

fn drive_on(p: &Profile, scenario: &str, no_configure: bool) -> (DriveReport, sim::Truth) {
    let mut s = robot(p, scenario);
    let mut src = Script::parse(
        "0 arm\n0.3 drive 0.5 0 0\n1.3 drive 0 0.5 0.3\n2.3 stop\n",
        "square",
    )
    .unwrap();
    let cfg = DriveConfig {
        duration: Some(Duration::from_secs(3)),
        no_configure,
        ..DriveConfig::default()
    };
    let report = with_rig(p, &mut s, |rig| {
        DriveLoop::new(p, cfg)
            .unwrap()
            .run(rig, &mut src, &mut Quiet, &mut |_| {})
    })
    .unwrap();
    (report, s.sim.truth())
}

#[test]
fn drive_on_a_drifted_robot_drives_as_the_clean_robot() {
    let p = seed_profile();
    let (clean, clean_truth) = drive_on(&p, "healthy", false);
    let (drifted, drifted_truth) = drive_on(&p, "persisted_params", false);
    assert_eq!(drifted.arms, 1);
    assert!(drifted.fault.is_none(), "{drifted:#?}");
    assert!(drifted.configuration.as_ref().unwrap().applied);
    assert!(
        clean_truth.pose.x > 0.15,
        "the clean robot drove: {clean_truth:?}"
    );
    assert_eq!(drifted.pose, clean.pose);
    assert_eq!(drifted_truth.pose, clean_truth.pose);
    // Unconfigured, it does not go where it is told.
    let (_, wild) = drive_on(&p, "persisted_params", true);
    let off = (wild.pose.x - clean_truth.pose.x).hypot(wild.pose.y - clean_truth.pose.y);
    assert!(
        off > 0.2,
        "unconfigured drive ended {off} m from the clean one"
    );
}

#[test]
fn a_spark_that_cannot_be_configured_is_named_with_the_reason_and_nothing_moves() {
    let p = seed_profile();
    // Legacy firmware (fw 24 answers none of the fw-25 parameter frames).
    let mut s = robot(&p, "legacy_firmware");
    let r = configure_on(&p, &mut s, ConfigureOptions::default());
    assert!(!r.ok());
    let bad: Vec<&configure::ControllerReport> = r.sparks.iter().filter(|c| !c.ok).collect();
    assert!(!bad.is_empty());
    for c in &bad {
        assert!(
            c.problems.iter().any(|p| p.contains("legacy firmware")),
            "{c:#?}"
        );
    }
    assert!(r.sparks.iter().any(|c| c.ok), "the others are configured");
    let e = with_rig(&p, &mut s, |rig| {
        step::step(
            rig,
            &StepOptions {
                arm: true,
                ..StepOptions::default()
            },
            &mut Quiet,
        )
    })
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("refusing to move") && e.contains("legacy firmware"),
        "{e}"
    );
    assert!(e.contains(&bad[0].role), "{e}");
    // A missing SPARK: nothing heard from it.
    let mut s = robot(&p, "missing");
    let r = configure_on(&p, &mut s, ConfigureOptions::default());
    let c = controller(&r, "front_left.drive");
    assert!(!c.ok);
    assert!(
        c.problems.iter().any(|p| p.contains("nothing heard")),
        "{c:#?}"
    );
}

#[test]
fn a_refused_write_reports_revs_result_code() {
    // A gain the SPARK refuses: REV's result code 4 (Invalid) for a non-finite float.
    let mut p = seed_profile();
    p.spin.kp = f64::NAN;
    let mut s = robot(&p, "healthy");
    let r = configure_on(&p, &mut s, ConfigureOptions::default());
    assert!(!r.ok());
    let spin = controller(&r, "front_left.spin");
    let p0 = param(spin, "P 0");
    assert_eq!(p0.status, ParamStatus::Failed);
    let why = p0.problem.as_deref().unwrap();
    assert!(why.contains("result code 4"), "{why}");
    assert!(
        controller(&r, "front_left.drive").ok,
        "the drive motors were fine"
    );
}

/// A SPARK that has seen a roboRIO reports `PRIMARY_HEARTBEAT_LOCK` in `STATUS_0`; when one also
/// stops answering, the reason says it is locked (REV-Specs: "will ignore the Secondary
/// Heartbeat until it is power cycled").
#[test]
fn a_silent_spark_locked_to_a_roborio_is_reported_as_locked() {
    let p = seed_profile();
    let sc = Scenario::parse(
        "locked.toml",
        "[[fault]]\nkind = \"roborio_present\"\n[[fault]]\nkind = \"bus_silent_after_ms\"\ndevice = \"spark:8\"\nms = 500\n",
    )
    .unwrap();
    let mut s = sim::in_process(sim_spec(&p).unwrap(), &sc).unwrap();
    let r = with_rig(&p, &mut s, |rig| {
        // Hear it (locked) before it falls silent.
        rig.pump(Duration::from_millis(600)).unwrap();
        assert!(
            rig.telemetry.sparks[&8]
                .status0
                .is_some_and(|(st, _)| st.primary_heartbeat_lock)
        );
        configure::configure(rig, &ConfigureOptions::default(), &mut Quiet)
    })
    .unwrap();
    let c = controller(&r, "front_left.spin");
    assert!(!c.ok);
    assert!(
        c.problems
            .iter()
            .any(|p| p.contains("no response") && p.contains("PRIMARY_HEARTBEAT_LOCK")),
        "{c:#?}"
    );
}
