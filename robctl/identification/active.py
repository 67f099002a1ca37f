"""Active identification: choose the next test by Bayesian optimisation, stop on a probability of failure.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §IV before
Fig. 6. The seed collects its data by repeating one trajectory and stops
"manually … with L = 22254"; it names the alternative without building it:
"choose test cases that bring the most probable improvements using Bayesian
optimization. The resulting Gaussian process model is then also used as a
test end criterion by defining a lower threshold for the probability of a
failing test case". This module builds that loop for robctl's
reachset-conformant fit (`robctl.identification.fit`) over a test space
(`robctl.identification.space`).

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
- **The chosen point** is snapped to a grid of 1/`CHOICE_GRID` of each
  range, so that the loop makes the same choices on every machine (the
  floating-point round-off of another CPU's BLAS kernels moves the
  optimiser's point by about 1e-9 of a range, and the loop amplifies it).
- **Batches** of ``batch`` tests (run in parallel) by the constant liar
  (Ginsbourger et al., 2010): each chosen test is added to the model with
  the lowest objective seen so far ("it did not violate") and the next one
  is chosen with the hyperparameters kept.
- **The stop rule**: the largest P(v > 0) over the space below
  ``stop_probability``, checked after every refit. With the safety factor β = 1
  the fitted set touches its training data (v = 0 at the tests whose samples
  are active constraints), so P(v > 0) stays near 1/2 next to them and the
  rule cannot fire: use β > 1 (seed 001 §IV-D), which leaves each training test
  about (β − 1)/(2β) widths inside (`select_tests` warns). A test that
  falsified the set is training data after the refit, with that objective:
  the model learns where the set now holds, not where it had to grow, so the
  rule can fire right after a violation once the tests cover the space.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..robots import Robot
from ..uncertainty import UncertaintySet
from .data import Samples, concatenate_samples
from .fit import IdentificationResult
from .report import interval_of
from .space import Dimension, Space, build_space, space_limit_violations
from .spec import SelectOptions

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
CHOICE_GRID = 1000
"""A chosen test lies on a grid of 1/CHOICE_GRID of each range (`ViolationModel.propose`), so round-off does not
steer the loop: one machine's BLAS kernel moves the optimiser's point by about 1e-9 of a range and, unsnapped, the
loop's later choices drift apart (measured with ``OPENBLAS_CORETYPE``); a tenth of a per cent of a range is far
below what a test's tracking reproduces."""
MEAN_POINTS = 1024
"""Sobol points over which the mean probability of a failing test is averaged."""
# -- the objective -------------------------------------------------------------------


