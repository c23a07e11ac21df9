//! What the kernel says about the machine's network interfaces, read through rtnetlink, and the
//! CAN interface settings `swerve doctor --fix` can change. No `ip` is run and nothing of its
//! output is parsed: one `RTM_GETLINK` dump (the request `ip -details -statistics link show`
//! makes) is decoded into a plain [`LinkDescription`] per interface.
//!
//! Sources for the layouts (the kernel's UAPI headers, stable ABI):
//! * `linux/if_link.h` — `IFLA_*` attributes, `IFLA_INFO_KIND`/`_DATA`/`_XSTATS` nested in
//!   `IFLA_LINKINFO`, `struct rtnl_link_stats64` in `IFLA_STATS64`;
//! * `linux/can/netlink.h` — `IFLA_CAN_*` inside `IFLA_INFO_DATA` (`struct can_bittiming`,
//!   `enum can_state`, `struct can_ctrlmode`, `struct can_berr_counter`) and
//!   `struct can_device_stats` in `IFLA_INFO_XSTATS`;
//! * `drivers/net/can/dev/netlink.c` (`can_fill_info`, `can_fill_xstats`): the bit timing is
//!   sent only once a bit rate is set, the error counters only when the driver can read them,
//!   and a `vcan` sends no CAN data at all (only its kind).
//!
//! Which adapter sits behind an interface (its driver and USB product) is not in rtnetlink; it is
//! read from sysfs (`/sys/class/net/IFACE/device`).
//!
//! Changing an interface (`RTM_NEWLINK`) needs `CAP_NET_ADMIN`; without it the kernel answers
//! `EPERM`, reported as [`NetlinkError::PermissionDenied`] so callers can print the `sudo` command
//! instead. Reading needs no privilege. Every write is one `RTM_NEWLINK` sent with `neli` (the
//! netlink crate the `socketcan` crate's own netlink support is built on) and its acknowledgement
//! read back, so a refusal keeps the kernel's errno (`EPERM`, `EBUSY`, `EOPNOTSUPP` for a kernel
//! without vcan) where `socketcan`'s setters report only "no ack".

use std::fmt;
use std::io;
use std::path::Path;

use neli::consts::nl::{NlmF, Nlmsg};
use neli::consts::rtnl::{Arphrd, Ifla, IflaInfo, RtAddrFamily, Rtm};
use neli::consts::socket::NlFamily;
use neli::nl::{NlPayload, NlmsghdrBuilder};
use neli::rtnl::{Ifinfomsg, IfinfomsgBuilder, RtattrBuilder};
use neli::socket::synchronous::NlSocketHandle;
use neli::types::{Buffer, RtBuffer};
use neli::utils::Groups;
use serde::{Deserialize, Serialize};

/// `ARPHRD_CAN` (`linux/if_arp.h`).
pub const ARPHRD_CAN: u16 = 280;
/// `ARPHRD_LOOPBACK`.
pub const ARPHRD_LOOPBACK: u16 = 772;
/// `ARPHRD_ETHER`.
pub const ARPHRD_ETHER: u16 = 1;

const IFF_UP: u32 = 0x1;
const IFF_RUNNING: u32 = 0x40;

// `IFLA_CAN_*` (linux/can/netlink.h).
const IFLA_CAN_BITTIMING: u16 = 1;
const IFLA_CAN_CLOCK: u16 = 3;
const IFLA_CAN_STATE: u16 = 4;
const IFLA_CAN_CTRLMODE: u16 = 5;
const IFLA_CAN_RESTART_MS: u16 = 6;
const IFLA_CAN_RESTART: u16 = 7;
const IFLA_CAN_BERR_COUNTER: u16 = 8;
/// The kernel marks nested attributes with `NLA_F_NESTED` in the type (linux/netlink.h).
const NLA_TYPE_MASK: u16 = 0x3fff;

// errno values (asm-generic/errno-base.h, errno.h).
const EPERM: i32 = 1;
const ENODEV: i32 = 19;
const EACCES: i32 = 13;
const EOPNOTSUPP: i32 = 95;

/// A CAN controller's error state (`enum can_state`, linux/can/netlink.h): how many errors its
/// transmit and receive error counters hold (ISO 11898-1: warning at 96, passive at 128, bus-off
/// at 256 transmit errors).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "SCREAMING-KEBAB-CASE")]
pub enum CanState {
    ErrorActive,
    ErrorWarning,
    ErrorPassive,
    BusOff,
    Stopped,
    Sleeping,
    /// A value this program does not know (a newer kernel).
    Unknown,
}

impl CanState {
    #[must_use]
    pub fn from_raw(v: u32) -> Self {
        match v {
            0 => Self::ErrorActive,
            1 => Self::ErrorWarning,
            2 => Self::ErrorPassive,
            3 => Self::BusOff,
            4 => Self::Stopped,
            5 => Self::Sleeping,
            _ => Self::Unknown,
        }
    }

    /// The name `ip -details link show` prints.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::ErrorActive => "ERROR-ACTIVE",
            Self::ErrorWarning => "ERROR-WARNING",
            Self::ErrorPassive => "ERROR-PASSIVE",
            Self::BusOff => "BUS-OFF",
            Self::Stopped => "STOPPED",
            Self::Sleeping => "SLEEPING",
            Self::Unknown => "UNKNOWN",
        }
    }
}

