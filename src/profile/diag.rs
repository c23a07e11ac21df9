//! Diagnostics for profile files, rendered the way rustc renders its own: a headline, the
//! `file:line:col` location, the offending line and a caret under the offending bytes.
//!
//! Spans are byte ranges into the file's text (as `toml_edit` reports them); they are turned into
//! 1-based lines and 1-based columns counted in characters, so a name with `é` in it still puts the
//! caret under the right character.

use std::fmt::{self, Write as _};
use std::ops::Range;

use serde::Serialize;

use crate::input::LineIndex;

/// How serious a diagnostic is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// The profile cannot be used.
    Error,
    /// The profile can be used, but something looks wrong (offset exactly 0, never calibrated).
    Warning,
}

/// A secondary location attached to a diagnostic ("first used here").
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Note {
    pub message: String,
    pub span: Option<Range<usize>>,
}

/// One problem found in a profile.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Diagnostic {
    pub severity: Severity,
    /// The headline: what is wrong, naming the key path.
    pub message: String,
    /// The dotted key path the problem is about (`modules."MK4-03".offset_rotations`), if any.
    pub path: Option<String>,
    /// Byte range of the offending text; `None` when the problem is about the file as a whole.
    pub span: Option<Range<usize>>,
    /// Text printed after the caret (what was expected, a did-you-mean).
    pub label: Option<String>,
    /// Further locations.
    pub notes: Vec<Note>,
}

impl Diagnostic {
    #[must_use]
    pub fn error(message: impl Into<String>, span: Option<Range<usize>>) -> Self {
        Self {
            severity: Severity::Error,
            // What the user wrote is quoted in messages; a long key or value is cut.
            message: crate::input::excerpt_quoted(&message.into()),
            path: None,
            span,
            label: None,
            notes: Vec::new(),
        }
    }

    #[must_use]
    pub fn warning(message: impl Into<String>, span: Option<Range<usize>>) -> Self {
        Self {
            severity: Severity::Warning,
            ..Self::error(message, span)
        }
    }

    #[must_use]
    pub fn with_label(mut self, label: impl Into<String>) -> Self {
        self.label = Some(crate::input::excerpt_quoted(&label.into()));
        self
    }

    #[must_use]
    pub fn with_path(mut self, path: impl Into<String>) -> Self {
        self.path = Some(path.into());
        self
    }

    #[must_use]
    pub fn with_note(mut self, message: impl Into<String>, span: Option<Range<usize>>) -> Self {
        self.notes.push(Note {
            message: crate::input::excerpt_quoted(&message.into()),
            span,
        });
        self
    }

    /// Renders this diagnostic rustc-style against the file's text.
    #[must_use]
    pub fn render(&self, origin: &str, text: &str) -> String {
        self.render_in(origin, &LineIndex::new(text))
    }

    /// [`Diagnostic::render`] with the text's line table built once (a report renders many).
    fn render_in(&self, origin: &str, text: &LineIndex<'_>) -> String {
        let mut out = String::new();
        let head = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        let _ = writeln!(out, "{head}: {}", self.message);
        render_snippet(
            &mut out,
            origin,
            text,
            self.span.as_ref(),
            self.label.as_deref(),
        );
        for note in &self.notes {
            match &note.span {
                Some(span) => {
                    let _ = writeln!(out, "note: {}", note.message);
                    render_snippet(&mut out, origin, text, Some(span), None);
                }
                None => {
                    let _ = writeln!(out, "  = note: {}", note.message);
                }
            }
        }
        out
    }

    /// The machine-readable form used by `--json` output.
    #[must_use]
    pub fn to_json(&self, origin: &str, text: &str) -> DiagnosticJson {
        self.to_json_in(origin, &LineIndex::new(text))
    }

    fn to_json_in(&self, origin: &str, text: &LineIndex<'_>) -> DiagnosticJson {
        let loc = self.span.as_ref().map(|s| {
            let (line, column) = text.line_col(s.start);
            Location { line, column }
        });
        DiagnosticJson {
            severity: self.severity,
            message: self.message.clone(),
            path: self.path.clone(),
            file: origin.to_string(),
            line: loc.map(|l| l.line),
            column: loc.map(|l| l.column),
            label: self.label.clone(),
            notes: self.notes.iter().map(|n| n.message.clone()).collect(),
            rendered: self.render_in(origin, text),
        }
    }
}

