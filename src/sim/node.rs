//! Attaching a [`SimRobot`] to a bus: deterministic in-process stepping on a manual clock, or
//! real time on any [`Bus`] (a SocketCAN interface, or an in-memory hub on a monotonic clock).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, MutexGuard, OnceLock, PoisonError};
use std::time::Duration;

use crate::can::clock::ManualClock;
use crate::can::mem::{MemBus, MemHub, Ticker};
use crate::can::{Bus, BusError, Frame};
use crate::devices::ctre_phoenix::pigeon2::{
    MountPose, Pigeon2Backend, Pigeon2Faults, Pigeon2Reading,
};
use crate::devices::ctre_phoenix::talonfx::{
    Control, FrcLock, TalonFxBackend, TalonFxConfig, TalonFxFaults, TalonFxStatus,
};
use crate::devices::ctre_phoenix::{
    CancoderBackend, CancoderReading, CtreError, FirmwareVersion, MagnetConfig,
};
use crate::profile::Profile;
use crate::serial::SerialError;
use crate::serial::pty::Waker;

use super::gyro::NavxReading;
use super::navx::{InProcessNavx, NavxPort};
use super::robot::{SimError, SimEvent, SimRobot, Truth};
use super::scenario::{Scenario, ScenarioError};
use super::spec::SimSpec;

/// A shared handle to a simulated robot: the bus side steps it, tests and faces read its truth
/// and its in-process devices (CANcoders, NavX). Clones are handles to the same robot.
#[derive(Debug, Clone)]
pub struct SimHandle {
    robot: Arc<Mutex<SimRobot>>,
    /// Woken by the real-time runner when the navX has packets for its pty server.
    navx_waker: Arc<OnceLock<Waker>>,
}

impl SimHandle {
    #[must_use]
    pub fn new(robot: SimRobot) -> Self {
        Self {
            robot: Arc::new(Mutex::new(robot)),
            navx_waker: Arc::new(OnceLock::new()),
        }
    }

    /// Locks the robot (for anything not covered by the shortcuts below). Don't hold the guard
    /// across a `recv` on the tool's bus: the ticker needs the lock to step the robot.
    pub fn lock(&self) -> MutexGuard<'_, SimRobot> {
        self.robot.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// The wake-up [`run_realtime`] sends whenever the navX has packets to send (or was
    /// unplugged): what [`super::navx::serve_pty`] waits on. Made on the first call.
    pub fn navx_waker(&self) -> Result<Waker, SerialError> {
        if let Some(w) = self.navx_waker.get() {
            return Ok(w.clone());
        }
        let w = Waker::new()?;
        Ok(self.navx_waker.get_or_init(|| w).clone())
    }

    fn wake_navx(&self) {
        if let Some(w) = self.navx_waker.get() {
            w.wake();
        }
    }

    /// The ground truth now.
    #[must_use]
    pub fn truth(&self) -> Truth {
        self.lock().truth()
    }

    /// What the navX should read now, as truth for tests (`None` if the robot's gyro is not a
    /// navX); the tool reads the device itself on its pty ([`InProcessSim::navx`]).
    #[must_use]
    pub fn navx(&self) -> Option<NavxReading> {
        self.lock().navx()
    }

    /// What happened since the last call.
    #[must_use]
    pub fn take_events(&self) -> Vec<SimEvent> {
        self.lock().take_events()
    }

    /// The robot's CANcoders, as a [`CancoderBackend`] (CTRE semantics, in-process).
    #[must_use]
    pub fn cancoders(&self) -> SimCancoders {
        SimCancoders {
            robot: self.clone(),
        }
    }

    /// The robot's Talon FXs, as a [`TalonFxBackend`] (the project's model, in-process:
    /// [`super::talonfx`]).
    #[must_use]
    pub fn talons(&self) -> SimTalons {
        SimTalons {
            robot: self.clone(),
        }
    }

    /// The robot's Pigeon 2, as a [`Pigeon2Backend`] (in-process: [`super::pigeon2`]).
    #[must_use]
    pub fn pigeon2(&self) -> SimPigeon2 {
        SimPigeon2 {
            robot: self.clone(),
        }
    }
}

/// The simulated robot's Talon FXs behind the same trait as the Phoenix 6 backend. The non-FRC
/// enable is the robot's, one for every Talon (as the runtime's is one per process).
#[derive(Debug, Clone)]
pub struct SimTalons {
    robot: SimHandle,
}

