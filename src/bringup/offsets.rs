//! `offsets`: with the wheels aligned forward by hand, read each corner's absolute encoder N
//! times and report the circular median (the offset), the spread, the magnet health and what
//! looks wrong. [`write_offsets`] records the result into the profile (the installed module's
//! entry, with a history line) through the profile's atomic, comment-preserving editor.

use std::path::Path;
use std::time::Duration;

use serde::Serialize;

use crate::devices::ctre_phoenix::{CancoderBackend, CtreError, MagnetConfig, MagnetHealth, model};
use crate::profile::edit::{self, EditError, ProfileEditor};
use crate::profile::{Corner, Encoder, LARGE_SPREAD_DEG, OffsetConvention, Profile};

use super::rig::{Rig, RigError, wrap_unit};
use super::{Event, Observer};

/// Default number of samples per corner.
pub const DEFAULT_SAMPLES: usize = 50;
/// Time between samples: a CANcoder publishes its position every 10 ms by default (CTRE), a
/// Canandmag every 20 ms (Redux), a SPARK `STATUS_6` every 20 ms once enabled (REV-Specs).
pub const SAMPLE_INTERVAL: Duration = Duration::from_millis(10);
/// How far a new offset may move from the profile's before it is worth a warning.
pub const CHANGE_WARN_DEG: f64 = 5.0;

/// Options.
#[derive(Debug, Clone)]
pub struct OffsetsOptions {
    pub samples: usize,
    /// Corners to measure (empty: all).
    pub corners: Vec<String>,
}

impl Default for OffsetsOptions {
    fn default() -> Self {
        Self {
            samples: DEFAULT_SAMPLES,
            corners: Vec::new(),
        }
    }
}

/// One corner's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CornerOffset {
    pub corner: String,
    /// Serial of the module installed there.
    pub module: String,
    /// The circular median of the raw readings, rotations `[0, 1)`.
    pub offset_rotations: f64,
    pub offset_deg: f64,
    /// Peak-to-peak spread of the samples around the median, degrees.
    pub spread_deg: f64,
    pub samples: usize,
    /// Worst magnet health seen, where the encoder reports it.
    pub magnet_health: Option<MagnetHealth>,
    /// The offset the profile has now, rotations.
    pub profile_offset_rotations: Option<f64>,
    /// Signed change from the profile's offset, degrees in (−180, 180].
    pub change_deg: Option<f64>,
    /// A CANcoder's device-resident `MagnetOffset` when measured, rotations. The raw reading
    /// (`offset_rotations`) is the device's reading with this removed, so a wrong or stale
    /// `MagnetOffset` does not corrupt the measurement (it is warned about instead).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub magnet_offset_rotations: Option<f64>,
    /// A CANcoder's reading as the device reports it (`MagnetOffset` included), the circular
    /// median, rotations in [−0.5, 0.5): about 0 once the offset lives in the device.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub device_reading_rotations: Option<f64>,
    pub warnings: Vec<String>,
}

/// The report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OffsetsReport {
    pub schema: u32,
    pub corners: Vec<CornerOffset>,
    /// Corners that could not be read at all, with why.
    pub errors: Vec<String>,
}

impl OffsetsReport {
    /// No warnings and no errors.
    #[must_use]
    pub fn ok(&self) -> bool {
        self.errors.is_empty() && self.corners.iter().all(|c| c.warnings.is_empty())
    }
}

