//! `swerve profile …`: create, check, show, swap modules in, and export robot profiles.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, Subcommand, ValueEnum};
use serde_json::json;

use super::{EXIT_ERROR, EXIT_OK};
use crate::profile::{self, EditError, LoadError, Profile, ProfileEditor, Report, export};

/// The profile used when neither `--profile` nor `SWERVE_PROFILE` is given.
pub use super::common::DEFAULT_PROFILE;

/// Built-in templates for `swerve profile new --from` (the shipped example profiles).
pub const TEMPLATES: &[(&str, &str, &str)] = &[
    (
        "a05annex-mk4",
        "SDS MK4 L2, NEO + SPARK MAX, CANcoders, navX (the seed robot)",
        include_str!("../../profiles/a05annex-mk4-2022.toml"),
    ),
    (
        "rev-maxswerve",
        "REV MAXSwerve, NEO / NEO 550 on SPARK MAX, Through Bore on the SPARK",
        include_str!("../../profiles/rev-maxswerve-example.toml"),
    ),
    (
        "redux-mk4i",
        "SDS MK4i L2, Vortex + SPARK Flex, Redux Canandmags and Canandgyro",
        include_str!("../../profiles/redux-mk4i-example.toml"),
    ),
    (
        "mk4i-kraken",
        "SDS MK4i L2, Kraken X60 (Talon FX), CANcoders, Pigeon 2 (CTRE, through Phoenix 6)",
        include_str!("../../profiles/mk4i-kraken-pigeon2.toml"),
    ),
];

/// Create, check, show, swap modules in, and export robot profiles
///
/// A robot profile is the TOML file that describes one robot: geometry, the CAN IDs wired at each
/// corner, and a library of physical modules with their calibration.
///
/// A module's calibration (absolute-encoder offset, inversions) belongs to the module, not the
/// corner, so a pre-calibrated spare can be swapped in with `swerve profile swap`. Every edit
/// keeps the file's comments and layout, is written atomically, and leaves the previous version
/// in PATH.bak.
///
/// Exit status: 0 success; 2 invalid profile, refused edit, or I/O error.
#[derive(Debug, Args)]
#[command(subcommand_required = true, arg_required_else_help = true)]
pub struct ProfileArgs {
    /// Profile file to use [default: ./swerve.toml]
    #[arg(long, global = true, env = "SWERVE_PROFILE", value_name = "PATH", value_parser = super::common::profile_path)]
    pub profile: Option<PathBuf>,
    /// Print one JSON object on stdout instead of text (diagnostics included)
    #[arg(long, global = true)]
    pub json: bool,
    /// Print every profile warning (by default they are shown once per change of the profile)
    #[arg(long, global = true)]
    pub verbose: bool,
    #[command(subcommand)]
    pub command: ProfileCommand,
}

