//! The REV SPARK MAX / SPARK Flex side of the configuration seam: what the tool wants, as REV
//! parameters (IDs, types and names from REV's `SparkParameters-v0.1.2`, through
//! [`crate::devices::rev::Parameter`]), and the parameter protocol of REV-Specs
//! `spark-frames-2.0.0-dev.11` to read, write and persist them:
//! * read: `READ_PARAMETER_n_AND_n+1` (a remote frame; the reply carries both values);
//! * write: `PARAMETER_WRITE` (ID, 32-bit value), answered by `PARAMETER_WRITE_RESPONSE` with
//!   the parameter's type, its *current* value and a result code (0 Success, 1 Invalid ID,
//!   2 Mismatched Type, 3 Access Mode, 4 Invalid, 5 Not Implemented);
//! * persist: `PERSIST_PARAMETERS` (magic 15011), answered by `PERSIST_PARAMETERS_RESPONSE`
//!   once the flash is written ("may take up to 1 s").
//!
//! A SPARK handles one request at a time here: each device has one request in flight, and all
//! the devices are asked at once, so eight SPARKs take about as long as one. A request that
//! goes unanswered is sent again ([`super::ATTEMPTS`] times in all); a device that never answers
//! fails its remaining requests at once, with the likeliest reason (nothing heard from it,
//! legacy firmware, locked to a roboRIO).
//!
//! Units. With Position and Velocity Conversion Factor 1 a SPARK's position is motor rotations
//! and its velocity motor rpm, and its loop runs at 1 kHz (REV, "SPARK MAX Closed Loop
//! Control": `kP, kF: normalized/native; kI: normalized/(native*ms); kD:
//! normalized/(native/ms)`). The profile's gains are per motor rotation (spin) and per motor
//! rotation per second (drive), per second of time, so: spin `P 0` = `kp`, `I 0` = `ki` / 1000,
//! `D 0` = `kd` × 1000; drive the same divided by 60 (rpm), and `F 0` = `kv` / 60.
//! Closed Loop Ramp Rate is in duty cycle per second (REV's table), i.e. 1 / the profile's
//! seconds from neutral to full output.

use std::collections::VecDeque;
use std::time::Duration;

use crate::devices::rev::{
    self, IdleMode as RevIdle, MotorType, ParamValue, Parameter, ParameterWriteResult, Sensor,
    SparkMessage, VoltageCompMode,
};
use crate::profile::{Encoder, IdleMode};

use super::{
    ATTEMPTS, Drift, Job, MotorControllers, MotorRole, Outcome, REQUEST_TIMEOUT, Setting,
    SettingValue, Want,
};
use crate::bringup::rig::{Rig, RigError};

/// How long a SPARK may take to persist its parameters (REV-Specs: "may take up to 1 s").
pub const PERSIST_TIMEOUT: Duration = Duration::from_millis(1500);

/// REV SPARK MAX and SPARK Flex controllers.
#[derive(Debug, Clone, Copy, Default)]
pub struct Sparks;

fn value(v: ParamValue) -> SettingValue {
    match v {
        ParamValue::Float(f) => SettingValue::Float(f64::from(f)),
        ParamValue::Uint(u) => SettingValue::Uint(u),
        ParamValue::Int(i) => SettingValue::Int(i),
        ParamValue::Bool(b) => SettingValue::Bool(b),
    }
}

fn param_value(p: Parameter, v: SettingValue) -> ParamValue {
    match (p.param_type(), v) {
        (rev::ParameterType::Float, v) => ParamValue::Float(v.as_f64() as f32),
        (rev::ParameterType::Bool, v) => ParamValue::Bool(v.as_f64() != 0.0),
        (rev::ParameterType::Int, v) => ParamValue::Int(v.as_f64() as i32),
        (_, v) => ParamValue::Uint(v.as_f64() as u32),
    }
}

fn setting(p: Parameter, wanted: ParamValue, drift: Drift) -> Setting {
    Setting {
        id: u32::from(p.id()),
        name: p.name(),
        wanted: value(wanted),
        drift,
        values: p.enum_values(),
    }
}

