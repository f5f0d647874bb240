//! Writing the MOTION block of a BVH file: per frame, each joint's channel values in the file's channel
//! order: rotations as intrinsic Euler angles in degrees ([`crate::euler::EulerOrder`]), translations as
//! they are. Numbers are printed in the shortest form that parses back to the same `f64` (so values near
//! `f64::MAX` survive and re-read), frames are formatted in parallel, and nothing is truncated silently: a
//! rotation or translation that the joint's channels cannot hold is projected only within a tolerance and
//! is an error ([`StylewarpError::Unrepresentable`], naming the joint and frame) beyond it.
//!
//! The inverse of the reader's [`crate::table::parse_number_table`] + [`crate::euler`] conversion.

use ndarray::{ArrayView2, ArrayView3};
use rayon::prelude::*;

use crate::euler::{non_unit_problem, usable_quaternion, Axis, EulerOrder};
use crate::{Result, StylewarpError};

/// One BVH channel: a translation along an axis (`Xposition`) or a rotation about it (`Xrotation`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    /// `Xposition`, `Yposition`, `Zposition`.
    Position(Axis),
    /// `Xrotation`, `Yrotation`, `Zrotation`, in degrees.
    Rotation(Axis),
}

impl Channel {
    /// The channel of a BVH channel name, case-insensitively like the reader (`"zROTATION"` is
    /// `Rotation(Z)`); `None` for any other name.
    ///
    /// ```
    /// use stylewarp::bvh_motion::Channel;
    /// use stylewarp::euler::Axis;
    /// assert_eq!(Channel::parse("Yposition"), Some(Channel::Position(Axis::Y)));
    /// assert_eq!(Channel::parse("Wrotation"), None);
    /// ```
    pub fn parse(name: &str) -> Option<Channel> {
        let lower = name.to_ascii_lowercase();
        let (letter, kind) = lower.split_at_checked(1)?;
        let axis = Axis::from_letter(letter.to_ascii_uppercase().chars().next()?)?;
        match kind {
            "position" => Some(Channel::Position(axis)),
            "rotation" => Some(Channel::Rotation(axis)),
            _ => None,
        }
    }

    /// The canonical BVH name, e.g. `"Zrotation"`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Position(Axis::X) => "Xposition",
            Channel::Position(Axis::Y) => "Yposition",
            Channel::Position(Axis::Z) => "Zposition",
            Channel::Rotation(Axis::X) => "Xrotation",
            Channel::Rotation(Axis::Y) => "Yrotation",
            Channel::Rotation(Axis::Z) => "Zrotation",
        }
    }
}

/// One joint of the file as the writer sees it: where its data sit in the arrays and its CHANNELS line.
#[derive(Clone, Debug, PartialEq)]
pub struct JointLayout {
    /// The joint's index along the joint axis of the quaternion, position and offset arrays.
    pub index: usize,
    /// The joint's name, for error messages.
    pub name: String,
    /// The joint's channels in file order (distinct; any subset of the six, in any order).
    pub channels: Vec<Channel>,
}

/// Largest rotation (degrees, geodesic) that [`format_motion_block`] drops by default to fit a joint's
/// rotation channels; beyond it the write fails.
///
/// Why 5°: a slerp between two rotations that a two-channel joint can hold generally leaves the two-axis
/// manifold, by about Δα·Δβ/8 (radians) for steps Δα, Δβ between the bracketing frames, so a time warp of
/// such a skeleton cannot be written exactly. Warping the 60 real style pairs of the Bandai Namco takes, with
/// every joint cut to `Xrotation Zrotation`, needed at most 2.07° (90th percentile 0.32°; fast, angry takes
/// slowed down are the worst), so 5° writes every such warp with a 2.4× margin while still refusing a rotation
/// about a missing axis by a visible amount (data meant for another channel layout).
pub const DEFAULT_ROTATION_TOLERANCE_DEG: f64 = 5.0;

/// Largest deviation, relative to `max(1, |offset|)`, of a translation component without a position
/// channel from the joint's OFFSET that [`format_motion_block`] accepts by default (linear interpolation of
/// equal values can be an ulp off).
pub const DEFAULT_POSITION_TOLERANCE: f64 = 1e-9;

