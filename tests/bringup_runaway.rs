//! Issue 12: an inverted spin motor on a robot whose spin loop closes on the absolute encoder
//! (the shipped Kraken profile: each spin Talon FX's `PositionVoltage` loop reads its CANcoder)
//! is positive feedback: closed, the loop runs the module away. These tests play it on the
//! project's own simulated robot (`--sim`) and read the simulator's true module angle while the
//! procedures run:
//! * `check` diagnoses it as the SPARK robot's `inverted_spin` (the wiring map moves that motor
//!   open-loop and asks the gyro), not as a noisy or frozen encoder, and never closes that
//!   corner's loop: the module turns no more than the map's own bounded moves;
//! * `step` alone (no wiring map first) stops the runaway at once and says so;
//! * on the SPARK robot (its loop on the motor's own encoder reaches its setpoint even when the
//!   motor is inverted) nothing is called a runaway.

use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use swerve_bringup::bringup::check::{self, CheckOptions, CheckStatus};
use swerve_bringup::bringup::heading::Pigeon2Heading;
use swerve_bringup::bringup::rig::{Rig, wrap_pi};
use swerve_bringup::bringup::safety::{ArmGuard, StopFlag};
use swerve_bringup::bringup::step::{self, StepOptions};
use swerve_bringup::bringup::{Event, Observer, Quiet};
use swerve_bringup::cli::common::sim_spec;
use swerve_bringup::profile::{self, Profile};
use swerve_bringup::sim::{self, InProcessSim, Scenario, SimHandle};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn kraken() -> Profile {
    profile::load(&root().join("profiles/mk4i-kraken-pigeon2.toml"))
        .unwrap()
        .profile
}

fn robot(p: &Profile, scenario: &str) -> InProcessSim {
    let sc = Scenario::load(&root().join("tests/scenarios").join(scenario)).unwrap();
    sim::in_process(sim_spec(p).unwrap(), &sc).unwrap()
}

/// How far one corner's module really turned (the simulator's truth, unwrapped), sampled at
/// every event a procedure reports (every control cycle of `step` and of `check`'s motion
/// checks; the wiring map's moves only where its phases change): the farthest from where it
/// started, degrees.
#[derive(Clone)]
struct Excursion {
    sim: SimHandle,
    corner: String,
    /// Start, latest (unwrapped), farthest from the start (radians).
    at: Arc<Mutex<Option<(f64, f64, f64)>>>,
}

impl Excursion {
    fn new(sim: &SimHandle, corner: &str) -> Self {
        Self {
            sim: sim.clone(),
            corner: corner.to_string(),
            at: Arc::new(Mutex::new(None)),
        }
    }

    fn sample(&self) {
        let truth = self.sim.truth();
        let a = truth
            .modules
            .iter()
            .find(|m| m.corner.name() == self.corner)
            .unwrap_or_else(|| panic!("no module {} in {:?}", self.corner, truth.modules))
            .angle_rad;
        let mut at = self.at.lock().unwrap();
        *at = Some(match *at {
            None => (a, a, 0.0),
            Some((start, last, far)) => {
                let now = last + wrap_pi(a - wrap_pi(last));
                (start, now, far.max((now - start).abs()))
            }
        });
    }

    fn farthest_deg(&self) -> f64 {
        self.at.lock().unwrap().map_or(0.0, |x| x.2.to_degrees())
    }
}

/// Runs `f` on a rig over the simulated CTRE robot (Talon FXs, CANcoders, the Pigeon 2, all the
/// project's own models), with an observer sampling `watch`'s true angle at every event.
fn on_kraken<T>(
    scenario: &str,
    watch: &str,
    f: impl FnOnce(&mut Rig<'_>, &mut dyn Observer) -> T,
) -> (T, f64) {
    let p = kraken();
    let profile::GyroKind::Pigeon2 { id } = p.gyro.kind else {
        panic!("the CTRE robot has a Pigeon 2");
    };
    let mut s = robot(&p, scenario);
    let ex = Excursion::new(&s.sim, watch);
    let mut cc = s.sim.cancoders();
    let mut talons = s.sim.talons();
    let pigeon = Pigeon2Heading::new(id, Box::new(s.sim.pigeon2()));
    let out = {
        let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(&p), StopFlag::new())
            .with_talons(&mut talons, &Rig::profile_talons(&p));
        let mut rig = Rig::new(guard, &p, Some(&mut cc)).with_heading(pigeon);
        let e = ex.clone();
        let mut obs = move |_: &Event<'_>| e.sample();
        f(&mut rig, &mut obs)
    };
    ex.sample();
    (out, ex.farthest_deg())
}

