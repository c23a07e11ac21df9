//! `characterize` on the in-process simulated seed robot: what it finds against the simulator's
//! truth (`tests/scenarios/truth.toml`, the motor model's kS/kV/kA: `sim::motor`).

use std::path::PathBuf;

use swerve_bringup::bringup::Quiet;
use swerve_bringup::bringup::characterize::{self, Kind, Options};
use swerve_bringup::bringup::rig::Rig;
use swerve_bringup::bringup::safety::{ArmGuard, StopFlag};
use swerve_bringup::cli::common::sim_spec;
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

fn robot(p: &Profile, scenario: &str) -> InProcessSim {
    let sc = Scenario::load(&root().join("tests/scenarios").join(scenario)).unwrap();
    sim::in_process(sim_spec(p).unwrap(), &sc).unwrap()
}

fn with_rig<T>(p: &Profile, s: &mut InProcessSim, f: impl FnOnce(&mut Rig<'_>) -> T) -> T {
    let mut cc = s.sim.cancoders();
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(p), StopFlag::new());
    let mut rig = Rig::new(guard, p, Some(&mut cc));
    f(&mut rig)
}

fn within(got: f64, want: f64, pct: f64) -> bool {
    ((got - want) / want).abs() * 100.0 <= pct
}

/// The done-when: steer kS and kV within 5 %, kA within 15 % of the simulator's.
#[test]
fn steer_recovers_the_simulators_ks_kv_ka() {
    let p = seed_profile();
    let mut s = robot(&p, "truth.toml");
    let sp = characterize::sampling_profile(&p, Kind::Steer);
    let opts = Options {
        arm: true,
        ..Options::defaults(Kind::Steer)
    };
    let r = with_rig(&sp, &mut s, |rig| {
        characterize::feedforward(rig, Kind::Steer, &opts, &mut Quiet).unwrap()
    });
    let sim = s.sim.lock();
    for (m, c) in r.modules.iter().zip(&p.corners) {
        let truth = sim.motor_feedforward(c.spin_id).unwrap();
        eprintln!(
            "{} fit {:.4} {:.4} {:.5} truth {:.4} {:.4} {:.5} r2 {:.3} {:?}",
            m.corner, m.ks, m.kv, m.ka, truth.ks, truth.kv, truth.ka, m.r2, m.warnings
        );
        assert!(
            within(m.ks, truth.ks, 5.0),
            "{}: kS {} vs {}",
            m.corner,
            m.ks,
            truth.ks
        );
        assert!(
            within(m.kv, truth.kv, 5.0),
            "{}: kV {} vs {}",
            m.corner,
            m.kv,
            truth.kv
        );
        assert!(
            within(m.ka, truth.ka, 15.0),
            "{}: kA {} vs {}",
            m.corner,
            m.ka,
            truth.ka
        );
        assert!(m.valid, "{:?}", m.warnings);
    }
    let g = r.gains.as_ref().unwrap();
    eprintln!("{g:?}");
}

/// The done-when: `AdvantageKit`'s wheel-radius routine finds the scenario's 0.0495 m
/// (the profile says 0.0508) within 0.5 %.
#[test]
fn wheel_radius_finds_the_worn_wheels() {
    let p = seed_profile();
    let mut s = robot(&p, "truth.toml");
    let truth = s.sim.lock().wheel_radius_m();
    assert!((truth - 0.0495).abs() < 1e-12);
    let opts = characterize::WheelRadiusOptions {
        arm: true,
        on_floor: true,
        ..Default::default()
    };
    let navx = s.navx.as_ref().map(|port| {
        swerve_bringup::bringup::heading::NavxHeading::new(
            swerve_bringup::devices::navx::driver::NavxConfig::default(),
            port.make_opener(),
            "sim navX",
            s.clock.now(),
        )
    });
    let mut cc = s.sim.cancoders();
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(&p), StopFlag::new());
    let mut rig = Rig::new(guard, &p, Some(&mut cc));
    if let Some(h) = navx {
        rig = rig.with_heading(h);
    }
    let r = characterize::wheel_radius(&mut rig, &opts, &mut Quiet).unwrap();
    drop(rig);
    let got = r
        .wheel_radius_m
        .unwrap_or_else(|| panic!("{:?}", r.warnings));
    eprintln!("{r:?}");
    assert!(within(got, truth, 0.5), "{got} vs {truth}");
    assert!(r.gyro_turn_rad.unwrap() >= std::f64::consts::TAU);
    for (c, m) in &r.wheel_radius_per_module_m {
        assert!(within(*m, truth, 1.0), "{c}: {m}");
    }
}

