//! CANcoders through CTRE's Phoenix 6 runtime, loaded at run time with `libloading`.
//!
//! This is the project's one module with `unsafe`: the calls into CTRE's C ABI. Every `unsafe`
//! block carries a `// SAFETY:` note.
//!
//! **Finding the runtime** (never at build time; the binary has no link-time dependency on it):
//! 1. `SWERVE_PHOENIX_LIB` — a directory holding `libCTRE_PhoenixTools.so` (or its `lib/`
//!    subdirectory, i.e. an installed `phoenix6` Python package), or the library file itself.
//!    When set, nothing else is tried: a wrong value is reported, not silently worked around.
//! 2. The `phoenix6` Python package (`python3 -m pip install phoenix6`), located by asking
//!    `python3` where the package lives (without importing it, so nothing of CTRE's starts).
//! 3. CTRE's system install (`sudo apt install phoenix6` from `deb.ctr-electronics.com`):
//!    `/usr/lib/phoenix6`, then `/usr/local/lib/phoenix6`.
//!
//! Without it, every CANcoder operation fails with one [`CtreError::RuntimeUnavailable`] message
//! saying what to install and how to point at it; nothing else in the tool depends on it.
//!
//! **Simulation.** [`Target::Simulation`] loads CTRE's simulation twins (`*_Sim.so`, what
//! `CTR_TARGET=Simulation` selects in CTRE's Python), whose simulated CANcoders run CTRE's own
//! device model in-process: no CAN, no network, no server. They keep each simulated device's
//! configuration in files under `./ctre_sim/` in the current directory. The runtime is a process-wide
//! singleton: one process uses either the hardware or the simulation runtime, never both.
//!
//! **The C ABI used** (learned from the `ctypes` declarations in CTRE's `phoenix6` Python package;
//! our own declarations): devices are addressed by a 32-bit hash from
//! `c_ctre_phoenix6_encode_device(id, "cancoder", bus)`; signals are fetched by SPN with
//! `c_ctre_phoenix6_get_signal`; configurations travel as text, one `"<spn>,<kind>_<value>\n"`
//! line per config (`f_` a decimal number, `s_` an integer), through
//! `c_ctre_phoenix6_set_configs` / `c_ctre_phoenix6_get_configs` and CTRE's
//! (de)serialisers; simulation inputs are set by name with
//! `c_ctre_phoenix6_platform_sim_set_physics_input(device_type, id, name, value)`.
//!
//! **Side effects of loading**: CTRE's diagnostics HTTP server is told never to start, and C's
//! `stdout` is pointed at standard error so CTRE's `[phoenix] …` lines cannot corrupt `--json`
//! output (see `send_c_stdout_to_stderr`). On hardware the first call can take several seconds
//! while CTRE's runtime brings the bus up.
//!
//! **Verified** against CTRE's simulation (`tests/ctre_phoenix_sim.rs`) and, for error paths,
//! CTRE's hardware runtime without a bus (`tests/ctre_phoenix_hardware.rs`); not yet against a
//! physical CANcoder (an `#[ignore]`d test does that when one is attached).
#![allow(unsafe_code)]

use std::collections::HashMap;
use std::ffi::{CStr, CString, OsString, c_char, c_int};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Duration;

use super::pigeon2::{
    FAULTS, MountPose, Pigeon2Backend, Pigeon2Faults, Pigeon2Reading, Pigeon2SimInputs,
};
use super::talonfx::{
    Control, FAULTS as TALONFX_FAULTS, FeedbackSource, FrcLock, Slot0, TalonFxBackend,
    TalonFxConfig, TalonFxFaults, TalonFxSimInputs, TalonFxStatus,
};
use super::{
    CancoderBackend, CancoderReading, CancoderSimInputs, CtreError, FirmwareVersion, MagnetConfig,
    MagnetHealth, SensorDirection, check_id, model,
};

/// A time in seconds reported by the runtime, as a [`Duration`]: a negative, NaN or infinite
/// value (never expected, but a value from outside is not trusted) is read as zero rather than
/// panicking in the conversion.
fn runtime_secs(s: f64) -> Duration {
    Duration::try_from_secs_f64(s).unwrap_or_default()
}

/// The environment variable that points at the Phoenix 6 runtime (a directory or a file).
pub const ENV_LIB: &str = "SWERVE_PHOENIX_LIB";

/// CTRE's system install directories, in search order.
pub const SYSTEM_DIRS: [&str; 2] = ["/usr/lib/phoenix6", "/usr/local/lib/phoenix6"];

/// The fix, shown whenever the runtime cannot be used.
const HOW_TO_INSTALL: &str = "install CTRE's Phoenix 6 runtime with `python3 -m pip install phoenix6` \
     (or CTRE's `sudo apt install phoenix6`), or set SWERVE_PHOENIX_LIB to the directory holding \
     libCTRE_PhoenixTools.so";

/// Which of CTRE's runtimes to load.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// Real devices on a SocketCAN interface (`libCTRE_PhoenixTools.so`).
    Hardware,
    /// CTRE's simulated devices (`libCTRE_PhoenixTools_Sim.so` and the `libCTRE_Sim*.so` device
    /// models beside it).
    Simulation,
}

impl Target {
    /// The library file this target loads.
    #[must_use]
    pub fn library_file(self) -> &'static str {
        match self {
            Self::Hardware => "libCTRE_PhoenixTools.so",
            Self::Simulation => "libCTRE_PhoenixTools_Sim.so",
        }
    }

    fn label(self) -> &'static str {
        match self {
            Self::Hardware => "hardware",
            Self::Simulation => "simulation",
        }
    }
}

/// Where the runtime was found.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// From `SWERVE_PHOENIX_LIB`.
    Env,
    /// From the `phoenix6` Python package.
    PythonPackage,
    /// From CTRE's system install.
    System,
}

/// The inputs of the runtime search, separated from the process environment so the search can
/// be tested.
#[derive(Debug, Clone)]
pub struct Search {
    /// The value of `SWERVE_PHOENIX_LIB`, if set.
    pub env: Option<OsString>,
    /// The `phoenix6` package directory as Python reports it: `Ok(None)` when Python answered that
    /// the package is not installed, `Err(reason)` when Python could not be asked.
    pub python_package: Result<Option<PathBuf>, String>,
    /// System directories to try.
    pub system_dirs: Vec<PathBuf>,
}

impl Search {
    /// The search this process would run: the real environment, `python3`, CTRE's system paths.
    #[must_use]
    pub fn from_environment() -> Self {
        let env = std::env::var_os(ENV_LIB).filter(|v| !v.is_empty());
        // Only ask Python when the variable does not decide.
        let python_package = if env.is_some() {
            Ok(None)
        } else {
            python_phoenix6_dir()
        };
        Self {
            env,
            python_package,
            system_dirs: SYSTEM_DIRS.iter().map(PathBuf::from).collect(),
        }
    }

    /// Finds the library for `target`, or explains (in one actionable message) why not.
    pub fn locate(&self, target: Target) -> Result<(PathBuf, Source), CtreError> {
        let file = target.library_file();
        if let Some(env) = &self.env {
            let p = PathBuf::from(env);
            if p.is_file() {
                return Ok((p, Source::Env));
            }
            if p.is_dir() {
                for c in [p.join(file), p.join("lib").join(file)] {
                    if c.is_file() {
                        return Ok((c, Source::Env));
                    }
                }
                return Err(unavailable(&format!(
                    "{ENV_LIB}={} holds no {file} (looked in it and in its lib/)",
                    p.display()
                )));
            }
            return Err(unavailable(&format!(
                "{ENV_LIB}={} does not exist",
                p.display()
            )));
        }
        let mut tried = vec![format!("{ENV_LIB} (unset)")];
        match &self.python_package {
            Ok(Some(pkg)) => {
                let c = pkg.join("lib").join(file);
                if c.is_file() {
                    return Ok((c, Source::PythonPackage));
                }
                tried.push(format!(
                    "the phoenix6 Python package at {} (no lib/{file})",
                    pkg.display()
                ));
            }
            Ok(None) => tried.push("python3 (phoenix6 is not installed)".to_owned()),
            Err(why) => tried.push(format!("python3 ({why})")),
        }
        for dir in &self.system_dirs {
            let c = dir.join(file);
            if c.is_file() {
                return Ok((c, Source::System));
            }
            tried.push(format!("{} (absent)", c.display()));
        }
        Err(unavailable(&format!(
            "{file} not found; looked at {}",
            tried.join(", ")
        )))
    }
}

impl Source {
    /// How the source is named in messages.
    #[must_use]
    pub fn describe(&self) -> &'static str {
        match self {
            Self::Env => "SWERVE_PHOENIX_LIB",
            Self::PythonPackage => "the phoenix6 Python package",
            Self::System => "CTRE's system install",
        }
    }
}

/// The version of the runtime whose library is `library` (as [`Search::locate`] found it), where
/// it can be told without loading it: the `Version:` of the `phoenix6` Python package's
/// `phoenix6-*.dist-info/METADATA` beside the package (`<site>/phoenix6/lib/<library>`), else
/// the `phoenix6` entry of dpkg's status file for a system install. `None` when neither says.
#[must_use]
pub fn runtime_version(library: &Path) -> Option<String> {
    let site = library.parent()?.parent()?.parent()?;
    if let Ok(dir) = std::fs::read_dir(site) {
        for e in dir.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with("phoenix6-") && name.ends_with(".dist-info") {
                let meta = std::fs::read_to_string(e.path().join("METADATA")).ok()?;
                return field(&meta, "Version");
            }
        }
    }
    if SYSTEM_DIRS.iter().any(|d| library.starts_with(d)) {
        let status = std::fs::read_to_string("/var/lib/dpkg/status").ok()?;
        return status
            .split("\n\n")
            .find(|stanza| field(stanza, "Package").as_deref() == Some("phoenix6"))
            .and_then(|stanza| field(stanza, "Version"));
    }
    None
}