/// The JSON shape of a diagnostic (`swerve profile check --json`).
#[derive(Debug, Clone, Serialize)]
pub struct DiagnosticJson {
    pub severity: Severity,
    pub message: String,
    pub path: Option<String>,
    pub file: String,
    pub line: Option<usize>,
    pub column: Option<usize>,
    pub label: Option<String>,
    pub notes: Vec<String>,
    pub rendered: String,
}

/// A 1-based line and 1-based column (in characters).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Location {
    pub line: usize,
    pub column: usize,
}

impl Location {
    /// Location of byte offset `at` in `text` (clamped to the text; a mid-character offset is
    /// moved back to the character's start).
    #[must_use]
    pub fn of(text: &str, at: usize) -> Self {
        let mut at = at.min(text.len());
        while !text.is_char_boundary(at) {
            at -= 1;
        }
        let before = &text[..at];
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        Self {
            line: before.matches('\n').count() + 1,
            column: text[line_start..at].chars().count() + 1,
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.column)
    }
}

/// The widest source line a snippet shows, in characters: a longer line is cut to a window
/// around the caret, marked `…` (a 4000-character line is never echoed whole).
const SNIPPET_CHARS: usize = 100;

fn render_snippet(
    out: &mut String,
    origin: &str,
    index: &LineIndex<'_>,
    span: Option<&Range<usize>>,
    label: Option<&str>,
) {
    let text = index.text();
    let Some(span) = span else {
        let _ = writeln!(out, " --> {origin}");
        if let Some(label) = label {
            let _ = writeln!(out, "  = {label}");
        }
        return;
    };
    let (line, column) = index.line_col(span.start);
    let loc = Location { line, column };
    let full_line = index.line_text(line);
    let full_line = full_line.strip_suffix('\r').unwrap_or(full_line);
    // A window of the line around the caret when the line is long.
    let chars = full_line.chars().count();
    let (line_text, loc_col) = if chars > SNIPPET_CHARS {
        let from = (loc.column - 1).saturating_sub(SNIPPET_CHARS / 3);
        let shown: String = full_line.chars().skip(from).take(SNIPPET_CHARS).collect();
        let lead = if from > 0 { "…" } else { "" };
        let tail = if from + SNIPPET_CHARS < chars {
            "…"
        } else {
            ""
        };
        (
            format!("{lead}{shown}{tail}"),
            loc.column - from + usize::from(from > 0),
        )
    } else {
        (full_line.to_string(), loc.column)
    };
    let line_text = line_text.as_str();
    let gutter = loc.line.to_string().len();
    let pad = " ".repeat(gutter);
    let _ = writeln!(out, "{pad}--> {origin}:{loc}");
    let _ = writeln!(out, "{pad} |");
    let _ = writeln!(out, "{} | {line_text}", loc.line);
    // Caret line: keep tabs so the caret lines up under tab-indented text.
    let prefix: String = line_text
        .chars()
        .take(loc_col - 1)
        .map(|c| if c == '\t' { '\t' } else { ' ' })
        .collect();
    let remaining = line_text.chars().count().saturating_sub(loc_col - 1);
    let mut start = span.start.min(text.len());
    while !text.is_char_boundary(start) {
        start -= 1;
    }
    let mut end = span.end.clamp(start, text.len());
    while !text.is_char_boundary(end) {
        end += 1;
    }
    let width = text[start..end].chars().take_while(|&c| c != '\n').count();
    let width = width.min(remaining).max(1);
    let carets = "^".repeat(width);
    match label {
        Some(label) => {
            let _ = writeln!(out, "{pad} | {prefix}{carets} {label}");
        }
        None => {
            let _ = writeln!(out, "{pad} | {prefix}{carets}");
        }
    }
}

/// Every problem found in one profile file, errors and warnings, in file order.
#[derive(Debug, Clone)]
pub struct Report {
    /// How the file is named in messages (the path as the user gave it).
    pub origin: String,
    /// The file's text, to render snippets from.
    pub text: String,
    pub diagnostics: Vec<Diagnostic>,
}

