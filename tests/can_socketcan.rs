//! The `SocketCAN` bus against the kernel.
//!
//! The first tests run on any Linux machine (they only need `/sys/class/net`). The rest need a
//! virtual CAN interface, which this project's development kernel and CI lack, so they are
//! `#[ignore]`d; the VM suite runs them with
//!
//! ```sh
//! sudo modprobe vcan && sudo ip link add dev vcan0 type vcan && sudo ip link set vcan0 up
//! SWERVE_VCAN=vcan0 cargo test --test can_socketcan -- --ignored
//! ```
//!
//! and, as root, `SWERVE_VCAN_ADMIN=1` adds the tests that create interfaces of their own
//! (`swvtest0`..`swvtest2`), take them down, delete them and give them a queue (`ip`, `tc`).
//! `tests/vcan/run.sh` builds this executable on the host (`cargo test --no-run --test
//! can_socketcan` prints its path) and runs it in its VM, as root, with `--include-ignored`. The
//! vcan tests take a lock, so the parallel runner is fine.

use std::process::Command;
use std::time::Duration;

use swerve_bringup::can::errframe::{BUSOFF, ErrorFrame};
use swerve_bringup::can::{Bus, BusError, Frame, InterfaceInfo, SocketCanBus, SocketCanOptions};

#[test]
fn opening_a_missing_interface_names_it() {
    let e = SocketCanBus::open("nosuchcan9").unwrap_err();
    assert!(matches!(e, BusError::Gone { .. }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.starts_with("nosuchcan9:"), "{msg}");
    assert!(msg.contains("swerve doctor -i nosuchcan9"), "{msg}");
}

#[test]
fn opening_a_non_can_interface_says_so() {
    if std::fs::metadata("/sys/class/net/lo").is_err() {
        eprintln!("SKIPPED: no /sys/class/net/lo on this machine to try a non-CAN interface");
        return;
    }
    let e = SocketCanBus::open("lo").unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("lo: not a CAN interface"), "{msg}");
    assert!(msg.contains("swerve doctor"), "{msg}");
}

/// The vcan tests share one interface, where every socket sees every test's frames: run them
/// one at a time even under the default parallel test runner.
static VCAN_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    VCAN_LOCK
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn vcan() -> String {
    std::env::var("SWERVE_VCAN").unwrap_or_else(|_| "vcan0".to_owned())
}

fn open(opts: SocketCanOptions) -> SocketCanBus {
    let iface = vcan();
    SocketCanBus::open_with(&iface, opts).unwrap_or_else(|e| {
        panic!("this test needs a virtual CAN interface `{iface}` (set SWERVE_VCAN): {e}")
    })
}

/// Discards whatever is queued.
fn drain(bus: &mut SocketCanBus) {
    while let Ok(Some(_)) = bus.recv(Duration::ZERO) {}
}

#[test]
#[ignore = "needs a vcan interface: SWERVE_VCAN=vcan0 cargo test --test can_socketcan -- --ignored"]
fn vcan_frames_reach_every_other_socket_and_not_the_sender() {
    let _serial = serial();
    let mut a = open(SocketCanOptions::default());
    let mut b = open(SocketCanOptions::default());
    drain(&mut b);
    let frames = [
        Frame::extended(0x0205_1841, &[0, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77]).unwrap(),
        Frame::extended(0x40, &[]).unwrap(),
        Frame::standard(0x123, &[1, 2, 3]).unwrap(),
        Frame::remote(0x0205_2601, 8).unwrap(),
    ];
    for f in &frames {
        a.send(f).unwrap();
    }
    for f in &frames {
        assert_eq!(b.recv(Duration::from_secs(1)).unwrap().as_ref(), Some(f));
    }
    assert_eq!(
        a.recv(Duration::from_millis(50)).unwrap(),
        None,
        "loopback of own frames is off by default"
    );
    assert_eq!(a.stats().sent, 4);
    assert_eq!(b.stats().received, 4);
}

