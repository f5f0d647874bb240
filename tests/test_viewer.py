"""The HTML viewer (issue 16): the page's data against forward kinematics, its size, the CLI, and the page in a
real headless chromium (skipped, with the reason, where chromium is not installed)."""

from __future__ import annotations

import base64
import importlib.resources
import io
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _browser import Browser, find_chromium

import stylewarp
from stylewarp.kinematics import joint_positions
from stylewarp.warp import warp_motion

PACKAGE_DATA = importlib.resources.files("stylewarp") / "data"


def bye(style: str) -> str:
    return str(PACKAGE_DATA / f"dataset-1_bye_{style}_001.bvh")


def embedded(page: str) -> dict[str, Any]:
    """The JSON the page carries (the script element ``stylewarp-data``)."""
    found = re.search(r'<script type="application/json" id="stylewarp-data">(.*?)</script>', page, re.S)
    assert found, "no embedded data"
    return json.loads(found.group(1))


def positions(take: dict[str, Any], n_joints: int, step: float) -> np.ndarray:
    return np.asarray(take["positions"], dtype=np.float64).reshape(take["frames"], n_joints, 3) * step


@pytest.fixture(scope="module")
def pair() -> stylewarp.MotionAlignment:
    return stylewarp.align(bye("normal"), bye("tired"))


@pytest.fixture(scope="module")
def comparison() -> stylewarp.StyleComparison:
    return stylewarp.compare_styles(bye("normal"), {s: bye(s) for s in ("angry", "old", "tired")})


def test_skeleton_coordinates_are_the_forward_kinematics_of_each_take(pair):
    data = embedded(pair.to_html())
    n_joints = len(data["parents"])
    assert data["parents"] == [int(p) for p in pair.reference.parents]
    step = data["quantum"]
    assert step == pytest.approx(0.1)  # the Bandai skeleton is in cm: 1 mm
    (row,) = data["rows"]
    for take, motion in ((data["reference"], pair.reference), (row["other"], pair.other), (row["warped"], pair.warped)):
        expected = joint_positions(motion)
        assert take["frames"] == len(motion)
        assert take["frame_time"] == pytest.approx(motion.frame_time)
        np.testing.assert_allclose(positions(take, n_joints, step), expected, rtol=0, atol=step / 2 + 1e-9)
    assert row["warped"]["frames"] == len(pair.reference)
    np.testing.assert_allclose(row["time_map"], pair.time_map, atol=0.005 + 1e-9)
    assert np.array_equal(np.asarray(row["path"]).reshape(-1, 2), pair.path)
    np.testing.assert_allclose(row["tempo"], pair.tempo, rtol=5e-3)


def test_facing_direction_is_fitted_per_take_and_puts_the_left_hand_left(pair):
    """Each take's axis is a horizontal unit vector; along it the body's left hand is on the positive side (the
    viewer's right in a front view) in that take's own positions."""
    data = embedded(pair.to_html())
    groups = np.asarray(pair.basis.groups_)
    (row,) = data["rows"]
    for take, motion in ((data["reference"], pair.reference), (row["other"], pair.other)):
        axis = np.asarray(take["axis"])
        assert np.linalg.norm(axis) == pytest.approx(1.0, abs=1e-5)
        xz = joint_positions(motion)[..., [0, 2]] @ axis
        assert xz[:, groups == "left_hand"].mean() > xz[:, groups == "right_hand"].mean()


def test_page_is_self_contained_and_accessible(pair):
    page = pair.to_html(names=("normal", "tired"))
    assert "<title>stylewarp: tired aligned to normal</title>" in page
    assert not re.search(r"(src|href)=\"(?!data:)", page)  # nothing to fetch
    assert "http://" not in page and "https://" not in page
    for label in ('aria-label="Playback"', '<label for="scrub">', 'lang="en"'):
        assert label in page
    assert re.search(r"#0072B2", page) and re.search(r"#D55E00", page)  # Okabe-Ito blue and vermillion


def test_names_cannot_break_out_of_the_page(pair):
    page = pair.to_html(names=("<b>ref</b>", "</script><script>alert(1)</script> @DATA@"))
    assert "<script>alert(1)" not in page and "<b>ref</b>" not in page
    data = embedded(page)
    assert data["reference"]["name"] == "<b>ref</b>"
    assert data["rows"][0]["name"] == "</script><script>alert(1)</script> @DATA@"
    assert page.count('id="stylewarp-data"') == 1


