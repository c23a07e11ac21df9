//! The checks, one function each, over the recorded [`Inputs`]; [`diagnose`] runs them all.

use super::port;
use super::{
    BUS_LOAD_WARN, Check, Counters, ERROR_WARNING_LEVEL, Fix, FixAction, Inputs, ProfileStatus,
    RECOMMENDED_TXQUEUELEN, RESTART_MS, Report, SCHEMA, Status, TxQueueNeed, tx_queue_need,
};
use crate::can::load::FRC_BITRATE;
use crate::can::netlink::{CanState, LinkDescription};
use crate::profile;

/// The checks of a CAN interface's own settings and counters, in order (skipped together when
/// there is no CAN interface to check).
pub const INTERFACE_CHECKS: [&str; 8] = [
    "up",
    "bitrate",
    "restart_ms",
    "txqueuelen",
    "controller_state",
    "controller_mode",
    "bus_errors",
    "rx_overruns",
];

/// Runs every check over `inp`.
#[must_use]
pub fn diagnose(inp: &Inputs) -> Report {
    let link = inp.link();
    let need = tx_queue_need(&inp.profile);
    let bitrate = inp.profile.bitrate_bps.unwrap_or(FRC_BITRATE);
    let mut checks = vec![interface(inp, link)];
    match link.filter(|l| l.is_can()) {
        Some(l) => {
            checks.push(up(l, bitrate));
            checks.push(bit_rate(l, bitrate));
            checks.push(restart_ms(l, bitrate));
            checks.push(txqueuelen(l, &need));
            checks.push(controller_state(l));
            checks.push(controller_mode(l));
            checks.push(bus_errors(inp, l));
            checks.push(rx_overruns(inp, l));
        }
        None => {
            for name in INTERFACE_CHECKS {
                checks.push(Check::new(name, Status::Skip, "no CAN interface to check"));
            }
        }
    }
    checks.push(traffic(inp, link));
    checks.push(roborio(inp));
    checks.push(phoenix(inp));
    checks.push(gyro_port(inp));
    checks.push(profile_check(inp));
    Report {
        schema: SCHEMA,
        interface: inp.iface.clone(),
        link: link.cloned(),
        txqueuelen: need,
        listen: inp.listen.clone(),
        checks,
    }
}

fn vcan_commands(name: &str) -> Vec<String> {
    vec![
        "sudo modprobe vcan".into(),
        format!("sudo ip link add dev {name} type vcan"),
        format!("sudo ip link set {name} txqueuelen {RECOMMENDED_TXQUEUELEN} up"),
    ]
}

fn configure_commands(iface: &str, up: bool, bitrate: u32, restart: u32) -> Vec<String> {
    let mut v = Vec::new();
    if up {
        v.push(format!("sudo ip link set {iface} down"));
    }
    v.push(format!(
        "sudo ip link set {iface} type can bitrate {bitrate} restart-ms {restart}"
    ));
    v.push(format!("sudo ip link set {iface} up"));
    v
}

/// How to get a CAN interface on a machine that has none.
const NO_ADAPTER: &str = "plug in the USB-CAN adapter and check the kernel saw it (`lsusb`, `sudo \
     dmesg | tail`): a candleLight/CANable adapter appears as can0 (driver gs_usb), a PEAK \
     PCAN-USB through peak_usb; a CANable with slcan firmware needs `sudo slcand -o -s8 -c \
     /dev/ttyACM0 can0` (s8 = 1 Mbit/s)";

/// `c` (the asked-for interface is unusable) with where to look instead: the CAN interfaces
/// there are (`pick` first, else the first), or how to get one.
fn elsewhere(
    c: Check,
    cans: &[&LinkDescription],
    pick: Option<&LinkDescription>,
    prefix: &str,
) -> Check {
    if cans.is_empty() {
        return c
            .detail(format!(
                "{prefix}this machine has no CAN interface: {NO_ADAPTER}"
            ))
            .fix(Fix::by_hand(vec![
                "lsusb".into(),
                "sudo dmesg | tail -n 20".into(),
            ]));
    }
    let list = cans
        .iter()
        .map(|l| {
            format!(
                "{} ({}, {})",
                l.name,
                l.describe_kind(),
                if l.up { "up" } else { "down" }
            )
        })
        .collect::<Vec<_>>()
        .join(", ");
    let pick = pick.unwrap_or(cans[0]);
    c.detail(format!("{prefix}CAN interfaces here: {list}"))
        .fix(Fix::by_hand(vec![format!(
            "swerve doctor -i {}",
            pick.name
        )]))
}

