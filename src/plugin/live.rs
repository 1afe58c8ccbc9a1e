//! Live segmentation: each frame, after transform propagation, the selected joints' world
//! positions (relative to the segmenter entity) are resampled to the analysis rate from
//! the frame's actual time and fed to the core's online segmenter.
//!
//! The clock is the followed animation's own (continuous) time for an entity with a
//! [`ClipClock`] (every [`MotionClipRoot`](super::MotionClipRoot) has one),
//! and the app's virtual time otherwise, so frame-rate changes do not move boundaries.

use super::components::{
    CurrentSegment, FinishSegmentation, MocapSegSettings, SegmentBoundary, Segmenter, Segments, SkeletonJoints,
};
use super::spawn::ClipClock;
use super::stream::MotionStream;
use crate::analysis::Boundary;
use crate::analysis::live::{LiveAnalyzer, Resampler, segment_number};
use crate::motion::select::select_indices;
use crate::segment::{ParamError, SegmentParams};
use bevy::mesh::skinning::SkinnedMesh;
use bevy::prelude::*;

/// Per-entity state of a live segmentation (added by the plugin). Buffers are allocated
/// once; sampling a frame allocates nothing.
/// (Reflected for inspectors: the joints, levels, rate and progress; the analyzer's buffers
/// are not.)
#[derive(Component, Reflect, Debug)]
#[reflect(Component, Debug, from_reflect = false)]
pub struct LiveSegmentation {
    /// Sampled joints (a subset of [`SkeletonJoints`] when points are selected).
    pub joints: Vec<Entity>,
    params: Vec<SegmentParams>,
    fps: f64,
    #[reflect(ignore)]
    seg: LiveAnalyzer,
    /// Joint positions sampled this frame.
    #[reflect(ignore)]
    cur: Vec<f64>,
    /// Frame samples to analysis ticks (the same resampler as `mocap-seg live`).
    #[reflect(ignore)]
    resampler: Resampler,
    /// App time accumulated since the stream started (clock of entities without a clip).
    elapsed: f64,
    /// Boundaries found so far, per level.
    found: Vec<usize>,
    /// Boundaries confirmed this frame, waiting to be emitted (capacity kept between frames).
    #[reflect(ignore)]
    pending: Vec<Boundary>,
    /// A sampled joint no longer exists.
    lost: bool,
    /// A new stream started since the last sequential pass (its live tracks start empty).
    restarted: bool,
}

/// A clock that jumps forward by more than this (seconds) is a seek, not a slow frame: a new
/// stream starts there instead of interpolating motion across the gap.
pub const SEEK_GAP_SECONDS: f64 = 0.5;

/// Put by the plugin on a [`Segmenter`] entity whose settings cannot be used (the message
/// says why); removed when the [`Segmenter`] changes, so the user's component is never taken.
#[derive(Component, Reflect, Clone, Debug, PartialEq, Eq)]
#[reflect(Component, Debug)]
pub struct SegmenterError(pub String);

impl LiveSegmentation {
    /// State for a segmenter sampling `joints` (whose parents, as indices into `joints`, give
    /// the body frame), at `params` (the segmenter's, or those its known clip's analysis chose).
    pub fn new(
        seg: &Segmenter,
        joints: Vec<Entity>,
        parents: Vec<Option<usize>>,
        params: Vec<SegmentParams>,
    ) -> Result<Self, ParamError> {
        let dim = 3 * joints.len();
        let mut analyzer = LiveAnalyzer::new(&seg.analysis_options(), &params, joints.len(), Some(parents))?;
        analyzer.set_provisional(seg.provisional);
        Ok(LiveSegmentation {
            seg: analyzer,
            cur: vec![0.0; dim],
            resampler: Resampler::new(seg.options.fps, dim),
            elapsed: 0.0,
            found: vec![0; params.len()],
            pending: Vec::with_capacity(4 * params.len()),
            lost: false,
            restarted: false,
            fps: seg.options.fps,
            params,
            joints,
        })
    }

