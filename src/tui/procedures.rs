//! Live views for the bring-up procedures, fed by their [`Observer`] events:
//! * `offsets` — a dial per module: the latest raw absolute reading as a needle, the spread of
//!   the samples so far as an arc, sample count and magnet health;
//! * `step` — a response plot of the current corner's step: target, absolute and relative
//!   module angle against time, with the finished steps listed;
//! * `probe` — listening progress, then the device table;
//! * `gyro` — a dial: the heading as a needle (forward up, counter-clockwise as the robot turns
//!   seen from above), the range turned so far as an arc, continuous degrees, turn rate, update
//!   rate, bad packets and the gyro's state.
//!
//! [`LiveState`] is an [`Observer`]: the procedure's thread feeds it, the face renders it with
//! [`render`]. [`run_live`] does both for a procedure on an interactive terminal.

use std::f64::consts::TAU;
use std::sync::{Arc, Mutex, PoisonError};
use std::time::{Duration, Instant};

use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Circle, Line as CLine};
use ratatui::widgets::{
    Axis, Block, Cell, Chart, Dataset, Gauge, GraphType, Paragraph, Row, Table,
};

use crate::bringup::probe::ProbeReport;
use crate::bringup::{Event, Observer};

/// Which procedure the view is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Procedure {
    Probe,
    Offsets,
    Step,
    Gyro,
}

/// The gyro as the `gyro` view shows it.
#[derive(Debug, Clone, PartialEq)]
pub struct GyroView {
    pub reading: crate::bringup::heading::GyroReading,
    pub min_deg: Option<f64>,
    pub max_deg: Option<f64>,
}

/// One corner's samples in `offsets`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Dial {
    pub samples: usize,
    pub of: usize,
    /// Latest raw reading, rotations.
    pub latest: f64,
    /// Unwrapped readings relative to the first (for the spread), rotations.
    pub first: Option<f64>,
    pub min_rel: f64,
    pub max_rel: f64,
    pub health: Option<String>,
}

impl Dial {
    fn add(&mut self, raw: f64, index: usize, of: usize, health: Option<&str>) {
        let first = *self.first.get_or_insert(raw);
        let mut rel = raw - first;
        rel -= rel.round();
        self.min_rel = self.min_rel.min(rel);
        self.max_rel = self.max_rel.max(rel);
        self.latest = raw;
        self.samples = index;
        self.of = of;
        self.health = health.map(str::to_string);
    }

    /// Spread of the samples, degrees.
    #[must_use]
    pub fn spread_deg(&self) -> f64 {
        (self.max_rel - self.min_rel) * 360.0
    }
}

/// One step response being plotted.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepTrace {
    pub corner: String,
    pub target_deg: f64,
    /// (t s, absolute deg, relative deg)
    pub points: Vec<(f64, f64, Option<f64>)>,
}

/// What a live view knows.
#[derive(Debug, Clone)]
pub struct LiveState {
    pub procedure: Procedure,
    pub title: String,
    pub phase: String,
    pub listening: Option<(Duration, Duration, u64, usize)>,
    /// One dial per corner, in the order the procedure reports them.
    pub dials: Vec<(String, Dial)>,
    pub step: Option<StepTrace>,
    /// Finished steps: (corner, target, passed, summary).
    pub steps_done: Vec<(String, f64, bool, String)>,
    pub checks: Vec<(String, String, String)>,
    pub probe: Option<ProbeReport>,
    pub gyro: Option<GyroView>,
    pub log: Vec<String>,
    pub done: bool,
}

impl LiveState {
    #[must_use]
    pub fn new(procedure: Procedure, title: impl Into<String>) -> Self {
        Self {
            procedure,
            title: title.into(),
            phase: String::new(),
            listening: None,
            dials: Vec::new(),
            step: None,
            steps_done: Vec::new(),
            checks: Vec::new(),
            probe: None,
            gyro: None,
            log: Vec::new(),
            done: false,
        }
    }

    fn push_log(&mut self, line: String) {
        if self.log.len() == 200 {
            self.log.remove(0);
        }
        self.log.push(line);
    }
}

