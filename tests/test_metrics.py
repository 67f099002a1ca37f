"""robctl.metrics on hand-made arrays: every expected value is worked out by hand in the test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robctl.metrics import (
    METRICS,
    Better,
    Campaign,
    Shown,
    bound_metrics,
    campaign_metrics,
    compared_names,
    effort_metrics,
    electrical_metrics,
    is_compared,
    shown_in_summary,
    timing_metrics,
    tracking_metrics,
    ultimate_metrics,
)

# Five samples 0.1 s apart with ‖e‖ = 5, 1, 0.5, 0.0625, 0 rad (0.0625 = 2⁻⁴, exact in binary).
TIME = np.array([0.0, 0.1, 0.2, 0.3, 0.4])
ERROR = np.array([[3.0, 4.0], [0.6, 0.8], [0.0, 0.5], [0.0, -0.0625], [0.0, 0.0]])
SQUARES = 25 + 1 + 0.25 + 0.00390625


def test_tracking_metrics_of_a_hand_made_error():
    m = tracking_metrics(TIME, ERROR, settle_time=0.2, epsilon=0.1)
    assert m["rms_error_rad"] == pytest.approx(math.sqrt(SQUARES / 5))
    assert m["max_error_rad"] == pytest.approx(5.0)
    # after settling: t = 0.2, 0.3, 0.4 s, norms 0.5, 0.0625, 0
    assert m["rms_error_settled_rad"] == pytest.approx(math.sqrt((0.25 + 0.00390625) / 3))
    assert m["max_error_settled_rad"] == pytest.approx(0.5)
    assert m["within_epsilon_settled"] == pytest.approx(2 / 3)
    assert m["final_error_rad"] == 0.0
    # last sample outside the ball is t = 0.2 s (0.5 rad): inside for good from t = 0.3 s
    assert m["time_to_epsilon_s"] == pytest.approx(0.3)
    assert (m["epsilon_rad"], m["settle_time_s"]) == (0.1, 0.2)


def test_time_to_epsilon_counts_the_ball_edge_as_outside():
    """‖e‖ = ε exactly is not inside (the ball is open): the 0.0625 rad sample at 0.3 s then counts."""
    m = tracking_metrics(TIME, ERROR, settle_time=0.2, epsilon=0.0625)
    assert m["time_to_epsilon_s"] == pytest.approx(0.4)
    assert m["within_epsilon_settled"] == pytest.approx(1 / 3)


def test_time_to_epsilon_of_a_run_always_inside_is_its_start():
    m = tracking_metrics(TIME, ERROR * 1e-3, settle_time=0.0, epsilon=0.01)
    assert m["time_to_epsilon_s"] == 0.0
    assert m["within_epsilon_settled"] == 1.0


def test_time_to_epsilon_of_a_run_that_never_settles_is_nan():
    """The last sample outside the ball: the error never stays inside, whatever came before."""
    e = ERROR[::-1]  # norms 0, 0.0625, 0.5, 1, 5: leaves the ball and ends outside
    m = tracking_metrics(TIME, e, settle_time=0.0, epsilon=0.1)
    assert math.isnan(m["time_to_epsilon_s"])
    assert m["final_error_rad"] == pytest.approx(5.0)


def test_a_settling_window_the_run_never_reached_gives_nan():
    """settle_time after the last sample: the "after settling" metrics are NaN, not the last sample's."""
    m = tracking_metrics(TIME, ERROR, settle_time=1.0, epsilon=0.1)
    for key in ("rms_error_settled_rad", "max_error_settled_rad", "within_epsilon_settled"):
        assert math.isnan(m[key]), key
    assert m["rms_error_rad"] == pytest.approx(math.sqrt(SQUARES / 5))  # the rest is there
    assert m["time_to_epsilon_s"] == pytest.approx(0.3)


def test_the_settling_window_starts_at_settle_time_inclusive():
    m = tracking_metrics(TIME, ERROR, settle_time=0.3, epsilon=0.1)
    assert m["max_error_settled_rad"] == 0.0625  # the t = 0.3 and 0.4 s samples
    assert m["within_epsilon_settled"] == 1.0


def test_metrics_of_an_empty_run_are_empty():
    empty = np.zeros((0, 2))
    assert tracking_metrics(np.zeros(0), empty, 0.0, 0.1) == {}
    assert effort_metrics(np.zeros(0), empty, empty, empty.astype(bool)) == {}
    assert electrical_metrics(np.zeros(0), empty, empty, empty) == {}
    assert bound_metrics(empty, empty, empty) == {}
    assert ultimate_metrics("r_norm", np.zeros(0), np.zeros(0), 0.0, 1.0) == {}
    assert timing_metrics(np.zeros(0), 0.0, 1.0) == {"simulated_time_s": 0.0}


