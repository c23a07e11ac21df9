//! CTRE Talon FX (the motor controller inside a Kraken X60 or a Falcon 500) through a backend,
//! like the CANcoders and the Pigeon 2: CTRE's Phoenix 6 runtime
//! ([`super::phoenix::PhoenixBackend`]) for a real one or CTRE's simulated one.
//!
//! Facts (`../shared/reference/TALONFX.md`, from CTRE's `phoenix6` Python package, checked
//! against the installed 26.3.0):
//! * configurations are built with CTRE's serialisers (`c_ctre_phoenix6_serialize_*`) and sent
//!   with `c_ctre_phoenix6_set_configs`; the SPNs are in [`super::phoenix`]'s `spn` table (§1(a));
//! * controls are typed C functions, one per request (§1(b)); this module offers
//!   `DutyCycleOut`, `VoltageOut`, `PositionVoltage`, `VelocityVoltage` and `NeutralOut`, none of
//!   which needs Phoenix Pro. FOC is never asked for (an unlicensed Talon would fall back
//!   anyway), so a licensed and an unlicensed Talon behave the same;
//! * positions are mechanism rotations and velocities mechanism rotations per second, after
//!   `SensorToMechanismRatio` and `RotorToSensorRatio` (§1(b));
//! * outside FRC a Talon drives only while the process feeds the enable
//!   (`c_ctre_phoenix6_unmanaged_feed_enable(timeout_ms)`, §2). [`TalonFxBackend::feed_enable`]
//!   is that primitive, nothing more: who feeds it, and how often, is the control loop's
//!   business (the guide: enable signals come only from the control loop);
//! * a Talon that has seen a roboRIO is **FRC-locked**: it needs the Driver Station's enable
//!   and ignores the non-FRC one until a factory default in Tuner X (which wipes its
//!   configuration) clears it (§2). [`TalonFxBackend::frc_lock`] reads what is readable.

use std::fmt;
use std::time::Duration;

use super::{CtreError, FirmwareVersion};

/// What the position and velocity loops measure (`Feedback.FeedbackSensorSource`, SPN 1920, and
/// `FeedbackRemoteSensorID`, SPN 1921).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum FeedbackSource {
    /// The motor's own rotor sensor (CTRE value 0).
    Rotor,
    /// CANcoder `id` read over CAN (value 1; no Pro license needed).
    RemoteCancoder { id: u8 },
    /// CANcoder `id` fused with the rotor (value 5; Pro only: an unlicensed Talon falls back to
    /// the remote CANcoder and raises `UsingFusedCANcoderWhileUnlicensed`).
    FusedCancoder { id: u8 },
}

impl FeedbackSource {
    /// CTRE's `FeedbackSensorSourceValue` and the remote sensor ID (0 for the rotor).
    #[must_use]
    pub fn to_ctre(self) -> (i32, u8) {
        match self {
            Self::Rotor => (0, 0),
            Self::RemoteCancoder { id } => (1, id),
            Self::FusedCancoder { id } => (5, id),
        }
    }

    /// The source CTRE reports, if it is one this module knows.
    #[must_use]
    pub fn from_ctre(source: i32, id: i32) -> Option<Self> {
        let id = u8::try_from(id).ok()?;
        match source {
            0 => Some(Self::Rotor),
            1 => Some(Self::RemoteCancoder { id }),
            5 => Some(Self::FusedCancoder { id }),
            _ => None,
        }
    }
}

/// Slot 0 gains, in Phoenix 6 units: volts per mechanism rotation of error (`kp`), per
/// rotation × second (`ki`), per rotation per second (`kd`); `ks` volts, `kv` volts per
/// rotation per second, `ka` volts per rotation per second² (SPNs 1877–1882).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Slot0 {
    pub kp: f64,
    pub ki: f64,
    pub kd: f64,
    pub ks: f64,
    pub kv: f64,
    pub ka: f64,
}