impl Observer for LiveState {
    fn event(&mut self, e: &Event<'_>) {
        match e {
            Event::Phase { name, detail } => {
                self.phase = if detail.is_empty() {
                    (*name).to_string()
                } else {
                    format!("{name}: {detail}")
                };
                let p = self.phase.clone();
                self.push_log(p);
            }
            Event::Listening {
                elapsed,
                total,
                frames,
                devices,
            } => self.listening = Some((*elapsed, *total, *frames, *devices)),
            Event::EncoderSample {
                corner,
                index,
                of,
                raw_rotations,
                health,
            } => {
                let i = self
                    .dials
                    .iter()
                    .position(|(c, _)| c == corner)
                    .unwrap_or_else(|| {
                        self.dials.push(((*corner).to_string(), Dial::default()));
                        self.dials.len() - 1
                    });
                self.dials[i].1.add(*raw_rotations, *index, *of, *health);
            }
            Event::StepSample {
                corner,
                t,
                target_rad,
                absolute_rad,
                relative_rad,
            } => {
                let target_deg = target_rad.to_degrees();
                let same = self.step.as_ref().is_some_and(|s| {
                    s.corner == *corner && (s.target_deg - target_deg).abs() < 1e-9
                });
                if !same {
                    self.step = Some(StepTrace {
                        corner: (*corner).to_string(),
                        target_deg,
                        points: Vec::new(),
                    });
                }
                if let Some(s) = self.step.as_mut() {
                    s.points.push((
                        t.as_secs_f64(),
                        absolute_rad.to_degrees(),
                        relative_rad.map(f64::to_degrees),
                    ));
                }
            }
            Event::StepDone {
                corner,
                target_deg,
                passed,
                summary,
            } => {
                self.steps_done.push((
                    (*corner).to_string(),
                    *target_deg,
                    *passed,
                    summary.clone(),
                ));
                self.push_log(e.to_string());
            }
            Event::Check {
                name,
                status,
                detail,
            } => {
                self.checks.push((
                    (*name).to_string(),
                    (*status).to_string(),
                    (*detail).to_string(),
                ));
                self.push_log(e.to_string());
            }
            Event::Arm { .. } | Event::Warning { .. } => self.push_log(e.to_string()),
            Event::GyroSample {
                reading,
                min_deg,
                max_deg,
                ..
            } => {
                self.gyro = Some(GyroView {
                    reading: (*reading).clone(),
                    min_deg: *min_deg,
                    max_deg: *max_deg,
                });
            }
            // The DataLog's (`--wpilog`); the screen shows the checks' verdicts.
            Event::MotionCycle { .. } => {}
        }
    }
}

/// Draws the live view of `s` into `area`.
pub fn render(f: &mut Frame<'_>, area: Rect, s: &LiveState) {
    let outer = Block::bordered().title(Span::styled(
        format!(" {} ", s.title),
        Style::default().add_modifier(Modifier::BOLD),
    ));
    let inner = outer.inner(area);
    f.render_widget(outer, area);
    let rows = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(6),
        Constraint::Length(6),
    ])
    .split(inner);
    let phase = if s.done {
        format!("done — {}  (any key to leave)", s.phase)
    } else {
        s.phase.clone()
    };
    f.render_widget(Paragraph::new(phase), rows[0]);
    match s.procedure {
        Procedure::Probe => render_probe(f, rows[1], s),
        Procedure::Offsets => render_dials(f, rows[1], s),
        Procedure::Step => render_step(f, rows[1], s),
        Procedure::Gyro => render_gyro(f, rows[1], s),
    }
    let n = usize::from(rows[2].height.saturating_sub(2));
    let tail: Vec<Line> = s
        .log
        .iter()
        .skip(s.log.len().saturating_sub(n))
        .map(|l| Line::raw(l.clone()))
        .collect();
    f.render_widget(
        Paragraph::new(tail).block(Block::bordered().title(" Log ")),
        rows[2],
    );
}

