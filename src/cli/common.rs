//! What every bus-using command shares: the [`BusArgs`] (`--profile`, `-i/--iface`, `--sim`,
//! `--scenario`, `--record`, `--json`) and the [`Session`] they open.
//!
//! A [`Session`] is the resolved profile, one [`Bus`] (SocketCAN, or the in-process simulated
//! robot through exactly the same code paths), the CANcoder backend (CTRE's Phoenix runtime for
//! real CANcoders, the simulator's in-process CANcoders under `--sim`, or CTRE's simulated ones
//! under `--sim --cancoders ctre-sim`: [`crate::sim::ctre_cancoders`]), the simulator's truth
//! when simulated, the output mode, and the process's stop flag (Ctrl-C / SIGTERM).
//!
//! Errors opening a session are configuration errors: the command exits 2 with a message that
//! says what to do.

use std::io::{BufWriter, IsTerminal};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, PoisonError};

use anyhow::{Context, Result, anyhow, bail};
use clap::Args;

use crate::bringup::heading::{HeadingSource, NavxHeading, Pigeon2Heading, Unavailable};
use crate::bringup::rig::Rig;
use crate::bringup::safety::{ArmGuard, StopFlag};
use crate::bringup::{Event, Observer};
use crate::can::{Bus, LogWriter, Recorder};
use crate::devices::ctre_phoenix::CancoderBackend;
use crate::devices::ctre_phoenix::talonfx::TalonFxBackend;
use crate::devices::navx::driver::{NavxConfig, Opener};
use crate::profile::{self, Encoder, GyroKind, Profile};
use crate::serial::{Link, Port, Recorded};
use crate::sim::{self, SimHandle};

/// The built-in profile used by `--sim` when no `--profile` is given: the seed robot.
pub const SEED_PROFILE: &str = include_str!("../../profiles/a05annex-mk4-2022.toml");
/// The name the built-in profile is shown under.
pub const SEED_PROFILE_NAME: &str = "<built-in a05annex-mk4-2022>";

/// Options shared by every command that talks to a robot.
#[derive(Debug, Clone, Default, Args)]
#[allow(clippy::struct_excessive_bools)] // independent command-line flags
pub struct BusArgs {
    /// The robot profile (TOML) [default: ./swerve.toml if it exists; else, with --sim only, the
    /// built-in seed robot]. The profile used is named on stderr.
    #[arg(long, env = "SWERVE_PROFILE", value_name = "PATH", value_parser = profile_path)]
    pub profile: Option<PathBuf>,

    /// SocketCAN interface (can0, vcan0). Default: the profile's bus.interface.
    #[arg(short = 'i', long, env = "SWERVE_IFACE", value_name = "IFACE", value_parser = iface_name)]
    pub iface: Option<String>,

    /// Run against the built-in simulated robot instead of a CAN interface (no hardware).
    #[arg(long)]
    pub sim: bool,

    /// With --sim: a scenario file (true offsets, faults; see tests/scenarios/).
    #[arg(long, value_name = "FILE", requires = "sim")]
    pub scenario: Option<PathBuf>,

    /// Record all CAN traffic (sent and received) to FILE in candump -l format, and a navX's
    /// serial stream to FILE.navx (one `(time) rx|tx HEX` line per chunk; see README).
    #[arg(long, value_name = "FILE")]
    pub record: Option<PathBuf>,

    /// Print one JSON document on stdout instead of text (progress stays on stderr).
    #[arg(long)]
    pub json: bool,

    /// With --sim: whose CANcoders. `model`: the simulator's own (CTRE's semantics, the
    /// default). `ctre-sim`: CTRE's simulated CANcoders through its Phoenix 6 simulation runtime
    /// (needs phoenix6; their configuration persists in ./ctre_sim/ in the current directory).
    #[arg(long, value_enum, value_name = "WHICH", requires = "sim")]
    #[allow(clippy::doc_markdown)] // --help text: no Markdown
    pub cancoders: Option<SimCancoderChoice>,

    /// With --sim: every CTRE device of the profile (CANcoders, Pigeon 2, Talon FX) on CTRE's
    /// own simulation (Phoenix 6 simulation runtime, needs phoenix6), the simulator's physics
    /// turning them; configuration persists in ./ctre_sim/. `--cancoders ctre-sim` is the same
    /// for the CANcoders alone.
    #[arg(long, requires = "sim")]
    #[allow(clippy::doc_markdown)] // --help text: no Markdown
    pub ctre_sim: bool,

    /// Print every profile warning (by default they are shown once per change of the profile,
    /// and a one-line count otherwise).
    #[arg(long)]
    pub verbose: bool,
}

/// `--profile` / `SWERVE_PROFILE`: a path, not an empty word (an exported but empty variable
/// is named, since nothing on the command line shows it).
pub fn profile_path(s: &str) -> Result<PathBuf, String> {
    if s.trim().is_empty() {
        return Err(
            "an empty path: set SWERVE_PROFILE (or --profile) to a profile file, or unset it"
                .into(),
        );
    }
    Ok(PathBuf::from(s))
}

/// `-i/--iface` / `SWERVE_IFACE`: not empty (an exported but empty variable is named).
pub fn iface_name(s: &str) -> Result<String, String> {
    if s.trim().is_empty() {
        return Err(
            "an empty interface name: set SWERVE_IFACE (or -i/--iface) to an interface like can0, or unset it to use the profile's bus.interface"
                .into(),
        );
    }
    Ok(s.to_string())
}

