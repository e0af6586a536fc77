"""Robots, random states and comparison helpers shared by the dynamics tests."""

from __future__ import annotations

import functools
import pathlib
from dataclasses import dataclass

import numpy as np

from urdf_factory import random_urdf

__all__ = [
    "BIPED12_JOINTS",
    "CASES",
    "IDENTITY_CASES",
    "Case",
    "assert_close",
    "biped12_path",
    "random_unit_quaternion",
]

REPO = pathlib.Path(__file__).resolve().parents[1]

BIPED12_JOINTS = [
    f"{side}_{name}"
    for side in ("l", "r")
    for name in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
]


def biped12_path() -> pathlib.Path:
    """The repository's ``biped12.urdf`` (the installed copy is checked in test_biped12.py)."""
    return REPO / "python" / "gzmp" / "robots" / "biped12" / "biped12.urdf"


@dataclass(frozen=True)
class Case:
    """One robot of the cross-checks: the biped or a ``random_urdf`` tree."""

    floating: bool
    seed: int | None = None  # None: the biped
    n_links: int = 0
    branching: bool = False
    fixed_joints: bool = False
    prismatic: bool = False
    continuous: bool = False

    @property
    def id(self) -> str:
        base = "float" if self.floating else "fixed"
        if self.seed is None:
            return f"biped12-{base}"
        flags = "".join(
            c
            for c, on in (
                ("B", self.branching),
                ("F", self.fixed_joints),
                ("P", self.prismatic),
                ("C", self.continuous),
            )
            if on
        )
        return f"rand{self.seed}-n{self.n_links}-{flags or 'chain'}-{base}"

    def urdf(self) -> str:
        if self.seed is None:
            return _biped12_text()
        return random_urdf(
            self.seed,
            self.n_links,
            branching=self.branching,
            fixed_joints=self.fixed_joints,
            prismatic=self.prismatic,
            continuous=self.continuous,
        )


@functools.cache
def _biped12_text() -> str:
    return biped12_path().read_text()


def _random_cases(seeds: range) -> list[Case]:
    cases = []
    for seed in seeds:
        bits = seed % 32
        floating = (bits >> 4) & 1 == 0
        n_links = 2 + (7 * seed) % 11  # 2 … 12
        cases.append(
            Case(
                floating=floating,
                seed=seed,
                n_links=n_links,
                branching=bool(bits & 1),
                fixed_joints=bool(bits & 2),
                prismatic=bool(bits & 4),
                continuous=bool(bits & 8),
            )
        )
    return cases


# Every combination of (branching, fixed joints, prismatic, continuous, floating) once for seeds
# 0…31, then a few more sizes; plus a single free-floating body and the biped both ways.
CASES: list[Case] = [
    Case(floating=True),
    Case(floating=False),
    Case(floating=True, seed=100, n_links=1),
    Case(
        floating=True,
        seed=101,
        n_links=20,
        branching=True,
        fixed_joints=True,
        prismatic=True,
        continuous=True,
    ),
    *_random_cases(range(40)),
]

# A smaller set for the (costlier) identity and integration tests.
IDENTITY_CASES: list[Case] = [
    Case(floating=True),
    Case(floating=False),
    *[c for c in _random_cases(range(32)) if c.seed is not None and c.seed % 5 == 0],
    Case(
        floating=True,
        seed=101,
        n_links=20,
        branching=True,
        fixed_joints=True,
        prismatic=True,
        continuous=True,
    ),
]


def assert_close(actual: object, expected: object, tol: float = 1e-10, what: str = "") -> None:
    """Max-abs error ≤ tol · max(1, ‖expected‖) (and identical shapes)."""
    a = np.asarray(actual, dtype=float)
    e = np.asarray(expected, dtype=float)
    assert a.shape == e.shape, f"{what}: shape {a.shape} != expected {e.shape}"
    if e.size == 0:
        return
    scale = max(1.0, float(np.linalg.norm(e)))
    err = float(np.max(np.abs(a - e)))
    assert err <= tol * scale, f"{what}: max error {err:.3e} > {tol:.1e} × {scale:.3g}"


def random_unit_quaternion(rng: np.random.Generator) -> np.ndarray:
    """Uniformly random unit quaternion (x, y, z, w)."""
    u = rng.normal(size=4)
    return u / np.linalg.norm(u)
