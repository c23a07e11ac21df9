//! `swerve doctor`'s checks over recorded inputs, on any machine: `bringup::doctor::diagnose` on
//! the fixtures in `tests/fixtures/doctor/` and variations of them (one problem each), and the
//! command itself replaying them (`--replay`: text, `--json`, exit statuses).
//!
//! `bench-ready.json` is a healthy bench as the kernel describes it (a `gs_usb` candleLight
//! adapter at 1 Mbit/s, the seed robot's eight SPARKs and four CANcoders heard, CTRE's runtime
//! from pip, a navX on /dev/ttyACM0); its CAN attributes follow linux/can/netlink.h
//! (`can_fill_info`). `host-lo.json` was recorded on a machine without CAN (`swerve doctor -i lo
//! --save-inputs`); `vm-vcan0.json` in the vcan VM (`tests/vcan/`: vcan0 up, nothing
//! playing).

use std::path::PathBuf;

use std::process::Command as Process;

use assert_cmd::Command;
use serde_json::Value;
use swerve_bringup::bringup::doctor::{
    Counters, FixAction, Inputs, ProfileStatus, ProfileSummary, Report, Status, diagnose,
    tx_queue_need,
};
use swerve_bringup::can::netlink::{CanState, LinkDescription};

fn fixture_path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/doctor")
        .join(name)
}

fn fixture(name: &str) -> Inputs {
    let text = std::fs::read_to_string(fixture_path(name)).unwrap();
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn ready() -> Inputs {
    fixture("bench-ready.json")
}

fn can0(i: &mut Inputs) -> &mut LinkDescription {
    i.links.iter_mut().find(|l| l.name == "can0").unwrap()
}

fn status(r: &Report, name: &str) -> Status {
    r.check(name)
        .unwrap_or_else(|| panic!("no check {name}"))
        .status
}

fn summary<'a>(r: &'a Report, name: &str) -> &'a str {
    &r.check(name).unwrap().summary
}

fn commands(r: &Report, name: &str) -> Vec<String> {
    r.check(name)
        .and_then(|c| c.fix.as_ref())
        .map(|f| f.commands.clone())
        .unwrap_or_default()
}

fn problems(r: &Report) -> Vec<&str> {
    r.checks
        .iter()
        .filter(|c| c.status.is_problem())
        .map(|c| c.name)
        .collect()
}

const CHECKS: [&str; 14] = [
    "interface",
    "up",
    "bitrate",
    "restart_ms",
    "txqueuelen",
    "controller_state",
    "controller_mode",
    "bus_errors",
    "rx_overruns",
    "traffic",
    "roborio",
    "phoenix_runtime",
    "gyro_port",
    "profile",
];

#[test]
fn a_ready_bench_passes_every_check_in_order() {
    let r = diagnose(&ready());
    let names: Vec<&str> = r.checks.iter().map(|c| c.name).collect();
    assert_eq!(names, CHECKS);
    for c in &r.checks {
        assert_eq!(c.status, Status::Pass, "{}: {}", c.name, c.summary);
    }
    assert!(r.ok());
    assert!(r.actions().is_empty());
    assert!(summary(&r, "interface").contains("gs_usb"));
    assert!(summary(&r, "traffic").contains("8 SPARKs, 4 CTRE CANcoders"));
    assert!(summary(&r, "phoenix_runtime").contains("26.3.0"));
    assert!(summary(&r, "bus_errors").contains("since the last check 10 min ago"));
}

