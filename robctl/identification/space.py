"""The space active identification searches: a trajectory family with bounded parameters.

`build_space` turns an ``identification.select.space`` section (`robctl.identification.spec.TestSpace`)
into a `Space`: its dimensions (one per searched number), a point's trajectory spec, scrambled
Sobol and uniform points, and a check of the space against the robot's URDF limits
(`space_limit_violations`). The loop that searches it is `robctl.identification.active`.
"""

from __future__ import annotations

import typing
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import SpecError
from ..robots import Robot
from .spec import TestSpace

MAX_DIMENSIONS = 64
"""Largest number of searched numbers (one length scale each in the Gaussian process)."""
_TABLES = {"fourier": ("a", "b")}
"""Trajectory parameters that are tables (joints × harmonics): ``[low, high]`` bounds every entry."""
_NOT_SEARCHED = frozenset({"kind", "repeat", "file", "points", "times", "seed", "harmonics", "interpolation"})
"""Trajectory fields that are not numbers to search (kinds, counts, files, integer seeds)."""
_UNITS = {
    "offset": "rad",
    "amplitude": "rad",
    "omega": "rad/s",
    "phase": "rad",
    "duration": "s",
    "base_frequency": "Hz",
    "a": "rad/s",
    "b": "rad/s",
    "position": "rad",
    "start": "rad",
    "omega_n": "rad/s",
}
"""Units of the searchable trajectory parameters (revolute joints; their spec field descriptions)."""


@dataclass(frozen=True)
class Dimension:
    """One searched number: ``name`` (``omega``, ``amplitude[2]``, ``a[1,3]``; 1-based), its range and unit."""

    name: str
    low: float
    high: float
    unit: str
    param: str
    index: tuple[int, ...] = ()


@dataclass(frozen=True)
class Space:
    """A trajectory family with bounded parameters (`build_space`); points are (d,) arrays in physical units."""

    base: dict[str, Any]
    dimensions: tuple[Dimension, ...]
    shapes: dict[str, tuple[int, ...]]

    @property
    def low(self) -> np.ndarray:
        """Lower bounds (d,)."""
        return np.array([dim.low for dim in self.dimensions])

    @property
    def high(self) -> np.ndarray:
        """Upper bounds (d,)."""
        return np.array([dim.high for dim in self.dimensions])

    @property
    def d(self) -> int:
        """Number of dimensions."""
        return len(self.dimensions)

    def to_unit(self, x: np.ndarray) -> np.ndarray:
        """Points (…, d) scaled to [0, 1]^d."""
        return (np.asarray(x, dtype=float) - self.low) / (self.high - self.low)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Points (…, d) of [0, 1]^d in physical units."""
        return self.low + np.asarray(u, dtype=float) * (self.high - self.low)

    def trajectory(self, x: np.ndarray) -> dict[str, Any]:
        """The trajectory spec data of point ``x`` (validates as a `robctl.trajectories.TrajectorySpec`).

        Bounded coefficient tables replace the base's random ones (``harmonics``,
        ``amplitude`` and ``seed`` are dropped then).
        """
        values = {param: np.zeros(shape) for param, shape in self.shapes.items()}
        for dim, value in zip(self.dimensions, np.asarray(x, dtype=float)):
            values[dim.param][dim.index] = value
        tables = set(_TABLES.get(self.base.get("kind", ""), ())) & set(self.shapes)
        drop = ("harmonics", "amplitude", "seed") if tables else ()
        data = {key: value for key, value in self.base.items() if key not in drop}
        for param, array in values.items():
            data[param] = float(array) if array.ndim == 0 else array.tolist()
        return data

    def parameters(self, x: np.ndarray) -> dict[str, float]:
        """Dimension name → value of point ``x``."""
        return {dim.name: float(value) for dim, value in zip(self.dimensions, np.asarray(x, dtype=float))}

    def sobol(self, count: int, seed: int, skip: int = 0) -> np.ndarray:
        """Points ``skip … skip + count − 1`` of the seed's scrambled Sobol sequence (count, d)."""
        from scipy.stats import qmc

        engine = qmc.Sobol(self.d, scramble=True, seed=np.random.default_rng([seed, 25]))
        if skip:
            engine.fast_forward(skip)
        with warnings.catch_warnings():  # "balance properties" of counts that are not powers of 2
            warnings.simplefilter("ignore", UserWarning)
            return self.from_unit(engine.random(count))

    def uniform(self, count: int, rng: np.random.Generator) -> np.ndarray:
        """``count`` uniform random points (count, d)."""
        return self.from_unit(rng.random((count, self.d)))


