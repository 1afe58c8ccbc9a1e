//! The two kernels of ALGORITHM.md section 2: the Gaussian-tapered checkerboard that is
//! correlated with the distance matrix, and the Gaussian that smooths the novelty curve.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock, Weak};

/// Square checkerboard kernel of width `n` (even), row-major `n * n`, signed for a
/// **distance** matrix: `-1` within a half, `+1` across halves, tapered by a Gaussian centred
/// on the corner where the four quadrants meet. `sum |K| = 1` and `sum K = 0`.
///
/// `n` must be even and at least 4 (checked by [`super::SegmentParams`]): at `n = 2` all four
/// Gaussian values are equal, so subtracting the minimum leaves nothing to normalise.
pub fn novelty_kernel(n: usize, alpha: f64) -> Vec<f64> {
    let k = Checkerboard::new(n, alpha);
    (0..n * n).map(|ij| k.at(ij / n, ij % n)).collect()
}

/// The checkerboard's entries one at a time, without the `n x n` matrix (the diagonal form
/// takes its weights from the Gaussian's values, in its own order).
pub(crate) struct Checkerboard {
    /// The Gaussian's values on the half-integer grid.
    e: Vec<f64>,
    /// The smallest product (a corner), subtracted from every one.
    pub(crate) min: f64,
    /// The sum of the shifted products (the divisor).
    pub(crate) sum: f64,
    /// `2 sigma^2`.
    pub(crate) two_s2: f64,
}

impl Checkerboard {
    pub(crate) fn new(n: usize, alpha: f64) -> Self {
        debug_assert!(n >= 4 && n.is_multiple_of(2));
        // Half-integer grid: the paper's printed x = 1..n puts the centre off the corner.
        let centre = (n as f64 - 1.0) / 2.0;
        let sigma = (n as f64 - 1.0) / (2.0 * alpha);
        let two_s2 = 2.0 * sigma * sigma;
        // the Gaussian is separable: n exponentials instead of n^2
        let e: Vec<f64> = (0..n).map(|i| i as f64 - centre).map(|u| (-(u * u) / two_s2).exp()).collect();
        // the smallest product is the smallest value squared (all are positive, and rounding
        // keeps the order), and the shifted products sum to (sum e)^2 - n^2 min: O(n), which
        // matters at the widest windows (8192 frames: 67 million products otherwise)
        let lowest = e.iter().copied().fold(f64::INFINITY, f64::min);
        let min = lowest * lowest;
        let total: f64 = e.iter().sum();
        let sum = total * total - (n * n) as f64 * min;
        Checkerboard { e, min, sum, two_s2 }
    }

    /// The Gaussian's values on the grid (`e_i`; `K`'s magnitude is `(e_i e_j - min) / sum`).
    pub(crate) fn gaussian(&self) -> &[f64] {
        &self.e
    }

    /// `K(i, j)`: the shifted Gaussian over its sum, negative within a half.
    #[inline]
    fn at(&self, i: usize, j: usize) -> f64 {
        let half = self.e.len() / 2;
        let v = (self.e[i] * self.e[j] - self.min) / self.sum;
        if (i < half) == (j < half) { -v } else { v }
    }
}

/// Kernels alive somewhere, by width and alpha.
pub(crate) type Cache<T> = Mutex<HashMap<(usize, u64), Weak<T>>>;

/// The kernel of this width and alpha from `cache`, built by `make` if none is alive.
pub(crate) fn shared_kernel<T>(cache: &OnceLock<Cache<T>>, n: usize, alpha: f64, make: fn(usize, f64) -> T) -> Arc<T> {
    let cache = cache.get_or_init(Default::default);
    // a poisoned lock only means another thread panicked mid-insert: the map is still valid
    let mut map = cache.lock().unwrap_or_else(|e| e.into_inner());
    let key = (n, alpha.to_bits());
    if let Some(k) = map.get(&key).and_then(Weak::upgrade) {
        return k;
    }
    map.retain(|_, w| w.strong_count() > 0);
    let k = Arc::new(make(n, alpha));
    map.insert(key, Arc::downgrade(&k));
    k
}

/// The novelty kernel as the matrix form of the online algorithm, the reference the
/// diagonal form (`segment/diagonal.rs`) is tested against: when frame `b` arrives, its
/// distance `s_k` to frame `b - k` (k = 1..m) enters the novelty of the next `m - k` steps
/// with the weights `W[u, k] = K(m-1-k-u, m-1-u)`, u = 0..m-k: at step `b + u` the window's
/// newest frame `b + u` sits at logical index `m - 1`, so frame `b` is at `m - 1 - u` and
/// frame `b - k` at `m - 1 - k - u`. `W` is `m` rows by `m - 1` columns, zero where
/// `u >= m - k`.
#[cfg(test)]
pub(crate) struct ScatterKernel {
    m: usize,
    /// `W` column-major (`W[u, k]` at `(k - 1) * m + u`).
    data: Vec<f64>,
}

#[cfg(test)]
impl ScatterKernel {
    /// The scatter matrix of the width-`m` kernel.
    pub fn new(m: usize, alpha: f64) -> Self {
        let full = Checkerboard::new(m, alpha);
        let mut data = vec![0.0; m * (m - 1)];
        for k in 1..m {
            for u in 0..m - k {
                data[(k - 1) * m + u] = full.at(m - 1 - k - u, m - 1 - u);
            }
        }
        ScatterKernel { m, data }
    }

