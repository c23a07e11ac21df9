//! Recording a serial link: every chunk read or written, one line each, so a session can be
//! decoded later (`swerve gyro --replay FILE`, or any script).
//!
//! The format (one line per chunk, `#` lines are comments):
//!
//! ```text
//! # swerve serial log 1: (unix seconds.micros) rx|tx HEX
//! (1699999999.123456) tx 21537064333943350D0A
//! (1699999999.131002) rx 2123407000...
//! ```
//!
//! `rx` is what the device sent, `tx` what the tool sent; the bytes are uppercase hex, in the
//! order they crossed the port (a chunk is whatever one read returned: packets can be split
//! across lines, exactly as they arrived). Timestamps are wall-clock time since the Unix epoch,
//! as in the candump log `--record` writes beside it.

use std::io::Write;
use std::sync::Arc;
use std::time::Duration;

use super::{Link, SerialError};

/// Which way a chunk went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// From the device to the tool.
    Rx,
    /// From the tool to the device.
    Tx,
}

/// One parsed line of a serial log.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordLine {
    /// Wall-clock time since the Unix epoch.
    pub time: Duration,
    pub direction: Direction,
    pub bytes: Vec<u8>,
}

/// The first line of every log.
pub const HEADER: &str = "# swerve serial log 1: (unix seconds.micros) rx|tx HEX";

/// Parses one line; `Ok(None)` for comments and blank lines. Errors name the column.
pub fn parse_record_line(line: &str) -> Result<Option<RecordLine>, String> {
    let t = line.trim_end();
    if t.is_empty() || t.starts_with('#') {
        return Ok(None);
    }
    let close = t
        .find(") ")
        .filter(|_| t.starts_with('('))
        .ok_or("column 1: expected `(seconds.micros) rx|tx HEX`")?;
    let ts = &t[1..close];
    let (s, us) = ts
        .split_once('.')
        .ok_or("column 2: the timestamp is `seconds.micros`")?;
    let secs: u64 = s
        .parse()
        .map_err(|_| "column 2: timestamp seconds are decimal digits")?;
    let micros: u32 = us
        .parse()
        .ok()
        .filter(|_| us.len() == 6)
        .ok_or("column 2: the timestamp has 6 decimal places")?;
    let rest = &t[close + 2..];
    let (dir, hex) = rest.split_once(' ').unwrap_or((rest, ""));
    let direction = match dir {
        "rx" => Direction::Rx,
        "tx" => Direction::Tx,
        _ => return Err(format!("column {}: expected `rx` or `tx`", close + 3)),
    };
    let hex_col = close + 3 + dir.len() + 1;
    if hex.len() % 2 != 0 || hex.is_empty() {
        return Err(format!(
            "column {hex_col}: expected an even number of hex digits"
        ));
    }
    let bytes = (0..hex.len())
        .step_by(2)
        .map(|i| {
            u8::from_str_radix(&hex[i..i + 2], 16)
                .map_err(|_| format!("column {}: `{}` is not hex", hex_col + i, &hex[i..i + 2]))
        })
        .collect::<Result<Vec<u8>, String>>()?;
    Ok(Some(RecordLine {
        time: Duration::new(secs, micros * 1000),
        direction,
        bytes,
    }))
}

/// A clock for timestamps: time since some origin, on the tool's clock.
pub type TimeSource = Arc<dyn Fn() -> Duration + Send + Sync>;

/// A [`Link`] that writes every chunk it moves to a log (see the [module docs](self)).
/// Recording never changes what the link does: after a write error it stops recording and keeps
/// the error for [`Recorded::error`].
pub struct Recorded<L: Link, W: Write + Send> {
    inner: L,
    out: W,
    origin: Duration,
    t0: Duration,
    clock: TimeSource,
    error: Option<String>,
}

impl<L: Link, W: Write + Send> std::fmt::Debug for Recorded<L, W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorded")
            .field("link", &self.inner.name())
            .finish_non_exhaustive()
    }
}

