//! Parameters: the seconds users think in, and the frame widths the algorithm runs on,
//! with the even/odd rules of ALGORITHM.md section 2.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Distance between two feature frames (ALGORITHM.md section 3, step 1).
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Distance {
    /// Euclidean distance over all `3n` values (the paper's choice).
    #[default]
    Euclidean,
    /// Sum of absolute differences.
    Cityblock,
    /// `1 - cos(angle)`. A zero vector (no motion) has no direction: its distance is 0 to
    /// another zero vector and 1 to anything else, instead of the 0/0 of a textbook formula.
    Cosine,
}

impl Distance {
    /// Lower-case name, as used on the command line and in JSON.
    pub fn name(self) -> &'static str {
        match self {
            Distance::Euclidean => "euclidean",
            Distance::Cityblock => "cityblock",
            Distance::Cosine => "cosine",
        }
    }
}

impl fmt::Display for Distance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Distance {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "euclidean" => Ok(Distance::Euclidean),
            "cityblock" | "manhattan" => Ok(Distance::Cityblock),
            "cosine" => Ok(Distance::Cosine),
            _ => Err(ParamError::unusable(format!("unknown distance '{s}' (expected euclidean, cityblock or cosine)"))),
        }
    }
}

/// How a live window keeps its feature frames.
///
/// `F32` halves a stream's memory and the memory it moves per frame (for crowds of live
/// skeletons); each new frame's distances are still summed in `f64`, from its exact values to
/// the stored frames rounded to `f32`. The README gives its measured effect on real clips.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Store {
    /// `f64`: the stored frames are the frames (the golden agreement holds).
    #[default]
    F64,
    /// `f32`: half the bytes.
    F32,
}

/// A kernel width, in seconds at the analysis rate or in analysis frames.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Width {
    /// Seconds; converted with `round(seconds * fps)` and the parity rule of the kernel.
    Seconds(f64),
    /// Analysis frames, used as given (they must already satisfy the parity rule).
    Frames(usize),
    /// Chosen from the clip (`analysis::granularity`), then multiplied by this factor
    /// (1 medium, above 1 coarser, below 1 finer). Only a clip can resolve it.
    Auto(f64),
}

/// Settings that cannot be used, with a message meant for the user.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum ParamError {
    /// A setting outside what it may be: which setting, the limit, and the value given.
    #[error("{field} must be {limit}, got {value}")]
    Range {
        /// The setting, as users know it (`window`, `the novelty kernel width`, `theta`).
        field: String,
        /// What it must be (`at least 4 frames`, `even`, `between 0 and 1`).
        limit: String,
        /// What was given (with a hint where one helps).
        value: String,
    },
    /// Settings that cannot work together or on this input (no levels, no points, a window
    /// longer than the clip).
    #[error("{0}")]
    Unusable(String),
}

impl ParamError {
    /// A setting outside its limit.
    pub fn range(field: impl Into<String>, limit: impl Into<String>, value: impl std::fmt::Display) -> Self {
        ParamError::Range { field: field.into(), limit: limit.into(), value: value.to_string() }
    }

    /// Settings that cannot be used as they are.
    pub fn unusable(message: impl Into<String>) -> Self {
        ParamError::Unusable(message.into())
    }
}

fn range<T>(field: &str, limit: impl Into<String>, value: impl std::fmt::Display) -> Result<T, ParamError> {
    Err(ParamError::range(field, limit, value))
}

/// A width in seconds that is finite and `allowed` (its lower limit, as `expected` says) and
/// fits [`MAX_WIDTH_FRAMES`] at `fps`.
fn seconds_in_range(field: &str, expected: &str, s: f64, allowed: bool, fps: f64) -> Result<(), ParamError> {
    if !(s.is_finite() && allowed) {
        return range(field, expected, s);
    }
    if s * fps > MAX_WIDTH_FRAMES as f64 {
        return range(field, format!("at most {MAX_WIDTH_FRAMES} frames"), format!("{s} s at {fps} fps"));
    }
    Ok(())
}

