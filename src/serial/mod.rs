//! Serial ports: the transport for gyros on USB (a Kauai Labs navX is a USB CDC-ACM device,
//! `/dev/ttyACM*` on Linux), beside [`crate::can`]. Nothing vendor-specific lives here.
//!
//! * [`Port`] — a serial port opened raw: 8 data bits, no parity, one stop bit, no hardware or
//!   software flow control, 57600 baud (a CDC-ACM device ignores the baud rate; a TTL UART does
//!   not), non-blocking, exclusive (`TIOCEXCL`), reads that wait at most until a deadline.
//! * [`Link`] — what a device driver needs from a serial connection: write bytes, read what has
//!   arrived. [`Port`] is one; the simulator offers another over a pseudo-terminal, and
//!   [`Recorded`] tees any link into a log.
//! * [`pty`] — pseudo-terminal pairs, for the simulated navX (`swerve sim --navx-pty`, and the
//!   in-process `--sim`).
//! * [`discover`] — finding a USB serial device by its vendor and product IDs in sysfs.
//!
//! Termios, pty and `poll` go through `rustix` (plain system calls): no C library, no `libudev`,
//! nothing to install to build.

pub mod discover;
pub mod pty;
pub mod record;

use std::os::fd::{AsFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::time::Duration;

use rustix::event::{PollFd, PollFlags, Timespec};
use rustix::fs::{Mode, OFlags};
use rustix::io::Errno;
use rustix::termios::{self, ControlModes, InputModes, OptionalActions, SpecialCodeIndex};

pub use record::{Direction, RecordLine, Recorded, parse_record_line};

/// The baud rate a serial port is opened at: 57600, what Kauai Labs' host library opens a navX
/// with on USB and on its TTL UART (`new SerialPort(57600, ...)`, navxmxp `SerialIO.cpp`). Over
/// USB CDC-ACM the device ignores it.
pub const BAUD: u32 = 57_600;

/// What can go wrong with a serial port. Each message says what to do.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SerialError {
    /// The port could not be opened (permissions, busy, absent, not a serial port).
    #[error("{path}: {message}")]
    Open { path: String, message: String },
    /// The port went away while open (USB unplugged, the simulator's pty closed).
    #[error("{path}: the port went away ({detail}): unplugged?")]
    Gone { path: String, detail: String },
    /// Reading or writing failed.
    #[error("{path}: {op} failed: {message}")]
    Io {
        path: String,
        op: &'static str,
        message: String,
    },
    /// No device, or more than one, matched a search (see [`discover`]).
    #[error("{0}")]
    Discover(String),
}

impl SerialError {
    /// Whether the port is gone (reopen it rather than retry the operation).
    #[must_use]
    pub const fn is_gone(&self) -> bool {
        matches!(self, Self::Gone { .. })
    }
}

/// A serial connection as a device driver sees it.
pub trait Link: Send {
    /// The port's name for messages (`/dev/ttyACM0`).
    fn name(&self) -> &str;

    /// Writes all of `bytes`.
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), SerialError>;

    /// Appends whatever has arrived to `out`, waiting at most `wait` for the first byte;
    /// returns how many bytes were appended (0: nothing arrived in time).
    fn read_into(&mut self, out: &mut Vec<u8>, wait: Duration) -> Result<usize, SerialError>;
}

impl<L: Link + ?Sized> Link for Box<L> {
    fn name(&self) -> &str {
        (**self).name()
    }
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), SerialError> {
        (**self).write_all(bytes)
    }
    fn read_into(&mut self, out: &mut Vec<u8>, wait: Duration) -> Result<usize, SerialError> {
        (**self).read_into(out, wait)
    }
}

/// How [`Port::open`] treats the port.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OpenOptions {
    /// Discard bytes that arrived before the port was opened (a real device's stale data).
    pub flush_input: bool,
    /// Take the port exclusively (`TIOCEXCL`): nobody else (`ModemManager`, a second `swerve`)
    /// can open it while this is open.
    pub exclusive: bool,
}

