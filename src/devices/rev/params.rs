//! SPARK configuration parameters (firmware 25+), with IDs, types and access modes from REV's
//! `REV-Specs/parameters/SparkParameters-v0.1.2.md` (checked by the conformance test).
//!
//! Only the parameters this tool reads or writes are listed; any other ID still travels as a
//! raw `u8` in [`super::SparkMessage::ParameterWrite`] and friends.

use std::fmt;

/// A parameter's wire type, as `GET_PARAMETER_TYPES` and `PARAMETER_WRITE_RESPONSE` report it
/// (REV-Specs: "0: Unused, 1: Int, 2: Uint, 3: Float, 4: Boolean").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParameterType {
    Unused = 0,
    Int = 1,
    Uint = 2,
    Float = 3,
    Bool = 4,
}

impl ParameterType {
    /// The type for a wire code, or `None` for a code REV does not define.
    #[must_use]
    pub const fn from_code(code: u8) -> Option<Self> {
        Some(match code {
            0 => Self::Unused,
            1 => Self::Int,
            2 => Self::Uint,
            3 => Self::Float,
            4 => Self::Bool,
            _ => return None,
        })
    }
    #[must_use]
    pub const fn code(self) -> u8 {
        self as u8
    }
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Unused => "unused",
            Self::Int => "int",
            Self::Uint => "uint",
            Self::Float => "float",
            Self::Bool => "bool",
        }
    }
}

impl fmt::Display for ParameterType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A typed parameter value. On the wire every value is 32 bits, reinterpreted per its type.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamValue {
    Int(i32),
    Uint(u32),
    Float(f32),
    Bool(bool),
}

impl ParamValue {
    #[must_use]
    pub const fn param_type(self) -> ParameterType {
        match self {
            Self::Int(_) => ParameterType::Int,
            Self::Uint(_) => ParameterType::Uint,
            Self::Float(_) => ParameterType::Float,
            Self::Bool(_) => ParameterType::Bool,
        }
    }
    /// The 32 bits sent on the wire.
    #[must_use]
    pub const fn to_bits(self) -> u32 {
        match self {
            Self::Int(v) => v as u32,
            Self::Uint(v) => v,
            Self::Float(v) => v.to_bits(),
            Self::Bool(v) => v as u32,
        }
    }
    /// Interprets wire bits as a value of type `ty` (`None` for [`ParameterType::Unused`]).
    #[must_use]
    pub const fn from_bits(ty: ParameterType, bits: u32) -> Option<Self> {
        Some(match ty {
            ParameterType::Unused => return None,
            ParameterType::Int => Self::Int(bits as i32),
            ParameterType::Uint => Self::Uint(bits),
            ParameterType::Float => Self::Float(f32::from_bits(bits)),
            ParameterType::Bool => Self::Bool(bits != 0),
        })
    }
    /// The value as `f64`, for comparisons in reports.
    #[must_use]
    pub fn as_f64(self) -> f64 {
        match self {
            Self::Int(v) => f64::from(v),
            Self::Uint(v) => f64::from(v),
            Self::Float(v) => f64::from(v),
            Self::Bool(v) => f64::from(u8::from(v)),
        }
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Int(v) => write!(f, "{v}"),
            Self::Uint(v) => write!(f, "{v}"),
            Self::Float(v) => write!(f, "{v}"),
            Self::Bool(v) => write!(f, "{v}"),
        }
    }
}

/// Whether the host may write a parameter (REV's "Mode" column).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Access {
    ReadOnly,
    ReadWrite,
}

