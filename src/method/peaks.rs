//! Peak selection with judgment: a boundary must stand out from its neighbourhood.
//!
//! The paper takes every local maximum of the smoothed novelty above theta. On a long stretch
//! of steady motion the curve is flat and its tiny wiggles are maxima too. The picker (`PeakPicker`)
//! keeps a maximum only when
//!
//! - it is a local maximum and the highest one within `gap` frames on either side (so
//!   boundaries are more than `gap` frames apart: a minimum segment length);
//! - its **prominence** (how far the curve falls from it on both sides before rising higher,
//!   looked for within `horizon` frames) is at least `min_prominence` times the curve's
//!   running mean (a scale-free threshold: the same value works for millimetres and metres,
//!   30 and 120 fps), and at least `min_strength` times its own height.
//!
//! Each kept peak carries a **strength** in 0..1, `prominence / height`: 1 when the curve
//! falls to zero on both sides, near 0 for a ripple on a plateau.
//!
//! It is streaming (one smoothed value in, a peak `max(gap + 1, horizon)` frames later out), so
//! live streams and whole clips make the same choices; the running mean ignores the first
//! `warm` frames, whose values depend on how the clip's start is padded.

use serde::{Deserialize, Serialize};

/// Settings of the peak selection, in analysis frames and relative values.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeakOptions {
    /// Minimum distance between two boundaries, frames (at least 1).
    pub gap: usize,
    /// How far on each side the prominence's bases are looked for, frames.
    pub horizon: usize,
    /// Minimum prominence, as a multiple of the running mean of the curve.
    pub min_prominence: f64,
    /// Minimum strength (prominence / height), 0..1.
    pub min_strength: f64,
    /// Frames at the start left out of the running mean.
    pub warm: usize,
}

/// A peak kept by the selection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Peak {
    /// Index of the peak in the curve.
    pub index: usize,
    /// The curve's value there.
    pub value: f64,
    /// Prominence (same units as the curve).
    pub prominence: f64,
    /// `prominence / value`, in 0..1.
    pub strength: f64,
}

/// What the streaming picker says about a peak as the curve arrives
/// ([`PeakPicker::push_events`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum PeakEvent {
    /// A local maximum, one value after it, that is the highest within `gap` before it and
    /// stands out on its left (prominence and strength so far, from the left side only); the
    /// decision on it comes [`lag()`](PeakPicker::lag) values after it.
    Provisional(Peak),
    /// A kept peak (almost always announced as provisional before).
    Confirmed(Peak),
    /// A provisional peak that was not kept (as it was announced).
    Withdrawn(Peak),
}

/// Streaming peak selection over a curve fed one value at a time.
#[derive(Clone, Debug)]
pub(crate) struct PeakPicker {
    opts: PeakOptions,
    reach: usize,
    /// Provisional peaks not yet decided, oldest first (only with [`push_events`](Self::push_events)).
    announced: Vec<Peak>,
    /// Ring of the last `2 * reach + 1` values (NaN where the curve has no value).
    ring: Vec<f64>,
    seen: usize,
    sum: f64,
    count: usize,
    early_sum: f64,
    early_count: usize,
}

