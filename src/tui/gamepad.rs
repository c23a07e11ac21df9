//! Gamepad driving through Linux evdev (`/dev/input/event*`), with the Linux gamepad convention
//! (kernel `Documentation/input/gamepad.rst`): the left stick (`ABS_X`/`ABS_Y`) translates, the
//! right stick's x (`ABS_RX`) rotates, and a held shoulder button (`BTN_TL` or `BTN_TR`) is the
//! dead-man switch — let go and the robot stops.
//!
//! | control | does |
//! |---|---|
//! | left stick | translate (up = forward; the kernel's y axis is + down) |
//! | right stick x | rotate (right = clockwise) |
//! | `BTN_TL` / `BTN_TR` held | dead-man: sticks count only while held |
//! | `BTN_START` with the dead-man held | arm |
//! | `BTN_SELECT` | disarm |
//! | `BTN_EAST` (B) | **emergency stop** (latched) |
//! | `BTN_NORTH` (Y) | field-relative ↔ robot-relative |
//!
//! A read error (the pad unplugged: `ENODEV`) is a disconnect, and a disconnect disarms. Reading
//! needs access to the event device: the `input` group, or a udev rule.

use std::sync::{Arc, Mutex, PoisonError};
use std::thread;

use evdev::{AbsoluteAxisCode, Device, EventSummary, InputEvent, KeyCode};

use crate::bringup::drive::Operator;
use crate::swerve::DriverInput;

/// One gamepad happening, already normalised.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PadEvent {
    /// An axis moved; value −1..=1 in the kernel's sense (x + right, y + down).
    Axis(PadAxis, f64),
    /// A button went down (`true`) or up.
    Button(PadButton, bool),
    /// The device is gone.
    Disconnected,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PadAxis {
    LeftX,
    LeftY,
    RightX,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PadButton {
    ShoulderLeft,
    ShoulderRight,
    Start,
    Select,
    East,
    North,
}

/// The pad's state as the face reads it.
#[derive(Debug, Clone, Default, PartialEq)]
#[allow(clippy::struct_excessive_bools)] // one per button
pub struct PadState {
    pub left_x: f64,
    pub left_y: f64,
    pub right_x: f64,
    pub shoulder_left: bool,
    pub shoulder_right: bool,
    pub connected: bool,
    pub name: String,
    /// Commands from button presses, not yet taken.
    pub pending: Vec<Operator>,
}

impl PadState {
    /// Whether the dead-man switch is held.
    #[must_use]
    pub const fn deadman(&self) -> bool {
        self.connected && (self.shoulder_left || self.shoulder_right)
    }

    /// The sticks in robot axes; zero unless the dead-man is held.
    #[must_use]
    pub fn sticks(&self) -> DriverInput {
        if !self.deadman() {
            return DriverInput::default();
        }
        DriverInput {
            forward: -self.left_y,
            left: -self.left_x,
            rotate_ccw: -self.right_x,
        }
    }

    /// Takes one event.
    pub fn event(&mut self, e: PadEvent) {
        match e {
            PadEvent::Axis(PadAxis::LeftX, v) => self.left_x = v,
            PadEvent::Axis(PadAxis::LeftY, v) => self.left_y = v,
            PadEvent::Axis(PadAxis::RightX, v) => self.right_x = v,
            PadEvent::Button(b, down) => {
                match b {
                    PadButton::ShoulderLeft => self.shoulder_left = down,
                    PadButton::ShoulderRight => self.shoulder_right = down,
                    _ => {}
                }
                if down {
                    let op = match b {
                        PadButton::Start if self.deadman() => Some(Operator::Arm),
                        PadButton::Select => Some(Operator::Disarm),
                        PadButton::East => Some(Operator::EStop),
                        PadButton::North => Some(Operator::ToggleFieldRelative),
                        _ => None,
                    };
                    self.pending.extend(op);
                }
            }
            PadEvent::Disconnected => {
                *self = Self {
                    name: std::mem::take(&mut self.name),
                    ..Self::default()
                };
            }
        }
    }
}

/// Maps a raw axis value to −1..=1 over `min..=max` (centre at the midpoint).
#[must_use]
pub fn normalize(value: i32, min: i32, max: i32) -> f64 {
    if max <= min {
        return 0.0;
    }
    let mid = f64::midpoint(f64::from(min), f64::from(max));
    let half = (f64::from(max) - f64::from(min)) / 2.0;
    ((f64::from(value) - mid) / half).clamp(-1.0, 1.0)
}

/// The raw range (min, max) of each axis the pad reports, from the device's `absinfo`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AxisRanges {
    pub left_x: (i32, i32),
    pub left_y: (i32, i32),
    pub right_x: (i32, i32),
}

