"""Simulator: energy conservation, exact-model tracking, diverged and interrupted runs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robctl.controllers.base import Controller
from robctl.experiment import build_experiment
from robctl.runlog import read_run
from robctl.runner import run_controller, run_loaded
from robctl.spec import load_spec
from tests.helpers import small_spec


def test_energy_is_conserved_without_torque_or_friction(write_spec, tmp_path):
    """Torque-free frictionless planar2 under gravity: |ΔE| / E_scale < 1e-7 over 2 s (RK4, 1 ms)."""
    spec = small_spec(
        plant="center",
        nominal="center",
        uncertainty=None,
        trajectory={"kind": "constant", "position": [0.3, -0.2], "duration": 2.0},
        initial={"dq": [1.0, -2.0]},
        controller={"kind": "pd", "kp": 0.0, "kd": 0.0},
    )
    loaded = load_spec(write_spec(spec))
    results = run_loaded(loaded, out_dir=tmp_path)
    data = read_run(results[0].path, series=["q", "dq"])
    plant = build_experiment(loaded).plant
    energy = np.array([plant.energy(q, v) for q, v in zip(data.series["q"], data.series["dq"])])
    scale = np.abs(energy).max()
    assert np.abs(energy - energy[0]).max() / scale < 1e-7
    assert np.ptp(data.series["q"][:, 0]) > 0.5  # the arm really moved


def test_computed_torque_with_exact_model_tracks_to_near_zero(write_spec, tmp_path):
    """Exact model: the only error is the zero-order hold's, O(dt) -> near zero as dt shrinks."""
    errors = []
    for dt in (1e-3, 2.5e-4):
        spec = small_spec(plant="upper", nominal="upper", sensors={"dt": dt})
        [result] = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
        assert result.status == "ok"
        errors.append(result.summary["max_error_rad"])
    assert errors[0] < 1e-4
    assert errors[1] < errors[0] / 3.5  # first order in dt


def test_computed_torque_with_wrong_model_has_visible_error(write_spec, tmp_path):
    """The same test with a mismatched model fails the near-zero criterion (the test can fail)."""
    [result] = run_loaded(load_spec(write_spec(small_spec(plant="upper", nominal="lower"))), out_dir=tmp_path)
    assert result.summary["max_error_rad"] > 1e-4


def test_divergence_ends_cleanly_with_readable_file(write_spec, tmp_path):
    spec = small_spec(
        controller={"kind": "pd", "kp": 0.0, "kd": 0.0},
        trajectory={"kind": "constant", "position": [1.2, 0.0], "duration": 3.0},
        simulation={"velocity_limit": 2.0},
    )
    [result] = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    assert result.status == "diverged"
    data = read_run(result.path, series=["time", "q"])
    assert data.attrs["status"] == "diverged" and data.attrs["complete"] is False
    assert 0 < data.attrs["diverged_at_s"] < 3.0
    assert len(data.series["time"]) == data.attrs["n_samples"] < 3000
    assert data.summary["status"] == "diverged"


class _InterruptAt(Controller):
    """Zero torque, then Ctrl-C at t = 0.2 s (stands in for a user's interrupt)."""

    def compute(self, t, meas, ref):
        if t >= 0.2:
            raise KeyboardInterrupt
        self.command[:] = 0.0


def test_interrupted_run_leaves_readable_file(write_spec, tmp_path):
    exp = build_experiment(load_spec(write_spec(small_spec())))
    controller = _InterruptAt(exp.spec.controller, exp.controller_context())
    result = run_controller(exp, controller, tmp_path / "run.h5")
    assert result.status == "interrupted"
    data = read_run(result.path, series=["time", "q", "tau"])
    assert data.attrs["complete"] is False and data.attrs["status"] == "interrupted"
    assert len(data.series["time"]) == 200
    assert np.all(np.isfinite(data.series["q"]))


def test_unreached_window_metrics_are_absent(write_spec, tmp_path, cli):
    """Interrupted at 0.2 s with settle_time 0.3 s: the "after settling" metrics are NaN, — and null."""
    exp = build_experiment(load_spec(write_spec(small_spec(simulation={"settle_time": 0.3}))))
    result = run_controller(exp, _InterruptAt(exp.spec.controller, exp.controller_context()), tmp_path / "run.h5")
    assert result.status == "interrupted"
    for key in ("rms_error_settled_rad", "max_error_settled_rad", "within_epsilon_settled"):
        assert np.isnan(result.summary[key]), key
    assert np.isfinite(result.summary["rms_error_rad"])
    shown = cli("show", result.path, "--json")
    summary = json.loads(shown.stdout)["summary"]
    assert summary["rms_error_settled_rad"] is None and summary["max_error_settled_rad"] is None
    table = cli("show", result.path).stdout
    [row] = [line for line in table.splitlines() if "RMS ‖e‖ after settling" in line]
    assert "—" in row


