//! Register-tiled kernels of the batched online novelty ([`super::batch`], issue 9).
//!
//! Both products have a fixed, banded shape, so they are written out
//! here rather than handed to a general matrix multiply: no packing per call, no
//! process-wide set-up on the first call (a general library reads the CPU's cache sizes
//! from the file system then, which alone costs more than segmenting a short clip), and
//! none of the work in the zero triangle of `W` or outside the distance band.
//!
//! - [`band_distances`]: the cityblock distances (or the cosine distance's dot products)
//!   of each new frame to the `kmax` frames before it, 4 steps by 12 lags per tile, each
//!   coordinate row loaded once per tile. (The Euclidean distance has a matrix-product form,
//!   `super::gram`, which a general matrix multiply runs faster.)
//! - [`scatter_frames`]: `N(b + c + u) += sum_k W[u, k] S_c[k]` for a live stream's block
//!   of frames (or one frame), 8 rows of `W` by up to 4 frames per tile
//!   ([`ScatterKernel::live`]), in an order that makes a block's result that of its frames
//!   one at a time, bit for bit. (A file's novelty needs no `W`: `super::diagonal`.)
//!
//! Each has an AVX2 + FMA version chosen at run time and a portable one with the same loop
//! order (other CPUs; the two differ only by the rounding of fused multiply-adds).

use super::kernel::{LIVE_ROWS, ScatterKernel};
use super::lanes::cosine;
use super::params::Distance;

/// Steps per distance tile (one vector of 4 lanes).
const STEPS: usize = 4;
/// Lags per distance tile (12 accumulators, the new frames' vector and a difference stay in
/// registers: enough independent multiply-adds to hide their latency).
const LAGS: usize = 12;
/// Frames per live scatter tile (8 accumulators, two vectors of `W`).
const LIVE_COLS: usize = 4;

/// Whether the AVX2 + FMA kernels can run here (see [`cpu`](super::cpu) for the rule on FMA).
fn fast() -> bool {
    super::cpu::avx2_fma()
}

/// The distance band of a block (cityblock or cosine): `out[q * ld + c] = d(x_{kmax + c}, x_{c + q})` for `q` in
/// `0..kmax` and `c` in `0..cols`, where coordinate `e` of block frame `j` is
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

/// The novelty contributions of `b` live frames: `out[c + u] += sum_k W[u, k] S_c[k]` for
/// `c` in `0..b`, `u` in `0..m`, where `S_c[k] = rows[c * stride + k]` (`k = 1..m`) is frame
/// `c`'s distance to the `k`-th frame before it. `out` holds at least
/// `b - 1 + bands * LIVE_ROWS` values (rows past `m` add zeros).
///
/// `W` is read once for the whole block. The order is fixed so that blocks change nothing:
/// each sum `sum_k` runs over `k` in order from zero, whatever the tile, and each position
/// receives the frames' sums in frame order (bands from the last to the first, frames in
/// order within a band: frame `c` reaches position `p` through row `p - c`, so a later
/// frame arrives through an earlier band). A block gives what its frames give one at a
/// time, bit for bit.
pub(crate) fn scatter_frames(kernel: &ScatterKernel, rows: &[f64], stride: usize, b: usize, out: &mut [f64]) {
    let m = kernel.width();
    let w = kernel.live();
    assert!(b >= 1 && stride >= m && rows.len() >= (b - 1) * stride + m, "rows too short");
    assert!(out.len() >= b - 1 + w.bands() * LIVE_ROWS, "output too short");
    let use_fast = fast();
    #[cfg(not(target_arch = "x86_64"))]
    let _ = use_fast;
    for band in (0..w.bands()).rev() {
        let (wb, depth) = w.band(band);
        if depth == 0 {
            continue;
        }
        let u0 = band * LIVE_ROWS;
        for c0 in (0..b).step_by(LIVE_COLS) {
            let cols = LIVE_COLS.min(b - c0);
            let (s0, out) = (c0 * stride, &mut out[c0 + u0..]);
            #[cfg(target_arch = "x86_64")]
            if use_fast {
                // SAFETY: AVX2 and FMA are present; the tile reads `wb[..depth * LIVE_ROWS]`
                // (the band), `rows[s0 + c * stride + k]` for c < cols, k <= depth <= m - 1
                // (inside `rows`: c0 + cols <= b) and writes `out[..cols - 1 + LIVE_ROWS]`
                // (inside: c0 + cols - 1 + u0 + LIVE_ROWS <= b - 1 + bands * LIVE_ROWS).
                unsafe {
                    match cols {
                        1 => avx::live_tile::<1>(wb, depth, rows, s0, stride, out),
                        2 => avx::live_tile::<2>(wb, depth, rows, s0, stride, out),
                        3 => avx::live_tile::<3>(wb, depth, rows, s0, stride, out),
                        _ => avx::live_tile::<4>(wb, depth, rows, s0, stride, out),
                    }
                }
                continue;
            }
            live_tile(wb, depth, rows, s0, stride, cols, out);
        }
    }
}

