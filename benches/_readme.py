"""Rewriting a benchmark script's results block in the README.

Each script owns one block, between ``<!-- NAME:begin -->`` and ``<!-- NAME:end -->`` lines, and regenerates it
(``--readme``) from the numbers it has just measured, so that the README's tables are never edited by hand.
"""

from __future__ import annotations

import os
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def load_average() -> str:
    """The 1-minute load average, to print next to numbers measured on a shared machine."""
    return f"{os.getloadavg()[0]:.1f}"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    """A Markdown table of string cells."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def replace_block(name: str, body: str, readme: Path = README) -> None:
    """Replaces the text between the ``<!-- name:begin -->`` and ``<!-- name:end -->`` lines of the README by
    `body` (ValueError if the markers are missing or out of order)."""
    text = readme.read_text(encoding="utf-8")
    begin, end = f"<!-- {name}:begin -->", f"<!-- {name}:end -->"
    start, stop = text.find(begin), text.find(end)
    if start < 0 or stop < start:
        raise ValueError(f"{readme} has no '{begin}' ... '{end}' block")
    text = text[: start + len(begin)] + "\n" + body.strip("\n") + "\n" + text[stop:]
    readme.write_text(text, encoding="utf-8")
    print(f"rewrote the {name} block of {readme}")


def publish(script: str, title: str, header: list[str], rows: list[list[str]], rewrite: bool) -> None:
    """Prints the Markdown table of `rows`; with `rewrite`, also makes it the README's `script` block, after
    the line ``title (`python benches/SCRIPT.py --readme`, load average L):``."""
    table = markdown_table(header, rows)
    print(table)
    if rewrite:
        command = f"`python benches/{script}.py --readme`"
        replace_block(script, f"{title} ({command}, load average {load_average()}):\n\n{table}")