impl TalonFxBackend for SimTalons {
    fn name(&self) -> &'static str {
        "sim"
    }
    fn now(&self) -> Duration {
        self.robot.lock().now()
    }
    fn apply_config(&mut self, id: u8, config: &TalonFxConfig) -> Result<(), CtreError> {
        let mut robot = self.robot.lock();
        robot.talon_apply_config(id, config)?;
        let read = robot.talon_read_config(id)?;
        let diff = config.differences(&read);
        if diff.is_empty() {
            Ok(())
        } else {
            Err(CtreError::NotTaken {
                device: crate::devices::ctre_phoenix::TALONFX,
                id,
                bus: "sim".into(),
                differences: diff.join("; "),
            })
        }
    }
    fn read_config(&mut self, id: u8) -> Result<TalonFxConfig, CtreError> {
        self.robot.lock().talon_read_config(id)
    }
    fn set_control(&mut self, id: u8, control: Control) -> Result<(), CtreError> {
        self.robot.lock().talon_set_control(id, control)
    }
    fn set_position(&mut self, id: u8, position_rot: f64) -> Result<(), CtreError> {
        self.robot.lock().talon_set_position(id, position_rot)
    }
    fn status(&mut self, id: u8) -> Result<TalonFxStatus, CtreError> {
        self.robot.lock().talon_status(id)
    }
    fn faults(&mut self, id: u8) -> Result<TalonFxFaults, CtreError> {
        self.robot.lock().talon_faults(id)
    }
    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.robot.lock().talon_firmware(id)
    }
    /// As CTRE's simulated Talon (26.3.0) does: it never answers `FrcLock` (SPN 830), locked or
    /// not, so the lock is found by behaviour (fed, and `DeviceEnable` stays off).
    fn frc_lock(&mut self, id: u8) -> FrcLock {
        match self.robot.lock().talon_firmware(id) {
            Ok(_) => FrcLock::Unknown(
                "the device does not publish FrcLock, SPN 830 (as CTRE's simulated Talon FX)"
                    .into(),
            ),
            Err(e) => FrcLock::Unknown(e.to_string()),
        }
    }
    fn feed_enable(&mut self, timeout: Duration) -> Result<(), CtreError> {
        self.robot.lock().talon_feed_enable(timeout);
        Ok(())
    }
    fn enable_fed(&self) -> bool {
        self.robot.lock().talon_enable_fed()
    }
}

/// The simulated robot's Pigeon 2 behind the same trait as the Phoenix 6 backend.
#[derive(Debug, Clone)]
pub struct SimPigeon2 {
    robot: SimHandle,
}

impl Pigeon2Backend for SimPigeon2 {
    fn name(&self) -> &'static str {
        "sim"
    }
    fn now(&self) -> Duration {
        self.robot.lock().now()
    }
    fn read(&mut self, id: u8) -> Result<Pigeon2Reading, CtreError> {
        self.robot.lock().pigeon_read(id)
    }
    fn mount_pose(&mut self, id: u8) -> Result<MountPose, CtreError> {
        self.robot.lock().pigeon_mount_pose(id)
    }
    fn set_mount_pose(&mut self, id: u8, pose: MountPose) -> Result<(), CtreError> {
        let mut robot = self.robot.lock();
        robot.pigeon_set_mount_pose(id, pose)?;
        let read = robot.pigeon_mount_pose(id)?;
        if read == pose {
            Ok(())
        } else {
            Err(CtreError::NotTaken {
                device: crate::devices::ctre_phoenix::PIGEON2,
                id,
                bus: "sim".into(),
                differences: format!("wrote {pose:?}, holds {read:?}"),
            })
        }
    }
    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.robot.lock().pigeon_firmware(id)
    }
    fn faults(&mut self, id: u8) -> Result<Pigeon2Faults, CtreError> {
        self.robot.lock().pigeon_faults(id)
    }
}

/// The simulated robot's CTRE CANcoders behind the same trait as the Phoenix 6 backend.
#[derive(Debug, Clone)]
pub struct SimCancoders {
    robot: SimHandle,
}

