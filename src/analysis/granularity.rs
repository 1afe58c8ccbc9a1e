//! Automatic granularity: the window chosen from the clip itself.
//!
//! The novelty kernel's width decides what counts as one segment, and the right width
//! depends on the motion (a take of 5-second exercises, a dance of 1-second figures). The
//! clip is segmented at every width of a ladder from 2.5 to 16 s (one pass: the levels share
//! one distance band), and the width whose boundaries stand out most, the highest mean
//! [strength](crate::segment::peaks), is chosen: at too fine a width the boundaries are
//! ripples inside one activity, at too coarse a width they blur into their neighbours. A
//! clip shorter than a width only tries the widths that fit, and a clip shorter than the
//! whole ladder gets the widest window that fits, with a note saying so. The choice looks at
//! the first [`CHOICE_SECONDS`] (5 minutes) of a longer take.

use super::PeakRule;
use crate::segment::peaks::pick_peaks;
use crate::segment::{self, Mode, ParamError, SegmentOptions, Width};
use serde::Serialize;

/// How much of a clip the choice looks at, seconds.
pub const CHOICE_SECONDS: f64 = 300.0;

/// Widths tried, seconds (steps of a factor of about 1.26).
pub const LADDER: [f64; 9] = [2.5, 3.2, 4.0, 5.0, 6.3, 8.0, 10.0, 12.6, 16.0];

/// Granularity presets relative to the chosen window.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Granularity {
    /// Twice the chosen window: whole activities.
    Coarse,
    /// The chosen window.
    Medium,
    /// Half the chosen window: single movements.
    Fine,
}

impl Granularity {
    /// The factor applied to the chosen window.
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

/// One width of the ladder, as tried.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Candidate {
    /// Window, seconds.
    pub window: f64,
    /// Boundaries found with it.
    pub boundaries: usize,
    /// Their mean strength (0 without boundaries).
    pub mean_strength: f64,
}

/// The window chosen for a clip.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct WindowChoice {
    /// The ladder width with the strongest boundaries, seconds.
    pub chosen: f64,
    /// Every width tried.
    pub candidates: Vec<Candidate>,
    /// Why the choice is not a ladder width (a short clip), if it is not.
    pub note: Option<String>,
}

impl WindowChoice {
    /// The window for a granularity `factor`, in seconds, kept inside a clip of `frames`
    /// analysis frames at `fps` (and at least 4 frames).
    pub fn window_for(&self, factor: f64, frames: usize, fps: f64) -> f64 {
        let max = (frames - frames % 2) as f64 / fps;
        (self.chosen * factor).min(max).max(4.0 / fps)
    }
}

/// Chooses the window for feature frames (`frames * dim`) at `fps`; the other settings of
/// each tried level come from `template`, the peaks are selected with `rule`.
pub fn choose_window(
    features: &[f64],
    dim: usize,
    fps: f64,
    template: &SegmentOptions,
    rule: &PeakRule,
) -> Result<WindowChoice, ParamError> {
    // the choice looks at the first 5 minutes at most: enough to judge the motion, and the
    // ladder (nine kernels per frame) stays a few seconds for takes of hours
    let frames = (features.len() / dim.max(1)).min((CHOICE_SECONDS * fps) as usize);
    let features = &features[..frames * dim];
    let fits = |w: f64| (w * fps).round() as usize <= frames;
    let widths: Vec<f64> = LADDER.iter().copied().filter(|&w| fits(w)).collect();
    if widths.is_empty() {
        let even = frames - frames % 2;
        if even < 4 {
            return Err(ParamError(format!(
                "the clip has {frames} analysis frames at {fps} fps: at least 4 are needed to segment it"
            )));
        }
        let w = even as f64 / fps;
        return Ok(WindowChoice {
            chosen: w,
            candidates: Vec::new(),
            note: Some(format!(
                "the clip ({:.2} s) is shorter than the shortest automatic window ({} s): window {:.2} s, the whole clip",
                frames as f64 / fps,
                LADDER[0],
                w
            )),
        });
    }
    let levels = widths
        .iter()
        .map(|&w| SegmentOptions { window: Width::Seconds(w), ..template.clone() }.resolve(fps))
        .collect::<Result<Vec<_>, _>>()?;
    let results = segment::segment_levels(features, dim, &levels, Mode::Offline, true)?;
    let mut candidates = Vec::with_capacity(widths.len());
    for (&w, r) in widths.iter().zip(&results) {
        let peaks: Vec<_> = pick_peaks(&r.curve, rule.resolve(r.params.n_nov, fps)?)
            .into_iter()
            .filter(|p| p.index > 0 && p.index < frames)
            .collect();
        let mean =
            if peaks.is_empty() { 0.0 } else { peaks.iter().map(|p| p.strength).sum::<f64>() / peaks.len() as f64 };
        candidates.push(Candidate { window: w, boundaries: peaks.len(), mean_strength: mean });
    }
    // the strongest; a tie goes to the wider window (fewer, surer boundaries)
    let best = candidates
        .iter()
        .fold(None::<&Candidate>, |b, c| match b {
            Some(b) if b.mean_strength > c.mean_strength + 1e-12 => Some(b),
            _ => Some(c),
        })
        .expect("at least one width fits");
    let note = (widths.len() < LADDER.len()).then(|| {
        format!(
            "the clip ({:.2} s) is shorter than the widest automatic window: tried {} s to {} s",
            frames as f64 / fps,
            widths[0],
            widths[widths.len() - 1]
        )
    });
    Ok(WindowChoice { chosen: best.window, candidates, note })
}
