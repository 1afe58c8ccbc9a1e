//! The segments document as types: what `mocap-seg segment` prints, the viewer exports and
//! `batch` stores ([`SegmentsDocument`]), and the index `cut` writes beside its pieces
//! ([`CutIndex`]); both are described by `docs/segments.schema.json`. The same types write
//! the documents and read them back, so `cut --boundaries`, `eval` and `batch` read exactly
//! what is written.
//!
//! Reading is as lenient as the schema: a document of another tool (or of a build before
//! the `format` field) may give a boundary's `time` alone; the fields it leaves out read as
//! their defaults and no reader here uses them.

mod cut;
mod params;

pub use cut::{CutIndex, CutParams, CutPoint, PieceEntry};
pub use params::{BodyParams, LevelParams, PeaksParams, WindowAuto};

use crate::analysis::{Analysis, Boundary, LevelAnalysis, Segment, Timing};
use crate::motion::Format;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// What the segments documents are, for tools that read them (`docs/segments.schema.json`).
pub const DOCUMENT_FORMAT: &str = "mocap-seg segments";
/// The version of that format this build writes and reads.
pub const DOCUMENT_VERSION: u64 = 1;

/// Why a JSON text is not a segments document this build reads.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DocumentError {
    /// Not JSON at all.
    #[error("not valid JSON: {message}")]
    Json {
        /// Line of the fault (1-based).
        line: usize,
        /// serde_json's description.
        message: String,
    },
    /// Its `format` is another one.
    #[error("not a mocap-seg segments document (its format is {0})")]
    Format(Value),
    /// Its version is newer than [`DOCUMENT_VERSION`].
    #[error("segments document version {0} is newer than this build reads ({DOCUMENT_VERSION})")]
    Newer(Value),
    /// Its version is not a whole number.
    #[error("the document's version {0} is not a whole number >= 1")]
    Version(Value),
    /// The header is right but a field is not what the schema says.
    #[error("{0}")]
    Shape(String),
}

/// The conventions every document states, so that a reader need not guess them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Conventions {
    /// `"0-based"`.
    pub frames: String,
    /// `"exclusive"`: a segment's end frame is the next one's start.
    pub segment_end: String,
    /// How times relate to frames.
    pub time: String,
    /// Which frame a boundary names.
    pub boundary: String,
}

impl Default for Conventions {
    fn default() -> Self {
        Conventions {
            frames: "0-based".into(),
            segment_end: "exclusive".into(),
            time: "seconds from the first frame: analysis frame / analysis fps, source frame / source fps".into(),
            boundary: "the first frame of the new segment".into(),
        }
    }
}

/// Where the motion came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SourceInfo {
    /// Path as given.
    pub path: String,
    /// Format name ([`Format::name`]).
    pub format: String,
    /// SHA-256 of the file's bytes (hex), so a tool can tell the file changed.
    pub sha256: Option<String>,
    /// Source frames.
    pub frames: usize,
    /// Source frame rate.
    pub fps: f64,
    /// Points analysed (segments documents; a cut's index leaves it out).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub points: Option<usize>,
}

impl SourceInfo {
    /// The source of a file of `frames` at `fps`, its hash computed from its bytes (`None`
    /// if unreadable).
    pub fn of_file(path: &std::path::Path, format: Format, frames: usize, fps: f64) -> Self {
        SourceInfo {
            path: path.display().to_string(),
            format: format.name().to_string(),
            sha256: crate::export::file_sha256(path),
            frames,
            fps,
            points: None,
        }
    }
}

/// The analysis rate and length: the frames of boundaries and segments are at it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnalysisInfo {
    /// Analysis frame rate.
    pub fps: f64,
    /// Analysis frames.
    pub frames: usize,
}

/// The curves kept with a level (`segment --curves`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Curves {
    /// The smoothed novelty aligned to boundary frames (`null` where it is not defined).
    pub novelty_filtered: Vec<Option<f64>>,
}

/// One level of a segments document.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Level {
    /// Its settings (absent in documents of other tools).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub params: Option<LevelParams>,
    /// Boundaries in ascending order.
    pub boundaries: Vec<Boundary>,
    /// Segments covering the take.
    #[serde(default)]
    pub segments: Vec<Segment>,
    /// Curves, when asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curves: Option<Curves>,
}

impl Level {
    /// Level `l` of analysis `a`.
    pub fn of(a: &Analysis, l: &LevelAnalysis) -> Self {
        Level {
            params: Some(LevelParams::of(a, l)),
            boundaries: l.boundaries.clone(),
            segments: l.segments.clone(),
            curves: (!l.curve.is_empty())
                .then(|| Curves { novelty_filtered: l.curve.iter().map(|v| v.filter(|v| v.is_finite())).collect() }),
        }
    }
}