/// Tolerances of [`format_motion_block`] for values the channel layout cannot hold exactly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WriteOptions {
    /// Largest geodesic distance in degrees between a joint's rotation and the nearest one its rotation
    /// channels can represent (always 0 with three rotation channels); a larger one is an error.
    pub rotation_tolerance_deg: f64,
    /// Largest deviation of a translation component without a position channel from the OFFSET,
    /// relative to `max(1, |offset|)`; a larger one is an error.
    pub position_tolerance: f64,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            rotation_tolerance_deg: DEFAULT_ROTATION_TOLERANCE_DEG,
            position_tolerance: DEFAULT_POSITION_TOLERANCE,
        }
    }
}

/// The formatted MOTION data lines (one per frame, `\n`-terminated, values separated by one space), in
/// chunks of consecutive frames, and how much rotation had to be dropped to write them.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionBlock {
    chunks: Vec<Vec<u8>>,
    /// The largest geodesic distance in degrees between a written rotation and the one given (0 when every
    /// rotation was representable; rounding-level values otherwise ≲ 1e-12).
    pub max_rotation_residual_deg: f64,
}

impl MotionBlock {
    /// The text in chunks of consecutive frames (concatenated, they are the data lines).
    pub fn chunks(&self) -> &[Vec<u8>] {
        &self.chunks
    }

    /// Total length in bytes.
    pub fn len(&self) -> usize {
        self.chunks.iter().map(Vec::len).sum()
    }

    /// Whether there is no text at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The data lines as one buffer.
    pub fn to_vec(&self) -> Vec<u8> {
        self.chunks.concat()
    }
}

/// Frames per parallel work item.
const CHUNK_FRAMES: usize = 64;

/// Formats the MOTION data lines of `quaternions` `(n, J, 4)` (scalar last, local) and `positions`
/// `(n, J, 3)` (local translations; components without a position channel must equal `offsets` `(J, 3)`)
/// for the joints of `joints` in file order.
///
/// Each joint's rotation channels are an [`EulerOrder`]: three channels hold any rotation; with one, two
/// or none the rotation is replaced by the nearest one the channels can represent (exact, up to rounding,
/// when it is representable, e.g. a two-channel `Xrotation Zrotation` rotation with the second angle beyond
/// ±90°) if it lies within `options.rotation_tolerance_deg`. Angles are in (-180°, 180°] (the middle one of
/// three in [-90°, 90°]); numbers are printed shortest-round-trip (`1.7976931348623157e+308`, `-0.5`, `90`).
///
/// # Errors
/// - [`StylewarpError::ShapeMismatch`] for arrays that do not fit together or a joint index out of range;
/// - [`StylewarpError::InvalidParameter`] for repeated channels, no frames, no channels at all (such a file
///   cannot be read back: every data line would be blank), or a negative or NaN tolerance;
/// - [`StylewarpError::InvalidQuaternion`] / [`StylewarpError::NonFinite`] for a quaternion that is not
///   finite and unit (within [`crate::linearize::UNIT_NORM_TOLERANCE`]) or a non-finite translation;
/// - [`StylewarpError::Unrepresentable`] naming the joint and the first frame whose rotation or translation
///   the joint's channels cannot hold within the tolerances.
///
/// ```
/// use ndarray::{array, Array3};
/// use stylewarp::bvh_motion::{format_motion_block, Channel, JointLayout, WriteOptions};
/// use stylewarp::euler::Axis;
/// let h = 60f64.to_radians();
/// let q = Array3::from_shape_vec((1, 1, 4), vec![0.0, 0.0, h.sin(), h.cos()]).unwrap();
/// let p = Array3::from_shape_vec((1, 1, 3), vec![1.5, 0.0, 0.0]).unwrap();
/// let joint = JointLayout {
///     index: 0,
///     name: "root".into(),
///     channels: vec![Channel::Position(Axis::X), Channel::Rotation(Axis::X), Channel::Rotation(Axis::Z)],
/// };
/// let block = format_motion_block(q.view(), p.view(), array![[0.0, 0.0, 0.0]].view(), &[joint],
///                                 &WriteOptions::default()).unwrap();
/// let line = String::from_utf8(block.to_vec()).unwrap();
/// let values: Vec<f64> = line.split_whitespace().map(|v| v.parse().unwrap()).collect();
/// assert!(line.starts_with("1.5 0 ") && line.ends_with('\n') && (values[2] - 120.0).abs() < 1e-12);
/// ```
pub fn format_motion_block(
    quaternions: ArrayView3<f64>,
    positions: ArrayView3<f64>,
    offsets: ArrayView2<f64>,
    joints: &[JointLayout],
    options: &WriteOptions,
) -> Result<MotionBlock> {
    let (n_frames, n_joints, four) = quaternions.dim();
    if four != 4 {
        return Err(StylewarpError::ShapeMismatch(format!(
            "quaternions must have shape (frames, joints, 4); got {:?}",
            quaternions.shape()
        )));
    }
    if positions.dim() != (n_frames, n_joints, 3) {
        return Err(StylewarpError::ShapeMismatch(format!(
            "positions must have shape ({n_frames}, {n_joints}, 3) like the quaternions; got {:?}",
            positions.shape()
        )));
    }
    if offsets.dim() != (n_joints, 3) {
        return Err(StylewarpError::ShapeMismatch(format!(
            "offsets must have shape ({n_joints}, 3); got {:?}",
            offsets.shape()
        )));
    }
    for (name, value) in [
        ("rotation_tolerance", options.rotation_tolerance_deg),
        ("position_tolerance", options.position_tolerance),
    ] {
        if value.is_nan() || value < 0.0 {
            return Err(StylewarpError::InvalidParameter {
                name,
                reason: format!("must be zero or positive; got {value}"),
            });
        }
    }
    let plans = joints
        .iter()
        .map(|joint| JointPlan::new(joint, offsets, options.position_tolerance))
        .collect::<Result<Vec<_>>>()?;
    if n_frames == 0 {
        return Err(StylewarpError::InvalidParameter {
            name: "quaternions",
            reason: "a BVH file needs at least one frame (readers refuse `Frames: 0`)".into(),
        });
    }
    let n_values: usize = plans.iter().map(|p| p.slots.len()).sum();
    if n_values == 0 {
        return Err(StylewarpError::InvalidParameter {
            name: "channels",
            reason:
                "no joint has a channel: every data line would be blank and the file unreadable"
                    .into(),
        });
    }
    for (j, row) in offsets.outer_iter().enumerate() {
        if let Some(axis) = row.iter().position(|v| !v.is_finite()) {
            return Err(StylewarpError::NonFinite {
                what: "offsets",
                row: j,
                col: axis,
            });
        }
    }
    let quaternions = quaternions.as_standard_layout();
    let positions = positions.as_standard_layout();
    let contiguous = || StylewarpError::ShapeMismatch("arrays must be contiguous".into());
    let data = Data {
        q: quaternions.as_slice().ok_or_else(contiguous)?,
        p: positions.as_slice().ok_or_else(contiguous)?,
        n_joints,
        plans: &plans,
        joints,
        options,
    };
    let chunks: Vec<Result<(Vec<u8>, f64)>> = (0..n_frames.div_ceil(CHUNK_FRAMES))
        .into_par_iter()
        .map(|c| {
            let frames = c * CHUNK_FRAMES..((c + 1) * CHUNK_FRAMES).min(n_frames);
            data.format_frames(frames, n_values)
        })
        .collect();
    let mut out = Vec::with_capacity(chunks.len());
    let mut max_residual = 0.0f64;
    for chunk in chunks {
        let (text, residual) = chunk?;
        out.push(text);
        max_residual = max_residual.max(residual);
    }
    Ok(MotionBlock {
        chunks: out,
        max_rotation_residual_deg: max_residual,
    })
}

