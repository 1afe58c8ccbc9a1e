//! Segment kinds: segments of the same action grouped, without being told how many kinds
//! there are.
//!
//! - A **descriptor** per segment that ignores where the segment sits and how long it is:
//!   the mean and the spread (standard deviation) of each body-centric feature over the
//!   segment's frames (pose relative to the root, per-coordinate speed, root motion; see
//!   [`crate::method::body`]), the first and last `trim` of the segment left out (the
//!   transitions belong to neither action).
//! - A **distance** between descriptors: root mean square difference.
//! - **How different is "different"** comes from the take itself: each segment's first and
//!   second halves are described separately, and the median distance between two halves of
//!   one action is the scale of a repetition. Two groups are one kind while their average
//!   distance (average linkage) is within `factor` times that scale: by default 1, "no
//!   more different than a segment is from itself" (0.8 to 1.2 give the same kinds on the
//!   labelled takes, see `tests/kinds.rs`). The clustering scales to libraries of 100,000
//!   segments ([`linkage`]).

/// A segment as analysis frames `[start, end)`.
pub type Span = (usize, usize);

/// Settings of the grouping.
#[cfg_attr(feature = "bevy", derive(bevy::reflect::Reflect))]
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

pub mod linkage;

/// Segments clustered exactly at once (their distances take `n^2 / 2` `f32`, 32 MB here);
/// larger sets are clustered from an evenly spread sample (see [`linkage`]).
pub const MAX_EXACT: usize = 4000;

/// Kinds larger than this get as representative the member nearest their centre rather than
/// the one nearest all the others (which costs the square of the kind's size).
const MEDOID_LIMIT: usize = 1000;

/// Mean and standard deviation of each of the `dim` features over frames `a..b` of
/// `features` (`dim` values per frame), trimmed by `trim` at each end; `None` for a segment
/// with no frame left. Stored as `f32`: a library of 100,000 segments keeps them in memory.
pub fn descriptor(features: &[f64], dim: usize, a: usize, b: usize, trim: f64) -> Option<Vec<f32>> {
    let frames = features.len() / dim.max(1);
    let (a, b) = (a.min(frames), b.min(frames));
    if b <= a || dim == 0 {
        return None;
    }
    let cut = ((b - a) as f64 * trim.clamp(0.0, 0.45)).floor() as usize;
    let (a, b) = (a + cut, b - cut);
    let n = (b - a) as f64;
    let mut sum = vec![0.0; 2 * dim];
    for f in a..b {
        for (k, v) in features[f * dim..(f + 1) * dim].iter().enumerate() {
            sum[k] += v;
            sum[dim + k] += v * v;
        }
    }
    let mut out = vec![0f32; 2 * dim];
    for k in 0..dim {
        let mean = sum[k] / n;
        out[k] = mean as f32;
        out[dim + k] = (sum[dim + k] / n - mean * mean).max(0.0).sqrt() as f32;
    }
    Some(out)
}

/// Root mean square difference of two descriptors (in lanes of eight, which the compiler
/// turns into vector instructions: `find` compares a query with every segment of a library).
pub fn distance(x: &[f32], y: &[f32]) -> f64 {
    let n = x.len().min(y.len());
    let (xc, xr) = x[..n].as_chunks::<8>();
    let (yc, yr) = y[..n].as_chunks::<8>();
    let mut lanes = [0f32; 8];
    for (a, b) in xc.iter().zip(yc) {
        for k in 0..8 {
            let d = a[k] - b[k];
            lanes[k] += d * d;
        }
    }
    let tail: f32 = xr.iter().zip(yr).map(|(a, b)| (a - b) * (a - b)).sum();
    let s = lanes.iter().map(|&v| v as f64).sum::<f64>() + tail as f64;
    (s / n.max(1) as f64).sqrt()
}

