"""Schema side of spec loading: walking pydantic models, errors, ``--set`` overrides.

Given the line marks `robctl.yamlio` collected, this module walks pydantic
model classes along error locations (`field_names_at`), suggests the key a
typo meant (`did_you_mean`), turns a `pydantic.ValidationError` into one
``file:line: key.path: message`` line per problem
(`validation_error_to_spec_error`) and applies Hydra-style
``--set a.b=value`` overrides (`apply_overrides`), creating an omitted
section the schema defaults.
"""

from __future__ import annotations

import copy
import difflib
import re
import types
import typing
from collections.abc import Callable, Mapping, Sequence
from typing import Any, Literal, Union

import pydantic

from .errors import SpecError
from .yamlio import OVERRIDDEN, KeyPath, format_path, has_mark, load_yaml, load_yaml_text, match_marks

__all__ = [
    "MAX_ERRORS",
    "apply_overrides",
    "did_you_mean",
    "field_names_at",
    "load_yaml",  # re-exported: callers validate a file with load_yaml, then validation_error_to_spec_error
    "validation_error_to_spec_error",
]

MAX_ERRORS = 12
"""Validation errors shown before ``... and N more``."""

MAX_MESSAGE = 160
"""Longest message (characters) of one rendered error line."""


# --------------------------------------------------------------------------
# walking a model class along a loc


def _strip(tp: Any) -> Any:
    """Remove ``Annotated`` and a lone ``Optional`` around a type."""
    while True:
        origin = typing.get_origin(tp)
        if origin is typing.Annotated:
            tp = typing.get_args(tp)[0]
            continue
        members = _union_members(tp)
        if len(members) == 1:
            tp = members[0]
            continue
        return tp


def _union_members(tp: Any) -> list[Any]:
    """Non-None members of a union type, ``[]`` if `tp` is not a union."""
    if typing.get_origin(tp) not in (Union, types.UnionType):
        return []
    return [arg for arg in typing.get_args(tp) if arg is not type(None)]


def _is_model(tp: Any) -> bool:
    """Whether `tp` is a pydantic model class."""
    return isinstance(tp, type) and issubclass(tp, pydantic.BaseModel)


def _model_keys(model: type[pydantic.BaseModel]) -> dict[str, Any]:
    """Input key (alias if set) → annotation of every field of `model`."""
    keys: dict[str, Any] = {}
    for name, info in model.model_fields.items():
        alias = info.validation_alias if isinstance(info.validation_alias, str) else info.alias
        keys[alias or name] = info.annotation
    return keys


def _member_labels(member: Any) -> set[str]:
    """Labels pydantic may put in a loc for a union member."""
    labels: set[str] = set()
    if typing.get_origin(member) is typing.Annotated:
        labels |= {str(m.tag) for m in member.__metadata__ if isinstance(m, pydantic.Tag)}
    inner = _strip(member)
    if _is_model(inner):
        labels.add(inner.__name__)
        for annotation in _model_keys(inner).values():
            if typing.get_origin(_strip(annotation)) is Literal:
                labels |= {str(v) for v in typing.get_args(_strip(annotation))}
    return labels


def _descend(tp: Any, elem: Any) -> Any:
    """Type reached from `tp` by one loc element (`tp` itself if skipped)."""
    tp = _strip(tp)
    members = _union_members(tp)
    if members:
        for member in members:
            if str(elem) in _member_labels(member):
                return member  # `elem` was the union tag
        for member in map(_strip, members):
            if _is_model(member) and elem in _model_keys(member):
                return _model_keys(member)[elem]
        return tp
    if _is_model(tp):
        return _model_keys(tp).get(elem, tp)
    return _descend_container(tp, elem)


