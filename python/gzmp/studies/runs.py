"""The run list of a study: override dicts keyed by dotted configuration paths, their stable ids,
and the distributions random samples are drawn from.

An override names any key of the configuration file by its dotted path (``"generator.lambda_h"``,
``"walk.disturbance.seed"``, ``"plan.stride"`` …); nothing here knows the schema: a run's
configuration is validated by :func:`gzmp.config.from_dict` when it runs.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from gzmp.errors import InvalidArgumentError

__all__ = [
    "RANDOM_KINDS",
    "check_distribution",
    "config_hash",
    "plain",
    "plan_runs",
    "run_id",
    "with_overrides",
]

RANDOM_KINDS = ("uniform", "log_uniform", "integers", "choice")
"""Distributions of random overrides: ``{kind: [low, high]}`` or ``{"choice": [values]}``."""


def plain(value: Any) -> Any:
    """numpy scalars to Python ones (for TOML-like validation and JSON)."""
    return value.item() if isinstance(value, np.generic) else value


def with_overrides(base: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of the configuration mapping ``base`` with each dotted key of ``overrides``
    set (missing tables are created)."""
    data = copy.deepcopy(dict(base))
    for dotted, value in overrides.items():
        keys = dotted.split(".")
        node = data
        for key in keys[:-1]:
            child = node.setdefault(key, {})
            if not isinstance(child, dict):
                raise InvalidArgumentError(f"override {dotted!r}: {key!r} is not a table")
            node = child
        node[keys[-1]] = plain(value)
    return data


def plan_runs(
    grid: Mapping[str, Iterable[Any]] | None = None,
    random: Mapping[str, Mapping[str, Any]] | None = None,
    samples: int = 0,
    seed: int = 0,
) -> list[dict[str, Any]]:
    """The override dicts of a sweep, in order: every combination of ``grid`` (keys in the
    given order, the last varying fastest), each combined with ``samples`` random draws of
    ``random`` (``{"uniform": [a, b]}``, ``{"log_uniform": [a, b]}``, ``{"integers": [a, b]}``
    inclusive, ``{"choice": [...]}``) from a generator seeded by ``seed``."""
    grid = {k: [plain(v) for v in vs] for k, vs in (grid or {}).items()}
    for key, values in grid.items():
        if not values:
            raise InvalidArgumentError(f"grid[{key!r}] is empty")
    random = dict(random or {})
    if random and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 1):
        raise InvalidArgumentError(f"samples must be an integer >= 1 with random, got {samples!r}")
    draws: list[dict[str, Any]] = [{}]
    if random:
        rng = np.random.default_rng(seed)
        draws = []
        for _ in range(samples):
            draws.append({key: _draw(rng, key, dist) for key, dist in random.items()})
    combos = [dict(zip(grid, values, strict=True)) for values in itertools.product(*grid.values())]
    return [{**c, **d} for c in combos for d in draws]


def check_distribution(key: str, dist: Mapping[str, Any]) -> None:
    """Raises :class:`InvalidArgumentError` unless ``dist`` is a valid distribution of
    :data:`RANDOM_KINDS` (``key`` names it in the message)."""
    _draw(np.random.default_rng(0), key, dist)


def _draw(rng: np.random.Generator, key: str, dist: Mapping[str, Any]) -> Any:
    where = f"random[{key!r}]"
    if not isinstance(dist, Mapping) or len(dist) != 1 or next(iter(dist)) not in RANDOM_KINDS:
        raise InvalidArgumentError(
            f"{where} must be {{kind: args}} with kind in {RANDOM_KINDS}, got {dist!r}"
        )
    kind, args = next(iter(dist.items()))
    if kind == "choice":
        if not isinstance(args, list | tuple) or not args:
            raise InvalidArgumentError(f"{where}: choice needs a non-empty list, got {args!r}")
        return plain(args[int(rng.integers(len(args)))])
    numeric = (
        isinstance(args, list | tuple)
        and len(args) == 2
        and all(
            isinstance(a, int | float) and not isinstance(a, bool) and math.isfinite(a)
            for a in args
        )
    )
    if not numeric or args[0] > args[1]:
        raise InvalidArgumentError(f"{where}: {kind} needs finite bounds [low, high], got {args!r}")
    lo, hi = args
    if kind == "uniform":
        return float(rng.uniform(lo, hi))
    if kind == "log_uniform":
        if not lo > 0:
            raise InvalidArgumentError(f"{where}: log_uniform bounds must be positive, got {args}")
        return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    if not all(float(a).is_integer() for a in args):
        raise InvalidArgumentError(f"{where}: integers needs integer bounds, got {args!r}")
    return int(rng.integers(int(lo), int(hi) + 1))


def config_hash(data: Any) -> str:
    """A short stable hash of plain data (a base configuration, a study's settings)."""
    return hashlib.sha1(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def run_id(overrides: Mapping[str, Any]) -> str:
    """A stable id of one run: a hash of its overrides (the key a rerun skips by)."""
    text = json.dumps({k: plain(v) for k, v in sorted(overrides.items())}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:16]
