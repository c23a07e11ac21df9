//! `swerve doctor`: the laptop and the bus before bring-up, with the exact fix for each problem.
//!
//! This face gathers the [`Inputs`] (netlink, probe's passive listen, CTRE's runtime search, the
//! navX's port, the profile, the counters the last run left in the state file), runs the pure
//! [`doctor::diagnose`], applies what `--fix` may, and prints one screen (or `--json`).

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use crate::input::{self, limits};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use serde::Serialize;

use super::common::{ProgressLines, SEED_PROFILE, SEED_PROFILE_NAME, print_json, status};
use super::profile::DEFAULT_PROFILE;
use crate::bringup::doctor::{
    self, Check, Counters, FixAction, Inputs, ListenSummary, ProfileSummary, Report, RuntimeLookup,
    Status, port,
};
use crate::bringup::probe;
use crate::bringup::rig::Rig;
use crate::bringup::safety::{ArmGuard, StopFlag};
use crate::can::netlink::{self, LinkDescription, NetlinkError};
use crate::can::socketcan::SocketCanBus;
use crate::devices::ctre_phoenix::phoenix::{Search, Target, runtime_version};
use crate::profile::{self, Profile};

/// The environment variable naming the directory for doctor's state file (default
/// $XDG_STATE_HOME/swerve, else ~/.local/state/swerve).
pub const ENV_STATE_DIR: &str = "SWERVE_STATE_DIR";
/// The state file: the counters of the last run, per interface.
const STATE_FILE: &str = "doctor-counters.json";

/// Check this laptop and the CAN bus before bring-up: every problem with the command that fixes it.
///
/// One screen of checks, each PASS / WARN / FAIL / skip: the interface (exists, is a CAN
/// interface, which kind: adapter, vcan, CANivore), up, bit rate 1 Mbit/s, restart-ms set,
/// txqueuelen at least what the profile's traffic needs (the derivation is shown), controller
/// state ERROR-ACTIVE and its modes, bus-off and error counts and RX overruns since the last
/// doctor run, a short passive listen (traffic, bus load, a roboRIO heartbeat), CTRE's Phoenix 6
/// runtime when the profile has CTRE devices (where, which version), the navX's serial port
/// (there, readable and writable by you, not held by ModemManager or another process), and the
/// profile (found, valid, every corner calibrated).
///
/// Interfaces are read through the kernel's netlink interface; nothing is sent on the bus.
/// --fix applies the interface fixes (bit rate and restart-ms, up, txqueuelen, a bus-off restart,
/// a missing vcan) and checks again; those need CAP_NET_ADMIN, so without root it prints the sudo
/// commands instead. Counters are kept between runs in $SWERVE_STATE_DIR (default
/// ~/.local/state/swerve) so a second run shows only what is new.
///
/// Exit 0: every check passed (or was skipped); 1: a warning or a failure; 2: doctor could not
/// run (usage, no netlink).
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Examples:\n  swerve doctor --profile robot.toml\n  swerve doctor -i can0 --fix\n  swerve doctor -i vcan0 --json\n  swerve doctor --profile robot.toml --gyro-port /dev/serial/by-id/usb-*Kauai*"
)]
pub struct DoctorArgs {
    /// The robot profile (TOML) [default: ./swerve.toml]. The profile used is named on stderr.
    #[arg(long, env = "SWERVE_PROFILE", value_name = "PATH", value_parser = super::common::profile_path)]
    pub profile: Option<PathBuf>,

    /// The CAN interface to check [default: the profile's bus.interface, else can0].
    #[arg(short = 'i', long, env = "SWERVE_IFACE", value_name = "IFACE", value_parser = super::common::iface_name)]
    pub iface: Option<String>,

    /// Print one JSON document on stdout instead of text.
    #[arg(long)]
    pub json: bool,

    /// Apply the fixes doctor can (interface settings; need root), then check again.
    #[arg(long)]
    pub fix: bool,

    /// Seconds to listen passively on the bus.
    #[arg(long, value_name = "SECS", default_value_t = 1.0, value_parser = input::flag(&limits::DOCTOR_LISTEN_S))]
    pub listen: f64,

