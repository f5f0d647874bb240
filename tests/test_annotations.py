"""Annotations carried through an alignment (issue 30 §1): MotionAlignment.transfer, ELAN and CSV files, and
``stylewarp annotate``.

Truth: the phase events of benches/phase_events.py (the hand's 20 % up- and down-crossings, from forward
kinematics, independent of the alignment) as an annotation on real public takes; known time maps whose
transfer is closed-form; and ELAN files built and read by pympi-ling itself.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import stylewarp
from stylewarp.annotations import read_annotations, transfer_intervals

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benches"))
import phase_events as pe  # noqa: E402

pympi = pytest.importorskip("pympi", reason="the annotations extra (pympi-ling) is part of the test extra")

DATA = Path(__file__).parent / "data" / "bandai"

#: The default method's mean event error per gesture in the phase-event benchmark
#: (benches/eval_phase_events.py; docs/evaluation.md, the table of the phase-event evaluation), ms.
REPORTED_EVENT_ERROR_MS = {"wave-right-hand": 36.1, "raise-up-left-hand": 22.2}

PAIRS = [
    ("wave-right-hand", "normal_002"),
    ("wave-right-hand", "exhausted_001"),
    ("raise-up-left-hand", "normal_002"),
    ("raise-up-left-hand", "normal_003"),
]


def take(gesture: str, style: str) -> Path:
    return DATA / f"dataset-2_{gesture}_{style}.bvh"


def crossings(motion, kind) -> tuple[float, float]:
    """The 20 % up-crossing and 20 % down-crossing of the gesture's scalar, seconds."""
    events = pe.phase_events(pe.gesture_scalar(motion, kind))
    return events[0] * motion.frame_time, events[-1] * motion.frame_time


@pytest.fixture(scope="module")
def alignments():
    out = {}
    for gesture, style in PAIRS:
        reference = stylewarp.read_bvh(take(gesture, "normal_001"))
        out[gesture, style] = stylewarp.align(reference, stylewarp.read_bvh(take(gesture, style)))
    return out


# ---------------------------------------------------------------------------------------------- transfer
@pytest.mark.parametrize("gesture, style", PAIRS)
def test_the_raise_to_lower_interval_lands_on_the_other_takes_crossings(alignments, gesture, style):
    result = alignments[gesture, style]
    kind = pe.scalar_kind(result.reference, gesture)
    ref_start, ref_end = crossings(result.reference, kind)
    other_start, other_end = crossings(result.other, kind)
    bound = REPORTED_EVENT_ERROR_MS[gesture] / 1000.0
    [(start, end, label)] = result.transfer([(ref_start, ref_end, "raised")])
    assert label == "raised"
    assert abs(start - other_start) <= bound and abs(end - other_end) <= bound
    [(back_start, back_end, _)] = result.transfer([(other_start, other_end, "raised")], inverse=True)
    assert abs(back_start - ref_start) <= bound and abs(back_end - ref_end) <= bound


def test_transfer_onto_the_same_take_is_the_identity():
    motion = stylewarp.read_bvh(take("wave-right-hand", "normal_001"))
    result = stylewarp.align(motion, motion)
    intervals = [(0.0, 0.4, "rest"), (0.4, 2.5, "stroke"), (1.0, 1.0, "point"), (2.5, motion.duration, "retraction")]
    for inverse in (False, True):
        moved = result.transfer(intervals, inverse=inverse)
        assert [label for *_, label in moved] == [label for *_, label in intervals]
        np.testing.assert_allclose([t[:2] for t in moved], [t[:2] for t in intervals], atol=1e-9)


