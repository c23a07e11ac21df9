//! Scenario files: what is wrong with the simulated robot today.
//!
//! ```toml
//! seed = 7                          # noise and default offsets are derived from it
//! description = "FL encoder noisy"  # optional, shown by `swerve sim`
//!
//! [true_offset_rotations]           # where each module's absolute encoder reads (rotations)
//! front_left = 0.125                # when its wheel faces forward; unlisted corners get a
//! front_right = 0.73                # seeded random offset
//!
//! [[fault]]
//! kind = "noisy_encoder"
//! device = "encoder:front_left"     # or corners = ["front_left"]
//! sigma_deg = 2.0
//! ```
//!
//! Fault kinds and what they take:
//!
//! | kind | target | extra keys |
//! |---|---|---|
//! | `missing` | `device` (`spark:N`, `encoder:CORNER`, `gyro`) or `corners` (the whole module) | |
//! | `duplicate` | `device = "spark:N"` (a second SPARK answers on N with another unique ID) | |
//! | `inverted_spin`, `inverted_drive` | `corners`, or the motor's `device = "spark:N"` | |
//! | `swapped_corners` | `corners` = exactly two (their motors' wiring crossed) | |
//! | `inverted_encoder` | `device = "encoder:CORNER"` or `corners` (the encoder counts clockwise) | |
//! | `swapped_ids` | `corners` (each module's drive and spin IDs crossed) | |
//! | `swapped_encoders` | `corners` = exactly two (their absolute encoders crossed) | |
//! | `wrong_steer_ratio` | none (every module) or `corners` | `ratio` (required: the true one) |
//! | `offset_180` | `device = "encoder:CORNER"` or `corners` (wheel backwards at the offset) | |
//! | `frozen_encoder` | `device = "encoder:CORNER"` or `corners` | |
//! | `noisy_encoder` | as above | `sigma_deg` (required, > 0) |
//! | `slipping_magnet` | as above | `drift_deg_per_s` (default 1.0) |
//! | `roborio_present` | none | `after_ms` (default 0) |
//! | `bus_silent_after_ms` | none (every device) or `device`/`corners` | `ms` (required) |
//! | `legacy_firmware` | `device = "spark:N"` or `corners` (fw 24.x frame set) | |
//! | `persisted_params` | `device = "spark:N"`, or `corners` with optional `role` (`"spin"`, `"drive"`; default both) | `params` (required) |
//! | `persisted_config` | `device = "talonfx:N"`, or `corners` with optional `role` | `config` (required) |
//! | `frc_locked` | `device = "talonfx:N"`, or `corners` with optional `role` (the Talon has seen a roboRIO: it never enables outside FRC) | |
//! | `adapter_unplugged` | none (the tool's CAN adapter goes away: every send and receive fails with `ENODEV`) | `after_ms` (required) |
//! | `laptop_freeze` | none (the tool's process stops running for a while: the bus clock moves on without it) | `after_ms`, `ms` (both required) |
//!
//! `persisted_params` is what the last robot code left in the SPARKs' flash: they power up with
//! these values instead of REV's defaults (and keep them across a power cycle until the tool
//! persists its own). `params` is an inline table keyed by REV's parameter names lower-cased
//! with spaces as underscores (`P 0` → `p_0`, `Position Conversion Factor` →
//! `position_conversion_factor`, `Closed Loop Control Sensor` → `closed_loop_control_sensor`);
//! a float parameter takes a number, a uint an integer (an enumerated one also REV's value name,
//! `idle_mode = "brake"`), a bool `true`/`false`.
//!
//! `persisted_config` is the Talon FX's counterpart: what earlier robot code (or Tuner X) left in
//! the device instead of Phoenix 6's factory configuration. `config` is an inline table of
//! [`TalonFxConfig`]'s fields: `clockwise_positive`, `brake`, `continuous_wrap` (booleans),
//! `kp`, `ki`, `kd`, `ks`, `kv`, `ka`, `peak_voltage_v`, `sensor_to_mechanism_ratio`,
//! `rotor_to_sensor_ratio` (numbers), `stator_current_limit_a`, `supply_current_limit_a`
//! (a number, or `false` for disabled) and `remote_cancoder_id` (the feedback sensor; the rotor
//! when left out); unnamed fields keep the factory value. The motor faults (`missing`,
//! `inverted_spin`, `inverted_drive`, `swapped_corners`, `swapped_ids`, `bus_silent_after_ms`)
//! work for Talon FX motors as for SPARKs, with `device = "talonfx:N"`.
//!
//! `adapter_unplugged` and `laptop_freeze` are faults of the link between the tool and the
//! robot, not of the robot: the in-process simulator applies them to the tool's end of the bus
//! ([`super::link`]).
//!
//! A `[truth]` table sets the robot's physics where it differs from the built-in model
//! ([`Truth`]): the true wheel radius (worn tread), and each spin and drive motor's Coulomb
//! friction (kS, V) and the inertia it turns (which sets kA through the motor model and the
//! gearing: [`super::motor`]). Left out, the model's defaults hold (no friction).
//!
//! ```toml
//! [truth]
//! wheel_radius_m = 0.0495
//! steer_friction_v = 0.25
//! steer_inertia_kg_m2 = 0.012
//! drive_friction_v = 0.15
//! drive_inertia_kg_m2 = 0.04
//! ```
//!
//! `[wiring.CORNER]` pins the IDs physically at a corner (`drive_id`, `spin_id`, `encoder_id`,
//! any subset), whatever the profile says: the robot as built, so that editing the profile can
//! fix a miswired one. The shorthand swaps (`swapped_corners`, `swapped_ids`,
//! `swapped_encoders`) cross the *profile's* IDs each time the robot is built, so they follow
//! a profile edit; the inversion kinds (the module is built the other way from its siblings as
//! the profile records them) and `wrong_steer_ratio` are facts of the hardware and do not
//! ([`super::robot`]).
//!
//! Parsing is strict: an unknown key, kind, corner or device, or a key the kind does not take,
//! is an error naming `file:line:column`.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use super::spec::Corner;
use crate::devices::ctre_phoenix::talonfx::{FeedbackSource, Slot0, TalonFxConfig};
use crate::devices::rev::{Access, ParamValue, Parameter, ParameterType};
use crate::input::{Limit, LineIndex, excerpt_n, limits};

/// A device a fault names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceRef {
    /// A SPARK by CAN ID: `spark:7`.
    Spark(u8),
    /// A Talon FX by CAN ID: `talonfx:7`.
    TalonFx(u8),
    /// The absolute encoder of a corner: `encoder:front_left`.
    Encoder(Corner),
    /// The gyro: `gyro`.
    Gyro,
}

impl std::fmt::Display for DeviceRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Spark(id) => write!(f, "spark:{id}"),
            Self::TalonFx(id) => write!(f, "talonfx:{id}"),
            Self::Encoder(c) => write!(f, "encoder:{c}"),
            Self::Gyro => f.write_str("gyro"),
        }
    }
}

