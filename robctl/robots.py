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
from dataclasses import dataclass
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
    torque_per_amp: float | None = Field(
        None, description="signed gain from logged motor current to joint torque (K_T × gear ratio), N·m/A; "
                          "read by `robctl identify --effort current`")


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
    """

    def __init__(self, urdf_path: Path, sidecar: RobotSidecar, name: str) -> None:
        self.name = name
        self.urdf_path = Path(urdf_path)
        self.sidecar = sidecar
        self.model = _load_urdf(self.urdf_path)
        self.model.gravity.linear = np.asarray(sidecar.gravity, dtype=float)
        self.n = self.model.nv
        self.joint_names = [self.model.names[j] for j in range(1, self.model.njoints)]
        self.bodies = [BodyInfo(j, self.model.names[j], _link_of_joint(self.model, j))
                       for j in range(1, self.model.njoints)]
        unknown = set(sidecar.joints) - set(self.joint_names)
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


def check_inertials(path: Path) -> None:
    """Refuse a URDF whose ``<inertial>`` is not physically possible, naming the link.

    Each given mass must be finite and positive, the origin finite, and the
    rotational inertia about the centre of mass finite, positive definite
    and satisfying the triangle inequality of its principal moments
    (I₁ + I₂ ≥ I₃ for every order: a rigid body's mass lies somewhere).

    Raises
    ------
    SpecError
        Not parseable as XML, or the first inconsistent link.
    """
    try:
        root = ElementTree.parse(path).getroot()
    except (ElementTree.ParseError, OSError) as err:
        raise SpecError(f"cannot load URDF {path}: {err}", path="robot") from None
    for link in root.iter("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        problem = _inertial_problem(inertial)
        if problem:
            raise SpecError(f"URDF {path}: link {link.get('name', '?')!r}: {problem}", path="robot")


def _inertial_problem(inertial: ElementTree.Element) -> str | None:
    """What is physically wrong with one ``<inertial>`` element (None: nothing)."""
    mass = _attr_floats(inertial.find("mass"), ("value",))
    if mass is None or not (np.isfinite(mass[0]) and mass[0] > 0):
        return f"mass must be finite and positive (got {_raw(inertial.find('mass'), 'value')})"
    origin = inertial.find("origin")
    for key in ("xyz", "rpy"):
        raw = origin.get(key) if origin is not None else None
        if raw is not None and not _finite_text(raw):
            return f"inertial origin {key}={raw!r} is not finite"
    moments = _attr_floats(inertial.find("inertia"), ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    if moments is None or not np.all(np.isfinite(moments)):
        return "inertia must give six finite values ixx ixy ixz iyy iyz izz"
    ixx, ixy, ixz, iyy, iyz, izz = moments
    principal = np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    scale = max(float(np.max(np.abs(principal))), 1e-300)
    if principal[0] <= 0:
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


def _load_urdf(path: Path) -> pin.Model:
    check_input_file(path, MAX_URDF_BYTES, "URDF")
    check_inertials(path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
        raise SpecError(f"cannot load URDF {path}: {str(exc).strip().splitlines()[0]}") from None
    bad = [model.names[j] for j in range(1, model.njoints) if model.joints[j].nq != model.joints[j].nv
           or model.joints[j].nv != 1]
    if bad:
        raise SpecError(f"URDF {path}: joint {bad[0]!r} is not a 1-DoF revolute/prismatic joint "
                        "(robctl supports fixed-base serial chains of such joints)")
    if model.nv == 0:
        raise SpecError(f"URDF {path} has no moving joints")
    return model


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


def resolve_robot_path(ref: str, spec_dir: Path | None) -> Path:
    """URDF path for a robot reference: a bundled name or a path (relative to the spec)."""
    if ref.endswith(".urdf") or "/" in ref:
        path = Path(ref).expanduser()
        if not path.is_absolute() and spec_dir is not None:
            path = spec_dir / path
        if not path.is_file():
            found = "not a regular file" if path.exists() else "URDF file not found"
            raise SpecError(f"{found}: {path}", path="robot")
        return path
    for folder in robot_search_dirs(spec_dir):
        if (folder / f"{ref}.urdf").is_file():
            return folder / f"{ref}.urdf"
    names = list(available_robots())
    raise SpecError(f"unknown robot {ref!r}{_did_you_mean(ref, names)}; "
                    f"available: {', '.join(names)}, or give a .urdf path", path="robot")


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


def load_robot(ref: str, spec_dir: Path | None = None) -> Robot:
    """Load a robot by bundled name or URDF path (relative paths from ``spec_dir``)."""
    path = resolve_robot_path(ref, spec_dir)
    return Robot(path, load_sidecar(path), name=path.stem)
