//! The plugin's data types: what a user puts on an entity ([`Segmenter`]), what the plugin
//! maintains ([`Segments`], [`CurrentSegment`], [`SkeletonJoints`]) and what it emits
//! ([`SegmentBoundary`], [`SegmentMarker`]). All are plain data, usable without an `App`.

use crate::analysis::{AnalysisOptions, Boundary, Segment, segments_from};
pub use crate::palette::ColorBy;
use crate::palette::segment_color;
use crate::segment::{ParamError, SegmentOptions, SegmentParams, Store};
use bevy::prelude::*;

pub use crate::analysis::granularity::Granularity;

pub use crate::analysis::BoundaryState;
pub use crate::analysis::live::LIVE_AUTO_WINDOW_SECONDS;

/// Segment this entity's skeleton: put it on a [`MotionClipRoot`](super::MotionClipRoot)
/// entity, or on the root of a spawned glTF avatar (its joints are found from
/// `SkinnedMesh`). Positions are taken relative to this entity, so where the avatar stands
/// and how it is scaled do not change the result. The default is the CLI's default method
/// (body-centric features, prominent peaks, automatic window); [`Segmenter::paper`] is the
/// paper's.
#[derive(Component, Reflect, Clone, Debug, Default, PartialEq)]
#[reflect(Component, Default, Debug)]
pub struct Segmenter {
    /// What decides the segmentation: the options of `mocap-seg segment`, the same type. A
    /// clip known in advance is analysed with them (its `mode` included); live input is
    /// segmented online at its levels, the first of which colours the avatar.
    pub options: AnalysisOptions,
    /// Also send each live boundary as soon as the novelty peaks, then again confirmed or
    /// withdrawn ([`SegmentBoundary::state`]; prominent peaks only, default off).
    pub provisional: bool,
}

impl Segmenter {
    /// One level with the given window in seconds (filter = window / 4).
    pub fn window_seconds(seconds: f64) -> Self {
        Self::levels([SegmentOptions::window_seconds(seconds)])
    }

    /// One level at a granularity relative to the automatic window.
    pub fn granularity(g: Granularity) -> Self {
        Self::levels([SegmentOptions { window: g.width(), ..Default::default() }])
    }

    /// The paper's method exactly: world velocities, every peak above theta, an 8 s window.
    pub fn paper() -> Self {
        Segmenter { options: AnalysisOptions::paper(), provisional: false }
    }

    /// Several levels at once, sharing one window (coarse first colours the avatar).
    pub fn levels(levels: impl IntoIterator<Item = SegmentOptions>) -> Self {
        let options = AnalysisOptions { levels: levels.into_iter().collect(), ..Default::default() };
        Segmenter { options, provisional: false }
    }

    /// The same settings with a joint selection (names or glob patterns).
    pub fn with_points(mut self, points: impl Into<String>) -> Self {
        self.options.points = Some(points.into());
        self
    }

    /// The same settings with another analysis rate.
    pub fn with_fps(mut self, fps: f64) -> Self {
        self.options.fps = fps;
        self
    }

    /// The options a known clip is analysed with: the segmenter's, with the novelty curves
    /// kept (the timeline draws them).
    pub fn analysis_options(&self) -> AnalysisOptions {
        AnalysisOptions { curves: true, ..self.options.clone() }
    }

    /// The levels resolved to frames at the analysis rate; an automatic window's central
    /// window is [`LIVE_AUTO_WINDOW_SECONDS`] times its factor (the level runs the octave
    /// around it).
    pub fn params(&self) -> Result<Vec<SegmentParams>, ParamError> {
        if self.options.levels.is_empty() {
            return Err(ParamError::unusable("a segmenter needs at least one level"));
        }
        crate::analysis::live::live_params(&self.options)
    }
}

/// Segment a [`MotionClipRoot`](super::MotionClipRoot)'s clip live, as it plays, as if its
/// motion were not known in advance: no analysis of the clip and no markers; the online
/// segmenter confirms each [`SegmentBoundary`] half a window and a filter after it, as it
/// would for a stream or a skinned avatar. Without it, a clip's boundaries come from its
/// analysis, on its markers. (What a benchmark of live crowds, or a demonstration of the
/// live latency, wants.) It is read when the clip spawns: added or removed later, it applies
/// with the next change of the entity's [`Segmenter`].
#[derive(Component, Reflect, Clone, Copy, Debug, Default, PartialEq, Eq)]
#[reflect(Component, Default, Debug)]
pub struct SegmentLive;

/// The joints a segmenter samples, in sampling order, with the nearest joint ancestor of
/// each (for drawing bones).
#[derive(Component, Reflect, Clone, Debug, Default, PartialEq)]
#[reflect(Component, Default, Debug)]
pub struct SkeletonJoints {
    /// Joint entities.
    pub joints: Vec<Entity>,
    /// Parent joint (index into `joints`) of each.
    pub parents: Vec<Option<usize>>,
    /// Joint names.
    pub names: Vec<String>,
}