    /// Analysis frames between a motion and the earliest moment a boundary at it can be
    /// confirmed, per level.
    pub fn latency(&self, level: usize) -> usize {
        self.seg.latency(level)
    }

    /// Clock time (seconds) of the current stream's frame 0: a stream restarted by a seek
    /// counts its frames from its first sample.
    pub fn stream_start(&self) -> f64 {
        self.resampler.start()
    }

    /// Heap bytes this entity's live segmentation holds (not counted: the kernels, shared by
    /// every stream of the same widths, and the new frames' distances, one buffer per
    /// thread): the issue-9 memory figure per skeleton.
    pub fn heap_bytes(&self) -> usize {
        self.seg.heap_bytes()
            + self.resampler.heap_bytes()
            + 8 * self.cur.capacity()
            + self.joints.capacity() * size_of::<Entity>()
            + self.params.capacity() * size_of::<SegmentParams>()
            + self.found.capacity() * size_of::<usize>()
            + self.pending.capacity() * size_of::<Boundary>()
    }

    /// Analysis frames fed so far in this stream.
    pub fn frames(&self) -> u64 {
        self.resampler.ticks()
    }

    /// Whether a stream is running (a sample was taken since the start or the last finish).
    fn started(&self) -> bool {
        self.resampler.last_time().is_some()
    }

    /// Takes the sample in `self.cur` at stream time `t`, pushes every analysis tick up to
    /// `t` (interpolating from the previous sample) and reports confirmed boundaries.
    fn advance(&mut self, t: f64, mut emit: impl FnMut(Boundary)) {
        // samples within this much before the last count as at it (f32 clocks drift)
        let eps = 1e-3 / self.fps;
        match self.resampler.last_time() {
            Some(last) if t >= last - eps && t <= last + SEEK_GAP_SECONDS => {}
            // first sample, or the clock jumped (a seek either way): a new stream starts here
            _ => self.restart(),
        }
        let seg = &mut self.seg;
        self.resampler.push(t, &self.cur, |tick| {
            for &b in seg.push(tick) {
                emit(b);
            }
        });
    }

    fn restart(&mut self) {
        self.seg.reset();
        self.resampler.reset();
        self.restarted = true;
        self.found.iter_mut().for_each(|c| *c = 0);
    }

    /// Ends the stream: flushes the segmenter, returns its last boundaries, and starts
    /// afresh at the next sample.
    pub fn finish(&mut self) -> Vec<Boundary> {
        let out = self.seg.finish();
        self.resampler.reset();
        self.elapsed = 0.0;
        out
    }
}

/// Finds the joints of skinned avatars: for a [`Segmenter`] entity without
/// [`SkeletonJoints`], the union of the joints of every `SkinnedMesh` below it.
pub fn find_skinned_joints(
    mut commands: Commands,
    avatars: Query<Entity, (With<Segmenter>, Without<SkeletonJoints>, Without<MotionStream>)>,
    children: Query<&Children>,
    skinned: Query<&SkinnedMesh>,
    parents: Query<&ChildOf>,
    names: Query<&Name>,
) {
    for avatar in &avatars {
        let mut joints: Vec<Entity> = Vec::new();
        for e in children.iter_descendants(avatar) {
            if let Ok(mesh) = skinned.get(e) {
                for &j in &mesh.joints {
                    if !joints.contains(&j) {
                        joints.push(j);
                    }
                }
            }
        }
        if joints.is_empty() {
            continue; // not spawned yet: look again next frame
        }
        let parents_of: Vec<Option<usize>> = joints
            .iter()
            .map(|&j| {
                let mut p = parents.get(j).ok().map(ChildOf::parent);
                while let Some(e) = p {
                    if let Some(k) = joints.iter().position(|&x| x == e) {
                        return Some(k);
                    }
                    p = parents.get(e).ok().map(ChildOf::parent);
                }
                None
            })
            .collect();
        let names_of =
            joints.iter().map(|&j| names.get(j).map_or_else(|_| format!("{j}"), |n| n.as_str().to_string())).collect();
        commands.entity(avatar).insert(SkeletonJoints { joints, parents: parents_of, names: names_of });
    }
}

