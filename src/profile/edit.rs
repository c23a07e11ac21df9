//! Editing a profile on disk without losing anything.
//!
//! * Edits go through `toml_edit::DocumentMut`, so comments, blank lines, key order and number
//!   formatting of everything not edited survive byte for byte. Replacing a value carries the
//!   old value's decor (its spacing and trailing `# comment`) over to the new one (RUST.md §3.1:
//!   a bare assignment would drop the comment).
//! * The edited text is validated with the same checks as `swerve profile check` before it is
//!   written; an edit can never leave an unusable profile behind.
//! * Writes are atomic (RELIABILITY.md §3.1): a temp file in the same directory, `fsync`, the
//!   previous file copied to `PATH.bak`, `rename` over the original, `fsync` of the directory.
//!   A crash at any point leaves either the old file or the new one, never half of either.
//! * The file is re-read just before the rename; if it no longer matches what was read when the
//!   editor was opened (someone saved it in an editor meanwhile), nothing is written.
//! * Two `swerve` processes saving at once are serialised with an advisory lock on the file, so
//!   the second one sees the first one's change and refuses.
//! * Calibration history is only ever appended to.

use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};

use toml_edit::{Array, ArrayOfTables, Datetime, DocumentMut, InlineTable, Item, TableLike, Value};

use super::diag::{Report, did_you_mean};
use super::model::Profile;
use super::parse::check_text;

/// Why an edit was refused or failed. Nothing was written when any of these is returned.
#[derive(Debug, thiserror::Error)]
pub enum EditError {
    #[error("{action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: io::Error,
    },
    /// The profile as read from disk is not valid; fix it before editing.
    #[error("{0}")]
    Invalid(Report),
    #[error("no corner `{corner}` in the profile{}", suggest(.suggestion.as_deref(), .known))]
    UnknownCorner {
        corner: String,
        suggestion: Option<String>,
        known: Vec<String>,
    },
    #[error("no module \"{module}\" in the module library{}", suggest(.suggestion.as_deref(), .known))]
    UnknownModule {
        module: String,
        suggestion: Option<String>,
        known: Vec<String>,
    },
    #[error(
        "module \"{module}\" is already installed at corner `{corner}`; swap another module in there first"
    )]
    AlreadyInstalled { module: String, corner: String },
    #[error(
        "module \"{module}\" has never been calibrated, so the wheel's forward direction is unknown. \
         A spare is calibrated where it is installed: install it anyway with `swerve profile swap \
         {corner} {module_word} --force`, then, with its wheel facing forward, `swerve offsets \
         --corner {corner} --write`"
    )]
    Uncalibrated {
        module: String,
        corner: String,
        /// The serial as it can be pasted into a shell.
        module_word: String,
    },
    #[error("no `{path}` in the profile to set")]
    UnknownKey { path: String },
    #[error("offset {0} is not a finite number of rotations")]
    BadOffset(f64),
    #[error("spread {0}° is not a finite, non-negative number of degrees")]
    BadSpread(f64),
    #[error("timestamp {0} needs a date, a time and a UTC offset")]
    BadTimestamp(String),
    #[error("the profile has no [{0}] section to record gains in")]
    NoSection(String),
    /// The file on disk changed after it was read.
    #[error(
        "{} changed on disk since it was read (edited elsewhere?); nothing was written. \
         Run the command again to apply it to the new contents",
        .path.display()
    )]
    ChangedOnDisk { path: PathBuf },
    /// The edit would have produced an invalid profile (a bug, or an unusual hand-written layout).
    #[error("refusing to write: the edited profile would not be valid:\n{0}")]
    ResultInvalid(Report),
    /// The target is not something an atomic write may replace (a directory, FIFO, device), or
    /// its directory is missing; or the file could not be read within its limits.
    #[error("{0}")]
    Refused(String),
}

fn suggest(suggestion: Option<&str>, known: &[String]) -> String {
    match suggestion {
        Some(s) => format!("; did you mean `{s}`?"),
        None if known.is_empty() => String::new(),
        None => format!(" (known: {})", known.join(", ")),
    }
}

/// A fault-injection point for tests: called after the temp file is written and synced, before
/// the on-disk check and the rename. Returning an error aborts the write.
pub type BeforeRenameHook = Box<dyn FnMut(&Path) -> io::Result<()> + Send>;

/// One change made by an editor, for printing ("changed keys").
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Change {
    /// Dotted key path.
    pub path: String,
    /// The old value as TOML text (`None` when the key was added).
    pub old: Option<String>,
    /// The new value as TOML text.
    pub new: String,
}

