"""Issue 23, the rest: a spec's identification step in its run report, ``identify --plot`` per data file,
campaign reports grouped per controller and styled by ``--style/--dpi/--size``, one format for fractions and
counts, and ``validate`` reporting every independent stage's errors at once."""

from __future__ import annotations

import base64
import json
import struct
from pathlib import Path

import numpy as np
import pytest
import yaml

from robctl.metrics import format_fraction
from robctl.report_campaign import grouped_by_controller
from tests.helpers import Page, check_self_contained, small_spec, smooth_series, synthetic_run

IDENT_SPEC = {
    "name": "ident",
    "seed": 1,
    "robot": "planar2",
    "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 5.0]}, "disturbance": {"bound": 0.5}},
    "nominal": "center",
    "plant": {"payload": 2.0},
    "trajectory": {
        "kind": "fourier",
        "base_frequency": 0.5,
        "harmonics": 3,
        "amplitude": [0.8, 0.8],
        "offset": [0.0, 0.3],
        "seed": 2,
    },
    "sensors": {"dt": 0.004, "torque_noise": 0.05},
    "simulation": {"duration": 0.5},
    "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
    "identification": {
        "excitation": {
            "kind": "fourier",
            "base_frequency": 0.5,
            "harmonics": 4,
            "amplitude": [0.8, 0.8],
            "offset": [0.0, 0.3],
            "seed": 5,
        },
        "controller": {"kind": "computed_torque", "kp": 100, "kd": 20},
        "plants": [{"payload": 0.0}, {"payload": 3.0}],
        "validation_plants": [{"payload": 1.5}],
        "fit": {"structure": "uncertainty", "test_end_levels": 2},
    },
}


def png_width(src: str) -> int:
    """Width (px) of an embedded PNG (data URI), from its IHDR chunk."""
    data = base64.b64decode(src.split(",", 1)[1])
    return struct.unpack(">I", data[16:20])[0]


# -- one format for fractions and counts ------------------------------------------------


@pytest.mark.parametrize(
    ("value", "counts", "text"),
    [
        (1.0, (), "100%"),
        (0.5, (), "50%"),
        (0.0, (), "0%"),
        (None, (), "—"),
        (float("nan"), (), "—"),
        (9593 / 9594, (9593, 9594), "9593/9594 (99.99%)"),
        (1.0, (9594, 9594), "9594/9594 (100%)"),
        (1 - 1e-9, (), ">99.99%"),
        (1e-9, (), "<0.01%"),
        (0.123456, (), "12.35%"),
    ],
)
def test_format_fraction_never_contradicts_its_counts(value, counts, text):
    """4 significant figures as `format_value`; a fraction below 1 never reads 100 % (nor above 0, 0 %)."""
    assert format_fraction(value, *counts) == text


# -- a spec's identification step in its run report --------------------------------------


@pytest.fixture(scope="module")
def identified_run(tmp_path_factory):
    """Run IDENT_SPEC once (collection, fit, the run); returns (run file, runs directory)."""
    from typer.testing import CliRunner

    from robctl.cli import app

    folder = tmp_path_factory.mktemp("ident_report")
    spec = folder / "ident.yaml"
    spec.write_text(yaml.safe_dump(IDENT_SPEC, sort_keys=False))
    result = CliRunner().invoke(
        app, ["run", str(spec), "--out", str(folder / "runs"), "--json"], catch_exceptions=False
    )
    assert result.exit_code == 0, result.stderr
    run = Path(json.loads(result.stdout)["runs"][0]["file"])
    return run, folder / "runs"


