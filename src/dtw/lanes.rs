//! `f64` lane vectors, the vector type of the skewed strip kernel, behind a small backend trait, and the choice
//! of backend at run time.
//!
//! [`Portable`] is a plain array of four lanes with lane-wise operations (two SSE2 instructions each on
//! x86-64); [`Avx2`] maps every operation onto one AVX2 instruction on four lanes, and [`Avx512`] onto one
//! AVX-512 instruction on eight lanes (comparisons into mask registers). The kernel is written once, generic
//! over the backend; [`Backend`] says which one a programme runs: the best the CPU has, unless the
//! `STYLEWARP_SIMD` environment variable (`portable`, `avx2` or `avx512`, read once) asks for a lesser one.

use std::sync::OnceLock;

/// Byte `r` set to bit `r` of the index: spreads an 8-bit lane mask into eight bytes.
const SPREAD: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut i = 0;
    while i < 256 {
        let mut r = 0;
        while r < 8 {
            t[i] |= ((i as u64 >> r) & 1) << (8 * r);
            r += 1;
        }
        i += 1;
    }
    t
};

/// Operations on [`Simd::LANES`] `f64` lanes.
///
/// # Safety
/// An `unsafe trait`: its methods are safe to call, so an implementation promises that they are sound
/// **wherever code generic over the backend may be instantiated with it**. [`Portable`] is sound anywhere.
/// [`Avx2`]'s and [`Avx512`]'s methods execute AVX2 and AVX-512 (F, VL, DQ) instructions, so their
/// implementations rely on the one crate-internal rule that `Avx2` (`Avx512`) is only named as a type
/// argument inside `#[target_feature(enable = ...)]` functions with those features that are called only
/// when the [`Backend`] of the running programme is [`Backend::Avx2`] ([`Backend::Avx512`]), which
/// [`Backend`] only yields after `is_x86_feature_detected!` confirmed the features (`SlopeRows::strip_avx2`,
/// `SlopeRows::strip_avx512`, `RunStrip::sweep_avx2` and `RunStrip::sweep_avx512`, the only such uses); any new use must keep that rule, which is why
/// implementing the trait requires `unsafe`. [`Simd::load_ptr`] is an `unsafe fn` of its own: its caller
/// promises that the lanes it reads are in bounds.
pub(crate) unsafe trait Simd: Copy {
    /// Lanes per vector (at most 8).
    const LANES: usize;
    /// The lanes.
    type V: Copy;
    /// One comparison result per lane.
    type M: Copy;
    /// Every lane `v`.
    fn splat(v: f64) -> Self::V;
    /// The first [`Simd::LANES`] values of `s`.
    fn load(s: &[f64]) -> Self::V;
    /// Writes the lanes, whole numbers in `0..2^31`, as integers to the first [`Simd::LANES`] values of
    /// `out`.
    fn store_u32(a: Self::V, out: &mut [u32]);
    /// The [`Simd::LANES`] values from `p` on.
    ///
    /// # Safety
    /// `p .. p + LANES` must be readable `f64`s (inside one allocation).
    unsafe fn load_ptr(p: *const f64) -> Self::V;
    /// Lane-wise sum.
    fn add(a: Self::V, b: Self::V) -> Self::V;
    /// Lane-wise difference.
    fn sub(a: Self::V, b: Self::V) -> Self::V;
    /// Lane-wise product.
    fn mul(a: Self::V, b: Self::V) -> Self::V;
    /// Lane-wise square root.
    fn sqrt(a: Self::V) -> Self::V;
    /// Lane-wise `if a < b { a } else { b }` (x86's `minpd`: exactly the select of [`Simd::lt`]).
    fn min(a: Self::V, b: Self::V) -> Self::V;
    /// Lane-wise `a ≤ b`.
    fn le(a: Self::V, b: Self::V) -> Self::M;
    /// Lane-wise `a < b`.
    fn lt(a: Self::V, b: Self::V) -> Self::M;
    /// Lane-wise `a || b`.
    fn or(a: Self::M, b: Self::M) -> Self::M;
    /// The mask whose lane `r` is bit `r` of `bits`.
    fn mask(bits: u32) -> Self::M;
    /// Lane-wise `if m { a } else { b }`.
    fn select(m: Self::M, a: Self::V, b: Self::V) -> Self::V;
    /// The lanes moved up by one, `first` entering lane 0 (the last lane drops out).
    fn shift_in(a: Self::V, first: f64) -> Self::V;
    /// The last lane.
    fn last(a: Self::V) -> f64;
    /// Bit `r` = lane `r` of the mask.
    fn bits(m: Self::M) -> u32;
    /// The bytes `(!diag_wins) | horizontal << 1` of the lanes, lane `r` in byte `r`.
    #[inline(always)]
    fn codes(diag_wins: Self::M, horizontal: Self::M) -> u64 {
        let all = (1u32 << Self::LANES) - 1;
        SPREAD[(!Self::bits(diag_wins) & all) as usize]
            | (SPREAD[Self::bits(horizontal) as usize] << 1)
    }
}

