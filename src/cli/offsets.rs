//! `swerve offsets`: measure (and record) each module's absolute-encoder offset.

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use crate::input::{self, limits};
use anyhow::{Context, Result, bail};
use clap::Args;

use super::common::{BusArgs, CornerArgs, Session, print_json, status};
use crate::bringup::offsets::{self, OffsetsOptions};

/// Measure each module's absolute-encoder offset with the wheels forward (--write records).
///
/// With every wheel facing forward (bevel gears as your profile says), read each corner's
/// absolute encoder N times: circular median (the offset), spread, magnet health, warnings.
/// `--write` records each offset into the installed module's entry of the profile, appending
/// a history line (the file is edited atomically, comments kept, the old one saved as .bak).
///
/// `--write --write-device` also writes each offset into the CANcoder itself (MagnetOffset =
/// minus the raw reading, so the wheel then reads 0 facing forward), reads it back, and records
/// offset_convention = "device" for that module so the offset is applied once, by the device.
/// The profile's offset_rotations stays the raw reading with the wheel forward. CANcoders only.
///
/// Nothing moves. Exit 0: measured, no warnings; 1: warnings; 2: could not measure.
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Examples:\n  swerve offsets --profile robot.toml\n  swerve offsets --profile robot.toml --samples 200 --write\n  swerve offsets --sim --json"
)]
pub struct OffsetsArgs {
    #[command(flatten)]
    pub bus: BusArgs,

    /// Samples per corner.
    #[arg(long, value_name = "N", default_value_t = offsets::DEFAULT_SAMPLES, value_parser = input::flag_usize(&limits::OFFSETS_SAMPLES))]
    pub samples: usize,

    /// Record the offsets in the profile file (./swerve.toml, or --profile PATH).
    #[arg(long)]
    pub write: bool,

    /// With --write: also write each offset into the CANcoder's MagnetOffset and record
    /// offset_convention = "device" for the module (CTRE CANcoders only).
    #[arg(long)]
    pub write_device: bool,

    #[command(flatten)]
    pub corners: CornerArgs,

    /// Also write a self-contained HTML report of the offsets to FILE.
    #[arg(long, value_name = "FILE.html")]
    pub report: Option<std::path::PathBuf>,
}

#[allow(clippy::too_many_lines)] // measure, write, report (text, JSON, HTML)
pub fn run(args: &OffsetsArgs) -> Result<u8> {
    if args.write
        && super::common::choose_profile(args.bus.profile.as_deref(), args.bus.sim)?
            .path()
            .is_none()
    {
        bail!(
            "--write records into a profile file, and the built-in seed robot has none: create \
             one with `swerve profile new --from a05annex-mk4 --name \"My robot\" swerve.toml` \
             (it is used from then on in this folder), or pass --profile PATH"
        );
    }
    if args.write_device && !args.write {
        bail!(
            "--write-device writes the offsets into the CANcoders and records them in the profile: \
             add --write"
        );
    }
    let mut s = Session::open(&args.bus)?;
    if args.write_device {
        check_write_device(&mut s, args)?;
    }
    if s.sim.is_some() {
        eprintln!("simulated: every wheel is turned to face forward by hand first");
        s.sim_align_by_hand();
    }
    let mut progress = s.progress();
    let opts = OffsetsOptions {
        samples: args.samples,
        corners: args.corners.corners(),
    };
    let interactive = s.output.interactive();
    let title = format!("swerve offsets — {}", s.profile.robot.name);
    // The live view (src/tui/procedures.rs) on a terminal; progress lines otherwise.
    let report = crate::tui::procedures::observe(
        interactive,
        crate::tui::procedures::Procedure::Offsets,
        &title,
        &mut progress,
        |obs| s.with_rig(|rig| offsets::offsets(rig, &opts, obs)),
        |_, _| {},
    )??;
    if let Some(path) = &args.report {
        super::report::write(path, &super::report::offsets_html(&s.profile, &report))?;
    }
    let (written, device_written) = if args.write && report.errors.is_empty() {
        write(&mut s, args, &report)?
    } else {
        (None, Vec::new())
    };
    if s.output.is_json() {
        let mut v = serde_json::to_value(&report)?;
        if let Some(w) = &written {
            v["written"] = serde_json::to_value(w)?;
        }
        if args.write_device {
            v["device_written"] = serde_json::to_value(&device_written)?;
        }
        print_json(&v)?;
    } else {
        println!(
            "{:<12} {:<10} {:>9} {:>8} {:>8} {:>8}  MAGNET",
            "CORNER", "MODULE", "ROTATIONS", "DEGREES", "SPREAD", "CHANGE"
        );
        for c in &report.corners {
            println!(
                "{:<12} {:<10} {:>9.4} {:>7.2}° {:>7.2}° {:>8}  {}",
                c.corner,
                c.module,
                c.offset_rotations,
                c.offset_deg,
                c.spread_deg,
                c.change_deg
                    .map_or_else(|| "-".into(), |d| format!("{d:+.2}°")),
                c.magnet_health
                    .map_or_else(|| "-".into(), |h| h.to_string())
            );
            for w in &c.warnings {
                println!("  warning: {w}");
            }
        }
        for e in &report.errors {
            println!("error: {e}");
        }
        print_device_written(&device_written);
        match &written {
            Some(w) if w.changed => println!(
                "wrote {} offsets to {} (previous version saved as {}.bak)",
                w.corners.len(),
                w.path,
                w.path
            ),
            Some(w) => println!("{} already holds these offsets", w.path),
            None if args.write => println!("nothing written: some corners could not be read"),
            None => println!("not written: run again with --write to record them"),
        }
    }
    if !report.errors.is_empty() {
        return Ok(super::EXIT_ERROR);
    }
    Ok(status(report.ok()))
}

