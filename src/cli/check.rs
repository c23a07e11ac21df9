//! `swerve check`: the headless bring-up for CI.

// Doc comments here are clap's --help text, read by people in a terminal: no Markdown.
#![allow(clippy::doc_markdown)]

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use super::common::{BusArgs, Session, print_json, status};
use crate::bringup::check::{self, CheckOptions, CheckStatus, Plan};

/// Headless bring-up for CI: probe, offsets, steps, drive direction, module order, gyro.
///
/// Run the whole bring-up headless and report pass / fail / skip per check: probe, offsets
/// against the profile, step tests, drive direction, module order and gyro sign. The motion
/// checks run only with --arm (otherwise they are skipped); armed, the motor controllers are
/// configured from the profile and verified first (the `configure` check; --no-configure
/// skips it). Armed, the wiring check first moves one motor at a time to map which SPARK turns
/// which module and which way, and names the fault (swapped IDs, corners or encoders, an
/// inverted spin motor or encoder, a wrong steering ratio). A failing check carries its fix as
/// profile edits; --fix shows them as a diff and writes them (on confirmation, or --yes), as
/// offsets --write does: comments kept, atomic, PATH.bak, history for offsets. The gyro checks read the profile's gyro (navX on USB, Pigeon 2, Canandgyro) as
/// drive does; a calibrating or silent gyro is waited for (up to 20 s, robot still), and one
/// that still cannot be read fails gyro_sign with the reason. Exit 0: nothing failed; 1: a
/// check failed; 2: could not run.
#[allow(clippy::struct_excessive_bools)] // independent command-line flags
#[derive(Debug, Clone, Args)]
#[command(after_help = after_help())]
pub struct CheckArgs {
    #[command(flatten)]
    pub bus: BusArgs,

    /// A check plan (TOML).
    #[arg(long, value_name = "FILE")]
    pub plan: Option<PathBuf>,

    /// Also write the results as JUnit XML to FILE.
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,

    /// Allow the motion checks to move the wheels.
    #[arg(long)]
    pub arm: bool,

    /// Don't configure the motor controllers first: for a team whose robot code manages their
    /// configuration. The robot then moves on whatever the controllers hold (see swerve
    /// configure --dry-run), and the report says so.
    #[arg(long)]
    pub no_configure: bool,

    /// Every wheel faces forward now: compare each measured offset with the profile's (the
    /// offsets rows are skipped otherwise). The same as aligned = true under [offsets] in a plan.
    /// It also tells crossed motors from crossed encoders.
    #[arg(long)]
    pub aligned: bool,

    /// Apply the failing checks' fixes to the profile: show the combined diff, ask, then write
    /// it (comments kept, atomic, the previous file as PATH.bak). Run check again afterwards.
    #[arg(long)]
    pub fix: bool,

    /// With --fix: write without asking (for scripts).
    #[arg(long, requires = "fix")]
    pub yes: bool,

    /// Also write the run as a WPILib .wpilog (AdvantageScope): module states and setpoints
    /// during the step and motion checks (Swerve/ModuleStates, per-corner angles), the gyro
    /// (Swerve/Gyro), and each check's verdict (Check/NAME, a string).
    #[arg(long, value_name = "FILE")]
    pub wpilog: Option<PathBuf>,

    /// Also write a self-contained HTML report to FILE (verdicts and fixes, probe table, step
    /// responses, the wiring map as a drawing, drive directions): no network, no scripts.
    #[arg(long, value_name = "FILE.html")]
    pub report: Option<PathBuf>,
}

/// The heading that introduces the plan example in `--help` (a test finds the example by it).
pub const PLAN_HEADING: &str =
    "A plan (--plan FILE, TOML) selects checks and settings; every key is optional:";

fn after_help() -> String {
    let example: String = check::PLAN_EXAMPLE
        .lines()
        .map(|l| {
            if l.is_empty() {
                "\n".to_string()
            } else {
                format!("  {l}\n")
            }
        })
        .collect();
    format!(
        "Examples:\n  swerve check --profile robot.toml --arm --junit check.xml\n  swerve check --sim --arm --json\n  swerve check --profile robot.toml --arm --aligned --fix\n  swerve check --sim --arm --aligned --scenario tests/scenarios/healthy.toml\n\n{PLAN_HEADING}\n\n{example}"
    )
}

