//! The signal steps of the gait-event detector ([`super::gait`]): a zero-phase low-pass
//! filter, derivatives, a stride period from a signal's autocorrelation and local extrema.
//! Everything takes its time scale from the frame rate, so a take resampled to another rate
//! gives the same times.

/// A 2nd-order Butterworth low-pass at `cutoff` Hz run forward then backward over `x`
/// (sampled at `fps`), so its phase is zero: the same response as a gait lab's "filtfilt".
/// The ends are padded with `x`'s odd reflection (a straight line continues straight) and the
/// filter starts in the steady state of the first padded value.
pub fn lowpass(x: &[f64], cutoff: f64, fps: f64) -> Vec<f64> {
    let n = x.len();
    if n < 3 || !(cutoff > 0.0) || cutoff >= 0.5 * fps {
        return x.to_vec();
    }
    // bilinear transform with the cutoff pre-warped
    let k = (std::f64::consts::PI * cutoff / fps).tan();
    let norm = 1.0 / (1.0 + std::f64::consts::SQRT_2 * k + k * k);
    let b0 = k * k * norm;
    let (b1, b2) = (2.0 * b0, b0);
    let a1 = 2.0 * (k * k - 1.0) * norm;
    let a2 = (1.0 - std::f64::consts::SQRT_2 * k + k * k) * norm;
    // six periods of the cutoff on each side (at most the signal's own length): the start-up
    // transient of a slope has died out (to 1e-10 of it) before the signal begins
    let pad = ((6.0 * fps / cutoff).ceil() as usize).clamp(1, n - 1);
    let mut y: Vec<f64> = Vec::with_capacity(n + 2 * pad);
    y.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
    y.extend_from_slice(x);
    y.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
    let pass = |v: &mut Vec<f64>| {
        let (mut x1, mut x2, mut y1, mut y2) = (v[0], v[0], v[0], v[0]);
        for s in v.iter_mut() {
            let x0 = *s;
            let y0 = b0 * x0 + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
            (x2, x1, y2, y1) = (x1, x0, y1, y0);
            *s = y0;
        }
    };
    pass(&mut y);
    y.reverse();
    pass(&mut y);
    y.reverse();
    y[pad..pad + n].to_vec()
}

/// The derivative of `x` per second: central differences inside, one-sided at the ends.
pub fn derivative(x: &[f64], fps: f64) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|t| match n {
            0 | 1 => 0.0,
            _ if t == 0 => (x[1] - x[0]) * fps,
            _ if t == n - 1 => (x[n - 1] - x[n - 2]) * fps,
            _ => (x[t + 1] - x[t - 1]) * 0.5 * fps,
        })
        .collect()
}

/// Shortest and longest stride looked for, seconds: from a sprint (about 0.45 s a stride)
/// to a very slow walk (a stride a cadence of 40 steps a minute takes: 3 s).
pub const STRIDE_SECONDS: (f64, f64) = (0.3, 3.0);

/// The period of `x` (sampled at `fps`) in seconds, from its autocorrelation: the lag in
/// [`STRIDE_SECONDS`] where the mean-removed signal best matches itself, with the
/// correlation there (-1 to 1; near 0 for a signal that does not repeat). `None` when the
/// signal is shorter than two of the shortest periods or flat.
pub fn period(x: &[f64], fps: f64) -> Option<(f64, f64)> {
    let n = x.len();
    let lo = (STRIDE_SECONDS.0 * fps).round().max(2.0) as usize;
    let hi = ((STRIDE_SECONDS.1 * fps).round() as usize).min(n / 2);
    if hi <= lo {
        return None;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let c: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let energy = c.iter().map(|v| v * v).sum::<f64>() / n as f64;
    if !(energy > 0.0) {
        return None;
    }
    // the normalised (unbiased) correlation at each lag; the first peak that comes within
    // 90 % of the best is the period (a multiple of the period correlates as well)
    let r: Vec<f64> = (lo..=hi)
        .map(|lag| {
            let m = n - lag;
            c[..m].iter().zip(&c[lag..]).map(|(a, b)| a * b).sum::<f64>() / m as f64 / energy
        })
        .collect();
    let best = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let peak = (0..r.len()).find(|&i| {
        let left = i == 0 || r[i] >= r[i - 1];
        let right = i + 1 == r.len() || r[i] >= r[i + 1];
        left && right && r[i] >= 0.9 * best
    })?;
    Some(((lo + peak) as f64 / fps, r[peak]))
}

/// The frame in `lo..=hi` (clamped to `s`'s inner frames) of `s`'s largest local maximum
/// (`sign` 1) or smallest local minimum (`sign` -1), if it has one there.
pub fn extremum(s: &[f64], lo: isize, hi: isize, sign: f64) -> Option<usize> {
    if s.len() < 3 {
        return None;
    }
    let lo = lo.max(1) as usize;
    let hi = (hi.max(0) as usize).min(s.len() - 2);
    (lo..=hi)
        .filter(|&i| sign * s[i] >= sign * s[i - 1] && sign * s[i] >= sign * s[i + 1])
        .max_by(|&a, &b| (sign * s[a]).total_cmp(&(sign * s[b])))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lowpass_keeps_a_line_and_a_slow_sine_and_removes_a_fast_one() {
        let fps = 100.0;
        let line: Vec<f64> = (0..200).map(|t| 3.0 + 0.25 * t as f64).collect();
        for (a, b) in lowpass(&line, 6.0, fps).iter().zip(&line) {
            assert!((a - b).abs() < 1e-9, "{a} {b}");
        }
        let w = |f: f64| (0..400).map(move |t| (2.0 * std::f64::consts::PI * f * t as f64 / fps).sin());
        let slow: Vec<f64> = w(1.0).collect();
        let mixed: Vec<f64> = w(1.0).zip(w(30.0)).map(|(a, b)| a + b).collect();
        let out = lowpass(&mixed, 6.0, fps);
        // away from the ends: the 1 Hz sine passes (|H|^2 = 1/(1+(1/6)^4) = 0.9992), 30 Hz
        // is cut to (1/(1+5^4))^1 = 0.0016 of its amplitude
        for t in 100..300 {
            assert!((out[t] - slow[t] * 0.99923).abs() < 0.01, "{t}: {} {}", out[t], slow[t]);
        }
    }

    #[test]
    fn the_period_of_a_repeating_signal_and_of_none() {
        let fps = 120.0;
        let x: Vec<f64> = (0..1200).map(|t| (2.0 * std::f64::consts::PI * t as f64 / fps / 1.1).sin()).collect();
        let (p, r) = period(&x, fps).unwrap();
        assert!((p - 1.1).abs() < 1.5 / fps && r > 0.95, "{p} {r}");
        assert!(period(&vec![2.0; 1200], fps).is_none());
        assert!(period(&x[..50], fps).is_none());
    }

    #[test]
    fn derivatives_and_extrema_by_hand() {
        assert_eq!(derivative(&[0.0, 1.0, 4.0, 9.0], 2.0), vec![2.0, 4.0, 8.0, 10.0]);
        let s = [0.0, 3.0, 1.0, 5.0, 2.0, 2.0, -1.0, 0.0];
        assert_eq!(extremum(&s, 0, 7, 1.0), Some(3));
        assert_eq!(extremum(&s, 0, 2, 1.0), Some(1));
        assert_eq!(extremum(&s, 0, 7, -1.0), Some(6));
        assert_eq!(extremum(&s, 3, 3, -1.0), None);
        assert_eq!(extremum(&s, 1, 2, -1.0), Some(2));
    }
}
