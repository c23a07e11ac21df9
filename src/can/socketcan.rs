//! A real CAN interface through Linux `SocketCAN` (`CAN_RAW`), via the `socketcan` 4.x crate.
//! This is the only module in the project that touches that crate.
//!
//! Failure modes (RELIABILITY.md §2.1, RUST.md §1.5) and what callers get:
//! * TX queue full: the kernel returns `ENOBUFS` at once, even on a blocking socket, when the
//!   interface's qdisc queue (`txqueuelen`, often only 10) is full; usually nothing on the bus
//!   is acknowledging frames (devices unpowered, wiring). → [`BusError::QueueFull`], counted in
//!   [`SocketCanStats::queue_full`]; the frame is dropped, never retried in a loop.
//! * Interface down (`ENETDOWN`) → [`BusError::Down`]; the socket stays bound and works again
//!   once the interface is up. Every send while it is down fails so; the kernel tells a reader
//!   only once (a pending socket error), so after that `recv` waits its timeout and, while sysfs
//!   still says the interface is down, reports [`BusError::Down`] again instead of `Ok(None)`.
//! * Adapter unplugged (`ENODEV`, or `ENXIO` on send after the kernel unbound the socket)
//!   → [`BusError::Gone`]; call [`SocketCanBus::reopen`] once it is back (its index may differ).
//!   The kernel unbinds the socket and tells a reader only once, after which the socket would
//!   just be silent; so from then on `recv` hands out the frames that arrived before and then
//!   reports [`BusError::Gone`] at each timeout (it still waits: no busy loop for a caller that
//!   retries), until `reopen` succeeds.
//! * Error frames are delivered only when asked ([`SocketCanOptions::error_frames`]): bus-off
//!   → [`BusError::BusOff`], anything else → [`BusError::ErrorFrame`] with the decoded detail
//!   ([`ErrorFrame`]).
//!
//! Measured on a real vcan (Linux 6.1, `tests/vcan/`): all of the above, as the `#[ignore]`d
//! tests in `tests/can_socketcan.rs` show. A vcan has no qdisc (`noqueue`), so it never returns
//! `ENOBUFS` whatever its `txqueuelen`; give it a queue (`tc qdisc replace dev vcan0 root pfifo`,
//! whose limit is the `txqueuelen`) and it does, as a real adapter's full queue does.
//!
//! Raw CAN sockets need no root. Bringing an interface up or setting its bit rate does, and
//! this tool never does it itself: it tells the user the `ip link` command.

use std::fs;
use std::io;
use std::time::{Duration, Instant};

use socketcan::{
    CanErrorFrame, CanFrame, CanSocket, EmbeddedFrame as _, ExtendedId, Frame as _, Socket,
    SocketOptions, StandardId,
};

use super::bus::{Bus, BusError};
use super::errframe::ErrorFrame;
use super::frame::Frame;

// Linux errno values (asm-generic/errno-base.h, errno.h; the same on every architecture this
// tool targets). `std::io::ErrorKind` has no stable kind for most of them (RUST.md §1.5), so
// match the raw OS error.
const ENXIO: i32 = 6;
const ENODEV: i32 = 19;
const EAFNOSUPPORT: i32 = 97;
const ENETDOWN: i32 = 100;
const ENOBUFS: i32 = 105;

/// `ARPHRD_CAN` (`include/uapi/linux/if_arp.h`): `/sys/class/net/<if>/type` of a CAN interface.
const ARPHRD_CAN: u32 = 280;
/// `IFF_UP` (`include/uapi/linux/if.h`).
const IFF_UP: u32 = 0x1;

/// How to open the socket.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SocketCanOptions {
    /// Receive the controller's error frames (`CAN_RAW_ERR_FILTER` = all classes): `recv`
    /// then reports bus-off and other bus problems as errors. Off by default.
    pub error_frames: bool,
    /// Receive the frames this socket sends (`CAN_RAW_RECV_OWN_MSGS`). Off by default. (Other
    /// sockets on this machine, e.g. `candump`, see our frames either way.)
    pub recv_own_msgs: bool,
}

