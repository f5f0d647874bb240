"""The timing table of a style comparison: its columns and the format of each cell, shared by the Markdown
report (:meth:`stylewarp.StyleComparison.to_markdown`) and the HTML viewer (:mod:`stylewarp.viewer`)."""

from __future__ import annotations

from typing import Any

__all__ = ["MARKDOWN_SPECIAL", "ROW_COLUMNS", "format_cell", "markdown_text"]

#: The timing table's columns: (title, key of :meth:`stylewarp.StyleComparison.rows`).
ROW_COLUMNS = (
    ("take", "take"),
    ("frames", "frames"),
    ("duration ratio", "duration_ratio"),
    ("cost", "cost"),
    ("distance", "distance"),
    ("longest run", "longest_run"),
    ("non-diagonal", "non_diagonal_share"),
    ("tempo mean", "tempo_mean"),
    ("tempo min", "tempo_min"),
    ("tempo max", "tempo_max"),
    ("tempo std", "tempo_std"),
)


#: The characters :func:`markdown_text` escapes: Markdown's inline punctuation, the table's ``|``, and ``&``
#: (an entity) and ``$`` (maths in many renderers).
MARKDOWN_SPECIAL = frozenset("\\`*_{}[]<>()#+!|~&$")


def markdown_text(text: object) -> str:
    """``text`` as literal Markdown text, safe in a table cell, a heading or an image's alt text: every
    character Markdown could read as markup (:data:`MARKDOWN_SPECIAL`, CommonMark's backslash escapes) is
    escaped with a backslash, and line breaks become spaces (a take called ``a_*b*|c`` stays one cell that
    reads ``a_*b*|c``)."""
    flat = " ".join(str(text).splitlines())
    return "".join("\\" + c if c in MARKDOWN_SPECIAL else c for c in flat)


def format_cell(key: str, value: Any) -> str:
    """One cell of the timing table: the take's name as Markdown text, shares as percentages, counts as
    integers, costs to 3 significant digits, the rest to 2 decimals."""
    if key == "take":
        return markdown_text(value)
    if key == "non_diagonal_share":
        return f"{value:.1%}"
    if isinstance(value, int):
        return str(value)
    return f"{value:.3g}" if key in ("cost", "distance") else f"{value:.2f}"
