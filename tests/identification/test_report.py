"""The identification report (robctl/identification/report.py) on small hand-checkable cases.

Source: seeds/001_061f90cfaac33ab3.txt §III-C (eq. (36), the test-end
criterion) and §IV-D (safety factor β). Expected values are written out by
hand: a disturbance-only fit of L samples is the box [min τ, max τ] per joint
(unique), so the test-end table, the containment figures and the report rows
follow from sorting the data; set intervals come from the set's own centre
and generators.
"""

from __future__ import annotations

import warnings
from datetime import datetime, timedelta, timezone

import numpy as np
import pytest
import yaml

import robctl
from robctl.errors import SpecError
from robctl.identification import (
    ConformanceProblem,
    ConformanceSolution,
    FitOptions,
    Samples,
    Structure,
    build_problem,
    end_of_testing_table,
    identify,
    identify_files,
    report,
    structure_from_spec,
)
from robctl.identification import solve_conformance as solve
from robctl.robots import load_robot
from robctl.uncertainty import DisturbanceBox, ParameterZonotope, UncertaintySet, UncertaintySpec
from tests.helpers import PRIOR, synthetic_csv

INF = np.inf


def disturbance_only(b: np.ndarray) -> ConformanceProblem:
    """No generators: the fit is the per-joint box of the torques."""
    M, n = b.shape
    return ConformanceProblem(np.zeros((M, n, 0)), b, np.zeros(0), np.zeros(0), np.full(n, -INF), np.full(n, INF))


def growing_torques(M: int = 64, scale: float = 1.0) -> np.ndarray:
    """Two joints whose range grows with the sample index (later samples leave earlier boxes)."""
    rng = np.random.default_rng(4)
    k = np.arange(M)[:, None]
    return scale * (np.array([0.5, -0.2]) + (1 + k / M) * rng.uniform(-1, 1, (M, 2)) * np.array([1.0, 0.3]))


def box_row(b: np.ndarray, L: int, tol: float) -> dict:
    """The test-end row of the box fitted to the first L samples, by hand."""
    lo, hi = b[:L].min(axis=0), b[:L].max(axis=0)
    d_r, mid = (hi - lo) / 2, (hi + lo) / 2
    inside = np.abs(b - mid) <= d_r + tol
    return {
        "samples": L,
        "mean_width": (2 * d_r).tolist(),
        "total_width_mean": float(2 * d_r.sum()),
        "disturbance_radius_sum": float(d_r.sum()),
        "contained_fraction_all": float(inside.mean()),
    }


def assert_rows(rows: list[dict], expected: list[dict]) -> None:
    assert [r["samples"] for r in rows] == [e["samples"] for e in expected]
    for row, exp in zip(rows, expected):
        assert set(row) == set(exp)
        assert row["contained_fraction_all"] == exp["contained_fraction_all"]
        for key in ("mean_width", "total_width_mean", "disturbance_radius_sum"):
            np.testing.assert_allclose(row[key], exp[key], rtol=1e-9, atol=1e-12)


def full_fit(prob: ConformanceProblem, norm: int = 1) -> ConformanceSolution:
    sol = solve(prob, norm)
    report.enforce_containment(prob, sol)
    return sol


@pytest.mark.parametrize("levels, counts", [(3, [16, 32, 64]), (7, [2, 4, 8, 16, 32, 64])])
def test_test_end_table_is_the_box_of_each_data_prefix(levels, counts):
    """L = M/2^(levels−1) … M (at least 2); per L: widths over all M samples, fraction of them inside."""
    b = growing_torques()
    prob = disturbance_only(b)
    rows = end_of_testing_table(prob, 1, levels, full_fit(prob))
    tol = 1e-9 * max(1.0, float(np.abs(b).max()))
    assert_rows(rows, [box_row(b, L, tol) for L in counts])
    assert rows[0]["contained_fraction_all"] < 1.0 == rows[-1]["contained_fraction_all"]


