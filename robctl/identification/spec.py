"""The ``identification:`` section of a spec and the fit options (schema only, no solver).

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C and §IV
(zero-phase filtering; safety factor β of §IV-D). `robctl.spec` imports this
module; the solver lives in `robctl.identification.conformance`.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from ..controllers import ControllerSpec
from ..schema import SpecModel
from ..sensors import SensorSpec
from ..trajectories import TrajectorySpec
from ..uncertainty import ParameterChoice, UncertaintySpec


class DerivativeFilter(SpecModel):
    """Zero-phase filtering and differentiation of measured positions (and torque).

    ``butterworth``: ``scipy.signal.sosfiltfilt`` of an order-``order``
    Butterworth low-pass at ``cutoff_hz``, then central differences
    (``numpy.gradient``) for q̇ and q̈. ``savgol``: Savitzky–Golay
    smoothing and differentiation of polynomial order 5 (q̈ from a local
    quintic fit) over ``window`` samples, by default from the cut-off by
    Schafer's rule (R. W. Schafer, "What is a Savitzky-Golay filter?", IEEE
    Signal Processing Magazine 28(4), 2011: f_c ≈ (N+1)/(3.2M − 4.6) of
    Nyquist for a window of 2M+1 samples and order N). The first and last
    ``trim_s`` seconds (edge transients; default 4/cutoff_hz, measured on
    robctl data to bring the edge error to the noise floor) are dropped.
    """

    method: Literal["butterworth", "savgol"] = "butterworth"
    cutoff_hz: float = Field(10.0, gt=0, description="low-pass cut-off, Hz")
    order: int = Field(4, ge=1, le=10, description="Butterworth order")
    window: int | None = Field(None, ge=5, description="Savitzky–Golay window, samples (odd)")
    filter_torque: bool = Field(True, description="filter the measured torque with the same filter")
    trim_s: float | None = Field(None, ge=0, description="edge samples dropped, s; default 4/cutoff_hz")


class FitOptions(SpecModel):
    """How the bounds are fitted (``identification.fit`` of a spec; ``robctl identify`` options)."""

    structure: Literal["box", "uncertainty"] | UncertaintySpec = Field(
        "uncertainty",
        description="box: one generator per parameter; uncertainty: the spec's "
        "`uncertainty:` set (its generators and bounds are the prior); or an "
        "uncertainty section",
    )
    norm: Literal[1, 2] = Field(1, description="1: summed width (LP); 2: summed squared width (QP)")
    safety_factor: float = Field(1.0, ge=1.0, description="β: the fitted set is enlarged by β (seed 001 §IV-D)")
    filter: DerivativeFilter = DerivativeFilter()
    stride: int = Field(1, ge=1, description="use every stride-th sample")
    test_end_levels: int = Field(0, ge=0, le=12, description="rows of the test-end table (0: none)")


GAP_STEPS = 3.0
"""Default ``max_gap_s``: a step longer than this many nominal sample times is a gap."""


class DataOptions(SpecModel):
    """How measured logs are read (``robctl identify`` options; `robctl.identification.data.load_segments`).

    Ingest runs in one place, in this order: name-matched columns
    (``effort``, ``torque_per_amp``), the ``window`` crop, finiteness
    (``drop_nonfinite``), time order (duplicated stamps dropped, time going
    backwards refused), segments split at gaps longer than ``max_gap_s``,
    resampling of each segment onto a uniform grid of step ``1/rate_hz``
    (default: the median step) where its stamps are not uniform, then the
    zero-phase filter (`DerivativeFilter`) per segment.
    """

    rate_hz: float | None = Field(None, gt=0, description="resampling rate, Hz (default: the median step's)")
    max_gap_s: float | None = Field(
        None, gt=0, description=f"longest step inside a segment, s (default: {GAP_STEPS:g} nominal steps)"
    )
    window: tuple[float, float] | None = Field(None, description="crop each file to [start, end], s")
    drop_nonfinite: bool = Field(False, description="drop non-finite samples (a gap) instead of refusing")
    effort: Literal["torque", "current"] = Field(
        "torque", description="what the effort columns hold: torque (N·m) or motor current (A, times torque_per_amp)"
    )
    torque_per_amp: dict[str, float] | None = Field(
        None, description="signed N·m/A per joint (default: the sidecar's joints.<joint>.torque_per_amp)"
    )

    @field_validator("torque_per_amp")
    @classmethod
    def _nonzero_gains(cls, value: dict[str, float] | None) -> dict[str, float] | None:
        for joint, gain in (value or {}).items():
            if gain == 0:
                raise ValueError(f"torque_per_amp of joint {joint} is 0: the gain is signed N·m/A, never zero")
        return value

    @model_validator(mode="after")
    def _window_order(self) -> DataOptions:
        if self.window is not None and not self.window[0] < self.window[1]:
            raise ValueError(f"window start {self.window[0]:g} s is not before its end {self.window[1]:g} s")
        return self


class TestSpace(SpecModel):
    """The family of tests active identification chooses from (``identification.select.space``).

    ``trajectory`` is a trajectory spec without the searched parameters
    (e.g. ``{kind: sinusoid, offset: 0.0, duration: 4.0}``); ``bounds`` gives
    each searched parameter its range, which `robctl.identification.active.build_space`
    turns into the dimensions of the space:

    - ``param: [low, high]``: one dimension; the parameter is that one number
      (a per-joint parameter is the same on every joint);
    - ``param: [[low, high], ...]`` with one pair per joint: one dimension per joint;
    - for ``fourier``'s coefficient tables ``a`` and ``b`` (joints × harmonics,
      ``harmonics: L`` in ``trajectory``): ``[low, high]`` gives every entry its
      own dimension.

    Any trajectory parameter that is a number (or one number per joint) can
    be searched. Source: seeds/001_061f90cfaac33ab3.txt §IV (before Fig. 6):
    "choose test cases that bring the most probable improvements using
    Bayesian optimization".
    """

    __test__ = False  # not a pytest test class, despite its name

    trajectory: dict[str, Any] = Field(description="trajectory spec without the searched parameters (kind: ...)")
    bounds: dict[str, list[Any]] = Field(
        min_length=1, description="{param: [low, high]} or {param: [[low, high] per joint]}"
    )


MAX_TESTS = 5000
"""Largest ``select.budget``: the Gaussian process's fit grows as the cube of the tests (5000: about 200 MB)."""
MAX_BATCH = 256
"""Largest ``select.batch`` (tests chosen at once by the constant liar)."""


