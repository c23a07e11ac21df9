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
//! | `frozen_encoder` | `device = "encoder:CORNER"` or `corners` | |
//! | `noisy_encoder` | as above | `sigma_deg` (required, > 0) |
//! | `slipping_magnet` | as above | `drift_deg_per_s` (default 1.0) |
//! | `roborio_present` | none | `after_ms` (default 0) |
//! | `bus_silent_after_ms` | none (every device) or `device`/`corners` | `ms` (required) |
//! | `legacy_firmware` | `device = "spark:N"` or `corners` (fw 24.x frame set) | |
//! | `adapter_unplugged` | none (the tool's CAN adapter goes away: every send and receive fails with `ENODEV`) | `after_ms` (required) |
//! | `laptop_freeze` | none (the tool's process stops running for a while: the bus clock moves on without it) | `after_ms`, `ms` (both required) |
//!
//! The last two are faults of the link between the tool and the robot, not of the robot: the
//! in-process simulator applies them to the tool's end of the bus ([`super::link`]).
//!
//! Parsing is strict: an unknown key, kind, corner or device, or a key the kind does not take,
//! is an error naming `file:line:column`.

use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use super::spec::Corner;

/// A device a fault names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeviceRef {
    /// A SPARK by CAN ID: `spark:7`.
    Spark(u8),
    /// The absolute encoder of a corner: `encoder:front_left`.
    Encoder(Corner),
    /// The gyro: `gyro`.
    Gyro,
}

impl std::fmt::Display for DeviceRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Spark(id) => write!(f, "spark:{id}"),
            Self::Encoder(c) => write!(f, "encoder:{c}"),
            Self::Gyro => f.write_str("gyro"),
        }
    }
}

impl DeviceRef {
    /// Parses `spark:N` (N 0–62), `encoder:CORNER` or `gyro`.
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
        if let Some(c) = s.strip_prefix("encoder:") {
            return Corner::parse(c).map(Self::Encoder).ok_or_else(|| {
                format!(
                    "`{s}`: unknown corner `{c}` (front_left, front_right, back_left, back_right)"
                )
            });
        }
        Err(format!(
            "unknown device `{s}` (expected `spark:N`, `encoder:CORNER` or `gyro`)"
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

/// One fault, validated.
#[derive(Debug, Clone, PartialEq)]
pub enum FaultKind {
    Missing,
    Duplicate,
    InvertedSpin,
    InvertedDrive,
    SwappedCorners,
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

/// A parsed scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub seed: u64,
    pub description: Option<String>,
    /// Corners with a written true offset, rotations in `[0, 1)`.
    pub true_offset_rotations: BTreeMap<Corner, f64>,
    pub faults: Vec<Fault>,
    /// Where it came from (a path, or `<built-in>`).
    pub source: String,
}

impl Default for Scenario {
    /// A healthy robot, seed 0.
    fn default() -> Self {
        Self {
            seed: 0,
            description: None,
            true_offset_rotations: BTreeMap::new(),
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
    fault: Vec<RawFault>,
}

#[derive(Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum RawKind {
    Missing,
    Duplicate,
    InvertedSpin,
    InvertedDrive,
    SwappedCorners,
    FrozenEncoder,
    NoisyEncoder,
    SlippingMagnet,
    RoborioPresent,
    BusSilentAfterMs,
    LegacyFirmware,
    NavxUnplugged,
    NavxCalibrating,
    NavxCorrupt,
    AdapterUnplugged,
    LaptopFreeze,
}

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
    fraction: Option<Spanned<f64>>,
}

/// Line and column (1-based, columns in characters) of a byte offset.
fn line_col(src: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(src.len());
    let before = &src[..offset];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

struct Ctx<'a> {
    name: &'a str,
    src: &'a str,
}

impl Ctx<'_> {
    fn at(&self, span: &Range<usize>) -> String {
        let (l, c) = line_col(self.src, span.start);
        format!("{}:{l}:{c}", self.name)
    }
    fn err(&self, span: &Range<usize>, message: impl Into<String>) -> ScenarioError {
        ScenarioError {
            location: self.at(span),
            message: message.into(),
        }
    }
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let src = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            location: path.display().to_string(),
            message: format!("cannot read scenario: {e}"),
        })?;
        Self::parse(&path.display().to_string(), &src)
    }

    /// Parses and validates scenario text; `name` is used in error locations.
    pub fn parse(name: &str, src: &str) -> Result<Self, ScenarioError> {
        let ctx = Ctx { name, src };
        let raw: RawScenario = toml::from_str(src).map_err(|e| ScenarioError {
            location: e.span().map_or_else(|| name.to_string(), |s| ctx.at(&s)),
            message: e.message().trim().to_string(),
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
            let r = *v.get_ref();
            if !r.is_finite() || !(-1.0..=1.0).contains(&r) {
                return Err(ctx.err(&v.span(), format!("offset {r} is not in -1..=1 rotations")));
            }
            offsets.insert(corner, r.rem_euclid(1.0));
        }
        let faults = raw
            .fault
            .iter()
            .map(|f| validate_fault(&ctx, f))
            .collect::<Result<_, _>>()?;
        Ok(Self {
            seed,
            description: raw.description,
            true_offset_rotations: offsets,
            faults,
            source: name.to_string(),
        })
    }
}

