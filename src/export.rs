//! Results as JSON (the shape `mocap-seg segment` prints) and CSV (one row per boundary).

use crate::analysis::{Analysis, LevelAnalysis};
use crate::motion::Format;
use serde_json::{Value, json};
use std::fmt::Write as _;

/// Writes `bytes` to `path`. Without `overwrite` the file must not exist: it is created
/// atomically with `create_new`, so a file that appears between a check and the write is
/// never replaced either.
pub fn write_file(path: &std::path::Path, bytes: &[u8], overwrite: bool) -> std::io::Result<()> {
    use std::io::Write;
    if overwrite {
        return std::fs::write(path, bytes);
    }
    let mut f = std::fs::OpenOptions::new().write(true).create_new(true).open(path)?;
    f.write_all(bytes)
}

/// What the segments documents are, for tools that read them (`docs/segments.schema.json`).
pub const DOCUMENT_FORMAT: &str = "mocap-seg segments";
/// The version of that format this build writes and reads.
pub const DOCUMENT_VERSION: u64 = 1;

/// The conventions object every segments document states.
pub fn conventions() -> Value {
    json!({
        "frames": "0-based",
        "segment_end": "exclusive",
        "time": "seconds from the first frame: analysis frame / analysis fps, source frame / source fps",
        "boundary": "the first frame of the new segment",
    })
}

/// Why a JSON document is not a segments document this build reads.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DocumentError {
    /// Its `format` is another one.
    #[error("not a mocap-seg segments document (its format is {0})")]
    Format(Value),
    /// Its version is newer than [`DOCUMENT_VERSION`].
    #[error("segments document version {0} is newer than this build reads ({DOCUMENT_VERSION})")]
    Newer(Value),
    /// Its version is not a whole number.
    #[error("the document's version {0} is not a whole number >= 1")]
    Version(Value),
}

/// Checks the header of a segments document another tool (or an older or newer build) wrote:
/// documents without a `format` (written before it existed) are taken as version 1.
pub fn check_document(v: &Value) -> Result<(), DocumentError> {
    match v.get("format") {
        None => {}
        Some(f) if f.as_str() == Some(DOCUMENT_FORMAT) => {}
        Some(f) => return Err(DocumentError::Format(f.clone())),
    }
    match v.get("version") {
        None => Ok(()),
        Some(n) if n.as_u64().is_some_and(|n| (1..=DOCUMENT_VERSION).contains(&n)) => Ok(()),
        Some(n) if n.as_u64().is_some() => Err(DocumentError::Newer(n.clone())),
        Some(n) => Err(DocumentError::Version(n.clone())),
    }
}

/// Where the motion came from, for the `source` object.
#[derive(Clone, Debug)]
pub struct SourceInfo {
    /// Path as given.
    pub path: String,
    /// Format.
    pub format: Format,
    /// SHA-256 of the file's bytes (hex), so a tool can tell the file changed.
    pub sha256: Option<String>,
}

impl SourceInfo {
    /// The source info of a file, its hash computed from its bytes (`None` if unreadable).
    pub fn of_file(path: &std::path::Path, format: Format) -> Self {
        SourceInfo { path: path.display().to_string(), format, sha256: file_sha256(path) }
    }
}

