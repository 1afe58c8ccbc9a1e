//! The novelty in the diagonal form: `O(n)` work per step instead of `O(n^2)` (issue 9).
//!
//! ALGORITHM.md's novelty of a step sums `K(i, j) S(i, j)` over the pairs `i < j` of the
//! window of `n` frames. Name a pair by its lag `k = j - i` and by how far its anti-diagonal
//! lies from the kernel's centre, `delta = |i + j - (n - 1)|`. Then the kernel separates:
//! `u_i^2 + u_j^2 = (k^2 + delta^2) / 2`, so the Gaussian is `w(k) g(delta)` with
//! `w(k) = g(k) = exp(-k^2 / (4 sigma^2))`, and the pair is across halves exactly when
//! `k > delta`. Hence
//!
//! `N = (1 / sum) * sum over anti-diagonals of [g(delta) H_G - min H_1]`,
//!
//! where `H` is the sum over the diagonal's pairs in the window, `+` across, `-` within a
//! half, of `w(k) S` (`H_G`) or of `S` (`H_1`). A pair of stream frames `a < b` keeps its
//! anti-diagonal `a + b` while the window moves, and along one anti-diagonal the pairs arrive
//! in order of lag (the later `b`, the larger `k`). So the running sums along anti-diagonals,
//! kept as one row per step,
//!
//! `G_b[k] = G_{b-1}[k - 2] + w(k) d(b, b - k)`,   `O_b[k] = O_{b-1}[k - 2] + d(b, b - k)`,
//!
//! give each `H` as a difference of two entries (the window's last pair on the diagonal
//! minus twice its last pair within a half). Working that out (with `h = n / 2`), the entry
//! `k` of row `b` is read by at most four steps, with weights known in advance:
//!
//! - `v1(k) = s(k) (g(n-1-k) G[k] - min O[k]) / sum`, `s(k) = +1` if `k >= h` else `-1`: by
//!   step `b` (`k = 1..n`) and step `b + n - 1 - k` (`k <= n - 2`);
//! - `v2(k) = -2 (g(k+1) G[k] - min O[k]) / sum` for `k = 1..h-1`: by steps `b + h - 1 - k`
//!   and `b + h`.
//!
//! So when row `b` is made, its values are added to the partial sums of those steps: per
//! step a handful of passes over `n` values, no kernel matrix, and the state of a stream is
//! two rows of `n` values and the partial sums. It is the same novelty as the matrix form
//! (the tests hold it against `kernel::ScatterKernel`'s `W`), in a
//! different summation order: the running sums add distances with positive weights, and the
//! signs enter only in the last few differences.
//!
//! Files use it in panels of steps ([`super::blocks`]), live streams one step at a time
//! ([`DiagonalKernel::step`], a block's frames one after the other, so blocks change
//! nothing). The matrix form it replaced for streams cost `O(n^2)` a step, a pass over a
//! `W` of `n^2` values that a thousand skeletons streamed from the cache every frame; its
//! state was `n` partial sums a level against the `3 n` here.

use super::kernel::{Checkerboard, shared_kernel};
use std::sync::{Arc, OnceLock};

/// Steps a file's panel advances at once ([`DiagonalKernel::advance_panel`]).
pub(crate) const PANEL_STEPS: usize = 64;

/// The weights of the diagonal form for one width and alpha (shared by every stream).
#[derive(Debug)]
pub(crate) struct DiagonalKernel {
    n: usize,
    /// `w[k] = exp(-k^2 / (4 sigma^2))` (`k = 1..n`; `w[0]` unused).
    w: Vec<f64>,
    /// `v1 = a1[k] G[k] + b1[k] O[k]`.
    a1: Vec<f64>,
    b1: Vec<f64>,
    /// `v2 = a2[k] G[k] + b2 O[k]` (`k = 1..h-1`).
    a2: Vec<f64>,
    b2: f64,
}