impl<L: Link, W: Write + Send> Recorded<L, W> {
    /// Records `inner` into `out`; `origin` is the wall-clock time (since the Unix epoch) of the
    /// clock's present moment.
    pub fn new(inner: L, mut out: W, clock: TimeSource, origin: Duration) -> Self {
        let error = writeln!(out, "{HEADER}").err().map(|e| e.to_string());
        let t0 = clock();
        Self {
            inner,
            out,
            origin,
            t0,
            clock,
            error,
        }
    }

    /// The first write error, if recording stopped because of one.
    #[must_use]
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }

    fn log(&mut self, d: Direction, bytes: &[u8]) {
        if self.error.is_some() || bytes.is_empty() {
            return;
        }
        let t = self.origin + (self.clock)().saturating_sub(self.t0);
        let mut line = format!(
            "({}.{:06}) {} ",
            t.as_secs(),
            t.subsec_micros(),
            match d {
                Direction::Rx => "rx",
                Direction::Tx => "tx",
            }
        );
        for b in bytes {
            use std::fmt::Write as _;
            let _ = write!(line, "{b:02X}");
        }
        line.push('\n');
        if let Err(e) = self
            .out
            .write_all(line.as_bytes())
            .and_then(|()| self.out.flush())
        {
            self.error = Some(e.to_string());
        }
    }
}

impl<L: Link, W: Write + Send> Link for Recorded<L, W> {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn write_all(&mut self, bytes: &[u8]) -> Result<(), SerialError> {
        self.inner.write_all(bytes)?;
        self.log(Direction::Tx, bytes);
        Ok(())
    }

    fn read_into(&mut self, out: &mut Vec<u8>, wait: Duration) -> Result<usize, SerialError> {
        let start = out.len();
        let n = self.inner.read_into(out, wait)?;
        let chunk = out[start..].to_vec();
        self.log(Direction::Rx, &chunk);
        Ok(n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A link that returns canned chunks.
    struct Canned(Vec<Vec<u8>>, Vec<u8>);

    impl Link for Canned {
        fn name(&self) -> &'static str {
            "canned"
        }
        fn write_all(&mut self, bytes: &[u8]) -> Result<(), SerialError> {
            self.1.extend_from_slice(bytes);
            Ok(())
        }
        fn read_into(&mut self, out: &mut Vec<u8>, _: Duration) -> Result<usize, SerialError> {
            if self.0.is_empty() {
                return Ok(0);
            }
            let c = self.0.remove(0);
            out.extend_from_slice(&c);
            Ok(c.len())
        }
    }

    #[test]
    fn every_chunk_is_a_line_that_parses_back() {
        let t = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let clock: TimeSource = {
            let t = Arc::clone(&t);
            Arc::new(move || Duration::from_micros(t.load(std::sync::atomic::Ordering::SeqCst)))
        };
        let mut log = Vec::new();
        {
            let link = Canned(vec![b"!#\x0d\n".to_vec(), Vec::new()], Vec::new());
            let mut r = Recorded::new(link, &mut log, clock, Duration::new(1_700_000_000, 0));
            r.write_all(b"!Sp3249\r\n").unwrap();
            t.store(1_500, std::sync::atomic::Ordering::SeqCst);
            let mut buf = Vec::new();
            r.read_into(&mut buf, Duration::ZERO).unwrap();
            r.read_into(&mut buf, Duration::ZERO).unwrap();
            assert_eq!(buf, b"!#\r\n");
        }
        let text = String::from_utf8(log).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 3, "{text}");
        assert_eq!(lines[0], HEADER);
        assert_eq!(lines[1], "(1700000000.000000) tx 215370333234390D0A");
        let rx = parse_record_line(lines[2]).unwrap().unwrap();
        assert_eq!(rx.direction, Direction::Rx);
        assert_eq!(rx.bytes, b"!#\r\n");
        assert_eq!(rx.time, Duration::new(1_700_000_000, 1_500_000));
        assert_eq!(parse_record_line("# note").unwrap(), None);
        assert!(
            parse_record_line("(1.000000) up 21")
                .unwrap_err()
                .contains("rx")
        );
        assert!(
            parse_record_line("(1.000000) rx 2")
                .unwrap_err()
                .contains("even")
        );
        assert!(
            parse_record_line("(1.0) rx 21")
                .unwrap_err()
                .contains("6 decimal")
        );
    }
}
