"""Active identification's core (robctl.identification.active): the space, the objective, the model, the loop.

The loop runs on planar2 with tests made in Python: each test is a sinusoid of one frequency ω; its
"measured" torque is the URDF model's plus 0.01 N·m noise, plus an unmodelled 0.5 sin(3t) N·m torque
when ω lies in the planted band [5.0, 5.6] rad/s (8 % of the searched [0.5, 8] rad/s).
"""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from pydantic import TypeAdapter

from robctl.errors import SpecError
from robctl.identification.active import ViolationModel, build_space, next_tests, select_tests, violation
from robctl.identification.data import Samples, regressor_stack
from robctl.identification.fit import identify
from robctl.identification.report import predicted_interval
from robctl.identification.spec import FitOptions, SelectOptions
from robctl.identification.structure import box_structure
from robctl.robots import load_robot
from robctl.trajectories import TrajectorySpec, build_trajectory

ROBOT = load_robot("planar2")
BAND = (5.0, 5.6)
ADAPTER = TypeAdapter(TrajectorySpec)


def options(**settings) -> SelectOptions:
    data = {
        "space": {
            "trajectory": {"kind": "sinusoid", "amplitude": 0.5, "duration": 3.0},
            "bounds": {"omega": [0.5, 8.0]},
        },
        "initial": 4,
        "budget": 40,
        "length_scale": 0.05,
        **settings,
    }
    return SelectOptions.model_validate(data)


def measured_test(space, x, index: int, band=BAND) -> Samples:
    """The samples of one test at point x (seeded by its index, never by when it ran)."""
    traj = build_trajectory(ADAPTER.validate_python(space.trajectory(x)), ROBOT.n)
    t = np.arange(0.0, traj.duration, 0.004)
    ref = traj.evaluate(t)
    rows = Samples(t, ref.q, ref.dq, ref.ddq, np.zeros_like(ref.q), np.zeros(t.size, int), [{"file": f"t{index}"}])
    tau = regressor_stack(ROBOT, rows) @ ROBOT.theta_urdf
    tau += 0.01 * np.random.default_rng(index).standard_normal(tau.shape)
    if band[0] <= space.parameters(x)["omega"] <= band[1]:
        tau += 0.5 * np.sin(3.0 * t)[:, None]
    return Samples(t, ref.q, ref.dq, ref.ddq, tau, rows.segment, rows.files)


def run_loop(opts: SelectOptions, reverse: bool = False):
    space = build_space(opts.space, ROBOT.n)
    structure = box_structure(ROBOT)
    fit_options = FitOptions(structure="box", safety_factor=1.1)

    def run_batch(points, first):
        order = range(len(points))[::-1] if reverse else range(len(points))  # finish in another order
        done = {k: measured_test(space, points[k], first + k) for k in order}
        return [done[k] for k in range(len(points))]

    return select_tests(space, opts, run_batch, lambda s: identify(ROBOT, s, structure, fit_options), ROBOT)


@pytest.fixture(scope="module")
def bayesian():
    return run_loop(options())


@pytest.mark.slow  # a 40-test loop (about 2 s)
def test_the_bayesian_loop_finds_the_planted_band_and_stops_below_p(bayesian):
    report = bayesian.report()
    in_band = [row for row in report["tests"] if BAND[0] <= row["parameters"]["omega"] <= BAND[1]]
    assert in_band, "no test in the band"
    assert in_band[0]["violated"] and in_band[0]["added"] and in_band[0]["objective_when_run"] > 1.0
    assert report["stop"]["reason"] == "probability"
    assert report["stop"]["max_probability"] < 0.05 and report["stop"]["tests"] < 40
    assert report["rounds"][-1]["max_probability"] == report["stop"]["max_probability"]
    assert all(r["max_probability"] >= 0.05 for r in report["rounds"][:-1])  # it did not stop earlier


@pytest.mark.slow  # a 40-test loop (about 2 s)
def test_no_test_falsifies_the_final_set(bayesian):
    """Every test outside the final set is training data (a refit that moves the set re-adds them)."""
    for rec in bayesian.tests:
        assert rec.objective <= 1e-9 or not np.isfinite(rec.objective)
    assert bayesian.fit.report["training"]["contained_fraction"] == 1.0


