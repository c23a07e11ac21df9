//! candump log files: read, write, record a live bus into one, replay one as a bus.
//!
//! # Format
//! The "compact" log `candump -l` writes and `canplayer` reads (can-utils), one frame a line:
//!
//! ```text
//! (1699999999.123456) can0 02051841#0011223344556677
//! (1699999999.125000) can0 123#R
//! (1699999999.125100) can0 02052601#R8 T
//! (1699999999.126000) can0 20000040#0000000000000000
//! ```
//!
//! * `(seconds.micros)`: wall-clock time since the Unix epoch. We write 6 fraction digits (what
//!   every can-utils version reads); we read 6, or 9 (nanoseconds, newer candump).
//! * the interface name (at most 15 characters, no spaces).
//! * the frame in `cansend` notation (can-utils `lib.c` `parse_canframe`): a 3-hex-digit ID is a
//!   standard frame (≤ 0x7FF), 8 digits an extended frame; `#` then 0–8 data bytes as hex pairs
//!   (optionally separated by `.`), or `R` (remote request) with an optional length digit 0–8.
//!   An 8-digit ID with bit 29 (`CAN_ERR_FLAG`) set is an error frame (`candump -e`), decoded
//!   as [`ErrorFrame`].
//! * optionally `R` or `T` (`candump -x`: received / transmitted by this host); the
//!   [`Recorder`] writes them so a log shows which frames the tool itself sent.
//!
//! Rejected with a clear error: CAN FD frames (`123##0…`) and CAN XL frames (5-digit IDs) —
//! this tool speaks classic CAN 2.0 only; the raw-DLC suffix (`…#1122334455667788_9`, `R8_E`).
//! Blank lines and lines starting with `#` are skipped; any other line that doesn't start with
//! `(` is an error (canplayer would silently skip it, which hides a wrong file).
//! Errors name the file, line and column and quote the offending text.

use std::fmt;
use std::fs::File;
use std::io::{self, BufRead, BufReader, BufWriter, Read, Write};
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use super::bus::{Bus, BusError};
use super::errframe::{CAN_ERR_FLAG, ErrorFrame};
use super::frame::Frame;

/// Longest interface name Linux allows (`IFNAMSIZ` - 1).
pub const MAX_IFACE_LEN: usize = 15;

/// `candump -x` direction marker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// `R`: received from the bus.
    Rx,
    /// `T`: transmitted by this host.
    Tx,
}

/// What one log line carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LogEvent {
    /// A data or remote frame.
    Frame(Frame),
    /// An error frame (`candump -e`).
    Error(ErrorFrame),
}

/// One line of a candump log.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct LogRecord {
    /// Wall-clock time since the Unix epoch, as candump writes it.
    pub time: Duration,
    /// The interface the frame was seen on. Shared between records of the same interface.
    pub iface: Arc<str>,
    /// The frame.
    pub event: LogEvent,
    /// The `candump -x` direction marker, if the line had one.
    pub direction: Option<Direction>,
}

impl LogRecord {
    /// A data or remote frame record without a direction marker.
    #[must_use]
    pub fn new(time: Duration, iface: &str, frame: Frame) -> Self {
        Self {
            time,
            iface: Arc::from(iface),
            event: LogEvent::Frame(frame),
            direction: None,
        }
    }

    /// The data or remote frame, or `None` for an error frame.
    #[must_use]
    pub fn frame(&self) -> Option<&Frame> {
        match &self.event {
            LogEvent::Frame(f) => Some(f),
            LogEvent::Error(_) => None,
        }
    }
}

/// The log line, without a newline: `(1699999999.123456) can0 02051841#0011 T`.
impl fmt::Display for LogRecord {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "({:010}.{:06}) {} ",
            self.time.as_secs(),
            self.time.subsec_micros(),
            self.iface
        )?;
        match &self.event {
            LogEvent::Frame(fr) => write!(f, "{fr}")?,
            LogEvent::Error(e) => f.write_str(&e.candump())?,
        }
        match self.direction {
            Some(Direction::Rx) => f.write_str(" R"),
            Some(Direction::Tx) => f.write_str(" T"),
            None => Ok(()),
        }
    }
}

/// Why a log could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum LogError {
    /// A line that is not a valid candump record.
    #[error("{file}:{line}:{column}: {message}: `{text}`")]
    Parse {
        file: String,
        line: usize,
        column: usize,
        message: String,
        text: String,
    },
    /// The file could not be opened, read or written.
    #[error("{file}: {source}")]
    Io {
        file: String,
        #[source]
        source: io::Error,
    },
}

/// A parse failure within one line: 1-based column, what is wrong, and the offending text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LineError {
    pub column: usize,
    pub message: String,
    pub text: String,
}

impl fmt::Display for LineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "column {}: {}: `{}`",
            self.column, self.message, self.text
        )
    }
}

impl std::error::Error for LineError {}

/// Parses a frame in `cansend` notation (`02051841#0011`, `123#R`, `02052601#R8`), as a CLI
/// argument or a test fixture would give it. Error frames and CAN FD are refused.
pub fn parse_cansend(text: &str) -> Result<Frame, LineError> {
    let t = text.trim();
    let start = text.len() - text.trim_start().len();
    if t.is_empty() || t.bytes().any(|b| b.is_ascii_whitespace()) {
        return Err(LineError {
            column: 1,
            message: "expected one frame like `02051841#0011223344556677`".into(),
            text: crate::input::excerpt(text),
        });
    }
    match parse_frame(text, start, start + t.len())? {
        LogEvent::Frame(f) => Ok(f),
        LogEvent::Error(_) => Err(line_err(
            text,
            start,
            start + t.len(),
            "an error frame (ID bit 29 set) cannot be sent",
        )),
    }
}

/// `"02051841#0011".parse::<Frame>()`: see [`parse_cansend`].
impl std::str::FromStr for Frame {
    type Err = LineError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse_cansend(s)
    }
}

fn line_err(line: &str, at: usize, end: usize, message: impl Into<String>) -> LineError {
    let end = end.clamp(at, line.len());
    // Quote at most an excerpt: a token can be as long as the line.
    let text = crate::input::excerpt(line.get(at..end).unwrap_or(""));
    let text = if text.is_empty() {
        line.get(at..).unwrap_or("").chars().take(20).collect()
    } else {
        text
    };
    let column = line.get(..at).map_or(at, |s| s.chars().count()) + 1;
    LineError {
        column,
        message: message.into(),
        text: if text.is_empty() {
            "end of line".into()
        } else {
            text
        },
    }
}

