//! Settings as a user states them: each `mocap-seg` segmentation option, and each keyword
//! argument of the Python package, is one optional field here, and one set of rules
//! ([`Settings::options`]) turns them into [`AnalysisOptions`]. An unset field takes the
//! method's value, so the command line and Python cannot drift apart.

use super::granularity::Granularity;
use super::{AnalysisOptions, DEFAULT_FPS, PeakRule};
use crate::method::body::{BodyOptions, FeatureKind};
use crate::segment::{Distance, Mode, ParamError, SegmentOptions, Width};
use serde::{Deserialize, Serialize};

/// The preset the other settings start from.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Body-centric features, the automatic window, prominent peaks.
    #[default]
    Default,
    /// The author's method exactly: world velocities, an 8 s window, every peak above theta.
    Paper,
}

/// The boundary rule.
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Peaks {
    /// By prominence, scale-free (the default method's).
    Prominent,
    /// Every local maximum at or above theta (the paper's).
    All,
}

/// Segmentation settings, each optional (`None`: the method's value). Field names are the
/// command line's option names with `_` for `-`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// The preset.
    pub method: Method,
    /// Analysis frame rate (default: 30).
    pub fps: Option<f64>,
    /// Novelty kernel width, seconds (default: automatic; with the paper's method 8).
    pub window: Option<f64>,
    /// Granularity of the automatic window.
    pub granularity: Option<Granularity>,
    /// Novelty kernel width, analysis frames (even).
    pub n_nov: Option<usize>,
    /// Several levels in one pass: window lengths, seconds.
    pub levels: Option<Vec<f64>>,
    /// Smoothing filter width, seconds (default: window / 4); 0 for none.
    pub filter: Option<f64>,
    /// Smoothing filter width, analysis frames (odd; 0 or 1 for none).
    pub n_filt: Option<usize>,
    /// Peak threshold theta (default: 0).
    pub theta: Option<f64>,
    /// Offline or online (default: offline).
    pub mode: Option<Mode>,
    /// Feature derivative order (default: 1).
    pub derivative: Option<u8>,
    /// Distance between feature frames (default: euclidean).
    pub distance: Option<Distance>,
    /// Gaussian taper of the novelty kernel (default: 2.5).
    pub alpha_nov: Option<f64>,
    /// Gaussian shape of the smoothing filter (default: 2.5).
    pub alpha_filt: Option<f64>,
    /// Feature frames.
    pub features: Option<FeatureKind>,
    /// Weight of the body pose group.
    pub pose_weight: Option<f64>,
    /// Weight of the body energy group.
    pub energy_weight: Option<f64>,
    /// Weight of the root group.
    pub root_weight: Option<f64>,
    /// Averaging window of the body features, seconds.
    pub feature_window: Option<f64>,
    /// Peak selection.
    pub peaks: Option<Peaks>,
    /// Minimum segment length, seconds (prominent peaks).
    pub min_segment: Option<f64>,
    /// Minimum prominence, times the novelty's running mean (prominent peaks).
    pub min_prominence: Option<f64>,
    /// Minimum strength, 0..1 (prominent peaks).
    pub min_strength: Option<f64>,
    /// How far a peak's prominence is measured, windows (prominent peaks).
    pub peak_horizon: Option<f64>,
    /// Points to use: comma-separated names or glob patterns (default: all).
    pub points: Option<String>,
    /// Keep the smoothed novelty curve per analysis frame.
    pub curves: bool,
}

