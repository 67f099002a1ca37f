"""The identified set and its checks: containment, the report, the test-end table, the YAML file.

Source: seeds/001_061f90cfaac33ab3.txt (Giusti, Liu, Althoff), §III-C
(eq. (36); the test-end criterion) and §IV-D (safety factor β). Every
containment figure is computed on the set itself, from its predicted
interval (`predicted_interval`), independent of the solver's variables;
a sample with a non-finite torque or bound counts as outside.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .. import __version__
from ..atomic import atomic_write_text
from ..plain import to_plain
from ..robots import Robot
from ..uncertainty import PAYLOAD_GENERATOR, DisturbanceBox, ParameterZonotope, UncertaintySet, uncertainty_to_dict
from .conformance import ConformanceProblem, ConformanceSolution, enforce_containment, solve_conformance
from .data import Samples, regressor_stack
from .highs import highs_version
from .spec import FitOptions
from .stream import CHUNK_SAMPLES, IN_MEMORY_SAMPLES, ChunkedProblem, SampleRows, problem_sums
from .structure import Structure


def identified_set(
    structure: Structure, sol: ConformanceSolution, beta: float, provenance: dict[str, Any]
) -> UncertaintySet:
    """``θ_c = θ0 + G c``, generators ``β·G_j·r_j`` (zero ones dropped), disturbance ``d_c ± β d_r``."""
    center = structure.theta0 + structure.G @ sol.c
    keep = np.flatnonzero(sol.r > 0)
    G = structure.G[:, keep] * (beta * sol.r[keep])
    names = tuple(structure.names[j] for j in keep)
    payload = None
    if PAYLOAD_GENERATOR in names and structure.payload_mid_kg is not None:
        j = structure.names.index(PAYLOAD_GENERATOR)
        payload = structure.payload_mid_kg + _payload_half(structure, j) * sol.c[j]
    zonotope = ParameterZonotope(center, G, names, payload)
    return UncertaintySet(zonotope, DisturbanceBox(sol.d_c.copy(), beta * sol.d_r), provenance, structure.motors)


def _payload_half(structure: Structure, j: int) -> float:
    """kg per unit coefficient of the payload generator (its mass entry)."""
    column = structure.G[:, j]
    return float(column[np.flatnonzero(column)[0]])


def predicted_interval(uset: UncertaintySet, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Torque interval (lower, upper), each (M, n) N·m, of the set at regressors Y (M, n, p).

    ``Y θ_c − d_c ∓ (|Y G|·1 + d_r)`` (sign convention τ = Yθ − d, docs/architecture.md).
    """
    Z = uset.parameters
    mid = Y @ Z.center - uset.disturbance.center
    rad = np.abs(Y @ Z.generators).sum(axis=2) + uset.disturbance.radius
    return mid - rad, mid + rad


