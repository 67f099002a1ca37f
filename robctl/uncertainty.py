"""Uncertainty sets: a parameter zonotope and a disturbance box.

One representation serves every controller, bound and fit (docs/architecture.md, "The
one idea")::

    theta = theta_c + G · delta,   delta ∈ [-1, 1]^k
    d     ∈ d_c ± d_r                          (per joint, N·m)

built from any combination of a payload (one exact generator), interval
bounds on physical link parameters (enclosed soundly by interval arithmetic,
since mass · centre of mass and the parallel-axis terms are nonlinear), a
relative scale on every body parameter, friction intervals, a disturbance
bound, or a set stored in a file (``from:``, as written by ``robctl
identify``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import pinocchio as pin
from pydantic import ConfigDict, Field, ValidationError

from .broadcast import Interval, PerJointInterval, per_joint, per_joint_intervals
from .errors import SpecError
from .motors import MotorBox, MotorIntervals, build_motor_box, robot_motors
from .robots import N_BODY_PARAMS, Robot
from .schema import SpecModel
from .yamlio import load_yaml

PAYLOAD_GENERATOR = "payload.mass"


# -- the set ------------------------------------------------------------------


@dataclass(frozen=True)
class ParameterZonotope:
    """``theta = center + generators @ delta``, ``delta ∈ [-1, 1]^k``.

    Attributes
    ----------
    center : ndarray, shape (p,)
    generators : ndarray, shape (p, k)
    names : tuple of str, length k
        What each generator is (``payload.mass``, ``link2.m``...).
    payload_mid_kg : float, optional
        Mid-interval payload mass, kg, when a ``payload.mass`` generator exists.
    """

    center: np.ndarray
    generators: np.ndarray
    names: tuple[str, ...] = ()
    payload_mid_kg: float | None = None

    @property
    def k(self) -> int:
        """Number of generators."""
        return self.generators.shape[1]

    @property
    def radius(self) -> np.ndarray:
        """Half-widths (p,) of the interval hull."""
        return np.abs(self.generators).sum(axis=1)

    def point(self, delta: np.ndarray) -> np.ndarray:
        """The parameter vector at coefficients delta (k,)."""
        return self.center + self.generators @ np.asarray(delta, dtype=float)

    def inflate(self, beta: float) -> ParameterZonotope:
        """The set enlarged about its centre by factor beta (seed 001, §IV-D)."""
        return ParameterZonotope(self.center, beta * self.generators, self.names, self.payload_mid_kg)

    def vertices(self) -> np.ndarray:
        """All 2^k candidate vertices (2^k, p); for small k only."""
        if self.k > 16:
            raise ValueError(f"{self.k} generators: too many to enumerate vertices")
        signs = np.array(np.meshgrid(*[[-1.0, 1.0]] * self.k, indexing="ij")).reshape(self.k, -1)
        return (self.center[:, None] + self.generators @ signs).T

    def coefficients(self, theta: np.ndarray) -> np.ndarray | None:
        """Some delta with ``point(delta) == theta`` and ``|delta| <= 1``, or None.

        Solved as a feasibility LP with HiGHS (through scipy).
        """
        from scipy.optimize import linprog

        theta = np.asarray(theta, dtype=float)
        if self.k == 0:
            return np.zeros(0) if np.allclose(theta, self.center, rtol=1e-9, atol=1e-12) else None
        scale = np.maximum(np.abs(self.center), 1e-9)
        result = linprog(
            np.zeros(self.k),
            A_eq=self.generators / scale[:, None],
            b_eq=(theta - self.center) / scale,
            bounds=[(-1, 1)] * self.k,
            method="highs",
        )
        return result.x if result.status == 0 else None

    def contains(self, theta: np.ndarray, tol: float = 1e-9) -> bool:
        """Whether theta lies in the set (up to a relative tolerance)."""
        inflated = ParameterZonotope(self.center, self.generators * (1 + tol), self.names)
        return inflated.coefficients(theta) is not None


@dataclass(frozen=True)
class DisturbanceBox:
    """Per-joint disturbance interval ``d ∈ center ± radius`` (n,), N·m."""

    center: np.ndarray
    radius: np.ndarray


@dataclass(frozen=True)
class UncertaintySet:
    """Parameter zonotope plus disturbance box, the set a controller is told.

    ``motors`` is the interval box on the motor parameters of a
    motor-driven robot (`robctl.motors.MotorBox`, its own layout ``phi``;
    None for a torque-driven robot): the set is the product zonotope × box.
    """

    parameters: ParameterZonotope
    disturbance: DisturbanceBox
    provenance: dict[str, Any] = field(default_factory=dict)
    motors: MotorBox | None = None

    @property
    def generator_names(self) -> tuple[str, ...]:
        """Names of every generator coefficient of the set, in ``plant: {delta: [...]}`` order.

        The parameter zonotope's generators first, then the motor box's
        (one per uncertain motor parameter); a campaign draws plants in this
        whole coefficient space.
        """
        return tuple(self.parameters.names) + (self.motors.names if self.motors is not None else ())

    def inflate(self, beta: float) -> UncertaintySet:
        """Enlarge parameters, motor box and disturbance about their centres by beta."""
        box = DisturbanceBox(self.disturbance.center, beta * self.disturbance.radius)
        motors = None if self.motors is None else self.motors.inflate(beta)
        return UncertaintySet(self.parameters.inflate(beta), box, self.provenance, motors)


# -- spec models ---------------------------------------------------------------


def _check_interval(value: Interval, what: str) -> Interval:
    lo, hi = value
    if lo > hi:
        raise ValueError(f"{what}: lower bound {lo} above upper bound {hi}")
    return value


class PayloadSpec(SpecModel):
    """A point-mass payload of unknown mass in [lo, hi] kg fixed in a link."""

    link: str = Field(description="URDF link carrying the payload")
    mass: Interval = Field(description="payload mass interval [lo, hi], kg")
    com: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="position in the link frame, m")

    def model_post_init(self, _: Any) -> None:
        _check_interval(self.mass, "mass")
        if self.mass[0] < 0:
            raise ValueError("payload mass must be non-negative")


class InertiaIntervals(SpecModel):
    """Intervals on the rotational inertia about the centre of mass (link frame), kg·m²."""

    ixx: Interval | None = None
    iyy: Interval | None = None
    izz: Interval | None = None
    ixy: Interval | None = None
    ixz: Interval | None = None
    iyz: Interval | None = None


class LinkIntervals(SpecModel):
    """Intervals on a link's physical parameters; missing ones stay at the URDF value."""

    mass: Interval | None = None
    com: tuple[Interval, Interval, Interval] | None = None
    inertia: InertiaIntervals | None = None


