//! Reading a profile: parse with `toml_edit` (which keeps byte spans), walk the document by hand
//! against the schema, and collect every problem before giving up.
//!
//! A hand-written walk rather than `serde` with `deny_unknown_fields`: serde stops at the first
//! error, and the issue asks for all of them at once, each pointing at its exact bytes.

use std::collections::{BTreeMap, HashMap};
use std::f64::consts::TAU;
use std::ops::Range;

use toml_edit::{Document, Item, TableLike, Value};

use super::diag::{Diagnostic, Report, did_you_mean};
use super::model::{
    BusConfig, Calibration, Corner, DeviceKind, Drivetrain, Encoder, Gyro, GyroKind, HistoryEntry,
    IdleMode, Module, Motor, MotorController, MotorSettings, OffsetConvention, Profile, Robot,
    SCHEMA_VERSION, SettingChange, SpinFeedback, Translation, USUAL_CORNERS,
};
use super::presets;

type Span = Option<Range<usize>>;

/// Spread (degrees) above which a recorded calibration is flagged by `check`.
pub const LARGE_SPREAD_DEG: f64 = 1.0;

/// The largest current limit a profile may ask for, A (above a NEO Vortex's 211 A stall current
/// nothing is limited).
pub const MAX_CURRENT_LIMIT_A: i64 = 200;

/// Which motors a `[spin]` / `[drive]` table is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Spin,
    Drive,
}

impl Role {
    const fn table(self) -> &'static str {
        match self {
            Self::Spin => "spin",
            Self::Drive => "drive",
        }
    }

    /// Units of `kp`, `ki`, `kd`, `kv` (see [`MotorSettings`]).
    const fn gain_units(self) -> [&'static str; 4] {
        match self {
            Self::Spin => [
                "duty cycle per motor rotation of position error",
                "duty cycle per (motor rotation × second) of accumulated error",
                "duty cycle per (motor rotation per second) of error change",
                "",
            ],
            Self::Drive => [
                "duty cycle per motor rotation per second of velocity error",
                "duty cycle per motor rotation of accumulated velocity error",
                "duty cycle per (motor rotation per second²) of error change",
                "duty cycle per motor rotation per second of the setpoint",
            ],
        }
    }
}

/// Where each default of `[spin]` and `[drive]` comes from:
/// * spin `kp` 0.25 — the seed ("We set the Kp to 0.25 and the spin was very snappy");
/// * drive `kp` — REV's `MAXSwerve` template (`Configs.java`: `drivingConfig.closedLoop.pid(0.04,
///   0, 0)` with the encoder in metres per second), 0.04 duty per m/s of wheel speed, i.e.
///   0.04 × the wheel travel per motor rotation;
/// * drive `kv` — the same template's `velocityFF(1 / kDriveWheelFreeSpeedRps)`: full output at
///   the motor's free speed, 1 / (free speed in rotations per second);
/// * `ki`, `kd` 0 — both template loops are P(F) only;
/// * `idle_mode` brake — the template's `idleMode(IdleMode.kBrake)` on both motors;
/// * `current_limit_a` 20 (spin) and 50 (drive) — the template's `smartCurrentLimit(20)` and
///   `smartCurrentLimit(50)`; `free_current_limit_a` the same (`REVLib`'s one-argument
///   `smartCurrentLimit` sets one limit at every speed);
/// * `closed_loop_ramp_s` 0, `voltage_compensation_v` 0 (off) — REV's factory values
///   (`SparkParameters`: Closed Loop Ramp Rate 0, `NO_VOLTAGE_COMP`), which the template keeps;
/// * `status_period_ms` 20 — REV's default `STATUS_2` period (spark-frames JSON).
///
/// On a `TalonFX` the gains are the same (in the same motor terms; the tool converts them to
/// Phoenix 6 volts), but the current limits follow CTRE's 2026 Tuner X swerve generator
/// (TALONFX.md §4): a stator limit of 60 A on the spin motors (`steerInitialConfigs`) and of
/// `kSlipCurrent` = 120 A on the drive motors, and a supply limit of 70 A on both (the drive's
/// `driveInitialConfigs`, and Phoenix 6's factory value, TALONFX.md §1(a)).
#[derive(Debug, Clone, Copy)]
struct MotorDefaults;

/// The supply current limit of a `TalonFX` unless the profile says otherwise, A.
const TALONFX_SUPPLY_LIMIT_A: u32 = 70;

impl MotorDefaults {
    fn for_role(role: Role, dt: &Drivetrain) -> MotorSettings {
        let mut m = Self::spark(role, dt);
        let ctrl = match role {
            Role::Spin => dt.spin_controller,
            Role::Drive => dt.drive_controller,
        };
        if ctrl == MotorController::TalonFx {
            m.current_limit_a = match role {
                Role::Spin => 60,
                Role::Drive => 120,
            };
            m.free_current_limit_a = m.current_limit_a;
            m.supply_current_limit_a = Some(TALONFX_SUPPLY_LIMIT_A);
        }
        m
    }

    fn spark(role: Role, dt: &Drivetrain) -> MotorSettings {
        match role {
            Role::Spin => MotorSettings {
                kp: 0.25,
                ki: 0.0,
                kd: 0.0,
                kv: 0.0,
                idle_mode: IdleMode::Brake,
                current_limit_a: 20,
                free_current_limit_a: 20,
                supply_current_limit_a: None,
                closed_loop_ramp_s: 0.0,
                voltage_compensation_v: 0.0,
                status_period_ms: 20,
            },
            Role::Drive => MotorSettings {
                kp: 0.04 * dt.metres_per_drive_rotation(),
                ki: 0.0,
                kd: 0.0,
                kv: 60.0 / dt.drive_motor.free_speed_rpm(),
                idle_mode: IdleMode::Brake,
                current_limit_a: 50,
                free_current_limit_a: 50,
                supply_current_limit_a: None,
                closed_loop_ramp_s: 0.0,
                voltage_compensation_v: 0.0,
                status_period_ms: 20,
            },
        }
    }
}

/// Parses and validates profile text. Returns the resolved profile when there are no errors,
/// and always the report (errors and warnings, in file order).
#[must_use]
pub fn check_text(text: &str, origin: &str) -> (Option<Profile>, Report) {
    let mut w = Walker { diags: Vec::new() };
    let profile = match Document::parse(text) {
        Ok(doc) => w.profile(doc.as_table()),
        Err(e) => {
            let msg = e.message().trim();
            let mut lines = msg.lines();
            let head = lines.next().unwrap_or("invalid TOML");
            let rest: Vec<&str> = lines.map(str::trim).filter(|l| !l.is_empty()).collect();
            let head = match e.span().and_then(|r| text.get(r)) {
                Some(key) if head == "duplicate key" && !key.is_empty() => {
                    format!(
                        "duplicate key `{}`: a key can be set only once per table",
                        key.trim()
                    )
                }
                _ => head.to_string(),
            };
            let mut d = Diagnostic::error(format!("TOML syntax error: {head}"), e.span());
            if !rest.is_empty() {
                d = d.with_label(rest.join("; "));
            }
            w.diags.push(d);
            None
        }
    };
    let mut diags = w.diags;
    // File order: by span start; diagnostics without a span go last, in the order found.
    diags.sort_by_key(|d| d.span.as_ref().map_or(usize::MAX, |s| s.start));
    let report = Report {
        origin: origin.to_string(),
        text: text.to_string(),
        diagnostics: diags,
    };
    let profile = if report.has_errors() { None } else { profile };
    (profile, report)
}

/// A word as it can be pasted into a shell: quoted when it holds anything but [A-Za-z0-9._-].
#[must_use]
pub(crate) fn shell_word(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// Formats one key for a dotted path, quoting it when it is not a bare key.
#[must_use]
pub fn key_text(key: &str) -> String {
    if !key.is_empty()
        && key
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
    {
        key.to_string()
    } else {
        format!("{key:?}")
    }
}

/// `name` as a message quotes it: at most [`QUOTED_NAME_CHARS`] characters, then `…`.
fn clipped(name: &str) -> std::borrow::Cow<'_, str> {
    match name.char_indices().nth(QUOTED_NAME_CHARS) {
        Some((at, _)) => format!("{}…", &name[..at]).into(),
        None => name.into(),
    }
}

/// The longest key or table name a message quotes whole.
const QUOTED_NAME_CHARS: usize = 80;

