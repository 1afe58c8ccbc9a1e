//! The offline variant (ALGORITHM.md section 5): the whole clip at once, with the padded
//! corners filled by averages instead of zeros, so the clip's edges make no false peaks.
//!
//! Only the band `|i - j| < n_nov` of the distance matrix is ever touched by the kernel, so
//! that is all that is computed and stored: memory `O(m * n_nov)`, not `O(m^2)`.

use super::features::distance;
use super::kernel::{UpperKernel, filter_kernel, novelty_kernel};
use super::online::{Boundary, LevelResult, clip_too_short};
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
        for i in 0..m {
            let a = &features[i * dim..(i + 1) * dim];
            for k in 1..width.min(m - i) {
                let j = i + k;
                band[i * width + k] = distance(kind, a, &features[j * dim..(j + 1) * dim]);
            }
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
    if (m as f64) * (params.n_nov as f64) > super::MAX_BAND_VALUES as f64 {
        return Err(ParamError(format!(
            "offline mode would keep {m} x {} distances, more than the limit of {}",
            params.n_nov,
            super::MAX_BAND_VALUES
        )));
    }
    let band = DistanceBand::new(features, dim, params.n_nov, params.distance);
    Ok(segment_offline_band(&band, params, want_curve))
}

/// Offline segmentation from a precomputed band at least `params.n_nov` wide (so several
/// levels can share one band). The clip must have at least `n_nov` frames.
pub fn segment_offline_band(band: &DistanceBand, params: SegmentParams, want_curve: bool) -> LevelResult {
    assert!(band.width >= params.n_nov, "band narrower than the kernel");
    let m = band.m;
    let n = params.n_nov;
    let h = n / 2;
    let q = m + n;
    let kernel = novelty_kernel(n, params.alpha_nov);
    let mean_first = band.block_mean(0, h);
    let mean_last = band.block_mean(m - h - 1, h + 1);
    // The padded matrix T of size q: the clip's S in the middle; outside it, the last
    // corner block wins over the first (the script assigns them in that order).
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
    // nov[w] = sum(K .* T[w..w+n, w..w+n]) / 2 for w = 0..=m, then nov[m + 1] = 0
    let mut nov = vec![0.0; m + 2];
    let upper_kernel = UpperKernel::shared(n, params.alpha_nov);
    for (w, out) in nov.iter_mut().enumerate().take(m + 1) {
        if w >= h && w + n <= h + m {
            // the window lies inside the clip: T is S there, read straight from the band
            // (its diagonal is 0), one contiguous dot product per kernel row
            let a = w - h;
            let mut upper = 0.0;
            for i in 0..n - 1 {
                let krow = upper_kernel.row(i);
                let start = (a + i) * band.width + 1;
                upper += krow.iter().zip(&band.band[start..start + krow.len()]).map(|(k, d)| k * d).sum::<f64>();
            }
            *out = upper.max(0.0);
            continue;
        }
        let mut diag = 0.0;
        let mut upper = 0.0;
        for i in 0..n {
            diag += kernel[i * n + i] * t(w + i, w + i);
            for j in i + 1..n {
                upper += kernel[i * n + j] * t(w + i, w + j);
            }
        }
        // T is symmetric: the full sum is the diagonal plus twice the strict upper triangle
        *out = ((diag + 2.0 * upper) / 2.0).max(0.0);
    }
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
            boundaries.push(Boundary { frame, novelty: x });
        }
    }
    let curve = if want_curve { (0..m).map(|c| smoothed.get(c + shift).copied()).collect() } else { Vec::new() };
    LevelResult { params, boundaries, curve }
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

    #[test]
    fn convolution_by_hand() {
        assert_eq!(full_convolution(&[1.0, 2.0, 3.0], &[0.0, 1.0, 0.5]), vec![0.0, 1.0, 2.5, 4.0, 1.5]);
    }
}
