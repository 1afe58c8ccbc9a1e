//! Tests of the register tiles: against the sums written out, and portable against vector.

use super::*;
use crate::segment::distance;

fn block(dim: usize, frames: usize, stride: usize) -> Vec<f64> {
    let mut b = vec![f64::NAN; dim * stride];
    for e in 0..dim {
        for j in 0..frames {
            b[e * stride + j] = ((e * 31 + j * 7) as f64 * 0.173).sin() * (1.0 + e as f64);
        }
    }
    b
}

/// Each tile's distance equals the scalar distance of the two frames, with a number of lags
/// that is not a multiple of a tile's.
#[test]
fn band_distances_are_the_distances() {
    let (dim, kmax, cols, stride) = (5, 13, 12, 40);
    let b = block(dim, kmax + cols, stride);
    let frame = |j: usize| (0..dim).map(|e| b[e * stride + j]).collect::<Vec<f64>>();
    let norms: Vec<f64> = (0..kmax + cols).map(|j| frame(j).iter().map(|x| x * x).sum()).collect();
    for kind in [Distance::Cityblock, Distance::Cosine] {
        let mut out = vec![f64::NAN; kmax * cols];
        band_distances(kind, &b, stride, dim, kmax, cols, &norms, &mut out, cols);
        for q in 0..kmax {
            for c in 0..cols {
                let want = distance(kind, &frame(kmax + c), &frame(c + q));
                let got = out[q * cols + c];
                assert!((got - want).abs() <= 1e-13 * (1.0 + want), "{kind:?} q {q} c {c}: {got} vs {want}");
            }
        }
    }
}

/// The portable tiles give what the vector ones give (to the rounding of fused
/// multiply-adds), so a CPU without AVX2 segments the same.
#[test]
fn portable_tiles_match_the_vector_ones() {
    let (dim, stride) = (7, 30);
    let b = block(dim, 20, stride);
    // five lags of four steps, rows 6 apart in the output
    let ld = 6;
    for kind in [Distance::Cityblock, Distance::Cosine] {
        let mut portable = vec![f64::NAN; 5 * ld];
        distance_tile(kind, &b, stride, dim, 12, 2, 5, &mut portable, 1, ld);
        for j in 0..5 {
            for l in 0..STEPS {
                let (n, p) = (12 + l, 2 + j + l);
                let sum: f64 = (0..dim)
                    .map(|e| {
                        let (x, y) = (b[e * stride + n], b[e * stride + p]);
                        match kind {
                            Distance::Cityblock => (x - y).abs(),
                            _ => x * y,
                        }
                    })
                    .sum();
                let want = sum;
                assert!((portable[1 + j * ld + l] - want).abs() < 1e-12, "{kind:?}");
            }
        }
        #[cfg(target_arch = "x86_64")]
        if fast() {
            let mut vector = vec![f64::NAN; 5 * ld];
            // SAFETY: AVX2 and FMA checked; columns 12..16 and 2..10 of 7 rows are in
            // `b`, and the writes reach index 1 + 4 * 6 + 3 < 30.
            unsafe { avx::distance_tile(kind, &b, stride, dim, 12, 2, 5, &mut vector, 1, ld) };
            for (p, v) in portable.iter().zip(&vector) {
                // the places no tile writes stay NaN in both
                assert!((p.is_nan() && v.is_nan()) || (p - v).abs() < 1e-12 * (1.0 + p.abs()), "{kind:?}: {p} vs {v}");
            }
        }
    }
}