impl Sparks {
    /// The REV parameters, and values, that make a SPARK behave as `want` says.
    #[must_use]
    pub fn parameters(want: &Want<'_>) -> Vec<(Parameter, ParamValue, Drift)> {
        use Drift::{IfDifferent, IfZero, Ignore};
        use ParamValue::{Bool, Float, Uint};
        let m = want.settings;
        let spin = want.role == MotorRole::Spin;
        // Native units: rotations (spin) or rpm (drive) of error, per millisecond of time.
        let per = if spin { 1.0 } else { 60.0 };
        let f = |v: f64| Float(v as f32);
        let mut out = vec![
            // What the tool's own arithmetic depends on.
            (
                Parameter::MotorType,
                Uint(MotorType::Brushless as u32),
                IfDifferent,
            ),
            (
                Parameter::ClosedLoopControlSensor,
                Uint(Sensor::MainEncoder as u32),
                IfDifferent,
            ),
            (Parameter::PositionConversionFactor, Float(1.0), IfDifferent),
            (Parameter::VelocityConversionFactor, Float(1.0), IfDifferent),
            (Parameter::Inverted, Bool(false), IfDifferent),
            (Parameter::PositionPidWrapEnable, Bool(false), IfDifferent),
            // Slot 0, the slot every setpoint of the tool uses.
            (
                Parameter::P0,
                f(m.kp / per),
                if spin { IfZero } else { Ignore },
            ),
            (Parameter::I0, f(m.ki / per / 1000.0), Ignore),
            (Parameter::D0, f(m.kd / per * 1000.0), Ignore),
            (Parameter::F0, f(m.kv / per), Ignore),
            (Parameter::OutputMin0, Float(-1.0), Ignore),
            (Parameter::OutputMax0, Float(1.0), Ignore),
            (Parameter::SoftLimitFwdEn, Bool(false), Ignore),
            (Parameter::SoftLimitRevEn, Bool(false), Ignore),
            (
                Parameter::IdleMode,
                Uint(match m.idle_mode {
                    IdleMode::Brake => RevIdle::Brake as u32,
                    IdleMode::Coast => RevIdle::Coast as u32,
                }),
                Ignore,
            ),
            (
                Parameter::SmartCurrentStallLimit,
                Uint(m.current_limit_a),
                Ignore,
            ),
            (
                Parameter::SmartCurrentFreeLimit,
                Uint(m.free_current_limit_a),
                Ignore,
            ),
            (
                Parameter::ClosedLoopRampRate,
                f(if m.closed_loop_ramp_s > 0.0 {
                    1.0 / m.closed_loop_ramp_s
                } else {
                    0.0
                }),
                Ignore,
            ),
            (
                Parameter::VoltageCompensationMode,
                Uint(if m.voltage_compensation_v > 0.0 {
                    VoltageCompMode::NominalVoltageComp as u32
                } else {
                    VoltageCompMode::NoVoltageComp as u32
                }),
                Ignore,
            ),
            (
                Parameter::CompensatedNominalVoltage,
                f(m.voltage_compensation_v),
                Ignore,
            ),
            // STATUS_2: the motor encoder the tool reads.
            (Parameter::Status2Period, Uint(m.status_period_ms), Ignore),
        ];
        // A spin SPARK hosting the module's absolute encoder also reports it.
        if spin {
            let extra: &[Parameter] = match want.corner.encoder {
                Encoder::SparkDutyCycle => &[Parameter::Status5Period, Parameter::Status6Period],
                Encoder::SparkAnalog => &[Parameter::Status3Period],
                _ => &[],
            };
            for &p in extra {
                out.push((p, Uint(m.status_period_ms), Ignore));
            }
        }
        out
    }
}

