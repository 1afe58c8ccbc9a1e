//! Clips known in advance: segmented offline with the entity's [`Segmenter`] settings,
//! their boundaries added to the `AnimationClip` as [`SegmentMarker`] events.

use super::components::{SegmentMarker, Segmenter, Segments};
use crate::analysis::analyze;
use crate::motion::skeleton::PosedSkeleton;
use crate::segment::ParamError;
use bevy::prelude::*;

/// Segments a posed skeleton offline with a segmenter's settings.
pub fn segment_known_clip(s: &PosedSkeleton, seg: &Segmenter) -> Result<Segments, ParamError> {
    Ok(Segments::from_analysis(&analyze(&s.to_clip(), &seg.analysis_options())?))
}

/// Adds one [`SegmentMarker`] per boundary of every level to a clip.
pub fn add_markers(clip: &mut AnimationClip, segments: &Segments) {
    for (level, track) in segments.levels.iter().enumerate() {
        for (i, b) in track.boundaries.iter().enumerate() {
            let time = b.time as f32;
            clip.add_event(time, SegmentMarker { level, index: i + 1, time, scale: b.scale as f32 });
        }
    }
}