/// Where a value comes from.
#[derive(Clone, Copy)]
enum Slot {
    /// Component `axis` of the translation.
    Position(usize),
    /// Angle `k` of the joint's Euler order.
    Angle(usize),
}

/// A validated joint: its Euler order, the translation axes it has no channel for (with the OFFSET they
/// must keep and the allowed deviation), and each channel's source in file order.
struct JointPlan {
    order: EulerOrder,
    missing_positions: Vec<(usize, f64, f64)>,
    slots: Vec<Slot>,
}

impl JointPlan {
    fn new(joint: &JointLayout, offsets: ArrayView2<f64>, position_tolerance: f64) -> Result<Self> {
        let n_joints = offsets.nrows();
        if joint.index >= n_joints {
            return Err(StylewarpError::ShapeMismatch(format!(
                "joint {:?} has index {} but the arrays hold {n_joints} joints",
                joint.name, joint.index
            )));
        }
        let mut seen = Vec::new();
        let mut axes = Vec::new();
        let mut has_position = [false; 3];
        let mut slots = Vec::with_capacity(joint.channels.len());
        for &channel in &joint.channels {
            if seen.contains(&channel) {
                return Err(StylewarpError::InvalidParameter {
                    name: "channels",
                    reason: format!(
                        "joint {:?} repeats the channel {}",
                        joint.name,
                        channel.name()
                    ),
                });
            }
            seen.push(channel);
            match channel {
                Channel::Position(axis) => {
                    has_position[axis.index()] = true;
                    slots.push(Slot::Position(axis.index()));
                }
                Channel::Rotation(axis) => {
                    slots.push(Slot::Angle(axes.len()));
                    axes.push(axis);
                }
            }
        }
        Ok(JointPlan {
            order: EulerOrder::new(&axes)?,
            missing_positions: (0..3)
                .filter(|&a| !has_position[a])
                .map(|a| {
                    let offset = offsets[[joint.index, a]];
                    (a, offset, position_tolerance * offset.abs().max(1.0))
                })
                .collect(),
            slots,
        })
    }
}

