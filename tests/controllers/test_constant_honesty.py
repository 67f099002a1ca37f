"""What the offline constants rest on: the state box they were sampled over, and their units.

`Controller.state_box` / ``state_box_inside`` (robctl.runner.compute_summary)
and `ControllerTags.logging.constant_units` (shown in the summary tables of
robctl.cli.render and experiments/make_readme.py).
"""

from __future__ import annotations

import importlib.util
import io

import numpy as np
import pytest
from rich.console import Console

from robctl.cli.render import row_label_unit, summary_table
from robctl.contract import SPECS, experiment
from robctl.controllers import REGISTRY
from robctl.offline_bounds import StateBox
from robctl.runner import run_loaded
from robctl.spec import load_spec
from tests.helpers import KINDS, ROOT, robot_for, small_params, small_spec

TRAJ = {"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.3}
TINY = {"q": [[0.0, 0.01], [0.0, 0.01]], "dq": [[0.0, 0.01], [0.0, 0.01]]}
MAKE_README = ROOT / "experiments" / "make_readme.py"


def run(write_spec, tmp_path, controller: dict):
    spec = small_spec(controller={"samples": 400, **controller}, trajectory=TRAJ, plant="center")
    [result] = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    return result


def test_state_box_contains_checks_q_dq_and_optionally_ddq():
    box = StateBox(np.array([-1.0, 0.0]), np.array([1.0, 2.0]), np.full(2, -1.0), np.full(2, 1.0), 3.0)
    q = np.array([[0.0, 1.0], [0.0, 2.5], [1.0, 2.0]])
    dq = np.array([[0.0, 0.0], [0.0, 0.0], [-1.0, 1.5]])
    ddq = np.array([[4.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    assert box.contains(q, dq).tolist() == [True, False, False]
    assert box.contains(q, dq, ddq).tolist() == [False, False, False]


@pytest.mark.parametrize("kind", ["r_alpha", "classical_robust"])
def test_a_run_inside_the_box_reports_one(write_spec, tmp_path, kind):
    result = run(write_spec, tmp_path, {"kind": kind})
    assert result.status == "ok"
    assert result.summary["state_box_inside"] == 1.0


@pytest.mark.parametrize("kind", ["r_alpha", "classical_robust"])
def test_a_run_outside_a_tiny_box_reports_less_than_one(write_spec, tmp_path, kind):
    result = run(write_spec, tmp_path, {"kind": kind, "state_box": TINY})
    assert result.summary["state_box_inside"] < 0.5


def test_classical_robust_box_includes_the_desired_acceleration_bound(write_spec, tmp_path):
    """Q_M below max ‖q̈_d‖: (q, q̇) stay inside, the samples with larger ‖q̈_d‖ do not count."""
    result = run(write_spec, tmp_path, {"kind": "classical_robust", "state_box": {"ddq_norm": 1.0}})
    assert 0 < result.summary["state_box_inside"] < 1


def test_controllers_without_a_box_report_nothing(write_spec, tmp_path):
    spec = small_spec(trajectory=TRAJ)
    [result] = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    assert "state_box_inside" not in result.summary


@pytest.mark.parametrize("kind", KINDS)
def test_every_constant_has_a_declared_unit(kind):
    cls = REGISTRY[kind]
    controller = cls(small_params(cls), experiment(robot_for(kind)).controller_context())
    missing = set(controller.constants()) - set(controller.tags.logging.constant_units)
    assert not missing, f"{kind}: constants without a unit in constant_units: {sorted(missing)}"


def test_summary_tables_show_constant_units(write_spec, tmp_path):
    result = run(write_spec, tmp_path, {"kind": "r_alpha"})
    units = [result.constant_units]
    assert row_label_unit("const.beta3", units) == ("const.beta3", "N*m")
    assert row_label_unit("state_box_inside", units)[1] == "fraction"
    out = io.StringIO()
    Console(file=out, width=200).print(summary_table([result.summary], ["ra"], units=units))
    assert any("const.beta0" in line and "kg*m^2" in line for line in out.getvalue().splitlines())
    spec = importlib.util.spec_from_file_location("make_readme", MAKE_README)
    make_readme = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(make_readme)
    table = make_readme.markdown_table([result.summary], ["ra"], units)
    assert "| const.beta1 | kg*m^2 |" in table
    assert "| const.box_dq_hi | rad/s |" in table


def test_the_current_loop_wrapper_forwards_box_and_units():
    from robctl.experiment import build_experiment
    from robctl.spec import spec_from_data

    data = {**SPECS["rled1"], "controller": {"kind": "classical_robust", "samples": 300, "current_loop": {"kp": 5.0}}}
    exp = build_experiment(spec_from_data(data, None, "<wrapper>", None))
    controller = exp.make_controller(0)
    assert controller.state_box() is controller.inner.state_box() is not None
    assert controller.tags.theory.state_box_covers_ddq
    assert set(controller.constants()) <= set(controller.tags.logging.constant_units)
