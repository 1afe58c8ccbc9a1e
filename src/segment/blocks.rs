//! The online algorithm over a whole clip as blocks of steps (issue 9).
//!
//! Each block of steps computes the distances of its new frames to the `n_nov - 1` frames
//! before them, a panel of 64 steps at a time (Euclidean: one matrix product of centred
//! frames, `segment/gram.rs`; cityblock and cosine: register tiles, `segment/tiles/`), and
//! while they are in cache feeds them to the novelty's diagonal form (`segment/diagonal.rs`): running sums
//! along the distance matrix's anti-diagonals, `O(n)` work per step instead of the `O(n^2)`
//! of the kernel dot product. It is the novelty of the frame-by-frame segmenter, in the same
//! online semantics (zero frames before the clip, the zero flush after it), up to rounding.
//!
//! A block counts only the pairs whose newer frame is in it, and runs their sums on for
//! `n_nov / 2` steps past its end with no new pairs (the anti-diagonals they lie on have left
//! every window by then), so blocks need nothing from each other: one clip's blocks may run
//! on several threads ([`set_threads`](super::set_threads)), their parts added in block order, so the result does
//! not depend on the threads. Several levels share the distances: a narrower level reads the
//! first lags.

use super::diagonal::{DiagonalKernel, Diagonals, PANEL_STEPS};
use super::gram;
use super::lanes::squared_norm;
use super::params::{Distance, SegmentParams};
use super::pool;
use super::tiles::band_distances;
use std::cell::RefCell;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Steps per block (the unit of work of a thread) for windows up to 128 frames: a clip of a
/// minute has a dozen, enough to share among cores, and each reads its `n_nov - 1` frames
/// of context only once.
const CHUNK: usize = 128;

/// Steps per block for a window of `kmax + 1` frames: at least [`CHUNK`], and at least the
/// window in whole panels, since every block also runs its sums on for half a window past
/// its end and reads a window of frames before it.
fn chunk(kmax: usize) -> usize {
    CHUNK.max((kmax + 1).next_multiple_of(PANEL))
}

/// Steps per panel of a block: distances computed and summed while in cache.
const PANEL: usize = PANEL_STEPS;

/// What every block of steps reads: the clip, its padding and the levels.
struct Clip<'a> {
    features: &'a [f64],
    dim: usize,
    frames: usize,
    kmax: usize,
    kind: Distance,
    zeros: Vec<f64>,
    /// The clip's mean frame, which the Euclidean distances' product form subtracts from
    /// every frame (padding included) first ([`gram`]); empty for the other distances.
    centre: Vec<f64>,
    kernels: Vec<Arc<DiagonalKernel>>,
    /// Each level's steps (its novelty's length).
    steps: Vec<usize>,
    /// The steps that bring a new frame (the rest only run the sums on).
    rows: usize,
    /// Whether the frames outside the clip are zero frames (the online run's start and
    /// flush) or make no pairs at all (the offline variant's in-clip sum).
    zero_frames: bool,
    /// How many frames at each end of the clip have their row sums gathered ([`Edges`]; 0:
    /// none).
    edge: usize,
}

impl Clip<'_> {
    /// Padded frame `j` (`j >= kmax` is step `j - kmax`'s new frame): `kmax` zero frames,
    /// the clip, zero frames.
    fn frame(&self, j: usize) -> &[f64] {
        match j.checked_sub(self.kmax) {
            Some(i) if i < self.frames => &self.features[i * self.dim..(i + 1) * self.dim],
            _ => &self.zeros,
        }
    }
}

/// One worker's buffers.
#[derive(Default)]
struct Scratch {
    /// The frames a block reads (`kmax + chunk(kmax)` of them): centred, frame by frame, for
    /// the Euclidean distance; coordinate by coordinate for the others.
    block: Vec<f64>,
    /// A panel's dot products (the Euclidean distance).
    products: Vec<f64>,
    norms: Vec<f64>,
    /// A panel's distances, one row per lag: `dist[q * PANEL + c]` = d(new frame of step
    /// `t0 + c0 + c`, the frame `kmax - q` before it).
    dist: Vec<f64>,
}

