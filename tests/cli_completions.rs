//! `swerve completions SHELL` and `swerve man`: the generated completion scripts parse in their
//! shells (`bash -n`, `zsh -n`; CI installs zsh, so there a missing shell is a failure) and
//! complete what `--help` lists; the man pages come out one per subcommand.

use std::process::Command as Process;

use assert_cmd::Command;

fn swerve() -> Command {
    Command::cargo_bin("swerve").unwrap()
}

fn script(shell: &str) -> String {
    let out = swerve().args(["completions", shell]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "completions {shell}");
    let s = String::from_utf8(out.stdout).unwrap();
    assert!(s.contains("doctor"), "{shell}: no doctor subcommand");
    assert!(
        s.contains("gyro-port"),
        "{shell}: no doctor --gyro-port flag"
    );
    s
}

/// Whether `shell` can run here; under CI it must.
fn have(shell: &str) -> bool {
    let ok = Process::new(shell)
        .args(["-c", "exit 0"])
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        assert!(
            std::env::var_os("CI").is_none(),
            "{shell} is not installed, and CI must check its completions (.ci/run installs it)"
        );
        eprintln!("SKIPPED: no {shell} here to parse its completion script");
    }
    ok
}

fn parses(shell: &str, text: &str) {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join(format!("swerve.{shell}"));
    std::fs::write(&f, text).unwrap();
    let out = Process::new(shell).arg("-n").arg(&f).output().unwrap();
    assert!(
        out.status.success(),
        "{shell} -n rejects the script: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn bash_completion_parses_and_completes_subcommands_and_flags() {
    let s = script("bash");
    if !have("bash") {
        return;
    }
    parses("bash", &s);
    // Loaded into bash, it completes `swerve do` to doctor and `swerve doctor --gy` to the flag.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("swerve.bash");
    std::fs::write(&f, &s).unwrap();
    let ask = |words: &str, cword: usize| {
        let cmd = format!(
            "source '{}'; COMP_WORDS=({words}); COMP_CWORD={cword}; \
             _swerve swerve \"${{COMP_WORDS[$COMP_CWORD]}}\" \"${{COMP_WORDS[$COMP_CWORD-1]}}\"; \
             printf '%s\\n' \"${{COMPREPLY[@]}}\"",
            f.display()
        );
        let out = Process::new("bash").args(["-c", &cmd]).output().unwrap();
        String::from_utf8(out.stdout).unwrap()
    };
    let subs = ask("swerve do", 1);
    assert!(subs.lines().any(|l| l == "doctor"), "{subs}");
    let flags = ask("swerve doctor --gy", 2);
    assert!(flags.lines().any(|l| l == "--gyro-port"), "{flags}");
}

#[test]
fn zsh_completion_parses() {
    let s = script("zsh");
    assert!(s.starts_with("#compdef swerve"), "zsh needs #compdef first");
    if have("zsh") {
        parses("zsh", &s);
    }
}

#[test]
fn fish_and_powershell_completions_are_generated() {
    let fish = script("fish");
    assert!(fish.contains("complete -c swerve"), "{fish}");
    let ps = script("powershell");
    assert!(ps.contains("Register-ArgumentCompleter"), "{ps}");
    // An unknown shell is a usage error.
    let out = swerve().args(["completions", "tcsh"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn man_pages_one_per_subcommand() {
    let dir = tempfile::tempdir().unwrap();
    let out = swerve()
        .args(["man", "--out"])
        .arg(dir.path().join("man1"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let man1 = dir.path().join("man1");
    for page in [
        "swerve.1",
        "swerve-doctor.1",
        "swerve-probe.1",
        "swerve-profile-new.1",
        "swerve-kinematics-ik.1",
        "swerve-completions.1",
    ] {
        let text =
            std::fs::read_to_string(man1.join(page)).unwrap_or_else(|e| panic!("{page}: {e}"));
        let name = page.trim_end_matches(".1");
        assert!(
            text.lines()
                .any(|l| l.starts_with(&format!(".TH {name} 1"))),
            "{page} has no .TH {name} 1 line"
        );
    }
    let doctor = std::fs::read_to_string(man1.join("swerve-doctor.1")).unwrap();
    assert!(doctor.contains("txqueuelen") && doctor.contains("CAP_NET_ADMIN"));
    // Without --out: swerve(1) on stdout, listing the subcommands.
    let out = swerve().arg("man").output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let page = String::from_utf8(out.stdout).unwrap();
    assert!(page.contains(".TH swerve 1"), "{page}");
    assert!(page.contains("doctor"), "{page}");
}
