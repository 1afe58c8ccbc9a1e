//! Clips known in advance: segmented offline with the entity's [`Segmenter`] settings,
//! their boundaries added to the `AnimationClip` as [`SegmentMarker`] events.

use super::components::{SegmentMarker, SegmentTrack, Segmenter, Segments};
use crate::analysis::{AnalysisOptions, analyze};
use crate::motion::skeleton::PosedSkeleton;
use crate::segment::{Mode, ParamError};
use bevy::prelude::*;

/// Segments a posed skeleton offline with a segmenter's settings.
pub fn segment_known_clip(s: &PosedSkeleton, seg: &Segmenter) -> Result<Segments, ParamError> {
    let opts = AnalysisOptions {
        fps: seg.fps,
        derivative: seg.derivative,
        mode: Mode::Offline,
        levels: seg.levels.clone(),
        points: seg.points.clone(),
        curves: true,
    };
    let a = analyze(&s.to_clip(), &opts)?;
    Ok(Segments {
        known_clip: true,
        fps: a.fps,
        levels: a
            .levels
            .into_iter()
            .map(|l| SegmentTrack { params: l.params, boundaries: l.boundaries, segments: l.segments, curve: l.curve })
            .collect(),
    })
}

/// Adds one [`SegmentMarker`] per boundary of every level to a clip.
pub fn add_markers(clip: &mut AnimationClip, segments: &Segments) {
    for (level, track) in segments.levels.iter().enumerate() {
        for (i, b) in track.boundaries.iter().enumerate() {
            let time = b.time as f32;
            clip.add_event(time, SegmentMarker { level, index: i + 1, time });
        }
    }
}
