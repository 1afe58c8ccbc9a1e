//! The offline variant (ALGORITHM.md section 5): the whole clip at once, with the padded
//! corners filled by averages instead of zeros, so the clip's edges make no false peaks.
//!
//! Only the band `|i - j| < n_nov` of the distance matrix is ever touched by the kernel. The
//! sums over the pairs inside the clip take the diagonal form ([`super::blocks`]: `O(n_nov)`
//! work per window and no band kept), and the pairs with a padded frame come in closed form
//! from the corner blocks' means. [`DistanceBand`] and [`segment_offline_band`] keep the band
//! form (the band times the kernel as a matrix product, memory `O(m * n_nov)`): the same
//! result up to rounding, for callers that have a band, and a second implementation for the
//! tests.

use super::blocks::{Job, clip_pairs_novelty};
use super::gemm::{View, gemm};
use super::kernel::{Checkerboard, filter_kernel, novelty_kernel};
use super::lanes::{distances_to, squared_norm};
use super::online::{LevelResult, NoveltyPeak, clip_too_short};
use super::params::{Distance, ParamError, SegmentParams};

/// The band of a clip's distance matrix: `d(i, i + k)` for `k < width`.
#[derive(Clone, Debug)]
pub struct DistanceBand {
    m: usize,
    width: usize,
    /// `m * width`, `band[i * width + k] = d(i, i + k)` (0 past the clip's end).
    band: Vec<f64>,
}

impl DistanceBand {
    /// Computes the band of width `width` (the largest `n_nov` it will serve) of the
    /// distances between the feature frames (`m * dim` values).
    pub fn new(features: &[f64], dim: usize, width: usize, kind: Distance) -> Self {
        let m = features.len() / dim.max(1);
        let mut band = vec![0.0; m * width];
        // each row of the band is one vector pass (bit-identical to the scalar distance)
        let (rows, norms) = by_coordinate(m, dim, |i| &features[i * dim..(i + 1) * dim]);
        for i in 0..m {
            let count = (width - 1).min(m - 1 - i);
            if count == 0 {
                continue;
            }
            let a = &features[i * dim..(i + 1) * dim];
            let out = &mut band[i * width + 1..i * width + 1 + count];
            distances_to(kind, a, norms[i], &rows[i + 1..], m, &norms[i + 1..], out);
        }
        DistanceBand { m, width, band }
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.m
    }

    /// `d(i, j)` for `|i - j| < width`.
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        debug_assert!(b - a < self.width);
        self.band[a * self.width + (b - a)]
    }

    /// Mean of the square block `[start, start + len)^2` (all entries, diagonal included).
    fn block_mean(&self, start: usize, len: usize) -> f64 {
        let mut sum = 0.0;
        for i in start..start + len {
            for j in start..start + len {
                sum += self.get(i, j);
            }
        }
        sum / (len * len) as f64
    }
}

/// Segments a whole clip offline from its feature frames (`frames * dim` values).
pub fn segment_offline(
    features: &[f64],
    dim: usize,
    params: SegmentParams,
    want_curve: bool,
) -> Result<LevelResult, ParamError> {
    params.validate()?;
    let m = features.len() / dim.max(1);
    if m < params.n_nov {
        return Err(clip_too_short(&params, m));
    }
    Ok(segment_offline_levels(features, dim, &[params], want_curve).remove(0))
}

/// Offline segmentation of a clip at several levels sharing one distance (each level's clip
/// at least `n_nov` frames long, checked by the caller). The sums over the pairs inside the
/// clip take the diagonal form ([`super::blocks`]), `O(n_nov)` per window and no band kept;
/// the padded corners come in closed form. The same result as [`segment_offline_band`] up to
/// rounding.
pub(crate) fn segment_offline_levels(
    features: &[f64],
    dim: usize,
    levels: &[SegmentParams],
    want_curve: bool,
) -> Vec<LevelResult> {
    segment_offline_each(&[(features, dim, levels)], want_curve).remove(0)
}