impl fmt::Display for CanState {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// The controller modes that change what the adapter does on the bus (`CAN_CTRLMODE_*`).
#[allow(clippy::struct_excessive_bools)] // the kernel's mode flags, each on or off
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CtrlModes {
    /// `CAN_CTRLMODE_LOOPBACK`: frames go back to this host, not out on the wire.
    pub loopback: bool,
    /// `CAN_CTRLMODE_LISTENONLY`: the controller never transmits, not even an ACK.
    pub listen_only: bool,
    /// `CAN_CTRLMODE_PRESUME_ACK`: a missing ACK is not an error.
    pub presume_ack: bool,
    /// `CAN_CTRLMODE_FD`.
    pub fd: bool,
    /// `CAN_CTRLMODE_ONE_SHOT`: no automatic retransmission.
    pub one_shot: bool,
}

impl CtrlModes {
    #[must_use]
    pub const fn from_flags(flags: u32) -> Self {
        Self {
            loopback: flags & 0x01 != 0,
            listen_only: flags & 0x02 != 0,
            one_shot: flags & 0x08 != 0,
            fd: flags & 0x20 != 0,
            presume_ack: flags & 0x40 != 0,
        }
    }
}

/// `struct can_device_stats`: counts since the interface came up.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CanDeviceStats {
    pub bus_error: u32,
    /// Changes to the error-warning state.
    pub error_warning: u32,
    /// Changes to the error-passive state.
    pub error_passive: u32,
    /// Changes to bus-off.
    pub bus_off: u32,
    pub arbitration_lost: u32,
    /// Controller restarts (after bus-off).
    pub restarts: u32,
}

/// What a CAN interface's driver reports (`IFLA_INFO_DATA` and `IFLA_INFO_XSTATS` of kind `can`).
/// Every field is what the driver sent; `None` where it sent nothing.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct CanParams {
    /// Bit rate, bit/s (`None`: not configured yet).
    pub bitrate: Option<u32>,
    /// Sample point, fraction of the bit (0.875 = 87.5 %).
    pub sample_point: Option<f64>,
    /// The controller's clock, Hz.
    pub clock_hz: Option<u32>,
    pub state: Option<CanState>,
    /// Automatic restart delay after bus-off, ms; 0 = never (a bus-off then needs a manual
    /// restart or a replug).
    pub restart_ms: Option<u32>,
    pub ctrlmode: Option<CtrlModes>,
    /// Transmit and receive error counters (`struct can_berr_counter`).
    pub tx_errors: Option<u16>,
    pub rx_errors: Option<u16>,
    pub device_stats: Option<CanDeviceStats>,
}

/// Interface counters (`struct rtnl_link_stats64`), since the interface was created.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LinkStats {
    pub rx_packets: u64,
    pub tx_packets: u64,
    pub rx_errors: u64,
    pub tx_errors: u64,
    pub rx_dropped: u64,
    pub tx_dropped: u64,
    /// Frames lost because the controller's receive buffer overflowed (CAN drivers count their
    /// RX overruns here).
    pub rx_over_errors: u64,
    pub rx_fifo_errors: u64,
}

/// The hardware behind an interface, from sysfs.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Adapter {
    /// The kernel driver (`gs_usb`, `peak_usb`, `kvaser_usb`, …).
    pub driver: Option<String>,
    /// USB `manufacturer` and `product` strings, when it is a USB device.
    pub manufacturer: Option<String>,
    pub product: Option<String>,
    /// USB `vendor:product` in hex.
    pub usb_id: Option<String>,
}

/// What the kernel reports about one network interface.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LinkDescription {
    pub name: String,
    pub index: u32,
    /// `ARPHRD_*` link type: [`ARPHRD_CAN`] for every CAN interface, real or virtual.
    pub link_type: u16,
    /// `IFLA_INFO_KIND`: `can` (a CAN controller's driver), `vcan`, `vxcan`, `veth`, …;
    /// `None` for interfaces without link info (loopback, most Ethernet).
    pub kind: Option<String>,
    /// Administratively up (`IFF_UP`).
    pub up: bool,
    /// Up and its driver running (`IFF_RUNNING`).
    pub running: bool,
    pub mtu: Option<u32>,
    /// `IFLA_TXQLEN`: the length of the queue in front of the driver.
    pub txqueuelen: Option<u32>,
    /// CAN parameters (interfaces of kind `can` only).
    pub can: Option<CanParams>,
    pub stats: Option<LinkStats>,
    /// The hardware, from sysfs (absent for virtual interfaces).
    pub adapter: Option<Adapter>,
}

impl LinkDescription {
    /// A CAN interface of any kind (`ARPHRD_CAN`).
    #[must_use]
    pub fn is_can(&self) -> bool {
        self.link_type == ARPHRD_CAN
    }

    /// A virtual CAN interface (`vcan`, or one end of a `vxcan` pair): no controller, no wire.
    #[must_use]
    pub fn is_virtual_can(&self) -> bool {
        self.is_can() && matches!(self.kind.as_deref(), Some("vcan" | "vxcan"))
    }

    /// A CTRE CANivore (its driver is CTRE's `canivore-usb` kernel module; detected by the driver
    /// name, as CTRE documents no other way).
    #[must_use]
    pub fn is_canivore(&self) -> bool {
        self.adapter
            .as_ref()
            .and_then(|a| a.driver.as_deref())
            .is_some_and(|d| d.to_ascii_lowercase().contains("canivore"))
    }

