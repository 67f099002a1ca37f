"""What the plots draw, read from the matplotlib artists (not the pixels), and `plot`'s refusal of
runs of different robots or trajectories (exit 2 unless --allow-different, as `compare`)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robctl.comparison import IncomparableRunsError
from robctl.plots import bound_figure, load_for_plot, plot_comparison, torque_figure, tracking_error_figure
from tests.helpers import bounding_run, small_spec, smooth_series, synthetic_run


@pytest.fixture
def bounding(tmp_path):
    return load_for_plot(bounding_run(tmp_path / "ia_pb.h5"))


def test_bound_band_is_the_logged_interval_and_out_of_band_samples_are_marked(bounding):
    s = bounding.series
    t, true, lower, upper = s["time"], s["perturbation/true"], s["perturbation/lower"], s["perturbation/upper"]
    fig = bound_figure(bounding, "ia_pb")
    outside = (true < lower) | (true > upper)
    assert outside[:, 0].sum() == 10 and not outside[:, 1].any()
    for j, ax in enumerate(fig.axes):
        (band,) = ax.collections
        vertices = band.get_paths()[0].vertices
        for k in (0, 123, 405, 799):  # at sample k the polygon spans exactly [lower, upper]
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
    assert "sound on 98.75% of samples" in fig.axes[0].get_title()  # 10 of 800 samples have a joint outside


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


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_plot_refuses_runs_of_different_robots_unless_allowed(cli, write_spec, tmp_path):
    planar = _run(cli, write_spec, tmp_path, "planar")
    ur5 = _run(
        cli,
        write_spec,
        tmp_path,
        "arm6",
        robot="ur5",
        uncertainty=None,
        plant="center",
        trajectory={"kind": "sinusoid", "amplitude": 0.3, "omega": 1.0, "duration": 0.1},
    )
    refused = cli("plot", planar, ur5, "--out", tmp_path / "refused")
    assert refused.exit_code == 2
    assert "different robots" in refused.stderr and "--allow-different" in refused.stderr
    assert "Traceback" not in refused.stderr and not (tmp_path / "refused").exists()
    for first, second in ((planar, ur5), (ur5, planar)):
        out = tmp_path / f"allowed-{len(list(tmp_path.glob('allowed-*')))}"
        allowed = cli("plot", first, second, "--out", out, "--allow-different")
        assert allowed.exit_code == 0, allowed.stderr
        assert sorted(p.name for p in out.iterdir()) == ["joints.png", "torques.png", "tracking_error.png"]


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_plot_refuses_runs_of_different_trajectories_and_compare_agrees(cli, write_spec, tmp_path):
    slow = _run(cli, write_spec, tmp_path, "slow")
    fast = _run(
        cli,
        write_spec,
        tmp_path,
        "fast",
        trajectory={"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [4.0, 6.0], "duration": 0.1},
    )
    with pytest.raises(IncomparableRunsError, match="different trajectories"):
        plot_comparison([slow, fast], tmp_path / "p")
    assert cli("plot", slow, fast, "--out", tmp_path / "p").exit_code == 2
    assert cli("compare", slow, fast).exit_code == 2
    assert cli("plot", slow, fast, "--out", tmp_path / "p", "--allow-different").exit_code == 0
    both = cli("compare", slow, fast, "--allow-different", "--plot", tmp_path / "c")
    assert both.exit_code == 0, both.stderr
    assert (tmp_path / "c" / "torques.png").exists()


# -- figures a paper can use ------------------------------------------------------------------------------------


def test_a_perturbation_a_rounding_error_outside_the_bound_gets_no_mark(tmp_path):
    """The true perturbation 1e-13 N·m above the upper bound (a vertex plant): the metric says sound, the
    plot agrees — no "outside the bound" mark (it used a strict comparison before)."""
    from robctl.metrics import bound_metrics, inside_bound

    series = smooth_series()
    true = np.column_stack([np.sin(3 * series["time"]), np.cos(series["time"])])
    series.update({"perturbation/true": true + 1e-13, "perturbation/lower": true - 1.0, "perturbation/upper": true})
    run = synthetic_run(tmp_path / "vertex.h5", series)
    s = run.series
    assert (
        bound_metrics(s["perturbation/true"], s["perturbation/lower"], s["perturbation/upper"])["bound_soundness"]
        == 1.0
    )
    assert inside_bound(s["perturbation/true"], s["perturbation/lower"], s["perturbation/upper"]).all()
    fig = bound_figure(run, "ia_pb")
    for ax in fig.axes:
        assert "outside the bound" not in [line.get_label() for line in ax.get_lines()]
    assert "sound on 100% of samples" in fig.axes[0].get_title()
    # a real violation is still marked, by the same function
    series["perturbation/true"] = true + 1e-3
    marked = bound_figure(synthetic_run(tmp_path / "outside.h5", series), "ia_pb")
    assert "outside the bound" in [line.get_label() for line in marked.axes[0].get_lines()]


def test_a_label_has_one_colour_in_every_figure_and_medians_are_neutral(tmp_path):
    from matplotlib.colors import to_hex

    from robctl.plots import MEDIAN_COLOR, PALETTE, campaign_figure, label_styles, run_figures

    runs = [
        synthetic_run(tmp_path / f"{name}.h5", smooth_series(scale=k + 1.0), controller=name)
        for k, name in enumerate(["r_alpha", "ia_pb", "pd"])
    ]
    styles = label_styles(["r_alpha", "ia_pb", "pd"])
    assert [s.color for s in styles.values()] == list(PALETTE[:3])
    assert label_styles(["x"] * 3 + [f"c{k}" for k in range(8)])["c7"].linestyle == "--"  # 8th label: 2nd round
    seen = {}
    for _stem, _, make in run_figures(runs, ["r_alpha", "ia_pb", "pd"]):
        for ax in make().axes:
            for line in ax.get_lines():
                if line.get_label() in styles:
                    seen.setdefault(line.get_label(), set()).add(to_hex(line.get_color()))
    assert seen == {name: {style.color.lower()} for name, style in styles.items()}
    rows = [{"group": g, "status": "ok", "rms_error_rad": v} for g in ("ia_pb", "pd") for v in (0.1, 0.2, 0.3)]
    fig = campaign_figure(rows, [("rms_error_rad", "RMS ‖e‖", "rad")], kind="box")
    ax = fig.axes[0]
    dots = [line for line in ax.get_lines() if line.get_marker() == "."]
    assert [to_hex(d.get_color()) for d in dots] == [PALETTE[0].lower(), PALETTE[1].lower()]
    medians = [line for line in ax.get_lines() if line.get_gid() == "median"]
    assert len(medians) == 2 and all(to_hex(m.get_color()) == to_hex(MEDIAN_COLOR) for m in medians)


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_long_joint_names_are_not_clipped(tmp_path):
    """UR5's joint names on six 1.5 in panels: every y label lies inside the figure and is no taller than
    its panel (constrained layout, `fit_ylabel`)."""
    names = [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ]
    run = synthetic_run(tmp_path / "ur5.h5", smooth_series(n=6), joint_names=names)
    for fig in (tracking_error_figure([run], ["ia_pb"]), torque_figure([run], ["ia_pb"])):
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        page = fig.bbox
        for ax in fig.axes:
            box = ax.yaxis.label.get_window_extent(renderer)
            assert page.x0 <= box.x0 and box.x1 <= page.x1 and page.y0 <= box.y0 and box.y1 <= page.y1
            assert box.height <= ax.get_window_extent(renderer).height * 1.001, ax.get_ylabel()
        assert any("shoulder_pan_joint" in ax.get_ylabel() for ax in fig.axes)


def test_chattering_trace_is_an_envelope_and_a_diverged_spike_is_clipped(tmp_path):
    rows = 6000
    smooth = smooth_series(rows=rows)
    chatter = smooth_series(rows=rows)
    chatter["tau"] = chatter["tau"] + 5.0 * (-1.0) ** np.arange(rows)[:, None]  # bang-bang on a cosine
    spike = smooth_series(rows=rows)
    spike["tau"] = spike["tau"].copy()
    spike["tau"][3000:, :] = 3e4
    runs = [
        synthetic_run(tmp_path / "smooth.h5", smooth, controller="ia_pb"),
        synthetic_run(tmp_path / "chatter.h5", chatter, controller="r_alpha"),
        synthetic_run(tmp_path / "spike.h5", spike, status="diverged", controller="pd", summary={"diverged_at_s": 3.0}),
    ]
    fig = torque_figure(runs, ["ia_pb", "r_alpha", "pd"])
    ax = fig.axes[0]
    envelopes = [c for c in ax.collections if c.get_gid() == "envelope"]
    assert len(envelopes) == 1  # r_alpha's, not ia_pb's
    means = [line for line in ax.get_lines() if line.get_gid() == "envelope-mean"]
    assert [m.get_label() for m in means] == ["r_alpha"] and len(means[0].get_xdata()) < rows / 4
    x, mean = means[0].get_xdata(), means[0].get_ydata()
    assert abs(np.mean(mean) - np.mean(np.cos(x))) < 0.05 and np.all(np.abs(mean - np.cos(x)) < 1.0)
    (top,) = [p for p in envelopes[0].get_paths()]
    assert top.vertices[:, 1].max() == pytest.approx(6.0, abs=0.01)  # max of cos + 5
    smooth_line = [line for line in ax.get_lines() if line.get_label() == "ia_pb"]
    assert len(smooth_line) == 1 and smooth_line[0].get_gid() is None
    low, high = ax.get_ylim()
    assert high < 100  # from the runs that did not diverge
    clip = [line for line in ax.get_lines() if line.get_gid() == "diverged-clip"]
    assert len(clip) == 1 and clip[0].get_xdata()[0] == pytest.approx(3.0) and clip[0].get_ydata()[0] == high
    assert "band: min–max of a chattering trace" in [t.get_text() for t in ax.get_legend().get_texts()]


def test_epsilon_band_settle_time_torque_limits_references_and_ultimate_bound(tmp_path):
    from robctl.plots import joint_figure, ultimate_figure

    series = smooth_series()
    tau = series["tau"] * 20.0
    saturated = np.abs(tau) >= 15.0
    series["tau"] = np.clip(tau, -15.0, 15.0)
    series["saturated"] = saturated
    series["controller/r_norm"] = np.exp(-series["time"])[:, None]
    run = synthetic_run(
        tmp_path / "sat.h5",
        series,
        summary={
            "epsilon_rad": 0.02,
            "settle_time_s": 0.3,
            "ultimate_signal": "r_norm",
            "ultimate_bound": 0.9,
            "ultimate_unit": "rad/s",
        },
    )
    fig = tracking_error_figure([run], ["ia_pb"])
    (band,) = [p for p in fig.axes[0].patches if p.get_gid() == "epsilon-band"]
    assert band.get_path().get_extents(band.get_transform()).height > 0
    settle = [line for ax in fig.axes for line in ax.get_lines() if line.get_gid() == "settle-time"]
    assert len(settle) == 3 and all(line.get_xdata()[0] == 0.3 for line in settle)
    assert "ε = 0.02 rad" in [t.get_text() for t in fig.axes[0].texts]
    torques = torque_figure([run], ["ia_pb"])
    for ax in torques.axes:
        limits = sorted(line.get_ydata()[0] for line in ax.get_lines() if line.get_linestyle() == "--")
        assert limits == [-15.0, 15.0]
        (strip,) = [c for c in ax.collections if c.get_gid() == "saturated"]
    joints = joint_figure([run], ["ia_pb"])
    ref = [line for line in joints.axes[1].get_lines() if line.get_label() == "q_des (reference)"]
    np.testing.assert_array_equal(ref[0].get_ydata(), series["q_des"][:, 1])
    ultimate = ultimate_figure([run], ["ia_pb"])
    labels = {line.get_label(): line for line in ultimate.axes[0].get_lines()}
    assert labels["ia_pb: ultimate bound 0.9"].get_ydata()[0] == 0.9
    assert labels["ia_pb: ultimate bound 0.9"].get_xdata()[0] == 0.3
    np.testing.assert_array_equal(labels["ia_pb: r_norm"].get_ydata(), series["controller/r_norm"][:, 0])
    assert ultimate.axes[0].get_ylabel() == "bounded signal [rad/s]"


@pytest.mark.slow  # long: closed-loop runs or figures (over a second)
def test_paper_pdf_is_a_column_wide_and_its_text_is_text(cli, tmp_path):
    import re

    run = bounding_run(tmp_path / "ia_pb.h5")
    result = cli("plot", run, "--out", tmp_path / "paper", "--style", "paper", "--format", "pdf")
    assert result.exit_code == 0, result.stderr
    pdf = (tmp_path / "paper" / "tracking_error.pdf").read_bytes()
    (box,) = set(re.findall(rb"/MediaBox \[ *([0-9. ]+?) *\]", pdf))
    x0, y0, x1, y1 = (float(v) for v in box.split())
    assert x1 - x0 == pytest.approx(3.5 * 72)  # 3.5 in
    assert b"/CIDFontType2" in pdf and b"/Type3" not in pdf  # TrueType text (fonttype 42), not glyph paths
    svg = cli("plot", run, "--out", tmp_path / "svg", "--style", "paper", "--format", "svg", "--size", "3.5x3")
    assert svg.exit_code == 0, svg.stderr
    text = (tmp_path / "svg" / "torques.svg").read_text()
    assert "time [s]" in text and 'width="252pt"' in text and 'height="216pt"' in text
    bad = cli("plot", run, "--out", tmp_path / "bad", "--size", "wide")
    assert bad.exit_code == 2 and "--size" in bad.stderr and "Traceback" not in bad.stderr
