"""YAML side of spec loading: bounded safe parsing with line marks, and dumping.

This module knows nothing about the spec schema (that is `robctl.specio`).
It reads YAML with a safe loader and remembers where every key and list item
came from (`Marks`), refuses what would make reading unbounded (a file that
is not a regular file or is too large, nesting deeper than `MAX_DEPTH`,
aliases that expand past `MAX_NODES` nodes), and dumps a resolved spec
deterministically.

A key path is a tuple of mapping keys (``str``, or whatever scalar type the
YAML key had) and list indices (``int``); ``()`` is the document root.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, Node, ScalarNode, SequenceNode

from .errors import SpecError
from .paths import INPUT_LIMITS, read_input_bytes

__all__ = [
    "MAX_DEPTH",
    "MAX_NODES",
    "MAX_YAML_BYTES",
    "OVERRIDDEN",
    "KeyPath",
    "Marks",
    "dump_yaml",
    "format_path",
    "has_mark",
    "is_overridden",
    "line_for",
    "load_yaml",
    "load_yaml_text",
    "match_marks",
]

KeyPath = tuple[Any, ...]
"""Key path: mapping keys (usually ``str``) and list indices (``int``)."""

Marks = dict[KeyPath, int]
"""1-based line of every node, by key path (for a mapping entry: its key)."""

HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"
"""First bytes of an HDF5 file (a run file given where a spec is expected)."""

OVERRIDDEN = 0
"""Mark of a value set by `apply_overrides`: it has no line in the file."""

MAX_YAML_BYTES = INPUT_LIMITS["yaml"].max_bytes
"""Largest YAML file read (specs are a few kB; the biggest bundled sidecar is 6 kB)."""

MAX_DEPTH = 64
"""Deepest nesting of mappings and lists accepted (a spec nests about 6 deep)."""

MAX_NODES = 200_000
"""Most nodes a document may have with every alias expanded (an alias bomb has billions)."""

_MERGE_TAG = "tag:yaml.org,2002:merge"

# YAML 1.1 (PyYAML) reads ``1e-3`` and ``1.0e3`` as strings; specs are full of
# them (``dt: 1e-3``), so both loader and dumper also resolve exponent floats.
_EXP_FLOAT = re.compile(r"^[-+]?[0-9][0-9_]*(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")
_FLOAT_TAG = "tag:yaml.org,2002:float"
_SURROGATE = re.compile("[\ud800-\udfff]")


class _LimitError(yaml.MarkedYAMLError):
    """A document past `MAX_DEPTH` or `MAX_NODES` (raised while composing)."""


class _SpecLoader(yaml.SafeLoader):
    """`yaml.SafeLoader` that reads ``1e-3`` as a float and bounds nesting and aliases.

    While the node graph is composed (aliases share nodes, nothing is
    expanded), every node's expanded size and depth are computed from its
    children's, so an alias bomb or a deep nest is refused after O(nodes)
    work, before anything walks or constructs it.
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._extent: dict[int, tuple[int, int]] = {}  # id(node) -> (expanded nodes, expanded depth)

    def compose_node(self, parent: Node | None, index: Any) -> Node:
        """Compose one node (PyYAML's recursion), counting depth and expanded size."""
        if self.check_event(AliasEvent):
            return super().compose_node(parent, index)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _LimitError(
                    problem=f"nested deeper than {MAX_DEPTH} levels", problem_mark=self.peek_event().start_mark
                )
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        self._measure(node)
        return node

    def _measure(self, node: Node) -> None:
        """Record `node`'s expanded size and depth; raise `_LimitError` past the caps."""
        if isinstance(node, MappingNode):
            children = [child for pair in node.value for child in pair]
        elif isinstance(node, SequenceNode):
            children = list(node.value)
        else:
            children = []
        extents = [self._extent.get(id(child), (1, 1)) for child in children]  # absent: a recursive alias
        size = 1 + sum(e[0] for e in extents)
        depth = 1 + max((e[1] for e in extents), default=0)
        if size > MAX_NODES:
            raise _LimitError(
                problem=f"document too large: more than {MAX_NODES} nodes with aliases expanded",
                problem_mark=node.start_mark,
            )
        if depth > MAX_DEPTH:
            raise _LimitError(
                problem=f"nested deeper than {MAX_DEPTH} levels (aliases expanded)", problem_mark=node.start_mark
            )
        self._extent[id(node)] = (size, depth)


class _SpecDumper(yaml.SafeDumper):
    """`yaml.SafeDumper` that quotes strings `_SpecLoader` would read as floats and writes tuples as lists."""


for _cls in (_SpecLoader, _SpecDumper):
    _cls.add_implicit_resolver(_FLOAT_TAG, _EXP_FLOAT, list("-+0123456789"))
_SpecDumper.add_representer(tuple, yaml.SafeDumper.represent_list)  # a tuple is written as a list