impl PeakPicker {
    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        8 * self.ring.capacity() + self.announced.capacity() * size_of::<Peak>()
    }

    /// A picker with these settings.
    pub fn new(opts: PeakOptions) -> Self {
        let gap = opts.gap.max(1);
        // deciding on a peak needs its neighbours' peaks, one value past the gap
        let reach = (gap + 1).max(opts.horizon).max(1);
        PeakPicker {
            opts: PeakOptions { gap, ..opts },
            reach,
            ring: vec![f64::NAN; 2 * reach + 1],
            announced: Vec::new(),
            seen: 0,
            sum: 0.0,
            count: 0,
            early_sum: 0.0,
            early_count: 0,
        }
    }

    /// Values taken since the start.
    pub fn seen(&self) -> usize {
        self.seen
    }

    /// Values between a value going in and the decision on it (`max(gap + 1, horizon)`).
    pub fn lag(&self) -> usize {
        self.reach
    }

    /// Forgets everything (a new stream).
    pub fn reset(&mut self) {
        *self = PeakPicker::new(self.opts);
    }

    /// Takes the curve's next value (index `seen`); returns the peak decided at index
    /// `seen - lag()`, if it is kept.
    pub fn push(&mut self, value: f64) -> Option<Peak> {
        self.store(value);
        let c = self.seen.checked_sub(1 + self.reach)?;
        self.decide(c, self.seen)
    }

    /// The decisions still owed at the end of the curve (the last `lag()` indices).
    pub fn finish(&mut self) -> Vec<Peak> {
        let end = self.seen;
        (end.saturating_sub(self.reach)..end).filter_map(|c| self.decide(c, end)).collect()
    }

    /// [`push`](Self::push) that also announces peaks early: a provisional peak one value
    /// after a local maximum, then its confirmation or withdrawal when it is decided. The
    /// confirmed peaks are exactly those `push` returns. No allocation after the first call.
    pub fn push_events(&mut self, value: f64, mut emit: impl FnMut(PeakEvent)) {
        if self.announced.capacity() == 0 {
            // at most one local maximum every other index among the undecided ones
            self.announced.reserve(self.reach + 2);
        }
        self.store(value);
        if let Some(p) = self.seen.checked_sub(2).and_then(|p| self.provisional(p)) {
            self.announced.push(p);
            emit(PeakEvent::Provisional(p));
        }
        if let Some(c) = self.seen.checked_sub(1 + self.reach) {
            let kept = self.decide(c, self.seen);
            self.settle(c, kept, &mut emit);
        }
    }

    /// [`finish`](Self::finish) as events: the last decisions, and every provisional peak
    /// still open withdrawn or confirmed.
    pub fn finish_events(&mut self, mut emit: impl FnMut(PeakEvent)) {
        let end = self.seen;
        for c in end.saturating_sub(self.reach)..end {
            let kept = self.decide(c, end);
            self.settle(c, kept, &mut emit);
        }
        for p in self.announced.drain(..) {
            emit(PeakEvent::Withdrawn(p));
        }
    }

    /// Reports the decision on index `c`, settling its provisional announcement if any.
    fn settle(&mut self, c: usize, kept: Option<Peak>, emit: &mut impl FnMut(PeakEvent)) {
        // older announcements were settled at their own index
        let open = self.announced.first().is_some_and(|p| p.index == c);
        match kept {
            Some(k) => {
                if open {
                    self.announced.remove(0);
                }
                emit(PeakEvent::Confirmed(k));
            }
            None if open => emit(PeakEvent::Withdrawn(self.announced.remove(0))),
            None => {}
        }
    }

    /// Stores the next value and counts it in the running mean.
    fn store(&mut self, value: f64) {
        let slots = self.ring.len();
        self.ring[self.seen % slots] = value;
        if value.is_finite() {
            if self.seen >= self.opts.warm {
                self.sum += value;
                self.count += 1;
            } else {
                self.early_sum += value;
                self.early_count += 1;
            }
        }
        self.seen += 1;
    }

    /// Index `p` (the value before the newest) as a provisional peak: a local maximum, the
    /// highest within `gap` before it, with its left side's prominence and strength meeting
    /// the thresholds.
    fn provisional(&self, p: usize) -> Option<Peak> {
        let v = self.get(p);
        if !(v.is_finite() && v > 0.0) {
            return None;
        }
        let lo = p.saturating_sub(self.reach).max(self.seen.saturating_sub(self.ring.len()));
        let at = |i: usize| if i >= lo && i < self.seen { self.get(i) } else { f64::NAN };
        if p >= 1 && at(p - 1) >= v || at(p + 1) > v {
            return None;
        }
        let is_peak = |i: usize| {
            let x = at(i);
            x.is_finite() && !(i >= 1 && at(i - 1) >= x) && !(at(i + 1) > x)
        };
        if (2..=self.opts.gap).any(|d| p >= d && is_peak(p - d) && at(p - d) >= v) {
            return None;
        }
        let mut base = v;
        for i in (p.saturating_sub(self.opts.horizon.max(1)).max(lo)..p).rev() {
            let x = self.get(i);
            if x > v {
                break;
            }
            if x.is_finite() {
                base = base.min(x);
            }
        }
        let prominence = v - base;
        let strength = (prominence / v).clamp(0.0, 1.0);
        (prominence >= self.opts.min_prominence * self.scale() && strength >= self.opts.min_strength).then_some(Peak {
            index: p,
            value: v,
            prominence,
            strength,
        })
    }

    fn get(&self, i: usize) -> f64 {
        self.ring[i % self.ring.len()]
    }

    fn scale(&self) -> f64 {
        if self.count > 0 {
            self.sum / self.count as f64
        } else if self.early_count > 0 {
            self.early_sum / self.early_count as f64
        } else {
            0.0
        }
    }

    /// Whether index `c` is a kept peak, with values known for indices `< end`.
    fn decide(&self, c: usize, end: usize) -> Option<Peak> {
        let v = self.get(c);
        if !(v.is_finite() && v > 0.0) {
            return None;
        }
        let lo = c.saturating_sub(self.reach).max(self.seen.saturating_sub(self.ring.len()));
        let known = |i: usize| i >= lo && i < end;
        // a local maximum (the first of equal values), and the highest local maximum
        // within `gap` on either side (the first wins a tie)
        let at = |i: usize| if known(i) { self.get(i) } else { f64::NAN };
        if c >= 1 && at(c - 1) >= v || at(c + 1) > v {
            return None;
        }
        let is_peak = |i: usize| {
            let x = at(i);
            x.is_finite() && !(i >= 1 && at(i - 1) >= x) && !(at(i + 1) > x)
        };
        for d in 2..=self.opts.gap {
            if c >= d && is_peak(c - d) && at(c - d) >= v {
                return None;
            }
            if is_peak(c + d) && at(c + d) > v {
                return None;
            }
        }
        let prominence = prominence(v, c, self.opts.horizon, |i| known(i).then(|| self.get(i)));
        let strength = (prominence / v).clamp(0.0, 1.0);
        if prominence < self.opts.min_prominence * self.scale() || strength < self.opts.min_strength {
            return None;
        }
        Some(Peak { index: c, value: v, prominence, strength })
    }
}