impl CancoderBackend for SimCancoders {
    fn name(&self) -> &'static str {
        "sim"
    }
    fn now(&self) -> Duration {
        self.robot.lock().now()
    }
    fn read(&mut self, id: u8) -> Result<CancoderReading, CtreError> {
        self.robot.lock().cancoder_read(id)
    }
    fn config(&mut self, id: u8) -> Result<MagnetConfig, CtreError> {
        self.robot.lock().cancoder_config(id)
    }
    fn write_config(&mut self, id: u8, config: &MagnetConfig) -> Result<(), CtreError> {
        let mut robot = self.robot.lock();
        robot.cancoder_write_config(id, config)?;
        let stored = robot.cancoder_config(id)?;
        let want = crate::devices::ctre_phoenix::model::stored_config(config);
        if stored == want {
            Ok(())
        } else {
            Err(CtreError::VerifyFailed {
                id,
                bus: "sim".into(),
                wrote: format!("{want:?}"),
                read: format!("{stored:?}"),
            })
        }
    }
    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.robot.lock().cancoder_firmware(id)
    }
}

/// The robot and its own endpoint on an in-memory hub: the [`Ticker`] that steps it while the
/// tool waits (see [`crate::can::mem`] for the protocol).
pub struct SimNode {
    robot: SimHandle,
    bus: MemBus,
    navx: Option<InProcessNavx>,
}

impl SimNode {
    #[must_use]
    pub const fn new(robot: SimHandle, bus: MemBus) -> Self {
        Self {
            robot,
            bus,
            navx: None,
        }
    }

    /// Also plays the robot's navX on this pseudo-terminal, in step with the robot.
    #[must_use]
    pub fn with_navx(mut self, pty: InProcessNavx) -> Self {
        self.navx = Some(pty);
        self
    }

    fn pump_navx(&mut self, robot: &mut SimRobot) {
        if let Some(pty) = self.navx.as_mut() {
            robot.with_navx(|dev, now, heading| pty.pump(dev, now, heading));
        }
    }

    fn flush(&mut self, robot: &mut SimRobot) -> bool {
        let frames = robot.take_outgoing();
        let any = !frames.is_empty();
        for f in &frames {
            // A full or closed hub only loses the frame, as on a real bus.
            let _ = self.bus.send(f);
        }
        any
    }
}

impl Ticker for SimNode {
    fn on_wait(&mut self, clock: &ManualClock, deadline: Duration) {
        let handle = self.robot.clone();
        let mut robot = handle.lock();
        // Catch up with time someone moved by hand.
        robot.advance_to(clock.now());
        self.pump_navx(&mut robot);
        let mut sent = self.flush(&mut robot);
        // Answer what the tool sent, at the current time.
        while let Ok(Some(f)) = self.bus.recv(Duration::ZERO) {
            robot.receive(&f);
        }
        sent |= self.flush(&mut robot);
        if sent {
            return;
        }
        // One physics tick, never past the waiter's deadline.
        let next = robot.next_tick().min(deadline);
        clock.advance_to(next);
        robot.advance_to(clock.now());
        self.pump_navx(&mut robot);
        self.flush(&mut robot);
    }
}

/// A simulated robot on an in-memory hub with a manual clock: everything a test or `--sim`
/// needs.
pub struct InProcessSim {
    /// The tool's endpoint. Its `recv` steps the robot (no sleeping): hand it to the procedure.
    pub bus: MemBus,
    /// The robot: truth, CANcoders, NavX, events.
    pub sim: SimHandle,
    /// The hub, for more endpoints (a second endpoint sees all traffic but does not step the
    /// robot: only waits on [`Self::bus`] do).
    pub hub: MemHub,
    /// The simulated clock (shared by every endpoint).
    pub clock: ManualClock,
    /// The robot's navX: the pseudo-terminal to open it on (`None` when the robot's gyro is not
    /// a navX, or the scenario makes it missing).
    pub navx: Option<NavxPort>,
}

