"""The files of ``robctl identify propose``/``status``: SPACE.yaml, the proposals and ``--test PROPOSAL=LOG``.

A proposal (``next.yaml``) is a trajectory spec and a ``test:`` block (index,
parameters, origin, probability, the space's sha256, created); these
functions read it back, refusing one of another space or one given twice
(`robctl.cli.identify_active` uses them).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import SpecError


def sha256_of_space(space: Any) -> str:
    """sha256 of a test space (`robctl.identification.TestSpace`): its validated mapping as canonical JSON.

    Comments, key order and formatting of SPACE.yaml do not change it, nor do
    the loop's settings (budget, batch, stop_probability, seed); any change
    of the trajectory family or of a bound does.
    """
    text = json.dumps(space.model_dump(mode="json"), sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def load_select_options(path: Path, robot: Any) -> tuple[Any, Any, str]:
    """SPACE.yaml as (`SelectOptions`, built `Space`, space sha256); errors name the key and line of the file."""
    from pydantic import ValidationError

    from ..identification.active import build_space
    from ..identification.spec import SelectOptions
    from ..specio import load_yaml, validation_error_to_spec_error
    from ..yamlio import line_for

    data, marks = load_yaml(path)
    if not isinstance(data, dict):
        raise SpecError(
            "not a test-space file: give a mapping with space: {trajectory: ..., bounds: ...} "
            "(the keys of a spec's identification.select)",
            file=str(path),
        )
    try:
        options = SelectOptions.model_validate(data)
    except ValidationError as err:
        raise validation_error_to_spec_error(err, marks, str(path), model=SelectOptions) from None
    try:
        space = build_space(options.space, robot.n, where="space")
    except SpecError as err:
        keys = [part for part in (err.path or "").replace("[", ".").replace("]", "").split(".") if part]
        loc = [int(part) if part.isdigit() else part for part in keys]
        raise SpecError(err.message, path=err.path, file=str(path), line=line_for(marks, loc)) from None
    return options, space, sha256_of_space(options.space)


@dataclass
class RobotTest:
    """One test run on the robot: its proposal file, the log recorded when it ran, what the proposal says."""

    proposal: Path
    log: Path
    index: int
    x: Any
    origin: str
    probability: float | None
    created: str
    key: str


def parse_test_option(item: str) -> tuple[Path, Path]:
    """``PROPOSAL.yaml=LOG`` of ``--test`` as two existing paths (split at the first ``=`` after a .yaml/.yml)."""
    cut = -1
    for suffix in (".yaml=", ".yml="):
        at = item.lower().find(suffix)
        if at >= 0 and (cut < 0 or at < cut):
            cut = at + len(suffix) - 1
    if cut < 0:
        cut = item.find("=")
    if cut <= 0 or cut == len(item) - 1:
        raise SpecError(
            f"--test {item!r}: give PROPOSAL=LOG, the proposal file (next.yaml) and the log recorded when "
            "it ran, e.g. --test next.yaml=run5.csv",
            path="--test",
        )
    proposal, log = Path(item[:cut]), Path(item[cut + 1 :])
    for path in (proposal, log):
        if not path.exists():
            raise SpecError(f"--test {item!r}: {path} does not exist", path="--test")
    return proposal, log


def read_proposal(path: Path, log: Path, space: Any, space_sha: str) -> RobotTest:
    """A proposal file written by ``propose`` as a `RobotTest`; refused (naming the file) if of another space."""
    import numpy as np

    from ..specio import load_yaml
    from ..yamlio import line_for

    data, marks = load_yaml(path)
    test = data.get("test") if isinstance(data, dict) else None
    if not isinstance(test, dict):
        raise SpecError("not a proposal of robctl identify propose (no test: block)", path="--test", file=str(path))

    def need(key: str, kind: type | tuple[type, ...]) -> Any:
        value = test.get(key)
        if not isinstance(value, kind) or isinstance(value, bool):
            line = line_for(marks, ("test", key))
            raise SpecError(f"missing or not a {getattr(kind, '__name__', 'value')}", f"test.{key}", str(path), line)
        return value

    sha = need("space_sha256", str)
    if sha != space_sha:
        raise SpecError(
            f"a proposal of another test space (space_sha256 {sha[:12]}…, --space's is {space_sha[:12]}…): "
            "tests of different spaces are never mixed; give the SPACE.yaml it was proposed from",
            path="test.space_sha256",
            file=str(path),
            line=line_for(marks, ("test", "space_sha256")),
        )
    index = need("index", int)
    parameters = need("parameters", dict)
    names = [dim.name for dim in space.dimensions]
    if sorted(parameters) != sorted(names):
        raise SpecError(
            f"parameters {sorted(parameters)} are not the space's dimensions {names}",
            "test.parameters",
            str(path),
            line_for(marks, ("test", "parameters")),
        )
    try:
        x = np.array([float(parameters[name]) for name in names])
    except (TypeError, ValueError):
        raise SpecError(
            "a parameter is not a number", "test.parameters", str(path), line_for(marks, ("test", "parameters"))
        ) from None
    origin = need("origin", str)
    probability = test.get("probability")
    created = str(test.get("created", ""))

    def refuse(message: str, key: str) -> SpecError:
        return SpecError(message, f"test.{key}", str(path), line_for(marks, ("test", key)))

    if index < 0:
        raise refuse(f"index {index} is negative: tests are numbered from 0", "index")
    if origin not in ORIGINS:
        raise refuse(f"origin {origin!r} is not one of {', '.join(ORIGINS)}", "origin")
    outside = [dim.name for dim, v in zip(space.dimensions, x) if not dim.low <= v <= dim.high]
    if not np.all(np.isfinite(x)) or outside:
        raise refuse(f"parameters outside the space's bounds: {', '.join(outside) or 'not finite'}", "parameters")
    if probability is not None and (
        isinstance(probability, bool) or not isinstance(probability, (int, float)) or not 0 <= probability <= 1
    ):
        raise refuse(f"probability {probability!r} is not a number in [0, 1] (or null)", "probability")
    if _trajectory(data.get("trajectory")) != _trajectory(space.trajectory(x)):
        raise SpecError(
            "the trajectory is not the space's at the test's parameters (edited after propose wrote it?): "
            "the log must come from the proposal as written",
            "trajectory",
            str(path),
            line_for(marks, ("trajectory",)),
        )
    key = hashlib.sha256(json.dumps([index, names, x.tolist(), origin, created]).encode()).hexdigest()
    return RobotTest(path, log, index, x, origin, probability, created, key)


ORIGINS = ("sobol", "bayesian", "random")
"""How a proposal's test was chosen (`robctl.identification.active.choose_tests`)."""