/// The segments of a take: one level, or several (`segment --levels`), with where they came
/// from and how they were found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Wire", into = "Wire")]
pub struct SegmentsDocument {
    /// [`DOCUMENT_FORMAT`].
    pub format: String,
    /// [`DOCUMENT_VERSION`] (documents without one are version 1).
    pub version: u64,
    /// The conventions of frames and times.
    pub conventions: Conventions,
    /// The take (absent in documents of other tools).
    pub source: Option<SourceInfo>,
    /// The analysis rate and length.
    pub analysis: Option<AnalysisInfo>,
    /// The levels, in the order asked for (at least one).
    pub levels: Vec<Level>,
    /// How long the analysis took.
    pub timing: Option<Timing>,
    /// The settings `batch` made it with (its cache key).
    pub batch_settings: Option<String>,
}

impl SegmentsDocument {
    /// The document of analysis `a` of the file at `path`.
    pub fn of(path: &std::path::Path, format: Format, a: &Analysis) -> Self {
        Self::of_source(SourceInfo::of_file(path, format, a.source_frames, a.source_fps), a)
    }

    /// The document of analysis `a` of motion from `source` (a file, or an array the Python
    /// package was given); its point count is the analysis'.
    pub fn of_source(source: SourceInfo, a: &Analysis) -> Self {
        SegmentsDocument {
            format: DOCUMENT_FORMAT.into(),
            version: DOCUMENT_VERSION,
            conventions: Conventions::default(),
            source: Some(SourceInfo { points: Some(a.points), ..source }),
            analysis: Some(AnalysisInfo { fps: a.fps, frames: a.frames }),
            levels: a.levels.iter().map(|l| Level::of(a, l)).collect(),
            timing: Some(a.timing),
            batch_settings: None,
        }
    }

    /// Pretty JSON with a final newline, as the CLI writes it.
    pub fn to_json_text(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }

    /// The analysed duration, seconds (`analysis.frames / analysis.fps`).
    pub fn duration(&self) -> Option<f64> {
        self.analysis.filter(|a| a.fps > 0.0).map(|a| a.frames as f64 / a.fps)
    }
}

/// How a document is laid out in JSON: one level's fields at the top, or a `levels` array
/// (the field order is the order written).
#[derive(Clone, Serialize, Deserialize)]
struct Wire {
    #[serde(default = "format_name")]
    format: String,
    #[serde(default = "first_version")]
    version: u64,
    #[serde(default)]
    conventions: Conventions,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    source: Option<SourceInfo>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    analysis: Option<AnalysisInfo>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    params: Option<LevelParams>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    boundaries: Option<Vec<Boundary>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    segments: Option<Vec<Segment>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    curves: Option<Curves>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    levels: Option<Vec<Level>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    timing: Option<Timing>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    batch_settings: Option<String>,
}

fn format_name() -> String {
    DOCUMENT_FORMAT.into()
}

fn first_version() -> u64 {
    1
}

impl TryFrom<Wire> for SegmentsDocument {
    type Error = String;
    fn try_from(w: Wire) -> Result<Self, String> {
        let levels = match (w.boundaries, w.levels) {
            (Some(boundaries), None) => {
                vec![Level { params: w.params, boundaries, segments: w.segments.unwrap_or_default(), curves: w.curves }]
            }
            (None, Some(mut levels)) if !levels.is_empty() => {
                for (k, l) in levels.iter_mut().enumerate() {
                    l.boundaries.iter_mut().for_each(|b| b.level = k);
                }
                levels
            }
            (None, Some(_)) => return Err("its 'levels' list is empty".into()),
            (Some(_), Some(_)) => return Err("it has both 'boundaries' and 'levels'".into()),
            (None, None) => {
                return Err("no 'boundaries' list (expected the JSON of `mocap-seg segment` or `cut`)".into());
            }
        };
        Ok(SegmentsDocument {
            format: w.format,
            version: w.version,
            conventions: w.conventions,
            source: w.source,
            analysis: w.analysis,
            levels,
            timing: w.timing,
            batch_settings: w.batch_settings,
        })
    }
}

impl From<SegmentsDocument> for Wire {
    fn from(d: SegmentsDocument) -> Wire {
        let mut w = Wire {
            format: d.format,
            version: d.version,
            conventions: d.conventions,
            source: d.source,
            analysis: d.analysis,
            params: None,
            boundaries: None,
            segments: None,
            curves: None,
            levels: None,
            timing: d.timing,
            batch_settings: d.batch_settings,
        };
        if d.levels.len() == 1 {
            let l = d.levels.into_iter().next().expect("one level");
            (w.params, w.boundaries, w.segments, w.curves) = (l.params, Some(l.boundaries), Some(l.segments), l.curves);
        } else {
            w.levels = Some(d.levels);
        }
        w
    }
}

/// A document read back: segments, or a cut's index.
// (read once per file and taken apart at once: boxing a variant would buy nothing)
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug, PartialEq)]
pub enum AnyDocument {
    /// What `segment`, the viewer and `batch` write.
    Segments(SegmentsDocument),
    /// What `cut` writes.
    Cut(CutIndex),
}

