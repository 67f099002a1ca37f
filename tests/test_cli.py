"""The command line: run/show/validate/list, --set, --json, exit codes, broken specs."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import pytest
import yaml
from conftest import ROOT, small_spec


def test_run_writes_layout_and_show_repeats_summary(cli, write_spec, tmp_path):
    out = tmp_path / "runs"
    result = cli("run", write_spec(small_spec()), "--out", out, "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    [run] = report["runs"]
    path = Path(run["file"])
    assert path.parent == out and path.name.startswith("small-") and path.suffix == ".h5"
    with h5py.File(path) as f:
        for key in ("robctl_version", "spec_yaml", "spec_sha256", "seed", "created", "complete",
                    "status", "wall_time_s"):
            assert key in f.attrs, key
        assert f.attrs["complete"] and f.attrs["status"] == "ok"
        n = f["time"].shape[0]
        assert n == 500
        for name in ("q", "dq", "q_des", "dq_des", "ddq_des", "tau", "q_meas", "dq_meas", "tau_meas"):
            assert f[name].shape == (n, 2) and "units" in f[name].attrs, name
        assert f["controller/step_time_s"].shape == (n,)
        assert f["plant"].attrs["theta"].shape == (26,)
        assert "gravity" in f["plant"].attrs and "theta" in f["nominal"].attrs
        for key in ("theta_center", "generators", "disturbance_center", "disturbance_radius"):
            assert key in f["uncertainty"].attrs
        assert f["q"].compression == "gzip"
        assert yaml.safe_load(f.attrs["spec_yaml"])["name"] == "small"
    shown = cli("show", path, "--json")
    assert shown.exit_code == 0
    assert json.loads(shown.stdout)["summary"] == run["summary"]
    table = cli("show", path)
    assert "RMS ‖e‖" in table.stdout and "computed_torque" in table.stdout


def test_run_never_overwrites(cli, write_spec, tmp_path):
    spec = write_spec(small_spec(trajectory={"kind": "constant", "position": 0.1, "duration": 0.05}))
    files = set()
    for _ in range(3):
        result = cli("run", spec, "--out", tmp_path, "--json")
        files.add(json.loads(result.stdout)["runs"][0]["file"])
    assert len(files) == 3 and all(Path(f).exists() for f in files)


def test_set_overrides_values_parsed_as_yaml(cli, write_spec, tmp_path):
    spec = write_spec(small_spec())
    result = cli("run", spec, "--out", tmp_path, "--json", "--set", "controller.kp=[100, 200]",
                 "--set", "seed=11", "--set", "controller.label=soft")
    assert result.exit_code == 0, result.stderr
    run = json.loads(result.stdout)["runs"][0]
    assert run["controller"] == "soft"
    with h5py.File(run["file"]) as f:
        resolved = yaml.safe_load(f.attrs["spec_yaml"])
        assert f.attrs["seed"] == 11
    assert resolved["controller"]["kp"] == [100, 200]
    stiff = json.loads(cli("run", spec, "--out", tmp_path, "--json").stdout)["runs"][0]
    assert stiff["summary"]["rms_error_rad"] < run["summary"]["rms_error_rad"]


def test_diverged_run_exits_1(cli, write_spec, tmp_path):
    spec = small_spec(controller={"kind": "pd", "kp": 0.0, "kd": 0.0},
                      trajectory={"kind": "constant", "position": [1.2, 0.0], "duration": 2.0},
                      simulation={"velocity_limit": 2.0})
    result = cli("run", write_spec(spec), "--out", tmp_path)
    assert result.exit_code == 1
    assert "diverged" in result.stdout + result.stderr


def test_validate_and_list(cli):
    result = cli("validate", ROOT / "experiments" / "quickstart.yaml")
    assert result.exit_code == 0 and "ok" in result.stderr
    for what, expected in (("controllers", "computed_torque"), ("robots", "planar2"),
                           ("trajectories", "sinusoid")):
        listed = cli("list", what)
        assert listed.exit_code == 0 and expected in listed.stdout
    assert cli("list", "nonsense").exit_code == 2


def test_spec_copied_elsewhere_still_finds_robot(cli, tmp_path):
    copy = tmp_path / "elsewhere" / "quick.yaml"
    copy.parent.mkdir()
    copy.write_text((ROOT / "experiments" / "quickstart.yaml").read_text())
    assert cli("validate", copy).exit_code == 0


BROKEN = {
    "unknown key": ("controller:\n  kind: computed_torque\n  kpp: 3\n", 3, "controller.kpp", "did you mean 'kp'"),
    "wrong type": ("controller:\n  kind: computed_torque\n  kp: fast\n", 3, "controller.kp", ""),
    "negative gain": ("controller:\n  kind: computed_torque\n  kp: -4\n", 3, "controller.kp", "positive"),
    "NaN": ("controller:\n  kind: computed_torque\n  kd: .nan\n", 3, "controller.kd", ""),
    "unknown controller": ("controller:\n  kind: computd_torque\n", 2, "controller", "computed_torque"),
    "per-joint length": ("controller:\n  kind: pd\n  kp: [1, 2, 3]\n", 3, "controller.kp", "2 values"),
}
HEAD = "name: broken\nrobot: planar2\ntrajectory:\n  kind: sinusoid\n  amplitude: 0.1\n  omega: 1\n  duration: 1\n"


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_broken_controller_sections(case, cli, write_spec):
    body, line_offset, key, hint = BROKEN[case]
    result = cli("run", write_spec(HEAD + body))
    _assert_clean_error(result, key, 7 + line_offset, hint)


OTHER_BROKEN = {
    "empty trajectory": ("name: b\nrobot: planar2\ntrajectory:\n  kind: quintic\n  times: []\n  points: []\n"
                         "controller: {kind: pd}\n", "trajectory", None),
    "missing robot file": ("name: b\nrobot: nowhere/arm.urdf\ntrajectory: {kind: constant, position: 0, duration: 1}\n"
                           "controller: {kind: pd}\n", "robot", 2),
    "unknown robot": ("name: b\nrobot: planarr2\ntrajectory: {kind: constant, position: 0, duration: 1}\n"
                      "controller: {kind: pd}\n", "robot", 2),
    "bad URDF": ("name: b\nrobot: bad.urdf\ntrajectory: {kind: constant, position: 0, duration: 1}\n"
                 "controller: {kind: pd}\n", "bad.urdf", None),
    "missing key": ("name: b\ntrajectory: {kind: constant, position: 0, duration: 1}\ncontroller: {kind: pd}\n",
                    "robot", None),
    "YAML syntax": ("name: b\nrobot: [planar2\ntrajectory: {}\n", "spec.yaml:", None),
    "duplicate key": ("name: b\nname: c\nrobot: planar2\n", "duplicate", 2),
    "not a mapping": ("- just\n- a list\n", "mapping", None),
    "two controller keys": ("name: b\nrobot: planar2\ntrajectory: {kind: constant, position: 0, duration: 1}\n"
                            "controller: {kind: pd}\ncontrollers: [{kind: pd}]\n", "exactly one", None),
    "bad payload link": ("name: b\nrobot: planar2\nuncertainty:\n  payload: {link: toool, mass: [0, 1]}\n"
                         "trajectory: {kind: constant, position: 0, duration: 1}\ncontroller: {kind: pd}\n",
                         "uncertainty.payload.link", 4),
    "plant vertex length": ("name: b\nrobot: planar2\nuncertainty:\n  payload: {link: tool, mass: [0, 1]}\n"
                            "plant: {vertex: [1, -1]}\n"
                            "trajectory: {kind: constant, position: 0, duration: 1}\ncontroller: {kind: pd}\n",
                            "plant", 5),
}


@pytest.mark.parametrize("case", sorted(OTHER_BROKEN))
def test_other_broken_specs(case, cli, write_spec, tmp_path):
    text, key, line = OTHER_BROKEN[case]
    (tmp_path / "bad.urdf").write_text("<robot name='x'><link name='a'>")
    result = cli("run", write_spec(text))
    _assert_clean_error(result, key, line, "")


def test_bad_set_override(cli, write_spec):
    result = cli("run", write_spec(small_spec()), "--set", "controler.kp=3")
    _assert_clean_error(result, "controler", None, "did you mean 'controller'")
    result = cli("run", write_spec(small_spec()), "--set", "seed")
    _assert_clean_error(result, "seed", None, "")


def _assert_clean_error(result, key: str, line: int | None, hint: str) -> None:
    """Exit 2, a short message naming the key (and its line), no traceback."""
    text = result.stderr
    assert result.exit_code == 2, (result.exit_code, text, result.stdout)
    assert "Traceback" not in text and "Traceback" not in result.stdout
    assert key in text, text
    if line is not None:
        assert f"spec.yaml:{line}:" in text, text
    assert hint in text, text
    assert len(text.splitlines()) <= 20
