//! A motion-capture take in Rust: its skeleton (joint names, parents, OFFSETs, BVH channels, End Sites),
//! per-frame local joint rotations (unit quaternions, scalar last) and translations (the root's translation;
//! the OFFSET for joints without position channels), and its frame time.
//!
//! [`Motion::read_bvh`] reads a BVH file with the crate's header parser ([`crate::bvh_header`]) and MOTION
//! reader ([`crate::bvh_read`]); [`Motion::write_bvh`] writes one back with the crate's MOTION writer
//! ([`crate::bvh_motion`]), atomically. [`Motion::warped`] resamples a take at fractional frames (a time
//! map, e.g. [`crate::velocity_align::VelocityMap::time_map`]) with [`crate::warp`].
//!
//! ```
//! use stylewarp::motion::Motion;
//! let text = b"HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.5\n1 2 3 0 0 90\n1 2 4 0 0 0\n";
//! let motion = Motion::from_bvh_bytes(text).unwrap();
//! assert_eq!((motion.n_frames(), motion.n_joints(), motion.frame_time), (2, 1, 0.5));
//! assert_eq!(motion.positions[[1, 0, 2]], 4.0);
//! let again = Motion::from_bvh_bytes(&motion.to_bvh_bytes().unwrap()).unwrap();
//! assert!((&again.quaternions - &motion.quaternions).iter().all(|d| d.abs() < 1e-12));
//! ```

use std::io::Write;
use std::path::{Path, PathBuf};

use ndarray::{Array1, Array2, Array3, ArrayView1, Axis as NdAxis};

use crate::bvh_motion::{format_motion_block, Channel, JointLayout, WriteOptions};
use crate::bvh_read::read_bvh_bytes;
use crate::warp::{bracket_dots, warp_frames};
use crate::{Result, StylewarpError};

/// The skeleton of a take: what a BVH HIERARCHY section holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    /// Joint names (ROOT and JOINT entries), one per joint.
    pub names: Vec<String>,
    /// Parent index per joint, −1 for a root.
    pub parents: Vec<i64>,
    /// The OFFSET of each joint, `(J, 3)`.
    pub offsets: Array2<f64>,
    /// Each joint's BVH channels in file order.
    pub channels: Vec<Vec<Channel>>,
    /// `(parent joint, OFFSET)` of each End Site, file order.
    pub end_sites: Vec<(usize, [f64; 3])>,
}

impl Skeleton {
    /// Checks that the lists have one entry per joint, that every parent index names another joint and
    /// that the parents form a tree (no cycle).
    ///
    /// # Errors
    /// [`StylewarpError::ShapeMismatch`] for lists of different lengths; [`StylewarpError::InvalidParameter`]
    /// for a bad parent or End Site index or a cycle; [`StylewarpError::NonFinite`] for a non-finite OFFSET.
    pub fn validate(&self) -> Result<()> {
        let n = self.names.len();
        if self.parents.len() != n || self.offsets.dim() != (n, 3) || self.channels.len() != n {
            return Err(StylewarpError::ShapeMismatch(format!(
                "{n} joint names, {} parents, offsets {:?} and {} channel lists do not describe one skeleton",
                self.parents.len(),
                self.offsets.shape(),
                self.channels.len()
            )));
        }
        if n == 0 {
            return Err(StylewarpError::EmptyInput {
                what: "the skeleton",
            });
        }
        if let Some(((row, col), _)) = self.offsets.indexed_iter().find(|(_, v)| !v.is_finite()) {
            return Err(StylewarpError::NonFinite {
                what: "offsets",
                row,
                col,
            });
        }
        for (k, &(parent, _)) in self.end_sites.iter().enumerate() {
            if parent >= n {
                return Err(StylewarpError::InvalidParameter {
                    name: "end_sites",
                    reason: format!(
                        "End Site {k} hangs from joint {parent}, beyond the {n} joints"
                    ),
                });
            }
        }
        self.order().map(|_| ())
    }

    /// The number of joints.
    pub fn n_joints(&self) -> usize {
        self.names.len()
    }