def test_zero_order_hold_and_substeps(write_spec, tmp_path):
    """With dt = 4 ms the command is held over 4 substeps; logged /time is at sample instants."""
    spec = small_spec(sensors={"dt": 0.004})
    loaded = load_spec(write_spec(spec))
    exp = build_experiment(loaded)
    assert exp.substeps == 4 and exp.n_samples == 125
    [result] = run_loaded(loaded, out_dir=tmp_path)
    data = read_run(result.path, series=["time"])
    np.testing.assert_allclose(np.diff(data.series["time"]), 0.004)


def test_noise_realisation_is_seeded(write_spec, tmp_path):
    spec = small_spec(sensors={"position_noise": 1e-3, "velocity": {"kind": "moving_average", "window": 4}})
    path = write_spec(spec)
    a = run_loaded(load_spec(path), out_dir=tmp_path)[0]
    b = run_loaded(load_spec(path), out_dir=tmp_path)[0]
    qa = read_run(a.path, series=["q_meas"]).series["q_meas"]
    qb = read_run(b.path, series=["q_meas"]).series["q_meas"]
    np.testing.assert_array_equal(qa, qb)
    assert a.path != b.path  # nothing overwritten
    c = run_loaded(load_spec(path, ["seed=4"]), out_dir=tmp_path)[0]
    assert not np.array_equal(qa, read_run(c.path, series=["q_meas"]).series["q_meas"])


def test_saturation_is_counted(write_spec, tmp_path):
    spec = small_spec(actuators={"torque_limit": [20.0, 5.0]})
    [result] = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    data = read_run(result.path, series=["tau"])
    assert np.abs(data.series["tau"]).max(axis=0) == pytest.approx([20.0, 5.0])
    assert result.summary["saturation_fraction"] > 0.5


def _simulate_in_memory(exp, controller):
    """Run ``controller`` on ``exp`` into fresh in-memory buffers: (result, buffers)."""
    from robctl.runner import series_layout
    from robctl.sim import simulate

    buffers = {name: np.zeros((exp.n_samples, *s.shape)) for name, s in series_layout(exp, controller).items()}
    return simulate(exp, controller, buffers), buffers


def test_the_simulator_reads_no_spec():
    """`simulate` takes a built experiment; robctl/sim.py never touches a spec (only docs may name one)."""
    import ast
    import inspect

    from robctl import sim

    assert not [p for p in inspect.signature(sim.simulate).parameters if "spec" in p]
    tree = ast.parse(inspect.getsource(sim))
    reads = [
        node.lineno
        for node in ast.walk(tree)
        if (isinstance(node, ast.Attribute) and "spec" in node.attr)
        or (isinstance(node, ast.Name) and "spec" in node.id)
    ]
    assert reads == []


def test_the_simulator_takes_its_limits_from_the_experiment():
    """A setup with a lower velocity limit than the spec's ends the run there: the setup is what counts."""
    import dataclasses

    from robctl.spec import spec_from_data

    exp = build_experiment(spec_from_data(small_spec(), None, "<test>", None))
    assert exp.spec.simulation.velocity_limit == 1e3
    limits = dataclasses.replace(exp.setup.limits, velocity_limit=1e-3)
    slow = dataclasses.replace(exp, setup=dataclasses.replace(exp.setup, limits=limits))
    result, _ = _simulate_in_memory(slow, slow.make_controller(0))
    assert result.status == "diverged" and "0.001 rad/s" in result.reason
    assert _simulate_in_memory(exp, exp.make_controller(0))[0].status == "ok"


@pytest.mark.parametrize("motors", [False, True])
def test_runs_of_one_experiment_see_the_same_noise_and_disturbance(motors, tmp_path):
    """Sensors and disturbances are fresh per run: a rerun, and a second controller, are bitwise the same."""
    from robctl.spec import spec_from_data
    from tests.helpers import motor_planar2

    spec = small_spec(
        sensors={
            "position_noise": 1e-4,
            "torque_noise": 0.01,
            "velocity_noise": 1e-3,
            "current_noise": 0.01 if motors else 0.0,
        },
        disturbance=[{"kind": "random", "std": 0.2}, {"kind": "sinusoid", "amplitude": 0.1}],
        trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.1},
    )
    if motors:
        spec.update(
            robot=str(motor_planar2(tmp_path)),
            uncertainty=None,
            plant="center",
            voltage_disturbance={"kind": "random", "std": 0.1},
            controller={"kind": "pd", "kp": 40, "kd": 4, "current_loop": {"kp": 20.0, "ki": 100.0}},
        )
    exp = build_experiment(spec_from_data(spec, None, "<test>", None))
    controller = exp.make_controller(0)
    _, first = _simulate_in_memory(exp, controller)
    _, again = _simulate_in_memory(exp, controller)  # the same controller, reset by the simulator
    _, other = _simulate_in_memory(exp, exp.make_controller(0))
    noisy = ["q_meas", "dq_meas", "tau_meas", "disturbance"] + (
        ["current_meas", "voltage_disturbance"] if motors else []
    )
    for name in first:
        if name != "controller/step_time_s":
            np.testing.assert_array_equal(again[name], first[name], err_msg=name)
            np.testing.assert_array_equal(other[name], first[name], err_msg=name)
    for name in noisy:
        assert np.ptp(first[name]) > 0, name  # the noise and disturbances are really there