/// Portable live scatter tile: the band's `LIVE_ROWS` rows times `cols` frames, frame `c`'s
/// sums added to `out[c..c + LIVE_ROWS]`, frames in order.
fn live_tile(w: &[f64], depth: usize, rows: &[f64], s0: usize, stride: usize, cols: usize, out: &mut [f64]) {
    let mut acc = [[0.0f64; LIVE_ROWS]; LIVE_COLS];
    for k in 1..=depth {
        let wk = &w[(k - 1) * LIVE_ROWS..k * LIVE_ROWS];
        for (c, a) in acc.iter_mut().enumerate().take(cols) {
            let s = rows[s0 + c * stride + k];
            for (x, &wr) in a.iter_mut().zip(wk) {
                *x += wr * s;
            }
        }
    }
    for (c, a) in acc.iter().enumerate().take(cols) {
        for (o, &x) in out[c..c + LIVE_ROWS].iter_mut().zip(a) {
            *o += x;
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    //! The tiles with AVX2 and FMA: the same loops as the portable ones, in registers.
    use super::{LAGS, LIVE_ROWS, STEPS};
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

    /// [`super::live_tile`] in registers for `C` frames: two vectors of `W` per `k`, each
    /// frame's distance broadcast.
    ///
    /// # Safety
    /// The CPU has AVX2 and FMA; `w` holds `depth * LIVE_ROWS` values, `rows` holds
    /// `s0 + (C - 1) * stride + depth + 1`, `out` at least `C - 1 + LIVE_ROWS`.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn live_tile<const C: usize>(
        w: &[f64],
        depth: usize,
        rows: &[f64],
        s0: usize,
        stride: usize,
        out: &mut [f64],
    ) {
        debug_assert!(
            w.len() >= depth * LIVE_ROWS
                && rows.len() > s0 + (C - 1) * stride + depth
                && out.len() >= C - 1 + LIVE_ROWS
        );
        let mut acc = [[_mm256_setzero_pd(); 2]; C];
        let wp = w.as_ptr();
        // SAFETY (all loads): inside `w` and `rows` as the caller guarantees.
        let sp = unsafe { rows.as_ptr().add(s0) };
        for k in 1..=depth {
            let (w0, w1) = unsafe {
                let at = wp.add((k - 1) * LIVE_ROWS);
                (_mm256_loadu_pd(at), _mm256_loadu_pd(at.add(4)))
            };
            for (c, a) in acc.iter_mut().enumerate() {
                let s = unsafe { _mm256_broadcast_sd(&*sp.add(c * stride + k)) };
                a[0] = _mm256_fmadd_pd(w0, s, a[0]);
                a[1] = _mm256_fmadd_pd(w1, s, a[1]);
            }
        }
        let op = out.as_mut_ptr();
        for (c, a) in acc.iter().enumerate() {
            // SAFETY: `out[c..c + 8]` is inside `out` (c < C).
            unsafe {
                let o = op.add(c);
                _mm256_storeu_pd(o, _mm256_add_pd(_mm256_loadu_pd(o), a[0]));
                _mm256_storeu_pd(o.add(4), _mm256_add_pd(_mm256_loadu_pd(o.add(4)), a[1]));
            }
        }
    }
}

#[cfg(test)]
mod tests;