def test_distance_matrix_image_is_the_distance_matrix(comparison):
    """The embedded PNG, decoded with Pillow, is darkest (cividis: dark = near) where scipy's distance matrix
    of the two takes' coordinates is smallest, with reference frame 0 at the bottom."""
    from PIL import Image
    from scipy.spatial.distance import cdist

    pair = comparison.alignments["old"]  # 111 x 141 frames: one pixel per cell (the image is capped at 200)
    data = embedded(pair.to_html())
    image = np.asarray(Image.open(io.BytesIO(base64.b64decode(data["rows"][0]["matrix"]))).convert("RGB"))
    distances = cdist(pair.reference_coords, pair.other_coords)
    assert image.shape == (*distances.shape, 3)
    brightness = image.astype(float).sum(axis=-1)[::-1]
    assert np.corrcoef(brightness.ravel(), distances.ravel())[0, 1] > 0.99


def test_a_300_frame_pair_stays_under_2_mb(tmp_path):
    reference = stylewarp.read_bvh(bye("normal"))
    other = stylewarp.read_bvh(bye("tired"))
    reference = warp_motion(reference, np.linspace(0, len(reference) - 1, 300))
    other = warp_motion(other, np.linspace(0, len(other) - 1, 330))
    result = stylewarp.align(reference, other)
    out = tmp_path / "view.html"
    result.to_html(out)
    size = out.stat().st_size
    print(f"300x330-frame pair: {size} bytes")
    assert size < 2_000_000
    data = embedded(out.read_text())
    assert data["reference"]["frames"] == 300 and data["rows"][0]["other"]["frames"] == 330


def test_comparison_page_has_one_row_per_take_and_the_table(comparison, tmp_path):
    out = tmp_path / "report.html"
    comparison.to_html(out)
    page = out.read_text()
    data = embedded(page)
    assert [r["name"] for r in data["rows"]] == ["angry", "old", "tired"]
    for row in data["rows"]:
        result = comparison.alignments[row["name"]]
        n_joints = len(data["parents"])
        np.testing.assert_allclose(
            positions(row["warped"], n_joints, data["quantum"]),
            joint_positions(result.warped),
            rtol=0,
            atol=data["quantum"] / 2 + 1e-9,
        )
    assert "<table>" in page and "<caption>Timing against dataset-1_bye_normal_001</caption>" in page
    reference = stylewarp.read_bvh(bye("normal"))
    ratios = [
        f"{len(stylewarp.read_bvh(bye(s))) * stylewarp.read_bvh(bye(s)).frame_time / reference.duration:.2f}"
        for s in ("angry", "old", "tired")
    ]
    assert '<th scope="col">take</th><th scope="col">angry</th><th scope="col">old</th>' in page
    assert '<tr><th scope="row">duration ratio</th>' + "".join(f"<td>{r}</td>" for r in ratios) + "</tr>" in page


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "stylewarp.cli", *args], capture_output=True, text=True, cwd=cwd, check=False
    )


@pytest.mark.slow
def test_cli_view_writes_the_page(tmp_path):
    out = tmp_path / "view.html"
    proc = run_cli("view", bye("normal"), bye("old"), "--method", "adaptive", "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert f"wrote {out}" in proc.stdout
    data = embedded(out.read_text())
    assert data["reference"]["name"] == "dataset-1_bye_normal_001"
    assert data["rows"][0]["other"]["frames"] == 141


@pytest.mark.slow
def test_cli_view_refuses_a_bad_output_before_aligning(tmp_path):
    proc = run_cli("view", bye("normal"), bye("old"), "--out", str(tmp_path / "missing" / "v.html"))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "does not exist" in proc.stderr
    proc = run_cli("view", bye("normal"), bye("old"))
    assert proc.returncode == 2 and "--out" in proc.stderr


@pytest.mark.slow
def test_compare_writes_report_html(tmp_path):
    proc = run_cli("compare", bye("normal"), bye("angry"), "--out-dir", str(tmp_path), "--quiet")
    assert proc.returncode == 0, proc.stderr
    assert [r["name"] for r in embedded((tmp_path / "report.html").read_text())["rows"]] == ["dataset-1_bye_angry_001"]


# ------------------------------------------------------------------------------------------- real browser
CHROMIUM = find_chromium()
if CHROMIUM is None and os.environ.get("STYLEWARP_REQUIRE_CHROMIUM"):  # CI: a missing browser is a failure
    raise RuntimeError("STYLEWARP_REQUIRE_CHROMIUM is set but chromium is not on PATH")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium is not installed (apt-get install chromium); CI installs it"
)


