//! The safety model every procedure that moves anything goes through: [`ArmGuard`].
//!
//! Rules (GUIDE.md "Safety", issue 6 "Safety model"):
//! * **Disarmed by default.** A guard starts disarmed; [`ArmGuard::arm`] is a deliberate call
//!   (`--arm` on the command line, a key in the TUI). While disarmed the guard never sends a
//!   heartbeat, so no SPARK output can be enabled through it.
//! * **The heartbeat comes only from the control loop.** [`ArmGuard::heartbeat`] sends one
//!   `SECONDARY_HEARTBEAT` (REV-Specs: bit *n* enables the SPARK with CAN ID *n*; a SPARK disables
//!   its output 100 ms after the last one, frc-docs "If 100 ms has passed…") and is meant to be
//!   called once per loop cycle. There is no thread and no kernel cyclic sender: a stalled loop
//!   stops the heartbeat, and the devices time out by themselves. A loop that calls `heartbeat`
//!   more than [`STALL_LIMIT`] after the previous call is treated as stalled: the guard disarms
//!   instead of sending (so a late heartbeat never re-enables a robot that should have stopped).
//! * **Never the roboRIO heartbeat.** Every frame sent through the guard is checked with
//!   [`roborio::check_transmit`]; `0x01011840` is refused with an error, never sent.
//! * **A roboRIO on the bus refuses arming.** Every frame received through the guard is watched;
//!   a roboRIO universal heartbeat latches [`ArmGuard::roborio_seen`], refuses [`ArmGuard::arm`]
//!   and disarms at once if the guard was armed. [`ArmGuard::arm`] first listens for
//!   [`ARM_LISTEN`] (the heartbeat runs every 20 ms, so five periods) so a roboRIO that is
//!   simply not yet seen is still caught.
//! * **Stopping is always safe.** [`ArmGuard::disarm`], Ctrl-C / SIGTERM (through a
//!   [`StopFlag`], checked by [`ArmGuard::heartbeat`]), a panic and plain `Drop` all send a
//!   neutral (duty-cycle 0) setpoint to every SPARK the guard controls and an all-zero secondary
//!   heartbeat, which disables REV SPARKs at once rather than after the 100 ms timeout.
//!
//! * **Silence while armed disarms.** A corner whose SPARK still obeys the heartbeat but whose
//!   status frames no longer arrive (a transmit fault, a half-broken cable, a bus-off adapter on
//!   our side) is a corner nobody observes: the loop would keep commanding it blind. Every
//!   procedure that moves watches the age of each device's samples through
//!   [`Rig::watch`](super::rig::Rig::watch); one silent for longer than its [`stale_limit`]
//!   disarms with [`DisarmReason::DeviceSilent`] and a [`SilentDevice`] naming it.
//!
//! * **The Talon FX enable, the same model.** A Talon FX outside FRC drives only while the
//!   process feeds Phoenix 6's non-FRC enable (`c_ctre_phoenix6_unmanaged_feed_enable`,
//!   TALONFX.md §2). A guard given the profile's Talons ([`ArmGuard::with_talons`]) feeds it in
//!   [`ArmGuard::heartbeat`] and nowhere else, for [`TALON_ENABLE_TIMEOUT`] each time, so a
//!   stalled loop lets the Talons disable themselves exactly as a SPARK does without its
//!   heartbeat; every disarm (and `Drop`, so a panic too) feeds 0 — "disable at once" — and
//!   sends `NeutralOut` to each Talon, beside the SPARKs' neutral. A roboRIO refuses arming for
//!   both: an FRC-locked Talon would take the Driver Station's enable instead of ours.
//!
//! The guard *is* a [`Bus`]: a procedure hands it out instead of the raw bus, so every frame in
//! either direction passes the checks above. Frames it reads while listening before arming are
//! kept and returned by the next `recv`, so nothing is lost.

use std::collections::VecDeque;
use std::fmt;
use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crate::can::{Bus, BusError, Frame};
use crate::devices::ctre_phoenix::CtreError;
use crate::devices::ctre_phoenix::FirmwareVersion;
use crate::devices::ctre_phoenix::talonfx::{
    Control, FrcLock, TalonFxBackend, TalonFxConfig, TalonFxFaults, TalonFxStatus,
};
use crate::devices::rev::{SetpointKind, SparkMessage};
use crate::devices::roborio;

/// How long [`ArmGuard::arm`] listens for a roboRIO heartbeat before it arms (five of its 20 ms
/// periods).
pub const ARM_LISTEN: Duration = Duration::from_millis(100);

/// A loop that calls [`ArmGuard::heartbeat`] this long after the previous call has stalled; the
/// guard disarms instead of sending (issue 6: "a loop stalled > 60 ms disarms itself").
pub const STALL_LIMIT: Duration = Duration::from_millis(60);

/// How often a motion loop should call [`ArmGuard::heartbeat`] at most (REV's own libraries
/// send the heartbeat every 20 ms; the SPARK times out at 100 ms).
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(20);

/// How long one feed of the Talon FX's non-FRC enable lasts. CTRE's examples feed 100 ms every
/// 10–20 ms (TALONFX.md §2: `feed_enable(0.100)`); 100 ms is also the SPARK's own heartbeat
/// timeout (frc-docs), so both vendors' motors stop the same time after the loop does. It is
/// longer than [`STALL_LIMIT`] (a loop the guard still calls on time never lets it lapse) and no
/// longer than the shortest stale limit ([`STALE_FLOOR`]): a Talon never outlives the watch.
pub const TALON_ENABLE_TIMEOUT: Duration = Duration::from_millis(100);

/// How long `probe`'s FRC-lock check feeds the enable, with `NeutralOut` as the only control,
/// waiting for `DeviceEnable` ([`ArmGuard::probe_talon_enable`]).
pub const FRC_LOCK_WINDOW: Duration = Duration::from_millis(300);

