"""MuJoCo as the true plant (``unmodelled: {engine: mujoco}``, optional extra ``robctl[mujoco]``).

An independent physics engine built from the same URDF, so that a test of a
controller does not share the controllers' modelling choices (Pinocchio's
ABA, robctl's RK4). The model is built in three steps:

1. **The URDF, dynamics only.** ``<visual>``, ``<collision>`` and every
   element other than links, joints and their inertial/kinematic children
   are dropped (meshes and ``package://`` URIs are never read), and a
   ``<mujoco><compiler balanceinertia="false" discardvisual="true"
   fusestatic="true" inertiafromgeom="false"/></mujoco>`` tag is injected:
   MuJoCo keeps the inertias as given and merges links on fixed joints into
   their parent, as Pinocchio does. A moving URDF joint the Pinocchio model
   does not have (a locked gripper finger) is made fixed at its locked
   position (``Robot.locked``, where the robot has it; else 0).
2. **The plant's θ on every body.** For each Pinocchio joint (mapped onto
   MuJoCo's by name), the body it moves gets the plant's inertia of that
   joint (robctl.robots layout: mass, centre of mass and rotational inertia
   about it, the fixed links merged), the latter diagonalised to principal
   axes (``body_inertia`` = eigenvalues, ``body_iquat`` = the rotation of
   the eigenvectors, a proper rotation); each joint's ``dof_armature``,
   ``dof_damping`` and ``dof_frictionloss`` are the plant's armature,
   viscous and Coulomb parameters (the sidecar's, or those ``plant:`` chose).
   Gravity is the robot's (sidecar). Contacts and joint limits are disabled:
   Pinocchio's plant has neither.
3. **Integration**: MuJoCo's own RK4 (``mjINT_RK4``) at the simulation
   substep, the joint torque τ + d in ``qfrc_applied``, held over the step.

Differences from the Pinocchio plant, by design: MuJoCo's ``frictionloss``
is dry friction as a constraint (stiction without the tanh smoothing of
robctl's Coulomb term), so on a robot with Coulomb friction the two plants
differ by that model. Plant-only friction and elastic joints are Pinocchio
plants and are refused with ``engine: mujoco``; delays and actuator lag
wrap it (robctl.plant.wrappers).
"""

from __future__ import annotations

from xml.etree import ElementTree

import numpy as np

from ..errors import SpecError
from ..robots import Dynamics

__all__ = ["MujocoPlant", "build_mujoco_model", "mujoco_available"]

_KEEP = {
    "robot": {"link", "joint"},
    "link": {"inertial"},
    "inertial": {"origin", "mass", "inertia"},
    "joint": {"origin", "parent", "child", "axis", "limit", "mimic"},
}
"""The URDF elements MuJoCo reads for dynamics (everything else is dropped)."""


def mujoco_available() -> bool:
    """Whether the optional dependency ``mujoco`` is importable."""
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return False
    return True


def _import_mujoco():
    try:
        import mujoco
    except ImportError:
        raise SpecError(
            "unmodelled.engine: mujoco needs the optional dependency mujoco: "
            "pip install 'robctl[mujoco]' (or pip install mujoco)",
            path="unmodelled.engine",
        ) from None
    return mujoco


def dynamics_urdf(text: str, joints: list[str] | None = None, locked: dict[str, float] | None = None) -> str:
    """URDF text with only the dynamics elements and MuJoCo's compiler settings (module docstring, step 1).

    Parameters
    ----------
    text : str
        The URDF.
    joints : list of str, optional
        The joints the Pinocchio model moves: every other moving joint (a
        locked gripper finger) becomes a fixed joint at ``locked[name]``
        (rad or m; default 0), as in Pinocchio's reduced model.
    locked : dict of str to float, optional
        Positions of locked joints.
    """
    root = ElementTree.fromstring(text)
    _prune(root)
    if joints is not None:
        for joint in root.iter("joint"):
            if joint.get("type", "fixed") != "fixed" and joint.get("name") not in joints:
                _lock(joint, (locked or {}).get(joint.get("name", ""), 0.0))
    extension = ElementTree.SubElement(root, "mujoco")
    ElementTree.SubElement(
        extension, "compiler", balanceinertia="false", discardvisual="true", fusestatic="true", inertiafromgeom="false"
    )
    return ElementTree.tostring(root, encoding="unicode")


