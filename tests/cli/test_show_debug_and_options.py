"""`show` on interrupted, diverged and error runs; ROBCTL_DEBUG; campaign plants `--plants vertices|grid`;
identify `--filter` and `--cutoff`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from robctl.experiment import build_experiment
from robctl.identification import DerivativeFilter, FitOptions, identify_files, load_structure
from robctl.robots import load_robot
from robctl.runner import run_controller
from robctl.spec import load_spec
from tests.helpers import small_spec


def _run_with(write_spec, tmp_path, name: str, fault) -> tuple:
    """A real run whose controller hits ``fault(k, command)`` at every step (k = step index)."""
    exp = build_experiment(load_spec(write_spec(small_spec(name=name), f"{name}.yaml")))
    ctrl = exp.make_controller(0)
    inner, calls = ctrl.compute, []

    def compute(t, meas, ref):
        inner(t, meas, ref)
        calls.append(t)
        fault(len(calls) - 1, ctrl.command)

    ctrl.compute = compute
    return exp, ctrl


def _interrupt(k, command):
    if k == 120:
        raise KeyboardInterrupt


def _explode(k, command):
    if k >= 50:
        command[:] = 1e6  # N·m: the arm spins past the velocity limit


def _crash(k, command):
    if k == 80:
        raise RuntimeError("controller bug at sample 80")


@pytest.mark.parametrize("fault, status", [(_interrupt, "interrupted"), (_explode, "diverged")])
def test_show_reports_an_interrupted_or_diverged_run(cli, write_spec, tmp_path, fault, status):
    exp, ctrl = _run_with(write_spec, tmp_path, status, fault)
    result = run_controller(exp, ctrl, tmp_path / f"{status}.h5")
    assert result.status == status
    if status == "interrupted":
        assert result.reason.startswith("interrupted")
    shown = cli("show", result.path, "--json")
    assert shown.exit_code == 0, shown.stderr
    report = json.loads(shown.stdout)
    assert report["status"] == status and report["summary"]["status"] == status
    assert 0 < report["summary"]["simulated_time_s"] < exp.n_samples * exp.dt
    table = cli("show", result.path)
    assert table.exit_code == 0 and status in table.stdout


def test_show_of_an_error_run_says_it_has_no_summary(cli, write_spec, tmp_path):
    exp, ctrl = _run_with(write_spec, tmp_path, "error", _crash)
    with pytest.raises(RuntimeError, match="sample 80"):
        run_controller(exp, ctrl, tmp_path / "error.h5")
    (path,) = tmp_path.glob("error*.h5")
    shown = cli("show", path, "--json")
    assert shown.exit_code == 1
    assert "no summary (status error, complete=False)" in shown.stderr
    report = json.loads(shown.stdout)
    assert report["summary"] == {} and "sample 80" in report["attrs"]["error"]
    assert report["attrs"]["status"] == "error"


def test_robctl_debug_shows_the_traceback_of_an_unexpected_error(cli, write_spec, tmp_path, monkeypatch):
    import robctl.runlog

    (run,) = [
        r["file"] for r in json.loads(cli("run", write_spec(small_spec()), "--out", tmp_path, "--json").stdout)["runs"]
    ]

    def broken(*args, **kwargs):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(robctl.runlog, "read_run", broken)  # what `show` reads the file with
    monkeypatch.delenv("ROBCTL_DEBUG", raising=False)
    quiet = cli("show", run)
    assert quiet.exit_code == 1
    assert "failed: ZeroDivisionError: a bug" in quiet.stderr and "ROBCTL_DEBUG=1" in quiet.stderr
    assert "Traceback" not in quiet.stderr
    monkeypatch.setenv("ROBCTL_DEBUG", "1")
    with pytest.raises(ZeroDivisionError, match="a bug"):
        cli("show", run)


@pytest.mark.parametrize(
    "mode, expected",
    [
        ("vertices", [[-1.0, -1.0], [-1.0, 1.0], [1.0, -1.0], [1.0, 1.0]]),
        ("grid", [[a, b] for a in (-1.0, 0.0, 1.0) for b in (-1.0, 0.0, 1.0)]),
    ],
)
def test_campaign_plants_vertices_and_grid_through_the_cli(cli, write_spec, tmp_path, mode, expected):
    """Two generators (payload, joint-1 viscous friction): 2² vertices, or a 3 × 3 grid of coefficients."""
    spec = small_spec(
        uncertainty={"payload": {"link": "tool", "mass": [0.0, 5.0]}, "friction": {"viscous": [[0.0, 0.5], [0.0, 0.0]]}}
    )
    spec["trajectory"]["duration"] = 0.05
    result = cli("run", write_spec(spec), "--out", tmp_path, "--plants", mode, "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    campaign = json.loads(Path(report["campaign"]).read_text())
    assert sorted(plant["delta"] for plant in campaign["plants"]) == sorted(expected)
    assert {plant["kind"] for plant in campaign["plants"]} == {"vertex" if mode == "vertices" else "grid"}
    assert sorted(run["plant"] for run in campaign["runs"]) == list(range(len(expected)))
    assert all(run["status"] == "ok" for run in campaign["runs"])
    assert report["ran"] == len(expected)


@pytest.fixture(scope="module")
def data_file(tmp_path_factory):
    """One noisy planar2 run (torque and encoder noise) to identify from."""
    folder = tmp_path_factory.mktemp("ident-cli")
    spec = small_spec(
        sensors={"dt": 0.002, "torque_noise": 0.05, "position_noise": 1e-5},
        trajectory={"kind": "sinusoid", "amplitude": [0.8, 0.6], "omega": [2.0, 3.0], "duration": 3.0},
    )
    path = folder / "data.yaml"
    path.write_text(json.dumps(spec))
    from robctl.runner import run_loaded

    (result,) = run_loaded(load_spec(path), out_dir=folder)
    return result.path


@pytest.mark.parametrize("method, cutoff", [("savgol", 8.0), ("butterworth", 5.0)])
def test_identify_filter_and_cutoff_reach_the_fit(cli, data_file, method, cutoff):
    shown = cli("identify", data_file, "--filter", method, "--cutoff", cutoff, "--test-end", "0", "--json")
    assert shown.exit_code == 0, shown.stderr
    report = json.loads(shown.stdout)
    robot = load_robot("planar2")
    options = FitOptions(structure="box", filter=DerivativeFilter(method=method, cutoff_hz=cutoff))
    direct = identify_files([data_file], robot, load_structure(None, robot), options)
    assert report["objective"] == pytest.approx(direct.report["objective"], rel=1e-9)
    assert report["samples"] == direct.report["samples"]
    other = FitOptions(structure="box", filter=DerivativeFilter(method=method, cutoff_hz=2 * cutoff))
    assert not np.isclose(
        identify_files([data_file], robot, load_structure(None, robot), other).report["objective"],
        report["objective"],
        rtol=1e-6,
    )


@pytest.mark.parametrize("args, option", [(("--filter", "median"), "--filter"), (("--cutoff", "-1"), "--cutoff")])
def test_identify_rejects_a_bad_filter_or_cutoff_naming_the_option(cli, data_file, args, option):
    result = cli("identify", data_file, *args)
    assert result.exit_code == 2
    assert option in result.stderr and "Traceback" not in result.stderr
