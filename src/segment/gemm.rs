//! Matrix products through the `gemm` crate's kernels (chosen at run time for the CPU), on
//! strided views that are checked to lie in their slices.

/// A strided matrix inside a slice: element `(i, j)` at `offset + i * rs + j * cs`.
pub(crate) struct View<T> {
    data: T,
    offset: usize,
    rs: isize,
    cs: isize,
}

impl<'a> View<&'a [f64]> {
    pub(crate) fn new(data: &'a [f64], offset: usize, rs: isize, cs: isize) -> Self {
        View { data, offset, rs, cs }
    }
}

impl<'a> View<&'a mut [f64]> {
    pub(crate) fn new_mut(data: &'a mut [f64], offset: usize, rs: isize, cs: isize) -> Self {
        View { data, offset, rs, cs }
    }
}

/// Panics unless every element of a `rows x cols` view lies in a slice of `len` values.
fn check_view(len: usize, offset: usize, rs: isize, cs: isize, rows: usize, cols: usize) {
    let corners =
        [0, (rows as isize - 1) * rs, (cols as isize - 1) * cs, (rows as isize - 1) * rs + (cols as isize - 1) * cs];
    let (lo, hi) = (corners.iter().min().copied().unwrap_or(0), corners.iter().max().copied().unwrap_or(0));
    assert!(offset as isize + lo >= 0 && ((offset as isize + hi) as usize) < len, "matrix view out of its slice");
}

/// `C = A B` (`[m, k, n]`: A is `m x k`, B `k x n`), through the `gemm` crate's kernels
/// (chosen at run time for the CPU: AVX2 with FMA, AVX-512 with the `x86-v4` feature of
/// `gemm`, NEON; one thread). The views are checked
/// to lie in their slices; C's strides must not make two elements share a place.
pub(crate) fn gemm([m, k, n]: [usize; 3], a: View<&[f64]>, b: View<&[f64]>, c: View<&mut [f64]>) {
    if m == 0 || n == 0 {
        return;
    }
    assert!(k > 0, "empty inner dimension");
    check_view(a.data.len(), a.offset, a.rs, a.cs, m, k);
    check_view(b.data.len(), b.offset, b.rs, b.cs, k, n);
    check_view(c.data.len(), c.offset, c.rs, c.cs, m, n);
    assert!(c.rs != 0 && c.cs != 0 && (c.rs.unsigned_abs() >= n || c.cs.unsigned_abs() >= m), "C's elements overlap");
    // SAFETY: every element each view addresses lies in its slice (checked above); C is a
    // unique borrow whose elements are distinct places (its strides separate them).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.data.as_mut_ptr().add(c.offset),
            c.cs,
            c.rs,
            false,
            a.data.as_ptr().add(a.offset),
            a.cs,
            a.rs,
            b.data.as_ptr().add(b.offset),
            b.cs,
            b.rs,
            0.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// The single-thread `f64` matrix-multiply rate of this machine through the same library,
/// in GFLOP/s (`2 n^3` flops per product of two `n x n` matrices, best of `reps`).
pub fn matmul_gflops(n: usize, reps: usize) -> f64 {
    let a: Vec<f64> = (0..n * n).map(|i| ((i * 7919) % 1000) as f64 * 1e-3).collect();
    let b: Vec<f64> = (0..n * n).map(|i| ((i * 104_729) % 1000) as f64 * 1e-3).collect();
    let mut c = vec![0.0; n * n];
    let mut best = f64::INFINITY;
    for _ in 0..reps.max(1) {
        let t = std::time::Instant::now();
        let ni = n as isize;
        gemm([n, n, n], View::new(&a, 0, ni, 1), View::new(&b, 0, ni, 1), View::new_mut(&mut c, 0, ni, 1));
        best = best.min(t.elapsed().as_secs_f64());
        std::hint::black_box(&c);
    }
    2.0 * (n as f64).powi(3) / best / 1e9
}
