"""Parts of the controllers' laws that the printed-law tests' states do not reach: Slotine–Li's projection
from above, Spong's spectral ρ term.

Expected values are recomputed here: Pinocchio's regressor by linearity (`law_reference`), or by hand.
"""

from __future__ import annotations

import numpy as np
import pytest

from robctl.controllers.spong_robust import parameter_deviation_bound
from robctl.uncertainty import ParameterZonotope
from tests.helpers import STATES, arrays, close, spec_for
from tests.law_reference import controller, passivity_regressor, step


def test_slotine_li_projection_clips_an_update_that_leaves_the_box_upwards():
    """Slotine & Li (1987) with seed 004 P3, θ̂̇ = −Γ Yᵀ s, clipped to the set's interval hull: from the upper
    vertex the first updates push varied parameters above the hull, and the clip holds them at its top."""
    exp, ctrl = controller(spec_for({"kind": "slotine_li", "gamma": 0.5, "projection": True}, nominal="upper"))
    Z = exp.uncertainty.parameters
    radius = np.abs(Z.generators).sum(axis=1)
    lo, hi = Z.center - radius, Z.center + radius
    theta, Lam, above = exp.nominal.theta.copy(), np.full(2, 5.0), 0
    for t, state in zip([0.0, 0.001, 0.002], [STATES[0], STATES[1], STATES[0]]):
        q, dq, qd, dqd, ddqd, _ = arrays(state)
        v, a = dqd - Lam * (q - qd), ddqd - Lam * (dq - dqd)
        s = dq - v
        Y = passivity_regressor(exp.robot, exp.nominal.theta, q, dq, v, a)
        close(step(ctrl, t, q, dq, qd, dqd, ddqd), Y @ theta - 20.0 * s)
        close(ctrl.signals["theta_hat"], theta)
        theta = theta - exp.dt * 0.5 * (Y.T @ s)
        above += int(np.sum((theta > hi) & (radius > 0)))
        theta = np.clip(theta, lo, hi)
    assert above > 0


def test_spong_rho_takes_the_spectral_term_for_many_generators_of_equal_norm():
    """seed 002 §5 with the triangle bound of robctl/controllers/spong_robust.py: 20 orthogonal generators of
    norm 0.5 give Σ‖g_i‖ = 10 but ‖G‖₂ √k = 0.5 √20, the smaller one."""
    p, k = 26, 20
    G = np.zeros((p, k))
    G[np.arange(k), np.arange(k)] = 0.5
    center = np.linspace(1.0, 2.0, p)
    theta0 = center.copy()
    theta0[[3, 24]] += [0.3, -0.4]  # ‖c − θ0‖ = 0.5
    rho, method = parameter_deviation_bound(ParameterZonotope(center, G), theta0)
    assert method == "triangle"
    assert rho == pytest.approx(0.5 + 0.5 * np.sqrt(20), rel=1e-12)


def test_slotine_li_projection_starts_from_the_nominal_model_clipped_into_the_box():
    """θ̂(0) = θ0 clipped to the set's interval hull: a nominal model of 1.5 × the plant's parameters lies above
    it (the first command and θ̂ use the clipped vector)."""
    exp, ctrl = controller(spec_for({"kind": "slotine_li", "projection": True}, nominal=1.5))
    Z = exp.uncertainty.parameters
    radius = np.abs(Z.generators).sum(axis=1)
    theta = np.clip(exp.nominal.theta, Z.center - radius, Z.center + radius)
    assert np.any(exp.nominal.theta > Z.center + radius + 1e-9)
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[0])
    v, a = dqd - 5.0 * (q - qd), ddqd - 5.0 * (dq - dqd)
    Y = passivity_regressor(exp.robot, exp.nominal.theta, q, dq, v, a)
    close(step(ctrl, 0.0, q, dq, qd, dqd, ddqd), Y @ theta - 20.0 * (dq - v))
    close(ctrl.signals["theta_hat"], theta)
