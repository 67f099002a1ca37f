"""Shared helpers of the test modules: small specs, robots, printed-law states, identification data, process waits.

Test modules import from here (``from tests.helpers import small_spec``) and
never from one another; fixtures and hooks live in the ``conftest.py`` files.
The independent reference implementations of the control laws are in
`tests.law_reference`.
"""

from __future__ import annotations

import base64
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from html.parser import HTMLParser
from pathlib import Path
from typing import TypeVar

import numpy as np
import yaml

from robctl.controllers import REGISTRY

#: The repository root (robots/, experiments/, examples/, tests/data/ below it).
ROOT = Path(__file__).resolve().parents[1]

T = TypeVar("T")


# -- specs and robots ---------------------------------------------------------------------------


def small_spec(**overrides) -> dict:
    """A short planar2 experiment (0.5 s at 1 kHz) as a dict; top-level keys overridable."""
    spec = {
        "name": "small",
        "seed": 3,
        "robot": "planar2",
        "uncertainty": {"payload": {"link": "tool", "mass": [0.0, 5.0]}},
        "nominal": "center",
        "plant": "upper",
        "trajectory": {"kind": "sinusoid", "amplitude": [0.5, 0.4], "omega": [2.0, 3.0], "duration": 0.5},
        "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
    }
    spec.update(overrides)
    return spec


def motor_planar2(tmp_path: Path) -> Path:
    """planar2 with a geared brushed DC motor per joint (a two-joint RLED robot)."""
    urdf = tmp_path / "motor2.urdf"
    shutil.copy(ROOT / "robots" / "planar2.urdf", urdf)
    side = yaml.safe_load((ROOT / "robots" / "planar2.yaml").read_text())
    side["joints"] = {
        "joint1": {"viscous": 0.5, "coulomb": 0.2, "armature": 0.05},
        "joint2": {"viscous": 0.3, "coulomb": 0.1, "armature": 0.02},
    }
    side["motors"] = {
        "joint1": {"R": 2.0, "L": 0.02, "K_B": 0.1, "K_T": 0.1, "gear_ratio": 50.0},
        "joint2": {"R": 3.0, "L": 0.03, "K_B": 0.08, "K_T": 0.09, "gear_ratio": 30.0},
    }
    side["uncertainty"] = {"payload": {"link": "tool", "mass": [0.0, 2.0]}, "scale": 0.05, "motors": {"scale": 0.1}}
    urdf.with_suffix(".yaml").write_text(yaml.safe_dump(side))
    return urdf


# -- controllers --------------------------------------------------------------------------------

#: Every registered controller kind, sorted.
KINDS = sorted(REGISTRY)


def robot_for(kind: str) -> str:
    """The natural small robot of a controller kind."""
    from robctl import contract

    return contract.natural_robot(REGISTRY[kind])


def small_params(cls):
    """Default parameters, with few offline samples where the controller samples."""
    fields = cls.Params.model_fields
    return cls.Params(**({"samples": 300} if "samples" in fields else {}))


# -- printed-law states (tests/controllers/test_printed_laws.py and the law-detail tests) -------

UNCERTAINTY = {
    "payload": {"link": "tool", "mass": [0.0, 5.0]},
    "friction": {"viscous": [0.1, 0.3], "coulomb": [0.05, 0.2], "armature": [0.01, 0.02]},
    "disturbance": {"bound": [0.5, 0.3], "center": [0.1, -0.2]},
}

# (q, q̇) measured, (q_d, q̇_d, q̈_d, q⃛_d) desired: away from rest, both joints moving, errors of both signs
STATES = [
    ([0.3, -0.7], [0.4, -1.1], [0.25, -0.6], [0.9, -0.5], [-1.3, 2.1], [0.7, -0.4]),
    ([-1.2, 2.0], [-0.05, 0.02], [-1.0, 2.3], [0.3, 0.6], [0.8, -0.2], [-1.5, 0.3]),
]


def spec_for(ctrl: dict, nominal="lower", uncertainty=UNCERTAINTY, **overrides) -> dict:
    """planar2 with payload, friction, armature and disturbance uncertainty; nominal off-centre."""
    return small_spec(uncertainty=uncertainty, nominal=nominal, controller=ctrl, **overrides)


