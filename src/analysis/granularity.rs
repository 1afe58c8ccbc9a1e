//! Automatic granularity: one octave of windows instead of one chosen window.
//!
//! The novelty kernel's width decides what counts as one segment. A take of 3-second
//! exercises wants a window near 6 s, a take of 10-second activities one near 12 s, and no
//! single width serves both; choosing the width per clip from how strong its boundaries
//! look was tried and did not hold on takes it was not tuned on (the README's accuracy
//! section has the comparison). Instead the clip is segmented at the four widths of one
//! octave around a central window `W` (`W * 2^(k/3)`, `k = -1.5, -0.5, 0.5, 1.5`: 6.4, 8,
//! 10.1 and 12.7 s for the default `W` of 9 s), in one pass that shares the distances, and
//! their smoothed novelty curves are averaged frame by frame ([`OctaveMix`]: every kernel has
//! unit volume, ALGORITHM.md section 2, so every width's novelty is a mean distance, in the
//! same units; and a plain average needs no future, so a live stream combines the widths
//! exactly as a file does. Dividing each curve by its mean first scored no better). A change that the narrow windows see and
//! the wide ones blur still stands out in the average, and so does a change that only the
//! wide windows separate from the motion around it. Peaks are then picked once, on the
//! average, at least [`MIN_SEGMENT_FRACTION`] of `W` apart (about half the narrowest
//! window: boundaries closer than that cannot both be seen by it).
//!
//! `W` is at most half the clip ([`MAX_CLIP_FRACTION`]), so every width fits in it; the JSON's
//! note says when the clip made it shorter than asked.
//!
//! Every automatic level is analysed at three scales, fine, medium and coarse
//! ([`SCALE_FACTORS`]), each its own octave, so that each boundary carries how far it persists
//! ([`scales`](super::scales)); the coarse scale runs on frames averaged in fours
//! ([`COARSE_DECIMATION`], `ladder.rs`).

pub use super::ladder::COARSE_DECIMATION;
use super::ladder::{Plan, Run, at_full_rate, plan, run_rates};
use super::mix::OctaveMix;
use super::scales::{Nested, Pick, at_scale, nest};
use crate::method::peaks::PeakOptions;
use crate::segment::{LevelResult, Mode, NoveltyPeak, ParamError, SegmentOptions, SegmentParams, Width};
use serde::Serialize;

/// The central window of the default granularity, seconds.
pub const CENTRE_SECONDS: f64 = 9.0;

/// The widths of the octave around the central window, in thirds of an octave
/// (`W * 2^(k/3)`).
pub const LADDER_THIRDS: [f64; 4] = [-1.5, -0.5, 0.5, 1.5];

/// The central window is at most this fraction of the clip.
pub const MAX_CLIP_FRACTION: f64 = 0.5;

/// The minimum segment length (the peaks' gap), as a fraction of the central window, unless
/// the peak rule sets one.
pub const MIN_SEGMENT_FRACTION: f64 = 1.0 / 3.0;

/// Granularity presets relative to the central window.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Granularity {
    /// Twice the central window: whole activities.
    Coarse,
    /// The central window.
    Medium,
    /// Half the central window: single movements.
    Fine,
}

impl Granularity {
    /// The factor applied to the central window.
    pub fn factor(self) -> f64 {
        match self {
            Granularity::Coarse => 2.0,
            Granularity::Medium => 1.0,
            Granularity::Fine => 0.5,
        }
    }

    /// An automatic window at this granularity.
    pub fn width(self) -> Width {
        Width::Auto(self.factor())
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            Granularity::Coarse => "coarse",
            Granularity::Medium => "medium",
            Granularity::Fine => "fine",
        }
    }
}

/// One width of the octave, as used.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Candidate {
    /// Window, seconds (after the kernel's parity rule).
    pub window: f64,
    /// The mean of its smoothed novelty over the clip.
    pub mean_novelty: f64,
}