def test_a_known_map_transfers_in_closed_form():
    # the other take runs at half speed (τ(i) = 2i, 11 reference frames onto 21 other frames), 0.1 s frames
    tau = 2.0 * np.arange(11)
    moved = transfer_intervals([(0.2, 0.55, "a")], tau, 0.1, 0.1, other_frames=21)
    np.testing.assert_allclose(moved[0][:2], [0.4, 1.1])
    # the end of the reference's last frame (1.1 s) is the end of the other's last frame (2.1 s)
    np.testing.assert_allclose(transfer_intervals([(1.0, 1.1, "end")], tau, 0.1, 0.1, 21)[0][:2], [2.0, 2.1])
    back = transfer_intervals([(0.4, 1.1, "a")], tau, 0.1, 0.1, other_frames=21, inverse=True)
    np.testing.assert_allclose(back[0][:2], [0.2, 0.55])
    # different frame times: a reference at 0.1 s, the other at 0.05 s per frame, the same frame map
    np.testing.assert_allclose(transfer_intervals([(0.2, 0.55, "a")], tau, 0.1, 0.05, 21)[0][:2], [0.2, 0.55])
    # an offset (open ends matched frames from 5 on) shifts the other take's times
    np.testing.assert_allclose(transfer_intervals([(0.2, 0.55, "a")], tau, 0.1, 0.1, 21, other_offset=0.5)[0][:2],
                               [0.9, 1.6])


def test_the_inverse_of_a_hold_is_its_middle():
    # reference frames 3..7 all on other frame 3 (a hold): other frame 3 maps back to reference frame 5
    tau = np.array([0, 1, 2, 3, 3, 3, 3, 3, 4, 5], dtype=float)
    [(start, end, _)] = transfer_intervals([(3.0, 4.0, "x")], tau, 1.0, 1.0, other_frames=6, inverse=True)
    assert start == pytest.approx(5.0) and end == pytest.approx(8.0)


def test_bad_intervals_are_refused_by_name():
    tau = np.arange(10.0)
    cases = [
        ([(0.2, 0.1, "x")], "ends before it starts"),
        ([(0.0, 20.0, "x")], "outside the reference"),
        ([(0.0, 1.0)], "(start_s, end_s, label)"),
        ([(0.0, 1.0, 3)], "label"),
        ([(float("nan"), 1.0, "x")], "not finite"),
        ("0 1 x", "list of"),
    ]
    for intervals, fragment in cases:
        with pytest.raises(stylewarp.InvalidInputError, match=None) as info:
            transfer_intervals(intervals, tau, 1.0, 1.0, other_frames=10)
        assert fragment in str(info.value)
    jumping = np.array([0, 1, 2, 3, 1, 2, 3, 4], dtype=float)  # a repetition-aware map that jumps back
    with pytest.raises(stylewarp.InvalidInputError, match="jumps back"):
        transfer_intervals([(1.0, 2.0, "x")], jumping, 1.0, 1.0, 5, inverse=True)
    with pytest.raises(stylewarp.InvalidInputError, match="reversed"):
        transfer_intervals([(2.5, 4.2, "x")], jumping, 1.0, 1.0, 5)


# ---------------------------------------------------------------------------------------------- files
TIERS = {
    "phase": [(0.4, 1.2345, "preparation"), (1.2345, 2.0, "stroke"), (2.0, 2.9, "retraction")],
    "gloss": [(0.3333, 2.6667, "WAVE — hello, «bye»")],
    "empty": [],
}


def test_an_eaf_keeps_every_tier_label_and_millisecond(tmp_path):
    media = take("wave-right-hand", "normal_002")
    path = tmp_path / "take.eaf"
    stylewarp.write_eaf(path, TIERS, media=media)
    eaf = pympi.Elan.Eaf(str(path))  # read by pympi itself, not by our reader
    assert set(eaf.get_tier_names()) == set(TIERS)
    for name, intervals in TIERS.items():
        got = sorted(eaf.get_annotation_data_for_tier(name))
        assert got == [(round(s * 1000), round(e * 1000), label) for s, e, label in intervals]
    [linked] = eaf.get_linked_files()
    assert linked["MEDIA_URL"] == media.resolve().as_uri()
    assert (tmp_path / linked["RELATIVE_MEDIA_URL"]).resolve() == media.resolve()
    back = stylewarp.read_eaf(path)
    assert list(back) == list(TIERS)
    for name, intervals in TIERS.items():
        assert [label for *_, label in back[name]] == [label for *_, label in intervals]
        np.testing.assert_allclose(np.reshape([t[:2] for t in back[name]], (-1, 2)),
                                   np.reshape([t[:2] for t in intervals], (-1, 2)), atol=0.0005 + 1e-12)