/// The part of a Talon FX's configuration this tool owns. Everything else is left as it is on
/// the device (the configuration is applied as config groups, not as a whole: TALONFX.md §1(a)).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TalonFxConfig {
    /// `MotorOutput.Inverted`: false = counter-clockwise positive, true = clockwise positive,
    /// seen from the front of the motor (SPN 1901).
    pub clockwise_positive: bool,
    /// `MotorOutput.NeutralMode`: brake (true) or coast (SPN 1904).
    pub brake: bool,
    pub slot0: Slot0,
    /// Stator current limit, A; `None`: disabled (SPNs 1906, 1907).
    pub stator_current_limit_a: Option<f64>,
    /// Supply current limit, A; `None`: disabled (SPNs 1908, 1909).
    pub supply_current_limit_a: Option<f64>,
    /// `Voltage.PeakForwardVoltage`; the reverse peak is its negative (SPNs 1912, 1913).
    pub peak_voltage_v: f64,
    pub feedback: FeedbackSource,
    /// Sensor rotations per mechanism rotation (SPN 1918).
    pub sensor_to_mechanism_ratio: f64,
    /// Rotor rotations per sensor rotation, for a remote or fused sensor (SPN 1919).
    pub rotor_to_sensor_ratio: f64,
    /// `ClosedLoopGeneral.ContinuousWrap` (SPN 1985).
    pub continuous_wrap: bool,
}

impl Default for TalonFxConfig {
    /// Phoenix 6's factory values (26.x `config_groups.py`): counter-clockwise positive, coast,
    /// gains 0, stator 120 A and supply 70 A limits enabled, peak ±16 V, rotor sensor, ratios 1,
    /// no continuous wrap.
    fn default() -> Self {
        Self {
            clockwise_positive: false,
            brake: false,
            slot0: Slot0::default(),
            stator_current_limit_a: Some(120.0),
            supply_current_limit_a: Some(70.0),
            peak_voltage_v: 16.0,
            feedback: FeedbackSource::Rotor,
            sensor_to_mechanism_ratio: 1.0,
            rotor_to_sensor_ratio: 1.0,
            continuous_wrap: false,
        }
    }
}

