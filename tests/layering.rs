//! The architecture of `src/lib.rs`, enforced: each layer depends only on the layers below it,
//! only `can` touches the `socketcan` crate, and the library layers never print (the faces do).
//!
//! The layer table below is the one in `src/lib.rs`'s module docs. A new top-level module must be
//! added to it (the test fails until it is), which is the moment to decide where it sits.
//!
//! What counts as a dependency: a `crate::name` path (also inside `use crate::{a, b::c}` groups)
//! in code, outside comments and string literals, before the file's first `#[cfg(test)]` (unit
//! tests may reach upwards to build their fixtures).

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

/// Top-level modules of the library, lowest first, with their rank. Modules of equal rank sit
/// beside each other and may not use each other either, unless listed in [`BESIDE_OK`].
const LAYERS: &[(&str, u8)] = &[
    // How input enters (ranges, bounded reads): the bottom, beside the math.
    ("input", 0),
    ("swerve", 0),
    ("can", 1),
    // Serial ports beside CAN: a transport (the navX's), neither uses the other.
    ("serial", 1),
    ("devices", 2),
    ("profile", 3),
    ("sim", 4),
    ("bringup", 5),
    ("tui", 6),
    ("cli", 7),
];

/// Same-rank pairs (user, used) that are allowed.
const BESIDE_OK: &[(&str, &str)] = &[];

/// Layers that must not print to stdout/stderr (they return reports; the faces print).
const QUIET: &[&str] = &[
    "input", "swerve", "can", "serial", "devices", "profile", "sim", "bringup",
];

fn src() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src")
}

fn rank(name: &str) -> Option<u8> {
    LAYERS.iter().find(|(n, _)| *n == name).map(|(_, r)| *r)
}

/// Every `.rs` file of a top-level module: `src/NAME.rs` and everything under `src/NAME/`.
fn files_of(module: &str) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let single = src().join(format!("{module}.rs"));
    if single.is_file() {
        out.push(single);
    }
    let mut stack = vec![src().join(module)];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = fs::read_dir(&dir) else {
            continue;
        };
        for e in entries {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The file's code before its first `#[cfg(test)]`, with comments and string/char literals
/// blanked out (newlines kept, so line numbers stay right).
fn code_of(text: &str) -> String {
    let cut = text.find("#[cfg(test)]").unwrap_or(text.len());
    let b = &text.as_bytes()[..cut];
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                let mut depth = 0usize;
                while i < b.len() {
                    if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
                        depth += 1;
                        i += 2;
                    } else if b[i] == b'*' && b.get(i + 1) == Some(&b'/') {
                        depth -= 1;
                        i += 2;
                        if depth == 0 {
                            break;
                        }
                    } else {
                        if b[i] == b'\n' {
                            out.push(b'\n');
                        }
                        i += 1;
                    }
                }
            }
            b'r' if matches!(b.get(i + 1), Some(b'"' | b'#'))
                && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')) =>
            {
                if let Some(end) = raw_string_end(b, i, &mut out) {
                    out.push(b' ');
                    i = end;
                } else {
                    out.push(b[i]);
                    i += 1;
                }
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    if b[i] == b'\\' {
                        i += 1;
                    }
                    if i < b.len() && b[i] == b'\n' {
                        out.push(b'\n');
                    }
                    i += 1;
                }
                i += 1;
                out.push(b' ');
            }
            b'\'' if b.get(i + 2) == Some(&b'\'') || b.get(i + 1) == Some(&b'\\') => {
                // a char literal ('x', '\n', '\''); lifetimes ('a) are left alone
                i += 1;
                if b[i] == b'\\' {
                    i += 1;
                }
                while i < b.len() && b[i] != b'\'' {
                    i += 1;
                }
                i += 1;
                out.push(b' ');
            }
            c => {
                out.push(c);
                i += 1;
            }
        }
    }
    String::from_utf8(out).unwrap()
}