fn hex_val(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

fn token_end(bytes: &[u8], from: usize) -> usize {
    bytes[from..]
        .iter()
        .position(u8::is_ascii_whitespace)
        .map_or(bytes.len(), |p| from + p)
}

fn skip_ws(bytes: &[u8], from: usize) -> usize {
    bytes[from..]
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .map_or(bytes.len(), |p| from + p)
}

/// One parsed line, borrowing the interface name from it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParsedLine<'a> {
    pub time: Duration,
    pub iface: &'a str,
    pub event: LogEvent,
    pub direction: Option<Direction>,
}

/// Parses one log line. `Ok(None)` for a blank line or a `#` comment.
pub fn parse_line(line: &str) -> Result<Option<ParsedLine<'_>>, LineError> {
    let line = line.trim_end_matches(['\n', '\r']);
    let b = line.as_bytes();
    let start = skip_ws(b, 0);
    if start == b.len() || b[start] == b'#' {
        return Ok(None);
    }
    if b[start] != b'(' {
        let end = token_end(b, start);
        return Err(line_err(
            line,
            start,
            end,
            "expected a timestamp like `(1699999999.123456)`",
        ));
    }
    // Timestamp.
    let close = b[start..]
        .iter()
        .position(|&c| c == b')')
        .map(|p| start + p)
        .ok_or_else(|| {
            line_err(
                line,
                start,
                token_end(b, start),
                "timestamp has no closing `)`",
            )
        })?;
    let ts = &line[start + 1..close];
    let time = parse_timestamp(ts).map_err(|m| line_err(line, start, close + 1, m))?;
    // Interface.
    let i0 = skip_ws(b, close + 1);
    if i0 == close + 1 && i0 < b.len() {
        return Err(line_err(
            line,
            i0,
            token_end(b, i0),
            "expected a space after the timestamp",
        ));
    }
    let i1 = token_end(b, i0);
    if i0 == i1 {
        return Err(line_err(line, i0, i1, "missing interface name and frame"));
    }
    let iface = &line[i0..i1];
    if iface.len() > MAX_IFACE_LEN {
        return Err(line_err(
            line,
            i0,
            i1,
            format!("interface name longer than {MAX_IFACE_LEN} characters"),
        ));
    }
    // Frame.
    let f0 = skip_ws(b, i1);
    let f1 = token_end(b, f0);
    if f0 == f1 {
        return Err(line_err(
            line,
            f0,
            f1,
            "missing frame after the interface name",
        ));
    }
    let event = parse_frame(line, f0, f1)?;
    // Optional direction.
    let d0 = skip_ws(b, f1);
    let d1 = token_end(b, d0);
    let direction = match &line[d0..d1] {
        "" => None,
        "R" => Some(Direction::Rx),
        "T" => Some(Direction::Tx),
        _ => {
            return Err(line_err(
                line,
                d0,
                d1,
                "unexpected text after the frame (only a `candump -x` direction R or T may follow)",
            ));
        }
    };
    let rest = skip_ws(b, d1);
    if rest != b.len() {
        return Err(line_err(
            line,
            rest,
            token_end(b, rest),
            "unexpected text at the end of the line",
        ));
    }
    Ok(Some(ParsedLine {
        time,
        iface,
        event,
        direction,
    }))
}

fn parse_timestamp(ts: &str) -> Result<Duration, String> {
    let Some((secs, frac)) = ts.split_once('.') else {
        return Err("timestamp must be `(seconds.microseconds)`".into());
    };
    if secs.is_empty() || !secs.bytes().all(|c| c.is_ascii_digit()) {
        return Err("timestamp seconds must be decimal digits".into());
    }
    if !frac.bytes().all(|c| c.is_ascii_digit()) || !(frac.len() == 6 || frac.len() == 9) {
        return Err("timestamp needs 6 (or 9) decimal places after the point".into());
    }
    let frac_len = frac.len();
    let secs: u64 = secs
        .parse()
        .map_err(|_| "timestamp seconds out of range".to_owned())?;
    let frac: u32 = frac
        .parse()
        .map_err(|_| "bad timestamp fraction".to_owned())?;
    let nanos = if frac_len == 6 { frac * 1000 } else { frac };
    Ok(Duration::new(secs, nanos))
}

/// Parses the `ID#DATA` token at `line[f0..f1]`.
fn parse_frame(line: &str, f0: usize, f1: usize) -> Result<LogEvent, LineError> {
    let b = &line.as_bytes()[..f1];
    let Some(hash) = b[f0..].iter().position(|&c| c == b'#').map(|p| f0 + p) else {
        return Err(line_err(
            line,
            f0,
            f1,
            "frame must be `ID#DATA` (no `#` found)",
        ));
    };
    let (id, extended) = parse_id(line, f0, hash, f1)?;
    let is_error = extended && id & CAN_ERR_FLAG != 0;
    let i = hash + 1;
    if i < f1 && b[i] == b'#' {
        return Err(line_err(
            line,
            f0,
            f1,
            "CAN FD frame (`##`) is not supported: this tool speaks classic CAN 2.0",
        ));
    }
    if i < f1 && (b[i] == b'R' || b[i] == b'r') {
        if is_error {
            return Err(line_err(
                line,
                i,
                f1,
                "an error frame cannot be a remote request",
            ));
        }
        let len = parse_remote_len(line, i + 1, f1)?;
        let frame = Frame::build(id, extended, true, len, &[])
            .map_err(|e| line_err(line, f0, f1, e.to_string()))?;
        return Ok(LogEvent::Frame(frame));
    }
    let (data, n) = parse_data(line, i, f1)?;
    if is_error {
        return Ok(LogEvent::Error(ErrorFrame::new(id, &data[..n])));
    }
    let frame = Frame::build(id, extended, false, n, &data[..n])
        .map_err(|e| line_err(line, f0, f1, e.to_string()))?;
    Ok(LogEvent::Frame(frame))
}

