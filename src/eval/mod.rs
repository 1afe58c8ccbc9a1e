//! Scoring boundaries against human labels, exactly as `docs/EVALUATION.md`
//! defines it: one-to-one matching at a tolerance (precision, recall, F1), segment covering
//! (TSSB), and the median offset of the matched pairs.
//!
//! [`labels`] reads the label formats (the Zhou/HACA file, per-frame or per-block label
//! files, plain lists of boundary times).

pub mod crops;
pub mod feet;
pub mod kinds;
pub mod labels;

use serde::Serialize;

/// Precision, recall and F1 at one tolerance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Match {
    /// Tolerance in seconds.
    pub tolerance: f64,
    /// Matched pairs.
    pub tp: usize,
    /// `tp / #predicted` (0 when nothing is predicted).
    pub precision: f64,
    /// `tp / #true` (1 when there is nothing to find and nothing was predicted).
    pub recall: f64,
    /// `2 P R / (P + R)` (0 when both are 0).
    pub f1: f64,
    /// Median of `predicted - true` over the matched pairs, seconds (`None` without pairs).
    pub median_offset: Option<f64>,
}

/// Every score of one take.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scores {
    /// Duration the scores are computed over, seconds.
    pub duration: f64,
    /// Predicted boundaries used (inside `(0, duration)`, sorted, duplicates removed).
    pub predicted: Vec<f64>,
    /// True boundaries.
    pub truth: Vec<f64>,
    /// One entry per tolerance, in the order asked.
    pub matches: Vec<Match>,
    /// Segment covering in 0..1.
    pub covering: f64,
}