/// The segments of a take, described: one descriptor per segment (`None` when too short)
/// and the distances between the two halves of each segment (the repetition scale).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Described {
    /// One per segment.
    pub descriptors: Vec<Option<Vec<f32>>>,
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

    /// The distance up to which groups are merged: `factor` times the median distance
    /// between the two halves of a segment.
    pub fn threshold(&self, factor: f64) -> f64 {
        threshold(self.halves.clone(), factor)
    }

    /// Groups the described segments into kinds (`None` when descriptors differ in width:
    /// segments of different skeletons cannot be compared).
    pub fn group(&self, factor: f64) -> Option<Kinds> {
        self.group_with(factor, MAX_EXACT)
    }

    /// [`group`](Self::group), clustering at most `max_exact` segments exactly (the rest
    /// from a sample; see [`linkage`]).
    pub fn group_with(&self, factor: f64, max_exact: usize) -> Option<Kinds> {
        let rows: Vec<Option<&[f32]>> = self.descriptors.iter().map(|d| d.as_deref()).collect();
        group_rows(&rows, self.threshold(factor), max_exact)
    }
}

/// `factor` times the median of `halves` (0 without any).
pub fn threshold(mut halves: Vec<f64>, factor: f64) -> f64 {
    halves.sort_by(f64::total_cmp);
    factor * halves.get(halves.len() / 2).copied().unwrap_or(0.0)
}

/// Kinds of descriptors (`None`: too short to describe) merged up to `threshold`, at most
/// `max_exact` clustered exactly; `None` when the descriptors differ in width.
pub fn group_rows(rows: &[Option<&[f32]>], threshold: f64, max_exact: usize) -> Option<Kinds> {
    let width = rows.iter().flatten().map(|d| d.len()).next();
    if rows.iter().flatten().any(|d| Some(d.len()) != width) {
        return None;
    }
    let kind = renumber(&linkage::cluster(rows, threshold, max_exact));
    Some(Kinds { representative: representatives(&kind, rows), kind, threshold })
}

/// The largest set [`by_pattern`] groups exactly (its distances take `n^2` values).
pub const MAX_PATTERN: usize = 2000;

/// How a descriptor's body moves regardless of how vigorously: the mean per-coordinate speeds
/// (the energy features, `3 * points` after the pose's `3 * points`, see
/// [`crate::method::body`]) scaled to unit length, so the same gesture slow or brisk points the
/// same way and a wave (hands side to side) another way than a raise (hands up and down).
pub fn motion_pattern(desc: &[f32]) -> Option<Vec<f32>> {
    // a descriptor is the means then the spreads of 6 * points + 3 features
    let points = (desc.len() / 2).checked_sub(3)? / 6;
    let e = &desc[3 * points..6 * points];
    let norm = e.iter().map(|v| v * v).sum::<f32>().sqrt();
    (norm > 0.0).then(|| e.iter().map(|v| v / norm).collect())
}

/// Groups vectors by average linkage, cut where the merge distances jump the most (the
/// number of groups follows the set: the largest gap in the dendrogram, Mojena's rule in its
/// simplest form); one group for fewer than three. Exact: `n^2` distances.
pub fn by_pattern(vectors: &[Vec<f32>]) -> Vec<usize> {
    let n = vectors.len();
    if n < 3 {
        return vec![0; n];
    }
    let d = |a: &[f32], b: &[f32]| a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f32>().sqrt() as f64;
    let mut dist: Vec<Vec<f64>> = (0..n).map(|i| (0..n).map(|j| d(&vectors[i], &vectors[j])).collect()).collect();
    let mut members: Vec<Vec<usize>> = (0..n).map(|i| vec![i]).collect();
    let mut alive: Vec<bool> = vec![true; n];
    let mut heights = Vec::with_capacity(n - 1);
    let mut snapshots: Vec<Vec<Vec<usize>>> = Vec::with_capacity(n - 1);
    for _ in 1..n {
        let mut best = (f64::INFINITY, 0, 0);
        for a in (0..n).filter(|&a| alive[a]) {
            for b in (a + 1..n).filter(|&b| alive[b]) {
                if dist[a][b] < best.0 {
                    best = (dist[a][b], a, b);
                }
            }
        }
        let (h, a, b) = best;
        snapshots.push((0..n).filter(|&k| alive[k]).map(|k| members[k].clone()).collect());
        heights.push(h);
        // average linkage: the merged group's distance is the size-weighted mean
        let (na, nb) = (members[a].len() as f64, members[b].len() as f64);
        for k in (0..n).filter(|&k| alive[k] && k != a && k != b) {
            let v = (na * dist[a][k] + nb * dist[b][k]) / (na + nb);
            (dist[a][k], dist[k][a]) = (v, v);
        }
        let moved = std::mem::take(&mut members[b]);
        members[a].extend(moved);
        alive[b] = false;
    }
    // the groups just before the merge after the largest jump in height
    let cut =
        (1..heights.len()).max_by(|&i, &j| (heights[i] - heights[i - 1]).total_cmp(&(heights[j] - heights[j - 1])));
    let groups = cut.map_or_else(|| vec![(0..n).collect()], |i| snapshots[i].clone());
    let mut label = vec![0; n];
    for (g, m) in groups.iter().enumerate() {
        m.iter().for_each(|&i| label[i] = g);
    }
    label
}

