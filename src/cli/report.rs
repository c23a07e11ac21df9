//! `--report FILE.html`: one self-contained HTML page a person can look at (a mentor on a phone,
//! a CI artifact). No network, no scripts: inline CSS and inline SVG only. It holds the verdict
//! table with each fix, the probe table, each module's step response (target, absolute and
//! relative angle against time, the settling band and the final-error limit drawn), the wiring
//! map as a drawing of the robot, and each drive-direction push (drive encoder and gyro yaw
//! against time, with what the check requires drawn) beside its row.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};

use crate::bringup::check::{
    CheckReport, CheckStatus, DRIVE_MIN_ROTATIONS, DriveTrace, YAW_MIN_DEG,
};
use crate::bringup::offsets::OffsetsReport;
use crate::bringup::probe::ProbeReport;
use crate::bringup::step::StepReport;
use crate::bringup::wiring::WiringMap;
use crate::bringup::{Event, Observer};
use crate::profile::Profile;

/// One step-response sample: seconds since the first step, target, absolute and relative angle
/// (degrees).
pub type Sample = (f64, f64, f64, Option<f64>);

/// An observer that passes every event on and keeps the step-response samples per corner.
pub struct Recorder<'a> {
    pub inner: &'a mut dyn Observer,
    pub traces: BTreeMap<String, Vec<Sample>>,
    /// Per corner: the time the current step started (on the continuous axis), and the last `t`.
    clock: BTreeMap<String, (f64, f64)>,
}

impl<'a> Recorder<'a> {
    pub fn new(inner: &'a mut dyn Observer) -> Self {
        Self {
            inner,
            traces: BTreeMap::new(),
            clock: BTreeMap::new(),
        }
    }
}

impl Observer for Recorder<'_> {
    fn event(&mut self, e: &Event<'_>) {
        if let Event::StepSample {
            corner,
            t,
            target_rad,
            absolute_rad,
            relative_rad,
        } = e
        {
            let t = t.as_secs_f64();
            let (base, last) = self
                .clock
                .entry((*corner).to_string())
                .or_insert((0.0, 0.0));
            if t < *last {
                // A new step: continue the time axis after the previous one.
                *base += *last;
            }
            *last = t;
            self.traces.entry((*corner).to_string()).or_default().push((
                *base + t,
                target_rad.to_degrees(),
                absolute_rad.to_degrees(),
                relative_rad.map(f64::to_degrees),
            ));
        }
        self.inner.event(e);
    }
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:1em;color:#111;background:#fff}\
h1{font-size:1.4em}h2{font-size:1.15em;margin-top:1.5em}\
table{border-collapse:collapse;width:100%;font-size:.9em}\
td,th{border:1px solid #ccc;padding:.3em .5em;vertical-align:top;text-align:left}\
.pass{background:#e3f6e3}.fail{background:#fbe1e1}.skip{background:#f1f1f1}\
.tag{font-weight:bold}code{font-size:.9em}svg{max-width:100%;height:auto}\
.wiring{max-width:600px;display:block}.plots{display:flex;flex-wrap:wrap;gap:1em}.plot{flex:1 1 420px}";

fn status_class(s: CheckStatus) -> &'static str {
    match s {
        CheckStatus::Pass => "pass",
        CheckStatus::Fail => "fail",
        CheckStatus::Skip => "skip",
    }
}

/// The page head and title block.
fn head(title: &str, summary: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>{t}</title><style>{STYLE}</style></head><body>\n<h1>{t}</h1>\n<p>{s}</p>\n",
        t = esc(title),
        s = esc(summary)
    )
}