/// Which corners a procedure works on: `--corner` repeated or comma-separated, the same in every
/// subcommand (`step` and `align` also take them as bare words, their old spelling).
#[derive(Debug, Clone, Default, Args)]
pub struct CornerArgs {
    /// Only these corners (default: all): --corner front_left --corner back_right, or
    /// --corner front_left,back_right.
    #[allow(clippy::doc_markdown)] // --help text: no Markdown
    #[arg(long = "corner", value_name = "CORNER", value_delimiter = ',')]
    pub corner: Vec<String>,

    /// Corners as bare words (the old spelling of --corner).
    #[arg(value_name = "CORNER", hide = true)]
    pub bare: Vec<String>,
}

impl CornerArgs {
    /// The corners asked for, in the order given (empty: all).
    #[must_use]
    pub fn corners(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for c in self.corner.iter().chain(&self.bare) {
            let c = c.trim();
            if !c.is_empty() && !out.iter().any(|o| o == c) {
                out.push(c.to_string());
            }
        }
        out
    }
}

/// Whose CANcoders a simulated robot has (`--cancoders`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum SimCancoderChoice {
    /// The simulator's in-process CANcoders (`devices::ctre_phoenix::model`).
    #[default]
    Model,
    /// CTRE's own simulated CANcoders, the magnets moved by the simulator
    /// (`sim::ctre_cancoders`).
    CtreSim,
}

/// How results and progress are shown.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// One JSON document on stdout; progress lines on stderr.
    Json,
    /// Text on stdout; `interactive` when stdout is a terminal (live screens allowed).
    Text { interactive: bool },
}

impl Output {
    /// `--json`, or text (interactive when stdout is a terminal).
    #[must_use]
    pub fn detect(json: bool) -> Self {
        if json {
            Self::Json
        } else {
            Self::Text {
                interactive: std::io::stdout().is_terminal(),
            }
        }
    }

    #[must_use]
    pub const fn is_json(self) -> bool {
        matches!(self, Self::Json)
    }

    /// Whether a live interactive screen may be shown (stdout a terminal and not `--json`).
    #[must_use]
    pub const fn interactive(self) -> bool {
        matches!(self, Self::Text { interactive: true })
    }
}

/// An observer that prints progress lines on stderr, thinning high-rate events (encoder and
/// step samples) so a person can read them.
#[derive(Debug, Default)]
pub struct ProgressLines {
    last_listen_tenths: Option<u64>,
    last_gyro_half: Option<u64>,
    quiet: bool,
}

impl ProgressLines {
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// An observer that prints nothing (`SWERVE_QUIET=1`, or when a caller wants silence).
    #[must_use]
    pub fn quiet() -> Self {
        Self {
            quiet: true,
            ..Self::default()
        }
    }
}

impl Observer for ProgressLines {
    fn event(&mut self, e: &Event<'_>) {
        if self.quiet {
            return;
        }
        match e {
            Event::Listening { elapsed, .. } => {
                // One line per half second of listening.
                let tenths = elapsed.as_millis() as u64 / 500;
                if self.last_listen_tenths == Some(tenths) {
                    return;
                }
                self.last_listen_tenths = Some(tenths);
            }
            Event::EncoderSample { index, of, .. } if *index != *of => return,
            Event::StepSample { .. } | Event::MotionCycle { .. } => return,
            Event::GyroSample { elapsed, .. } => {
                // One line per half second.
                let half = elapsed.as_millis() as u64 / 500;
                if self.last_gyro_half == Some(half) {
                    return;
                }
                self.last_gyro_half = Some(half);
            }
            _ => {}
        }
        eprintln!("{e}");
    }
}

/// What opening a bus gives: the bus, the CANcoder backend (or why there is none), the sim.
type Opened = (
    Box<dyn Bus>,
    Option<Box<dyn CancoderBackend>>,
    Option<String>,
    Option<SimHandle>,
);

/// An open connection to a robot (real or simulated) and everything a procedure needs.
pub struct Session {
    pub profile: Profile,
    /// Where the profile came from (`None` for the built-in seed profile).
    pub profile_path: Option<PathBuf>,
    /// The profile's name for messages (its path, or the built-in name).
    pub profile_name: String,
    pub bus: Box<dyn Bus>,
    /// The CANcoder backend, when the profile has CANcoders and one could be opened.
    pub cancoders: Option<Box<dyn CancoderBackend>>,
    /// Why there is no CANcoder backend although the profile has CANcoders.
    pub cancoder_error: Option<String>,
    /// The Talon FX backend (CTRE's Phoenix 6 runtime), when the profile has Talon FX motors
    /// and one could be opened.
    pub talons: Option<Box<dyn TalonFxBackend>>,
    /// The simulated robot, under `--sim`.
    pub sim: Option<SimHandle>,
    /// The profile's gyro, when it is not on CAN (a navX on USB serial, a Pigeon 2 through
    /// CTRE's runtime); a Canandgyro is read from the bus by the rig itself.
    pub heading: Option<Box<dyn HeadingSource>>,
    pub output: Output,
    pub stop: StopFlag,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session")
            .field("profile", &self.profile_name)
            .field("bus", &self.bus.name())
            .field("sim", &self.sim.is_some())
            .field("output", &self.output)
            .finish_non_exhaustive()
    }
}