thread_local! {
    /// Each thread's buffers, kept between clips: a thread's first clip (or a larger one)
    /// grows them, later ones reuse them without new pages to touch.
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// The size the pool's threads make their buffers when the pool is made (frames of up to
/// this many values, windows up to this wide): a thread's first clip then finds its memory
/// touched already, which a fresh process otherwise pays for on the clock (about 3 us a page
/// on a virtual machine), while the file is still loading.
const WARM_DIM: usize = 128;
const WARM_WIDTH: usize = 256;

impl Scratch {
    /// Takes this thread's buffers, at least the size `dim` and `kmax` need (what they held
    /// is never read: every block writes what it reads first).
    fn take(dim: usize, kmax: usize) -> Self {
        let mut s = SCRATCH.with(|s| std::mem::take(&mut *s.borrow_mut()));
        for (v, len) in [
            (&mut s.block, dim * (kmax + chunk(kmax))),
            (&mut s.norms, kmax + chunk(kmax)),
            (&mut s.dist, PANEL * kmax),
        ] {
            if v.len() < len {
                // written out, so the pages are touched now, once per thread
                v.resize(len, 0.0);
            }
        }
        s
    }

    /// Gives the buffers back to this thread for its next clip.
    fn put_back(self) {
        SCRATCH.with(|s| *s.borrow_mut() = self);
    }
}

/// Makes this thread's buffers at the size [`WARM_DIM`] and [`WARM_WIDTH`] give, and runs
/// one panel's matrix product of that size (the pool's threads run it when they start): the
/// matrix-multiply library reads the CPU's cache sizes from the file system on its first
/// product in a process (about 2 ms here) and makes each thread's packing buffers on its
/// first, all of which is then done while the caller loads its file.
pub(crate) fn warm() {
    let mut s = Scratch::take(WARM_DIM, WARM_WIDTH - 1);
    let (dim, kmax) = (WARM_DIM, WARM_WIDTH - 1);
    let frames = vec![0.0; (kmax + PANEL) * dim];
    let norms = vec![0.0; kmax + PANEL];
    gram::panel_distances(&frames, dim, &norms, kmax, kmax, PANEL, 0, &mut s.products, &mut s.dist);
    s.put_back();
}

/// The raw novelty of every step of an online run over `features` (`frames * dim` values,
/// at least `n_nov` frames) for each level: `frames + flush_len` values for each, equal to
/// what [`OnlineSegmenter`](super::OnlineSegmenter) computes up to rounding.
pub(crate) fn online_novelty(features: &[f64], dim: usize, levels: &[SegmentParams]) -> Vec<Vec<f64>> {
    let frames = features.len() / dim.max(1);
    let steps: Vec<usize> = levels.iter().map(|p| frames + p.flush_len()).collect();
    let rows = steps.iter().copied().max().unwrap_or(0);
    let centre = centre_for(features, dim, levels);
    novelty_steps(features, dim, levels, steps, rows, true, centre, 0).0
}

/// The frame the Euclidean distances' product form centres on: the clip's mean (empty for
/// the other distances, which take no product form).
pub(crate) fn centre_for(features: &[f64], dim: usize, levels: &[SegmentParams]) -> Vec<f64> {
    match levels.first() {
        Some(p) if p.distance == Distance::Euclidean => gram::mean(features, dim),
        _ => Vec::new(),
    }
}

/// The sums over the pairs of clip frames alone (`frames * dim` values, at least `n_nov`
/// frames) for each level: step `t` (of `frames + n_nov / 2`) sums `K(i, j) d(a_i, a_j)` over
/// its window of frames `t - n_nov + 1 ..= t`, pairs with a frame outside the clip left out.
/// The offline variant adds those pairs (its padded corners) in closed form, from the row
/// sums of the `edge` frames at each end of the clip ([`Edges`], `edge` under the widest
/// `n_nov`), gathered from the same distances. `centre` is [`centre_for`] the clip.
pub(crate) fn clip_pairs_novelty(
    features: &[f64],
    dim: usize,
    levels: &[SegmentParams],
    centre: Vec<f64>,
    edge: usize,
) -> (Vec<Vec<f64>>, Edges) {
    let frames = features.len() / dim.max(1);
    let steps = levels.iter().map(|p| frames + p.n_nov / 2).collect();
    novelty_steps(features, dim, levels, steps, frames, false, centre, edge.min(frames))
}

/// The distances of the frames at a clip's two ends among themselves, as row sums: what the
/// offline variant's corner blocks need ([`clip_pairs_novelty`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Edges {
    /// `head[b]`: the sum of `d(b, x)` over the frames `x < b` (`b < edge`).
    pub(crate) head: Vec<f64>,
    /// `tail[i]`: the sum of `d(x, z)` over the frames `z > x`, for frame `x = frames - edge + i`.
    pub(crate) tail: Vec<f64>,
}

