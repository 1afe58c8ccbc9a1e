//! A level's `params` object: the settings it was segmented with, as the document states them.

use crate::analysis::granularity::Candidate;
use crate::analysis::{Analysis, LevelAnalysis};
use crate::method::body::FeatureKind;
use serde::{Deserialize, Serialize};

/// The settings a level was segmented with (its `params` object).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LevelParams {
    /// `offline` or `online`.
    pub mode: String,
    /// Novelty window, analysis frames.
    pub n_nov: usize,
    /// Smoothing filter, analysis frames.
    pub n_filt: usize,
    /// Novelty window, seconds.
    pub window_seconds: f64,
    /// Smoothing filter, seconds.
    pub filter_seconds: f64,
    /// Threshold on the smoothed novelty.
    pub theta: f64,
    /// Derivative order of the features.
    pub derivative: u8,
    /// Frame distance.
    pub distance: String,
    /// Gaussian width of the novelty kernel.
    pub alpha_nov: f64,
    /// Gaussian width of the smoothing filter.
    pub alpha_filt: f64,
    /// Feature frames (`body` or `world`).
    pub features: String,
    /// The boundary rule.
    pub peaks: PeaksParams,
    /// Weights and window of the body-centric features (when used).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub body: Option<BodyParams>,
    /// How an automatic window was chosen (when asked for).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window_auto: Option<WindowAuto>,
}

/// The boundary rule of a level.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "rule", rename_all = "lowercase")]
pub enum PeaksParams {
    /// Prominent peaks (the default).
    Prominent {
        /// Shortest segment, seconds.
        min_segment_seconds: f64,
        /// Minimum prominence, as a multiple of the curve's running mean.
        min_prominence: f64,
        /// Minimum strength, 0..1.
        min_strength: f64,
        /// How far prominence looks on each side, windows.
        horizon_windows: f64,
    },
    /// Every local maximum at or above theta (the paper).
    All,
}

/// The body-centric features' weights and window.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyParams {
    /// Weight of the pose.
    pub pose_weight: f64,
    /// Weight of the motion energy.
    pub energy_weight: f64,
    /// Weight of the root's motion.
    pub root_weight: f64,
    /// Window, seconds.
    pub window_seconds: f64,
}

/// How an automatic window was analysed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowAuto {
    /// The central window, seconds.
    pub chosen_seconds: f64,
    /// The widths whose curves were averaged.
    pub candidates: Vec<Candidate>,
    /// The central windows of the scales, fine to coarse.
    pub scales: Vec<f64>,
    /// Why the octave is not the full one, if it is not.
    pub note: Option<String>,
}

impl LevelParams {
    /// The settings of level `l` of analysis `a`.
    pub fn of(a: &Analysis, l: &LevelAnalysis) -> Self {
        let p = &l.params;
        let peaks = match &a.peaks {
            Some(r) => PeaksParams::Prominent {
                min_segment_seconds: l
                    .peaks
                    .map_or(r.min_length.unwrap_or(p.n_nov as f64 / a.fps / 4.0), |k| k.gap as f64 / a.fps),
                min_prominence: r.min_prominence,
                min_strength: r.min_strength,
                horizon_windows: r.horizon,
            },
            None => PeaksParams::All,
        };
        LevelParams {
            mode: a.mode.name().into(),
            n_nov: p.n_nov,
            n_filt: p.n_filt,
            window_seconds: p.n_nov as f64 / a.fps,
            filter_seconds: p.n_filt as f64 / a.fps,
            theta: p.theta,
            derivative: a.derivative,
            distance: p.distance.name().into(),
            alpha_nov: p.alpha_nov,
            alpha_filt: p.alpha_filt,
            features: a.features.name().into(),
            peaks,
            body: (a.features == FeatureKind::Body).then_some(BodyParams {
                pose_weight: a.body.pose,
                energy_weight: a.body.energy,
                root_weight: a.body.root,
                window_seconds: a.body.window,
            }),
            window_auto: a.window_choice.as_ref().map(|c| WindowAuto {
                chosen_seconds: c.chosen,
                candidates: c.candidates.clone(),
                scales: c.scales.clone(),
                note: c.note.clone(),
            }),
        }
    }
}
