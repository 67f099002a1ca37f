"""Controller plugins: controllers that live outside robctl.

A spec's ``kind`` may name a controller class as ``"package.module:ClassName"``,
or by the name an installed distribution registers it under in the
entry-point group ``robctl.controllers`` (its ``pyproject.toml``:
``[project.entry-points."robctl.controllers"] my_pd = "my_controller:MyPD"``).

`resolve_plugin_entries` runs on the plain spec data before validation: it
imports every plugin a controller entry names and validates the entry with
the plugin's ``Params`` (extended by ``kind: Literal[<the kind written>]``),
so a plugin's parameters are checked like a built-in's — unknown keys with
their YAML line and a did-you-mean, types, bounds. The validated parameters
take the entry's place in a copy of the data; the spec's controller union
lets them through (`passthrough_plugin_params`). Only plain data travels (a
campaign task carries the spec data; each Dask worker resolves the plugin
itself, so a worker that cannot import it reports so).
"""

from __future__ import annotations

import copy
import functools
import importlib
import importlib.metadata
import inspect
import platform
import sys
import types
import typing
from collections.abc import Callable, Collection, Mapping
from typing import Any, Literal

import pydantic

from ..errors import SpecError
from ..specio import did_you_mean, validation_error_to_spec_error
from ..yamlio import KeyPath, format_path, is_overridden, line_for
from .base import Controller, ControllerParams

ENTRY_POINT_GROUP = "robctl.controllers"
"""The entry-point group installed distributions register controllers under."""


def is_module_kind(kind: str) -> bool:
    """Whether ``kind`` has the ``package.module:ClassName`` form."""
    module, sep, name = kind.partition(":")
    return bool(sep and module and name)


def entry_points(builtin: Collection[str] = ()) -> dict[str, importlib.metadata.EntryPoint]:
    """name → entry point of every controller registered in `ENTRY_POINT_GROUP`.

    Parameters
    ----------
    builtin : collection of str
        Built-in kinds: entry points of these names are left out (a built-in
        kind always wins; `shadowing_entry_points` lists them).
    """
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name not in builtin}


def shadowing_entry_points(builtin: Collection[str]) -> dict[str, importlib.metadata.EntryPoint]:
    """name → entry point of the registered controllers named like a built-in kind (ignored)."""
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP) if ep.name in builtin}


def shadowing_warnings(builtin: Collection[str]) -> list[str]:
    """One line per entry point named like a built-in kind: it is ignored, and how to use it anyway."""
    lines = []
    for name, ep in sorted(shadowing_entry_points(builtin).items()):
        dist = getattr(ep, "dist", None)
        source = f" of distribution '{dist.name}'" if dist is not None and getattr(dist, "name", None) else ""
        lines.append(
            f"entry point '{name}' = '{ep.value}'{source} in group '{ENTRY_POINT_GROUP}' is ignored: "
            f"'{name}' is a built-in controller kind, which always wins (name it with kind: "
            f"'{ep.value}', or register it under another name)"
        )
    return lines


def plugin_target(kind: str) -> str | None:
    """``module:Class`` a plugin kind refers to (None: ``kind`` is no plugin)."""
    if is_module_kind(kind):
        return kind
    found = entry_points().get(kind)
    return found.value if found is not None else None


def unknown_kind_message(kind: str, builtin: Collection[str]) -> str:
    """``unknown kind 'x'`` with a did-you-mean over built-in kinds and entry points.

    A dotted name without a colon (``my_controller.MyPD``) is told the
    ``package.module:ClassName`` form (``my_controller:MyPD``).
    """
    head = f"unknown kind '{kind}'"
    module, dot, name = kind.rpartition(".")
    if dot and module and name and ":" not in kind and kind not in builtin:
        return (
            f"{head} (did you mean '{module}:{name}'? a class outside robctl is named "
            "'package.module:ClassName', with a colon before the class)"
        )
    known = list(builtin) + sorted(set(entry_points(builtin)) - set(builtin))
    return head + did_you_mean(kind, known)


def abstract_methods(cls: type) -> list[str]:
    """The abstract methods ``cls`` leaves unimplemented (empty: it can be instantiated as far as ABC goes)."""
    return sorted(getattr(cls, "__abstractmethods__", ()) or ()) if inspect.isabstract(cls) else []


