"""Details of the command line: ``corpus`` inputs (folder trees of BVH and AMASS ``.npz``, recursive globs) and
outputs (``--out`` by extension), the warnings on stderr and their counts, plurals, the skeleton message and
the demo folder in ``.gitignore``.

The commands run in this process (``stylewarp.cli.main``, output captured); the written tables are read back
with pandas."""

from __future__ import annotations

import importlib.resources
import re
import shutil
import subprocess
import warnings
from pathlib import Path

import numpy as np
import pytest

import stylewarp
from stylewarp.cli import _plural, _warning_kind, main
from stylewarp.corpus import read_maps, table_format
from stylewarp.skeleton import check_joint_names

pd = pytest.importorskip("pandas", reason="the corpus table needs pandas (pip install 'stylewarp[corpus]')")
pytest.importorskip("pyarrow", reason="the corpus table needs pyarrow (pip install 'stylewarp[corpus]')")

CORPUS = Path(__file__).parent / "data" / "corpus"
REFERENCE = CORPUS / "dataset-2_wave-both-hands_normal_001.bvh"
TAKES = sorted(p for p in CORPUS.glob("*.bvh") if p != REFERENCE)
PACKAGE_DATA = importlib.resources.files("stylewarp") / "data"
REPO = Path(__file__).resolve().parents[1]


def bye(style: str) -> str:
    return str(PACKAGE_DATA / f"dataset-1_bye_{style}_001.bvh")


def single(reference: object, take: object) -> stylewarp.MotionAlignment:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
        return stylewarp.align(reference, take)


def run(capsys: pytest.CaptureFixture[str], *args: object) -> tuple[int, str, str]:
    status = main([str(a) for a in args])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def write_amass(path: Path, n: int = 90, phase: float = 0.0, rate: float = 30.0) -> None:
    """A smooth synthetic SMPL-H take: every joint swings on a sine of its own frequency."""
    t = np.arange(n)[:, None] / rate
    joints = np.arange(156)[None, :]
    poses = 0.3 * np.sin(2 * np.pi * (0.4 + 0.01 * joints) * t + phase + 0.1 * joints)
    trans = np.column_stack([0.2 * t[:, 0], 0.9 + 0.01 * np.sin(t[:, 0]), np.zeros(n)])
    np.savez(path, poses=poses, trans=trans, mocap_framerate=np.array(rate), betas=np.zeros(16))


# ------------------------------------------------------------------------------------------------- --out
def test_corpus_out_csv_is_written_as_csv_and_resumes(tmp_path, capsys):
    out = tmp_path / "table.csv"
    status, stdout, _ = run(capsys, "corpus", REFERENCE, *TAKES[:2], "--out", out, "--threads", "1")
    assert status == 0
    assert not out.read_bytes().startswith(b"PAR1")  # Parquet's magic: it is not a Parquet file
    table = pd.read_csv(out)
    assert list(table["name"]) == [t.stem for t in TAKES[:2]] and table["error"].isna().all()
    for k, take in enumerate(TAKES[:2]):
        expected = single(REFERENCE, take)
        assert table["cost"][k] == pytest.approx(expected.cost, rel=1e-15)
        np.testing.assert_array_equal(read_maps(out, k)[0], expected.time_map)
    assert f"wrote {out} (table as CSV, 2 rows)" in stdout
    status, stdout, _ = run(capsys, "corpus", REFERENCE, *TAKES[:2], "--out", out, "--threads", "1")
    assert status == 0 and "(0 computed, 2 from a previous run)" in stdout
    pd.testing.assert_frame_equal(pd.read_csv(out), table)
    parquet = tmp_path / "table.parquet"
    assert run(capsys, "corpus", REFERENCE, TAKES[0], "--out", parquet, "--threads", "1")[0] == 0
    assert parquet.read_bytes().startswith(b"PAR1")
    assert pd.read_parquet(parquet)["cost"][0] == table["cost"][0]


