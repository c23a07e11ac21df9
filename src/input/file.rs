//! Files in and out, bounded: every file the tool reads has a size and a line-length limit fit
//! for its kind, special files (FIFOs, character and block devices, sockets, directories) are
//! refused before a byte is read (a FIFO would block, `/dev/zero` never ends), and invalid UTF-8
//! is reported at `file:line:col`. Write targets are checked the same way before an atomic
//! replace: only a regular file or a missing path may be replaced.

use std::fs::{self, File, OpenOptions};
use std::io::{self, Read};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use super::{LineIndex, excerpt};

/// The limits of one kind of file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FileKind {
    /// What it is, in messages: "profile", "scenario".
    pub what: &'static str,
    /// Largest size read, bytes.
    pub max_bytes: u64,
    /// Longest line, bytes (without its newline).
    pub max_line: usize,
}

const KIB: u64 = 1024;
const MIB: u64 = 1024 * KIB;

/// A robot profile (TOML). The largest real ones are a few KiB; a module library with years of
/// history stays far below 1 MiB.
pub const PROFILE: FileKind = FileKind {
    what: "profile",
    max_bytes: MIB,
    max_line: 4096,
};
/// A simulator scenario (TOML).
pub const SCENARIO: FileKind = FileKind {
    what: "scenario",
    max_bytes: MIB,
    max_line: 4096,
};
/// A check plan (TOML).
pub const PLAN: FileKind = FileKind {
    what: "check plan",
    max_bytes: 64 * KIB,
    max_line: 4096,
};
/// A drive script: one short command a line.
pub const SCRIPT: FileKind = FileKind {
    what: "drive script",
    max_bytes: 4 * MIB,
    max_line: 1024,
};
/// A file imported into a profile (`profile new --from FILE`, `doctor` state).
pub const SMALL_TEXT: FileKind = FileKind {
    what: "file",
    max_bytes: MIB,
    max_line: 4096,
};
/// A JSON file: `doctor --replay` inputs, the tool's state files (may be one long line).
pub const JSON: FileKind = FileKind {
    what: "JSON",
    max_bytes: 4 * MIB,
    max_line: 4 * MIB as usize,
};
/// A candump log, read as a stream: no size limit (a long recording is fine), but a line is at
/// most this long (a CAN FD record is under 160 characters).
pub const CANDUMP_LINE_MAX: usize = 1024;

/// Why a file could not be read (or written): a message naming the file.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct FileError {
    pub message: String,
    /// The I/O error, when one caused it (`NotFound`, permission denied, …).
    pub io: Option<io::Error>,
}

impl FileError {
    fn new(message: String) -> Self {
        Self { message, io: None }
    }
    fn io(what: &str, path: &Path, e: io::Error) -> Self {
        Self {
            message: format!("cannot read {what} {}: {e}", path.display()),
            io: Some(e),
        }
    }
    /// The I/O error's kind, if an I/O error caused this.
    #[must_use]
    pub fn kind(&self) -> Option<io::ErrorKind> {
        self.io.as_ref().map(io::Error::kind)
    }
}

/// What a non-regular file type is called, or `None` for a regular file.
#[must_use]
pub fn special_kind(t: fs::FileType) -> Option<&'static str> {
    if t.is_file() {
        None
    } else if t.is_dir() {
        Some("a directory")
    } else if t.is_fifo() {
        Some("a FIFO (named pipe)")
    } else if t.is_char_device() {
        Some("a character device")
    } else if t.is_block_device() {
        Some("a block device")
    } else if t.is_socket() {
        Some("a socket")
    } else {
        Some("not a regular file")
    }
}

/// Why a file of type `kind` is refused as a `what`.
#[must_use]
pub fn not_regular(kind: &str, what: &str) -> String {
    format!("is {kind}, not a {what} file (give a regular file)")
}

/// Opens `path` for reading only if it is a regular file (following symlinks). Opened without
/// blocking, so a FIFO swapped in after the check cannot hang the open; the type is checked on
/// the open file.
pub fn open_regular(path: &Path, what: &str) -> Result<File, FileError> {
    let f = OpenOptions::new()
        .read(true)
        .custom_flags(nix::fcntl::OFlag::O_NONBLOCK.bits())
        .open(path)
        .map_err(|e| FileError::io(what, path, e))?;
    let t = f
        .metadata()
        .map_err(|e| FileError::io(what, path, e))?
        .file_type();
    if let Some(kind) = special_kind(t) {
        return Err(FileError::new(format!(
            "{}: {}",
            path.display(),
            not_regular(kind, what)
        )));
    }
    Ok(f)
}

/// Reads a whole text file of `kind`: regular files only, at most `kind.max_bytes`, lines at most
/// `kind.max_line`, valid UTF-8 (else `file:line:col`). `name` is how the file is shown.
pub fn read_text(path: &Path, kind: &FileKind) -> Result<String, FileError> {
    let f = open_regular(path, kind.what)?;
    let mut bytes = Vec::new();
    f.take(kind.max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| FileError::io(kind.what, path, e))?;
    check_text(bytes, &path.display().to_string(), kind)
}

/// Reads all of stdin as a text of `kind` (for `-`), with the same limits.
pub fn read_stdin(kind: &FileKind) -> Result<String, FileError> {
    let mut bytes = Vec::new();
    io::stdin()
        .lock()
        .take(kind.max_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| FileError::new(format!("cannot read {} from stdin: {e}", kind.what)))?;
    check_text(bytes, "<stdin>", kind)
}