impl Default for AxisRanges {
    /// The range most USB pads report (Xbox-style: signed 16 bit).
    fn default() -> Self {
        Self {
            left_x: (-32768, 32767),
            left_y: (-32768, 32767),
            right_x: (-32768, 32767),
        }
    }
}

/// One raw evdev event as the pad's [`PadEvent`], or `None` for what driving ignores
/// (other axes and buttons, sync reports, key auto-repeat).
#[must_use]
pub fn translate(e: &InputEvent, r: &AxisRanges) -> Option<PadEvent> {
    match e.destructure() {
        EventSummary::AbsoluteAxis(_, code, v) => {
            let (axis, (min, max)) = match code {
                AbsoluteAxisCode::ABS_X => (PadAxis::LeftX, r.left_x),
                AbsoluteAxisCode::ABS_Y => (PadAxis::LeftY, r.left_y),
                AbsoluteAxisCode::ABS_RX => (PadAxis::RightX, r.right_x),
                _ => return None,
            };
            Some(PadEvent::Axis(axis, normalize(v, min, max)))
        }
        EventSummary::Key(_, code, v) => {
            let b = match code {
                KeyCode::BTN_TL => PadButton::ShoulderLeft,
                KeyCode::BTN_TR => PadButton::ShoulderRight,
                KeyCode::BTN_START => PadButton::Start,
                KeyCode::BTN_SELECT => PadButton::Select,
                KeyCode::BTN_EAST => PadButton::East,
                KeyCode::BTN_NORTH => PadButton::North,
                _ => return None,
            };
            // 1 = down, 0 = up, 2 = autorepeat (ignored).
            (v != 2).then_some(PadEvent::Button(b, v == 1))
        }
        _ => None,
    }
}

/// Where the pad's raw events come from: the evdev device (blocking reads), or a test's
/// synthetic stream. An error is the pad gone (`ENODEV` when it is unplugged).
pub trait EventSource: Send {
    fn fetch(&mut self) -> std::io::Result<Vec<InputEvent>>;
}

impl EventSource for Device {
    fn fetch(&mut self) -> std::io::Result<Vec<InputEvent>> {
        self.fetch_events().map(Iterator::collect)
    }
}

/// Reads one batch of events from `source` into `state`. Returns `false` once the pad is gone
/// (its state is then disconnected: no dead-man, zero sticks).
pub fn read_batch(
    source: &mut dyn EventSource,
    ranges: &AxisRanges,
    state: &Mutex<PadState>,
) -> bool {
    let events: Vec<PadEvent> = match source.fetch() {
        Ok(batch) => batch.iter().filter_map(|e| translate(e, ranges)).collect(),
        Err(_) => vec![PadEvent::Disconnected],
    };
    let gone = events.contains(&PadEvent::Disconnected);
    let mut s = state.lock().unwrap_or_else(PoisonError::into_inner);
    for e in events {
        s.event(e);
    }
    !gone
}

/// A gamepad being read on its own thread; the state is shared with the face.
#[derive(Debug, Clone)]
pub struct Gamepad {
    pub state: Arc<Mutex<PadState>>,
}

impl Gamepad {
    /// Opens the first evdev device that looks like a gamepad (`BTN_SOUTH` and `ABS_X`).
    pub fn open() -> Result<Self, String> {
        let found = evdev::enumerate().find(|(_, d)| {
            d.supported_keys()
                .is_some_and(|k| k.contains(KeyCode::BTN_SOUTH))
                && d.supported_absolute_axes()
                    .is_some_and(|a| a.contains(AbsoluteAxisCode::ABS_X))
        });
        let Some((path, device)) = found else {
            return Err(
                "no gamepad found under /dev/input (is it plugged in? reading it needs the \
                 `input` group or a udev rule); use --input keyboard"
                    .into(),
            );
        };
        let name = device
            .name()
            .map_or_else(|| path.display().to_string(), str::to_string);
        let range = |axis: AbsoluteAxisCode| {
            device
                .get_absinfo()
                .ok()
                .and_then(|mut it| it.find(|(a, _)| *a == axis))
                .map_or((-32768, 32767), |(_, info)| {
                    (info.minimum(), info.maximum())
                })
        };
        let ranges = AxisRanges {
            left_x: range(AbsoluteAxisCode::ABS_X),
            left_y: range(AbsoluteAxisCode::ABS_Y),
            right_x: range(AbsoluteAxisCode::ABS_RX),
        };
        Self::from_source(name, device, ranges)
    }