impl Session {
    /// Opens what `args` ask for. Errors are configuration errors (exit 2).
    pub fn open(args: &BusArgs) -> Result<Self> {
        Self::open_with(args, NavxConfig::default(), true)
    }

    /// Opens what `args` ask for, a navX streaming as `navx` says. Without `needs_can` a robot
    /// whose gyro is not on CAN gets no CAN interface unless `-i` names one (`swerve gyro` with
    /// a navX on USB needs no adapter).
    pub fn open_with(args: &BusArgs, navx: NavxConfig, needs_can: bool) -> Result<Self> {
        Self::open_inner(args, navx, needs_can, None)
    }

    /// [`Self::open`] for `command`, a procedure that moves motors: refused (exit 2, before any
    /// bus is opened) when the profile's motor controllers are ones it cannot drive yet.
    pub fn open_moving(args: &BusArgs, command: &str) -> Result<Self> {
        Self::open_inner(args, NavxConfig::default(), true, Some(command))
    }

    /// [`Self::open_with`] for `command`, a procedure that moves motors (see [`Self::open_moving`]).
    pub fn open_moving_with(args: &BusArgs, navx: NavxConfig, command: &str) -> Result<Self> {
        Self::open_inner(args, navx, true, Some(command))
    }

    fn open_inner(
        args: &BusArgs,
        navx: NavxConfig,
        needs_can: bool,
        moving: Option<&str>,
    ) -> Result<Self> {
        let output = Output::detect(args.json);
        let (profile, profile_path, profile_name) = load_profile(args)?;
        // A real robot's Talons through Phoenix 6, checked before anything is opened; the
        // simulated robot's come with it (`sim_ctre_backends`).
        let mut talons = if args.sim {
            None
        } else {
            talons_for(&profile, args, moving)?
        };
        let stop = match StopFlag::install() {
            Ok(f) => f,
            Err(e) => {
                eprintln!("warning: {e}");
                StopFlag::new()
            }
        };
        let mut sim_navx = None;
        let mut sim_clock = None;
        let mut sim_pigeon2 = None;
        let (bus, cancoders, cancoder_error, sim): Opened = if args.sim {
            let scenario = match &args.scenario {
                Some(p) => sim::Scenario::load(p).map_err(|e| anyhow!("scenario {e}"))?,
                None => sim::Scenario::default(),
            };
            // The simulated robot is the robot the profile describes (`SimSpec::from_profile`):
            // where the scenario does not say otherwise, its encoders read the profile's offsets
            // with the wheels forward, and its modules are built as the calibration says.
            let spec = sim_spec(&profile)?;
            let s = sim::in_process(spec, &scenario).map_err(|e| anyhow!("simulator: {e}"))?;
            sim_navx.clone_from(&s.navx);
            sim_clock = Some(s.clock.clone());
            let ctre = sim_ctre_backends(&profile, &s.sim, args)?;
            sim_pigeon2 = ctre.pigeon2;
            talons = ctre.talons;
            let cancoders = ctre.cancoders;
            // The scenario's link faults (an unplugged adapter, a frozen laptop) wrap the
            // tool's end of the bus.
            let bus = sim::link::tool_bus(s.bus, &s.clock, &scenario);
            (bus, cancoders, None, Some(s.sim))
        } else {
            let iface = args
                .iface
                .clone()
                .unwrap_or_else(|| profile.bus.interface.clone());
            let gyro_off_can = profile.gyro.kind.can_device().is_none();
            let bus: Box<dyn Bus> = if !needs_can && gyro_off_can && args.iface.is_none() {
                Box::new(NoCan::new())
            } else {
                open_socketcan(&iface)?
            };
            let (cc, err) = if has_cancoders(&profile) && needs_can {
                match crate::devices::ctre_phoenix::phoenix::PhoenixBackend::open(&iface) {
                    Ok(b) => (Some(Box::new(b) as Box<dyn CancoderBackend>), None),
                    Err(e) => {
                        eprintln!(
                            "warning: this profile's CANcoders cannot be read, so offsets, step, \
                             align and check will fail for them: {e}"
                        );
                        (None, Some(e.to_string()))
                    }
                }
            } else {
                (None, None)
            };
            (bus, cc, err, None)
        };
        let bus = match &args.record {
            Some(path) => record(bus, path)?,
            None => bus,
        };
        let clock: crate::serial::record::TimeSource = if let Some(c) = sim_clock {
            std::sync::Arc::new(move || c.now())
        } else {
            let t0 = std::time::Instant::now();
            std::sync::Arc::new(move || t0.elapsed())
        };
        let heading = match (sim_pigeon2, profile.gyro.kind) {
            (Some(p), GyroKind::Pigeon2 { id }) => {
                Some(Box::new(Pigeon2Heading::new(id, p)) as Box<dyn HeadingSource>)
            }
            _ => gyro_source(&GyroContext {
                profile: &profile,
                args,
                simulated: sim.is_some(),
                sim_navx: sim_navx.as_ref(),
                cfg: navx,
                clock: &clock,
                now: bus.now(),
            })?,
        };
        Ok(Self {
            profile,
            profile_path,
            profile_name,
            bus,
            cancoders,
            cancoder_error,
            talons,
            sim,
            heading,
            output,
            stop,
        })
    }

