//! Intrinsic Euler angles (BVH rotation channels) → unit quaternions, in parallel: the conversion of
//! scipy's `Rotation.from_euler("ZXY", angles, degrees=True)` with upper-case (intrinsic) axes.

use ndarray::{Array1, Array2, ArrayView2, Axis as NdAxis, Zip};
use rayon::prelude::*;

use crate::euler_frames::{FrameQuaternions, FRAMES};
use crate::linearize::UNIT_NORM_TOLERANCE;
use crate::{Result, StylewarpError};

/// Quaternions `(m, 4)`, scalar last, of intrinsic rotations about the axes of `order` (1 to 3 of the
/// letters X, Y, Z, e.g. `"ZXY"`) by `angles_deg` `(m, order.len())` degrees: `q = q₁(a₁)·q₂(a₂)·q₃(a₃)`.
///
/// # Errors
/// An order that is not 1–3 of X, Y, Z, a column count that differs from its length, or non-finite angles.
///
/// ```
/// let q = stylewarp::euler::intrinsic_euler_to_quaternions(ndarray::array![[90.0]].view(), "Z").unwrap();
/// assert!((q[[0, 2]] - 0.5f64.sqrt()).abs() < 1e-15);
/// ```
pub fn intrinsic_euler_to_quaternions(
    angles_deg: ArrayView2<f64>,
    order: &str,
) -> Result<Array2<f64>> {
    let axes: Vec<Axis> = order
        .chars()
        .map(|c| {
            Axis::from_letter(c).ok_or_else(|| StylewarpError::InvalidParameter {
                name: "order",
                reason: format!(
                    "{order:?} must be 1 to 3 of the upper-case (intrinsic) axes X, Y, Z"
                ),
            })
        })
        .collect::<Result<_>>()?;
    if axes.is_empty() || axes.len() > 3 {
        return Err(StylewarpError::InvalidParameter {
            name: "order",
            reason: format!(
                "{order:?} has {} axes; give 1 to 3 of X, Y, Z (e.g. \"ZXY\")",
                axes.len()
            ),
        });
    }
    if angles_deg.ncols() != axes.len() {
        return Err(StylewarpError::ShapeMismatch(format!(
            "order {order:?} needs {} angle columns, one per axis; got {}",
            axes.len(),
            angles_deg.ncols()
        )));
    }
    if let Some(((row, col), _)) = angles_deg.indexed_iter().find(|(_, a)| !a.is_finite()) {
        return Err(StylewarpError::NonFinite {
            what: "angles",
            row,
            col,
        });
    }
    let mut out = Array2::<f64>::zeros((angles_deg.nrows(), 4));
    let flat = out.as_slice_mut().expect("a new array is contiguous");
    flat.par_chunks_mut(FRAMES * 4)
        .enumerate()
        .for_each(|(chunk, q_out)| {
            let (start, n) = (chunk * FRAMES, q_out.len() / 4);
            let a = angles_deg.slice(ndarray::s![start..start + n, ..]);
            let mut q = FrameQuaternions::identity(n);
            for (k, &axis) in axes.iter().enumerate() {
                q.rotate_column(axis, a.column(k).iter().copied());
            }
            for (f, quaternion) in q_out.chunks_exact_mut(4).enumerate() {
                q.write(f, quaternion);
            }
        });
    Ok(out)
}

/// An axis of a joint's local frame, as BVH channel names spell it (`Xrotation`, `Yposition`, …).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    /// The x axis (quaternion component 0).
    X,
    /// The y axis (quaternion component 1).
    Y,
    /// The z axis (quaternion component 2).
    Z,
}

impl Axis {
    /// 0, 1 or 2: the axis' component in a vector and in a quaternion's vector part.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// The upper-case letter of the axis.
    pub fn letter(self) -> char {
        ['X', 'Y', 'Z'][self.index()]
    }

