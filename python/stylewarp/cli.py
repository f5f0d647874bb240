"""The ``stylewarp`` command line: ``align`` two takes, ``compare`` styles with a reference, align a ``corpus``
into a table, ``average`` takes into their fundamental motion, ``annotate`` takes with a reference's ELAN or
CSV annotations, ``retime`` a take with another's timing, ``blend`` takes of several styles, run the ``demo``.

Exit codes: 0 on success, 2 for a usage error (unknown option, bad option value), 1 for bad data (a missing
or malformed file, incompatible skeletons, an infeasible alignment). Errors are one line on stderr,
``stylewarp: error: ...``, never a traceback (an unexpected internal error is reported the same way; set
``STYLEWARP_DEBUG=1`` to see its traceback).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import importlib.resources
import json
import os
import re
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, NoReturn

import numpy as np

from stylewarp import (
    Adaptive,
    Dtw,
    FastDtw,
    Repetitions,
    StylewarpError,
    Velocity,
    __version__,
    align,
    average_motion,
    blend,
    compare_styles,
    method_from_dict,
    retime,
    write_bvh,
)
from stylewarp._atomic import write_atomically
from stylewarp._files import file_label, readable_text
from stylewarp._progress import ProgressBar
from stylewarp._takes import load_motion
from stylewarp.annotations import check_eaf_times, read_annotations, write_annotations
from stylewarp.blend import blend_html
from stylewarp.corpus import align_corpus, maps_path, style_summary, table_format
from stylewarp.plots import figure_format, pose_problem
from stylewarp.results import AlignmentWarning, describe_method
from stylewarp.search import REST_SHARE, find
from stylewarp.viewer import write_html

__all__ = ["DEMO_REFERENCE", "DEMO_TAKES", "main"]

#: The demo's reference take and the takes compared with it, by style (files in the package's ``data``).
DEMO_REFERENCE = "dataset-1_bye_normal_001.bvh"
DEMO_TAKES = {
    "angry": "dataset-1_bye_angry_001.bvh",
    "old": "dataset-1_bye_old_001.bvh",
    "tired": "dataset-1_bye_tired_001.bvh",
}

_PROG = "stylewarp"


class UsageError(Exception):
    """A bad command line (exit status 2)."""


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line (``stylewarp: error: ...``) and exit with status 2."""

    def error(self, message: str) -> NoReturn:
        """Prints the problem and where to find help, on one line, and exits with status 2."""
        raise UsageError(f"{message} (see '{self.prog} --help')")