/// The least time a device may stay silent while armed before the procedure disarms.
///
/// Why 250 ms and not less: REV's SPARK disables itself 100 ms after the last heartbeat
/// (frc-docs, "If 100 ms has passed…"), so the motors are already safe when *our* loop stops;
/// what this limit protects against is a corner that still obeys but that nobody observes (its
/// status frames lost). Against that, a quarter of a second of blind motion on blocks is safe,
/// while a limit near the frames' own period trips on scheduling jitter: a flat 100 ms tripped
/// falsely in the qemu VM suite on a loaded host ("encoder silent 111 ms"), where the simulator
/// and the tool are both starved of CPU for a few periods at a time.
pub const STALE_FLOOR: Duration = Duration::from_millis(250);

/// A device is silent after missing this many of its status periods (and at least
/// [`STALE_FLOOR`]): one lost or late frame is normal on a busy bus, five in a row are not.
pub const STALE_PERIODS: u32 = 5;

/// The stale limit of a device that reports every `period`: `max(5 · period, 250 ms)`.
/// SPARK `STATUS_2` at REV's default 20 ms → 250 ms; a 100 ms status period → 500 ms.
#[must_use]
pub fn stale_limit(period: Duration) -> Duration {
    period.saturating_mul(STALE_PERIODS).max(STALE_FLOOR)
}

/// A device that went silent while a procedure watched it ([`DisarmReason::DeviceSilent`]).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct SilentDevice {
    /// The corner it belongs to (`None`: the gyro).
    pub corner: Option<String>,
    /// What it is, in the profile's words: `front_left.drive (SPARK 7)`, `gyro (navx)`.
    pub device: String,
    /// How long nothing was heard from it (since it was last heard, or since the watch began
    /// when it was never heard), ms.
    pub silent_ms: u64,
    /// Its stale limit, ms.
    pub limit_ms: u64,
    /// Whether it was ever heard (before or since the watch began).
    pub heard: bool,
}

impl fmt::Display for SilentDevice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.heard {
            write!(
                f,
                "{} silent for {} ms (stale limit {} ms)",
                self.device, self.silent_ms, self.limit_ms
            )
        } else {
            write!(
                f,
                "{}: nothing heard from it (stale limit {} ms)",
                self.device, self.limit_ms
            )
        }
    }
}

/// A process-wide "stop now" flag, set by Ctrl-C or SIGTERM once [`StopFlag::install`] has run,
/// or by hand (a TUI e-stop, a test).
#[derive(Debug, Clone, Default)]
pub struct StopFlag(Arc<AtomicBool>);

static SIGNAL_FLAG: OnceLock<StopFlag> = OnceLock::new();

impl StopFlag {
    /// A fresh flag, not connected to any signal.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The process's signal flag: Ctrl-C (SIGINT), SIGTERM and SIGHUP set it. The handler is
    /// installed on the first call; later calls return the same flag. If a handler cannot be
    /// installed (another library owns the signals) the flag still works when set by hand, and
    /// the returned error says why Ctrl-C will not be caught.
    pub fn install() -> Result<Self, String> {
        if let Some(f) = SIGNAL_FLAG.get() {
            return Ok(f.clone());
        }
        let flag = SIGNAL_FLAG.get_or_init(Self::new).clone();
        let f = flag.clone();
        ctrlc::set_handler(move || f.set())
            .map_err(|e| format!("cannot install the Ctrl-C/SIGTERM handler: {e}"))?;
        Ok(flag)
    }

    /// Requests a stop.
    pub fn set(&self) {
        self.0.store(true, Ordering::SeqCst);
    }

    /// Whether a stop was requested.
    #[must_use]
    pub fn is_set(&self) -> bool {
        self.0.load(Ordering::SeqCst)
    }
}

/// Why the guard is (or went) disarmed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DisarmReason {
    /// Never armed.
    NotArmed,
    /// The procedure finished, or the user disarmed.
    Requested,
    /// A latched emergency stop (Space in the TUI).
    EStop,
    /// Ctrl-C, SIGTERM or SIGHUP.
    Signal,
    /// The control loop stalled longer than [`STALL_LIMIT`].
    Stalled,
    /// A roboRIO heartbeat appeared on the bus.
    Roborio,
    /// Input went silent (keyboard > 250 ms, gamepad disconnected), or the terminal lost focus.
    InputLost,
    /// The bus failed.
    BusError,
    /// A watched device (a motor controller's status, an absolute encoder, the gyro) was
    /// silent longer than its [`stale_limit`].
    DeviceSilent,
    /// A spin position loop turned its module away from its target (`drive`'s runaway stop:
    /// the spin motor inverted against the sensor its loop closes on).
    Runaway,
    /// The guard was dropped (end of procedure, panic).
    Dropped,
}

impl fmt::Display for DisarmReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::NotArmed => "not armed",
            Self::Requested => "disarmed",
            Self::EStop => "emergency stop",
            Self::Signal => "interrupted (Ctrl-C / SIGTERM)",
            Self::Stalled => "control loop stalled (> 60 ms)",
            Self::Roborio => "a roboRIO heartbeat is on the bus",
            Self::InputLost => "input lost",
            Self::BusError => "bus error",
            Self::DeviceSilent => "a device went silent",
            Self::Runaway => "a spin loop ran away",
            Self::Dropped => "stopped",
        })
    }
}