PerJointFloat = float | list[float]


class FrictionIntervals(SpecModel):
    """Friction coefficient intervals, one for all joints or one per joint."""

    viscous: PerJointInterval | None = Field(None, description="N·m·s/rad")
    coulomb: PerJointInterval | None = Field(None, description="N·m")
    armature: PerJointInterval | None = Field(None, description="kg·m²")


class DisturbanceBound(SpecModel):
    """Disturbance box: ``|d_i - center_i| <= bound_i``, N·m."""

    bound: PerJointFloat
    center: PerJointFloat = 0.0


class UncertaintySpec(SpecModel):
    """The ``uncertainty:`` section of a spec (see module docstring)."""

    from_file: Path | None = Field(None, alias="from", description="uncertainty YAML from `robctl identify`")
    scale: float | None = Field(None, ge=0, description="± fraction on every body parameter")
    links: dict[str, LinkIntervals] = Field(default_factory=dict)
    friction: FrictionIntervals | None = None
    payload: PayloadSpec | None = None
    disturbance: DisturbanceBound | None = None
    motors: MotorIntervals | None = Field(None, description="motor parameter intervals (motor-driven robots)")

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False, populate_by_name=True)


# -- building ------------------------------------------------------------------


@dataclass
class _Builder:
    """Accumulates centre and generator columns while a set is built."""

    center: np.ndarray
    columns: list[np.ndarray] = field(default_factory=list)
    names: list[str] = field(default_factory=list)
    payload_mid_kg: float | None = None

    def add(self, column: np.ndarray, name: str) -> None:
        if np.any(column != 0):
            self.columns.append(column)
            self.names.append(name)

    def set_box(self, index: np.ndarray, lo: np.ndarray, hi: np.ndarray, names: list[str]) -> None:
        """Replace coordinates ``index`` by the box [lo, hi] (previous generators cleared there)."""
        for column in self.columns:
            column[index] = 0.0
        self.center[index] = 0.5 * (lo + hi)
        for i, r, name in zip(index, 0.5 * (hi - lo), names):
            column = np.zeros_like(self.center)
            column[i] = r
            self.add(column, name)

    def zonotope(self) -> ParameterZonotope:
        keep = [i for i, c in enumerate(self.columns) if np.any(c != 0)]
        G = np.column_stack([self.columns[i] for i in keep]) if keep else np.zeros((self.center.size, 0))
        names = tuple(self.names[i] for i in keep)
        payload = self.payload_mid_kg if PAYLOAD_GENERATOR in names else None
        return ParameterZonotope(self.center.copy(), G, names, payload)