/// The value of `Key: value` in an RFC 822-style block (Python's METADATA, dpkg's status).
fn field(text: &str, key: &str) -> Option<String> {
    text.lines().find_map(|l| {
        l.strip_prefix(key)
            .and_then(|r| r.strip_prefix(':'))
            .map(|v| v.trim().to_string())
    })
}

fn unavailable(detail: &str) -> CtreError {
    CtreError::RuntimeUnavailable(format!(
        "CANcoders need CTRE's Phoenix 6 runtime: {detail}. To fix: {HOW_TO_INSTALL} \
         (`swerve doctor` checks it with the rest of the setup)."
    ))
}

/// Asks `python3` where the `phoenix6` package is, without importing it.
fn python_phoenix6_dir() -> Result<Option<PathBuf>, String> {
    let script = "import importlib.util as u; s = u.find_spec('phoenix6'); \
                  print(s.submodule_search_locations[0] if s and s.submodule_search_locations else '')";
    let out = std::process::Command::new("python3")
        .args(["-c", script])
        .stdin(std::process::Stdio::null())
        .output()
        .map_err(|e| format!("could not run it: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "it failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let dir = String::from_utf8_lossy(&out.stdout).trim().to_owned();
    Ok(if dir.is_empty() {
        None
    } else {
        Some(PathBuf::from(dir))
    })
}

// ---------------------------------------------------------------------------------------------
// The C ABI.

/// One signal to fetch: a device hash and a signal number (SPN).
#[repr(C)]
#[derive(Clone, Copy, Default)]
struct SignalRequest {
    device_hash: u32,
    spn: u32,
}

/// One fetched signal.
#[repr(C)]
#[derive(Clone, Copy)]
struct SignalReturn {
    value: f64,
    units_key: u32,
    units: *const c_char,
    hw_timestamp_s: f64,
    sw_timestamp_s: f64,
    ecu_timestamp_s: f64,
    error: c_int,
}

impl Default for SignalReturn {
    fn default() -> Self {
        Self {
            value: 0.0,
            units_key: 0,
            units: std::ptr::null(),
            hw_timestamp_s: 0.0,
            sw_timestamp_s: 0.0,
            ecu_timestamp_s: 0.0,
            error: 0,
        }
    }
}

type EncodeDeviceFn = unsafe extern "C" fn(c_int, *const c_char, *const c_char, *mut u32) -> c_int;
type GetSignalFn = unsafe extern "C" fn(
    usize,
    *const SignalRequest,
    *mut SignalReturn,
    *const c_char,
    bool,
    f64,
) -> c_int;
type SetConfigsFn = unsafe extern "C" fn(
    c_int,
    *const c_char,
    c_int,
    f64,
    *const c_char,
    u32,
    bool,
    bool,
    bool,
) -> c_int;
type GetConfigsFn =
    unsafe extern "C" fn(c_int, *const c_char, c_int, f64, *mut *mut c_char, bool) -> c_int;
type SerializeIntFn = unsafe extern "C" fn(c_int, c_int, *mut *mut c_char) -> c_int;
type DeserializeDoubleFn = unsafe extern "C" fn(c_int, *const c_char, u32, *mut f64) -> c_int;
type DeserializeIntFn = unsafe extern "C" fn(c_int, *const c_char, u32, *mut c_int) -> c_int;
type FreeMemoryFn = unsafe extern "C" fn(*mut *mut c_char) -> c_int;
type SimCreateFn = unsafe extern "C" fn(c_int, c_int) -> i32;
type SimSetInputFn = unsafe extern "C" fn(c_int, c_int, *const c_char, f64) -> i32;
type TimeFn = unsafe extern "C" fn() -> f64;
type SerializeDoubleFn = unsafe extern "C" fn(c_int, f64, *mut *mut c_char) -> c_int;
type SerializeBoolFn = unsafe extern "C" fn(c_int, bool, *mut *mut c_char) -> c_int;
type DeserializeBoolFn = unsafe extern "C" fn(c_int, *const c_char, u32, *mut bool) -> c_int;
/// `DutyCycleOut` / `VoltageOut`: network, hash, update Hz, output, `EnableFOC`,
/// `OverrideBrakeDurNeutral`, `LimitForwardMotion`, `LimitReverseMotion`,
/// `IgnoreHardwareLimits`, `IgnoreSoftwareLimits`, `UseTimesync` (phoenix6 26.x ctypes).
type OpenLoopFn = unsafe extern "C" fn(
    *const c_char,
    u32,
    f64,
    f64,
    bool,
    bool,
    bool,
    bool,
    bool,
    bool,
    bool,
) -> c_int;
/// `PositionVoltage` / `VelocityVoltage`: network, hash, update Hz, position (velocity), velocity
/// (acceleration), `EnableFOC`, `FeedForward`, `Slot`, then the six flags as above.
type ClosedLoopFn = unsafe extern "C" fn(
    *const c_char,
    u32,
    f64,
    f64,
    f64,
    bool,
    f64,
    c_int,
    bool,
    bool,
    bool,
    bool,
    bool,
    bool,
) -> c_int;
type NeutralFn = unsafe extern "C" fn(*const c_char, u32, f64, bool) -> c_int;
type FeedEnableFn = unsafe extern "C" fn(i32) -> c_int;
type EnableStateFn = unsafe extern "C" fn() -> bool;
type SimGetValueFn = unsafe extern "C" fn(c_int, c_int, *const c_char, *mut f64) -> i32;
type DiagStartFn = unsafe extern "C" fn(f64);

/// Signal numbers (SPNs) and config numbers, from CTRE's `phoenix6.spns.SpnValue`.
mod spn {
    pub const VERSION_FULL: u32 = 738;
    pub const SENSOR_DIRECTION: i32 = 828;
    pub const MAGNET_OFFSET: i32 = 987;
    pub const DISCONTINUITY_POINT: i32 = 2457;
    pub const VELOCITY: u32 = 1952;
    pub const ABSOLUTE_POSITION: u32 = 1954;
    pub const MAGNET_HEALTH: u32 = 1959;
    pub const PIGEON2_YAW: u32 = 949;
    pub const PIGEON2_ANGULAR_VELOCITY_Z_WORLD: u32 = 969;
    pub const PIGEON2_MOUNT_POSE_YAW: i32 = 934;
    pub const PIGEON2_MOUNT_POSE_PITCH: i32 = 935;
    pub const PIGEON2_MOUNT_POSE_ROLL: i32 = 936;
    // Talon FX (TALONFX.md §1, checked against phoenix6 26.3.0 `spns/spn_value.py`).
    pub const FRC_LOCK: u32 = 830;
    pub const TALONFX_SET_SENSOR_POSITION: i32 = 992;
    pub const TALONFX_MOTOR_VOLTAGE: u32 = 1772;
    pub const TALONFX_STATOR_CURRENT: u32 = 1779;
    pub const TALONFX_SUPPLY_CURRENT: u32 = 1780;
    pub const TALONFX_SUPPLY_VOLTAGE: u32 = 1781;
    pub const TALONFX_DEVICE_TEMP: u32 = 1782;
    pub const TALONFX_VELOCITY: u32 = 1789;
    pub const TALONFX_POSITION: u32 = 1790;
    pub const TALONFX_CONTROL_MODE: u32 = 1799;
    pub const TALONFX_ROBOT_ENABLE: u32 = 1807;
    pub const TALONFX_DEVICE_ENABLE: u32 = 1808;
    pub const SLOT0_KP: i32 = 1877;
    pub const SLOT0_KI: i32 = 1878;
    pub const SLOT0_KD: i32 = 1879;
    pub const SLOT0_KS: i32 = 1880;
    pub const SLOT0_KV: i32 = 1881;
    pub const SLOT0_KA: i32 = 1882;
    pub const INVERTED: i32 = 1901;
    pub const NEUTRAL_MODE: i32 = 1904;
    pub const STATOR_LIMIT: i32 = 1906;
    pub const STATOR_LIMIT_ENABLE: i32 = 1907;
    pub const SUPPLY_LIMIT: i32 = 1908;
    pub const SUPPLY_LIMIT_ENABLE: i32 = 1909;
    pub const PEAK_FORWARD_V: i32 = 1912;
    pub const PEAK_REVERSE_V: i32 = 1913;
    pub const SENSOR_TO_MECHANISM: i32 = 1918;
    pub const ROTOR_TO_SENSOR: i32 = 1919;
    pub const FEEDBACK_SOURCE: i32 = 1920;
    pub const FEEDBACK_REMOTE_ID: i32 = 1921;
    pub const CONTINUOUS_WRAP: i32 = 1985;
}

/// How often a configuration read or write is tried before its error is reported. CTRE's own
/// examples retry config applies (up to 5 times), since one can fail transiently (e.g. `TxFailed`
/// on a busy bus).
const CONFIG_ATTEMPTS: usize = 3;

/// A Phoenix 6 device model this backend addresses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Model {
    Cancoder,
    Pigeon2,
    TalonFx,
}

impl Model {
    /// The model string of `c_ctre_phoenix6_encode_device` (CTRE's Python: `"cancoder"`,
    /// `"pigeon 2"`, `hardware/core/core_*.py`).
    fn model(self) -> &'static CStr {
        match self {
            Self::Cancoder => c"cancoder",
            Self::Pigeon2 => c"pigeon 2",
            Self::TalonFx => c"talon fx",
        }
    }

    /// CTRE's simulation device type (`phoenix6.sim.DeviceType` in phoenix6 26.3.0:
    /// `P6_TalonFXType = 4`, `P6_CANcoderType = 5`, `P6_Pigeon2Type = 6`; TALONFX.md's 5 for
    /// the Talon came from an older copy).
    fn sim_type(self) -> c_int {
        match self {
            Self::TalonFx => 4,
            Self::Cancoder => 5,
            Self::Pigeon2 => 6,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Self::Cancoder => super::CANCODER,
            Self::Pigeon2 => super::PIGEON2,
            Self::TalonFx => super::TALONFX,
        }
    }
}

