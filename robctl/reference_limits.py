"""Does the reference stay inside the URDF's joint limits? Checked once per experiment, before any run.

A desired trajectory that leaves a joint's position range (URDF ``<limit
lower upper>``) or exceeds its velocity limit (``<limit velocity>``) asks
for a motion the robot cannot make; robctl's simulator would track it
anyway. `reference_limit_violations` finds, per joint and limit, the first
time the reference is outside and how far it goes; `robctl.experiment`
turns each into a warning (``robctl validate`` and ``robctl run`` print
them), or, with ``simulation.enforce_limits: true``, refuses the spec
(exit 2). Continuous joints and joints without a ``<limit>`` have infinite
position limits, a velocity limit of 0 or none is none
(`robctl.robots.Robot.position_limit`, `Robot.velocity_limit`). The check
is on the reference q_des, q̇_des at the controller samples, not on the
simulated motion.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .units import joint_unit


@dataclass(frozen=True)
class LimitViolation:
    """One joint's reference outside one of its limits.

    Attributes
    ----------
    joint : str
        The joint's name (URDF).
    kind : str
        ``"position"`` or ``"velocity"``.
    time_s : float
        First sample time at which the reference is outside, s.
    value : float
        The reference's value farthest past the limit (rad or m, rad/s or m/s).
    lower, upper : float
        The limit (the velocity limit is ``[-v_max, v_max]``).
    unit : str
        The unit of ``value`` and the limit at this joint.
    """

    joint: str
    kind: str
    time_s: float
    value: float
    lower: float
    upper: float
    unit: str

    def message(self) -> str:
        """One line: ``reference position of joint slide leaves its URDF limits [-0.5, 0.5] m at t = 1.2 s``."""
        what = "position" if self.kind == "position" else "velocity"
        bound = (
            f"[{self.lower:g}, {self.upper:g}] {self.unit}"
            if self.kind == "position"
            else f"|{what}| ≤ {self.upper:g} {self.unit}"
        )
        return (
            f"reference {what} of joint {self.joint} leaves its URDF limit {bound} at t = {self.time_s:g} s "
            f"(reaches {self.value:.6g} {self.unit})"
        )


def reference_limit_violations(
    joint_names: Sequence[str],
    joint_types: Sequence[str],
    time: np.ndarray,
    q: np.ndarray,
    dq: np.ndarray,
    position_limit: tuple[np.ndarray, np.ndarray],
    velocity_limit: np.ndarray,
) -> list[LimitViolation]:
    """The joints whose reference leaves their position or velocity limits, with the first time.

    Parameters
    ----------
    joint_names, joint_types : sequence of str
        Names and URDF types (``revolute``, ``continuous``, ``prismatic``), n each.
    time : ndarray, shape (N,)
        Sample times, s.
    q, dq : ndarray, shape (N, n)
        Reference position (rad or m) and velocity (rad/s or m/s).
    position_limit : tuple of ndarray, shape (n,) each
        Lower and upper position limits, ±inf where none.
    velocity_limit : ndarray, shape (n,)
        |q̇| limits, inf where none.

    Returns
    -------
    list of LimitViolation
        Position violations first, then velocity, in joint order; empty when the reference stays inside.
    """
    out: list[LimitViolation] = []
    lower, upper = (np.asarray(a, dtype=float) for a in position_limit)
    vmax = np.asarray(velocity_limit, dtype=float)
    for kind, values, lo, hi, base in (("position", q, lower, upper, "rad"), ("velocity", dq, -vmax, vmax, "rad/s")):
        outside = (values < lo) | (values > hi)
        for j in np.flatnonzero(outside.any(axis=0)):
            k = int(np.argmax(outside[:, j]))
            column = values[:, j]
            above, below = column.max() - hi[j], lo[j] - column.min()  # the farther past its limit
            worst = float(column.max()) if above >= below else float(column.min())
            out.append(
                LimitViolation(
                    str(joint_names[j]),
                    kind,
                    float(time[k]),
                    worst,
                    float(lo[j]),
                    float(hi[j]),
                    joint_unit(base, joint_types[j]),
                )
            )
    return out
