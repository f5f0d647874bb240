"""align_corpus and `stylewarp corpus` on a subset of the wave-both-hands corpus (tests/data/corpus).

References are independent of the corpus code: every row is checked against ``stylewarp.align`` of that take
alone, and the Dask table against the local one.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import stylewarp
from stylewarp.corpus import maps_path, parse_take_name, read_maps, style_summary

pd = pytest.importorskip("pandas", reason="align_corpus needs pandas (pip install 'stylewarp[corpus]')")
pytest.importorskip("pyarrow", reason="align_corpus needs pyarrow (pip install 'stylewarp[corpus]')")

DATA = Path(__file__).parent / "data" / "corpus"
REFERENCE = DATA / "dataset-2_wave-both-hands_normal_001.bvh"
TAKES = sorted(p for p in DATA.glob("*.bvh") if p != REFERENCE)


def _single(take: Path, method: object = "velocity") -> stylewarp.MotionAlignment:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", stylewarp.AlignmentWarning)
        return stylewarp.align(REFERENCE, take, method=method)


@pytest.fixture(scope="module")
def local_table(tmp_path_factory: pytest.TempPathFactory) -> tuple[object, Path]:
    out = tmp_path_factory.mktemp("local") / "table.parquet"
    table = stylewarp.align_corpus(REFERENCE, DATA, out=out, threads=2, chunk_size=3, progress=False)
    return table, out


def test_rows_equal_align_per_take(local_table: tuple[object, Path]) -> None:
    table, out = local_table
    # the directory gives its .bvh files sorted, the reference among them
    takes = sorted(DATA.glob("*.bvh"))
    assert list(table["path"]) == [str(p) for p in takes]
    assert table["error"].isna().all()
    for k in (0, 3, 7):
        single = _single(takes[k])
        row = table.iloc[k]
        assert row["frames"] == len(single.other)
        assert row["cost"] == single.cost and row["distance"] == single.distance
        assert row["longest_run"] == single.longest_run
        assert row["duration_ratio"] == single.duration_ratio
        assert row["tempo_max"] == single.tempo_statistics()["max"]
        energy = single.residual_energy()
        assert row["residual_left_hand"] == energy["left_hand"]
        assert row["warnings"] == "\n".join(single.warnings)
        time_map, path = read_maps(out, k)
        np.testing.assert_array_equal(time_map, single.time_map)
        np.testing.assert_array_equal(path, single.path)
    parsed = table.iloc[3]
    assert (parsed["gesture"], parsed["take"], parsed["dataset"]) == ("wave-both-hands", int(takes[3].stem[-3:]), 2)
    assert parsed["style"] == parse_take_name(takes[3].stem)["style"]
    # the table on disk is the table returned
    pd.testing.assert_frame_equal(pd.read_parquet(out, dtype_backend="numpy_nullable"), table, check_dtype=False)
    assert not out.with_name(out.name + ".partial").exists()


def test_rust_method_in_batches_equals_align() -> None:
    takes = TAKES[:4]
    table = stylewarp.align_corpus(REFERENCE, takes, method=stylewarp.Adaptive(), threads=1, progress=False)
    for k, take in enumerate(takes):
        single = _single(take, stylewarp.Adaptive())
        assert table["cost"][k] == single.cost
        assert table["tempo_mean"][k] == single.tempo_statistics()["mean"]


def test_corrupt_and_missing_takes_are_error_rows(tmp_path: Path) -> None:
    corrupt = tmp_path / "dataset-2_wave-both-hands_broken_001.bvh"
    corrupt.write_text(TAKES[0].read_text()[:3000])  # cut inside the hierarchy
    takes = [TAKES[0], corrupt, tmp_path / "missing.bvh", TAKES[1]]
    table = stylewarp.align_corpus(REFERENCE, takes, threads=1, progress=False)
    assert len(table) == 4
    assert table["error"][1].startswith("MalformedFileError") and table["style"][1] == "broken"
    assert table["error"][2].startswith("FileNotFoundError") and pd.isna(table["cost"][2])
    assert table["error"][[0, 3]].isna().all()
    assert table["cost"][3] == _single(TAKES[1]).cost
    summary = style_summary(table).set_index("style")
    assert summary.loc["broken", "failed"] == 1 and summary.loc["-", "failed"] == 1


def test_out_with_another_method_is_refused(local_table: tuple[object, Path], tmp_path: Path) -> None:
    _, out = local_table
    copy = tmp_path / "table.parquet"
    shutil.copy(out, copy)
    shutil.copy(maps_path(out), maps_path(copy))
    with pytest.raises(stylewarp.InvalidInputError, match="method"):
        stylewarp.align_corpus(REFERENCE, DATA, method="fastdtw", out=copy, progress=False)
    again = stylewarp.align_corpus(REFERENCE, DATA, out=copy, progress=False)
    assert again.attrs == {"computed": 0, "resumed": len(again)}


_KILLABLE = """
import sys, time
import stylewarp.corpus as corpus
run_chunk = corpus._run_chunk
def slow(context, chunk):
    time.sleep(0.4)
    return run_chunk(context, chunk)
