"""The ``stylewarp`` command line, run as a subprocess: exit codes, files written, and one-line errors."""

from __future__ import annotations

import importlib.resources
import json
import subprocess
import sys
from pathlib import Path

import pytest

import stylewarp

#: Every test here starts the CLI in a subprocess: `pytest -m "not slow"` leaves them out.
pytestmark = pytest.mark.slow

PACKAGE_DATA = importlib.resources.files("stylewarp") / "data"
PNG = b"\x89PNG\r\n\x1a\n"


def bye(style: str) -> str:
    return str(PACKAGE_DATA / f"dataset-1_bye_{style}_001.bvh")


def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "stylewarp.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=120
    )


def assert_one_line_error(proc: subprocess.CompletedProcess, code: int, *fragments: str) -> None:
    assert proc.returncode == code, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("stylewarp: error: "), proc.stderr
    assert "Traceback" not in proc.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


def test_help_everywhere():
    for args in ([], ["align"], ["view"], ["compare"], ["demo"], ["annotate"], ["retime"], ["blend"]):
        proc = run(*args, "--help")
        assert proc.returncode == 0 and "usage: stylewarp" in proc.stdout


def test_align_writes_the_warped_take_figures_and_json(tmp_path):
    out, fig, poses, result = (tmp_path / n for n in ("warped.bvh", "fig.png", "poses.png", "result.json"))
    proc = run(
        "align",
        bye("normal"),
        bye("old"),
        "--method",
        "adaptive",
        "--radius",
        "8",
        "--max-run",
        "2",
        "--out",
        str(out),
        "--plot",
        str(fig),
        "--poses",
        str(poses),
        "--json",
        str(result),
    )
    assert proc.returncode == 0, proc.stderr
    assert "longest run" in proc.stdout and "duration ratio 1.270" in proc.stdout and str(out) in proc.stdout
    assert fig.read_bytes()[:8] == PNG and poses.read_bytes()[:8] == PNG
    data = json.loads(result.read_text())
    assert {
        "method",
        "cost",
        "distance",
        "longest_run",
        "duration_ratio",
        "time_map",
        "tempo",
        "path",
        "residual_shares",
    } <= set(data)
    assert stylewarp.method_from_dict(data["method"]) == stylewarp.Adaptive(radius=8, max_run=2)
    assert data["longest_run"] <= 2
    warped = stylewarp.read_bvh(out)
    assert len(warped) == 111 and len(data["time_map"]) == 111


def test_compare_writes_report_figures_and_warped_takes(tmp_path):
    proc = run(
        "compare",
        bye("normal"),
        bye("angry"),
        bye("old"),
        "--out-dir",
        str(tmp_path / "out"),
        "--threads",
        "2",
        "--method",
        "fastdtw",
        "--radius",
        "4",
    )
    assert proc.returncode == 0, proc.stderr
    out = tmp_path / "out"
    report = json.loads((out / "report.json").read_text())
    assert [t["take"] for t in report["takes"]] == ["dataset-1_bye_angry_001", "dataset-1_bye_old_001"]
    assert report["method"] == {"method": "fastdtw", "radius": 4}
    assert "# Style comparison" in (out / "report.md").read_text()
    assert (out / "tempo.png").read_bytes()[:8] == PNG
    for stem in ("dataset-1_bye_angry_001", "dataset-1_bye_old_001"):
        assert (out / f"{stem}_fig3.png").read_bytes()[:8] == PNG
        assert len(stylewarp.read_bvh(out / f"{stem}_warped.bvh")) == 111


