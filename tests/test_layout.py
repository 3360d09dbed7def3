"""Architecture guards (DEVELOPERS.md): `planning/` is pure numerics, by concept, without circles.

- `planning`, `scenarios` and `results` never import Ray (nor `workers`/`orchestrator`), and
  importing every module of them does not load it;
- `planning/` is one subpackage per part of the paper, each with its public names in its
  `__init__`;
- the product (`planning`, `orchestrator`, `workers`, `results`, `scenarios`) never imports the
  bench (`benchmarks/`);
- no import circle anywhere in the product or the bench (`planning/` alone too): every `import`
  statement counts, at module level, inside functions and under `TYPE_CHECKING` alike;
- no module imports the `__init__` of its own package (or of a package above it): inside a
  package, names come from the module that defines them (`from planning.world.geometry import
  ...`, not `from planning.world import geometry`), so a package's `__init__` is only ever the
  public face for code outside it and can never be half-initialised when a sibling needs it.
"""

import ast
import importlib
import subprocess
import sys
from pathlib import Path

from benchmarks.architecture import cycles, import_graph

ROOT = Path(__file__).resolve().parents[1]
SUBPACKAGES = ("world", "flight", "objective", "assignment", "ga", "paths")
PACKAGES = ("planning", "orchestrator", "workers", "results", "scenarios")


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split(".")[0])
    return names


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _import_graph(packages=("planning",)) -> dict[str, set[str]]:
    """``module -> modules of packages it imports`` (the bench's own graph)."""
    return import_graph(ROOT, packages)


def test_planning_and_scenarios_never_import_ray():
    offenders = [
        str(p.relative_to(ROOT))
        for pkg in ("planning", "scenarios", "results")
        for p in (ROOT / pkg).rglob("*.py")
        if {"ray", "workers", "orchestrator"} & _imports(p)
    ]
    assert offenders == []


def test_the_product_never_imports_the_bench():
    # the bench (`benchmarks/`) imports the product, never the other way round; `uavplan
    # bench` finds a bench module by its name in orchestrator.cli._BENCHES, imported on demand
    offenders = [str(p.relative_to(ROOT)) for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
                 if "benchmarks" in _imports(p)]
    assert offenders == []
    assert not list((ROOT / "orchestrator").rglob("bench/*.py"))
    from orchestrator import cli
    assert all(m.startswith("benchmarks.") for m in cli._BENCHES.values())


def test_importing_planning_does_not_load_ray():
    code = (
        "import importlib, pkgutil, sys, planning\n"
        "for m in pkgutil.walk_packages(planning.__path__, 'planning.'):\n"
        "    importlib.import_module(m.name)\n"
        "import scenarios.loader, results, orchestrator.cli\n"
        "orchestrator.cli.build_parser()\n"
        "print('ray' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=300, check=True)
    assert out.stdout.strip() == "False"


def test_planning_is_one_subpackage_per_part_of_the_paper():
    top = sorted(p.stem for p in (ROOT / "planning").glob("*.py"))
    assert top == ["__init__", "_jitcache", "warmup"]  # no flat numerics modules left
    for sub in SUBPACKAGES:
        pkg = importlib.import_module(f"planning.{sub}")
        assert pkg.__doc__, sub
        for name in pkg.__all__:
            assert hasattr(pkg, name), f"planning.{sub}.{name}"


def test_no_import_circles_in_planning():
    graph = _import_graph()
    assert len(graph) > 30
    assert cycles(graph) == []


def test_no_import_circles_in_the_product_or_the_bench():
    graph = _import_graph((*PACKAGES, "benchmarks"))
    assert len(graph) > 150
    assert cycles(graph) == []


def test_the_cycle_finder_finds_a_circle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_public_name_shadows_a_submodule():
    # `from planning.flight import simulator` must give the module, whatever __init__ exports
    for sub in SUBPACKAGES:
        pkg = importlib.import_module(f"planning.{sub}")
        modules = {p.stem for p in (ROOT / "planning" / sub).glob("*.py")}
        assert not modules & set(pkg.__all__), sub


def _own_init_imports(path: Path) -> list[str]:
    """``import`` statements of ``path`` that load the ``__init__`` of its own package or of a
    package above it (``from pkg import x`` or ``import pkg``, ``pkg`` an enclosing package)."""
    parts = path.relative_to(ROOT).parent.parts
    enclosing = {".".join(parts[:i]) for i in range(1, len(parts) + 1)}
    if path.name == "__init__.py":
        enclosing.discard(".".join(parts))  # a package's face imports from its own modules
    out = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module in enclosing:
            out.append(f"{path.relative_to(ROOT)}:{node.lineno}: from {node.module} import "
                       + ", ".join(a.name for a in node.names))
        elif isinstance(node, ast.Import):
            out += [f"{path.relative_to(ROOT)}:{node.lineno}: import {a.name}"
                    for a in node.names if a.name in enclosing]
        elif isinstance(node, ast.ImportFrom) and node.level > 0 and not node.module:
            out.append(f"{path.relative_to(ROOT)}:{node.lineno}: from {'.' * node.level} import")
    return out


def test_no_module_imports_its_own_packages_init():
    offenders = [line for pkg in (*PACKAGES, "benchmarks")
                 for p in sorted((ROOT / pkg).rglob("*.py"))
                 for line in _own_init_imports(p)]
    assert offenders == []


def test_the_own_init_finder_finds_one(tmp_path, monkeypatch):
    pkg = tmp_path / "planning" / "world"
    pkg.mkdir(parents=True)
    (pkg / "scenario.py").write_text(
        "from planning.world import geometry\nimport planning\n"
        "from planning.world.geometry import area\nimport numpy\n")
    (pkg / "__init__.py").write_text("from planning.world.scenario import Scenario\n")
    monkeypatch.setattr(sys.modules[__name__], "ROOT", tmp_path)
    assert _own_init_imports(pkg / "scenario.py") == [
        "planning/world/scenario.py:1: from planning.world import geometry",
        "planning/world/scenario.py:2: import planning"]
    assert _own_init_imports(pkg / "__init__.py") == []


def test_test_files_have_unique_basenames():
    # tests/ has no __init__.py files: pytest imports each test file by its basename, so a
    # second file of the same name in another folder is refused at collection (the whole
    # suite stops there)
    names = [p.name for p in (ROOT / "tests").rglob("test_*.py")]
    assert sorted({n for n in names if names.count(n) > 1}) == []
