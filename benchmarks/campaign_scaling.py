"""Campaign throughput: runs per minute in process (W = 1), on 2 local Dask workers, on an external scheduler.

Usage::

    .venv/bin/python benchmarks/campaign_scaling.py [--runs 32] [--duration 37] [--modes 1 2 external] [--repeat 1]

Each run is planar2 with an unknown 0-5 kg payload under computed torque,
``--duration`` simulated seconds at 1 kHz (37 s: about one wall second per
run on an idle core); the campaign draws ``--runs`` random plants. Modes:

- ``1``: in process (`run_campaign` with one worker);
- ``2``: a dask.distributed `LocalCluster` of 2 single-threaded worker processes;
- ``external``: a real ``dask scheduler`` and two ``dask worker`` processes on
  127.0.0.1, started before the clock starts (as a cluster would be), through
  ``--scheduler``.

Printed per mode:

- end to end: runs / wall time of `run_campaign`, including (for W = 2)
  starting and closing the LocalCluster (on Linux its workers are forked
  from this process and import nothing; spawned ones import robctl first);
- steady state: runs after the first W completions / time between the W-th
  and the last completion (the rate once every worker is busy);
- wall and CPU seconds per run (median; CPU of the executing process).

The speed-up is relative to W = 1; the target is ≥ 1.7× at W = 2 on 2 cores.
The machine's other load shows in the numbers (the load average is printed
before and after): measure on an idle machine for the figure of merit. A
shared virtual machine also changes speed from one minute to the next, so
``--repeat 3`` interleaves the modes (1, 2, external, 1, 2, ...) and prints
each round and the median of each figure over the rounds (the speed-ups of the median line are
ratios of medians).
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from robctl.campaign import plan_campaign, run_campaign
from robctl.spec import spec_from_data


def spec_data(duration: float) -> dict:
    """The benchmark experiment (planar2, payload 0-5 kg, computed torque)."""
    return {
        "name": "campaign_scaling",
        "seed": 1,
        "robot": "planar2",
        "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 5.0]}},
        "nominal": "center",
        "plant": "upper",
        "trajectory": {
            "kind": "sinusoid",
            "offset": [0.0, 0.5],
            "amplitude": [0.8, 0.6],
            "omega": [1.5, 2.0],
            "duration": duration,
        },
        "sensors": {"dt": 0.001, "position_noise": 1e-4},
        "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
    }


def measure(workers: int, scheduler: str | None, runs: int, duration: float, root: Path) -> dict[str, float]:
    """Run one campaign; end-to-end and steady-state runs per minute."""
    loaded = spec_from_data(spec_data(duration), {}, "<benchmark>", None)
    plan = plan_campaign(loaded, root, runs)
    stamps: list[float] = []
    start = time.perf_counter()
    result = run_campaign(
        plan, workers, scheduler, progress=lambda done, total, record: record and stamps.append(time.perf_counter())
    )
    total = time.perf_counter() - start
    bad = [r for r in result.records if r["status"] != "ok"]
    if bad:
        raise SystemExit(f"{len(bad)} runs failed: {bad[0]['error'] or bad[0]['status']}")
    per_run = float(np.median([r["wall_time_s"] for r in result.records]))
    cpu_per_run = float(np.median([r["cpu_time_s"] for r in result.records]))
    w = min(workers, runs)
    steady = (runs - w) / (stamps[-1] - stamps[w - 1]) * 60 if runs > w else float("nan")
    return {"end_to_end": runs / total * 60, "steady": steady, "total_s": total, "run_s": per_run, "cpu_s": cpu_per_run}


class ExternalCluster:
    """A ``dask scheduler`` and ``workers`` ``dask worker`` processes on 127.0.0.1 (free port)."""

    def __init__(self, workers: int) -> None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        self.address = f"tcp://127.0.0.1:{port}"
        env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
        self.procs = [
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "dask",
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(port),
                    "--no-dashboard",
                ],
                **quiet,
            )
        ]
        self.procs += [
            subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "dask",
                    "worker",
                    self.address,
                    "--nworkers",
                    "1",
                    "--nthreads",
                    "1",
                    "--host",
                    "127.0.0.1",
                    "--no-dashboard",
                ],
                **quiet,
            )
            for _ in range(workers)
        ]
        from distributed import Client

        with Client(self.address, timeout="60s") as client:
            client.wait_for_workers(workers, timeout=120)
            client.run(lambda: __import__("robctl.campaign.execute"))  # as a long-lived cluster would have

    def close(self) -> None:
        for proc in self.procs[::-1]:
            proc.terminate()
        for proc in self.procs:
            proc.wait(timeout=60)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=32, help="plants (runs) per campaign")
    parser.add_argument(
        "--duration", type=float, default=37.0, help="simulated seconds per run (37 s: about one wall second per run)"
    )
    parser.add_argument("--modes", nargs="+", default=["1", "2", "external"])
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="rounds of every mode, interleaved (1, 2, external, 1, 2, ...); the median is printed",
    )
    args = parser.parse_args()
    print(
        f"campaign of {args.runs} runs, {args.duration:g} s simulated each (planar2, computed torque, 1 kHz); "
        f"{os.cpu_count()} CPUs, load average {_load()}"
    )
    rounds: list[dict[str, dict[str, float]]] = []
    with tempfile.TemporaryDirectory(prefix="robctl-bench-") as tmp:
        for i in range(args.repeat):
            rows = {}
            for mode in args.modes:
                where = Path(tmp) / f"campaign-{mode}-{i}"
                if mode == "external":
                    cluster = ExternalCluster(2)
                    try:
                        rows["external (2)"] = measure(2, cluster.address, args.runs, args.duration, where)
                    finally:
                        cluster.close()
                else:
                    rows[mode] = measure(int(mode), None, args.runs, args.duration, where)
            rounds.append(rows)
            if args.repeat > 1:
                print_table(f"round {i + 1} (load average {_load()})", rows)
    median = {w: {k: float(np.median([r[w][k] for r in rounds])) for k in rounds[0][w]} for w in rounds[0]}
    print_table("median of the rounds" if args.repeat > 1 else "", median)
    print(f"load average after: {_load()}")


def print_table(title: str, rows: dict[str, dict[str, float]]) -> None:
    """Runs per minute and speed-up over W = 1 (the first mode if W = 1 was not run), one line per mode."""
    base = rows.get("1", next(iter(rows.values())))
    if title:
        print(title)
    print(
        f"{'W':>12} {'runs/min end-to-end':>20} {'speed-up':>9} {'runs/min steady':>16} {'speed-up':>9} "
        f"{'wall s':>7} {'s per run':>10} {'CPU s per run':>14}"
    )
    for w, r in rows.items():
        print(
            f"{w:>12} {r['end_to_end']:>20.1f} {r['end_to_end'] / base['end_to_end']:>8.2f}× "
            f"{r['steady']:>16.1f} {r['steady'] / base['steady']:>8.2f}× {r['total_s']:>7.1f} {r['run_s']:>10.2f} "
            f"{r['cpu_s']:>14.2f}"
        )


def _load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


if __name__ == "__main__":
    main()