fn join(parent: &str, key: &str) -> String {
    if parent.is_empty() {
        key_text(key)
    } else {
        format!("{parent}.{}", key_text(key))
    }
}

fn type_name(item: &Item) -> &'static str {
    match item {
        Item::None => "nothing",
        Item::Value(v) => v.type_name(),
        Item::Table(_) => "table",
        Item::ArrayOfTables(_) => "array of tables",
    }
}

#[derive(Clone, Copy)]
struct Tab<'a> {
    t: &'a dyn TableLike,
    span: Option<(usize, usize)>,
}

struct Walker {
    diags: Vec<Diagnostic>,
}

/// What a corner looks like while checking.
struct RawCorner {
    name: String,
    span: Span,
    drive_id: Option<(u8, Span)>,
    spin_id: Option<(u8, Span)>,
    encoder: Option<(Encoder, Span)>,
    module: Option<(String, Span)>,
    position: Option<Translation>,
}

struct RawModule {
    module: Module,
    span: Span,
    offset_span: Span,
    /// Span of `encoder_inverted`'s value (or of the module's table when it is not written).
    encoder_inverted_span: Span,
    /// Span of each history entry's `spread_deg` (or of the entry).
    spread_spans: Vec<Span>,
    ok: bool,
}

fn range(s: Option<(usize, usize)>) -> Span {
    s.map(|(a, b)| a..b)
}

fn pair(s: Span) -> Option<(usize, usize)> {
    s.map(|r| (r.start, r.end))
}

impl Walker {
    fn push(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    fn error(&mut self, path: &str, message: String, span: Span, label: Option<String>) {
        let mut d = Diagnostic::error(message, span).with_path(path);
        if let Some(l) = label {
            d = d.with_label(l);
        }
        self.push(d);
    }

    fn unknown_keys(&mut self, tab: Tab<'_>, path: &str, allowed: &[&str]) {
        for (k, item) in tab.t.iter() {
            if allowed.contains(&k) {
                continue;
            }
            let key = tab.t.key(k);
            // For a [table] header, underline the whole dotted path, not just the last key.
            let span = match item {
                Item::Table(t) if !t.is_dotted() => {
                    t.span().or_else(|| key.and_then(toml_edit::Key::span))
                }
                _ => key.and_then(toml_edit::Key::span),
            };
            let label = match did_you_mean(k, allowed) {
                Some(s) => format!("did you mean `{s}`?"),
                None => format!("expected one of: {}", allowed.join(", ")),
            };
            let full = join(path, k);
            // A name can be as long as the file: the message quotes its start (the snippet
            // underlines all of it).
            let name = clipped(&full);
            let what = match item {
                Item::Table(t) if !t.is_dotted() => format!("unknown table [{name}]"),
                Item::ArrayOfTables(_) => format!("unknown array of tables [[{name}]]"),
                _ => format!("unknown key `{name}`"),
            };
            self.error(&full, what, span, Some(label));
        }
    }

    /// The item at `key` with the span of its value (or of its key when the value has none).
    fn get<'a>(tab: Tab<'a>, key: &str) -> Option<(&'a Item, Span)> {
        let (k, item) = tab.t.get_key_value(key)?;
        if item.is_none() {
            return None;
        }
        let span = item.span().or_else(|| k.span());
        Some((item, span))
    }

    fn missing(&mut self, tab: Tab<'_>, path: &str, key: &str, hint: &str) {
        let full = join(path, key);
        let what = if path.is_empty() {
            "the top level".to_string()
        } else {
            format!("[{path}]")
        };
        self.error(
            &full,
            format!("missing key `{full}` in {what}"),
            range(tab.span),
            Some(format!("add `{key} = …` ({hint})")),
        );
    }

    fn wrong_type(&mut self, path: &str, expected: &str, item: &Item, span: Span) {
        self.error(
            path,
            format!("`{path}` must be {expected}, found {}", type_name(item)),
            span,
            Some(format!("expected {expected}")),
        );
    }