/// Builds `spec` with `scenario` on a fresh in-memory hub with a manual clock at zero.
///
/// ```
/// use std::time::Duration;
/// use swerve_bringup::can::Bus;
/// use swerve_bringup::sim::{in_process, Scenario, SimSpec};
///
/// let mut s = in_process(SimSpec::seed_robot(), &Scenario::default()).unwrap();
/// // Waiting on the tool's bus runs the robot: STATUS_0 frames arrive every 10 ms per SPARK.
/// let f = s.bus.recv(Duration::from_millis(50)).unwrap().unwrap();
/// assert_eq!(f.id() & 0xFFFF_FFC0, 0x0205_B800);
/// assert!(s.bus.now() <= Duration::from_millis(10));
/// ```
pub fn in_process(spec: SimSpec, scenario: &Scenario) -> Result<InProcessSim, SimError> {
    let clock = ManualClock::new();
    let hub = MemHub::new(clock.clone());
    let robot = SimRobot::new(spec, scenario, clock.now())?;
    let has_navx = robot.has_navx();
    let sim = SimHandle::new(robot);
    let mut bus = hub.endpoint("sim");
    let mut node = SimNode::new(sim.clone(), hub.endpoint("sim-robot"));
    let navx = if has_navx {
        let (pty, port) = InProcessNavx::open().map_err(|e| SimError {
            at: "navx".into(),
            message: format!("cannot give the simulated navX a pseudo-terminal: {e}"),
        })?;
        node = node.with_navx(pty);
        Some(port)
    } else {
        None
    };
    bus.set_ticker(node);
    Ok(InProcessSim {
        bus,
        sim,
        hub,
        clock,
        navx,
    })
}

/// A simulated robot running in real time in its own thread, on an in-memory hub with a
/// monotonic clock: for interactive faces (the drive TUI with `--sim`), where time must pass
/// whether or not the tool is waiting. Dropping it stops the thread.
pub struct RealtimeSim {
    /// The tool's endpoint (real-time `recv` blocks until a frame or the timeout).
    pub bus: MemBus,
    /// The robot: truth, CANcoders, NavX, events.
    pub sim: SimHandle,
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<(), BusError>>>,
}

impl RealtimeSim {
    /// Starts `spec` with `scenario` in a thread.
    pub fn start(spec: SimSpec, scenario: &Scenario) -> Result<Self, SimError> {
        let hub = MemHub::new(crate::can::clock::Clock::monotonic());
        let bus = hub.endpoint("sim");
        let mut robot_bus = hub.endpoint("sim-robot");
        let sim = SimHandle::new(SimRobot::new(spec, scenario, robot_bus.now())?);
        let stop = Arc::new(AtomicBool::new(false));
        let thread = {
            let (sim, stop) = (sim.clone(), Arc::clone(&stop));
            std::thread::Builder::new()
                .name("swerve-sim".into())
                .spawn(move || run_realtime(&sim, &mut robot_bus, &stop, None, |_, _| {}))
                .map_err(|e| SimError {
                    at: "simulator".into(),
                    message: format!("cannot start its thread: {e}"),
                })?
        };
        Ok(Self {
            bus,
            sim,
            stop,
            thread: Some(thread),
        })
    }

    /// Stops the robot and returns how its thread ended (a bus error, or `Ok`).
    pub fn stop(mut self) -> Result<(), BusError> {
        self.shutdown()
    }

    fn shutdown(&mut self) -> Result<(), BusError> {
        self.stop.store(true, Ordering::SeqCst);
        match self.thread.take().map(std::thread::JoinHandle::join) {
            Some(Ok(r)) => r,
            Some(Err(panic)) => std::panic::resume_unwind(panic),
            None => Ok(()),
        }
    }
}