#[derive(Debug, Subcommand)]
pub enum ProfileCommand {
    /// Write a commented starting profile, copied from a template with its calibration cleared
    ///
    /// Offsets and calibration history are removed (they belong to someone else's modules), and
    /// so is the template's description of its own robot: measure your own offsets with
    /// `swerve offsets --write`. The robot's name is --name, or asked for on a terminal.
    New {
        /// Built-in template name (see --list-templates) or path to an existing profile
        #[arg(long, value_name = "TEMPLATE", default_value = "a05annex-mk4")]
        from: String,
        /// Your robot's name (shown in every report) [default: asked on a terminal, else
        /// "unnamed robot"]
        #[allow(clippy::doc_link_with_quotes)] // --help text: no Markdown
        #[arg(long, value_name = "NAME")]
        name: Option<String>,
        /// List the built-in templates and exit
        #[arg(long)]
        list_templates: bool,
        /// Overwrite PATH if it exists (the old file is kept as PATH.bak)
        #[arg(long)]
        force: bool,
        /// Where to write the new profile [default: ./swerve.toml, the file every command
        /// uses when there is no --profile]
        #[arg(value_name = "PATH")]
        path: Option<PathBuf>,
    },
    /// Validate a profile: every problem at once, as `file:line:col` with the offending line
    ///
    /// Exits 0 when the profile is usable (warnings are printed but do not fail) and 2 when it
    /// is not. Warnings: an offset of exactly 0, a module never calibrated, a calibration whose
    /// samples spread widely, an offset that differs from its last recorded calibration.
    Check {
        /// Profile to check [default: --profile, then ./swerve.toml]
        #[arg(value_name = "PATH")]
        path: Option<PathBuf>,
    },
    /// Print the resolved robot: per corner the IDs, installed module, offset, inversions and
    /// position
    Show,
    /// Install a module from the library at a corner; its stored calibration applies at once
    ///
    /// The module that was there stays in the library as a spare. Refuses a module that has
    /// never been calibrated unless --force, and a module installed at another corner.
    Swap {
        /// Corner name, e.g. `front_left`
        corner: String,
        /// Serial of the library module to install
        module: String,
        /// Install a module even though it has never been calibrated
        #[arg(long)]
        force: bool,
        /// Show the change without writing the file
        #[arg(long)]
        dry_run: bool,
    },
    /// Turn the profile into what robot code consumes
    ///
    /// yagsl: YAGSL's configuration directory in its current (2026) format — swervedrive.json,
    /// modules/<corner>.json (absoluteEncoderOffset in degrees, locations in inches),
    /// modules/physicalproperties.json (gearing, the [spin]/[drive] current limits) and
    /// modules/pidfproperties.json (the [spin]/[drive] gains in YAGSL's units) — printed as one
    /// JSON object of file name → contents, or written under --out DIR (your robot project's
    /// src/main/deploy/swerve). What YAGSL cannot take from the profile (a navX on USB) is said
    /// on stderr.
    /// --yagsl-format 2025 writes last season's layout instead.
    /// wpilib-java: a constants class (offsets in radians, translations in metres).
    /// tuner-constants: CTRE's Tuner X swerve generator's TunerConstants.java (Talon FX, CANcoders
    /// and a Pigeon 2; package frc.robot.generated unless --package says otherwise).
    /// json: the resolved profile (SI units, radians).
    Export {
        #[arg(long, value_enum)]
        format: ExportFormat,
        /// Write here instead of stdout (a directory for yagsl, a file otherwise)
        #[arg(long, value_name = "PATH")]
        out: Option<PathBuf>,
        /// With --format yagsl: YAGSL's configuration layout (2026: the current one; 2025: the
        /// classic one, for last season's YAGSL)
        #[arg(long, value_enum, value_name = "YEAR", default_value = "2026")]
        yagsl_format: YagslFormatArg,
        /// Java package for wpilib-java (default frc.robot) and tuner-constants (default
        /// frc.robot.generated)
        #[arg(long)]
        package: Option<String>,
        /// Java class name for wpilib-java (default `SwerveConstants`) and tuner-constants
        /// (default `TunerConstants`)
        #[arg(long)]
        class: Option<String>,
    },
}

/// YAGSL's configuration layouts (`--yagsl-format`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum YagslFormatArg {
    /// YAGSL's current format (January 2026 on).
    #[value(name = "2026")]
    Y2026,
    /// The classic format of YAGSL 2025.
    #[value(name = "2025")]
    Y2025,
}