    /// The CANcoder backend, or an error saying why there is none.
    pub fn cancoders_mut(&mut self) -> Result<&mut dyn CancoderBackend> {
        match self.cancoders.as_deref_mut() {
            Some(b) => Ok(b),
            None => Err(anyhow!(
                "{}",
                self.cancoder_error
                    .clone()
                    .unwrap_or_else(|| "this profile has no CANcoders".to_string())
            )),
        }
    }

    /// Runs `f` on a [`Rig`] over this session's bus (through a fresh, disarmed [`ArmGuard`]
    /// that may enable the profile's SPARKs), CANcoders and gyro.
    pub fn with_rig<T>(&mut self, f: impl FnOnce(&mut Rig<'_>) -> T) -> T {
        let guard = arm_guard(
            &mut *self.bus,
            &self.profile,
            self.talons
                .as_deref_mut()
                .map(|t| t as &mut dyn TalonFxBackend),
            self.stop.clone(),
        );
        let cancoders = self
            .cancoders
            .as_deref_mut()
            .map(|b| b as &mut dyn CancoderBackend);
        let mut rig = Rig::new(guard, &self.profile, cancoders);
        if let Some(h) = self.heading.as_deref_mut() {
            rig = rig.with_heading(h);
        }
        f(&mut rig)
    }

    /// A person turns every simulated wheel to face forward (what `offsets` asks of the user).
    /// Does nothing on a real robot.
    pub fn sim_align_by_hand(&self) {
        if let Some(sim) = &self.sim {
            sim.lock().align_wheels_forward_by_hand();
        }
    }

    /// The progress observer for this session's output mode.
    #[must_use]
    pub fn progress(&self) -> ProgressLines {
        if std::env::var_os("SWERVE_QUIET").is_some() {
            ProgressLines::quiet()
        } else {
            ProgressLines::new()
        }
    }
}

/// The profile file used when neither `--profile` nor `SWERVE_PROFILE` is given, if it exists.
pub const DEFAULT_PROFILE: &str = "swerve.toml";

/// Which profile a command uses: the one rule every command follows.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ProfileChoice {
    /// `--profile PATH` or `SWERVE_PROFILE` (clap reads both into the flag).
    Given(PathBuf),
    /// `./swerve.toml`, which exists.
    Cwd(PathBuf),
    /// The built-in seed robot (only where a simulated robot is asked for).
    Seed,
}

impl ProfileChoice {
    /// The file, unless it is the built-in seed robot.
    #[must_use]
    pub fn path(&self) -> Option<&Path> {
        match self {
            Self::Given(p) | Self::Cwd(p) => Some(p),
            Self::Seed => None,
        }
    }

    /// How it is named on stderr: `profile: ./swerve.toml`, `profile: built-in seed robot`.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            Self::Given(p) | Self::Cwd(p) => display_path(p),
            Self::Seed => format!("built-in seed robot ({SEED_TEMPLATE})"),
        }
    }
}

/// The seed robot's template name (`swerve profile new --from …`).
const SEED_TEMPLATE: &str = "a05annex-mk4";

/// A path as the user would type it again: relative ones start with `./`.
#[must_use]
pub fn display_path(p: &Path) -> String {
    let s = p.display().to_string();
    if p.is_relative() && !s.starts_with("./") && !s.starts_with("../") {
        format!("./{s}")
    } else {
        s
    }
}

/// The profile rule: `--profile` (or `SWERVE_PROFILE`), else `./swerve.toml` if it exists,
/// else — only when `sim` (a simulated robot was asked for) — the built-in seed robot. Without
/// any of them the error says how to get a profile.
pub fn choose_profile(flag: Option<&Path>, sim: bool) -> Result<ProfileChoice> {
    if let Some(p) = flag {
        return Ok(ProfileChoice::Given(p.to_path_buf()));
    }
    let cwd = PathBuf::from(DEFAULT_PROFILE);
    if cwd.is_file() {
        return Ok(ProfileChoice::Cwd(cwd));
    }
    if sim {
        return Ok(ProfileChoice::Seed);
    }
    bail!("{}", no_profile_hint())
}

/// What to do without a profile: every way to get one, each a command that runs as printed.
#[must_use]
pub fn no_profile_hint() -> String {
    format!(
        "no robot profile: no --profile, no SWERVE_PROFILE, and no ./{DEFAULT_PROFILE} here. \
         Create one with `swerve profile new --from {SEED_TEMPLATE} --name \"My robot\" \
         {DEFAULT_PROFILE}` (templates: `swerve profile new --list-templates`), pass --profile \
         PATH, or add --sim to use the built-in simulated seed robot"
    )
}

/// Prints which profile is used (every command does, on stderr).
pub fn announce_profile(choice: &ProfileChoice) {
    eprintln!("profile: {}", choice.describe());
}

