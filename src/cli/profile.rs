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
pub const DEFAULT_PROFILE: &str = "swerve.toml";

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
    #[arg(long, global = true, env = "SWERVE_PROFILE", value_name = "PATH")]
    pub profile: Option<PathBuf>,
    /// Print one JSON object on stdout instead of text (diagnostics included)
    #[arg(long, global = true)]
    pub json: bool,
    #[command(subcommand)]
    pub command: ProfileCommand,
}

#[derive(Debug, Subcommand)]
pub enum ProfileCommand {
    /// Write a commented starting profile, copied from a template with its calibration cleared
    ///
    /// Offsets and calibration history are removed (they belong to someone else's modules):
    /// measure your own with `swerve offsets`.
    New {
        /// Built-in template name (see --list-templates) or path to an existing profile
        #[arg(long, value_name = "TEMPLATE", default_value = "a05annex-mk4")]
        from: String,
        /// List the built-in templates and exit
        #[arg(long)]
        list_templates: bool,
        /// Overwrite PATH if it exists (the old file is kept as PATH.bak)
        #[arg(long)]
        force: bool,
        /// Where to write the new profile
        #[arg(value_name = "PATH", required_unless_present = "list_templates")]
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
    /// yagsl: YAGSL's deploy/swerve JSON files (absoluteEncoderOffset in degrees, locations in
    /// inches) — printed as one JSON object of file name → contents, or written under --out DIR.
    /// wpilib-java: a constants class (offsets in radians, translations in metres).
    /// json: the resolved profile (SI units, radians).
    Export {
        #[arg(long, value_enum)]
        format: ExportFormat,
        /// Write here instead of stdout (a directory for yagsl, a file otherwise)
        #[arg(long, value_name = "PATH")]
        out: Option<PathBuf>,
        /// Java package for wpilib-java
        #[arg(long, default_value = "frc.robot")]
        package: String,
        /// Java class name for wpilib-java
        #[arg(long, default_value = "SwerveConstants")]
        class: String,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    Yagsl,
    WpilibJava,
    Json,
}

/// Runs `swerve profile …`.
#[must_use]
pub fn run(args: &ProfileArgs) -> ExitCode {
    let result = match &args.command {
        ProfileCommand::New {
            from,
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
            package,
            class,
        } => export_cmd(args, *format, out.as_deref(), package, class),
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
            eprintln!("error: {}", self.message);
        }
    }
}

impl From<LoadError> for Failure {
    fn from(e: LoadError) -> Self {
        match e {
            LoadError::Io { .. } => Self::new("io", e.to_string()),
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
            EditError::Invalid(_) | EditError::ResultInvalid(_) => "invalid_profile",
            EditError::UnknownCorner { .. } => "unknown_corner",
            EditError::UnknownModule { .. } => "unknown_module",
            EditError::AlreadyInstalled { .. } => "already_installed",
            EditError::Uncalibrated { .. } => "uncalibrated",
            EditError::BadOffset(_) | EditError::BadSpread(_) | EditError::BadTimestamp(_) => {
                "bad_measurement"
            }
            EditError::ChangedOnDisk { .. } => "changed_on_disk",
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

fn profile_path(args: &ProfileArgs) -> PathBuf {
    args.profile
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_PROFILE))
}

fn print_warnings(report: &Report, as_json: bool) {
    if !as_json {
        for w in report.warnings() {
            eprint!("{}", w.render(&report.origin, &report.text));
            eprintln!();
        }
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

/// A template's text with every module's calibration removed.
fn strip_calibration(text: &str) -> Result<String, Failure> {
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e| {
        Failure::new(
            "invalid_profile",
            format!("template is not valid TOML: {e}"),
        )
    })?;
    if let Some(mods) = doc
        .get_mut("modules")
        .and_then(toml_edit::Item::as_table_like_mut)
    {
        for (_, m) in mods.iter_mut() {
            if let Some(t) = m.as_table_like_mut() {
                t.remove("offset_rotations");
                t.remove("history");
            }
        }
    }
    Ok(doc.to_string())
}

fn new(args: &ProfileArgs, from: &str, path: &Path, force: bool) -> Result<u8, Failure> {
    let template = if let Some((_, _, text)) = TEMPLATES.iter().find(|(n, _, _)| *n == from) {
        (*text).to_string()
    } else if Path::new(from).is_file() {
        std::fs::read_to_string(from)
            .map_err(|e| Failure::new("io", format!("cannot read {from}: {e}")))?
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
    let text = strip_calibration(&template)?;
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
        print_text(&format!(
            "wrote {} from `{from}`: {} corners, {} modules in the library.\nCalibration was cleared: edit names, IDs and geometry, then measure offsets with `swerve offsets`.\n",
            path.display(),
            prof.corners.len(),
            prof.modules.len()
        ));
    }
    Ok(EXIT_OK)
}

fn check(args: &ProfileArgs, path: Option<&Path>) -> Result<u8, Failure> {
    let path = path.map_or_else(|| profile_path(args), Path::to_path_buf);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| Failure::new("io", format!("cannot read profile {}: {e}", path.display())))?;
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
    let loaded = profile::load(&profile_path(args))?;
    print_warnings(&loaded.report, args.json);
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
    let path = profile_path(args);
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
                None => "NEVER CALIBRATED: run `swerve offsets` before driving".to_string(),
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

fn export_cmd(
    args: &ProfileArgs,
    format: ExportFormat,
    out: Option<&Path>,
    package: &str,
    class: &str,
) -> Result<u8, Failure> {
    let loaded = profile::load(&profile_path(args))?;
    print_warnings(&loaded.report, args.json);
    let origin = loaded.path.display().to_string();
    let p = &loaded.profile;
    let exp = |e: export::ExportError| Failure::new("export", e.to_string());
    let write = |path: &Path, text: &str| -> Result<(), Failure> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| Failure::new("io", format!("cannot create {}: {e}", dir.display())))?;
        }
        profile::edit::replace_file(path, text.as_bytes(), None, true, None).map_err(Failure::from)
    };
    let mut written = Vec::new();
    match (format, out) {
        (ExportFormat::Yagsl, Some(dir)) => {
            for (name, v) in export::yagsl(p).map_err(exp)? {
                let path = dir.join(&name);
                write(
                    &path,
                    &(serde_json::to_string_pretty(&v).expect("JSON values serialise") + "\n"),
                )?;
                written.push(path);
            }
        }
        (ExportFormat::Yagsl, None) => {
            let bundle = export::yagsl_bundle(p).map_err(exp)?;
            print_text(&bundle);
            return Ok(EXIT_OK);
        }
        (ExportFormat::WpilibJava, out) => {
            let java = export::wpilib_java(p, &origin, package, class).map_err(exp)?;
            match out {
                Some(path) => {
                    write(path, &java)?;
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
            write(path, &text)?;
            written.push(path.to_path_buf());
        }
    }
    if args.json {
        let w: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
        print_json(&json!({ "schema_version": 1, "ok": true, "written": w }));
    } else {
        let mut s = String::new();
        for w in &written {
            let _ = writeln!(s, "wrote {}", w.display());
        }
        print_text(&s);
    }
    Ok(EXIT_OK)
}
