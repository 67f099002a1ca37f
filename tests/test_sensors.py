"""robctl.sensors: velocity estimators, quantisation, noise draws and hidden channels on known signals."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from robctl.sensors import Sensors, SensorSpec, VelocityEstimator

DT = 0.25  # with positions k/2 rad, every finite difference is exactly 2 rad/s in binary


def _sensors(
    n: int = 2, seed: int = 0, motors: bool = False, measures=("q", "dq", "tau", "current"), **spec
) -> Sensors:
    return Sensors(SensorSpec(dt=DT, **spec), n, np.random.default_rng(seed), motors, measures)


def _velocities(sensors: Sensors, positions: np.ndarray, dq0: np.ndarray) -> np.ndarray:
    """Measured q̇ of each row of ``positions`` (true q̇ given as 0: estimators must not read it)."""
    sensors.reset(positions[0], dq0)
    zero = np.zeros(positions.shape[1])
    return np.array([sensors.measure(q, zero, zero).dq.copy() for q in positions])


def test_exact_velocity_is_the_true_velocity():
    s = _sensors()
    s.reset(np.zeros(2), np.zeros(2))
    dq = np.array([0.3, -1.7])
    m = s.measure(np.array([0.1, 0.2]), dq, np.zeros(2))
    np.testing.assert_array_equal(m.dq, dq)
    dq[0] = 99.0  # the measurement is a copy
    assert m.dq[0] == 0.3


def test_finite_difference_of_a_ramp():
    """q = k/2 rad at dt = 0.25 s: 2 rad/s from the second sample; the first is the initial velocity."""
    positions = np.outer(np.arange(6) / 2, [1.0, -1.0])
    dq = _velocities(_sensors(velocity="finite_difference"), positions, dq0=np.array([0.5, 0.25]))
    np.testing.assert_array_equal(dq[0], [0.5, 0.25])
    np.testing.assert_array_equal(dq[1:], np.tile([2.0, -2.0], (5, 1)))


def test_finite_difference_of_a_sine_is_the_backward_difference():
    dt = 1e-3
    t = np.arange(50) * dt
    q = np.sin(3 * t)[:, None]
    s = Sensors(SensorSpec(dt=dt, velocity="finite_difference"), 1, np.random.default_rng(0))
    s.reset(q[0], np.array([3.0]))
    dq = np.array([s.measure(qk, np.zeros(1), np.zeros(1)).dq[0] for qk in q])
    np.testing.assert_allclose(dq[1:], np.diff(q[:, 0]) / dt, rtol=1e-12)
    np.testing.assert_allclose(dq[1:], 3 * np.cos(3 * (t[1:] - dt / 2)), rtol=1e-5)  # centred at t - dt/2


def test_moving_average_ramps_up_over_its_window():
    """window 3 from rest: 0, 2/3, 4/3, then 2 rad/s (the mean of the last three differences)."""
    positions = np.arange(7)[:, None] / 2
    s = _sensors(n=1, velocity={"kind": "moving_average", "window": 3})
    dq = _velocities(s, positions, dq0=np.zeros(1))[:, 0]
    np.testing.assert_allclose(dq, [0.0, 2 / 3, 4 / 3, 2.0, 2.0, 2.0, 2.0], rtol=1e-15)


def test_moving_average_forgets_old_differences():
    """A step of 1 rad at sample 3 shows in exactly `window` estimates, as 1/(window dt)."""
    positions = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 1.0, 1.0])[:, None]
    s = _sensors(n=1, velocity={"kind": "moving_average", "window": 2})
    dq = _velocities(s, positions, dq0=np.zeros(1))[:, 0]
    np.testing.assert_allclose(dq, [0, 0, 0, 2.0, 2.0, 0, 0, 0])  # 1 rad / 0.25 s / 2


def test_quantisation_rounds_to_the_encoder_grid():
    s = _sensors(quantization=0.01)
    s.reset(np.zeros(2), np.zeros(2))
    m = s.measure(np.array([0.1234, -0.1266]), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(m.q, [0.12, -0.13], atol=1e-15)
    m = s.measure(np.array([0.0049, 0.0051]), np.zeros(2), np.zeros(2))
    np.testing.assert_allclose(m.q, [0.0, 0.01], atol=1e-15)


def test_finite_differences_of_quantised_positions_are_steps_of_resolution_over_dt():
    q = np.linspace(0.0, 0.1, 40)[:, None]  # 2.56 mrad per sample, encoder 1 mrad
    s = _sensors(n=1, quantization=1e-3, velocity="finite_difference")
    dq = _velocities(s, q, dq0=np.zeros(1))[1:, 0]
    steps = dq * DT / 1e-3
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)
    assert set(np.round(steps).astype(int)) == {2, 3}


def test_noise_is_drawn_in_the_documented_order():
    """Position, then velocity, then torque: each measurement is the truth plus the rng's next draws."""
    spec = {"position_noise": 0.1, "velocity_noise": 0.2, "torque_noise": 0.3}
    s = _sensors(seed=7, **spec)
    q, dq, tau = np.array([1.0, 2.0]), np.array([-1.0, 0.5]), np.array([3.0, -4.0])
    s.reset(q, dq)  # draws the position noise of the estimator's start
    rng = np.random.default_rng(7)
    rng.normal(0.0, 0.1, 2)
    m = s.measure(q, dq, tau)
    np.testing.assert_array_equal(m.q, q + rng.normal(0.0, 0.1, 2))
    np.testing.assert_array_equal(m.dq, dq + rng.normal(0.0, 0.2, 2))
    np.testing.assert_array_equal(m.tau, tau + rng.normal(0.0, 0.3, 2))