/// If a raw string literal (`r"…"`, `r#"…"#`) starts at `i`, the index just past it; newlines
/// inside it are copied to `out`.
fn raw_string_end(b: &[u8], i: usize, out: &mut Vec<u8>) -> Option<usize> {
    let mut j = i + 1;
    let mut hashes = 0;
    while b.get(j) == Some(&b'#') {
        hashes += 1;
        j += 1;
    }
    if b.get(j) != Some(&b'"') {
        return None;
    }
    j += 1;
    while j < b.len() {
        if b[j] == b'"' && b[j + 1..].iter().take(hashes).all(|&c| c == b'#') {
            return Some(j + 1 + hashes);
        }
        if b[j] == b'\n' {
            out.push(b'\n');
        }
        j += 1;
    }
    Some(j)
}

/// The top-level modules a piece of code names through `crate::`, with 1-based line numbers.
fn crate_refs(code: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (n, line) in code.lines().enumerate() {
        let mut rest = line;
        while let Some(at) = rest.find("crate::") {
            let before = &rest[..at];
            rest = &rest[at + "crate::".len()..];
            // `$crate::` inside macros and `foo_crate::` are not ours
            if before.ends_with('$') || before.ends_with(|c: char| c.is_alphanumeric() || c == '_')
            {
                continue;
            }
            let rest_trim = rest.trim_start();
            if let Some(group) = rest_trim.strip_prefix('{') {
                // use crate::{a, b::{c, d}, e}: the top-level names of the group
                let mut depth = 0;
                let mut item = String::new();
                let mut first_of_item = true;
                for ch in group.chars() {
                    match ch {
                        '{' => depth += 1,
                        '}' if depth == 0 => break,
                        '}' => depth -= 1,
                        ',' if depth == 0 => {
                            first_of_item = true;
                            if !item.is_empty() {
                                out.push((n + 1, std::mem::take(&mut item)));
                            }
                        }
                        c if depth == 0 && first_of_item => {
                            if c.is_alphanumeric() || c == '_' {
                                item.push(c);
                            } else if !item.is_empty() {
                                first_of_item = false;
                            }
                        }
                        _ => {}
                    }
                }
                if !item.is_empty() {
                    out.push((n + 1, item));
                }
                // a group spanning lines is rare here; `cargo fmt` keeps `use crate::{` groups
                // with their first names on the same line, and later lines have no `crate::`
            } else {
                let name: String = rest_trim
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if !name.is_empty() {
                    out.push((n + 1, name));
                }
            }
        }
    }
    out
}

fn rel(p: &Path) -> String {
    p.strip_prefix(env!("CARGO_MANIFEST_DIR"))
        .unwrap_or(p)
        .display()
        .to_string()
}

/// `pub mod x;` lines of `src/lib.rs`.
fn lib_modules() -> BTreeSet<String> {
    fs::read_to_string(src().join("lib.rs"))
        .unwrap()
        .lines()
        .filter_map(|l| {
            let l = l.trim();
            let l = l
                .strip_prefix("pub mod ")
                .or_else(|| l.strip_prefix("mod "))?;
            Some(l.trim_end_matches(';').trim().to_string())
        })
        .collect()
}

#[test]
fn every_top_level_module_has_a_place_in_the_layer_table() {
    let mods = lib_modules();
    assert!(mods.len() >= 8, "src/lib.rs lists {mods:?}");
    let unknown: Vec<_> = mods.iter().filter(|m| rank(m).is_none()).collect();
    assert!(
        unknown.is_empty(),
        "top-level modules {unknown:?} are not in tests/layering.rs's LAYERS: decide their layer \
         (and say it in src/lib.rs's docs)"
    );
}

#[test]
fn each_layer_uses_only_the_layers_below_it() {
    let mut problems = Vec::new();
    let mut refs_seen = 0;
    for (module, r) in LAYERS {
        let files = files_of(module);
        assert!(!files.is_empty(), "no source files for layer {module}");
        for f in files {
            let code = code_of(&fs::read_to_string(&f).unwrap());
            for (line, used) in crate_refs(&code) {
                refs_seen += 1;
                if used == *module {
                    continue;
                }
                let Some(ur) = rank(&used) else {
                    problems.push(format!("{}:{line}: crate::{used} is not a layer", rel(&f)));
                    continue;
                };
                let beside_ok = BESIDE_OK.contains(&(module, used.as_str()));
                if ur > *r || (ur == *r && !beside_ok) {
                    problems.push(format!(
                        "{}:{line}: layer `{module}` uses `{used}`, which is not below it",
                        rel(&f)
                    ));
                }
            }
        }
    }
    assert!(
        refs_seen > 50,
        "found only {refs_seen} crate:: paths: is the scanner broken?"
    );
    assert!(
        problems.is_empty(),
        "layering broken:\n{}",
        problems.join("\n")
    );
}