# --------------------------------------------------------------------------
# loading


def load_yaml(path: Path) -> tuple[Any, Marks]:
    """Read a YAML file with the safe loader, keeping line marks.

    Parameters
    ----------
    path : Path
        The file (UTF-8; a byte-order mark is ignored).

    Returns
    -------
    data : Any
        Plain Python data (dict, list, str, int, float, bool, None, date).
    marks : Marks
        1-based line of every mapping key and list item, by key path.

    Raises
    ------
    SpecError
        File not found or unreadable, not a regular file or over
        `MAX_YAML_BYTES` (checked before reading), not UTF-8, empty, a YAML
        syntax error, a duplicate key, a tag the safe loader does not
        construct (``!!python/object`` ...), nesting past `MAX_DEPTH` or
        aliases expanding past `MAX_NODES`.
    """
    path = Path(path)
    raw = read_input_bytes(path, MAX_YAML_BYTES, "YAML file")
    if raw[:8] == HDF5_SIGNATURE:
        raise SpecError("an HDF5 file (a run file?), not a YAML spec: see it with robctl show", file=str(path))
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        raise SpecError(f"not UTF-8 text (byte {err.start})", file=str(path)) from None
    return load_yaml_text(text, str(path))


def load_yaml_text(text: str, filename: str) -> tuple[Any, Marks]:
    """Parse YAML text with the safe loader, keeping line marks.

    Parameters
    ----------
    text : str
        The YAML document (exactly one).
    filename : str
        Name used in error messages.

    Returns
    -------
    data : Any
        Plain Python data.
    marks : Marks
        1-based line of every mapping key and list item, by key path.

    Raises
    ------
    SpecError
        Empty text, a YAML syntax error, a duplicate key, or an unsafe tag.
    """
    try:
        loader = _SpecLoader(text)
    except yaml.YAMLError as err:
        raise _yaml_error(err, filename, text) from None
    try:
        node = loader.get_single_node()
        if node is None:
            raise SpecError("empty file (no YAML document)", file=filename)
        marks: Marks = {(): node.start_mark.line + 1}
        _collect_marks(loader, node, (), marks, set(), filename)
        data = loader.construct_document(node)
    except yaml.YAMLError as err:
        raise _yaml_error(err, filename, text) from None
    finally:
        loader.dispose()
    return data, marks


def _collect_marks(
    loader: yaml.SafeLoader, node: Node, path: KeyPath, marks: Marks, visited: set[int], filename: str
) -> None:
    """Record the line of every child of `node`; reject duplicate keys.

    Each node is walked once: below a second reference to an anchored node
    (an alias) only the alias's own line is recorded, so the walk is linear
    in the document, whatever the aliases expand to.
    """
    if id(node) in visited:
        return
    visited.add(id(node))
    if isinstance(node, ScalarNode):
        _check_text(node, path, filename)
    if isinstance(node, MappingNode):
        _check_duplicates(loader, node, path, filename)
        loader.flatten_mapping(node)  # resolve ``<<`` merge keys
        for key_node, value_node in node.value:
            _check_text(key_node, path, filename)
            key = loader.construct_object(key_node, deep=True)
            marks[path + (key,)] = key_node.start_mark.line + 1
            _collect_marks(loader, value_node, path + (key,), marks, visited, filename)
    elif isinstance(node, SequenceNode):
        for index, item in enumerate(node.value):
            marks[path + (index,)] = item.start_mark.line + 1
            _collect_marks(loader, item, path + (index,), marks, visited, filename)


def _check_text(node: Node, path: KeyPath, filename: str) -> None:
    """`SpecError` on the key if a scalar holds a lone surrogate (``"\\ud800"``): no text encoding holds one."""
    found = _SURROGATE.search(node.value) if isinstance(node, ScalarNode) and isinstance(node.value, str) else None
    if found is not None:
        raise SpecError(
            f"a lone surrogate (\\u{ord(found.group()):04x}) in a string: not valid text",
            path=format_path(path) or None,
            file=filename,
            line=node.start_mark.line + 1,
        )


def _check_duplicates(loader: yaml.SafeLoader, node: MappingNode, path: KeyPath, filename: str) -> None:
    """Raise `SpecError` if a key occurs twice in the mapping `node`."""
    seen: dict[Any, int] = {}
    for key_node, _ in node.value:
        if key_node.tag == _MERGE_TAG:
            continue
        line = key_node.start_mark.line + 1
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise SpecError(
                "a mapping key must be a plain scalar", path=format_path(path) or None, file=filename, line=line
            ) from None
        if key in seen:
            raise SpecError(
                f"duplicate key {key!r} (first on line {seen[key]})",
                path=format_path(path + (key,)),
                file=filename,
                line=line,
            )
        seen[key] = line