def test_read_eaf_reads_a_file_pympi_wrote_with_a_reference_tier(tmp_path):
    eaf = pympi.Elan.Eaf()
    eaf.add_tier("gesture")
    eaf.add_annotation("gesture", 1500, 2250, "stroke")
    eaf.add_annotation("gesture", 100, 900, "preparation")
    eaf.add_linguistic_type("assoc", "Symbolic_Association", timealignable=False)
    eaf.add_tier("meaning", ling="assoc", parent="gesture")
    eaf.add_ref_annotation("meaning", "gesture", 2000, "greeting")
    path = tmp_path / "pympi.eaf"
    pympi.Elan.to_eaf(str(path), eaf)
    tiers = stylewarp.read_eaf(path)
    assert tiers["gesture"] == [(0.1, 0.9, "preparation"), (1.5, 2.25, "stroke")]
    assert tiers["meaning"] == [(1.5, 2.25, "greeting")]
    assert tiers["default"] == []


def test_writing_an_eaf_replaces_the_file_without_a_backup(tmp_path):
    path = tmp_path / "a.eaf"
    stylewarp.write_eaf(path, {"x": [(0.0, 1.0, "one")]})
    stylewarp.write_eaf(path, {"x": [(0.0, 2.0, "two")]})
    assert stylewarp.read_eaf(path) == {"x": [(0.0, 2.0, "two")]}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.eaf"]


def test_eaf_refuses_what_elan_cannot_store(tmp_path):
    with pytest.raises(stylewarp.InvalidInputError, match="millisecond"):
        stylewarp.write_eaf(tmp_path / "a.eaf", {"x": [(1.0, 1.0002, "too short")]})
    with pytest.raises(stylewarp.InvalidInputError, match="tier name"):
        stylewarp.write_eaf(tmp_path / "a.eaf", {"": [(1.0, 2.0, "x")]})
    assert not (tmp_path / "a.eaf").exists()
    (tmp_path / "bad.eaf").write_text("<not elan")
    with pytest.raises(stylewarp.MalformedFileError, match="ELAN"):
        stylewarp.read_eaf(tmp_path / "bad.eaf")
    with pytest.raises(FileNotFoundError):
        stylewarp.read_eaf(tmp_path / "missing.eaf")


def test_a_missing_pympi_names_the_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "pympi", None)  # import pympi raises ImportError
    with pytest.raises(stylewarp.MissingExtraError, match=r"stylewarp\[annotations\]") as info:
        stylewarp.read_eaf(tmp_path / "a.eaf")
    assert isinstance(info.value, stylewarp.StylewarpError) and isinstance(info.value, ImportError)


def test_csv_keeps_every_digit(tmp_path):
    path = tmp_path / "a.csv"
    tiers = {"phase": [(1 / 3, 2 / 3, "a,b \"quoted\""), (0.1, 0.2, "first")], "gloss": [(0.0, 1e-7, "")]}
    stylewarp.write_annotations_csv(path, tiers)
    assert path.read_text().splitlines()[0] == "tier,start_s,end_s,label"
    back = stylewarp.read_annotations_csv(path)
    assert back == {"phase": sorted(tiers["phase"]), "gloss": tiers["gloss"]}
    assert read_annotations(path) == back


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("start,end\n", "header"),
        ("tier,start_s,end_s,label\nx,0.1,zero,a\n", "line 2"),
        ("tier,start_s,end_s,label\nx,0.5,0.1,a\n", "ends before it starts"),
        ("tier,start_s,end_s,label\n,0.1,0.2,a\n", "line 2"),
    ],
)
def test_malformed_csv_is_refused_by_line(tmp_path, text, fragment):
    path = tmp_path / "a.csv"
    path.write_text(text)
    with pytest.raises(stylewarp.MalformedFileError, match=None) as info:
        stylewarp.read_annotations_csv(path)
    assert fragment in str(info.value)


# ---------------------------------------------------------------------------------------------- CLI
def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "stylewarp.cli", *args], capture_output=True, text=True,
                          timeout=300)


