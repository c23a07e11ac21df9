//! Verdicts that name the fault, and the fix as profile edits.
//!
//! [`judge_wiring`] turns the [`WiringMap`] (and, where they were asked, the gyro's
//! [`DirectionProbe`]s and the offsets measured with the wheels facing forward) into one verdict
//! per corner: which fault kind it is (`swapped_ids`, `swapped_corners`, `swapped_encoders`,
//! `inverted_spin`, `inverted_encoder`, `wrong_steer_ratio`, a frozen encoder, a motor that does
//! not turn), with a [`Fix`]: the profile edits that make the profile describe the robot as
//! built, and one sentence for a person. Where the sensors cannot tell two faults apart the
//! verdict names both, says what would tell them apart, and carries no edits.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::profile::{Corner, Encoder, Profile, key_text};

use super::offsets::CornerOffset;
use super::wiring::{DirectionProbe, Inverted, WiringMap};

/// A value in a profile edit (TOML's scalar types the fixes use).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum EditValue {
    Bool(bool),
    Int(i64),
    Float(f64),
}

impl std::fmt::Display for EditValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Bool(b) => write!(f, "{b}"),
            Self::Int(i) => write!(f, "{i}"),
            Self::Float(x) => write!(f, "{x}"),
        }
    }
}

/// One profile edit: the dotted key path, the value there now and the value to write.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Edit {
    pub path: String,
    pub from: Option<EditValue>,
    pub to: EditValue,
}

/// How to fix a failing check: edits to the profile (empty when the profile cannot express
/// the fix, e.g. a cable to move) and one sentence for a person.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fix {
    pub edits: Vec<Edit>,
    pub advice: String,
}

/// One corner's wiring verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    pub corner: String,
    pub ok: bool,
    pub detail: String,
    pub fix: Option<Fix>,
}

/// Steering ratios of common modules (spin-motor rotations per module rotation): SDS `MK4` 12.8,
/// `MK4i` 150/7, `MK4n` 18.75 (SDS's product pages); REV `MAXSwerve` 9424/203 (REV's `MAXSwerve`
/// documentation). A measured ratio within 1 % of one of these is taken to be it.
pub const KNOWN_STEER_RATIOS: [(f64, &str); 4] = [
    (12.8, "SDS MK4"),
    (150.0 / 7.0, "SDS MK4i"),
    (18.75, "SDS MK4n"),
    (9424.0 / 203.0, "REV MAXSwerve"),
];

/// Largest relative error of a measured steering ratio against the profile's, percent.
pub const RATIO_TOLERANCE_PCT: f64 = 5.0;

/// The known ratio within 1 % of `measured` (with its module's name), else `measured` rounded
/// to 0.01.
#[must_use]
pub fn snap_ratio(measured: f64) -> (f64, Option<&'static str>) {
    KNOWN_STEER_RATIOS
        .iter()
        .find(|(r, _)| (measured / r - 1.0).abs() < 0.01)
        .map_or(((measured * 100.0).round() / 100.0, None), |&(r, n)| {
            (r, Some(n))
        })
}

/// `modules.SERIAL.KEY`.
#[must_use]
pub fn module_path(module: &str, key: &str) -> String {
    format!("modules.{}.{key}", key_text(module))
}

/// `corners.CORNER.KEY`.
#[must_use]
pub fn corner_path(corner: &str, key: &str) -> String {
    format!("corners.{}.{key}", key_text(corner))
}

fn id_edit(corner: &str, key: &str, from: u8, to: u8) -> Edit {
    Edit {
        path: corner_path(corner, key),
        from: Some(EditValue::Int(i64::from(from))),
        to: EditValue::Int(i64::from(to)),
    }
}

fn flip(c: &Corner, key: &str, now: bool) -> Edit {
    Edit {
        path: module_path(&c.module, key),
        from: Some(EditValue::Bool(now)),
        to: EditValue::Bool(!now),
    }
}

fn encoder_id(c: &Corner) -> Option<u8> {
    match c.encoder {
        Encoder::Cancoder { id } | Encoder::Canandmag { id } => Some(id),
        Encoder::SparkDutyCycle | Encoder::SparkAnalog => None,
    }
}

/// Circular distance between two readings, degrees.
fn apart_deg(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(1.0);
    d.min(1.0 - d) * 360.0
}

