//! How input enters the tool: numbers with documented ranges and named sources, files read with
//! bounds, and excerpts of offending text for messages.
//!
//! Every number a user gives — a flag, an environment variable, a key of a check plan, scenario
//! or profile, a word of a drive script — is checked against one [`Limit`] from [`limits`]: it
//! must be finite and inside the limit's range, and the same range applies whichever way the
//! value came in. Errors name the [`Source`] (`--flag`, `SWERVE_X`, `file:line:col`) and quote at
//! most a short [`excerpt`] of what was written. A float becomes a [`Duration`] only through
//! [`Limit::duration`] or [`secs`], never an unchecked conversion.
//!
//! [`file`] reads files with a size and line-length limit for their kind, refuses special files
//! (FIFOs, devices, directories), and checks write targets before an atomic replace.
//!
//! The bottom layer: depends on nothing else in the crate.

pub mod file;
pub mod limits;

use std::fmt;
use std::time::Duration;

/// The longest excerpt of user text an error quotes, in characters (an ellipsis marks the cut).
pub const EXCERPT_CHARS: usize = 60;

/// At most [`EXCERPT_CHARS`] characters of `text`, ending in `…` when cut.
#[must_use]
pub fn excerpt(text: &str) -> String {
    excerpt_n(text, EXCERPT_CHARS)
}

/// At most `n` characters of `text` (`n` ≥ 1), ending in `…` when cut.
#[must_use]
pub fn excerpt_n(text: &str, n: usize) -> String {
    let n = n.max(1);
    if text.char_indices().nth(n).is_none() {
        return text.to_string();
    }
    let cut = text
        .char_indices()
        .nth(n - 1)
        .map_or(text.len(), |(i, _)| i);
    format!("{}…", &text[..cut])
}

/// `message` with every quoted fragment — between backticks or double quotes, where messages
/// put what the user wrote — cut to an [`excerpt`]: a message may name a 4000-character key,
/// but never shows it whole.
#[must_use]
pub fn excerpt_quoted(message: &str) -> String {
    let mut out = String::with_capacity(message.len().min(1024));
    let mut rest = message;
    while let Some(open) = rest.find(['`', '"']) {
        let q = rest[open..].chars().next().unwrap_or('`');
        out.push_str(&rest[..=open]);
        let after = &rest[open + 1..];
        let Some(close) = after.find(q) else {
            out.push_str(&excerpt(after));
            return out;
        };
        out.push_str(&excerpt(&after[..close]));
        out.push(q);
        rest = &after[close + 1..];
    }
    out.push_str(rest);
    out
}

/// Where a value came from, for messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// A command-line flag, with its dashes: `--listen`.
    Flag(String),
    /// An environment variable: `SWERVE_IFACE`.
    Env(String),
    /// A place in a file: 1-based line and column (in characters).
    File {
        name: String,
        line: usize,
        col: usize,
    },
}

impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Flag(s) | Self::Env(s) => f.write_str(s),
            Self::File { name, line, col } => write!(f, "{name}:{line}:{col}"),
        }
    }
}

/// Line and column lookups for a text, in O(log n) each (a table of line starts built once), so
/// a parser that reports many positions stays linear in the size of its input.
#[derive(Debug, Clone)]
pub struct LineIndex<'a> {
    text: &'a str,
    starts: Vec<usize>,
}

impl<'a> LineIndex<'a> {
    #[must_use]
    pub fn new(text: &'a str) -> Self {
        let mut starts = vec![0];
        starts.extend(
            text.bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i + 1),
        );
        Self { text, starts }
    }

    /// 1-based line and column (in characters) of byte `offset` (clamped to the text).
    #[must_use]
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let mut offset = offset.min(self.text.len());
        while !self.text.is_char_boundary(offset) {
            offset -= 1;
        }
        let line = self.starts.partition_point(|&s| s <= offset);
        let start = self.starts[line - 1];
        (line, self.text[start..offset].chars().count() + 1)
    }

    /// The text indexed.
    #[must_use]
    pub fn text(&self) -> &'a str {
        self.text
    }

    /// Line `line` (1-based) without its newline; empty past the end.
    #[must_use]
    pub fn line_text(&self, line: usize) -> &'a str {
        let Some(&start) = self.starts.get(line.wrapping_sub(1)) else {
            return "";
        };
        let end = self
            .starts
            .get(line)
            .map_or(self.text.len(), |&next| next - 1);
        &self.text[start..end]
    }

    /// The [`Source`] of byte `offset` in the file called `name`.
    #[must_use]
    pub fn source(&self, name: &str, offset: usize) -> Source {
        let (line, col) = self.line_col(offset);
        Source::File {
            name: name.to_string(),
            line,
            col,
        }
    }
}