/// A freshly plugged adapter: down, no bit rate, restart-ms 0, the kernel's txqueuelen of 10.
#[test]
fn a_fresh_adapter_gets_one_configure_and_a_queue() {
    let mut i = ready();
    let link = can0(&mut i);
    link.up = false;
    link.running = false;
    link.txqueuelen = Some(10);
    let params = link.can.as_mut().unwrap();
    params.bitrate = None;
    params.sample_point = None;
    params.restart_ms = Some(0);
    params.state = Some(CanState::Stopped);
    i.listen = None;
    i.after_listen = None;
    let r = diagnose(&i);
    assert_eq!(status(&r, "up"), Status::Fail);
    assert_eq!(status(&r, "bitrate"), Status::Fail);
    assert_eq!(status(&r, "restart_ms"), Status::Warn);
    assert_eq!(status(&r, "txqueuelen"), Status::Warn);
    assert_eq!(
        status(&r, "controller_state"),
        Status::Skip,
        "down: stopped"
    );
    assert_eq!(status(&r, "traffic"), Status::Skip);
    assert_eq!(status(&r, "roborio"), Status::Skip);
    assert_eq!(
        commands(&r, "up"),
        [
            "sudo ip link set can0 type can bitrate 1000000 restart-ms 100",
            "sudo ip link set can0 up"
        ],
        "already down: no `down` first"
    );
    assert_eq!(
        commands(&r, "txqueuelen"),
        ["sudo ip link set can0 txqueuelen 1000"]
    );
    assert!(summary(&r, "txqueuelen").contains("txqueuelen 10, needs ≥ 225"));
    let d = r.check("txqueuelen").unwrap().detail.as_deref().unwrap();
    assert!(
        d.contains("9 frames a control period") && d.contains("250 Hz") && d.contains("100 ms"),
        "{d}"
    );
    // One configure (which brings it up) and the queue; no separate bring-up.
    let actions: Vec<FixAction> = r.actions().into_iter().map(|(a, _)| a).collect();
    assert_eq!(
        actions,
        [
            FixAction::ConfigureCan {
                bitrate: 1_000_000,
                restart_ms: 100
            },
            FixAction::SetTxqueuelen { len: 1000 }
        ]
    );
}

#[test]
fn a_wrong_bit_rate_is_set_with_the_interface_down() {
    let mut i = ready();
    can0(&mut i).can.as_mut().unwrap().bitrate = Some(500_000);
    let r = diagnose(&i);
    assert_eq!(status(&r, "bitrate"), Status::Fail);
    assert!(summary(&r, "bitrate").contains("500 kbit/s, but the robot's bus runs at 1 Mbit/s"));
    assert_eq!(
        commands(&r, "bitrate"),
        [
            "sudo ip link set can0 down",
            "sudo ip link set can0 type can bitrate 1000000 restart-ms 100",
            "sudo ip link set can0 up"
        ]
    );
    // With restart-ms 0 as well, one configure sets both (at the profile's bit rate).
    can0(&mut i).can.as_mut().unwrap().restart_ms = Some(0);
    let r = diagnose(&i);
    assert_eq!(status(&r, "restart_ms"), Status::Warn);
    let actions: Vec<FixAction> = r.actions().into_iter().map(|(a, _)| a).collect();
    assert_eq!(
        actions,
        [FixAction::ConfigureCan {
            bitrate: 1_000_000,
            restart_ms: 100
        }]
    );
    // The profile's bit rate is the one wanted.
    i.profile.bitrate_bps = Some(500_000);
    assert_eq!(status(&diagnose(&i), "bitrate"), Status::Pass);
}

#[test]
fn bus_off_without_restart_ms_is_restarted_by_hand() {
    let mut i = ready();
    let c = can0(&mut i).can.as_mut().unwrap();
    c.state = Some(CanState::BusOff);
    c.restart_ms = Some(0);
    c.tx_errors = Some(255);
    let r = diagnose(&i);
    assert_eq!(status(&r, "controller_state"), Status::Fail);
    assert!(summary(&r, "controller_state").contains("BUS-OFF"));
    assert_eq!(
        commands(&r, "controller_state"),
        ["sudo ip link set can0 type can restart"]
    );
    assert!(r.actions().iter().any(|(a, _)| *a == FixAction::RestartCan));
    // With restart-ms set it restarts itself: a failure to explain, nothing to run.
    can0(&mut i).can.as_mut().unwrap().restart_ms = Some(100);
    let r = diagnose(&i);
    assert_eq!(status(&r, "controller_state"), Status::Fail);
    assert!(r.check("controller_state").unwrap().fix.is_none());
    assert!(summary(&r, "controller_state").contains("restarts itself after 100 ms"));
}