/// The steering ratio the modules measure when it is not the profile's: `Some((ratio, name))`
/// when every module that was measured agrees on one (within the tolerance) and it differs from
/// the profile's.
fn ratio_finding(profile: &Profile, map: &WiringMap) -> Option<(f64, Option<&'static str>)> {
    let p = profile.drivetrain.steer_ratio.abs();
    let measured: Vec<f64> = map
        .spin
        .iter()
        .filter(|l| l.turns.as_deref() == Some(l.profile_corner.as_str()))
        .filter_map(|l| l.ratio)
        .collect();
    if measured.is_empty() {
        return None;
    }
    let mean = measured.iter().sum::<f64>() / measured.len() as f64;
    let agree = measured
        .iter()
        .all(|r| (r / mean - 1.0).abs() * 100.0 <= RATIO_TOLERANCE_PCT);
    (agree && (mean / p - 1.0).abs() * 100.0 > RATIO_TOLERANCE_PCT).then(|| snap_ratio(mean))
}

/// One verdict per profile corner, from the wiring map; `probes` are the gyro's answers for
/// corners whose spin motor and encoder disagree; `aligned` the offsets measured with every
/// wheel facing forward (by corner), when the run had them.
/// # Panics
/// Never: the map names only the profile's corners.
#[allow(clippy::too_many_lines, clippy::many_single_char_names)] // one branch per finding
#[must_use]
pub fn judge_wiring(
    profile: &Profile,
    map: &WiringMap,
    probes: &BTreeMap<String, DirectionProbe>,
    aligned: &BTreeMap<String, CornerOffset>,
    tolerance_deg: f64,
) -> Vec<Verdict> {
    let ratio = ratio_finding(profile, map);
    // The controllers as the user knows them (`SPARK 7`, `Talon FX 7`): the profile's kinds.
    let (dw, sw) = (
        profile.drivetrain.drive_controller.family_word(),
        profile.drivetrain.spin_controller.family_word(),
    );
    let mut out = Vec::new();
    for c in &profile.corners {
        let name = c.name.as_str();
        let fail = |detail: String, fix: Option<Fix>| Verdict {
            corner: name.to_string(),
            ok: false,
            detail,
            fix,
        };
        let Some(s) = map.spin_of(name) else {
            continue;
        };
        let d = map.drive_of(name);
        let Some(motor) = s.motor_rotations else {
            out.push(fail(
                format!(
                    "spin motor {} did not turn when commanded (not configured for position \
                     control, not enabled, or unplugged): nothing about {name}'s wiring can be \
                     told",
                    s.spark
                ),
                None,
            ));
            continue;
        };
        match s.turns.as_deref() {
            None => {
                if let Some(dl) = d.filter(|dl| dl.steers.as_deref() == Some(name)) {
                    out.push(fail(
                        format!(
                            "swapped_ids at {name}: its drive and spin IDs are crossed — {dw} {} \
                             (the profile's drive motor) steers the {name} module, and {sw} {} \
                             (the profile's spin motor) turned {motor:+.2} rotations without \
                             moving any absolute encoder",
                            dl.spark, s.spark
                        ),
                        Some(Fix {
                            edits: vec![
                                id_edit(name, "drive_id", c.drive_id, c.spin_id),
                                id_edit(name, "spin_id", c.spin_id, c.drive_id),
                            ],
                            advice: format!(
                                "Swap {name}'s drive_id and spin_id in the profile (or swap the \
                                 two {sw}s' CAN IDs)."
                            ),
                        }),
                    ));
                } else if let Some(dl) = map
                    .drive
                    .iter()
                    .find(|dl| dl.steers.as_deref() == Some(name))
                {
                    out.push(fail(
                        format!(
                            "{name}'s module is steered by {dw} {}, which the profile calls \
                             {}'s drive motor; {sw} {} (the profile's spin motor here) moved no \
                             encoder",
                            dl.spark, dl.profile_corner, s.spark
                        ),
                        Some(Fix {
                            edits: Vec::new(),
                            advice: format!(
                                "Trace the two {sw}s' cables; the profile cannot say this layout \
                                 until each module's two motors are known."
                            ),
                        }),
                    ));
                } else {
                    out.push(fail(
                        format!(
                            "frozen_encoder (or disconnected) at {name}: spin motor {} turned \
                             {motor:+.2} rotations both ways and no absolute encoder followed it \
                             (a frozen or unplugged encoder, a slipping magnet, or a spin motor \
                             not coupled to its module)",
                            s.spark
                        ),
                        Some(Fix {
                            edits: Vec::new(),
                            advice: format!(
                                "Check {name}'s absolute encoder: its cable, its magnet, and \
                                 that it reports while the module turns by hand."
                            ),
                        }),
                    ));
                }
            }
            Some(other) if other != name => {
                let partner = map
                    .spin_of(other)
                    .filter(|p| p.turns.as_deref() == Some(name));
                let Some(p) = partner else {
                    out.push(fail(
                        format!(
                            "{name}'s spin motor ({sw} {}) turns the module whose encoder the \
                             profile gives {other}",
                            s.spark
                        ),
                        Some(Fix {
                            edits: Vec::new(),
                            advice: "Trace the spin motors' and encoders' cables: the sensors \
                                     show no simple crossing."
                                .into(),
                        }),
                    ));
                    continue;
                };
                let oc = profile
                    .corner(other)
                    .expect("the map names profile corners");
                let both = |a: &str, b: &str| aligned.get(a).zip(aligned.get(b));
                let seen = both(name, other);
                let crossed_offsets = seen.is_some_and(|(m, n)| {
                    let (pa, pb) = (
                        c.calibration.offset_rotations(),
                        oc.calibration.offset_rotations(),
                    );
                    pa.zip(pb).is_some_and(|(pa, pb)| {
                        apart_deg(m.offset_rotations, pb) <= tolerance_deg
                            && apart_deg(n.offset_rotations, pa) <= tolerance_deg
                            && apart_deg(pa, pb) > tolerance_deg
                    })
                });
                let own_offsets = seen.is_some_and(|(m, n)| {
                    m.change_deg.is_some_and(|x| x.abs() <= tolerance_deg)
                        && n.change_deg.is_some_and(|x| x.abs() <= tolerance_deg)
                });
                let what = format!(
                    "{name}'s spin motor ({sw} {}) turns the module whose encoder the profile \
                     gives {other}, and {other}'s ({sw} {}) the one it gives {name}",
                    s.spark, p.spark
                );
                if crossed_offsets {
                    let fix = match (encoder_id(c), encoder_id(oc)) {
                        (Some(a), Some(b)) => Fix {
                            edits: vec![
                                id_edit(name, "encoder.id", a, b),
                                id_edit(other, "encoder.id", b, a),
                            ],
                            advice: format!(
                                "Swap {name}'s and {other}'s encoder IDs in the profile (or the \
                                 two encoders' CAN IDs)."
                            ),
                        },
                        _ => Fix {
                            edits: Vec::new(),
                            advice: format!(
                                "Move the encoder cables: {name}'s absolute encoder is plugged \
                                 into {other}'s spin SPARK and {other}'s into {name}'s; the \
                                 profile cannot say that."
                            ),
                        },
                    };
                    out.push(fail(
                        format!(
                            "swapped_encoders between {name} and {other}: {what}; with the wheels \
                             facing forward each of their encoders reads the other module's \
                             recorded offset, so the encoders, not the motors, are crossed"
                        ),
                        Some(fix),
                    ));
                } else if own_offsets {
                    let mut edits = vec![
                        id_edit(name, "spin_id", c.spin_id, oc.spin_id),
                        id_edit(other, "spin_id", oc.spin_id, c.spin_id),
                    ];
                    let drives_plain = [c, oc].iter().all(|k| {
                        map.drive_of(&k.name)
                            .is_some_and(|dl| dl.steers.is_none() && dl.motor_rotations.is_some())
                    });
                    if drives_plain {
                        edits.push(id_edit(name, "drive_id", c.drive_id, oc.drive_id));
                        edits.push(id_edit(other, "drive_id", oc.drive_id, c.drive_id));
                    }
                    out.push(fail(
                        format!(
                            "swapped_corners between {name} and {other}: {what}, and each \
                             encoder reads its own module's offset with the wheels forward, so \
                             the motors are crossed (an inverted spin motor would turn its own \
                             module)"
                        ),
                        Some(Fix {
                            edits,
                            advice: format!(
                                "Swap {name}'s and {other}'s spin_id{} in the profile (or move \
                                 the cables). The spin motors are placed by their encoders; a \
                                 drive motor cannot be placed on blocks, so it is taken to be \
                                 cabled with its module's spin motor: the next check's \
                                 drive_direction confirms it.",
                                if drives_plain { " and drive_id" } else { "" }
                            ),
                        }),
                    ));
                } else {
                    out.push(fail(
                        format!(
                            "swapped_corners or swapped_encoders between {name} and {other}: \
                             {what}. Either the two modules' motors (CAN IDs or cables) or \
                             their encoders are crossed; the sensors tell which only with every \
                             wheel facing forward"
                        ),
                        Some(Fix {
                            edits: Vec::new(),
                            advice: "Turn every wheel to face forward and run check again with \
                                     --aligned: each encoder then reads its module's recorded \
                                     offset (motors crossed) or the other module's (encoders \
                                     crossed)."
                                .into(),
                        }),
                    ));
                }
            }
            Some(_) => {
                let mut problems: Vec<String> = Vec::new();
                let mut edits = Vec::new();
                let mut advice = Vec::new();
                let k = s.rad_per_rotation.unwrap_or(0.0);
                let r = s.ratio.unwrap_or(0.0);
                let p = profile.drivetrain.steer_ratio;
                let noisy = s.scatter_deg.filter(|x| *x > super::wiring::NOISY_DEG);
                let slipping = s
                    .ratio_out
                    .filter(|o| noisy.is_none() && (o / r - 1.0).abs() * 100.0 > 3.0);
                if let Some(x) = noisy {
                    problems.push(format!(
                        "noisy_encoder at {name}: its readings scatter by {x:.1}° (standard \
                         deviation) with the module held still; its ratio and sign are not \
                         judged"
                    ));
                    advice.push(format!(
                        "Check {name}'s encoder magnet (seated, the right distance) and its cable."
                    ));
                } else if let Some(o) = slipping {
                    problems.push(format!(
                        "slipping_magnet at {name}: the encoder gave {o:.2} spin-motor rotations \
                         per module rotation on the move out and {r:.2} on the move back, \
                         which a gear ratio cannot do: the magnet turns against the module"
                    ));
                    advice.push(format!(
                        "Glue or re-seat {name}'s encoder magnet, then record its offset again."
                    ));
                } else if (r / p.abs() - 1.0).abs() * 100.0 > RATIO_TOLERANCE_PCT {
                    if let Some((to, module)) = ratio {
                        problems.push(format!(
                            "wrong_steer_ratio: {r:.2} spin-motor rotations per module \
                                 rotation measured, the profile says {p:.2}{}",
                            module
                                .map(|m| format!(" ({m}'s is {to:.4})"))
                                .unwrap_or_default()
                        ));
                        edits.push(Edit {
                            path: "drivetrain.steer_ratio".into(),
                            from: Some(EditValue::Float(p)),
                            to: EditValue::Float((to * 1e6).round() / 1e6),
                        });
                        advice.push(format!(
                            "Set drivetrain.steer_ratio to {to:.6}: every module measures it."
                        ));
                    } else {
                        problems.push(format!(
                            "wrong_steer_ratio: {r:.2} spin-motor rotations per module \
                                 rotation measured here, the profile says {p:.2}, and the other \
                                 modules do not all agree with it"
                        ));
                        advice.push(format!(
                            "The profile has one steer_ratio for every module: fit {name} \
                                 with a module of the profile's type."
                        ));
                    }
                }
                if k < 0.0 && noisy.is_none() {
                    let probe = probes.get(name);
                    match probe.and_then(|pr| pr.inverted) {
                        Some(Inverted::Spin) => {
                            problems.push(format!(
                                "inverted_spin at {name}: its spin motor turns the module the \
                                 other way from what the profile records (encoder and motor \
                                 disagree, and the gyro: {})",
                                probe.map_or("", |pr| pr.detail.as_str())
                            ));
                            edits.push(flip(c, "spin_inverted", c.calibration.spin_inverted));
                            advice.push(format!("Flip module {}'s spin_inverted.", c.module));
                        }
                        Some(Inverted::Encoder) => {
                            problems.push(format!(
                                "inverted_encoder at {name}: its absolute encoder counts the \
                                 other way from what the profile records (encoder and motor \
                                 disagree, and the gyro: {})",
                                probe.map_or("", |pr| pr.detail.as_str())
                            ));
                            edits.push(flip(c, "encoder_inverted", c.calibration.encoder_inverted));
                            advice.push(format!("Flip module {}'s encoder_inverted.", c.module));
                        }
                        None => {
                            problems.push(format!(
                                "inverted_spin or inverted_encoder at {name}: its spin motor and \
                                 its absolute encoder disagree in sign ({}), and nothing on the \
                                 module tells which is inverted",
                                probe.map_or_else(
                                    || "the gyro was not asked".to_string(),
                                    |pr| format!("the gyro could not tell: {}", pr.detail)
                                )
                            ));
                            advice.push(format!(
                                "Watch {name}'s wheel during a +90° step (swerve step --corner \
                                 {name} --arm): if it turns counter-clockwise seen from above, \
                                 flip encoder_inverted; if clockwise, spin_inverted."
                            ));
                        }
                    }
                }
                if !s.also_moved.is_empty() {
                    problems.push(format!(
                        "moving {name}'s spin motor also moved {}'s encoder",
                        s.also_moved.join(", ")
                    ));
                }
                match d {
                    Some(dl) if dl.steers.is_some() => problems.push(format!(
                        "drive {dw} {} steers the {} module",
                        dl.spark,
                        dl.steers.as_deref().unwrap_or("")
                    )),
                    Some(dl) if dl.motor_rotations.is_none() => problems.push(format!(
                        "drive motor {} did not turn both ways on its own encoder",
                        dl.spark
                    )),
                    _ => {}
                }
                if problems.is_empty() {
                    out.push(Verdict {
                        corner: name.to_string(),
                        ok: true,
                        detail: format!(
                            "spin motor {} turns the {name} module ({r:.2}:1, agreeing with its \
                             encoder){}",
                            s.spark,
                            d.and_then(|dl| dl.motor_rotations.map(|q| (dl.spark, q)))
                                .map(|(id, q)| format!(
                                    "; drive motor {id} turns ({q:+.2} rot for a forward push)"
                                ))
                                .unwrap_or_default()
                        ),
                        fix: None,
                    });
                } else {
                    let fix = (!advice.is_empty()).then(|| Fix {
                        edits,
                        advice: advice.join(" "),
                    });
                    out.push(fail(problems.join("; "), fix));
                }
            }
        }
    }
    out
}

