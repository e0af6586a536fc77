"""TOML configuration files: the examples load, mistakes are named by file, table and key."""

from __future__ import annotations

import json
import math
import pathlib

import pytest

import gzmp
from gzmp import config
from gzmp.errors import ConfigError, InvalidArgumentError

EXAMPLES = [  # plain configurations; the sweep and tune files are tested in test_sweeps.py
    p
    for p in sorted((pathlib.Path(__file__).resolve().parents[1] / "examples").glob("*.toml"))
    if "[sweep" not in p.read_text() and "[tune" not in p.read_text()
]


def write(tmp_path: pathlib.Path, text: str) -> pathlib.Path:
    path = tmp_path / "walk.toml"
    path.write_text(text)
    return path


def test_there_are_examples_for_the_paper_and_a_turning_walk() -> None:
    names = {p.stem for p in EXAMPLES}
    assert {
        "paper_table_cart",
        "paper_general",
        "general_predicted_random",
        "turning_walk",
    } <= names


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_examples_load_and_map_to_an_experiment(path: pathlib.Path) -> None:
    cfg = config.load(path)
    assert cfg.name == path.stem
    exp = cfg.experiment()  # the configuration, checked as a walk
    assert exp is cfg and exp.plan == config.from_dict(cfg.to_dict(), source=cfg.source).plan
    json.dumps(cfg.to_dict())  # plain data
    gen = cfg.generator.build()
    assert gen.preview_steps == round(cfg.generator.preview_time / cfg.generator.dt)


def test_defaults_are_the_paper_walk_on_biped12() -> None:
    cfg = config.from_dict({})
    assert cfg.plan == gzmp.FootstepPlan()
    assert cfg.generator.model == "general" and cfg.generator.lambda_h == 10.0
    assert cfg.generator.com_height == 0.27 and cfg.walk.predicted and cfg.walk.feedback == "off"


def test_values_reach_the_experiment(tmp_path: pathlib.Path) -> None:
    cfg = config.load(
        write(
            tmp_path,
            """
name = "side"
[plan]
n_steps = 3
stride = 0.1
backward = true
turn = -0.1
[generator]
model = "table_cart"
dt = 0.01
com_height = 0.25
r = 1
[walk]
predicted = true
track_ham = false
feedback = "filtered"
cutoff = 12
push = { force = 4, angle = 1.5, start = 1.0, end = 1.2 }
[walk.disturbance]
amplitude = 3.0
seed = 9
[controller]
com = [100, 20, 1]
swing_weight = 5
""",
        )
    )
    assert cfg.plan.stride == -0.1 and cfg.plan.turn == -0.1 and cfg.plan.n_steps == 3
    assert cfg.generator.r == 1.0 and isinstance(cfg.generator.r, float)
    exp = cfg.experiment()
    g, w = exp.generator, exp.walk
    assert (exp.name, g.model, g.dt, g.com_height) == ("side", "table_cart", 0.01, 0.25)
    assert (w.push.force, w.push.angle, w.push.start, w.push.end) == (4.0, 1.5, 1.0, 1.2)
    d = w.disturbance
    assert (d.amplitude, d.seed, w.feedback, w.cutoff) == (3.0, 9, "filtered", 12.0)
    assert exp.controller == {"com": [100.0, 20.0, 1.0], "swing_weight": 5.0}


MISTAKES = [
    # (file text, words the one-line message must contain)
    ("[plan]\nstrid = 0.1\n", ["[plan]", "'strid'", "stride"]),
    ("[plan]\nstride = -0.1\n", ["[plan]", "stride", ">= 0", "backward"]),
    ('[plan]\nstride = "long"\n', ["[plan]", "stride", "number", "'long'"]),
    ("[plan]\nn_steps = 2.5\n", ["[plan]", "n_steps", "integer"]),
    ("[plan]\nn_steps = 0\n", ["[plan]", "n_steps"]),
    ("[plan]\nsingle_support = 0\n", ["[plan]", "single_support", "positive"]),
    ("[plan]\nturn = 2.0\n", ["[plan]", "turn"]),
    ("[plan]\nbackward = 1\n", ["[plan]", "backward", "true or false"]),
    ('[generator]\nmodel = "cart"\n', ["[generator]", "model", "'cart'", "table_cart"]),
    ("[generator]\ndt = -0.005\n", ["[generator]", "dt", "positive"]),
    ("[generator]\ncom_height = true\n", ["[generator]", "com_height", "number"]),
    ("[generator]\nlambda_h = -1\n", ["[generator]", "lambda_h", ">= 0"]),
    ("[generator]\nr = nan\n", ["[generator]", "r", "finite"]),
    ("[generator]\npreview_time = 0.001\n", ["[generator]", "preview_time"]),
    ('[walk]\nfeedback = "on"\n', ["[walk]", "feedback", "'on'", "raw"]),
    ('[walk]\npredicted = "yes"\n', ["[walk]", "predicted", "true or false"]),
    ("[walk]\nsim_iterations = 0\n", ["[walk]", "sim_iterations"]),
    ("[walk]\npush = 5.0\n", ["[walk]", "push", "table"]),
    ("[walk.push]\nforce = -5\n", ["[walk.push]", "force", ">= 0"]),
    ("[walk.push]\nstart = 3.0\nend = 2.0\n", ["[walk.push]", "end", "after start"]),
    ("[walk.push]\nforse = 5\n", ["[walk.push]", "'forse'", "force"]),
    ("[walk.disturbance]\nprobability = 2\n", ["[walk.disturbance]", "probability", "[0, 1]"]),
    ("[walk.disturbance]\nseed = -1\n", ["[walk.disturbance]", "seed"]),
    ("[controller]\ncom_wieght = 1\n", ["[controller]", "'com_wieght'", "com_weight"]),
    ("[controller]\ncom = [1, 2]\n", ["[controller]", "com", "3 numbers"]),
    ("[controller]\nbase_weight = true\n", ["[controller]", "base_weight", "number"]),
    ("[robot]\nleft_foot = 3\n", ["[robot]", "left_foot", "string"]),
    ('[robot]\nleft_foot = "nose"\n', ["[robot]", "left_foot", '"nose"']),
    ('[robot]\nurdf = "no/such.urdf"\n', ["[robot]", "no/such.urdf", "left_foot", "required"]),
    (
        '[robot]\nurdf = "no/such.urdf"\nleft_foot = "a"\nright_foot = "b"\nsole_size = [1, 1]\n',
        ["[robot]", "no such file", "such.urdf"],
    ),
    ("[robot]\nsole_size = [0.2]\n", ["[robot]", "sole_size"]),
    ("[robot]\nposture = { knee = 0.5 }\n", ["[robot]", "posture", '"knee"']),
    ('[robot]\nposture = { l_knee = "bent" }\n', ["[robot]", "posture", "number"]),
    ("[plans]\nn_steps = 3\n", ["top level", "'plans'", "plan"]),
    ("plan = 3\n", ["[plan]", "table"]),
    ("name = 3\n", ["name", "label"]),
    ("[plan\nn_steps = 3\n", ["not valid TOML"]),
]