@functools.cache
def load_plugin(kind: str) -> type[Controller]:
    """The controller class a plugin ``kind`` names (``module:Class`` or an entry-point name).

    Importing the module runs its top-level code: this happens wherever the
    spec is read (``robctl validate`` too).

    Raises
    ------
    SpecError
        Without a path (the caller adds it): as `load_plugin_class`, or the
        class is abstract (it leaves abstract methods, e.g. ``compute``,
        unimplemented).
    """
    cls = load_plugin_class(kind)
    missing = abstract_methods(cls)
    if missing:
        target = plugin_target(kind)
        named = f"'{target}'" + (f" (controller '{kind}')" if target != kind else "")
        raise SpecError(
            f"{named} is an abstract class: it does not implement {', '.join(missing)}, so it cannot be built"
        )
    return cls


@functools.cache
def load_plugin_class(kind: str) -> type[Controller]:
    """The class a plugin ``kind`` names, abstract or not (``robctl check-controller`` checks it).

    Raises
    ------
    SpecError
        Without a path (the caller adds it): the kind names nothing, its
        module does not import in this Python, it has no such attribute, or
        the attribute is not a `Controller` subclass with a ``Params`` model.
    """
    target = plugin_target(kind)
    if target is None:
        raise SpecError(
            unknown_kind_message(kind, ()) + f"; a controller is a built-in kind, an "
            f"'{ENTRY_POINT_GROUP}' entry point or 'package.module:ClassName'"
        )
    module_name, _, attr = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except Exception as err:  # noqa: BLE001  (any failure importing the user's module is bad input)
        raise SpecError(
            f"cannot import module '{module_name}' of controller '{kind}' "
            f"({type(err).__name__}: {err}) in {sys.executable} on host {platform.node()}; "
            "it must be importable where the run "
            "executes (on a Dask worker: in the worker's environment)"
        ) from None
    obj: Any = module
    for part in attr.split("."):
        obj = getattr(obj, part, None)
    if obj is None:
        raise SpecError(f"module '{module_name}' has no attribute '{attr}' (controller '{kind}')")
    if not (isinstance(obj, type) and issubclass(obj, Controller)):
        raise SpecError(f"'{target}' in module '{module_name}' is not a robctl.Controller subclass")
    params = getattr(obj, "Params", None)
    if not (isinstance(params, type) and issubclass(params, ControllerParams)):
        raise SpecError(f"'{target}' in module '{module_name}' has no Params (a robctl.ControllerParams subclass)")
    return obj


def construct_controller(cls: type[Controller], params: ControllerParams, ctx: Any) -> Controller:
    """``cls(params, ctx)``; a plugin whose constructor raises is bad input naming ``kind``.

    Raises
    ------
    SpecError
        With path ``kind`` (the caller prefixes the entry's path): a plugin
        class (one defined outside robctl) raised while being built, e.g. a
        ``TypeError`` from an ``__init__`` with another signature. A
        `SpecError` the constructor raises passes as it is; a built-in's
        exception too (a bug).
    """
    if cls.__module__.partition(".")[0] == "robctl":
        return cls(params, ctx)
    try:
        return cls(params, ctx)
    except SpecError:
        raise
    except Exception as err:  # noqa: BLE001  (whatever the user's class raised: its construction is broken)
        target = f"{cls.__module__}:{cls.__qualname__}"
        named = f"'{target}'" + (f" (controller '{params.kind}')" if params.kind != target else "")
        raise SpecError(f"{named} cannot be built: {type(err).__name__}: {err}", path="kind") from None


@functools.cache
def plugin_params_model(kind: str) -> type[ControllerParams]:
    """The plugin's ``Params`` with ``kind: Literal[kind]`` added (or replaced), for validation."""
    cls = load_plugin(kind)
    model = pydantic.create_model(
        cls.Params.__name__, __base__=cls.Params, __module__=cls.Params.__module__, kind=(Literal[kind], kind)
    )  # type: ignore[valid-type]
    _PLUGIN_MODELS.add(model)
    return model


_PLUGIN_MODELS: set[type[ControllerParams]] = set()


def passthrough_plugin_params(value: Any, handler: Callable[[Any], Any]) -> Any:
    """Wrap validator of the controller union: already validated plugin parameters pass as they are."""
    if type(value) in _PLUGIN_MODELS:
        return value
    return handler(value)


