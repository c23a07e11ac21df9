//! CAN: the FRC 29-bit ID codec, frames, the [`Bus`] trait and its implementations, candump
//! logs. This is the only layer that touches the `socketcan` crate (in [`socketcan`] alone) and
//! rtnetlink (`neli`, in [`netlink`]).
//!
//! * [`id`] — [`FrcId`] and the device-type / manufacturer tables; [`frame`] — [`Frame`].
//! * [`bus`] — the [`Bus`] trait and [`BusError`]; every implementation below owns its clock.
//! * [`socketcan`] — [`SocketCanBus`], a real interface (`can0`).
//! * [`mem`] — [`MemHub`] / [`MemBus`], an in-process bus with `SocketCAN` semantics, on a real
//!   or a [`ManualClock`] ([`clock`]); a [`Ticker`] steps a simulated robot while the tool waits.
//! * [`fault`] — [`fault::FaultBus`], seeded fault injection over any bus.
//! * [`log`] — candump logs: [`LogReader`], [`LogWriter`], [`Recorder`] (tee a bus into a log),
//!   [`LogBus`] (replay a log as a bus); [`errframe`] — error-frame decoding shared by both.
//! * [`load`] — worst-case bus-load estimates.
//! * [`netlink`] — what the kernel says about an interface (kind, up, bit rate, `restart-ms`,
//!   txqueuelen, controller state, error counters, overruns) and the settings `doctor --fix`
//!   changes.

pub mod bus;
pub mod clock;
pub mod errframe;
pub mod fault;
pub mod frame;
pub mod id;
pub mod load;
pub mod log;
pub mod mem;
pub mod netlink;
pub mod socketcan;

pub use self::socketcan::{InterfaceInfo, SocketCanBus, SocketCanOptions};
pub use bus::{Bus, BusError};
pub use clock::{Clock, ManualClock};
pub use errframe::ErrorFrame;
pub use frame::{Frame, FrameError};
pub use id::{DeviceType, FrcId, Manufacturer};
pub use log::{LogBus, LogReader, LogRecord, LogWriter, Recorder};
pub use mem::{MemBus, MemHub, Ticker};