impl From<YagslFormatArg> for export::YagslFormat {
    fn from(f: YagslFormatArg) -> Self {
        match f {
            YagslFormatArg::Y2026 => Self::Current,
            YagslFormatArg::Y2025 => Self::Classic2025,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    Yagsl,
    WpilibJava,
    TunerConstants,
    Json,
}

/// Runs `swerve profile …`.
#[must_use]
pub fn run(args: &ProfileArgs) -> ExitCode {
    let result = match &args.command {
        ProfileCommand::New {
            from,
            name,
            list_templates,
            force,
            path,
        } => {
            if *list_templates {
                Ok(list(args.json))
            } else {
                new(
                    args,
                    from,
                    name.as_deref(),
                    path.as_deref().unwrap_or(Path::new(DEFAULT_PROFILE)),
                    *force,
                )
            }
        }
        ProfileCommand::Check { path } => check(args, path.as_deref()),
        ProfileCommand::Show => show(args),
        ProfileCommand::Swap {
            corner,
            module,
            force,
            dry_run,
        } => swap(args, corner, module, *force, *dry_run),
        ProfileCommand::Export {
            format,
            out,
            yagsl_format,
            package,
            class,
        } => export_cmd(
            args,
            *format,
            (*yagsl_format).into(),
            out.as_deref(),
            package.as_deref(),
            class.as_deref(),
        ),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(failure) => {
            failure.print(args.json);
            ExitCode::from(EXIT_ERROR)
        }
    }
}

/// A command that could not do its job; printed once, exit status 2.
struct Failure {
    kind: &'static str,
    message: String,
    report: Option<Report>,
}

impl Failure {
    fn new(kind: &'static str, message: impl Into<String>) -> Self {
        Self {
            kind,
            message: message.into(),
            report: None,
        }
    }

    fn print(&self, as_json: bool) {
        if as_json {
            let diagnostics = self
                .report
                .as_ref()
                .map(Report::to_json)
                .unwrap_or_default();
            print_json(&json!({
                "schema_version": 1,
                "ok": false,
                "error": { "kind": self.kind, "message": self.message },
                "diagnostics": diagnostics,
            }));
        } else if let Some(r) = &self.report {
            eprint!("{}", r.render());
        } else {
            eprintln!("{}", super::error_line(&self.message));
        }
    }
}

impl From<LoadError> for Failure {
    fn from(e: LoadError) -> Self {
        match e {
            LoadError::Io { ref path, .. } => {
                Self::new("io", super::common::load_error(path, &e).to_string())
            }
            LoadError::Read(e) => Self::new("io", e.to_string()),
            LoadError::Invalid(report) => invalid(report),
        }
    }
}

fn invalid(report: Report) -> Failure {
    let n = report.errors().count();
    Failure {
        kind: "invalid_profile",
        message: format!(
            "{} is not a usable profile: {n} error{}",
            report.origin,
            if n == 1 { "" } else { "s" }
        ),
        report: Some(report),
    }
}

impl From<EditError> for Failure {
    fn from(e: EditError) -> Self {
        let kind = match &e {
            EditError::Io { .. } => "io",
            EditError::Invalid(_) | EditError::ResultInvalid(_) | EditError::NoSection(_) => {
                "invalid_profile"
            }
            EditError::UnknownCorner { .. } => "unknown_corner",
            EditError::UnknownModule { .. } => "unknown_module",
            EditError::UnknownKey { .. } => "unknown_key",
            EditError::AlreadyInstalled { .. } => "already_installed",
            EditError::Uncalibrated { .. } => "uncalibrated",
            EditError::BadOffset(_) | EditError::BadSpread(_) | EditError::BadTimestamp(_) => {
                "bad_measurement"
            }
            EditError::ChangedOnDisk { .. } => "changed_on_disk",
            EditError::Refused(_) => "refused",
        };
        match e {
            EditError::Invalid(report) => invalid(report),
            other => Self::new(kind, other.to_string()),
        }
    }
}

fn print_json(v: &serde_json::Value) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(
        out,
        "{}",
        serde_json::to_string_pretty(v).expect("JSON values serialise")
    );
}

fn print_text(s: &str) {
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(s.as_bytes());
}

/// The profile a subcommand works on, by the one rule (`--profile`, `SWERVE_PROFILE`, else
/// `./swerve.toml`), named on stderr.
fn profile_path(args: &ProfileArgs) -> Result<PathBuf, Failure> {
    let choice = super::common::choose_profile(args.profile.as_deref(), false)
        .map_err(|e| Failure::new("no_profile", e.to_string()))?;
    if !args.json {
        super::common::announce_profile(&choice);
    }
    Ok(choice
        .path()
        .expect("only --sim chooses the built-in robot")
        .to_path_buf())
}

/// Warnings of a profile a subcommand uses (quiet by default: see `common::show_warnings`).
fn print_warnings(loaded: &profile::Loaded, args: &ProfileArgs) {
    if !args.json {
        super::common::show_warnings(&loaded.path, &loaded.report, args.verbose);
    }
}

fn list(as_json: bool) -> u8 {
    if as_json {
        let t: Vec<_> = TEMPLATES
            .iter()
            .map(|(n, d, _)| json!({ "name": n, "description": d }))
            .collect();
        print_json(&json!({ "schema_version": 1, "templates": t }));
    } else {
        let mut s = String::new();
        for (n, d, _) in TEMPLATES {
            let _ = writeln!(s, "{n:<16} {d}");
        }
        print_text(&s);
    }
    EXIT_OK
}

/// The header a new profile starts with, in place of the template's description of its robot.
fn new_header(name: &str, from: &str, description: Option<&str>) -> String {
    let what = description.map_or_else(|| format!("`{from}`"), |d| format!("`{from}` ({d})"));
    format!(
        "# swerve-bringup robot profile — {name}.\n\
         #\n\
         # Made by `swerve profile new` from {what},\n\
         # with its calibration cleared. Edit the names, CAN IDs and geometry to match your robot,\n\
         # then, with every wheel facing forward, measure each module's offset:\n\
         # `swerve offsets --write`.\n\
         #\n\
         # Units are in every key name: _m metres, _mps metres per second, _rotations encoder\n\
         # rotations, _deg degrees. Positions use WPILib's robot frame: +x forward, +y left,\n\
         # counter-clockwise positive.\n\
         #\n\
         # Check it with `swerve profile check`; see the resolved robot with `swerve profile show`.\n\
         # The tool edits this file for you (offsets, module swaps) and keeps every comment; it\n\
         # saves the previous version as PATH.bak.\n\n"
    )
}

/// A template's text for a new robot: its leading description replaced by [`new_header`], the
/// robot named `name`, and every module's calibration and notes removed (they describe someone
/// else's modules: a "calibrated on the bench" comment would now be false).
fn strip_calibration(
    text: &str,
    name: &str,
    from: &str,
    description: Option<&str>,
) -> Result<String, Failure> {
    // The leading comment block is the template's description of its own robot.
    let body_at = text
        .lines()
        .scan(0usize, |at, line| {
            let start = *at;
            *at += line.len() + 1;
            Some((start, line.trim()))
        })
        .find(|(_, l)| !l.is_empty() && !l.starts_with('#'))
        .map_or(text.len(), |(start, _)| start);
    let text = format!(
        "{}{}",
        new_header(name, from, description),
        &text[body_at..]
    );
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e| {
        Failure::new(
            "invalid_profile",
            format!("template is not valid TOML: {e}"),
        )
    })?;
    if let Some(robot) = doc
        .get_mut("robot")
        .and_then(toml_edit::Item::as_table_like_mut)
    {
        robot.insert("name", toml_edit::value(name));
    }
    if let Some(mods) = doc
        .get_mut("modules")
        .and_then(toml_edit::Item::as_table_like_mut)
    {
        for (_, m) in mods.iter_mut() {
            if let Some(t) = m.as_table_mut() {
                t.decor_mut().set_suffix("");
            }
            if let Some(t) = m.as_table_like_mut() {
                t.remove("offset_rotations");
                t.remove("history");
                t.remove("notes");
            }
        }
    }
    Ok(doc.to_string())
}

