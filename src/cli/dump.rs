//! `swerve dump`: decode CAN traffic live or from a candump log, one line per frame.

use crate::input::{self, limits};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{self, BufRead, Write};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use clap::Args;

use crate::can::load::{FRC_BITRATE, LoadTotals, LoadWindow};
use crate::can::log::{LogEvent, LogReader};
use crate::can::{Bus, BusError, Frame, SocketCanBus, SocketCanOptions};
use crate::devices::{self, Description, DeviceRef};

use super::{EXIT_ERROR, EXIT_OK};

/// Decode CAN traffic: one line per frame with time, device, frame name and decoded signals.
///
/// Reads a live interface (`-i can0`) or a candump log (`--log FILE`, `-` for stdin; the
/// format `candump -l` writes). Devices are named the way the rest of the tool names them:
/// "REV SPARK #2", "roboRIO", "CTRE encoder #20", "Redux Canandmag #3". SPARK frames are
/// decoded per REV's spec (firmware 25+), Redux frames per Redux's DBCs, the roboRIO heartbeat
/// per frc-docs; CTRE payloads are not public and are shown raw.
///
/// Examples:
///   swerve dump -i can0
///   swerve dump --log robot.log --device "SPARK #2" --frame 'STATUS_*'
///   swerve dump --log robot.log --stats
///   candump -L can0 | swerve dump --log - --json
#[derive(Debug, Args)]
#[allow(clippy::doc_markdown)] // the doc comments are the --help text: no Markdown backticks
#[command(verbatim_doc_comment)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["iface", "log"])))]
pub struct DumpArgs {
    /// Live SocketCAN interface to listen on (e.g. can0). Nothing is transmitted.
    #[arg(
        short = 'i',
        long = "iface",
        value_name = "IFACE",
        conflicts_with = "log"
    )]
    pub iface: Option<String>,

    /// candump log file to decode (`-` reads standard input).
    #[arg(long, value_name = "FILE")]
    pub log: Option<PathBuf>,

    /// One JSON object per line instead of text (with --stats: one JSON object).
    #[arg(long)]
    pub json: bool,

    /// Only frames of this device; repeatable. Case-insensitive, matched within the device
    /// name: "SPARK #2" (that one SPARK, not #20), "spark" (every SPARK), "roborio", "ctre".
    #[arg(long = "device", value_name = "DEVICE")]
    pub devices: Vec<String>,

    /// Only frames with this name; repeatable. Case-insensitive; a trailing `*` matches a
    /// prefix ("STATUS_*").
    #[arg(long = "frame", value_name = "NAME")]
    pub frames: Vec<String>,

    /// Print a summary instead of frames: per-device frame rates, unknown frames, decode
    /// errors and the bus load at 1 Mbit/s (worst-case bit stuffing). Device and frame filters
    /// select what is counted; the bus load always counts every frame.
    #[arg(long)]
    pub stats: bool,

    /// Stop after this many frames have been shown (or counted, with --stats).
    #[arg(long, value_name = "N")]
    pub count: Option<u64>,

    /// Live only: stop after this many seconds (default: until Ctrl-C).
    #[arg(long, value_name = "SECONDS", requires = "iface", value_parser = input::flag(&limits::RUN_DURATION_S))]
    pub duration: Option<f64>,

    /// Print the log's own timestamps (seconds since the Unix epoch) instead of seconds since
    /// the first frame.
    #[arg(long)]
    pub absolute_time: bool,
}

/// Runs `swerve dump`; returns the exit status.
#[must_use]
pub fn run(args: &DumpArgs) -> u8 {
    let stdout = io::stdout();
    let out = io::BufWriter::new(stdout.lock());
    let mut dumper = Dumper::new(out, Options::from_args(args));
    let result = if let Some(path) = &args.log {
        dump_log(path, &mut dumper)
    } else if let Some(iface) = &args.iface {
        dump_live(iface, args.duration, &mut dumper)
    } else {
        Err(Failure::Usage("give -i IFACE or --log FILE".into()))
    };
    let finished = result.and_then(|()| dumper.finish().map_err(Failure::from));
    match finished {
        Ok(()) => EXIT_OK,
        // `swerve dump … | head` closes the pipe: quietly, with the status of a process
        // ended by SIGPIPE, like every subcommand (`super::EXIT_BROKEN_PIPE`).
        Err(Failure::Output(e)) if super::is_gone(&e) => super::EXIT_BROKEN_PIPE,
        Err(e) => {
            // stderr may be gone too: never a panic for it.
            let _ = writeln!(io::stderr(), "swerve dump: {e}");
            EXIT_ERROR
        }
    }
}

