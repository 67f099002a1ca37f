"""The command line: run/show/validate/list, --set, --json, exit codes, broken specs."""

from __future__ import annotations

import io
import json
from pathlib import Path

import h5py
import pytest
import yaml

from tests.helpers import ROOT, small_spec


def test_run_writes_layout_and_show_repeats_summary(cli, write_spec, tmp_path):
    out = tmp_path / "runs"
    result = cli("run", write_spec(small_spec()), "--out", out, "--json")
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    [run] = report["runs"]
    path = Path(run["file"])
    assert path.parent == out and path.name.startswith("small-") and path.suffix == ".h5"
    with h5py.File(path) as f:
        for key in (
            "robctl_version",
            "spec_yaml",
            "spec_sha256",
            "seed",
            "created",
            "complete",
            "status",
            "wall_time_s",
        ):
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
    result = cli(
        "run",
        spec,
        "--out",
        tmp_path,
        "--json",
        "--set",
        "controller.kp=[100, 200]",
        "--set",
        "seed=11",
        "--set",
        "controller.label=soft",
    )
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
    spec = small_spec(
        controller={"kind": "pd", "kp": 0.0, "kd": 0.0},
        trajectory={"kind": "constant", "position": [1.2, 0.0], "duration": 2.0},
        simulation={"velocity_limit": 2.0},
    )
    result = cli("run", write_spec(spec), "--out", tmp_path)
    assert result.exit_code == 1
    assert "diverged" in result.stdout + result.stderr


def test_validate_and_list(cli):
    result = cli("validate", ROOT / "experiments" / "quickstart.yaml")
    assert result.exit_code == 0 and "ok" in result.stderr
    for what, expected in (("controllers", "computed_torque"), ("robots", "planar2"), ("trajectories", "sinusoid")):
        listed = cli("list", what)
        assert listed.exit_code == 0 and expected in listed.stdout
    assert cli("list", "nonsense").exit_code == 2


def test_validate_json_says_what_was_read_or_every_error(cli, write_spec):
    ok = cli("validate", ROOT / "experiments" / "puma560_computed_torque.yaml", "--json")
    data = json.loads(ok.stdout)
    assert ok.exit_code == 0 and data["valid"] and data["errors"] == []
    assert data["robot"]["joints"] == ["joint1", "joint2", "joint3"] and data["robot"]["parameters"] > 0
    assert data["samples"] > 0 and data["controllers"] and "joint3" in data["warnings"][0]
    schema = cli("validate", write_spec(yaml.safe_load(HEAD + BROKEN["unknown key"][0])), "--json")
    assert schema.exit_code == 2 and "Traceback" not in schema.stdout + schema.stderr
    bad = json.loads(schema.stdout)
    assert not bad["valid"] and any("controller.kpp" in e for e in bad["errors"])
    stages = small_spec(uncertainty={"scale": -1.0}, trajectory={"kind": "sinusoid", "amplitude": 0.1, "omega": 1.0})
    late = cli("validate", write_spec(stages), "--json")
    errors = json.loads(late.stdout)["errors"]
    assert late.exit_code == 2 and len(errors) >= 2, errors  # every independent stage's errors at once


def test_validate_warns_of_a_test_space_past_the_urdf_limits(cli):
    spec = ROOT / "experiments" / "giusti_active_identification.yaml"
    inside = cli("validate", spec, "--json")
    assert inside.exit_code == 0 and json.loads(inside.stdout)["warnings"] == []
    past = cli("validate", spec, "--set", "identification.select.space.bounds.omega=[0.5,5.0]", "--json")
    warnings = json.loads(past.stdout)["warnings"]
    assert past.exit_code == 0 and warnings, past.stdout
    assert all(w.startswith("identification.select.space at amplitude = 1, omega = 5:") for w in warnings)
    assert "velocity" in warnings[0] and "3.2 rad/s" in warnings[-1]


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
    "empty trajectory": (
        "name: b\nrobot: planar2\ntrajectory:\n  kind: quintic\n  times: []\n  points: []\ncontroller: {kind: pd}\n",
        "trajectory",
        None,
    ),
    "missing robot file": (
        "name: b\nrobot: nowhere/arm.urdf\ntrajectory: {kind: constant, position: 0, duration: 1}\n"
        "controller: {kind: pd}\n",
        "robot",
        2,
    ),
    "unknown robot": (
        "name: b\nrobot: planarr2\ntrajectory: {kind: constant, position: 0, duration: 1}\ncontroller: {kind: pd}\n",
        "robot",
        2,
    ),
    "bad URDF": (
        "name: b\nrobot: bad.urdf\ntrajectory: {kind: constant, position: 0, duration: 1}\ncontroller: {kind: pd}\n",
        "bad.urdf",
        None,
    ),
    "missing key": (
        "name: b\ntrajectory: {kind: constant, position: 0, duration: 1}\ncontroller: {kind: pd}\n",
        "robot",
        None,
    ),
    "YAML syntax": ("name: b\nrobot: [planar2\ntrajectory: {}\n", "spec.yaml:", None),
    "duplicate key": ("name: b\nname: c\nrobot: planar2\n", "duplicate", 2),
    "not a mapping": ("- just\n- a list\n", "mapping", None),
    "two controller keys": (
        "name: b\nrobot: planar2\ntrajectory: {kind: constant, position: 0, duration: 1}\n"
        "controller: {kind: pd}\ncontrollers: [{kind: pd}]\n",
        "exactly one",
        None,
    ),
    "bad payload link": (
        "name: b\nrobot: planar2\nuncertainty:\n  payload: {link: toool, mass: [0, 1]}\n"
        "trajectory: {kind: constant, position: 0, duration: 1}\ncontroller: {kind: pd}\n",
        "uncertainty.payload.link",
        4,
    ),
    "plant vertex length": (
        "name: b\nrobot: planar2\nuncertainty:\n  payload: {link: tool, mass: [0, 1]}\n"
        "plant: {vertex: [1, -1]}\n"
        "trajectory: {kind: constant, position: 0, duration: 1}\ncontroller: {kind: pd}\n",
        "plant",
        5,
    ),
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