    /// What kind of interface this is, in words (`CAN adapter (gs_usb)`, `virtual CAN (vcan)`,
    /// `loopback`, `Ethernet`, …).
    #[must_use]
    pub fn describe_kind(&self) -> String {
        if self.is_can() {
            if self.is_canivore() {
                return "CTRE CANivore".into();
            }
            if self.is_virtual_can() {
                return format!("virtual CAN ({})", self.kind.as_deref().unwrap_or("vcan"));
            }
            let mut s = "CAN adapter".to_string();
            if let Some(a) = &self.adapter {
                let name = [a.manufacturer.as_deref(), a.product.as_deref()]
                    .into_iter()
                    .flatten()
                    .collect::<Vec<_>>()
                    .join(" ");
                match (a.driver.as_deref(), name.is_empty()) {
                    (Some(d), false) => s = format!("{s} ({d}: {name})"),
                    (Some(d), true) => s = format!("{s} ({d})"),
                    (None, false) => s = format!("{s} ({name})"),
                    (None, true) => {}
                }
            } else if let Some(k) = &self.kind
                && k != "can"
            {
                s = format!("{s} ({k})");
            }
            return s;
        }
        match (self.link_type, self.kind.as_deref()) {
            (ARPHRD_LOOPBACK, _) => "loopback".into(),
            (_, Some(k)) => format!("{k} network interface"),
            (ARPHRD_ETHER, None) => "Ethernet or Wi-Fi".into(),
            (t, None) => format!("network interface (link type {t})"),
        }
    }
}

/// Why the kernel could not be asked or refused a change.
#[derive(Debug, thiserror::Error)]
pub enum NetlinkError {
    /// No interface of that name.
    #[error("{iface}: no such network interface")]
    NotFound { iface: String },
    /// The change needs `CAP_NET_ADMIN` (root).
    #[error("{what}: needs CAP_NET_ADMIN (root)")]
    PermissionDenied { what: String },
    /// The kernel refused the request with an errno.
    #[error("{what}: {source}")]
    Refused {
        what: String,
        #[source]
        source: io::Error,
    },
    /// The netlink socket or a message failed.
    #[error("netlink: {0}")]
    Protocol(String),
}

impl NetlinkError {
    fn from_errno(what: &str, errno: i32) -> Self {
        match errno {
            EPERM | EACCES => Self::PermissionDenied { what: what.into() },
            _ => Self::Refused {
                what: what.into(),
                source: io::Error::from_raw_os_error(errno),
            },
        }
    }

    fn protocol(e: impl fmt::Display) -> Self {
        Self::Protocol(e.to_string())
    }
}

/// Every network interface on this machine, as the kernel describes it (one `RTM_GETLINK` dump),
/// in index order, each with its adapter from sysfs.
pub fn links() -> Result<Vec<LinkDescription>, NetlinkError> {
    let sock = NlSocketHandle::connect(NlFamily::Route, None, Groups::empty())
        .map_err(NetlinkError::protocol)?;
    let info = IfinfomsgBuilder::default()
        .ifi_family(RtAddrFamily::Unspecified)
        .build()
        .map_err(NetlinkError::protocol)?;
    let hdr = NlmsghdrBuilder::default()
        .nl_type(Rtm::Getlink)
        .nl_flags(NlmF::REQUEST | NlmF::DUMP)
        .nl_payload(NlPayload::Payload(info))
        .build()
        .map_err(NetlinkError::protocol)?;
    sock.send(&hdr).map_err(NetlinkError::protocol)?;
    let mut out = Vec::new();
    'dump: loop {
        let (msgs, _) = sock
            .recv::<Rtm, Ifinfomsg>()
            .map_err(NetlinkError::protocol)?;
        let mut any = false;
        for m in msgs {
            any = true;
            let m = m.map_err(NetlinkError::protocol)?;
            if u16::from(*m.nl_type()) == u16::from(Nlmsg::Done) {
                break 'dump;
            }
            match m.nl_payload() {
                NlPayload::Payload(p) => out.push(describe(p)),
                NlPayload::Err(e) => {
                    return Err(NetlinkError::from_errno("listing interfaces", -*e.error()));
                }
                _ => {}
            }
        }
        if !any {
            break;
        }
    }
    for l in &mut out {
        if l.adapter.is_none() {
            l.adapter = read_adapter(Path::new("/sys/class/net"), &l.name);
        }
    }
    out.sort_by_key(|l| l.index);
    Ok(out)
}

/// The interface called `iface`.
pub fn link(iface: &str) -> Result<LinkDescription, NetlinkError> {
    links()?
        .into_iter()
        .find(|l| l.name == iface)
        .ok_or_else(|| NetlinkError::NotFound {
            iface: iface.into(),
        })
}

