//! The distance kernel in vector form, with run-time CPU dispatch (issue 9).
//!
//! The distances from one feature frame to many others are computed with the others in
//! **lanes**: frames stored dimension by dimension (row `e` holds coordinate `e` of every
//! frame), so each lane sums its own coordinates in the same order as the scalar
//! [`distance`](super::distance) does. The result is bit-identical to it, yet the loop runs
//! 4 lanes wide (AVX) or 2 (SSE2, NEON) without a reordered reduction. No FMA is used here,
//! for the same reason: every CPU gives the same distances.

use super::params::Distance;

/// Lanes per pass: the running sums of a block stay in L1 while the block's coordinate rows
/// stream through in order (each row a contiguous run, so the hardware prefetches it; a
/// register-sized block would jump between `dim` rows instead).
const BLOCK: usize = 256;

/// A stored coordinate: `f64`, or `f32` for a window kept at half the size
/// ([`Store::F32`](super::Store)). Distances are always summed in `f64`: an `f32` value is
/// widened exactly, so a distance to a stored frame is the scalar distance to that frame
/// rounded to `f32`, bit for bit.
pub trait Lane: Copy + Send + Sync + 'static {
    /// The value as `f64` (exact).
    fn value(self) -> f64;
}

impl Lane for f64 {
    #[inline(always)]
    fn value(self) -> f64 {
        self
    }
}

impl Lane for f32 {
    #[inline(always)]
    fn value(self) -> f64 {
        self as f64
    }
}

/// `out[q] = d(a, b_q)` for `q` in `0..out.len()`, where coordinate `e` of frame `b_q` is
/// `rows[e * stride + q]`. `norms[q]` is `b_q`'s squared norm and `norm_a` `a`'s (both
/// summed in coordinate order; read only for the cosine distance).
pub fn distances_to<R: Lane>(
    kind: Distance,
    a: &[f64],
    norm_a: f64,
    rows: &[R],
    stride: usize,
    norms: &[f64],
    out: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if super::cpu::avx() {
            // SAFETY: the CPU has AVX (checked just above).
            return unsafe { distances_avx(kind, a, norm_a, rows, stride, norms, out) };
        }
    }
    distances_body(kind, a, norm_a, rows, stride, norms, out)
}

/// [`distances_to`] compiled with AVX enabled.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
fn distances_avx<R: Lane>(
    kind: Distance,
    a: &[f64],
    norm_a: f64,
    rows: &[R],
    stride: usize,
    norms: &[f64],
    out: &mut [f64],
) {
    distances_body(kind, a, norm_a, rows, stride, norms, out)
}

#[inline(always)]
fn distances_body<R: Lane>(
    kind: Distance,
    a: &[f64],
    norm_a: f64,
    rows: &[R],
    stride: usize,
    norms: &[f64],
    out: &mut [f64],
) {
    let count = out.len();
    let dim = a.len();
    assert!(dim == 0 || rows.len() >= (dim - 1) * stride + count, "rows too short");
    let mut q0 = 0;
    while q0 < count {
        let w = BLOCK.min(count - q0);
        let mut acc = [0.0f64; BLOCK];
        for (e, &x) in a.iter().enumerate() {
            let row = &rows[e * stride + q0..e * stride + q0 + w];
            accumulate(kind, &mut acc[..w], x, row);
        }
        finish(
            kind,
            &acc[..w],
            norm_a,
            if kind == Distance::Cosine { &norms[q0..q0 + w] } else { &[] },
            &mut out[q0..q0 + w],
        );
        q0 += w;
    }
}

/// Most frames one block of the vector distance kernels takes at once (and so most frames a
/// live block of [`MultiSegmenter::push_block`](super::MultiSegmenter::push_block) holds).
pub const MAX_MANY: usize = 16;

