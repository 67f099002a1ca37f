"""robctl: experiment runner for robust tracking control of robot manipulators.

The top level is the public interface, imported lazily (PEP 562) so that
``import robctl`` stays light:

- writing a controller plugin: `Controller`, `ControllerParams`,
  `Measurement`, `ReferenceSample` (from `robctl.controllers.base`);
- the Python API of `robctl.api` (the functions the CLI calls):
  `load_spec`, `run`, `open_run`, `compare`, `identify`. The last two are
  the modules `robctl.compare` and `robctl.identify`, callable as their API
  functions (`robctl.callmodule`).
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_LAZY = {
    "Controller": "robctl.controllers.base",
    "ControllerParams": "robctl.controllers.base",
    "ControllerContext": "robctl.controllers.base",
    "Measurement": "robctl.controllers.base",
    "ReferenceSample": "robctl.controllers.base",
    "SpecError": "robctl.errors",
    "load_spec": "robctl.api",
    "run": "robctl.api",
    "open_run": "robctl.api",
}
_CALLABLE_MODULES = ("compare", "identify")

__all__ = ["Controller", "ControllerContext", "ControllerParams", "Measurement", "ReferenceSample",
           "SpecError", "__version__", "compare", "identify", "load_spec", "open_run", "run"]


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562)."""
    if name in _CALLABLE_MODULES:
        return importlib.import_module(f"robctl.{name}")
    if name not in _LAZY:
        raise AttributeError(f"module 'robctl' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
