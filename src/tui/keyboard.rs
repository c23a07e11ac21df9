//! Keyboard driving: WASD / arrows translate, Q/E rotate, Shift is the slow modifier.
//!
//! | key | does |
//! |---|---|
//! | `W` `S` / `↑` `↓` | forward / back |
//! | `A` `D` / `←` `→` | strafe left / right |
//! | `Q` `E` | rotate counter-clockwise / clockwise |
//! | Shift + any of those | slow ([`SLOW_SPEED`] of full speed, through the stick shaping) |
//! | `Enter` twice within 2 s | arm (seeds the modules, checks for a roboRIO) |
//! | `Backspace` / `X` | disarm |
//! | `Space` | **emergency stop** (latched until restart) |
//! | `F` | field-relative ↔ robot-relative |
//! | `Z` | zero the pose and field heading |
//! | `Ctrl-C`, `Esc` | quit (disarms first) |
//!
//! # Key releases
//! Terminals do not report key releases unless they speak the kitty keyboard protocol
//! (`REPORT_EVENT_TYPES`: kitty, foot, `WezTerm`, Ghostty, recent Alacritty; not xterm, GNOME
//! Terminal, tmux or ssh in between). Where releases are reported, a key is held from press to
//! release (and at most [`RELEASED_FALLBACK`] after its last press/repeat, in case a release is
//! lost). Everywhere else a key counts as held only while the terminal's key repeat keeps coming:
//! [`REPEAT_SILENCE`] (250 ms) without a repeat is a release. The first repeat arrives after the
//! OS repeat delay (often 500–660 ms), so a held key stutters once at the start; shortening the
//! delay (`xset r rate 200 30`, or the desktop's keyboard settings) removes it.

use std::collections::HashMap;
use std::time::{Duration, Instant};

use ratatui::crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

use crate::bringup::drive::Operator;
use crate::swerve::{DriverInput, StickShaping};

/// Without key-release events: a key is released this long after its last press or repeat.
pub const REPEAT_SILENCE: Duration = Duration::from_millis(250);
/// With key-release events: a key with no event for this long is released anyway.
pub const RELEASED_FALLBACK: Duration = Duration::from_secs(1);
/// Fraction of full speed with the slow modifier held (what the help's "Shift = slow (30 %)"
/// promises).
pub const SLOW_SPEED: f64 = 0.3;

/// The stick deflection the slow modifier gives: the one the drive loop's stick shaping (the
/// seed's deadband and power curve, [`StickShaping::default`]) turns into [`SLOW_SPEED`] — a
/// 0.3 stick would be only about 5 % after the square curve.
#[must_use]
pub fn slow_stick() -> f64 {
    StickShaping::default().stick_for(SLOW_SPEED)
}
/// Two Enter presses within this arm.
pub const ARM_CONFIRM: Duration = Duration::from_secs(2);

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Axis {
    Forward,
    Back,
    Left,
    Right,
    Ccw,
    Cw,
}

/// What a key did, besides moving sticks.
#[derive(Debug, Clone, PartialEq)]
pub enum KeyAction {
    /// A drive-loop command.
    Op(Operator),
    /// First Enter: ask for the second.
    ConfirmArm,
    /// Leave the screen (the loop disarms and stops).
    Quit,
    /// Nothing.
    None,
}

/// Held keys and what they mean.
#[derive(Debug, Clone)]
pub struct Keyboard {
    release_events: bool,
    held: HashMap<Axis, (Instant, bool)>,
    arm_pending: Option<Instant>,
}

impl Keyboard {
    /// `release_events`: the terminal reports key releases.
    #[must_use]
    pub fn new(release_events: bool) -> Self {
        Self {
            release_events,
            held: HashMap::new(),
            arm_pending: None,
        }
    }

    /// Whether the terminal reports key releases.
    #[must_use]
    pub const fn release_events(&self) -> bool {
        self.release_events
    }

    /// Takes one key event at `now`.
    pub fn key(&mut self, k: KeyEvent, now: Instant) -> KeyAction {
        let ctrl = k.modifiers.contains(KeyModifiers::CONTROL);
        if ctrl && matches!(k.code, KeyCode::Char('c' | 'C')) {
            return KeyAction::Quit;
        }
        let axis = match k.code {
            KeyCode::Char('w' | 'W') | KeyCode::Up => Some(Axis::Forward),
            KeyCode::Char('s' | 'S') | KeyCode::Down => Some(Axis::Back),
            KeyCode::Char('a' | 'A') | KeyCode::Left => Some(Axis::Left),
            KeyCode::Char('d' | 'D') | KeyCode::Right => Some(Axis::Right),
            KeyCode::Char('q' | 'Q') => Some(Axis::Ccw),
            KeyCode::Char('e' | 'E') => Some(Axis::Cw),
            _ => None,
        };
        if let Some(a) = axis {
            let slow = k.modifiers.contains(KeyModifiers::SHIFT)
                || matches!(k.code, KeyCode::Char(c) if c.is_ascii_uppercase());
            match k.kind {
                KeyEventKind::Release => {
                    self.held.remove(&a);
                }
                KeyEventKind::Press | KeyEventKind::Repeat => {
                    self.held.insert(a, (now, slow));
                }
            }
            return KeyAction::None;
        }
        if k.kind == KeyEventKind::Release {
            return KeyAction::None;
        }
        match k.code {
            KeyCode::Char(' ') => KeyAction::Op(Operator::EStop),
            KeyCode::Enter => {
                if self
                    .arm_pending
                    .is_some_and(|t| now.saturating_duration_since(t) <= ARM_CONFIRM)
                {
                    self.arm_pending = None;
                    KeyAction::Op(Operator::Arm)
                } else {
                    self.arm_pending = Some(now);
                    KeyAction::ConfirmArm
                }
            }
            KeyCode::Backspace | KeyCode::Char('x' | 'X') => KeyAction::Op(Operator::Disarm),
            KeyCode::Char('f' | 'F') => KeyAction::Op(Operator::ToggleFieldRelative),
            KeyCode::Char('z' | 'Z') => KeyAction::Op(Operator::ResetPose),
            KeyCode::Esc => KeyAction::Quit,
            _ => KeyAction::None,
        }
    }

