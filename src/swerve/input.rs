//! Driver input shaping and field-relative driving, from the seed ("Swerve Driver Control").
//!
//! The seed's rules: the deadband applies to the stick's *radial* distance from centre (not each
//! axis), the speed comes from that distance through a power curve, and the direction comes from
//! `atan2` of the raw stick — by the time the stick leaves the deadband its x and y are large
//! enough for `atan2` to be stable. Field-relative driving subtracts the robot's heading from the
//! field direction (`chassisDirection = fieldDirection − heading`).
//!
//! Sticks here are already in the robot's frame: `forward` (+ pushes the robot forward / away
//! from the driver), `left` (+ to the left) and `rotate_ccw` (+ turns counter-clockwise), each in
//! −1..=1. Mapping a gamepad's raw axes (whose y is usually + *down*) is the input layer's job.

use super::geometry::Rotation2d;
use super::state::ChassisSpeeds;

/// Deadband and response curve for the sticks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StickShaping {
    /// Radial deadband, 0..1: a stick closer than this to centre means "stop".
    pub deadband: f64,
    /// Power-curve exponent (1 = linear; 2–3 give finer control near centre).
    pub exponent: f64,
}

impl Default for StickShaping {
    /// A 10 % radial deadband and a square curve.
    fn default() -> Self {
        Self {
            deadband: 0.1,
            exponent: 2.0,
        }
    }
}

impl StickShaping {
    /// Shapes one magnitude `d ≥ 0`: 0 inside the deadband, then rescaled so the output rises
    /// continuously from 0 at the deadband's edge to 1 at full stick, through the power curve.
    #[must_use]
    pub fn shape_magnitude(&self, d: f64) -> f64 {
        if !d.is_finite() || d <= self.deadband {
            return 0.0;
        }
        let span = 1.0 - self.deadband;
        let t = if span > 0.0 {
            ((d.min(1.0) - self.deadband) / span).clamp(0.0, 1.0)
        } else {
            1.0
        };
        t.powf(self.exponent)
    }

    /// The stick deflection (0..1) that [`shape_magnitude`](Self::shape_magnitude) turns into
    /// `output` (0..1): its inverse, for a key that should give a fraction of full speed.
    #[must_use]
    pub fn stick_for(&self, output: f64) -> f64 {
        if !output.is_finite() || output <= 0.0 {
            return 0.0;
        }
        let t = output.min(1.0).powf(1.0 / self.exponent);
        self.deadband + (1.0 - self.deadband) * t
    }

    /// Shapes a signed single axis (for example rotation).
    #[must_use]
    pub fn shape_axis(&self, v: f64) -> f64 {
        if !v.is_finite() {
            return 0.0;
        }
        self.shape_magnitude(v.abs()).copysign(v)
    }

    /// Shapes the translation stick: `(speed fraction 0..=1, direction)`. The direction is
    /// `atan2(left, forward)` of the raw stick, and 0 when the stick is in the deadband.
    #[must_use]
    pub fn shape_translation(&self, forward: f64, left: f64) -> (f64, Rotation2d) {
        let d = forward.hypot(left);
        let s = self.shape_magnitude(d);
        if s == 0.0 {
            (0.0, Rotation2d::ZERO)
        } else {
            (s, Rotation2d::from_xy(forward, left))
        }
    }
}

/// One reading of the driver's sticks, in the robot's axes (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriverInput {
    pub forward: f64,
    pub left: f64,
    pub rotate_ccw: f64,
}

/// The chassis speeds the driver asks for: the translation stick shaped radially and scaled to
/// `max_speed_mps`, rotation shaped and scaled to `max_omega_rad_s`. Non-finite sticks give 0.
/// These are robot-relative unless passed through [`ChassisSpeeds::from_field_relative`].
#[must_use]
pub fn driver_speeds(
    input: DriverInput,
    shaping: &StickShaping,
    max_speed_mps: f64,
    max_omega_rad_s: f64,
) -> ChassisSpeeds {
    let (s, dir) = shaping.shape_translation(input.forward, input.left);
    let v = s * max_speed_mps;
    ChassisSpeeds::new(
        v * dir.cos(),
        v * dir.sin(),
        shaping.shape_axis(input.rotate_ccw) * max_omega_rad_s,
    )
}