    /// The joints in an order where every parent comes before its children (the file order for a skeleton
    /// read from a BVH file).
    ///
    /// # Errors
    /// [`StylewarpError::InvalidParameter`] for a parent index out of range or a cycle.
    pub fn order(&self) -> Result<Vec<usize>> {
        let n = self.parents.len();
        let mut children = vec![Vec::new(); n];
        let mut roots = Vec::new();
        for (j, &p) in self.parents.iter().enumerate() {
            match usize::try_from(p) {
                Ok(p) if p < n && p != j => children[p].push(j),
                _ if p == -1 => roots.push(j),
                _ => {
                    return Err(StylewarpError::InvalidParameter {
                        name: "parents",
                        reason: format!(
                            "joint {j} has parent {p}, which is not another of the {n} joints"
                        ),
                    })
                }
            }
        }
        let mut order = Vec::with_capacity(n);
        let mut stack: Vec<usize> = roots.into_iter().rev().collect();
        while let Some(j) = stack.pop() {
            order.push(j);
            stack.extend(children[j].iter().rev());
        }
        if order.len() != n {
            return Err(StylewarpError::InvalidParameter {
                name: "parents",
                reason: "the parents hold a cycle: some joints do not hang from a root".into(),
            });
        }
        Ok(order)
    }

    /// The hips joint: the first joint whose name contains "hips" (case-insensitive), else joint 0.
    pub fn hips(&self) -> usize {
        self.names
            .iter()
            .position(|name| name.to_lowercase().contains("hips"))
            .unwrap_or(0)
    }

    /// Whether every OFFSET is zero (as in AMASS files): the skeleton has no bone lengths, so its joint
    /// positions do not move with its rotations.
    pub fn has_no_bone_lengths(&self) -> bool {
        self.offsets.iter().all(|&v| v == 0.0)
    }
}

/// A take: a [`Skeleton`], per-frame local rotations and translations, and the frame time.
#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    /// The skeleton.
    pub skeleton: Skeleton,
    /// Local rotations `(n, J, 4)`, unit quaternions, scalar last.
    pub quaternions: Array3<f64>,
    /// Local translations `(n, J, 3)`: the position channels, the OFFSET on the axes without one.
    pub positions: Array3<f64>,
    /// Seconds per frame (finite, positive).
    pub frame_time: f64,
}

/// The largest `|‖q‖ − 1|` a [`Motion`] accepts (the crate's unit-norm tolerance).
const UNIT_NORM_TOLERANCE: f64 = crate::linearize::UNIT_NORM_TOLERANCE;

impl Motion {
    /// A take from its parts, checked: a valid skeleton, arrays `(n, J, 4)` and `(n, J, 3)` with `n ≥ 1`,
    /// finite unit quaternions and finite translations, a finite positive frame time.
    ///
    /// # Errors
    /// Those of [`Skeleton::validate`]; [`StylewarpError::ShapeMismatch`], [`StylewarpError::EmptyInput`],
    /// [`StylewarpError::InvalidQuaternion`], [`StylewarpError::NonFinite`] and
    /// [`StylewarpError::InvalidParameter`] (the frame time) naming the problem.
    pub fn new(
        skeleton: Skeleton,
        quaternions: Array3<f64>,
        positions: Array3<f64>,
        frame_time: f64,
    ) -> Result<Motion> {
        skeleton.validate()?;
        let (n, n_joints, four) = quaternions.dim();
        if four != 4 || n_joints != skeleton.n_joints() || positions.dim() != (n, n_joints, 3) {
            return Err(StylewarpError::ShapeMismatch(format!(
                "quaternions {:?} and positions {:?} do not fit (n, {}, 4) and (n, {}, 3)",
                quaternions.shape(),
                positions.shape(),
                skeleton.n_joints(),
                skeleton.n_joints()
            )));
        }
        if n == 0 {
            return Err(StylewarpError::EmptyInput { what: "the take" });
        }
        for ((frame, joint), q) in quaternions
            .lanes(NdAxis(2))
            .into_iter()
            .enumerate()
            .map(|(k, q)| ((k / n_joints, k % n_joints), q))
        {
            let norm = q.dot(&q).sqrt();
            if !norm.is_finite() || (norm - 1.0).abs() > UNIT_NORM_TOLERANCE {
                return Err(StylewarpError::InvalidQuaternion {
                    what: "quaternions",
                    frame,
                    joint,
                    problem: format!("has norm {norm}"),
                });
            }
        }
        if let Some(((frame, joint, _), _)) = positions.indexed_iter().find(|(_, v)| !v.is_finite())
        {
            return Err(StylewarpError::NonFinite {
                what: "positions",
                row: frame,
                col: joint,
            });
        }
        if !(frame_time.is_finite() && frame_time > 0.0) {
            return Err(StylewarpError::InvalidParameter {
                name: "frame_time",
                reason: format!("must be a finite positive number of seconds, got {frame_time}"),
            });
        }
        Ok(Motion {
            skeleton,
            quaternions,
            positions,
            frame_time,
        })
    }

    /// The number of frames.
    pub fn n_frames(&self) -> usize {
        self.quaternions.dim().0
    }

