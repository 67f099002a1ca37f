"""A corpus of hostile and mistaken inputs: each is exit 2, a clear line naming the key, no traceback.

Every case goes through the real CLI: in-process (typer's CliRunner) where
the input is refused before anything is read or allocated, in a subprocess
where a regression would hang or exhaust memory (a FIFO, ``/dev/zero``, an
alias bomb, a huge run: those run with a timeout and an address-space
limit). ``validate`` stands in for ``run`` wherever it crosses the same
boundary, so no case simulates.

Classes: spec files (kind, size, encoding), YAML bounds (aliases,
nesting), run-size caps, strict types, seeds, URDF inertials and limits,
``--out``, file names from labels, and the older kinds (typos, wrong types
and lengths, robots, trajectories, ``--set``).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import resource
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from robctl.cli import app
from robctl.robots import load_robot
from tests.helpers import ROOT, alias_bomb, small_spec

MAX_LINES = 12
PLANAR2_URDF = (ROOT / "robots" / "planar2.urdf").read_text()
UR5_URDF = (ROOT / "robots" / "ur5.urdf").read_text()
SUBPROCESS_TIMEOUT_S = 120
ADDRESS_SPACE_BYTES = 6 * 2**30  # a regression that allocates the whole run dies here, not the machine


def flat(text: str) -> str:
    """Text without whitespace and box drawing (click's error panel wraps long lines)."""
    return re.sub(r"[\s│╭╮╰╯─]+", "", text)


def assert_refused(code: int, stdout: str, stderr: str, names: tuple[str, ...]) -> None:
    """Exit 2, a short stderr naming each of `names`, no traceback anywhere."""
    assert code == 2, (code, stderr, stdout)
    assert "Traceback" not in stdout + stderr
    assert 0 < len(stderr.splitlines()) <= MAX_LINES, stderr
    for name in names:
        assert flat(name) in flat(stderr), (name, stderr)


def spec_text(**overrides: object) -> str:
    return yaml.safe_dump(small_spec(**overrides), sort_keys=False)


def with_controller(**params: object) -> str:
    return spec_text(controller={"kind": "computed_torque", "kp": 400, "kd": 40, **params})


def bad_urdf(old: str, new: str) -> str:
    """planar2's URDF with one edit (its link2 inertial, unless `old` says otherwise)."""
    assert old in PLANAR2_URDF
    return PLANAR2_URDF.replace(old, new, 1)


LINK2_MASS = '<mass value="5"/>'
LINK2_INERTIA = '<inertia ixx="0.00625" ixy="0" ixz="0" iyy="0.4166666666666667" iyz="0" izz="0.4166666666666667"/>'


def alias_chain(depth: int = 200) -> str:
    """Anchors each nesting the previous once: shallow as written, `depth` deep when expanded."""
    lines = ["c0: &c0 [1]"] + [f"c{i}: &c{i} [*c{i - 1}]" for i in range(1, depth)]
    return spec_text() + "\n".join(lines) + "\n"


# --------------------------------------------------------------------------
# the in-process corpus: (id, spec text or None, extra files, CLI args, names the message must contain)
#   spec text is written to spec.yaml; "{spec}" and "{tmp}" in args are filled in.

SPEC_CASES: list[tuple[str, str | None, dict[str, str | bytes], list[str], tuple[str, ...]]] = [
    # -- spec files: kind, size, encoding
    ("directory-as-spec", None, {}, ["validate", "{tmp}"], ("is a directory",)),
    ("missing-spec", None, {}, ["validate", "{tmp}/nope.yaml"], ("nope.yaml", "does not exist")),
    ("empty-spec", "", {}, ["validate", "{spec}"], ("spec.yaml", "empty")),
    ("comment-only-spec", "# nothing\n", {}, ["validate", "{spec}"], ("empty",)),
    ("binary-spec", b"\x00\x01\x02binary\xff", {}, ["validate", "{spec}"], ("spec.yaml",)),
    ("latin1-spec", "name: caf\xe9\n".encode("latin-1"), {}, ["validate", "{spec}"], ("not UTF-8",)),
    ("hdf5-as-spec", b"\x89HDF\r\n\x1a\n" + b"\x00" * 64, {}, ["validate", "{spec}"], ("HDF5",)),
    ("list-not-mapping", "- a\n- b\n", {}, ["validate", "{spec}"], ("must be a YAML mapping",)),
    ("scalar-document", "42\n", {}, ["validate", "{spec}"], ("must be a YAML mapping",)),
    # -- YAML: syntax, tags, duplicates, nesting, aliases
    ("unclosed-flow", "name: x\nrobot: [planar2\n", {}, ["validate", "{spec}"], ("spec.yaml:", "invalid YAML")),
    ("tab-indent", "name: x\ncontroller:\n\tkind: pd\n", {}, ["validate", "{spec}"], ("tab character",)),
    ("two-documents", "name: a\n---\nname: b\n", {}, ["validate", "{spec}"], ("more than one document",)),
    (
        "python-tag",
        "name: !!python/object/apply:os.system [ls]\n",
        {},
        ["validate", "{spec}"],
        ("unsupported YAML tag", "!!python/object/apply:os.system"),
    ),
    ("custom-tag", spec_text() + "extra: !secret x\n", {}, ["validate", "{spec}"], ("unsupported YAML tag",)),
    ("duplicate-key", spec_text() + "seed: 4\n", {}, ["validate", "{spec}"], ("seed", "duplicate key")),
    ("unhashable-key", "? [1, 2]\n: 3\n", {}, ["validate", "{spec}"], ("plain scalar",)),
    (
        "nested-5000-flow",
        "name: " + "[" * 5000 + "]" * 5000 + "\n",
        {},
        ["validate", "{spec}"],
        ("spec.yaml:1", "nested deeper than 64"),
    ),
    (
        "nested-200-block",
        "a:\n" + "".join(" " * i + f"k{i}:\n" for i in range(1, 200)),
        {},
        ["validate", "{spec}"],
        ("nested deeper than 64",),
    ),
    ("alias-chain-deep", alias_chain(), {}, ["validate", "{spec}"], ("nested deeper than 64", "aliases expanded")),
    ("recursive-alias", spec_text(description="x") + "loop: &l [1, *l]\n", {}, ["validate", "{spec}"], ("loop",)),
    # -- run-size caps (refused before any array; the subprocess cases below check memory too)
    (
        "duration-1e9",
        spec_text(simulation={"duration": 1e9}),
        {},
        ["validate", "{spec}"],
        ("simulation.duration", "samples need about", "--max-memory"),
    ),
    (
        "dt-1e-12",
        spec_text(sensors={"dt": 1e-12}),
        {},
        ["validate", "{spec}"],
        ("spec.yaml:26: sensors.dt", "--max-memory"),
    ),
    (
        "substeps-1e9",
        spec_text(simulation={"substeps": 10**9}),
        {},
        ["validate", "{spec}"],
        ("simulation.substeps", "RK4 steps", "--max-steps"),
    ),
    (
        "trajectory-duration-1e12",
        spec_text(trajectory={"kind": "sinusoid", "amplitude": 0.1, "omega": 1.0, "duration": 1e12}),
        {},
        ["validate", "{spec}"],
        ("simulation.duration", "--max-memory"),
    ),
    (
        "set-duration-1e9",
        spec_text(),
        {},
        ["validate", "{spec}", "--set", "simulation.duration=1e9"],
        ("simulation.duration", "(from --set)"),
    ),
    (
        "velocity-window-1e9",
        spec_text(sensors={"velocity": {"kind": "moving_average", "window": 10**9}}),
        {},
        ["validate", "{spec}"],
        ("sensors.velocity.window", "14.9 GiB", "--max-memory"),
    ),
    (
        "samples-1e9",
        spec_text(),
        {},
        ["run", "{spec}", "--samples", "1000000000", "--out", "{tmp}/runs"],
        ("--samples", "more than the 100000 runs"),
    ),
    (
        "sweep-1000-cubed",
        spec_text(),
        {},
        [
            "run",
            "{spec}",
            "--out",
            "{tmp}/runs",
            *[
                a
                for k in ("kp", "kd", "label")
                for a in ("--sweep", f"controller.{k}=" + ",".join(map(str, range(1, 1001))))
            ],
        ],
        ("--sweep", "1000000000 sweep setting(s)"),
    ),
    # -- terminal safety: labels hold no control characters; no lone surrogate anywhere
    (
        "label-nul",
        with_controller(label="a\x00b"),
        {},
        ["validate", "{spec}"],
        ("controller.label", "control characters", "\\x00"),
    ),
    (
        "label-escape-sequence",
        with_controller(label="\x1b]0;owned\x07"),
        {},
        ["validate", "{spec}"],
        ("controller.label", "\\x1b", "\\x07"),
    ),
    (
        "label-lone-surrogate",
        with_controller(label="a\ud800"),
        {},
        ["validate", "{spec}"],
        ("controller.label", "lone surrogate"),
    ),
    (
        "description-lone-surrogate",
        spec_text(description="x\udc00"),
        {},
        ["validate", "{spec}"],
        ("description", "lone surrogate"),
    ),
    (
        "set-lone-surrogate",
        spec_text(),
        {},
        ["validate", "{spec}", "--set", 'description="\\ud800"'],
        ("--set", "lone surrogate"),
    ),
    (
        "raised-cap-still-short",
        spec_text(simulation={"duration": 1e9}),
        {},
        ["validate", "{spec}", "--max-memory", "1T"],
        ("over the 1 TiB cap",),
    ),
    ("bad-max-memory", spec_text(), {}, ["validate", "{spec}", "--max-memory", "lots"], ("--max-memory", "lots")),
    ("zero-max-memory", spec_text(), {}, ["validate", "{spec}", "--max-memory", "0"], ("--max-memory",)),
    ("bad-max-steps", spec_text(), {}, ["validate", "{spec}", "--max-steps", "-5"], ("--max-steps",)),
    (
        "run-duration-1e9",
        spec_text(simulation={"duration": 1e9}),
        {},
        ["run", "{spec}", "--out", "{tmp}/runs"],
        ("simulation.duration", "--max-memory"),
    ),
    (
        "compare-dt-1e-12",
        spec_text(
            sensors={"dt": 1e-12},
            controller=None,
            controllers=[{"kind": "pd", "kp": 10, "kd": 1}, {"kind": "computed_torque"}],
        ),
        {},
        ["compare", "{spec}", "--out", "{tmp}/runs"],
        ("sensors.dt", "--max-memory"),
    ),
    # -- strict types: no boolean where a number is expected
    ("kp-true", with_controller(kp=True), {}, ["validate", "{spec}"], ("controller.kp", "not a boolean")),
    (
        "kd-list-with-true",
        with_controller(kd=[40, True]),
        {},
        ["validate", "{spec}"],
        ("controller.kd[1]", "not a boolean"),
    ),
    (
        "substeps-true",
        spec_text(simulation={"substeps": True}),
        {},
        ["validate", "{spec}"],
        ("simulation.substeps", "not a boolean"),
    ),
    ("dt-false", spec_text(sensors={"dt": False}), {}, ["validate", "{spec}"], ("sensors.dt", "not a boolean")),
    ("seed-true", spec_text(seed=True), {}, ["validate", "{spec}"], ("seed", "not a boolean")),
    (
        "amplitude-true",
        spec_text(trajectory={"kind": "sinusoid", "amplitude": True, "omega": 1.0, "duration": 0.1}),
        {},
        ["validate", "{spec}"],
        ("trajectory.amplitude", "not a boolean"),
    ),
    (
        "torque-limit-true",
        spec_text(actuators={"torque_limit": True}),
        {},
        ["validate", "{spec}"],
        ("actuators.torque_limit", "not a boolean"),
    ),
    (
        "q-offset-bool-item",
        spec_text(initial={"q_offset": [True, 0.0]}),
        {},
        ["validate", "{spec}"],
        ("initial.q_offset[0]", "not a boolean"),
    ),
    (
        "payload-mass-bool",
        spec_text(uncertainty={"payload": {"link": "tool", "mass": [True, 5.0]}}),
        {},
        ["validate", "{spec}"],
        ("uncertainty.payload.mass", "not a boolean"),
    ),
    (
        "set-kp-true",
        spec_text(),
        {},
        ["validate", "{spec}", "--set", "controller.kp=true"],
        ("controller.kp", "not a boolean", "(from --set)"),
    ),
    ("kp-string", with_controller(kp="fast"), {}, ["validate", "{spec}"], ("controller.kp", "'fast'")),
    (
        "duration-string",
        spec_text(simulation={"duration": "long"}),
        {},
        ["validate", "{spec}"],
        ("simulation.duration",),
    ),
    # -- seeds: the range numpy and HDF5 accept
    ("seed-1e23", spec_text(seed=1e23), {}, ["validate", "{spec}"], ("seed", "integer too large")),
    ("seed-2-63", spec_text(seed=2**63), {}, ["validate", "{spec}"], ("seed", "9223372036854775807")),
    ("seed-negative", spec_text(seed=-1), {}, ["validate", "{spec}"], ("seed", "greater than or equal to 0")),
    ("seed-fraction", spec_text(seed=1.5), {}, ["validate", "{spec}"], ("seed",)),
    ("set-seed-1e30", spec_text(), {}, ["validate", "{spec}", "--set", "seed=1e30"], ("seed", "(from --set)")),
    (
        "controller-seed-1e30",
        spec_text(controller={"kind": "classical_robust", "seed": 1e30}),
        {},
        ["validate", "{spec}"],
        ("controller.seed", "integer too large"),
    ),
    (
        "bound-seed-2-64",
        spec_text(controller={"kind": "ia_pb", "bound_seed": 2**64}),
        {},
        ["validate", "{spec}"],
        ("controller.bound_seed", "less than or equal to 9223372036854775807"),
    ),
    # -- URDF inertials: physically consistent, the message names the link
    (
        "urdf-nan-mass",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": bad_urdf(LINK2_MASS, '<mass value="nan"/>')},
        ["validate", "{spec}"],
        ("robot", "link 'link2'", "mass must be finite and positive"),
    ),
    (
        "urdf-negative-mass",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": bad_urdf(LINK2_MASS, '<mass value="-5"/>')},
        ["validate", "{spec}"],
        ("link 'link2'", "mass"),
    ),
    (
        "urdf-zero-mass",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": bad_urdf(LINK2_MASS, '<mass value="0"/>')},
        ["validate", "{spec}"],
        ("link 'link2'", "mass"),
    ),
    (
        "urdf-inf-mass",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": bad_urdf(LINK2_MASS, '<mass value="inf"/>')},
        ["validate", "{spec}"],
        ("link 'link2'", "mass"),
    ),
    (
        "urdf-word-mass",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": bad_urdf(LINK2_MASS, '<mass value="heavy"/>')},
        ["validate", "{spec}"],
        ("link 'link2'", "mass"),
    ),
    (
        "urdf-negative-inertia",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": bad_urdf(LINK2_INERTIA, '<inertia ixx="-0.1" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.4"/>')},
        ["validate", "{spec}"],
        ("link 'link2'", "not positive definite"),
    ),
    (
        "urdf-indefinite-products",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": bad_urdf(LINK2_INERTIA, '<inertia ixx="0.1" ixy="0.5" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>')},
        ["validate", "{spec}"],
        ("link 'link2'", "not positive definite"),
    ),
    (
        "urdf-triangle",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": bad_urdf(LINK2_INERTIA, '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.5"/>')},
        ["validate", "{spec}"],
        ("link 'link2'", "triangle inequality"),
    ),
    (
        "urdf-nan-inertia",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": bad_urdf(LINK2_INERTIA, '<inertia ixx="nan" ixy="0" ixz="0" iyy="0.4" iyz="0" izz="0.4"/>')},
        ["validate", "{spec}"],
        ("link 'link2'", "six finite values"),
    ),
    (
        "urdf-missing-inertia-value",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": bad_urdf(LINK2_INERTIA, '<inertia ixx="0.1" iyy="0.4" izz="0.4"/>')},
        ["validate", "{spec}"],
        ("link 'link2'", "six finite values"),
    ),
    (
        "urdf-inf-origin",
        spec_text(robot="bad.urdf"),
        {
            "bad.urdf": bad_urdf(
                '<origin xyz="0.5 0 0" rpy="0 0 0"/>\n      <!-- m2', '<origin xyz="inf 0 0"/>\n<!-- m2'
            )
        },
        ["validate", "{spec}"],
        ("link 'link2'", "origin"),
    ),
    (
        "sidecar-bool-limit",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": PLANAR2_URDF, "bad.yaml": "joints:\n  joint1: {torque_limit: true}\n"},
        ["validate", "{spec}"],
        ("bad.yaml:2", "joints.joint1.torque_limit", "not a boolean"),
    ),
    (
        "sidecar-unknown-joint",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": PLANAR2_URDF, "bad.yaml": "joints:\n  joint9: {viscous: 1.0}\n"},
        ["validate", "{spec}"],
        ("joints.joint9", "unknown joint"),
    ),
    (
        "sidecar-alias-bomb",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": PLANAR2_URDF, "bad.yaml": alias_bomb(6)},
        ["validate", "{spec}"],
        ("bad.yaml", "with aliases expanded"),
    ),
    (
        "uncertainty-file-dev-zero",
        spec_text(uncertainty={"from": "/dev/zero"}),
        {},
        ["validate", "{spec}"],
        ("/dev/zero", "character device"),
    ),
    (
        "urdf-not-xml",
        spec_text(robot="bad.urdf"),
        {"bad.urdf": "<robot name='x'><link"},
        ["validate", "{spec}"],
        ("robot", "cannot load URDF"),
    ),
    ("urdf-missing", spec_text(robot="absent.urdf"), {}, ["validate", "{spec}"], ("robot", "URDF file not found")),
    (
        "urdf-is-directory",
        spec_text(robot="adir.urdf"),
        {"adir.urdf/.keep": ""},
        ["validate", "{spec}"],
        ("robot", "not a regular file", "adir.urdf"),
    ),
    # -- --out: unusable output directories
    ("out-is-dev-null", spec_text(), {}, ["run", "{spec}", "--out", "/dev/null"], ("--out", "/dev/null")),
    (
        "out-under-a-file",
        spec_text(),
        {"afile": "x"},
        ["run", "{spec}", "--out", "{tmp}/afile/sub"],
        ("--out", "Not a directory"),
    ),
    ("out-unwritable-proc", spec_text(), {}, ["run", "{spec}", "--out", "/proc/self"], ("--out", "/proc/self")),
    (
        "compare-out-dev-null",
        spec_text(controller=None, controllers=[{"kind": "pd", "kp": 10, "kd": 1}, {"kind": "computed_torque"}]),
        {},
        ["compare", "{spec}", "--out", "/dev/null"],
        ("--out", "/dev/null"),
    ),
    # -- the older kinds: typos, wrong types and lengths, robots, trajectories, --set
    (
        "typo-top-level",
        spec_text(controler={"kind": "pd"}),
        {},
        ["validate", "{spec}"],
        ("controler", "did you mean 'controller'"),
    ),
    ("typo-gain", with_controller(kp_gain=3), {}, ["validate", "{spec}"], ("controller.kp_gain", "unknown key")),
    (
        "unknown-controller-kind",
        spec_text(controller={"kind": "pdd"}),
        {},
        ["validate", "{spec}"],
        ("controller.kind", "pdd"),
    ),
    ("wrong-length-gain", with_controller(kp=[1.0, 2.0, 3.0]), {}, ["validate", "{spec}"], ("controller.kp",)),
    ("negative-gain", with_controller(kp=-1), {}, ["validate", "{spec}"], ("controller.kp",)),
    (
        "nan-gain",
        "name: x\n" + with_controller().replace("name: small\n", "").replace("kp: 400", "kp: .nan"),
        {},
        ["validate", "{spec}"],
        ("controller.kp",),
    ),
    ("unknown-robot", spec_text(robot="planar3"), {}, ["validate", "{spec}"], ("robot", "planar3")),
    ("missing-trajectory", spec_text(trajectory=None), {}, ["validate", "{spec}"], ("trajectory",)),
    (
        "unknown-trajectory-kind",
        spec_text(trajectory={"kind": "zigzag"}),
        {},
        ["validate", "{spec}"],
        ("trajectory.kind", "zigzag"),
    ),
    (
        "negative-trajectory-duration",
        spec_text(trajectory={"kind": "sinusoid", "amplitude": 0.1, "omega": 1.0, "duration": -1}),
        {},
        ["validate", "{spec}"],
        ("trajectory.duration",),
    ),
    (
        "trajectory-file-missing",
        spec_text(trajectory={"kind": "from_file", "file": "nowhere.csv"}),
        {},
        ["validate", "{spec}"],
        ("trajectory.file", "nowhere.csv", "file not found"),
    ),
    (
        "trajectory-file-directory",
        spec_text(trajectory={"kind": "from_file", "file": "adir"}),
        {"adir/.keep": ""},
        ["validate", "{spec}"],
        ("trajectory.file", "is a directory"),
    ),
    (
        "too-many-controllers",
        spec_text(controller=None, controllers=[{"kind": "pd", "kp": 1, "kd": 1}] * 65),
        {},
        ["validate", "{spec}"],
        ("controllers", "at most 64"),
    ),
    ("bad-name", spec_text(name="../../etc/x"), {}, ["validate", "{spec}"], ("name",)),
    ("set-without-equals", spec_text(), {}, ["validate", "{spec}", "--set", "seed"], ("--set seed", "KEY.PATH=VALUE")),
    ("set-unknown-key", spec_text(), {}, ["validate", "{spec}", "--set", "sensorz.dt=0.01"], ("sensorz",)),
    (
        "set-index-out-of-range",
        spec_text(),
        {},
        ["validate", "{spec}", "--set", "trajectory.amplitude[5]=1"],
        ("out of range",),
    ),
    ("set-bad-yaml", spec_text(), {}, ["validate", "{spec}", "--set", "controller.kp=[1,"], ("--set", "bad value")),
    (
        "set-deep-nest",
        spec_text(),
        {},
        ["validate", "{spec}", "--set", "description=" + "[" * 3000 + "]" * 3000],
        ("--set", "nested deeper than 64"),
    ),
]


@pytest.mark.parametrize(
    ("spec", "files", "args", "names"), [c[1:] for c in SPEC_CASES], ids=[c[0] for c in SPEC_CASES]
)
def test_hostile_input_is_refused(spec, files, args, names, tmp_path: Path) -> None:
    spec_path = tmp_path / "spec.yaml"
    if spec is not None:
        spec_path.write_bytes(spec if isinstance(spec, bytes) else spec.encode())
    for name, content in files.items():
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
    argv = [a.replace("{spec}", str(spec_path)).replace("{tmp}", str(tmp_path)) for a in args]
    result = CliRunner().invoke(app, argv)
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert_refused(result.exit_code, result.stdout, result.stderr, names)
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())  # nothing was run