    /// The axis of an upper-case letter X, Y or Z.
    pub fn from_letter(letter: char) -> Option<Axis> {
        match letter {
            'X' => Some(Axis::X),
            'Y' => Some(Axis::Y),
            'Z' => Some(Axis::Z),
            _ => None,
        }
    }
}

/// An intrinsic rotation order of 0 to 3 **distinct** axes: the rotation channels of one BVH joint, e.g.
/// `ZXY` for `Zrotation Xrotation Yrotation`, `XZ` for a two-channel joint, `` for none.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct EulerOrder {
    axes: [Axis; 3],
    len: usize,
}

/// The intrinsic Euler angles nearest to a rotation for one [`EulerOrder`]
/// (see [`EulerOrder::nearest_angles`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EulerFit {
    /// The angles in radians, one per axis of the order (entries past the order's length are 0); each in
    /// (-π, π], and the middle angle of a three-axis order in [-π/2, π/2].
    pub angles: [f64; 3],
    /// The geodesic angle in radians between the rotation and the one the angles describe: 0 (to rounding)
    /// when the order can represent the rotation, which a three-axis order always can.
    pub residual: f64,
}

impl EulerOrder {
    /// The order of `axes` (0 to 3 distinct axes, first applied first: `q = q₁(a₁)·q₂(a₂)·q₃(a₃)`).
    ///
    /// # Errors
    /// [`StylewarpError::InvalidParameter`] for more than 3 axes or a repeated axis (proper Euler orders
    /// such as ZXZ are not BVH channel layouts).
    pub fn new(axes: &[Axis]) -> Result<Self> {
        let spelled: String = axes.iter().map(|a| a.letter()).collect();
        if axes.len() > 3 {
            return Err(StylewarpError::InvalidParameter {
                name: "order",
                reason: format!(
                    "{spelled:?} has {} axes; give 0 to 3 distinct axes",
                    axes.len()
                ),
            });
        }
        for (k, a) in axes.iter().enumerate() {
            if axes[..k].contains(a) {
                return Err(StylewarpError::InvalidParameter {
                    name: "order",
                    reason: format!(
                        "{spelled:?} repeats the axis {}; rotation channels name distinct axes",
                        a.letter()
                    ),
                });
            }
        }
        let mut all = [Axis::X; 3];
        all[..axes.len()].copy_from_slice(axes);
        Ok(EulerOrder {
            axes: all,
            len: axes.len(),
        })
    }