/// The ID at `line[f0..hash]`: (value, extended). 8 digits with bit 29 set is an error frame.
fn parse_id(line: &str, f0: usize, hash: usize, f1: usize) -> Result<(u32, bool), LineError> {
    let mut id: u32 = 0;
    for (k, &c) in line.as_bytes()[f0..hash].iter().enumerate() {
        let Some(v) = hex_val(c) else {
            return Err(line_err(
                line,
                f0 + k,
                f0 + k + 1,
                "CAN ID must be hex digits",
            ));
        };
        id = (id << 4) | u32::from(v);
    }
    match hash - f0 {
        3 if id > 0x7FF => Err(line_err(
            line,
            f0,
            hash,
            "standard (3-digit) CAN ID is above 0x7FF",
        )),
        3 => Ok((id, false)),
        8 if id > 0x3FFF_FFFF => Err(line_err(
            line,
            f0,
            hash,
            "extended CAN ID above 0x1FFFFFFF (only bit 29, an error frame, may be set)",
        )),
        8 => Ok((id, true)),
        5 => Err(line_err(
            line,
            f0,
            f1,
            "CAN XL frames are not supported (this tool speaks classic CAN 2.0)",
        )),
        _ => Err(line_err(
            line,
            f0,
            hash,
            "CAN ID must be 3 hex digits (standard) or 8 (extended)",
        )),
    }
}

const LEN8_DLC: &str = "raw DLC suffix (len8_dlc `_9`…`_F`) is not supported";

/// The optional length digit after `R`, at `line[i..f1]`.
fn parse_remote_len(line: &str, i: usize, f1: usize) -> Result<usize, LineError> {
    let b = line.as_bytes();
    if i == f1 {
        return Ok(0);
    }
    let len = match b[i] {
        c @ b'0'..=b'8' => usize::from(c - b'0'),
        _ => {
            return Err(line_err(
                line,
                i,
                f1,
                "remote-request length must be one digit 0–8",
            ));
        }
    };
    match b.get(i + 1) {
        Some(_) if i + 1 < f1 && b[i + 1] == b'_' => Err(line_err(line, i + 1, f1, LEN8_DLC)),
        Some(_) if i + 1 < f1 => Err(line_err(
            line,
            i + 1,
            f1,
            "unexpected text after the remote-request length",
        )),
        _ => Ok(len),
    }
}

/// Hex data bytes at `line[i..f1]`, `.` separators allowed.
fn parse_data(line: &str, mut i: usize, f1: usize) -> Result<([u8; 8], usize), LineError> {
    let b = line.as_bytes();
    let start = i;
    let mut data = [0u8; 8];
    let mut n = 0usize;
    while i < f1 {
        if b[i] == b'.' {
            i += 1;
            continue;
        }
        if b[i] == b'_' {
            return Err(line_err(line, i, f1, LEN8_DLC));
        }
        let Some(hi) = hex_val(b[i]) else {
            return Err(line_err(line, i, i + 1, "data must be hex digits"));
        };
        if i + 1 >= f1 {
            return Err(line_err(
                line,
                i,
                f1,
                "odd number of hex digits in the data",
            ));
        }
        let Some(lo) = hex_val(b[i + 1]) else {
            return Err(line_err(line, i + 1, i + 2, "data must be hex digits"));
        };
        if n == 8 {
            return Err(line_err(
                line,
                start,
                f1,
                "more than 8 data bytes (a classic CAN frame carries at most 8)",
            ));
        }
        data[n] = (hi << 4) | lo;
        n += 1;
        i += 2;
    }
    Ok((data, n))
}

/// Reads candump log records from any buffered reader. An iterator of
/// `Result<LogRecord, LogError>`: after a parse error it continues with the next line; after an
/// I/O error it ends.
pub struct LogReader<R> {
    inner: R,
    source: String,
    line_no: usize,
    buf: String,
    bytes: Vec<u8>,
    last_iface: Option<Arc<str>>,
    failed: bool,
}

impl LogReader<BufReader<File>> {
    /// Opens a log file; errors name the file.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, LogError> {
        let path = path.as_ref();
        // Regular files only: `/dev/zero` never ends and a FIFO blocks (`-` is stdin, read by
        // the caller through `new`).
        let file =
            crate::input::file::open_regular(path, "candump log").map_err(|e| LogError::Io {
                file: path.display().to_string(),
                source: e.io.unwrap_or_else(|| {
                    let prefix = format!("{}: ", path.display());
                    let m = e.message.strip_prefix(&prefix).unwrap_or(&e.message);
                    io::Error::other(m.to_string())
                }),
            })?;
        Ok(Self::new(
            BufReader::with_capacity(1 << 16, file),
            path.display().to_string(),
        ))
    }
}

impl<R: BufRead> LogReader<R> {
    /// Reads from `inner`; `source` names it in errors (a path, or `<stdin>`).
    pub fn new(inner: R, source: impl Into<String>) -> Self {
        Self {
            inner,
            source: source.into(),
            line_no: 0,
            buf: String::new(),
            bytes: Vec::new(),
            last_iface: None,
            failed: false,
        }
    }

    /// The name used in errors.
    #[must_use]
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The number of the last line read (1-based).
    #[must_use]
    pub fn line_number(&self) -> usize {
        self.line_no
    }

