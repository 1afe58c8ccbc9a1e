//! Where a live stream's novelty goes: each kernel's smoothed values to its level's peak
//! picker, through the level's octave mix for an automatic window ([`OctaveMix`]), or, with
//! the paper's rule, the kernel's own boundaries as they are.
//!
//! Provisional boundaries of an automatic level come early: the average needs its widest
//! width, whose novelty is the latest, so the level's narrowest width (whose value arrives
//! first) announces a peak as soon as it has one, and the average's peak rule then confirms
//! the announcement nearest its boundary within half the minimum segment (at the average's own
//! frame, the file's) or withdraws it once every frame it could match is decided.

use super::AnalysisOptions;
use super::PeakRule;
use super::granularity::{auto_peaks, octave_kernels};
use super::mix::OctaveMix;
use super::{Boundary, BoundaryState};
use crate::method::peaks::{Peak, PeakEvent, PeakPicker};
use crate::segment::{ParamError, SegmentParams, Step, Width};
use std::collections::VecDeque;

/// The early announcer of an automatic level.
#[derive(Clone, Debug)]
struct Early {
    /// Picks on the narrowest width's curve (only its provisional peaks are used).
    picker: PeakPicker,
    /// The narrowest width's place in the level's mix.
    width: usize,
    /// Announced and not yet confirmed or withdrawn, oldest first.
    announced: Vec<Peak>,
    /// How far (frames) a confirmed boundary looks for its announcement.
    reach: usize,
}

/// The last smoothed values of a level of the paper's rule: the boundary's frame, half a
/// window before it and the step after it, so its strength is measured as the rule decides.
#[derive(Clone, Debug)]
struct Recent {
    n_nov: usize,
    values: VecDeque<f64>,
}

impl Recent {
    fn new(n_nov: usize) -> Self {
        Recent { n_nov, values: VecDeque::with_capacity(Self::len(n_nov)) }
    }

    fn len(n_nov: usize) -> usize {
        super::paper_horizon(n_nov) + 2
    }

    fn push(&mut self, v: f64) {
        if self.values.len() == Self::len(self.n_nov) {
            self.values.pop_front();
        }
        self.values.push_back(v);
    }

    /// The strength of a boundary at `frame`, the newest value being frame `newest`'s.
    fn strength(&self, frame: usize, novelty: f64, newest: usize) -> f64 {
        let first = newest + 1 - self.values.len();
        let value_at = |i: usize| i.checked_sub(first).and_then(|j| self.values.get(j).copied());
        super::paper_strength(novelty, frame, self.n_nov, value_at)
    }
}

/// The routes of every kernel's steps (see the module's doc).
#[derive(Debug)]
pub(super) struct Router {
    /// Per kernel: its level and its width in the level's mix.
    slots: Vec<(usize, usize)>,
    /// Per level: the mix of an automatic level.
    mixes: Vec<Option<OctaveMix>>,
    /// Per level: its peak picker (`None`: the paper's rule).
    pub(super) pickers: Vec<Option<PeakPicker>>,
    /// Per level: the early announcer of an automatic level.
    early: Vec<Option<Early>>,
    /// Per level: its window, seconds.
    scales: Vec<f64>,
    /// The analysis rate (a boundary's time is its frame over it).
    fps: f64,
    /// Per level of the paper's rule: its last smoothed values (up to the newest step's
    /// frame), enough to measure a boundary's strength when the rule decides.
    recent: Vec<Option<Recent>>,
    /// Whether boundaries are announced provisionally before the peak rule decides.
    pub(super) provisional: bool,
    /// Per level: its newest smoothed novelty value and that value's frame.
    pub(super) latest: Vec<Option<(usize, f64)>>,
}

impl Router {
    /// The kernels of `params`' levels (an automatic level of `opts`: its octave) and their
    /// routes.
    pub(super) fn new(
        opts: &AnalysisOptions,
        params: &[SegmentParams],
    ) -> Result<(Vec<SegmentParams>, Router), ParamError> {
        let mut kernels = Vec::new();
        let scales = params.iter().map(|p| p.n_nov as f64 / opts.fps).collect();
        let mut r = Router {
            slots: Vec::new(),
            mixes: Vec::new(),
            pickers: Vec::new(),
            early: Vec::new(),
            scales,
            fps: opts.fps,
            recent: Vec::new(),
            provisional: false,
            latest: vec![None; params.len()],
        };
        for (level, p) in params.iter().enumerate() {
            let auto = opts.levels.get(level).filter(|l| matches!(l.window, Width::Auto(_)));
            let (own, picker) = match auto {
                Some(template) => {
                    let widths = octave_kernels(p, template, usize::MAX, opts.fps)?;
                    let widths = if widths.is_empty() { vec![*p] } else { widths };
                    let widest = widths.iter().map(|k| k.n_nov).max().unwrap_or(p.n_nov);
                    let peaks = auto_peaks(opts.peaks.as_ref(), p, widest, opts.fps)?;
                    let (width, narrowest) =
                        widths.iter().enumerate().min_by_key(|(_, k)| k.n_nov).map(|(i, k)| (i, *k)).unwrap_or((0, *p));
                    let early = match opts.peaks.as_ref() {
                        Some(_) if widths.len() > 1 => Some(Early {
                            picker: PeakPicker::new(auto_peaks(
                                opts.peaks.as_ref(),
                                &narrowest,
                                narrowest.n_nov,
                                opts.fps,
                            )?),
                            width,
                            announced: Vec::new(),
                            reach: peaks.gap / 2,
                        }),
                        _ => None,
                    };
                    r.mixes.push(Some(OctaveMix::new(widths.len())));
                    r.early.push(early);
                    (widths, Some(PeakPicker::new(peaks)))
                }
                None => {
                    r.mixes.push(None);
                    r.early.push(None);
                    (vec![*p], picker_for(opts.peaks.as_ref(), p, opts.fps)?)
                }
            };
            r.slots.extend((0..own.len()).map(|w| (level, w)));
            // the boundary's frame, half a window before it, and the step after it
            r.recent.push(picker.is_none().then(|| Recent::new(p.n_nov)));
            r.pickers.push(picker);
            kernels.extend(own);
        }
        r.reserve(&kernels, 1);
        Ok((kernels, r))
    }