impl Drop for RealtimeSim {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// How far behind the bus clock the real-time runner may fall before it says so (at most once a
/// second, with the worst lag).
pub const STALL_WARNING: Duration = Duration::from_millis(50);

/// The longest the real-time runner sleeps without looking at its stop flag (a robot always
/// has a frame due sooner; this bounds a robot with nothing on the bus at all).
pub const MAX_SLEEP: Duration = Duration::from_millis(100);

/// Plays the robot in real time on `bus` until `stop` is set (or the bus clock reaches
/// `until`), calling `on_event` for everything worth telling a person (devices up, heartbeat
/// fresh/stale, setpoints received).
///
/// The robot's clock is the bus's clock. It waits for the next event, never polling: it blocks
/// on the bus until the earliest of the robot's next due frame ([`SimRobot::next_wake`]), an
/// incoming frame, or `until`; then it runs the physics up to the bus's time in its fixed 1 ms
/// ticks ([`SimRobot::advance_to`]), so a resting robot costs one wake-up per frame it sends and
/// the results are those of ticking every millisecond. Frames are answered as they arrive.
/// Returns when stopped, or with the bus error that ended it.
pub fn run_realtime<B: Bus + ?Sized>(
    robot: &SimHandle,
    bus: &mut B,
    stop: &AtomicBool,
    until: Option<Duration>,
    mut on_event: impl FnMut(Duration, &SimEvent),
) -> Result<(), BusError> {
    let send_all = |bus: &mut B, frames: Vec<Frame>| -> Result<(), BusError> {
        for f in &frames {
            match bus.send(f) {
                // A full transmit queue drops the frame, as a device's would.
                Ok(()) | Err(BusError::QueueFull { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        Ok(())
    };
    let mut last_warning: Option<Duration> = None;
    let mut worst = Duration::ZERO;
    // When the robot next has something to send; the runner sleeps until then.
    let mut wake = Duration::ZERO;
    let mut navx_unplug_told = false;
    loop {
        let now = bus.now();
        if stop.load(Ordering::SeqCst) || until.is_some_and(|t| now >= t) {
            // The robot's time ends where the bus's did, as if it had ticked all along.
            let frames = {
                let mut r = robot.lock();
                r.advance_to(until.map_or(now, |t| now.min(t)));
                r.take_outgoing()
            };
            return send_all(bus, frames);
        }
        if now >= wake {
            let (frames, events) = {
                let mut r = robot.lock();
                // How late this wake-up is: the time the robot was due, against the bus.
                let lag = now.saturating_sub(wake.max(r.now()));
                if lag > STALL_WARNING && r.now() > Duration::ZERO {
                    worst = worst.max(lag);
                }
                // At most one warning a second, with the worst lag since the last one.
                if worst > Duration::ZERO
                    && last_warning.is_none_or(|t| now.saturating_sub(t) >= Duration::from_secs(1))
                {
                    r.note(SimEvent::Stalled(worst));
                    last_warning = Some(now);
                    worst = Duration::ZERO;
                }
                r.advance_to(now);
                wake = r.next_wake();
                let (packets, unplugged) = r.navx_pending();
                if packets || (unplugged && !navx_unplug_told) {
                    navx_unplug_told |= unplugged;
                    robot.wake_navx();
                }
                (r.take_outgoing(), r.take_events())
            };
            for e in &events {
                on_event(now, e);
            }
            send_all(bus, frames)?;
        }
        let mut deadline = wake.min(now + MAX_SLEEP);
        if let Some(t) = until {
            deadline = deadline.min(t);
        }
        if let Some(f) = bus.recv(deadline.saturating_sub(bus.now()))? {
            let (frames, events) = {
                let mut r = robot.lock();
                r.advance_to(bus.now());
                r.receive(&f);
                // An answer may be deferred, or a schedule changed (status periods).
                wake = wake.min(r.next_wake());
                (r.take_outgoing(), r.take_events())
            };
            for e in &events {
                on_event(bus.now(), e);
            }
            send_all(bus, frames)?;
        }
    }
}

/// Why a simulated robot could not be set up for `--sim` / `swerve sim`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SetupError {
    /// The scenario file is unreadable or invalid (`file:line:col: …`).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The scenario names something the robot does not have (`file:line:col: …`).
    #[error(transparent)]
    Robot(#[from] SimError),
    /// The profile describes hardware the simulator does not model.
    #[error("{0}")]
    Unsupported(String),
}

/// The robot to simulate: the profile's, or the seed robot without one; plus warnings about
/// what is simulated approximately.
pub fn spec_for(profile: Option<&Profile>) -> Result<(SimSpec, Vec<String>), SetupError> {
    match profile {
        Some(p) => SimSpec::from_profile(p).map_err(SetupError::Unsupported),
        None => Ok((SimSpec::seed_robot(), Vec::new())),
    }
}

/// Builds the robot for `swerve sim`: the profile's robot (or the seed robot) with the
/// scenario at `scenario` (or a healthy robot, seed 0), powered up at `now`.
pub fn build(
    profile: Option<&Profile>,
    scenario: Option<&Path>,
    now: Duration,
) -> Result<(SimRobot, Vec<String>), SetupError> {
    let (spec, warnings) = spec_for(profile)?;
    let scenario = match scenario {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    };
    Ok((SimRobot::new(spec, &scenario, now)?, warnings))
}

/// What every bus-using command's `--sim [--scenario S]` builds: the profile's robot (or the seed
/// robot) with the scenario, in-process on a manual clock ([`in_process`]). The returned
/// warnings say what is simulated approximately.
pub fn in_process_for(
    profile: Option<&Profile>,
    scenario: Option<&Path>,
) -> Result<(InProcessSim, Vec<String>), SetupError> {
    let (spec, warnings) = spec_for(profile)?;
    let scenario = match scenario {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default(),
    };
    Ok((in_process(spec, &scenario)?, warnings))
}