    fn table<'a>(
        &mut self,
        parent: Tab<'a>,
        path: &str,
        key: &str,
        required: bool,
        hint: &str,
    ) -> Option<Tab<'a>> {
        let full = join(path, key);
        let Some((item, span)) = Self::get(parent, key) else {
            if required {
                self.error(
                    &full,
                    format!("missing table [{full}]"),
                    range(parent.span),
                    Some(format!("add a [{full}] table ({hint})")),
                );
            }
            return None;
        };
        let key_span = parent.t.key(key).and_then(toml_edit::Key::span);
        match item {
            Item::Table(t) => Some(Tab {
                t,
                span: pair(t.span().or(key_span)),
            }),
            Item::Value(Value::InlineTable(t)) => Some(Tab {
                t,
                span: pair(t.span().or(span)),
            }),
            other => {
                self.wrong_type(&full, "a table", other, span);
                None
            }
        }
    }

    fn number(
        &mut self,
        tab: Tab<'_>,
        path: &str,
        key: &str,
        hint: &str,
        required: bool,
    ) -> Option<(f64, Span)> {
        let full = join(path, key);
        let Some((item, span)) = Self::get(tab, key) else {
            if required {
                self.missing(tab, path, key, hint);
            }
            return None;
        };
        let v = match item {
            Item::Value(Value::Float(f)) => *f.value(),
            Item::Value(Value::Integer(i)) => *i.value() as f64,
            other => {
                self.wrong_type(&full, &format!("a number ({hint})"), other, span);
                return None;
            }
        };
        if !v.is_finite() {
            self.error(
                &full,
                format!(
                    "`{full}` must be a finite number, found `{}`",
                    non_finite(v)
                ),
                span,
                Some("TOML allows nan and inf, a profile does not".into()),
            );
            return None;
        }
        // The key's range. Zero and negative values get the key's own check and message
        // (positive, not negative) after this.
        if let Some(l) = super::limits::of(&full)
            && (v > l.max || (v > 0.0 && !l.contains(v)))
        {
            self.error(
                &full,
                format!("`{full}` = {} is out of range", crate::input::show(v)),
                span,
                Some(format!("expected {} of {}", l.what, l.range_text())),
            );
            return None;
        }
        Some((v, span))
    }

    fn positive(
        &mut self,
        tab: Tab<'_>,
        path: &str,
        key: &str,
        hint: &str,
        required: bool,
    ) -> Option<f64> {
        let (v, span) = self.number(tab, path, key, hint, required)?;
        if v <= 0.0 {
            let full = join(path, key);
            self.error(
                &full,
                format!("`{full}` must be greater than 0, found {v:?}"),
                span,
                Some(format!("expected a positive number ({hint})")),
            );
            return None;
        }
        Some(v)
    }

    fn offset(
        &mut self,
        tab: Tab<'_>,
        path: &str,
        key: &str,
        required: bool,
    ) -> Option<(f64, Span)> {
        let (v, span) = self.number(tab, path, key, "rotations in [0, 1)", required)?;
        if !(0.0..1.0).contains(&v) {
            let full = join(path, key);
            self.error(&full, format!("`{full}` = {v:?} is out of range"), span, Some("expected rotations in [0, 1): the raw absolute-encoder reading with the wheel facing forward".into()));
            return None;
        }
        Some((v, span))
    }

    fn integer(
        &mut self,
        tab: Tab<'_>,
        path: &str,
        key: &str,
        hint: &str,
        required: bool,
    ) -> Option<(i64, Span)> {
        let full = join(path, key);
        let Some((item, span)) = Self::get(tab, key) else {
            if required {
                self.missing(tab, path, key, hint);
            }
            return None;
        };
        if let Item::Value(Value::Integer(i)) = item {
            Some((*i.value(), span))
        } else {
            self.wrong_type(&full, &format!("an integer ({hint})"), item, span);
            None
        }
    }

    fn can_id(
        &mut self,
        tab: Tab<'_>,
        path: &str,
        key: &str,
        hint: &str,
        required: bool,
    ) -> Option<(u8, Span)> {
        let (v, span) = self.integer(tab, path, key, hint, required)?;
        if (1..=62).contains(&v) {
            Some((v as u8, span))
        } else {
            let full = join(path, key);
            self.error(
                &full,
                format!("CAN ID {v} is out of range for `{full}`"),
                span,
                Some("expected 1–62 (0 is every device's factory default, 63 is reserved)".into()),
            );
            None
        }
    }

    fn boolean(&mut self, tab: Tab<'_>, path: &str, key: &str) -> Option<bool> {
        let (item, span) = Self::get(tab, key)?;
        if let Item::Value(Value::Boolean(b)) = item {
            Some(*b.value())
        } else {
            self.wrong_type(&join(path, key), "true or false", item, span);
            None
        }
    }

    fn string(
        &mut self,
        tab: Tab<'_>,
        path: &str,
        key: &str,
        hint: &str,
        required: bool,
    ) -> Option<(String, Span)> {
        let full = join(path, key);
        let Some((item, span)) = Self::get(tab, key) else {
            if required {
                self.missing(tab, path, key, hint);
            }
            return None;
        };
        if let Item::Value(Value::String(s)) = item {
            Some((s.value().clone(), span))
        } else {
            self.wrong_type(&full, &format!("a string ({hint})"), item, span);
            None
        }
    }

    fn choice<'n>(
        &mut self,
        tab: Tab<'_>,
        path: &str,
        key: &str,
        names: &[&'n str],
        required: bool,
    ) -> Option<(&'n str, Span)> {
        let hint = format!("one of {}", names.join(", "));
        let (s, span) = self.string(tab, path, key, &hint, required)?;
        if let Some(n) = names.iter().find(|n| **n == s) {
            return Some((n, span));
        }
        let full = join(path, key);
        let label = match did_you_mean(&s, names) {
            Some(m) => format!("did you mean \"{m}\"?"),
            None => format!("expected {hint}"),
        };
        self.error(
            &full,
            format!("unknown value \"{s}\" for `{full}`"),
            span,
            Some(label),
        );
        None
    }

    #[allow(clippy::too_many_lines)] // one schema table, checked key by key
    fn profile(&mut self, root: &Table) -> Option<Profile> {
        let root = Tab {
            t: root,
            span: None,
        };
        self.unknown_keys(
            root,
            "",
            &[
                "schema",
                "robot",
                "drivetrain",
                "spin",
                "drive",
                "bus",
                "gyro",
                "corners",
                "modules",
                "history",
            ],
        );
        let schema = match self.integer(root, "", "schema", "the profile format version, 1", true) {
            Some((v, _)) if v == i64::from(SCHEMA_VERSION) => Some(SCHEMA_VERSION),
            Some((v, span)) => {
                self.error(
                    "schema",
                    format!("unsupported profile schema {v}"),
                    span,
                    Some(format!("this swerve reads schema {SCHEMA_VERSION}")),
                );
                None
            }
            None => None,
        };
        let robot = self.robot(root);
        let (drivetrain, legacy_spin_kp) = self.drivetrain(root);
        let spin = drivetrain
            .as_ref()
            .and_then(|d| self.motor_settings(root, Role::Spin, d, legacy_spin_kp));
        let drive = drivetrain
            .as_ref()
            .and_then(|d| self.motor_settings(root, Role::Drive, d, None));
        let bus = self.bus(root);
        let gyro = self.gyro(root);
        let modules = self.modules(root);
        let history = self.setting_history(root);
        let corners = self.corners(root);
        let spin_ctrl = drivetrain.as_ref().map(|d| d.spin_controller);
        let corners = self.cross_check(
            corners.as_ref(),
            &modules,
            drivetrain.as_ref(),
            gyro.as_ref(),
            spin_ctrl,
        );
        self.warnings(&modules, corners.as_ref());
        let robot = robot?;
        let corners = self.resolve_corners(corners?, &modules, &robot)?;
        let modules: Vec<Module> = modules
            .into_iter()
            .map(|m| m.ok.then_some(m.module))
            .collect::<Option<_>>()?;
        Some(Profile {
            schema: schema?,
            robot,
            drivetrain: drivetrain?,
            spin: spin?,
            drive: drive?,
            bus: bus?,
            gyro: gyro?,
            corners,
            modules,
            history,
        })
    }

    /// The top-level `[[history]]`: each entry `at`, `command`, `key`, `to` and, when the key
    /// existed, `from`.
    fn setting_history(&mut self, root: Tab<'_>) -> Vec<SettingChange> {
        let Some(tables) = self.history_tables(root, "") else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (i, t) in tables.into_iter().enumerate() {
            let ep = format!("history[{i}]");
            self.unknown_keys(t, &ep, &["at", "command", "key", "from", "to"]);
            let at = self.datetime(t, &ep);
            let command = self.string(t, &ep, "command", "the command that made the change", true);
            let key = match self.string(
                t,
                &ep,
                "key",
                "the dotted key it changed, e.g. spin.kp",
                true,
            ) {
                Some((k, s)) if k.trim().is_empty() => {
                    self.error(
                        &ep,
                        format!("`{ep}.key` must name a key, found \"\""),
                        s,
                        None,
                    );
                    None
                }
                other => other,
            };
            let from = self.number(t, &ep, "from", "the value before", false);
            let to = self.number(t, &ep, "to", "the value written", true);
            if let (Some(at), Some((command, _)), Some((key, _)), Some((to, _))) =
                (at, command, key, to)
            {
                out.push(SettingChange {
                    at,
                    command,
                    key,
                    from: from.map(|x| x.0),
                    to,
                });
            }
        }
        out
    }

    fn robot(&mut self, root: Tab<'_>) -> Option<Robot> {
        let p = "robot";
        let t = self.table(root, "", p, true, "name and geometry")?;
        self.unknown_keys(
            t,
            p,
            &[
                "name",
                "wheelbase_m",
                "track_width_m",
                "max_speed_mps",
                "max_angular_speed_radps",
                "notes",
            ],
        );
        let name = self.string(t, p, "name", "the robot's name", true);
        let wheelbase = self.positive(
            t,
            p,
            "wheelbase_m",
            "front-to-back distance between module centres, metres",
            true,
        );
        let track = self.positive(
            t,
            p,
            "track_width_m",
            "left-to-right distance between module centres, metres",
            true,
        );
        let speed = self.positive(
            t,
            p,
            "max_speed_mps",
            "top wheel speed, metres per second",
            true,
        );
        let omega = if Self::get(t, "max_angular_speed_radps").is_some() {
            Some(self.positive(
                t,
                p,
                "max_angular_speed_radps",
                "top rotation rate, radians per second",
                true,
            )?)
        } else {
            None
        };
        let notes = self.string(t, p, "notes", "free text", false).map(|s| s.0);
        Some(Robot {
            name: name?.0,
            wheelbase_m: wheelbase?,
            track_width_m: track?,
            max_speed_mps: speed?,
            max_angular_speed_radps: omega,
            notes,
        })
    }

    /// `[drivetrain]`, and the spin P gain if it is written there (`drivetrain.spin_kp`, where
    /// profiles kept it before `[spin]` existed: still read, as `[spin] kp`).
    #[allow(clippy::too_many_lines)] // one schema table, checked key by key
    fn drivetrain(&mut self, root: Tab<'_>) -> (Option<Drivetrain>, Option<(f64, Span)>) {
        let p = "drivetrain";
        let Some(t) = self.table(root, "", p, true, "module type, ratios and motors") else {
            return (None, None);
        };
        self.unknown_keys(
            t,
            p,
            &[
                "module_type",
                "steer_ratio",
                "drive_ratio",
                "wheel_diameter_m",
                "spin_kp",
                "drive_controller",
                "spin_controller",
                "drive_motor",
                "spin_motor",
                "spin_feedback",
            ],
        );
        let names = presets::names();
        let has_type = Self::get(t, "module_type").is_some();
        let preset = self
            .choice(t, p, "module_type", &names, false)
            .and_then(|(n, _)| presets::preset(n));
        // Only demand ratios when no preset could fill them (and the type was not simply misspelt).
        let need = preset.is_none() && !has_type;
        let hint = |h: &str| {
            if need {
                format!("{h}; or set module_type to a known type")
            } else {
                h.to_string()
            }
        };
        let steer = self
            .positive(
                t,
                p,
                "steer_ratio",
                &hint("spin-motor rotations per module rotation"),
                need,
            )
            .or(preset.map(|x| x.steer_ratio));
        let drive = self
            .positive(
                t,
                p,
                "drive_ratio",
                &hint("drive-motor rotations per wheel rotation"),
                need,
            )
            .or(preset.map(|x| x.drive_ratio));
        let wheel = self
            .positive(
                t,
                p,
                "wheel_diameter_m",
                &hint("wheel diameter, metres"),
                need,
            )
            .or(preset.map(|x| x.wheel_diameter_m));
        let legacy_kp = self.number(
            t,
            p,
            "spin_kp",
            "spin position-loop P gain, duty cycle per spin-motor rotation (now `[spin] kp`)",
            false,
        );
        let ctrl = |w: &mut Self, key| match Self::get(t, key) {
            None => Some(MotorController::SparkMax),
            Some(_) => w
                .choice(t, p, key, MotorController::NAMES, true)
                .and_then(|(n, _)| MotorController::from_name(n)),
        };
        let drive_controller = ctrl(self, "drive_controller");
        let spin_controller = ctrl(self, "spin_controller");
        let motor = |w: &mut Self, key| match Self::get(t, key) {
            None => Some(Motor::Neo),
            Some(_) => w
                .choice(t, p, key, Motor::NAMES, true)
                .and_then(|(n, _)| Motor::from_name(n)),
        };
        let drive_motor = motor(self, "drive_motor");
        let spin_motor = motor(self, "spin_motor");
        for (role, ctrl, mot) in [
            ("drive", drive_controller, drive_motor),
            ("spin", spin_controller, spin_motor),
        ] {
            if let (Some(c), Some(m)) = (ctrl, mot)
                && c.is_spark() != m.is_rev()
            {
                let key = format!("{role}_motor");
                let span = Self::get(t, &key).and_then(|x| x.1).or(range(t.span));
                self.error(
                    &join(p, &key),
                    format!("a {} cannot run a {} ({role} motor)", c.name(), m.name()),
                    span,
                    Some(if m.is_rev() {
                        "NEO-family motors run on a SPARK MAX or SPARK Flex".into()
                    } else {
                        "Kraken and Falcon motors have an integrated Talon FX: use talon-fx".into()
                    }),
                );
            }
        }
        let spin_feedback = match Self::get(t, "spin_feedback") {
            None => Some(SpinFeedback::Rotor),
            Some((_, span)) => {
                let fb = self
                    .choice(t, p, "spin_feedback", SpinFeedback::NAMES, true)
                    .and_then(|(n, _)| SpinFeedback::from_name(n));
                if let Some(c) = spin_controller
                    && c != MotorController::TalonFx
                {
                    self.error(
                        "drivetrain.spin_feedback",
                        format!(
                            "`drivetrain.spin_feedback` is a Talon FX setting, but the spin controller is a {}",
                            c.name()
                        ),
                        span.clone(),
                        Some("remove it (a SPARK closes its loop on its own encoder)".into()),
                    );
                }
                if fb == Some(SpinFeedback::FusedCancoder) {
                    self.push(
                        Diagnostic::warning(
                            "fused-cancoder needs a Phoenix Pro license on every spin Talon FX",
                            span,
                        )
                        .with_path("drivetrain.spin_feedback")
                        .with_label("an unlicensed Talon falls back to remote-cancoder and reports Fault_UsingFusedCANcoderWhileUnlicensed"),
                    );
                }
                fb
            }
        };
        let dt = (|| {
            Some(Drivetrain {
                module_type: preset.map(|x| x.name.to_string()),
                steer_ratio: steer?,
                drive_ratio: drive?,
                wheel_diameter_m: wheel?,
                drive_controller: drive_controller?,
                spin_controller: spin_controller?,
                drive_motor: drive_motor?,
                spin_motor: spin_motor?,
                spin_feedback: spin_feedback?,
            })
        })();
        (dt, legacy_kp)
    }

    /// `[spin]` or `[drive]`: what the tool sets on those motor controllers. Every key is
    /// optional; the defaults are cited in [`MotorDefaults`].
    #[allow(clippy::too_many_lines)] // one schema table, checked key by key
    fn motor_settings(
        &mut self,
        root: Tab<'_>,
        role: Role,
        dt: &Drivetrain,
        legacy_kp: Option<(f64, Span)>,
    ) -> Option<MotorSettings> {
        let p = role.table();
        let d = MotorDefaults::for_role(role, dt);
        let t = self.table(root, "", p, false, "");
        let before = self.error_count();
        let mut keys = vec![
            "kp",
            "ki",
            "kd",
            "idle_mode",
            "current_limit_a",
            "free_current_limit_a",
            "closed_loop_ramp_s",
            "voltage_compensation_v",
            "status_period_ms",
            "supply_current_limit_a",
        ];
        // kv is read for both, so a spin kv gets its own message below instead of "unknown".
        keys.push("kv");
        let unit = role.gain_units();
        let gain = |w: &mut Self, key: &str, hint: &str, default: f64| -> f64 {
            let Some(t) = t else { return default };
            match w.number(t, p, key, hint, false) {
                Some((v, _)) if v >= 0.0 => v,
                Some((v, span)) => {
                    let full = join(p, key);
                    w.error(
                        &full,
                        format!("`{full}` must not be negative, found {v}"),
                        span,
                        Some("a negative gain drives the motor away from its target".into()),
                    );
                    default
                }
                None => default,
            }
        };
        if let Some(t) = t {
            self.unknown_keys(t, p, &keys);
        }
        let kp_given = t.and_then(|t| Self::get(t, "kp"));
        let kp_default = match (legacy_kp, kp_given) {
            (Some((_, span)), Some(_)) => {
                self.error(
                    "drivetrain.spin_kp",
                    "the spin P gain is given twice: `drivetrain.spin_kp` and `[spin] kp`".into(),
                    span,
                    Some("remove `drivetrain.spin_kp` (its place is now `[spin] kp`)".into()),
                );
                d.kp
            }
            (Some((v, span)), None) if v < 0.0 => {
                self.error(
                    "drivetrain.spin_kp",
                    format!("`drivetrain.spin_kp` must not be negative, found {v}"),
                    span,
                    Some("a negative gain drives the module away from its target".into()),
                );
                d.kp
            }
            (Some((v, _)), None) => v,
            (None, _) => d.kp,
        };
        let kp = gain(self, "kp", unit[0], kp_default);
        let ki = gain(self, "ki", unit[1], d.ki);
        let kd = gain(self, "kd", unit[2], d.kd);
        let kv = if role == Role::Drive {
            gain(self, "kv", unit[3], d.kv)
        } else {
            if let Some((_, span)) = t.and_then(|t| Self::get(t, "kv")) {
                self.error(
                    "spin.kv",
                    "`spin.kv`: a velocity feedforward, but the spin motors run a position loop"
                        .into(),
                    span,
                    Some("remove it (only [drive] takes kv)".into()),
                );
            }
            0.0
        };
        let idle_mode = match t.and_then(|t| self.choice(t, p, "idle_mode", IdleMode::NAMES, false))
        {
            Some(("coast", _)) => IdleMode::Coast,
            Some(_) => IdleMode::Brake,
            None => d.idle_mode,
        };
        let amps = |w: &mut Self, key: &str, default: u32| -> u32 {
            let Some(t) = t else { return default };
            match w.integer(t, p, key, "amps, a whole number", false) {
                Some((v, _)) if (1..=MAX_CURRENT_LIMIT_A).contains(&v) => v as u32,
                Some((v, span)) => {
                    let full = join(p, key);
                    w.error(
                        &full,
                        format!("`{full}` = {v} is out of range"),
                        span,
                        Some(format!("expected 1–{MAX_CURRENT_LIMIT_A} A")),
                    );
                    default
                }
                None => default,
            }
        };
        let current_limit_a = amps(self, "current_limit_a", d.current_limit_a);
        let free_current_limit_a = amps(self, "free_current_limit_a", current_limit_a);
        let supply_current_limit_a = d
            .supply_current_limit_a
            .map(|s| amps(self, "supply_current_limit_a", s));
        // Keys one vendor has and the other does not: refused, never silently dropped.
        let ctrl = match role {
            Role::Spin => dt.spin_controller,
            Role::Drive => dt.drive_controller,
        };
        let talon = ctrl == MotorController::TalonFx;
        let only = |w: &mut Self, key: &str, msg: String, label: &str| {
            if let Some((_, span)) = t.and_then(|t| Self::get(t, key)) {
                w.error(&join(p, key), msg, span, Some(label.into()));
            }
        };
        if talon {
            only(
                self,
                "free_current_limit_a",
                format!("`{p}.free_current_limit_a`: a Talon FX has no free-speed current limit"),
                "use current_limit_a (the stator limit) and supply_current_limit_a",
            );
            if let Some((v, span)) =
                t.and_then(|t| Self::get(t, "closed_loop_ramp_s"))
                    .and_then(|(i, s)| {
                        i.as_float()
                            .or(i.as_integer().map(|x| x as f64))
                            .map(|v| (v, s))
                    })
                && v != 0.0
            {
                self.error(
                    &join(p, "closed_loop_ramp_s"),
                    format!("`{p}.closed_loop_ramp_s`: this swerve does not set a Talon FX's closed-loop ramp yet"),
                    span,
                    Some("remove it or set 0 (no ramp, the Talon's factory value)".into()),
                );
            }
        } else {
            only(
                self,
                "supply_current_limit_a",
                format!(
                    "`{p}.supply_current_limit_a`: a {} has no supply current limit",
                    ctrl.name()
                ),
                "remove it (it is a Talon FX setting)",
            );
        }
        let ranged =
            |w: &mut Self, key: &str, ok: &dyn Fn(f64) -> bool, hint: &str, default: f64| {
                let Some(t) = t else { return default };
                match w.number(t, p, key, hint, false) {
                    Some((v, _)) if ok(v) => v,
                    Some((v, span)) => {
                        let full = join(p, key);
                        w.error(
                            &full,
                            format!("`{full}` = {v} is out of range"),
                            span,
                            Some(format!("expected {hint}")),
                        );
                        default
                    }
                    None => default,
                }
            };
        let closed_loop_ramp_s = ranged(
            self,
            "closed_loop_ramp_s",
            &|v| (0.0..=10.0).contains(&v),
            "0–10 seconds from neutral to full output (0: no ramp)",
            d.closed_loop_ramp_s,
        );
        let voltage_compensation_v = ranged(
            self,
            "voltage_compensation_v",
            &|v| v == 0.0 || (6.0..=16.0).contains(&v),
            "0 (off) or 6–16 volts",
            d.voltage_compensation_v,
        );
        let status_period_ms = match t.and_then(|t| {
            self.integer(
                t,
                p,
                "status_period_ms",
                "milliseconds, a whole number",
                false,
            )
        }) {
            Some((v, _)) if (1..=100).contains(&v) => v as u32,
            Some((v, span)) => {
                let full = join(p, "status_period_ms");
                self.error(
                    &full,
                    format!("`{full}` = {v} is out of range"),
                    span,
                    Some(
                        "expected 1–100 ms (the tool's loops read the encoder every 10–20 ms)"
                            .into(),
                    ),
                );
                d.status_period_ms
            }
            None => d.status_period_ms,
        };
        (self.error_count() == before).then_some(MotorSettings {
            kp,
            ki,
            kd,
            kv,
            idle_mode,
            current_limit_a,
            free_current_limit_a,
            supply_current_limit_a,
            closed_loop_ramp_s,
            voltage_compensation_v,
            status_period_ms,
        })
    }

    fn bus(&mut self, root: Tab<'_>) -> Option<BusConfig> {
        let p = "bus";
        let t = self.table(root, "", p, true, "the SocketCAN interface")?;
        self.unknown_keys(t, p, &["interface", "bitrate_bps"]);
        let iface = match self.string(
            t,
            p,
            "interface",
            "SocketCAN interface name, e.g. \"can0\"",
            true,
        ) {
            Some((s, span)) if s.is_empty() || s.len() > 15 || s.contains(['/', ' ']) => {
                self.error(
                    "bus.interface",
                    format!("`bus.interface` = \"{s}\" is not a network interface name"),
                    span,
                    Some(
                        "expected a name like \"can0\" (1–15 characters, no spaces or slashes)"
                            .into(),
                    ),
                );
                None
            }
            other => other.map(|s| s.0),
        };
        let bitrate = match self.integer(t, p, "bitrate_bps", "bits per second", false) {
            None => Some(1_000_000),
            Some((v, _)) if (10_000..=1_000_000).contains(&v) => Some(v as u32),
            Some((v, span)) => {
                self.error(
                    "bus.bitrate_bps",
                    format!("`bus.bitrate_bps` = {v} is out of range"),
                    span,
                    Some("expected 10000–1000000 (FRC buses run 1000000)".into()),
                );
                None
            }
        };
        Some(BusConfig {
            interface: iface?,
            bitrate_bps: bitrate?,
        })
    }

    fn gyro(&mut self, root: Tab<'_>) -> Option<Gyro> {
        let p = "gyro";
        let t = self.table(
            root,
            "",
            p,
            true,
            "kind = \"navx\" | \"canandgyro\" | \"pigeon2\" | \"none\"",
        )?;
        self.unknown_keys(t, p, &["kind", "id", "yaw_inverted", "port"]);
        let kind = self.choice(t, p, "kind", GyroKind::NAMES, true);
        let yaw_inverted = self.boolean(t, p, "yaw_inverted").unwrap_or(false);
        let port = self.string(
            t,
            p,
            "port",
            "the navX's USB serial port, e.g. \"/dev/ttyACM0\"",
            false,
        );
        let port = match port {
            Some((s, span)) if s.is_empty() || s.contains('\0') || s.trim() != s => {
                self.error(
                    "gyro.port",
                    format!("`gyro.port` = {s:?} is not a port path"),
                    span,
                    Some(
                        "expected a path like \"/dev/ttyACM0\" or \"/dev/serial/by-id/usb-…\"; \
                         leave it out to find the navX by its USB IDs"
                            .into(),
                    ),
                );
                return None;
            }
            Some((s, span)) => Some((s, span)),
            None => None,
        };
        let id_given = Self::get(t, "id");
        let id = if id_given.is_some() {
            self.can_id(t, p, "id", "the gyro's CAN ID", true)
        } else {
            None
        };
        let (kind, _) = kind?;
        let kind = match kind {
            "canandgyro" | "pigeon2" => {
                if id_given.is_none() {
                    self.missing(t, p, "id", "the gyro's CAN ID");
                }
                let (id, _) = id?;
                if kind == "pigeon2" {
                    GyroKind::Pigeon2 { id }
                } else {
                    GyroKind::Canandgyro { id }
                }
            }
            other => {
                if let Some((_, span)) = id_given {
                    self.error(
                        "gyro.id",
                        format!("`gyro.id` given, but a {other} gyro is not on CAN"),
                        span,
                        Some("remove `id`".into()),
                    );
                    return None;
                }
                if other == "navx" {
                    GyroKind::Navx
                } else {
                    GyroKind::None
                }
            }
        };
        if kind != GyroKind::Navx
            && let Some((_, span)) = &port
        {
            self.error(
                "gyro.port",
                format!(
                    "`gyro.port` given, but a {} gyro has no serial port",
                    kind.name()
                ),
                span.clone(),
                Some("remove `port` (it is for kind = \"navx\")".into()),
            );
            return None;
        }
        Some(Gyro {
            kind,
            yaw_inverted,
            port: port.map(|p| p.0),
        })
    }

    fn corners(&mut self, root: Tab<'_>) -> Option<Vec<RawCorner>> {
        let p = "corners";
        let t = self.table(
            root,
            "",
            p,
            true,
            "one [corners.NAME] table per module position",
        )?;
        let mut out = Vec::new();
        for (name, item) in t.t.iter() {
            let path = join(p, name);
            let key_span = t.t.key(name).and_then(toml_edit::Key::span);
            let tab = match item {
                Item::Table(c) => Tab {
                    t: c,
                    span: pair(c.span().or(key_span)),
                },
                Item::Value(Value::InlineTable(c)) => Tab {
                    t: c,
                    span: pair(c.span().or(key_span)),
                },
                other => {
                    self.wrong_type(&path, "a table", other, other.span().or(key_span));
                    continue;
                }
            };
            out.push(self.corner(tab, name, &path));
        }
        if out.len() < 2 {
            self.error(
                p,
                format!(
                    "a swerve drive needs at least 2 corners, found {}",
                    out.len()
                ),
                range(t.span).or(Some(0..0)),
                Some("add [corners.front_left], [corners.front_right], …".into()),
            );
        }
        Some(out)
    }

    fn corner(&mut self, tab: Tab<'_>, name: &str, path: &str) -> RawCorner {
        self.unknown_keys(
            tab,
            path,
            &["drive_id", "spin_id", "encoder", "module", "position_m"],
        );
        let drive_id = self.can_id(
            tab,
            path,
            "drive_id",
            "the drive motor controller's CAN ID",
            true,
        );
        let spin_id = self.can_id(
            tab,
            path,
            "spin_id",
            "the spin motor controller's CAN ID",
            true,
        );
        let encoder = self.encoder(tab, path);
        let module = self.string(
            tab,
            path,
            "module",
            "serial of the module installed here, a key of [modules]",
            true,
        );
        let position = self.position(tab, path);
        if Self::get(tab, "position_m").is_none() && !USUAL_CORNERS.contains(&name) {
            self.error(
                path,
                format!("corner `{name}` needs position_m"),
                range(tab.span),
                Some(format!(
                    "only {} get a default position from wheelbase_m and track_width_m",
                    USUAL_CORNERS.join(", ")
                )),
            );
        }
        RawCorner {
            name: name.to_string(),
            span: range(tab.span),
            drive_id,
            spin_id,
            encoder,
            module,
            position,
        }
    }

    fn encoder(&mut self, tab: Tab<'_>, path: &str) -> Option<(Encoder, Span)> {
        let hint = "{ kind = \"cancoder\", id = N } | { kind = \"canandmag\", id = N } | { kind = \"spark-duty-cycle\" } | { kind = \"spark-analog\" }";
        let Some((_, span)) = Self::get(tab, "encoder") else {
            self.missing(tab, path, "encoder", hint);
            return None;
        };
        let t = self.table(tab, path, "encoder", true, hint)?;
        let ep = join(path, "encoder");
        self.unknown_keys(t, &ep, &["kind", "id"]);
        let (kind, _) = self.choice(t, &ep, "kind", Encoder::NAMES, true)?;
        let enc = match kind {
            "cancoder" | "canandmag" => {
                let (id, _) = self.can_id(t, &ep, "id", "the encoder's CAN ID", true)?;
                if kind == "cancoder" {
                    Encoder::Cancoder { id }
                } else {
                    Encoder::Canandmag { id }
                }
            }
            other => {
                if let Some((_, s)) = Self::get(t, "id") {
                    self.error(&join(&ep, "id"), format!("`{ep}.id` given, but a {other} encoder is read through the spin SPARK, not on CAN"), s, Some("remove `id`".into()));
                    return None;
                }
                if other == "spark-analog" {
                    Encoder::SparkAnalog
                } else {
                    Encoder::SparkDutyCycle
                }
            }
        };
        Some((enc, span))
    }

    fn position(&mut self, tab: Tab<'_>, path: &str) -> Option<Translation> {
        let (item, span) = Self::get(tab, "position_m")?;
        let full = join(path, "position_m");
        let expected = "an array [x, y] of two numbers (metres; +x forward, +y left)";
        let Some(arr) = item.as_array() else {
            self.wrong_type(&full, expected, item, span);
            return None;
        };
        if arr.len() != 2 {
            self.error(
                &full,
                format!("`{full}` must have 2 elements, found {}", arr.len()),
                span,
                Some(format!("expected {expected}")),
            );
            return None;
        }
        let mut xy = [0.0; 2];
        for (i, v) in arr.iter().enumerate() {
            let vs = v.span().or(span.clone());
            let n = match v {
                Value::Float(f) => *f.value(),
                Value::Integer(n) => *n.value() as f64,
                other => {
                    self.error(
                        &full,
                        format!(
                            "`{full}[{i}]` must be a number, found {}",
                            other.type_name()
                        ),
                        vs,
                        Some(format!("expected {expected}")),
                    );
                    return None;
                }
            };
            if !n.is_finite() {
                self.error(
                    &full,
                    format!(
                        "`{full}[{i}]` must be a finite number, found `{}`",
                        non_finite(n)
                    ),
                    vs,
                    Some("TOML allows nan and inf, a profile does not".into()),
                );
                return None;
            }
            if !super::limits::POSITION_M.contains(n) {
                self.error(
                    &full,
                    format!("`{full}[{i}]` = {} is out of range", crate::input::show(n)),
                    vs,
                    Some(format!(
                        "expected metres from the robot's centre, {}",
                        super::limits::POSITION_M.range_text()
                    )),
                );
                return None;
            }
            xy[i] = n;
        }
        Some(Translation {
            x_m: xy[0],
            y_m: xy[1],
        })
    }

    fn modules(&mut self, root: Tab<'_>) -> Vec<RawModule> {
        let p = "modules";
        let Some(t) = self.table(
            root,
            "",
            p,
            true,
            "one [modules.\"SERIAL\"] table per physical module",
        ) else {
            return Vec::new();
        };
        let mut out = Vec::new();
        for (serial, item) in t.t.iter() {
            let path = join(p, serial);
            let key_span = t.t.key(serial).and_then(toml_edit::Key::span);
            let tab = match item {
                Item::Table(m) => Tab {
                    t: m,
                    span: pair(m.span().or(key_span.clone())),
                },
                Item::Value(Value::InlineTable(m)) => Tab {
                    t: m,
                    span: pair(m.span().or(key_span.clone())),
                },
                other => {
                    self.wrong_type(&path, "a table", other, other.span().or(key_span));
                    continue;
                }
            };
            if serial.trim().is_empty() {
                self.error(
                    &path,
                    "a module serial must not be empty".into(),
                    key_span.clone(),
                    Some("use the serial written on the module".into()),
                );
            }
            out.push(self.module(tab, serial, &path));
        }
        out
    }

    fn module(&mut self, tab: Tab<'_>, serial: &str, path: &str) -> RawModule {
        let before = self.error_count();
        self.unknown_keys(
            tab,
            path,
            &[
                "offset_rotations",
                "offset_convention",
                "spin_inverted",
                "drive_inverted",
                "encoder_inverted",
                "notes",
                "drive_serial",
                "spin_serial",
                "encoder_serial",
                "history",
            ],
        );
        let offset = self.offset(tab, path, "offset_rotations", false);
        let convention = match Self::get(tab, "offset_convention") {
            None => OffsetConvention::Profile,
            Some(_) => match self.choice(
                tab,
                path,
                "offset_convention",
                OffsetConvention::NAMES,
                true,
            ) {
                Some(("device", _)) => OffsetConvention::Device,
                _ => OffsetConvention::Profile,
            },
        };
        let calibration = Calibration {
            offset_rad: offset.as_ref().map(|(v, _)| v * TAU),
            offset_convention: convention,
            spin_inverted: self.boolean(tab, path, "spin_inverted").unwrap_or(false),
            drive_inverted: self.boolean(tab, path, "drive_inverted").unwrap_or(false),
            encoder_inverted: self.boolean(tab, path, "encoder_inverted").unwrap_or(false),
        };
        let s = |w: &mut Self, key: &str| w.string(tab, path, key, "free text", false).map(|x| x.0);
        let notes = s(self, "notes");
        let drive_serial = s(self, "drive_serial");
        let spin_serial = s(self, "spin_serial");
        let encoder_serial = s(self, "encoder_serial");
        let (history, spread_spans) = self.history(tab, path);
        let ok = self.error_count() == before;
        RawModule {
            module: Module {
                serial: serial.to_string(),
                calibration,
                notes,
                drive_serial,
                spin_serial,
                encoder_serial,
                history,
            },
            span: range(tab.span),
            offset_span: offset.and_then(|o| o.1),
            encoder_inverted_span: Self::get(tab, "encoder_inverted")
                .map_or_else(|| range(tab.span), |(_, span)| span),
            spread_spans,
            ok,
        }
    }

    fn error_count(&self) -> usize {
        self.diags
            .iter()
            .filter(|d| d.severity == super::diag::Severity::Error)
            .count()
    }

    #[allow(clippy::too_many_lines)] // one schema table, checked key by key
    /// The entries of `tab`'s `history` (an array of tables, or an inline array of inline
    /// tables); None when there is none or it is not one (reported).
    fn history_tables<'a>(&mut self, tab: Tab<'a>, path: &str) -> Option<Vec<Tab<'a>>> {
        let (item, span) = Self::get(tab, "history")?;
        let hp = join(path, "history");
        let tables: Vec<Tab<'a>> = match item {
            Item::ArrayOfTables(a) => a
                .iter()
                .map(|t| Tab {
                    t,
                    span: pair(t.span()),
                })
                .collect(),
            Item::Value(Value::Array(a)) if a.iter().all(Value::is_inline_table) => a
                .iter()
                .filter_map(|v| {
                    v.as_inline_table().map(|t| Tab {
                        t,
                        span: pair(t.span().or(span.clone())),
                    })
                })
                .collect(),
            other => {
                self.wrong_type(
                    &hp,
                    "an array of tables ([[…history]] entries)",
                    other,
                    span,
                );
                return None;
            }
        };
        Some(tables)
    }

    fn history(&mut self, tab: Tab<'_>, path: &str) -> (Vec<HistoryEntry>, Vec<Span>) {
        let Some(tables) = self.history_tables(tab, path) else {
            return (Vec::new(), Vec::new());
        };
        let hp = join(path, "history");
        let mut out = Vec::new();
        let mut spans = Vec::new();
        for (i, t) in tables.into_iter().enumerate() {
            let ep = format!("{hp}[{i}]");
            self.unknown_keys(
                t,
                &ep,
                &[
                    "at",
                    "offset_rotations",
                    "spread_deg",
                    "samples",
                    "corner",
                    "note",
                ],
            );
            let spread_span = Self::get(t, "spread_deg")
                .and_then(|x| x.1)
                .or(range(t.span));
            let at = self.datetime(t, &ep);
            let offset = self.offset(t, &ep, "offset_rotations", true);
            let spread = match self.number(
                t,
                &ep,
                "spread_deg",
                "spread of the averaged samples, degrees",
                false,
            ) {
                Some((v, s)) if v < 0.0 => {
                    self.error(
                        &ep,
                        format!("`{ep}.spread_deg` must not be negative, found {v}"),
                        s,
                        None,
                    );
                    None
                }
                other => Some(other.map(|(v, _)| v.to_radians())),
            };
            let samples =
                match self.integer(t, &ep, "samples", "how many readings were averaged", false) {
                    Some((v, _)) if (1..=i64::from(u32::MAX)).contains(&v) => Some(Some(v as u32)),
                    Some((v, s)) => {
                        self.error(
                            &ep,
                            format!("`{ep}.samples` must be at least 1, found {v}"),
                            s,
                            None,
                        );
                        None
                    }
                    None => Some(None),
                };
            let corner = self
                .string(t, &ep, "corner", "corner name", false)
                .map(|x| x.0);
            let note = self.string(t, &ep, "note", "free text", false).map(|x| x.0);
            if let (Some(at), Some((offset, _)), Some(spread_rad), Some(samples)) =
                (at, offset, spread, samples)
            {
                out.push(HistoryEntry {
                    at,
                    offset_rad: offset * TAU,
                    spread_rad,
                    samples,
                    corner,
                    note,
                });
                spans.push(spread_span);
            }
        }
        (out, spans)
    }

    fn datetime(&mut self, t: Tab<'_>, path: &str) -> Option<String> {
        let hint = "an RFC 3339 date-time with offset, e.g. 2026-12-12T10:00:00Z";
        let Some((item, span)) = Self::get(t, "at") else {
            self.missing(t, path, "at", hint);
            return None;
        };
        let full = join(path, "at");
        match item {
            Item::Value(Value::Datetime(d)) => {
                let d = d.value();
                if d.date.is_some() && d.time.is_some() && d.offset.is_some() {
                    Some(d.to_string())
                } else {
                    self.error(
                        &full,
                        format!("`{full}` needs a full date, time and UTC offset"),
                        span,
                        Some(format!("expected {hint}")),
                    );
                    None
                }
            }
            other => {
                self.wrong_type(&full, hint, other, span);
                None
            }
        }
    }

    /// Checks that span corners and modules: module references, a module at two corners,
    /// duplicate CAN IDs, encoders that need a SPARK.
    #[allow(clippy::too_many_lines)] // one schema table, checked key by key
    fn cross_check(
        &mut self,
        corners: Option<&Vec<RawCorner>>,
        modules: &[RawModule],
        drivetrain: Option<&Drivetrain>,
        gyro: Option<&Gyro>,
        spin_ctrl: Option<MotorController>,
    ) -> Option<Vec<RawCorner>> {
        let corners = corners?;
        let serials: Vec<&str> = modules.iter().map(|m| m.module.serial.as_str()).collect();
        let mut installed: HashMap<&str, (&str, Span)> = HashMap::new();
        for c in corners {
            let Some((serial, span)) = &c.module else {
                continue;
            };
            let path = format!("corners.{}.module", key_text(&c.name));
            let Some(m) = modules.iter().find(|m| m.module.serial == *serial) else {
                let label = match did_you_mean(serial, &serials) {
                    Some(s) => format!("did you mean \"{s}\"?"),
                    None if serials.is_empty() => "the [modules] library is empty".to_string(),
                    None => format!("the library has: {}", serials.join(", ")),
                };
                self.error(
                    &path,
                    format!(
                        "module \"{serial}\" (at corner `{}`) is not in the module library",
                        c.name
                    ),
                    span.clone(),
                    Some(label),
                );
                continue;
            };
            if let Some((first, first_span)) = installed.get(serial.as_str()) {
                self.push(
                    Diagnostic::error(
                        format!(
                            "module \"{serial}\" is installed at two corners, `{first}` and `{}`",
                            c.name
                        ),
                        span.clone(),
                    )
                    .with_path(path)
                    .with_label("a physical module can only be in one place")
                    .with_note(
                        format!("first installed at `{first}` here"),
                        first_span.clone(),
                    ),
                );
            } else {
                installed.insert(serial, (&c.name, span.clone()));
            }
            if let Some((enc, enc_span)) = &c.encoder
                && m.module.calibration.offset_convention == OffsetConvention::Device
                && !enc.supports_device_offset()
            {
                self.push(
                        Diagnostic::error(format!("module \"{serial}\" keeps its offset on the device (offset_convention = \"device\"), but corner `{}` reads a {} encoder, which cannot store one", c.name, enc.name()), enc_span.clone())
                            .with_path(format!("corners.{}.encoder", key_text(&c.name)))
                            .with_label("use offset_convention = \"profile\" for this module"),
                    );
            }
        }
        if let Some(dt) = drivetrain
            && dt.spin_feedback.uses_cancoder()
        {
            for c in corners {
                if let Some((enc, span)) = &c.encoder
                    && !matches!(enc, Encoder::Cancoder { .. })
                {
                    self.error(&format!("corners.{}.encoder", key_text(&c.name)), format!("drivetrain.spin_feedback = \"{}\" needs a CANcoder at every corner, but corner `{}` reads a {} encoder", dt.spin_feedback.name(), c.name, enc.name()), span.clone(), Some("use spin_feedback = \"rotor\", or a CANcoder here".into()));
                }
            }
        }
        // A Talon FX's spin loop on the CANcoder reads the CANcoder as the device reports it
        // (after its own SensorDirection), so a direction the tool reverses in software
        // (`encoder_inverted`) would be positive feedback there: the module would run away.
        // CTRE's swerve API keeps the direction in the CANcoder for the same reason (its
        // CANcoder configuration: `SensorDirection` = `encoder_inverted`, TALONFX.md §4).
        if let Some(dt) = drivetrain
            && dt.spin_feedback.uses_cancoder()
        {
            for c in corners {
                let Some((serial, _)) = &c.module else {
                    continue;
                };
                if let Some(m) = modules.iter().find(|m| m.module.serial == *serial)
                    && m.module.calibration.encoder_inverted
                {
                    self.error(&format!("modules.\"{serial}\".encoder_inverted"), format!("module \"{serial}\" (at corner `{}`) has encoder_inverted = true, but drivetrain.spin_feedback = \"{}\" closes the spin Talon FX's loop on the CANcoder as the device reads it: reversing it in software only would turn the loop into positive feedback and run the module away", c.name, dt.spin_feedback.name()), m.encoder_inverted_span.clone(), Some("set the CANcoder's direction on the device instead (SensorDirection = Clockwise_Positive, in Tuner X) and encoder_inverted = false, or use spin_feedback = \"rotor\"".into()));
                }
            }
        }
        if let Some(ctrl) = spin_ctrl {
            for c in corners {
                if let Some((enc @ (Encoder::SparkDutyCycle | Encoder::SparkAnalog), span)) =
                    &c.encoder
                    && !ctrl.is_spark()
                {
                    self.error(&format!("corners.{}.encoder", key_text(&c.name)), format!("a {} encoder needs a SPARK spin controller, but drivetrain.spin_controller is \"{}\"", enc.name(), ctrl.name()), span.clone(), Some("use a CAN encoder or a SPARK".into()));
                }
            }
        }
        // Duplicate CAN IDs, per (manufacturer, device type).
        let mut seen: BTreeMap<(DeviceKind, u8), (String, Span)> = BTreeMap::new();
        let mut check =
            |w: &mut Self, kind: DeviceKind, id: u8, what: String, path: String, span: &Span| {
                if let Some((first, first_span)) = seen.get(&(kind, id)) {
                    w.push(
                        Diagnostic::error(
                            format!(
                                "duplicate CAN ID {id} among {}: {what} and {first}",
                                kind.describe()
                            ),
                            span.clone(),
                        )
                        .with_path(path)
                        .with_label("two devices of the same type cannot share an ID")
                        .with_note(format!("{first} uses {id} here"), first_span.clone()),
                    );
                } else {
                    seen.insert((kind, id), (what, span.clone()));
                }
            };
        if let Some(dt) = drivetrain {
            for c in corners {
                let cp = format!("corners.{}", key_text(&c.name));
                if let Some((id, s)) = &c.drive_id {
                    check(
                        self,
                        dt.drive_controller.device_kind(),
                        *id,
                        format!("`{}` drive", c.name),
                        format!("{cp}.drive_id"),
                        s,
                    );
                }
                if let Some((id, s)) = &c.spin_id {
                    check(
                        self,
                        dt.spin_controller.device_kind(),
                        *id,
                        format!("`{}` spin", c.name),
                        format!("{cp}.spin_id"),
                        s,
                    );
                }
                if let Some((enc, s)) = &c.encoder
                    && let Some((kind, id)) = enc.can_device()
                {
                    check(
                        self,
                        kind,
                        id,
                        format!("`{}` encoder", c.name),
                        format!("{cp}.encoder"),
                        s,
                    );
                }
            }
        }
        if let Some((kind, id)) = gyro.and_then(|g| g.kind.can_device()) {
            check(self, kind, id, "the gyro".into(), "gyro.id".into(), &None);
        }
        Some(
            corners
                .iter()
                .map(|c| RawCorner {
                    name: c.name.clone(),
                    span: c.span.clone(),
                    drive_id: c.drive_id.clone(),
                    spin_id: c.spin_id.clone(),
                    encoder: c.encoder.clone(),
                    module: c.module.clone(),
                    position: c.position,
                })
                .collect(),
        )
    }

    fn warnings(&mut self, modules: &[RawModule], corners: Option<&Vec<RawCorner>>) {
        let installed_at = |serial: &str| {
            corners.as_ref().and_then(|cs| {
                cs.iter()
                    .find(|c| c.module.as_ref().is_some_and(|m| m.0 == serial))
                    .map(|c| c.name.clone())
            })
        };
        for m in modules.iter().filter(|m| m.ok) {
            let serial = &m.module.serial;
            let path = format!("modules.{}", key_text(serial));
            match m.module.calibration.offset_rotations() {
                None => {
                    let (msg, label) = match installed_at(serial) {
                        Some(c) => (
                            format!(
                                "module \"{serial}\" (installed at `{c}`) has never been calibrated"
                            ),
                            format!(
                                "no offset_rotations: with its wheel facing forward, run `swerve \
                                 offsets --corner {c} --write` before driving it"
                            ),
                        ),
                        // `offsets` measures installed modules: a spare is calibrated in place.
                        None => (
                            format!("spare module \"{serial}\" has never been calibrated"),
                            format!(
                                "no offset_rotations: to calibrate it, install it with `swerve \
                                 profile swap CORNER {} --force`, then run `swerve offsets \
                                 --corner CORNER --write`",
                                shell_word(serial)
                            ),
                        ),
                    };
                    self.push(
                        Diagnostic::warning(msg, m.span.clone())
                            .with_path(path.clone())
                            .with_label(label),
                    );
                }
                Some(0.0) => {
                    self.push(
                        Diagnostic::warning(format!("module \"{serial}\" has an offset of exactly 0"), m.offset_span.clone())
                            .with_path(format!("{path}.offset_rotations"))
                            .with_label("a measured offset is almost never exactly 0: was this module calibrated?"),
                    );
                }
                Some(v) => {
                    if let Some(last) = m.module.history.last()
                        && ((last.offset_rad / TAU) - v).abs() > 1e-9
                    {
                        self.push(
                                Diagnostic::warning(format!("module \"{serial}\": offset_rotations differs from its last recorded calibration ({:.4} at {})", last.offset_rad / TAU, last.at), m.offset_span.clone())
                                    .with_path(format!("{path}.offset_rotations"))
                                    .with_label("edited by hand? re-measure with `swerve offsets`"),
                            );
                    }
                }
            }
            for (i, h) in m.module.history.iter().enumerate() {
                if let Some(s) = h.spread_rad
                    && s.to_degrees() > LARGE_SPREAD_DEG
                {
                    self.push(
                            Diagnostic::warning(format!("module \"{serial}\": calibration at {} had a large spread of {:.2}°", h.at, s.to_degrees()), m.spread_spans[i].clone())
                                .with_path(format!("{path}.history[{i}]"))
                                .with_label(format!("more than {LARGE_SPREAD_DEG}°: the wheel may have moved, or the magnet is loose")),
                        );
                }
            }
        }
    }

    fn resolve_corners(
        &mut self,
        raw: Vec<RawCorner>,
        modules: &[RawModule],
        robot: &Robot,
    ) -> Option<Vec<Corner>> {
        let (hx, hy) = (robot.wheelbase_m / 2.0, robot.track_width_m / 2.0);
        let mut out = Vec::new();
        let mut ok = true;
        for c in raw {
            let position = c.position.or(match c.name.as_str() {
                "front_left" => Some(Translation { x_m: hx, y_m: hy }),
                "front_right" => Some(Translation { x_m: hx, y_m: -hy }),
                "back_left" => Some(Translation { x_m: -hx, y_m: hy }),
                "back_right" => Some(Translation { x_m: -hx, y_m: -hy }),
                _ => None,
            });
            let Some(position) = position else {
                ok = false;
                continue;
            };
            let (Some((drive_id, _)), Some((spin_id, _)), Some((encoder, _)), Some((module, _))) =
                (c.drive_id, c.spin_id, c.encoder, c.module)
            else {
                ok = false;
                continue;
            };
            let Some(m) = modules.iter().find(|m| m.module.serial == module) else {
                ok = false;
                continue;
            };
            out.push(Corner {
                name: c.name,
                drive_id,
                spin_id,
                encoder,
                module,
                calibration: m.module.calibration,
                position,
            });
        }
        // Two corners in one place would make the kinematics singular.
        for (i, a) in out.iter().enumerate() {
            for b in &out[i + 1..] {
                if (a.position.x_m - b.position.x_m).abs() < 1e-6
                    && (a.position.y_m - b.position.y_m).abs() < 1e-6
                {
                    self.error(
                        &format!("corners.{}", key_text(&b.name)),
                        format!(
                            "corners `{}` and `{}` are at the same position",
                            a.name, b.name
                        ),
                        None,
                        None,
                    );
                    ok = false;
                }
            }
        }
        if !ok {
            return None;
        }
        out.sort_by_key(|c| corner_rank(&c.name));
        Some(out)
    }
}

