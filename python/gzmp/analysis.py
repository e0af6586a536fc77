"""Post-processing of walk logs: where the robot's angular momentum comes from.

The centroidal momentum is linear in the velocity, h = A_g(q) v, so the horizontal angular
momentum splits exactly into the contributions of groups of velocity coordinates:
H = Σ_g A_g[3:5, g] v[g]. :func:`limbs` groups a robot's joints by the tree — the floating
base, each leg (the chain from the base to a sole), and every other chain (torso, arms, head:
maximal chains between branching bodies, named after their first joint) — and
:func:`momentum_by_limb` evaluates the split along a log.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["limbs", "momentum_by_limb"]

FloatArray = NDArray[np.float64]


def limbs(robot: Any) -> dict[str, list[int]]:
    """Velocity indices of each limb of ``robot`` (a :class:`gzmp.Robot`): ``"base"`` (the
    free flyer's 6), ``"left leg"``, ``"right leg"``, then one group per other chain, named
    after its first joint; every index in exactly one group."""
    model = robot.model
    parents = list(model.body_parents)
    bodies = list(model.body_names)
    frame_body = dict(zip(model.frame_names, model.frame_bodies, strict=True))
    base = frame_body[robot.base]
    n = len(bodies)
    children: list[list[int]] = [[] for _ in range(n)]
    for b, p in enumerate(parents):
        if p >= 0:
            children[p].append(b)

    def above(b: int) -> set[int]:
        out = set()
        while b >= 0 and b != base:
            out.add(b)
            b = parents[b]
        return out

    legs = {
        "left leg": above(frame_body[robot.sole_frames[0]]),
        "right leg": above(frame_body[robot.sole_frames[1]]),
    }
    taken = set().union(*legs.values()) | {base}
    # joint index of body b (bodies after the root carry one joint each, in v order 6 + b - 1)
    joint_names = list(model.joint_names)
    groups: dict[str, list[int]] = {"base": list(range(6))}
    for name, chain in legs.items():
        groups[name] = sorted(6 + b - 1 for b in chain)
    chains: dict[str, list[int]] = {}
    for b in range(1, n):
        if b in taken:
            continue
        root = b
        while parents[root] not in taken and len(children[parents[root]]) == 1:
            root = parents[root]
        chains.setdefault(joint_names[root - 1], []).append(6 + b - 1)
    groups.update({k: sorted(v) for k, v in chains.items()})
    return groups


def momentum_by_limb(
    robot: Any, q: FloatArray, v: FloatArray, every: int = 10
) -> tuple[FloatArray, dict[str, FloatArray]]:
    """The horizontal angular momentum about the COM of each limb (:func:`limbs`) along a log
    (``q`` (N, nq), ``v`` (N, nv)), every ``every``-th sample: the sample indices (M,) and
    {limb: (M, 2) [kg·m²/s]}; the limbs add up to the robot's H exactly."""
    index = np.arange(0, len(q), every)
    ag = np.asarray(robot.model.centroidal_map(q[index]))  # (M, 6, nv)
    vs = np.asarray(v)[index]
    out = {}
    for name, cols in limbs(robot).items():
        out[name] = np.einsum("mrc,mc->mr", ag[:, 3:5, cols], vs[:, cols])
    return index, out
