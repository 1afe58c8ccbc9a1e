//! The octave's curves of an automatic window combined into one, as they arrive: shared by
//! whole clips ([`analyze_auto`](super::granularity::analyze_auto)) and live streams
//! (the live router).

/// The octave's curves combined as they arrive, the same for a whole clip and a live stream
/// (whose widths deliver a frame's value at different delays): a frame's values averaged over
/// the widths that have one there.
#[derive(Clone, Debug)]
pub struct OctaveMix {
    /// Per width: values not yet combined, oldest first (frame `next` onwards).
    waiting: Vec<std::collections::VecDeque<f64>>,
    /// Per width: the sum and count of its finite values combined so far (for its mean).
    sums: Vec<(f64, usize)>,
    /// The next frame to combine.
    next: usize,
}

impl OctaveMix {
    /// A mix of `widths` curves.
    pub fn new(widths: usize) -> Self {
        OctaveMix { waiting: vec![std::collections::VecDeque::new(); widths], sums: vec![(0.0, 0); widths], next: 0 }
    }

    /// Room for `frames` values waiting per width (the widths' delay difference and a block),
    /// so that pushing does not allocate.
    pub fn reserve(&mut self, frames: usize) {
        self.waiting.iter_mut().for_each(|q| q.reserve(frames));
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.waiting.iter().map(|q| 8 * q.capacity()).sum::<usize>() + 24 * self.waiting.capacity()
    }

    /// Forgets everything (a new stream).
    pub fn reset(&mut self) {
        self.waiting.iter_mut().for_each(std::collections::VecDeque::clear);
        self.sums.iter_mut().for_each(|s| *s = (0.0, 0));
        self.next = 0;
    }

    /// Each width's mean so far (0 before a finite value).
    pub fn means(&self) -> Vec<f64> {
        self.sums.iter().map(|&(s, n)| if n > 0 { s / n as f64 } else { 0.0 }).collect()
    }

    /// Takes width `w`'s value at its next frame (NaN where it has none) and hands `emit`
    /// every frame that all widths have now given, with its average (NaN where no width has
    /// a value).
    pub fn push(&mut self, w: usize, value: f64, mut emit: impl FnMut(usize, f64)) {
        self.waiting[w].push_back(value);
        while self.waiting.iter().all(|q| !q.is_empty()) {
            let (mut sum, mut count) = (0.0, 0usize);
            for (q, s) in self.waiting.iter_mut().zip(&mut self.sums) {
                let v = q.pop_front().unwrap_or(f64::NAN);
                if !v.is_finite() {
                    continue;
                }
                *s = (s.0 + v, s.1 + 1);
                sum += v;
                count += 1;
            }
            emit(self.next, if count > 0 { sum / count as f64 } else { f64::NAN });
            self.next += 1;
        }
    }
}