/// Why a dump stopped early.
#[derive(Debug, thiserror::Error)]
pub enum Failure {
    #[error("{0}")]
    Usage(String),
    #[error("{0}")]
    Log(#[from] crate::can::log::LogError),
    #[error("{0}")]
    Bus(#[from] BusError),
    #[error("writing output: {0}")]
    Output(#[from] io::Error),
}

fn dump_log<W: Write>(path: &std::path::Path, dumper: &mut Dumper<W>) -> Result<(), Failure> {
    if path.as_os_str() == "-" {
        let stdin = io::stdin();
        let reader = LogReader::new(stdin.lock(), "<stdin>");
        return dump_records(reader, dumper);
    }
    dump_records(LogReader::open(path)?, dumper)
}

fn dump_records<R: BufRead, W: Write>(
    mut reader: LogReader<R>,
    dumper: &mut Dumper<W>,
) -> Result<(), Failure> {
    while let Some(rec) = reader.next_record()? {
        match &rec.event {
            LogEvent::Frame(f) => dumper.frame(rec.time, &rec.iface, f)?,
            LogEvent::Error(e) => dumper.error_frame(rec.time, &rec.iface, &e.to_string())?,
        }
        if dumper.done() {
            break;
        }
    }
    Ok(())
}

fn dump_live<W: Write>(
    iface: &str,
    duration: Option<f64>,
    dumper: &mut Dumper<W>,
) -> Result<(), Failure> {
    let limit = duration
        .map(|d| limits::RUN_DURATION_S.duration(d))
        .transpose()
        .map_err(|e| Failure::Usage(format!("--duration: {e}")))?;
    let opts = SocketCanOptions {
        error_frames: true,
        recv_own_msgs: false,
    };
    let mut bus = SocketCanBus::open_with(iface, opts)?;
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        // Ctrl-C ends the capture cleanly (the summary still prints).
        let _ = ctrlc::set_handler(move || stop.store(true, Ordering::SeqCst));
    }
    let start = bus.now();
    while !stop.load(Ordering::SeqCst) && !dumper.done() {
        let elapsed = bus.now().saturating_sub(start);
        if limit.is_some_and(|l| elapsed >= l) {
            break;
        }
        // Blocks until the next frame; wakes at least every 100 ms for Ctrl-C, and at the end
        // of --duration exactly.
        let wait = limit.map_or(STOP_CHECK, |l| l.saturating_sub(elapsed).min(STOP_CHECK));
        match bus.recv(wait) {
            Ok(Some(f)) => dumper.frame(bus.now(), iface, &f)?,
            Ok(None) => {}
            // Bus problems reported by the controller: show them and keep listening.
            Err(e @ (BusError::BusOff { .. } | BusError::ErrorFrame { .. })) => {
                dumper.error_frame(bus.now(), iface, &e.to_string())?;
            }
            Err(e) => return Err(e.into()),
        }
    }
    dumper.flush()?;
    Ok(())
}

/// The longest a live dump waits for a frame before it looks at its Ctrl-C flag again.
const STOP_CHECK: Duration = Duration::from_millis(100);

/// What the dumper shows.
#[derive(Debug, Clone, Default)]
pub struct Options {
    pub json: bool,
    pub devices: Vec<String>,
    pub frames: Vec<String>,
    pub stats: bool,
    pub count: Option<u64>,
    pub absolute_time: bool,
}

impl Options {
    fn from_args(a: &DumpArgs) -> Self {
        Self {
            json: a.json,
            devices: a.devices.iter().map(|d| d.to_lowercase()).collect(),
            frames: a.frames.iter().map(|f| f.to_lowercase()).collect(),
            stats: a.stats,
            count: a.count,
            absolute_time: a.absolute_time,
        }
    }

    fn device_matches(&self, device: DeviceRef) -> bool {
        if self.devices.is_empty() {
            return true;
        }
        let name = device.to_string().to_lowercase();
        self.devices.iter().any(|p| contains_bounded(&name, p))
    }

    fn frame_matches(&self, frame: &str) -> bool {
        if self.frames.is_empty() {
            return true;
        }
        let name = frame.to_lowercase();
        self.frames.iter().any(|p| match p.strip_suffix('*') {
            Some(prefix) => name.starts_with(prefix),
            None => name == *p,
        })
    }
}

/// `needle` occurs in `hay` and, if it ends with a digit, is not followed by another digit
/// (so "spark #2" does not match "REV SPARK #20").
fn contains_bounded(hay: &str, needle: &str) -> bool {
    let ends_digit = needle.chars().last().is_some_and(|c| c.is_ascii_digit());
    hay.match_indices(needle).any(|(i, m)| {
        !ends_digit
            || !hay[i + m.len()..]
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_digit())
    })
}

#[derive(Debug, Default)]
struct DeviceStats {
    frames: u64,
    by_frame: BTreeMap<String, u64>,
}

#[derive(Debug, Default)]
struct Stats {
    frames: u64,
    counted: u64,
    error_frames: u64,
    devices: BTreeMap<DeviceRef, DeviceStats>,
    unknown: BTreeMap<(bool, u32), u64>,
    decode_errors: u64,
    first_error: Option<String>,
    load: LoadTotals,
    peak: Option<LoadWindow>,
    peak_fraction: f64,
    first: Option<Duration>,
    last: Option<Duration>,
}

/// Formats frames (or gathers statistics) onto a writer. Used by `swerve dump` and its tests.
pub struct Dumper<W: Write> {
    out: W,
    opts: Options,
    first: Option<Duration>,
    shown: u64,
    stats: Stats,
    line: String,
}

impl<W: Write> Dumper<W> {
    pub fn new(out: W, opts: Options) -> Self {
        Self {
            out,
            opts,
            first: None,
            shown: 0,
            stats: Stats::default(),
            line: String::new(),
        }
    }

