"""Seed 004 (004_7707b4f7c75821ae.txt) §III-A adaptive backstepping over several samples, recomputed independently.

tests/controllers/test_printed_laws.py checks the first sample of
`robctl.controllers.rled_adaptive_backstepping`; here four samples of a two-joint motor robot
(planar2 with geared DC motors, k = 5 parameter generators, a nominal model off the set's centre)
pin the observer, the adaptation laws (15), (16), (17) and the projections that follow them. The
expected values come from the seed's equations as the module docstring reconstructs them,
evaluated with Pinocchio's joint-torque regressor (`law_reference.joint_torque_regressor`), its
time derivative by Richardson-extrapolated central differences, the observer by quadrature, and
the bounds from the numbers written in the spec below; no robctl code beyond building the
experiment (θ0, G and the nominal motors come from the experiment).
"""

from __future__ import annotations

import numpy as np
import pytest

from robctl.errors import SpecError
from tests.helpers import motor_planar2, small_spec
from tests.law_reference import controller, joint_torque_regressor, ramp_observer_step, step

# the motor box (per joint [lo, hi]) and the nominal coefficients: parameter generators
# (payload, viscous ×2, armature ×2), then the motor ones (R ×2, L ×2, K_B ×2, K_T ×2)
MOTORS = {
    "R": [[1.8, 2.2], [2.7, 3.3]],
    "L": [[0.018, 0.022], [0.027, 0.033]],
    "K_B": [[0.09, 0.11], [0.07, 0.09]],
    "K_T": [[0.09, 0.11], [0.08, 0.10]],
}
UNCERTAINTY = {
    "payload": {"link": "tool", "mass": [0.0, 2.0]},
    "friction": {"viscous": [[0.4, 0.6], [0.2, 0.4]], "armature": [[0.04, 0.06], [0.01, 0.03]]},
    "motors": MOTORS,
}
DELTA0 = [0.3, -0.5, 0.2, 0.6, -0.9]
MOTOR_DELTA0 = [0.5, -0.5, 0.25, -0.25, 0.4, -0.2, -0.6, 0.3]
GEAR = np.array([50.0, 30.0])  # tests/conftest.py motor_planar2

# (q, q_d, q̇_d, q̈_d, q⃛_d, I) at t = 0, dt, 2 dt, 3 dt: errors of both signs, both joints moving
STATES = [
    ([0.32, -0.41], [0.30, -0.45], [0.9, -0.6], [-1.3, 2.1], [0.7, -0.4], [0.7, -1.2]),
    ([0.35, -0.43], [0.30, -0.44], [0.8, -0.5], [-1.1, 1.9], [0.6, -0.5], [0.9, -1.0]),
    ([0.29, -0.40], [0.31, -0.44], [0.7, -0.4], [-0.9, 1.7], [0.5, -0.6], [0.4, -1.5]),
    ([0.27, -0.49], [0.31, -0.43], [0.6, -0.3], [-0.7, 1.5], [0.4, -0.7], [1.2, -0.6]),
]


def motor_spec(tmp_path, gains: dict, uncertainty=UNCERTAINTY, nominal=None) -> dict:
    if nominal is None:
        nominal = {"delta": DELTA0 + (MOTOR_DELTA0 if "motors" in uncertainty else [])}
    return small_spec(
        robot=str(motor_planar2(tmp_path)),
        uncertainty=uncertainty,
        nominal=nominal,
        plant="upper",
        controller={"kind": "rled_adaptive_backstepping", **gains},
    )


def regressor_rate(robot, qd, dqd, ddqd, dddqd) -> np.ndarray:
    """d/dt Y(q_d, q̇_d, q̈_d) along (q̇_d, q̈_d, q⃛_d): Richardson of central differences, error O(h⁴)."""

    def central(h):
        plus = joint_torque_regressor(robot, qd + h * dqd, dqd + h * ddqd, ddqd + h * dddqd)
        minus = joint_torque_regressor(robot, qd - h * dqd, dqd - h * ddqd, ddqd - h * dddqd)
        return (plus - minus) / (2 * h)

    return (4 * central(5e-4) - central(1e-3)) / 3