impl Edges {
    fn new(edge: usize) -> Self {
        Edges { head: vec![0.0; edge], tail: vec![0.0; edge] }
    }

    /// Gathers the pairs of step `t`'s new frame (clip frame `t`, of `frames`) with the
    /// `kmax` frames before it: `dist(k)` is its distance to the `k`-th before it.
    fn gather(&mut self, t: usize, frames: usize, kmax: usize, dist: impl Fn(usize) -> f64) {
        let edge = self.head.len();
        if t < edge {
            self.head[t] += (1..=t.min(kmax)).map(&dist).sum::<f64>();
        }
        // the earlier frame x = t - k in the last `edge` frames
        let first = frames - edge;
        if edge > 0 && t > first {
            for k in 1..=(t - first).min(kmax) {
                self.tail[t - k - first] += dist(k);
            }
        }
    }

    fn add(&mut self, other: &Edges) {
        self.head.iter_mut().zip(&other.head).for_each(|(a, b)| *a += b);
        self.tail.iter_mut().zip(&other.tail).for_each(|(a, b)| *a += b);
    }
}

/// The novelty of `steps[l]` steps of each level, the first `rows` of them bringing a frame,
/// and the row sums of the `edge` frames at each end (without zero frames only).
#[allow(clippy::too_many_arguments)]
fn novelty_steps(
    features: &[f64],
    dim: usize,
    levels: &[SegmentParams],
    steps: Vec<usize>,
    rows: usize,
    zero_frames: bool,
    centre: Vec<f64>,
    edge: usize,
) -> (Vec<Vec<f64>>, Edges) {
    let frames = features.len() / dim.max(1);
    let Some(width) = levels.iter().map(|p| p.n_nov).max() else { return (Vec::new(), Edges::default()) };
    debug_assert!(edge < width && !(zero_frames && edge > 0), "edges are an offline run's, inside the window");
    let kind = levels[0].distance;
    debug_assert!(levels.iter().all(|p| p.distance == kind), "levels share one distance");
    let clip = Clip {
        features,
        dim,
        frames,
        // step t's new frame is frame t - kmax of the clip: the stream starts on kmax zeros
        kmax: width - 1,
        kind,
        zeros: vec![0.0; dim],
        centre,
        kernels: levels.iter().map(|p| DiagonalKernel::shared(p.n_nov, p.alpha_nov)).collect(),
        steps,
        rows,
        zero_frames,
        edge,
    };
    let total = clip.rows;
    let chunks = total.div_ceil(chunk(clip.kmax));
    // the threads kept awake for this clip take its blocks
    let pool = pool::begin_clip();
    let workers = pool::threads().min(chunks).max(1);
    let mut done: Vec<(usize, BlockOut)> = match pool.filter(|_| workers > 1) {
        None => {
            let mut scratch = Scratch::take(dim, clip.kmax);
            let done = (0..chunks).map(|c| (c, block_novelty(&clip, c * chunk(clip.kmax), &mut scratch))).collect();
            scratch.put_back();
            done
        }
        Some(pool) => {
            // every worker takes the next block until none is left; this thread is one of
            // them, so the work starts at once and the pool's threads join in as they wake
            let next = AtomicUsize::new(0);
            let work = || {
                let mut scratch = Scratch::take(dim, clip.kmax);
                let mut mine = Vec::new();
                loop {
                    let c = next.fetch_add(1, Ordering::Relaxed);
                    if c >= chunks {
                        scratch.put_back();
                        break mine;
                    }
                    mine.push((c, block_novelty(&clip, c * chunk(clip.kmax), &mut scratch)));
                }
            };
            let helped = Mutex::new(Vec::new());
            let mut done = pool.in_place_scope(|scope| {
                for _ in 1..workers {
                    scope.spawn(|_| {
                        let mine = work();
                        helped.lock().unwrap_or_else(|e| e.into_inner()).extend(mine);
                    });
                }
                work()
            });
            done.extend(helped.into_inner().unwrap_or_else(|e| e.into_inner()));
            done
        }
    };
    // the blocks in block order, whichever thread computed each
    done.sort_by_key(|(c, _)| *c);
    merge_blocks(&clip, &done)
}

