//! The drive screen.
//!
//! ```text
//! ┌ swerve drive ── robot ── bus ───────────────────────────────────────────────┐
//! │ [ARMED]  field-relative  input …                                            │
//! ├ Modules (top view, forward ↑) ─┬ Field (odometry; sim truth) ───────────────┤
//! │  wheel vectors: commanded      │  trail, robot outline, true pose            │
//! ├ Chassis ───────────────────────┼ Loop ───────────────────────────────────────┤
//! │  vx vy ω commanded / measured  │  period, p99 jitter, overruns, bus load     │
//! └ keys ──────────────────────────┴─────────────────────────────────────────────┘
//! ```

use std::collections::VecDeque;

use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::{Color, Modifier, Style};
use ratatui::symbols::Marker;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Circle, Line as CLine, Points};
use ratatui::widgets::{Block, LineGauge, Paragraph};

use super::widgets::{num, robot_outline, square_bounds, state_badge};
use crate::bringup::drive::DriveSnapshot;

/// Trail points kept per pose.
pub const TRAIL_LEN: usize = 4000;
/// A new trail point when the pose moved this far, m.
const TRAIL_STEP_M: f64 = 0.01;

/// Everything the drive screen shows.
#[derive(Debug, Clone, Default)]
pub struct DriveScreen {
    /// Robot name.
    pub robot: String,
    /// Bus name (`can0`, `sim`).
    pub bus: String,
    /// Input description (`keyboard (releases: no)`, `gamepad Xbox … dead-man held`).
    pub input: String,
    pub snapshot: Option<DriveSnapshot>,
    /// The simulator's true pose (x, y, heading), under `--sim`.
    pub truth: Option<[f64; 3]>,
    pub trail: VecDeque<(f64, f64)>,
    pub truth_trail: VecDeque<(f64, f64)>,
    /// A transient prompt (`press Enter again to ARM`).
    pub notice: Option<String>,
}

fn push_trail(trail: &mut VecDeque<(f64, f64)>, x: f64, y: f64) {
    if trail
        .back()
        .is_none_or(|&(px, py)| (px - x).hypot(py - y) >= TRAIL_STEP_M)
    {
        if trail.len() == TRAIL_LEN {
            trail.pop_front();
        }
        trail.push_back((x, y));
    }
}

impl DriveScreen {
    /// Takes a new period's snapshot (and the true pose under `--sim`).
    pub fn update(&mut self, snap: DriveSnapshot, truth: Option<[f64; 3]>) {
        push_trail(&mut self.trail, snap.pose[0], snap.pose[1]);
        if let Some(t) = truth {
            push_trail(&mut self.truth_trail, t[0], t[1]);
        }
        self.truth = truth;
        self.snapshot = Some(snap);
    }
}

/// Draws the screen into `area`.
pub fn render(f: &mut Frame<'_>, area: Rect, s: &DriveScreen) {
    let title = format!(" swerve drive ── {} ── {} ", s.robot, s.bus);
    let outer = Block::bordered().title(Span::styled(
        title,
        Style::default().add_modifier(Modifier::BOLD),
    ));
    let inner = outer.inner(area);
    f.render_widget(outer, area);
    let rows = Layout::vertical([
        Constraint::Length(1),
        Constraint::Min(8),
        Constraint::Length(8),
        Constraint::Length(3),
    ])
    .split(inner);
    render_status(f, rows[0], s);
    let mid =
        Layout::horizontal([Constraint::Percentage(40), Constraint::Percentage(60)]).split(rows[1]);
    render_modules(f, mid[0], s);
    render_field(f, mid[1], s);
    let low =
        Layout::horizontal([Constraint::Percentage(50), Constraint::Percentage(50)]).split(rows[2]);
    render_chassis(f, low[0], s);
    render_loop(f, low[1], s);
    render_help(f, rows[3], s);
}