/// A documented range for one kind of number, shared by every way it can be given.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(clippy::struct_excessive_bools)] // open/closed ends and two refusals: plain facts of a range
pub struct Limit {
    /// What the number is, for messages and the README table.
    pub what: &'static str,
    pub min: f64,
    pub max: f64,
    /// `min` itself is refused.
    pub min_open: bool,
    /// `max` itself is refused.
    pub max_open: bool,
    /// Shown after the range: `s`, `°`, `Hz` (empty for a plain number).
    pub unit: &'static str,
    /// Only whole numbers.
    pub integer: bool,
    /// Zero is refused even though it is inside the range (a drift of 0 is no fault).
    pub nonzero: bool,
    /// Where it can be given: flags, environment variables and file keys.
    pub inputs: &'static [&'static str],
}

impl Limit {
    /// A closed range `[min, max]`.
    #[must_use]
    pub const fn closed(what: &'static str, min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            what,
            min,
            max,
            min_open: false,
            max_open: false,
            unit,
            integer: false,
            nonzero: false,
            inputs: &[],
        }
    }

    /// `(min, max]`: the lower end refused (a time that must be positive).
    #[must_use]
    pub const fn above(what: &'static str, min: f64, max: f64, unit: &'static str) -> Self {
        Self {
            min_open: true,
            ..Self::closed(what, min, max, unit)
        }
    }

    /// Whole numbers in `[min, max]`.
    #[must_use]
    pub const fn count(what: &'static str, min: u64, max: u64, unit: &'static str) -> Self {
        Self {
            integer: true,
            ..Self::closed(what, min as f64, max as f64, unit)
        }
    }

    #[must_use]
    pub const fn open_max(self) -> Self {
        Self {
            max_open: true,
            ..self
        }
    }

    #[must_use]
    pub const fn not_zero(self) -> Self {
        Self {
            nonzero: true,
            ..self
        }
    }

    #[must_use]
    pub const fn given_as(self, inputs: &'static [&'static str]) -> Self {
        Self { inputs, ..self }
    }

    /// The range as written in messages and the README: `(0, 600] s`, `1–100000`.
    #[must_use]
    pub fn range_text(&self) -> String {
        let unit = match self.unit {
            "" => String::new(),
            u @ ("°" | "°/s") => u.to_string(),
            u => format!(" {u}"),
        };
        let nz = if self.nonzero { ", not 0" } else { "" };
        if self.integer || (!self.min_open && !self.max_open && self.min >= 0.0) {
            return format!("{}–{}{unit}{nz}", self.min, self.max);
        }
        format!(
            "{}{}, {}{}{unit}{nz}",
            if self.min_open { '(' } else { '[' },
            self.min,
            self.max,
            if self.max_open { ')' } else { ']' },
        )
    }

    /// Whether `v` is allowed.
    #[must_use]
    pub fn contains(&self, v: f64) -> bool {
        v.is_finite()
            && (if self.min_open {
                v > self.min
            } else {
                v >= self.min
            })
            && (if self.max_open {
                v < self.max
            } else {
                v <= self.max
            })
            && !(self.integer && v.fract() != 0.0)
            && !(self.nonzero && v == 0.0)
    }

    /// `v` if allowed, else a message (without the source) saying what is.
    pub fn check(&self, v: f64) -> Result<f64, String> {
        self.check_shown(v, &show(v))
    }

    fn check_shown(&self, v: f64, shown: &str) -> Result<f64, String> {
        if self.contains(v) {
            return Ok(v);
        }
        if !v.is_finite() {
            return Err(format!(
                "{shown} is not a finite number: {} is {}",
                self.what,
                self.range_text()
            ));
        }
        if self.min_open && v <= self.min {
            return Err(format!(
                "{shown} must be greater than {}: {} is {}",
                self.min,
                self.what,
                self.range_text()
            ));
        }
        Err(format!(
            "{shown} is out of range: {} is {}",
            self.what,
            self.range_text()
        ))
    }

    /// Parses `text` as a number in range (a message quoting at most an excerpt otherwise).
    pub fn parse(&self, text: &str) -> Result<f64, String> {
        let t = text.trim();
        let v = if self.integer {
            t.parse::<i128>().ok().map(|v| v as f64)
        } else {
            t.parse::<f64>().ok()
        };
        match v {
            Some(v) => self.check_shown(v, &format!("`{}`", excerpt(t))),
            None => Err(format!(
                "`{}` is not {}: {} is {}",
                excerpt(t),
                if self.integer {
                    "a whole number"
                } else {
                    "a number"
                },
                self.what,
                self.range_text()
            )),
        }
    }

    /// Parses a whole number in range.
    pub fn parse_count(&self, text: &str) -> Result<u64, String> {
        debug_assert!(self.integer && self.min >= 0.0);
        self.parse(text).map(|v| v as u64)
    }

    /// Checks a whole number (from a TOML integer) is in range.
    pub fn check_int(&self, v: i64) -> Result<u64, String> {
        if v < 0 || !self.contains(v as f64) {
            return Err(format!(
                "{v} is out of range: {} is {}",
                self.what,
                self.range_text()
            ));
        }
        Ok(v as u64)
    }

    /// A number of seconds in range, as a [`Duration`].
    pub fn duration(&self, v: f64) -> Result<Duration, String> {
        self.check(v).and_then(secs)
    }

    /// `check`, with the source named: `--listen: nan is not a finite number: …`.
    pub fn check_at(&self, v: f64, at: &Source) -> Result<f64, String> {
        self.check(v).map_err(|m| format!("{at}: {m}"))
    }
}