/// Counters since the bus was opened.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SocketCanStats {
    pub sent: u64,
    pub received: u64,
    /// Sends refused with `ENOBUFS`.
    pub queue_full: u64,
    /// Error frames received (when enabled).
    pub error_frames: u64,
}

/// A `SocketCAN` interface as a [`Bus`]. `now()` is monotonic time since it was opened.
pub struct SocketCanBus {
    sock: CanSocket,
    iface: String,
    opts: SocketCanOptions,
    opened: Instant,
    stats: SocketCanStats,
    lost: Lost,
}

/// What the kernel last said about the interface going away (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Lost {
    No,
    /// `ENETDOWN` seen and not yet seen up again.
    Down,
    /// `ENODEV`/`ENXIO` seen: the socket is unbound for good.
    Gone,
}

impl std::fmt::Debug for SocketCanBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SocketCanBus")
            .field("iface", &self.iface)
            .field("opts", &self.opts)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl SocketCanBus {
    /// Opens `iface` (e.g. `can0`) with default options.
    pub fn open(iface: &str) -> Result<Self, BusError> {
        Self::open_with(iface, SocketCanOptions::default())
    }

    /// Opens `iface` with `opts`. Errors name the interface and say what to do: no such
    /// interface ([`BusError::Gone`]), not a CAN interface, interface down ([`BusError::Down`]),
    /// no CAN support in this kernel.
    pub fn open_with(iface: &str, opts: SocketCanOptions) -> Result<Self, BusError> {
        let sock = open_socket(iface, opts)?;
        Ok(Self {
            sock,
            iface: iface.to_owned(),
            opts,
            opened: Instant::now(),
            stats: SocketCanStats::default(),
            lost: Lost::No,
        })
    }

    /// Opens the interface again by name (after [`BusError::Gone`]: the adapter was unplugged
    /// and plugged back in). Keeps the options, counters and clock.
    pub fn reopen(&mut self) -> Result<(), BusError> {
        self.sock = open_socket(&self.iface, self.opts)?;
        self.lost = Lost::No;
        Ok(())
    }

    /// Sends refused because the TX queue was full (`ENOBUFS`), since opening.
    #[must_use]
    pub fn queue_full_count(&self) -> u64 {
        self.stats.queue_full
    }

    #[must_use]
    pub fn stats(&self) -> SocketCanStats {
        self.stats
    }

    #[must_use]
    pub fn options(&self) -> SocketCanOptions {
        self.opts
    }

    /// The interface's sysfs state and counters now (see [`InterfaceInfo`]).
    pub fn interface_info(&self) -> io::Result<InterfaceInfo> {
        InterfaceInfo::read(&self.iface)
    }

    /// Writes an error frame onto the interface. Only a virtual interface (`vcan`) passes it on;
    /// it exists so tests can make other sockets see a bus-off.
    pub fn send_error_frame(&mut self, e: &ErrorFrame) -> Result<(), BusError> {
        let frame = CanErrorFrame::new_error(e.class(), e.data()).map_err(|err| BusError::Io {
            iface: self.iface.clone(),
            source: io::Error::new(io::ErrorKind::InvalidInput, err.to_string()),
        })?;
        self.sock
            .write_frame(&frame)
            .map_err(|err| self.map_err(err))
    }

    fn map_err(&mut self, e: io::Error) -> BusError {
        let err = map_io_error(&self.iface, e);
        match err {
            BusError::QueueFull { .. } => self.stats.queue_full += 1,
            BusError::Down { .. } if self.lost != Lost::Gone => self.lost = Lost::Down,
            BusError::Gone { .. } => self.lost = Lost::Gone,
            _ => {}
        }
        err
    }

    /// After a timeout with no frame: `Down` or `Gone` again if the interface is still lost
    /// (an unbound socket never receives again; a down interface may come back up).
    fn still_lost(&mut self) -> Result<Option<Frame>, BusError> {
        let iface = self.iface.clone();
        match self.lost {
            Lost::No => Ok(None),
            Lost::Gone => Err(BusError::Gone { iface }),
            Lost::Down => match InterfaceInfo::read(&self.iface) {
                Ok(info) if info.up => {
                    self.lost = Lost::No;
                    Ok(None)
                }
                Ok(_) => Err(BusError::Down { iface }),
                Err(e) if e.kind() == io::ErrorKind::NotFound => {
                    self.lost = Lost::Gone;
                    Err(BusError::Gone { iface })
                }
                // sysfs unreadable: the socket's own errors still tell.
                Err(_) => Ok(None),
            },
        }
    }
}