@pytest.mark.parametrize(
    ("text", "words"), MISTAKES, ids=[m[0].split("\n")[1] or m[0] for m in MISTAKES]
)
def test_mistakes_give_one_line_errors_naming_the_key(
    tmp_path: pathlib.Path, text: str, words: list[str]
) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ConfigError) as info:
        config.load(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(str(path))
    for word in words:
        assert word in message, (word, message)
    assert isinstance(info.value, InvalidArgumentError) and isinstance(info.value, ValueError)


def test_missing_file_is_named(tmp_path: pathlib.Path) -> None:
    missing = tmp_path / "nowhere.toml"
    with pytest.raises(ConfigError, match=r"nowhere\.toml: no such configuration file"):
        config.load(missing)


def test_non_utf8_file_is_refused(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_bytes(b"\xff\xfe[plan]\n")
    with pytest.raises(ConfigError, match=r"bad\.toml"):
        config.load(path)


def test_from_dict_refuses_a_non_mapping() -> None:
    with pytest.raises(ConfigError, match="table"):
        config.from_dict([1, 2])  # type: ignore[arg-type]


def test_simulate_refuses_another_gravity() -> None:
    cfg = config.from_dict({"generator": {"gravity": 9.0}}, source="g.toml")
    with pytest.raises(ConfigError, match=r"g\.toml: \[generator\] gravity"):
        cfg.experiment()


def test_generator_config_is_frozen_and_validates_directly() -> None:
    g = config.GeneratorConfig()
    with pytest.raises(AttributeError):
        g.dt = 0.01  # type: ignore[misc]
    with pytest.raises(InvalidArgumentError, match="com_height"):
        config.GeneratorConfig(com_height=0.0)
    assert math.isclose(config.GeneratorConfig(dt=0.01, preview_time=1.6).preview_steps, 160)


@pytest.mark.parametrize("name", ["a/b", "../x", ".hidden", "", "x" * 101])
def test_names_must_be_safe_file_names(name: str) -> None:
    with pytest.raises(ConfigError, match="name"):
        config.from_dict({"name": name})


def test_to_dict_is_the_inverse_of_from_dict_also_backwards() -> None:
    cfg = config.from_dict({"plan": {"stride": 0.1, "backward": True, "n_steps": 3}}, source="x")
    again = config.from_dict(cfg.to_dict(), source="x")
    assert again == cfg and again.plan.stride == -0.1


def test_cross_field_mistakes_name_the_file() -> None:
    cfg = config.from_dict(
        {"generator": {"model": "table_cart"}, "walk": {"predicted": False, "track_ham": True}},
        source="w.toml",
    )
    with pytest.raises(ConfigError, match=r"w\.toml: track_ham needs a HAM target"):
        cfg.experiment()


def test_every_default_is_owned_by_rust_and_accepted_by_the_schema() -> None:
    """gzmp.defaults() is the one source: the schema's defaults are its values, and every key
    of its generator/walk tables is a key of the configuration file."""
    import dataclasses

    from gzmp import config as configuration
    from gzmp._gzmp import defaults

    d = defaults()
    cfg = configuration.from_dict({})
    generator = {f.name: f.default for f in dataclasses.fields(configuration.GeneratorConfig)}
    for key, value in d["generator"].items():
        if key in ("com_height", "gravity"):  # the robot's, in a configuration
            assert generator[key] is None
        else:
            assert generator[key] == value, key
    walk = dataclasses.asdict(cfg.walk)
    for key, value in d["walk"].items():
        assert walk[key] == value, key
    # a file that spells every default out is the default configuration
    spelled = configuration.from_dict(
        {"generator": {k: v for k, v in d["generator"].items() if k not in ("com_height",
                                                                           "gravity")},
         "walk": d["walk"], "controller": {k: list(v) if isinstance(v, tuple) else v
                                           for k, v in d["controller"].items()}}
    )  # fmt: skip
    assert spelled.walk == cfg.walk and spelled.generator == cfg.generator
    # the Generator without a robot takes the same numbers
    gen = gzmp.Generator("table_cart")
    assert gen.dt == d["generator"]["dt"] and gen.com_height == d["generator"]["com_height"]
    sim = d["simulator"]
    assert sim["iterations"] == 4 and d["walk"]["sim_iterations"] == 1  # the walk's own choice