def _lock(joint: ElementTree.Element, value: float) -> None:
    """Make a moving URDF joint fixed at ``value`` (rad or m) along its axis."""
    import pinocchio as pin

    origin = joint.find("origin")
    xyz = np.array([float(x) for x in (origin.get("xyz", "0 0 0") if origin is not None else "0 0 0").split()])
    rpy = np.array([float(x) for x in (origin.get("rpy", "0 0 0") if origin is not None else "0 0 0").split()])
    axis_el = joint.find("axis")
    axis = np.array([float(x) for x in (axis_el.get("xyz", "1 0 0") if axis_el is not None else "1 0 0").split()])
    axis /= np.linalg.norm(axis)
    placement = pin.SE3(pin.rpy.rpyToMatrix(*rpy), xyz)
    if joint.get("type") == "prismatic":
        motion = pin.SE3(np.eye(3), axis * value)
    else:
        motion = pin.SE3(pin.AngleAxis(value, axis).matrix(), np.zeros(3))
    placement = placement * motion
    if origin is None:
        origin = ElementTree.SubElement(joint, "origin")
    origin.set("xyz", " ".join(repr(float(x)) for x in placement.translation))
    origin.set("rpy", " ".join(repr(float(x)) for x in pin.rpy.matrixToRpy(placement.rotation)))
    joint.set("type", "fixed")
    for child in list(joint):
        if child.tag in ("axis", "limit", "mimic"):
            joint.remove(child)


def _prune(element: ElementTree.Element) -> None:
    """Drop every child `_KEEP` does not list, recursively (leaf elements are kept as they are)."""
    keep = _KEEP.get(element.tag)
    if keep is None:
        return
    for child in list(element):
        if child.tag in keep:
            _prune(child)
        else:
            element.remove(child)


