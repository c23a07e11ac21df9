//! `offsets` warnings and `offsets --write --write-device` when something fails, with a fake
//! `CancoderBackend` where CTRE hardware is missing: a CANcoder that refuses a write (or the
//! restore), a magnet reported orange or red, and a profile that cannot be written. The promise
//! (README, "offsets --write --write-device"): if any CANcoder or the profile cannot be written,
//! the CANcoders already written get their previous `MagnetOffset` back, and nothing is
//! half-written.
#![allow(clippy::float_cmp)] // a MagnetOffset read back is the value written, bit for bit

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Duration;

use swerve_bringup::bringup::Quiet;
use swerve_bringup::bringup::offsets::{self, OffsetsOptions, OffsetsReport};
use swerve_bringup::bringup::rig::Rig;
use swerve_bringup::bringup::safety::{ArmGuard, StopFlag};
use swerve_bringup::cli::common::sim_spec;
use swerve_bringup::devices::ctre_phoenix::{
    CancoderBackend, CancoderReading, CtreError, FirmwareVersion, MagnetConfig, MagnetHealth,
};
use swerve_bringup::profile::{self, Profile};
use swerve_bringup::sim::{self, InProcessSim, Scenario, SimCancoders};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The simulator's CANcoders with injected failures.
struct Faulty {
    inner: SimCancoders,
    /// `(id, n)`: the n-th configuration write (1-based) to CANcoder `id` fails.
    fail_write: Vec<(u8, usize)>,
    writes: BTreeMap<u8, usize>,
    /// Magnet health to report instead of the simulator's, by ID.
    health: BTreeMap<u8, MagnetHealth>,
}

impl Faulty {
    fn new(inner: SimCancoders) -> Self {
        Self {
            inner,
            fail_write: Vec::new(),
            writes: BTreeMap::new(),
            health: BTreeMap::new(),
        }
    }
}

impl CancoderBackend for Faulty {
    fn name(&self) -> &'static str {
        "faulty sim"
    }
    fn now(&self) -> Duration {
        self.inner.now()
    }
    fn read(&mut self, id: u8) -> Result<CancoderReading, CtreError> {
        let mut r = self.inner.read(id)?;
        if let Some(h) = self.health.get(&id) {
            r.magnet_health = *h;
        }
        Ok(r)
    }
    fn config(&mut self, id: u8) -> Result<MagnetConfig, CtreError> {
        self.inner.config(id)
    }
    fn write_config(&mut self, id: u8, config: &MagnetConfig) -> Result<(), CtreError> {
        let n = self.writes.entry(id).or_default();
        *n += 1;
        if self.fail_write.contains(&(id, *n)) {
            return Err(CtreError::Phoenix {
                device: "CANcoder",
                id,
                bus: "sim".into(),
                code: -1001,
                name: "CAN frame not received (injected)".into(),
                action: "writing MagnetSensor configs".into(),
            });
        }
        self.inner.write_config(id, config)
    }
    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.inner.firmware(id)
    }
}

fn seed_profile_at(dir: &Path) -> (PathBuf, Profile) {
    let path = dir.join("robot.toml");
    std::fs::copy(root().join("profiles/a05annex-mk4-2022.toml"), &path).unwrap();
    let p = profile::load(&path).unwrap().profile;
    (path, p)
}

fn robot(p: &Profile, scenario: &str) -> InProcessSim {
    let sc = Scenario::parse("t.toml", scenario).unwrap();
    let s = sim::in_process(sim_spec(p).unwrap(), &sc).unwrap();
    s.sim.lock().align_wheels_forward_by_hand();
    s
}

fn measure(p: &Profile, s: &mut InProcessSim, cc: &mut dyn CancoderBackend) -> OffsetsReport {
    let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(p), StopFlag::new());
    let mut rig = Rig::new(guard, p, Some(cc));
    offsets::offsets(&mut rig, &OffsetsOptions::default(), &mut Quiet).unwrap()
}

