"""The controller registry: ``kind`` → (parameter model, controller class).

The spec's controller union and ``robctl list controllers`` are built from
`REGISTRY`; a new built-in controller is one module plus one line here.
Controllers outside robctl are plugins (`robctl.controllers.plugins`): a
``kind`` of the form ``package.module:ClassName`` or the name of an entry
point in the group ``robctl.controllers``.
"""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field, WrapValidator

from ..errors import SpecError
from .adaptive_sliding_mode import AdaptiveSlidingMode
from .base import (
    BoundingController,
    CapabilityTags,
    Controller,
    ControllerContext,
    ControllerParams,
    ControllerTags,
    LoggingTags,
    Measurement,
    ReferenceSample,
    StepOut,
    TheoryTags,
)
from .classical_robust import ClassicalRobust
from .computed_torque import ComputedTorque
from .hyperstable import Hyperstable
from .ia_id import IaInverseDynamics
from .ia_pb import IaPassivityBased
from .pd import PD
from .plugins import entry_points, load_plugin, passthrough_plugin_params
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

REGISTRY: dict[str, type[Controller]] = {cls.Params.model_fields["kind"].default: cls for cls in CONTROLLER_CLASSES}


#: The spec's ``controller:`` entry: the parameter models of `REGISTRY`, told apart by ``kind``;
#: plugin parameters, validated beforehand (`robctl.controllers.plugins.resolve_plugin_entries`), pass.
ControllerSpec = Annotated[
    Union[tuple(cls.Params for cls in REGISTRY.values())],  # type: ignore[valid-type]  # noqa: UP007 (a runtime union of the registry's models)
    Field(discriminator="kind"),
    WrapValidator(passthrough_plugin_params),
]


def controller_class(kind: str) -> type[Controller]:
    """The controller class of ``kind``: built-in, ``module:Class`` or an entry-point name.

    Raises
    ------
    SpecError
        A plugin kind that does not load (`robctl.controllers.plugins.load_plugin`).
    """
    return REGISTRY[kind] if kind in REGISTRY else load_plugin(kind)


def available_controllers() -> dict[str, str]:
    """kind → one-line description: the built-ins, then the installed plugins (entry points)."""
    found = {kind: cls.tags.description for kind, cls in REGISTRY.items()}
    for name, ep in sorted(entry_points(REGISTRY).items()):  # one named like a built-in is ignored
        try:
            found[name] = f"{load_plugin(name).tags.description} (plugin {ep.value})"
        except SpecError as err:
            found[name] = f"(plugin {ep.value}: {err.message})"
    return found


__all__ = [
    "Controller",
    "ControllerContext",
    "ControllerParams",
    "Measurement",
    "ReferenceSample",
    "StepOut",
    "ControllerTags",
    "CapabilityTags",
    "LoggingTags",
    "TheoryTags",
    "BoundingController",
    "REGISTRY",
    "ControllerSpec",
    "controller_class",
    "available_controllers",
]