/// The circular median of readings in rotations and their peak-to-peak spread (rotations):
/// each reading is taken relative to the circular mean (so a set straddling 0/1 is not torn
/// apart), the ordinary median of those differences is added back, and the result wrapped.
#[must_use]
pub fn circular_median(samples: &[f64]) -> Option<(f64, f64)> {
    if samples.is_empty() {
        return None;
    }
    let (s, c) = samples.iter().fold((0.0, 0.0), |(s, c), r| {
        let a = r * std::f64::consts::TAU;
        (s + a.sin(), c + a.cos())
    });
    let mean = if s == 0.0 && c == 0.0 {
        samples[0]
    } else {
        s.atan2(c) / std::f64::consts::TAU
    };
    let mut d: Vec<f64> = samples
        .iter()
        .map(|r| {
            let x = (r - mean).rem_euclid(1.0);
            if x > 0.5 { x - 1.0 } else { x }
        })
        .collect();
    d.sort_by(f64::total_cmp);
    let n = d.len();
    let med = if n % 2 == 1 {
        d[n / 2]
    } else {
        f64::midpoint(d[n / 2 - 1], d[n / 2])
    };
    let spread = d[n - 1] - d[0];
    Some((wrap_unit(mean + med), spread))
}

fn worse(a: Option<MagnetHealth>, b: Option<MagnetHealth>) -> Option<MagnetHealth> {
    let rank = |h: MagnetHealth| match h {
        MagnetHealth::Green => 0,
        MagnetHealth::Orange => 1,
        MagnetHealth::Invalid => 2,
        MagnetHealth::Red => 3,
    };
    match (a, b) {
        (Some(x), Some(y)) => Some(if rank(y) > rank(x) { y } else { x }),
        (x, None) => x,
        (None, y) => y,
    }
}

/// Measures the offsets.
pub fn offsets(
    rig: &mut Rig<'_>,
    opts: &OffsetsOptions,
    obs: &mut dyn Observer,
) -> Result<OffsetsReport, RigError> {
    let profile = rig.profile;
    let mut corners = Vec::new();
    for c in &profile.corners {
        if opts.corners.is_empty() || opts.corners.iter().any(|n| n == &c.name) {
            corners.push(c);
        }
    }
    for n in &opts.corners {
        rig.corner(n)?;
    }
    let n = opts.samples.max(1);
    rig.enable_telemetry()?;
    obs.event(&Event::Phase {
        name: "reading absolute encoders",
        detail: format!("{n} samples per corner, wheels must face forward"),
    });
    let mut samples: Vec<Vec<f64>> = vec![Vec::new(); corners.len()];
    let mut health: Vec<Option<MagnetHealth>> = vec![None; corners.len()];
    let mut errors: Vec<Option<String>> = vec![None; corners.len()];
    // Each CANcoder's device-resident configuration, so the raw reading can be recovered
    // whatever `MagnetOffset` the device holds.
    let device_cfg = device_configs(rig, &corners, &mut errors);
    // The first sample of each corner must be fresh: a reading from before this run (or before
    // the encoder booted) is not the wheel's position now.
    for (i, c) in corners.iter().enumerate() {
        match rig.fresh_abs(c, Duration::from_millis(500)) {
            Ok(s) => {
                samples[i].push(s.raw_rotations);
                health[i] = worse(health[i], s.health);
            }
            Err(e @ (RigError::Encoder { .. } | RigError::Cancoder { .. })) => {
                errors[i] = Some(e.to_string());
            }
            Err(e) => return Err(e),
        }
    }
    let mut last_at: Vec<Option<Duration>> = vec![None; corners.len()];
    let deadline = rig.now() + SAMPLE_INTERVAL * (4 * n as u32 + 50);
    while corners
        .iter()
        .enumerate()
        .any(|(i, _)| errors[i].is_none() && samples[i].len() < n)
    {
        if rig.now() >= deadline {
            break;
        }
        rig.pump(SAMPLE_INTERVAL)?;
        for (i, c) in corners.iter().enumerate() {
            if errors[i].is_some() || samples[i].len() >= n {
                continue;
            }
            match rig.read_abs(c) {
                Ok(Some(s)) if last_at[i] != Some(s.at) => {
                    last_at[i] = Some(s.at);
                    samples[i].push(s.raw_rotations);
                    health[i] = worse(health[i], s.health);
                    obs.event(&Event::EncoderSample {
                        corner: &c.name,
                        index: samples[i].len(),
                        of: n,
                        raw_rotations: s.raw_rotations,
                        health: s.health.map(|h| match h {
                            MagnetHealth::Green => "green",
                            MagnetHealth::Orange => "orange",
                            MagnetHealth::Red => "red",
                            MagnetHealth::Invalid => "invalid",
                        }),
                    });
                }
                Ok(_) => {}
                Err(e @ (RigError::Encoder { .. } | RigError::Cancoder { .. })) => {
                    errors[i] = Some(e.to_string());
                }
                Err(e) => return Err(e),
            }
        }
    }

    let mut out = Vec::new();
    let mut errs = Vec::new();
    for (i, c) in corners.iter().enumerate() {
        if let Some(e) = &errors[i] {
            errs.push(e.clone());
            continue;
        }
        match assess(c, &samples[i], health[i], device_cfg[i].as_ref(), n) {
            Some(r) => out.push(r),
            None => errs.push(format!("{}: no samples", c.name)),
        }
    }
    Ok(OffsetsReport {
        schema: 1,
        corners: out,
        errors: errs,
    })
}

