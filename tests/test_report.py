"""robctl report and compare --report: one self-contained HTML page, and compare's checks before running."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from robctl.runlog import read_run
from tests.helpers import ROOT, Page, check_self_contained, small_spec

PUMA = ROOT / "experiments" / "mahmoud_hc_puma560.yaml"
PUMA_NAMES = ["HC", "RNC_delta0.01", "RNC_delta0.1", "CT"]


@pytest.fixture(scope="module")
def puma_runs(tmp_path_factory):
    from typer.testing import CliRunner

    from robctl.cli import app

    out = tmp_path_factory.mktemp("puma")
    result = CliRunner().invoke(
        app, ["run", str(PUMA), "--set", "simulation.duration=0.1", "--out", str(out), "--json"], catch_exceptions=False
    )
    assert result.exit_code == 0, result.stderr
    return [Path(r["file"]) for r in json.loads(result.stdout)["runs"]]


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_report_of_the_puma560_runs(cli, puma_runs, tmp_path):
    out = tmp_path / "page" / "report.html"
    out.parent.mkdir()
    result = cli("report", *puma_runs, "--out", out)
    assert result.exit_code == 0, result.stderr
    text = out.read_text()
    page = Page(text)
    check_self_contained(text, page, out)
    metrics = page.table_with("metric", "unit", *PUMA_NAMES)
    rows = {cells[0][0]: cells for cells in metrics[1:]}
    assert rows["RMS ‖e‖"][1] == ("rad", "unit") and rows["max |e_i| per joint"][1][0] == "rad"
    summaries = [read_run(p).summary for p in puma_runs]
    best = [i for i, (_, cls) in enumerate(rows["max ‖e‖"][2:]) if "best" in cls]
    assert best == [min(range(4), key=lambda i: summaries[i]["max_error_rad"])]
    for cells in metrics[1:]:  # values only: no unit inside a value cell
        for value, _ in cells[2:]:
            assert not re.search(r"\d\s*(rad|N·m|s)$", value), (cells[0], value)
    assert not any(cells[0][0].startswith("const.") for cells in metrics)
    constants = page.table_with("controller", "constant", "unit", "value")
    assert ("c1", "") in [c[1] for c in constants[1:]] and ("HC", "") in [c[0] for c in constants[1:]]
    checks = page.table_with("controller", "check", "expected", "observed", "verdict")
    assert any("state box" in cells[1][0] for cells in checks[1:])
    assert any("name: mahmoud_hc_puma560" in d for d in page.details)  # the resolved spec, collapsible
    for word in ("puma560", "nominal: 0.8", "uncertainty:", "plant: urdf"):
        assert word in text, word
    again = cli("report", *puma_runs, "--out", out)
    assert again.exit_code == 2 and "--force" in again.stderr
    assert cli("report", *puma_runs, "--out", out, "--force").exit_code == 0


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_report_of_a_bounding_run_checks_its_bound(cli, write_spec, tmp_path):
    spec = small_spec(
        controller={"kind": "ia_pb"},
        plant="center",
        uncertainty={"payload": {"link": "tool", "mass": [0.0, 0.5]}, "disturbance": {"bound": 0.1}},
    )
    spec["trajectory"]["duration"] = 0.1
    run = cli("run", write_spec(spec), "--out", tmp_path, "--json")
    assert run.exit_code in (0, 1), run.stderr
    path = json.loads(run.stdout)["runs"][0]["file"]
    out = tmp_path / "bound.html"
    assert cli("report", path, "--out", out).exit_code == 0
    page = Page(out.read_text())
    checks = page.table_with("controller", "check", "expected", "observed", "verdict")
    kinds = [cells[1][0] for cells in checks[1:]]
    assert any("soundness" in k for k in kinds) and any("GUUB" in k for k in kinds)
    assert len(page.images) >= 3  # error, torques and the bound band


@pytest.fixture
def campaign_dir(cli, write_spec, tmp_path):
    spec = small_spec(
        controllers=[
            {"kind": "pd", "kp": 400, "kd": 40, "gravity_compensation": True},
            {"kind": "computed_torque", "kp": 400, "kd": 40},
        ]
    )
    del spec["controller"]
    spec["trajectory"]["duration"] = 0.2
    result = cli("run", write_spec(spec), "--samples", "3", "--out", tmp_path / "c", "--json")
    assert result.exit_code == 0, result.stderr
    return Path(json.loads(result.stdout)["campaign"]).parent


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_report_of_a_campaign_directory(cli, campaign_dir, tmp_path):
    out = tmp_path / "campaign.html"
    result = cli("report", campaign_dir, "--out", out)
    assert result.exit_code == 0, result.stderr
    text = out.read_text()
    page = Page(text)
    check_self_contained(text, page, out)
    records = json.loads((campaign_dir / "campaign.json").read_text())["runs"]
    every = page.table_having("wall time [s]")
    assert len(every) - 1 == len(records) == 6
    linked = sorted(Path(h).name for h in page.links)
    assert all(Path(r["file"]).name in linked for r in records)
    stats = page.table_with("metric", "unit", "controller (setting)", "median", "p95 (bad side)", "worst")
    assert any("best" in cls for cells in stats[1:] for _, cls in cells)
    assert "Worst runs" in text and "Distributions" in text


def test_report_bad_input_exits_2(cli, tmp_path, write_spec):
    not_a_run = tmp_path / "x.h5"
    not_a_run.write_text("no")
    result = cli("report", not_a_run, "--out", tmp_path / "r.html")
    assert result.exit_code == 2 and "Traceback" not in result.stderr and not (tmp_path / "r.html").exists()
    empty = tmp_path / "empty"
    empty.mkdir()
    result = cli("report", empty, "--out", tmp_path / "r.html")
    assert result.exit_code == 2 and "campaign.json" in result.stderr


# -- compare: options checked first, --report, --controller takes the spec's entry ---------------


def _two(tmp_path, write_spec) -> Path:
    spec = small_spec(
        controllers=[
            {"kind": "pd", "kp": 123, "kd": 21, "label": "mine"},
            {"kind": "computed_torque", "kp": 400, "kd": 40},
        ]
    )
    del spec["controller"]
    spec["trajectory"]["duration"] = 0.1
    return write_spec(spec)


def test_compare_refuses_a_bad_metric_before_running(cli, write_spec, tmp_path):
    out = tmp_path / "runs"
    result = cli(
        "compare", _two(tmp_path, write_spec), "--metric", "nonsense", "--out", out, "--report", tmp_path / "c.html"
    )
    assert result.exit_code == 2 and "unknown metric 'nonsense'" in result.stderr
    assert not out.exists() and not (tmp_path / "c.html").exists()
    result = cli("compare", _two(tmp_path, write_spec), "--controller", "pd", "--controller", "nonsense", "--out", out)
    assert result.exit_code == 2 and "nonsense" in result.stderr and not out.exists()
    taken = tmp_path / "taken.html"
    taken.write_text("")
    result = cli("compare", _two(tmp_path, write_spec), "--report", taken, "--out", out)
    assert result.exit_code == 2 and not out.exists()


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_compare_report_writes_the_page(cli, write_spec, tmp_path):
    out = tmp_path / "c.html"
    result = cli("compare", _two(tmp_path, write_spec), "--out", tmp_path / "runs", "--report", out)
    assert result.exit_code == 0, result.stderr
    text = out.read_text()
    page = Page(text)
    check_self_contained(text, page, out)
    page.table_with("metric", "unit", "mine", "computed_torque")


def test_compare_controller_takes_the_specs_entry_of_that_kind(cli, write_spec, tmp_path):
    result = cli(
        "compare",
        _two(tmp_path, write_spec),
        "--controller",
        "pd",
        "--controller",
        "slotine_li",
        "--out",
        tmp_path / "runs",
        "--json",
    )
    assert result.exit_code in (0, 1), result.stderr
    runs = [read_run(Path(r["file"])) for r in json.loads(result.stdout)["runs"]]
    params = [json.loads(r.groups["controller"]["params_json"]) for r in runs]
    assert params[0]["kp"] == 123 and params[0]["label"] == "mine"  # the spec's pd entry
    assert params[1]["kind"] == "slotine_li"  # not in the spec: default parameters


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_campaign_report_has_setup_plants_scatter_bootstrap_and_ecdf(cli, campaign_dir, tmp_path):
    """The campaign page has the run page's Setup, constants and resolved spec, the drawn plants
    (δ per generator), the metric against them, n and a bootstrap interval beside the median, and ECDFs
    (3 plants: below 20)."""
    out = tmp_path / "campaign.html"
    assert cli("report", campaign_dir, "--out", out).exit_code == 0
    text = out.read_text()
    page = Page(text)
    for heading in (
        "Setup (the first plant",
        "Drawn plants",
        "Median with a bootstrap interval",
        "Controller constants",
        "Resolved spec",
    ):
        assert heading in text, heading
    data = json.loads((campaign_dir / "campaign.json").read_text())
    plants = page.table_with("generator")
    assert [text for text, _ in plants[0][1:]] == [f"plant {p['index']} ({p['kind']})" for p in data["plants"]]
    assert [text for text, _ in plants[1:][-1][:1]] == ["payload.mass"]
    boot = page.table_with("metric", "unit", "controller (setting)", "n", "median", "95 % interval")
    assert {cells[3][0] for cells in boot[1:]} == {"3"}
    assert "empirical distribution functions" in text and "against the drawn coordinates" in text
    check_self_contained(text, page, out, min_figures=3)  # distributions, scatter, worst runs
    assert '<table class="sortable">' in text and text.count("<script>") == 1


def test_bootstrap_interval_and_ecdf_artists():
    import numpy as np

    from robctl.plots import campaign_figure, parameter_scatter_figure
    from robctl.report_campaign import bootstrap_ci

    values = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    low, high = bootstrap_ci(values)
    assert low <= np.median(values) <= high and (low, high) == bootstrap_ci(values)  # seeded
    assert all(np.isnan(bootstrap_ci(np.array([1.0]))))
    rows = [
        {"group": g, "plant": p, "status": "ok", "rms_error_rad": 0.1 * (p + 1) + (g == "b")}
        for p in range(4)
        for g in ("a", "b")
    ]
    fig = campaign_figure(rows, [("rms_error_rad", "RMS ‖e‖", "rad")])
    steps = [line for line in fig.axes[0].get_lines() if line.get_gid() == "ecdf"]
    assert [s.get_label() for s in steps] == ["a (n=4)", "b (n=4)"]
    np.testing.assert_allclose(steps[0].get_ydata(), [0, 0.25, 0.5, 0.75, 1.0])
    many = [{**r, "plant": r["plant"] + 10 * k} for k in range(5) for r in rows]  # 20 plants: boxes
    assert not [
        line
        for line in campaign_figure(many, [("rms_error_rad", "RMS", "rad")]).axes[0].get_lines()
        if line.get_gid() == "ecdf"
    ]
    plants = [{"index": p, "delta": [p / 4.0, -p / 4.0, 0.3]} for p in range(4)]
    scatter = parameter_scatter_figure(rows, plants, ["m", "c", "flat"], "rms_error_rad", limit=2)
    labels = sorted(ax.get_xlabel() for ax in scatter.axes if ax.get_visible())
    assert len(labels) == 2 and labels[0].startswith("δ c (ρ = -") and labels[1].startswith("δ m (ρ = +")


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_report_of_an_identified_set(cli, write_spec, tmp_path):
    """`robctl report bounds.yaml DATA...`: intervals, containment on the training files (pass) and on the given
    file, a band plot for every data file; a YAML that is not a set is refused with exit 2."""
    spec = {
        "name": "coll",
        "seed": 3,
        "robot": "planar2",
        "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 5.0]}},
        "nominal": "center",
        "plant": {"payload": 2.5},
        "trajectory": {
            "kind": "fourier",
            "base_frequency": 0.25,
            "harmonics": 4,
            "amplitude": [0.8, 0.8],
            "offset": [0.0, 0.3],
            "seed": 2,
            "duration": 1.0,
        },
        "sensors": {"dt": 0.004, "torque_noise": 0.05},
        "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
    }
    files = []
    for seed, payload in ((3, 2.5), (4, 3.0), (5, 2.0)):
        result = cli(
            "run",
            write_spec(spec, "coll.yaml"),
            "--set",
            f"seed={seed}",
            "--set",
            f"plant.payload={payload}",
            "--out",
            tmp_path / "runs",
            "--json",
        )
        assert result.exit_code == 0, result.stderr
        files.append(json.loads(result.stdout)["runs"][0]["file"])
    bounds = tmp_path / "bounds.yaml"
    assert cli("identify", *files[:2], "--out", bounds).exit_code == 0
    out = tmp_path / "ident.html"
    result = cli("report", bounds, files[2], "--out", out)
    assert result.exit_code == 0, result.stderr
    text = out.read_text()
    page = Page(text)
    check_self_contained(text, page, out, min_figures=3)
    rows = page.table_with("data", "file", "samples", "contained")[1:]
    assert [r[0][0] for r in rows] == ["training", "training", "given"]
    assert [r[-1][0] for r in rows[:2]] == ["pass", "pass"] and rows[0][3][0].endswith("(100%)")
    assert "Intervals" in text and "Disturbance box" in text and "HiGHS" in text
    not_a_set = write_spec({"name": "x"}, "x.yaml")
    refused = cli("report", not_a_set, "--out", tmp_path / "x.html")
    assert refused.exit_code == 2 and "not a robctl uncertainty file" in refused.stderr