impl Default for OpenOptions {
    fn default() -> Self {
        Self {
            flush_input: true,
            exclusive: true,
        }
    }
}

/// An open serial port (see the [module docs](self)).
#[derive(Debug)]
pub struct Port {
    fd: OwnedFd,
    name: String,
}

/// The advice for an error opening `path`.
fn open_message(e: Errno, path: &Path) -> String {
    match e {
        Errno::ACCESS | Errno::PERM => format!(
            "permission denied: serial ports belong to the `dialout` group; run `sudo usermod \
             -aG dialout $USER` and log in again (or check {} with `ls -l`)",
            path.display()
        ),
        Errno::BUSY => "busy: another program has it open (ModemManager probes new ttyACM \
                        ports: `sudo systemctl stop ModemManager`, or the udev rule in the \
                        README's gyro section)"
            .to_string(),
        Errno::NOENT | Errno::NXIO | Errno::NODEV => {
            "no such port: is the device plugged in? (`ls /dev/ttyACM*`)".to_string()
        }
        Errno::NOTTY => "not a serial port".to_string(),
        other => format!("cannot open it: {}", std::io::Error::from(other)),
    }
}

fn io_err(path: &str, op: &'static str, e: Errno) -> SerialError {
    match e {
        // A USB serial device that was unplugged answers EIO; a pty whose other side closed
        // answers EIO too.
        Errno::IO | Errno::NXIO | Errno::NODEV => SerialError::Gone {
            path: path.to_string(),
            detail: format!("{op}: {}", std::io::Error::from(e)),
        },
        other => SerialError::Io {
            path: path.to_string(),
            op,
            message: std::io::Error::from(other).to_string(),
        },
    }
}

impl Port {
    /// Opens `path` raw, 8N1 at [`BAUD`], no flow control, exclusive, stale input discarded.
    pub fn open(path: &Path) -> Result<Self, SerialError> {
        Self::open_with(path, OpenOptions::default())
    }

    /// Opens `path` with `opts`.
    pub fn open_with(path: &Path, opts: OpenOptions) -> Result<Self, SerialError> {
        let name = path.display().to_string();
        let fail = |e: Errno| SerialError::Open {
            path: name.clone(),
            message: open_message(e, path),
        };
        let fd = rustix::fs::open(
            path,
            OFlags::RDWR | OFlags::NOCTTY | OFlags::NONBLOCK | OFlags::CLOEXEC,
            Mode::empty(),
        )
        .map_err(fail)?;
        let mut t = termios::tcgetattr(&fd).map_err(fail)?;
        if opts.exclusive {
            termios::ioctl_tiocexcl(&fd).map_err(fail)?;
        }
        // cfmakeraw: no echo, no line editing, no CR/NL translation, 8 bits, no parity.
        t.make_raw();
        t.control_modes -= ControlModes::CSTOPB | ControlModes::PARENB | ControlModes::CRTSCTS;
        t.control_modes |= ControlModes::CS8 | ControlModes::CREAD | ControlModes::CLOCAL;
        t.input_modes -= InputModes::IXON | InputModes::IXOFF | InputModes::IXANY;
        // Reads return what is there (the fd is non-blocking; waiting is done with poll).
        t.special_codes[SpecialCodeIndex::VMIN] = 0;
        t.special_codes[SpecialCodeIndex::VTIME] = 0;
        t.set_speed(BAUD).map_err(fail)?;
        termios::tcsetattr(&fd, OptionalActions::Now, &t).map_err(fail)?;
        if opts.flush_input {
            termios::tcflush(&fd, termios::QueueSelector::IFlush).map_err(fail)?;
        }
        Ok(Self { fd, name })
    }

    /// The port's path as opened.
    #[must_use]
    pub fn path(&self) -> PathBuf {
        PathBuf::from(&self.name)
    }
}

