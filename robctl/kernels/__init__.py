"""Numeric kernels shared by the controllers, the bounds and the simulator: one module each.

- `robctl.kernels.friction`: joint friction f(v) into a buffer (`InPlaceFriction`).
- `robctl.kernels.lyapunov`: the PD error model and its Lyapunov matrix P.
- `robctl.kernels.inertia_regressors`: the mass-matrix and Christoffel regressor tensors.
- `robctl.kernels.rk4`: the RK4 stage table and its in-place combination.

The passivity regressor and the exact hull live with the bounds (`robctl.bounds`).
"""