/// Each CANcoder corner's device-resident configuration (`None` for other encoders); a CANcoder
/// whose configuration cannot be read gets its error in `errors`.
fn device_configs(
    rig: &mut Rig<'_>,
    corners: &[&Corner],
    errors: &mut [Option<String>],
) -> Vec<Option<MagnetConfig>> {
    let mut device_cfg: Vec<Option<MagnetConfig>> = vec![None; corners.len()];
    for (i, c) in corners.iter().enumerate() {
        if let Encoder::Cancoder { id } = c.encoder
            && let Some(b) = rig.cancoders()
        {
            match b.config(id) {
                Ok(cfg) => device_cfg[i] = Some(cfg),
                Err(source) => {
                    errors[i] = Some(
                        RigError::Cancoder {
                            corner: c.name.clone(),
                            source,
                        }
                        .to_string(),
                    );
                }
            }
        }
    }
    device_cfg
}

/// The warning when a CANcoder's `MagnetOffset` is not what the module's `offset_convention`
/// needs (0 under `profile`; minus the raw forward reading under `device`).
fn magnet_offset_warning(c: &Corner, cfg: &MagnetConfig) -> Option<String> {
    let Encoder::Cancoder { id } = c.encoder else {
        return None;
    };
    let stored = cfg.magnet_offset_rotations;
    let want = match c.calibration.offset_convention {
        OffsetConvention::Profile => 0.0,
        OffsetConvention::Device => {
            model::device_offset_for_forward_reading(c.calibration.offset_rotations()?)
        }
    };
    (!model::offsets_agree(stored, want)).then(|| {
        format!(
            "CANcoder {id}'s MagnetOffset is {stored:.4} rot, but offset_convention = \"{}\" \
             needs {want:.4}: measured the raw reading without it, but the robot reads this \
             module wrongly until they agree: run again with --write --write-device to keep \
             the offset in the device, or set MagnetOffset to {want:.4} in Tuner X",
            c.calibration.offset_convention.name()
        )
    })
}