@pytest.mark.parametrize("name", ["table.xlsx", "table", "table.parquet.bak", "table.CSV.txt"])
def test_corpus_refuses_other_extensions_before_any_work(tmp_path, capsys, name):
    status, stdout, stderr = run(capsys, "corpus", tmp_path / "missing.bvh", *TAKES[:1], "--out", tmp_path / name)
    assert status == 2 and stdout == ""
    (line,) = stderr.strip().splitlines()
    assert line.startswith("stylewarp: error: --out ") and ".parquet or .csv" in line
    assert list(tmp_path.iterdir()) == []  # no table, no maps, no partial folder
    with pytest.raises(ValueError, match=r"\.parquet or \.csv"):
        stylewarp.align_corpus(tmp_path / "missing.bvh", TAKES[:1], out=tmp_path / name)  # not the missing file
    assert table_format(tmp_path / "T.CSV") == "csv" and table_format("t.Parquet") == "parquet"


# ------------------------------------------------------------------------------------------------ inputs
def test_corpus_searches_a_folder_tree_for_bvh_and_amass_files(tmp_path, capsys):
    tree = tmp_path / "takes"
    (tree / "b" / "c").mkdir(parents=True)
    shutil.copy(TAKES[0], tree / TAKES[0].name)
    shutil.copy(TAKES[1], tree / "b" / "c" / TAKES[1].name.replace(".bvh", ".BVH"))
    write_amass(tree / "b" / "smpl_take.npz")
    (tree / "b" / "notes.txt").write_text("not a take")
    out = tmp_path / "tree.parquet"
    status, stdout, stderr = run(capsys, "corpus", REFERENCE, tree, "--out", out, "--threads", "1")
    assert status == 0, stderr
    table = pd.read_parquet(out)
    assert sorted(Path(p).name for p in table["path"]) == sorted(
        [TAKES[0].name, TAKES[1].name.replace(".bvh", ".BVH"), "smpl_take.npz"]
    )
    by_name = dict(zip(table["name"], table["error"]))
    assert pd.isna(by_name[TAKES[0].stem]) and pd.isna(by_name[TAKES[1].stem])
    assert "another skeleton" in by_name["smpl_take"]  # read as AMASS, refused for its skeleton, named
    assert "aligned 2 of 3 takes" in stdout


def test_corpus_of_amass_takes_against_an_amass_reference(tmp_path, capsys):
    (tmp_path / "smpl" / "deeper").mkdir(parents=True)
    write_amass(tmp_path / "reference.npz")
    write_amass(tmp_path / "smpl" / "slow.npz", n=120, phase=0.2)
    write_amass(tmp_path / "smpl" / "deeper" / "fast.npz", n=70, phase=0.1)
    out = tmp_path / "amass.csv"
    status, stdout, stderr = run(
        capsys, "corpus", tmp_path / "reference.npz", tmp_path / "smpl", "--out", out, "--threads", "1"
    )
    assert status == 0, stderr
    table = pd.read_csv(out)
    assert list(table["name"]) == ["fast", "slow"] and table["error"].isna().all()
    assert list(table["frames"]) == [70, 120]
    expected = single(tmp_path / "reference.npz", tmp_path / "smpl" / "slow.npz")
    assert table["cost"][1] == pytest.approx(expected.cost, rel=1e-15)


def test_corpus_takes_a_quoted_recursive_glob(tmp_path, capsys):
    for k, folder in enumerate(("", "a", "a/b")):
        (tmp_path / folder).mkdir(parents=True, exist_ok=True)
        shutil.copy(TAKES[k], tmp_path / folder / TAKES[k].name)
    write_amass(tmp_path / "a" / "smpl.npz")
    out = tmp_path / "glob.parquet"
    pattern = str(tmp_path / "**" / "*.bvh")  # as the shell passes it when quoted
    status, _, stderr = run(capsys, "corpus", REFERENCE, pattern, "--out", out, "--threads", "1")
    assert status == 0, stderr
    assert sorted(pd.read_parquet(out)["name"]) == sorted(t.stem for t in TAKES[:3])
    status, _, stderr = run(capsys, "corpus", REFERENCE, str(tmp_path / "**" / "*.fbx"), "--out", out)
    assert status == 1 and "no file matches the pattern" in stderr