/// The prominence of the value `v` at index `c` of a curve: how far the curve falls from it on
/// each side, within `horizon` indices, before rising above it; the higher of the two bases
/// counts. `value_at(i)` is the curve at `i`, `None` where it is not known (the search on that
/// side stops there); NaN values are passed over.
pub fn prominence(v: f64, c: usize, horizon: usize, value_at: impl Fn(usize) -> Option<f64>) -> f64 {
    (v - base(v, c, horizon, &value_at, true).max(base(v, c, horizon, &value_at, false))).max(0.0)
}

/// How far the curve rose to the value `v` at index `c`: `v` less the lowest value within
/// `horizon` indices before it (the search stops where the curve is above `v` or unknown).
/// What a rule that decides at the peak can know of it, as [`prominence`] is for one that
/// waits for both sides.
pub fn rise(v: f64, c: usize, horizon: usize, value_at: impl Fn(usize) -> Option<f64>) -> f64 {
    (v - base(v, c, horizon, &value_at, true)).max(0.0)
}

/// The lowest value on one side of index `c` before the curve rises above `v`.
fn base(v: f64, c: usize, horizon: usize, value_at: &impl Fn(usize) -> Option<f64>, left: bool) -> f64 {
    let mut lo = v;
    for d in 1..=horizon.max(1) {
        let i = if left {
            match c.checked_sub(d) {
                Some(i) => i,
                None => break,
            }
        } else {
            c + d
        };
        let Some(x) = value_at(i) else { break };
        if x > v {
            break;
        }
        if x.is_finite() {
            lo = lo.min(x);
        }
    }
    lo
}

