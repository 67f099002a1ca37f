"""Active identification: choose the next test by Bayesian optimisation, stop on a probability of failure.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §IV before
Fig. 6. The seed collects its data by repeating one trajectory and stops
"manually … with L = 22254"; it names the alternative without building it:
"choose test cases that bring the most probable improvements using Bayesian
optimization. The resulting Gaussian process model is then also used as a
test end criterion by defining a lower threshold for the probability of a
failing test case". This module builds that loop for robctl's
reachset-conformant fit (`robctl.identify.fit`).

What robctl chose where the seed is silent:

- **The objective** of a test is the current set's worst *signed* normalised
  violation on the test's samples, ``v = max_{k,j} max(l − τ, τ − u) / (u − l)``
  (`violation`): > 0 where the test falsifies the set (its excess in interval
  widths), ≤ 0 inside (−1/2 at the interval's centre). The signed value tells
  the Gaussian process how close a contained test came; a value clipped at 0
  would be flat wherever the set holds.
- **The model** is scikit-learn's `GaussianProcessRegressor` (Matérn ν = 5/2
  with one length scale per dimension, times a constant, plus white noise;
  hyperparameters by maximum likelihood, seeded restarts) of
  ``asinh(v / V_SCALE)`` on the space scaled to [0, 1]^d. The transform is
  odd and monotone, so P(v > 0) is unchanged by it, and one wildly violating
  test does not swamp the length scales.
- **The acquisition** is the probability of violation P(v > 0) =
  Φ(μ/σ) of a new (noisy) test, maximised over the space (a Sobol candidate
  set, then L-BFGS-B from the best candidates). It is the quantity the stop
  rule thresholds, so every test is run where the model is least sure the set
  holds: either it falsifies the set there, or the model learns that it does
  not and the largest probability falls. Expected violation E[max(v, 0)]
  would prefer large violations; for a guarantee any violation counts the same.
- **Batches** of ``batch`` tests (run in parallel) by the constant liar
  (Ginsbourger et al., 2010): each chosen test is added to the model with
  the lowest objective seen so far ("it did not violate") and the next one
  is chosen with the hyperparameters kept.
- **The stop rule**: the largest P(v > 0) over the space below
  ``stop_probability``, checked after every refit. With the safety factor β = 1
  the fitted set touches its training data (v = 0 at the tests whose samples
  are active constraints), so P(v > 0) stays near 1/2 next to them and the
  rule cannot fire: use β > 1 (seed 001 §IV-D), which leaves each training test
  about (β − 1)/(2β) widths inside (`select_tests` warns).
"""

from __future__ import annotations

import math
import typing
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import SpecError
from ..robots import Robot
from ..uncertainty import UncertaintySet
from .data import Samples, concatenate_samples
from .fit import IdentificationResult
from .report import interval_of
from .spec import SelectOptions, TestSpace

V_SCALE = 0.05
"""Scale of the objective's transform ``asinh(v / V_SCALE)``, interval widths."""
CANDIDATES = 1024
"""Sobol points on which the acquisition (and the stop rule's maximum) is searched before L-BFGS-B."""
SIGNAL_VARIANCE = (1.0, 100.0)
"""Bounds of the prior variance of the transformed objective: at least (1/2)², so the model never rules out a
violation where it has no test (its prior mean is 0, the set's boundary: P(violation) = 1/2 far from every test)."""
SHORTEST_LENGTH = 0.01
"""Lower bound of the length scales on the unit-scaled space (the upper is ``SelectOptions.length_scale``)."""
NOISE_VARIANCE = (1e-8, 1.0)
"""Bounds of the white-noise variance (sensor noise makes a test's objective noisy)."""
POLISHED = 4
"""Best candidates refined by L-BFGS-B."""
MEAN_POINTS = 1024
"""Sobol points over which the mean probability of a failing test is averaged."""
_TABLES = {"fourier": ("a", "b")}
"""Trajectory parameters that are tables (joints × harmonics): ``[low, high]`` bounds every entry."""
_NOT_SEARCHED = frozenset({"kind", "repeat", "file", "points", "times", "seed", "harmonics", "interpolation"})
"""Trajectory fields that are not numbers to search (kinds, counts, files, integer seeds)."""
_UNITS = {
    "offset": "rad",
    "amplitude": "rad",
    "omega": "rad/s",
    "phase": "rad",
    "duration": "s",
    "base_frequency": "Hz",
    "a": "rad/s",
    "b": "rad/s",
    "position": "rad",
    "start": "rad",
    "omega_n": "rad/s",
}
"""Units of the searchable trajectory parameters (revolute joints; their spec field descriptions)."""


