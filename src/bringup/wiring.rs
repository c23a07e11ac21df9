//! `wiring`: what is really wired where, from the sensors alone, before anything judges
//! directions.
//!
//! * **Spin motors.** One spin motor at a time turns a small, bounded angle out and back (both
//!   directions: +`turn_deg`, then −`turn_deg`, then home, in its own position control) while
//!   every absolute encoder is watched. The encoder that follows it both ways names the module it
//!   really turns; the ratio of the two readings gives the sign (do the spin motor and the
//!   encoder agree in the profile's sense?) and the steering ratio.
//! * **Drive motors.** One drive motor at a time runs a short push forward and back at a small
//!   duty: its own encoder shows that it turns and which way, and an absolute encoder that follows
//!   it shows a drive ID that really steers a module (drive and spin IDs crossed).
//! * **What the sensors cannot say.** A spin motor and its encoder that disagree in sign mean one
//!   of them is inverted, and nothing on the module tells which; [`which_is_inverted`] asks the
//!   gyro (two pushes of that corner's wheel, a quarter turn apart: the yaw each causes depends on
//!   which way the wheel really points). On blocks, or without a gyro, it says so. No sensor tells
//!   which module a drive motor belongs to on blocks (front from back); `check` infers it only
//!   from its spin motor's module and says so.
//!
//! Procedures talk to "a spin motor", "a drive motor", "an absolute encoder": the rig's seams.
//! Every move is armed (the caller arms the guard), bounded in angle and time, and ends with the
//! motor at neutral.

use std::f64::consts::TAU;
use std::time::Duration;

use serde::Serialize;

use crate::profile::Corner;

use super::motion::CYCLE;
use super::rig::{MotorCommand, MotorRef, Rig, RigError, wrap_pi};
use super::{Event, Observer};

/// Smallest encoder movement (degrees) that counts as "followed the motor".
pub const MOVED_DEG: f64 = 4.0;
/// How long each reading is averaged at the end of a move (the encoders' noise averages out).
pub const SAMPLE: Duration = Duration::from_millis(100);
/// Scatter of an encoder's readings at rest (standard deviation, degrees) above which it is
/// called noisy.
pub const NOISY_DEG: f64 = 1.0;
/// Largest duty of an open-loop spin move (a pulse ramps up to it). A spin motor whose position
/// loop closes on the absolute encoder ([`Rig::position_loop_on_absolute_encoder`]: a Talon FX
/// on its CANcoder) is moved open-loop here: inverted against that encoder, its own loop would
/// be positive feedback and run the module away instead of holding it. 0.10 of 12 V turns an
/// MK4/MK4i module at a few hundred degrees per second at most; the pulse stops as soon as an
/// encoder has moved the angle asked.
pub const PULSE_DUTY: f64 = 0.10;
/// Where a pulse's duty starts (a third of [`PULSE_DUTY`]) and how long it takes to reach
/// [`PULSE_DUTY`]: a module that turns freely moves before the duty is high, a stiff one gets
/// more.
const PULSE_RAMP: Duration = Duration::from_millis(500);
/// Longest pulse per 15° asked (a module that does not follow times out, neutral).
const PULSE_LIMIT: Duration = Duration::from_secs(1);

/// Settings.
#[derive(Debug, Clone, Copy)]
pub struct WiringOptions {
    /// Module angle of each spin move, degrees (out, then back past the start by as much).
    pub turn_deg: f64,
    /// How long each spin move is held.
    pub hold: Duration,
    /// Drive duty of the pushes (each way).
    pub drive_duty: f64,
    /// How long each push lasts.
    pub drive_time: Duration,
}

impl Default for WiringOptions {
    fn default() -> Self {
        Self {
            turn_deg: 15.0,
            hold: Duration::from_millis(400),
            drive_duty: 0.08,
            drive_time: Duration::from_millis(300),
        }
    }
}