impl fmt::Display for Change {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.old {
            Some(old) => write!(f, "{}: {old} -> {}", self.path, self.new),
            None => write!(f, "{}: added {}", self.path, self.new),
        }
    }
}

/// What [`ProfileEditor::swap`] did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Swapped {
    pub corner: String,
    /// The module that was there (now a spare in the library).
    pub previous: String,
    pub module: String,
    /// The installed module's stored offset, if it has one.
    pub offset_rotations: Option<f64>,
}

/// What [`ProfileEditor::record_offset`] did.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RecordedOffset {
    pub corner: String,
    pub module: String,
    pub previous_rotations: Option<f64>,
    /// The value written, normalised to [0, 1) and rounded to 1e-6 rotation (0.0004°).
    pub offset_rotations: f64,
}

/// An open profile being edited. Edits accumulate in memory; [`ProfileEditor::save`] writes them.
pub struct ProfileEditor {
    path: PathBuf,
    /// What was on disk when opened (or last saved).
    original: String,
    doc: DocumentMut,
    /// The file began with a UTF-8 byte-order mark: written back with one.
    bom: bool,
    /// The file's lines end in CRLF: written back that way.
    crlf: bool,
    changes: Vec<Change>,
    before_rename: Option<BeforeRenameHook>,
}

impl fmt::Debug for ProfileEditor {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ProfileEditor")
            .field("path", &self.path)
            .field("changes", &self.changes)
            .finish_non_exhaustive()
    }
}

static TEMP_COUNTER: AtomicU32 = AtomicU32::new(0);

impl ProfileEditor {
    /// Opens the profile at `path` for editing. The file must be a valid profile.
    pub fn open(path: &Path) -> Result<Self, EditError> {
        let original = crate::input::file::read_text(path, &crate::input::file::PROFILE).map_err(
            |e| match e.io {
                Some(source) => EditError::Io {
                    action: "cannot read",
                    path: path.to_path_buf(),
                    source,
                },
                None => EditError::Refused(e.message),
            },
        )?;
        let bom = original.starts_with('\u{feff}');
        let body = original.strip_prefix('\u{feff}').unwrap_or(&original);
        let crlf = body.contains("\r\n");
        let (_, report) = check_text(body, &path.display().to_string());
        if report.has_errors() {
            return Err(EditError::Invalid(report));
        }
        let doc: DocumentMut = body.parse().map_err(|_| EditError::Invalid(report))?;
        Ok(Self {
            path: path.to_path_buf(),
            original,
            doc,
            bom,
            crlf,
            changes: Vec::new(),
            before_rename: None,
        })
    }

    /// The path being edited, as given.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Changes made since opening (or since the last save).
    #[must_use]
    pub fn changes(&self) -> &[Change] {
        &self.changes
    }

    /// The edited text, as it would be written: with the file's line endings (CRLF stays CRLF,
    /// new lines included) and its byte-order mark, if it had one.
    #[must_use]
    pub fn text(&self) -> String {
        let mut text = self.doc.to_string();
        if self.crlf {
            text = text.replace("\r\n", "\n").replace('\n', "\r\n");
        }
        if self.bom {
            text.insert(0, '\u{feff}');
        }
        text
    }

    /// The edited document without a byte-order mark (what is validated).
    fn body(&self) -> String {
        self.doc.to_string()
    }

    /// The profile as it stands with the pending edits (validated).
    pub fn profile(&self) -> Result<Profile, EditError> {
        let text = self.body();
        match check_text(&text, &self.path.display().to_string()) {
            (Some(p), _) => Ok(p),
            (None, report) => Err(EditError::ResultInvalid(report)),
        }
    }

    /// Installs a fault-injection hook (tests): see [`BeforeRenameHook`].
    pub fn set_before_rename_hook(&mut self, hook: BeforeRenameHook) {
        self.before_rename = Some(hook);
    }

    fn corner_names(&self) -> Vec<String> {
        self.doc
            .get("corners")
            .and_then(Item::as_table_like)
            .map(|t| t.iter().map(|(k, _)| k.to_string()).collect())
            .unwrap_or_default()
    }

    fn module_names(&self) -> Vec<String> {
        self.doc
            .get("modules")
            .and_then(Item::as_table_like)
            .map(|t| t.iter().map(|(k, _)| k.to_string()).collect())
            .unwrap_or_default()
    }

    fn unknown_corner(&self, corner: &str) -> EditError {
        let known = self.corner_names();
        let refs: Vec<&str> = known.iter().map(String::as_str).collect();
        EditError::UnknownCorner {
            corner: corner.to_string(),
            suggestion: did_you_mean(corner, &refs).map(str::to_string),
            known,
        }
    }

