"""Random (valid) and malformed URDF robots for the dynamics tests.

``random_urdf`` draws a kinematic tree with arbitrary joint placements and axes, random masses and
full (rotated, off-diagonal) inertia tensors whose frames are offset from the link frames, so that
nothing in a loader or an algorithm can lean on canonical axes, diagonal inertias or a chain. It is
deterministic given its arguments.

``malformed_urdfs`` lists robots that a loader must refuse, each with the substring (the offending
link or joint name) its error message must contain; ``questionable_urdfs`` robots whose inertias
are physically questionable but usable: they load with a warning naming the link (and are refused
with ``strict=True``).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["MOVING_JOINT_TYPES", "malformed_urdfs", "questionable_urdfs", "random_urdf"]

MOVING_JOINT_TYPES = ("revolute", "continuous", "prismatic")


def _num(x: float) -> str:
    """Shortest repr that round-trips a double (so every parser reads the same number)."""
    return repr(float(x))


def _vec(v: np.ndarray | tuple[float, ...] | list[float]) -> str:
    return " ".join(_num(x) for x in v)


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly random rotation matrix (from a random unit quaternion)."""
    x, y, z, w = rng.normal(size=4)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _random_inertia(rng: np.random.Generator, mass: float) -> np.ndarray:
    """Rotated diagonal inertia about the COM: positive, with a strict triangle inequality."""
    while True:
        size = rng.uniform(0.05, 0.4, size=3)
        # Principal moments of a solid box of these side lengths satisfy the triangle
        # inequality strictly; scale them a little apart so the tensor is not box-like.
        a, b, c = size**2
        moments = mass / 12.0 * np.array([b + c, a + c, a + b]) * rng.uniform(0.8, 1.2, size=3)
        i1, i2, i3 = moments
        if i1 < 0.98 * (i2 + i3) and i2 < 0.98 * (i1 + i3) and i3 < 0.98 * (i1 + i2):
            break
    rot = _random_rotation(rng)
    inertia = rot @ np.diag(moments) @ rot.T
    return 0.5 * (inertia + inertia.T)


def _random_axis(rng: np.random.Generator) -> np.ndarray:
    if rng.uniform() < 0.3:  # sometimes canonical, with either sign
        axis = np.zeros(3)
        axis[rng.integers(3)] = rng.choice([-1.0, 1.0])
        return axis
    axis = rng.normal(size=3)
    return axis / np.linalg.norm(axis)


def _random_rpy(rng: np.random.Generator) -> np.ndarray:
    return np.array(
        [
            rng.uniform(-math.pi, math.pi),
            rng.uniform(-0.5 * math.pi, 0.5 * math.pi),
            rng.uniform(-math.pi, math.pi),
        ]
    )


def _inertial_xml(rng: np.random.Generator, mass: float) -> str:
    inertia = _random_inertia(rng, mass)
    xyz = rng.uniform(-0.15, 0.15, size=3)
    rpy = _random_rpy(rng) if rng.uniform() < 0.5 else np.zeros(3)
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>\n'
        f'      <mass value="{_num(mass)}"/>\n'
        f'      <inertia ixx="{_num(inertia[0, 0])}" ixy="{_num(inertia[0, 1])}"'
        f' ixz="{_num(inertia[0, 2])}" iyy="{_num(inertia[1, 1])}"'
        f' iyz="{_num(inertia[1, 2])}" izz="{_num(inertia[2, 2])}"/>\n'
        "    </inertial>\n"
    )


def _joint_types(
    rng: np.random.Generator, n_joints: int, *, fixed: bool, prismatic: bool, continuous: bool
) -> list[str]:
    """Joint types for joints 1..n_links-1; each enabled type appears when there is room."""
    enabled = ["revolute"]
    if continuous:
        enabled.append("continuous")
    if prismatic:
        enabled.append("prismatic")
    weights = {"revolute": 3.0, "continuous": 1.5, "prismatic": 1.5, "fixed": 1.5}
    pool = [*enabled, "fixed"] if fixed else enabled
    p = np.array([weights[t] for t in pool])
    types = [str(t) for t in rng.choice(pool, size=n_joints, p=p / p.sum())]
    required = pool if n_joints >= len(pool) else pool[:n_joints]
    slots = rng.permutation(n_joints)[: len(required)]
    for slot, kind in zip(slots, required, strict=True):
        types[int(slot)] = kind
    return types