/// The robot's name: `--name`, else asked on a terminal, else "unnamed robot".
fn robot_name(given: Option<&str>) -> Result<String, Failure> {
    use std::io::IsTerminal as _;
    if let Some(n) = given {
        let n = n.trim();
        if n.is_empty() {
            return Err(Failure::new("usage", "--name: give the robot a name"));
        }
        return Ok(n.to_string());
    }
    if std::io::stdin().is_terminal() && std::io::stderr().is_terminal() {
        eprint!("robot name (shown in every report): ");
        let mut line = String::new();
        let n = std::io::stdin()
            .read_line(&mut line)
            .map_err(|e| Failure::new("io", format!("cannot read the name: {e}")))?;
        if n == 0 {
            // End of input: the terminal went away mid-question. Nothing is written.
            return Err(Failure::new(
                "io",
                "no robot name: the input ended before an answer (pass --name NAME)",
            ));
        }
        let n = line.trim();
        if !n.is_empty() {
            return Ok(n.to_string());
        }
    }
    Ok("unnamed robot".to_string())
}

fn new(
    args: &ProfileArgs,
    from: &str,
    name: Option<&str>,
    path: &Path,
    force: bool,
) -> Result<u8, Failure> {
    let builtin = TEMPLATES.iter().find(|(n, _, _)| *n == from);
    let template = if let Some((_, _, text)) = builtin {
        (*text).to_string()
    } else if Path::new(from).is_file() {
        crate::input::file::read_text(Path::new(from), &crate::input::file::PROFILE)
            .map_err(|e| Failure::new("io", e.to_string()))?
    } else {
        let names: Vec<&str> = TEMPLATES.iter().map(|t| t.0).collect();
        let hint = profile::diag::did_you_mean(from, &names).map_or_else(
            || format!("built-in templates: {}", names.join(", ")),
            |s| format!("did you mean `{s}`?"),
        );
        return Err(Failure::new(
            "unknown_template",
            format!("no template or file `{from}`; {hint}"),
        ));
    };
    if path.exists() && !force {
        return Err(Failure::new(
            "exists",
            format!(
                "{} already exists; pass --force to replace it (the old file is kept as {}.bak)",
                path.display(),
                path.display()
            ),
        ));
    }
    let robot = robot_name(name)?;
    let text = strip_calibration(&template, &robot, from, builtin.map(|t| t.1))?;
    let (prof, report) = profile::check_text(&text, &path.display().to_string());
    let Some(prof) = prof else {
        return Err(invalid(report));
    };
    profile::edit::replace_file(path, text.as_bytes(), None, true, None).map_err(Failure::from)?;
    if args.json {
        print_json(&json!({
            "schema_version": 1, "ok": true, "path": path.display().to_string(), "template": from,
            "corners": prof.corners.len(), "modules": prof.modules.len(),
        }));
    } else {
        let shown = super::common::display_path(path);
        let named = if name.is_none() && robot == "unnamed robot" {
            " (name it with --name, or edit robot.name)"
        } else {
            ""
        };
        let profile_flag = if path == Path::new(DEFAULT_PROFILE) {
            String::new()
        } else {
            format!(" --profile {shown}")
        };
        print_text(&format!(
            "wrote {shown} from `{from}` for \"{robot}\"{named}: {} corners, {} modules in the library.\n\
             Calibration was cleared. Next: edit the CAN IDs and geometry (`swerve profile show{profile_flag}`), \
             then with every wheel facing forward `swerve offsets{profile_flag} --write`.\n",
            prof.corners.len(),
            prof.modules.len()
        ));
    }
    Ok(EXIT_OK)
}