impl AnyDocument {
    /// Reads a document from JSON text: its header is checked first (an older build's
    /// documents without `format` are version 1), then its fields.
    pub fn from_json(text: &str) -> Result<AnyDocument, DocumentError> {
        let v: Value =
            serde_json::from_str(text).map_err(|e| DocumentError::Json { line: e.line(), message: e.to_string() })?;
        Self::from_value(v)
    }

    /// Reads a document from parsed JSON.
    pub fn from_value(v: Value) -> Result<AnyDocument, DocumentError> {
        check_header(&v)?;
        let shape = |e: serde_json::Error| DocumentError::Shape(e.to_string());
        if v.get("pieces").is_some() {
            serde_json::from_value(v).map(AnyDocument::Cut).map_err(shape)
        } else {
            serde_json::from_value(v).map(AnyDocument::Segments).map_err(shape)
        }
    }

    /// Boundary times (seconds) of the first level, as written.
    pub fn boundary_times(&self) -> Vec<f64> {
        match self {
            AnyDocument::Segments(d) => d.levels[0].boundaries.iter().map(|b| b.time).collect(),
            AnyDocument::Cut(c) => c.boundaries.iter().map(|b| b.time).collect(),
        }
    }
}

/// Checks the header of a document another tool (or an older or newer build) wrote.
fn check_header(v: &Value) -> Result<(), DocumentError> {
    if !v.is_object() {
        return Err(DocumentError::Shape("a segments document is a JSON object".into()));
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::BoundaryState;

    #[test]
    fn a_document_reads_back_as_it_was_written_under_one_and_several_levels() {
        let b = |frame: usize| Boundary {
            level: 0,
            frame,
            time: frame as f64 / 30.0,
            source_frame: frame * 4,
            novelty: 0.5,
            strength: 0.25,
            scale: 8.0,
            scale_strength: 0.125,
            state: BoundaryState::Confirmed,
        };
        let seg = Segment {
            index: 0,
            start_frame: 0,
            end_frame: 90,
            start_time: 0.0,
            end_time: 3.0,
            kind: Some(1),
            locomotion: None,
        };
        let level = Level { params: None, boundaries: vec![b(30), b(60)], segments: vec![seg], curves: None };
        let mut doc = SegmentsDocument {
            format: DOCUMENT_FORMAT.into(),
            version: 1,
            conventions: Conventions::default(),
            source: None,
            analysis: Some(AnalysisInfo { fps: 30.0, frames: 90 }),
            levels: vec![level.clone()],
            timing: None,
            batch_settings: Some("key".into()),
        };
        let one = serde_json::to_value(&doc).unwrap();
        // one level: its fields at the top, in the order the schema shows
        assert!(one.get("levels").is_none() && one["boundaries"][1]["source_frame"] == 240);
        assert_eq!(AnyDocument::from_value(one).unwrap(), AnyDocument::Segments(doc.clone()));
        // (read back, a boundary's level is where it is listed)
        doc.levels.push(Level { boundaries: vec![Boundary { level: 1, ..b(60) }], ..level });
        let two = serde_json::to_value(&doc).unwrap();
        assert!(two.get("boundaries").is_none() && two["levels"].as_array().unwrap().len() == 2);
        assert_eq!(AnyDocument::from_value(two).unwrap(), AnyDocument::Segments(doc));
    }

    #[test]
    fn the_header_and_shape_are_checked_before_any_field_is_used() {
        let read = |s: &str| AnyDocument::from_json(s).map(|d| d.boundary_times());
        assert_eq!(read(r#"{"boundaries": [{"time": 5.1}]}"#).unwrap(), vec![5.1]);
        assert_eq!(read(r#"{"levels": [{"boundaries": [{"time": 1.0}]}, {"boundaries": []}]}"#).unwrap(), vec![1.0]);
        assert!(matches!(read(r#"{"version": 2, "boundaries": []}"#), Err(DocumentError::Newer(_))));
        assert!(matches!(read(r#"{"version": 1.5, "boundaries": []}"#), Err(DocumentError::Version(_))));
        assert!(matches!(read(r#"{"format": "x", "boundaries": []}"#), Err(DocumentError::Format(_))));
        assert!(matches!(read("{\n\"boundaries\": [}"), Err(DocumentError::Json { line: 2, .. })));
        let e = read("{}").unwrap_err().to_string();
        assert!(e.contains("no 'boundaries' list"), "{e}");
        let e = read(r#"{"boundaries": [{"frame": 3}]}"#).unwrap_err().to_string();
        assert!(e.contains("missing field `time`"), "{e}");
        assert!(read(r#"{"boundaries": [], "levels": [{"boundaries": []}]}"#).is_err());
        assert!(read("[1, 2]").is_err());
    }
}