fn interface(inp: &Inputs, link: Option<&LinkDescription>) -> Check {
    let name = inp.iface.as_str();
    let cans: Vec<&LinkDescription> = inp
        .links
        .iter()
        .filter(|l| l.is_can() && l.name != name)
        .collect();
    let near = inp
        .links
        .iter()
        .filter(|l| l.name != name)
        .min_by_key(|l| profile::diag::edit_distance(&l.name, name))
        .filter(|l| profile::diag::edit_distance(&l.name, name) <= 2);
    let Some(l) = link else {
        let c = Check::new(
            "interface",
            Status::Fail,
            format!("{name}: no such interface"),
        );
        if name.starts_with("vcan") {
            return c
                .detail(format!(
                    "{name} would be a virtual CAN bus (for the simulator): create it"
                ))
                .fix(Fix::auto(FixAction::CreateVcan, vcan_commands(name)));
        }
        let near = near.filter(|n| n.is_can());
        let guess = near.map(|n| format!("did you mean {}? ", n.name));
        return elsewhere(c, &cans, near, guess.as_deref().unwrap_or(""));
    };
    if !l.is_can() {
        let c = Check::new(
            "interface",
            Status::Fail,
            format!("{name}: not a CAN interface (it is {})", l.describe_kind()),
        );
        return elsewhere(c, &cans, None, "");
    }
    let kind = l.describe_kind();
    if l.is_canivore() {
        let sparks = inp.profile.spark_controllers.unwrap_or(8);
        if sparks > 0 {
            return Check::new(
                "interface",
                Status::Fail,
                format!("{name}: {kind}, which cannot reach REV SPARKs"),
            )
            .detail(
                "on Linux a CANivore runs CAN FD only (CTRE: \"Custom bit rates and CAN 2.0 are \
                 not supported at this time\"), and REV SPARKs speak classic CAN 2.0 at 1 Mbit/s: \
                 put the SPARKs' bus on a CAN 2.0 adapter (candleLight/CANable, PCAN-USB)",
            );
        }
        return Check::new("interface", Status::Pass, format!("{name}: {kind}"));
    }
    let mut c = Check::new("interface", Status::Pass, format!("{name}: {kind}"));
    if l.is_virtual_can() {
        c = c.detail(format!(
            "a virtual bus: no robot behind it; the simulated robot plays on it with `swerve sim \
             -i {name}`"
        ));
    }
    c
}

/// A real CAN controller (not virtual, not a CANivore, which ignores SocketCAN's settings).
fn is_adapter(l: &LinkDescription) -> bool {
    l.kind.as_deref() == Some("can") && !l.is_canivore()
}

fn up(l: &LinkDescription, bitrate: u32) -> Check {
    let name = &l.name;
    if l.up {
        return Check::new("up", Status::Pass, format!("{name} is up"));
    }
    let c = Check::new("up", Status::Fail, format!("{name} is down"));
    let configured = l.can.and_then(|c| c.bitrate) == Some(bitrate)
        && l.can.and_then(|c| c.restart_ms).unwrap_or(0) > 0;
    if is_adapter(l) && !configured {
        let restart = l
            .can
            .and_then(|c| c.restart_ms)
            .filter(|&r| r > 0)
            .unwrap_or(RESTART_MS);
        return c
            .detail("a CAN adapter needs its bit rate before it can come up")
            .fix(Fix::auto(
                FixAction::ConfigureCan {
                    bitrate,
                    restart_ms: restart,
                },
                configure_commands(name, false, bitrate, restart),
            ));
    }
    c.fix(Fix::auto(
        FixAction::BringUp,
        vec![format!("sudo ip link set {name} up")],
    ))
}

fn mbit(b: u32) -> String {
    if b.is_multiple_of(1_000_000) {
        format!("{} Mbit/s", b / 1_000_000)
    } else {
        format!("{} kbit/s", f64::from(b) / 1000.0)
    }
}

