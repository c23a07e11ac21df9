//! `check --report FILE.html`: one self-contained page. Structural tests of the HTML and its
//! SVG, then a render in headless Chromium (Debian's `chromium`, installed by `.ci/run`): the
//! screenshot must not be blank and the page must log no console error.
//!
//! "Not blank" without `DevTools` or an image decoder: a PNG's size measures what is drawn (a
//! blank page compresses to almost nothing), so the report's screenshot must be several times
//! the size of a blank page's taken the same way. Console errors: Chromium with
//! `--enable-logging=stderr --v=0` logs every console message as `INFO:CONSOLE`; a page with a
//! deliberate script error proves the scan sees them. Under `CI` a missing Chromium fails.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("swerve-report-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A failing robot's report (front-left and front-right crossed).
fn failing_report(dir: &Path) -> PathBuf {
    let profile = dir.join("robot.toml");
    std::fs::copy(root().join("profiles/a05annex-mk4-2022.toml"), &profile).unwrap();
    let html = dir.join("report.html");
    let out = Command::new(env!("CARGO_BIN_EXE_swerve"))
        .args(["check", "--sim", "--arm", "--aligned", "--profile"])
        .arg(&profile)
        .arg("--scenario")
        .arg(root().join("tests/scenarios/swapped_corners.toml"))
        .arg("--report")
        .arg(&html)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{out:?}");
    html
}

#[test]
fn the_report_is_self_contained_and_holds_every_part() {
    let dir = tmp("structure");
    let html = std::fs::read_to_string(failing_report(&dir)).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.trim_end().ends_with("</html>"));
    // Nothing fetched, nothing run.
    assert!(!html.contains("<script"), "no scripts");
    for attr in ["src=", "href=", "@import", "url("] {
        assert!(!html.contains(attr), "no external resource: {attr}");
    }
    let without_ns = html.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    assert!(!without_ns.contains("http://") && !without_ns.contains("https://"));
    // The verdict table names the fault and carries the fix.
    assert!(html.contains("swapped_corners between front_left and front_right"));
    assert!(html.contains("corners.front_left.spin_id: 8 → 2"));
    // One step plot per module, each with its four series.
    assert_eq!(html.matches("<svg class=\"step\"").count(), 4);
    for class in ["band", "target", "absolute", "relative"] {
        assert_eq!(
            html.matches(&format!("class=\"{class}\"")).count(),
            4,
            "{class}"
        );
    }
    // The wiring drawing: four corners, the crossed two red, the others green.
    assert_eq!(html.matches("<svg class=\"wiring\"").count(), 1);
    assert_eq!(html.matches("<circle class=\"corner\"").count(), 4);
    for (corner, fill) in [
        ("front_left", "#e53935"),
        ("front_right", "#e53935"),
        ("back_left", "#4caf50"),
        ("back_right", "#4caf50"),
    ] {
        let at = html
            .find(&format!(
                "<circle class=\"corner\" data-corner=\"{corner}\""
            ))
            .unwrap();
        let tag = &html[at..at + html[at..].find("/>").unwrap()];
        assert!(tag.contains(&format!("fill=\"{fill}\"")), "{tag}");
    }
    assert!(html.contains("spin 8 → front_right"));
    // The probe table and the drive directions.
    assert!(html.contains("<table class=\"probe\">") && html.contains("front_left.spin"));
    assert!(html.contains("<h2>Drive direction</h2>"));
    // Balanced SVG elements.
    assert_eq!(html.matches("<svg").count(), html.matches("</svg>").count());
    let _ = std::fs::remove_dir_all(&dir);
}

fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("SWERVE_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            std::env::var_os("PATH").and_then(|paths| {
                std::env::split_paths(&paths)
                    .map(|d| d.join(name))
                    .find(|p| p.is_file())
            })
        })
}

/// Renders `page` headless; returns the screenshot's size and the console lines logged.
fn render(chrome: &Path, page: &Path, dir: &Path, tag: &str) -> (u64, Vec<String>) {
    let profile = dir.join(format!("chrome-{tag}"));
    let shot = dir.join(format!("{tag}.png"));
    let out = Command::new(chrome)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=900,2600",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(out.status.success(), "chromium failed: {out:?}");
    let png = std::fs::read(&shot).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "a PNG");
    let console = String::from_utf8_lossy(&out.stderr)
        .lines()
        .filter(|l| l.contains("CONSOLE") || l.contains("Uncaught"))
        .map(str::to_string)
        .collect();
    (png.len() as u64, console)
}

#[test]
fn the_report_renders_in_headless_chromium_without_console_errors() {
    let Some(chrome) = chromium() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI: Chromium is required (apt-get install chromium) to render the HTML report"
        );
        eprintln!("skipped: no chromium on PATH (not under CI)");
        return;
    };
    let dir = tmp("chromium");
    let report = failing_report(&dir);
    let blank = dir.join("blank.html");
    std::fs::write(&blank, "<!DOCTYPE html><html><body></body></html>\n").unwrap();
    let broken = dir.join("broken.html");
    std::fs::write(
        &broken,
        "<!DOCTYPE html><html><body><p>x</p><script>no_such_function()</script></body></html>\n",
    )
    .unwrap();
    // The scan sees a console error when there is one.
    let (_, errors) = render(&chrome, &broken, &dir, "broken");
    assert!(
        errors.iter().any(|l| l.contains("no_such_function")),
        "{errors:?}"
    );
    let (blank_size, _) = render(&chrome, &blank, &dir, "blank");
    let (size, console) = render(&chrome, &report, &dir, "report");
    assert!(console.is_empty(), "console: {console:?}");
    assert!(
        size > 5 * blank_size,
        "the screenshot looks blank: {size} bytes against a blank page's {blank_size}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
