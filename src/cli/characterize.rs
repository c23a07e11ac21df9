//! `swerve characterize`: feedforward, gains and wheel radius from the robot itself.

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};

use super::common::{BusArgs, CornerArgs, Session, print_json, status};
use crate::bringup::Observer;
use crate::bringup::characterize::{self, Kind, Options, Report, WheelRadiusOptions};
use crate::bringup::step::{self, StepOptions};
use crate::input::{self, limits};

/// Measure the robot: SysId-style feedforward (kS, kV, kA) and gains, or the wheel radius.
///
/// steer (the robot on blocks is fine): per module, WPILib SysId's four tests on the spin
/// motor (quasistatic ramps forward and back, 1 V/s; dynamic steps forward and back, 7 V),
/// drive motors at zero; SysId's fit per module and the mean, its data checks, and position
/// gains for the spin motor's controller chosen on the fitted model. The step test then runs
/// with the old gains and with the new ones, and both are reported.
///
/// drive (on the floor: --on-floor): the same tests on the drive motors (4 V step), modules
/// held forward; kS and kA measured on blocks are not valid. wheel-radius (on the floor, on
/// carpet: --on-floor): spins in place (AdvantageKit's ramp) for at least one full turn and
/// reports the effective wheel radius per module and the mean.
///
/// THE ROBOT MOVES: pass --arm. Ctrl-C stops at once (neutral, heartbeat off). --write records
/// the gains (or the wheel diameter) in the profile, keeping its comments, with a top-level
/// [[history]] entry per changed key (time, command, key, old and new value).
#[derive(Debug, Clone, Args)]
#[command(
    after_help = "Examples:\n  swerve characterize steer --sim --arm --json\n  swerve characterize steer --profile robot.toml --arm --write\n  swerve characterize drive --profile robot.toml --arm --on-floor\n  swerve characterize wheel-radius --profile robot.toml --arm --on-floor --write"
)]
pub struct CharacterizeArgs {
    #[command(subcommand)]
    pub what: What,
}

#[derive(Debug, Clone, Subcommand)]
pub enum What {
    /// Spin motors: kS, kV, kA and position gains (on blocks is fine).
    Steer(FfArgs),
    /// Drive motors: kS, kV, kA and velocity gains (on the floor).
    Drive(FfArgs),
    /// Effective wheel radius from the gyro while spinning in place (on the floor).
    WheelRadius(WheelArgs),
}

#[derive(Debug, Clone, Args)]
#[allow(clippy::struct_excessive_bools)] // one per flag
pub struct Common {
    #[command(flatten)]
    pub bus: BusArgs,
    /// Allow the robot to move.
    #[arg(long)]
    pub arm: bool,
    /// The robot is on the floor (needed by drive and wheel-radius).
    #[arg(long)]
    pub on_floor: bool,
    /// Record the result in the profile file.
    #[arg(long)]
    pub write: bool,
    /// Don't configure the motor controllers first (see swerve step --help).
    #[arg(long)]
    pub no_configure: bool,
    /// Also write the test as a WPILib .wpilog (SysId's entry names: opens in SysId and
    /// AdvantageScope).
    #[arg(long, value_name = "FILE")]
    pub wpilog: Option<std::path::PathBuf>,
    /// Also write an HTML report: per module, velocity against voltage, measured against
    /// fitted acceleration, and the residuals, with the fit (inline SVG, no network).
    #[arg(long, value_name = "FILE.html")]
    pub report: Option<std::path::PathBuf>,
}

