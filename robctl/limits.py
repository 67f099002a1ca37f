"""Caps on the size of one run, checked before anything is allocated.

A run holds its whole time grid in memory: the reference (q, q̇, q̈, q⃛ per
joint), the logged series (robctl.runner.series_layout), band-limited
disturbance noise. `check_run_size` estimates those bytes from the sample
count before `robctl.experiment` allocates the grid, and the integration
work (samples × RK4 substeps) before the simulator starts, and refuses a
run past either cap with one message naming the keys that set it. The caps
are raised with ``--max-memory`` and ``--max-steps`` (`RunLimits`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from .errors import SpecError

DEFAULT_MAX_MEMORY = 2 * 2**30
"""Default memory cap of one run, bytes (a bundled experiment needs under 50 MB)."""

DEFAULT_MAX_STEPS = 10**8
"""Default cap on RK4 steps (samples × substeps) of one run (bundled experiments take under 10⁶)."""

BYTES_PER_VALUE = 8
"""float64."""

BOUND_SERIES = 3
"""Per-joint perturbation series of a bounding controller (true, lower, upper)."""

SIGNAL_ALLOWANCE = 8
"""Per-joint controller signals allowed for, plus as many scalars and one per parameter.

The bundled controllers log at most 6 per-joint signals, 4 scalars and one
parameter estimate (at most one value per robot parameter).
"""

_UNITS = {
    "": 1,
    "b": 1,
    "k": 2**10,
    "kb": 2**10,
    "kib": 2**10,
    "m": 2**20,
    "mb": 2**20,
    "mib": 2**20,
    "g": 2**30,
    "gb": 2**30,
    "gib": 2**30,
    "t": 2**40,
    "tb": 2**40,
    "tib": 2**40,
}
_SIZE = re.compile(r"^\s*([0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]*)\s*$")


@dataclass(frozen=True)
class RunLimits:
    """Caps on one run.

    Attributes
    ----------
    max_memory : int
        Estimated bytes of a run's time-grid arrays (`estimate_run_bytes`).
    max_steps : int
        RK4 integration steps, samples × substeps.
    """

    max_memory: int = DEFAULT_MAX_MEMORY
    max_steps: int = DEFAULT_MAX_STEPS


def parse_size(text: str, option: str = "--max-memory") -> int:
    """Bytes of a size written ``512M``, ``8G``, ``2GiB``, ``1.5e9`` (units are powers of 1024).

    Raises
    ------
    SpecError
        Not a positive size, naming `option`.
    """
    found = _SIZE.match(str(text))
    unit = found.group(2).lower() if found else ""
    if not found or unit not in _UNITS or float(found.group(1)) * _UNITS[unit] < 1:
        raise SpecError(f"expected a positive size like 512M, 8G or 2GiB, got {text!r}", path=option)
    return int(float(found.group(1)) * _UNITS[unit])


def parse_count(text: str, option: str = "--max-steps") -> int:
    """A positive count written ``100000000``, ``1e9`` or ``1_000_000``.

    Raises
    ------
    SpecError
        Not a positive number, naming `option`.
    """
    try:
        value = float(str(text).replace("_", ""))
    except ValueError:
        value = 0.0
    if not value >= 1 or value == float("inf"):
        raise SpecError(f"expected a positive count like 1e9, got {text!r}", path=option)
    return int(value)


def estimate_run_bytes(
    n_samples: int, n_joints: int, n_params: int = 0, motors: bool = False, n_disturbances: int = 0
) -> int:
    """Bytes of a run's arrays on its time grid (an estimate, within the caps' purpose).

    Parameters
    ----------
    n_samples : int
        Controller samples.
    n_joints : int
        Joints n.
    n_params : int
        The robot's parameters p (room for a logged parameter estimate).
    motors : bool
        Motor-driven robot (current and voltage series).
    n_disturbances : int
        Disturbance signals (band-limited noise holds two (N, n) arrays).

    Returns
    -------
    int
        ``8 × n_samples × columns``: time and step time, the reference (4n),
        the 12 logged per-joint series, `BOUND_SERIES` per joint,
        controller signals (`SIGNAL_ALLOWANCE` per joint and as scalars, and
        p), 5 more per joint on a motor-driven robot, 2 per joint and
        disturbance.
    """
    per_joint = 4 + 12 + BOUND_SERIES + SIGNAL_ALLOWANCE + (5 if motors else 0) + 2 * n_disturbances
    columns = 3 + SIGNAL_ALLOWANCE + n_params + per_joint * n_joints
    return BYTES_PER_VALUE * int(n_samples) * columns


def check_run_size(
    n_samples: float,
    substeps: float,
    n_joints: int,
    limits: RunLimits,
    n_params: int = 0,
    motors: bool = False,
    n_disturbances: int = 0,
    path: str = "simulation.duration",
    window: int = 0,
) -> None:
    """Refuse a run whose arrays or integration work exceed `limits`.

    Parameters
    ----------
    n_samples : float
        ``duration / sensors.dt`` (a float: it may be astronomically large).
    substeps : float
        RK4 steps per sample.
    n_joints : int
        Joints n.
    limits : RunLimits
        The caps.
    n_params, motors, n_disturbances
        As for `estimate_run_bytes`.
    path : str
        The key the memory error is attached to (the one that set the sample count).
    window : int
        ``sensors.velocity.window``: the velocity filter holds ``(window, n)``
        float64 differences (allocated whatever the estimator kind).

    Raises
    ------
    SpecError
        Past a cap, saying by how much and which keys (and option) change it.
    """
    window_bytes = BYTES_PER_VALUE * int(window) * int(n_joints)
    if window_bytes > limits.max_memory // 2:  # the filter alone: name its key, not the duration's
        raise SpecError(
            f"a velocity filter of {int(window)} samples needs about {_size(window_bytes)} of memory, "
            f"over half the {_size(limits.max_memory)} cap: use a shorter window (a few samples), or "
            "raise the cap with --max-memory",
            path="sensors.velocity.window",
        )
    need = estimate_run_bytes(min(n_samples, 2**62), n_joints, n_params, motors, n_disturbances) + window_bytes
    if need > limits.max_memory:
        raise SpecError(
            f"{n_samples:.3g} samples need about {_size(need)} of memory, over the "
            f"{_size(limits.max_memory)} cap: shorten simulation.duration (or the trajectory's "
            "duration), raise sensors.dt, or raise the cap with --max-memory",
            path=path,
        )
    steps = float(n_samples) * float(substeps)
    if steps > limits.max_steps:
        raise SpecError(
            f"{n_samples:.3g} samples × {substeps:.3g} substeps = {steps:.3g} RK4 steps, over the "
            f"{limits.max_steps:.3g} cap: lower simulation.substeps, shorten simulation.duration, "
            "or raise the cap with --max-steps",
            path="simulation.substeps",
        )


def check_campaign_size(samples: int | None, sweep_sizes: list[int], n_controllers: int, max_runs: int) -> None:
    """Refuse a campaign of more than ``max_runs`` runs from its counts alone, before any plant or setting is made.

    Parameters
    ----------
    samples : int or None
        ``--samples`` (None: one plant, or the set's vertices, checked where they are drawn).
    sweep_sizes : list of int
        Values of each ``--sweep`` (the settings are their product).
    n_controllers : int
        Controllers of the spec.
    max_runs : int
        The cap (`robctl.campaign.plan.MAX_RUNS`).

    Raises
    ------
    SpecError
        Past the cap, on ``--samples`` if it alone exceeds it, else on ``--sweep``.
    """
    plants = 1 if samples is None else int(samples)
    if plants > max_runs:
        raise SpecError(f"{plants} plants: more than the {max_runs} runs a campaign may have", path="--samples")
    settings = 1
    for size in sweep_sizes:
        settings *= max(1, int(size))
    total = plants * settings * max(1, int(n_controllers))
    if total > max_runs:
        where = f"{plants} plant(s) × " if samples is not None else ""
        raise SpecError(
            f"{where}{settings} sweep setting(s) × {n_controllers} controller(s) = {total} runs: more "
            f"than the {max_runs} a campaign may have",
            path="--sweep" if settings > 1 else "--samples",
        )


_UNIT_NAMES = ("B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB", "ZiB", "YiB")


def format_size(n_bytes: float) -> str:
    """A memory size as people write it: ``512 B``, ``3.2 GiB``, ``4 ZiB``; past YiB, ``2.5e+06 YiB``.

    Examples
    --------
    >>> format_size(3 * 2**30)
    '3 GiB'
    >>> format_size(2**72)
    '4 ZiB'
    """
    value, unit = float(n_bytes), 0
    while value >= 1024 and unit < len(_UNIT_NAMES) - 1:
        value /= 1024
        unit += 1
    return f"{int(value)} B" if unit == 0 else f"{value:.3g} {_UNIT_NAMES[unit]}"


_size = format_size
