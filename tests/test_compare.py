"""robctl compare: run files side by side, --json with the same numbers, fair-comparison checks, spec mode."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from robctl.cli.render import format_value
from robctl.comparison import best_index, build_comparison, check_comparable, scalar_score
from robctl.runlog import read_run
from tests.helpers import small_spec

TWO_CONTROLLERS = [
    {"kind": "pd", "kp": 400, "kd": 40, "gravity_compensation": True},
    {"kind": "computed_torque", "kp": 400, "kd": 40},
]


def _spec(**overrides) -> dict:
    spec = small_spec(
        controller=None, controllers=TWO_CONTROLLERS, sensors={"dt": 0.001, "position_noise": 1e-4}, **overrides
    )
    del spec["controller"]
    spec["trajectory"]["duration"] = 0.3
    return spec


@pytest.fixture
def two_runs(cli, write_spec, tmp_path):
    """Two run files (pd, computed torque) on the same plant."""
    result = cli("run", write_spec(_spec()), "--out", tmp_path / "runs", "--json")
    assert result.exit_code == 0, result.stderr
    return [run["file"] for run in json.loads(result.stdout)["runs"]]


def test_table_and_json_give_the_same_numbers(cli, two_runs):
    table = cli("compare", *two_runs)
    assert table.exit_code == 0, table.stderr
    assert "pd" in table.stdout and "computed_torque" in table.stdout and "rad" in table.stdout
    report = json.loads(cli("compare", *two_runs, "--json").stdout)
    assert [r["name"] for r in report["runs"]] == ["pd", "computed_torque"]
    summaries = [read_run(f).summary for f in two_runs]
    rms = report["metrics"]["rms_error_rad"]
    assert rms["unit"] == "rad"
    assert rms["values"] == pytest.approx([s["rms_error_rad"] for s in summaries], rel=0, abs=0)
    for name, metric in report["metrics"].items():
        for value, summary in zip(metric["values"], summaries):
            expected = summary[name]
            if value is None:
                assert math.isnan(float(np.asarray(expected, dtype=float).ravel()[0])), name
            else:
                np.testing.assert_array_equal(np.asarray(value, dtype=float), np.asarray(expected, dtype=float))
                if np.ndim(value) == 0:  # (a per-joint list may wrap in an 80-column table)
                    assert format_value(value) in table.stdout, (name, format_value(value))
    # computed torque (model-based) beats PD on this plant, and the table says so
    assert rms["best"] == "computed_torque"
    assert f"{format_value(rms['values'][1])}*" in table.stdout


def test_different_plants_are_refused_unless_allowed(cli, write_spec, tmp_path, two_runs):
    other = cli("run", write_spec(_spec(plant="lower"), "lower.yaml"), "--out", tmp_path / "other", "--json")
    lower = json.loads(other.stdout)["runs"][0]["file"]
    refused = cli("compare", two_runs[0], lower)
    assert refused.exit_code == 2
    assert "different plants" in refused.stderr and "--allow-different" in refused.stderr
    assert refused.stdout == ""
    allowed = cli("compare", two_runs[0], lower, "--allow-different", "--json")
    assert allowed.exit_code == 0
    assert any("different plants" in w for w in json.loads(allowed.stdout)["warnings"])


def test_different_trajectories_are_refused(cli, write_spec, tmp_path, two_runs):
    spec = _spec()
    spec["trajectory"]["amplitude"] = [0.3, 0.3]
    other = cli("run", write_spec(spec, "traj.yaml"), "--out", tmp_path / "other", "--json")
    refused = cli("compare", two_runs[1], json.loads(other.stdout)["runs"][0]["file"])
    assert refused.exit_code == 2 and "different trajectories" in refused.stderr


def test_spec_mode_runs_controllers_on_the_identical_plant(cli, write_spec, tmp_path):
    spec = small_spec(sensors={"dt": 0.001, "position_noise": 1e-3})
    spec["trajectory"]["duration"] = 0.3
    out = tmp_path / "cmp"
    result = cli(
        "compare",
        write_spec(spec),
        "--controller",
        "pd",
        "--controller",
        "computed_torque",
        "--out",
        out,
        "--metric",
        "rms_error_rad",
        "--metric",
        "max_error_rad",
        "--json",
    )
    assert result.exit_code == 0, result.stderr
    report = json.loads(result.stdout)
    assert list(report["metrics"]) == ["rms_error_rad", "max_error_rad"]
    runs = [read_run(r["file"], series=["q_meas", "q"]) for r in report["runs"]]
    assert [r.attrs["controller"] for r in runs] == ["pd", "computed_torque"]
    assert runs[0].attrs["plant_sha256"] == runs[1].attrs["plant_sha256"]
    # the same noise realisation: measurement minus truth is identical sample by sample
    noise = [r.series["q_meas"] - r.series["q"] for r in runs]
    np.testing.assert_allclose(noise[0], noise[1], rtol=0, atol=1e-15)
    assert np.std(noise[0]) > 1e-4


def test_bad_requests_exit_2(cli, two_runs, write_spec):
    unknown = cli("compare", *two_runs, "--metric", "rms_eror_rad")
    assert unknown.exit_code == 2 and "did you mean 'rms_error_rad'" in unknown.stderr
    assert cli("compare", two_runs[0]).exit_code == 2
    twice = cli("compare", two_runs[0], *two_runs)
    assert twice.exit_code == 2 and "given twice" in twice.stderr and "Traceback" not in twice.stderr
    other_path = Path(two_runs[0]).parent / ".." / Path(two_runs[0]).parent.name / Path(two_runs[0]).name
    assert cli("compare", two_runs[0], other_path).exit_code == 2
    single = cli("compare", write_spec(small_spec()))
    assert single.exit_code == 2 and "one controller" in single.stderr


def test_best_index_direction_ties_and_missing():
    assert best_index([3.0, 1.0, 2.0], lower_is_better=True) == 1
    assert best_index([3.0, 1.0, 2.0], lower_is_better=False) == 0
    assert best_index([2.0, 2.0], lower_is_better=True) is None
    assert best_index([None, 1.0], lower_is_better=True) is None
    assert best_index([float("nan"), 1.0, 0.5], lower_is_better=True) == 2
    assert best_index([[1.0, -5.0], [2.0, 3.0]], lower_is_better=True) == 1  # by the worst joint
    for not_a_number in ("ok", None, True, []):
        assert math.isnan(scalar_score(not_a_number)), not_a_number  # never best
    assert scalar_score(2.5) == 2.5 and scalar_score([-1.5]) == -1.5  # a scalar keeps its sign
    assert scalar_score([-4.0, 3.0]) == 4.0 and scalar_score([[1.0, -2.0], [0.5, 0.0]]) == 2.0  # worst |joint|


def test_build_comparison_orders_and_ranks():
    summaries = [
        {"status": "ok", "realtime_factor": 10.0, "rms_error_rad": 0.2, "extra": 1.0},
        {"status": "ok", "realtime_factor": 20.0, "rms_error_rad": 0.1, "extra": 0.5},
    ]
    comparison = build_comparison(summaries, ["a", "b"])
    names = [r.name for r in comparison.rows]
    assert names == ["rms_error_rad", "realtime_factor", "extra"]
    best = {r.name: r.best for r in comparison.rows}
    assert best == {"rms_error_rad": 1, "realtime_factor": 1, "extra": None}  # unknown metric: no direction


def test_check_comparable_names_the_difference():
    class Run:
        def __init__(self, name, plant, ref):
            self.path, self.attrs = Path(name), {"plant_sha256": plant, "reference_sha256": ref}

    assert check_comparable([Run("a.h5", "p", "r"), Run("b.h5", "p", "r")]) == []
    [problem] = check_comparable([Run("a.h5", "p", "r"), Run("b.h5", "q", "r")])
    assert "plants" in problem and "a.h5" in problem and "b.h5" in problem


def test_runs_of_one_controller_are_labelled_by_their_differing_settings(cli, write_spec, tmp_path):
    """Two runs of ia_pb with different k_r, and of computed torque on different payloads: the columns say
    ``k_r=…`` and ``payload…mass=… kg``, not file stems; refusing plants that differ names the setting."""
    import json as _json

    from robctl.comparison import column_names
    from robctl.runlog import read_run
    from tests.helpers import small_spec

    files = []
    for k_r in (5, 15):
        spec = small_spec(name=f"kr{k_r}", controller={"kind": "ia_pb", "k_r": k_r})
        spec["trajectory"]["duration"] = 0.05
        files += [
            r["file"]
            for r in _json.loads(
                cli("run", write_spec(spec, f"kr{k_r}.yaml"), "--out", tmp_path / "r", "--json").stdout
            )["runs"]
        ]
    assert column_names([read_run(f) for f in files]) == ["ia_pb (k_r=5)", "ia_pb (k_r=15)"]
    from robctl.comparison import spec_differences

    differ = spec_differences([read_run(f) for f in files])
    assert "controller.k_r" in differ and "seed" not in differ  # a parameter never stands for a spec key
    masses = []
    for mass in (2.0, 4.0):
        spec = small_spec(
            name="payload", plant="center", uncertainty={"payload": {"link": "tool", "mass": [0.0, mass]}}
        )
        spec["trajectory"]["duration"] = 0.05
        masses += [
            r["file"]
            for r in _json.loads(
                cli("run", write_spec(spec, f"m{mass}.yaml"), "--out", tmp_path / "m", "--json").stdout
            )["runs"]
        ]
    names = column_names([read_run(f) for f in masses])
    assert names == ["computed_torque (payload.mass=[0, 2] kg)", "computed_torque (payload.mass=[0, 4] kg)"]
    refused = cli("compare", *masses)
    assert refused.exit_code == 2 and "uncertainty.payload.mass" in refused.stderr