def interval_of(
    uset: UncertaintySet, robot: Robot, samples: Samples, prob: ChunkedProblem | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """`predicted_interval` of the set at every sample, (lower, upper) each (M, n) N·m, chunk by chunk.

    Up to `IN_MEMORY_SAMPLES` samples the regressor stack is built whole (as
    before); beyond, `CHUNK_SAMPLES` at a time (from ``prob``'s regressor
    cache where given), so memory stays one chunk's plus the (M, n) result.
    """
    M = samples.m
    if M <= IN_MEMORY_SAMPLES and prob is None:
        return predicted_interval(uset, regressor_stack(robot, samples))
    lower, upper = np.empty((M, robot.n)), np.empty((M, robot.n))
    for start in range(0, M, CHUNK_SAMPLES if prob is None else prob.chunk):
        stop = min(M, start + (CHUNK_SAMPLES if prob is None else prob.chunk))
        Y = (
            prob.regressors(start, stop)
            if prob is not None
            else regressor_stack(
                robot, SampleRows(samples.q[start:stop], samples.dq[start:stop], samples.ddq[start:stop])
            )
        )
        lower[start:stop], upper[start:stop] = _interval_chunk(uset, Y)
    return lower, upper


def _interval_chunk(uset: UncertaintySet, Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`predicted_interval`, with ``Y G`` as a scaled column selection when each generator has one entry.

    Then ``(Y G)_ij = Y_i,row(j) · G_row(j),j`` exactly (one product per entry,
    the rest adds zeros), so the interval is the same as the matrix product's.
    """
    Z = uset.parameters
    G = Z.generators
    nonzero = G != 0
    if G.size == 0 or np.any(nonzero.sum(axis=0) > 1):
        return predicted_interval(uset, Y)
    rows = np.argmax(nonzero, axis=0)
    values = G[rows, np.arange(G.shape[1])]
    mid = Y @ Z.center - uset.disturbance.center
    rad = np.abs(Y[:, :, rows] * values).sum(axis=2) + uset.disturbance.radius
    return mid - rad, mid + rad


def sample_excess(tau: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, float]:
    """Excess of each torque over its interval, N·m (≤ 0 inside), and the tolerance (N·m) of "outside".

    A non-finite torque or bound gives an infinite excess: NaN is never inside.
    Computed with one (M, n) temporary besides the result (long recordings).
    """
    rows = max(1, (1 << 20) // max(1, tau.shape[-1] if tau.ndim else 1))
    largest = 0.0
    for start in range(0, max(1, len(tau)), rows):  # max |τ| over finite torques, a block at a time
        block = np.abs(tau[start : start + rows])
        largest = max(largest, float(np.max(block, where=np.isfinite(block), initial=0.0)))
    tol = 1e-9 * max(1.0, largest)
    with np.errstate(invalid="ignore"):
        excess = np.subtract(lower, tau)
        np.maximum(excess, np.subtract(tau, upper), out=excess)
    excess[np.isnan(excess)] = np.inf
    return excess, tol


def containment(tau: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> dict[str, Any]:
    """Fraction of (sample, joint) pairs inside, samples outside and the largest excess per joint.

    Computed from the torques and the interval, never assumed; NaN counts as outside (`sample_excess`).
    """
    excess, tol = sample_excess(tau, lower, upper)
    outside = excess > tol
    return {
        "samples": int(tau.shape[0]),
        "contained_fraction": float(1.0 - outside.mean()) if outside.size else 1.0,
        "samples_all_joints_inside": float(1.0 - outside.any(axis=1).mean()) if outside.size else 1.0,
        "outside": outside.sum(axis=0).astype(int).tolist(),
        "max_excess": np.maximum(excess.max(axis=0, initial=-np.inf), 0.0).tolist(),
    }


def end_of_testing_table(
    prob: ConformanceProblem | ChunkedProblem, norm: int, levels: int, final: ConformanceSolution
) -> list[dict[str, Any]]:
    """Seed 001 §IV test-end criterion: fit on the first L samples, L = M/2^(levels−1) … M.

    Per L: mean predicted width per joint over *all* M samples, summed
    disturbance radius, and the fraction of all samples the L-fit contains
    (before the safety factor); the bounds have stopped growing when more
    data no longer changes them ("a sufficient number of tests L has been
    conducted if the identification results are the same for all the
    additional tests", §III-C). Nested fits warm-start from the previous
    fit's tight rows. A `ChunkedProblem` is checked chunk by chunk
    (`_chunk_test_end`), with the same tolerances.
    """
    M = prob.shape[0]
    counts = sorted({max(2, int(round(M / 2**i))) for i in range(levels)})
    chunked = isinstance(prob, ChunkedProblem)
    scale = max(1.0, problem_sums(prob)[1] if chunked else float(np.abs(prob.b).max()))
    rows, warm = [], None
    for L in counts:
        sol = final if L == M else solve_conformance(prob.head(L), norm, initial=warm)
        if L != M:
            enforce_containment(prob.head(L), sol)
        if chunked:
            parts = list(prob.map(_chunk_test_end, sol.c, sol.r, sol.d_c, sol.d_r, scale))
            width_sum = np.sum([part[0] for part in parts], axis=0)
            total, inside = sum(part[1] for part in parts), sum(part[2] for part in parts)
            tight = np.concatenate([part[3] for part in parts])
            mean_width, total_mean, fraction = width_sum / M, total / M, inside / (M * prob.shape[1])
        else:
            width = 2.0 * (np.abs(prob.Z) @ sol.r + sol.d_r)
            e = prob.b - prob.Z @ sol.c + sol.d_c
            inside_rows = np.abs(e) <= 0.5 * width + 1e-9 * scale
            tight = (np.abs(np.abs(e) - 0.5 * width) <= 1e-6 * scale).ravel()
            mean_width, total_mean, fraction = width.mean(axis=0), width.sum(axis=1).mean(), inside_rows.mean()
        warm = np.flatnonzero(tight[: L * prob.shape[1]])
        rows.append(
            {
                "samples": L,
                "mean_width": mean_width.tolist(),
                "total_width_mean": float(total_mean),
                "disturbance_radius_sum": float(sol.d_r.sum()),
                "contained_fraction_all": float(fraction),
            }
        )
    return rows


def _chunk_test_end(
    Y: np.ndarray,
    Z: np.ndarray,
    b: np.ndarray,
    c: np.ndarray,
    r: np.ndarray,
    d_c: np.ndarray,
    d_r: np.ndarray,
    scale: float,
) -> tuple[np.ndarray, float, int, np.ndarray]:
    """One chunk's Σ width per joint (n,), Σ total width, rows inside, tight rows (flat mask) for the test end."""
    width = 2.0 * (np.abs(Z) @ r + d_r)
    e = np.abs(b - Z @ c + d_c)
    inside = e <= 0.5 * width + 1e-9 * scale
    tight = np.abs(e - 0.5 * width) <= 1e-6 * scale
    return width.sum(axis=0), float(width.sum()), int(inside.sum()), tight.ravel()


def provenance_of(
    train: Samples, validation: Samples | None, structure: Structure, options: FitOptions, sol: ConformanceSolution
) -> dict[str, Any]:
    """The set's provenance: method, data files (with SHA-256), options and the solver's account."""
    return {
        "method": "robctl identify: reachset conformance, seeds/001_061f90cfaac33ab3.txt §III-C eq. (36)",
        "robctl_version": __version__,
        "created": _dt.datetime.now(_dt.timezone.utc).isoformat(),
        "data": train.files,
        "validation_data": validation.files if validation is not None else [],
        "samples": int(train.m),
        "structure": structure.description,
        "norm": int(options.norm),
        "safety_factor": float(options.safety_factor),
        "objective": float(sol.objective),
        "objective_unit": "N*m (sum of widths)" if options.norm == 1 else "(N*m)^2 (sum of squared widths)",
        "filter": options.filter.model_dump(),
        "stride": int(options.stride),
        "solver": {
            "name": f"HiGHS {highs_version()}",
            "status": sol.status,
            "method": sol.method,
            "rounds": int(sol.rounds),
            "rows": int(sol.rows),
            "total_rows": int(sol.total_rows),
            "time_s": float(sol.solve_time_s),
            "tolerance_adjustment": [float(a) for a in sol.adjustment],
        },
    }


def identification_report(
    robot: Robot,
    structure: Structure,
    sol: ConformanceSolution,
    uset: UncertaintySet,
    options: FitOptions,
    tau: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
) -> dict[str, Any]:
    """The JSON-ready report: identified vs prior intervals, disturbance, containment on (lower, upper)."""
    beta = options.safety_factor
    generators = [_generator_row(robot, structure, j, sol, beta) for j in range(structure.k)]
    d_lo, d_hi = uset.disturbance.center - uset.disturbance.radius, uset.disturbance.center + uset.disturbance.radius
    disturbance = [
        {
            "joint": name,
            "lower": float(d_lo[i]),
            "upper": float(d_hi[i]),
            "prior_lower": _num(structure.d_lower[i]),
            "prior_upper": _num(structure.d_upper[i]),
        }
        for i, name in enumerate(robot.joint_names)
    ]
    warnings = []
    body_mass = uset.parameters.center[: robot.n_body_params].reshape(-1, 10)[:, 0]
    if np.any(body_mass <= 0):
        warnings.append("a body mass of the identified centre is not positive: give a prior (--structure)")
    if sol.identifiable < int(sol.excited.sum()):
        warnings.append(
            f"the data determine {sol.identifiable} combinations of the {int(sol.excited.sum())} "
            "excited generators (base parameters): values along the others are the solver's choice"
        )
    if not sol.excited.all():
        warnings.append(
            f"{int((~sol.excited).sum())} generator(s) not excited by the data: kept at the prior "
            "(zero radius where the prior is unbounded)"
        )
    return {
        "robot": robot.name,
        "joints": robot.joint_names,
        "samples": int(tau.shape[0]),
        "structure": structure.description,
        "norm": options.norm,
        "safety_factor": beta,
        "objective": sol.objective,
        "solver": uset.provenance["solver"],
        "generators": generators,
        "disturbance": disturbance,
        "training": containment(tau, lower, upper),
        "mean_width": (upper - lower).mean(axis=0).tolist(),
        "validation": None,
        "test_end": [],
        "warnings": warnings,
        # a robot with a prismatic joint: each joint's effort unit (N*m, N) for the per-joint tables
        **({"effort_units": [u.effort for u in robot.joint_units]} if "prismatic" in robot.joint_types else {}),
    }


def _num(value: float) -> float | None:
    """JSON-friendly bound: None for an infinite one."""
    return float(value) if np.isfinite(value) else None


def _generator_row(robot: Robot, structure: Structure, j: int, sol: ConformanceSolution, beta: float) -> dict[str, Any]:
    """Identified and prior interval of generator j, in SI units where it has one."""
    lo, hi = sol.c[j] - beta * sol.r[j], sol.c[j] + beta * sol.r[j]
    plo, phi = structure.lower[j], structure.upper[j]
    column = structure.G[:, j]
    nonzero = np.flatnonzero(column)
    name = structure.names[j]
    if name == PAYLOAD_GENERATOR and structure.payload_mid_kg is not None:
        offset, scale, unit, parameter = structure.payload_mid_kg, _payload_half(structure, j), "kg", "payload mass"
    elif nonzero.size == 1:
        i = int(nonzero[0])
        offset, scale = structure.theta0[i], column[i]
        parameter, unit = robot.param_names[i], _unit(robot.param_names[i], robot)
    else:
        offset, scale, unit, parameter = 0.0, 1.0, "coefficient", name
    values = sorted((offset + scale * lo, offset + scale * hi))
    prior = sorted((offset + scale * plo, offset + scale * phi))  # scale ≠ 0: an infinite bound stays infinite
    return {
        "name": name,
        "parameter": parameter,
        "unit": unit,
        "lower": values[0],
        "upper": values[1],
        "prior_lower": _num(prior[0]),
        "prior_upper": _num(prior[1]),
        "excited": bool(sol.excited[j]),
    }


def _unit(param: str, robot: Robot | None = None) -> str:
    """SI unit of a parameter by its name (robctl.robots layout).

    A joint parameter of a prismatic joint is in the joint's units
    (`robctl.units.JointUnits`): armature kg (reflected mass), viscous
    N*s/m, Coulomb N; a revolute joint's kg*m^2, N*m*s/rad, N*m.
    """
    prefix, suffix = param.rsplit(".", 1) if "." in param else ("", param)
    if suffix == "m":
        return "kg"
    if suffix in ("mx", "my", "mz"):
        return "kg*m"
    if robot is not None and suffix in ("armature", "viscous", "coulomb") and prefix in robot.joint_names:
        units = robot.joint_units[robot.joint_names.index(prefix)]
        return {"armature": units.armature, "viscous": units.viscous, "coulomb": units.effort}[suffix]
    return {"viscous": "N*m*s/rad", "coulomb": "N*m"}.get(suffix, "kg*m^2")  # inertias and armature


def check_conformance(uset: UncertaintySet, robot: Robot, samples: Samples, worst: int = 20) -> dict[str, Any]:
    """Which samples fall outside the set's predicted interval, and by how much (``--check``)."""
    lower, upper = interval_of(uset, robot, samples)
    report = containment(samples.tau, lower, upper)
    excess, tol = sample_excess(samples.tau, lower, upper)
    flat = np.argsort(-excess, axis=None)[:worst]
    rows = []
    for f in flat:
        k, i = np.unravel_index(f, excess.shape)
        if excess[k, i] <= tol:
            break
        rows.append(
            {
                "file": samples.files[samples.segment[k]]["file"],
                "t": float(samples.t[k]),
                "joint": robot.joint_names[i],
                "tau": float(samples.tau[k, i]),
                "lower": float(lower[k, i]),
                "upper": float(upper[k, i]),
                "excess": float(excess[k, i]),
            }
        )
    report.update(
        robot=robot.name,
        joints=robot.joint_names,
        files=samples.files,
        worst=rows,
        mean_width=(upper - lower).mean(axis=0).tolist(),
    )
    return report


def write_uncertainty_yaml(uset: UncertaintySet, robot: Robot, path: Path) -> None:
    """Write the set as an uncertainty file (`robctl.uncertainty.uncertainty_to_dict`, with provenance)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.safe_dump(to_plain(uncertainty_to_dict(uset, robot)), sort_keys=False, allow_unicode=True)
    header = "# Identified by robctl identify (reachset conformance, seed 001 §III-C); provenance below.\n"
    atomic_write_text(path, header + text, "identified set")
