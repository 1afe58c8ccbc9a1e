//! Loops of known clips (issue 25): with a [`LoopSearch`] beside its [`Segmenter`](super::Segmenter),
//! a motion clip's segments are searched for loops once (shared by every entity playing the
//! asset with those settings), each becomes an `AnimationClip` of its own in the entity's
//! animation graph, listed in [`SegmentLoops`]; [`PlayLoop`] plays one over and over.
//!
//! A loop clip holds the frames `mocap-seg loops --out` writes for it (the same
//! [`LoopSource`]), and its first frame again one frame time after its last, so Bevy's
//! repeat wraps from a pose to the same pose. Bevy's player has no root motion, so by default
//! the loop plays in place (the root's travel over the loop taken out); the take's Foot
//! Strikes inside the loop are its [`Footstep`] events, on every cycle.

use super::asset::{MotionAsset, build_clip};
use super::components::Footstep;
use super::spawn::{ClipClock, MotionPlayback};
use crate::analysis::Analysis;
use crate::analysis::loops::loops_of;
use crate::cut::loops::{LoopClipOptions, LoopSource, PLAYBACK_BLEND_SECONDS};
use crate::method::contacts::{FootEvent, FootEventKind};
use crate::method::loops::LoopOptions;
use crate::motion::Clip;
use crate::motion::bvh::Bvh;
use bevy::animation::RepeatAnimation;
use bevy::prelude::*;

/// Search a [`MotionClipRoot`](super::MotionClipRoot)'s segments for loops (it needs a
/// [`Segmenter`](super::Segmenter)): how loops are found, and how their clips are made.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct LoopSearch {
    /// How loops are found (as `mocap-seg loops`).
    pub find: LoopOptions,
    /// Play loops in place (default: yes, Bevy's player has no root motion).
    pub in_place: bool,
    /// Ease each loop's seam over this long, seconds (default 0.1: the pose does not jump
    /// where the loop starts again; 0 plays the take's own frames, `mocap-seg loops`' default).
    pub blend_seconds: f64,
}

impl Default for LoopSearch {
    fn default() -> Self {
        LoopSearch { find: LoopOptions::default(), in_place: true, blend_seconds: PLAYBACK_BLEND_SECONDS }
    }
}

impl LoopSearch {
    /// The clip options at a take's rate (a blend too long for a loop is shortened to half
    /// of it).
    fn clip(&self, fps: f64, frames: usize) -> LoopClipOptions {
        LoopClipOptions::eased(self.in_place, self.blend_seconds, fps, frames)
    }
}

/// A loop of a known clip, ready to play.
#[derive(Clone, Debug, PartialEq, Reflect)]
pub struct SegmentLoop {
    /// The segment it lies in (0-based).
    pub segment: usize,
    /// Its first frame in the take, seconds.
    pub start_time: f32,
    /// One past its last frame, seconds (its length is one cycle of the clip).
    pub end_time: f32,
    /// Cycles of the motion in it.
    pub cycles: usize,
    /// The seam in median steps of the segment (under about 1.5 it looks like any step).
    pub seam_steps: f32,
    /// The loop's clip (in place and eased as [`LoopSearch`] says), repeating seamlessly.
    pub clip: Handle<AnimationClip>,
    /// Its node in the entity's animation graph.
    pub node: AnimationNodeIndex,
}

/// The loops found in a known clip's segments, at most one per segment, in time order.
#[derive(Component, Clone, Debug, Default, PartialEq, Reflect)]
#[reflect(Component, Debug)]
pub struct SegmentLoops(pub Vec<SegmentLoop>);

/// Plays loop `.0` of the entity's [`SegmentLoops`] over and over; removing it plays the
/// whole clip again from where the loop was. While it plays, [`ClipClock`] runs on the loop
/// (its `offset` is the loop's start), so the current segment stays the loop's.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Reflect)]
#[reflect(Component, Debug)]
pub struct PlayLoop(pub usize);

/// The loops of a posed clip's analysis as animation clips in `graph`, with the take's Foot
/// Strikes inside each as its footsteps. Loops that cannot be made are skipped with a warning.
pub fn loop_clips(
    motion: &MotionAsset,
    posed: &Clip,
    analysis: &Analysis,
    search: &LoopSearch,
    feet: &[FootEvent],
    clips: &mut Assets<AnimationClip>,
    graph: &mut AnimationGraph,
) -> Vec<SegmentLoop> {
    let found = match loops_of(posed, analysis, &search.find) {
        Ok(l) => l,
        Err(e) => {
            warn!("no loops: {e}");
            return Vec::new();
        }
    };
    let source = LoopSource::Skeleton(Bvh::from_posed(&motion.skeleton));
    let mut out = Vec::new();
    for l in found {
        let opts = search.clip(posed.fps, l.end_frame - l.start_frame);
        let looped = match source.periodic_poses(l.start_frame, l.end_frame, opts) {
            Ok(p) => p,
            Err(e) => {
                warn!("the loop of segment {}: {e}", l.segment);
                continue;
            }
        };
        let (mut clip, _, _) = build_clip(&looped);
        let (start, end) = (l.start_time as f32, l.end_time as f32);
        for e in feet.iter().filter(|e| e.kind == FootEventKind::Strike) {
            let t = e.time as f32;
            if t >= start && t < end {
                clip.add_event(t - start, Footstep { side: e.side, time: t - start });
            }
        }
        let clip = clips.add(clip);
        let node = graph.add_clip(clip.clone(), 1.0, graph.root);
        out.push(SegmentLoop {
            segment: l.segment,
            start_time: start,
            end_time: end,
            cycles: l.cycles,
            seam_steps: l.seam_steps as f32,
            clip,
            node,
        });
    }
    out
}

/// Switches players to the loop [`PlayLoop`] asks for, and back to the whole clip when it
/// is removed (or names no loop).
pub fn play_segment_loops(
    mut q: Query<(Entity, Option<&PlayLoop>, &SegmentLoops, &MotionPlayback, &mut ClipClock)>,
    changed: Query<(), Or<(Changed<PlayLoop>, Added<SegmentLoops>)>>,
    mut removed: RemovedComponents<PlayLoop>,
    mut players: Query<&mut AnimationPlayer>,
) {
    let gone: Vec<Entity> = removed.read().collect();
    for (entity, play, loops, playback, mut clock) in &mut q {
        if !(changed.contains(entity) || gone.contains(&entity)) {
            continue;
        }
        let Ok(mut player) = players.get_mut(clock.player) else { continue };
        let (seek, paused) = player
            .animation(clock.node)
            .map_or((0.0, !playback.started), |a| (clock.offset + a.seek_time(), a.is_paused()));
        let wanted = play.and_then(|p| {
            let l = loops.0.get(p.0);
            if l.is_none() {
                warn!("{entity} has no loop {} (it has {})", p.0, loops.0.len());
            }
            l
        });
        let (node, duration, offset, at) = match wanted {
            Some(l) => {
                let len = l.end_time - l.start_time;
                // where the take is, if inside the loop, else its start
                let at = if (l.start_time..l.end_time).contains(&seek) { seek - l.start_time } else { 0.0 };
                (l.node, len, l.start_time, at)
            }
            None => (playback.take_node, playback.take_duration, 0.0, seek.clamp(0.0, playback.take_duration)),
        };
        if (clock.node, clock.offset) == (node, offset) {
            continue;
        }
        player.stop_all();
        let a = player.play(node);
        a.set_repeat(RepeatAnimation::Forever).set_seek_time(at);
        if paused {
            a.pause();
        }
        *clock = ClipClock { node, duration, offset, ..*clock };
    }
}
