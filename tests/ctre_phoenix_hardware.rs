//! The Phoenix 6 backend on CTRE's *hardware* runtime (its own process: one runtime per process).
//!
//! Runs wherever CTRE's runtime is installed (see `tests/ctre_phoenix_sim.rs`): with no CANcoder
//! on a bus, every operation must come back with an error that names the CANcoder and the bus —
//! never hang or panic. A test against a real CANcoder is marked `#[ignore]` (needs hardware).

use std::sync::{Mutex, MutexGuard, OnceLock};

use swerve_bringup::devices::ctre_phoenix::phoenix::PhoenixBackend;
use swerve_bringup::devices::ctre_phoenix::{CancoderBackend, CtreError, MagnetConfig};

/// A SocketCAN interface name that cannot exist here.
const NO_SUCH_BUS: &str = "swnone0";

static BACKEND: OnceLock<Result<Mutex<PhoenixBackend>, String>> = OnceLock::new();

fn hardware(test: &str, bus: &str) -> Option<MutexGuard<'static, PhoenixBackend>> {
    let backend = BACKEND.get_or_init(|| {
        let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("ctre_phoenix_hardware");
        std::fs::create_dir_all(&dir).expect("scratch dir");
        std::env::set_current_dir(&dir).expect("enter scratch dir");
        match PhoenixBackend::open(bus) {
            Ok(b) => Ok(Mutex::new(b)),
            Err(CtreError::RuntimeUnavailable(why)) => Err(why),
            Err(other) => panic!("CTRE's hardware runtime was found but failed: {other}"),
        }
    });
    match backend {
        Ok(m) => Some(m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)),
        Err(why) => {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI must run the CTRE runtime tests, but: {why}"
            );
            eprintln!("SKIPPED {test}: CTRE's Phoenix 6 runtime is not available here: {why}");
            None
        }
    }
}

fn assert_not_responding(e: &CtreError, id: u8) {
    match e {
        CtreError::NotResponding {
            id: got,
            bus,
            detail,
            ..
        } => {
            assert_eq!(*got, id);
            assert_eq!(bus, NO_SUCH_BUS);
            assert!(
                detail.contains("no network interface `swnone0`"),
                "{detail}"
            );
            let msg = e.to_string();
            assert!(msg.contains("CANcoder 1 on swnone0: no response"), "{msg}");
        }
        other => panic!("expected NotResponding, got {other:?}"),
    }
}

#[test]
fn a_missing_bus_gives_errors_naming_the_cancoder_and_the_bus() {
    let Some(mut b) = hardware("missing_bus", NO_SUCH_BUS) else {
        return;
    };
    assert!(!b.is_simulation());
    assert_eq!(b.name(), "phoenix6 (swnone0)");
    assert_not_responding(&b.read(1).unwrap_err(), 1);
    assert_not_responding(&b.config(1).unwrap_err(), 1);
    assert_not_responding(&b.firmware(1).unwrap_err(), 1);
    assert_not_responding(&b.write_magnet_offset(1, 0.25).unwrap_err(), 1);
    // Invalid values are refused before anything is sent.
    let bad = MagnetConfig {
        magnet_offset_rotations: 2.0,
        ..MagnetConfig::FACTORY_DEFAULT
    };
    assert!(matches!(
        b.write_config(1, &bad),
        Err(CtreError::InvalidConfig(_))
    ));
}

#[test]
fn one_process_cannot_mix_hardware_and_simulation() {
    let Some(_b) = hardware("mixing", NO_SUCH_BUS) else {
        return;
    };
    let e = PhoenixBackend::open_simulation().unwrap_err();
    assert!(
        matches!(&e, CtreError::Unsupported(m) if m.contains("already loaded CTRE's hardware runtime")),
        "{e:?}"
    );
}

/// Needs a real CANcoder: set `SWERVE_CTRE_HW_BUS` (e.g. `can0`) and `SWERVE_CTRE_HW_ID`, then
/// `cargo test --test ctre_phoenix_hardware -- --ignored`.
#[test]
#[ignore = "needs a real CANcoder on a SocketCAN bus (SWERVE_CTRE_HW_BUS, SWERVE_CTRE_HW_ID)"]
fn a_real_cancoder_reads_sensibly() {
    let bus = std::env::var("SWERVE_CTRE_HW_BUS").expect("set SWERVE_CTRE_HW_BUS");
    let id: u8 = std::env::var("SWERVE_CTRE_HW_ID")
        .expect("set SWERVE_CTRE_HW_ID")
        .parse()
        .unwrap();
    let mut b = PhoenixBackend::open(&bus).expect("CTRE's runtime");
    let fw = b.firmware(id).unwrap();
    assert!(fw.major >= 23, "Phoenix 6 firmware expected, got {fw}");
    let config = b.config(id).unwrap();
    let r = b.read(id).unwrap();
    let x = config.discontinuity_point_rotations;
    assert!(r.absolute_position_rotations >= x - 1.0 && r.absolute_position_rotations < x);
    eprintln!("CANcoder {id} on {bus}: firmware {fw}, {config:?}, {r:?}");
}
