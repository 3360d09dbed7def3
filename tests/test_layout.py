"""Architecture guards: `planning/` is pure numerics and never imports Ray (DEVELOPERS.md)."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def test_planning_and_scenarios_never_import_ray():
    offenders = [
        str(p.relative_to(ROOT))
        for pkg in ("planning", "scenarios", "results")
        for p in (ROOT / pkg).rglob("*.py")
        if {"ray", "workers", "orchestrator"} & _imports(p)
    ]
    assert offenders == []


def test_importing_planning_does_not_load_ray():
    code = (
        "import importlib, pkgutil, sys, planning\n"
        "for m in pkgutil.iter_modules(planning.__path__):\n"
        "    importlib.import_module('planning.' + m.name)\n"
        "import scenarios.loader, orchestrator.cli\n"
        "orchestrator.cli.build_parser()\n"
        "print('ray' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=300, check=True)
    assert out.stdout.strip() == "False"