fn render_probe(f: &mut Frame<'_>, area: Rect, s: &LiveState) {
    let Some(r) = &s.probe else {
        let (ratio, label) = s.listening.map_or((0.0, "waiting".to_string()), |l| {
            (
                (l.0.as_secs_f64() / l.1.as_secs_f64().max(1e-9)).clamp(0.0, 1.0),
                format!(
                    "listening {:.1}/{:.1} s: {} frames from {} devices",
                    l.0.as_secs_f64(),
                    l.1.as_secs_f64(),
                    l.2,
                    l.3
                ),
            )
        });
        let rows = Layout::vertical([Constraint::Length(3), Constraint::Min(0)]).split(area);
        f.render_widget(
            Gauge::default()
                .block(Block::bordered().title(" Listening "))
                .ratio(ratio)
                .label(label),
            rows[0],
        );
        return;
    };
    let header = Row::new(["role", "id", "vendor", "kind", "status", "firmware", "Hz"])
        .style(Style::default().add_modifier(Modifier::BOLD));
    let rows: Vec<Row> = r
        .devices
        .iter()
        .map(|d| {
            let status = d.status.name();
            let color = match status {
                "present" => Color::Green,
                "unexpected" => Color::Yellow,
                _ => Color::Red,
            };
            Row::new(vec![
                Cell::from(d.role.clone().unwrap_or_else(|| "?".into())),
                Cell::from(d.id.to_string()),
                Cell::from(d.vendor.clone()),
                Cell::from(d.kind.clone()),
                Cell::from(Span::styled(status, Style::default().fg(color))),
                Cell::from(d.firmware.clone().unwrap_or_else(|| "—".into())),
                Cell::from(d.hz.map_or_else(|| "—".into(), |h| format!("{h:.0}"))),
            ])
        })
        .collect();
    let title = format!(
        " Devices: bus load {:.0}%{} ",
        r.bus_load * 100.0,
        if r.roborio {
            "  ROBORIO ON THE BUS"
        } else {
            ""
        }
    );
    let table = Table::new(
        rows,
        [
            Constraint::Length(20),
            Constraint::Length(4),
            Constraint::Length(7),
            Constraint::Length(16),
            Constraint::Length(11),
            Constraint::Length(12),
            Constraint::Length(5),
        ],
    )
    .header(header)
    .block(Block::bordered().title(title));
    f.render_widget(table, area);
}

fn render_dials(f: &mut Frame<'_>, area: Rect, s: &LiveState) {
    if s.dials.is_empty() {
        f.render_widget(
            Paragraph::new("waiting for absolute-encoder samples…")
                .block(Block::bordered().title(" Modules ")),
            area,
        );
        return;
    }
    let n = s.dials.len() as u32;
    let cols = Layout::horizontal(vec![Constraint::Ratio(1, n); s.dials.len()]).split(area);
    for ((corner, d), col) in s.dials.iter().zip(cols.iter()) {
        let rows = Layout::vertical([Constraint::Min(5), Constraint::Length(3)]).split(*col);
        let (xb, yb) = super::widgets::square_bounds(rows[0], -1.2, 1.2, -1.2, 1.2);
        let canvas = Canvas::default()
            .block(Block::bordered().title(format!(" {corner} ")))
            .marker(Marker::Braille)
            .x_bounds(xb)
            .y_bounds(yb)
            .paint(|ctx| {
                ctx.draw(&Circle {
                    x: 0.0,
                    y: 0.0,
                    radius: 1.0,
                    color: Color::Gray,
                });
                // Zero (the raw reading 0) at the top, readings increasing counter-clockwise.
                let at = |rot: f64, r: f64| {
                    let a = rot * TAU + std::f64::consts::FRAC_PI_2;
                    (r * a.cos(), r * a.sin())
                };
                let (zx, zy) = at(0.0, 1.0);
                ctx.draw(&CLine::new(zx * 0.85, zy * 0.85, zx, zy, Color::DarkGray));
                if let Some(first) = d.first {
                    let steps = 24;
                    for k in 0..steps {
                        let a0 = first
                            + d.min_rel
                            + (d.max_rel - d.min_rel) * f64::from(k) / f64::from(steps);
                        let a1 = first
                            + d.min_rel
                            + (d.max_rel - d.min_rel) * f64::from(k + 1) / f64::from(steps);
                        let (x0, y0) = at(a0, 1.08);
                        let (x1, y1) = at(a1, 1.08);
                        ctx.draw(&CLine::new(x0, y0, x1, y1, Color::Yellow));
                    }
                }
                let (nx, ny) = at(d.latest, 0.9);
                ctx.draw(&CLine::new(0.0, 0.0, nx, ny, Color::LightGreen));
            });
        f.render_widget(canvas, rows[0]);
        let health = d.health.clone().unwrap_or_else(|| "—".into());
        let text = vec![
            Line::raw(format!("{:.4} rot  {:.2}°", d.latest, d.latest * 360.0)),
            Line::raw(format!(
                "{}/{}  spread {:.2}°",
                d.samples,
                d.of,
                d.spread_deg()
            )),
            Line::raw(format!("magnet {health}")),
        ];
        f.render_widget(Paragraph::new(text), rows[1]);
    }
}