/// Portable backend: arrays of four lanes.
#[derive(Clone, Copy)]
pub(crate) struct Portable;

// SAFETY: plain array arithmetic, sound on every target; `load_ptr`'s caller guarantees four readable lanes.
unsafe impl Simd for Portable {
    const LANES: usize = 4;
    type V = [f64; 4];
    /// All ones or all zeros per lane, as the vector backends' masks: selects are then bit operations, with
    /// no branch for the compiler to make of them (with `bool` lanes it branched in the step loop, and
    /// mispredicted).
    type M = [u64; 4];
    #[inline(always)]
    fn splat(v: f64) -> Self::V {
        [v; 4]
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self::V {
        [s[0], s[1], s[2], s[3]]
    }
    #[inline(always)]
    fn store_u32(a: Self::V, out: &mut [u32]) {
        for (o, v) in out[..4].iter_mut().zip(a) {
            *o = v as u32;
        }
    }
    #[inline(always)]
    unsafe fn load_ptr(p: *const f64) -> Self::V {
        // SAFETY: the caller guarantees that `p .. p + 4` are readable.
        unsafe { p.cast::<[f64; 4]>().read_unaligned() }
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
    fn min(a: Self::V, b: Self::V) -> Self::V {
        std::array::from_fn(|r| if a[r] < b[r] { a[r] } else { b[r] })
    }
    #[inline(always)]
    fn le(a: Self::V, b: Self::V) -> Self::M {
        std::array::from_fn(|r| lane_mask(a[r] <= b[r]))
    }
    #[inline(always)]
    fn lt(a: Self::V, b: Self::V) -> Self::M {
        std::array::from_fn(|r| lane_mask(a[r] < b[r]))
    }
    #[inline(always)]
    fn or(a: Self::M, b: Self::M) -> Self::M {
        std::array::from_fn(|r| a[r] | b[r])
    }
    #[inline(always)]
    fn mask(bits: u32) -> Self::M {
        std::array::from_fn(|r| lane_mask(bits >> r & 1 != 0))
    }
    #[inline(always)]
    fn select(m: Self::M, a: Self::V, b: Self::V) -> Self::V {
        std::array::from_fn(|r| f64::from_bits((a[r].to_bits() & m[r]) | (b[r].to_bits() & !m[r])))
    }
    #[inline(always)]
    fn shift_in(a: Self::V, first: f64) -> Self::V {
        [first, a[0], a[1], a[2]]
    }
    #[inline(always)]
    fn last(a: Self::V) -> f64 {
        a[3]
    }
    #[inline(always)]
    fn bits(m: Self::M) -> u32 {
        (0..4).map(|r| ((m[r] & 1) as u32) << r).sum()
    }
}

/// A [`Portable`] mask lane: all ones where `set`.
#[inline(always)]
fn lane_mask(set: bool) -> u64 {
    0u64.wrapping_sub(u64::from(set))
}

/// AVX2 backend: one ymm register of four lanes per vector.
///
/// Only code compiled with AVX2 enabled, on a CPU that has it, may use this backend.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Avx2;

/// AVX-512 backend: one zmm register of eight lanes per vector, comparisons into mask registers.
///
/// Only code compiled with AVX-512 F, VL and DQ enabled, on a CPU that has them, may use this backend.
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy)]
pub(crate) struct Avx512;

