//! Gap filling for optical markers (ALGORITHM.md section 1): a coordinate that is NaN or
//! exactly 0 is missing; each coordinate column is filled by monotone cubic (PCHIP)
//! interpolation between its first and last recorded samples, and is 0 outside them.

/// Whether a coordinate value counts as a gap.
#[inline]
pub fn is_gap(v: f64) -> bool {
    v.is_nan() || v == 0.0
}

/// Fills the gaps (NaN or exactly 0) of every column of a `frames x cols` row-major matrix
/// in place. Returns the number of values filled (inside recorded ranges) plus those set to
/// 0 outside them.
pub fn fill_gaps(data: &mut [f64], cols: usize) -> usize {
    fill_gaps_where(data, cols, is_gap)
}

/// Fills the gaps of a clip by its format's convention: Qualisys TSV marks a missing marker
/// with exact zeros (as the author's script assumes), CSV with empty cells (NaN), so a CSV's
/// exact zeros, a joint at the origin say, are data.
pub fn fill_clip_gaps(clip: &mut super::Clip) -> usize {
    let dim = clip.dim();
    match gap_rule(clip.format) {
        Some(gap) => fill_gaps_where(&mut clip.positions, dim, gap),
        None => 0,
    }
}

/// `clip` with its gaps filled ([`fill_clip_gaps`]) and how many values were: the clip
/// itself when it has none (a skeleton's format never has), so the frames are copied only
/// when something is to be filled.
pub fn filled(clip: &super::Clip) -> (std::borrow::Cow<'_, super::Clip>, usize) {
    match gap_rule(clip.format) {
        Some(gap) if clip.positions.iter().any(|&v| gap(v)) => {
            let mut owned = clip.clone();
            let count = fill_clip_gaps(&mut owned);
            (std::borrow::Cow::Owned(owned), count)
        }
        _ => (std::borrow::Cow::Borrowed(clip), 0),
    }
}

/// What a gap is in `format`'s files (`None`: it has none).
fn gap_rule(format: super::Format) -> Option<fn(f64) -> bool> {
    match format {
        super::Format::Tsv => Some(is_gap),
        super::Format::Csv | super::Format::C3d => Some(f64::is_nan),
        _ => None,
    }
}

/// Fills the values for which `gap` holds, as [`fill_gaps`].
pub fn fill_gaps_where(data: &mut [f64], cols: usize, gap: fn(f64) -> bool) -> usize {
    if cols == 0 {
        return 0;
    }
    let frames = data.len() / cols;
    let mut xs = Vec::with_capacity(frames);
    let mut ys = Vec::with_capacity(frames);
    let mut filled = 0;
    for c in 0..cols {
        xs.clear();
        ys.clear();
        for f in 0..frames {
            let v = data[f * cols + c];
            if !gap(v) {
                xs.push(f as f64);
                ys.push(v);
            }
        }
        if xs.len() == frames {
            continue;
        }
        let pchip = Pchip::new(&xs, &ys);
        for f in 0..frames {
            let v = &mut data[f * cols + c];
            if gap(*v) {
                *v = pchip.as_ref().map_or(0.0, |p| p.eval(f as f64));
                filled += 1;
            }
        }
    }
    filled
}

/// Piecewise cubic Hermite interpolant with Fritsch–Carlson slopes, as Matlab/Octave
/// `interp1(..., 'pchip')` and SciPy's `PchipInterpolator`. Evaluates to 0 outside the knots.
#[derive(Clone, Debug)]
pub struct Pchip<'a> {
    x: &'a [f64],
    y: &'a [f64],
    d: Vec<f64>,
}

