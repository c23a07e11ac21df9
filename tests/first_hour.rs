//! The first hour (issue 18): a newcomer's bring-up on the simulator, as the README tells it.
//!
//! * The README's "Your first hour" command blocks run as written, in a fresh folder, each with
//!   the exit status its comment gives ("(exit 1)"), and every `swerve …` command their output
//!   suggests parses as printed.
//! * Every `swerve …` line of every README block parses with the real command line (clap).
//! * The "Done when" of the issue: an uncalibrated `./swerve.toml` is what `check --sim --arm`
//!   uses, and it fails naming it; `healthy.toml` passes `check` on every shipped profile and a
//!   forward drive ends within 2 cm of the simulator's truth; a script without `--arm` says its
//!   motion was ignored.
//! * The advice the tool prints (no profile, a missing file, an uncalibrated spare, the seed robot
//!   with `--write`) is made of commands that parse as printed.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use clap::Parser;
use serde_json::Value;
use swerve_bringup::bringup::check::{PLAN_EXAMPLE, Plan};
use swerve_bringup::cli::{Cli, Command as Sub};

const PROFILES: [&str; 3] = [
    "a05annex-mk4-2022",
    "rev-maxswerve-example",
    "redux-mk4i-example",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `swerve` in `dir`, with no profile from the environment and the warnings' memory in `dir`.
fn swerve_in(dir: &Path) -> Command {
    let mut c = Command::cargo_bin("swerve").unwrap();
    c.current_dir(dir)
        .env_remove("SWERVE_PROFILE")
        .env_remove("SWERVE_IFACE")
        .env("SWERVE_STATE_DIR", dir.join(".state"))
        .env("SWERVE_QUIET", "1");
    c
}

/// Splits a shell command line into words (plain words, '…' and "…"), stopping at an unquoted
/// `#`, `>`, `|`, `;` or `&` (a comment, a redirection or the next command).
fn words(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut has = false;
    let mut chars = line.chars();
    while let Some(c) = chars.next() {
        match c {
            '\'' => {
                has = true;
                for q in chars.by_ref() {
                    if q == '\'' {
                        break;
                    }
                    cur.push(q);
                }
            }
            '"' => {
                has = true;
                for q in chars.by_ref() {
                    if q == '"' {
                        break;
                    }
                    cur.push(q);
                }
            }
            '#' | '>' | '|' | ';' | '&' if !has => break,
            c if c.is_whitespace() => {
                if has {
                    out.push(std::mem::take(&mut cur));
                    has = false;
                }
            }
            c => {
                cur.push(c);
                has = true;
            }
        }
    }
    if has {
        out.push(cur);
    }
    out
}

/// The command line as the binary would parse it, or clap's error.
fn parse(line: &str) -> Result<Cli, String> {
    let w = words(line);
    assert_eq!(w.first().map(String::as_str), Some("swerve"), "{line}");
    Cli::try_parse_from(&w).map_err(|e| format!("`{line}` does not parse: {e}"))
}

/// Every `swerve …` command quoted in backticks in `text`.
fn suggested(text: &str) -> Vec<String> {
    text.split('`')
        .skip(1)
        .step_by(2)
        .filter(|s| s.starts_with("swerve "))
        .map(str::to_string)
        .collect()
}

/// Each suggested command in `text` parses as printed; returns how many there were.
fn suggestions_parse(text: &str) -> usize {
    let all = suggested(text);
    for cmd in &all {
        if let Err(e) = parse(cmd) {
            panic!("a suggested command is not runnable as printed: {e}\nin:\n{text}");
        }
    }
    all.len()
}

fn output_text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The README's `sh` code blocks between `start` and `end` (the whole file when both are empty).
fn readme_blocks(start: &str, end: &str) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    let text = if start.is_empty() {
        text.as_str()
    } else {
        let a = text.find(start).expect("README marker") + start.len();
        let b = text[a..].find(end).expect("README end marker") + a;
        &text[a..b]
    };
    let mut blocks = Vec::new();
    let mut cur: Option<Vec<String>> = None;
    let mut pending = String::new();
    for line in text.lines() {
        match &mut cur {
            None if line.trim_start() == "```sh" => cur = Some(Vec::new()),
            None => {}
            Some(_) if line.trim_start() == "```" => blocks.push(cur.take().unwrap()),
            Some(b) => {
                let l = line.trim();
                if let Some(head) = l.strip_suffix('\\') {
                    pending.push_str(head);
                    pending.push(' ');
                } else {
                    pending.push_str(l);
                    if !pending.is_empty() {
                        b.push(std::mem::take(&mut pending));
                    }
                }
            }
        }
    }
    blocks
}

