"""The controller registry: ``kind`` → (parameter model, controller class).

The spec's controller union and ``robctl list controllers`` are built from
`REGISTRY`; a new controller is one module plus one line here.
"""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field

from .adaptive_sliding_mode import AdaptiveSlidingMode
from .base import Controller, ControllerContext, ControllerParams, Measurement, ReferenceSample, StepOut
from .classical_robust import ClassicalRobust
from .computed_torque import ComputedTorque
from .hyperstable import Hyperstable
from .ia_id import IaInverseDynamics
from .ia_pb import IaPassivityBased
from .pd import PD
from .r_alpha import RAlpha
from .rled_adaptive_backstepping import RledAdaptiveBackstepping
from .rled_passivity_observer import RledPassivityObserver
from .slotine_li import SlotineLi
from .spong_robust import SpongRobust
from .you_hall import YouHall

CONTROLLER_CLASSES: list[type[Controller]] = [
    PD,
    ComputedTorque,
    SpongRobust,
    YouHall,
    Hyperstable,
    SlotineLi,
    IaInverseDynamics,
    IaPassivityBased,
    ClassicalRobust,
    RAlpha,
    AdaptiveSlidingMode,
    RledAdaptiveBackstepping,
    RledPassivityObserver,
]

REGISTRY: dict[str, type[Controller]] = {
    cls.Params.model_fields["kind"].default: cls for cls in CONTROLLER_CLASSES
}


#: The spec's ``controller:`` entry: the parameter models of `REGISTRY`, told apart by ``kind``.
ControllerSpec = Annotated[
    Union[tuple(cls.Params for cls in REGISTRY.values())],  # type: ignore[valid-type]
    Field(discriminator="kind"),
]


def controller_class(kind: str) -> type[Controller]:
    """The controller class registered under ``kind``."""
    return REGISTRY[kind]


def available_controllers() -> dict[str, str]:
    """kind → one-line description."""
    return {kind: cls.description for kind, cls in REGISTRY.items()}


__all__ = ["Controller", "ControllerContext", "ControllerParams", "Measurement", "ReferenceSample",
           "StepOut", "REGISTRY", "ControllerSpec", "controller_class", "available_controllers"]
