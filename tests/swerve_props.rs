//! Property tests for the swerve core (RELIABILITY.md §4.1; issue 2 "Property tests").
//!
//! Invariants: FK∘IK round trip (with and without a centre of rotation); `optimize` never leaves
//! more than 90° to turn and never changes the wheel's velocity vector; the continuous spin
//! target moves at most 90° × ratio per Step-3 cycle; desaturation never exceeds the limit and
//! keeps ratios and signs, negative speeds included (allwpilib #5268); zero input keeps every
//! heading (WPILib `testConserveWheelAngle`); field-relative keeps the speed magnitude;
//! non-finite input never produces a non-finite output.

#![allow(clippy::float_cmp)] // exact values (0, a held reading) are what these tests assert

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use proptest::prelude::*;

use swerve_bringup::swerve::*;

fn module_set() -> impl Strategy<Value = Vec<Translation2d>> {
    prop::collection::vec((-1.0f64..1.0, -1.0f64..1.0), 2..=MAX_MODULES)
        .prop_map(|v| {
            v.into_iter()
                .map(|(x, y)| Translation2d::new(x, y))
                .collect()
        })
        .prop_filter("modules must be spread out", |v: &Vec<Translation2d>| {
            let n = v.len() as f64;
            let c = v.iter().fold(Translation2d::ZERO, |a, p| a + *p) / n;
            v.iter().map(|p| (*p - c).norm()).fold(0.0, f64::max) > 0.05
        })
}

fn speeds() -> impl Strategy<Value = ChassisSpeeds> {
    (-5.0f64..5.0, -5.0f64..5.0, -10.0f64..10.0).prop_map(|(a, b, c)| ChassisSpeeds::new(a, b, c))
}

fn state() -> impl Strategy<Value = SwerveModuleState> {
    (-6.0f64..6.0, -4.0 * PI..4.0 * PI)
        .prop_map(|(v, a)| SwerveModuleState::new(v, Rotation2d::from_radians(a)))
}

fn vec_close(a: Translation2d, b: Translation2d, tol: f64) -> bool {
    (a - b).norm() <= tol
}