    /// The number of joints.
    pub fn n_joints(&self) -> usize {
        self.skeleton.n_joints()
    }

    /// Reads a BVH file.
    ///
    /// # Errors
    /// [`StylewarpError::Io`] when the file cannot be read; those of [`Motion::from_bvh_bytes`].
    pub fn read_bvh(path: impl AsRef<Path>) -> Result<Motion> {
        let path = path.as_ref();
        let data = std::fs::read(path).map_err(|e| io_error(path, &e))?;
        Motion::from_bvh_bytes(&data)
    }

    /// A take from the bytes of a BVH file.
    ///
    /// # Errors
    /// [`StylewarpError::MalformedFile`] naming the line and the problem of a malformed header
    /// ([`crate::bvh_header::parse_header`]) or MOTION data line; those of [`Motion::new`].
    pub fn from_bvh_bytes(data: &[u8]) -> Result<Motion> {
        let (header, offsets, arrays) = read_bvh_bytes(data)?;
        let skeleton = Skeleton {
            names: header.names,
            parents: header.parents,
            offsets,
            channels: header.channels,
            end_sites: header.end_sites,
        };
        Motion::new(
            skeleton,
            arrays.quaternions,
            arrays.positions,
            header.frame_time,
        )
    }

    /// The take as the bytes of a BVH file: the HIERARCHY depth-first (End Sites where their order puts
    /// them, each at the latest in its joint's block), the MOTION block formatted by
    /// [`crate::bvh_motion::format_motion_block`] with its default tolerances, every number in its shortest
    /// round-trip form.
    ///
    /// # Errors
    /// [`StylewarpError::InvalidParameter`] for a joint name that would not read back unchanged (empty, or
    /// with line breaks, tabs or runs of spaces); those of [`crate::bvh_motion::format_motion_block`].
    pub fn to_bvh_bytes(&self) -> Result<Vec<u8>> {
        let (mut text, order) = hierarchy(&self.skeleton)?;
        let joints: Vec<JointLayout> = order
            .iter()
            .map(|&index| JointLayout {
                index,
                name: self.skeleton.names[index].clone(),
                channels: self.skeleton.channels[index].clone(),
            })
            .collect();
        let block = format_motion_block(
            self.quaternions.view(),
            self.positions.view(),
            self.skeleton.offsets.view(),
            &joints,
            &WriteOptions::default(),
        )?;
        text.push_str(&format!(
            "MOTION\nFrames: {}\nFrame Time: {}\n",
            self.n_frames(),
            number(self.frame_time)
        ));
        let mut bytes = text.into_bytes();
        bytes.reserve(block.len());
        for chunk in block.chunks() {
            bytes.extend_from_slice(chunk);
        }
        Ok(bytes)
    }

    /// Writes the take as a BVH file ([`Motion::to_bvh_bytes`]), atomically: into a temporary file in the
    /// same folder that then replaces `path`, so a failure never leaves a truncated file nor destroys the
    /// previous one.
    ///
    /// # Errors
    /// Those of [`Motion::to_bvh_bytes`]; [`StylewarpError::Io`] when the file cannot be written.
    pub fn write_bvh(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let bytes = self.to_bvh_bytes()?;
        let temporary = temporary_path(path);
        let written = std::fs::File::create(&temporary)
            .and_then(|mut file| file.write_all(&bytes).and_then(|()| file.sync_all()))
            .and_then(|()| std::fs::rename(&temporary, path));
        written.map_err(|e| {
            let _ = std::fs::remove_file(&temporary);
            io_error(path, &e)
        })
    }

    /// The take resampled at the fractional frames `times` (one per output frame, in `[0, n − 1]`): each
    /// joint's rotation slerped between the two bracketing frames (shorter arc), translations interpolated
    /// linearly ([`crate::warp`]). The result has this take's skeleton and the given `frame_time` (the
    /// reference's, for a time map onto a reference).
    ///
    /// # Errors
    /// Those of [`crate::warp::warp_frames`] (a time outside the take) and of [`Motion::new`].
    pub fn warped(&self, times: ArrayView1<f64>, frame_time: f64) -> Result<Motion> {
        let dots = bracket_dots(self.quaternions.view(), times)?;
        let theta = dots.mapv(|d| d.abs().min(1.0).acos());
        let (q, p) = warp_frames(
            self.quaternions.view(),
            self.positions.view(),
            times,
            dots.view(),
            theta.view(),
        )?;
        Motion::new(self.skeleton.clone(), q, p, frame_time)
    }

