//! Pseudo-terminal pairs: the simulated navX writes into the master side, and the tool opens the
//! slave side (`/dev/pts/N`) exactly as it opens a real `/dev/ttyACM0`.
//!
//! Linux semantics this relies on (checked by the tests below):
//! * the slave's termios belong to the pair, so the slave is put in raw mode once, here, before
//!   anyone opens it (no CR/NL translation of the navX's binary packets, no echo);
//! * while no process has the slave open the master polls `POLLHUP` ([`PtyMaster::has_reader`]);
//!   bytes written then would wait in the slave's queue for the next reader, so a simulated
//!   device that a real one would not buffer must check first;
//! * closing the master hangs the slave up: its reads return end-of-file or `EIO`, and the
//!   `/dev/pts/N` node disappears — a USB device unplugged.

use std::os::fd::OwnedFd;
use std::path::{Path, PathBuf};
use std::time::Duration;

use rustix::event::{PollFd, PollFlags, Timespec};
use rustix::fs::{Mode, OFlags};
use rustix::pty::OpenptFlags;
use rustix::termios::{self, OptionalActions};

use super::{SerialError, drain, wait_readable, write_fd};

/// A wake-up another thread can send to a thread waiting on a pty master
/// ([`PtyMaster::wait`]): an `eventfd(2)` counter. Clones share it. Waking is one `write(2)`;
/// wake-ups sent while nobody waits are kept (as one) for the next wait.
#[derive(Debug, Clone)]
pub struct Waker {
    fd: std::sync::Arc<OwnedFd>,
}

impl Waker {
    /// A new wake-up counter.
    pub fn new() -> Result<Self, SerialError> {
        let fd = rustix::event::eventfd(
            0,
            rustix::event::EventfdFlags::NONBLOCK | rustix::event::EventfdFlags::CLOEXEC,
        )
        .map_err(|e| SerialError::Open {
            path: "eventfd".into(),
            message: format!(
                "cannot create a wake-up counter: {}",
                std::io::Error::from(e)
            ),
        })?;
        Ok(Self {
            fd: std::sync::Arc::new(fd),
        })
    }

    /// Wakes the waiting thread (or the next wait).
    pub fn wake(&self) {
        // Only a counter overflow (2^64 − 1 wake-ups unread) could fail: the waiter is awake.
        let _ = rustix::io::write(&*self.fd, &1u64.to_ne_bytes());
    }

    /// Clears pending wake-ups.
    fn clear(&self) {
        let mut b = [0u8; 8];
        let _ = rustix::io::read(&*self.fd, &mut b);
    }
}

/// What ended a [`PtyMaster::wait`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Ready {
    /// The slave's user wrote something.
    pub input: bool,
    /// The [`Waker`] was woken.
    pub woken: bool,
}

/// The master side of a pty (the device's end).
#[derive(Debug)]
pub struct PtyMaster {
    fd: OwnedFd,
    name: String,
}

/// A pty pair: the master, and the path of the slave for the tool to open.
#[derive(Debug)]
pub struct PtyPair {
    pub master: PtyMaster,
    slave: PathBuf,
}

fn pty_err(what: &str, e: rustix::io::Errno) -> SerialError {
    SerialError::Open {
        path: "/dev/ptmx".into(),
        message: format!(
            "cannot create a pseudo-terminal ({what}): {}",
            std::io::Error::from(e)
        ),
    }
}

impl PtyPair {
    /// Opens a new pair (`posix_openpt`, `grantpt`, `unlockpt`, `ptsname`) and puts the slave in
    /// raw mode.
    pub fn open() -> Result<Self, SerialError> {
        let fd =
            rustix::pty::openpt(OpenptFlags::RDWR | OpenptFlags::NOCTTY | OpenptFlags::CLOEXEC)
                .map_err(|e| pty_err("openpt", e))?;
        rustix::pty::grantpt(&fd).map_err(|e| pty_err("grantpt", e))?;
        rustix::pty::unlockpt(&fd).map_err(|e| pty_err("unlockpt", e))?;
        let name = rustix::pty::ptsname(&fd, Vec::new()).map_err(|e| pty_err("ptsname", e))?;
        let slave = PathBuf::from(name.to_string_lossy().into_owned());
        rustix::fs::fcntl_setfl(&fd, OFlags::NONBLOCK | OFlags::RDWR)
            .map_err(|e| pty_err("non-blocking", e))?;
        {
            // Raw mode once, on the pair; it stays when this descriptor closes.
            let s = rustix::fs::open(
                &slave,
                OFlags::RDWR | OFlags::NOCTTY | OFlags::CLOEXEC,
                Mode::empty(),
            )
            .map_err(|e| pty_err("opening the slave", e))?;
            let mut t = termios::tcgetattr(&s).map_err(|e| pty_err("tcgetattr", e))?;
            t.make_raw();
            termios::tcsetattr(&s, OptionalActions::Now, &t)
                .map_err(|e| pty_err("tcsetattr", e))?;
        }
        Ok(Self {
            master: PtyMaster {
                fd,
                name: format!("pty master of {}", slave.display()),
            },
            slave,
        })
    }

