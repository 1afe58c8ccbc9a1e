//! Spawning a [`MotionAsset`] as an animated skeleton: joint entities under the
//! [`MotionClipRoot`] entity, which gets the `AnimationPlayer`, and, when it also has a
//! [`Segmenter`], the clip's offline segments and timeline markers.

use super::asset::MotionAsset;
use super::components::Segments;
use super::components::{SegmentLive, Segmenter, SkeletonJoints};
use super::known::{add_footsteps, add_markers, foot_events};
use super::live::SegmenterError;
use super::loops::{LoopSearch, SegmentLoops, loop_clips};
use crate::analysis::analyze;
use bevy::animation::{AnimatedBy, RepeatAnimation};
use bevy::platform::collections::HashMap;
use bevy::prelude::*;
use std::sync::Arc;

/// Plays a BVH or AMC asset on this entity: its skeleton is spawned as children, and the
/// motion loops with Bevy's `AnimationPlayer` (add [`PlayOnce`] to play it once).
#[derive(Component, Reflect, Clone, Debug)]
#[reflect(Component, Debug)]
#[require(Transform)]
pub struct MotionClipRoot(pub Handle<MotionAsset>);

/// Play a [`MotionClipRoot`] once instead of looping.
#[derive(Component, Reflect, Clone, Copy, Debug, Default)]
#[reflect(Component, Default, Debug)]
pub struct PlayOnce;

/// Added to a [`MotionClipRoot`] once its skeleton is spawned.
#[derive(Component, Reflect, Clone, Debug)]
#[reflect(Component, Debug)]
pub struct MotionPlayback {
    /// The clip being played (with timeline markers when segmented).
    pub clip: Handle<AnimationClip>,
    /// Playback starts the frame after spawning, so the first sampled pose is frame 0.
    pub(crate) started: bool,
    /// The whole clip's node and duration (what [`PlayLoop`](super::PlayLoop)'s removal
    /// goes back to).
    pub(crate) take_node: AnimationNodeIndex,
    pub(crate) take_duration: f32,
}

/// The animation whose clock a segmenter entity follows: its stream time for live
/// segmentation, and its clip time for the [`CurrentSegment`](super::CurrentSegment) of a
/// known clip. Added by [`MotionClipRoot`]; add it to a glTF avatar to follow its player.
#[derive(Component, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Component, Debug)]
pub struct ClipClock {
    /// The entity with the `AnimationPlayer`.
    pub player: Entity,
    /// The animation's node in the player's graph.
    pub node: AnimationNodeIndex,
    /// Clip duration in seconds.
    pub duration: f32,
    /// Take time of the clip's start, seconds: 0 for a whole take, a loop's start while
    /// [`PlayLoop`](super::PlayLoop) plays it.
    pub offset: f32,
}

impl ClipClock {
    /// Continuous clip time of `player` in seconds: loops add up, so it only grows while
    /// playing forward.
    pub fn stream_time(&self, player: &AnimationPlayer) -> Option<f64> {
        let a = player.animation(self.node)?;
        let seek = a.seek_time() as f64;
        Some(match a.repeat_mode() {
            RepeatAnimation::Never => seek,
            _ => a.completions() as f64 * self.duration as f64 + seek,
        })
    }

    /// Clip time of `player` within the clip, in seconds.
    pub fn clip_time(&self, player: &AnimationPlayer) -> Option<f32> {
        Some(player.animation(self.node)?.seek_time().clamp(0.0, self.duration))
    }

    /// Time in the take of `player`'s pose, seconds: the clip time plus [`ClipClock::offset`].
    pub fn take_time(&self, player: &AnimationPlayer) -> Option<f32> {
        Some(self.offset + self.clip_time(player)?)
    }
}

