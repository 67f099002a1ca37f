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

`Robot` is the constant description (like ``pinocchio.Model``); `Dynamics`
is one parameter vector bound to its own Pinocchio model copy and workspace;
`Regressor` evaluates the joint-torque regressor with friction and armature
columns into a preallocated buffer.
"""

from __future__ import annotations

import difflib
import importlib.metadata
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin
import yaml
from pydantic import Field, ValidationError

from .errors import SpecError
from .kernels.friction import InPlaceFriction
from .paths import check_input_file
from .robot_spec import COLLECTION_PREFIX, RobotRef
from .schema import SpecModel
from .specio import validation_error_to_spec_error
from .yamlio import load_yaml

N_BODY_PARAMS = 10
MAX_URDF_BYTES = 32 * 2**20
"""Largest URDF read (a bundled one is a few kB; meshes are separate files)."""
BODY_PARAM_NAMES = ("m", "mx", "my", "mz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
JOINT_PARAM_NAMES = ("armature", "viscous", "coulomb")
THETA_UNITS = ("per parameter (names in /plant param_names): kg (m), kg*m (mx, my, mz), kg*m^2 (inertias, "
               "armature), N*m*s/rad (viscous), N*m (coulomb)")
"""The ``units`` text of a logged parameter vector θ (mixed units, in `Robot.param_names` order)."""


class JointSidecar(SpecModel):
    """Per-joint data the URDF does not carry."""

    viscous: float = Field(0.0, ge=0, description="viscous friction, N·m·s/rad")
    coulomb: float = Field(0.0, ge=0, description="Coulomb friction level, N·m")
    armature: float = Field(0.0, ge=0, description="reflected rotor inertia, kg·m²")
    torque_limit: float | None = Field(None, gt=0, description="|tau| limit, N·m")


class RobotSidecar(SpecModel):
    """Contents of ``robots/<name>.yaml``: friction, armature, limits, gravity.

    ``uncertainty`` (the robot's default uncertainty set, same schema as a
    spec's ``uncertainty:``) and ``motors`` are kept raw here and validated
    by the modules that own them.
    """

    description: str = ""
    source: str = ""
    gravity: tuple[float, float, float] = (0.0, 0.0, -9.81)
    coulomb_velocity_scale: float = Field(
        1e-2, gt=0, description="v_s of fc·tanh(v/v_s), rad/s")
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

    def __init__(self, urdf_path: Path, sidecar: RobotSidecar, name: str,
                 lock: Mapping[str, float] | None = None, reference: str | dict | None = None) -> None:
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
        self.bodies = [BodyInfo(j, self.model.names[j], _link_of_joint(self.model, j))
                       for j in range(1, self.model.njoints)]
        unknown = set(sidecar.joints) - set(self.joint_names) - set(self.locked)
        if unknown:
            name0 = sorted(unknown)[0]
            raise SpecError(f"unknown joint {name0!r}{_did_you_mean(name0, self.joint_names)}"
                            f" (joints: {', '.join(self.joint_names)})",
                            path=f"joints.{name0}", file=str(_sidecar_path(self.urdf_path)))
        joint_data = [sidecar.joints.get(j, JointSidecar()) for j in self.joint_names]
        urdf_effort = _urdf_limits(self.model.effortLimit)
        self.torque_limit = np.array([effort if jd.torque_limit is None else jd.torque_limit
                                      for jd, effort in zip(joint_data, urdf_effort)])
        """|τ| limit per joint, N·m: the sidecar's, else the URDF's ``effort``, else inf."""
        sources = ["sidecar" if jd.torque_limit is not None else "URDF" if np.isfinite(effort) else "none"
                   for jd, effort in zip(joint_data, urdf_effort)]
        self.torque_limit_source = sources[0] if len(set(sources)) == 1 else ", ".join(sources)
        """Where `torque_limit` came from (``sidecar``, ``URDF``, ``none``, or one word per joint)."""
        self.velocity_limit = _urdf_limits(self.model.velocityLimit)
        """|q̇| limit per joint from the URDF's ``velocity``, rad/s (inf where not given); not enforced."""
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
            raise KeyError(f"no link {link!r} in robot {self.name}"
                           f"{_did_you_mean(link, names)}")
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
            raise KeyError(f"no parameter {name!r}{_did_you_mean(name, self.param_names)}") from None

    def dynamics(self, theta: np.ndarray) -> "Dynamics":
        """A `Dynamics` bound to parameter vector ``theta``."""
        return Dynamics(self, theta)

    def regressor(self) -> "Regressor":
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
            pi = theta[N_BODY_PARAMS * i: N_BODY_PARAMS * (i + 1)]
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

    def passivity_inverse_dynamics(self, q: np.ndarray, v: np.ndarray, v_a: np.ndarray,
                                   a_a: np.ndarray) -> np.ndarray:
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
        self._viscous = flat[nb + n::stride][:n]
        self._coulomb = flat[nb + 2 * n::stride][:n]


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


MOVING_TYPES = ("revolute", "continuous", "prismatic")
"""URDF joint types robctl models (1 DoF each); ``fixed`` joints merge their child into the parent body."""


@dataclass(frozen=True)
class UrdfReadout:
    """What robctl read from a URDF besides the model: shown by ``robctl validate``.

    Attributes
    ----------
    joint_types : dict[str, str]
        URDF type of each joint of the model (``revolute``, ``continuous``,
        ``prismatic``), in model order.
    merged_links : tuple[tuple[str, str, float, str], ...]
        Links on fixed joints (frames, flanges, TCPs, hands) merged into
        their parent body as Pinocchio does: (link, fixed joint, mass kg,
        the moving joint whose body it joins, "" when fixed to the base).
    locked : dict[str, float]
        Joints removed by `lock` and the positions they are held at (rad or m).
    """

    joint_types: dict[str, str]
    merged_links: tuple[tuple[str, str, float, str], ...] = ()
    locked: dict[str, float] = field(default_factory=dict)

    def lines(self) -> list[str]:
        """One-line texts: joints and types, continuous joints, locked joints, merged links."""
        types = ", ".join(f"{j} ({t})" for j, t in self.joint_types.items())
        out = [f"joints: {types}"]
        continuous = [j for j, t in self.joint_types.items() if t == "continuous"]
        if continuous:
            out.append(f"continuous (revolute, no position limits): {', '.join(continuous)}")
        if self.locked:
            out.append("locked: " + ", ".join(f"{j} = {v:g}" for j, v in self.locked.items()))
        moving = [m for m in self.merged_links if m[3]]
        massless = [f"{link} (into {into})" for link, _, mass, into in moving if mass == 0]
        massive = [f"{link} ({mass:g} kg, into {into})" for link, _, mass, into in moving if mass != 0]
        base = [link for link, _, _, into in self.merged_links if not into]
        if massless:
            out.append(f"massless links on fixed joints merged: {', '.join(massless)}")
        if massive:
            out.append(f"links on fixed joints merged into their parent body: {', '.join(massive)}")
        if base:
            out.append(f"fixed to the base (not modelled): {', '.join(base)}")
        return out


def _parent_joints(root: ElementTree.Element) -> dict[str, tuple[str, str]]:
    """Child link → (joint name, URDF type) of the robot's top-level ``<joint>`` elements."""
    out = {}
    for joint in root.findall("joint"):
        child = joint.find("child")
        if child is not None and child.get("link"):
            out[child.get("link")] = (joint.get("name", "?"), joint.get("type", "?"))
    return out


def check_inertials(path: Path | str, root: ElementTree.Element | None = None,
                    locked: Iterable[str] = ()) -> None:
    """Refuse a URDF whose ``<inertial>`` is not physically possible, naming the link.

    A link that moves (its parent joint is revolute, continuous or
    prismatic and not locked) needs a finite positive mass and a rotational
    inertia about the centre of mass that is finite, positive definite and
    satisfies the triangle inequality of its principal moments
    (I₁ + I₂ ≥ I₃ for every order: a rigid body's mass lies somewhere).
    A link on a fixed (or locked) joint, or the root link, is merged into
    its parent body as Pinocchio does: it may be a massless frame
    (``mass 0`` with zero inertia: it adds nothing) or a point mass (zero
    inertia), else the same checks hold with positive semi-definite
    inertia. The origin must be finite everywhere.

    Parameters
    ----------
    path : Path or str
        The URDF (named in the messages; parsed when `root` is not given).
    root : xml.etree.ElementTree.Element, optional
        The parsed ``<robot>`` element.
    locked : iterable of str
        Joints that will be locked (their child links count as fixed).

    Raises
    ------
    SpecError
        Not parseable as XML, or the first inconsistent link.
    """
    if root is None:
        try:
            root = ElementTree.parse(path).getroot()
        except (ElementTree.ParseError, OSError) as err:
            raise SpecError(f"cannot load URDF {path}: {err}", path="robot") from None
    parents, locked = _parent_joints(root), set(locked)
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        joint, kind = parents.get(link.get("name", ""), (None, None))
        moving = kind in MOVING_TYPES and joint not in locked
        problem = _inertial_problem(inertial, moving)
        if problem and moving:
            problem += (f" — it moves with joint {joint!r} ({kind}); only links on fixed joints may be "
                        "massless frames")
        if problem:
            raise SpecError(f"URDF {path}: link {link.get('name', '?')!r}: {problem}", path="robot")


def _inertial_problem(inertial: ElementTree.Element, moving: bool = True) -> str | None:
    """What is physically wrong with one ``<inertial>`` element (None: nothing).

    ``moving=False`` (a link on a fixed joint) also accepts ``mass 0`` with
    zero inertia and a point mass (zero inertia).
    """
    mass = _attr_floats(inertial.find("mass"), ("value",))
    if mass is None or not (np.isfinite(mass[0]) and (mass[0] > 0 or (not moving and mass[0] == 0))):
        wanted = "finite and positive" if moving else "finite and non-negative"
        return f"mass must be {wanted} (got {_raw(inertial.find('mass'), 'value')})"
    origin = inertial.find("origin")
    for key in ("xyz", "rpy"):
        raw = origin.get(key) if origin is not None else None
        if raw is not None and not _finite_text(raw):
            return f"inertial origin {key}={raw!r} is not finite"
    moments = _attr_floats(inertial.find("inertia"), ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    if moments is None and not moving and inertial.find("inertia") is None:
        moments = np.zeros(6)  # a point mass, or nothing
    if moments is None or not np.all(np.isfinite(moments)):
        return "inertia must give six finite values ixx ixy ixz iyy iyz izz"
    if not moving and not np.any(moments):
        return None  # a massless frame or a point mass on a fixed joint: merged into the parent body
    if not moving and mass[0] == 0:
        return "a massless link must have zero inertia (mass 0 with a non-zero inertia)"
    ixx, ixy, ixz, iyy, iyz, izz = moments
    principal = np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    scale = max(float(np.max(np.abs(principal))), 1e-300)
    if principal[0] <= 0 if moving else principal[0] < -1e-12 * scale:
        return f"inertia is not positive definite (principal moments {_moments(principal)} kg·m²)"
    if principal[0] + principal[1] < principal[2] * (1 - 1e-9) - 1e-12 * scale:
        return (f"inertia breaks the triangle inequality I₁ + I₂ ≥ I₃ (principal moments "
                f"{_moments(principal)} kg·m²)")
    return None


def _attr_floats(element: ElementTree.Element | None, keys: tuple[str, ...]) -> np.ndarray | None:
    """The attributes `keys` of `element` as floats (None if the element or one is missing or not a number)."""
    if element is None:
        return None
    try:
        return np.array([float(element.get(key, "")) for key in keys])
    except ValueError:
        return None


def _raw(element: ElementTree.Element | None, key: str) -> str:
    return "nothing" if element is None else repr(element.get(key))


def _finite_text(text: str) -> bool:
    try:
        return bool(np.all(np.isfinite([float(v) for v in text.split()])))
    except ValueError:
        return False


def _moments(values: np.ndarray) -> str:
    return ", ".join(f"{v:.4g}" for v in values)


XACRO_SUFFIX = ".xacro"
XACRO_INSTALL = "pip install xacro"


def _urdf_text(path: Path) -> str | None:
    """The URDF text of a ``.xacro`` file expanded with the xacro package (None for a plain URDF).

    Raises
    ------
    SpecError
        xacro is not installed (the message says how to install it) or the expansion fails.
    """
    if not path.name.endswith(XACRO_SUFFIX):
        return None
    try:
        import xacro  # noqa: PLC0415 (optional: only a .xacro robot needs it)
    except ImportError:
        raise SpecError(f"{path} is a xacro file and the xacro package is not installed: install it "
                        f"({XACRO_INSTALL}) or expand the file yourself (xacro {path.name} > robot.urdf)",
                        path="robot") from None
    try:
        return xacro.process_file(str(path)).toprettyxml(indent="  ")
    except Exception as exc:  # xacro raises its own XacroException, xml errors, OSError...  # noqa: BLE001
        raise SpecError(f"cannot expand xacro file {path}: {str(exc).strip().splitlines()[0] if str(exc) else exc!r}",
                        path="robot") from None


def _continuous_as_revolute(root: ElementTree.Element) -> list[str]:
    """Rewrite ``continuous`` joints to ``revolute`` in place; their names.

    Pinocchio models a continuous joint as JointModelRUB with nq = 2
    (cos θ, sin θ); robctl's q is one angle per joint, so a continuous joint
    becomes a revolute joint whose position limits the caller sets to ±inf
    after the build (urdfdom needs a ``<limit>`` on a revolute joint: one
    is added with effort and velocity 0, "no limit", when absent).
    """
    names = []
    for joint in root.findall("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ElementTree.SubElement(joint, "limit", {"effort": "0", "velocity": "0"})
        limit.set("lower", "0")
        limit.set("upper", "0")
        names.append(joint.get("name", "?"))
    return names


def build_model(path: Path, lock: Mapping[str, float] | None = None) -> tuple[pin.Model, UrdfReadout]:
    """The Pinocchio model robctl uses for a URDF, and what was read.

    Fixed joints merge their child link into the parent body (Pinocchio's
    URDF parser: a massless frame adds nothing); ``continuous`` joints
    become revolute joints with infinite position limits
    (`_continuous_as_revolute`); ``lock`` joints are removed by
    ``pinocchio.buildReducedModel`` at the given positions (rad or m: a
    locked body's inertia is added to its parent's at that position);
    ``mimic`` joints are refused unless locked. Meshes, ``package://`` URIs
    and ``<visual>``/``<collision>`` are never opened: only the kinematic and
    inertial model is built. A ``.urdf.xacro`` is expanded first
    (`_urdf_text`).

    Parameters
    ----------
    path : Path
        URDF or ``.urdf.xacro`` file.
    lock : mapping of str to float, optional
        Joint name → position held, rad (revolute) or m (prismatic).

    Returns
    -------
    model : pinocchio.Model
        Fixed-base chain of 1-DoF joints (nq = nv = n).
    readout : UrdfReadout

    Raises
    ------
    SpecError
        Unreadable or inconsistent URDF, an unknown or bad lock, a mimic joint
        not locked, a joint robctl does not model, a moving body without mass.
    """
    lock = dict(lock or {})
    check_input_file(path, MAX_URDF_BYTES, "URDF")
    text = _urdf_text(path)
    try:
        root = ElementTree.fromstring(text) if text is not None else ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError) as err:
        raise SpecError(f"cannot load URDF {path}: {err}", path="robot") from None
    check_inertials(path, root, lock)
    joints = {j.get("name", "?"): j for j in root.findall("joint")}
    urdf_types = {name: j.get("type", "?") for name, j in joints.items()}
    _check_lock_names(lock, urdf_types, path)
    for name, joint in joints.items():
        if joint.find("mimic") is not None and name not in lock:
            leader = joint.find("mimic").get("joint", "?")
            raise SpecError(f"URDF {path}: joint {name!r} mimics {leader!r}; robctl does not model mimic "
                            f"joints: lock it (robot: {{urdf: PATH or name: NAME, lock: {{{name}: POSITION}}}})",
                            path="robot.lock")
    continuous = _continuous_as_revolute(root)
    try:
        if continuous or text is not None:
            model = pin.buildModelFromXML(ElementTree.tostring(root, encoding="unicode"))
        else:  # the bundled robots: built exactly as before
            model = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
        raise SpecError(f"cannot load URDF {path}: {str(exc).strip().splitlines()[0]}") from None
    for name in continuous:
        if model.existJointName(name):
            index = model.idx_qs[model.getJointId(name)]
            model.lowerPositionLimit[index] = -np.inf
            model.upperPositionLimit[index] = np.inf
    bad = [model.names[j] for j in range(1, model.njoints) if model.joints[j].nq != model.joints[j].nv
           or model.joints[j].nv != 1]
    if bad:
        raise SpecError(f"URDF {path}: joint {bad[0]!r} is not a 1-DoF revolute/prismatic joint "
                        "(robctl supports fixed-base serial chains of such joints)")
    if lock:
        model = _locked_model(model, lock, path)
    if model.nv == 0:
        raise SpecError(f"URDF {path} has no moving joints" + (" (all are locked)" if lock else ""))
    _check_body_masses(model, path)
    names = [model.names[j] for j in range(1, model.njoints)]
    types = {j: ("continuous" if j in continuous else urdf_types.get(j, "?")) for j in names}
    parents = _parent_joints(root)
    merged = tuple((link.get("name", "?"), parents[link.get("name")][0], _link_mass(link),
                    _body_of_link(model, link.get("name", "")))
                   for link in root.findall("link")
                   if link.get("name") in parents and parents[link.get("name")][1] == "fixed")
    return model, UrdfReadout(types, merged, lock)


def _body_of_link(model: pin.Model, link: str) -> str:
    """The moving joint whose body a link belongs to ("" for a link fixed to the base)."""
    frames = [f for f in model.frames if f.name == link and f.type == pin.FrameType.BODY]
    return model.names[frames[0].parentJoint] if frames and frames[0].parentJoint > 0 else ""


def _link_mass(link: ElementTree.Element) -> float:
    mass = _attr_floats(link.find("inertial/mass"), ("value",))
    return 0.0 if mass is None else float(mass[0])


def _check_lock_names(lock: Mapping[str, float], urdf_types: Mapping[str, str], path: Path) -> None:
    moving = [name for name, kind in urdf_types.items() if kind in MOVING_TYPES]
    for name in lock:
        if name not in urdf_types:
            raise SpecError(f"cannot lock joint {name!r}: no such joint in {path.name}"
                            f"{_did_you_mean(name, moving)} (moving joints: {', '.join(moving)})",
                            path=f"robot.lock.{name}")
        if urdf_types[name] not in MOVING_TYPES:
            raise SpecError(f"cannot lock joint {name!r}: it is {urdf_types[name]!r}, not a moving joint",
                            path=f"robot.lock.{name}")


def _locked_model(model: pin.Model, lock: Mapping[str, float], path: Path) -> pin.Model:
    """``pinocchio.buildReducedModel`` with `lock`'s joints held at their positions."""
    q_ref = pin.neutral(model)
    ids = []
    for name, value in lock.items():
        joint_id = model.getJointId(name)
        index = model.idx_qs[joint_id]
        lo, hi = model.lowerPositionLimit[index], model.upperPositionLimit[index]
        if lo < hi and not lo - 1e-12 <= value <= hi + 1e-12:
            raise SpecError(f"lock position {value:g} of joint {name!r} is outside its URDF limits "
                            f"[{lo:g}, {hi:g}]", path=f"robot.lock.{name}")
        q_ref[index] = value
        ids.append(joint_id)
    try:
        return pin.buildReducedModel(model, sorted(ids), q_ref)
    except Exception as exc:  # Pinocchio raises plain ValueError/RuntimeError  # noqa: BLE001
        raise SpecError(f"URDF {path}: Pinocchio cannot lock {', '.join(lock)}: "
                        f"{str(exc).strip().splitlines()[0]}", path="robot.lock") from None


def _check_body_masses(model: pin.Model, path: Path) -> None:
    """Refuse a moving body without mass (its links and fixed children together), naming link and joint."""
    for j in range(1, model.njoints):
        if not model.inertias[j].mass > 0:
            raise SpecError(f"URDF {path}: the body of joint {model.names[j]!r} (link "
                            f"{_link_of_joint(model, j)!r}) has no mass: a moving body needs a positive mass "
                            "(give the link an <inertial>)", path="robot")


def _link_of_joint(model: pin.Model, joint_id: int) -> str:
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == joint_id:
            return frame.name
    return model.names[joint_id]


def _sidecar_path(urdf_path: Path) -> Path:
    return urdf_path.with_suffix(".yaml")


def _did_you_mean(word: str, candidates: list[str]) -> str:
    close = difflib.get_close_matches(word, candidates, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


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


# -- Pinocchio's robot collection (example-robot-data) -------------------------

COLLECTION_DIST = "example-robot-data"
COLLECTION_INSTALL = "pip install 'robctl[robots]' (or pip install example-robot-data)"
COLLECTION_SCALE = 0.1
"""Default uncertainty of a collection robot: ± this fraction on every body parameter ..."""
COLLECTION_PAYLOAD_FRACTION = 0.1
"""... and a payload of 0 to this fraction of the moving mass at the last body's frame origin, kg/kg."""


@dataclass(frozen=True)
class CollectionRobot:
    """One arm of example-robot-data: its URDF (relative to the package's ``robots/``) and defaults."""

    urdf: str
    description: str
    lock: tuple[tuple[str, float], ...] = ()


COLLECTION: dict[str, CollectionRobot] = {
    "panda": CollectionRobot("panda_description/urdf/panda.urdf",
                             "Franka Emika Panda, 7 DoF (fingers locked at 0 m)",
                             (("panda_finger_joint1", 0.0), ("panda_finger_joint2", 0.0))),
    "kinova": CollectionRobot("kinova_description/robots/kinova.urdf",
                              "Kinova Jaco 2 j2s6s200, 6 DoF (joints 1, 4, 6 continuous)"),
    "xarm7": CollectionRobot("xarm_description/urdf/xarm7.urdf", "UFactory xArm 7, 7 DoF"),
    "ur3": CollectionRobot("ur_description/urdf/ur3_robot.urdf", "Universal Robots UR3, 6 DoF"),
    "ur5": CollectionRobot("ur_description/urdf/ur5_robot.urdf", "Universal Robots UR5, 6 DoF"),
    "ur10": CollectionRobot("ur_description/urdf/ur10_robot.urdf",
                            "Universal Robots UR10, 6 DoF"),
    "z1": CollectionRobot("z1_description/urdf/z1.urdf", "Unitree Z1, 6 DoF (gripper locked at 0 rad)",
                          (("jointGripper", 0.0),)),
    "so101": CollectionRobot("so_arm_description/urdf/so101.urdf",
                             "SO-ARM101, 5 DoF (gripper locked at 0 rad)", (("gripper", 0.0),)),
    "double_pendulum": CollectionRobot("double_pendulum_description/urdf/double_pendulum.urdf",
                                       "double pendulum, 2 DoF"),
    "double_pendulum_continuous": CollectionRobot(
        "double_pendulum_description/urdf/double_pendulum_continuous.urdf",
        "double pendulum, 2 continuous joints"),
}
"""The fixed-base arms of example-robot-data robctl knows (names as ``example-robot-data:NAME``)."""


def collection_dir() -> Path | None:
    """example-robot-data's ``robots/`` folder, or None where the package is not installed.

    The PyPI wheel ships the data under ``cmeel.prefix/share/example-robot-data``
    (no Python module); a build with the loaders module
    (``example_robot_data``) is found through it too. Nothing is imported
    that builds meshes.
    """
    try:
        dist = importlib.metadata.distribution(COLLECTION_DIST)
    except importlib.metadata.PackageNotFoundError:
        dist = None
    candidates = []
    if dist is not None:
        candidates.append(Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots"))))
    try:
        from example_robot_data.path import EXAMPLE_ROBOT_DATA_MODEL_DIR  # noqa: PLC0415 (optional)
        candidates.append(Path(EXAMPLE_ROBOT_DATA_MODEL_DIR))
    except Exception:  # not installed, or a version without that module  # noqa: BLE001
        pass
    return next((c for c in candidates if c.is_dir()), None)


def collection_version() -> str | None:
    """The installed example-robot-data version (None: not installed)."""
    try:
        return importlib.metadata.version(COLLECTION_DIST)
    except importlib.metadata.PackageNotFoundError:
        return None


def collection_robots() -> dict[str, str]:
    """``example-robot-data:NAME`` → description of the collection's arms robctl knows (installed or not)."""
    return {COLLECTION_PREFIX + name: entry.description for name, entry in COLLECTION.items()}


def _collection_entry(ref: str) -> tuple[str, CollectionRobot, Path]:
    """Name, entry and URDF path of ``example-robot-data:NAME``."""
    name = ref[len(COLLECTION_PREFIX):]
    if name not in COLLECTION:
        raise SpecError(f"unknown robot {ref!r}{_did_you_mean(ref, list(collection_robots()))}; Pinocchio's "
                        f"collection (example-robot-data) offers: {', '.join(COLLECTION)}", path="robot")
    root = collection_dir()
    if root is None:
        raise SpecError(f"robot {ref!r} needs Pinocchio's robot collection, which is not installed: "
                        f"{COLLECTION_INSTALL}", path="robot")
    path = root / COLLECTION[name].urdf
    if not path.is_file():
        raise SpecError(f"robot {ref!r}: {path} is not in the installed example-robot-data "
                        f"{collection_version() or '?'}", path="robot")
    return name, COLLECTION[name], path


def collection_sidecar(name: str, entry: CollectionRobot, model: pin.Model) -> RobotSidecar:
    """The defaults of a collection robot, which ships without a robctl sidecar.

    No friction or armature; torque limits from the URDF's ``<limit effort>``
    (none where it is 0 or absent); g = 9.81 m/s² along −z; default
    uncertainty: ± `COLLECTION_SCALE` on every body parameter and a payload of
    0 to `COLLECTION_PAYLOAD_FRACTION` × the moving mass at the origin of the
    last body's link frame.
    """
    last = _link_of_joint(model, model.njoints - 1)
    moving_mass = float(sum(model.inertias[j].mass for j in range(1, model.njoints)))
    payload = round(COLLECTION_PAYLOAD_FRACTION * moving_mass, 3)
    return RobotSidecar(
        description=entry.description,
        source=f"example-robot-data {collection_version() or '?'}: {entry.urdf}",
        uncertainty={"scale": COLLECTION_SCALE, "payload": {"link": last, "mass": [0.0, payload]}},
        notes=["No robctl sidecar ships with example-robot-data: no friction or armature, torque limits from the "
               "URDF's effort limits, default uncertainty ±10 % on every body parameter plus a payload of 0 to "
               "10 % of the moving mass at the last link."])


# -- references ------------------------------------------------------------------

def resolve_robot_path(ref: str, spec_dir: Path | None) -> Path:
    """URDF path for a robot reference: a bundled name, ``example-robot-data:NAME`` or a path (relative to the spec)."""
    if ref.startswith(COLLECTION_PREFIX):
        return _collection_entry(ref)[2]
    if ref.endswith((".urdf", XACRO_SUFFIX)) or "/" in ref:
        return _urdf_file(ref, spec_dir, "robot")
    for folder in robot_search_dirs(spec_dir):
        if (folder / f"{ref}.urdf").is_file():
            return folder / f"{ref}.urdf"
    names = list(available_robots())
    raise SpecError(f"unknown robot {ref!r}{_did_you_mean(ref, names)}; "
                    f"available: {', '.join(names)}, {COLLECTION_PREFIX}NAME (robctl list robots), "
                    "or give a .urdf path", path="robot")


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
        name, entry, _ = _collection_entry(source)
        lock = dict(entry.lock) if lock is None else lock
        robot = Robot(path, RobotSidecar(), name=name, lock=lock, reference=reference)
        sidecar = collection_sidecar(name, entry, robot.model)
        return Robot(path, sidecar, name=name, lock=lock, reference=reference)
    stem = path.name[:-len(XACRO_SUFFIX)] if path.name.endswith(XACRO_SUFFIX) else path.name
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