# -- the space -----------------------------------------------------------------------


@dataclass(frozen=True)
class Dimension:
    """One searched number: ``name`` (``omega``, ``amplitude[2]``, ``a[1,3]``; 1-based), its range and unit."""

    name: str
    low: float
    high: float
    unit: str
    param: str
    index: tuple[int, ...] = ()


@dataclass(frozen=True)
class Space:
    """A trajectory family with bounded parameters (`build_space`); points are (d,) arrays in physical units."""

    base: dict[str, Any]
    dimensions: tuple[Dimension, ...]
    shapes: dict[str, tuple[int, ...]]

    @property
    def low(self) -> np.ndarray:
        """Lower bounds (d,)."""
        return np.array([dim.low for dim in self.dimensions])

    @property
    def high(self) -> np.ndarray:
        """Upper bounds (d,)."""
        return np.array([dim.high for dim in self.dimensions])

    @property
    def d(self) -> int:
        """Number of dimensions."""
        return len(self.dimensions)

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Points (…, d) scaled to [0, 1]^d."""
        return (np.asarray(x, dtype=float) - self.low) / (self.high - self.low)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Points (…, d) of [0, 1]^d in physical units."""
        return self.low + np.asarray(u, dtype=float) * (self.high - self.low)

    def trajectory(self, x: np.ndarray) -> dict[str, Any]:
        """The trajectory spec data of point ``x`` (validates as a `robctl.trajectories.TrajectorySpec`).

        Bounded coefficient tables replace the base's random ones (``harmonics``,
        ``amplitude`` and ``seed`` are dropped then).
        """
        values = {param: np.zeros(shape) for param, shape in self.shapes.items()}
        for dim, value in zip(self.dimensions, np.asarray(x, dtype=float)):
            values[dim.param][dim.index] = value
        tables = set(_TABLES.get(self.base.get("kind", ""), ())) & set(self.shapes)
        drop = ("harmonics", "amplitude", "seed") if tables else ()
        data = {key: value for key, value in self.base.items() if key not in drop}
        for param, array in values.items():
            data[param] = float(array) if array.ndim == 0 else array.tolist()
        return data

    def parameters(self, x: np.ndarray) -> dict[str, float]:
        """Dimension name → value of point ``x``."""
        return {dim.name: float(value) for dim, value in zip(self.dimensions, np.asarray(x, dtype=float))}

    def sobol(self, count: int, seed: int, skip: int = 0) -> np.ndarray:
        """Points ``skip … skip + count − 1`` of the seed's scrambled Sobol sequence (count, d)."""
        from scipy.stats import qmc

        engine = qmc.Sobol(self.d, scramble=True, seed=np.random.default_rng([seed, 25]))
        if skip:
            engine.fast_forward(skip)
        with warnings.catch_warnings():  # "balance properties" of counts that are not powers of 2
            warnings.simplefilter("ignore", UserWarning)
            return self.from_unit(engine.random(count))

    def uniform(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """``count`` uniform random points (count, d)."""
        return self.from_unit(rng.random((count, self.d)))


def build_space(spec: TestSpace, n_joints: int, where: str = "identification.select.space") -> Space:
    """The dimensions of a `TestSpace` for a robot of ``n_joints`` joints.

    Raises
    ------
    SpecError
        A bound that is not ``[low, high]`` with finite low < high (or one pair
        per joint), a parameter the trajectory kind does not have or that is
        not a number, a parameter both given and bounded, or a trajectory that
        does not validate at the centre of the space (path under ``where``).
    """
    from ..trajectories import TrajectorySpec

    kind = spec.trajectory.get("kind")
    model = _trajectory_model(kind, where)
    tables = _TABLES.get(kind, ())
    dims: list[Dimension] = []
    shapes: dict[str, tuple[int, ...]] = {}
    for param, bound in spec.bounds.items():
        key = f"{where}.bounds.{param}"
        if param not in model.model_fields or param in _NOT_SEARCHED:
            known = ", ".join(sorted(set(model.model_fields) - _NOT_SEARCHED))
            raise SpecError(f"{kind} trajectories have no number parameter {param!r} (searchable: {known})", path=key)
        if param in spec.trajectory:
            raise SpecError(f"{param} is both given in the trajectory and bounded: give it in one place", path=key)
        if param in tables:
            harmonics = spec.trajectory.get("harmonics")
            if not isinstance(harmonics, int) or isinstance(harmonics, bool) or harmonics < 1:
                raise SpecError(f"bounding {param} needs harmonics: L (a positive integer) in the trajectory", path=key)
            shape: tuple[int, ...] = (n_joints, harmonics)
        else:
            shape = () if np.ndim(bound) == 1 else (n_joints,)
        pairs = _pairs(bound, shape, key)
        shapes[param] = shape
        unit = _UNITS.get(param, "")
        for index in np.ndindex(*shape) if shape else [()]:
            low, high = pairs[index] if shape and pairs.ndim > 1 else pairs
            label = param + ("[" + ",".join(str(i + 1) for i in index) + "]" if index else "")
            dims.append(Dimension(label, float(low), float(high), unit, param, tuple(index)))
    space = Space(dict(spec.trajectory), tuple(dims), shapes)
    from pydantic import TypeAdapter, ValidationError

    try:
        TypeAdapter(TrajectorySpec).validate_python(space.trajectory((space.low + space.high) / 2))
    except ValidationError as err:
        first = err.errors()[0]
        loc = ".".join(str(part) for part in first["loc"][1:])
        raise SpecError(
            f"the space's trajectory: {first['msg']}", path=f"{where}.trajectory.{loc}".rstrip(".")
        ) from None
    return space


def _trajectory_model(kind: Any, where: str) -> Any:
    """The pydantic model of trajectory ``kind`` (SpecError naming ``where.trajectory.kind``)."""
    from ..trajectories import TrajectorySpec

    models = typing.get_args(typing.get_args(TrajectorySpec)[0])  # Annotated[Union[...], Field] → the models
    choices = {typing.get_args(model.model_fields["kind"].annotation)[0]: model for model in models}
    if kind not in choices:
        raise SpecError(
            f"unknown trajectory kind {kind!r} (one of {', '.join(sorted(choices))})", path=f"{where}.trajectory.kind"
        )
    return choices[kind]


def _pairs(bound: Any, shape: tuple[int, ...], key: str) -> np.ndarray:
    """``bound`` as an array of [low, high] pairs: (2,), or shape + (2,); SpecError naming ``key``."""
    try:
        pairs = np.asarray(bound, dtype=float)
    except (TypeError, ValueError):
        raise SpecError("expected [low, high] or one [low, high] per joint", path=key) from None
    ok_shapes = [(2,), (*shape, 2)] if shape else [(2,)]
    if pairs.shape not in ok_shapes:
        want = "[low, high]" + (f" or {shape[0]} pairs (one per joint)" if len(shape) == 1 else "")
        if len(shape) == 2:
            want = f"[low, high] (every coefficient) or {shape[0]} rows of {shape[1]} pairs"
        raise SpecError(f"expected {want}, got {np.shape(bound)}", path=key)
    if not np.all(np.isfinite(pairs)) or np.any(pairs[..., 0] >= pairs[..., 1]):
        raise SpecError("every bound must be finite with low < high", path=key)
    if pairs.ndim == 1 and shape:
        pairs = np.broadcast_to(pairs, (*shape, 2))
    return pairs


def space_limit_violations(space: Space, robot: Robot, points: int = 64) -> list[str]:
    """Messages for space points whose reference leaves the robot's URDF position or velocity limits.

    The reference is evaluated at the corners of the space (up to 8
    dimensions) and at ``points`` Sobol points, on a 100 Hz grid; an empty
    list when every one stays inside. It is a check of the space, not a proof:
    each test is checked again when it runs (`robctl.reference_limits`).
    """
    from pydantic import TypeAdapter

    from ..reference_limits import reference_limit_violations
    from ..trajectories import TrajectorySpec, build_trajectory

    adapter = TypeAdapter(TrajectorySpec)
    corners = np.array(list(np.ndindex(*(2,) * space.d)), dtype=float) if space.d <= 8 else np.empty((0, space.d))
    found: list[str] = []
    for x in np.vstack([space.from_unit(corners), space.sobol(points, seed=0)]):
        traj = build_trajectory(adapter.validate_python(space.trajectory(x)), robot.n)
        t = np.arange(0.0, traj.duration, 0.01)
        ref = traj.evaluate(t)
        hits = reference_limit_violations(
            robot.joint_names, robot.joint_types, t, ref.q, ref.dq, robot.position_limit, robot.velocity_limit
        )
        for hit in hits:
            found.append(f"at {_format_point(space, x)}: {hit.message()}")
        if found:
            return found
    return found


def _format_point(space: Space, x: np.ndarray) -> str:
    return ", ".join(f"{name} = {value:.4g}" for name, value in space.parameters(x).items())


# -- the objective -------------------------------------------------------------------


def violation(uset: UncertaintySet, robot: Robot, samples: Samples) -> float:
    """The falsification objective of a test: its worst signed normalised violation of the set.

    ``max over samples k and joints j of max(l_kj − τ_kj, τ_kj − u_kj) / (u_kj − l_kj)``,
    with [l, u] the set's predicted torque interval at the sample
    (`robctl.identify.report.interval_of`): > 0 where the test falsifies the
    set (by that many interval widths), ≤ 0 inside. A width below
    1e-9·max(1, max|τ|) N·m counts as that; a non-finite torque gives +inf.
    """
    lower, upper = interval_of(uset, robot, samples)
    tau = samples.tau
    finite = np.isfinite(tau)
    if not finite.all():
        return math.inf
    floor = 1e-9 * max(1.0, float(np.max(np.abs(tau), initial=0.0)))
    width = np.maximum(upper - lower, floor)
    excess = np.maximum(lower - tau, tau - upper) / width
    return float(np.max(excess))


# -- the Gaussian process ----------------------------------------------------------------


@dataclass(frozen=True)
class Assessment:
    """What the Gaussian process says about the space now.

    Attributes
    ----------
    max_probability : float
        Largest P(v > 0) of a new test over the space (the stop rule's number).
    argmax : ndarray, shape (d,)
        Where (physical units).
    mean_probability : float
        P(v > 0) averaged over `MEAN_POINTS` Sobol points of the space: the
        predicted failure rate of a uniformly random test (what held-out random
        tests measure).
    stop : bool
        ``max_probability < stop_probability``.
    """

    max_probability: float
    argmax: np.ndarray
    mean_probability: float
    stop: bool


class ViolationModel:
    """A Gaussian process of the transformed objective ``asinh(v / V_SCALE)`` over the unit-scaled space."""

    def __init__(self, space: Space, seed: int, length_scale: float = 0.25) -> None:
        self.space, self.seed, self.length_scale = space, seed, length_scale
        self.gp: Any = None

    def fit(self, X: np.ndarray, y: np.ndarray, kernel: Any = None) -> ViolationModel:
        """Fit to tests ``X`` (k, d) with objectives ``y`` (k,); ``kernel``: keep these hyperparameters."""
        from sklearn.exceptions import ConvergenceWarning
        from sklearn.gaussian_process import GaussianProcessRegressor
        from sklearn.gaussian_process.kernels import ConstantKernel, Matern, WhiteKernel

        if kernel is None:
            kernel = ConstantKernel(1.0, SIGNAL_VARIANCE) * Matern(
                length_scale=np.full(self.space.d, self.length_scale),
                length_scale_bounds=(min(SHORTEST_LENGTH, self.length_scale), self.length_scale),
                nu=2.5,
            ) + WhiteKernel(1e-3, NOISE_VARIANCE)
            optimizer: Any = "fmin_l_bfgs_b"
        else:
            optimizer = None
        self.gp = GaussianProcessRegressor(
            kernel,
            normalize_y=False,
            optimizer=optimizer,
            n_restarts_optimizer=4 if optimizer else 0,
            random_state=np.random.RandomState(self.seed),
        )
        target = np.arcsinh(np.clip(np.asarray(y, dtype=float), -1e6, 1e6) / V_SCALE)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)
            self.gp.fit(self.space.to_unit(X), target)
        return self

    def _z(self, U: np.ndarray) -> np.ndarray:
        """μ/σ at unit-scaled points (m, d)."""
        mean, std = self.gp.predict(np.atleast_2d(U), return_std=True)
        return mean / np.maximum(std, 1e-12)

    def probability(self, X: np.ndarray) -> np.ndarray:
        """P(v > 0) of a new test at points ``X`` (m, d), physical units."""
        from scipy.special import ndtr

        return ndtr(self._z(self.space.to_unit(X)))

    def _maximise(self) -> tuple[np.ndarray, float]:
        """The unit-scaled point of largest μ/σ and its value (Sobol candidates, then L-BFGS-B)."""
        from scipy.optimize import minimize

        candidates = self.space.to_unit(self.space.sobol(CANDIDATES, self.seed, skip=1 << 20))
        z = self._z(candidates)
        best_u, best_z = candidates[int(np.argmax(z))], float(np.max(z))
        for start in candidates[np.argsort(-z)[:POLISHED]]:
            res = minimize(lambda u: -self._z(u)[0], start, method="L-BFGS-B", bounds=[(0.0, 1.0)] * self.space.d)
            if np.isfinite(res.fun) and -res.fun > best_z:
                best_u, best_z = np.clip(res.x, 0.0, 1.0), float(-res.fun)
        return best_u, best_z

    def assess(self, stop_probability: float) -> Assessment:
        """The largest and mean probability of a failing test over the space, and whether to stop."""
        from scipy.special import ndtr

        u, z = self._maximise()
        grid = self.space.to_unit(self.space.sobol(MEAN_POINTS, self.seed + 1))
        mean = float(np.mean(ndtr(self._z(grid))))
        top = float(ndtr(z))
        return Assessment(top, self.space.from_unit(u), mean, top < stop_probability)

    def propose(self, count: int, X: np.ndarray, y: np.ndarray) -> np.ndarray:
        """``count`` tests of largest P(v > 0), the later ones by the constant liar (lie: min of ``y``)."""
        chosen: list[np.ndarray] = []
        model = self
        X_lied, y_lied = np.asarray(X, dtype=float), np.asarray(y, dtype=float)
        for _ in range(count):
            u, _z = model._maximise()
            x = self.space.from_unit(u)
            chosen.append(x)
            X_lied, y_lied = np.vstack([X_lied, x]), np.append(y_lied, np.min(y))
            model = ViolationModel(self.space, self.seed, self.length_scale).fit(X_lied, y_lied, kernel=self.gp.kernel_)
        return np.array(chosen)