/// What `/sys/class/net/<iface>` tells about an interface (no root, no netlink needed).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct InterfaceInfo {
    /// `type` is `ARPHRD_CAN`.
    pub is_can: bool,
    /// `IFF_UP` is set in `flags`.
    pub up: bool,
    /// `tx_queue_len`: the qdisc queue whose overflow is `ENOBUFS`. Often 10 on CAN adapters,
    /// which a 50 Hz loop on a stalled bus fills in a tick or two; 1000 is the usual advice.
    pub tx_queue_len: u32,
    /// Cumulative interface counters (`statistics/*`): frames the driver dropped or failed.
    pub rx_packets: u64,
    pub tx_packets: u64,
    pub rx_dropped: u64,
    pub tx_dropped: u64,
    pub rx_errors: u64,
    pub tx_errors: u64,
    pub rx_over_errors: u64,
}

impl InterfaceInfo {
    /// Reads the interface's sysfs entries. `NotFound` when it does not exist.
    pub fn read(iface: &str) -> io::Result<Self> {
        if check_name(iface).is_err() {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "not a valid interface name",
            ));
        }
        let dir = format!("/sys/class/net/{iface}");
        let text = |name: &str| fs::read_to_string(format!("{dir}/{name}"));
        let num = |name: &str| -> u64 {
            text(name)
                .ok()
                .and_then(|t| t.trim().parse().ok())
                .unwrap_or(0)
        };
        let ty: u32 = text("type")?.trim().parse().unwrap_or(0);
        let flags = text("flags")
            .ok()
            .and_then(|t| u32::from_str_radix(t.trim().trim_start_matches("0x"), 16).ok())
            .unwrap_or(0);
        Ok(Self {
            is_can: ty == ARPHRD_CAN,
            up: flags & IFF_UP != 0,
            tx_queue_len: u32::try_from(num("tx_queue_len")).unwrap_or(u32::MAX),
            rx_packets: num("statistics/rx_packets"),
            tx_packets: num("statistics/tx_packets"),
            rx_dropped: num("statistics/rx_dropped"),
            tx_dropped: num("statistics/tx_dropped"),
            rx_errors: num("statistics/rx_errors"),
            tx_errors: num("statistics/tx_errors"),
            rx_over_errors: num("statistics/rx_over_errors"),
        })
    }

    /// Advice to print when sends fail with `ENOBUFS` (RELIABILITY.md §2.2).
    #[must_use]
    pub fn queue_full_hint(&self, iface: &str) -> String {
        let base = "the transmit queue is full: usually nothing on the bus is acknowledging \
                    frames (are the controllers powered? is the bus wired and terminated? right \
                    bit rate?)";
        if self.tx_queue_len >= 100 {
            return base.to_owned();
        }
        format!(
            "{base}; also, {iface}'s txqueuelen is only {}: `sudo ip link set {iface} down && \
             sudo ip link set {iface} txqueuelen 1000 && sudo ip link set {iface} up type can \
             bitrate 1000000`",
            self.tx_queue_len
        )
    }
}

