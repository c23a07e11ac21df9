//! Issue 17, item 7: a parser fuzz harness on the stable toolchain, run by `cargo test`.
//!
//! Mutation fuzzing from real inputs (the shipped profiles, every scenario in tests/scenarios/,
//! the check plan example, a drive script, candump lines): each round flips, inserts, deletes or
//! duplicates bytes, or splices in a hostile token (`nan`, `1e300`, 301 digits, a BOM, invalid
//! UTF-8, a 5000-character word), then runs the input through the same path the tool does — the
//! bounded reader's checks (size, UTF-8, line length), then the parser. Asserted for every
//! input: no panic, and a refusal is short (it names the place and quotes at most an excerpt).
//!
//! Deterministic (a fixed seed per target) and bounded: `ROUNDS` mutations per target, or
//! `BUDGET` of wall time per target if the machine is slow, whichever comes first. `fuzz/`
//! holds the cargo-fuzz (nightly) targets for longer runs.

use std::path::Path;
use std::time::{Duration, Instant};

use swerve_bringup::bringup::check::{PLAN_EXAMPLE, Plan};
use swerve_bringup::bringup::drive::Script;
use swerve_bringup::input::file::{self, FileKind};
use swerve_bringup::profile;
use swerve_bringup::sim::Scenario;

const ROUNDS: usize = 1500;
const BUDGET: Duration = Duration::from_secs(20);
/// The longest refusal: a sentence with a place and an excerpt, never the input.
const MAX_MESSAGE: usize = 600;

/// xorshift64*: small, deterministic, good enough to pick mutations.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn tokens() -> Vec<Vec<u8>> {
    let mut t: Vec<Vec<u8>> = [
        "nan",
        "+inf",
        "-inf",
        "1e300",
        "-1e300",
        "1e-300",
        "0",
        "-1",
        "\"\"",
        "=",
        "\n",
        "\r\n",
        "#",
        "[",
        "]",
        "[[fault]]\n",
        "{",
        "}",
        ",",
        ".",
        "\"",
        "'",
        "-",
        "@",
        "drive",
        "quit",
        "#R",
        "(1.5)",
        " can0 ",
        "9223372036854775808",
    ]
    .iter()
    .map(|s| s.as_bytes().to_vec())
    .collect();
    t.push("9".repeat(301).into_bytes());
    t.push("k".repeat(5000).into_bytes());
    t.push("k".repeat(1000).into_bytes());
    t.push(format!("\"{}\"", "s".repeat(1000)).into_bytes());
    t.push(vec![0xef, 0xbb, 0xbf]);
    t.push(vec![0xff]);
    t.push(vec![0xc3]);
    t.push(vec![0]);
    t
}

fn mutate(rng: &mut Rng, seed: &[u8], tokens: &[Vec<u8>]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for _ in 0..=rng.below(4) {
        let at = rng.below(b.len() + 1);
        match rng.below(6) {
            0 if !b.is_empty() => {
                let i = at.min(b.len() - 1);
                b[i] ^= 1 << rng.below(8);
            }
            1 => b.insert(at, rng.next() as u8),
            2 if !b.is_empty() => {
                let end = (at + rng.below(16)).min(b.len());
                b.drain(at.min(end)..end);
            }
            3 if !b.is_empty() => {
                let start = at.min(b.len() - 1);
                let end = (start + rng.below(64)).min(b.len());
                let chunk = b[start..end].to_vec();
                let to = rng.below(b.len() + 1);
                b.splice(to..to, chunk);
            }
            _ => {
                let tok = &tokens[rng.below(tokens.len())];
                b.splice(at..at, tok.iter().copied());
            }
        }
    }
    b
}

/// Runs `target` on mutations of `seeds`; returns how many inputs it saw.
fn fuzz(name: &str, seed: u64, seeds: &[Vec<u8>], kind: &FileKind, target: &dyn Fn(&str)) -> usize {
    let toks = tokens();
    let mut rng = Rng(seed);
    let start = Instant::now();
    let mut n = 0;
    // The seeds themselves first: they must pass the reader.
    for s in seeds {
        let text = file::check_text(s.clone(), name, kind).expect("a seed is a valid file");
        target(&text);
    }
    while n < ROUNDS && start.elapsed() < BUDGET {
        let pick = rng.below(seeds.len());
        let input = mutate(&mut rng, &seeds[pick], &toks);
        n += 1;
        match file::check_text(input, name, kind) {
            Ok(text) => target(&text),
            Err(e) => {
                assert!(e.message.starts_with(name), "{}", e.message);
                assert!(e.message.len() <= MAX_MESSAGE, "{}", e.message);
            }
        }
    }
    n
}

