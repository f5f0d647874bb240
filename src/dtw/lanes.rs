//! Four `f64` lanes, the vector type of the skewed strip kernel, behind a small backend trait.
//!
//! [`Portable`] is a plain array with lane-wise operations (two SSE2 instructions each on x86-64);
//! [`Avx2`] maps every operation onto one AVX2 instruction and is only used by code compiled with AVX2
//! enabled after a run-time check. The kernel is written once, generic over the backend.

/// Lanes per vector.
pub(crate) const LANES: usize = 4;

/// Lane `r` of byte `r` set to bit `r` of the index: spreads a 4-bit lane mask into four bytes.
const SPREAD: [u32; 16] = {
    let mut t = [0u32; 16];
    let mut i = 0;
    while i < 16 {
        let mut r = 0;
        while r < 4 {
            t[i] |= ((i as u32 >> r) & 1) << (8 * r);
            r += 1;
        }
        i += 1;
    }
    t
};

/// Operations on four `f64` lanes.
///
/// # Safety
/// An `unsafe trait`: its methods are safe to call, so an implementation promises that they are sound
/// **wherever code generic over the backend may be instantiated with it**. [`Portable`] is sound anywhere.
/// [`Avx2`]'s methods execute AVX2 instructions, so its implementation relies on the one crate-internal
/// rule that `Avx2` is only named as a type argument inside `#[target_feature(enable = "avx2")]` functions
/// that are called only after `is_x86_feature_detected!("avx2")` (`SlopeRows::strip_avx2`, the only such
/// use); any new use must keep that rule, which is why implementing the trait requires `unsafe`.
pub(crate) unsafe trait Simd: Copy {
    /// Four `f64` lanes.
    type V: Copy;
    /// One comparison result per lane.
    type M: Copy;
    /// Every lane `v`.
    fn splat(v: f64) -> Self::V;
    /// Lanes from an array.
    fn from_array(a: [f64; LANES]) -> Self::V;
    /// The first four values of `s`.
    fn load(s: &[f64]) -> Self::V;
    /// Lane-wise sum.
    fn add(a: Self::V, b: Self::V) -> Self::V;
    /// Lane-wise difference.
    fn sub(a: Self::V, b: Self::V) -> Self::V;
    /// Lane-wise product.
    fn mul(a: Self::V, b: Self::V) -> Self::V;
    /// Lane-wise square root.
    fn sqrt(a: Self::V) -> Self::V;
    /// Lane-wise `a ≤ b`.
    fn le(a: Self::V, b: Self::V) -> Self::M;
    /// Lane-wise `a < b`.
    fn lt(a: Self::V, b: Self::V) -> Self::M;
    /// Lane-wise `a || b`.
    fn or(a: Self::M, b: Self::M) -> Self::M;
    /// A mask from booleans.
    fn mask(m: [bool; LANES]) -> Self::M;
    /// Lane-wise `if m { a } else { b }`.
    fn select(m: Self::M, a: Self::V, b: Self::V) -> Self::V;
    /// The lanes moved up by one, `first` entering lane 0 (the last lane drops out).
    fn shift_in(a: Self::V, first: f64) -> Self::V;
    /// The last lane.
    fn last(a: Self::V) -> f64;
    /// Bit `r` = lane `r` of the mask.
    fn bits(m: Self::M) -> u32;
    /// The four bytes `(!diag_wins) | horizontal << 1` of the lanes, lane `r` in byte `r`.
    #[inline(always)]
    fn codes(diag_wins: Self::M, horizontal: Self::M) -> u32 {
        SPREAD[(!Self::bits(diag_wins) & 15) as usize]
            | (SPREAD[Self::bits(horizontal) as usize] << 1)
    }
}

/// Portable backend: arrays.
#[derive(Clone, Copy)]
pub(crate) struct Portable;