/// What moving one spin motor showed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SpinLink {
    pub spark: u8,
    /// Where the profile puts this SPARK.
    pub profile_corner: String,
    /// Rotations its own encoder measured over the return move (its own sense).
    pub motor_rotations: Option<f64>,
    /// The corner whose absolute encoder (as the profile assigns encoders) followed it.
    pub turns: Option<String>,
    /// Module angle per motor rotation at that encoder, rad/rot, in the profile's sense for both
    /// (this SPARK's corner's `spin_inverted`, the encoder's corner's `encoder_inverted`):
    /// positive when they agree.
    pub rad_per_rotation: Option<f64>,
    /// Spin-motor rotations per module rotation, measured.
    pub ratio: Option<f64>,
    /// Other encoders that also followed it (nothing should).
    pub also_moved: Vec<String>,
    /// The ratio over the move out alone: a magnet slipping while the module turns makes it
    /// differ from [`Self::ratio`] (the move back is twice as long).
    pub ratio_out: Option<f64>,
    /// The largest scatter of the followed encoder's readings while held still, degrees.
    pub scatter_deg: Option<f64>,
}

/// What pushing one drive motor showed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DriveLink {
    pub spark: u8,
    pub profile_corner: String,
    /// Rotations its own encoder counted for the forward push (its own sense); `None` when it
    /// did not turn both ways.
    pub motor_rotations: Option<f64>,
    /// The corner whose absolute encoder followed this drive motor: it steers a module.
    pub steers: Option<String>,
}

/// The wiring map.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WiringMap {
    pub spin: Vec<SpinLink>,
    pub drive: Vec<DriveLink>,
    /// What the sensors could not establish, in words.
    pub not_established: Vec<String>,
}

impl WiringMap {
    /// The spin link of the SPARK the profile puts at `corner`.
    #[must_use]
    pub fn spin_of(&self, corner: &str) -> Option<&SpinLink> {
        self.spin.iter().find(|l| l.profile_corner == corner)
    }

    /// The drive link of the SPARK the profile puts at `corner`.
    #[must_use]
    pub fn drive_of(&self, corner: &str) -> Option<&DriveLink> {
        self.drive.iter().find(|l| l.profile_corner == corner)
    }
}

fn sign(b: bool) -> f64 {
    if b { -1.0 } else { 1.0 }
}

/// Every corner's module angle from its absolute encoder (profile sense), `None` where unread.
fn angles_now(rig: &mut Rig<'_>) -> Vec<Option<f64>> {
    let corners: Vec<&Corner> = rig.profile.corners.iter().collect();
    corners
        .into_iter()
        .map(|c| {
            rig.read_abs(c)
                .ok()
                .flatten()
                .and_then(|s| Rig::abs_angle(c, s.raw_rotations))
        })
        .collect()
}

/// Mean and standard deviation (radians) of each encoder's readings.
type Sampled = Vec<Option<(f64, f64)>>;

fn means(samples: &[Vec<Option<f64>>], n: usize) -> Sampled {
    (0..n)
        .map(|i| {
            let xs: Vec<f64> = samples.iter().filter_map(|s| s[i]).collect();
            let first = *xs.first()?;
            let d: Vec<f64> = xs.iter().map(|x| wrap_pi(x - first)).collect();
            let mean = d.iter().sum::<f64>() / d.len() as f64;
            let var = d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / d.len() as f64;
            Some((wrap_pi(first + mean), var.sqrt()))
        })
        .collect()
}

/// Holds like [`hold`], averaging every encoder over the last [`SAMPLE`] of it.
fn hold_sampled(
    rig: &mut Rig<'_>,
    active: MotorRef,
    command: MotorCommand,
    d: Duration,
) -> Result<Sampled, RigError> {
    hold(rig, active, command, d.saturating_sub(SAMPLE))?;
    let t0 = rig.now();
    let mut samples = Vec::new();
    while rig.now().saturating_sub(t0) < SAMPLE {
        hold(rig, active, command, CYCLE)?;
        samples.push(angles_now(rig));
    }
    Ok(means(&samples, rig.profile.corners.len()))
}

/// Holds for `d`: heartbeat, `active` at `command`, every other profile motor at neutral.
fn hold(
    rig: &mut Rig<'_>,
    active: MotorRef,
    command: MotorCommand,
    d: Duration,
) -> Result<(), RigError> {
    let others: Vec<MotorRef> = Rig::profile_motors(rig.profile)
        .into_iter()
        .filter(|&m| m != active)
        .collect();
    let t0 = rig.now();
    while rig.now().saturating_sub(t0) < d {
        rig.heartbeat()?;
        rig.command_motor(active, command)?;
        for &m in &others {
            rig.command_motor(m, MotorCommand::Duty(0.0))?;
        }
        rig.pump(CYCLE)?;
    }
    Ok(())
}