fn err<T>(msg: impl Into<String>) -> Result<T, ParamError> {
    Err(ParamError::Unusable(msg.into()))
}

/// Segmentation settings as users think of them: widths in seconds (or frames), the
/// threshold, the kernels' alpha and the distance. [`SegmentOptions::resolve`] turns them
/// into the frame-based [`SegmentParams`] for a given analysis rate.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Debug, PartialEq)]
pub struct SegmentOptions {
    /// Novelty kernel width (default 8 s).
    pub window: Width,
    /// Smoothing filter width; `None` means a quarter of the window (the paper's finding
    /// that `n_nov / n_filt ~= 4` suits most recordings).
    pub filter: Option<Width>,
    /// Peak threshold theta, in feature units per frame (default 0).
    pub theta: f64,
    /// Gaussian taper of the novelty kernel (default 2.5).
    pub alpha_nov: f64,
    /// Gaussian shape of the smoothing filter (default 2.5).
    pub alpha_filt: f64,
    /// Distance between feature frames (default euclidean).
    pub distance: Distance,
}

/// Default window length in seconds (`mocap-seg segment` without `--window`).
pub const DEFAULT_WINDOW_SECONDS: f64 = 8.0;
/// Widest kernel or filter accepted, in frames (4.5 minutes at 30 fps; the paper's widest is
/// 540): the online window keeps a `width x width` distance matrix, 0.5 GB at this width.
pub const MAX_WIDTH_FRAMES: usize = 8192;
/// Default alpha for both kernels.
pub const DEFAULT_ALPHA: f64 = 2.5;

impl Default for SegmentOptions {
    fn default() -> Self {
        SegmentOptions {
            window: Width::Seconds(DEFAULT_WINDOW_SECONDS),
            filter: None,
            theta: 0.0,
            alpha_nov: DEFAULT_ALPHA,
            alpha_filt: DEFAULT_ALPHA,
            distance: Distance::Euclidean,
        }
    }
}

impl SegmentOptions {
    /// Options with the given window in seconds and the other settings at their defaults.
    pub fn window_seconds(seconds: f64) -> Self {
        SegmentOptions { window: Width::Seconds(seconds), ..Default::default() }
    }

    /// Frame widths for the analysis rate `fps`, with every value checked.
    pub fn resolve(&self, fps: f64) -> Result<SegmentParams, ParamError> {
        if !(fps.is_finite() && fps > 0.0) {
            return range("analysis rate", "a positive number of frames per second", fps);
        }
        let n_nov = match self.window {
            Width::Seconds(s) => {
                seconds_in_range("window", "a positive number of seconds", s, s > 0.0, fps)?;
                let n = (s * fps).round() as usize;
                if n % 2 == 1 { n + 1 } else { n }
            }
            Width::Frames(n) => {
                if n > MAX_WIDTH_FRAMES {
                    return range("the novelty kernel width", format!("at most {MAX_WIDTH_FRAMES} frames"), n);
                }
                if n % 2 == 1 {
                    return range(
                        "the novelty kernel width",
                        "even",
                        format!("{n} frames (use {} or {})", n - 1, n + 1),
                    );
                }
                n
            }
            Width::Auto(_) => {
                return err("an automatic window is chosen from a clip: resolve it with analysis::analyze");
            }
        };
        let n_filt = match self.filter {
            Some(Width::Seconds(s)) => {
                seconds_in_range("filter", "zero or a positive number of seconds", s, s >= 0.0, fps)?;
                filter_frames_from_seconds(s, fps)
            }
            Some(Width::Auto(_)) => return err("the filter width cannot be automatic"),
            Some(Width::Frames(n)) => {
                if n > MAX_WIDTH_FRAMES {
                    return range("the filter width", format!("at most {MAX_WIDTH_FRAMES} frames"), n);
                }
                if n > 1 && n % 2 == 0 {
                    let value = format!("{n} frames (use {} or {}, or 0 for no filter)", n - 1, n + 1);
                    return range("the filter width", "odd", value);
                }
                if n <= 1 { 0 } else { n }
            }
            None => match self.window {
                Width::Seconds(s) => filter_frames_from_seconds(s / 4.0, fps),
                Width::Frames(_) | Width::Auto(_) => filter_frames_from_seconds(n_nov as f64 / 4.0, 1.0),
            },
        };
        SegmentParams::new(n_nov, n_filt, self.theta)?
            .with_alphas(self.alpha_nov, self.alpha_filt)?
            .with_distance(self.distance)
    }
}