def test_noise_statistics_with_a_fixed_seed():
    n, samples, sigma = 3, 4000, 0.05
    s = _sensors(n=n, seed=11, position_noise=sigma, torque_noise=2 * sigma)
    s.reset(np.zeros(n), np.zeros(n))
    q_err = np.array([s.measure(np.full(n, 1.0), np.zeros(n), np.zeros(n)).q - 1.0 for _ in range(samples)])
    assert abs(q_err.mean()) < 4 * sigma / np.sqrt(q_err.size)
    assert q_err.std() == pytest.approx(sigma, rel=0.03)
    assert abs(np.corrcoef(q_err[:, 0], q_err[:, 1])[0, 1]) < 0.1  # joints independent
    again = _sensors(n=n, seed=11, position_noise=sigma, torque_noise=2 * sigma)
    again.reset(np.zeros(n), np.zeros(n))
    first = again.measure(np.full(n, 1.0), np.zeros(n), np.zeros(n)).q - 1.0
    np.testing.assert_array_equal(first, q_err[0])  # same seed, same noise


def test_ideal_sensors_draw_nothing():
    s = _sensors(seed=3)
    s.reset(np.zeros(2), np.zeros(2))
    m = s.measure(np.array([0.1, 0.2]), np.array([1.0, 2.0]), np.array([3.0, 4.0]))
    np.testing.assert_array_equal(np.concatenate([m.q, m.dq, m.tau]), [0.1, 0.2, 1.0, 2.0, 3.0, 4.0])
    assert s.rng.normal() == np.random.default_rng(3).normal()  # the stream was not touched


def test_unmeasured_channels_are_nan():
    s = _sensors(measures=("q",))
    s.reset(np.zeros(2), np.zeros(2))
    m = s.measure(np.ones(2), np.ones(2), np.ones(2))
    np.testing.assert_array_equal(m.q, [1.0, 1.0])
    assert np.isnan(m.dq).all() and np.isnan(m.tau).all()
    assert m.current is None  # a torque-driven robot has no current channel


def test_armature_current_is_measured_only_on_motor_robots_that_read_it():
    read = _sensors(motors=True, measures=("q", "current"), current_noise=0.0)
    read.reset(np.zeros(2), np.zeros(2))
    m = read.measure(np.zeros(2), np.zeros(2), np.zeros(2), np.array([0.5, -0.5]))
    np.testing.assert_array_equal(m.current, [0.5, -0.5])
    assert np.isnan(m.dq).all()
    hidden = _sensors(motors=True, measures=("q", "dq"))
    hidden.reset(np.zeros(2), np.zeros(2))
    assert np.isnan(hidden.measure(np.zeros(2), np.zeros(2), np.zeros(2), np.ones(2)).current).all()


def test_hidden_channels_still_draw_their_noise():
    """A controller that reads only q sees the same position noise as one that reads everything."""
    spec = {"position_noise": 0.1, "velocity_noise": 0.2, "torque_noise": 0.3, "current_noise": 0.4}
    full = _sensors(seed=5, motors=True, **spec)
    only_q = _sensors(seed=5, motors=True, measures=("q",), **spec)
    for s in (full, only_q):
        s.reset(np.zeros(2), np.zeros(2))
    for _ in range(5):
        a = full.measure(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
        b = only_q.measure(np.zeros(2), np.zeros(2), np.zeros(2), np.zeros(2))
        np.testing.assert_array_equal(a.q, b.q)
    assert np.isnan(b.dq).all() and np.isnan(b.tau).all() and np.isnan(b.current).all()


def test_the_measurement_is_one_buffer_refilled_in_place():
    s = _sensors()
    s.reset(np.zeros(2), np.zeros(2))
    first = s.measure(np.zeros(2), np.zeros(2), np.zeros(2))
    second = s.measure(np.ones(2), np.ones(2), np.ones(2))
    assert first is second and first.q is second.q
    np.testing.assert_array_equal(first.q, [1.0, 1.0])


def test_reset_restarts_the_estimators():
    s = _sensors(n=1, velocity={"kind": "moving_average", "window": 2})
    ramp = np.arange(5)[:, None] / 2
    once = _velocities(s, ramp, np.zeros(1))
    twice = _velocities(s, ramp, np.zeros(1))
    np.testing.assert_array_equal(once, twice)


def test_velocity_setting_accepts_a_name_or_a_model():
    assert SensorSpec(velocity="moving_average").velocity_estimator == VelocityEstimator(
        kind="moving_average", window=5
    )
    assert SensorSpec(velocity={"kind": "moving_average", "window": 2}).velocity_estimator.window == 2
    assert SensorSpec().velocity_estimator.kind == "exact"
    for bad in (
        {"dt": 0.0},
        {"position_noise": -1.0},
        {"velocity": {"kind": "moving_average", "window": 0}},
        {"velocity": "kalman"},
    ):
        with pytest.raises(ValidationError):
            SensorSpec(**bad)