/// An open-loop move of `active` (own sense, `direction` ±1): a duty ramping from a third of
/// [`PULSE_DUTY`] to all of it over [`PULSE_RAMP`], until some absolute encoder has moved
/// `angle` (radians) from where it was or `limit` passes; then neutral. Every other motor stays
/// at neutral throughout.
fn pulse(
    rig: &mut Rig<'_>,
    active: MotorRef,
    direction: f64,
    angle: f64,
    limit: Duration,
) -> Result<(), RigError> {
    let start = angles_now(rig);
    let t0 = rig.now();
    loop {
        let t = rig.now().saturating_sub(t0);
        if t >= limit {
            break;
        }
        let ramp = (t.as_secs_f64() / PULSE_RAMP.as_secs_f64()).min(1.0);
        let duty = direction * PULSE_DUTY * (1.0 + 2.0 * ramp) / 3.0;
        hold(rig, active, MotorCommand::Duty(duty), CYCLE)?;
        let moved = start
            .iter()
            .zip(angles_now(rig))
            .filter_map(|(a, b)| Some(wrap_pi(b? - (*a)?).abs()))
            .fold(0.0, f64::max);
        if moved >= angle {
            break;
        }
    }
    hold(rig, active, MotorCommand::Duty(0.0), CYCLE)
}

/// The longest pulse for a move of `deg` degrees.
fn pulse_limit(deg: f64) -> Duration {
    PULSE_LIMIT.mul_f64((deg.abs() / 15.0).max(1.0))
}

fn profile_first(rig: &Rig<'_>) -> MotorRef {
    MotorRef::spin(rig.profile.corners.first().map_or(0, |c| c.spin_id))
}

/// Which encoders followed a move out (`a0`→`a1`) and back (`a1`→`a2`): index and the return
/// move's change (rad), largest first.
fn followed(a0: &Sampled, a1: &Sampled, a2: &Sampled) -> Vec<(usize, f64)> {
    let mut out: Vec<(usize, f64)> = (0..a0.len())
        .filter_map(|i| {
            let (x0, x1, x2) = (a0[i]?.0, a1[i]?.0, a2[i]?.0);
            let (d1, d2) = (wrap_pi(x1 - x0), wrap_pi(x2 - x1));
            let min = MOVED_DEG.to_radians();
            (d1.abs() > min && d2.abs() > min && d1 * d2 < 0.0).then_some((i, d2))
        })
        .collect();
    out.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    out
}

