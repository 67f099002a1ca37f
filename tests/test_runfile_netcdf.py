"""Run files are NetCDF-4 (labelled dimensions, CF units), and run files of the layout before dimension scales read.

tests/data/run_main-9de4467.h5.gz is a run file written by robctl at commit
9de4467 (before dimension scales; ``unit`` attributes, 2-D attributes) from
the spec stored in it (planar2, spong_robust, 20 samples), gzipped.
"""

from __future__ import annotations

import gzip
import json
import shutil
from pathlib import Path

import h5netcdf
import h5py
import numpy as np
import pytest
import xarray as xr
import yaml

import robctl
import robctl.identification as ident
from robctl.robots import load_robot
from robctl.runlog import read_run
from robctl.runner import run_loaded
from robctl.spec import load_spec
from tests.helpers import ROOT

OLD = ROOT / "tests" / "data" / "run_main-9de4467.h5.gz"


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    """The stored file, and the same spec run by this code (plus ia_id, which logs /perturbation, and a motor robot)."""
    folder = tmp_path_factory.mktemp("netcdf")
    old = folder / "old.h5"
    with gzip.open(OLD) as src, old.open("wb") as dst:
        shutil.copyfileobj(src, dst)
    with h5py.File(old) as f:
        spec = yaml.safe_load(f.attrs["spec_yaml"])
    spec["controllers"] = [spec.pop("controller"), {"kind": "ia_id"}]
    (folder / "spec.yaml").write_text(yaml.safe_dump(spec))
    new, bounded = run_loaded(load_spec(folder / "spec.yaml"), out_dir=folder / "runs")
    rled = {
        "name": "rled",
        "robot": "rled1",
        "plant": {"vertex": [-1, 1, 1, 1, -1, -1, -1]},
        "trajectory": {"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 1.0, "duration": 0.02},
        "controller": {"kind": "rled_adaptive_backstepping"},
    }
    (folder / "rled.yaml").write_text(yaml.safe_dump(rled))
    [motor] = run_loaded(load_spec(folder / "rled.yaml"), out_dir=folder / "runs")
    return {"old": old, "new": new.path, "bounded": bounded.path, "motor": motor.path, "folder": folder}


def test_xarray_opens_a_run_file_with_named_dimensions_joint_names_and_units(files):
    with xr.open_dataset(files["new"], engine="h5netcdf") as ds:
        assert dict(ds.sizes) == {"time": 20, "joint": 2}
        assert list(ds.joint.values) == ["joint1", "joint2"]
        assert np.allclose(np.diff(ds.time.values), 1e-3)
        assert ds.q.dims == ("time", "joint") and ds.time.attrs["units"] == "s"
        assert ds.q.attrs["units"] == "rad" and ds.tau.attrs["units"] == "N*m"
        assert all("units" in ds[name].attrs for name in ds.data_vars)
        assert ds.attrs["controller"] == "spong_robust" and ds.attrs["status"] == "ok"
        np.testing.assert_array_equal(ds.q.values, read_run(files["new"], series=["q"]).series["q"])


@pytest.mark.parametrize(
    "key, group", [("bounded", "perturbation"), ("bounded", "controller"), ("motor", "controller")]
)
def test_groups_open_with_group_and_every_variable_has_units(files, key, group):
    with xr.open_dataset(files[key], engine="h5netcdf", group=group) as ds:
        assert "time" in ds.dims and ds.sizes["time"] == 20
        assert ds.data_vars and all(
            "units" in ds[name].attrs or "robctl_units" in ds[name].attrs  # free text:
            for name in ds.data_vars
        )  # in long_name (layout 3)
        if group == "perturbation":
            assert set(ds.data_vars) == {"true", "lower", "upper"} and ds.lower.dims == ("time", "joint")
            assert ds.lower.attrs["units"] == "N*m"
    if key == "motor":
        with xr.open_dataset(files[key], engine="h5netcdf", group=group) as ds:
            assert ds.theta_hat.dims == ("time", "theta_hat_dim1")


@pytest.mark.parametrize("key", ["new", "bounded", "motor"])
def test_no_phony_dimensions(files, key):
    """h5netcdf refuses a dataset without dimension scales unless asked for phony dimensions."""
    with h5netcdf.File(files[key], "r") as f:
        groups = [f] + [f[name] for name in f.groups]
        for group in groups:
            for name, var in group.variables.items():
                assert not any(d.startswith("phony") for d in var.dimensions), (group.name, name)
        assert f.dimensions["time"].isunlimited()
        assert f.dimensions["joint"].size == read_run(files[key]).attrs["n_joints"]


def test_matrix_attributes_are_one_dimensional_and_read_back_as_matrices(files):
    with h5py.File(files["new"]) as f:
        assert all(np.ndim(f[g].attrs[k]) <= 1 for g in f if isinstance(f[g], h5py.Group) for k in f[g].attrs)
        assert all(np.ndim(v) <= 1 for v in f.attrs.values())
    old, new = read_run(files["old"]), read_run(files["new"])
    assert np.shape(old.groups["uncertainty"]["generators"]) == (26, 1)
    np.testing.assert_array_equal(new.groups["uncertainty"]["generators"], old.groups["uncertainty"]["generators"])
    assert set(new.groups["uncertainty"]) == set(old.groups["uncertainty"])


def test_the_old_file_still_shows(files, cli):
    shown = cli("show", files["old"])
    assert shown.exit_code == 0, shown.stderr
    assert "RMS ‖e‖" in shown.stdout and "spong_robust" in shown.stdout
    old, new = cli("show", files["old"], "--json"), cli("show", files["new"], "--json")
    assert old.exit_code == new.exit_code == 0
    a, b = json.loads(old.stdout)["summary"], json.loads(new.stdout)["summary"]
    assert set(a) <= set(b)  # newer versions add metrics
    stored = read_run(files["old"]).summary
    assert set(a) == set(stored)
    for key, value in a.items():
        assert value == stored[key] if isinstance(value, str) else np.allclose(value, stored[key]), key


def test_the_old_file_still_compares_plots_and_is_identification_data(files, cli, tmp_path):
    compared = cli("compare", files["old"], files["new"], "--json")
    assert compared.exit_code == 0, compared.stderr  # same plant and trajectory: comparable
    plotted = cli("plot", files["old"], "--out", tmp_path)
    assert plotted.exit_code == 0, plotted.stderr
    assert list(tmp_path.glob("*.png"))
    robot = load_robot("planar2", None)
    old, new = ident.load_data(files["old"], robot), ident.load_data(files["new"], robot)
    # spong_robust's passivity regressor carries gravity in its two Pinocchio calls (faster, on
    # purpose), unlike the code that wrote the stored file: the runs differ in the last bits only.
    np.testing.assert_allclose(old.q, new.q, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(old.tau, new.tau, rtol=1e-12, atol=1e-12)


def test_read_run_gives_units_of_old_and_new_files(files):
    old, new = read_run(files["old"]), read_run(files["new"])
    assert old.units["q"] == new.units["q"] == "rad"
    assert set(old.units) == set(new.units)  # the same series; newer versions declare more units
    assert not old.labelled and new.labelled
    assert "joint" not in read_run(files["new"], series=True).series  # the coordinate is no series


@pytest.mark.parametrize("group", [None, "controller"])
def test_open_run_labels_old_and_new_files_alike(files, group):
    old, new = robctl.open_run(files["old"], group=group), robctl.open_run(files["new"], group=group)
    assert dict(old.sizes) == dict(new.sizes) and set(old.data_vars) == set(new.data_vars)
    assert list(old.joint.values) == list(new.joint.values) == ["joint1", "joint2"]
    raw = read_run(files["old"], series=True)
    prefix = f"{group}/" if group else ""
    for name in old.data_vars:
        assert old[name].dims == new[name].dims, name
        assert old[name].attrs["units"] == raw.units[prefix + name], name
        np.testing.assert_array_equal(old[name].values, raw.series[prefix + name], err_msg=name)
    if group is None:
        assert old.q.attrs["units"] == new.q.attrs["units"] == "rad"
    np.testing.assert_array_equal(old.time.values, raw.series["time"])
