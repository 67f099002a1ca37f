"""The package's shape: no import cycle among robctl modules, no module over 700 lines.

Imports are read with `ast` from every module under ``robctl/``, those inside
functions included (an import inside a function that only dodges a cycle is
still a cycle). An import ``from .a import b`` counts as an edge to
``robctl.a.b`` when that is a module, else to ``robctl.a``. Implicit edges
to a parent package (Python runs ``robctl/a/__init__.py`` before
``robctl.a.b``) are not counted, as in the usual import-graph tools.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "robctl"
MAX_LINES = 700


def module_name(path: Path) -> str:
    """Dotted name of a module file under ``robctl/``."""
    parts = ("robctl",) + path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    """Every robctl module by dotted name."""
    return {module_name(path): path for path in sorted(ROOT.rglob("*.py"))}


def imported(name: str, path: Path, known: set[str]) -> set[str]:
    """The robctl modules that module ``name`` (file ``path``) imports anywhere in its body."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                head = ".".join(base + ([node.module] if node.module else []))
            else:
                head = node.module or ""
            targets = [f"{head}.{alias.name}" if f"{head}.{alias.name}" in known else head for alias in node.names]
        else:
            continue
        for target in targets:
            while target and target not in known:  # import robctl.a.b.c -> the module robctl.a.b
                target = target.rpartition(".")[0]
            if target and target != name:
                out.add(target)
    return out


def import_graph() -> dict[str, set[str]]:
    """Module → the robctl modules it imports."""
    mods = modules()
    known = set(mods)
    return {name: imported(name, path, known) for name, path in mods.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules (first = last), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_checker_finds_a_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_function_level_imports_are_edges(tmp_path):
    source = tmp_path / "m.py"
    source.write_text("def f():\n    from .runner import run\n    import robctl.sim\n")
    known = {"robctl.m", "robctl.runner", "robctl.sim"}
    assert imported("robctl.m", source, known) == {"robctl.runner", "robctl.sim"}


def test_no_import_cycle_among_robctl_modules():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_no_module_over_700_lines():
    long = {name: n for name, path in modules().items() if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


@pytest.mark.slow  # a Python subprocess
def test_the_spec_schema_does_not_load_the_solver():
    code = "import sys, robctl.spec; print('highspy' in sys.modules, 'robctl.runner' in sys.modules)"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT.parent, timeout=120
    )
    assert out.stdout.split() == ["False", "False"]


@pytest.mark.slow  # a Python subprocess
def test_a_run_or_a_campaign_worker_does_not_load_what_only_identification_needs():
    """scipy.signal (the data filters, ≈ 0.5 s with scipy.stats), rosbags and numba (bounds) load on demand."""
    code = (
        "import sys, robctl.campaign.execute, robctl.runner, robctl.cli.main; "
        "print(*(m in sys.modules for m in ('scipy.signal', 'scipy.stats', 'rosbags', 'numba', 'highspy')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT.parent, timeout=120
    )
    assert out.stdout.split() == ["False"] * 5
