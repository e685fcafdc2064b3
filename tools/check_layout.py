"""Check the source tree's shape: module size, function size and import cycles.

Run ``python tools/check_layout.py`` (``tests/test_layout.py`` runs it in CI).
It reads the code with :mod:`ast` (nothing is imported) and prints one line per
problem; the exit code is 1 when there is any.

- a module of the installed packages (``mmqp/``, ``viz/``, ``benchmarks/``)
  over :data:`MAX_MODULE_LINES` lines;
- a function or method over :data:`MAX_FUNCTION_LINES` lines, unless it is in
  :data:`LONG_FUNCTIONS` with the reason (the README's design section repeats them);
- an import cycle between modules of ``mmqp``, counting imports inside
  functions too (only ``if TYPE_CHECKING:`` blocks and a package's imports of
  its own submodules do not count).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Folders whose modules are checked.
PACKAGES = ("mmqp", "viz", "benchmarks")

#: Longest module, in lines.
MAX_MODULE_LINES = 600

#: Longest function, in lines (signature, docstring and body).
MAX_FUNCTION_LINES = 80

#: Functions allowed to be longer, as "module:qualified name" -> why.
LONG_FUNCTIONS: dict[str, str] = {}


def _modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py"))


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _functions(tree: ast.AST, prefix: str = ""):
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            name = f"{prefix}{node.name}"
            yield name, node.end_lineno - node.lineno + 1
            yield from _functions(node, f"{name}.")
        elif isinstance(node, ast.ClassDef):
            yield from _functions(node, f"{prefix}{node.name}.")


def _imports(tree: ast.Module, module: str, is_package: bool) -> set[str]:
    """Modules imported anywhere in the module (not under TYPE_CHECKING)."""
    out: set[str] = set()
    package = module if is_package else module.rpartition(".")[0]

    def visit(nodes):
        for node in nodes:
            if isinstance(node, ast.If):
                test = ast.unparse(node.test)
                if "TYPE_CHECKING" not in test:
                    visit(node.body)
                visit(node.orelse)
            elif isinstance(node, ast.Import):
                out.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")
                    anchor = anchor[: len(anchor) - node.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                out.add(base)
                out.update(f"{base}.{alias.name}" for alias in node.names)
            elif not isinstance(node, (ast.Import, ast.ImportFrom)):
                visit(ast.iter_child_nodes(node))

    visit(tree.body)
    return out


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Return one cycle per strongly connected component of more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def strong(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(10_000)
    for v in sorted(graph):
        if v not in index:
            strong(v)
    return found


def problems() -> list[str]:
    """Return every problem found, one line each."""
    out: list[str] = []
    graph: dict[str, set[str]] = {}
    names = {_module_name(p): p for p in _modules()}
    for name, path in names.items():
        text = path.read_text(encoding="utf-8")
        rel = path.relative_to(ROOT)
        lines = text.count("\n") + 1
        if lines > MAX_MODULE_LINES:
            out.append(f"{rel}: {lines} lines (at most {MAX_MODULE_LINES})")
        tree = ast.parse(text, filename=str(rel))
        for func, length in _functions(tree):
            key = f"{name}:{func}"
            if length > MAX_FUNCTION_LINES and key not in LONG_FUNCTIONS:
                out.append(f"{rel}: {func} has {length} lines (at most {MAX_FUNCTION_LINES})")
        if name.startswith("mmqp"):
            is_package = path.name == "__init__.py"
            imported = _imports(tree, name, is_package)
            graph[name] = {
                m
                for m in imported
                if m in names and m != name and not (is_package and m.startswith(f"{name}."))
            }
    for cycle in _cycles(graph):
        out.append("import cycle: " + " -> ".join(cycle))
    return out


def main() -> int:
    """Print the problems; return 1 if there are any."""
    found = problems()
    for line in found:
        print(line)
    if not found:
        print("layout ok")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
