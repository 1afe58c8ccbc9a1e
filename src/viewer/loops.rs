//! The viewer's "loop" toggle: plays the loop of the segment under the playhead over and
//! over, through the plugin's [`SegmentLoops`] and [`PlayLoop`] (built from the viewer's own
//! analysis the first time the toggle is on, again after the segments change).

use super::Viewer;
use crate::analysis::Analysis;
use crate::plugin::known::foot_events;
use crate::plugin::loops::{LoopSearch, PlayLoop, SegmentLoop, SegmentLoops, loop_clips};
use crate::plugin::{ClipClock, MotionAsset, MotionClipRoot, MotionPlayback};
use bevy::prelude::*;

/// The loop to play at take time `time`: the one in the segment under it, if it has one.
pub fn loop_at(analysis: &Analysis, loops: &[SegmentLoop], time: f64) -> Option<usize> {
    let segments = &analysis.levels.first()?.segments;
    let segment = segments.iter().position(|s| time >= s.start_time && time < s.end_time).or_else(|| {
        segments.last().filter(|s| time >= s.end_time).map(|_| segments.len() - 1) // the clip's end
    })?;
    loops.iter().position(|l| l.segment == segment)
}

/// What the screenshot driver reads of an avatar's loops.
pub(super) type LoopView =
    (Option<&'static SegmentLoops>, Option<&'static PlayLoop>, &'static ClipClock, Option<&'static MotionPlayback>);

/// Once the loop toggle has settled at take time `time`: `Some(Some(k))` when loop `k`
/// plays, `Some(None)` when that segment has none; `None` while loops are still being made or
/// started.
pub(super) fn playing(
    (loops, play, clock, playback): &(Option<&SegmentLoops>, Option<&PlayLoop>, &ClipClock, Option<&MotionPlayback>),
    analysis: &Analysis,
    time: f64,
) -> Option<Option<usize>> {
    let loops = (*loops)?;
    match loop_at(analysis, &loops.0, time) {
        None => Some(None),
        Some(k) => {
            let started = playback.is_some_and(|p| p.take_node != clock.node) && *play == Some(&PlayLoop(k));
            started.then_some(Some(k))
        }
    }
}

/// Follows the toggle: builds the avatar's loops when first needed, plays the loop of the
/// segment under the playhead, and goes back to the whole take when the toggle is off, when
/// that segment has no loop, or for a seek (which then lands on the take).
#[allow(clippy::too_many_arguments)]
pub(super) fn follow_loop_toggle(
    mut commands: Commands,
    mut viewer: ResMut<Viewer>,
    avatars: Query<(&MotionClipRoot, Option<&AnimationGraphHandle>, Option<&SegmentLoops>, Option<&PlayLoop>)>,
    motions: Res<Assets<MotionAsset>>,
    mut clips: ResMut<Assets<AnimationClip>>,
    mut graphs: ResMut<Assets<AnimationGraph>>,
) {
    let Some(l) = viewer.loaded.as_ref() else { return };
    let avatar = l.avatar;
    // (glTF avatars play Bevy's own clip: no loops for them)
    let Ok((root, graph, loops, playing)) = avatars.get(avatar) else { return };
    let stop = |commands: &mut Commands| {
        if playing.is_some() {
            commands.entity(avatar).remove::<PlayLoop>();
        }
    };
    if !viewer.play_loop || viewer.seek.is_some() {
        stop(&mut commands);
        return;
    }
    let Some(loops) = loops else {
        let (Some(motion), Some(mut graph)) = (motions.get(&root.0), graph.and_then(|g| graphs.get_mut(&g.0))) else {
            return;
        };
        let feet = foot_events(&l.clip);
        let made = loop_clips(motion, &l.clip, &l.analysis, &LoopSearch::default(), &feet, &mut clips, &mut graph);
        viewer.message = Some(format!("{} loops found", made.len()));
        commands.entity(avatar).insert(SegmentLoops(made));
        return;
    };
    match loop_at(&l.analysis, &loops.0, viewer.time) {
        Some(k) if playing != Some(&PlayLoop(k)) => {
            commands.entity(avatar).insert(PlayLoop(k));
        }
        Some(_) => {}
        None => {
            stop(&mut commands);
            if playing.is_some() || viewer.message.is_none() {
                viewer.message = Some("no loop in this segment".into());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::{AnalysisOptions, analyze};

    #[test]
    fn the_loop_played_is_the_one_of_the_segment_under_the_playhead() {
        let clip = crate::motion::load(
            std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/86_01.amc")),
            &Default::default(),
        )
        .unwrap();
        let a = analyze(&clip, &AnalysisOptions::default()).unwrap();
        let segs = &a.levels[0].segments;
        assert!(segs.len() >= 3);
        let at = |segment: usize| SegmentLoop {
            segment,
            start_time: 0.0,
            end_time: 0.0,
            cycles: 1,
            seam_steps: 0.0,
            clip: Handle::default(),
            node: AnimationNodeIndex::new(0),
            motion: Default::default(),
        };
        let loops = [at(0), at(2)];
        let mid = |s: usize| (segs[s].start_time + segs[s].end_time) / 2.0;
        assert_eq!(loop_at(&a, &loops, mid(0)), Some(0));
        assert_eq!(loop_at(&a, &loops, mid(1)), None, "segment 1 has no loop");
        assert_eq!(loop_at(&a, &loops, mid(2)), Some(1));
        assert_eq!(loop_at(&a, &loops, segs[2].start_time), Some(1), "a boundary belongs to the segment it starts");
    }
}
