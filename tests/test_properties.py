"""Property tests: every public numeric entry point, on random shapes, dtypes, strides and extreme values,
either returns a valid result or raises a ``stylewarp.StylewarpError`` — never another exception, a panic or
a silent NaN."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import stylewarp

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, -1e300, 1.7e308, 5e-324]),
)
DTYPES = st.sampled_from([np.float64, np.float32, np.int32, np.int64, np.uint8, np.bool_])


@st.composite
def series(draw, max_frames: int = 12, max_features: int = 3):
    dtype = draw(DTYPES)
    shape = draw(
        st.one_of(
            hnp.array_shapes(min_dims=1, max_dims=2, min_side=0, max_side=max_frames),
            st.tuples(st.integers(0, max_frames), st.integers(0, max_features)),
        )
    )
    if dtype is np.float32:
        elements = st.floats(allow_nan=True, allow_infinity=True, width=32)
    elif np.dtype(dtype).kind == "f":
        elements = VALUES
    elif dtype is np.bool_:
        elements = st.booleans()
    else:
        info = np.iinfo(dtype)
        elements = st.integers(int(info.min), int(info.max))
    arr = draw(hnp.arrays(dtype, shape, elements=elements))
    if draw(st.booleans()) and arr.ndim == 2 and arr.shape[1] > 1:
        arr = np.asfortranarray(arr)[:, ::-1]  # a non-contiguous, reversed view
    return arr


def check_alignment(a, x, y) -> None:
    n = len(np.asarray(x))
    m = len(np.asarray(y))
    path = a.path
    assert path.dtype == np.int64 and tuple(path[0]) == (0, 0) and tuple(path[-1]) == (n - 1, m - 1)
    steps = np.diff(path, axis=0)
    assert np.all((steps >= 0) & (steps <= 1)) and np.all(steps.sum(axis=1) >= 1)
    assert np.isfinite(a.cost) and np.isfinite(a.distance) and a.cost >= 0


ALIGNERS = [
    lambda x, y: stylewarp.dtw(x, y),
    lambda x, y: stylewarp.dtw(x, y, band=1),
    lambda x, y: stylewarp.dtw(x, y, max_run=2),
    lambda x, y: stylewarp.dtw(x, y, slope_weight=2.0, slope_weight_mode="accumulated"),
    lambda x, y: stylewarp.fastdtw(x, y, radius=1),
    lambda x, y: stylewarp.adaptive_dtw(x, y, radius=2),
    lambda x, y: stylewarp.Adaptive.paper(radius=2).align(x, y),
    lambda x, y: stylewarp.align_batch([x], [y], "adaptive")[0],
]


@pytest.mark.parametrize("align", ALIGNERS)
@SETTINGS
@given(x=series(), y=series())
def test_aligners_return_a_valid_path_or_a_stylewarp_error(align, x, y):
    try:
        a = align(x, y)
    except stylewarp.StylewarpError:
        return
    check_alignment(a, x, y)


@SETTINGS
@given(
    q=hnp.arrays(np.float64, hnp.array_shapes(min_dims=1, max_dims=4, max_side=5), elements=VALUES),
)
def test_linearize_returns_finite_features_or_a_stylewarp_error(q):
    try:
        features, means = stylewarp.linearize(q)
    except stylewarp.StylewarpError:
        return
    assert np.all(np.isfinite(features)) and np.all(np.isfinite(means))
    back = stylewarp.delinearize(features, means)
    assert back.shape == q.shape and np.allclose(np.linalg.norm(back, axis=-1), 1.0)


@SETTINGS
@given(
    features=hnp.arrays(np.float64, st.tuples(st.integers(0, 4), st.sampled_from([0, 3, 6])), elements=VALUES),
)
def test_delinearize_returns_unit_quaternions_or_a_stylewarp_error(features):
    means = np.tile([0.0, 0.0, 0.0, 1.0], (features.shape[1] // 3, 1))
    try:
        q = stylewarp.delinearize(features, means)
    except stylewarp.StylewarpError:
        return
    assert np.all(np.isfinite(q)), "delinearize returned non-finite quaternions without an error"
    assert np.allclose(np.linalg.norm(q, axis=-1), 1.0)


@SETTINGS
@given(
    path=hnp.arrays(np.int64, st.tuples(st.integers(0, 8), st.sampled_from([1, 2, 3])), elements=st.integers(-2, 6)),
    n=st.integers(-1, 8),
    m=st.integers(-1, 8),
)
def test_time_maps_of_arbitrary_paths_are_valid_or_refused(path, n, m):
    try:
        tau = stylewarp.warp.time_map_from_path(path, n if n >= 0 else None, m if m >= 0 else None)
    except stylewarp.StylewarpError:
        return
    assert np.all(np.diff(tau) >= 0) and tau[0] >= 0 and np.all(np.isfinite(tau))
