"""The ``identification:`` section of a spec and the fit options (schema only, no solver).

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C and §IV
(zero-phase filtering; safety factor β of §IV-D). `robctl.spec` imports this
module; the solver lives in `robctl.identify.conformance`.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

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
        "uncertainty", description="box: one generator per parameter; uncertainty: the spec's "
                                   "`uncertainty:` set (its generators and bounds are the prior); or an "
                                   "uncertainty section")
    norm: Literal[1, 2] = Field(1, description="1: summed width (LP); 2: summed squared width (QP)")
    safety_factor: float = Field(1.0, ge=1.0, description="β: the fitted set is enlarged by β (seed 001 §IV-D)")
    filter: DerivativeFilter = DerivativeFilter()
    stride: int = Field(1, ge=1, description="use every stride-th sample")
    test_end_levels: int = Field(0, ge=0, le=12, description="rows of the test-end table (0: none)")


class IdentificationSpec(SpecModel):
    """The ``identification:`` section: collect data on the true plant(s), fit, then run.

    The excitation trajectory (typically ``kind: fourier``) is tracked by the
    driving controller ``repeats`` times on each plant of ``plants`` (choices
    from the spec's ``uncertainty:`` set as for ``plant:``; an integer N means
    N random draws), with ``sensors`` (default: the spec's). The bounds are
    fitted with ``fit``; the spec's controllers then run with the identified
    set (and ``nominal:`` chosen from it) on the spec's ``plant:``.
    """

    excitation: TrajectorySpec
    controller: ControllerSpec
    repeats: int = Field(1, ge=1, description="laps of the excitation per plant")
    plants: list[ParameterChoice] | int | None = Field(
        None, description="plant variations (default: the spec's plant); N: N random draws")
    validation_plants: list[ParameterChoice] | int = Field(
        0, description="further plants whose data only check the fit (held out)")
    sensors: SensorSpec | None = Field(None, description="sensors during data collection")
    fit: FitOptions = FitOptions()
