"""Speed of `robctl identify`: at the size of seed 001 §IV, and on long 1 kHz recordings.

``--mode seed`` (default): L = 22254 samples × 6 joints, the paper's size.
Data: robctl simulations of ``ur5`` (computed torque tracking a random
Fourier excitation, 4 ms sampling, 1e-5 rad encoder, 0.05 N·m torque noise,
a 0.3 N·m sinusoidal disturbance, friction and armature in the plant) with
five payloads 0…3 kg, processed as `robctl identify` does (zero-phase
Butterworth at 10 Hz) and cut to the first 22254 samples. Structure: a box
over all 78 parameters of the robot (the default of `robctl identify`).
Printed: data preparation time, the LP (norm 1) and QP (norm 2) by
constraint generation, and the full LP (all 2·L·n rows at once) — capped by
``--full-cap`` seconds, with the full-LP times of smaller problems for the
trend.

``--mode scale --durations 200 1000 3600``: the box-structure LP fit
(`robctl.identification.identify`, norm 1, no test-end table) of 200 s, 1,000 s
and 3,600 s of 1 kHz 6-DoF data, each in its own process, printing wall
time, the solver's account and the peak resident memory of that process
(``resource.getrusage``, which includes the samples themselves) and the
CPU time of the fit (wall time on a shared machine is larger). The data
are made cheaply but realistically: five 40 s laps of the same ``ur5``
set-up at 1 kHz (payloads 0, 0.75, 1.5, 2.25, 3 kg, each its own Fourier
excitation seed), simulated once and kept, filtered, in ``--cache`` (default:
a directory under the system's temporary directory; ≈ 20 s to make), are
the first 196 k samples (≈ 200 s, as measured); a longer recording repeats
those laps in turn, each repetition with fresh white torque noise (σ
``--noise`` N·m, default 0.02, seeded), so that every repetition brings new
extreme samples to the conformance LP. A recording longer than
`robctl.identification.stream.IN_MEMORY_SAMPLES` samples is fitted chunk by chunk
(`robctl.identification.stream`, regressors cached on disk for the passes);
``--reference`` also solves the 200 s problem whole (the pre-issue-21 way,
≈ 4.6 GB) and prints the relative difference of the objectives.

Run: ``.venv/bin/python benchmarks/identify_speed.py [--mode scale]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import robctl.identification as ident
from robctl.robots import load_robot
from robctl.runner import run_loaded
from robctl.spec import spec_from_data

L_PAPER = 22254
PAYLOADS_KG = (0.0, 0.75, 1.5, 2.25, 3.0)


def collect(out_dir: Path) -> list[Path]:
    """One 20 s lap per payload; the run files."""
    paths = []
    for i, payload in enumerate(PAYLOADS_KG):
        data = {
            "name": f"identify-bench-{i}",
            "seed": 10 + i,
            "robot": "ur5",
            "uncertainty": {
                "payload": {"link": "tool", "mass": [0.0, 3.0]},
                "friction": {"armature": [0.27, 0.33], "viscous": [[1.8, 2.2]] * 3 + [[0.9, 1.1]] * 3},
            },
            "plant": {"payload": payload},
            "disturbance": {"kind": "sinusoid", "amplitude": 0.3, "omega": 2.0},
            "trajectory": {
                "kind": "fourier",
                "base_frequency": 0.05,
                "harmonics": 4,
                "seed": 7,
                "amplitude": [0.9, 0.5, 0.7, 0.8, 0.8, 1.0],
                "offset": [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0],
            },
            "sensors": {"dt": 0.004, "quantization": 1e-5, "torque_noise": 0.05},
            "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
        }
        loaded = spec_from_data(data, None, "<bench>", None)
        (result,) = run_loaded(loaded, out_dir=out_dir)
        paths.append(result.path)
    return paths


def timed(label: str, func, *args, **kwargs):
    t0 = time.perf_counter()
    out = func(*args, **kwargs)
    elapsed = time.perf_counter() - t0
    print(f"{label:<44s} {elapsed:8.2f} s")
    return out, elapsed


def main_seed(args: argparse.Namespace) -> None:
    """The seed-size benchmark (``--mode seed``)."""
    robot = load_robot("ur5")
    structure = ident.box_structure(robot)
    with tempfile.TemporaryDirectory() as tmp:
        paths, t_sim = timed("simulate 5 payloads × 20 s (data, not timed)", collect, Path(tmp))
        filt = ident.DerivativeFilter(cutoff_hz=10.0)
        samples, t_filter = timed("load + zero-phase filter", ident.prepare_samples, paths, robot, filt)
    samples = samples.head(L_PAPER)
    Y, t_reg = timed(f"regressor at {samples.m} samples", ident.regressor_stack, robot, samples)
    prob, t_build = timed("problem (Y G, τ − Y θ0)", ident.build_problem, Y, samples.tau, structure)
    M, n, k = prob.shape
    print(f"problem: {M} samples × {n} joints, {k} generators, {2 * M * n} two-sided rows, {2 * k + 2 * n} variables")
    lp, t_lp = timed("LP (norm 1), constraint generation", ident.solve_conformance, prob, 1)
    print(
        f"    {lp.status}, {lp.rounds} rounds, {lp.rows} rows used, objective {lp.objective:.6e} N·m, "
        f"{int(lp.excited.sum())} excited generators, {lp.identifiable} identifiable directions"
    )
    qp, t_qp = timed("QP (norm 2), constraint generation", ident.solve_conformance, prob, 2)
    print(f"    {qp.status}, {qp.rounds} rounds, {qp.rows} rows used, objective {qp.objective:.6e} (N·m)²")
    prep = t_filter + t_reg + t_build
    print(f"identify total (prepare + LP): {prep + t_lp:.2f} s   (target < 30 s)")
    if args.skip_full:
        return
    for size in (1000, 2000, 4000):
        sub = prob.head(size)
        full, t_full = timed(f"full LP at {size} samples (for the trend)", ident.solve_conformance, sub, 1, "full")
        cg = ident.solve_conformance(sub, 1)
        print(
            f"    full {full.objective:.9e}, generation {cg.objective:.9e}, "
            f"relative difference {abs(full.objective - cg.objective) / full.objective:.1e}"
        )
    full, t_full = timed(
        f"full LP at {M} samples (cap {args.full_cap:g} s)",
        ident.solve_conformance,
        prob,
        1,
        "full",
        time_limit_s=args.full_cap,
    )
    if full.status == "Optimal":
        print(
            f"    Optimal, objective {full.objective:.9e}; relative difference to generation "
            f"{abs(full.objective - lp.objective) / full.objective:.1e}; speed-up {t_full / t_lp:.0f}×"
        )
    else:
        print(
            f"    stopped: {full.status} after {t_full:.0f} s (the full LP takes longer than the cap; "
            f"constraint generation solved it in {t_lp:.2f} s)"
        )


LAP_S = 40.0
"""Duration of one simulated lap, s (``--mode scale``)."""
RATE_HZ = 1000.0


def lap_spec(i: int, payload: float) -> dict:
    """Lap i of the scale benchmark: the seed-mode set-up at 1 kHz, LAP_S long, its own excitation seed."""
    return {
        "name": f"identify-scale-{i}",
        "seed": 20 + i,
        "robot": "ur5",
        "uncertainty": {
            "payload": {"link": "tool", "mass": [0.0, 3.0]},
            "friction": {"armature": [0.27, 0.33], "viscous": [[1.8, 2.2]] * 3 + [[0.9, 1.1]] * 3},
        },
        "plant": {"payload": payload},
        "disturbance": {"kind": "sinusoid", "amplitude": 0.3, "omega": 2.0},
        "trajectory": {
            "kind": "fourier",
            "base_frequency": 1.0 / LAP_S,
            "harmonics": 5,
            "seed": 7 + i,
            "amplitude": [0.9, 0.5, 0.7, 0.8, 0.8, 1.0],
            "offset": [0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0.0],
        },
        "sensors": {"dt": 1.0 / RATE_HZ, "quantization": 1e-5, "torque_noise": 0.05},
        "simulation": {"duration": LAP_S},
        "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
    }


def make_laps(cache: Path) -> list[Path]:
    """The five laps, simulated and filtered once: ``lap-i.npz`` (t, q, dq, ddq, tau) in ``cache``."""
    cache.mkdir(parents=True, exist_ok=True)
    laps = [cache / f"lap-{i}.npz" for i in range(len(PAYLOADS_KG))]
    if all(path.exists() for path in laps):
        return laps
    robot = load_robot("ur5")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i, (payload, path) in enumerate(zip(PAYLOADS_KG, laps)):
            loaded = spec_from_data(lap_spec(i, payload), None, "<bench>", None)
            (result,) = run_loaded(loaded, out_dir=Path(tmp))
            s = ident.prepare_samples([result.path], robot, ident.DerivativeFilter(cutoff_hz=10.0))
            np.savez(path, t=s.t, q=s.q, dq=s.dq, ddq=s.ddq, tau=s.tau)
    print(
        f"made {len(laps)} laps of {LAP_S:g} s at {RATE_HZ:g} Hz in {time.perf_counter() - t0:.1f} s (kept in {cache})",
        flush=True,
    )
    return laps


def long_samples(laps: list[Path], duration_s: float, noise: float) -> ident.Samples:
    """``duration_s`` of samples: the laps in turn, repetitions after the first with fresh torque noise.

    Filled into arrays allocated once (the samples are part of the measured memory; no second copy).
    """
    data = [dict(np.load(path)) for path in laps]
    target = round(duration_s * sum(d["t"].size for d in data) / (len(data) * LAP_S))
    n = data[0]["q"].shape[1]
    t, segment = np.empty(target), np.empty(target, dtype=int)
    q, dq, ddq, tau = (np.empty((target, n)) for _ in range(4))
    rng = np.random.default_rng(2026)
    files, total, j = [], 0, 0
    while total < target:
        d = data[j % len(data)]
        take = min(d["t"].size, target - total)
        part = slice(total, total + take)
        t[part], q[part], dq[part], ddq[part] = d["t"][:take], d["q"][:take], d["dq"][:take], d["ddq"][:take]
        tau[part] = d["tau"][:take]
        if j >= len(data):
            tau[part] += rng.normal(0.0, noise, (take, n))
        segment[part] = j
        files.append({"file": f"lap-{j % len(data)}-repeat-{j // len(data)}", "sha256": "", "samples": take})
        total, j = total + take, j + 1
    return ident.Samples(t, q, dq, ddq, tau, segment, files)


def run_one(laps: list[Path], duration_s: float, noise: float, reference: bool) -> dict:
    """One scale measurement, in this process: the fit's wall time, solver account and peak RSS."""
    robot = load_robot("ur5")
    samples = long_samples(laps, duration_s, noise)
    options = ident.FitOptions(structure="box", norm=1, test_end_levels=0)
    structure = ident.box_structure(robot)
    t0, cpu0 = time.perf_counter(), time.process_time()
    result = ident.identify(robot, samples, structure, options)
    elapsed, cpu = time.perf_counter() - t0, time.process_time() - cpu0
    sol = result.solution
    out = {
        "duration_s": duration_s,
        "samples": samples.m,
        "time_s": elapsed,
        "cpu_s": cpu,
        "objective": sol.objective,
        "rounds": sol.rounds,
        "passes": sol.passes,
        "rows": sol.rows,
        "status": sol.status,
        "solve_time_s": sol.solve_time_s,
        "training_containment": result.report["training"]["contained_fraction"],
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    if reference:
        t0 = time.perf_counter()
        prob = ident.build_problem(ident.regressor_stack(robot, samples), samples.tau, structure)
        whole = ident.solve_conformance(prob, 1)
        out.update(
            reference_objective=whole.objective,
            reference_time_s=time.perf_counter() - t0,
            relative_difference=abs(whole.objective - sol.objective) / whole.objective,
            reference_peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
        )
    return out


def main_scale(args: argparse.Namespace) -> None:
    """The long-recording benchmark (``--mode scale``): one child process per duration."""
    make_laps(Path(args.cache))
    print(f"load: {Path('/proc/loadavg').read_text().split()[:3]} (1, 5, 15 min)")
    print(
        f"{'duration':>9s} {'samples':>9s} {'time':>8s} {'CPU':>8s} {'peak RSS':>9s} {'rounds':>6s} {'passes':>6s} "
        f"{'rows':>6s}  objective"
    )
    for duration in args.durations:
        command = [
            sys.executable,
            __file__,
            "--one",
            str(duration),
            "--cache",
            str(args.cache),
            "--noise",
            str(args.noise),
        ] + (["--reference"] if args.reference and duration <= 200 else [])
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            print(done.stderr)
            raise SystemExit(done.returncode)
        row = json.loads(done.stdout.strip().splitlines()[-1])
        print(
            f"{row['duration_s']:8.0f}s {row['samples']:9d} {row['time_s']:7.1f}s {row['cpu_s']:7.1f}s "
            f"{row['peak_rss_mb']:7.0f}MB "
            f"{row['rounds']:6d} {row['passes']:6d} {row['rows']:6d}  {row['objective']:.15e} N·m ({row['status']}, training "
            f"containment {row['training_containment']:.4%})",
            flush=True,
        )
        if "reference_objective" in row:
            print(
                f"{'':9s} whole problem (pre-issue-21): objective {row['reference_objective']:.15e} N·m, "
                f"{row['reference_time_s']:.1f} s, peak RSS {row['reference_peak_rss_mb']:.0f} MB; relative "
                f"difference {row['relative_difference']:.1e}"
            )
    print(f"load: {Path('/proc/loadavg').read_text().split()[:3]} (1, 5, 15 min)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mode", choices=("seed", "scale"), default="seed")
    parser.add_argument("--full-cap", type=float, default=120.0, help="seed: time limit of the full LP, s")
    parser.add_argument("--skip-full", action="store_true", help="seed: skip the full-LP comparison")
    parser.add_argument(
        "--durations", type=float, nargs="+", default=[200.0, 1000.0, 3600.0], help="scale: recording lengths, s"
    )
    parser.add_argument(
        "--cache",
        default=str(Path(tempfile.gettempdir()) / "robctl-identify-scale"),
        help="scale: where the simulated laps are kept",
    )
    parser.add_argument("--noise", type=float, default=0.02, help="scale: torque noise of repetitions, N·m")
    parser.add_argument(
        "--reference",
        action="store_true",
        help="scale: also solve the ≤ 200 s problem whole and compare the objectives",
    )
    parser.add_argument("--one", type=float, help=argparse.SUPPRESS)  # a child process of --mode scale
    args = parser.parse_args()
    if args.one is not None:
        laps = [Path(args.cache) / f"lap-{i}.npz" for i in range(len(PAYLOADS_KG))]
        print(json.dumps(run_one(laps, args.one, args.noise, args.reference)))
    elif args.mode == "scale":
        main_scale(args)
    else:
        main_seed(args)


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