#[test]
fn error_states_and_modes() {
    for (state, want) in [
        (CanState::ErrorWarning, Status::Warn),
        (CanState::ErrorPassive, Status::Fail),
        (CanState::ErrorActive, Status::Pass),
    ] {
        let mut i = ready();
        can0(&mut i).can.as_mut().unwrap().state = Some(state);
        assert_eq!(status(&diagnose(&i), "controller_state"), want, "{state}");
    }
    let mut i = ready();
    can0(&mut i)
        .can
        .as_mut()
        .unwrap()
        .ctrlmode
        .as_mut()
        .unwrap()
        .listen_only = true;
    let r = diagnose(&i);
    assert_eq!(status(&r, "controller_mode"), Status::Fail);
    assert!(summary(&r, "controller_mode").contains("listen-only"));
    assert_eq!(
        commands(&r, "controller_mode")[1],
        "sudo ip link set can0 type can listen-only off"
    );
}

/// Bus-offs and overruns count from the previous run's record when it is of the same interface,
/// else from when the interface came up.
#[test]
fn errors_and_overruns_count_since_the_last_check() {
    let mut i = ready();
    let l = can0(&mut i);
    l.can
        .as_mut()
        .unwrap()
        .device_stats
        .as_mut()
        .unwrap()
        .bus_off = 3;
    l.stats.as_mut().unwrap().rx_over_errors = 12;
    let mut prev = i.previous.unwrap();
    prev.bus_off = 1;
    prev.rx_over_errors = 12;
    i.previous = Some(prev);
    // The after-listen snapshot: 3 more overruns while listening.
    let mut after = i.link().unwrap().clone();
    after.stats.as_mut().unwrap().rx_over_errors = 15;
    i.after_listen = Some(after);
    let r = diagnose(&i);
    assert_eq!(status(&r, "bus_errors"), Status::Warn);
    assert!(
        summary(&r, "bus_errors").contains("2 bus-offs since the last check 10 min ago"),
        "{}",
        summary(&r, "bus_errors")
    );
    assert_eq!(status(&r, "rx_overruns"), Status::Warn);
    assert!(
        summary(&r, "rx_overruns").contains(
            "3 frames lost to RX overruns since the last check 10 min ago (3 during the listen)"
        ),
        "{}",
        summary(&r, "rx_overruns")
    );

    // Nothing new since the record: both pass, whatever the totals.
    let mut i2 = i.clone();
    i2.previous = Some(Counters::of(i2.link().unwrap(), i2.now_unix_s - 60));
    i2.after_listen = None;
    let r = diagnose(&i2);
    assert_eq!(status(&r, "bus_errors"), Status::Pass);
    assert_eq!(status(&r, "rx_overruns"), Status::Pass);

    // A record of another interface life (replugged: another index) does not subtract.
    let mut i3 = i2.clone();
    i3.previous.as_mut().unwrap().index = 99;
    let r = diagnose(&i3);
    assert!(summary(&r, "bus_errors").contains("3 bus-offs since can0 came up"));
    assert!(
        summary(&r, "rx_overruns").contains("12 frames lost to RX overruns since can0 came up")
    );
}

#[test]
fn the_listen_finds_a_roborio_silence_and_a_full_bus() {
    let mut i = ready();
    i.listen.as_mut().unwrap().roborio = true;
    let r = diagnose(&i);
    assert_eq!(status(&r, "roborio"), Status::Fail);
    assert!(
        r.check("roborio")
            .unwrap()
            .detail
            .as_deref()
            .unwrap()
            .contains("power-cycle")
    );

    let mut i = ready();
    let h = i.listen.as_mut().unwrap();
    h.frames = 0;
    h.sparks.clear();
    h.others.clear();
    let r = diagnose(&i);
    assert_eq!(status(&r, "traffic"), Status::Warn);
    assert!(summary(&r, "traffic").contains("no frames on can0"));
    assert!(
        r.check("traffic").unwrap().fix.is_none(),
        "nothing to run on a real bus"
    );

    let mut i = ready();
    i.listen.as_mut().unwrap().bus_load = 0.93;
    assert_eq!(status(&diagnose(&i), "traffic"), Status::Warn);

    let mut i = ready();
    i.listen = None;
    i.listen_error = Some("can0: interface is down".into());
    assert_eq!(status(&diagnose(&i), "traffic"), Status::Fail);
}

