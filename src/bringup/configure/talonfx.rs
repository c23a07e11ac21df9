//! The Talon FX implementation of the configure seam: what `profile::talonfx` makes of the
//! profile's wants ([`TalonFxConfig`]), as settings the procedure reads, writes, verifies and
//! reports like a SPARK's parameters — but through CTRE's Phoenix 6 runtime (its serialisers and
//! `set_configs`, TALONFX.md §1(a)), never over the wire.
//!
//! * Settings are named and numbered as CTRE does (config SPNs, `phoenix6.spns.SpnValue`, the
//!   numbers `devices::ctre_phoenix::talonfx` documents per field).
//! * A write reads the device's configuration, changes the differing settings and applies the
//!   whole of it; the backend reads it back and refuses a device that holds anything else.
//! * CTRE keeps some configs in fixed point (kS 0.1 reads back 0.099609375): a value within the
//!   device's storage step of the wanted one counts as the wanted one (the rule of
//!   [`TalonFxConfig::differences`]).
//! * **Persist** has nothing to do: "Devices support persistent settings through the use of
//!   configs" (CTRE, Phoenix 6 docs, api-usage/configuration): what `set_configs` wrote is what
//!   the Talon boots with. `persist` confirms by reading the configuration back.

use crate::devices::ctre_phoenix::talonfx::{FeedbackSource, TalonFxConfig};
use crate::profile::Profile;
use crate::profile::talonfx::{drive_config, spin_config};

use super::{Drift, Job, MotorControllers, MotorRole, Outcome, Setting, SettingValue, Want};
use crate::bringup::rig::{Rig, RigError};

// Config SPNs (CTRE `SpnValue`, as `devices::ctre_phoenix::talonfx` documents them).
const KP: u32 = 1877;
const KI: u32 = 1878;
const KD: u32 = 1879;
const KS: u32 = 1880;
const KV: u32 = 1881;
const KA: u32 = 1882;
const INVERTED: u32 = 1901;
const NEUTRAL_MODE: u32 = 1904;
const STATOR_LIMIT: u32 = 1906;
const STATOR_LIMIT_ENABLE: u32 = 1907;
const SUPPLY_LIMIT: u32 = 1908;
const SUPPLY_LIMIT_ENABLE: u32 = 1909;
const PEAK_FORWARD_V: u32 = 1912;
const SENSOR_TO_MECHANISM: u32 = 1918;
const ROTOR_TO_SENSOR: u32 = 1919;
const FEEDBACK_SOURCE: u32 = 1920;
const FEEDBACK_REMOTE_ID: u32 = 1921;
const CONTINUOUS_WRAP: u32 = 1985;

/// `MotorOutput.NeutralMode` values (CTRE `NeutralModeValue`: 0 coast, 1 brake).
const NEUTRAL_NAMES: &[&str] = &["coast", "brake"];

/// The Talon FX family of the configure seam.
#[derive(Debug, Clone)]
pub struct Talons {
    profile: Profile,
}

impl Talons {
    #[must_use]
    pub fn new(profile: &Profile) -> Self {
        Self {
            profile: profile.clone(),
        }
    }

    /// The configuration the tool wants on `want`'s Talon.
    #[must_use]
    pub fn config(&self, want: &Want<'_>) -> TalonFxConfig {
        match want.role {
            MotorRole::Spin => spin_config(&self.profile, want.corner),
            MotorRole::Drive => drive_config(&self.profile, want.corner),
        }
    }
}

fn float(c: &TalonFxConfig, id: u32) -> Option<f64> {
    Some(match id {
        KP => c.slot0.kp,
        KI => c.slot0.ki,
        KD => c.slot0.kd,
        KS => c.slot0.ks,
        KV => c.slot0.kv,
        KA => c.slot0.ka,
        // A disabled limit has no value in force: it reads as 0 A, so wanting one writes it.
        STATOR_LIMIT => c.stator_current_limit_a.unwrap_or(0.0),
        SUPPLY_LIMIT => c.supply_current_limit_a.unwrap_or(0.0),
        PEAK_FORWARD_V => c.peak_voltage_v,
        SENSOR_TO_MECHANISM => c.sensor_to_mechanism_ratio,
        ROTOR_TO_SENSOR => c.rotor_to_sensor_ratio,
        _ => return None,
    })
}

/// The value of setting `id` in `c` (`None`: not one of these).
fn value_of(c: &TalonFxConfig, id: u32) -> Option<SettingValue> {
    let (source, remote) = c.feedback.to_ctre();
    Some(match id {
        INVERTED => SettingValue::Bool(c.clockwise_positive),
        NEUTRAL_MODE => SettingValue::Uint(u32::from(c.brake)),
        STATOR_LIMIT_ENABLE => SettingValue::Bool(c.stator_current_limit_a.is_some()),
        SUPPLY_LIMIT_ENABLE => SettingValue::Bool(c.supply_current_limit_a.is_some()),
        FEEDBACK_SOURCE => SettingValue::Int(source),
        FEEDBACK_REMOTE_ID => SettingValue::Uint(u32::from(remote)),
        CONTINUOUS_WRAP => SettingValue::Bool(c.continuous_wrap),
        _ => SettingValue::Float(float(c, id)?),
    })
}

