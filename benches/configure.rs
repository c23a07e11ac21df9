//! How long `configure` takes for the 8 SPARKs of the seed robot (issue 10: "goal ≤ 0.5 s on a
//! quiet bus", a benchmark figure, never a timed test).
//!
//! `cargo bench --bench configure` measures, against the simulator running in real time in its
//! own thread (the robot `swerve sim` plays, on an in-memory bus with nothing else loading it):
//! * `fresh_8_sparks` — factory-fresh SPARKs (REV's default column): read every parameter the
//!   tool sets, write the ones that differ (each `PARAMETER_WRITE` waits for its response), read
//!   them back — what `swerve configure` and the first arm of `drive` do on a new robot;
//! * `configured_8_sparks` — SPARKs that already hold the configuration: read and compare only
//!   — what `step`, `align`, `check --arm` and every later arm of `drive` cost;
//! * `dry_run_8_sparks` — `configure --dry-run` on factory-fresh SPARKs.
//!
//! The simulator answers a request as soon as its thread sees it, so these figures are the
//! tool's side: a real bus adds each frame's time on the wire and the SPARK's own handling.
//! Before measuring, `main` counts the frames of one fresh configuration on the in-process
//! simulator and prints what they occupy on a 1 Mbit/s bus with worst-case bit stuffing
//! (`can::load::frame_bits`), which is the floor a real bus cannot beat. There is no peer to
//! run beside it on this machine: REV's own configuration path (`REVLib`) runs only on a roboRIO.

use std::path::PathBuf;

use divan::Bencher;
use swerve_bringup::bringup::Quiet;
use swerve_bringup::bringup::configure::{self, ConfigureOptions, ConfigureReport};
use swerve_bringup::bringup::rig::Rig;
use swerve_bringup::bringup::safety::{ArmGuard, StopFlag};
use swerve_bringup::can::load::{FRC_BITRATE, frame_bits};
use swerve_bringup::can::{Bus, MemBus};
use swerve_bringup::cli::common::sim_spec;
use swerve_bringup::profile::{self, Profile};
use swerve_bringup::sim::{self, RealtimeSim, Scenario};

fn main() {
    wire_floor();
    divan::main();
}

fn seed_profile() -> Profile {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("profiles/a05annex-mk4-2022.toml");
    profile::load(&path)
        .expect("the seed profile loads")
        .profile
}

fn configure_on(p: &Profile, bus: &mut MemBus, opts: ConfigureOptions) -> ConfigureReport {
    let guard = ArmGuard::new(bus, &Rig::profile_sparks(p), StopFlag::new());
    let mut rig = Rig::new(guard, p, None);
    let r = configure::configure(&mut rig, &opts, &mut Quiet).expect("configure runs");
    assert!(
        r.ok() || opts.dry_run,
        "configure failed: {:?}",
        r.failures()
    );
    r
}

const WRITE: ConfigureOptions = ConfigureOptions {
    dry_run: false,
    persist: false,
};
const DRY_RUN: ConfigureOptions = ConfigureOptions {
    dry_run: true,
    persist: false,
};

/// The frames one configuration of 8 factory-fresh SPARKs puts on the bus, and their time on
/// a 1 Mbit/s wire (worst-case stuffing), printed once.
fn wire_floor() {
    let p = seed_profile();
    let mut s = sim::in_process(sim_spec(&p).unwrap(), &Scenario::default()).unwrap();
    // A second endpoint hears everything without stepping the robot.
    let mut tap = s.hub.endpoint_with_capacity("tap", 1 << 16);
    let r = configure_on(&p, &mut s.bus, WRITE);
    let (mut frames, mut bits) = (0u64, 0u64);
    while let Ok(Some(f)) = tap.recv(std::time::Duration::ZERO) {
        // Only the configuration's own frames: requests to a SPARK and their answers (the
        // periodic status frames are on the bus whether or not anyone configures).
        if is_parameter_frame(&f) {
            frames += 1;
            bits += u64::from(frame_bits(&f));
        }
    }
    println!(
        "configure, 8 factory-fresh SPARKs: {} parameters written; {frames} parameter frames \
         (requests and answers) = {:.1} ms of a {} Mbit/s bus with worst-case bit stuffing",
        r.written,
        bits as f64 / f64::from(FRC_BITRATE) * 1000.0,
        FRC_BITRATE / 1_000_000
    );
}

/// A SPARK parameter request or answer (REV-Specs `spark-frames-2.0.0`:
/// `READ_PARAMETER_n_AND_n+1` and its reply, `PARAMETER_WRITE`, `PARAMETER_WRITE_RESPONSE`).
fn is_parameter_frame(f: &swerve_bringup::can::Frame) -> bool {
    use swerve_bringup::devices::rev::{self, SparkMessage};
    rev::decode(f).is_ok_and(|d| {
        matches!(
            d.message,
            SparkMessage::ParameterPairRequest { .. }
                | SparkMessage::ParameterPair { .. }
                | SparkMessage::ParameterWrite { .. }
                | SparkMessage::ParameterWriteResponse(_)
        )
    })
}

fn realtime(p: &Profile) -> RealtimeSim {
    RealtimeSim::start(sim_spec(p).unwrap(), &Scenario::default()).unwrap()
}

#[divan::bench(sample_count = 20, sample_size = 1)]
fn fresh_8_sparks(b: Bencher) {
    let p = seed_profile();
    b.with_inputs(|| realtime(&p))
        .bench_local_refs(|s| configure_on(&p, &mut s.bus, WRITE));
}

#[divan::bench(sample_count = 20, sample_size = 1)]
fn configured_8_sparks(b: Bencher) {
    let p = seed_profile();
    b.with_inputs(|| {
        let mut s = realtime(&p);
        configure_on(&p, &mut s.bus, WRITE);
        s
    })
    .bench_local_refs(|s| configure_on(&p, &mut s.bus, WRITE));
}

#[divan::bench(sample_count = 20, sample_size = 1)]
fn dry_run_8_sparks(b: Bencher) {
    let p = seed_profile();
    b.with_inputs(|| realtime(&p))
        .bench_local_refs(|s| configure_on(&p, &mut s.bus, DRY_RUN));
}