pub fn run(args: &CheckArgs) -> Result<u8> {
    let mut plan = match &args.plan {
        Some(p) => Plan::load(p).map_err(|e| anyhow::anyhow!("{e}"))?,
        None => Plan::default(),
    };
    plan.offsets.aligned |= args.aligned;
    let mut s = Session::open_moving(&args.bus, "check")?;
    if plan.offsets.aligned && s.sim.is_some() {
        eprintln!("simulated: every wheel is turned to face forward by hand first (--aligned)");
        s.sim_align_by_hand();
    }
    let mut progress = s.progress();
    let opts = CheckOptions {
        plan,
        arm: args.arm,
        no_configure: args.no_configure,
    };
    let mut rec = super::report::Recorder::new(&mut progress);
    let mut motion_log = crate::bringup::wpilog::MotionLog::new("check");
    let mut tee = crate::bringup::wpilog::Tee {
        inner: &mut rec,
        log: &mut motion_log,
    };
    let report = s.with_rig(|rig| check::check(rig, &opts, &mut tee))?;
    let traces = std::mem::take(&mut rec.traces);
    if let Some(path) = &args.wpilog {
        super::characterize::write_file(path, motion_log.finish().bytes())?;
    }
    if let Some(path) = &args.report {
        super::report::write(
            path,
            &super::report::check_html(&s.profile, &report, &traces),
        )?;
    }
    if let Some(path) = &args.junit {
        let xml = report.junit(&s.profile.robot.name);
        // The profile's atomic writer: a regular file or a missing path only (a device node,
        // FIFO or directory is refused and left alone), no half-written report.
        crate::profile::edit::replace_file(path, xml.as_bytes(), None, false, None)
            .with_context(|| format!("--junit {}", path.display()))?;
    }
    let fixed = if args.fix {
        Some(apply_fixes(&s, &report, args.yes, s.output.is_json())?)
    } else {
        None
    };
    if s.output.is_json() {
        #[derive(serde::Serialize)]
        struct WithFix<'a> {
            #[serde(flatten)]
            report: &'a check::CheckReport,
            #[serde(skip_serializing_if = "Option::is_none")]
            applied: Option<&'a Applied>,
        }
        print_json(&WithFix {
            report: &report,
            applied: fixed.as_ref(),
        })?;
    } else {
        for c in &report.checks {
            let tag = match c.status {
                CheckStatus::Pass => "PASS",
                CheckStatus::Fail => "FAIL",
                CheckStatus::Skip => "skip",
            };
            println!("{tag}  {:<28} {}", c.name, c.detail);
            if let Some(f) = &c.fix {
                println!("      fix: {}", f.advice);
                for e in &f.edits {
                    println!("        {}", edit_text(e));
                }
            }
        }
        let n = |st| report.checks.iter().filter(|c| c.status == st).count();
        println!(
            "{} passed, {} failed, {} skipped",
            n(CheckStatus::Pass),
            n(CheckStatus::Fail),
            n(CheckStatus::Skip)
        );
    }
    if let Some(a) = &fixed
        && !s.output.is_json()
    {
        println!("{}", a.summary);
    }
    Ok(status(report.ok()))
}

/// What `--fix` did (in `--json`: the report's `applied`).
#[derive(Debug, serde::Serialize)]
pub struct Applied {
    /// The profile file.
    pub profile: Option<String>,
    pub edits: Vec<check::Edit>,
    /// Whether the profile was written.
    pub written: bool,
    pub summary: String,
}

fn edit_text(e: &check::Edit) -> String {
    match &e.from {
        Some(f) => format!("{}: {f} -> {}", e.path, e.to),
        None => format!("{}: set {}", e.path, e.to),
    }
}

fn edit_value(v: check::EditValue) -> toml_edit::Value {
    match v {
        check::EditValue::Bool(b) => b.into(),
        check::EditValue::Int(i) => i.into(),
        check::EditValue::Float(f) => f.into(),
    }
}