def _descend_container(tp: Any, elem: Any) -> Any:
    """`_descend` for list, tuple, set and dict types."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if not isinstance(origin, type) or not args:
        return tp
    if issubclass(origin, Mapping):
        return args[0] if elem == "[key]" else args[-1]
    if not isinstance(elem, int) or isinstance(elem, bool):
        return tp
    if origin is tuple and not (len(args) == 2 and args[1] is Ellipsis):
        return args[elem] if 0 <= elem < len(args) else tp
    return args[0] if issubclass(origin, (Sequence, set, frozenset)) else tp


def field_names_at(model_cls: type[pydantic.BaseModel], loc: Sequence[Any]) -> list[str] | None:
    """Keys a model accepts at a pydantic error location.

    Parameters
    ----------
    model_cls : type[pydantic.BaseModel]
        The model that was validated.
    loc : sequence of str or int
        Location of the mapping (for an ``extra_forbidden`` error: its loc
        without the last element). Union tags and member labels in it select
        the member; nested models, ``Optional``, lists, tuples, dicts and
        ``Annotated`` are followed.

    Returns
    -------
    list of str or None
        The keys (aliases where set) of the model at `loc`, all members'
        keys if `loc` ends on an unresolved union of models, None if `loc`
        does not end on a model.
    """
    tp: Any = model_cls
    for elem in loc:
        tp = _descend(tp, elem)
    tp = _strip(tp)
    models = [m for m in map(_strip, _union_members(tp) or [tp]) if _is_model(m)]
    if not models:
        return None
    names: list[str] = []
    for model in models:
        names += [key for key in _model_keys(model) if key not in names]
    return names


# --------------------------------------------------------------------------
# rendering validation errors

AllowedKeys = Callable[[tuple[Any, ...]], "list[str] | None"]


def _closest(word: str, choices: Sequence[str]) -> str | None:
    """The choice `word` most likely misspells, or None.

    Close by `difflib` (ratio ≥ 0.6, case-insensitive), else one that is a
    prefix of `word` or starts with it, or shares a ``_``-separated part
    (``kp_gain`` → ``kp``); ties go to the higher `difflib` ratio.
    """
    low = str(word).lower()
    by_lower = {str(c).lower(): str(c) for c in choices}
    close = difflib.get_close_matches(low, list(by_lower), n=1, cutoff=0.6)
    if close:
        return by_lower[close[0]]
    parts = set(low.split("_")) - {""}

    def related(c: str) -> bool:
        prefix = len(min(c, low, key=len)) >= 2 and (low.startswith(c) or c.startswith(low))
        return prefix or bool(parts & set(c.split("_")))

    related_choices = [c for c in by_lower if related(c)]
    if not related_choices:
        return None
    best = max(related_choices, key=lambda c: difflib.SequenceMatcher(None, low, c).ratio())
    return by_lower[best]


def did_you_mean(word: str, choices: Sequence[str]) -> str:
    """``" (did you mean 'kp'?)"``, or ``" (expected one of: ...)"``, or ``""``.

    Parameters
    ----------
    word : str
        What the user wrote.
    choices : sequence of str
        What is allowed.

    Returns
    -------
    str
        A suffix for an error message, with a leading space.
    """
    choices = [str(c) for c in choices if str(c) != str(word)]
    best = _closest(word, choices)
    if best is not None:
        return f" (did you mean '{best}'?)"
    if not choices:
        return ""
    shown = ", ".join(choices[:8]) + (", ..." if len(choices) > 8 else "")
    return f" (expected one of: {shown})"


def _shorten(text: str, limit: int = MAX_MESSAGE) -> str:
    """`text` on one line, at most `limit` characters."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _error_message(error: Mapping[str, Any], allowed: list[str] | None) -> tuple[str, str]:
    """Short human message for one pydantic error dict, and ``(got ...)``."""
    kind, loc, ctx = error["type"], error["loc"], error.get("ctx") or {}
    if kind == "extra_forbidden":
        return f"unknown key '{loc[-1]}'" + did_you_mean(str(loc[-1]), allowed or []), ""
    if kind == "union_tag_invalid" and "tag" in ctx:
        expected = [t.strip().strip("'") for t in str(ctx.get("expected_tags", "")).split(",") if t.strip()]
        what = str(ctx.get("discriminator", "tag")).strip("'")
        return (f"unknown {what} '{ctx['tag']}'" + did_you_mean(str(ctx["tag"]), expected)), ""
    if kind == "missing":
        return "required key missing", ""
    if kind == "int_parsing_size":
        return "integer too large", _error_got(error)
    if kind == "union_tag_not_found":
        what = str(ctx.get("discriminator", "tag")).strip("'")
        return f"required key '{what}' missing (it selects the type)", ""
    if kind in ("model_attributes_type", "model_type", "dict_type"):
        got = " (got a list)" if isinstance(error.get("input"), list) else ""
        return "expected a mapping", _error_got(error) or got
    if _bool_for_number(error):
        return "expected a number, not a boolean", _error_got(error)
    message = str(error["msg"])
    for noise in ("Value error, ", "Assertion failed, "):
        message = message.removeprefix(noise)
    return message, _error_got(error)


