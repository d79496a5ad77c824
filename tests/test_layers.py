"""The import graph of ``python/tofly`` follows "layers and edges" (docs review, section 5; issue 14).

Data flows one way. The modules stack as bottom (errors, defaults, validation, the native core) <
stages (survey, planner, trajectory, ...) < edges (files, plots, the report, the command line); a
module imports only from its own layer or the layers below, and the CLI is imported by nobody.

The graph is read from the source with :mod:`ast`, never by importing anything. It holds every
``import`` and ``from ... import`` in a module, wherever it stands:

- at module level, including inside ``try``/``if`` blocks and class bodies (run at import time);
- inside functions and methods ("deferred"): a deferred import is still a dependency, and hiding a
  cycle in a function is exactly how the command-line modules import each other today;
- inside ``if TYPE_CHECKING:`` ("type-only"): never run, so such imports are left out of the cycle
  check (they are the standard way to annotate across a cycle-free runtime graph), but they count for
  the CLI rule and the layer rules, since a lower layer should not know an upper one's types either;
- ``importlib.import_module("tofly.x")`` and ``__import__("tofly.x")`` with a literal name.

Names are resolved to full module names (``tofly.x.y``). ``from P import name`` is an import of the
submodule ``P.name`` when that module exists, and of ``P`` itself otherwise (an attribute of ``P``):
``from . import _core`` in ``tofly/planner.py`` imports ``tofly._core``, not ``tofly``. Importing
``tofly.x.y`` also runs the ``__init__`` of ``tofly`` and ``tofly.x``, but that is not recorded as an
edge: every submodule would otherwise import its package, and a package's ``__init__`` importing its
own submodules would be a cycle by itself. (A submodule that takes an *attribute* of its package,
``from . import Region``, does get an edge to the package, and with the package importing it back,
a real cycle.)

The layer table is data, just below, so that it is easy to update. A prefix ``p`` stands for the
module ``p`` and every submodule ``p.*`` (not ``p_other``), so modules that do not exist yet
(``tofly.io``, ``tofly.plots``, ``tofly.cli/``, ``tofly.report/``) are placed by it already.
"""

from __future__ import annotations

import ast
import textwrap
from collections import defaultdict, deque
from dataclasses import dataclass
from pathlib import Path

import pytest

PACKAGE = "tofly"
PACKAGE_DIR = Path(__file__).resolve().parent.parent / "python" / PACKAGE

# --- The layer table -----------------------------------------------------------------------------
#: Bottom layer: imports only bottom modules.
BOTTOM = ("tofly.errors", "tofly.defaults", "tofly._validate", "tofly._core")
#: Edges: files, plots, the report, the simulator and the command line. Nothing below them imports them.
EDGES = ("tofly.io", "tofly.plots", "tofly.report", "tofly.cli", "tofly.sim")
#: The command line: imported by no module outside itself.
CLI = "tofly.cli"
#: The package's root (``tofly/__init__.py``): the public face, which re-exports names from every
#: layer (``tofly.stream`` is an edge's function) and is imported by no module of the package.
FACADE = "tofly"
#: Every other module of the package is a stage: it imports bottom modules and stages, no edge.

LAYER_RANK = {"bottom": 0, "stage": 1, "edge": 2, "facade": 3}


def under(module: str, prefix: str) -> bool:
    """``module`` is ``prefix`` or a submodule of it (``tofly.cli.plan`` is under ``tofly.cli``)."""
    return module == prefix or module.startswith(prefix + ".")


def layer(module: str) -> str:
    if module == FACADE:
        return "facade"
    if any(under(module, p) for p in BOTTOM):
        return "bottom"
    if any(under(module, p) for p in EDGES):
        return "edge"
    return "stage"


# --- Reading the graph ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Edge:
    """One import statement of ``src`` that loads ``dst``."""

    src: str
    dst: str
    path: Path
    line: int
    kind: str  # "module", "deferred" (inside a function) or "type-only" (inside if TYPE_CHECKING)
    text: str  # the statement, for messages

    def where(self, root: Path) -> str:
        try:
            shown = self.path.relative_to(root)
        except ValueError:
            shown = self.path
        note = {"module": "", "deferred": ", inside a function", "type-only": ", under TYPE_CHECKING"}
        return f"{shown}:{self.line} `{self.text}`{note[self.kind]}"


