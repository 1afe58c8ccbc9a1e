//! The live window (ALGORITHM.md section 3, step 1): the last `n_nov` feature frames, kept
//! coordinate by coordinate in `f64` or `f32` ([`Store`]), and the newest frame's distances
//! to the others, frame by frame or for a block of frames at once.

use super::lanes::{MAX_MANY, distances_many, distances_to, squared_norm};
use super::params::{Distance, Store};

/// The window's frames, coordinate by coordinate, in the chosen [`Store`].
#[derive(Clone, Debug)]
enum Frames {
    F64(Vec<f64>),
    F32(Vec<f32>),
}

impl Frames {
    fn new(len: usize, store: Store) -> Self {
        match store {
            Store::F64 => Frames::F64(vec![0.0; len]),
            Store::F32 => Frames::F32(vec![0.0; len]),
        }
    }

    /// The value at `i`, as stored.
    #[inline]
    fn get(&self, i: usize) -> f64 {
        match self {
            Frames::F64(v) => v[i],
            Frames::F32(v) => v[i] as f64,
        }
    }

    /// Stores `x` at `i` (rounded to the store's type).
    #[inline]
    fn set(&mut self, i: usize, x: f64) {
        match self {
            Frames::F64(v) => v[i] = x,
            Frames::F32(v) => v[i] = x as f32,
        }
    }

    fn bytes(&self) -> usize {
        match self {
            Frames::F64(v) => 8 * v.capacity(),
            Frames::F32(v) => 4 * v.capacity(),
        }
    }
}

/// Runs `$body` with `$rows` bound to the stored values, whichever their type (the lanes
/// are generic over it).
macro_rules! with_rows {
    ($frames:expr, $rows:ident => $body:expr) => {
        match $frames {
            Frames::F64($rows) => $body,
            Frames::F32($rows) => $body,
        }
    };
}

/// The sliding window of the newest feature frames, and the distances of the newest one to
/// the others: all the scatter form needs (no distance matrix is kept).
#[derive(Clone, Debug)]
pub(crate) struct Window {
    n: usize,
    dim: usize,
    distance: Distance,
    /// Ring of `n` frames stored coordinate by coordinate (`frames[e * n + slot]`), so the
    /// distances to all of them run in vector lanes ([`distances_to`]); before `n` frames
    /// have come, the rest are zero frames.
    frames: Frames,
    /// Squared norm of each slot's frame as stored (the cosine distance's; empty for the
    /// others).
    norms: Vec<f64>,
    /// Slot of the oldest frame; the newest is in `head - 1`.
    head: usize,
    /// Each new frame's distances, one row of `n` per frame of the last push (one for
    /// [`push`](Self::push), one per frame of a block for [`push_block`](Self::push_block)):
    /// first to every slot, then in place in lag order, `rows[i * n + k]` the distance of
    /// new frame `i` to the `k`-th frame before it (`k = 0`: zero).
    rows: Vec<f64>,
    /// The new frames' norms of the last block.
    block_norms: Vec<f64>,
}

impl Window {
    pub(crate) fn new(n: usize, dim: usize, distance: Distance, store: Store) -> Self {
        let norms = if distance == Distance::Cosine { vec![0.0; n] } else { Vec::new() };
        Window {
            n,
            dim,
            distance,
            frames: Frames::new(n * dim, store),
            norms,
            head: 0,
            rows: vec![0.0; n],
            block_norms: Vec::new(),
        }
    }

    /// Sets aside the buffers for blocks of up to `frames` frames (so pushing a block
    /// allocates nothing).
    pub(crate) fn reserve_block(&mut self, frames: usize) {
        let frames = frames.clamp(1, MAX_MANY);
        self.rows.resize(frames * self.n, 0.0);
        self.block_norms.resize(frames, 0.0);
    }

    /// The distances of `frames` (exact) to every slot, as stored.
    fn distances_many(&mut self, block: &[f64], b: usize) {
        let (n, dim) = (self.n, self.dim);
        with_rows!(&self.frames, rows => distances_many(
            self.distance,
            block,
            dim,
            &self.block_norms[..b],
            rows,
            n,
            &self.norms,
            n,
            &mut self.rows,
        ));
    }

    /// Stores `frame` in `slot` (and its norm as stored).
    fn store(&mut self, slot: usize, frame: &[f64]) {
        let n = self.n;
        for (e, &x) in frame.iter().enumerate() {
            self.frames.set(e * n + slot, x);
        }
        // the cosine distance's norm of the frame as stored, summed in coordinate order as
        // the scalar distance sums it (the other distances keep no norms)
        if let Some(v) = self.norms.get_mut(slot) {
            *v = (0..frame.len()).map(|e| self.frames.get(e * n + slot)).fold(0.0, |s, y| s + y * y);
        }
    }

