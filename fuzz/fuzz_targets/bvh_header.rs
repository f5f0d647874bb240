//! `bvh_header::parse_header` on arbitrary bytes: an error with a message, or a header whose parts fit
//! together — never a panic, an abort or an allocation beyond the file's own size.
#![no_main]

use libfuzzer_sys::fuzz_target;
use stylewarp::bvh_header::{parse_header, MAX_JOINT_FRAMES};

fuzz_target!(|data: &[u8]| {
    let header = match parse_header(data) {
        Ok(header) => header,
        Err(err) => {
            assert!(!err.to_string().is_empty());
            return;
        }
    };
    let n_joints = header.names.len();
    assert!(n_joints > 0);
    assert_eq!(header.parents.len(), n_joints);
    assert_eq!(header.offsets.len(), n_joints);
    assert_eq!(header.channels.len(), n_joints);
    for (joint, &parent) in header.parents.iter().enumerate() {
        // a parent comes before its children (file order), roots have -1
        assert!(
            parent == -1 || (0..joint as i64).contains(&parent),
            "{parent} {joint}"
        );
    }
    for &(parent, offset) in &header.end_sites {
        assert!(parent < n_joints && offset.iter().all(|v| v.is_finite()));
    }
    assert!(header.offsets.iter().flatten().all(|v| v.is_finite()));
    assert!(header.n_frames >= 1);
    assert!((header.n_frames as u64).saturating_mul(n_joints as u64) <= MAX_JOINT_FRAMES);
    assert!(
        (1e-6..=10.0).contains(&header.frame_time),
        "{}",
        header.frame_time
    );
    assert!(header.data_start <= data.len());
    assert!(header.first_data_line >= 1);
});