/// `round(seconds * fps)`, an even result decreased by 1, and `<= 1` meaning no filter (0).
fn filter_frames_from_seconds(seconds: f64, fps: f64) -> usize {
    let n = (seconds * fps).round() as usize;
    let n = if n.is_multiple_of(2) && n > 0 { n - 1 } else { n };
    if n <= 1 { 0 } else { n }
}

/// Frame-based parameters of one segmentation level, validated: made by
/// [`SegmentParams::new`], [`SegmentOptions::resolve`] or deserialised (which checks too);
/// the segmenters check fields set by hand ([`SegmentParams::validate`]).
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawParams")]
pub struct SegmentParams {
    /// Novelty kernel width in analysis frames (even, at least 4).
    pub n_nov: usize,
    /// Filter width in analysis frames (odd, at least 3), or 0 for no filter.
    pub n_filt: usize,
    /// Peak threshold theta.
    pub theta: f64,
    /// Gaussian taper of the novelty kernel.
    pub alpha_nov: f64,
    /// Gaussian shape of the filter.
    pub alpha_filt: f64,
    /// Distance between feature frames.
    pub distance: Distance,
}

/// [`SegmentParams`] as read, before its checks.
#[derive(Deserialize)]
struct RawParams {
    n_nov: usize,
    n_filt: usize,
    theta: f64,
    alpha_nov: f64,
    alpha_filt: f64,
    distance: Distance,
}

impl TryFrom<RawParams> for SegmentParams {
    type Error = ParamError;
    fn try_from(r: RawParams) -> Result<Self, ParamError> {
        SegmentParams::new(r.n_nov, r.n_filt, r.theta)?
            .with_alphas(r.alpha_nov, r.alpha_filt)?
            .with_distance(r.distance)
    }
}

impl SegmentParams {
    /// The checks of [`SegmentParams::new`] and [`SegmentParams::with_alphas`] on these
    /// values (for fields set by hand: a 2-frame kernel would be 0/0, silently).
    pub fn validate(&self) -> Result<(), ParamError> {
        if self.n_nov > MAX_WIDTH_FRAMES || self.n_filt > MAX_WIDTH_FRAMES {
            return err(format!("kernel and filter widths must be at most {MAX_WIDTH_FRAMES} frames"));
        }
        let checked =
            SegmentParams::new(self.n_nov, self.n_filt, self.theta)?.with_alphas(self.alpha_nov, self.alpha_filt)?;
        if checked.n_filt != self.n_filt {
            return err(format!("a filter width of {} frames means no filter: use 0", self.n_filt));
        }
        Ok(())
    }

    /// Parameters with the given widths and threshold, alpha 2.5 and euclidean distance.
    /// `n_filt` of 0 or 1 means no filter.
    pub fn new(n_nov: usize, n_filt: usize, theta: f64) -> Result<Self, ParamError> {
        if n_nov < 4 {
            return range("the novelty kernel width", "at least 4 frames", n_nov);
        }
        if n_nov % 2 == 1 {
            return range("the novelty kernel width", "even", format!("{n_nov} frames"));
        }
        let n_filt = if n_filt <= 1 { 0 } else { n_filt };
        if n_filt != 0 && n_filt % 2 == 0 {
            return range("the filter width", "odd", format!("{n_filt} frames"));
        }
        if !theta.is_finite() {
            return range("theta", "a finite number", theta);
        }
        Ok(SegmentParams {
            n_nov,
            n_filt,
            theta,
            alpha_nov: DEFAULT_ALPHA,
            alpha_filt: DEFAULT_ALPHA,
            distance: Distance::Euclidean,
        })
    }