    /// Reads the next record; `Ok(None)` at the end.
    pub fn next_record(&mut self) -> Result<Option<LogRecord>, LogError> {
        loop {
            if self.failed {
                return Ok(None);
            }
            self.buf.clear();
            self.bytes.clear();
            // At most CANDUMP_LINE_MAX bytes of a line are kept; the rest of a longer one is
            // skipped without being stored (a 10 MB line, or `/dev/zero` through stdin).
            let limit = crate::input::file::CANDUMP_LINE_MAX;
            let n = match (&mut self.inner)
                .take(limit as u64 + 1)
                .read_until(b'\n', &mut self.bytes)
            {
                Ok(n) => n,
                Err(source) => {
                    self.failed = true;
                    let file = format!("{}:{}", self.source, self.line_no + 1);
                    return Err(LogError::Io { file, source });
                }
            };
            if n == 0 {
                return Ok(None);
            }
            self.line_no += 1;
            if self.bytes.len() > limit && self.bytes.last() != Some(&b'\n') {
                match skip_line(&mut self.inner, SKIP_MAX) {
                    Ok(true) => {}
                    // No newline in 64 MiB (`/dev/zero` on stdin): not a log; stop here.
                    Ok(false) => self.failed = true,
                    Err(source) => {
                        self.failed = true;
                        let file = format!("{}:{}", self.source, self.line_no);
                        return Err(LogError::Io { file, source });
                    }
                }
                return Err(LogError::Parse {
                    file: self.source.clone(),
                    line: self.line_no,
                    column: 1,
                    message: format!("line longer than {limit} bytes (a candump record is short)"),
                    text: crate::input::excerpt(&String::from_utf8_lossy(&self.bytes)),
                });
            }
            match std::str::from_utf8(&self.bytes) {
                Ok(s) => self.buf.push_str(s),
                Err(e) => {
                    let valid = std::str::from_utf8(&self.bytes[..e.valid_up_to()]).unwrap_or("");
                    return Err(LogError::Parse {
                        file: self.source.clone(),
                        line: self.line_no,
                        column: valid.chars().count() + 1,
                        message: format!(
                            "invalid UTF-8 (byte 0x{:02x}): a candump log is text",
                            self.bytes[e.valid_up_to()]
                        ),
                        text: crate::input::excerpt(&String::from_utf8_lossy(&self.bytes)),
                    });
                }
            }
            match parse_line(&self.buf) {
                Ok(None) => {}
                Ok(Some(ParsedLine {
                    time,
                    iface,
                    event,
                    direction,
                })) => {
                    let iface = match &self.last_iface {
                        Some(last) if &**last == iface => Arc::clone(last),
                        _ => {
                            let a: Arc<str> = Arc::from(iface);
                            self.last_iface = Some(Arc::clone(&a));
                            a
                        }
                    };
                    return Ok(Some(LogRecord {
                        time,
                        iface,
                        event,
                        direction,
                    }));
                }
                Err(e) => {
                    return Err(LogError::Parse {
                        file: self.source.clone(),
                        line: self.line_no,
                        column: e.column,
                        message: e.message,
                        text: e.text,
                    });
                }
            }
        }
    }
}

impl<R: BufRead> Iterator for LogReader<R> {
    type Item = Result<LogRecord, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_record().transpose()
    }
}

/// How far past a too-long line's limit the reader looks for its end before giving up.
const SKIP_MAX: u64 = 64 << 20;

/// Consumes the rest of a line (through its newline, or to the end) without keeping it, at
/// most `max` bytes; false when the line had not ended by then.
fn skip_line(r: &mut impl BufRead, max: u64) -> io::Result<bool> {
    let mut skipped = 0u64;
    loop {
        if skipped >= max {
            return Ok(false);
        }
        let buf = match r.fill_buf() {
            Ok(b) => b,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(e),
        };
        if buf.is_empty() {
            return Ok(true);
        }
        if let Some(i) = buf.iter().position(|&b| b == b'\n') {
            r.consume(i + 1);
            return Ok(true);
        }
        let n = buf.len();
        r.consume(n);
        skipped += n as u64;
    }
}

/// Checks an interface name can be written into a log that can-utils reads back.
pub fn check_iface(name: &str) -> io::Result<()> {
    if name.is_empty()
        || name.len() > MAX_IFACE_LEN
        || name
            .bytes()
            .any(|b| b.is_ascii_whitespace() || b.is_ascii_control())
    {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "`{name}` can't be a candump interface name (1–{MAX_IFACE_LEN} characters, no spaces)"
            ),
        ));
    }
    Ok(())
}

/// Writes candump log lines.
pub struct LogWriter<W: Write> {
    out: W,
    lines: u64,
}

impl LogWriter<BufWriter<File>> {
    /// Creates (or truncates) a log file.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, LogError> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|source| LogError::Io {
            file: path.display().to_string(),
            source,
        })?;
        Ok(Self::new(BufWriter::new(file)))
    }
}

impl<W: Write> LogWriter<W> {
    pub fn new(out: W) -> Self {
        Self { out, lines: 0 }
    }

    /// Writes one record as a line. Rejects interface names can-utils couldn't read back.
    pub fn write_record(&mut self, rec: &LogRecord) -> io::Result<()> {
        check_iface(&rec.iface)?;
        writeln!(self.out, "{rec}")?;
        self.lines += 1;
        Ok(())
    }

    /// Writes one data or remote frame.
    pub fn write_frame(
        &mut self,
        time: Duration,
        iface: &str,
        frame: &Frame,
        direction: Option<Direction>,
    ) -> io::Result<()> {
        check_iface(iface)?;
        write!(
            self.out,
            "({:010}.{:06}) {iface} {frame}",
            time.as_secs(),
            time.subsec_micros()
        )?;
        match direction {
            Some(Direction::Rx) => writeln!(self.out, " R")?,
            Some(Direction::Tx) => writeln!(self.out, " T")?,
            None => writeln!(self.out)?,
        }
        self.lines += 1;
        Ok(())
    }

    /// Lines written so far.
    #[must_use]
    pub fn lines(&self) -> u64 {
        self.lines
    }

    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }

    /// Flushes and returns the underlying writer.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.out.flush()?;
        Ok(self.out)
    }

    #[must_use]
    pub fn get_ref(&self) -> &W {
        &self.out
    }
}

/// A [`Bus`] wrapper that tees all traffic into a candump log: frames sent (marked `T`) and
/// received (marked `R`), timestamped with wall-clock time at the start plus the bus's own
/// clock since then (so a simulated bus gives a log with simulated timing).
///
/// Recording never interferes with the bus: if writing the log fails (disk full), the bus keeps
/// working, recording stops, and the first error is kept for [`Recorder::error`] and
/// [`Recorder::finish`]. Only frames the bus accepted are logged as sent. Dropping it without
/// `finish` still flushes a file writer (`BufWriter` flushes on drop) but loses the error.
pub struct Recorder<B: Bus, W: Write> {
    bus: B,
    tail: Tail<W>,
    origin: Duration,
    t0: Duration,
    iface: String,
    error: Option<io::Error>,
}

/// The log writer of a [`Recorder`], flushed when the recorder is dropped with the failure (the
/// last buffer not fitting on a full disk) kept in its [`RecordHealth`], never lost silently.
struct Tail<W: Write> {
    writer: Option<LogWriter<W>>,
    health: RecordHealth,
}

impl<W: Write> Tail<W> {
    fn writer(&mut self) -> &mut LogWriter<W> {
        self.writer.as_mut().expect("only finish takes the writer")
    }
}

