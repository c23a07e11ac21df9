//! The simulated CTRE robot's helpers shared by `tests/sim_talonfx.rs` (the project's models)
//! and `tests/ctre_sim_robot.rs` (CTRE's simulated devices): one procedure, two backends.

use std::time::Duration;

use swerve_bringup::can::Bus;
use swerve_bringup::devices::ctre_phoenix::talonfx::{
    Control, FeedbackSource, Slot0, TalonFxBackend, TalonFxConfig,
};
use swerve_bringup::sim::{Corner, InProcessSim};

const MS: Duration = Duration::from_millis(1);

/// The true angle of the module at `c`, degrees, counter-clockwise from forward.
pub fn angle_deg(s: &InProcessSim, c: Corner) -> f64 {
    let t = s.sim.truth();
    t.modules
        .iter()
        .find(|m| m.corner == c)
        .unwrap()
        .angle_rad
        .to_degrees()
}

/// `d` degrees wrapped to [−180, 180).
pub fn wrap(d: f64) -> f64 {
    (d + 180.0).rem_euclid(360.0) - 180.0
}

/// An `MK4i` spin Talon closing its loop on the corner's CANcoder (remote feedback, no Pro):
/// `Inverted` must make a positive output turn the module counter-clockwise (the motor is upside
/// down), and positions are module rotations. Drives `t` on `s` for `steps` 10 ms periods; how far the
/// front-left module turned, degrees, and where the Talon says it is against where it started.
pub fn remote_cancoder_turn(
    s: &mut InProcessSim,
    t: &mut dyn TalonFxBackend,
    steps: usize,
) -> (f64, f64) {
    let cfg = TalonFxConfig {
        clockwise_positive: true,
        brake: true,
        feedback: FeedbackSource::RemoteCancoder { id: 11 },
        rotor_to_sensor_ratio: 150.0 / 7.0,
        slot0: Slot0 {
            kp: 30.0,
            kd: 0.5,
            ..Slot0::default()
        },
        ..TalonFxConfig::default()
    };
    t.apply_config(2, &cfg).unwrap();
    let before = angle_deg(s, Corner::FrontLeft);
    let start = t.status(2).unwrap().position_rot;
    let mut st = t.status(2).unwrap();
    for _ in 0..steps {
        t.feed_enable(MS * 100).unwrap();
        t.set_control(
            2,
            Control::PositionVoltage {
                position_rot: start + 0.1,
                velocity_rps: 0.0,
                feedforward_v: 0.0,
            },
        )
        .unwrap();
        st = t.status(2).unwrap();
        let next = s.bus.now() + MS * 10;
        while s.bus.now() < next {
            let _ = s.bus.recv(next.saturating_sub(s.bus.now())).unwrap();
        }
    }
    (
        wrap(angle_deg(s, Corner::FrontLeft) - before),
        st.position_rot - start,
    )
}
