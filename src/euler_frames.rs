//! Rotation channels of many frames at once into unit quaternions: the conversion behind
//! [`crate::euler::intrinsic_euler_to_quaternions`] and the BVH reader.
//!
//! A joint's frames are held as columns ([`FrameQuaternions`]); each rotation channel multiplies them by
//! its axis rotation. The sine and cosine of each half-angle come from a reduction in **degrees** (exact:
//! the angle minus the nearest multiple of 90°) and two short polynomials on [−π/4, π/4] (fdlibm's
//! `__kernel_sin` and `__kernel_cos`: within half an EPSILON of the exact value measured, and within two
//! EPSILON of their own size near zero), with no branch in the loop over the values (the angles beyond
//! [`REDUCED_LIMIT`], which no capture writes, are redone after it), so that the compiler vectorises every
//! step across the frames. It is compiled twice, for the
//! baseline target and, picked at run time, with AVX2: the same operations in the same order (no fused
//! multiply-add), so the same bits.

use crate::euler::Axis;

/// Frames of one batch: the column length of [`FrameQuaternions`].
pub(crate) const FRAMES: usize = 64;

/// Half-angles (degrees) up to this size are reduced exactly in degrees (`2^44`; the nearest multiple of
/// 90° is then an integer of under 2^38 and found by the round-to-nearest constant below). Larger finite
/// angles, which no capture writes, take the library's `sin_cos` of the angle reduced by `%` 360°.
const REDUCED_LIMIT: f64 = 17_592_186_044_416.0;

/// Adding and subtracting `1.5 · 2^52` rounds a double of magnitude below 2^51 to the nearest integer
/// (ties to even), and leaves that integer in the low bits of the sum.
const ROUND_TO_INTEGER: f64 = 6_755_399_441_055_744.0;

/// The coefficients of fdlibm's `__kernel_sin` (odd terms from x³).
const S: [f64; 6] = [
    -0.16666666666666632,
    0.00833333333332249,
    -0.0001984126982985795,
    2.7557313707070068e-06,
    -2.5050760253406863e-08,
    1.58969099521155e-10,
];

/// The coefficients of fdlibm's `__kernel_cos` (even terms from x⁴).
const C: [f64; 6] = [
    0.0416666666666666,
    -0.001388888888887411,
    2.480158728947673e-05,
    -2.7557314351390663e-07,
    2.087572321298175e-09,
    -1.1359647557788195e-11,
];

/// `(sin, cos)` of half of `degrees` (finite), for half-angles up to [`REDUCED_LIMIT`] within half an
/// EPSILON of the exact values measured, and within two EPSILON of their own size (the library's `sin_cos`
/// beyond).
///
/// ```text
/// half = degrees / 2 = 90°·k + r,  |r| ≤ 45°  →  sin/cos(r·π/180) on [−π/4, π/4], swapped and signed by k mod 4
/// ```
#[inline(always)]
pub(crate) fn half_angle_sin_cos(degrees: f64) -> (f64, f64) {
    let half = degrees * 0.5;
    let shifted = half * (1.0 / 90.0) + ROUND_TO_INTEGER;
    let quarter_turns = shifted - ROUND_TO_INTEGER;
    // Exact: both terms are multiples of the ulp of `half`, and the difference is at most ~45.
    let r = (half - 90.0 * quarter_turns) * (std::f64::consts::PI / 180.0);
    let z = r * r;
    let sin_r = r + z * r * (S[0] + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5])))));
    let zz = z * z;
    let tail = z * (C[0] + z * (C[1] + z * C[2])) + zz * zz * (C[3] + z * (C[4] + z * C[5]));
    let half_z = 0.5 * z;
    let head = 1.0 - half_z;
    let cos_r = head + (((1.0 - head) - half_z) + z * tail);
    // k mod 4 from the low bits of the shifted sum (two's complement): 1 and 3 swap sine and cosine,
    // 2 and 3 negate the sine, 1 and 2 the cosine.
    let k = shifted.to_bits();
    let (a, b) = if k & 1 == 0 {
        (sin_r, cos_r)
    } else {
        (cos_r, sin_r)
    };
    let sin = f64::from_bits(a.to_bits() ^ ((k & 2) << 62));
    let cos = f64::from_bits(b.to_bits() ^ ((k.wrapping_add(1) & 2) << 62));
    (sin, cos)
}

