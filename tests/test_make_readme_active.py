"""The active-identification block of experiments/make_readme.py: its outcome rows and tables (stubbed loops).

The loops themselves (`robctl.identification.active.select_tests`) are tested with the core; here the
block's own code: what one loop's reports become (`active_outcome`), the two tables
(`active_tables`: the columns, censored first violations, nothing dropped) and its refusals.
"""

from __future__ import annotations

import importlib.util
import math

import pytest

from tests.helpers import ROOT

MAKE_README = ROOT / "experiments" / "make_readme.py"


@pytest.fixture(scope="module")
def make_readme():
    spec = importlib.util.spec_from_file_location("make_readme", MAKE_README)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def select_report(first_violation, tests=8, reason="budget", max_p=0.3, mean_p=0.04):
    """A `SelectionResult.report()` as the contract gives it, for ``tests`` tests (two violated)."""
    return {
        "kind": "bayesian",
        "budget": 20,
        "initial": 4,
        "batch": 1,
        "stop_probability": 0.05,
        "seed": 0,
        "dimensions": [{"name": "omega", "low": 0.5, "high": 3.0, "unit": "rad/s"}],
        "tests": [{"index": i, "violated": i in (4, 6), "objective": -0.1} for i in range(tests)],
        "rounds": [
            {"tests": k, "max_probability": p, "mean_probability": p / 5}
            for k, p in ((4, 0.9), (5, 0.5), (tests, max_p))
        ],
        "first_violation": first_violation,
        "stop": {"reason": reason, "tests": tests, "max_probability": max_p, "mean_probability": mean_p},
    }


FIT_REPORT = {
    "generators": [{"lower": 1.0, "upper": 1.5}, {"lower": -0.25, "upper": 0.25}],
    "disturbance": [{"lower": -0.3, "upper": 0.3}, {"lower": -0.2, "upper": 0.4}],
}
SCORES = [(100, 100, -0.2), (98, 100, 0.01), (100, 100, 0.0), (90, 100, 1.5)]


def outcomes(make_readme, seeds=(0, 1, 2)):
    rows = []
    for seed in seeds:
        rows.append(make_readme.active_outcome("bayesian", seed, select_report(5 + seed), FIT_REPORT, SCORES))
        rows.append(make_readme.active_outcome("random", seed, select_report(None, tests=20), FIT_REPORT, SCORES))
    return rows


def test_an_outcome_counts_pairs_falsifying_tests_and_widths(make_readme):
    o = make_readme.active_outcome("random", 3, select_report(5), FIT_REPORT, SCORES)
    assert set(o) == set(make_readme.ACTIVE_KEYS)
    assert (o["pairs_inside"], o["pairs"], o["held_out"]) == (388, 400, 4)
    assert o["falsified"] == 2  # objective 0 does not falsify; 0.01 and 1.5 do
    assert o["summed_width"] == pytest.approx(1.0) and o["disturbance_width"] == pytest.approx(1.2)
    assert o["violated"] == 2 and o["first_violation"] == 5 and o["tests"] == 8
    assert o["curve"] == [(4, 0.9), (5, 0.5), (8, 0.3)]


def test_an_outcome_without_held_out_scores_is_refused(make_readme):
    with pytest.raises(ValueError, match="held-out"):
        make_readme.active_outcome("random", 0, select_report(5), FIT_REPORT, [])