def test_the_corpus_is_large_and_has_unique_ids() -> None:
    ids = [c[0] for c in SPEC_CASES] + [c[0] for c in SUBPROCESS_CASES]
    assert len(ids) == len(set(ids))
    assert len(ids) >= 60


# --------------------------------------------------------------------------
# subprocess cases: a regression would hang (FIFO, /dev/zero) or exhaust memory


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE_BYTES, ADDRESS_SPACE_BYTES))


def run_cli(*args: str, cwd: Path, preexec=_limit_memory) -> subprocess.CompletedProcess:
    """``python -m robctl ARGS`` in a subprocess with a timeout and an address-space limit."""
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    env.pop("ROBCTL_DEBUG", None)
    return subprocess.run(
        [sys.executable, "-m", "robctl", *args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=SUBPROCESS_TIMEOUT_S,
        preexec_fn=preexec,
        check=False,
    )


def _fifo(tmp: Path) -> str:
    os.mkfifo(tmp / "spec.yaml")  # nobody writes: reading it would block forever
    return str(tmp / "spec.yaml")


def _big(tmp: Path) -> str:
    with open(tmp / "spec.yaml", "wb") as stream:  # sparse: 5 MiB of NUL bytes on disk in no time
        stream.truncate(5 * 2**20)
    return str(tmp / "spec.yaml")


def _write(text: str):
    def make(tmp: Path) -> str:
        (tmp / "spec.yaml").write_text(text)
        return str(tmp / "spec.yaml")

    return make


def _fifo_trajectory(tmp: Path) -> str:
    os.mkfifo(tmp / "q.csv")
    return _write(spec_text(trajectory={"kind": "from_file", "file": "q.csv"}))(tmp)


def _fifo_run_file(tmp: Path) -> str:
    os.mkfifo(tmp / "run.h5")
    return str(tmp / "run.h5")


def _external_link_run_file(tmp: Path) -> str:
    import h5py

    os.mkfifo(tmp / "pipe")
    with h5py.File(tmp / "run.h5", "w") as f:
        for key, value in {
            "robctl_version": "0.1",
            "layout_version": 2,
            "status": "ok",
            "complete": True,
            "controller": "pd",
            "n_joints": 2,
        }.items():
            f.attrs[key] = value
        f["time"] = h5py.ExternalLink(str(tmp / "pipe"), "/time")  # following it would block on the FIFO
    return str(tmp / "run.h5")


def _fifo_campaign(tmp: Path) -> str:
    (tmp / "c").mkdir()
    os.mkfifo(tmp / "c" / "campaign.json")
    return str(tmp / "c")


SUBPROCESS_CASES = [
    ("dev-zero-spec", lambda tmp: "/dev/zero", ["validate"], ("/dev/zero", "character device")),
    ("fifo-spec", _fifo, ["validate"], ("spec.yaml", "FIFO")),
    ("oversized-spec", _big, ["validate"], ("spec.yaml", "larger than the 4 MiB")),
    (
        "trajectory-file-dev-zero",
        _write(spec_text(trajectory={"kind": "from_file", "file": "/dev/zero"})),
        ["validate"],
        ("spec.yaml:", "trajectory.file", "character device"),
    ),
    ("trajectory-file-fifo", _fifo_trajectory, ["validate"], ("trajectory.file", "q.csv", "FIFO")),
    ("show-fifo-run-file", _fifo_run_file, ["show"], ("run.h5", "FIFO")),
    ("plot-fifo-run-file", _fifo_run_file, ["plot", "--out", "plots"], ("run.h5", "FIFO")),
    ("alias-bomb", _write(alias_bomb()), ["validate"], ("spec.yaml:", "more than 200000 nodes with aliases expanded")),
    ("show-external-link-to-fifo", _external_link_run_file, ["show"], ("run.h5", "external link")),
    (
        "report-external-link-to-fifo",
        _external_link_run_file,
        ["report", "--out", "r.html"],
        ("run.h5", "external link"),
    ),
    ("report-fifo-campaign-json", _fifo_campaign, ["report", "--out", "r.html"], ("campaign.json", "FIFO")),
    (
        "memory-duration-1e9",
        _write(spec_text(simulation={"duration": 1e9})),
        ["run", "--out", "runs"],
        ("simulation.duration", "--max-memory"),
    ),
    (
        "memory-dt-1e-12",
        _write(spec_text(sensors={"dt": 1e-12})),
        ["run", "--out", "runs"],
        ("sensors.dt", "--max-memory"),
    ),
    (
        "steps-substeps-1e9",
        _write(spec_text(simulation={"substeps": 10**9})),
        ["run", "--out", "runs"],
        ("simulation.substeps", "--max-steps"),
    ),
]


@pytest.mark.slow  # robctl subprocesses with a timeout and a memory limit
@pytest.mark.parametrize(
    ("make", "args", "names"), [c[1:] for c in SUBPROCESS_CASES], ids=[c[0] for c in SUBPROCESS_CASES]
)
def test_hostile_input_is_refused_in_a_real_process(make, args, names, tmp_path: Path) -> None:
    spec = make(tmp_path)
    result = run_cli(args[0], spec, *args[1:], cwd=tmp_path)
    assert_refused(result.returncode, result.stdout, result.stderr, names)
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


@contextlib.contextmanager
def read_only_directory(path: Path):
    """`path` as a directory nobody may create files in: mode 555, or immutable when running as root.

    Root ignores mode bits, so as root the directory gets the ext4/xfs
    immutable flag (``chattr +i``); where that is refused, ``/proc/self``
    (a read-only pseudo-file-system directory) stands in.
    """
    path.mkdir()
    if os.geteuid() != 0:
        path.chmod(0o555)
        try:
            yield path
        finally:
            path.chmod(0o755)
        return
    if subprocess.run(["chattr", "+i", str(path)], capture_output=True, check=False).returncode != 0:
        yield Path("/proc/self")
        return
    try:
        yield path
    finally:
        subprocess.run(["chattr", "-i", str(path)], check=True)


@pytest.mark.slow  # chattr subprocesses
def test_read_only_out_is_refused(tmp_path: Path) -> None:
    (tmp_path / "spec.yaml").write_text(spec_text())
    with read_only_directory(tmp_path / "locked") as locked:
        for out in (locked, locked / "runs"):
            result = CliRunner().invoke(app, ["run", str(tmp_path / "spec.yaml"), "--out", str(out)])
            assert_refused(result.exit_code, result.stdout, result.stderr, ("--out", str(out)))
        assert not any(p.name.endswith((".h5", ".partial")) for p in locked.iterdir())


# --------------------------------------------------------------------------
# names from user strings never leave --out


ESCAPING_LABELS = ["/../../x", "../../../escaped", "a/b/../../../c", "..", "\\..\\..\\w", "ü/../..", " "]


@pytest.mark.parametrize("command", ["run", "compare"])
def test_labels_cannot_leave_out(command: str, tmp_path: Path) -> None:
    out = tmp_path / "deep" / "out"
    controllers = [{"kind": "pd", "kp": 10, "kd": 1, "label": label} for label in ESCAPING_LABELS[:4]]
    spec = small_spec(
        controller=None,
        controllers=controllers,
        trajectory={"kind": "sinusoid", "amplitude": 0.1, "omega": 1.0, "duration": 0.01},
    )
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    before = {p for p in tmp_path.rglob("*")}
    result = CliRunner().invoke(app, [command, str(tmp_path / "spec.yaml"), "--out", str(out), "--json"])
    assert result.exit_code == 0, result.stderr
    written = {p for p in tmp_path.rglob("*")} - before
    files = [p for p in written if p.is_file()]
    assert len(files) == len(controllers)
    assert all(p.parent == out for p in files), files


@pytest.mark.parametrize("label", ESCAPING_LABELS)
def test_safe_filename_stays_one_name(label: str, tmp_path: Path) -> None:
    from robctl.paths import safe_filename

    name = safe_filename(label)
    assert name and "/" not in name and "\\" not in name and name not in (".", "..")
    assert (tmp_path / name).resolve().parent == tmp_path.resolve()


# --------------------------------------------------------------------------
# a user's own URDF keeps its limits; validate says what it read


def test_own_urdf_without_sidecar_keeps_its_effort_and_velocity_limits(tmp_path: Path) -> None:
    (tmp_path / "myur5.urdf").write_text(UR5_URDF)  # no myur5.yaml next to it
    robot = load_robot(str(tmp_path / "myur5.urdf"))
    assert robot.torque_limit.tolist() == [150.0, 150.0, 150.0, 28.0, 28.0, 28.0]
    assert robot.torque_limit_source == "URDF"
    assert robot.velocity_limit.tolist() == [3.15, 3.15, 3.15, 3.2, 3.2, 3.2]
    spec = small_spec(
        robot="myur5.urdf",
        uncertainty=None,
        trajectory={"kind": "sinusoid", "amplitude": 0.1, "omega": 1.0, "duration": 0.01},
    )
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    result = CliRunner().invoke(app, ["validate", str(tmp_path / "spec.yaml")])
    assert result.exit_code == 0, result.stderr
    text = flat(result.stderr)
    assert flat("torque limit [150, 150, 150, 28, 28, 28] N·m (URDF)") in text
    assert flat("velocity limit [3.15, 3.15, 3.15, 3.2, 3.2, 3.2] rad/s (URDF)") in text
    assert flat("78 parameters, gravity [0, 0, -9.81] m/s²") in text


def test_own_urdf_limits_reach_the_run(tmp_path: Path) -> None:
    """The run file's /summary and /plant use the URDF's effort limits (the 1500 N·m PD of the issue)."""
    (tmp_path / "myur5.urdf").write_text(UR5_URDF)
    spec = small_spec(
        robot="myur5.urdf",
        uncertainty=None,
        controller={"kind": "pd", "kp": 5000, "kd": 10},
        initial={"q_offset": 0.5},
        trajectory={"kind": "sinusoid", "amplitude": 0.1, "omega": 1.0, "duration": 0.01},
    )
    (tmp_path / "spec.yaml").write_text(yaml.safe_dump(spec, sort_keys=False))
    result = CliRunner().invoke(app, ["run", str(tmp_path / "spec.yaml"), "--out", str(tmp_path / "runs"), "--json"])
    summary = json.loads(result.stdout)["runs"][0]["summary"]
    assert max(summary["max_torque_Nm"]) <= 150.0 + 1e-9
    assert summary["saturation_fraction"] > 0