class Reference:
    """Seed 004 eq. (9)-(19) (robctl's reconstruction, module docstring), one sample at a time.

    ``box`` is (lower, upper) of [R, K_B, K_T, L] per joint, motor side; ``delta_box`` the
    coefficient box of δ measured from θ0 (the set is δ ∈ [−1 − δ0, 1 − δ0]).
    """

    def __init__(self, exp, gains, box, delta_box, projection):
        self.exp, self.projection = exp, projection
        self.n, self.dt = exp.robot.n, exp.dt
        self.theta0, self.G = exp.nominal.theta, exp.uncertainty.parameters.generators
        k = self.G.shape[1]
        self.p, self.k0, self.k1, self.k2 = (np.full(self.n, float(gains[key])) for key in ("p", "k0", "k1", "k2"))
        self.g1 = np.broadcast_to(np.asarray(gains["gamma1"], float), (k,))
        self.g2 = float(gains["gamma2"])
        self.g3 = np.broadcast_to(np.asarray(gains["gamma3"], float), (3,))
        mot = exp.nominal_motors
        (r_lo, kb_lo, kt_lo, l_lo), (r_hi, kb_hi, kt_hi, l_hi) = box
        self.t_lo, self.t_hi = 1 / (GEAR * kt_hi), 1 / (GEAR * kt_lo)  # Θ_T = 1/(N K_T)
        self.e_lo = np.concatenate([r_lo, GEAR * kb_lo, l_lo])  # Θ_E = [R, N K_B, L]
        self.e_hi = np.concatenate([r_hi, GEAR * kb_hi, l_hi])
        self.d_lo, self.d_hi = delta_box
        self.delta_hat, self.theta_t_hat = None, 1 / (GEAR * mot.K_T)
        self.theta_e = np.concatenate([mot.R, GEAR * mot.K_B, mot.L])
        self.eta = self.x1_prev = None

    def step(self, q, qd, dqd, ddqd, dddqd, current):
        n, p = self.n, self.p
        x1 = q - qd  # eq. (9)
        self.eta = (
            (p - self.k0) * x1
            if self.eta is None
            else ramp_observer_step(self.eta, self.x1_prev, x1, p, self.k0, self.dt)
        )  # eq. (18)
        self.x1_prev = x1
        x2h = self.eta + self.k0 * x1
        Y = joint_torque_regressor(self.exp.robot, qd, dqd, ddqd)
        dY = regressor_rate(self.exp.robot, qd, dqd, ddqd, dddqd)
        Yd, y0, dYd, dy0 = Y @ self.G, Y @ self.theta0, dY @ self.G, dY @ self.theta0
        psi_m = 2 * self.g1 * (Yd.T @ x1)
        if self.delta_hat is None:  # auxiliary states: the corrected estimates start nominal
            self.delta_hat = psi_m.copy()
            self.theta_t_hat = self.theta_t_hat + 2 * self.g2 * x1 * y0
        delta = self.delta_hat - psi_m
        if self.projection:
            delta = np.clip(delta, self.d_lo, self.d_hi)
            self.delta_hat = delta + psi_m
        w = y0 + Yd @ delta
        psi_t = 2 * self.g2 * x1 * w
        theta_t = self.theta_t_hat - psi_t
        clamped = np.zeros(n, bool)
        if self.projection:
            clamped = (theta_t <= self.t_lo) | (theta_t >= self.t_hi)
            theta_t = np.clip(theta_t, self.t_lo, self.t_hi)
            self.theta_t_hat = theta_t + psi_t
        i_des = theta_t * w - self.k1 * x2h  # eq. (13)
        x3 = current - i_des
        dw = dy0 + dYd @ delta + Yd @ (-self.g1 * (Yd.T @ x2h))  # ẇ_c
        dtheta_t = np.where(clamped, 0.0, -self.g2 * x2h * w)
        di = dtheta_t * w + theta_t * dw  # İ*_c
        y_emf = dqd - p * x1
        th = self.theta_e
        v = th[:n] * current + th[n : 2 * n] * y_emf + th[2 * n :] * di - self.k2 * x3  # eq. (19)
        signals = {
            "e": -x1,
            "dq_hat": dqd - p * x1 + x2h,
            "current_des": i_des,
            "current_error": x3,
            "theta_hat": self.theta0 + self.G @ delta,
            "inv_torque_constant_hat": theta_t,
            "electrical_hat": th.copy(),
        }
        self.delta_hat = self.delta_hat + self.dt * self.g1 * (
            2 * dYd.T @ x1 - 2 * Yd.T @ (p * x1) + Yd.T @ x2h
        )  # eq. (15)
        self.theta_t_hat = self.theta_t_hat + self.dt * self.g2 * ((x2h - 2 * p * x1) * w + 2 * x1 * dw)  # (16)
        y_e = np.concatenate([current, y_emf, di])
        self.theta_e = th - self.dt * np.repeat(self.g3, n) * y_e * np.tile(x3, 3)  # eq. (17)
        if self.projection:
            self.theta_e = np.clip(self.theta_e, self.e_lo, self.e_hi)
        return v, signals, clamped


