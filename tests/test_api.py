"""The Python API: robctl.load_spec, run, open_run, compare, identify (the functions the CLI calls)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

import robctl
from robctl.errors import SpecError
from robctl.runlog import read_run
from tests.helpers import ROOT, small_spec


def spec_file(tmp_path, **overrides):
    spec = small_spec(**overrides)
    spec["trajectory"]["duration"] = 0.1
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    return path


@pytest.mark.slow  # a Python subprocess
def test_import_is_light_and_exports_the_interface():
    code = "import sys, robctl; print(sorted(m for m in ('numpy', 'pydantic', 'h5py', 'xarray') if m in sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env={"PYTHONPATH": str(ROOT)}
    ).stdout
    assert out.strip() == "[]"
    from robctl.controllers.base import Controller, ControllerParams, Measurement, ReferenceSample

    assert (robctl.Controller, robctl.ControllerParams, robctl.Measurement, robctl.ReferenceSample) == (
        Controller,
        ControllerParams,
        Measurement,
        ReferenceSample,
    )
    with pytest.raises(AttributeError):
        _ = robctl.not_a_name


def test_load_spec_with_overrides_and_errors(tmp_path):
    path = spec_file(tmp_path)
    loaded = robctl.load_spec(path, overrides=["controller.kp=50"])
    assert loaded.spec.controller.kp == 50 and loaded.path == path
    with pytest.raises(SpecError, match=r"controller.kpp: unknown key 'kpp' \(did you mean 'kp'\?\)"):
        robctl.load_spec(path, overrides=["controller.kpp=50"])


def test_run_returns_paths_statuses_and_summaries(tmp_path):
    path = spec_file(
        tmp_path,
        controllers=[{"kind": "pd", "gravity_compensation": True}, {"kind": "computed_torque", "kp": 400, "kd": 40}],
    )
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
    results = robctl.run(path, out=tmp_path / "a") + robctl.run(
        path, out=tmp_path / "b", overrides=["controller.kp=100"]
    )
    comparison = robctl.compare([r.path for r in results])
    assert comparison.statuses == ["ok", "ok"] and comparison.files == [str(r.path) for r in results]
    rms = next(row for row in comparison.rows if row.name == "rms_error_rad")
    assert rms.best == int(np.argmin(rms.values))
    by_spec = robctl.compare(path, controllers=["pd", "computed_torque"], out=tmp_path / "c", metrics=["rms_error_rad"])
    assert [row.name for row in by_spec.rows] == ["rms_error_rad"] and len(by_spec.names) == 2
    with pytest.raises(SpecError, match="need a spec"):
        robctl.compare([r.path for r in results], controllers=["pd"])


def test_identify_from_run_files_is_the_cli_fit(tmp_path, cli):
    spec = small_spec(
        sensors={"dt": 0.002, "torque_noise": 0.01},
        trajectory={"kind": "sinusoid", "amplitude": [0.6, 0.6], "omega": [2.0, 3.0], "duration": 2.0},
        plant={"payload": 2.0},
    )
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


# -- real functions, not callable modules ---------------------------------------------

IMPORT_ORDERS = {
    "the package first": "import robctl; from robctl.comparison import compare_runs; import robctl.identification.fit",
    "the submodules first": "from robctl.comparison import compare_runs; import robctl.identification.fit; import robctl",
    "the spec first (it imports robctl.identification.spec)": "import robctl.spec; import robctl.comparison; import robctl",
    "the CLI first": "import robctl.cli.main, robctl.cli.compare, robctl.cli.identify; import robctl",
    "the API module first": "import robctl.api; import robctl",
}
CHECK_FUNCTIONS = """
import importlib, inspect, sys, types
import robctl, robctl.api
for name, first in (("compare", "inputs"), ("identify", "data")):
    function = getattr(robctl, name)
    assert inspect.isfunction(function) and function is getattr(robctl.api, name), (name, function)
    assert list(inspect.signature(function).parameters)[0] == first, inspect.signature(function)
