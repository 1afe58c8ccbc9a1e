//! What this CPU's vector units can run, detected in one place for every kernel, and the one
//! rule on fused multiply-add.
//!
//! The rule: a kernel whose values must equal the scalar reference bit for bit (the lane
//! distances of `lanes.rs`, the diagonal sums of `diagonal.rs`) never fuses, so every CPU
//! path gives the same bits; the register tiles of `tiles/` (the distances of a whole clip,
//! whose sums are checked against the portable loop to 1e-12) fuse where the CPU has FMA,
//! because there the speed is the point and the rounding is bounded.

/// Whether the CPU has AVX (the lane and diagonal kernels' wide path).
pub(crate) fn avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Whether the CPU has AVX2 and FMA (the register tiles' fast path).
pub(crate) fn avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
