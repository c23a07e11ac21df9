//! Finding a USB serial device by its USB vendor and product IDs, from sysfs (no `libudev`).
//!
//! For every `/sys/class/tty/NAME`, `NAME/device` is the USB *interface* the tty belongs to and
//! `NAME/device/..` the USB *device*, whose `idVendor`, `idProduct`, `manufacturer` and `product`
//! files describe it (Linux `Documentation/ABI/stable/sysfs-bus-usb`). A match is `/dev/NAME`.

use std::path::{Path, PathBuf};

use super::SerialError;

/// A USB serial port that matched.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Found {
    /// `/dev/NAME`.
    pub port: PathBuf,
    /// The USB device's product string, when it has one.
    pub product: Option<String>,
    /// The USB device's serial-number string, when it has one.
    pub serial: Option<String>,
}

fn read_trimmed(p: &Path) -> Option<String> {
    std::fs::read_to_string(p)
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
}

/// Every tty under `sysfs` (normally `/sys`) whose USB device is `vendor:product` (hex, as
/// sysfs writes them: `0483`, `5740`), sorted by port name.
#[must_use]
pub fn find_usb_ttys(sysfs: &Path, vendor: &str, product: &str) -> Vec<Found> {
    let Ok(entries) = std::fs::read_dir(sysfs.join("class/tty")) else {
        return Vec::new();
    };
    let mut found: Vec<Found> = entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            // `device/..`: path resolution follows the `device` link, then goes to its parent.
            let usb = e.path().join("device/..");
            let id = |f: &str| read_trimmed(&usb.join(f)).map(|s| s.to_ascii_lowercase());
            (id("idVendor")? == vendor.to_ascii_lowercase()
                && id("idProduct")? == product.to_ascii_lowercase())
            .then(|| Found {
                port: PathBuf::from("/dev").join(&name),
                product: read_trimmed(&usb.join("product")),
                serial: read_trimmed(&usb.join("serial")),
            })
        })
        .collect();
    found.sort_by(|a, b| a.port.cmp(&b.port));
    found
}

/// Exactly one matching port, or an error that says how many were found and what to do.
/// `what` names the device in messages ("navX"), `key` the setting that picks a port.
pub fn find_one(
    sysfs: &Path,
    vendor: &str,
    product: &str,
    what: &str,
    key: &str,
) -> Result<Found, SerialError> {
    let mut all = find_usb_ttys(sysfs, vendor, product);
    match all.len() {
        1 => Ok(all.remove(0)),
        0 => Err(SerialError::Discover(format!(
            "no {what} found: no serial port under {}/class/tty belongs to a USB device \
             {vendor}:{product}; is it plugged in (`lsusb` lists it)? Or set `{key}` to its port",
            sysfs.display()
        ))),
        n => Err(SerialError::Discover(format!(
            "{n} USB devices {vendor}:{product} found ({}): set `{key}` to the {what}'s port",
            all.iter()
                .map(|f| match &f.product {
                    Some(p) => format!("{} \"{p}\"", f.port.display()),
                    None => f.port.display().to_string(),
                })
                .collect::<Vec<_>>()
                .join(", ")
        ))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fake sysfs: `class/tty/NAME/device` links to a USB interface directory whose parent is
    /// the USB device with its id files, as the kernel lays it out.
    fn fake(root: &Path, name: &str, bus: &str, vid: &str, pid: &str, product: &str) {
        let dev = root.join("devices/pci0000:00/usb1").join(bus);
        let intf = dev.join(format!("{bus}:1.0"));
        std::fs::create_dir_all(&intf).unwrap();
        std::fs::write(dev.join("idVendor"), format!("{vid}\n")).unwrap();
        std::fs::write(dev.join("idProduct"), format!("{pid}\n")).unwrap();
        std::fs::write(dev.join("product"), format!("{product}\n")).unwrap();
        let tty = root.join("class/tty").join(name);
        std::fs::create_dir_all(&tty).unwrap();
        std::os::unix::fs::symlink(&intf, tty.join("device")).unwrap();
    }

    #[test]
    fn finds_the_navx_by_its_usb_ids_and_says_when_none_or_several() {
        let root = tempfile::tempdir().unwrap();
        let r = root.path();
        // ttyS0 has no USB device at all.
        std::fs::create_dir_all(r.join("class/tty/ttyS0")).unwrap();
        fake(r, "ttyACM1", "1-2", "2341", "0043", "Arduino Uno");
        let e = find_one(r, "0483", "5740", "navX", "gyro.port").unwrap_err();
        assert!(e.to_string().contains("no navX found"), "{e}");
        assert!(e.to_string().contains("gyro.port"), "{e}");
        fake(
            r,
            "ttyACM0",
            "1-1",
            "0483",
            "5740",
            "STM32 Virtual ComPort (Kauai Labs)",
        );
        let f = find_one(r, "0483", "5740", "navX", "gyro.port").unwrap();
        assert_eq!(f.port, PathBuf::from("/dev/ttyACM0"));
        assert_eq!(
            f.product.as_deref(),
            Some("STM32 Virtual ComPort (Kauai Labs)")
        );
        fake(r, "ttyACM3", "1-3", "0483", "5740", "STM32 Virtual ComPort");
        let e = find_one(r, "0483", "5740", "navX", "gyro.port").unwrap_err();
        let m = e.to_string();
        assert!(m.starts_with("2 USB devices 0483:5740"), "{m}");
        assert!(
            m.contains("/dev/ttyACM0 \"STM32 Virtual ComPort (Kauai Labs)\""),
            "{m}"
        );
        assert!(m.contains("/dev/ttyACM3"), "{m}");
    }
}