#[test]
fn the_readme_first_hour_runs_on_the_simulator_as_written() {
    let blocks = readme_blocks("<!-- first-hour:begin -->", "<!-- first-hour:end -->");
    assert!(blocks.len() >= 4, "{blocks:?}");
    let dir = tempfile::tempdir().unwrap();
    let bin = assert_cmd::cargo::cargo_bin("swerve");
    let path = format!(
        "{}:{}",
        bin.parent().unwrap().display(),
        std::env::var("PATH").unwrap_or_default()
    );
    let mut ran = 0;
    let mut suggestions = 0;
    for line in blocks.iter().flatten() {
        // "(exit N)" in the comment: the status the README promises; otherwise 0.
        let want = line
            .split("(exit ")
            .nth(1)
            .and_then(|r| r.split(')').next())
            .map_or(0, |n| n.parse::<i32>().unwrap());
        if line.starts_with("swerve ") {
            parse(line).unwrap();
        }
        let out = std::process::Command::new("sh")
            .arg("-c")
            .arg(line)
            .current_dir(dir.path())
            .env("PATH", &path)
            .env_remove("SWERVE_PROFILE")
            .env_remove("SWERVE_IFACE")
            .env("SWERVE_STATE_DIR", dir.path().join(".state"))
            .stdin(std::process::Stdio::null())
            .output()
            .unwrap();
        let text = output_text(&out);
        assert_eq!(
            out.status.code(),
            Some(want),
            "README line `{line}` exited {:?}, the README says {want}:\n{text}",
            out.status.code()
        );
        if line.starts_with("swerve ") && !line.starts_with("swerve profile new") {
            assert!(
                text.contains("profile: ./swerve.toml"),
                "`{line}` names the profile it uses:\n{text}"
            );
        }
        suggestions += suggestions_parse(&text);
        ran += 1;
    }
    assert!(ran >= 12, "{ran} lines ran");
    assert!(suggestions >= 2, "{suggestions} suggested commands checked");
    // What the path made: a calibrated ./swerve.toml and YAGSL's deploy directory.
    let p = swerve_bringup::profile::load(&dir.path().join("swerve.toml"))
        .unwrap()
        .profile;
    assert_eq!(p.robot.name, "My robot");
    // `profile new` cleared the template's description of its own robot and modules.
    let text = std::fs::read_to_string(dir.path().join("swerve.toml")).unwrap();
    assert!(
        text.starts_with("# swerve-bringup robot profile — My robot."),
        "{text}"
    );
    for theirs in [
        "This is the seed robot",
        "A05annex",
        "calibrated in a front_left jig",
    ] {
        assert!(!text.contains(theirs), "{theirs:?} left in:\n{text}");
    }
    assert!(p.corners.iter().all(|c| c.calibration.is_calibrated()));
    assert_eq!(p.corner("front_left").unwrap().module, "MK4-05");
    assert!(
        dir.path()
            .join("src/main/deploy/swerve/modules/pidfproperties.json")
            .is_file()
    );
}

#[test]
fn every_swerve_command_in_the_readme_parses() {
    let mut n = 0;
    for line in readme_blocks("", "").iter().flatten() {
        if line.starts_with("swerve ") {
            parse(line).unwrap();
            n += 1;
        }
    }
    assert!(n >= 30, "{n} README commands");
}

