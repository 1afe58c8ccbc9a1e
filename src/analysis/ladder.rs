//! The scales' plans: each scale's octave of kernels at its rate, and one run per rate.

use super::granularity::{CENTRE_SECONDS, LADDER_THIRDS, octave, octave_kernels};
use crate::method::peaks::PeakOptions;
use crate::segment::{self, LevelResult, Mode, ParamError, SegmentOptions, SegmentParams, Width};

/// One scale's plan: its central kernel, its octave's kernels, the note on a short clip.
pub(super) struct Plan {
    /// The granularity factors it stands for (several when a short clip makes them equal).
    pub(super) factors: Vec<f64>,
    /// Its central kernel and its octave's kernels, at its rate.
    pub(super) centre: SegmentParams,
    pub(super) kernels: Vec<SegmentParams>,
    /// The central kernel at the analysis rate (what the level reports).
    pub(super) report: SegmentParams,
    /// Analysis frames per frame of its rate ([`COARSE_DECIMATION`] or 1).
    pub(super) rate: usize,
    pub(super) note: Option<String>,
}

/// A scale whose central window is wider than [`CENTRE_SECONDS`] (the coarse one) is
/// analysed on frames that each average this many analysis frames (7.5 fps at the default
/// 30): its kernels then span as many frames as the fine scale's (95 to 191), and it costs
/// a sixteenth of what it would at the full rate, where it cost more than the fine and
/// medium scales together. It decides only how far a boundary persists, found within half
/// its minimum segment (3 s), which 0.13 s steps do not change; the boundaries of the
/// default granularity are the medium scale's, at the full rate.
pub const COARSE_DECIMATION: usize = 4;

/// `features` (`frames * dim`) averaged over groups of `rate` frames (the last group may be
/// shorter).
fn decimated(features: &[f64], dim: usize, rate: usize) -> Vec<f64> {
    let dim = dim.max(1);
    let mut out = Vec::with_capacity(features.len().div_ceil(rate.max(1)));
    for group in features.chunks(rate * dim) {
        let mut sum = vec![0.0; dim];
        for frame in group.chunks_exact(dim) {
            sum.iter_mut().zip(frame).for_each(|(s, x)| *s += x);
        }
        let count = (group.len() / dim) as f64;
        out.extend(sum.iter().map(|s| s / count));
    }
    out
}

/// Peak settings of a scale at `rate`, in analysis frames.
pub(super) fn at_full_rate(p: PeakOptions, rate: usize) -> PeakOptions {
    PeakOptions { gap: p.gap * rate, horizon: p.horizon * rate, warm: p.warm * rate, ..p }
}

/// The octave at granularity `factor` for a clip of `frames` frames at `fps`: at a
/// [`COARSE_DECIMATION`]th of the rate when its centre is wider than [`CENTRE_SECONDS`].
pub(super) fn plan(factor: f64, frames: usize, fps: f64, template: &SegmentOptions) -> Result<Plan, ParamError> {
    let full = plan_at(factor, frames, fps, template)?;
    let seconds = full.centre.n_nov as f64 / fps;
    let rate = COARSE_DECIMATION;
    if seconds <= CENTRE_SECONDS + 1e-9 || frames.div_ceil(rate) < 8 {
        return Ok(full);
    }
    let coarse = plan_at(factor, frames.div_ceil(rate), fps / rate as f64, template)?;
    Ok(Plan { report: full.report, rate, ..coarse })
}

/// [`plan`] at one rate.
fn plan_at(factor: f64, frames: usize, fps: f64, template: &SegmentOptions) -> Result<Plan, ParamError> {
    let at = |w: Width| SegmentOptions { window: w, ..template.clone() }.resolve(fps);
    let (centre, widths) = octave(factor, frames, fps);
    if widths.is_empty() {
        let even = frames - frames % 2;
        if even < 4 {
            return Err(ParamError::unusable(format!(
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
        return Ok(Plan {
            factors: vec![factor],
            centre: whole,
            kernels: vec![whole],
            report: whole,
            rate: 1,
            note: Some(note),
        });
    }
    // (a clip of a few frames: the centre is still a valid kernel, at least 4 frames)
    let centre_params = at(Width::Seconds(centre.max(4.0 / fps)))?;
    let kernels = octave_kernels(&centre_params, template, frames, fps)?;
    let kernels = if kernels.is_empty() { vec![centre_params] } else { kernels };
    let asked = CENTRE_SECONDS * factor;
    // the widths as used (whole even frames), like the window the level reports
    let secs = |p: &SegmentParams| p.n_nov as f64 / fps;
    let note = (centre < asked).then(|| {
        format!(
            "the clip ({:.2} s) is shorter than twice the central window ({asked} s): window {:.2} s, widths {:.2} s to {:.2} s",
            frames as f64 / fps,
            secs(&centre_params),
            secs(&kernels[0]),
            secs(&kernels[kernels.len() - 1])
        )
    });
    Ok(Plan { factors: vec![factor], centre: centre_params, kernels, report: centre_params, rate: 1, note })
}

/// The kernels of every scale at one rate, run in one pass over the frames at that rate
/// (they share the distances), and their results.
pub(super) struct Run {
    pub(super) rate: usize,
    pub(super) kernels: Vec<SegmentParams>,
    pub(super) results: Vec<LevelResult>,
}

/// Runs the kernels of `plans`, one [`Run`] per rate.
pub(super) fn run_rates(plans: &[Plan], features: &[f64], dim: usize, mode: Mode) -> Result<Vec<Run>, ParamError> {
    let mut runs: Vec<Run> = Vec::new();
    for p in plans {
        let i = match runs.iter().position(|r| r.rate == p.rate) {
            Some(i) => i,
            None => {
                runs.push(Run { rate: p.rate, kernels: Vec::new(), results: Vec::new() });
                runs.len() - 1
            }
        };
        for k in &p.kernels {
            if !runs[i].kernels.contains(k) {
                runs[i].kernels.push(*k);
            }
        }
    }
    // every rate in one pass: the decimated run's few blocks fill the threads' gaps
    let decimated: Vec<Option<Vec<f64>>> =
        runs.iter().map(|r| (r.rate != 1).then(|| decimated(features, dim, r.rate))).collect();
    let inputs: Vec<(&[f64], usize, &[SegmentParams])> = runs
        .iter()
        .zip(&decimated)
        .map(|(r, d)| (d.as_deref().unwrap_or(features), dim, r.kernels.as_slice()))
        .collect();
    let results = segment::segment_levels_each(&inputs, mode, true)?;
    for (run, results) in runs.iter_mut().zip(results) {
        run.results = results;
    }
    Ok(runs)
}
