"""The shape of the code (docs/design.md, "Layers"): small modules and functions, few floors,
no import circle, and doors that are only doors.

The import graph is read from the source with ``ast`` (every import, also those inside functions,
which is where a circle hides), so these checks run without importing anything heavy.
``lint-imports`` (CI) checks the layer contracts of pyproject.toml; this test checks what the
contracts cannot express, over ``hrc_sim/``, ``envs/``, ``agents/``, ``assets/`` and
``benchmarks/``.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"hrc_sim": "hrc_sim", "envs": "hrc_sim.envs", "agents": "hrc_sim.agents",
           "assets": "hrc_sim.assets", "benchmarks": "benchmarks"}
"""Each folder of the repository and the module name it has once installed (envs/, agents/ and
assets/ install inside the hrc_sim namespace through the links in hrc_sim/)."""
MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80
MAX_FLOORS = 9
MAX_ROOT_MODULES = 6  # at the hrc_sim/ root, besides the doors
ONE_NODE = ("hrc_sim.agents", "hrc_sim.assets")
"""Packages that count as one node of the floor graph (besides every subpackage of hrc_sim)."""


def _files(folder: str) -> list[Path]:
    """The .py files of ``folder``, not through a link (hrc_sim/envs is envs/)."""
    base = ROOT / folder
    return sorted(p for p in base.rglob("*.py")
                  if not any(q.is_symlink() for q in p.relative_to(base).parents
                             if str(q) != "." and (base / q).is_symlink()))


def _modules() -> dict[str, Path]:
    out = {}
    for folder, prefix in FOLDERS.items():
        for path in _files(folder):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            parts = parts[:-1] if parts[-1] == "__init__" else parts
            out[".".join((prefix, *parts))] = path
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
        if name.startswith("benchmarks.") and target.split(".")[0] not in ("hrc_sim",
                                                                          "benchmarks"):
            folder = name.rpartition(".")[0]
            for base in (folder, "benchmarks"):
                if f"{base}.{target}".split(".")[0:len(base.split(".")) + 1] and \
                        f"{base}.{target.split('.')[0]}" in modules:
                    target = f"{base}.{target}"
                    break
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
    for one in ONE_NODE:
        if module == one or module.startswith(one + "."):
            return one
    return ".".join(module.split(".")[:2])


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
    # the layers, by floor: the app over the env over the loop over the robot over the person
    assert fl["hrc_sim.app"] > fl["hrc_sim.envs"] > fl["hrc_sim.closed_loop"] > \
        fl["hrc_sim.robot"] > fl["hrc_sim.human"] > fl["hrc_sim.util"]


def test_the_layers_hold_in_the_graph():
    """What the import-linter contracts say, checked on our own graph too (it also sees the
    benchmarks, which lint-imports does not)."""
    normal, _ = _graph()
    core = ("hrc_sim.closed_loop", "hrc_sim.robot", "hrc_sim.human", "hrc_sim.work",
            "hrc_sim.cell", "hrc_sim.util", "hrc_sim.assets")
    for m, targets in normal.items():
        if m.startswith("hrc_sim.agents"):
            assert all(t.startswith("hrc_sim.agents") for t in targets), (m, targets)
        if m.startswith((*core, "hrc_sim.envs")):
            assert not any(t.startswith(("hrc_sim.agents", "hrc_sim.app")) for t in targets), \
                (m, targets)
        if m.startswith(core):
            assert not any(t.startswith("hrc_sim.envs") for t in targets), (m, targets)
        if m.startswith("hrc_sim."):
            assert not any(t.startswith("benchmarks") for t in targets), (m, targets)


def test_no_ignored_import_in_the_contracts():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    contracts = config["tool"]["importlinter"]["contracts"]
    assert contracts
    assert not [c["name"] for c in contracts if c.get("ignored_imports")
                or c.get("ignore_imports")]


def _root_modules() -> list[str]:
    return sorted(p.stem for p in (ROOT / "hrc_sim").glob("*.py") if p.stem != "__init__")


def _door_of(name: str) -> bool:
    tree = ast.parse((ROOT / "hrc_sim" / f"{name}.py").read_text())
    kinds = [type(n).__name__ for n in tree.body]
    return kinds == ["Expr", "If"] and _is_door(tree.body[1])


def test_the_root_holds_doors_and_few_modules():
    """Each module at the hrc_sim/ root is a door (a docstring and an ``if __name__ ==
    "__main__":`` block handing over to ``hrc_sim.app.<name>``) or one of a few others; each
    door's command is in [project.scripts] as ``hrc-<name>``."""
    tomllib = pytest.importorskip("tomllib")
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    _, door = _graph()
    doors = [n for n in _root_modules() if _door_of(n)]
    others = [n for n in _root_modules() if n not in doors]
    assert len(others) <= MAX_ROOT_MODULES, others
    assert {"train", "evaluate", "render", "measure", "mocap", "task"} <= set(doors)
    for name in doors:
        assert door[f"hrc_sim.{name}"] == {f"hrc_sim.app.{name}"}, name
        assert scripts.get(f"hrc-{name}") == f"hrc_sim.app.{name}:main", name
    for name, target in scripts.items():
        module = target.partition(":")[0]
        assert module in _modules(), (name, target)


def test_no_door_inside_the_packages():
    """Only the root's doors run as ``__main__``: no ``if __name__ == "__main__":`` block and no
    ``__main__.py`` inside hrc_sim's packages (a command's code lives in hrc_sim.app)."""
    found = []
    for name, path in _modules().items():
        if not name.startswith("hrc_sim.") or name.count(".") < 2 and path.parent == \
                ROOT / "hrc_sim":
            continue
        if path.name == "__main__.py":
            found.append(name)
        tree = ast.parse(path.read_text())
        if any(_is_door(n) for n in tree.body):
            found.append(name)
    tools = {"hrc_sim.assets.yumi.tools.decimate_meshes"}  # a maintainer's one-off, not shipped
    assert sorted(set(found) - tools) == []


@pytest.mark.parametrize("folder", list(FOLDERS))
def test_no_module_over_500_lines(folder):
    long = {str(p.relative_to(ROOT)): n for p in _files(folder)
            if (n := len(p.read_text().splitlines())) > MAX_MODULE_LINES}
    assert not long, f"modules over {MAX_MODULE_LINES} lines: {long}"


@pytest.mark.parametrize("folder", list(FOLDERS))
def test_no_function_over_80_lines(folder):
    long = {}
    for path in _files(folder):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long[f"{path.relative_to(ROOT)}:{node.name}"] = n
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


def test_the_checks_see_what_they_should():
    """The graph reader finds the edges a reader of the code sees (so the checks above can
    fail): a function-level import, a relative import, a door and a benchmark's helper."""
    normal, door = _graph()
    assert "hrc_sim.envs.physics" in normal["hrc_sim.envs.evaluation"]  # inside a function
    assert "hrc_sim.closed_loop.records" in normal["hrc_sim.closed_loop.world"]
    assert door["hrc_sim.task"] == {"hrc_sim.app.task"}
    assert "hrc_sim.app.task" not in normal["hrc_sim.task"]
    assert "benchmarks.adaptation._adaptation" in normal["benchmarks.adaptation.adaptation"]
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert floors({"a": {"b"}, "b": {"c"}, "c": set()}) == {"a": 3, "b": 2, "c": 1}