def random_urdf(
    seed: int,
    n_links: int,
    *,
    branching: bool,
    fixed_joints: bool,
    prismatic: bool,
    continuous: bool,
    shuffle: bool = True,
) -> str:
    """A valid random URDF robot of ``n_links`` links named ``link0`` (root) … ``link{n-1}``.

    - tree: a chain (``link{i}``'s parent is ``link{i-1}``) or, with ``branching``, a random
      tree (the parent of ``link{i}`` is drawn among ``link0 … link{i-1}``); the joint whose child
      is ``link{i}`` is ``joint{i}``. With ``shuffle`` (the default) the ``<link>`` and
      ``<joint>`` elements appear in a random order in the file (children before parents, joints
      before their links), so a loader may rely on neither the file order nor alphabetical order;
      without it, all links then all joints, by index.
    - joints: revolute always; continuous / prismatic / fixed when enabled (each enabled type
      appears at least once when n_links − 1 is large enough); every moving joint has a random
      unit axis (30 % canonical, either sign) and revolute/prismatic ones finite limits.
    - joint origins: xyz in [−0.3, 0.3]³ m, random rpy.
    - masses in [0.1, 3] kg with a full rotated inertia tensor about a COM offset (and, half of
      the time, a rotated inertial frame) from the link frame. Links carried by a fixed joint have
      mass too (a loader must merge them into the parent body), except that about a third of them
      have no ``<inertial>`` at all (massless by omission, which is legal for such links).
    """
    if n_links < 1:
        raise ValueError("n_links must be >= 1")
    rng = np.random.default_rng(
        [seed, n_links, int(branching), int(fixed_joints), int(prismatic), int(continuous)]
    )
    n_joints = n_links - 1
    parents = [
        (int(rng.integers(0, i)) if branching else i - 1) if i > 0 else -1 for i in range(n_links)
    ]
    types = [
        "root",
        *_joint_types(
            rng, n_joints, fixed=fixed_joints, prismatic=prismatic, continuous=continuous
        ),
    ]
    elements: list[str] = []
    for i in range(n_links):
        massless = types[i] == "fixed" and rng.uniform() < 0.35
        parts = [f'  <link name="link{i}">\n']
        if not massless:
            parts.append(_inertial_xml(rng, float(rng.uniform(0.1, 3.0))))
        parts.append("  </link>\n")
        elements.append("".join(parts))
    for i in range(1, n_links):
        kind = types[i]
        xyz = rng.uniform(-0.3, 0.3, size=3)
        rpy = _random_rpy(rng)
        parts = [f'  <joint name="joint{i}" type="{kind}">\n']
        parts.append(f'    <parent link="link{parents[i]}"/>\n')
        parts.append(f'    <child link="link{i}"/>\n')
        parts.append(f'    <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>\n')
        if kind != "fixed":
            parts.append(f'    <axis xyz="{_vec(_random_axis(rng))}"/>\n')
        effort, velocity = rng.uniform(1.0, 100.0), rng.uniform(1.0, 20.0)
        if kind in ("revolute", "prismatic"):
            span = 3.0 if kind == "revolute" else 0.5
            lower, upper = -rng.uniform(0.1, 1.0) * span, rng.uniform(0.1, 1.0) * span
            parts.append(
                f'    <limit lower="{_num(lower)}" upper="{_num(upper)}"'
                f' effort="{_num(effort)}" velocity="{_num(velocity)}"/>\n'
            )
        elif kind == "continuous" and rng.uniform() < 0.5:
            parts.append(f'    <limit effort="{_num(effort)}" velocity="{_num(velocity)}"/>\n')
        if kind != "fixed" and rng.uniform() < 0.3:
            damping, friction = rng.uniform(0.0, 0.5, size=2)
            parts.append(f'    <dynamics damping="{_num(damping)}" friction="{_num(friction)}"/>\n')
        parts.append("  </joint>\n")
        elements.append("".join(parts))
    if shuffle:
        elements = [elements[int(k)] for k in rng.permutation(len(elements))]
    head = f'<?xml version="1.0"?>\n<robot name="random_{seed}_{n_links}">\n'
    return head + "".join(elements) + "</robot>\n"