/// The kept peaks of a whole curve (`None` entries have no value).
pub(crate) fn pick_peaks(curve: &[Option<f64>], opts: PeakOptions) -> Vec<Peak> {
    let mut p = PeakPicker::new(opts);
    let mut out: Vec<Peak> = curve.iter().filter_map(|v| p.push(v.unwrap_or(f64::NAN))).collect();
    out.extend(p.finish());
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(gap: usize, horizon: usize, min_prominence: f64, min_strength: f64) -> PeakOptions {
        PeakOptions { gap, horizon, min_prominence, min_strength, warm: 0 }
    }

    fn curve(v: &[f64]) -> Vec<Option<f64>> {
        v.iter().map(|&x| Some(x)).collect()
    }

    #[test]
    fn prominence_and_strength_by_hand() {
        // peak 5 at index 3: bases 1 (left edge side) and 0 (right, nothing higher): prominence 4
        // peak 4 at index 6: left base 2 (before the higher 5), right 0: prominence 2
        // peak 2 at index 1: bases 1 and 1 (before the higher 5): prominence 1
        let c = curve(&[1.0, 2.0, 1.0, 5.0, 3.0, 2.0, 4.0, 0.0]);
        let p = pick_peaks(&c, opts(1, 10, 0.0, 0.0));
        let got: Vec<(usize, f64, f64)> = p.iter().map(|x| (x.index, x.value, x.prominence)).collect();
        assert_eq!(got, vec![(1, 2.0, 1.0), (3, 5.0, 4.0), (6, 4.0, 2.0)]);
        assert!((p[1].strength - 0.8).abs() < 1e-12 && (p[2].strength - 0.5).abs() < 1e-12);
        let strong = pick_peaks(&c, opts(1, 10, 0.0, 0.55));
        assert_eq!(strong.iter().map(|x| x.index).collect::<Vec<_>>(), vec![3]);
        // a short horizon sees less of the valley: peak 6 with horizon 1 has bases 2 and 0
        let short = pick_peaks(&c, opts(1, 1, 0.0, 0.0));
        assert_eq!(short.iter().map(|x| x.prominence).collect::<Vec<_>>(), vec![1.0, 2.0, 2.0]);
    }

    #[test]
    fn ripples_on_a_plateau_are_weak() {
        // a plateau at 10 with ripples of 0.1, one real peak of 20
        let mut v: Vec<f64> = (0..60).map(|i| 10.0 + 0.1 * ((i as f64) * 1.7).sin()).collect();
        v[30] = 20.0;
        let p = pick_peaks(&curve(&v), opts(3, 20, 0.0, 0.2));
        assert_eq!(p.iter().map(|x| x.index).collect::<Vec<_>>(), vec![30]);
        assert!(p[0].strength > 0.45);
    }

    #[test]
    fn relative_threshold_is_scale_free() {
        let v = [0.0, 1.0, 0.0, 0.0, 3.0, 0.0, 0.0, 1.2, 0.0, 0.0];
        let a: Vec<usize> = pick_peaks(&curve(&v), opts(1, 5, 2.5, 0.0)).iter().map(|p| p.index).collect();
        let scaled: Vec<f64> = v.iter().map(|x| x * 1000.0).collect();
        let b: Vec<usize> = pick_peaks(&curve(&scaled), opts(1, 5, 2.5, 0.0)).iter().map(|p| p.index).collect();
        // running mean 0.57 then 0.52: prominences of at least 1.43 / 1.3 keep only the 3
        assert_eq!(a, vec![4]);
        assert_eq!(a, b);
    }

    #[test]
    fn gap_keeps_the_higher_of_two_close_peaks() {
        let v = [0.0, 3.0, 0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0];
        let p: Vec<usize> = pick_peaks(&curve(&v), opts(3, 3, 0.0, 0.0)).iter().map(|p| p.index).collect();
        assert_eq!(p, vec![3, 8]);
        // equal neighbours: the first wins
        let v = [0.0, 2.0, 0.0, 2.0, 0.0];
        assert_eq!(pick_peaks(&curve(&v), opts(2, 2, 0.0, 0.0)).iter().map(|p| p.index).collect::<Vec<_>>(), vec![1]);
    }

    #[test]
    fn streaming_decides_lag_values_later() {
        let v = [0.0, 1.0, 5.0, 1.0, 0.0, 0.0, 0.0];
        let mut p = PeakPicker::new(opts(2, 3, 0.0, 0.0));
        assert_eq!(p.lag(), 3);
        let mut at = None;
        for (i, &x) in v.iter().enumerate() {
            if let Some(peak) = p.push(x) {
                at = Some((i, peak.index));
            }
        }
        assert_eq!(at, Some((5, 2)));
    }

    #[test]
    fn provisional_peaks_are_settled_once_and_confirm_what_push_keeps() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let mut rand = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for (gap, horizon, prom, strength) in
            [(1, 1, 0.0, 0.0), (3, 5, 0.5, 0.2), (8, 12, 0.25, 0.1), (2, 20, 1.0, 0.5)]
        {
            let o = PeakOptions { gap, horizon, min_prominence: prom, min_strength: strength, warm: 5 };
            // a smooth random curve with plateaus (ties) and a gap of NaN
            let mut x = 1.0;
            let curve: Vec<f64> = (0..600)
                .map(|i| {
                    if i % 7 != 0 {
                        x = (x + rand() - 0.5f64).max(0.0);
                    }
                    if (300..304).contains(&i) { f64::NAN } else { x }
                })
                .collect();
            let mut plain = PeakPicker::new(o);
            let mut want: Vec<Peak> = curve.iter().filter_map(|&v| plain.push(v)).collect();
            want.extend(plain.finish());
            let mut events = PeakPicker::new(o);
            let mut log: Vec<(usize, PeakEvent)> = Vec::new();
            for (i, &v) in curve.iter().enumerate() {
                events.push_events(v, |e| log.push((i, e)));
            }
            events.finish_events(|e| log.push((curve.len(), e)));
            let confirmed: Vec<Peak> =
                log.iter().filter_map(|(_, e)| if let PeakEvent::Confirmed(p) = e { Some(*p) } else { None }).collect();
            assert_eq!(confirmed, want, "{o:?}");
            // every provisional peak is announced one value after it and settled exactly once
            let mut open: Vec<Peak> = Vec::new();
            let mut announced = 0;
            for &(at, e) in &log {
                match e {
                    PeakEvent::Provisional(p) => {
                        assert_eq!(at, p.index + 1);
                        open.push(p);
                        announced += 1;
                    }
                    PeakEvent::Withdrawn(p) => {
                        let k = open.iter().position(|q| *q == p).expect("withdrawn without announcement");
                        open.remove(k);
                    }
                    PeakEvent::Confirmed(p) => open.retain(|q| q.index != p.index),
                }
            }
            assert!(open.is_empty() && announced >= want.len().min(1), "{o:?}: {announced} announced");
            // a confirmed peak is announced first unless the thresholds moved with the mean
            let early = confirmed
                .iter()
                .filter(|p| log.iter().any(|(_, e)| matches!(e, PeakEvent::Provisional(q) if q.index == p.index)))
                .count();
            assert!(early * 10 >= confirmed.len() * 9, "{o:?}: {early} of {} announced", confirmed.len());
        }
    }
}
