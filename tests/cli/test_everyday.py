"""Everyday use: --version, help that shows flags as flags, fast imports, listings, run-file units,
per-joint metrics, summary tables that fit, and compare's checks before anything runs."""

from __future__ import annotations

import io
import json
import re
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
from rich.console import Console

from robctl import __version__
from robctl.cli.render import format_compact, summary_table
from robctl.contract import experiment
from robctl.controllers import REGISTRY
from robctl.metrics import tracking_metrics
from robctl.runlog import read_run
from tests.helpers import KINDS, ROOT, robot_for, small_spec

HEAVY = ("pinocchio", "h5py", "dask", "matplotlib", "scipy", "highspy")


def test_version_prints_the_version(cli):
    result = cli("--version")
    assert result.exit_code == 0
    assert result.stdout.strip() == f"robctl {__version__}"


@pytest.mark.parametrize("command", ["run", "show", "compare", "report", "identify"])
def test_boolean_flags_show_as_flags_in_help(cli, command):
    text = cli(command, "--help").stdout
    assert "--json" in text or "--force" in text
    assert "<bool>" not in text
    assert re.search(r"--help\s+Show this message", text)


def test_listing_headers_are_singular_words(cli):
    text = cli("list", "trajectories").stdout
    assert "trajectory" in text and "trajectorie " not in text and "trajectorie\n" not in text


@pytest.mark.slow  # a Python subprocess
def test_importing_the_cli_imports_no_numerics():
    """``robctl --help`` stays fast: the heavy libraries load inside the commands that need them."""
    code = f"import sys, robctl.cli.main; print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    result = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "", f"imported at CLI start: {result.stdout.strip()}"


@pytest.mark.slow  # a Python subprocess
def test_help_runs_without_the_numerics(tmp_path):
    result = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "robctl", "run", "--help"],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=60,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin", "COLUMNS": "100"},
    )
    assert result.returncode == 0
    imported = {line.split("|")[-1].strip() for line in result.stderr.splitlines() if "|" in line}
    assert not imported & set(HEAVY), imported & set(HEAVY)


# -- run files: units and dtypes ---------------------------------------------------------------


def test_every_dataset_has_units_and_flags_are_boolean(cli, write_spec, tmp_path):
    result = cli("run", write_spec(small_spec()), "--out", tmp_path, "--json")
    assert result.exit_code == 0, result.stderr
    path = json.loads(result.stdout)["runs"][0]["file"]
    with h5py.File(path) as f:
        datasets = []
        f.visititems(lambda name, obj: datasets.append(name) if isinstance(obj, h5py.Dataset) else None)
        assert datasets
        for name in datasets:
            assert "units" in f[name].attrs, name
        assert f["saturated"].dtype == np.int8 and list(f["saturated"].attrs["flag_values"]) == [0, 1]  # layout 3:
        assert f["controller/e"].attrs["units"] == "rad"  # computed torque's tracking error
        assert f["q"].attrs["units"] == "rad" and f["tau"].attrs["units"] == "N*m"
    run = read_run(Path(path), series=["saturated"])  # CF flags on disk (ncdump shows them), bool when read
    assert run.units["q"] == "rad" and run.units["controller/e"] == "rad" and run.series["saturated"].dtype == bool


def test_old_files_with_a_unit_attribute_are_read(cli, write_spec, tmp_path):
    result = cli("run", write_spec(small_spec()), "--out", tmp_path, "--json")
    path = json.loads(result.stdout)["runs"][0]["file"]
    with h5py.File(path, "r+") as f:  # as robctl wrote it before the CF name
        f["q"].attrs["unit"] = f["q"].attrs["units"]
        del f["q"].attrs["units"]
    assert read_run(Path(path)).units["q"] == "rad"


@pytest.mark.parametrize("kind", KINDS)
def test_every_controller_signal_has_a_declared_unit(kind):
    from tests.helpers import small_params

    cls = REGISTRY[kind]
    controller = cls(small_params(cls), experiment(robot_for(kind)).controller_context())
    units = controller.signal_units
    missing = [name for name in controller.signals if not units.get(name)]
    assert not missing, f"{kind}: signals without a unit in signal_units: {missing}"