def violation(uset: UncertaintySet, robot: Robot, samples: Samples) -> float:
    """The falsification objective of a test: its worst signed normalised violation of the set.

    ``max over samples k and joints j of max(l_kj − τ_kj, τ_kj − u_kj) / (u_kj − l_kj)``,
    with [l, u] the set's predicted torque interval at the sample
    (`robctl.identification.report.interval_of`): > 0 where the test falsifies the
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
            x = self.space.from_unit(np.round(u * CHOICE_GRID) / CHOICE_GRID)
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
        return {
            **settings_block(self.options, self.space),
            "tests": [_test_row(self.space, rec) for rec in self.tests],
            "rounds": self.rounds,
            "first_violation": self.first_violation,
            "stop": self.stop,
            "warnings": list(self.warnings),
        }


def settings_block(options: SelectOptions, space: Space) -> dict[str, Any]:
    """The loop's settings and the space's dimensions: the head of every ``select`` block (run report, ``status``)."""
    return {
        "kind": options.kind,
        "budget": options.budget,
        "initial": options.initial,
        "batch": options.batch,
        "stop_probability": options.stop_probability,
        "seed": options.seed,
        "dimensions": [{"name": d.name, "low": d.low, "high": d.high, "unit": d.unit} for d in space.dimensions],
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


class TestSelection:
    """The loop's state, asked for tests and told their data (scikit-optimize's ask/tell): `select_tests` drives it.

    ``ask(count)`` gives the next tests (`Choice`: the first ``options.initial``
    from the scrambled Sobol sequence, then the model's or random choice, with
    the model's `Assessment`); ``tell(choice_or_points, samples)`` records a
    round of tests run with their data. The rule (seed 001 §IV; module
    docstring for the choices):

    - the baseline and the first round (the ``initial`` Sobol tests) are
      fitted together;
    - every later test is checked against the set fitted before its round; a
      test that violates it (v > 0) joins the training set and the set is
      refitted. A refit moves the set, so an earlier test that was inside may
      now be outside: such a test joins the training set too and the set is
      refitted again, until every test that falsifies the set is training
      data. Tests that held stay out of the fit, so the model learns from
      their objectives as from held-out tests;
    - every test's objective is recomputed against each new set.

    ``propose``/``status`` on a real robot replay the recorded tests through
    the same object, so they apply exactly this rule.
    """

    __test__ = False  # not a pytest test class, despite its name

    def __init__(
        self, space: Space, options: SelectOptions, fit: Fit, robot: Robot, baseline: Sequence[Samples] = ()
    ) -> None:
        self.space, self.options, self._fit, self.robot = space, options, fit, robot
        self.baseline = list(baseline)
        self.tests: list[TestRecord] = []
        self.data: list[Samples] = []
        self.objectives: list[float] = []
        self.training: list[Samples] = list(self.baseline)
        self.result: IdentificationResult | None = None
        self.rounds: list[dict[str, Any]] = []

    def ask(self, count: int) -> Choice:
        """The next ``count`` tests and the model's view of the tests so far (none before ``initial`` are told)."""
        X = np.array([rec.x for rec in self.tests]).reshape(-1, self.space.d)
        return choose_tests(self.space, self.options, X, np.array(self.objectives), count)

    def tell(self, choice: Choice | np.ndarray, samples: Sequence[Samples], files: Sequence[str | None] = ()) -> None:
        """Record a round of tests (a `Choice` from `ask`, or their points) with their data, in order."""
        if isinstance(choice, Choice):
            points, origin, chances = choice.points, choice.origin, choice.probabilities
        else:
            points, origin, chances = np.asarray(choice, dtype=float).reshape(-1, self.space.d), None, None
        if len(points) != len(samples):
            raise ValueError(f"{len(points)} tests told with {len(samples)} samples")
        first = len(self.tests)
        if self.result is None and self.baseline:
            self.result = self._fit(concatenate_samples(self.baseline))
        initial = first < self.options.initial  # the first round: fitted whole, checked against the baseline's set
        added = []
        for k, (x, s) in enumerate(zip(points, samples)):
            v = None if self.result is None else violation(self.result.uset, self.robot, s)
            joins = initial or (v is not None and v > 0)
            rec = TestRecord(
                first + k,
                np.asarray(x, dtype=float),
                origin or ("sobol" if initial else self.options.kind),
                v,
                v is not None and v > 0,
                joins,
                files[k] if k < len(files) else None,
                None if chances is None else float(chances[k]),
            )
            self.tests.append(rec)
            self.data.append(s)
            self.objectives.append(math.nan if v is None else v)
            if joins:
                added.append(s)
        if added:
            self._refit(added)

    def _refit(self, added: list[Samples]) -> None:
        """Fit ``training + added``, then add every test still outside and fit again, until none is.

        Terminates: each repetition adds at least one of the finitely many tests.
        """
        self.training += added
        while True:
            self.result = self._fit(concatenate_samples(self.training))
            self.objectives = [violation(self.result.uset, self.robot, s) for s in self.data]
            outside = [i for i, v in enumerate(self.objectives) if v > 0 and not self.tests[i].added]
            if not outside:
                return
            for i in outside:
                self.tests[i].added = True
                self.training.append(self.data[i])

    def record_round(self, assessment: Assessment) -> None:
        """Keep the model's view after a round (``rounds`` of the report)."""
        self.rounds.append(_round_row(self.space, len(self.tests), assessment))

    def warnings(self) -> list[str]:
        """Notes on the loop's settings (β = 1)."""
        if self.result is not None and self.result.report.get("safety_factor") == 1.0:
            return [
                "safety factor β = 1: the fitted set touches its training tests, so P(violation) stays near 1/2 "
                "beside them and the stop rule can hardly fire; use a safety factor > 1 (seed 001 §IV-D)"
            ]
        return []

    def finish(self, reason: str) -> SelectionResult:
        """The result: every test's objective against the final set, the stop (from the last round), the fit."""
        for rec, v in zip(self.tests, self.objectives):
            rec.objective = v
        last = self.rounds[-1]
        stop = {"reason": reason, "tests": len(self.tests), **{key: last[key] for key in last if key != "tests"}}
        return SelectionResult(self.space, self.options, self.tests, self.rounds, stop, self.result, self.warnings())


def select_tests(
    space: Space,
    options: SelectOptions,
    run_batch: RunBatch,
    fit: Fit,
    robot: Robot,
    baseline: Sequence[Samples] = (),
    files: Callable[[int], str | None] | None = None,
) -> SelectionResult:
    """The active identification loop (seed 001 §IV; the rule is `TestSelection`'s).

    1. Run ``options.initial`` scrambled-Sobol tests and fit the set to the
       baseline and all of them.
    2. Fit the Gaussian process to every test's objective against the current
       set; stop if its largest P(v > 0) over the space is below
       ``options.stop_probability``.
    3. Run the next ``options.batch`` tests (``bayesian``: the model's choice;
       ``random``: uniform draws) — ``run_batch`` may run them in parallel.
    4. A test that violates the set joins the training set and the set is
       refitted (`TestSelection.tell`).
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
    selection = TestSelection(space, options, fit, robot, baseline)
    count = options.initial
    while True:
        choice = selection.ask(count)
        if choice.assessment is not None:
            selection.record_round(choice.assessment)
            if choice.assessment.stop:
                return selection.finish("probability")
        if count <= 0:
            return selection.finish("budget")
        first = len(selection.tests)
        samples = run_batch(list(choice.points), first)
        selection.tell(choice, samples, [files(first + k) if files else None for k in range(len(samples))])
        count = min(options.batch, options.budget - len(selection.tests))


__all__ = [
    "Assessment",
    "TestSelection",
    "Choice",
    "Dimension",
    "SelectionResult",
    "Space",
    "TestRecord",
    "ViolationModel",
    "build_space",
    "choose_tests",
    "next_tests",
    "select_tests",
    "space_limit_violations",
    "violation",
]