/// Loads the chosen profile, announcing it and its warnings (see [`show_warnings`]).
pub fn load_choice(choice: &ProfileChoice, verbose: bool) -> Result<Profile> {
    announce_profile(choice);
    if let Some(path) = choice.path() {
        let loaded = profile::load(path).map_err(|e| load_error(path, &e))?;
        show_warnings(path, &loaded.report, verbose);
        Ok(loaded.profile)
    } else {
        let (p, report) = profile::check_text(SEED_PROFILE, SEED_PROFILE_NAME);
        p.ok_or_else(|| anyhow!("built-in profile is invalid: {report}"))
    }
}

/// A profile that cannot be loaded; a missing file names the command that makes one.
#[must_use]
pub fn load_error(path: &Path, e: &profile::LoadError) -> anyhow::Error {
    match e {
        profile::LoadError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
            anyhow!(
                "{e}: create it with `swerve profile new --from {SEED_TEMPLATE} --name \"My robot\" \
                 {}` (templates: `swerve profile new --list-templates`)",
                display_path(path)
            )
        }
        _ => anyhow!("{e}"),
    }
}

/// A profile's warnings, quiet by default: all of them the first time this profile's text is
/// used (and again whenever it changes), or with `verbose`; otherwise one line that says how
/// many there are and how to list them. What was shown is remembered per file in the state
/// directory (`SWERVE_STATE_DIR`, as `swerve doctor`'s counters); without one, every run shows
/// them.
pub fn show_warnings(path: &Path, report: &profile::Report, verbose: bool) {
    let n = report.diagnostics.len();
    if n == 0 {
        return;
    }
    let key = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    let fingerprint = fingerprint(&report.render());
    if verbose || !seen_warnings::seen(&key, fingerprint) {
        eprint!("{}", report.render());
        seen_warnings::remember(&key, fingerprint);
    } else {
        eprintln!(
            "profile: {n} warning{} (unchanged since shown; `swerve profile check {}` lists them, \
             or pass --verbose)",
            if n == 1 { "" } else { "s" },
            display_path(path)
        );
    }
}

/// A stable 64-bit FNV-1a hash of the warnings' text.
fn fingerprint(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325_u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The warnings already shown: `profile-warnings.json` in the state directory, path →
/// fingerprint.
mod seen_warnings {
    use std::collections::BTreeMap;
    use std::path::{Path, PathBuf};

    const FILE: &str = "profile-warnings.json";

    fn file() -> Option<PathBuf> {
        super::super::doctor::state_dir().map(|d| d.join(FILE))
    }

    fn read() -> BTreeMap<String, u64> {
        file()
            .and_then(|f| crate::input::file::read_text(&f, &crate::input::file::JSON).ok())
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or_default()
    }

    pub fn seen(key: &Path, fingerprint: u64) -> bool {
        read().get(&key.display().to_string()) == Some(&fingerprint)
    }

    /// Best effort: a state directory that cannot be written only means the warnings show again.
    pub fn remember(key: &Path, fingerprint: u64) {
        let Some(f) = file() else { return };
        let mut all = read();
        // Profiles deleted since (a scratch folder's) are forgotten, so the file stays small.
        all.retain(|k, _| Path::new(k).exists());
        all.insert(key.display().to_string(), fingerprint);
        if let Some(dir) = f.parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        // One temporary file per process: two commands finishing together never mix their text.
        let tmp = f.with_extension(format!("json.{}.tmp", std::process::id()));
        let text = serde_json::to_string_pretty(&all).unwrap_or_default();
        if std::fs::write(&tmp, text).is_ok() {
            let _ = std::fs::rename(&tmp, &f);
        }
    }
}

fn load_profile(args: &BusArgs) -> Result<(Profile, Option<PathBuf>, String)> {
    let choice = choose_profile(args.profile.as_deref(), args.sim)?;
    let profile = load_choice(&choice, args.verbose)?;
    let name = match choice.path() {
        Some(p) => display_path(p),
        None => SEED_PROFILE_NAME.to_string(),
    };
    Ok((profile, choice.path().map(Path::to_path_buf), name))
}

/// A disarmed [`ArmGuard`] on `bus` for `profile`'s motor controllers: its SPARKs by the SPARK
/// heartbeat, its Talon FXs (through `talons`) by Phoenix 6's enable; both fed only by the
/// control loop ([`crate::bringup::safety`]).
pub fn arm_guard<'a>(
    bus: &'a mut dyn Bus,
    profile: &Profile,
    talons: Option<&'a mut dyn TalonFxBackend>,
    stop: StopFlag,
) -> ArmGuard<'a> {
    let guard = ArmGuard::new(bus, &Rig::profile_sparks(profile), stop);
    match talons {
        Some(t) => guard.with_talons(t, &Rig::profile_talons(profile)),
        None => guard,
    }
}

/// The Talon FX backend of a real robot: none for a profile without Talon FX motors, else CTRE's
/// Phoenix 6 runtime on the profile's interface (`--sim` gets its own: [`sim_ctre_backends`]).
/// `Err` says why the profile's Talons cannot be reached.
fn talon_backend(
    p: &Profile,
    args: &BusArgs,
) -> std::result::Result<Option<Box<dyn TalonFxBackend>>, String> {
    if Rig::profile_talons(p).is_empty() {
        return Ok(None);
    }
    let iface = args
        .iface
        .clone()
        .unwrap_or_else(|| p.bus.interface.clone());
    crate::devices::ctre_phoenix::phoenix::PhoenixBackend::open(&iface)
        .map(|b| Some(Box::new(b) as Box<dyn TalonFxBackend>))
        .map_err(|e| e.to_string())
}