impl DeviceRef {
    /// Parses `spark:N`, `talonfx:N` (N 0–62), `encoder:CORNER` or `gyro`.
    pub fn parse(s: &str) -> Result<Self, String> {
        if s == "gyro" {
            return Ok(Self::Gyro);
        }
        if let Some(n) = s.strip_prefix("spark:") {
            return match n.parse::<u8>() {
                Ok(id) if id <= 62 => Ok(Self::Spark(id)),
                _ => Err(format!("`{s}`: a SPARK CAN ID is 0–62")),
            };
        }
        if let Some(n) = s.strip_prefix("talonfx:") {
            return match n.parse::<u8>() {
                Ok(id) if id <= 62 => Ok(Self::TalonFx(id)),
                _ => Err(format!("`{s}`: a Talon FX CAN ID is 0–62")),
            };
        }
        if let Some(c) = s.strip_prefix("encoder:") {
            return Corner::parse(c).map(Self::Encoder).ok_or_else(|| {
                format!(
                    "`{s}`: unknown corner `{c}` (front_left, front_right, back_left, back_right)"
                )
            });
        }
        Err(format!(
            "unknown device `{s}` (expected `spark:N`, `talonfx:N`, `encoder:CORNER` or `gyro`)"
        ))
    }
}

/// What a fault applies to.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    Device(DeviceRef),
    Corners(Vec<Corner>),
    /// The whole robot (only kinds that take no target).
    Robot,
}

/// The IDs physically at one corner (`[wiring.CORNER]`), each pinned independently of the
/// profile.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Wiring {
    pub drive_id: Option<u8>,
    pub spin_id: Option<u8>,
    /// The CAN ID of the absolute encoder on this corner's module (CAN encoders only).
    pub encoder_id: Option<u8>,
}

/// One fault, validated.
#[derive(Debug, Clone, PartialEq)]
pub enum FaultKind {
    Missing,
    Duplicate,
    InvertedSpin,
    InvertedDrive,
    SwappedCorners,
    /// The absolute encoder counts clockwise-positive.
    InvertedEncoder,
    /// Each listed module's drive and spin IDs are crossed.
    SwappedIds,
    /// Two modules' absolute encoders are crossed.
    SwappedEncoders,
    /// The module's real steering ratio (spin-motor rotations per module rotation).
    WrongSteerRatio {
        ratio: f64,
    },
    /// The offset was recorded with the wheel facing backwards: the wheel faces backwards when
    /// the encoder reads its offset.
    Offset180,
    FrozenEncoder,
    NoisyEncoder {
        sigma_deg: f64,
    },
    SlippingMagnet {
        drift_deg_per_s: f64,
    },
    RoborioPresent {
        after_ms: u64,
    },
    BusSilentAfterMs {
        ms: u64,
    },
    LegacyFirmware,
    /// Parameter values the SPARKs power up with (persisted by earlier robot code).
    PersistedParams {
        params: Vec<(Parameter, ParamValue)>,
        /// With `corners`: only the spin (`Some(true)`) or drive (`Some(false)`) SPARKs.
        spin: Option<bool>,
    },
    /// The configuration the Talon FXs power up with (left by earlier robot code).
    PersistedConfig {
        config: TalonFxConfig,
        /// With `corners`: only the spin (`Some(true)`) or drive (`Some(false)`) Talons.
        spin: Option<bool>,
    },
    /// The Talon FXs are FRC-locked: they never enable on the non-FRC enable.
    FrcLocked {
        spin: Option<bool>,
    },
    /// The navX's USB port disappears `after_ms` after power-up.
    NavxUnplugged {
        after_ms: u64,
    },
    /// The navX's startup calibration runs for `ms` after power-up.
    NavxCalibrating {
        ms: u64,
    },
    /// This fraction of the navX's packets is corrupt (a bad checksum, or torn).
    NavxCorrupt {
        fraction: f64,
    },
    /// The tool's adapter is unplugged `after_ms` into the session.
    AdapterUnplugged {
        after_ms: u64,
    },
    /// The tool stops running for `ms`, `after_ms` into the session.
    LaptopFreeze {
        after_ms: u64,
        ms: u64,
    },
}

/// A fault with its target and where it was written.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    pub kind: FaultKind,
    pub target: Target,
    /// `file:line:col` of the `kind` value, for messages.
    pub at: String,
    /// `file:line:col` of the `device` or `corners` value (of `kind` when there is neither),
    /// for messages about the target.
    pub target_at: String,
}

/// The `[truth]` table: physics that differ from the built-in model (each `None`: the model's).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Truth {
    /// The wheels' true radius (what the floor sees), m; the profile's diameter is what the
    /// tool believes.
    pub wheel_radius_m: Option<f64>,
    /// Coulomb friction of each spin motor and its module's steering, as a voltage (kS), V.
    pub steer_friction_v: Option<f64>,
    /// Inertia of a module about its steering axis, kg·m² (reflected to the spin motor through
    /// the steering ratio).
    pub steer_inertia_kg_m2: Option<f64>,
    /// Coulomb friction of each drive motor and its wheel, as a voltage (kS), V.
    pub drive_friction_v: Option<f64>,
    /// Inertia each drive motor accelerates, at the wheel, kg·m² (its share of the robot's
    /// mass times the wheel radius squared, plus the wheel's own), reflected through the drive
    /// ratio.
    pub drive_inertia_kg_m2: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawTruth {
    wheel_radius_m: Option<Spanned<f64>>,
    steer_friction_v: Option<Spanned<f64>>,
    steer_inertia_kg_m2: Option<Spanned<f64>>,
    drive_friction_v: Option<Spanned<f64>>,
    drive_inertia_kg_m2: Option<Spanned<f64>>,
}

/// A parsed scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The `[truth]` table.
    pub truth: Truth,
    pub seed: u64,
    pub description: Option<String>,
    /// Corners with a written true offset, rotations in `[0, 1)`.
    pub true_offset_rotations: BTreeMap<Corner, f64>,
    /// `[wiring.CORNER]`: IDs pinned at a corner, with where each table was written.
    pub wiring: BTreeMap<Corner, (Wiring, String)>,
    pub faults: Vec<Fault>,
    /// Where it came from (a path, or `<built-in>`).
    pub source: String,
}

impl Default for Scenario {
    /// A healthy robot, seed 0.
    fn default() -> Self {
        Self {
            truth: Truth::default(),
            seed: 0,
            description: None,
            true_offset_rotations: BTreeMap::new(),
            wiring: BTreeMap::new(),
            faults: Vec::new(),
            source: "<built-in>".into(),
        }
    }
}

/// A scenario that could not be read, with `file:line:col` where known.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{location}: {message}")]
pub struct ScenarioError {
    pub location: String,
    pub message: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    seed: Option<Spanned<i64>>,
    description: Option<String>,
    #[serde(default)]
    true_offset_rotations: BTreeMap<Spanned<String>, Spanned<f64>>,
    #[serde(default)]
    wiring: BTreeMap<Spanned<String>, RawWiring>,
    #[serde(default)]
    fault: Vec<RawFault>,
    truth: Option<RawTruth>,
}

#[allow(clippy::struct_field_names)] // the scenario's keys
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWiring {
    drive_id: Option<Spanned<i64>>,
    spin_id: Option<Spanned<i64>>,
    encoder_id: Option<Spanned<i64>>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum RawKind {
    Missing,
    Duplicate,
    InvertedSpin,
    InvertedDrive,
    SwappedCorners,
    InvertedEncoder,
    SwappedIds,
    SwappedEncoders,
    WrongSteerRatio,
    #[serde(rename = "offset_180")]
    Offset180,
    FrozenEncoder,
    NoisyEncoder,
    SlippingMagnet,
    RoborioPresent,
    BusSilentAfterMs,
    LegacyFirmware,
    PersistedParams,
    PersistedConfig,
    FrcLocked,
    NavxUnplugged,
    NavxCalibrating,
    NavxCorrupt,
    AdapterUnplugged,
    LaptopFreeze,
}

type RawParams = BTreeMap<Spanned<String>, Spanned<toml::Value>>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFault {
    kind: Spanned<RawKind>,
    device: Option<Spanned<String>>,
    corners: Option<Spanned<Vec<Spanned<String>>>>,
    sigma_deg: Option<Spanned<f64>>,
    drift_deg_per_s: Option<Spanned<f64>>,
    after_ms: Option<Spanned<i64>>,
    ms: Option<Spanned<i64>>,
    params: Option<Spanned<RawParams>>,
    config: Option<Spanned<RawParams>>,
    role: Option<Spanned<String>>,
    fraction: Option<Spanned<f64>>,
    ratio: Option<Spanned<f64>>,
}

struct Ctx<'a> {
    name: &'a str,
    /// Line starts, built once: every fault asks for positions, and counting lines from the
    /// start of the file for each one made parsing quadratic in the number of faults.
    lines: LineIndex<'a>,
}