# ---------------------------------------------------------------------------------------------
# Malformed robots
# ---------------------------------------------------------------------------------------------

_GOOD_INERTIA = 'ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.025"'
_ZERO_INERTIA = 'ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"'


def _link(name: str, mass: str = "1.0", inertia: str = _GOOD_INERTIA) -> str:
    return (
        f'  <link name="{name}">\n'
        "    <inertial>\n"
        '      <origin xyz="0 0 0.05" rpy="0 0 0"/>\n'
        f'      <mass value="{mass}"/>\n'
        f"      <inertia {inertia}/>\n"
        "    </inertial>\n"
        "  </link>\n"
    )


def _joint(
    name: str, parent: str, child: str, *, kind: str = "revolute", axis: str = "0 0 1"
) -> str:
    limit = '<limit lower="-1" upper="1" effort="10" velocity="5"/>' if kind != "fixed" else ""
    return (
        f'  <joint name="{name}" type="{kind}">\n'
        f'    <parent link="{parent}"/>\n'
        f'    <child link="{child}"/>\n'
        '    <origin xyz="0 0 0.1" rpy="0 0 0"/>\n'
        f'    <axis xyz="{axis}"/>\n'
        f"    {limit}\n"
        "  </joint>\n"
    )


def _robot(*parts: str) -> str:
    return '<?xml version="1.0"?>\n<robot name="bad">\n' + "".join(parts) + "</robot>\n"


def malformed_urdfs() -> dict[str, tuple[str, str]]:
    """Robots a loader must refuse: name → (URDF text, substring the error message must contain).

    The substring is the name of the offending link or joint (for a cycle, a prefix shared by the
    links of the cycle; for unparsable text, ``"URDF"``). The rules they pin down:

    - a mass must be finite and ≥ 0; a negative mass is always refused. (A zero or omitted mass is
      legal, e.g. for a frame link carried by a fixed joint.)
    - an inertia tensor must be finite and not clearly indefinite (a principal moment below
      minus the round-off tolerance); what is only questionable loads with a warning
      (``questionable_urdfs``).
    - a moving joint's axis must be non-zero and finite.
    - every joint's parent and child must be links of the file; names are unique.
    - the links form one tree: exactly one root, no link with two parents, no cycle.
    """
    base = _link("base")
    cases: dict[str, tuple[str, str]] = {
        "negative_mass": (
            _robot(
                base, _link("heavy_negative", mass="-1.5"), _joint("j1", "base", "heavy_negative")
            ),
            "heavy_negative",
        ),
        "negative_mass_on_fixed_child": (
            _robot(
                base,
                _link("neg_fixed_child", mass="-0.2"),
                _joint("j1", "base", "neg_fixed_child", kind="fixed"),
            ),
            "neg_fixed_child",
        ),
        "nan_mass": (
            _robot(base, _link("nan_mass_link", mass="nan"), _joint("j1", "base", "nan_mass_link")),
            "nan_mass_link",
        ),
        "inertia_not_positive_definite": (
            # positive diagonal, eigenvalues 1 - 2 < 0: only a real definiteness test catches it
            _robot(
                base,
                _link(
                    "indefinite_link",
                    inertia='ixx="1" ixy="2" ixz="0" iyy="1" iyz="0" izz="1"',
                ),
                _joint("j1", "base", "indefinite_link"),
            ),
            "indefinite_link",
        ),
        "inertia_negative_diagonal": (
            _robot(
                base,
                _link(
                    "negative_inertia_link",
                    inertia='ixx="-0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"',
                ),
                _joint("j1", "base", "negative_inertia_link"),
            ),
            "negative_inertia_link",
        ),
        "zero_axis": (
            _robot(base, _link("l1"), _joint("zero_axis_joint", "base", "l1", axis="0 0 0")),
            "zero_axis_joint",
        ),
        "missing_parent_link": (
            _robot(base, _link("l1"), _joint("orphan_joint", "ghost_parent", "l1")),
            "orphan_joint",
        ),
        "missing_child_link": (
            _robot(
                base,
                _link("l1"),
                _joint("j1", "base", "l1"),
                _joint("dangling_joint", "l1", "ghost_child"),
            ),
            "dangling_joint",
        ),
        "link_with_two_parents": (
            _robot(
                base,
                _link("l1"),
                _link("twice_child"),
                _joint("j1", "base", "l1"),
                _joint("j2", "base", "twice_child"),
                _joint("j3", "l1", "twice_child"),
            ),
            "twice_child",
        ),
        "cycle": (
            # base is the one root; loop_a <-> loop_b form a cycle unreachable from it
            _robot(
                base,
                _link("loop_a"),
                _link("loop_b"),
                _joint("ja", "loop_b", "loop_a"),
                _joint("jb", "loop_a", "loop_b"),
            ),
            "loop_",
        ),
        "two_roots": (
            # base (with a child) and stray_root are both parentless; the message names both
            _robot(base, _link("l1"), _link("stray_root"), _joint("j1", "base", "l1")),
            "stray_root",
        ),
        "duplicate_link_name": (
            _robot(base, _link("dup_link"), _link("dup_link"), _joint("j1", "base", "dup_link")),
            "dup_link",
        ),
        "duplicate_joint_name": (
            _robot(
                base,
                _link("l1"),
                _link("l2"),
                _joint("dup_joint", "base", "l1"),
                _joint("dup_joint", "base", "l2"),
            ),
            "dup_joint",
        ),
        "not_xml": ("this is not a robot description {", "URDF"),
        "empty_string": ("", "URDF"),
    }
    return cases