/// Maps an I/O error from the socket to the bus error callers act on.
#[must_use]
pub fn map_io_error(iface: &str, e: io::Error) -> BusError {
    let iface = iface.to_owned();
    match e.raw_os_error() {
        Some(ENOBUFS) => BusError::QueueFull { iface },
        Some(ENETDOWN) => BusError::Down { iface },
        Some(ENODEV | ENXIO) => BusError::Gone { iface },
        Some(EAFNOSUPPORT) => BusError::Io {
            iface,
            source: io::Error::new(
                e.kind(),
                "this kernel has no SocketCAN support (try `sudo modprobe can_raw`)",
            ),
        },
        _ if e.kind() == io::ErrorKind::NetworkDown => BusError::Down { iface },
        _ => BusError::Io { iface, source: e },
    }
}

/// Whether `iface` is a name the kernel could give an interface (and safe in a `/sys` path):
/// 1–15 bytes (`IFNAMSIZ` − 1), no `/`, blank or control character, not `.` or `..`.
#[must_use]
pub fn valid_name(iface: &str) -> bool {
    !iface.is_empty()
        && iface.len() <= 15
        && iface != "."
        && iface != ".."
        && !iface
            .bytes()
            .any(|b| b == b'/' || b.is_ascii_whitespace() || b.is_ascii_control())
}

/// Checks the name is one the kernel could have (and safe to put in a `/sys` path).
fn check_name(iface: &str) -> Result<(), BusError> {
    if valid_name(iface) {
        Ok(())
    } else {
        Err(BusError::Io {
            iface: iface.to_owned(),
            source: io::Error::new(
                io::ErrorKind::InvalidInput,
                "not a valid interface name (1–15 characters, no spaces or `/`; e.g. can0)",
            ),
        })
    }
}

/// What `/sys/class/net/<iface>` says, before we try the socket: clearer errors than the
/// socket's for a wrong name, a non-CAN interface or a down one.
fn check_sysfs(iface: &str) -> Result<(), BusError> {
    let dir = format!("/sys/class/net/{iface}");
    let Ok(ty) = fs::read_to_string(format!("{dir}/type")) else {
        // No sysfs (unusual container): let the socket decide.
        if fs::metadata("/sys/class/net").is_ok() {
            return Err(BusError::Gone {
                iface: iface.to_owned(),
            });
        }
        return Ok(());
    };
    if ty.trim().parse::<u32>().ok() != Some(ARPHRD_CAN) {
        return Err(BusError::Io {
            iface: iface.to_owned(),
            source: io::Error::new(
                io::ErrorKind::InvalidInput,
                "not a CAN interface (`swerve doctor` lists the CAN interfaces here, such as can0)",
            ),
        });
    }
    if let Ok(flags) = fs::read_to_string(format!("{dir}/flags")) {
        let flags =
            u32::from_str_radix(flags.trim().trim_start_matches("0x"), 16).unwrap_or(IFF_UP);
        if flags & IFF_UP == 0 {
            return Err(BusError::Down {
                iface: iface.to_owned(),
            });
        }
    }
    Ok(())
}

fn open_socket(iface: &str, opts: SocketCanOptions) -> Result<CanSocket, BusError> {
    check_name(iface)?;
    check_sysfs(iface)?;
    let sock = CanSocket::open(iface).map_err(|e| map_io_error(iface, e))?;
    let setup = || -> io::Result<()> {
        if opts.error_frames {
            sock.set_error_filter_accept_all()?;
        } else {
            sock.set_error_filter_drop_all()?;
        }
        sock.set_recv_own_msgs(opts.recv_own_msgs)?;
        Ok(())
    };
    setup().map_err(|e| map_io_error(iface, e))?;
    Ok(sock)
}