/// How an automatic level was analysed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowChoice {
    /// The central window, seconds: the level's `window_seconds`.
    pub chosen: f64,
    /// The widths whose curves were averaged.
    pub candidates: Vec<Candidate>,
    /// The central windows of the scales the boundaries were joined over, fine to coarse
    /// (seconds): a boundary's `scale` is one of them.
    pub scales: Vec<f64>,
    /// Why the octave is not the full one (a short clip), if it is not.
    pub note: Option<String>,
}

/// How high a boundary of scale `seconds` is drawn, 0..1 of the plot's height: the rank of
/// its scale among the scales of `choice` (the coarsest at the top), or the full height when
/// there is one scale (or none: a fixed window).
pub fn scale_height(choice: Option<&WindowChoice>, seconds: f64) -> f64 {
    match choice.map(|c| &c.scales) {
        Some(scales) if scales.len() > 1 => {
            // (scales are central windows in whole frames: a little slack for their rounding)
            let rank = scales.iter().filter(|&&s| s <= seconds + 1e-6).count().max(1);
            rank as f64 / scales.len() as f64
        }
        _ => 1.0,
    }
}

/// An automatic level's result: the averaged curve's boundaries, the peak settings used and
/// how the widths were chosen.
pub struct AutoLevel {
    /// Parameters of the central window, the averaged curve and its boundaries.
    pub result: LevelResult,
    /// Each boundary's strength on the averaged curve.
    pub strengths: Vec<f64>,
    /// Each boundary's scale (the central window of the coarsest scale it reaches, seconds)
    /// and its strength there.
    pub scales: Vec<(f64, f64)>,
    /// The peak settings the boundaries were picked with.
    pub peaks: PeakOptions,
    /// The widths used.
    pub choice: WindowChoice,
    /// Every boundary at every scale, fine to coarse joined, with the central window of its
    /// scale (seconds).
    pub nested: Vec<(Nested, f64)>,
}

/// The central window and the octave's widths (seconds) for a clip of `frames` analysis
/// frames at `fps`, at granularity `factor`. With the centre at most half the clip every
/// width fits (the widest is `0.71` of the clip); a width under 4 frames is left out, so a
/// clip of a few frames gets an empty list.
pub fn octave(factor: f64, frames: usize, fps: f64) -> (f64, Vec<f64>) {
    let duration = frames as f64 / fps;
    let centre = (CENTRE_SECONDS * factor).min(MAX_CLIP_FRACTION * duration);
    (centre, widths_around(centre, frames, fps))
}

/// The octave's widths (seconds) around `centre` whose kernels fit `frames` frames at `fps`.
fn widths_around(centre: f64, frames: usize, fps: f64) -> Vec<f64> {
    LADDER_THIRDS
        .iter()
        .map(|k| centre * 2f64.powf(k / 3.0))
        .filter(|w| {
            // the kernel's width rule (ALGORITHM.md section 2): rounded, an odd width made even
            let n = (w * fps).round() as usize;
            (4..=frames).contains(&(n + n % 2))
        })
        .collect()
}

/// The kernels of the octave around `centre` (a resolved central window), with the other
/// settings of `template`; a live stream has no end, so `frames` is `usize::MAX` there.
pub fn octave_kernels(
    centre: &SegmentParams,
    template: &SegmentOptions,
    frames: usize,
    fps: f64,
) -> Result<Vec<SegmentParams>, ParamError> {
    widths_around(centre.n_nov as f64 / fps, frames, fps)
        .into_iter()
        .map(|w| SegmentOptions { window: Width::Seconds(w), ..template.clone() }.resolve(fps))
        .collect()
}