/// [`segment_offline_levels`] of several clips (`(features, dim, levels)`) in one pass over
/// the threads.
pub(crate) fn segment_offline_each(
    clips: &[(&[f64], usize, &[SegmentParams])],
    want_curve: bool,
) -> Vec<Vec<LevelResult>> {
    // the corner blocks of every level lie in the widest level's: their sums, once, from
    // the row sums of the frames at the clip's ends
    let widest = |levels: &[SegmentParams]| levels.iter().map(|p| p.n_nov / 2).max().unwrap_or(0);
    let jobs: Vec<Job> =
        clips.iter().map(|&(features, dim, levels)| Job { features, dim, levels, edge: widest(levels) + 1 }).collect();
    let inner = clip_pairs_novelty(&jobs);
    clips
        .iter()
        .zip(inner)
        .map(|(&(features, dim, levels), (inner, edges))| {
            let m = features.len() / dim.max(1);
            let first = square_sums_from(edges.head.iter());
            let last = square_sums_from(edges.tail.iter().rev());
            levels
                .iter()
                .zip(inner)
                .map(|(&params, inner)| {
                    let (n, h) = (params.n_nov, params.n_nov / 2);
                    // window w of the padded matrix holds clip frames w - h .. w - h + n: the
                    // window of step w + h - 1
                    let mut nov = vec![0.0; m + 2];
                    nov[..=m].copy_from_slice(&inner[h - 1..h + m]);
                    let (mean_first, mean_last) = (first[h] / (h * h) as f64, last[h + 1] / ((h + 1) * (h + 1)) as f64);
                    add_corners(&mut nov, m, n, params.alpha_nov, mean_first, mean_last);
                    finish(nov, params, m, want_curve)
                })
                .collect()
        })
        .collect()
}

/// `sums[a]` = the sum of `d(x, y)` over the ordered pairs of the first `a` frames of a run
/// of frames, from each frame's `rows` sum over the frames before it in the run: the sums of
/// the square blocks at a clip's start (or, the run taken from the end, at its end) for
/// every width at once.
fn square_sums_from<'a>(rows: impl Iterator<Item = &'a f64>) -> Vec<f64> {
    let mut sums = vec![0.0];
    for row in rows {
        sums.push(sums[sums.len() - 1] + 2.0 * row);
    }
    sums
}

/// `count` frames of `dim` values coordinate by coordinate (`rows[e * count + a]` is
/// coordinate `e` of `frame(a)`), as the vector distances read them, and their squared norms.
fn by_coordinate<'a>(count: usize, dim: usize, frame: impl Fn(usize) -> &'a [f64]) -> (Vec<f64>, Vec<f64>) {
    let mut rows = vec![0.0; dim * count];
    for a in 0..count {
        for (e, &x) in frame(a).iter().enumerate() {
            rows[e * count + a] = x;
        }
    }
    let norms = (0..count).map(|a| squared_norm(frame(a))).collect();
    (rows, norms)
}

/// Offline segmentation from a precomputed band at least `params.n_nov` wide (so several
/// levels can share one band). The clip must have at least `n_nov` frames.
pub fn segment_offline_band(band: &DistanceBand, params: SegmentParams, want_curve: bool) -> LevelResult {
    assert!(band.width >= params.n_nov, "band narrower than the kernel");
    let nov = novelty(band, params.n_nov, params.alpha_nov);
    finish(nov, params, band.m, want_curve)
}

/// The smoothing and the peak test of the padded novelty of a clip of `m` frames.
fn finish(nov: Vec<f64>, params: SegmentParams, m: usize, want_curve: bool) -> LevelResult {
    let (smoothed, shift) = if params.has_filter() {
        let k = filter_kernel(params.n_filt, params.alpha_filt);
        (full_convolution(&nov, &k), (params.n_filt - 1) / 2)
    } else {
        (nov, 0)
    };
    let mut boundaries = Vec::new();
    for i in 1..smoothed.len().saturating_sub(1) {
        let x = smoothed[i];
        if smoothed[i - 1] < x
            && x > smoothed[i + 1]
            && x >= params.theta
            && let Some(frame) = i.checked_sub(shift).filter(|&f| f > 0 && f < m)
        {
            boundaries.push(NoveltyPeak { frame, novelty: x });
        }
    }
    let curve = if want_curve { (0..m).map(|c| smoothed.get(c + shift).copied()).collect() } else { Vec::new() };
    LevelResult { params, boundaries, curve }
}