def next_tests(
    space: Space, options: SelectOptions, X: np.ndarray, y: np.ndarray, count: int
) -> tuple[np.ndarray, str, Assessment | None]:
    """The next ``count`` tests after tests ``X`` (k, d) with objectives ``y`` (k,) against the current set.

    Returns
    -------
    points : ndarray, shape (count, d)
        Fewer than ``options.initial`` tests so far: the next points of the
        scrambled Sobol sequence; else the Gaussian process's choice
        (``bayesian``) or uniform draws from a generator seeded by
        (``options.seed``, k), so they do not depend on anything but the count.
    origin : str
        ``"sobol"``, ``"bayesian"`` or ``"random"``.
    assessment : Assessment or None
        Of the Gaussian process fitted to (X, y), once there are ``initial`` tests.
    """
    choice = choose_tests(space, options, X, y, count)
    return choice.points, choice.origin, choice.assessment


@dataclass(frozen=True)
class Choice:
    """`choose_tests`'s answer: the points, how they were chosen, the model's view and its P(v > 0) at them."""

    points: np.ndarray
    origin: str
    assessment: Assessment | None
    probabilities: np.ndarray | None


def choose_tests(space: Space, options: SelectOptions, X: np.ndarray, y: np.ndarray, count: int) -> Choice:
    """`next_tests` with the model's P(v > 0) at each chosen point (``bayesian``; None otherwise)."""
    X = np.asarray(X, dtype=float).reshape(-1, space.d)
    y = np.asarray(y, dtype=float)
    k = len(X)
    if k < options.initial:
        return Choice(space.sobol(count, options.seed, skip=k), "sobol", None, None)
    model = ViolationModel(space, options.seed, options.length_scale).fit(X, y)
    assessment = model.assess(options.stop_probability)
    if options.kind == "random":
        return Choice(space.uniform(count, np.random.default_rng([options.seed, 26, k])), "random", assessment, None)
    points = model.propose(count, X, y) if count else np.empty((0, space.d))
    return Choice(points, "bayesian", assessment, model.probability(points) if count else None)