fn render_status(f: &mut Frame<'_>, area: Rect, s: &DriveScreen) {
    let mut spans = Vec::new();
    match &s.snapshot {
        Some(snap) => {
            spans.push(state_badge(snap.state, snap.estop));
            spans.push(Span::raw("  "));
            spans.push(Span::styled(
                if snap.field_relative {
                    "field-relative"
                } else {
                    "robot-relative"
                },
                Style::default().fg(Color::Cyan),
            ));
            if !snap.gyro {
                // Why there is no field-relative: the gyro's own words (stale, calibrating,
                // unplugged), in red.
                spans.push(Span::styled(
                    match &snap.gyro_status {
                        Some(g) => format!(" (no gyro: {g})"),
                        None => " (no gyro)".to_string(),
                    },
                    Style::default().fg(Color::Red),
                ));
            }
            spans.push(Span::raw(format!(
                "  max {:.2} m/s  input: {} ",
                snap.max_speed_mps, s.input
            )));
            spans.push(if snap.input_fresh {
                Span::styled("live", Style::default().fg(Color::Green))
            } else {
                Span::styled("idle", Style::default().fg(Color::DarkGray))
            });
            spans.push(Span::raw(format!("  t {:.1} s", snap.t_s)));
        }
        None => spans.push(Span::raw("starting…")),
    }
    f.render_widget(Paragraph::new(Line::from(spans)), area);
}

/// Robot frame (+x forward, +y left) to the top-view canvas (forward up, left left).
fn top_view(x: f64, y: f64) -> (f64, f64) {
    (-y, x)
}

fn render_modules(f: &mut Frame<'_>, area: Rect, s: &DriveScreen) {
    let Some(snap) = &s.snapshot else {
        f.render_widget(Block::bordered().title(" Modules "), area);
        return;
    };
    let extent = snap
        .modules
        .iter()
        .map(|m| m.x_m.abs().max(m.y_m.abs()))
        .fold(0.2, f64::max)
        * 1.6;
    let (xb, yb) = square_bounds(area, -extent, extent, -extent, extent);
    let max = snap.max_speed_mps.max(1e-6);
    let arm = extent * 0.45;
    let canvas = Canvas::default()
        .block(Block::bordered().title(" Modules (↑ fwd) cmd·meas "))
        .marker(Marker::Braille)
        .x_bounds(xb)
        .y_bounds(yb)
        .paint(|ctx| {
            // The frame, a little outside the module centres.
            let (fx, fy) = snap.modules.iter().fold((0.0f64, 0.0f64), |(a, b), m| {
                (a.max(m.x_m.abs()), b.max(m.y_m.abs()))
            });
            let (fx, fy) = (fx + extent * 0.2, fy + extent * 0.2);
            let frame = [(fx, fy), (fx, -fy), (-fx, -fy), (-fx, fy)].map(|(x, y)| top_view(x, y));
            for i in 0..4 {
                let (a, b) = (frame[i], frame[(i + 1) % 4]);
                ctx.draw(&CLine::new(a.0, a.1, b.0, b.1, Color::DarkGray));
            }
            for m in &snap.modules {
                let (cx, cy) = top_view(m.x_m, m.y_m);
                ctx.draw(&Circle {
                    x: cx,
                    y: cy,
                    radius: extent * 0.06,
                    color: Color::Gray,
                });
                // Commanded: direction always shown, length ∝ speed.
                let len = arm * (0.25 + 0.75 * (m.cmd_speed_mps.abs() / max).min(1.0));
                let sign = if m.cmd_speed_mps < 0.0 { -1.0 } else { 1.0 };
                let (dx, dy) = top_view(
                    sign * len * m.cmd_angle_rad.cos(),
                    sign * len * m.cmd_angle_rad.sin(),
                );
                let color = if m.cmd_speed_mps.abs() > 1e-3 {
                    Color::LightGreen
                } else {
                    Color::Green
                };
                ctx.draw(&CLine::new(cx, cy, cx + dx, cy + dy, color));
                if let Some(a) = m.angle_rad {
                    let (mx, my) = top_view(arm * 0.8 * a.cos(), arm * 0.8 * a.sin());
                    ctx.draw(&CLine::new(cx, cy, cx + mx, cy + my, Color::Magenta));
                }
            }
            ctx.layer();
            for m in &snap.modules {
                let (cx, cy) = top_view(m.x_m, m.y_m);
                ctx.print(
                    cx + extent * 0.08,
                    cy - extent * 0.12,
                    short_corner(&m.corner),
                );
            }
        });
    f.render_widget(canvas, area);
}