/// Decodes one `RTM_NEWLINK` message (what a `RTM_GETLINK` dump answers with). Attributes this
/// program does not use are skipped; a malformed one is left out rather than guessed at.
#[must_use]
pub fn describe(msg: &Ifinfomsg) -> LinkDescription {
    let flags = msg.ifi_flags().bits();
    let mut d = LinkDescription {
        index: u32::try_from(*msg.ifi_index()).unwrap_or(0),
        link_type: u16::from(*msg.ifi_type()),
        up: flags & IFF_UP != 0,
        running: flags & IFF_RUNNING != 0,
        ..LinkDescription::default()
    };
    for attr in msg.rtattrs().iter() {
        let payload: &[u8] = attr.rta_payload().as_ref();
        match attr.rta_type() {
            Ifla::Ifname => d.name = c_string(payload),
            Ifla::Mtu => d.mtu = u32_at(payload, 0),
            Ifla::Txqlen => d.txqueuelen = u32_at(payload, 0),
            Ifla::Stats64 => d.stats = stats64(payload),
            Ifla::Linkinfo => {
                let Ok(nested) = attr.get_attr_handle::<IflaInfo>() else {
                    continue;
                };
                let mut data: Option<Vec<(u16, Vec<u8>)>> = None;
                let mut xstats = None;
                for a in nested.iter() {
                    let p: &[u8] = a.rta_payload().as_ref();
                    match a.rta_type() {
                        IflaInfo::Kind => d.kind = Some(c_string(p)),
                        IflaInfo::Data => {
                            if let Ok(h) = a.get_attr_handle::<u16>() {
                                data = Some(
                                    h.iter()
                                        .map(|x| {
                                            (
                                                *x.rta_type() & NLA_TYPE_MASK,
                                                x.rta_payload().as_ref().to_vec(),
                                            )
                                        })
                                        .collect(),
                                );
                            }
                        }
                        IflaInfo::Xstats => xstats = Some(p.to_vec()),
                        _ => {}
                    }
                }
                if d.kind.as_deref() == Some("can") {
                    d.can = Some(can_params(
                        data.as_deref().unwrap_or_default(),
                        xstats.as_deref(),
                    ));
                }
            }
            _ => {}
        }
    }
    d
}

/// The CAN attributes of `IFLA_INFO_DATA` (type, payload) and the `IFLA_INFO_XSTATS` payload.
fn can_params(data: &[(u16, Vec<u8>)], xstats: Option<&[u8]>) -> CanParams {
    let mut c = CanParams::default();
    for (ty, p) in data {
        match *ty {
            // struct can_bittiming { bitrate, sample_point (tenths of a percent), tq, … }
            IFLA_CAN_BITTIMING => {
                c.bitrate = u32_at(p, 0).filter(|&b| b > 0);
                c.sample_point = u32_at(p, 4)
                    .filter(|&s| s > 0)
                    .map(|s| f64::from(s) / 1000.0);
            }
            IFLA_CAN_CLOCK => c.clock_hz = u32_at(p, 0),
            IFLA_CAN_STATE => c.state = u32_at(p, 0).map(CanState::from_raw),
            // struct can_ctrlmode { mask, flags }
            IFLA_CAN_CTRLMODE => c.ctrlmode = u32_at(p, 4).map(CtrlModes::from_flags),
            IFLA_CAN_RESTART_MS => c.restart_ms = u32_at(p, 0),
            // struct can_berr_counter { __u16 txerr, rxerr }
            IFLA_CAN_BERR_COUNTER => {
                c.tx_errors = u16_at(p, 0);
                c.rx_errors = u16_at(p, 2);
            }
            _ => {}
        }
    }
    // struct can_device_stats: six __u32.
    c.device_stats = xstats.and_then(|x| {
        Some(CanDeviceStats {
            bus_error: u32_at(x, 0)?,
            error_warning: u32_at(x, 4)?,
            error_passive: u32_at(x, 8)?,
            bus_off: u32_at(x, 12)?,
            arbitration_lost: u32_at(x, 16)?,
            restarts: u32_at(x, 20)?,
        })
    });
    c
}

/// `struct rtnl_link_stats64`: `__u64` fields in this order: `rx_packets`, `tx_packets`,
/// `rx_bytes`, `tx_bytes`, `rx_errors`, `tx_errors`, `rx_dropped`, `tx_dropped`, `multicast`,
/// `collisions`, `rx_length_errors`, `rx_over_errors`, `rx_crc_errors`, `rx_frame_errors`,
/// `rx_fifo_errors`, …
fn stats64(p: &[u8]) -> Option<LinkStats> {
    let f = |i: usize| u64_at(p, i * 8);
    Some(LinkStats {
        rx_packets: f(0)?,
        tx_packets: f(1)?,
        rx_errors: f(4)?,
        tx_errors: f(5)?,
        rx_dropped: f(6)?,
        tx_dropped: f(7)?,
        rx_over_errors: f(11)?,
        rx_fifo_errors: f(14)?,
    })
}

fn c_string(p: &[u8]) -> String {
    let end = p.iter().position(|&b| b == 0).unwrap_or(p.len());
    String::from_utf8_lossy(&p[..end]).into_owned()
}

fn u16_at(p: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_ne_bytes(p.get(at..at + 2)?.try_into().ok()?))
}

fn u32_at(p: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_ne_bytes(p.get(at..at + 4)?.try_into().ok()?))
}

fn u64_at(p: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_ne_bytes(p.get(at..at + 8)?.try_into().ok()?))
}