def validate_entry(
    entry: Mapping[str, Any], kind: str, marks: Mapping[KeyPath, int] | None, filename: str, where: KeyPath
) -> ControllerParams:
    """Validate one controller entry (mapping with ``kind: <plugin>``) found at key path ``where``.

    Raises
    ------
    SpecError
        Naming ``where.kind`` for a plugin that does not load, else one line
        per parameter error (key path and YAML line as for built-ins).
    """
    try:
        model = plugin_params_model(kind)
    except SpecError as err:
        raise _located(err.message, where + ("kind",), marks, filename) from None
    sub_marks = {p[len(where) :]: line for p, line in (marks or {}).items() if p[: len(where)] == where}
    try:
        return model.model_validate(dict(entry))
    except pydantic.ValidationError as err:
        raise validation_error_to_spec_error(err, sub_marks, filename, where, model=model) from None


def resolve_plugin_entries(
    data: dict[str, Any],
    model: type[pydantic.BaseModel],
    marks: Mapping[KeyPath, int] | None,
    filename: str,
    builtin: Mapping[str, Any],
) -> dict[str, Any]:
    """A copy of spec ``data`` with every plugin controller entry replaced by its validated parameters.

    Parameters
    ----------
    data : dict
        Plain spec data (as loaded from YAML, overrides applied).
    model : type[pydantic.BaseModel]
        The model ``data`` is for; fields typed with the controller union
        (alone, optional or in a list) are controller entries, nested models
        are searched too.
    marks : Marks or None
        YAML lines of ``data`` (None: none known).
    filename : str
        For the messages.
    builtin : mapping
        The built-in kinds (left to the union).

    Returns
    -------
    dict
        ``data`` itself if it names no plugin, else a copy.
    """
    found: list[tuple[KeyPath, dict[str, Any]]] = []
    try:
        _collect(data, model, (), found, builtin)
    except _UnknownKind as err:
        raise _located(err.message, err.path + ("kind",), marks, filename) from None
    if not found:
        return data
    resolved = copy.deepcopy(data)
    for path, entry in found:
        params = validate_entry(entry, entry["kind"], marks, filename, path)
        parent = resolved
        for key in path[:-1]:
            parent = parent[key]
        parent[path[-1]] = params
    return resolved


def _located(message: str, path: KeyPath, marks: Mapping[KeyPath, int] | None, filename: str) -> SpecError:
    """`SpecError` at key ``path`` with its YAML line, or ``(from --set)`` where an override set it."""
    if marks and is_overridden(marks, path):
        message += " (from --set)"
    return SpecError(message, path=format_path(path), file=filename, line=line_for(marks, path) if marks else None)


def _collect(
    data: Any,
    model: type[pydantic.BaseModel],
    where: KeyPath,
    found: list[tuple[KeyPath, dict[str, Any]]],
    builtin: Mapping[str, Any],
) -> None:
    """Append (key path, entry) of every plugin controller entry under ``data``."""
    if not isinstance(data, dict):
        return
    for name, info in model.model_fields.items():
        if name not in data:
            continue
        value, tp = data[name], _strip_optional(info.annotation)
        if _is_controller_union(tp, info.metadata):
            _add_if_plugin(value, where + (name,), found, builtin)
        elif typing.get_origin(tp) is list and _is_controller_union(typing.get_args(tp)[0], []):
            for i, item in enumerate(value if isinstance(value, list) else []):
                _add_if_plugin(item, where + (name, i), found, builtin)
        elif isinstance(tp, type) and issubclass(tp, pydantic.BaseModel):
            _collect(value, tp, where + (name,), found, builtin)


def _add_if_plugin(
    entry: Any, path: KeyPath, found: list[tuple[KeyPath, dict[str, Any]]], builtin: Mapping[str, Any]
) -> None:
    """Append ``(path, entry)`` if ``entry`` names a plugin; an unknown string kind is an `_UnknownKind`."""
    if not (isinstance(entry, dict) and isinstance(entry.get("kind"), str)) or entry["kind"] in builtin:
        return
    if plugin_target(entry["kind"]) is None:
        raise _UnknownKind(path, unknown_kind_message(entry["kind"], list(builtin)))
    found.append((path, entry))


class _UnknownKind(Exception):
    """A controller entry's kind names no built-in and no plugin (raised by `_collect`, located by the caller)."""

    def __init__(self, path: KeyPath, message: str) -> None:
        super().__init__(message)
        self.path, self.message = path, message


def _strip_optional(tp: Any) -> Any:
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    if typing.get_origin(tp) in (typing.Union, types.UnionType) and len(args) == 1:
        return args[0]
    return tp


def _is_controller_union(tp: Any, metadata: list[Any]) -> bool:
    """Whether a field type (or its pydantic metadata) carries `passthrough_plugin_params`."""
    extra = list(getattr(tp, "__metadata__", ())) + list(metadata)
    return any(getattr(m, "func", None) is passthrough_plugin_params for m in extra)