/// Sets setting `id` of `c` to `v` (a limit's value only while it is enabled).
fn set(c: &mut TalonFxConfig, id: u32, v: SettingValue) {
    let f = v.as_f64();
    let on = f != 0.0;
    match id {
        KP => c.slot0.kp = f,
        KI => c.slot0.ki = f,
        KD => c.slot0.kd = f,
        KS => c.slot0.ks = f,
        KV => c.slot0.kv = f,
        KA => c.slot0.ka = f,
        INVERTED => c.clockwise_positive = on,
        NEUTRAL_MODE => c.brake = on,
        STATOR_LIMIT_ENABLE => {
            c.stator_current_limit_a = on.then(|| c.stator_current_limit_a.unwrap_or(120.0));
        }
        STATOR_LIMIT => c.stator_current_limit_a = Some(f),
        SUPPLY_LIMIT_ENABLE => {
            c.supply_current_limit_a = on.then(|| c.supply_current_limit_a.unwrap_or(70.0));
        }
        SUPPLY_LIMIT => c.supply_current_limit_a = Some(f),
        PEAK_FORWARD_V => c.peak_voltage_v = f,
        SENSOR_TO_MECHANISM => c.sensor_to_mechanism_ratio = f,
        ROTOR_TO_SENSOR => c.rotor_to_sensor_ratio = f,
        FEEDBACK_SOURCE | FEEDBACK_REMOTE_ID => {
            let (mut source, mut remote) = c.feedback.to_ctre();
            if id == FEEDBACK_SOURCE {
                source = f as i32;
            } else {
                remote = f as u8;
            }
            if let Some(fb) = FeedbackSource::from_ctre(source, i32::from(remote)) {
                c.feedback = fb;
            }
        }
        CONTINUOUS_WRAP => c.continuous_wrap = on,
        _ => {}
    }
}

/// `read`, reported against `wanted`: within the device's fixed-point step counts as wanted.
fn as_read(read: SettingValue, wanted: SettingValue) -> SettingValue {
    match (read, wanted) {
        (SettingValue::Float(a), SettingValue::Float(b))
            if (a - b).abs() <= (5e-3 * a.abs().max(b.abs())).max(1.0 / 256.0) =>
        {
            wanted
        }
        _ => read,
    }
}

fn outcomes(c: &TalonFxConfig, settings: &[Setting]) -> Vec<Outcome> {
    settings
        .iter()
        .map(|s| {
            value_of(c, s.id).map_or_else(
                || Err(format!("{} is not a Talon FX setting", s.id)),
                |v| Ok(as_read(v, s.wanted)),
            )
        })
        .collect()
}

fn no_backend() -> String {
    "no Talon FX backend (CTRE's Phoenix 6 runtime) is available".into()
}