impl DiagonalKernel {
    /// The weights of the width-`n` novelty kernel (`n` even, at least 4).
    pub(crate) fn new(n: usize, alpha: f64) -> Self {
        let full = Checkerboard::new(n, alpha);
        let (min, sum) = (full.min, full.sum);
        let two_s2 = full.two_s2;
        // exp(-(u_i^2 + u_j^2) / 2 sigma^2) = g(k) g(delta), g(x) = exp(-x^2 / 4 sigma^2)
        let g = |x: usize| (-((x * x) as f64) / (2.0 * two_s2)).exp();
        let h = n / 2;
        let sign = |k: usize| if k >= h { 1.0 } else { -1.0 };
        let w: Vec<f64> = (0..n).map(g).collect();
        let a1 = (0..n).map(|k| if k == 0 { 0.0 } else { sign(k) * g(n - 1 - k) / sum }).collect();
        let b1 = (0..n).map(|k| if k == 0 { 0.0 } else { -sign(k) * min / sum }).collect();
        let a2 = (0..h.saturating_sub(1)).map(|k| if k == 0 { 0.0 } else { -2.0 * g(k + 1) / sum }).collect();
        DiagonalKernel { n, w, a1, b1, a2, b2: 2.0 * min / sum }
    }

    /// A shared copy for this width and alpha (built on first use, freed when unused).
    pub(crate) fn shared(n: usize, alpha: f64) -> Arc<Self> {
        static CACHE: OnceLock<super::kernel::Cache<DiagonalKernel>> = OnceLock::new();
        shared_kernel(&CACHE, n, alpha, DiagonalKernel::new)
    }

    /// Kernel width.
    pub(crate) fn width(&self) -> usize {
        self.n
    }

    /// `cols` steps (at most [`PANEL_STEPS`]): their new frames' distances enter the running
    /// sums, and their contributions are added to the partial sums of the steps they reach.
    /// The distances are laid out lag by lag: step `c`'s distance to the `k`-th frame before it is
    /// `dist[(kmax - k) * ld + c]` (`kmax >= n - 1`), or steps that bring no new pairs
    /// (`None`: all distances zero). Step `c`'s contributions go to `out[c + u]`, the novelty
    /// of the step `u` after it (`out` holds `cols + n - 2` values; `out[..cols]` is complete
    /// afterwards). Any split of the steps into panels gives the same values.
    pub(crate) fn advance_panel(
        &self,
        state: &mut Diagonals,
        dist: Option<&[f64]>,
        ld: usize,
        kmax: usize,
        cols: usize,
        out: &mut [f64],
    ) {
        #[cfg(target_arch = "x86_64")]
        if super::cpu::avx() {
            // SAFETY: the CPU has AVX (checked just above).
            return unsafe {
                match dist {
                    Some(dist) => self.panel_avx::<true>(state, dist, ld, kmax, cols, out),
                    None => self.panel_avx::<false>(state, &[], ld, kmax, cols, out),
                }
            };
        }
        match dist {
            Some(dist) => self.panel_body::<true>(state, dist, ld, kmax, cols, out),
            None => self.panel_body::<false>(state, &[], ld, kmax, cols, out),
        }
    }

    /// One step of a live stream: its new frame's distances `row[k]` to the `k`-th frames
    /// before it (`k = 1..n`; `row[0]` unused) enter the running sums, and the step's
    /// contributions are added to `out[u]`, the novelty of the step `u` after it (`out` holds
    /// `n - 1` values; `out[0]` is complete afterwards). The same novelty as
    /// [`advance_panel`](Self::advance_panel) up to rounding, in an order of its own that a
    /// stream keeps whether its frames come one by one or in blocks.
    pub(crate) fn step(&self, state: &mut LiveDiagonals, row: &[f64], out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if super::cpu::avx() {
            // SAFETY: the CPU has AVX (checked just above).
            return unsafe { self.step_avx(state, row, out) };
        }
        self.step_body(state, row, out)
    }