def build_uncertainty(spec: UncertaintySpec | None, robot: Robot, base_dir: Path | None = None) -> UncertaintySet:
    """The uncertainty set a spec describes, for ``robot``.

    Order of composition: the base set (``from:`` file, else the robot's
    nominal URDF parameters with no generators), then ``scale``, then
    ``links`` and ``friction`` (each replaces the coordinates it names), then
    the payload generator (added). Without a spec, the robot sidecar's
    default set is used, else a point set.
    """
    if spec is None:
        spec = _sidecar_default(robot)
    if spec.from_file is not None:
        base = _load_from_file(_resolve(spec.from_file, base_dir), robot)
        builder = _Builder(
            base.parameters.center.copy(),
            [c.copy() for c in base.parameters.generators.T],
            list(base.parameters.names),
            base.parameters.payload_mid_kg,
        )
        disturbance, provenance = base.disturbance, base.provenance
    else:
        builder = _Builder(robot.theta_urdf.copy())
        disturbance = DisturbanceBox(np.zeros(robot.n), np.zeros(robot.n))
        provenance = {}
    if spec.scale:
        _add_scale(builder, robot, spec.scale)
    for link, intervals in spec.links.items():
        _set_link_box(builder, robot, link, intervals)
    if spec.friction is not None:
        _set_friction_box(builder, robot, spec.friction)
    if spec.payload is not None:
        _add_payload(builder, robot, spec.payload)
    if spec.disturbance is not None:
        disturbance = DisturbanceBox(
            per_joint(spec.disturbance.center, robot.n, "uncertainty.disturbance.center"),
            np.abs(per_joint(spec.disturbance.bound, robot.n, "uncertainty.disturbance.bound")),
        )
    return UncertaintySet(builder.zonotope(), disturbance, provenance, _motor_box(spec, robot))


def _motor_box(spec: UncertaintySpec, robot: Robot) -> MotorBox | None:
    """The motor box of a motor-driven robot (a point box at the sidecar values by default)."""
    motors = robot_motors(robot)
    if motors is None:
        if spec.motors is not None:
            raise SpecError(f"robot {robot.name} declares no motors (sidecar `motors:`)", path="uncertainty.motors")
        return None
    return build_motor_box(spec.motors, motors, robot.joint_names)