def _int_at_least(minimum: int, expected: str) -> Callable[[str], int]:
    """An argparse ``type`` accepting whole numbers ``>= minimum``; ``expected`` describes them in errors."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {value}")
        return value

    return parse


_positive_int = _int_at_least(1, "a positive whole number")
_non_negative_int = _int_at_least(0, "a whole number >= 0")


#: The method names of ``--method`` (the default first).
_METHOD_NAMES = ("velocity", "adaptive", "fastdtw", "dtw", "repetitions")
#: The options that set a method parameter, by parameter name; the method object refuses those it lacks.
_METHOD_OPTIONS = ("radius", "max_run", "band")


def _add_method_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("alignment")
    group.add_argument(
        "--method", choices=_METHOD_NAMES, default="velocity", help="alignment method (default: %(default)s)"
    )
    group.add_argument(
        "--radius",
        type=_non_negative_int,
        help="window growth per level of adaptive / fastdtw (default: the method's)",
    )
    group.add_argument(
        "--max-run", type=_positive_int, help="most consecutive holds or skips, for velocity, adaptive or dtw"
    )
    group.add_argument("--band", type=_non_negative_int, help="slanted band half-width in frames, for dtw")
    group.add_argument(
        "--components",
        type=_positive_int,
        default=4,
        help="eigenpostures of the basis (default: %(default)s)",
    )
    group.add_argument(
        "--whiten",
        action="store_true",
        help="whitened eigenposture coordinates (the paper's) instead of plain PCA scores",
    )


def _method(args: argparse.Namespace) -> Any:
    """The method object the options describe; an option the method does not take is a usage error."""
    classes: dict[str, Any] = {"velocity": Velocity, "adaptive": Adaptive, "fastdtw": FastDtw, "dtw": Dtw}
    classes["repetitions"] = Repetitions
    parameters = classes[args.method].parameters
    given = {name: getattr(args, name) for name in _METHOD_OPTIONS if getattr(args, name) is not None}
    for name in given:
        if name not in parameters:
            raise UsageError(f"--{name.replace('_', '-')} does not apply to --method {args.method}")
    try:
        return method_from_dict({"method": args.method, **given})
    except StylewarpError as exc:
        raise UsageError(str(exc)) from None


def _build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=_PROG,
        description="Time-align motion-capture takes of one gesture performed in different styles.",
        epilog="Run 'stylewarp COMMAND --help' for the options of a command.",
    )

    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True

    align = commands.add_parser(
        "align",
        help="align one take to a reference and warp it onto the reference timeline",
        description="Align OTHER to REF in the eigenposture space of REF and warp OTHER onto REF's timeline.",
    )
    align.add_argument("reference", metavar="REF", help="reference take (BVH or AMASS .npz)")
    align.add_argument("other", metavar="OTHER", help="take to align (BVH or AMASS .npz, same skeleton)")
    _add_method_options(align)
    out = align.add_argument_group("output")
    out.add_argument("--out", metavar="WARPED.bvh", help="write the warped take as BVH")
    out.add_argument("--plot", metavar="FIG.png", help="write the paper's Fig. 3 (coordinates and path)")
    out.add_argument("--poses", metavar="FIG.png", help="write the paper's Fig. 4 (poses at equal time steps)")
    out.add_argument("--json", metavar="RESULT.json", help="write the result (statistics, path, time map)")

    view = commands.add_parser(
        "view",
        help="align one take to a reference and write an HTML page that animates them",
        description="Align OTHER to REF and write one self-contained HTML page (no network): the reference, "
        "OTHER in its own timing and OTHER warped, animated in sync, with the tempo curve and the path.",
    )
    view.add_argument("reference", metavar="REF", help="reference take (BVH or AMASS .npz)")
    view.add_argument("other", metavar="OTHER", help="take to align (BVH or AMASS .npz, same skeleton)")
    _add_method_options(view)
    view.add_argument("--out", metavar="VIEW.html", required=True, help="the HTML page to write")

    compare = commands.add_parser(
        "compare",
        help="align several takes to a reference and write a report, figures and warped takes",
        description="Align every TAKE to REF on one basis and write DIR/report.md, "
        "DIR/report.json, DIR/report.html (animated viewer), DIR/tempo.png, and per take DIR/<take>_fig3.png, "
        "DIR/<take>_poses.png and DIR/<take>_warped.bvh.",
    )
    _add_compare_arguments(compare, takes=True)

    corpus = commands.add_parser(
        "corpus",
        help="align every take of a corpus to a reference into a table, with a summary per style",
        description="Align every TAKE (BVH or AMASS .npz files, folders searched recursively for both, or glob "
        "patterns such as \"takes/**/*.bvh\", quoted so that the shell leaves them alone) to REF on one basis "
        "and write one row per take to --out (Parquet or CSV, by its extension) and the time maps and paths "
        "beside it (<out>.maps.npz). A take that fails is a row with its error. Rerunning with the same --out "
        "skips the takes already done. Prints a summary per style (median duration ratio, tempo range, longest "
        "run, failures); the alignments' warnings go to stderr, with a count per kind at the end.",
    )
    corpus.add_argument("reference", metavar="REF", help="reference take (BVH or AMASS .npz)")
    corpus.add_argument(
        "takes", metavar="TAKE", nargs="+", help="takes: BVH or .npz files, folders (recursive) or glob patterns"
    )
    corpus.add_argument(
        "--out", metavar="TABLE.parquet|TABLE.csv", required=True, help="the table to write (.parquet or .csv)"
    )
    corpus.add_argument("--csv", action="store_true", help="also write the table as CSV beside it (TABLE.csv)")
    _add_method_options(corpus)
    engine = corpus.add_mutually_exclusive_group()
    engine.add_argument("--scheduler", metavar="ADDRESS", help="run on the Dask cluster at ADDRESS (tcp://host:port)")
    engine.add_argument(
        "--threads",
        "--workers",  # the former name
        dest="threads",
        type=_positive_int,
        help="local threads (default: one per core)",
    )
    corpus.add_argument("--quiet", action="store_true", help="no progress bar and no summary")

    average = commands.add_parser(
        "average",
        help="the fundamental motion of several takes (DTW barycenter averaging with Karcher means)",
        description="Average TAKES (at least 2, same skeleton) into one motion whose timing they share: start "
        "from the medoid take (or --reference), align every take to the average, set each frame's joint "
        "rotations to the Karcher mean of the rotations matched to it (root translation: their mean), repeat "
        "while the total alignment cost falls by at least --tol. Writes the average as BVH.",
    )
    average.add_argument("takes", metavar="TAKE", nargs="+", help="takes to average (BVH or AMASS .npz, same skeleton)")
    average.add_argument("--out", metavar="MEAN.bvh", required=True, help="the average motion to write (BVH)")
    average.add_argument("--plot", metavar="SPREAD.png", help="write the spread per frame and the cost per iteration")
    average.add_argument("--json", metavar="RESULT.json", help="write the result (costs, spread, time maps)")
    average.add_argument(
        "--reference", metavar="REF", help="start from this take instead of the medoid (BVH or AMASS .npz)"
    )
    average.add_argument(
        "--iterations", type=_non_negative_int, default=10, help="most updates of the average (default: %(default)s)"
    )
    average.add_argument(
        "--tol",
        type=float,
        default=1e-3,
        help="stop when the cost falls by less than this share (default: %(default)s)",
    )
    _add_method_options(average)
    average.set_defaults(method="dtw")  # exact DTW minimises the averaged cost (docs/evaluation.md, "Averaging")
    find = commands.add_parser(
        "find",
        help="find where a gesture occurs inside a long take",
        description="Search LONG for the K best non-overlapping matches of QUERY (their joint velocities weighted by "
        "QUERY's activity, QUERY trimmed to its active span, the starts at rest skipped; banded DTW with "
        "lower-bound pruning) and print each match's frames, time and cost.",
    )
    find.add_argument("query", metavar="QUERY", help="the gesture to look for (BVH or AMASS .npz)")
    find.add_argument(
        "long", metavar="LONG", help="the take to search (BVH or AMASS .npz, same skeleton and frame rate)"
    )
    find.add_argument("--k", type=_positive_int, default=5, help="matches to report (default 5)")
    find.add_argument("--band", type=_non_negative_int, help="band half-width in frames (default 10%% of QUERY)")
    find.add_argument(
        "--exclusion", type=_positive_int, help="minimum frames between match starts (default: half QUERY)"
    )
    find.add_argument("--max-run", type=_positive_int, dest="max_run", help="at most this many holds or skips in a row")
    find.add_argument(
        "--features", choices=("velocity", "eigenpostures"), default="velocity",
        help="what is compared: joint velocities (default) or eigenposture scores on QUERY's basis",
    )
    find.add_argument(
        "--no-rest", action="store_true", dest="no_rest",
        help="search the whole QUERY at every start (no rest rule: idle stretches then match each other)",
    )
    find.add_argument(
        "--components", type=_positive_int, default=4, help="eigenpostures of QUERY's basis (--features eigenpostures)"
    )
    find.add_argument("--json", metavar="MATCHES.json", help="write the matches (with paths) and the pruning counts")

    annotate = commands.add_parser(
        "annotate",
        help="carry the annotations of a reference take (ELAN .eaf or CSV) onto other takes",
        description="Align every TAKE to REF on one basis and carry every tier of ANNOTATIONS (an ELAN .eaf "
        "file or a CSV file with the columns tier,start_s,end_s,label, on REF's timeline) onto each TAKE's "
        "timeline through the time map: DIR/<take>.eaf (linked to the take as its media) or DIR/<take>.csv, "
        "the format of ANNOTATIONS. Existing files are overwritten (and said so); inputs never.",
    )
    annotate.add_argument("reference", metavar="REF", help="reference take (BVH or AMASS .npz)")
    annotate.add_argument("annotations", metavar="ANNOTATIONS", help="REF's annotations (.eaf or .csv)")
    annotate.add_argument("takes", metavar="TAKE", nargs="+", help="takes to annotate (BVH or AMASS .npz)")
    annotate.add_argument("--out-dir", metavar="DIR", required=True, help="folder for the annotation files")
    _add_method_options(annotate)
    annotate.add_argument("--threads", type=_positive_int, help="worker threads (default: all cores)")
    annotate.add_argument("--quiet", action="store_true", help="no progress bar and no listing of the files")

    retime = commands.add_parser(
        "retime",
        help="play a take with another take's timing, or at a tempo",
        description="Write TAKE played with the timing of --timing-of OTHER (TAKE aligned to OTHER and played "
        "along the inverse time map: TAKE's poses, OTHER's frame count) or at a constant --tempo (seconds of "
        "TAKE per second of the result: 2 plays it twice as fast), as BVH.",
    )
    retime.add_argument("take", metavar="TAKE", help="the take to play (BVH or AMASS .npz)")
    timing = retime.add_mutually_exclusive_group(required=True)
    timing.add_argument("--timing-of", metavar="OTHER", help="a take of the same gesture whose timing to take")
    timing.add_argument("--tempo", type=float, help="a constant tempo > 0")
    retime.add_argument("--out", metavar="RETIMED.bvh", required=True, help="the retimed take to write (BVH)")
    _add_method_options(retime)

    blend = commands.add_parser(
        "blend",
        help="blend takes of one gesture in different styles (timing and poses) into one take",
        description="Align every TAKE to a common timeline (--reference, or the takes' average motion), blend "
        "their time maps with --weights (the timing) and per frame their joint rotations (weighted Karcher "
        "mean) and root translations (headings aligned to the heaviest take's), and write the blend as BVH.",
    )
    blend.add_argument("takes", metavar="TAKE", nargs="+", help="takes to blend (BVH or AMASS .npz, same skeleton)")
    blend.add_argument("--weights", metavar="W", type=float, nargs="+", required=True,
                       help="one weight per take, >= 0 (normalised to sum 1)")
    blend.add_argument("--out", metavar="BLEND.bvh", required=True, help="the blended take to write (BVH)")
    blend.add_argument("--reference", metavar="REF", help="the common timeline (default: the average motion)")
    blend.add_argument(
        "--html", metavar="VIEW.html", help="also write a page that animates the blend beside its inputs"
    )
    _add_method_options(blend)

    demo = commands.add_parser(
        "demo",
        help="compare the sample takes shipped with stylewarp (bye: normal vs angry, old, tired)",
        description="Run 'compare' on sample takes shipped inside the package (Bandai Namco Research Motion "
        "Dataset, CC BY-NC 4.0) and print what was written.",
    )
    _add_compare_arguments(demo, takes=False)
    return parser


def _add_compare_arguments(parser: argparse.ArgumentParser, takes: bool) -> None:
    if takes:
        parser.add_argument("reference", metavar="REF", help="reference take (BVH or AMASS .npz)")
        parser.add_argument(
            "takes", metavar="TAKE", nargs="+", help="takes to compare (BVH or AMASS .npz, same skeleton)"
        )
        parser.add_argument("--out-dir", metavar="DIR", required=True, help="folder for the report and files")
        parser.add_argument("--json", metavar="REPORT.json", help="also write the report (with time maps) here")
        parser.add_argument("--csv", metavar="TABLE.csv", help="write the per-take table as CSV")
    else:
        parser.add_argument(
            "--out-dir",
            metavar="DIR",
            default="stylewarp-demo",
            help="output folder (default: ./%(default)s)",
        )
    _add_method_options(parser)
    parser.add_argument("--threads", type=_positive_int, help="worker threads (default: all cores)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar and no listing of the files")


# ---------------------------------------------------------------------------------------------- commands
def _summary_line(result: Any) -> str:
    tempo = result.tempo_statistics()
    return (
        f"cost {result.cost:.4g}, distance {result.distance:.4g}, longest run {result.longest_run}, "
        f"non-diagonal steps {result.non_diagonal_share:.1%}, duration ratio {result.duration_ratio:.3f}, "
        f"tempo {tempo['min']:.2f}-{tempo['max']:.2f} (mean {tempo['mean']:.2f})"
    )


def _write_text(path: Path, text: str) -> None:
    write_atomically(path, [text.encode("utf-8")])


def _write_json(path: Path, data: Any) -> None:
    _write_text(path, json.dumps(data, indent=2) + "\n")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (a.exists() and b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def _check_outputs(outputs: Sequence[tuple[str, Path, str]], inputs: Sequence[Any]) -> dict[Path, bool]:
    """Checks every output before any work is done: ``(option, path, kind)`` with kind ``"figure"``,
    ``"bvh"`` or ``"json"``. Refuses a directory, a missing folder, an input file, two outputs on one path
    and a figure format matplotlib cannot write. Returns ``{path: whether it exists already}``."""
    input_paths = [Path(os.fspath(p)) for p in inputs if isinstance(p, (str, os.PathLike))]
    seen: dict[Path, str] = {}
    exists: dict[Path, bool] = {}
    for option, path, kind in outputs:
        if path.is_dir():
            raise UsageError(f"{option} {path} is a directory; give the path of a file")
        parent = path.parent if str(path.parent) else Path(".")
        if not parent.is_dir():
            raise UsageError(f"{option} {path}: the folder {parent} does not exist")
        for source in input_paths:
            if _same_file(path, source):
                raise UsageError(f"{option} {path} is an input file; writing it would destroy the input")
        for other_path, other_option in seen.items():
            if _same_file(path, other_path):
                raise UsageError(f"{option} and {other_option} both write {path}; give each its own file")
        if kind == "figure":
            try:
                figure_format(path)
            except ValueError as exc:
                raise UsageError(f"{option}: {exc}") from None
        seen[path] = option
        exists[path] = path.exists()
    return exists


def _wrote(path: Path, what: str, existed: bool) -> str:
    return f"{'overwrote' if existed else 'wrote'} {path} ({what})"


def _cmd_align(args: argparse.Namespace) -> int:
    method = _method(args)
    requested = [
        ("--out", args.out, "bvh"),
        ("--plot", args.plot, "figure"),
        ("--poses", args.poses, "figure"),
        ("--json", args.json, "json"),
    ]
    outputs = [(option, Path(path), kind) for option, path, kind in requested if path]
    existed = _check_outputs(outputs, [args.reference, args.other])
    result = align(args.reference, args.other, method=method, n_components=args.components, whiten=args.whiten)
    written = []
    if args.out:
        write_bvh(result.warped, args.out)
        what = f"warped take, {_plural(len(result.warped), 'frame')}"
        written.append(_wrote(Path(args.out), what, existed[Path(args.out)]))
    if args.plot:
        result.plot(args.plot)
        written.append(_wrote(Path(args.plot), "Fig. 3", existed[Path(args.plot)]))
    if args.poses:
        result.plot_poses(args.poses)
        written.append(_wrote(Path(args.poses), "Fig. 4", existed[Path(args.poses)]))
    if args.json:
        _write_json(Path(args.json), result.to_dict())
        written.append(_wrote(Path(args.json), "result", existed[Path(args.json)]))
    print(
        f"aligned {readable_text(args.other)} ({_plural(len(result.other), 'frame')}) to "
        f"{readable_text(args.reference)} "
        f"({_plural(len(result.reference), 'frame')}) with {describe_method(result.method)}"
    )
    print(_summary_line(result))
    for line in written:
        print(line)
    _print_warnings(result.warnings)
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    method = _method(args)
    out = Path(args.out)
    existed = _check_outputs([("--out", out, "html")], [args.reference, args.other])
    result = align(args.reference, args.other, method=method, n_components=args.components, whiten=args.whiten)
    result.to_html(out, names=(file_label(args.reference), file_label(args.other)))
    print(
        f"aligned {readable_text(args.other)} ({_plural(len(result.other), 'frame')}) to "
        f"{readable_text(args.reference)} "
        f"({_plural(len(result.reference), 'frame')})"
    )
    print(_summary_line(result))
    print(_wrote(out, "viewer", existed[out]))
    _print_warnings(result.warnings)
    return 0


def _plural(n: int, word: str, plural: str | None = None) -> str:
    """``"1 match"``, ``"2 matches"``: a count and its noun (``plural`` where adding ``s`` or ``es`` is wrong)."""
    if n == 1:
        return f"{n} {word}"
    return f"{n} {plural or (word + 'es' if word.endswith(('s', 'sh', 'ch', 'x')) else word + 's')}"


def _print_warnings(lines: Sequence[str], prefix: str = "") -> None:
    for line in lines:
        print(f"{_PROG}: warning: {prefix}{line}", file=sys.stderr)


#: The numbers of a warning (times, shares, frame counts): what differs between two warnings of one kind.
_NUMBER = re.compile(r"\d+(?:\.\d+)?")


def _warning_kind(line: str) -> str:
    """What kind of warning a line is: its text with every number replaced by ``…`` (``"the path skips for
    … s at … s of the reference (… s of the other take)"``)."""
    return _NUMBER.sub("…", line)


def _print_warning_counts(lines: Sequence[str]) -> None:
    """After the warnings of many takes: one line on stderr counting them per kind, most frequent first
    (``stylewarp: 3 warnings: 2 × "…", 1 × "…"``); nothing without warnings."""
    if not lines:
        return
    counts = collections.Counter(_warning_kind(line) for line in lines)
    kinds = ", ".join(f'{n} × "{kind}"' for kind, n in sorted(counts.items(), key=lambda item: (-item[1], item[0])))
    print(f"{_PROG}: {_plural(len(lines), 'warning')}: {kinds}", file=sys.stderr)


def _report_warnings(by_take: Sequence[tuple[str, Sequence[str]]]) -> None:
    """The warnings of several takes on stderr, one line each (``stylewarp: warning: <take>: ...``), then
    their count per kind."""
    every: list[str] = []
    for name, lines in by_take:
        _print_warnings(lines, f"{name}: ")
        every.extend(lines)
    _print_warning_counts(every)


def _safe_names(names: Sequence[str]) -> list[str]:
    """File-name stems for the takes: unsafe characters replaced by ``_``, and made unique (``t_a``, ``t_a-2``)
    where two names would otherwise share a stem, so that no take's files overwrite another's."""
    stems: list[str] = []
    taken: set[str] = set()
    for name in names:
        stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in name).lstrip(".") or "take"
        unique, k = stem, 2
        while unique.lower() in taken:
            unique, k = f"{stem}-{k}", k + 1
        taken.add(unique.lower())
        stems.append(unique)
    return stems