impl Ctx<'_> {
    fn at(&self, span: &Range<usize>) -> String {
        self.lines.source(self.name, span.start).to_string()
    }
    /// `v` checked against `limit`, the error at `v`'s place.
    fn ranged(&self, v: &Spanned<f64>, key: &str, limit: &Limit) -> Result<f64, ScenarioError> {
        limit
            .check(*v.get_ref())
            .map_err(|m| self.err(&v.span(), format!("`{key}`: {m}")))
    }
    fn err(&self, span: &Range<usize>, message: impl Into<String>) -> ScenarioError {
        ScenarioError {
            location: self.at(span),
            message: crate::input::excerpt_quoted(&message.into()),
        }
    }
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let src =
            crate::input::file::read_text(path, &crate::input::file::SCENARIO).map_err(|e| {
                ScenarioError {
                    location: path.display().to_string(),
                    message: e.to_string(),
                }
            })?;
        Self::parse(&path.display().to_string(), &src)
    }

    /// Parses and validates scenario text; `name` is used in error locations.
    pub fn parse(name: &str, src: &str) -> Result<Self, ScenarioError> {
        let ctx = Ctx {
            name,
            lines: LineIndex::new(src),
        };
        let raw: RawScenario = toml::from_str(src).map_err(|e| ScenarioError {
            location: e.span().map_or_else(|| name.to_string(), |s| ctx.at(&s)),
            message: excerpt_n(e.message().trim(), 200),
        })?;
        let seed = match raw.seed {
            None => 0,
            Some(s) => u64::try_from(*s.get_ref())
                .map_err(|_| ctx.err(&s.span(), "`seed` must be a non-negative integer"))?,
        };
        let mut offsets = BTreeMap::new();
        for (k, v) in &raw.true_offset_rotations {
            let corner = Corner::parse(k.get_ref()).ok_or_else(|| {
                ctx.err(
                    &k.span(),
                    format!(
                        "unknown corner `{}` (front_left, front_right, back_left, back_right)",
                        k.get_ref()
                    ),
                )
            })?;
            let r = ctx.ranged(v, k.get_ref(), &limits::SCENARIO_OFFSET_ROT)?;
            // rem_euclid of a tiny negative number rounds to 1.0: that is 0 rotations.
            let r = r.rem_euclid(1.0);
            offsets.insert(corner, if r >= 1.0 { 0.0 } else { r });
        }
        let mut wiring = BTreeMap::new();
        for (k, w) in &raw.wiring {
            let corner = Corner::parse(k.get_ref()).ok_or_else(|| {
                ctx.err(
                    &k.span(),
                    format!(
                        "unknown corner `{}` (front_left, front_right, back_left, back_right)",
                        k.get_ref()
                    ),
                )
            })?;
            let id = |v: &Option<Spanned<i64>>, key: &str, max: i64| {
                v.as_ref()
                    .map(|v| {
                        u8::try_from(*v.get_ref())
                            .ok()
                            .filter(|n| i64::from(*n) <= max)
                            .ok_or_else(|| {
                                ctx.err(&v.span(), format!("`{key}` must be a CAN ID 0–{max}"))
                            })
                    })
                    .transpose()
            };
            let entry = Wiring {
                drive_id: id(&w.drive_id, "drive_id", 62)?,
                spin_id: id(&w.spin_id, "spin_id", 62)?,
                encoder_id: id(&w.encoder_id, "encoder_id", 62)?,
            };
            if entry == Wiring::default() {
                return Err(ctx.err(
                    &k.span(),
                    format!(
                        "`[wiring.{corner}]` pins nothing: give drive_id, spin_id or encoder_id"
                    ),
                ));
            }
            wiring.insert(corner, (entry, ctx.at(&k.span())));
        }
        let faults = raw
            .fault
            .iter()
            .map(|f| validate_fault(&ctx, f))
            .collect::<Result<_, _>>()?;
        let truth = validate_truth(&ctx, raw.truth.as_ref())?;
        Ok(Self {
            truth,
            seed,
            description: raw.description,
            true_offset_rotations: offsets,
            wiring,
            faults,
            source: name.to_string(),
        })
    }
}

/// `[truth]`: every value finite and in its range (`input::limits`: radius and inertias above
/// 0, frictions from 0).
fn validate_truth(ctx: &Ctx<'_>, raw: Option<&RawTruth>) -> Result<Truth, ScenarioError> {
    let Some(raw) = raw else {
        return Ok(Truth::default());
    };
    let check = |v: &Option<Spanned<f64>>, key: &str, limit: &Limit| {
        v.as_ref().map(|v| ctx.ranged(v, key, limit)).transpose()
    };
    Ok(Truth {
        wheel_radius_m: check(
            &raw.wheel_radius_m,
            "wheel_radius_m",
            &limits::SCENARIO_WHEEL_RADIUS_M,
        )?,
        steer_friction_v: check(
            &raw.steer_friction_v,
            "steer_friction_v",
            &limits::SCENARIO_FRICTION_V,
        )?,
        steer_inertia_kg_m2: check(
            &raw.steer_inertia_kg_m2,
            "steer_inertia_kg_m2",
            &limits::SCENARIO_INERTIA_KG_M2,
        )?,
        drive_friction_v: check(
            &raw.drive_friction_v,
            "drive_friction_v",
            &limits::SCENARIO_FRICTION_V,
        )?,
        drive_inertia_kg_m2: check(
            &raw.drive_inertia_kg_m2,
            "drive_inertia_kg_m2",
            &limits::SCENARIO_INERTIA_KG_M2,
        )?,
    })
}

fn kind_name(k: RawKind) -> &'static str {
    match k {
        RawKind::Missing => "missing",
        RawKind::Duplicate => "duplicate",
        RawKind::InvertedSpin => "inverted_spin",
        RawKind::InvertedDrive => "inverted_drive",
        RawKind::SwappedCorners => "swapped_corners",
        RawKind::InvertedEncoder => "inverted_encoder",
        RawKind::SwappedIds => "swapped_ids",
        RawKind::SwappedEncoders => "swapped_encoders",
        RawKind::WrongSteerRatio => "wrong_steer_ratio",
        RawKind::Offset180 => "offset_180",
        RawKind::FrozenEncoder => "frozen_encoder",
        RawKind::NoisyEncoder => "noisy_encoder",
        RawKind::SlippingMagnet => "slipping_magnet",
        RawKind::RoborioPresent => "roborio_present",
        RawKind::BusSilentAfterMs => "bus_silent_after_ms",
        RawKind::LegacyFirmware => "legacy_firmware",
        RawKind::PersistedParams => "persisted_params",
        RawKind::PersistedConfig => "persisted_config",
        RawKind::FrcLocked => "frc_locked",
        RawKind::NavxUnplugged => "navx_unplugged",
        RawKind::NavxCalibrating => "navx_calibrating",
        RawKind::NavxCorrupt => "navx_corrupt",
        RawKind::AdapterUnplugged => "adapter_unplugged",
        RawKind::LaptopFreeze => "laptop_freeze",
    }
}