# ---------------------------------------------------------------------------------------------- warnings
def at_frame_rate(source: Path, target: Path, fps: float) -> Path:
    """A copy of a BVH take that claims another frame rate (the same frames, so it plays faster)."""
    text = re.sub(r"Frame Time:\s*\S+", f"Frame Time: {1 / fps:.9f}", source.read_text())
    target.write_text(text)
    return target


def warning_lines(stderr: str) -> list[str]:
    """The warnings printed, ``"<take>: <text>"`` each."""
    return [line.split(": ", 2)[2] for line in stderr.splitlines() if line.startswith("stylewarp: warning: ")]


def counted(stderr: str) -> tuple[int, dict[str, int]]:
    """The count line at the end of stderr: its total and ``{kind: count}``."""
    last = stderr.strip().splitlines()[-1]
    match = re.fullmatch(r"stylewarp: (\d+) warnings?: (.*)", last)
    assert match, last
    kinds = {kind: int(n) for n, kind in re.findall(r'(\d+) × "(.*?)"(?:, |$)', match[2])}
    return int(match[1]), kinds


def test_corpus_and_compare_print_each_warning_then_a_count_per_kind(tmp_path, capsys):
    fast = at_frame_rate(TAKES[0], tmp_path / "fast.bvh", 40.0)
    faster = at_frame_rate(TAKES[1], tmp_path / "faster.bvh", 50.0)
    takes = [fast, faster, TAKES[2]]
    for args in (["corpus", REFERENCE, *takes, "--out", tmp_path / "t.parquet", "--threads", "1"],
                 ["compare", REFERENCE, fast, faster, "--out-dir", tmp_path / "report", "--quiet"]):
        status, _, stderr = run(capsys, *args)
        assert status == 0, stderr
        lines = warning_lines(stderr)
        resampled = [line for line in lines if "resampled from" in line]
        assert len(resampled) == 2 and "fast: the other take was resampled from 40 fps" in stderr
        total, kinds = counted(stderr)
        assert total == len(lines) and sum(kinds.values()) == total
        expected: dict[str, int] = {}
        for line in lines:
            kind = _warning_kind(line.split(": ", 1)[1])
            expected[kind] = expected.get(kind, 0) + 1
        assert kinds == expected
        assert kinds["the other take was resampled from … fps to the reference's … fps (slerp; … to … frames) "
                     "before aligning"] == 2


def test_no_count_line_without_warnings(tmp_path, capsys):
    status, _, stderr = run(capsys, "corpus", REFERENCE, TAKES[0], "--out", tmp_path / "t.parquet", "--threads", "1")
    assert status == 0
    expected = single(REFERENCE, TAKES[0]).warnings
    assert warning_lines(stderr) == [f"{TAKES[0].stem}: {line}" for line in expected]
    assert ("warning:" in stderr) == bool(expected) and bool(re.search(r"\d+ warnings?:", stderr)) == bool(expected)


# ----------------------------------------------------------------------------------------------- plurals
def test_plurals():
    assert [_plural(n, "match") for n in (0, 1, 2)] == ["0 matches", "1 match", "2 matches"]
    assert [_plural(n, "row") for n in (1, 3)] == ["1 row", "3 rows"]
    assert _plural(1, "take") == "1 take" and _plural(2, "warning") == "2 warnings"


def test_one_match_and_one_row_read_right(tmp_path, capsys):
    status, stdout, _ = run(capsys, "find", bye("angry"), bye("tired"), "--k", "1")
    assert status == 0 and ": 1 match, " in stdout and "1 matches" not in stdout
    status, stdout, _ = run(capsys, "corpus", REFERENCE, TAKES[0], "--out", tmp_path / "one.parquet", "--threads", "1")
    assert status == 0 and "aligned 1 of 1 take to" in stdout and "Parquet, 1 row)" in stdout
    assert "1 rows" not in stdout and "1 takes" not in stdout