/// The peak settings of an automatic level whose central kernel is `centre` and whose
/// widest is `widest` frames: `rule` with its minimum segment, when unset,
/// [`MIN_SEGMENT_FRACTION`] of the centre; without a rule every local maximum of the average
/// (which has no units a theta could be given in). The running mean starts past the widest.
pub fn auto_peaks(
    rule: Option<&super::PeakRule>,
    centre: &SegmentParams,
    widest: usize,
    fps: f64,
) -> Result<PeakOptions, ParamError> {
    let peaks = match rule {
        Some(rule) => {
            let min_length = rule.min_length.unwrap_or(MIN_SEGMENT_FRACTION * centre.n_nov as f64 / fps);
            super::PeakRule { min_length: Some(min_length), ..*rule }.resolve(centre.n_nov, fps)?
        }
        None => PeakOptions { gap: 1, horizon: centre.n_nov / 2, min_prominence: 0.0, min_strength: 0.0, warm: 0 },
    };
    Ok(PeakOptions { warm: widest.max(centre.n_nov), ..peaks })
}

/// The granularity factors of the scales every automatic level is analysed at (fine,
/// medium, coarse: [`Granularity`]), so that its boundaries carry their scale
/// ([`scales`](super::scales)) and the presets select from one analysis.
pub const SCALE_FACTORS: [f64; 3] = [0.5, 1.0, 2.0];

