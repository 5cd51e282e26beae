"""The package's shape: no import cycles, no private names across modules, small modules."""

from __future__ import annotations

import ast
from pathlib import Path

import pidga

ROOT = Path(pidga.__file__).parent
MAX_LINES = 400


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _runtime_imports(name: str, path: Path) -> list[tuple[str, list[str]]]:
    """(module, imported names) of the imports that run at import time (not in functions or
    ``if TYPE_CHECKING:`` blocks)."""
    tree = ast.parse(path.read_text())
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    found = []

    def visit(body: list[ast.stmt]) -> None:
        for node in body:
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                continue
            if isinstance(node, (ast.If, ast.Try)):
                visit(node.body)
                for extra in getattr(node, "orelse", []), *[h.body for h in getattr(node, "handlers", [])]:
                    visit(extra)
            elif isinstance(node, ast.ImportFrom) and node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
                if node.module is None:
                    for alias in node.names:
                        found.append((f"{target}.{alias.name}", []))
                else:
                    found.append((target, [a.name for a in node.names]))
            elif isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("pidga"):
                found.append((node.module, [a.name for a in node.names]))

    visit(tree.body)
    return found


def test_no_import_cycles():
    modules = _modules()
    graph = {name: {t for t, _ in _runtime_imports(name, path) if t in modules} for name, path in modules.items()}
    state: dict[str, int] = {}
    stack: list[str] = []

    def walk(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in graph[node]:
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt) :] + [nxt]
                raise AssertionError("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                walk(nxt)
        stack.pop()
        state[node] = 2

    for name in graph:
        if name not in state:
            walk(name)


def test_no_private_names_imported_from_other_modules():
    bad = []
    for name, path in _modules().items():
        for target, names in _runtime_imports(name, path):
            bad += [f"{name} imports {target}.{n}" for n in names if n.startswith("_") and n != "__version__"]
    assert not bad, bad


def test_modules_are_small():
    big = {name: n for name, path in _modules().items() if (n := len(path.read_text().splitlines())) > MAX_LINES}
    assert not big, f"modules over {MAX_LINES} lines: {big}"


def test_each_law_is_defined_once():
    # The control law, friction and the cost integrands each have one definition in the package.
    laws = {"pid_law": "controller", "applied_torque": "dynamics", "integrand": "metrics"}
    for law, home in laws.items():
        defining = [
            name
            for name, path in _modules().items()
            if any(isinstance(n, ast.FunctionDef) and n.name == law for n in ast.walk(ast.parse(path.read_text())))
        ]
        assert defining == [f"pidga.{home}"], (law, defining)