    /// The same parameters with other kernel alphas (both must be positive and finite).
    pub fn with_alphas(mut self, alpha_nov: f64, alpha_filt: f64) -> Result<Self, ParamError> {
        for (name, a) in [("alpha_nov", alpha_nov), ("alpha_filt", alpha_filt)] {
            if !(a.is_finite() && a > 0.0) {
                return range(name, "a positive number", a);
            }
        }
        self.alpha_nov = alpha_nov;
        self.alpha_filt = alpha_filt;
        Ok(self)
    }

    /// The same parameters with another distance.
    pub fn with_distance(mut self, distance: Distance) -> Result<Self, ParamError> {
        self.distance = distance;
        Ok(self)
    }

    /// Whether a smoothing filter is applied.
    pub fn has_filter(&self) -> bool {
        self.n_filt >= 3
    }

    /// Frames between a feature step and the feed step whose smoothed value peaks on it:
    /// the smoothed value computed at feed step `s` belongs to boundary frame `s - lag()`
    /// (ALGORITHM.md section 4; a peak is confirmed one step later).
    pub fn lag(&self) -> usize {
        self.n_nov / 2 + self.n_filt.saturating_sub(1) / 2 - 1
    }

    /// Number of all-zero frames fed after the last data frame of a finite clip.
    pub fn flush_len(&self) -> usize {
        self.n_nov / 2 + self.n_filt.div_ceil(2) + 1
    }

    /// Checks that a clip of `frames` analysis frames is long enough for the window.
    pub fn check_clip_len(&self, frames: usize, fps: f64) -> Result<(), ParamError> {
        if frames < self.n_nov {
            return err(format!(
                "the window ({} frames, {:.3} s) is longer than the clip ({} frames, {:.3} s at {} fps); choose a shorter --window",
                self.n_nov,
                self.n_nov as f64 / fps,
                frames,
                frames as f64 / fps,
                fps
            ));
        }
        Ok(())
    }
}