    /// The navX's serial port, e.g. /dev/ttyACM0 or its /dev/serial/by-id/ name (checked when
    /// the profile's gyro is a navX) [default: the profile's gyro.port, else the navX found by
    /// its USB IDs 0483:5740].
    #[arg(long, value_name = "PATH")]
    pub gyro_port: Option<PathBuf>,

    /// Write what doctor read (interfaces, listen, runtime search, port, profile) to FILE as
    /// JSON, for a bug report or to replay with --replay.
    #[arg(long, value_name = "FILE")]
    pub save_inputs: Option<PathBuf>,

    /// Diagnose inputs saved with --save-inputs instead of this machine (nothing is read or
    /// changed).
    #[arg(long, value_name = "FILE", conflicts_with_all = ["fix", "save_inputs"])]
    pub replay: Option<PathBuf>,
}

/// What `--fix` did about one problem.
#[derive(Debug, Clone, Serialize)]
pub struct FixOutcome {
    pub action: FixAction,
    pub commands: Vec<String>,
    /// `applied`, `failed`, or `needs_root`.
    pub result: &'static str,
    pub error: Option<String>,
}

/// The JSON document: the report and what `--fix` did.
#[derive(Debug, Serialize)]
struct Output<'a> {
    #[serde(flatten)]
    report: &'a Report,
    fixes: &'a [FixOutcome],
    ok: bool,
}

pub fn run(args: &DoctorArgs) -> Result<u8> {
    if let Some(path) = &args.replay {
        let text = crate::input::file::read_text(path, &crate::input::file::JSON)?;
        let inputs: Inputs = serde_json::from_str(&text)
            .map_err(|e| anyhow!("{}:{}:{}: {e}", path.display(), e.line(), e.column()))?;
        let report = doctor::diagnose(&inputs);
        show(args, &report, &[])?;
        return Ok(status(report.ok()));
    }
    let stop = StopFlag::install().unwrap_or_else(|e| {
        eprintln!("warning: {e}");
        StopFlag::new()
    });
    let mut progress = if args.json || std::env::var_os("SWERVE_QUIET").is_some() {
        ProgressLines::quiet()
    } else {
        ProgressLines::new()
    };
    let listen = limits::DOCTOR_LISTEN_S
        .duration(args.listen)
        .map_err(|e| anyhow!("--listen: {e}"))?;
    let path = profile_path(args);
    eprintln!(
        "profile: {}{}",
        super::common::display_path(&path),
        if path.is_file() { "" } else { " (not found)" }
    );
    let mut inputs = gather(args, listen, &stop, &mut progress)?;
    let mut report = doctor::diagnose(&inputs);
    let mut fixes = Vec::new();
    if args.fix {
        fixes = apply(&report);
        if fixes.iter().any(|f| f.result == "applied") {
            inputs = gather(args, listen, &stop, &mut progress)?;
            report = doctor::diagnose(&inputs);
        }
    }
    if let Some(link) = inputs.link().filter(|l| l.is_can())
        && let Err(e) = save_counters(
            &Counters::of(
                inputs.after_listen.as_ref().unwrap_or(link),
                inputs.now_unix_s,
            ),
            &inputs.iface,
        )
    {
        eprintln!("warning: cannot record the counters for the next run: {e:#}");
    }
    if let Some(path) = &args.save_inputs {
        let text = serde_json::to_string_pretty(&inputs).context("cannot encode the inputs")?;
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, text + "\n")
            .and_then(|()| std::fs::rename(&tmp, path))
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    show(args, &report, &fixes)?;
    Ok(status(report.ok()))
}

/// The profile doctor looks at: --profile / SWERVE_PROFILE, else ./swerve.toml.
fn profile_path(args: &DoctorArgs) -> PathBuf {
    args.profile
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_PROFILE))
}