/// The CANcoder IDs of the report's corners, in report order.
fn ids(p: &Profile, r: &OffsetsReport) -> Vec<u8> {
    r.corners
        .iter()
        .map(|c| offsets::device_offset_target(p.corner(&c.corner).unwrap()).unwrap())
        .collect()
}

fn magnet_offsets(cc: &mut dyn CancoderBackend, ids: &[u8]) -> Vec<f64> {
    ids.iter()
        .map(|id| cc.config(*id).unwrap().magnet_offset_rotations)
        .collect()
}

#[test]
fn a_cancoder_that_refuses_the_write_rolls_back_the_ones_already_written() {
    let dir = tempfile::tempdir().unwrap();
    let (path, p) = seed_profile_at(dir.path());
    let before_text = std::fs::read(&path).unwrap();
    let mut s = robot(&p, "seed = 1");
    let mut cc = Faulty::new(s.sim.cancoders());
    let report = measure(&p, &mut s, &mut cc);
    let ids = ids(&p, &report);
    assert_eq!(ids.len(), 4);
    let before = magnet_offsets(&mut cc, &ids);
    // The third corner's CANcoder refuses: the first two were written and must be restored.
    cc.fail_write = vec![(ids[2], 1)];
    let e = offsets::write_calibration(Some(&mut cc), &p, &path, &report, true).unwrap_err();
    assert!(
        e.contains(&report.corners[2].corner),
        "names the corner: {e}"
    );
    assert!(e.contains("injected"), "says why: {e}");
    assert!(e.contains("nothing was written to the profile"), "{e}");
    assert!(e.contains("have their previous MagnetOffset back"), "{e}");
    assert_eq!(cc.writes.get(&ids[0]), Some(&2), "written, then restored");
    assert_eq!(cc.writes.get(&ids[3]), None, "never reached");
    assert_eq!(magnet_offsets(&mut cc, &ids), before);
    assert_eq!(
        std::fs::read(&path).unwrap(),
        before_text,
        "profile untouched"
    );
    assert!(!dir.path().join("robot.toml.bak").exists());
}

#[test]
fn a_restore_that_fails_is_named_with_what_to_set_by_hand() {
    let dir = tempfile::tempdir().unwrap();
    let (path, p) = seed_profile_at(dir.path());
    let mut s = robot(&p, "seed = 2");
    let mut cc = Faulty::new(s.sim.cancoders());
    let report = measure(&p, &mut s, &mut cc);
    let ids = ids(&p, &report);
    let before = magnet_offsets(&mut cc, &ids);
    // The second write fails, and so does putting the first one back.
    cc.fail_write = vec![(ids[1], 1), (ids[0], 2)];
    let e = offsets::write_calibration(Some(&mut cc), &p, &path, &report, true).unwrap_err();
    let first = &report.corners[0].corner;
    assert!(
        e.contains("could NOT restore the previous MagnetOffset of"),
        "{e}"
    );
    assert!(
        e.contains(&format!(
            "{first} (CANcoder {}: set MagnetOffset to",
            ids[0]
        )),
        "{e}"
    );
    assert!(e.contains("Tuner X"), "{e}");
    let after = magnet_offsets(&mut cc, &ids);
    assert_ne!(after[0], before[0], "the first really kept the new offset");
    assert_eq!(after[1..], before[1..]);
}