    fn corner_table(&mut self, corner: &str) -> Result<&mut dyn TableLike, EditError> {
        let err = self.unknown_corner(corner);
        self.doc
            .get_mut("corners")
            .and_then(Item::as_table_like_mut)
            .and_then(|t| t.get_mut(corner))
            .and_then(Item::as_table_like_mut)
            .ok_or(err)
    }

    fn module_item(&mut self, module: &str) -> Result<&mut Item, EditError> {
        let known = self.module_names();
        let refs: Vec<&str> = known.iter().map(String::as_str).collect();
        let err = EditError::UnknownModule {
            module: module.to_string(),
            suggestion: did_you_mean(module, &refs).map(str::to_string),
            known: known.clone(),
        };
        self.doc
            .get_mut("modules")
            .and_then(Item::as_table_like_mut)
            .and_then(|t| t.get_mut(module))
            .filter(|i| i.is_table_like())
            .ok_or(err)
    }

    /// Installs library module `module` at `corner`. Its stored calibration applies at once.
    /// Refuses a module that has never been calibrated unless `force`, and a module already
    /// installed at another corner.
    pub fn swap(&mut self, corner: &str, module: &str, force: bool) -> Result<Swapped, EditError> {
        let current = self.profile()?;
        let Some(c) = current.corner(corner) else {
            return Err(self.unknown_corner(corner));
        };
        let previous = c.module.clone();
        let Some(m) = current.module(module) else {
            return Err(match self.module_item(module) {
                Err(e) => e,
                Ok(_) => EditError::UnknownModule {
                    module: module.to_string(),
                    suggestion: None,
                    known: Vec::new(),
                },
            });
        };
        let offset_rotations = m.calibration.offset_rotations();
        if previous == module {
            return Ok(Swapped {
                corner: corner.to_string(),
                previous,
                module: module.to_string(),
                offset_rotations,
            });
        }
        if let Some(other) = current.corner_of_module(module) {
            return Err(EditError::AlreadyInstalled {
                module: module.to_string(),
                corner: other.name.clone(),
            });
        }
        if offset_rotations.is_none() && !force {
            return Err(EditError::Uncalibrated {
                module: module.to_string(),
                corner: corner.to_string(),
                module_word: super::parse::shell_word(module),
            });
        }
        let path = format!("corners.{}.module", super::parse::key_text(corner));
        let t = self.corner_table(corner)?;
        let change = set_value(t, "module", Value::from(module), path);
        self.changes.push(change);
        Ok(Swapped {
            corner: corner.to_string(),
            previous,
            module: module.to_string(),
            offset_rotations,
        })
    }

    /// Records a measured offset for the module installed at `corner`: writes its
    /// `offset_rotations` and appends a `[[modules."SERIAL".history]]` entry. `offset_rotations`
    /// may be any finite number of rotations (it is wrapped into [0, 1)); `spread_deg` is the
    /// spread of the averaged samples; `at` must be a full date-time with offset.
    ///
    /// `offset_rotations` is always the encoder's *raw* reading with the wheel facing forward
    /// (for a CANcoder: with `MagnetOffset` = 0), whatever the module's `offset_convention`.
    /// Under `offset_convention = "device"` the caller then writes −offset into the encoder
    /// (CANcoder `MagnetOffset`), so software applies nothing and the offset is never applied
    /// twice; the value recorded here is what the device's stored offset is checked against.
    pub fn record_offset(
        &mut self,
        corner: &str,
        offset_rotations: f64,
        spread_deg: f64,
        at: &Datetime,
    ) -> Result<RecordedOffset, EditError> {
        if !offset_rotations.is_finite() {
            return Err(EditError::BadOffset(offset_rotations));
        }
        if !spread_deg.is_finite() || spread_deg < 0.0 {
            return Err(EditError::BadSpread(spread_deg));
        }
        if at.date.is_none() || at.time.is_none() || at.offset.is_none() {
            return Err(EditError::BadTimestamp(at.to_string()));
        }
        let offset = normalise_rotations(offset_rotations);
        let spread = (spread_deg * 1e4).round() / 1e4;
        let current = self.profile()?;
        let Some(c) = current.corner(corner) else {
            return Err(self.unknown_corner(corner));
        };
        let module = c.module.clone();
        let previous_rotations = c.calibration.offset_rotations();
        let mpath = format!("modules.{}", super::parse::key_text(&module));
        let item = self.module_item(&module)?;
        let Some(t) = item.as_table_like_mut() else {
            unreachable!("module_item returns tables");
        };
        let change = set_value(
            t,
            "offset_rotations",
            Value::from(offset),
            format!("{mpath}.offset_rotations"),
        );
        let mut entry = InlineTable::new();
        entry.insert("at", Value::from(*at));
        entry.insert("offset_rotations", Value::from(offset));
        entry.insert("spread_deg", Value::from(spread));
        entry.insert("corner", Value::from(corner));
        let n = append_history(item, entry);
        self.changes.push(change);
        self.changes.push(Change { path: format!("{mpath}.history[{n}]"), old: None, new: format!("at = {at}, offset_rotations = {offset}, spread_deg = {spread}, corner = \"{corner}\"") });
        Ok(RecordedOffset {
            corner: corner.to_string(),
            module,
            previous_rotations,
            offset_rotations: offset,
        })
    }

