//! swerve-bringup: bring up an FRC swerve-drive robot over Linux `SocketCAN`.
//!
//! Layers, each depending only on those below it:
//! 0. [`input`] — how user input enters: numbers with documented ranges and named sources
//!    ([`input::limits`], one table for flags and files), bounded file reading that refuses
//!    special files, write-target checks, short excerpts for messages. Beside [`swerve`]; neither
//!    uses the other.
//! 1. [`swerve`] — pure math, no I/O, no clock: geometry, module control (the seed's Steps 1–3),
//!    kinematics, desaturation, driver input shaping, field-relative, odometry.
//! 2. [`can`] — FRC 29-bit ID codec, the [`can::Bus`] trait, `SocketCAN` and in-memory buses,
//!    candump logs. Only this layer touches `socketcan`.
//!
//!    Beside it, [`serial`] — serial ports (raw 8N1, reads with deadlines), pseudo-terminals and
//!    USB serial discovery: the transport of gyros on USB (the navX). Neither knows the other.
//! 3. [`devices`] — one module per vendor protocol: typed frames (or serial packets) in, typed
//!    frames out; vendor runtimes (CTRE's Phoenix 6) are loaded here.
//! 4. [`profile`] — the robot profile: TOML schema, validation, comment-preserving atomic edits.
//! 5. [`sim`] — a simulated robot that answers on any [`can::Bus`] as the devices would.
//! 6. [`bringup`] — the procedures (probe, offsets, step, drive loop, checks) returning reports.
//! 7. faces — [`cli`] (clap, one file per subcommand) and [`tui`] (ratatui views).
//!
//! Internal units are SI and radians, in `WPILib`'s frame: +x forward, +y left, counter-clockwise
//! positive. The seed document's frame is mapped onto this one in [`swerve::seed`].

pub mod bringup;
pub mod can;
pub mod cli;
pub mod devices;
pub mod input;
pub mod profile;
pub mod serial;
pub mod sim;
pub mod swerve;
pub mod tui;