# -- per-joint metrics ---------------------------------------------------------------------------


def test_per_joint_error_metrics_beside_the_norms():
    t = np.linspace(0.0, 1.0, 5)
    e = np.array([[0.0, 0.0], [0.1, -0.3], [0.0, 0.2], [-0.2, 0.0], [0.0, 0.0]])
    m = tracking_metrics(t, e, settle_time=0.0, epsilon=1.0)
    np.testing.assert_allclose(m["max_abs_error_per_joint_rad"], [0.2, 0.3])
    np.testing.assert_allclose(m["rms_error_per_joint_rad"], np.sqrt(np.mean(e**2, axis=0)))
    assert m["max_error_rad"] == pytest.approx(np.hypot(0.1, 0.3))
    keys = list(m)
    assert keys.index("rms_error_per_joint_rad") == keys.index("rms_error_rad") + 1
    assert keys.index("max_abs_error_per_joint_rad") == keys.index("max_error_rad") + 1


def test_run_json_carries_the_per_joint_metrics(cli, write_spec, tmp_path):
    result = cli("run", write_spec(small_spec()), "--out", tmp_path, "--json")
    summary = json.loads(result.stdout)["runs"][0]["summary"]
    for key in ("max_abs_error_per_joint_rad", "rms_error_per_joint_rad"):
        assert isinstance(summary[key], list) and len(summary[key]) == 2, key
    assert max(summary["max_abs_error_per_joint_rad"]) <= summary["max_error_rad"] + 1e-15
    table = cli("show", json.loads(result.stdout)["runs"][0]["file"]).stdout
    assert "max |e_i| per joint" in table and "RMS |e_i| per joint" in table


# -- summary tables ------------------------------------------------------------------------------


def test_compact_per_joint_cells():
    assert format_compact([318.24, 363.0, 58.31]) == "318 363 58.3"
    assert format_compact([0.00205, 0.00225, 0.001114]) == "(2.05 2.25 1.11)e-3"
    assert format_compact(0.003239) == "0.003239"
    assert format_compact(None) == "—"


def test_three_controllers_fit_in_120_columns_without_wrapping(write_spec, tmp_path):
    from robctl.runner import run_loaded
    from robctl.spec import load_spec

    spec = small_spec(
        controllers=[
            {"kind": "classical_robust", "label": "RNC_delta0.01", "samples": 300},
            {"kind": "hyperstable", "label": "HC", "bound_samples": 40, "subboxes": 1},
            {"kind": "computed_torque", "label": "CT"},
        ],
        uncertainty={"payload": {"link": "tool", "mass": [0.0, 0.5]}},
    )
    del spec["controller"]
    spec["trajectory"]["duration"] = 0.1
    results = run_loaded(load_spec(write_spec(spec)), out_dir=tmp_path)
    summaries = [r.summary for r in results]
    out = io.StringIO()
    Console(file=out, width=120, color_system=None).print(
        summary_table(
            summaries,
            [r.controller for r in results],
            title="three",
            units=[r.constant_units for r in results],
            width=120,
        )
    )
    lines = out.getvalue().splitlines()
    assert max(len(line.rstrip()) for line in lines) <= 120
    metrics_part = lines[: next(i for i, line in enumerate(lines) if line.startswith("controller constants"))]
    rows = [line for line in metrics_part if line.strip() and not set(line.strip()) <= {"─", " "}]
    shown = [k for k in summaries[0] if not k.startswith("const.")]  # a scalar metric is one line, a per-joint
    keys = {k for s in summaries for k in s if not k.startswith("const.")} - {  # one plus one line per joint
        "status",
        "controller",
        "plant_in_set",
        "ultimate_unit",
    }
    lines_of = {
        k: 1 + (np.size(s[k]) if isinstance(s[k], (list, np.ndarray)) else 0) for s in summaries for k in s if k in keys
    }
    expected = 2 + sum(lines_of.values()) + 1  # title, header, rows, status
    assert shown and len(rows) == expected, "\n".join(metrics_part)
    for line in rows:  # no unit inside a value column: the unit column holds them
        assert not re.search(r"\d\s*(rad|N·m|N\*m)\b", line.split("  ", 1)[-1].split("rad", 1)[-1]), line
    const_part = "\n".join(lines[len(metrics_part) :])
    assert "const.c1" in const_part and "HC" in const_part and "RNC_delta0.01" in const_part
    assert not any(line.startswith(" const.") for line in metrics_part)


