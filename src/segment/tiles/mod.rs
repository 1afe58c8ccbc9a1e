//! The register-tiled distance band of a file's novelty ([`super::blocks`]) for the
//! distances with no matrix-product form: [`band_distances`], the cityblock distances (or
//! the cosine distance's dot products) of each new frame to the `kmax` frames before it,
//! 4 steps by 12 lags per tile, each coordinate row loaded once per tile. (The Euclidean
//! distance comes from one matrix product, `super::gram`.)
//!
//! An AVX2 + FMA version is chosen at run time, and a portable one with the same loop order
//! serves other CPUs (the two differ only by the rounding of fused multiply-adds).

use super::lanes::cosine;
use super::params::Distance;

/// Steps per distance tile (one vector of 4 lanes).
const STEPS: usize = 4;
/// Lags per distance tile (12 accumulators, the new frames' vector and a difference stay in
/// registers: enough independent multiply-adds to hide their latency).
const LAGS: usize = 12;

/// Whether the AVX2 + FMA kernels can run here (see [`cpu`](super::cpu) for the rule on FMA).
fn fast() -> bool {
    super::cpu::avx2_fma()
}

/// The distance band of a block (cityblock or cosine):
/// `out[q * ld + c] = d(x_{kmax + c}, x_{c + q})` for `q` in `0..kmax` and `c` in `0..cols`, where coordinate `e` of block frame `j` is
/// `block[e * stride + j]` and `norms[j]` its squared norm (read for the cosine distance
/// only). `cols` is a multiple of 4 and the block holds `kmax + cols` frames.
#[allow(clippy::too_many_arguments)]
pub(crate) fn band_distances(
    kind: Distance,
    block: &[f64],
    stride: usize,
    dim: usize,
    kmax: usize,
    cols: usize,
    norms: &[f64],
    out: &mut [f64],
    ld: usize,
) {
    assert!(kind != Distance::Euclidean, "Euclidean distances come from their product form (gram.rs)");
    assert!(cols.is_multiple_of(STEPS) && kmax + cols <= stride && ld >= cols, "bad block shape");
    assert!(dim == 0 || block.len() >= (dim - 1) * stride + kmax + cols, "block too short");
    assert!(out.len() >= kmax.saturating_sub(1) * ld + cols && norms.len() >= kmax + cols, "output too short");
    let use_fast = fast();
    let mut q0 = 0;
    while q0 < kmax {
        // the last group of a band wider than a tile is a whole tile that overlaps the
        // one before it (its common lags are computed the same way, so written alike)
        if q0 + LAGS > kmax && kmax >= LAGS {
            q0 = kmax - LAGS;
        }
        let lags = LAGS.min(kmax - q0);
        // steps inside, lags outside: the next tile's frames are the last one's moved by 4
        // columns, mostly still in L1 (the other way round, each tile's rows came from L2)
        for c in (0..cols).step_by(STEPS) {
            let at = q0 * ld + c;
            #[cfg(target_arch = "x86_64")]
            if use_fast {
                // SAFETY: AVX2 and FMA are present (`fast`); the tile reads block columns
                // `kmax + c .. kmax + c + 4` and `c + q0 .. c + q0 + lags + 3` of rows
                // `0..dim`, all below `kmax + cols` (q0 + lags <= kmax) and in the slice,
                // and writes `out[at + j * ld..][..4]` for j < lags, inside `out` (asserted
                // above).
                unsafe { avx::distance_tile(kind, block, stride, dim, kmax + c, c + q0, lags, out, at, ld) };
            } else {
                distance_tile(kind, block, stride, dim, kmax + c, c + q0, lags, out, at, ld);
            }
            #[cfg(not(target_arch = "x86_64"))]
            distance_tile(kind, block, stride, dim, kmax + c, c + q0, lags, out, at, ld);
            if kind == Distance::Cosine {
                // the tiles leave dot products
                for j in 0..lags {
                    for l in 0..STEPS {
                        let o = &mut out[at + j * ld + l];
                        *o = cosine(*o, norms[kmax + c + l], norms[c + q0 + j + l]);
                    }
                }
            }
        }
        q0 += lags;
    }
}