/// Waits up to `wait` for `fd` to be readable; `Ok(false)` on timeout, `Gone` on a hang-up.
pub(crate) fn wait_readable(fd: &OwnedFd, wait: Duration, name: &str) -> Result<bool, SerialError> {
    let mut fds = [PollFd::new(fd, PollFlags::IN)];
    let ts = Timespec::try_from(wait).unwrap_or(Timespec {
        tv_sec: i64::MAX / 2,
        tv_nsec: 0,
    });
    loop {
        match rustix::event::poll(&mut fds, Some(&ts)) {
            Ok(0) => return Ok(false),
            Ok(_) => break,
            Err(Errno::INTR) => {}
            Err(e) => return Err(io_err(name, "poll", e)),
        }
    }
    let r = fds[0].revents();
    if r.contains(PollFlags::IN) {
        return Ok(true);
    }
    if r.intersects(PollFlags::HUP | PollFlags::ERR | PollFlags::NVAL) {
        return Err(SerialError::Gone {
            path: name.to_string(),
            detail: "hang-up".into(),
        });
    }
    Ok(false)
}

/// Reads everything available on a non-blocking `fd` into `out`. A read of 0 bytes after the fd
/// polled readable is a hang-up.
pub(crate) fn drain(fd: &OwnedFd, out: &mut Vec<u8>, name: &str) -> Result<usize, SerialError> {
    let mut buf = [0u8; 4096];
    let mut total = 0;
    loop {
        match rustix::io::read(fd.as_fd(), &mut buf[..]) {
            Ok(0) if total == 0 => {
                return Err(SerialError::Gone {
                    path: name.to_string(),
                    detail: "end of file".into(),
                });
            }
            Ok(0) | Err(Errno::AGAIN) => return Ok(total),
            Ok(n) => {
                out.extend_from_slice(&buf[..n]);
                total += n;
            }
            Err(Errno::INTR) => {}
            Err(e) => return Err(io_err(name, "read", e)),
        }
    }
}

/// Writes all of `bytes` to a non-blocking `fd`, waiting for room (up to `patience` in all).
pub(crate) fn write_fd(
    fd: &OwnedFd,
    mut bytes: &[u8],
    name: &str,
    patience: Duration,
) -> Result<(), SerialError> {
    let start = std::time::Instant::now();
    while !bytes.is_empty() {
        match rustix::io::write(fd.as_fd(), bytes) {
            Ok(n) => bytes = &bytes[n..],
            Err(Errno::AGAIN) => {
                if start.elapsed() > patience {
                    return Err(SerialError::Io {
                        path: name.to_string(),
                        op: "write",
                        message: format!("the port took no data for {} ms", patience.as_millis()),
                    });
                }
                let mut fds = [PollFd::new(fd, PollFlags::OUT)];
                let ts = Timespec {
                    tv_sec: 0,
                    tv_nsec: 10_000_000,
                };
                let _ = rustix::event::poll(&mut fds, Some(&ts));
            }
            Err(Errno::INTR) => {}
            Err(e) => return Err(io_err(name, "write", e)),
        }
    }
    Ok(())
}

impl Link for Port {
    fn name(&self) -> &str {
        &self.name
    }

    fn write_all(&mut self, bytes: &[u8]) -> Result<(), SerialError> {
        write_fd(&self.fd, bytes, &self.name, Duration::from_millis(100))
    }

    fn read_into(&mut self, out: &mut Vec<u8>, wait: Duration) -> Result<usize, SerialError> {
        if !wait_readable(&self.fd, wait, &self.name)? {
            return Ok(0);
        }
        drain(&self.fd, out, &self.name)
    }
}

/// What standard input (a terminal) did while [`wait_terminal`] waited.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TerminalWait {
    /// Input is ready to read.
    Input,
    /// Nothing arrived in time.
    Quiet,
    /// The terminal went away: the other end of its pty closed (a killed tmux, a closed
    /// window, an ssh drop), the line hung up, or the descriptor is no longer valid (poll says
    /// `POLLHUP`, `POLLERR` or `POLLNVAL`).
    Gone,
}

