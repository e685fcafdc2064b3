"""Check the source tree's shape: sizes, layers and import cycles.

Run ``python tools/check_layout.py`` (``tests/test_layout.py`` runs it in CI).
It reads the code with :mod:`ast` (nothing is imported) and prints one line per
problem; the exit code is 1 when there is any.

- a module of the installed packages (``mmqp/``, ``viz/``, ``benchmarks/``)
  over :data:`MAX_MODULE_LINES` lines;
- a function or method over :data:`MAX_FUNCTION_LINES` lines, unless it is in
  :data:`LONG_FUNCTIONS` with the reason;
- a module of ``mmqp`` (``viz/`` and ``benchmarks/`` are installed as
  ``mmqp.viz`` and ``mmqp.benchmarks``) that no layer of :data:`LAYERS` holds;
- an import that points up the layers: at module level always, inside a function
  unless :data:`DECLARED` names it with its reason. Imports under
  ``if TYPE_CHECKING:`` may point up, as long as they close no cycle;
- an import cycle between modules of ``mmqp``, counting imports inside functions
  and type-only ones (a cycle that only ``TYPE_CHECKING`` imports close is named
  so). A package's ``TYPE_CHECKING`` imports of its own submodules (the names its
  lazy face hands on) do not count;
- a module of ``mmqp`` that imports a name from a package's lazy face
  (``_SOURCES`` or ``_LAZY``) instead of from the module that defines it: the
  face hides the edge, so the checks above would not see it.
"""

from __future__ import annotations

import ast
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import NamedTuple

ROOT = Path(__file__).resolve().parents[1]

#: Folders whose modules are checked, and the name each is installed under.
PACKAGES = {"mmqp": "mmqp", "viz": "mmqp.viz", "benchmarks": "mmqp.benchmarks"}

#: Longest module, in lines.
MAX_MODULE_LINES = 600

#: Longest function, in lines (signature, docstring and body).
MAX_FUNCTION_LINES = 80

#: Functions allowed to be longer, as "module:qualified name" -> why.
LONG_FUNCTIONS: dict[str, str] = {}

#: The layers, from the ground up. A module belongs to the layer of the longest
#: entry that names it or its package ("mmqp" itself names the package's face only).
#: An import may point to its own layer or below.
LAYERS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("foundation", ("mmqp._version", "mmqp.errors", "mmqp.checks", "mmqp.registry", "mmqp.files")),
    ("models", ("mmqp.actuators", "mmqp.energy", "mmqp.path", "mmqp.robot")),
    ("plant", ("mmqp.plant",)),
    (
        "control",
        (
            "mmqp.limits",
            "mmqp.resolve",
            "mmqp.speed",
            "mmqp.secondary",
            "mmqp.plan",
            "mmqp.controller",
        ),
    ),
    ("results", ("mmqp.results",)),
    ("settings", ("mmqp.options", "mmqp.scenario", "mmqp.config", "mmqp.sanity")),
    ("spine", ("mmqp.build", "mmqp.sim")),
    ("studies", ("mmqp.bound", "mmqp.experiments", "mmqp.benchmarks", "mmqp.viz")),
    ("commands", ("mmqp.cli", "mmqp._entry", "mmqp.benchmarks.bench")),
    ("face", ("mmqp",)),
)

#: Upward imports allowed inside a function, as (importer, imported) -> why.
#: Why the planner (mmqp.plan, a control family: the ``planned`` speed law and secondary
#: are built by the controller's registries) imports the bound's program inside functions.
_PLAN_SOLVES_THE_BOUND = (
    "the planner solves the bound's program (mmqp.bound) window by window; it is imported "
    "only when a plan is made, so the registries stay light"
)

DECLARED: dict[tuple[str, str], str] = {
    ("mmqp.plan.windows", "mmqp.bound.compute"): _PLAN_SOLVES_THE_BOUND,
    ("mmqp.plan.windows", "mmqp.bound.problem"): _PLAN_SOLVES_THE_BOUND,
    ("mmqp.plan.windows", "mmqp.bound.to_run"): _PLAN_SOLVES_THE_BOUND,
    ("mmqp.plan.windows", "mmqp.scenario"): (
        "the planner builds its own scenario (the controller's fields at their defaults)"
    ),
    ("mmqp.plan.make", "mmqp.bound.compute"): _PLAN_SOLVES_THE_BOUND,
    ("mmqp.plan.make", "mmqp.bound.warm"): _PLAN_SOLVES_THE_BOUND,
    ("mmqp.plan.make", "mmqp.build"): (
        "the planner builds the robot, path and start a scenario names, as a run would"
    ),
    ("mmqp.speed.energy.ident", "mmqp.build"): (
        "the energy law's identification runs the simulator on the metered plant"
    ),
    ("mmqp.speed.energy.ident", "mmqp.sim"): (
        "the energy law's identification runs the simulator on the metered plant"
    ),
}


class Import(NamedTuple):
    """One imported module (or ``package.name``) and how it is imported."""

    target: str
    line: int
    kind: str  # "module" (module level), "function" (inside a def) or "type" (TYPE_CHECKING)
    names: tuple[str, ...]  # the names of a ``from`` import, else ()


def _modules(root: Path) -> list[Path]:
    return sorted(p for folder in PACKAGES for p in (root / folder).rglob("*.py"))


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join([PACKAGES[parts[0]], *parts[1:]])


def _functions(tree: ast.AST, prefix: str = "") -> Iterator[tuple[str, int]]:
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            name = f"{prefix}{node.name}"
            yield name, (node.end_lineno or node.lineno) - node.lineno + 1
            yield from _functions(node, f"{name}.")
        elif isinstance(node, ast.ClassDef):
            yield from _functions(node, f"{prefix}{node.name}.")