#[test]
fn a_missing_interface_names_the_ones_there() {
    // can0 asked, can1 there.
    let mut i = ready();
    can0(&mut i).name = "can1".into();
    let r = diagnose(&i);
    assert_eq!(status(&r, "interface"), Status::Fail);
    assert_eq!(summary(&r, "interface"), "can0: no such interface");
    let d = r.check("interface").unwrap().detail.clone().unwrap();
    assert!(
        d.contains("did you mean can1?") && d.contains("CAN interfaces here: can1"),
        "{d}"
    );
    assert_eq!(commands(&r, "interface"), ["swerve doctor -i can1"]);
    for name in &CHECKS[1..9] {
        assert_eq!(status(&r, name), Status::Skip, "{name}");
    }
    // No CAN interface at all: how to find the adapter.
    let mut i = ready();
    i.links.retain(|l| l.name != "can0");
    let r = diagnose(&i);
    let d = r.check("interface").unwrap().detail.clone().unwrap();
    assert!(
        d.contains("no CAN interface") && d.contains("gs_usb"),
        "{d}"
    );
    assert_eq!(commands(&r, "interface")[0], "lsusb");
    // A vcan name: create it.
    i.iface = "vcan0".into();
    let r = diagnose(&i);
    assert_eq!(
        commands(&r, "interface"),
        [
            "sudo modprobe vcan",
            "sudo ip link add dev vcan0 type vcan",
            "sudo ip link set vcan0 txqueuelen 1000 up"
        ]
    );
    assert_eq!(r.actions()[0].0, FixAction::CreateVcan);
}

#[test]
fn a_canivore_cannot_reach_sparks() {
    let mut i = ready();
    can0(&mut i).adapter.as_mut().unwrap().driver = Some("canivore_usb".into());
    let r = diagnose(&i);
    assert_eq!(status(&r, "interface"), Status::Fail);
    assert!(summary(&r, "interface").contains("CANivore"));
    assert_eq!(status(&r, "bitrate"), Status::Skip);
    assert_eq!(status(&r, "restart_ms"), Status::Skip);
    // A CTRE-only robot is fine on it.
    i.profile.spark_controllers = Some(0);
    i.profile.talon_controllers = Some(8);
    assert_eq!(status(&diagnose(&i), "interface"), Status::Pass);
}

#[test]
fn the_queue_need_follows_the_profile() {
    let mut p = ready().profile;
    assert_eq!(tx_queue_need(&p).needed, 225);
    // Talon FX drive, SPARK spin: 4 + 4 control frames and the SPARK heartbeat.
    p.spark_controllers = Some(4);
    p.talon_controllers = Some(4);
    assert_eq!(tx_queue_need(&p).frames_per_period, 9);
    // All Talon FX: no SPARK heartbeat.
    p.spark_controllers = Some(0);
    p.talon_controllers = Some(8);
    let n = tx_queue_need(&p);
    assert_eq!((n.frames_per_period, n.needed), (8, 200));
    // A six-module robot of SPARKs: 13 × 250 × 0.1.
    p.spark_controllers = Some(12);
    p.talon_controllers = Some(0);
    assert_eq!(tx_queue_need(&p).needed, 325);
    // txqueuelen 300 is then too short.
    let mut i = ready();
    i.profile = p;
    can0(&mut i).txqueuelen = Some(300);
    assert_eq!(status(&diagnose(&i), "txqueuelen"), Status::Warn);
}