    /// Sets the inversion flags of the module installed at `corner` (`None` leaves a flag as it
    /// is). Used by the inversion checks; the values travel with the module.
    pub fn set_inversions(
        &mut self,
        corner: &str,
        spin_inverted: Option<bool>,
        drive_inverted: Option<bool>,
        encoder_inverted: Option<bool>,
    ) -> Result<(), EditError> {
        self.set_module_values(
            corner,
            &[
                ("spin_inverted", spin_inverted.map(Value::from)),
                ("drive_inverted", drive_inverted.map(Value::from)),
                ("encoder_inverted", encoder_inverted.map(Value::from)),
            ],
        )
    }

    /// Sets where the installed module's offset is applied (see
    /// [`super::model::OffsetConvention`]).
    pub fn set_offset_convention(
        &mut self,
        corner: &str,
        convention: super::model::OffsetConvention,
    ) -> Result<(), EditError> {
        self.set_module_values(
            corner,
            &[("offset_convention", Some(Value::from(convention.name())))],
        )
    }

    /// Sets values in a top-level section (`[spin]`, `[drive]`, `[drivetrain]`) and records
    /// each change as a top-level `[[history]]` entry (`at`, `command`, `key`, `from` when the
    /// key existed, `to`), in the same save. Every comment is kept but the changed lines' own,
    /// which say the command, the time and the old value. Values are rounded to 7 significant
    /// digits (`{:.6e}`).
    pub fn set_motor_gains(
        &mut self,
        section: &str,
        gains: &[(&str, f64)],
        command: &str,
        at: &Datetime,
    ) -> Result<(), EditError> {
        let Some(t) = self.doc.get_mut(section).and_then(Item::as_table_like_mut) else {
            return Err(EditError::NoSection(section.to_string()));
        };
        let mut changes = Vec::new();
        let mut entries = Vec::new();
        for (key, v) in gains {
            let rounded: f64 = format!("{v:.6e}").parse().unwrap_or(*v);
            let old = t.get(key).and_then(Item::as_value).cloned();
            let mut c = set_value(t, key, Value::from(rounded), format!("{section}.{key}"));
            let old_text = old.as_ref().map(|o| o.to_string().trim().to_string());
            if let Some(Item::Value(val)) = t.get_mut(key) {
                let was = old_text.map_or_else(String::new, |o| format!(", was {o}"));
                val.decor_mut()
                    .set_suffix(format!(" # {command} {at}{was}"));
            }
            c.new = rounded.to_string();
            changes.push(c);
            let mut entry = InlineTable::new();
            entry.insert("at", Value::from(*at));
            entry.insert("command", Value::from(command));
            entry.insert("key", Value::from(format!("{section}.{key}")));
            let from = match old {
                Some(Value::Float(f)) => Some(*f.value()),
                Some(Value::Integer(i)) => Some(*i.value() as f64),
                _ => None,
            };
            if let Some(f) = from {
                entry.insert("from", Value::from(f));
            }
            entry.insert("to", Value::from(rounded));
            entries.push(entry);
        }
        self.changes.extend(changes);
        let history = self
            .doc
            .entry("history")
            .or_insert_with(|| Item::ArrayOfTables(ArrayOfTables::new()));
        for entry in entries {
            let key = entry
                .get("key")
                .and_then(Value::as_str)
                .unwrap_or_default()
                .to_string();
            let n = match history {
                Item::ArrayOfTables(a) => {
                    a.push(entry.into_table());
                    a.len() - 1
                }
                Item::Value(Value::Array(a)) => {
                    a.push(entry);
                    a.len() - 1
                }
                _ => unreachable!("validated: the top-level history is an array of tables"),
            };
            self.changes.push(Change {
                path: format!("history[{n}]"),
                old: None,
                new: format!("at = {at}, command = \"{command}\", key = \"{key}\""),
            });
        }
        Ok(())
    }

