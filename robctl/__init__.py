"""robctl: experiment runner for robust tracking control of robot manipulators.

The top level is the public interface, imported lazily (PEP 562) so that
``import robctl`` stays light:

- the Python API of `robctl.api` (the functions the CLI calls, docs/api.md):
  `load_spec`, `run`, `open_run`, `compare`, `identify`;
- its errors: `RobctlError` (every error robctl raises on purpose, with the
  CLI's message) and `SpecError` (bad input, a `RobctlError`);
- writing a controller plugin: `Controller`, `ControllerParams`,
  `ControllerContext`, `Measurement`, `ReferenceSample` (from
  `robctl.controllers.base`).

The comparison and the identification are the modules `robctl.comparison`
and the package `robctl.identification`; ``robctl.compare`` and
``robctl.identify`` are the API functions over them.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.2.0"
"""The package version (read by setuptools: pyproject.toml's ``dynamic = ["version"]``)."""

_LAZY = {
    "Controller": "robctl.controllers.base",
    "ControllerParams": "robctl.controllers.base",
    "ControllerContext": "robctl.controllers.base",
    "Measurement": "robctl.controllers.base",
    "ReferenceSample": "robctl.controllers.base",
    "RobctlError": "robctl.errors",
    "SpecError": "robctl.errors",
    "load_spec": "robctl.api",
    "run": "robctl.api",
    "open_run": "robctl.api",
    "compare": "robctl.api",
    "identify": "robctl.api",
}

__all__ = [
    "Controller",
    "ControllerContext",
    "ControllerParams",
    "Measurement",
    "ReferenceSample",
    "RobctlError",
    "SpecError",
    "__version__",
    "compare",
    "identify",
    "load_spec",
    "open_run",
    "run",
]


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562)."""
    if name not in _LAZY:
        raise AttributeError(f"module 'robctl' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