class SelectOptions(SpecModel):
    """Active identification: which tests to run and when to stop (``identification.select``; ``--space`` file).

    Source: seeds/001_061f90cfaac33ab3.txt §IV (before Fig. 6), which names the
    method without building it: choose the tests by Bayesian optimisation,
    and use the Gaussian process "as a test end criterion by defining a
    lower threshold for the probability of a failing test case". robctl's
    loop (`robctl.identification.active.select_tests`): ``initial`` scrambled-Sobol
    tests are run and fitted; then ``batch`` tests per round are chosen
    (``bayesian``: the largest probability of violating the current set under
    a Gaussian process of the falsification objective; ``random``: uniform
    draws), a violating test's data join the training set and the set is
    refitted; testing stops when the largest probability of a violation over
    the space falls below ``stop_probability`` or ``budget`` tests have run.
    """

    kind: Literal["bayesian", "random"] = Field("bayesian", description="how the next tests are chosen")
    space: TestSpace
    budget: int = Field(
        20, ge=1, le=MAX_TESTS, description=f"tests in all, the initial ones included (at most {MAX_TESTS})"
    )
    initial: int = Field(4, ge=1, description="space-filling (scrambled Sobol) tests fitted before the GP is used")
    batch: int = Field(
        1, ge=1, le=MAX_BATCH, description=f"tests chosen per round and run in parallel (constant liar; ≤ {MAX_BATCH})"
    )
    stop_probability: float = Field(
        0.05, gt=0, lt=1, description="stop when the largest P(violation) over the space falls below this"
    )
    length_scale: float = Field(
        0.25,
        gt=0,
        le=1,
        description="longest correlation length of the GP, as a fraction of each parameter's range: "
        "a violation region narrower than about this can be missed",
    )
    seed: int = Field(0, ge=0, description="seed of the Sobol scramble, random selection and GP restarts")

    @model_validator(mode="after")
    def _budget_holds_initial(self) -> SelectOptions:
        if self.budget < self.initial:
            raise ValueError(f"budget {self.budget} is smaller than initial {self.initial} (budget counts them)")
        return self


class IdentificationSpec(SpecModel):
    """The ``identification:`` section: collect data on the true plant(s), fit, then run.

    The excitation trajectory (typically ``kind: fourier``) is tracked by the
    driving controller ``repeats`` times on each plant of ``plants`` (choices
    from the spec's ``uncertainty:`` set as for ``plant:``; an integer N means
    N random draws), with ``sensors`` (default: the spec's). The bounds are
    fitted with ``fit``; the spec's controllers then run with the identified
    set (and ``nominal:`` chosen from it) on the spec's ``plant:``.

    With ``select`` (`SelectOptions`, seed 001 §IV) the training data are
    chosen test by test: each test is one run of the driving controller on
    the spec's ``plant:`` with the trajectory of ``select.space`` at the
    chosen point (`robctl.pipeline_select.select_step`). ``excitation`` is then
    optional; given, its collection runs are baseline training data. A
    section with neither is refused naming ``identification.excitation``.
    """

    excitation: TrajectorySpec | None = Field(
        ..., description="the excitation trajectory (optional with `select`: baseline data)"
    )
    controller: ControllerSpec
    repeats: int = Field(1, ge=1, description="laps of the excitation per plant")
    plants: list[ParameterChoice] | int | None = Field(
        None, description="plant variations (default: the spec's plant); N: N random draws"
    )
    validation_plants: list[ParameterChoice] | int = Field(
        0, description="further plants whose data only check the fit (held out)"
    )
    sensors: SensorSpec | None = Field(None, description="sensors during data collection")
    fit: FitOptions = FitOptions()
    select: SelectOptions | None = Field(
        None, description="choose the tests by Bayesian optimisation (or at random) and stop on P(violation)"
    )

    @model_validator(mode="before")
    @classmethod
    def _excitation_optional_with_select(cls, data: Any) -> Any:
        """``excitation`` may be left out when ``select`` is given (the field is required otherwise)."""
        if isinstance(data, dict) and "excitation" not in data and data.get("select") is not None:
            return {**data, "excitation": None}
        return data