    fn set_module_values(
        &mut self,
        corner: &str,
        values: &[(&str, Option<Value>)],
    ) -> Result<(), EditError> {
        let current = self.profile()?;
        let Some(c) = current.corner(corner) else {
            return Err(self.unknown_corner(corner));
        };
        let module = c.module.clone();
        let mpath = format!("modules.{}", super::parse::key_text(&module));
        let item = self.module_item(&module)?;
        let Some(t) = item.as_table_like_mut() else {
            unreachable!("module_item returns tables");
        };
        let mut changes = Vec::new();
        for (key, value) in values {
            if let Some(v) = value {
                let unchanged = t
                    .get(key)
                    .and_then(Item::as_value)
                    .is_some_and(|old| old.to_string().trim() == v.to_string().trim());
                if !unchanged {
                    changes.push(set_value(t, key, v.clone(), format!("{mpath}.{key}")));
                }
            }
        }
        self.changes.extend(changes);
        Ok(())
    }

    /// Sets the value at a dotted key path (`corners.front_left.spin_id`,
    /// `corners.front_left.encoder.id`, `modules.MK4-04.spin_inverted`, `drivetrain.steer_ratio`;
    /// quoted keys as TOML writes them). Every table on the way must exist; the last key is
    /// replaced keeping its decor (spacing, trailing comment), or added. `check --fix` writes its
    /// edits with this; offsets go through [`Self::record_offset`] (their history).
    pub fn set_path(&mut self, path: &str, value: Value) -> Result<(), EditError> {
        let unknown = || EditError::UnknownKey {
            path: path.to_string(),
        };
        let keys = split_path(path).ok_or_else(unknown)?;
        let (last, tables) = keys.split_last().ok_or_else(unknown)?;
        let mut t: &mut dyn TableLike = self.doc.as_table_mut();
        for k in tables {
            t = t
                .get_mut(k)
                .and_then(Item::as_table_like_mut)
                .ok_or_else(unknown)?;
        }
        if t.get(last).is_some_and(|i| !i.is_value()) {
            return Err(unknown());
        }
        let change = set_value(t, last, value, path.to_string());
        self.changes.push(change);
        Ok(())
    }

    /// Validates the edited profile and writes it atomically, keeping the previous file as
    /// `PATH.bak`. Returns false when there was nothing to write.
    pub fn save(&mut self) -> Result<bool, EditError> {
        let text = self.text();
        if text == self.original {
            self.changes.clear();
            return Ok(false);
        }
        let (_, report) = check_text(&self.body(), &self.path.display().to_string());
        if report.has_errors() {
            return Err(EditError::ResultInvalid(report));
        }
        let hook = self.before_rename.as_mut();
        replace_file(
            &self.path,
            text.as_bytes(),
            Some(self.original.as_bytes()),
            true,
            hook,
        )?;
        self.original = text;
        self.changes.clear();
        Ok(true)
    }
}

/// Splits a dotted key path into its keys (`"…"` quoted keys unquoted); `None` when malformed.
fn split_path(path: &str) -> Option<Vec<String>> {
    let mut keys = Vec::new();
    let mut chars = path.chars().peekable();
    loop {
        let mut k = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next()? {
                    '"' => break,
                    '\\' => k.push(chars.next()?),
                    c => k.push(c),
                }
            }
        } else {
            while let Some(&c) = chars.peek() {
                if c == '.' {
                    break;
                }
                k.push(c);
                chars.next();
            }
        }
        if k.is_empty() {
            return None;
        }
        keys.push(k);
        match chars.next() {
            None => return Some(keys),
            Some('.') => {}
            Some(_) => return None,
        }
    }
}

/// Wraps into [0, 1) and rounds to 1e-6 rotation.
#[must_use]
pub fn normalise_rotations(r: f64) -> f64 {
    let v = (r.rem_euclid(1.0) * 1e6).round() / 1e6;
    if v >= 1.0 { 0.0 } else { v }
}

/// Sets `key` in `t` to `new`, keeping the old value's decor (spacing, trailing comment).
fn set_value(t: &mut dyn TableLike, key: &str, mut new: Value, path: String) -> Change {
    let bare = |v: &Value| {
        let mut v = v.clone();
        v.decor_mut().clear();
        v.to_string()
    };
    let new_text = bare(&new);
    if let Some(Item::Value(old)) = t.get_mut(key) {
        let old_text = bare(old);
        *new.decor_mut() = old.decor().clone();
        *old = new;
        Change {
            path,
            old: Some(old_text),
            new: new_text,
        }
    } else {
        t.insert(key, Item::Value(new));
        Change {
            path,
            old: None,
            new: new_text,
        }
    }
}