fn short_corner(name: &str) -> String {
    let mut out = String::new();
    for part in name.split('_') {
        if let Some(c) = part.chars().next() {
            out.push(c.to_ascii_uppercase());
        }
    }
    out
}

fn render_field(f: &mut Frame<'_>, area: Rect, s: &DriveScreen) {
    let pose = s.snapshot.as_ref().map_or([0.0; 3], |x| x.pose);
    let mut x0 = pose[0] - 2.0;
    let mut x1 = pose[0] + 2.0;
    let mut y0 = pose[1] - 1.5;
    let mut y1 = pose[1] + 1.5;
    for &(x, y) in s.trail.iter().chain(&s.truth_trail) {
        x0 = x0.min(x - 0.5);
        x1 = x1.max(x + 0.5);
        y0 = y0.min(y - 0.5);
        y1 = y1.max(y + 0.5);
    }
    let (xb, yb) = square_bounds(area, x0, x1, y0, y1);
    let title = if s.truth.is_some() {
        " Field (x →, y ↑, 1 m grid): odometry  sim truth "
    } else {
        " Field (x →, y ↑, 1 m grid): odometry "
    };
    let canvas = Canvas::default()
        .block(Block::bordered().title(title))
        .marker(Marker::Braille)
        .x_bounds(xb)
        .y_bounds(yb)
        .paint(|ctx| {
            let grid: Vec<(f64, f64)> = ((xb[0].ceil() as i64)..=(xb[1].floor() as i64))
                .flat_map(|gx| {
                    ((yb[0].ceil() as i64)..=(yb[1].floor() as i64))
                        .map(move |gy| (gx as f64, gy as f64))
                })
                .collect();
            ctx.draw(&Points {
                coords: &grid,
                color: Color::DarkGray,
            });
            let truth: Vec<(f64, f64)> = s.truth_trail.iter().copied().collect();
            ctx.draw(&Points {
                coords: &truth,
                color: Color::Yellow,
            });
            let trail: Vec<(f64, f64)> = s.trail.iter().copied().collect();
            ctx.draw(&Points {
                coords: &trail,
                color: Color::Cyan,
            });
            if let Some(t) = s.truth {
                robot_outline(ctx, t[0], t[1], t[2], 0.3, Color::Yellow);
            }
            robot_outline(ctx, pose[0], pose[1], pose[2], 0.3, Color::Cyan);
        });
    f.render_widget(canvas, area);
}

fn render_chassis(f: &mut Frame<'_>, area: Rect, s: &DriveScreen) {
    let mut lines = Vec::new();
    if let Some(snap) = &s.snapshot {
        let m = snap.measured;
        let row = |name: &str, cmd: f64, meas: Option<f64>, unit: &str| {
            Line::from(vec![
                Span::raw(format!("{name:<6}")),
                Span::styled(
                    format!("{:>8}", num(Some(cmd), 2)),
                    Style::default().fg(Color::LightGreen),
                ),
                Span::styled(
                    format!("{:>8}", num(meas, 2)),
                    Style::default().fg(Color::Magenta),
                ),
                Span::raw(format!(" {unit}")),
            ])
        };
        lines.push(Line::from(Span::styled(
            "         cmd    meas",
            Style::default().fg(Color::DarkGray),
        )));
        lines.push(row("vx", snap.chassis[0], m.map(|v| v[0]), "m/s"));
        lines.push(row("vy", snap.chassis[1], m.map(|v| v[1]), "m/s"));
        lines.push(row("omega", snap.chassis[2], m.map(|v| v[2]), "rad/s"));
        if let Some(why) = &snap.odometry_invalid {
            lines.push(Line::styled(
                format!("pose   INVALID: {why}"),
                Style::default().fg(Color::Red),
            ));
        } else {
            lines.push(Line::raw(format!(
                "pose   x {:+.2} m  y {:+.2} m  θ {:+.1}°",
                snap.pose[0],
                snap.pose[1],
                snap.pose[2].to_degrees()
            )));
        }
        if let Some(t) = s.truth {
            lines.push(Line::styled(
                format!(
                    "truth  x {:+.2} m  y {:+.2} m  θ {:+.1}°",
                    t[0],
                    t[1],
                    t[2].to_degrees()
                ),
                Style::default().fg(Color::Yellow),
            ));
        }
    }
    f.render_widget(
        Paragraph::new(lines).block(Block::bordered().title(" Chassis ")),
        area,
    );
}