/// [`group_rows`] with some segments' kinds given: `given[i]` names segment `i`'s kind (a
/// locomotion class), and only the others are grouped: by how they move ([`motion_pattern`],
/// [`by_pattern`]) when there are at most [`MAX_PATTERN`] of them, else by their descriptors.
pub fn group_rows_given(
    rows: &[Option<&[f32]>],
    given: &[Option<String>],
    threshold: f64,
    max_exact: usize,
) -> Option<Kinds> {
    let free: Vec<usize> = (0..rows.len()).filter(|&i| given.get(i).is_none_or(|g| g.is_none())).collect();
    let free_rows: Vec<Option<&[f32]>> = free.iter().map(|&i| rows[i]).collect();
    let width = rows.iter().flatten().map(|d| d.len()).next();
    if rows.iter().flatten().any(|d| Some(d.len()) != width) {
        return None;
    }
    let patterns: Option<Vec<Vec<f32>>> = free_rows.iter().map(|r| r.and_then(motion_pattern)).collect();
    let grouped = match patterns {
        Some(p) if given.iter().any(|g| g.is_some()) && p.len() <= MAX_PATTERN => by_pattern(&p),
        _ => linkage::cluster(&free_rows, threshold, max_exact),
    };
    // the given classes numbered after the grouped kinds, then everything renumbered
    let offset = grouped.iter().copied().max().map_or(0, |m| m + 1);
    let mut classes: Vec<&String> = given.iter().flatten().collect();
    classes.sort();
    classes.dedup();
    let mut label = vec![0; rows.len()];
    for (k, &i) in free.iter().enumerate() {
        label[i] = grouped[k];
    }
    for (i, g) in given.iter().enumerate() {
        if let Some(g) = g {
            label[i] = offset + classes.binary_search(&g).unwrap_or(0);
        }
    }
    let kind = renumber(&label);
    Some(Kinds { representative: representatives(&kind, rows), kind, threshold })
}

/// The kinds of the segments `[start, end)` (analysis frames) of one take's feature frames.
pub fn kinds(features: &[f64], dim: usize, segments: &[Span], opts: KindOptions) -> Option<Kinds> {
    Described::new(features, dim, segments, opts.trim).group(opts.factor)
}

/// Group numbers renumbered 0.. in order of first occurrence.
fn renumber(label: &[usize]) -> Vec<usize> {
    let mut number = std::collections::HashMap::new();
    label
        .iter()
        .map(|&l| {
            let next = number.len();
            *number.entry(l).or_insert(next)
        })
        .collect()
}

/// For each kind the member nearest the others of its kind (the one nearest the kind's
/// centre in kinds of more than [`MEDOID_LIMIT`]).
fn representatives(kind: &[usize], desc: &[Option<&[f32]>]) -> Vec<usize> {
    let kinds = kind.iter().copied().max().map_or(0, |m| m + 1);
    let mut members = vec![Vec::new(); kinds];
    (0..kind.len()).for_each(|i| members[kind[i]].push(i));
    members
        .iter()
        .map(|m| {
            let rows: Vec<(usize, &[f32])> = m.iter().filter_map(|&i| Some((i, desc[i]?))).collect();
            // the centre stands for "all the others" in large kinds
            let centre: Option<Vec<f32>> = (rows.len() > MEDOID_LIMIT).then(|| {
                let mut c = vec![0f64; rows[0].1.len()];
                rows.iter().for_each(|(_, r)| c.iter_mut().zip(*r).for_each(|(c, &v)| *c += v as f64));
                c.iter().map(|c| (c / rows.len() as f64) as f32).collect()
            });
            let cost = |x: &[f32]| match &centre {
                Some(c) => distance(x, c),
                None => rows.iter().map(|(_, y)| distance(x, y)).sum(),
            };
            rows.iter().map(|&(i, r)| (cost(r), i)).min_by(|a, b| a.0.total_cmp(&b.0)).map_or(m[0], |(_, i)| i)
        })
        .collect()
}