    /// Room in the mixes for the delays between their widths and a block of `block` frames,
    /// and for the announcements.
    pub(super) fn reserve(&mut self, kernels: &[SegmentParams], block: usize) {
        for (level, mix) in self.mixes.iter_mut().enumerate() {
            if let Some(mix) = mix {
                let lags = || self.slots.iter().zip(kernels).filter(|(s, _)| s.0 == level).map(|(_, k)| k.lag());
                let spread = lags().max().unwrap_or(0) - lags().min().unwrap_or(0);
                mix.reserve(spread + block + 2);
                if let Some(e) = &mut self.early[level] {
                    // at most one local maximum every other frame between announcement and decision
                    e.announced.reserve(spread + block + e.picker.lag() + e.reach + 4);
                }
            }
        }
    }

    /// The kernels of `level`.
    pub(super) fn kernels_of(&self, level: usize) -> impl Iterator<Item = usize> + '_ {
        self.slots.iter().enumerate().filter(move |(_, s)| s.0 == level).map(|(k, _)| k)
    }

    pub(super) fn heap_bytes(&self) -> usize {
        self.slots.capacity() * size_of::<(usize, usize)>()
            + self.mixes.iter().flatten().map(OctaveMix::heap_bytes).sum::<usize>()
            + self.mixes.capacity() * size_of::<Option<OctaveMix>>()
            + self.pickers.iter().flatten().map(PeakPicker::heap_bytes).sum::<usize>()
            + self.pickers.capacity() * size_of::<Option<PeakPicker>>()
            + self
                .early
                .iter()
                .flatten()
                .map(|e| e.picker.heap_bytes() + e.announced.capacity() * size_of::<Peak>())
                .sum::<usize>()
            + self.early.capacity() * size_of::<Option<Early>>()
            + self.recent.iter().flatten().map(|r| 8 * r.values.capacity()).sum::<usize>()
            + self.recent.capacity() * size_of::<Option<Recent>>()
    }

    pub(super) fn reset(&mut self) {
        self.mixes.iter_mut().flatten().for_each(OctaveMix::reset);
        self.pickers.iter_mut().flatten().for_each(PeakPicker::reset);
        self.recent.iter_mut().flatten().for_each(|r| r.values.clear());
        self.latest.iter_mut().for_each(|l| *l = None);
        for e in self.early.iter_mut().flatten() {
            e.picker.reset();
            e.announced.clear();
        }
    }

    /// Routes each kernel's step (values belong to frames from 0 on; earlier steps fill the
    /// window).
    pub(super) fn steps(&mut self, steps: impl Iterator<Item = (usize, Step)>, out: &mut Vec<Boundary>) {
        let provisional = self.provisional;
        for (k, s) in steps {
            let (level, w) = self.slots[k];
            let at = At { level, scale: self.scales[level], fps: self.fps };
            let latest = &mut self.latest[level];
            match (&mut self.mixes[level], &mut self.pickers[level]) {
                (Some(mix), Some(p)) if s.frame >= 0 => {
                    let early = self.early[level].as_mut().filter(|_| provisional);
                    match early {
                        Some(e) => {
                            if w == e.width {
                                announce(e, at, s.smoothed, out);
                            }
                            mix.push(w, s.smoothed, |f, v| {
                                *latest = Some((f, v));
                                settle(p, e, at, v, out)
                            });
                        }
                        None => mix.push(w, s.smoothed, |f, v| {
                            *latest = Some((f, v));
                            pick(p, at, v, provisional, out)
                        }),
                    }
                }
                (None, Some(p)) if s.frame >= 0 => {
                    *latest = Some((s.frame as usize, s.smoothed));
                    pick(p, at, s.smoothed, provisional, out)
                }
                (_, Some(_)) => {}
                (_, None) => {
                    let Some(recent) = self.recent[level].as_mut().filter(|_| s.frame >= 0) else { continue };
                    *latest = Some((s.frame as usize, s.smoothed));
                    recent.push(s.smoothed);
                    if let Some(b) = s.boundary {
                        let strength = recent.strength(b.frame, b.novelty, s.frame as usize);
                        out.push(at.boundary(b.frame, b.novelty, strength, BoundaryState::Confirmed));
                    }
                }
            }
        }
    }

    /// The pickers' last decisions at the end of a stream.
    pub(super) fn finish(&mut self, out: &mut Vec<Boundary>) {
        for (level, picker) in self.pickers.iter_mut().enumerate() {
            let Some(picker) = picker else { continue };
            let at = At { level, scale: self.scales[level], fps: self.fps };
            match self.early[level].as_mut().filter(|_| self.provisional) {
                Some(e) => {
                    for k in picker.finish() {
                        confirm(e, at, k, out);
                    }
                    for p in e.announced.drain(..) {
                        out.push(from_event(at, PeakEvent::Withdrawn(p)));
                    }
                }
                None if self.provisional => picker.finish_events(|e| out.push(from_event(at, e))),
                None => out.extend(picker.finish().into_iter().map(|k| from_event(at, PeakEvent::Confirmed(k)))),
            }
        }
    }
}