#[derive(Debug, Clone, Args)]
pub struct FfArgs {
    #[command(flatten)]
    pub common: Common,
    #[command(flatten)]
    pub corners: CornerArgs,
    /// Quasistatic ramp rate, V/s (SysId: 1).
    #[arg(long, value_name = "V/S", default_value_t = 1.0, value_parser = input::flag(&limits::CHAR_RAMP_V_S))]
    pub ramp: f64,
    /// Dynamic step, V [default: 7 for steer, 4 for drive].
    #[arg(long, value_name = "V", value_parser = input::flag(&limits::CHAR_STEP_V))]
    pub step: Option<f64>,
    /// Longest quasistatic test, seconds (SysId's timeout: 10).
    #[arg(long, value_name = "SECS", default_value_t = 10.0, value_parser = input::flag(&limits::CHAR_QUASISTATIC_S))]
    pub quasistatic_time: f64,
    /// Longest dynamic test, seconds [default: 1.5 steer, 2.5 drive].
    #[arg(long, value_name = "SECS", value_parser = input::flag(&limits::CHAR_DYNAMIC_S))]
    pub dynamic_time: Option<f64>,
    /// Travel bound per test: module turns (steer, default 40) or metres (drive, default 4).
    #[arg(long, value_name = "N", value_parser = input::flag(&limits::CHAR_MAX_TRAVEL))]
    pub max_travel: Option<f64>,
    /// Steer: skip the step test with the old and the new gains.
    #[arg(long)]
    pub no_validate: bool,
}

#[derive(Debug, Clone, Args)]
pub struct WheelArgs {
    #[command(flatten)]
    pub common: Common,
    /// Top rotation rate, rad/s (AdvantageKit: 0.25).
    #[arg(long, value_name = "RAD/S", default_value_t = 0.25, value_parser = input::flag(&limits::CHAR_SPIN_RATE_RADPS))]
    pub max_rate: f64,
    /// Rotation-rate ramp, rad/s² (AdvantageKit: 0.05).
    #[arg(long, value_name = "RAD/S2", default_value_t = 0.05, value_parser = input::flag(&limits::CHAR_SPIN_RAMP))]
    pub ramp: f64,
    /// Turns to measure (at least 1).
    #[arg(long, value_name = "N", default_value_t = 1.25, value_parser = input::flag(&limits::CHAR_TURNS))]
    pub turns: f64,
}

pub fn run(args: &CharacterizeArgs) -> Result<u8> {
    match &args.what {
        What::Steer(a) => feedforward(Kind::Steer, a),
        What::Drive(a) => feedforward(Kind::Drive, a),
        What::WheelRadius(a) => wheel_radius(a),
    }
}

fn check_common(kind: Kind, c: &Common) -> Result<()> {
    if !c.arm {
        bail!(
            "characterize {} moves the robot: {}, stand clear, and pass --arm",
            kind.name(),
            if kind == Kind::Steer {
                "put it on blocks"
            } else {
                "put it on the floor with room around it"
            }
        );
    }
    if kind != Kind::Steer && !c.on_floor {
        bail!(
            "characterize {} needs the robot on the floor: pass --on-floor (on blocks {})",
            kind.name(),
            if kind == Kind::Drive {
                "the drive's kS and kA are not valid: WPILib, \"The robot drive can not be \
                 accurately characterized while on blocks\""
            } else {
                "the chassis cannot turn, so the gyro has nothing to measure"
            }
        );
    }
    if c.write
        && super::common::choose_profile(c.bus.profile.as_deref(), c.bus.sim)?
            .path()
            .is_none()
    {
        bail!(
            "--write records into a profile file, and the built-in seed robot has none: pass \
             --profile PATH"
        );
    }
    Ok(())
}