/// The library's `(sin, cos)` of half of `degrees`, reduced by `%` 360° first (exact): for the angles beyond
/// [`REDUCED_LIMIT`].
fn half_angle_sin_cos_libm(degrees: f64) -> (f64, f64) {
    ((degrees * 0.5) % 360.0).to_radians().sin_cos()
}

/// The rotations of up to [`FRAMES`] frames of one joint, as four columns (scalar `w` and vector `x y z`),
/// built up one rotation channel at a time.
pub(crate) struct FrameQuaternions {
    len: usize,
    w: [f64; FRAMES],
    x: [f64; FRAMES],
    y: [f64; FRAMES],
    z: [f64; FRAMES],
    sin: [f64; FRAMES],
    cos: [f64; FRAMES],
}

impl FrameQuaternions {
    /// Identity rotations for `len` (≤ [`FRAMES`]) frames.
    pub(crate) fn identity(len: usize) -> Self {
        assert!(len <= FRAMES, "a batch holds at most {FRAMES} frames");
        FrameQuaternions {
            len,
            w: [1.0; FRAMES],
            x: [0.0; FRAMES],
            y: [0.0; FRAMES],
            z: [0.0; FRAMES],
            sin: [0.0; FRAMES],
            cos: [0.0; FRAMES],
        }
    }