/// `check --sim --arm` on the Kraken robot with `talonfx/inverted_spin.toml` (`front_left`'s spin
/// Talon FX turns the module the other way): `wiring.front_left` gets the SPARK robot's verdict
/// (`inverted_spin`, the gyro telling the spin motor from the encoder), not `noisy_encoder` or
/// `frozen_encoder` (what a runaway under its own loop looked like); its step is not run, its
/// drive check skipped, and through the step and the motion checks its module truly stays where
/// the wiring map left it (measured: within 3° of its start), where closing the loop spun it
/// round.
#[test]
fn check_names_a_talons_inverted_spin_motor_and_never_closes_its_runaway_loop() {
    let (r, farthest) = on_kraken("talonfx/inverted_spin.toml", "front_left", |rig, obs| {
        let opts = CheckOptions {
            arm: true,
            ..CheckOptions::default()
        };
        check::check(rig, &opts, obs).unwrap()
    });
    let row = |name: &str| {
        r.checks
            .iter()
            .find(|c| c.name == name)
            .unwrap_or_else(|| panic!("no {name}: {:#?}", r.checks))
    };
    let all = format!("{:#?}", r.checks);
    let w = row("wiring.front_left");
    assert_eq!(w.status, CheckStatus::Fail, "{all}");
    assert!(w.detail.contains("inverted_spin at front_left"), "{all}");
    assert!(w.detail.contains("an inverted spin motor fits"), "{all}");
    assert!(
        !w.detail.contains("noisy") && !w.detail.contains("frozen"),
        "{all}"
    );
    let st = row("step.front_left");
    assert_eq!(st.status, CheckStatus::Fail, "{all}");
    assert!(st.detail.contains("not run"), "{all}");
    assert_eq!(
        row("drive_direction.front_left").status,
        CheckStatus::Skip,
        "{all}"
    );
    for c in ["front_right", "back_left", "back_right"] {
        for g in ["wiring", "step", "drive_direction"] {
            assert_eq!(
                row(&format!("{g}.{c}")).status,
                CheckStatus::Pass,
                "{g}.{c}: {all}"
            );
        }
    }
    // What the CLI turns into exit 1: a failed check.
    assert!(r.checks.iter().any(|c| c.status == CheckStatus::Fail));
    eprintln!("front_left truly turned at most {farthest:.0}° from its start");
    assert!(
        farthest < 45.0,
        "front_left truly turned {farthest:.0}° away"
    );
}

/// `step --sim --arm` alone on the same robot (no wiring map to warn it): the runaway stop sees
/// `front_left`'s module move away from its target under its own loop and holds it at neutral,
/// naming the corner and the fix; it truly turned a bounded angle (the stop fires 30° past the
/// start error, and the module coasts after: measured 79° from its start in all), where the
/// loop alone turns it without end.
/// The other corners step as usual.
#[test]
fn step_stops_a_runaway_spin_loop_at_once_and_names_it() {
    let (r, farthest) = on_kraken("talonfx/inverted_spin.toml", "front_left", |rig, obs| {
        let opts = StepOptions {
            arm: true,
            ..StepOptions::default()
        };
        step::step(rig, &opts, obs).unwrap()
    });
    for c in &r.corners {
        if c.corner == "front_left" {
            assert!(!c.passed, "{c:#?}");
            let run = c
                .problems
                .iter()
                .find(|p| p.starts_with("runaway at front_left"))
                .unwrap_or_else(|| panic!("no runaway named: {c:#?}"));
            assert!(run.contains("spin_inverted"), "{run}");
        } else {
            assert!(c.passed, "{c:#?}");
        }
    }
    eprintln!("front_left truly turned at most {farthest:.0}° from its start");
    assert!(
        farthest < 120.0,
        "front_left truly turned {farthest:.0}° away"
    );
}

/// The runaway stop watches a loop on the motor's own encoder on that encoder: a SPARK's spin
/// loop with the motor inverted turns the module the wrong way but reaches its setpoint, which
/// is no runaway; the step fails as it always did (wrong way), and no stop is reported.
#[test]
fn a_spark_loop_turning_the_wrong_way_is_not_called_a_runaway() {
    let p = profile::load(&root().join("profiles/a05annex-mk4-2022.toml"))
        .unwrap()
        .profile;
    let mut s = robot(&p, "inverted_spin.toml");
    let mut cc = s.sim.cancoders();
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(&p), StopFlag::new());
    let mut rig = Rig::new(guard, &p, Some(&mut cc));
    let opts = StepOptions {
        arm: true,
        ..StepOptions::default()
    };
    let r = step::step(&mut rig, &opts, &mut Quiet).unwrap();
    let fl = r.corners.iter().find(|c| c.corner == "front_left").unwrap();
    assert!(!fl.passed, "{fl:#?}");
    assert_eq!(fl.direction_ok, Some(false), "{fl:#?}");
    assert!(
        r.corners
            .iter()
            .all(|c| c.problems.iter().all(|p| !p.contains("runaway"))),
        "{r:#?}"
    );
}

/// The brief's command, `swerve check --sim --arm --profile profiles/mk4i-kraken-pigeon2.toml
/// --scenario tests/scenarios/talonfx/inverted_spin.toml --json`: exit 1, `wiring.front_left`
/// fails with the inversion verdict, and its step says it was not run.
#[test]
fn cli_check_on_the_kraken_robot_diagnoses_the_inverted_spin_motor_and_exits_1() {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_swerve"))
        .current_dir(dir.path())
        .args(["check", "--sim", "--arm", "--json", "--profile"])
        .arg(root().join("profiles/mk4i-kraken-pigeon2.toml"))
        .arg("--scenario")
        .arg(root().join("tests/scenarios/talonfx/inverted_spin.toml"))
        .env("SWERVE_QUIET", "1")
        .env_remove("SWERVE_PROFILE")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let detail = |name: &str| {
        v["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == name)
            .map_or_else(
                || panic!("no {name}: {v}"),
                |c| (c["status"].to_string(), c["detail"].to_string()),
            )
    };
    let (status, wiring) = detail("wiring.front_left");
    assert_eq!(status, "\"fail\"", "{wiring}");
    assert!(wiring.contains("inverted_spin at front_left"), "{wiring}");
    let (status, step) = detail("step.front_left");
    assert_eq!(status, "\"fail\"", "{step}");
    assert!(step.contains("not run"), "{step}");
}