/// Where `krate::` is named (not as `x::krate::` or `mykrate::`), inside `home` and outside it.
fn uses_of(krate: &str, home: &str) -> (usize, Vec<String>) {
    let needle = format!("{krate}::");
    let mut problems = Vec::new();
    let mut at_home = 0;
    for (module, _) in LAYERS {
        for f in files_of(module) {
            let code = code_of(&fs::read_to_string(&f).unwrap());
            for (n, line) in code.lines().enumerate() {
                let mut rest = line;
                while let Some(at) = rest.find(&needle) {
                    let before = &rest[..at];
                    rest = &rest[at + 1..];
                    if before.ends_with("::")
                        || before.ends_with(|c: char| c.is_alphanumeric() || c == '_')
                    {
                        continue;
                    }
                    if *module == home {
                        at_home += 1;
                    } else {
                        problems.push(format!("{}:{}: {}", rel(&f), n + 1, line.trim()));
                    }
                }
            }
        }
    }
    (at_home, problems)
}

#[test]
fn only_the_can_layer_uses_the_socketcan_crate() {
    let (in_can, problems) = uses_of("socketcan", "can");
    assert!(
        in_can > 0,
        "the can layer no longer names socketcan: is the scanner broken?"
    );
    assert!(
        problems.is_empty(),
        "socketcan outside src/can:\n{}",
        problems.join("\n")
    );
}

#[test]
fn only_the_serial_layer_uses_rustix() {
    // Termios, ptys and poll are the serial transport's business (src/serial/).
    let (in_serial, problems) = uses_of("rustix", "serial");
    assert!(
        in_serial > 0,
        "the serial layer no longer names rustix: is the scanner broken?"
    );
    assert!(
        problems.is_empty(),
        "rustix outside src/serial:\n{}",
        problems.join("\n")
    );
}

#[test]
fn library_layers_do_not_print() {
    let mut problems = Vec::new();
    for module in QUIET {
        for f in files_of(module) {
            let code = code_of(&fs::read_to_string(&f).unwrap());
            for (n, line) in code.lines().enumerate() {
                for mac in ["println!", "eprintln!", "print!", "eprint!", "dbg!"] {
                    let hit = line.match_indices(mac).any(|(at, _)| {
                        !line[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_')
                    });
                    if hit {
                        problems.push(format!("{}:{}: {}", rel(&f), n + 1, line.trim()));
                    }
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "printing in a library layer:\n{}",
        problems.join("\n")
    );
}

// The scanner itself, on code whose answers are known.
#[test]
fn scanner_finds_paths_in_code_and_groups_but_not_in_comments_or_strings() {
    let code = code_of(
        "use crate::can::Bus;\n\
         use crate::{devices::rev, profile, sim::{self, Scenario}};\n\
         // crate::cli in a comment\n\
         /// [`crate::tui`] in a doc link\n\
         let s = \"crate::bringup in a string\";\n\
         let r = r#\"crate::bringup in a raw string\"#;\n\
         let c = '\"'; let x = crate::swerve::geometry::wrap_pi(1.0);\n\
         macro_rules! m { () => { $crate::can::Frame } }\n",
    );
    let got: Vec<_> = crate_refs(&code);
    assert_eq!(
        got,
        vec![
            (1, "can".to_string()),
            (2, "devices".to_string()),
            (2, "profile".to_string()),
            (2, "sim".to_string()),
            (7, "swerve".to_string()),
        ]
    );
}

#[test]
fn scanner_stops_at_the_unit_tests() {
    let code = code_of("use crate::can::Bus;\n#[cfg(test)]\nmod tests { use crate::cli::run; }\n");
    assert_eq!(crate_refs(&code), vec![(1, "can".to_string())]);
}
