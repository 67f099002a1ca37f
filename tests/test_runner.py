"""robctl.runner: the logged layout, the summary of a run (whole and partial), file names, shared hashes."""

from __future__ import annotations

import datetime as dt
import hashlib
import re

import numpy as np
import pytest

from robctl.experiment import build_experiment
from robctl.runlog import REQUIRED_SERIES, read_run
from robctl.runner import compute_summary, default_output_path, run_controller, run_loaded, series_layout
from robctl.sim import SimResult
from robctl.spec import spec_from_data
from tests.helpers import small_spec

PHYSICAL_UNITS = {
    "time": "s",
    "q": "rad",
    "dq": "rad/s",
    "q_des": "rad",
    "dq_des": "rad/s",
    "ddq_des": "rad/s^2",
    "tau": "N*m",
    "tau_command": "N*m",
    "disturbance": "N*m",
    "q_meas": "rad",
    "dq_meas": "rad/s",
    "tau_meas": "N*m",
    "controller/step_time_s": "s",
}
MOTOR_UNITS = {"current": "A", "current_meas": "A", "voltage": "V", "voltage_command": "V", "voltage_disturbance": "V"}


def _experiment(**overrides):
    return build_experiment(spec_from_data(small_spec(**overrides), None, "<test>", None))


def _rled_experiment():
    data = {
        "name": "rled",
        "seed": 2,
        "robot": "rled1",
        "plant": "center",
        "nominal": "center",
        "trajectory": {"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 1.0, "duration": 0.05},
        "controller": {"kind": "pd", "kp": 40, "kd": 4, "current_loop": {"kp": 20.0, "ki": 100.0}},
    }
    return build_experiment(spec_from_data(data, None, "<test>", None))


def test_layout_of_a_torque_controller_on_a_torque_driven_robot():
    exp = _experiment()
    layout = series_layout(exp, exp.make_controller(0))
    assert set(layout) == {*REQUIRED_SERIES, "controller/step_time_s", "controller/e"}
    for name, unit in PHYSICAL_UNITS.items():
        assert layout[name].unit == unit, name
    assert layout["time"].shape == () and layout["controller/step_time_s"].shape == ()
    assert all(layout[name].shape == (2,) for name in REQUIRED_SERIES if name != "time")


def test_only_a_bounding_controller_logs_the_perturbation_group():
    exp = _experiment(controller={"kind": "ia_pb", "variant": "guub"})
    controller = exp.make_controller(0)
    layout = series_layout(exp, controller)
    for part in ("true", "lower", "upper"):
        assert layout[f"perturbation/{part}"].shape == (2,) and layout[f"perturbation/{part}"].unit == "N*m"
    assert "controller/perturbation_lower" not in layout and "controller/perturbation_upper" not in layout
    assert layout["controller/r_norm"].shape == () and layout["controller/r_norm"].unit == "rad/s"
    assert {f"controller/{name}" for name in controller.signals} - set(layout) == {
        "controller/perturbation_lower",
        "controller/perturbation_upper",
    }


def test_only_a_motor_driven_robot_logs_the_motor_series():
    exp = _rled_experiment()
    layout = series_layout(exp, exp.make_controller(0))
    for name, unit in MOTOR_UNITS.items():
        assert layout[name].unit == unit and layout[name].shape == (1,), name
    assert not any(name.startswith("perturbation/") for name in layout)
    torque_driven = series_layout(_experiment(), _experiment().make_controller(0))
    assert not set(MOTOR_UNITS) & set(torque_driven)


def _norms(data, rows=None):
    s = {k: v[:rows] for k, v in data.series.items()}
    return s, np.linalg.norm(s["q_des"] - s["q"], axis=1)


def test_summary_of_a_short_run_from_its_logged_series(tmp_path):
    """The /summary of a 0.2 s saturating run, recomputed by hand from the run file's series."""
    exp = _experiment(
        plant="upper",
        nominal="lower",
        actuators={"torque_limit": [200.0, 40.0]},
        trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.2},
        initial={"q_offset": [0.05, 0.0]},
        simulation={"settle_time": 0.1, "epsilon": 0.02},
    )
    result = run_controller(exp, exp.make_controller(0), tmp_path / "run.h5")
    data = read_run(result.path, series=True)
    s, norm = _norms(data)
    after = s["time"] >= 0.1
    summary = result.summary
    assert summary["status"] == "ok" and summary["controller"] == "computed_torque"
    assert summary["plant_in_set"] is True
    assert summary["rms_error_rad"] == pytest.approx(np.sqrt(np.mean(norm**2)))
    assert summary["max_error_rad"] == pytest.approx(norm.max())
    assert summary["max_error_settled_rad"] == pytest.approx(norm[after].max())
    assert summary["final_error_rad"] == pytest.approx(norm[-1])
    np.testing.assert_allclose(summary["max_torque_Nm"], np.abs(s["tau"]).max(axis=0))
    assert 0 < summary["saturation_fraction"] < 1  # the limits bind for part of the run
    assert summary["saturation_fraction"] == pytest.approx(np.mean(np.any(s["saturated"] > 0, axis=1)))
    span = s["time"][-1] - s["time"][0]
    assert summary["chattering_Nm_per_s"] == pytest.approx(np.abs(np.diff(s["tau_command"], axis=0)).sum() / span)
    assert summary["simulated_time_s"] == pytest.approx(200 * 0.001)
    assert summary["step_time_median_us"] == pytest.approx(np.median(s["controller/step_time_s"]) * 1e6)
    for key, value in data.summary.items():
        np.testing.assert_equal(summary[key], value, err_msg=key)