#[cfg(target_arch = "x86_64")]
mod x86 {
    // SAFETY (every `unsafe` block below): `Avx2` (`Avx512`) is only used inside functions compiled with
    // AVX2 (AVX-512 F/VL/DQ) enabled, which are only called on a CPU that has them (see the trait's
    // contract); loads read exactly the lanes of a checked slice, or what `load_ptr`'s caller guarantees.
    use super::{Avx2, Avx512, Simd};
    use std::arch::x86_64::*;

    // SAFETY: see the trait's contract: `Avx2` is only instantiated inside AVX2-enabled functions called
    // after run-time detection.
    unsafe impl Simd for Avx2 {
        const LANES: usize = 4;
        type V = __m256d;
        type M = __m256d;
        #[inline(always)]
        fn splat(v: f64) -> __m256d {
            unsafe { _mm256_set1_pd(v) }
        }
        #[inline(always)]
        fn load(s: &[f64]) -> __m256d {
            let s = &s[..4];
            unsafe { _mm256_loadu_pd(s.as_ptr()) }
        }
        #[inline(always)]
        fn store_u32(a: __m256d, out: &mut [u32]) {
            // Signed conversion: exact for whole numbers below 2^31.
            let out = &mut out[..4];
            unsafe { _mm_storeu_si128(out.as_mut_ptr().cast(), _mm256_cvttpd_epi32(a)) }
        }
        #[inline(always)]
        unsafe fn load_ptr(p: *const f64) -> __m256d {
            unsafe { _mm256_loadu_pd(p) }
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
        fn min(a: __m256d, b: __m256d) -> __m256d {
            unsafe { _mm256_min_pd(a, b) }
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
        fn mask(bits: u32) -> __m256d {
            let lanes: [f64; 4] = std::array::from_fn(|r| {
                f64::from_bits(if bits >> r & 1 != 0 { u64::MAX } else { 0 })
            });
            unsafe { _mm256_loadu_pd(lanes.as_ptr()) }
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

    // SAFETY: see the trait's contract: `Avx512` is only instantiated inside AVX-512-enabled functions
    // called after run-time detection.
    unsafe impl Simd for Avx512 {
        const LANES: usize = 8;
        type V = __m512d;
        type M = __mmask8;
        #[inline(always)]
        fn splat(v: f64) -> __m512d {
            unsafe { _mm512_set1_pd(v) }
        }
        #[inline(always)]
        fn load(s: &[f64]) -> __m512d {
            let s = &s[..8];
            unsafe { _mm512_loadu_pd(s.as_ptr()) }
        }
        #[inline(always)]
        fn store_u32(a: __m512d, out: &mut [u32]) {
            let out = &mut out[..8];
            unsafe { _mm256_storeu_si256(out.as_mut_ptr().cast(), _mm512_cvttpd_epu32(a)) }
        }
        #[inline(always)]
        unsafe fn load_ptr(p: *const f64) -> __m512d {
            unsafe { _mm512_loadu_pd(p) }
        }
        #[inline(always)]
        fn add(a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_add_pd(a, b) }
        }
        #[inline(always)]
        fn sub(a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_sub_pd(a, b) }
        }
        #[inline(always)]
        fn mul(a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_mul_pd(a, b) }
        }
        #[inline(always)]
        fn sqrt(a: __m512d) -> __m512d {
            unsafe { _mm512_sqrt_pd(a) }
        }
        #[inline(always)]
        fn min(a: __m512d, b: __m512d) -> __m512d {
            unsafe { _mm512_min_pd(a, b) }
        }
        #[inline(always)]
        fn le(a: __m512d, b: __m512d) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(a, b) }
        }
        #[inline(always)]
        fn lt(a: __m512d, b: __m512d) -> __mmask8 {
            unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(a, b) }
        }
        #[inline(always)]
        fn or(a: __mmask8, b: __mmask8) -> __mmask8 {
            a | b
        }
        #[inline(always)]
        fn mask(bits: u32) -> __mmask8 {
            bits as __mmask8
        }
        #[inline(always)]
        fn select(m: __mmask8, a: __m512d, b: __m512d) -> __m512d {
            // Lanes whose mask bit is set come from the second operand.
            unsafe { _mm512_mask_blend_pd(m, b, a) }
        }
        #[inline(always)]
        fn shift_in(a: __m512d, first: f64) -> __m512d {
            // valignq of (a : first…first) by seven lanes: [first, a0, …, a6].
            unsafe {
                _mm512_castsi512_pd(_mm512_alignr_epi64::<7>(
                    _mm512_castpd_si512(a),
                    _mm512_castpd_si512(_mm512_set1_pd(first)),
                ))
            }
        }
        #[inline(always)]
        fn last(a: __m512d) -> f64 {
            unsafe {
                _mm_cvtsd_f64(_mm_unpackhi_pd(
                    _mm512_extractf64x2_pd::<3>(a),
                    _mm512_extractf64x2_pd::<3>(a),
                ))
            }
        }
        #[inline(always)]
        fn bits(m: __mmask8) -> u32 {
            u32::from(m)
        }
    }
}