/// Drive on the (simulated) floor: the drive motors' kS and kV against the simulator's, and a
/// velocity gain; the modules stay forward.
#[test]
fn drive_recovers_the_drive_motors_feedforward() {
    let p = seed_profile();
    let mut s = robot(&p, "truth.toml");
    let sp = characterize::sampling_profile(&p, Kind::Drive);
    let opts = Options {
        arm: true,
        on_floor: true,
        quasistatic_time: std::time::Duration::from_secs(4),
        ..Options::defaults(Kind::Drive)
    };
    let r = with_rig(&sp, &mut s, |rig| {
        characterize::feedforward(rig, Kind::Drive, &opts, &mut Quiet).unwrap()
    });
    let sim = s.sim.lock();
    for (m, c) in r.modules.iter().zip(&p.corners) {
        let truth = sim.motor_feedforward(c.drive_id).unwrap();
        eprintln!(
            "{} fit {:.4} {:.4} {:.5} truth {:.4} {:.4} {:.5}",
            m.corner, m.ks, m.kv, m.ka, truth.ks, truth.kv, truth.ka
        );
        assert!(
            within(m.ks, truth.ks, 10.0),
            "{}: kS {} vs {}",
            m.corner,
            m.ks,
            truth.ks
        );
        assert!(
            within(m.kv, truth.kv, 5.0),
            "{}: kV {} vs {}",
            m.corner,
            m.kv,
            truth.kv
        );
        assert!(
            within(m.ka, truth.ka, 15.0),
            "{}: kA {} vs {}",
            m.corner,
            m.ka,
            truth.ka
        );
    }
    let g = r.gains.as_ref().unwrap();
    assert!(
        g.kp > 0.0 && (g.kv - r.mean.unwrap().kv / 12.0).abs() < 1e-12,
        "{g:?}"
    );
    for m in sim.truth().modules {
        assert!(
            m.angle_rad.abs().to_degrees() < 3.0,
            "{:?} turned",
            m.corner
        );
    }
}

#[test]
fn drive_and_wheel_radius_refuse_without_the_floor_and_nothing_moves_unarmed() {
    let p = seed_profile();
    let mut s = robot(&p, "healthy.toml");
    let e = with_rig(&p, &mut s, |rig| {
        characterize::feedforward(
            rig,
            Kind::Drive,
            &Options {
                arm: true,
                ..Options::defaults(Kind::Drive)
            },
            &mut Quiet,
        )
        .unwrap_err()
    });
    assert!(e.to_string().contains("--on-floor"), "{e}");
    let e = with_rig(&p, &mut s, |rig| {
        characterize::feedforward(
            rig,
            Kind::Steer,
            &Options::defaults(Kind::Steer),
            &mut Quiet,
        )
        .unwrap_err()
    });
    assert!(e.to_string().contains("--arm"), "{e}");
    let e = with_rig(&p, &mut s, |rig| {
        characterize::wheel_radius(
            rig,
            &characterize::WheelRadiusOptions {
                arm: true,
                ..Default::default()
            },
            &mut Quiet,
        )
        .unwrap_err()
    });
    assert!(e.to_string().contains("--on-floor"), "{e}");
    for m in s.sim.truth().modules {
        assert!(m.speed_mps.abs() < 1e-9 && m.distance_m.abs() < 1e-9);
    }
}

/// A jammed module (friction beyond what the 20 A current limit can beat): each test ends
/// after 0.5 s at the limit without moving, and the fit says there is no data.
#[test]
fn a_jammed_module_ends_its_tests_and_gets_no_fit() {
    let p = seed_profile();
    let sc = Scenario::parse("jammed.toml", "[truth]\nsteer_friction_v = 6.0\n").unwrap();
    let mut s = sim::in_process(sim_spec(&p).unwrap(), &sc).unwrap();
    let sp = characterize::sampling_profile(&p, Kind::Steer);
    let opts = Options {
        arm: true,
        ..Options::defaults(Kind::Steer)
    };
    let t0 = s.clock.now();
    let r = with_rig(&sp, &mut s, |rig| {
        characterize::feedforward(rig, Kind::Steer, &opts, &mut Quiet).unwrap()
    });
    // Four tests cut short (the quasistatic ramp needs ~2.3 V to reach the limit) plus rests,
    // far under the 23 s they would take.
    assert!(s.clock.now().saturating_sub(t0) < std::time::Duration::from_secs(16));
    assert!(!r.ok());
    for m in &r.modules {
        assert!(!m.valid);
        assert!(
            m.warnings.iter().any(|w| w.contains("stalled")),
            "{:?}",
            m.warnings
        );
        assert!(
            m.warnings.iter().any(|w| w.contains("no quasistatic data")),
            "{:?}",
            m.warnings
        );
    }
    assert!(r.gains.is_none());
}
