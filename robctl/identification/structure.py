"""The structure of an identification: directions that may vary, and the prior that bounds them.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C and §IV
(the "manually determined bounds" are the prior that limits the search).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import ValidationError

from ..errors import SpecError
from ..robots import Robot, load_robot
from ..specio import load_yaml, validation_error_to_spec_error
from ..uncertainty import UncertaintySet, UncertaintySpec, build_uncertainty, uncertainty_from_dict

SIGN_CONSTRAINED = (".m", ".armature", ".viscous", ".coulomb")
"""Parameters the default box keeps non-negative (mass, armature, friction)."""


@dataclass(frozen=True)
class Structure:
    """Directions that may vary, and the prior that bounds them.

    ``θ = theta0 + G·δ``; the identified coefficient box ``c ± r`` must lie
    in ``[lower, upper]`` (k,), the disturbance box in ``[d_lower, d_upper]``
    (n,) N·m; infinite entries mean unbounded.
    """

    theta0: np.ndarray
    G: np.ndarray
    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    d_lower: np.ndarray
    d_upper: np.ndarray
    payload_mid_kg: float | None = None
    description: str = ""
    motors: Any = None

    @property
    def k(self) -> int:
        """Number of generators."""
        return self.G.shape[1]


def box_structure(robot: Robot) -> Structure:
    """One unit generator per parameter, centred on the URDF values.

    Prior: masses, armatures and friction coefficients stay non-negative;
    everything else (and the disturbance) is unbounded.
    """
    p, n = robot.n_params, robot.n
    theta0 = robot.theta_urdf.copy()
    lower = np.full(p, -np.inf)
    for i, name in enumerate(robot.param_names):
        if name.endswith(SIGN_CONSTRAINED):
            lower[i] = -theta0[i]
    return Structure(
        theta0,
        np.eye(p),
        tuple(robot.param_names),
        lower,
        np.full(p, np.inf),
        np.full(n, -np.inf),
        np.full(n, np.inf),
        None,
        f"box over all {p} parameters (masses, armature, friction ≥ 0)",
    )


def structure_from_set(uset: UncertaintySet, bounded_disturbance: bool, description: str) -> Structure:
    """The generators of ``uset`` with the set itself as the prior."""
    Z, n = uset.parameters, uset.disturbance.center.size
    box = uset.disturbance
    d_lo = box.center - box.radius if bounded_disturbance else np.full(n, -np.inf)
    d_hi = box.center + box.radius if bounded_disturbance else np.full(n, np.inf)
    return Structure(
        Z.center.copy(),
        Z.generators.copy(),
        Z.names,
        -np.ones(Z.k),
        np.ones(Z.k),
        d_lo,
        d_hi,
        Z.payload_mid_kg,
        description,
        uset.motors,
    )


def structure_from_spec(
    spec: UncertaintySpec, robot: Robot, base_dir: Path | None, description: str = "uncertainty spec"
) -> Structure:
    """The set an uncertainty spec describes as structure and prior (disturbance bounded if given)."""
    uset = build_uncertainty(spec, robot, base_dir)
    bounded = spec.disturbance is not None or spec.from_file is not None
    return structure_from_set(uset, bounded, description)


def load_structure(ref: str | None, robot: Robot) -> Structure:
    """Structure from ``box`` (default), an uncertainty file, a spec or an uncertainty section (YAML)."""
    if ref is None or ref == "box":
        return box_structure(robot)
    path = Path(ref)
    if not path.exists():  # a FIFO or device exists: load_yaml says "not a regular file"
        raise SpecError(f"structure file not found: {path} (or give 'box')", path="structure")
    data, marks = load_yaml(path)
    if not isinstance(data, dict):
        raise SpecError("a structure is an uncertainty file, a spec or an uncertainty section", file=str(path))
    if "parameters" in data:
        if data.get("robot") not in (None, robot.name):
            raise SpecError(f"uncertainty file is for robot {data.get('robot')!r}, not {robot.name!r}", file=str(path))
        uset = uncertainty_from_dict(data, robot, str(path))
        return structure_from_set(uset, True, f"set of {path.name}")
    nested = "robot" in data or "uncertainty" in data
    if data.get("robot") is not None:
        _check_same_robot(load_robot(data["robot"], path.resolve().parent), robot, path)
    section = (data.get("uncertainty") or {}) if nested else data
    if nested:
        marks = {key[1:]: line for key, line in marks.items() if key[:1] == ("uncertainty",)}
    try:
        spec = UncertaintySpec.model_validate(section)
    except ValidationError as err:
        raise validation_error_to_spec_error(err, marks, str(path), model=UncertaintySpec) from None
    return structure_from_spec(spec, robot, path.resolve().parent, f"uncertainty of {path.name}")


def _check_same_robot(theirs: Robot, ours: Robot, path: Path) -> None:
    """Refuse a structure written for another robot than the data's."""
    if theirs.name != ours.name or theirs.param_names != ours.param_names:
        raise SpecError(
            f"structure is a spec for robot {theirs.name!r} ({theirs.n} joints), but the data are "
            f"of robot {ours.name!r} ({ours.n} joints)",
            file=str(path),
        )