def test_effort_metrics_saturation_and_chattering():
    time = np.array([0.0, 0.5, 1.0])
    tau = np.array([[1.0, -2.0], [-3.0, 0.0], [1.0, 2.0]])
    command = np.array([[0.0, 0.0], [1.0, -1.0], [0.0, 1.0]])
    saturated = np.array([[False, False], [True, True], [False, True]])
    m = effort_metrics(time, tau, command, saturated)
    np.testing.assert_allclose(m["rms_torque_Nm"], [math.sqrt(11 / 3), math.sqrt(8 / 3)])
    np.testing.assert_array_equal(m["max_torque_Nm"], [3.0, 2.0])  # |τ|: the sign does not matter
    assert m["saturation_fraction"] == pytest.approx(2 / 3)  # a row counts once, however many joints
    # total variation |1| + |-1| + |-1| + |2| = 5 N·m over 1 s
    assert m["chattering_Nm_per_s"] == pytest.approx(5.0)


def test_chattering_is_per_second_of_run():
    """The same command changes over twice the time: half the rate."""
    command = np.array([[0.0], [2.0], [0.0]])
    fast = effort_metrics(np.array([0.0, 0.5, 1.0]), command, command, np.zeros((3, 1), bool))
    slow = effort_metrics(np.array([0.0, 1.0, 2.0]), command, command, np.zeros((3, 1), bool))
    assert fast["chattering_Nm_per_s"] == pytest.approx(4.0)
    assert slow["chattering_Nm_per_s"] == pytest.approx(2.0)


def test_a_single_sample_has_no_chattering():
    m = effort_metrics(np.array([0.0]), np.array([[5.0]]), np.array([[5.0]]), np.array([[True]]))
    assert m["chattering_Nm_per_s"] == 0.0 and m["saturation_fraction"] == 1.0


def test_electrical_metrics_per_joint():
    time = np.array([0.0, 1.0, 2.0, 3.0])
    voltage = np.array([[2.0], [-2.0], [2.0], [-2.0]])
    current = np.array([[0.0], [3.0], [-4.0], [0.0]])
    m = electrical_metrics(time, voltage, voltage * 2, current)
    np.testing.assert_allclose(m["rms_voltage_V"], [2.0])
    np.testing.assert_array_equal(m["max_voltage_V"], [2.0])
    np.testing.assert_allclose(m["rms_current_A"], [math.sqrt(25 / 4)])
    np.testing.assert_array_equal(m["max_current_A"], [4.0])
    assert m["voltage_chattering_V_per_s"] == pytest.approx(3 * 8 / 3)  # of the command (2 v): 8 V per step


def test_timing_metrics_percentiles_in_microseconds():
    steps = np.arange(1, 101) * 1e-6  # 1 … 100 µs
    m = timing_metrics(steps[::-1].copy(), simulated_s=2.0, wall_s=0.5)
    assert m["step_time_median_us"] == pytest.approx(50.5)
    assert m["step_time_p99_us"] == pytest.approx(99.01)  # linear interpolation between 99 and 100 µs
    assert m["realtime_factor"] == pytest.approx(4.0)
    assert m["simulated_time_s"] == 2.0


def test_timing_metrics_of_a_run_without_wall_time_stay_finite():
    m = timing_metrics(np.array([1e-6]), simulated_s=0.001, wall_s=0.0)
    assert math.isfinite(m["realtime_factor"]) and m["realtime_factor"] > 0


def test_bound_metrics_soundness_and_conservatism_on_a_constructed_band():
    lower = np.array([[-1.0, -1.0], [-1.0, -1.0], [-2.0, -2.0], [0.0, 0.0]])
    upper = np.array([[1.0, 1.0], [1.0, 1.0], [2.0, 2.0], [4.0, 4.0]])
    true = np.array(
        [
            [0.5, -0.5],  # inside
            [1.0, -1.0],  # on the band's edges: inside
            [1.0, 2.5],  # one joint out: the sample is not sound
            [1.0, 2.0],  # inside
        ]
    )
    m = bound_metrics(true, lower, upper)
    assert m["bound_soundness"] == pytest.approx(3 / 4)
    # width / (2|true| + 1e-6): 2/1, 2/1, 2/2, 2/2, 4/2, 4/5, 4/2, 4/4 → sorted median (1 + 2)/2 ≈ 1.5
    ratios = [2 / 1, 2 / 1, 2 / 2, 2 / 2, 4 / 2, 4 / 5, 4 / 2, 4 / 4]
    assert m["bound_conservatism"] == pytest.approx(np.median(ratios), rel=1e-5)
    assert m["bound_conservatism"] == pytest.approx(1.5, rel=1e-5)
    assert m["bound_width_median_Nm"] == pytest.approx(3.0)  # widths 2, 2, 2, 2, 4, 4, 4, 4


def test_bound_soundness_allows_rounding_but_not_a_real_miss():
    lower, upper = np.array([[-1.0]]), np.array([[1.0]])
    assert bound_metrics(np.array([[1.0 + 1e-12]]), lower, upper)["bound_soundness"] == 1.0  # rounding
    assert bound_metrics(np.array([[1.0 + 1e-6]]), lower, upper)["bound_soundness"] == 0.0
    assert bound_metrics(np.array([[-1.0 - 1e-6]]), lower, upper)["bound_soundness"] == 0.0