    /// A pad named `name` read from `source` on its own thread until it is gone.
    pub fn from_source(
        name: String,
        mut source: impl EventSource + 'static,
        ranges: AxisRanges,
    ) -> Result<Self, String> {
        let state = Arc::new(Mutex::new(PadState {
            connected: true,
            name,
            ..PadState::default()
        }));
        let shared = state.clone();
        thread::Builder::new()
            .name("gamepad".into())
            .spawn(move || while read_batch(&mut source, &ranges, &shared) {})
            .map_err(|e| format!("cannot start the gamepad reader: {e}"))?;
        Ok(Self { state })
    }

    /// The current state (and the pending button commands, taken).
    #[must_use]
    pub fn take(&self) -> PadState {
        let mut s = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        let out = s.clone();
        s.pending.clear();
        out
    }
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // normalised values are exact here
mod tests {
    use super::*;

    #[test]
    fn normalises_the_kernel_range() {
        assert_eq!(normalize(-32768, -32768, 32767), -1.0);
        assert_eq!(normalize(32767, -32768, 32767), 1.0);
        assert!(normalize(0, -32768, 32767).abs() < 1e-4);
        assert_eq!(normalize(0, 0, 255), -1.0);
        assert_eq!(normalize(5, 3, 3), 0.0);
    }

    #[test]
    fn sticks_count_only_with_the_deadman_held() {
        let mut p = PadState {
            connected: true,
            ..PadState::default()
        };
        p.event(PadEvent::Axis(PadAxis::LeftY, -1.0));
        p.event(PadEvent::Axis(PadAxis::LeftX, 0.5));
        p.event(PadEvent::Axis(PadAxis::RightX, 0.25));
        assert_eq!(p.sticks(), DriverInput::default());
        p.event(PadEvent::Button(PadButton::ShoulderRight, true));
        let s = p.sticks();
        assert_eq!((s.forward, s.left, s.rotate_ccw), (1.0, -0.5, -0.25));
        p.event(PadEvent::Button(PadButton::ShoulderRight, false));
        assert_eq!(p.sticks(), DriverInput::default(), "let go: stop");
    }

    #[test]
    fn start_arms_only_with_the_deadman_and_b_is_estop() {
        let mut p = PadState {
            connected: true,
            ..PadState::default()
        };
        p.event(PadEvent::Button(PadButton::Start, true));
        assert!(p.pending.is_empty());
        p.event(PadEvent::Button(PadButton::ShoulderLeft, true));
        p.event(PadEvent::Button(PadButton::Start, true));
        p.event(PadEvent::Button(PadButton::East, true));
        assert_eq!(p.pending, vec![Operator::Arm, Operator::EStop]);
    }

    /// A synthetic evdev stream: batches of raw events as the kernel reports them, then the
    /// read error an unplugged pad gives (`ENODEV`).
    struct Synthetic(std::collections::VecDeque<std::io::Result<Vec<InputEvent>>>);

    impl EventSource for Synthetic {
        fn fetch(&mut self) -> std::io::Result<Vec<InputEvent>> {
            self.0
                .pop_front()
                .unwrap_or_else(|| Err(std::io::Error::from_raw_os_error(19)))
        }
    }

    fn abs(code: AbsoluteAxisCode, v: i32) -> InputEvent {
        InputEvent::new(evdev::EventType::ABSOLUTE.0, code.0, v)
    }

    fn key(code: KeyCode, v: i32) -> InputEvent {
        InputEvent::new(evdev::EventType::KEY.0, code.0, v)
    }

    fn syn() -> InputEvent {
        InputEvent::new(evdev::EventType::SYNCHRONIZATION.0, 0, 0)
    }

