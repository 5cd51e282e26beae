"""The package's shape: layers that import one way, no import cycles (not even through type-only
or function-level imports), no private names across modules, small modules, tests that mirror
the layers."""

from __future__ import annotations

import ast
import functools
from pathlib import Path

import pytest

import pidga

ROOT = Path(pidga.__file__).parent
TESTS = Path(__file__).parent
MAX_LINES = 400

#: Each subpackage's floor: a module may import its own layer and the floors below it, never
#: a higher one nor another layer of the same floor (sim and optim are independent).
LAYERS = {
    "model": 1,
    "control": 2,
    "sim": 3,
    "optim": 3,
    "analysis": 4,
    "outputs": 4,
    "tuning": 5,
    "ident": 5,
    "deploy": 6,
    "cli": 7,
}
#: Modules directly in ``pidga/``: the errors and the start-up guard (floor 0, importable from
#: anywhere) and the package itself (above everything: nothing inside may import it).
TOP_LEVEL = {"pidga.exceptions": 0, "pidga.startup": 0, "pidga": 8}


@functools.cache
def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(name: str, path: Path, *, runtime_only: bool) -> list[tuple[str, list[str]]]:
    """(module, imported names) of a module's pidga imports: all of them (module level,
    ``if TYPE_CHECKING:`` blocks and inside functions), or only those that run at import time."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found: list[tuple[str, list[str]]] = []

    def absolute(node: ast.ImportFrom) -> str | None:
        if node.level:
            base = package.split(".")
            base = base[: len(base) - node.level + 1]
            return ".".join(base + ([node.module] if node.module else []))
        return node.module if node.module and node.module.split(".")[0] == "pidga" else None

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test) and runtime_only:
                continue
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                if not runtime_only or isinstance(node, ast.ClassDef):
                    visit(node.body)
                continue
            if isinstance(node, ast.ImportFrom) and (target := absolute(node)) is not None:
                modules = _modules()
                for alias in node.names:
                    # ``from pidga.sim import native`` imports a module, not a name.
                    if f"{target}.{alias.name}" in modules:
                        found.append((f"{target}.{alias.name}", []))
                    else:
                        found.append((target, [alias.name]))
            elif isinstance(node, ast.Import):
                found.extend((a.name, []) for a in node.names if a.name.split(".")[0] == "pidga")
            for field in ("body", "orelse", "finalbody"):
                inner = getattr(node, field, None)
                if isinstance(inner, list) and not isinstance(node, (ast.FunctionDef, ast.ClassDef)):
                    visit(inner)
            for handler in getattr(node, "handlers", []):
                visit(handler.body)

    visit(tree.body)
    return found


def _graph(runtime_only: bool = False) -> dict[str, set[str]]:
    modules = _modules()
    return {
        name: {t for t, _ in _imports(name, path, runtime_only=runtime_only) if t in modules and t != name}
        for name, path in modules.items()
    }


def layer_of(module: str) -> tuple[str, int]:
    """(layer name, floor) of a pidga module."""
    if module in TOP_LEVEL:
        return module, TOP_LEVEL[module]
    sub = module.split(".")[1]
    if sub not in LAYERS:
        raise AssertionError(f"{module} is in no layer (the layers: {', '.join(LAYERS)})")
    return sub, LAYERS[sub]


def layer_violations(graph: dict[str, set[str]]) -> list[str]:
    """Every import that goes up a floor, or sideways into another layer of the same floor."""
    bad = []
    for importer, targets in sorted(graph.items()):
        layer, floor = layer_of(importer)
        for target in sorted(targets):
            t_layer, t_floor = layer_of(target)
            if t_floor > floor or (t_floor == floor and t_layer != layer and floor > 0):
                bad.append(f"{importer} ({layer}, floor {floor}) imports {target} ({t_layer}, floor {t_floor})")
    return bad


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def walk(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := walk(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for name in sorted(graph):
        if name not in state and (cycle := walk(name)):
            return cycle
    return None


def test_only_the_errors_and_the_startup_guard_sit_at_the_top():
    loose = sorted(p.name for p in ROOT.glob("*.py"))
    assert loose == ["__init__.py", "exceptions.py", "startup.py"], loose


def test_every_module_is_in_a_layer_and_every_layer_says_what_it_may_import():
    for name in _modules():
        layer_of(name)
    for layer in LAYERS:
        doc = ast.get_docstring(ast.parse((ROOT / layer / "__init__.py").read_text())) or ""
        assert "may import" in doc or "imports only" in doc, (
            f"pidga/{layer}/__init__.py does not say what it may import"
        )


def test_imports_run_one_way_through_the_layers():
    # Every import counts: at import time, inside functions and for type checking alone.
    assert not layer_violations(_graph()), layer_violations(_graph())


def test_the_layer_check_catches_an_upward_and_a_sideways_import():
    # The rule itself, on a made-up graph: sim importing tuning (up) and optim (sideways) fail,
    # sim importing control (down) or the errors passes, and nothing may import the package root.
    graph = {
        "pidga.sim.rollout": {"pidga.tuning.tune", "pidga.optim.ga", "pidga.control.gains", "pidga.exceptions"},
        "pidga.model.robot": {"pidga"},
    }
    bad = layer_violations(graph)
    assert len(bad) == 3, bad
    assert any("pidga.tuning.tune" in b for b in bad) and any("pidga.optim.ga" in b for b in bad)
    with pytest.raises(AssertionError, match="in no layer"):
        layer_of("pidga.somewhere.new")


def test_no_import_cycles_of_any_kind():
    cycle = find_cycle(_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_the_cycle_check_catches_a_type_only_cycle(tmp_path):
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None
    # A module whose only import of another is inside ``if TYPE_CHECKING:`` still counts.
    src = tmp_path / "mod.py"
    src.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pidga.sim.task import Task\n")
    assert _imports("pidga.sim.x", src, runtime_only=False) == [("pidga.sim.task", ["Task"])]
    assert _imports("pidga.sim.x", src, runtime_only=True) == []


def test_no_private_names_imported_from_other_modules():
    bad = []
    for name, path in _modules().items():
        for target, names in _imports(name, path, runtime_only=True):
            bad += [f"{name} imports {target}.{n}" for n in names if n.startswith("_") and n != "__version__"]
    assert not bad, bad


def test_modules_are_small():
    big = {name: n for name, path in _modules().items() if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert not big, f"modules over {MAX_LINES} lines: {big}"


def test_each_law_is_defined_once():
    # The control law, friction and the cost integrands each have one definition in the package.
    laws = {"pid_law": "control.controller", "applied_torque": "sim.dynamics", "integrand": "sim.metrics"}
    for law, home in laws.items():
        defining = [
            name
            for name, path in _modules().items()
            if any(isinstance(n, ast.FunctionDef) and n.name == law for n in ast.walk(ast.parse(path.read_text())))
        ]
        assert defining == [f"pidga.{home}"], (law, defining)


def test_tests_mirror_the_layers():
    # One folder of tests per layer; at the top only the tests of the package as a whole (its
    # public names, this architecture, the example scripts, the docs' runnable blocks, how it is
    # found once installed).
    for layer in LAYERS:
        assert list((TESTS / layer).glob("test_*.py")), f"tests/{layer}/ has no tests"
    loose = sorted(p.name for p in TESTS.glob("test_*.py"))
    assert loose == ["test_api.py", "test_architecture.py", "test_docs.py", "test_examples.py", "test_install.py"], (
        loose
    )


def test_every_package_is_in_the_wheel():
    """``pyproject.toml`` lists the packages a wheel holds: a subpackage missing there works in
    an editable install (the tests' and CI's) and is absent from ``pip install .`` (it was, for
    pidga.analysis and pidga.ident)."""
    import tomllib

    root = Path(__file__).resolve().parents[1]
    listed = set(tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(root).parts) for p in (root / "pidga").rglob("__init__.py")}
    found = {f for f in found if "__pycache__" not in f}
    assert found <= listed, f"not in pyproject.toml's packages: {sorted(found - listed)}"


def test_the_library_logs_and_only_the_command_prints():
    """Outside pidga.cli (and the Meshcat server child, whose stdout is its protocol), notes go
    through ``logging.getLogger("pidga...")``: a library user decides what is shown."""
    printing = []
    for path in ROOT.rglob("*.py"):
        rel = path.relative_to(ROOT).as_posix()
        if rel.startswith("cli/") or rel == "outputs/meshcat_server.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "print":
                printing.append(f"{rel}:{node.lineno}")
    assert not printing, printing


def test_the_command_shows_the_librarys_notes(capsys):
    import logging

    from pidga.cli import _show_notes

    _show_notes()
    _show_notes()  # once, however often main() runs in one process
    logging.getLogger("pidga.tuning.run").warning("no replay.html (%s)", "meshes not found")
    logging.getLogger("pidga.sim.native").info("building the native batch dynamics once")
    err = capsys.readouterr().err
    assert err.splitlines() == [
        "pidga: note: no replay.html (meshes not found)",
        "pidga: note: building the native batch dynamics once",
    ]