#[test]
fn the_phoenix_runtime_is_needed_only_for_ctre_devices() {
    let mut i = ready();
    i.phoenix.as_mut().unwrap().library = None;
    i.phoenix.as_mut().unwrap().error =
        Some("CANcoders need CTRE's Phoenix 6 runtime: libCTRE_PhoenixTools.so not found".into());
    let r = diagnose(&i);
    assert_eq!(status(&r, "phoenix_runtime"), Status::Fail);
    assert_eq!(
        commands(&r, "phoenix_runtime"),
        ["python3 -m pip install phoenix6"]
    );
    assert!(summary(&r, "phoenix_runtime").contains("4 CTRE devices"));
    i.profile.ctre_devices.clear();
    i.phoenix = None;
    assert_eq!(status(&diagnose(&i), "phoenix_runtime"), Status::Skip);
}

#[test]
fn the_navx_port_problems_and_their_fixes() {
    // Not plugged in, but a navX is at another name.
    let mut i = ready();
    let p = i.gyro_port.as_mut().unwrap();
    p.path = "/dev/ttyACM3".into();
    p.exists = false;
    let r = diagnose(&i);
    assert_eq!(status(&r, "gyro_port"), Status::Fail);
    assert!(
        r.check("gyro_port")
            .unwrap()
            .detail
            .as_deref()
            .unwrap()
            .contains("Kauai_Labs")
    );

    // Not in dialout.
    let mut i = ready();
    let p = i.gyro_port.as_mut().unwrap();
    p.readable = false;
    p.writable = false;
    p.process_in_group = false;
    p.user_listed_in_group = false;
    let r = diagnose(&i);
    assert_eq!(status(&r, "gyro_port"), Status::Fail);
    assert_eq!(commands(&r, "gyro_port"), ["sudo usermod -aG dialout team"]);
    // In dialout since this login: a new login.
    i.gyro_port.as_mut().unwrap().user_listed_in_group = true;
    assert_eq!(commands(&diagnose(&i), "gyro_port"), ["newgrp dialout"]);

    // Held by ModemManager: stop it and keep it off this device (its own USB IDs).
    let mut i = ready();
    let p = i.gyro_port.as_mut().unwrap();
    p.holders = vec![swerve_bringup::bringup::doctor::port::Holder {
        pid: 812,
        name: "ModemManager".into(),
    }];
    let r = diagnose(&i);
    assert_eq!(status(&r, "gyro_port"), Status::Fail);
    assert!(summary(&r, "gyro_port").contains("held by ModemManager (pid 812)"));
    let c = commands(&r, "gyro_port");
    assert_eq!(c[0], "sudo systemctl stop ModemManager");
    assert!(
        c[1].contains(r#"ATTRS{idVendor}=="0483""#)
            && c[1].contains(r#"ATTRS{idProduct}=="5740""#)
            && c[1].contains(r#"ENV{ID_MM_DEVICE_IGNORE}="1""#),
        "{}",
        c[1]
    );

    // A navX profile with no port named: skipped, saying how to name it.
    let mut i = ready();
    i.gyro_port = None;
    let r = diagnose(&i);
    assert_eq!(status(&r, "gyro_port"), Status::Skip);
    assert!(summary(&r, "gyro_port").contains("--gyro-port"));
}

#[test]
fn the_profile_found_valid_and_calibrated() {
    let mut i = ready();
    i.profile.uncalibrated = vec!["front_left (module MK4-04)".into()];
    let r = diagnose(&i);
    assert_eq!(status(&r, "profile"), Status::Fail);
    assert_eq!(
        commands(&r, "profile"),
        ["swerve offsets --profile robot.toml --write"]
    );

    let mut i = ready();
    i.profile.problems = vec!["robot.toml:12:1: warning: a large spread".into()];
    assert_eq!(status(&diagnose(&i), "profile"), Status::Warn);

    let mut i = ready();
    i.profile.status = ProfileStatus::Invalid;
    i.profile.problems = vec!["robot.toml:3:9: unknown key `wheelbase`".into()];
    let r = diagnose(&i);
    assert_eq!(status(&r, "profile"), Status::Fail);
    assert!(summary(&r, "profile").contains("robot.toml:3:9: unknown key"));
    assert_eq!(commands(&r, "profile"), ["swerve profile check robot.toml"]);
    // Without a usable profile the runtime and port checks cannot tell what is needed.
    assert_eq!(status(&r, "phoenix_runtime"), Status::Skip);
    assert_eq!(status(&r, "gyro_port"), Status::Skip);

    let mut i = ready();
    i.profile = ProfileSummary::default();
    i.profile.path = Some("swerve.toml".into());
    let r = diagnose(&i);
    assert_eq!(status(&r, "profile"), Status::Fail);
    assert_eq!(
        commands(&r, "profile"),
        ["swerve profile new --from a05annex-mk4 swerve.toml"]
    );
}

/// Recorded on a machine with no CAN at all: `-i lo` is not a CAN interface.
#[test]
fn recorded_lo_is_not_a_can_interface() {
    let r = diagnose(&fixture("host-lo.json"));
    assert_eq!(status(&r, "interface"), Status::Fail);
    assert!(summary(&r, "interface").contains("lo: not a CAN interface (it is loopback)"));
    assert_eq!(problems(&r)[0], "interface");
}

/// Recorded in the vcan VM (Debian's 6.1 kernel): vcan0 is up, has no controller and nothing on
/// it; with a txqueuelen of 10 it warns, with the fix for vcan0.
#[test]
fn recorded_vcan0_is_up_and_idle() {
    let mut i = fixture("vm-vcan0.json");
    let l = i.link().unwrap();
    assert!(l.is_virtual_can() && l.up);
    let r = diagnose(&i);
    assert_eq!(status(&r, "interface"), Status::Pass);
    assert_eq!(status(&r, "up"), Status::Pass);
    assert_eq!(status(&r, "controller_state"), Status::Skip);
    assert_eq!(status(&r, "bitrate"), Status::Skip);
    assert_eq!(
        status(&r, "txqueuelen"),
        Status::Pass,
        "{}",
        summary(&r, "txqueuelen")
    );
    assert_eq!(status(&r, "traffic"), Status::Warn);
    assert_eq!(
        commands(&r, "traffic"),
        ["swerve sim -i vcan0 --profile /swerve/profiles/redux-mk4i-example.toml"]
    );
    i.links
        .iter_mut()
        .find(|l| l.name == "vcan0")
        .unwrap()
        .txqueuelen = Some(10);
    let r = diagnose(&i);
    assert_eq!(status(&r, "txqueuelen"), Status::Warn);
    assert_eq!(
        commands(&r, "txqueuelen"),
        ["sudo ip link set vcan0 txqueuelen 1000"]
    );
}

// ---------------------------------------------------------------------------------------------
// The command, replaying recorded inputs.

fn swerve() -> Command {
    let mut c = Command::cargo_bin("swerve").unwrap();
    c.env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .env("SWERVE_QUIET", "1");
    c
}

#[test]
fn replaying_a_ready_bench_exits_0() {
    let out = swerve()
        .args(["doctor", "--replay"])
        .arg(fixture_path("bench-ready.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("PASS  txqueuelen       txqueuelen 1000 (needs ≥ 225)"),
        "{text}"
    );
    assert!(
        text.trim_end().ends_with("ok: ready for bring-up"),
        "{text}"
    );
}

#[test]
fn replaying_problems_exits_1_with_each_fix_in_text_and_json() {
    let dir = tempfile::tempdir().unwrap();
    let mut i = ready();
    can0(&mut i).txqueuelen = Some(10);
    i.listen.as_mut().unwrap().roborio = true;
    let f = dir.path().join("inputs.json");
    std::fs::write(&f, serde_json::to_string(&i).unwrap()).unwrap();

    let out = swerve()
        .args(["doctor", "--replay"])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("WARN  txqueuelen       txqueuelen 10, needs ≥ 225"),
        "{text}"
    );
    assert!(
        text.contains("fix: sudo ip link set can0 txqueuelen 1000"),
        "{text}"
    );
    assert!(text.contains("FAIL  roborio"), "{text}");
    assert!(text.contains("2 problems (1 failure, 1 warning)"), "{text}");
    assert!(
        text.contains("swerve doctor -i can0 --fix` applies 1 of the fixes"),
        "{text}"
    );

    let out = swerve()
        .args(["doctor", "--json", "--replay"])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["schema"], 1);
    assert_eq!(v["ok"], false);
    assert_eq!(v["interface"], "can0");
    assert_eq!(v["link"]["up"], true);
    assert_eq!(v["link"]["txqueuelen"], 10);
    assert_eq!(v["link"]["can"]["state"], "ERROR-ACTIVE");
    assert_eq!(v["txqueuelen"]["needed"], 225);
    let checks = v["checks"].as_array().unwrap();
    assert_eq!(checks.len(), CHECKS.len());
    let tq = checks.iter().find(|c| c["name"] == "txqueuelen").unwrap();
    assert_eq!(tq["status"], "warn");
    assert_eq!(tq["fix"]["action"]["kind"], "set_txqueuelen");
    assert_eq!(tq["fix"]["action"]["len"], 1000);
    assert_eq!(
        tq["fix"]["commands"][0],
        "sudo ip link set can0 txqueuelen 1000"
    );
    assert_eq!(v["fixes"].as_array().unwrap().len(), 0);
}

#[test]
fn bad_replays_and_flags_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.json");
    std::fs::write(&f, "{\n  \"iface\": 3\n}\n").unwrap();
    let out = swerve()
        .args(["doctor", "--replay"])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("bad.json:2:"), "names file:line:col: {err}");

    let out = swerve()
        .args(["doctor", "--fix", "--replay"])
        .arg(&f)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "--fix cannot apply to a replay");

    for bad in [["-i", "can 0"], ["--listen", "0"]] {
        let out = swerve().arg("doctor").args(bad).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
    }
}

