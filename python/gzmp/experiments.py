"""The paper's experiments: the patterns of section II (Figs. 2 and 3) and the closed-loop
walks of section III (Figs. 5–10) as configurations (:data:`EXPERIMENTS`, :func:`configuration`),
walked by :func:`gzmp.run`.

``reproduce_patterns`` builds the paper's walk (0.85 s single + 0.15 s double support,
0.15 m stride, two steps of preview, Q_e = I, R = 10⁻⁶ I, λ_H = 10), generates the
table-cart pattern (Fig. 2) and the general pattern (Fig. 3), sweeps λ_H, and writes the
figures plus ``results.json`` (numbers and settings) to an output folder.
"""

from __future__ import annotations

import json
import pathlib
import platform
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from gzmp import config as configuration_module
from gzmp import plotting
from gzmp._gzmp import Trajectory, __version__
from gzmp.config import Config, GeneratorConfig
from gzmp.errors import InvalidArgumentError
from gzmp.footsteps import FootstepPlan
from gzmp.robots import RobotConfig

__all__ = [
    "EXPERIMENTS",
    "PAPER_COM_HEIGHT",
    "PatternSettings",
    "configuration",
    "reproduce",
    "reproduce_patterns",
]

_TABLE_CART = {"generator.model": "table_cart", "walk.track_ham": False}
_GENERAL = {"generator.model": "general", "walk.track_ham": True}
_OFF = {"walk.predicted": False, "walk.feedback": "off"}
_QUIET = {"walk.push.force": 0.0, "walk.disturbance.amplitude": 0.0}

EXPERIMENTS: dict[str, dict[str, Any]] = {
    "table_cart": {**_TABLE_CART, **_OFF, **_QUIET},
    "general": {**_GENERAL, **_OFF, **_QUIET, "walk.feedback": "raw", "walk.push.force": 5.0},
    "general_random": {
        **_GENERAL, **_OFF, **_QUIET, "walk.feedback": "raw", "walk.disturbance.amplitude": 8.0
    },
    "table_cart_predicted": {**_TABLE_CART, **_OFF, **_QUIET, "walk.predicted": True},
    "general_predicted": {**_GENERAL, **_OFF, **_QUIET, "walk.predicted": True,
                          "walk.push.force": 5.0},
    "general_predicted_random": {
        **_GENERAL, **_OFF, **_QUIET, "walk.predicted": True, "walk.disturbance.amplitude": 8.0
    },
    "table_cart_feedback": {**_TABLE_CART, **_OFF, **_QUIET, "walk.feedback": "raw"},
}  # fmt: skip
"""The walks of ``gzmp reproduce`` as overrides of a base configuration; paper Figs. 5–6
(``table_cart``), 7–8 (``general``), 9–10 (``general_random``); the others separate what the
momentum prediction and the feedback contribute (``shared/notes/walking.md``)."""


def configuration(name: str, base: Config | None = None, **overrides: Any) -> Config:
    """The configuration of experiment ``name`` (a key of :data:`EXPERIMENTS`) on ``base``
    (default: the packaged defaults, the paper's robot) with ``overrides`` ({dotted key, alias
    or unique field name: value}, :func:`gzmp.config.resolve_key`), checked as a walk; walk it
    with :func:`gzmp.run`."""
    if name not in EXPERIMENTS:
        raise InvalidArgumentError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}")
    base = base if base is not None else configuration_module.from_dict({})
    try:
        keys = {configuration_module.resolve_key(k): v for k, v in overrides.items()}
    except InvalidArgumentError as e:
        raise InvalidArgumentError(f"{e} (experiment {name!r})") from None
    cfg = base.with_overrides({**EXPERIMENTS[name], **keys, "name": name})
    return cfg.experiment()


PAPER_COM_HEIGHT = 0.30
"""[m] The constant COM height z_c of the paper's section II (Figs. 2–3)."""


@dataclass(frozen=True)
class PatternSettings:
    """The patterns of the paper's section II (defaults: the paper's, on the paper's robot):
    the generator (its unset mass and gravity are the robot's), the plan, the λ_H sweep, and
    the robot whose momentum is predicted along the plan (at its walking COM height)."""

    generator: GeneratorConfig = field(
        default_factory=lambda: GeneratorConfig(com_height=PAPER_COM_HEIGHT)
    )
    plan: FootstepPlan = field(default_factory=FootstepPlan)
    lambda_sweep: tuple[float, ...] = (1.0, 10.0, 100.0, 1000.0)
    robot: RobotConfig = field(default_factory=RobotConfig)

    @classmethod
    def of(cls, config: Config) -> PatternSettings:
        """The patterns of ``config``'s robot, plan and generator."""
        return cls(generator=config.generator, plan=config.plan, robot=config.robot)

    def generator_of(self, model: str, lambda_h: float | None = None, **kw: Any) -> Any:
        """A generator of ``model`` with these settings."""
        g = replace(self.generator, model=model, **kw)
        if lambda_h is not None:
            g = replace(g, lambda_h=lambda_h)
        return g.resolved(self.robot.build()).build()