/// Everything doctor reads. The listen's rig runs over the profile, or the seed robot when there is
/// none (the listen itself needs only a bit rate).
fn gather(
    args: &DoctorArgs,
    listen: Duration,
    stop: &StopFlag,
    obs: &mut ProgressLines,
) -> Result<Inputs> {
    let path = profile_path(args);
    let loaded = profile::load(&path);
    let summary = ProfileSummary::from_load(&path, &loaded);
    let profile = match loaded {
        Ok(l) => l.profile,
        Err(_) => profile::check_text(SEED_PROFILE, SEED_PROFILE_NAME)
            .0
            .ok_or_else(|| anyhow!("the built-in profile is invalid"))?,
    };
    let iface = args
        .iface
        .clone()
        .or_else(|| summary.interface.clone())
        .unwrap_or_else(|| "can0".to_string());
    check_iface_name(&iface)?;
    let mut inputs = look(&iface, &profile, summary, listen, stop, obs)?;
    if inputs.profile.navx {
        // --gyro-port, else the profile's `gyro.port`, else the one navX found by its USB IDs
        // (as `swerve gyro` and `drive` find it).
        let navx_port = args
            .gyro_port
            .clone()
            .or_else(|| profile.gyro.port.as_ref().map(PathBuf::from))
            .or_else(|| {
                crate::serial::discover::find_one(
                    std::path::Path::new("/sys"),
                    crate::devices::navx::USB_VENDOR_ID,
                    crate::devices::navx::USB_PRODUCT_ID,
                    "navX",
                    "gyro.port",
                )
                .ok()
                .map(|f| f.port)
            });
        inputs.gyro_port = navx_port.as_deref().map(port::inspect);
    }
    Ok(inputs)
}

fn check_iface_name(iface: &str) -> Result<()> {
    if crate::can::socketcan::valid_name(iface) {
        Ok(())
    } else {
        bail!(
            "-i {iface:?}: not a valid interface name (1–15 characters, no spaces or `/`; e.g. can0)"
        )
    }
}

/// The interfaces, the listen, the runtime search and the previous counters.
fn look(
    iface: &str,
    profile: &Profile,
    summary: ProfileSummary,
    listen: Duration,
    stop: &StopFlag,
    obs: &mut ProgressLines,
) -> Result<Inputs> {
    let links = netlink::links()
        .map_err(|e| anyhow!("cannot ask the kernel about network interfaces (netlink): {e}"))?;
    let link = links.iter().find(|l| l.name == iface).cloned();
    let mut inputs = Inputs {
        iface: iface.to_string(),
        links,
        now_unix_s: SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs()),
        previous: load_counters(iface),
        profile: summary,
        ..Inputs::default()
    };
    if let Some(l) = link.filter(|l| l.is_can() && l.up) {
        let bitrate = l
            .can
            .and_then(|c| c.bitrate)
            .unwrap_or(profile.bus.bitrate_bps);
        match listen_on(iface, profile, listen, bitrate, stop, obs) {
            Ok(s) => inputs.listen = Some(s),
            Err(e) => inputs.listen_error = Some(format!("{e:#}")),
        }
        inputs.after_listen = netlink::link(iface).ok();
    }
    if !inputs.profile.ctre_devices.is_empty() {
        inputs.phoenix = Some(match Search::from_environment().locate(Target::Hardware) {
            Ok((lib, source)) => RuntimeLookup {
                version: runtime_version(&lib),
                library: Some(lib.display().to_string()),
                source: Some(source.describe().to_string()),
                error: None,
            },
            Err(e) => RuntimeLookup {
                error: Some(e.to_string()),
                ..RuntimeLookup::default()
            },
        });
    }
    Ok(inputs)
}

/// Probe's passive listen on `iface`.
fn listen_on(
    iface: &str,
    profile: &Profile,
    listen: Duration,
    bitrate: u32,
    stop: &StopFlag,
    obs: &mut ProgressLines,
) -> Result<ListenSummary> {
    let mut bus = SocketCanBus::open(iface).map_err(|e| anyhow!("{e}"))?;
    // No SPARK may be enabled through this guard: doctor only listens.
    let guard = ArmGuard::new(&mut bus, &[], stop.clone());
    let mut rig = Rig::new(guard, profile, None);
    let heard = probe::listen(&mut rig, listen, bitrate, obs).map_err(|e| anyhow!("{e}"))?;
    Ok(ListenSummary::from_heard(&heard, bitrate))
}

