"""Rewriting a benchmark script's results block in the README or in a page of the documentation (``docs/``).

Each script owns one block, between ``<!-- NAME:begin -->`` and ``<!-- NAME:end -->`` lines, and regenerates it
(``--readme``) from the numbers it has just measured, so that the tables are never edited by hand. ``BLOCKS``
says which file holds each block: the README keeps one results table and one speed table, the rest lives on the
documentation's performance page.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PERFORMANCE = ROOT / "docs" / "performance.md"
EVALUATION = ROOT / "docs" / "evaluation.md"

#: The file that holds each block, by block name (the name of the script that writes it).
BLOCKS: dict[str, Path] = {
    "bench_dtw": README,
    "eval_out_of_sample": README,
    "eval_out_of_sample_details": EVALUATION,
    "eval_default_ideas": EVALUATION,
    "eval_same_gesture": EVALUATION,
    "eval_repetitions_out_of_sample": EVALUATION,
    "eval_find_takes": EVALUATION,
    "bench_align": PERFORMANCE,
    "bench_io": PERFORMANCE,
    "bench_memory": PERFORMANCE,
    "bench_multilevel": PERFORMANCE,
}


def load_average() -> str:
    """The 1-minute load average, to print next to numbers measured on a shared machine."""
    return f"{os.getloadavg()[0]:.1f}"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown table of string cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def block_file(name: str) -> Path:
    """The file that holds block `name` (``BLOCKS``; the README for a block not listed there)."""
    return BLOCKS.get(name, README)


def replace_block(name: str, body: str, path: Path | None = None) -> None:
    """Replaces the text between the ``<!-- name:begin -->`` and ``<!-- name:end -->`` lines of `path` (by
    default the file ``BLOCKS`` names for the block) by `body` (ValueError if the markers are missing, out of
    order or there twice)."""
    path = block_file(name) if path is None else path
    text = path.read_text(encoding="utf-8")
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    start, stop = text.find(begin), text.find(end)
    if start < 0 or stop < start or text.count(begin) != 1 or text.count(end) != 1:
        raise ValueError(f"{path} has no single '{begin}' ... '{end}' block")
    text = text[: start + len(begin)] + "\n" + body.strip("\n") + "\n" + text[stop:]
    path.write_text(text, encoding="utf-8")
    print(f"rewrote the {name} block of {path}")


def publish(script: str, title: str, header: list[str], rows: list[list[str]], rewrite: bool) -> None:
    """Prints the Markdown table of `rows`; with `rewrite`, also makes it the `script` block (of the file
    ``BLOCKS`` names), after the line ``title (`python benches/SCRIPT.py --readme`, load average L):``."""
    table = markdown_table(header, rows)
    print(table)
    if rewrite:
        command = f"`python benches/{script}.py --readme`"
        replace_block(script, f"{title} ({command}, load average {load_average()}):\n\n{table}")
