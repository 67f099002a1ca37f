"""The ``unmodelled:`` section of a spec: dynamics of the true plant that no controller knows.

Every setting here acts on the true plant only (`robctl.plant.build_plant`):
the nominal model, the uncertainty set and every controller constant ignore
it, and ``plant:`` keeps choosing the plant's rigid-body parameters θ.
Scalar-or-per-joint settings are broadcast to (n,) arrays when the
experiment is built (`robctl.plant.resolve_unmodelled`).
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from ..schema import PerJoint, SpecModel

__all__ = ["DelaySpec", "ElasticSpec", "FrictionSpec", "StribeckSpec", "UnmodelledSpec"]


def _check_sign(value: PerJoint | None, strict: bool) -> PerJoint | None:
    values = value if isinstance(value, list) else [value]
    if value is not None and any((v <= 0) if strict else (v < 0) for v in values):
        raise ValueError("must be positive" if strict else "must be non-negative")
    return value


class DelaySpec(SpecModel):
    """Transport delays of the loop, s (each a multiple of the integration substep).

    They are exact on the integration substep ``sensors.dt / simulation.substeps``:
    without ``simulation.substeps`` the least count (from the default, step
    ≤ 1 ms) that makes each delay a whole number of substeps is chosen; with
    it, a delay that is not a whole number is refused. Before t = 0 the
    actuators apply zero torque and the sensors see the initial state.
    """

    actuation: float = Field(
        0.0, ge=0, le=10.0, description="the torque applied at t is the (saturated) command of t − actuation, s"
    )
    sensing: float = Field(
        0.0,
        ge=0,
        le=10.0,
        description="the position and velocity sensors read at t the state of t − sensing, s "
        "(the torque sensor is not delayed)",
    )


class StribeckSpec(SpecModel):
    """The Stribeck peak: break-away torque above the Coulomb level and its velocity scale."""

    torque: PerJoint = Field(
        description="peak above the Coulomb level at zero velocity, N·m (≥ 0); break-away torque = coulomb + torque"
    )
    velocity: PerJoint = Field(description="Stribeck velocity v_st of exp(−(v/v_st)²), rad/s (> 0)")

    @field_validator("torque")
    @classmethod
    def _non_negative(cls, value: PerJoint) -> PerJoint:
        return _check_sign(value, strict=False)

    @field_validator("velocity")
    @classmethod
    def _positive(cls, value: PerJoint) -> PerJoint:
        return _check_sign(value, strict=True)


class FrictionSpec(SpecModel):
    """Joint friction of the plant only, N·m, smoothed near zero velocity (`robctl.plant.friction`).

    f(v) = (coulomb + stribeck.torque · exp(−(v/stribeck.velocity)²)) · tanh(v / smoothing_velocity)
    + viscous · v, added to the friction of the plant's θ. On an elastic
    plant it acts on the motor side (θ̇).
    """

    coulomb: PerJoint = Field(0.0, description="Coulomb level, N·m (≥ 0)")
    stribeck: StribeckSpec | None = None
    viscous: PerJoint = Field(0.0, description="viscous coefficient, N·m·s/rad (≥ 0)")
    smoothing_velocity: float = Field(
        1e-3,
        gt=0,
        description="v_ε of tanh(v/v_ε): below break-away the joint creeps at |v| ≤ v_ε·atanh(τ/τ_break), rad/s",
    )

    @field_validator("coulomb", "viscous")
    @classmethod
    def _non_negative(cls, value: PerJoint) -> PerJoint:
        return _check_sign(value, strict=False)


class ElasticSpec(SpecModel):
    """Flexible joints (Spong 1987): link q and motor θ coupled by a spring-damper per joint.

    M(q) q̈ + C q̇ + g + f(q̇) = K(θ − q) + D(θ̇ − q̇) + d,
    B θ̈ + K(θ − q) + D(θ̇ − q̇) + f_u(θ̇) = τ. The controller commands τ
    on the motor side and measures the link side (``measure: link``) or the
    motor side (``measure: motor``).
    """

    stiffness: PerJoint = Field(description="K, N·m/rad (> 0)")
    damping: PerJoint = Field(0.0, description="D, N·m·s/rad (≥ 0)")
    motor_inertia: PerJoint = Field(
        description="B, the rotor inertia reflected through the gear, kg·m² (> 0); "
        "it adds to the plant's armature as K → ∞"
    )
    measure: Literal["link", "motor"] = Field("link", description="which side the position/velocity sensors read")

    @field_validator("stiffness", "motor_inertia")
    @classmethod
    def _positive(cls, value: PerJoint) -> PerJoint:
        return _check_sign(value, strict=True)

    @field_validator("damping")
    @classmethod
    def _non_negative(cls, value: PerJoint) -> PerJoint:
        return _check_sign(value, strict=False)


class UnmodelledSpec(SpecModel):
    """What the true plant has and the controllers do not know (DESIGN.md, "The plant is not the model").

    Applied in this order from command to joint: delay, then actuator lag,
    then the plant (rigid or elastic, with extra friction); the sensing
    delay acts on what the sensors read.
    """

    engine: Literal["pinocchio", "mujoco"] = Field(
        "pinocchio",
        description="physics of the plant: Pinocchio RK4, or MuJoCo built from the same URDF "
        "(optional extra robctl[mujoco])",
    )
    delay: DelaySpec = DelaySpec()
    actuator_bandwidth: PerJoint | None = Field(
        None, description="first-order lag of the applied torque, corner frequency per joint, Hz (> 0)"
    )
    friction: FrictionSpec | None = Field(
        None, description="Coulomb–Stribeck–viscous friction of the plant only, N·m (smoothed near v = 0)"
    )
    elastic: ElasticSpec | None = Field(
        None, description="flexible joints (Spong 1987): spring K N·m/rad, damper D N·m·s/rad, motor inertia B kg·m²"
    )

    @field_validator("actuator_bandwidth")
    @classmethod
    def _positive(cls, value: PerJoint | None) -> PerJoint | None:
        return _check_sign(value, strict=True)