/// Our frame as the crate's.
///
/// # Panics
/// Never: [`Frame`] already keeps IDs within 11/29 bits and data within 8 bytes.
#[must_use]
pub fn to_socketcan(f: &Frame) -> CanFrame {
    let built = if f.is_extended() {
        let id = ExtendedId::new(f.id()).expect("Frame keeps extended IDs within 29 bits");
        if f.is_remote() {
            CanFrame::new_remote(id, f.len())
        } else {
            CanFrame::new(id, f.data())
        }
    } else {
        let id = StandardId::new(f.id() as u16).expect("Frame keeps standard IDs within 11 bits");
        if f.is_remote() {
            CanFrame::new_remote(id, f.len())
        } else {
            CanFrame::new(id, f.data())
        }
    };
    built.expect("Frame keeps at most 8 data bytes")
}

/// The crate's frame as ours, or the decoded error frame.
///
/// # Panics
/// Never: a classic CAN frame always fits a [`Frame`].
pub fn from_socketcan(f: &CanFrame) -> Result<Frame, ErrorFrame> {
    match f {
        CanFrame::Data(d) => {
            Ok(
                Frame::build(d.raw_id(), d.is_extended(), false, d.data().len(), d.data())
                    .expect("a classic CAN frame fits"),
            )
        }
        CanFrame::Remote(r) => {
            Ok(
                Frame::build(r.raw_id(), r.is_extended(), true, r.dlc().min(8), &[])
                    .expect("a classic CAN frame fits"),
            )
        }
        CanFrame::Error(e) => Err(ErrorFrame::new(e.error_bits(), e.data())),
    }
}

/// Waits up to `timeout` for `sock` to be readable (a frame, or a pending socket error) with
/// `ppoll(2)`, whose timeout is in nanoseconds: `poll(2)`'s whole milliseconds would wake a loop
/// waiting for a deadline up to a millisecond late (or early, rounded down, into a busy poll).
/// `Ok(false)` when the time ran out.
fn wait_readable(sock: &CanSocket, timeout: Duration) -> io::Result<bool> {
    use nix::poll::{PollFd, PollFlags, ppoll};
    use nix::sys::time::TimeSpec;
    use std::os::fd::AsFd as _;
    // Beyond a day is "forever" for every caller (and stays within time_t).
    let ts = TimeSpec::from_duration(timeout.min(Duration::from_secs(86_400)));
    let mut fds = [PollFd::new(sock.as_fd(), PollFlags::POLLIN)];
    match ppoll(&mut fds, Some(ts), None) {
        Ok(n) => Ok(n > 0),
        Err(e) => Err(io::Error::from(e)),
    }
}