def questionable_urdfs() -> dict[str, tuple[str, str, str]]:
    """Robots that load with a warning and are refused with ``strict=True``: name → (URDF text,
    the link the warning names, a substring of the warning). Each is found in real descriptions
    (Talos' optical frame, Bolt's feet, ANYmal's base, Allegro's and PR2's links)."""
    base = _link("base")
    cases: dict[str, tuple[str, str, str]] = {
        "inertia_triangle_inequality": (
            # positive definite, but izz > ixx + iyy: no physical mass distribution has it
            _robot(
                base,
                _link(
                    "triangle_link",
                    inertia='ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.03"',
                ),
                _joint("j1", "base", "triangle_link"),
            ),
            "triangle_link",
            "triangle inequality",
        ),
        "inertia_triangle_inequality_rotated": (
            # the same principal moments (0.01, 0.01, 0.03) seen in a frame rotated 45° about x
            _robot(
                base,
                _link(
                    "rotated_triangle_link",
                    inertia='ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0.01" izz="0.02"',
                ),
                _joint("j1", "base", "rotated_triangle_link"),
            ),
            "rotated_triangle_link",
            "triangle inequality",
        ),
        "point_mass": (
            _robot(
                base,
                _link("optical_frame", mass="0.01", inertia=_ZERO_INERTIA),
                _joint("fix_optical", "base", "optical_frame", kind="fixed"),
            ),
            "optical_frame",
            "point mass",
        ),
        "massless_with_inertia": (
            _robot(
                base,
                _link("massless_foot", mass="0", inertia=_GOOD_INERTIA),
                _joint("j1", "base", "massless_foot", kind="fixed"),
            ),
            "massless_foot",
            "massless link",
        ),
        "round_off_negative": (
            _robot(
                base,
                _link(
                    "round_off_link",
                    inertia='ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="-2.2e-22"',
                ),
                _joint("j1", "base", "round_off_link"),
            ),
            "round_off_link",
            "round-off",
        ),
        "semi_definite": (
            _robot(
                base,
                _link(
                    "rod_link",
                    inertia='ixx="0" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"',
                ),
                _joint("j1", "base", "rod_link"),
            ),
            "rod_link",
            "semi-definite",
        ),
    }
    return cases