/// [`talon_backend`] for a session: a procedure that moves (`moving`) is refused without one;
/// any other command warns and goes on (it reads what it can).
fn talons_for(
    profile: &Profile,
    args: &BusArgs,
    moving: Option<&str>,
) -> Result<Option<Box<dyn TalonFxBackend>>> {
    match talon_backend(profile, args) {
        Ok(t) => Ok(t),
        Err(why) => {
            if let Some(command) = moving {
                return Err(no_talon_backend(profile, command, &why));
            }
            eprintln!(
                "warning: this profile's Talon FX motors cannot be reached, so nothing can move \
                 them or read them: {why}"
            );
            Ok(None)
        }
    }
}

/// The CTRE devices `--sim` gives a session, each `None` when the profile has none: the
/// simulator's own models (in-process, CTRE's semantics: `sim::node`), or with `--ctre-sim`
/// (`--cancoders ctre-sim` for the CANcoders alone) CTRE's simulated devices turned by the
/// simulator's physics (`sim::ctre_cancoders`, `sim::ctre_devices`; one Phoenix 6 runtime).
pub struct SimCtreBackends {
    pub cancoders: Option<Box<dyn CancoderBackend>>,
    pub talons: Option<Box<dyn crate::devices::ctre_phoenix::talonfx::TalonFxBackend>>,
    pub pigeon2: Option<Box<dyn crate::devices::ctre_phoenix::pigeon2::Pigeon2Backend>>,
}

/// [`SimCtreBackends`] for `profile`'s robot simulated as `sim` (see `--ctre-sim`).
pub fn sim_ctre_backends(
    profile: &Profile,
    sim: &SimHandle,
    args: &BusArgs,
) -> Result<SimCtreBackends> {
    let all = args.ctre_sim;
    let ctre_cancoders = all || args.cancoders == Some(SimCancoderChoice::CtreSim);
    let flag = if all {
        "--ctre-sim"
    } else {
        "--cancoders ctre-sim"
    };
    // One record of what CTRE's CANcoders were handed, for the tool's reads and for CTRE's
    // Talons reading them as their remote sensor.
    let mut ctre_cc = None;
    let cancoders: Option<Box<dyn CancoderBackend>> = if !has_cancoders(profile) {
        None
    } else if ctre_cancoders {
        eprintln!(
            "CANcoders: CTRE's simulated CANcoders (Phoenix 6 simulation runtime; configuration \
             kept in ./ctre_sim/)"
        );
        let c = sim::ctre_cancoders::CtreSimCancoders::open(sim.cancoders())
            .map_err(|e| anyhow!("{flag}: {e}"))?;
        ctre_cc = Some(c.clone());
        Some(Box::new(c))
    } else {
        Some(Box::new(sim.cancoders()))
    };
    let dt = &profile.drivetrain;
    let talons: Option<Box<dyn crate::devices::ctre_phoenix::talonfx::TalonFxBackend>> =
        if dt.drive_controller.is_spark() && dt.spin_controller.is_spark() {
            None
        } else if all {
            eprintln!("Talon FX: CTRE's simulated Talon FXs, turned by the simulator's motors");
            let t = match &ctre_cc {
                Some(cc) => sim::ctre_devices::CtreSimTalons::open_sharing(sim.clone(), cc),
                None => sim::ctre_devices::CtreSimTalons::open(sim.clone()),
            }
            .map_err(|e| anyhow!("{flag}: {e}"))?;
            Some(Box::new(t))
        } else {
            Some(Box::new(sim.talons()))
        };
    let pigeon2: Option<Box<dyn crate::devices::ctre_phoenix::pigeon2::Pigeon2Backend>> =
        match profile.gyro.kind {
            GyroKind::Pigeon2 { .. } if all => {
                eprintln!("Pigeon 2: CTRE's simulated Pigeon 2, turned by the simulator's chassis");
                let p = sim::ctre_devices::CtreSimPigeon2::open(sim.clone())
                    .map_err(|e| anyhow!("{flag}: {e}"))?;
                Some(Box::new(p))
            }
            GyroKind::Pigeon2 { .. } => Some(Box::new(sim.pigeon2())),
            _ => None,
        };
    Ok(SimCtreBackends {
        cancoders,
        talons,
        pigeon2,
    })
}

/// Why `command` cannot run: the profile's Talon FX motors are driven through CTRE's Phoenix 6
/// runtime, and there is none (exit 2, before anything moves).
fn no_talon_backend(p: &Profile, command: &str, why: &str) -> anyhow::Error {
    let dt = &p.drivetrain;
    let roles: Vec<&str> = [("drive", dt.drive_controller), ("spin", dt.spin_controller)]
        .into_iter()
        .filter(|(_, c)| !c.is_spark())
        .map(|(role, _)| role)
        .collect();
    anyhow!(
        "`swerve {command}` drives this profile's {} motors through CTRE's Phoenix 6 runtime \
         (Talon FX), which is not available: {why}. `swerve doctor` checks the runtime \
         (`python3 -m pip install phoenix6`)",
        roles.join(" and "),
    )
}

fn has_cancoders(p: &Profile) -> bool {
    p.corners
        .iter()
        .any(|c| matches!(c.encoder, Encoder::Cancoder { .. }))
}