/// The loaded runtime: the entry points, valid for the rest of the process (the library is never
/// unloaded: CTRE's background threads run inside it).
struct Runtime {
    target: Target,
    path: PathBuf,
    encode_device: EncodeDeviceFn,
    get_signal: GetSignalFn,
    set_configs: SetConfigsFn,
    get_configs: GetConfigsFn,
    serialize_int: SerializeIntFn,
    deserialize_double: DeserializeDoubleFn,
    deserialize_int: DeserializeIntFn,
    free_memory: FreeMemoryFn,
    sim_create: SimCreateFn,
    sim_set_input: SimSetInputFn,
    current_time: TimeFn,
    talon: TalonEntryPoints,
}

/// The entry points only the Talon FX uses.
struct TalonEntryPoints {
    serialize_double: SerializeDoubleFn,
    serialize_bool: SerializeBoolFn,
    deserialize_bool: DeserializeBoolFn,
    duty_cycle_out: OpenLoopFn,
    voltage_out: OpenLoopFn,
    position_voltage: ClosedLoopFn,
    velocity_voltage: ClosedLoopFn,
    neutral_out: NeutralFn,
    feed_enable: FeedEnableFn,
    enable_state: EnableStateFn,
    sim_get_value: SimGetValueFn,
}

static RUNTIME: Mutex<Option<&'static Runtime>> = Mutex::new(None);

/// The simulated devices created in this process's runtime.
static SIM_CREATED: Mutex<Vec<(Model, u8)>> = Mutex::new(Vec::new());

/// Set once a simulated Talon FX has not answered `FrcLock` (CTRE's simulation, 26.3.0, never
/// publishes it): the process's other simulated Talons are not waited for.
static SIM_FRC_LOCK_UNPUBLISHED: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(false);

impl Runtime {
    /// Loads (once per process) and returns the runtime for `target`.
    fn get(target: Target, search: &Search) -> Result<&'static Self, CtreError> {
        let mut slot = RUNTIME
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some(rt) = *slot {
            if rt.target != target {
                return Err(CtreError::Unsupported(format!(
                    "this process already loaded CTRE's {} runtime ({}); it cannot also load the {} one",
                    rt.target.label(),
                    rt.path.display(),
                    target.label()
                )));
            }
            return Ok(rt);
        }
        let (path, _source) = search.locate(target)?;
        let rt: &'static Self = Box::leak(Box::new(Self::load(target, &path)?));
        *slot = Some(rt);
        Ok(rt)
    }

    fn load(target: Target, path: &Path) -> Result<Self, CtreError> {
        let fail = |e: &dyn std::fmt::Display| {
            unavailable(&format!("{} could not be loaded ({e})", path.display()))
        };
        send_c_stdout_to_stderr();
        // SAFETY: loading a shared library runs its initialisers. CTRE's Phoenix 6 libraries are
        // built to be loaded this way (CTRE's own Python package does the same with ctypes).
        let lib = unsafe { libloading::Library::new(path) }.map_err(|e| fail(&e))?;
        // SAFETY (all of `sym!`): each type matches the C declaration of that function in CTRE's
        // phoenix6 26.x Python ctypes layer; the library is leaked below, so the pointers stay
        // valid for the rest of the process.
        macro_rules! sym {
            ($name:literal) => {
                *unsafe { lib.get(concat!($name, "\0").as_bytes()) }.map_err(|e| fail(&e))?
            };
        }
        let rt = Self {
            target,
            path: path.to_owned(),
            encode_device: sym!("c_ctre_phoenix6_encode_device"),
            get_signal: sym!("c_ctre_phoenix6_get_signal"),
            set_configs: sym!("c_ctre_phoenix6_set_configs"),
            get_configs: sym!("c_ctre_phoenix6_get_configs"),
            serialize_int: sym!("c_ctre_phoenix6_serialize_int"),
            deserialize_double: sym!("c_ctre_phoenix6_deserialize_double"),
            deserialize_int: sym!("c_ctre_phoenix6_deserialize_int"),
            free_memory: sym!("c_ctre_phoenix6_free_memory"),
            sim_create: sym!("c_ctre_phoenix6_platform_sim_create"),
            sim_set_input: sym!("c_ctre_phoenix6_platform_sim_set_physics_input"),
            current_time: sym!("c_ctre_phoenix6_get_current_time_seconds"),
            talon: TalonEntryPoints {
                serialize_double: sym!("c_ctre_phoenix6_serialize_double"),
                serialize_bool: sym!("c_ctre_phoenix6_serialize_bool"),
                deserialize_bool: sym!("c_ctre_phoenix6_deserialize_bool"),
                duty_cycle_out: sym!("c_ctre_phoenix6_RequestControlDutyCycleOut"),
                voltage_out: sym!("c_ctre_phoenix6_RequestControlVoltageOut"),
                position_voltage: sym!("c_ctre_phoenix6_RequestControlPositionVoltage"),
                velocity_voltage: sym!("c_ctre_phoenix6_RequestControlVelocityVoltage"),
                neutral_out: sym!("c_ctre_phoenix6_RequestControlNeutralOut"),
                feed_enable: sym!("c_ctre_phoenix6_unmanaged_feed_enable"),
                enable_state: sym!("c_ctre_phoenix6_unmanaged_get_enable_state"),
                sim_get_value: sym!("c_ctre_phoenix6_platform_sim_get_physics_value"),
            },
        };
        let diag_start: DiagStartFn = sym!("c_Phoenix_Diagnostics_SetSecondsToStart");
        // SAFETY: takes a plain double; a negative value tells CTRE's runtime never to start its
        // diagnostics HTTP server (a bring-up tool must not open network ports unasked).
        unsafe { diag_start(-1.0) };
        std::mem::forget(lib);
        Ok(rt)
    }

    /// Takes ownership of a string the runtime allocated, and frees it with the runtime.
    fn take_string(&self, mut ptr: *mut c_char) -> Option<String> {
        if ptr.is_null() {
            return None;
        }
        // SAFETY: `ptr` is a NUL-terminated string the runtime just returned to us.
        let s = unsafe { CStr::from_ptr(ptr) }
            .to_string_lossy()
            .into_owned();
        // SAFETY: the runtime allocated it and documents `free_memory` as its release function;
        // it is freed exactly once.
        unsafe { (self.free_memory)(&raw mut ptr) };
        Some(s)
    }

    fn now(&self) -> Duration {
        // SAFETY: no arguments; returns the runtime's monotonic clock in seconds.
        runtime_secs(unsafe { (self.current_time)() })
    }
}

/// Points C's `stdout` at standard error, once, before CTRE's runtime is loaded.
///
/// CTRE's runtime prints progress lines (`[phoenix] CANbus Connected: …`) with `printf` and
/// `std::cout`, from background threads at any time. On standard output they would corrupt
/// `--json` output, so they go to standard error instead. Rust's own `print!` writes to file
/// descriptor 1 directly and is unaffected. glibc documents `stdout` as an ordinary assignable
/// variable (glibc manual, "Standard Streams"); libstdc++ is first loaded with CTRE's runtime
/// (this binary does not link it), so `std::cout` binds to the redirected stream.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn send_c_stdout_to_stderr() {
    #[repr(C)]
    struct CFile {
        _opaque: [u8; 0],
    }
    unsafe extern "C" {
        static mut stdout: *mut CFile;
        fn dup(fd: c_int) -> c_int;
        fn fdopen(fd: c_int, mode: *const c_char) -> *mut CFile;
        fn setvbuf(stream: *mut CFile, buf: *mut c_char, mode: c_int, size: usize) -> c_int;
        fn fflush(stream: *mut CFile) -> c_int;
    }
    const LINE_BUFFERED: c_int = 1; // glibc's _IOLBF
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // SAFETY: plain libc calls on file descriptor 2; on any failure nothing is changed.
        // Replacing `stdout` happens before CTRE's threads exist (they start when the library
        // is loaded, after this), and this crate never uses C stdio itself, so no other thread
        // reads the variable while it is written.
        unsafe {
            let fd = dup(2);
            if fd < 0 {
                return;
            }
            let stream = fdopen(fd, c"w".as_ptr());
            if stream.is_null() {
                return;
            }
            setvbuf(stream, std::ptr::null_mut(), LINE_BUFFERED, 0);
            fflush(stdout);
            stdout = stream;
        }
    });
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn send_c_stdout_to_stderr() {}

/// A CTRE status code, with its name for the common ones (CTRE `StatusCode`).
fn status_name(code: c_int) -> &'static str {
    match code {
        0 => "OK",
        -102 => "EcuIsNotPresent",
        -128 => "NoConfigs",
        -129 => "ConfigFailed",
        -132 => "ConfigReadWriteMismatch",
        1000 => "CanMessageStale",
        -1002 => "InvalidParamValue",
        -1001 => "TxFailed",
        -1003 => "RxTimeout",
        -1004 => "TxTimeout",
        -1008 => "FirmwareTooOld",
        -1200 => "SigNotUpdated",
        -10001 => "InvalidNetwork",
        -10021 => "CouldNotRetrieveV6Firmware",
        -10030 => "ApiTooOld",
        -10044 => "InvalidDeviceId",
        _ if code > 0 => "warning",
        _ => "error",
    }
}

/// Whether a status code means "the device did not answer".
fn is_no_response(code: c_int) -> bool {
    matches!(code, -102 | 1000 | -1001 | -1003 | -1004 | -1200 | -10021)
}

// ---------------------------------------------------------------------------------------------
// The backend.

/// How long one operation may wait for the device. CANcoder position frames arrive every 10 ms
/// by default and version frames every 250 ms (CTRE's default 4 Hz).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timeouts {
    /// For a fresh position/velocity/health sample.
    pub signal: Duration,
    /// For the firmware version.
    pub version: Duration,
    /// For a configuration read or write.
    pub config: Duration,
}