    /// [`step`](Self::step) compiled with AVX (the same values: no fused multiply-adds).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn step_avx(&self, state: &mut LiveDiagonals, row: &[f64], out: &mut [f64]) {
        self.step_body(state, row, out)
    }

    #[inline(always)]
    fn step_body(&self, state: &mut LiveDiagonals, row: &[f64], out: &mut [f64]) {
        let (n, h) = (self.n, self.n / 2);
        assert!(row.len() >= n && out.len() + 1 >= n && state.g.len() > n, "bad step shape");
        let (g, o) = (&mut state.g, &mut state.o);
        // G[k] = G_prev[k - 2] + w(k) d, O[k] = O_prev[k - 2] + d, in place (entry k at
        // [k + 1]): from the last lag down, each old entry is read before it is replaced
        for k in (1..n).rev() {
            g[k + 1] = g[k - 1] + self.w[k] * row[k];
            o[k + 1] = o[k - 1] + row[k];
        }
        let (g, o) = (&g[2..n + 1], &o[2..n + 1]);
        // v1 reaches this step and the step n - 1 - k after it; v2 the steps h - 1 - k and h
        let (mut tot1, mut tot2) = ([0.0f64; 4], [0.0f64; 4]);
        for k in 1..n {
            let v = self.a1[k] * g[k - 1] + self.b1[k] * o[k - 1];
            tot1[k % 4] += v;
            if k <= n - 2 {
                out[n - 1 - k] += v;
            }
        }
        for k in 1..h.saturating_sub(1) {
            let v = self.a2[k] * g[k - 1] + self.b2 * o[k - 1];
            tot2[k % 4] += v;
            out[h - 1 - k] += v;
        }
        out[0] += (tot1[0] + tot1[1]) + (tot1[2] + tot1[3]);
        out[h] += (tot2[0] + tot2[1]) + (tot2[2] + tot2[3]);
    }

    /// [`advance_panel`](Self::advance_panel) compiled with AVX (the same values).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    fn panel_avx<const PAIRS: bool>(
        &self,
        state: &mut Diagonals,
        dist: &[f64],
        ld: usize,
        kmax: usize,
        cols: usize,
        out: &mut [f64],
    ) {
        self.panel_body::<PAIRS>(state, dist, ld, kmax, cols, out)
    }

    /// The panel; without `PAIRS` the distances are zero and not read.
    #[inline(always)]
    fn panel_body<const PAIRS: bool>(
        &self,
        state: &mut Diagonals,
        dist: &[f64],
        ld: usize,
        kmax: usize,
        cols: usize,
        out: &mut [f64],
    ) {
        let (n, h) = (self.n, self.n / 2);
        assert!((1..=PANEL_STEPS).contains(&cols) && kmax + 1 >= n && ld >= cols, "bad panel shape");
        assert!(out.len() >= cols + n - 2, "output too short");
        assert!(!PAIRS || dist.len() >= (kmax - 1) * ld + cols, "distances too short");
        // rows k - 2, k - 1, k of G and O over the panel's steps (a ring of three)
        let mut g = [[0.0f64; PANEL_STEPS]; 3];
        let mut o = [[0.0f64; PANEL_STEPS]; 3];
        let mut tot1 = [0.0f64; PANEL_STEPS];
        let mut tot2 = [0.0f64; PANEL_STEPS];
        let ((old_g, new_g), (old_o, new_o)) = state.step();
        for k in 1..n {
            let wk = self.w[k];
            // G_c[k] = G_{c-1}[k - 2] + w d (row k - 2 is zero while k < 2, as the ring
            // starts); the step before the panel's first is the state's row
            let (gc, gb) = two(&mut g, k % 3, (k + 1) % 3);
            let (oc, ob) = two(&mut o, k % 3, (k + 1) % 3);
            gc[0] = old_g[k - 1];
            oc[0] = old_o[k - 1];
            if PAIRS {
                let s = &dist[(kmax - k) * ld..(kmax - k) * ld + cols];
                gc[0] += wk * s[0];
                oc[0] += s[0];
                for (((x, y), (&gp, &op)), &s) in
                    gc[1..cols].iter_mut().zip(&mut oc[1..cols]).zip(gb.iter().zip(ob.iter())).zip(&s[1..])
                {
                    *x = gp + wk * s;
                    *y = op + s;
                }
            } else {
                for ((x, y), (&gp, &op)) in gc[1..cols].iter_mut().zip(&mut oc[1..cols]).zip(gb.iter().zip(ob.iter())) {
                    *x = gp;
                    *y = op;
                }
            }
            new_g[k + 1] = gc[cols - 1];
            new_o[k + 1] = oc[cols - 1];
            let (a1, b1) = (self.a1[k], self.b1[k]);
            if k <= n - 2 {
                let far = &mut out[n - 1 - k..n - 1 - k + cols];
                for c in 0..cols {
                    let v = a1 * gc[c] + b1 * oc[c];
                    tot1[c] += v;
                    far[c] += v;
                }
            } else {
                for c in 0..cols {
                    tot1[c] += a1 * gc[c] + b1 * oc[c];
                }
            }
            if k + 1 < h {
                let (a2, b2) = (self.a2[k], self.b2);
                let near = &mut out[h - 1 - k..h - 1 - k + cols];
                for c in 0..cols {
                    let v = a2 * gc[c] + b2 * oc[c];
                    tot2[c] += v;
                    near[c] += v;
                }
            }
        }
        for c in 0..cols {
            out[c] += tot1[c];
            out[c + h] += tot2[c];
        }
    }
}