proptest! {
    #[test]
    fn fk_of_ik_is_the_identity(modules in module_set(), s in speeds()) {
        let mut k = SwerveKinematics::new(&modules).unwrap();
        let mut states = vec![SwerveModuleState::default(); modules.len()];
        k.to_module_states(s, &mut states);
        let back = k.to_chassis_speeds(&states);
        // A module at ≤ 1e-6 m/s keeps its old heading, so allow that much slop.
        let tol = 1e-6 * (1.0 + s.vx.abs() + s.vy.abs() + s.omega.abs());
        prop_assert!((back.vx - s.vx).abs() < tol, "{back:?} vs {s:?}");
        prop_assert!((back.vy - s.vy).abs() < tol, "{back:?} vs {s:?}");
        prop_assert!((back.omega - s.omega).abs() < tol * 50.0, "{back:?} vs {s:?}");
    }

    #[test]
    fn fk_of_ik_about_a_centre_of_rotation_is_the_equivalent_centre_motion(
        modules in module_set(), s in speeds(), cx in -2.0f64..2.0, cy in -2.0f64..2.0,
    ) {
        let mut k = SwerveKinematics::new(&modules).unwrap();
        let mut states = vec![SwerveModuleState::default(); modules.len()];
        k.to_module_states_about(s, Translation2d::new(cx, cy), &mut states);
        let back = k.to_chassis_speeds(&states);
        let (evx, evy) = (s.vx + s.omega * cy, s.vy - s.omega * cx);
        let tol = 1e-6 * (1.0 + evx.abs() + evy.abs() + s.omega.abs());
        prop_assert!((back.vx - evx).abs() < tol * 10.0);
        prop_assert!((back.vy - evy).abs() < tol * 10.0);
        prop_assert!((back.omega - s.omega).abs() < tol * 50.0);
    }

    #[test]
    fn twist_of_deltas_matches_chassis_speeds_times_dt(
        modules in module_set(), s in speeds(), dt in 0.001f64..0.1,
    ) {
        let mut k = SwerveKinematics::new(&modules).unwrap();
        let mut states = vec![SwerveModuleState::default(); modules.len()];
        k.to_module_states(s, &mut states);
        let deltas: Vec<_> = states.iter()
            .map(|st| SwerveModulePosition::new(st.speed_mps * dt, st.angle)).collect();
        let t = k.to_twist(&deltas);
        let c = k.to_chassis_speeds(&states);
        prop_assert!((t.dx - c.vx * dt).abs() < 1e-9);
        prop_assert!((t.dy - c.vy * dt).abs() < 1e-9);
        prop_assert!((t.dtheta - c.omega * dt).abs() < 1e-9);
    }

    #[test]
    fn optimize_turns_at_most_90_degrees_and_keeps_the_velocity(
        desired in state(), current in -4.0 * PI..4.0 * PI,
    ) {
        let current = Rotation2d::from_radians(current);
        let o = optimize(desired, current);
        prop_assert!((o.angle - current).degrees().abs() <= 90.0 + 1e-9);
        prop_assert!(vec_close(o.velocity(), desired.velocity(), 1e-9));
        prop_assert!((o.speed_mps.abs() - desired.speed_mps.abs()).abs() < 1e-12);
        // Idempotent.
        let again = optimize(o, current);
        prop_assert!(again.approx_eq(o));
    }

    #[test]
    fn cosine_scale_never_raises_the_speed(desired in state(), current in -PI..PI) {
        let s = cosine_scale(desired, Rotation2d::from_radians(current));
        prop_assert!(s.speed_mps.abs() <= desired.speed_mps.abs() + 1e-12);
        prop_assert!(s.angle.approx_eq(desired.angle));
    }

    /// Step 3 (SmallestAngleReversible) over random command sequences: every cycle turns at
    /// most 90° (so the motor target moves at most ratio/4 rotations), the commanded wheel
    /// velocity is the requested one, and the continuous motor target always corresponds to
    /// the module angle.
    #[test]
    fn step3_spin_target_moves_at_most_90_degrees_times_ratio(
        ratio in prop_oneof![Just(MK4_STEER_RATIO), Just(MK2_STEER_RATIO), 1.0f64..30.0],
        start in -PI..PI,
        motor0 in -100.0f64..100.0,
        cmds in prop::collection::vec((-5.0f64..5.0, -20.0f64..20.0), 1..60),
    ) {
        let mut spin = SpinControl::seeded(ratio, start, motor0);
        let mut last_motor = motor0;
        for (v, a) in cmds {
            let c = spin.command(v, a, SpinMode::SmallestAngleReversible);
            let step = c.spin_motor_rotations - last_motor;
            prop_assert!(step.abs() <= ratio / 4.0 + 1e-9, "stepped {step} rotations");
            prop_assert!(c.turn_rad.abs() <= FRAC_PI_2 + 1e-12);
            if v.abs() >= HEADING_HOLD_SPEED {
                let want = Translation2d::from_polar(v, Rotation2d::from_radians(a));
                prop_assert!(vec_close(c.state().velocity(), want, 1e-9));
            }
            // Motor target ≡ module angle (mod 2π), counted from the seeded start.
            let implied = start + (c.spin_motor_rotations - motor0) / ratio * TAU;
            prop_assert!(Rotation2d::from_radians(implied).approx_eq(c.module_angle)
                || (Rotation2d::from_radians(implied) - c.module_angle).radians().abs() < 1e-9);
            last_motor = c.spin_motor_rotations;
        }
    }

    #[test]
    fn step2_turns_at_most_180_degrees_and_never_reverses(
        start in -PI..PI,
        cmds in prop::collection::vec((0.0f64..5.0, -20.0f64..20.0), 1..40),
    ) {
        let mut spin = SpinControl::seeded(MK4_STEER_RATIO, start, 0.0);
        for (v, a) in cmds {
            let c = spin.command(v, a, SpinMode::SmallestAngle);
            prop_assert!(c.turn_rad.abs() <= PI + 1e-12);
            prop_assert!(c.drive_speed_mps >= 0.0);
        }
    }

    #[test]
    fn spin_control_never_outputs_non_finite(
        v in prop::num::f64::ANY, a in prop::num::f64::ANY,
        mode in prop_oneof![Just(SpinMode::Naive), Just(SpinMode::SmallestAngle),
                            Just(SpinMode::SmallestAngleReversible)],
    ) {
        let mut spin = SpinControl::seeded(MK4_STEER_RATIO, 0.3, 2.0);
        let c = spin.command(v, a, mode);
        prop_assert!(c.drive_speed_mps.is_finite());
        prop_assert!(c.spin_motor_rotations.is_finite());
        prop_assert!(c.module_angle.is_finite());
    }

    #[test]
    fn desaturate_never_exceeds_the_limit_and_keeps_ratios_and_signs(
        speeds in prop::collection::vec(-20.0f64..20.0, 2..=8), max in 0.1f64..10.0,
    ) {
        let mut states: Vec<_> = speeds.iter()
            .map(|&v| SwerveModuleState::from_degrees(v, 10.0)).collect();
        let before = states.clone();
        let scale = desaturate(&mut states, max);
        let real_max = speeds.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        prop_assert!(scale <= 1.0);
        for (a, b) in states.iter().zip(&before) {
            prop_assert!(a.speed_mps.abs() <= max * (1.0 + 1e-12));
            // Same sign (allwpilib #5268: negative speeds too) and same ratio.
            prop_assert!(a.speed_mps * b.speed_mps >= 0.0);
            prop_assert!((a.speed_mps - b.speed_mps * scale).abs() <= 1e-12 * (1.0 + b.speed_mps.abs()));
            prop_assert!(a.angle.approx_eq(b.angle));
        }
        if real_max <= max {
            prop_assert_eq!(&states, &before);
        }
    }

    #[test]
    fn desaturate_smooth_respects_the_limit_when_the_command_is_attainable(
        modules in module_set(), frac in 0.0f64..1.0, dir in -PI..PI, wfrac in -1.0f64..1.0,
        max_module in 1.0f64..6.0,
    ) {
        let mut k = SwerveKinematics::new(&modules).unwrap();
        let radius = drivebase_radius(&modules);
        let max_t = max_module;
        let max_r = max_module / radius;
        let desired = ChassisSpeeds::new(frac * max_t * dir.cos(), frac * max_t * dir.sin(), wfrac * max_r);
        let mut states = vec![SwerveModuleState::default(); modules.len()];
        k.to_module_states(desired, &mut states);
        let before = states.clone();
        let scale = desaturate_smooth(&mut states, desired, max_module, max_t, max_r);
        prop_assert!((0.0..=1.0).contains(&scale));
        for (a, b) in states.iter().zip(&before) {
            prop_assert!(a.speed_mps.abs() <= max_module * (1.0 + 1e-12));
            prop_assert!(a.speed_mps * b.speed_mps >= 0.0);
            prop_assert!((a.speed_mps - b.speed_mps * scale).abs() <= 1e-12 * (1.0 + b.speed_mps.abs()));
        }
    }

    #[test]
    fn desaturate_smooth_keeps_signs_of_negative_speeds(
        speeds in prop::collection::vec(-20.0f64..20.0, 4), max in 0.5f64..10.0,
        desired in speeds(),
    ) {
        let mut states: Vec<_> = speeds.iter()
            .map(|&v| SwerveModuleState::from_degrees(v, 0.0)).collect();
        let scale = desaturate_smooth(&mut states, desired, max, max, max);
        for (a, &b) in states.iter().zip(&speeds) {
            prop_assert!(a.speed_mps * b >= 0.0);
            prop_assert!((a.speed_mps - b * scale).abs() <= 1e-12 * (1.0 + b.abs()));
        }
    }

    #[test]
    fn zero_input_keeps_every_heading(modules in module_set(), s in speeds(), cx in -1.0f64..1.0) {
        let mut k = SwerveKinematics::new(&modules).unwrap();
        let mut states = vec![SwerveModuleState::default(); modules.len()];
        k.to_module_states_about(s, Translation2d::new(cx, 0.0), &mut states);
        // Each module's angle, independently: the direction of v + ω × (p − cor), or the
        // remembered heading (forward, for fresh kinematics) when the module barely moves.
        for (st, p) in states.iter().zip(&modules) {
            let (x, y) = (s.vx - s.omega * p.y, s.vy + s.omega * (p.x - cx));
            let want = if x.hypot(y) > HEADING_HOLD_SPEED {
                Rotation2d::from_radians(y.atan2(x))
            } else {
                Rotation2d::ZERO
            };
            prop_assert!(st.angle.approx_eq(want), "{:?} vs {:?}", st.angle, want);
        }
        let mut zero = vec![SwerveModuleState::default(); modules.len()];
        k.to_module_states(ChassisSpeeds::ZERO, &mut zero);
        for (z, before) in zero.iter().zip(&states) {
            prop_assert_eq!(z.speed_mps, 0.0);
            prop_assert!(z.angle.approx_eq(before.angle));
        }
        // And SpinControl given those zero states moves nothing.
        let mut spin = SpinControl::seeded(MK4_STEER_RATIO, states[0].angle.radians(), 3.0);
        let c = spin.command_state(zero[0], SpinMode::SmallestAngleReversible);
        prop_assert_eq!(c.spin_motor_rotations, 3.0);
        prop_assert_eq!(c.drive_speed_mps, 0.0);
    }

    #[test]
    fn non_finite_chassis_speeds_are_a_zero_command(
        modules in module_set(), s in speeds(),
        bad in prop_oneof![Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY)],
        which in 0usize..3,
    ) {
        let mut k = SwerveKinematics::new(&modules).unwrap();
        let mut states = vec![SwerveModuleState::default(); modules.len()];
        k.to_module_states(s, &mut states);
        let mut b = s;
        match which { 0 => b.vx = bad, 1 => b.vy = bad, _ => b.omega = bad }
        let mut out = vec![SwerveModuleState::default(); modules.len()];
        k.to_module_states(b, &mut out);
        for (o, before) in out.iter().zip(&states) {
            prop_assert_eq!(o.speed_mps, 0.0);
            prop_assert!(o.angle.approx_eq(before.angle));
        }
    }

    #[test]
    fn field_relative_keeps_speed_magnitude_and_omega(s in speeds(), h in -10.0f64..10.0) {
        let r = Rotation2d::from_radians(h);
        let robot = s.from_field_relative(r);
        prop_assert!((robot.translation_speed() - s.translation_speed()).abs() < 1e-12);
        prop_assert_eq!(robot.omega, s.omega);
        let back = robot.to_field_relative(r);
        prop_assert!((back.vx - s.vx).abs() < 1e-12 && (back.vy - s.vy).abs() < 1e-12);
    }

    #[test]
    fn pose_exp_inverts_log(
        x in -10.0f64..10.0, y in -10.0f64..10.0, th in -3.1f64..3.1,
        x2 in -10.0f64..10.0, y2 in -10.0f64..10.0, th2 in -3.1f64..3.1,
    ) {
        let a = Pose2d::from_xy_radians(x, y, th);
        let b = Pose2d::from_xy_radians(x2, y2, th2);
        let t = a.log(b);
        let back = a.exp(t);
        // WPILib's log evaluates `cos dθ − 1` directly (SWERVE.md §2.5) and switches to its
        // Taylor form only below 1e-9, so just above that, cancellation costs up to
        // ~2.2e-16 / 1e-9 ≈ 2e-7 relative error (proptest found dθ ≈ 8e-4 losing 2e-9 over
        // 5 m; see proptest-regressions). We keep WPILib's formula exactly and bound the error.
        let tol = 5e-7 * (1.0 + a.translation.distance(b.translation));
        prop_assert!((back.x() - b.x()).abs() < tol && (back.y() - b.y()).abs() < tol,
            "{back:?} vs {b:?}");
        prop_assert!(back.rotation.approx_eq(b.rotation));
    }

    #[test]
    fn discretized_speeds_reach_the_uncoupled_pose_in_dt(s in speeds(), dt in 0.005f64..0.5) {
        let d = s.discretize(dt);
        let p = Pose2d::ZERO.exp(d.to_twist(dt));
        // WPILib's exp/log evaluate `1 − cos dθ` directly: for tiny ω·dt the cancellation costs
        // up to ~3e-7 of the distance (see pose_exp_inverts_log). WPILib's formula, kept.
        let tol = 5e-7 * (1.0 + s.translation_speed() * dt);
        prop_assert!((p.x() - s.vx * dt).abs() < tol, "{p:?} vs {s:?}·{dt}");
        prop_assert!((p.y() - s.vy * dt).abs() < tol, "{p:?} vs {s:?}·{dt}");
        prop_assert!(p.rotation.approx_eq(Rotation2d::from_radians(s.omega * dt)));
    }

    #[test]
    fn driver_speeds_stay_within_limits(
        f in -1.5f64..1.5, l in -1.5f64..1.5, r in -1.5f64..1.5,
        db in 0.0f64..0.3, e in 1.0f64..3.0,
    ) {
        let shaping = StickShaping { deadband: db, exponent: e };
        let s = driver_speeds(DriverInput { forward: f, left: l, rotate_ccw: r }, &shaping, 4.0, 9.0);
        prop_assert!(s.translation_speed() <= 4.0 + 1e-12);
        prop_assert!(s.omega.abs() <= 9.0 + 1e-12);
        if f.hypot(l) <= db { prop_assert_eq!(s.translation_speed(), 0.0); }
        else if s.translation_speed() > 0.0 {
            // Direction is the raw stick's (atan2 directly: the speed can be far below 1e-6
            // just outside the deadband, where Rotation2d::from_xy would report 0).
            let d = s.vy.atan2(s.vx) - l.atan2(f);
            prop_assert!(d.sin().abs() < 1e-9 && d.cos() > 0.0, "{s:?} vs stick ({f}, {l})");
        }
    }

    #[test]
    fn wpilib_odometry_of_a_constant_twist_matches_the_pose_exponential(
        s in speeds(), steps in 1usize..50, dt in 0.005f64..0.05,
    ) {
        let mods = rectangle_modules(0.6, 0.5);
        let mut k = SwerveKinematics::new(&mods).unwrap();
        let states = k.module_states::<4>(s, Translation2d::ZERO);
        let mut positions = [SwerveModulePosition::default(); 4];
        for (p, st) in positions.iter_mut().zip(&states) { p.angle = st.angle; }
        let mut o = SwerveOdometry::new(&k, Rotation2d::ZERO, &positions, Pose2d::ZERO);
        let mut expected = Pose2d::ZERO;
        let mut gyro = 0.0;
        for _ in 0..steps {
            for (p, st) in positions.iter_mut().zip(&states) { p.distance_m += st.speed_mps * dt; }
            gyro += s.omega * dt;
            expected = expected.exp(s.to_twist(dt));
            o.update(Rotation2d::from_radians(gyro), &positions);
        }
        let p = o.pose();
        let tol = 1e-6 * (1.0 + expected.translation.norm());
        prop_assert!((p.x() - expected.x()).abs() < tol && (p.y() - expected.y()).abs() < tol,
            "{p:?} vs {expected:?}");
        prop_assert!(p.rotation.approx_eq(expected.rotation) ||
            (p.rotation - expected.rotation).radians().abs() < 1e-9);
    }
}
