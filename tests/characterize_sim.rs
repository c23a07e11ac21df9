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
        eprintln!("{} fit {:.4} {:.4} {:.5} truth {:.4} {:.4} {:.5} r2 {:.3} {:?}", m.corner, m.ks, m.kv, m.ka, truth.ks, truth.kv, truth.ka, m.r2, m.warnings);
        assert!(within(m.ks, truth.ks, 5.0), "{}: kS {} vs {}", m.corner, m.ks, truth.ks);
        assert!(within(m.kv, truth.kv, 5.0), "{}: kV {} vs {}", m.corner, m.kv, truth.kv);
        assert!(within(m.ka, truth.ka, 15.0), "{}: kA {} vs {}", m.corner, m.ka, truth.ka);
        assert!(m.valid, "{:?}", m.warnings);
    }
    let g = r.gains.as_ref().unwrap();
    eprintln!("{g:?}");
}