/// One corner's offset, spread and warnings from its samples.
fn assess(
    c: &Corner,
    samples: &[f64],
    health: Option<MagnetHealth>,
    device_cfg: Option<&MagnetConfig>,
    n: usize,
) -> Option<CornerOffset> {
    // The rig reports CANcoder readings plus the offset the profile says the device holds
    // (`Rig::read_abs`); with the device's real `MagnetOffset` at hand, recover what the device
    // read and the true raw reading (the device's reading minus its `MagnetOffset`).
    let assumed = match c.calibration.offset_convention {
        OffsetConvention::Device => c.calibration.offset_rotations().unwrap_or(0.0),
        OffsetConvention::Profile => 0.0,
    };
    let device_reading = device_cfg.and_then(|_| {
        let readings: Vec<f64> = samples.iter().map(|s| s - assumed).collect();
        circular_median(&readings).map(|(r, _)| if r >= 0.5 { r - 1.0 } else { r })
    });
    let raw: Vec<f64> = match device_cfg {
        Some(cfg) => samples
            .iter()
            .map(|s| wrap_unit(s - assumed - cfg.magnet_offset_rotations))
            .collect(),
        None => samples.to_vec(),
    };
    let (offset, spread) = circular_median(&raw)?;
    let spread_deg = spread * 360.0;
    let mut warnings = Vec::new();
    if samples.len() < n {
        warnings.push(format!(
            "only {} of {n} samples arrived: the encoder is slow or dropping out",
            samples.len()
        ));
    }
    if spread_deg > LARGE_SPREAD_DEG {
        warnings.push(format!(
            "spread {spread_deg:.2}° is more than {LARGE_SPREAD_DEG}°: the wheel moved, the \
             magnet is loose, or the encoder is noisy; hold the wheel still and measure again"
        ));
    }
    if offset == 0.0 {
        warnings.push(
            "the offset is exactly 0: an encoder that was zeroed in the device (or never \
             reports) reads exactly 0; check the device's own offset setting"
                .into(),
        );
    }
    match health {
        Some(MagnetHealth::Orange) => warnings.push(
            "magnet health orange (reduced accuracy): check the magnet's distance from the \
             sensor"
                .into(),
        ),
        Some(MagnetHealth::Red) => warnings.push(
            "magnet health red: the magnet is too close, too far or missing; the reading \
             cannot be trusted"
                .into(),
        ),
        // Through a SPARK's data port the only health there is: a duty-cycle signal or none.
        Some(MagnetHealth::Invalid) if c.encoder == Encoder::SparkDutyCycle => {
            warnings.push(format!(
                "SPARK {} hears no duty-cycle signal on its data port: the absolute encoder is \
             unplugged or unpowered, so these readings mean nothing",
                c.spin_id
            ));
        }
        Some(MagnetHealth::Invalid) => {
            warnings.push("magnet health could not be determined".into());
        }
        _ => {}
    }
    if let Some(w) = device_cfg.and_then(|cfg| magnet_offset_warning(c, cfg)) {
        warnings.push(w);
    }
    let prev = c.calibration.offset_rotations();
    let change = prev.map(|p| {
        let d = (offset - p).rem_euclid(1.0);
        (if d > 0.5 { d - 1.0 } else { d }) * 360.0
    });
    if let Some(d) = change
        && d.abs() > CHANGE_WARN_DEG
    {
        warnings.push(format!(
            "{d:+.1}° from the profile's offset: were the wheels really facing forward? A \
             module swap or a slipped magnet also does this"
        ));
    }
    Some(CornerOffset {
        corner: c.name.clone(),
        module: c.module.clone(),
        offset_rotations: offset,
        offset_deg: offset * 360.0,
        spread_deg,
        samples: samples.len(),
        magnet_health: health,
        profile_offset_rotations: prev,
        change_deg: change,
        magnet_offset_rotations: device_cfg.map(|c| c.magnet_offset_rotations),
        device_reading_rotations: device_reading,
        warnings,
    })
}

/// What `--write` changed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Written {
    pub path: String,
    pub corners: Vec<String>,
    /// `false` when the file already held these values.
    pub changed: bool,
}

/// Records every measured corner's offset in the profile at `path` (the installed module's
/// `offset_rotations`, plus a history entry), atomically; nothing is written if any corner
/// fails.
pub fn write_offsets(path: &Path, report: &OffsetsReport) -> Result<Written, EditError> {
    write_offsets_with(path, report, &[])
}