def _yaml_error(err: yaml.YAMLError, filename: str, text: str) -> SpecError:
    """Turn a PyYAML error into a one-line `SpecError` with its line."""
    if not isinstance(err, yaml.MarkedYAMLError):
        position = getattr(err, "position", None)  # yaml.reader.ReaderError
        line = text.count("\n", 0, position) + 1 if isinstance(position, int) else None
        return SpecError(f"invalid YAML: {str(err).splitlines()[0]}", file=filename, line=line)
    problem = err.problem or "invalid YAML"
    mark, context = err.problem_mark, err.context
    if context == "while scanning a simple key" and err.context_mark is not None:
        mark, context = err.context_mark, None  # the key that lacks its ':'
    if mark is None:
        mark = err.context_mark
    line = mark.line + 1 if mark is not None else None
    if isinstance(err, _LimitError):
        return SpecError(f"YAML {problem}", file=filename, line=line)
    if isinstance(err, yaml.constructor.ConstructorError):
        return SpecError(_constructor_message(problem), file=filename, line=line)
    if "'\\t'" in problem:
        return SpecError("invalid YAML: tab character (indent with spaces)", file=filename, line=line)
    if problem == "but found another document":
        return SpecError("invalid YAML: more than one document ('---')", file=filename, line=line)
    message = f"invalid YAML: {problem}"
    if context:
        cline = err.context_mark.line + 1 if err.context_mark else None
        message += f" ({context} on line {cline})" if cline and cline != line else f" ({context})"
    return SpecError(message, file=filename, line=line)


def _constructor_message(problem: str) -> str:
    """Short message for a tag the safe loader refuses."""
    found = re.search(r"for the tag '([^']*)'", problem)
    if not found:
        return f"invalid YAML: {problem}"
    tag = found.group(1).replace("tag:yaml.org,2002:", "!!")
    return (
        f"unsupported YAML tag '{tag}' (specs hold plain data only: mappings, lists, strings, numbers, booleans, null)"
    )


# --------------------------------------------------------------------------
# locations


def format_path(path: Sequence[Any]) -> str:
    """Render a key path as ``controller.kp[1]`` (``''`` for the root).

    Parameters
    ----------
    path : sequence of str or int
        Mapping keys and list indices.

    Returns
    -------
    str
        Dotted keys, list indices in brackets.
    """
    text = ""
    for elem in path:
        if isinstance(elem, int) and not isinstance(elem, bool):
            text += f"[{elem}]"
        else:
            text += f".{elem}" if text else str(elem)
    return text


def match_marks(marks: Mapping[KeyPath, int], loc: Sequence[Any]) -> KeyPath:
    """Longest data path along `loc`, skipping elements absent from `marks`.

    Notes
    -----
    Greedy: each element of `loc` is appended if the extended path has a mark
    and skipped otherwise, so union tags (``'pd'``), union member labels
    (``'list[float]'``, ``'function-after[...]'``) and ``'[key]'`` drop out,
    while the walk carries on with the rest of `loc`.
    """
    path: KeyPath = ()
    for elem in loc:
        if has_mark(marks, path + (elem,)):
            path = path + (elem,)
    return path


def has_mark(marks: Mapping[KeyPath, int], path: KeyPath) -> bool:
    """Whether `path` is marked (unhashable pieces are never marked)."""
    try:
        return path in marks
    except TypeError:
        return False


def line_for(marks: Mapping[KeyPath, int], loc: Sequence[Any]) -> int | None:
    """1-based line of the deepest marked path along a pydantic `loc`.

    Parameters
    ----------
    marks : Marks
        From `load_yaml`.
    loc : sequence of str or int
        A pydantic error location; elements not in the data (union tags,
        member labels) are skipped and matching continues after them.

    Returns
    -------
    int or None
        The line; None if not even the root is marked, or if the value was
        set by `apply_overrides` (mark `OVERRIDDEN`).
    """
    return marks.get(match_marks(marks, loc)) or None


def is_overridden(marks: Mapping[KeyPath, int], loc: Sequence[Any]) -> bool:
    """Whether the deepest marked path along `loc` was set by `apply_overrides` (``--set``)."""
    return marks.get(match_marks(marks, loc)) == OVERRIDDEN


# --------------------------------------------------------------------------
# dumping


def dump_yaml(data: Any) -> str:
    """Deterministic YAML text of plain data, e.g. a resolved spec.

    Parameters
    ----------
    data : Any
        Dicts (key order kept), lists, tuples (written as lists), str, int,
        float, bool, None.

    Returns
    -------
    str
        Block style with short lists of scalars in flow style, unicode
        kept; `load_yaml_text` reads it back to equal data.
    """
    return yaml.dump(data, Dumper=_SpecDumper, sort_keys=False, default_flow_style=None, allow_unicode=True, width=100)