/// What one block of steps adds: `parts[l][i]` to step `t0 + i` of level `l`, from the pairs
/// whose newer frame is in the block, and those pairs' share of the edges' row sums.
struct BlockOut {
    parts: Vec<Vec<f64>>,
    edges: Edges,
}

/// The novelty of every level and the edges' row sums: the blocks' parts added in block
/// order.
fn merge_blocks(clip: &Clip, done: &[(usize, BlockOut)]) -> (Vec<Vec<f64>>, Edges) {
    let mut novelty: Vec<Vec<f64>> = clip.steps.iter().map(|&s| vec![0.0; s]).collect();
    let mut edges = Edges::new(clip.edge);
    for (c, out) in done {
        edges.add(&out.edges);
        let t0 = c * chunk(clip.kmax);
        for ((nov, part), &steps) in novelty.iter_mut().zip(&out.parts).zip(&clip.steps) {
            let end = (t0 + part.len()).min(steps);
            if end > t0 {
                for (o, p) in nov[t0..end].iter_mut().zip(part) {
                    *o += p;
                }
            }
        }
    }
    (novelty, edges)
}

/// The novelty contributions of the block of steps from `t0` (see [`BlockOut`]).
fn block_novelty(clip: &Clip, t0: usize, scratch: &mut Scratch) -> BlockOut {
    let (dim, kmax, kind) = (clip.dim, clip.kmax, clip.kind);
    let cols = chunk(kmax).min(clip.rows - t0);
    // the distance tiles take whole groups of 4 steps; the steps past the last are not used
    let padded = cols.next_multiple_of(4);
    let block_len = kmax + chunk(kmax);
    let Scratch { block, products, norms, dist } = scratch;
    let filled = kmax + padded;
    if kind == Distance::Euclidean {
        // frame by frame, centred: the distances come from dot products (gram.rs)
        for jj in 0..filled {
            let row = &mut block[jj * dim..(jj + 1) * dim];
            for ((x, &f), &c) in row.iter_mut().zip(clip.frame(t0 + jj)).zip(&clip.centre) {
                *x = f - c;
            }
            norms[jj] = gram::squared_norm(row);
        }
    } else {
        // block column jj is padded frame t0 + jj; 8 frames at a time, so each write of a
        // coordinate row fills a cache line
        for j0 in (0..filled).step_by(8) {
            let group = 8.min(filled - j0);
            let frames: [&[f64]; 8] = std::array::from_fn(|i| clip.frame(t0 + j0 + i.min(group - 1)));
            for e in 0..dim {
                let row = &mut block[e * block_len + j0..e * block_len + j0 + group];
                for (x, f) in row.iter_mut().zip(&frames) {
                    *x = f[e];
                }
            }
            if kind == Distance::Cosine {
                for (n, f) in norms[j0..j0 + group].iter_mut().zip(&frames) {
                    *n = squared_norm(f);
                }
            }
        }
    }
    // a block counts the pairs whose newer frame is in it; their running sums go on along
    // the anti-diagonals for up to n / 2 steps past the block (with no new pairs), and what
    // they add there is this block's too: so blocks need nothing from each other
    let mut parts: Vec<Vec<f64>> = clip.kernels.iter().map(|k| vec![0.0; cols + k.width() / 2 + k.width()]).collect();
    let mut sums: Vec<Diagonals> = clip.kernels.iter().map(|k| Diagonals::new(k.width())).collect();
    let mut edges = Edges::new(clip.edge);
    // a panel of steps at a time: its distances are still in cache when the sums meet them
    for c0 in (0..padded).step_by(PANEL) {
        let width = PANEL.min(padded - c0);
        if kind == Distance::Euclidean {
            // without zero frames, the frames before the clip make no pairs: their products
            // are not needed (the first blocks' oldest lags)
            let before = if clip.zero_frames { 0 } else { kmax.saturating_sub(t0 + c0) };
            gram::panel_distances(block, dim, norms, kmax + c0, kmax, width, before, products, dist);
        } else {
            band_distances(kind, &block[c0..], block_len, dim, kmax, width, &norms[c0..], dist, PANEL);
        }
        let real = width.min(cols - c0);
        if !clip.zero_frames {
            // no pairs with the frames before the clip: step t has only t of them
            for c in 0..real {
                let t = t0 + c0 + c;
                for k in t + 1..=kmax {
                    dist[(kmax - k) * PANEL + c] = 0.0;
                }
                if clip.edge > 0 {
                    edges.gather(t, clip.frames, kmax, |k| dist[(kmax - k) * PANEL + c]);
                }
            }
        }
        for ((kernel, part), state) in clip.kernels.iter().zip(&mut parts).zip(&mut sums) {
            kernel.advance_panel(state, Some(&dist[..]), PANEL, kmax, real, &mut part[c0..]);
        }
    }
    for ((kernel, part), state) in clip.kernels.iter().zip(&mut parts).zip(&mut sums) {
        let tail = kernel.width() / 2;
        for c0 in (0..tail).step_by(PANEL) {
            kernel.advance_panel(state, None, PANEL, kmax, PANEL.min(tail - c0), &mut part[cols + c0..]);
        }
    }
    BlockOut { parts, edges }
}