    /// Whether an arm confirmation is pending at `now`.
    #[must_use]
    pub fn arm_pending(&self, now: Instant) -> bool {
        self.arm_pending
            .is_some_and(|t| now.saturating_duration_since(t) <= ARM_CONFIRM)
    }

    /// Forgets every held key (focus lost, e-stop).
    pub fn release_all(&mut self) {
        self.held.clear();
    }

    /// The sticks at `now`, from the keys still held.
    pub fn sticks(&mut self, now: Instant) -> DriverInput {
        let limit = if self.release_events {
            RELEASED_FALLBACK
        } else {
            REPEAT_SILENCE
        };
        self.held
            .retain(|_, (t, _)| now.saturating_duration_since(*t) <= limit);
        let v = |a: Axis| {
            self.held
                .get(&a)
                .map_or(0.0, |&(_, slow)| if slow { slow_stick() } else { 1.0 })
        };
        DriverInput {
            forward: v(Axis::Forward) - v(Axis::Back),
            left: v(Axis::Left) - v(Axis::Right),
            rotate_ccw: v(Axis::Ccw) - v(Axis::Cw),
        }
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // stick values are exact sums of 0, 0.3 and 1
mod tests {
    use super::*;

    fn press(c: KeyCode) -> KeyEvent {
        KeyEvent::new(c, KeyModifiers::NONE)
    }

    fn ev(c: KeyCode, kind: KeyEventKind, m: KeyModifiers) -> KeyEvent {
        KeyEvent::new_with_kind(c, m, kind)
    }

    #[test]
    fn without_release_events_repeat_silence_is_a_release() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut k = Keyboard::new(false);
        k.key(press(KeyCode::Char('w')), t0);
        assert_eq!(k.sticks(ms(100)).forward, 1.0);
        k.key(press(KeyCode::Char('w')), ms(200)); // a repeat looks like a press
        assert_eq!(k.sticks(ms(440)).forward, 1.0);
        assert_eq!(k.sticks(ms(451)).forward, 0.0, "250 ms of silence");
    }

    #[test]
    fn with_release_events_the_release_stops_and_a_lost_release_times_out() {
        let t0 = Instant::now();
        let ms = |n| t0 + Duration::from_millis(n);
        let mut k = Keyboard::new(true);
        k.key(press(KeyCode::Up), t0);
        assert_eq!(
            k.sticks(ms(600)).forward,
            1.0,
            "held through the repeat delay"
        );
        k.key(
            ev(KeyCode::Up, KeyEventKind::Release, KeyModifiers::NONE),
            ms(700),
        );
        assert_eq!(k.sticks(ms(701)).forward, 0.0);
        k.key(press(KeyCode::Char('q')), ms(800));
        assert_eq!(k.sticks(ms(1700)).rotate_ccw, 1.0);
        assert_eq!(k.sticks(ms(1801)).rotate_ccw, 0.0, "lost release");
    }

    #[test]
    fn axes_combine_and_shift_is_slow() {
        let t0 = Instant::now();
        let mut k = Keyboard::new(false);
        k.key(press(KeyCode::Char('W')), t0);
        k.key(
            ev(KeyCode::Left, KeyEventKind::Press, KeyModifiers::SHIFT),
            t0,
        );
        k.key(press(KeyCode::Char('e')), t0);
        let s = k.sticks(t0);
        assert_eq!(
            (s.forward, s.left, s.rotate_ccw),
            (slow_stick(), slow_stick(), -1.0)
        );
        k.key(press(KeyCode::Char('s')), t0);
        assert_eq!(k.sticks(t0).forward, slow_stick() - 1.0);
    }

    /// Shift gives 30 % of full speed after the drive loop's shaping (it gave about 5 % when the
    /// key set the stick to 0.3 before the square curve).
    #[test]
    fn shift_is_thirty_percent_of_full_speed_after_shaping() {
        let shaped = StickShaping::default().shape_magnitude(slow_stick());
        assert!((shaped - 0.3).abs() < 1e-12, "{shaped}");
        assert!(slow_stick() > 0.5 && slow_stick() < 0.7, "{}", slow_stick());
    }

    #[test]
    fn commands_and_the_two_press_arm() {
        let t0 = Instant::now();
        let mut k = Keyboard::new(false);
        assert_eq!(
            k.key(press(KeyCode::Char(' ')), t0),
            KeyAction::Op(Operator::EStop)
        );
        assert_eq!(k.key(press(KeyCode::Enter), t0), KeyAction::ConfirmArm);
        assert_eq!(
            k.key(press(KeyCode::Enter), t0 + Duration::from_secs(1)),
            KeyAction::Op(Operator::Arm)
        );
        assert_eq!(k.key(press(KeyCode::Enter), t0), KeyAction::ConfirmArm);
        assert_eq!(
            k.key(press(KeyCode::Enter), t0 + Duration::from_secs(3)),
            KeyAction::ConfirmArm,
            "too slow: asks again"
        );
        let ctrl_c = KeyEvent::new(KeyCode::Char('c'), KeyModifiers::CONTROL);
        assert_eq!(k.key(ctrl_c, t0), KeyAction::Quit);
        assert_eq!(
            k.key(press(KeyCode::Char('x')), t0),
            KeyAction::Op(Operator::Disarm)
        );
    }
}
