//! Live terminal views (ratatui 0.30 on crossterm 0.29).
//!
//! * [`drive`] — the drive screen: four wheel vectors, chassis velocity, a field plot with the
//!   odometry trail (and the simulator's true pose under `--sim`), loop period, p99 jitter,
//!   overruns, bus load, armed / e-stop state.
//! * [`procedures`] — live views for the other procedures, fed by the bring-up
//!   [`Observer`](crate::bringup::Observer): a dial per module (`offsets`), a response plot
//!   (`step`), the device table (`probe`).
//! * [`keyboard`] and [`gamepad`] — operator input turned into drive-loop commands.
//!
//! # The terminal is always restored
//! [`Term::enter`] switches to raw mode and the alternate screen (through `ratatui::try_init`,
//! which also installs ratatui's restoring panic hook), asks for focus events and — where the
//! terminal supports the kitty keyboard protocol — key-release events. Leaving happens in
//! [`Drop`] (every return path, and unwinding), and a panic hook installed on top restores the
//! terminal *before* the panic message is printed, so a crash never leaves a raw terminal.
//!
//! Views render into any ratatui `Frame`; the tests draw them on a `TestBackend` and compare
//! `insta` snapshots.

pub mod drive;
pub mod gamepad;
pub mod keyboard;
pub mod procedures;
pub mod widgets;

use std::io::{self, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, Once, PoisonError};

use ratatui::DefaultTerminal;
use ratatui::crossterm::event::{
    DisableFocusChange, EnableFocusChange, KeyboardEnhancementFlags, PopKeyboardEnhancementFlags,
    PushKeyboardEnhancementFlags,
};
use ratatui::crossterm::execute;
use ratatui::crossterm::terminal::supports_keyboard_enhancement;

/// The interactive terminal: raw mode + alternate screen while it lives.
pub struct Term {
    pub terminal: DefaultTerminal,
    /// The terminal reports key releases (kitty keyboard protocol); otherwise a key counts as
    /// released after [`keyboard::REPEAT_SILENCE`] without a repeat.
    pub key_release: bool,
}

impl std::fmt::Debug for Term {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Term")
            .field("key_release", &self.key_release)
            .finish_non_exhaustive()
    }
}

static HOOK: Once = Once::new();

/// Whether a live screen owns the terminal now (between [`Term::enter`] and [`restore`]).
static SCREEN: AtomicBool = AtomicBool::new(false);
/// Notices for the live screen ([`notify`]), drained by the view that is up.
static NOTICES: Mutex<Vec<String>> = Mutex::new(Vec::new());

/// Tells the user something that cannot wait for the end of the run (a `--record` write
/// error): on the live screen when one is up (it shows it at its next frame), else at once on
/// stderr. Never panics, whatever became of stderr.
pub fn notify(message: String) {
    if SCREEN.load(Ordering::SeqCst) {
        NOTICES
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .push(message);
    } else {
        let _ = writeln!(io::stderr(), "{message}");
    }
}

/// The notices not shown yet (the live screens call this each frame).
pub fn take_notices() -> Vec<String> {
    std::mem::take(&mut *NOTICES.lock().unwrap_or_else(PoisonError::into_inner))
}

/// Undoes everything [`Term::enter`] did; safe to call more than once and when never entered.
/// Notices the screen did not show yet go to stderr.
pub fn restore() {
    let was = SCREEN.swap(false, Ordering::SeqCst);
    let mut out = io::stdout();
    let _ = execute!(out, PopKeyboardEnhancementFlags, DisableFocusChange);
    let _ = ratatui::try_restore();
    let _ = out.flush();
    if was {
        for n in take_notices() {
            let _ = writeln!(io::stderr(), "{n}");
        }
    }
}

impl Term {
    /// Enters raw mode and the alternate screen.
    pub fn enter() -> io::Result<Self> {
        let terminal = ratatui::try_init()?;
        HOOK.call_once(|| {
            let previous = std::panic::take_hook();
            std::panic::set_hook(Box::new(move |info| {
                restore();
                previous(info);
            }));
        });
        let key_release = supports_keyboard_enhancement().unwrap_or(false);
        let mut out = io::stdout();
        if key_release {
            execute!(
                out,
                PushKeyboardEnhancementFlags(
                    KeyboardEnhancementFlags::DISAMBIGUATE_ESCAPE_CODES
                        | KeyboardEnhancementFlags::REPORT_EVENT_TYPES
                )
            )?;
        }
        execute!(out, EnableFocusChange)?;
        SCREEN.store(true, Ordering::SeqCst);
        Ok(Self {
            terminal,
            key_release,
        })
    }
}

impl Drop for Term {
    fn drop(&mut self) {
        restore();
    }
}