#[test]
fn a_profile_that_cannot_be_written_rolls_back_every_cancoder() {
    let dir = tempfile::tempdir().unwrap();
    let (path, p) = seed_profile_at(dir.path());
    let before_text = std::fs::read(&path).unwrap();
    // The backup cannot be made: `robot.toml.bak` is a directory with a file in it (this works
    // for root too, unlike a read-only directory).
    let bak = dir.path().join("robot.toml.bak");
    std::fs::create_dir(&bak).unwrap();
    std::fs::write(bak.join("keep"), "x").unwrap();
    let mut s = robot(&p, "seed = 3");
    let mut cc = Faulty::new(s.sim.cancoders());
    let report = measure(&p, &mut s, &mut cc);
    let ids = ids(&p, &report);
    let before = magnet_offsets(&mut cc, &ids);
    let e = offsets::write_calibration(Some(&mut cc), &p, &path, &report, true).unwrap_err();
    assert!(e.contains("backup"), "{e}");
    assert!(
        e.contains("the CANcoders' previous MagnetOffset was restored"),
        "{e}"
    );
    for id in &ids {
        assert_eq!(
            cc.writes.get(id),
            Some(&2),
            "CANcoder {id}: written, then restored"
        );
    }
    assert_eq!(magnet_offsets(&mut cc, &ids), before);
    assert_eq!(
        std::fs::read(&path).unwrap(),
        before_text,
        "profile untouched"
    );
}

#[test]
fn when_everything_can_be_written_the_devices_and_the_profile_agree() {
    let dir = tempfile::tempdir().unwrap();
    let (path, p) = seed_profile_at(dir.path());
    let mut s = robot(&p, "seed = 4");
    let mut cc = Faulty::new(s.sim.cancoders());
    let report = measure(&p, &mut s, &mut cc);
    let ids = ids(&p, &report);
    let (w, dev) = offsets::write_calibration(Some(&mut cc), &p, &path, &report, true).unwrap();
    assert!(w.changed);
    assert_eq!(dev.len(), 4);
    for (d, id) in dev.iter().zip(&ids) {
        assert_eq!(d.id, *id);
        assert!(d.reading_after_rotations.abs() < 2.0 / 4096.0, "{d:?}");
    }
    let text = std::fs::read_to_string(&path).unwrap();
    assert_eq!(text.matches("offset_convention = \"device\"").count(), 4);
    // Measured again through the written profile: the devices hold the offsets, no warnings.
    let p2 = profile::load(&path).unwrap().profile;
    let again = measure(&p2, &mut s, &mut cc);
    assert!(again.ok(), "{again:#?}");
}

#[test]
fn offsets_warn_on_an_orange_or_red_magnet_and_on_an_offset_of_exactly_0() {
    let dir = tempfile::tempdir().unwrap();
    let (_, p) = seed_profile_at(dir.path());
    // front_left's encoder reads exactly 0 with the wheel forward.
    let mut sim = robot(
        &p,
        "seed = 5\n[true_offset_rotations]\nfront_left = 0.0\nfront_right = 0.3765\n\
         back_left = 0.8130\nback_right = 0.6211\n",
    );
    let mut cc = Faulty::new(sim.sim.cancoders());
    let id = |corner: &str| offsets::device_offset_target(p.corner(corner).unwrap()).unwrap();
    cc.health.insert(id("front_right"), MagnetHealth::Orange);
    cc.health.insert(id("back_left"), MagnetHealth::Red);
    let report = measure(&p, &mut sim, &mut cc);
    let warnings = |corner: &str| {
        report
            .corners
            .iter()
            .find(|c| c.corner == corner)
            .unwrap()
            .warnings
            .clone()
    };
    let w = warnings("front_left");
    assert!(w.iter().any(|w| w.contains("exactly 0")), "{w:?}");
    let w = warnings("front_right");
    assert!(
        w.iter().any(|w| w.contains("magnet health orange")),
        "{w:?}"
    );
    assert!(!w.iter().any(|w| w.contains("exactly 0")), "{w:?}");
    let w = warnings("back_left");
    assert!(w.iter().any(|w| w.contains("magnet health red")), "{w:?}");
    let br = warnings("back_right");
    assert!(
        br.iter()
            .all(|w| !w.contains("magnet") && !w.contains("exactly 0")),
        "a healthy corner: {br:?}"
    );
    assert!(!report.ok());
    let corner = |name: &str| report.corners.iter().find(|c| c.corner == name).unwrap();
    assert_eq!(
        corner("front_right").magnet_health,
        Some(MagnetHealth::Orange)
    );
    assert_eq!(corner("back_left").magnet_health, Some(MagnetHealth::Red));
}