def test_the_tables_have_both_rules_every_row_and_every_loop(make_readme):
    text = make_readme.active_tables(outcomes(make_readme))
    summary, detail = text.split("Per loop:")
    header = summary.strip().splitlines()[0]
    assert "bayesian: median (range), 3 seeds" in header and "random: median (range), 3 seeds" in header
    assert header.index("bayesian") < header.index("random")
    for label, *_ in make_readme.ACTIVE_ROWS:
        assert f"| {label} |" in summary
    rows = {line.split(" | ")[0].strip("| "): line for line in summary.strip().splitlines()[2:]}
    # censored first violations (random found none) are "none", not dropped from the median
    assert rows["tests until the first violation (none: not found)"].endswith("| 6 (5–7) | none (none–none) |")
    assert rows["loops that found a violation"].endswith("| 3/3 | 0/3 |")
    assert rows["held-out pairs inside the final set"].endswith(
        "| 0.97000 (0.97000–0.97000) | 0.97000 (0.97000–0.97000) |"
    )
    assert rows["observed − predicted failure rate"].endswith("| +0.46 (+0.46–+0.46) | +0.46 (+0.46–+0.46) |")
    lines = [line for line in detail.strip().splitlines()[2:]]
    assert len(lines) == 6 and [line.split(" | ")[1] for line in lines[:2]] == ["bayesian", "random"]
    assert "0.97000 (388/400)" in lines[0] and "0.50 (2/4)" in lines[0] and "| none |" in lines[1]


def test_a_median_counts_a_loop_without_violation_as_infinite(make_readme):
    assert make_readme._median_range([3, None, 5], "{:g}") == "5 (3–none)"
    assert make_readme._median_range([3, None, None, 5], "{:g}") == "none (3–none)"
    assert make_readme._median_range([2, 4], "{:g}") == "3 (2–4)"


@pytest.mark.parametrize(
    "spoil, message",
    [
        (lambda rows: rows[0].pop("summed_width"), "missing summed_width"),
        (lambda rows: rows[1].update(max_probability=math.nan), "non-finite"),
        (lambda rows: rows[1].update(mean_probability=None), "non-finite"),
        (lambda rows: rows.pop(), "different seeds"),
        (lambda rows: rows[2].update(held_out=49), "different held-out"),
        (lambda rows: rows.clear(), "no selection loops"),
    ],
)
def test_the_tables_refuse_what_they_would_misreport(make_readme, spoil, message):
    rows = outcomes(make_readme)
    spoil(rows)
    with pytest.raises(ValueError, match=message):
        make_readme.active_tables(rows)


@pytest.mark.slow  # a figure
def test_the_plot_is_written(make_readme, tmp_path):
    path = tmp_path / "active.png"
    make_readme._active_plot(outcomes(make_readme), 0.05, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow  # two tiny selection loops and held-out runs on planar2 (a few seconds)
def test_a_real_loop_on_planar2_fills_every_column(make_readme, tmp_path, monkeypatch):
    from robctl.spec import spec_from_data
    from tests.helpers import identification_spec

    data = identification_spec()
    ident = data["identification"]
    for key in ("excitation", "plants", "validation_plants"):
        ident.pop(key)
    ident["fit"]["safety_factor"] = 1.2
    ident["select"] = {
        "space": {
            "trajectory": {"kind": "sinusoid", "offset": [0.0, 0.5], "duration": 1.0},
            "bounds": {"omega": [1.0, 3.0], "amplitude": [0.1, 0.5]},
        },
        "budget": 4,
        "initial": 2,
    }
    monkeypatch.setattr(make_readme, "ACTIVE_HELD_OUT", 3)
    rows = []
    held = None
    for rule in make_readme.ACTIVE_RULES:
        ident["select"]["kind"] = rule
        loaded = spec_from_data(data, None, "<planar2>", None)
        options = loaded.spec.identification.select
        if held is None:
            held = make_readme.held_out_tests(loaded, options, tmp_path)
        report, uset, robot = make_readme.active_selection(loaded, options, tmp_path)
        scores = make_readme.held_out_scores(uset, robot, held)
        rows.append(make_readme.active_outcome(rule, 0, report["select"], report, scores))
    assert len(held) == 3 and all(o["held_out"] == 3 and o["pairs"] == held[0].tau.size * 3 for o in rows)
    assert all(2 <= o["tests"] <= 4 and o["curve"] and o["curve"][0][0] == 2 for o in rows)
    text = make_readme.active_tables(rows)
    assert "| 0 | bayesian |" in text and "| 0 | random |" in text