#[test]
fn an_uncalibrated_swerve_toml_here_is_what_check_uses_and_fails_on() {
    let dir = tempfile::tempdir().unwrap();
    swerve_in(dir.path())
        .args([
            "profile",
            "new",
            "--from",
            "a05annex-mk4",
            "--name",
            "Bench bot",
        ])
        .assert()
        .code(0);
    let out = swerve_in(dir.path())
        .args(["check", "--sim", "--arm"])
        .output()
        .unwrap();
    let text = output_text(&out);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("profile: ./swerve.toml"), "{text}");
    assert!(
        text.contains("FAIL  offsets.front_left") && text.contains("never been calibrated"),
        "{text}"
    );
    assert!(suggestions_parse(&text) >= 4, "{text}");
    // And without any profile, --sim is the seed robot, said as such (its SPARKs factory-fresh:
    // probe names the drift and exits 1).
    let empty = tempfile::tempdir().unwrap();
    swerve_in(empty.path())
        .args(["probe", "--sim"])
        .assert()
        .code(1)
        .stdout(predicates::str::contains("Run `swerve configure`"))
        .stderr(predicates::str::contains("profile: built-in seed robot"));
}

#[test]
fn the_healthy_scenario_passes_check_on_every_shipped_profile() {
    let healthy = root().join("tests/scenarios/healthy.toml");
    for stem in PROFILES {
        let profile = root().join(format!("profiles/{stem}.toml"));
        for aligned in [false, true] {
            let mut c = swerve_in(&root());
            c.args(["check", "--sim", "--arm", "--json", "--profile"])
                .arg(&profile)
                .arg("--scenario")
                .arg(&healthy);
            if aligned {
                c.arg("--aligned");
            }
            let out = c.output().unwrap();
            let v: Value = serde_json::from_slice(&out.stdout).unwrap();
            assert_eq!(
                out.status.code(),
                Some(0),
                "{stem} aligned {aligned}: {v:#}"
            );
            for c in v["checks"].as_array().unwrap() {
                let offsets_row = c["name"].as_str().unwrap().starts_with("offsets.");
                // Without --aligned an offsets row compares nothing: skip, never pass.
                let want = if offsets_row && !aligned {
                    "skip"
                } else {
                    "pass"
                };
                assert_eq!(c["status"], want, "{stem} aligned {aligned}: {c}");
            }
        }
    }
}

#[test]
fn a_forward_drive_on_the_healthy_robot_ends_within_2_cm_of_the_truth() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("forward.txt");
    std::fs::write(&script, "0.5 drive 0.5 0 0\n2.5 stop\n3.0 quit\n").unwrap();
    for stem in PROFILES {
        let out = swerve_in(dir.path())
            .args(["drive", "--sim", "--arm", "--json", "--profile"])
            .arg(root().join(format!("profiles/{stem}.toml")))
            .arg("--scenario")
            .arg(root().join("tests/scenarios/healthy.toml"))
            .arg("--script")
            .arg(&script)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(0), "{}", output_text(&out));
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let (pose, truth) = (&v["pose"], &v["sim_truth"]);
        let (x, y) = (pose[0].as_f64().unwrap(), pose[1].as_f64().unwrap());
        let (tx, ty) = (truth[0].as_f64().unwrap(), truth[1].as_f64().unwrap());
        assert!(tx > 0.3, "{stem}: the robot drove forward: {truth}");
        let err = (x - tx).hypot(y - ty);
        assert!(
            err < 0.02,
            "{stem}: odometry {pose} vs truth {truth}: {err} m"
        );
    }
}

#[test]
fn a_script_without_arm_says_its_motion_was_ignored() {
    let dir = tempfile::tempdir().unwrap();
    let script = dir.path().join("ok.txt");
    std::fs::write(&script, "0.2 drive 0.5 0 0\n0.6 stop\n").unwrap();
    let out = swerve_in(dir.path())
        .args(["drive", "--sim", "--json", "--script"])
        .arg(&script)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--arm was not given, so motion was ignored")
            && stderr.contains("1 drive command ignored"),
        "{stderr}"
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["armed_s"].as_f64().unwrap().abs() < 1e-12, "{v}");
}

