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

/// The derivative of `x` per second: the five-point central difference inside (exact for a
/// quartic, so its response stays that of a true derivative up to a quarter of the frame rate
/// and the same motion differentiates alike at any rate), three points next to the ends, one
/// side at them.
pub fn derivative(x: &[f64], fps: f64) -> Vec<f64> {
    let n = x.len();
    (0..n)
        .map(|t| match n {
            0 | 1 => 0.0,
            _ if t == 0 => (x[1] - x[0]) * fps,
            _ if t == n - 1 => (x[n - 1] - x[n - 2]) * fps,
            _ if t == 1 || t == n - 2 => (x[t + 1] - x[t - 1]) * 0.5 * fps,
            _ => (x[t - 2] - 8.0 * x[t - 1] + 8.0 * x[t + 1] - x[t + 2]) * fps / 12.0,
        })
        .collect()
}

/// Shortest and longest stride looked for, seconds: from a sprint (about 0.45 s a stride)
/// to a very slow walk (a stride a cadence of 40 steps a minute takes: 3 s).
pub const STRIDE_SECONDS: (f64, f64) = (0.3, 3.0);

/// The common period of `signals` (each values and which of them were seen, sampled at
/// `fps`) in seconds, from their pooled autocorrelation over the frames seen (a filled gap is
/// no evidence of a period): the lag in [`STRIDE_SECONDS`] where the mean-removed signals best
/// match themselves, with the correlation there (at most 1, less the longer the lag; near 0
/// for signals that do not repeat). `None` when fewer than two of the shortest periods are seen or they are flat.
pub fn period(signals: &[(&[f64], &[bool])], fps: f64) -> Option<(f64, f64)> {
    let lo = (STRIDE_SECONDS.0 * fps).round().max(2.0) as usize;
    let longest = signals.iter().map(|(x, s)| x.len().min(s.len())).max().unwrap_or(0);
    let hi = ((STRIDE_SECONDS.1 * fps).round() as usize).min(longest / 2);
    if hi <= lo {
        return None;
    }
    // each signal mean-removed over its seen frames (0 elsewhere), and its energy
    let centred: Vec<(Vec<f64>, usize, f64)> = signals
        .iter()
        .filter_map(|&(x, seen)| {
            let n = x.len().min(seen.len());
            let count = seen[..n].iter().filter(|&&s| s).count();
            if count == 0 {
                return None;
            }
            let mean = (0..n).filter(|&t| seen[t]).map(|t| x[t]).sum::<f64>() / count as f64;
            let c: Vec<f64> = (0..n).map(|t| if seen[t] { x[t] - mean } else { 0.0 }).collect();
            let energy = c.iter().map(|v| v * v).sum::<f64>() / count as f64;
            (energy > 0.0).then_some((c, count, energy))
        })
        .collect();
    if centred.is_empty() {
        return None;
    }
    // the correlation at each lag, over all the frames seen (the biased estimate: a long lag
    // has fewer pairs and counts less, so noise at few pairs makes no peak); the first peak
    // that comes within 90 % of the best is the period (a multiple correlates as well)
    let total: f64 = centred.iter().map(|(_, count, _)| *count as f64).sum();
    let r: Vec<f64> = (lo..=hi)
        .map(|lag| {
            let sum: f64 = centred
                .iter()
                .filter(|(c, ..)| lag < c.len())
                .map(|(c, _, energy)| {
                    c[..c.len() - lag].iter().zip(&c[lag..]).map(|(a, b)| a * b).sum::<f64>() / energy
                })
                .sum();
            sum / total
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

/// The local maximum (`sign` 1) or minimum (`sign` -1) of `s` that best marks an event
/// expected at frame `centre` give or take `half` frames: each extreme inside the window
/// scores its height above the window's lowest value times `1 - (d / half)^2`, `d` its
/// distance from `centre`, so a peak fades out towards the window's edges instead of
/// dropping out at a frame (the same peak wins at any frame rate). `None` without one.
pub fn extremum(s: &[f64], centre: f64, half: f64, sign: f64) -> Option<usize> {
    if s.len() < 3 || !(half > 0.0) {
        return None;
    }
    let lo = ((centre - half).ceil().max(1.0)) as usize;
    let hi = ((centre + half).floor().max(0.0) as usize).min(s.len() - 2);
    if hi < lo {
        return None;
    }
    let floor = (lo..=hi).map(|i| sign * s[i]).fold(f64::INFINITY, f64::min);
    let score = |i: usize| (sign * s[i] - floor) * (1.0 - ((i as f64 - centre) / half).powi(2));
    (lo..=hi)
        .filter(|&i| sign * s[i] >= sign * s[i - 1] && sign * s[i] >= sign * s[i + 1])
        .max_by(|&a, &b| score(a).total_cmp(&score(b)))
}

/// Where between frames the extreme at frame `i` of `s` lies: the vertex of the parabola
/// through `i - 1`, `i` and `i + 1` (`i` itself at the ends or on a flat top).
pub fn refined(s: &[f64], i: usize) -> f64 {
    if i == 0 || i + 1 >= s.len() {
        return i as f64;
    }
    let (a, b, c) = (s[i - 1], s[i], s[i + 1]);
    let curve = a - 2.0 * b + c;
    if curve == 0.0 { i as f64 } else { i as f64 + (0.5 * (a - c) / curve).clamp(-0.5, 0.5) }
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
        let all = vec![true; 1200];
        let (p, r) = period(&[(&x, &all)], fps).unwrap();
        // the biased estimate: (1200 - 132) / 1200 of a perfect match at the 132-frame lag
        assert!((p - 1.1).abs() < 1.5 / fps && (r - 1068.0 / 1200.0).abs() < 0.01, "{p} {r}");
        // a gap held at one value changes nothing once it is marked unseen
        let mut held = x.clone();
        let mut seen = all.clone();
        for t in 300..600 {
            (held[t], seen[t]) = (x[299], false);
        }
        let (q, _) = period(&[(&held, &seen)], fps).unwrap();
        assert!((q - 1.1).abs() < 1.5 / fps, "{q}");
        assert!(period(&[(&vec![2.0; 1200], &all)], fps).is_none());
        assert!(period(&[(&x[..50], &all)], fps).is_none());
    }

    #[test]
    fn derivatives_and_extrema_by_hand() {
        assert_eq!(derivative(&[0.0, 1.0, 4.0, 9.0], 2.0), vec![2.0, 4.0, 8.0, 10.0]);
        // t^3 at frames 0..6, 1 fps: the five-point rule is exact (3 t^2) inside
        let cube: Vec<f64> = (0..7).map(|t| (t as f64).powi(3)).collect();
        assert_eq!(derivative(&cube, 1.0)[2..5], [12.0, 27.0, 48.0]);
        let s = [0.0, 3.0, 1.0, 5.0, 2.0, 2.0, -1.0, 0.0];
        // maxima at 1 (3) and 3 (5) over a floor of -1: from 3.5 give or take 10, 3 scores
        // 6 * 0.9975, 1 scores 4 * 0.9375
        assert_eq!(extremum(&s, 3.5, 10.0, 1.0), Some(3));
        // from 0.5 give or take 3: 1 scores (3 - 1) * (1 - 1/9), 3 scores (5 - 1) * (1 - 25/36)
        assert_eq!(extremum(&s, 0.5, 3.0, 1.0), Some(1));
        assert_eq!(extremum(&s, 3.5, 4.0, -1.0), Some(6));
        assert_eq!(extremum(&s, 3.0, 0.5, -1.0), None);
        assert_eq!(extremum(&s, 1.5, 0.6, -1.0), Some(2));
        // a parabola sampled off its vertex: (t - 2.3)^2 at 1, 2, 3 has its vertex at 2.3
        let p: Vec<f64> = (0..5).map(|t| (t as f64 - 2.3).powi(2)).collect();
        assert!((refined(&p, 2) - 2.3).abs() < 1e-12 && refined(&p, 0) == 0.0);
    }
}