#[test]
#[ignore = "needs a vcan interface: SWERVE_VCAN=vcan0 cargo test --test can_socketcan -- --ignored"]
fn vcan_recv_own_msgs_is_opt_in() {
    let _serial = serial();
    let mut a = open(SocketCanOptions {
        recv_own_msgs: true,
        ..SocketCanOptions::default()
    });
    drain(&mut a);
    let mut b = open(SocketCanOptions::default());
    drain(&mut b);
    let f = Frame::extended(0x0205_0081, &[7]).unwrap();
    a.send(&f).unwrap();
    assert_eq!(a.recv(Duration::from_secs(1)).unwrap(), Some(f));
    assert_eq!(a.recv(Duration::from_millis(50)).unwrap(), None, "once");
    // Another socket, without the option, still gets it (and not its own frames).
    assert_eq!(b.recv(Duration::from_secs(1)).unwrap(), Some(f));
    let g = Frame::extended(0x0205_0082, &[8]).unwrap();
    b.send(&g).unwrap();
    assert_eq!(a.recv(Duration::from_secs(1)).unwrap(), Some(g));
    assert_eq!(b.recv(Duration::from_millis(50)).unwrap(), None);
}

#[test]
#[ignore = "needs a vcan interface: SWERVE_VCAN=vcan0 cargo test --test can_socketcan -- --ignored"]
fn vcan_recv_times_out_on_the_monotonic_clock() {
    let _serial = serial();
    let mut a = open(SocketCanOptions::default());
    drain(&mut a);
    let before = a.now();
    assert_eq!(a.recv(Duration::from_millis(30)).unwrap(), None);
    assert!(a.now() >= before + Duration::from_millis(30));
    assert_eq!(a.recv(Duration::ZERO).unwrap(), None);
}

#[test]
#[ignore = "needs a vcan interface: SWERVE_VCAN=vcan0 cargo test --test can_socketcan -- --ignored"]
fn vcan_error_frames_are_opt_in_and_bus_off_is_typed() {
    let _serial = serial();
    let mut injector = open(SocketCanOptions::default());
    let mut watcher = open(SocketCanOptions {
        error_frames: true,
        ..SocketCanOptions::default()
    });
    let mut plain = open(SocketCanOptions::default());
    drain(&mut watcher);
    drain(&mut plain);
    injector
        .send_error_frame(&ErrorFrame::new(BUSOFF, &[0; 8]))
        .unwrap();
    let e = watcher.recv(Duration::from_secs(1)).unwrap_err();
    assert!(matches!(e, BusError::BusOff { .. }), "{e:?}");
    assert_eq!(watcher.stats().error_frames, 1);
    // Data frames still come through as frames on a socket that asked for error frames.
    let f = Frame::extended(0x0205_1841, &[1]).unwrap();
    injector.send(&f).unwrap();
    assert_eq!(watcher.recv(Duration::from_secs(1)).unwrap(), Some(f));
    assert_eq!(plain.recv(Duration::from_secs(1)).unwrap(), Some(f));
    // error.h: CRTL (0x4) with data[1] = 0x20, TX error-passive.
    injector
        .send_error_frame(&ErrorFrame::new(0x4, &[0, 0x20]))
        .unwrap();
    match watcher.recv(Duration::from_secs(1)) {
        Err(BusError::ErrorFrame { detail, .. }) => {
            assert!(detail.contains("TX error-passive"), "{detail}");
        }
        other => panic!("{other:?}"),
    }
    assert_eq!(
        plain.recv(Duration::from_millis(50)).unwrap(),
        None,
        "no error frames unless asked"
    );
}

fn admin() -> bool {
    if std::env::var_os("SWERVE_VCAN_ADMIN").is_some() {
        return true;
    }
    eprintln!("SKIPPED: set SWERVE_VCAN_ADMIN=1 (as root) to create, take down and delete a vcan");
    false
}

