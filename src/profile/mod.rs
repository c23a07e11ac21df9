//! Robot profiles: TOML schema, validation with exact locations, comment-preserving atomic edits.
//!
//! * [`model`] — the resolved, typed [`Profile`] the rest of the program consumes (SI units,
//!   radians, WPILib's frame).
//! * [`load`] / [`check_text`] — parse and validate, reporting every problem at once as
//!   rustc-style diagnostics ([`diag`]).
//! * [`edit`] — [`ProfileEditor`]: `record_offset`, `swap`, atomic `save` with `PATH.bak`.
//! * [`export`] — YAGSL JSON, WPILib Java constants, resolved JSON.
//! * [`presets`] — known module types and their published ratios.

pub mod diag;
pub mod edit;
pub mod export;
pub mod limits;
pub mod model;
mod parse;
pub mod presets;
pub mod talonfx;
pub mod tuner;

use std::path::{Path, PathBuf};

pub use diag::{Diagnostic, Report, Severity};
pub use edit::{EditError, ProfileEditor, RecordedOffset, Swapped, now_utc, utc_datetime};
pub use model::*;
pub use parse::{LARGE_SPREAD_DEG, check_text, key_text};

/// Why a profile could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("cannot read profile {path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// Not a regular file, too large, a line too long, or not UTF-8 (the message says which).
    #[error("{0}")]
    Read(crate::input::file::FileError),
    /// The file was read but is not a usable profile; the report holds every problem.
    #[error("{0}")]
    Invalid(Report),
}

/// A profile read from disk: the resolved profile plus its warnings and the text it came from.
#[derive(Debug, Clone)]
pub struct Loaded {
    pub path: PathBuf,
    pub profile: Profile,
    /// Warnings only (a loaded profile has no errors).
    pub report: Report,
}

/// Reads and validates the profile at `path`. The path is shown in diagnostics as given.
pub fn load(path: &Path) -> Result<Loaded, LoadError> {
    let text = crate::input::file::read_text(path, &crate::input::file::PROFILE).map_err(|e| {
        match e.io {
            Some(source) => LoadError::Io {
                path: path.to_path_buf(),
                source,
            },
            None => LoadError::Read(e),
        }
    })?;
    let (profile, report) = check_text(&text, &path.display().to_string());
    match profile {
        Some(profile) => Ok(Loaded {
            path: path.to_path_buf(),
            profile,
            report,
        }),
        None => Err(LoadError::Invalid(report)),
    }
}