/// [`distances_to`] for several frames at once, reading `rows` once: frame `b` is
/// `a[b * dim..(b + 1) * dim]` (squared norm `norms_a[b]`), and
/// `out[b * count + q] = d(a_b, b_q)` for `q` in `0..count`. At most [`MAX_MANY`] frames.
#[allow(clippy::too_many_arguments)]
pub fn distances_many<R: Lane>(
    kind: Distance,
    a: &[f64],
    dim: usize,
    norms_a: &[f64],
    rows: &[R],
    stride: usize,
    norms: &[f64],
    count: usize,
    out: &mut [f64],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if super::cpu::avx() {
            // SAFETY: the CPU has AVX (checked just above).
            return unsafe { many_avx(kind, a, dim, norms_a, rows, stride, norms, count, out) };
        }
    }
    many_body(kind, a, dim, norms_a, rows, stride, norms, count, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[allow(clippy::too_many_arguments)]
fn many_avx<R: Lane>(
    kind: Distance,
    a: &[f64],
    dim: usize,
    norms_a: &[f64],
    rows: &[R],
    stride: usize,
    norms: &[f64],
    count: usize,
    out: &mut [f64],
) {
    many_body(kind, a, dim, norms_a, rows, stride, norms, count, out)
}

/// Lanes per pass of [`distances_many`]: a whole window of frames in one pass, so its rows
/// stream through memory in order (the sums of the block's frames stay in L1).
const MANY_BLOCK: usize = 256;

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn many_body<R: Lane>(
    kind: Distance,
    a: &[f64],
    dim: usize,
    norms_a: &[f64],
    rows: &[R],
    stride: usize,
    norms: &[f64],
    count: usize,
    out: &mut [f64],
) {
    let frames = a.len() / dim.max(1);
    assert!(frames <= MAX_MANY && out.len() >= frames * count, "too many frames or too short an output");
    assert!(dim == 0 || rows.len() >= (dim - 1) * stride + count, "rows too short");
    let mut acc = [[0.0f64; MANY_BLOCK]; MAX_MANY];
    let mut q0 = 0;
    while q0 < count {
        let w = MANY_BLOCK.min(count - q0);
        acc.iter_mut().take(frames).for_each(|x| x.iter_mut().for_each(|v| *v = 0.0));
        for e in 0..dim {
            // one coordinate row, read once for every frame of the block
            let row = &rows[e * stride + q0..e * stride + q0 + w];
            for (b, sums) in acc.iter_mut().enumerate().take(frames) {
                accumulate(kind, &mut sums[..w], a[b * dim + e], row);
            }
        }
        for (b, sums) in acc.iter().enumerate().take(frames) {
            let norms_q = if kind == Distance::Cosine { &norms[q0..q0 + w] } else { &[] };
            let norm_a = norms_a.get(b).copied().unwrap_or(0.0);
            finish(kind, &sums[..w], norm_a, norms_q, &mut out[b * count + q0..b * count + q0 + w]);
        }
        q0 += w;
    }
}

/// One coordinate's term added to every lane, as the scalar distance adds it.
#[inline(always)]
fn accumulate<R: Lane>(kind: Distance, acc: &mut [f64], x: f64, row: &[R]) {
    let row = row.iter().map(|y| y.value());
    match kind {
        Distance::Euclidean => acc.iter_mut().zip(row).for_each(|(s, y)| *s += (x - y) * (x - y)),
        Distance::Cityblock => acc.iter_mut().zip(row).for_each(|(s, y)| *s += (x - y).abs()),
        Distance::Cosine => acc.iter_mut().zip(row).for_each(|(s, y)| *s += x * y),
    }
}

/// The distances from the lane sums (the scalar distance's last step).
#[inline(always)]
fn finish(kind: Distance, acc: &[f64], norm_a: f64, norms: &[f64], out: &mut [f64]) {
    match kind {
        Distance::Euclidean => out.iter_mut().zip(acc).for_each(|(o, s)| *o = s.sqrt()),
        Distance::Cityblock => out.copy_from_slice(acc),
        Distance::Cosine => {
            for ((o, &ab), &bb) in out.iter_mut().zip(acc).zip(norms) {
                *o = cosine(ab, norm_a, bb);
            }
        }
    }
}

/// The cosine distance from the dot product and the two squared norms.
#[inline(always)]
pub(crate) fn cosine(ab: f64, aa: f64, bb: f64) -> f64 {
    match (aa == 0.0, bb == 0.0) {
        (true, true) => 0.0,
        (true, false) | (false, true) => 1.0,
        _ => 1.0 - ab / (aa.sqrt() * bb.sqrt()),
    }
}

/// Squared norm summed in coordinate order (as the scalar cosine distance sums it).
pub fn squared_norm(a: &[f64]) -> f64 {
    let mut s = 0.0;
    for x in a {
        s += x * x;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::super::distance;
    use super::*;

    /// Bit-identical to the scalar distance, for every kind, full and partial blocks, zero
    /// frames included (the cosine's special cases).
    #[test]
    fn lanes_equal_the_scalar_distance_exactly() {
        let dim = 7;
        let count = 2 * BLOCK + 5;
        let mut v = 0.3f64;
        let mut next = || {
            v = (v * 3.7 + 0.11).fract();
            v * 10.0 - 5.0
        };
        let frames: Vec<Vec<f64>> =
            (0..count).map(|q| if q % 9 == 4 { vec![0.0; dim] } else { (0..dim).map(|_| next()).collect() }).collect();
        let mut rows = vec![0.0; dim * count];
        for (q, f) in frames.iter().enumerate() {
            for e in 0..dim {
                rows[e * count + q] = f[e];
            }
        }
        let norms: Vec<f64> = frames.iter().map(|f| squared_norm(f)).collect();
        // several frames at once give the same, bit for bit
        let many: Vec<f64> = frames[..5].iter().flatten().copied().collect();
        for kind in [Distance::Euclidean, Distance::Cityblock, Distance::Cosine] {
            let mut out = vec![f64::NAN; 5 * count];
            distances_many(kind, &many, dim, &norms[..5], &rows, count, &norms, count, &mut out);
            for b in 0..5 {
                for q in 0..count {
                    let want = distance(kind, &frames[b], &frames[q]);
                    assert_eq!(out[b * count + q].to_bits(), want.to_bits(), "{kind:?} frame {b} lane {q}");
                }
            }
        }
        for a in [frames[3].clone(), vec![0.0; dim]] {
            for kind in [Distance::Euclidean, Distance::Cityblock, Distance::Cosine] {
                let mut out = vec![f64::NAN; count];
                distances_to(kind, &a, squared_norm(&a), &rows, count, &norms, &mut out);
                for q in 0..count {
                    assert_eq!(out[q].to_bits(), distance(kind, &a, &frames[q]).to_bits(), "{kind:?} lane {q}");
                }
            }
        }
    }
}
