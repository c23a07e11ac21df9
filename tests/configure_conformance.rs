//! Every frame `swerve configure` sends or expects, checked against REV's own files
//! (`../shared/reference/rev/spark-frames-2.0.0-dev.11.json` and `SparkParameters-v0.1.2.md`),
//! read independently of the project's codec: the arbitration ID names a frame of REV's JSON,
//! the length and remote flag are the JSON's, and every signal, extracted with the JSON's bit
//! layout, carries what the configuration meant (parameter IDs and values of the plan, REV's
//! type code for each parameter, result codes 0, the persist magic number). Skips (saying so)
//! without `../shared`; under `CI` it must run.
#![allow(clippy::float_cmp)] // integer-valued signals, compared exactly on purpose

mod support;

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::time::Duration;

use serde_json::Value as Json;
use swerve_bringup::bringup::Quiet;
use swerve_bringup::bringup::configure::{self, ConfigureOptions, spark::Sparks};
use swerve_bringup::bringup::rig::Rig;
use swerve_bringup::bringup::safety::{ArmGuard, StopFlag};
use swerve_bringup::can::{Bus, Frame};
use swerve_bringup::cli::common::sim_spec;
use swerve_bringup::devices::rev;
use swerve_bringup::profile;
use swerve_bringup::sim::{self, Scenario};

use support::{json_value, reference};

/// REV's frames by base arbitration ID, with their names.
fn rev_frames() -> Option<BTreeMap<u32, (String, Json)>> {
    let path = reference("rev/spark-frames-2.0.0-dev.11.json")?;
    let doc: Json = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let mut out = BTreeMap::new();
    for section in ["periodicFrames", "nonPeriodicFrames"] {
        for (name, f) in doc[section].as_object().unwrap() {
            let id = f["arbId"].as_u64().unwrap() as u32;
            out.insert(id, (name.clone(), f.clone()));
        }
    }
    Some(out)
}

/// REV's wire type code for each parameter ID, from the parameter table's Type column
/// (`PARAMETER_WRITE_RESPONSE`: "0: Unused, 1: Int, 2: Uint, 3: Float, 4: Boolean").
fn rev_types() -> Option<BTreeMap<u8, u64>> {
    let path = reference("rev/SparkParameters-v0.1.2.md")?;
    let mut out = BTreeMap::new();
    for line in std::fs::read_to_string(path).unwrap().lines() {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        if cells.len() < 6 {
            continue;
        }
        let Ok(id) = cells[2].parse::<u8>() else {
            continue;
        };
        let code = match cells[3] {
            "INT32" => 1,
            "UINT32" => 2,
            "FLOAT" => 3,
            "BOOL" => 4,
            _ => 0,
        };
        out.insert(id, code);
    }
    Some(out)
}

fn padded(f: &Frame) -> [u8; 8] {
    let mut d = [0u8; 8];
    d[..f.len()].copy_from_slice(f.data());
    d
}