@pytest.mark.slow  # a 40-test loop (about 2 s)
def test_results_do_not_depend_on_the_order_tests_finish(bayesian):
    again = run_loop(options(), reverse=True).report()
    assert again == bayesian.report()


def test_random_selection_is_seeded_by_the_count_only():
    opts = options(kind="random", seed=3)
    space = build_space(opts.space, ROBOT.n)
    X, y = space.sobol(6, 3), np.full(6, -0.1)
    first, origin, assessment = next_tests(space, opts, X, y, 2)
    second, _, _ = next_tests(space, opts, X[::-1], y + 0.05, 2)
    assert origin == "random" and assessment is not None
    np.testing.assert_array_equal(first, second)
    assert np.all((first >= 0.5) & (first <= 8.0))


def test_fewer_tests_than_initial_continue_the_sobol_sequence():
    opts = options()
    space = build_space(opts.space, ROBOT.n)
    points, origin, assessment = next_tests(space, opts, space.sobol(2, opts.seed), np.zeros(2), 2)
    assert origin == "sobol" and assessment is None
    np.testing.assert_array_equal(np.vstack([space.sobol(2, opts.seed), points]), space.sobol(4, opts.seed))


def test_a_batch_by_the_constant_liar_spreads_out():
    opts = options(batch=3)
    space = build_space(opts.space, ROBOT.n)
    X = space.sobol(4, 0)
    points, origin, _ = next_tests(space, opts, X, np.full(4, -0.05), 3)
    assert origin == "bayesian" and points.shape == (3, 1)
    gaps = np.abs(points[:, None, 0] - points[None, :, 0])[np.triu_indices(3, 1)]
    assert gaps.min() > 0.1  # the lie pushed the later points away from the first


def test_the_model_is_unsure_far_from_every_test_and_sure_beside_contained_ones():
    opts = options(length_scale=0.05)
    space = build_space(opts.space, ROBOT.n)
    X = np.array([[1.0], [1.2], [1.4]])
    model = ViolationModel(space, 0, 0.05).fit(X, np.full(3, -0.2))
    near, far = model.probability(np.array([[1.2], [7.5]]))
    assert near < 0.01
    assert 0.3 < far <= 0.5  # prior mean 0: the set's boundary, P = 1/2 without data


def test_violation_is_the_signed_excess_in_interval_widths():
    space = build_space(options().space, ROBOT.n)
    samples = measured_test(space, np.array([2.0]), 0, band=(0, 0))
    uset = identify(ROBOT, samples, box_structure(ROBOT), FitOptions(structure="box", safety_factor=1.0)).uset
    lower, upper = predicted_interval(uset, regressor_stack(ROBOT, samples))
    middle = Samples(samples.t, samples.q, samples.dq, samples.ddq, (lower + upper) / 2, samples.segment, [])
    assert violation(uset, ROBOT, middle) == pytest.approx(-0.5)
    width = upper - lower
    outside = Samples(samples.t, samples.q, samples.dq, samples.ddq, upper + 0.5 * width, samples.segment, [])
    assert violation(uset, ROBOT, outside) == pytest.approx(0.5)
    assert violation(uset, ROBOT, samples) == pytest.approx(0.0, abs=1e-6)  # β = 1: the fit touches its data


def test_space_dimensions_per_joint_and_fourier_tables():
    per_joint = build_space(
        SelectOptions.model_validate(
            {
                "space": {
                    "trajectory": {"kind": "sinusoid", "duration": 2.0},
                    "bounds": {"amplitude": [[0.1, 0.4], [0.2, 0.3]], "omega": [1.0, 3.0]},
                }
            }
        ).space,
        2,
    )
    assert [d.name for d in per_joint.dimensions] == ["amplitude[1]", "amplitude[2]", "omega"]
    assert [d.unit for d in per_joint.dimensions] == ["rad", "rad", "rad/s"]
    assert per_joint.trajectory(np.array([0.2, 0.25, 2.0]))["amplitude"] == [0.2, 0.25]
    fourier = build_space(
        SelectOptions.model_validate(
            {
                "space": {
                    "trajectory": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 2, "amplitude": 0.5},
                    "bounds": {"a": [-0.2, 0.2], "b": [-0.1, 0.1]},
                }
            }
        ).space,
        2,
    )
    assert fourier.d == 8 and fourier.dimensions[1].name == "a[1,2]"
    data = fourier.trajectory(fourier.high)
    assert data["a"] == [[0.2, 0.2], [0.2, 0.2]] and "harmonics" not in data and "amplitude" not in data
    build_trajectory(ADAPTER.validate_python(data), 2)