def test_ultimate_metrics_compare_the_settled_maximum_with_the_bound():
    signal = np.array([9.0, 3.0, 0.4, 0.6, 0.5])
    m = ultimate_metrics("r_norm", TIME, signal, settle_time=0.2, bound=0.7)
    assert m["ultimate_signal"] == "r_norm"
    assert m["ultimate_bound"] == 0.7 and m["ultimate_observed"] == 0.6
    assert m["ultimate_within_bound"] is True
    assert ultimate_metrics("r_norm", TIME, signal, 0.2, 0.55)["ultimate_within_bound"] is False
    assert ultimate_metrics("r_norm", TIME, signal, 0.1, 0.7)["ultimate_within_bound"] is False  # 3.0 counts


def test_ultimate_metrics_of_an_unreached_window_are_nan():
    m = ultimate_metrics("r_norm", TIME, np.ones(5), settle_time=5.0, bound=2.0)
    assert math.isnan(m["ultimate_observed"]) and math.isnan(m["ultimate_within_bound"])
    assert m["ultimate_bound"] == 2.0


def test_every_metric_has_its_display_info():
    """Tables and `robctl compare` label metrics from the registry METRICS: no metric without an entry."""
    t, x = TIME, ERROR
    produced = {
        **tracking_metrics(t, x, 0.2, 0.1),
        **effort_metrics(t, x, x, x > 1),
        **electrical_metrics(t, x, x, x),
        **timing_metrics(t, 1.0, 1.0),
        **bound_metrics(x, x - 1, x + 1),
    }
    for key in ("ultimate_signal", "ultimate_bound", "ultimate_observed", "ultimate_within_bound"):
        assert key in ultimate_metrics("r", t, x[:, 0], 0.0, 1.0)
        produced[key] = None
    missing = sorted(set(produced) - set(METRICS))
    assert not missing


def test_the_registry_says_where_each_entry_is_shown():
    """One registry: the summary table hides what compare hides, and compare also leaves out descriptions."""
    for key in ("status", "controller", "plant_in_set", "ultimate_unit"):
        assert not shown_in_summary(key) and not is_compared(key)
    assert shown_in_summary("bound_method") and not is_compared("bound_method")  # a description of the run
    assert "bound_method" not in compared_names() and "rms_error_rad" in compared_names()
    assert shown_in_summary("a_plugin_metric") and is_compared("a_plugin_metric")  # unknown keys are rows
    assert all(key == info.key for key, info in METRICS.items())


def test_the_registry_says_which_way_is_better():
    assert METRICS["rms_error_rad"].better is Better.LOWER and METRICS["rms_error_rad"].lower_is_better
    assert METRICS["bound_soundness"].better is Better.HIGHER and not METRICS["bound_soundness"].lower_is_better
    for key in ("epsilon_rad", "settle_time_s", "bound_method", "ultimate_signal"):  # settings and texts
        assert not METRICS[key].ranked
    assert {str(b) for b in Better} == {"lower", "higher", "none"}
    assert {f"{s}" for s in Shown} == {"row", "summary", "hidden"}


def test_campaign_metrics_come_from_the_registry_in_their_orders():
    """Statistics in registry order (campaign.json's), the campaign table and plot in campaign order."""
    stats = [m.key for m in campaign_metrics(Campaign.STATS)]
    assert stats == [
        "rms_error_rad",
        "max_error_rad",
        "max_error_settled_rad",
        "final_error_rad",
        "max_torque_Nm",
        "chattering_Nm_per_s",
        "bound_soundness",
        "bound_conservatism",
    ]
    table = [(m.key, m.short_label) for m in campaign_metrics(Campaign.TABLE)]
    assert table[:3] == [
        ("rms_error_rad", "RMS ‖e‖"),
        ("max_error_settled_rad", "max ‖e‖ after settling"),
        ("max_error_rad", "max ‖e‖"),
    ]
    assert ("max_torque_Nm", "max |τ| (worst joint)") in table and "final_error_rad" not in dict(table)
    assert [m.key for m in campaign_metrics(Campaign.PLOT)] == [k for k, _ in table[:3]]


def test_every_user_of_metric_lists_reads_the_registry():
    """The campaign table, the plot panels and the aggregated metrics are the registry's, labels included."""
    from robctl.campaign import AGGREGATE_METRICS
    from robctl.cli.run import CAMPAIGN_METRICS as TABLE
    from robctl.plots import CAMPAIGN_METRICS as PANELS

    assert AGGREGATE_METRICS == tuple(m.key for m in campaign_metrics(Campaign.STATS))
    for key, label, unit in [*TABLE, *PANELS]:
        assert (label, unit) == (METRICS[key].short_label, METRICS[key].unit)
