//! The whole pipeline as a stream: position frames at the analysis rate in, boundaries out
//! as soon as they are confirmed. Feature frames (world differences or the body-centric
//! groups), the online segmenter at every level (an automatic level: the octave of widths and
//! their running average, [`OctaveMix`](super::mix::OctaveMix)), and the peak selection, each streaming, so a live
//! stream gives exactly what [`analyze`](super::analyze) gives for the same frames in online
//! mode (the flush included after `finish`).

use super::route::Router;
use super::{AnalysisOptions, Boundary, BoundaryState};
use crate::method::body::{BodyFeatures, BodyRig, FeatureKind, tallest_axis};
use crate::method::peaks::PeakPicker;
use crate::segment::{Derivative, MultiSegmenter, ParamError, SegmentOptions, SegmentParams, Step, Store, Width};

/// Central window used live for an automatic window, seconds: a file's, which is shorter only
/// for a clip shorter than twice it (a stream's length is not known).
pub const LIVE_AUTO_WINDOW_SECONDS: f64 = super::granularity::CENTRE_SECONDS;

/// The levels of `opts` resolved for a live stream: an automatic window's central window is
/// [`LIVE_AUTO_WINDOW_SECONDS`] times its factor.
pub fn live_params(opts: &AnalysisOptions) -> Result<Vec<SegmentParams>, ParamError> {
    if opts.levels.is_empty() {
        return Err(ParamError::unusable("at least one level is needed"));
    }
    opts.levels
        .iter()
        .map(|l| match l.window {
            Width::Auto(f) => {
                SegmentOptions { window: Width::Seconds(LIVE_AUTO_WINDOW_SECONDS * f), ..l.clone() }.resolve(opts.fps)
            }
            _ => l.resolve(opts.fps),
        })
        .collect()
}

/// Samples at the analysis rate from frames at arbitrary times: linear interpolation at
/// `start + k / fps` between the two samples around each tick.
#[derive(Clone, Debug)]
pub struct Resampler {
    fps: f64,
    prev: Vec<f64>,
    tick: Vec<f64>,
    prev_time: f64,
    start: f64,
    next: u64,
    started: bool,
}

impl Resampler {
    /// A resampler to `fps` for frames of `dim` values.
    pub fn new(fps: f64, dim: usize) -> Self {
        Resampler {
            fps,
            prev: vec![0.0; dim],
            tick: vec![0.0; dim],
            prev_time: 0.0,
            start: 0.0,
            next: 0,
            started: false,
        }
    }

    /// Starts again at the next frame (whose time becomes tick 0).
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// Ticks emitted since the stream's first frame.
    pub fn ticks(&self) -> u64 {
        self.next
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        8 * (self.prev.capacity() + self.tick.capacity())
    }

    /// Time of tick 0 (the first frame's time).
    pub fn start(&self) -> f64 {
        self.start
    }

    /// Time of the last frame taken, `None` before the first one (or after a reset).
    pub fn last_time(&self) -> Option<f64> {
        self.started.then_some(self.prev_time)
    }

    /// Takes a frame at time `t` (after the previous one) and hands every analysis tick up
    /// to `t` to `emit`. A frame more than [`MAX_BRIDGE_SECONDS`] after the previous one
    /// (or a time that is not finite) starts afresh at it, since nothing can be
    /// interpolated across such a jump (and the ticks counted from a time that large would
    /// never advance it).
    pub fn push(&mut self, t: f64, frame: &[f64], mut emit: impl FnMut(&[f64])) {
        let dt = 1.0 / self.fps;
        let eps = 1e-3 * dt;
        let fresh = !self.started || !(t - self.prev_time <= MAX_BRIDGE_SECONDS) || !t.is_finite();
        if fresh {
            self.started = true;
            self.next = 0;
            self.start = t;
            self.prev_time = t;
            self.prev.copy_from_slice(frame);
        }
        // tick offsets from the start, so a large start time cannot stall them
        let until = t - self.start + eps;
        loop {
            let offset = self.next as f64 * dt;
            if !(offset <= until) {
                break;
            }
            let tick_t = self.start + offset;
            let span = t - self.prev_time;
            let w = if span > eps { ((tick_t - self.prev_time) / span).clamp(0.0, 1.0) } else { 1.0 };
            for ((o, a), b) in self.tick.iter_mut().zip(&self.prev).zip(frame) {
                *o = a + w * (b - a);
            }
            emit(&self.tick);
            self.next += 1;
        }
        self.prev.copy_from_slice(frame);
        self.prev_time = t;
    }
}