fn short(what: &str, m: &str) {
    assert!(
        m.len() <= MAX_MESSAGE,
        "{what}: a {}-byte refusal: {}…",
        m.len(),
        m.chars().take(300).collect::<String>()
    );
}

fn dir_files(rel: &str, ext: &str) -> Vec<Vec<u8>> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(rel);
    let mut out: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    out.sort();
    out.iter().map(|p| std::fs::read(p).unwrap()).collect()
}

#[test]
fn fuzz_profile_parser() {
    let seeds = dir_files("profiles", "toml");
    let n = fuzz("p.toml", 0x5eed_0001, &seeds, &file::PROFILE, &|text| {
        let (p, report) = profile::check_text(text, "p.toml");
        if p.is_none() {
            assert!(report.has_errors());
        }
        for d in report.to_json() {
            short("profile diagnostic", &d.message);
            // The rendered snippet shows at most a window of a long line.
            assert!(d.rendered.len() <= 4 * MAX_MESSAGE, "{}", d.rendered);
        }
    });
    assert!(n > 0);
}

#[test]
fn fuzz_scenario_parser() {
    let seeds = dir_files("tests/scenarios", "toml");
    let n = fuzz("sc.toml", 0x5eed_0002, &seeds, &file::SCENARIO, &|text| {
        if let Err(e) = Scenario::parse("sc.toml", text) {
            let m = e.to_string();
            assert!(m.starts_with("sc.toml"), "{m}");
            short("scenario", &m);
        }
    });
    assert!(n > 0);
}

#[test]
fn fuzz_plan_parser() {
    let seeds = vec![
        PLAN_EXAMPLE.as_bytes().to_vec(),
        b"checks = [\"probe\"]\n[probe]\nlisten_s = 2.2\n".to_vec(),
    ];
    let n = fuzz("plan.toml", 0x5eed_0003, &seeds, &file::PLAN, &|text| {
        if let Err(m) = Plan::parse(text, "plan.toml") {
            assert!(m.starts_with("plan.toml"), "{m}");
            short("plan", &m);
        }
    });
    assert!(n > 0);
}

#[test]
fn fuzz_script_parser() {
    let seeds = vec![
        b"# a script\n0 arm\n0.5 drive 0.3 0 0\n1.5 drive 0 -0.2 0.1 # turn\n2 field-relative\n2.5 stop\n3 reset-pose\n3.5 disarm\n4 quit\n"
            .to_vec(),
        b"0 estop\n1 robot-relative\n".to_vec(),
    ];
    let n = fuzz("s.txt", 0x5eed_0004, &seeds, &file::SCRIPT, &|text| {
        if let Err(m) = Script::parse(text, "s.txt") {
            assert!(m.starts_with("s.txt:"), "{m}");
            short("script", &m);
        }
    });
    assert!(n > 0);
}

#[test]
fn fuzz_candump_lines() {
    let seeds = vec![
        b"(1699999999.123456) can0 02051841#0011223344556677\n(1699999999.200000) can0 02052601#R8 T\n(1.5) vcan0 123#\n(2.0) can0 20000080#0000000000000000\n(3.0) can0 1FFFFFFF#DEADBEEF R\n# comment\n"
            .to_vec(),
    ];
    let kind = FileKind {
        what: "candump log",
        max_bytes: 1 << 20,
        max_line: file::CANDUMP_LINE_MAX,
    };
    let n = fuzz("log", 0x5eed_0005, &seeds, &kind, &|text| {
        let mut r = swerve_bringup::can::LogReader::new(text.as_bytes(), "log");
        loop {
            match r.next_record() {
                Ok(Some(_)) => {}
                Ok(None) => break,
                Err(e) => {
                    let m = e.to_string();
                    assert!(m.starts_with("log:"), "{m}");
                    short("candump", &m);
                }
            }
        }
    });
    assert!(n > 0);
}

/// Bytes the reader never sees as text (not UTF-8, a line too long) are refused by the log
/// reader itself, line by line, without stopping the stream.
#[test]
fn fuzz_candump_bytes_through_the_reader() {
    let toks = tokens();
    let mut rng = Rng(0x5eed_0006);
    let seed = b"(1.0) can0 02051841#0011\n(2.0) can0 123#R\n".to_vec();
    for _ in 0..ROUNDS {
        let input = mutate(&mut rng, &seed, &toks);
        let mut r = swerve_bringup::can::LogReader::new(&input[..], "log");
        let mut guard = 0;
        loop {
            guard += 1;
            assert!(guard < 100_000, "the reader does not advance");
            match r.next_record() {
                Ok(Some(_)) => {}
                Ok(None) => break,
                Err(e) => short("candump bytes", &e.to_string()),
            }
        }
    }
}