def close(actual, expected) -> None:
    np.testing.assert_allclose(actual, expected, rtol=1e-10, atol=1e-10)


def arrays(state):
    return [np.asarray(x, float) for x in state]


RLED_UNCERTAINTY = {
    "payload": {"link": "load", "mass": [0.0, 0.2]},
    "friction": {"viscous": [0.01, 0.025], "armature": [1.3e-3, 1.95e-3]},
    "motors": {"R": [4.0, 6.0], "L": [0.02, 0.03], "K_B": [0.81, 0.99], "K_T": [0.81, 0.99]},
}
RLED_STATES = [
    ([1.1], [0.0], [1.0], [0.8], [-0.5], [-0.9], [0.7]),  # q, dq, q_d, q̇_d, q̈_d, q⃛_d, I
    ([1.25], [0.0], [1.2], [0.6], [-0.9], [-0.6], [1.4]),
]


def rled_spec(ctrl: dict) -> dict:
    return small_spec(
        robot="rled1",
        uncertainty=RLED_UNCERTAINTY,
        nominal="center",
        plant="upper",
        trajectory={"kind": "sinusoid", "offset": 1.0, "amplitude": 1.0, "omega": 1.0, "duration": 0.5},
        controller=ctrl,
    )


# -- identification -----------------------------------------------------------------------------

TRUE_PAYLOAD_KG = (1.0, 3.0)
PRIOR = {"payload": {"link": "tool", "mass": [0.0, 5.0]}}


def identification_spec() -> dict:
    """planar2; plants with payloads drawn in [1, 3] kg (both ends included), torque and encoder noise."""
    return {
        "name": "ident",
        "seed": 3,
        "robot": "planar2",
        "uncertainty": {"payload": {"link": "tool", "mass": list(TRUE_PAYLOAD_KG)}},
        "nominal": "center",
        "plant": {"payload": 2.5},
        "trajectory": {
            "kind": "sinusoid",
            "offset": [0.0, 0.5],
            "amplitude": [0.3, 0.3],
            "omega": [1.5, 2.0],
            "duration": 1.0,
        },
        "sensors": {"dt": 0.004, "torque_noise": 0.05, "position_noise": 1e-5},
        "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
        "identification": {
            "excitation": {
                "kind": "fourier",
                "base_frequency": 0.25,
                "harmonics": 4,
                "amplitude": [0.8, 0.8],
                "offset": [0.0, 0.3],
                "seed": 2,
            },
            "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
            "plants": [{"payload": 1.0}, {"payload": 3.0}, "random", "random"],
            "validation_plants": 3,
            "fit": {"structure": PRIOR, "norm": 1},
        },
    }


def synthetic_csv(
    path: Path, payload_kg: float, rows: int = 1500, n_q: int = 2, n_tau: int = 2, noise: float = 0.02
) -> Path:
    """t, q1, q2, tau1, tau2 of planar2 carrying a payload (inverse dynamics + noise), 250 Hz."""
    from robctl.robots import load_robot
    from robctl.uncertainty import point_mass_parameters

    robot = load_robot("planar2")
    theta = robot.theta_urdf.copy()
    theta[robot.body_slice("tool")] += point_mass_parameters(payload_kg, robot.link_placement("tool").translation)
    dyn, rng = robot.dynamics(theta), np.random.default_rng(0)
    t = np.arange(rows) * 0.004
    q = np.c_[0.8 * np.sin(1.1 * t), 0.3 + 0.7 * np.sin(1.7 * t + 1)]
    dq = np.c_[0.88 * np.cos(1.1 * t), 1.19 * np.cos(1.7 * t + 1)]
    ddq = np.c_[-0.968 * np.sin(1.1 * t), -2.023 * np.sin(1.7 * t + 1)]
    tau = np.array([dyn.inverse_dynamics(*x) for x in zip(q, dq, ddq)]) + rng.normal(0, noise, (rows, 2))
    header = ["t", *[f"q{i + 1}" for i in range(n_q)], *[f"tau{i + 1}" for i in range(n_tau)]]
    columns = [t, *[q[:, i % 2] for i in range(n_q)], *[tau[:, i % 2] for i in range(n_tau)]]
    with path.open("w") as f:
        f.write(",".join(header) + "\n")
        np.savetxt(f, np.column_stack(columns), delimiter=",")
    return path


