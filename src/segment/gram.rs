//! Euclidean distances of many frame pairs from one matrix product (issue 24).
//!
//! `|a - b|^2 = |a|^2 + |b|^2 - 2 a.b`: the dot products of a panel of frames with the frames
//! before it are one matrix product (the `gemm` crate's kernels, one multiply-add per
//! coordinate of a pair), where the direct form spends a difference and a multiply-add and
//! cannot be blocked for the cache as well. The form loses digits where `|a - b|^2` is small
//! beside `|a|^2 + |b|^2`, so the frames are first centred on the clip's mean (which changes
//! no distance), and a pair whose squared distance is under [`DIRECT_BELOW`] of `|a|^2 + |b|^2`
//! is computed directly: every distance keeps about 11 significant digits or more, where the
//! direct form keeps about 15, and identical frames are exactly 0 apart.

use super::diagonal::PANEL_STEPS;
use super::gemm::{View, gemm};
use super::params::Distance;

/// A pair is computed directly when its squared distance by the product form is under this
/// fraction of `|a|^2 + |b|^2`. The product form's error is at most about
/// `2 dim eps (|a|^2 + |b|^2)` (`eps = 2^-53`): at `2^-10`, under `2^-33` relative for a
/// width of 300 values, and pairs that close are few (a held pose, the stream's zero frames).
pub(crate) const DIRECT_BELOW: f64 = 1.0 / 1024.0;

/// The distances of a panel of up to [`PANEL_STEPS`] new frames to the `kmax` frames before
/// each, laid out lag by lag as the diagonal form reads them: `out[q * PANEL_STEPS + c]` is
/// the distance of frame `new + c` to frame `new + c - kmax + q` (`q < kmax`, `c < cols`).
/// `frames` holds centred frames of `dim` values, row by row, from `new - kmax` on;
/// `norms[j]` is frame `j`'s squared norm. The products with the `before` oldest frames
/// (from `new - kmax` on) are not computed, and the distances to them are 0 (frames that
/// make no pairs). `products` is the caller's buffer.
#[allow(clippy::too_many_arguments)]
pub(crate) fn panel_distances(
    frames: &[f64],
    dim: usize,
    norms: &[f64],
    new: usize,
    kmax: usize,
    cols: usize,
    before: usize,
    products: &mut Vec<f64>,
    out: &mut [f64],
) {
    const P: usize = PANEL_STEPS;
    assert!(cols <= P && new >= kmax && out.len() >= kmax.saturating_sub(1) * P + cols, "bad panel shape");
    assert!(before <= kmax, "more frames left out than the panel reads");
    let first = new - kmax;
    let span = kmax + cols;
    // the product of new frame c and frame first + j lands on row j - c (offset by P - 1,
    // so rows start at 0) of column c: row P - 1 + q is lag row q, contiguous over the panel
    // every product read below is written by the product first (those with the `before`
    // frames are not read): the buffer is only grown, never cleared
    if products.len() < (span + P) * P {
        products.resize((span + P) * P, 0.0);
    }
    let (d, p) = (dim as isize, P as isize);
    gemm(
        [cols, dim, span - before],
        View::new(frames, new * dim, d, 1),
        View::new(frames, (first + before) * dim, 1, d),
        View::new_mut(products, (P - 1 + before) * P, 1 - p, p),
    );
    let pairs =
        Products { g: &products[(P - 1) * P..], na: &norms[new..new + cols], nb: &norms[first..], kmax, cols, before };
    let close = to_distances(&pairs, out);
    if close {
        // the few pairs the product form cannot give to full precision
        for q in 0..kmax {
            for c in before.saturating_sub(q)..cols {
                let (a, b) = (new + c, first + q + c);
                out[q * P + c] = pair_distance(frames, dim, norms, a, b, products[(P - 1 + q) * P + c]);
            }
        }
    }
}

/// A panel's dot products as [`to_distances`] reads them: `g[q * P + c]` (`P` =
/// [`PANEL_STEPS`]) is the product of new frame `c` (squared norm `na[c]`) and the frame of
/// lag row `q` (`nb[q + c]`), for `q < kmax` and `c < cols`; the pairs with `q + c < before`
/// have none.
struct Products<'a> {
    g: &'a [f64],
    na: &'a [f64],
    nb: &'a [f64],
    kmax: usize,
    cols: usize,
    before: usize,
}

/// `out[q * P + c]` = the distance of each pair of `p` (0 for a pair without a product);
/// whether any pair was closer than [`DIRECT_BELOW`] (its value is then to be computed
/// directly).
fn to_distances(p: &Products, out: &mut [f64]) -> bool {
    #[cfg(target_arch = "x86_64")]
    if super::cpu::avx() {
        // SAFETY: the CPU has AVX (checked just above).
        return unsafe { to_distances_avx(p, out) };
    }
    to_distances_body(p, out)
}