def test_the_full_row_is_the_given_final_fit():
    """The L = M row reports ``final`` as given (the fit the set is built from), not a new solve."""
    b = growing_torques()
    prob = disturbance_only(b)
    final = full_fit(prob)
    final.d_r = final.d_r * 2.0  # a recognisably different final fit
    row = end_of_testing_table(prob, 1, 2, final)[-1]
    lo, hi = b.min(axis=0), b.max(axis=0)
    assert row["disturbance_radius_sum"] == pytest.approx(float((hi - lo).sum()), rel=1e-9)


@pytest.mark.parametrize(
    "scale, gap, fraction",
    [
        (1e3, 1e-7, 1.0),  # 1e-7 < 1e-9 · max|τ| = 1e-6: inside
        (0.5, 0.5e-9, 1.0),  # below 1 N·m the tolerance is 1e-9 N·m: inside
        (0.5, 1.5e-9, 31 / 32),  # ... and 1.5e-9 N·m is outside
    ],
)
def test_test_end_containment_tolerance_scales_with_the_largest_torque(scale, gap, fraction):
    """One sample ``gap`` above the half-data box: inside iff gap ≤ 1e-9 · max(1, max|τ|) N·m."""
    b = np.zeros((16, 2))
    b[:8, 0] = scale * np.linspace(-1.0, 1.0, 8)
    b[8:, 0] = scale * np.linspace(-0.9, 0.9, 8)
    b[12, 0] = scale + gap
    prob = disturbance_only(b)
    first, last = end_of_testing_table(prob, 1, 2, full_fit(prob))
    assert first["samples"] == 8 and first["contained_fraction_all"] == fraction
    assert last["contained_fraction_all"] == 1.0


def test_partial_fits_are_widened_to_contain_their_own_samples(monkeypatch):
    """A solver excess in a partial fit is enforced away, as in the final fit (`enforce_containment`)."""
    b = growing_torques()
    prob = disturbance_only(b)
    final = full_fit(prob)
    real = report.solve_conformance

    def short(*args, **kwargs):
        sol = real(*args, **kwargs)
        sol.d_r = sol.d_r - 0.01  # 0.01 N·m too narrow on both joints
        return sol

    monkeypatch.setattr(report, "solve_conformance", short)
    rows = end_of_testing_table(prob, 1, 3, final)
    expected = [box_row(b, L, 1e-9) for L in (16, 32, 64)]
    assert [r["contained_fraction_all"] for r in rows] == [e["contained_fraction_all"] for e in expected]
    for row, exp in zip(rows, expected):
        np.testing.assert_allclose(row["mean_width"], exp["mean_width"], rtol=1e-8)


def test_test_end_fits_use_the_given_norm():
    """With a generator the 1- and 2-norm fits differ; each row is the fit of its prefix in the given norm."""
    rng = np.random.default_rng(7)
    M = 64
    Z = rng.normal(size=(M, 2, 1)) * np.array([2.0, 0.5])[None, :, None]
    b = Z[:, :, 0] * (1 + 0.5 * rng.uniform(-1, 1, (M, 1))) + 0.3 * rng.uniform(-1, 1, (M, 2))
    prob = ConformanceProblem(Z, b, np.full(1, -INF), np.full(1, INF), np.full(2, -INF), np.full(2, INF))
    tables = {norm: end_of_testing_table(prob, norm, 2, full_fit(prob, norm)) for norm in (1, 2)}
    for norm, (half, _) in tables.items():
        fit = full_fit(prob.head(32), norm)  # the prefix fit (checked against linprog in test_identify_conformance)
        width = 2 * (np.abs(Z) @ fit.r + fit.d_r)
        np.testing.assert_allclose(half["mean_width"], width.mean(axis=0), rtol=1e-6)
    assert not np.allclose(tables[1][0]["mean_width"], tables[2][0]["mean_width"], rtol=1e-3)


