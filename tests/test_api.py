"""The Python API: robctl.load_spec, run, open_run, compare, identify (the functions the CLI calls)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml
from conftest import ROOT, small_spec

import robctl
from robctl.errors import SpecError
from robctl.runlog import read_run


def spec_file(tmp_path, **overrides):
    spec = small_spec(**overrides)
    spec["trajectory"]["duration"] = 0.1
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


def test_import_is_light_and_exports_the_interface():
    code = "import sys, robctl; print(sorted(m for m in ('numpy', 'pydantic', 'h5py', 'xarray') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"PYTHONPATH": str(ROOT)}).stdout
    assert out.strip() == "[]"
    from robctl.controllers.base import Controller, ControllerParams, Measurement, ReferenceSample
    assert (robctl.Controller, robctl.ControllerParams, robctl.Measurement, robctl.ReferenceSample) == (
        Controller, ControllerParams, Measurement, ReferenceSample)
    with pytest.raises(AttributeError):
        _ = robctl.not_a_name


def test_load_spec_with_overrides_and_errors(tmp_path):
    path = spec_file(tmp_path)
    loaded = robctl.load_spec(path, overrides=["controller.kp=50"])
    assert loaded.spec.controller.kp == 50 and loaded.path == path
    with pytest.raises(SpecError, match=r"controller.kpp: unknown key 'kpp' \(did you mean 'kp'\?\)"):
        robctl.load_spec(path, overrides=["controller.kpp=50"])


def test_run_returns_paths_statuses_and_summaries(tmp_path):
    path = spec_file(tmp_path, controllers=[{"kind": "pd", "gravity_compensation": True},
                                            {"kind": "computed_torque", "kp": 400, "kd": 40}])
    data = yaml.safe_load(path.read_text())
    del data["controller"]
    path.write_text(yaml.safe_dump(data))
    results = robctl.run(path, out=tmp_path / "runs", overrides=["controllers[1].kp=300"])
    assert [r.kind for r in results] == ["pd", "computed_torque"]
    for r in results:
        assert r.path.parent == tmp_path / "runs" and r.path.exists() and r.status == "ok"
        stored = read_run(r.path).summary
        assert set(r.summary) == set(stored) and r.summary["rms_error_rad"] == stored["rms_error_rad"]
    assert yaml.safe_load(read_run(results[1].path).attrs["spec_yaml"])["controllers"][1]["kp"] == 300
    again = robctl.run(robctl.load_spec(path), out=tmp_path / "again")
    assert again[0].summary["rms_error_rad"] == results[0].summary["rms_error_rad"]
    with pytest.raises(ValueError, match="load_spec"):
        robctl.run(robctl.load_spec(path), out=tmp_path, overrides=["seed=1"])


def test_open_run_gives_a_labelled_dataset(tmp_path):
    [result] = robctl.run(spec_file(tmp_path, controller={"kind": "ia_id"}), out=tmp_path / "runs")
    ds = robctl.open_run(result.path)
    assert ds.q.dims == ("time", "joint") and list(ds.joint.values) == ["joint1", "joint2"]
    assert ds.q.attrs["units"] == "rad" and ds.attrs["controller"] == "ia_id"
    error = (ds.q_des - ds.q).sel(joint="joint1")
    assert error.dims == ("time",) and np.isfinite(error.values).all()
    bound = robctl.open_run(result.path, group="perturbation")
    assert list(bound.joint.values) == ["joint1", "joint2"]
    np.testing.assert_array_equal(bound.time.values, ds.time.values)
    assert bool((bound.lower <= bound.upper).all())


def test_compare_run_files_and_a_spec(tmp_path):
    path = spec_file(tmp_path)
    results = robctl.run(path, out=tmp_path / "a") + robctl.run(path, out=tmp_path / "b",
                                                                  overrides=["controller.kp=100"])
    comparison = robctl.compare([r.path for r in results])
    assert comparison.statuses == ["ok", "ok"] and comparison.files == [str(r.path) for r in results]
    rms = next(row for row in comparison.rows if row.name == "rms_error_rad")
    assert rms.best == int(np.argmin(rms.values))
    by_spec = robctl.compare(path, controllers=["pd", "computed_torque"], out=tmp_path / "c",
                             metrics=["rms_error_rad"])
    assert [row.name for row in by_spec.rows] == ["rms_error_rad"] and len(by_spec.names) == 2
    with pytest.raises(SpecError, match="need a spec"):
        robctl.compare([r.path for r in results], controllers=["pd"])


def test_identify_from_run_files_is_the_cli_fit(tmp_path, cli):
    spec = small_spec(sensors={"dt": 0.002, "torque_noise": 0.01},
                      trajectory={"kind": "sinusoid", "amplitude": [0.6, 0.6], "omega": [2.0, 3.0],
                                  "duration": 2.0}, plant={"payload": 2.0})
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))
    [result] = robctl.run(path, out=tmp_path / "runs")
    prior = tmp_path / "prior.yaml"
    prior.write_text(yaml.safe_dump({"payload": {"link": "tool", "mass": [0.0, 5.0]}}))
    out = tmp_path / "set.yaml"
    fit = robctl.identify([result.path], structure=str(prior), out=out)
    assert out.exists() and fit.report["file"] == str(out)
    assert fit.report["training"]["contained_fraction"] == 1.0
    shown = cli("identify", result.path, "--structure", prior, "--test-end", "0", "--json")
    assert shown.exit_code == 0, shown.stderr
    report = json.loads(shown.stdout)
    assert report["generators"] == fit.report["generators"] and report["disturbance"] == fit.report["disturbance"]
    assert report["training"] == fit.report["training"]
    with pytest.raises(SpecError, match="exists"):
        robctl.identify([result.path], structure=str(prior), out=out)
    with pytest.raises(SpecError, match="norm"):
        robctl.identify([result.path], norm=3)