/// As [`write_offsets`], and records `offset_convention = "device"` for the modules at
/// `device_corners` (whose CANcoders now hold the offset: [`write_device_offsets`]), in the same
/// atomic edit, so the offset is applied exactly once.
pub fn write_offsets_with(
    path: &Path,
    report: &OffsetsReport,
    device_corners: &[String],
) -> Result<Written, EditError> {
    let mut ed = ProfileEditor::open(path)?;
    let at = edit::now_utc();
    let mut names = Vec::new();
    for c in &report.corners {
        ed.record_offset(&c.corner, c.offset_rotations, c.spread_deg, &at)?;
        if device_corners.contains(&c.corner) {
            ed.set_offset_convention(&c.corner, OffsetConvention::Device)?;
        }
        names.push(c.corner.clone());
    }
    let changed = ed.save()?;
    Ok(Written {
        path: path.display().to_string(),
        corners: names,
        changed,
    })
}

/// One CANcoder's `MagnetOffset` written by `offsets --write-device`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeviceWritten {
    pub corner: String,
    /// The CANcoder's CAN ID.
    pub id: u8,
    /// What the device held before, rotations.
    pub previous_magnet_offset_rotations: f64,
    /// What it holds now, read back: [`model::device_offset_for_forward_reading`] of the
    /// measured raw reading (the profile's `device` convention), rotations.
    pub magnet_offset_rotations: f64,
    /// What the CANcoder reads after the write, wheel still forward: about 0, rotations.
    pub reading_after_rotations: f64,
}

/// Whether corner `c`'s encoder can take `--write-device`: the CANcoder's ID, or why not.
pub fn device_offset_target(c: &Corner) -> Result<u8, String> {
    match c.encoder {
        Encoder::Cancoder { id } => Ok(id),
        other => Err(format!(
            "{}: its encoder is a {} — --write-device writes a CTRE CANcoder's MagnetOffset only",
            c.name,
            other.name()
        )),
    }
}

/// Writes each measured corner's offset into its CANcoder's `MagnetOffset` (the profile's
/// `device` convention: minus the raw reading at forward, so the device then reads 0 there),
/// reads it back, and checks that the wheel — still facing forward — now reads about 0.
///
/// All or nothing: when any corner fails, every CANcoder already written gets its previous
/// `MagnetOffset` back, and the error says so (and names any that could not be restored).
pub fn write_device_offsets(
    b: &mut dyn CancoderBackend,
    profile: &Profile,
    report: &OffsetsReport,
) -> Result<Vec<DeviceWritten>, String> {
    let mut done: Vec<DeviceWritten> = Vec::new();
    for c in &report.corners {
        let result = write_one(b, profile, c);
        match result {
            Ok(w) => done.push(w),
            Err((e, partly)) => {
                if let Some(w) = partly {
                    done.push(w);
                }
                let failed = restore_device_offsets(b, &done);
                let mut msg = format!("{}: {e}; nothing was written to the profile", c.corner);
                if !done.is_empty() {
                    msg += if failed.is_empty() {
                        "; the CANcoders already written have their previous MagnetOffset back"
                    } else {
                        "; could NOT restore the previous MagnetOffset of: "
                    };
                    msg += &failed.join("; ");
                }
                return Err(msg);
            }
        }
    }
    Ok(done)
}

