//! The [`Bus`] trait: how every procedure, the simulator and the faces talk CAN.
//!
//! A bus also owns the clock its frames are timed by. Procedures never read the wall clock
//! themselves: they ask [`Bus::now`] and wait with [`Bus::recv`]. On a real interface that is
//! monotonic real time; on a simulated bus it is simulated time, so a whole bring-up procedure
//! runs deterministically in a unit test without sleeping.

use std::time::Duration;

use super::frame::Frame;

/// What can go wrong on a bus, typed so callers can act on it.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The transmit queue is full (ENOBUFS). Count it and drop the frame; never busy-retry.
    #[error(
        "{iface}: transmit queue full (ENOBUFS); frame dropped (`swerve doctor -i {iface}` checks txqueuelen and the bus)"
    )]
    QueueFull { iface: String },
    /// The interface is down (ENETDOWN).
    #[error(
        "{iface}: interface is down; bring it up with `sudo ip link set {iface} up` (a real adapter first needs `sudo ip link set {iface} type can bitrate 1000000 restart-ms 100`); `swerve doctor -i {iface}` checks the whole setup"
    )]
    Down { iface: String },
    /// The interface no longer exists (ENODEV): an unplugged adapter, or a wrong name.
    #[error(
        "{iface}: no such CAN interface (unplugged, or a different name? `swerve doctor -i {iface}` lists the CAN interfaces here and what to do)"
    )]
    Gone { iface: String },
    /// The controller reported bus-off (only when error frames were requested).
    #[error(
        "{iface}: controller is bus-off (check wiring, termination and bit rate; `swerve doctor -i {iface}` shows its state and error counts)"
    )]
    BusOff { iface: String },
    /// Any other error frame the controller reported (only when error frames were requested).
    #[error("{iface}: CAN error frame: {detail}")]
    ErrorFrame { iface: String, detail: String },
    /// The bus has been closed (every other endpoint of an in-memory hub dropped, a log ended).
    #[error("{iface}: bus closed")]
    Closed { iface: String },
    /// Any other I/O error, with its context.
    #[error("{iface}: {source}")]
    Io {
        iface: String,
        #[source]
        source: std::io::Error,
    },
}

/// A CAN bus endpoint.
pub trait Bus: Send {
    /// Queues one frame for transmission.
    fn send(&mut self, frame: &Frame) -> Result<(), BusError>;

    /// Waits up to `timeout` (on this bus's clock) for the next frame; `Ok(None)` on timeout.
    /// A zero timeout polls.
    fn recv(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError>;

    /// Monotonic time on this bus's clock, from an arbitrary origin.
    fn now(&self) -> Duration;

    /// The interface name, for messages and logs (`can0`, `vcan0`, `sim`).
    fn name(&self) -> &str;
}

impl<B: Bus + ?Sized> Bus for Box<B> {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        (**self).send(frame)
    }
    fn recv(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError> {
        (**self).recv(timeout)
    }
    fn now(&self) -> Duration {
        (**self).now()
    }
    fn name(&self) -> &str {
        (**self).name()
    }
}