def _sidecar_default(robot: Robot) -> UncertaintySpec:
    raw = robot.sidecar.uncertainty or {}
    try:
        return UncertaintySpec.model_validate(raw)
    except ValidationError as err:
        raise SpecError(
            f"default uncertainty of robot {robot.name} is invalid: {err.errors()[0]['msg']}", path="uncertainty"
        ) from None


FROM_KEY = "uncertainty.from"
"""The spec key of a stored set (``uncertainty: {from: FILE}``), named by every error reading it."""


def _load_from_file(path: Path, robot: Robot) -> UncertaintySet:
    """`load_uncertainty_file` for ``uncertainty.from``: errors name the key (the spec adds its line).

    The file's own problem (``set.yaml:3: ...``) stays in the message, after
    the key: ``spec.yaml:7: uncertainty.from: set.yaml:3: not a robctl
    uncertainty file (...)``.
    """
    if not path.exists():
        raise SpecError(
            f"{path}: file not found (the set to start from: an uncertainty YAML of robctl identify)", path=FROM_KEY
        )
    try:
        return load_uncertainty_file(path, robot)
    except SpecError as err:
        if err.path == FROM_KEY:
            raise
        lines = [line if line.startswith(str(path)) else f"{path}: {line}" for line in err.errors]
        raise SpecError("; ".join(lines), path=FROM_KEY) from None


def _resolve(path: Path, base_dir: Path | None) -> Path:
    path = Path(path).expanduser()
    return path if path.is_absolute() or base_dir is None else base_dir / path


def _add_scale(builder: _Builder, robot: Robot, scale: float) -> None:
    for i in range(robot.n_body_params):
        column = np.zeros(robot.n_params)
        column[i] = scale * abs(builder.center[i])
        builder.add(column, f"scale:{robot.param_names[i]}")


def _add_payload(builder: _Builder, robot: Robot, payload: PayloadSpec) -> None:
    try:
        index = robot.body_index(payload.link)
        placement = robot.link_placement(payload.link)
    except KeyError as err:
        raise SpecError(err.args[0], path="uncertainty.payload.link") from None
    lo, hi = payload.mass
    pi_unit = point_mass_parameters(1.0, placement.act(np.asarray(payload.com, dtype=float)))
    sl = slice(N_BODY_PARAMS * index, N_BODY_PARAMS * (index + 1))
    builder.center[sl] += 0.5 * (lo + hi) * pi_unit
    column = np.zeros(robot.n_params)
    column[sl] = 0.5 * (hi - lo) * pi_unit
    builder.add(column, PAYLOAD_GENERATOR)
    builder.payload_mid_kg = 0.5 * (lo + hi)


def point_mass_parameters(mass: float, position: np.ndarray) -> np.ndarray:
    """The 10 dynamic parameters (Pinocchio order) of a point mass (kg) at position (3,) m."""
    return pin.Inertia(mass, np.asarray(position, dtype=float), np.zeros((3, 3))).toDynamicParameters()


def _set_link_box(builder: _Builder, robot: Robot, link: str, intervals: LinkIntervals) -> None:
    try:
        sl = robot.body_slice(link)
        placement = robot.link_placement(link)
    except KeyError as err:
        raise SpecError(err.args[0], path=f"uncertainty.links.{link}") from None
    current = pin.Inertia.FromDynamicParameters(builder.center[sl])
    lo, hi = enclose_body_parameters(intervals, current, placement)
    index = np.arange(sl.start, sl.stop)
    builder.set_box(index, lo, hi, [robot.param_names[i] for i in index])


