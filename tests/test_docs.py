"""The tutorials run as written: docs/own_robot.md (files and commands) and docs/api.md (Python)."""

from __future__ import annotations

import glob
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import robctl
from robctl.runlog import read_run
from tests.helpers import ROOT

FILE_BLOCK = re.compile(r"<!-- file: (\S+) -->\n```\w*\n(.*?)```", re.DOTALL)
CONSOLE_BLOCK = re.compile(r"```console\n(.*?)```", re.DOTALL)
PYTHON_BLOCK = re.compile(r"```python\n(.*?)```", re.DOTALL)


def commands(text: str) -> list[str]:
    return [line[2:] for block in CONSOLE_BLOCK.findall(text) for line in block.splitlines() if line.startswith("$ ")]


def run_command(line: str, cwd: Path) -> subprocess.CompletedProcess:
    args = shlex.split(line.split("  #")[0])
    assert args[0] == "robctl", line
    expanded = [match for arg in args[1:] for match in (sorted(glob.glob(arg, root_dir=cwd)) or [arg])]
    env = {**os.environ, "PYTHONPATH": str(ROOT), "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "robctl", *expanded], cwd=cwd, env=env, capture_output=True, text=True, timeout=300
    )


@pytest.mark.slow  # runs the tutorial's robctl commands as subprocesses
def test_own_robot_tutorial(tmp_path):
    text = (ROOT / "docs" / "own_robot.md").read_text()
    files = FILE_BLOCK.findall(text)
    assert [name for name, _ in files] == [
        "my_arm/arm.urdf",
        "my_arm/arm.yaml",
        "track.yaml",
        "prior.yaml",
        "robust.yaml",
    ]
    for name, body in files:
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(body)
    lines = commands(text)
    assert [line.split()[1] for line in lines] == ["validate", "run", "identify", "compare"]
    outputs = {}
    for line in lines:
        result = run_command(line, tmp_path)
        assert result.returncode == 0, (line, result.stderr)
        outputs[line.split()[1]] = result.stdout + result.stderr
    assert "26 parameters, gravity [0, 0, -9.81] m/s²" in outputs["validate"]
    assert "torque limit [150, 60] N·m (sidecar), velocity limit [3, 4] rad/s (URDF)" in outputs["validate"]
    # the numbers the tutorial quotes
    rms = {
        read_run(Path(p)).attrs["controller"]: read_run(Path(p)).summary["rms_error_rad"]
        for p in glob.glob(str(tmp_path / "runs" / "my_arm_track-*.h5"))
    }
    assert rms["pd"] == pytest.approx(0.037, rel=0.05) and rms["computed_torque"] == pytest.approx(0.014, rel=0.05)
    fitted = yaml.safe_load((tmp_path / "my_arm_set.yaml").read_text())
    assert fitted["robot"] == "arm"
    compared = {
        read_run(Path(p)).attrs["controller"]: read_run(Path(p)).summary["rms_error_rad"]
        for p in glob.glob(str(tmp_path / "runs" / "my_arm_robust-*.h5"))
    }
    assert min(compared, key=compared.get) == "slotine_li"
    assert compared["slotine_li"] == pytest.approx(3e-5, rel=0.3)
    # the identified payload (1.198 kg for a 1.2 kg load), through the API on the same run file
    [data] = glob.glob(str(tmp_path / "runs" / "my_arm_track-pd-*.h5"))
    fit = robctl.identify(data, robot=str(tmp_path / "my_arm" / "arm.urdf"), structure=str(tmp_path / "prior.yaml"))
    [payload] = [g for g in fit.report["generators"] if g["parameter"] == "payload mass"]
    assert payload["unit"] == "kg" and np.allclose([payload["lower"], payload["upper"]], 1.198, atol=0.005), payload
    assert fit.report["training"]["contained_fraction"] == 1.0


def test_api_notebook(tmp_path, monkeypatch):
    text = (ROOT / "docs" / "api.md").read_text()
    (tmp_path / "experiments").symlink_to(ROOT / "experiments")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in PYTHON_BLOCK.findall(text):
        exec(compile(block, "docs/api.md", "exec"), namespace)
    assert namespace["fit"].report["training"]["contained_fraction"] == 1.0
    assert (tmp_path / "identified.yaml").exists()
    assert namespace["ds"].q.dims == ("time", "joint")
    assert len(namespace["results"]) == 1 and namespace["results"][0].status == "ok"


LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
HEADING = re.compile(r"^#+ (.+)$", re.MULTILINE)


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces as hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def _pages() -> list[Path]:
    return [
        ROOT / "README.md",
        *sorted((ROOT / "docs").glob("*.md")),
        ROOT / "experiments" / "README.md",
        *sorted((ROOT / "examples").glob("*/README.md")),
    ]


def broken_links(page: Path, root: Path = ROOT) -> list[str]:
    """The relative links of ``page`` that do not point at a file (or heading) inside ``root``."""
    text = page.read_text()
    broken = []
    for match in LINK.finditer(text):
        target = match.group(1)
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # https:, mailto: …
            continue
        path, _, anchor = target.partition("#")
        resolved = (page.parent / path).resolve() if path else page
        where = f"{page.relative_to(root)}:{text.count(chr(10), 0, match.start()) + 1}: {target}"
        if not resolved.exists() or not resolved.is_relative_to(root):
            broken.append(where)
        elif (
            anchor
            and resolved.suffix == ".md"
            and anchor not in {_anchor(h) for h in HEADING.findall(resolved.read_text())}
        ):
            broken.append(where + " (no such heading)")
    return broken


def test_every_link_of_the_readme_and_the_docs_points_into_the_repository():
    pages = _pages()
    assert ROOT / "docs" / "testing.md" in pages and len(pages) >= 8
    assert [where for page in pages for where in broken_links(page)] == []


def test_a_broken_link_or_heading_is_found(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "api.md").write_text("# The Python API\n")
    (tmp_path / "x.md").write_text("outside the docs, inside the root\n")
    page = tmp_path / "docs" / "page.md"
    page.write_text(
        "# Here it is\n[ok](api.md) [ok](api.md#the-python-api) [ok](#here-it-is) [ok](../x.md)\n"
        "[web](https://example.org) [gone](missing.md) ![out](../../x.md)\n"
        "[head](#nowhere) [head](api.md#nowhere)\n"
    )
    assert broken_links(page, tmp_path) == [
        "docs/page.md:3: missing.md",
        "docs/page.md:3: ../../x.md",
        "docs/page.md:4: #nowhere (no such heading)",
        "docs/page.md:4: api.md#nowhere (no such heading)",
    ]