impl<W: Write> Drop for Tail<W> {
    fn drop(&mut self) {
        if let Some(w) = self.writer.as_mut()
            && let Err(e) = w.flush()
        {
            self.health.fail(&e);
        }
    }
}

/// How a recording is going, shared with whoever must tell the user (a [`Recorder`]'s
/// [`Recorder::health`]; cheap to clone, safe to read from another thread): the first write
/// error, the frames recorded before it, and the frames lost since.
#[derive(Debug, Clone, Default)]
pub struct RecordHealth(std::sync::Arc<HealthInner>);

/// What a [`RecordHealth`] tells of its first error.
type Notify = Box<dyn Fn(&str) + Send>;

#[derive(Default)]
struct HealthInner {
    error: std::sync::Mutex<Option<String>>,
    recorded: std::sync::atomic::AtomicU64,
    lost: std::sync::atomic::AtomicU64,
    /// Told the first error, once, as it happens (the face prints it).
    notify: std::sync::Mutex<Option<Notify>>,
}

impl std::fmt::Debug for HealthInner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HealthInner")
            .field("error", &self.error)
            .field("recorded", &self.recorded)
            .field("lost", &self.lost)
            .finish_non_exhaustive()
    }
}

impl RecordHealth {
    /// The first write error, in words, once there was one.
    #[must_use]
    pub fn error(&self) -> Option<String> {
        self.0
            .error
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .clone()
    }

    /// Frames handed to the log writer before the first error (some may still have been in its
    /// buffer when the write failed).
    #[must_use]
    pub fn recorded(&self) -> u64 {
        self.0.recorded.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Frames not recorded: the one whose write failed and every one after it.
    #[must_use]
    pub fn lost(&self) -> u64 {
        self.0.lost.load(std::sync::atomic::Ordering::Relaxed)
    }

    /// Calls `f` with the first write error when it happens (once; at once if it already did).
    pub fn on_failure(&self, f: impl Fn(&str) + Send + 'static) {
        if let Some(e) = self.error() {
            f(&e);
            return;
        }
        *self
            .0
            .notify
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner) = Some(Box::new(f));
    }

    fn fail(&self, e: &io::Error) {
        let first = {
            let mut g = self
                .0
                .error
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner);
            if g.is_some() {
                return;
            }
            *g = Some(e.to_string());
            e.to_string()
        };
        let notify = self
            .0
            .notify
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
            .take();
        if let Some(n) = notify {
            n(&first);
        }
    }
}

impl<B: Bus, W: Write + Send> Recorder<B, W> {
    /// Records `bus` into `writer`, with timestamps from the system clock now.
    pub fn new(bus: B, writer: LogWriter<W>) -> Self {
        let origin = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        Self::with_origin(bus, writer, origin)
    }

    /// Records with `origin` (time since the Unix epoch) as the timestamp of the bus's present
    /// moment: deterministic logs in tests.
    pub fn with_origin(bus: B, writer: LogWriter<W>, origin: Duration) -> Self {
        let t0 = bus.now();
        let iface = sanitize_iface(bus.name());
        Self {
            bus,
            tail: Tail {
                writer: Some(writer),
                health: RecordHealth::default(),
            },
            origin,
            t0,
            iface,
            error: None,
        }
    }

    /// The recording's health, to watch from elsewhere (a face reports a failure at once).
    #[must_use]
    pub fn health(&self) -> RecordHealth {
        self.tail.health.clone()
    }

    /// Writes records under this interface name instead of the bus's own name.
    pub fn with_iface(mut self, iface: &str) -> io::Result<Self> {
        check_iface(iface)?;
        iface.clone_into(&mut self.iface);
        Ok(self)
    }

    /// The first write error, if recording has stopped because of one.
    #[must_use]
    pub fn error(&self) -> Option<&io::Error> {
        self.error.as_ref()
    }

    /// Lines recorded so far.
    #[must_use]
    pub fn lines(&self) -> u64 {
        self.tail.writer.as_ref().map_or(0, LogWriter::lines)
    }

    /// The wrapped bus.
    #[must_use]
    pub fn inner(&self) -> &B {
        &self.bus
    }

    pub fn inner_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// Flushes the log and returns the bus and the writer, or the first write error.
    pub fn finish(mut self) -> io::Result<(B, W)> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let Some(w) = self.tail.writer.take() else {
            return Err(io::Error::other("the recording was already finished"));
        };
        match w.into_inner() {
            Ok(w) => Ok((self.bus, w)),
            Err(e) => {
                self.tail.health.fail(&e);
                Err(e)
            }
        }
    }

    /// Flushes what is buffered now, so a write error (a full disk) shows up while the
    /// session runs rather than at its end. A failure is kept like any other.
    pub fn flush(&mut self) {
        if self.error.is_none()
            && let Err(e) = self.tail.writer().flush()
        {
            self.tail.health.fail(&e);
            self.error = Some(e);
        }
    }

    fn record(&mut self, frame: &Frame, dir: Direction) {
        use std::sync::atomic::Ordering::Relaxed;
        let health = self.tail.health.clone();
        if self.error.is_some() {
            health.0.lost.fetch_add(1, Relaxed);
            return;
        }
        let t = self.origin + self.bus.now().saturating_sub(self.t0);
        if let Err(e) = self
            .tail
            .writer()
            .write_frame(t, &self.iface, frame, Some(dir))
        {
            health.fail(&e);
            health.0.lost.fetch_add(1, Relaxed);
            self.error = Some(e);
        } else {
            health.0.recorded.fetch_add(1, Relaxed);
        }
    }
}

/// A bus name as a log interface name: spaces become `_`, cut to 15 characters.
fn sanitize_iface(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_whitespace() || c.is_control() {
                '_'
            } else {
                c
            }
        })
        .collect();
    let mut end = s.len().min(MAX_IFACE_LEN);
    while !s.is_char_boundary(end) {
        end -= 1;
    }
    if end == 0 {
        "can".to_owned()
    } else {
        s[..end].to_owned()
    }
}

impl<B: Bus, W: Write + Send> Bus for Recorder<B, W> {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        self.bus.send(frame)?;
        self.record(frame, Direction::Tx);
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError> {
        let got = self.bus.recv(timeout)?;
        if let Some(f) = &got {
            self.record(f, Direction::Rx);
        }
        Ok(got)
    }

    fn now(&self) -> Duration {
        self.bus.now()
    }