/// Floating-point operations an online run of `frames` frames of `dim` values at these
/// levels spends here: per step, for each of the `n_nov - 1` frames before it, `2 dim` for a
/// Euclidean distance (a multiply-add per coordinate of the product form) or `3 dim` for the
/// others (difference, then square or absolute value, sum), and for each level the diagonal
/// form's `8` per lag (`n_nov - 1` of them) and `5` per lag below `n_nov / 2 - 1`, over
/// every step of the widest level and the `n_nov / 2` steps each block's sums run on past it.
/// (The matrix form, `2` per kernel weight, `n_nov (n_nov - 1)` per step, would be 4 to 30
/// times as many for the paper's widths.)
pub fn online_flops(frames: usize, dim: usize, levels: &[SegmentParams]) -> f64 {
    let width = levels.iter().map(|p| p.n_nov).max().unwrap_or(0);
    let steps = levels.iter().map(|p| frames + p.flush_len()).max().unwrap_or(0);
    let per_coordinate = if levels.first().is_some_and(|p| p.distance == Distance::Euclidean) { 2 } else { 3 };
    let distances = (steps * (width - 1) * per_coordinate * dim) as f64;
    let blocks = steps.div_ceil(chunk(width - 1));
    let sums: usize = levels
        .iter()
        .map(|p| {
            let (n, h) = (p.n_nov, p.n_nov / 2);
            (steps + blocks * h) * (8 * (n - 1) + 5 * h.saturating_sub(2))
        })
        .sum();
    distances + sums as f64
}

