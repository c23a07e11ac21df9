//! Issue 17, item 7: every numeric input, fed hostile values (NaN, ±inf, huge, tiny, negative,
//! zero, empty, garbage, 301 digits), through the library's own parsers: no panic, and either a
//! refusal that names its source (`file:line:col`, or the flag through clap) and quotes at most
//! a short excerpt, or a value inside the documented range (`input::limits`).
//!
//! The command line gets a bounded number of the same values in `tests/hostile_cli.rs`.

use std::fmt::Write as _;

use proptest::prelude::*;
use swerve_bringup::bringup::check::Plan;
use swerve_bringup::bringup::drive::Script;
use swerve_bringup::input::{self, Limit, limits};
use swerve_bringup::profile;
use swerve_bringup::sim::Scenario;
use swerve_bringup::swerve::{SwerveKinematics, Translation2d};

const SEED_PROFILE: &str = include_str!("../profiles/a05annex-mk4-2022.toml");

/// The longest message a refusal may be: a sentence, never the offending input.
const MAX_MESSAGE: usize = 400;

/// Hostile number texts, as a user (or a file) could write them.
fn hostile_text() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("NaN".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("1e300".to_string()),
        Just("-1e300".to_string()),
        Just("1e-300".to_string()),
        Just("0".to_string()),
        Just("-0".to_string()),
        Just("-1".to_string()),
        Just(String::new()),
        Just(" ".to_string()),
        Just("abc".to_string()),
        Just("1.5.2".to_string()),
        Just("9".repeat(301)),
        Just("18446744073709551616".to_string()),
        any::<f64>().prop_map(|v| format!("{v}")),
        any::<i64>().prop_map(|v| format!("{v}")),
        (-1000.0f64..1000.0).prop_map(|v| format!("{v}")),
        "[ -~]{0,40}",
    ]
}

/// Hostile TOML values (what follows `key = `).
fn hostile_toml() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("+inf".to_string()),
        Just("-inf".to_string()),
        Just("1e300".to_string()),
        Just("-1e300".to_string()),
        Just("1e-300".to_string()),
        Just("0".to_string()),
        Just("-1".to_string()),
        Just("9223372036854775807".to_string()),
        Just("-9223372036854775808".to_string()),
        Just("\"\"".to_string()),
        Just("\"abc\"".to_string()),
        Just("[]".to_string()),
        Just("true".to_string()),
        Just(format!("{}.0", "9".repeat(301))),
        Just("9".repeat(301)),
        any::<f64>().prop_map(|v| format!("{v:?}")
            .replace("NaN", "nan")
            .replace("inf", "+inf")),
        any::<i64>().prop_map(|v| format!("{v}")),
        (-100.0f64..100.0).prop_map(|v| format!("{v:?}")),
    ]
}

/// A refusal names the file and a line and column, and is short.
fn names_place(message: &str, file: &str) {
    assert!(
        message.starts_with(&format!("{file}:")),
        "does not name {file}: {message}"
    );
    let rest = &message[file.len() + 1..];
    let line: String = rest.chars().take_while(char::is_ascii_digit).collect();
    assert!(!line.is_empty(), "no line number: {message}");
    assert!(message.len() <= MAX_MESSAGE, "too long: {message}");
}

fn in_range(l: &Limit, v: f64) {
    assert!(l.contains(v), "{v} accepted outside {}", l.range_text());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Every limit of the table, as a flag's value parser sees it.
    #[test]
    fn every_limit_refuses_or_accepts_in_range(text in hostile_text()) {
        for l in limits::ALL {
            match l.parse(&text) {
                Ok(v) => {
                    in_range(l, v);
                    if l.unit == "s" {
                        prop_assert!(l.duration(v).is_ok());
                    }
                }
                Err(m) => prop_assert!(m.len() <= MAX_MESSAGE, "{m}"),
            }
        }
    }

    /// Every numeric key of a check plan.
    #[test]
    fn plan_numbers(v in hostile_toml(), which in 0usize..6) {
        let (table, key, limit): (&str, &str, &Limit) = [
            ("probe", "listen_s", &limits::PROBE_LISTEN_S),
            ("offsets", "samples", &limits::OFFSETS_SAMPLES),
            ("offsets", "tolerance_deg", &limits::ALIGN_TOLERANCE_DEG),
            ("step", "sequence_deg", &limits::STEP_ANGLE_DEG),
            ("drive", "duty", &limits::PLAN_DRIVE_DUTY),
            ("drive", "time_s", &limits::PLAN_DRIVE_TIME_S),
        ][which];
        let value = if key == "sequence_deg" { format!("[0, {v}]") } else { v.clone() };
        let text = format!("[{table}]\n{key} = {value}\n");
        match Plan::parse(&text, "plan.toml") {
            Ok(p) => {
                let got = match key {
                    "listen_s" => p.probe.listen_s,
                    "samples" => p.offsets.samples as f64,
                    "tolerance_deg" => p.offsets.tolerance_deg,
                    "sequence_deg" => p.step.sequence_deg[1],
                    "duty" => p.drive.duty,
                    _ => p.drive.time_s,
                };
                in_range(limit, got);
            }
            Err(m) => {
                names_place(&m, "plan.toml");
                prop_assert!(m.starts_with("plan.toml:2:"), "not at the value: {m}");
            }
        }
    }

    /// A drive script's times and stick values.
    #[test]
    fn script_numbers(v in hostile_text(), stick in any::<bool>()) {
        let line = if stick { format!("0 drive {v} 0 0\n") } else { format!("{v} quit\n") };
        match Script::parse(&line, "s.txt") {
            Ok(s) => {
                let steps = s.into_steps();
                if stick {
                    prop_assert_eq!(steps.len(), 1);
                } else {
                    // A blank time is an empty line: nothing to do.
                    prop_assert!(steps.len() <= 1);
                    if let Some((t, _)) = steps.first() {
                        prop_assert!(t.as_secs_f64() <= limits::SCRIPT_TIME_S.max);
                    }
                }
            }
            Err(m) => names_place(&m, "s.txt"),
        }
    }

    /// Every numeric key of a scenario.
    #[test]
    fn scenario_numbers(v in hostile_toml(), which in 0usize..8) {
        let text = match which {
            0 => format!("[true_offset_rotations]\nfront_left = {v}\n"),
            1 => format!("[[fault]]\nkind = \"noisy_encoder\"\ncorners = [\"front_left\"]\nsigma_deg = {v}\n"),
            2 => format!("[[fault]]\nkind = \"slipping_magnet\"\ncorners = [\"front_left\"]\ndrift_deg_per_s = {v}\n"),
            3 => format!("[[fault]]\nkind = \"roborio_present\"\nafter_ms = {v}\n"),
            4 => format!("[[fault]]\nkind = \"bus_silent_after_ms\"\nms = {v}\n"),
            5 => format!("[[fault]]\nkind = \"navx_corrupt\"\nfraction = {v}\n"),
            6 => format!("seed = {v}\n"),
            _ => format!("[[fault]]\nkind = \"persisted_params\"\ncorners = [\"front_left\"]\nparams = {{ p_0 = {v} }}\n"),
        };
        match Scenario::parse("sc.toml", &text) {
            Ok(s) => {
                for (_, r) in s.true_offset_rotations {
                    prop_assert!((0.0..1.0).contains(&r));
                }
                for f in s.faults {
                    use swerve_bringup::sim::scenario::FaultKind as K;
                    match f.kind {
                        K::NoisyEncoder { sigma_deg } => in_range(&limits::SCENARIO_SIGMA_DEG, sigma_deg),
                        K::SlippingMagnet { drift_deg_per_s } => in_range(&limits::SCENARIO_DRIFT_DEG_S, drift_deg_per_s),
                        K::RoborioPresent { after_ms } => in_range(&limits::SCENARIO_MS, after_ms as f64),
                        K::BusSilentAfterMs { ms } => in_range(&limits::SCENARIO_MS, ms as f64),
                        K::NavxCorrupt { fraction } => in_range(&limits::SCENARIO_FRACTION, fraction),
                        K::PersistedParams { params, .. } => {
                            for (_, p) in params {
                                if let swerve_bringup::devices::rev::ParamValue::Float(x) = p {
                                    prop_assert!(x.is_finite());
                                }
                            }
                        }
                        _ => {}
                    }
                }
            }
            Err(e) => names_place(&e.to_string(), "sc.toml"),
        }
    }

    /// Every numeric key of a profile: a hostile value is refused with its place, or the profile
    /// is usable (and its geometry gives working kinematics).
    #[test]
    fn profile_numbers(v in hostile_toml(), which in 0usize..PROFILE_KEYS.len()) {
        let (section, key) = PROFILE_KEYS[which];
        let text = set_key(SEED_PROFILE, section, key, &v);
        let (p, report) = profile::check_text(&text, "p.toml");
        if let Some(p) = p {
                prop_assert!(!report.has_errors());
                prop_assert!(p.robot.wheelbase_m.is_finite() && p.robot.wheelbase_m > 0.0);
                prop_assert!(p.robot.max_speed_mps.is_finite());
                let at: Vec<Translation2d> = p
                    .positions()
                    .iter()
                    .map(|t| Translation2d::new(t.x_m, t.y_m))
                    .collect();
                prop_assert!(SwerveKinematics::new(&at).is_ok(), "kinematics of an accepted profile failed");
        } else {
                let errors: Vec<_> = report.errors().collect();
                prop_assert!(!errors.is_empty());
                let json = report.to_json();
                for d in json.iter().filter(|d| d.severity == profile::Severity::Error) {
                    prop_assert!(d.line.is_some(), "an error without a line: {}", d.message);
                    prop_assert!(d.message.len() <= MAX_MESSAGE, "{}", d.message);
                }
        }
    }

    /// A candump line: parsed or refused with a column and a short excerpt.
    #[test]
    fn candump_lines(s in "[ -~]{0,200}", n in 0usize..400) {
        let line = format!("(1.0) can0 {}#{s}", "0".repeat(n));
        if let Err(e) = swerve_bringup::can::log::parse_line(&line) {
            prop_assert!(e.column >= 1);
            prop_assert!(e.text.chars().count() <= input::EXCERPT_CHARS, "{}", e.text);
        }
        if let Err(e) = swerve_bringup::can::log::parse_line(&s) {
            prop_assert!(e.text.chars().count() <= input::EXCERPT_CHARS);
        }
    }
}