/// Applies every fix `report` offers, in order. Without `CAP_NET_ADMIN` none is tried: each
/// says it needs root.
fn apply(report: &Report) -> Vec<FixOutcome> {
    let actions = report.actions();
    let root = netlink::have_net_admin() != Some(false);
    let mut out = Vec::new();
    for (action, commands) in actions {
        let mut outcome = FixOutcome {
            action,
            commands,
            result: "needs_root",
            error: None,
        };
        if root {
            let link = report.link.clone().unwrap_or_else(|| LinkDescription {
                name: report.interface.clone(),
                ..LinkDescription::default()
            });
            // Re-read the interface: an earlier fix may have brought it up or down.
            let link = netlink::link(&link.name).unwrap_or(link);
            let r = match action {
                FixAction::CreateVcan => {
                    netlink::create_vcan(&report.interface, doctor::RECOMMENDED_TXQUEUELEN)
                }
                FixAction::ConfigureCan {
                    bitrate,
                    restart_ms,
                } => netlink::configure_can(&link, bitrate, restart_ms),
                FixAction::BringUp => netlink::bring_up(&link),
                FixAction::RestartCan => netlink::restart_can(&link),
                FixAction::SetTxqueuelen { len } => netlink::set_txqueuelen(&link, len),
            };
            match r {
                Ok(()) => outcome.result = "applied",
                Err(NetlinkError::PermissionDenied { .. }) => {}
                Err(e) => {
                    outcome.result = "failed";
                    outcome.error = Some(e.to_string());
                }
            }
        }
        out.push(outcome);
    }
    out
}

fn show(args: &DoctorArgs, report: &Report, fixes: &[FixOutcome]) -> Result<()> {
    if args.json {
        return print_json(&Output {
            report,
            fixes,
            ok: report.ok(),
        });
    }
    let mut out = String::new();
    render(report, fixes, args.fix, &mut out);
    print!("{out}");
    Ok(())
}

/// The text screen.
pub fn render(report: &Report, fixes: &[FixOutcome], fixing: bool, out: &mut String) {
    use std::fmt::Write as _;
    let _ = writeln!(out, "swerve doctor: {}", report.interface);
    if !fixes.is_empty() {
        for f in fixes {
            let what = f.commands.join(" && ");
            let _ = match f.result {
                "applied" => writeln!(out, "fixed: {what}"),
                "failed" => writeln!(
                    out,
                    "fix FAILED: {what}: {}",
                    f.error.as_deref().unwrap_or("?")
                ),
                _ => writeln!(out, "not applied (needs CAP_NET_ADMIN): {what}"),
            };
        }
        if fixes.iter().any(|f| f.result == "applied") {
            let _ = writeln!(out, "checked again after the fixes:");
        }
    }
    // Consecutive skips for the same reason share a line; a fix already shown is named, not
    // repeated.
    let mut shown: Vec<(&[String], &str)> = Vec::new();
    let mut i = 0;
    while i < report.checks.len() {
        let c = &report.checks[i];
        let mut j = i + 1;
        while c.status == Status::Skip
            && report
                .checks
                .get(j)
                .is_some_and(|n| n.status == Status::Skip && n.summary == c.summary)
        {
            j += 1;
        }
        if j - i > 1 {
            let names: Vec<&str> = report.checks[i..j].iter().map(|c| c.name).collect();
            let _ = writeln!(out, "skip  {}: {}", names.join(", "), c.summary);
        } else {
            line(c, &shown, out);
            if let Some(f) = c.fix.as_ref().filter(|_| c.status.is_problem()) {
                shown.push((&f.commands, c.name));
            }
        }
        i = j;
    }
    let warns = report
        .checks
        .iter()
        .filter(|c| c.status == Status::Warn)
        .count();
    let fails = report
        .checks
        .iter()
        .filter(|c| c.status == Status::Fail)
        .count();
    if warns + fails == 0 {
        let _ = writeln!(out, "ok: ready for bring-up");
        return;
    }
    let plural = |n: usize, w: &str| format!("{n} {w}{}", if n == 1 { "" } else { "s" });
    let _ = write!(
        out,
        "{} ({}, {})",
        plural(warns + fails, "problem"),
        plural(fails, "failure"),
        plural(warns, "warning")
    );
    let auto = report.actions().len();
    let needs_root: Vec<&FixOutcome> = fixes.iter().filter(|f| f.result == "needs_root").collect();
    if !needs_root.is_empty() {
        let _ = writeln!(
            out,
            ". Interface settings need CAP_NET_ADMIN: run the fix commands above, or `sudo {} \
             doctor -i {} --fix`",
            std::env::current_exe()
                .ok()
                .map_or_else(|| "swerve".to_string(), |p| p.display().to_string()),
            report.interface
        );
    } else if auto > 0 && !fixing {
        let _ = writeln!(
            out,
            ". `swerve doctor -i {} --fix` applies {auto} of the fixes (as root)",
            report.interface
        );
    } else {
        let _ = writeln!(out, ".");
    }
}