fn render_gyro(f: &mut Frame<'_>, area: Rect, s: &LiveState) {
    let Some(view) = &s.gyro else {
        f.render_widget(
            Paragraph::new("waiting for the gyro…").block(Block::bordered().title(" Gyro ")),
            area,
        );
        return;
    };
    let cols =
        Layout::horizontal([Constraint::Percentage(55), Constraint::Percentage(45)]).split(area);
    let rd = &view.reading;
    let (xb, yb) = super::widgets::square_bounds(cols[0], -1.2, 1.2, -1.2, 1.2);
    // Heading 0 (forward) at the top, counter-clockwise as seen from above.
    let at = |deg: f64, rad: f64| {
        let a = deg.to_radians() + std::f64::consts::FRAC_PI_2;
        (rad * a.cos(), rad * a.sin())
    };
    let ok = rd.state == crate::bringup::heading::GyroState::Ok;
    let canvas = Canvas::default()
        .block(Block::bordered().title(" Heading (seen from above, forward up) "))
        .marker(Marker::Braille)
        .x_bounds(xb)
        .y_bounds(yb)
        .paint(|ctx| {
            ctx.draw(&Circle {
                x: 0.0,
                y: 0.0,
                radius: 1.0,
                color: Color::Gray,
            });
            for k in 0..4 {
                let (x, y) = at(f64::from(k) * 90.0, 1.0);
                ctx.draw(&CLine::new(x * 0.88, y * 0.88, x, y, Color::DarkGray));
            }
            if let (Some(lo), Some(hi)) = (view.min_deg, view.max_deg) {
                let span = (hi - lo).min(360.0);
                let steps = 36;
                for k in 0..steps {
                    let a0 = lo + span * f64::from(k) / f64::from(steps);
                    let a1 = lo + span * f64::from(k + 1) / f64::from(steps);
                    let (x0, y0) = at(a0, 1.08);
                    let (x1, y1) = at(a1, 1.08);
                    ctx.draw(&CLine::new(x0, y0, x1, y1, Color::Yellow));
                }
            }
            if let Some(h) = rd.heading_rad {
                let (nx, ny) = at(h.to_degrees(), 0.9);
                let color = if ok { Color::LightGreen } else { Color::Red };
                ctx.draw(&CLine::new(0.0, 0.0, nx, ny, color));
            }
        });
    f.render_widget(canvas, cols[0]);
    let num =
        |v: Option<f64>, unit: &str| v.map_or_else(|| "—".into(), |v| format!("{v:+.2}{unit}"));
    let state_style = Style::default().fg(if ok { Color::Green } else { Color::Red });
    let mut lines = vec![
        Line::from(vec![
            Span::raw("state    "),
            Span::styled(rd.state.name(), state_style.add_modifier(Modifier::BOLD)),
        ]),
        Line::raw(format!(
            "heading  {}",
            num(rd.heading_rad.map(f64::to_degrees), "°")
        )),
        Line::raw(format!(
            "rate     {}",
            num(rd.rate_radps.map(f64::to_degrees), "°/s")
        )),
        Line::raw(format!(
            "range    {} … {}",
            num(view.min_deg, "°"),
            num(view.max_deg, "°")
        )),
        Line::raw(format!(
            "updates  {}  ({} samples)",
            rd.update_hz
                .map_or_else(|| "—".into(), |h| format!("{h:.0} Hz")),
            rd.samples
        )),
        Line::raw(format!(
            "age      {}",
            rd.age_s
                .map_or_else(|| "—".into(), |a| format!("{:.0} ms", a * 1e3))
        )),
        Line::raw(format!("bad pkts {}", rd.bad_packets)),
    ];
    if rd.magnetic_disturbance == Some(true) {
        lines.push(Line::styled(
            "magnetic disturbance",
            Style::default().fg(Color::Yellow),
        ));
    }
    if let Some(d) = &rd.detail {
        lines.push(Line::styled(d.clone(), Style::default().fg(Color::Red)));
    }
    f.render_widget(
        Paragraph::new(lines)
            .wrap(ratatui::widgets::Wrap { trim: true })
            .block(Block::bordered().title(format!(" {} ", rd.kind))),
        cols[1],
    );
}