impl TalonFxConfig {
    /// Checks the values against CTRE's documented ranges before anything is written (ratios
    /// −1000..1000 and non-zero; current limits 0..800 A; peak voltage −16..16 V; gains finite and
    /// not negative).
    pub fn validate(&self) -> Result<(), CtreError> {
        let bad = |what: &str, v: f64| {
            Err(CtreError::InvalidConfig(format!(
                "Talon FX {what} = {v} is outside CTRE's accepted range"
            )))
        };
        let s = &self.slot0;
        for (what, v) in [
            ("kP", s.kp),
            ("kI", s.ki),
            ("kD", s.kd),
            ("kS", s.ks),
            ("kV", s.kv),
            ("kA", s.ka),
        ] {
            if !v.is_finite() || !(0.0..=3.4e38).contains(&v) {
                return bad(what, v);
            }
        }
        for (what, v) in [
            ("SensorToMechanismRatio", self.sensor_to_mechanism_ratio),
            ("RotorToSensorRatio", self.rotor_to_sensor_ratio),
        ] {
            if !v.is_finite() || v == 0.0 || v.abs() > 1000.0 {
                return bad(what, v);
            }
        }
        for (what, v) in [
            ("StatorCurrentLimit", self.stator_current_limit_a),
            ("SupplyCurrentLimit", self.supply_current_limit_a),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && (0.0..=800.0).contains(&v))
            {
                return bad(what, v);
            }
        }
        if !(self.peak_voltage_v.is_finite() && (0.0..=16.0).contains(&self.peak_voltage_v)) {
            return bad("PeakForwardVoltage", self.peak_voltage_v);
        }
        if let FeedbackSource::RemoteCancoder { id } | FeedbackSource::FusedCancoder { id } =
            self.feedback
        {
            super::check_id(id)?;
        }
        Ok(())
    }

    /// The settings where `read` (what the device holds) differs from `self` (what was wanted),
    /// comparing numbers to the device's storage: CTRE keeps some configs in fixed point (the
    /// simulated Talon reads kS 0.1 back as 0.099609375, 1/256 steps), so a value agrees within
    /// 1/256 or 0.5 %. Empty when they agree.
    #[must_use]
    pub fn differences(&self, read: &Self) -> Vec<String> {
        let close =
            |a: f64, b: f64| (a - b).abs() <= (5e-3 * a.abs().max(b.abs())).max(1.0 / 256.0);
        let mut out = Vec::new();
        let mut num = |name: &str, a: f64, b: f64| {
            if !close(a, b) {
                out.push(format!("{name}: wanted {a}, holds {b}"));
            }
        };
        let (w, r) = (&self.slot0, &read.slot0);
        num("kP", w.kp, r.kp);
        num("kI", w.ki, r.ki);
        num("kD", w.kd, r.kd);
        num("kS", w.ks, r.ks);
        num("kV", w.kv, r.kv);
        num("kA", w.ka, r.ka);
        num(
            "SensorToMechanismRatio",
            self.sensor_to_mechanism_ratio,
            read.sensor_to_mechanism_ratio,
        );
        num(
            "RotorToSensorRatio",
            self.rotor_to_sensor_ratio,
            read.rotor_to_sensor_ratio,
        );
        num(
            "PeakForwardVoltage",
            self.peak_voltage_v,
            read.peak_voltage_v,
        );
        let limit = |a: Option<f64>, b: Option<f64>| match (a, b) {
            (Some(a), Some(b)) => close(a, b),
            (None, None) => true,
            _ => false,
        };
        if !limit(self.stator_current_limit_a, read.stator_current_limit_a) {
            out.push(format!(
                "StatorCurrentLimit: wanted {:?}, holds {:?}",
                self.stator_current_limit_a, read.stator_current_limit_a
            ));
        }
        if !limit(self.supply_current_limit_a, read.supply_current_limit_a) {
            out.push(format!(
                "SupplyCurrentLimit: wanted {:?}, holds {:?}",
                self.supply_current_limit_a, read.supply_current_limit_a
            ));
        }
        if self.clockwise_positive != read.clockwise_positive {
            out.push(format!(
                "Inverted: wanted clockwise positive = {}, holds {}",
                self.clockwise_positive, read.clockwise_positive
            ));
        }
        if self.brake != read.brake {
            out.push(format!(
                "NeutralMode: wanted brake = {}, holds {}",
                self.brake, read.brake
            ));
        }
        if self.feedback != read.feedback {
            out.push(format!(
                "FeedbackSensorSource: wanted {:?}, holds {:?}",
                self.feedback, read.feedback
            ));
        }
        if self.continuous_wrap != read.continuous_wrap {
            out.push(format!(
                "ContinuousWrap: wanted {}, holds {}",
                self.continuous_wrap, read.continuous_wrap
            ));
        }
        out
    }
}

/// A control request (TALONFX.md §1(b)). Positions in mechanism rotations, velocities in
/// mechanism rotations per second, voltages in volts, duty cycle in −1..1.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Control {
    /// `DutyCycleOut`: a fraction of the supply voltage.
    DutyCycle { output: f64 },
    /// `VoltageOut`: volts, whatever the battery (up to what it can give).
    Voltage { volts: f64 },
    /// `PositionVoltage` on slot 0: the position loop, output in volts, plus a velocity target
    /// and an added feedforward.
    PositionVoltage {
        position_rot: f64,
        velocity_rps: f64,
        feedforward_v: f64,
    },
    /// `VelocityVoltage` on slot 0.
    VelocityVoltage {
        velocity_rps: f64,
        acceleration_rps2: f64,
        feedforward_v: f64,
    },
    /// `NeutralOut`: the neutral mode (brake or coast) with no output.
    Neutral,
}

impl Control {
    /// Checks the request's numbers (finite; duty cycle within −1..1, volts within ±16).
    pub fn validate(&self) -> Result<(), CtreError> {
        let ok = match *self {
            Self::DutyCycle { output } => output.is_finite() && output.abs() <= 1.0,
            Self::Voltage { volts } => volts.is_finite() && volts.abs() <= 16.0,
            Self::PositionVoltage {
                position_rot,
                velocity_rps,
                feedforward_v,
            } => {
                position_rot.is_finite()
                    && velocity_rps.is_finite()
                    && feedforward_v.is_finite()
                    && feedforward_v.abs() <= 16.0
            }
            Self::VelocityVoltage {
                velocity_rps,
                acceleration_rps2,
                feedforward_v,
            } => {
                velocity_rps.is_finite()
                    && acceleration_rps2.is_finite()
                    && feedforward_v.is_finite()
                    && feedforward_v.abs() <= 16.0
            }
            Self::Neutral => true,
        };
        if ok {
            Ok(())
        } else {
            Err(CtreError::InvalidConfig(format!(
                "Talon FX control request out of range: {self:?}"
            )))
        }
    }
}