/// Why arming was refused, or why a send was refused.
#[derive(Debug, thiserror::Error)]
pub enum SafetyError {
    /// A roboRIO heartbeat is (or was) on the bus.
    #[error(
        "refusing to arm: a roboRIO heartbeat (0x01011840) is on the bus. SPARKs that have seen \
         it ignore the bench heartbeat until power-cycled: unplug or power off the roboRIO, \
         then power-cycle the SPARKs (`swerve doctor` listens for one before you start)"
    )]
    RoborioPresent,
    /// The stop flag (Ctrl-C, SIGTERM, e-stop) is set.
    #[error("refusing to arm: stop requested ({0})")]
    Stopped(DisarmReason),
    /// The guard is not armed (a heartbeat or motion command was refused).
    #[error("not armed: {0}")]
    NotArmed(DisarmReason),
    /// The frame is the roboRIO heartbeat: never transmitted.
    #[error(transparent)]
    Forbidden(#[from] roborio::ForbiddenTransmit),
    #[error(transparent)]
    Bus(#[from] BusError),
    /// CTRE's runtime refused the Talon FX enable or a control request.
    #[error("Talon FX: {0}")]
    Talon(#[from] CtreError),
}

/// Armed or not, and why not.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(tag = "state", content = "reason", rename_all = "snake_case")]
pub enum ArmState {
    Armed,
    Disarmed(DisarmReason),
}

impl ArmState {
    #[must_use]
    pub const fn is_armed(self) -> bool {
        matches!(self, Self::Armed)
    }
}

/// The safety guard around a bus: see the [module documentation](self).
pub struct ArmGuard<'a> {
    bus: &'a mut dyn Bus,
    sparks: Vec<u8>,
    mask: u64,
    state: ArmState,
    stop: StopFlag,
    last_heartbeat: Option<Duration>,
    roborio_seen: Option<Duration>,
    pending: VecDeque<Frame>,
    heartbeats_sent: u64,
    neutral_sent: u64,
    ever_armed: bool,
    talons: Option<&'a mut dyn TalonFxBackend>,
    talon_ids: Vec<u8>,
    enable_feeds: u64,
}

impl fmt::Debug for ArmGuard<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ArmGuard")
            .field("bus", &self.bus.name())
            .field("sparks", &self.sparks)
            .field("state", &self.state)
            .field("roborio_seen", &self.roborio_seen)
            .field("talons", &self.talon_ids)
            .finish_non_exhaustive()
    }
}

impl<'a> ArmGuard<'a> {
    /// A disarmed guard on `bus` that may enable exactly the SPARKs with the CAN IDs `sparks`
    /// (0–62), watching `stop`.
    pub fn new(bus: &'a mut dyn Bus, sparks: &[u8], stop: StopFlag) -> Self {
        let mut ids: Vec<u8> = sparks.iter().copied().filter(|&d| d < 63).collect();
        ids.sort_unstable();
        ids.dedup();
        let mask = ids.iter().fold(0u64, |m, &d| m | (1u64 << d));
        Self {
            bus,
            sparks: ids,
            mask,
            state: ArmState::Disarmed(DisarmReason::NotArmed),
            stop,
            last_heartbeat: None,
            roborio_seen: None,
            pending: VecDeque::new(),
            heartbeats_sent: 0,
            neutral_sent: 0,
            ever_armed: false,
            talons: None,
            talon_ids: Vec::new(),
            enable_feeds: 0,
        }
    }

    /// The guard also enables the Talon FXs with the CAN IDs `ids` (0–62) through `backend`:
    /// their enable is fed by [`Self::heartbeat`] only, and every disarm feeds 0 and sends them
    /// `NeutralOut` (the [module documentation](self)).
    #[must_use]
    pub fn with_talons(mut self, backend: &'a mut dyn TalonFxBackend, ids: &[u8]) -> Self {
        let mut ids: Vec<u8> = ids.iter().copied().filter(|&d| d < 63).collect();
        ids.sort_unstable();
        ids.dedup();
        self.talons = Some(backend);
        self.talon_ids = ids;
        self
    }

    /// The Talon FXs this guard controls.
    #[must_use]
    pub fn talon_ids(&self) -> &[u8] {
        &self.talon_ids
    }

    /// Whether the guard has a Talon FX backend.
    #[must_use]
    pub fn has_talons(&self) -> bool {
        self.talons.is_some()
    }

    /// Times the Talon FX enable was fed (each armed heartbeat).
    #[must_use]
    pub const fn enable_feeds(&self) -> u64 {
        self.enable_feeds
    }