def planar2_set(provenance: dict) -> tuple:
    robot = load_robot("planar2")
    G = np.zeros((robot.n_params, 1))
    G[robot.param_index("link2.m"), 0] = 0.25
    uset = UncertaintySet(
        ParameterZonotope(robot.theta_urdf.copy(), G, ("link2.m",)),
        DisturbanceBox(np.array([0.1, -0.2]), np.array([0.3, 0.4])),
        provenance,
    )
    return robot, uset


def test_the_yaml_file_keeps_order_unicode_and_its_header(tmp_path):
    robot, uset = planar2_set({"method": "seed 001 §III-C eq. (36)", "zeta": 1, "alpha": 2})
    path = tmp_path / "deep" / "er" / "set.yaml"  # parent folders are created
    report.write_uncertainty_yaml(uset, robot, path)
    text = path.read_text(encoding="utf-8")
    assert text.startswith(
        "# Identified by robctl identify (reachset conformance, seed 001 §III-C); provenance below.\n"
    )
    assert "method: seed 001 §III-C eq. (36)" in text  # unicode as is, not escaped
    data = yaml.safe_load(text)
    assert list(data) == ["robot", "parameters", "payload_mid_kg", "disturbance", "provenance"]
    assert list(data["provenance"]) == ["method", "zeta", "alpha"]  # insertion order, not sorted
    assert data["disturbance"] == {"center": [0.1, -0.2], "radius": [0.3, 0.4]}
    assert data["parameters"]["generators"] == [{"name": "link2.m", "column": {"link2.m": 0.25}}]


def hand_structure(robot) -> Structure:
    """planar2 with a payload generator (mass first), single-parameter generators and a combination."""
    p = robot.n_params
    idx = robot.param_index
    G = np.zeros((p, 5))
    G[[idx("link2.m"), idx("link2.mx")], 0] = [2.0, 1.4]  # payload.mass: 2 kg per unit, at 0.7 m
    G[idx("link1.m"), 1] = -0.5  # a negative scale flips the interval
    G[idx("joint1.viscous"), 2] = 0.1
    G[[idx("link1.Izz"), idx("link2.Izz")], 3] = [1.0, 1.0]  # a combination: no SI unit
    G[idx("link2.mx"), 4] = 0.2
    return Structure(
        robot.theta_urdf.copy(),
        G,
        ("payload.mass", "link1.m", "joint1.viscous", "both Izz", "link2.mx"),
        lower=np.array([-1.0, -2.0, -INF, -3.0, -1.0]),
        upper=np.array([1.0, 4.0, 5.0, INF, 1.0]),
        d_lower=np.array([-1.0, -INF]),
        d_upper=np.array([2.0, INF]),
        payload_mid_kg=3.0,
        description="hand",
    )


def hand_solution(structure: Structure) -> ConformanceSolution:
    c = np.array([0.2, 1.0, -2.0, 0.5, 0.0])
    r = np.array([0.3, 0.5, 1.0, 0.25, 0.0])  # the last generator is not needed: dropped from the set
    sol = ConformanceSolution(
        c,
        r,
        np.array([0.1, -0.2]),
        np.array([0.3, 0.4]),
        12.5,
        "Optimal",
        1,
        "generation",
        3,
        40,
        400,
        0.01,
        np.array([True, True, True, True, False]),
        identifiable=3,
    )
    sol.adjustment = np.array([1e-12, 0.0])
    return sol


