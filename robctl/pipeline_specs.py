"""The specs of the identification step's runs, derived from the validated spec, and their seeds.

A data-collection run (`collection_spec`: the excitation on one plant) and a
test of ``identification.select`` (`test_spec`: the test space's trajectory
at one point, on the spec's ``plant:``) are the spec with its trajectory,
the driving controller, the plant and a seed of their own, derived with
``model_copy`` so that every run file records exactly how its data were made.
An error in a derived spec names the key of the original it comes from
(`source_path`). Seeds come from the spec's seed and the run's role and
index (`collection_seed`, `test_seed`), never from the order runs finish in.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pydantic import TypeAdapter, ValidationError

from .errors import SpecError
from .spec import InitialSpec, LoadedSpec, path_to_loc
from .trajectories import TrajectorySpec
from .yamlio import dump_yaml, format_path


def collection_spec(loaded: LoadedSpec, plant: Any, seed: int, filename: str) -> LoadedSpec:
    """The spec of one data-collection run, derived from the validated spec with ``model_copy``.

    Parameters
    ----------
    loaded : LoadedSpec
        The spec with an ``identification:`` section.
    plant : ParameterChoice
        The plant variation of this run (a validated ``plant:`` value).
    seed : int
        The run's seed (`collection_seed`).
    filename : str
        How errors name the collection spec.

    Returns
    -------
    LoadedSpec
        The original spec with ``trajectory`` = the excitation with ``repeat``
        multiplied by ``repeats``, ``controller`` = the driving controller
        (``controllers``, ``identification`` and ``initial`` dropped,
        ``simulation.duration`` unset: the excitation sets it), ``plant``,
        ``seed``, ``sensors`` = ``identification.sensors`` when given, and
        ``name`` ``<name>-identify``. Its ``resolved_yaml`` is that spec
        dumped from the model (the keys set, as `load_spec` reads them back).

    Raises
    ------
    SpecError
        The repeated excitation does not validate (path ``trajectory…`` of
        the collection spec).
    """
    ident = loaded.spec.identification
    excitation = validated_copy(ident.excitation, {"repeat": ident.excitation.repeat * ident.repeats}, "trajectory")
    return derived_spec(loaded, excitation, plant, seed, filename)


def test_spec(loaded: LoadedSpec, trajectory: dict[str, Any], seed: int, filename: str) -> LoadedSpec:
    """The spec of one test of ``identification.select``: as `collection_spec`, with the test's trajectory.

    Parameters
    ----------
    loaded : LoadedSpec
        The spec with an ``identification.select`` section.
    trajectory : dict
        The test's trajectory spec data (`robctl.identification.active.Space.trajectory` at its point).
    seed : int
        The test's seed (`test_seed`: from the spec's seed and the test's index).
    filename : str
        How errors name the test spec.

    Returns
    -------
    LoadedSpec
        ``trajectory`` = the test's (once, not repeated), ``controller`` =
        the driving controller, ``plant`` = the spec's ``plant:``, and the
        rest as `collection_spec`.

    Raises
    ------
    SpecError
        The trajectory does not validate (path ``trajectory…`` of the test spec).
    """
    try:
        validated = TypeAdapter(TrajectorySpec).validate_python(trajectory)
    except ValidationError as err:
        first = err.errors()[0]
        loc = [part for part in first["loc"] if part != trajectory.get("kind")]
        raise SpecError(first["msg"], path=format_path(["trajectory", *loc])) from None
    return derived_spec(loaded, validated, loaded.spec.plant, seed, filename)


def derived_spec(loaded: LoadedSpec, trajectory: Any, plant: Any, seed: int, filename: str) -> LoadedSpec:
    """The spec of one run of the driving controller on ``trajectory`` (`collection_spec`, `test_spec`)."""
    spec = loaded.spec
    ident = spec.identification
    update: dict[str, Any] = {
        "name": f"{spec.name}-identify",
        "trajectory": trajectory,
        "controller": ident.controller,
        "controllers": None,
        "identification": None,
        "initial": InitialSpec(),
        "plant": plant,
        "seed": seed,
    }
    if spec.simulation.duration is not None:
        update["simulation"] = validated_copy(spec.simulation, {}, "simulation", drop="duration")
    if ident.sensors is not None:
        update["sensors"] = ident.sensors
    sub = spec.model_copy(update=update)
    data = sub.model_dump(mode="json", by_alias=True, exclude_unset=True)
    for key in ("controllers", "identification", "initial"):  # unset in the collection spec: dropped
        data.pop(key, None)
    return LoadedSpec(
        spec=sub,
        path=None,
        base_dir=loaded.base_dir,
        resolved_yaml=dump_yaml(data),
        data=data,
        marks=None,
        filename=filename,
        limits=loaded.limits,
    )


def validated_copy(model: Any, update: dict[str, Any], path: str, drop: str | None = None) -> Any:
    """A validated copy of the spec model ``model`` with ``update`` and without the key ``drop``.

    The copy has the keys set that ``model`` had (plus ``update``'s), so that
    validators reading ``model_fields_set`` judge it as they judged ``model``.
    """
    data = {key: value for key, value in model.model_dump(by_alias=True, exclude_unset=True).items() if key != drop}
    try:
        return type(model).model_validate({**data, **update})
    except ValidationError as err:
        first = err.errors()[0]
        loc = format_path([path, *first["loc"]])
        raise SpecError(first["msg"], path=loc) from None


def collection_sections(
    ident: Any, plants: list[Any] | int | None, role: str, index: int
) -> dict[str, tuple[str | int, ...]]:
    """Where each section of collection run ``index`` comes from in the spec (key-path tuples)."""
    key = "plants" if role == "train" else "validation_plants"
    if plants is None:
        plant: tuple[str | int, ...] = ("plant",)
    elif isinstance(plants, int):
        plant = ("identification", key)
    else:
        plant = ("identification", key, index)
    sections = {
        "trajectory": ("identification", "excitation"),
        "controller": ("identification", "controller"),
        "plant": plant,
    }
    if ident.sensors is not None:
        sections["sensors"] = ("identification", "sensors")
    return sections


def source_path(path: str | None, sections: dict[str, tuple[str | int, ...]]) -> str:
    """The spec key of an error at ``path`` of a collection spec (its section mapped by ``sections``)."""
    loc = path_to_loc(path or "")
    if not loc:
        return "identification"
    head = sections.get(loc[0])
    return format_path(head + loc[1:]) if head is not None else path


def collection_seed(seed: int, role: str, index: int) -> int:
    stream = 1000 + index if role == "train" else 2000 + index
    return int(np.random.SeedSequence([seed, stream]).generate_state(1)[0])


TEST_STREAM = 3000
"""SeedSequence key of test i is ``[spec seed, TEST_STREAM + i]`` (train plants 1000 + i, validation 2000 + i)."""


def test_seed(seed: int, index: int) -> int:
    """The seed of test ``index`` (0-based) of a spec with ``seed``: from the index, never from completion order."""
    return int(np.random.SeedSequence([seed, TEST_STREAM + index]).generate_state(1)[0])


def fit_path(path: str | None) -> str:
    return "identification.fit" + (f".{path}" if path else "")
