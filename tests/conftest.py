"""Shared pytest hooks: the property-based tests count the inputs they tried, and the counts
are printed at the end of the run."""

from __future__ import annotations

from collections import Counter
from typing import Any

INPUTS_TRIED: Counter[str] = Counter()
REFUSED: Counter[str] = Counter()


def count_input(entry_point: str) -> None:
    """Records one generated input for ``entry_point``."""
    INPUTS_TRIED[entry_point] += 1


def count_refused(entry_point: str) -> None:
    """Records that ``entry_point`` refused an input with a gzmp error."""
    REFUSED[entry_point] += 1


def pytest_terminal_summary(terminalreporter: Any) -> None:
    if not INPUTS_TRIED:
        return
    terminalreporter.section("inputs tried by the property-based and fuzz tests")
    terminalreporter.write_line(f"{'entry point':32s} {'tried':>6s} {'refused':>8s}")
    for name, n in sorted(INPUTS_TRIED.items()):
        terminalreporter.write_line(f"{name:32s} {n:6d} {REFUSED[name]:8d}")
    terminalreporter.write_line(f"{'total':32s} {sum(INPUTS_TRIED.values()):6d}")