/// The simulated robot the profile describes (its corners, IDs, encoders, gyro and ratios);
/// the simulator's warnings (a motor or gyro it models differently) go to stderr.
pub fn sim_spec(p: &Profile) -> Result<sim::SimSpec> {
    let (spec, warnings) = sim::SimSpec::from_profile(p).map_err(|e| anyhow!("{e}"))?;
    for w in warnings {
        eprintln!("warning: {w}");
    }
    Ok(spec)
}

/// No CAN interface (a command that needs none: `swerve gyro` with a navX on USB): a bus that
/// hears nothing, on the monotonic clock.
struct NoCan {
    _hub: crate::can::MemHub,
    bus: crate::can::MemBus,
}

impl NoCan {
    fn new() -> Self {
        let hub = crate::can::MemHub::new(crate::can::Clock::monotonic());
        let bus = hub.endpoint("no CAN interface");
        Self { _hub: hub, bus }
    }
}

impl Bus for NoCan {
    fn send(&mut self, frame: &crate::can::Frame) -> Result<(), crate::can::BusError> {
        self.bus.send(frame)
    }
    fn recv(
        &mut self,
        timeout: std::time::Duration,
    ) -> Result<Option<crate::can::Frame>, crate::can::BusError> {
        self.bus.recv(timeout)
    }
    fn now(&self) -> std::time::Duration {
        self.bus.now()
    }
    fn name(&self) -> &str {
        self.bus.name()
    }
}

/// A file several links write to in turn (a navX's recording survives a reconnect). Its first
/// write error is said at once and kept for the end of the run, and the last buffer is flushed
/// (and a failure kept) when the last link lets go — never lost silently.
#[derive(Clone)]
struct SharedFile(std::sync::Arc<NavxLog>);

struct NavxLog {
    name: String,
    w: Mutex<BufWriter<std::fs::File>>,
}

/// The first write error of this run's navX recording: (file, error).
static NAVX_RECORDING: Mutex<Option<(String, String)>> = Mutex::new(None);

impl NavxLog {
    fn failed<T>(&self, r: std::io::Result<T>) -> std::io::Result<T> {
        if let Err(e) = &r {
            let mut g = NAVX_RECORDING
                .lock()
                .unwrap_or_else(PoisonError::into_inner);
            if g.is_none() {
                *g = Some((self.name.clone(), e.to_string()));
                crate::tui::notify(format!(
                    "error: --record: writing the navX recording {} failed ({e}): its \
                     recording stopped, the robot is unaffected",
                    self.name
                ));
            }
        }
        r
    }
}

impl Drop for NavxLog {
    fn drop(&mut self) {
        use std::io::Write as _;
        let r = self
            .w
            .get_mut()
            .unwrap_or_else(PoisonError::into_inner)
            .flush();
        let _ = self.failed(r);
    }
}

impl std::io::Write for SharedFile {
    fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
        let r = self
            .0
            .w
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .write(b);
        self.0.failed(r)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        let r = self
            .0
            .w
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .flush();
        self.0.failed(r)
    }
}

/// Where `--record FILE` puts a navX's serial stream.
#[must_use]
pub fn navx_record_path(record: &Path) -> PathBuf {
    let mut s = record.as_os_str().to_owned();
    s.push(".navx");
    PathBuf::from(s)
}

/// Opens a serial link (again).
type OpenLink =
    std::sync::Arc<dyn Fn() -> Result<Box<dyn Link>, crate::serial::SerialError> + Send + Sync>;

/// What building the session's gyro needs.
struct GyroContext<'a> {
    profile: &'a Profile,
    args: &'a BusArgs,
    simulated: bool,
    sim_navx: Option<&'a sim::navx::NavxPort>,
    cfg: NavxConfig,
    clock: &'a crate::serial::record::TimeSource,
    now: std::time::Duration,
}

/// The heading source of the profile's gyro for this session (`None` for a Canandgyro, which
/// the rig reads from the bus, and for no gyro).
fn gyro_source(g: &GyroContext<'_>) -> Result<Option<Box<dyn HeadingSource>>> {
    let (profile, args) = (g.profile, g.args);
    match profile.gyro.kind {
        GyroKind::None | GyroKind::Canandgyro { .. } => Ok(None),
        // Under --sim the session's Pigeon 2 is the simulator's (`sim_ctre_backends`).
        GyroKind::Pigeon2 { id } if g.simulated => Ok(Some(Box::new(Unavailable {
            kind: "pigeon2",
            why: format!("the simulated robot's Pigeon 2 (ID {id}) has no backend"),
        }))),
        GyroKind::Pigeon2 { id } => {
            let iface = args
                .iface
                .clone()
                .unwrap_or_else(|| profile.bus.interface.clone());
            Ok(Some(
                match crate::devices::ctre_phoenix::phoenix::PhoenixBackend::open(&iface) {
                    Ok(b) => Box::new(Pigeon2Heading::new(id, Box::new(b))),
                    Err(e) => {
                        eprintln!("warning: the profile's Pigeon 2 cannot be read: {e}");
                        Box::new(Unavailable {
                            kind: "pigeon2",
                            why: e.to_string(),
                        })
                    }
                },
            ))
        }
        GyroKind::Navx => navx_source(g).map(Some),
    }
}