/// Longest gap between two frames that [`Resampler::push`] interpolates across (seconds).
pub const MAX_BRIDGE_SECONDS: f64 = 3600.0;

/// The segment number live boundary `b` starts, counting the confirmed boundaries of each
/// level in `found` (a provisional or withdrawn one gets one more than the confirmed ones so
/// far, and is not counted).
pub fn segment_number(found: &mut [usize], b: &Boundary) -> usize {
    let index = found[b.level] + 1;
    if b.state == BoundaryState::Confirmed {
        found[b.level] = index;
    }
    index
}

#[derive(Debug)]
enum Stage {
    World(Derivative),
    Body(Option<BodyFeatures>),
}

/// Streaming segmentation of position frames (`3 * points` values each, at the analysis
/// rate). No allocation per frame once the first frame has been seen.
#[derive(Debug)]
pub struct LiveAnalyzer {
    opts: AnalysisOptions,
    params: Vec<SegmentParams>,
    points: usize,
    parents: Option<Vec<Option<usize>>>,
    stage: Stage,
    /// The kernels every level runs on, in one window.
    kernels: Vec<SegmentParams>,
    seg: MultiSegmenter,
    route: Router,
    out: Vec<Boundary>,
    frames: usize,
    /// Values per feature frame.
    dim: usize,
    /// Feature frames segmented together ([`set_block`](Self::set_block); 1: each at once).
    block: usize,
    /// Frames of the first block of a stream short of `block` (staggers many streams).
    phase: usize,
    /// Feature frames waiting for their block, and whether one was segmented this stream.
    pending: Vec<f64>,
    started_block: bool,
}

/// The feature stage at the start of a stream (body features wait for the first frame,
/// which places the rig).
fn fresh_stage(opts: &AnalysisOptions, points: usize) -> Result<Stage, ParamError> {
    Ok(match opts.features {
        FeatureKind::World => Stage::World(Derivative::new(opts.derivative, 3 * points)?),
        FeatureKind::Body => Stage::Body(None),
    })
}

impl LiveAnalyzer {
    /// A stream of `points` points with the analysis settings `opts` (fps, features, body
    /// weights, peak rule) at the already resolved `params` (one per level; where the level
    /// of `opts` has an automatic window, its central window: the level runs the octave
    /// around it); `parents` gives a skeleton's hierarchy (for the body frame), `None` a
    /// marker set.
    pub fn new(
        opts: &AnalysisOptions,
        params: &[SegmentParams],
        points: usize,
        parents: Option<Vec<Option<usize>>>,
    ) -> Result<Self, ParamError> {
        if points == 0 {
            return Err(ParamError::unusable("no points selected: feature frames would be empty"));
        }
        let dim = match opts.features {
            FeatureKind::World => 3 * points,
            FeatureKind::Body => {
                // the weights and window are checked now, not at the first frame
                BodyFeatures::new(BodyRig::markers(points, 1), opts.body, opts.fps)?;
                BodyFeatures::dim_for(points)
            }
        };
        let (kernels, route) = Router::new(opts, params)?;
        Ok(LiveAnalyzer {
            stage: fresh_stage(opts, points)?,
            seg: MultiSegmenter::new(&kernels, dim)?,
            kernels,
            route,
            opts: opts.clone(),
            params: params.to_vec(),
            points,
            parents,
            out: Vec::with_capacity(4 * params.len().max(1)),
            frames: 0,
            dim,
            block: 1,
            phase: 0,
            pending: Vec::new(),
            started_block: false,
        })
    }