// SAFETY: plain array arithmetic, sound on every target.
unsafe impl Simd for Portable {
    type V = [f64; LANES];
    type M = [bool; LANES];
    #[inline(always)]
    fn splat(v: f64) -> Self::V {
        [v; LANES]
    }
    #[inline(always)]
    fn from_array(a: [f64; LANES]) -> Self::V {
        a
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self::V {
        [s[0], s[1], s[2], s[3]]
    }
    #[inline(always)]
    fn add(a: Self::V, b: Self::V) -> Self::V {
        std::array::from_fn(|r| a[r] + b[r])
    }
    #[inline(always)]
    fn sub(a: Self::V, b: Self::V) -> Self::V {
        std::array::from_fn(|r| a[r] - b[r])
    }
    #[inline(always)]
    fn mul(a: Self::V, b: Self::V) -> Self::V {
        std::array::from_fn(|r| a[r] * b[r])
    }
    #[inline(always)]
    fn sqrt(a: Self::V) -> Self::V {
        a.map(f64::sqrt)
    }
    #[inline(always)]
    fn le(a: Self::V, b: Self::V) -> Self::M {
        std::array::from_fn(|r| a[r] <= b[r])
    }
    #[inline(always)]
    fn lt(a: Self::V, b: Self::V) -> Self::M {
        std::array::from_fn(|r| a[r] < b[r])
    }
    #[inline(always)]
    fn or(a: Self::M, b: Self::M) -> Self::M {
        std::array::from_fn(|r| a[r] || b[r])
    }
    #[inline(always)]
    fn mask(m: [bool; LANES]) -> Self::M {
        m
    }
    #[inline(always)]
    fn select(m: Self::M, a: Self::V, b: Self::V) -> Self::V {
        std::array::from_fn(|r| if m[r] { a[r] } else { b[r] })
    }
    #[inline(always)]
    fn shift_in(a: Self::V, first: f64) -> Self::V {
        [first, a[0], a[1], a[2]]
    }
    #[inline(always)]
    fn last(a: Self::V) -> f64 {
        a[LANES - 1]
    }
    #[inline(always)]
    fn bits(m: Self::M) -> u32 {
        (0..LANES).map(|r| (m[r] as u32) << r).sum()
    }
}

/// AVX2 backend: one ymm register per vector.
///
/// Only code compiled with AVX2 enabled, after checking that the CPU has it, may use this backend.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Avx2;

#[cfg(target_arch = "x86_64")]
mod avx2 {
    // SAFETY (every `unsafe` below): `Avx2` is only used inside functions compiled with AVX2 enabled, which
    // are only called after `is_x86_feature_detected!("avx2")`; loads read exactly four checked lanes.
    use super::{Avx2, Simd, LANES};
    use std::arch::x86_64::*;

    // SAFETY: see the trait's contract: `Avx2` is only instantiated inside AVX2-enabled functions called
    // after run-time detection.
    unsafe impl Simd for Avx2 {
        type V = __m256d;
        type M = __m256d;
        #[inline(always)]
        fn splat(v: f64) -> __m256d {
            unsafe { _mm256_set1_pd(v) }
        }
        #[inline(always)]
        fn from_array(a: [f64; LANES]) -> __m256d {
            unsafe { _mm256_loadu_pd(a.as_ptr()) }
        }
        #[inline(always)]
        fn load(s: &[f64]) -> __m256d {
            let s = &s[..LANES];
            unsafe { _mm256_loadu_pd(s.as_ptr()) }
        }
        #[inline(always)]
        fn add(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_add_pd(a, b) }
        }
        #[inline(always)]
        fn sub(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_sub_pd(a, b) }
        }
        #[inline(always)]
        fn mul(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_mul_pd(a, b) }
        }
        #[inline(always)]
        fn sqrt(a: __m256d) -> __m256d {
            unsafe { _mm256_sqrt_pd(a) }
        }
        #[inline(always)]
        fn le(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_LE_OQ>(a, b) }
        }
        #[inline(always)]
        fn lt(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(a, b) }
        }
        #[inline(always)]
        fn or(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_or_pd(a, b) }
        }
        #[inline(always)]
        fn mask(m: [bool; LANES]) -> __m256d {
            let bits = m.map(|b| if b { f64::from_bits(u64::MAX) } else { 0.0 });
            unsafe { _mm256_loadu_pd(bits.as_ptr()) }
        }
        #[inline(always)]
        fn select(m: __m256d, a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_blendv_pd(b, a, m) }
        }
        #[inline(always)]
        fn shift_in(a: __m256d, first: f64) -> __m256d {
            unsafe {
                let rotated = _mm256_permute4x64_pd::<0b10_01_00_11>(a);
                _mm256_blend_pd::<0b0001>(rotated, _mm256_set1_pd(first))
            }
        }
        #[inline(always)]
        fn last(a: __m256d) -> f64 {
            unsafe {
                _mm_cvtsd_f64(_mm_unpackhi_pd(
                    _mm256_extractf128_pd::<1>(a),
                    _mm256_extractf128_pd::<1>(a),
                ))
            }
        }
        #[inline(always)]
        fn bits(m: __m256d) -> u32 {
            unsafe { _mm256_movemask_pd(m) as u32 }
        }
    }
}
