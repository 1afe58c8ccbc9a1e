//! The boundary and the segment: what every analysis, stream and plugin event reports, and
//! how frames become times.

use serde::{Deserialize, Serialize};

/// Where a boundary stands: a file's are confirmed; a live one may be announced first
/// ([`LiveAnalyzer::set_provisional`](super::live::LiveAnalyzer::set_provisional)).
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BoundaryState {
    /// The novelty has just peaked; the peak rule has not decided yet.
    Provisional,
    /// Kept by the peak rule (the only state without provisional boundaries).
    #[default]
    Confirmed,
    /// An earlier provisional boundary the peak rule did not keep.
    Withdrawn,
}

impl BoundaryState {
    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            BoundaryState::Provisional => "provisional",
            BoundaryState::Confirmed => "confirmed",
            BoundaryState::Withdrawn => "withdrawn",
        }
    }
}

/// A segment boundary: the one type a file's analysis, a live stream and the plugin's events
/// report. In a segments document its level is given by where it is listed and its state is
/// confirmed, so neither is written; read back, every field but `time` may be left out (it
/// then reads as 0; see [`crate::document`]).
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    /// Level (index into the levels asked for).
    #[serde(skip)]
    pub level: usize,
    /// Analysis frame of the first frame of the new segment.
    #[serde(default)]
    pub frame: usize,
    /// Seconds (`frame / fps`).
    pub time: f64,
    /// Source frame, `round(time * source_fps)`.
    #[serde(default)]
    pub source_frame: usize,
    /// Smoothed novelty at the peak.
    #[serde(default)]
    pub novelty: f64,
    /// How much the peak stands out, 0..1: its prominence over its height (1 when the curve
    /// falls to zero on both sides within half a window).
    #[serde(default)]
    pub strength: f64,
    /// The coarsest window (seconds) at which the boundary persists: for an automatic window
    /// the central window of the coarsest scale it reaches ([`scales`](super::scales)), for a fixed window
    /// the window itself.
    #[serde(default)]
    pub scale: f64,
    /// Its strength at that scale.
    #[serde(default)]
    pub scale_strength: f64,
    /// Confirmed; or, live with provisional boundaries asked for, provisional or withdrawn.
    #[serde(skip)]
    pub state: BoundaryState,
}

/// A segment: from one boundary (or the start) to the next (or the end), end exclusive.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// 0-based segment number.
    pub index: usize,
    /// First analysis frame.
    pub start_frame: usize,
    /// One past the last analysis frame.
    pub end_frame: usize,
    /// Start in seconds.
    pub start_time: f64,
    /// End in seconds (`end_frame / fps`).
    pub end_time: f64,
    /// Kind of motion: segments of the same kind have the same number (0.., in order of
    /// first occurrence; see [`crate::kinds`]). `None` where kinds are not computed (live
    /// tracks, the paper's world features).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kind: Option<usize>,
    /// What the segment is as locomotion (issue 40; `None` where it was not computed: live
    /// tracks, documents of other tools).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub locomotion: Option<crate::method::locomotion::Locomotion>,
}

/// A boundary's times: `time = frame / fps`, `source_frame = round(time * source_fps)`
/// (kept inside the source clip).
pub fn boundary_info(frame: usize, novelty: f64, fps: f64, source_fps: f64, source_frames: usize) -> Boundary {
    let time = frame as f64 / fps;
    let source_frame = ((time * source_fps).round() as usize).min(source_frames.saturating_sub(1));
    Boundary {
        level: 0,
        frame,
        time,
        source_frame,
        novelty,
        strength: 0.0,
        scale: 0.0,
        scale_strength: 0.0,
        state: BoundaryState::Confirmed,
    }
}

/// Segments between ascending boundary frames over `frames` frames.
pub fn segments_from(boundaries: &[usize], frames: usize, fps: f64) -> Vec<Segment> {
    let mut edges = Vec::with_capacity(boundaries.len() + 2);
    edges.push(0);
    edges.extend(boundaries.iter().copied().filter(|&b| b > 0 && b < frames));
    edges.push(frames);
    edges
        .windows(2)
        .enumerate()
        .map(|(index, w)| Segment {
            index,
            start_frame: w[0],
            end_frame: w[1],
            start_time: w[0] as f64 / fps,
            end_time: w[1] as f64 / fps,
            kind: None,
            locomotion: None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_cover_the_clip() {
        let s = segments_from(&[10, 25], 40, 10.0);
        assert_eq!(s.len(), 3);
        assert_eq!((s[0].start_frame, s[0].end_frame), (0, 10));
        assert_eq!((s[2].start_frame, s[2].end_frame, s[2].end_time), (25, 40, 4.0));
        assert_eq!(segments_from(&[], 5, 1.0).len(), 1);
    }

    #[test]
    fn source_frames_round_and_clamp() {
        let b = boundary_info(137, 1.0, 30.0, 120.0, 4579);
        assert_eq!(b.source_frame, 548);
        assert!((b.time - 4.566666666666666).abs() < 1e-12);
        assert_eq!(boundary_info(10, 1.0, 30.0, 60.0, 15).source_frame, 14);
    }
}