@pytest.mark.parametrize(
    ("bounds", "trajectory", "key", "words"),
    [
        ({"omega": [3.0, 1.0]}, {}, "bounds.omega", "low < high"),
        ({"omega": [1.0, float("nan")]}, {}, "bounds.omega", "finite"),
        ({"omega": [[1, 2], [1, 2], [1, 2]]}, {}, "bounds.omega", "one per joint"),
        ({"speed": [1.0, 2.0]}, {}, "bounds.speed", "searchable"),
        ({"omega": [1.0, 2.0]}, {"omega": 1.5}, "bounds.omega", "both given in the trajectory and bounded"),
        ({"omega": [1.0, 2.0]}, {"duration": -1.0}, "trajectory.duration", "greater than 0"),
    ],
)
def test_bad_space_names_the_key(bounds, trajectory, key, words):
    spec = SelectOptions.model_validate(
        {
            "space": {
                "trajectory": {"kind": "sinusoid", "amplitude": 0.3, "duration": 2.0, **trajectory},
                "bounds": bounds,
            }
        }
    ).space
    with pytest.raises(SpecError) as err:
        build_space(spec, 2)
    assert err.value.path == f"identification.select.space.{key}"
    assert words in err.value.message


def test_bad_fourier_space_needs_harmonics():
    spec = SelectOptions.model_validate(
        {"space": {"trajectory": {"kind": "fourier", "base_frequency": 0.5}, "bounds": {"a": [-0.2, 0.2]}}}
    ).space
    with pytest.raises(SpecError, match="harmonics"):
        build_space(spec, 2)


def test_budget_below_initial_is_refused():
    with pytest.raises(ValueError, match="budget 2 is smaller than initial 4"):
        options(budget=2)


def test_a_refit_that_moves_the_set_off_an_earlier_test_adds_that_test(monkeypatch):
    """Tests 0, 1 train the set; test 2 is inside it; test 3 falsifies it and joins; the refit leaves test 2
    outside, so test 2 joins too (violation and fit are stand-ins keyed by which tests are training)."""
    from types import SimpleNamespace

    active = importlib.import_module("robctl.identification.active")

    def one(index):  # a test's samples, marked by t = index
        z = np.zeros((5, 2))
        return Samples(np.full(5, float(index)), z, z, z, z, np.zeros(5, int), [{"file": str(index)}])

    def fake_violation(uset, robot, samples):
        index = int(samples.t[0])
        outside = {frozenset({0, 1}): {3}, frozenset({0, 1, 3}): {2}}.get(uset, set())
        return 0.3 if index in outside else -0.2

    fits = []

    def fake_fit(training):
        fits.append(frozenset(int(v) for v in np.unique(training.t)))
        return SimpleNamespace(uset=fits[-1], report={"safety_factor": 1.1})

    monkeypatch.setattr(active, "violation", fake_violation)
    opts = options(kind="random", initial=2, budget=4, stop_probability=1e-12)
    space = build_space(opts.space, ROBOT.n)
    result = active.select_tests(
        space, opts, lambda points, first: [one(first + k) for k in range(len(points))], fake_fit, ROBOT
    )
    assert fits == [frozenset({0, 1}), frozenset({0, 1, 3}), frozenset({0, 1, 2, 3})]
    assert [rec.added for rec in result.tests] == [True, True, True, True]
    assert [rec.violated for rec in result.tests] == [False, False, False, True]
    assert all(rec.objective < 0 for rec in result.tests)


def test_sizes_are_capped_with_the_key_named():
    with pytest.raises(ValueError, match="less than or equal to 5000"):
        options(budget=10**9)
    with pytest.raises(ValueError, match="less than or equal to 256"):
        options(batch=10**6)
    spec = SelectOptions.model_validate(
        {
            "space": {
                "trajectory": {"kind": "fourier", "base_frequency": 0.5, "harmonics": 40, "amplitude": 0.5},
                "bounds": {"a": [-0.2, 0.2], "b": [-0.1, 0.1]},
            }
        }
    ).space
    with pytest.raises(SpecError, match="160 dimensions: at most 64") as err:
        build_space(spec, 2)
    assert err.value.path == "identification.select.space.bounds"