fn check(args: &ProfileArgs, path: Option<&Path>) -> Result<u8, Failure> {
    let path = match path {
        Some(p) => p.to_path_buf(),
        None => profile_path(args)?,
    };
    // `-`: the profile on stdin (`cat robot.toml | swerve profile check -`).
    let text = if path.as_os_str() == "-" {
        crate::input::file::read_stdin(&crate::input::file::PROFILE)
    } else {
        crate::input::file::read_text(&path, &crate::input::file::PROFILE)
    }
    .map_err(|e| Failure::new("io", e.to_string()))?;
    let (prof, report) = profile::check_text(&text, &path.display().to_string());
    let errors = report.errors().count();
    let warnings = report.warnings().count();
    if args.json {
        print_json(&json!({
            "schema_version": 1,
            "file": path.display().to_string(),
            "ok": prof.is_some(),
            "errors": errors,
            "warnings": warnings,
            "diagnostics": report.to_json(),
        }));
    } else {
        eprint!("{}", report.render());
        if let Some(p) = &prof {
            print_text(&format!(
                "ok: {} — {} corners, {} modules ({} spare), {warnings} warning{}\n",
                path.display(),
                p.corners.len(),
                p.modules.len(),
                p.spares().count(),
                if warnings == 1 { "" } else { "s" }
            ));
        }
    }
    Ok(if prof.is_some() { EXIT_OK } else { EXIT_ERROR })
}

