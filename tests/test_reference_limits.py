"""A reference outside the URDF's position or velocity limits: a warning, or exit 2 when enforced.

``validate`` and ``run`` name the joint, the limit and the first time;
``simulation.enforce_limits: true`` refuses the spec with its YAML line.
Continuous joints have no position limits. The check is on the reference,
so the numbers of a run do not change.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from robctl.reference_limits import LimitViolation, reference_limit_violations
from tests.helpers import prism2_spec, write_prism2

# slide: offset 0.1 + 0.6 sin(2t) leaves [-0.5, 0.5] m first at sin(2t) = 2/3, t = asin(2/3)/2 = 0.3649 s,
# and its velocity 1.2 cos(2t) m/s exceeds 1 m/s from t = 0.
OUTSIDE = prism2_spec(duration=0.5, amplitude=(0.3, 0.6))


def test_violations_name_joint_kind_first_time_and_extreme():
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
    q = np.array([[0.0, 0.0], [0.5, 0.1], [1.5, 0.2], [0.2, -2.0], [0.0, 0.0]])
    dq = np.array([[0.0, 0.0], [0.0, 3.0], [0.0, 0.0], [0.0, -4.0], [0.0, 0.0]])
    found = reference_limit_violations(
        ["a", "b"],
        ["revolute", "prismatic"],
        t,
        q,
        dq,
        (np.array([-1.0, -1.0]), np.array([1.0, 1.0])),
        np.array([np.inf, 2.0]),
    )
    assert found == [
        LimitViolation("a", "position", 0.2, 1.5, -1.0, 1.0, "rad"),
        LimitViolation("b", "position", 0.3, -2.0, -1.0, 1.0, "m"),
        LimitViolation("b", "velocity", 0.1, -4.0, -2.0, 2.0, "m/s"),
    ]
    assert found[1].message() == (
        "reference position of joint b leaves its URDF limit [-1, 1] m at t = 0.3 s (reaches -2 m)"
    )
    none = reference_limit_violations(
        ["a"],
        ["continuous"],
        t,
        q[:, :1] * 100,
        dq[:, :1],
        (np.array([-np.inf]), np.array([np.inf])),
        np.array([np.inf]),
    )
    assert none == []


def test_validate_warns_naming_the_joint_and_the_time(tmp_path, cli):
    result = cli("validate", write_prism2(tmp_path, OUTSIDE))
    assert result.exit_code == 0, result.output
    assert (
        "warning: reference position of joint slide leaves its URDF limit [-0.5, 0.5] m at t = 0.365 s" in result.stderr
    )
    assert (
        "warning: reference velocity of joint slide leaves its URDF limit |velocity| ≤ 1 m/s at t = 0 s"
        in result.stderr
    )
    assert "shoulder" not in result.stderr.split("velocity limit")[-1]  # shoulder stays inside its limits


def test_run_warns_and_runs(tmp_path, cli):
    result = cli("run", write_prism2(tmp_path, OUTSIDE), "--out", tmp_path / "runs")
    assert result.exit_code == 0, result.output
    assert result.stderr.count("warning: reference position of joint slide") == 1
    assert list((tmp_path / "runs").glob("*.h5"))


def test_a_reference_inside_the_limits_gives_no_warning(tmp_path, cli):
    result = cli("validate", write_prism2(tmp_path))
    assert result.exit_code == 0 and "warning" not in result.stderr, result.stderr


@pytest.mark.parametrize("command", ["validate", "run"])
def test_enforce_limits_is_exit_2_with_the_line(tmp_path, cli, command):
    spec = write_prism2(tmp_path, {**OUTSIDE, "simulation": {**OUTSIDE["simulation"], "enforce_limits": True}})
    line = 1 + next(i for i, text in enumerate(spec.read_text().splitlines()) if text.startswith("trajectory:"))
    result = cli(command, spec, "--out", tmp_path / "runs") if command == "run" else cli(command, spec)
    assert result.exit_code == 2, result.output
    assert f"{spec}:{line}: trajectory: reference position of joint slide leaves its URDF limit" in result.stderr
    assert "simulation.enforce_limits is true" in result.stderr and "Traceback" not in result.output
    assert not list((tmp_path / "runs").glob("*.h5")) if command == "run" else True
    set_result = cli("validate", write_prism2(tmp_path, OUTSIDE), "--set", "simulation.enforce_limits=true")
    assert set_result.exit_code == 2


def test_continuous_joints_have_no_position_limit(tmp_path, cli):
    spec = {
        **prism2_spec(),
        "trajectory": {
            "kind": "sinusoid",
            "offset": [4.0, 0.1],
            "amplitude": [0.1, 0.1],
            "omega": [1.0, 2.0],
            "duration": 0.3,
        },
    }
    inside = cli("validate", write_prism2(tmp_path, spec, joint1="continuous"))
    assert inside.exit_code == 0 and "warning" not in inside.stderr, inside.stderr
    revolute = cli("validate", write_prism2(tmp_path, spec))
    assert "reference position of joint shoulder" in revolute.stderr  # 4 rad: past the revolute's 3 rad


def test_enforce_limits_is_a_spec_field_defaulting_to_false():
    from robctl.spec import SimulationSpec

    assert SimulationSpec().enforce_limits is False
    with pytest.raises(ValueError):
        SimulationSpec.model_validate({"enforce_limits": "sometimes"})
    assert yaml.safe_dump(SimulationSpec(enforce_limits=True).model_dump())