#[test]
#[allow(clippy::too_many_lines)] // one arm per frame kind of the parameter protocol
fn every_frame_configure_sends_or_expects_matches_revs_json() {
    let (Some(frames_by_id), Some(types)) = (rev_frames(), rev_types()) else {
        return;
    };
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let p = profile::load(&root.join("profiles/rev-maxswerve-example.toml"))
        .unwrap()
        .profile;
    let sc = Scenario::load(&root.join("tests/scenarios/persisted_params.toml")).unwrap();
    let mut s = sim::in_process(sim_spec(&p).unwrap(), &sc).unwrap();
    let mut spy = s.hub.endpoint_with_capacity("spy", 1_000_000);
    // The plan: every (parameter, value bits) the tool wants, per SPARK.
    let mut plan: BTreeMap<u8, BTreeMap<u8, u32>> = BTreeMap::new();
    for w in configure::wants(&p) {
        let m = plan.entry(w.id).or_default();
        for (param, value, _) in Sparks::parameters(&w) {
            m.insert(param.id(), value.to_bits());
        }
    }
    let report = {
        let guard = ArmGuard::new(&mut s.bus, &Rig::profile_sparks(&p), StopFlag::new());
        let mut rig = Rig::new(guard, &p, None);
        configure::configure(
            &mut rig,
            &ConfigureOptions {
                dry_run: false,
                persist: true,
            },
            &mut Quiet,
        )
        .unwrap()
    };
    assert!(report.ok() && report.persisted, "{report:#?}");
    let mut frames = Vec::new();
    while let Ok(Some(f)) = spy.recv(Duration::ZERO) {
        frames.push(f);
    }
    let mut writes = 0;
    let mut responses = 0;
    let mut read_requests = 0;
    let mut last_pair: BTreeMap<(u8, u8), [u64; 2]> = BTreeMap::new();
    let mut persisted = BTreeSet::new();
    let mut persist_ok = BTreeSet::new();
    for f in &frames {
        assert!(f.is_extended(), "{f}");
        let base = f.id() & !0x3F;
        let device = (f.id() & 0x3F) as u8;
        let Some((name, spec)) = frames_by_id.get(&base) else {
            // Not REV's (a CANcoder, the gyro): not configure's business.
            assert!(
                !rev::is_spark_id(f.id()),
                "{f}: a SPARK ID REV does not define"
            );
            continue;
        };
        // Configure never enables or commands anything.
        assert!(
            !name.ends_with("_SETPOINT") && name != "SECONDARY_HEARTBEAT",
            "configure sent {name}: {f}"
        );
        let sigs = spec["signals"].as_object().unwrap();
        let field = |k: &str| json_value(&sigs[k], &padded(f));
        let len = spec["lengthBytes"].as_u64().unwrap() as usize;
        assert_eq!(f.len(), len, "{name}: lengthBytes");
        let rtr = spec["rtr"].as_bool().unwrap_or(false);
        if f.is_remote() {
            assert!(
                rtr,
                "{name} is not a remote-request frame in REV's spec: {f}"
            );
        }
        let planned = |id: u8| plan.get(&device).and_then(|m| m.get(&id)).copied();
        match name.as_str() {
            "PARAMETER_WRITE" => {
                writes += 1;
                let id = field("PARAMETER_ID") as u8;
                let want = planned(id).unwrap_or_else(|| panic!("SPARK {device}: wrote {id}"));
                assert_eq!(
                    field("VALUE") as u32,
                    want,
                    "SPARK {device}: parameter {id}"
                );
            }
            "PARAMETER_WRITE_RESPONSE" => {
                responses += 1;
                let id = field("PARAMETER_ID") as u8;
                assert_eq!(
                    Some(field("PARAMETER_TYPE") as u64),
                    types.get(&id).copied(),
                    "parameter {id}: REV's type code"
                );
                assert_eq!(field("RESULT_CODE"), 0.0, "parameter {id}: Success");
                assert_eq!(Some(field("VALUE") as u32), planned(id), "parameter {id}");
            }
            n if n.starts_with("READ_PARAMETER_") => {
                let first: u8 = n
                    .trim_start_matches("READ_PARAMETER_")
                    .split('_')
                    .next()
                    .unwrap()
                    .parse()
                    .unwrap();
                assert!(
                    planned(first).is_some() || planned(first + 1).is_some(),
                    "SPARK {device}: read {first} and {} without wanting either",
                    first + 1
                );
                if f.is_remote() {
                    read_requests += 1;
                } else {
                    last_pair.insert(
                        (device, first),
                        [
                            field("FIRST_PARAMETER_VALUE") as u64,
                            field("SECOND_PARAMETER_VALUE") as u64,
                        ],
                    );
                }
            }
            "PERSIST_PARAMETERS" => {
                let magic = &sigs["MAGIC_NUMBER"];
                assert_eq!(field("MAGIC_NUMBER"), magic["decodedMin"].as_f64().unwrap());
                assert_eq!(field("MAGIC_NUMBER"), 15011.0);
                persisted.insert(device);
            }
            "PERSIST_PARAMETERS_RESPONSE" => {
                assert_eq!(field("RESULT_CODE"), 0.0);
                persist_ok.insert(device);
            }
            _ => {}
        }
    }
    assert!(
        writes > 0 && read_requests > 0,
        "{writes} writes, {read_requests} reads"
    );
    assert_eq!(writes, responses, "every write answered");
    assert_eq!(writes, report.written);
    let sparks: BTreeSet<u8> = plan.keys().copied().collect();
    assert_eq!(persisted, sparks);
    assert_eq!(persist_ok, sparks);
    // The verifying reads (the last reply of each pair) carry every planned value.
    for (device, params) in &plan {
        for (&id, &bits) in params {
            let pair = last_pair
                .get(&(*device, id & !1))
                .unwrap_or_else(|| panic!("SPARK {device}: parameter {id} never read"));
            assert_eq!(
                pair[usize::from(id & 1)],
                u64::from(bits),
                "SPARK {device}: parameter {id} read back"
            );
        }
    }
}