/// Everything the parallel formatting reads.
struct Data<'a> {
    q: &'a [f64],
    p: &'a [f64],
    n_joints: usize,
    plans: &'a [JointPlan],
    joints: &'a [JointLayout],
    options: &'a WriteOptions,
}

impl Data<'_> {
    /// The lines of `frames`, and the largest rotation residual (degrees) among them.
    fn format_frames(
        &self,
        frames: std::ops::Range<usize>,
        n_values: usize,
    ) -> Result<(Vec<u8>, f64)> {
        // A line never exceeds MAX_NUMBER_LEN + 1 bytes per value; reserving that per frame (fallibly) means
        // no push below reallocates, so running out of memory is an error, never an abort.
        let max_line = n_values.saturating_mul(MAX_NUMBER_LEN + 1);
        let mut out: Vec<u8> = Vec::new();
        let mut buffer = zmij::Buffer::new();
        let mut max_residual = 0.0f64;
        let tolerance = self.options.rotation_tolerance_deg;
        for frame in frames {
            out.try_reserve(max_line)
                .map_err(|_| StylewarpError::InvalidParameter {
                    name: "quaternions",
                    reason: format!(
                        "formatting frame {frame} needs {max_line} more bytes of memory than are available"
                    ),
                })?;
            let mut first = true;
            for (plan, joint) in self.plans.iter().zip(self.joints) {
                let base = frame * self.n_joints + joint.index;
                let s = &self.q[base * 4..base * 4 + 4];
                let q = [s[0], s[1], s[2], s[3]];
                let p = &self.p[base * 3..base * 3 + 3];
                let fit = self.check(frame, joint, plan, q, p)?;
                let residual = fit.residual.to_degrees();
                if residual.is_nan() || residual > tolerance {
                    return Err(self.unrepresentable_rotation(frame, joint, plan, residual));
                }
                max_residual = max_residual.max(residual);
                for slot in &plan.slots {
                    let value = match *slot {
                        Slot::Position(axis) => p[axis],
                        Slot::Angle(k) => fit.angles[k].to_degrees(),
                    };
                    if !first {
                        out.push(b' ');
                    }
                    first = false;
                    push_number(&mut out, &mut buffer, value);
                }
            }
            out.push(b'\n');
        }
        Ok((out, max_residual))
    }

    /// Validates one joint's values at one frame and fits its Euler angles.
    fn check(
        &self,
        frame: usize,
        joint: &JointLayout,
        plan: &JointPlan,
        q: [f64; 4],
        p: &[f64],
    ) -> Result<crate::euler::EulerFit> {
        if !usable_quaternion(&q) {
            return Err(StylewarpError::InvalidQuaternion {
                what: "quaternions",
                frame,
                joint: joint.index,
                problem: non_unit_problem(&q),
            });
        }
        if let Some(axis) = p.iter().position(|v| !v.is_finite()) {
            return Err(StylewarpError::NonFinite {
                what: "positions",
                row: frame,
                col: joint.index * 3 + axis,
            });
        }
        for &(axis, offset, allowed) in &plan.missing_positions {
            if (p[axis] - offset).abs() > allowed {
                return Err(StylewarpError::Unrepresentable {
                    joint: joint.name.clone(),
                    frame,
                    problem: format!(
                        "the translation along {} is {} but the joint has no {} channel, so it must \
                         stay at its OFFSET {} (within {:e} relative)",
                        ["X", "Y", "Z"][axis],
                        p[axis],
                        Channel::Position(axis_of(axis)).name(),
                        offset,
                        self.options.position_tolerance
                    ),
                });
            }
        }
        Ok(plan.order.nearest_angles(q))
    }

    fn unrepresentable_rotation(
        &self,
        frame: usize,
        joint: &JointLayout,
        plan: &JointPlan,
        residual: f64,
    ) -> StylewarpError {
        let channels: Vec<&str> = plan
            .order
            .axes()
            .iter()
            .map(|&a| Channel::Rotation(a).name())
            .collect();
        let held = if channels.is_empty() {
            "no rotation channels".to_string()
        } else {
            format!("only the rotation channel(s) {}", channels.join(" "))
        };
        StylewarpError::Unrepresentable {
            joint: joint.name.clone(),
            frame,
            problem: format!(
                "the joint has {held}, and its rotation is {residual:.6}° away from the nearest one they \
                 can represent (tolerance {}°)",
                self.options.rotation_tolerance_deg
            ),
        }
    }
}