fn feedforward(kind: Kind, a: &FfArgs) -> Result<u8> {
    check_common(kind, &a.common)?;
    let mut opts = Options::defaults(kind);
    opts.corners = a.corners.corners();
    let flag =
        |name: &str, r: Result<Duration, String>| r.map_err(|e| anyhow::anyhow!("{name}: {e}"));
    opts.ramp_v_per_s = a.ramp;
    if let Some(s) = a.step {
        opts.step_v = s;
    }
    opts.quasistatic_time = flag(
        "--quasistatic-time",
        limits::CHAR_QUASISTATIC_S.duration(a.quasistatic_time),
    )?;
    if let Some(d) = a.dynamic_time {
        opts.dynamic_time = flag("--dynamic-time", limits::CHAR_DYNAMIC_S.duration(d))?;
    }
    if let Some(t) = a.max_travel {
        opts.max_travel = t;
    }
    opts.arm = a.common.arm;
    opts.on_floor = a.common.on_floor;
    opts.no_configure = a.common.no_configure;
    let mut s = Session::open_moving(&a.common.bus, &format!("characterize {}", kind.name()))?;
    let mut progress = s.progress();
    let obs: &mut dyn Observer = &mut progress;
    let validate = kind == Kind::Steer && !a.no_validate;
    let step_opts = StepOptions {
        corners: opts.corners.clone(),
        arm: true,
        no_configure: opts.no_configure,
        ..StepOptions::default()
    };
    let original = s.profile.clone();
    let before = if validate {
        Some(s.with_rig(|rig| step::step(rig, &step_opts, obs))?)
    } else {
        None
    };
    s.profile = characterize::sampling_profile(&original, kind);
    let result = s.with_rig(|rig| characterize::feedforward(rig, kind, &opts, obs));
    s.profile = original.clone();
    let mut report = result?;
    if let (Some(before), Some(g)) = (&before, report.gains.clone()) {
        s.profile.spin.kp = g.kp;
        s.profile.spin.kd = g.kd;
        let after = s.with_rig(|rig| step::step(rig, &step_opts, obs));
        s.profile = original.clone();
        let after = after?;
        report.validation = Some(characterize::validation(
            characterize::step_figures(before, original.spin.kp, original.spin.kd),
            characterize::step_figures(&after, g.kp, g.kd),
        ));
    }
    if let Some(path) = &a.common.wpilog {
        write_file(path, report.to_wpilog().bytes())?;
    }
    if let Some(path) = &a.common.report {
        write_file(path, html_report(&s.profile.robot.name, &report).as_bytes())?;
    }
    let written = if a.common.write && report.ok() {
        Some(write(&s, &report)?)
    } else {
        None
    };
    print_report(&s, &report, written.as_deref())?;
    Ok(status(report.ok()))
}

/// Writes `bytes` to `path` whole or not at all (a temporary file beside it, then a rename).
pub fn write_file(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .with_context(|| format!("{}: not a file name", path.display()))?;
    let tmp = path.with_file_name(format!(".{}.tmp", name.to_string_lossy()));
    std::fs::write(&tmp, bytes)
        .and_then(|()| std::fs::rename(&tmp, path))
        .map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            anyhow::anyhow!("cannot write {}: {e}", path.display())
        })
}

fn wheel_radius(a: &WheelArgs) -> Result<u8> {
    check_common(Kind::WheelRadius, &a.common)?;
    if a.common.wpilog.is_some() || a.common.report.is_some() {
        bail!("--wpilog and --report: wheel-radius does not write them yet (steer and drive do)");
    }
    let opts = WheelRadiusOptions {
        max_rate: a.max_rate,
        ramp: a.ramp,
        turns: a.turns,
        arm: a.common.arm,
        on_floor: a.common.on_floor,
        no_configure: a.common.no_configure,
        ..WheelRadiusOptions::default()
    };
    let mut s = Session::open_moving(&a.common.bus, "characterize wheel-radius")?;
    let mut progress = s.progress();
    let report = s.with_rig(|rig| characterize::wheel_radius(rig, &opts, &mut progress))?;
    let written = if a.common.write && report.ok() {
        Some(write(&s, &report)?)
    } else {
        None
    };
    print_report(&s, &report, written.as_deref())?;
    Ok(status(report.ok()))
}