fn render_step(f: &mut Frame<'_>, area: Rect, s: &LiveState) {
    let cols =
        Layout::horizontal([Constraint::Percentage(65), Constraint::Percentage(35)]).split(area);
    match &s.step {
        None => f.render_widget(
            Paragraph::new("waiting for the first step…")
                .block(Block::bordered().title(" Response ")),
            cols[0],
        ),
        Some(tr) => {
            let abs: Vec<(f64, f64)> = tr.points.iter().map(|p| (p.0, p.1)).collect();
            let rel: Vec<(f64, f64)> = tr
                .points
                .iter()
                .filter_map(|p| p.2.map(|r| (p.0, r)))
                .collect();
            let t_max = abs.last().map_or(1.0, |p| p.0).max(0.1);
            let target = [(0.0, tr.target_deg), (t_max, tr.target_deg)];
            let (lo, hi) = abs
                .iter()
                .chain(rel.iter())
                .map(|p| p.1)
                .chain([tr.target_deg])
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
            let pad = ((hi - lo) * 0.1).max(5.0);
            let datasets = vec![
                Dataset::default()
                    .name("target")
                    .graph_type(GraphType::Line)
                    .style(Style::default().fg(Color::DarkGray))
                    .data(&target),
                Dataset::default()
                    .name("relative")
                    .marker(Marker::Braille)
                    .graph_type(GraphType::Line)
                    .style(Style::default().fg(Color::Magenta))
                    .data(&rel),
                Dataset::default()
                    .name("absolute")
                    .marker(Marker::Braille)
                    .graph_type(GraphType::Line)
                    .style(Style::default().fg(Color::LightGreen))
                    .data(&abs),
            ];
            let chart = Chart::new(datasets)
                .block(
                    Block::bordered()
                        .title(format!(" {}: step to {:.0}° ", tr.corner, tr.target_deg)),
                )
                .x_axis(
                    Axis::default()
                        .title("s")
                        .bounds([0.0, t_max])
                        .labels([String::from("0"), format!("{t_max:.2}")]),
                )
                .y_axis(
                    Axis::default()
                        .title("deg")
                        .bounds([lo - pad, hi + pad])
                        .labels([format!("{:.0}", lo - pad), format!("{:.0}", hi + pad)]),
                );
            f.render_widget(chart, cols[0]);
        }
    }
    let lines: Vec<Line> = s
        .steps_done
        .iter()
        .map(|(c, t, ok, _)| {
            Line::from(vec![
                Span::styled(
                    if *ok { "ok   " } else { "FAIL " },
                    Style::default().fg(if *ok { Color::Green } else { Color::Red }),
                ),
                Span::raw(format!("{c} {t:+.0}°")),
            ])
        })
        .collect();
    f.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" Steps ")),
        cols[1],
    );
}

/// Runs `procedure` on this thread while a live view of its events is drawn on the terminal,
/// then shows "done — … (any key to leave)" and waits for a key (or `linger`, when given: a view
/// that closes by itself flashes its result past the user) and restores the terminal. `procedure` gets the observer
/// to report through and returns its result. A panic in `procedure` ends the view at once (the
/// panic hook has restored the terminal already). While it runs, Ctrl-C, Space, Esc and `q` set
/// the process's [`StopFlag`](crate::bringup::safety::StopFlag) — in raw mode Ctrl-C is a key,
/// not a signal — so a procedure that moves wheels stops exactly as it would on SIGINT. The
/// terminal going away (its line hung up) sets the flag too; a stop (signal, key, lost
/// terminal) also ends "done — any key", and a screen thread that does not finish within half a
/// second of it is left behind rather than keeping the process alive.
///
/// ```no_run
/// # use swerve_bringup::tui::procedures::{run_live_with, Procedure};
/// # fn probe(_: &mut dyn swerve_bringup::bringup::Observer) -> Option<swerve_bringup::bringup::probe::ProbeReport> { None }
/// // In a CLI, when `session.output.interactive()`:
/// let report = run_live_with(Procedure::Probe, "swerve probe", None,
///     |obs| probe(obs),
///     |r, view| view.probe = r.clone())?;
/// # Ok::<(), std::io::Error>(())
/// ```
pub fn run_live<T>(
    procedure: Procedure,
    title: &str,
    linger: Option<Duration>,
    run: impl FnOnce(&mut dyn Observer) -> T,
) -> std::io::Result<T> {
    run_live_with(procedure, title, linger, run, |_, _| {})
}