    /// The frames `first..=last` of the take (a span such as [`crate::velocity_align::VelocityMap`]'s).
    ///
    /// # Errors
    /// [`StylewarpError::InvalidParameter`] for an empty or out-of-range span.
    pub fn frames(&self, first: usize, last: usize) -> Result<Motion> {
        if first > last || last >= self.n_frames() {
            return Err(StylewarpError::InvalidParameter {
                name: "span",
                reason: format!(
                    "{first}..={last} is not a span of the {} frames",
                    self.n_frames()
                ),
            });
        }
        let range = ndarray::s![first..=last, .., ..];
        Ok(Motion {
            skeleton: self.skeleton.clone(),
            quaternions: self.quaternions.slice(range).to_owned(),
            positions: self.positions.slice(range).to_owned(),
            frame_time: self.frame_time,
        })
    }

    /// The frame indices `0, 1, …, n − 1` as fractional frames (the identity time map).
    pub fn identity_times(&self) -> Array1<f64> {
        Array1::from_iter((0..self.n_frames()).map(|i| i as f64))
    }
}

/// Reads a BVH file ([`Motion::read_bvh`]).
///
/// # Errors
/// Those of [`Motion::read_bvh`].
pub fn read_bvh(path: impl AsRef<Path>) -> Result<Motion> {
    Motion::read_bvh(path)
}

/// Writes a take as a BVH file ([`Motion::write_bvh`]).
///
/// # Errors
/// Those of [`Motion::write_bvh`].
pub fn write_bvh(motion: &Motion, path: impl AsRef<Path>) -> Result<()> {
    motion.write_bvh(path)
}

/// The I/O error of `path`, naming it.
fn io_error(path: &Path, err: &std::io::Error) -> StylewarpError {
    StylewarpError::Io {
        path: path.display().to_string(),
        problem: err.to_string(),
    }
}

/// A temporary file beside `path` (same folder, so the rename is atomic).
fn temporary_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.tmp", std::process::id()))
}

/// The shortest text that reads back as the same `f64`, without a trailing `.0`.
fn number(value: f64) -> String {
    let mut buffer = zmij::Buffer::new();
    let text = buffer.format_finite(value);
    text.strip_suffix(".0").unwrap_or(text).to_string()
}

/// Checks that a joint name reads back unchanged: non-empty, words separated by single spaces.
fn check_name(name: &str, j: usize) -> Result<()> {
    if name.is_empty() || name.split_whitespace().collect::<Vec<_>>().join(" ") != name {
        return Err(StylewarpError::InvalidParameter {
            name: "names",
            reason: format!(
                "joint {j} is named {name:?}: a BVH joint name cannot be empty or hold line breaks, tabs or runs \
                 of spaces (readers split names into words), so it would not read back unchanged"
            ),
        });
    }
    Ok(())
}

/// The HIERARCHY section's text and the joints in file (depth-first) order, without recursion. End Sites go
/// where the skeleton's `end_sites` order puts them: each as early in its joint's block as that order allows.
fn hierarchy(skeleton: &Skeleton) -> Result<(String, Vec<usize>)> {
    let n = skeleton.n_joints();
    let mut children = vec![Vec::new(); n];
    let mut roots = Vec::new();
    for (j, &p) in skeleton.parents.iter().enumerate() {
        match usize::try_from(p) {
            Ok(p) => children[p].push(j),
            Err(_) => roots.push(j),
        }
    }
    let sites = &skeleton.end_sites;
    let mut sites_of = vec![Vec::new(); n];
    for (k, &(parent, _)) in sites.iter().enumerate() {
        sites_of[parent].push(k);
    }
    let mut emitted = vec![false; sites.len()];
    let mut next_site = 0;
    let mut lines = vec!["HIERARCHY".to_string()];
    let mut order = Vec::with_capacity(n);
    let offset_line = |lines: &mut Vec<String>, pad: &str, offset: [f64; 3]| {
        lines.push(format!("{pad}OFFSET {}", offset.map(number).join(" ")));
    };
    let site = |lines: &mut Vec<String>, emitted: &mut Vec<bool>, k: usize, pad: &str| {
        emitted[k] = true;
        lines.push(format!("{pad}End Site"));
        lines.push(format!("{pad}{{"));
        offset_line(lines, &format!("{pad}\t"), sites[k].1);
        lines.push(format!("{pad}}}"));
    };
    let emit_due = |lines: &mut Vec<String>,
                    emitted: &mut Vec<bool>,
                    next_site: &mut usize,
                    joint: usize,
                    pad: &str| {
        while *next_site < sites.len() && (emitted[*next_site] || sites[*next_site].0 == joint) {
            if !emitted[*next_site] {
                site(lines, emitted, *next_site, pad);
            }
            *next_site += 1;
        }
    };
    // Each stack entry: (joint, depth, index of the next child to open; None before the joint is opened).
    let mut stack: Vec<(usize, usize, Option<usize>)> =
        roots.iter().rev().map(|&r| (r, 0, None)).collect();
    while let Some(&(joint, depth, next_child)) = stack.last() {
        let pad = "\t".repeat(depth);
        let next_child = match next_child {
            Some(k) => k,
            None => {
                order.push(joint);
                let name = &skeleton.names[joint];
                check_name(name, joint)?;
                let keyword = if skeleton.parents[joint] < 0 {
                    "ROOT"
                } else {
                    "JOINT"
                };
                // A name whose last word is "{" must share the line with the opening brace to read back.
                if name.split_whitespace().last() == Some("{") {
                    lines.push(format!("{pad}{keyword} {name} {{"));
                } else {
                    lines.push(format!("{pad}{keyword} {name}"));
                    lines.push(format!("{pad}{{"));
                }
                let o = skeleton.offsets.row(joint);
                offset_line(&mut lines, &format!("{pad}\t"), [o[0], o[1], o[2]]);
                let channels = &skeleton.channels[joint];
                let names: String = channels.iter().map(|c| format!(" {}", c.name())).collect();
                lines.push(format!("{pad}\tCHANNELS {}{names}", channels.len()));
                0
            }
        };
        let inner = format!("{pad}\t");
        if let Some(&child) = children[joint].get(next_child) {
            emit_due(&mut lines, &mut emitted, &mut next_site, joint, &inner);
            stack.last_mut().expect("not empty").2 = Some(next_child + 1);
            stack.push((child, depth + 1, None));
        } else {
            emit_due(&mut lines, &mut emitted, &mut next_site, joint, &inner);
            for &k in &sites_of[joint] {
                if !emitted[k] {
                    site(&mut lines, &mut emitted, k, &inner);
                }
            }
            lines.push(format!("{pad}}}"));
            stack.pop();
        }
    }
    Ok((lines.join("\n") + "\n", order))
}