/// Boundaries strictly inside `(0, duration)`, sorted, exact duplicates removed.
pub fn clean(boundaries: &[f64], duration: f64) -> Vec<f64> {
    let mut v: Vec<f64> = boundaries.iter().copied().filter(|&b| b.is_finite() && b > 0.0 && b < duration).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The pairs `(predicted index, true index)` taken greedily by distance at `tol`
/// (ties by predicted index, then true index), each boundary used at most once.
pub fn match_pairs(predicted: &[f64], truth: &[f64], tol: f64) -> Vec<(usize, usize)> {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (i, &p) in predicted.iter().enumerate() {
        for (j, &t) in truth.iter().enumerate() {
            let d = (p - t).abs();
            if d <= tol {
                pairs.push((d, i, j));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let (mut used_p, mut used_t) = (vec![false; predicted.len()], vec![false; truth.len()]);
    let mut out = Vec::new();
    for (_, i, j) in pairs {
        if !used_p[i] && !used_t[j] {
            used_p[i] = true;
            used_t[j] = true;
            out.push((i, j));
        }
    }
    out
}

/// Precision, recall, F1 and median offset at tolerance `tol` (boundaries already cleaned).
pub fn match_at(predicted: &[f64], truth: &[f64], tol: f64) -> Match {
    let pairs = match_pairs(predicted, truth, tol);
    let tp = pairs.len();
    let precision = if predicted.is_empty() { 0.0 } else { tp as f64 / predicted.len() as f64 };
    // a take with one segment and no prediction is found perfectly
    let recall =
        if truth.is_empty() { if predicted.is_empty() { 1.0 } else { 0.0 } } else { tp as f64 / truth.len() as f64 };
    let precision = if truth.is_empty() && predicted.is_empty() { 1.0 } else { precision };
    let f1 = if precision + recall > 0.0 { 2.0 * precision * recall / (precision + recall) } else { 0.0 };
    let mut offsets: Vec<f64> = pairs.iter().map(|&(i, j)| predicted[i] - truth[j]).collect();
    Match { tolerance: tol, tp, precision, recall, f1, median_offset: median(&mut offsets) }
}

/// The median of `v` (mean of the middle two for an even count), `None` when empty.
pub fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 })
}

/// Segment covering: for each true segment `A`, its best Jaccard overlap with a predicted
/// segment, weighted by `|A|`, summed, over the duration.
pub fn covering(predicted: &[f64], truth: &[f64], duration: f64) -> f64 {
    if duration <= 0.0 {
        return 0.0;
    }
    let cuts = |b: &[f64]| {
        let mut e = Vec::with_capacity(b.len() + 2);
        e.push(0.0);
        e.extend_from_slice(b);
        e.push(duration);
        e
    };
    let (p, t) = (cuts(predicted), cuts(truth));
    let mut total = 0.0;
    for a in t.windows(2) {
        let mut best: f64 = 0.0;
        for b in p.windows(2) {
            let inter = (a[1].min(b[1]) - a[0].max(b[0])).max(0.0);
            if inter > 0.0 {
                let union = a[1].max(b[1]) - a[0].min(b[0]);
                best = best.max(inter / union);
            }
        }
        total += (a[1] - a[0]) * best;
    }
    total / duration
}

/// Scores predicted against true boundaries (seconds) over `duration`, at each tolerance.
pub fn score(predicted: &[f64], truth: &[f64], duration: f64, tolerances: &[f64]) -> Scores {
    let predicted = clean(predicted, duration);
    let truth = clean(truth, duration);
    Scores {
        duration,
        matches: tolerances.iter().map(|&t| match_at(&predicted, &truth, t)).collect(),
        covering: covering(&predicted, &truth, duration),
        predicted,
        truth,
    }
}

/// Tolerances reported by default, seconds.
pub const DEFAULT_TOLERANCES: [f64; 2] = [0.5, 1.0];

/// The plain mean of each figure over several takes (EVALUATION.md: "a figure over several
/// takes is the plain mean of the per-take figures").
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MeanScores {
    /// Number of takes.
    pub takes: usize,
    /// Per tolerance: mean precision, recall and F1 (tp is the sum; the offset the median of
    /// the per-take medians).
    pub matches: Vec<Match>,
    /// Mean covering.
    pub covering: f64,
    /// Mean number of predicted and of true boundaries per take.
    pub predicted_per_take: f64,
    /// Mean number of true boundaries per take.
    pub truth_per_take: f64,
}

/// Means over takes (all scored at the same tolerances). `None` for no takes.
pub fn mean(all: &[Scores]) -> Option<MeanScores> {
    let first = all.first()?;
    let n = all.len() as f64;
    let matches = (0..first.matches.len())
        .map(|k| {
            let m = |f: fn(&Match) -> f64| all.iter().map(|s| f(&s.matches[k])).sum::<f64>() / n;
            let mut offs: Vec<f64> = all.iter().filter_map(|s| s.matches[k].median_offset).collect();
            Match {
                tolerance: first.matches[k].tolerance,
                tp: all.iter().map(|s| s.matches[k].tp).sum(),
                precision: m(|x| x.precision),
                recall: m(|x| x.recall),
                f1: m(|x| x.f1),
                median_offset: median(&mut offs),
            }
        })
        .collect();
    Some(MeanScores {
        takes: all.len(),
        matches,
        covering: all.iter().map(|s| s.covering).sum::<f64>() / n,
        predicted_per_take: all.iter().map(|s| s.predicted.len() as f64).sum::<f64>() / n,
        truth_per_take: all.iter().map(|s| s.truth.len() as f64).sum::<f64>() / n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn the_hand_checked_case_of_evaluation_md() {
        let s = score(&[10.4, 25.0], &[10.0, 20.0], 30.0, &[0.5, 1.0]);
        for m in &s.matches {
            assert_eq!(m.tp, 1);
            assert!(close(m.precision, 0.5) && close(m.recall, 0.5) && close(m.f1, 0.5));
            assert!(close(m.median_offset.unwrap(), 0.4));
        }
        let expect = (10.0 * (10.0 / 10.4) + 10.0 * (9.6 / 15.0) + 10.0 * 0.5) / 30.0;
        assert!(close(s.covering, expect), "{} vs {expect}", s.covering);
        assert!((s.covering - 0.700).abs() < 1e-3);
    }

    #[test]
    fn nothing_predicted() {
        let s = score(&[], &[10.0, 25.0], 30.0, &[1.0]);
        assert_eq!((s.matches[0].tp, s.matches[0].precision, s.matches[0].f1), (0, 0.0, 0.0));
        // one predicted segment, the whole take: each true segment's Jaccard is |A| / 30, so
        // covering = sum |A|^2 / 30^2 (EVALUATION.md's shortcut "longest true segment /
        // duration" does not follow from its own definition: 0.5 here)
        assert!(close(s.covering, (100.0 + 225.0 + 25.0) / 900.0));
    }

    #[test]
    fn a_perfect_match() {
        let s = score(&[5.0, 12.0], &[5.0, 12.0], 20.0, &[0.5]);
        assert_eq!(s.matches[0].f1, 1.0);
        assert_eq!(s.matches[0].median_offset, Some(0.0));
        assert!(close(s.covering, 1.0));
    }

    #[test]
    fn one_miss_and_one_extra() {
        // truth 5, 12, 16; predicted 5.2, 12.1 (16 missed) and 2 (extra)
        let s = score(&[2.0, 12.1, 5.2], &[5.0, 12.0, 16.0], 20.0, &[0.5]);
        let m = s.matches[0];
        assert_eq!(m.tp, 2);
        assert!(close(m.precision, 2.0 / 3.0) && close(m.recall, 2.0 / 3.0) && close(m.f1, 2.0 / 3.0));
        // offsets 0.2 and 0.1: median 0.15
        assert!(close(m.median_offset.unwrap(), 0.15));
        assert_eq!(s.predicted, vec![2.0, 5.2, 12.1]);
    }

    #[test]
    fn offsets_at_the_tolerance_edge() {
        // exactly at the tolerance counts; just past it does not (values exact in binary)
        assert_eq!(match_at(&[10.5], &[10.0], 0.5).tp, 1);
        assert_eq!(match_at(&[10.5], &[10.0], 0.25).tp, 0);
        assert_eq!(match_at(&[11.0], &[10.0], 1.0).tp, 1);
        assert_eq!(match_at(&[11.0625], &[10.0], 1.0).tp, 0);
    }

    #[test]
    fn greedy_one_to_one_by_distance() {
        // two predictions near one truth: only the nearer one matches
        let m = match_at(&[9.6, 10.1], &[10.0], 1.0);
        assert_eq!((m.tp, m.precision), (1, 0.5));
        assert!(close(m.median_offset.unwrap(), 0.1));
        // the nearer pair wins even if that leaves another truth unmatched: 10.6 takes 11.0
        // (0.4) first, then 10.0 is 0.6 away from 10.6 (used): no second match
        assert_eq!(match_pairs(&[10.6], &[10.0, 11.0], 1.0), vec![(0, 1)]);
        // ties by predicted index, then true index
        assert_eq!(match_pairs(&[10.0, 12.0], &[11.0], 1.0), vec![(0, 0)]);
    }

    #[test]
    fn edges_and_duplicates_are_dropped() {
        assert_eq!(clean(&[0.0, 3.0, 3.0, 30.0, 31.0, -1.0, 2.0], 30.0), vec![2.0, 3.0]);
    }

    #[test]
    fn means_are_plain_means() {
        let a = score(&[5.0], &[5.0], 10.0, &[1.0]);
        let b = score(&[], &[5.0], 10.0, &[1.0]);
        let m = mean(&[a, b]).unwrap();
        assert_eq!(m.takes, 2);
        assert!(close(m.matches[0].f1, 0.5));
        assert!(close(m.covering, (1.0 + 0.5) / 2.0));
        assert!(mean(&[]).is_none());
    }
}