# -- the identification step, visible ------------------------------------------------------------


def _identification_spec(payload: float) -> dict:
    from tests.helpers import identification_spec

    spec = identification_spec()
    spec["plant"] = {"payload": payload}
    spec["identification"]["plants"] = [{"payload": 1.0}, {"payload": 3.0}]
    spec["identification"]["validation_plants"] = 1
    spec["identification"]["fit"]["test_end_levels"] = 3
    return spec


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_run_prints_the_identification_fit_report(cli, write_spec, tmp_path):
    out = tmp_path / "runs"
    result = cli("run", write_spec(_identification_spec(4.0)), "--out", out)  # 4 kg: outside [1, 3]
    assert result.exit_code == 0, result.stderr
    text = " ".join((result.stdout + result.stderr).split())  # rich may wrap long lines
    [set_file] = out.glob("ident-identified-*.yaml")
    collected = sorted(out.glob("ident-identify-*.h5"))
    assert len(collected) == 3
    for path in [set_file, *collected]:
        assert path.name in text.replace(" ", ""), path.name
    assert "containment of the identified set (sample-joint pairs): training" in text
    assert "(100%)" in text.split("containment of the identified set")[1].split("\n")[0]
    assert "validation" in text and "payload mass" in text and "identified vs prior" in text
    assert "test-end criterion" in text
    assert "plant outside the uncertainty set" in text and "not by itself a failure" in text
    [main_run] = [p for p in out.glob("ident-*.h5") if "identify-" not in p.name]
    page = tmp_path / "ident.html"
    assert cli("report", main_run, "--out", page).exit_code == 0
    html = page.read_text()
    assert "identified by the spec" in html and "of the training samples" in html
    assert "not by itself a failure" in html and set_file.name in html


def test_run_json_carries_the_identification_step(cli, write_spec, tmp_path):
    result = cli("run", write_spec(_identification_spec(2.0)), "--out", tmp_path / "runs", "--json")
    assert result.exit_code == 0, result.stderr
    data = json.loads(result.stdout)
    step = data["identification"]
    assert Path(step["set_file"]).exists() and step["report"]["file"] == step["set_file"]
    assert len(step["train_files"]) == 2 and len(step["validation_files"]) == 1
    assert step["report"]["training"]["contained_fraction"] == 1.0
    assert data["runs"][0]["summary"]["plant_in_set"] is True
    assert [row["samples"] for row in step["report"]["test_end"]] == sorted(
        r["samples"] for r in step["report"]["test_end"]
    )


def test_the_fit_report_says_how_to_get_the_test_end_table(cli, write_spec, tmp_path):
    spec = _identification_spec(2.0)
    del spec["identification"]["fit"]["test_end_levels"]
    result = cli("run", write_spec(spec), "--out", tmp_path / "runs")
    assert result.exit_code == 0, result.stderr
    assert "test_end_levels" in " ".join(result.stdout.split())


def test_an_identified_set_note_only_when_the_plant_is_outside():
    summaries = [{"status": "ok", "rms_error_rad": 0.1, "plant_in_set": False}]
    out = io.StringIO()
    Console(file=out, width=120).print(summary_table(summaries, ["a"], identified=True))
    assert "not by itself a failure" in " ".join(out.getvalue().split())
    out = io.StringIO()
    Console(file=out, width=120).print(summary_table(summaries, ["a"], identified=False))
    assert "not by itself a failure" not in out.getvalue() and "plant outside" in out.getvalue()
