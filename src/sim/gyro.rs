//! Gyros: a Redux Canandgyro on the wire, and what the navX should read (the navX device itself,
//! on its serial port, is [`super::navx`]), both from the heading integrated from the chassis
//! motion.

use std::time::Duration;

use crate::can::Frame;

use super::bits;
use super::encoder::answer_redux_common;
use crate::devices::redux::{ReduxDevice, ReduxMessage};

/// Canandgyro YAW_OUTPUT period (Redux default, 10 ms; PROTOCOLS.md §4.3). YAW_OUTPUT (yaw f32
/// radians in [−π, π) plus a wraparound counter) and ANGULAR_VELOCITY_OUTPUT go out together,
/// encoded by the devices layer's Redux codec (canandgyro.dbc).
pub const YAW_PERIOD: Duration = Duration::from_millis(10);

/// A Redux Canandgyro.
#[derive(Debug, Clone)]
pub struct CanandgyroSim {
    pub id: u8,
    pub serial: u64,
    next_due: Duration,
    pub party_level: u8,
}

impl CanandgyroSim {
    #[must_use]
    pub const fn new(id: u8, serial: u64, first_due: Duration) -> Self {
        Self {
            id,
            serial,
            next_due: first_due,
            party_level: 0,
        }
    }

    #[must_use]
    pub const fn next_due(&self) -> Duration {
        self.next_due
    }

    /// Answers enumerate and party-mode frames.
    pub fn handle(&mut self, frame: &Frame, out: &mut Vec<Frame>) {
        let (id, serial) = (self.id, self.serial);
        answer_redux_common(
            ReduxDevice::Canandgyro,
            id,
            serial,
            &mut self.party_level,
            frame,
            out,
        );
    }

    /// Sends YAW_OUTPUT and ANGULAR_VELOCITY_OUTPUT for a heading of `heading` rad
    /// (continuous, counter-clockwise) turning at `rate` rad/s, encoded by the devices layer's
    /// Redux codec (canandgyro.dbc).
    pub fn periodic(&mut self, now: Duration, heading: f64, rate: f64, out: &mut Vec<Frame>) {
        if now < self.next_due {
            return;
        }
        self.next_due = (self.next_due + YAW_PERIOD).max(now + YAW_PERIOD / 2);
        let (yaw, turns) = split_heading(heading);
        let yaw_msg = ReduxMessage::Yaw {
            yaw_rad: yaw as f32,
            wraparound: turns.clamp(i64::from(i16::MIN), i64::from(i16::MAX)) as i16,
        };
        let counts = (rate.to_degrees() / 0.061_037_018_951_994_385)
            .round()
            .clamp(-32768.0, 32767.0) as i16;
        let rate_msg = ReduxMessage::AngularVelocity {
            yaw: counts,
            pitch: 0,
            roll: 0,
        };
        for m in [yaw_msg, rate_msg] {
            out.extend(m.encode(ReduxDevice::Canandgyro, self.id).ok());
        }
    }
}

/// A continuous heading as (yaw in `[−π, π)`, whole turns).
#[must_use]
pub fn split_heading(heading: f64) -> (f64, i64) {
    let tau = std::f64::consts::TAU;
    let turns = ((heading + std::f64::consts::PI) / tau).floor();
    (heading - turns * tau, turns as i64)
}

/// Decodes YAW_OUTPUT into a continuous heading, rad.
#[must_use]
pub fn decode_yaw(data: &[u8]) -> f64 {
    let w = bits::load(data);
    f64::from(bits::get_f32(w, 0)) + bits::get_signed(w, 32, 16) as f64 * std::f64::consts::TAU
}

/// What the navX should report, for tests to compare with (the navX has no CAN interface;
/// PROTOCOLS.md §4.1; the simulated one speaks on a pty, [`super::navx`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavxReading {
    /// AHRS `getYaw()`: degrees, clockwise positive, in [−180, 180).
    pub yaw_deg: f64,
    /// AHRS `getAngle()`: degrees, clockwise positive, continuous.
    pub angle_deg: f64,
    /// AHRS `getRate()`: degrees per second, clockwise positive.
    pub rate_dps: f64,
    /// The same heading in this tool's convention: radians, counter-clockwise, continuous.
    pub heading_rad: f64,
    pub connected: bool,
}

impl NavxReading {
    /// The NavX's view of a chassis heading `heading` (rad, CCW) relative to its zero.
    #[must_use]
    pub fn from_heading(heading: f64, rate: f64, connected: bool) -> Self {
        let angle_deg = -heading.to_degrees();
        let yaw_deg = (angle_deg + 180.0).rem_euclid(360.0) - 180.0;
        Self {
            yaw_deg,
            angle_deg,
            rate_dps: -rate.to_degrees(),
            heading_rad: heading,
            connected,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_frame_round_trips_a_continuous_heading() {
        let mut g = CanandgyroSim::new(0, 1, Duration::ZERO);
        let mut out = Vec::new();
        g.periodic(Duration::ZERO, 7.0, 0.5, &mut out);
        assert_eq!(out[0].id(), 0x040E_07C0);
        assert_eq!(out[0].len(), 6);
        assert!((decode_yaw(out[0].data()) - 7.0).abs() < 1e-5);
        let (yaw, turns) = split_heading(-4.0);
        assert!((-std::f64::consts::PI..std::f64::consts::PI).contains(&yaw));
        assert_eq!(turns, -1);
    }

    #[test]
    fn navx_is_clockwise_positive_degrees() {
        let r = NavxReading::from_heading(std::f64::consts::FRAC_PI_2, 1.0, true);
        assert!((r.yaw_deg + 90.0).abs() < 1e-9);
        assert!((r.rate_dps + 57.295_779_513).abs() < 1e-6);
        let r = NavxReading::from_heading(-3.5 * std::f64::consts::PI, 0.0, true);
        assert!((r.angle_deg - 630.0).abs() < 1e-9 && (r.yaw_deg + 90.0).abs() < 1e-9);
    }
}