    /// Segments feature frames in blocks of `block` (at most 16): the window of stored frames is read
    /// once per block instead of once per frame, so a crowd of streams moves a fraction of
    /// the memory, at the price of boundaries reported up to `block - 1` frames later (the
    /// same boundaries). The first block of each stream is `phase % block` frames short, so
    /// streams given different phases do their work on different frames. Allocates the
    /// buffers now.
    pub fn set_block(&mut self, block: usize, phase: usize) {
        self.block = block.clamp(1, crate::segment::MAX_MANY);
        self.phase = phase % self.block;
        self.pending = Vec::with_capacity(self.block * self.dim);
        self.seg.reserve_block(self.block);
        self.route.reserve(&self.kernels, self.block);
    }

    /// Also reports each boundary as soon as the novelty has peaked (state
    /// [`Provisional`](BoundaryState::Provisional), its strength so far), then confirms or
    /// withdraws it when the peak rule decides, `max(gap + 1, horizon)` frames after the
    /// peak. An automatic level announces from its narrowest width, which comes first, and
    /// its average confirms the announcement nearest its own boundary (within half the
    /// minimum segment; the confirmed line has the average's frame). The confirmed boundaries
    /// are the same either way. Without a peak rule it changes nothing (the paper's rule
    /// decides at the peak already).
    pub fn set_provisional(&mut self, on: bool) {
        self.route.provisional = on;
    }

    /// Keeps the window's feature frames in `store` (`Store::F32`: half a stream's memory;
    /// see the README for its effect on boundaries). Starts the window afresh: call it before
    /// the first frame.
    pub fn set_store(&mut self, store: Store) {
        if let Ok(mut seg) = MultiSegmenter::with_store(&self.kernels, self.dim, store) {
            seg.reserve_block(self.block);
            self.seg = seg;
        }
    }

    /// Segments the pending block's frames.
    fn flush_block(&mut self) {
        if self.pending.is_empty() {
            return;
        }
        let steps = self.seg.push_block(&self.pending);
        for row in steps.chunks_exact(self.kernels.len()) {
            self.route.steps(row.iter().copied().enumerate(), &mut self.out);
        }
        self.pending.clear();
        self.started_block = true;
    }

    /// The levels' parameters.
    pub fn params(&self) -> &[SegmentParams] {
        &self.params
    }

    /// Level `level`'s newest smoothed novelty value and the frame it belongs to (an
    /// automatic level: its octave's average; `None` before the first value).
    pub fn novelty(&self, level: usize) -> Option<(usize, f64)> {
        self.route.latest.get(level).copied().flatten()
    }

    /// Frames pushed since the stream started.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Heap bytes this stream holds: the window of feature frames, the partial sums, the
    /// feature and peak buffers (not counted: the kernels, shared by every stream of the same
    /// widths, and the new frames' distances, one buffer per thread).
    pub fn heap_bytes(&self) -> usize {
        let stage = match &self.stage {
            Stage::World(d) => d.heap_bytes(),
            Stage::Body(b) => b.as_ref().map_or(0, BodyFeatures::heap_bytes),
        };
        stage
            + self.seg.heap_bytes()
            + self.route.heap_bytes()
            + self.out.capacity() * size_of::<Boundary>()
            + (self.params.capacity() + self.kernels.capacity()) * size_of::<SegmentParams>()
            + self.parents.as_ref().map_or(0, |p| p.capacity() * size_of::<Option<usize>>())
            + 8 * self.pending.capacity()
    }

    /// Frames between a frame going in and the earliest step that can confirm a boundary
    /// at it, per level (the features' window, half the kernel and filter, of the widest
    /// kernel of an octave, the peak test).
    pub fn latency(&self, level: usize) -> usize {
        let features = match self.opts.features {
            FeatureKind::World => 0,
            FeatureKind::Body => (self.opts.body.window * self.opts.fps / 2.0).round() as usize,
        };
        let kernel = self.route.kernels_of(level).map(|k| self.kernels[k].lag()).max().unwrap_or(0);
        let picker = self.route.pickers[level].as_ref().map_or(1, PeakPicker::lag);
        features + kernel + picker + self.block - 1
    }