def refused(cli, *args) -> str:
    """Run ``robctl identify ARGS``; assert exit 2 and a one-line message; return it."""
    result = cli("identify", *args)
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.exit_code == 2, result.stderr
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    return lines[0]


# -- hostile inputs ---------------------------------------------------------------------------


def alias_bomb(levels: int = 9) -> str:
    """The billion-laughs document: ``levels`` anchors, each nine aliases of the previous (a few hundred bytes)."""
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 9)}]")
    return "\n".join(lines) + "\n"


# -- plots --------------------------------------------------------------------------------------


def bounding_run(path: Path, n: int = 2, rows: int = 800) -> Path:
    """A run file of a (synthetic) bounding controller: the true perturbation inside a band, mostly."""
    from robctl.runlog import RunWriter, Series

    t = np.arange(rows) * 1e-3
    true = np.column_stack([np.sin(2 * np.pi * (j + 1) * t) for j in range(n)])
    true[400:410, 0] = 3.0  # a few samples outside the bound
    layout = {
        "time": Series((), "s"),
        "q": Series((n,), "rad"),
        "q_des": Series((n,), "rad"),
        "tau": Series((n,), "N*m"),
        "perturbation/true": Series((n,), "N*m"),
        "perturbation/lower": Series((n,), "N*m"),
        "perturbation/upper": Series((n,), "N*m"),
    }
    attrs = {
        "controller": "ia_pb",
        "spec_name": "synthetic",
        "robot": "planar2",
        "n_joints": n,
        "joint_names": [f"joint{j + 1}" for j in range(n)],
        "plant_sha256": "p",
        "reference_sha256": "r",
    }
    writer = RunWriter(path, rows, layout, attrs, {})
    b = writer.buffers
    b["time"][:] = t
    b["q_des"][:] = np.sin(t)[:, None]
    b["q"][:] = b["q_des"] - 0.01 * np.exp(-5 * t)[:, None]
    b["tau"][:] = 10 * np.cos(t)[:, None]
    b["perturbation/true"][:] = true
    b["perturbation/lower"][:] = true - 0.5 - 0.3 * np.abs(np.cos(5 * t))[:, None]
    b["perturbation/upper"][:] = true + 0.5 + 0.2 * np.abs(np.sin(3 * t))[:, None]
    b["perturbation/lower"][400:410, 0] = -1.0
    b["perturbation/upper"][400:410, 0] = 1.0
    return writer.finish("ok", rows, {}, {"status": "ok", "rms_error_rad": 0.01})


# -- real processes: wait on events, not on sleeps ----------------------------------------------

#: Generous: the machine is shared; the wait ends as soon as the event happens.
DEADLINE_S = 300.0