def _imports(tree: ast.Module, module: str, is_package: bool) -> list[Import]:
    """Every import of the module, with where it stands."""
    out: list[Import] = []
    package = module if is_package else module.rpartition(".")[0]

    def visit(nodes: list[ast.stmt] | Iterator[ast.AST], kind: str) -> None:
        for node in nodes:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                visit(node.body, "type")
                visit(node.orelse, kind)
            elif isinstance(node, ast.Import):
                out.extend(Import(alias.name, node.lineno, kind, ()) for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    anchor = package.split(".")
                    anchor = anchor[: len(anchor) - node.level + 1]
                    base = ".".join([*anchor, base] if base else anchor)
                names = tuple(alias.name for alias in node.names)
                out.append(Import(base, node.lineno, kind, names))
                out.extend(Import(f"{base}.{name}", node.lineno, kind, ()) for name in names)
            elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                visit(ast.iter_child_nodes(node), "type" if kind == "type" else "function")
            else:
                visit(ast.iter_child_nodes(node), kind)

    visit(tree.body, "module")
    return out


def _of_submodules(imp: Import, names: dict[str, Path]) -> bool:
    """Whether ``from package import a, b`` imports submodules only (the edges go to them)."""
    return bool(imp.names) and all(f"{imp.target}.{n}" in names for n in imp.names)


def _lazy_names(tree: ast.Module) -> dict[str, str]:
    """The names a lazy face hands on (its ``_SOURCES`` or ``_LAZY`` table) -> where from."""
    for node in tree.body:
        target = node.target if isinstance(node, ast.AnnAssign) else None
        if isinstance(node, ast.Assign) and len(node.targets) == 1:
            target = node.targets[0]
        value = getattr(node, "value", None)
        if (
            isinstance(target, ast.Name)
            and target.id in ("_SOURCES", "_LAZY")
            and isinstance(value, ast.Dict)
        ):
            return {
                k.value: v.value
                for k, v in zip(value.keys, value.values, strict=True)
                if isinstance(k, ast.Constant) and isinstance(v, ast.Constant)
            }
    return {}


def layer_of(module: str) -> int | None:
    """Index in :data:`LAYERS` of the layer that holds ``module``, or None."""
    best: tuple[int, int] | None = None
    for index, (_, entries) in enumerate(LAYERS):
        for entry in entries:
            exact = module == entry
            inside = entry != "mmqp" and module.startswith(f"{entry}.")
            if (exact or inside) and (best is None or len(entry) > best[1]):
                best = (index, len(entry))
    return None if best is None else best[0]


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
        for w in sorted(graph.get(v, ())):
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


def _layer_problems(
    name: str, rel: Path, imports: list[Import], names: dict[str, Path]
) -> Iterator[str]:
    """Upward imports of one module of ``mmqp``."""
    own = layer_of(name)
    if own is None:
        yield f"{rel}: {name} is in no layer of LAYERS (tools/check_layout.py)"
        return
    for imp in imports:
        if imp.target not in names or imp.kind == "type":
            continue
        other = layer_of(imp.target)
        if other is None or other <= own:
            continue
        where = f"{rel}:{imp.line}: {name} ({LAYERS[own][0]}) imports {imp.target}"
        if imp.kind == "module":
            yield f"{where} ({LAYERS[other][0]}) at module level: an import only points down"
        elif (name, imp.target) not in DECLARED:
            yield f"{where} ({LAYERS[other][0]}): upward, and not in DECLARED"


def problems(root: Path = ROOT) -> list[str]:
    """Return every problem found in the tree at ``root``, one line each."""
    out: list[str] = []
    names = {_module_name(p, root): p for p in _modules(root)}
    trees = {name: ast.parse(p.read_text(encoding="utf-8"), str(p)) for name, p in names.items()}
    faces = {name: _lazy_names(tree) for name, tree in trees.items()}
    everything: dict[str, set[str]] = {}
    at_run_time: dict[str, set[str]] = {}
    for name, path in names.items():
        rel = path.relative_to(root)
        lines = path.read_text(encoding="utf-8").count("\n") + 1
        if lines > MAX_MODULE_LINES:
            out.append(f"{rel}: {lines} lines (at most {MAX_MODULE_LINES})")
        for func, length in _functions(trees[name]):
            if length > MAX_FUNCTION_LINES and f"{name}:{func}" not in LONG_FUNCTIONS:
                out.append(f"{rel}: {func} has {length} lines (at most {MAX_FUNCTION_LINES})")
        is_package = path.name == "__init__.py"
        imports = [
            imp for imp in _imports(trees[name], name, is_package) if not _of_submodules(imp, names)
        ]
        out.extend(_layer_problems(name, rel, imports, names))
        for imp in imports:
            hidden = [n for n in imp.names if n in faces.get(imp.target, {})]
            if hidden and imp.target != name and not imp.target.startswith(f"{name}."):
                out.append(
                    f"{rel}:{imp.line}: {name} imports {', '.join(hidden)} from the face "
                    f"{imp.target}; import from the module that defines it"
                )
        for imp in imports:
            if imp.target not in names or imp.target == name:
                continue
            if is_package and imp.target.startswith(f"{name}.") and imp.kind == "type":
                continue  # the names a lazy face declares for type checkers
            everything.setdefault(name, set()).add(imp.target)
            if imp.kind != "type":
                at_run_time.setdefault(name, set()).add(imp.target)
    run_time_cycles = _cycles(at_run_time)
    for cycle in run_time_cycles:
        out.append("import cycle: " + " -> ".join(cycle))
    for cycle in _cycles(everything):
        if not any(set(c) <= set(cycle) for c in run_time_cycles):
            out.append("type-only import cycle: " + " -> ".join(cycle))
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
