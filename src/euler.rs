//! Intrinsic Euler angles (BVH rotation channels) → unit quaternions, in parallel: the conversion of
//! scipy's `Rotation.from_euler("ZXY", angles, degrees=True)` with upper-case (intrinsic) axes.

use glam::{DQuat, DVec3};
use ndarray::{Array2, ArrayView2, Axis, Zip};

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
    let axes: Vec<DVec3> = order
        .chars()
        .map(|c| match c {
            'X' => Ok(DVec3::X),
            'Y' => Ok(DVec3::Y),
            'Z' => Ok(DVec3::Z),
            _ => Err(StylewarpError::InvalidParameter {
                name: "order",
                reason: format!(
                    "{order:?} must be 1 to 3 of the upper-case (intrinsic) axes X, Y, Z"
                ),
            }),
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
    Zip::from(out.axis_iter_mut(Axis(0)))
        .and(angles_deg.axis_iter(Axis(0)))
        .par_for_each(|mut q_out, a| {
            let q = axes
                .iter()
                .zip(a.iter())
                .fold(DQuat::IDENTITY, |q, (axis, deg)| {
                    q * DQuat::from_axis_angle(*axis, deg.to_radians())
                });
            q_out.assign(&ndarray::aview1(&q.to_array()));
        });
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
