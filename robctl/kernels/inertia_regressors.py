"""Regressor tensors of the mass matrix and the Christoffel symbols at one configuration.

Everything is linear in robctl's parameter vector θ (robctl/robots.py), so
with the joint-torque regressor Y(q, v, a) (Pinocchio's
``computeJointTorqueRegressor`` for the body columns):

* ``M(q, θ) e_j = [Y(q, 0, e_j) − Y(q, 0, 0)] θ`` (armature included: its
  column of ``diag(a)`` is ``e_j``);
* the Christoffel form Γ(q; u, w) = C(q, u) w, symmetric in (u, w), by
  polarisation of h(v) = C(q, v) v = [Y(q, v, 0) − Y(q, 0, 0)] θ:
  Γ(e_j, e_j) = h(e_j), Γ(e_j, e_k) = ½ (h(e_j + e_k) − h(e_j) − h(e_k)).

Used by the hyperstable constants (robctl.controllers.hyperstable), the
sampled benchmark constants (robctl.offline_bounds) and the inertia
eigenvalue range (robctl.bounds).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..robots import N_BODY_PARAMS


class BodyRegressor:
    """Body-parameter columns (n, n_body) of Y(q, v, a), with its own armature-free Pinocchio workspace.

    Parameters
    ----------
    model : pinocchio.Model
        The robot's model (copied; the copy has no armature).
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model.copy()
        self.n = self.model.nv
        self.nb = N_BODY_PARAMS * (self.model.njoints - 1)  # body-parameter columns
        self.model.armature = np.zeros(self.n)
        self.data = self.model.createData()
        eye = np.eye(self.n)
        self.zero = np.zeros(self.n)
        self.pairs = np.triu_indices(self.n, 1)
        #: Velocities of the Christoffel polarisation: e_j, then e_j + e_k (j < k).
        self.velocities = np.vstack([eye, eye[self.pairs[0]] + eye[self.pairs[1]]])

    def __call__(self, q: np.ndarray, v: np.ndarray, a: np.ndarray) -> np.ndarray:
        """Y_body (n, n_body) at q (rad), v (rad/s), a (rad/s²): a new array (Pinocchio gives (n_body,) for n = 1)."""
        return pin.computeJointTorqueRegressor(self.model, self.data, q, v, a)


def mass_regressor(body: BodyRegressor, q: np.ndarray, gravity: np.ndarray, out: np.ndarray) -> np.ndarray:
    """YM with ``M(q, θ)[:, j] = YM[:, j, :] θ`` into ``out`` (n, n, p), armature included.

    Parameters
    ----------
    body : BodyRegressor
    q : ndarray, shape (n,)
        Configuration, rad.
    gravity : ndarray, shape (n, n_body)
        ``body(q, 0, 0)``, the gravity regressor at q.
    out : ndarray, shape (n, n, p)
        robctl's layout (robctl/robots.py): body columns first, then
        armature, viscous and Coulomb (n each). Written: the body columns and
        the armature entries ``out[j, j, n_body + j] = 1``; the friction
        columns are set to zero.
    """
    n, nb = body.n, body.nb
    out[:, :, nb:] = 0.0
    for j in range(n):
        out[:, j, :nb] = body(q, body.zero, body.velocities[j])
        out[:, j, :nb] -= gravity
        out[j, j, nb + j] = 1.0
    return out


def christoffel_regressor(body: BodyRegressor, q: np.ndarray, gravity: np.ndarray, out: np.ndarray) -> np.ndarray:
    """YC with ``Γ(q; e_j, e_k)_i = YC[i, j, k, :n_body] θ_body`` into ``out`` (n, n, n, ≥ n_body).

    By polarisation of h(v) = C(q, v) v (module docstring); symmetric in
    (j, k). ``body``, ``q`` and ``gravity`` as for `mass_regressor`; ``out``
    has shape (n, n, n, m), m ≥ n_body, and only its body columns
    ``out[..., :n_body]`` are written.
    """
    n, nb = body.n, body.nb
    j, k = body.pairs
    h = np.empty((len(body.velocities), n, nb))
    for m, v in enumerate(body.velocities):
        h[m] = body(q, v, body.zero)
    h -= gravity
    diag, mixed = h[:n], h[n:]
    mixed -= diag[j]
    mixed -= diag[k]
    mixed *= 0.5
    idx = np.arange(n)
    out[:, idx, idx, :nb] = np.moveaxis(diag, 0, 1)
    out[:, j, k, :nb] = np.moveaxis(mixed, 0, 1)
    out[:, k, j, :nb] = np.moveaxis(mixed, 0, 1)
    return out