/// A `persisted_config` fault's `config` table: [`TalonFxConfig`]'s fields over the factory
/// configuration, each checked for its type, and the whole against CTRE's ranges.
fn persisted_config(
    ctx: &Ctx<'_>,
    raw: &Spanned<RawParams>,
) -> Result<TalonFxConfig, ScenarioError> {
    let mut c = TalonFxConfig::default();
    for (k, v) in raw.get_ref() {
        let key = k.get_ref().as_str();
        let vspan = v.span();
        let num = || -> Result<f64, ScenarioError> {
            match v.get_ref() {
                toml::Value::Float(x) => Ok(*x),
                toml::Value::Integer(i) => Ok(*i as f64),
                other => Err(ctx.err(
                    &vspan,
                    format!("`{key}` takes a number, not {}", other.type_str()),
                )),
            }
        };
        let flag = || -> Result<bool, ScenarioError> {
            v.get_ref().as_bool().ok_or_else(|| {
                ctx.err(
                    &vspan,
                    format!(
                        "`{key}` takes true or false, not {}",
                        v.get_ref().type_str()
                    ),
                )
            })
        };
        let limit = || -> Result<Option<f64>, ScenarioError> {
            match v.get_ref() {
                toml::Value::Boolean(false) => Ok(None),
                _ => num().map(Some).map_err(|_| {
                    ctx.err(
                        &vspan,
                        format!("`{key}` takes a current in A, or false (no limit)"),
                    )
                }),
            }
        };
        let s: &mut Slot0 = &mut c.slot0;
        match key {
            "clockwise_positive" => c.clockwise_positive = flag()?,
            "brake" => c.brake = flag()?,
            "continuous_wrap" => c.continuous_wrap = flag()?,
            "kp" => s.kp = num()?,
            "ki" => s.ki = num()?,
            "kd" => s.kd = num()?,
            "ks" => s.ks = num()?,
            "kv" => s.kv = num()?,
            "ka" => s.ka = num()?,
            "peak_voltage_v" => c.peak_voltage_v = num()?,
            "sensor_to_mechanism_ratio" => c.sensor_to_mechanism_ratio = num()?,
            "rotor_to_sensor_ratio" => c.rotor_to_sensor_ratio = num()?,
            "stator_current_limit_a" => c.stator_current_limit_a = limit()?,
            "supply_current_limit_a" => c.supply_current_limit_a = limit()?,
            "remote_cancoder_id" => {
                let id = v
                    .get_ref()
                    .as_integer()
                    .and_then(|i| u8::try_from(i).ok())
                    .filter(|i| *i <= 62)
                    .ok_or_else(|| ctx.err(&vspan, "`remote_cancoder_id` must be a CAN ID 0–62"))?;
                c.feedback = FeedbackSource::RemoteCancoder { id };
            }
            other => {
                return Err(ctx.err(
                    &k.span(),
                    format!(
                        "unknown Talon FX setting `{other}` (clockwise_positive, brake, \
                         continuous_wrap, kp, ki, kd, ks, kv, ka, peak_voltage_v, \
                         sensor_to_mechanism_ratio, rotor_to_sensor_ratio, \
                         stator_current_limit_a, supply_current_limit_a, remote_cancoder_id)"
                    ),
                ));
            }
        }
    }
    c.validate()
        .map_err(|e| ctx.err(&raw.span(), e.to_string()))?;
    Ok(c)
}

/// One `params` entry of a `persisted_params` fault: REV's parameter by its lower-cased name,
/// and a value of its type (and one a SPARK would accept).
fn persisted_param(
    ctx: &Ctx<'_>,
    key: &Spanned<String>,
    value: &Spanned<toml::Value>,
) -> Result<(Parameter, ParamValue), ScenarioError> {
    let name = key.get_ref();
    let Some(p) = Parameter::from_key_name(name) else {
        let known: Vec<String> = Parameter::ALL.iter().map(|p| p.key_name()).collect();
        let refs: Vec<&str> = known.iter().map(String::as_str).collect();
        let hint = crate::profile::diag::did_you_mean(name, &refs).map_or_else(
            || {
                "REV's parameter names lower-cased with spaces as underscores, e.g. p_0, \
                 position_conversion_factor, inverted, idle_mode"
                    .to_string()
            },
            |m| format!("did you mean `{m}`?"),
        );
        return Err(ctx.err(
            &key.span(),
            format!("unknown SPARK parameter `{name}` ({hint})"),
        ));
    };
    if p.access() == Access::ReadOnly {
        return Err(ctx.err(
            &key.span(),
            format!(
                "`{name}` ({}) is read-only: no robot code can have set it",
                p.name()
            ),
        ));
    }
    if p == Parameter::CanId {
        return Err(ctx.err(
            &key.span(),
            "`can_id`: the CAN IDs are the profile's; use a profile with other IDs",
        ));
    }
    let wrong = |expected: &str| {
        ctx.err(
            &value.span(),
            format!(
                "`{name}` ({}) takes {expected}, not {}",
                p.name(),
                value.get_ref().type_str()
            ),
        )
    };
    let v = match (p.param_type(), value.get_ref()) {
        // A SPARK's float parameter is an IEEE-754 single: finite and within its range.
        (ParameterType::Float, toml::Value::Float(f))
            if f.is_finite() && f.abs() <= f64::from(f32::MAX) =>
        {
            ParamValue::Float(*f as f32)
        }
        (ParameterType::Float, toml::Value::Float(_)) => {
            return Err(wrong("a finite number a 32-bit float can hold"));
        }
        (ParameterType::Float, toml::Value::Integer(i)) => ParamValue::Float(*i as f32),
        (ParameterType::Float, _) => return Err(wrong("a number")),
        (ParameterType::Bool, toml::Value::Boolean(b)) => ParamValue::Bool(*b),
        (ParameterType::Bool, _) => return Err(wrong("true or false")),
        (ParameterType::Uint, toml::Value::Integer(i)) => ParamValue::Uint(
            u32::try_from(*i).map_err(|_| wrong("an integer from 0 to 4294967295"))?,
        ),
        (ParameterType::Uint, toml::Value::String(text)) if p.enum_values().is_some() => {
            let names = p.enum_values().unwrap_or_default();
            let i = names
                .iter()
                .position(|n| *n == text.as_str())
                .ok_or_else(|| {
                    ctx.err(
                        &value.span(),
                        format!("`{name}` = \"{text}\": not one of {}", names.join(", ")),
                    )
                })?;
            ParamValue::Uint(i as u32)
        }
        (ParameterType::Uint, _) => {
            return Err(wrong(if p.enum_values().is_some() {
                "an integer or one of its value names"
            } else {
                "an integer"
            }));
        }
        (ParameterType::Int, toml::Value::Integer(i)) => {
            ParamValue::Int(i32::try_from(*i).map_err(|_| wrong("a 32-bit integer"))?)
        }
        (ParameterType::Int | ParameterType::Unused, _) => return Err(wrong("an integer")),
    };
    if !super::spark::accepts(p.id(), v.to_bits()) {
        return Err(ctx.err(
            &value.span(),
            format!("`{name}` = {v}: a SPARK refuses this value (REV's result code 4, Invalid)"),
        ));
    }
    Ok((p, v))
}

