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

``robctl.compare`` and ``robctl.identify`` are the API functions, although
the modules `robctl.compare` (the comparison) and `robctl.identify` (the
identification package) have the same names. Python binds a submodule, when
it is first imported, as an attribute of its package, which would replace
the function; so this package imports both before any caller can: the
package `robctl.identify` here (its own names are lazy, so that is cheap),
the module `robctl.compare` as a lazy module (`importlib.util.LazyLoader`:
it is in ``sys.modules`` from now on, and runs on first use). Neither is
then imported again, and the functions stay. ``from robctl.compare import
compare_runs`` works as for any module; ``import robctl.compare as m`` binds
the package attribute (the function): use
``importlib.import_module("robctl.compare")`` for the module object.
"""

from __future__ import annotations

import importlib
import importlib.util
import sys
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


def _import_lazily(name: str) -> None:
    """Put the module ``name`` in ``sys.modules`` without running it (it runs on first attribute access)."""
    spec = importlib.util.find_spec(name)
    assert spec is not None and spec.loader is not None, name
    loader = importlib.util.LazyLoader(spec.loader)
    spec.loader = loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    loader.exec_module(module)


# Both submodules are in sys.modules before anyone else imports them, so no later import binds them here.
if "robctl.compare" not in sys.modules:
    _import_lazily("robctl.compare")
importlib.import_module("robctl.identify")
globals().pop("identify", None)  # the import bound the package; `__getattr__` gives the API function


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562)."""
    if name not in _LAZY:
        raise AttributeError(f"module 'robctl' has no attribute {name!r}")
    value = getattr(importlib.import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(__all__)