def _metrics(traj: Trajectory) -> dict[str, float]:
    """Peak and RMS pattern-ZMP error [m] and peak |H| [kg·m²/s] of a pattern."""
    err = traj.zmp - traj.zmp_ref
    return {
        "zmp_error_max_m": float(np.abs(err).max()),
        "zmp_error_rms_m": float(np.sqrt(np.mean(np.sum(err**2, axis=1)))),
        "ham_max": float(np.abs(traj.ham).max()),
    }


def reproduce_patterns(
    out: str | pathlib.Path = "results", settings: PatternSettings | None = None
) -> dict[str, Any]:
    """Runs Figs. 2–3 and the λ_H sweep; writes PNGs and ``results.json`` into ``out``."""
    s = settings or PatternSettings()
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    zmp_ref = s.plan.zmp_reference(s.generator.dt)

    results: dict[str, Any] = {
        "gzmp_version": __version__,
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "settings": {
            "generator": asdict(s.generator.resolved(s.robot.build())),
            "lambda_sweep": list(s.lambda_sweep),
            "robot": s.robot.to_dict(),
        },
        "plan": asdict(s.plan),
        "samples": len(zmp_ref),
        "patterns": {},
        "lambda_sweep": [],
        "figures": [],
    }
    for model in ("table_cart", "general"):
        gen = s.generator_of(model)
        t0 = time.perf_counter()
        traj = gen.run(zmp_ref)
        elapsed = time.perf_counter() - t0
        results["patterns"][model] = {
            **_metrics(traj),
            "run_seconds": elapsed,
            "riccati_residual": gen.gains.residual,
            "spectral_radius": gen.gains.spectral_radius,
        }
        if model == "table_cart":
            fig = plotting.plot_table_cart_pattern(traj, out / "fig2_table_cart_pattern.png")
        else:
            fig = plotting.plot_general_pattern(traj, out / "fig3_general_pattern.png")
            foot = plotting.plot_footprints(s.plan, traj, out / "footprints_general_pattern.png")
            results["figures"].append(str(foot))
        results["figures"].append(str(fig))
    for lam in s.lambda_sweep:
        traj = s.generator_of("general", lambda_h=lam).run(zmp_ref)
        results["lambda_sweep"].append({"lambda_h": lam, **_metrics(traj)})
    results["momentum_prediction"] = _predicted_momentum(s, out, results)
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    return results


def _predicted_momentum(s: PatternSettings, out: pathlib.Path, results: dict[str, Any]) -> Any:
    """The legs' HAM predicted along the plan on the robot, iterated with the generator, at
    the robot's walking COM height."""
    from gzmp.prediction import plan_with_predicted_momentum

    robot = s.robot.build()
    gen = s.generator_of("general", com_height=robot.com_height)
    t0 = time.perf_counter()
    planned = plan_with_predicted_momentum(robot, gen, s.plan)
    elapsed = time.perf_counter() - t0
    prediction = planned.prediction
    fig = plotting.plot_predicted_momentum(
        planned.pattern.time,
        prediction["ham"],
        prediction["zmp_offset"],
        planned.pattern.ham,
        out / "predicted_leg_momentum.png",
    )
    results["figures"].append(str(fig))
    return {
        "com_height_m": robot.com_height,
        "passes": planned.passes,
        "offset_changes_m": planned.changes,
        "predicted_ham_max": [float(x) for x in np.abs(prediction["ham"]).max(axis=0)],
        "zmp_offset_max_m": [float(x) for x in np.abs(prediction["zmp_offset"]).max(axis=0)],
        "pattern_ham_max": float(np.abs(planned.pattern.ham).max()),
        "seconds": elapsed,
    }


_FIGURES = {
    "table_cart": "Figs. 5–6",
    "general": "Figs. 7–8",
    "general_random": "Figs. 9–10",
}


ANIMATED = "general_predicted_random"
"""The walk ``reproduce`` animates."""