corpus._run_chunk = slow
corpus.align_corpus(sys.argv[1], sys.argv[2], out=sys.argv[3], threads=1, chunk_size=1, progress=False)
"""


@pytest.mark.slow
def test_killed_run_resumes_without_redoing_finished_takes(tmp_path: Path, local_table: tuple[object, Path]) -> None:
    out = tmp_path / "table.parquet"
    partial = tmp_path / "table.parquet.partial"
    process = subprocess.Popen([sys.executable, "-c", _KILLABLE, str(REFERENCE), str(DATA), str(out)])
    try:
        deadline = time.monotonic() + 30
        while len(list(partial.glob("part-*.npz"))) < 3 and time.monotonic() < deadline:
            time.sleep(0.05)
        os.kill(process.pid, signal.SIGKILL)
    finally:
        process.wait()
    finished = len(list(partial.glob("part-*.npz")))
    assert 3 <= finished < len(TAKES) + 1 and not out.exists()
    table = stylewarp.align_corpus(REFERENCE, DATA, out=out, threads=1, progress=False)
    assert table.attrs == {"computed": len(table) - finished, "resumed": finished}
    pd.testing.assert_frame_equal(table, local_table[0])
    for k in (0, len(table) - 1):
        np.testing.assert_array_equal(read_maps(out, k)[0], read_maps(local_table[1], k)[0])


@pytest.mark.slow
def test_cli_corpus_summary_and_exit_status(tmp_path: Path) -> None:
    out = tmp_path / "table.parquet"
    corrupt = tmp_path / "dataset-2_wave-both-hands_active_999.bvh"
    corrupt.write_text("HIERARCHY\nnonsense\n")
    takes = [str(p) for p in TAKES[:3]]
    run = subprocess.run(
        [sys.executable, "-m", "stylewarp.cli", "corpus", str(REFERENCE), *takes, str(corrupt), "--out", str(out),
         "--csv", "--threads", "1"],
        capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    assert "aligned 3 of 4 takes" in run.stdout
    active = [line.split() for line in run.stdout.splitlines() if line.startswith("active")]
    expected = sum(parse_take_name(Path(t).stem)["style"] == "active" for t in takes) + 1
    assert active[0][1:3] == [str(expected), "1"]  # takes, failed
    assert "active_999: failed: MalformedFileError" in run.stderr
    csv = pd.read_csv(out.with_suffix(".csv"))
    assert len(csv) == 4 and csv["cost"][0] == pytest.approx(_single(TAKES[0]).cost, rel=1e-15)
    usage = subprocess.run(
        [sys.executable, "-m", "stylewarp.cli", "corpus", str(REFERENCE), takes[0], "--out", str(out),
         "--threads", "0"],
        capture_output=True, text=True,
    )
    assert usage.returncode == 2 and usage.stderr.startswith("stylewarp: error:")
    failed = subprocess.run(
        [sys.executable, "-m", "stylewarp.cli", "corpus", str(REFERENCE), str(corrupt), "--out",
         str(tmp_path / "bad.parquet"), "--threads", "1"],
        capture_output=True, text=True,
    )
    assert failed.returncode == 1


@pytest.mark.slow
def test_dask_local_cluster_gives_the_local_table(local_table: tuple[object, Path], tmp_path: Path) -> None:
    distributed = pytest.importorskip(
        "distributed", reason="the Dask engine needs the extra: pip install 'stylewarp[dask]'"
    )
    out = tmp_path / "table.parquet"
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:
        table = stylewarp.align_corpus(REFERENCE, DATA, client=client, out=out, chunk_size=3, progress=False)
        cli_out = tmp_path / "cli.parquet"
        run = subprocess.run(
            [sys.executable, "-m", "stylewarp.cli", "corpus", str(REFERENCE), *map(str, TAKES[:3]), "--out",
             str(cli_out), "--scheduler", cluster.scheduler_address],
            capture_output=True, text=True,
        )
        assert run.returncode == 0, run.stderr
        assert "aligned 3 of 3 takes" in run.stdout
    pd.testing.assert_frame_equal(table, local_table[0])  # bit-identical, row order included
    pd.testing.assert_frame_equal(
        pd.read_parquet(cli_out, dtype_backend="numpy_nullable"), local_table[0].iloc[0:3].reset_index(drop=True),
        check_dtype=False,
    )
    for k in range(len(table)):
        for a, b in zip(read_maps(out, k), read_maps(local_table[1], k)):
            np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_compare_report_carries_inputs_method_version_and_time_maps(tmp_path: Path) -> None:
    import json

    takes = TAKES[:2]
    run = subprocess.run(
        [sys.executable, "-m", "stylewarp.cli", "compare", str(REFERENCE), *map(str, takes), "--out-dir",
         str(tmp_path / "report"), "--json", str(tmp_path / "r.json"), "--csv", str(tmp_path / "r.csv"),
         "--quiet"],
        capture_output=True, text=True,
    )
    assert run.returncode == 0, run.stderr
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["stylewarp_version"] == stylewarp.__version__
    assert report["reference"]["path"] == str(REFERENCE)
    assert stylewarp.method_from_dict(report["method"]) == stylewarp.Velocity()
    assert [row["path"] for row in report["takes"]] == [str(t) for t in takes]
    np.testing.assert_array_equal(report["time_maps"][takes[0].stem], _single(takes[0]).time_map)
    csv = pd.read_csv(tmp_path / "r.csv")
    assert list(csv["take"]) == [t.stem for t in takes] and "share_left_hand" in csv