/// Creates the live state of every segmenter whose joints are known.
pub fn start_live_segmentation(
    mut commands: Commands,
    settings: Res<MocapSegSettings>,
    q: Query<
        (Entity, &Segmenter, &SkeletonJoints, Option<&Segments>),
        (Without<LiveSegmentation>, Without<SegmenterError>, Without<MotionStream>),
    >,
) {
    for (entity, seg, sk, segments) in &q {
        if segments.is_some_and(|s| s.known_clip) {
            continue; // its boundaries are its analysis's, sent at its markers
        }
        let indices: Result<Vec<usize>, String> = match &seg.options.points {
            Some(list) => select_indices(&sk.names, list).map_err(|e| e.to_string()),
            None => Ok((0..sk.joints.len()).collect()),
        };
        let params = seg.params();
        let state = indices.map_err(ParamError::Unusable).and_then(|idx| {
            let joints = idx.iter().map(|&i| sk.joints[i]).collect();
            let parents = idx
                .iter()
                .map(|&i| {
                    // the nearest selected ancestor
                    let mut p = sk.parents.get(i).copied().flatten();
                    while let Some(q) = p {
                        if let Some(k) = idx.iter().position(|&x| x == q) {
                            return Some(k);
                        }
                        p = sk.parents.get(q).copied().flatten();
                    }
                    None
                })
                .collect();
            let mut state = LiveSegmentation::new(seg, joints, parents, params?)?;
            state.seg.set_store(settings.live_store);
            // entities take their block's turn on different frames
            state.seg.set_block(settings.live_block, entity.index_u32() as usize);
            Ok(state)
        });
        match state {
            Ok(state) => {
                let segments = Segments::live(seg.options.fps, &state.params);
                commands.entity(entity).insert((segments, state, CurrentSegment::default()));
            }
            Err(e) => {
                warn!("cannot segment {entity}: {e}");
                // not retried every frame, and the user's component stays
                commands.entity(entity).insert(SegmenterError(e.to_string()));
            }
        }
    }
}

/// Samples every live segmenter for this frame: in parallel over entities, then the
/// boundaries found are emitted in one sequential pass.
pub fn sample_live_segmentation(
    time: Res<Time>,
    mut q: Query<(Entity, &GlobalTransform, &mut LiveSegmentation, Option<&mut Segments>, Option<&ClipClock>)>,
    players: Query<&AnimationPlayer>,
    joints: Query<&GlobalTransform>,
    motion_clips: Query<(), With<super::MotionClipRoot>>,
    skeletons: Query<&SkeletonJoints>,
    mut writer: MessageWriter<SegmentBoundary>,
    mut commands: Commands,
) {
    let dt = time.delta_secs_f64();
    q.par_iter_mut().for_each(|(_, root, mut live, _, clip)| {
        let inv = root.affine().inverse();
        let live = &mut *live;
        for (k, &j) in live.joints.iter().enumerate() {
            let Ok(g) = joints.get(j) else {
                live.lost = true;
                return;
            };
            let p = inv.transform_point3(g.translation());
            live.cur[3 * k] = p.x as f64;
            live.cur[3 * k + 1] = p.y as f64;
            live.cur[3 * k + 2] = p.z as f64;
        }
        let t = match clip.and_then(|c| players.get(c.player).ok().and_then(|p| c.stream_time(p))) {
            Some(t) => t,
            None => {
                if live.started() {
                    live.elapsed += dt;
                }
                live.elapsed
            }
        };
        let mut pending = std::mem::take(&mut live.pending);
        live.advance(t, |b| pending.push(b));
        live.pending = pending;
    });
    for (entity, _, mut live, mut segments, _) in &mut q {
        if live.lost {
            // a joint is gone (a scene respawns its instance when its asset changes, or the
            // app despawned it): find or spawn the joints again and start a new stream
            let mut e = commands.entity(entity);
            if motion_clips.contains(entity) {
                let all = skeletons.get(entity).map(|s| s.joints.clone()).unwrap_or_default();
                super::spawn::unspawn_motion_clip(&mut e, &all);
            }
            e.remove::<(LiveSegmentation, SkeletonJoints)>();
            continue;
        }
        if std::mem::take(&mut live.restarted) {
            // a new stream: its boundaries do not continue the old one's
            if let Some(s) = segments.as_deref_mut().filter(|s| !s.known_clip) {
                s.levels.iter_mut().for_each(|t| {
                    t.boundaries.clear();
                    t.segments.clear();
                });
            }
        }
        if live.pending.is_empty() {
            continue;
        }
        let live = &mut *live;
        for &b in &live.pending {
            let index = segment_number(&mut live.found, &b);
            let ev = SegmentBoundary::emit(entity, index, b, live.fps, segments.as_deref_mut());
            writer.write(ev);
            commands.trigger(ev);
        }
        live.pending.clear();
    }
}

