//! Aligns two BVH takes end to end with the default method (`VelocityParams::default()`), with no Python:
//! reads both files, aligns the other take to the reference, and writes the other take warped onto the
//! reference's timeline.
//!
//! `cargo run --release --example align_bvh -- REFERENCE.bvh OTHER.bvh [OUT.bvh]`
//!
//! With no arguments it aligns two takes of the repository (the right-hand wave of Bandai Namco's dataset 2,
//! normal_002 against exhausted_001, in `tests/data/bandai`) and writes into a temporary directory.

use std::path::PathBuf;
use std::time::Instant;

use ndarray::ArrayView1;
use stylewarp::{velocity_align, Motion, VelocityParams};

fn main() -> stylewarp::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/bandai");
    let (reference_path, other_path, out_path) = match args.as_slice() {
        [] => {
            let dir =
                std::env::temp_dir().join(format!("stylewarp-align-bvh-{}", std::process::id()));
            std::fs::create_dir_all(&dir).map_err(|e| stylewarp::StylewarpError::Io {
                path: dir.display().to_string(),
                problem: e.to_string(),
            })?;
            (
                data.join("dataset-2_wave-right-hand_normal_002.bvh"),
                data.join("dataset-2_wave-right-hand_exhausted_001.bvh"),
                dir.join("exhausted_on_normal.bvh"),
            )
        }
        [reference, other] => (
            PathBuf::from(reference),
            PathBuf::from(other),
            PathBuf::from("warped.bvh"),
        ),
        [reference, other, out] => (
            PathBuf::from(reference),
            PathBuf::from(other),
            PathBuf::from(out),
        ),
        _ => {
            eprintln!("usage: align_bvh [REFERENCE.bvh OTHER.bvh [OUT.bvh]]");
            std::process::exit(2);
        }
    };
    let start = Instant::now();
    let reference = Motion::read_bvh(&reference_path)?;
    let other = Motion::read_bvh(&other_path)?;
    let map = velocity_align(&VelocityParams::default(), &reference, &other, None)?;
    let warped = other.warped(ArrayView1::from(&map.time_map), reference.frame_time)?;
    let elapsed = start.elapsed();
    warped.write_bvh(&out_path)?;
    println!(
        "{} ({} frames) <- {} ({} frames): aligned spans {:?} and {:?}, velocity DTW cost {:.3}",
        reference_path.display(),
        reference.n_frames(),
        other_path.display(),
        other.n_frames(),
        map.reference_span,
        map.other_span,
        map.cost
    );
    println!(
        "read, align and warp: {:.3} ms; wrote {} ({} frames)",
        elapsed.as_secs_f64() * 1e3,
        out_path.display(),
        warped.n_frames()
    );
    Ok(())
}