impl MotorControllers for Talons {
    fn kind(&self) -> &'static str {
        "CTRE Talon FX"
    }

    fn settings(&self, want: &Want<'_>) -> Vec<Setting> {
        let c = self.config(want);
        let spin = want.role == MotorRole::Spin;
        let mut out = Vec::new();
        let mut add = |id: u32, name: &'static str, drift: Drift| {
            if let Some(wanted) = value_of(&c, id)
                && !(matches!(id, STATOR_LIMIT | SUPPLY_LIMIT) && wanted.as_f64() == 0.0)
            {
                out.push(Setting {
                    id,
                    name,
                    wanted,
                    drift,
                    values: (id == NEUTRAL_MODE).then_some(NEUTRAL_NAMES),
                });
            }
        };
        // What changes the meaning of the tool's setpoints is drift (`probe`); the rest only
        // how well it moves.
        add(INVERTED, "MotorOutput.Inverted", Drift::IfDifferent);
        add(NEUTRAL_MODE, "MotorOutput.NeutralMode", Drift::Ignore);
        add(
            KP,
            "Slot0.kP",
            if spin { Drift::IfZero } else { Drift::Ignore },
        );
        add(KI, "Slot0.kI", Drift::Ignore);
        add(KD, "Slot0.kD", Drift::Ignore);
        add(KS, "Slot0.kS", Drift::Ignore);
        add(KV, "Slot0.kV", Drift::Ignore);
        add(KA, "Slot0.kA", Drift::Ignore);
        add(
            STATOR_LIMIT_ENABLE,
            "CurrentLimits.StatorCurrentLimitEnable",
            Drift::Ignore,
        );
        add(
            STATOR_LIMIT,
            "CurrentLimits.StatorCurrentLimit",
            Drift::Ignore,
        );
        add(
            SUPPLY_LIMIT_ENABLE,
            "CurrentLimits.SupplyCurrentLimitEnable",
            Drift::Ignore,
        );
        add(
            SUPPLY_LIMIT,
            "CurrentLimits.SupplyCurrentLimit",
            Drift::Ignore,
        );
        add(PEAK_FORWARD_V, "Voltage.PeakForwardVoltage", Drift::Ignore);
        add(
            FEEDBACK_SOURCE,
            "Feedback.FeedbackSensorSource",
            Drift::IfDifferent,
        );
        if c.feedback != FeedbackSource::Rotor {
            add(
                FEEDBACK_REMOTE_ID,
                "Feedback.FeedbackRemoteSensorID",
                Drift::IfDifferent,
            );
            add(
                ROTOR_TO_SENSOR,
                "Feedback.RotorToSensorRatio",
                Drift::IfDifferent,
            );
        }
        add(
            SENSOR_TO_MECHANISM,
            "Feedback.SensorToMechanismRatio",
            Drift::IfDifferent,
        );
        add(
            CONTINUOUS_WRAP,
            "ClosedLoopGeneral.ContinuousWrap",
            Drift::IfDifferent,
        );
        out
    }

    fn read(&mut self, rig: &mut Rig<'_>, jobs: &[Job]) -> Result<Vec<Vec<Outcome>>, RigError> {
        let mut port = rig.guard.talon_port();
        Ok(jobs
            .iter()
            .map(
                |job| match port.as_mut().map(|p| p.read_config(job.device)) {
                    Some(Ok(c)) => outcomes(&c, &job.settings),
                    Some(Err(e)) => vec![Err(e.to_string()); job.settings.len()],
                    None => vec![Err(no_backend()); job.settings.len()],
                },
            )
            .collect())
    }

    fn write(&mut self, rig: &mut Rig<'_>, jobs: &[Job]) -> Result<Vec<Vec<Outcome>>, RigError> {
        let mut port = rig.guard.talon_port();
        Ok(jobs
            .iter()
            .map(|job| {
                let Some(p) = port.as_mut() else {
                    return vec![Err(no_backend()); job.settings.len()];
                };
                let written = p.read_config(job.device).and_then(|mut c| {
                    // Enables first, so a limit's value lands on an enabled limit.
                    for s in &job.settings {
                        set(&mut c, s.id, s.wanted);
                    }
                    p.apply_config(job.device, &c)?;
                    p.read_config(job.device)
                });
                match written {
                    Ok(c) => outcomes(&c, &job.settings),
                    Err(e) => vec![Err(e.to_string()); job.settings.len()],
                }
            })
            .collect())
    }

    fn persist(
        &mut self,
        rig: &mut Rig<'_>,
        devices: &[u8],
    ) -> Result<Vec<Result<(), String>>, RigError> {
        let mut port = rig.guard.talon_port();
        Ok(devices
            .iter()
            .map(|&d| match port.as_mut() {
                Some(p) => p.read_config(d).map(|_| ()).map_err(|e| e.to_string()),
                None => Err(no_backend()),
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_setting_reads_and_writes_its_own_field() {
        let base = TalonFxConfig::default();
        for id in [
            KP,
            KI,
            KD,
            KS,
            KV,
            KA,
            STATOR_LIMIT,
            SUPPLY_LIMIT,
            PEAK_FORWARD_V,
            SENSOR_TO_MECHANISM,
            ROTOR_TO_SENSOR,
        ] {
            let mut c = base;
            set(&mut c, id, SettingValue::Float(7.5));
            assert_eq!(value_of(&c, id), Some(SettingValue::Float(7.5)), "{id}");
            assert_eq!(
                base.differences(&c).len(),
                1,
                "{id}: {:?}",
                base.differences(&c)
            );
        }
        for id in [INVERTED, CONTINUOUS_WRAP] {
            let mut c = base;
            set(&mut c, id, SettingValue::Bool(true));
            assert_eq!(value_of(&c, id), Some(SettingValue::Bool(true)), "{id}");
            assert_eq!(base.differences(&c).len(), 1, "{id}");
        }
        let mut c = base;
        set(&mut c, NEUTRAL_MODE, SettingValue::Uint(1));
        assert!(c.brake);
        set(&mut c, STATOR_LIMIT_ENABLE, SettingValue::Bool(false));
        assert_eq!(c.stator_current_limit_a, None);
        assert_eq!(
            value_of(&c, STATOR_LIMIT),
            Some(SettingValue::Float(0.0)),
            "a disabled limit reads as 0 A"
        );
        set(&mut c, FEEDBACK_SOURCE, SettingValue::Int(1));
        set(&mut c, FEEDBACK_REMOTE_ID, SettingValue::Uint(21));
        assert_eq!(c.feedback, FeedbackSource::RemoteCancoder { id: 21 });
    }

    #[test]
    fn a_value_within_ctres_fixed_point_step_reads_as_wanted() {
        let w = SettingValue::Float(0.1);
        assert_eq!(as_read(SettingValue::Float(0.099_609_375), w), w);
        assert_eq!(
            as_read(SettingValue::Float(0.2), w),
            SettingValue::Float(0.2)
        );
    }
}