impl MotorControllers for Sparks {
    fn kind(&self) -> &'static str {
        "REV SPARK"
    }

    fn settings(&self, want: &Want<'_>) -> Vec<Setting> {
        Self::parameters(want)
            .into_iter()
            .map(|(p, v, d)| setting(p, v, d))
            .collect()
    }

    fn read(&mut self, rig: &mut Rig<'_>, jobs: &[Job]) -> Result<Vec<Vec<Outcome>>, RigError> {
        // One pair read per even ID covers both parameters of the pair.
        let mut lanes = Vec::new();
        for job in jobs {
            let mut pairs: Vec<u8> = Vec::new();
            for s in &job.settings {
                let first = (s.id as u8) & !1;
                if !pairs.contains(&first) {
                    pairs.push(first);
                }
            }
            lanes.push(Lane::new(job.device, pairs.into_iter().map(Req::Read)));
        }
        let answers = exchange(rig, &mut lanes)?;
        Ok(jobs
            .iter()
            .zip(&answers)
            .map(|(job, lane)| {
                job.settings
                    .iter()
                    .map(|s| {
                        let id = s.id as u8;
                        let first = id & !1;
                        let Some(p) = Parameter::from_id(id) else {
                            return Err(format!("parameter {id} is not a SPARK parameter"));
                        };
                        match lane.iter().find(|(r, _)| *r == Req::Read(first)) {
                            Some((_, Ok(Answer::Pair(values)))) => {
                                let bits = values[usize::from(id - first)];
                                ParamValue::from_bits(p.param_type(), bits)
                                    .map(value)
                                    .ok_or_else(|| format!("{} has no type", p.name()))
                            }
                            Some((_, Err(e))) => Err(e.clone()),
                            _ => Err("no answer".into()),
                        }
                    })
                    .collect()
            })
            .collect())
    }

    fn write(&mut self, rig: &mut Rig<'_>, jobs: &[Job]) -> Result<Vec<Vec<Outcome>>, RigError> {
        let mut lanes = Vec::new();
        for job in jobs {
            let reqs: Vec<Req> = job
                .settings
                .iter()
                .filter_map(|s| {
                    let p = Parameter::from_id(s.id as u8)?;
                    Some(Req::Write(p.id(), param_value(p, s.wanted).to_bits()))
                })
                .collect();
            lanes.push(Lane::new(job.device, reqs));
        }
        let answers = exchange(rig, &mut lanes)?;
        Ok(jobs
            .iter()
            .zip(&answers)
            .map(|(job, lane)| {
                job.settings
                    .iter()
                    .map(|s| {
                        let id = s.id as u8;
                        match lane
                            .iter()
                            .find(|(r, _)| matches!(r, Req::Write(p, _) if *p == id))
                        {
                            Some((_, Ok(Answer::Written(r)))) => {
                                if r.result == ParameterWriteResult::Success {
                                    r.typed_value().map(value).ok_or_else(|| {
                                        format!("the response names type {}", r.parameter_type)
                                    })
                                } else {
                                    Err(format!(
                                        "the SPARK refused it: result code {} ({})",
                                        r.result.code(),
                                        r.result
                                    ))
                                }
                            }
                            Some((_, Err(e))) => Err(e.clone()),
                            _ => Err("not a SPARK parameter".into()),
                        }
                    })
                    .collect()
            })
            .collect())
    }

    fn persist(
        &mut self,
        rig: &mut Rig<'_>,
        devices: &[u8],
    ) -> Result<Vec<Result<(), String>>, RigError> {
        let mut lanes: Vec<Lane> = devices
            .iter()
            .map(|&d| Lane::new(d, [Req::Persist]))
            .collect();
        let answers = exchange(rig, &mut lanes)?;
        Ok(answers
            .into_iter()
            .map(|lane| match lane.into_iter().next() {
                Some((_, Ok(Answer::Persisted(0)))) => Ok(()),
                Some((_, Ok(Answer::Persisted(code)))) => Err(format!(
                    "PERSIST_PARAMETERS_RESPONSE result {code} (not 0): the parameters are not \
                     in flash"
                )),
                Some((_, Err(e))) => Err(e),
                _ => Err("no answer".into()),
            })
            .collect())
    }
}

/// One request to a SPARK.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Req {
    /// `READ_PARAMETER_n_AND_n+1` for the even `n`.
    Read(u8),
    /// `PARAMETER_WRITE` of parameter ID, value bits.
    Write(u8, u32),
    Persist,
}

impl Req {
    fn message(self) -> SparkMessage {
        match self {
            Self::Read(first) => SparkMessage::ParameterPairRequest { first },
            Self::Write(parameter_id, value) => SparkMessage::ParameterWrite {
                parameter_id,
                value,
            },
            Self::Persist => SparkMessage::PersistParameters,
        }
    }

    /// REV's name for the request frame.
    fn frame_name(self) -> String {
        match self {
            Self::Read(first) => format!("READ_PARAMETER_{first}_AND_{}", first + 1),
            Self::Write(id, _) => format!("PARAMETER_WRITE of parameter {id}"),
            Self::Persist => "PERSIST_PARAMETERS".to_string(),
        }
    }

    const fn timeout(self) -> Duration {
        match self {
            Self::Persist => PERSIST_TIMEOUT,
            _ => REQUEST_TIMEOUT,
        }
    }

    /// Persisting twice is harmless but slow: wait once, long enough.
    const fn attempts(self) -> u32 {
        match self {
            Self::Persist => 1,
            _ => ATTEMPTS,
        }
    }