    /// `q ← q · (cos(a/2), sin(a/2)·axis)` for each frame, `a` its angle in `degrees` (finite; one per
    /// frame): the next intrinsic rotation of an Euler order.
    pub(crate) fn rotate(&mut self, axis: Axis, degrees: &[f64]) {
        assert_eq!(degrees.len(), self.len, "one angle per frame");
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { self.rotate_avx2(axis, degrees) };
        }
        self.rotate_generic(axis, degrees)
    }

    /// [`FrameQuaternions::rotate`] with the angles taken from an iterator (a column of a table), which
    /// must give exactly one per frame.
    pub(crate) fn rotate_column(&mut self, axis: Axis, degrees: impl IntoIterator<Item = f64>) {
        let mut column = [0.0; FRAMES];
        let mut count = 0;
        for (slot, angle) in column.iter_mut().zip(degrees) {
            *slot = angle;
            count += 1;
        }
        assert_eq!(count, self.len, "one angle per frame");
        self.rotate(axis, &column[..count]);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn rotate_avx2(&mut self, axis: Axis, degrees: &[f64]) {
        self.rotate_generic(axis, degrees)
    }

    /// The loops of [`FrameQuaternions::rotate`]: the half-angles' sines and cosines, then the product.
    #[inline(always)]
    fn rotate_generic(&mut self, axis: Axis, degrees: &[f64]) {
        let n = self.len;
        for ((s, c), &d) in self.sin[..n]
            .iter_mut()
            .zip(&mut self.cos[..n])
            .zip(degrees)
        {
            (*s, *c) = half_angle_sin_cos(d);
        }
        for (i, &d) in degrees.iter().enumerate() {
            if d.abs() * 0.5 > REDUCED_LIMIT {
                (self.sin[i], self.cos[i]) = half_angle_sin_cos_libm(d);
            }
        }
        // (w, v)·(c, s·e) = (w·c − s·(v·e), w·s·e + c·v + s·(v × e)), written out per axis; the terms are
        // those of the general product whose other factors are exact zeros.
        let (w, x, y, z) = (
            &mut self.w[..n],
            &mut self.x[..n],
            &mut self.y[..n],
            &mut self.z[..n],
        );
        let (s, c) = (&self.sin[..n], &self.cos[..n]);
        for i in 0..n {
            let (w0, x0, y0, z0, s, c) = (w[i], x[i], y[i], z[i], s[i], c[i]);
            let (w1, x1, y1, z1) = match axis {
                Axis::X => (
                    w0 * c - x0 * s,
                    w0 * s + x0 * c,
                    y0 * c + z0 * s,
                    z0 * c - y0 * s,
                ),
                Axis::Y => (
                    w0 * c - y0 * s,
                    x0 * c - z0 * s,
                    w0 * s + y0 * c,
                    z0 * c + x0 * s,
                ),
                Axis::Z => (
                    w0 * c - z0 * s,
                    x0 * c + y0 * s,
                    y0 * c - x0 * s,
                    w0 * s + z0 * c,
                ),
            };
            (w[i], x[i], y[i], z[i]) = (w1, x1, y1, z1);
        }
    }

    /// Writes frame `f`'s quaternion, scalar last, into `out` (4); returns its `|‖q‖ − 1|`.
    #[inline]
    pub(crate) fn write(&self, f: usize, out: &mut [f64]) -> f64 {
        debug_assert!(f < self.len, "frame {f} of a batch of {}", self.len);
        let q = [self.x[f], self.y[f], self.z[f], self.w[f]];
        out.copy_from_slice(&q);
        let norm = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        (norm - 1.0).abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::euler::reference::{axis_product, uniform};

    /// The low part of π/180 (`π/180 − f64 π/180`).
    const PI_OVER_180_LOW: f64 = 2.948_652_270_870_168_7e-19;

    /// The reference: the half-angle reduced exactly by `%` 360°, turned into radians as a double-double
    /// (`hi + lo`), and `sin(hi + lo) ≈ sin hi + lo·cos hi` (lo ≤ 1e-15) from the library.
    fn reference(degrees: f64) -> (f64, f64) {
        let reduced = (degrees * 0.5) % 360.0;
        let hi = reduced * (std::f64::consts::PI / 180.0);
        let lo = reduced.mul_add(std::f64::consts::PI / 180.0, -hi) + reduced * PI_OVER_180_LOW;
        let (s, c) = hi.sin_cos();
        (s + lo * c, c - lo * s)
    }

    /// The error of `got` in units of `EPSILON · |want|` (so 1.0 is one to two units in the last place).
    fn relative(got: f64, want: f64) -> f64 {
        if want == 0.0 {
            return if got == 0.0 { 0.0 } else { f64::INFINITY };
        }
        (got - want).abs() / (f64::EPSILON * want.abs())
    }

    #[test]
    fn half_angles_are_within_an_ulp_of_the_exact_values() {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let (mut absolute, mut relative_worst) = (0.0f64, 0.0f64);
        for i in 0..400_000 {
            let unit = (next() >> 11) as f64 / (1u64 << 53) as f64;
            let degrees = match i % 4 {
                0 => (unit - 0.5) * 720.0,
                1 => (unit - 0.5) * 1e-3,
                2 => (unit - 0.5) * 2e6,
                // Up to the limit of the exact reduction (half-angles of ±2^44°).
                3 if i % 8 == 3 => (unit - 0.5) * 2.0 * (2.0 * REDUCED_LIMIT),
                _ => 90.0 * ((next() % 17) as f64 - 8.0) + (unit - 0.5) * 1e-9,
            };
            let (s, c) = half_angle_sin_cos(degrees);
            let (rs, rc) = reference(degrees);
            absolute = absolute.max((s - rs).abs().max((c - rc).abs()) / f64::EPSILON);
            relative_worst = relative_worst.max(relative(s, rs)).max(relative(c, rc));
        }
        // A quaternion component within half an EPSILON measured, asserted within one (the formula it
        // replaces, the library's sin_cos of the rounded radians, measured 1.25 here), and a component near
        // zero (an angle near a multiple of 180°) still to a few ulps of its own size (that formula:
        // 4·10⁵ EPSILON·|value|).
        assert!(absolute <= 1.0, "worst absolute error {absolute} EPSILON");
        assert!(
            relative_worst <= 2.0,
            "worst relative error {relative_worst} EPSILON"
        );
    }

    #[test]
    fn exact_angles_and_signs() {
        for (degrees, sin, cos) in [
            (0.0, 0.0, 1.0),
            (180.0, 1.0, 0.0),
            (-180.0, -1.0, 0.0),
            (360.0, 0.0, -1.0),
            (540.0, -1.0, 0.0),
            (720.0, 0.0, 1.0),
            (60.0, 0.5, 0.75f64.sqrt()),
            (-60.0, -0.5, 0.75f64.sqrt()),
        ] {
            let (s, c) = half_angle_sin_cos(degrees);
            assert!(
                (s - sin).abs() <= 1e-16 && (c - cos).abs() <= 2e-16,
                "{degrees}: {s} {c}"
            );
        }
        // Half-angles of 360°·m + 30° just below and just above the limit of the exact reduction (so the
        // two code paths), and one 180× beyond (still exact in doubles): sin 30° = 1/2, cos 30° = √3/2.
        let m = ((REDUCED_LIMIT - 30.0) / 360.0).ceil();
        let angles = [
            2.0 * (360.0 * (m - 1.0) + 30.0),
            2.0 * (360.0 * m + 30.0),
            2.0 * (360.0 * 2f64.powi(43) + 30.0),
        ];
        assert!(angles[0] * 0.5 < REDUCED_LIMIT && angles[1] * 0.5 > REDUCED_LIMIT);
        let mut q = FrameQuaternions::identity(angles.len());
        q.rotate(Axis::Z, &angles);
        for (f, degrees) in angles.iter().enumerate() {
            assert!(
                (q.z[f] - 0.5).abs() <= 2.0 * f64::EPSILON
                    && (q.w[f] - 0.75f64.sqrt()).abs() <= 2.0 * f64::EPSILON,
                "{degrees}: sin {} cos {}",
                q.z[f],
                q.w[f]
            );
        }
    }

    #[test]
    fn angles_beyond_the_exact_reduction_match_the_reference() {
        let mut seed = 0x9e37_79b9_7f4a_7c15u64;
        let angles: Vec<f64> = (0..FRAMES)
            .map(|i| {
                let unit = uniform(&mut seed);
                // Half-angles from below the limit to 8× above it, either sign.
                (unit - 0.5) * 2.0 * 16.0 * REDUCED_LIMIT * if i % 2 == 0 { 1.0 } else { 0.1 }
            })
            .collect();
        assert!(angles.iter().any(|a| a.abs() * 0.5 > REDUCED_LIMIT));
        assert!(angles.iter().any(|a| a.abs() * 0.5 < REDUCED_LIMIT));
        let mut q = FrameQuaternions::identity(FRAMES);
        q.rotate(Axis::X, &angles);
        for (f, &degrees) in angles.iter().enumerate() {
            let (s, c) = reference(degrees);
            assert!(
                (q.x[f] - s).abs() <= 2.0 * f64::EPSILON
                    && (q.w[f] - c).abs() <= 2.0 * f64::EPSILON,
                "{degrees}: ({}, {}) vs ({s}, {c})",
                q.x[f],
                q.w[f]
            );
        }
    }

    #[test]
    fn the_dispatched_and_the_portable_code_give_the_same_bits() {
        #[cfg(target_arch = "x86_64")]
        let has_avx2 = std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        let has_avx2 = false;
        if !has_avx2 {
            eprintln!("no AVX2 here: the dispatched code is the portable one, nothing to compare");
            return;
        }
        // A full batch and a partial one, with tiny angles and one beyond the exact reduction.
        for len in [FRAMES, 37] {
            let degrees: Vec<f64> = (0..len)
                .map(|i| match i {
                    5 => 1e15,
                    _ => (i as f64 * 37.3 - 1100.0) * if i % 3 == 0 { 1e-7 } else { 1.0 },
                })
                .collect();
            let (mut dispatched, mut portable) = (
                FrameQuaternions::identity(len),
                FrameQuaternions::identity(len),
            );
            for axis in [Axis::Y, Axis::X, Axis::Z] {
                dispatched.rotate(axis, &degrees);
                portable.rotate_generic(axis, &degrees);
            }
            for (a, b) in [
                (dispatched.w, portable.w),
                (dispatched.x, portable.x),
                (dispatched.y, portable.y),
                (dispatched.z, portable.z),
            ] {
                assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{len} frames");
            }
        }
    }

    #[test]
    fn products_follow_the_intrinsic_order() {
        // Z then X then Y against glam's product of the axis rotations.
        let axes = [Axis::Z, Axis::X, Axis::Y];
        let angles = [[30.0, -40.0, 50.0], [170.0, -80.0, 5.0], [0.0, 90.0, -90.0]];
        let mut q = FrameQuaternions::identity(3);
        for (k, &axis) in axes.iter().enumerate() {
            q.rotate(axis, &angles.map(|a| a[k]));
        }
        for (f, a) in angles.iter().enumerate() {
            let expected = axis_product(&axes, a.map(f64::to_radians));
            let mut out = [0.0; 4];
            let deviation = q.write(f, &mut out);
            for (got, want) in out.iter().zip(expected.to_array()) {
                assert!(
                    (got - want).abs() < 4e-16,
                    "frame {f}: {out:?} vs {expected:?}"
                );
            }
            assert!(deviation <= 2.0 * f64::EPSILON);
        }
    }
}
