//! Bindings of the BVH reader (the header: [`crate::bvh_header`]; its MOTION block:
//! [`crate::bvh_read::read_motion_block`]; both in one call) and writer:
//! [`crate::bvh_motion::format_motion_block`] and [`crate::euler::quaternions_to_intrinsic_euler`].

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray2, PyReadonlyArray3};
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use super::errors::to_py;
use crate::bvh_motion::{self, Channel, JointLayout, WriteOptions};
use crate::{bvh_header, bvh_read, euler, StylewarpError};

/// Parses BVH channel names (case-insensitively) into channels; InvalidParameter names an unknown one.
fn parse_channels(name: &str, names_of: &[String]) -> crate::Result<Vec<Channel>> {
    names_of
        .iter()
        .map(|c| {
            Channel::parse(c).ok_or_else(|| StylewarpError::InvalidParameter {
                name: "channels",
                reason: format!("joint {name:?}: unknown channel name {c:?}"),
            })
        })
        .collect()
}

/// A whole BVH file as returned to Python: joint names, parents (J,), offsets (J, 3), channel names per
/// joint, End Sites (parent, (3,) offset), frame time, quaternions (n, J, 4), translations (n, J, 3), the
/// quaternions' largest |norm − 1|, and the byte offset and line number of the first MOTION data line.
type WholeFile<'py> = (
    Vec<String>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray2<f64>>,
    Vec<Vec<&'static str>>,
    Vec<(usize, Bound<'py, PyArray1<f64>>)>,
    f64,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    f64,
    (usize, usize),
);

/// `read_bvh_bytes(data)`: the header ([`crate::bvh_header::parse_header`]) and the MOTION block of a BVH
/// file's bytes in one call, the GIL released. A malformed file raises `MalformedFileError` naming the line
/// and the problem.
#[pyfunction]
fn read_bvh_bytes<'py>(py: Python<'py>, data: &[u8]) -> PyResult<WholeFile<'py>> {
    let (header, offsets, motion) = py
        .detach(|| bvh_read::read_bvh_bytes(data))
        .map_err(to_py)?;
    let channels = header
        .channels
        .iter()
        .map(|joint| joint.iter().map(|c| c.name()).collect())
        .collect();
    let end_sites = header
        .end_sites
        .iter()
        .map(|&(parent, offset)| (parent, offset.to_vec().into_pyarray(py)))
        .collect();
    Ok((
        header.names,
        header.parents.into_pyarray(py),
        offsets.into_pyarray(py),
        channels,
        end_sites,
        header.frame_time,
        motion.quaternions.into_pyarray(py),
        motion.positions.into_pyarray(py),
        motion.max_norm_deviation,
        (header.data_start, header.first_data_line),
    ))
}

/// The MOTION data lines of a BVH file as bytes, and the largest rotation dropped to write them (degrees).
///
/// `quaternions` (n, J, 4) scalar last, `positions` (n, J, 3) and `offsets` (J, 3) are indexed by joint;
/// `names` and `channels` (BVH channel names, file order) too. `joint_order` lists the joint indices in the
/// file's (depth-first) order. Rotations a joint's rotation channels cannot represent are replaced by the
/// nearest representable one if within `rotation_tolerance` degrees; translation components without a
/// channel must equal the offset within `position_tolerance` × max(1, |offset|). Numbers are printed
/// shortest-round-trip. The GIL is released; errors are InvalidInputError naming the joint and frame.
#[pyfunction]
#[allow(clippy::too_many_arguments)]
#[pyo3(signature = (quaternions, positions, offsets, joint_order, names, channels, rotation_tolerance, position_tolerance))]
fn format_motion_block<'py>(
    py: Python<'py>,
    quaternions: PyReadonlyArray3<'py, f64>,
    positions: PyReadonlyArray3<'py, f64>,
    offsets: PyReadonlyArray2<'py, f64>,
    joint_order: Vec<usize>,
    names: Vec<String>,
    channels: Vec<Vec<String>>,
    rotation_tolerance: f64,
    position_tolerance: f64,
) -> PyResult<(Bound<'py, PyBytes>, f64)> {
    if names.len() != channels.len() {
        return Err(to_py(StylewarpError::ShapeMismatch(format!(
            "{} joint names but {} channel lists",
            names.len(),
            channels.len()
        ))));
    }
    let joints = joint_order
        .iter()
        .map(|&index| {
            let (name, names_of) = names.get(index).zip(channels.get(index)).ok_or_else(|| {
                StylewarpError::ShapeMismatch(format!(
                    "joint_order holds {index} but there are {} joints",
                    names.len()
                ))
            })?;
            let parsed = parse_channels(name, names_of)?;
            Ok(JointLayout {
                index,
                name: name.clone(),
                channels: parsed,
            })
        })
        .collect::<crate::Result<Vec<_>>>()
        .map_err(to_py)?;
    let options = WriteOptions {
        rotation_tolerance_deg: rotation_tolerance,
        position_tolerance,
    };
    let (q, p, o) = (
        quaternions.as_array(),
        positions.as_array(),
        offsets.as_array(),
    );
    let block = py
        .detach(|| bvh_motion::format_motion_block(q, p, o, &joints, &options))
        .map_err(to_py)?;
    let bytes = PyBytes::new_with(py, block.len(), |buffer| {
        let mut at = 0;
        for chunk in block.chunks() {
            buffer[at..at + chunk.len()].copy_from_slice(chunk);
            at += chunk.len();
        }
        Ok(())
    })?;
    Ok((bytes, block.max_rotation_residual_deg))
}

