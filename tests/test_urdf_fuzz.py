"""Fuzzing the URDF loader with a hypothesis corpus of mutated URDFs: every document either
loads into a usable model or raises :class:`gzmp.InvalidModelError` (never a crash, a hang or
another exception); very large documents load in bounded time or are refused by size.

The mutations start from the packaged biped12.urdf: byte-range deletions and duplications,
numbers replaced by NaN, negative, huge or non-numeric text, tag and attribute names changed,
truncation, random bytes, and what urdfdom reads past (blank lines before the declaration,
limits with lower > upper, a mesh scale of four numbers). The count of documents tried is
printed at the end of the run. What urdfdom reads past loads with a ``ModelWarning`` naming
the element (``test_what_urdfdom_reads_past_loads_with_a_warning``).

Every refusal must be for one of the reasons the README states (``REFUSAL_REASONS``; the loading
policy of issue 13: questionable inertias now load with a warning) — the count per reason is
printed after the module's tests.
"""

from __future__ import annotations

import re
import time
import warnings
from collections import Counter
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import gzmp
from conftest import count_input, count_refused
from gzmp.errors import InvalidModelError

BIPED = gzmp.robots.urdf_path("biped12").read_text()
NUMBERS = [m.span() for m in re.finditer(r"-?\d+\.?\d*(?:e-?\d+)?", BIPED)]
NAMES = [m.span(1) for m in re.finditer(r"<(\w+)", BIPED)]
ATTRIBUTES = [m.span(1) for m in re.finditer(r"\s(\w+)=\"", BIPED)]

# The reasons a URDF is refused (README, "Loading robots"), each as a pattern of its message.
REFUSAL_REASONS = {
    "not XML, not a <robot>, empty": r"not a (valid )?URDF document|the URDF is empty",
    "a non-finite number": r"must be finite",
    "a malformed dynamics element": (
        r"not a number|expected \d+ numbers|has no \S+ attribute|has no <|no <\w+> element"
        r"|unknown joint type|no \"type\" attribute|has no name|<geometry> is empty"
    ),
    "a negative mass": r"mass must be ≥ 0",
    "a clearly indefinite inertia": r"rotational inertia is indefinite",
    "an unusable joint or shape": (
        r"axis must be a non-zero|limits must be numbers|is not supported|sizes must be finite"
        r" and positive|scale must be finite"
    ),
    "not one tree": (
        r"does not exist|two parent joints|root link|not connected|defined twice|has no <link>"
    ),
    "too large": r"at most \d+",
}
REFUSED_BY_REASON: Counter[str] = Counter()


def refusal_reason(message: str) -> str | None:
    return next((k for k, p in REFUSAL_REASONS.items() if re.search(p, message)), None)


@pytest.fixture(scope="module", autouse=True)
def print_refusal_reasons(request: pytest.FixtureRequest) -> Iterator[None]:
    yield
    capture = request.config.pluginmanager.get_plugin("capturemanager")
    if REFUSED_BY_REASON and capture is not None:
        with capture.global_and_fixture_disabled():
            print("\n  mutated URDFs refused, by reason:")
            for reason, n in REFUSED_BY_REASON.most_common():
                print(f"    {n:4d}  {reason}")


FUZZ = settings(
    max_examples=300,
    deadline=None,
    database=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)


@st.composite
def mutated_urdf(draw: st.DrawFn) -> str:
    text = BIPED
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(
            st.sampled_from(
                [
                    "number",
                    "number",
                    "name",
                    "attribute",
                    "delete",
                    "duplicate",
                    "truncate",
                    "bytes",
                    "tolerated",
                ]
            )
        )
        if kind == "number":
            a, b = draw(st.sampled_from(NUMBERS))
            value = draw(
                st.sampled_from(
                    [
                        "nan",
                        "-1",
                        "-0.5",
                        "1e308",
                        "-1e308",
                        "inf",
                        "",
                        "x",
                        "0",
                        "1e-300",
                        "3 4",
                        "0x10",
                    ]
                )
            )
            text = text[:a] + value + text[b:] if b <= len(text) else text
        elif kind in ("name", "attribute"):
            a, b = draw(st.sampled_from(NAMES if kind == "name" else ATTRIBUTES))
            new = draw(st.sampled_from(["link", "joint", "robot", "inertial", "origin", "x", ""]))
            text = text[:a] + new + text[b:] if b <= len(text) else text
        elif kind == "delete" and text:
            a = draw(st.integers(0, len(text) - 1))
            text = text[:a] + text[a + draw(st.integers(1, 400)) :]
        elif kind == "duplicate" and text:
            a = draw(st.integers(0, len(text) - 1))
            b = a + draw(st.integers(1, 2000))
            text = text[:b] + text[a:b] + text[b:]
        elif kind == "truncate":
            text = text[: draw(st.integers(0, len(text)))]
        elif kind == "tolerated":
            text = draw(st.sampled_from(list(TOLERATED.values())))(text)
        else:
            a = draw(st.integers(0, len(text)))
            junk = draw(st.binary(max_size=8)).decode("latin-1")
            text = text[:a] + junk + text[a:]
    return text


