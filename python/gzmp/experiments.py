"""The paper's experiments: the patterns of section II (Figs. 2 and 3) and the closed-loop
walks of section III (Figs. 5–10, :mod:`gzmp.walking`).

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

from gzmp import plotting
from gzmp._gzmp import Generator, Trajectory, __version__
from gzmp.footsteps import FootstepPlan

__all__ = ["PatternSettings", "reproduce", "reproduce_patterns", "run"]


@dataclass(frozen=True)
class PatternSettings:
    """Generator settings of the paper's section II (defaults: the paper's)."""

    dt: float = 0.005  # [s]
    com_height: float = 0.3  # [m], constant z_c of the 16.424 kg biped
    mass: float = 16.424  # [kg]
    gravity: float = 9.81  # [m/s²]
    q_e: float = 1.0
    r: float = 1e-6
    lambda_h: float = 10.0
    preview_time: float = 2.0  # [s], two 1 s walking steps
    lambda_sweep: tuple[float, ...] = (1.0, 10.0, 100.0, 1000.0)
    prediction_com_height: float = 0.27  # [m]: biped12 cannot reach 0.15 m strides at 0.30
    plan: FootstepPlan = field(default_factory=FootstepPlan)

    def generator(self, model: str, lambda_h: float | None = None) -> Generator:
        """A generator of ``model`` with these settings."""
        from gzmp.config import GeneratorConfig

        return GeneratorConfig(
            model=model,
            dt=self.dt,
            com_height=self.com_height,
            mass=self.mass,
            gravity=self.gravity,
            q_e=self.q_e,
            r=self.r,
            lambda_h=self.lambda_h if lambda_h is None else lambda_h,
            preview_time=self.preview_time,
        ).build()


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
    zmp_ref = s.plan.zmp_reference(s.dt)

    results: dict[str, Any] = {
        "gzmp_version": __version__,
        "machine": {"platform": platform.platform(), "python": platform.python_version()},
        "settings": {k: v for k, v in asdict(s).items() if k != "plan"},
        "plan": asdict(s.plan),
        "samples": len(zmp_ref),
        "patterns": {},
        "lambda_sweep": [],
        "figures": [],
    }
    for model in ("table_cart", "general"):
        gen = s.generator(model)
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
        traj = s.generator("general", lambda_h=lam).run(zmp_ref)
        results["lambda_sweep"].append({"lambda_h": lam, **_metrics(traj)})
    results["momentum_prediction"] = _predicted_momentum(s, out, results)
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    return results


def _predicted_momentum(s: PatternSettings, out: pathlib.Path, results: dict[str, Any]) -> Any:
    """The legs' HAM predicted along the plan on biped12, iterated with the generator."""
    from gzmp.models import biped12
    from gzmp.prediction import plan_with_predicted_momentum

    gen = replace(s, com_height=s.prediction_com_height).generator("general")
    t0 = time.perf_counter()
    planned = plan_with_predicted_momentum(biped12(), gen, s.plan)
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
        "com_height_m": s.prediction_com_height,
        "passes": planned.passes,
        "offset_changes_m": planned.changes,
        "predicted_ham_max": [float(x) for x in np.abs(prediction["ham"]).max(axis=0)],
        "zmp_offset_max_m": [float(x) for x in np.abs(prediction["zmp_offset"]).max(axis=0)],
        "pattern_ham_max": float(np.abs(planned.pattern.ham).max()),
        "seconds": elapsed,
    }


def run(name: str, **overrides: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """One closed-loop walking experiment of :data:`gzmp.walking.EXPERIMENTS` (``table_cart``,
    ``general``, ``general_random``, ``table_cart_predicted``, ``general_predicted``,
    ``general_predicted_random``, ``table_cart_feedback``) with field ``overrides``; returns
    ``(log, metrics)``. See :func:`gzmp.walking.run`."""
    from gzmp import walking

    return walking.run(name, **overrides)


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
        "[mm] | COM err RMS [mm] | tilt max [°] | peak abs H | fell | real-time × |\n"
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
            f"| {1e3 * m['com_error_rms_m']:.3f} | {m['pelvis_tilt_max_deg']:.2f} "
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
) -> dict[str, Any]:
    """Everything ``gzmp reproduce`` does: the patterns (Figs. 2–3, unless ``only`` names one
    walk), the robot (Fig. 4) and the walking experiments (Figs. 5–10); writes ``NAME.npz``
    logs, PNG figures, ``results.json`` and ``summary.md`` into ``out``, and with ``animate``
    an animation ``walk_NAME.gif`` of :data:`ANIMATED` (or of ``only``).
    ``progress``: progress bars on stderr (None: when stderr is a terminal)."""
    from gzmp import animation, walking
    from gzmp.models import biped12

    if only is not None and only not in walking.EXPERIMENTS:
        from gzmp.errors import InvalidArgumentError

        raise InvalidArgumentError(
            f"unknown experiment {only!r}; known: {', '.join(walking.EXPERIMENTS)}"
        )
    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if only is None:
        results = reproduce_patterns(out)
    else:
        results = {"gzmp_version": __version__, "figures": []}
    results["walking"] = {}
    names = [only] if only else list(walking.EXPERIMENTS)
    overrides = {} if seed is None else {"seed": int(seed)}
    for name in names:
        log, m = walking.run(name, progress=progress, **overrides)
        exp = walking.EXPERIMENTS[name]
        plan = exp.plan()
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
                    biped12(), log["q"][0], out / "fig4_biped12.png",
                    "Fig. 4: biped12 (12 dof, M = 16.424 kg) in its start pose",
                )
            )  # fmt: skip
        if animate and name == (only or ANIMATED):
            figs.append(
                animation.write_walk_animation(log, plan, out / f"walk_{name}.gif", label, progress)
            )
        results["figures"].extend(str(f) for f in figs)
        walking.save_log(log, out / f"{name}.npz")
        m["settings"] = log["settings"]
        results["walking"][name] = m
    summary = (
        f"# gzmp {__version__}: closed-loop walks of biped12 (measured ZMP vs reference)\n\n"
        + _summary_table(results["walking"])
    )
    (out / "summary.md").write_text(summary)
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    return results
