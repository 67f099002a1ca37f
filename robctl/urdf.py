"""Reading a URDF into the Pinocchio model robctl uses: vendor files as they ship.

What `build_model` does to a URDF (docs/own_robot.md, "Vendor URDFs"):

- links on ``fixed`` joints (frames, flanges, TCPs, hands) are merged into
  their parent body as Pinocchio's parser does; a massless frame (``mass 0``,
  zero inertia) adds nothing; a moving body without mass is refused, naming
  link and joint (`check_inertials`, `_check_body_masses`);
- ``continuous`` joints become revolute joints with infinite position
  limits: Pinocchio's JointModelRUB has nq = 2 (cos, sin), robctl's q is one
  angle per joint (`_continuous_as_revolute`);
- locked joints (gripper fingers) are removed by
  ``pinocchio.buildReducedModel`` at the given positions; ``mimic`` joints
  are refused unless locked;
- meshes, ``package://`` URIs, ``<visual>`` and ``<collision>`` are never
  opened (only the kinematic and inertial model is built);
- a ``.urdf.xacro`` is expanded with the xacro package where installed;
- before Pinocchio reads it, a moving joint with a zero (or non-finite)
  axis, a joint whose parent link is its own child and a loop of joints are
  refused naming the joint (`check_structure`); urdfdom's own multi-line
  messages on stderr are captured, and its first ``Error:`` line is the
  reason the user reads (`_captured_stderr`).
"""

from __future__ import annotations

import contextlib
import difflib
import os
import tempfile
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from .errors import SpecError
from .paths import INPUT_LIMITS, check_input_file

MAX_URDF_BYTES = INPUT_LIMITS["urdf"].max_bytes
"""Largest URDF read (a bundled one is a few kB; meshes are separate files)."""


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


def check_inertials(path: Path | str, root: ElementTree.Element | None = None, locked: Iterable[str] = ()) -> None:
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
            problem += f" — it moves with joint {joint!r} ({kind}); only links on fixed joints may be massless frames"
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
        return f"inertia breaks the triangle inequality I₁ + I₂ ≥ I₃ (principal moments {_moments(principal)} kg·m²)"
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
        import xacro
    except ImportError:
        raise SpecError(
            f"{path} is a xacro file and the xacro package is not installed: install it "
            f"({XACRO_INSTALL}) or expand the file yourself (xacro {path.name} > robot.urdf)",
            path="robot",
        ) from None
    try:
        return xacro.process_file(str(path)).toprettyxml(indent="  ")
    except Exception as exc:  # xacro raises its own XacroException, xml errors, OSError...
        raise SpecError(
            f"cannot expand xacro file {path}: {str(exc).strip().splitlines()[0] if str(exc) else exc!r}", path="robot"
        ) from None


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
            raise SpecError(
                f"URDF {path}: joint {name!r} mimics {leader!r}; robctl does not model mimic "
                f"joints: lock it (robot: {{urdf: PATH or name: NAME, lock: {{{name}: POSITION}}}})",
                path="robot.lock",
            )
    check_structure(path, root, lock)
    continuous = _continuous_as_revolute(root)
    captured: list[str] = []
    try:
        with _captured_stderr(captured):
            if continuous or text is not None:
                model = pin.buildModelFromXML(ElementTree.tostring(root, encoding="unicode"))
            else:  # the bundled robots: built exactly as before
                model = pin.buildModelFromUrdf(str(path))
    except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
        reason = next((line.split("Error:", 1)[1].strip() for line in captured if "Error:" in line), "")
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise SpecError(f"cannot load URDF {path}: {reason or first}") from None
    for name in continuous:
        if model.existJointName(name):
            index = model.idx_qs[model.getJointId(name)]
            model.lowerPositionLimit[index] = -np.inf
            model.upperPositionLimit[index] = np.inf
    bad = [
        model.names[j]
        for j in range(1, model.njoints)
        if model.joints[j].nq != model.joints[j].nv or model.joints[j].nv != 1
    ]
    if bad:
        raise SpecError(
            f"URDF {path}: joint {bad[0]!r} is not a 1-DoF revolute/prismatic joint "
            "(robctl supports fixed-base serial chains of such joints)"
        )
    if lock:
        model = _locked_model(model, lock, path)
    if model.nv == 0:
        raise SpecError(f"URDF {path} has no moving joints" + (" (all are locked)" if lock else ""))
    _check_body_masses(model, path)
    names = [model.names[j] for j in range(1, model.njoints)]
    types = {j: ("continuous" if j in continuous else urdf_types.get(j, "?")) for j in names}
    parents = _parent_joints(root)
    merged = tuple(
        (
            link.get("name", "?"),
            parents[link.get("name")][0],
            _link_mass(link),
            _body_of_link(model, link.get("name", "")),
        )
        for link in root.findall("link")
        if link.get("name") in parents and parents[link.get("name")][1] == "fixed"
    )
    return model, UrdfReadout(types, merged, lock)