def discover(package_dir: Path, package: str = PACKAGE) -> dict[str, Path]:
    """Module name → file, for every ``.py`` under ``package_dir``; native modules (``_core.*.so``,
    ``_core.pyi``) are listed too, with the path of their file, so that imports of them resolve."""
    modules: dict[str, Path] = {}
    for path in sorted(package_dir.rglob("*")):
        if not path.is_file() or "__pycache__" in path.parts:
            continue
        rel = path.relative_to(package_dir)
        stem = rel.name.split(".")[0]
        if rel.suffix == ".py":
            parts = rel.with_suffix("").parts
        elif rel.suffix in (".so", ".pyd", ".pyi"):
            parts = (*rel.parent.parts, stem)
        else:
            continue
        if parts[-1] == "__init__":
            parts = parts[:-1]
        name = ".".join((package, *parts))
        if rel.suffix == ".py" or name not in modules:
            modules[name] = path
    return modules


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


class _Imports(ast.NodeVisitor):
    def __init__(self) -> None:
        self.found: list[tuple[ast.AST, str]] = []  # (node, kind)
        self._function = 0
        self._type_checking = 0

    def _kind(self) -> str:
        return "type-only" if self._type_checking else ("deferred" if self._function else "module")

    def visit_FunctionDef(self, node: ast.AST) -> None:
        self._function += 1
        self.generic_visit(node)
        self._function -= 1

    visit_AsyncFunctionDef = visit_FunctionDef
    visit_Lambda = visit_FunctionDef

    def visit_If(self, node: ast.If) -> None:
        test = node.test
        negated = isinstance(test, ast.UnaryOp) and isinstance(test.op, ast.Not)
        if _is_type_checking(test.operand if negated else test):  # type: ignore[attr-defined]
            self.visit(node.test)
            typed, runtime = (node.orelse, node.body) if negated else (node.body, node.orelse)
            self._type_checking += 1
            for child in typed:
                self.visit(child)
            self._type_checking -= 1
            for child in runtime:
                self.visit(child)
        else:
            self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        self.found.append((node, self._kind()))

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        self.found.append((node, self._kind()))

    def visit_Call(self, node: ast.Call) -> None:
        f = node.func
        name = f.attr if isinstance(f, ast.Attribute) else getattr(f, "id", None)
        if name in ("import_module", "__import__") and node.args:
            arg = node.args[0]
            if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                self.found.append((node, self._kind()))
        self.generic_visit(node)


def _resolve_base(module: str, is_package: bool, level: int, target: str | None, path: Path) -> str:
    """The absolute name of ``from <level dots><target> import ...`` written in ``module``."""
    if level == 0:
        return target or ""
    parts = module.split(".") if is_package else module.split(".")[:-1]
    if level - 1 > len(parts) - 1:
        raise AssertionError(f"{path}: relative import beyond the top-level package")
    base = parts[: len(parts) - (level - 1)]
    return ".".join(base + ([target] if target else []))


def module_imports(module: str, path: Path, known: set[str], package: str = PACKAGE) -> list[Edge]:
    """Every import of ``package`` modules in the file of ``module``, resolved to full names."""
    source = path.read_text(encoding="utf-8")
    tree = ast.parse(source, filename=str(path))
    visitor = _Imports()
    visitor.visit(tree)
    is_package = path.name == "__init__.py"
    edges: list[Edge] = []
    seen: set[tuple[str, int]] = set()

    def add(dst: str, node: ast.AST, kind: str) -> None:
        # One edge per statement and target (`from .x import a, b` is one import of tofly.x).
        if under(dst, package) and dst != module and (dst, node.lineno) not in seen:
            seen.add((dst, node.lineno))
            text = ast.get_source_segment(source, node) or ast.unparse(node)
            edges.append(Edge(module, dst, path, node.lineno, kind, " ".join(text.split())))

    for node, kind in visitor.found:
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node, kind)
        elif isinstance(node, ast.ImportFrom):
            if node.module == "__future__":
                continue
            base = _resolve_base(module, is_package, node.level, node.module, path)
            for alias in node.names:
                sub = f"{base}.{alias.name}" if base else alias.name
                add(sub if sub in known else base, node, kind)
        else:  # importlib.import_module / __import__ with a literal name
            name = node.args[0].value  # type: ignore[attr-defined]
            if name.startswith("."):
                dots = len(name) - len(name.lstrip("."))
                name = _resolve_base(module, is_package, dots, name.lstrip(".") or None, path)
            add(name, node, kind)
    return edges


def build_graph(package_dir: Path, package: str = PACKAGE) -> tuple[dict[str, Path], list[Edge]]:
    modules = discover(package_dir, package)
    known = set(modules)
    edges = [e for m, p in modules.items() if p.suffix == ".py" for e in module_imports(m, p, known, package)]
    return modules, edges


# --- The checks (each returns readable violations; empty means the rule holds) -------------------
def cli_violations(edges: list[Edge], root: Path) -> list[str]:
    return [
        f"{e.src} imports the CLI module {e.dst}: {e.where(root)}"
        for e in edges
        if under(e.dst, CLI) and not under(e.src, CLI)
    ]