    /// The slave's path (`/dev/pts/N`).
    #[must_use]
    pub fn slave_path(&self) -> &Path {
        &self.slave
    }

    /// Splits the pair into its master and the slave path.
    #[must_use]
    pub fn into_parts(self) -> (PtyMaster, PathBuf) {
        (self.master, self.slave)
    }
}

impl PtyMaster {
    /// Writes all of `bytes` (waiting up to 1 s for room: the slave's queue is tens of kB).
    pub fn write_all(&mut self, bytes: &[u8]) -> Result<(), SerialError> {
        write_fd(&self.fd, bytes, &self.name, Duration::from_secs(1))
    }

    /// Appends what the slave's user wrote to `out`, waiting at most `wait` for the first byte.
    pub fn read_into(&mut self, out: &mut Vec<u8>, wait: Duration) -> Result<usize, SerialError> {
        match wait_readable(&self.fd, wait, &self.name) {
            Ok(true) => match drain(&self.fd, out, &self.name) {
                // Nobody has the slave open: nothing to read, not an error for the device.
                Err(e) if e.is_gone() => Ok(0),
                other => other,
            },
            Ok(false) | Err(SerialError::Gone { .. }) => Ok(0),
            Err(e) => Err(e),
        }
    }

    /// Waits up to `timeout` until the slave's user writes something or `waker` is woken,
    /// never polling: while nobody has the slave open (the master polls `POLLHUP` at once) only
    /// the waker counts. Clears the waker.
    pub fn wait(&self, waker: &Waker, timeout: Duration) -> Result<Ready, SerialError> {
        let ts = Timespec::try_from(timeout).unwrap_or(Timespec {
            tv_sec: i64::MAX / 2,
            tv_nsec: 0,
        });
        let reader = self.has_reader();
        let mut fds = [
            PollFd::new(&*waker.fd, PollFlags::IN),
            PollFd::new(&self.fd, PollFlags::IN),
        ];
        let n = if reader { 2 } else { 1 };
        loop {
            match rustix::event::poll(&mut fds[..n], Some(&ts)) {
                Ok(_) => break,
                Err(rustix::io::Errno::INTR) => {}
                Err(e) => {
                    return Err(SerialError::Io {
                        path: self.name.clone(),
                        op: "poll",
                        message: std::io::Error::from(e).to_string(),
                    });
                }
            }
        }
        let woken = fds[0].revents().contains(PollFlags::IN);
        if woken {
            waker.clear();
        }
        Ok(Ready {
            input: n == 2 && fds[1].revents().contains(PollFlags::IN),
            woken,
        })
    }

    /// Whether some process has the slave open now (the master does not poll `POLLHUP`).
    #[must_use]
    pub fn has_reader(&self) -> bool {
        let mut fds = [PollFd::new(&self.fd, PollFlags::OUT)];
        let zero = Timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        match rustix::event::poll(&mut fds, Some(&zero)) {
            Ok(_) => !fds[0].revents().contains(PollFlags::HUP),
            Err(_) => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::serial::{Link, OpenOptions, Port};

    #[test]
    fn the_master_sees_whether_the_slave_is_open() {
        let pair = PtyPair::open().unwrap();
        assert!(!pair.master.has_reader(), "nobody has opened the slave yet");
        let port = Port::open(pair.slave_path()).unwrap();
        assert!(pair.master.has_reader());
        drop(port);
        assert!(!pair.master.has_reader());
    }

    #[test]
    fn the_slave_is_raw_before_anyone_opens_it() {
        let mut pair = PtyPair::open().unwrap();
        // Written before the reader sets anything itself: a cooked slave would turn CR into NL.
        pair.master.write_all(b"a\rb").unwrap();
        let opts = OpenOptions {
            flush_input: false,
            exclusive: false,
        };
        let mut port = Port::open_with(pair.slave_path(), opts).unwrap();
        let mut got = Vec::new();
        while got.len() < 3 {
            port.read_into(&mut got, Duration::from_secs(5)).unwrap();
        }
        assert_eq!(got, b"a\rb");
    }

    #[test]
    fn after_the_master_closes_the_slave_node_is_gone() {
        let pair = PtyPair::open().unwrap();
        let (master, path) = pair.into_parts();
        drop(master);
        let e = Port::open(&path).unwrap_err();
        assert!(e.to_string().contains("no such port"), "{e}");
    }
}