/// Applies `kind`'s limits to bytes already read: size, UTF-8 (with line:col) and line length.
pub fn check_text(bytes: Vec<u8>, name: &str, kind: &FileKind) -> Result<String, FileError> {
    if bytes.len() as u64 > kind.max_bytes {
        return Err(FileError::new(format!(
            "{name}: larger than {} bytes, the limit for a {}",
            kind.max_bytes, kind.what
        )));
    }
    let text = match String::from_utf8(bytes) {
        Ok(t) => t,
        Err(e) => {
            let bad = e.utf8_error().valid_up_to();
            let bytes = e.into_bytes();
            let valid = std::str::from_utf8(&bytes[..bad]).unwrap_or_default();
            let (line, col) = LineIndex::new(valid).line_col(valid.len());
            return Err(FileError::new(format!(
                "{name}:{line}:{col}: invalid UTF-8 (byte 0x{:02x}): a {} is UTF-8 text",
                bytes[bad], kind.what
            )));
        }
    };
    if let Some((i, l)) = text
        .split('\n')
        .enumerate()
        .find(|(_, l)| l.len() > kind.max_line)
    {
        return Err(FileError::new(format!(
            "{name}:{}:1: line longer than {} bytes, the limit for a {} (`{}`)",
            i + 1,
            kind.max_line,
            kind.what,
            excerpt(l)
        )));
    }
    Ok(text)
}

/// Resolves and checks a target an atomic write may replace: a missing path, a regular file, or
/// a symlink (chain) ending at one of those. Returns the path to replace (a symlink's target).
/// A directory, FIFO, device or socket is refused and left alone, and the parent directory must
/// exist (it is not created).
pub fn writable_target(target: &Path) -> Result<PathBuf, FileError> {
    let resolved = match fs::symlink_metadata(target) {
        Ok(m) if m.file_type().is_symlink() => match fs::canonicalize(target) {
            Ok(p) => p,
            // A dangling link: write where it points.
            Err(e) if e.kind() == io::ErrorKind::NotFound => {
                let to = fs::read_link(target).map_err(|e| {
                    FileError::new(format!("cannot resolve the link {}: {e}", target.display()))
                })?;
                match target.parent() {
                    Some(d) if to.is_relative() => d.join(to),
                    _ => to,
                }
            }
            Err(e) => {
                return Err(FileError::new(format!(
                    "cannot resolve the link {}: {e}",
                    target.display()
                )));
            }
        },
        _ => target.to_path_buf(),
    };
    match fs::symlink_metadata(&resolved) {
        Ok(m) => {
            if let Some(kind) = special_kind(m.file_type()) {
                return Err(FileError::new(format!(
                    "{}: is {kind}; only a regular file is replaced (nothing was written)",
                    target.display()
                )));
            }
        }
        Err(e) if e.kind() == io::ErrorKind::NotFound => {}
        Err(e) => {
            return Err(FileError::new(format!(
                "cannot write {}: {e}",
                target.display()
            )));
        }
    }
    let dir = match resolved.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(resolved),
        Ok(_) => Err(FileError::new(format!(
            "cannot write {}: {} is not a directory",
            target.display(),
            dir.display()
        ))),
        Err(e) => Err(FileError::new(format!(
            "cannot write {}: its directory {} does not exist ({e}); create it first",
            target.display(),
            dir.display()
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn special_files_are_refused_before_reading() {
        let e = read_text(Path::new("/dev/zero"), &PROFILE).unwrap_err();
        assert!(e.message.contains("character device"), "{e}");
        let d = tempfile::tempdir().unwrap();
        let e = read_text(d.path(), &PROFILE).unwrap_err();
        assert!(e.message.contains("directory"), "{e}");
        let fifo = d.path().join("f");
        nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
        let e = read_text(&fifo, &PROFILE).unwrap_err();
        assert!(e.message.contains("FIFO"), "{e}");
    }

    #[test]
    fn size_utf8_and_line_limits() {
        let k = FileKind {
            what: "test",
            max_bytes: 100,
            max_line: 10,
        };
        assert!(check_text(vec![b'a'; 101], "t", &k).is_err());
        let e = check_text(b"ok\nab\xffc".to_vec(), "t", &k).unwrap_err();
        assert!(e.message.starts_with("t:2:3: invalid UTF-8"), "{e}");
        let e = check_text(b"ok\n0123456789x".to_vec(), "t", &k).unwrap_err();
        assert!(e.message.starts_with("t:2:1: line longer"), "{e}");
        assert_eq!(check_text(b"fine\n".to_vec(), "t", &k).unwrap(), "fine\n");
    }

    #[test]
    fn write_targets_must_be_regular_or_missing() {
        let d = tempfile::tempdir().unwrap();
        assert!(writable_target(&d.path().join("new.toml")).is_ok());
        assert!(writable_target(d.path()).is_err());
        assert!(writable_target(Path::new("/dev/null")).is_err());
        assert!(writable_target(&d.path().join("no/such/dir/x.toml")).is_err());
        let fifo = d.path().join("f");
        nix::unistd::mkfifo(&fifo, nix::sys::stat::Mode::S_IRWXU).unwrap();
        assert!(writable_target(&fifo).is_err());
        let link = d.path().join("l");
        std::os::unix::fs::symlink("/dev/null", &link).unwrap();
        assert!(writable_target(&link).is_err());
        let real = d.path().join("real.toml");
        fs::write(&real, "x").unwrap();
        let link2 = d.path().join("l2");
        std::os::unix::fs::symlink(&real, &link2).unwrap();
        assert_eq!(
            writable_target(&link2).unwrap(),
            fs::canonicalize(&real).unwrap()
        );
    }
}