/// The adapter behind `/sys/class/net/NAME` (under `root`): the driver, and the USB device's
/// strings when the interface hangs off a USB interface.
#[must_use]
pub fn read_adapter(root: &Path, name: &str) -> Option<Adapter> {
    let dev = root.join(name).join("device");
    let driver = std::fs::read_link(dev.join("driver"))
        .ok()
        .and_then(|p| p.file_name().map(|f| f.to_string_lossy().into_owned()));
    if driver.is_none() && !dev.exists() {
        return None;
    }
    // A USB CAN adapter's interface is a USB interface; its strings are on the parent device.
    let usb = [dev.clone(), dev.join("..")]
        .into_iter()
        .find(|d| d.join("idVendor").exists());
    let read = |f: &str| {
        usb.as_ref()
            .and_then(|d| std::fs::read_to_string(d.join(f)).ok())
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
    };
    let usb_id = match (read("idVendor"), read("idProduct")) {
        (Some(v), Some(p)) => Some(format!("{v}:{p}")),
        _ => None,
    };
    Some(Adapter {
        driver,
        manufacturer: read("manufacturer"),
        product: read("product"),
        usb_id,
    })
}

/// Whether this process may change interfaces: `CAP_NET_ADMIN` (capability 12,
/// linux/capability.h) in its effective set (`CapEff` in `/proc/self/status`). `None` when that
/// cannot be read.
#[must_use]
pub fn have_net_admin() -> Option<bool> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("CapEff:"))?;
    let bits = u64::from_str_radix(line["CapEff:".len()..].trim(), 16).ok()?;
    Some(bits & (1 << 12) != 0)
}

/// Sets the interface's transmit queue length (`ip link set IFACE txqueuelen N`). Works while the
/// interface is up. Needs `CAP_NET_ADMIN`.
pub fn set_txqueuelen(link: &LinkDescription, len: u32) -> Result<(), NetlinkError> {
    let what = format!("{}: setting txqueuelen {len}", link.name);
    let mut attrs = RtBuffer::new();
    attrs.push(
        RtattrBuilder::default()
            .rta_type(Ifla::Txqlen)
            .rta_payload(len)
            .build()
            .map_err(NetlinkError::protocol)?,
    );
    let info = IfinfomsgBuilder::default()
        .ifi_family(RtAddrFamily::Unspecified)
        .ifi_type(Arphrd::from(0))
        .ifi_index(i32::try_from(link.index).map_err(NetlinkError::protocol)?)
        .rtattrs(attrs)
        .build()
        .map_err(NetlinkError::protocol)?;
    newlink(info, NlmF::empty(), &what)
}

/// Creates a virtual CAN interface with a transmit queue of `txqueuelen`, up, in one message
/// (`ip link add dev NAME txqueuelen N type vcan`, then up); the kernel loads the `vcan` module
/// when it is installed. Needs `CAP_NET_ADMIN`.
pub fn create_vcan(name: &str, txqueuelen: u32) -> Result<(), NetlinkError> {
    let what = format!("{name}: creating a vcan");
    let mut attrs = RtBuffer::new();
    attrs.push(
        RtattrBuilder::default()
            .rta_type(Ifla::Ifname)
            .rta_payload(name)
            .build()
            .map_err(NetlinkError::protocol)?,
    );
    attrs.push(
        RtattrBuilder::default()
            .rta_type(Ifla::Txqlen)
            .rta_payload(txqueuelen)
            .build()
            .map_err(NetlinkError::protocol)?,
    );
    attrs.push(
        RtattrBuilder::default()
            .rta_type(Ifla::Linkinfo)
            .rta_payload(Vec::<u8>::new())
            .build()
            .map_err(NetlinkError::protocol)?
            .nest(
                &RtattrBuilder::default()
                    .rta_type(IflaInfo::Kind)
                    .rta_payload("vcan")
                    .build()
                    .map_err(NetlinkError::protocol)?,
            )
            .map_err(NetlinkError::protocol)?,
    );
    let info = IfinfomsgBuilder::default()
        .ifi_family(RtAddrFamily::Unspecified)
        .ifi_type(Arphrd::from(0))
        .rtattrs(attrs)
        .up()
        .build()
        .map_err(NetlinkError::protocol)?;
    match newlink(info, NlmF::CREATE | NlmF::EXCL, &what) {
        // No such link kind: the kernel has no vcan module to load.
        Err(NetlinkError::Refused { source, .. }) if source.raw_os_error() == Some(EOPNOTSUPP) => {
            Err(NetlinkError::Refused {
                what,
                source: io::Error::new(
                    io::ErrorKind::Unsupported,
                    "this kernel has no vcan module (`sudo modprobe vcan` fails too; on Ubuntu it \
                     is in linux-modules-extra-$(uname -r))",
                ),
            })
        }
        r => r,
    }
}

/// Sends one `RTM_NEWLINK` (with `flags` besides request and ack) and reads the kernel's answer.
fn newlink(info: Ifinfomsg, flags: NlmF, what: &str) -> Result<(), NetlinkError> {
    let hdr = NlmsghdrBuilder::default()
        .nl_type(Rtm::Newlink)
        .nl_flags(NlmF::REQUEST | NlmF::ACK | flags)
        .nl_payload(NlPayload::Payload(info))
        .build()
        .map_err(NetlinkError::protocol)?;
    let sock = NlSocketHandle::connect(NlFamily::Route, None, Groups::empty())
        .map_err(NetlinkError::protocol)?;
    sock.send(&hdr).map_err(NetlinkError::protocol)?;
    let (mut msgs, _) = sock
        .recv::<Rtm, Ifinfomsg>()
        .map_err(NetlinkError::protocol)?;
    match msgs.next() {
        Some(Ok(m)) => match m.nl_payload() {
            NlPayload::Ack(_) => Ok(()),
            NlPayload::Err(e) => Err(NetlinkError::from_errno(what, -*e.error())),
            other => Err(NetlinkError::Protocol(format!(
                "{what}: unexpected answer {other:?}"
            ))),
        },
        Some(Err(e)) => Err(NetlinkError::Protocol(format!("{what}: {e}"))),
        None => Err(NetlinkError::Protocol(format!("{what}: no answer"))),
    }
}