def motor_box():
    """(lower, upper) of [R, K_B, K_T, L] per joint from `MOTORS`."""
    lo = [np.array(MOTORS[key])[:, 0] for key in ("R", "K_B", "K_T", "L")]
    hi = [np.array(MOTORS[key])[:, 1] for key in ("R", "K_B", "K_T", "L")]
    return lo, hi


def run_both(tmp_path, gains, projection, box, delta_box, **spec):
    exp, ctrl = controller(motor_spec(tmp_path, {**gains, "projection": projection}, **spec))
    ref = Reference(exp, gains, box, delta_box, projection)
    dt = exp.dt
    for j, state in enumerate(STATES):
        q, qd, dqd, ddqd, dddqd, current = (np.asarray(x, float) for x in state)
        command = step(ctrl, j * dt, q, [np.nan, np.nan], qd, dqd, ddqd, dddqd, current=current)
        v, signals, clamped = ref.step(q, qd, dqd, ddqd, dddqd, current)
        yield j, ctrl, command, v, signals, clamped


def assert_close(actual, expected, what):
    np.testing.assert_allclose(actual, expected, rtol=1e-8, atol=1e-9, err_msg=what)


GAINS = {
    "p": 8.0,
    "k0": 150.0,
    "k1": 0.5,
    "k2": 5.0,
    "gamma1": [40.0, 2.0, 3.0, 5.0, 1.0],
    "gamma2": 0.02,
    "gamma3": [30.0, 5.0, 2000.0],
}


@pytest.mark.parametrize("projection", [True, False])
def test_four_samples_follow_eq_13_to_19_with_their_projection(tmp_path, projection):
    """seed 004 eq. (13), (15)-(19): command and every logged signal for four samples; with projection,
    δ̌ stays in the set's coefficient box, Θ̌_T in [1/(N K_T,max), 1/(N K_T,min)] (its rate frozen where it is
    clamped) and Θ̂_E in the motor box — the gains drive each onto a bound within the four samples. δ̌'s last
    coefficient is clipped to −1 − δ0 and then to 1 − δ0: had the auxiliary δ̂ not moved with the first clip,
    the third sample would leave it inside and the command would differ."""
    delta0 = np.array(DELTA0)
    hit = {"delta": False, "theta_t": False, "theta_e": False}
    on_bound = []
    box = motor_box()
    for j, ctrl, command, v, signals, clamped in run_both(tmp_path, GAINS, projection, box, (-1 - delta0, 1 - delta0)):
        assert_close(command, v, f"voltage at sample {j}")
        for name, value in signals.items():
            assert_close(ctrl.signals[name], value, f"{name} at sample {j}")
        coefficients = np.linalg.lstsq(ctrl.G, signals["theta_hat"] - ctrl.theta0, rcond=None)[0] + delta0
        on_bound.append(np.isclose(np.abs(coefficients), 1.0))
        hit["delta"] |= bool(on_bound[-1].any())
        hit["theta_t"] |= bool(clamped.any())
        e_lo = np.concatenate([box[0][0], GEAR * box[0][1], box[0][3]])
        e_hi = np.concatenate([box[1][0], GEAR * box[1][1], box[1][3]])
        hit["theta_e"] |= bool(
            np.any(np.isclose(signals["electrical_hat"], e_lo) | np.isclose(signals["electrical_hat"], e_hi))
        )
    assert hit == {"delta": projection, "theta_t": projection, "theta_e": projection}
    assert [bool(flags[-1]) for flags in on_bound] == [False, projection, projection, projection]
    assert ctrl.signal_units["electrical_hat"] == "[ohm]*n, [V*s/rad]*n, [H]*n"
    assert ctrl.constants()["n_estimates"] == 5 + 4 * 2
    np.testing.assert_array_equal(ctrl.constants()["observer_pole_per_s"], [150.0, 150.0])