def test_identified_set_scales_the_radii_by_beta_and_moves_the_payload():
    robot = load_robot("planar2")
    structure, beta = hand_structure(robot), 1.5
    sol = hand_solution(structure)
    uset = report.identified_set(structure, sol, beta, {"x": 1})
    Z = uset.parameters
    np.testing.assert_allclose(Z.center, structure.theta0 + structure.G @ sol.c, rtol=0, atol=1e-15)
    assert Z.names == ("payload.mass", "link1.m", "joint1.viscous", "both Izz")
    np.testing.assert_allclose(Z.generators, structure.G[:, :4] * (1.5 * np.array([0.3, 0.5, 1.0, 0.25])))
    assert Z.payload_mid_kg == pytest.approx(3.0 + 2.0 * 0.2)  # 2 kg per unit coefficient, c = 0.2
    np.testing.assert_array_equal(uset.disturbance.center, [0.1, -0.2])
    np.testing.assert_allclose(uset.disturbance.radius, [0.45, 0.6])
    assert uset.provenance == {"x": 1}
    motors = object()  # the motor box of a motor-driven robot, passed through as is
    with_motors = Structure(
        structure.theta0,
        structure.G,
        structure.names,
        structure.lower,
        structure.upper,
        structure.d_lower,
        structure.d_upper,
        motors=motors,
    )
    assert report.identified_set(with_motors, sol, beta, {}).motors is motors and uset.motors is None
    without = Structure(
        structure.theta0,
        structure.G,
        structure.names,
        structure.lower,
        structure.upper,
        structure.d_lower,
        structure.d_upper,
        payload_mid_kg=None,
    )
    assert report.identified_set(without, sol, beta, {}).parameters.payload_mid_kg is None


