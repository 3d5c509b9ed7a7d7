"""Tests mirror the packages: each room's tests sit in tests/<room>/, each file named after one of
the room's modules (test_<module>.py or test_<module>_<aspect>.py).

The modules with behaviour (a function or a method) that no test file is named after are printed
as a report, not a failure: ``.venv/bin/python tests/test_layout_of_tests.py``. A module that has
its test file now must keep one (COVERED).
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"
ROOMS = {  # test folder under tests/: the package folder it mirrors
    "app": "hrc_sim/app",
    "cell": "hrc_sim/cell",
    "closed_loop": "hrc_sim/closed_loop",
    "human": "hrc_sim/human",
    "human/mocap": "hrc_sim/human/mocap",
    "human/playback": "hrc_sim/human/playback",
    "robot": "hrc_sim/robot",
    "util": "hrc_sim/util",
    "work": "hrc_sim/work",
    "envs": "envs",
    "agents": "agents",
    "assets": "assets",
}
OTHER = ("data", "project")  # folders under tests/ that mirror no room
COVERED = {  # room: the modules with behaviour that have their test file
    "agents": {"aux_vae", "checkpoint", "drqn", "end_to_end", "graph", "qnet", "replay", "stgcn",
               "supervised", "training"},
    "app": {"adapt", "adaptation", "baselines", "bench_outputs", "bench_sweep", "compare",
            "end_to_end", "evaluate", "measure", "mocap", "pipeline", "playback", "policy_module",
            "render", "retarget", "scene", "sweep", "task", "train", "vae_cache"},
    "cell": {"scene"},
    "envs": {"data", "episodes", "evaluation", "packaging", "physics", "policies"},
    "human": {"humanoid", "retarget"},
    "human/mocap": {"annotate", "bvh", "clip", "dataset", "export", "foot", "gait", "generator",
                    "partners", "pose", "realism", "rigs", "rotations", "session", "skeleton",
                    "styles"},
    "human/playback": {"motion", "player"},
    "robot": {"episodes", "executor", "planner", "safety", "skills"},
    "util": {"atomic", "memory", "stability", "stats"},
    "work": {"behavior", "task", "timing"},
}


def _has_behaviour(path: Path) -> bool:
    tree = ast.parse(path.read_text())
    return any(isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef)) for n in ast.walk(tree))


@cache
def _modules(room: str) -> dict[str, bool]:
    """The room's modules (files, and packages that are no room of their own): name -> whether it
    has behaviour. A package's files count as the room's when the package mirrors no test folder."""
    base = ROOT / ROOMS[room]
    inner = [ROOT / ROOMS[r] for r in ROOMS if r.startswith(room + "/")]
    out: dict[str, bool] = {}
    for path in sorted(base.rglob("*.py")):
        if any(path.is_relative_to(p) for p in inner):
            continue
        if path.name == "__init__.py":
            if path.parent != base:
                out.setdefault(path.parent.name, False)
            continue
        out[path.stem] = out.get(path.stem, False) or _has_behaviour(path)
    return out


def _test_files(room: str) -> list[Path]:
    return sorted((TESTS / room).glob("test_*.py"))


def _named_after(test: Path, modules) -> str | None:
    """The module a test file is named after (the longest that fits), or None."""
    name = test.stem.removeprefix("test_")
    fits = [m for m in modules if name == m or name.startswith(m + "_")]
    return max(fits, key=len, default=None)


def _covered(room: str) -> set[str]:
    """The room's modules that a test file is named after: one in the room's folder, or one at
    the top of tests/ (a module's file that has not moved into its room yet)."""
    modules = _modules(room)
    files = _test_files(room) + [p for p in sorted(TESTS.glob("test_*.py"))
                                 if p.name != Path(__file__).name]
    return {m for t in files if (m := _named_after(t, modules)) is not None}


def missing() -> dict[str, list[str]]:
    """Room -> its modules with behaviour that no test file is named after."""
    out = {}
    for room in ROOMS:
        have = _covered(room)
        out[room] = sorted(m for m, behaves in _modules(room).items() if behaves and m not in have)
    return out


def test_every_folder_under_tests_mirrors_a_room() -> None:
    folders = {p.parent.relative_to(TESTS).as_posix() for p in TESTS.rglob("*.py")
               if p.parent != TESTS and "__pycache__" not in p.parts}
    stray = sorted(f for f in folders if f not in ROOMS and f.split("/")[0] not in OTHER)
    assert not stray, f"test folders that mirror no room (ROOMS): {stray}"
    for room in ROOMS:
        if (TESTS / room).is_dir():
            assert (TESTS / room / "__init__.py").is_file(), f"tests/{room}/ has no __init__.py"


def test_every_test_file_in_a_room_is_named_after_one_of_its_modules() -> None:
    bad = [f"tests/{room}/{t.name}" for room in ROOMS for t in _test_files(room)
           if _named_after(t, _modules(room)) is None]
    assert not bad, ("test files named after no module of their room (test_<module>.py or "
                     f"test_<module>_<aspect>.py): {bad}")


def test_a_module_with_a_test_file_keeps_it() -> None:
    lost = [f"{ROOMS[room]}/{m}.py" for room, mods in COVERED.items()
            for m in sorted(mods - _covered(room)) if m in _modules(room)]
    assert not lost, f"modules that lost their test file: {lost}"


def test_the_modules_without_a_test_file_are_reported(capsys) -> None:
    """A report, not a failure: where new tests are most needed."""
    gaps = missing()
    with capsys.disabled():
        print("\n" + report(gaps))
    assert all(set(m) <= set(_modules(r)) for r, m in gaps.items())


def report(gaps: dict[str, list[str]]) -> str:
    n = sum(len(m) for m in gaps.values())
    total = sum(sum(_modules(r).values()) for r in ROOMS)
    lines = [f"modules with behaviour and no test file: {n} of {total}"]
    lines += [f"  {ROOMS[r]}: {', '.join(m)}" for r, m in gaps.items() if m]
    return "\n".join(lines)


if __name__ == "__main__":
    print(report(missing()))