fn run(tool: &str, args: &[&str]) -> String {
    let out = Command::new(tool)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run `{tool}` (install iproute2): {e}"));
    assert!(
        out.status.success(),
        "{tool} {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn ip(args: &[&str]) {
    run("ip", args);
}

fn tc(args: &[&str]) -> String {
    run("tc", args)
}

/// A vcan interface of the test's own, deleted again when the test ends (pass or panic).
struct TestIface(&'static str);

impl TestIface {
    /// Creates `name` (deleting a leftover first) with `txqueuelen`, down.
    fn create(name: &'static str, txqueuelen: u32) -> Self {
        let _ = Command::new("ip")
            .args(["link", "del", name])
            .stderr(std::process::Stdio::null())
            .status();
        let qlen = txqueuelen.to_string();
        ip(&[
            "link",
            "add",
            "dev",
            name,
            "txqueuelen",
            &qlen,
            "type",
            "vcan",
        ]);
        Self(name)
    }
}

impl Drop for TestIface {
    fn drop(&mut self) {
        let _ = Command::new("ip")
            .args(["link", "del", self.0])
            .stderr(std::process::Stdio::null())
            .status();
    }
}

/// Frames the kernel's qdisc on `iface` has dropped, from `tc -s qdisc show`.
fn qdisc_dropped(iface: &str) -> u64 {
    let out = tc(&["-s", "qdisc", "show", "dev", iface]);
    let at = out
        .find("dropped ")
        .unwrap_or_else(|| panic!("no 'dropped' in tc's statistics: {out}"));
    out[at + "dropped ".len()..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("unreadable 'dropped' in tc's statistics: {out}"))
}

/// Interface down, deleted and back, on the send side and the receive side. Measured on Linux
/// 6.1: every send to a down interface fails with `ENETDOWN`, but a reader hears of it once (a
/// pending socket error) and then only silence, and a deleted interface unbinds the socket,
/// which reports `ENODEV` once and is silent ever after; `SocketCanBus` keeps both visible.
#[test]
#[ignore = "needs root and the vcan module: SWERVE_VCAN_ADMIN=1 cargo test --test can_socketcan -- --ignored"]
fn vcan_down_and_gone_are_typed_and_reopen_recovers() {
    let _serial = serial();
    if !admin() {
        return;
    }
    let name = "swvtest0";
    let _iface = TestIface::create(name, 10);
    // Down at open: a clear Down error.
    let e = SocketCanBus::open(name).unwrap_err();
    assert!(matches!(e, BusError::Down { .. }), "{e:?}");
    assert!(e.to_string().contains("ip link set swvtest0 up"), "{e}");
    ip(&["link", "set", name, "up"]);
    let mut bus = SocketCanBus::open(name).unwrap();
    let mut watcher = SocketCanBus::open(name).unwrap();
    let f = Frame::extended(1, &[1]).unwrap();
    bus.send(&f).unwrap();
    assert_eq!(watcher.recv(Duration::from_secs(1)).unwrap(), Some(f));

    // Taken down under us: ENETDOWN on every send, and on the reader's every timeout.
    ip(&["link", "set", name, "down"]);
    for _ in 0..2 {
        let down = bus.send(&f).unwrap_err();
        assert!(matches!(down, BusError::Down { .. }), "{down:?}");
    }
    for timeout in [Duration::ZERO, Duration::from_millis(30)] {
        let down = watcher.recv(timeout).unwrap_err();
        assert!(
            matches!(down, BusError::Down { .. }),
            "{timeout:?}: {down:?}"
        );
    }
    assert!(!watcher.interface_info().unwrap().up);

    // Up again: the sockets stayed bound and work without reopening.
    ip(&["link", "set", name, "up"]);
    assert_eq!(watcher.recv(Duration::from_millis(30)).unwrap(), None);
    bus.send(&f).unwrap();
    assert_eq!(watcher.recv(Duration::from_secs(1)).unwrap(), Some(f));

    // Deleted (an unplugged adapter): ENXIO on every send; the reader gets ENODEV, then what
    // had arrived before, then Gone again (not silence) at every timeout.
    let before = Frame::extended(2, &[2]).unwrap();
    bus.send(&before).unwrap();
    ip(&["link", "del", name]);
    for _ in 0..2 {
        let gone = bus.send(&f).unwrap_err();
        assert!(matches!(gone, BusError::Gone { .. }), "{gone:?}");
    }
    let gone = watcher.recv(Duration::from_secs(1)).unwrap_err();
    assert!(matches!(gone, BusError::Gone { .. }), "{gone:?}");
    assert_eq!(watcher.recv(Duration::from_secs(1)).unwrap(), Some(before));
    for timeout in [Duration::ZERO, Duration::from_millis(30)] {
        let gone = watcher.recv(timeout).unwrap_err();
        assert!(matches!(gone, BusError::Gone { .. }), "{gone:?}");
    }
    let e = bus.reopen().unwrap_err();
    assert!(
        matches!(e, BusError::Gone { .. }),
        "reopen while absent: {e:?}"
    );

    // Plugged back in under the same name: the old sockets stay unbound until reopened.
    let _iface = TestIface::create(name, 10);
    ip(&["link", "set", name, "up"]);
    let gone = watcher.recv(Duration::from_millis(30)).unwrap_err();
    assert!(matches!(gone, BusError::Gone { .. }), "{gone:?}");
    bus.reopen().unwrap();
    watcher.reopen().unwrap();
    bus.send(&f).unwrap();
    assert_eq!(watcher.recv(Duration::from_secs(1)).unwrap(), Some(f));
    assert_eq!(watcher.recv(Duration::from_millis(30)).unwrap(), None);
    assert_eq!(
        bus.stats().sent,
        4,
        "the refused sends are not counted as sent"
    );
}

/// `ENOBUFS` is the kernel's answer when the interface's queue (qdisc) is full; the frame is
/// dropped. Measured on Linux 6.1: a vcan has no queue at all (`qdisc noqueue`, `IFF_NO_QUEUE`),
/// so it never returns `ENOBUFS` whatever its `txqueuelen` (a 1-frame txqueuelen took a 1000-frame
/// burst); a real adapter does, because its driver stops the queue while frames go unacknowledged.
/// So the test gives the vcan a queue that holds nothing (`pfifo limit 0`), which refuses every
/// frame through the same qdisc-drop path.
#[test]
#[ignore = "needs root, tc and the vcan module: SWERVE_VCAN_ADMIN=1 cargo test --test can_socketcan -- --ignored"]
fn vcan_enobufs_is_queue_full_counted_and_the_frame_dropped() {
    let _serial = serial();
    if !admin() {
        return;
    }
    let name = "swvtest1";
    let _iface = TestIface::create(name, 1);
    ip(&["link", "set", name, "up"]);
    let mut tx = SocketCanBus::open(name).unwrap();
    let mut rx = SocketCanBus::open(name).unwrap();
    let info = tx.interface_info().unwrap();
    assert!(info.is_can && info.up, "{info:?}");
    assert_eq!(info.tx_queue_len, 1);
    assert!(
        info.queue_full_hint(name)
            .contains("swvtest1's txqueuelen is only 1"),
        "{}",
        info.queue_full_hint(name)
    );

    // No qdisc: txqueuelen 1 bounds nothing.
    assert!(tc(&["qdisc", "show", "dev", name]).contains("noqueue"));
    let f = Frame::extended(0x0205_1841, &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
    for _ in 0..1000 {
        tx.send(&f).unwrap();
    }
    assert_eq!(tx.queue_full_count(), 0);
    let sent_packets = tx.interface_info().unwrap().tx_packets;
    assert_eq!(sent_packets - info.tx_packets, 1000);
    drain(&mut rx);

    // A queue that is always full.
    tc(&[
        "qdisc", "replace", "dev", name, "root", "pfifo", "limit", "0",
    ]);
    for i in 1..=5 {
        let e = tx.send(&f).unwrap_err();
        assert!(matches!(e, BusError::QueueFull { .. }), "{e:?}");
        assert!(e.to_string().contains("ENOBUFS"), "{e}");
        assert_eq!(tx.queue_full_count(), i, "every refusal is counted once");
    }
    assert_eq!(tx.stats().queue_full, 5);
    assert_eq!(
        tx.stats().sent,
        1000,
        "a refused frame is not counted as sent"
    );
    assert_eq!(
        qdisc_dropped(name),
        5,
        "the kernel dropped exactly the refused frames"
    );
    assert_eq!(tx.interface_info().unwrap().tx_packets, sent_packets);
    assert_eq!(
        rx.recv(Duration::from_millis(50)).unwrap(),
        None,
        "a refused frame is dropped, neither delivered nor retried"
    );

    // The queue drains again: the next frame goes, and only it.
    tc(&["qdisc", "del", "dev", name, "root"]);
    let g = Frame::extended(0x0205_1842, &[9]).unwrap();
    tx.send(&g).unwrap();
    assert_eq!(rx.recv(Duration::from_secs(1)).unwrap(), Some(g));
    assert_eq!(rx.recv(Duration::from_millis(50)).unwrap(), None);
    assert_eq!(tx.queue_full_count(), 5);
}

/// A queue of one frame (`pfifo`, whose limit is the txqueuelen) that three senders fill at once,
/// as a 50 Hz loop fills a real adapter's short queue: however many sends the kernel refuses,
/// each refusal is one `QueueFull`, each acceptance one frame on the interface. How many are
/// refused depends on scheduling (measured under qemu TCG with 2 vCPUs: 6% to 13%, e.g. 351 and
/// 447 of 6,000), so only the accounting is asserted.
#[test]
#[ignore = "needs root, tc and the vcan module: SWERVE_VCAN_ADMIN=1 cargo test --test can_socketcan -- --ignored"]
fn vcan_a_one_frame_queue_under_concurrent_senders_counts_every_refusal() {
    const SENDERS: u64 = 3;
    const EACH: u64 = 2000;
    let _serial = serial();
    if !admin() {
        return;
    }
    let name = "swvtest2";
    let _iface = TestIface::create(name, 1);
    ip(&["link", "set", name, "up"]);
    tc(&["qdisc", "replace", "dev", name, "root", "pfifo"]);
    assert!(tc(&["qdisc", "show", "dev", name]).contains("limit 1p"));
    let before = InterfaceInfo::read(name).unwrap().tx_packets;
    let senders: Vec<_> = (0..SENDERS)
        .map(|n| {
            std::thread::spawn(move || {
                let mut bus = SocketCanBus::open(name).unwrap();
                let f = Frame::extended(0x0205_1840 + n as u32, &[n as u8; 8]).unwrap();
                for _ in 0..EACH {
                    match bus.send(&f) {
                        Ok(()) | Err(BusError::QueueFull { .. }) => {}
                        Err(e) => panic!("{e:?}"),
                    }
                }
                bus.stats()
            })
        })
        .collect();
    let (mut sent, mut refused) = (0, 0);
    for s in senders {
        let stats = s.join().unwrap();
        assert_eq!(stats.sent + stats.queue_full, EACH, "{stats:?}");
        sent += stats.sent;
        refused += stats.queue_full;
    }
    println!(
        "measured: {refused} of {} sends refused with ENOBUFS by a 1-frame queue",
        SENDERS * EACH
    );
    assert_eq!(InterfaceInfo::read(name).unwrap().tx_packets - before, sent);
    assert_eq!(qdisc_dropped(name), refused);
}
