//! How well segment kinds agree with labelled actions, frame by frame: the adjusted Rand
//! index of kinds against actions, with the true boundaries (the grouping alone) and with
//! the project's own (boundaries and grouping together), and per action the share of its
//! frames in its majority kind.

use super::labels::Truth;
use crate::kinds::{KindOptions, Span, adjusted_rand_index, kinds, normalized_mutual_information};
use serde::Serialize;

/// Kind scores of one take.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct KindScores {
    /// ARI of the kinds of the true segments against the actions.
    pub ari_true_boundaries: f64,
    /// ARI of the kinds of the predicted segments against the actions (`None` without them).
    pub ari_own_boundaries: Option<f64>,
    /// Normalised mutual information of the kinds of the true segments and the actions.
    pub nmi_true_boundaries: f64,
    /// The same with the predicted segments (`None` without them).
    pub nmi_own_boundaries: Option<f64>,
    /// Per action (by name): the share of its frames in the kind that holds most of them
    /// (predicted segments when given, else the true ones).
    pub majority_share: Vec<(String, f64)>,
}

/// Segments `[start, end)` from boundaries (frames) over `frames` frames; boundaries outside
/// the clip or repeated are dropped.
pub fn spans(bounds: &[usize], frames: usize) -> Vec<Span> {
    let mut edges = vec![0];
    edges.extend(bounds.iter().copied().filter(|&b| b > 0 && b < frames));
    edges.push(frames);
    edges.dedup();
    edges.windows(2).map(|w| (w[0], w[1])).collect()
}

/// A label per frame from one label per segment.
pub fn per_frame(spans: &[Span], labels: &[usize]) -> Vec<usize> {
    spans.iter().zip(labels).flat_map(|(&(a, b), &l)| std::iter::repeat_n(l, b - a)).collect()
}

/// The labelled actions numbered by name (in order of first occurrence): the names, and the
/// number of each labelled segment's action.
pub fn action_ids(truth: &Truth) -> (Vec<&str>, Vec<usize>) {
    let mut names: Vec<&str> = Vec::new();
    let ids = truth
        .actions
        .iter()
        .map(|a| {
            names.iter().position(|n| n == a).unwrap_or_else(|| {
                names.push(a);
                names.len() - 1
            })
        })
        .collect();
    (names, ids)
}

/// The labelled segments as analysis frames at `fps` over a clip of `frames` frames.
pub fn label_spans(truth: &Truth, fps: f64, frames: usize) -> Vec<Span> {
    let bounds: Vec<usize> = truth.boundaries.iter().map(|t| (t * fps).round().max(0.0) as usize).collect();
    spans(&bounds, frames)
}

/// Scores the kinds of one take whose labels name an action per segment (`None` when they
/// do not, or when kinds cannot be formed). `features` are the take's body-centric feature
/// frames (`dim` values each) at `fps`; `own` the predicted segments with their kinds.
pub fn kind_scores(
    features: &[f64],
    dim: usize,
    fps: f64,
    truth: &Truth,
    own: Option<(&[Span], &[usize])>,
) -> Option<KindScores> {
    let frames = features.len() / dim.max(1);
    if frames == 0 || truth.actions.len() != truth.boundaries.len() + 1 {
        return None;
    }
    let (names, ids) = action_ids(truth);
    let true_spans = label_spans(truth, fps, frames);
    if true_spans.len() != ids.len() {
        return None; // labels past the clip's end: not comparable
    }
    let actions = per_frame(&true_spans, &ids);
    let k = kinds(features, dim, &true_spans, KindOptions::default())?;
    let true_kinds = per_frame(&true_spans, &k.kind);
    let ari_true_boundaries = adjusted_rand_index(&true_kinds, &actions);
    let nmi_true_boundaries = normalized_mutual_information(&true_kinds, &actions);
    let (ari_own_boundaries, nmi_own_boundaries, shown) = match own {
        Some((s, kinds)) if s.last().map(|x| x.1) == Some(frames) => {
            let f = per_frame(s, kinds);
            (Some(adjusted_rand_index(&f, &actions)), Some(normalized_mutual_information(&f, &actions)), f)
        }
        _ => (None, None, true_kinds),
    };
    let kinds_n = shown.iter().max().map_or(0, |m| m + 1);
    let majority_share = names
        .iter()
        .enumerate()
        .map(|(a, name)| {
            let mut count = vec![0usize; kinds_n];
            let mut total = 0;
            for (&x, &y) in actions.iter().zip(&shown) {
                if x == a {
                    count[y] += 1;
                    total += 1;
                }
            }
            let best = count.iter().copied().max().unwrap_or(0);
            (name.to_string(), if total > 0 { best as f64 / total as f64 } else { 0.0 })
        })
        .collect();
    Some(KindScores {
        ari_true_boundaries,
        ari_own_boundaries,
        nmi_true_boundaries,
        nmi_own_boundaries,
        majority_share,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repeated_action_scores_one_when_its_kinds_are_right() {
        // two actions as one feature, A B A, 30 frames each at 10 fps: A swings 0-1, B 5-6
        let f: Vec<f64> = (0..90).map(|i| (i % 2) as f64 + if (30..60).contains(&i) { 5.0 } else { 0.0 }).collect();
        let truth = Truth {
            take: "t".into(),
            boundaries: vec![3.0, 6.0],
            duration: Some(9.0),
            actions: vec!["a".into(), "b".into(), "a".into()],
        };
        let s = kind_scores(&f, 1, 10.0, &truth, None).unwrap();
        assert_eq!(s.ari_true_boundaries, 1.0);
        assert!((s.nmi_true_boundaries - 1.0).abs() < 1e-12);
        assert_eq!(s.majority_share, vec![("a".to_string(), 1.0), ("b".to_string(), 1.0)]);
        // predicted segments that split b in two kinds: half of b in its majority kind
        let own = [(0, 30), (30, 45), (45, 60), (60, 90)];
        let s = kind_scores(&f, 1, 10.0, &truth, Some((&own, &[0, 1, 2, 0]))).unwrap();
        assert!(s.ari_own_boundaries.unwrap() < 1.0);
        assert!(s.nmi_own_boundaries.unwrap() < 1.0 && s.nmi_own_boundaries.unwrap() > 0.5);
        assert_eq!(s.majority_share[1], ("b".to_string(), 0.5));
        let unnamed = Truth { actions: Vec::new(), ..truth };
        assert!(kind_scores(&f, 1, 10.0, &unnamed, None).is_none());
    }
}