/// One level's segments. For a clip known in advance they cover the clip (clip seconds);
/// for live input they accumulate as boundaries are confirmed (stream seconds).
#[derive(Reflect, Clone, Debug, PartialEq)]
pub struct SegmentTrack {
    /// Parameters in analysis frames.
    pub params: SegmentParams,
    /// Boundaries in time order.
    pub boundaries: Vec<Boundary>,
    /// Segments; for live input the last one is open-ended (its end is the latest sample).
    pub segments: Vec<Segment>,
    /// Smoothed novelty per analysis frame, where known.
    pub curve: Vec<Option<f64>>,
}

impl SegmentTrack {
    /// Index of the segment holding analysis frame `frame` (the last segment past the end).
    pub fn segment_at_frame(&self, frame: usize) -> usize {
        // boundaries at or before the frame each started a segment
        self.boundaries.partition_point(|b| b.frame <= frame)
    }

    /// Index of the segment holding the analysis frame nearest to `time` seconds at `fps`.
    pub fn segment_at(&self, time: f64, fps: f64) -> usize {
        self.segment_at_frame((time * fps).round().max(0.0) as usize)
    }
}

/// The segments of an entity, per level, kept where the UI can read them (Bevy cannot read
/// events back from an `AnimationClip`).
#[derive(Component, Reflect, Clone, Debug, Default, PartialEq)]
#[reflect(Component, Default, Debug)]
pub struct Segments {
    /// Whether the tracks cover a known clip (offline) rather than accumulating live.
    pub known_clip: bool,
    /// Analysis frame rate.
    pub fps: f64,
    /// One track per level of the [`Segmenter`].
    pub levels: Vec<SegmentTrack>,
}

impl Segments {
    /// Empty live tracks at `params`' levels, which fill as boundaries are confirmed.
    pub fn live(fps: f64, params: &[SegmentParams]) -> Self {
        let levels = params
            .iter()
            .map(|&params| SegmentTrack { params, boundaries: Vec::new(), segments: Vec::new(), curve: Vec::new() })
            .collect();
        Segments { known_clip: false, fps, levels }
    }

    /// The segments of a clip known in advance, from its analysis.
    pub fn from_analysis(a: &crate::analysis::Analysis) -> Self {
        Segments {
            known_clip: true,
            fps: a.fps,
            levels: a
                .levels
                .iter()
                .map(|l| SegmentTrack {
                    params: l.params,
                    boundaries: l.boundaries.clone(),
                    segments: l.segments.clone(),
                    curve: l.curve.clone(),
                })
                .collect(),
        }
    }
}

/// The segment the entity is in now (first level), and its colour.
#[derive(Component, Reflect, Clone, Copy, Debug, Default, PartialEq, Eq)]
#[reflect(Component, Default, Debug)]
pub struct CurrentSegment {
    /// 0-based segment index.
    pub index: usize,
    /// Its kind, where kinds are known (a clip segmented in advance).
    pub kind: Option<usize>,
    /// The palette index it is drawn in: the segment index, or with
    /// [`MocapSegSettings::color_by`] = [`ColorBy::Kind`] its kind.
    pub color_index: usize,
}

impl CurrentSegment {
    /// sRGB colour of the segment.
    pub fn srgb(&self) -> [u8; 3] {
        segment_color(self.color_index)
    }

    /// Bevy colour of the segment.
    pub fn color(&self) -> Color {
        let [r, g, b] = self.srgb();
        Color::srgb_u8(r, g, b)
    }
}

/// A boundary, sent as a message and triggered on the segmenter entity: for a clip known in
/// advance, as playback crosses it (with its [`SegmentMarker`], from the same analysis); for
/// live input ([`SegmentLive`] clips, skinned avatars, streams), when the online segmenter
/// confirms it.
#[derive(Message, EntityEvent, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Debug)]
pub struct SegmentBoundary {
    /// The entity with the [`Segmenter`].
    pub entity: Entity,
    /// Level (index into [`Segmenter::levels`]).
    pub level: usize,
    /// Index of the segment that starts here (the first boundary starts segment 1).
    pub index: usize,
    /// Analysis frame of the stream (frame 0 is the first sample).
    pub frame: usize,
    /// Seconds of the stream, `frame / fps`.
    pub time: f64,
    /// Smoothed novelty at the peak.
    pub novelty: f64,
    /// How much the peak stands out, 0..1 (prominence over height; 0 with the paper's rule;
    /// from the left side only while provisional).
    pub strength: f64,
    /// Confirmed; or, with [`Segmenter::provisional`], provisional (the novelty has just
    /// peaked; `index` is one more than the confirmed boundaries so far) or withdrawn. Only
    /// confirmed boundaries count as segments.
    pub state: BoundaryState,
    /// The scale it is found at: the level's window, seconds (an automatic level's central
    /// window). A clip's analysis says how much coarser each boundary persists
    /// ([`SegmentMarker::scale`]).
    pub scale: f64,
}