def _error_got(error: Mapping[str, Any]) -> str:
    """`` (got 5)`` for an error on a scalar input, ``""`` otherwise."""
    value = error.get("input")
    if value is None or isinstance(value, bool):
        return f" (got {str(value).lower() if value is not None else 'null'})"
    if isinstance(value, (str, int, float)):
        return f" (got {_shorten(repr(value), 40)})"
    return ""


def _error_path(
    error: Mapping[str, Any], marks: Mapping[KeyPath, int], allowed_here: Callable[[tuple[Any, ...]], list[str] | None]
) -> KeyPath:
    """Data path of one pydantic error: its loc without tags and labels.

    The last loc element is kept when the data has it, and also when the
    data lacks it but it is a key: a ``missing`` error, or (with a model)
    a field name of the model there. A trailing union tag (the loc of a
    model validator inside a tagged union) is dropped.
    """
    loc = tuple(error["loc"])
    if not loc:
        return ()
    head, last = match_marks(marks, loc[:-1]), loc[-1]
    path = head
    if has_mark(marks, head + (last,)) or error["type"] == "missing" or last in (allowed_here(loc[:-1]) or []):
        path = head + (last,)
    if error["type"] == "union_tag_invalid":
        key = str((error.get("ctx") or {}).get("discriminator", "")).strip("'")
        if has_mark(marks, path + (key,)):
            path = path + (key,)  # point at the ``kind:`` line
    return path


def validation_error_to_spec_error(
    err: pydantic.ValidationError,
    marks: Mapping[KeyPath, int],
    file: str,
    prefix: tuple[Any, ...] = (),
    *,
    model: type[pydantic.BaseModel] | None = None,
    allowed_keys: AllowedKeys | None = None,
) -> SpecError:
    """One ``file:line: key.path: message`` line per pydantic error.

    Parameters
    ----------
    err : pydantic.ValidationError
        From validating data that `marks` describe.
    marks : Marks
        From `load_yaml` on `file`.
    file : str
        File name for the messages.
    prefix : tuple, optional
        Prepended to the shown key paths (data validated from a nested file
        or a sub-tree); `marks` and the error's loc stay relative to the data.
    model : type[pydantic.BaseModel], optional
        The model validated: gives the allowed keys for did-you-mean and
        tells missing keys from union tags.
    allowed_keys : callable, optional
        ``allowed_keys(loc) -> list[str] | None``, used instead of `model`.

    Returns
    -------
    SpecError
        ``errors`` holds the rendered lines (in file order, at most
        `MAX_ERRORS`, then ``... and N more``); ``message``, ``path`` and
        ``line`` are those of the first.
    """

    def allowed_here(loc: tuple[Any, ...]) -> list[str] | None:
        if allowed_keys is not None:
            return allowed_keys(loc)
        return field_names_at(model, loc) if model is not None else None

    marks = marks or {}  # data that did not come from a file has no line marks
    entries: dict[tuple[str, int | None], tuple[list[str], list[str]]] = {}
    located = [(error, _error_path(error, marks, allowed_here)) for error in err.errors()]
    for error, path in _relevant(located):
        loc = tuple(error["loc"])
        message, got = _error_message(error, allowed_here(loc[:-1]) if loc else None)
        mark = marks.get(match_marks(marks, path))
        messages, gots = entries.setdefault((format_path(tuple(prefix) + path), mark or None), ([], []))
        if message not in messages:  # union alternatives share one line
            messages.append(message)
        gots.append(got + (" (from --set)" if mark == OVERRIDDEN else ""))
    return _spec_error(entries, file)