/// One stream's running sums along anti-diagonals (the last row of `G` and of `O`), each
/// held twice so a step writes the new row beside the old one.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Diagonals {
    /// `[G old, G new, O old, O new]` alternating with `cur`; entry `k` at `[k + 1]`.
    rows: [Vec<f64>; 4],
    /// Which of each pair holds the current row.
    cur: usize,
}

impl Diagonals {
    /// The sums of a stream before its first frame (all zero) for width `n`.
    pub(crate) fn new(n: usize) -> Self {
        Diagonals { rows: std::array::from_fn(|_| vec![0.0; n + 1]), cur: 0 }
    }

    /// Flips to the other copy: `((old G, new G), (old O, new O))`, the new rows current.
    #[allow(clippy::type_complexity)]
    fn step(&mut self) -> ((&[f64], &mut [f64]), (&[f64], &mut [f64])) {
        let old = self.cur;
        self.cur = 1 - old;
        let [g0, g1, o0, o1] = &mut self.rows;
        if old == 0 { ((&**g0, &mut **g1), (&**o0, &mut **o1)) } else { ((&**g1, &mut **g0), (&**o1, &mut **o0)) }
    }
}

/// A live stream's running sums along anti-diagonals: one row of `G` and one of `O`, updated
/// in place a step at a time (a file's panels keep two of each, [`Diagonals`]).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LiveDiagonals {
    /// Entry `k` at `[k + 1]`.
    g: Vec<f64>,
    o: Vec<f64>,
}

impl LiveDiagonals {
    /// The sums of a stream before its first frame (all zero) for width `n`.
    pub(crate) fn new(n: usize) -> Self {
        LiveDiagonals { g: vec![0.0; n + 1], o: vec![0.0; n + 1] }
    }

    /// Back to the sums before a first frame.
    pub(crate) fn reset(&mut self) {
        self.g.iter_mut().for_each(|v| *v = 0.0);
        self.o.iter_mut().for_each(|v| *v = 0.0);
    }

    /// Heap bytes held.
    pub(crate) fn heap_bytes(&self) -> usize {
        8 * (self.g.capacity() + self.o.capacity())
    }
}