macro_rules! parameters {
    ($( $(#[$doc:meta])* $variant:ident = $id:literal, $ty:ident, $access:ident, $name:literal; )*) => {
        /// A SPARK parameter this tool uses.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Parameter {
            $( $(#[$doc])* $variant, )*
        }

        impl Parameter {
            /// Every parameter this module defines.
            pub const ALL: &'static [Parameter] = &[ $( Parameter::$variant, )* ];

            /// REV's parameter ID.
            #[must_use]
            pub const fn id(self) -> u8 {
                match self { $( Parameter::$variant => $id, )* }
            }
            /// REV's wire type for this parameter.
            #[must_use]
            pub const fn param_type(self) -> ParameterType {
                match self { $( Parameter::$variant => ParameterType::$ty, )* }
            }
            /// Whether the host may write it.
            #[must_use]
            pub const fn access(self) -> Access {
                match self { $( Parameter::$variant => Access::$access, )* }
            }
            /// REV's name for the parameter (the table's "Name" column).
            #[must_use]
            pub const fn name(self) -> &'static str {
                match self { $( Parameter::$variant => $name, )* }
            }
            /// The parameter with this ID, if this module defines it.
            #[must_use]
            pub const fn from_id(id: u8) -> Option<Self> {
                match id { $( $id => Some(Parameter::$variant), )* _ => None }
            }
            /// The parameter whose [`Parameter::key_name`] is `key`.
            #[must_use]
            pub fn from_key_name(key: &str) -> Option<Self> {
                Self::ALL.iter().copied().find(|p| p.key_name() == key)
            }
        }
    };
}

parameters! {
    CanId = 0, Uint, ReadWrite, "CAN ID";
    InputMode = 1, Uint, ReadOnly, "Input Mode";
    /// [`MotorType`].
    MotorType = 2, Uint, ReadWrite, "Motor Type";
    ControlType = 5, Uint, ReadWrite, "Control Type";
    /// [`IdleMode`].
    IdleMode = 6, Uint, ReadWrite, "Idle Mode";
    /// [`Sensor`].
    ClosedLoopControlSensor = 9, Uint, ReadWrite, "Closed Loop Control Sensor";
    P0 = 13, Float, ReadWrite, "P 0";
    I0 = 14, Float, ReadWrite, "I 0";
    D0 = 15, Float, ReadWrite, "D 0";
    F0 = 16, Float, ReadWrite, "F 0";
    IZone0 = 17, Float, ReadWrite, "IZone 0";
    DFilter0 = 18, Float, ReadWrite, "D Filter 0";
    OutputMin0 = 19, Float, ReadWrite, "Output Min 0";
    OutputMax0 = 20, Float, ReadWrite, "Output Max 0";
    Inverted = 45, Bool, ReadWrite, "Inverted";
    SoftLimitFwdEn = 54, Bool, ReadWrite, "Soft Limit Fwd En";
    SoftLimitRevEn = 55, Bool, ReadWrite, "Soft Limit Rev En";
    OpenLoopRampRate = 56, Float, ReadWrite, "Open Loop Ramp Rate";
    /// Amps at 0 rpm (up to the RPM in [`Parameter::SmartCurrentConfig`]).
    SmartCurrentStallLimit = 59, Uint, ReadWrite, "Smart Current Stall Limit";
    /// Amps at free speed.
    SmartCurrentFreeLimit = 60, Uint, ReadWrite, "Smart Current Free Limit";
    /// The speed (rpm) below which the stall limit holds; above it the limit goes linearly to
    /// the free limit at free speed (`REVLib` `setSmartCurrentLimit(stall, free, limitRPM)`).
    SmartCurrentConfig = 61, Uint, ReadWrite, "Smart Current Config";
    /// [`VoltageCompMode`].
    VoltageCompensationMode = 74, Uint, ReadWrite, "Voltage Compensation Mode";
    CompensatedNominalVoltage = 75, Float, ReadWrite, "Compensated Nominal Voltage";
    PositionConversionFactor = 112, Float, ReadWrite, "Position Conversion Factor";
    VelocityConversionFactor = 113, Float, ReadWrite, "Velocity Conversion Factor";
    ClosedLoopRampRate = 114, Float, ReadWrite, "Closed Loop Ramp Rate";
    DutyCyclePositionFactor = 139, Float, ReadWrite, "Duty Cycle Position Factor";
    DutyCycleVelocityFactor = 140, Float, ReadWrite, "Duty Cycle Velocity Factor";
    DutyCycleInverted = 141, Bool, ReadWrite, "Duty Cycle Inverted";
    /// [`DutyCycleMode`].
    DutyCycleSensorMode = 142, Uint, ReadWrite, "Duty Cycle Sensor Mode";
    PositionPidWrapEnable = 149, Bool, ReadWrite, "Position PID Wrap Enable";
    PositionPidMinInput = 150, Float, ReadWrite, "Position PID Min Input";
    PositionPidMaxInput = 151, Float, ReadWrite, "Position PID Max Input";
    DutyCycleZeroCentered = 152, Bool, ReadWrite, "Duty Cycle Zero Centered";
    /// The absolute encoder's zero offset, 0..1 of a rotation.
    DutyCycleOffset = 154, Float, ReadWrite, "Duty Cycle Offset";
    ProductId = 155, Uint, ReadOnly, "Product Id";
    DeviceMajorVersion = 156, Uint, ReadOnly, "Device Major Version";
    DeviceMinorVersion = 157, Uint, ReadOnly, "Device Minor Version";
    /// Period of `STATUS_0` in ms (REV's table says μs, but its defaults are the JSON's
    /// `defaultPeriodMs`; PROTOCOLS.md §2.1 rates ms as the likely unit).
    Status0Period = 158, Uint, ReadWrite, "Status 0 Period";
    Status1Period = 159, Uint, ReadWrite, "Status 1 Period";
    Status2Period = 160, Uint, ReadWrite, "Status 2 Period";
    Status3Period = 161, Uint, ReadWrite, "Status 3 Period";
    Status4Period = 162, Uint, ReadWrite, "Status 4 Period";
    Status5Period = 163, Uint, ReadWrite, "Status 5 Period";
    Status6Period = 164, Uint, ReadWrite, "Status 6 Period";
    Status7Period = 165, Uint, ReadWrite, "Status 7 Period";
    ForceEnableStatus0 = 186, Bool, ReadWrite, "Force Enable Status 0";
    ForceEnableStatus1 = 187, Bool, ReadWrite, "Force Enable Status 1";
    ForceEnableStatus2 = 188, Bool, ReadWrite, "Force Enable Status 2";
    ForceEnableStatus3 = 189, Bool, ReadWrite, "Force Enable Status 3";
    ForceEnableStatus4 = 190, Bool, ReadWrite, "Force Enable Status 4";
    ForceEnableStatus5 = 191, Bool, ReadWrite, "Force Enable Status 5";
    ForceEnableStatus6 = 192, Bool, ReadWrite, "Force Enable Status 6";
    ForceEnableStatus7 = 193, Bool, ReadWrite, "Force Enable Status 7";
}

impl Parameter {
    /// REV's name lower-cased with spaces as underscores (`P 0` → `p_0`, `Position Conversion
    /// Factor` → `position_conversion_factor`): how scenario files and reports spell it.
    #[must_use]
    pub fn key_name(self) -> String {
        self.name().to_ascii_lowercase().replace(' ', "_")
    }

    /// For an enumerated parameter, its values in order (REV's enum names lower-cased), so
    /// value `i` is `enum_values()[i]`.
    #[must_use]
    pub const fn enum_values(self) -> Option<&'static [&'static str]> {
        Some(match self {
            Self::InputMode => &["pwm", "can", "usb"],
            Self::MotorType => &["brushed", "brushless"],
            Self::IdleMode => &["coast", "brake"],
            Self::ClosedLoopControlSensor => &[
                "none",
                "main_encoder",
                "analog",
                "alt_encoder",
                "duty_cycle",
            ],
            Self::ControlType => &[
                "duty_cycle",
                "velocity",
                "voltage",
                "position",
                "smartmotion",
                "smartvelocity",
                "maxmotion_position",
                "maxmotion_velocity",
            ],
            Self::VoltageCompensationMode => &[
                "no_voltage_comp",
                "closed_loop_voltage_output",
                "nominal_voltage_comp",
            ],
            Self::DutyCycleSensorMode => &["absolute", "relative", "relative_starting_offset"],
            _ => return None,
        })
    }

    /// A value of this parameter as a person reads it (`brake`, `main_encoder`, `0.25`).
    #[must_use]
    pub fn describe(self, v: ParamValue) -> String {
        match (self.enum_values(), v) {
            (Some(names), ParamValue::Uint(i)) => names
                .get(i as usize)
                .map_or_else(|| format!("{i} (unknown)"), |n| (*n).to_string()),
            _ => v.to_string(),
        }
    }

    /// `Status{n}Period` for `n` in 0..=7.
    #[must_use]
    pub const fn status_period(n: u8) -> Option<Self> {
        if n > 7 { None } else { Self::from_id(158 + n) }
    }
    /// `ForceEnableStatus{n}` for `n` in 0..=7.
    #[must_use]
    pub const fn force_enable_status(n: u8) -> Option<Self> {
        if n > 7 { None } else { Self::from_id(186 + n) }
    }
    /// Checks that `value` has this parameter's type and that the parameter is writable.
    pub fn check_write(self, value: ParamValue) -> Result<(), ParamError> {
        if self.access() == Access::ReadOnly {
            return Err(ParamError::ReadOnly(self));
        }
        if value.param_type() != self.param_type() {
            return Err(ParamError::WrongType {
                param: self,
                expected: self.param_type(),
                got: value.param_type(),
            });
        }
        Ok(())
    }
}

impl fmt::Display for Parameter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} (parameter {})", self.name(), self.id())
    }
}