/// An `RTM_NEWLINK` for `link`: its index, `attrs`, and `flags` (up or down) when given.
fn link_msg(
    link: &LinkDescription,
    attrs: RtBuffer<Ifla, Buffer>,
    up: Option<bool>,
) -> Result<Ifinfomsg, NetlinkError> {
    let mut b = IfinfomsgBuilder::default()
        .ifi_family(RtAddrFamily::Unspecified)
        .ifi_type(Arphrd::from(0))
        .ifi_index(i32::try_from(link.index).map_err(NetlinkError::protocol)?)
        .rtattrs(attrs);
    b = match up {
        Some(true) => b.up(),
        Some(false) => b.down(),
        None => b,
    };
    b.build().map_err(NetlinkError::protocol)
}

/// `IFLA_LINKINFO` { `IFLA_INFO_KIND` "can", `IFLA_INFO_DATA` { `data` } }: how CAN settings
/// travel (`ip link set IFACE type can …`, linux/can/netlink.h).
fn can_settings(data: &[(u16, Vec<u8>)]) -> Result<RtBuffer<Ifla, Buffer>, NetlinkError> {
    let mut d = RtattrBuilder::default()
        .rta_type(IflaInfo::Data)
        .rta_payload(Buffer::new())
        .build()
        .map_err(NetlinkError::protocol)?;
    for (ty, p) in data {
        d = d
            .nest(
                &RtattrBuilder::default()
                    .rta_type(*ty)
                    .rta_payload(Buffer::from(p.as_slice()))
                    .build()
                    .map_err(NetlinkError::protocol)?,
            )
            .map_err(NetlinkError::protocol)?;
    }
    let info = RtattrBuilder::default()
        .rta_type(Ifla::Linkinfo)
        .rta_payload(Buffer::new())
        .build()
        .map_err(NetlinkError::protocol)?
        .nest(
            &RtattrBuilder::default()
                .rta_type(IflaInfo::Kind)
                .rta_payload("can")
                .build()
                .map_err(NetlinkError::protocol)?,
        )
        .map_err(NetlinkError::protocol)?
        .nest(&d)
        .map_err(NetlinkError::protocol)?;
    let mut attrs = RtBuffer::new();
    attrs.push(info);
    Ok(attrs)
}

/// Sets a CAN adapter's bit rate and automatic restart delay: takes it down, sets both in one
/// message (`ip link set IFACE type can bitrate B restart-ms R`: a `struct can_bittiming` with
/// only the bit rate, so the driver computes the timing, and `IFLA_CAN_RESTART_MS`), and brings
/// it up again (the kernel refuses both while it is up). Needs `CAP_NET_ADMIN`. If setting fails
/// after taking the interface down, it is brought up again as it was.
pub fn configure_can(
    link: &LinkDescription,
    bitrate: u32,
    restart_ms: u32,
) -> Result<(), NetlinkError> {
    let what = format!(
        "{}: setting bitrate {bitrate} restart-ms {restart_ms}",
        link.name
    );
    if link.up {
        newlink(
            link_msg(link, RtBuffer::new(), Some(false))?,
            NlmF::empty(),
            &format!("{}: taking it down", link.name),
        )?;
    }
    let mut timing = bitrate.to_ne_bytes().to_vec();
    timing.resize(8 * 4, 0);
    let settings = can_settings(&[
        (IFLA_CAN_BITTIMING, timing),
        (IFLA_CAN_RESTART_MS, restart_ms.to_ne_bytes().to_vec()),
    ])?;
    let set = newlink(link_msg(link, settings, None)?, NlmF::empty(), &what);
    let up = bring_up(link);
    set.and(up)
}

/// Brings the interface up (`ip link set IFACE up`). Needs `CAP_NET_ADMIN`.
pub fn bring_up(link: &LinkDescription) -> Result<(), NetlinkError> {
    newlink(
        link_msg(link, RtBuffer::new(), Some(true))?,
        NlmF::empty(),
        &format!("{}: bringing it up", link.name),
    )
}

/// Restarts a bus-off controller by hand (`ip link set IFACE type can restart`, an
/// `IFLA_CAN_RESTART`; the kernel allows it only when `restart-ms` is 0 and the controller is
/// bus-off). Needs `CAP_NET_ADMIN`.
pub fn restart_can(link: &LinkDescription) -> Result<(), NetlinkError> {
    let settings = can_settings(&[(IFLA_CAN_RESTART, 1u32.to_ne_bytes().to_vec())])?;
    newlink(
        link_msg(link, settings, None)?,
        NlmF::empty(),
        &format!("{}: restarting it", link.name),
    )
}