/// Maps every spin and drive SPARK of the profile (armed: the caller arms the guard).
#[allow(clippy::too_many_lines)] // the spin moves, then the drive pushes, each a few lines
pub fn map(
    rig: &mut Rig<'_>,
    opts: &WiringOptions,
    obs: &mut dyn Observer,
) -> Result<WiringMap, RigError> {
    rig.enable_telemetry()?;
    // Fresh readings of everything, every motor at neutral (heartbeat kept: the guard is armed).
    let first = profile_first(rig);
    hold(
        rig,
        first,
        MotorCommand::Duty(0.0),
        Duration::from_millis(100),
    )?;
    let profile = rig.profile;
    let names: Vec<String> = profile.corners.iter().map(|c| c.name.clone()).collect();
    let mut spin = Vec::new();
    for c in &profile.corners {
        obs.event(&Event::Phase {
            name: "wiring",
            detail: format!(
                "turning spin motor {} (the profile's {}) ±{:.0}° and watching every encoder",
                c.spin_id, c.name, opts.turn_deg
            ),
        });
        let id = MotorRef::spin(c.spin_id);
        let Some(m0) = rig.motor_position(id) else {
            spin.push(SpinLink {
                spark: id.id,
                profile_corner: c.name.clone(),
                motor_rotations: None,
                turns: None,
                rad_per_rotation: None,
                ratio: None,
                also_moved: Vec::new(),
                ratio_out: None,
                scatter_deg: None,
            });
            continue;
        };
        let delta = profile.drivetrain.steer_ratio.abs() * opts.turn_deg / 360.0;
        // A loop on the absolute encoder is not trusted before its direction is known: the
        // moves are open-loop pulses, each judged by the direction commanded (the motor's own
        // reading may be that encoder's, which cannot show the motor inverted against it).
        let open = rig.position_loop_on_absolute_encoder(id);
        let a0 = hold_sampled(rig, id, MotorCommand::Duty(0.0), SAMPLE)?;
        let m0 = rig.motor_position(id).unwrap_or(m0);
        let (a1, m1, a2, m2) = if open {
            let turn = opts.turn_deg.to_radians();
            let limit = pulse_limit(opts.turn_deg);
            pulse(rig, id, 1.0, turn, limit)?;
            let a1 = hold_sampled(rig, id, MotorCommand::Duty(0.0), opts.hold)?;
            let m1 = rig.motor_position(id).unwrap_or(m0);
            pulse(rig, id, -1.0, 2.0 * turn, limit * 2)?;
            let a2 = hold_sampled(rig, id, MotorCommand::Duty(0.0), opts.hold)?;
            let m2 = rig.motor_position(id).unwrap_or(m1);
            pulse(rig, id, 1.0, turn, limit)?;
            (a1, m1, a2, m2)
        } else {
            let a1 = hold_sampled(rig, id, MotorCommand::Position(m0 + delta), opts.hold)?;
            let m1 = rig.motor_position(id).unwrap_or(m0);
            let a2 = hold_sampled(rig, id, MotorCommand::Position(m0 - delta), opts.hold * 2)?;
            let m2 = rig.motor_position(id).unwrap_or(m1);
            hold(rig, id, MotorCommand::Position(m0), opts.hold)?;
            (a1, m1, a2, m2)
        };
        hold(rig, id, MotorCommand::Duty(0.0), CYCLE)?;
        // Open-loop: the return move was commanded backwards (own sense); its size is the
        // motor's reading.
        let mut dm = if open { -(m2 - m1).abs() } else { m2 - m1 };
        let mut turned = (m1 - m0).abs() > 0.3 * delta && dm.abs() > 0.3 * delta;
        if open && !turned {
            // A loop on the absolute encoder reports that encoder as its position (the profile's
            // corner's), which stands still when the motor turns another module: an encoder
            // that followed the pulses both ways says it turned. Its size is then that
            // encoder's move at the profile's steer ratio (declared, not measured).
            if let Some(&(_, d)) = followed(&a0, &a1, &a2).first() {
                turned = true;
                dm = -(d.abs() / TAU * profile.drivetrain.steer_ratio.abs());
            }
        }
        let f = if turned {
            followed(&a0, &a1, &a2)
        } else {
            Vec::new()
        };
        let (turns, k, k_out, scatter) = match f.first() {
            Some(&(i, d)) => {
                let k = d / dm * sign(c.calibration.spin_inverted);
                let out = a0[i]
                    .zip(a1[i])
                    .map(|(x0, x1)| wrap_pi(x1.0 - x0.0) / (m1 - m0));
                let scatter = [a0[i], a1[i], a2[i]]
                    .iter()
                    .flatten()
                    .map(|x| x.1.to_degrees())
                    .fold(0.0, f64::max);
                (Some(names[i].clone()), Some(k), out, Some(scatter))
            }
            None => (None, None, None, None),
        };
        spin.push(SpinLink {
            spark: id.id,
            profile_corner: c.name.clone(),
            motor_rotations: turned.then_some(dm),
            turns,
            rad_per_rotation: k,
            ratio: k.map(|k| TAU / k.abs()),
            also_moved: f.iter().skip(1).map(|&(i, _)| names[i].clone()).collect(),
            ratio_out: k_out.map(|k| TAU / k.abs()),
            scatter_deg: scatter,
        });
    }
    let mut drive = Vec::new();
    for c in &profile.corners {
        obs.event(&Event::Phase {
            name: "wiring",
            detail: format!(
                "pushing drive motor {} (the profile's {}) forward and back",
                c.drive_id, c.name
            ),
        });
        let id = MotorRef::drive(c.drive_id);
        let Some(q0) = rig.motor_position(id) else {
            drive.push(DriveLink {
                spark: id.id,
                profile_corner: c.name.clone(),
                motor_rotations: None,
                steers: None,
            });
            continue;
        };
        let settle = Duration::from_millis(200);
        let a0 = hold_sampled(rig, id, MotorCommand::Duty(0.0), SAMPLE)?;
        let q0 = rig.motor_position(id).unwrap_or(q0);
        hold(
            rig,
            id,
            MotorCommand::Duty(opts.drive_duty),
            opts.drive_time,
        )?;
        let a1 = hold_sampled(rig, id, MotorCommand::Duty(0.0), settle)?;
        let q1 = rig.motor_position(id).unwrap_or(q0);
        hold(
            rig,
            id,
            MotorCommand::Duty(-opts.drive_duty),
            opts.drive_time,
        )?;
        let a2 = hold_sampled(rig, id, MotorCommand::Duty(0.0), settle)?;
        let q2 = rig.motor_position(id).unwrap_or(q1);
        let (d1, d2) = (q1 - q0, q2 - q1);
        let turned = d1.abs() > 0.05 && d2.abs() > 0.05 && d1 * d2 < 0.0;
        let f = followed(&a0, &a1, &a2);
        drive.push(DriveLink {
            spark: id.id,
            profile_corner: c.name.clone(),
            motor_rotations: turned.then_some(d1),
            steers: f.first().map(|&(i, _)| names[i].clone()),
        });
    }
    let not_established = vec![
        "which module a drive motor belongs to: on blocks nothing moves but its own wheel (front \
         from back cannot be told); on the floor a push's yaw depends on which way its wheel \
         points and rolls as well as where it is"
            .to_string(),
        "whether the spin motor or the absolute encoder is the inverted one when they disagree: \
         only an outside reference (the gyro on the floor, or a person watching) tells"
            .to_string(),
    ];
    Ok(WiringMap {
        spin,
        drive,
        not_established,
    })
}