#[allow(clippy::too_many_lines)] // one arm per fault kind, each with its own checks
fn validate_fault(ctx: &Ctx<'_>, f: &RawFault) -> Result<Fault, ScenarioError> {
    let kind = *f.kind.get_ref();
    let kspan = f.kind.span();
    let kname = kind_name(kind);
    // Keys that only some kinds take.
    let only = |present: Option<Range<usize>>, key: &str, allowed: &[RawKind]| match present {
        Some(span) if !allowed.contains(&kind) => Err(ctx.err(
            &span,
            format!(
                "`{key}` only applies to kind = {}, not \"{kname}\"",
                allowed
                    .iter()
                    .map(|k| format!("\"{}\"", kind_name(*k)))
                    .collect::<Vec<_>>()
                    .join(" or ")
            ),
        )),
        _ => Ok(()),
    };
    only(
        f.sigma_deg.as_ref().map(Spanned::span),
        "sigma_deg",
        &[RawKind::NoisyEncoder],
    )?;
    only(
        f.drift_deg_per_s.as_ref().map(Spanned::span),
        "drift_deg_per_s",
        &[RawKind::SlippingMagnet],
    )?;
    only(
        f.after_ms.as_ref().map(Spanned::span),
        "after_ms",
        &[
            RawKind::RoborioPresent,
            RawKind::NavxUnplugged,
            RawKind::AdapterUnplugged,
            RawKind::LaptopFreeze,
        ],
    )?;
    only(
        f.ms.as_ref().map(Spanned::span),
        "ms",
        &[
            RawKind::BusSilentAfterMs,
            RawKind::NavxCalibrating,
            RawKind::LaptopFreeze,
        ],
    )?;
    only(
        f.fraction.as_ref().map(Spanned::span),
        "fraction",
        &[RawKind::NavxCorrupt],
    )?;
    only(
        f.params.as_ref().map(Spanned::span),
        "params",
        &[RawKind::PersistedParams],
    )?;
    only(
        f.ratio.as_ref().map(Spanned::span),
        "ratio",
        &[RawKind::WrongSteerRatio],
    )?;
    only(
        f.config.as_ref().map(Spanned::span),
        "config",
        &[RawKind::PersistedConfig],
    )?;
    only(
        f.role.as_ref().map(Spanned::span),
        "role",
        &[
            RawKind::PersistedParams,
            RawKind::PersistedConfig,
            RawKind::FrcLocked,
        ],
    )?;

    if let (Some(d), Some(_)) = (&f.device, &f.corners) {
        return Err(ctx.err(&d.span(), "give either `device` or `corners`, not both"));
    }
    let target = if let Some(d) = &f.device {
        Target::Device(DeviceRef::parse(d.get_ref()).map_err(|m| ctx.err(&d.span(), m))?)
    } else if let Some(cs) = &f.corners {
        let mut corners = Vec::new();
        for c in cs.get_ref() {
            let corner = Corner::parse(c.get_ref()).ok_or_else(|| {
                ctx.err(
                    &c.span(),
                    format!(
                        "unknown corner `{}` (front_left, front_right, back_left, back_right)",
                        c.get_ref()
                    ),
                )
            })?;
            if corners.contains(&corner) {
                return Err(ctx.err(&c.span(), format!("corner `{corner}` listed twice")));
            }
            corners.push(corner);
        }
        if corners.is_empty() {
            return Err(ctx.err(&cs.span(), "`corners` is empty"));
        }
        Target::Corners(corners)
    } else {
        Target::Robot
    };

    let bad_target = |what: &str| {
        let span = f
            .device
            .as_ref()
            .map(Spanned::span)
            .or(f.corners.as_ref().map(Spanned::span));
        ctx.err(
            &span.unwrap_or(kspan.clone()),
            format!("kind \"{kname}\" needs {what}"),
        )
    };
    let dev = |t: &Target| match t {
        Target::Device(d) => Some(*d),
        _ => None,
    };
    let encoder_target = |t: &Target| match t {
        Target::Corners(_) | Target::Device(DeviceRef::Encoder(_)) => Ok(()),
        _ => Err(bad_target("`device = \"encoder:CORNER\"` or `corners`")),
    };
    let motor_target = |t: &Target| match t {
        Target::Corners(_) | Target::Device(DeviceRef::Spark(_) | DeviceRef::TalonFx(_)) => Ok(()),
        _ => Err(bad_target(
            "`device = \"spark:N\"`, `device = \"talonfx:N\"` or `corners`",
        )),
    };
    let talon_target = |t: &Target| match t {
        Target::Corners(_) | Target::Device(DeviceRef::TalonFx(_)) => Ok(()),
        _ => Err(bad_target("`device = \"talonfx:N\"` or `corners`")),
    };
    let role = || -> Result<Option<bool>, ScenarioError> {
        match &f.role {
            None => Ok(None),
            Some(r) if matches!(target, Target::Device(_)) => Err(ctx.err(
                &r.span(),
                "`role` picks motors of `corners`; a `device` is one motor already",
            )),
            Some(r) => match r.get_ref().as_str() {
                "spin" => Ok(Some(true)),
                "drive" => Ok(Some(false)),
                other => Err(ctx.err(
                    &r.span(),
                    format!("`role` = \"{other}\": expected \"spin\" or \"drive\""),
                )),
            },
        }
    };
    let positive_ms = |v: &Spanned<i64>, key: &str| {
        limits::SCENARIO_MS
            .check_int(*v.get_ref())
            .map_err(|m| ctx.err(&v.span(), format!("`{key}`: {m}")))
    };

    let kind = match kind {
        RawKind::Missing => {
            if target == Target::Robot {
                return Err(bad_target("a `device` or `corners`"));
            }
            FaultKind::Missing
        }
        RawKind::Duplicate => {
            if !matches!(dev(&target), Some(DeviceRef::Spark(_))) {
                return Err(bad_target("`device = \"spark:N\"`"));
            }
            FaultKind::Duplicate
        }
        RawKind::InvertedSpin => {
            motor_target(&target)?;
            FaultKind::InvertedSpin
        }
        RawKind::InvertedDrive => {
            motor_target(&target)?;
            FaultKind::InvertedDrive
        }
        RawKind::SwappedCorners => match &target {
            Target::Corners(c) if c.len() == 2 => FaultKind::SwappedCorners,
            _ => return Err(bad_target("`corners` with exactly two corners")),
        },
        RawKind::InvertedEncoder => {
            encoder_target(&target)?;
            FaultKind::InvertedEncoder
        }
        RawKind::Offset180 => {
            encoder_target(&target)?;
            FaultKind::Offset180
        }
        RawKind::SwappedIds => match &target {
            Target::Corners(_) => FaultKind::SwappedIds,
            _ => return Err(bad_target("`corners`")),
        },
        RawKind::SwappedEncoders => match &target {
            Target::Corners(c) if c.len() == 2 => FaultKind::SwappedEncoders,
            _ => return Err(bad_target("`corners` with exactly two corners")),
        },
        RawKind::WrongSteerRatio => {
            if !matches!(target, Target::Robot | Target::Corners(_)) {
                return Err(bad_target("no target (every module) or `corners`"));
            }
            let r = f.ratio.as_ref().ok_or_else(|| {
                ctx.err(
                    &kspan,
                    "kind \"wrong_steer_ratio\" needs `ratio` (the module's real spin-motor \
                     rotations per module rotation, e.g. 21.43 for an MK4i's 150/7)",
                )
            })?;
            let ratio = *r.get_ref();
            if !(ratio.is_finite() && (1.0..=100.0).contains(&ratio)) {
                return Err(ctx.err(&r.span(), "`ratio` must be a number from 1 to 100"));
            }
            FaultKind::WrongSteerRatio { ratio }
        }
        RawKind::FrozenEncoder => {
            encoder_target(&target)?;
            FaultKind::FrozenEncoder
        }
        RawKind::NoisyEncoder => {
            encoder_target(&target)?;
            let s = f.sigma_deg.as_ref().ok_or_else(|| {
                ctx.err(
                    &kspan,
                    "kind \"noisy_encoder\" needs `sigma_deg` (noise, degrees)",
                )
            })?;
            let sigma_deg = ctx.ranged(s, "sigma_deg", &limits::SCENARIO_SIGMA_DEG)?;
            FaultKind::NoisyEncoder { sigma_deg }
        }
        RawKind::SlippingMagnet => {
            encoder_target(&target)?;
            let drift_deg_per_s = match &f.drift_deg_per_s {
                None => 1.0,
                Some(d) => ctx.ranged(d, "drift_deg_per_s", &limits::SCENARIO_DRIFT_DEG_S)?,
            };
            FaultKind::SlippingMagnet { drift_deg_per_s }
        }
        RawKind::RoborioPresent => {
            if target != Target::Robot {
                return Err(bad_target(
                    "no `device` or `corners` (the roboRIO is on the bus)",
                ));
            }
            let after_ms = f
                .after_ms
                .as_ref()
                .map_or(Ok(0), |v| positive_ms(v, "after_ms"))?;
            FaultKind::RoborioPresent { after_ms }
        }
        RawKind::BusSilentAfterMs => {
            let v = f.ms.as_ref().ok_or_else(|| {
                ctx.err(
                    &kspan,
                    "kind \"bus_silent_after_ms\" needs `ms` (when the bus goes quiet)",
                )
            })?;
            FaultKind::BusSilentAfterMs {
                ms: positive_ms(v, "ms")?,
            }
        }
        RawKind::LegacyFirmware => {
            if !matches!(
                target,
                Target::Corners(_) | Target::Device(DeviceRef::Spark(_))
            ) {
                return Err(bad_target("`device = \"spark:N\"` or `corners`"));
            }
            FaultKind::LegacyFirmware
        }
        RawKind::FrcLocked => {
            talon_target(&target)?;
            FaultKind::FrcLocked { spin: role()? }
        }
        RawKind::PersistedConfig => {
            talon_target(&target)?;
            let spin = role()?;
            let raw = f.config.as_ref().ok_or_else(|| {
                ctx.err(
                    &kspan,
                    "kind \"persisted_config\" needs `config` (e.g. `config = { kp = 0.5, \
                     clockwise_positive = true }`)",
                )
            })?;
            if raw.get_ref().is_empty() {
                return Err(ctx.err(&raw.span(), "`config` is empty"));
            }
            FaultKind::PersistedConfig {
                config: persisted_config(ctx, raw)?,
                spin,
            }
        }
        RawKind::PersistedParams => {
            if !matches!(
                target,
                Target::Corners(_) | Target::Device(DeviceRef::Spark(_))
            ) {
                return Err(bad_target("`device = \"spark:N\"` or `corners`"));
            }
            let spin = match &f.role {
                None => None,
                Some(r) if matches!(target, Target::Device(_)) => {
                    return Err(ctx.err(
                        &r.span(),
                        "`role` picks motors of `corners`; a `device` is one SPARK already",
                    ));
                }
                Some(r) => match r.get_ref().as_str() {
                    "spin" => Some(true),
                    "drive" => Some(false),
                    other => {
                        return Err(ctx.err(
                            &r.span(),
                            format!("`role` = \"{other}\": expected \"spin\" or \"drive\""),
                        ));
                    }
                },
            };
            let raw = f.params.as_ref().ok_or_else(|| {
                ctx.err(
                    &kspan,
                    "kind \"persisted_params\" needs `params` (e.g. `params = { p_0 = 0.0, \
                     inverted = true }`)",
                )
            })?;
            if raw.get_ref().is_empty() {
                return Err(ctx.err(&raw.span(), "`params` is empty"));
            }
            let params = raw
                .get_ref()
                .iter()
                .map(|(k, v)| persisted_param(ctx, k, v))
                .collect::<Result<Vec<_>, _>>()?;
            FaultKind::PersistedParams { params, spin }
        }
        RawKind::NavxUnplugged | RawKind::NavxCalibrating | RawKind::NavxCorrupt => {
            if !matches!(target, Target::Robot | Target::Device(DeviceRef::Gyro)) {
                return Err(bad_target("no target, or `device = \"gyro\"` (the navX)"));
            }
            match kind {
                RawKind::NavxUnplugged => {
                    let v = f.after_ms.as_ref().ok_or_else(|| {
                        ctx.err(
                            &kspan,
                            "kind \"navx_unplugged\" needs `after_ms` (when the port disappears)",
                        )
                    })?;
                    FaultKind::NavxUnplugged {
                        after_ms: positive_ms(v, "after_ms")?,
                    }
                }
                RawKind::NavxCalibrating => {
                    let v = f.ms.as_ref().ok_or_else(|| {
                        ctx.err(
                            &kspan,
                            "kind \"navx_calibrating\" needs `ms` (how long calibration runs)",
                        )
                    })?;
                    FaultKind::NavxCalibrating {
                        ms: positive_ms(v, "ms")?,
                    }
                }
                _ => {
                    let fraction = match &f.fraction {
                        None => 0.1,
                        Some(v) => ctx.ranged(v, "fraction", &limits::SCENARIO_FRACTION)?,
                    };
                    FaultKind::NavxCorrupt { fraction }
                }
            }
        }
        RawKind::AdapterUnplugged | RawKind::LaptopFreeze => {
            if target != Target::Robot {
                return Err(bad_target(
                    "no `device` or `corners` (it happens to the tool's end of the bus)",
                ));
            }
            let need = |v: Option<&Spanned<i64>>, key: &str, what: &str| {
                v.ok_or_else(|| ctx.err(&kspan, format!("kind \"{kname}\" needs `{key}` ({what})")))
                    .and_then(|v| positive_ms(v, key))
            };
            let after_ms = need(f.after_ms.as_ref(), "after_ms", "when it happens")?;
            if kind == RawKind::AdapterUnplugged {
                FaultKind::AdapterUnplugged { after_ms }
            } else {
                let ms = need(f.ms.as_ref(), "ms", "how long the tool stops running")?;
                FaultKind::LaptopFreeze { after_ms, ms }
            }
        }
    };
    let target_span = f
        .device
        .as_ref()
        .map(Spanned::span)
        .or_else(|| f.corners.as_ref().map(Spanned::span))
        .unwrap_or_else(|| kspan.clone());
    Ok(Fault {
        kind,
        target,
        at: ctx.at(&kspan),
        target_at: ctx.at(&target_span),
    })
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // exact binary fractions, compared exactly on purpose
mod tests {
    use super::*;

    fn err(src: &str) -> String {
        Scenario::parse("s.toml", src).unwrap_err().to_string()
    }

    #[test]
    fn link_faults_take_their_times_and_no_target() {
        let s = Scenario::parse(
            "s.toml",
            "[[fault]]\nkind = \"adapter_unplugged\"\nafter_ms = 1500\n\
             [[fault]]\nkind = \"laptop_freeze\"\nafter_ms = 700\nms = 150\n",
        )
        .unwrap();
        assert_eq!(
            s.faults[0].kind,
            FaultKind::AdapterUnplugged { after_ms: 1500 }
        );
        assert_eq!(
            s.faults[1].kind,
            FaultKind::LaptopFreeze {
                after_ms: 700,
                ms: 150
            }
        );
        assert!(s.faults.iter().all(|f| f.target == Target::Robot));
        assert_eq!(
            err("[[fault]]\nkind = \"adapter_unplugged\"\n"),
            "s.toml:2:8: kind \"adapter_unplugged\" needs `after_ms` (when it happens)"
        );
        assert_eq!(
            err("[[fault]]\nkind = \"laptop_freeze\"\nafter_ms = 5\n"),
            "s.toml:2:8: kind \"laptop_freeze\" needs `ms` (how long the tool stops running)"
        );
        assert!(
            err("[[fault]]\nkind = \"adapter_unplugged\"\nafter_ms = 5\ndevice = \"gyro\"\n")
                .starts_with("s.toml:4:10: kind \"adapter_unplugged\" needs no `device`")
        );
        assert_eq!(
            err("[[fault]]\nkind = \"adapter_unplugged\"\nafter_ms = 5\nms = 3\n"),
            "s.toml:4:6: `ms` only applies to kind = \"bus_silent_after_ms\" or \
             \"navx_calibrating\" or \"laptop_freeze\", not \"adapter_unplugged\""
        );
    }

    #[test]
    fn parses_offsets_and_every_kind() {
        let s = Scenario::parse(
            "s.toml",
            r#"
seed = 9
[true_offset_rotations]
front_left = 0.25
back_right = -0.25
[[fault]]
kind = "noisy_encoder"
device = "encoder:front_left"
sigma_deg = 2.5
[[fault]]
kind = "swapped_corners"
corners = ["front_left", "back_left"]
[[fault]]
kind = "bus_silent_after_ms"
ms = 1500
[[fault]]
kind = "roborio_present"
"#,
        )
        .unwrap();
        assert_eq!(s.seed, 9);
        assert_eq!(s.true_offset_rotations[&Corner::FrontLeft], 0.25);
        assert_eq!(s.true_offset_rotations[&Corner::BackRight], 0.75);
        assert_eq!(s.faults[0].kind, FaultKind::NoisyEncoder { sigma_deg: 2.5 });
        assert_eq!(
            s.faults[0].target,
            Target::Device(DeviceRef::Encoder(Corner::FrontLeft))
        );
        assert_eq!(s.faults[0].at, "s.toml:7:8");
        assert_eq!(
            s.faults[1].target,
            Target::Corners(vec![Corner::FrontLeft, Corner::BackLeft])
        );
        assert_eq!(s.faults[2].kind, FaultKind::BusSilentAfterMs { ms: 1500 });
        assert_eq!(s.faults[3].kind, FaultKind::RoborioPresent { after_ms: 0 });
    }

    #[test]
    fn unknown_kind_names_line_and_column() {
        let e = err("seed = 1\n[[fault]]\nkind = \"gremlins\"\n");
        assert!(e.starts_with("s.toml:3:8: "), "{e}");
        assert!(e.contains("unknown variant `gremlins`"), "{e}");
    }

    #[test]
    fn unknown_top_level_and_fault_keys_are_errors() {
        let e = err("seed = 1\nsed = 2\n");
        assert!(
            e.starts_with("s.toml:2:1: ") && e.contains("unknown field `sed`"),
            "{e}"
        );
        let e = err("[[fault]]\nkind = \"missing\"\ndevice = \"gyro\"\ncolour = 1\n");
        assert!(
            e.starts_with("s.toml:4:1: ") && e.contains("unknown field `colour`"),
            "{e}"
        );
    }

    #[test]
    fn keys_for_other_kinds_and_missing_keys_are_errors() {
        let e = err(
            "[[fault]]\nkind = \"frozen_encoder\"\ncorners = [\"front_left\"]\nsigma_deg = 1\n",
        );
        assert!(
            e.starts_with("s.toml:4:13: ") && e.contains("only applies"),
            "{e}"
        );
        let e = err("[[fault]]\nkind = \"noisy_encoder\"\ncorners = [\"front_left\"]\n");
        assert!(
            e.starts_with("s.toml:2:8: ") && e.contains("sigma_deg"),
            "{e}"
        );
        let e = err("[[fault]]\nkind = \"bus_silent_after_ms\"\n");
        assert!(e.contains("needs `ms`"), "{e}");
    }

    #[test]
    fn bad_targets_are_errors_at_the_target() {
        let e = err("[[fault]]\nkind = \"duplicate\"\ndevice = \"encoder:front_left\"\n");
        assert!(
            e.starts_with("s.toml:3:10: ") && e.contains("spark:N"),
            "{e}"
        );
        let e = err("[[fault]]\nkind = \"missing\"\ndevice = \"spark:99\"\n");
        assert!(e.contains("0–62"), "{e}");
        let e = err("[[fault]]\nkind = \"swapped_corners\"\ncorners = [\"front_left\"]\n");
        assert!(e.contains("exactly two"), "{e}");
        let e = err("[[fault]]\nkind = \"missing\"\ncorners = [\"front_middle\"]\n");
        assert!(
            e.starts_with("s.toml:3:12: ") && e.contains("front_middle"),
            "{e}"
        );
        let e = err("[true_offset_rotations]\nmiddle = 0.1\n");
        assert!(e.starts_with("s.toml:2:1: "), "{e}");
        let e = err("[true_offset_rotations]\nfront_left = 3.0\n");
        assert!(e.starts_with("s.toml:2:14: "), "{e}");
        let e = err("[[fault]]\nkind = \"missing\"\n");
        assert!(e.contains("needs a `device` or `corners`"), "{e}");
    }

    #[test]
    fn persisted_params_take_revs_names_typed_and_checked() {
        use crate::devices::rev::{ParamValue, Parameter};
        let s = Scenario::parse(
            "s.toml",
            r#"
[[fault]]
kind = "persisted_params"
device = "spark:8"
params = { position_conversion_factor = 28.125, inverted = true, p_0 = 0, idle_mode = "brake", smart_current_stall_limit = 40 }
[[fault]]
kind = "persisted_params"
corners = ["front_left"]
role = "drive"
params = { closed_loop_control_sensor = 1 }
"#,
        )
        .unwrap();
        let FaultKind::PersistedParams { params, spin } = &s.faults[0].kind else {
            panic!("{:?}", s.faults[0]);
        };
        assert_eq!(*spin, None);
        assert!(params.contains(&(
            Parameter::PositionConversionFactor,
            ParamValue::Float(28.125)
        )));
        assert!(params.contains(&(Parameter::Inverted, ParamValue::Bool(true))));
        assert!(params.contains(&(Parameter::P0, ParamValue::Float(0.0))));
        assert!(params.contains(&(Parameter::IdleMode, ParamValue::Uint(1))));
        assert!(params.contains(&(Parameter::SmartCurrentStallLimit, ParamValue::Uint(40))));
        assert_eq!(
            s.faults[1].kind,
            FaultKind::PersistedParams {
                params: vec![(Parameter::ClosedLoopControlSensor, ParamValue::Uint(1))],
                spin: Some(false),
            }
        );
    }

    #[test]
    fn persisted_params_errors_name_line_and_column() {
        let head = "[[fault]]\nkind = \"persisted_params\"\ndevice = \"spark:8\"\n";
        // An unknown name, with a suggestion, at the key.
        let e = err(&format!("{head}params = {{ position_conversion = 2.0 }}\n"));
        assert!(e.starts_with("s.toml:4:12: "), "{e}");
        assert!(
            e.contains("unknown SPARK parameter `position_conversion`"),
            "{e}"
        );
        assert!(
            e.contains("did you mean `position_conversion_factor`?"),
            "{e}"
        );
        // REV's spelling is not the key: lower case with underscores.
        let e = err(&format!("{head}params = {{ \"P 0\" = 1.0 }}\n"));
        assert!(e.contains("unknown SPARK parameter `P 0`"), "{e}");
        // Wrong types, at the value.
        let e = err(&format!("{head}params = {{ inverted = 1 }}\n"));
        assert!(e.starts_with("s.toml:4:23: "), "{e}");
        assert!(e.contains("takes true or false, not integer"), "{e}");
        let e = err(&format!("{head}params = {{ p_0 = \"big\" }}\n"));
        assert!(e.contains("`p_0` (P 0) takes a number, not string"), "{e}");
        let e = err(&format!("{head}params = {{ idle_mode = \"park\" }}\n"));
        assert!(e.contains("not one of coast, brake"), "{e}");
        let e = err(&format!(
            "{head}params = {{ smart_current_stall_limit = -5 }}\n"
        ));
        assert!(e.contains("an integer from 0"), "{e}");
        // A value the SPARK would refuse, read-only parameters, the CAN ID.
        let e = err(&format!("{head}params = {{ idle_mode = 7 }}\n"));
        assert!(e.contains("refuses this value"), "{e}");
        let e = err(&format!("{head}params = {{ product_id = 1 }}\n"));
        assert!(e.contains("read-only"), "{e}");
        let e = err(&format!("{head}params = {{ can_id = 3 }}\n"));
        assert!(e.contains("`can_id`"), "{e}");
        // The fault's own shape.
        let e = err("[[fault]]\nkind = \"persisted_params\"\ndevice = \"spark:8\"\n");
        assert!(e.contains("needs `params`"), "{e}");
        let e = err(&format!("{head}params = {{}}\n"));
        assert!(e.contains("`params` is empty"), "{e}");
        let e = err(&format!("{head}role = \"spin\"\nparams = {{ p_0 = 1 }}\n"));
        assert!(e.starts_with("s.toml:4:8: ") && e.contains("`role`"), "{e}");
        let e = err(
            "[[fault]]\nkind = \"persisted_params\"\ncorners = [\"front_left\"]\nrole = \"steer\"\nparams = { p_0 = 1 }\n",
        );
        assert!(e.contains("expected \"spin\" or \"drive\""), "{e}");
        let e = err("[[fault]]\nkind = \"missing\"\ndevice = \"spark:8\"\nparams = { p_0 = 1 }\n");
        assert!(
            e.contains("only applies to kind = \"persisted_params\""),
            "{e}"
        );
    }

    #[test]
    fn syntax_errors_name_the_position() {
        let e = err("seed = \n");
        assert!(e.starts_with("s.toml:1:"), "{e}");
    }

    #[test]
    fn wiring_and_the_diagnosis_kinds_parse_strictly() {
        let s = Scenario::parse(
            "s.toml",
            "[wiring.front_left]\ndrive_id = 1\nspin_id = 2\n[wiring.back_right]\nencoder_id = 20\n\
             [[fault]]\nkind = \"wrong_steer_ratio\"\nratio = 21.4286\n\
             [[fault]]\nkind = \"offset_180\"\ncorners = [\"front_left\"]\n\
             [[fault]]\nkind = \"inverted_encoder\"\ndevice = \"encoder:back_left\"\n\
             [[fault]]\nkind = \"swapped_ids\"\ncorners = [\"front_right\"]\n\
             [[fault]]\nkind = \"swapped_encoders\"\ncorners = [\"front_right\", \"back_left\"]\n",
        )
        .unwrap();
        let (w, at) = &s.wiring[&Corner::FrontLeft];
        assert_eq!(
            *w,
            Wiring {
                drive_id: Some(1),
                spin_id: Some(2),
                encoder_id: None
            }
        );
        assert_eq!(at, "s.toml:1:9");
        assert_eq!(s.wiring[&Corner::BackRight].0.encoder_id, Some(20));
        assert_eq!(
            s.faults[0].kind,
            FaultKind::WrongSteerRatio { ratio: 21.4286 }
        );
        assert_eq!(s.faults[0].target, Target::Robot);
        assert_eq!(s.faults[1].kind, FaultKind::Offset180);
        assert_eq!(s.faults[2].kind, FaultKind::InvertedEncoder);
        assert_eq!(s.faults[3].kind, FaultKind::SwappedIds);
        assert_eq!(s.faults[4].kind, FaultKind::SwappedEncoders);
        assert!(err("[wiring.middle]\nspin_id = 2\n").starts_with("s.toml:1:9: unknown corner"));
        assert!(err("[wiring.front_left]\nspin_id = 63\n").starts_with("s.toml:2:11: "));
        assert!(err("[wiring.front_left]\n").contains("pins nothing"));
        assert!(err("[wiring.front_left]\ncolour = 2\n").contains("unknown field `colour`"));
        assert!(err("[[fault]]\nkind = \"wrong_steer_ratio\"\n").contains("needs `ratio`"));
        assert!(
            err("[[fault]]\nkind = \"wrong_steer_ratio\"\nratio = 0\n").starts_with("s.toml:3:9: ")
        );
        assert!(
            err("[[fault]]\nkind = \"missing\"\ndevice = \"gyro\"\nratio = 2\n")
                .contains("`ratio` only applies")
        );
        assert!(
            err("[[fault]]\nkind = \"swapped_encoders\"\ncorners = [\"front_left\"]\n")
                .contains("exactly two")
        );
    }

    #[test]
    fn empty_file_is_a_healthy_robot() {
        let s = Scenario::parse("e.toml", "").unwrap();
        assert!(s.faults.is_empty() && s.seed == 0);
    }

    #[test]
    fn truth_table_parses_and_rejects_what_no_robot_has() {
        let s = Scenario::parse(
            "s.toml",
            "[truth]\nwheel_radius_m = 0.0495\nsteer_friction_v = 0.25\n\
             steer_inertia_kg_m2 = 0.012\ndrive_friction_v = 0\ndrive_inertia_kg_m2 = 0.04\n",
        )
        .unwrap();
        assert_eq!(
            s.truth,
            Truth {
                wheel_radius_m: Some(0.0495),
                steer_friction_v: Some(0.25),
                steer_inertia_kg_m2: Some(0.012),
                drive_friction_v: Some(0.0),
                drive_inertia_kg_m2: Some(0.04),
            }
        );
        assert_eq!(
            Scenario::parse("e.toml", "").unwrap().truth,
            Truth::default()
        );
        assert_eq!(
            err("[truth]\nwheel_radius_m = 0\n"),
            "s.toml:2:18: `wheel_radius_m`: 0 must be greater than 0: the wheel radius is (0, 0.2] m"
        );
        assert!(err("[truth]\nsteer_friction_v = -0.1\n").starts_with("s.toml:2:20: "));
        assert!(err("[truth]\nsteer_friction_v = nan\n").contains("steer_friction_v"));
        assert!(err("[truth]\nwheel_radius = 0.05\n").starts_with("s.toml:2:1: "));
    }
}