/// Every failing check's edits, once each. Two checks asking for different values at one path
/// is an error naming it.
pub fn combine<'a>(fixes: impl IntoIterator<Item = &'a Fix>) -> Result<Vec<Edit>, String> {
    let mut out: Vec<Edit> = Vec::new();
    for f in fixes {
        for e in &f.edits {
            match out.iter().find(|o| o.path == e.path) {
                Some(o) if o.to == e.to => {}
                Some(o) => {
                    return Err(format!(
                        "the fixes disagree on {}: {} or {}; fix one thing at a time",
                        e.path, o.to, e.to
                    ));
                }
                None => out.push(e.clone()),
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_ratios_snap_and_others_round() {
        assert_eq!(snap_ratio(21.40), (150.0 / 7.0, Some("SDS MK4i")));
        assert_eq!(snap_ratio(12.79), (12.8, Some("SDS MK4")));
        assert_eq!(snap_ratio(16.004), (16.0, None));
    }

    #[test]
    fn combine_keeps_one_of_each_and_refuses_a_conflict() {
        let e = |p: &str, v: i64| Edit {
            path: p.into(),
            from: None,
            to: EditValue::Int(v),
        };
        let a = Fix {
            edits: vec![e("x", 1), e("y", 2)],
            advice: String::new(),
        };
        let b = Fix {
            edits: vec![e("x", 1)],
            advice: String::new(),
        };
        assert_eq!(combine([&a, &b]).unwrap().len(), 2);
        let c = Fix {
            edits: vec![e("x", 3)],
            advice: String::new(),
        };
        assert!(combine([&a, &c]).unwrap_err().contains("disagree on x"));
    }
}