/// One reading of a Talon FX's status signals (TALONFX.md §1(c)).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TalonFxStatus {
    /// Mechanism rotations (`Position`, SPN 1790).
    pub position_rot: f64,
    /// Mechanism rotations per second (`Velocity`, SPN 1789).
    pub velocity_rps: f64,
    /// Volts applied to the motor (`MotorVoltage`, SPN 1772).
    pub motor_voltage_v: f64,
    /// `SupplyCurrent`, A (SPN 1780).
    pub supply_current_a: f64,
    /// `StatorCurrent`, A (SPN 1779).
    pub stator_current_a: f64,
    /// `SupplyVoltage`, V (SPN 1781).
    pub supply_voltage_v: f64,
    /// `DeviceTemp`, °C (SPN 1782).
    pub device_temp_c: f64,
    /// `DeviceEnable` (SPN 1808): whether the Talon's output is enabled now.
    pub device_enabled: bool,
    /// `RobotEnable` (SPN 1807): whether the Talon sees the robot (or non-FRC) enable.
    pub robot_enabled: bool,
    /// `ControlMode` (SPN 1799), CTRE's `ControlModeValue` number.
    pub control_mode: i32,
    /// When the position was received, on the backend's clock.
    pub timestamp: Duration,
}

/// The Talon FX's fault flags, by CTRE's names (`Fault_*` / `StickyFault_*` signals).
#[derive(Debug, Clone, PartialEq, Eq, Default, serde::Serialize)]
pub struct TalonFxFaults {
    pub active: Vec<&'static str>,
    pub sticky: Vec<&'static str>,
}

/// Each fault: CTRE's name, its signal and its sticky signal (`spns/spn_value.py`, 26.3.0;
/// sticky = active + 1).
pub const FAULTS: [(&str, u32, u32); 14] = [
    ("Hardware", 10001, 10002),
    ("DeviceTemp", 10007, 10008),
    ("Undervoltage", 10010, 10011),
    ("BootDuringEnable", 10013, 10014),
    ("UnlicensedFeatureInUse", 10016, 10017),
    ("BridgeBrownout", 10049, 10050),
    ("RemoteSensorReset", 10052, 10053),
    ("MissingRemoteSensor", 10085, 10086),
    ("StatorCurrLimit", 10091, 10092),
    ("SupplyCurrLimit", 10094, 10095),
    ("UsingFusedCANcoderWhileUnlicensed", 10097, 10098),
    ("BridgeShort", 10103, 10104),
    ("HallSensorMissing", 10106, 10107),
    ("MotorTempSensorTooHot", 10115, 10116),
];

/// What can be told about a Talon's FRC lock.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "state", content = "detail", rename_all = "kebab-case")]
pub enum FrcLock {
    /// The device says it is FRC-locked (`FrcLock` SPN 830 = 1): it will not drive without a
    /// Driver Station's enable until it is factory-defaulted in Tuner X.
    Locked,
    /// The device says it is not locked.
    Unlocked,
    /// The lock signal could not be read (the Python API has no getter for it; whether a Talon
    /// publishes it is unverified, TALONFX.md "Open"). The fallback is behavioural: feed the
    /// enable and see whether `DeviceEnable` follows.
    Unknown(String),
}

impl FrcLock {
    /// The fix to show the user for a locked Talon.
    pub const FIX: &'static str = "factory-default the Talon FX in Phoenix Tuner X to clear the FRC lock \
         (this also wipes its configuration; `swerve configure` writes it again). The lock comes \
         back the next time the device sees a roboRIO.";
}