/// Applies a changed [`Segmenter`]: a motion clip is spawned again with the new settings
/// (offline segments and markers included, playback from the start); a glTF avatar's live
/// segmentation restarts (a [`MotionStream`] restarts in its own system). A
/// [`SegmenterError`] is cleared so the new settings are tried.
pub fn apply_changed_segmenters(
    mut commands: Commands,
    q: Query<
        (Entity, Has<super::MotionClipRoot>, Has<super::MotionPlayback>, Option<&Segments>),
        (Changed<Segmenter>, Without<MotionStream>),
    >,
    joints: Query<&SkeletonJoints>,
) {
    for (entity, is_clip, spawned, segments) in &q {
        let mut e = commands.entity(entity);
        e.remove::<(LiveSegmentation, SegmenterError)>();
        if is_clip && spawned {
            let all = joints.get(entity).map(|s| s.joints.clone()).unwrap_or_default();
            super::spawn::unspawn_motion_clip(&mut e, &all);
        } else if !is_clip && segments.is_some_and(|s| !s.known_clip) {
            e.remove::<Segments>();
        }
    }
}

/// Flushes a live segmentation on request.
pub fn on_finish_segmentation(
    ev: On<FinishSegmentation>,
    mut q: Query<(&mut LiveSegmentation, Option<&mut Segments>)>,
    mut writer: MessageWriter<SegmentBoundary>,
    mut commands: Commands,
) {
    let entity = ev.event().entity;
    let Ok((mut live, mut segments)) = q.get_mut(entity) else { return };
    let fps = live.fps;
    let mut found = live.found.clone();
    for b in live.finish() {
        let index = segment_number(&mut found, &b);
        let e = SegmentBoundary::emit(entity, index, b, fps, segments.as_deref_mut());
        writer.write(e);
        commands.trigger(e);
    }
}

/// Keeps [`CurrentSegment`] up to date: for a segmented clip, the segment of the analysis
/// frame nearest the clip time (so the colour changes at the boundary's frame, loops
/// included, and `f32` clock drift does not matter); else from the live boundaries found.
pub fn update_current_segment(
    settings: Res<MocapSegSettings>,
    mut q: Query<(&mut CurrentSegment, &Segments, Option<&ClipClock>, Option<&LiveSegmentation>)>,
    players: Query<&AnimationPlayer>,
) {
    for (mut current, segments, clock, live) in &mut q {
        let index = match (segments.known_clip, clock.and_then(|c| players.get(c.player).ok().map(|p| (c, p)))) {
            (true, Some((clock, player))) => clock
                .take_time(player)
                .map_or(0, |t| segments.levels.first().map_or(0, |l| l.segment_at(t as f64, segments.fps))),
            // live tracks: as many segments started as boundaries found in this stream
            _ => live.map_or_else(
                || segments.levels.first().map_or(0, |l| l.boundaries.len()),
                |l| l.found.first().copied().unwrap_or(0),
            ),
        };
        let kind = segments.levels.first().and_then(|l| l.segments.get(index)).and_then(|s| s.kind);
        let next = CurrentSegment { index, kind, color_index: settings.color_by.index(index, kind) };
        if *current != next {
            *current = next;
        }
    }
}
