"""Applied disturbance signals d(t) added to the plant's joint torque.

The plant obeys M(q)q̈ + C(q, q̇)q̇ + g(q) + f(q̇) = τ + d (docs/architecture.md: τ = Yπ − d).
The signal is evaluated once per controller sample from the sampled true
state and held over the sample interval, so that the logged true
perturbation and the applied one agree. Kinds: ``constant``, ``sinusoid``,
``random`` (band-limited Gaussian noise, seeded) and ``error_polynomial``
(``|d| = c0 + c1‖z‖ + … + c_m‖z‖^m`` along a fixed direction, z = e or
z = [e; ė]: the polynomial-in-the-error unstructured uncertainty of seed
000_3b4f5ed51169e167.txt assumption [A4]). A list of signals is summed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from .broadcast import per_joint
from .schema import PerJoint, SpecModel


class ConstantDisturbance(SpecModel):
    """d = value, N·m."""

    kind: Literal["constant"]
    value: PerJoint


class SinusoidDisturbance(SpecModel):
    """d = amplitude · sin(omega t + phase), N·m."""

    kind: Literal["sinusoid"]
    amplitude: PerJoint
    omega: PerJoint = Field(1.0, description="rad/s")
    phase: PerJoint = 0.0


class RandomDisturbance(SpecModel):
    """Band-limited Gaussian noise: white noise of std ``std`` low-passed at ``bandwidth`` Hz."""

    kind: Literal["random"]
    std: PerJoint = Field(description="standard deviation, N·m")
    bandwidth: float = Field(5.0, gt=0, description="Butterworth cut-off, Hz")


class ErrorPolynomialDisturbance(SpecModel):
    """d = (Σ_i c_i ‖z‖^i) · direction, z = e = q_des − q, or z = [e; ė] with
    ``argument: state`` (the extended error z̄ of seed 000 [A4])."""

    kind: Literal["error_polynomial"]
    coefficients: list[float] = Field(min_length=1, description="c0, c1, …, N·m/rad^i")
    direction: PerJoint = Field(1.0, description="direction (normalised to unit length)")
    argument: Literal["position", "state"] = Field(
        "position", description="‖e‖ (position) or ‖[e; ė]‖ (state, seed 000 [A4])"
    )


DisturbanceSignal = Annotated[
    ConstantDisturbance | SinusoidDisturbance | RandomDisturbance | ErrorPolynomialDisturbance,
    Field(discriminator="kind"),
]


class Disturbance:
    """Evaluates the summed disturbance signals of one run.

    Parameters
    ----------
    signals : list of DisturbanceSignal
    n : int
    dt : float
        Sample time, s (for the random signal's filter).
    n_samples : int
        Samples in the run (the random signal is drawn once, up front).
    rng : numpy.random.Generator
        The run's disturbance stream.
    paths : sequence of str, optional
        The spec key of each signal, for errors (default ``disturbance[i]``).
    """

    def __init__(
        self,
        signals: list,
        n: int,
        dt: float,
        n_samples: int,
        rng: np.random.Generator,
        paths: Sequence[str] | None = None,
    ) -> None:
        self.n = n
        self.out = np.zeros(n)
        self.constant = np.zeros(n)
        self.sinusoids = []
        self.polynomials = []
        self.random = np.zeros((0, n))
        for i, s in enumerate(signals):
            path = f"disturbance[{i}]" if paths is None else paths[i]
            if s.kind == "constant":
                self.constant += per_joint(s.value, n, f"{path}.value")
            elif s.kind == "sinusoid":
                self.sinusoids.append(
                    (per_joint(s.amplitude, n, path), per_joint(s.omega, n, path), per_joint(s.phase, n, path))
                )
            elif s.kind == "random":
                noise = _band_limited(per_joint(s.std, n, path), s.bandwidth, dt, n_samples, rng)
                self.random = noise if self.random.size == 0 else self.random + noise
            else:
                direction = per_joint(s.direction, n, path)
                direction = direction / max(np.linalg.norm(direction), 1e-300)
                self.polynomials.append((np.asarray(s.coefficients, dtype=float), direction, s.argument == "state"))
        self.active = bool(self.sinusoids or self.polynomials or self.random.size or np.any(self.constant))

    def __call__(self, k: int, t: float, e: np.ndarray, de: np.ndarray | None = None) -> np.ndarray:
        """d (n,) N·m at sample k, time t (s), tracking error e (n,) rad and its rate de (n,) rad/s
        (de is used only by ``error_polynomial`` signals with ``argument: state``; None: zero)."""
        out = self.out
        out[:] = self.constant
        for amplitude, omega, phase in self.sinusoids:
            out += amplitude * np.sin(omega * t + phase)
        if self.random.size:
            out += self.random[min(k, len(self.random) - 1)]
        if self.polynomials:
            norm_e2 = float(e.dot(e))
            norm_z = float(np.sqrt(norm_e2 + (0.0 if de is None else float(de.dot(de)))))
            norm_e = float(np.sqrt(norm_e2))
            for coefficients, direction, state in self.polynomials:
                out += np.polynomial.polynomial.polyval(norm_z if state else norm_e, coefficients) * direction
        return out


def _band_limited(std: np.ndarray, bandwidth: float, dt: float, n_samples: int, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise (n_samples, n) low-passed (zero-phase Butterworth), rescaled to ``std``."""
    from scipy.signal import butter, sosfiltfilt

    white = rng.standard_normal((max(n_samples, 16), std.size))
    nyquist = 0.5 / dt
    if bandwidth < nyquist:
        sos = butter(2, bandwidth / nyquist, output="sos")
        white = sosfiltfilt(sos, white, axis=0)
    white /= np.maximum(white.std(axis=0), 1e-300)
    return white[:n_samples] * std
