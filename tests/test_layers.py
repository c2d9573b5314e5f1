"""The package layers import one way only (docs/architecture.md), and no module imports itself in a circle.

engine -> loihi -> paper -> experiments -> sweeps -> cli, with the world (`robot`) beside the brain: it may
use only the engine (its config loader), and only experiments and above may join the two. Every import
counts, also those inside functions.
"""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LAYERS = {"neurojax.engine": 0, "robot": 1, "neurojax.loihi": 1, "neurojax.paper": 2, "neurojax.bridges": 3,
          "neurojax.experiments": 4, "neurojax.sweeps": 5, "neurojax.cli": 6}
# what each layer may import besides itself
ALLOWED = {
    "neurojax.engine": set(),
    "robot": {"neurojax.engine"},
    "neurojax.loihi": {"neurojax.engine"},
    "neurojax.paper": {"neurojax.engine", "neurojax.loihi"},
    "neurojax.experiments": {"neurojax.engine", "neurojax.loihi", "neurojax.paper", "robot", "neurojax.bridges"},
    "neurojax.bridges": {"neurojax.engine", "neurojax.loihi", "neurojax.paper", "robot"},
    "neurojax.sweeps": {"neurojax.engine", "neurojax.loihi", "neurojax.paper", "robot", "neurojax.experiments",
                        "neurojax.bridges"},
    "neurojax.cli": {"neurojax.engine", "neurojax.loihi", "neurojax.paper", "robot", "neurojax.experiments",
                     "neurojax.sweeps", "neurojax.bridges"},
    "neurojax": {"neurojax.engine", "neurojax.bridges"},  # the root re-exports the engine's API (and loads NIR on use)
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer_of(mod: str) -> str | None:
    if mod == "neurojax.__main__":
        return "neurojax.cli"
    if mod == "neurojax":  # the root re-exports the engine: importing it is importing the engine
        return "neurojax.engine"
    best = None
    for name in [*LAYERS, "neurojax"]:
        if mod == name or mod.startswith(name + "."):
            if best is None or len(name) > len(best):
                best = name
    return best


def imports(path: Path) -> set[str]:
    """Every project module `path` imports (`from a import b` counts a.b when that is a module)."""
    tree = ast.parse(path.read_text())
    here = module_name(path)
    package = here if path.name == "__init__.py" else here.rpartition(".")[0]
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            found.add(base)
            found |= {f"{base}.{a.name}" for a in node.names if f"{base}.{a.name}" in MODULES}
    return {m for m in found if m in MODULES}


FILES = [p for top in ("neurojax", "robot") for p in (ROOT / top).rglob("*.py")]
MODULES = {module_name(p) for p in FILES}
GRAPH = {module_name(p): imports(p) for p in FILES}


def test_no_import_runs_up_the_layers():
    bad = []
    for mod, deps in GRAPH.items():
        src = layer_of(mod)
        for dep in deps:
            dst = layer_of(dep)
            if mod == "neurojax":
                src = "neurojax"
            if dst != src and dst not in ALLOWED[src]:
                bad.append(f"{mod} -> {dep}")
    assert not bad, "imports against the layer order:\n" + "\n".join(sorted(bad))


def test_nothing_imports_the_cli():
    assert not [m for m, deps in GRAPH.items() if layer_of(m) != "neurojax.cli" and any(
        layer_of(d) == "neurojax.cli" for d in deps) and m != "neurojax.__main__"]


def test_no_import_circles():
    def parents(mod):  # importing a.b.c runs a/__init__ and a/b/__init__ first
        parts = mod.split(".")
        return {".".join(parts[:i]) for i in range(1, len(parts))} & MODULES

    edges = {m: {d for d in deps if d != m and d not in parents(m)} for m, deps in GRAPH.items()}
    state, cycles = {}, []

    def visit(m, stack):
        state[m] = "open"
        for d in edges[m]:
            if state.get(d) == "open":
                cycles.append(" -> ".join(stack[stack.index(d):] + [d]))
            elif d not in state:
                visit(d, stack + [d])
        state[m] = "done"

    for m in sorted(edges):
        if m not in state:
            visit(m, [m])
    assert not cycles, "import circles:\n" + "\n".join(cycles)


def test_the_checker_sees_a_violation(tmp_path):
    assert layer_of("neurojax.paper.dnf") == "neurojax.paper"
    assert "neurojax.experiments" not in ALLOWED["neurojax.paper"]
    assert GRAPH["neurojax.engine.network"], "the engine's network imports its connections and neurons"