fn yes_no(b: bool) -> &'static str {
    if b { "yes" } else { "no" }
}

/// The human-readable `show` text.
#[must_use]
#[allow(clippy::too_many_lines)] // one table, laid out column by column
pub fn show_text(p: &Profile, origin: &str) -> String {
    let dt = &p.drivetrain;
    let mut s = String::new();
    let _ = writeln!(s, "{} ({origin})", p.robot.name);
    let _ = writeln!(
        s,
        "  drivetrain: {}steer {}:1, drive {}:1, wheel {} m; {} {} drive, {} {} spin",
        dt.module_type
            .as_ref()
            .map(|t| format!("{t}, "))
            .unwrap_or_default(),
        round4(dt.steer_ratio),
        round4(dt.drive_ratio),
        round4(dt.wheel_diameter_m),
        dt.drive_controller.name(),
        dt.drive_motor.name(),
        dt.spin_controller.name(),
        dt.spin_motor.name()
    );
    let _ = writeln!(
        s,
        "  geometry:   wheelbase {} m x track width {} m, max speed {} m/s",
        p.robot.wheelbase_m, p.robot.track_width_m, p.robot.max_speed_mps
    );
    for (role, m) in [("spin", &p.spin), ("drive", &p.drive)] {
        let _ = writeln!(
            s,
            "  {role:<6}      kp {} ki {} kd {}{}, {}, {} A ({} A free), ramp {} s, {}, status {} ms",
            m.kp,
            m.ki,
            m.kd,
            if role == "drive" {
                format!(" kv {}", m.kv)
            } else {
                String::new()
            },
            m.idle_mode.name(),
            m.current_limit_a,
            m.free_current_limit_a,
            m.closed_loop_ramp_s,
            if m.voltage_compensation_v > 0.0 {
                format!("voltage compensation {} V", m.voltage_compensation_v)
            } else {
                "no voltage compensation".to_string()
            },
            m.status_period_ms
        );
    }
    let gyro = match (p.gyro.kind.can_device(), &p.gyro.port) {
        (Some((_, id)), _) => format!("{} (CAN {id})", p.gyro.kind.name()),
        (None, Some(port)) => format!("{} ({port})", p.gyro.kind.name()),
        (None, None) if p.gyro.kind == crate::profile::GyroKind::Navx => {
            "navx (USB, found by its IDs 0483:5740)".to_string()
        }
        (None, None) => p.gyro.kind.name().to_string(),
    };
    let _ = writeln!(
        s,
        "  bus:        {} at {} bit/s; gyro {gyro}{}",
        p.bus.interface,
        p.bus.bitrate_bps,
        if p.gyro.yaw_inverted {
            ", yaw inverted"
        } else {
            ""
        }
    );
    s.push('\n');
    let _ = writeln!(
        s,
        "{:<12} {:>5} {:>4}  {:<24} {:<10} {:>8} {:>8}  {:<6} {:<6} {:<6}  position (x, y) m",
        "corner", "drive", "spin", "encoder", "module", "offset", "", "spin", "drive", "enc",
    );
    let _ = writeln!(
        s,
        "{:<12} {:>5} {:>4}  {:<24} {:<10} {:>8} {:>8}  {:<6} {:<6} {:<6}",
        "", "id", "id", "", "", "rot", "deg", "inv", "inv", "inv"
    );
    for c in &p.corners {
        let enc = match c.encoder.can_device() {
            Some((_, id)) => format!("{} {id}", c.encoder.name()),
            None => format!("{} (spin)", c.encoder.name()),
        };
        let (rot, deg) = match c.calibration.offset_rotations() {
            Some(r) => (format!("{r:.4}"), format!("{:.2}", r * 360.0)),
            None => ("none".to_string(), "-".to_string()),
        };
        let mark = if c.calibration.offset_convention == profile::OffsetConvention::Device {
            "*"
        } else {
            ""
        };
        let _ = writeln!(
            s,
            "{:<12} {:>5} {:>4}  {:<24} {:<10} {:>8} {:>8}  {:<6} {:<6} {:<6}  ({:+.4}, {:+.4})",
            c.name,
            c.drive_id,
            c.spin_id,
            enc,
            c.module,
            format!("{rot}{mark}"),
            deg,
            yes_no(c.calibration.spin_inverted),
            yes_no(c.calibration.drive_inverted),
            yes_no(c.calibration.encoder_inverted),
            c.position.x_m,
            c.position.y_m
        );
    }
    if p.corners
        .iter()
        .any(|c| c.calibration.offset_convention == profile::OffsetConvention::Device)
    {
        let _ = writeln!(
            s,
            "* offset stored on the encoder (offset_convention = \"device\"): software applies none"
        );
    }
    let spares: Vec<String> = p
        .spares()
        .map(|m| match m.calibration.offset_rotations() {
            Some(r) => format!("{} (offset {r:.4})", m.serial),
            None => format!("{} (never calibrated)", m.serial),
        })
        .collect();
    let _ = writeln!(
        s,
        "\nspares: {}",
        if spares.is_empty() {
            "none".to_string()
        } else {
            spares.join(", ")
        }
    );
    s
}

