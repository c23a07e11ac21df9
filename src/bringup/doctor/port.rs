//! A serial port as `doctor` sees it (a navX on USB is `/dev/ttyACM*`): does it exist, may this
//! user read and write it, and is another process holding it open. Read-only: the port is never
//! opened (opening a tty can toggle its modem lines), only `stat`ed and checked with `access(2)`.
//!
//! Holders are found by scanning `/proc/*/fd` for a descriptor pointing at the device. A normal
//! user can read only their own processes' descriptors, so a holder running as another user
//! (`ModemManager` runs as root) is seen only as root; the scan says how many processes it could
//! not look into. `ModemManager`'s presence is seen either way (`/proc/*/comm` is world-readable):
//! it probes new USB serial ports whose interface says "AT commands", as the navX's does
//! (Kauai Labs' `usbd_cdc.c`, reference/GYRO.md §1).

use std::fs;
use std::os::unix::fs::{FileTypeExt, MetadataExt};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// A process holding the port open.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Holder {
    pub pid: u32,
    /// `/proc/PID/comm`.
    pub name: String,
}

/// What the system says about a serial port path.
#[allow(clippy::struct_excessive_bools)] // independent facts about one path, each yes or no
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PortStatus {
    /// The path asked about.
    pub path: String,
    pub exists: bool,
    /// Where it leads (`/dev/serial/by-id/…` names are links to `/dev/ttyACM0`).
    pub resolved: Option<String>,
    /// A character device (a tty), not a regular file or a directory.
    pub char_device: bool,
    /// `access(2)` for this process's user and groups.
    pub readable: bool,
    pub writable: bool,
    /// The device's group and mode (`dialout`, 0o660).
    pub group: Option<String>,
    pub mode: Option<u32>,
    /// This user's name.
    pub user: Option<String>,
    /// This process has the device's group.
    pub process_in_group: bool,
    /// The group database lists this user in the device's group (true while the login predates
    /// a `usermod -aG`: then only a new login helps).
    pub user_listed_in_group: bool,
    /// Other processes with the device open.
    pub holders: Vec<Holder>,
    /// Processes whose descriptors could not be read (another user's, without root).
    pub unreadable_processes: usize,
    /// A `ModemManager` process is running.
    pub modem_manager: bool,
    /// USB `vendor:product` of the port's device, from sysfs.
    pub usb_id: Option<String>,
    /// Entries of `/dev/serial/by-id` that look like a navX (for a port that is not there).
    pub navx_candidates: Vec<String>,
}

impl PortStatus {
    /// Usable: there, a tty, readable and writable, nobody else holding it.
    #[must_use]
    pub fn usable(&self) -> bool {
        self.exists && self.char_device && self.readable && self.writable && self.holders.is_empty()
    }
}

/// Looks at `path` without opening it.
#[must_use]
pub fn inspect(path: &Path) -> PortStatus {
    let mut s = PortStatus {
        path: path.display().to_string(),
        ..PortStatus::default()
    };
    let me = std::process::id();
    let (holders, unreadable, mm) = scan_proc(
        Path::new("/proc"),
        fs::canonicalize(path).ok().as_deref(),
        me,
    );
    s.modem_manager = mm;
    s.navx_candidates = navx_candidates(Path::new("/dev/serial/by-id"));
    let Ok(meta) = fs::metadata(path) else {
        return s;
    };
    s.exists = true;
    let real = fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf());
    if real != path {
        s.resolved = Some(real.display().to_string());
    }
    s.char_device = meta.file_type().is_char_device();
    s.mode = Some(meta.mode() & 0o7777);
    s.readable = nix::unistd::access(path, nix::unistd::AccessFlags::R_OK).is_ok();
    s.writable = nix::unistd::access(path, nix::unistd::AccessFlags::W_OK).is_ok();
    let gid = nix::unistd::Gid::from_raw(meta.gid());
    let group = nix::unistd::Group::from_gid(gid).ok().flatten();
    s.group = group.as_ref().map(|g| g.name.clone());
    s.user = nix::unistd::User::from_uid(nix::unistd::geteuid())
        .ok()
        .flatten()
        .map(|u| u.name);
    s.process_in_group =
        nix::unistd::getegid() == gid || nix::unistd::getgroups().is_ok_and(|gs| gs.contains(&gid));
    s.user_listed_in_group = match (&group, &s.user) {
        (Some(g), Some(u)) => g.mem.iter().any(|m| m == u),
        _ => false,
    };
    s.holders = holders;
    s.unreadable_processes = unreadable;
    s.usb_id = real
        .file_name()
        .and_then(|n| tty_usb_id(Path::new("/sys/class/tty"), &n.to_string_lossy()));
    s
}