impl Settings {
    /// The analysis these settings ask for. `Err` names the settings that cannot go together;
    /// the values themselves are checked when the analysis resolves them.
    pub fn options(&self) -> Result<AnalysisOptions, ParamError> {
        let widths = [self.window.is_some(), self.granularity.is_some(), self.n_nov.is_some(), self.levels.is_some()];
        if widths.iter().filter(|w| **w).count() > 1 {
            return Err(ParamError::unusable("give at most one of window, granularity, n-nov and levels"));
        }
        let filter = match (self.filter, self.n_filt) {
            (Some(_), Some(_)) => return Err(ParamError::unusable("give filter or n-filt, not both")),
            (Some(s), None) => Some(Width::Seconds(s)),
            (None, Some(n)) => Some(Width::Frames(n)),
            (None, None) => None,
        };
        let d = SegmentOptions::default();
        let level = |window: Width| SegmentOptions {
            window,
            filter,
            theta: self.theta.unwrap_or(d.theta),
            alpha_nov: self.alpha_nov.unwrap_or(d.alpha_nov),
            alpha_filt: self.alpha_filt.unwrap_or(d.alpha_filt),
            distance: self.distance.unwrap_or(d.distance),
        };
        let levels = match (&self.levels, self.window, self.n_nov, self.granularity) {
            (Some(list), ..) if list.is_empty() => return Err(ParamError::unusable("levels: no window lengths given")),
            (Some(list), ..) => list.iter().map(|&s| level(Width::Seconds(s))).collect(),
            (None, Some(s), ..) => vec![level(Width::Seconds(s))],
            (None, None, Some(n), _) => vec![level(Width::Frames(n))],
            (None, None, None, Some(g)) => vec![level(g.width())],
            (None, None, None, None) => match self.method {
                Method::Default => vec![level(Width::Auto(1.0))],
                Method::Paper => vec![level(d.window)],
            },
        };
        let base = match self.method {
            Method::Default => AnalysisOptions::default(),
            Method::Paper => AnalysisOptions::paper(),
        };
        let b = base.body;
        let body = BodyOptions {
            pose: self.pose_weight.unwrap_or(b.pose),
            energy: self.energy_weight.unwrap_or(b.energy),
            root: self.root_weight.unwrap_or(b.root),
            window: self.feature_window.unwrap_or(b.window),
        };
        let peak_flags = self.min_segment.is_some()
            || self.min_prominence.is_some()
            || self.min_strength.is_some()
            || self.peak_horizon.is_some();
        let rule = match (self.peaks, base.peaks) {
            (Some(Peaks::All), _) => None,
            (Some(Peaks::Prominent), _) | (None, Some(_)) => Some(base.peaks.unwrap_or_default()),
            (None, None) if peak_flags => Some(PeakRule::default()),
            (None, None) => None,
        };
        if rule.is_none() && peak_flags {
            return Err(ParamError::unusable(
                "min-segment, min-prominence, min-strength and peak-horizon need the prominent peak rule (peaks prominent)",
            ));
        }
        let peaks = rule.map(|r| PeakRule {
            min_length: self.min_segment.or(r.min_length),
            min_prominence: self.min_prominence.unwrap_or(r.min_prominence),
            min_strength: self.min_strength.unwrap_or(r.min_strength),
            horizon: self.peak_horizon.unwrap_or(r.horizon),
        });
        Ok(AnalysisOptions {
            features: self.features.unwrap_or(base.features),
            body,
            peaks,
            fps: self.fps.unwrap_or(DEFAULT_FPS),
            derivative: self.derivative.unwrap_or(base.derivative),
            mode: self.mode.unwrap_or(base.mode),
            levels,
            points: self.points.clone(),
            curves: self.curves,
            kinds: base.kinds,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_settings_are_the_default_method_and_paper_is_the_papers() {
        assert_eq!(Settings::default().options().unwrap(), AnalysisOptions::default());
        let paper = Settings { method: Method::Paper, ..Default::default() };
        assert_eq!(paper.options().unwrap(), AnalysisOptions::paper());
    }

    #[test]
    fn each_setting_lands_in_its_field() {
        let s: Settings = serde_json::from_str(
            r#"{"window": 4, "theta": 0.5, "mode": "online", "distance": "cosine", "min_segment": 1.5,
                "pose_weight": 2, "points": "Hips,Left*", "fps": 60, "n_filt": 31}"#,
        )
        .unwrap();
        let o = s.options().unwrap();
        assert_eq!(o.levels.len(), 1);
        let l = &o.levels[0];
        assert_eq!(
            (l.window, l.filter, l.theta, l.distance),
            (Width::Seconds(4.0), Some(Width::Frames(31)), 0.5, Distance::Cosine)
        );
        assert_eq!((o.mode, o.fps, o.body.pose), (Mode::Online, 60.0, 2.0));
        assert_eq!(o.peaks.unwrap().min_length, Some(1.5));
        assert_eq!(o.points.as_deref(), Some("Hips,Left*"));
        // every level of a list shares the other settings
        let s = Settings { levels: Some(vec![10.0, 4.0]), theta: Some(1.0), ..Default::default() };
        let o = s.options().unwrap();
        assert_eq!(
            o.levels.iter().map(|l| (l.window, l.theta)).collect::<Vec<_>>(),
            [(Width::Seconds(10.0), 1.0), (Width::Seconds(4.0), 1.0)]
        );
    }

    #[test]
    fn settings_that_cannot_go_together_are_refused_by_name() {
        let both = Settings { window: Some(4.0), levels: Some(vec![2.0]), ..Default::default() };
        assert!(both.options().unwrap_err().to_string().contains("window"));
        let paper_prominence =
            Settings { method: Method::Paper, peaks: Some(Peaks::All), min_strength: Some(0.3), ..Default::default() };
        assert!(paper_prominence.options().unwrap_err().to_string().contains("prominent"));
        let e = serde_json::from_str::<Settings>(r#"{"windw": 4}"#).unwrap_err().to_string();
        assert!(e.contains("unknown field `windw`"), "{e}");
    }
}