def build_space(spec: TestSpace, n_joints: int, where: str = "identification.select.space") -> Space:
    """The dimensions of a `TestSpace` for a robot of ``n_joints`` joints.

    Raises
    ------
    SpecError
        A bound that is not ``[low, high]`` with finite low < high (or one pair
        per joint), a parameter the trajectory kind does not have or that is
        not a number, a parameter both given and bounded, or a trajectory that
        does not validate at the centre of the space (path under ``where``).
    """
    from ..trajectories import TrajectorySpec

    kind = spec.trajectory.get("kind")
    model = _trajectory_model(kind, where)
    tables = _TABLES.get(kind, ())
    dims: list[Dimension] = []
    shapes: dict[str, tuple[int, ...]] = {}
    for param, bound in spec.bounds.items():
        key = f"{where}.bounds.{param}"
        if param not in model.model_fields or param in _NOT_SEARCHED:
            known = ", ".join(sorted(set(model.model_fields) - _NOT_SEARCHED))
            raise SpecError(f"{kind} trajectories have no number parameter {param!r} (searchable: {known})", path=key)
        if param in spec.trajectory:
            raise SpecError(f"{param} is both given in the trajectory and bounded: give it in one place", path=key)
        if param in tables:
            harmonics = spec.trajectory.get("harmonics")
            if not isinstance(harmonics, int) or isinstance(harmonics, bool) or harmonics < 1:
                raise SpecError(f"bounding {param} needs harmonics: L (a positive integer) in the trajectory", path=key)
            shape: tuple[int, ...] = (n_joints, harmonics)
        else:
            shape = () if np.ndim(bound) == 1 else (n_joints,)
        pairs = _pairs(bound, shape, key)
        shapes[param] = shape
        unit = _UNITS.get(param, "")
        for index in np.ndindex(*shape) if shape else [()]:
            low, high = pairs[index] if shape and pairs.ndim > 1 else pairs
            label = param + ("[" + ",".join(str(i + 1) for i in index) + "]" if index else "")
            dims.append(Dimension(label, float(low), float(high), unit, param, tuple(index)))
    if len(dims) > MAX_DIMENSIONS:
        raise SpecError(
            f"{len(dims)} dimensions: at most {MAX_DIMENSIONS} (a Gaussian process over more needs far more tests "
            "than a budget allows; bound fewer parameters, or one number for every joint)",
            path=f"{where}.bounds",
        )
    space = Space(dict(spec.trajectory), tuple(dims), shapes)
    from pydantic import TypeAdapter, ValidationError

    try:
        TypeAdapter(TrajectorySpec).validate_python(space.trajectory((space.low + space.high) / 2))
    except ValidationError as err:
        first = err.errors()[0]
        loc = ".".join(str(part) for part in first["loc"][1:])
        raise SpecError(
            f"the space's trajectory: {first['msg']}", path=f"{where}.trajectory.{loc}".rstrip(".")
        ) from None
    return space


def _trajectory_model(kind: Any, where: str) -> Any:
    """The pydantic model of trajectory ``kind`` (SpecError naming ``where.trajectory.kind``)."""
    from ..trajectories import TrajectorySpec

    models = typing.get_args(typing.get_args(TrajectorySpec)[0])  # Annotated[Union[...], Field] → the models
    choices = {typing.get_args(model.model_fields["kind"].annotation)[0]: model for model in models}
    if kind not in choices:
        raise SpecError(
            f"unknown trajectory kind {kind!r} (one of {', '.join(sorted(choices))})", path=f"{where}.trajectory.kind"
        )
    return choices[kind]


def _pairs(bound: Any, shape: tuple[int, ...], key: str) -> np.ndarray:
    """``bound`` as an array of [low, high] pairs: (2,), or shape + (2,); SpecError naming ``key``."""
    try:
        pairs = np.asarray(bound, dtype=float)
    except (TypeError, ValueError):
        raise SpecError("expected [low, high] or one [low, high] per joint", path=key) from None
    ok_shapes = [(2,), (*shape, 2)] if shape else [(2,)]
    if pairs.shape not in ok_shapes:
        want = "[low, high]" + (f" or {shape[0]} pairs (one per joint)" if len(shape) == 1 else "")
        if len(shape) == 2:
            want = f"[low, high] (every coefficient) or {shape[0]} rows of {shape[1]} pairs"
        raise SpecError(f"expected {want}, got {np.shape(bound)}", path=key)
    if not np.all(np.isfinite(pairs)) or np.any(pairs[..., 0] >= pairs[..., 1]):
        raise SpecError("every bound must be finite with low < high", path=key)
    if pairs.ndim == 1 and shape:
        pairs = np.broadcast_to(pairs, (*shape, 2))
    return pairs


def space_limit_violations(space: Space, robot: Robot, points: int = 64) -> list[str]:
    """Messages for space points whose reference leaves the robot's URDF position or velocity limits.

    The reference is evaluated at the corners of the space (up to 8
    dimensions) and at ``points`` Sobol points, on a 100 Hz grid; an empty
    list when every one stays inside. It is a check of the space, not a proof:
    each test is checked again when it runs (`robctl.reference_limits`).
    """
    from pydantic import TypeAdapter

    from ..reference_limits import reference_limit_violations
    from ..trajectories import TrajectorySpec, build_trajectory

    adapter = TypeAdapter(TrajectorySpec)
    corners = np.array(list(np.ndindex(*(2,) * space.d)), dtype=float) if space.d <= 8 else np.empty((0, space.d))
    found: list[str] = []
    for x in np.vstack([space.from_unit(corners), space.sobol(points, seed=0)]):
        traj = build_trajectory(adapter.validate_python(space.trajectory(x)), robot.n)
        t = np.arange(0.0, traj.duration, 0.01)
        ref = traj.evaluate(t)
        hits = reference_limit_violations(
            robot.joint_names, robot.joint_types, t, ref.q, ref.dq, robot.position_limit, robot.velocity_limit
        )
        for hit in hits:
            found.append(f"at {_format_point(space, x)}: {hit.message()}")
        if found:
            return found
    return found


def _format_point(space: Space, x: np.ndarray) -> str:
    return ", ".join(f"{name} = {value:.4g}" for name, value in space.parameters(x).items())