fn round4(v: f64) -> f64 {
    (v * 1e4).round() / 1e4
}

fn show(args: &ProfileArgs) -> Result<u8, Failure> {
    let loaded = profile::load(&profile_path(args)?)?;
    print_warnings(&loaded, args);
    if args.json {
        let mut v = export::json(&loaded.profile);
        v["file"] = json!(loaded.path.display().to_string());
        v["warnings"] = json!(loaded.report.to_json());
        print_json(&v);
    } else {
        print_text(&show_text(
            &loaded.profile,
            &loaded.path.display().to_string(),
        ));
    }
    Ok(EXIT_OK)
}

fn swap(
    args: &ProfileArgs,
    corner: &str,
    module: &str,
    force: bool,
    dry_run: bool,
) -> Result<u8, Failure> {
    let path = profile_path(args)?;
    let mut ed = ProfileEditor::open(&path)?;
    let swapped = ed.swap(corner, module, force)?;
    let changes = ed.changes().to_vec();
    let saved = if dry_run { false } else { ed.save()? };
    if args.json {
        print_json(
            &json!({ "schema_version": 1, "ok": true, "swapped": swapped, "changes": changes, "saved": saved, "dry_run": dry_run }),
        );
    } else {
        let mut s = String::new();
        if swapped.previous == swapped.module {
            let _ = writeln!(
                s,
                "{corner}: module {module} is already installed; nothing to do"
            );
        } else {
            let cal = match swapped.offset_rotations {
                Some(r) => format!("offset {r:.4} rot ({:.2}°)", r * 360.0),
                None => format!(
                    "NEVER CALIBRATED: with its wheel facing forward, run `swerve offsets \
                     --corner {corner} --write` before driving"
                ),
            };
            let _ = writeln!(
                s,
                "{corner}: {} -> {module} ({cal}); {} stays in the library as a spare",
                swapped.previous, swapped.previous
            );
            for c in &changes {
                let _ = writeln!(s, "  {c}");
            }
            if saved {
                let _ = writeln!(
                    s,
                    "saved {} (previous version in {}.bak)",
                    path.display(),
                    path.display()
                );
            } else if dry_run {
                let _ = writeln!(s, "dry run: {} not written", path.display());
            }
        }
        print_text(&s);
    }
    Ok(EXIT_OK)
}