/// `--write`: the gains into [spin] or [drive], or the wheel diameter into [drivetrain].
fn write(s: &Session, r: &Report) -> Result<String> {
    let path = s
        .profile_path
        .clone()
        .context("--write needs a profile file")?;
    let at = crate::profile::edit::now_utc();
    let mut ed =
        crate::profile::edit::ProfileEditor::open(&path).map_err(|e| anyhow::anyhow!("{e}"))?;
    let command = format!("swerve characterize {}", r.kind.name());
    match (r.kind, &r.gains, r.wheel_radius_m) {
        (Kind::Steer, Some(g), _) => {
            ed.set_motor_gains("spin", &[("kp", g.kp), ("kd", g.kd)], &command, &at)
        }
        (Kind::Drive, Some(g), _) => {
            ed.set_motor_gains("drive", &[("kp", g.kp), ("kv", g.kv)], &command, &at)
        }
        (Kind::WheelRadius, _, Some(radius)) => ed.set_motor_gains(
            "drivetrain",
            &[("wheel_diameter_m", 2.0 * radius)],
            &command,
            &at,
        ),
        _ => return Ok(String::new()),
    }
    .map_err(|e| anyhow::anyhow!("{e}"))?;
    let changes: Vec<String> = ed.changes().iter().map(ToString::to_string).collect();
    ed.save().map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok(format!(
        "wrote {}: {}",
        super::common::display_path(&path),
        changes.join("; ")
    ))
}