/// Which of a module's spin motor and absolute encoder is inverted, when they disagree.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Inverted {
    Spin,
    Encoder,
}

/// What the gyro said about a module whose spin motor and encoder disagree.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DirectionProbe {
    /// `None`: the gyro could not tell (no heading, on blocks, or too close to call).
    pub inverted: Option<Inverted>,
    /// Yaw of the two pushes, degrees.
    pub yaw_deg: (Option<f64>, Option<f64>),
    pub detail: String,
}

/// Tells an inverted spin motor from an inverted absolute encoder at `corner` with the gyro: its
/// wheel is pushed forward twice, a quarter turn of its spin motor apart. A push at wheel angle
/// θ turns the robot by K·sin(θ − φ) (φ: the direction of the module from the centre; torque
/// z = x·Fy − y·Fx), so the two yaws are K·(sin(θ₀ − φ), s·cos(θ₀ − φ)) where s is the spin
/// motor's true sense. With the encoder's true sense e, θ₀ = e·(its reading) and s = e·(the
/// measured sign, −1 here); the hypothesis whose predicted pair points along the measured pair
/// wins. Armed only; the wheel turns back afterwards.
#[allow(clippy::too_many_lines)] // two pushes (closed or open-loop), then the judgement
pub fn which_is_inverted(
    rig: &mut Rig<'_>,
    corner: &Corner,
    link: &SpinLink,
    duty: f64,
    obs: &mut dyn Observer,
) -> Result<DirectionProbe, RigError> {
    obs.event(&Event::Phase {
        name: "wiring",
        detail: format!(
            "{}: spin motor and encoder disagree; asking the gyro which is inverted (two short \
             pushes of its wheel)",
            corner.name
        ),
    });
    let (spin, drive) = (
        MotorRef::spin(corner.spin_id),
        MotorRef::drive(corner.drive_id),
    );
    let none = |detail: String| DirectionProbe {
        inverted: None,
        yaw_deg: (None, None),
        detail,
    };
    let (Some(ratio), Some(m0)) = (link.ratio, rig.motor_position(spin)) else {
        return Ok(none("the spin motor's move was not measured".into()));
    };
    // A loop on the absolute encoder, whose direction is in doubt here, is not closed: the
    // spin motor stays at neutral and turns by open-loop pulses (see [`map`]).
    let open = rig.position_loop_on_absolute_encoder(spin);
    let keep = |rig: &mut Rig<'_>, target: f64, d: Duration| {
        if open {
            hold(rig, spin, MotorCommand::Duty(0.0), d)
        } else {
            hold_spin(rig, corner, target, d)
        }
    };
    keep(rig, m0, Duration::from_millis(100))?;
    let Some(a0) = rig
        .read_abs(corner)
        .ok()
        .flatten()
        .and_then(|s| Rig::abs_angle(corner, s.raw_rotations))
    else {
        return Ok(none("no absolute reading".into()));
    };
    let drive_raw = duty * sign(corner.calibration.drive_inverted);
    let push = |rig: &mut Rig<'_>, spin_target: f64| -> Result<Option<f64>, RigError> {
        let t0 = rig.now();
        let before = rig.heading();
        while rig.now().saturating_sub(t0) < Duration::from_millis(500) {
            rig.heartbeat()?;
            let spin_command = if open {
                MotorCommand::Duty(0.0)
            } else {
                MotorCommand::Position(spin_target)
            };
            rig.command_motor(spin, spin_command)?;
            rig.command_motor(drive, MotorCommand::Duty(drive_raw))?;
            rig.pump(CYCLE)?;
        }
        keep(rig, spin_target, Duration::from_millis(250))?;
        Ok(before.zip(rig.heading()).map(|(a, b)| b - a))
    };
    let t0 = push(rig, m0)?;
    let quarter = sign(corner.calibration.spin_inverted) * ratio / 4.0;
    turn_quarter(rig, corner, open, quarter.signum(), m0 + quarter)?;
    let t1 = push(rig, m0 + quarter)?;
    turn_quarter(rig, corner, open, -quarter.signum(), m0)?;
    hold(rig, spin, MotorCommand::Duty(0.0), CYCLE)?;
    let yaw_deg = (t0.map(f64::to_degrees), t1.map(f64::to_degrees));
    let (Some(y0), Some(y1)) = (t0, t1) else {
        return Ok(DirectionProbe {
            yaw_deg,
            ..none(format!("no usable heading ({})", rig.gyro().summary()))
        });
    };
    let size = y0.hypot(y1);
    if size.to_degrees() < 0.5 {
        return Ok(DirectionProbe {
            yaw_deg,
            ..none(format!(
                "the pushes turned the robot only {:.2}° (on blocks?)",
                size.to_degrees()
            ))
        });
    }
    let phi = corner.position.y_m.atan2(corner.position.x_m);
    // The measured sign is −1: s = −e.
    let score = |e: f64| {
        let th = e * a0;
        let s = -e;
        let v = ((th - phi).sin(), s * (th - phi).cos());
        (v.0 * y0 + v.1 * y1).abs() / size
    };
    let (plus, minus) = (score(1.0), score(-1.0));
    let detail = format!(
        "pushes at the wheel's angle and a quarter turn of the spin motor on turned the robot \
         {:+.1}° and {:+.1}°; {} fits (agreement {:.2} against {:.2})",
        y0.to_degrees(),
        y1.to_degrees(),
        if plus >= minus {
            "an inverted spin motor"
        } else {
            "an inverted encoder"
        },
        plus.max(minus),
        plus.min(minus)
    );
    let inverted = if (plus - minus).abs() < 0.3 {
        None
    } else if plus > minus {
        Some(Inverted::Spin)
    } else {
        Some(Inverted::Encoder)
    };
    Ok(DirectionProbe {
        inverted,
        yaw_deg,
        detail,
    })
}