/// The MOTION data lines of `data[start:]` (line `first_line` of the file on; `n_rows` × `n_cols` numbers)
/// printed again as the writer prints numbers (see `bvh_motion::reformat_number_table`). The GIL is
/// released.
#[pyfunction]
fn reformat_number_table<'py>(
    py: Python<'py>,
    data: &[u8],
    start: usize,
    first_line: usize,
    n_rows: usize,
    n_cols: usize,
) -> PyResult<Bound<'py, PyBytes>> {
    let Some(block) = data.get(start..) else {
        return Err(to_py(StylewarpError::InvalidParameter {
            name: "start",
            reason: format!("{start} is beyond the {} bytes of the data", data.len()),
        }));
    };
    let text = py
        .detach(|| bvh_motion::reformat_number_table(block, first_line, n_rows, n_cols))
        .map_err(to_py)?;
    Ok(PyBytes::new(py, &text))
}

/// Angles (m, k) and residuals (m,), as returned to Python.
type EulerArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// Nearest intrinsic Euler angles in degrees (m, len(order)) of quaternions (m, 4) (scalar last) and the
/// residual per quaternion in degrees (m,): 0 when the order (0 to 3 distinct upper-case axes, e.g. "ZXY"
/// or "XZ") can represent the rotation. The inverse of `intrinsic_euler_to_quaternions`. The GIL is released.
#[pyfunction]
fn quaternions_to_intrinsic_euler<'py>(
    py: Python<'py>,
    quaternions: PyReadonlyArray2<'py, f64>,
    order: &str,
) -> PyResult<EulerArrays<'py>> {
    let q = quaternions.as_array();
    let (angles, residual) = py
        .detach(|| euler::quaternions_to_intrinsic_euler(q, order))
        .map_err(to_py)?;
    Ok((angles.into_pyarray(py), residual.into_pyarray(py)))
}

/// Adds the functions and the writer's default tolerances to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add(
        "DEFAULT_ROTATION_TOLERANCE_DEG",
        bvh_motion::DEFAULT_ROTATION_TOLERANCE_DEG,
    )?;
    m.add(
        "DEFAULT_POSITION_TOLERANCE",
        bvh_motion::DEFAULT_POSITION_TOLERANCE,
    )?;
    m.add("BVH_MAX_FRAMES", bvh_header::MAX_FRAMES)?;
    m.add("BVH_MAX_JOINT_FRAMES", bvh_header::MAX_JOINT_FRAMES)?;
    m.add("BVH_FRAME_TIME_RANGE", bvh_header::FRAME_TIME_RANGE)?;
    m.add_function(wrap_pyfunction!(read_bvh_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(format_motion_block, m)?)?;
    m.add_function(wrap_pyfunction!(reformat_number_table, m)?)?;
    m.add_function(wrap_pyfunction!(quaternions_to_intrinsic_euler, m)?)
}