def hand_samples(robot, M: int = 30, files: tuple[str, str] = ("a.csv", "b.csv")) -> Samples:
    t = np.arange(M) * 0.01
    q = np.c_[np.sin(t), np.cos(2 * t)]
    dq, ddq = np.c_[np.cos(t), -2 * np.sin(2 * t)], np.c_[-np.sin(t), -4 * np.cos(2 * t)]
    dyn = robot.dynamics(robot.theta_urdf)
    tau = np.array([dyn.inverse_dynamics(*x) for x in zip(q, dq, ddq)])
    return Samples(
        t,
        q,
        dq,
        ddq,
        tau,
        np.r_[np.zeros(M // 2, int), np.ones(M - M // 2, int)],
        [
            {"file": files[0], "sha256": "0" * 64, "samples": M // 2},
            {"file": files[1], "sha256": "1" * 64, "samples": M - M // 2},
        ],
    )


def test_report_rows_are_the_identified_intervals_in_si_units():
    robot = load_robot("planar2")
    structure = hand_structure(robot)
    sol = hand_solution(structure)
    options = FitOptions(safety_factor=2.0)
    uset = report.identified_set(structure, sol, 2.0, {"solver": {"status": "Optimal"}})
    samples = hand_samples(robot)
    lower, upper = report.predicted_interval(uset, report.regressor_stack(robot, samples))
    rep = report.identification_report(robot, structure, sol, uset, options, samples.tau, lower, upper)
    th = robot.theta_urdf
    m1, visc = th[robot.param_index("link1.m")], th[robot.param_index("joint1.viscous")]
    rows = {row["name"]: row for row in rep["generators"]}
    expected = {  # (parameter, unit, lower, upper, prior lower, prior upper): θ0 + scale · (c ∓ β r), sorted
        "payload.mass": ("payload mass", "kg", 3 + 2 * (0.2 - 0.6), 3 + 2 * (0.2 + 0.6), 1.0, 5.0),
        "link1.m": ("link1.m", "kg", m1 - 0.5 * (1.0 + 1.0), m1 - 0.5 * (1.0 - 1.0), m1 - 2.0, m1 + 1.0),
        "joint1.viscous": (
            "joint1.viscous",
            "N*m*s/rad",
            visc + 0.1 * (-2 - 2),
            visc + 0.1 * (-2 + 2),
            None,
            visc + 0.5,
        ),
        "both Izz": ("both Izz", "coefficient", 0.5 - 0.5, 0.5 + 0.5, -3.0, None),
        "link2.mx": (
            "link2.mx",
            "kg*m",
            th[robot.param_index("link2.mx")],
            th[robot.param_index("link2.mx")],
            th[robot.param_index("link2.mx")] - 0.2,
            th[robot.param_index("link2.mx")] + 0.2,
        ),
    }
    assert list(rows) == list(expected)
    for name, (parameter, unit, lo, hi, plo, phi) in expected.items():
        row = rows[name]
        assert (row["parameter"], row["unit"]) == (parameter, unit)
        assert row["lower"] == pytest.approx(lo, abs=1e-12) and row["upper"] == pytest.approx(hi, abs=1e-12)
        for got, want in ((row["prior_lower"], plo), (row["prior_upper"], phi)):
            assert got == (None if want is None else pytest.approx(want, abs=1e-12))
        assert row["excited"] is (name != "link2.mx")
    assert rep["disturbance"] == [
        {
            "joint": robot.joint_names[0],
            "lower": pytest.approx(0.1 - 0.6),
            "upper": pytest.approx(0.1 + 0.6),
            "prior_lower": -1.0,
            "prior_upper": 2.0,
        },
        {
            "joint": robot.joint_names[1],
            "lower": pytest.approx(-0.2 - 0.8),
            "upper": pytest.approx(-0.2 + 0.8),
            "prior_lower": None,
            "prior_upper": None,
        },
    ]
    assert (rep["robot"], rep["joints"], rep["samples"], rep["structure"]) == ("planar2", robot.joint_names, 30, "hand")
    assert (rep["norm"], rep["safety_factor"], rep["objective"]) == (1, 2.0, 12.5)
    assert rep["solver"] == {"status": "Optimal"} and rep["validation"] is None and rep["test_end"] == []
    np.testing.assert_allclose(rep["mean_width"], (upper - lower).mean(axis=0))
    assert rep["training"]["samples"] == 30
    assert rep["warnings"] == [
        (
            "the data determine 3 combinations of the 4 excited generators (base parameters): values along the "
            "others are the solver's choice"
        ),
        "1 generator(s) not excited by the data: kept at the prior (zero radius where the prior is unbounded)",
    ]


@pytest.mark.parametrize(
    "param, unit",
    [
        ("link1.m", "kg"),
        ("link1.mx", "kg*m"),
        ("link1.my", "kg*m"),
        ("link1.mz", "kg*m"),
        ("link1.Ixy", "kg*m^2"),
        ("joint1.armature", "kg*m^2"),
        ("joint2.viscous", "N*m*s/rad"),
        ("joint1.coulomb", "N*m"),
    ],
)
def test_parameter_units_by_name(param, unit):
    assert report._unit(param) == unit
    assert report._unit(f"arm.{param}") == unit  # a link name with a dot: the unit is the last part's


def test_a_non_positive_identified_mass_is_warned_about():
    robot = load_robot("planar2")
    structure = hand_structure(robot)
    sol = hand_solution(structure)
    sol.c[1] = 2 * robot.theta_urdf[robot.param_index("link1.m")] / 0.5  # θ0 − 0.5 c = −m1 < 0
    sol.identifiable, sol.excited = 5, np.ones(5, bool)
    uset = report.identified_set(structure, sol, 1.0, {"solver": {}})
    tau = np.zeros((3, 2))
    rep = report.identification_report(robot, structure, sol, uset, FitOptions(), tau, tau - 1, tau + 1)
    assert rep["warnings"] == ["a body mass of the identified centre is not positive: give a prior (--structure)"]
    m1 = robot.theta_urdf[robot.param_index("link1.m")]
    for mass, warned in ((0.0, True), (0.5, False), (m1, False)):  # θ0 − 0.5 c = mass
        sol.c[1] = (m1 - mass) / 0.5
        uset = report.identified_set(structure, sol, 1.0, {"solver": {}})
        warnings = report.identification_report(robot, structure, sol, uset, FitOptions(), tau, tau - 1, tau + 1)[
            "warnings"
        ]
        assert uset.parameters.center[robot.param_index("link1.m")] == mass
        assert bool(warnings) is warned


def test_containment_counts_by_hand_and_nan_is_outside():
    """Per (sample, joint): inside when lower − tol ≤ τ ≤ upper + tol, tol = 1e-9 · max(1, max|τ|)."""
    tau = np.array([[0.0, 5.0], [2.0, np.nan], [-1.0, 1.0], [0.5, 2.0 + 4e-9]])
    lower = np.array([[-1.0, 4.0], [-1.0, 0.0], [-0.5, 0.0], [0.0, 0.0]])
    upper = np.array([[1.0, 6.0], [1.0, 9.0], [0.5, 2.0], [1.0, 2.0]])
    got = report.containment(tau, lower, upper)
    # outside: (1, 0) by 1.0, (1, 1) NaN, (2, 0) by 0.5; (3, 1) is 4e-9 above, within 5e-9 = 1e-9 · 5
    assert got == {
        "samples": 4,
        "contained_fraction": 5 / 8,
        "samples_all_joints_inside": 0.5,
        "outside": [2, 1],
        "max_excess": [1.0, np.inf],
    }
    assert all(type(count) is int for count in got["outside"])  # counts, "2" not "2.0" in the JSON report
    got = report.containment(tau[[0, 3]], lower[[0, 3]], upper[[0, 3]] - [[0, 0], [0, 2e-9]])
    assert got["outside"] == [0, 1] and got["max_excess"][0] == 0.0  # 6e-9 > tol: outside; excess ≥ 0
    empty = report.containment(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
    assert empty["contained_fraction"] == 1.0 and empty["samples_all_joints_inside"] == 1.0


def test_infinite_torques_and_bounds_count_as_outside_without_a_warning():
    tau = np.array([[np.inf, 1.0], [np.nan, -np.inf]])
    lower, upper = np.array([[-np.inf, 0.0], [0.0, -np.inf]]), np.array([[np.inf, 2.0], [1.0, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # inf − inf is NaN: no RuntimeWarning, just "outside"
        got = report.containment(tau, lower, upper)
    assert got["outside"] == [2, 1] and got["max_excess"] == [np.inf, np.inf]


def test_sample_excess_and_its_tolerance():
    tau = np.array([[3.0, -200.0], [np.inf, 0.0]])
    excess, tol = report.sample_excess(tau, np.array([[0.0, -100.0], [0.0, 1.0]]), np.array([[1.0, 0.0], [1.0, 2.0]]))
    np.testing.assert_array_equal(excess, [[2.0, 100.0], [np.inf, 1.0]])
    assert tol == 200.0 * 1e-9  # the largest finite |τ|
    assert report.sample_excess(np.array([[0.5]]), np.zeros((1, 1)), np.ones((1, 1)))[1] == 1e-9


def test_check_lists_the_worst_samples_first_and_at_most_twenty_by_default():
    """τ of joint 0 shifted by 0.01 k + 0.005 N·m at sample k, set radius 0.03 N·m: samples k ≥ 3 are outside."""
    robot = load_robot("planar2")
    samples = hand_samples(robot)
    true_tau = samples.tau.copy()
    samples.tau[:, 0] += 0.01 * np.arange(30) + 0.005
    uset = UncertaintySet(
        ParameterZonotope(robot.theta_urdf.copy(), np.zeros((robot.n_params, 0))),
        DisturbanceBox(np.zeros(2), np.array([0.03, 0.5])),
    )
    got = report.check_conformance(uset, robot, samples)
    assert got["outside"] == [27, 0] and got["contained_fraction"] == pytest.approx(33 / 60)
    assert (got["robot"], got["joints"], got["files"]) == ("planar2", robot.joint_names, samples.files)
    np.testing.assert_allclose(got["mean_width"], [0.06, 1.0], rtol=1e-12)
    assert len(got["worst"]) == 20
    top = got["worst"][0]
    assert (top["file"], top["joint"]) == ("b.csv", robot.joint_names[0]) and top["t"] == pytest.approx(0.29)
    assert top["tau"] == pytest.approx(true_tau[29, 0] + 0.295, abs=1e-12)
    assert top["lower"] == pytest.approx(true_tau[29, 0] - 0.03, abs=1e-12)
    assert top["upper"] == pytest.approx(true_tau[29, 0] + 0.03, abs=1e-12)
    assert top["excess"] == pytest.approx(0.265, abs=1e-12)
    assert [row["t"] for row in got["worst"]] == pytest.approx(0.01 * np.arange(29, 9, -1))
    every = report.check_conformance(uset, robot, samples, worst=40)["worst"]
    assert len(every) == 27 and every[-1]["t"] == pytest.approx(0.03) and every[-1]["file"] == "a.csv"


def test_provenance_records_the_data_options_and_the_solver():
    robot = load_robot("planar2")
    structure = hand_structure(robot)
    sol = hand_solution(structure)
    train, validation = hand_samples(robot), hand_samples(robot, 10, ("v.csv", "w.csv"))
    options = FitOptions(norm=2, safety_factor=1.5, stride=3)
    prov = report.provenance_of(train, validation, structure, options, sol)
    created = prov.pop("created")
    assert datetime.fromisoformat(created).utcoffset() == timedelta(0)
    assert abs(datetime.fromisoformat(created) - datetime.now(timezone.utc)) < timedelta(minutes=5)
    solver = prov.pop("solver")
    assert solver.pop("name").startswith("HiGHS 1.")
    assert solver == {
        "status": "Optimal",
        "method": "generation",
        "rounds": 3,
        "rows": 40,
        "total_rows": 400,
        "time_s": 0.01,
        "tolerance_adjustment": [1e-12, 0.0],
    }
    assert prov == {
        "method": "robctl identify: reachset conformance, seeds/001_061f90cfaac33ab3.txt §III-C eq. (36)",
        "robctl_version": robctl.__version__,
        "data": train.files,
        "validation_data": validation.files,
        "samples": 30,
        "structure": "hand",
        "norm": 2,
        "safety_factor": 1.5,
        "objective": 12.5,
        "objective_unit": "(N*m)^2 (sum of squared widths)",
        "filter": options.filter.model_dump(),
        "stride": 3,
    }
    one = report.provenance_of(train, None, structure, FitOptions(), sol)
    assert one["validation_data"] == [] and one["objective_unit"] == "N*m (sum of widths)" and one["norm"] == 1


def noisy_samples(robot, M: int, seed: int, files: tuple[str, str]) -> Samples:
    """`hand_samples` of a payload that varies by ±0.5 kg about 3 kg (`hand_structure`'s generator 0) and
    ±0.1 N·m of uniform torque noise: a parameter range and a disturbance to identify."""
    s = hand_samples(robot, M, files)
    rng = np.random.default_rng(seed)
    G = hand_structure(robot).G[:, 0]
    tau = s.tau + report.regressor_stack(robot, s) @ G * rng.uniform(-0.25, 0.25, (M, 1))
    return Samples(s.t, s.q, s.dq, s.ddq, tau + rng.uniform(-0.1, 0.1, s.tau.shape), s.segment, s.files)


def test_identify_passes_its_options_and_checks_on_the_set():
    """`identify`: method, norm, time limit and test-end levels reach the fit; every figure is computed on the
    set it returns (training interval, validation containment and width, the provenance's copies)."""
    robot = load_robot("planar2")
    structure = hand_structure(robot)
    train, validation = noisy_samples(robot, 40, 1, ("a", "b")), noisy_samples(robot, 20, 2, ("c", "d"))
    options = FitOptions(norm=2, test_end_levels=2)
    result = identify(robot, train, structure, options, validation, method="full")
    assert (result.solution.method, result.solution.norm, result.solution.rounds) == ("full", 2, 1)
    assert result.uset.provenance["solver"]["method"] == "full" and result.report["norm"] == 2
    assert result.structure is structure and result.training is train
    for interval, got in zip(
        report.predicted_interval(result.uset, report.regressor_stack(robot, train)), result.training_interval
    ):
        np.testing.assert_array_equal(got, interval)
    lo_v, hi_v = report.predicted_interval(result.uset, report.regressor_stack(robot, validation))
    val = result.report["validation"]
    assert val == {**report.containment(validation.tau, lo_v, hi_v), "mean_width": (hi_v - lo_v).mean(axis=0).tolist()}
    assert result.uset.provenance["validation_containment"] == val["contained_fraction"]
    assert result.uset.provenance["training_containment"] == result.report["training"]["contained_fraction"] == 1.0
    assert [row["samples"] for row in result.report["test_end"]] == [20, 40]
    prob = build_problem(report.regressor_stack(robot, train), train.tau, structure)
    half = full_fit(prob.head(20), 2)  # the test-end fit in the options' norm
    np.testing.assert_allclose(
        result.report["test_end"][0]["mean_width"], (2 * (np.abs(prob.Z) @ half.r + half.d_r)).mean(axis=0), rtol=1e-6
    )
    lp = full_fit(prob.head(20), 1)
    assert not np.allclose(
        (np.abs(prob.Z) @ lp.r + lp.d_r).mean(axis=0), (np.abs(prob.Z) @ half.r + half.d_r).mean(axis=0), rtol=1e-3
    )
    alone = identify(robot, train, structure, FitOptions(), time_limit_s=0.0)
    assert alone.solution.status == "Time limit reached" and alone.report["test_end"] == []
    assert alone.solution.method == "generation"
    assert alone.report["validation"] is None and alone.uset.provenance["validation_containment"] is None


def test_identify_files_fits_training_files_and_checks_held_out_ones(tmp_path):
    robot = load_robot("planar2")
    train, held_out = synthetic_csv(tmp_path / "a.csv", 2.0), synthetic_csv(tmp_path / "v.csv", 2.0, noise=0.01)
    structure = structure_from_spec(UncertaintySpec.model_validate(PRIOR), robot, None)
    options = FitOptions(structure=PRIOR, stride=2)
    result = identify_files([train], robot, structure, options, validate=[held_out])
    prov = result.uset.provenance
    assert [f["file"] for f in prov["data"]] == [str(train)]
    assert [f["file"] for f in prov["validation_data"]] == [str(held_out)]
    assert prov["solver"]["method"] == "generation" == result.solution.method
    assert result.report["validation"]["samples"] == result.report["samples"]  # same length, filter, stride
    assert (
        result.report["samples"]
        == identify_files([train], robot, structure, FitOptions(structure=PRIOR)).report["samples"] // 2
    )
    assert identify_files([train], robot, structure, options, method="full").solution.method == "full"
    copy = tmp_path / "copy.csv"
    copy.write_bytes(train.read_bytes())
    with pytest.raises(
        SpecError, match=f"{copy}: the same data as training file {train}; validation data must be held out"
    ):
        identify_files([train], robot, structure, options, validate=[copy])


@pytest.mark.parametrize("scale, gap, near_is_tight", [(1e3, 1e-5, True), (0.1, 0.5e-6, True), (0.1, 1.5e-6, False)])
def test_each_nested_fit_starts_from_the_rows_the_previous_fit_touches(monkeypatch, scale, gap, near_is_tight):
    """Warm start of the test-end fits: the flat ids (sample·n + joint) of the previous fit's tight rows, by hand
    the samples at the minimum or maximum of each joint's box within 1e-6 · max(1, max|τ|) N·m."""
    b = growing_torques(32, scale)
    b[3, 1] = b[:8, 1].max() - gap  # near the box edge
    prob = disturbance_only(b)
    starts = []
    real = report.solve_conformance

    def recording(*args, **kwargs):
        starts.append(kwargs.get("initial"))
        return real(*args, **kwargs)

    monkeypatch.setattr(report, "solve_conformance", recording)
    end_of_testing_table(prob, 1, 3, full_fit(prob))
    assert starts[0] is None and len(starts) == 2
    lo, hi = b[:8].min(axis=0), b[:8].max(axis=0)
    edge = np.minimum(np.abs(b[:8] - lo), np.abs(b[:8] - hi))
    tight = [int(k * 2 + i) for k, i in zip(*np.nonzero(edge <= 1e-6 * max(1.0, np.abs(b).max())))]
    assert (3 * 2 + 1 in tight) is near_is_tight
    assert starts[1].tolist() == tight