fn axis_of(index: usize) -> Axis {
    [Axis::X, Axis::Y, Axis::Z][index]
}

/// The MOTION data lines `data` (whose first line is line `first_line` of the file; `n_rows` lines of
/// `n_cols` numbers) printed again as [`format_motion_block`] prints numbers: shortest round trip, one space
/// between values, `\n` after each line. Writing a take read from a file this way reproduces its values
/// exactly, and the output of the writer byte for byte.
///
/// # Errors
/// Those of [`crate::table::parse_number_table_bytes`]; [`StylewarpError::OutOfMemory`].
///
/// ```
/// let text = stylewarp::bvh_motion::reformat_number_table(b"1.50 -0\r\n\n2 1e3\n", 7, 2, 2).unwrap();
/// assert_eq!(text, b"1.5 -0\n2 1000\n");
/// ```
pub fn reformat_number_table(
    data: &[u8],
    first_line: usize,
    n_rows: usize,
    n_cols: usize,
) -> Result<Vec<u8>> {
    let table = crate::table::parse_number_table_bytes(data, first_line, n_rows, n_cols)?;
    let bytes = n_rows
        .saturating_mul(n_cols)
        .saturating_mul(MAX_NUMBER_LEN + 1)
        .saturating_add(n_rows);
    let mut out: Vec<u8> = crate::control::try_with_capacity(bytes, "the MOTION data lines")?;
    let mut buffer = zmij::Buffer::new();
    for row in table.rows() {
        for (k, &value) in row.iter().enumerate() {
            if k > 0 {
                out.push(b' ');
            }
            push_number(&mut out, &mut buffer, value);
        }
        out.push(b'\n');
    }
    Ok(out)
}

/// The longest text [`push_number`] writes: `-1.7976931348623157e+308` (zmij's longest f64 output).
const MAX_NUMBER_LEN: usize = 24;