#[cfg(test)]
mod tests {
    use super::*;

    const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/python/stylewarp/data");

    #[test]
    fn a_take_reads_writes_and_reads_back_the_same() {
        let path = format!("{DATA}/dataset-1_bye_normal_001.bvh");
        let motion = Motion::read_bvh(&path).unwrap();
        assert_eq!(motion.skeleton.parents[0], -1);
        assert!(motion.n_frames() > 10 && motion.n_joints() > 10);
        let dir = std::env::temp_dir().join(format!("stylewarp-motion-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("again.bvh");
        motion.write_bvh(&out).unwrap();
        let again = Motion::read_bvh(&out).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        assert_eq!(again.skeleton, motion.skeleton);
        assert_eq!(again.positions, motion.positions);
        assert_eq!(again.frame_time, motion.frame_time);
        // rotations through Euler angles and back: within rounding (q and −q are one rotation)
        for (a, b) in again
            .quaternions
            .lanes(NdAxis(2))
            .into_iter()
            .zip(motion.quaternions.lanes(NdAxis(2)))
        {
            assert!(a.dot(&b).abs() > 1.0 - 1e-12);
        }
    }

    #[test]
    fn bad_files_are_named_errors() {
        assert!(matches!(
            Motion::read_bvh("/nonexistent/take.bvh"),
            Err(StylewarpError::Io { .. })
        ));
        assert!(matches!(
            Motion::from_bvh_bytes(b"HIERARCHY\nROOT Hips\n"),
            Err(StylewarpError::MalformedFile { line: 2, .. })
        ));
        let bad_line =
            b"HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 1 Zrotation\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\nx\n";
        assert!(matches!(
            Motion::from_bvh_bytes(bad_line),
            Err(StylewarpError::MalformedFile { line: 10, .. })
        ));
    }

    #[test]
    fn warping_at_whole_frames_gives_the_frames_and_halfway_the_midpoint() {
        let motion = Motion::read_bvh(format!("{DATA}/dataset-1_bye_angry_001.bvh")).unwrap();
        let same = motion.warped(motion.identity_times().view(), 0.1).unwrap();
        assert!((&same.positions - &motion.positions)
            .iter()
            .all(|d| d.abs() < 1e-12));
        let half = motion
            .warped(ndarray::array![0.5].view(), motion.frame_time)
            .unwrap();
        let root = |m: &Motion, f: usize| m.positions[[f, 0, 1]];
        assert!((root(&half, 0) - (root(&motion, 0) + root(&motion, 1)) / 2.0).abs() < 1e-12);
        assert!(motion.warped(ndarray::array![-1.0].view(), 0.1).is_err());
    }
}