/// Turns `corner`'s spin motor a quarter turn of the module for the gyro probe: to `target` (its
/// own sense) in its own position control, or (`open`: a loop on the absolute encoder, not
/// trusted here) by an open-loop pulse in `direction` until an encoder has moved 90°.
fn turn_quarter(
    rig: &mut Rig<'_>,
    corner: &Corner,
    open: bool,
    direction: f64,
    target: f64,
) -> Result<(), RigError> {
    let spin = MotorRef::spin(corner.spin_id);
    if open {
        pulse(rig, spin, direction, TAU / 4.0, pulse_limit(90.0))?;
        hold(
            rig,
            spin,
            MotorCommand::Duty(0.0),
            Duration::from_millis(300),
        )
    } else {
        hold_spin(rig, corner, target, Duration::from_millis(700))
    }
}

/// Holds `corner`'s spin motor at `target` (its own sense) for `d`, its drive at neutral.
fn hold_spin(rig: &mut Rig<'_>, corner: &Corner, target: f64, d: Duration) -> Result<(), RigError> {
    let t0 = rig.now();
    while rig.now().saturating_sub(t0) < d {
        rig.heartbeat()?;
        rig.command_motor(
            MotorRef::spin(corner.spin_id),
            MotorCommand::Position(target),
        )?;
        rig.command_motor(MotorRef::drive(corner.drive_id), MotorCommand::Duty(0.0))?;
        rig.pump(CYCLE)?;
    }
    Ok(())
}
