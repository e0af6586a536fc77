"""One test per error class of gzmp.errors: the type, its base classes, and a message that names
the argument, key, link or step."""

from __future__ import annotations

import numpy as np
import pytest

import gzmp
from gzmp import config, errors, experiments
from gzmp.prediction import plan_with_predicted_momentum

M = 16.424  # [kg] the paper's biped (biped12), the general generator's mass


def test_the_hierarchy() -> None:
    caller = (
        errors.InvalidArgumentError,
        errors.ConfigError,
        errors.NoStabilizingSolutionError,
        errors.InvalidModelError,
        errors.EmptyQueueError,
        errors.UnreachableTargetError,
        errors.ReplanError,
    )
    faults = (
        errors.NotConvergedError,
        errors.SimulationDivergedError,
        errors.RobotFellError,
        errors.InternalError,
        errors.ConcurrentUseError,
    )
    for cls in caller:
        assert issubclass(cls, errors.GzmpError) and issubclass(cls, ValueError), cls
    for cls in faults:
        assert issubclass(cls, errors.GzmpError) and issubclass(cls, RuntimeError), cls
        assert not issubclass(cls, ValueError), cls
    warned = (errors.ConfigWarning, errors.ModelWarning)  # tolerated, not errors
    for cls in warned:
        assert issubclass(cls, UserWarning) and not issubclass(cls, errors.GzmpError), cls
    everything = (*caller, *faults, *warned, errors.GzmpError)
    assert set(errors.__all__) == {c.__name__ for c in everything}
    for cls in everything:
        assert getattr(gzmp, cls.__name__) is cls  # importable from gzmp too


def test_invalid_argument_names_the_argument() -> None:
    with pytest.raises(errors.InvalidArgumentError, match="dt"):
        gzmp.Generator("general", dt=-0.005, mass=M)
    with pytest.raises(errors.InvalidArgumentError, match=r"zmp_ref.*\(N, 2\)"):
        gzmp.Generator("general", mass=M).run(np.zeros((5, 3)))


def test_config_error_names_file_table_and_key(tmp_path) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "w.toml"
    path.write_text("[walk]\nfeedback = 3\n")
    with pytest.raises(errors.ConfigError, match=r"w\.toml: \[walk\] feedback: expected a string"):
        config.load(path)


def test_no_stabilizing_solution_names_the_mode_and_the_weight() -> None:
    with pytest.raises(errors.NoStabilizingSolutionError, match=r"ΔH_y.*lambda_h > 0"):
        gzmp.Generator("general", lambda_h=0.0, mass=M)


def test_invalid_model_names_the_link() -> None:
    xml = (
        '<robot name="r"><link name="thigh"><inertial><mass value="-1"/><inertia ixx="1" '
        'iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>'
    )
    with pytest.raises(errors.InvalidModelError, match='link "thigh": mass'):
        gzmp.Model.from_urdf_string(xml)


def test_empty_queue_says_what_to_do() -> None:
    gen = gzmp.Generator("table_cart")
    with pytest.raises(errors.EmptyQueueError, match="push"):
        gen.step()


def test_not_converged_names_max_passes() -> None:
    gen = gzmp.Generator("general", com_height=0.27, mass=M)
    with pytest.raises(errors.NotConvergedError, match="prediction_passes"):
        plan_with_predicted_momentum(
            gzmp.robots.biped12(), gen, gzmp.FootstepPlan(n_steps=1), max_passes=1
        )


def test_simulation_diverged_names_the_step_and_blocks_until_reset() -> None:
    model = gzmp.models.biped12()
    q0 = gzmp.run(experiments.configuration("table_cart", n_steps=1)).q[0]
    sim = gzmp.Simulator(model, effort_limit="ignore")  # 1e9 N·m is beyond every limit
    sim.reset(q0)
    with pytest.raises(errors.SimulationDivergedError, match=r"at step 1, t = 0\.0010 s"):
        sim.step(np.full(12, 1e9))
    with pytest.raises(errors.SimulationDivergedError, match="reset it first"):
        sim.step(np.zeros(12))
    sim.reset(q0)
    sim.step(np.zeros(12))  # usable again


def test_robot_fell_carries_time_reason_and_log() -> None:
    pushed = experiments.configuration(
        "table_cart", n_steps=2, push=150.0, push_start=0.5, push_end=0.8
    )
    log = gzmp.run(pushed)
    m = log.metrics
    assert m["fell"] and m["fell_at_s"] > 0.5  # reported, not raised, by default
    with pytest.raises(errors.RobotFellError, match=r"fell at t = \d+\.\d{3} s") as info:
        gzmp.run(pushed, raise_on_fall=True)
    assert info.value.time == pytest.approx(m["fell_at_s"])
    assert info.value.reason == m["stop_reason"] and info.value.log["t"].shape == log["t"].shape


def test_a_rust_panic_becomes_internal_error_and_the_process_lives() -> None:
    from gzmp import _gzmp

    with pytest.raises(errors.InternalError, match=r"please report.*boom at the boundary"):
        _gzmp._panic_for_tests("boom at the boundary")
    assert gzmp.Generator("table_cart").run(np.zeros((3, 2))).com.shape == (3, 2)


def test_robot_fell_error_survives_pickling() -> None:
    import pickle

    e = errors.RobotFellError(1.25, "pelvis tilt", None, {"fell": True})
    back = pickle.loads(pickle.dumps(e))
    assert (back.time, back.reason, back.metrics, str(back)) == (
        1.25,
        "pelvis tilt",
        {"fell": True},
        str(e),
    )