/// Which [`Simd`] backend a programme runs on.
///
/// A value other than [`Backend::Portable`] is only ever produced after the CPU was found to have the
/// backend's instructions ([`Backend::available`], [`Backend::selected`]), which is what makes dispatching on
/// it sound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Backend {
    /// [`Portable`], every target.
    Portable,
    /// [`Avx2`] (x86-64 with AVX2).
    #[cfg(target_arch = "x86_64")]
    Avx2,
    /// [`Avx512`] (x86-64 with AVX-512 F, VL and DQ).
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

impl Backend {
    /// Every backend this CPU can run, the best last.
    pub(crate) fn available() -> Vec<Backend> {
        #[allow(unused_mut)]
        let mut all = vec![Backend::Portable];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                all.push(Backend::Avx2);
            }
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::arch::is_x86_feature_detected!("avx512dq")
            {
                all.push(Backend::Avx512);
            }
        }
        all
    }

    /// The backend of every programme: the best available one, or the best available one not above what the
    /// `STYLEWARP_SIMD` environment variable asks for (`portable`, `avx2`, `avx512`; read once per process,
    /// any other value is ignored).
    pub(crate) fn selected() -> Backend {
        static SELECTED: OnceLock<Backend> = OnceLock::new();
        *SELECTED.get_or_init(|| {
            let wanted = std::env::var("STYLEWARP_SIMD").ok();
            Self::choose(wanted.as_deref(), &Self::available())
        })
    }

    /// The best of `available` that is not above `wanted` (a `STYLEWARP_SIMD` value).
    fn choose(wanted: Option<&str>, available: &[Backend]) -> Backend {
        let cap = match wanted.map(|w| w.trim().to_ascii_lowercase()).as_deref() {
            Some("portable") => Some(Backend::Portable),
            #[cfg(target_arch = "x86_64")]
            Some("avx2") => Some(Backend::Avx2),
            _ => None,
        };
        available
            .iter()
            .copied()
            .filter(|&b| cap.is_none_or(|cap| b <= cap))
            .max()
            .unwrap_or(Backend::Portable)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_environment_switch_caps_the_backend() {
        let all = Backend::available();
        assert_eq!(all[0], Backend::Portable);
        assert_eq!(Backend::choose(Some("portable"), &all), Backend::Portable);
        assert_eq!(Backend::choose(Some(" Portable "), &all), Backend::Portable);
        let best = *all.last().unwrap();
        assert_eq!(Backend::choose(None, &all), best);
        assert_eq!(Backend::choose(Some("avx512"), &all), best);
        assert_eq!(Backend::choose(Some("nonsense"), &all), best);
        #[cfg(target_arch = "x86_64")]
        {
            let avx2 = Backend::choose(Some("avx2"), &all);
            assert!(avx2 <= Backend::Avx2 && all.contains(&avx2));
            // A backend the CPU lacks is never chosen.
            assert_eq!(
                Backend::choose(None, &[Backend::Portable]),
                Backend::Portable
            );
            assert_eq!(
                Backend::choose(Some("avx512"), &[Backend::Portable, Backend::Avx2]),
                Backend::Avx2
            );
        }
    }

    /// Every backend computes the same lanes as the portable one.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn x86_backends_agree_with_portable_lane_by_lane() {
        let a = [1.5, -2.0, f64::INFINITY, 0.25, 3.0, 3.0, -0.5, 7.0];
        let b = [1.5, 4.0, 2.0, f64::INFINITY, 2.0, 3.0, 8.0, -1.0];
        let p = |f: fn([f64; 4], [f64; 4]) -> [f64; 4]| -> [f64; 8] {
            let (lo, hi) = (
                f(a[..4].try_into().unwrap(), b[..4].try_into().unwrap()),
                f(a[4..].try_into().unwrap(), b[4..].try_into().unwrap()),
            );
            std::array::from_fn(|r| if r < 4 { lo[r] } else { hi[r - 4] })
        };
        let expected_min = p(Portable::min);
        let expected_shift = [9.0, a[0], a[1], a[2], a[3], a[4], a[5], a[6]];
        let portable_codes = |lo: bool| {
            let s = if lo { 0 } else { 4 };
            let (x, y): ([f64; 4], [f64; 4]) = (
                a[s..s + 4].try_into().unwrap(),
                b[s..s + 4].try_into().unwrap(),
            );
            Portable::codes(Portable::le(x, y), Portable::lt(y, x))
        };
        let expected_codes = portable_codes(true) | portable_codes(false) << 32;
        if Backend::available().contains(&Backend::Avx512) {
            // SAFETY: the CPU has AVX-512 F/VL/DQ (checked just above).
            unsafe { check_avx512(&a, &b, &expected_min, &expected_shift, expected_codes) };
        }
        if Backend::available().contains(&Backend::Avx2) {
            // SAFETY: the CPU has AVX2 (checked just above).
            unsafe { check_avx2(&a, &b, &expected_min, expected_codes) };
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq")]
    unsafe fn check_avx512(
        a: &[f64; 8],
        b: &[f64; 8],
        min: &[f64; 8],
        shift: &[f64; 8],
        codes: u64,
    ) {
        let (va, vb) = (Avx512::load(a), Avx512::load(b));
        let mut out = [0.0; 8];
        let store = |v, out: &mut [f64; 8]| unsafe {
            std::arch::x86_64::_mm512_storeu_pd(out.as_mut_ptr(), v)
        };
        store(Avx512::min(va, vb), &mut out);
        assert_eq!(out.map(f64::to_bits), min.map(f64::to_bits));
        store(Avx512::shift_in(va, 9.0), &mut out);
        assert_eq!(&out, shift);
        assert_eq!(Avx512::last(va), a[7]);
        assert_eq!(Avx512::codes(Avx512::le(va, vb), Avx512::lt(vb, va)), codes);
        let whole = [0.0, 1.0, 7.0, 255.0, 256.0, 65_535.0, 1e9, 2_147_483_647.0];
        let mut ints = [0u32; 8];
        Avx512::store_u32(Avx512::load(&whole), &mut ints);
        assert_eq!(ints, whole.map(|w| w as u32));
        store(Avx512::select(Avx512::mask(0b1010_0101), va, vb), &mut out);
        assert_eq!(
            out,
            std::array::from_fn(|r| if 0b1010_0101u32 >> r & 1 != 0 {
                a[r]
            } else {
                b[r]
            })
        );
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn check_avx2(a: &[f64; 8], b: &[f64; 8], min: &[f64; 8], codes: u64) {
        let mut out = [0.0; 8];
        let mut word = 0u64;
        for h in 0..2 {
            let (va, vb) = (Avx2::load(&a[4 * h..]), Avx2::load(&b[4 * h..]));
            unsafe {
                std::arch::x86_64::_mm256_storeu_pd(out[4 * h..].as_mut_ptr(), Avx2::min(va, vb))
            };
            word |= Avx2::codes(Avx2::le(va, vb), Avx2::lt(vb, va)) << (32 * h);
            let whole = [3.0, 255.0, 1e9, 2_147_483_647.0];
            let mut ints = [0u32; 4];
            Avx2::store_u32(Avx2::load(&whole), &mut ints);
            assert_eq!(ints, whole.map(|w| w as u32));
            assert_eq!(Avx2::last(va), a[4 * h + 3]);
        }
        assert_eq!(out.map(f64::to_bits), min.map(f64::to_bits));
        assert_eq!(word, codes);
    }
}
