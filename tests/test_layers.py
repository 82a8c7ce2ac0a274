"""The package's layers import only downwards.

errors < planner_tables < geo, jsonio, registry < env < vehicle < optim < route, path < scenario < mission
< export < closedloop < report < experiments < cli < __main__.  Every ``import`` counts, also those inside functions (a lazy
import up the layers is still a dependency).  route and path are peers: neither
imports the other (the mission joins them).  Within a package, no two modules
import each other, directly or round a longer circle (imports under
``TYPE_CHECKING`` are for the type checker only and do not count).
"""

from __future__ import annotations

import ast
from pathlib import Path

import uuvplan

ROOT = Path(uuvplan.__file__).parent

#: Rank of each top-level module or package of uuvplan.
RANK = {
    "errors": 0, "uuvplan": 0,
    "geo": 0.5, "jsonio": 0.5, "registry": 0.5, "planner_tables": 0.25,
    "env": 1,
    "vehicle": 1.5,
    "optim": 2,
    "route": 3, "path": 3,
    "scenario": 4,
    "mission": 5,
    "export": 6,
    "closedloop": 6.5,
    "report": 7,
    "experiments": 8,
    "cli": 9,
    "__main__": 10,
}


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "uuvplan"


def _runtime_nodes(tree: ast.AST) -> list[ast.AST]:
    """Every node except those under ``if TYPE_CHECKING:``."""
    out: list[ast.AST] = []
    todo = [tree]
    while todo:
        node = todo.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            todo.extend(node.orelse)
            continue
        out.append(node)
        todo.extend(ast.iter_child_nodes(node))
    return out


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT.parent).with_suffix("")
    return ".".join(rel.parts).removesuffix(".__init__")


def _imports(path: Path, names_too: bool = False) -> list[tuple[int, str]]:
    """``(line, module)`` of every runtime import of a uuvplan module in ``path``;
    ``names_too``: also ``package.name`` for each name of a ``from package import name``."""
    found = []
    package = _module_name(path) if path.name == "__init__.py" else _module_name(path).rsplit(".", 1)[0]
    for node in _runtime_nodes(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and (node.module or node.level):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = str(node.module)
            names = [module] + ([f"{module}.{a.name}" for a in node.names] if names_too else [])
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        found += [(node.lineno, n) for n in names if n == "uuvplan" or n.startswith("uuvplan.")]
    return found


def test_every_module_has_a_layer():
    layers = {p.stem if p.is_file() else p.name for p in ROOT.iterdir()
              if (p.suffix == ".py" or (p.is_dir() and (p / "__init__.py").exists()))}
    layers = {"uuvplan" if name == "__init__" else name for name in layers}
    assert layers <= set(RANK), f"give these a rank in tests/test_layers.py: {sorted(layers - set(RANK))}"


def test_imports_go_down_the_layers():
    bad = []
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT)
        src = "uuvplan" if rel == Path("__init__.py") else rel.parts[0].removesuffix(".py")
        for line, module in _imports(path):
            dst = _layer(module)
            if dst == src:
                continue
            if RANK[dst] >= RANK[src]:
                bad.append(f"{rel}:{line} ({src}) imports {module} ({dst})")
    assert not bad, "imports up or across the layers:\n" + "\n".join(bad)


def test_no_import_circles():
    modules = {_module_name(p): p for p in ROOT.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        own_package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
        targets = {m for _, m in _imports(path, names_too=True) if m in modules and m != name}
        # A module importing its siblings through its own package is not a circle.
        graph[name] = {m for m in targets if not (modules[m].name == "__init__.py" and m == own_package)}
    circles = []
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(node: str, trail: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                circles.append(" -> ".join([*trail[trail.index(nxt):], nxt]))
            elif nxt not in state:
                visit(nxt, [*trail, nxt])
        state[node] = 2

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
    assert not circles, "import circles:\n" + "\n".join(circles)