fn bit_rate(l: &LinkDescription, want: u32) -> Check {
    let name = &l.name;
    if l.is_virtual_can() {
        return Check::new(
            "bitrate",
            Status::Skip,
            format!("{name} is virtual: no bit rate"),
        );
    }
    if l.is_canivore() {
        return Check::new(
            "bitrate",
            Status::Skip,
            "a CANivore ignores SocketCAN's bit rate (CTRE: \"the parameters passed into SocketCAN \
             are not applied by the firmware\")",
        );
    }
    let restart = l
        .can
        .and_then(|c| c.restart_ms)
        .filter(|&r| r > 0)
        .unwrap_or(RESTART_MS);
    let fix = Fix::auto(
        FixAction::ConfigureCan {
            bitrate: want,
            restart_ms: restart,
        },
        configure_commands(name, l.up, want, restart),
    );
    match l.can.and_then(|c| c.bitrate) {
        Some(b) if b == want => {
            let sp = l
                .can
                .and_then(|c| c.sample_point)
                .map(|s| format!(", sample point {:.1} %", s * 100.0))
                .unwrap_or_default();
            Check::new("bitrate", Status::Pass, format!("{}{sp}", mbit(b)))
        }
        Some(b) => Check::new(
            "bitrate",
            Status::Fail,
            format!("{}, but the robot's bus runs at {}", mbit(b), mbit(want)),
        )
        .detail("at the wrong bit rate nothing on the bus is understood, and error frames follow")
        .fix(fix),
        None => Check::new(
            "bitrate",
            Status::Fail,
            format!(
                "{name} has no bit rate set (the FRC bus runs at {})",
                mbit(want)
            ),
        )
        .fix(fix),
    }
}

fn restart_ms(l: &LinkDescription, bitrate: u32) -> Check {
    let name = &l.name;
    if !is_adapter(l) {
        return Check::new(
            "restart_ms",
            Status::Skip,
            format!("{name} is not a CAN controller SocketCAN configures"),
        );
    }
    match l.can.and_then(|c| c.restart_ms) {
        Some(r) if r > 0 => Check::new(
            "restart_ms",
            Status::Pass,
            format!("restart-ms {r}: a bus-off controller restarts itself"),
        ),
        r => {
            // The profile's bit rate, as the bit-rate check's fix sets it: the two fixes are one.
            Check::new(
                "restart_ms",
                Status::Warn,
                format!(
                    "restart-ms {}: after one bus-off {name} stays off",
                    r.map_or_else(|| "not reported".into(), |r| r.to_string())
                ),
            )
            .detail(format!(
                "with restart-ms 0 a bus-off (a wiring fault, a short) needs `sudo ip link set \
                 {name} type can restart` or a replug; {RESTART_MS} ms restarts it by itself"
            ))
            .fix(Fix::auto(
                FixAction::ConfigureCan {
                    bitrate,
                    restart_ms: RESTART_MS,
                },
                configure_commands(name, l.up, bitrate, RESTART_MS),
            ))
        }
    }
}

fn txqueuelen(l: &LinkDescription, need: &TxQueueNeed) -> Check {
    let name = &l.name;
    let q = l.txqueuelen.unwrap_or(0);
    if q >= need.needed {
        return Check::new(
            "txqueuelen",
            Status::Pass,
            format!("txqueuelen {q} (needs ≥ {})", need.needed),
        )
        .detail(need.derivation.clone());
    }
    let mut detail = format!(
        "a full queue refuses frames (ENOBUFS) and the loops skip their heartbeat; {}",
        need.derivation
    );
    if l.is_virtual_can() {
        detail.push_str(
            ". (A vcan without a qdisc never queues, but a rehearsal should match the robot's \
             setup.)",
        );
    }
    Check::new(
        "txqueuelen",
        Status::Warn,
        format!("txqueuelen {q}, needs ≥ {}", need.needed),
    )
    .detail(detail)
    .fix(Fix::auto(
        FixAction::SetTxqueuelen {
            len: need.recommended,
        },
        vec![format!(
            "sudo ip link set {name} txqueuelen {}",
            need.recommended
        )],
    ))
}