    fn name(&self) -> &str {
        self.bus.name()
    }
}

/// A candump log replayed as a [`Bus`] (`swerve dump --log`, golden tests).
///
/// * `recv` returns the log's frames in order. [`Bus::now`] starts at zero at the first record
///   and follows the log's timestamps: a frame logged 20 ms after the first is returned once
///   `now()` reaches 20 ms, and `recv(timeout)` with nothing due within `timeout` advances `now()`
///   by `timeout` and returns `Ok(None)`. Nothing sleeps. (A timestamp earlier than the previous
///   one, as in a merged log, is delivered at once without moving time backwards.)
/// * Error frames in the log come back as `Err(BusOff)` / `Err(ErrorFrame)`, as they would from
///   a socket with error frames enabled; call `recv` again to continue.
/// * At the end of the log `recv` returns [`BusError::Closed`].
/// * A malformed line returns [`BusError::Io`] (`InvalidData`) naming `file:line:column`; the
///   next `recv` continues after it.
/// * `send` accepts every frame and keeps it ([`LogBus::sent`]) so a test can assert what a
///   procedure transmitted against recorded answers.
pub struct LogBus<R> {
    reader: LogReader<R>,
    peeked: Option<LogRecord>,
    origin: Option<Duration>,
    now: Duration,
    name: String,
    only: Option<String>,
    sent: Vec<Frame>,
}

impl LogBus<BufReader<File>> {
    /// Opens a log file for replay.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, LogError> {
        Self::new(LogReader::open(path)?)
    }
}

impl<R: BufRead + Send> LogBus<R> {
    /// Replays every record of `reader`. Reads the first record now, so an unreadable or
    /// malformed start is reported here.
    pub fn new(reader: LogReader<R>) -> Result<Self, LogError> {
        let mut bus = Self {
            reader,
            peeked: None,
            origin: None,
            now: Duration::ZERO,
            name: "log".to_owned(),
            only: None,
            sent: Vec::new(),
        };
        bus.fill()?;
        if let Some(r) = &bus.peeked {
            bus.name = r.iface.to_string();
        }
        Ok(bus)
    }

    /// Replays only the records of interface `iface` (and names the bus after it); time zero
    /// is then that interface's first record. Reads ahead to it, so errors show here.
    pub fn only_iface(mut self, iface: &str) -> Result<Self, LogError> {
        self.only = Some(iface.to_owned());
        iface.clone_into(&mut self.name);
        if self.peeked.as_ref().is_some_and(|r| &*r.iface != iface) {
            self.peeked = None;
            self.origin = None;
            self.fill()?;
        }
        Ok(self)
    }

    /// The wall-clock time (since the Unix epoch) of the first record: add [`Bus::now`] to it
    /// for a record's absolute time.
    #[must_use]
    pub fn start_time(&self) -> Option<Duration> {
        self.origin
    }

    /// Frames sent to this bus, in order.
    #[must_use]
    pub fn sent(&self) -> &[Frame] {
        &self.sent
    }

    /// The log's line number of the last record read.
    #[must_use]
    pub fn line_number(&self) -> usize {
        self.reader.line_number()
    }

    /// Ensures `peeked` holds the next wanted record, if any.
    fn fill(&mut self) -> Result<(), LogError> {
        while self.peeked.is_none() {
            let Some(rec) = self.reader.next_record()? else {
                return Ok(());
            };
            if self.only.as_deref().is_some_and(|o| o != &*rec.iface) {
                continue;
            }
            if self.origin.is_none() {
                self.origin = Some(rec.time);
            }
            self.peeked = Some(rec);
        }
        Ok(())
    }
}