/// Element `i` to write and element `j` to read of one array (`i != j`).
fn two<T>(a: &mut [T], i: usize, j: usize) -> (&mut T, &T) {
    if i < j {
        let (l, r) = a.split_at_mut(j);
        (&mut l[i], &r[0])
    } else {
        let (l, r) = a.split_at_mut(i);
        (&mut r[0], &l[j])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::segment::kernel::ScatterKernel;

    /// Distances of a stream: `d[b][k]` for step `b`, lag `k` (a pseudo-random field).
    fn field(steps: usize, n: usize, seed: u64) -> Vec<Vec<f64>> {
        let mut x = seed;
        (0..steps)
            .map(|_| {
                (0..n)
                    .map(|_| {
                        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                        (x >> 11) as f64 / (1u64 << 53) as f64
                    })
                    .collect()
            })
            .collect()
    }

    /// The matrix form, written out: `N(t) = sum_k sum_u W[u, k] d[t - u][k]`.
    fn matrix_form(d: &[Vec<f64>], n: usize) -> Vec<f64> {
        let w = ScatterKernel::new(n, 2.5);
        (0..d.len())
            .map(|t| {
                let mut s = 0.0;
                for k in 1..n {
                    for (u, &wu) in w.column(k).iter().enumerate() {
                        if u <= t {
                            s += wu * d[t - u][k];
                        }
                    }
                }
                s
            })
            .collect()
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-13 * (1.0 + b.abs())
    }

    /// A live stream's steps, one at a time or as blocks of them (the same calls), equal the
    /// matrix form; and streams of one width and alpha share one kernel.
    #[test]
    fn live_steps_equal_the_matrix_form() {
        for n in [4usize, 6, 10, 16, 74] {
            let d = field(3 * n + 5, n, 3 + n as u64);
            let want = matrix_form(&d, n);
            let kernel = DiagonalKernel::shared(n, 2.5);
            let mut state = LiveDiagonals::new(n);
            let mut acc = vec![0.0; n - 1];
            for (t, row) in d.iter().enumerate() {
                kernel.step(&mut state, row, &mut acc);
                assert!(close(acc[0], want[t]), "n={n} t={t}: {} vs {}", acc[0], want[t]);
                acc.copy_within(1.., 0);
                acc[n - 2] = 0.0;
            }
        }
        assert!(Arc::ptr_eq(&DiagonalKernel::shared(10, 2.5), &DiagonalKernel::shared(10, 2.5)));
        assert!(!Arc::ptr_eq(&DiagonalKernel::shared(10, 2.5), &DiagonalKernel::shared(10, 2.0)));
    }

    #[test]
    fn step_by_step_equals_the_matrix_form() {
        for n in [4usize, 6, 8, 10, 16, 30, 74] {
            let d = field(3 * n + 5, n, n as u64);
            let want = matrix_form(&d, n);
            let kernel = DiagonalKernel::new(n, 2.5);
            let mut state = Diagonals::new(n);
            let mut acc = vec![0.0; n];
            for (t, row) in d.iter().enumerate() {
                // one step: a panel of one column (row[k] is the lag-k distance)
                let dist: Vec<f64> = (1..n).rev().map(|k| row[k]).collect();
                kernel.advance_panel(&mut state, Some(&dist), 1, n - 1, 1, &mut acc);
                assert!(close(acc[0], want[t]), "n={n} t={t}: {} vs {}", acc[0], want[t]);
                acc.copy_within(1.., 0);
                acc[n - 1] = 0.0;
            }
        }
    }

    #[test]
    fn panels_equal_the_matrix_form_and_carry_their_state() {
        for (n, kmax) in [(4usize, 3usize), (8, 11), (16, 15), (74, 80)] {
            let d = field(150, n.max(kmax + 1), 7 + n as u64);
            let want = matrix_form(&d, n);
            let kernel = DiagonalKernel::new(n, 2.5);
            let mut state = Diagonals::new(n);
            let mut out = vec![0.0; d.len() + n];
            // panels of uneven sizes, each laid out lag by lag
            let mut t0 = 0;
            for cols in [1usize, 5, 64, 3, 40, 37] {
                let mut dist = vec![0.0; kmax * cols];
                for k in 1..=kmax {
                    for c in 0..cols {
                        dist[(kmax - k) * cols + c] = d[t0 + c][k];
                    }
                }
                kernel.advance_panel(&mut state, Some(&dist), cols, kmax, cols, &mut out[t0..]);
                t0 += cols;
            }
            assert_eq!(t0, d.len());
            for t in 0..d.len() {
                assert!(close(out[t], want[t]), "n={n} t={t}: {} vs {}", out[t], want[t]);
            }
        }
    }

    #[test]
    fn a_block_s_pairs_run_on_without_new_ones() {
        // the file runs' blocks: a run split after step 50 into "pairs of steps < 50, then
        // steps with no pairs" plus "no pairs, then the pairs of steps >= 50" adds up to the
        // whole run, and steps without pairs (None) are steps of zero distances
        let (n, kmax) = (20usize, 23usize);
        let d = field(90, kmax + 1, 11);
        let kernel = DiagonalKernel::new(n, 2.5);
        let lay = |from: usize, to: usize, zero: bool| {
            let mut dist = vec![0.0; kmax * (to - from)];
            for k in 1..=kmax {
                for c in from..to {
                    dist[(kmax - k) * (to - from) + c - from] = if zero { 0.0 } else { d[c][k] };
                }
            }
            dist
        };
        let run = |pieces: &[(usize, usize, bool)]| {
            let mut state = Diagonals::new(n);
            let mut out = vec![0.0; 90 + n];
            for &(from, to, pairs) in pieces {
                let dist = lay(from, to, false);
                let zeros = lay(from, to, true);
                let which = if pairs { Some(&dist[..]) } else { None };
                let mut other = state.clone();
                let mut same = vec![0.0; 90 + n];
                kernel.advance_panel(&mut state, which, to - from, kmax, to - from, &mut out[from..]);
                if !pairs {
                    kernel.advance_panel(&mut other, Some(&zeros), to - from, kmax, to - from, &mut same[from..]);
                    assert_eq!(other, state);
                }
            }
            out
        };
        let whole = run(&[(0, 50, true), (50, 90, true)]);
        let first = run(&[(0, 50, true), (50, 90, false)]);
        let second = run(&[(0, 50, false), (50, 90, true)]);
        let want = matrix_form(&d, n);
        for t in 0..90 {
            assert!(close(whole[t], want[t]) && close(first[t] + second[t], want[t]), "t={t}");
        }
    }
}