# -- terminal tables never cut a number -------------------------------------------------------------------------

TIMING = ("step_time_median_us", "step_time_p99_us", "realtime_factor")


def _narrow(*args, columns=80):
    from typer.testing import CliRunner

    from robctl.cli import app

    return CliRunner().invoke(
        app, [str(a) for a in args], env={"COLUMNS": str(columns)}, terminal_width=columns, catch_exceptions=False
    )


def _tokens(text):
    return {t.strip("*") for line in text.splitlines() for t in line.split()}


def _assert_whole(summary, text, names, skip=()):
    """Every number of the summary appears whole (as `format_value` prints it), every run name too."""
    from robctl.metrics import format_value

    tokens = _tokens(text)
    for key, value in summary.items():
        if isinstance(value, bool) or value is None or isinstance(value, str) or key in skip:
            continue
        for v in value if isinstance(value, list) else [value]:
            if isinstance(v, (int, float)) and not isinstance(v, bool):
                assert format_value(v) in tokens, (key, v, text)
    for name in names:
        assert name in tokens, (name, text)
    assert "…" not in text and max(len(line.rstrip()) for line in text.splitlines()) <= 80


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_no_number_is_cut_at_80_columns_in_run_compare_and_show(write_spec, tmp_path):
    spec = small_spec(
        controllers=[
            {"kind": "computed_torque", "label": "computed_torque_long_label"},
            {"kind": "pd", "kp": 400, "kd": 40, "label": "proportional_derivative"},
            {"kind": "r_alpha", "label": "r_alpha_tracker_of_seed_002"},
        ]
    )
    del spec["controller"]
    spec["trajectory"]["duration"] = 0.1
    path = write_spec(spec)
    runs = json.loads(_narrow("run", path, "--out", tmp_path / "json", "--json").stdout)["runs"]
    names = [r["controller"] for r in runs]
    text = _narrow("run", path, "--out", tmp_path / "text").stdout
    for r in json.loads(_narrow("run", path, "--out", tmp_path / "again", "--json").stdout)["runs"]:
        _assert_whole(r["summary"], text, names, skip=TIMING)  # same numbers (same seed and plant) but timing
    files = [r["file"] for r in runs]
    compared = _narrow("compare", *files)
    data = json.loads(_narrow("compare", *files, "--json").stdout)
    for key, row in data["metrics"].items():
        _assert_whole(
            {f"{key}{i}": row["values"][i] for i in range(len(files))}
            if not isinstance(row["values"][0], list)
            else {f"{key}{i}": v for i, v in enumerate(row["values"])},
            compared.stdout,
            names,
        )
    assert "columns 1–" in compared.stdout or all(n in compared.stdout for n in names)
    shown = _narrow("show", *files)
    assert shown.exit_code == 0, shown.stderr
    for r in runs:
        _assert_whole(r["summary"], shown.stdout, names)
    one = json.loads(_narrow("show", files[0], "--json").stdout)
    assert one["summary"] == runs[0]["summary"] and "reason" in one
    several = json.loads(_narrow("show", *files, "--json").stdout)
    assert [r["file"] for r in several["runs"]] == files


def test_a_long_reason_wraps_and_leaves_the_labels_whole_at_80_columns():
    """A diverged run's reason is free text: it wraps in its column instead of squeezing the metric labels away."""
    from rich.console import Console

    from robctl.cli.render import summary_table

    joints = ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint"]
    reason = "lost tracking (‖e‖ = 3.2 rad > simulation.max_error = 3.14159 rad)"
    summary = {"status": "diverged", "rms_error_rad": 1.733, "rms_error_per_joint_rad": [3.7e-4, 0.0012, 0.0049, 1.7]}
    out = io.StringIO()
    Console(file=out, width=80, color_system=None).print(
        summary_table([summary], ["pd"], joint_names=joints, reasons=[reason], width=80)
    )
    text = out.getvalue()
    assert max(len(line.rstrip()) for line in text.splitlines()) <= 80
    for label in ["status", "reason", "RMS ‖e‖", *joints]:
        assert f" {label} " in text or f" {label}\n" in text, (label, text)
    assert _tokens(reason) <= _tokens(text)  # every word of the reason, none cut
    for value in ("3.700e-04", "0.0012", "0.0049", "1.7", "1.733"):
        assert value in _tokens(text), (value, text)


