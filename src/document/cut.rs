//! The index `cut` writes beside its pieces (`segments.json`).

use super::{Conventions, LevelParams, SourceInfo};
use serde::{Deserialize, Serialize};

/// Where a cut's boundaries came from: a segmentation (its level's settings) or a file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum CutParams {
    /// Segmented with these settings.
    Segmented(Box<LevelParams>),
    /// Read from a boundaries file (`cut --boundaries`).
    File {
        /// The file as given.
        boundaries_file: String,
    },
}

/// A place a take was cut, in source frames: a boundary after short segments were merged,
/// or one read from a file.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CutPoint {
    /// The source frame the next piece's segment starts at.
    pub source_frame: usize,
    /// Seconds, `source_frame / source fps`.
    pub time: f64,
}

/// One piece of a cut.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PieceEntry {
    /// Segment number.
    pub index: usize,
    /// The file written (for glTF sources, the GLB holding every piece).
    pub file: String,
    /// For glTF sources, the piece's animation in that GLB.
    pub animation: Option<String>,
    /// First source frame, handles included.
    pub start_frame: usize,
    /// One past the last source frame, handles included.
    pub end_frame: usize,
    /// First source frame of the segment itself.
    pub segment_start_frame: usize,
    /// One past its last source frame.
    pub segment_end_frame: usize,
    /// `start_frame / fps`.
    pub start_time: f64,
    /// `end_frame / fps`.
    pub end_time: f64,
}

/// The index `cut` writes as `segments.json` beside its pieces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CutIndex {
    /// [`DOCUMENT_FORMAT`](super::DOCUMENT_FORMAT).
    pub format: String,
    /// [`DOCUMENT_VERSION`](super::DOCUMENT_VERSION).
    pub version: u64,
    /// The conventions of frames and times.
    pub conventions: Conventions,
    /// The take that was cut.
    pub source: SourceInfo,
    /// Where the boundaries came from.
    pub params: CutParams,
    /// The pieces' format (their extension).
    pub output_format: String,
    /// Where the take was cut.
    pub boundaries: Vec<CutPoint>,
    /// The pieces, in order.
    pub pieces: Vec<PieceEntry>,
    /// Of an FBX take: the GLB beside the BVH pieces, one animation per piece.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub glb: Option<String>,
}

impl CutIndex {
    /// Pretty JSON with a final newline, as `cut` writes it.
    pub fn to_json_text(&self) -> String {
        let mut s = serde_json::to_string_pretty(self).unwrap_or_default();
        s.push('\n');
        s
    }
}
