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
pub(crate) use super::edges::Edges;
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
    match Clip::new(features, dim, levels, steps, rows, true, 0) {
        Some(clip) => novelty_steps(&[clip]).remove(0).0,
        None => Vec::new(),
    }
}

/// The frame the Euclidean distances' product form centres on: the clip's mean (empty for
/// the other distances, which take no product form).
fn centre_for(features: &[f64], dim: usize, levels: &[SegmentParams]) -> Vec<f64> {
    match levels.first() {
        Some(p) if p.distance == Distance::Euclidean => gram::mean(features, dim),
        _ => Vec::new(),
    }
}

/// One clip's levels for [`clip_pairs_novelty`]: `frames * dim` feature values, at least the
/// widest `n_nov` frames, and the levels (one distance).
pub(crate) struct Job<'a> {
    pub(crate) features: &'a [f64],
    pub(crate) dim: usize,
    pub(crate) levels: &'a [SegmentParams],
    /// How many frames at each end have their row sums gathered ([`Edges`]; under the
    /// widest `n_nov`).
    pub(crate) edge: usize,
}

/// The sums over the pairs of clip frames alone, for each level of each job: step `t` (of
/// `frames + n_nov / 2`) sums `K(i, j) d(a_i, a_j)` over its window of frames
/// `t - n_nov + 1 ..= t`, pairs with a frame outside the clip left out. The offline variant
/// adds those pairs (its padded corners) in closed form, from the row sums of the frames at
/// each end of the clip ([`Edges`]), gathered from the same distances. The jobs' blocks share
/// the threads, the largest first, so a job's few blocks do not leave a thread idle.
pub(crate) fn clip_pairs_novelty(jobs: &[Job]) -> Vec<(Vec<Vec<f64>>, Edges)> {
    let clips: Vec<Clip> = jobs
        .iter()
        .map(|j| {
            let frames = j.features.len() / j.dim.max(1);
            let steps = j.levels.iter().map(|p| frames + p.n_nov / 2).collect();
            Clip::new(j.features, j.dim, j.levels, steps, frames, false, j.edge.min(frames))
                .expect("every job has a level")
        })
        .collect();
    novelty_steps(&clips)
}

impl<'a> Clip<'a> {
    /// `steps[l]` steps of each level, the first `rows` of them bringing a frame, and the row
    /// sums of the `edge` frames at each end (without zero frames only); `None` without
    /// levels.
    fn new(
        features: &'a [f64],
        dim: usize,
        levels: &[SegmentParams],
        steps: Vec<usize>,
        rows: usize,
        zero_frames: bool,
        edge: usize,
    ) -> Option<Self> {
        let width = levels.iter().map(|p| p.n_nov).max()?;
        debug_assert!(edge < width && !(zero_frames && edge > 0), "edges are an offline run's, inside the window");
        let kind = levels[0].distance;
        debug_assert!(levels.iter().all(|p| p.distance == kind), "levels share one distance");
        Some(Clip {
            features,
            dim,
            frames: features.len() / dim.max(1),
            // step t's new frame is frame t - kmax of the clip: the stream starts on kmax zeros
            kmax: width - 1,
            kind,
            zeros: vec![0.0; dim],
            centre: centre_for(features, dim, levels),
            kernels: levels.iter().map(|p| DiagonalKernel::shared(p.n_nov, p.alpha_nov)).collect(),
            steps,
            rows,
            zero_frames,
            edge,
        })
    }

    /// Padded frame `j` (`j >= kmax` is step `j - kmax`'s new frame): `kmax` zero frames,
    /// the clip, zero frames.
    fn frame(&self, j: usize) -> &[f64] {
        match j.checked_sub(self.kmax) {
            Some(i) if i < self.frames => &self.features[i * self.dim..(i + 1) * self.dim],
            _ => &self.zeros,
        }
    }

    /// Its blocks' first steps.
    fn blocks(&self) -> impl Iterator<Item = usize> + use<> {
        (0..self.rows).step_by(chunk(self.kmax))
    }

    /// About what block `t0` costs: a multiply-add per coordinate of each distance, and the
    /// running sums' few per lag of each level.
    fn block_cost(&self, t0: usize) -> usize {
        let cols = chunk(self.kmax).min(self.rows - t0);
        cols * (self.kmax * self.dim + 8 * self.kernels.iter().map(|k| k.width()).sum::<usize>())
    }
}

/// The novelty of every level of every clip, and each clip's edges.
fn novelty_steps(clips: &[Clip]) -> Vec<(Vec<Vec<f64>>, Edges)> {
    // every clip's blocks, the costliest first (whichever clip they belong to), so the last
    // to start are the shortest
    let mut tasks: Vec<(usize, usize)> =
        clips.iter().enumerate().flat_map(|(i, clip)| clip.blocks().map(move |t0| (i, t0))).collect();
    tasks.sort_by_key(|&(i, t0)| std::cmp::Reverse(clips[i].block_cost(t0)));
    let dim = clips.iter().map(|c| c.dim).max().unwrap_or(0);
    let kmax = clips.iter().map(|c| c.kmax).max().unwrap_or(0);
    let run = |&(i, t0): &(usize, usize), scratch: &mut Scratch| (i, t0, block_novelty(&clips[i], t0, scratch));
    // the threads kept awake for this clip take its blocks
    let pool = pool::begin_clip();
    let workers = pool::threads().min(tasks.len()).max(1);
    let mut done: Vec<(usize, usize, BlockOut)> = match pool.filter(|_| workers > 1) {
        None => {
            let mut scratch = Scratch::take(dim, kmax);
            let done = tasks.iter().map(|t| run(t, &mut scratch)).collect();
            scratch.put_back();
            done
        }
        Some(pool) => {
            // every worker takes the next block until none is left; this thread is one of
            // them, so the work starts at once and the pool's threads join in as they wake
            let next = AtomicUsize::new(0);
            let work = || {
                let mut scratch = Scratch::take(dim, kmax);
                let mut mine = Vec::new();
                loop {
                    let c = next.fetch_add(1, Ordering::Relaxed);
                    let Some(task) = tasks.get(c) else {
                        scratch.put_back();
                        break mine;
                    };
                    mine.push(run(task, &mut scratch));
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
    // each clip's blocks in block order, whichever thread computed each
    done.sort_by_key(|&(i, t0, _)| (i, t0));
    clips
        .iter()
        .enumerate()
        .map(|(i, clip)| merge_blocks(clip, done.iter().filter(|d| d.0 == i).map(|(_, t0, out)| (*t0, out))))
        .collect()
}

/// What one block of steps adds: `parts[l][i]` to step `t0 + i` of level `l`, from the pairs
/// whose newer frame is in the block, and those pairs' share of the edges' row sums.
struct BlockOut {
    parts: Vec<Vec<f64>>,
    edges: Edges,
}

/// The novelty of every level and the edges' row sums: the blocks' parts added in block
/// order.
fn merge_blocks<'b>(clip: &Clip, done: impl Iterator<Item = (usize, &'b BlockOut)>) -> (Vec<Vec<f64>>, Edges) {
    let mut novelty: Vec<Vec<f64>> = clip.steps.iter().map(|&s| vec![0.0; s]).collect();
    let mut edges = Edges::new(clip.edge);
    for (t0, out) in done {
        edges.add(&out.edges);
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
mod tests;