    /// The Talon FX backend for everything but the enable: status, faults, configuration. The
    /// enable itself is this module's alone, and motion requests go through
    /// [`Self::talon_control`].
    pub fn talon_port(&mut self) -> Option<TalonPort<'_>> {
        self.talons.as_deref_mut().map(|b| TalonPort { b })
    }

    /// Sends a control request to Talon FX `id`: `NeutralOut` always, anything else only while
    /// armed (as [`Self::command`] for frames).
    pub fn talon_control(&mut self, id: u8, control: Control) -> Result<(), SafetyError> {
        if control != Control::Neutral
            && let ArmState::Disarmed(r) = self.state
        {
            return Err(SafetyError::NotArmed(r));
        }
        let Some(b) = self.talons.as_deref_mut() else {
            return Err(SafetyError::Talon(CtreError::Unsupported(format!(
                "Talon FX {id}: no Talon FX backend (CTRE's Phoenix 6 runtime) is available"
            ))));
        };
        b.set_control(id, control)?;
        Ok(())
    }

    /// `probe`'s behavioural FRC-lock check: feeds the enable for [`FRC_LOCK_WINDOW`] (bus
    /// clock) with `NeutralOut` as every listed Talon's only request, and says which Talons
    /// reported `DeviceEnable` meanwhile (`None`: its status could not be read). Then feeds 0.
    ///
    /// Why this cannot move anything: a Talon enabled with `NeutralOut` applies no output (its
    /// neutral mode, brake or coast, is what it does disabled as well, TALONFX.md §1(b)); the
    /// request is sent before the first feed and again each period, and nothing else may be
    /// sent meanwhile (the guard is not armed, so [`Self::talon_control`] refuses anything but
    /// neutral). Refused while armed, with a roboRIO on the bus (an FRC-locked Talon would
    /// follow the Driver Station instead), or with a stop requested; when either comes during
    /// the window, the window ends at once (no further feed, then fed 0) and the check is an
    /// error, not a verdict.
    pub fn probe_talon_enable(&mut self, ids: &[u8]) -> Result<Vec<Option<bool>>, SafetyError> {
        if self.is_armed() {
            return Err(SafetyError::NotArmed(DisarmReason::Requested));
        }
        if self.roborio_seen.is_some() {
            return Err(SafetyError::RoborioPresent);
        }
        if self.stop.is_set() {
            return Err(SafetyError::Stopped(DisarmReason::Signal));
        }
        let mut seen: Vec<Option<bool>> = vec![None; ids.len()];
        if self.talons.is_none() {
            return Ok(seen);
        }
        let deadline = self.bus.now() + FRC_LOCK_WINDOW;
        let result = 'window: loop {
            // A stop or a roboRIO that came during the last wait: no further feed.
            if let Err(e) = self.frc_lock_interrupted() {
                break Err(e);
            }
            let Some(b) = self.talons.as_deref_mut() else {
                break Ok(());
            };
            // The enable is process-wide: every Talon this guard knows is held in neutral, not
            // only the ones tested.
            for &id in self.talon_ids.iter().chain(ids) {
                let _ = b.set_control(id, Control::Neutral);
            }
            if let Err(e) = b.feed_enable(TALON_ENABLE_TIMEOUT) {
                break Err(SafetyError::Talon(e));
            }
            for (i, &id) in ids.iter().enumerate() {
                if let Ok(st) = b.status(id) {
                    seen[i] = Some(seen[i].unwrap_or(false) || st.device_enabled);
                }
            }
            if let Err(e) = self.frc_lock_interrupted() {
                break Err(e);
            }
            let now = self.bus.now();
            if now >= deadline {
                break Ok(());
            }
            let until = (now + HEARTBEAT_PERIOD).min(deadline);
            while self.bus.now() < until {
                match self.bus.recv(until.saturating_sub(self.bus.now())) {
                    Ok(Some(f)) => {
                        self.observe(&f);
                        self.pending.push_back(f);
                        // A roboRIO heard mid-window ends it now, not at the next feed.
                        if let Err(e) = self.frc_lock_interrupted() {
                            break 'window Err(e);
                        }
                    }
                    Ok(None) => break,
                    Err(e) => break 'window Err(e.into()),
                }
            }
        };
        self.talons_off();
        result.map(|()| seen)
    }

    /// Why the FRC-lock window must end before its time: a roboRIO heard (a locked Talon would
    /// follow its Driver Station) or a stop requested. The check then gives no verdict: a Talon
    /// slow to report `DeviceEnable` would read as locked after a window cut short.
    fn frc_lock_interrupted(&self) -> Result<(), SafetyError> {
        if self.roborio_seen.is_some() {
            return Err(SafetyError::RoborioPresent);
        }
        if self.stop.is_set() {
            return Err(SafetyError::Stopped(DisarmReason::Signal));
        }
        Ok(())
    }

    /// The SPARKs this guard controls.
    #[must_use]
    pub fn sparks(&self) -> &[u8] {
        &self.sparks
    }

    #[must_use]
    pub const fn state(&self) -> ArmState {
        self.state
    }

    #[must_use]
    pub const fn is_armed(&self) -> bool {
        self.state.is_armed()
    }

    /// When a roboRIO heartbeat was first seen through this guard (bus clock).
    #[must_use]
    pub const fn roborio_seen(&self) -> Option<Duration> {
        self.roborio_seen
    }

    /// Heartbeats sent so far.
    #[must_use]
    pub const fn heartbeats_sent(&self) -> u64 {
        self.heartbeats_sent
    }

    /// Times the neutral frames were sent (each disarm after arming, and on drop).
    #[must_use]
    pub const fn neutral_sent(&self) -> u64 {
        self.neutral_sent
    }

    /// The stop flag this guard watches.
    #[must_use]
    pub fn stop_flag(&self) -> &StopFlag {
        &self.stop
    }

    /// Arms: listens [`ARM_LISTEN`] for a roboRIO heartbeat (keeping every frame for later
    /// `recv`s), refuses if one was ever seen or a stop is requested, then sends the first
    /// heartbeat. Arming an armed guard is a no-op.
    pub fn arm(&mut self) -> Result<(), SafetyError> {
        if self.is_armed() {
            return Ok(());
        }
        if self.stop.is_set() {
            return Err(SafetyError::Stopped(DisarmReason::Signal));
        }
        let deadline = self.bus.now() + ARM_LISTEN;
        loop {
            let now = self.bus.now();
            if now >= deadline || self.roborio_seen.is_some() {
                break;
            }
            if let Some(f) = self.bus.recv(deadline.saturating_sub(now))? {
                self.observe(&f);
                self.pending.push_back(f);
            }
        }
        if self.roborio_seen.is_some() {
            return Err(SafetyError::RoborioPresent);
        }
        if self.stop.is_set() {
            return Err(SafetyError::Stopped(DisarmReason::Signal));
        }
        self.state = ArmState::Armed;
        self.ever_armed = true;
        self.last_heartbeat = None;
        self.heartbeat()?;
        Ok(())
    }

    /// Disarms (if armed): neutral setpoints to every controlled SPARK and an all-zero
    /// heartbeat. Safe to call any number of times.
    pub fn disarm(&mut self, reason: DisarmReason) {
        if self.is_armed() {
            self.state = ArmState::Disarmed(reason);
            self.send_neutral();
        } else if let ArmState::Disarmed(DisarmReason::NotArmed) = self.state
            && reason != DisarmReason::Dropped
        {
            self.state = ArmState::Disarmed(reason);
        }
    }

    /// One control-loop heartbeat. Armed: checks the stop flag and the stall limit, then sends
    /// `SECONDARY_HEARTBEAT` for the controlled SPARKs. Returns `Err(NotArmed(reason))` when the
    /// guard is (or just became) disarmed, so the loop knows to stop commanding motion.
    pub fn heartbeat(&mut self) -> Result<(), SafetyError> {
        if let ArmState::Disarmed(r) = self.state {
            return Err(SafetyError::NotArmed(r));
        }
        if self.stop.is_set() {
            self.disarm(DisarmReason::Signal);
            return Err(SafetyError::NotArmed(DisarmReason::Signal));
        }
        let now = self.bus.now();
        if let Some(last) = self.last_heartbeat
            && now.saturating_sub(last) > STALL_LIMIT
        {
            self.disarm(DisarmReason::Stalled);
            return Err(SafetyError::NotArmed(DisarmReason::Stalled));
        }
        let Ok(frame) = (SparkMessage::SecondaryHeartbeat {
            enabled_sparks: self.mask,
        })
        .encode(0) else {
            self.disarm(DisarmReason::BusError);
            return Err(SafetyError::NotArmed(DisarmReason::BusError));
        };
        if let Err(e) = self.bus.send(&frame) {
            match e {
                // A full queue loses one heartbeat; the next cycle sends another.
                BusError::QueueFull { .. } => {}
                e => {
                    self.disarm(DisarmReason::BusError);
                    return Err(e.into());
                }
            }
        } else {
            self.heartbeats_sent += 1;
        }
        if let Some(b) = self.talons.as_deref_mut() {
            if let Err(e) = b.feed_enable(TALON_ENABLE_TIMEOUT) {
                self.disarm(DisarmReason::BusError);
                return Err(e.into());
            }
            self.enable_feeds += 1;
        }
        self.last_heartbeat = Some(now);
        Ok(())
    }

    /// Whether a heartbeat now would find the loop stalled (more than [`STALL_LIMIT`] since the
    /// previous one): a stalled loop is reported as such, not as the devices it did not read.
    #[must_use]
    pub fn stalled(&self) -> bool {
        self.is_armed()
            && self
                .last_heartbeat
                .is_some_and(|last| self.bus.now().saturating_sub(last) > STALL_LIMIT)
    }

    /// Sends a motion command (only while armed; neutral setpoints are always allowed).
    pub fn command(&mut self, frame: &Frame) -> Result<(), SafetyError> {
        if let ArmState::Disarmed(r) = self.state {
            return Err(SafetyError::NotArmed(r));
        }
        self.checked_send(frame)
    }

    fn checked_send(&mut self, frame: &Frame) -> Result<(), SafetyError> {
        roborio::check_transmit(frame)?;
        self.bus.send(frame)?;
        Ok(())
    }

    fn send_neutral(&mut self) {
        // Best effort: a failing bus cannot be helped here, and the SPARKs time out anyway.
        for &id in &self.sparks {
            if let Ok(f) = SparkMessage::setpoint(SetpointKind::DutyCycle, 0.0).encode(id) {
                let _ = self.bus.send(&f);
            }
        }
        if let Ok(f) = (SparkMessage::SecondaryHeartbeat { enabled_sparks: 0 }).encode(0) {
            let _ = self.bus.send(&f);
        }
        self.talons_off();
        self.neutral_sent += 1;
    }

    /// The Talons' half of neutral: the enable fed 0 (they disable at once, not after the
    /// timeout) and `NeutralOut` to each. Best effort, like the SPARKs' frames.
    fn talons_off(&mut self) {
        if let Some(b) = self.talons.as_deref_mut() {
            let _ = b.feed_enable(Duration::ZERO);
            for &id in &self.talon_ids {
                let _ = b.set_control(id, Control::Neutral);
            }
        }
    }

    fn observe(&mut self, f: &Frame) {
        if roborio::is_heartbeat_frame(f) {
            if self.roborio_seen.is_none() {
                self.roborio_seen = Some(self.bus.now());
            }
            self.disarm(DisarmReason::Roborio);
        }
    }
}

