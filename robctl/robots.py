"""Robots: URDF (via Pinocchio) plus a YAML sidecar, and the parameter layout.

A robot's dynamics are linear in one parameter vector ``theta`` (docs/architecture.md,
"The one idea that makes it exact and fast")::

    theta = [pi_1 ... pi_nb,  armature (n),  viscous (n),  coulomb (n)]

``pi_j`` are the 10 dynamic parameters of the body of joint ``j`` in
Pinocchio's order (``Inertia.toDynamicParameters``:
m, m·cx, m·cy, m·cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz, inertia about the joint
frame origin), then per joint the reflected rotor inertia (armature, kg·m²),
the viscous friction coefficient (N·m·s/rad) and the Coulomb friction level
(N·m). Coulomb friction is smoothed as ``fc · tanh(v / v_s)`` with the
sidecar's ``coulomb_velocity_scale`` ``v_s`` so that the plant is Lipschitz
and the regressor stays exact.

A robot is named by a reference (`robctl.robot_spec`): a bundled name, a
URDF path, ``example-robot-data:NAME`` (`robctl.robot_collection`) or a
mapping with locked joints; `load_robot` resolves it and `robctl.urdf`
builds the Pinocchio model (massless frames merged, continuous joints as
revolute, locked joints reduced away).

`Robot` is the constant description (like ``pinocchio.Model``); `Dynamics`
is one parameter vector bound to its own Pinocchio model copy and workspace;
`Regressor` evaluates the joint-torque regressor with friction and armature
columns into a preallocated buffer.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import yaml
from pydantic import Field, ValidationError

from .errors import SpecError
from .kernels.friction import InPlaceFriction
from .robot_collection import (
    COLLECTION_PAYLOAD_FRACTION,
    COLLECTION_SCALE,
    CollectionRobot,
    collection_entry,
    collection_version,
)
from .robot_spec import COLLECTION_PREFIX, RobotRef
from .schema import SpecModel
from .specio import validation_error_to_spec_error
from .units import JointUnits, joint_unit  # noqa: F401  (re-exported: the per-joint unit helpers)
from .urdf import (  # MAX_URDF_BYTES, UrdfReadout, check_inertials: re-exported from robctl.urdf
    MAX_URDF_BYTES,  # noqa: F401
    XACRO_SUFFIX,
    UrdfReadout,  # noqa: F401
    build_model,
    check_inertials,  # noqa: F401
    did_you_mean,
    link_of_joint,
)
from .yamlio import load_yaml

N_BODY_PARAMS = 10
BODY_PARAM_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
JOINT_PARAM_NAMES = ("armature", "viscous", "coulomb")
THETA_UNITS = (
    "per parameter (names in /plant param_names): kg (m), kg*m (mx, my, mz), kg*m^2 (inertias, "
    "armature), N*m*s/rad (viscous), N*m (coulomb)"
)
"""The ``units`` text of a logged parameter vector θ (mixed units, in `Robot.param_names` order)."""


class JointSidecar(SpecModel):
    """Per-joint data the URDF does not carry."""

    viscous: float = Field(0.0, ge=0, description="viscous friction, N·m·s/rad")
    coulomb: float = Field(0.0, ge=0, description="Coulomb friction level, N·m")
    armature: float = Field(0.0, ge=0, description="reflected rotor inertia, kg·m²")
    torque_limit: float | None = Field(None, gt=0, description="|tau| limit, N·m")
    torque_per_amp: float | None = Field(
        None,
        description="signed gain from logged motor current to joint torque (K_T × gear ratio), N·m/A; "
        "read by `robctl identify --effort current`",
    )


class RobotSidecar(SpecModel):
    """Contents of ``robots/<name>.yaml``: friction, armature, limits, gravity.

    ``uncertainty`` (the robot's default uncertainty set, same schema as a
    spec's ``uncertainty:``) and ``motors`` are kept raw here and validated
    by the modules that own them.
    """

    description: str = ""
    source: str = ""
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    coulomb_velocity_scale: float = Field(1e-2, gt=0, description="v_s of fc·tanh(v/v_s), rad/s")
    joints: dict[str, JointSidecar] = Field(default_factory=dict)
    uncertainty: dict[str, Any] | None = None
    motors: dict[str, Any] | None = None
    notes: str | list[str] | None = None


@dataclass(frozen=True)
class BodyInfo:
    """A moving body (Pinocchio joint) and the URDF links merged into it."""

    joint_id: int
    joint_name: str
    link_name: str


class Robot:
    """Constant description of a robot: Pinocchio model, sidecar, parameter layout.

    Parameters
    ----------
    urdf_path : Path
        URDF file.
    sidecar : RobotSidecar
        Friction, armature, limits and gravity.
    name : str
        Short name (``planar2``).
    lock : mapping of str to float, optional
        Joints held fixed (rad or m) and removed from the model
        (`build_model`); the robot's joints, ``n`` and parameter layout are
        the reduced model's.
    reference : str or dict, optional
        The robot reference this was loaded from (`load_robot`), kept as
        `reference` (default: the URDF path).
    """

    def __init__(
        self,
        urdf_path: Path,
        sidecar: RobotSidecar,
        name: str,
        lock: Mapping[str, float] | None = None,
        reference: str | dict | None = None,
    ) -> None:
        self.name = name
        self.urdf_path = Path(urdf_path)
        self.sidecar = sidecar
        self.model, self.readout = build_model(self.urdf_path, lock)
        """Pinocchio model and `UrdfReadout` (joint types, merged links, locked joints)."""
        self.locked = dict(lock or {})
        """Locked joints → position held, rad or m (removed from the model)."""
        self.reference = reference if reference is not None else str(self.urdf_path)
        """The reference it was loaded from: a string, or ``{urdf|name: ..., lock: {...}}``."""
        self.model.gravity.linear = np.asarray(sidecar.gravity, dtype=float)
        self.n = self.model.nv
        self.joint_names = [self.model.names[j] for j in range(1, self.model.njoints)]
        self.bodies = [
            BodyInfo(j, self.model.names[j], link_of_joint(self.model, j)) for j in range(1, self.model.njoints)
        ]
        unknown = set(sidecar.joints) - set(self.joint_names) - set(self.locked)
        if unknown:
            name0 = sorted(unknown)[0]
            raise SpecError(
                f"unknown joint {name0!r}{did_you_mean(name0, self.joint_names)}"
                f" (joints: {', '.join(self.joint_names)})",
                path=f"joints.{name0}",
                file=str(_sidecar_path(self.urdf_path)),
            )
        joint_data = [sidecar.joints.get(j, JointSidecar()) for j in self.joint_names]
        urdf_effort = _urdf_limits(self.model.effortLimit)
        self.torque_limit = np.array(
            [effort if jd.torque_limit is None else jd.torque_limit for jd, effort in zip(joint_data, urdf_effort)]
        )
        """|τ| limit per joint, N·m: the sidecar's, else the URDF's ``effort``, else inf."""
        sources = [
            "sidecar" if jd.torque_limit is not None else "URDF" if np.isfinite(effort) else "none"
            for jd, effort in zip(joint_data, urdf_effort)
        ]
        self.torque_limit_source = sources[0] if len(set(sources)) == 1 else ", ".join(sources)
        """Where `torque_limit` came from (``sidecar``, ``URDF``, ``none``, or one word per joint)."""
        self.velocity_limit = _urdf_limits(self.model.velocityLimit)
        """|q̇| limit per joint from the URDF's ``velocity``, rad/s or m/s (inf where not given); not enforced
        (`robctl.reference_limits` warns of a reference past it)."""
        self.joint_types = [self.readout.joint_types.get(j, "revolute") for j in self.joint_names]
        """URDF type of each joint (``revolute``, ``continuous``, ``prismatic``)."""
        self.joint_units = [JointUnits.of(t) for t in self.joint_types]
        """`JointUnits` of each joint: rad, rad/s, N·m... or, for a prismatic joint, m, m/s, N, N·s/m, kg."""
        lower, upper = (
            np.array(self.model.lowerPositionLimit, dtype=float),
            np.array(self.model.upperPositionLimit, dtype=float),
        )
        unset = ~(lower < upper) | (lower < -1e300) | (upper > 1e300)  # no <limit>, or a continuous joint
        lower[unset], upper[unset] = -np.inf, np.inf
        self.position_limit = (lower, upper)
        """URDF ``lower``/``upper`` per joint, rad or m (±inf for continuous joints and where not given)."""
        self.coulomb_velocity_scale = sidecar.coulomb_velocity_scale
        self.n_body_params = N_BODY_PARAMS * len(self.bodies)
        self.n_params = self.n_body_params + len(JOINT_PARAM_NAMES) * self.n
        self.param_names = self._param_names()
        self.theta_urdf = self._theta_from_model(joint_data)

    # -- parameter layout -------------------------------------------------
    def _param_names(self) -> list[str]:
        names = [f"{b.link_name}.{p}" for b in self.bodies for p in BODY_PARAM_NAMES]
        for kind in JOINT_PARAM_NAMES:
            names += [f"{j}.{kind}" for j in self.joint_names]
        return names

    def _theta_from_model(self, joint_data: list[JointSidecar]) -> np.ndarray:
        body = [self.model.inertias[b.joint_id].toDynamicParameters() for b in self.bodies]
        joint = [[getattr(jd, kind) for jd in joint_data] for kind in JOINT_PARAM_NAMES]
        return np.concatenate([*body, *map(np.asarray, joint)]).astype(float)

    def body_slice(self, link_or_joint: str) -> slice:
        """Slice of ``theta`` holding the 10 parameters of a body (by link or joint name)."""
        index = self.body_index(link_or_joint)
        return slice(N_BODY_PARAMS * index, N_BODY_PARAMS * (index + 1))

    def body_index(self, link_or_joint: str) -> int:
        """Index into `bodies` of the body a link (or joint) name belongs to."""
        for i, b in enumerate(self.bodies):
            if link_or_joint in (b.link_name, b.joint_name):
                return i
        frame_id = self._frame_id(link_or_joint)
        joint_id = self.model.frames[frame_id].parentJoint
        index = next((i for i, b in enumerate(self.bodies) if b.joint_id == joint_id), None)
        if index is None:
            raise KeyError(f"link {link_or_joint!r} is fixed to the base and has no body parameters")
        return index

    def link_placement(self, link: str) -> pin.SE3:
        """Placement of a URDF link's frame in the frame of its parent joint."""
        return self.model.frames[self._frame_id(link)].placement

    def _frame_id(self, link: str) -> int:
        if not self.model.existFrame(link) or link == "universe":
            names = [f.name for f in self.model.frames if f.type == pin.FrameType.BODY]
            raise KeyError(f"no link {link!r} in robot {self.name}{did_you_mean(link, names)}")
        return self.model.getFrameId(link)

    def joint_param_slice(self, kind: str) -> slice:
        """Slice of ``theta`` with one per-joint parameter kind (``viscous``...)."""
        k = JOINT_PARAM_NAMES.index(kind)
        start = self.n_body_params + k * self.n
        return slice(start, start + self.n)

    def param_index(self, name: str) -> int:
        """Index of a named parameter (``link2.m``, ``joint1.viscous``)."""
        try:
            return self.param_names.index(name)
        except ValueError:
            raise KeyError(f"no parameter {name!r}{did_you_mean(name, self.param_names)}") from None

    def dynamics(self, theta: np.ndarray) -> Dynamics:
        """A `Dynamics` bound to parameter vector ``theta``."""
        return Dynamics(self, theta)

    def regressor(self) -> Regressor:
        """A new `Regressor` workspace for this robot."""
        return Regressor(self)


class Dynamics:
    """Rigid-body dynamics for one parameter vector, with its own Pinocchio workspace.

    Implements ``M(q) a + C(q, v) v + g(q) + f(v) = tau`` with
    ``f(v) = viscous · v + coulomb · tanh(v / v_s)`` and the armature added
    to the diagonal of ``M`` (Pinocchio's ``model.armature``).

    Parameters
    ----------
    robot : Robot
    theta : ndarray, shape (p,)
        Parameter vector in the layout of `Robot`.
    """

    def __init__(self, robot: Robot, theta: np.ndarray) -> None:
        theta = np.array(theta, dtype=float)
        if theta.shape != (robot.n_params,):
            raise ValueError(f"theta has shape {theta.shape}, expected ({robot.n_params},)")
        self.robot = robot
        self.theta = theta
        self.theta.setflags(write=False)
        self.n = robot.n
        self.model = robot.model.copy()
        for i, body in enumerate(robot.bodies):
            pi = theta[N_BODY_PARAMS * i : N_BODY_PARAMS * (i + 1)]
            self.model.inertias[body.joint_id] = pin.Inertia.FromDynamicParameters(pi)
        self.model.armature = theta[robot.joint_param_slice("armature")].copy()
        self.viscous = theta[robot.joint_param_slice("viscous")].copy()
        self.coulomb = theta[robot.joint_param_slice("coulomb")].copy()
        self.v_s = robot.coulomb_velocity_scale
        self.has_friction = bool(np.any(self.viscous) or np.any(self.coulomb))
        self.data = self.model.createData()
        self._friction = InPlaceFriction(self)
        self._tau = np.zeros(self.n)

    def friction(self, v: np.ndarray) -> np.ndarray:
        """Joint friction torque f(v), N·m, for velocity v (n,) rad/s: a new array.

        Hot paths use `robctl.kernels.friction.InPlaceFriction` (the same
        operations, into a buffer) instead.
        """
        return self._friction(v).copy()

    def inverse_dynamics(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """tau (n,) N·m = M(q) a + C(q, v) v + g(q) + f(v)."""
        tau = pin.rnea(self.model, self.data, q, v, a)
        tau += self._friction(v)
        return tau

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Joint acceleration (n,) rad/s² under applied torque tau (n,) N·m (ABA)."""
        np.subtract(tau, self._friction(v), out=self._tau)
        return pin.aba(self.model, self.data, q, v, self._tau)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) (n, n) kg·m², armature included, symmetric."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def coriolis_matrix(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Coriolis/centrifugal matrix C(q, v) (n, n) with dM/dt - 2C skew (Pinocchio)."""
        return pin.computeCoriolisMatrix(self.model, self.data, q, v)

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """Gravity torque g(q) (n,) N·m."""
        return pin.computeGeneralizedGravity(self.model, self.data, q)

    def nonlinear_effects(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """C(q, v) v + g(q) + f(v), N·m."""
        tau = pin.nonLinearEffects(self.model, self.data, q, v)
        tau += self._friction(v)
        return tau

    def passivity_inverse_dynamics(self, q: np.ndarray, v: np.ndarray, v_a: np.ndarray, a_a: np.ndarray) -> np.ndarray:
        """M(q) a_a + C(q, v) v_a + g(q) + f(v), N·m: the form of seed 001 eq. (23).

        Equals `inverse_dynamics` when v_a = v and a_a is the acceleration.
        """
        M = self.mass_matrix(q)
        C = self.coriolis_matrix(q, v)
        return M @ a_a + C @ v_a + self.gravity(q) + self.friction(v)

    def energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic plus potential energy, J (armature's kinetic energy included)."""
        kinetic = 0.5 * v @ self.mass_matrix(q) @ v
        return float(kinetic + pin.computePotentialEnergy(self.model, self.data, q))


class RegressorWorkspace:
    """What a regressor of robctl's parameter vector fills: Y (n, p) and its own Pinocchio workspace.

    The model is a copy without armature (the armature has its own
    columns). ``_body`` is Y's body-parameter block, ``_armature``,
    ``_viscous``, ``_coulomb`` the diagonals of the joint-parameter blocks
    as writable strided views (no fancy indexing per call); subclasses
    (`Regressor`, `robctl.bounds.PassivityRegressor`) fill them.
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.model = robot.model.copy()
        self.model.armature = np.zeros(robot.n)
        self.data = self.model.createData()
        self.Y = np.zeros((robot.n, robot.n_params))
        n, nb = robot.n, robot.n_body_params
        flat, stride = self.Y.reshape(-1), robot.n_params + 1
        self._body = self.Y[:, :nb]
        self._armature = flat[nb::stride][:n]
        self._viscous = flat[nb + n :: stride][:n]
        self._coulomb = flat[nb + 2 * n :: stride][:n]


class Regressor(RegressorWorkspace):
    """Joint-torque regressor with armature and friction columns.

    ``Y(q, v, a) @ theta == Dynamics(robot, theta).inverse_dynamics(q, v, a)``
    for every ``theta``: Pinocchio's ``computeJointTorqueRegressor`` for the
    body parameters, then ``diag(a)``, ``diag(v)`` and ``diag(tanh(v/v_s))``.
    The returned array is a buffer reused by the next call.
    """

    def __call__(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Y (n, p) at joint position q (rad), velocity v (rad/s), acceleration a (rad/s²)."""
        self._body[:] = pin.computeJointTorqueRegressor(self.model, self.data, q, v, a)
        self._armature[:] = a
        self._viscous[:] = v
        np.divide(v, self.robot.coulomb_velocity_scale, out=self._coulomb)
        np.tanh(self._coulomb, out=self._coulomb)
        return self.Y


# -- loading ------------------------------------------------------------------


def _urdf_limits(values: np.ndarray) -> np.ndarray:
    """URDF ``effort``/``velocity`` limits (n,), inf where not given (0, as the bundled URDFs write it)."""
    values = np.array(values, dtype=float)
    values[~(values > 0) | (values > 1e300)] = np.inf  # also Pinocchio's "no limit" (max double)
    return values


def _sidecar_path(urdf_path: Path) -> Path:
    return urdf_path.with_suffix(".yaml")


def robot_search_dirs(spec_dir: Path | None) -> list[Path]:
    """Folders searched for ``<name>.urdf``: ``robots/`` next to the spec and its
    parents, then the robots shipped with robctl."""
    dirs: list[Path] = []
    if spec_dir is not None:
        for parent in [spec_dir.resolve(), *spec_dir.resolve().parents]:
            dirs.append(parent / "robots")
    dirs.append(bundled_robots_dir())
    return dirs


def bundled_robots_dir() -> Path:
    """The ``robots/`` folder shipped with robctl (top level of the source tree)."""
    here = Path(__file__).resolve().parent
    for candidate in (here / "robots", here.parent / "robots"):
        if candidate.is_dir():
            return candidate
    return here.parent / "robots"


def available_robots() -> dict[str, str]:
    """Names and one-line descriptions of the bundled robots."""
    out = {}
    for urdf in sorted(bundled_robots_dir().glob("*.urdf")):
        desc = ""
        side = _sidecar_path(urdf)
        if side.exists():
            desc = (yaml.safe_load(side.read_text()) or {}).get("description", "")
        out[urdf.stem] = str(desc).strip().splitlines()[0] if desc else ""
    return out


def collection_sidecar(name: str, entry: CollectionRobot, model: pin.Model) -> RobotSidecar:
    """The defaults of a collection robot, which ships without a robctl sidecar.

    No friction or armature; torque limits from the URDF's ``<limit effort>``
    (none where it is 0 or absent); g = 9.81 m/s² along −z; default
    uncertainty: ± `COLLECTION_SCALE` on every body parameter and a payload of
    0 to `COLLECTION_PAYLOAD_FRACTION` × the moving mass at the origin of the
    last body's link frame.
    """
    last = link_of_joint(model, model.njoints - 1)
    moving_mass = float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
    payload = round(COLLECTION_PAYLOAD_FRACTION * moving_mass, 3)
    return RobotSidecar(
        description=entry.description,
        source=f"example-robot-data {collection_version() or '?'}: {entry.urdf}",
        uncertainty={"scale": COLLECTION_SCALE, "payload": {"link": last, "mass": [0.0, payload]}},
        notes=[
            "No robctl sidecar ships with example-robot-data: no friction or armature, torque limits from the "
            "URDF's effort limits, default uncertainty ±10 % on every body parameter plus a payload of 0 to "
            "10 % of the moving mass at the last link."
        ],
    )


# -- references ------------------------------------------------------------------


def resolve_robot_path(ref: str, spec_dir: Path | None) -> Path:
    """URDF path for a robot reference: a bundled name, ``example-robot-data:NAME`` or a path (relative to the spec)."""
    if ref.startswith(COLLECTION_PREFIX):
        return collection_entry(ref)[2]
    if ref.endswith((".urdf", XACRO_SUFFIX)) or "/" in ref:
        return _urdf_file(ref, spec_dir, "robot")
    for folder in robot_search_dirs(spec_dir):
        if (folder / f"{ref}.urdf").is_file():
            return folder / f"{ref}.urdf"
    names = list(available_robots())
    raise SpecError(
        f"unknown robot {ref!r}{did_you_mean(ref, names)}; "
        f"available: {', '.join(names)}, {COLLECTION_PREFIX}NAME (robctl list robots), "
        "or give a .urdf path",
        path="robot",
    )


def _urdf_file(ref: str, spec_dir: Path | None, key: str) -> Path:
    path = Path(ref).expanduser()
    if not path.is_absolute() and spec_dir is not None:
        path = spec_dir / path
    if not path.is_file():
        found = "not a regular file" if path.exists() else "URDF file not found"
        raise SpecError(f"{found}: {path}", path=key)
    return path


def load_sidecar(urdf_path: Path) -> RobotSidecar:
    """The sidecar next to a URDF (empty defaults when absent)."""
    path = _sidecar_path(urdf_path)
    if not path.exists():
        return RobotSidecar()
    data, marks = load_yaml(path)
    try:
        return RobotSidecar.model_validate(data or {})
    except ValidationError as err:
        raise validation_error_to_spec_error(err, marks, str(path), model=RobotSidecar) from None


def parse_robot_ref(ref: Any) -> str | RobotRef:
    """A robot reference as `load_robot` takes it: a string, a `RobotRef`, or its mapping.

    A string that starts with ``{`` is read as a YAML flow mapping
    (``--robot "{name: example-robot-data:panda, lock: {}}"``).
    """
    if isinstance(ref, RobotRef):
        return ref
    if isinstance(ref, str) and ref.lstrip().startswith("{"):
        try:
            ref = yaml.safe_load(ref)
        except yaml.YAMLError as err:
            raise SpecError(f"robot reference {ref!r} is not a YAML mapping: {err}", path="robot") from None
    if isinstance(ref, dict):
        try:
            return RobotRef.model_validate(ref)
        except ValidationError as err:
            raise validation_error_to_spec_error(err, {}, "<robot>", ("robot",), model=RobotRef) from None
    if not isinstance(ref, str) or not ref:
        raise SpecError(f"a robot reference is a name, a URDF path or a mapping (got {ref!r})", path="robot")
    return ref


def load_robot(ref: str | RobotRef | dict, spec_dir: Path | None = None) -> Robot:
    """Load a robot from a reference (relative paths from ``spec_dir``).

    Parameters
    ----------
    ref : str, RobotRef or dict
        A bundled name, a URDF (or ``.urdf.xacro``) path, ``example-robot-data:NAME``,
        or ``{urdf: PATH | name: NAME, lock: {joint: value}}`` (`robctl.robot_spec`).
    spec_dir : Path, optional
        Folder relative paths and ``robots/`` searches start from.

    Raises
    ------
    SpecError
        Naming the key (``robot``, ``robot.lock.JOINT``, ...).
    """
    ref = parse_robot_ref(ref)
    source, lock = (ref, None) if isinstance(ref, str) else (ref.source, ref.lock)
    if isinstance(ref, RobotRef) and ref.urdf is not None:
        path = _urdf_file(ref.urdf, spec_dir, "robot.urdf")
    else:
        try:
            path = resolve_robot_path(source, spec_dir)
        except SpecError as err:
            raise SpecError(err.message, path="robot" if isinstance(ref, str) else "robot.name") from None
    reference = ref if isinstance(ref, str) else ref.model_dump(exclude_none=True)
    if source.startswith(COLLECTION_PREFIX):
        name, entry, _ = collection_entry(source)
        lock = dict(entry.lock) if lock is None else lock
        robot = Robot(path, RobotSidecar(), name=name, lock=lock, reference=reference)
        sidecar = collection_sidecar(name, entry, robot.model)
        return Robot(path, sidecar, name=name, lock=lock, reference=reference)
    stem = path.name.removesuffix(XACRO_SUFFIX)
    return Robot(path, load_sidecar(path), name=Path(stem).stem, lock=lock, reference=reference)


def run_robot_reference(attrs: Mapping[str, Any]) -> str | dict:
    """The robot reference a run file's root attributes give (the first `load_run_robot` tries).

    A run stores the robot's name (``robot``) and the resolved spec
    (``spec_yaml``): a spec whose ``robot:`` is a mapping (locked joints) or
    an ``example-robot-data:`` name gives that, any other the name (a
    bundled robot, or a URDF found in a ``robots/`` folder), as before.
    """
    name = str(attrs.get("robot", ""))
    try:
        spec_robot = (yaml.safe_load(str(attrs.get("spec_yaml", ""))) or {}).get("robot")
    except (yaml.YAMLError, AttributeError):
        return name
    if isinstance(spec_robot, dict) or (isinstance(spec_robot, str) and spec_robot.startswith(COLLECTION_PREFIX)):
        return spec_robot
    return name


def load_run_robot(attrs: Mapping[str, Any], run_dir: Path) -> Robot:
    """Rebuild the robot of a run file from its root attributes (``robot``, ``spec_yaml``).

    Tries `run_robot_reference` relative to the run file's folder; a
    mapping whose ``urdf:`` is not found there (a path relative to the
    spec, which the run does not store) is tried next as the robot's name
    with the same ``lock`` (``robots/NAME.urdf`` next to the run file or
    in a parent folder, or a bundled robot).

    Raises
    ------
    SpecError
        The first candidate's error when none loads.
    """
    ref = run_robot_reference(attrs)
    try:
        return load_robot(ref, run_dir)
    except SpecError:
        if not (isinstance(ref, dict) and "urdf" in ref and attrs.get("robot")):
            raise
        fallback = {"name": str(attrs["robot"]), **({"lock": ref["lock"]} if "lock" in ref else {})}
        try:
            return load_robot(fallback, run_dir)
        except SpecError:
            pass
        raise