@pytest.mark.slow  # long: figures or whole reports (over a second)
def test_run_report_of_an_identification_step_has_the_identification_sections(cli, identified_run, tmp_path):
    """Intervals against the prior, containment on the 2 training and 1 validation files, the test-end table
    and a band plot per data file, in the run's own page."""
    run, _ = identified_run
    out = tmp_path / "run.html"
    result = cli("report", run, "--out", out)
    assert result.exit_code == 0, result.stderr
    text = out.read_text()
    page = Page(text)
    check_self_contained(text, page, out, min_figures=5)
    assert '<h2 id="identification">Identification</h2>' in text
    prior = page.table_with("generator", "unit", "identified", "prior", "width")[1:]
    assert prior[0][0][0] == "payload mass" and prior[0][3][0] == "[0, 5]"
    assert [r[0][0] for r in prior[1:]] == ["disturbance, joint1", "disturbance, joint2"]
    contained = page.table_with("data", "file", "samples", "contained")[1:]
    assert [r[0][0] for r in contained] == ["training", "training", "validation"]
    assert all(r[3][0].endswith("(100%)") and r[-1][0] == "pass" for r in contained[:2])
    test_end = page.table_with("L", "mean width per joint [N·m]")[1:]
    assert len(test_end) == 2 and test_end[-1][-1][0] == "100%"
    bands = [a for a in text.split('alt="')[1:] if "measured torque in the set" in a.split('"')[0]]
    assert len(bands) == 3  # one band plot per data file


def test_run_report_without_the_set_file_shows_the_recorded_containment(cli, identified_run, tmp_path):
    """The run file alone (its directory not copied): the containment and test-end table it recorded."""
    import shutil

    run, _ = identified_run
    alone = tmp_path / "alone" / run.name
    alone.parent.mkdir()
    shutil.copy(run, alone)
    data = json.loads(__import__("h5py").File(alone)["uncertainty"].attrs["provenance"])
    moved = Path(data["file"])
    backup = moved.with_suffix(".moved")
    moved.rename(backup)
    try:
        out = tmp_path / "alone.html"
        result = cli("report", alone, "--out", out)
    finally:
        backup.rename(moved)
    assert result.exit_code == 0, result.stderr
    page = Page(out.read_text())
    assert [r[0][0] for r in page.table_with("data", "contained")[1:]] == ["training", "validation"]
    assert "is not found here" in out.read_text()
    assert len(page.table_with("L", "mean width per joint [N·m]")) == 3


def test_report_of_an_identified_set_checks_the_validation_files_of_its_provenance(cli, identified_run, tmp_path):
    """`robctl report SET.yaml`: the training and the validation files it names (given ones once)."""
    _, runs = identified_run
    set_file = next(runs.glob("ident-identified-*.yaml"))
    validation = next(runs.glob("ident-identify-validation*.h5"))
    out = tmp_path / "set.html"
    result = cli("report", set_file, validation, "--out", out)
    assert result.exit_code == 0, result.stderr
    rows = Page(out.read_text()).table_with("data", "file", "samples", "contained")[1:]
    assert [r[0][0] for r in rows] == ["training", "training", "validation"]


# -- identify --plot: every data file ---------------------------------------------------


def test_identify_plot_draws_every_data_file(cli, identified_run, tmp_path):
    _, runs = identified_run
    train = sorted(runs.glob("ident-identify-train*.h5"))
    png = tmp_path / "fig6.png"
    prior = tmp_path / "prior.yaml"
    prior.write_text("payload: {link: tool, mass: [0.0, 5.0]}\n")  # one generator: the fit takes milliseconds
    fast = ("--structure", prior, "--test-end", "0")
    result = cli("identify", *train, *fast, "--plot", png)
    assert result.exit_code == 0, result.stderr
    written = sorted(tmp_path.glob("fig6*.png"))
    assert [p.name for p in written] == [f"fig6-{p.stem}.png" for p in train]
    assert all(p.read_bytes()[:4] == b"\x89PNG" for p in written)
    one = cli("identify", train[0], *fast, "--plot", tmp_path / "one.png")
    assert one.exit_code == 0 and (tmp_path / "one.png").exists()  # one data file: the name given


# -- campaign reports ------------------------------------------------------------------


def test_grouped_by_controller_keeps_each_controllers_settings_together():
    rows = [
        {"group": g, "controller": c}
        for g, c in (("ia (k=1)", "ia"), ("pd", "pd"), ("ia (k=2)", "ia"), ("pd", "pd"), ("ia (k=1)", "ia"))
    ]
    assert [r["group"] for r in grouped_by_controller(rows)] == ["ia (k=1)", "ia (k=1)", "ia (k=2)", "pd", "pd"]