/// The Talon FX backend without its enable ([`ArmGuard::talon_port`]).
pub struct TalonPort<'g> {
    b: &'g mut dyn TalonFxBackend,
}

impl fmt::Debug for TalonPort<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("TalonPort")
            .field("backend", &self.b.name())
            .finish()
    }
}

impl TalonPort<'_> {
    #[must_use]
    pub fn name(&self) -> &str {
        self.b.name()
    }

    /// The backend's clock (the one statuses are stamped on).
    #[must_use]
    pub fn now(&self) -> Duration {
        self.b.now()
    }

    pub fn status(&mut self, id: u8) -> Result<TalonFxStatus, CtreError> {
        self.b.status(id)
    }

    pub fn faults(&mut self, id: u8) -> Result<TalonFxFaults, CtreError> {
        self.b.faults(id)
    }

    pub fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.b.firmware(id)
    }

    pub fn frc_lock(&mut self, id: u8) -> FrcLock {
        self.b.frc_lock(id)
    }

    pub fn read_config(&mut self, id: u8) -> Result<TalonFxConfig, CtreError> {
        self.b.read_config(id)
    }

    pub fn apply_config(&mut self, id: u8, config: &TalonFxConfig) -> Result<(), CtreError> {
        self.b.apply_config(id, config)
    }

    pub fn set_position(&mut self, id: u8, position_rot: f64) -> Result<(), CtreError> {
        self.b.set_position(id, position_rot)
    }
}