_TYPE_MISMATCH = {
    "float_type",
    "int_type",
    "list_type",
    "tuple_type",
    "string_type",
    "dict_type",
    "model_type",
    "model_attributes_type",
    "float_parsing",
    "int_parsing",
    "bool_type",
}


def _bool_for_number(error: Mapping[str, Any]) -> bool:
    """A boolean where a number is expected (`robctl.schema`'s strict float refused it)."""
    return error["type"] == "float_type" and isinstance(error.get("input"), bool)


def _mismatch(error: Mapping[str, Any]) -> bool:
    """A type mismatch that says no more than "not this union member" (a boolean for a number says more)."""
    return error["type"] in _TYPE_MISMATCH and not _bool_for_number(error)


def _relevant(located: list[tuple[Any, KeyPath]]) -> list[tuple[Any, KeyPath]]:
    """Errors worth a line: a union member's type mismatch is dropped where another member says more.

    ``kp: true`` or ``kp: -1`` on ``float | list[float]`` fails both members;
    the line gives the float member's complaint (a boolean, not positive),
    not also that the value is no list. ``kd: [1, true]`` fails the float
    member on the list and the list member on item 1: only ``kd[1]`` is shown.
    """
    informative = {path for error, path in located if not _mismatch(error)}

    def superseded(error: Any, path: KeyPath) -> bool:
        if not _mismatch(error):
            return False
        deeper = any(len(other) > len(path) and other[: len(path)] == path for _, other in located)
        return deeper or path in informative

    kept = [(error, path) for error, path in located if not superseded(error, path)]
    return kept or located


def _spec_error(entries: dict[tuple[str, int | None], tuple[list[str], list[str]]], file: str) -> SpecError:
    """Build the `SpecError` from (path, line) → (messages, got), by line."""
    items = sorted(entries.items(), key=lambda kv: (kv[0][1] is None, kv[0][1] or 0))
    rendered = [(path or None, line, _shorten("; or ".join(msgs) + gots[0])) for (path, line), (msgs, gots) in items]
    lines = [SpecError.render_one(msg, path, file, line) for path, line, msg in rendered]
    if len(lines) > MAX_ERRORS:
        lines = lines[:MAX_ERRORS] + [f"... and {len(lines) - MAX_ERRORS} more"]
    path, line, message = rendered[0]
    return SpecError(message, path=path, file=file, line=line, errors=lines)


# --------------------------------------------------------------------------
# overrides

_SEGMENT = re.compile(r"^([^\[\]]+)((?:\[-?[0-9]+\])*)$")


def _parse_key(key: str, override: str) -> list[str | int]:
    """``a.b[1].c`` → ``['a', 'b', 1, 'c']`` (``a.b.1`` keeps ``'1'``)."""
    pieces: list[str | int] = []
    for segment in key.split("."):
        found = _SEGMENT.match(segment.strip())
        if not found:
            raise _override_error(override, f"bad key path {key!r}")
        pieces.append(found.group(1).strip())
        pieces += [int(i) for i in re.findall(r"-?[0-9]+", found.group(2))]
    return pieces


def _override_error(override: str, message: str, path: str | None = None) -> SpecError:
    """`SpecError` rendered as ``--set OVERRIDE: message``."""
    return SpecError(message, path=path, errors=[f"--set {override}: {message}"])


def _parse_value(text: str, override: str) -> Any:
    """An override's value, parsed as YAML with the safe loader."""
    try:
        data, _ = load_yaml_text(text, "--set") if text.strip() else (None, {})
    except SpecError as err:
        raise _override_error(override, f"bad value: {err.message}") from None
    return data


