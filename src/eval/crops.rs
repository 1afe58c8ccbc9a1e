//! Crops of labelled takes as more evaluation data.
//!
//! Every contiguous crop of a take, with its labels cropped, is a take of another length:
//! a rule that depends on how long the take is (a window that is a fraction of it, say)
//! scores differently on its crops, while one that follows the motion does not. Crops start
//! every `step` seconds and are `min`, `min + step`, ... up to `max` seconds long. A true
//! boundary within [`EDGE_MARGIN`] of a crop's edge is dropped: the crop's edge already cuts
//! there.

use super::labels::Truth;

/// True boundaries closer than this to a crop's edge are dropped, seconds.
pub const EDGE_MARGIN: f64 = 1.0;

/// Most crops [`crop_spans`] makes for one take.
pub const MAX_CROPS: usize = 100_000;

/// Crop lengths and starts: `MIN:MAX:STEP`, seconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CropSpec {
    /// Shortest crop.
    pub min: f64,
    /// Longest crop.
    pub max: f64,
    /// Step of both the lengths and the starts.
    pub step: f64,
}

/// Why crops cannot be made: a spec that is not `MIN:MAX:STEP`, or too many crops.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CropError {
    /// A part of the spec is not a number.
    #[error("'{0}' is not a number")]
    NotANumber(String),
    /// The spec has not three parts.
    #[error("expected MIN:MAX:STEP in seconds, got '{0}'")]
    Shape(String),
    /// The lengths or the step are out of range.
    #[error("expected 0 < MIN <= MAX and STEP >= 0.1 s, got '{0}'")]
    Range(String),
    /// More crops than [`MAX_CROPS`].
    #[error("more than {MAX_CROPS} crops of a {0:.1} s take: use a larger step")]
    TooMany(f64),
}

impl std::str::FromStr for CropSpec {
    type Err = CropError;
    fn from_str(s: &str) -> Result<Self, CropError> {
        let n: Vec<f64> = s
            .split(':')
            .map(|p| p.trim().parse::<f64>().map_err(|_| CropError::NotANumber(p.to_string())))
            .collect::<Result<_, _>>()?;
        let [min, max, step] = n[..] else {
            return Err(CropError::Shape(s.to_string()));
        };
        if !(min.is_finite() && max.is_finite() && step.is_finite() && min > 0.0 && max >= min && step >= 0.1) {
            return Err(CropError::Range(s.to_string()));
        }
        Ok(CropSpec { min, max, step })
    }
}

/// The crops `(start, end)` of a take of `duration` seconds, shortest first, then by start;
/// an error past [`MAX_CROPS`].
pub fn crop_spans(duration: f64, spec: CropSpec) -> Result<Vec<(f64, f64)>, CropError> {
    let mut out = Vec::new();
    // counted in whole steps so that rounding never adds or loses a crop
    let lengths = ((spec.max - spec.min) / spec.step + 1e-9).floor() as usize;
    for i in 0..=lengths {
        let len = spec.min + i as f64 * spec.step;
        if len > duration + 1e-9 {
            break;
        }
        let starts = ((duration - len) / spec.step + 1e-9).floor() as usize;
        if out.len() + starts + 1 > MAX_CROPS {
            return Err(CropError::TooMany(duration));
        }
        out.extend((0..=starts).map(|k| (k as f64 * spec.step, k as f64 * spec.step + len)));
    }
    Ok(out)
}

/// The labels of the crop `[start, end)` of a take, in the crop's time: boundaries inside it
/// and at least [`EDGE_MARGIN`] from its edges, the actions of the segments that remain (the
/// action at each remaining segment's middle), and the crop's length as the duration.
pub fn crop_truth(truth: &Truth, start: f64, end: f64) -> Truth {
    let boundaries: Vec<f64> = truth
        .boundaries
        .iter()
        .filter(|&&b| b >= start + EDGE_MARGIN && b <= end - EDGE_MARGIN)
        .map(|b| b - start)
        .collect();
    let actions = if truth.actions.len() == truth.boundaries.len() + 1 {
        let mut edges = vec![0.0];
        edges.extend(&boundaries);
        edges.push(end - start);
        edges
            .windows(2)
            .map(|w| {
                let mid = start + (w[0] + w[1]) / 2.0;
                truth.actions[truth.boundaries.iter().filter(|&&b| b <= mid).count()].clone()
            })
            .collect()
    } else {
        Vec::new()
    };
    Truth {
        take: format!("{}@{:.0}+{:.0}", truth.take, start, end - start),
        boundaries,
        duration: Some(end - start),
        actions,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(s: &str) -> CropSpec {
        s.parse().unwrap()
    }

    #[test]
    fn crops_of_a_take_by_hand() {
        // 38 s, crops of 15 to 40 s every 5 s: 15 s at 0..=20 (5), 20 s at 0..=15 (4), 25 s (3),
        // 30 s (2), 35 s (1), none of 40 s
        let c = crop_spans(38.0, spec("15:40:5")).unwrap();
        assert_eq!(c.len(), 15);
        assert_eq!(c[0], (0.0, 15.0));
        assert_eq!(c[4], (20.0, 35.0));
        assert_eq!(c[14], (0.0, 35.0));
        assert!(c.iter().all(|&(s, e)| s >= 0.0 && e <= 38.0 && e - s >= 15.0));
        // a take shorter than the shortest crop has none
        assert!(crop_spans(10.0, spec("15:40:5")).unwrap().is_empty());
        // an exact fit is kept: 20 s with 20 s crops
        assert_eq!(crop_spans(20.0, spec("20:20:5")).unwrap(), vec![(0.0, 20.0)]);
    }

    #[test]
    fn bad_specs_and_too_many_crops_are_refused() {
        for bad in ["15:40", "15:10:5", "0:10:5", "15:40:0", "a:b:c", "15:40:5:1"] {
            assert!(bad.parse::<CropSpec>().is_err(), "{bad}");
        }
        let e = crop_spans(1e6, spec("1:100:0.1")).unwrap_err();
        assert!(e.to_string().contains("more than"), "{e}");
    }

    #[test]
    fn labels_are_cropped_and_shifted() {
        let truth = Truth {
            take: "t".into(),
            boundaries: vec![4.6, 9.6, 16.5, 20.8],
            duration: Some(30.0),
            actions: ["walk", "jump", "walk", "punch", "walk"].iter().map(|s| s.to_string()).collect(),
        };
        // crop 5..20: 4.6 is outside, 9.6 and 16.5 inside, 20.8 outside
        let c = crop_truth(&truth, 5.0, 20.0);
        assert_eq!(c.duration, Some(15.0));
        assert!((c.boundaries[0] - 4.6).abs() < 1e-12 && (c.boundaries[1] - 11.5).abs() < 1e-12);
        assert_eq!(c.actions, vec!["jump", "walk", "punch"]);
        assert_eq!(c.take, "t@5+15");
        // crop 10..20: 9.6 is 0.4 s before the start (out), 16.5 in; crop 0..17: 16.5 is 0.5 s
        // from the end, dropped, and its two segments become one (the action at the middle)
        assert_eq!(crop_truth(&truth, 10.0, 20.0).boundaries.len(), 1);
        let c = crop_truth(&truth, 0.0, 17.0);
        assert_eq!(c.boundaries.len(), 2);
        assert_eq!(c.actions, vec!["walk", "jump", "walk"]);
    }
}