def enclose_body_parameters(
    intervals: LinkIntervals, current: pin.Inertia, placement: pin.SE3
) -> tuple[np.ndarray, np.ndarray]:
    """Sound interval enclosure (lo, hi), each (10,), of the dynamic parameters.

    Physical intervals (mass, centre of mass and inertia about it, in the link
    frame) map to ``[m, m c, I_c + m (|c|² 1 - c cᵀ)]`` in the body (joint)
    frame, with ``c = R c_link + p`` and ``I_c = R I_link Rᵀ``. The products
    are enclosed with interval arithmetic, the linear maps exactly; parameters
    without an interval keep the body's current values (expressed in the link
    frame first).
    """
    R, p = placement.rotation, placement.translation
    mass = _iv(intervals.mass) if intervals.mass else _point(current.mass)
    com_link_now = R.T @ (current.lever - p)
    if intervals.com is not None:
        com_link = [_iv(c) for c in intervals.com]
    else:
        com_link = [_point(c) for c in com_link_now]
    inertia_link_now = R.T @ current.inertia @ R
    I_lo, I_hi = _inertia_box(intervals.inertia, inertia_link_now)
    # c = R c_link + p : linear, exact interval image.
    c_mid = R @ np.array([(a + b) / 2 for a, b in com_link]) + p
    c_rad = np.abs(R) @ np.array([(b - a) / 2 for a, b in com_link])
    c = [(m - r, m + r) for m, r in zip(c_mid, c_rad)]
    # I_c (body frame) = R I_link Rᵀ : linear in the entries.
    I_mid, I_rad = (I_lo + I_hi) / 2, (I_hi - I_lo) / 2
    Ic_mid = R @ I_mid @ R.T
    Ic_rad = np.abs(R) @ I_rad @ np.abs(R).T
    h = [_imul(mass, ci) for ci in c]
    sq = [_isq(ci) for ci in c]
    xx = _iadd(_ipoint(Ic_mid[0, 0], Ic_rad[0, 0]), _imul(mass, _iadd(sq[1], sq[2])))
    yy = _iadd(_ipoint(Ic_mid[1, 1], Ic_rad[1, 1]), _imul(mass, _iadd(sq[0], sq[2])))
    zz = _iadd(_ipoint(Ic_mid[2, 2], Ic_rad[2, 2]), _imul(mass, _iadd(sq[0], sq[1])))
    xy = _iadd(_ipoint(Ic_mid[0, 1], Ic_rad[0, 1]), _ineg(_imul(mass, _imul(c[0], c[1]))))
    xz = _iadd(_ipoint(Ic_mid[0, 2], Ic_rad[0, 2]), _ineg(_imul(mass, _imul(c[0], c[2]))))
    yz = _iadd(_ipoint(Ic_mid[1, 2], Ic_rad[1, 2]), _ineg(_imul(mass, _imul(c[1], c[2]))))
    boxes = [mass, *h, xx, xy, yy, xz, yz, zz]
    return np.array([b[0] for b in boxes]), np.array([b[1] for b in boxes])