impl Default for Timeouts {
    fn default() -> Self {
        Self {
            signal: Duration::from_millis(250),
            version: Duration::from_secs(1),
            config: Duration::from_millis(250),
        }
    }
}

/// CANcoders through CTRE's Phoenix 6 runtime.
pub struct PhoenixBackend {
    rt: &'static Runtime,
    bus: CString,
    name: String,
    hashes: HashMap<(Model, u8), u32>,
    /// Pigeon 2s whose yaw has been read once (the first read waits for it: a signal never
    /// asked for before has no value to refresh).
    pigeons_read: Vec<u8>,
    /// Talon FXs whose status has been read once (as for the Pigeon 2s).
    talons_read: Vec<u8>,
    timeouts: Timeouts,
}

impl std::fmt::Debug for PhoenixBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PhoenixBackend")
            .field("name", &self.name)
            .field("runtime", &self.rt.path)
            .finish_non_exhaustive()
    }
}

impl PhoenixBackend {
    /// Real CANcoders on SocketCAN interface `bus` (`can0`, a CANivore name; empty = `can0`),
    /// through the runtime found by [`Search::from_environment`].
    pub fn open(bus: &str) -> Result<Self, CtreError> {
        Self::open_with(Target::Hardware, bus, &Search::from_environment())
    }

    /// CTRE's simulated CANcoders (the `*_Sim` libraries).
    pub fn open_simulation() -> Result<Self, CtreError> {
        Self::open_with(Target::Simulation, "", &Search::from_environment())
    }

    /// Opens `target` on `bus` with an explicit runtime search.
    pub fn open_with(target: Target, bus: &str, search: &Search) -> Result<Self, CtreError> {
        let rt = Runtime::get(target, search)?;
        let bus_c = CString::new(bus).map_err(|_| {
            CtreError::Unsupported(format!("CAN bus name {bus:?} contains a NUL byte"))
        })?;
        let name = match target {
            Target::Hardware if bus.is_empty() => "phoenix6 (can0)".to_owned(),
            Target::Hardware => format!("phoenix6 ({bus})"),
            Target::Simulation => "phoenix6 simulation".to_owned(),
        };
        Ok(Self {
            rt,
            bus: bus_c,
            name,
            hashes: HashMap::new(),
            pigeons_read: Vec::new(),
            talons_read: Vec::new(),
            timeouts: Timeouts::default(),
        })
    }

    /// Replaces the timeouts.
    #[must_use]
    pub fn with_timeouts(mut self, timeouts: Timeouts) -> Self {
        self.timeouts = timeouts;
        self
    }

    /// The library file in use.
    #[must_use]
    pub fn runtime_path(&self) -> &Path {
        &self.rt.path
    }

    /// Whether this backend drives CTRE's simulated devices.
    #[must_use]
    pub fn is_simulation(&self) -> bool {
        self.rt.target == Target::Simulation
    }

    fn bus_label(&self) -> String {
        match self.rt.target {
            Target::Simulation => "simulation".to_owned(),
            Target::Hardware if self.bus.as_bytes().is_empty() => "can0".to_owned(),
            Target::Hardware => self.bus.to_string_lossy().into_owned(),
        }
    }

    fn phoenix_error(&self, id: u8, code: c_int, action: &str) -> CtreError {
        self.phoenix_error_of(Model::Cancoder, id, code, action)
    }

    fn phoenix_error_of(&self, model: Model, id: u8, code: c_int, action: &str) -> CtreError {
        if is_no_response(code) {
            let mut detail = format!(
                "Phoenix 6 status {code} {} while {action}",
                status_name(code)
            );
            if let Some(missing) = self.missing_interface() {
                detail += "; this machine has no network interface `";
                detail += &missing;
                detail += "` (`swerve doctor -i ";
                detail += &missing;
                detail += "` lists the CAN interfaces here)";
            }
            CtreError::NotResponding {
                device: model.label(),
                id,
                bus: self.bus_label(),
                detail,
            }
        } else {
            CtreError::Phoenix {
                device: model.label(),
                id,
                bus: self.bus_label(),
                code,
                name: status_name(code).to_owned(),
                action: action.to_owned(),
            }
        }
    }

    /// On hardware, the bus name when no network interface of that name exists ("*", any
    /// CANivore, is never reported).
    fn missing_interface(&self) -> Option<String> {
        if self.rt.target != Target::Hardware {
            return None;
        }
        let bus = self.bus_label();
        let exists = Path::new("/sys/class/net").join(&bus).exists();
        (!exists && bus != "*").then_some(bus)
    }

    /// The device hash for `model` `id` (and, in simulation, the simulated device itself).
    fn device_of(&mut self, model: Model, id: u8) -> Result<u32, CtreError> {
        check_id(id)?;
        if let Some(&h) = self.hashes.get(&(model, id)) {
            return Ok(h);
        }
        if self.rt.target == Target::Simulation {
            // Simulated devices belong to the process-wide runtime: created once, whichever
            // backend asks first (CTRE refuses a second creation).
            let mut created = SIM_CREATED
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if !created.contains(&(model, id)) {
                // SAFETY: two plain integers; creates CTRE's simulated device `id`.
                let code = unsafe { (self.rt.sim_create)(model.sim_type(), c_int::from(id)) };
                if code < 0 {
                    return Err(self.phoenix_error_of(
                        model,
                        id,
                        code,
                        "creating the simulated device",
                    ));
                }
                created.push((model, id));
            }
        }
        let mut hash = 0u32;
        // SAFETY: the strings are NUL-terminated and outlive the call; `hash` is a valid out
        // pointer for one u32.
        let code = unsafe {
            (self.rt.encode_device)(
                c_int::from(id),
                model.model().as_ptr(),
                self.bus.as_ptr(),
                &raw mut hash,
            )
        };
        if code < 0 || hash == 0 {
            return Err(self.phoenix_error_of(
                model,
                id,
                code.min(-10044),
                "addressing the device",
            ));
        }
        self.hashes.insert((model, id), hash);
        Ok(hash)
    }

    /// Fetches `spns` of CANcoder `id`, waiting up to `timeout` for fresh values of all of them.
    fn signals<const N: usize>(
        &mut self,
        id: u8,
        spns: [u32; N],
        timeout: Duration,
        action: &str,
    ) -> Result<[SignalReturn; N], CtreError> {
        self.signals_of(Model::Cancoder, id, spns, Some(timeout), action)
    }

    /// The firmware version of `model` `id` (SPN `VERSION_FULL`, packed major first).
    fn firmware_of(&mut self, model: Model, id: u8) -> Result<FirmwareVersion, CtreError> {
        let [version] = self.signals_of(
            model,
            id,
            [spn::VERSION_FULL],
            Some(self.timeouts.version),
            "reading the firmware version",
        )?;
        Ok(FirmwareVersion::from_packed(version.value as u32))
    }