def _summary_table(walks: dict[str, Any]) -> str:
    head = (
        "| experiment | ZMP err RMS [mm] | p99 x / y [mm] | max x / y [mm] | support margin min "
        "[mm] | COM err RMS [mm] | base tilt max [°] | peak abs H | fell | real-time × |\n"
        "|---|---|---|---|---|---|---|---|---|---|\n"
    )
    rows = []
    for name, m in walks.items():
        p99, mx = m["zmp_error_p99_m"], m["zmp_error_max_m"]
        fell = f"at {m['fell_at_s']:.2f} s" if m["fell"] else "no"
        rows.append(
            f"| {name} | {1e3 * m['zmp_error_rms_m']:.2f} "
            f"| {1e3 * p99[0]:.1f} / {1e3 * p99[1]:.1f} "
            f"| {1e3 * mx[0]:.1f} / {1e3 * mx[1]:.1f} | {1e3 * m['support_margin_min_m']:.1f} "
            f"| {1e3 * m['com_error_rms_m']:.3f} | {m['base_tilt_max_deg']:.2f} "
            f"| {m['ham_max']:.3f} | {fell} | {m['real_time_factor']:.1f} |"
        )
    return head + "\n".join(rows) + "\n"


def reproduce(
    out: str | pathlib.Path = "results",
    *,
    only: str | None = None,
    seed: int | None = None,
    progress: bool | None = False,
    animate: bool = True,
    base: Config | None = None,
) -> dict[str, Any]:
    """Everything ``gzmp reproduce`` does: the patterns (Figs. 2–3, unless ``only`` names one
    walk), the robot (Fig. 4) and the walking experiments (Figs. 5–10); writes ``NAME.npz``
    logs, PNG figures, ``results.json`` and ``summary.md`` into ``out``, and with ``animate``
    an animation ``walk_NAME.gif`` of :data:`ANIMATED` (or of ``only``). ``base``: the
    configuration the experiments override (default: the packaged defaults — the paper's
    robot; ``gzmp reproduce --robot FILE`` gives a file's), its robot, plan and generator
    settings. ``progress``: progress bars on stderr (None: when stderr is a terminal)."""
    from gzmp import animation, config, walking

    if only is not None and only not in EXPERIMENTS:
        raise InvalidArgumentError(f"unknown experiment {only!r}; known: {', '.join(EXPERIMENTS)}")
    patterns = PatternSettings() if base is None else PatternSettings.of(base)
    base = base if base is not None else config.from_dict({})
    robot = base.built_robot()
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if only is None:
        results = reproduce_patterns(out, patterns)
    else:
        results = {"gzmp_version": __version__, "figures": []}
    results["robot"] = {
        "name": robot.name,
        "nv": robot.model.nv,
        "mass_kg": robot.mass,
        "com_height_m": base.generator.com_height,
        "description": base.robot.to_dict(),
        "plan": asdict(base.plan),
    }
    results["walking"] = {}
    names = [only] if only else list(EXPERIMENTS)
    overrides = {} if seed is None else {"seed": int(seed)}
    for name in names:
        log = walking.run(configuration(name, base, **overrides), progress=progress)
        m = log.metrics
        plan = base.plan
        label = f"{name} ({_FIGURES[name]})" if name in _FIGURES else name
        figs = [
            plotting.plot_walk(log, out / f"walk_{name}.png", f"Closed-loop walk: {label}"),
            plotting.plot_walk_footprints(
                plan, log, out / f"footprints_{name}.png", f"Footprints: {label}"
            ),
        ]
        if name == names[0]:
            figs.append(
                animation.plot_robot(
                    robot, log["q"][0], out / f"fig4_{robot.name}.png",
                    f"Fig. 4: {robot.name} ({robot.model.nv - 6} dof, M = {robot.mass:.3f} kg) "
                    f"in its start pose",
                )
            )  # fmt: skip
        if animate and name == (only or ANIMATED):
            figs.append(
                animation.write_walk_animation(
                    log, plan, out / f"walk_{name}.gif", label, progress, robot=robot
                )
            )
        results["figures"].extend(str(f) for f in figs)
        log.save(out / f"{name}.npz")
        m["settings"] = log.settings
        results["walking"][name] = m
    summary = (
        f"# gzmp {__version__}: closed-loop walks of {robot.name} (measured ZMP vs reference)\n\n"
        + _summary_table(results["walking"])
    )
    (out / "summary.md").write_text(summary)
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    return results