/// Numeric keys of the seed profile (`[section] key`; `position_m` is the front-left corner's x).
const PROFILE_KEYS: &[(&str, &str)] = &[
    ("robot", "wheelbase_m"),
    ("robot", "track_width_m"),
    ("robot", "max_speed_mps"),
    ("drivetrain", "steer_ratio"),
    ("drivetrain", "drive_ratio"),
    ("drivetrain", "wheel_diameter_m"),
    ("spin", "kp"),
    ("spin", "kd"),
    ("drive", "kv"),
    ("spin", "current_limit_a"),
    ("drive", "closed_loop_ramp_s"),
    ("drive", "voltage_compensation_v"),
    ("spin", "status_period_ms"),
    ("bus", "bitrate_bps"),
    ("corners.front_left", "position_m"),
    ("corners.front_left", "drive_id"),
];

/// The profile text with `[section] key` set to `value` (the key added if the section lacks
/// it; a position's x replaced).
fn set_key(text: &str, section: &str, key: &str, value: &str) -> String {
    // A placeholder, replaced by the raw text afterwards: the value need not be valid TOML.
    const MARK: &str = "\"@@VALUE@@\"";
    let mut doc: toml_edit::DocumentMut = text.parse().unwrap();
    let mut t = doc.as_table_mut() as &mut dyn toml_edit::TableLike;
    for part in section.split('.') {
        if t.get(part).is_none() {
            t.insert(part, toml_edit::table());
        }
        t = t.get_mut(part).unwrap().as_table_like_mut().unwrap();
    }
    if key == "position_m" {
        let y = t
            .get(key)
            .and_then(|p| p.as_array())
            .and_then(|a| a.get(1))
            .map_or_else(|| "0.29".to_string(), ToString::to_string);
        t.insert(
            key,
            toml_edit::value(format!("@@[@@VALUE@@, {}]@@", y.trim())),
        );
        return doc
            .to_string()
            .replace("\"@@[", "[")
            .replace("]@@\"", "]")
            .replace("@@VALUE@@", value);
    }
    t.insert(key, toml_edit::value("@@VALUE@@"));
    doc.to_string().replace(MARK, value)
}