/// A number as messages show it: short (`1e300`, not 301 digits).
#[must_use]
pub fn show(v: f64) -> String {
    if v.is_finite() && v != 0.0 && !(1e-4..1e9).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Seconds as a [`Duration`], refusing what no duration can be (negative, NaN, too large).
pub fn secs(v: f64) -> Result<Duration, String> {
    Duration::try_from_secs_f64(v)
        .map_err(|_| format!("{} is not a number of seconds a timer can hold", show(v)))
}

/// A clap value parser for a flag with this limit: `value_parser = input::flag(&limits::X)`.
/// clap names the flag in its error; the message says the range.
pub fn flag(limit: &'static Limit) -> impl Fn(&str) -> Result<f64, String> + Clone + Send + Sync {
    move |s: &str| limit.parse(s)
}

/// A clap value parser for a whole-number flag with this limit.
pub fn flag_usize(
    limit: &'static Limit,
) -> impl Fn(&str) -> Result<usize, String> + Clone + Send + Sync {
    move |s: &str| limit.parse_count(s).map(|v| v as usize)
}

/// A clap value parser for a small whole-number flag with this limit (its range fits a `u8`).
pub fn flag_u8(limit: &'static Limit) -> impl Fn(&str) -> Result<u8, String> + Clone + Send + Sync {
    move |s: &str| {
        limit
            .parse_count(s)
            .and_then(|v| u8::try_from(v).map_err(|_| format!("{v} is too large")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn excerpts_are_short_and_marked() {
        assert_eq!(excerpt("short"), "short");
        let long = "9".repeat(301);
        let e = excerpt(&long);
        assert_eq!(e.chars().count(), EXCERPT_CHARS);
        assert!(e.ends_with('…'));
        assert_eq!(excerpt(&"é".repeat(60)), "é".repeat(60));
        assert_eq!(excerpt_n("αβγδ", 2), "α…");
    }

    #[test]
    fn quoted_fragments_are_excerpted() {
        let long = "k".repeat(1000);
        let m = excerpt_quoted(&format!(
            "unknown key `{long}` in \"{long}\" (did you mean `kp`?)"
        ));
        assert!(m.len() < 200, "{m}");
        assert!(m.ends_with("(did you mean `kp`?)"), "{m}");
        assert_eq!(excerpt_quoted("a `b` c"), "a `b` c");
        assert!(excerpt_quoted(&format!("open `{long}")).len() < 100);
    }

    #[test]
    fn line_index_matches_a_linear_count() {
        let text = "ab\ncdé\n\nx";
        let idx = LineIndex::new(text);
        for off in 0..=text.len() {
            if !text.is_char_boundary(off) {
                continue;
            }
            let before = &text[..off];
            let line = before.matches('\n').count() + 1;
            let col = before.rsplit('\n').next().unwrap().chars().count() + 1;
            assert_eq!(idx.line_col(off), (line, col), "offset {off}");
        }
        assert_eq!(idx.line_col(10_000), (4, 2));
    }

    #[test]
    fn limits_refuse_nan_inf_and_out_of_range() {
        let l = Limit::above("a time", 0.0, 10.0, "s");
        assert!(
            l.check(f64::NAN)
                .unwrap_err()
                .contains("not a finite number")
        );
        assert!(l.check(f64::INFINITY).is_err());
        assert!(l.check(0.0).is_err());
        assert_eq!(l.check(10.0), Ok(10.0));
        assert!(l.parse("1e300").unwrap_err().contains("(0, 10] s"));
        let m = l.parse(&"7".repeat(500)).unwrap_err();
        assert!(m.len() < 150, "{m}");
        let c = Limit::count("samples", 1, 100, "");
        assert_eq!(c.parse_count("5"), Ok(5));
        assert!(c.parse_count("5.5").is_err());
        assert!(c.parse_count("-1").is_err());
        assert!(c.check_int(-3).is_err());
        assert_eq!(l.range_text(), "(0, 10] s");
        assert_eq!(c.range_text(), "1–100");
    }

    #[test]
    fn durations_are_checked() {
        assert!(secs(1e300).is_err());
        assert!(secs(-1.0).is_err());
        assert!(secs(f64::NAN).is_err());
        assert_eq!(secs(1.5), Ok(Duration::from_millis(1500)));
    }
}