def test_without_a_motor_box_the_projection_holds_the_motor_estimates_nominal(tmp_path):
    """No ``uncertainty.motors``: the motor box is the sidecar's (nominal) point, so Θ̌_T = 1/(N K_T0) (its rate frozen)
    and Θ̂_E = [R0, N K_B0, L0] at every sample, while δ̌ still adapts (seed 004 eq. (13)-(19))."""
    uncertainty = {key: value for key, value in UNCERTAINTY.items() if key != "motors"}
    exp, _ = controller(motor_spec(tmp_path, GAINS, uncertainty=uncertainty))
    assert not exp.uncertainty.motors.radius.any()
    mot = exp.nominal_motors
    nominal_box = ([mot.R, mot.K_B, mot.K_T, mot.L],) * 2
    delta0 = np.array(DELTA0)
    for j, ctrl, command, v, signals, clamped in run_both(
        tmp_path, GAINS, True, nominal_box, (-1 - delta0, 1 - delta0), uncertainty=uncertainty
    ):
        assert_close(command, v, f"voltage at sample {j}")
        for name, value in signals.items():
            assert_close(ctrl.signals[name], value, f"{name} at sample {j}")
        assert clamped.all()
        assert_close(signals["electrical_hat"], np.concatenate([mot.R, GEAR * mot.K_B, mot.L]), "Θ̂_E")
    assert not np.allclose(signals["theta_hat"], ctrl.theta0)


def test_a_nominal_model_outside_the_set_leaves_the_mechanical_estimate_unbounded(tmp_path):
    """nominal = 0.5 θ_plant lies outside the told set: δ̌ has no box (module docstring), so it moves
    further than any coefficient box of width 2 would allow, while the motor estimates stay projected."""
    gains = {**GAINS, "gamma1": 3000.0}
    unbounded = (np.full(5, -np.inf), np.full(5, np.inf))
    moved = 0.0
    for j, ctrl, command, v, signals, _ in run_both(tmp_path, gains, True, motor_box(), unbounded, nominal=0.5):
        assert_close(command, v, f"voltage at sample {j}")
        for name, value in signals.items():
            assert_close(ctrl.signals[name], value, f"{name} at sample {j}")
        delta = np.linalg.lstsq(ctrl.G, signals["theta_hat"] - ctrl.theta0, rcond=None)[0]
        moved = max(moved, float(np.abs(delta).max()))
    assert not ctrl.ctx.uncertainty.parameters.contains(ctrl.theta0)
    assert moved > 2.0, moved


@pytest.mark.parametrize(
    "key, bad, message",
    [
        ("gamma1", [1.0, 2.0], "gamma1 needs one non-negative value or 5 (one per generator)"),
        ("gamma1", -1.0, "gamma1 needs one non-negative value or 5 (one per generator)"),
        ("gamma3", [1.0, 2.0], "gamma3 needs one non-negative value or 3 (one per motor parameter: R, K_B, L)"),
        ("gamma3", [1.0, -2.0, 3.0], "gamma3 needs one non-negative value or 3 (one per motor parameter: R, K_B, L)"),
    ],
)
def test_adaptation_gains_of_the_wrong_size_or_sign_are_refused_naming_the_key(tmp_path, key, bad, message):
    """γ1 is one value or one per generator of the told set (k = 5 here), γ3 one or three (R, K_B, L)."""
    with pytest.raises(SpecError) as err:
        controller(motor_spec(tmp_path, {key: bad}))
    assert err.value.message == message
    assert err.value.path == f"controller.{key}"
