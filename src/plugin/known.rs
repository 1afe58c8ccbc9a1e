//! Clips known in advance: segmented once with the entity's [`Segmenter`](super::Segmenter) settings, their
//! boundaries added to the `AnimationClip` as [`SegmentMarker`] events, and each sent as a
//! [`SegmentBoundary`] as playback crosses its marker: one analysis, one list of boundaries;
//! and their Foot Strikes as [`Footstep`] events.

use super::components::{Footstep, SegmentBoundary, SegmentMarker, Segments};
use crate::analysis::feet::foot_contacts;
use crate::method::contacts::{FootEvent, FootEventKind, FootOptions};
use crate::motion::Clip;
use bevy::prelude::*;

/// Adds one [`SegmentMarker`] per boundary of every level to a clip.
pub fn add_markers(clip: &mut AnimationClip, segments: &Segments) {
    for (level, track) in segments.levels.iter().enumerate() {
        for (i, b) in track.boundaries.iter().enumerate() {
            let time = b.time as f32;
            let locomotion = track.segments.get(i + 1).and_then(|s| s.locomotion);
            clip.add_event(time, SegmentMarker { level, index: i + 1, time, scale: b.scale as f32, locomotion });
        }
    }
}

/// The Foot Strikes and Foot Offs of a posed skeleton's clip (none when its joints have no
/// foot names).
pub fn foot_events(posed: &Clip) -> Vec<FootEvent> {
    foot_contacts(posed, None, &FootOptions::default()).map_or_else(|_| Vec::new(), |f| f.events)
}

/// Adds one [`Footstep`] per Foot Strike of `events` to an animation clip.
pub fn add_footsteps(clip: &mut AnimationClip, events: &[FootEvent]) {
    for e in events.iter().filter(|e| e.kind == FootEventKind::Strike) {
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