fn print_report(s: &Session, r: &Report, written: Option<&str>) -> Result<()> {
    if s.output.is_json() {
        return print_json(r);
    }
    println!("characterize {} — {}", r.kind.name(), s.profile.robot.name);
    if !r.modules.is_empty() {
        println!("units: {}", r.units);
        println!(
            "  {:<12} {:>8} {:>9} {:>10} {:>6} {:>6}",
            "CORNER", "KS", "KV", "KA", "R²", "POINTS"
        );
        for m in &r.modules {
            println!(
                "  {:<12} {:>8.4} {:>9.5} {:>10.6} {:>6.3} {:>6}{}",
                m.corner,
                m.ks,
                m.kv,
                m.ka,
                m.r2,
                m.points,
                if m.valid { "" } else { "  INVALID" }
            );
            for w in &m.warnings {
                println!("    warning: {w}");
            }
        }
        if let Some(mean) = r.mean {
            println!(
                "  {:<12} {:>8.4} {:>9.5} {:>10.6}",
                "mean", mean.ks, mean.kv, mean.ka
            );
        }
    }
    if let Some(g) = &r.gains {
        println!(
            "gains: kp {:.4}, kd {:.5}, kv {:.5} ({})",
            g.kp, g.kd, g.kv, g.units
        );
        println!("  method: {}", g.method);
    }
    if let Some(v) = &r.validation {
        let f = |x: Option<f64>, unit: &str, k: f64| {
            x.map_or_else(|| "never".to_string(), |v| format!("{:.0}{unit}", v * k))
        };
        for (name, s) in [("before", v.before), ("after", v.after)] {
            println!(
                "step test {name:<6} (kp {:.3}, kd {:.4}): rise {}, overshoot {}, settling {}",
                s.kp,
                s.kd,
                f(s.rise_s, " ms", 1000.0),
                f(s.overshoot_pct, "%", 1.0),
                f(s.settling_s, " ms", 1000.0)
            );
        }
        println!(
            "  {}",
            if v.improved {
                "the new gains settle at least as fast with at most 10% overshoot"
            } else {
                "the new gains are NOT better: keep the old ones"
            }
        );
    }
    if let Some(radius) = r.wheel_radius_m {
        println!(
            "wheel radius {:.5} m (diameter {:.5} m; profile {:.5} m) over {:.2} turns",
            radius,
            2.0 * radius,
            s.profile.drivetrain.wheel_diameter_m,
            r.gyro_turn_rad.unwrap_or(0.0) / std::f64::consts::TAU
        );
        for (c, m) in &r.wheel_radius_per_module_m {
            println!("  {c:<12} {m:.5} m");
        }
    }
    for w in &r.warnings {
        println!("warning: {w}");
    }
    match written {
        Some(w) if !w.is_empty() => println!("{w}"),
        _ if !r.ok() => println!("not written: the result did not pass its checks"),
        _ => println!("not written: run again with --write to record it"),
    }
    Ok(())
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// One scatter plot as inline SVG: `points` (colour, x, y), an optional line, axis labels.
#[allow(clippy::many_single_char_names)] // w, h, m: the plot's width, height, margin
fn svg_plot(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    points: &[(&str, f64, f64)],
    line: &[(f64, f64)],
) -> String {
    use std::fmt::Write as _;
    let (w, h, m) = (420.0, 300.0, 48.0);
    let finite = |v: f64| v.is_finite();
    let xs = points
        .iter()
        .map(|p| p.1)
        .chain(line.iter().map(|p| p.0))
        .filter(|v| finite(*v));
    let ys = points
        .iter()
        .map(|p| p.2)
        .chain(line.iter().map(|p| p.1))
        .filter(|v| finite(*v));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
        (a.0.min(v), a.1.max(v))
    });
    let (y0, y1) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
        (a.0.min(v), a.1.max(v))
    });
    let (x0, x1) = if x0 < x1 { (x0, x1) } else { (-1.0, 1.0) };
    let (y0, y1) = if y0 < y1 { (y0, y1) } else { (-1.0, 1.0) };
    let px = |x: f64| m + (x - x0) / (x1 - x0) * (w - 1.5 * m);
    let py = |y: f64| h - m - (y - y0) / (y1 - y0) * (h - 1.5 * m);
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" \
         viewBox=\"0 0 {w} {h}\"><rect width=\"{w}\" height=\"{h}\" fill=\"white\"/>\
         <text x=\"{}\" y=\"16\" font-size=\"13\" text-anchor=\"middle\">{}</text>",
        w / 2.0,
        esc(title)
    );
    let _ = write!(
        s,
        "<line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>\
         <line x1=\"{m}\" y1=\"{}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>\
         <text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"middle\">{}</text>\
         <text x=\"12\" y=\"{}\" font-size=\"11\" transform=\"rotate(-90 12 {})\" \
         text-anchor=\"middle\">{}</text>\
         <text x=\"{m}\" y=\"{}\" font-size=\"10\">{x0:.3}</text>\
         <text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"end\">{x1:.3}</text>\
         <text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"end\">{y0:.3}</text>\
         <text x=\"{}\" y=\"{}\" font-size=\"10\" text-anchor=\"end\">{y1:.3}</text>",
        h - m,
        w - m / 2.0,
        h - m,
        h - m,
        m / 2.0,
        w / 2.0,
        h - 12.0,
        esc(xlabel),
        h / 2.0,
        h / 2.0,
        esc(ylabel),
        h - m + 14.0,
        w - m / 2.0,
        h - m + 14.0,
        m - 4.0,
        h - m,
        m - 4.0,
        m / 2.0 + 8.0,
    );
    for (c, x, y) in points {
        if finite(*x) && finite(*y) {
            let _ = write!(
                s,
                "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"1.6\" fill=\"{c}\"/>",
                px(*x),
                py(*y)
            );
        }
    }
    if line.len() > 1 {
        let d: Vec<String> = line
            .iter()
            .filter(|p| finite(p.0) && finite(p.1))
            .map(|p| format!("{:.1},{:.1}", px(p.0), py(p.1)))
            .collect();
        let _ = write!(
            s,
            "<polyline points=\"{}\" fill=\"none\" stroke=\"black\" stroke-width=\"1.2\"/>",
            d.join(" ")
        );
    }
    s.push_str("</svg>");
    s
}

