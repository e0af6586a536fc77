"""What a study starts from: a base configuration (file, mapping or Config) and the sweep and
tune files (a configuration plus ``[sweep]`` and ``[tune]`` tables)."""

from __future__ import annotations

import copy
import os
from collections.abc import Mapping
from typing import Any

from gzmp import config
from gzmp.errors import ConfigError, InvalidArgumentError
from gzmp.studies.runs import plan_runs

__all__ = ["base_mapping", "load_spec"]


def base_mapping(base: Any) -> dict[str, Any]:
    """The base configuration as a plain mapping (a copy): from a :class:`gzmp.config.Config`,
    a mapping, or a file (a sweep file's ``[sweep]`` and ``[tune]`` tables left out)."""
    if isinstance(base, config.Config):
        return base.to_dict()
    if isinstance(base, str | os.PathLike):
        return load_spec(base)["base"]
    if isinstance(base, Mapping):
        return copy.deepcopy(dict(base))
    raise InvalidArgumentError(
        f"base must be a configuration file, mapping or gzmp.config.Config, got "
        f"{type(base).__name__}"
    )


def load_spec(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Reads a sweep file: a configuration (its usual tables) plus ``[sweep]`` with ``grid``
    (``{"dotted.key" = [values]}`` or ``{range = [start, stop]}``), optional ``random``
    (``{"dotted.key" = {uniform = [a, b]}}``), ``samples`` and ``seed``; and an optional
    ``[tune]`` table (:func:`gzmp.tune`). Returns ``{"base", "grid", "random", "samples",
    "seed", "tune"}``; mistakes are :class:`ConfigError` naming the file, table and key."""
    data = config.read_toml(path)
    section = data.pop("sweep", {})
    tune = data.pop("tune", {})
    for name, table in (("sweep", section), ("tune", tune)):
        if not isinstance(table, Mapping):
            raise ConfigError(f"{path}: [{name}] must be a table, got {table!r}")
    config.from_dict(data, source=str(path))  # the base must be valid on its own
    config.refuse_unknown(section, {"grid", "random", "samples", "seed"}, str(path), "sweep")
    grid_table = section.get("grid", {})
    random = section.get("random", {})
    for name, table in (("sweep.grid", grid_table), ("sweep.random", random)):
        if not isinstance(table, Mapping):
            raise ConfigError(f"{path}: [{name}] must be a table, got {table!r}")
    grid = {}
    for key, values in grid_table.items():
        if isinstance(values, Mapping) and set(values) == {"range"}:
            bounds = values["range"]
            if not (
                isinstance(bounds, list)
                and 1 <= len(bounds) <= 3
                and all(isinstance(b, int) and not isinstance(b, bool) for b in bounds)
            ):
                raise ConfigError(
                    f"{path}: [sweep.grid] {key}: range needs integers [start, stop], "
                    f"got {bounds!r}"
                )
            values = list(range(*bounds))
        if not isinstance(values, list) or not values:
            raise ConfigError(
                f"{path}: [sweep.grid] {key}: expected a non-empty list or {{range = [a, b]}}, "
                f"got {values!r}"
            )
        grid[key] = values
    samples, seed = section.get("samples", 0), section.get("seed", 0)
    for name, value in (("samples", samples), ("seed", seed)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"{path}: [sweep] {name}: expected an integer >= 0, got {value!r}")
    try:
        plan_runs(grid, random, samples, seed)[:0]  # the random specs, checked now
    except InvalidArgumentError as e:
        raise ConfigError(f"{path}: [sweep] {e}") from None
    return {
        "base": data,
        "grid": grid,
        "random": random,
        "samples": samples,
        "seed": seed,
        "tune": tune,
    }