/// Appends the shortest round-trip decimal form of the finite `value`, without a trailing `.0`.
fn push_number(out: &mut Vec<u8>, buffer: &mut zmij::Buffer, value: f64) {
    let text = buffer.format_finite(value).as_bytes();
    let text = text.strip_suffix(b".0").unwrap_or(text);
    out.extend_from_slice(text);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::euler::intrinsic_euler_to_quaternions;
    use crate::table::parse_number_table;
    use ndarray::{Array2, Array3};

    fn layout(index: usize, name: &str, channels: &[&str]) -> JointLayout {
        JointLayout {
            index,
            name: name.into(),
            channels: channels
                .iter()
                .map(|c| Channel::parse(c).unwrap())
                .collect(),
        }
    }

    fn text(block: &MotionBlock) -> String {
        String::from_utf8(block.to_vec()).unwrap()
    }

    /// Reprinting the writer's output gives the same bytes, and a file's numbers reprinted read back to
    /// the same bits: what `write_bvh` relies on for write(read(write(m))) == write(m).
    #[test]
    fn reprinting_keeps_the_writers_bytes_and_the_files_values() {
        use crate::bvh_read::read_motion_block;
        let joint = layout(
            0,
            "j",
            &["Xposition", "Zrotation", "Xrotation", "Yrotation"],
        );
        let angles = Array2::from_shape_fn((50, 3), |(i, k)| {
            ((i * 7 + k * 13) as f64 * 0.731).sin() * 179.0
        });
        let q = intrinsic_euler_to_quaternions(angles.view(), "ZXY").unwrap();
        let q = q.into_shape_with_order((50, 1, 4)).unwrap();
        let p = Array3::from_shape_fn(
            (50, 1, 3),
            |(i, _, k)| if k == 0 { i as f64 * 0.1 } else { 0.0 },
        );
        let offsets = Array2::<f64>::zeros((1, 3));
        let written = format_motion_block(
            q.view(),
            p.view(),
            offsets.view(),
            std::slice::from_ref(&joint),
            &WriteOptions::default(),
        )
        .unwrap()
        .to_vec();
        assert_eq!(reformat_number_table(&written, 1, 50, 4).unwrap(), written);
        let file = b"0.10 90.000 -0 1e2\r\n\n2 -45.5 3.250 0\n";
        let channels = [joint.channels.clone()];
        let (a, b) = (
            read_motion_block(file, 1, 2, &channels, offsets.view()).unwrap(),
            read_motion_block(
                &reformat_number_table(file, 1, 2, 4).unwrap(),
                1,
                2,
                &channels,
                offsets.view(),
            )
            .unwrap(),
        );
        assert_eq!(a, b);
        assert!(reformat_number_table(b"1 2\n", 1, 1, 3).is_err());
    }

    #[test]
    fn channel_names_parse_like_the_reader() {
        for name in [
            "Xposition",
            "Yposition",
            "Zposition",
            "Xrotation",
            "Yrotation",
            "Zrotation",
        ] {
            assert_eq!(Channel::parse(name).unwrap().name(), name);
            assert_eq!(Channel::parse(&name.to_uppercase()).unwrap().name(), name);
        }
        for bad in ["", "X", "Xpos", "Wposition", "Xrotations", "é", "xé"] {
            assert_eq!(Channel::parse(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn numbers_round_trip_through_the_reader_at_any_magnitude() {
        let values = [
            f64::MAX,
            -f64::MAX,
            1.7e308,
            f64::MIN_POSITIVE,
            5e-324,
            -0.0,
            0.0,
            1.0 / 3.0,
            123456.789,
            1e16,
            -2.5e-7,
        ];
        let n = values.len();
        let q = Array3::from_shape_fn((n, 1, 4), |(_, _, k)| if k == 3 { 1.0 } else { 0.0 });
        let p = Array3::from_shape_fn((n, 1, 3), |(f, _, k)| values[(f + k) % n]);
        let offsets = Array2::zeros((1, 3));
        let joint = layout(0, "root", &["Zposition", "Xposition", "Yposition"]);
        let block = format_motion_block(
            q.view(),
            p.view(),
            offsets.view(),
            &[joint],
            &WriteOptions::default(),
        )
        .unwrap();
        let table = parse_number_table(&text(&block), 1, n, 3).unwrap();
        for f in 0..n {
            for (c, axis) in [2, 0, 1].into_iter().enumerate() {
                let (got, want) = (table[[f, c]], p[[f, 0, axis]]);
                assert_eq!(got.to_bits(), want.to_bits(), "frame {f}: {got} vs {want}");
            }
        }
        assert!(!text(&block).contains(".0 ") && text(&block).contains("1.7976931348623157e+308"));
        let longest = text(&block)
            .split_ascii_whitespace()
            .map(str::len)
            .max()
            .unwrap();
        assert!(longest <= MAX_NUMBER_LEN);
        let mut buffer = zmij::Buffer::new();
        for v in [
            -1.7976931348623157e308,
            -2.2250738585072014e-308,
            -5e-324,
            -1.2345678901234567e-100,
        ] {
            assert!(buffer.format_finite(v).len() <= MAX_NUMBER_LEN, "{v:e}");
        }
    }

    #[test]
    fn angles_read_back_as_the_same_rotations_for_every_layout() {
        // 1-, 2- and 3-channel joints, mixed with position subsets, through the reader's own conversion.
        let joints = [
            layout(
                0,
                "root",
                &[
                    "Xposition",
                    "Zrotation",
                    "Yposition",
                    "Xrotation",
                    "Yrotation",
                ],
            ),
            layout(1, "two", &["Xrotation", "Zrotation"]),
            layout(2, "one", &["Yrotation", "Zposition"]),
            layout(3, "three", &["Yrotation", "Xrotation", "Zrotation"]),
        ];
        let n = 500;
        let mut seed = 3u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 360.0 - 180.0
        };
        let angles: Vec<Array2<f64>> = [3, 2, 1, 3]
            .iter()
            .map(|&k| Array2::from_shape_fn((n, k), |_| next()))
            .collect();
        let orders = ["ZXY", "XZ", "Y", "YXZ"];
        let mut q = Array3::zeros((n, 4, 4));
        for j in 0..4 {
            let qj = intrinsic_euler_to_quaternions(angles[j].view(), orders[j]).unwrap();
            q.slice_mut(ndarray::s![.., j, ..]).assign(&qj);
        }
        let offsets = ndarray::array![
            [1.0, 2.0, 3.0],
            [0.0, 1.0, 0.0],
            [0.5, 0.5, 0.5],
            [0.0, 0.0, 0.0]
        ];
        let mut p = Array3::from_shape_fn((n, 4, 3), |(_, j, k)| offsets[[j, k]]);
        for f in 0..n {
            p[[f, 0, 0]] = f as f64 * 0.1;
            p[[f, 0, 1]] = -(f as f64);
            p[[f, 2, 2]] = 1e300 / (f + 1) as f64;
        }
        let block = format_motion_block(
            q.view(),
            p.view(),
            offsets.view(),
            &joints,
            &WriteOptions::default(),
        )
        .unwrap();
        assert!(block.max_rotation_residual_deg < 1e-12);
        let table = parse_number_table(&text(&block), 1, n, 12).unwrap();
        let columns: [&[usize]; 4] = [&[1, 3, 4], &[5, 6], &[7], &[9, 10, 11]];
        for j in 0..4 {
            let cols = columns[j];
            let read = Array2::from_shape_fn((n, cols.len()), |(f, k)| table[[f, cols[k]]]);
            let back = intrinsic_euler_to_quaternions(read.view(), orders[j]).unwrap();
            for f in 0..n {
                let a = glam::DQuat::from_slice(&q.slice(ndarray::s![f, j, ..]).to_vec());
                let b = glam::DQuat::from_slice(&back.row(f).to_vec());
                assert!(a.dot(b).abs() > 1.0 - 1e-15, "joint {j} frame {f}");
            }
        }
        for f in 0..n {
            assert_eq!(table[[f, 0]], p[[f, 0, 0]]);
            assert_eq!(table[[f, 2]], p[[f, 0, 1]]);
            assert_eq!(table[[f, 8]], p[[f, 2, 2]]);
        }
    }

    #[test]
    fn what_the_channels_cannot_hold_names_the_joint_and_frame() {
        let offsets = Array2::zeros((2, 3));
        let joints = [
            layout(
                0,
                "root",
                &["Xposition", "Zrotation", "Xrotation", "Yrotation"],
            ),
            layout(1, "elbow", &["Xrotation", "Zrotation"]),
        ];
        let mut q = Array3::from_shape_fn((3, 2, 4), |(_, _, k)| if k == 3 { 1.0 } else { 0.0 });
        let p = Array3::zeros((3, 2, 3));
        // 10° about Y at frame 2 of the two-channel joint: beyond the default 5°.
        let half = 5.0f64.to_radians();
        q[[2, 1, 1]] = half.sin();
        q[[2, 1, 3]] = half.cos();
        let err = format_motion_block(
            q.view(),
            p.view(),
            offsets.view(),
            &joints,
            &WriteOptions::default(),
        )
        .unwrap_err();
        let message = err.to_string();
        assert!(
            matches!(err, StylewarpError::Unrepresentable { frame: 2, .. })
                && message.contains("joint 'elbow', frame 2")
                && message.contains("Xrotation Zrotation")
                && message.contains("10.000000°"),
            "{message}"
        );
        let loose = WriteOptions {
            rotation_tolerance_deg: 11.0,
            ..WriteOptions::default()
        };
        let block =
            format_motion_block(q.view(), p.view(), offsets.view(), &joints, &loose).unwrap();
        assert!((block.max_rotation_residual_deg - 10.0).abs() < 1e-12);

        let mut moved = p.clone();
        moved[[1, 0, 2]] = 0.25;
        let err = format_motion_block(q.view(), moved.view(), offsets.view(), &joints, &loose)
            .unwrap_err();
        assert!(
            matches!(err, StylewarpError::Unrepresentable { frame: 1, .. })
                && err.to_string().contains("Zposition"),
            "{err}"
        );
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let q = Array3::from_shape_fn((2, 1, 4), |(_, _, k)| if k == 3 { 1.0 } else { 0.0 });
        let p = Array3::zeros((2, 1, 3));
        let offsets = Array2::zeros((1, 3));
        let ok = [layout(0, "root", &["Xrotation"])];
        let opts = WriteOptions::default();
        let run = |q: ArrayView3<f64>,
                   p: ArrayView3<f64>,
                   o: ArrayView2<f64>,
                   j: &[JointLayout],
                   w: &WriteOptions| {
            format_motion_block(q, p, o, j, w).unwrap_err().to_string()
        };
        assert!(run(
            q.view(),
            p.view(),
            offsets.view(),
            &[layout(1, "x", &["Xrotation"])],
            &opts
        )
        .contains("index 1"));
        assert!(run(
            q.view(),
            p.view(),
            offsets.view(),
            &[layout(0, "x", &["Xrotation", "XROTATION"])],
            &opts
        )
        .contains("repeats"));
        assert!(run(
            q.view(),
            p.view(),
            offsets.view(),
            &[layout(0, "x", &[])],
            &opts
        )
        .contains("no joint has a channel"));
        assert!(run(
            q.slice(ndarray::s![..0, .., ..]),
            p.slice(ndarray::s![..0, .., ..]),
            offsets.view(),
            &ok,
            &opts
        )
        .contains("at least one frame"));
        assert!(run(
            q.view(),
            p.slice(ndarray::s![.., .., ..2]),
            offsets.view(),
            &ok,
            &opts
        )
        .contains("positions must have shape"));
        let nan = WriteOptions {
            rotation_tolerance_deg: f64::NAN,
            ..opts
        };
        assert!(run(q.view(), p.view(), offsets.view(), &ok, &nan).contains("rotation_tolerance"));
        let mut bad_q = q.clone();
        bad_q[[1, 0, 0]] = f64::INFINITY;
        assert!(run(bad_q.view(), p.view(), offsets.view(), &ok, &opts).contains("frame 1"));
        let mut bad_p = p.clone();
        bad_p[[1, 0, 2]] = f64::NAN;
        assert!(run(q.view(), bad_p.view(), offsets.view(), &ok, &opts).contains("row 1"));
        // A non-contiguous view is fine.
        let wide = Array3::from_shape_fn((2, 2, 4), |(_, _, k)| if k == 3 { 1.0 } else { 0.0 });
        let strided = wide.slice(ndarray::s![.., ..;2, ..]);
        assert!(format_motion_block(strided, p.view(), offsets.view(), &ok, &opts).is_ok());
    }
}

#[cfg(test)]
mod timing {
    use super::*;
    use ndarray::{Array2, Array3};

    #[test]
    #[ignore = "timing only: cargo test --release -- --ignored --nocapture timing"]
    fn timing_7000_frames_63_joints() {
        let (n, j) = (7000, 63);
        let q = Array3::from_shape_fn((n, j, 4), |(f, k, c)| {
            let h = 0.001 * (f * 7 + k * 13 + c) as f64;
            [h.sin() * 0.5, h.cos() * 0.5, 0.5, 0.5][c]
        });
        let q = {
            let mut q = q;
            for mut row in q.rows_mut() {
                let norm = row.dot(&row).sqrt();
                row /= norm;
            }
            q
        };
        let p = Array3::from_shape_fn((n, j, 3), |(f, _, c)| f as f64 * 0.37 + c as f64);
        let offsets = Array2::zeros((j, 3));
        let joints: Vec<JointLayout> = (0..j)
            .map(|k| JointLayout {
                index: k,
                name: format!("j{k}"),
                channels: if k == 0 {
                    [
                        "Xposition",
                        "Yposition",
                        "Zposition",
                        "Zrotation",
                        "Xrotation",
                        "Yrotation",
                    ]
                } else {
                    ["Zrotation", "Xrotation", "Yrotation", "", "", ""]
                }
                .iter()
                .filter_map(|c| Channel::parse(c))
                .collect(),
            })
            .collect();
        let mut p = p;
        for k in 1..j {
            p.slice_mut(ndarray::s![.., k, ..]).fill(0.0);
        }
        let opts = WriteOptions::default();
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut best = f64::INFINITY;
            for _ in 0..5 {
                let t = std::time::Instant::now();
                let block = pool
                    .install(|| {
                        format_motion_block(q.view(), p.view(), offsets.view(), &joints, &opts)
                    })
                    .unwrap();
                best = best.min(t.elapsed().as_secs_f64());
                assert!(!block.is_empty());
            }
            let order = EulerOrder::parse("ZXY").unwrap();
            let t = std::time::Instant::now();
            let mut sink = 0.0;
            for row in q.rows() {
                sink += order
                    .nearest_angles([row[0], row[1], row[2], row[3]])
                    .angles[1];
            }
            let convert = t.elapsed().as_secs_f64();
            let mut buffer = zmij::Buffer::new();
            let mut out = Vec::with_capacity(30_000_000);
            let t = std::time::Instant::now();
            for v in q.iter().take(n * (j * 3 + 3)) {
                push_number(&mut out, &mut buffer, v * 180.0);
            }
            let format = t.elapsed().as_secs_f64();
            println!(
                "{threads} threads: {:.1} ms; serial conversion {:.1} ms, serial formatting {:.1} ms ({sink:.1})",
                best * 1e3,
                convert * 1e3,
                format * 1e3
            );
        }
    }
}