    /// The names of `model` `id`'s active and sticky faults, from a table of (name, active SPN,
    /// sticky SPN): a fault is named when its signal is non-zero.
    fn faults_of<const N: usize>(
        &mut self,
        model: Model,
        id: u8,
        table: &[(&'static str, u32, u32); N],
    ) -> Result<(Vec<&'static str>, Vec<&'static str>), CtreError> {
        let timeout = Some(self.timeouts.version);
        let a = self.signals_of(model, id, table.map(|f| f.1), timeout, "reading the faults")?;
        let s = self.signals_of(model, id, table.map(|f| f.2), timeout, "reading the faults")?;
        let named = |r: &[SignalReturn]| -> Vec<&'static str> {
            table
                .iter()
                .zip(r)
                .filter(|(_, v)| v.value != 0.0)
                .map(|(f, _)| f.0)
                .collect()
        };
        Ok((named(&a), named(&s)))
    }

    /// Fetches `spns` of `model` `id`: waiting up to `timeout` for fresh values of all of them,
    /// or (`None`) the latest values without waiting (CTRE's `refresh()`).
    fn signals_of<const N: usize>(
        &mut self,
        model: Model,
        id: u8,
        spns: [u32; N],
        timeout: Option<Duration>,
        action: &str,
    ) -> Result<[SignalReturn; N], CtreError> {
        let hash = self.device_of(model, id)?;
        let requests = spns.map(|spn| SignalRequest {
            device_hash: hash,
            spn,
        });
        let mut returns = [SignalReturn::default(); N];
        // SAFETY: `requests` and `returns` are arrays of exactly N elements of the C layouts
        // CTRE declares (`SignalValues`, `ReturnValues`); the bus string outlives the call. The
        // returned `units` pointers are never dereferenced.
        let code = unsafe {
            (self.rt.get_signal)(
                N,
                requests.as_ptr(),
                returns.as_mut_ptr(),
                self.bus.as_ptr(),
                timeout.is_some(),
                timeout.map_or(0.0, |t| t.as_secs_f64()),
            )
        };
        if let Some(bad) = returns.iter().map(|r| r.error).find(|&e| e != 0) {
            return Err(self.phoenix_error_of(model, id, bad, action));
        }
        if code != 0 {
            return Err(self.phoenix_error_of(model, id, code, action));
        }
        Ok(returns)
    }

    /// Reads the device's whole configuration as CTRE's text form.
    fn config_text(&mut self, id: u8) -> Result<String, CtreError> {
        self.config_text_of(Model::Cancoder, id)
    }

    fn config_text_of(&mut self, model: Model, id: u8) -> Result<String, CtreError> {
        let hash = self.device_of(model, id)?;
        let mut code = 0;
        for _ in 0..CONFIG_ATTEMPTS {
            let mut out: *mut c_char = std::ptr::null_mut();
            // SAFETY: the bus string outlives the call; `out` is a valid out pointer that
            // receives a runtime-allocated string (freed by `take_string`). The hash is passed
            // as C `int`, as CTRE declares it.
            code = unsafe {
                (self.rt.get_configs)(
                    0,
                    self.bus.as_ptr(),
                    hash as c_int,
                    self.timeouts.config.as_secs_f64(),
                    &raw mut out,
                    false,
                )
            };
            let text = self.rt.take_string(out);
            if code == 0 {
                return text.ok_or_else(|| {
                    self.phoenix_error_of(model, id, -128, "reading the configuration")
                });
            }
        }
        Err(self.phoenix_error_of(model, id, code, "reading the configuration"))
    }

    fn deserialize_double(&self, id: u8, text: &str, spn: i32) -> Result<f64, CtreError> {
        let mut v = 0.0f64;
        // SAFETY: `text` is valid for `len` bytes for the call (CTRE takes pointer + length);
        // `v` is a valid out pointer.
        let code = unsafe {
            (self.rt.deserialize_double)(spn, text.as_ptr().cast(), text.len() as u32, &raw mut v)
        };
        if code != 0 {
            return Err(self.phoenix_error(id, code, "decoding the configuration"));
        }
        Ok(v)
    }

    fn deserialize_int(&self, id: u8, text: &str, spn: i32) -> Result<c_int, CtreError> {
        let mut v: c_int = 0;
        // SAFETY: as in `deserialize_double`.
        let code = unsafe {
            (self.rt.deserialize_int)(spn, text.as_ptr().cast(), text.len() as u32, &raw mut v)
        };
        if code != 0 {
            return Err(self.phoenix_error(id, code, "decoding the configuration"));
        }
        Ok(v)
    }

    /// Encodes a magnet configuration in CTRE's config text. Doubles are written with Rust's
    /// shortest exact decimal (CTRE's own serialiser keeps only 6 significant digits, which
    /// loses a count on about half of all exact offsets, see [`model`]); the direction goes
    /// through CTRE's integer serialiser.
    fn encode_config(&self, id: u8, config: &MagnetConfig) -> Result<String, CtreError> {
        let mut out: *mut c_char = std::ptr::null_mut();
        let direction = config.sensor_direction.to_ctre() as c_int;
        // SAFETY: plain integers in; `out` receives a runtime-allocated string (freed by
        // `take_string`).
        let code =
            unsafe { (self.rt.serialize_int)(spn::SENSOR_DIRECTION, direction, &raw mut out) };
        let direction_text = self.rt.take_string(out);
        if code != 0 {
            return Err(self.phoenix_error(id, code, "encoding the configuration"));
        }
        let direction_text = direction_text
            .ok_or_else(|| self.phoenix_error(id, -128, "encoding the configuration"))?;
        // `+ 0.0` turns −0.0 into 0.0, so the text never says "-0".
        Ok(format!(
            "{direction_text}{},f_{}\n{},f_{}\n",
            spn::MAGNET_OFFSET,
            config.magnet_offset_rotations + 0.0,
            spn::DISCONTINUITY_POINT,
            config.discontinuity_point_rotations + 0.0
        ))
    }

    /// Waits for two fresh position samples, so a read after a write or a simulation input sees
    /// the new state (one sample may already have been in flight).
    fn settle(&mut self, id: u8) -> Result<(), CtreError> {
        for _ in 0..2 {
            self.signals(
                id,
                [spn::ABSOLUTE_POSITION],
                self.timeouts.signal,
                "reading the position",
            )?;
        }
        Ok(())
    }

    fn set_sim_input(&mut self, id: u8, input: &CStr, value: f64) -> Result<(), CtreError> {
        self.set_sim_input_of(Model::Cancoder, id, input, value)?;
        self.settle(id)
    }

    fn set_sim_input_of(
        &mut self,
        model: Model,
        id: u8,
        input: &CStr,
        value: f64,
    ) -> Result<(), CtreError> {
        if self.rt.target != Target::Simulation {
            return Err(CtreError::Unsupported(format!(
                "{}: simulation inputs exist only on CTRE's simulated devices",
                self.name
            )));
        }
        self.device_of(model, id)?;
        // SAFETY: plain integers and a NUL-terminated input name that outlives the call.
        let code = unsafe {
            (self.rt.sim_set_input)(model.sim_type(), c_int::from(id), input.as_ptr(), value)
        };
        if code != 0 {
            return Err(self.phoenix_error_of(model, id, code, "setting a simulation input"));
        }
        Ok(())
    }

    /// Applies configs in CTRE's text form to `model` `id` (a few attempts: one can fail
    /// transiently). Flags as CTRE's Python `apply()` of one config group: not future-proof
    /// (other configs are left alone), no override-if-duplicate, the third flag false.
    fn apply_configs(
        &mut self,
        model: Model,
        id: u8,
        text: &str,
        action: &str,
    ) -> Result<(), CtreError> {
        self.apply_configs_flags(model, id, text, action, false)
    }

    /// [`Self::apply_configs`], with CTRE's `override_if_duplicate` flag (true for commands
    /// sent as configs, such as `set_position`: CTRE's Python does so).
    fn apply_configs_flags(
        &mut self,
        model: Model,
        id: u8,
        text: &str,
        action: &str,
        override_if_duplicate: bool,
    ) -> Result<(), CtreError> {
        let hash = self.device_of(model, id)?;
        let c_text = CString::new(text).map_err(|_| {
            CtreError::InvalidConfig("configuration text contains a NUL byte".to_owned())
        })?;
        let mut code = 0;
        for _ in 0..CONFIG_ATTEMPTS {
            // SAFETY: the strings outlive the call and `len` is the text's length; the hash is
            // passed as C `int`, as CTRE declares it.
            code = unsafe {
                (self.rt.set_configs)(
                    0,
                    self.bus.as_ptr(),
                    hash as c_int,
                    self.timeouts.config.as_secs_f64(),
                    c_text.as_ptr(),
                    text.len() as u32,
                    false,
                    override_if_duplicate,
                    false,
                )
            };
            if code == 0 {
                return Ok(());
            }
        }
        Err(self.phoenix_error_of(model, id, code, action))
    }

    /// Waits for two fresh yaw samples of Pigeon 2 `id` (one may already have been in flight
    /// when an input changed).
    fn settle_pigeon2(&mut self, id: u8) -> Result<(), CtreError> {
        for _ in 0..2 {
            self.signals_of(
                Model::Pigeon2,
                id,
                [spn::PIGEON2_YAW],
                Some(self.timeouts.signal),
                "reading the yaw",
            )?;
        }
        Ok(())
    }
}

/// Whether a read-back configuration is what the device stores for `written` (CTRE's
/// quantisation, [`model::stored_config`]), allowing one count for firmware rounding differences
/// and treating offsets a whole rotation apart (+1 / −1) as equal.
fn config_matches(written: &MagnetConfig, read: &MagnetConfig) -> bool {
    let expected = model::stored_config(written);
    let counts = |r: f64| (r * model::COUNTS_PER_ROTATION as f64).round() as i64;
    let disc_ok = (counts(expected.discontinuity_point_rotations)
        - counts(read.discontinuity_point_rotations))
    .abs()
        <= 1;
    model::offsets_agree(
        expected.magnet_offset_rotations,
        read.magnet_offset_rotations,
    ) && disc_ok
        && expected.sensor_direction == read.sensor_direction
}

impl PhoenixBackend {
    /// CANcoder `id`'s latest position, velocity and magnet health **without waiting** for a
    /// fresh frame (CTRE's `refresh()`): stamped when the frame arrived, on [`Self::now`]'s
    /// clock. For CTRE's simulation glue, which stamps it on the simulator's clock itself.
    pub fn read_latest(&mut self, id: u8) -> Result<CancoderReading, CtreError> {
        self.cancoder_reading(id, None)
    }

    fn cancoder_reading(
        &mut self,
        id: u8,
        wait: Option<Duration>,
    ) -> Result<CancoderReading, CtreError> {
        let [position, velocity, health] = self.signals_of(
            Model::Cancoder,
            id,
            [spn::ABSOLUTE_POSITION, spn::VELOCITY, spn::MAGNET_HEALTH],
            wait,
            "reading position, velocity and magnet health",
        )?;
        Ok(CancoderReading {
            absolute_position_rotations: position.value,
            velocity_rps: velocity.value,
            magnet_health: MagnetHealth::from_ctre(health.value.round() as i64),
            timestamp: runtime_secs(position.sw_timestamp_s),
        })
    }
}

impl CancoderBackend for PhoenixBackend {
    fn name(&self) -> &str {
        &self.name
    }

    fn now(&self) -> Duration {
        self.rt.now()
    }

    fn read(&mut self, id: u8) -> Result<CancoderReading, CtreError> {
        self.cancoder_reading(id, Some(self.timeouts.signal))
    }

    fn config(&mut self, id: u8) -> Result<MagnetConfig, CtreError> {
        let text = self.config_text(id)?;
        let direction = self.deserialize_int(id, &text, spn::SENSOR_DIRECTION)?;
        let offset = self.deserialize_double(id, &text, spn::MAGNET_OFFSET)?;
        let disc = self.deserialize_double(id, &text, spn::DISCONTINUITY_POINT)?;
        let sensor_direction =
            SensorDirection::from_ctre(i64::from(direction)).ok_or_else(|| CtreError::Phoenix {
                device: super::CANCODER,
                id,
                bus: self.bus_label(),
                code: direction,
                name: "unknown SensorDirection".to_owned(),
                action: "decoding the configuration".to_owned(),
            })?;
        Ok(MagnetConfig {
            magnet_offset_rotations: offset,
            sensor_direction,
            discontinuity_point_rotations: disc,
        })
    }