fn controller_state(l: &LinkDescription) -> Check {
    let name = &l.name;
    if l.is_virtual_can() {
        return Check::new(
            "controller_state",
            Status::Skip,
            format!("{name} is virtual: no controller"),
        );
    }
    if !l.up {
        return Check::new(
            "controller_state",
            Status::Skip,
            format!("{name} is down: its controller is stopped"),
        );
    }
    let restart_ms = l.can.and_then(|c| c.restart_ms).unwrap_or(0);
    let counters = match l.can.and_then(|c| c.tx_errors.zip(c.rx_errors)) {
        Some((t, r)) => format!(" (error counters TX {t}, RX {r})"),
        None => String::new(),
    };
    let causes = "frames are failing: check the wiring (CAN-H and CAN-L not swapped, no loose \
                  connector), the termination (about 60 Ω across CAN-H and CAN-L with the robot \
                  off), that every device runs at the same bit rate, and that something on the \
                  bus is powered to acknowledge frames";
    match l.can.and_then(|c| c.state) {
        None => Check::new(
            "controller_state",
            Status::Skip,
            "the driver reports no controller state",
        ),
        Some(CanState::ErrorActive) => Check::new(
            "controller_state",
            Status::Pass,
            format!("ERROR-ACTIVE{counters}"),
        ),
        Some(s @ (CanState::ErrorWarning | CanState::Sleeping | CanState::Unknown)) => {
            Check::new("controller_state", Status::Warn, format!("{s}{counters}")).detail(causes)
        }
        Some(CanState::ErrorPassive) => Check::new(
            "controller_state",
            Status::Fail,
            format!("ERROR-PASSIVE{counters}: one step from bus-off"),
        )
        .detail(causes),
        Some(CanState::BusOff) if restart_ms == 0 => Check::new(
            "controller_state",
            Status::Fail,
            format!("BUS-OFF{counters}: the controller has stopped sending and stays off"),
        )
        .detail(format!("restart it, then find the cause: {causes}"))
        .fix(Fix::auto(
            FixAction::RestartCan,
            vec![format!("sudo ip link set {name} type can restart")],
        )),
        Some(CanState::BusOff) => Check::new(
            "controller_state",
            Status::Fail,
            format!("BUS-OFF{counters}: it restarts itself after {restart_ms} ms"),
        )
        .detail(causes),
        Some(CanState::Stopped) => Check::new(
            "controller_state",
            Status::Fail,
            "STOPPED although the interface is up",
        )
        .fix(Fix::by_hand(vec![
            format!("sudo ip link set {name} down"),
            format!("sudo ip link set {name} up"),
        ])),
    }
}

fn controller_mode(l: &LinkDescription) -> Check {
    let name = &l.name;
    let Some(m) = l.can.and_then(|c| c.ctrlmode).filter(|_| is_adapter(l)) else {
        return Check::new(
            "controller_mode",
            Status::Skip,
            format!("{name} reports no controller modes"),
        );
    };
    let off = |mode: &str| {
        Fix::by_hand(vec![
            format!("sudo ip link set {name} down"),
            format!("sudo ip link set {name} type can {mode} off"),
            format!("sudo ip link set {name} up"),
        ])
    };
    if m.listen_only {
        return Check::new(
            "controller_mode",
            Status::Fail,
            "listen-only: the adapter never sends a frame, not even an ACK",
        )
        .fix(off("listen-only"));
    }
    if m.loopback {
        return Check::new(
            "controller_mode",
            Status::Fail,
            "loopback: frames go back to this laptop, never onto the wire",
        )
        .fix(off("loopback"));
    }
    if m.presume_ack {
        return Check::new(
            "controller_mode",
            Status::Warn,
            "presume-ack: a frame nobody acknowledged counts as sent, which hides an unpowered \
             or unwired bus",
        )
        .fix(off("presume-ack"));
    }
    if m.one_shot {
        return Check::new(
            "controller_mode",
            Status::Warn,
            "one-shot: a frame that loses arbitration or meets an error is not retried",
        )
        .fix(off("one-shot"));
    }
    Check::new(
        "controller_mode",
        Status::Pass,
        "normal (sends, acknowledges, retries)",
    )
}

/// The latest counters of `l`: after the listen when it ran, else before.
fn latest(inp: &Inputs, l: &LinkDescription) -> Counters {
    let before = Counters::of(l, inp.now_unix_s);
    inp.after_listen
        .as_ref()
        .map(|a| Counters::of(a, inp.now_unix_s))
        .filter(|a| a.minus(&before).is_some())
        .unwrap_or(before)
}

