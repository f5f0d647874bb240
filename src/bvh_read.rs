//! Reading the MOTION block of a BVH file: the data lines parsed from the file's bytes
//! (as [`crate::table::parse_number_table_bytes`] does, without building the table) and each joint's channels turned into its local rotation
//! (a unit quaternion, from the rotation channels as intrinsic Euler angles in degrees, in file order) and
//! translation (the position channels, the joint's OFFSET on the axes without one), frames in parallel.
//!
//! The inverse of [`crate::bvh_motion::format_motion_block`]; the hierarchy is parsed by
//! [`crate::bvh_header::parse_header`], and [`read_bvh_bytes`] runs both on a whole file.

use ndarray::{Array2, Array3, ArrayView2};
use rayon::prelude::*;

use crate::bvh_header::{parse_header, BvhHeader};
use crate::bvh_motion::Channel;
use crate::control::try_vec;
use crate::euler::Axis;
use crate::euler_frames::{FrameQuaternions, FRAMES as CHUNK_FRAMES};
use crate::table::{data_lines, parse_line};
use crate::{Result, StylewarpError};

/// A whole BVH file's bytes: its header ([`parse_header`]), the joints' OFFSETs as a `(J, 3)` array and
/// the MOTION block ([`read_motion_block`]).
///
/// # Errors
/// Those of [`parse_header`] and [`read_motion_block`].
///
/// ```
/// let text = b"HIERARCHY\nROOT a\n{\n OFFSET 0 1 2\n CHANNELS 1 Zrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.5\n90\n";
/// let (header, offsets, motion) = stylewarp::bvh_read::read_bvh_bytes(text).unwrap();
/// assert_eq!((header.names[0].as_str(), offsets[[0, 2]]), ("a", 2.0));
/// assert!((motion.quaternions[[0, 0, 2]] - 0.5f64.sqrt()).abs() < 1e-15);
/// ```
pub fn read_bvh_bytes(data: &[u8]) -> Result<(BvhHeader, Array2<f64>, MotionArrays)> {
    let header = parse_header(data)?;
    let offsets = Array2::from_shape_vec(
        (header.offsets.len(), 3),
        header.offsets.iter().flatten().copied().collect(),
    )
    .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?;
    let motion = read_motion_block(
        &data[header.data_start..],
        header.first_data_line,
        header.n_frames,
        &header.channels,
        offsets.view(),
    )?;
    Ok((header, offsets, motion))
}

/// Tables of fewer values (a take of a few hundred frames: well under a millisecond of work) are read on the
/// calling thread: handing them to the thread pool costs more than it saves, and on a busy machine waking a
/// worker can take milliseconds.
const PARALLEL_MIN_VALUES: usize = 1 << 16;

/// The MOTION block of a BVH file as [`read_motion_block`] returns it.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionArrays {
    /// Local rotations `(n_frames, J, 4)`, unit quaternions, scalar last.
    pub quaternions: Array3<f64>,
    /// Local translations `(n_frames, J, 3)`.
    pub positions: Array3<f64>,
    /// The largest `|‖q‖ − 1|` of the quaternions as composed (≤ 1.5 ε on every take tried: a product of
    /// three unit rotations), so that a caller can tell that they need no normalisation.
    pub max_norm_deviation: f64,
}