def check_structure(path: Path | str, root: ElementTree.Element, locked: Iterable[str] = ()) -> None:
    """Refuse what urdfdom or Pinocchio would report badly: zero axes, self-parented joints, loops.

    Parameters
    ----------
    path : Path or str
        The URDF, for messages.
    root : Element
        Its parsed ``<robot>``.
    locked : iterable of str
        Joints that will be locked (their axis does not matter).

    Raises
    ------
    SpecError
        A revolute, continuous or prismatic joint (not locked) whose
        ``<axis xyz>`` is zero or not three finite numbers; a joint whose
        parent link is its child; joints that form a loop.
    """
    locked = set(locked)
    edges: dict[str, tuple[str, str]] = {}  # child link -> (joint, parent link)
    for joint in root.findall("joint"):
        name = joint.get("name", "?")
        parent = joint.find("parent").get("link", "") if joint.find("parent") is not None else ""
        child = joint.find("child").get("link", "") if joint.find("child") is not None else ""
        if parent and parent == child:
            raise SpecError(
                f"URDF {path}: joint {name!r} has link {child!r} as both its parent and its child", path="robot"
            )
        if child:
            edges.setdefault(child, (name, parent))
        if joint.get("type") in MOVING_TYPES and name not in locked:
            axis = joint.find("axis")
            raw = axis.get("xyz", "1 0 0") if axis is not None else "1 0 0"  # URDF's default axis
            try:
                xyz = np.array([float(v) for v in raw.split()])
            except ValueError:
                xyz = np.array([])
            if xyz.size != 3 or not np.all(np.isfinite(xyz)) or not np.any(xyz):
                raise SpecError(
                    f"URDF {path}: joint {name!r} has axis xyz={raw!r}: a {joint.get('type')} joint "
                    "needs three finite numbers, not all zero (its direction of motion)",
                    path="robot",
                )
    rooted: set[str] = set()  # links whose chain of parents ends at a root: each link walked once
    for start in edges:
        seen, link = [start], start
        while link in edges and link not in rooted:
            link = edges[link][1]
            if link in seen:
                loop = seen[seen.index(link) :]
                joints = ", ".join(repr(edges[k][0]) for k in loop)
                raise SpecError(
                    f"URDF {path}: joints {joints} form a loop (link {link!r} is its own ancestor): a URDF is a tree",
                    path="robot",
                )
            seen.append(link)
        rooted.update(seen)


@contextlib.contextmanager
def _captured_stderr(lines: list[str]) -> Iterator[None]:
    """File descriptor 2 redirected to a temporary file (urdfdom writes there from C++); its lines added to `lines`."""
    try:
        sink = tempfile.TemporaryFile(mode="w+b")
    except OSError:  # no descriptor left (ulimit -n): build without capturing
        yield
        return
    with sink:
        try:
            saved = os.dup(2)
        except OSError:
            yield
            return
        try:
            os.dup2(sink.fileno(), 2)
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read(1 << 16).decode("utf-8", "replace").splitlines())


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
            raise SpecError(
                f"cannot lock joint {name!r}: no such joint in {path.name}"
                f"{did_you_mean(name, moving)} (moving joints: {', '.join(moving)})",
                path=f"robot.lock.{name}",
            )
        if urdf_types[name] not in MOVING_TYPES:
            raise SpecError(
                f"cannot lock joint {name!r}: it is {urdf_types[name]!r}, not a moving joint", path=f"robot.lock.{name}"
            )


def _locked_model(model: pin.Model, lock: Mapping[str, float], path: Path) -> pin.Model:
    """``pinocchio.buildReducedModel`` with `lock`'s joints held at their positions."""
    q_ref = pin.neutral(model)
    ids = []
    for name, value in lock.items():
        joint_id = model.getJointId(name)
        index = model.idx_qs[joint_id]
        lo, hi = model.lowerPositionLimit[index], model.upperPositionLimit[index]
        if lo < hi and not lo - 1e-12 <= value <= hi + 1e-12:
            raise SpecError(
                f"lock position {value:g} of joint {name!r} is outside its URDF limits [{lo:g}, {hi:g}]",
                path=f"robot.lock.{name}",
            )
        q_ref[index] = value
        ids.append(joint_id)
    try:
        return pin.buildReducedModel(model, sorted(ids), q_ref)
    except Exception as exc:  # Pinocchio raises plain ValueError/RuntimeError
        raise SpecError(
            f"URDF {path}: Pinocchio cannot lock {', '.join(lock)}: {str(exc).strip().splitlines()[0]}",
            path="robot.lock",
        ) from None


def _check_body_masses(model: pin.Model, path: Path) -> None:
    """Refuse a moving body without mass (its links and fixed children together), naming link and joint."""
    for j in range(1, model.njoints):
        if not model.inertias[j].mass > 0:
            raise SpecError(
                f"URDF {path}: the body of joint {model.names[j]!r} (link "
                f"{link_of_joint(model, j)!r}) has no mass: a moving body needs a positive mass "
                "(give the link an <inertial>)",
                path="robot",
            )


def link_of_joint(model: pin.Model, joint_id: int) -> str:
    for frame in model.frames:
        if frame.type == pin.FrameType.BODY and frame.parentJoint == joint_id:
            return frame.name
    return model.names[joint_id]


def did_you_mean(word: str, candidates: list[str]) -> str:
    close = difflib.get_close_matches(word, candidates, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""