/// Without `CAP_NET_ADMIN` (as an ordinary user) `--fix` tries nothing: it says the fix needs
/// root and prints the `sudo` command. A missing `vcan9` is a fix doctor would apply, so this
/// runs on any machine; util-linux's `setpriv` drops to `nobody` (CI runs as root and has it).
#[test]
fn fix_without_cap_net_admin_says_so_and_prints_sudo() {
    let root = Process::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| o.stdout.starts_with(b"0\n"));
    let setpriv = Process::new("setpriv")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !(root && setpriv) {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI runs as root with util-linux's setpriv"
        );
        eprintln!("SKIPPED: needs root and setpriv to run doctor as an ordinary user");
        return;
    }
    let bin = assert_cmd::cargo::cargo_bin("swerve");
    let state = tempfile::tempdir().unwrap();
    std::fs::set_permissions(
        state.path(),
        std::os::unix::fs::PermissionsExt::from_mode(0o777),
    )
    .unwrap();
    let run = |json: bool| {
        let mut c = Process::new("setpriv");
        c.args(["--reuid=65534", "--regid=65534", "--clear-groups"])
            .arg(&bin)
            .args(["doctor", "-i", "vcan9", "--fix", "--listen", "0.1"])
            .env("SWERVE_STATE_DIR", state.path())
            .env("SWERVE_QUIET", "1")
            .env_remove("SWERVE_PROFILE")
            .env_remove("SWERVE_IFACE");
        if json {
            c.arg("--json");
        }
        c.output().unwrap()
    };
    let out = run(true);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let fixes = v["fixes"].as_array().unwrap();
    assert_eq!(fixes.len(), 1, "{fixes:?}");
    assert_eq!(fixes[0]["action"]["kind"], "create_vcan");
    assert_eq!(fixes[0]["result"], "needs_root");
    assert!(
        !std::path::Path::new("/sys/class/net/vcan9").exists(),
        "nothing was created"
    );
    let out = run(false);
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("not applied (needs CAP_NET_ADMIN): sudo modprobe vcan"),
        "{text}"
    );
    assert!(
        text.contains(&format!("`sudo {} doctor -i vcan9 --fix`", bin.display())),
        "{text}"
    );
}