fn non_finite(v: f64) -> &'static str {
    if v.is_nan() {
        "nan"
    } else if v > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

/// Sort key for corners: WPILib order for the usual four, then everything else by name.
fn corner_rank(name: &str) -> (usize, String) {
    let i = USUAL_CORNERS
        .iter()
        .position(|n| *n == name)
        .unwrap_or(USUAL_CORNERS.len());
    (i, name.to_string())
}

use toml_edit::Table;

#[cfg(test)]
mod tests {
    /// A table or key name as long as the file is quoted by its start (found by
    /// `tests/hostile_fuzz.rs`: a 1021-byte refusal).
    #[test]
    fn a_very_long_unknown_name_is_clipped_in_the_message() {
        let seed = include_str!("../../profiles/mk4i-kraken-pigeon2.toml");
        for extra in [
            format!("\n[robot{}]\n", "k".repeat(1000)),
            format!("\n[robot]\n\"x{}\" = 1\n", "é".repeat(500)),
        ] {
            let text = if extra.contains("[robot]") {
                seed.replacen("[robot]\n", &extra[1..], 1)
            } else {
                format!("{seed}{extra}")
            };
            let (p, report) = crate::profile::check_text(&text, "t.toml");
            assert!(p.is_none());
            let d = report.to_json();
            let m = d
                .iter()
                .find(|d| d.message.starts_with("unknown"))
                .unwrap_or_else(|| panic!("{}", report.render()));
            assert!(
                m.message.chars().count() < 120 && m.message.contains('…'),
                "{}",
                m.message
            );
        }
    }
}
