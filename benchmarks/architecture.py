"""``uavplan bench architecture [--repo DIR]``: the code's shape as figures ([18/18]).

Read from the source alone (no import of the code measured), so the same script measures any
commit's checkout (``git worktree add /tmp/old REV``; ``python -m benchmarks.architecture
--repo /tmp/old``): per package the modules and lines, the largest modules and functions,
each module's project imports (fan-out: module level, in functions and under
``TYPE_CHECKING`` alike), import circles among the modules, the ``typing.Any`` in code and
the modules over the issue's limits (orchestrator 400 lines, planning 800, 15 project
imports). One JSON document on standard output.
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["PACKAGES", "cycles", "import_graph", "main", "measure"]

#: The product's packages, then the bench.
PACKAGES = ("planning", "orchestrator", "workers", "results", "scenarios", "benchmarks")
#: [18/18]'s limits: lines per module by package, project imports per module.
LINE_LIMITS = {"orchestrator": 400, "planning": 800}
FAN_OUT_LIMIT = 15


def _module_name(root: Path, path: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _targets(tree: ast.AST, modules: set[str]) -> set[str]:
    """Modules of ``modules`` that ``tree`` imports (a submodule where a name is one)."""
    out = set()
    for node in ast.walk(tree):
        names = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in modules
                     else node.module for a in node.names]
        out.update(n for n in names if n in modules)
    return out


def _any_uses(tree: ast.AST) -> int:
    """``Any`` names in code (annotations and expressions; not in strings or comments)."""
    return sum(1 for n in ast.walk(tree)
               if (isinstance(n, ast.Name) and n.id == "Any")
               or (isinstance(n, ast.Attribute) and n.attr == "Any"))


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def _files(repo: Path, packages: Sequence[str]) -> dict[str, Path]:
    return {_module_name(repo, p): p for pkg in packages if (repo / pkg).is_dir()
            for p in sorted((repo / pkg).rglob("*.py"))}


def import_graph(repo: Path, packages: Sequence[str] = PACKAGES) -> dict[str, set[str]]:
    """``module -> modules of packages it imports``, every import statement counted.

    A ``from pkg import name`` of a submodule points at the submodule, else at ``pkg``.
    """
    files = _files(repo, packages)
    names = set(files)
    return {m: _targets(ast.parse(p.read_text()), names) - {m} for m, p in files.items()}


def measure(repo: Path) -> dict:
    """The figures of the checkout at ``repo`` (module docstring)."""
    files = _files(repo, PACKAGES)
    trees = {m: ast.parse(p.read_text()) for m, p in files.items()}
    lines = {m: len(p.read_text().splitlines()) for m, p in files.items()}
    graph = import_graph(repo)
    functions = []
    for m, t in trees.items():
        for n in ast.walk(t):
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef):
                functions.append((n.end_lineno - n.lineno + 1, f"{m}.{n.name}"))
    functions.sort(reverse=True)
    product = [m for m in files if m.split(".")[0] != "benchmarks"]
    per_package = {}
    for pkg in PACKAGES:
        mods = [m for m in files if m.split(".")[0] == pkg]
        if mods:
            per_package[pkg] = {"modules": len(mods), "lines": sum(lines[m] for m in mods)}
    over_lines = sorted((m, lines[m]) for m in product
                        if lines[m] > LINE_LIMITS.get(m.split(".")[0], 10**9))
    over_fan = sorted((m, len(graph[m])) for m in product if len(graph[m]) > FAN_OUT_LIMIT)
    return {
        "repo": str(repo),
        "packages": per_package,
        "largest_modules": sorted(((lines[m], m) for m in product), reverse=True)[:8],
        "largest_functions": functions[:8],
        "fan_out_max": max((len(graph[m]), m) for m in product),
        "over_line_limit": over_lines,
        "over_fan_out_limit": over_fan,
        "cycles": cycles(graph),
        "any_in_code": sum(_any_uses(trees[m]) for m in product),
    }


def main(argv: Sequence[str] | None = None) -> int:
    """Print :func:`measure`'s JSON for ``--repo`` (default: this checkout)."""
    ap = argparse.ArgumentParser(prog="uavplan bench architecture", description=__doc__)
    ap.add_argument("--repo", default=str(Path(__file__).resolve().parents[1]),
                    help="checkout to measure (default: this one)")
    args = ap.parse_args(argv)
    print(json.dumps(measure(Path(args.repo)), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