/// Local rotations `(n_frames, J, 4)` (unit quaternions, scalar last) and translations `(n_frames, J, 3)`
/// of the MOTION data lines `data` (whose first line is line `first_line` of the file) for the joints whose
/// channels (file order) are `channels` and whose OFFSETs are `offsets` `(J, 3)`.
///
/// Each data line holds every joint's channel values in turn. A joint's rotation channels, in file order,
/// are intrinsic Euler angles in degrees (`Zrotation Xrotation Yrotation` is `q_z·q_x·q_y`, scipy's
/// `Rotation.from_euler("ZXY", angles, degrees=True)`); a joint without one keeps the identity. A position
/// channel sets its axis of the translation; the other axes keep the OFFSET.
///
/// # Errors
/// Those of [`crate::table::parse_number_table_bytes`] (naming the line: wrong counts, a value that is not a finite
/// number, a table beyond the limits); [`StylewarpError::ShapeMismatch`] when `offsets` is not `(J, 3)`;
/// [`StylewarpError::InvalidParameter`] for a joint with a repeated channel;
/// [`StylewarpError::OutOfMemory`] when the system refuses the arrays' memory.
///
/// ```
/// use stylewarp::bvh_motion::Channel;
/// use stylewarp::bvh_read::read_motion_block;
/// use stylewarp::euler::Axis;
/// let channels = vec![vec![Channel::Position(Axis::Y), Channel::Rotation(Axis::Z)]];
/// let offsets = ndarray::array![[1.0, 2.0, 3.0]];
/// let motion = read_motion_block(b"5 90\n7 0\n", 9, 2, &channels, offsets.view()).unwrap();
/// let (q, p) = (motion.quaternions, motion.positions);
/// assert!((q[[0, 0, 2]] - 0.5f64.sqrt()).abs() < 1e-15 && q[[1, 0, 3]] == 1.0);
/// assert_eq!(p.slice(ndarray::s![0, 0, ..]).to_vec(), vec![1.0, 5.0, 3.0]);
/// ```
pub fn read_motion_block(
    data: &[u8],
    first_line: usize,
    n_frames: usize,
    channels: &[Vec<Channel>],
    offsets: ArrayView2<f64>,
) -> Result<MotionArrays> {
    let n_joints = channels.len();
    if offsets.dim() != (n_joints, 3) {
        return Err(StylewarpError::ShapeMismatch(format!(
            "offsets must have shape ({n_joints}, 3), one row per joint; got {:?}",
            offsets.shape()
        )));
    }
    let mut plans = Vec::with_capacity(n_joints);
    let mut column = 0;
    for (j, joint) in channels.iter().enumerate() {
        let mut plan = JointPlan {
            rotations: Vec::new(),
            offset: [offsets[[j, 0]], offsets[[j, 1]], offsets[[j, 2]]],
            positions: Vec::new(),
        };
        for (k, &channel) in joint.iter().enumerate() {
            if joint[..k].contains(&channel) {
                return Err(StylewarpError::InvalidParameter {
                    name: "channels",
                    reason: format!("joint {j} repeats the channel {}", channel.name()),
                });
            }
            match channel {
                Channel::Rotation(axis) => plan.rotations.push((axis, column + k)),
                Channel::Position(axis) => plan.positions.push((axis.index(), column + k)),
            }
        }
        column += joint.len();
        plans.push(plan);
    }
    let lines = data_lines(data, first_line, n_frames, column)?;
    let mut quaternions = try_vec(n_frames * n_joints * 4, 0.0, "the rotations")?;
    let mut positions = try_vec(n_frames * n_joints * 3, 0.0, "the translations")?;
    let mut max_norm_deviation = 0.0f64;
    if column == 0 {
        // Without any channel, only `n_frames = 0` is a valid table: a non-blank line holds a value.
        for &(line, content) in &lines {
            parse_line(line, content, &mut [])?;
        }
    } else {
        // Each work item parses its lines into a table of its frames and converts them joint by joint,
        // all its frames at once: the table of the whole block is never built.
        let convert = |((q_chunk, p_chunk), chunk_lines): (OutputChunks, &[(usize, &[u8])])| {
            let n = chunk_lines.len();
            let mut table = vec![0.0; n * column];
            for (row, &(line, content)) in table.chunks_exact_mut(column).zip(chunk_lines) {
                parse_line(line, content, row)?;
            }
            let mut deviation = 0.0f64;
            for (j, plan) in plans.iter().enumerate() {
                let mut rotation = FrameQuaternions::identity(n);
                for &(axis, c) in &plan.rotations {
                    rotation.rotate_column(axis, table.chunks_exact(column).map(|row| row[c]));
                }
                let frames = q_chunk
                    .chunks_exact_mut(n_joints * 4)
                    .zip(p_chunk.chunks_exact_mut(n_joints * 3))
                    .zip(table.chunks_exact(column));
                for (f, ((q_frame, p_frame), row)) in frames.enumerate() {
                    deviation = deviation.max(rotation.write(f, &mut q_frame[j * 4..j * 4 + 4]));
                    let p = &mut p_frame[j * 3..j * 3 + 3];
                    p.copy_from_slice(&plan.offset);
                    for &(axis, c) in &plan.positions {
                        p[axis] = row[c];
                    }
                }
            }
            Ok(deviation)
        };
        let (q_len, p_len) = (CHUNK_FRAMES * n_joints * 4, CHUNK_FRAMES * n_joints * 3);
        let outcomes: Vec<Result<f64>> = if n_frames * column < PARALLEL_MIN_VALUES {
            quaternions
                .chunks_mut(q_len)
                .zip(positions.chunks_mut(p_len))
                .zip(lines.chunks(CHUNK_FRAMES))
                .map(convert)
                .collect()
        } else {
            quaternions
                .par_chunks_mut(q_len)
                .zip(positions.par_chunks_mut(p_len))
                .zip(lines.par_chunks(CHUNK_FRAMES))
                .map(convert)
                .collect()
        };
        for outcome in outcomes {
            max_norm_deviation = max_norm_deviation.max(outcome?);
        }
    }
    let quaternions = Array3::from_shape_vec((n_frames, n_joints, 4), quaternions)
        .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?;
    let positions = Array3::from_shape_vec((n_frames, n_joints, 3), positions)
        .map_err(|e| StylewarpError::ShapeMismatch(e.to_string()))?;
    Ok(MotionArrays {
        quaternions,
        positions,
        max_norm_deviation,
    })
}