/// What changed since the previous run (or since the interface came up), and that in words.
fn basis(inp: &Inputs, now: &Counters) -> (Counters, String) {
    match inp
        .previous
        .as_ref()
        .and_then(|p| now.minus(p).map(|d| (d, p)))
    {
        Some((d, p)) => (
            d,
            format!("since the last check {}", ago(inp.now_unix_s, p.at_unix_s)),
        ),
        None => (*now, format!("since {} came up", inp.iface)),
    }
}

fn ago(now: u64, then: u64) -> String {
    let s = now.saturating_sub(then);
    match s {
        0..=89 => format!("{s} s ago"),
        90..=5399 => format!("{} min ago", (s + 30) / 60),
        5400..=172_799 => format!("{} h ago", (s + 1800) / 3600),
        _ => format!("{} days ago", (s + 43_200) / 86_400),
    }
}

/// What changed while listening.
fn during_listen(inp: &Inputs, l: &LinkDescription) -> Option<Counters> {
    latest(inp, l).minus(&Counters::of(l, inp.now_unix_s))
}

fn bus_errors(inp: &Inputs, l: &LinkDescription) -> Check {
    if l.is_virtual_can() {
        return Check::new(
            "bus_errors",
            Status::Skip,
            format!("{} is virtual: no bus errors", l.name),
        );
    }
    let (d, when) = basis(inp, &latest(inp, l));
    let listen = during_listen(inp, l);
    let c = l.can.unwrap_or_default();
    let (tx, rx) = (c.tx_errors.unwrap_or(0), c.rx_errors.unwrap_or(0));
    let mut found = Vec::new();
    let plural = |n: u64, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    if d.bus_off > 0 {
        found.push(plural(u64::from(d.bus_off), "bus-off", "bus-offs"));
    }
    if d.error_passive > 0 {
        found.push(plural(
            u64::from(d.error_passive),
            "time error-passive",
            "times error-passive",
        ));
    }
    if d.bus_error > 0 {
        found.push(plural(u64::from(d.bus_error), "bus error", "bus errors"));
    }
    let counters = match c.tx_errors.zip(c.rx_errors) {
        Some(_) => format!("; error counters TX {tx}, RX {rx}"),
        None => String::new(),
    };
    let in_listen = listen
        .filter(|x| x.bus_error > 0 || x.bus_off > 0)
        .map(|x| format!(", {} during the listen", x.bus_error + x.bus_off))
        .unwrap_or_default();
    if found.is_empty()
        && in_listen.is_empty()
        && tx < ERROR_WARNING_LEVEL
        && rx < ERROR_WARNING_LEVEL
    {
        return Check::new(
            "bus_errors",
            Status::Pass,
            format!("no bus errors {when}{counters}"),
        );
    }
    let what = if found.is_empty() {
        "error counters high".to_string()
    } else {
        format!("{} {when}", found.join(", "))
    };
    Check::new(
        "bus_errors",
        Status::Warn,
        format!("{what}{in_listen}{counters}"),
    )
    .detail(
        "check the wiring (CAN-H/CAN-L swapped, a loose connector), the termination (about 60 Ω \
         across CAN-H and CAN-L with the robot off), and that every device runs at 1 Mbit/s; run \
         `swerve doctor` again afterwards: it reports only what is new",
    )
}

fn rx_overruns(inp: &Inputs, l: &LinkDescription) -> Check {
    if l.is_virtual_can() {
        return Check::new(
            "rx_overruns",
            Status::Skip,
            format!("{} is virtual: it cannot overrun", l.name),
        );
    }
    let (d, when) = basis(inp, &latest(inp, l));
    let listen = during_listen(inp, l).map_or(0, |x| x.overruns());
    let n = d.overruns();
    if n == 0 && listen == 0 {
        return Check::new(
            "rx_overruns",
            Status::Pass,
            format!("no RX overruns {when}"),
        );
    }
    let during = if listen > 0 {
        format!(" ({listen} during the listen)")
    } else {
        String::new()
    };
    Check::new(
        "rx_overruns",
        Status::Warn,
        format!("{n} frames lost to RX overruns {when}{during}"),
    )
    .detail(
        "the adapter's receive buffer overflowed before the laptop read it: plug the adapter \
         into the laptop directly (not a hub or a dock), keep the laptop on mains power, and \
         close other programs reading the bus",
    )
}