def _kind(value: Any) -> str:
    """A word for what `value` is, for messages."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    return "a string" if isinstance(value, str) else f"a {type(value).__name__}"


def _child_key(node: Any, piece: str | int, done: KeyPath, override: str) -> Any:
    """The key or index `piece` names in `node` (reached by `done`)."""
    where = format_path(done) or "the spec"
    if isinstance(node, dict):
        if isinstance(piece, int):
            raise _override_error(override, f"'{where}' is a mapping, not a list", format_path(done))
        if piece not in node and piece.lstrip("-").isdigit() and int(piece) in node:
            return int(piece)
        return piece
    if isinstance(node, list):
        index = int(piece) if str(piece).lstrip("-").isdigit() else None
        if index is None:
            raise _override_error(override, f"'{where}' is a list: use an index, like {where}[0]", format_path(done))
        if not -len(node) <= index < len(node):
            raise _override_error(
                override, f"index {index} out of range for '{where}' ({len(node)} items)", format_path(done)
            )
        return index % len(node)
    hint = f" (set it whole: --set {where}={{...}})" if node is None else ""
    raise _override_error(override, f"'{where}' is {_kind(node)}, not a mapping" + hint, format_path(done))


def _default_is_section(model: type[pydantic.BaseModel], loc: Sequence[Any], key: str) -> bool:
    """Whether field `key` of the model at `loc` defaults to a model instance (``sensors``, not ``uncertainty: None``).

    Only such a section may be created empty by an override: an omitted
    ``None`` section (``uncertainty``, ``controller``) means something else
    than an empty one.
    """
    tp: Any = model
    for elem in loc:
        tp = _descend(tp, elem)
    tp = _strip(tp)
    info = tp.model_fields.get(key) if _is_model(tp) else None
    return info is not None and isinstance(info.default, pydantic.BaseModel)


def _walk_to_parent(
    data: dict,
    pieces: list[str | int],
    override: str,
    model: type[pydantic.BaseModel] | None = None,
    marks: dict[KeyPath, int] | None = None,
) -> tuple[Any, KeyPath]:
    """Container that will hold the last piece, and the path to it (see `_add_default_section`)."""
    node: Any = data
    done: KeyPath = ()
    for piece in pieces[:-1]:
        key = _child_key(node, piece, done, override)
        if isinstance(node, dict) and key not in node:
            _add_default_section(node, key, done, override, model, marks)
        node, done = node[key], done + (key,)
    return node, done


def _add_default_section(
    node: dict,
    key: Any,
    done: KeyPath,
    override: str,
    model: type[pydantic.BaseModel] | None,
    marks: dict[KeyPath, int] | None,
) -> None:
    """Create the omitted section ``node[key]`` empty if `model` defaults it to a model, else raise.

    So ``sensors.dt=0.002`` works on a spec without ``sensors:``; the new
    section is marked `OVERRIDDEN` in `marks`. Without `model`, or for a key
    the schema does not know, `SpecError` with did-you-mean.
    """
    where = format_path(done + (key,))
    tag = (node["kind"],) if isinstance(node.get("kind"), str) else ()  # selects a tagged union member
    known = field_names_at(model, done + tag) if model is not None else None
    if known is None or key not in known:
        choices = known if known is not None else [str(k) for k in node]
        raise _override_error(override, f"unknown key '{key}'" + did_you_mean(str(key), choices), where)
    if not _default_is_section(model, done + tag, key):
        near = _closest(str(key), [str(k) for k in node if k != key])
        raise _override_error(
            override,
            f"'{where}' is not in the spec: set it whole, --set {where}=..."
            + (f" (did you mean '{near}'?)" if near else ""),
            where,
        )
    node[key] = {}
    if marks is not None:
        marks[done + (key,)] = OVERRIDDEN


def _merge(old: Any, new: Any, path: KeyPath, replaced: list[KeyPath]) -> Any:
    """`new` merged into `old`: mappings merge recursively, the rest replaces."""
    if not (isinstance(old, dict) and isinstance(new, dict)):
        replaced.append(path)
        return new
    merged = dict(old)
    for key, value in new.items():
        if key in old:
            merged[key] = _merge(old[key], value, path + (key,), replaced)
        else:
            merged[key] = value
            replaced.append(path + (key,))
    return merged


def _mark_overridden(marks: dict[KeyPath, int], path: KeyPath) -> None:
    """Mark `path` `OVERRIDDEN`, dropping the marks below it."""
    for key in [k for k in marks if k[: len(path)] == path]:
        del marks[key]
    marks[path] = OVERRIDDEN


def apply_overrides(
    data: dict,
    overrides: Sequence[str],
    marks: dict[KeyPath, int] | None = None,
    model: type[pydantic.BaseModel] | None = None,
) -> dict:
    """Apply ``key.path=VALUE`` overrides (``--set``) to spec data.

    Parameters
    ----------
    data : dict
        Spec data from `load_yaml`; not modified.
    overrides : sequence of str
        ``a.b.c=VALUE``, applied in order. VALUE is parsed as YAML
        (``seed=3`` → int, ``kp=[100,100]`` → list, ``name=foo`` → str,
        ``x=`` → None). List items are addressed as ``a.b[1]`` or ``a.b.1``.
    marks : Marks, optional
        If given, updated in place: every value set here is marked
        `OVERRIDDEN` (its old marks dropped), so `line_for` gives None for
        it and rendered validation errors say ``(from --set)``.
    model : type[pydantic.BaseModel], optional
        The schema of `data`: a section it defaults to a model but `data`
        omits is created empty, so ``sensors.dt=0.002`` works on a spec
        without ``sensors:`` (a ``None`` default, like ``uncertainty``, is
        not: set such a section whole).

    Returns
    -------
    dict
        A new dict. A mapping value merges into an existing mapping; any
        other value (lists included) replaces.

    Raises
    ------
    SpecError
        No ``=``, a bad key path, a parent key that does not exist (with
        did-you-mean) or is not a mapping/list, a list index out of range,
        or a value that is not valid YAML. A new *leaf* key is accepted:
        schema validation decides whether it is allowed.
    """
    result = copy.deepcopy(data)
    if not isinstance(result, dict):
        raise SpecError("the spec must be a mapping to apply --set overrides")
    for override in overrides:
        _apply_one(result, override, marks, model)
    return result


def _apply_one(
    data: dict, override: str, marks: dict[KeyPath, int] | None, model: type[pydantic.BaseModel] | None = None
) -> None:
    """Apply one override to `data` in place."""
    key_text, sep, value_text = override.partition("=")
    if not sep or not key_text.strip():
        raise _override_error(override, "expected KEY.PATH=VALUE")
    pieces = _parse_key(key_text, override)
    value = _parse_value(value_text, override)
    parent, done = _walk_to_parent(data, pieces, override, model, marks)
    key = _child_key(parent, pieces[-1], done, override)
    replaced: list[KeyPath] = []
    if isinstance(parent, dict) and key not in parent:
        parent[key], replaced = value, [done + (key,)]
    else:
        parent[key] = _merge(parent[key], value, done + (key,), replaced)
    for path in replaced if marks is not None else []:
        _mark_overridden(marks, path)


Overrides = str | Sequence[str]
"""What the Python API takes as ``--set`` overrides: one ``"key.path=value"`` string or a sequence of them."""


def override_list(overrides: Overrides | None) -> list[str]:
    """``overrides`` (``--set`` ``key.path=value`` strings) as a list: one string is one override, not its characters."""
    if overrides is None:
        return []
    if isinstance(overrides, str):
        return [overrides]
    if isinstance(overrides, (bytes, Mapping)) or not isinstance(overrides, Sequence | set | frozenset):
        raise SpecError(
            f'expected a str or a list of str ("key.path=value"), not {type(overrides).__name__}', path="overrides"
        )
    items = list(overrides)
    bad = [item for item in items if not isinstance(item, str)]
    if bad:
        raise SpecError(
            f'expected str items ("key.path=value"), got {type(bad[0]).__name__} {bad[0]!r}', path="overrides"
        )
    return items