/// Rows of the band per matrix product, and kernel columns per product (the kernel's
/// zero triangle is skipped in bands this wide).
const ROW_BLOCK: usize = 256;
const COL_BAND: usize = 64;

/// The padded matrix's novelty `nov[w] = sum(K .* T[w..w+n, w..w+n]) / 2` for `w = 0..=m`,
/// then `nov[m + 1] = 0` (ALGORITHM.md section 5), clamped at 0.
///
/// T is the clip's distance matrix S in the middle and constants in the padded corners, so
/// the sum splits in two. The pairs inside the clip: with `Q[r, i] = sum_k band[r, k] K(i, i+k)`
/// (a matrix product of the band with the kernel's upper triangle), window `w` gets
/// `sum_i Q[w + i - h, i]` over the rows `w + i - h` in the clip (S is 0 past the clip's end
/// and on its diagonal, and symmetric, so that is the whole in-clip half-sum). The pairs
/// with a padded frame: the corner constant times a sum of K over squares on the diagonal,
/// from K's 2-D prefix sums.
fn novelty(band: &DistanceBand, n: usize, alpha: f64) -> Vec<f64> {
    let m = band.m;
    let h = n / 2;
    let kernel = novelty_kernel(n, alpha);
    let mut nov = vec![0.0; m + 2];
    // G[k - 1, i] = K(i, i + k), column-major (n - 1) x n, zero past the window
    let mut g = vec![0.0; (n - 1) * n];
    for i in 0..n {
        for k in 1..n - i {
            g[i * (n - 1) + k - 1] = kernel[i * n + i + k];
        }
    }
    let mut q = vec![0.0; ROW_BLOCK * n];
    let mut r0 = 0;
    while r0 < m {
        let rows = ROW_BLOCK.min(m - r0);
        // q[i * rows + p] = Q[r0 + p, i]
        let mut i0 = 0;
        while i0 < n {
            let cols = COL_BAND.min(n - i0);
            let depth = n - 1 - i0;
            if depth == 0 {
                q[i0 * rows..(i0 + cols) * rows].iter_mut().for_each(|v| *v = 0.0);
            } else {
                let a = View::new(&band.band, r0 * band.width + 1, band.width as isize, 1);
                let b = View::new(&g, i0 * (n - 1), 1, (n - 1) as isize);
                gemm([rows, depth, cols], a, b, View::new_mut(&mut q, i0 * rows, 1, rows as isize));
            }
            i0 += cols;
        }
        // row r = w + i - h of the band adds Q[r, i] to window w, for w in 0..=m
        for i in 0..n {
            let first = r0.max(i.saturating_sub(h));
            let end = (r0 + rows).min(m + i + 1 - h.min(m + i + 1));
            if first >= end {
                continue;
            }
            let (from, to) = (first + h - i, end + h - i);
            for (o, v) in nov[from..to].iter_mut().zip(&q[i * rows + first - r0..]) {
                *o += v;
            }
        }
        r0 += rows;
    }
    add_corners(&mut nov, m, n, alpha, band.block_mean(0, h), band.block_mean(m - h - 1, h + 1));
    nov
}

