"""Numeric kernels shared by the controllers, the bounds and the simulator: one module each.

- `robctl.kernels.friction`: joint friction f(v) into a buffer (`InPlaceFriction`).
- `robctl.kernels.lyapunov`: the PD error model and its Lyapunov matrix P.
- `robctl.kernels.inertia_regressors`: the mass-matrix and Christoffel regressor tensors.
- `robctl.kernels.rk4`: the RK4 stage table and its in-place combination.
- `robctl.kernels.passivity_regressor`: robctl's regressor Y around Pinocchio's regressor calls (compiled).
- `robctl.kernels.zonotope_hull`: the exact hull of Y (θ − θ0) − d and Y θ0 in one pass (compiled).
- `robctl.kernels.tracking_errors`: e, ė and IA-PB's r, q̇_a, q̈_a or IA-ID's y (compiled).
- `robctl.kernels.compiled`: how those three are compiled (numba, cached on disk).

The bounds that use them are `robctl.bounds`.
"""
