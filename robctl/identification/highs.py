"""HiGHS for the conformance problem: the working-set LP, the solver's status, its version.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C,
Remark 5: the 1-norm conformance problem is an LP, solved globally. The
rows and the cost are those of `robctl.identification.conformance` in normalised
units (its ``_Scaled``); this module only holds them in a HiGHS model
(`_Highs`: variables, the prior's rows, eq.-(36) rows added round by round,
warm-started re-solves), reads HiGHS's model status (`_check_status`: an
infeasible prior is a user error, `robctl.errors.SpecError`) and names the
solver's version for the identification report.

highspy is imported when a solver is built (`_new_highs`), so that loading
a spec (`robctl.identification.spec`) never loads the solver.
"""

from __future__ import annotations

import functools
import os
import sys
from typing import Any

import numpy as np

from ..errors import SpecError

FEASIBILITY_TOL = 1e-9
"""HiGHS primal/dual feasibility tolerance (normalised units)."""


class _Highs:
    """The HiGHS LP of the working set: variables x, prior rows, eq.-(36) rows added in rounds."""

    def __init__(self, scaled: Any, cost: np.ndarray, time_limit_s: float | None, rescale: bool) -> None:
        """The LP of ``scaled``'s prior rows and linear ``cost``, no eq.-(36) row yet.

        Parameters
        ----------
        scaled : robctl.identification.conformance._Scaled
            The normalised problem: ``nvar``, ``k``, ``n`` and its ``prior_rows()``.
        cost : ndarray, shape (nvar,)
            Linear cost on x (normalised units).
        time_limit_s : float, optional
            HiGHS time limit per solve, s.
        rescale : bool
            Keep HiGHS's own scaling (off: the rows are normalised already).
        """
        import highspy

        self.highspy = highspy
        self.nvar = scaled.nvar
        self.h = h = _new_highs()
        for option in ("primal_feasibility_tolerance", "dual_feasibility_tolerance"):
            self.option(option, FEASIBILITY_TOL)
        if time_limit_s is not None:
            self.option("time_limit", float(time_limit_s))
        inf = highspy.kHighsInf
        k, n = scaled.k, scaled.n
        lower = np.r_[np.full(k, -inf), np.zeros(k), np.full(n, -inf), np.zeros(n)]
        h.addVars(scaled.nvar, lower, np.full(scaled.nvar, inf))
        self.option("presolve", "off")  # re-solves start from the previous basis
        if not rescale:  # the rows are normalised already (`_Scaled`)
            self.option("simplex_scale_strategy", 0)
        self.set_cost(cost)
        for lo, hi, cols, vals in scaled.prior_rows():
            h.addRow(float(lo), float(hi), cols.size, cols, vals)  # highspy.kHighsInf is np.inf
        self.n_prior = h.getNumRow()

    def option(self, name: str, value: Any) -> None:
        """Set a HiGHS option; HiGHS answers an unknown name or a bad value with a status, not an exception."""
        if self.h.setOptionValue(name, value) != self.highspy.HighsStatus.kOk:
            raise RuntimeError(f"HiGHS refused the option {name} = {value!r}")

    def add(self, lower: np.ndarray, starts: np.ndarray, index: np.ndarray, values: np.ndarray) -> None:
        """Add rows ``lower ≤ a·x``."""
        inf = self.highspy.kHighsInf
        self.h.addRows(lower.size, lower, np.full(lower.size, inf), values.size, starts, index, values)

    def set_cost(self, cost: np.ndarray) -> None:
        """Replace the linear cost (n_var,)."""
        self.h.changeColsCost(self.nvar, np.arange(self.nvar, dtype=np.int32), np.asarray(cost, dtype=float))

    def solve(self, primal: bool = False) -> tuple[str, np.ndarray]:
        """Run HiGHS from the current basis: dual simplex after adding rows, primal after a cost change."""
        h = self.h
        self.option("simplex_strategy", 4 if primal else 1)
        h.run()
        return h.modelStatusToString(h.getModelStatus()), np.array(h.getSolution().col_value)

    @property
    def n_rows(self) -> int:
        """Rows of eq. (36) in the model."""
        return self.h.getNumRow() - self.n_prior


def _new_highs() -> Any:
    """A silent ``highspy.Highs``; its one-time banner (C-level stdout) goes to /dev/null."""
    import highspy

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            h = highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
    h.silent()
    return h


def highs_version() -> str:
    """HiGHS's version, ``major.minor.patch``."""
    import highspy

    return f"{highspy.HIGHS_VERSION_MAJOR}.{highspy.HIGHS_VERSION_MINOR}.{highspy.HIGHS_VERSION_PATCH}"


@functools.cache
def _model_statuses() -> dict[str, Any]:
    """HiGHS's text of each `highspy.HighsModelStatus` (what `_Highs.solve` reports) → the status."""
    import highspy

    h = _new_highs()
    return {h.modelStatusToString(s): s for s in highspy.HighsModelStatus.__members__.values()}


def _check_status(status: Any) -> bool:
    """True when optimal, False at a time or iteration limit; raises otherwise (infeasible: a user error).

    Parameters
    ----------
    status : highspy.HighsModelStatus or str
        The model status, or HiGHS's text of it (``modelStatusToString``, as `_Highs.solve` returns it);
        compared as `highspy.HighsModelStatus` values.

    Returns
    -------
    bool
        True for ``kOptimal``, False for ``kTimeLimit`` and ``kIterationLimit``.

    Raises
    ------
    SpecError
        ``kInfeasible`` or ``kUnboundedOrInfeasible``: the prior admits no conformant set.
    RuntimeError
        Any other status (or a text HiGHS does not give).
    """
    import highspy

    model = highspy.HighsModelStatus
    code = status if isinstance(status, model) else _model_statuses().get(status)
    if code in (model.kInfeasible, model.kUnboundedOrInfeasible):
        raise SpecError(
            "infeasible prior: no parameter set inside the prior bounds (and disturbance bound) "
            "contains every measured torque; widen the prior or allow a disturbance",
            path="structure",
        )
    if code in (model.kTimeLimit, model.kIterationLimit):
        return False
    if code != model.kOptimal:
        raise RuntimeError(f"HiGHS did not solve the identification problem (status: {status})")
    return True
