//! The segments interchange format: every document the CLI writes validates against
//! `docs/segments.schema.json` (checked by Python's `jsonschema`, which `.ci/run` installs),
//! states its version and conventions and hashes its source; what the CLI reads is checked
//! (a newer version or another format is refused in one line).

mod common;

use std::path::Path;
use std::process::Command;

fn validate(docs: &[&Path]) -> Option<std::process::Output> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new("python3")
        .arg(root.join("tests/tools/validate_schema.py"))
        .arg(root.join("docs/segments.schema.json"))
        .args(docs)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    if err.contains("No module named 'jsonschema'") {
        if std::env::var_os("MOCAP_SEG_REQUIRE_SHARED").is_some() {
            panic!("Python's jsonschema is missing in CI");
        }
        eprintln!("SKIPPED: Python's jsonschema is missing");
        return None;
    }
    Some(out)
}

#[test]
fn every_document_the_cli_writes_validates_against_the_schema() {
    let dir = std::env::temp_dir().join(format!("mocap-seg-schema-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (one, many, cut) = (dir.join("one.json"), dir.join("many.json"), dir.join("cut"));
    let take = "assets/test_mocapbank.bvh";
    assert!(common::run(&["segment", take, "-o", one.to_str().unwrap()]).status.success());
    assert!(common::run(&["segment", take, "--levels", "4,1.5", "-o", many.to_str().unwrap()]).status.success());
    assert!(common::run(&["cut", take, "--out", cut.to_str().unwrap()]).status.success());
    let fbx_cut = dir.join("fbx_cut");
    let seed = "tests/fuzz_corpus/seed.fbx";
    assert!(common::run(&["cut", seed, "--out", fbx_cut.to_str().unwrap(), "--window", "0.2"]).status.success());
    let docs = [one.as_path(), many.as_path(), &cut.join("segments.json"), &fbx_cut.join("segments.json")];
    // the source hash is the file's
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&one).unwrap()).unwrap();
    let want = String::from_utf8(Command::new("sha256sum").arg(take).output().unwrap().stdout).unwrap();
    assert_eq!(v["source"]["sha256"].as_str(), want.split_whitespace().next(), "sha256 of {take}");
    if let Some(out) = validate(&docs) {
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stdout));
    }
    // the schema is not a rubber stamp: a document with an exclusive end given as a string
    // or a newer version fails it
    let mut broken = v.clone();
    broken["segments"][0]["end_frame"] = serde_json::json!("153");
    let b = dir.join("broken.json");
    std::fs::write(&b, broken.to_string()).unwrap();
    if let Some(out) = validate(&[&b]) {
        assert!(!out.status.success() && String::from_utf8_lossy(&out.stdout).contains("end_frame"));
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn what_the_cli_reads_is_checked() {
    let dir = std::env::temp_dir().join(format!("mocap-seg-schema-read-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let newer = dir.join("newer.json");
    std::fs::write(&newer, r#"{"format": "mocap-seg segments", "version": 2, "boundaries": [{"time": 1.0}]}"#).unwrap();
    let other = dir.join("other.json");
    std::fs::write(&other, r#"{"format": "something else", "boundaries": [{"time": 1.0}]}"#).unwrap();
    let take = "assets/test_mocapbank.bvh";
    for (file, want) in
        [(&newer, "version 2 is newer than this build reads (1)"), (&other, "not a mocap-seg segments document")]
    {
        let out = dir.join("out");
        let o = common::run(&["cut", take, "--out", out.to_str().unwrap(), "--boundaries", file.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(want) && err.contains(file.to_str().unwrap()) && err.trim().lines().count() == 1, "{err}");
        let o = common::run(&["eval", take, "--labels", file.to_str().unwrap()]);
        assert!(
            !o.status.success() && String::from_utf8_lossy(&o.stderr).contains(want),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    // documents of before the format field still read (version 1 implied)
    let old = dir.join("old.json");
    std::fs::write(&old, r#"{"boundaries": [{"time": 5.1}]}"#).unwrap();
    let out = dir.join("old_out");
    assert!(
        common::run(&["cut", take, "--out", out.to_str().unwrap(), "--boundaries", old.to_str().unwrap()])
            .status
            .success()
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// What the CLI writes reads back through the library's document types as the same
/// document: read and written again, `segment` (one level and several), `--curves`, and a
/// cut's `segments.json` come out byte for byte as they went in.
#[test]
fn every_document_reads_back_and_writes_again_byte_for_byte() {
    use bevy_mocap_seg::document::AnyDocument;
    let dir = std::env::temp_dir().join(format!("mocap-seg-schema-roundtrip-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let take = "assets/test_mocapbank.bvh";
    let mut texts = Vec::new();
    for args in [
        vec!["segment", take],
        vec!["segment", take, "--levels", "2,6", "--curves"],
        vec!["segment", take, "--method", "paper", "--window", "4"],
    ] {
        let o = common::run(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        texts.push(String::from_utf8(o.stdout).unwrap());
    }
    let o = common::run(&["cut", take, "--out", dir.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    texts.push(std::fs::read_to_string(dir.join("segments.json")).unwrap());
    for (k, text) in texts.iter().enumerate() {
        let again = match AnyDocument::from_json(text).unwrap_or_else(|e| panic!("document {k}: {e}")) {
            AnyDocument::Segments(d) => {
                assert_eq!(d.levels.len(), if k == 1 { 2 } else { 1 }, "document {k}");
                assert!(d.levels.iter().enumerate().all(|(l, lv)| lv.boundaries.iter().all(|b| b.level == l)));
                d.to_json_text()
            }
            AnyDocument::Cut(c) => {
                assert_eq!(k, 3, "only the cut's index is a cut index");
                c.to_json_text()
            }
        };
        assert_eq!(&again, text, "document {k} does not write back as read");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