/// Waits up to `timeout` for input on standard input, or for it to go away. For the live
/// views, which run only when stdin is a terminal: they wait here and hand the terminal
/// library (crossterm) only input that is there, because its reader does not survive a
/// hung-up terminal — its read loop retries `EIO` (and a zero-length read) for ever, at a full
/// core (crossterm 0.29, `event/source/unix/mio.rs`).
#[must_use]
pub fn wait_terminal(timeout: Duration) -> TerminalWait {
    let stdin = std::io::stdin();
    let mut fds = [PollFd::new(&stdin, PollFlags::IN)];
    let ts = Timespec::try_from(timeout).unwrap_or(Timespec {
        tv_sec: 1,
        tv_nsec: 0,
    });
    match rustix::event::poll(&mut fds, Some(&ts)) {
        Ok(n) if n > 0 => {
            let r = fds[0].revents();
            if r.intersects(PollFlags::HUP | PollFlags::ERR | PollFlags::NVAL) {
                TerminalWait::Gone
            } else if r.contains(PollFlags::IN) {
                TerminalWait::Input
            } else {
                TerminalWait::Quiet
            }
        }
        Ok(_) | Err(Errno::INTR) => TerminalWait::Quiet,
        Err(_) => TerminalWait::Gone,
    }
}

/// Whether the terminal on standard input went away ([`TerminalWait::Gone`]); never blocks.
#[must_use]
pub fn terminal_gone() -> bool {
    wait_terminal(Duration::ZERO) == TerminalWait::Gone
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opening_a_missing_port_says_what_to_check() {
        let e = Port::open(Path::new("/dev/ttyACM-does-not-exist")).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("no such port") && m.contains("plugged in"),
            "{m}"
        );
    }

    #[test]
    fn opening_a_file_that_is_not_a_tty_is_refused() {
        let f = tempfile::NamedTempFile::new().unwrap();
        let e = Port::open(f.path()).unwrap_err();
        assert!(e.to_string().contains("not a serial port"), "{e}");
    }

    #[test]
    fn permission_and_busy_messages_name_the_fix() {
        assert!(open_message(Errno::ACCESS, Path::new("/dev/ttyACM0")).contains("dialout"));
        assert!(open_message(Errno::BUSY, Path::new("/dev/ttyACM0")).contains("ModemManager"));
    }

    #[test]
    fn a_pty_slave_opens_raw_and_moves_bytes_both_ways_unchanged() {
        let mut pair = pty::PtyPair::open().unwrap();
        let mut port = Port::open(pair.slave_path()).unwrap();
        // CR LF and a NUL must pass untranslated in both directions (raw mode, no OPOST).
        pair.master.write_all(b"!a\r\n\0x").unwrap();
        let mut got = Vec::new();
        while got.len() < 6 {
            port.read_into(&mut got, Duration::from_secs(5)).unwrap();
        }
        assert_eq!(got, b"!a\r\n\0x");
        port.write_all(b"\r\n!S").unwrap();
        let mut back = Vec::new();
        while back.len() < 4 {
            pair.master
                .read_into(&mut back, Duration::from_secs(5))
                .unwrap();
        }
        assert_eq!(back, b"\r\n!S");
        // Nothing more: a read times out empty.
        assert_eq!(port.read_into(&mut got, Duration::ZERO).unwrap(), 0);
    }

    #[test]
    fn closing_the_master_is_a_gone_port() {
        let pair = pty::PtyPair::open().unwrap();
        let mut port = Port::open(pair.slave_path()).unwrap();
        drop(pair);
        let mut buf = Vec::new();
        let e = port
            .read_into(&mut buf, Duration::from_secs(5))
            .unwrap_err();
        assert!(e.is_gone(), "{e}");
    }
}