# -- the loop ------------------------------------------------------------------------


@dataclass
class TestRecord:
    """One test of the loop.

    Attributes
    ----------
    index : int
        0-based, in the order the tests were chosen.
    x : ndarray, shape (d,)
        Its parameters.
    origin : str
        ``sobol``, ``bayesian`` or ``random``.
    objective_when_run : float or None
        `violation` against the set when it ran (None: an initial test with no set yet).
    violated : bool
        ``objective_when_run > 0``.
    added : bool
        Its data joined the training set.
    file : str or None
        Its run file (or log), where there is one.
    probability_when_chosen : float or None
        P(v > 0) the model gave it when it was chosen (None for Sobol and random tests).
    objective : float
        `violation` against the final set.
    """

    __test__ = False  # not a pytest test class, despite its name

    index: int
    x: np.ndarray
    origin: str
    objective_when_run: float | None
    violated: bool
    added: bool
    file: str | None = None
    probability_when_chosen: float | None = None
    objective: float = math.nan


@dataclass
class SelectionResult:
    """What `select_tests` did: the tests, the model after each round, why it stopped, the final fit."""

    space: Space
    options: SelectOptions
    tests: list[TestRecord]
    rounds: list[dict[str, Any]]
    stop: dict[str, Any]
    fit: IdentificationResult
    warnings: list[str] = field(default_factory=list)

    @property
    def first_violation(self) -> int | None:
        """1-based number of tests run up to and including the first violating one (None: none violated)."""
        return next((rec.index + 1 for rec in self.tests if rec.violated), None)

    def report(self) -> dict[str, Any]:
        """The JSON-ready block (``report["select"]`` of an identification report)."""
        opts = self.options
        return {
            "kind": opts.kind,
            "budget": opts.budget,
            "initial": opts.initial,
            "batch": opts.batch,
            "stop_probability": opts.stop_probability,
            "seed": opts.seed,
            "dimensions": [
                {"name": dim.name, "low": dim.low, "high": dim.high, "unit": dim.unit} for dim in self.space.dimensions
            ],
            "tests": [_test_row(self.space, rec) for rec in self.tests],
            "rounds": self.rounds,
            "first_violation": self.first_violation,
            "stop": self.stop,
            "warnings": list(self.warnings),
        }