    /// `W[u, k]` for `u` in `0..m - k` (`k` in `1..m`): the non-zero part of column `k`.
    pub fn column(&self, k: usize) -> &[f64] {
        let start = (k - 1) * self.m;
        &self.data[start..start + self.m - k]
    }

    /// The whole matrix, column-major.
    pub fn dense(&self) -> &[f64] {
        &self.data
    }
}

/// Gaussian smoothing kernel of odd width `n >= 3`, shifted so its ends are 0 and normalised
/// to unit sum.
pub fn filter_kernel(n: usize, alpha: f64) -> Vec<f64> {
    debug_assert!(n >= 3 && n % 2 == 1);
    let half = (n as f64 - 1.0) / 2.0;
    let sigma = half / alpha;
    let two_s2 = 2.0 * sigma * sigma;
    let mut k: Vec<f64> = (0..n)
        .map(|i| {
            let z = i as f64 - half;
            (-(z * z) / two_s2).exp()
        })
        .collect();
    let min = k.iter().copied().fold(f64::INFINITY, f64::min);
    k.iter_mut().for_each(|v| *v -= min);
    let sum: f64 = k.iter().sum();
    k.iter_mut().for_each(|v| *v /= sum);
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checkerboard_has_unit_mass_and_zero_sum() {
        for n in [4usize, 6, 16, 74, 144] {
            let k = novelty_kernel(n, 2.5);
            let abs: f64 = k.iter().map(|v| v.abs()).sum();
            let sum: f64 = k.iter().sum();
            assert!((abs - 1.0).abs() < 1e-12, "n={n} sum|K|={abs}");
            assert!(sum.abs() < 1e-12, "n={n} sum K={sum}");
        }
    }

    /// The O(n) minimum and sum are those of the n^2 products.
    #[test]
    fn checkerboard_min_and_sum_are_the_products() {
        for n in [4usize, 6, 74, 144, 540] {
            let k = Checkerboard::new(n, 2.5);
            let e = k.gaussian();
            let min = e.iter().flat_map(|&a| e.iter().map(move |&b| a * b)).fold(f64::INFINITY, f64::min);
            let sum: f64 = e.iter().flat_map(|&a| e.iter().map(move |&b| a * b - min)).sum();
            assert_eq!(k.min, min, "n {n}");
            assert!((k.sum - sum).abs() <= 1e-13 * sum, "n {n}: {} vs {sum}", k.sum);
        }
    }

    #[test]
    fn checkerboard_signs_and_symmetry() {
        let n = 8;
        let k = novelty_kernel(n, 2.5);
        // corners are exactly zero after subtracting the minimum
        assert_eq!(k[0], 0.0);
        assert_eq!(k[n * n - 1], 0.0);
        // same half negative, across positive, near the centre
        assert!(k[3 * n + 3] < 0.0);
        assert!(k[4 * n + 4] < 0.0);
        assert!(k[3 * n + 4] > 0.0);
        assert!(k[4 * n + 3] > 0.0);
        for i in 0..n {
            for j in 0..n {
                assert_eq!(k[i * n + j], k[j * n + i]);
                // the taper is symmetric about the corner where the quadrants meet
                assert!((k[i * n + j].abs() - k[(n - 1 - i) * n + (n - 1 - j)].abs()).abs() < 1e-15);
            }
        }
    }

    #[test]
    fn checkerboard_four_by_four_by_hand() {
        // n = 4 by hand: u = -1.5, -0.5, 0.5, 1.5 and sigma = 3 / 5 = 0.6.
        let k = novelty_kernel(4, 2.5);
        let s2 = 2.0 * 0.6f64 * 0.6;
        let g = |a: f64, b: f64| (-(a * a + b * b) / s2).exp();
        let min = g(1.5, 1.5);
        let raw = [g(1.5, 1.5), g(1.5, 0.5), g(0.5, 0.5)];
        // sum over the 4x4 grid: 4 corners, 8 edge cells, 4 centre cells
        let sum = 4.0 * (raw[0] - min) + 8.0 * (raw[1] - min) + 4.0 * (raw[2] - min);
        let centre = (raw[2] - min) / sum;
        assert!((k[4 + 1] + centre).abs() < 1e-15);
        assert!((k[4 + 2] - centre).abs() < 1e-15);
        let edge = (raw[1] - min) / sum;
        assert!((k[1] + edge).abs() < 1e-15);
        assert!((k[2] - edge).abs() < 1e-15);
        // the scatter matrix holds the same weights: W[u, k] = K(n-1-k-u, n-1-u), 0 past
        let w = ScatterKernel::new(4, 2.5);
        assert_eq!(w.column(1), &[k[2 * 4 + 3], k[4 + 2], k[1]]);
        assert_eq!(w.column(3), &[k[3]]);
        assert_eq!(w.dense()[2 * 4 + 1..3 * 4], [0.0; 3]);
    }

    #[test]
    fn filter_three_is_identity_and_wider_is_normalised() {
        assert_eq!(filter_kernel(3, 2.5), vec![0.0, 1.0, 0.0]);
        for n in [5usize, 19, 35, 59] {
            let k = filter_kernel(n, 2.5);
            assert!((k.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            assert_eq!(k[0], 0.0);
            assert_eq!(k[n - 1], 0.0);
            assert!(k[n / 2] > k[n / 2 - 1]);
        }
    }
}