/// What every entity playing one motion asset with one [`Segmenter`] setting shares: the
/// offline analysis, the clip with its markers, and the animation graph. Built by the first
/// entity, reused by the rest (a thousand copies of a clip are analysed once and hold no
/// copy of its curves).
struct KnownClip {
    /// The clip's segments, or why it could not be segmented with the settings (`None`:
    /// no analysis asked for).
    analysis: Option<Result<Segments, String>>,
    /// The loops of its segments, when a [`LoopSearch`] asked for them.
    loops: Option<SegmentLoops>,
    graph: Handle<AnimationGraph>,
    node: AnimationNodeIndex,
    clip: Handle<AnimationClip>,
}

/// The shared analyses, clips and graphs alive, by asset and settings (`None`: no segmenter). An entry is
/// dropped when its asset changes or is removed.
#[derive(Resource, Default)]
pub struct KnownClips(HashMap<(AssetId<MotionAsset>, Option<String>), Arc<KnownClip>>);

impl KnownClips {
    /// Number of (asset, settings) pairs analysed and kept.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether none is kept.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

/// Forgets the shared analyses of motion assets that changed or went away.
pub fn forget_changed_clips(mut events: MessageReader<AssetEvent<MotionAsset>>, mut known: ResMut<KnownClips>) {
    for ev in events.read() {
        if let AssetEvent::Modified { id } | AssetEvent::Removed { id } | AssetEvent::Unused { id } = ev {
            known.0.retain(|(asset, _), _| asset != id);
        }
    }
}

/// The shared analysis, clip, loops and graph of `motion` under `segmenter` (and
/// `search`), built on first use.
fn known_clip(
    known: &mut KnownClips,
    id: AssetId<MotionAsset>,
    motion: &MotionAsset,
    (segmenter, search): (Option<&Segmenter>, Option<&LoopSearch>),
    clips: &mut Assets<AnimationClip>,
    graphs: &mut Assets<AnimationGraph>,
) -> Arc<KnownClip> {
    // the settings' Debug text is the key: it prints every field, floats exactly
    let key = (id, segmenter.map(|s| format!("{s:?} {search:?}")));
    if let Some(k) = known.0.get(&key) {
        return Arc::clone(k);
    }
    let mut clip = motion.clip.clone();
    let mut graph = AnimationGraph::new();
    let mut loops = None;
    let analysis = segmenter.map(|seg| {
        // the skeleton's positions, once for the segments, the footsteps and the loops
        let posed = motion.skeleton.to_clip();
        let feet = foot_events(&posed);
        match analyze(&posed, &seg.analysis_options()) {
            Ok(a) => {
                let s = Segments::from_analysis(&a);
                if let Some(mut marked) = clips.get(&motion.clip).cloned() {
                    add_markers(&mut marked, &s);
                    add_footsteps(&mut marked, &feet);
                    clip = clips.add(marked);
                }
                if let Some(search) = search {
                    loops = Some(SegmentLoops(loop_clips(motion, &posed, &a, search, &feet, clips, &mut graph)));
                }
                Ok(s)
            }
            Err(e) => {
                warn!("segmenting the clip of {id}: {e}");
                Err(e.to_string())
            }
        }
    });
    let node = graph.add_clip(clip.clone(), 1.0, graph.root);
    let k = Arc::new(KnownClip { analysis, loops, graph: graphs.add(graph), node, clip });
    known.0.insert(key, Arc::clone(&k));
    k
}

/// Spawns the skeleton of every [`MotionClipRoot`] whose asset has loaded.
pub fn spawn_motion_clips(
    mut commands: Commands,
    roots: Query<
        (Entity, &MotionClipRoot, Option<&Segmenter>, Option<&LoopSearch>, Has<PlayOnce>, Has<SegmentLive>),
        Without<MotionPlayback>,
    >,
    motions: Res<Assets<MotionAsset>>,
    mut clips: ResMut<Assets<AnimationClip>>,
    mut graphs: ResMut<Assets<AnimationGraph>>,
    mut known: ResMut<KnownClips>,
) {
    for (entity, root, segmenter, search, once, live) in &roots {
        let Some(motion) = motions.get(&root.0) else { continue };
        let s = &motion.skeleton;
        let n = s.points();
        // parents first, whatever order the file listed them in
        let mut order: Vec<usize> = Vec::with_capacity(n);
        let mut placed = vec![false; n];
        while order.len() < n {
            let before = order.len();
            for p in 0..n {
                if !placed[p] && s.parents[p].is_none_or(|q| placed[q]) {
                    placed[p] = true;
                    order.push(p);
                }
            }
            if order.len() == before {
                break; // a cycle cannot come out of the loaders; do not spin on one
            }
        }
        let mut joints = vec![Entity::PLACEHOLDER; n];
        for &p in &order {
            let (t, r) = s.local(0, p);
            let parent = s.parents[p].map_or(entity, |q| joints[q]);
            joints[p] = commands
                .spawn((
                    Name::new(s.names[p].clone()),
                    Transform::from_translation(t.as_vec3()).with_rotation(r.as_quat()),
                    motion.targets[p],
                    AnimatedBy(entity),
                    ChildOf(parent),
                ))
                .id();
        }
        // a clip segmented live is not analysed: its segments come as they are found
        let analysed = segmenter.filter(|_| !live);
        let shared = known_clip(&mut known, root.0.id(), motion, (analysed, search), &mut clips, &mut graphs);
        match &shared.analysis {
            Some(Ok(segments)) => {
                commands.entity(entity).insert((segments.clone(), super::CurrentSegment::default()));
            }
            // kept until the segmenter changes, as for live settings that cannot work
            Some(Err(e)) => {
                commands.entity(entity).insert(SegmenterError(e.clone()));
            }
            None => {}
        }
        if let Some(loops) = &shared.loops {
            commands.entity(entity).insert(loops.clone());
        }
        let node = shared.node;
        let mut player = AnimationPlayer::default();
        let active = player.play(node);
        if !once {
            active.repeat();
        }
        active.pause();
        commands.entity(entity).insert((
            player,
            AnimationGraphHandle(shared.graph.clone()),
            MotionPlayback {
                clip: shared.clip.clone(),
                started: false,
                take_node: node,
                take_duration: motion.duration,
            },
            ClipClock { player: entity, node, duration: motion.duration, offset: 0.0 },
            SkeletonJoints { joints, parents: s.parents.clone(), names: s.names.clone() },
        ));
    }
}

/// Takes back what [`spawn_motion_clips`] added to a motion clip's entity and despawns its
/// remaining `joints`, so that it is spawned again, from the start, on the next update.
pub fn unspawn_motion_clip(e: &mut EntityCommands<'_>, joints: &[Entity]) {
    for &j in joints {
        e.commands().entity(j).try_despawn();
    }
    e.remove::<(
        MotionPlayback,
        AnimationPlayer,
        AnimationGraphHandle,
        ClipClock,
        super::Segments,
        super::CurrentSegment,
        SkeletonJoints,
        SegmentLoops,
    )>();
}

/// Spawns a motion clip again when one of its joints is gone (a scene or the app despawned
/// it); clips segmented live notice it as they sample ([`super::live`]).
pub fn respawn_broken_clips(
    mut commands: Commands,
    clips: Query<(Entity, &SkeletonJoints), (With<MotionPlayback>, Without<super::LiveSegmentation>)>,
    exists: Query<()>,
) {
    for (entity, joints) in &clips {
        if joints.joints.iter().any(|&j| !exists.contains(j)) {
            unspawn_motion_clip(&mut commands.entity(entity), &joints.joints);
        }
    }
}

/// Starts playback one frame after spawning (the spawn frame shows and samples frame 0).
pub fn start_motion_playback(mut q: Query<(&mut AnimationPlayer, &mut MotionPlayback, &ClipClock)>) {
    for (mut player, mut playback, clock) in &mut q {
        if !playback.started {
            playback.started = true;
            if let Some(a) = player.animation_mut(clock.node) {
                a.resume();
            }
        }
    }
}