impl Report {
    pub fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.diagnostics
            .iter()
            .filter(|d| d.severity == Severity::Error)
    }

    pub fn warnings(&self) -> impl Iterator<Item = &Diagnostic> {
        self.diagnostics
            .iter()
            .filter(|d| d.severity == Severity::Warning)
    }

    #[must_use]
    pub fn has_errors(&self) -> bool {
        self.errors().next().is_some()
    }

    /// All diagnostics rendered, separated by blank lines, ending with a summary line when there
    /// are errors.
    #[must_use]
    pub fn render(&self) -> String {
        let mut out = String::new();
        let index = LineIndex::new(&self.text);
        for d in &self.diagnostics {
            out.push_str(&d.render_in(&self.origin, &index));
            out.push('\n');
        }
        let errors = self.errors().count();
        if errors > 0 {
            let _ = writeln!(
                out,
                "error: {} is not a usable profile: {errors} error{}",
                self.origin,
                if errors == 1 { "" } else { "s" }
            );
        }
        out
    }

    #[must_use]
    pub fn to_json(&self) -> Vec<DiagnosticJson> {
        let index = LineIndex::new(&self.text);
        self.diagnostics
            .iter()
            .map(|d| d.to_json_in(&self.origin, &index))
            .collect()
    }
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.render())
    }
}

impl std::error::Error for Report {}

/// Levenshtein distance, for did-you-mean suggestions.
#[must_use]
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, &cb) in b.iter().enumerate() {
            let cost = usize::from(ca != cb);
            cur[j + 1] = (prev[j] + cost).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The closest candidate to `word`, if it is close enough to be a plausible typo.
#[must_use]
pub fn did_you_mean<'a>(word: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let word_l = word.to_lowercase();
    candidates
        .iter()
        .map(|c| (edit_distance(&word_l, &c.to_lowercase()), *c))
        .filter(|(d, c)| {
            let n = word_l.chars().count().max(c.chars().count());
            (*d <= (n / 3).max(1) && *d < n)
                || (word_l.len() >= 3 && c.to_lowercase().starts_with(&word_l))
        })
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn location_counts_characters_not_bytes() {
        let text = "a = 1\nné = 2\n";
        let at = text.find('=').unwrap();
        assert_eq!(Location::of(text, at), Location { line: 1, column: 3 });
        let at = text.rfind('=').unwrap();
        assert_eq!(Location::of(text, at), Location { line: 2, column: 4 });
    }

    #[test]
    fn a_long_line_is_shown_as_a_window_around_the_caret() {
        let text = format!(
            "a = 1\nx = \"{}BAD{}\"\n",
            "y".repeat(3000),
            "z".repeat(3000)
        );
        let at = text.find("BAD").unwrap();
        let d = Diagnostic::error("bad", Some(at..at + 3));
        let r = d.render("p.toml", &text);
        assert!(r.len() < 600, "{} bytes: {r}", r.len());
        assert!(r.contains("p.toml:2:3006"), "{r}");
        let lines: Vec<&str> = r.lines().collect();
        let src = lines.iter().find(|l| l.contains("BAD")).unwrap();
        let caret = lines.iter().find(|l| l.contains("^^^")).unwrap();
        // The carets sit under BAD.
        let col = |l: &str, pat: &str| l[..l.find(pat).unwrap()].chars().count();
        assert_eq!(col(src, "BAD"), col(caret, "^^^"), "{r}");
        assert!(src.contains('…'));
    }

    #[test]
    fn renders_rustc_style() {
        let text = "x = 1\nofset_rotations = 0.5\n";
        let start = text.find("ofset").unwrap();
        let d = Diagnostic::error("unknown key `ofset_rotations`", Some(start..start + 15))
            .with_label("did you mean `offset_rotations`?");
        assert_eq!(
            d.render("p.toml", text),
            "error: unknown key `ofset_rotations`\n --> p.toml:2:1\n  |\n2 | ofset_rotations = 0.5\n  | ^^^^^^^^^^^^^^^ did you mean `offset_rotations`?\n"
        );
    }

    #[test]
    fn suggestions() {
        assert_eq!(
            did_you_mean("ofset_rotations", &["offset_rotations", "notes"]),
            Some("offset_rotations")
        );
        assert_eq!(
            did_you_mean("wheelbase", &["wheelbase_m", "name"]),
            Some("wheelbase_m")
        );
        assert_eq!(did_you_mean("banana", &["wheelbase_m", "name"]), None);
    }
}