/// Checks levels that are to share one window: at least one, each valid, one distance, and
/// frames of at least one value. Returns the first level.
pub(crate) fn check_levels(levels: &[SegmentParams], dim: usize) -> Result<&SegmentParams, ParamError> {
    let first = levels.first().ok_or_else(|| ParamError::unusable("at least one level is needed"))?;
    for p in levels {
        p.validate()?;
    }
    if levels.iter().any(|p| p.distance != first.distance) {
        return err("all levels must use the same distance");
    }
    if dim == 0 {
        return err("feature frames must have at least one value");
    }
    Ok(first)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn secs(w: f64, f: Option<f64>) -> SegmentOptions {
        SegmentOptions { window: Width::Seconds(w), filter: f.map(Width::Seconds), ..Default::default() }
    }

    #[test]
    fn paper_settings_resolve_as_in_the_script() {
        // recording 1 of the script: 4.8 s / 1.2 s and 2.47 s / 0.63 s at 30 fps
        let p = secs(4.8, Some(1.2)).resolve(30.0).unwrap();
        assert_eq!((p.n_nov, p.n_filt), (144, 35));
        let p = secs(2.47, Some(0.63)).resolve(30.0).unwrap();
        assert_eq!((p.n_nov, p.n_filt), (74, 19));
    }

    #[test]
    fn parity_rules() {
        // 0.5 s at 30 fps = 15 frames: odd window goes up, odd filter stays
        let p = secs(0.5, Some(0.5)).resolve(30.0).unwrap();
        assert_eq!((p.n_nov, p.n_filt), (16, 15));
        // 0.2 s = 6 frames: even filter goes down
        let p = secs(1.0, Some(0.2)).resolve(30.0).unwrap();
        assert_eq!(p.n_filt, 5);
        // 1/30 s = 1 frame and 2/30 s = 2 -> 1 frame: no filter
        assert_eq!(secs(1.0, Some(1.0 / 30.0)).resolve(30.0).unwrap().n_filt, 0);
        assert_eq!(secs(1.0, Some(2.0 / 30.0)).resolve(30.0).unwrap().n_filt, 0);
        assert_eq!(secs(1.0, Some(0.0)).resolve(30.0).unwrap().n_filt, 0);
    }

    #[test]
    fn default_filter_is_a_quarter_window() {
        let p = SegmentOptions::default().resolve(30.0).unwrap();
        assert_eq!((p.n_nov, p.n_filt, p.theta), (240, 59, 0.0));
        let p = SegmentOptions { window: Width::Frames(144), ..Default::default() }.resolve(30.0).unwrap();
        assert_eq!(p.n_filt, 35);
    }

    #[test]
    fn lag_and_flush() {
        let p = SegmentParams::new(144, 35, 6.0).unwrap();
        assert_eq!(p.lag(), 72 + 17 - 1);
        assert_eq!(p.flush_len(), 72 + 18 + 1);
        let p = SegmentParams::new(16, 0, 0.0).unwrap();
        assert_eq!(p.lag(), 7);
        assert_eq!(p.flush_len(), 9);
    }

    #[test]
    fn deserialising_or_setting_fields_by_hand_is_checked() {
        let ok = serde_json::to_string(&SegmentParams::new(16, 3, 0.0).unwrap()).unwrap();
        assert!(serde_json::from_str::<SegmentParams>(&ok).is_ok());
        let bad = ok.replace("\"n_nov\":16", "\"n_nov\":2");
        let e = serde_json::from_str::<SegmentParams>(&bad).unwrap_err().to_string();
        assert!(e.contains("at least 4 frames"), "{e}");
        let mut p = SegmentParams::new(16, 3, 0.0).unwrap();
        p.n_nov = 2;
        assert!(p.validate().is_err());
        p.n_nov = 16;
        p.alpha_nov = f64::NAN;
        assert!(p.validate().is_err());
        assert!(crate::segment::OnlineSegmenter::new(p, 3).is_err());
    }

    #[test]
    fn invalid_parameters_are_errors() {
        assert!(SegmentParams::new(2, 0, 0.0).is_err());
        assert!(SegmentParams::new(15, 0, 0.0).is_err());
        assert!(SegmentParams::new(16, 4, 0.0).is_err());
        assert!(SegmentParams::new(16, 3, f64::NAN).is_err());
        assert!(SegmentParams::new(16, 3, f64::INFINITY).is_err());
        assert!(secs(-1.0, None).resolve(30.0).is_err());
        assert!(secs(f64::NAN, None).resolve(30.0).is_err());
        assert!(secs(1.0, Some(-0.5)).resolve(30.0).is_err());
        assert!(secs(1.0, None).resolve(0.0).is_err());
        assert!(SegmentParams::new(16, 3, 0.0).unwrap().with_alphas(0.0, 2.5).is_err());
        let e = SegmentOptions { window: Width::Frames(75), ..Default::default() }.resolve(30.0).unwrap_err();
        assert!(matches!(&e, ParamError::Range { limit, .. } if limit == "even"), "{e}");
        assert_eq!(e.to_string(), "the novelty kernel width must be even, got 75 frames (use 74 or 76)");
        let p = SegmentParams::new(240, 59, 0.0).unwrap();
        assert!(p.check_clip_len(239, 30.0).is_err());
        assert!(p.check_clip_len(240, 30.0).is_ok());
    }
}
