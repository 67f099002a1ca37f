"""What the controllers refuse (exit-2 errors naming the key) and the constants they report,
recomputed independently: the non-law parts the printed-law tests leave open (mutation survivors)."""

from __future__ import annotations

import numpy as np
import pytest
from law_reference import controller, error_matrix, lyapunov
from test_printed_laws import STATES, arrays, close, spec_for, step

from robctl.errors import SpecError

SMALL = {"payload": {"link": "tool", "mass": [0.0, 0.3]}}


def refused(ctrl: dict, match: str, path: str, **overrides) -> None:
    with pytest.raises(SpecError, match=match) as err:
        controller(spec_for(ctrl, nominal="center", uncertainty=SMALL, **overrides))
    assert err.value.path == path, err.value.path


@pytest.mark.parametrize("kind", ["ia_id", "classical_robust"])
def test_lyapunov_weights_two_n_values_or_two_blocks(kind):
    """Q of seed 001 eq. (13): [q_e, q_ė] for the two blocks, or its 2n diagonal entries."""
    extra = {"samples": 200} if kind == "classical_robust" else {}
    weights = [10.0, 4.0, 1.0, 2.0]
    _, ctrl = controller(spec_for({"kind": kind, "q_weights": weights, **extra}, nominal="center",
                                    uncertainty=SMALL))
    P = lyapunov(error_matrix(np.full(2, 225.0), np.full(2, 19.5)), np.diag(weights))
    q, dq, qd, dqd, ddqd, _ = arrays(STATES[0])
    z = P[2:, :2] @ (qd - q) + P[2:, 2:] @ (dqd - dq)
    step(ctrl, 0.0, q, dq, qd, dqd, ddqd)
    if kind == "classical_robust":
        close(ctrl.signals["z_norm"], np.linalg.norm(z))
    else:
        c = ctrl.constants()
        eig = np.linalg.eigvalsh(P)
        close([c["P_eig_min"], c["P_eig_max"]], [eig[0], eig[-1]])
        assert c["inflate"] == 1.0
    for bad, message in (([1.0, 2.0, 3.0], r"expected 2 values \(e block, ė block\) or 4, got 3"),
                         ([1.0, 0.0], r"Q must be positive definite: weights > 0"),
                         ([1.0, 1.0, -1.0, 1.0], r"Q must be positive definite: weights > 0")):
        refused({"kind": kind, "q_weights": bad, **extra}, message, "controller.q_weights")


def test_ia_id_constants_follow_the_gains_and_the_inflation():
    _, ctrl = controller(spec_for({"kind": "ia_id", "kp": [100.0, 50.0], "kd": [30.0, 12.0], "inflate": 1.5},
                                    nominal="center", uncertainty=SMALL))
    P = lyapunov(error_matrix(np.array([100.0, 50.0]), np.array([30.0, 12.0])), np.diag([10.0, 10.0, 1.0, 1.0]))
    c = ctrl.constants()
    assert c == pytest.approx({"P_eig_min": np.linalg.eigvalsh(P)[0], "P_eig_max": np.linalg.eigvalsh(P)[-1],
                               "inflate": 1.5})
    assert set(c) == set(ctrl.constant_units)