    /// The scalar distance of `a` to the frame in `slot` as stored (the same sums, in the
    /// same order, as [`distance`], so equal to the lanes' bit for bit).
    fn distance_to_slot(&self, a: &[f64], slot: usize) -> f64 {
        let (n, f) = (self.n, &self.frames);
        let y = |e: usize| f.get(e * n + slot);
        match self.distance {
            Distance::Euclidean => a.iter().enumerate().map(|(e, x)| (x - y(e)) * (x - y(e))).sum::<f64>().sqrt(),
            Distance::Cityblock => a.iter().enumerate().map(|(e, x)| (x - y(e)).abs()).sum(),
            Distance::Cosine => {
                let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
                for (e, &x) in a.iter().enumerate() {
                    let v = y(e);
                    ab += x * v;
                    aa += x * x;
                    bb += v * v;
                }
                super::lanes::cosine(ab, aa, bb)
            }
        }
    }

    /// Appends the frames of `block` (`b * dim` values, `b <= MAX_MANY`) in order, reading
    /// the stored frames once for all of them (a live stream's memory traffic is the window,
    /// so a block of `b` frames costs about what one frame did). Then `rows(b)` holds, for
    /// each of them, what `latest()` would have held after it, bit for bit.
    pub(crate) fn push_block(&mut self, block: &[f64]) {
        let (n, dim) = (self.n, self.dim);
        let b = block.len() / dim;
        assert!(b <= MAX_MANY, "at most {MAX_MANY} frames per block");
        if self.block_norms.len() < b {
            self.reserve_block(b);
        }
        let cosine = self.distance == Distance::Cosine;
        for (i, f) in block.chunks_exact(dim).enumerate() {
            self.block_norms[i] = if cosine { squared_norm(f) } else { 0.0 };
        }
        // the frames before the block, read once; then the block's own frames are stored
        self.distances_many(block, b);
        let head = self.head;
        for (i, f) in block.chunks_exact(dim).enumerate() {
            self.store((head + i) % n, f);
        }
        self.head = (head + b) % n;
        for (i, new) in block.chunks_exact(dim).enumerate() {
            self.to_lags(i, (head + i) % n);
            // lags 1..=i are frames of this block, as stored (the row has the distances to
            // the frames those slots held before)
            for k in 1..=i.min(n - 1) {
                self.rows[i * n + k] = self.distance_to_slot(new, (head + i - k) % n);
            }
        }
    }

    /// Row `i`, distances to the slots of a frame stored in `slot`, rewritten in place in lag
    /// order: lag `k` is the frame in slot `slot - k` (wrapping), so the row is read backwards
    /// from `slot` (a reversal, then a rotation).
    fn to_lags(&mut self, i: usize, slot: usize) {
        let n = self.n;
        let row = &mut self.rows[i * n..(i + 1) * n];
        row.reverse();
        row.rotate_left(n - 1 - slot);
        row[0] = 0.0;
    }

    /// The rows of the last push: `b` rows of `n` (see [`Window::push_block`]).
    pub(crate) fn rows(&self, b: usize) -> &[f64] {
        &self.rows[..b * self.n]
    }

    /// Frames kept (the rows' stride).
    pub(crate) fn width(&self) -> usize {
        self.n
    }

    pub(crate) fn reset(&mut self) {
        match &mut self.frames {
            Frames::F64(v) => v.iter_mut().for_each(|x| *x = 0.0),
            Frames::F32(v) => v.iter_mut().for_each(|x| *x = 0.0),
        }
        self.norms.iter_mut().for_each(|v| *v = 0.0);
        self.rows.iter_mut().for_each(|v| *v = 0.0);
        self.head = 0;
    }

    /// Heap bytes held (for the per-stream memory figure).
    pub(crate) fn heap_bytes(&self) -> usize {
        self.frames.bytes() + 8 * (self.norms.capacity() + self.rows.capacity() + self.block_norms.capacity())
    }

    /// Drops the oldest frame, appends `frame` and computes its distances to the others.
    pub(crate) fn push(&mut self, frame: &[f64]) {
        let n = self.n;
        let s = self.head;
        self.store(s, frame);
        let norm = if self.distance == Distance::Cosine { squared_norm(frame) } else { 0.0 };
        self.head = (s + 1) % n;
        with_rows!(&self.frames, rows => distances_to(self.distance, frame, norm, rows, n, &self.norms, &mut self.rows[..n]));
        self.to_lags(0, s);
    }

    /// Distances of the newest frame to the `k`-th before it, `k` in `0..n` (after
    /// [`push`](Self::push); after a block, its first frame's).
    pub(crate) fn latest(&self) -> &[f64] {
        &self.rows[..self.n]
    }
}