fn sign(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl<'a> Pchip<'a> {
    /// An interpolant through strictly increasing `x` and `y`; `None` without knots.
    pub fn new(x: &'a [f64], y: &'a [f64]) -> Option<Self> {
        let n = x.len();
        if n == 0 || n != y.len() {
            return None;
        }
        let mut d = vec![0.0; n];
        if n == 2 {
            let m = (y[1] - y[0]) / (x[1] - x[0]);
            d = vec![m, m];
        } else if n > 2 {
            let h: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
            let m: Vec<f64> = (0..n - 1).map(|k| (y[k + 1] - y[k]) / h[k]).collect();
            for k in 1..n - 1 {
                if sign(m[k - 1]) * sign(m[k]) > 0.0 {
                    let w1 = 2.0 * h[k] + h[k - 1];
                    let w2 = h[k] + 2.0 * h[k - 1];
                    d[k] = (w1 + w2) / (w1 / m[k - 1] + w2 / m[k]);
                }
            }
            d[0] = end_slope(h[0], h[1], m[0], m[1]);
            d[n - 1] = end_slope(h[n - 2], h[n - 3], m[n - 2], m[n - 3]);
        }
        Some(Pchip { x, y, d })
    }

    /// Value at `t`: the Hermite cubic of the interval holding `t`, 0 outside the knots.
    pub fn eval(&self, t: f64) -> f64 {
        let (x, y, d) = (self.x, self.y, &self.d);
        let n = x.len();
        if t < x[0] || t > x[n - 1] {
            return 0.0;
        }
        if n == 1 {
            return y[0];
        }
        // interval k with x[k] <= t < x[k+1] (the last knot belongs to the last interval)
        let k = match x.binary_search_by(|v| v.partial_cmp(&t).expect("finite knots")) {
            Ok(i) => return y[i],
            Err(i) => i - 1,
        };
        let h = x[k + 1] - x[k];
        let delta = (y[k + 1] - y[k]) / h;
        let s = t - x[k];
        // the local polynomial form Matlab's pwch uses
        let c = (3.0 * delta - 2.0 * d[k] - d[k + 1]) / h;
        let b = (d[k] - 2.0 * delta + d[k + 1]) / (h * h);
        y[k] + s * (d[k] + s * (c + s * b))
    }
}

/// One-sided three-point end slope, kept shape-preserving.
fn end_slope(h0: f64, h1: f64, m0: f64, m1: f64) -> f64 {
    let d = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1);
    if sign(d) != sign(m0) {
        0.0
    } else if sign(m0) != sign(m1) && d.abs() > (3.0 * m0).abs() {
        3.0 * m0
    } else {
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pchip_reproduces_knots_and_lines() {
        let x = [0.0, 1.0, 3.0, 4.0];
        let y = [1.0, 2.0, 4.0, 5.0]; // a straight line y = x + 1
        let p = Pchip::new(&x, &y).unwrap();
        for t in [0.0, 0.5, 1.0, 2.0, 2.5, 3.7, 4.0] {
            assert!((p.eval(t) - (t + 1.0)).abs() < 1e-12, "t={t}");
        }
        assert_eq!(p.eval(-0.5), 0.0);
        assert_eq!(p.eval(4.5), 0.0);
    }

    #[test]
    fn pchip_slopes_and_values_by_hand() {
        // knots with a sign change, a flat end and unequal intervals:
        let x = [0.0, 1.0, 2.0, 4.0, 5.0];
        let y = [0.0, 1.0, 0.0, 2.0, 2.0];
        let p = Pchip::new(&x, &y).unwrap();
        // slopes: m = [1, -1, 1, 0]; interior d1 = 0 (sign change), d2 = 0, d3 = 0 (m = 0);
        // d0 = ((2+1)*1 - 1*(-1))/2 = 2, sign differs from m1 and |2| <= 3 -> 2;
        // d4 = ((2*1+2)*0 - 1*1)/3 = -1/3, sign differs from m3 = 0 -> 0.
        assert_eq!(p.d, vec![2.0, 0.0, 0.0, 0.0, 0.0]);
        // on [0,1]: h=1, delta=1, c = 3-4-0 = -1, b = 2-2+0 = 0 -> y = 2s - s^2
        assert!((p.eval(0.5) - 0.75).abs() < 1e-15);
        // on [2,4]: h=2, delta=1, d=0,0 -> c = 1.5, b = -0.5, y = 1.5 s^2 - 0.5 s^3
        assert!((p.eval(3.0) - 1.0).abs() < 1e-15);
        assert!((p.eval(2.5) - 0.3125).abs() < 1e-15);
    }

    #[test]
    fn gaps_inside_filled_outside_zeroed() {
        // 1 column, 7 frames: gap at the start, a gap in the middle, a NaN at the end
        let mut col = vec![0.0, 1.0, 2.0, 0.0, 4.0, 5.0, f64::NAN];
        let n = fill_gaps(&mut col, 1);
        assert_eq!(n, 3);
        assert_eq!(col, vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 0.0]);
        // an empty column stays zero, a full column is untouched
        let mut two = vec![0.0, 7.0, f64::NAN, 8.0];
        fill_gaps(&mut two, 2);
        assert_eq!(two, vec![0.0, 7.0, 0.0, 8.0]);
    }

    #[test]
    fn a_csvs_zeros_are_data_a_tsvs_are_gaps() {
        let clip = |format| super::super::Clip {
            names: vec!["a".into()],
            parents: vec![None],
            fps: 10.0,
            frames: 3,
            positions: vec![1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 3.0, 3.0, 3.0],
            format,
        };
        let mut csv = clip(super::super::Format::Csv);
        assert_eq!(fill_clip_gaps(&mut csv), 0);
        assert_eq!(csv.positions[3..6], [0.0, 0.0, 0.0]);
        let mut tsv = clip(super::super::Format::Tsv);
        assert_eq!(fill_clip_gaps(&mut tsv), 3);
        assert_eq!(tsv.positions[3..6], [2.0, 2.0, 2.0]);
        // an empty CSV cell (NaN) is still a gap
        let mut nan = clip(super::super::Format::Csv);
        nan.positions[4] = f64::NAN;
        assert_eq!(fill_clip_gaps(&mut nan), 1);
        assert_eq!(nan.positions[4], 2.0);
        // filled() copies only a clip with gaps, and fills it the same way
        let (same, count) = filled(&csv);
        assert!(matches!(same, std::borrow::Cow::Borrowed(_)) && count == 0);
        let gappy = clip(super::super::Format::Tsv);
        let (f, count) = filled(&gappy);
        assert_eq!((f.positions[3..6].to_vec(), count), (vec![2.0, 2.0, 2.0], 3));
        let mut bvh = clip(super::super::Format::Bvh);
        bvh.positions[4] = f64::NAN;
        assert!(matches!(filled(&bvh), (std::borrow::Cow::Borrowed(_), 0)));
    }
}
