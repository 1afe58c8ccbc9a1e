//! Automatic granularity: one octave of windows instead of one chosen window.
//!
//! The novelty kernel's width decides what counts as one segment. A take of 3-second
//! exercises wants a window near 6 s, a take of 10-second activities one near 12 s, and no
//! single width serves both; choosing the width per clip from how strong its boundaries
//! look was tried and did not hold on takes it was not tuned on (the README's accuracy
//! section has the comparison). Instead the clip is segmented at the four widths of one
//! octave around a central window `W` (`W * 2^(k/3)`, `k = -1.5, -0.5, 0.5, 1.5`: 6.4, 8,
//! 10.1 and 12.7 s for the default `W` of 9 s), in one pass that shares the distances; each
//! level's smoothed novelty is divided by its own mean (so every width counts alike, whatever
//! the curve's units), and the four are averaged. A change that the narrow windows see and
//! the wide ones blur still stands out in the average, and so does a change that only the
//! wide windows separate from the motion around it. Peaks are then picked once, on the
//! average, at least [`MIN_SEGMENT_FRACTION`] of `W` apart (about half the narrowest
//! window: boundaries closer than that cannot both be seen by it).
//!
//! `W` is at most half the clip ([`MAX_CLIP_FRACTION`]), so every width fits in it; the JSON's
//! note says when the clip made it shorter than asked.

use crate::segment::peaks::PeakOptions;
use crate::segment::{self, LevelResult, Mode, ParamError, SegmentOptions, SegmentParams, Width};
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
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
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
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// Window, seconds (after the kernel's parity rule).
    pub window: f64,
    /// The mean of its smoothed novelty past its first window, which its curve is divided by.
    pub mean_novelty: f64,
}

/// How an automatic level was analysed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowChoice {
    /// The central window, seconds: the level's `window_seconds`.
    pub chosen: f64,
    /// The widths whose curves were averaged.
    pub candidates: Vec<Candidate>,
    /// Why the octave is not the full one (a short clip), if it is not.
    pub note: Option<String>,
}

/// An automatic level's result: the averaged curve's boundaries, the peak settings used and
/// how the widths were chosen.
pub struct AutoLevel {
    /// Parameters of the central window, the averaged curve and its boundaries.
    pub result: LevelResult,
    /// Each boundary's strength on the averaged curve.
    pub strengths: Vec<f64>,
    /// The peak settings the boundaries were picked with.
    pub peaks: PeakOptions,
    /// The widths used.
    pub choice: WindowChoice,
}

/// The central window and the octave's widths (seconds) for a clip of `frames` analysis
/// frames at `fps`, at granularity `factor`. With the centre at most half the clip every
/// width fits (the widest is `0.71` of the clip); a width under 4 frames is left out, so a
/// clip of a few frames gets an empty list.
pub fn octave(factor: f64, frames: usize, fps: f64) -> (f64, Vec<f64>) {
    let duration = frames as f64 / fps;
    let centre = (CENTRE_SECONDS * factor).min(MAX_CLIP_FRACTION * duration);
    let widths = LADDER_THIRDS
        .iter()
        .map(|k| centre * 2f64.powf(k / 3.0))
        .filter(|w| {
            // the kernel's width rule (ALGORITHM.md section 2): rounded, an odd width made even
            let n = (w * fps).round() as usize;
            (4..=frames).contains(&(n + n % 2))
        })
        .collect();
    (centre, widths)
}

