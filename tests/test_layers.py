"""The package's layers import only downwards, and no module imports itself back through others.

base (config, errors, io) < envs (the task) < training (what every loop is made of) < algos (the
methods) < tools (what users run): so the grid world can be reused without training, training
without any one method, and no training code depends on a tool."""

import ast
from pathlib import Path

import clars

PACKAGE = Path(clars.__file__).parent
LAYERS = {"config": 0, "errors": 0, "io": 0, "envs": 1, "training": 2, "algos": 3, "tools": 4}


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {module_name(p): p for p in PACKAGE.rglob("*.py")}


def imports_of(path: Path) -> set[str]:
    """The clars modules ``path`` imports, anywhere in it (a lazy import is an import too);
    ``from clars.envs import oracle`` imports the module clars.envs.oracle, not the package."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "clars":
            names = {f"{node.module}.{a.name}" for a in node.names}
            found |= (names & MODULES.keys()) or {node.module}
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.split(".")[0] == "clars")
    return found


GRAPH = {name: {m for m in imports_of(path) if m in MODULES and m != name} for name, path in MODULES.items()}


def layer(name: str) -> int | None:
    parts = name.split(".")
    return LAYERS.get(parts[1]) if len(parts) > 1 else None


def test_every_module_sits_in_a_layer():
    assert {name for name in MODULES if name != "clars" and layer(name) is None} == set()


def test_no_module_imports_a_layer_above_its_own():
    upward = sorted(f"{name} imports {m}" for name, deps in GRAPH.items() if layer(name) is not None
                    for m in deps if layer(m) is not None and layer(m) > layer(name))
    assert upward == []


def test_no_import_circle():
    def visit(name, path):
        if name in path:
            return [*path[path.index(name):], name]
        for dep in sorted(GRAPH[name]):
            circle = visit(dep, [*path, name])
            if circle:
                return circle
        return None

    circles = [c for c in (visit(name, []) for name in sorted(GRAPH)) if c]
    assert circles == []