assert isinstance(importlib.import_module("robctl.comparison"), types.ModuleType)
assert isinstance(importlib.import_module("robctl.identification"), types.ModuleType)
from robctl.comparison import compare_runs
from robctl.identification import FitOptions, prepare_samples
package = sys.modules["robctl.identification"]
assert package.FitOptions is sys.modules["robctl.identification.spec"].FitOptions  # each submodule ran once
assert robctl.compare is robctl.api.compare and robctl.identify is robctl.api.identify
import robctl.identification as imported
assert imported is package and robctl.identify is robctl.api.identify  # importing the package leaves the function
print("ok")
"""


@pytest.mark.slow
@pytest.mark.parametrize("imports", list(IMPORT_ORDERS.values()), ids=list(IMPORT_ORDERS))
def test_compare_and_identify_are_functions_whatever_was_imported_first(imports):
    done = subprocess.run(
        [sys.executable, "-c", f"{imports}\n{CHECK_FUNCTIONS}"],
        capture_output=True,
        text=True,
        env={"PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"},
        check=False,
    )
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr


def test_compare_and_identify_show_their_parameters():
    import inspect

    assert list(inspect.signature(robctl.compare).parameters) == [
        "inputs",
        "metrics",
        "allow_different",
        "controllers",
        "overrides",
        "out",
    ]
    params = inspect.signature(robctl.identify).parameters
    assert list(params)[:3] == ["data", "robot", "structure"] and params["norm"].default == 1
    assert "metrics : sequence of str" in robctl.compare.__doc__


def test_the_identification_package_gives_every_name_it_lists():
    import importlib

    package = importlib.import_module("robctl.identification")
    assert sorted(package.__all__) == sorted(package._MODULE_OF)
    for name in package.__all__:
        value = getattr(package, name)
        assert getattr(value, "__module__", "").startswith("robctl.identification."), name
    assert package.fit is importlib.import_module("robctl.identification.fit")
    with pytest.raises(AttributeError):
        _ = package.not_a_name


# -- overrides: one string or several ------------------------------------------------


def test_one_override_is_a_string_not_its_characters(tmp_path):
    path = spec_file(tmp_path)
    assert robctl.load_spec(path, overrides="controller.kp=50").spec.controller.kp == 50
    assert robctl.load_spec(path, overrides=("controller.kp=60",)).spec.controller.kp == 60
    [result] = robctl.run(path, out=tmp_path / "runs", overrides="controller.kp=70")
    assert yaml.safe_load(read_run(result.path).attrs["spec_yaml"])["controller"]["kp"] == 70
    comparison = robctl.compare(path, controllers=["pd", "computed_torque"], overrides="seed=4", out=tmp_path / "c")
    assert comparison.statuses == ["ok", "ok"]


@pytest.mark.parametrize(
    "overrides, message",
    [(b"seed=3", "not bytes"), ({"seed": 3}, "not dict"), (3, "not int"), (["seed=3", 4], "got int 4")],
)
def test_overrides_of_another_type_are_refused_naming_the_argument(tmp_path, overrides, message):
    with pytest.raises(SpecError, match=rf"^overrides: .*{message}"):
        robctl.load_spec(spec_file(tmp_path), overrides=overrides)


# -- run: a path, a LoadedSpec or a dict -------------------------------------------------


def test_run_takes_a_spec_as_a_dict_validated_like_a_file(tmp_path):
    data = small_spec()
    data["trajectory"]["duration"] = 0.1
    before = json.dumps(data)
    [from_dict] = robctl.run(data, out=tmp_path / "a", overrides="controller.kd=30")
    assert json.dumps(data) == before  # the caller's dict is left alone
    path = spec_file(tmp_path)
    [from_file] = robctl.run(path, out=tmp_path / "b", overrides=["controller.kd=30"])
    assert from_dict.summary["rms_error_rad"] == from_file.summary["rms_error_rad"]
    assert read_run(from_dict.path).attrs["spec_sha256"] == read_run(from_file.path).attrs["spec_sha256"]


@pytest.mark.parametrize(
    "change, message",
    [
        ({"controller": {"kind": "pd", "kpp": 1}}, r"<spec dict>: controller.kpp: unknown key 'kpp'"),
        ({"seed": np.int64(3)}, r"<spec dict>: seed: a numpy.int64, not YAML data"),
        (
            {"trajectory": {"kind": "sinusoid", "amplitude": [0.5, np.float64(0.4)]}},
            r"<spec dict>: trajectory.amplitude\[1\]: a numpy.float64",
        ),
    ],
)
def test_a_bad_spec_dict_names_the_key(tmp_path, change, message):
    with pytest.raises(SpecError, match=message):
        robctl.run({**small_spec(), **change}, out=tmp_path)


def test_run_refuses_other_inputs_as_robctl_errors(tmp_path):
    with pytest.raises(SpecError, match="spec_or_path: expected a spec file, a LoadedSpec or a dict, not int"):
        robctl.run(3, out=tmp_path)
    with pytest.raises(SpecError, match="overrides: .*load_spec"):
        robctl.run(robctl.load_spec(spec_file(tmp_path)), out=tmp_path, overrides="seed=1")


# -- one error base ---------------------------------------------------------------------


def test_every_robctl_error_is_a_robctl_error_exported_at_the_top():
    from robctl import errors
    from robctl.comparison import IncomparableRunsError

    assert robctl.RobctlError is errors.RobctlError and robctl.SpecError is errors.SpecError
    for cls in (errors.SpecError, errors.RunFileError, errors.RunWriteError, IncomparableRunsError):
        assert issubclass(cls, robctl.RobctlError), cls
    assert not issubclass(errors.RunFileError, FileNotFoundError)  # the file exists: it is something else
    assert {"RobctlError", "SpecError"} <= set(dir(robctl))


# -- open_run: what a file is when it is no run file ---------------------------------------


def _foreign_files(tmp_path):
    import gzip

    import h5py

    spec = spec_file(tmp_path)
    gz = tmp_path / "run.h5.gz"
    gz.write_bytes(gzip.compress(b"\x89HDF\r\n\x1a\n" + bytes(100)))
    with h5py.File(tmp_path / "foreign.h5", "w") as f:
        f["x"] = [1.0]
    (tmp_path / "data.csv").write_text("t,q\n0,1\n")
    (tmp_path / "noise.bin").write_bytes(bytes(range(256)) * 4)
    return {
        "spec": (spec, r"a YAML file \(a spec\?"),
        "gzip": (gz, "gzip-compressed"),
        "foreign HDF5": (tmp_path / "foreign.h5", "an HDF5 file without robctl's attributes"),
        "CSV": (tmp_path / "data.csv", "a CSV file"),
        "binary": (tmp_path / "noise.bin", "binary data"),
    }


def test_open_run_says_what_a_file_is_when_it_is_no_run_file(tmp_path):
    from robctl.errors import RunFileError

    for what, (path, message) in _foreign_files(tmp_path).items():
        with pytest.raises(RunFileError, match=rf"^{path}: not a robctl run file.*{message}") as caught:
            robctl.open_run(path)
        assert isinstance(caught.value, robctl.RobctlError), what
    with pytest.raises(SpecError, match="file not found"):
        robctl.open_run(tmp_path / "missing.h5")


def test_the_cli_says_it_too(tmp_path, cli):
    shown = cli("show", spec_file(tmp_path))
    assert shown.exit_code == 2 and "spec.yaml: not a robctl run file: a YAML file (a spec?" in shown.stderr


def test_open_run_names_the_groups_a_file_has(tmp_path):
    from robctl.errors import RunFileError

    [result] = robctl.run(spec_file(tmp_path, controller={"kind": "ia_id"}), out=tmp_path / "runs")
    with pytest.raises(
        RunFileError,
        match=r"group: no group 'nope' in this run file \(its groups: controller, "
        r"nominal, perturbation, plant, summary, uncertainty\)",
    ):
        robctl.open_run(result.path, group="nope")
    assert robctl.open_run(result.path, group="/controller").sizes["time"] == 100
    assert robctl.open_run(result.path, group="summary").attrs["status"] == "ok"


# -- versions: the package's and the run file's layout ------------------------------------


def test_the_package_version_has_one_source():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11
    read_attr = pytest.importorskip("setuptools.config.expand").read_attr

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" not in project["project"] and "version" in project["project"]["dynamic"]
    attr = project["tool"]["setuptools"]["dynamic"]["version"]["attr"]
    assert attr == "robctl.__version__" and read_attr(attr, root_dir=ROOT) == robctl.__version__
    assert tuple(int(x) for x in robctl.__version__.split(".")[:2]) >= (0, 2)  # docs speak of "robctl 0.2"


def test_run_files_carry_their_layout_and_readers_branch_on_it(tmp_path):
    import h5py

    from robctl.errors import RunFileError
    from robctl.runlog import LAYOUT_VERSION

    [result] = robctl.run(spec_file(tmp_path), out=tmp_path / "runs")
    with h5py.File(result.path) as f:
        assert f.attrs["layout_version"] == LAYOUT_VERSION == 3 and f.attrs["robctl_version"] == robctl.__version__
    assert read_run(result.path).layout == 3
    with h5py.File(result.path, "r+") as f:  # a file of robctl 0.1 with dimension scales: layout 2
        del f.attrs["layout_version"]
    assert read_run(result.path).layout == 2 and robctl.open_run(result.path).q.dims == ("time", "joint")
    with h5py.File(result.path, "r+") as f:
        f.attrs["layout_version"] = 4
    with pytest.raises(
        RunFileError,
        match=r"a run file of layout 4, written by robctl .*: this robctl \(.*\) reads "
        r"layouts up to 3; upgrade robctl",
    ):
        robctl.open_run(result.path)


def test_the_old_file_is_layout_1_and_opens_from_its_layout(tmp_path):
    import gzip

    old = tmp_path / "old.h5"
    old.write_bytes(gzip.decompress((ROOT / "tests" / "data" / "run_main-9de4467.h5.gz").read_bytes()))
    assert read_run(old).layout == 1 and not read_run(old).labelled
    ds = robctl.open_run(old)
    assert ds.q.dims == ("time", "joint") and list(ds.joint.values) == ["joint1", "joint2"]
    with pytest.raises(SpecError, match="its groups: "):
        robctl.open_run(old, group="nope")
