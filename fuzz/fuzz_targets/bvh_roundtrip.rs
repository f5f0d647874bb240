//! The whole BVH round trip on arbitrary bytes: header (`parse_header`) → MOTION block
//! (`read_motion_block`) → written again (`format_motion_block`) → read again. Every step returns `Ok` or an
//! error, never a panic; what is read back holds the same rotations (to rounding) and the same translations;
//! the file's numbers printed again (`reformat_number_table`, what `write_bvh` prints for a take read and
//! written unchanged) read back to the same bits, and reprinting the writer's output gives the same bytes
//! (so `write(read(write(m))) == write(m)`).
#![no_main]

use libfuzzer_sys::fuzz_target;
use ndarray::Array2;
use stylewarp::bvh_header::parse_header;
use stylewarp::bvh_motion::{
    format_motion_block, reformat_number_table, JointLayout, WriteOptions,
};
use stylewarp::bvh_read::read_motion_block;

fuzz_target!(|data: &[u8]| {
    let Ok(header) = parse_header(data) else {
        return;
    };
    let n_joints = header.names.len();
    let offsets = Array2::from_shape_fn((n_joints, 3), |(j, k)| header.offsets[j][k]);
    let Ok(motion) = read_motion_block(
        &data[header.data_start..],
        header.first_data_line,
        header.n_frames,
        &header.channels,
        offsets.view(),
    ) else {
        return;
    };
    let joints: Vec<JointLayout> = (0..n_joints)
        .map(|index| JointLayout {
            index,
            name: header.names[index].clone(),
            channels: header.channels[index].clone(),
        })
        .collect();
    // Every rotation read from angles is representable by its own channels: the default tolerance holds.
    let options = WriteOptions::default();
    let write = |q: &ndarray::Array3<f64>, p: &ndarray::Array3<f64>| {
        format_motion_block(q.view(), p.view(), offsets.view(), &joints, &options)
    };
    let Ok(first) = write(&motion.quaternions, &motion.positions) else {
        // A joint without channels at all, or a rotation a joint's channels cannot hold (e.g. huge angles
        // of a one-channel joint are fine; only zero channels in the whole file is refused).
        return;
    };
    let text = first.to_vec();
    let back = read_motion_block(&text, 1, header.n_frames, &header.channels, offsets.view())
        .expect("the writer's output reads back");
    let n = motion.quaternions.len() / 4;
    let qa = motion.quaternions.as_slice().unwrap();
    let qb = back.quaternions.as_slice().unwrap();
    for k in 0..n {
        let dot: f64 = (0..4).map(|c| qa[4 * k + c] * qb[4 * k + c]).sum();
        assert!(dot.abs() > 1.0 - 1e-9, "rotation {k} changed: {dot}");
    }
    for (a, b) in motion.positions.iter().zip(back.positions.iter()) {
        assert_eq!(a.to_bits(), b.to_bits(), "a translation changed");
    }
    let n_cols: usize = header.channels.iter().map(Vec::len).sum();
    let again = reformat_number_table(&text, 1, header.n_frames, n_cols)
        .expect("the writer's output reprints");
    assert_eq!(again, text, "reprinting the writer's output changed it");
    // The file's own numbers printed again read back to the same arrays, bit for bit.
    let block = &data[header.data_start..];
    let reprinted = reformat_number_table(block, header.first_data_line, header.n_frames, n_cols)
        .expect("a block that was read reprints");
    let same = read_motion_block(
        &reprinted,
        1,
        header.n_frames,
        &header.channels,
        offsets.view(),
    )
    .expect("the reprinted block reads back");
    for (a, b) in motion.quaternions.iter().zip(same.quaternions.iter()) {
        assert_eq!(a.to_bits(), b.to_bits(), "a reprinted rotation changed");
    }
    for (a, b) in motion.positions.iter().zip(same.positions.iter()) {
        assert_eq!(a.to_bits(), b.to_bits(), "a reprinted translation changed");
    }
});