/// [`run_live`], with `finish` putting the procedure's result into the view before it lingers
/// (the probe's device table, for example).
pub fn run_live_with<T>(
    procedure: Procedure,
    title: &str,
    linger: Option<Duration>,
    run: impl FnOnce(&mut dyn Observer) -> T,
    finish: impl FnOnce(&T, &mut LiveState),
) -> std::io::Result<T> {
    use std::sync::atomic::{AtomicU8, Ordering};
    struct EndOnDrop(Arc<AtomicU8>);
    impl Drop for EndOnDrop {
        fn drop(&mut self) {
            let v = if std::thread::panicking() {
                ABORT
            } else {
                DONE
            };
            self.0.store(v, Ordering::SeqCst);
        }
    }
    // The process's stop flag (the one Ctrl-C/SIGTERM/SIGHUP set and every `ArmGuard` of a
    // session watches): the view's stop keys, and the terminal going away, set it too.
    let stop = crate::bringup::safety::StopFlag::install().unwrap_or_default();
    let state = Arc::new(Mutex::new(LiveState::new(procedure, title)));
    let phase = Arc::new(AtomicU8::new(RUNNING));
    let term = super::Term::enter()?;
    // Not a scoped thread: a screen thread stuck in the terminal library must never keep the
    // process alive (a scope would join it).
    let ui = {
        let (shared, phase, stop) = (state.clone(), phase.clone(), stop.clone());
        std::thread::Builder::new()
            .name("live-view".into())
            .spawn(move || ui_loop(term, &shared, &phase, &stop, linger))?
    };
    let end = EndOnDrop(phase);
    let mut obs = Forward {
        state: state.clone(),
        stop: stop.clone(),
        checked: Instant::now(),
    };
    let out = run(&mut obs);
    {
        let mut view = state.lock().unwrap_or_else(PoisonError::into_inner);
        finish(&out, &mut view);
        view.done = true;
    }
    drop(end);
    // The procedure is over (anything it moved is neutral: its rig is gone). Wait for the
    // screen ("done — any key"), but not past a stop or a lost terminal: then it gets a
    // moment to restore the terminal, and is left behind if it does not.
    let mut stopping: Option<Instant> = None;
    loop {
        if ui.is_finished() {
            return match ui.join() {
                Ok(r) => r.map(|()| out),
                Err(_) => Err(std::io::Error::other("the live view crashed")),
            };
        }
        if stopping.is_none() && (stop.is_set() || crate::serial::terminal_gone()) {
            stopping = Some(Instant::now());
        }
        if stopping.is_some_and(|t| t.elapsed() >= Duration::from_millis(500)) {
            super::restore();
            return Ok(out);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

const RUNNING: u8 = 0;
const DONE: u8 = 1;
const ABORT: u8 = 2;

/// The screen thread of [`run_live_with`]: draws, reads keys, and returns when the view is
/// done and a key was pressed (or `linger` passed), when a stop was requested after the
/// procedure finished, or when the terminal went away (which requests the stop).
fn ui_loop(
    mut term: super::Term,
    shared: &Mutex<LiveState>,
    phase: &std::sync::atomic::AtomicU8,
    stop: &crate::bringup::safety::StopFlag,
    linger: Option<Duration>,
) -> std::io::Result<()> {
    use crate::serial::TerminalWait;
    use ratatui::crossterm::event;
    use std::sync::atomic::Ordering;
    let mut done_at: Option<Instant> = None;
    loop {
        match phase.load(Ordering::SeqCst) {
            ABORT => return Ok(()),
            DONE => {
                let t = *done_at.get_or_insert_with(Instant::now);
                // "done — any key" ends on a signal too (SIGTERM, SIGHUP, SIGINT).
                if stop.is_set() || linger.is_some_and(|l| t.elapsed() >= l) {
                    return Ok(());
                }
            }
            _ => {}
        }
        let snapshot = {
            let mut view = shared.lock().unwrap_or_else(PoisonError::into_inner);
            for n in super::take_notices() {
                view.push_log(n);
            }
            view.clone()
        };
        term.terminal.draw(|f| render(f, f.area(), &snapshot))?;
        // Wait on the terminal ourselves: crossterm is only asked for input that is there
        // (it cannot survive a hung-up terminal: `serial::wait_terminal`).
        match crate::serial::wait_terminal(Duration::from_millis(50)) {
            TerminalWait::Gone => {
                // Nobody sees this screen any more: stop the procedure as Ctrl-C would.
                stop.set();
                return Ok(());
            }
            TerminalWait::Quiet => continue,
            TerminalWait::Input => {}
        }
        while event::poll(Duration::ZERO)? {
            let ev = event::read()?;
            if let event::Event::Key(k) = ev {
                if done_at.is_some() {
                    return Ok(());
                }
                if is_stop_key(&k) {
                    // Raw mode turns Ctrl-C into a key: make it (and Space, Esc, q) the stop
                    // the procedure watches, as the signal would have been.
                    stop.set();
                    shared
                        .lock()
                        .unwrap_or_else(PoisonError::into_inner)
                        .push_log("stop requested: stopping…".into());
                }
            }
        }
    }
}

/// How long a finished live view stays up: until a key is pressed (it never closes by itself,
/// so the result is read on the screen, then printed as text).
pub const LINGER: Option<Duration> = None;

/// Runs a procedure with a live view when `interactive` and stdin is a terminal (a screen needs
/// keys too), else with the plain `progress` observer. `finish` puts the result into the view.
/// For the CLIs: `observe(s.output.interactive(), Procedure::Offsets, "swerve offsets",
/// &mut progress, |obs| s.with_rig(|rig| offsets(rig, &opts, obs)), |_, _| {})`.
pub fn observe<T>(
    interactive: bool,
    procedure: Procedure,
    title: &str,
    progress: &mut dyn Observer,
    run: impl FnOnce(&mut dyn Observer) -> T,
    finish: impl FnOnce(&T, &mut LiveState),
) -> std::io::Result<T> {
    use std::io::IsTerminal;
    if interactive && std::io::stdin().is_terminal() {
        run_live_with(procedure, title, LINGER, run, finish)
    } else {
        Ok(run(progress))
    }
}

/// Keys that stop a running procedure on a live view: Ctrl-C, Space (the e-stop key), Esc, q.
#[must_use]
pub fn is_stop_key(k: &ratatui::crossterm::event::KeyEvent) -> bool {
    use ratatui::crossterm::event::{KeyCode, KeyEventKind, KeyModifiers};
    if k.kind == KeyEventKind::Release {
        return false;
    }
    match k.code {
        KeyCode::Char('c' | 'C') => k.modifiers.contains(KeyModifiers::CONTROL),
        KeyCode::Char(' ' | 'q' | 'Q') | KeyCode::Esc => true,
        _ => false,
    }
}

/// The procedure's observer on a live view: forwards events to the view, and (at most every
/// 50 ms) checks that the terminal is still there — the screen thread may be stuck in the
/// terminal library when it goes — requesting the stop when it is not.
struct Forward {
    state: Arc<Mutex<LiveState>>,
    stop: crate::bringup::safety::StopFlag,
    checked: Instant,
}

impl Observer for Forward {
    fn event(&mut self, e: &Event<'_>) {
        if self.checked.elapsed() >= Duration::from_millis(50) {
            self.checked = Instant::now();
            if crate::serial::terminal_gone() {
                self.stop.set();
            }
        }
        self.state
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .event(e);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bringup::probe::{DeviceReport, Status};
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    fn draw(s: &LiveState) -> Terminal<TestBackend> {
        let mut t = Terminal::new(TestBackend::new(100, 28)).unwrap();
        t.draw(|f| render(f, f.area(), s)).unwrap();
        t
    }

    #[test]
    fn stop_keys() {
        use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
        let k = |c, m| KeyEvent::new(c, m);
        assert!(is_stop_key(&k(KeyCode::Char('c'), KeyModifiers::CONTROL)));
        assert!(is_stop_key(&k(KeyCode::Char(' '), KeyModifiers::NONE)));
        assert!(is_stop_key(&k(KeyCode::Esc, KeyModifiers::NONE)));
        assert!(!is_stop_key(&k(KeyCode::Char('c'), KeyModifiers::NONE)));
        assert!(!is_stop_key(&KeyEvent::new_with_kind(
            KeyCode::Esc,
            KeyModifiers::NONE,
            KeyEventKind::Release
        )));
    }

    #[test]
    fn offsets_dials() {
        let mut s = LiveState::new(Procedure::Offsets, "swerve offsets — sim");
        s.event(&Event::Phase {
            name: "sampling",
            detail: "50 samples per corner".into(),
        });
        for (corner, raw) in [
            ("front_left", 0.1042),
            ("front_right", 0.3765),
            ("back_left", 0.8130),
            ("back_right", 0.9990),
        ] {
            for i in 1..=20 {
                // Jitter of ±0.001 rot around the reading; back_right straddles the wrap.
                let j = (i % 3) as f64 * 0.001 - 0.001;
                s.event(&Event::EncoderSample {
                    corner,
                    index: i,
                    of: 50,
                    raw_rotations: (raw + j).rem_euclid(1.0),
                    health: Some("green"),
                });
            }
        }
        let d = &s.dials.iter().find(|(c, _)| c == "back_right").unwrap().1;
        assert!((d.spread_deg() - 0.72).abs() < 1e-6, "{}", d.spread_deg());
        insta::assert_snapshot!(draw(&s).backend());
    }

    #[test]
    fn step_response_plot() {
        let mut s = LiveState::new(Procedure::Step, "swerve step — sim");
        s.event(&Event::StepDone {
            corner: "front_left",
            target_deg: 0.0,
            passed: true,
            summary: "rise 0.08 s".into(),
        });
        for k in 0..=60 {
            let t = f64::from(k) * 0.005;
            let y = 90.0 * (1.0 - (-t / 0.05).exp());
            s.event(&Event::StepSample {
                corner: "front_left",
                t: Duration::from_secs_f64(t),
                target_rad: 90f64.to_radians(),
                absolute_rad: y.to_radians(),
                relative_rad: Some((y + 0.5).to_radians()),
            });
        }
        assert_eq!(s.step.as_ref().unwrap().points.len(), 61);
        insta::assert_snapshot!(draw(&s).backend());
    }

    #[test]
    fn probe_progress_then_table() {
        let mut s = LiveState::new(Procedure::Probe, "swerve probe — sim");
        s.event(&Event::Listening {
            elapsed: Duration::from_millis(1250),
            total: Duration::from_millis(2500),
            frames: 3400,
            devices: 8,
        });
        let text = format!("{}", draw(&s).backend());
        assert!(text.contains("listening 1.2/2.5 s: 3400 frames from 8 devices"));
        let dev =
            |role: &str, id: u8, status: Status, fw: Option<&str>, hz: Option<f64>| DeviceReport {
                role: Some(role.into()),
                id,
                vendor: "rev".into(),
                kind: "REV SPARK".into(),
                status,
                firmware: fw.map(str::to_string),
                legacy_firmware: false,
                hz,
                unique_ids: Vec::new(),
                detail: None,
                cancoder: None,
                config_drift: None,
                gyro: None,
                frc_lock: None,
            };
        s.probe = Some(ProbeReport {
            schema: 1,
            interface: "sim".into(),
            listen_s: 2.5,
            devices: vec![
                dev(
                    "front_right.drive",
                    1,
                    Status::Present,
                    Some("25.0.4"),
                    Some(101.0),
                ),
                dev("front_right.spin", 2, Status::Missing, None, None),
                dev(
                    "back_right.drive",
                    3,
                    Status::Duplicate,
                    Some("25.0.4"),
                    Some(203.0),
                ),
            ],
            roborio: true,
            bus_load: 0.31,
            frames: 6800,
            problems: vec!["front_right.spin missing".into()],
        });
        s.done = true;
        insta::assert_snapshot!(draw(&s).backend());
    }
}