def _run_compare(args: argparse.Namespace, reference: Any, takes: Any) -> list[str]:
    """Aligns, then writes the report, figures and warped takes into ``args.out_dir``; returns one line per
    file written."""
    method = _method(args)
    out_dir = Path(args.out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--out-dir {out_dir} exists and is not a folder")
    names = list(takes) if isinstance(takes, dict) else [file_label(t) for t in takes]
    stems = _safe_names(names)
    planned = [("report.md", "report"), ("report.json", "report"), ("report.html", "viewer")]
    planned.append(("tempo.png", "tempo curves"))
    for stem in stems:
        planned += [(f"{stem}_fig3.png", "Fig. 3"), (f"{stem}_poses.png", "Fig. 4"), (f"{stem}_warped.bvh", "warped")]
    inputs = [reference, *(takes.values() if isinstance(takes, dict) else takes)]
    existed: dict[Path, bool] = {}
    extra = [(option, Path(path)) for option, path in (("--json", getattr(args, "json", None)),
                                                       ("--csv", getattr(args, "csv", None))) if path]
    checked = [(option, path, "file") for option, path in extra]
    if out_dir.is_dir():
        checked += [("--out-dir", out_dir / name, "file") for name, _ in planned]
    existed = _check_outputs(checked, inputs)
    unique = names if len(set(names)) == len(names) else stems  # two files of one stem: the unique stems
    comparison = compare_styles(
        reference,
        dict(takes) if isinstance(takes, dict) else dict(zip(unique, takes)),
        method=method,
        n_components=args.components,
        whiten=args.whiten,
        threads=args.threads,
        progress=not args.quiet and len(takes) > 1,
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    written: list[str] = []
    left_out: list[str] = []

    def save(name: str, what: str, write: Any) -> None:
        target = out_dir / name
        if name.endswith((".md", ".json")):
            _write_text(target, write())
        else:
            write(target)
        written.append(_wrote(target, what, existed.get(target, False)))

    # Fig. 4 of a take whose skeleton has no bone lengths (AMASS) would be empty: it is left out, and said
    undrawable = {
        name: problem
        for name, result in comparison.alignments.items()
        if (problem := pose_problem(result.reference) or pose_problem(result.other))
    }
    figures = {
        name: [(f"Fig. 3 of {name}", f"{stem}_fig3.png")]
        + ([] if name in undrawable else [(f"Fig. 4 of {name}", f"{stem}_poses.png")])
        for name, stem in zip(comparison.alignments, stems)
    }
    save("report.md", "report", lambda: comparison.to_markdown(tempo_figure="tempo.png", take_figures=figures))
    save("report.json", "report", lambda: comparison.to_json() + "\n")
    save("report.html", "viewer", comparison.to_html)
    save("tempo.png", "tempo curves", comparison.plot)
    for option, path in extra:
        if option == "--json":
            _write_text(path, comparison.to_json() + "\n")
            written.append(_wrote(path, "report", existed.get(path, False)))
        else:
            _write_text(path, comparison.to_csv())
            written.append(_wrote(path, "table", existed.get(path, False)))
    bar = ProgressBar(len(comparison.alignments), "writing", enabled=not args.quiet and len(takes) > 1)
    for k, ((name, result), stem) in enumerate(zip(comparison.alignments.items(), stems)):
        save(f"{stem}_fig3.png", f"Fig. 3 of {name}", result.plot)
        if name in undrawable:
            left_out.append(f"left out {out_dir / f'{stem}_poses.png'}: Fig. 4 of {name} cannot be drawn, "
                            f"{undrawable[name]}")
        else:
            save(f"{stem}_poses.png", f"Fig. 4 of {name}", result.plot_poses)
        save(f"{stem}_warped.bvh", f"{name} warped", lambda p, r=result: write_bvh(r.warped, p))
        bar.update(k + 1, name)
    bar.close()
    if not args.quiet:
        for name, result in comparison.alignments.items():
            print(f"{name}: {_summary_line(result)}")
        for line in left_out:
            print(line)
    _report_warnings([(name, result.warnings) for name, result in comparison.alignments.items()])
    return written


def _cmd_compare(args: argparse.Namespace) -> int:
    written = _run_compare(args, args.reference, args.takes)
    if not args.quiet:
        print(f"{_plural(len(written), 'file')} in {args.out_dir}:")
        for line in written:
            print(f"  {line}")
    return 0


@contextlib.contextmanager
def _demo_files() -> Iterator[tuple[Path, dict[str, Path]]]:
    """The demo takes as filesystem paths (extracted to a temporary folder if the package is zipped)."""
    data = importlib.resources.files("stylewarp") / "data"
    with contextlib.ExitStack() as stack:
        reference = stack.enter_context(importlib.resources.as_file(data / DEMO_REFERENCE))
        takes = {
            style: Path(stack.enter_context(importlib.resources.as_file(data / name)))
            for style, name in DEMO_TAKES.items()
        }
        yield Path(reference), takes


def _cmd_demo(args: argparse.Namespace) -> int:
    with _demo_files() as (reference, takes):
        if not args.quiet:
            print(
                f"demo: aligning the bye takes {', '.join(takes)} to {reference.stem} "
                "(Bandai Namco Research Motion Dataset, CC BY-NC 4.0, (c) 2022 Bandai Namco Research Inc.)"
            )
        written = _run_compare(args, reference, takes)
    if not args.quiet:
        print(f"{_plural(len(written), 'file')} in {os.fspath(Path(args.out_dir).resolve())}:")
        for line in written:
            print(f"  {line}")
    return 0


def _summary_table(summary: Any) -> list[str]:
    """The per-style summary of ``stylewarp corpus`` as aligned text lines."""
    header = ("style", "takes", "failed", "median ratio", "tempo range", "longest run")
    lines = [header]
    for row in summary.to_dict("records"):
        ok = row["takes"] > row["failed"]
        lines.append(
            (
                str(row["style"]),
                str(row["takes"]),
                str(row["failed"]),
                f"{row['median_duration_ratio']:.3f}" if ok else "-",
                f"{row['tempo_min']:.2f}-{row['tempo_max']:.2f}" if ok else "-",
                str(row["longest_run"]) if ok else "-",
            )
        )
    widths = [max(len(line[k]) for line in lines) for k in range(len(header))]
    return ["  ".join(cell.ljust(w) if k == 0 else cell.rjust(w) for k, (cell, w) in enumerate(zip(line, widths)))
            for line in lines]


def _cmd_corpus(args: argparse.Namespace) -> int:
    method = _method(args)
    out = Path(args.out)
    try:
        kind = table_format(out)
    except ValueError as exc:
        raise UsageError(f"--out {exc}") from None
    outputs = [("--out", out, "table"), ("--out", maps_path(out), "table")]
    csv_path = out.with_suffix(".csv")
    if args.csv:
        outputs.append(("--csv", csv_path, "table"))
    existed = _check_outputs(outputs, [args.reference, *args.takes])
    client = None
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:
            raise ImportError(
                "--scheduler needs Dask: pip install 'stylewarp[dask]'"
            ) from None
        client = Client(args.scheduler)
    try:
        table = align_corpus(
            args.reference,
            args.takes,
            method=method,
            out=out,
            client=client,
            n_components=args.components,
            whiten=args.whiten,
            threads=args.threads,
            progress=False if args.quiet else None,
        )
    finally:
        if client is not None:
            client.close()
    if args.csv:
        _write_text(csv_path, table.to_csv(index=False))
    failed = int(table["error"].notna().sum())
    if not args.quiet:
        print(
            f"aligned {len(table) - failed} of {_plural(len(table), 'take')} to {args.reference} with "
            f"{method.name} ({table.attrs['computed']} computed, {table.attrs['resumed']} from a previous run)"
        )
        for line in _summary_table(style_summary(table)):
            print(line)
        written_as = {"csv": "CSV", "parquet": "Parquet"}[kind]
        print(_wrote(out, f"table as {written_as}, {_plural(len(table), 'row')}", existed[out]))
        print(_wrote(maps_path(out), "time maps and paths", existed[maps_path(out)]))
        if args.csv:
            print(_wrote(csv_path, "table as CSV", existed[csv_path]))
    for name, error in zip(table["name"], table["error"]):
        if isinstance(error, str):
            print(f"{_PROG}: warning: {name}: failed: {error}", file=sys.stderr)
    _report_warnings([
        (name, text.split("\n"))
        for name, text in zip(table["name"], table["warnings"])
        if isinstance(text, str) and text
    ])
    return 1 if failed == len(table) else 0  # some takes failing is data to report; all failing is an error


def _cmd_average(args: argparse.Namespace) -> int:

    if len(args.takes) < 2:
        raise UsageError(f"average needs at least 2 takes; got {len(args.takes)}")
    if not (args.tol >= 0 and args.tol != float("inf")):
        raise UsageError(f"--tol must be a finite number >= 0; got {args.tol}")
    method = _method(args)
    requested = [("--out", args.out, "bvh"), ("--plot", args.plot, "figure"), ("--json", args.json, "json")]
    outputs = [(option, Path(path), kind) for option, path, kind in requested if path]
    inputs = [*args.takes, *([args.reference] if args.reference else [])]
    existed = _check_outputs(outputs, inputs)
    result = average_motion(
        args.takes,
        reference=args.reference,
        method=method,
        iterations=args.iterations,
        tol=args.tol,
        n_components=args.components,
        whiten=args.whiten,
    )
    write_bvh(result.motion, args.out)
    written = [_wrote(Path(args.out), f"average, {_plural(len(result.motion), 'frame')}", existed[Path(args.out)])]
    if args.plot:
        result.plot(args.plot)
        written.append(_wrote(Path(args.plot), "spread and costs", existed[Path(args.plot)]))
    if args.json:
        _write_json(Path(args.json), result.to_dict())
        written.append(_wrote(Path(args.json), "result", existed[Path(args.json)]))
    costs = " -> ".join(f"{c:.4g}" for c in result.costs)
    print(
        f"averaged {_plural(len(result.alignments), 'take')} with {describe_method(result.method)}, starting "
        f"from {result.start}: {_plural(result.iterations, 'update')}, stopped: {result.stopped}"
    )
    print(f"total cost {costs}; mean spread {np.degrees(result.spread.mean()):.2f} deg")
    for line in written:
        print(line)
    _report_warnings([(name, alignment.warnings) for name, alignment in result.alignments.items()])
    return 0


def _cmd_find(args: argparse.Namespace) -> int:
    requested = [("--json", Path(args.json), "json")] if args.json else []
    existed = _check_outputs(requested, [args.query, args.long])
    method = Dtw(max_run=args.max_run)
    result = find(
        args.query, args.long, k=args.k, method=method, band=args.band, exclusion=args.exclusion,
        n_components=args.components, features=args.features, rest=None if args.no_rest else REST_SHARE,
    )
    first, last = result.query_span
    print(
        f"searched {args.long} for {args.query} (its frames {first}-{last}): {_plural(len(result), 'match')}, "
        f"{_plural(result.candidates, 'candidate')}, {result.pruned_share:.1%} skipped at rest or pruned by the "
        "lower bounds, "
        f"{result.abandoned} abandoned (band {result.band}, exclusion {_plural(result.exclusion, 'frame')})"
    )
    for rank, match in enumerate(result, start=1):
        seconds = "" if match.start_time is None else f" ({match.start_time:.2f} s)"
        print(f"{rank}. frames {match.start}-{match.end}{seconds}, cost {match.cost:.4g}")
    if args.json:
        data = {"query": os.fspath(args.query), "long": os.fspath(args.long), "method": method.to_dict(),
                **result.to_dict()}
        _write_json(Path(args.json), data)
        print(_wrote(Path(args.json), "matches", existed[Path(args.json)]))
    return 0


def _cmd_annotate(args: argparse.Namespace) -> int:
    suffix = Path(args.annotations).suffix.lower()
    if suffix not in (".eaf", ".csv"):
        raise UsageError(f"ANNOTATIONS must be an ELAN .eaf or a .csv file, got {args.annotations}")
    method = _method(args)
    out_dir = Path(args.out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise UsageError(f"--out-dir {out_dir} exists and is not a folder")
    names = [file_label(t) for t in args.takes]
    stems = _safe_names(names)
    targets = [out_dir / f"{stem}{suffix}" for stem in stems]
    inputs = [args.reference, args.annotations, *args.takes]
    existed = _check_outputs([("--out-dir", t, "file") for t in targets], inputs) if out_dir.is_dir() else {}
    tiers = read_annotations(args.annotations)
    unique = names if len(set(names)) == len(names) else stems
    comparison = compare_styles(
        args.reference,
        dict(zip(unique, args.takes)),
        method=method,
        n_components=args.components,
        whiten=args.whiten,
        threads=args.threads,
        progress=not args.quiet and len(args.takes) > 1,
    )
    # every take's tiers are transferred (and checked for ELAN) before any file is written
    transferred = []
    for name, result in comparison.alignments.items():
        moved = {tier: result.transfer(intervals) for tier, intervals in tiers.items()}
        if suffix == ".eaf":
            check_eaf_times(moved)
        transferred.append((name, moved))
    out_dir.mkdir(parents=True, exist_ok=True)
    written = []
    count = sum(len(intervals) for intervals in tiers.values())
    for (name, moved), take, target in zip(transferred, args.takes, targets):
        write_annotations(target, moved, media=take)
        what = f"{_plural(count, 'annotation')} on {_plural(len(moved), 'tier')} for {name}"
        written.append(_wrote(target, what, existed.get(target, False)))
    if not args.quiet:
        for name, result in comparison.alignments.items():
            print(f"{name}: {_summary_line(result)}")
        print(f"{_plural(len(written), 'file')} in {out_dir}:")
        for line in written:
            print(f"  {line}")
    _report_warnings([(name, result.warnings) for name, result in comparison.alignments.items()])
    return 0


def _cmd_retime(args: argparse.Namespace) -> int:
    if args.tempo is not None and not (args.tempo > 0 and args.tempo != float("inf")):
        raise UsageError(f"--tempo must be a finite number > 0; got {args.tempo}")
    method = _method(args)
    out = Path(args.out)
    existed = _check_outputs([("--out", out, "bvh")], [args.take, *([args.timing_of] if args.timing_of else [])])
    if args.timing_of:
        result = align(args.take, args.timing_of, method=method, n_components=args.components, whiten=args.whiten)
        retimed = result.retimed
        how = f"with the timing of {readable_text(args.timing_of)} ({_summary_line(result)})"
        warnings = result.warnings
    else:
        take = load_motion(args.take, "take")
        retimed = retime(take, tempo=args.tempo)
        how, warnings = f"at tempo {args.tempo:g}", []
    write_bvh(retimed, out)
    print(f"played {readable_text(args.take)} {how}")
    print(_wrote(out, f"retimed take, {_plural(len(retimed), 'frame')}", existed[out]))
    _print_warnings(warnings)
    return 0


def _cmd_blend(args: argparse.Namespace) -> int:
    if len(args.takes) < 2:
        raise UsageError(f"blend needs at least 2 takes; got {len(args.takes)}")
    if len(args.weights) != len(args.takes):
        raise UsageError(f"--weights needs one weight per take ({len(args.takes)}); got {len(args.weights)}")
    if any(not (w >= 0 and w != float("inf")) for w in args.weights) or sum(args.weights) <= 0:
        raise UsageError(f"--weights must be finite, >= 0 and not all 0; got {args.weights}")
    method = _method(args)
    out = Path(args.out)
    inputs = [*args.takes, *([args.reference] if args.reference else [])]
    requested = [("--out", out, "bvh"), *([("--html", Path(args.html), "html")] if args.html else [])]
    existed = _check_outputs(requested, inputs)
    takes = [load_motion(take, f"take {readable_text(take)}") for take in args.takes]
    result = blend(takes, args.weights, reference=args.reference, method=method, n_components=args.components)
    write_bvh(result, out)
    written = [_wrote(out, f"blend, {_plural(len(result), 'frame')}", existed[out])]
    if args.html:
        names = _safe_names([file_label(t) for t in args.takes])
        write_html(args.html, blend_html(result, dict(zip(names, takes))))
        written.append(_wrote(Path(args.html), "viewer", existed[Path(args.html)]))
    frames = ", ".join(f"{readable_text(t)} {_plural(len(m), 'frame')}" for t, m in zip(args.takes, takes))
    weights = ", ".join(f"{w:g}" for w in args.weights)
    timeline = "the average motion" if args.reference is None else readable_text(args.reference)
    print(f"blended {frames} with weights {weights} on the timeline of {timeline}")
    for line in written:
        print(line)
    return 0


_COMMANDS = {
    "align": _cmd_align,
    "find": _cmd_find,
    "view": _cmd_view,
    "compare": _cmd_compare,
    "corpus": _cmd_corpus,
    "demo": _cmd_demo,
    "average": _cmd_average,
    "annotate": _cmd_annotate,
    "blend": _cmd_blend,
    "retime": _cmd_retime,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Runs the command line; returns the exit status (0 success, 1 bad data, 2 usage)."""
    parser = _build_parser()
    try:
        args = parser.parse_args(argv)
        with warnings.catch_warnings():
            # the commands print the alignments' warnings themselves, one line each

            warnings.simplefilter("ignore", AlignmentWarning)
            return _COMMANDS[args.command](args)
    except UsageError as exc:
        print(f"{_PROG}: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, OSError, ImportError) as exc:
        print(f"{_PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{_PROG}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug, not bad input: still one line, with a way to get the traceback
        if os.environ.get("STYLEWARP_DEBUG"):
            raise
        print(
            f"{_PROG}: error: internal error ({type(exc).__name__}: {_one_line(exc)}); please report it, "
            "rerun with STYLEWARP_DEBUG=1 for the traceback",
            file=sys.stderr,
        )
        return 1


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror and exc.filename:
        text = f"{exc.filename}: {exc.strerror}"
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


if __name__ == "__main__":
    sys.exit(main())