def _principal_axes(inertia: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Principal moments (3,) kg·m² and the quaternion (w, x, y, z) of their axes for a 3×3 inertia."""
    moments, axes = np.linalg.eigh(0.5 * (inertia + inertia.T))
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1.0
    quat = np.zeros(4)
    import mujoco

    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(axes).reshape(-1))
    return moments, quat


def build_mujoco_model(plant: Dynamics, h: float):
    """The MuJoCo model of a plant (module docstring) and the MuJoCo qpos/dof index of each Pinocchio joint.

    Parameters
    ----------
    plant : Dynamics
        The true plant: its robot's URDF and gravity, its θ.
    h : float
        Integration step, s.

    Returns
    -------
    model : mujoco.MjModel
    qpos, dof : ndarray of int, shape (n,)
        MuJoCo addresses of Pinocchio's joints, in Pinocchio's order.

    Raises
    ------
    SpecError
        mujoco not installed, MuJoCo refuses the URDF, or a joint of the Pinocchio model has no MuJoCo twin.
    """
    mujoco = _import_mujoco()
    robot = plant.robot
    try:
        text = dynamics_urdf(robot.urdf_path.read_text(), robot.joint_names, getattr(robot, "locked", None))
        model = mujoco.MjModel.from_xml_string(text)
    except (ValueError, ElementTree.ParseError) as err:
        raise SpecError(
            f"MuJoCo cannot load URDF {robot.urdf_path}: {str(err).strip().splitlines()[0]}", path="unmodelled.engine"
        ) from None
    n = robot.n
    qpos, dof = np.zeros(n, dtype=int), np.zeros(n, dtype=int)
    for i, body in enumerate(robot.bodies):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, body.joint_name)
        if jid < 0:
            raise SpecError(
                f"MuJoCo's model of {robot.urdf_path.name} has no joint {body.joint_name!r}", path="unmodelled.engine"
            )
        qpos[i], dof[i] = model.jnt_qposadr[jid], model.jnt_dofadr[jid]
        inertia = plant.model.inertias[body.joint_id]
        bid = model.jnt_bodyid[jid]
        moments, quat = _principal_axes(np.array(inertia.inertia))
        model.body_mass[bid] = inertia.mass
        model.body_ipos[bid] = np.array(inertia.lever)
        model.body_iquat[bid] = quat
        model.body_inertia[bid] = moments
    model.dof_armature[dof] = plant.model.armature
    model.dof_damping[dof] = plant.viscous
    model.dof_frictionloss[dof] = plant.coulomb
    model.opt.gravity[:] = np.array(plant.model.gravity.linear)
    model.opt.timestep = h
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT) | int(mujoco.mjtDisableBit.mjDSBL_LIMIT)
    return model, qpos, dof


def _consecutive(index: np.ndarray) -> bool:
    """Whether an index array is a run of consecutive integers."""
    return bool(np.all(np.diff(index) == 1))


class MujocoPlant:
    """The plant integrated by MuJoCo (module docstring), with the plant interface (`robctl.plant.Plant`).

    Parameters
    ----------
    plant : Dynamics
        The true plant (θ and robot).
    h : float
        Substep, s.
    friction : object, optional
        Plant-only friction: refused (not None raises `SpecError`).

    Attributes
    ----------
    q, v : ndarray, shape (n,)
        Link position (rad) and velocity (rad/s) in Pinocchio's joint order, refreshed after every step.
    q_sensed, v_sensed : ndarray, shape (n,)
        `q` and `v`.
    """

    def __init__(self, plant: Dynamics, h: float, friction=None) -> None:
        if friction is not None:
            raise SpecError(
                "plant-only friction is a Pinocchio plant; with engine: mujoco give Coulomb friction "
                "in the robot's sidecar (MuJoCo's frictionloss)",
                path="unmodelled.friction",
            )
        mujoco = _import_mujoco()
        self.model, self._qpos, self._dof = build_mujoco_model(plant, h)
        mujoco.mj_setConst(self.model, mujoco.MjData(self.model))
        self.data = mujoco.MjData(self.model)
        self._mj_step, self.h = mujoco.mj_step, h
        n = plant.n
        self.q, self.v = np.zeros(n), np.zeros(n)
        self.q_sensed, self.v_sensed = self.q, self.v
        self._tau = np.zeros(n)
        self._mujoco = mujoco
        # Pinocchio's order is MuJoCo's for a serial chain: then slices (views), not index arrays (copies)
        self._qsel = slice(int(self._qpos[0]), int(self._qpos[0]) + n) if _consecutive(self._qpos) else self._qpos
        self._dsel = slice(int(self._dof[0]), int(self._dof[0]) + n) if _consecutive(self._dof) else self._dof

    def reset(self, q0: np.ndarray, dq0: np.ndarray) -> None:
        """Start at q0 (n,) rad, q̇0 (n,) rad/s."""
        self._mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qpos], self.data.qvel[self._dof] = q0, dq0
        self.q[:], self.v[:] = q0, dq0

    def step(self, tau: np.ndarray, d: np.ndarray | None = None) -> None:
        """Advance by h under joint torque tau (n,) N·m plus disturbance d (n,) N·m (MuJoCo RK4)."""
        data, dofs = self.data, self._dsel
        if d is None:
            data.qfrc_applied[dofs] = tau
        else:
            data.qfrc_applied[dofs] = np.add(tau, d, out=self._tau)
        self._mj_step(self.model, data)
        self.q[:] = data.qpos[self._qsel]
        self.v[:] = data.qvel[dofs]