@pytest.fixture(scope="module")
def sweep_campaign(tmp_path_factory):
    """2 plants × 2 settings of pd's kp × (pd, computed torque): settings interleaved in the plan."""
    from typer.testing import CliRunner

    from robctl.cli import app

    folder = tmp_path_factory.mktemp("sweep")
    spec = small_spec(
        controllers=[
            {"kind": "pd", "kp": 400, "kd": 40, "gravity_compensation": True},
            {"kind": "computed_torque", "kp": 400, "kd": 40},
        ]
    )
    del spec["controller"]
    spec["trajectory"]["duration"] = 0.2
    path = folder / "spec.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    result = CliRunner().invoke(
        app,
        [
            "run",
            str(path),
            "--samples",
            "2",
            "--sweep",
            "controllers.0.kp=100,400",
            "--out",
            str(folder / "c"),
            "--json",
        ],
        catch_exceptions=False,
    )
    assert result.exit_code == 0, result.stderr
    return Path(json.loads(result.stdout)["campaign"]).parent


def test_campaign_report_groups_sweep_settings_per_controller(cli, sweep_campaign, tmp_path):
    out = tmp_path / "c.html"
    assert cli("report", sweep_campaign, "--out", out).exit_code == 0
    page = Page(out.read_text())
    counts = [r[0][0] for r in page.table_with("controller (setting)", "runs")[1:]]
    assert len(counts) == 3 and counts[0].startswith("pd") and counts[1].startswith("pd"), counts
    assert counts[2].startswith("computed_torque")
    stats = [r[2][0] for r in page.table_with("metric", "unit", "controller (setting)", "median")[1:4]]
    assert stats == counts


@pytest.mark.slow  # long: figures or whole reports (over a second)
def test_campaign_report_figures_follow_dpi_and_size(cli, sweep_campaign, tmp_path):
    """`--dpi` and `--size` reach every figure of a campaign page (they were the run page's only)."""
    default, small = tmp_path / "default.html", tmp_path / "small.html"
    assert cli("report", sweep_campaign, "--out", default).exit_code == 0
    result = cli("report", sweep_campaign, "--out", small, "--dpi", "50", "--size", "4x3")
    assert result.exit_code == 0, result.stderr
    wide = [png_width(s) for s in Page(default.read_text()).images]
    narrow = [png_width(s) for s in Page(small.read_text()).images]
    assert len(wide) == len(narrow) >= 3
    assert all(n == 200 for n in narrow) and all(w > 400 for w in wide), (wide, narrow)


# -- validate: every independent stage's errors at once; run's first line ----------------


def test_validate_reports_the_set_and_the_trajectory_errors_together(cli, write_spec):
    """The uncertainty set and the trajectory are built independently: both errors in one go, then what
    could not be checked."""
    spec = small_spec(uncertainty={"payload": {"link": "nolink", "mass": [0.0, 5.0]}})
    spec["trajectory"]["amplitude"] = [0.5, 0.4, 0.3]
    result = cli("validate", write_spec(spec))
    assert result.exit_code == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 2, result.stderr
    assert "uncertainty.payload.link" in errors[0] and "trajectory.amplitude" in errors[1]
    assert "not checked: the plant, nominal model and controllers" in result.stderr
    assert "Traceback" not in result.stderr


def test_validate_reports_every_controllers_errors(cli, write_spec):
    spec = small_spec(
        controllers=[{"kind": "pd", "kp": [1, 2, 3], "kd": 40}, {"kind": "computed_torque", "kp": -4, "kd": 40}]
    )
    del spec["controller"]
    result = cli("validate", write_spec(spec))
    assert result.exit_code == 2
    errors = [line for line in result.stderr.splitlines() if line.startswith("error:")]
    assert [e.split(": ")[2] for e in errors] == ["controllers[0].kp", "controllers[1].kp"], result.stderr


def test_an_unknown_controller_kind_does_not_hide_the_other_sections_schema_errors(cli, write_spec):
    spec = small_spec(controller={"kind": "nosuch"}, sensors={"dt": -0.004})
    spec["trajectory"]["duration"] = -1
    result = cli("validate", write_spec(spec))
    assert result.exit_code == 2
    keys = [line.split(": ")[2] for line in result.stderr.splitlines() if line.startswith("error:")]
    assert keys == ["controller.kind", "trajectory.duration", "sensors.dt"], result.stderr