    fn write_config(&mut self, id: u8, config: &MagnetConfig) -> Result<(), CtreError> {
        config.validate()?;
        let text = self.encode_config(id, config)?;
        self.apply_configs(
            Model::Cancoder,
            id,
            &text,
            "writing the magnet configuration",
        )?;
        let read = self.config(id)?;
        if !config_matches(config, &read) {
            return Err(CtreError::VerifyFailed {
                id,
                bus: self.bus_label(),
                wrote: format!("{config:?}"),
                read: format!("{read:?}"),
            });
        }
        self.settle(id)
    }

    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        let [version] = self.signals(
            id,
            [spn::VERSION_FULL],
            self.timeouts.version,
            "reading the firmware version",
        )?;
        Ok(FirmwareVersion::from_packed(version.value as u32))
    }
}

impl CancoderSimInputs for PhoenixBackend {
    fn set_raw_position(&mut self, id: u8, rotations: f64) -> Result<(), CtreError> {
        self.set_sim_input(id, c"RawPosition", rotations)
    }

    fn set_raw_velocity(&mut self, id: u8, rps: f64) -> Result<(), CtreError> {
        self.set_sim_input(id, c"Velocity", rps)
    }

    fn set_magnet_health(&mut self, id: u8, health: MagnetHealth) -> Result<(), CtreError> {
        self.set_sim_input(id, c"MagnetHealth", health.to_ctre() as f64)
    }

    fn feed_raw(&mut self, id: u8, rotations: f64, rps: f64) -> Result<(), CtreError> {
        self.set_sim_input_of(Model::Cancoder, id, c"RawPosition", rotations)?;
        self.set_sim_input_of(Model::Cancoder, id, c"Velocity", rps)
    }
}

impl Pigeon2Backend for PhoenixBackend {
    fn name(&self) -> &str {
        &self.name
    }

    fn now(&self) -> Duration {
        self.rt.now()
    }

    fn read(&mut self, id: u8) -> Result<Pigeon2Reading, CtreError> {
        let wait = (!self.pigeons_read.contains(&id)).then_some(self.timeouts.signal);
        let [yaw, rate] = self.signals_of(
            Model::Pigeon2,
            id,
            [spn::PIGEON2_YAW, spn::PIGEON2_ANGULAR_VELOCITY_Z_WORLD],
            wait,
            "reading the yaw",
        )?;
        if wait.is_some() {
            self.pigeons_read.push(id);
        }
        Ok(Pigeon2Reading {
            yaw_deg: yaw.value,
            yaw_rate_dps: rate.value,
            timestamp: runtime_secs(yaw.sw_timestamp_s),
        })
    }

    fn mount_pose(&mut self, id: u8) -> Result<MountPose, CtreError> {
        let text = self.config_text_of(Model::Pigeon2, id)?;
        let get = |this: &Self, spn| {
            this.deserialize_double(id, &text, spn).map_err(|_| {
                this.phoenix_error_of(Model::Pigeon2, id, -128, "decoding the mount pose")
            })
        };
        Ok(MountPose {
            yaw_deg: get(self, spn::PIGEON2_MOUNT_POSE_YAW)?,
            pitch_deg: get(self, spn::PIGEON2_MOUNT_POSE_PITCH)?,
            roll_deg: get(self, spn::PIGEON2_MOUNT_POSE_ROLL)?,
        })
    }

    fn set_mount_pose(&mut self, id: u8, pose: MountPose) -> Result<(), CtreError> {
        for v in [pose.yaw_deg, pose.pitch_deg, pose.roll_deg] {
            if !(v.is_finite() && (-360.0..=360.0).contains(&v)) {
                return Err(CtreError::InvalidConfig(format!(
                    "Pigeon 2 mount pose {v}° is outside CTRE's range [-360, 360]"
                )));
            }
        }
        // CTRE's config text, one `spn,f_value` line per config (as for the CANcoder).
        let text = format!(
            "{},f_{}\n{},f_{}\n{},f_{}\n",
            spn::PIGEON2_MOUNT_POSE_YAW,
            pose.yaw_deg + 0.0,
            spn::PIGEON2_MOUNT_POSE_PITCH,
            pose.pitch_deg + 0.0,
            spn::PIGEON2_MOUNT_POSE_ROLL,
            pose.roll_deg + 0.0
        );
        self.apply_configs(Model::Pigeon2, id, &text, "writing the mount pose")?;
        let read = self.mount_pose(id)?;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-3;
        if !(close(read.yaw_deg, pose.yaw_deg)
            && close(read.pitch_deg, pose.pitch_deg)
            && close(read.roll_deg, pose.roll_deg))
        {
            return Err(CtreError::VerifyFailed {
                id,
                bus: self.bus_label(),
                wrote: pose.to_string(),
                read: read.to_string(),
            });
        }
        Ok(())
    }

    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.firmware_of(Model::Pigeon2, id)
    }

    fn faults(&mut self, id: u8) -> Result<Pigeon2Faults, CtreError> {
        let (active, sticky) = self.faults_of(Model::Pigeon2, id, &FAULTS)?;
        Ok(Pigeon2Faults { active, sticky })
    }
}

impl Pigeon2SimInputs for PhoenixBackend {
    fn set_supply_voltage(&mut self, id: u8, volts: f64) -> Result<(), CtreError> {
        self.set_sim_input_of(Model::Pigeon2, id, c"SupplyVoltage", volts)
    }

    fn set_raw_yaw(&mut self, id: u8, deg: f64) -> Result<(), CtreError> {
        self.set_sim_input_of(Model::Pigeon2, id, c"RawYaw", deg)?;
        self.settle_pigeon2(id)
    }

    fn set_angular_velocity_z(&mut self, id: u8, dps: f64) -> Result<(), CtreError> {
        self.set_sim_input_of(Model::Pigeon2, id, c"AngularVelocityZ", dps)
    }

    fn feed_yaw(&mut self, id: u8, deg: f64, dps: f64) -> Result<(), CtreError> {
        self.set_sim_input_of(Model::Pigeon2, id, c"AngularVelocityZ", dps)?;
        self.set_sim_input_of(Model::Pigeon2, id, c"RawYaw", deg)
    }
}

// ---------------------------------------------------------------------------------------------
// Talon FX.

/// How often the runtime re-sends a control request: CTRE's default `UpdateFreqHz`
/// (TALONFX.md §1(b)).
const CONTROL_UPDATE_HZ: f64 = 100.0;

impl PhoenixBackend {
    /// One config fragment from CTRE's serialiser (`serialize` fills the out pointer).
    fn talon_fragment(
        &self,
        id: u8,
        serialize: impl FnOnce(*mut *mut c_char) -> c_int,
    ) -> Result<String, CtreError> {
        let mut out: *mut c_char = std::ptr::null_mut();
        let code = serialize(&raw mut out);
        let text = self.rt.take_string(out);
        if code != 0 {
            return Err(self.phoenix_error_of(
                Model::TalonFx,
                id,
                code,
                "encoding the configuration",
            ));
        }
        text.ok_or_else(|| {
            self.phoenix_error_of(Model::TalonFx, id, -128, "encoding the configuration")
        })
    }

    /// The configuration as CTRE's text, every fragment made by CTRE's own serialisers (the
    /// string's grammar is private to the runtime: TALONFX.md §1(a)).
    fn talon_config_text(&self, id: u8, c: &TalonFxConfig) -> Result<String, CtreError> {
        let t = &self.rt.talon;
        let (source, remote) = c.feedback.to_ctre();
        let doubles = [
            (spn::SLOT0_KP, c.slot0.kp),
            (spn::SLOT0_KI, c.slot0.ki),
            (spn::SLOT0_KD, c.slot0.kd),
            (spn::SLOT0_KS, c.slot0.ks),
            (spn::SLOT0_KV, c.slot0.kv),
            (spn::SLOT0_KA, c.slot0.ka),
            (spn::SENSOR_TO_MECHANISM, c.sensor_to_mechanism_ratio),
            (spn::ROTOR_TO_SENSOR, c.rotor_to_sensor_ratio),
            (spn::PEAK_FORWARD_V, c.peak_voltage_v),
            (spn::PEAK_REVERSE_V, -c.peak_voltage_v),
            // A disabled limit keeps the device's value (CTRE's factory one after a default).
            (spn::STATOR_LIMIT, c.stator_current_limit_a.unwrap_or(120.0)),
            (spn::SUPPLY_LIMIT, c.supply_current_limit_a.unwrap_or(70.0)),
        ];
        let ints = [
            (spn::INVERTED, c_int::from(c.clockwise_positive)),
            (spn::NEUTRAL_MODE, c_int::from(c.brake)),
            (spn::FEEDBACK_SOURCE, source),
            (spn::FEEDBACK_REMOTE_ID, c_int::from(remote)),
        ];
        let bools = [
            (spn::STATOR_LIMIT_ENABLE, c.stator_current_limit_a.is_some()),
            (spn::SUPPLY_LIMIT_ENABLE, c.supply_current_limit_a.is_some()),
            (spn::CONTINUOUS_WRAP, c.continuous_wrap),
        ];
        let mut text = String::new();
        for (n, v) in doubles {
            // SAFETY: plain values in; the out pointer receives a runtime-allocated string,
            // freed by `talon_fragment`.
            text += &self.talon_fragment(id, |out| unsafe { (t.serialize_double)(n, v, out) })?;
        }
        for (n, v) in ints {
            // SAFETY: as above.
            text +=
                &self.talon_fragment(id, |out| unsafe { (self.rt.serialize_int)(n, v, out) })?;
        }
        for (n, v) in bools {
            // SAFETY: as above.
            text += &self.talon_fragment(id, |out| unsafe { (t.serialize_bool)(n, v, out) })?;
        }
        Ok(text)
    }

    fn talon_double(&self, id: u8, text: &str, spn: i32) -> Result<f64, CtreError> {
        self.deserialize_double(id, text, spn).map_err(|_| {
            self.phoenix_error_of(Model::TalonFx, id, -128, "decoding the configuration")
        })
    }

    fn talon_int(&self, id: u8, text: &str, spn: i32) -> Result<c_int, CtreError> {
        self.deserialize_int(id, text, spn).map_err(|_| {
            self.phoenix_error_of(Model::TalonFx, id, -128, "decoding the configuration")
        })
    }

