"""The test suite's own layout: packages mirroring robctl, shared code in helpers, no test importing a test.

Read with `ast` from every file under ``tests/``: a test module may import
`tests.helpers` and `tests.law_reference`, never another test module or a
``conftest.py`` (fixtures reach tests through pytest, not through imports).
"""

from __future__ import annotations

import ast
from pathlib import Path

from tests.helpers import ROOT

TESTS = ROOT / "tests"


def imported_modules(path: Path) -> set[str]:
    """Every module name an ``import`` or ``from … import`` in ``path`` names, those inside functions included."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def offending_imports(tests: Path) -> dict[str, list[str]]:
    """Test-module path → the test modules and conftests it imports (empty lists left out)."""
    found = {}
    for path in sorted(tests.rglob("*.py")):
        if "data" in path.relative_to(tests).parts:
            continue
        bad = sorted(
            name
            for name in imported_modules(path)
            if name.split(".")[-1].startswith("test_") or name.split(".")[-1] in ("conftest", "processes")
        )
        if bad:
            found[str(path.relative_to(tests))] = bad
    return found


def test_no_test_module_imports_another_test_module_or_a_conftest():
    assert offending_imports(TESTS) == {}


def test_every_test_folder_is_a_package():
    folders = {path.parent for path in TESTS.rglob("test_*.py")}
    assert not [str(f) for f in sorted(folders) if not (f / "__init__.py").exists()]