#[allow(clippy::too_many_lines)] // one match over the formats
fn export_cmd(
    args: &ProfileArgs,
    format: ExportFormat,
    yagsl_format: export::YagslFormat,
    out: Option<&Path>,
    package: Option<&str>,
    class: Option<&str>,
) -> Result<u8, Failure> {
    let loaded = profile::load(&profile_path(args)?)?;
    print_warnings(&loaded, args);
    let origin = loaded.path.display().to_string();
    let p = &loaded.profile;
    let exp = |e: export::ExportError| Failure::new("export", e.to_string());
    // A YAGSL export is a directory tree (`--out src/main/deploy/swerve`, `modules/` inside),
    // made as YAGSL lays it out; each folder made is said on stderr, never silently. A
    // single-file export's folder must exist.
    let write = |path: &Path, text: &str, tree: bool| -> Result<(), Failure> {
        if tree && let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            let mut missing: Vec<&Path> = dir.ancestors().take_while(|d| !d.exists()).collect();
            missing.retain(|d| !d.as_os_str().is_empty());
            std::fs::create_dir_all(dir)
                .map_err(|e| Failure::new("io", format!("cannot create {}: {e}", dir.display())))?;
            for d in missing.iter().rev() {
                eprintln!("created directory {}", d.display());
            }
        }
        profile::edit::replace_file(path, text.as_bytes(), None, true, None).map_err(Failure::from)
    };
    let mut written = Vec::new();
    let mut notes = Vec::new();
    match (format, out) {
        (ExportFormat::Yagsl, Some(dir)) => {
            let e = export::yagsl_export(p, yagsl_format).map_err(exp)?;
            for (name, v) in e.files {
                let path = dir.join(&name);
                write(
                    &path,
                    &(serde_json::to_string_pretty(&v).expect("JSON values serialise") + "\n"),
                    true,
                )?;
                written.push(path);
            }
            notes = e.notes;
        }
        (ExportFormat::Yagsl, None) => {
            let e = export::yagsl_export(p, yagsl_format).map_err(exp)?;
            for n in &e.notes {
                eprintln!("note: {n}");
            }
            print_text(&export::bundle(&e.files));
            return Ok(EXIT_OK);
        }
        (ExportFormat::WpilibJava | ExportFormat::TunerConstants, out) => {
            let tuner = format == ExportFormat::TunerConstants;
            let package = package.unwrap_or(if tuner {
                "frc.robot.generated"
            } else {
                "frc.robot"
            });
            let class = class.unwrap_or(if tuner {
                "TunerConstants"
            } else {
                "SwerveConstants"
            });
            let java = if tuner {
                profile::tuner::tuner_constants(p, &origin, package, class)
            } else {
                export::wpilib_java(p, &origin, package, class)
            }
            .map_err(exp)?;
            match out {
                Some(path) => {
                    write(path, &java, false)?;
                    written.push(path.to_path_buf());
                }
                None if args.json => {
                    print_json(
                        &json!({ "schema_version": 1, "file": format!("{class}.java"), "contents": java }),
                    );
                    return Ok(EXIT_OK);
                }
                None => {
                    print_text(&java);
                    return Ok(EXIT_OK);
                }
            }
        }
        (ExportFormat::Json, out) => {
            let text = serde_json::to_string_pretty(&export::json(p))
                .expect("JSON values serialise")
                + "\n";
            let Some(path) = out else {
                print_text(&text);
                return Ok(EXIT_OK);
            };
            write(path, &text, false)?;
            written.push(path.to_path_buf());
        }
    }
    if args.json {
        let w: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        print_json(&json!({ "schema_version": 1, "ok": true, "written": w, "notes": notes }));
    } else {
        let mut s = String::new();
        for w in &written {
            let _ = writeln!(s, "wrote {}", w.display());
        }
        for n in &notes {
            eprintln!("note: {n}");
        }
        print_text(&s);
    }
    Ok(EXIT_OK)
}
