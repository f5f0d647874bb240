"""A dependency-free progress bar on stderr for long batches (drawn only when stderr is a terminal)."""

from __future__ import annotations

import sys
from typing import TextIO


class ProgressBar:
    """``[#####.....] 3/8 label`` redrawn in place on a terminal; silent when disabled or not on a TTY.

    Call :meth:`update` with the number of items done, :meth:`close` at the end (it finishes the line).
    """

    def __init__(
        self, total: int, label: str = "", enabled: bool = True, stream: TextIO | None = None
    ) -> None:
        """A bar over ``total`` items; draws nothing when ``enabled=False`` or ``stream`` (default stderr) is
        not a terminal."""
        self.total = max(int(total), 0)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(enabled) and self.total > 0 and bool(isatty and isatty())
        self._drawn = False

    def update(self, done: int, label: str | None = None) -> None:
        """Redraws the bar with ``done`` of ``total`` items finished (and an optional new label)."""
        if label is not None:
            self.label = label
        if not self.enabled:
            return
        width = 30
        filled = int(round(width * min(done, self.total) / self.total))
        bar = "#" * filled + "." * (width - filled)
        self.stream.write(f"\r[{bar}] {done}/{self.total} {self.label}\x1b[K")
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """Ends the bar's line (nothing happens if it never drew)."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False