def test_summary_of_a_partial_run_uses_only_its_rows(tmp_path):
    exp = _experiment(plant="upper", nominal="lower")
    controller = exp.make_controller(0)
    data = read_run(run_controller(exp, controller, tmp_path / "run.h5").path, series=True)
    partial = compute_summary(exp, controller, dict(data.series), SimResult("interrupted", 120, 0.01))
    _, norm = _norms(data, 120)
    assert partial["status"] == "interrupted"
    assert partial["max_error_rad"] == pytest.approx(norm.max())
    assert partial["final_error_rad"] == pytest.approx(norm[-1])
    assert partial["max_error_rad"] < data.summary["max_error_rad"]  # the error grows later in the run
    assert partial["simulated_time_s"] == pytest.approx(0.12)
    assert partial["realtime_factor"] == pytest.approx(0.12 / 0.01)


def test_summary_of_a_bounding_controller(tmp_path):
    exp = _experiment(
        controller={"kind": "ia_pb", "variant": "guub"},
        plant={"payload": 3.7},
        simulation={"settle_time": 0.2, "duration": 0.3},
    )
    controller = exp.make_controller(0)
    result = run_controller(exp, controller, tmp_path / "run.h5")
    data = read_run(result.path, series=True)
    s = data.series
    inside = np.all(
        (s["perturbation/true"] >= s["perturbation/lower"] - 1e-9)
        & (s["perturbation/true"] <= s["perturbation/upper"] + 1e-9),
        axis=1,
    )
    assert result.summary["bound_soundness"] == pytest.approx(inside.mean()) == 1.0
    assert result.summary["bound_method"] == "exact" and result.summary["bound_guaranteed"] is True
    observed = s["controller/r_norm"][s["time"] >= 0.2].max()
    assert result.summary["ultimate_signal"] == "r_norm"
    assert result.summary["ultimate_observed"] == pytest.approx(observed)
    assert result.summary["ultimate_bound"] == pytest.approx(controller.tags.theory.ultimate_bound)
    assert result.summary["ultimate_within_bound"] is bool(observed <= controller.tags.theory.ultimate_bound)
    constants = controller.constants()
    assert constants and result.constants == constants
    for key, value in constants.items():
        np.testing.assert_equal(result.summary[f"const.{key}"], value)
        np.testing.assert_equal(data.summary[f"const.{key}"], value)


def test_default_output_path_names_spec_label_and_utc_time(tmp_path):
    before = dt.datetime.now(dt.timezone.utc)
    path = default_output_path(tmp_path / "runs", "small", "ia_pb")
    after = dt.datetime.now(dt.timezone.utc)
    assert path.parent == tmp_path / "runs"
    match = re.fullmatch(r"small-ia_pb-(\d{8}T\d{6}\.\d{6}Z)\.h5", path.name)
    assert match, path.name
    stamp = dt.datetime.strptime(match[1], "%Y%m%dT%H%M%S.%fZ").replace(tzinfo=dt.timezone.utc)
    assert before <= stamp <= after
    assert re.fullmatch(r"small-\d{8}T\d{6}\.\d{6}Z\.h5", default_output_path(tmp_path, "small").name)


def test_controllers_of_one_spec_share_plant_and_reference(tmp_path):
    loaded = spec_from_data(
        small_spec(
            controller=None,
            trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.05},
            controllers=[
                {"kind": "computed_torque", "kp": 400, "kd": 40},
                {"kind": "pd", "kp": 100, "kd": 10, "label": "soft"},
            ],
        ),
        None,
        "<test>",
        None,
    )
    results = run_loaded(loaded, out_dir=tmp_path)
    assert [r.controller for r in results] == ["computed_torque", "soft"]
    assert re.fullmatch(r"small-soft-.*\.h5", results[1].path.name) and results[1].path.parent == tmp_path
    a, b = (read_run(r.path).attrs for r in results)
    exp = build_experiment(loaded)
    assert a["plant_sha256"] == b["plant_sha256"] == hashlib.sha256(exp.plant.theta.tobytes()).hexdigest()
    assert a["reference_sha256"] == b["reference_sha256"] == hashlib.sha256(exp.reference.q.tobytes()).hexdigest()
    assert a["spec_sha256"] == b["spec_sha256"]
    other = build_experiment(spec_from_data(small_spec(plant="lower"), None, "<test>", None))
    assert hashlib.sha256(other.plant.theta.tobytes()).hexdigest() != a["plant_sha256"]


def test_motor_parameters_enter_the_plant_hash(tmp_path):
    exp = _rled_experiment()
    path = run_controller(exp, exp.make_controller(0), tmp_path / "run.h5").path
    attrs = read_run(path).attrs
    links_only = hashlib.sha256(exp.plant.theta.tobytes()).hexdigest()
    both = hashlib.sha256(exp.plant.theta.tobytes() + exp.plant_motors.vector().tobytes()).hexdigest()
    assert attrs["plant_sha256"] == both != links_only
