//! Clips known in advance: segmented once with the entity's [`Segmenter`] settings, their
//! boundaries added to the `AnimationClip` as [`SegmentMarker`] events, and each sent as a
//! [`SegmentBoundary`] as playback crosses its marker: one analysis, one list of boundaries;
//! and their Foot Strikes as [`Footstep`] events.

use super::components::{Footstep, SegmentBoundary, SegmentMarker, Segmenter, Segments};
use crate::analysis::analyze;
use crate::analysis::feet::foot_contacts;
use crate::method::contacts::{FootEventKind, FootOptions};
use crate::motion::Clip;
use crate::segment::ParamError;
use bevy::prelude::*;

/// Segments a posed skeleton's clip ([`PosedSkeleton::to_clip`](crate::motion::skeleton::PosedSkeleton::to_clip))
/// offline with a segmenter's settings.
pub fn segment_known_clip(posed: &Clip, seg: &Segmenter) -> Result<Segments, ParamError> {
    Ok(Segments::from_analysis(&analyze(posed, &seg.analysis_options())?))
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

/// Adds one [`Footstep`] per Foot Strike of the posed skeleton's foot contacts to its
/// animation clip (none when its joints have no foot names).
pub fn add_footsteps(clip: &mut AnimationClip, posed: &Clip) {
    let Ok(feet) = foot_contacts(posed, None, &FootOptions::default()) else { return };
    for e in feet.events.iter().filter(|e| e.kind == FootEventKind::Strike) {
        let time = e.time as f32;
        clip.add_event(time, Footstep { side: e.side, time });
    }
}

/// Sends a known clip's [`SegmentBoundary`] as playback crosses one of its [`SegmentMarker`]s:
/// the boundary of the clip's analysis the marker stands for (on every loop, as the marker).
pub fn boundary_at_marker(
    m: On<SegmentMarker>,
    q: Query<&Segments>,
    mut writer: MessageWriter<SegmentBoundary>,
    mut commands: Commands,
) {
    let entity = m.trigger().target;
    let marker = *m.event();
    let Ok(segments) = q.get(entity) else { return };
    let Some(b) = segments.levels.get(marker.level).and_then(|l| l.boundaries.get(marker.index.wrapping_sub(1))) else {
        return;
    };
    let ev = SegmentBoundary::of(entity, marker.index, b);
    writer.write(ev);
    commands.trigger(ev);
}