# -------------------------------------------------------------------------------------- skeleton message
def test_skeleton_mismatch_names_both_files_and_only_the_differences(tmp_path, capsys):
    renamed = tmp_path / "renamed.bvh"
    renamed.write_text(Path(bye("angry")).read_text().replace("Hand_L", "LeftHand"))
    status, _, stderr = run(capsys, "align", bye("normal"), renamed)
    assert status == 1
    (line,) = stderr.strip().splitlines()
    assert f"the other take {renamed} has another skeleton than the reference {bye('normal')}" in line
    assert "only the reference has the joint 'Hand_L'" in line
    assert "only the other take has the joint 'LeftHand'" in line
    assert "[]" not in line and '"other"' not in line
    names = ["Hips", "Spine", "Hand_L"]
    with pytest.raises(ValueError) as extra:
        check_joint_names([*names, "Tail"], names, "the other take", "the reference", "b.bvh", "a.bvh")
    assert str(extra.value) == (
        "the other take b.bvh has another skeleton than the reference a.bvh: only the other take has the joint "
        "'Tail'; retarget the other take to the skeleton of the reference first"
    )
    with pytest.raises(ValueError) as missing:
        check_joint_names(names[:1], names, "take 't'", "the reference")
    assert "only the reference has the joints 'Spine', 'Hand_L';" in str(missing.value)
    assert "only take" not in str(missing.value)
    many = [f"j{k}" for k in range(20)]
    with pytest.raises(ValueError, match=r"the joints 'j0', .*'j7' and 12 more;"):
        check_joint_names(["Hips"], ["Hips", *many], "x", "y")


# ---------------------------------------------------------------------------------------------- the demo
@pytest.mark.skipif(shutil.which("git") is None or not (REPO / ".git").exists(), reason="not a git checkout")
def test_the_demo_folder_is_ignored_by_git():
    for path in ("stylewarp-demo/report.md", "stylewarp-demo/angry_poses.png"):
        check = subprocess.run(["git", "-C", str(REPO), "check-ignore", "-q", path], capture_output=True)
        assert check.returncode == 0, f"{path} is not ignored"
    demo = stylewarp.cli._build_parser().parse_args(["demo"])
    assert demo.out_dir == "stylewarp-demo"  # the folder .gitignore names is the demo's default


def test_a_csv_out_that_is_not_ours_is_kept_and_an_edited_one_recomputed(tmp_path):
    foreign = tmp_path / "notes.csv"
    foreign.write_text("my,notes\n")
    with pytest.raises(stylewarp.InvalidInputError, match="not a CSV table written by align_corpus"):
        stylewarp.align_corpus(REFERENCE, TAKES[:1], out=foreign, threads=1, progress=False)
    assert foreign.read_text() == "my,notes\n"
    out = tmp_path / "table.csv"
    first = stylewarp.align_corpus(REFERENCE, TAKES[:2], out=out, threads=1, progress=False)
    again = stylewarp.align_corpus(REFERENCE, TAKES[:2], out=out, threads=1, progress=False)
    assert again.attrs == {"computed": 0, "resumed": 2}
    written = out.read_text()
    out.write_text(written.replace("dataset-2", "edited", 1))
    with pytest.warns(UserWarning, match="was changed since it was written"):
        redone = stylewarp.align_corpus(REFERENCE, TAKES[:2], out=out, threads=1, progress=False)
    assert redone.attrs == {"computed": 2, "resumed": 0}  # an edited table is not trusted: recomputed
    assert out.read_text() == written
    pd.testing.assert_frame_equal(redone, first)


def test_compare_and_view_take_file_names_that_are_not_utf8(tmp_path, capsys):
    # a file name with a byte that is not UTF-8 (Python decodes it with a surrogate escape) is shown as \xff
    import os

    reference = tmp_path / "ref.bvh"
    shutil.copy(bye("normal"), reference)
    odd = os.fsdecode(os.fsencode(tmp_path) + b"/ang\xffry.bvh")
    shutil.copy(bye("angry"), odd)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
        status, _, err = run(capsys, "compare", reference, odd, "--out-dir", tmp_path / "out")
        assert status == 0, err
        assert "ang\\\\xffry" in (tmp_path / "out" / "report.md").read_text(encoding="utf-8")
        status, _, err = run(capsys, "view", reference, odd, "--out", tmp_path / "v.html")
    assert status == 0, err
    assert "ang\\xffry" in (tmp_path / "v.html").read_text(encoding="utf-8")