/// [`to_distances`] compiled with AVX (the same values: a square root is exact).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn to_distances_avx(p: &Products, out: &mut [f64]) -> bool {
    to_distances_body(p, out)
}

#[inline(always)]
fn to_distances_body(p: &Products, out: &mut [f64]) -> bool {
    let Products { g, na, nb, kmax, cols, before } = *p;
    const P: usize = PANEL_STEPS;
    let mut close = false;
    for q in 0..kmax {
        let skip = before.saturating_sub(q).min(cols);
        out[q * P..q * P + skip].fill(0.0);
        let g = &g[q * P + skip..q * P + cols];
        let nb = &nb[q + skip..q + cols];
        let row = &mut out[q * P + skip..q * P + cols];
        for (((o, &g), &a), &b) in row.iter_mut().zip(g).zip(&na[skip..cols]).zip(nb) {
            let sq = a + b - 2.0 * g;
            close |= sq < DIRECT_BELOW * (a + b);
            *o = sq.max(0.0).sqrt();
        }
    }
    close
}

/// `|a|^2`, in four running sums (vector lanes; the product form needs no particular order).
pub(crate) fn squared_norm(a: &[f64]) -> f64 {
    let mut s = [0.0; 4];
    let mut quads = a.chunks_exact(4);
    for q in &mut quads {
        for (s, x) in s.iter_mut().zip(q) {
            *s += x * x;
        }
    }
    let rest: f64 = quads.remainder().iter().map(|x| x * x).sum();
    (s[0] + s[1]) + (s[2] + s[3]) + rest
}

/// The distance of frames `a` and `b` of `frames` whose dot product is `product`: by the
/// product form, or directly where that would lose digits ([`DIRECT_BELOW`]).
fn pair_distance(frames: &[f64], dim: usize, norms: &[f64], a: usize, b: usize, product: f64) -> f64 {
    let sq = norms[a] + norms[b] - 2.0 * product;
    if sq < DIRECT_BELOW * (norms[a] + norms[b]) {
        direct(&frames[a * dim..(a + 1) * dim], &frames[b * dim..(b + 1) * dim])
    } else {
        sq.sqrt()
    }
}

/// `|a - b|`, coordinate by coordinate (the scalar distance).
fn direct(a: &[f64], b: &[f64]) -> f64 {
    super::distance(Distance::Euclidean, a, b)
}

/// The mean of `frames` (`m * dim` values, row-major), coordinate by coordinate.
pub(crate) fn mean(frames: &[f64], dim: usize) -> Vec<f64> {
    let m = frames.len() / dim.max(1);
    let mut mean = vec![0.0; dim];
    for f in frames.chunks_exact(dim.max(1)) {
        mean.iter_mut().zip(f).for_each(|(s, x)| *s += x);
    }
    if m > 0 {
        mean.iter_mut().for_each(|s| *s /= m as f64);
    }
    mean
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Far from the origin, close together, identical: every distance to 1e-11 of the direct
    /// one, and identical frames exactly 0 apart.
    #[test]
    fn product_distances_equal_direct_ones() {
        let dim = 7;
        let m = 150;
        let raw: Vec<f64> = (0..m * dim)
            .map(|i| {
                let (t, e) = (i / dim, i % dim);
                // frames 80..85 are one held pose; the rest move a little, far from 0
                let t = if (80..85).contains(&t) { 80 } else { t };
                1000.0 * (e + 1) as f64 + (t as f64 * 0.3 + e as f64).sin() * 1e-2
            })
            .collect();
        let mu = mean(&raw, dim);
        let frames: Vec<f64> = raw.chunks_exact(dim).flat_map(|f| f.iter().zip(&mu).map(|(x, u)| x - u)).collect();
        let norms: Vec<f64> = frames.chunks_exact(dim).map(|f| f.iter().map(|x| x * x).sum()).collect();
        let want = |a: usize, b: usize| direct(&raw[a * dim..(a + 1) * dim], &raw[b * dim..(b + 1) * dim]);
        let (kmax, new, cols) = (70, 78, 50);
        let mut products = Vec::new();
        // with the oldest 20 frames left out, the rest are the same
        for before in [0, 20] {
            let mut out = vec![f64::NAN; kmax * PANEL_STEPS];
            panel_distances(&frames, dim, &norms, new, kmax, cols, before, &mut products, &mut out);
            for q in 0..kmax {
                for c in 0..cols {
                    let (a, b) = (new + c, new + c - kmax + q);
                    if b < new - kmax + before {
                        // (the products buffer holds the last panel's: none is read)
                        assert_eq!(out[q * PANEL_STEPS + c], 0.0, "{a} {b}");
                        continue;
                    }
                    let (got, want) = (out[q * PANEL_STEPS + c], want(a, b));
                    assert!((got - want).abs() <= 1e-11 * want, "{a} {b}: {got} vs {want}");
                    if (80..85).contains(&a) && (80..85).contains(&b) {
                        assert_eq!(got, 0.0);
                    }
                }
            }
        }
    }
}