#[test]
fn the_plan_example_in_check_help_is_a_valid_plan() {
    let out = swerve_in(&root())
        .args(["check", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    let at = help
        .find(swerve_bringup::cli::check::PLAN_HEADING)
        .expect("the plan example's heading in --help");
    let mut example = String::new();
    for l in help[at..].lines().skip(1) {
        example.push_str(l.strip_prefix("  ").unwrap_or(l));
        example.push('\n');
    }
    let plan = Plan::parse(&example, "check --help").unwrap();
    assert_eq!(plan, Plan::parse(PLAN_EXAMPLE, "PLAN_EXAMPLE").unwrap());
    // It shows every default, with the wheels declared aligned.
    assert!(plan.offsets.aligned);
    let mut defaults = plan;
    defaults.offsets.aligned = false;
    assert_eq!(defaults, Plan::default());
}

#[test]
fn the_tools_advice_is_made_of_commands_that_parse_as_printed() {
    let dir = tempfile::tempdir().unwrap();
    let mut checked = 0;
    let mut run = |args: &[&str], code: i32| {
        let out = swerve_in(dir.path()).args(args).output().unwrap();
        let text = output_text(&out);
        assert_eq!(out.status.code(), Some(code), "{args:?}:\n{text}");
        checked += suggestions_parse(&text);
        text
    };
    // No profile at all: how to make one.
    let t = run(&["probe"], 2);
    assert!(t.contains("`swerve profile new --from a05annex-mk4"), "{t}");
    // A profile file that is not there.
    run(&["probe", "--profile", "nosuch.toml"], 2);
    // --write on the seed robot, which has no file.
    run(&["offsets", "--sim", "--write"], 2);
    // A new profile, its warnings, and an uncalibrated spare.
    run(&["profile", "new", "--name", "Spare test"], 0);
    run(&["profile", "--verbose", "check"], 0);
    let t = run(&["profile", "swap", "front_left", "MK4-05"], 2);
    assert!(
        t.contains("`swerve profile swap front_left MK4-05 --force`"),
        "{t}"
    );
    let t = run(&["profile", "swap", "front_left", "MK4-05", "--force"], 0);
    assert!(
        t.contains("`swerve offsets --corner front_left --write`"),
        "{t}"
    );
    // Exporting an uncalibrated profile.
    run(&["profile", "export", "--format", "yagsl"], 2);
    assert!(checked >= 8, "{checked} suggested commands");
}

#[test]
fn one_name_per_concept_and_the_old_spellings_still_parse() {
    let cli = |s: &str| parse(s).unwrap().command;
    // Corners: repeated, comma-separated, or bare words (the old spelling of step and align).
    for line in [
        "swerve offsets --sim --corner front_left --corner back_right",
        "swerve offsets --sim --corner front_left,back_right",
        "swerve step --sim --corner front_left,back_right",
        "swerve step --sim front_left back_right",
        "swerve align --sim --corner front_left back_right",
    ] {
        let corners = match cli(line) {
            Sub::Offsets(a) => a.corners.corners(),
            Sub::Step(a) => a.corners.corners(),
            Sub::Align(a) => a.corners.corners(),
            other => panic!("{other:?}"),
        };
        assert_eq!(corners, ["front_left", "back_right"], "{line}");
    }
    // Negative angles as written, and the help's default in the accepted syntax.
    let Sub::Step(a) = cli("swerve step --sim --sequence -90,90") else {
        unreachable!()
    };
    assert_eq!(a.sequence, [-90.0, 90.0]);
    let Sub::Step(a) = cli("swerve step --sim") else {
        unreachable!()
    };
    assert_eq!(a.sequence, swerve_bringup::bringup::step::DEFAULT_SEQUENCE);
    // --iface everywhere (sim's --interface kept as a hidden alias).
    for line in ["swerve sim --iface vcan0", "swerve sim --interface vcan0"] {
        let Sub::Sim(a) = cli(line) else {
            unreachable!()
        };
        assert_eq!(a.interface, "vcan0");
    }
    // Speeds carry their unit: kinematics' is m/s (--max-speed kept as its old spelling).
    for line in [
        "swerve kinematics ik --vx 1 --max-speed-mps 3 --module 1,1 --module 1,-1",
        "swerve kinematics ik --vx 1 --max-speed 3 --module 1,1 --module 1,-1",
    ] {
        parse(line).unwrap();
    }
    let help = swerve_in(&root())
        .args(["kinematics", "ik", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8(help.stdout).unwrap();
    assert!(help.contains("--max-speed-mps <M_S>"), "{help}");
    let help = swerve_in(&root())
        .args(["drive", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8(help.stdout).unwrap();
    assert!(help.contains("--max-speed <FRACTION>"), "{help}");
}

#[test]
fn a_failure_that_follows_from_an_earlier_one_names_it_instead_of_advising() {
    let out = swerve_in(&root())
        .args(["check", "--sim", "--arm", "--json", "--scenario"])
        .arg(root().join("tests/scenarios/inverted_spin.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let row = |name: &str| {
        v["checks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|c| c["name"] == name)
            .unwrap_or_else(|| panic!("no {name} in {v:#}"))
            .clone()
    };
    assert_eq!(row("step.front_left")["status"], "fail");
    // The front-left wheel cannot steer, so its drive direction is wrong too: that row says
    // why, and gives no drive_inverted advice of its own.
    let dd = row("drive_direction.front_left");
    let detail = dd["detail"].as_str().unwrap();
    assert_eq!(dd["status"], "fail", "{dd}");
    assert!(
        detail.contains("depends on wiring.front_left, step.front_left, which failed"),
        "{dd}"
    );
    assert!(!detail.contains("drive_inverted"), "{dd}");
    assert!(dd.get("fix").is_none(), "{dd}");
    // The wiring row names the cause, with its fix.
    let w = row("wiring.front_left");
    assert!(
        w["detail"]
            .as_str()
            .unwrap()
            .starts_with("inverted_spin at front_left"),
        "{w}"
    );
    assert_eq!(
        w["fix"]["edits"][0]["path"], "modules.MK4-04.spin_inverted",
        "{w}"
    );
    // An independent failure keeps its advice.
    let out = swerve_in(&root())
        .args(["check", "--sim", "--arm", "--json", "--scenario"])
        .arg(root().join("tests/scenarios/inverted_drive.toml"))
        .output()
        .unwrap();
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let br = v["checks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "drive_direction.back_right")
        .unwrap()
        .clone();
    assert!(
        br["detail"].as_str().unwrap().contains("drive_inverted"),
        "{br}"
    );
}

#[test]
fn profile_warnings_show_once_per_change_then_as_one_line() {
    let dir = tempfile::tempdir().unwrap();
    swerve_in(dir.path())
        .args(["profile", "new", "--name", "Quiet bot"])
        .assert()
        .code(0);
    let stderr = |args: &[&str]| {
        let out = swerve_in(dir.path()).args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(0));
        String::from_utf8(out.stderr).unwrap()
    };
    // `configure --sim` reads the profile and exits 0 on the factory-fresh simulated robot
    // (probe would exit 1 there: its SPARKs show drift).
    let first = stderr(&["configure", "--sim"]);
    assert!(first.contains("has never been calibrated"), "{first}");
    let second = stderr(&["configure", "--sim"]);
    assert!(!second.contains("has never been calibrated"), "{second}");
    assert!(
        second.contains("warnings (unchanged since shown; `swerve profile check ./swerve.toml`"),
        "{second}"
    );
    assert!(stderr(&["configure", "--sim", "--verbose"]).contains("has never been calibrated"));
    // A change of the profile that changes its warnings (one module calibrated) shows them
    // again.
    stderr(&["offsets", "--sim", "--corner", "front_left", "--write"]);
    let after = stderr(&["configure", "--sim"]);
    assert!(after.contains("has never been calibrated"), "{after}");
    assert!(
        !after.contains("\"MK4-04\" (installed at `front_left`)"),
        "{after}"
    );
}

/// Every example in every `--help` (the lines that start with `swerve `) parses as printed.
#[test]
fn every_example_in_help_parses_as_printed() {
    use clap::CommandFactory;
    fn walk(cmd: &mut clap::Command, path: &str, n: &mut usize) {
        let help = cmd.render_long_help().to_string();
        for line in help.lines().map(str::trim) {
            if line.starts_with("swerve ") {
                // Help examples put their description after two or more spaces.
                let line = line.split("  ").next().unwrap();
                let line = line.strip_suffix('\\').unwrap_or(line).trim_end();
                // A continued example (its next lines are its --module flags) is checked up to
                // the break.
                parse(line).unwrap_or_else(|e| panic!("{path} --help: {e}"));
                *n += 1;
            }
        }
        for sub in cmd.get_subcommands_mut() {
            let name = format!("{path} {}", sub.get_name());
            walk(sub, &name, n);
        }
    }
    let mut n = 0;
    walk(&mut Cli::command(), "swerve", &mut n);
    assert!(n >= 20, "{n} examples");
}