    fn talon_bool(&self, id: u8, text: &str, spn: i32) -> Result<bool, CtreError> {
        let mut v = false;
        // SAFETY: `text` is valid for `len` bytes for the call; `v` is a valid out pointer.
        let code = unsafe {
            (self.rt.talon.deserialize_bool)(
                spn,
                text.as_ptr().cast(),
                text.len() as u32,
                &raw mut v,
            )
        };
        if code != 0 {
            return Err(self.phoenix_error_of(
                Model::TalonFx,
                id,
                code,
                "decoding the configuration",
            ));
        }
        Ok(v)
    }

    /// Waits for two fresh position samples of Talon `id` (one may have been in flight).
    fn settle_talon(&mut self, id: u8) -> Result<(), CtreError> {
        for _ in 0..2 {
            self.signals_of(
                Model::TalonFx,
                id,
                [spn::TALONFX_POSITION],
                Some(self.timeouts.signal),
                "reading the position",
            )?;
        }
        Ok(())
    }
}

impl TalonFxBackend for PhoenixBackend {
    fn name(&self) -> &str {
        &self.name
    }

    fn now(&self) -> Duration {
        self.rt.now()
    }

    fn apply_config(&mut self, id: u8, config: &TalonFxConfig) -> Result<(), CtreError> {
        config.validate()?;
        self.device_of(Model::TalonFx, id)?;
        let text = self.talon_config_text(id, config)?;
        self.apply_configs(Model::TalonFx, id, &text, "writing the configuration")?;
        let read = self.read_config(id)?;
        let diff = config.differences(&read);
        if diff.is_empty() {
            Ok(())
        } else {
            Err(CtreError::NotTaken {
                device: super::TALONFX,
                id,
                bus: self.bus_label(),
                differences: diff.join("; "),
            })
        }
    }

    fn read_config(&mut self, id: u8) -> Result<TalonFxConfig, CtreError> {
        let text = self.config_text_of(Model::TalonFx, id)?;
        let d = |this: &Self, spn| this.talon_double(id, &text, spn);
        let source = self.talon_int(id, &text, spn::FEEDBACK_SOURCE)?;
        let remote = self.talon_int(id, &text, spn::FEEDBACK_REMOTE_ID)?;
        let feedback = FeedbackSource::from_ctre(source, remote).ok_or_else(|| {
            CtreError::Unsupported(format!(
                "Talon FX {id} uses feedback sensor source {source} (remote ID {remote}), which \
                 this swerve does not manage"
            ))
        })?;
        let limit = |this: &Self, value, enable| -> Result<Option<f64>, CtreError> {
            Ok(this
                .talon_bool(id, &text, enable)?
                .then_some(d(this, value)?))
        };
        Ok(TalonFxConfig {
            clockwise_positive: self.talon_int(id, &text, spn::INVERTED)? != 0,
            brake: self.talon_int(id, &text, spn::NEUTRAL_MODE)? != 0,
            slot0: Slot0 {
                kp: d(self, spn::SLOT0_KP)?,
                ki: d(self, spn::SLOT0_KI)?,
                kd: d(self, spn::SLOT0_KD)?,
                ks: d(self, spn::SLOT0_KS)?,
                kv: d(self, spn::SLOT0_KV)?,
                ka: d(self, spn::SLOT0_KA)?,
            },
            stator_current_limit_a: limit(self, spn::STATOR_LIMIT, spn::STATOR_LIMIT_ENABLE)?,
            supply_current_limit_a: limit(self, spn::SUPPLY_LIMIT, spn::SUPPLY_LIMIT_ENABLE)?,
            peak_voltage_v: d(self, spn::PEAK_FORWARD_V)?,
            feedback,
            sensor_to_mechanism_ratio: d(self, spn::SENSOR_TO_MECHANISM)?,
            rotor_to_sensor_ratio: d(self, spn::ROTOR_TO_SENSOR)?,
            continuous_wrap: self.talon_bool(id, &text, spn::CONTINUOUS_WRAP)?,
        })
    }

    fn set_control(&mut self, id: u8, control: Control) -> Result<(), CtreError> {
        control.validate()?;
        let hash = self.device_of(Model::TalonFx, id)?;
        let t = &self.rt.talon;
        let net = self.bus.as_ptr();
        let hz = CONTROL_UPDATE_HZ;
        // FOC off, no brake override, no limit overrides, no timesync (needs a CANivore).
        let off = false;
        // SAFETY (every call): the bus string outlives the call; every other argument is a plain
        // value, in the order and types of CTRE's 26.x declaration (see the fn types).
        let code = match control {
            Control::DutyCycle { output } => unsafe {
                (t.duty_cycle_out)(net, hash, hz, output, off, off, off, off, off, off, off)
            },
            Control::Voltage { volts } => unsafe {
                (t.voltage_out)(net, hash, hz, volts, off, off, off, off, off, off, off)
            },
            Control::PositionVoltage {
                position_rot,
                velocity_rps,
                feedforward_v,
            } => unsafe {
                (t.position_voltage)(
                    net,
                    hash,
                    hz,
                    position_rot,
                    velocity_rps,
                    off,
                    feedforward_v,
                    0,
                    off,
                    off,
                    off,
                    off,
                    off,
                    off,
                )
            },
            Control::VelocityVoltage {
                velocity_rps,
                acceleration_rps2,
                feedforward_v,
            } => unsafe {
                (t.velocity_voltage)(
                    net,
                    hash,
                    hz,
                    velocity_rps,
                    acceleration_rps2,
                    off,
                    feedforward_v,
                    0,
                    off,
                    off,
                    off,
                    off,
                    off,
                    off,
                )
            },
            Control::Neutral => unsafe { (t.neutral_out)(net, hash, hz, off) },
        };
        if code < 0 {
            return Err(self.phoenix_error_of(Model::TalonFx, id, code, "sending a control"));
        }
        Ok(())
    }

    fn set_position(&mut self, id: u8, position_rot: f64) -> Result<(), CtreError> {
        if !position_rot.is_finite() {
            return Err(CtreError::InvalidConfig(format!(
                "Talon FX position {position_rot} is not a number"
            )));
        }
        self.device_of(Model::TalonFx, id)?;
        let t = &self.rt.talon;
        // SAFETY: plain values in; the string is freed by `talon_fragment`.
        let text = self.talon_fragment(id, |out| unsafe {
            (t.serialize_double)(spn::TALONFX_SET_SENSOR_POSITION, position_rot, out)
        })?;
        self.apply_configs_flags(Model::TalonFx, id, &text, "setting the position", true)?;
        self.settle_talon(id)
    }

    fn status(&mut self, id: u8) -> Result<TalonFxStatus, CtreError> {
        let wait = (!self.talons_read.contains(&id)).then_some(self.timeouts.version);
        let [
            pos,
            vel,
            volts,
            supply_a,
            stator_a,
            supply_v,
            temp,
            dev_en,
            robot_en,
            mode,
        ] = self.signals_of(
            Model::TalonFx,
            id,
            [
                spn::TALONFX_POSITION,
                spn::TALONFX_VELOCITY,
                spn::TALONFX_MOTOR_VOLTAGE,
                spn::TALONFX_SUPPLY_CURRENT,
                spn::TALONFX_STATOR_CURRENT,
                spn::TALONFX_SUPPLY_VOLTAGE,
                spn::TALONFX_DEVICE_TEMP,
                spn::TALONFX_DEVICE_ENABLE,
                spn::TALONFX_ROBOT_ENABLE,
                spn::TALONFX_CONTROL_MODE,
            ],
            wait,
            "reading the status",
        )?;
        if wait.is_some() {
            self.talons_read.push(id);
        }
        Ok(TalonFxStatus {
            position_rot: pos.value,
            velocity_rps: vel.value,
            motor_voltage_v: volts.value,
            supply_current_a: supply_a.value,
            stator_current_a: stator_a.value,
            supply_voltage_v: supply_v.value,
            device_temp_c: temp.value,
            device_enabled: dev_en.value != 0.0,
            robot_enabled: robot_en.value != 0.0,
            control_mode: mode.value as i32,
            timestamp: runtime_secs(pos.sw_timestamp_s),
        })
    }

    fn faults(&mut self, id: u8) -> Result<TalonFxFaults, CtreError> {
        let (active, sticky) = self.faults_of(Model::TalonFx, id, &TALONFX_FAULTS)?;
        Ok(TalonFxFaults { active, sticky })
    }

    fn firmware(&mut self, id: u8) -> Result<FirmwareVersion, CtreError> {
        self.firmware_of(Model::TalonFx, id)
    }

    fn frc_lock(&mut self, id: u8) -> FrcLock {
        // CTRE's simulation is one runtime per process: once one of its Talons has not answered
        // FrcLock, none will (below), so the next ones are not waited for. A real Talon is
        // always asked.
        let sim = self.rt.target == Target::Simulation;
        if sim && SIM_FRC_LOCK_UNPUBLISHED.load(std::sync::atomic::Ordering::Relaxed) {
            return FrcLock::Unknown(
                "the device does not publish FrcLock, SPN 830 (CTRE's simulated Talon FX: \
                 none answered it in this process)"
                    .to_owned(),
            );
        }
        match self.signals_of(
            Model::TalonFx,
            id,
            [spn::FRC_LOCK],
            Some(self.timeouts.version),
            "reading the FRC lock",
        ) {
            // `FrcLockValue`: an enum sent as a small integer (FRC_LOCKED 1, FRC_UNLOCKED 0).
            Ok([v]) if (v.value - 1.0).abs() < 0.5 => FrcLock::Locked,
            Ok([v]) if v.value.abs() < 0.5 => FrcLock::Unlocked,
            Ok([v]) => FrcLock::Unknown(format!("FrcLock reads {}", v.value)),
            // CTRE's simulated Talon (26.3.0) never answers it (RxTimeout): CTRE's Python has no
            // getter for the lock, so a device need not publish it.
            Err(CtreError::NotResponding { detail, .. }) => {
                if sim {
                    SIM_FRC_LOCK_UNPUBLISHED.store(true, std::sync::atomic::Ordering::Relaxed);
                }
                FrcLock::Unknown(format!(
                    "the device does not publish FrcLock, SPN 830: {detail}"
                ))
            }
            Err(e) => FrcLock::Unknown(e.to_string()),
        }
    }

