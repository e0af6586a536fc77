"""A one-line progress bar on stderr for anything that takes more than a couple of seconds.

Shown only when stderr is a terminal (or when asked for); ``GZMP_NO_PROGRESS=1`` or the CLI's
``--no-progress`` turn it off, so logs and CI output stay clean.
"""

from __future__ import annotations

import os
import sys
import time
from typing import TextIO

__all__ = ["ProgressBar", "progress_default"]


def progress_default(stream: TextIO | None = None) -> bool:
    """Whether a bar is shown by default: stderr is a terminal and GZMP_NO_PROGRESS is unset."""
    stream = sys.stderr if stream is None else stream
    if os.environ.get("GZMP_NO_PROGRESS", "") not in ("", "0"):
        return False
    isatty = getattr(stream, "isatty", None)
    return bool(isatty and isatty())


class ProgressBar:
    """``label [#########---------]  45%  2.3 s`` redrawn in place.

    ``enabled``: True always draws, False never, None (default) follows
    :func:`progress_default`. ``update(done, total)`` redraws at most every 0.1 s (and always
    at the end); ``close()`` ends the line.
    """

    def __init__(
        self,
        label: str,
        *,
        enabled: bool | None = None,
        stream: TextIO | None = None,
        width: int = 30,
    ) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.enabled = progress_default(self.stream) if enabled is None else bool(enabled)
        self.label = label
        self.width = width
        self._start = time.perf_counter()
        self._last = -1.0
        self._open = False

    def update(self, done: float, total: float) -> None:
        """Shows ``done`` of ``total``."""
        if not self.enabled:
            return
        now = time.perf_counter()
        if done < total and now - self._last < 0.1:
            return
        self._last = now
        frac = min(max(done / total, 0.0), 1.0) if total > 0 else 1.0
        filled = round(frac * self.width)
        bar = "#" * filled + "-" * (self.width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {frac:4.0%} {now - self._start:6.1f} s")
        self.stream.flush()
        self._open = True

    def close(self) -> None:
        """Ends the bar's line."""
        if self.enabled and self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False