def _image(png: bytes) -> np.ndarray:
    from PIL import Image

    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int16)


def _crop(image: np.ndarray, rect: dict[str, float]) -> np.ndarray:
    x, y, w, h = (int(round(rect[k])) for k in ("x", "y", "width", "height"))
    return image[y + 1 : y + h - 1, x + 1 : x + w - 1]  # inside the border


def _go_to(browser: Browser, frame: int) -> None:
    browser.press("Home")
    for _ in range(frame // 10):
        browser.press("ArrowRight", shift=True)
    for _ in range(frame % 10):
        browser.press("ArrowRight")


@pytest.mark.slow
@needs_chromium
@pytest.mark.parametrize("page_kind", ["pair", "comparison"])
def test_page_plays_and_steps_in_headless_chromium(page_kind, pair, comparison, tmp_path):
    page = tmp_path / f"{page_kind}.html"
    if page_kind == "pair":
        pair.to_html(page, names=("normal", "tired"))
        n_rows = 1
    else:
        comparison.to_html(page)
        n_rows = 3
    keep = os.environ.get("STYLEWARP_SCREENSHOTS")
    assert CHROMIUM is not None
    browser = Browser(CHROMIUM)
    try:
        browser.open(page.resolve().as_uri())
        viewer = "window.stylewarpViewer"
        assert browser.evaluate(f"{viewer}.playing") is True  # autoplay
        frames = browser.evaluate(f"{viewer}.frames")
        assert frames >= len(pair.reference)
        rects = browser.evaluate(
            "Array.from(document.querySelectorAll('canvas')).map(c => {const r = c.getBoundingClientRect();"
            " return {x: r.x, y: r.y, width: r.width, height: r.height, kind: c.dataset.kind || 'plot'}; })"
        )
        assert len(rects) == 5 * n_rows
        skeletons = [r for r in rects if r["kind"] != "plot"]
        assert [r["kind"] for r in skeletons] == ["reference", "other", "warped"] * n_rows
        shots = {}
        for frame in (0, frames // 2, frames - 1):
            _go_to(browser, frame)
            assert browser.evaluate(f"{viewer}.frame") == frame
            assert browser.evaluate(f"{viewer}.playing") is False
            png = browser.screenshot()
            if keep:
                Path(keep, f"{page_kind}_frame{frame}.png").write_bytes(png)
            shots[frame] = _image(png)
        browser.press(" ")
        assert browser.evaluate(f"{viewer}.playing") is True
        browser.evaluate("document.getElementById('play').focus()")
        browser.press(" ")  # space on the focused play button toggles once, not twice
        assert browser.evaluate(f"{viewer}.playing") is False
        browser.press(" ")
        start = browser.evaluate(f"{viewer}.frame")
        browser.evaluate("new Promise(done => setTimeout(done, 400))")
        assert browser.evaluate(f"{viewer}.frame") != start  # it plays in real time
        browser.press("ArrowUp")
        assert browser.evaluate(f"{viewer}.speed") == 2
        errors = browser.console_errors()
    finally:
        browser.close()
    assert errors == []
    background = np.array([255, 255, 255])
    first, middle, last = (shots[k] for k in sorted(shots))
    for rect in rects:
        crops = [_crop(shot, rect) for shot in (first, middle, last)]
        for crop in crops:  # something is drawn: not the blank background
            assert np.count_nonzero(np.any(crop != background, axis=-1)) > 100, rect
        # the pose (or the cursor) moves between frames 0, middle and last
        changed = [np.count_nonzero(np.any(a != b, axis=-1)) for a, b in ((crops[0], crops[1]), (crops[1], crops[2]))]
        assert min(changed) > 20, (rect, changed)