    /// Whether `--count` is reached.
    #[must_use]
    pub fn done(&self) -> bool {
        self.opts.count.is_some_and(|n| self.shown >= n)
    }

    fn rel(&mut self, t: Duration) -> f64 {
        if self.opts.absolute_time {
            return t.as_secs_f64();
        }
        let first = *self.first.get_or_insert(t);
        t.saturating_sub(first).as_secs_f64()
    }

    /// One frame seen at `t` on `iface`.
    pub fn frame(&mut self, t: Duration, iface: &str, frame: &Frame) -> io::Result<()> {
        let time = self.rel(t);
        if self.opts.stats {
            self.count_load(t, frame);
        }
        let d = devices::describe(frame);
        if !self.opts.device_matches(d.device) || !self.opts.frame_matches(&d.frame) {
            return Ok(());
        }
        self.shown += 1;
        if self.opts.stats {
            self.count(&d, frame);
            return Ok(());
        }
        self.line.clear();
        if self.opts.json {
            json_line(&mut self.line, time, iface, frame, &d);
        } else {
            text_line(&mut self.line, time, frame, &d);
        }
        self.line.push('\n');
        self.out.write_all(self.line.as_bytes())
    }

    /// An error frame (or a bus error) seen at `t`.
    pub fn error_frame(&mut self, t: Duration, iface: &str, what: &str) -> io::Result<()> {
        let time = self.rel(t);
        if self.opts.stats {
            self.stats.error_frames += 1;
            return Ok(());
        }
        if !self.opts.devices.is_empty() || !self.opts.frames.is_empty() {
            return Ok(());
        }
        if self.opts.json {
            let v = serde_json::json!({ "t": time, "iface": iface, "error_frame": what });
            writeln!(self.out, "{v}")
        } else {
            writeln!(
                self.out,
                "{time:>12.6}  {:<24} {:<30} {what}",
                "bus", "ERROR_FRAME"
            )
        }
    }