/// Adds the pairs with a padded frame to the in-clip half-sums `nov[w]` (`w = 0..=m`): the
/// corner blocks' means times sums of the kernel over squares on its diagonal; then clamps
/// at 0.
fn add_corners(nov: &mut [f64], m: usize, n: usize, alpha: f64, mean_first: f64, mean_last: f64) {
    let h = n / 2;
    let sq = square_sums(n, alpha);
    for (w, out) in nov.iter_mut().enumerate().take(m + 1) {
        // in window coordinates: the clip, the last corner block, the first one
        let clip = span(h, h + m, w, n);
        let last = span(m - 1, m + n, w, n);
        let first = span(0, n, w, n);
        let in_last = sq(last) - sq(meet(last, clip));
        let in_first = sq(first) - sq(meet(first, last)) - sq(meet(first, clip)) + sq(meet(meet(first, last), clip));
        *out = (*out + (mean_last * in_last + mean_first * in_first) / 2.0).max(0.0);
    }
}

/// `[a, b)` of the padded matrix in the coordinates of the window starting at `w` (width n).
fn span(a: usize, b: usize, w: usize, n: usize) -> (usize, usize) {
    (a.saturating_sub(w).min(n), b.saturating_sub(w).min(n))
}

fn meet(x: (usize, usize), y: (usize, usize)) -> (usize, usize) {
    (x.0.max(y.0), x.1.min(y.1))
}

/// `sum K[i, j]` over `i, j` in `[lo, hi)`, in closed form: with `s_i = +1` in the first
/// half and `-1` in the second, `K(i, j) = -s_i s_j (e_i e_j - min) / sum`, so the square's
/// sum is `-((sum s_i e_i)^2 - min (sum s_i)^2) / sum` over the interval (prefix sums, `O(n)`
/// once, `O(1)` a square).
fn square_sums(n: usize, alpha: f64) -> impl Fn((usize, usize)) -> f64 {
    let k = Checkerboard::new(n, alpha);
    let (mut se, mut s1) = (vec![0.0; n + 1], vec![0.0; n + 1]);
    for (i, &e) in k.gaussian().iter().enumerate() {
        let s = if i < n / 2 { 1.0 } else { -1.0 };
        se[i + 1] = se[i] + s * e;
        s1[i + 1] = s1[i] + s;
    }
    move |(lo, hi)| {
        if lo >= hi {
            return 0.0;
        }
        let (a, b) = (se[hi] - se[lo], s1[hi] - s1[lo]);
        -(a * a - k.min * b * b) / k.sum
    }
}