/// A step-response plot: target (dashed), absolute (blue) and relative (orange) angle against
/// time, the settling band (±`band_deg` around the target) shaded and the final-error limit
/// (±`final_deg`, the step test's largest final error against the absolute encoder) dotted.
#[allow(clippy::many_single_char_names)] // plot geometry: width, height and the margins
#[allow(clippy::too_many_lines)] // one series after another
#[must_use]
pub fn step_svg(corner: &str, samples: &[Sample], band_deg: f64, final_deg: f64) -> String {
    let (w, h, l, r, t, b) = (600.0, 260.0, 50.0, 10.0, 20.0, 30.0);
    let mut out = String::new();
    let _ = write!(
        out,
        "<svg class=\"step\" data-corner=\"{c}\" viewBox=\"0 0 {w} {h}\" \
         xmlns=\"http://www.w3.org/2000/svg\" role=\"img\" aria-label=\"step response {c}\">",
        c = esc(corner)
    );
    if samples.is_empty() {
        out.push_str("<text x=\"20\" y=\"40\">no samples</text></svg>");
        return out;
    }
    let t_max = samples.last().map_or(1.0, |s| s.0).max(1e-3);
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in samples {
        let wide = band_deg.max(final_deg);
        for v in [Some(s.1 - wide), Some(s.1 + wide), Some(s.2), s.3]
            .into_iter()
            .flatten()
        {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if hi - lo < 1.0 {
        hi += 0.5;
        lo -= 0.5;
    }
    let x = |tv: f64| l + (tv / t_max) * (w - l - r);
    let y = |v: f64| t + (hi - v) / (hi - lo) * (h - t - b);
    // Axes and labels.
    let _ = write!(
        out,
        "<rect x=\"{l}\" y=\"{t}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#999\"/>",
        w - l - r,
        h - t - b
    );
    let _ = write!(
        out,
        "<text x=\"{l}\" y=\"14\" font-size=\"12\">{c}: angle (°) against time (s)</text>\
         <text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"end\">{t_max:.1} s</text>\
         <text x=\"4\" y=\"{}\" font-size=\"11\">{hi:.0}°</text>\
         <text x=\"4\" y=\"{}\" font-size=\"11\">{lo:.0}°</text>",
        w - r,
        h - 8.0,
        t + 10.0,
        h - b,
        c = esc(corner)
    );
    // The settling band: upper edge forward, lower edge back.
    let mut band = String::new();
    for s in samples {
        let _ = write!(band, "{:.1},{:.1} ", x(s.0), y(s.1 + band_deg));
    }
    for s in samples.iter().rev() {
        let _ = write!(band, "{:.1},{:.1} ", x(s.0), y(s.1 - band_deg));
    }
    let _ = write!(
        out,
        "<polygon class=\"band\" points=\"{}\" fill=\"#cfe8cf\" stroke=\"none\"/>",
        band.trim_end()
    );
    let line = |sel: &dyn Fn(&Sample) -> Option<f64>| {
        samples
            .iter()
            .filter_map(|s| sel(s).map(|v| format!("{:.1},{:.1}", x(s.0), y(v))))
            .collect::<Vec<_>>()
            .join(" ")
    };
    // The final-error limit: both edges in one path.
    let _ = write!(
        out,
        "<path class=\"final-limit\" d=\"M{} M{}\" fill=\"none\" stroke=\"#7a3db8\" \
         stroke-width=\"1\" stroke-dasharray=\"1 2\"/>",
        line(&|s| Some(s.1 + final_deg)).replace(' ', " L"),
        line(&|s| Some(s.1 - final_deg)).replace(' ', " L")
    );
    let _ = write!(
        out,
        "<polyline class=\"target\" points=\"{}\" fill=\"none\" stroke=\"#333\" \
         stroke-dasharray=\"5 3\"/>",
        line(&|s| Some(s.1))
    );
    let _ = write!(
        out,
        "<polyline class=\"absolute\" points=\"{}\" fill=\"none\" stroke=\"#1f5fbf\" \
         stroke-width=\"1.5\"/>",
        line(&|s| Some(s.2))
    );
    let rel = line(&|s| s.3);
    if !rel.is_empty() {
        let _ = write!(
            out,
            "<polyline class=\"relative\" points=\"{rel}\" fill=\"none\" stroke=\"#e07b00\" \
             stroke-width=\"1\"/>"
        );
    }
    let _ = write!(
        out,
        "<text x=\"{}\" y=\"{}\" font-size=\"10\">dashed: target · blue: absolute · orange: \
         relative (spin motor) · green: ±{band_deg}° settling · dotted: ±{final_deg}° final \
         error</text></svg>",
        l,
        h - 8.0
    );
    out
}

/// One panel of [`drive_svg`]: `series` (time, value) against time in the box at `top`, with
/// `limit` drawn as a dashed horizontal line (class `{class}-threshold`) and zero as a grey one.
#[allow(clippy::many_single_char_names)] // plot geometry
fn drive_panel(
    out: &mut String,
    (top, height): (f64, f64),
    t_max: f64,
    class: &str,
    title: &str,
    series: &[(f64, f64)],
    limit: f64,
) {
    let (w, l, r) = (600.0, 50.0, 10.0);
    let mut lo = series.iter().map(|p| p.1).fold(limit.min(0.0), f64::min);
    let mut hi = series.iter().map(|p| p.1).fold(limit.max(0.0), f64::max);
    let pad = ((hi - lo) * 0.1).max(1e-3);
    hi += pad;
    lo -= pad;
    let x = |tv: f64| l + (tv / t_max) * (w - l - r);
    let y = |v: f64| top + (hi - v) / (hi - lo) * height;
    let _ = write!(
        out,
        "<rect x=\"{l}\" y=\"{top}\" width=\"{}\" height=\"{height}\" fill=\"none\" \
         stroke=\"#999\"/><text x=\"{l}\" y=\"{:.1}\" font-size=\"12\">{}</text>\
         <text x=\"4\" y=\"{:.1}\" font-size=\"11\">{hi:.2}</text>\
         <text x=\"4\" y=\"{:.1}\" font-size=\"11\">{lo:.2}</text>\
         <line class=\"zero\" x1=\"{l}\" x2=\"{}\" y1=\"{z:.1}\" y2=\"{z:.1}\" stroke=\"#ccc\"/>\
         <line class=\"{class}-threshold\" x1=\"{l}\" x2=\"{}\" y1=\"{lim:.1}\" y2=\"{lim:.1}\" \
         stroke=\"#2e7d32\" stroke-dasharray=\"5 3\"/>",
        w - l - r,
        top - 4.0,
        esc(title),
        top + 10.0,
        top + height,
        w - r,
        w - r,
        z = y(0.0),
        lim = y(limit),
    );
    if series.is_empty() {
        let _ = write!(
            out,
            "<text x=\"{}\" y=\"{:.1}\" font-size=\"12\">no usable heading: the yaw was not \
             measured</text>",
            l + 10.0,
            top + height / 2.0
        );
        return;
    }
    let pts: Vec<String> = series
        .iter()
        .map(|p| format!("{:.1},{:.1}", x(p.0), y(p.1)))
        .collect();
    let _ = write!(
        out,
        "<polyline class=\"{class}\" points=\"{}\" fill=\"none\" stroke=\"#1f5fbf\" \
         stroke-width=\"1.5\"/>",
        pts.join(" ")
    );
}

/// A drive-direction push at one corner: its drive encoder's count (rotations since the push
/// began) against time with the smallest forward count the check requires, and below it the
/// gyro's yaw (degrees) with the smallest yaw in the direction a forward push at this corner
/// must turn the robot (WPILib's counter-clockwise-positive frame). A vertical line marks the end
/// of the push, where the check reads both.
#[must_use]
pub fn drive_svg(trace: &DriveTrace) -> String {
    let (w, h, l, r) = (600.0, 300.0, 50.0, 10.0);
    let mut out = String::new();
    let _ = write!(
        out,
        "<svg class=\"drive\" data-corner=\"{c}\" viewBox=\"0 0 {w} {h}\" \
         xmlns=\"http://www.w3.org/2000/svg\" role=\"img\" aria-label=\"drive direction {c}\">",
        c = esc(&trace.corner)
    );
    if trace.samples.is_empty() {
        out.push_str("<text x=\"20\" y=\"40\">no samples</text></svg>");
        return out;
    }
    let t_max = trace.samples.last().map_or(1.0, |s| s.0).max(1e-3);
    let encoder: Vec<(f64, f64)> = trace
        .samples
        .iter()
        .filter_map(|s| s.1.map(|v| (s.0, v)))
        .collect();
    let yaw: Vec<(f64, f64)> = trace
        .samples
        .iter()
        .filter_map(|s| s.2.map(|v| (s.0, v)))
        .collect();
    drive_panel(
        &mut out,
        (20.0, 100.0),
        t_max,
        "drive-encoder",
        &format!("{}: drive encoder (rot) against time (s)", trace.corner),
        &encoder,
        DRIVE_MIN_ROTATIONS,
    );
    let turn = if trace.expected_yaw_sign > 0.0 {
        "counter-clockwise"
    } else {
        "clockwise"
    };
    drive_panel(
        &mut out,
        (150.0, 100.0),
        t_max,
        "yaw",
        &format!("gyro yaw (°): a forward push here turns the robot {turn}"),
        &yaw,
        trace.expected_yaw_sign * YAW_MIN_DEG,
    );
    let xe = l + (trace.push_s / t_max) * (w - l - r);
    let _ = write!(
        out,
        "<line class=\"push-end\" x1=\"{xe:.1}\" x2=\"{xe:.1}\" y1=\"20\" y2=\"250\" \
         stroke=\"#333\" stroke-dasharray=\"2 2\"/>\
         <text x=\"{}\" y=\"{}\" font-size=\"11\" text-anchor=\"end\">{t_max:.2} s</text>\
         <text x=\"{l}\" y=\"{}\" font-size=\"10\">blue: measured · green: at least \
         {DRIVE_MIN_ROTATIONS} rot forward; {YAW_MIN_DEG}° {turn} (on the floor) · dotted: push \
         ends</text></svg>",
        w - r,
        h - 22.0,
        h - 8.0,
    );
    out
}

/// The wiring map as a drawing of the robot seen from above (front up): each corner with its
/// spin and drive SPARKs and what the map found them to turn, green where its row passed.
#[must_use]
pub fn wiring_svg(profile: &Profile, map: &WiringMap, report: &CheckReport) -> String {
    let (w, h) = (600.0, 400.0);
    let mut out = format!(
        "<svg class=\"wiring\" viewBox=\"0 0 {w} {h}\" xmlns=\"http://www.w3.org/2000/svg\" \
         role=\"img\" aria-label=\"wiring map\">\
         <rect x=\"200\" y=\"100\" width=\"200\" height=\"200\" fill=\"#f7f7f7\" stroke=\"#555\"/>\
         <polygon points=\"300,85 290,105 310,105\" fill=\"#555\"/>\
         <text x=\"300\" y=\"78\" font-size=\"12\" text-anchor=\"middle\">front</text>"
    );
    let reach = profile
        .corners
        .iter()
        .map(|c| c.position.x_m.abs().max(c.position.y_m.abs()))
        .fold(1e-3, f64::max);
    for c in &profile.corners {
        // +x forward is up, +y left is left.
        let cx = 300.0 - c.position.y_m / reach * 100.0;
        let cy = 200.0 - c.position.x_m / reach * 100.0;
        let row = report
            .checks
            .iter()
            .find(|k| k.name == format!("wiring.{}", c.name));
        let fill = match row.map(|k| k.status) {
            Some(CheckStatus::Pass) => "#4caf50",
            Some(CheckStatus::Fail) => "#e53935",
            _ => "#9e9e9e",
        };
        let spin = map.spin_of(&c.name);
        let turns = spin
            .and_then(|s| s.turns.clone())
            .unwrap_or_else(|| "nothing".into());
        let drive = map.drive_of(&c.name).and_then(|d| d.steers.clone());
        let anchor = if c.position.y_m > 0.0 { "end" } else { "start" };
        let tx = if c.position.y_m > 0.0 {
            cx - 16.0
        } else {
            cx + 16.0
        };
        let _ = write!(
            out,
            "<circle class=\"corner\" data-corner=\"{n}\" cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"12\" \
             fill=\"{fill}\"/>\
             <text x=\"{tx:.1}\" y=\"{:.1}\" font-size=\"12\" text-anchor=\"{anchor}\">{n}</text>\
             <text x=\"{tx:.1}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"{anchor}\">spin {} → \
             {}</text>\
             <text x=\"{tx:.1}\" y=\"{:.1}\" font-size=\"11\" text-anchor=\"{anchor}\">drive {}{}\
             </text>",
            cy - 8.0,
            cy + 6.0,
            c.spin_id,
            esc(&turns),
            cy + 20.0,
            c.drive_id,
            drive
                .map(|d| format!(" → steers {}", esc(&d)))
                .unwrap_or_default(),
            n = esc(&c.name),
        );
    }
    out.push_str("</svg>");
    out
}

fn verdict_table(report: &CheckReport) -> String {
    let mut out = String::from(
        "<table class=\"verdicts\"><tr><th>check</th><th>result</th><th>detail</th><th>fix</th>\
         </tr>\n",
    );
    for c in &report.checks {
        let fix = c.fix.as_ref().map_or_else(String::new, |f| {
            let edits: Vec<String> = f
                .edits
                .iter()
                .map(|e| {
                    format!(
                        "<code>{}: {} → {}</code>",
                        esc(&e.path),
                        e.from.map_or_else(|| "(unset)".into(), |v| v.to_string()),
                        e.to
                    )
                })
                .collect();
            format!("{}<br>{}", esc(&f.advice), edits.join("<br>"))
        });
        let _ = writeln!(
            out,
            "<tr class=\"{cls}\"><td>{}</td><td class=\"tag\">{}</td><td>{}</td><td>{fix}</td></tr>",
            esc(&c.name),
            c.status.name(),
            esc(&c.detail),
            cls = status_class(c.status)
        );
    }
    out.push_str("</table>\n");
    out
}

fn probe_table(p: &ProbeReport) -> String {
    let mut out = String::from(
        "<table class=\"probe\"><tr><th>device</th><th>ID</th><th>kind</th><th>status</th>\
         <th>firmware</th><th>Hz</th><th>detail</th></tr>\n",
    );
    for d in &p.devices {
        let st = serde_json::to_value(d.status)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let _ = writeln!(
            out,
            "<tr><td>{}</td><td>{}</td><td>{} {}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(d.role.as_deref().unwrap_or("")),
            d.id,
            esc(&d.vendor),
            esc(&d.kind),
            esc(&st),
            esc(d.firmware.as_deref().unwrap_or("")),
            d.hz.map_or_else(String::new, |h| format!("{h:.0}")),
            esc(d.detail.as_deref().unwrap_or(""))
        );
    }
    out.push_str("</table>\n");
    out
}

fn plots(step: Option<&StepReport>, traces: &BTreeMap<String, Vec<Sample>>) -> String {
    let defaults = crate::bringup::step::Thresholds::default();
    let th = step.map_or(&defaults, |s| &s.thresholds);
    let (band, limit) = (th.settle_band_deg, th.final_error_deg);
    let mut out = String::from("<div class=\"plots\">");
    for (corner, samples) in traces {
        let _ = write!(
            out,
            "<div class=\"plot\">{}</div>",
            step_svg(corner, samples, band, limit)
        );
    }
    out.push_str("</div>\n");
    if let Some(s) = step {
        out.push_str(
            "<table class=\"steps\"><tr><th>corner</th><th>result</th><th>ratio</th>\
             <th>problems</th></tr>\n",
        );
        for c in &s.corners {
            let _ = writeln!(
                out,
                "<tr class=\"{}\"><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                if c.passed { "pass" } else { "fail" },
                esc(&c.corner),
                if c.passed { "pass" } else { "fail" },
                c.measured_ratio
                    .map_or_else(|| "—".into(), |r| format!("{r:.2}")),
                esc(&c.problems.join("; "))
            );
        }
        out.push_str("</table>\n");
    }
    out
}

/// `check --report`.
#[must_use]
pub fn check_html(
    profile: &Profile,
    report: &CheckReport,
    traces: &BTreeMap<String, Vec<Sample>>,
) -> String {
    let n = |st| report.checks.iter().filter(|c| c.status == st).count();
    let mut out = head(
        &format!("swerve check: {}", profile.robot.name),
        &format!(
            "{} passed, {} failed, {} skipped",
            n(CheckStatus::Pass),
            n(CheckStatus::Fail),
            n(CheckStatus::Skip)
        ),
    );
    out.push_str("<h2>Verdicts</h2>\n");
    out.push_str(&verdict_table(report));
    if let Some(map) = &report.measured.wiring {
        out.push_str("<h2>Wiring map</h2>\n");
        out.push_str(&wiring_svg(profile, map, report));
        let _ = writeln!(
            out,
            "<p>Not established by the sensors: {}</p>",
            esc(&map.not_established.join("; "))
        );
    }
    if let Some(p) = &report.measured.probe {
        out.push_str("<h2>Probe</h2>\n");
        out.push_str(&probe_table(p));
    }
    if !traces.is_empty() || report.measured.step.is_some() {
        out.push_str("<h2>Step responses</h2>\n");
        out.push_str(&plots(report.measured.step.as_ref(), traces));
    }
    let drive: Vec<_> = report
        .checks
        .iter()
        .filter(|c| c.name.starts_with("drive_direction"))
        .collect();
    if !drive.is_empty() {
        out.push_str(
            "<h2>Drive direction</h2>\n<table><tr><th>corner</th><th>result</th><th>what the \
             drive encoder and the gyro saw</th></tr>\n",
        );
        for c in drive {
            let _ = writeln!(
                out,
                "<tr class=\"{}\"><td>{}</td><td>{}</td><td>{}</td></tr>",
                status_class(c.status),
                esc(c.name.trim_start_matches("drive_direction.")),
                c.status.name(),
                esc(&c.detail)
            );
        }
        out.push_str("</table>\n");
        if !report.measured.drive.is_empty() {
            out.push_str("<div class=\"plots\">");
            for t in &report.measured.drive {
                let _ = write!(out, "<div class=\"plot\">{}</div>", drive_svg(t));
            }
            out.push_str("</div>\n");
        }
    }
    out.push_str("</body></html>\n");
    out
}

/// `step --report`.
#[must_use]
pub fn step_html(
    profile: &Profile,
    report: &StepReport,
    traces: &BTreeMap<String, Vec<Sample>>,
) -> String {
    let passed = report.corners.iter().filter(|c| c.passed).count();
    let mut out = head(
        &format!("swerve step: {}", profile.robot.name),
        &format!("{passed} of {} modules passed", report.corners.len()),
    );
    out.push_str(&plots(Some(report), traces));
    out.push_str("</body></html>\n");
    out
}

/// `offsets --report`.
#[must_use]
pub fn offsets_html(profile: &Profile, report: &OffsetsReport) -> String {
    let mut out = head(
        &format!("swerve offsets: {}", profile.robot.name),
        &format!("{} modules measured", report.corners.len()),
    );
    out.push_str(
        "<table class=\"offsets\"><tr><th>corner</th><th>module</th><th>offset (rot)</th>\
         <th>offset (°)</th><th>spread (°)</th><th>change from the profile (°)</th>\
         <th>warnings</th></tr>\n",
    );
    for c in &report.corners {
        let _ = writeln!(
            out,
            "<tr class=\"{}\"><td>{}</td><td>{}</td><td>{:.6}</td><td>{:.2}</td><td>{:.2}</td>\
             <td>{}</td><td>{}</td></tr>",
            if c.warnings.is_empty() {
                "pass"
            } else {
                "fail"
            },
            esc(&c.corner),
            esc(&c.module),
            c.offset_rotations,
            c.offset_deg,
            c.spread_deg,
            c.change_deg
                .map_or_else(|| "—".into(), |d| format!("{d:+.2}")),
            esc(&c.warnings.join("; "))
        );
    }
    out.push_str("</table>\n");
    for e in &report.errors {
        let _ = writeln!(out, "<p class=\"fail\">{}</p>", esc(e));
    }
    out.push_str("</body></html>\n");
    out
}

/// Writes `html` to `path` with the profile's atomic writer (as `--junit`): a regular file or a
/// missing path only, never half-written.
pub fn write(path: &Path, html: &str) -> Result<()> {
    crate::profile::edit::replace_file(path, html.as_bytes(), None, false, None)
        .with_context(|| format!("--report {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every point of every polyline/path `points="x,y x,y …"` attribute in `svg`.
    fn points_of(svg: &str) -> Vec<(f64, f64)> {
        svg.split("points=\"")
            .skip(1)
            .flat_map(|p| p.split('"').next().unwrap().split(' ').map(str::to_string))
            .map(|xy| {
                let (x, y) = xy.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }

    #[test]
    fn step_svg_draws_every_series_and_the_band_inside_its_box() {
        let samples: Vec<Sample> = (0..50)
            .map(|i| {
                let t = f64::from(i) * 0.02;
                (
                    t,
                    90.0,
                    90.0 * (1.0 - (-t * 8.0).exp()),
                    Some(91.0 * (1.0 - (-t * 8.0).exp())),
                )
            })
            .collect();
        let svg = step_svg("front_left", &samples, 2.0, 1.0);
        assert!(svg.starts_with("<svg class=\"step\" data-corner=\"front_left\""));
        for class in ["band", "target", "absolute", "relative"] {
            assert_eq!(
                svg.matches(&format!("class=\"{class}\"")).count(),
                1,
                "{class}"
            );
        }
        // Every plotted point lies inside the plot area (50..590 × 20..230).
        let pts = points_of(&svg);
        assert!(pts.len() > 150);
        assert!(
            pts.iter()
                .all(|&(x, y)| (49.9..=590.1).contains(&x) && (19.9..=230.1).contains(&y))
        );
        assert!(svg.ends_with("</svg>"));
        assert!(step_svg("x", &[], 2.0, 1.0).contains("no samples"));
        // The final-error limit: one path, both edges, a point per sample each, 1° either side
        // of the target (inside the 2° band).
        assert_eq!(svg.matches("class=\"final-limit\"").count(), 1);
        let d = svg.split("class=\"final-limit\" d=\"").nth(1).unwrap();
        let d = d.split('"').next().unwrap();
        let edges: Vec<Vec<f64>> = d
            .split('M')
            .skip(1)
            .map(|e| {
                e.split(" L")
                    .map(|xy| xy.trim().split_once(',').unwrap().1.parse().unwrap())
                    .collect()
            })
            .collect();
        assert_eq!(edges.len(), 2);
        assert!(edges.iter().all(|e| e.len() == samples.len()));
        let band_top: f64 = svg
            .split("class=\"band\" points=\"")
            .nth(1)
            .and_then(|p| p.split(' ').next())
            .and_then(|xy| xy.split_once(','))
            .map(|(_, y)| y.parse().unwrap())
            .unwrap();
        // SVG y grows downwards: band top (92°) < upper limit (91°) < lower limit (89°).
        assert!(band_top < edges[0][0] && edges[0][0] < edges[1][0], "{d}");
        // A limit wider than the band still fits in the box.
        let wide = step_svg("front_left", &samples, 1.0, 5.0);
        let d = wide.split("class=\"final-limit\" d=\"").nth(1).unwrap();
        let ys: Vec<f64> = d.split('"').next().unwrap()[1..]
            .split(['M', 'L'])
            .map(|xy| xy.trim().split_once(',').unwrap().1.parse().unwrap())
            .collect();
        assert!(ys.iter().all(|y| (19.9..=230.1).contains(y)), "{ys:?}");
    }

    fn trace(yaw: bool, expected_yaw_sign: f64) -> DriveTrace {
        DriveTrace {
            corner: "front_left".into(),
            samples: (0..40)
                .map(|i| {
                    let t = f64::from(i) * 0.02;
                    let push = t.min(0.5);
                    (t, Some(0.8 * push), yaw.then_some(-3.0 * push))
                })
                .collect(),
            push_s: 0.5,
            expected_yaw_sign,
        }
    }

    /// The `y1` of every `<line>` of `class`.
    fn lines_of(svg: &str, class: &str) -> Vec<f64> {
        svg.split(&format!("<line class=\"{class}\""))
            .skip(1)
            .map(|l| {
                l.split("y1=\"")
                    .nth(1)
                    .unwrap()
                    .split('"')
                    .next()
                    .unwrap()
                    .parse()
                    .unwrap()
            })
            .collect()
    }

    #[test]
    fn drive_svg_draws_the_encoder_the_yaw_and_what_the_check_requires() {
        // Front-left (y > 0): a forward push turns the robot clockwise (negative yaw).
        let svg = drive_svg(&trace(true, -1.0));
        assert!(svg.starts_with("<svg class=\"drive\" data-corner=\"front_left\""));
        assert!(svg.ends_with("</svg>"));
        for class in [
            "drive-encoder",
            "yaw",
            "drive-encoder-threshold",
            "yaw-threshold",
        ] {
            assert_eq!(
                svg.matches(&format!("class=\"{class}\"")).count(),
                1,
                "{class}"
            );
        }
        assert_eq!(svg.matches("class=\"push-end\"").count(), 1);
        assert!(svg.contains("turns the robot clockwise"));
        // Two zero lines; the encoder's threshold above its zero (more rotations), the yaw's
        // below its zero (clockwise is negative).
        let zeros = lines_of(&svg, "zero");
        assert_eq!(zeros.len(), 2);
        assert!(lines_of(&svg, "drive-encoder-threshold")[0] < zeros[0]);
        assert!(lines_of(&svg, "yaw-threshold")[0] > zeros[1]);
        // A right corner's threshold is on the counter-clockwise side.
        let right = drive_svg(&trace(true, 1.0));
        assert!(lines_of(&right, "yaw-threshold")[0] < lines_of(&right, "zero")[1]);
        assert!(right.contains("counter-clockwise"));
        // Every point inside the two panels (50..590 × 20..120 and 150..250).
        let pts = points_of(&svg);
        assert_eq!(pts.len(), 80);
        assert!(pts.iter().all(|&(x, y)| (49.9..=590.1).contains(&x)
            && ((19.9..=120.1).contains(&y) || (149.9..=250.1).contains(&y))));
        // Without a usable heading: no yaw series, and it says so.
        let blind = drive_svg(&trace(false, -1.0));
        assert!(!blind.contains("class=\"yaw\""));
        assert!(blind.contains("no usable heading"));
        assert!(drive_svg(&DriveTrace::default()).contains("no samples"));
    }

    #[test]
    fn esc_escapes_markup() {
        assert_eq!(esc("<a & \"b\">"), "&lt;a &amp; &quot;b&quot;&gt;");
    }
}