fn traffic(inp: &Inputs, link: Option<&LinkDescription>) -> Check {
    let Some(h) = &inp.listen else {
        return match &inp.listen_error {
            Some(e) => Check::new("traffic", Status::Fail, format!("could not listen: {e}")),
            None => Check::new(
                "traffic",
                Status::Skip,
                match link {
                    None => "not listened: no such interface".to_string(),
                    Some(l) if !l.is_can() => format!("not listened: {} is not CAN", l.name),
                    Some(l) => format!("not listened: {} is down", l.name),
                },
            ),
        };
    };
    let name = &inp.iface;
    if h.frames == 0 {
        let mut c = Check::new(
            "traffic",
            Status::Warn,
            format!("no frames on {name} in {:.1} s", h.seconds),
        );
        if link.is_some_and(LinkDescription::is_virtual_can) {
            let profile = inp
                .profile
                .path
                .as_deref()
                .filter(|_| inp.profile.status == ProfileStatus::Loaded)
                .map(|p| format!(" --profile {p}"))
                .unwrap_or_default();
            c = c
                .detail("nothing plays on this virtual bus yet: start the simulated robot")
                .fix(Fix::by_hand(vec![format!("swerve sim -i {name}{profile}")]));
        } else {
            c = c.detail(
                "is the robot powered (main breaker on), the adapter wired to the robot's CAN \
                 bus, and the bit rate right? Devices send status frames whenever they are \
                 powered, so a live bus is never silent",
            );
        }
        return c;
    }
    let devices = h.sparks.len() + h.others.len() + usize::from(h.roborio);
    // "8 SPARKs, 4 CTRE CANcoders": devices by kind (the name before " #id").
    let mut kinds: Vec<(String, usize)> = Vec::new();
    if !h.sparks.is_empty() {
        kinds.push(("SPARK".into(), h.sparks.len()));
    }
    for o in &h.others {
        let k = o.split(" #").next().unwrap_or(o).to_string();
        match kinds.iter_mut().find(|(n, _)| *n == k) {
            Some((_, c)) => *c += 1,
            None => kinds.push((k, 1)),
        }
    }
    let kinds = kinds
        .iter()
        .map(|(k, n)| format!("{n} {k}{}", if *n == 1 { "" } else { "s" }))
        .collect::<Vec<_>>()
        .join(", ");
    let summary = format!(
        "{} frames in {:.1} s from {devices} device{}{}, bus load {:.0} %",
        h.frames,
        h.seconds,
        if devices == 1 { "" } else { "s" },
        if kinds.is_empty() {
            String::new()
        } else {
            format!(" ({kinds})")
        },
        h.bus_load * 100.0
    );
    if h.bus_load > BUS_LOAD_WARN {
        return Check::new("traffic", Status::Warn, summary).detail(format!(
            "above {:.0} % (worst-case bit stuffing) frames wait for the bus: slow down status \
             frames the robot does not need",
            BUS_LOAD_WARN * 100.0
        ));
    }
    Check::new("traffic", Status::Pass, summary)
}

fn roborio(inp: &Inputs) -> Check {
    match &inp.listen {
        None => Check::new("roborio", Status::Skip, "not listened"),
        Some(h) if h.roborio => Check::new(
            "roborio",
            Status::Fail,
            "a roboRIO heartbeat (0x01011840) is on the bus",
        )
        .detail(
            "SPARKs that have seen a roboRIO since power-up ignore this tool's heartbeat, and \
             nothing is armed while one is heard: unplug the roboRIO from the CAN bus (or power \
             it off), then power-cycle the robot (main breaker) so the SPARKs forget it",
        ),
        Some(_) => Check::new("roborio", Status::Pass, "no roboRIO heartbeat heard"),
    }
}