fn kind_name(k: RawKind) -> &'static str {
    match k {
        RawKind::Missing => "missing",
        RawKind::Duplicate => "duplicate",
        RawKind::InvertedSpin => "inverted_spin",
        RawKind::InvertedDrive => "inverted_drive",
        RawKind::SwappedCorners => "swapped_corners",
        RawKind::FrozenEncoder => "frozen_encoder",
        RawKind::NoisyEncoder => "noisy_encoder",
        RawKind::SlippingMagnet => "slipping_magnet",
        RawKind::RoborioPresent => "roborio_present",
        RawKind::BusSilentAfterMs => "bus_silent_after_ms",
        RawKind::LegacyFirmware => "legacy_firmware",
        RawKind::NavxUnplugged => "navx_unplugged",
        RawKind::NavxCalibrating => "navx_calibrating",
        RawKind::NavxCorrupt => "navx_corrupt",
        RawKind::AdapterUnplugged => "adapter_unplugged",
        RawKind::LaptopFreeze => "laptop_freeze",
    }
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
        Target::Corners(_) | Target::Device(DeviceRef::Spark(_)) => Ok(()),
        _ => Err(bad_target("`device = \"spark:N\"` or `corners`")),
    };
    let positive_ms = |v: &Spanned<i64>, key: &str| {
        u64::try_from(*v.get_ref())
            .map_err(|_| ctx.err(&v.span(), format!("`{key}` must be a non-negative integer")))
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
            let sigma_deg = *s.get_ref();
            if !(sigma_deg.is_finite() && sigma_deg > 0.0) {
                return Err(ctx.err(&s.span(), "`sigma_deg` must be a positive number"));
            }
            FaultKind::NoisyEncoder { sigma_deg }
        }
        RawKind::SlippingMagnet => {
            encoder_target(&target)?;
            let drift_deg_per_s = match &f.drift_deg_per_s {
                None => 1.0,
                Some(d) if d.get_ref().is_finite() && *d.get_ref() != 0.0 => *d.get_ref(),
                Some(d) => return Err(ctx.err(&d.span(), "`drift_deg_per_s` must be non-zero")),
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
            motor_target(&target)?;
            FaultKind::LegacyFirmware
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
                        Some(v)
                            if v.get_ref().is_finite()
                                && (0.0..=1.0).contains(v.get_ref())
                                && *v.get_ref() > 0.0 =>
                        {
                            *v.get_ref()
                        }
                        Some(v) => {
                            return Err(ctx.err(
                                &v.span(),
                                "`fraction` must be a number greater than 0 and at most 1",
                            ));
                        }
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
    fn syntax_errors_name_the_position() {
        let e = err("seed = \n");
        assert!(e.starts_with("s.toml:1:"), "{e}");
    }

    #[test]
    fn empty_file_is_a_healthy_robot() {
        let s = Scenario::parse("e.toml", "").unwrap();
        assert!(s.faults.is_empty() && s.seed == 0);
    }
}