/// Appends a history entry to a module's item; returns its index. A standard module table gets
/// a `[[…history]]` section; an inline or dotted one an inline array of tables.
fn append_history(module: &mut Item, entry: InlineTable) -> usize {
    let inline = !matches!(module, Item::Table(t) if !t.is_dotted());
    let Some(t) = module.as_table_like_mut() else {
        unreachable!("validated: modules are tables");
    };
    match t.get_mut("history") {
        Some(Item::ArrayOfTables(a)) => {
            a.push(entry.into_table());
            a.len() - 1
        }
        Some(Item::Value(Value::Array(a))) => {
            a.push(entry);
            a.len() - 1
        }
        _ if inline => {
            let mut a = Array::new();
            a.push(entry);
            t.insert("history", Item::Value(Value::Array(a)));
            0
        }
        _ => {
            let mut a = ArrayOfTables::new();
            a.push(entry.into_table());
            t.insert("history", Item::ArrayOfTables(a));
            0
        }
    }
}

/// Replaces `target` with `contents` atomically. When `expect_current` is given, the write is
/// refused if the file's current bytes differ. With `backup`, the current file is first copied
/// to `TARGET.bak` (itself written atomically). Symlinks are followed: the link's target is
/// replaced, not the link.
pub fn replace_file(
    target: &Path,
    contents: &[u8],
    expect_current: Option<&[u8]>,
    backup: bool,
    mut before_rename: Option<&mut BeforeRenameHook>,
) -> Result<(), EditError> {
    fn io_err(action: &'static str, path: &Path) -> impl FnOnce(io::Error) -> EditError + use<> {
        let path = path.to_path_buf();
        move |source| EditError::Io {
            action,
            path,
            source,
        }
    }
    // Only a regular file or a missing path (through symlinks) is replaced; a device node,
    // FIFO or directory there is refused and left as it was, and a missing directory is not
    // created.
    let target =
        crate::input::file::writable_target(target).map_err(|e| EditError::Refused(e.message))?;
    let dir = match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = target
        .file_name()
        .map_or_else(|| "profile".into(), |n| n.to_string_lossy().to_string());
    let permissions = fs::metadata(&target).ok().map(|m| m.permissions());
    remove_stale_temps(&dir, &name);

    let tmp = write_temp(&dir, &name, contents, permissions.as_ref())?;
    let result = (|| {
        if let Some(hook) = before_rename.as_mut() {
            hook(&tmp).map_err(io_err("aborted before replacing", &target))?;
        }
        // Two `swerve` processes saving the same file serialise here (an advisory `flock` on
        // the file being replaced), so the check below and the rename cannot interleave.
        let _lock = match File::open(&target) {
            Ok(f) => {
                f.lock().map_err(io_err("cannot lock", &target))?;
                Some(f)
            }
            Err(_) => None,
        };
        let current = match fs::read(&target) {
            Ok(b) => Some(b),
            Err(e) if e.kind() == io::ErrorKind::NotFound => None,
            Err(e) => {
                return Err(EditError::Io {
                    action: "cannot re-read",
                    path: target.clone(),
                    source: e,
                });
            }
        };
        if let Some(expected) = expect_current
            && current.as_deref() != Some(expected)
        {
            return Err(EditError::ChangedOnDisk {
                path: target.clone(),
            });
        }
        if backup && let Some(old) = &current {
            let bak_name = format!("{name}.bak");
            let bak_tmp = write_temp(&dir, &bak_name, old, permissions.as_ref())?;
            let bak = dir.join(&bak_name);
            if let Err(e) = fs::rename(&bak_tmp, &bak) {
                let _ = fs::remove_file(&bak_tmp);
                return Err(EditError::Io {
                    action: "cannot write backup",
                    path: bak,
                    source: e,
                });
            }
        }
        fs::rename(&tmp, &target).map_err(io_err("cannot replace", &target))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
        return result;
    }
    // Make the rename itself durable.
    File::open(&dir)
        .and_then(|d| d.sync_all())
        .map_err(io_err("cannot sync directory", &dir))?;
    // Read back what landed before reporting success.
    let back = fs::read(&target).map_err(io_err("cannot read back", &target))?;
    if back != contents {
        return Err(EditError::Io {
            action: "read back different contents from",
            path: target,
            source: io::Error::other("contents differ after write"),
        });
    }
    Ok(())
}

/// Removes temp files an interrupted write of `name` left in `dir` (`kill -9` between writing
/// the temp file and the rename): those whose writing process is gone. A running writer's are
/// left alone.
fn remove_stale_temps(dir: &Path, name: &str) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    let ours = [
        format!(".{name}.swerve-tmp-"),
        format!(".{name}.bak.swerve-tmp-"),
    ];
    for e in entries.flatten() {
        let file = e.file_name();
        let Some(file) = file.to_str() else { continue };
        let Some(rest) = ours.iter().find_map(|p| file.strip_prefix(p.as_str())) else {
            continue;
        };
        let Some(pid) = rest.split('-').next().and_then(|p| p.parse::<u32>().ok()) else {
            continue;
        };
        let alive = pid == std::process::id() || Path::new(&format!("/proc/{pid}")).exists();
        if !alive && e.file_type().is_ok_and(|t| t.is_file()) {
            let _ = fs::remove_file(e.path());
        }
    }
}