@FUZZ
@given(xml=mutated_urdf(), floating=st.booleans())
def test_mutated_urdf_loads_or_is_refused_clearly(xml: str, floating: bool) -> None:
    count_input("Model.from_urdf_string")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", gzmp.ModelWarning)  # questionable, computed with
            model = gzmp.Model.from_urdf_string(xml, floating_base=floating)
    except InvalidModelError as e:
        count_refused("Model.from_urdf_string")
        assert str(e) and "\n" not in str(e).strip()[:200]
        reason = refusal_reason(str(e))
        assert reason is not None, f"refused for a reason the README does not state: {e}"
        REFUSED_BY_REASON[reason] += 1
        return
    q = model.neutral()
    assert np.isfinite(model.mass) and model.mass > 0
    out = model.rnea(q, np.zeros(model.nv), np.zeros(model.nv))
    assert np.all(np.isfinite(out))


def _swap_limits(text: str) -> str:
    return re.sub(r'lower="([^"]*)" upper="([^"]*)"', r'lower="\2" upper="\1"', text, count=1)


def _mesh_scale(text: str) -> str:
    mesh = '<collision><geometry><mesh filename="foot.stl" scale="1 1 1 1"/></geometry></collision>'
    return text.replace("</link>", mesh + "</link>", 1)


# What urdfdom (under Pinocchio) reads past: each loads with a warning naming the element.
TOLERATED = {
    "declaration after blank lines": lambda text: "\n  \n" + text.lstrip(),
    "lower > upper (no limit)": _swap_limits,
    "a mesh scale of four numbers": _mesh_scale,
}
TOLERATED_WARNING = {
    "declaration after blank lines": r"XML declaration <\?xml …\?> comes after \d+ blank",
    "lower > upper (no limit)": r'joint "\w+": <limit lower="[^"]*" upper="[^"]*">: lower > '
    r"upper, read as no position limit",
    "a mesh scale of four numbers": r'link "\w+": <mesh filename="foot.stl" scale="1 1 1 1">: 4 '
    r"numbers, 3 expected; the collision mesh is dropped",
}


@pytest.mark.parametrize("case", list(TOLERATED))
def test_what_urdfdom_reads_past_loads_with_a_warning(case: str) -> None:
    assert BIPED.lstrip().startswith("<?xml")
    text = TOLERATED[case](BIPED)
    with pytest.warns(gzmp.ModelWarning, match=TOLERATED_WARNING[case]):
        model = gzmp.Model.from_urdf_string(text)
    assert any(re.search(TOLERATED_WARNING[case], w) for w in model.warnings)
    reference = gzmp.robots.biped12().model
    assert model.nv == reference.nv and model.mass == pytest.approx(reference.mass)
    if case == "lower > upper (no limit)":
        assert model.lower_limits[0] == -np.inf and model.upper_limits[0] == np.inf
        assert model.effort_limits[0] == reference.effort_limits[0]


def chain_urdf(n: int) -> str:
    links = [
        '<link name="l0"><inertial><mass value="1"/>'
        '<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
    ]
    joints = []
    for i in range(1, n):
        links.append(
            f'<link name="l{i}"><inertial><mass value="1"/><inertia ixx="0.01" iyy="0.01" '
            f'izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        )
        joints.append(
            f'<joint name="j{i}" type="revolute"><parent link="l{i - 1}"/><child link="l{i}"/>'
            f'<origin xyz="0 0 0.1"/><axis xyz="0 1 0"/>'
            f'<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        )
    return f'<robot name="chain{n}">{"".join(links)}{"".join(joints)}</robot>'


def test_a_urdf_with_thousands_of_links_loads(capsys: pytest.CaptureFixture[str]) -> None:
    xml = chain_urdf(5000)
    t0 = time.perf_counter()
    model = gzmp.Model.from_urdf_string(xml, floating_base=False)
    elapsed = time.perf_counter() - t0
    assert model.nv == 4999 and model.mass == pytest.approx(4999.0)
    tau = model.rnea(model.neutral(), np.zeros(model.nv), np.zeros(model.nv))
    assert np.all(np.isfinite(tau))
    with capsys.disabled():
        print(f"\n  5,000-link chain: loaded in {elapsed:.3f} s ({len(xml) / 1e6:.1f} MB of XML)")


def test_a_urdf_past_the_link_limit_is_refused_by_size() -> None:
    many = "".join(f'<link name="l{i}"/>' for i in range(100_001))
    with pytest.raises(InvalidModelError, match="100001 links; at most 100000") as info:
        gzmp.Model.from_urdf_string(f'<robot name="huge">{many}</robot>')
    assert refusal_reason(str(info.value)) == "too large"


def test_every_stated_reason_is_recognized() -> None:
    """The malformed robots of the factory are each refused for a stated reason."""
    from urdf_factory import malformed_urdfs

    for name, (text, _) in malformed_urdfs().items():
        with pytest.raises(InvalidModelError) as info:
            gzmp.Model.from_urdf_string(text)
        assert refusal_reason(str(info.value)) is not None, (name, str(info.value))