def _test_row(space: Space, rec: TestRecord) -> dict[str, Any]:
    return {
        "index": rec.index,
        "origin": rec.origin,
        "parameters": space.parameters(rec.x),
        "objective_when_run": _num(rec.objective_when_run),
        "violated": rec.violated,
        "added": rec.added,
        "file": rec.file,
        "probability_when_chosen": _num(rec.probability_when_chosen),
        "objective": _num(rec.objective),
    }


def _num(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def _round_row(space: Space, tests: int, assessment: Assessment) -> dict[str, Any]:
    return {
        "tests": tests,
        "max_probability": assessment.max_probability,
        "mean_probability": assessment.mean_probability,
        "argmax": space.parameters(assessment.argmax),
    }


RunBatch = Callable[[list[np.ndarray], int], list[Samples]]
"""``run_batch(points, first_index)``: run the tests at ``points`` (numbered from ``first_index``), their samples in order."""
Fit = Callable[[Samples], IdentificationResult]
"""``fit(training)``: the identification of the training samples."""


def select_tests(
    space: Space,
    options: SelectOptions,
    run_batch: RunBatch,
    fit: Fit,
    robot: Robot,
    baseline: Sequence[Samples] = (),
    files: Callable[[int], str | None] | None = None,
) -> SelectionResult:
    """The active identification loop (seed 001 §IV; module docstring for the choices).

    1. Run ``options.initial`` scrambled-Sobol tests and fit the set to the
       baseline and all of them.
    2. Fit the Gaussian process to every test's objective against the current
       set (`next_tests`); stop if its largest P(v > 0) over the space is below
       ``options.stop_probability``.
    3. Run the next ``options.batch`` tests (``bayesian``: the model's choice;
       ``random``: uniform draws) — ``run_batch`` may run them in parallel.
    4. A test that violates the set (v > 0) joins the training set; the set is
       refitted and every test's objective recomputed against it. A refit
       moves the set, so an earlier test that was inside may now be outside:
       such a test joins the training set too, and the set is refitted again,
       until every test that falsifies the set is training data.
    5. Repeat from 2 until the budget is spent; the model is fitted and
       assessed once more at the end, so ``stop`` always says what it predicts.

    Parameters
    ----------
    space, options
        The test space and the loop's settings.
    run_batch : callable
        ``run_batch(points, first_index) -> [Samples, ...]``, one per point, in order.
    fit : callable
        ``fit(training_samples) -> IdentificationResult``.
    robot : Robot
        For the objective's regressors.
    baseline : sequence of Samples
        Data fitted with the tests (e.g. an excitation's runs); may be empty.
    files : callable, optional
        ``files(index)``: the run file (or log) of test ``index``, for the report.

    Returns
    -------
    SelectionResult
        Deterministic given its inputs: it depends on the tests' data, never
        on the order in which ``run_batch`` finished them.
    """
    base = list(baseline)
    points = space.sobol(options.initial, options.seed)
    data = run_batch(list(points), 0)
    baseline_set = fit(concatenate_samples(base)).uset if base else None
    tests = []
    for i, (x, s) in enumerate(zip(points, data)):
        v = None if baseline_set is None else violation(baseline_set, robot, s)
        tests.append(TestRecord(i, x, "sobol", v, v is not None and v > 0, True, files(i) if files else None))
    training = base + list(data)
    result, objectives = _refit(tests, data, training, [], fit, robot)
    rounds: list[dict[str, Any]] = []
    reason = "budget"
    while True:
        count = min(options.batch, options.budget - len(tests))
        choice = choose_tests(space, options, np.array([rec.x for rec in tests]), np.array(objectives), count)
        rounds.append(_round_row(space, len(tests), choice.assessment))
        if choice.assessment.stop:
            reason = "probability"
            break
        if count <= 0:
            break
        first = len(tests)
        new = run_batch(list(choice.points), first)
        added = []
        for k, (x, s) in enumerate(zip(choice.points, new)):
            v = violation(result.uset, robot, s)
            chance = None if choice.probabilities is None else float(choice.probabilities[k])
            tests.append(
                TestRecord(first + k, x, choice.origin, v, v > 0, v > 0, files(first + k) if files else None, chance)
            )
            data.append(s)
            objectives.append(v)
            if v > 0:
                added.append(s)
        if added:
            result, objectives = _refit(tests, data, training, added, fit, robot)
    for rec, v in zip(tests, objectives):
        rec.objective = v
    last = rounds[-1]
    stop = {"reason": reason, "tests": len(tests), **{key: last[key] for key in last if key != "tests"}}
    notes = []
    if result.report.get("safety_factor") == 1.0:
        notes.append(
            "safety factor β = 1: the fitted set touches its training tests, so P(violation) stays near 1/2 beside "
            "them and the stop rule can hardly fire; use a safety factor > 1 (seed 001 §IV-D)"
        )
    return SelectionResult(space, options, tests, rounds, stop, result, notes)


def _refit(
    tests: list[TestRecord],
    data: list[Samples],
    training: list[Samples],
    added: list[Samples],
    fit: Fit,
    robot: Robot,
) -> tuple[IdentificationResult, list[float]]:
    """Fit ``training + added`` (appended in place), then add every test still outside and fit again, until none.

    Returns the fit and every test's objective against its set. Terminates:
    each repetition adds at least one of the finitely many tests.
    """
    training += added
    while True:
        result = fit(concatenate_samples(training))
        objectives = [violation(result.uset, robot, s) for s in data]
        outside = [i for i, v in enumerate(objectives) if v > 0 and not tests[i].added]
        if not outside:
            return result, objectives
        for i in outside:
            tests[i].added = True
            training.append(data[i])