/// A navX: the simulator's on its pty, or a real one on the profile's `gyro.port` (or found by
/// its USB IDs), recorded beside `--record`'s log when asked.
fn navx_source(g: &GyroContext<'_>) -> Result<Box<dyn HeadingSource>> {
    let recorder = match &g.args.record {
        Some(path) => {
            let side = navx_record_path(path);
            let file = std::fs::File::create(&side)
                .with_context(|| format!("cannot create the navX recording {}", side.display()))?;
            Some(SharedFile(std::sync::Arc::new(NavxLog {
                name: side.display().to_string(),
                w: Mutex::new(BufWriter::new(file)),
            })))
        }
        None => None,
    };
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let record =
        move |link: Box<dyn Link>, clock: &crate::serial::record::TimeSource| match &recorder {
            Some(w) => {
                Box::new(Recorded::new(link, w.clone(), clock.clone(), wall)) as Box<dyn Link>
            }
            None => link,
        };
    // How to open the link: the simulator's pty, or the real port (the profile's, or found by
    // its USB IDs, afresh on every reopen).
    let (name, open): (String, OpenLink) = if g.simulated {
        let Some(port) = g.sim_navx.cloned() else {
            return Ok(Box::new(Unavailable {
                kind: "navx",
                why: "no navX answers (the scenario makes it missing)".into(),
            }));
        };
        (
            port.path().display().to_string(),
            std::sync::Arc::new(move || Ok(Box::new(port.open()?) as Box<dyn Link>)),
        )
    } else {
        let configured = g.profile.gyro.port.clone();
        (
            configured
                .clone()
                .unwrap_or_else(|| "the navX's USB port (0483:5740)".into()),
            std::sync::Arc::new(move || {
                let path = match &configured {
                    Some(p) => PathBuf::from(p),
                    None => {
                        crate::serial::discover::find_one(
                            Path::new("/sys"),
                            crate::devices::navx::USB_VENDOR_ID,
                            crate::devices::navx::USB_PRODUCT_ID,
                            "navX",
                            "gyro.port",
                        )?
                        .port
                    }
                };
                Ok(Box::new(Port::open(&path)?) as Box<dyn Link>)
            }),
        )
    };
    let clock = g.clock.clone();
    let make = move || -> Opener {
        let (open, record, clock) = (open.clone(), record.clone(), clock.clone());
        Box::new(move || Ok(record(open()?, &clock)))
    };
    Ok(Box::new(NavxHeading::new(
        g.cfg,
        Box::new(make),
        &name,
        g.now,
    )))
}

fn record(bus: Box<dyn Bus>, path: &Path) -> Result<Box<dyn Bus>> {
    let file = std::fs::File::create(path)
        .with_context(|| format!("cannot create the recording {}", path.display()))?;
    let writer = LogWriter::new(BufWriter::new(file));
    let rec = Recorder::new(bus, writer);
    let health = rec.health();
    let name = path.display().to_string();
    // Said at once (the live screen, or stderr), and again with the count at the end.
    let at_once = name.clone();
    health.on_failure(move |e| {
        crate::tui::notify(format!(
            "error: --record {at_once}: writing the recording failed ({e}): recording stopped, \
             the robot is unaffected"
        ));
    });
    *RECORDING.lock().unwrap_or_else(PoisonError::into_inner) = Some((name, health));
    Ok(Box::new(rec))
}

/// The process's `--record` log and how it went (one per run).
static RECORDING: Mutex<Option<(String, crate::can::log::RecordHealth)>> = Mutex::new(None);

/// When this run's `--record` failed: what happened and how much was lost, in a sentence.
#[must_use]
pub fn recording_failure() -> Option<String> {
    let navx = NAVX_RECORDING
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .clone()
        .map(|(name, e)| {
            format!("the navX recording {name} is incomplete ({e}): it stopped at that write")
        });
    let can = can_recording_failure();
    match (can, navx) {
        (Some(c), Some(n)) => Some(format!("{c}; {n}")),
        (c, n) => c.or(n),
    }
}

fn can_recording_failure() -> Option<String> {
    let g = RECORDING.lock().unwrap_or_else(PoisonError::into_inner);
    let (name, h) = g.as_ref()?;
    let e = h.error()?;
    Some(format!(
        "--record {name}: the recording is incomplete ({e}): {} frames were buffered for it \
         before a write failed (any of them not yet on disk are missing from the file), and \
         the {} frames after that were not recorded",
        h.recorded(),
        h.lost()
    ))
}

/// Opens a SocketCAN interface.
fn open_socketcan(iface: &str) -> Result<Box<dyn Bus>> {
    let bus = crate::can::socketcan::SocketCanBus::open(iface).map_err(|e| anyhow!("{e}"))?;
    Ok(Box::new(bus))
}

/// Prints `value` as pretty JSON on stdout.
pub fn print_json<T: serde::Serialize>(value: &T) -> Result<()> {
    let s = serde_json::to_string_pretty(value).context("cannot encode the report as JSON")?;
    println!("{s}");
    Ok(())
}

/// The exit status for a report: 0 when `ok`, else 1.
#[must_use]
pub const fn status(ok: bool) -> u8 {
    if ok {
        super::EXIT_OK
    } else {
        super::EXIT_PROBLEMS
    }
}