    /// Starts a new stream.
    pub fn reset(&mut self) {
        self.seg.reset();
        self.stage = fresh_stage(&self.opts, self.points).expect("the same settings were accepted by new");
        self.route.reset();
        self.out.clear();
        self.frames = 0;
        self.pending.clear();
        self.started_block = false;
    }

    /// Takes the next position frame; returns the boundaries it confirms.
    pub fn push(&mut self, frame: &[f64]) -> &[Boundary] {
        assert_eq!(frame.len(), 3 * self.points, "position frame length");
        self.out.clear();
        self.frames += 1;
        if let Stage::Body(None) = self.stage {
            let rig = match &self.parents {
                Some(p) if p.iter().any(|x| x.is_some()) => BodyRig::skeleton(p, frame),
                _ => BodyRig::markers(self.points, tallest_axis(frame, self.points)),
            };
            match BodyFeatures::new(rig, self.opts.body, self.opts.fps) {
                Ok(b) => self.stage = Stage::Body(Some(b)),
                Err(_) => unreachable!("the body settings were accepted by new"),
            }
        }
        let feature = match &mut self.stage {
            Stage::World(d) => Some(d.push(frame)),
            Stage::Body(Some(b)) => b.push(frame),
            Stage::Body(None) => None,
        };
        if let Some(f) = feature {
            if self.block == 1 {
                let steps = self.seg.push(f);
                self.route.steps(steps.iter().copied().enumerate(), &mut self.out);
            } else {
                self.pending.extend_from_slice(f);
                let want = if self.started_block { self.block } else { self.block - self.phase };
                if self.pending.len() >= want * self.dim {
                    self.flush_block();
                }
            }
        }
        &self.out
    }

    /// Ends the stream: the feature frames still owed, the segmenter's flush and the last
    /// peak decisions; returns their boundaries and starts a new stream.
    pub fn finish(&mut self) -> Vec<Boundary> {
        self.out.clear();
        self.flush_block();
        // (drained, not taken: the buffer keeps its capacity for the next stream)
        let mut out: Vec<Boundary> = self.out.drain(..).collect();
        if let Stage::Body(Some(b)) = &mut self.stage {
            let rest = b.finish();
            for f in rest.chunks_exact(self.dim) {
                let steps = self.seg.push(f);
                self.route.steps(steps.iter().copied().enumerate(), &mut out);
            }
        }
        let frames = self.frames;
        let mut flushed: Vec<(usize, Step)> = Vec::new();
        // values past the clip's end are not part of its curve
        self.seg.finish_steps(|i, s| {
            if s.frame < frames as i64 {
                flushed.push((i, s));
            }
        });
        self.route.steps(flushed.into_iter(), &mut out);
        self.route.finish(&mut out);
        out.retain(|b| b.frame > 0 && b.frame < frames);
        self.reset();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resampling_120_to_30_takes_every_fourth_frame_and_huge_times_end() {
        let mut r = Resampler::new(30.0, 1);
        let mut got = Vec::new();
        for i in 0..13 {
            r.push(5.0 + i as f64 / 120.0, &[i as f64], |v| got.push(v[0]));
        }
        assert_eq!(got, [0.0, 4.0, 8.0, 12.0]);
        // half-way between two frames: their mean
        let mut r = Resampler::new(30.0, 1);
        let mut got = Vec::new();
        for (t, v) in [(0.0, 0.0), (0.02, 2.0), (0.04, 4.0)] {
            r.push(t, &[v], |x| got.push(x[0]));
        }
        assert!((got[1] - 1.0 / 30.0 / 0.02 * 2.0).abs() < 1e-9, "{got:?}");
        // times where 1/30 s is below the float step, and a jump past the bridge: no hang
        let mut r = Resampler::new(30.0, 1);
        let mut n = 0;
        for t in [1e308, 1e308, -1e308, 1e300, 1e300 + 1e290] {
            r.push(t, &[1.0], |_| n += 1);
        }
        assert_eq!(n, 3, "a tick at each fresh start (3), none backwards or at an equal time");
    }
}