/// The contingency table of two labellings of the same items (`ka x kb` counts, row-major)
/// with its row and column counts.
fn contingency(a: &[usize], b: &[usize]) -> (Vec<f64>, usize, usize) {
    assert_eq!(a.len(), b.len());
    let ka = a.iter().max().map_or(0, |m| m + 1);
    let kb = b.iter().max().map_or(0, |m| m + 1);
    let mut table = vec![0f64; ka * kb];
    for (&x, &y) in a.iter().zip(b) {
        table[x * kb + y] += 1.0;
    }
    (table, ka, kb)
}

/// Adjusted Rand index of two labellings of the same items (1: the same partition, about
/// 0: chance agreement).
pub fn adjusted_rand_index(a: &[usize], b: &[usize]) -> f64 {
    let (table, ka, kb) = contingency(a, b);
    let n = a.len() as f64;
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

/// Normalised mutual information of two labellings of the same items: their mutual
/// information over the mean of their entropies (1: the same partition, 0: independent; 1
/// when both are a single group).
pub fn normalized_mutual_information(a: &[usize], b: &[usize]) -> f64 {
    let (table, ka, kb) = contingency(a, b);
    let n = a.len() as f64;
    let rows: Vec<f64> = (0..ka).map(|i| table[i * kb..(i + 1) * kb].iter().sum()).collect();
    let cols: Vec<f64> = (0..kb).map(|j| (0..ka).map(|i| table[i * kb + j]).sum()).collect();
    let entropy = |c: &[f64]| -> f64 { c.iter().filter(|&&x| x > 0.0).map(|&x| -(x / n) * (x / n).ln()).sum() };
    let (ha, hb) = (entropy(&rows), entropy(&cols));
    let mut mi = 0.0;
    for i in 0..ka {
        for j in 0..kb {
            let x = table[i * kb + j];
            if x > 0.0 {
                mi += x / n * (x * n / (rows[i] * cols[j])).ln();
            }
        }
    }
    if ha + hb < 1e-12 {
        return 1.0;
    }
    (2.0 * mi / (ha + hb)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    /// Two bundles of directions far apart, each a little spread: two groups; fewer than
    /// three vectors are one; a scaled copy points the same way (the pattern has no size).
    #[test]
    fn patterns_group_at_the_largest_gap() {
        let v = |x: f32, y: f32| vec![x, y, 0.0];
        let set = vec![v(1.0, 0.02), v(1.0, -0.03), v(1.0, 0.05), v(0.01, 1.0), v(-0.04, 1.0), v(0.02, 1.0)];
        let g = super::by_pattern(&set);
        assert_eq!(g[0], g[1]);
        assert_eq!(g[1], g[2]);
        assert_eq!(g[3], g[4]);
        assert_eq!(g[4], g[5]);
        assert_ne!(g[0], g[3]);
        assert_eq!(super::by_pattern(&set[..2]), vec![0, 0]);
        // a descriptor of one point: means (pose 3, energy 3, root 3) then spreads
        let mut desc = vec![0f32; 18];
        desc[3..6].copy_from_slice(&[3.0, 0.0, 4.0]);
        let mut brisk = desc.clone();
        brisk[3..6].copy_from_slice(&[6.0, 0.0, 8.0]);
        assert_eq!(super::motion_pattern(&desc), super::motion_pattern(&brisk));
        assert_eq!(super::motion_pattern(&desc).unwrap(), vec![0.6, 0.0, 0.8]);
    }

    use super::*;

    #[test]
    fn the_normalized_mutual_information_of_hand_computed_partitions() {
        assert!((normalized_mutual_information(&[0, 0, 1, 1], &[1, 1, 0, 0]) - 1.0).abs() < 1e-12);
        assert!(normalized_mutual_information(&[0, 0, 1, 1], &[0, 1, 0, 1]).abs() < 1e-12);
        // [0,0,1,1] vs [0,0,1,2]: H(a) = ln 2, H(b) = 1.5 ln 2, I = ln 2, NMI = 2 / 2.5 = 0.8
        assert!((normalized_mutual_information(&[0, 0, 1, 1], &[0, 0, 1, 2]) - 0.8).abs() < 1e-12);
    }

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