impl<R: BufRead + Send> Bus for LogBus<R> {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        self.sent.push(*frame);
        Ok(())
    }

    fn recv(&mut self, timeout: Duration) -> Result<Option<Frame>, BusError> {
        if let Err(e) = self.fill() {
            return Err(BusError::Io {
                iface: self.name.clone(),
                source: io::Error::new(io::ErrorKind::InvalidData, e.to_string()),
            });
        }
        let Some(rec) = &self.peeked else {
            return Err(BusError::Closed {
                iface: self.name.clone(),
            });
        };
        let at = rec.time.saturating_sub(self.origin.unwrap_or(rec.time));
        let deadline = self.now.saturating_add(timeout);
        if at > deadline {
            self.now = deadline;
            return Ok(None);
        }
        self.now = self.now.max(at);
        match self.peeked.take().expect("peeked above").event {
            LogEvent::Frame(f) => Ok(Some(f)),
            LogEvent::Error(e) => Err(e.to_bus_error(&self.name)),
        }
    }

    fn now(&self) -> Duration {
        self.now
    }

    fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::can::mem::MemHub;
    use crate::can::{BusError, ManualClock};

    fn parse(line: &str) -> LogRecord {
        let p = parse_line(line).unwrap().unwrap();
        LogRecord {
            time: p.time,
            iface: Arc::from(p.iface),
            event: p.event,
            direction: p.direction,
        }
    }

    fn err(line: &str) -> LineError {
        parse_line(line).unwrap_err()
    }

    #[test]
    fn parses_the_candump_forms() {
        let r = parse("(1699999999.123456) can0 02051841#0011223344556677");
        assert_eq!(r.time, Duration::new(1_699_999_999, 123_456_000));
        assert_eq!(&*r.iface, "can0");
        let f = r.frame().unwrap();
        assert_eq!(f.id(), 0x0205_1841);
        assert!(f.is_extended());
        assert_eq!(f.data(), &[0x00, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77]);
        assert_eq!(r.direction, None);

        let r = parse("(0000000001.000001) vcan0 123#R");
        let f = r.frame().unwrap();
        assert!(!f.is_extended() && f.is_remote() && f.is_empty());
        assert_eq!(r.time, Duration::new(1, 1000));

        let r = parse("(1.000000) can0 02052601#r8 T");
        let f = r.frame().unwrap();
        assert!(f.is_remote() && f.len() == 8 && f.id() == 0x0205_2601);
        assert_eq!(r.direction, Some(Direction::Tx));

        let r = parse("(1.000000123) can0 7ff#de.ad.BE.ef R\r\n");
        assert_eq!(r.time, Duration::new(1, 123));
        assert_eq!(r.frame().unwrap().data(), &[0xDE, 0xAD, 0xBE, 0xEF]);
        assert_eq!(r.direction, Some(Direction::Rx));

        let r = parse("(1.000000) can0 00000000#");
        assert!(r.frame().unwrap().is_extended() && r.frame().unwrap().is_empty());

        let r = parse("(1.000000) can0 20000040#0000000000000000");
        match r.event {
            LogEvent::Error(e) => assert!(e.is_bus_off()),
            LogEvent::Frame(f) => panic!("{f}"),
        }
        assert!(parse_line("").unwrap().is_none());
        assert!(parse_line("   \n").unwrap().is_none());
        assert!(parse_line("# a comment").unwrap().is_none());
    }

    #[test]
    fn rejects_bad_lines_with_column_and_text() {
        let e = err("(1.000000) can0 123##0112233");
        assert!(e.message.contains("CAN FD"), "{e:?}");
        assert_eq!(e.column, 17);
        assert_eq!(e.text, "123##0112233");

        let e = err("(1.000000) can0 02051841#00112233445566778899");
        assert!(e.message.contains("more than 8"), "{e:?}");

        let e = err("(1.000000) can0 0205184#00");
        assert!(e.message.contains("3 hex digits"), "{e:?}");
        assert_eq!(e.text, "0205184");

        let e = err("(1.000000) can0 02051841#0G");
        assert_eq!(e.column, 27);
        assert_eq!(e.text, "G");

        let e = err("(1.000000) can0 02051841#001");
        assert!(e.message.contains("odd"), "{e:?}");

        let e = err("(1.000000) can0 800#00");
        assert!(e.message.contains("0x7FF"), "{e:?}");

        let e = err("(1.00) can0 123#00");
        assert!(e.message.contains("6 (or 9)"), "{e:?}");
        assert_eq!(e.column, 1);
        assert_eq!(e.text, "(1.00)");

        let e = err("1.000000 can0 123#00");
        assert!(e.message.contains("timestamp"), "{e:?}");

        let e = err("(1.000000) can0");
        assert!(e.message.contains("missing frame"), "{e:?}");

        let e = err("(1.000000) can0 123#00 X");
        assert!(e.message.contains("direction"), "{e:?}");
        assert_eq!(e.text, "X");

        let e = err("(1.000000) can0 123#R9");
        assert!(e.message.contains("0–8"), "{e:?}");

        let e = err("(1.000000) can0 123#1122334455667788_9");
        assert!(e.message.contains("len8_dlc"), "{e:?}");

        let e = err("(1.000000) can0 12345#00");
        assert!(e.message.contains("CAN XL"), "{e:?}");

        let e = err("(1.000000) averyveryverylongname 123#00");
        assert!(e.message.contains("15"), "{e:?}");

        let e = err("(1.000000) can0 40000000#00");
        assert!(e.message.contains("0x1FFFFFFF"), "{e:?}");
    }

    #[test]
    fn cansend_notation_parses_to_frames_and_round_trips_display() {
        for text in [
            "02051841#0011223344556677",
            "123#R",
            "02052601#R8",
            "7FF#",
            "00000040#01",
        ] {
            let f: Frame = text.parse().unwrap();
            assert_eq!(f.to_string(), text);
        }
        assert_eq!(parse_cansend("  123#1122 ").unwrap().data(), &[0x11, 0x22]);
        let e = "02051841#0G".parse::<Frame>().unwrap_err();
        assert_eq!(e.to_string(), "column 11: data must be hex digits: `G`");
        assert!(
            parse_cansend("20000040#00")
                .unwrap_err()
                .message
                .contains("error frame")
        );
        assert!(
            parse_cansend("123##1")
                .unwrap_err()
                .message
                .contains("CAN FD")
        );
        assert!(parse_cansend("123#00 456#00").is_err());
        assert!(parse_cansend("").is_err());
    }

    #[test]
    fn reader_reports_file_line_and_column_and_continues() {
        let text =
            "(1.000000) can0 123#00\n\n# comment\n(1.000001) can0 123#0\n(1.000002) can1 456#\n";
        let mut rd = LogReader::new(text.as_bytes(), "capture.log");
        let a = rd.next().unwrap().unwrap();
        assert_eq!(a.frame().unwrap().id(), 0x123);
        let e = rd.next().unwrap().unwrap_err();
        assert_eq!(
            e.to_string(),
            "capture.log:4:21: odd number of hex digits in the data: `0`"
        );
        let c = rd.next().unwrap().unwrap();
        assert_eq!(&*c.iface, "can1");
        assert!(rd.next().is_none());
    }

    #[test]
    fn writer_output_is_the_candump_format() {
        let mut w = LogWriter::new(Vec::new());
        let f =
            Frame::extended(0x0205_1841, &[0, 0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77]).unwrap();
        w.write_frame(Duration::new(1_699_999_999, 123_456_789), "can0", &f, None)
            .unwrap();
        w.write_frame(
            Duration::new(5, 0),
            "can0",
            &Frame::remote(0x0205_2601, 8).unwrap(),
            Some(Direction::Tx),
        )
        .unwrap();
        let std = Frame::standard(0x12, &[]).unwrap();
        w.write_frame(Duration::new(5, 1000), "sim", &std, Some(Direction::Rx))
            .unwrap();
        let rec = LogRecord {
            time: Duration::new(6, 0),
            iface: Arc::from("can0"),
            event: LogEvent::Error(ErrorFrame::new(0x40, &[0; 8])),
            direction: None,
        };
        w.write_record(&rec).unwrap();
        assert!(
            w.write_frame(Duration::ZERO, "has space", &std, None)
                .is_err()
        );
        assert!(w.write_frame(Duration::ZERO, "", &std, None).is_err());
        assert_eq!(w.lines(), 4);
        let out = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(
            out,
            "(1699999999.123456) can0 02051841#0011223344556677\n\
             (0000000005.000000) can0 02052601#R8 T\n\
             (0000000005.000001) sim 012# R\n\
             (0000000006.000000) can0 20000040#0000000000000000\n"
        );
    }

    #[test]
    fn log_bus_follows_the_log_timestamps_without_sleeping() {
        let text = "\
(100.000000) can0 00000001#01
(100.020000) can0 00000002#02
(100.020000) can0 20000040#0000000000000000
(100.050000) can0 00000003#03
";
        let mut bus = LogBus::new(LogReader::new(text.as_bytes(), "t.log")).unwrap();
        assert_eq!(bus.name(), "can0");
        assert_eq!(bus.start_time(), Some(Duration::from_secs(100)));
        assert_eq!(bus.now(), Duration::ZERO);
        assert_eq!(bus.recv(Duration::ZERO).unwrap().unwrap().id(), 1);
        // The next frame is at 20 ms: a 5 ms wait times out and moves time by 5 ms.
        assert_eq!(bus.recv(Duration::from_millis(5)).unwrap(), None);
        assert_eq!(bus.now(), Duration::from_millis(5));
        assert_eq!(bus.recv(Duration::from_secs(1)).unwrap().unwrap().id(), 2);
        assert_eq!(bus.now(), Duration::from_millis(20));
        assert!(matches!(
            bus.recv(Duration::from_secs(1)),
            Err(BusError::BusOff { .. })
        ));
        bus.send(&Frame::extended(9, &[]).unwrap()).unwrap();
        assert_eq!(bus.recv(Duration::from_secs(1)).unwrap().unwrap().id(), 3);
        assert_eq!(bus.now(), Duration::from_millis(50));
        assert!(matches!(
            bus.recv(Duration::from_secs(1)),
            Err(BusError::Closed { .. })
        ));
        assert_eq!(bus.sent().len(), 1);
    }

    #[test]
    fn log_bus_reports_bad_lines_and_filters_interfaces() {
        let text = "(0.500000) can1 000#\n(1.000000) can0 001#01\n(1.000000) can1 002#02\n(1.5) can0 003#\n(2.000000) can0 004#04\n";
        let mut bus = LogBus::new(LogReader::new(text.as_bytes(), "t.log"))
            .unwrap()
            .only_iface("can0")
            .unwrap();
        assert_eq!(bus.name(), "can0");
        // Time zero is can0's first record, not the file's.
        assert_eq!(bus.start_time(), Some(Duration::from_secs(1)));
        assert_eq!(bus.recv(Duration::ZERO).unwrap().unwrap().id(), 1);
        match bus.recv(Duration::ZERO) {
            Err(BusError::Io { source, .. }) => {
                assert!(source.to_string().starts_with("t.log:4:1:"), "{source}");
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(bus.recv(Duration::from_secs(2)).unwrap().unwrap().id(), 4);
        assert_eq!(bus.now(), Duration::from_secs(1));
    }

    #[test]
    fn recorder_tees_both_directions_with_bus_time() {
        let clock = ManualClock::new();
        let hub = MemHub::new(clock.clone());
        let tool = hub.endpoint("sim");
        let mut dev = hub.endpoint("dev");
        let mut rec =
            Recorder::with_origin(tool, LogWriter::new(Vec::new()), Duration::from_secs(1000));
        rec.send(&Frame::extended(0x0205_0081, &[1]).unwrap())
            .unwrap();
        clock.advance(Duration::from_millis(20));
        dev.send(&Frame::standard(0x7, &[2, 3]).unwrap()).unwrap();
        assert!(rec.recv(Duration::ZERO).unwrap().is_some());
        assert_eq!(rec.lines(), 2);
        let (_bus, out) = rec.finish().unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(
            text,
            "(0000001000.000000) sim 02050081#01 T\n(0000001000.020000) sim 007#0203 R\n"
        );
        // And it reads back.
        let back: Vec<_> = LogReader::new(text.as_bytes(), "x")
            .map(Result::unwrap)
            .collect();
        assert_eq!(back.len(), 2);
        assert_eq!(back[1].time, Duration::from_millis(1_000_020));
    }

    #[test]
    fn recorder_keeps_the_bus_working_when_the_log_fails() {
        struct Full;
        impl Write for Full {
            fn write(&mut self, _: &[u8]) -> io::Result<usize> {
                Err(io::Error::new(io::ErrorKind::StorageFull, "disk full"))
            }
            fn flush(&mut self) -> io::Result<()> {
                Ok(())
            }
        }
        let hub = MemHub::new(ManualClock::new());
        let mut other = hub.endpoint("other");
        let mut rec = Recorder::new(hub.endpoint("sim"), LogWriter::new(Full));
        rec.send(&Frame::standard(1, &[]).unwrap()).unwrap();
        rec.send(&Frame::standard(2, &[]).unwrap()).unwrap();
        assert_eq!(other.recv(Duration::ZERO).unwrap().unwrap().id(), 1);
        assert_eq!(other.recv(Duration::ZERO).unwrap().unwrap().id(), 2);
        assert_eq!(rec.error().unwrap().kind(), io::ErrorKind::StorageFull);
        let health = rec.health();
        assert_eq!(health.error().as_deref(), Some("disk full"));
        assert_eq!((health.recorded(), health.lost()), (0, 2));
        assert!(rec.finish().is_err());
    }

    #[test]
    fn a_recording_whose_last_buffer_does_not_fit_says_so_on_drop() {
        /// Takes `room` bytes, then the disk is full (what /dev/full does at once).
        struct Room(usize);
        impl Write for Room {
            fn write(&mut self, b: &[u8]) -> io::Result<usize> {
                if self.0 == 0 {
                    return Err(io::Error::new(io::ErrorKind::StorageFull, "disk full"));
                }
                let n = b.len().min(self.0);
                self.0 -= n;
                Ok(n)
            }
            fn flush(&mut self) -> io::Result<()> {
                Ok(())
            }
        }
        let hub = MemHub::new(ManualClock::new());
        let mut rec = Recorder::new(
            hub.endpoint("sim"),
            LogWriter::new(io::BufWriter::with_capacity(4096, Room(100))),
        );
        for i in 0..10 {
            rec.send(&Frame::standard(i, &[]).unwrap()).unwrap();
        }
        let health = rec.health();
        assert_eq!(health.error(), None, "still in the buffer");
        assert_eq!(health.recorded(), 10);
        drop(rec);
        assert_eq!(
            health.error().as_deref(),
            Some("disk full"),
            "the failed final flush is kept, not lost"
        );
    }

    #[test]
    fn sanitizes_bus_names_for_the_log() {
        assert_eq!(sanitize_iface("fault sim"), "fault_sim");
        assert_eq!(
            sanitize_iface("a-very-long-interface-name"),
            "a-very-long-int"
        );
        assert_eq!(sanitize_iface(""), "can");
    }
}