    /// The answer in `m`, if `m` answers this request.
    fn answer(self, m: &SparkMessage) -> Option<Answer> {
        match (self, m) {
            (Self::Read(first), SparkMessage::ParameterPair { first: f, values })
                if *f == first =>
            {
                Some(Answer::Pair(*values))
            }
            (Self::Write(id, _), SparkMessage::ParameterWriteResponse(r))
                if r.parameter_id == id =>
            {
                Some(Answer::Written(*r))
            }
            (Self::Persist, SparkMessage::PersistParametersResponse { result }) => {
                Some(Answer::Persisted(*result))
            }
            _ => None,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Answer {
    Pair([u32; 2]),
    Written(rev::ParameterWriteResponse),
    Persisted(u8),
}

/// One device's requests: a queue, at most one in flight.
struct Lane {
    device: u8,
    queue: VecDeque<Req>,
    /// The request in flight, when it was (last) sent and how many times.
    inflight: Option<(Req, Duration, u32)>,
    done: Vec<(Req, Result<Answer, String>)>,
}

impl Lane {
    fn new(device: u8, reqs: impl IntoIterator<Item = Req>) -> Self {
        Self {
            device,
            queue: reqs.into_iter().collect(),
            inflight: None,
            done: Vec::new(),
        }
    }

    /// Fails the request in flight and everything queued with `why`.
    fn fail(&mut self, why: &str) {
        let pending: Vec<Req> = self
            .inflight
            .take()
            .map(|(r, _, _)| r)
            .into_iter()
            .chain(self.queue.drain(..))
            .collect();
        for r in pending {
            self.done.push((r, Err(why.to_string())));
        }
    }
}

/// Why a SPARK did not answer, as far as the telemetry tells.
fn silence(rig: &Rig<'_>, device: u8, req: Req, tries: u32) -> String {
    let Some(seen) = rig.telemetry.sparks.get(&device) else {
        return "no response: nothing heard from it at all (power, CAN wiring, or another CAN \
                ID)"
        .to_string();
    };
    if seen.legacy || seen.firmware.is_some_and(|f| f.major < 25) {
        return format!(
            "no response: legacy firmware {}, which speaks the old frame set: update it to 25 \
             or newer with REV Hardware Client",
            seen.firmware
                .map_or_else(|| "(24 or older)".to_string(), |f| f.to_string())
        );
    }
    let lock = seen.status0.is_some_and(|(s, _)| s.primary_heartbeat_lock);
    format!(
        "no response to {} ({tries} tries){}",
        req.frame_name(),
        if lock {
            "; it reports PRIMARY_HEARTBEAT_LOCK (locked to a roboRIO until power-cycled)"
        } else {
            ""
        }
    )
}

/// Runs every lane's requests to completion, one in flight per device, all devices at once.
/// Returns each lane's answers (request, outcome) in the lanes' order.
#[allow(clippy::type_complexity)]
fn exchange(
    rig: &mut Rig<'_>,
    lanes: &mut [Lane],
) -> Result<Vec<Vec<(Req, Result<Answer, String>)>>, RigError> {
    // A device already known to speak only the legacy frame set cannot answer: fail at once.
    for lane in lanes.iter_mut() {
        if rig
            .telemetry
            .sparks
            .get(&lane.device)
            .is_some_and(|s| s.legacy)
        {
            let why = silence(rig, lane.device, Req::Persist, 0);
            lane.fail(&why);
        }
    }
    loop {
        let now = rig.now();
        for lane in lanes.iter_mut() {
            if lane.inflight.is_none()
                && let Some(r) = lane.queue.pop_front()
            {
                rig.send_spark(lane.device, r.message())?;
                lane.inflight = Some((r, now, 1));
            }
        }
        let Some(deadline) = lanes
            .iter()
            .filter_map(|l| l.inflight.map(|(r, sent, _)| sent + r.timeout()))
            .min()
        else {
            break;
        };
        if let Some(f) = rig.recv_until(deadline)?
            && rev::is_spark_id(f.id())
            && let Ok(d) = rev::decode(&f)
            && let Some(lane) = lanes.iter_mut().find(|l| l.device == d.device)
            && let Some((req, _, _)) = lane.inflight
            && let Some(a) = req.answer(&d.message)
        {
            lane.done.push((req, Ok(a)));
            lane.inflight = None;
        }
        let now = rig.now();
        for lane in lanes.iter_mut() {
            let Some((req, sent, tries)) = lane.inflight else {
                continue;
            };
            if now < sent + req.timeout() {
                continue;
            }
            if tries < req.attempts() {
                rig.send_spark(lane.device, req.message())?;
                lane.inflight = Some((req, now, tries + 1));
            } else {
                let why = silence(rig, lane.device, req, tries);
                lane.fail(&why);
            }
        }
    }
    Ok(lanes
        .iter_mut()
        .map(|l| std::mem::take(&mut l.done))
        .collect())
}