fn render_loop(f: &mut Frame<'_>, area: Rect, s: &DriveScreen) {
    let block = Block::bordered().title(" Loop ");
    let inner = block.inner(area);
    f.render_widget(block, area);
    let Some(snap) = &s.snapshot else {
        return;
    };
    let t = &snap.timing;
    let rows = Layout::vertical([Constraint::Length(4), Constraint::Length(1)]).split(inner);
    let late = Style::default().fg(if t.p99_jitter_ms > 5.0 {
        Color::Red
    } else {
        Color::Reset
    });
    let lines = vec![
        Line::raw(format!(
            "period {:.2} ms ({:.0} Hz)  max {:.1} ms",
            t.mean_period_ms, t.rate_hz, t.max_period_ms
        )),
        Line::from(vec![
            Span::styled(format!("p99 jitter {:.2} ms", t.p99_jitter_ms), late),
            Span::raw(format!("  overruns {}", t.overruns)),
        ]),
        Line::raw(format!("periods {}", t.ticks)),
        Line::raw(format!(
            "sticks f {:+.2} l {:+.2} r {:+.2}",
            snap.sticks[0], snap.sticks[1], snap.sticks[2]
        )),
    ];
    f.render_widget(Paragraph::new(lines), rows[0]);
    let load = snap.bus_load.clamp(0.0, 1.0);
    let color = if load > 0.9 {
        Color::Red
    } else if load > 0.7 {
        Color::Yellow
    } else {
        Color::Green
    };
    f.render_widget(
        LineGauge::default()
            .ratio(load)
            .label(format!("bus {:>3.0}%", load * 100.0))
            .filled_style(Style::default().fg(color)),
        rows[1],
    );
}