/// `--write` (and `--write-device`): the CANcoders first, then the profile; when the profile
/// cannot be written the CANcoders get their previous `MagnetOffset` back
/// ([`offsets::write_calibration`]).
fn write(
    s: &mut Session,
    args: &OffsetsArgs,
    report: &offsets::OffsetsReport,
) -> Result<(Option<offsets::Written>, Vec<offsets::DeviceWritten>)> {
    let path = s
        .profile_path
        .clone()
        .context("--write needs a profile file")?;
    if !args.write_device {
        warn_device_convention_left_behind(&s.profile, report);
    }
    let cancoders = s
        .cancoders
        .as_deref_mut()
        .map(|b| b as &mut dyn crate::devices::ctre_phoenix::CancoderBackend);
    let (w, device_written) =
        offsets::write_calibration(cancoders, &s.profile, &path, report, args.write_device)
            .map_err(|e| anyhow::anyhow!(e))?;
    Ok((Some(w), device_written))
}

/// `--write-device` writes CANcoders only, and needs CTRE's runtime: refuse before measuring.
fn check_write_device(s: &mut Session, args: &OffsetsArgs) -> Result<()> {
    let not_cancoders: Vec<String> = s
        .profile
        .corners
        .iter()
        .filter(|c| {
            let want = args.corners.corners();
            want.is_empty() || want.contains(&c.name)
        })
        .filter_map(|c| offsets::device_offset_target(c).err())
        .collect();
    if !not_cancoders.is_empty() {
        bail!(
            "--write-device: {}; leave --write-device off for these (or pick CANcoder \
             corners with --corner)",
            not_cancoders.join("; ")
        );
    }
    s.cancoders_mut()?;
    Ok(())
}

fn print_device_written(device_written: &[offsets::DeviceWritten]) {
    for w in device_written {
        println!(
            "{}: CANcoder {} MagnetOffset {:+.4} -> {:+.4} rot (read back), now reads {:+.4} \
             facing forward; offset_convention = \"device\"",
            w.corner,
            w.id,
            w.previous_magnet_offset_rotations,
            w.magnet_offset_rotations,
            w.reading_after_rotations
        );
    }
}

/// `--write` alone records a new raw reading; a module whose offset lives in its CANcoder
/// (`offset_convention = "device"`) then disagrees with the device until `--write-device`.
fn warn_device_convention_left_behind(
    p: &crate::profile::Profile,
    report: &offsets::OffsetsReport,
) {
    use crate::devices::ctre_phoenix::model;
    for c in &report.corners {
        let device = p.corner(&c.corner).is_some_and(|pc| {
            pc.calibration.offset_convention == crate::profile::OffsetConvention::Device
        });
        if let (true, Some(m)) = (device, c.magnet_offset_rotations) {
            let want = model::device_offset_for_forward_reading(c.offset_rotations);
            if !model::offsets_agree(m, want) {
                eprintln!(
                    "warning: {}: offset_convention = \"device\", and its CANcoder holds \
                     MagnetOffset {m:.4}, not {want:.4} for the new offset: run again with \
                     --write --write-device so the device holds the new offset",
                    c.corner
                );
            }
        }
    }
}