def _trajectory(data: Any) -> Any:
    """A trajectory mapping as its validated spec's plain data (None when it does not validate)."""
    from pydantic import TypeAdapter, ValidationError

    from ..trajectories import TrajectorySpec

    try:
        return TypeAdapter(TrajectorySpec).validate_python(data).model_dump(mode="json")
    except ValidationError:
        return None


def read_tests(items: list[str], space: Any, space_sha: str) -> list[RobotTest]:
    """The ``--test`` options as `RobotTest` in index order; the same proposal (or proposal file) twice is refused."""
    tests: list[RobotTest] = []
    seen: dict[str, Path] = {}
    indices: dict[int, Path] = {}
    for item in items:
        proposal, log = parse_test_option(item)
        test = read_proposal(proposal, log, space, space_sha)
        for key in (str(proposal.resolve()), test.key):
            if key in seen:
                raise SpecError(
                    f"{proposal}: the same proposal as {seen[key]} (test {test.index}): each test is given once",
                    path="--test",
                )
            seen[key] = proposal
        if test.index in indices:
            raise SpecError(
                f"{proposal}: test {test.index} is also {indices[test.index]}: give each test index once "
                "(the proposal that was run on the robot)",
                path="--test",
            )
        indices[test.index] = proposal
        tests.append(test)
    return sorted(tests, key=lambda test: test.index)