    /// Parses an order of 0 to 3 distinct upper-case letters X, Y, Z (e.g. `"ZXY"`, `"XZ"`, `""`).
    ///
    /// # Errors
    /// [`StylewarpError::InvalidParameter`] for another letter, a repeated axis or more than 3 axes.
    ///
    /// ```
    /// use stylewarp::euler::EulerOrder;
    /// assert_eq!(EulerOrder::parse("ZXY").unwrap().len(), 3);
    /// assert!(EulerOrder::parse("ZXZ").is_err());
    /// ```
    pub fn parse(order: &str) -> Result<Self> {
        let axes = order
            .chars()
            .map(|c| {
                Axis::from_letter(c).ok_or_else(|| StylewarpError::InvalidParameter {
                    name: "order",
                    reason: format!(
                        "{order:?} must be 0 to 3 of the upper-case (intrinsic) axes X, Y, Z"
                    ),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        Self::new(&axes)
    }

    /// The axes, first applied first.
    pub fn axes(&self) -> &[Axis] {
        &self.axes[..self.len]
    }

    /// The number of axes (0 to 3).
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the order has no axes (a joint without rotation channels).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The intrinsic angles of this order whose rotation is nearest (in geodesic angle) to the rotation of
    /// the quaternion `q = [x, y, z, w]` (either sign; the result does not depend on its norm as long as
    /// that is within 1e-150..1e150, so unit quaternions to any realistic rounding), and that distance.
    ///
    /// Three axes `(i, j, k)` always represent `q` exactly; the angles are the usual Tait–Bryan ones (the
    /// middle angle in [-90°, 90°]; at gimbal lock any split of the free angle that gives the same
    /// rotation). Two axes `(a, b)`: the rotations `q_a(α)·q_b(β)` are, in the basis `(1, e_a, e_b, e_c)`,
    /// the outer products `u vᵀ` of `u = (cos α/2, sin α/2)` and `v = (cos β/2, sin β/2)` arranged as
    /// `M = [[w, q_b], [q_a, ε q_c]]` (ε = +1 when `a b c` is cyclic). The nearest one is given by the top
    /// singular pair of `M`, in closed form (`α = atan2(G, F) + atan2(H, E)`,
    /// `β = atan2(G, F) − atan2(H, E)` with `E, F = (m₀₀ ± m₁₁)/2`, `G, H = (m₀₁ ± m₁₀)/2` up to sign), and
    /// the residual is `2·atan2(σ₂, σ₁)`: exactly 0 on the two-axis manifold, with both angles anywhere in
    /// (-180°, 180°]. One axis: `α = 2·atan2(q_a, w)`; none: the residual is the rotation's own angle.
    ///
    /// A quaternion with a NaN or infinite component has no nearest angles: the angles and the residual are
    /// NaN, so that every tolerance check (`residual <= tol`) refuses it.
    ///
    /// ```
    /// use stylewarp::euler::EulerOrder;
    /// let order = EulerOrder::parse("XZ").unwrap();
    /// // 120° about Z: representable by X Z with the second angle beyond ±90°.
    /// let h = 60f64.to_radians();
    /// let fit = order.nearest_angles([0.0, 0.0, h.sin(), h.cos()]);
    /// assert!(fit.angles[0].abs() < 1e-15 && (fit.angles[1].to_degrees() - 120.0).abs() < 1e-12);
    /// assert!(fit.residual < 1e-15);
    /// ```
    pub fn nearest_angles(&self, q: [f64; 4]) -> EulerFit {
        if !q.iter().all(|c| c.is_finite()) {
            return EulerFit {
                angles: [f64::NAN; 3],
                residual: f64::NAN,
            };
        }
        let w = q[3];
        let comp = |a: Axis| q[a.index()];
        match self.len {
            0 => EulerFit {
                angles: [0.0; 3],
                residual: 2.0 * norm3(q[0], q[1], q[2]).atan2(w.abs()),
            },
            1 => {
                let a = self.axes[0];
                let (b, c) = others(a);
                EulerFit {
                    angles: [wrap(2.0 * comp(a).atan2(w)), 0.0, 0.0],
                    residual: 2.0 * norm2(comp(b), comp(c)).atan2(norm2(w, comp(a))),
                }
            }
            2 => {
                let (a, b) = (self.axes[0], self.axes[1]);
                let c = third(a, b);
                let eps = parity(a, b, c);
                let (m00, m01, m10, m11) = (w, comp(b), comp(a), eps * comp(c));
                let (e, f) = ((m00 + m11) * 0.5, (m00 - m11) * 0.5);
                let (g, h) = ((m01 + m10) * 0.5, (m10 - m01) * 0.5);
                let sum = g.atan2(f); // (α + β) / 2
                let diff = h.atan2(e); // (α − β) / 2
                let sigma1 = norm2(e, h) + norm2(f, g);
                let sigma2 = if sigma1 > 0.0 {
                    (m00 * m11 - m01 * m10).abs() / sigma1
                } else {
                    0.0
                };
                EulerFit {
                    angles: [wrap(sum + diff), wrap(sum - diff), 0.0],
                    residual: 2.0 * sigma2.atan2(sigma1),
                }
            }
            _ => {
                let (i, j, k) = (self.axes[0], self.axes[1], self.axes[2]);
                let eps = parity(i, j, k);
                let (x, y, z) = (comp(i), comp(j), eps * comp(k));
                // q = ±(cB+sB)(cos θ₊ + …) with θ₊ = A + C', θ₋ = A − C', C' = ε C, B ∈ [-π/4, π/4].
                let (p1, p0) = (x + z, w + y);
                let (m1, m0) = (x - z, w - y);
                let plus = p1.atan2(p0);
                let minus = m1.atan2(m0);
                let half_beta = norm2(p1, p0).atan2(norm2(m1, m0)) - std::f64::consts::FRAC_PI_4;
                EulerFit {
                    angles: [
                        wrap(plus + minus),
                        2.0 * half_beta,
                        wrap(eps * (plus - minus)),
                    ],
                    residual: 0.0,
                }
            }
        }
    }
}

/// `√(x² + y²)` (plain, not `hypot`: quaternion components are far from the float limits, and this is
/// several times faster).
#[inline]
fn norm2(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// `√(x² + y² + z²)`.
#[inline]
fn norm3(x: f64, y: f64, z: f64) -> f64 {
    (x * x + y * y + z * z).sqrt()
}

/// An angle in (-2π, 2π] wrapped into (-π, π].
fn wrap(angle: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if angle > PI {
        angle - TAU
    } else if angle <= -PI {
        angle + TAU
    } else {
        angle
    }
}

/// The two axes other than `a`, in cyclic order after it.
fn others(a: Axis) -> (Axis, Axis) {
    match a {
        Axis::X => (Axis::Y, Axis::Z),
        Axis::Y => (Axis::Z, Axis::X),
        Axis::Z => (Axis::X, Axis::Y),
    }
}

/// The axis that is neither `a` nor `b` (distinct).
fn third(a: Axis, b: Axis) -> Axis {
    match 3 - a.index() - b.index() {
        0 => Axis::X,
        1 => Axis::Y,
        _ => Axis::Z,
    }
}

/// +1 if the distinct axes `a b c` are a cyclic (even) permutation of X Y Z, else -1.
fn parity(a: Axis, b: Axis, _c: Axis) -> f64 {
    if (a.index() + 1) % 3 == b.index() {
        1.0
    } else {
        -1.0
    }
}

/// Nearest intrinsic Euler angles in degrees `(m, order.len())` of unit quaternions `(m, 4)` (scalar last,
/// norm within [`UNIT_NORM_TOLERANCE`] of 1), and per quaternion the residual in degrees `(m,)`: the geodesic angle between the
/// quaternion's rotation and the angles' (0 whenever the order can represent it; see
/// [`EulerOrder::nearest_angles`]). `order` is 0 to 3 distinct upper-case axes, e.g. `"ZXY"` (the inverse of
/// [`intrinsic_euler_to_quaternions`] and of scipy's `Rotation.as_euler("ZXY", degrees=True)` away from
/// gimbal lock). Runs in parallel.
///
/// # Errors
/// A bad order, a column count other than 4, or a quaternion that is not finite or not of unit norm
/// ([`StylewarpError::InvalidQuaternion`] naming its row).
///
/// ```
/// let q = ndarray::array![[0.0, 0.0, 0.5f64.sqrt(), 0.5f64.sqrt()]];
/// let (angles, residual) = stylewarp::euler::quaternions_to_intrinsic_euler(q.view(), "ZX").unwrap();
/// assert!((angles[[0, 0]] - 90.0).abs() < 1e-12 && residual[0] < 1e-12);
/// ```
pub fn quaternions_to_intrinsic_euler(
    quaternions: ArrayView2<f64>,
    order: &str,
) -> Result<(Array2<f64>, Array1<f64>)> {
    let order = EulerOrder::parse(order)?;
    if quaternions.ncols() != 4 {
        return Err(StylewarpError::ShapeMismatch(format!(
            "quaternions must have 4 columns (x, y, z, w); got {}",
            quaternions.ncols()
        )));
    }
    if let Some((row, q)) = quaternions
        .axis_iter(NdAxis(0))
        .enumerate()
        .find(|(_, q)| !usable_quaternion(&[q[0], q[1], q[2], q[3]]))
    {
        return Err(StylewarpError::InvalidQuaternion {
            what: "quaternions",
            frame: row,
            joint: 0,
            problem: non_unit_problem(&[q[0], q[1], q[2], q[3]]),
        });
    }
    let m = quaternions.nrows();
    let mut angles = Array2::<f64>::zeros((m, order.len()));
    let mut residual = Array1::<f64>::zeros(m);
    Zip::from(angles.axis_iter_mut(NdAxis(0)))
        .and(&mut residual)
        .and(quaternions.axis_iter(NdAxis(0)))
        .par_for_each(|mut out, res, q| {
            let fit = order.nearest_angles([q[0], q[1], q[2], q[3]]);
            for (o, a) in out.iter_mut().zip(fit.angles) {
                *o = a.to_degrees();
            }
            *res = fit.residual.to_degrees();
        });
    Ok((angles, residual))
}

/// Whether a quaternion is finite and of unit norm within [`UNIT_NORM_TOLERANCE`] (NaN fails).
#[inline]
pub(crate) fn usable_quaternion(q: &[f64; 4]) -> bool {
    let norm_sq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3];
    (norm_sq.sqrt() - 1.0).abs() <= UNIT_NORM_TOLERANCE
}

/// Why [`usable_quaternion`] refuses `q`, for error messages.
pub(crate) fn non_unit_problem(q: &[f64; 4]) -> String {
    if q.iter().any(|c| !c.is_finite()) {
        format!("contains NaN or inf ({q:?})")
    } else {
        let norm = norm3(q[0], q[1], q[2]).hypot(q[3]);
        format!("has norm {norm:.6} ({q:?}); allowed 1 ± {UNIT_NORM_TOLERANCE:e}")
    }
}

/// The tests' independent reference for the conversion of rotation channels, shared by the modules that
/// convert them (this one, the frame batches and the BVH reader).
#[cfg(test)]
pub(crate) mod reference {
    use super::Axis;
    use glam::{DQuat, DVec3};

    /// glam's product `q(a₁)·q(a₂)·…` of the rotations about `axes` by `radians` (one per axis).
    pub(crate) fn axis_product(axes: &[Axis], radians: impl IntoIterator<Item = f64>) -> DQuat {
        axes.iter()
            .zip(radians)
            .fold(DQuat::IDENTITY, |q, (axis, a)| {
                let v = [DVec3::X, DVec3::Y, DVec3::Z][axis.index()];
                q * DQuat::from_axis_angle(v, a)
            })
    }

    /// A deterministic pseudo-random sequence in [0, 1) (no dev-dependency needed).
    pub(crate) fn uniform(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::reference::{axis_product, uniform};
    use super::*;
    use glam::{DQuat, DVec3};

    /// Geodesic angle (radians) between the rotations of two quaternions, sign-blind.
    fn rotation_distance(a: DQuat, b: DQuat) -> f64 {
        let (a, b) = (a.normalize(), b.normalize());
        // A quarter of the angle is atan2(|a − b|, |a + b|) for the nearer sign: accurate near 0.
        let (d, s) = ((a - b).length(), (a + b).length());
        4.0 * d.min(s).atan2(d.max(s))
    }

    fn compose(order: &EulerOrder, angles: [f64; 3]) -> DQuat {
        axis_product(order.axes(), angles)
    }

    const ORDERS: [&str; 16] = [
        "", "X", "Y", "Z", "XY", "XZ", "YX", "YZ", "ZX", "ZY", "XYZ", "XZY", "YXZ", "YZX", "ZXY",
        "ZYX",
    ];

    #[test]
    fn angles_of_representable_rotations_rebuild_them() {
        let mut seed = 7;
        for name in ORDERS {
            let order = EulerOrder::parse(name).unwrap();
            for _ in 0..2000 {
                let mut angles = [0.0; 3];
                for (k, a) in angles.iter_mut().take(order.len()).enumerate() {
                    // Up to ±180° everywhere, including the second of two axes beyond ±90°.
                    let span = if order.len() == 3 && k == 1 { 0.5 } else { 1.0 };
                    *a = (uniform(&mut seed) * 2.0 - 1.0) * std::f64::consts::PI * span;
                }
                let q = compose(&order, angles);
                let sign = if uniform(&mut seed) < 0.5 { -1.0 } else { 1.0 };
                let fit = order.nearest_angles((q * sign).to_array());
                assert!(fit.residual < 1e-14, "{name} {angles:?}: {}", fit.residual);
                let back = compose(&order, fit.angles);
                assert!(
                    rotation_distance(back, q) < 1e-14,
                    "{name} {angles:?} -> {:?}",
                    fit.angles
                );
                if order.len() < 3 {
                    // Unique within (-π, π] away from the boundary.
                    for (got, want) in fit.angles.iter().zip(angles).take(order.len()) {
                        if want.abs() < 3.1 {
                            assert!((got - want).abs() < 1e-12, "{name}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_residual_is_the_distance_to_the_nearest_representable_rotation() {
        let mut seed = 11;
        for name in ["", "Y", "XZ", "ZY", "YX"] {
            let order = EulerOrder::parse(name).unwrap();
            for _ in 0..300 {
                let v = DVec3::new(
                    uniform(&mut seed) - 0.5,
                    uniform(&mut seed) - 0.5,
                    uniform(&mut seed) - 0.5,
                );
                let q = DQuat::from_scaled_axis(v * 4.0);
                let fit = order.nearest_angles(q.to_array());
                let fitted = compose(&order, fit.angles);
                assert!(
                    (rotation_distance(fitted, q) - fit.residual).abs() < 1e-12,
                    "{name}: {} vs {}",
                    rotation_distance(fitted, q),
                    fit.residual
                );
                // No rotation of the order on a grid comes closer than the fit.
                let steps = 72;
                let grid: Vec<f64> = (0..steps)
                    .map(|s| {
                        -std::f64::consts::PI + std::f64::consts::TAU * s as f64 / steps as f64
                    })
                    .collect();
                let mut best = f64::INFINITY;
                match order.len() {
                    0 => best = rotation_distance(DQuat::IDENTITY, q),
                    1 => {
                        for &a in &grid {
                            best = best.min(rotation_distance(compose(&order, [a, 0.0, 0.0]), q));
                        }
                    }
                    _ => {
                        for &a in &grid {
                            for &b in &grid {
                                best = best.min(rotation_distance(compose(&order, [a, b, 0.0]), q));
                            }
                        }
                    }
                }
                assert!(
                    fit.residual <= best + 1e-12,
                    "{name}: {} > {best}",
                    fit.residual
                );
            }
        }
    }

    #[test]
    fn three_axes_match_known_angles_and_gimbal_lock_keeps_the_rotation() {
        let order = EulerOrder::parse("ZXY").unwrap();
        let angles = [0.3, -1.2, 2.9];
        let fit = order.nearest_angles(compose(&order, angles).to_array());
        for (got, want) in fit.angles.iter().zip(angles) {
            assert!((got - want).abs() < 1e-13);
        }
        for beta in [std::f64::consts::FRAC_PI_2, -std::f64::consts::FRAC_PI_2] {
            for tiny in [0.0, 1e-9, -1e-12] {
                let q = compose(&order, [0.7, beta + tiny, -0.4]);
                let back = compose(&order, order.nearest_angles(q.to_array()).angles);
                assert!(rotation_distance(back, q) < 1e-14);
            }
        }
    }

    #[test]
    fn array_conversion_is_the_product_of_the_axis_rotations_in_every_order() {
        // Two full batches of frames and a partial one, angles up to ±720° (a few up to ±10⁵°), against
        // glam's product of the axis rotations (every axis follows every other in some order, so each
        // cross term of the product is exercised).
        let mut seed = 11;
        for name in ORDERS.iter().filter(|name| !name.is_empty()) {
            let order = EulerOrder::parse(name).unwrap();
            let frames = 2 * FRAMES + 22;
            let angles = Array2::from_shape_fn((frames, order.len()), |(f, _)| {
                let span = if f % 10 == 0 { 1e5 } else { 720.0 };
                (uniform(&mut seed) * 2.0 - 1.0) * span
            });
            let q = intrinsic_euler_to_quaternions(angles.view(), name).unwrap();
            for f in 0..frames {
                let mut radians = [0.0; 3];
                for (k, r) in radians.iter_mut().take(order.len()).enumerate() {
                    *r = angles[[f, k]].to_radians();
                }
                let want = compose(&order, radians).to_array();
                for (c, want) in want.iter().enumerate() {
                    let got = q[[f, c]];
                    // glam's sin_cos of the radians is off by up to ~1e-16 per 720°, ~1e-12 at 10⁵°.
                    let tolerance = if f % 10 == 0 { 1e-11 } else { 1e-14 };
                    assert!(
                        (got - want).abs() <= tolerance,
                        "{name}, frame {f}, component {c}: {got} vs {want}"
                    );
                }
            }
        }
    }

    #[test]
    fn array_conversion_checks_its_input() {
        let q = ndarray::array![[0.0, 0.0, 0.0, 1.0], [f64::NAN, 0.0, 0.0, 1.0]];
        let err = quaternions_to_intrinsic_euler(q.view(), "XYZ").unwrap_err();
        assert!(err.to_string().contains("frame 1"), "{err}");
        let zero = ndarray::array![[0.0, 0.0, 0.0, 0.0]];
        assert!(quaternions_to_intrinsic_euler(zero.view(), "X").is_err());
        let wide = ndarray::Array2::<f64>::zeros((1, 3));
        assert!(quaternions_to_intrinsic_euler(wide.view(), "X").is_err());
        for (order, needle) in [("XX", "repeats"), ("XYZX", "4 axes"), ("xy", "upper-case")] {
            let one = ndarray::array![[0.0, 0.0, 0.0, 1.0]];
            let err = quaternions_to_intrinsic_euler(one.view(), order).unwrap_err();
            assert!(err.to_string().contains(needle), "{order}: {err}");
        }
        let double = ndarray::array![[0.0, 0.0, 0.0, 2.0]];
        let err = quaternions_to_intrinsic_euler(double.view(), "").unwrap_err();
        assert!(err.to_string().contains("norm 2"), "{err}");
        let flipped = ndarray::array![[0.0, 0.0, 0.0, -1.0]];
        let (angles, residual) = quaternions_to_intrinsic_euler(flipped.view(), "").unwrap();
        assert_eq!((angles.dim(), residual[0]), ((1, 0), 0.0));
    }

    #[test]
    fn each_bad_order_or_shape_names_its_problem() {
        let angles = ndarray::Array2::<f64>::zeros((2, 3));
        for (order, needle) in [
            ("", "has 0 axes"),
            ("ZXYZ", "has 4 axes"),
            ("zxy", "upper-case"),
            ("ZX", "needs 2 angle columns"),
        ] {
            let err = intrinsic_euler_to_quaternions(angles.view(), order).unwrap_err();
            assert!(err.to_string().contains(needle), "{order:?}: {err}");
        }
    }

    #[test]
    fn a_non_finite_quaternion_has_a_nan_residual() {
        for order in ["", "X", "ZX", "ZXY"] {
            let order = EulerOrder::parse(order).unwrap();
            for bad in [[f64::NAN; 4], [0.0, 0.0, f64::INFINITY, 1.0]] {
                let fit = order.nearest_angles(bad);
                assert!(fit.residual.is_nan(), "{fit:?}");
            }
        }
    }
}
