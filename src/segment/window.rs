//! The live window (ALGORITHM.md section 3, step 1): the last `n_nov` feature frames, kept
//! coordinate by coordinate in `f64` or `f32` ([`Store`]), and the newest frame's distances
//! to the others, frame by frame or for a block of frames at once.

use super::lanes::{MAX_MANY, distances_many, distances_to, squared_norm};
use super::params::{Distance, Store};
use std::cell::RefCell;

thread_local! {
    /// This thread's rows of new frames' distances. They live only through one push, so the
    /// streams a thread runs share one buffer instead of holding one each (a live crowd's
    /// memory per skeleton is its window).
    static ROWS: RefCell<Vec<f64>> = const { RefCell::new(Vec::new()) };
}

/// Makes this thread's rows buffer at least `len` long (a thread's first push of a longer
/// block grows it once; nothing is allocated per frame after that).
pub(crate) fn reserve_rows(len: usize) {
    ROWS.with(|r| {
        let mut r = r.borrow_mut();
        if r.len() < len {
            r.resize(len, 0.0);
        }
    });
}

/// Runs `f` with this thread's rows buffer, `len` values long. The buffer is taken out
/// while `f` runs, so a push inside `f` (a flush's callback feeding another stream) gets a
/// buffer of its own rather than a conflict.
pub(crate) fn with_rows_buffer<R>(len: usize, f: impl FnOnce(&mut [f64]) -> R) -> R {
    let mut buf = ROWS.with(|r| std::mem::take(&mut *r.borrow_mut()));
    if buf.len() < len {
        buf.resize(len, 0.0);
    }
    let out = f(&mut buf[..len]);
    ROWS.with(|r| {
        let mut r = r.borrow_mut();
        if r.len() < buf.len() {
            *r = buf;
        }
    });
    out
}

/// Runs `f` with a row of `n` values and a zero frame of `dim` values from this thread's
/// buffer: what a flush pushes (its zero frames) and gets back (their distances), with no
/// zero frame kept per stream.
pub(crate) fn with_flush_buffers<R>(n: usize, dim: usize, f: impl FnOnce(&mut [f64], &[f64]) -> R) -> R {
    with_rows_buffer(n + dim, |buf| {
        let (row, zeros) = buf.split_at_mut(n);
        zeros.iter_mut().for_each(|v| *v = 0.0);
        f(row, zeros)
    })
}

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
/// the others: all the diagonal form needs (no distance matrix is kept).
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
    /// The new frames' norms of the last block.
    block_norms: Vec<f64>,
}

impl Window {
    pub(crate) fn new(n: usize, dim: usize, distance: Distance, store: Store) -> Self {
        // a frame's row and a zero frame (the flush's), on the thread that builds it
        reserve_rows(n + dim);
        let norms = if distance == Distance::Cosine { vec![0.0; n] } else { Vec::new() };
        Window { n, dim, distance, frames: Frames::new(n * dim, store), norms, head: 0, block_norms: Vec::new() }
    }

    /// Sets aside the buffers for blocks of up to `frames` frames (so pushing a block
    /// allocates nothing).
    pub(crate) fn reserve_block(&mut self, frames: usize) {
        let frames = frames.clamp(1, MAX_MANY);
        reserve_rows(frames * self.n);
        self.block_norms.resize(frames, 0.0);
    }

    /// The distances of `frames` (exact) to every slot, as stored, into `rows`.
    fn distances_many(&mut self, block: &[f64], b: usize, rows_out: &mut [f64]) {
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
            rows_out,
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
    /// so a block of `b` frames costs about what one frame did). Fills `b` rows of `n` in
    /// `rows`: row `i`, `rows[i * n + k]`, holds new frame `i`'s distance to the `k`-th frame
    /// before it (`k = 0`: zero), what [`push`](Self::push) would have given for it, bit for
    /// bit.
    pub(crate) fn push_block(&mut self, block: &[f64], rows: &mut [f64]) {
        let (n, dim) = (self.n, self.dim);
        let b = block.len() / dim;
        assert!(b <= MAX_MANY.min(n), "at most {MAX_MANY} frames and a window per block");
        if self.block_norms.len() < b {
            self.block_norms.resize(b, 0.0);
        }
        let cosine = self.distance == Distance::Cosine;
        for (i, f) in block.chunks_exact(dim).enumerate() {
            self.block_norms[i] = if cosine { squared_norm(f) } else { 0.0 };
        }
        // the frames before the block, read once; then the block's own frames are stored
        self.distances_many(block, b, rows);
        let head = self.head;
        for (i, f) in block.chunks_exact(dim).enumerate() {
            self.store((head + i) % n, f);
        }
        self.head = (head + b) % n;
        for (i, new) in block.chunks_exact(dim).enumerate() {
            let row = &mut rows[i * n..(i + 1) * n];
            to_lags(row, (head + i) % n);
            // lags 1..=i are frames of this block, as stored (the row has the distances to
            // the frames those slots held before)
            for (k, d) in row.iter_mut().enumerate().take(i + 1).skip(1) {
                *d = self.distance_to_slot(new, (head + i - k) % n);
            }
        }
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
        self.head = 0;
    }

    /// Heap bytes held (for the per-stream memory figure).
    pub(crate) fn heap_bytes(&self) -> usize {
        self.frames.bytes() + 8 * (self.norms.capacity() + self.block_norms.capacity())
    }

    /// Drops the oldest frame, appends `frame` and puts its distance to the `k`-th frame
    /// before it in `row[k]` (`k` in `0..n`; `row[0] = 0`).
    pub(crate) fn push(&mut self, frame: &[f64], row: &mut [f64]) {
        let n = self.n;
        let s = self.head;
        self.store(s, frame);
        let norm = if self.distance == Distance::Cosine { squared_norm(frame) } else { 0.0 };
        self.head = (s + 1) % n;
        let row = &mut row[..n];
        with_rows!(&self.frames, rows => distances_to(self.distance, frame, norm, rows, n, &self.norms, row));
        to_lags(row, s);
    }
}

/// A row of distances to the slots, for a frame stored in `slot`, rewritten in place in lag
/// order: lag `k` is the frame in slot `slot - k` (wrapping), so the row is read backwards
/// from `slot` (a reversal, then a rotation).
fn to_lags(row: &mut [f64], slot: usize) {
    let n = row.len();
    row.reverse();
    row.rotate_left(n - 1 - slot);
    row[0] = 0.0;
}