def test_validate_still_says_ok_on_a_good_spec(cli, write_spec):
    result = cli("validate", write_spec(small_spec()))
    assert result.exit_code == 0 and result.stderr.startswith("ok:"), result.stderr


def test_run_prints_a_first_line_before_loading_the_robot(cli, write_spec, tmp_path):
    spec = small_spec()
    spec["trajectory"]["duration"] = 0.05
    result = cli("run", write_spec(spec), "--out", tmp_path / "runs", "--json")
    assert result.exit_code == 0, result.stderr
    assert result.stderr.splitlines()[0].startswith("reading ") and "loading its robot" in result.stderr
    json.loads(result.stdout)  # stdout stays data only


def test_a_guub_check_with_no_sample_after_settling_is_not_a_pass(tmp_path):
    """A run shorter than the settle time has no observed ultimate bound (NaN): "not checked", never "pass"
    beside an observed "—" (the giusti report shortened to 20 s showed exactly that)."""
    from types import SimpleNamespace

    from robctl.report import guarantee_rows

    summary = {
        "ultimate_bound": 5.65,
        "ultimate_unit": "rad/s",
        "ultimate_signal": "r_norm",
        "ultimate_observed": float("nan"),
        "ultimate_within_bound": float("nan"),
    }
    [row] = guarantee_rows(SimpleNamespace(summary=summary), "ia_pb")
    assert row[3].text == "—" and row[4].cls == "info" and "not checked" in row[4].text
    summary.update(ultimate_observed=0.6, ultimate_within_bound=True)
    assert guarantee_rows(SimpleNamespace(summary=summary), "ia_pb")[0][4].text == "pass"
    summary.update(ultimate_observed=6.0, ultimate_within_bound=False)
    assert guarantee_rows(SimpleNamespace(summary=summary), "ia_pb")[0][4].text == "FAIL"


# -- figures: a fast chattering command is an envelope, a fuzzy smooth one a line ---------


def test_a_command_chattering_every_few_samples_is_drawn_as_an_envelope():
    """r-α's wrist torque on ur5 at 4 ms: ±28 N·m with a period of ~10 samples, ~8 samples per pixel
    column (under 4 ranges of travel per column). It overdrew every other run as a solid band."""
    from robctl.plots_traces import chatters, envelope

    n = 5000
    t = np.arange(n) * 0.004
    chatter = 28.0 * np.clip(1.6 * np.sin(2 * np.pi * t / 0.04), -1.0, 1.0)  # 10 samples a period, clipped
    assert chatters(chatter, 600)
    rng = np.random.default_rng(0)
    fuzzy = np.sin(t) + 0.01 * rng.standard_normal(n)  # a noisy but smooth torque stays a line
    assert not chatters(fuzzy, 600) and not chatters(np.sin(t), 600)
    _, lo, hi, mean = envelope(t, chatter, 600)
    assert lo.min() == -28.0 and hi.max() == 28.0
    assert np.abs(mean[1:-1]).max() < 0.5 * 28.0  # the mean of a symmetric chatter does not chatter itself


def test_the_ultimate_bound_is_not_drawn_past_the_end_of_a_run_shorter_than_the_settle_time(tmp_path):
    """giusti shortened to 20 s (settle time 40 s): the bound was a dashed line over 20–40 s, where the
    run has no sample, and the axis ran to 40 s."""

    from robctl.plots import ultimate_figure

    data = smooth_series(rows=400)
    t = data["time"]
    data["controller/r_norm"] = (0.5 + 0.0 * t)[:, None]
    run = synthetic_run(
        tmp_path / "short.h5",
        data,
        controller="ia_pb",
        summary={
            "settle_time_s": 2 * float(t[-1]),
            "ultimate_bound": 5.65,
            "ultimate_signal": "r_norm",
            "ultimate_unit": "rad/s",
        },
    )
    ax = ultimate_figure([run], ["ia_pb"]).axes[0]
    assert not [line for line in ax.get_lines() if "ultimate bound" in str(line.get_label())]
    assert ax.get_xlim()[1] < 1.5 * float(t[-1])
    assert "after\nthe run's end" in [t.get_text() for t in ax.get_legend().get_texts()][-1]