def _inertia_box(spec: InertiaIntervals | None, now: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lo, hi = now.copy(), now.copy()
    if spec is None:
        return lo, hi
    index = {"ixx": (0, 0), "iyy": (1, 1), "izz": (2, 2), "ixy": (0, 1), "ixz": (0, 2), "iyz": (1, 2)}
    for key, (i, j) in index.items():
        value = getattr(spec, key)
        if value is not None:
            a, b = _iv(value)
            lo[i, j] = lo[j, i] = a
            hi[i, j] = hi[j, i] = b
    return lo, hi


def _iv(value: Interval) -> Interval:
    return _check_interval((float(value[0]), float(value[1])), "interval")


def _point(x: float) -> Interval:
    return (float(x), float(x))


def _ipoint(mid: float, rad: float) -> Interval:
    return (mid - rad, mid + rad)


def _iadd(a: Interval, b: Interval) -> Interval:
    return (a[0] + b[0], a[1] + b[1])


def _ineg(a: Interval) -> Interval:
    return (-a[1], -a[0])


def _imul(a: Interval, b: Interval) -> Interval:
    products = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    return (min(products), max(products))


def _isq(a: Interval) -> Interval:
    lo, hi = sorted((a[0] ** 2, a[1] ** 2))
    return (0.0, hi) if a[0] <= 0 <= a[1] else (lo, hi)


def _set_friction_box(builder: _Builder, robot: Robot, friction: FrictionIntervals) -> None:
    for kind in ("viscous", "coulomb", "armature"):
        value = getattr(friction, kind)
        if value is None:
            continue
        intervals = per_joint_intervals(value, robot.n, f"uncertainty.friction.{kind}")
        if np.any(intervals[:, 0] < 0):
            raise SpecError("friction and armature must be non-negative", path=f"uncertainty.friction.{kind}")
        sl = robot.joint_param_slice(kind)
        index = np.arange(sl.start, sl.stop)
        builder.set_box(index, intervals[:, 0], intervals[:, 1], [robot.param_names[i] for i in index])


# -- choosing a point of the set: nominal model and true plant -------------------

Named = Literal["center", "lower", "upper", "random", "urdf"]


class DeltaChoice(SpecModel):
    """Explicit generator coefficients, each in [-1, 1] (``vertex`` requires ±1)."""

    delta: list[float] | None = None
    vertex: list[Literal[-1, 1]] | None = None
    payload: float | None = Field(None, ge=0, description="payload mass, kg (others at centre)")
    theta: dict[str, float] | None = Field(None, description="parameter values by name; others at centre")
    fraction: float | None = Field(None, gt=0, description="this fraction of the plant's parameters")


ParameterChoice = Annotated[Named | float | DeltaChoice, Field(union_mode="left_to_right")]


def choose_parameters(
    choice: Named | float | DeltaChoice,
    uset: UncertaintySet,
    robot: Robot,
    rng: np.random.Generator,
    plant_theta: np.ndarray | None,
    path: str,
) -> np.ndarray:
    """A parameter vector (p,) picked from (or relative to) the set.

    ``center`` / ``lower`` / ``upper`` are delta = 0 / -1 / +1; ``random`` is
    uniform in delta (seeded); ``urdf`` the robot's own parameters; a float
    (or ``fraction``) scales the plant's parameters (seed 003's nominal =
    80 % of actual); ``vertex`` / ``delta`` set the coefficients;
    ``payload`` picks the payload generator's coefficient for that mass;
    ``theta`` overrides named parameters of the centre. With a motor box
    (``uset.motors``) the coefficients of ``vertex`` / ``delta`` continue
    with those of the motor generators and ``theta`` may name motor
    parameters; both are picked by `robctl.motors.choose_motor_parameters`.
    """
    Z = uset.parameters
    motor_names = uset.motors.param_names if uset.motors is not None else ()
    if isinstance(choice, str):
        if choice == "urdf":
            return robot.theta_urdf.copy()
        if choice == "random":
            return Z.point(rng.uniform(-1.0, 1.0, Z.k))
        return Z.point(np.full(Z.k, {"center": 0.0, "lower": -1.0, "upper": 1.0}[choice]))
    if isinstance(choice, (int, float)):
        choice = DeltaChoice(fraction=float(choice))
    given = [k for k in ("delta", "vertex", "payload", "theta", "fraction") if getattr(choice, k) is not None]
    if len(given) != 1:
        raise SpecError(
            f"give exactly one of delta, vertex, payload, theta, fraction (got {given or 'none'})", path=path
        )
    if choice.fraction is not None:
        if plant_theta is None:
            raise SpecError("a fraction is relative to the plant: use it for `nominal`, not `plant`", path=path)
        return choice.fraction * plant_theta
    if choice.theta is not None:
        theta = Z.center.copy()
        for name, value in choice.theta.items():
            if name in motor_names:
                continue
            try:
                theta[robot.param_index(name)] = value
            except KeyError as err:
                raise SpecError(err.args[0], path=f"{path}.theta.{name}") from None
        return theta
    if choice.payload is not None:
        return Z.point(_payload_delta(Z, choice.payload, path))
    delta = np.asarray(choice.delta if choice.delta is not None else choice.vertex, dtype=float)
    names = uset.generator_names
    if delta.shape != (len(names),):
        raise SpecError(
            f"expected {len(names)} coefficients (one per generator: {', '.join(names) or 'none'}), got {delta.size}",
            path=path,
        )
    return Z.point(delta[: Z.k])


def _payload_delta(Z: ParameterZonotope, mass: float, path: str) -> np.ndarray:
    """Coefficients with the payload generator at ``mass`` kg and all others at 0."""
    if PAYLOAD_GENERATOR not in Z.names or Z.payload_mid_kg is None:
        raise SpecError("the uncertainty set has no payload", path=f"{path}.payload")
    j = Z.names.index(PAYLOAD_GENERATOR)
    half = Z.generators[np.flatnonzero(Z.generators[:, j])[0], j]  # its mass entry, kg
    delta = np.zeros(Z.k)
    delta[j] = (mass - Z.payload_mid_kg) / half
    return delta


# -- files ---------------------------------------------------------------------


def uncertainty_to_dict(uset: UncertaintySet, robot: Robot) -> dict[str, Any]:
    """Serialisable form (for ``robctl identify --out`` and ``uncertainty: {from: ...}``)."""
    names = robot.param_names
    return {
        "robot": robot.name,
        "parameters": {
            "center": {nm: float(v) for nm, v in zip(names, uset.parameters.center)},
            "generators": [
                {"name": gname, "column": {names[i]: float(v) for i, v in enumerate(col) if v != 0}}
                for gname, col in zip(uset.parameters.names, uset.parameters.generators.T)
            ],
        },
        "payload_mid_kg": uset.parameters.payload_mid_kg,
        "disturbance": {
            "center": [float(x) for x in uset.disturbance.center],
            "radius": [float(x) for x in uset.disturbance.radius],
        },
        "provenance": uset.provenance,
    }


def uncertainty_from_dict(data: dict[str, Any], robot: Robot, source: str = "") -> UncertaintySet:
    """Inverse of `uncertainty_to_dict`; unknown parameter names are errors."""
    try:
        params = data["parameters"]
        center = robot.theta_urdf.copy()
        for name, value in params.get("center", {}).items():
            center[robot.param_index(name)] = float(value)
        columns, gnames = [], []
        for g in params.get("generators", []):
            column = np.zeros(robot.n_params)
            for name, value in g["column"].items():
                column[robot.param_index(name)] = float(value)
            columns.append(column)
            gnames.append(str(g.get("name", f"g{len(gnames)}")))
        dist = data.get("disturbance", {})
        box = DisturbanceBox(
            per_joint(dist.get("center", 0.0), robot.n, "disturbance.center"),
            np.abs(per_joint(dist.get("radius", 0.0), robot.n, "disturbance.radius")),
        )
    except (KeyError, TypeError, ValueError) as err:
        raise SpecError(f"not a robctl uncertainty file ({err})", file=source or None) from None
    G = np.column_stack(columns) if columns else np.zeros((robot.n_params, 0))
    payload = data.get("payload_mid_kg")
    zonotope = ParameterZonotope(center, G, tuple(gnames), None if payload is None else float(payload))
    return UncertaintySet(zonotope, box, dict(data.get("provenance") or {}))


def load_uncertainty_file(path: Path, robot: Robot) -> UncertaintySet:
    """Read an uncertainty YAML written by `uncertainty_to_dict`."""
    data, _ = load_yaml(path)
    if not isinstance(data, dict):
        raise SpecError("not a robctl uncertainty file", file=str(path))
    if data.get("robot") not in (None, robot.name):
        raise SpecError(f"uncertainty file is for robot {data.get('robot')!r}, not {robot.name!r}", file=str(path))
    return uncertainty_from_dict(data, robot, str(path))
