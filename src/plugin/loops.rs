//! Loops of known clips (issue 25): with a [`LoopSearch`] beside its [`Segmenter`](super::Segmenter),
//! a motion clip's segments are searched for loops once (shared by every entity playing the
//! asset with those settings), each becomes an `AnimationClip` of its own in the entity's
//! animation graph, listed in [`SegmentLoops`]; [`PlayLoop`] plays one over and over.
//!
//! A loop clip holds the frames `mocap-seg loops --out` writes for it (the same
//! [`playable_loops`]: in place, its turn taken out, its seam eased; loops that cannot play
//! seamlessly are left out), and its first frame again one frame time after its last, so
//! Bevy's repeat wraps from a pose to the same pose. Bevy's player has no root motion:
//! [`RootMotion`] on the entity puts the loop's travel and turn back by moving the entity. The
//! take's Foot Strikes inside the loop are its [`Footstep`] events, on every cycle.

use super::asset::{MotionAsset, build_clip};
use super::components::Footstep;
use super::spawn::{ClipClock, MotionPlayback};
use crate::analysis::Analysis;
use crate::analysis::loops::loops_of;
use crate::cut::align::{Alignment, Planar};
use crate::cut::loops::{LoopClipOptions, LoopSource};
use crate::cut::playable::playable_loops;
use crate::method::contacts::{FootEvent, FootEventKind};
use crate::method::gait::horizontal_axes;
use crate::method::loops::LoopOptions;
use crate::motion::Clip;
use crate::motion::bvh::Bvh;
use bevy::animation::RepeatAnimation;
use bevy::prelude::*;

/// Search a [`MotionClipRoot`](super::MotionClipRoot)'s segments for loops (it needs a
/// [`Segmenter`](super::Segmenter)): how loops are found, and how their clips are made.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct LoopSearch {
    /// How loops are found (as `mocap-seg loops`).
    pub find: LoopOptions,
    /// How their clips are made (as `mocap-seg loops --out`: seamless by default).
    pub clip: LoopClipOptions,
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
    /// The travel and turn taken out of it, which [`RootMotion`] puts back.
    pub motion: LoopMotion,
}

/// The motion taken out of a loop clip (it plays in place), in the clip's axes (Y up, the
/// file's units): over one loop, a turn about the vertical through `pivot`, then a move.
#[derive(Clone, Copy, Debug, Default, PartialEq, Reflect)]
pub struct LoopMotion {
    /// The root's place at the loop's first frame.
    pub pivot: Vec3,
    /// Radians over one loop, counter-clockwise seen from above.
    pub turn: f32,
    /// The horizontal move over one loop, X and Z.
    pub shift: Vec2,
}

impl LoopMotion {
    fn of(al: Option<Alignment>) -> LoopMotion {
        let Some(al) = al else { return LoopMotion::default() };
        let (a, b) = horizontal_axes(al.up);
        let (mut pivot, mut shift) = ([0.0f32; 3], [0.0f32; 3]);
        (pivot[a], pivot[b]) = (al.pivot[0] as f32, al.pivot[1] as f32);
        (shift[a], shift[b]) = (al.motion.shift[0] as f32, al.motion.shift[1] as f32);
        LoopMotion { pivot: Vec3::from_array(pivot), turn: al.motion.turn as f32, shift: Vec2::new(shift[0], shift[2]) }
    }

    /// Where `cycles` loops (any number, fractions too) take the clip: the screw of the
    /// loop's motion, so whole loops add up exactly and a fraction lies on the same path.
    pub fn after(&self, cycles: f32) -> Transform {
        let (a, b) = horizontal_axes(1);
        let s = [self.shift.x as f64, 0.0, self.shift.y as f64];
        let m = Planar { turn: self.turn as f64, shift: [s[a], s[b]] }.fraction(cycles as f64);
        let mut d = [0.0f32; 3];
        (d[a], d[b]) = (m.shift[0] as f32, m.shift[1] as f32);
        let rotation = Quat::from_rotation_y(m.turn as f32);
        // turn about the pivot, then move
        let translation = self.pivot + Vec3::from_array(d) - rotation * self.pivot;
        Transform { translation, rotation, scale: Vec3::ONE }
    }
}

/// Moves its entity by the root motion of the loop it plays ([`PlayLoop`]): the loop plays in
/// place, and this puts its travel and turn back, so a walk loop walks on and a turning loop
/// turns. Cleared when no loop plays; the entity stays where the last loop left it.
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Reflect)]
#[reflect(Component, Debug)]
pub struct RootMotion {
    /// The entity's transform when the loop began (set when a loop starts playing).
    pub base: Option<Transform>,
    /// The loop it was set for.
    pub node: Option<AnimationNodeIndex>,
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
    let source = LoopSource::skeleton(Bvh::from_posed(&motion.skeleton));
    let (played, rejected) = match playable_loops(&source, &found, search.clip) {
        Ok(p) => p,
        Err(e) => {
            warn!("no loops: {e}");
            return Vec::new();
        }
    };
    for r in rejected {
        debug!("the loop of segment {} is left out: {}", r.segment, r.why);
    }
    let mut out = Vec::new();
    for (l, p) in played {
        let (mut clip, _, _) = build_clip(&source.periodic_poses(&p.rows));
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
            motion: LoopMotion::of(p.alignment),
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

/// Moves entities with [`RootMotion`] by the loop they play: the entity's transform when the
/// loop began, then the loop's motion over the cycles played so far (whole and part).
pub fn apply_root_motion(
    mut q: Query<(&mut RootMotion, &mut Transform, Option<&PlayLoop>, &SegmentLoops, &ClipClock)>,
    players: Query<&AnimationPlayer>,
) {
    for (mut rm, mut transform, play, loops, clock) in &mut q {
        let Some(l) = play.and_then(|p| loops.0.get(p.0)).filter(|l| l.node == clock.node) else {
            if rm.base.is_some() {
                *rm = RootMotion::default();
            }
            continue;
        };
        let Some(active) = players.get(clock.player).ok().and_then(|p| p.animation(clock.node)) else { continue };
        let len = l.end_time - l.start_time;
        let cycles = active.completions() as f32 + (active.seek_time() / len).clamp(0.0, 1.0);
        if rm.node != Some(l.node) {
            // where the entity is now is where the loop is now (it may start part way in)
            let undo = l.motion.after(cycles).to_matrix().inverse();
            let base = Transform::from_matrix(transform.to_matrix() * undo);
            *rm = RootMotion { base: Some(base), node: Some(l.node) };
        }
        let base = rm.base.unwrap_or(*transform);
        *transform = base.mul_transform(l.motion.after(cycles));
    }
}