impl Bus for SocketCanBus {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        match self.sock.write_frame(&to_socketcan(frame)) {
            Ok(()) => {
                self.stats.sent += 1;
                if self.lost == Lost::Down {
                    self.lost = Lost::No;
                }
                Ok(())
            }
            Err(e) => Err(self.map_err(e)),
        }
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError> {
        let deadline = Instant::now().checked_add(timeout);
        loop {
            let remaining = deadline.map_or(Duration::MAX, |d| {
                d.saturating_duration_since(Instant::now())
            });
            let read = match wait_readable(&self.sock, remaining) {
                Ok(true) => self.sock.read_frame(),
                Ok(false) => Err(io::ErrorKind::TimedOut.into()),
                Err(e) => Err(e),
            };
            match read {
                Ok(f) => match from_socketcan(&f) {
                    Ok(frame) => {
                        self.stats.received += 1;
                        return Ok(Some(frame));
                    }
                    Err(e) if self.opts.error_frames => {
                        self.stats.error_frames += 1;
                        return Err(e.to_bus_error(&self.iface));
                    }
                    // Not asked for (the filter should have dropped it): ignore.
                    Err(_) => {}
                },
                Err(e)
                    if e.kind() == io::ErrorKind::TimedOut
                        || e.kind() == io::ErrorKind::WouldBlock =>
                {
                    if remaining.is_zero() {
                        return self.still_lost();
                    }
                }
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(self.map_err(e)),
            }
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return self.still_lost();
            }
        }
    }

    fn now(&self) -> Duration {
        self.opened.elapsed()
    }

    fn name(&self) -> &str {
        &self.iface
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errno_mapping_per_reliability_md() {
        let m = |n| map_io_error("can0", io::Error::from_raw_os_error(n));
        assert!(matches!(m(ENOBUFS), BusError::QueueFull { .. }));
        assert!(matches!(m(ENETDOWN), BusError::Down { .. }));
        assert!(matches!(m(ENODEV), BusError::Gone { .. }));
        assert!(matches!(m(ENXIO), BusError::Gone { .. }));
        let e = m(EAFNOSUPPORT);
        assert!(e.to_string().contains("no SocketCAN support"), "{e}");
        assert!(matches!(m(1), BusError::Io { .. }));
        assert!(m(ENOBUFS).to_string().starts_with("can0:"));
    }

    #[test]
    fn frames_convert_both_ways() {
        let frames = [
            Frame::extended(0x0205_1841, &[0, 1, 2, 3, 4, 5, 6, 7]).unwrap(),
            Frame::extended(0x5, &[]).unwrap(),
            Frame::standard(0x7FF, &[9]).unwrap(),
            Frame::remote(0x0205_2601, 8).unwrap(),
            Frame::build(0x123, false, true, 3, &[]).unwrap(),
        ];
        for f in frames {
            let c = to_socketcan(&f);
            assert_eq!(c.is_extended(), f.is_extended(), "{f}");
            assert_eq!(from_socketcan(&c).unwrap(), f);
        }
        // An extended ID below 0x800 stays extended (FRC broadcast IDs are small).
        assert!(to_socketcan(&Frame::extended(0x40, &[]).unwrap()).is_extended());
        // socketcan prints candump notation too; ours agrees.
        let f = Frame::extended(0x0205_1841, &[0xAB]).unwrap();
        assert_eq!(format!("{:X}", to_socketcan(&f)), f.to_string());
    }

    #[test]
    fn error_frames_decode_to_our_error_frame() {
        let e = CanErrorFrame::new_error(0x40, &[0; 8]).unwrap();
        let got = from_socketcan(&CanFrame::Error(e)).unwrap_err();
        assert!(got.is_bus_off());
    }

    #[test]
    fn interface_info_reads_sysfs_and_hints_at_a_short_queue() {
        match InterfaceInfo::read("lo") {
            Ok(info) => {
                assert!(!info.is_can, "lo is not CAN");
                let want: u32 = fs::read_to_string("/sys/class/net/lo/tx_queue_len")
                    .unwrap()
                    .trim()
                    .parse()
                    .unwrap();
                assert_eq!(info.tx_queue_len, want);
            }
            Err(e) => eprintln!("SKIPPED the lo part: no /sys/class/net/lo here ({e})"),
        }
        assert_eq!(
            InterfaceInfo::read("nosuchcan9").unwrap_err().kind(),
            io::ErrorKind::NotFound
        );
        let short = InterfaceInfo {
            tx_queue_len: 10,
            ..InterfaceInfo::default()
        };
        assert!(
            short
                .queue_full_hint("can0")
                .contains("txqueuelen is only 10")
        );
        let long = InterfaceInfo {
            tx_queue_len: 1000,
            ..InterfaceInfo::default()
        };
        assert!(!long.queue_full_hint("can0").contains("txqueuelen"));
    }

    #[test]
    fn bad_names_are_refused_before_touching_the_system() {
        for name in ["", "../etc", "a/b", "can 0", "sixteen_chars_xx"] {
            let e = SocketCanBus::open(name).unwrap_err();
            assert!(
                e.to_string().contains("not a valid interface name"),
                "{name}: {e}"
            );
        }
    }
}
