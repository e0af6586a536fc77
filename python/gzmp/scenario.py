"""A user's own walk from a configuration (:mod:`gzmp.config`): ``gzmp plan`` generates its
pattern, ``gzmp simulate`` walks it in closed loop on its robot (``[robot]``). Both write
plain files — ``.npz`` arrays, JSON, PNG, GIF — that load without gzmp.
"""

from __future__ import annotations

import json
import pathlib
from typing import Any

import numpy as np

from gzmp import plotting
from gzmp.config import Config

__all__ = ["plan", "simulate"]

_PATTERN_FIELDS = (
    "time",
    "zmp_ref",
    "zmp",
    "zmp_offset",
    "com",
    "com_vel",
    "com_acc",
    "ham",
    "ham_rate",
    "state",
    "input",
    "error_sum",
)


def _config_json(config: Config) -> str:
    return json.dumps({**config.to_dict(), "source": config.source})


def plan(config: Config, out: str | pathlib.Path, *, plot: bool = True) -> dict[str, Any]:
    """Generates the pattern of ``config``'s plan with its generator; writes ``out`` (``.npz``:
    the trajectory's arrays ``time (N,) [s]``, ``zmp_ref``, ``zmp``, ``com`` … ``(N, 2)``, the
    footsteps ``footstep_position (K, 2) [m]``, ``footstep_yaw``, ``footstep_side``,
    ``footstep_time``, ``config_json``; with ``[walk] predicted``, the momentum predicted on the
    configuration's robot is previewed as the known ZMP offset, and ``predicted_ham``,
    ``predicted_ham_rate``, ``predicted_zmp_offset`` are saved too) and, with ``plot``,
    ``STEM.png`` (the pattern, as the paper's Figs. 2–3) and ``STEM_footprints.png``. Returns a
    summary (errors in m)."""
    out = pathlib.Path(out)
    if out.suffix != ".npz":
        out = out.with_name(out.name + ".npz")  # what numpy would write
    out.parent.mkdir(parents=True, exist_ok=True)
    gen = config.generator.build()
    extra: dict[str, Any] = {}
    if config.walk.predicted:  # the pattern `simulate` walks: the legs' momentum previewed
        from gzmp.prediction import plan_with_predicted_momentum

        w = config.walk
        planned = plan_with_predicted_momentum(
            config.built_robot(),
            gen,
            config.planned(),
            tolerance=w.prediction_tolerance,
            max_passes=w.prediction_passes,
        )
        traj = planned.pattern
        extra = {
            f"predicted_{k}": np.asarray(planned.prediction[k])
            for k in ("ham", "ham_rate", "zmp_offset")
        }
    else:
        traj = gen.run(config.planned().zmp_reference(gen.dt))
    steps = config.planned().footsteps()
    arrays = {name: np.asarray(getattr(traj, name)) for name in _PATTERN_FIELDS} | extra
    np.savez_compressed(
        out,
        **arrays,
        footstep_position=steps.position,
        footstep_yaw=steps.yaw,
        footstep_side=steps.side,
        footstep_time=steps.time,
        config_json=np.asarray(_config_json(config)),
    )
    err = traj.zmp - traj.zmp_ref
    summary: dict[str, Any] = {
        "name": config.name,
        "samples": len(traj),
        "duration_s": config.planned().duration,
        "zmp_error_max_m": float(np.abs(err).max()),
        "ham_max": float(np.abs(traj.ham).max()),
        "files": [str(out)],
    }
    if plot:
        title = f"{config.name}: {traj.model.replace('_', '-')} pattern"
        draw = (
            plotting.plot_general_pattern
            if traj.model == "general"
            else plotting.plot_table_cart_pattern
        )
        stem = out.with_suffix("")
        summary["files"].append(str(draw(traj, f"{stem}.png", title)))
        summary["files"].append(
            str(plotting.plot_footprints(config.planned(), traj, f"{stem}_footprints.png", title))
        )
    return summary


def simulate(
    config: Config,
    out: str | pathlib.Path,
    *,
    progress: bool | None = False,
    animate: bool = True,
) -> dict[str, Any]:
    """Walks ``config`` in closed loop on its robot (:func:`gzmp.run`); writes into folder
    ``out``: ``NAME.npz`` (the walk, :meth:`gzmp.Walk.save`), ``metrics.json``, ``walk_NAME.png``
    (as the paper's Figs. 5, 7, 9), ``footprints_NAME.png`` (Figs. 6, 8, 10) and, with
    ``animate``, ``walk_NAME.gif``. Returns the metrics plus ``files``."""
    from gzmp import animation, walking

    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    log = walking.run(config, progress=progress)
    metrics = dict(log.metrics)
    name = config.name
    log_path = log.save(out / f"{name}.npz")
    files = [
        log_path,
        plotting.plot_walk(log, out / f"walk_{name}.png", f"Closed-loop walk: {name}"),
        plotting.plot_walk_footprints(
            log["plan"], log, out / f"footprints_{name}.png", f"Footprints: {name}"
        ),
    ]
    if animate:
        files.append(
            animation.write_walk_animation(
                log,
                log["plan"],
                out / f"walk_{name}.gif",
                name,
                progress,
                robot=config.built_robot(),
            )
        )
    metrics["config"] = {**config.to_dict(), "source": config.source}
    metrics["files"] = [str(f) for f in files]
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics
