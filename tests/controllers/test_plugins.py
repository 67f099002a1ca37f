"""Controller plugins: examples/my_controller by entry point and by module:Class, campaigns, check-controller.

The example is "installed" the way pip installs it for import and metadata:
its source directory plus a ``my_controller-0.1.0.dist-info`` (METADATA and
entry_points.txt written from the example's own pyproject.toml) on
PYTHONPATH of a real robctl subprocess, so Dask workers inherit it.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml

from robctl.runlog import read_run
from tests.helpers import ROOT

EXAMPLE = ROOT / "examples" / "my_controller"
TIMEOUT_S = 240

SPEC = """\
name: plug
robot: planar2
uncertainty: {payload: {link: tool, mass: [0.0, 2.0]}}
trajectory: {kind: sinusoid, amplitude: [0.5, 0.4], omega: [2.0, 3.0], duration: 0.1}
controller:
  kind: KIND
  kp: 300
  kd: 30
"""

BROKEN = '''\
"""Deliberately broken controllers (seed 001_061f90cfaac33ab3.txt Sec. II-B: the PD law, broken)."""

import numpy as np

from robctl import Controller, ControllerParams
from robctl.controllers.base import ControllerTags


class Leaky(Controller):
    """Keeps a copy of every measurement (memory grows per step)."""

    Params = ControllerParams
    tags = ControllerTags(description="keeps every sample")

    def reset(self):
        super().reset()
        self.history = []

    def compute(self, t, meas, ref):
        self.history.append(meas.q.copy())
        self.command[:] = 10.0 * (ref.q - meas.q)


class NaNs(Controller):
    """Returns NaN commands."""

    Params = ControllerParams
    tags = ControllerTags(description="returns NaN")

    def compute(self, t, meas, ref):
        self.command[:] = np.nan


class Temporaries(Controller):
    """The PD law of Leaky without the leak, but with a new (n, 64) scratch array every step."""

    Params = ControllerParams
    tags = ControllerTags(description="allocates a scratch array per step")

    def compute(self, t, meas, ref):
        scratch = np.zeros((self.n, 64))
        np.subtract(ref.q, meas.q, out=self.command)
        self.command *= 10.0
        self.command += scratch[:, 0]


class NotAController:
    """Not a robctl.Controller."""
'''


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """A directory holding the example's dist-info (entry points from its pyproject) and the broken module."""
    root = tmp_path_factory.mktemp("site")
    project = toml_section(EXAMPLE / "pyproject.toml", "project")
    info = root / f"my_controller-{project['version']}.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n")
    points = toml_section(EXAMPLE / "pyproject.toml", 'project.entry-points."robctl.controllers"')
    lines = ["[robctl.controllers]"] + [f"{k} = {v}" for k, v in points.items()]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n")
    (root / "broken_controllers.py").write_text(BROKEN)
    return root


def toml_section(path: Path, header: str) -> dict[str, str]:
    """The ``key = "string"`` lines of one ``[header]`` table (tomllib needs Python 3.11)."""
    text = path.read_text()
    body = text.split(f"[{header}]\n", 1)[1].split("\n[", 1)[0]
    return dict(re.findall(r'^([\w.-]+) = "([^"]*)"$', body, flags=re.MULTILINE))


def env_with(*paths: Path) -> dict[str, str]:
    return {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), *map(str, paths)]),
        "MPLBACKEND": "Agg",
        "COLUMNS": "200",
    }


def robctl(site: Path, *args, cwd: Path | None = None, plugin: bool = True) -> subprocess.CompletedProcess:
    paths = (EXAMPLE / "src", site) if plugin else (site,)
    return subprocess.run(
        [sys.executable, "-m", "robctl", *map(str, args)],
        env=env_with(*paths),
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
    )


@pytest.fixture
def in_process(site, monkeypatch, cli):
    """The CLI in this process with the example and the broken module importable (faster than a subprocess)."""
    monkeypatch.syspath_prepend(str(EXAMPLE / "src"))
    monkeypatch.syspath_prepend(str(site))
    return cli


def write(tmp_path: Path, kind: str, text: str = SPEC) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(text.replace("KIND", kind))
    return path


@pytest.mark.slow  # robctl subprocesses
def test_entry_point_is_listed(site):
    result = robctl(site, "list", "controllers")
    assert result.returncode == 0, result.stderr
    assert "my_pd" in result.stdout and "my_controller:MyPD" in result.stdout
    assert "example plugin" in result.stdout


@pytest.mark.slow  # robctl subprocesses
@pytest.mark.parametrize("kind", ["my_pd", "my_controller:MyPD"])
def test_runs_by_entry_point_name_and_by_module_class(site, tmp_path, kind):
    result = robctl(site, "run", write(tmp_path, kind), "--out", tmp_path / "runs", "--json")
    assert result.returncode == 0, result.stderr
    [record] = json.loads(result.stdout)["runs"]
    run = read_run(Path(record["file"]), series=True)
    assert run.attrs["status"] == "ok" and run.attrs["controller_kind"] == kind
    assert ":" not in Path(record["file"]).name
    assert run.summary["rms_error_rad"] < 0.05  # it tracks: the law is applied
    params = json.loads(run.groups["controller"]["params_json"])
    assert params["kp"] == 300 and params["kd"] == 30 and params["kind"] == kind


@pytest.mark.slow  # robctl subprocesses
def test_typo_in_a_plugin_parameter_is_refused_with_its_line(site, tmp_path):
    spec = write(tmp_path, "my_pd", SPEC.replace("  kd: 30", "  kdd: 30"))
    result = robctl(site, "validate", spec)  # a real process: the installed entry point
    assert result.returncode == 2
    assert f"{spec}:8: controller.kdd: unknown key 'kdd' (did you mean 'kd'?)" in result.stderr


@pytest.mark.parametrize("kind", ["my_pd", "my_controller:MyPD"])
def test_plugin_parameters_are_typed_and_bounded(in_process, tmp_path, kind):
    typo = in_process("validate", write(tmp_path, kind, SPEC.replace("  kd: 30", "  kdd: 30")))
    assert typo.exit_code == 2 and "spec.yaml:8: controller.kdd: unknown key 'kdd' (did you mean 'kd'?)" in typo.stderr
    bad_type = in_process("validate", write(tmp_path, kind, SPEC.replace("kp: 300", "kp: fast")))
    assert bad_type.exit_code == 2 and "spec.yaml:7: controller.kp:" in bad_type.stderr
    bound = in_process("validate", write(tmp_path, kind, SPEC.replace("kp: 300", "kp: -1")))
    assert bound.exit_code == 2 and "controller.kp: Input should be greater than 0" in bound.stderr
    assert in_process("validate", write(tmp_path, kind)).exit_code == 0


def test_plugins_in_a_controllers_list_and_with_set(in_process, tmp_path):
    text = SPEC.split("controller:")[0] + textwrap.dedent("""\
        controllers:
          - {kind: pd, kp: 300, kd: 30, gravity_compensation: true}
          - {kind: my_pd, kp: 300, kd: 30}
        """)
    spec = write(tmp_path, "", text)
    result = in_process("validate", spec, "--set", "controllers[1].kpp=3")
    assert result.exit_code == 2 and "controllers[1].kpp: unknown key 'kpp' (did you mean 'kp'?)" in result.stderr
    assert "(from --set)" in result.stderr
    assert in_process("validate", spec, "--set", "controllers[1].kp=50").exit_code == 0


@pytest.mark.parametrize(
    "kind, says",
    [
        ("no_such_module:MyPD", "cannot import module 'no_such_module'"),
        ("my_controller:Missing", "module 'my_controller' has no attribute 'Missing'"),
        (
            "broken_controllers:NotAController",
            ("'broken_controllers:NotAController' in module 'broken_controllers' is not a robctl.Controller subclass"),
        ),
    ],
)
def test_a_plugin_that_does_not_load_is_exit_2_naming_the_key_and_module(in_process, tmp_path, kind, says):
    spec = write(tmp_path, kind)
    result = in_process("validate", spec)
    assert result.exit_code == 2
    assert f"{spec}:6: controller.kind: " in result.stderr and says in result.stderr
    assert "Traceback" not in result.stderr


def test_unregistered_name_is_still_an_unknown_kind(in_process, tmp_path):
    result = in_process("validate", write(tmp_path, "my_pdd"))
    assert result.exit_code == 2 and "controller.kind: unknown kind 'my_pdd'" in result.stderr


@pytest.mark.slow  # a robctl subprocess with Dask workers
def test_two_worker_campaign(site, tmp_path):
    result = robctl(
        site, "run", write(tmp_path, "my_pd"), "--out", tmp_path / "c", "--samples", "4", "--workers", "2", "--json"
    )
    assert result.returncode == 0, result.stderr
    runs = json.loads(result.stdout)["runs"]
    assert len(runs) == 4 and all(r["status"] == "ok" for r in runs)
    assert len({r["metrics"]["rms_error_rad"] for r in runs}) == 4  # four different plants
    assert all(read_run(Path(r["file"])).attrs["controller_kind"] == "my_pd" for r in runs)


@contextlib.contextmanager
def dask_cluster(tmp_path: Path, env: dict[str, str]):
    """A real ``dask scheduler`` and one real ``dask worker`` process with ``env``; yields the address."""
    file = tmp_path / "scheduler.json"
    module = [sys.executable, "-m"]
    procs = [
        subprocess.Popen(
            [
                *module,
                "distributed.cli.dask_scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(file),
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        procs.append(
            subprocess.Popen(
                [
                    *module,
                    "distributed.cli.dask_worker",
                    "--scheduler-file",
                    str(file),
                    "--nthreads",
                    "1",
                    "--no-nanny",
                    "--no-dashboard",
                ],
                env=env,
                cwd=tmp_path,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        yield json.loads(file.read_text())["address"]
    finally:
        for proc in reversed(procs):
            proc.terminate()
            proc.wait(timeout=30)


@pytest.mark.slow  # a robctl subprocess with Dask workers
@pytest.mark.parametrize("worker_has_plugin", [True, False])
def test_external_scheduler(site, tmp_path, worker_has_plugin):
    """Workers of an existing scheduler run the plugin, or say that they cannot import it."""
    env = env_with(EXAMPLE / "src", site) if worker_has_plugin else env_with(site)
    with dask_cluster(tmp_path, env) as address:
        result = robctl(
            site,
            "run",
            write(tmp_path, "my_pd"),
            "--out",
            tmp_path / "c",
            "--samples",
            "2",
            "--scheduler",
            address,
            "--json",
        )
    runs = json.loads(result.stdout)["runs"]
    assert len(runs) == 2
    if worker_has_plugin:
        assert result.returncode == 0, result.stderr
        assert all(r["status"] == "ok" for r in runs)
    else:
        assert result.returncode == 1, result.stderr
        assert all(
            r["status"] == "error"
            and "cannot import module 'my_controller'" in r["error"]
            and "Dask worker" in r["error"]
            for r in runs
        )


@pytest.mark.slow  # the whole contract battery
def test_check_controller_passes_on_the_example(in_process):
    result = in_process("check-controller", "my_controller:MyPD", "--json")
    assert result.exit_code == 0, result.stderr
    checks = json.loads(result.stdout)["checks"]
    assert {c["name"] for c in checks} >= {
        "params",
        "step_before_reset",
        "outputs",
        "reset_reproduces",
        "no_allocation_growth",
        "no_true_plant",
    }
    assert all(c["passed"] for c in checks), checks
    on_ur5 = in_process("check-controller", "my_pd", "--robot", "ur5")
    assert on_ur5.exit_code == 0, on_ur5.stdout
    assert "pass" in on_ur5.stdout and "FAIL" not in on_ur5.stdout


@pytest.mark.slow  # the whole contract battery
@pytest.mark.parametrize(
    "target, failing",
    [
        ("broken_controllers:Leaky", {"no_allocation_growth"}),
        ("broken_controllers:NaNs", {"outputs", "reset_reproduces"}),
        ("broken_controllers:Temporaries", {"no_per_step_allocation"}),
    ],
)
def test_check_controller_fails_naming_the_check(in_process, target, failing):
    result = in_process("check-controller", target, "--json")
    assert result.exit_code == 1, result.stderr
    checks = {c["name"]: c for c in json.loads(result.stdout)["checks"]}
    assert {name for name, c in checks.items() if not c["passed"]} == failing
    table = in_process("check-controller", target)
    for name in failing:
        assert any(name in line and "FAIL" in line for line in table.stdout.splitlines()), table.stdout


@pytest.mark.slow  # robctl subprocesses
def test_check_controller_of_a_module_that_does_not_import_is_exit_2(site):
    result = robctl(site, "check-controller", "my_controller:MyPD", plugin=False)
    assert result.returncode == 2 and "TARGET: cannot import module 'my_controller'" in result.stderr


def test_a_plugin_drives_the_identification_section(in_process, tmp_path):
    spec = yaml.safe_load(SPEC.replace("KIND", "my_pd"))
    spec["identification"] = {
        "excitation": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 2, "amplitude": [0.3, 0.3], "seed": 1},
        "controller": {"kind": "my_pd", "kp": 300, "kdd": 30},
    }
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    result = in_process("validate", path)
    assert result.exit_code == 2
    assert "identification.controller.kdd: unknown key 'kdd' (did you mean 'kd'?)" in result.stderr
    spec["identification"]["controller"] = {"kind": "my_pd", "kp": 300, "kd": 30}
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    assert in_process("validate", path).exit_code == 0


@pytest.mark.parametrize(
    "kind, is_module",
    [
        ("my_controller:MyPD", True),
        ("pkg.mod:Outer.Inner", True),
        ("a:b:", True),  # the first ':' splits
        (":MyPD", False),
        ("my_controller:", False),
        ("my_pd", False),
        (":", False),
    ],
)
def test_which_kinds_name_a_module_and_class(kind, is_module):
    from robctl.controllers.plugins import is_module_kind

    assert is_module_kind(kind) is is_module


def test_spec_data_without_yaml_marks_reports_a_plugin_that_does_not_load():
    """`spec_from_data(data, None, …)` (the Python API, campaign workers): no line, still one clear error."""
    from robctl.errors import SpecError
    from robctl.spec import spec_from_data
    from tests.helpers import small_spec

    with pytest.raises(SpecError) as caught:
        spec_from_data(small_spec(controller={"kind": "no_such_module:MyPD"}), None, "spec.yaml", None)
    assert caught.value.line is None and "cannot import module 'no_such_module'" in caught.value.message


def test_a_controllers_key_that_is_not_a_list_is_a_spec_error(in_process, tmp_path):
    spec = write(tmp_path, "", SPEC.split("controller:")[0] + "controllers: 5\n")
    result = in_process("validate", spec)
    assert result.exit_code == 2 and "controllers:" in result.stderr and "Traceback" not in result.stderr


def test_the_list_of_controllers_names_each_plugin_and_why_one_does_not_load(in_process, tmp_path, monkeypatch):
    """`robctl list controllers` in this process: a plugin's description and target, or its load error."""
    from robctl.controllers import REGISTRY, available_controllers

    info = tmp_path / "broken_plugin-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken_plugin\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[robctl.controllers]\nno_such_plugin = no_such_module:Missing\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    import my_controller

    found = available_controllers()
    assert found["my_pd"] == f"{my_controller.MyPD.tags.description} (plugin my_controller:MyPD)"
    said = found["no_such_plugin"]
    assert said.startswith(
        "(plugin no_such_module:Missing: cannot import module 'no_such_module' of controller "
        "'no_such_plugin' (ModuleNotFoundError"
    ) and said.endswith(")")
    assert {kind: found[kind] for kind in REGISTRY} == {kind: cls.tags.description for kind, cls in REGISTRY.items()}