/// `y[i] = sum_k x[i - k] * k[k]`, length `x.len() + k.len() - 1`.
fn full_convolution(x: &[f64], k: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; x.len() + k.len() - 1];
    for (i, &xi) in x.iter().enumerate() {
        for (j, &kj) in k.iter().enumerate() {
            y[i + j] += xi * kj;
        }
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::super::features::distance;

    #[test]
    fn band_matches_full_distances() {
        let dim = 2;
        let f: Vec<f64> = (0..40).map(|i| (i as f64 * 0.37).sin() * 3.0).collect();
        let band = DistanceBand::new(&f, dim, 6, Distance::Cityblock);
        for i in 0..20usize {
            for j in 0..20usize {
                if i.abs_diff(j) < 6 {
                    let d = distance(Distance::Cityblock, &f[i * 2..i * 2 + 2], &f[j * 2..j * 2 + 2]);
                    assert_eq!(band.get(i, j), d);
                }
            }
        }
    }

    /// The script's definition evaluated directly over the padded matrix, for comparison.
    fn reference_novelty(band: &DistanceBand, n: usize, alpha: f64) -> Vec<f64> {
        let m = band.m;
        let h = n / 2;
        let q = m + n;
        let kernel = novelty_kernel(n, alpha);
        let mean_first = band.block_mean(0, h);
        let mean_last = band.block_mean(m - h - 1, h + 1);
        let t = |a: usize, b: usize| -> f64 {
            if a >= h && b >= h && a < h + m && b < h + m {
                band.get(a - h, b - h)
            } else if a >= q - n - 1 && b >= q - n - 1 {
                mean_last
            } else if a < n && b < n {
                mean_first
            } else {
                0.0
            }
        };
        let mut nov = vec![0.0; m + 2];
        for (w, out) in nov.iter_mut().enumerate().take(m + 1) {
            let mut sum = 0.0;
            for i in 0..n {
                for j in 0..n {
                    sum += kernel[i * n + j] * t(w + i, w + j);
                }
            }
            *out = (sum / 2.0).max(0.0);
        }
        nov
    }

    /// The products and the corner sums give the script's padded novelty at every window,
    /// short clips (down to one window) included.
    #[test]
    fn novelty_equals_the_padded_definition() {
        let dim = 3;
        for (m, n) in [(8usize, 8usize), (9, 8), (13, 8), (40, 16), (300, 70), (600, 24)] {
            let f: Vec<f64> = (0..m * dim).map(|i| (i as f64 * 0.61).sin() * 2.0 + (i / 90) as f64).collect();
            let band = DistanceBand::new(&f, dim, n + 2, Distance::Euclidean);
            let want = reference_novelty(&band, n, 2.5);
            let got = novelty(&band, n, 2.5);
            let scale = want.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            for (w, (g, r)) in got.iter().zip(&want).enumerate() {
                assert!((g - r).abs() <= 1e-12 * scale, "m {m} n {n} window {w}: {g} vs {r}");
            }
        }
    }

    /// The diagonal form (no band) gives the band form's curves and boundaries, for short
    /// clips (one window), several levels sharing distances, and every distance.
    #[test]
    fn diagonal_form_equals_the_band_form() {
        let dim = 3;
        for (m, widths) in
            [(8usize, vec![8usize]), (9, vec![8, 4]), (40, vec![16, 6]), (300, vec![70, 24, 10]), (700, vec![300])]
        {
            let f: Vec<f64> = (0..m * dim).map(|i| (i as f64 * 0.61).sin() * 2.0 + (i / 90) as f64).collect();
            for kind in [Distance::Euclidean, Distance::Cityblock, Distance::Cosine] {
                let levels: Vec<SegmentParams> = widths
                    .iter()
                    .map(|&n| SegmentParams {
                        distance: kind,
                        ..SegmentParams::new(n, if n > 8 { 5 } else { 0 }, 0.0).unwrap()
                    })
                    .collect();
                let band = DistanceBand::new(&f, dim, widths[0], kind);
                let got = segment_offline_levels(&f, dim, &levels, true);
                for (p, g) in levels.iter().zip(&got) {
                    let want = segment_offline_band(&band, *p, true);
                    let scale = want.curve.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
                    for (w, (a, b)) in g.curve.iter().zip(&want.curve).enumerate() {
                        let (a, b) = (a.unwrap(), b.unwrap());
                        assert!(
                            (a - b).abs() <= 1e-12 * scale.max(1e-300),
                            "{kind:?} m {m} n {} frame {w}: {a} vs {b}",
                            p.n_nov
                        );
                    }
                    let frames = |r: &LevelResult| r.boundaries.iter().map(|b| b.frame).collect::<Vec<_>>();
                    assert_eq!(frames(g), frames(&want), "{kind:?} m {m} n {}", p.n_nov);
                }
            }
        }
    }

    /// The closed-form square sums are the kernel's entries summed.
    #[test]
    fn square_sums_are_the_kernel_summed() {
        for n in [4usize, 8, 30, 144] {
            let kernel = novelty_kernel(n, 2.5);
            let sq = square_sums(n, 2.5);
            for (lo, hi) in [(0, n), (0, n / 2), (n / 2, n), (1, n - 1), (3.min(n - 1), n), (0, 1), (2, 2)] {
                let want: f64 =
                    (lo..hi).flat_map(|i| (lo..hi).map(move |j| (i, j))).map(|(i, j)| kernel[i * n + j]).sum();
                assert!((sq((lo, hi)) - want).abs() < 1e-15, "n {n} [{lo}, {hi}): {} vs {want}", sq((lo, hi)));
            }
        }
    }

    #[test]
    fn convolution_by_hand() {
        assert_eq!(full_convolution(&[1.0, 2.0, 3.0], &[0.0, 1.0, 0.5]), vec![0.0, 1.0, 2.5, 4.0, 1.5]);
    }
}
