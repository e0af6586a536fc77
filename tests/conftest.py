"""Shared pytest hooks: the property-based tests count the inputs they tried, and the counts
are printed at the end of the run."""

from __future__ import annotations

import os
from collections import Counter
from typing import Any

import pytest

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


def robots_missing(what: str = "example-robot-data is not installed", module: bool = False) -> None:
    """Called by a test that needs ``example-robot-data`` when it is missing: the test fails, as
    the corpora must be present wherever the tests run (``.[test]`` installs them), unless
    ``GZMP_ALLOW_MISSING_ROBOTS=1`` asks to skip it."""
    if os.environ.get("GZMP_ALLOW_MISSING_ROBOTS") == "1":
        pytest.skip(f"{what} (GZMP_ALLOW_MISSING_ROBOTS=1)", allow_module_level=module)
    pytest.fail(
        f"{what}: pip install example-robot-data (GZMP_ALLOW_MISSING_ROBOTS=1 skips these tests)",
        pytrace=False,
    )


@pytest.fixture
def example_robot_data_required() -> None:
    """Fails (or skips, see `robots_missing`) a test when example-robot-data is missing."""
    from gzmp import robots

    if robots.example_robot_data() is None:
        robots_missing()
