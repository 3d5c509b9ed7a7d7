"""The shape of the code (docs/design.md, "Layers"): small modules and functions, few floors,
no import circle, and doors that are only doors.

The import graph is read from the source with ``ast`` (every import, also those inside functions,
which is where a circle hides), so these checks run without importing anything heavy.
``lint-imports`` (CI) checks the layer contracts of pyproject.toml; this test checks what the
contracts cannot express.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("hrc_sim", "envs", "agents", "assets")
MAX_MODULE_LINES = 500  # in hrc_sim/ and envs/
MAX_FUNCTION_LINES = 80  # in hrc_sim/, envs/ and agents/
MAX_FLOORS = 9
ONE_NODE = ("agents", "assets")
"""Packages that count as one node of the floor graph (besides every subpackage of hrc_sim)."""


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


def _is_door(node: ast.stmt) -> bool:
    """``if __name__ == "__main__":`` at module level."""
    return isinstance(node, ast.If) and ast.unparse(node.test) == "__name__ == '__main__'"


def _imports(name: str, path: Path, modules: dict[str, Path]) -> tuple[set[str], set[str]]:
    """(modules ``name`` imports anywhere but in a door, modules its door imports)."""
    tree = ast.parse(path.read_text())
    door_nodes = {id(n) for top in tree.body if _is_door(top) for n in ast.walk(top)}
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]

    def ours(target: str) -> str | None:
        while target and target not in modules:
            target = target.rpartition(".")[0]
        return target or None

    normal: set[str] = set()
    door: set[str] = set()
    for node in ast.walk(tree):
        targets: list[str] = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(up + ([node.module] if node.module else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                       for a in node.names]
        for t in targets:
            m = ours(t)
            if m is not None and m != name:
                (door if id(node) in door_nodes else normal).add(m)
    return normal, door


@cache
def _graph() -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    modules = _modules()
    normal, door = {}, {}
    for name, path in modules.items():
        normal[name], door[name] = _imports(name, path, modules)
    return normal, door


def _node(module: str) -> str:
    """The floor graph's node of a module (docs/design.md: subpackages count as one)."""
    parts = module.split(".")
    if parts[0] in ONE_NODE:
        return parts[0]
    return ".".join(parts[:2])


def _collapsed() -> dict[str, set[str]]:
    normal, _ = _graph()
    out: dict[str, set[str]] = {}
    for m, targets in normal.items():
        out.setdefault(_node(m), set()).update(_node(t) for t in targets)
    return {m: ts - {m} for m, ts in out.items()}


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import circle of ``graph``, or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            if state.get(t) == 1:
                return stack[stack.index(t):] + [t]
            if t not in state and (found := visit(t)) is not None:
                return found
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (found := visit(m)) is not None:
            return found
    return None


def floors(graph: dict[str, set[str]]) -> dict[str, int]:
    """Each node's floor: 1 + the highest floor it imports (a graph without circles)."""
    out: dict[str, int] = {}

    def floor(m: str) -> int:
        if m not in out:
            out[m] = 1 + max((floor(t) for t in graph.get(m, ())), default=0)
        return out[m]

    for m in graph:
        floor(m)
    return out


def test_no_import_circle_between_modules():
    normal, _ = _graph()
    assert _cycle(normal) is None, f"import circle: {' -> '.join(_cycle(normal))}"


def test_no_import_circle_between_packages_and_at_most_9_floors():
    graph = _collapsed()
    assert _cycle(graph) is None, f"import circle: {' -> '.join(_cycle(graph))}"
    fl = floors(graph)
    top = max(fl.values())
    assert top <= MAX_FLOORS, (f"{top} floors (at most {MAX_FLOORS}): "
                               f"{sorted(fl.items(), key=lambda kv: kv[1])[-4:]}")
    # the layers, by floor: the app over the env over the core
    assert fl["hrc_sim.app"] > fl["envs.evaluation"] > fl["envs.physics"] > \
        fl["hrc_sim.closed_loop"] > fl["hrc_sim.playback"]


def test_the_layers_hold_in_the_graph():
    """What the import-linter contracts say, checked on our own graph too (it also sees a
    module-level import that lint-imports would miss in an unlisted module)."""
    normal, _ = _graph()
    for m, targets in normal.items():
        top = m.split(".")[0]
        if top == "agents":
            assert all(t.startswith("agents") for t in targets), (m, targets)
        if top in ("envs", "assets") or (top == "hrc_sim" and not m.startswith("hrc_sim.app")):
            assert not any(t.startswith(("agents", "hrc_sim.app")) for t in targets), (m, targets)
        if top == "assets" or (top == "hrc_sim" and not m.startswith("hrc_sim.app")):
            assert not any(t.startswith("envs") for t in targets), (m, targets)


def test_ignored_imports_are_doors():
    """Every import that pyproject.toml's contracts ignore sits in an ``if __name__ ==
    "__main__":`` block, and every door module holds nothing but its docstring and the door."""
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    ignored = [i.split("#")[0].strip() for c in config["tool"]["importlinter"]["contracts"]
               for i in c.get("ignored_imports", ())]
    assert ignored, "the contracts ignore no import: then this test has nothing to check"
    _, door = _graph()
    for expr in ignored:
        src, _, dst = (s.strip() for s in expr.partition("->"))
        assert dst in door[src], f"{expr}: not an import in {src}'s __main__ block"
    for name in ("train", "evaluate", "render", "sweep", "baselines", "adapt"):
        tree = ast.parse((ROOT / "hrc_sim" / f"{name}.py").read_text())
        kinds = [type(n).__name__ for n in tree.body]
        assert kinds == ["Expr", "If"] and _is_door(tree.body[1]), (name, kinds)
        assert door[f"hrc_sim.{name}"] == {f"hrc_sim.app.{name}"}


@pytest.mark.parametrize("folder", ["hrc_sim", "envs"])
def test_no_module_over_500_lines(folder):
    long = {str(p.relative_to(ROOT)): n for p in (ROOT / folder).rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


@pytest.mark.parametrize("folder", ["hrc_sim", "envs", "agents"])
def test_no_function_over_80_lines(folder):
    long = {}
    for path in (ROOT / folder).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long[f"{path.relative_to(ROOT)}:{node.name}"] = n
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


def test_the_checks_see_what_they_should():
    """The graph reader finds the edges a reader of the code sees (so the checks above can
    fail): a function-level import, a relative import, and a door."""
    normal, door = _graph()
    assert "envs.physics" in normal["envs.evaluation"]  # imported inside a function
    assert "hrc_sim.closed_loop.records" in normal["hrc_sim.closed_loop.world"]
    assert door["hrc_sim.task"] == {"hrc_sim.behavior"}
    assert "hrc_sim.behavior" not in normal["hrc_sim.task"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert floors({"a": {"b"}, "b": {"c"}, "c": set()}) == {"a": 3, "b": 2, "c": 1}