/// The rotations and translations of one work item's frames.
type OutputChunks<'a> = (&'a mut [f64], &'a mut [f64]);

/// Where one joint's values sit in a data line.
struct JointPlan {
    /// (axis, table column) of each rotation channel, in file order.
    rotations: Vec<(Axis, usize)>,
    /// The OFFSET, the translation on axes without a position channel.
    offset: [f64; 3],
    /// (axis, table column) of each position channel.
    positions: Vec<(usize, usize)>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::euler::reference::axis_product;
    use ndarray::{array, s};

    #[test]
    fn each_joint_gets_its_channels_in_file_order() {
        use Axis::{X, Y, Z};
        let channels = vec![
            vec![
                Channel::Position(X),
                Channel::Position(Z),
                Channel::Rotation(Y),
                Channel::Rotation(X),
            ],
            vec![],
            vec![
                Channel::Rotation(Z),
                Channel::Position(Y),
                Channel::Rotation(X),
                Channel::Rotation(Y),
            ],
        ];
        let offsets = array![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]];
        let text = b"10 11 30 -40 50 12 60 70\r\n\n-1 -2 0 0 170 -3 -80 5\n";
        let motion = read_motion_block(text, 3, 2, &channels, offsets.view()).unwrap();
        assert!(motion.max_norm_deviation <= 2.0 * f64::EPSILON);
        let (q, p) = (motion.quaternions, motion.positions);
        assert_eq!(
            p.slice(s![.., 0, ..]),
            array![[10.0, 2.0, 11.0], [-1.0, 2.0, -2.0]]
        );
        assert_eq!(
            p.slice(s![.., 1, ..]),
            array![[4.0, 5.0, 6.0], [4.0, 5.0, 6.0]]
        );
        assert_eq!(
            p.slice(s![.., 2, ..]),
            array![[7.0, 12.0, 9.0], [7.0, -3.0, 9.0]]
        );
        assert_eq!(
            q.slice(s![.., 1, ..]),
            array![[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]]
        );
        // Each joint's rotations in its own channel order, against glam's product of the axis rotations.
        assert_rotations(
            q.slice(s![.., 0, ..]),
            &[Y, X],
            &[[30.0, -40.0], [0.0, 0.0]],
        );
        assert_rotations(
            q.slice(s![.., 2, ..]),
            &[Z, X, Y],
            &[[50.0, 60.0, 70.0], [170.0, -80.0, 5.0]],
        );
    }

    /// Asserts that `q` (frames × 4, scalar last) holds the product of the rotations about `axes` by each
    /// frame's `angles` (degrees), as glam composes them.
    fn assert_rotations<const N: usize>(q: ArrayView2<f64>, axes: &[Axis; N], angles: &[[f64; N]]) {
        assert_eq!(q.nrows(), angles.len());
        for (f, frame) in angles.iter().enumerate() {
            let want = axis_product(axes, frame.map(f64::to_radians));
            for (c, want) in want.to_array().iter().enumerate() {
                assert!(
                    (q[[f, c]] - want).abs() <= 1e-14,
                    "frame {f}, component {c}: {} vs {want}",
                    q[[f, c]]
                );
            }
        }
    }

    #[test]
    fn blocks_of_many_frames_convert_every_frame() {
        // Two full work items of frames and a partial one, on a joint with positions before and between
        // its rotations and a joint of three rotations (whose last multiplies a general quaternion).
        use Axis::{X, Y, Z};
        let channels = vec![
            vec![
                Channel::Position(X),
                Channel::Rotation(Z),
                Channel::Position(Y),
                Channel::Rotation(X),
                Channel::Rotation(Y),
            ],
            vec![
                Channel::Rotation(Y),
                Channel::Rotation(X),
                Channel::Rotation(Z),
            ],
        ];
        let offsets = array![[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]];
        let frames = 2 * CHUNK_FRAMES + 23;
        let value = |f: usize, k: usize| ((f * 7 + k * 13) % 97) as f64 * 7.31 - 350.0;
        let text: String = (0..frames)
            .map(|f| {
                let row: Vec<String> = (0..8).map(|k| format!("{}", value(f, k))).collect();
                row.join(" ") + "\n"
            })
            .collect();
        let motion =
            read_motion_block(text.as_bytes(), 1, frames, &channels, offsets.view()).unwrap();
        let root: Vec<[f64; 3]> = (0..frames)
            .map(|f| [value(f, 1), value(f, 3), value(f, 4)])
            .collect();
        let second: Vec<[f64; 3]> = (0..frames)
            .map(|f| [value(f, 5), value(f, 6), value(f, 7)])
            .collect();
        assert_rotations(motion.quaternions.slice(s![.., 0, ..]), &[Z, X, Y], &root);
        assert_rotations(motion.quaternions.slice(s![.., 1, ..]), &[Y, X, Z], &second);
        for f in 0..frames {
            let p = motion.positions.slice(s![f, .., ..]);
            assert_eq!(p.row(0).to_vec(), [value(f, 0), value(f, 2), 0.0]);
            assert_eq!(p.row(1).to_vec(), [1.0, 2.0, 3.0]);
        }
    }

    #[test]
    fn errors_name_the_line_or_the_layout() {
        let one = vec![vec![Channel::Rotation(Axis::X)]];
        let offsets = array![[0.0, 0.0, 0.0]];
        let err = read_motion_block(b"1\n2 3\n", 20, 2, &one, offsets.view()).unwrap_err();
        assert!(err.to_string().contains("line 21"), "{err}");
        let err = read_motion_block(b"1\n", 1, 1, &one, array![[0.0, 0.0]].view()).unwrap_err();
        assert!(matches!(err, StylewarpError::ShapeMismatch(_)), "{err}");
        let twice = vec![vec![Channel::Rotation(Axis::X), Channel::Rotation(Axis::X)]];
        let err = read_motion_block(b"1 2\n", 1, 1, &twice, offsets.view()).unwrap_err();
        assert!(err.to_string().contains("repeats"), "{err}");
        let none: Vec<Vec<Channel>> = vec![vec![]];
        assert!(read_motion_block(b"1\n", 1, 1, &none, offsets.view()).is_err());
        let empty = read_motion_block(b"", 1, 0, &none, offsets.view()).unwrap();
        assert_eq!(empty.quaternions.dim(), (0, 1, 4));
    }
}
