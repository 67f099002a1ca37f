"""Per-joint units: a revolute joint's quantities in rad, rad/s, N·m...; a prismatic joint's in m, m/s, N.

Every per-joint quantity robctl logs, tabulates, plots or identifies has
the unit of its joint's type (`joint_unit`): position rad → m, velocity
rad/s → m/s, acceleration rad/s² → m/s², effort N·m → N, viscous friction
N·m·s/rad → N·s/m, stiffness N·m/rad → N/m, armature (reflected rotor
inertia) kg·m² → kg (the reflected mass). A quantity that mixes joints (a
norm ‖e‖ over all joints, a sum over joints) of a robot with both kinds
has both units, ``"rad, m"`` (`joint_units_text`). Metric keys keep their
rotational suffixes (``rms_error_rad``): they are names, the table's unit
column gives the unit. A pure module (no Pinocchio): `robctl.robots`
(`Robot.joint_units`), `robctl.metrics`, the run file and the plots use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

PRISMATIC_UNITS = {
    "rad": "m",
    "rad/s": "m/s",
    "rad/s^2": "m/s^2",
    "rad/s²": "m/s²",
    "N*m": "N",
    "N·m": "N",
    "N*m/s": "N/s",
    "N·m/s": "N/s",
    "N*m/rad": "N/m",
    "N·m/rad": "N/m",
    "N*m*s/rad": "N*s/m",
    "N·m·s/rad": "N·s/m",
    "kg*m^2": "kg",
    "kg·m²": "kg",
}
"""A rotational joint unit → the same quantity's unit at a prismatic joint (position rad → m, effort N·m → N,
viscous N·m·s/rad → N·s/m, armature kg·m² → kg, the reflected mass); both the UDUNITS (``N*m``) and the display
(``N·m``) spellings."""


def joint_unit(unit: str, joint_type: str) -> str:
    """The unit of a per-joint quantity at a joint of ``joint_type``.

    Parameters
    ----------
    unit : str
        The quantity's unit at a revolute joint (``rad``, ``N*m``, ``N·m·s/rad``...).
    joint_type : str
        The URDF type (``revolute``, ``continuous``, ``prismatic``).

    Returns
    -------
    str
        ``unit`` for a rotational joint; its prismatic counterpart (`PRISMATIC_UNITS`)
        for a prismatic one; ``unit`` unchanged when it has none (``s``, ``A``, ``V``).
    """
    return PRISMATIC_UNITS.get(unit, unit) if joint_type == "prismatic" else unit


@dataclass(frozen=True)
class JointUnits:
    """The SI units of one joint's quantities (UDUNITS spelling, ``N*m``), by its type.

    Attributes
    ----------
    position, velocity, acceleration : str
        ``rad``, ``rad/s``, ``rad/s^2`` (revolute, continuous) or ``m``, ``m/s``, ``m/s^2`` (prismatic).
    effort : str
        ``N*m`` or ``N``.
    viscous : str
        ``N*m*s/rad`` or ``N*s/m``.
    stiffness : str
        ``N*m/rad`` or ``N/m``.
    armature : str
        ``kg*m^2`` (reflected rotor inertia) or ``kg`` (reflected mass).
    """

    position: str
    velocity: str
    acceleration: str
    effort: str
    viscous: str
    stiffness: str
    armature: str

    @classmethod
    def of(cls, joint_type: str) -> JointUnits:
        """The units of a joint of URDF type ``joint_type``."""
        rot = ("rad", "rad/s", "rad/s^2", "N*m", "N*m*s/rad", "N*m/rad", "kg*m^2")
        return cls(*(joint_unit(u, joint_type) for u in rot))


def display_unit(unit: str) -> str:
    """A UDUNITS unit as tables print it: ``N*m*s/rad`` → ``N·m·s/rad``, ``rad/s^2`` → ``rad/s²``."""
    return unit.replace("*", "·").replace("^2", "²").replace("^3", "³")


def joint_units_text(unit: str, joint_types: Sequence[str]) -> str:
    """The unit of a per-joint (or joint-mixing) quantity over joints of ``joint_types``.

    ``unit`` where every joint has it (rotational robots: always), the one
    prismatic unit for an all-prismatic robot, else both, ``"rad, m"``.
    """
    return ", ".join(dict.fromkeys(joint_unit(unit, t) for t in joint_types)) or unit
