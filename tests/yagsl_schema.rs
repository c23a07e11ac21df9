//! The YAGSL export against the consumer: every file YAGSL 2026's parser reads
//! (`swervelib/parser/SwerveParser.java` `parseDirectory`: `swervedrive.json`,
//! `modules/pidfproperties.json`, `modules/physicalproperties.json` and each module file
//! `swervedrive.json` lists) is written, and each validates against YAGSL's own JSON Schemas
//! (`Yet-Another-Software-Suite/YAGSL` `vendordep/src/test/resources/schemas/`, read from
//! `../shared/reference/yagsl/`, never copied here; missing files fail under `CI`), for every
//! shipped profile, through the library and through `swerve profile export --out`.

use std::collections::BTreeMap;
use std::path::Path;

use assert_cmd::Command;
use serde_json::Value;
use swerve_bringup::profile::{self, export};

mod support;

const PROFILES: [&str; 4] = [
    "a05annex-mk4-2022",
    "rev-maxswerve-example",
    "redux-mk4i-example",
    "mk4i-kraken-pigeon2",
];

/// YAGSL's four schemas, compiled, or `None` (after saying why) outside CI without `../shared`.
struct Schemas {
    schemas: boon::Schemas,
    index: BTreeMap<&'static str, boon::SchemaIndex>,
}

impl Schemas {
    fn load() -> Option<Self> {
        let mut schemas = boon::Schemas::new();
        let mut compiler = boon::Compiler::new();
        let mut index = BTreeMap::new();
        for name in [
            "swervedrive.json",
            "module.json",
            "physicalproperties.json",
            "pidfproperties.json",
        ] {
            // Missing outside CI: said, and skipped; under CI a failure (support::reference).
            let path = support::reference(&format!("yagsl/{name}"))?;
            let text = std::fs::read_to_string(&path).unwrap();
            let schema: Value = serde_json::from_str(&text).unwrap();
            let url = format!("file:///yagsl/{name}");
            compiler.add_resource(&url, schema).unwrap();
            let i = compiler
                .compile(&url, &mut schemas)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            index.insert(name, i);
        }
        Some(Self { schemas, index })
    }

    /// The schema YAGSL validates `file` (a path inside the deploy directory) with.
    fn for_file(file: &str) -> &'static str {
        match file {
            "swervedrive.json" => "swervedrive.json",
            "modules/physicalproperties.json" => "physicalproperties.json",
            "modules/pidfproperties.json" => "pidfproperties.json",
            f if f.starts_with("modules/") => "module.json",
            f => panic!("unexpected file {f}"),
        }
    }

    /// Every problem of every file, as text (empty when all validate).
    fn problems(&self, files: &BTreeMap<String, Value>) -> Vec<String> {
        let mut out = Vec::new();
        for (file, doc) in files {
            let schema = Self::for_file(file);
            if let Err(e) = self.schemas.validate(doc, self.index[schema]) {
                out.push(format!("{file} against {schema}: {e:#}"));
            }
        }
        out
    }
}

fn load(stem: &str) -> profile::Profile {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("profiles/{stem}.toml"));
    profile::load(&path).unwrap().profile
}

/// The files YAGSL's parser opens must all be there, and nothing else.
fn assert_complete(stem: &str, files: &BTreeMap<String, Value>) {
    let modules = files["swervedrive.json"]["modules"].as_array().unwrap();
    let mut want: Vec<String> = modules
        .iter()
        .map(|m| format!("modules/{}", m.as_str().unwrap()))
        .collect();
    want.extend(
        [
            "swervedrive.json",
            "modules/pidfproperties.json",
            "modules/physicalproperties.json",
        ]
        .map(String::from),
    );
    want.sort();
    let got: Vec<String> = files.keys().cloned().collect();
    assert_eq!(got, want, "{stem}");
}

#[test]
fn every_shipped_profile_exports_what_yagsl_2026_reads_and_its_schemas_accept() {
    let Some(schemas) = Schemas::load() else {
        return;
    };
    for stem in PROFILES {
        let files = export::yagsl(&load(stem)).unwrap();
        assert_complete(stem, &files);
        assert_eq!(files.len(), 7, "{stem}: 4 modules + 3 files");
        let problems = schemas.problems(&files);
        assert!(problems.is_empty(), "{stem}:\n{}", problems.join("\n"));
    }
}

#[test]
fn the_2025_layout_is_what_the_schemas_reject_so_the_validation_is_real() {
    let Some(schemas) = Schemas::load() else {
        return;
    };
    let files = export::yagsl_export(&load(PROFILES[0]), export::YagslFormat::Classic2025)
        .unwrap()
        .files;
    let problems = schemas.problems(&files);
    // The findings: swervedrive.json lacks gyro/gyroInvert, each module lacks
    // absoluteEncoder (and has a null canbus), physicalproperties.json lacks gearing.
    for f in [
        "swervedrive.json",
        "modules/frontleft.json",
        "modules/physicalproperties.json",
    ] {
        assert!(
            problems.iter().any(|p| p.starts_with(f)),
            "{f} should fail: {problems:#?}"
        );
    }
    assert!(!files.contains_key("modules/pidfproperties.json"));
}

#[test]
fn a_pigeon_on_can_and_the_cli_written_directory_validate_too() {
    let Some(schemas) = Schemas::load() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // The redux robot with a Pigeon 2 instead of its Canandgyro.
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("profiles/redux-mk4i-example.toml"),
    )
    .unwrap()
    .replace("kind = \"canandgyro\"", "kind = \"pigeon2\"");
    let prof = dir.path().join("robot.toml");
    std::fs::write(&prof, text).unwrap();
    let out = dir.path().join("src/main/deploy/swerve");
    Command::cargo_bin("swerve")
        .unwrap()
        .args(["profile", "--profile"])
        .arg(&prof)
        .args(["export", "--format", "yagsl", "--out"])
        .arg(&out)
        .assert()
        .success();
    let mut files = BTreeMap::new();
    for rel in [
        "swervedrive.json",
        "modules/frontleft.json",
        "modules/frontright.json",
        "modules/backleft.json",
        "modules/backright.json",
        "modules/physicalproperties.json",
        "modules/pidfproperties.json",
    ] {
        let text = std::fs::read_to_string(out.join(rel)).unwrap();
        files.insert(rel.to_string(), serde_json::from_str(&text).unwrap());
    }
    assert_complete("pigeon", &files);
    assert_eq!(files["swervedrive.json"]["gyro"]["type"], "pigeon2_can");
    let problems = schemas.problems(&files);
    assert!(problems.is_empty(), "{}", problems.join("\n"));
}
