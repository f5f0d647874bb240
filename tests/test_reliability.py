"""Reliability of the aligners (issue 10): the memory guard, allocation failures, Ctrl-C and overflow."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Iterator

import numpy as np
import pytest

import stylewarp

# A process started in the background (`command &` in a script, as a CI runner may start the tests) inherits
# SIGINT ignored, and Python then installs no KeyboardInterrupt handler at all; the children restore the one
# that every interactive session has, so that the Ctrl-C tests test the library, not how pytest was started.
_INTERACTIVE_SIGINT = "import signal\nsignal.signal(signal.SIGINT, signal.default_int_handler)\n"


_CHILDREN: list[subprocess.Popen[str]] = []


@pytest.fixture(autouse=True)
def _no_child_outlives_its_test() -> Iterator[None]:
    """Kills the test's children that are still running when it ends (a failed Ctrl-C test left its child
    looping, and the next tests' timings with it)."""
    yield
    while _CHILDREN:
        child = _CHILDREN.pop()
        if child.poll() is None:
            child.kill()
            child.wait()


def _child(code: str) -> subprocess.Popen[str]:
    """A Python child running ``code`` with this interpreter (and so this stylewarp), with Python's own
    SIGINT handler; killed when the test ends if it still runs."""
    child = subprocess.Popen(
        [sys.executable, "-c", _INTERACTIVE_SIGINT + textwrap.dedent(code)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    _CHILDREN.append(child)
    return child


def test_a_full_matrix_beyond_the_memory_limit_is_refused_at_once() -> None:
    # 200 000² codes are 37 GiB; even the low-memory programme needs more than 10 MiB.
    x = np.zeros((200_000, 3))
    start = time.perf_counter()
    with pytest.raises(stylewarp.InvalidInputError) as info:
        stylewarp.dtw(x, x, memory_limit=10 * 2**20)
    assert time.perf_counter() - start < 1.0
    message = str(info.value)
    for needle in (
        "in low memory",
        "full-matrix traceback would need 37.3 GiB",
        "memory limit of 10.0 MiB",
        "band=",
        "fastdtw",
        "adaptive_dtw",
        "memory_limit",
    ):
        assert needle in message, message
    with pytest.raises(stylewarp.InvalidInputError, match="pair 0: .*memory limit"):
        stylewarp.align_batch([x], [x], "dtw", memory_limit=10 * 2**20)


@pytest.mark.parametrize(
    "options",
    [
        {},
        {"band": 40},
        {"slope_weight": 2.0},
        {"slope_weight": 1.5, "slope_weight_mode": "accumulated"},
        {"max_run": 2},
        {"max_run": 3, "band": 60},
    ],
)
def test_above_the_memory_limit_the_low_memory_path_equals_the_full_matrix_one(options: dict) -> None:
    # Small integers in 2-D: many equal distances, so ties in the minima; odd sizes. The full traceback needs
    # at least one byte per cell (1 499 × 1 201 = 1.8 MB), so 1 MB forces the low-memory programme.
    rng = np.random.default_rng(15)
    x = rng.integers(0, 3, size=(1499, 2)).astype(float)
    y = rng.integers(0, 3, size=(1201, 2)).astype(float)
    full = stylewarp.dtw(x, y, **options)
    low = stylewarp.dtw(x, y, memory_limit=10**6, **options)
    np.testing.assert_array_equal(low.path, full.path)
    assert low.cost == full.cost and low.distance == full.distance
    method = stylewarp.Dtw(**options)
    again = method.align(x, y, memory_limit=10**6)
    np.testing.assert_array_equal(again.path, full.path)
    # An explicit window takes the same route.
    lo = np.zeros(len(x), dtype=np.int64)
    hi = np.full(len(x), len(y) - 1, dtype=np.int64)
    if not options:
        windowed = stylewarp.dtw(x, y, window=(lo, hi), memory_limit=10**6)
        np.testing.assert_array_equal(windowed.path, full.path)


def test_the_memory_limit_is_settable_per_call() -> None:
    t = np.linspace(0, 6, 300)
    x, y = np.sin(t), np.sin(t**1.1)
    with pytest.raises(stylewarp.InvalidInputError, match="above the memory limit of 10.0 KiB"):
        stylewarp.dtw(x, y, memory_limit=10_240)
    a = stylewarp.dtw(x, y, memory_limit=10**6)
    assert a.cost == pytest.approx(stylewarp.dtw(x, y).cost)
    assert len(stylewarp.align_batch([x], [y], "dtw", memory_limit=10**6)) == 1
    with pytest.raises(stylewarp.InvalidInputError, match="memory_limit"):
        stylewarp.dtw(x, y, memory_limit=-1)


def test_an_allocation_refused_by_the_system_is_an_error_not_an_abort() -> None:
    # Under a 3 GB address-space limit, a 60 000² full DTW (3.6 GB of codes) within a raised budget: the
    # allocation fails, and the process gets a StylewarpError instead of dying with SIGABRT.
    child = _child(
        """
        import resource
        resource.setrlimit(resource.RLIMIT_AS, (3 * 10**9, 3 * 10**9))
        import numpy as np, stylewarp
        x = np.zeros((60_000, 3))
        try:
            stylewarp.dtw(x, x, memory_limit=10**11)
        except stylewarp.StylewarpError as exc:
            print(type(exc).__name__, exc)
        """
    )
    out, err = child.communicate(timeout=60)
    assert child.returncode == 0, (child.returncode, err)
    assert out.startswith("InvalidInputError the system could not allocate"), out
    assert "band=" in out


def test_ctrl_c_interrupts_a_long_dtw_quickly() -> None:
    # 50 000² classic DTW takes tens of seconds; SIGINT after 1 s must end it with KeyboardInterrupt at once.
    child = _child(
        """
        import sys, time
        import numpy as np, stylewarp
        rng = np.random.default_rng(0)
        x, y = rng.standard_normal((50_000, 3)), rng.standard_normal((50_000, 3))
        print("ready", flush=True)
        try:
            stylewarp.dtw(x, y, memory_limit=4 * 10**9)
        except KeyboardInterrupt:
            print("interrupted", time.perf_counter(), flush=True)
            sys.exit(3)
        print("finished", flush=True)
        """
    )
    assert child.stdout is not None
    assert child.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    child.send_signal(signal.SIGINT)
    sent = time.perf_counter()
    out, err = child.communicate(timeout=30)
    latency = time.perf_counter() - sent
    assert child.returncode == 3, (out, err)
    assert out.startswith("interrupted"), out
    # The interrupt itself is seen within 0.2 s (a 50 ms poll and one strip of rows); the process' exit
    # (freeing 2.5 GB) adds a little.
    assert float(out.split()[1]) - sent < 0.2 + 0.05, out
    assert latency < 1.0, latency


@pytest.mark.parametrize(
    "call",
    [
        "stylewarp.align_batch([x] * 4, [y] * 4, 'dtw', threads=2, memory_limit=2 * 10**9)",
        "stylewarp.adaptive_dtw(x, y, compensation_passes=100)",
    ],
)
def test_ctrl_c_interrupts_batches_and_compensation(call: str) -> None:
    # The call is repeated until the signal comes, so that it is always interrupted mid-call however fast
    # the machine.
    child = _child(
        f"""
        import sys, time
        import numpy as np, stylewarp
        rng = np.random.default_rng(0)
        x, y = rng.standard_normal((30_000, 3)), rng.standard_normal((30_000, 3))
        print("ready", flush=True)
        try:
            while True:
                {call}
        except KeyboardInterrupt:
            print("interrupted", time.perf_counter(), flush=True)
            sys.exit(3)
        """
    )
    assert child.stdout is not None
    assert child.stdout.readline().strip() == "ready"
    time.sleep(1.0)
    child.send_signal(signal.SIGINT)
    sent = time.perf_counter()
    out, err = child.communicate(timeout=30)
    assert child.returncode == 3, (out, err)
    assert float(out.split()[1]) - sent < 0.25, out


def test_compensation_passes_are_bounded() -> None:
    x = np.sin(np.linspace(0, 6, 50))
    with pytest.raises(stylewarp.InvalidInputError, match="at most 100"):
        stylewarp.adaptive_dtw(x, x, compensation_passes=101)


def test_magnitudes_that_overflow_inside_are_scaled_or_named() -> None:
    t = np.linspace(0, 6, 200)
    x, y = np.sin(t), np.sin(t**1.1)
    for align in (stylewarp.dtw, stylewarp.fastdtw, stylewarp.adaptive_dtw):
        want = align(x, y)
        got = align(x * 1e160, y * 1e160)
        np.testing.assert_array_equal(got.path, want.path)
        assert got.cost / 1e160 == pytest.approx(want.cost, rel=1e-12)
    big = np.where(np.arange(40) % 2 == 0, 1.7e308, -1.7e308)
    with pytest.raises(stylewarp.InvalidInputError, match="overflow"):
        stylewarp.fastdtw(big, big[1:])


def test_huge_rotation_vectors_delinearize_to_unit_quaternions() -> None:
    features = np.array([[1e300, -1e300, 3e299]])
    q = stylewarp.delinearize(features, np.array([[0.0, 0.0, 0.0, 1.0]]))
    assert np.isfinite(q).all()
    assert np.linalg.norm(q, axis=-1) == pytest.approx(1.0)


def test_max_run_past_32768_frames_equals_classic_dtw() -> None:
    n = 32_769
    rng = np.random.default_rng(1)
    x, y = rng.standard_normal(n), rng.standard_normal(n)
    classic = stylewarp.dtw(x, y, band=2)
    limited = stylewarp.dtw(x, y, band=2, max_run=10**6)
    assert limited.cost == pytest.approx(classic.cost, rel=1e-12)