/// Every value the sweep found, pinned: the panics and false passes of issue 17.
#[test]
fn the_issues_examples_are_refused_at_their_place() {
    let m = Plan::parse("[probe]\nlisten_s = 1e300\n", "p.toml").unwrap_err();
    assert!(
        m.starts_with("p.toml:2:12:") && m.contains("(0, 600]"),
        "{m}"
    );
    let m = Plan::parse("[offsets]\ntolerance_deg = nan\n", "p.toml").unwrap_err();
    assert!(
        m.starts_with("p.toml:2:17:") && m.contains("not a finite number"),
        "{m}"
    );
    let m = Plan::parse("[offsets]\nsamples = 1000000000\n", "p.toml").unwrap_err();
    assert!(m.contains("1–100000"), "{m}");
    let m = Script::parse("1e300 quit\n", "s.txt").unwrap_err();
    assert!(m.starts_with("s.txt:1:1:"), "{m}");
    let long = format!("{} quit\n", "9".repeat(301));
    let m = Script::parse(&long, "s.txt").unwrap_err();
    assert!(m.len() < 200 && m.contains('…'), "{m}");
    // A misspelt command is an unknown command, with the list, not a wrong argument count.
    let m = Script::parse("0 drvie 1 0 0\n", "s.txt").unwrap_err();
    assert!(m.starts_with("s.txt:1:3: unknown command `drvie`"), "{m}");
    assert!(m.contains("reset-pose"), "{m}");
    // The threshold that made `step --max-error nan` pass.
    assert!(limits::STEP_MAX_ERROR_DEG.parse("nan").is_err());
    assert!(limits::RUN_DURATION_S.parse("1e300").is_err());
    // Huge geometry is refused at profile check, with its place, not found later as
    // "the modules are all at the same point".
    let text = set_key(SEED_PROFILE, "robot", "wheelbase_m", "1e200");
    let (p, report) = profile::check_text(&text, "p.toml");
    assert!(p.is_none());
    let r = report.render();
    assert!(
        r.contains("`robot.wheelbase_m` = 1e200 is out of range"),
        "{r}"
    );
    assert!(!r.contains("same point"), "{r}");
    let text = set_key(SEED_PROFILE, "corners.front_left", "position_m", "1e200");
    assert!(profile::check_text(&text, "p.toml").0.is_none());
}

/// Scenario parsing is linear in the number of faults: positions come from a line table built
/// once (it counted lines from the start of the file for every fault, quadratic). 30 000 faults
/// is about the most a scenario of the 1 MiB limit holds; quadratic, this took minutes.
#[test]
fn a_scenario_with_thirty_thousand_faults_parses() {
    let mut text = String::new();
    for i in 0..30_000 {
        let _ = writeln!(
            text,
            "[[fault]]\nkind = \"roborio_present\"\nafter_ms = {i}"
        );
    }
    let s = Scenario::parse("big.toml", &text).unwrap();
    assert_eq!(s.faults.len(), 30_000);
    assert_eq!(s.faults[29_999].at, "big.toml:89999:8");
}

/// README "Input limits" shows the table the code uses (one table for flags and files).
#[test]
fn readme_lists_the_limits_table() {
    let readme = include_str!("../README.md");
    let table = limits::markdown();
    assert!(
        readme.contains(&table),
        "README's input limits table differs from input::limits; put this in README:\n{table}"
    );
    for (key, l) in profile::limits::PROFILE_LIMITS {
        assert!(
            readme.contains(&format!("| `{key}` | {} |", l.range_text())),
            "README lacks the profile limit of {key}"
        );
    }
}