impl fmt::Display for FrcLock {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Locked => write!(f, "FRC-locked"),
            Self::Unlocked => write!(f, "not FRC-locked"),
            Self::Unknown(why) => write!(f, "FRC lock unknown ({why})"),
        }
    }
}

/// A Talon FX backend, addressed by CAN device ID (0..=62) on the backend's bus. The contract of
/// [`super::CancoderBackend`] holds: calls block at most for the backend's timeout and say
/// [`CtreError::NotResponding`] rather than hang. Nothing here makes a motor move by itself: a
/// control request drives only while the enable is fed ([`Self::feed_enable`]).
pub trait TalonFxBackend: Send {
    /// A short name for messages.
    fn name(&self) -> &str;

    /// The backend's clock, the one [`TalonFxStatus::timestamp`] is on.
    fn now(&self) -> Duration;

    /// Validates `config`, writes it, reads it back and fails with
    /// [`CtreError::VerifyFailed`] if the device holds anything else.
    fn apply_config(&mut self, id: u8, config: &TalonFxConfig) -> Result<(), CtreError>;

    /// The device's current values of the settings [`TalonFxConfig`] covers.
    fn read_config(&mut self, id: u8) -> Result<TalonFxConfig, CtreError>;

    /// Sends a control request (the runtime repeats it at 100 Hz, CTRE's default, until the
    /// next one).
    fn set_control(&mut self, id: u8, control: Control) -> Result<(), CtreError>;

    /// Sets the mechanism position the device reports (`set_position`, SPN 992).
    fn set_position(&mut self, id: u8, position_rot: f64) -> Result<(), CtreError>;

    /// The latest status signals (the first read of a device waits for them).
    fn status(&mut self, id: u8) -> Result<TalonFxStatus, CtreError>;

    /// Active and sticky faults.
    fn faults(&mut self, id: u8) -> Result<TalonFxFaults, CtreError>;

    /// The firmware version.
    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError>;

    /// The FRC lock, as far as it can be read.
    fn frc_lock(&mut self, id: u8) -> FrcLock;

    /// Feeds the non-FRC enable of every Phoenix 6 device of this process for `timeout`
    /// (rounded down to milliseconds); `Duration::ZERO` disables them at once. A primitive: only
    /// a control loop may call it (the guide's safety rules).
    fn feed_enable(&mut self, timeout: Duration) -> Result<(), CtreError>;

    /// Whether the runtime's non-FRC enable is on now (`unmanaged_get_enable_state`).
    fn enable_fed(&self) -> bool;
}

/// Inputs and outputs of a simulated Talon FX (CTRE's `TalonFXSimState`, TALONFX.md §3). Every
/// value is in the rotor's own terms as the device sees it, counter-clockwise positive: a
/// mechanism mounted clockwise-positive is negated by the caller (CTRE's `Orientation` lives in
/// its Python wrapper, not in the device).
pub trait TalonFxSimInputs {
    /// `SupplyVoltage`, volts (CTRE promotes anything below 4 V to 4 V).
    fn set_supply_voltage(&mut self, id: u8, volts: f64) -> Result<(), CtreError>;

    /// `RawRotorPosition`, rotor rotations, continuous (the device integrates changes, so a
    /// `set_position` keeps working). Returns once the device has reported twice since.
    fn set_raw_rotor_position(&mut self, id: u8, rotations: f64) -> Result<(), CtreError>;

    /// `RotorVelocity`, rotor rotations per second.
    fn set_rotor_velocity(&mut self, id: u8, rps: f64) -> Result<(), CtreError>;

    /// `RawRotorPosition` and `RotorVelocity` together, **without waiting** for the device to
    /// report them: as a motor turns under a real Talon, the next status frame carries it. (The
    /// default is the waiting setters; a backend whose setters wait overrides it.)
    fn feed_rotor(&mut self, id: u8, rotations: f64, rps: f64) -> Result<(), CtreError> {
        self.set_rotor_velocity(id, rps)?;
        self.set_raw_rotor_position(id, rotations)
    }

    /// `MotorVoltage`: the volts the simulated bridge applies now (what a physics model turns
    /// into motion).
    fn sim_motor_voltage(&mut self, id: u8) -> Result<f64, CtreError>;
}