fn render_help(f: &mut Frame<'_>, area: Rect, s: &DriveScreen) {
    let keys = "Enter×2 arm · Space E-STOP · X disarm · WASD/arrows move · Q/E turn · Shift slow · \
                F field/robot · Z zero pose · Esc quit";
    let msg = s
        .notice
        .clone()
        .or_else(|| s.snapshot.as_ref().and_then(|x| x.message.clone()))
        .unwrap_or_default();
    let lines = vec![
        Line::styled(msg, Style::default().add_modifier(Modifier::BOLD)),
        Line::styled(keys, Style::default().fg(Color::DarkGray)),
    ];
    f.render_widget(
        Paragraph::new(lines).wrap(ratatui::widgets::Wrap { trim: true }),
        area,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bringup::drive::{LoopTiming, ModuleView};
    use crate::bringup::safety::{ArmState, DisarmReason};
    use ratatui::Terminal;
    use ratatui::backend::TestBackend;

    fn module(corner: &str, x: f64, y: f64, speed: f64, angle_deg: f64) -> ModuleView {
        ModuleView {
            corner: corner.into(),
            x_m: x,
            y_m: y,
            cmd_speed_mps: speed,
            cmd_angle_rad: angle_deg.to_radians(),
            speed_mps: Some(speed * 0.98),
            angle_rad: Some((angle_deg - 2.0).to_radians()),
        }
    }

    fn snapshot(state: ArmState, estop: bool) -> DriveSnapshot {
        let (hx, hy) = (0.287, 0.2885);
        DriveSnapshot {
            t_s: 12.34,
            state,
            estop,
            field_relative: true,
            gyro: true,
            gyro_status: None,
            input_fresh: true,
            sticks: [0.8, 0.0, 0.2],
            chassis: [1.07, 0.0, 0.21],
            measured: Some([1.05, 0.01, 0.2]),
            modules: vec![
                module("front_left", hx, hy, 1.2, 10.0),
                module("front_right", hx, -hy, 1.2, -10.0),
                module("back_left", -hx, hy, 1.0, 12.0),
                module("back_right", -hx, -hy, 1.0, -12.0),
            ],
            pose: [1.5, 0.4, 0.5],
            odometry_invalid: None,
            timing: LoopTiming {
                rate_hz: 50.0,
                mean_period_ms: 20.0,
                p99_jitter_ms: 0.41,
                max_period_ms: 21.3,
                overruns: 0,
                ticks: 617,
            },
            bus_load: 0.43,
            max_speed_mps: 1.34,
            message: Some("ARMED".into()),
        }
    }

    fn screen(snap: DriveSnapshot, truth: bool) -> DriveScreen {
        let mut s = DriveScreen {
            robot: "A05annex 2022".into(),
            bus: "sim".into(),
            input: "keyboard".into(),
            ..DriveScreen::default()
        };
        // A curved trail to the current pose.
        for i in 0..=30 {
            let t = f64::from(i) / 30.0;
            let mut p = snap.clone();
            p.pose = [1.5 * t, 0.4 * t * t, 0.5 * t];
            let tr = truth.then_some([1.5 * t + 0.02, 0.4 * t * t - 0.01, 0.5 * t]);
            s.update(p, tr);
        }
        s.update(snap, truth.then_some([1.52, 0.39, 0.5]));
        s
    }

    fn draw(s: &DriveScreen) -> Terminal<TestBackend> {
        let mut t = Terminal::new(TestBackend::new(110, 34)).unwrap();
        t.draw(|f| render(f, f.area(), s)).unwrap();
        t
    }

    #[test]
    fn armed_under_sim() {
        let t = draw(&screen(snapshot(ArmState::Armed, false), true));
        insta::assert_snapshot!(t.backend());
    }

    #[test]
    fn estopped_on_a_real_bus() {
        // What the loop reports after Space: disarmed, nothing commanded (the wheels keep their
        // direction at zero speed), the sticks ignored, and the e-stop's warning as the message.
        let mut snap = snapshot(ArmState::Disarmed(DisarmReason::EStop), true);
        snap.chassis = [0.0; 3];
        snap.sticks = [0.0; 3];
        snap.measured = Some([0.0; 3]);
        for m in &mut snap.modules {
            m.cmd_speed_mps = 0.0;
            m.speed_mps = Some(0.0);
        }
        snap.message =
            Some("warning: EMERGENCY STOP latched: restart the tool to drive again".into());
        let mut s = screen(snap, false);
        s.bus = "can0".into();
        let t = draw(&s);
        let text = format!("{}", t.backend());
        assert!(text.contains("E-STOP (latched"), "{text}");
        assert!(text.contains("EMERGENCY STOP latched"), "{text}");
        assert!(
            !text.contains("ARMED"),
            "an e-stopped screen never says ARMED: {text}"
        );
        insta::assert_snapshot!(t.backend());
    }

    #[test]
    fn fits_an_80_by_24_terminal() {
        let mut t = Terminal::new(TestBackend::new(80, 24)).unwrap();
        let s = screen(snapshot(ArmState::Armed, false), true);
        t.draw(|f| render(f, f.area(), &s)).unwrap();
        insta::assert_snapshot!(t.backend());
    }

    #[test]
    fn starting_up() {
        let s = DriveScreen {
            robot: "r".into(),
            bus: "can0".into(),
            ..DriveScreen::default()
        };
        let t = draw(&s);
        let text = format!("{}", t.backend());
        assert!(text.contains("starting…"));
    }

    #[test]
    fn trail_thins_and_caps() {
        let mut tr = VecDeque::new();
        for i in 0..(TRAIL_LEN + 50) {
            push_trail(&mut tr, i as f64 * 0.02, 0.0);
            push_trail(&mut tr, i as f64 * 0.02 + 0.001, 0.0); // too close: dropped
        }
        assert_eq!(tr.len(), TRAIL_LEN);
        assert!((tr[0].0 - 1.0).abs() < 1e-9);
    }
}