/// Why a parameter write was refused before it reached the bus.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    #[error("{0} is read-only")]
    ReadOnly(Parameter),
    #[error("{param} takes a {expected} value, not {got}")]
    WrongType {
        param: Parameter,
        expected: ParameterType,
        got: ParameterType,
    },
}

macro_rules! rev_enum {
    ($(#[$doc:meta])* $name:ident { $( $variant:ident = $v:literal, $label:literal ),* $(,)? }) => {
        $(#[$doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name { $( $variant = $v, )* }
        impl $name {
            #[must_use]
            pub const fn from_u32(v: u32) -> Option<Self> {
                match v { $( $v => Some(Self::$variant), )* _ => None }
            }
            #[must_use]
            pub const fn name(self) -> &'static str {
                match self { $( Self::$variant => $label, )* }
            }
        }
        impl From<$name> for ParamValue {
            fn from(v: $name) -> Self { ParamValue::Uint(v as u32) }
        }
        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result { f.write_str(self.name()) }
        }
    };
}

// Enum orders as REV's table lists them (0-based; REVLib's kBrushed = 0, kBrushless = 1,
// kCoast = 0, kBrake = 1).
rev_enum!(
    /// Parameter 2.
    MotorType { Brushed = 0, "brushed", Brushless = 1, "brushless" }
);
rev_enum!(
    /// Parameter 6.
    IdleMode { Coast = 0, "coast", Brake = 1, "brake" }
);
rev_enum!(
    /// Parameter 9.
    Sensor {
        None = 0, "none", MainEncoder = 1, "main encoder", Analog = 2, "analog",
        AltEncoder = 3, "alternate encoder", DutyCycle = 4, "duty cycle"
    }
);
rev_enum!(
    /// Parameter 74.
    VoltageCompMode {
        NoVoltageComp = 0, "no voltage compensation",
        ClosedLoopVoltageOutput = 1, "closed-loop voltage output",
        NominalVoltageComp = 2, "nominal voltage compensation"
    }
);
rev_enum!(
    /// Parameter 142.
    DutyCycleMode {
        Absolute = 0, "absolute", Relative = 1, "relative",
        RelativeStartingOffset = 2, "relative, starting offset"
    }
);
rev_enum!(
    /// Parameter 5.
    ControlType {
        DutyCycle = 0, "duty cycle", Velocity = 1, "velocity", Voltage = 2, "voltage",
        Position = 3, "position", SmartMotion = 4, "smart motion", SmartVelocity = 5,
        "smart velocity", MaxMotionPosition = 6, "MAXMotion position",
        MaxMotionVelocity = 7, "MAXMotion velocity"
    }
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_unique_and_round_trip() {
        for p in Parameter::ALL {
            assert_eq!(Parameter::from_id(p.id()), Some(*p));
        }
        assert_eq!(Parameter::status_period(5), Some(Parameter::Status5Period));
        assert_eq!(
            Parameter::force_enable_status(2),
            Some(Parameter::ForceEnableStatus2)
        );
        assert_eq!(Parameter::status_period(8), None);
    }

    #[test]
    fn key_names_are_revs_names_lower_cased_with_underscores() {
        assert_eq!(Parameter::P0.key_name(), "p_0");
        assert_eq!(
            Parameter::PositionConversionFactor.key_name(),
            "position_conversion_factor"
        );
        assert_eq!(
            Parameter::from_key_name("closed_loop_control_sensor"),
            Some(Parameter::ClosedLoopControlSensor)
        );
        assert_eq!(Parameter::from_key_name("P 0"), None);
        assert_eq!(Parameter::IdleMode.describe(ParamValue::Uint(1)), "brake");
        assert_eq!(Parameter::P0.describe(ParamValue::Float(0.25)), "0.25");
    }

    #[test]
    fn writes_are_type_checked() {
        assert!(
            Parameter::IdleMode
                .check_write(IdleMode::Brake.into())
                .is_ok()
        );
        assert!(matches!(
            Parameter::IdleMode.check_write(ParamValue::Float(1.0)),
            Err(ParamError::WrongType { .. })
        ));
        assert!(matches!(
            Parameter::ProductId.check_write(ParamValue::Uint(1)),
            Err(ParamError::ReadOnly(_))
        ));
    }

    #[test]
    fn values_reinterpret_bits() {
        let v = ParamValue::Float(0.25);
        assert_eq!(
            ParamValue::from_bits(ParameterType::Float, v.to_bits()),
            Some(v)
        );
        assert_eq!(ParamValue::Int(-1).to_bits(), u32::MAX);
        assert_eq!(ParamValue::from_bits(ParameterType::Unused, 0), None);
    }
}
