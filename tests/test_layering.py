"""The package's layers (docs/layout.md): the simulator imports nothing outside sim/, no module imports
itself back through others, and importing the simulator loads none of the frameworks above it."""

import ast
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = {"keepaway_bench": ROOT / "keepaway_bench", "keepaway_bench.algorithms": ROOT / "algorithms",
            "keepaway_bench.configs": ROOT / "configs"}  # pyproject.toml's package-dir mapping


def _modules() -> dict[str, Path]:
    mods = {}
    for prefix, folder in PACKAGES.items():
        for path in folder.rglob("*.py"):
            parts = list(path.relative_to(folder).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join([prefix, *parts])] = path
    return mods


MODULES = _modules()


def _runtime_imports(tree: ast.AST) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement, in functions too, except those under ``if TYPE_CHECKING:`` (type hints only)."""
    found: list = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    return found


def _imported(name: str, path: Path) -> set[str]:
    """The package's modules that module ``name`` imports (``from pkg import sub`` names pkg.sub, not pkg)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    for node in _runtime_imports(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        else:
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            subs = [f"{module}.{a.name}" for a in node.names if f"{module}.{a.name}" in MODULES]
            targets = subs if subs and len(subs) == len(node.names) else [module, *subs]
        for t in targets:
            while t not in MODULES and "." in t:
                t = t.rpartition(".")[0]
            if t in MODULES and t != name and t.startswith("keepaway_bench"):
                out.add(t)
    return out


GRAPH = {name: _imported(name, path) for name, path in MODULES.items()}


def test_the_simulator_imports_nothing_outside_sim():
    outside = {name: sorted(d for d in deps if not d.startswith("keepaway_bench.sim"))
               for name, deps in GRAPH.items() if name.startswith("keepaway_bench.sim")}
    assert {k: v for k, v in outside.items() if v} == {}
    assert "keepaway_bench.sim.native_policy" in GRAPH["keepaway_bench.sim.engine"]  # the graph sees imports


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_module_imports_itself_back():
    assert _cycles(GRAPH) == []
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": set()}) == [["a", "b"]]  # the check finds a circle


def test_importing_the_simulator_loads_no_framework():
    code = ("import sys, keepaway_bench.sim.engine; "
            "print(sorted(m for m in ('omegaconf', 'gymnasium', 'torch', 'hydra', 'pandas') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_the_gymnasium_ids_register_whichever_is_imported_first():
    for order in ("import keepaway_bench, gymnasium", "import gymnasium, keepaway_bench"):
        code = f"{order}; print(sum(k.startswith('keepaway_bench/') for k in gymnasium.registry))"
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
        assert out.strip() == "6", order
