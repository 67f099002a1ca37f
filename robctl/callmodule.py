"""Modules that are also functions: ``robctl.compare(...)`` and ``robctl.identify(...)``.

The Python API (`robctl.api`) names two functions like the modules that
implement them. A submodule, once imported, is an attribute of its package,
so ``robctl.compare`` is the module `robctl.compare` whatever the package
defines; `make_callable` lets that module be called as its API function,
and everything else about it (``from robctl.compare import compare_runs``)
stays as for any module.
"""

from __future__ import annotations

import sys
import types
from collections.abc import Callable
from typing import Any


class CallableModule(types.ModuleType):
    """A module whose call is its API function (``__api__``)."""

    __api__: Callable[..., Any]

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        return self.__api__(*args, **kwargs)


def make_callable(module_name: str, function: Callable[..., Any]) -> None:
    """Make the (imported) module ``module_name`` callable as ``function``."""
    module = sys.modules[module_name]
    module.__class__ = CallableModule
    module.__api__ = function  # type: ignore[attr-defined]
    module.__doc__ = (module.__doc__ or "") + f"\n\nCalled as a function, it is `{function.__qualname__}`."