def _sccs(nodes: set[str], succ: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    out: list[list[str]] = []
    counter = 0
    for start in sorted(nodes):
        if start in index:
            continue
        work = [(start, iter(sorted(succ[start])))]
        index[start] = low[start] = counter
        counter += 1
        stack.append(start)
        on_stack.add(start)
        while work:
            v, it = work[-1]
            for w in it:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(succ[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    out.append(sorted(comp))
    return out


def _shortest_cycle(start: str, succ: dict[str, set[str]], inside: set[str]) -> list[str]:
    """A shortest path start → ... → start within ``inside`` (breadth first)."""
    prev: dict[str, str] = {}
    queue = deque([start])
    seen = {start}
    while queue:
        v = queue.popleft()
        for w in sorted(succ[v] & inside):
            if w == start:
                path = [v]
                while path[-1] != start:
                    path.append(prev[path[-1]])
                return [*reversed(path), start]
            if w not in seen:
                seen.add(w)
                prev[w] = v
                queue.append(w)
    raise AssertionError(f"{start} is in no cycle")


def cycle_violations(edges: list[Edge], root: Path) -> list[str]:
    """One message per strongly connected component of more than one module, with a shortest cycle
    through its first module as a chain, and every import statement inside the component."""
    runtime = [e for e in edges if e.kind != "type-only"]
    succ: dict[str, set[str]] = defaultdict(set)
    for e in runtime:
        succ[e.src].add(e.dst)
    nodes = set(succ) | {d for s in list(succ) for d in succ[s]}
    out = []
    for comp in _sccs(nodes, succ):
        if len(comp) < 2:
            continue
        inside = set(comp)
        chain = _shortest_cycle(comp[0], succ, inside)
        hops = []
        for a, b in zip(chain, chain[1:], strict=False):
            first = min((e for e in runtime if (e.src, e.dst) == (a, b)), key=lambda e: e.line)
            hops.append(f"    {a} -> {b}   ({first.where(root)})")
        all_edges = sorted((e for e in runtime if e.src in inside and e.dst in inside),
                           key=lambda e: (e.src, e.dst, e.line))
        out.append(
            f"import cycle among {{{', '.join(comp)}}}:\n  {' -> '.join(chain)}\n" + "\n".join(hops)
            + "\n  every import inside this cycle:\n"
            + "\n".join(f"    {e.src} -> {e.dst}   ({e.where(root)})" for e in all_edges)
        )
    return out


def layer_violations(edges: list[Edge], root: Path) -> list[str]:
    """A bottom module importing anything but bottom modules, a stage importing an edge, any module
    importing the package's root (the facade)."""
    out = []
    for e in edges:
        src, dst = layer(e.src), layer(e.dst)
        if LAYER_RANK[dst] > LAYER_RANK[src]:
            out.append(f"{e.src} ({src}) imports {e.dst} ({dst}): {e.where(root)}")
    return out


def _fail(title: str, violations: list[str]) -> str:
    return f"{title} ({len(violations)}):\n" + "\n".join(violations)


# --- The package's own graph ---------------------------------------------------------------------
ROOT = PACKAGE_DIR.parent.parent
MODULES, EDGES_FOUND = build_graph(PACKAGE_DIR)


def test_the_graph_is_read() -> None:
    """Guards the other tests against a parser that silently finds nothing."""
    assert {"tofly", "tofly._core", "tofly.errors", "tofly.defaults"} <= set(MODULES)
    pairs = {(e.src, e.dst) for e in EDGES_FOUND}
    assert ("tofly.defaults", "tofly._core") in pairs  # `from . import _core`: the submodule
    assert ("tofly", "tofly.errors") in pairs
    assert ("tofly.defaults", "tofly") not in pairs


def test_nothing_imports_the_cli() -> None:
    violations = cli_violations(EDGES_FOUND, ROOT)
    if violations:
        pytest.fail(_fail(f"modules outside {CLI} import it", violations), pytrace=False)


def test_no_import_cycle() -> None:
    violations = cycle_violations(EDGES_FOUND, ROOT)
    if violations:
        pytest.fail(_fail("import cycles among tofly modules (type-only imports excluded)", violations),
                    pytrace=False)


def test_layers() -> None:
    violations = layer_violations(EDGES_FOUND, ROOT)
    if violations:
        pytest.fail(_fail("imports against the layer order bottom < stage < edge", violations), pytrace=False)


# --- The checks can fail ---------------------------------------------------------------------------
SYNTHETIC = {
    "__init__.py": """
        from . import planner
        from .errors import ToflyError
    """,
    "errors.py": "class ToflyError(Exception): ...\n",
    "_core.pyi": "def steer() -> None: ...\n",
    # The submodule _core, not the package: no cycle with __init__, which imports defaults' importers.
    "defaults.py": "from . import _core\n",
    "_validate.py": "from .survey import patterns  # bottom importing a stage\n",
    "planner.py": """
        from . import _core, defaults
        from .survey import lawnmower
        def main():
            from .cli import run  # a stage importing the CLI, hidden in a function
    """,
    "survey/__init__.py": "from .patterns import lawnmower\n",
    "survey/patterns.py": """
        from ..trajectory import Flight
        def lawnmower(): ...
    """,
    "trajectory.py": """
        def f():
            import tofly.survey.patterns  # a deferred cycle: patterns <-> trajectory
        Flight = object
    """,
    "verify.py": """
        from typing import TYPE_CHECKING
        if TYPE_CHECKING:
            from .checks import Thing
            from tofly.cli import parser  # type-only, still the CLI
    """,
    "checks.py": """
        from . import verify
        from .io.files import write  # an edge that does not exist yet
        Thing = 1
    """,
    "cli/__init__.py": """
        from . import plan
        from .. import planner
    """,
    "cli/plan.py": """
        import importlib
        from tofly.cli import common
        importlib.import_module("tofly.report")
    """,
    "cli/common.py": "",
    "analysis.py": """
        def quality():
            from tofly import planner  # the submodule: fine
            from . import Region  # an attribute of the facade: the root imported from inside
    """,
}


def test_the_checks_catch_a_synthetic_package(tmp_path: Path) -> None:
    pkg = tmp_path / "tofly"
    for name, text in SYNTHETIC.items():
        (pkg / name).parent.mkdir(parents=True, exist_ok=True)
        (pkg / name).write_text(textwrap.dedent(text).lstrip("\n"), encoding="utf-8")
    modules, edges = build_graph(pkg)
    assert "tofly._core" in modules and "tofly.cli.plan" in modules
    pairs = {(e.src, e.dst, e.kind) for e in edges}
    assert ("tofly.defaults", "tofly._core", "module") in pairs
    assert ("tofly.trajectory", "tofly.survey.patterns", "deferred") in pairs
    assert ("tofly.cli.plan", "tofly.report", "module") in pairs  # importlib with a literal name

    cli = cli_violations(edges, tmp_path)
    assert [v.split(":")[0] for v in cli] == [
        "tofly.planner imports the CLI module tofly.cli",
        "tofly.verify imports the CLI module tofly.cli",
    ], cli
    assert "tofly/planner.py:4 `from .cli import run`, inside a function" in cli[0]
    assert "under TYPE_CHECKING" in cli[1]

    cycles = cycle_violations(edges, tmp_path)
    # Two cycles: patterns <-> trajectory (one side deferred), and the stage that imports the CLI,
    # which imports it back. Not cycles: defaults -> _core (the submodule, not the package __init__
    # that imports defaults' importers), the package __init__s importing their own submodules, and
    # verify <-> checks, whose verify -> checks side is type-only.
    assert [c.split(":")[0] for c in cycles] == [
        "import cycle among {tofly.survey.patterns, tofly.trajectory}",
        "import cycle among {tofly.cli, tofly.planner}",
    ], cycles
    assert "tofly.survey.patterns -> tofly.trajectory -> tofly.survey.patterns" in cycles[0]
    assert "tofly/trajectory.py:2 `import tofly.survey.patterns`, inside a function" in cycles[0]
    assert "tofly.cli -> tofly.planner -> tofly.cli" in cycles[1]

    layers = layer_violations(edges, tmp_path)
    assert sorted(v.split(":")[0] for v in layers) == [
        "tofly._validate (bottom) imports tofly.survey.patterns (stage)",
        "tofly.analysis (stage) imports tofly (facade)",
        "tofly.checks (stage) imports tofly.io.files (edge)",
        "tofly.planner (stage) imports tofly.cli (edge)",
        "tofly.verify (stage) imports tofly.cli (edge)",
    ], layers


def test_import_tofly_loads_no_edge_and_stream_is_the_io_function() -> None:
    # Run in a fresh interpreter: this test session has imported everything already.
    import subprocess
    import sys

    code = (
        "import sys, tofly\n"
        "edges = sorted(m for m in sys.modules if m.startswith(('tofly.io', 'tofly.cli', 'tofly.report', "
        "'tofly.plots')))\n"
        "assert not edges, edges\n"
        "import tofly.io.mavlink\n"
        "assert tofly.stream is tofly.io.mavlink.stream\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