/// Whether `e` means the interface does not exist.
#[must_use]
pub fn is_no_device(e: &NetlinkError) -> bool {
    match e {
        NetlinkError::NotFound { .. } => true,
        NetlinkError::Refused { source, .. } => source.raw_os_error() == Some(ENODEV),
        _ => false,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use neli::consts::rtnl::Iff;
    use neli::rtnl::Rtattr;
    use neli::types::Buffer;

    fn attr(ty: Ifla, payload: &[u8]) -> Rtattr<Ifla, Buffer> {
        RtattrBuilder::default()
            .rta_type(ty)
            .rta_payload(Buffer::from(payload))
            .build()
            .unwrap()
    }

    fn nested_info(
        kind: &str,
        data: &[(u16, Vec<u8>)],
        xstats: Option<&[u8]>,
    ) -> Rtattr<Ifla, Buffer> {
        let mut li = RtattrBuilder::default()
            .rta_type(Ifla::Linkinfo)
            .rta_payload(Buffer::new())
            .build()
            .unwrap()
            .nest(
                &RtattrBuilder::default()
                    .rta_type(IflaInfo::Kind)
                    .rta_payload(format!("{kind}\0").as_bytes())
                    .build()
                    .unwrap(),
            )
            .unwrap();
        if !data.is_empty() {
            let mut d = RtattrBuilder::default()
                .rta_type(IflaInfo::Data)
                .rta_payload(Buffer::new())
                .build()
                .unwrap();
            for (ty, p) in data {
                d = d
                    .nest(
                        &RtattrBuilder::default()
                            .rta_type(*ty)
                            .rta_payload(Buffer::from(p.as_slice()))
                            .build()
                            .unwrap(),
                    )
                    .unwrap();
            }
            li = li.nest(&d).unwrap();
        }
        if let Some(x) = xstats {
            li = li
                .nest(
                    &RtattrBuilder::default()
                        .rta_type(IflaInfo::Xstats)
                        .rta_payload(Buffer::from(x))
                        .build()
                        .unwrap(),
                )
                .unwrap();
        }
        li
    }

    fn words(ws: &[u32]) -> Vec<u8> {
        ws.iter().flat_map(|w| w.to_ne_bytes()).collect()
    }

    fn msg(ty: u16, index: i32, flags: Iff, attrs: Vec<Rtattr<Ifla, Buffer>>) -> Ifinfomsg {
        let mut buf = RtBuffer::new();
        for a in attrs {
            buf.push(a);
        }
        IfinfomsgBuilder::default()
            .ifi_family(RtAddrFamily::Unspecified)
            .ifi_type(Arphrd::from(ty))
            .ifi_index(index)
            .ifi_flags(flags)
            .rtattrs(buf)
            .build()
            .unwrap()
    }

    /// A `gs_usb` adapter as `can_fill_info` describes it (linux/can/netlink.h layouts): 1 Mbit/s
    /// at 87.5 %, restart-ms 0, ERROR-PASSIVE with counters 128/5, two bus-offs, one overrun.
    #[test]
    fn a_can_adapter_decodes_per_the_kernel_layouts() {
        let mut stats = [0u64; 24];
        stats[0] = 1000; // rx_packets
        stats[1] = 900; // tx_packets
        stats[4] = 3; // rx_errors
        stats[11] = 1; // rx_over_errors
        let stats: Vec<u8> = stats.iter().flat_map(|w| w.to_ne_bytes()).collect();
        let berr: Vec<u8> = [128u16, 5].iter().flat_map(|w| w.to_ne_bytes()).collect();
        let m = msg(
            ARPHRD_CAN,
            7,
            Iff::UP | Iff::RUNNING,
            vec![
                attr(Ifla::Ifname, b"can0\0"),
                attr(Ifla::Txqlen, &10u32.to_ne_bytes()),
                attr(Ifla::Mtu, &16u32.to_ne_bytes()),
                attr(Ifla::Stats64, &stats),
                nested_info(
                    "can",
                    &[
                        (
                            IFLA_CAN_BITTIMING,
                            words(&[1_000_000, 875, 12, 5, 6, 2, 1, 1]),
                        ),
                        (IFLA_CAN_CLOCK, words(&[48_000_000])),
                        (IFLA_CAN_STATE, words(&[2])),
                        (IFLA_CAN_CTRLMODE, words(&[0, 0x02])),
                        (IFLA_CAN_RESTART_MS, words(&[0])),
                        (IFLA_CAN_BERR_COUNTER, berr),
                    ],
                    Some(&words(&[40, 3, 2, 2, 0, 1])),
                ),
            ],
        );
        let d = describe(&m);
        assert_eq!(d.name, "can0");
        assert_eq!(d.index, 7);
        assert!(d.is_can() && !d.is_virtual_can() && d.up && d.running);
        assert_eq!(d.kind.as_deref(), Some("can"));
        assert_eq!(d.txqueuelen, Some(10));
        let c = d.can.unwrap();
        assert_eq!(c.bitrate, Some(1_000_000));
        assert!((c.sample_point.unwrap() - 0.875).abs() < 1e-12);
        assert_eq!(c.clock_hz, Some(48_000_000));
        assert_eq!(c.state, Some(CanState::ErrorPassive));
        assert!(c.ctrlmode.unwrap().listen_only);
        assert!(!c.ctrlmode.unwrap().loopback);
        assert_eq!(c.restart_ms, Some(0));
        assert_eq!((c.tx_errors, c.rx_errors), (Some(128), Some(5)));
        let ds = c.device_stats.unwrap();
        assert_eq!((ds.bus_error, ds.bus_off, ds.restarts), (40, 2, 1));
        let s = d.stats.unwrap();
        assert_eq!((s.rx_packets, s.tx_packets, s.rx_errors), (1000, 900, 3));
        assert_eq!(s.rx_over_errors, 1);
    }

    /// A vcan sends its kind and nothing CAN-specific; an unconfigured adapter sends no bit
    /// timing; the kernel's `NLA_F_NESTED` bit does not hide an attribute.
    #[test]
    fn vcan_and_unconfigured_adapters_report_only_what_they_send() {
        let v = describe(&msg(
            ARPHRD_CAN,
            3,
            Iff::UP,
            vec![
                attr(Ifla::Ifname, b"vcan0\0"),
                nested_info("vcan", &[], None),
            ],
        ));
        assert!(v.is_virtual_can());
        assert!(v.can.is_none(), "vcan has no CAN data");
        assert_eq!(v.describe_kind(), "virtual CAN (vcan)");

        let u = describe(&msg(
            ARPHRD_CAN,
            4,
            Iff::empty(),
            vec![
                attr(Ifla::Ifname, b"can1\0"),
                nested_info(
                    "can",
                    &[
                        (IFLA_CAN_STATE, words(&[4])),
                        (IFLA_CAN_RESTART_MS | 0x8000, words(&[100])),
                    ],
                    None,
                ),
            ],
        ));
        let c = u.can.unwrap();
        assert_eq!(c.bitrate, None);
        assert_eq!(c.state, Some(CanState::Stopped));
        assert_eq!(c.restart_ms, Some(100));
        assert!(c.device_stats.is_none());
        assert!(!u.up);
    }

    #[test]
    fn kinds_are_named_for_people() {
        let mut d = LinkDescription {
            name: "can0".into(),
            link_type: ARPHRD_CAN,
            kind: Some("can".into()),
            adapter: Some(Adapter {
                driver: Some("gs_usb".into()),
                manufacturer: Some("bytewerk".into()),
                product: Some("candleLight USB to CAN adapter".into()),
                usb_id: Some("1d50:606f".into()),
            }),
            ..LinkDescription::default()
        };
        assert_eq!(
            d.describe_kind(),
            "CAN adapter (gs_usb: bytewerk candleLight USB to CAN adapter)"
        );
        d.adapter.as_mut().unwrap().driver = Some("canivore_usb".into());
        assert!(d.is_canivore());
        assert_eq!(d.describe_kind(), "CTRE CANivore");
        let lo = LinkDescription {
            link_type: ARPHRD_LOOPBACK,
            ..LinkDescription::default()
        };
        assert_eq!(lo.describe_kind(), "loopback");
    }

    /// This machine's own interfaces through the real netlink socket: `lo` is there, is a
    /// loopback, not CAN, and up; a made-up name is not found.
    #[test]
    fn the_kernel_lists_loopback_and_not_a_missing_name() {
        let all = match links() {
            Ok(all) => all,
            Err(e) => {
                assert!(
                    std::env::var_os("CI").is_none(),
                    "netlink unavailable under CI: {e}"
                );
                eprintln!("SKIPPED: no rtnetlink here ({e})");
                return;
            }
        };
        let lo = all.iter().find(|l| l.name == "lo").expect("lo is listed");
        assert_eq!(lo.link_type, ARPHRD_LOOPBACK);
        assert!(!lo.is_can());
        assert!(lo.up);
        assert!(lo.can.is_none());
        let want: u32 = std::fs::read_to_string("/sys/class/net/lo/tx_queue_len")
            .map_or(lo.txqueuelen.unwrap_or(0), |t| t.trim().parse().unwrap());
        assert_eq!(lo.txqueuelen, Some(want), "netlink and sysfs agree");
        assert!(lo.stats.is_some());
        let e = link("nosuchcan9").unwrap_err();
        assert!(is_no_device(&e), "{e}");
    }

    #[test]
    fn sysfs_adapters_are_read_from_the_device_link() {
        let dir = tempfile::tempdir().unwrap();
        let usb = dir.path().join("devices/usb1/1-1");
        let intf = usb.join("1-1:1.0");
        std::fs::create_dir_all(&intf).unwrap();
        std::fs::create_dir_all(dir.path().join("drivers/gs_usb")).unwrap();
        std::os::unix::fs::symlink(dir.path().join("drivers/gs_usb"), intf.join("driver")).unwrap();
        for (f, v) in [
            ("idVendor", "1d50\n"),
            ("idProduct", "606f\n"),
            ("product", "candleLight USB to CAN adapter\n"),
        ] {
            std::fs::write(usb.join(f), v).unwrap();
        }
        let net = dir.path().join("class/net/can0");
        std::fs::create_dir_all(&net).unwrap();
        std::os::unix::fs::symlink(&intf, net.join("device")).unwrap();
        let a = read_adapter(&dir.path().join("class/net"), "can0").unwrap();
        assert_eq!(a.driver.as_deref(), Some("gs_usb"));
        assert_eq!(a.usb_id.as_deref(), Some("1d50:606f"));
        assert_eq!(a.product.as_deref(), Some("candleLight USB to CAN adapter"));
        assert_eq!(a.manufacturer, None);
        // A virtual interface has no device.
        std::fs::create_dir_all(dir.path().join("class/net/vcan0")).unwrap();
        assert!(read_adapter(&dir.path().join("class/net"), "vcan0").is_none());
    }
}