    fn feed_enable(&mut self, timeout: Duration) -> Result<(), CtreError> {
        let ms = i32::try_from(timeout.as_millis()).unwrap_or(i32::MAX);
        // SAFETY: one plain integer (CTRE's Python passes `int(timeout_seconds * 1000)`).
        let code = unsafe { (self.rt.talon.feed_enable)(ms) };
        if code < 0 {
            return Err(CtreError::Phoenix {
                device: super::TALONFX,
                id: 0,
                bus: self.bus_label(),
                code,
                name: status_name(code).to_owned(),
                action: "feeding the enable".to_owned(),
            });
        }
        Ok(())
    }

    fn enable_fed(&self) -> bool {
        // SAFETY: no arguments; returns a bool.
        unsafe { (self.rt.talon.enable_state)() }
    }
}

impl TalonFxSimInputs for PhoenixBackend {
    fn set_supply_voltage(&mut self, id: u8, volts: f64) -> Result<(), CtreError> {
        self.set_sim_input_of(Model::TalonFx, id, c"SupplyVoltage", volts)
    }

    fn set_raw_rotor_position(&mut self, id: u8, rotations: f64) -> Result<(), CtreError> {
        self.set_sim_input_of(Model::TalonFx, id, c"RawRotorPosition", rotations)?;
        self.settle_talon(id)
    }

    fn set_rotor_velocity(&mut self, id: u8, rps: f64) -> Result<(), CtreError> {
        self.set_sim_input_of(Model::TalonFx, id, c"RotorVelocity", rps)
    }

    fn feed_rotor(&mut self, id: u8, rotations: f64, rps: f64) -> Result<(), CtreError> {
        self.set_sim_input_of(Model::TalonFx, id, c"RotorVelocity", rps)?;
        self.set_sim_input_of(Model::TalonFx, id, c"RawRotorPosition", rotations)
    }

    fn sim_motor_voltage(&mut self, id: u8) -> Result<f64, CtreError> {
        if self.rt.target != Target::Simulation {
            return Err(CtreError::Unsupported(format!(
                "{}: simulation outputs exist only on CTRE's simulated devices",
                self.name
            )));
        }
        self.device_of(Model::TalonFx, id)?;
        let mut v = 0.0f64;
        // SAFETY: plain integers, a NUL-terminated name that outlives the call, and a valid out
        // pointer for one double.
        let code = unsafe {
            (self.rt.talon.sim_get_value)(
                Model::TalonFx.sim_type(),
                c_int::from(id),
                c"MotorVoltage".as_ptr(),
                &raw mut v,
            )
        };
        if code != 0 {
            return Err(self.phoenix_error_of(
                Model::TalonFx,
                id,
                code,
                "reading a simulation output",
            ));
        }
        Ok(v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runtime_times_that_are_not_finite_or_are_negative_read_as_zero_instead_of_panicking() {
        assert_eq!(runtime_secs(1.5), Duration::from_millis(1500));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, -1.0, 1e300] {
            assert_eq!(runtime_secs(bad), Duration::ZERO, "{bad}");
        }
    }

    fn search(
        env: Option<&Path>,
        python: Result<Option<PathBuf>, String>,
        system: &[&Path],
    ) -> Search {
        Search {
            env: env.map(|p| p.as_os_str().to_owned()),
            python_package: python,
            system_dirs: system.iter().map(|p| p.to_path_buf()).collect(),
        }
    }

    fn message(e: &CtreError) -> String {
        match e {
            CtreError::RuntimeUnavailable(m) => m.clone(),
            other => panic!("expected RuntimeUnavailable, got {other:?}"),
        }
    }

    #[test]
    fn nothing_installed_gives_one_actionable_message() {
        let dir = tempfile::tempdir().unwrap();
        let s = search(None, Ok(None), &[dir.path()]);
        let m = message(&s.locate(Target::Hardware).unwrap_err());
        assert!(m.contains("pip install phoenix6"), "{m}");
        assert!(m.contains("SWERVE_PHOENIX_LIB"), "{m}");
        assert!(m.contains("phoenix6 is not installed"), "{m}");
        assert!(m.contains(&dir.path().display().to_string()), "{m}");
    }

    #[test]
    fn python_that_cannot_run_is_reported() {
        let s = search(None, Err("could not run it: No such file".to_owned()), &[]);
        let m = message(&s.locate(Target::Simulation).unwrap_err());
        assert!(m.contains("python3 (could not run it"), "{m}");
        assert!(m.contains("libCTRE_PhoenixTools_Sim.so"), "{m}");
    }

    #[test]
    fn env_var_pointing_nowhere_is_an_error_not_a_fallback() {
        let dir = tempfile::tempdir().unwrap();
        // A system dir that *does* hold the library must not be used when the variable is wrong.
        std::fs::write(dir.path().join("libCTRE_PhoenixTools.so"), b"").unwrap();
        let missing = dir.path().join("nope");
        let s = search(Some(&missing), Ok(None), &[dir.path()]);
        let m = message(&s.locate(Target::Hardware).unwrap_err());
        assert!(m.contains("does not exist") && m.contains("nope"), "{m}");

        let empty = tempfile::tempdir().unwrap();
        let s = search(Some(empty.path()), Ok(None), &[dir.path()]);
        let m = message(&s.locate(Target::Hardware).unwrap_err());
        assert!(m.contains("holds no libCTRE_PhoenixTools.so"), "{m}");
    }

    #[test]
    fn env_var_accepts_a_directory_its_lib_subdirectory_or_a_file() {
        let dir = tempfile::tempdir().unwrap();
        let lib = dir.path().join("lib");
        std::fs::create_dir(&lib).unwrap();
        let file = lib.join("libCTRE_PhoenixTools_Sim.so");
        std::fs::write(&file, b"").unwrap();
        for p in [dir.path(), lib.as_path(), file.as_path()] {
            let (found, source) = search(Some(p), Ok(None), &[])
                .locate(Target::Simulation)
                .unwrap();
            assert_eq!((found, source), (file.clone(), Source::Env));
        }
    }

    #[test]
    fn python_package_then_system_dirs_in_order() {
        let pkg = tempfile::tempdir().unwrap();
        let sys = tempfile::tempdir().unwrap();
        std::fs::write(sys.path().join("libCTRE_PhoenixTools.so"), b"").unwrap();
        // The package has no lib/ yet: fall through to the system dir.
        let s = search(None, Ok(Some(pkg.path().to_owned())), &[sys.path()]);
        assert_eq!(s.locate(Target::Hardware).unwrap().1, Source::System);
        std::fs::create_dir(pkg.path().join("lib")).unwrap();
        std::fs::write(pkg.path().join("lib/libCTRE_PhoenixTools.so"), b"").unwrap();
        let (found, source) = s.locate(Target::Hardware).unwrap();
        assert_eq!(source, Source::PythonPackage);
        assert_eq!(found, pkg.path().join("lib/libCTRE_PhoenixTools.so"));
    }

    #[test]
    fn a_file_that_is_not_a_library_fails_to_load_with_the_fix() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("libCTRE_PhoenixTools.so");
        std::fs::write(&file, b"not an ELF file").unwrap();
        let e = Runtime::load(Target::Hardware, &file)
            .err()
            .expect("must fail");
        let m = message(&e);
        assert!(
            m.contains("could not be loaded") && m.contains("pip install phoenix6"),
            "{m}"
        );
    }

    #[test]
    fn config_match_allows_plus_minus_one_rotation_and_one_count() {
        let w = MagnetConfig {
            magnet_offset_rotations: 1.0,
            sensor_direction: SensorDirection::ClockwisePositive,
            discontinuity_point_rotations: 0.5,
        };
        let mut r = w;
        r.magnet_offset_rotations = -1.0;
        assert!(config_matches(&w, &r));
        r.magnet_offset_rotations = -1.0 + 2.0 / 4096.0;
        assert!(!config_matches(&w, &r));
        r.magnet_offset_rotations = -1.0;
        r.sensor_direction = SensorDirection::CounterClockwisePositive;
        assert!(!config_matches(&w, &r));
    }

    #[test]
    fn status_codes_that_mean_no_answer() {
        assert!(is_no_response(-1003));
        assert!(is_no_response(1000));
        assert!(!is_no_response(-1002));
        assert_eq!(status_name(-10044), "InvalidDeviceId");
    }

    /// The version comes from the pip package's METADATA beside the package (as pip installs
    /// `phoenix6==26.3.0`: `site-packages/phoenix6/lib/…` and `site-packages/phoenix6-26.3.0.dist-info`).
    #[test]
    fn the_python_package_version_is_read_from_its_metadata() {
        let site = tempfile::tempdir().unwrap();
        let lib = site.path().join("phoenix6/lib");
        std::fs::create_dir_all(&lib).unwrap();
        std::fs::write(lib.join(Target::Hardware.library_file()), b"").unwrap();
        let lib = lib.join(Target::Hardware.library_file());
        assert_eq!(runtime_version(&lib), None, "no METADATA yet");
        let info = site.path().join("phoenix6-26.3.0.dist-info");
        std::fs::create_dir_all(&info).unwrap();
        std::fs::write(
            info.join("METADATA"),
            "Metadata-Version: 2.4\nName: phoenix6\nVersion: 26.3.0\nSummary: Phoenix 6 Libraries\n",
        )
        .unwrap();
        assert_eq!(runtime_version(&lib).as_deref(), Some("26.3.0"));
    }
}