@pytest.mark.slow
@pytest.mark.parametrize("suffix", [".eaf", ".csv"])
def test_cli_annotate_carries_every_tier_onto_every_take(tmp_path, suffix):
    gesture = "wave-right-hand"
    reference = stylewarp.read_bvh(take(gesture, "normal_001"))
    kind = pe.scalar_kind(reference, gesture)
    start, end = crossings(reference, kind)
    annotations = tmp_path / f"ref{suffix}"
    tiers = {"phase": [(start, end, "raised")], "gloss": [(0.2, reference.duration - 0.2, "WAVE")]}
    (stylewarp.write_eaf if suffix == ".eaf" else stylewarp.write_annotations_csv)(annotations, tiers)
    styles = ("normal_002", "exhausted_001")
    out_dir = tmp_path / "out"
    proc = run("annotate", str(take(gesture, "normal_001")), str(annotations),
               *(str(take(gesture, s)) for s in styles), "--out-dir", str(out_dir))
    assert proc.returncode == 0, proc.stderr
    for style in styles:
        target = out_dir / f"dataset-2_{gesture}_{style}{suffix}"
        assert f"wrote {target}" in proc.stdout
        got = read_annotations(target)
        assert list(got) == list(tiers) and [len(v) for v in got.values()] == [1, 1]
        other_start, other_end = crossings(stylewarp.read_bvh(take(gesture, style)), kind)
        [(s, e, label)] = got["phase"]
        bound = REPORTED_EVENT_ERROR_MS[gesture] / 1000.0 + 0.0005  # the .eaf's rounding to the millisecond
        assert label == "raised" and abs(s - other_start) <= bound and abs(e - other_end) <= bound
        if suffix == ".eaf":
            [linked] = pympi.Elan.Eaf(str(target)).get_linked_files()
            assert linked["MEDIA_URL"] == take(gesture, style).resolve().as_uri()
    again = run("annotate", str(take(gesture, "normal_001")), str(annotations), str(take(gesture, styles[0])),
                "--out-dir", str(out_dir), "--quiet")
    assert again.returncode == 0 and again.stdout == ""


@pytest.mark.slow
def test_cli_annotate_refuses_bad_annotations_and_overwriting_inputs(tmp_path):
    reference = str(take("wave-right-hand", "normal_001"))
    text = tmp_path / "ref.txt"
    text.write_text("x")
    proc = run("annotate", reference, str(text), reference, "--out-dir", str(tmp_path))
    assert proc.returncode == 2 and ".eaf or a .csv" in proc.stderr
    # the output of a take named like the annotations file would overwrite that input
    annotations = tmp_path / "dataset-2_wave-right-hand_normal_002.csv"
    stylewarp.write_annotations_csv(annotations, {"x": [(0.1, 0.5, "a")]})
    proc = run("annotate", reference, str(annotations), str(take("wave-right-hand", "normal_002")),
               "--out-dir", str(tmp_path))
    assert proc.returncode == 2 and "input file" in proc.stderr
    assert stylewarp.read_annotations_csv(annotations) == {"x": [(0.1, 0.5, "a")]}


def test_open_ends_transfer_onto_the_whole_take_given():
    # the reference is frames 30..149 of the take: exact DTW with open ends matches it there, 1 s in
    motion = stylewarp.read_bvh(take("wave-right-hand", "normal_001"))
    result = stylewarp.align(motion[30:150], motion, method="dtw", open_begin=True, open_end=True)
    assert result.other_span == (30, 149)
    [(start, end, _)] = result.transfer([(0.5, 2.0, "x")])
    assert start == pytest.approx(0.5 + 30 * motion.frame_time) and end == pytest.approx(2.0 + 30 * motion.frame_time)
    [(start, end, _)] = result.transfer([(0.5 + 30 * motion.frame_time, 2.0 + 30 * motion.frame_time, "x")],
                                       inverse=True)
    assert start == pytest.approx(0.5) and end == pytest.approx(2.0)


def test_an_annotation_without_a_time_is_refused(tmp_path):
    eaf = pympi.Elan.Eaf()
    eaf.add_annotation("default", 100, 900, "unaligned")
    first_slot = next(iter(eaf.timeslots))
    eaf.timeslots[first_slot] = None  # a time slot ELAN has not aligned (no TIME_VALUE)
    path = tmp_path / "unaligned.eaf"
    pympi.Elan.to_eaf(str(path), eaf)
    assert 'TIME_VALUE' not in path.read_text().split("TIME_SLOT_ID")[1].split("/>")[0]
    with pytest.raises(stylewarp.MalformedFileError, match="without a time"):
        stylewarp.read_eaf(path)