/// The picker of a level of kernel `p` under `rule` (`None`: the paper's rule, no picker).
fn picker_for(rule: Option<&PeakRule>, p: &SegmentParams, fps: f64) -> Result<Option<PeakPicker>, ParamError> {
    rule.map(|r| Ok(PeakPicker::new(r.resolve(p.n_nov, fps)?))).transpose()
}

/// Hands one curve value to the picker of level `at` (index, scale); with `provisional`, its
/// provisional and withdrawn peaks too.
fn pick(p: &mut PeakPicker, at: At, v: f64, provisional: bool, out: &mut Vec<Boundary>) {
    if provisional {
        p.push_events(v, |e| {
            let b = from_event(at, e);
            if b.frame > 0 {
                out.push(b);
            }
        });
    } else if let Some(k) = p.push(v)
        && k.index > 0
    {
        out.push(from_event(at, PeakEvent::Confirmed(k)));
    }
}

/// The narrowest width's next value: a provisional boundary as soon as it peaks.
fn announce(e: &mut Early, at: At, v: f64, out: &mut Vec<Boundary>) {
    let Early { picker, announced, .. } = e;
    picker.push_events(v, |ev| {
        if let PeakEvent::Provisional(k) = ev
            && k.index > 0
        {
            announced.push(k);
            out.push(from_event(at, ev));
        }
    });
}

/// The average's next value: its peak rule's decision confirms an announcement (or is a
/// boundary that was not announced), and the announcements no later boundary can match
/// are withdrawn.
fn settle(p: &mut PeakPicker, e: &mut Early, at: At, v: f64, out: &mut Vec<Boundary>) {
    if let Some(k) = p.push(v)
        && k.index > 0
    {
        confirm(e, at, k, out);
    }
    // the picker has now decided every frame up to `seen - 1 - lag`
    let decided = p.seen().checked_sub(1 + p.lag());
    if let Some(d) = decided {
        let reach = e.reach;
        e.announced.retain(|a| {
            let open = a.index + reach > d;
            if !open {
                out.push(from_event(at, PeakEvent::Withdrawn(*a)));
            }
            open
        });
    }
}

/// Confirms boundary `k` of the average, settling the announcement nearest it within reach.
fn confirm(e: &mut Early, at: At, k: Peak, out: &mut Vec<Boundary>) {
    let near = e
        .announced
        .iter()
        .enumerate()
        .filter(|(_, a)| a.index.abs_diff(k.index) <= e.reach)
        .min_by_key(|(_, a)| a.index.abs_diff(k.index))
        .map(|(i, _)| i);
    if let Some(i) = near {
        e.announced.remove(i);
    }
    out.push(from_event(at, PeakEvent::Confirmed(k)));
}

/// Where a level's live boundaries are found: its index, its scale (window, seconds) and the
/// analysis rate.
#[derive(Clone, Copy, Debug)]
struct At {
    level: usize,
    scale: f64,
    fps: f64,
}

impl At {
    /// A live boundary of this level. A stream has no source frames: its `source_frame` is
    /// the analysis frame; it is found at the level's own scale only.
    fn boundary(self, frame: usize, novelty: f64, strength: f64, state: BoundaryState) -> Boundary {
        Boundary {
            level: self.level,
            frame,
            time: frame as f64 / self.fps,
            source_frame: frame,
            novelty,
            strength,
            scale: self.scale,
            scale_strength: strength,
            state,
        }
    }
}

/// A picker's event as a live boundary of level `at`.
fn from_event(at: At, e: PeakEvent) -> Boundary {
    let (k, state) = match e {
        PeakEvent::Provisional(k) => (k, BoundaryState::Provisional),
        PeakEvent::Confirmed(k) => (k, BoundaryState::Confirmed),
        PeakEvent::Withdrawn(k) => (k, BoundaryState::Withdrawn),
    };
    at.boundary(k.index, k.value, k.strength, state)
}