impl Bus for ArmGuard<'_> {
    /// Sends any frame except the roboRIO heartbeat (refused with an `Io` error of kind
    /// `PermissionDenied`, naming it). Motion loops should prefer [`ArmGuard::command`], which
    /// also refuses while disarmed.
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        if let Err(e) = roborio::check_transmit(frame) {
            return Err(BusError::Io {
                iface: self.bus.name().to_string(),
                source: std::io::Error::new(std::io::ErrorKind::PermissionDenied, e.to_string()),
            });
        }
        self.bus.send(frame)
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError> {
        if let Some(f) = self.pending.pop_front() {
            return Ok(Some(f));
        }
        let f = self.bus.recv(timeout)?;
        if let Some(f) = &f {
            self.observe(f);
        }
        Ok(f)
    }

    fn now(&self) -> Duration {
        self.bus.now()
    }

    fn name(&self) -> &str {
        self.bus.name()
    }
}

impl Drop for ArmGuard<'_> {
    fn drop(&mut self) {
        if self.is_armed() {
            self.disarm(DisarmReason::Dropped);
        } else if self.ever_armed {
            // Already neutral once; once more costs nothing and covers a frame lost on the bus.
            self.send_neutral();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::{ManualClock, MemHub};
    use crate::devices::rev;

    fn hub() -> (MemHub, crate::can::MemBus, crate::can::MemBus) {
        let hub = MemHub::new(ManualClock::new());
        let tool = hub.endpoint("tool");
        let spy = hub.endpoint("spy");
        (hub, tool, spy)
    }

    fn drain(spy: &mut crate::can::MemBus) -> Vec<Frame> {
        let mut v = Vec::new();
        while let Ok(Some(f)) = spy.recv(Duration::ZERO) {
            v.push(f);
        }
        v
    }

    fn heartbeat_mask(f: &Frame) -> Option<u64> {
        match rev::decode(f).ok()?.message {
            SparkMessage::SecondaryHeartbeat { enabled_sparks } => Some(enabled_sparks),
            _ => None,
        }
    }

    #[test]
    fn starts_disarmed_and_never_heartbeats_until_armed() {
        let (_hub, mut tool, mut spy) = hub();
        let mut g = ArmGuard::new(&mut tool, &[2, 4], StopFlag::new());
        assert!(!g.is_armed());
        assert!(matches!(
            g.heartbeat(),
            Err(SafetyError::NotArmed(DisarmReason::NotArmed))
        ));
        let sp = SparkMessage::setpoint(SetpointKind::DutyCycle, 0.5)
            .encode(2)
            .unwrap();
        assert!(g.command(&sp).is_err());
        drop(g);
        assert!(
            drain(&mut spy).is_empty(),
            "a never-armed guard sends nothing"
        );
    }

    #[test]
    fn arm_heartbeats_the_listed_sparks_and_drop_sends_neutral() {
        let (_hub, mut tool, mut spy) = hub();
        let mut g = ArmGuard::new(&mut tool, &[2, 4], StopFlag::new());
        g.arm().unwrap();
        assert_eq!(g.now(), ARM_LISTEN, "arming listens first");
        let sent = drain(&mut spy);
        assert_eq!(sent.len(), 1);
        assert_eq!(heartbeat_mask(&sent[0]), Some((1 << 2) | (1 << 4)));
        drop(g);
        let sent = drain(&mut spy);
        let neutral: Vec<u8> = sent
            .iter()
            .filter_map(|f| match rev::decode(f).ok()? {
                rev::SparkFrame {
                    device,
                    message: SparkMessage::Setpoint(sp),
                } if sp.kind == SetpointKind::DutyCycle && sp.value == 0.0 => Some(device),
                _ => None,
            })
            .collect();
        assert_eq!(neutral, vec![2, 4]);
        assert_eq!(sent.last().and_then(heartbeat_mask), Some(0));
    }

    #[test]
    fn roborio_refuses_arming_and_disarms_an_armed_guard() {
        let (hub, mut tool, _spy) = hub();
        let mut rio = hub.endpoint("rio");
        let hb = Frame::extended(roborio::HEARTBEAT_ID, &[0, 0, 0, 0, 0x10, 0, 0, 0]).unwrap();
        rio.send(&hb).unwrap();
        let mut g = ArmGuard::new(&mut tool, &[2], StopFlag::new());
        assert!(matches!(g.arm(), Err(SafetyError::RoborioPresent)));
        // The heartbeat frame itself is still delivered to the caller.
        assert_eq!(g.recv(Duration::ZERO).unwrap(), Some(hb));
        drop(g);

        let mut tool2 = hub.endpoint("tool2");
        let mut g = ArmGuard::new(&mut tool2, &[2], StopFlag::new());
        g.arm().unwrap();
        rio.send(&hb).unwrap();
        let _ = g.recv(Duration::from_millis(1)).unwrap();
        assert_eq!(g.state(), ArmState::Disarmed(DisarmReason::Roborio));
        assert_eq!(g.neutral_sent(), 1);
        assert!(matches!(g.arm(), Err(SafetyError::RoborioPresent)));
    }

    #[test]
    fn never_transmits_the_roborio_heartbeat() {
        let (_hub, mut tool, mut spy) = hub();
        let mut g = ArmGuard::new(&mut tool, &[2], StopFlag::new());
        let hb = Frame::extended(roborio::HEARTBEAT_ID, &[0; 8]).unwrap();
        assert!(g.send(&hb).is_err());
        g.arm().unwrap();
        assert!(matches!(g.command(&hb), Err(SafetyError::Forbidden(_))));
        drop(g);
        assert!(
            drain(&mut spy)
                .iter()
                .all(|f| !roborio::is_heartbeat_frame(f))
        );
    }

    #[test]
    fn a_stalled_loop_disarms_instead_of_heartbeating() {
        let (hub, mut tool, mut spy) = hub();
        let clock = hub.clock().as_manual().unwrap().clone();
        let mut g = ArmGuard::new(&mut tool, &[2], StopFlag::new());
        g.arm().unwrap();
        clock.advance(Duration::from_millis(20));
        g.heartbeat().unwrap();
        clock.advance(STALL_LIMIT + Duration::from_millis(1));
        assert!(matches!(
            g.heartbeat(),
            Err(SafetyError::NotArmed(DisarmReason::Stalled))
        ));
        assert_eq!(g.heartbeats_sent(), 2);
        let sent = drain(&mut spy);
        assert_eq!(sent.last().and_then(heartbeat_mask), Some(0));
    }

    #[test]
    fn the_stop_flag_refuses_arming_and_disarms() {
        let (_hub, mut tool, _spy) = hub();
        let stop = StopFlag::new();
        let mut g = ArmGuard::new(&mut tool, &[2], stop.clone());
        g.arm().unwrap();
        stop.set();
        assert!(matches!(
            g.heartbeat(),
            Err(SafetyError::NotArmed(DisarmReason::Signal))
        ));
        assert!(matches!(g.arm(), Err(SafetyError::Stopped(_))));
    }

    #[test]
    fn only_can_ids_0_to_62_are_enabled_and_each_once() {
        let (_hub, mut tool, mut spy) = hub();
        // 63 is the broadcast device number and 64+ does not fit the 64-bit mask.
        let mut g = ArmGuard::new(&mut tool, &[4, 62, 63, 70, 4, 0], StopFlag::new());
        assert_eq!(g.sparks(), &[0, 4, 62]);
        g.arm().unwrap();
        let sent = drain(&mut spy);
        assert_eq!(
            sent.last().and_then(heartbeat_mask),
            Some(1 | (1 << 4) | (1 << 62))
        );
        assert_eq!(g.heartbeats_sent(), 1);
        assert_eq!(g.name(), "tool");
    }

    #[test]
    fn a_heartbeat_exactly_at_the_stall_limit_is_still_on_time() {
        let (hub, mut tool, _spy) = hub();
        let clock = hub.clock().as_manual().unwrap().clone();
        let mut g = ArmGuard::new(&mut tool, &[2], StopFlag::new());
        g.arm().unwrap();
        clock.advance(STALL_LIMIT);
        g.heartbeat().unwrap();
        assert!(g.is_armed());
        assert_eq!(g.heartbeats_sent(), 2);
        // Counted from the last heartbeat, not from arming.
        clock.advance(STALL_LIMIT);
        g.heartbeat().unwrap();
        assert_eq!(g.heartbeats_sent(), 3);
    }

    /// What [`Full`] does next: refuse `full` sends with `ENOBUFS`, then fail with `fail`.
    #[derive(Default)]
    struct Ctl {
        full: u32,
        fail: Option<BusError>,
    }

    /// A bus whose sends the test controls through a shared [`Ctl`].
    struct Full<'a> {
        inner: &'a mut crate::can::MemBus,
        ctl: Arc<std::sync::Mutex<Ctl>>,
    }

    impl Bus for Full<'_> {
        fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
            let mut c = self.ctl.lock().unwrap();
            if let Some(e) = c.fail.take() {
                return Err(e);
            }
            if c.full > 0 {
                c.full -= 1;
                return Err(BusError::QueueFull { iface: "t".into() });
            }
            self.inner.send(frame)
        }
        fn recv(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError> {
            self.inner.recv(timeout)
        }
        fn now(&self) -> Duration {
            self.inner.now()
        }
        fn name(&self) -> &'static str {
            "full"
        }
    }

    #[test]
    fn a_full_queue_loses_one_heartbeat_but_a_dead_bus_disarms() {
        let (hub, mut tool, _spy) = hub();
        let clock = hub.clock().as_manual().unwrap().clone();
        let ctl = Arc::new(std::sync::Mutex::new(Ctl::default()));
        let mut bus = Full {
            inner: &mut tool,
            ctl: ctl.clone(),
        };
        let mut g = ArmGuard::new(&mut bus, &[2], StopFlag::new());
        g.arm().unwrap();
        assert_eq!(g.heartbeats_sent(), 1);
        ctl.lock().unwrap().full = 1;
        clock.advance(Duration::from_millis(20));
        g.heartbeat().unwrap();
        assert!(g.is_armed(), "ENOBUFS is not a failure");
        assert_eq!(g.heartbeats_sent(), 1, "that heartbeat was not sent");
        // The stall limit counts from that period, so the next one, 50 ms later, is on time.
        clock.advance(Duration::from_millis(50));
        g.heartbeat().unwrap();
        assert_eq!(g.heartbeats_sent(), 2);
        ctl.lock().unwrap().fail = Some(BusError::Gone { iface: "t".into() });
        assert!(matches!(
            g.heartbeat(),
            Err(SafetyError::Bus(BusError::Gone { .. }))
        ));
        assert_eq!(g.state(), ArmState::Disarmed(DisarmReason::BusError));
    }

    #[test]
    fn disarming_a_never_armed_guard_records_why_but_sends_nothing() {
        let (_hub, mut tool, mut spy) = hub();
        let mut g = ArmGuard::new(&mut tool, &[2], StopFlag::new());
        g.disarm(DisarmReason::Dropped);
        assert_eq!(g.state(), ArmState::Disarmed(DisarmReason::NotArmed));
        g.disarm(DisarmReason::Signal);
        assert_eq!(g.state(), ArmState::Disarmed(DisarmReason::Signal));
        // The first reason stays.
        g.disarm(DisarmReason::Stalled);
        assert_eq!(g.state(), ArmState::Disarmed(DisarmReason::Signal));
        assert_eq!(g.neutral_sent(), 0);
        drop(g);
        assert!(drain(&mut spy).is_empty());
    }

    #[test]
    fn dropping_a_guard_that_was_armed_sends_neutral_once_more() {
        let (_hub, mut tool, mut spy) = hub();
        let mut g = ArmGuard::new(&mut tool, &[2, 4], StopFlag::new());
        g.arm().unwrap();
        g.disarm(DisarmReason::Requested);
        assert_eq!(g.neutral_sent(), 1);
        g.disarm(DisarmReason::Requested);
        assert_eq!(g.neutral_sent(), 1, "disarming twice sends neutral once");
        let before = drain(&mut spy).len();
        assert_eq!(
            before,
            1 + 3,
            "heartbeat, then 2 neutral setpoints and a zero heartbeat"
        );
        drop(g);
        let sent = drain(&mut spy);
        assert_eq!(sent.len(), 3, "neutral again on drop: {sent:?}");
        assert_eq!(sent.last().and_then(heartbeat_mask), Some(0));
    }

    #[test]
    fn the_first_roborio_sighting_is_kept() {
        let (hub, mut tool, _spy) = hub();
        let clock = hub.clock().as_manual().unwrap().clone();
        let mut rio = hub.endpoint("rio");
        let hb = Frame::extended(roborio::HEARTBEAT_ID, &[0, 0, 0, 0, 0x10, 0, 0, 0]).unwrap();
        let mut g = ArmGuard::new(&mut tool, &[2], StopFlag::new());
        clock.advance(Duration::from_millis(7));
        rio.send(&hb).unwrap();
        assert_eq!(g.recv(Duration::ZERO).unwrap(), Some(hb));
        clock.advance(Duration::from_millis(20));
        rio.send(&hb).unwrap();
        assert_eq!(g.recv(Duration::ZERO).unwrap(), Some(hb));
        assert_eq!(g.roborio_seen(), Some(Duration::from_millis(7)));
        assert_eq!(g.state(), ArmState::Disarmed(DisarmReason::Roborio));
    }

    #[test]
    fn every_disarm_reason_reads_as_a_person_would_say_it() {
        let all = [
            (DisarmReason::NotArmed, "not armed"),
            (DisarmReason::Requested, "disarmed"),
            (DisarmReason::EStop, "emergency stop"),
            (DisarmReason::Signal, "interrupted (Ctrl-C / SIGTERM)"),
            (DisarmReason::Stalled, "control loop stalled (> 60 ms)"),
            (DisarmReason::Roborio, "a roboRIO heartbeat is on the bus"),
            (DisarmReason::InputLost, "input lost"),
            (DisarmReason::BusError, "bus error"),
            (DisarmReason::DeviceSilent, "a device went silent"),
            (DisarmReason::Dropped, "stopped"),
        ];
        for (r, text) in all {
            assert_eq!(r.to_string(), text);
        }
        assert!(ArmState::Armed.is_armed());
        assert!(!ArmState::Disarmed(DisarmReason::Requested).is_armed());
    }

    #[test]
    fn stale_limits_are_five_periods_with_a_250_ms_floor() {
        let ms = Duration::from_millis;
        assert_eq!(stale_limit(ms(20)), ms(250), "REV's default STATUS_2");
        assert_eq!(stale_limit(ms(10)), ms(250));
        assert_eq!(stale_limit(ms(100)), ms(500));
        assert_eq!(stale_limit(Duration::ZERO), STALE_FLOOR);
        assert_eq!(stale_limit(Duration::MAX), Duration::MAX, "saturates");
        let d = SilentDevice {
            corner: Some("front_left".into()),
            device: "front_left.drive (SPARK 7)".into(),
            silent_ms: 312,
            limit_ms: 250,
            heard: false,
        };
        assert_eq!(
            d.to_string(),
            "front_left.drive (SPARK 7): nothing heard from it (stale limit 250 ms)"
        );
        let heard = SilentDevice { heard: true, ..d };
        assert_eq!(
            heard.to_string(),
            "front_left.drive (SPARK 7) silent for 312 ms (stale limit 250 ms)"
        );
    }

    #[test]
    fn stalled_says_whether_the_next_heartbeat_would_be_late() {
        let (hub, mut tool, _spy) = hub();
        let clock = hub.clock().as_manual().unwrap().clone();
        let mut g = ArmGuard::new(&mut tool, &[2], StopFlag::new());
        assert!(!g.stalled(), "not armed");
        g.arm().unwrap();
        clock.advance(STALL_LIMIT);
        assert!(!g.stalled());
        clock.advance(Duration::from_millis(1));
        assert!(g.stalled());
    }

    #[test]
    fn a_stop_flag_is_shared_by_its_clones() {
        let a = StopFlag::new();
        let b = a.clone();
        assert!(!b.is_set());
        a.set();
        assert!(b.is_set());
        let (_hub, mut tool, _spy) = hub();
        let g = ArmGuard::new(&mut tool, &[2], b);
        assert!(g.stop_flag().is_set());
    }

    #[test]
    fn a_guard_debugs_as_its_bus_sparks_and_state() {
        let (_hub, mut tool, _spy) = hub();
        let g = ArmGuard::new(&mut tool, &[4, 2], StopFlag::new());
        let d = format!("{g:?}");
        assert!(d.starts_with("ArmGuard {"), "{d}");
        assert!(d.contains("bus: \"tool\""), "{d}");
        assert!(d.contains("sparks: [2, 4]"), "{d}");
        assert!(d.contains("Disarmed(NotArmed)"), "{d}");
    }

    /// The process's flag really is connected to the signals (ctrlc's `termination` feature:
    /// SIGINT, SIGTERM, SIGHUP): this test sends itself SIGHUP, which would otherwise end the
    /// test process. No other unit test installs the flag.
    #[test]
    fn install_connects_the_termination_signals_to_the_process_flag() {
        let flag = StopFlag::install().unwrap();
        let again = StopFlag::install().unwrap();
        assert!(Arc::ptr_eq(&flag.0, &again.0), "one flag per process");
        let sent = std::process::Command::new("kill")
            .args(["-HUP", &std::process::id().to_string()])
            .status()
            .unwrap();
        assert!(sent.success());
        let deadline = std::time::Instant::now() + Duration::from_secs(30);
        while !flag.is_set() {
            assert!(
                std::time::Instant::now() < deadline,
                "SIGHUP never set the flag"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        assert!(again.is_set());
    }
}