    fn count_load(&mut self, t: Duration, frame: &Frame) {
        let s = &mut self.stats;
        s.frames += 1;
        s.first.get_or_insert(t);
        s.last = Some(t);
        s.load.add(frame);
        let w = s
            .peak
            .get_or_insert_with(|| LoadWindow::new(Duration::from_secs(1)));
        w.add(t, frame);
        // Only full windows count towards the peak, so the first frames don't read as 0 %.
        if t.saturating_sub(s.first.unwrap_or(t)) >= Duration::from_secs(1) {
            s.peak_fraction = s.peak_fraction.max(w.fraction(t, FRC_BITRATE));
        }
    }

    fn count(&mut self, d: &Description, frame: &Frame) {
        let s = &mut self.stats;
        s.counted += 1;
        if let Some(e) = &d.error {
            s.decode_errors += 1;
            s.first_error.get_or_insert_with(|| e.to_string());
        } else if !d.known {
            *s.unknown
                .entry((frame.is_extended(), frame.id()))
                .or_default() += 1;
        }
        let dev = s.devices.entry(d.device).or_default();
        dev.frames += 1;
        *dev.by_frame.entry(d.frame.to_string()).or_default() += 1;
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Prints the summary (with `--stats`) and flushes.
    pub fn finish(mut self) -> io::Result<()> {
        if self.opts.stats {
            let text = if self.opts.json {
                self.stats_json()
            } else {
                self.stats_text()
            };
            self.out.write_all(text.as_bytes())?;
        }
        self.out.flush()
    }

    fn duration(&self) -> f64 {
        match (self.stats.first, self.stats.last) {
            (Some(a), Some(b)) => b.saturating_sub(a).as_secs_f64(),
            _ => 0.0,
        }
    }

    fn average_load(&self) -> f64 {
        let d = self.duration();
        if d > 0.0 {
            self.stats
                .load
                .fraction(Duration::from_secs_f64(d), FRC_BITRATE)
        } else {
            0.0
        }
    }

    fn stats_text(&self) -> String {
        let s = &self.stats;
        let d = self.duration();
        let rate = |n: u64| if d > 0.0 { n as f64 / d } else { 0.0 };
        let mut o = String::new();
        let _ = writeln!(
            o,
            "capture: {d:.3} s, {} frames ({:.1} frames/s), {} error frames",
            s.frames,
            rate(s.frames),
            s.error_frames
        );
        let peak = if d >= 1.0 {
            format!("{:.1} %", s.peak_fraction * 100.0)
        } else {
            "n/a (under 1 s)".into()
        };
        let _ = writeln!(
            o,
            "bus load at 1 Mbit/s, worst-case bit stuffing: average {:.1} %, peak (1 s window) {peak}",
            self.average_load() * 100.0
        );
        if s.counted != s.frames {
            let _ = writeln!(
                o,
                "filtered: {} of {} frames counted below",
                s.counted, s.frames
            );
        }
        let _ = writeln!(o);
        let _ = writeln!(
            o,
            "{:<28} {:>9} {:>9}  frames by name",
            "device", "frames", "per s"
        );
        for (dev, ds) in &s.devices {
            let mut names: Vec<_> = ds.by_frame.iter().collect();
            names.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
            let list: Vec<String> = names.iter().map(|(n, c)| format!("{n} {c}")).collect();
            let _ = writeln!(
                o,
                "{:<28} {:>9} {:>9.1}  {}",
                dev.to_string(),
                ds.frames,
                rate(ds.frames),
                list.join(", ")
            );
        }
        let unknown: u64 = s.unknown.values().sum();
        let _ = writeln!(o);
        let _ = writeln!(
            o,
            "unknown frames: {unknown} ({} distinct IDs)",
            s.unknown.len()
        );
        let mut ids: Vec<_> = s.unknown.iter().collect();
        ids.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        for ((ext, id), n) in ids.iter().take(20) {
            let _ = writeln!(o, "  {} ×{n}", fmt_id(*ext, *id));
        }
        if ids.len() > 20 {
            let _ = writeln!(o, "  … and {} more IDs", ids.len() - 20);
        }
        let _ = write!(o, "decode errors: {}", s.decode_errors);
        match &s.first_error {
            Some(e) => {
                let _ = writeln!(o, " (first: {e})");
            }
            None => o.push('\n'),
        }
        o
    }

    fn stats_json(&self) -> String {
        let s = &self.stats;
        let d = self.duration();
        let rate = |n: u64| if d > 0.0 { n as f64 / d } else { 0.0 };
        let devices: Vec<_> = s
            .devices
            .iter()
            .map(|(dev, ds)| {
                serde_json::json!({
                    "device": dev.to_string(),
                    "frames": ds.frames,
                    "rate_hz": rate(ds.frames),
                    "by_frame": ds.by_frame,
                })
            })
            .collect();
        let unknown: Vec<_> = s
            .unknown
            .iter()
            .map(|((ext, id), n)| serde_json::json!({ "id": fmt_id(*ext, *id), "frames": n }))
            .collect();
        let v = serde_json::json!({
            "duration_s": d,
            "frames": s.frames,
            "frames_counted": s.counted,
            "error_frames": s.error_frames,
            "bus_load": {
                "bitrate": FRC_BITRATE,
                "stuffing": "worst-case",
                "average": self.average_load(),
                "peak_1s": if d >= 1.0 { Some(s.peak_fraction) } else { None },
            },
            "devices": devices,
            "unknown": unknown,
            "decode_errors": s.decode_errors,
            "first_decode_error": s.first_error,
        });
        format!("{v}\n")
    }
}

fn fmt_id(extended: bool, id: u32) -> String {
    if extended {
        format!("{id:08X}")
    } else {
        format!("{id:03X}")
    }
}

fn hex(data: &[u8]) -> String {
    let mut s = String::with_capacity(data.len() * 2);
    for b in data {
        let _ = write!(s, "{b:02X}");
    }
    s
}

/// `    0.010000  REV SPARK #2             STATUS_0                       APPLIED_OUTPUT=0.5 …`
fn text_line(o: &mut String, time: f64, frame: &Frame, d: &Description) {
    let _ = write!(
        o,
        "{time:>12.6}  {:<24} {:<30}",
        d.device.to_string(),
        d.frame
    );
    if let Some(e) = &d.error {
        let _ = write!(o, " ! {}", e.problem);
        let _ = write!(o, " [{frame}]");
        return;
    }
    for s in &d.signals {
        let _ = write!(o, " {s}");
    }
    if d.signals.is_empty() {
        if frame.is_remote() {
            let _ = write!(o, " (remote request)");
        } else if !frame.data().is_empty() {
            let _ = write!(o, " data={}", hex(frame.data()));
        }
    }
    if let Some(n) = &d.note {
        let _ = write!(o, "  ({n})");
    }
}

fn json_line(o: &mut String, time: f64, iface: &str, frame: &Frame, d: &Description) {
    let mut signals = serde_json::Map::new();
    let mut units = serde_json::Map::new();
    for s in &d.signals {
        signals.insert(
            s.name.to_owned(),
            serde_json::to_value(s.value).unwrap_or_default(),
        );
        if !s.unit.is_empty() {
            units.insert(s.name.to_owned(), s.unit.into());
        }
    }
    let mut v = serde_json::json!({
        "t": time,
        "iface": iface,
        "id": fmt_id(frame.is_extended(), frame.id()),
        "rtr": frame.is_remote(),
        "dlc": frame.len(),
        "data": hex(frame.data()),
        "device": d.device.to_string(),
        "device_number": d.device.device_number,
        "frame": d.frame,
        "known": d.known,
        "signals": signals,
        "units": units,
    });
    if let Some(n) = &d.note {
        v["note"] = n.as_ref().into();
    }
    if let Some(e) = &d.error {
        v["error"] = e.to_string().into();
    }
    let _ = write!(o, "{v}");
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_on(frames: &[(u64, Frame)], opts: Options) -> String {
        let mut buf = Vec::new();
        let mut d = Dumper::new(&mut buf, opts);
        for (ms, f) in frames {
            d.frame(Duration::from_millis(1_700_000_000_000 + ms), "can0", f)
                .unwrap();
        }
        d.finish().unwrap();
        String::from_utf8(buf).unwrap()
    }

    fn status0(dev: u8) -> Frame {
        let raw: u64 = 1638 << 16 | 273 << 28 | 30 << 40;
        Frame::extended(0x0205_B800 | u32::from(dev), &raw.to_le_bytes()).unwrap()
    }

    #[test]
    fn text_lines_show_time_device_frame_and_signals_with_units() {
        let out = run_on(&[(0, status0(2)), (10, status0(2))], Options::default());
        let lines: Vec<_> = out.lines().collect();
        assert_eq!(lines.len(), 2);
        assert!(
            lines[1].starts_with("    0.010000  REV SPARK #2"),
            "{}",
            lines[1]
        );
        assert!(
            lines[1].contains("STATUS_0") && lines[1].contains("VOLTAGE=12 V"),
            "{}",
            lines[1]
        );
        assert!(
            lines[1].contains("MOTOR_TEMPERATURE=30 degC"),
            "{}",
            lines[1]
        );
    }

    #[test]
    fn device_filter_is_digit_bounded() {
        let opts = Options {
            devices: vec!["spark #2".into()],
            ..Options::default()
        };
        let out = run_on(&[(0, status0(2)), (1, status0(20)), (2, status0(12))], opts);
        assert_eq!(out.lines().count(), 1, "{out}");
    }

    #[test]
    fn frame_filter_prefix() {
        let opts = Options {
            frames: vec!["status_*".into()],
            ..Options::default()
        };
        let hb = Frame::extended(0x0101_1840, &[0; 8]).unwrap();
        let out = run_on(&[(0, status0(1)), (1, hb)], opts);
        assert_eq!(out.lines().count(), 1, "{out}");
    }

    #[test]
    fn json_lines_parse() {
        let opts = Options {
            json: true,
            ..Options::default()
        };
        let out = run_on(&[(0, status0(3))], opts);
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(v["device"], "REV SPARK #3");
        assert_eq!(v["frame"], "STATUS_0");
        assert!((v["signals"]["VOLTAGE"].as_f64().unwrap() - 12.0).abs() < 1e-9);
        assert_eq!(v["units"]["VOLTAGE"], "V");
    }

    #[test]
    fn stats_rates_unknowns_and_load() {
        let unknown = Frame::extended(0x0A08_0001, &[1, 2]).unwrap();
        let mut frames: Vec<(u64, Frame)> = (0..=200).map(|i| (i * 10, status0(1))).collect();
        frames.push((5, unknown));
        frames.sort_by_key(|f| f.0);
        let out = run_on(
            &frames,
            Options {
                stats: true,
                json: true,
                ..Options::default()
            },
        );
        let v: serde_json::Value = serde_json::from_str(out.trim()).unwrap();
        assert_eq!(v["frames"], 202);
        assert!((v["duration_s"].as_f64().unwrap() - 2.0).abs() < 1e-9);
        let spark = v["devices"]
            .as_array()
            .unwrap()
            .iter()
            .find(|d| d["device"] == "REV SPARK #1")
            .unwrap();
        assert!((spark["rate_hz"].as_f64().unwrap() - 100.5).abs() < 1e-9);
        assert_eq!(v["unknown"][0]["id"], "0A080001");
        // 201 × 160 bits + 100 bits over 2 s at 1 Mbit/s.
        let avg = v["bus_load"]["average"].as_f64().unwrap();
        assert!((avg - (201.0 * 160.0 + 100.0) / 2e6).abs() < 1e-12, "{avg}");
        let peak = v["bus_load"]["peak_1s"].as_f64().unwrap();
        assert!((peak - 0.016).abs() < 0.001, "{peak}");
    }
}
