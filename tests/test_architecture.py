"""The package's shape: one-way layers, no import cycle, small modules, one error base."""

import ast
import functools
import importlib
import inspect
import pkgutil
from pathlib import Path

import pytest

import rrp_arm
from rrp_arm import exceptions

PACKAGE = Path(rrp_arm.__file__).parent
LAYERS = ("arm", "verify", "motion", "control", "sim", "study", "io", "app")
"""Subpackages from the bottom up: each may import only from those before it (and itself)."""
FOUNDATION = ("_version", "_validation", "_process", "exceptions")
"""Top-level modules every layer may use; they import no layer."""
MAX_LINES = 330  # "about 300": the closed form and the checker are one concept each, near it


@functools.cache  # the package's files do not change during a run: one walk of its tree
def modules() -> dict[str, Path]:
    return {
        ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts): path
        for path in PACKAGE.rglob("*.py")
    }


def imports(path: Path) -> set[str]:
    """Modules of rrp_arm that a file imports (at any depth, lazy imports included)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("rrp_arm"):
            found.add(node.module)
            found |= {f"{node.module}.{a.name}" for a in node.names}
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("rrp_arm")}
    return {m for m in found if m in modules() or m.removesuffix(".__init__") in _packages()}


@functools.cache
def _packages() -> set[str]:
    return {m.removesuffix(".__init__") for m in modules() if m.endswith("__init__")}


def layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in LAYERS else None


def test_ls_shows_the_layers():
    assert {p.name for p in PACKAGE.iterdir() if p.is_dir() and p.name != "__pycache__"} == set(
        LAYERS
    )


@pytest.mark.parametrize("module", sorted(m for m in modules() if layer(m)))
def test_a_layer_imports_only_from_below(module):
    own = LAYERS.index(layer(module))
    for target in imports(modules()[module]):
        assert target != "rrp_arm", f"{module} imports the package root (the public API)"
        if target.split(".")[1] in FOUNDATION:
            continue
        other = layer(target)
        assert other is not None, f"{module} imports {target}, which is in no layer"
        assert LAYERS.index(other) <= own, f"{module} ({layer(module)}) imports {target}"


@pytest.mark.parametrize("module", FOUNDATION)
def test_the_foundation_imports_no_layer(module):
    assert not [t for t in imports(PACKAGE / f"{module}.py") if layer(t)]


def test_no_import_cycle():
    graph = {
        m.removesuffix(".__init__"): {t.removesuffix(".__init__") for t in imports(p)}
        for m, p in modules().items()
    }
    # A package's __init__ re-exports its modules; a module importing its own package's
    # __init__ would be a cycle, and is caught here like any other.
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if nxt == node or nxt == "rrp_arm":
                continue
            assert state.get(nxt) != 1, "import cycle: " + " -> ".join([*path, node, nxt])
            if nxt not in state:
                visit(nxt, [*path, node])
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node, [])


@pytest.mark.parametrize("module", sorted(modules()))
def test_modules_stay_small(module):
    lines = modules()[module].read_text(encoding="utf-8").count("\n")
    assert lines <= MAX_LINES, f"{module} has {lines} lines"


def test_every_error_lives_in_one_module_and_derives_from_one_base():
    for info in pkgutil.walk_packages(rrp_arm.__path__, "rrp_arm."):
        if info.name == "rrp_arm.__main__":  # importing it runs the command line
            continue
        module = importlib.import_module(info.name)
        for name, obj in vars(module).items():
            # A private exception (solve_ivp's escape hatch) never leaves its module.
            if name.startswith("_"):
                continue
            if inspect.isclass(obj) and issubclass(obj, Exception) and obj.__module__ == info.name:
                assert info.name == "rrp_arm.exceptions", f"{info.name}.{name} is an error class"
    errors = [obj for obj in vars(exceptions).values()
              if inspect.isclass(obj) and issubclass(obj, Exception)]  # fmt: skip
    assert all(
        issubclass(e, exceptions.RRPArmError) for e in errors if e.__module__ == exceptions.__name__
    )
    exported = {name for name in rrp_arm.__all__ if name.endswith("Error")}
    defined = {e.__name__ for e in errors if e.__module__ == exceptions.__name__}
    assert exported == defined