/// `--fix`: every failing check's edits, shown as a diff of the profile, written on
/// confirmation the way `offsets --write` writes (comments kept, atomic, `.bak`; an offset as a
/// recorded calibration with its history entry).
fn apply_fixes(s: &Session, report: &check::CheckReport, yes: bool, json: bool) -> Result<Applied> {
    use crate::bringup::diagnosis;
    let failing: Vec<&check::Fix> = report
        .checks
        .iter()
        .filter(|c| c.status == CheckStatus::Fail)
        .filter_map(|c| c.fix.as_ref())
        .collect();
    let edits = diagnosis::combine(failing.iter().copied()).map_err(|e| anyhow::anyhow!(e))?;
    let profile = s.profile_path.as_ref().map(|p| p.display().to_string());
    let done = |written: bool, summary: String| Applied {
        profile: profile.clone(),
        edits: edits.clone(),
        written,
        summary,
    };
    if edits.is_empty() {
        let why = if report.ok() {
            "--fix: nothing failed, nothing to change".to_string()
        } else if failing.is_empty() {
            "--fix: no failing check has a fix the profile can express".to_string()
        } else {
            "--fix: the failing checks' fixes are not profile edits (see each fix above)"
                .to_string()
        };
        return Ok(done(false, why));
    }
    let path = s.profile_path.clone().context(
        "--fix edits a profile file, and the built-in seed robot has none: pass --profile FILE",
    )?;
    let mut ed = crate::profile::ProfileEditor::open(&path)
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let before = ed.text();
    let at = crate::profile::now_utc();
    for e in &edits {
        let module_offset = e
            .path
            .strip_prefix("modules.")
            .and_then(|rest| rest.strip_suffix(".offset_rotations"));
        match (module_offset, e.to) {
            (Some(key), check::EditValue::Float(to)) => {
                let corner = s
                    .profile
                    .corners
                    .iter()
                    .find(|c| crate::profile::key_text(&c.module) == key)
                    .with_context(|| format!("{}: no corner holds that module", e.path))?;
                // A computed correction, not a new measurement: no spread.
                ed.record_offset(&corner.name, to, 0.0, &at)
                    .map_err(|err| anyhow::anyhow!("{}: {err}", e.path))?;
            }
            _ => ed
                .set_path(&e.path, edit_value(e.to))
                .map_err(|err| anyhow::anyhow!("{}: {err}", path.display()))?,
        }
    }
    let diff = line_diff(&before, &ed.text());
    let out = format!("--- {p}\n+++ {p} (fixed)\n{diff}", p = path.display());
    if json {
        eprint!("{out}");
    } else {
        print!("{out}");
    }
    if !yes {
        use std::io::{BufRead as _, IsTerminal as _, Write as _};
        if !std::io::stdin().is_terminal() {
            return Ok(done(
                false,
                "--fix: not written (stdin is not a terminal to confirm on: pass --yes)".into(),
            ));
        }
        eprint!(
            "Write these {} edit(s) to {}? [y/N] ",
            edits.len(),
            path.display()
        );
        std::io::stderr().flush().ok();
        let mut line = String::new();
        std::io::stdin().lock().read_line(&mut line).ok();
        if !matches!(line.trim(), "y" | "Y" | "yes") {
            return Ok(done(false, "--fix: not written".into()));
        }
    }
    ed.save()
        .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    Ok(done(
        true,
        format!(
            "--fix: wrote {} edit(s) to {} (the previous file is {}.bak); run check again to \
             confirm",
            edits.len(),
            path.display(),
            path.display()
        ),
    ))
}

/// A line diff of `a` to `b` (longest common subsequence), each change with one line of
/// context and its line number in `a`.
#[allow(clippy::many_single_char_names)] // the textbook names of the LCS table
fn line_diff(a: &str, b: &str) -> String {
    let x: Vec<&str> = a.lines().collect();
    let y: Vec<&str> = b.lines().collect();
    let (n, m) = (x.len(), y.len());
    let mut l = vec![vec![0u32; m + 1]; n + 1];
    for i in (0..n).rev() {
        for j in (0..m).rev() {
            l[i][j] = if x[i] == y[j] {
                l[i + 1][j + 1] + 1
            } else {
                l[i + 1][j].max(l[i][j + 1])
            };
        }
    }
    // (kind, text, line in a): ' ' same, '-' removed, '+' added.
    let mut ops: Vec<(char, &str, usize)> = Vec::new();
    let (mut i, mut j) = (0, 0);
    while i < n || j < m {
        if i < n && j < m && x[i] == y[j] {
            ops.push((' ', x[i], i + 1));
            i += 1;
            j += 1;
        } else if i < n && (j == m || l[i + 1][j] >= l[i][j + 1]) {
            ops.push(('-', x[i], i + 1));
            i += 1;
        } else {
            ops.push(('+', y[j], i + 1));
            j += 1;
        }
    }
    let near = |k: usize| {
        ops[k.saturating_sub(1)..(k + 2).min(ops.len())]
            .iter()
            .any(|o| o.0 != ' ')
    };
    let mut out = String::new();
    let mut gap = true;
    for (k, op) in ops.iter().enumerate() {
        if near(k) {
            if gap {
                let _ = writeln!(out, "@@ line {} @@", op.2);
                gap = false;
            }
            let _ = writeln!(out, "{}{}", op.0, op.1);
        } else {
            gap = true;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn line_diff_shows_changes_with_context() {
        let d = super::line_diff("a\nb\nc\nd\ne\n", "a\nB\nc\nd\ne\nf\n");
        assert_eq!(d, "@@ line 1 @@\n a\n-b\n+B\n c\n@@ line 5 @@\n e\n+f\n");
    }
}