    #[test]
    fn a_synthetic_evdev_stream_maps_to_sticks_and_commands_then_disconnects() {
        // A pad with 8-bit axes (0..=255, centre 127.5), like many USB pads.
        let ranges = AxisRanges {
            left_x: (0, 255),
            left_y: (0, 255),
            right_x: (0, 255),
        };
        let mut src = Synthetic(
            vec![
                // Stick pushed fully up (kernel y: + down) and a little right, no dead-man.
                Ok(vec![
                    abs(AbsoluteAxisCode::ABS_Y, 0),
                    abs(AbsoluteAxisCode::ABS_X, 191),
                    syn(),
                ]),
                // Dead-man (left shoulder) down, Start: arm. An axis driving ignores.
                Ok(vec![
                    key(KeyCode::BTN_TL, 1),
                    abs(AbsoluteAxisCode::ABS_Z, 255),
                    key(KeyCode::BTN_START, 1),
                    key(KeyCode::BTN_START, 0),
                    syn(),
                ]),
                // Right stick fully right (clockwise); Y toggles field-relative; an
                // auto-repeat of the shoulder changes nothing.
                Ok(vec![
                    abs(AbsoluteAxisCode::ABS_RX, 255),
                    key(KeyCode::BTN_NORTH, 1),
                    key(KeyCode::BTN_TL, 2),
                    syn(),
                ]),
                // B: the e-stop; Select: disarm; A (south) is not mapped.
                Ok(vec![
                    key(KeyCode::BTN_EAST, 1),
                    key(KeyCode::BTN_SELECT, 1),
                    key(KeyCode::BTN_SOUTH, 1),
                ]),
            ]
            .into(),
        );
        let state = Mutex::new(PadState {
            connected: true,
            name: "synthetic pad".into(),
            ..PadState::default()
        });
        let take = || state.lock().unwrap().clone();
        assert!(read_batch(&mut src, &ranges, &state));
        let s = take();
        assert_eq!(s.left_y, -1.0);
        assert!((s.left_x - 0.494).abs() < 0.01, "{}", s.left_x);
        assert_eq!(s.sticks(), DriverInput::default(), "no dead-man: no sticks");
        assert!(s.pending.is_empty());
        assert!(read_batch(&mut src, &ranges, &state));
        let s = take();
        assert!(s.deadman());
        assert_eq!(s.pending, vec![Operator::Arm]);
        let st = s.sticks();
        assert_eq!(st.forward, 1.0);
        assert!(
            (st.left + 0.494).abs() < 0.01,
            "right on the stick is -left: {st:?}"
        );
        assert!(read_batch(&mut src, &ranges, &state));
        let s = take();
        assert!(s.deadman(), "an auto-repeat is not a release");
        assert_eq!(
            s.sticks().rotate_ccw,
            -1.0,
            "right stick right turns clockwise"
        );
        assert_eq!(
            s.pending,
            vec![Operator::Arm, Operator::ToggleFieldRelative]
        );
        assert!(read_batch(&mut src, &ranges, &state));
        assert_eq!(
            take().pending,
            vec![
                Operator::Arm,
                Operator::ToggleFieldRelative,
                Operator::EStop,
                Operator::Disarm
            ]
        );
        // Unplugged: the read fails, and the state drops to disconnected.
        assert!(!read_batch(&mut src, &ranges, &state));
        let s = take();
        assert!(!s.connected && !s.deadman());
        assert_eq!(s.sticks(), DriverInput::default());
        assert_eq!(s.name, "synthetic pad");
    }

    #[test]
    fn a_pad_read_on_its_thread_reports_the_disconnect() {
        let src = Synthetic(
            vec![Ok(vec![
                key(KeyCode::BTN_TR, 1),
                abs(AbsoluteAxisCode::ABS_Y, -32768),
            ])]
            .into(),
        );
        let pad = Gamepad::from_source("t".into(), src, AxisRanges::default()).unwrap();
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
        while pad.take().connected {
            assert!(
                std::time::Instant::now() < deadline,
                "the reader never saw ENODEV"
            );
            std::thread::yield_now();
        }
        let s = pad.take();
        assert!(!s.shoulder_right && s.left_y == 0.0, "{s:?}");
    }

    #[test]
    fn a_disconnect_drops_everything() {
        let mut p = PadState {
            connected: true,
            name: "pad".into(),
            ..PadState::default()
        };
        p.event(PadEvent::Button(PadButton::ShoulderLeft, true));
        p.event(PadEvent::Axis(PadAxis::LeftY, -1.0));
        p.event(PadEvent::Disconnected);
        assert!(!p.connected && !p.deadman());
        assert_eq!(p.sticks(), DriverInput::default());
        assert_eq!(p.name, "pad");
    }
}