def wait_for(event: Callable[[], T], what: str, proc=None, timeout: float = DEADLINE_S) -> T:
    """Poll ``event()`` until it returns a truthy value; fail naming ``what`` (or if ``proc`` exits first)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        value = event()
        if value:
            return value
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"the process exited ({proc.returncode}) before {what}")
        time.sleep(0.02)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


def partial_rows(path: Path) -> int:
    """Rows of ``time`` flushed into a run file that another process is writing (0 if not readable yet).

    Opened without HDF5 file locking (the writer holds the lock); the writer
    flushes whole blocks, so a read between two flushes is consistent, and a
    read that races one is retried by the caller.
    """
    import h5py

    try:
        with h5py.File(path, "r", locking=False) as f:
            return int(f["time"].shape[0])
    except (OSError, KeyError):
        return 0


# -- HTML reports ---------------------------------------------------------------------

EXTERNAL = re.compile(r"(?i)\b(?:https?|ftp|wss?):|(?:src|href|url)\s*[=(]\s*[\"']?\s*//|@import")
"""A network reference: a scheme, a protocol-relative link, a CSS import."""


class Page(HTMLParser):
    """The parts of a page the tests look at: tables (rows of (text, class)), images, links, details."""

    def __init__(self, text: str) -> None:
        super().__init__()
        self.tables: list[list[list[tuple[str, str]]]] = []
        self.images: list[str] = []
        self.links: list[str] = []
        self.details: list[str] = []
        self._cell: list[str] | None = None
        self._cls = ""
        self._in_details = 0
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append([])
        elif tag == "tr":
            self.tables[-1].append([])
        elif tag in ("td", "th"):
            self._cell, self._cls = [], a.get("class") or ""
        elif tag == "img":
            self.images.append(a.get("src", ""))
        elif tag == "a":
            self.links.append(a.get("href", ""))
        elif tag == "details":
            self._in_details += 1
            self.details.append("")

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self.tables[-1][-1].append(("".join(self._cell).strip(), self._cls))
            self._cell = None
        elif tag == "details":
            self._in_details -= 1

    def handle_data(self, data):
        if self._cell is not None:
            self._cell.append(data)
        if self._in_details:
            self.details[-1] += data

    def table_with(self, *headers: str) -> list[list[tuple[str, str]]]:
        """The first table whose header row starts with ``headers``."""
        for t in self.tables:
            if t and [text for text, _ in t[0][: len(headers)]] == list(headers):
                return t
        raise AssertionError(f"no table with headers {headers}")

    def table_having(self, header: str) -> list[list[tuple[str, str]]]:
        """The first table with a column ``header``."""
        return next(t for t in self.tables if t and header in [text for text, _ in t[0]])


def check_self_contained(text: str, page: Page, out: Path, min_figures: int = 2) -> None:
    assert not EXTERNAL.search(text), EXTERNAL.search(text).group(0)
    figures = [src for src in page.images if src.startswith("data:image/png;base64,")]
    assert len(figures) >= min_figures and len(figures) == len(page.images)
    for src in figures:
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    for href in page.links:  # relative links to files that exist
        assert not href.startswith("/") and (out.parent / href).exists(), href


# -- synthetic run files (plot and report tests) -------------------------------------------


def synthetic_run(path, series, status="ok", summary=None, joint_names=None, controller="ctl", attrs=None):
    """A run file with the given series ({name: (N, n) array}; "time" (N,)), for the plot tests."""
    from robctl.plots import load_for_plot
    from robctl.runlog import RunWriter, Series

    t = series["time"]
    n = series["q"].shape[1]
    units = {"time": "s", "q": "rad", "q_des": "rad", "tau": "N*m", "saturated": "1"}
    layout = {
        name: Series(
            () if name == "time" else (np.shape(a)[1],),
            units.get(name, "N*m"),
            *(("bool",) if name == "saturated" else ()),
        )
        for name, a in series.items()
    }
    head = {
        "controller": controller,
        "spec_name": "synthetic",
        "robot": "synthetic",
        "n_joints": n,
        "joint_names": joint_names or [f"joint{j + 1}" for j in range(n)],
        "plant_sha256": "p",
        "reference_sha256": "r",
        **(attrs or {}),
    }
    writer = RunWriter(path, len(t), layout, head, {})
    for name, values in series.items():
        writer.buffers[name][:] = values
    return load_for_plot(writer.finish(status, len(t), {}, {"status": status, **(summary or {})}))


def smooth_series(rows=800, n=2, scale=1.0):
    """A smooth tracking run's series (q_des = sin, a constant 0.01·scale error, cosine torques), for plot tests."""
    t = np.arange(rows) * 1e-3
    q_des = np.column_stack([np.sin((j + 1) * t) for j in range(n)])
    return {"time": t, "q": q_des - 0.01 * scale, "q_des": q_des, "tau": scale * np.cos(t)[:, None] * np.ones(n)}


# -- a robot with a prismatic joint ----------------------------------------------------------

PRISM2_URDF = """<?xml version="1.0"?>
<robot name="prism2">
  <link name="base_link"/>
  <joint name="shoulder" type="JOINT1_TYPE">
    <parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="0" velocity="2.0"/>
  </joint>
  <link name="link1">
    <inertial><origin xyz="0.5 0 0" rpy="0 0 0"/><mass value="10"/>
      <inertia ixx="0.0125" ixy="0" ixz="0" iyy="0.8333333333333334" iyz="0" izz="0.8333333333333334"/></inertial>
  </link>
  <joint name="slide" type="prismatic">
    <parent link="link1"/><child link="link2"/>
    <origin xyz="1 0 0" rpy="0 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="0.5" effort="0" velocity="1.0"/>
  </joint>
  <link name="link2">
    <inertial><origin xyz="0.25 0 0" rpy="0 0 0"/><mass value="5"/>
      <inertia ixx="0.00625" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
  </link>
</robot>
"""