/// The `--report` page: the fit per module with three plots (SysId's diagnostics: velocity
/// against voltage, acceleration, residuals).
#[allow(clippy::too_many_lines)] // a table and three plots per module
fn html_report(robot: &str, r: &Report) -> String {
    use crate::swerve::sysid::TestKind;
    use std::fmt::Write as _;
    let colour = |k: TestKind| match k {
        TestKind::QuasistaticForward => "#1f77b4",
        TestKind::QuasistaticReverse => "#17becf",
        TestKind::DynamicForward => "#d62728",
        TestKind::DynamicReverse => "#ff7f0e",
    };
    let mut h = format!(
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>swerve characterize {k} \
         — {robot}</title><style>body{{font-family:sans-serif;margin:1em}}td,th{{padding:2px \
         8px;text-align:right}}</style></head><body><h1>characterize {k} — {robot}</h1>\
         <p>Units: {units}. Blue: quasistatic (forward, reverse), red/orange: dynamic; black: \
         the fit.</p>",
        k = r.kind.name(),
        robot = esc(robot),
        units = esc(r.units)
    );
    h.push_str("<table><tr><th>corner</th><th>kS</th><th>kV</th><th>kA</th><th>R²</th><th>points</th><th>warnings</th></tr>");
    for m in &r.modules {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{:.4}</td><td>{:.5}</td><td>{:.6}</td><td>{:.3}</td><td>{}</td><td>{}</td></tr>",
            esc(&m.corner),
            m.ks,
            m.kv,
            m.ka,
            m.r2,
            m.points,
            esc(&m.warnings.join("; "))
        );
    }
    h.push_str("</table>");
    if let Some(g) = &r.gains {
        let _ = write!(
            h,
            "<p>Gains: kp {:.4}, kd {:.5}, kv {:.5} ({}). {}</p>",
            g.kp,
            g.kd,
            g.kv,
            esc(g.units),
            esc(&g.method)
        );
    }
    for m in &r.modules {
        let Some(fit) = &m.fit else { continue };
        let _ = write!(h, "<h2>{}</h2>", esc(&m.corner));
        // Every dynamic point (there are few), a sample of the quasistatic ones.
        let qs_n = fit.points.iter().filter(|p| !p.kind.is_dynamic()).count();
        let every = (qs_n / 600).max(1);
        let pts: Vec<_> = fit
            .points
            .iter()
            .filter(|p| p.kind.is_dynamic())
            .chain(
                fit.points
                    .iter()
                    .filter(|p| !p.kind.is_dynamic())
                    .step_by(every),
            )
            .collect();
        let predicted = |p: &crate::swerve::sysid::Point| {
            (p.voltage - m.ks * p.velocity.signum() - m.kv * p.velocity) / m.ka
        };
        let qs: Vec<(&str, f64, f64)> = pts
            .iter()
            .filter(|p| !p.kind.is_dynamic())
            .map(|p| (colour(p.kind), p.voltage, p.velocity))
            .collect();
        let vmax = qs.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
        let line: Vec<(f64, f64)> = (0..=40)
            .map(|i| -vmax + 2.0 * vmax * f64::from(i) / 40.0)
            .map(|v| {
                let s = if v.abs() > m.ks {
                    (v.abs() - m.ks) / m.kv * v.signum()
                } else {
                    0.0
                };
                (v, s)
            })
            .collect();
        h.push_str(&svg_plot(
            "quasistatic: velocity against voltage",
            "voltage (V)",
            "velocity (rot/s)",
            &qs,
            &line,
        ));
        let acc: Vec<(&str, f64, f64)> = pts
            .iter()
            .map(|p| (colour(p.kind), predicted(p), p.acceleration))
            .collect();
        let amax = acc.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
        h.push_str(&svg_plot(
            "acceleration: measured against the fit's",
            "fitted (rot/s²)",
            "measured (rot/s²)",
            &acc,
            &[(-amax, -amax), (amax, amax)],
        ));
        let res: Vec<(&str, f64, f64)> = pts
            .iter()
            .map(|p| (colour(p.kind), p.velocity, p.acceleration - predicted(p)))
            .collect();
        let vx = res.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
        h.push_str(&svg_plot(
            "residuals: measured − fitted acceleration",
            "velocity (rot/s)",
            "residual (rot/s²)",
            &res,
            &[(-vx, 0.0), (vx, 0.0)],
        ));
    }
    h.push_str("</body></html>\n");
    h
}