/// Segments feature frames (`frames * dim`) at `fps` with an automatic window at granularity
/// `factor`. Every scale of [`SCALE_FACTORS`] (and `factor`, if it is not one) is analysed,
/// the scales of one rate in one pass sharing the distances ([`COARSE_DECIMATION`]): each its octave's curves averaged ([`OctaveMix`]),
/// peaks picked with `rule` or every local maximum of the average without one
/// ([`auto_peaks`]); the scales' boundaries are joined ([`nest`]) and
/// the level keeps those at `factor`'s scale or coarser. The other settings of each width
/// come from `template`.
pub fn analyze_auto(
    features: &[f64],
    dim: usize,
    fps: f64,
    factor: f64,
    template: &SegmentOptions,
    rule: Option<&super::PeakRule>,
    mode: Mode,
) -> Result<AutoLevel, ParamError> {
    if !(factor.is_finite() && factor > 0.0 && factor <= 100.0) {
        return Err(ParamError::range("the granularity factor", "between 0 and 100", factor));
    }
    let frames = features.len() / dim.max(1);
    let mut factors: Vec<f64> = SCALE_FACTORS.to_vec();
    if !factors.contains(&factor) {
        factors.push(factor);
        factors.sort_by(f64::total_cmp);
    }
    // scales that a short clip makes equal are one
    let mut plans: Vec<Plan> = Vec::with_capacity(factors.len());
    for f in factors {
        let p = plan(f, frames, fps, template)?;
        match plans.last_mut() {
            Some(last) if last.report.n_nov == p.report.n_nov => {
                last.factors.push(f);
                if f == factor {
                    last.note = p.note;
                }
            }
            _ => plans.push(p),
        }
    }
    let runs = run_rates(&plans, features, dim, mode)?;
    // the curves' length at the analysis rate (the online mode's run past the clip's end)
    let len =
        runs.iter().filter(|r| r.rate == 1).flat_map(|r| &r.results).map(|r| r.curve.len()).max().unwrap_or(frames);
    // per scale: its curve (at the analysis rate), peak settings and widths' means, and its
    // boundaries
    let mut scales = Vec::with_capacity(plans.len());
    let mut picks: Vec<Vec<Pick>> = Vec::with_capacity(plans.len());
    for p in &plans {
        let Run { kernels, results, .. } = runs.iter().find(|r| r.rate == p.rate).expect("every rate ran");
        let mine: Vec<&LevelResult> = p
            .kernels
            .iter()
            .map(|k| &results[kernels.iter().position(|x| x == k).expect("every kernel ran")])
            .collect();
        let own_len = if p.rate == 1 { len } else { mine.iter().map(|r| r.curve.len()).max().unwrap_or(0) };
        let mut mix = OctaveMix::new(mine.len());
        let mut curve = vec![None; own_len];
        for t in 0..own_len {
            for (w, r) in mine.iter().enumerate() {
                let v = r.curve.get(t).copied().flatten().unwrap_or(f64::NAN);
                mix.push(w, v, |i, a| curve[i] = a.is_finite().then_some(a));
            }
        }
        let widest = p.kernels.iter().map(|k| k.n_nov).max().unwrap_or(p.centre.n_nov);
        let peaks = auto_peaks(rule, &p.centre, widest, fps / p.rate as f64)?;
        let (boundaries, strengths) = super::pick_boundaries(&curve, peaks, frames.div_ceil(p.rate));
        let mine_picks = boundaries
            .iter()
            .zip(&strengths)
            .map(|(b, &strength)| Pick { frame: b.frame * p.rate, novelty: b.novelty, strength })
            .filter(|b| b.frame < frames)
            .collect();
        // a decimated scale's curve holds each of its values for its frames
        let curve =
            if p.rate == 1 { curve } else { (0..len).map(|t| curve.get(t / p.rate).copied().flatten()).collect() };
        scales.push((curve, at_full_rate(peaks, p.rate), mix.means()));
        picks.push(mine_picks);
    }
    // a coarser scale's boundary looks for its match within half its minimum segment
    let tolerance: Vec<usize> = scales.iter().skip(1).map(|s| s.1.gap / 2).collect();
    let anchor = plans.iter().position(|p| p.factors.contains(&1.0)).unwrap_or(0);
    let nested = nest(&picks, &tolerance, anchor);
    let own = plans.iter().position(|p| p.factors.contains(&factor)).unwrap_or(0);
    let chosen = at_scale(&nested, own);
    let centres: Vec<f64> = plans.iter().map(|p| p.report.n_nov as f64 / fps).collect();
    let plan = &plans[own];
    let (curve, peaks, means) = scales.swap_remove(own);
    Ok(AutoLevel {
        strengths: chosen.iter().map(|n| n.at.strength).collect(),
        scales: chosen.iter().map(|n| (centres[n.scale], n.scale_strength)).collect(),
        result: LevelResult {
            params: plan.report,
            // (a boundary placed by another scale: this scale's novelty there)
            boundaries: chosen
                .iter()
                .map(|n| NoveltyPeak {
                    frame: n.at.frame,
                    novelty: curve.get(n.at.frame).copied().flatten().unwrap_or(n.at.novelty),
                })
                .collect(),
            curve,
        },
        peaks,
        choice: WindowChoice {
            chosen: plan.report.n_nov as f64 / fps,
            candidates: plan
                .kernels
                .iter()
                .zip(means)
                .map(|(p, mean_novelty)| Candidate { window: p.n_nov as f64 * plan.rate as f64 / fps, mean_novelty })
                .collect(),
            scales: centres.clone(),
            note: plan.note.clone(),
        },
        nested: nested.into_iter().map(|n| (n, centres[n.scale])).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_octave_is_centred_and_fits_the_clip() {
        // 60 s at 30 fps: the full octave around 9 s
        let (c, w) = octave(1.0, 1800, 30.0);
        assert_eq!(c, 9.0);
        let want = [9.0 / 2f64.sqrt(), 9.0 * 2f64.powf(-1.0 / 6.0), 9.0 * 2f64.powf(1.0 / 6.0), 9.0 * 2f64.sqrt()];
        assert_eq!(w.len(), 4);
        for (a, b) in w.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{a} {b}");
        }
        // the geometric mean of the widths is the centre
        assert!((w.iter().map(|x| x.ln()).sum::<f64>() / 4.0 - 9f64.ln()).abs() < 1e-12);
        // 14 s: the centre is half the clip, 7 s, and its widest width (9.9 s) still fits
        let (c, w) = octave(1.0, 420, 30.0);
        assert!((c - 7.0).abs() < 1e-12 && w.len() == 4);
        // coarse on 30 s: 18 s wanted, 15 s allowed, and all four widths fit
        let (c, w) = octave(2.0, 900, 30.0);
        assert!((c - 15.0).abs() < 1e-12 && w.len() == 4 && w[3] * 30.0 <= 900.0, "{c} {w:?}");
        // 6 frames: widths of 2.1 to 4.2 frames, rounded up to even 2, 4, 4, 4: the first
        // is left out
        let (_, w) = octave(1.0, 6, 30.0);
        assert_eq!(w.len(), 3, "{w:?}");
        assert!(octave(1.0, 3, 30.0).1.is_empty());
    }

    #[test]
    fn curves_are_averaged_frame_by_frame_whatever_the_arrival_order() {
        // two widths; b has no value at frame 0, so frame 0 is a's alone
        let a = [1.0, 2.0, 3.0, 2.0];
        let b = [f64::NAN, 4.0, 2.0, 6.0];
        let want = [1.0, 3.0, 2.5, 4.0];
        // all of a first, then b; and interleaved: the same frames and values
        for order in [[0, 0, 0, 0, 1, 1, 1, 1], [0, 1, 1, 0, 1, 0, 1, 0]] {
            let mut mix = OctaveMix::new(2);
            let (mut ia, mut ib) = (0, 0);
            let mut got = Vec::new();
            for w in order {
                let v = if w == 0 {
                    ia += 1;
                    a[ia - 1]
                } else {
                    ib += 1;
                    b[ib - 1]
                };
                mix.push(w, v, |i, x| got.push((i, x)));
            }
            assert_eq!(got.iter().map(|g| g.0).collect::<Vec<_>>(), [0, 1, 2, 3]);
            for ((_, g), w) in got.iter().zip(want) {
                assert!((g - w).abs() < 1e-12, "{got:?}");
            }
            assert_eq!(mix.means(), vec![2.0, 4.0]);
        }
        // nothing is emitted before every width has a frame; none with a value: NaN
        let mut mix = OctaveMix::new(2);
        let mut got = Vec::new();
        mix.push(0, f64::NAN, |i, x| got.push((i, x)));
        assert!(got.is_empty());
        mix.push(1, f64::NAN, |i, x| got.push((i, x)));
        assert!(got.len() == 1 && got[0].0 == 0 && got[0].1.is_nan());
    }

    #[test]
    fn boundaries_are_drawn_as_high_as_their_scales_rank() {
        let choice = |scales: Vec<f64>| WindowChoice { chosen: 9.0, candidates: vec![], scales, note: None };
        let three = choice(vec![4.5, 9.0, 18.0]);
        assert_eq!(scale_height(Some(&three), 4.5), 1.0 / 3.0);
        assert_eq!(scale_height(Some(&three), 9.0 - 1e-9), 2.0 / 3.0);
        assert_eq!(scale_height(Some(&three), 18.0), 1.0);
        // one scale, or a fixed window: the full height
        assert_eq!(scale_height(Some(&choice(vec![1.7])), 1.7), 1.0);
        assert_eq!(scale_height(None, 8.0), 1.0);
    }

    #[test]
    fn every_clip_of_four_frames_or_more_is_segmented() {
        // a step in the middle of short clips: never an error, the window never past the clip
        for frames in 4..60 {
            let features: Vec<f64> =
                (0..frames).flat_map(|i| if 2 * i < frames { [0.0, 1.0] } else { [1.0, 0.0] }).collect();
            let a = analyze_auto(
                &features,
                2,
                30.0,
                1.0,
                &SegmentOptions::default(),
                Some(&Default::default()),
                Mode::Offline,
            )
            .unwrap_or_else(|e| panic!("{frames} frames: {e}"));
            assert!(a.result.params.n_nov <= frames.max(4), "{frames}: {:?}", a.result.params);
            assert!(a.result.boundaries.iter().all(|b| b.frame > 0 && b.frame < frames));
            assert_eq!(a.strengths.len(), a.result.boundaries.len());
        }
        let e = analyze_auto(&[0.0; 6], 2, 30.0, 1.0, &SegmentOptions::default(), None, Mode::Offline).err().unwrap();
        assert!(matches!(&e, ParamError::Unusable(m) if m.contains("at least 4")), "{e}");
    }
}
