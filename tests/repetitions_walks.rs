//! `Method::Repetitions` end to end on two BVH walks read with `motion::read_bvh`: a normal walk against a
//! happy one whose number of steps differs. The other take's cycles are found in its linearized rotations (the
//! Rust pose series; the Python package uses the eigenposture coordinates of a basis fitted on the take).

use ndarray::Array2;
use stylewarp::control::RunControl;
use stylewarp::linearize::linearize;
use stylewarp::motion::read_bvh;
use stylewarp::repetitions::{path_segments, repetitions_align};
use stylewarp::{Method, RepetitionParams};

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");

#[test]
fn two_bvh_walks_align_with_jumps_only_between_cycles() {
    let reference = read_bvh(format!("{DATA}/dataset-1_walk_normal_001.bvh")).unwrap();
    let other = read_bvh(format!("{DATA}/dataset-1_walk_happy_002.bvh")).unwrap();
    let (n, m) = (reference.n_frames(), other.n_frames());
    let (coords, _) = linearize(other.quaternions.view(), None).unwrap();
    let params = RepetitionParams::default();
    let map = repetitions_align(
        &params,
        &reference,
        &other,
        coords.view(),
        &RunControl::default(),
    )
    .unwrap();

    // a stride (two steps) of a walk lasts about a second (the period of the feet's own swing)
    let cycles = &map.cycles;
    assert!(cycles.found(), "{}", cycles.reason);
    let stride = cycles.period * other.frame_time;
    assert!((0.8..1.4).contains(&stride), "stride of {stride} s");
    assert!(cycles.len() >= 2);

    // the path covers both takes from corner to corner, the time map stays inside the other take
    assert_eq!(map.path[0], (0, 0));
    assert_eq!(map.path[map.path.len() - 1], (n - 1, m - 1));
    assert_eq!(map.time_map.len(), n);
    assert!(map
        .time_map
        .iter()
        .all(|&t| (0.0..=(m - 1) as f64).contains(&t)));
    // every reference frame appears, in order
    let rows: Vec<usize> = map.path.iter().map(|c| c.0).collect();
    assert!(rows.windows(2).all(|w| w[1] == w[0] || w[1] == w[0] + 1));

    // JumpDTW jumps only from the end of a cycle to the start of one (in the other take's frames)
    let b = &cycles.boundaries;
    for (row, from, to) in map.jumps() {
        assert!(
            b.contains(&to),
            "a jump at reference frame {row} lands on frame {to}, no cycle start"
        );
        assert!(
            b.contains(&(from + 1)),
            "a jump at reference frame {row} leaves frame {from}, no cycle end"
        );
    }
    // between the jumps the time map is monotone
    let mut start = 0;
    for piece in path_segments(&map.path) {
        let (first, last) = (piece[0].0, piece[piece.len() - 1].0);
        let tau = &map.time_map[first.max(start)..=last];
        assert!(tau.windows(2).all(|w| w[1] >= w[0] - 1e-12));
        start = last + 1;
    }
}

#[test]
fn method_repetitions_on_series_skips_an_extra_cycle() {
    // y is x with two more cycles of the same pattern: the path must skip (or the other take repeat) whole
    // cycles, and the method's time map lands each reference frame on the same phase of y's pattern
    let period = 20usize;
    let pattern = |t: usize, k: usize| {
        let phase = (t % period) as f64 / period as f64 * std::f64::consts::TAU;
        (phase + k as f64).sin() + 0.3 * (2.0 * phase).cos()
    };
    let x = Array2::from_shape_fn((6 * period, 2), |(t, k)| pattern(t, k));
    let y = Array2::from_shape_fn((8 * period, 2), |(t, k)| pattern(t, k));
    let method = Method::Repetitions(RepetitionParams {
        rest_share: 0.0,
        ..RepetitionParams::default()
    });
    let alignment = method.align(x.view(), y.view()).unwrap();
    let path = &alignment.path;
    // inside the pattern the frames match phase for phase: a distance near zero along the path
    let inner: Vec<&(usize, usize)> = path
        .iter()
        .filter(|(i, _)| *i >= period && *i < 5 * period)
        .collect();
    let same_phase = inner
        .iter()
        .filter(|(i, j)| i % period == j % period)
        .count();
    assert!(
        same_phase as f64 >= 0.9 * inner.len() as f64,
        "{same_phase} of {}",
        inner.len()
    );
    assert_eq!(method.name(), "repetitions");
}