/// The seed's field-relative rule: the direction to drive in the robot's frame is the field
/// direction minus the robot's heading (both counter-clockwise here; the seed's clockwise angles
/// give the same formula). Equivalent to [`ChassisSpeeds::from_field_relative`].
#[must_use]
pub fn field_to_robot_direction(field_direction: Rotation2d, heading: Rotation2d) -> Rotation2d {
    field_direction - heading
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // 0 and 1 are exact here
mod tests {
    use super::*;

    /// A stick reading that is not a number (a broken driver, a garbled script) is a centred
    /// stick, never full speed: `f64::min` would turn NaN into 1.
    #[test]
    fn a_non_finite_stick_is_centred() {
        let s = StickShaping::default();
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(s.shape_magnitude(bad), 0.0, "{bad}");
            assert_eq!(s.shape_axis(bad), 0.0, "{bad}");
            assert_eq!(s.shape_translation(bad, 0.3).0, 0.0, "{bad}");
        }
        // At the deadband's edge exactly: still stopped; just past it: moving, but slowly.
        assert_eq!(s.shape_magnitude(s.deadband), 0.0);
        let just = s.shape_magnitude(s.deadband + 1e-6);
        assert!(just > 0.0 && just < 1e-9, "{just}");
        assert_eq!(s.shape_magnitude(1.0), 1.0);
        let half = s.shape_magnitude(0.55);
        assert!(
            (half - 0.25).abs() < 1e-12,
            "halfway past the deadband, squared: {half}"
        );
        // A deadband of the whole stick (no span left): every reading up to full stick is
        // stopped, and an out-of-range one is full stick, never NaN.
        let all = StickShaping {
            deadband: 1.0,
            exponent: 2.0,
        };
        assert_eq!(all.shape_magnitude(1.0), 0.0);
        assert_eq!(all.shape_magnitude(2.0), 1.0, "out of range: full, not NaN");
        assert_eq!(
            s.shape_magnitude(7.0),
            1.0,
            "beyond full stick is full stick"
        );
    }

    /// `stick_for` inverts `shape_magnitude` (the keyboard's slow key asks it for a fraction of
    /// full speed): with the default 10 % deadband and square curve, a quarter of full speed is
    /// the stick halfway past the deadband, 0.55.
    #[test]
    fn stick_for_inverts_the_shaping() {
        let s = StickShaping::default();
        assert!((s.stick_for(0.25) - 0.55).abs() < 1e-12);
        let cube = StickShaping {
            deadband: 0.2,
            exponent: 3.0,
        };
        for out in [0.001, 0.125, 0.5, 0.9] {
            for shaping in [s, cube] {
                let stick = shaping.stick_for(out);
                assert!(stick > shaping.deadband && stick < 1.0, "{out} → {stick}");
                assert!(
                    (shaping.shape_magnitude(stick) - out).abs() < 1e-12,
                    "{out}"
                );
            }
        }
        assert!((cube.stick_for(0.125) - (0.2 + 0.8 * 0.5)).abs() < 1e-12);
        assert_eq!(s.stick_for(1.0), 1.0);
        assert_eq!(s.stick_for(4.0), 1.0, "more than full speed is full stick");
        for none in [0.0, -0.5, f64::NAN, f64::INFINITY] {
            assert_eq!(s.stick_for(none), 0.0, "{none}");
        }
    }

    /// The seed's driver control end to end: speed from the stick's radial distance through the
    /// curve, times the maximum; direction from `atan2` of the raw stick; rotation shaped as an
    /// axis (sign kept), times the maximum turn rate.
    #[test]
    fn driver_speeds_scale_the_shaped_sticks() {
        let s = StickShaping::default();
        let full = DriverInput {
            forward: 1.0,
            left: 0.0,
            rotate_ccw: 1.0,
        };
        assert_eq!(
            driver_speeds(full, &s, 3.6, 8.8),
            ChassisSpeeds::new(3.6, 0.0, 8.8)
        );
        // Halfway past the deadband (0.55 of the stick) at 45° left of forward, turning right
        // just as far: a quarter of each maximum.
        let d = 0.55 / 2.0_f64.sqrt();
        let c = driver_speeds(
            DriverInput {
                forward: d,
                left: d,
                rotate_ccw: -0.55,
            },
            &s,
            3.6,
            8.8,
        );
        let quarter = 0.9 / 2.0_f64.sqrt();
        assert!(
            (c.vx - quarter).abs() < 1e-12 && (c.vy - quarter).abs() < 1e-12,
            "{c:?}"
        );
        assert!((c.omega + 2.2).abs() < 1e-12, "{c:?}");
        assert_eq!(s.shape_axis(-1.0), -1.0);
        assert!((s.shape_axis(0.55) - 0.25).abs() < 1e-12);
    }
}