/// SHA-256 of a file's bytes as lower-case hex, read in pieces.
pub fn file_sha256(path: &std::path::Path) -> Option<String> {
    use sha2::Digest;
    use std::io::Read;
    let mut f = std::fs::File::open(path).ok()?;
    let mut h = sha2::Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = f.read(&mut buf).ok()?;
        if n == 0 {
            break;
        }
        h.update(&buf[..n]);
    }
    Some(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// The JSON document for an analysis: one level gives `params`, `boundaries`, `segments`
/// (and `curves`) at the top level; several levels give a `levels` array of those.
pub fn to_json(source: &SourceInfo, a: &Analysis) -> Value {
    let mut doc = json!({
        "format": DOCUMENT_FORMAT,
        "version": DOCUMENT_VERSION,
        "conventions": conventions(),
        "source": {
            "path": source.path,
            "format": source.format.name(),
            "sha256": source.sha256,
            "frames": a.source_frames,
            "fps": a.source_fps,
            "points": a.points,
        },
        "analysis": { "fps": a.fps, "frames": a.frames },
    });
    let obj = doc.as_object_mut().expect("object");
    if a.levels.len() == 1 {
        for (k, v) in level_json(a, &a.levels[0]) {
            obj.insert(k, v);
        }
    } else {
        let levels: Vec<Value> =
            a.levels.iter().map(|l| Value::Object(level_json(a, l).into_iter().collect())).collect();
        obj.insert("levels".into(), Value::Array(levels));
    }
    obj.insert(
        "timing".into(),
        json!({
            "data_seconds": a.timing.data_seconds,
            "compute_seconds": a.timing.compute_seconds,
            "realtime_factor": finite_or_null(a.timing.realtime_factor),
        }),
    );
    doc
}

fn finite_or_null(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}

/// The `params` object of one level.
pub fn params_json(a: &Analysis, l: &LevelAnalysis) -> Value {
    let p = &l.params;
    let mut v = json!({
                "mode": a.mode.name(),
                "n_nov": p.n_nov,
                "n_filt": p.n_filt,
                "window_seconds": p.n_nov as f64 / a.fps,
                "filter_seconds": p.n_filt as f64 / a.fps,
                "theta": p.theta,
                "derivative": a.derivative,
                "distance": p.distance.name(),
                "alpha_nov": p.alpha_nov,
                "alpha_filt": p.alpha_filt,
                "features": a.features.name(),
                "peaks": match &a.peaks { Some(r) => json!({
                    "rule": "prominent",
                    "min_segment_seconds": l.peaks.map_or(r.min_length.unwrap_or(p.n_nov as f64 / a.fps / 4.0), |k| k.gap as f64 / a.fps),
                    "min_prominence": r.min_prominence,
                    "min_strength": r.min_strength,
                    "horizon_windows": r.horizon,
                }), None => json!({ "rule": "all" }) },
    });
    if a.features == crate::method::body::FeatureKind::Body {
        v["body"] = json!({ "pose_weight": a.body.pose, "energy_weight": a.body.energy,
            "root_weight": a.body.root, "window_seconds": a.body.window });
    }
    if let Some(c) = &a.window_choice {
        v["window_auto"] =
            json!({ "chosen_seconds": c.chosen, "candidates": c.candidates, "scales": c.scales, "note": c.note });
    }
    v
}

fn level_json(a: &Analysis, l: &LevelAnalysis) -> Vec<(String, Value)> {
    let mut out = vec![
        ("params".to_string(), params_json(a, l)),
        ("boundaries".to_string(), json!(l.boundaries)),
        ("segments".to_string(), json!(l.segments)),
    ];
    if !l.curve.is_empty() {
        let curve: Vec<Value> = l.curve.iter().map(|v| v.map_or(Value::Null, finite_or_null)).collect();
        out.push(("curves".to_string(), json!({ "novelty_filtered": curve })));
    }
    out
}

/// CSV with one row per boundary:
/// `level,index,frame,time,source_frame,novelty,strength,scale,scale_strength` (`level` counts
/// from 0 in the order the levels were given).
pub fn to_csv(a: &Analysis) -> String {
    let mut s = String::from("level,index,frame,time,source_frame,novelty,strength,scale,scale_strength\n");
    for (li, l) in a.levels.iter().enumerate() {
        for (bi, b) in l.boundaries.iter().enumerate() {
            let _ = writeln!(
                s,
                "{li},{bi},{},{},{},{},{},{},{}",
                b.frame, b.time, b.source_frame, b.novelty, b.strength, b.scale, b.scale_strength
            );
        }
    }
    s
}