#[cfg(test)]
mod tests {
    use super::super::online::{Level, Window};
    use super::*;

    /// The batched novelty equals the frame-by-frame one at every step (to rounding), for
    /// every distance, several levels, clips shorter and longer than a chunk.
    #[test]
    fn batched_novelty_equals_the_streaming_segmenter() {
        let dim = 3;
        // the third clip holds each frame three times, far from the origin (positions in
        // millimetres): dot products cancel there, and the direct distances take over
        for (frames, widths, far) in
            // (the last: a window wider than the usual block, so its blocks are wider too)
            [
                (40usize, vec![16usize], false),
                (300, vec![24, 10, 6], false),
                (150, vec![140], true),
                (700, vec![300, 4], false),
            ]
        {
            let f: Vec<f64> = (0..frames * dim)
                .map(|i| {
                    if far {
                        let (t, e) = (i / dim / 3, i % dim);
                        1000.0 * (e + 1) as f64 + (t as f64 * 0.1).sin() * 1e-3
                    } else {
                        ((i as f64 * 0.37).sin() * 3.0 + (i / 50) as f64).round() * 0.5 + (i % 7) as f64 * 0.01
                    }
                })
                .collect();
            for kind in [Distance::Euclidean, Distance::Cityblock, Distance::Cosine] {
                let levels: Vec<SegmentParams> = widths
                    .iter()
                    .map(|&n| SegmentParams { distance: kind, ..SegmentParams::new(n, 0, 0.0).unwrap() })
                    .collect();
                let batched = online_novelty(&f, dim, &levels);
                let width = widths.iter().copied().max().unwrap();
                let mut window = Window::new(width, dim, kind, crate::segment::Store::F64);
                let mut row = vec![f64::NAN; width];
                let mut streaming: Vec<Level> = levels.iter().copied().map(Level::new).collect();
                let zeros = vec![0.0; dim];
                let total = batched.iter().map(Vec::len).max().unwrap();
                for t in 0..total {
                    window.push(if t < frames { &f[t * dim..(t + 1) * dim] } else { &zeros }, &mut row);
                    for (l, (level, nov)) in streaming.iter_mut().zip(&batched).enumerate() {
                        let direct = level.novelty(&row);
                        if t < nov.len() {
                            let scale = 1.0 + direct.abs();
                            assert!(
                                (nov[t] - direct).abs() < 1e-12 * scale,
                                "{kind:?} level {l} step {t}: {} vs {direct}",
                                nov[t]
                            );
                        }
                    }
                }
            }
        }
    }

    /// The result does not depend on the number of threads, bit for bit.
    #[test]
    fn threads_do_not_change_the_novelty() {
        let dim = 3;
        let f: Vec<f64> = (0..2000 * dim).map(|i| (i as f64 * 0.37).sin() * 3.0 + (i / 600) as f64).collect();
        let levels = [SegmentParams::new(40, 9, 0.0).unwrap(), SegmentParams::new(16, 5, 0.0).unwrap()];
        let one = online_novelty(&f, dim, &levels);
        crate::segment::set_threads(3);
        let three = online_novelty(&f, dim, &levels);
        crate::segment::set_threads(1);
        assert_eq!(one, three);
    }

    #[test]
    fn flop_count_by_hand() {
        // n = 4, 10 frames, no filter: flush 4/2 + 0 + 1 = 3, so 13 steps in one block;
        // Euclidean distances 13 * 3 * 2 * 2 = 156 (cityblock 13 * 3 * 3 * 2 = 234); sums
        // (13 + 2) steps * (8 * 3 + 5 * 0) = 360
        let p = SegmentParams::new(4, 0, 0.0).unwrap();
        assert_eq!(online_flops(10, 2, &[p]), 156.0 + 360.0);
        let city = SegmentParams { distance: Distance::Cityblock, ..p };
        assert_eq!(online_flops(10, 2, &[city]), 234.0 + 360.0);
    }
}
