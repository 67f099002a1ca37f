"""PNG plots: runs, comparisons, bound bands, campaign distributions; `robctl plot` and `compare --plot`."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

from robctl.runlog import RunWriter, Series
from tests.helpers import bounding_run, small_spec

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _png_size(path: Path) -> tuple[int, int]:
    """(width, height) of a PNG file, after checking its signature."""
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_MAGIC, path
    return struct.unpack(">II", head[16:24])


def _assert_plot(path: Path) -> None:
    assert path.exists(), path
    width, height = _png_size(path)
    assert width >= 400 and height >= 200
    assert 8_000 < path.stat().st_size < 400_000, (path, path.stat().st_size)


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_run_plots_with_bound_band(tmp_path):
    from robctl.plots import plot_run

    run = bounding_run(tmp_path / "ia_pb.h5")
    written = plot_run(run, tmp_path / "plots")
    assert sorted(p.name for p in written) == ["bounds-ia_pb.png", "joints.png", "torques.png", "tracking_error.png"]
    for path in written:
        _assert_plot(path)


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_plot_and_compare_cli_on_real_runs(cli, write_spec, tmp_path):
    spec = small_spec(controllers=[{"kind": "pd", "kp": 400, "kd": 40}, {"kind": "computed_torque"}])
    del spec["controller"]
    spec["trajectory"]["duration"] = 0.3
    result = cli("run", write_spec(spec), "--out", tmp_path / "runs", "--json")
    files = [r["file"] for r in json.loads(result.stdout)["runs"]]
    single = cli("plot", files[0], "--out", tmp_path / "one")
    assert single.exit_code == 0, single.stderr
    assert sorted(p.name for p in (tmp_path / "one").iterdir()) == ["joints.png", "torques.png", "tracking_error.png"]
    compared = cli("compare", *files, "--plot", tmp_path / "cmp")
    assert compared.exit_code == 0, compared.stderr
    for name in ("tracking_error.png", "torques.png"):
        _assert_plot(tmp_path / "cmp" / name)
    default = cli("plot", files[1])
    assert default.exit_code == 0
    assert (Path(files[1]).with_name(Path(files[1]).stem + "-plots") / "torques.png").exists()


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_plot_refuses_to_overwrite_without_force_and_compare_plot_takes_a_suffix(cli, tmp_path):
    """A second `plot` into the same folder is refused (exit 2, the first figures untouched) unless --force;
    `compare --plot` gives the call's figures one shared suffix."""
    run = bounding_run(tmp_path / "ia_pb.h5")
    other = bounding_run(tmp_path / "ia_pb_again.h5")
    out = tmp_path / "plots"
    first = cli("plot", run, "--out", out)
    assert first.exit_code == 0, first.stderr
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert sorted(before) == ["bounds-ia_pb.png", "joints.png", "torques.png", "tracking_error.png"]
    second = cli("plot", run, "--out", out)
    assert second.exit_code == 2 and "--force" in second.stderr and "exists" in second.stderr
    assert "Traceback" not in second.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    forced = cli("plot", run, "--out", out, "--force")
    assert forced.exit_code == 0, forced.stderr
    assert {p.name for p in out.iterdir()} == set(before)
    compared = cli("compare", run, other, "--plot", out)
    assert compared.exit_code == 0, compared.stderr
    assert (out / "torques-1.png").exists() and (out / "tracking_error-1.png").exists()
    assert "torques-1.png" in compared.stderr


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_campaign_error_distributions(cli, write_spec, tmp_path):
    spec = small_spec(controllers=[{"kind": "pd", "kp": 400, "kd": 40}, {"kind": "computed_torque"}])
    del spec["controller"]
    spec["trajectory"]["duration"] = 0.2
    result = cli("run", write_spec(spec), "--out", tmp_path, "--samples", "4", "--json")
    directory = Path(json.loads(result.stdout)["campaign"]).parent
    plotted = cli("plot", directory)
    assert plotted.exit_code == 0, plotted.stderr
    _assert_plot(directory / "plots" / "campaign_errors.png")
    into = cli("plot", directory / "campaign.json", "--out", tmp_path / "elsewhere")
    assert into.exit_code == 0 and (tmp_path / "elsewhere" / "campaign_errors.png").exists()
    mixed = cli("plot", directory, directory / "campaign.json")
    assert mixed.exit_code == 2
    again = cli("plot", directory)
    assert again.exit_code == 2 and "--force" in again.stderr
    forced = cli("plot", directory, "--force")
    assert forced.exit_code == 0 and not (directory / "plots" / "campaign_errors-1.png").exists()


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_motor_run_plots_currents_and_voltages(cli, write_spec, tmp_path):
    """rled1, both RLED controllers: currents.png (A, I and I*) and voltages.png (V) next to the others."""
    spec = {
        "name": "rled_plots",
        "seed": 1,
        "robot": "rled1",
        "plant": "upper",
        "nominal": "center",
        "trajectory": {"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 1.0, "duration": 0.3},
        "controllers": [{"kind": "rled_adaptive_backstepping"}, {"kind": "rled_passivity_observer"}],
    }
    result = cli("run", write_spec(spec), "--out", tmp_path / "runs", "--json")
    assert result.exit_code == 0, result.stderr
    files = [r["file"] for r in json.loads(result.stdout)["runs"]]
    plotted = cli("plot", *files, "--out", tmp_path / "plots")
    assert plotted.exit_code == 0, plotted.stderr
    names = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert names == ["currents.png", "joints.png", "torques.png", "tracking_error.png", "voltages.png"]
    for name in names:
        _assert_plot(tmp_path / "plots" / name)


def test_current_and_voltage_figures_label_units_limits_and_controllers(tmp_path):
    from robctl.plots import current_figure, load_for_plot, voltage_figure

    rows, n = 300, 1
    t = np.arange(rows) * 1e-3
    layout = {
        "time": Series((), "s"),
        "q": Series((n,), "rad"),
        "q_des": Series((n,), "rad"),
        "tau": Series((n,), "N*m"),
        "current": Series((n,), "A"),
        "voltage": Series((n,), "V"),
        "voltage_command": Series((n,), "V"),
        "controller/current_des": Series((n,), "A"),
    }
    attrs = {
        "controller": "pd",
        "spec_name": "synthetic",
        "robot": "rled1",
        "n_joints": n,
        "joint_names": ["joint1"],
        "plant_sha256": "p",
        "reference_sha256": "r",
    }
    writer = RunWriter(
        tmp_path / "m.h5",
        rows,
        layout,
        attrs,
        {"plant": {"voltage_limit": np.array([24.0]), "current_limit": np.array([np.inf])}},
    )
    b = writer.buffers
    b["time"][:] = t
    b["current"][:] = np.sin(20 * t)[:, None]
    b["controller/current_des"][:] = 1.1 * np.sin(20 * t)[:, None]
    b["voltage_command"][:] = 30 * np.cos(20 * t)[:, None]
    b["voltage"][:] = np.clip(b["voltage_command"], -24, 24)
    run = load_for_plot(writer.finish("ok", rows, {}, {"status": "ok"}))
    current = current_figure([run], ["pd"])
    ax = current.axes[0]
    assert ax.get_ylabel() == "I joint1 [A]" and "armature currents" in ax.get_title()
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["pd: I", "pd: I* (desired)"]  # no inf limit
    voltage = voltage_figure([run], ["pd"])
    ax = voltage.axes[0]
    assert ax.get_ylabel() == "v joint1 [V]"
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["pd: v applied", "pd: v commanded", "voltage limit"]