fn phoenix(inp: &Inputs) -> Check {
    if inp.profile.status != ProfileStatus::Loaded {
        return Check::new(
            "phoenix_runtime",
            Status::Skip,
            "no profile to say whether it is needed",
        );
    }
    let Some(r) = &inp.phoenix else {
        return Check::new(
            "phoenix_runtime",
            Status::Skip,
            "not needed: the profile has no CTRE device",
        );
    };
    let devices = inp.profile.ctre_devices.join(", ");
    match &r.library {
        Some(lib) => Check::new(
            "phoenix_runtime",
            Status::Pass,
            format!(
                "CTRE Phoenix 6 {}at {lib}{}",
                r.version
                    .as_deref()
                    .map(|v| format!("{v} "))
                    .unwrap_or_default(),
                r.source
                    .as_deref()
                    .map(|s| format!(" ({s})"))
                    .unwrap_or_default()
            ),
        ),
        None => Check::new(
            "phoenix_runtime",
            Status::Fail,
            format!(
                "CTRE's Phoenix 6 runtime not found, needed by the profile's {} CTRE device{}",
                inp.profile.ctre_devices.len(),
                if inp.profile.ctre_devices.len() == 1 {
                    ""
                } else {
                    "s"
                }
            ),
        )
        .detail(format!(
            "{}\nneeded for {devices}",
            r.error.as_deref().unwrap_or("not found")
        ))
        .fix(Fix::by_hand(vec!["python3 -m pip install phoenix6".into()])),
    }
}

fn gyro_port(inp: &Inputs) -> Check {
    if inp.profile.status != ProfileStatus::Loaded {
        return Check::new("gyro_port", Status::Skip, "no profile to name the gyro");
    }
    if !inp.profile.navx {
        return Check::new("gyro_port", Status::Skip, "no navX in the profile");
    }
    let Some(p) = &inp.gyro_port else {
        return Check::new(
            "gyro_port",
            Status::Skip,
            "the profile names a navX but no serial port for it, and none was found by its USB \
             IDs (set `[gyro] port` in the profile, or pass --gyro-port PATH, e.g. /dev/ttyACM0)",
        );
    };
    port_check(p)
}

/// The navX's port, once there is one to look at.
fn port_check(p: &port::PortStatus) -> Check {
    let path = &p.path;
    if !p.exists {
        return missing_port(p);
    }
    if !p.char_device {
        return Check::new(
            "gyro_port",
            Status::Fail,
            format!("{path} is not a serial device"),
        );
    }
    if !(p.readable && p.writable) {
        return forbidden_port(p);
    }
    if !p.holders.is_empty() {
        return held_port(p);
    }
    let mut c = Check::new(
        "gyro_port",
        Status::Pass,
        format!(
            "{path}{}: readable and writable, not held by another process",
            p.resolved
                .as_deref()
                .map(|r| format!(" → {r}"))
                .unwrap_or_default()
        ),
    );
    if p.unreadable_processes > 0 {
        c = c.detail(format!(
            "{} processes of other users could not be looked into (run as root to see them all)",
            p.unreadable_processes
        ));
        if p.modem_manager {
            c.status = Status::Warn;
            c.summary
                .push_str("; ModemManager is running and may grab it");
            c = c.fix(Fix::by_hand(mm_commands(p)));
        }
    }
    c
}

fn missing_port(p: &port::PortStatus) -> Check {
    let c = Check::new(
        "gyro_port",
        Status::Fail,
        format!("{} does not exist", p.path),
    );
    if p.navx_candidates.is_empty() {
        c.detail(
            "plug the navX's USB cable into the laptop; it appears as /dev/ttyACM*, and under a \
             stable name in /dev/serial/by-id/",
        )
        .fix(Fix::by_hand(vec!["ls -l /dev/serial/by-id/".into()]))
    } else {
        c.detail(format!(
            "a navX is plugged in at {}: use that path",
            p.navx_candidates.join(", ")
        ))
    }
}

fn forbidden_port(p: &port::PortStatus) -> Check {
    let group = p.group.as_deref().unwrap_or("dialout");
    let who = p.user.as_deref().unwrap_or("$USER");
    let c = Check::new(
        "gyro_port",
        Status::Fail,
        format!(
            "{}: this user may not {} it (group {group}, mode {:o})",
            p.path,
            match (p.readable, p.writable) {
                (false, false) => "read or write",
                (true, false) => "write",
                _ => "read",
            },
            p.mode.unwrap_or(0)
        ),
    );
    if p.user_listed_in_group && !p.process_in_group {
        return c
            .detail(format!(
                "{who} is in {group}, but this login started before that: log out and in again \
                 (or start a shell in the group)"
            ))
            .fix(Fix::by_hand(vec![format!("newgrp {group}")]));
    }
    c.detail(format!(
        "add {who} to the {group} group, then log out and in again"
    ))
    .fix(Fix::by_hand(vec![format!(
        "sudo usermod -aG {group} {who}"
    )]))
}

