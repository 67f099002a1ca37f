"""Identification containment is computed on the fitted set, never assumed.

A solver result with a known excess is injected: the fitted disturbance
radius of joint 1 is cut by ``CUT`` N·m below the optimum, so the sample
that was tight on joint 1 lies ``CUT`` outside. Without the containment
enforcement the report and the provenance must say so; with it, the
provenance must record the widening.
"""

from __future__ import annotations

import numpy as np
import pytest

import robctl.identification as ident
from robctl.identification import fit
from robctl.robots import load_robot
from robctl.uncertainty import UncertaintySpec
from tests.helpers import PRIOR, synthetic_csv

CUT = 0.01  # N·m taken off the optimal disturbance radius of joint 1


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    robot = load_robot("planar2")
    data = synthetic_csv(tmp_path_factory.mktemp("honesty") / "d.csv", 2.0)
    samples = ident.prepare_samples([data], robot, ident.DerivativeFilter())
    structure = ident.structure_from_spec(UncertaintySpec.model_validate(PRIOR), robot, None)
    return robot, samples, structure


def cut_solver(monkeypatch):
    """Make `fit.solve_conformance` return the true optimum with d_r[0] cut by CUT."""
    real = ident.solve_conformance

    def solve(*args, **kwargs):
        sol = real(*args, **kwargs)
        assert sol.d_r[0] > CUT  # the optimum has a disturbance radius to cut
        sol.d_r = sol.d_r - np.array([CUT, 0.0])
        return sol

    monkeypatch.setattr(fit, "solve_conformance", solve)


def test_an_injected_excess_shows_in_the_report_and_the_provenance(case, monkeypatch):
    robot, samples, structure = case
    cut_solver(monkeypatch)
    monkeypatch.setattr(fit, "enforce_containment", lambda prob, sol: None)
    result = ident.identify(robot, samples, structure, ident.FitOptions(structure=PRIOR))
    training = result.report["training"]
    assert training["contained_fraction"] < 1.0
    assert training["outside"][0] >= 1 and training["outside"][1] == 0
    assert training["max_excess"][0] == pytest.approx(CUT, abs=1e-6)
    assert result.uset.provenance["training_containment"] == training["contained_fraction"]


def test_the_enforcement_widens_by_the_excess_and_records_it(case, monkeypatch):
    robot, samples, structure = case
    honest = ident.identify(robot, samples, structure, ident.FitOptions(structure=PRIOR))
    cut_solver(monkeypatch)
    result = ident.identify(robot, samples, structure, ident.FitOptions(structure=PRIOR))
    assert result.report["training"]["contained_fraction"] == 1.0
    assert result.uset.provenance["training_containment"] == 1.0
    adjustment = result.uset.provenance["solver"]["tolerance_adjustment"]
    assert adjustment[0] == pytest.approx(CUT, abs=1e-6) and adjustment[1] < 1e-6
    # the widened set is the honest optimum again (same radius, to the excess)
    np.testing.assert_allclose(result.uset.disturbance.radius, honest.uset.disturbance.radius, atol=1e-6)