/// Portable distance tile: for the 4 steps whose new frames are block frames `new..` and
/// their predecessors `pred + j..` (`j < lags`), `out[at + j * ld + l]` = the cityblock
/// distance (for the cosine distance, the dot product) of frames `new + l` and `pred + j + l`.
#[allow(clippy::too_many_arguments)]
fn distance_tile(
    kind: Distance,
    block: &[f64],
    stride: usize,
    dim: usize,
    new: usize,
    pred: usize,
    lags: usize,
    out: &mut [f64],
    at: usize,
    ld: usize,
) {
    let mut sums = [[0.0f64; STEPS]; LAGS];
    for e in 0..dim {
        let row = &block[e * stride..];
        let n = &row[new..new + STEPS];
        for (j, s) in sums.iter_mut().enumerate().take(lags) {
            let p = &row[pred + j..pred + j + STEPS];
            for l in 0..STEPS {
                s[l] += match kind {
                    Distance::Cityblock => (n[l] - p[l]).abs(),
                    Distance::Euclidean | Distance::Cosine => n[l] * p[l],
                };
            }
        }
    }
    for (j, s) in sums.iter().enumerate().take(lags) {
        out[at + j * ld..at + j * ld + STEPS].copy_from_slice(s);
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    //! The tile with AVX2 and FMA: the same loops as the portable one, in registers.
    use super::{LAGS, STEPS};
    use crate::segment::params::Distance;
    use std::arch::x86_64::*;

    /// [`super::distance_tile`] in registers.
    ///
    /// # Safety
    /// The CPU has AVX2 and FMA; `block` holds columns `new..new + 4` and
    /// `pred..pred + lags + 3` of rows `0..dim` (row `e` starting at `e * stride`); `out`
    /// holds `at + (lags - 1) * ld + 4` values.
    #[target_feature(enable = "avx2,fma")]
    #[allow(clippy::too_many_arguments)]
    pub(super) unsafe fn distance_tile(
        kind: Distance,
        block: &[f64],
        stride: usize,
        dim: usize,
        new: usize,
        pred: usize,
        lags: usize,
        out: &mut [f64],
        at: usize,
        ld: usize,
    ) {
        debug_assert!(lags >= 1 && out.len() >= at + (lags - 1) * ld + STEPS);
        let base = block.as_ptr();
        let mut acc = [_mm256_setzero_pd(); LAGS];
        let sign = _mm256_set1_pd(-0.0);
        // SAFETY (all loads): rows 0..dim, columns as the caller guarantees.
        macro_rules! run {
            ($lags:expr, $term:expr) => {
                for e in 0..dim {
                    let row = unsafe { base.add(e * stride) };
                    let n = unsafe { _mm256_loadu_pd(row.add(new)) };
                    for j in 0..$lags {
                        let p = unsafe { _mm256_loadu_pd(row.add(pred + j)) };
                        acc[j] = $term(acc[j], n, p);
                    }
                }
            };
        }
        let abs = |a, n, p| _mm256_add_pd(a, _mm256_andnot_pd(sign, _mm256_sub_pd(n, p)));
        let dot = |a, n, p| _mm256_fmadd_pd(n, p, a);
        // a full tile has a constant trip count, so its loop over lags unrolls
        match (kind, lags == LAGS) {
            (Distance::Cityblock, true) => run!(LAGS, abs),
            (Distance::Cityblock, false) => run!(lags, abs),
            (Distance::Euclidean | Distance::Cosine, true) => run!(LAGS, dot),
            (Distance::Euclidean | Distance::Cosine, false) => run!(lags, dot),
        }
        let op = out.as_mut_ptr();
        for (j, &v) in acc.iter().enumerate().take(lags) {
            // SAFETY: `out[at + j * ld..][..4]` is inside `out` (j < lags).
            unsafe { _mm256_storeu_pd(op.add(at + j * ld), v) };
        }
    }
}

#[cfg(test)]
mod tests;