PRISM2_SIDECAR = """gravity: [0.0, -9.81, 0.0]
joints:
  shoulder: {viscous: 0.1, coulomb: 0.0, armature: 0.01}
  slide: {viscous: 0.2, coulomb: 0.0, armature: 0.5}
"""


def prism2_spec(duration: float = 0.2, amplitude: tuple[float, float] = (0.3, 0.1), **simulation) -> dict:
    """A computed-torque run on prism2 (the reference inside the URDF limits unless told)."""
    return {
        "name": "prism",
        "seed": 1,
        "robot": "prism2.urdf",
        "uncertainty": {"payload": {"link": "link2", "mass": [0.0, 1.0]}},
        "nominal": "center",
        "plant": "upper",
        "trajectory": {
            "kind": "sinusoid",
            "offset": [0.0, 0.1],
            "amplitude": list(amplitude),
            "omega": [1.0, 2.0],
            "duration": duration,
        },
        "sensors": {"dt": 0.001},
        "controller": {"kind": "computed_torque", "kp": 400, "kd": 40},
        "simulation": {"settle_time": 0.1, **simulation},
    }


def write_prism2(directory: Path, spec: dict | None = None, joint1: str = "revolute") -> Path:
    """prism2.urdf, its sidecar and a spec in ``directory``; returns the spec's path."""
    (directory / "prism2.urdf").write_text(PRISM2_URDF.replace("JOINT1_TYPE", joint1))
    (directory / "prism2.yaml").write_text(PRISM2_SIDECAR)
    path = directory / "spec.yaml"
    path.write_text(yaml.safe_dump(spec or prism2_spec(), sort_keys=False))
    return path


# -- real Dask processes ----------------------------------------------------------------------


def subprocess_env(**extra: str) -> dict[str, str]:
    """The environment of a test's subprocesses: this checkout first on PYTHONPATH, no display, 100 columns."""
    return dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS="100", MPLBACKEND="Agg", **extra)


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def stop_processes(procs: list[subprocess.Popen]) -> None:
    """Terminate the processes (in the order given) and wait for them, killing any that lingers past 30 s."""
    for proc in procs:
        if proc.poll() is None:
            proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)


def start_dask_cluster(
    workers: int,
    log_dir: Path,
    *,
    nthreads: int = 1,
    env: dict[str, str] | None = None,
    wrap: list[str] | None = None,
    timeout: float = DEADLINE_S,
) -> tuple[str, list[subprocess.Popen]]:
    """A real `dask scheduler` and ``workers`` `dask worker` processes on 127.0.0.1 (a free port).

    ``wrap`` prefixes each worker's command (e.g. a ``prlimit``); logs go to ``log_dir``. Returns the
    scheduler's address and the processes, scheduler first; `stop_processes` ends them.
    """
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = subprocess_env() if env is None else env
    log_dir.mkdir(parents=True, exist_ok=True)
    scheduler = ["scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"]
    worker = [
        "worker",
        address,
        "--nworkers",
        "1",
        "--nthreads",
        str(nthreads),
        "--host",
        "127.0.0.1",
        "--no-dashboard",
    ]
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "dask", *scheduler],
            cwd=ROOT,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=open(log_dir / "scheduler.log", "w"),
        )
    ]
    try:
        for i in range(workers):
            procs.append(
                subprocess.Popen(
                    (wrap or []) + [sys.executable, "-m", "dask", *worker],
                    cwd=ROOT,
                    env=env,
                    stdout=subprocess.DEVNULL,
                    stderr=open(log_dir / f"worker{i}.log", "w"),
                )
            )
        with Client(address, timeout="60s") as client:
            client.wait_for_workers(workers, timeout=timeout)
    except BaseException:
        stop_processes(procs)
        raise
    return address, procs


def process_writing_run(pids, out: Path) -> int | None:
    """The process among ``pids`` that has a run's ``.h5.partial`` under ``out`` open (Linux /proc), else None."""
    for pid in pids:
        try:
            links = [os.readlink(fd) for fd in Path(f"/proc/{pid}/fd").iterdir()]
        except OSError:
            continue
        if any(link.endswith(".h5.partial") and link.startswith(str(out)) for link in links):
            return pid
    return None