/// Segments feature frames (`frames * dim`) at `fps` with an automatic window at granularity
/// `factor`: the octave's curves averaged, peaks picked with `rule` (whose `min_length`, when
/// `None`, is [`MIN_SEGMENT_FRACTION`] of the central window), or every local maximum of the
/// average without one. The other settings of each width come from `template`.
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
        return Err(ParamError(format!("the granularity factor must be between 0 and 100, got {factor}")));
    }
    let frames = features.len() / dim.max(1);
    let at = |w: Width| SegmentOptions { window: w, ..template.clone() }.resolve(fps);
    let (centre, widths) = octave(factor, frames, fps);
    let (centre_params, levels, note): (SegmentParams, Vec<SegmentParams>, Option<String>) = if widths.is_empty() {
        let even = frames - frames % 2;
        if even < 4 {
            return Err(ParamError(format!(
                "the clip has {frames} analysis frames at {fps} fps: at least 4 are needed to segment it"
            )));
        }
        let whole = at(Width::Frames(even))?;
        let note = format!(
            "the clip ({:.2} s) is shorter than the narrowest automatic window ({:.2} s): window {:.2} s, the whole clip",
            frames as f64 / fps,
            centre * 2f64.powf(LADDER_THIRDS[0] / 3.0),
            even as f64 / fps
        );
        (whole, vec![whole], Some(note))
    } else {
        let levels = widths.iter().map(|&w| at(Width::Seconds(w))).collect::<Result<Vec<_>, _>>()?;
        // (a clip of a few frames: the centre is still a valid kernel, at least 4 frames)
        let centre_params = at(Width::Seconds(centre.max(4.0 / fps)))?;
        let asked = CENTRE_SECONDS * factor;
        // the widths as used (whole even frames), like the window the level reports
        let secs = |p: &SegmentParams| p.n_nov as f64 / fps;
        let note = (centre < asked).then(|| {
            format!(
                "the clip ({:.2} s) is shorter than twice the central window ({asked} s): window {:.2} s, widths {:.2} s to {:.2} s",
                frames as f64 / fps,
                secs(&centre_params),
                secs(&levels[0]),
                secs(&levels[levels.len() - 1])
            )
        });
        (centre_params, levels, note)
    };
    let results = segment::segment_levels(features, dim, &levels, mode, true)?;
    let (curve, candidates) = average_curves(&results, frames, fps);
    let widest = levels.iter().map(|p| p.n_nov).max().unwrap_or(centre_params.n_nov);
    let peaks = match rule {
        Some(rule) => {
            let min_length = rule.min_length.unwrap_or(MIN_SEGMENT_FRACTION * centre_params.n_nov as f64 / fps);
            super::PeakRule { min_length: Some(min_length), ..*rule }.resolve(centre_params.n_nov, fps)?
        }
        // every local maximum (the average has no units a theta could be given in)
        None => {
            PeakOptions { gap: 1, horizon: centre_params.n_nov / 2, min_prominence: 0.0, min_strength: 0.0, warm: 0 }
        }
    };
    let peaks = PeakOptions { warm: widest, ..peaks };
    let (boundaries, strengths) = super::pick_boundaries(&curve, peaks, frames);
    Ok(AutoLevel {
        strengths,
        result: LevelResult { params: centre_params, boundaries, curve },
        peaks,
        choice: WindowChoice {
            chosen: centre_params.n_nov as f64 / fps,
            candidates: candidates
                .into_iter()
                .map(|(window, mean_novelty)| Candidate { window, mean_novelty })
                .collect(),
            note,
        },
    })
}

/// The levels' curves, each over its own mean past its first window, averaged frame by frame
/// (over the levels that have a value there); with each level's width and mean.
fn average_curves(results: &[LevelResult], frames: usize, fps: f64) -> (Vec<Option<f64>>, Vec<(f64, f64)>) {
    let len = results.iter().map(|r| r.curve.len()).max().unwrap_or(frames);
    let mut sum = vec![0.0; len];
    let mut count = vec![0usize; len];
    let mut used = Vec::with_capacity(results.len());
    for r in results {
        let mean_from = |from: usize| {
            let v: Vec<f64> = r.curve.iter().skip(from).flatten().copied().filter(|v| v.is_finite()).collect();
            (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
        };
        let mean = mean_from(r.params.n_nov).or_else(|| mean_from(0)).unwrap_or(0.0);
        used.push((r.params.n_nov as f64 / fps, mean));
        if mean <= 0.0 {
            // a flat curve (no motion) adds nothing
            continue;
        }
        for (i, v) in r.curve.iter().enumerate() {
            if let Some(v) = v.filter(|v| v.is_finite()) {
                sum[i] += v / mean;
                count[i] += 1;
            }
        }
    }
    let curve = sum.iter().zip(&count).map(|(s, &c)| (c > 0).then(|| s / c as f64)).collect();
    (curve, used)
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
    fn curves_are_averaged_over_their_own_means() {
        let params = |n| SegmentOptions { window: Width::Frames(n), ..Default::default() }.resolve(30.0).unwrap();
        // two levels of 4 frames, one undefined at frame 0
        let a = LevelResult {
            params: params(4),
            boundaries: vec![],
            curve: vec![None, Some(1.0), Some(2.0), Some(3.0), Some(2.0), Some(4.0)],
        };
        let b = LevelResult {
            params: params(4),
            boundaries: vec![],
            curve: vec![Some(3.0), Some(2.0), Some(4.0), Some(6.0), Some(6.0), Some(6.0)],
        };
        let (curve, used) = average_curves(&[a, b], 6, 30.0);
        // means past frame 4: 3 and 6; at frame 0 only b counts (3 / 6)
        assert_eq!(used, vec![(4.0 / 30.0, 3.0), (4.0 / 30.0, 6.0)]);
        let want = [0.5, 1.0 / 3.0, 2.0 / 3.0, 1.0, 5.0 / 6.0, 7.0 / 6.0];
        for (g, w) in curve.iter().zip(want) {
            assert!((g.unwrap() - w).abs() < 1e-12, "{g:?} {w}");
        }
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
        assert!(e.0.contains("at least 4"), "{e}");
    }
}