/// Processes (other than `me`) with `target` open, how many could not be looked into, and
/// whether `ModemManager` is running.
fn scan_proc(proc_root: &Path, target: Option<&Path>, me: u32) -> (Vec<Holder>, usize, bool) {
    let mut holders = Vec::new();
    let mut unreadable = 0;
    let mut mm = false;
    let Ok(dir) = fs::read_dir(proc_root) else {
        return (holders, unreadable, mm);
    };
    for e in dir.flatten() {
        let Some(pid) = e.file_name().to_str().and_then(|n| n.parse::<u32>().ok()) else {
            continue;
        };
        let name = fs::read_to_string(e.path().join("comm"))
            .map(|c| c.trim().to_string())
            .unwrap_or_default();
        if name == "ModemManager" {
            mm = true;
        }
        if pid == me {
            continue;
        }
        let Some(target) = target else { continue };
        match fs::read_dir(e.path().join("fd")) {
            Ok(fds) => {
                if fds
                    .flatten()
                    .any(|fd| fs::read_link(fd.path()).is_ok_and(|l| l == target))
                {
                    holders.push(Holder { pid, name });
                }
            }
            Err(err) if err.kind() == std::io::ErrorKind::PermissionDenied => unreadable += 1,
            Err(_) => {}
        }
    }
    holders.sort_by_key(|h| h.pid);
    (holders, unreadable, mm)
}

/// `/dev/serial/by-id` names that look like a navX: Kauai Labs' product string is
/// "STM32 Virtual `ComPort` (Kauai Labs)" (reference/GYRO.md §1), which udev puts in the name.
fn navx_candidates(by_id: &Path) -> Vec<String> {
    let Ok(dir) = fs::read_dir(by_id) else {
        return Vec::new();
    };
    let mut out: Vec<String> = dir
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .map(|n| n.to_string_lossy().to_ascii_lowercase())
                .is_some_and(|n| n.contains("kauai") || n.contains("navx"))
        })
        .map(|p| p.display().to_string())
        .collect();
    out.sort();
    out
}

/// The USB `vendor:product` of tty `name` (`/sys/class/tty/NAME/device` is the USB interface;
/// its parent carries the IDs).
fn tty_usb_id(sys_tty: &Path, name: &str) -> Option<String> {
    let dev: PathBuf = sys_tty.join(name).join("device");
    let usb = [dev.clone(), dev.join("..")]
        .into_iter()
        .find(|d| d.join("idVendor").exists())?;
    let read = |f: &str| {
        fs::read_to_string(usb.join(f))
            .ok()
            .map(|s| s.trim().to_string())
    };
    Some(format!("{}:{}", read("idVendor")?, read("idProduct")?))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::{Command, Stdio};

    #[test]
    fn a_missing_port_is_reported_missing() {
        let s = inspect(Path::new("/dev/ttyNOSUCH9"));
        assert!(!s.exists && !s.usable());
        assert_eq!(s.path, "/dev/ttyNOSUCH9");
    }

    #[test]
    fn a_regular_file_is_not_a_tty_and_its_holder_is_found() {
        let dir = tempfile::tempdir().unwrap();
        let f = dir.path().join("port");
        fs::write(&f, b"").unwrap();
        let s = inspect(&f);
        assert!(s.exists && s.readable && s.writable);
        assert!(!s.char_device, "a regular file is no tty");
        assert!(!s.usable());
        assert!(s.holders.is_empty(), "{:?}", s.holders);

        // A child holding it open (fd 3) is named, by pid and command. It says "ready" once the
        // descriptor is open, and holds it until its stdin closes.
        let mut child = Command::new("sh")
            .arg("-c")
            .arg(format!("exec 3<>'{}'; echo ready; read _", f.display()))
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        std::io::BufRead::read_line(
            &mut std::io::BufReader::new(child.stdout.as_mut().unwrap()),
            &mut line,
        )
        .unwrap();
        assert_eq!(line.trim(), "ready");
        let s = inspect(&f);
        drop(child.stdin.take());
        let _ = child.wait();
        assert_eq!(
            s.holders,
            vec![Holder {
                pid: child.id(),
                name: "sh".into()
            }]
        );
    }

    #[test]
    fn navx_names_are_picked_out_of_by_id() {
        let dir = tempfile::tempdir().unwrap();
        for n in [
            "usb-STMicroelectronics_STM32_Virtual_ComPort_(Kauai_Labs)_00000000001A-if00",
            "usb-FTDI_FT232R_USB_UART_A1B2C3-if00-port0",
        ] {
            fs::write(dir.path().join(n), b"").unwrap();
        }
        let c = navx_candidates(dir.path());
        assert_eq!(c.len(), 1);
        assert!(c[0].contains("Kauai_Labs"), "{c:?}");
        assert!(navx_candidates(&dir.path().join("none")).is_empty());
    }
}