/// Writes one corner; on failure after the device was changed, also returns what to restore.
fn write_one(
    b: &mut dyn CancoderBackend,
    profile: &Profile,
    c: &CornerOffset,
) -> Result<DeviceWritten, (String, Option<DeviceWritten>)> {
    let corner = profile
        .corner(&c.corner)
        .ok_or_else(|| (format!("no corner `{}` in the profile", c.corner), None))?;
    let id = device_offset_target(corner).map_err(|e| (e, None))?;
    let ctre = |e: CtreError| e.to_string();
    let before = b.config(id).map_err(|e| (ctre(e), None))?;
    let offset = model::device_offset_for_forward_reading(c.offset_rotations);
    let mut w = DeviceWritten {
        corner: c.corner.clone(),
        id,
        previous_magnet_offset_rotations: before.magnet_offset_rotations,
        magnet_offset_rotations: offset,
        reading_after_rotations: f64::NAN,
    };
    if let Err(e) = b.write_magnet_offset(id, offset) {
        return Err((ctre(e), Some(w)));
    }
    let after = match b.config(id) {
        Ok(cfg) => cfg.magnet_offset_rotations,
        Err(e) => return Err((ctre(e), Some(w))),
    };
    w.magnet_offset_rotations = after;
    if !model::offsets_agree(after, offset) {
        return Err((
            format!("CANcoder {id}: wrote MagnetOffset {offset:.6} but read back {after:.6}"),
            Some(w),
        ));
    }
    let reading = match b.read(id) {
        Ok(r) => r.absolute_position_rotations,
        Err(e) => return Err((ctre(e), Some(w))),
    };
    let signed = (reading + 0.5).rem_euclid(1.0) - 0.5;
    w.reading_after_rotations = signed;
    // Two counts, or the measurement's own spread if larger (a noisy encoder).
    let tolerance = (2.0 * model::ROTATIONS_PER_COUNT).max(c.spread_deg / 360.0);
    if signed.abs() > tolerance {
        return Err((
            format!(
                "CANcoder {id}: after writing MagnetOffset {after:.4} it reads {signed:+.4} rot, \
                 not 0: did the wheel move? Face it forward and run again"
            ),
            Some(w),
        ));
    }
    Ok(w)
}

/// `offsets --write [--write-device]`: with `write_device`, each measured corner's CANcoder
/// first ([`write_device_offsets`], all or nothing), then the profile at `path` in one atomic
/// edit ([`write_offsets_with`]). When the profile cannot be written, the CANcoders already
/// written get their previous `MagnetOffset` back, so a device never keeps an offset the profile
/// does not know about (it would be applied twice, or not at all).
pub fn write_calibration(
    mut cancoders: Option<&mut dyn CancoderBackend>,
    profile: &Profile,
    path: &Path,
    report: &OffsetsReport,
    write_device: bool,
) -> Result<(Written, Vec<DeviceWritten>), String> {
    let mut device_written = Vec::new();
    if write_device {
        let b = cancoders
            .as_deref_mut()
            .ok_or("--write-device: no CANcoder backend")?;
        device_written =
            write_device_offsets(b, profile, report).map_err(|e| format!("--write-device: {e}"))?;
    }
    let device_corners: Vec<String> = device_written.iter().map(|w| w.corner.clone()).collect();
    match write_offsets_with(path, report, &device_corners) {
        Ok(w) => Ok((w, device_written)),
        Err(e) => {
            let mut msg = e.to_string();
            if let Some(b) = cancoders
                && !device_written.is_empty()
            {
                let failed = restore_device_offsets(b, &device_written);
                msg += if failed.is_empty() {
                    "; the CANcoders' previous MagnetOffset was restored"
                } else {
                    "; could NOT restore the previous MagnetOffset of: "
                };
                msg += &failed.join("; ");
            }
            Err(msg)
        }
    }
}

/// Puts back each written CANcoder's previous `MagnetOffset`; returns what could not be restored.
pub fn restore_device_offsets(
    b: &mut dyn CancoderBackend,
    written: &[DeviceWritten],
) -> Vec<String> {
    let mut failed = Vec::new();
    for w in written {
        if let Err(e) = b.write_magnet_offset(w.id, w.previous_magnet_offset_rotations) {
            failed.push(format!(
                "{} (CANcoder {}: set MagnetOffset to {:.6} in Tuner X): {e}",
                w.corner, w.id, w.previous_magnet_offset_rotations
            ));
        }
    }
    failed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circular_median_straddles_zero() {
        let (m, s) = circular_median(&[0.99, 0.995, 0.0, 0.005, 0.01]).unwrap();
        assert!(m.abs() < 1e-9 || (m - 1.0).abs() < 1e-9, "{m}");
        assert!((s - 0.02).abs() < 1e-9);
        let (m, _) = circular_median(&[0.25, 0.26, 0.24, 0.9]).unwrap();
        assert!((m - 0.25).abs() < 0.006, "{m}");
        assert!(circular_median(&[]).is_none());
    }
}