/// Writes `contents` to a new, uniquely named hidden temp file in `dir` and syncs it.
fn write_temp(
    dir: &Path,
    name: &str,
    contents: &[u8],
    permissions: Option<&fs::Permissions>,
) -> Result<PathBuf, EditError> {
    loop {
        let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.swerve-tmp-{}-{n}", std::process::id()));
        let mut f = match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => f,
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => continue,
            Err(source) => {
                return Err(EditError::Io {
                    action: "cannot create temp file",
                    path: tmp,
                    source,
                });
            }
        };
        let res = (|| {
            f.write_all(contents)?;
            if let Some(p) = permissions {
                f.set_permissions(p.clone())?;
            }
            f.sync_all()
        })();
        drop(f);
        return match res {
            Ok(()) => Ok(tmp),
            Err(source) => {
                let _ = fs::remove_file(&tmp);
                Err(EditError::Io {
                    action: "cannot write temp file",
                    path: tmp,
                    source,
                })
            }
        };
    }
}

/// A UTC timestamp for history entries, from seconds since the Unix epoch.
#[must_use]
pub fn utc_datetime(unix_seconds: i64) -> Datetime {
    let days = unix_seconds.div_euclid(86_400);
    let secs = unix_seconds.rem_euclid(86_400);
    // Civil date from days since 1970-01-01 (proleptic Gregorian), era-based day counting.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    Datetime {
        date: Some(toml_edit::Date {
            year: year as u16,
            month: month as u8,
            day: day as u8,
        }),
        time: Some(toml_edit::Time {
            hour: (secs / 3600) as u8,
            minute: (secs % 3600 / 60) as u8,
            second: Some((secs % 60) as u8),
            nanosecond: None,
        }),
        offset: Some(toml_edit::Offset::Z),
    }
}

/// The current time as a UTC timestamp (for the CLI; procedures take `at` from their caller).
#[must_use]
pub fn now_utc() -> Datetime {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() as i64);
    utc_datetime(secs)
}

#[cfg(test)]
#[allow(clippy::float_cmp)] // the rounded values are exact by construction
mod tests {
    use super::*;

    #[test]
    fn utc_datetime_matches_known_dates() {
        assert_eq!(utc_datetime(0).to_string(), "1970-01-01T00:00:00Z");
        // 2026-12-12T10:00:00Z
        assert_eq!(
            utc_datetime(1_797_069_600).to_string(),
            "2026-12-12T10:00:00Z"
        );
        // Leap day.
        assert_eq!(
            utc_datetime(951_782_400).to_string(),
            "2000-02-29T00:00:00Z"
        );
    }