fn held_port(p: &port::PortStatus) -> Check {
    let held = p
        .holders
        .iter()
        .map(|h| format!("{} (pid {})", h.name, h.pid))
        .collect::<Vec<_>>()
        .join(", ");
    let c = Check::new(
        "gyro_port",
        Status::Fail,
        format!("{} is held by {held}", p.path),
    );
    if p.holders.iter().any(|h| h.name == "ModemManager") {
        c.detail(
            "ModemManager probes new USB serial ports that look like modems, as the navX's does: \
             stop it now, and tell it to leave this device alone for good",
        )
        .fix(Fix::by_hand(mm_commands(p)))
    } else {
        c.detail("another program has the port open: close it (only one reader at a time)")
    }
}

fn mm_commands(p: &port::PortStatus) -> Vec<String> {
    let mut v = vec!["sudo systemctl stop ModemManager".to_string()];
    if let Some((vid, pid)) = p.usb_id.as_deref().and_then(|u| u.split_once(':')) {
        v.push(format!(
            "echo 'ATTRS{{idVendor}}==\"{vid}\", ATTRS{{idProduct}}==\"{pid}\", \
             ENV{{ID_MM_DEVICE_IGNORE}}=\"1\"' | sudo tee /etc/udev/rules.d/99-swerve-navx.rules"
        ));
        v.push("sudo udevadm control --reload-rules".into());
    }
    v
}

fn profile_check(inp: &Inputs) -> Check {
    let p = &inp.profile;
    let path = p.path.as_deref().unwrap_or("swerve.toml");
    match p.status {
        ProfileStatus::NotFound => Check::new(
            "profile",
            Status::Fail,
            format!("no robot profile ({path} does not exist)"),
        )
        .detail(
            "pass --profile PATH (or set SWERVE_PROFILE), or start one from a shipped example \
             (`swerve profile new --help` lists them)",
        )
        .fix(Fix::by_hand(vec![format!(
            "swerve profile new --from a05annex-mk4 {path}"
        )])),
        ProfileStatus::Invalid => Check::new(
            "profile",
            Status::Fail,
            format!(
                "{path} is not a usable profile: {}",
                p.problems.first().map_or("", String::as_str)
            ),
        )
        .detail(p.problems.join("\n"))
        .fix(Fix::by_hand(vec![format!("swerve profile check {path}")])),
        ProfileStatus::Loaded if !p.uncalibrated.is_empty() => Check::new(
            "profile",
            Status::Fail,
            format!("uncalibrated: {}", p.uncalibrated.join(", ")),
        )
        .detail(
            "nothing drives with an uncalibrated module: face every wheel forward (bevel gears \
             to the robot's left) and record the offsets",
        )
        .fix(Fix::by_hand(vec![format!(
            "swerve offsets --profile {path} --write"
        )])),
        ProfileStatus::Loaded if !p.problems.is_empty() => Check::new(
            "profile",
            Status::Warn,
            format!(
                "{path}: {} warning{}: {}",
                p.problems.len(),
                if p.problems.len() == 1 { "" } else { "s" },
                p.problems[0]
            ),
        )
        .detail(p.problems.join("\n"))
        .fix(Fix::by_hand(vec![format!("swerve profile check {path}")])),
        ProfileStatus::Loaded => Check::new(
            "profile",
            Status::Pass,
            format!(
                "{path}: {}, every corner calibrated",
                p.robot.as_deref().unwrap_or("robot")
            ),
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ages_read_like_people_say_them() {
        assert_eq!(ago(100, 40), "60 s ago");
        assert_eq!(ago(1000, 100), "15 min ago");
        assert_eq!(ago(100_000, 100), "28 h ago");
        assert_eq!(ago(1_000_000, 0), "12 days ago");
    }
}