def test_demo_runs_on_the_shipped_takes(tmp_path):
    proc = run("demo", "--out-dir", "demo-out", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "CC BY-NC 4.0" in proc.stdout and "report.md" in proc.stdout
    out = tmp_path / "demo-out"
    assert len(json.loads((out / "report.json").read_text())["takes"]) == 3
    assert (out / "tired_fig3.png").read_bytes()[:8] == PNG
    assert (out / "report.html").read_text().startswith("<!DOCTYPE html>")


def test_missing_file_is_a_data_error(tmp_path):
    assert_one_line_error(run("align", bye("normal"), str(tmp_path / "nope.bvh")), 1, "nope.bvh")


def test_malformed_bvh_is_a_data_error(tmp_path):
    bad = tmp_path / "bad.bvh"
    bad.write_text(Path(bye("angry")).read_text()[:3000])
    assert_one_line_error(run("align", bye("normal"), str(bad)), 1, "bad.bvh")


def test_incompatible_skeletons_are_a_data_error(tmp_path):
    other = tmp_path / "renamed.bvh"
    other.write_text(Path(bye("angry")).read_text().replace("Hand_L", "LeftHand"))
    assert_one_line_error(
        run("compare", bye("normal"), str(other), "--out-dir", str(tmp_path / "o")), 1, "Hand_L", "LeftHand"
    )
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["align", "a.bvh"], "OTHER"),
        (["align", "a.bvh", "b.bvh", "--method", "sakoe"], "--method"),
        (["align", "a.bvh", "b.bvh", "--radius", "-1"], "--radius"),
        (["align", "a.bvh", "b.bvh", "--max-run", "two"], "--max-run"),
        (["align", "a.bvh", "b.bvh", "--band", "5"], "--band"),
        (["compare", "a.bvh", "b.bvh"], "--out-dir"),
        (["frobnicate"], "frobnicate"),
    ],
)
def test_usage_errors_exit_2(args, fragment):
    assert_one_line_error(run(*args), 2, fragment)


# ---------------------------------------------------------------------------------------------- safe outputs
def test_align_refuses_to_overwrite_its_inputs(tmp_path):
    reference, other = tmp_path / "ref.bvh", tmp_path / "other.bvh"
    reference.write_text(Path(bye("normal")).read_text())
    other.write_text(Path(bye("tired")).read_text())
    before = other.read_bytes()
    for option, target in (("--out", other), ("--json", reference), ("--plot", tmp_path / "." / "ref.bvh")):
        assert_one_line_error(run("align", str(reference), str(other), option, str(target)), 2, "input")
    assert other.read_bytes() == before


def test_outputs_are_checked_before_any_work(tmp_path):
    out = tmp_path / "warped.bvh"
    for args, fragment in [
        (["--out", str(out), "--plot", str(tmp_path / "fig.xyz")], "xyz"),
        (["--out", str(out), "--plot", str(tmp_path / "fig")], "extension"),
        (["--out", str(tmp_path / "missing" / "w.bvh")], "does not exist"),
        (["--out", str(tmp_path)], "directory"),
        (["--plot", str(out.with_suffix(".png")), "--poses", str(out.with_suffix(".png"))], "both write"),
    ]:
        assert_one_line_error(run("align", bye("normal"), bye("old"), *args), 2, fragment)
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_overwriting_an_existing_output_is_reported(tmp_path):
    out = tmp_path / "warped.bvh"
    first = run("align", bye("normal"), bye("old"), "--out", str(out))
    assert first.returncode == 0 and f"wrote {out}" in first.stdout
    second = run("align", bye("normal"), bye("old"), "--out", str(out))
    assert second.returncode == 0 and f"overwrote {out}" in second.stdout
    assert [p.name for p in tmp_path.iterdir()] == ["warped.bvh"]  # no temporary file left behind


def test_compare_gives_takes_whose_names_collide_their_own_files(tmp_path):
    spaced, underscored = tmp_path / "t a.bvh", tmp_path / "t_a.bvh"
    spaced.write_text(Path(bye("angry")).read_text())
    underscored.write_text(Path(bye("old")).read_text())
    out = tmp_path / "out"
    proc = run("compare", bye("normal"), str(spaced), str(underscored), "--out-dir", str(out), "--quiet")
    assert proc.returncode == 0, proc.stderr
    warped = sorted(p.name for p in out.glob("*_warped.bvh"))
    assert warped == ["t_a-2_warped.bvh", "t_a_warped.bvh"]
    frames = {len(stylewarp.read_bvh(out / name)) for name in warped}
    assert frames == {111}
    # each file holds its own take: the angry and the old take differ
    assert (out / warped[0]).read_bytes() != (out / warped[1]).read_bytes()


def test_doubtful_results_are_warned_on_stderr_in_one_line_each(tmp_path):
    data = Path(__file__).parent / "data" / "bandai"
    proc = run(
        "align",
        str(data / "dataset-2_wave-right-hand_normal_001.bvh"),
        str(data / "dataset-2_raise-up-left-hand_normal_001.bvh"),
        "--method",
        "dtw",
    )
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines and all(line.startswith("stylewarp: warning: ") for line in lines), proc.stderr
    assert any("holds a frame" in line for line in lines)
    quiet = run(
        "align",
        str(data / "dataset-2_wave-right-hand_normal_001.bvh"),
        str(data / "dataset-2_wave-right-hand_normal_002.bvh"),
    )
    assert quiet.returncode == 0 and quiet.stderr == ""