    #[test]
    fn set_path_keeps_comments_and_refuses_unknown_keys() {
        let dir = std::env::temp_dir().join(format!("swerve-set-path-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.toml");
        let src = std::fs::read_to_string(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/a05annex-mk4-2022.toml"),
        )
        .unwrap();
        std::fs::write(&path, &src).unwrap();
        let mut e = ProfileEditor::open(&path).unwrap();
        e.set_path("corners.front_left.spin_id", Value::from(2))
            .unwrap();
        e.set_path("corners.front_left.encoder.id", Value::from(20))
            .unwrap();
        e.set_path("modules.\"MK4-04\".spin_inverted", Value::from(true))
            .unwrap();
        e.set_path("drivetrain.steer_ratio", Value::from(21.428_571))
            .unwrap();
        let text = e.text();
        assert!(
            text.contains("steer_ratio = 21.428571           # spin-motor rotations"),
            "{text}"
        );
        assert!(text.contains("encoder = { kind = \"cancoder\", id = 20 }"));
        assert_eq!(
            e.changes()[0].to_string(),
            "corners.front_left.spin_id: 8 -> 2"
        );
        for bad in [
            "corners.middle.spin_id",
            "corners",
            "a..b",
            "corners.front_left",
        ] {
            assert!(
                matches!(
                    e.set_path(bad, Value::from(1)),
                    Err(EditError::UnknownKey { .. })
                ),
                "{bad}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn normalise_wraps_and_rounds() {
        assert_eq!(normalise_rotations(-0.25), 0.75);
        assert_eq!(normalise_rotations(1.25), 0.25);
        assert_eq!(normalise_rotations(0.999_999_9), 0.0);
        assert_eq!(normalise_rotations(0.812_988_281_25), 0.812_988);
    }

    /// A copy of the seed robot's profile in a fresh directory (removed by the caller).
    fn seed_copy(tag: &str) -> (PathBuf, PathBuf) {
        let dir = std::env::temp_dir().join(format!("swerve-edit-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("p.toml");
        std::fs::copy(
            Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/a05annex-mk4-2022.toml"),
            &path,
        )
        .unwrap();
        (dir, path)
    }

    #[test]
    fn unknown_names_suggest_or_list_what_is_known() {
        let known = ["front_left".to_string(), "back_left".to_string()];
        assert_eq!(
            suggest(Some("front_left"), &known),
            "; did you mean `front_left`?"
        );
        assert_eq!(suggest(None, &known), " (known: front_left, back_left)");
        assert_eq!(suggest(None, &[]), "");
        let e = EditError::UnknownCorner {
            corner: "middle".into(),
            suggestion: None,
            known: known.to_vec(),
        };
        assert_eq!(
            e.to_string(),
            "no corner `middle` in the profile (known: front_left, back_left)"
        );
    }

    #[test]
    fn an_editor_debugs_as_its_path_and_changes() {
        let (dir, path) = seed_copy("debug");
        let mut e = ProfileEditor::open(&path).unwrap();
        e.set_path("corners.front_left.spin_id", Value::from(2))
            .unwrap();
        let shown = format!("{e:?}");
        assert!(shown.starts_with("ProfileEditor {"), "{shown}");
        assert!(
            shown.contains("p.toml") && shown.contains("corners.front_left.spin_id"),
            "{shown}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Known instants (from Python's `datetime`, an independent calendar) around the century
    /// rules, and every day from 1900-03-01 to 2401 stepping through the Gregorian calendar one
    /// day at a time (month lengths, leap years by the 4/100/400 rule).
    #[test]
    fn utc_datetime_follows_the_gregorian_calendar() {
        for (want, secs) in [
            ("1999-12-31T23:59:59Z", 946_684_799),
            ("2000-01-01T00:00:00Z", 946_684_800),
            ("2000-03-01T00:00:00Z", 951_868_800),
            ("2100-02-28T12:00:00Z", 4_107_499_200),
            ("2100-03-01T00:00:00Z", 4_107_542_400),
            ("2400-02-29T00:00:00Z", 13_574_563_200),
            ("1900-03-01T00:00:00Z", -2_203_891_200),
            ("1969-12-31T23:59:59Z", -1),
            ("2023-12-31T00:00:00Z", 1_703_980_800),
            ("2024-12-31T00:00:00Z", 1_735_603_200),
            ("2099-12-31T23:59:59Z", 4_102_444_799),
            ("2300-01-01T00:00:00Z", 10_413_792_000),
            ("2399-12-31T00:00:00Z", 13_569_379_200),
            ("2026-12-12T10:06:42Z", 1_797_070_002),
        ] {
            assert_eq!(utc_datetime(secs).to_string(), want, "{secs}");
        }
        let leap =
            |y: u16| y.is_multiple_of(4) && (!y.is_multiple_of(100) || y.is_multiple_of(400));
        let days_in = |y: u16, m: u8| match m {
            2 if leap(y) => 29,
            2 => 28,
            4 | 6 | 9 | 11 => 30,
            _ => 31,
        };
        let (mut y, mut m, mut d) = (1900_u16, 3_u8, 1_u8);
        let mut secs: i64 = -2_203_891_200;
        while y < 2401 {
            let got = utc_datetime(secs).date.unwrap();
            assert_eq!((got.year, got.month, got.day), (y, m, d), "{secs}");
            secs += 86_400;
            d += 1;
            if d > days_in(y, m) {
                d = 1;
                m += 1;
                if m > 12 {
                    m = 1;
                    y += 1;
                }
            }
        }
    }
}