/// Text width the details are wrapped to.
const WIDTH: usize = 100;

/// `text` broken into lines of at most `width` characters, at spaces (a longer word stays whole).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = Vec::new();
    let mut cur = String::new();
    for word in text.split(' ') {
        if !cur.is_empty() && cur.chars().count() + 1 + word.chars().count() > width {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(word);
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

fn line(c: &Check, shown: &[(&[String], &str)], out: &mut String) {
    use std::fmt::Write as _;
    let tag = match c.status {
        Status::Pass => "PASS",
        Status::Warn => "WARN",
        Status::Fail => "FAIL",
        Status::Skip => "skip",
    };
    let _ = writeln!(out, "{tag}  {:<16} {}", c.name, c.summary);
    if !c.status.is_problem() {
        return;
    }
    if let Some(d) = &c.detail {
        for l in d.lines() {
            for w in wrap(l, WIDTH - 6) {
                let _ = writeln!(out, "      {w}");
            }
        }
    }
    if let Some(f) = &c.fix {
        if let Some((_, first)) = shown
            .iter()
            .find(|(cmds, _)| *cmds == f.commands.as_slice())
        {
            let _ = writeln!(out, "      fix: the same as for {first} above");
            return;
        }
        for (i, cmd) in f.commands.iter().enumerate() {
            let _ = writeln!(out, "      {} {cmd}", if i == 0 { "fix:" } else { "    " });
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The state file: the counters of the last run, per interface.

pub(crate) fn state_dir() -> Option<PathBuf> {
    if let Some(d) = std::env::var_os(ENV_STATE_DIR).filter(|d| !d.is_empty()) {
        return Some(PathBuf::from(d));
    }
    if let Some(d) = std::env::var_os("XDG_STATE_HOME").filter(|d| !d.is_empty()) {
        return Some(Path::new(&d).join("swerve"));
    }
    std::env::var_os("HOME")
        .filter(|d| !d.is_empty())
        .map(|h| Path::new(&h).join(".local/state/swerve"))
}

fn read_state() -> BTreeMap<String, Counters> {
    state_dir()
        .and_then(|d| {
            crate::input::file::read_text(&d.join(STATE_FILE), &crate::input::file::JSON).ok()
        })
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default()
}

fn load_counters(iface: &str) -> Option<Counters> {
    read_state().remove(iface)
}

fn save_counters(c: &Counters, iface: &str) -> Result<()> {
    let dir = state_dir().ok_or_else(|| anyhow!("no HOME to keep it in"))?;
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut all = read_state();
    all.insert(iface.to_string(), *c);
    let path = dir.join(STATE_FILE);
    let tmp = dir.join(format!("{STATE_FILE}.tmp"));
    std::fs::write(&tmp, serde_json::to_string_pretty(&all)? + "\n")
        .and_then(|()| std::fs::rename(&tmp, &path))
        .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn details_wrap_at_spaces() {
        assert_eq!(wrap("aa bb cc", 5), ["aa bb", "cc"]);
        assert_eq!(wrap("a verylongword b", 4), ["a", "verylongword", "b"]);
        assert_eq!(wrap("", 10), [""]);
    }
}
