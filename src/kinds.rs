//! Segment kinds: segments of the same action grouped, without being told how many kinds
//! there are.
//!
//! - A **descriptor** per segment that ignores where the segment sits and how long it is:
//!   the mean and the spread (standard deviation) of each body-centric feature over the
//!   segment's frames (pose relative to the root, per-coordinate speed, root motion; see
//!   [`crate::segment::body`]), the first and last `trim` of the segment left out (the
//!   transitions belong to neither action).
//! - A **distance** between descriptors: root mean square difference.
//! - **How different is "different"** comes from the take itself: each segment's first and
//!   second halves are described separately, and the median distance between two halves of
//!   one action is the scale of a repetition. Two groups are one kind while their average
//!   distance (average linkage) is within `factor` times that scale: by default 1, "no
//!   more different than a segment is from itself" (0.8 to 1.2 give the same kinds on the
//!   labelled takes, see `tests/kinds.rs`).

/// A segment as analysis frames `[start, end)`.
pub type Span = (usize, usize);

/// Settings of the grouping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KindOptions {
    /// Fraction of each segment left out at each end (default 0.15).
    pub trim: f64,
    /// Groups are merged while their distance is at most this many times the median
    /// distance between the two halves of a segment (default 1).
    pub factor: f64,
}

impl Default for KindOptions {
    fn default() -> Self {
        KindOptions { trim: 0.15, factor: 1.0 }
    }
}

/// The kinds of a set of segments.
#[derive(Clone, Debug, PartialEq)]
pub struct Kinds {
    /// Kind of each segment, numbered 0.. in order of first occurrence.
    pub kind: Vec<usize>,
    /// For each kind, its representative segment (the one nearest the others of its kind).
    pub representative: Vec<usize>,
    /// The distance up to which groups were merged.
    pub threshold: f64,
}

/// Mean and standard deviation of each of the `dim` features over frames `a..b` of
/// `features` (`dim` values per frame), trimmed by `trim` at each end; `None` for a segment
/// with no frame left.
pub fn descriptor(features: &[f64], dim: usize, a: usize, b: usize, trim: f64) -> Option<Vec<f64>> {
    let frames = features.len() / dim.max(1);
    let (a, b) = (a.min(frames), b.min(frames));
    if b <= a || dim == 0 {
        return None;
    }
    let cut = ((b - a) as f64 * trim.clamp(0.0, 0.45)).floor() as usize;
    let (a, b) = (a + cut, b - cut);
    let n = (b - a) as f64;
    let mut out = vec![0.0; 2 * dim];
    for f in a..b {
        for (k, v) in features[f * dim..(f + 1) * dim].iter().enumerate() {
            out[k] += v;
            out[dim + k] += v * v;
        }
    }
    for k in 0..dim {
        let mean = out[k] / n;
        out[k] = mean;
        out[dim + k] = (out[dim + k] / n - mean * mean).max(0.0).sqrt();
    }
    Some(out)
}

/// Root mean square difference of two descriptors.
pub fn distance(x: &[f64], y: &[f64]) -> f64 {
    let s: f64 = x.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum();
    (s / x.len().max(1) as f64).sqrt()
}

/// The segments of a take, described: one descriptor per segment (`None` when too short)
/// and the distances between the two halves of each segment (the repetition scale).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Described {
    /// One per segment.
    pub descriptors: Vec<Option<Vec<f64>>>,
    /// One per segment long enough to be halved.
    pub halves: Vec<f64>,
}

impl Described {
    /// Describes the segments `[start, end)` (analysis frames) of one take's feature frames.
    pub fn new(features: &[f64], dim: usize, segments: &[Span], trim: f64) -> Self {
        Described {
            descriptors: segments.iter().map(|&(a, b)| descriptor(features, dim, a, b, trim)).collect(),
            halves: segments
                .iter()
                .filter_map(|&(a, b)| {
                    let m = a + (b - a) / 2;
                    Some(distance(&descriptor(features, dim, a, m, trim)?, &descriptor(features, dim, m, b, trim)?))
                })
                .collect(),
        }
    }

    /// Appends another take's segments (kinds across a library are formed over all of them).
    pub fn extend(&mut self, other: Described) {
        self.descriptors.extend(other.descriptors);
        self.halves.extend(other.halves);
    }

    /// Groups the described segments into kinds (`None` for more than [`MAX_SEGMENTS`], or
    /// descriptors of different widths).
    pub fn group(&self, factor: f64) -> Option<Kinds> {
        let n = self.descriptors.len();
        let width = self.descriptors.iter().flatten().map(Vec::len).next();
        if n > MAX_SEGMENTS || self.descriptors.iter().flatten().any(|d| Some(d.len()) != width) {
            return None;
        }
        let mut halves = self.halves.clone();
        halves.sort_by(f64::total_cmp);
        let threshold = factor * halves.get(halves.len() / 2).copied().unwrap_or(0.0);
        let kind = average_linkage(&self.descriptors, threshold);
        Some(Kinds { representative: representatives(&kind, &self.descriptors), kind, threshold })
    }
}

/// The kinds of the segments `[start, end)` (analysis frames) of one take's feature frames
/// (`None` for more than [`MAX_SEGMENTS`]).
pub fn kinds(features: &[f64], dim: usize, segments: &[Span], opts: KindOptions) -> Option<Kinds> {
    Described::new(features, dim, segments, opts.trim).group(opts.factor)
}

/// Most segments grouped at once: the distance matrix is `n * n` values.
pub const MAX_SEGMENTS: usize = 4000;

/// Agglomerative clustering, average linkage, merging while the nearest two groups are
/// within `threshold`. Segments without a descriptor are kinds of their own. The group
/// distances are kept in a matrix updated at each merge (Lance-Williams), so `n` segments
/// take `n^2` memory and at most `n^3` simple steps.
fn average_linkage(desc: &[Option<Vec<f64>>], threshold: f64) -> Vec<usize> {
    let n = desc.len();
    let mut d = vec![f64::INFINITY; n * n];
    for i in 0..n {
        for j in i + 1..n {
            if let (Some(x), Some(y)) = (&desc[i], &desc[j]) {
                let v = distance(x, y);
                d[i * n + j] = v;
                d[j * n + i] = v;
            }
        }
    }
    let mut size = vec![1usize; n];
    let mut alive = vec![true; n];
    let mut owner: Vec<usize> = (0..n).collect();
    loop {
        let mut best: Option<(f64, usize, usize)> = None;
        for i in (0..n).filter(|&i| alive[i]) {
            for j in (i + 1..n).filter(|&j| alive[j]) {
                let v = d[i * n + j];
                if v <= threshold && best.is_none_or(|(x, _, _)| v < x) {
                    best = Some((v, i, j));
                }
            }
        }
        let Some((_, i, j)) = best else { break };
        // j joins i; the distance of any group k to the union is the size-weighted mean
        let (si, sj) = (size[i] as f64, size[j] as f64);
        for k in (0..n).filter(|&k| alive[k] && k != i && k != j) {
            let v = (si * d[k * n + i] + sj * d[k * n + j]) / (si + sj);
            d[k * n + i] = v;
            d[i * n + k] = v;
        }
        size[i] += size[j];
        alive[j] = false;
        owner.iter_mut().filter(|o| **o == j).for_each(|o| *o = i);
    }
    // kinds numbered by first occurrence
    let mut number = vec![usize::MAX; n];
    let mut next = 0;
    owner
        .iter()
        .map(|&o| {
            if number[o] == usize::MAX {
                number[o] = next;
                next += 1;
            }
            number[o]
        })
        .collect()
}

fn representatives(kind: &[usize], desc: &[Option<Vec<f64>>]) -> Vec<usize> {
    let kinds = kind.iter().copied().max().map_or(0, |m| m + 1);
    (0..kinds)
        .map(|k| {
            let members: Vec<usize> = (0..kind.len()).filter(|&i| kind[i] == k).collect();
            let cost = |i: usize| -> f64 {
                members
                    .iter()
                    .map(|&j| match (&desc[i], &desc[j]) {
                        (Some(x), Some(y)) => distance(x, y),
                        _ => 0.0,
                    })
                    .sum()
            };
            *members.iter().min_by(|&&i, &&j| cost(i).total_cmp(&cost(j))).expect("a kind has members")
        })
        .collect()
}

/// Adjusted Rand index of two labellings of the same items (1: the same partition, about
/// 0: chance agreement).
pub fn adjusted_rand_index(a: &[usize], b: &[usize]) -> f64 {
    assert_eq!(a.len(), b.len());
    let n = a.len() as f64;
    let ka = a.iter().max().map_or(0, |m| m + 1);
    let kb = b.iter().max().map_or(0, |m| m + 1);
    let mut table = vec![0f64; ka * kb];
    for (&x, &y) in a.iter().zip(b) {
        table[x * kb + y] += 1.0;
    }
    let c2 = |x: f64| x * (x - 1.0) / 2.0;
    let sum_cells: f64 = table.iter().map(|&x| c2(x)).sum();
    let rows: f64 = (0..ka).map(|i| c2(table[i * kb..(i + 1) * kb].iter().sum())).sum();
    let cols: f64 = (0..kb).map(|j| c2((0..ka).map(|i| table[i * kb + j]).sum())).sum();
    let expected = rows * cols / c2(n);
    let max = (rows + cols) / 2.0;
    if (max - expected).abs() < 1e-12 {
        return 1.0; // both labellings trivial (one group, or all singletons): identical
    }
    (sum_cells - expected) / (max - expected)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_adjusted_rand_index_of_hand_counted_partitions() {
        assert_eq!(adjusted_rand_index(&[0, 0, 1, 1], &[5, 5, 3, 3].map(|x: usize| x - 3)), 1.0);
        // a = {0,1},{2,3}; b = {0,2},{1,3}: the pairs agree no more than chance, ARI -0.5
        assert!((adjusted_rand_index(&[0, 0, 1, 1], &[0, 1, 0, 1]) + 0.5).abs() < 1e-12);
        // sklearn's example: [0,0,1,1] vs [0,0,1,2] gives 0.5714...
        assert!((adjusted_rand_index(&[0, 0, 1, 1], &[0, 0, 1, 2]) - 4.0 / 7.0).abs() < 1e-12);
    }

    /// Three actions as 2-feature frames, the first repeated: its two occurrences are one
    /// kind, the others their own.
    #[test]
    fn a_repeated_action_is_one_kind() {
        let mut f = Vec::new();
        let mut segs = Vec::new();
        let actions = [(0.0, 1.0), (3.0, 0.2), (0.0, 1.0), (-2.0, 3.0)];
        for (k, &(level, swing)) in actions.iter().enumerate() {
            let start = f.len() / 2;
            for t in 0..90 {
                let x = (t as f64 * 0.4 + k as f64).sin();
                f.extend([level + swing * x, level - 0.5 * swing * x]);
            }
            segs.push((start, f.len() / 2));
        }
        let k = kinds(&f, 2, &segs, KindOptions::default()).unwrap();
        assert_eq!(k.kind, [0, 1, 0, 2]);
        assert_eq!(k.representative.len(), 3);
        assert!(k.threshold > 0.0);
    }
}