def test_per_joint_values_are_labelled_sub_rows_and_wide_tables_are_paged():
    from rich.console import Console

    from robctl.cli.render import summary_table

    summaries = [
        {"status": "ok", "rms_error_rad": 0.01 * (k + 1), "max_torque_Nm": [100.0 + k, 2e-5, 3.5]} for k in range(6)
    ]
    names = [f"controller_number_{k}" for k in range(6)]
    out = io.StringIO()
    Console(file=out, width=80, color_system=None).print(
        summary_table(summaries, names, joint_names=["shoulder_pan_joint", "elbow", "wrist"], width=80)
    )
    text = out.getvalue()
    assert "(columns 1–" in text and "of 6)" in text
    assert all(name in text for name in names) and max(len(line) for line in text.splitlines()) <= 80
    for joint, values in (("shoulder_pan_joint", [f"{100.0 + k:.4g}" for k in range(6)]), ("elbow", ["2.000e-05"] * 6)):
        rows = [line for line in text.splitlines() if line.strip().startswith(joint)]
        assert rows and sorted(v for row in rows for v in row.split()[1:]) == sorted(values)


def test_best_skips_runs_that_diverged_or_did_not_track_and_ties_are_all_marked():
    from robctl.comparison import build_comparison

    summaries = [
        {"status": "ok", "rms_error_rad": 0.02, "max_torque_Nm": 50.0, "chattering_Nm_per_s": 5.0},
        {"status": "ok", "rms_error_rad": 1.28, "max_torque_Nm": 10.0, "chattering_Nm_per_s": 1.0},
        {"status": "diverged", "rms_error_rad": 0.01, "max_torque_Nm": 1.0, "chattering_Nm_per_s": 0.1},
        {"status": "ok", "rms_error_rad": 0.03, "max_torque_Nm": 50.0, "chattering_Nm_per_s": 9.0},
        {"status": "ok", "rms_error_rad": 0.04, "max_torque_Nm": 60.0, "chattering_Nm_per_s": 9.0},
    ]
    comparison = build_comparison(summaries, ["ia_pb", "pd", "pd_diverged", "ia_id", "asm"])
    rows = {r.name: r for r in comparison.rows}
    assert rows["rms_error_rad"].best == 0  # the diverged run's 0.01 does not count
    assert rows["chattering_Nm_per_s"].best == 0  # pd (1.28 rad: did not track) is never best
    assert rows["max_torque_Nm"].best_all == [0, 3]  # a tie: both marked
    data = comparison.to_dict()
    assert data["metrics"]["max_torque_Nm"]["best_all"] == ["ia_pb", "ia_id"] and "did not" in data["best_rule"]


def test_list_metrics_and_json_lists(cli):
    from robctl.metrics import METRICS, compared_names

    table = _narrow("list", "metrics")
    assert table.exit_code == 0
    for key in compared_names():
        assert key in table.stdout
    data = json.loads(cli("list", "metrics", "--json").stdout)["metrics"]
    rows = {m["key"]: m for m in data}
    assert rows["rms_error_rad"] == {
        "key": "rms_error_rad",
        "label": METRICS["rms_error_rad"].label,
        "unit": "rad",
        "better": "lower",
        "compared": True,
        "campaign": "plot",
    }
    assert rows["bound_soundness"]["better"] == "higher" and "status" not in rows
    robots = json.loads(cli("list", "robots", "--json").stdout)["robots"]
    assert {"planar2", "ur5"} <= {r["name"] for r in robots}


def test_metric_error_lists_every_name(cli, write_spec):
    from robctl.comparison import check_metric_names
    from robctl.errors import SpecError
    from robctl.metrics import compared_names

    with pytest.raises(SpecError) as err:
        check_metric_names(["qqqqqqqq"])
    assert all(name in str(err.value) for name in compared_names()) and "..." not in str(err.value)


def test_run_labels_per_joint_rows_with_the_robots_joint_names(cli, write_spec, tmp_path):
    """The per-joint sub-rows of `robctl run`'s table carry the URDF's joint names (as `show` does)."""
    result = cli("run", write_spec(small_spec()), "--out", tmp_path / "runs")
    assert result.exit_code == 0, result.stderr
    rows = [line.split() for line in result.stdout.splitlines() if line.startswith("   ") and line.strip()]
    assert ["joint1", "joint2"] == [r[0] for r in rows][:2], result.stdout