impl SegmentBoundary {
    /// The event of boundary `b` of `entity`, which starts segment `index`.
    pub fn of(entity: Entity, index: usize, b: &Boundary) -> SegmentBoundary {
        SegmentBoundary {
            entity,
            level: b.level,
            index,
            frame: b.frame,
            time: b.time,
            novelty: b.novelty,
            strength: b.strength,
            state: b.state,
            scale: b.scale,
        }
    }

    /// Builds the event of a live boundary and, for live tracks, records it (confirmed ones
    /// only), its segments at `fps`.
    pub(super) fn emit(
        entity: Entity,
        index: usize,
        b: Boundary,
        fps: f64,
        segments: Option<&mut Segments>,
    ) -> SegmentBoundary {
        if let Some(s) = segments.filter(|s| !s.known_clip && b.state == BoundaryState::Confirmed)
            && let Some(track) = s.levels.get_mut(b.level)
        {
            track.boundaries.push(b);
            let frames: Vec<usize> = track.boundaries.iter().map(|b| b.frame).collect();
            track.segments = segments_from(&frames, b.frame + 1, fps);
        }
        SegmentBoundary::of(entity, index, &b)
    }
}

/// Animation event added to a known clip at each boundary; fires on the `AnimationPlayer`
/// entity as playback crosses it, on every loop.
#[derive(bevy::animation::AnimationEvent, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Debug)]
pub struct SegmentMarker {
    /// Level.
    pub level: usize,
    /// Index of the segment that starts here.
    pub index: usize,
    /// Clip time in seconds.
    pub time: f32,
    /// The coarsest window (seconds) at which the boundary persists
    /// ([`Boundary::scale`](crate::analysis::Boundary::scale)).
    pub scale: f32,
    /// What the segment that starts here is as locomotion (walk, run, still; speed, which
    /// way, how it turns).
    pub locomotion: Option<crate::method::locomotion::Locomotion>,
}

/// Animation event added to a known clip at each Foot Strike its foot contacts give
/// ([`foot_contacts`](crate::analysis::feet::foot_contacts), the defaults); fires on the
/// `AnimationPlayer` entity as playback crosses it, on every loop: where a footstep sound goes.
#[derive(bevy::animation::AnimationEvent, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Debug)]
pub struct Footstep {
    /// Which foot comes down.
    pub side: crate::method::contacts::Side,
    /// Clip time in seconds.
    pub time: f32,
}

/// Ends a live segmentation: flushes the segmenter of `entity` (its last boundaries are
/// then emitted as [`SegmentBoundary`]) and starts a fresh stream.
#[derive(EntityEvent, Reflect, Clone, Copy, Debug, PartialEq, Eq)]
#[reflect(Debug)]
pub struct FinishSegmentation {
    /// The entity with the [`Segmenter`].
    pub entity: Entity,
}

/// Switches for what the plugin draws and tints.
#[derive(Resource, Reflect, Clone, Copy, Debug, PartialEq)]
#[reflect(Resource, Default, Debug)]
pub struct MocapSegSettings {
    /// Draw skeletons with gizmos in the current segment's colour.
    pub draw_skeletons: bool,
    /// Tint skinned avatars' materials with the current segment's colour.
    pub tint_avatars: bool,
    /// Radius of the joint spheres, as a fraction of the skeleton's height.
    pub joint_radius: f32,
    /// What the colours follow: the segment (default) or its kind.
    pub color_by: ColorBy,
    /// Live segmentation works on blocks of this many analysis frames (1 to 16, default 4):
    /// each skeleton's window of frames is read once per block, so a crowd moves a quarter
    /// of the memory, and skeletons take their turns on different frames. Boundaries are the
    /// same, reported up to `live_block - 1` analysis frames later. Read when a live
    /// segmentation starts.
    pub live_block: usize,
    /// How live windows keep their feature frames: `Store::F64` (default) or `Store::F32`
    /// (half the memory per skeleton and per frame moved; the README gives its measured
    /// effect on boundaries). Read when a live segmentation starts.
    pub live_store: Store,
}

impl Default for MocapSegSettings {
    fn default() -> Self {
        MocapSegSettings {
            draw_skeletons: true,
            tint_avatars: true,
            joint_radius: 0.012,
            color_by: ColorBy::Segment,
            live_block: 4,
            live_store: Store::F64,
        }
    }
}
