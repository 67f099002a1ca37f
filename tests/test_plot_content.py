"""What the plots draw, read from the matplotlib artists (not the pixels), and `plot`'s refusal of
runs of different robots or trajectories (exit 2 unless --allow-different, as `compare`)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import small_spec
from test_plots import _bounding_run

from robctl.compare import IncomparableRunsError
from robctl.plots import bound_figure, load_for_plot, plot_comparison, torque_figure, tracking_error_figure


@pytest.fixture
def bounding(tmp_path):
    return load_for_plot(_bounding_run(tmp_path / "ia_pb.h5"))


def test_bound_band_is_the_logged_interval_and_out_of_band_samples_are_marked(bounding):
    s = bounding.series
    t, true, lower, upper = s["time"], s["perturbation/true"], s["perturbation/lower"], s["perturbation/upper"]
    fig = bound_figure(bounding, "ia_pb")
    outside = (true < lower) | (true > upper)
    assert outside[:, 0].sum() == 10 and not outside[:, 1].any()
    for j, ax in enumerate(fig.axes):
        (band,) = ax.collections
        vertices = band.get_paths()[0].vertices
        for k in (0, 123, 405, 799):   # at sample k the polygon spans exactly [lower, upper]
            ys = vertices[np.isclose(vertices[:, 0], t[k]), 1]
            assert ys.min() == pytest.approx(lower[k, j]) and ys.max() == pytest.approx(upper[k, j])
        lines = {line.get_label(): line for line in ax.get_lines()}
        np.testing.assert_array_equal(lines["true perturbation"].get_ydata(), true[:, j])
        if j == 0:
            marks = lines["outside the bound"]
            assert marks.get_marker() == "x" and marks.get_linestyle() == "None"
            np.testing.assert_array_equal(marks.get_xdata(), t[outside[:, 0]])
            np.testing.assert_array_equal(marks.get_ydata(), true[outside[:, 0], 0])
        else:
            assert "outside the bound" not in lines
        assert ax.get_ylabel() == f"w joint{j + 1} [N·m]"
    assert fig.axes[-1].get_xlabel() == "time [s]"
    assert "sound on 98.8% of samples" in fig.axes[0].get_title()   # 10 of 800 samples have a joint outside


def test_tracking_error_and_torque_figures_draw_the_logged_series_with_units(bounding):
    s = bounding.series
    fig = tracking_error_figure([bounding], ["ia_pb"])
    e = s["q_des"] - s["q"]
    assert [ax.get_ylabel() for ax in fig.axes] == ["‖e‖ [rad]", "e joint1 [rad]", "e joint2 [rad]"]
    np.testing.assert_allclose(fig.axes[0].get_lines()[0].get_ydata(), np.linalg.norm(e, axis=1))
    for j in range(2):
        np.testing.assert_array_equal(fig.axes[j + 1].get_lines()[0].get_ydata(), e[:, j])
    fig = torque_figure([bounding], ["ia_pb"])
    assert [ax.get_ylabel() for ax in fig.axes] == ["τ joint1 [N·m]", "τ joint2 [N·m]"]
    np.testing.assert_array_equal(fig.axes[1].get_lines()[0].get_ydata(), s["tau"][:, 1])
    assert fig.axes[-1].get_xlabel() == "time [s]"


def _run(cli, write_spec, tmp_path, name, **overrides):
    spec = small_spec(name=name, **overrides)
    spec["trajectory"] = {**spec["trajectory"], "duration": 0.1}
    result = cli("run", write_spec(spec, f"{name}.yaml"), "--out", tmp_path / "runs", "--json")
    assert result.exit_code == 0, result.stderr
    return json.loads(result.stdout)["runs"][0]["file"]


def test_plot_refuses_runs_of_different_robots_unless_allowed(cli, write_spec, tmp_path):
    planar = _run(cli, write_spec, tmp_path, "planar")
    ur5 = _run(cli, write_spec, tmp_path, "arm6", robot="ur5", uncertainty=None, plant="center",
               trajectory={"kind": "sinusoid", "amplitude": 0.3, "omega": 1.0, "duration": 0.1})
    refused = cli("plot", planar, ur5, "--out", tmp_path / "refused")
    assert refused.exit_code == 2
    assert "different robots" in refused.stderr and "--allow-different" in refused.stderr
    assert "Traceback" not in refused.stderr and not (tmp_path / "refused").exists()
    for first, second in ((planar, ur5), (ur5, planar)):
        out = tmp_path / f"allowed-{len(list(tmp_path.glob('allowed-*')))}"
        allowed = cli("plot", first, second, "--out", out, "--allow-different")
        assert allowed.exit_code == 0, allowed.stderr
        assert sorted(p.name for p in out.iterdir()) == ["joints.png", "torques.png", "tracking_error.png"]


def test_plot_refuses_runs_of_different_trajectories_and_compare_agrees(cli, write_spec, tmp_path):
    slow = _run(cli, write_spec, tmp_path, "slow")
    fast = _run(cli, write_spec, tmp_path, "fast",
                trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [4.0, 6.0], "duration": 0.1})
    with pytest.raises(IncomparableRunsError, match="different trajectories"):
        plot_comparison([slow, fast], tmp_path / "p")
    assert cli("plot", slow, fast, "--out", tmp_path / "p").exit_code == 2
    assert cli("compare", slow, fast).exit_code == 2
    assert cli("plot", slow, fast, "--out", tmp_path / "p", "--allow-different").exit_code == 0
    both = cli("compare", slow, fast, "--allow-different", "--plot", tmp_path / "c")
    assert both.exit_code == 0, both.stderr
    assert (tmp_path / "c" / "torques.png").exists()
