"""The house's floors (../STYLE.md): data flows one way, no module imports a higher floor, and the topology layer
works without MuJoCo. Read from the source with ``ast``, lazy imports inside functions included."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "ropeplan"

# floor of each package (higher may import lower); the base modules are importable from every floor. The Gymnasium
# environments are the top floor, so that nothing imports them (they need the `gym` extra); what they may import
# themselves is narrower than "everything below": see test_the_environments_import_only_what_they_drive
FLOORS = {
    "topology": 1,
    "sim": 2,
    "control": 3,
    "planning": 4,
    "tasks": 5,
    "bench": 6,
    "cli": 7,
    "commands": 7,
    "__main__": 7,
    "envs": 8,
}
ENVS_MAY_IMPORT = {"topology", "sim", "control", "tasks", "envs"}
BASE = {"validation", "process", "timing", "provenance", "progress", "bag", "__init__"}


def _modules() -> dict[str, Path]:
    return {
        ".".join(p.relative_to(SRC.parent).with_suffix("").parts).removesuffix(".__init__"): p
        for p in SRC.rglob("*.py")
    }


def _imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found.add(node.module)
    return found


def _floor(module: str) -> int | None:
    parts = module.split(".")
    if parts[0] != "ropeplan" or len(parts) == 1:
        return None
    if parts[1].removesuffix(".py") in BASE:
        return 0
    return FLOORS.get(parts[1])


def test_no_module_imports_a_higher_floor():
    wrong = []
    for name, path in _modules().items():
        own = _floor(name)
        if own is None:
            continue
        for target in _imports(path):
            floor = _floor(target)
            if floor is not None and floor > own:
                wrong.append(f"{name} imports {target}")
    assert wrong == []


def test_the_environments_import_only_what_they_drive():
    wrong = []
    for name, path in _modules().items():
        if not name.startswith("ropeplan.envs"):
            continue
        for target in _imports(path):
            parts = target.split(".")
            if parts[0] == "ropeplan" and len(parts) > 1 and _floor(target) != 0 and parts[1] not in ENVS_MAY_IMPORT:
                wrong.append(f"{name} imports {target}")
    assert wrong == []


@pytest.mark.parametrize("module", ["ropeplan.topology", "ropeplan.validation", "ropeplan.timing"])
def test_the_lowest_floors_do_not_need_mujoco(module):
    import subprocess
    import sys

    code = f"import sys, {module}; print(any(m.split('.')[0] in ('mujoco', 'ompl', 'mink') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_no_modules_import_each_other_in_a_circle():
    # edges from each module to the ropeplan modules it imports (lazy ones included); a package's __init__ only
    # re-exports, so an import of "ropeplan.planning" counts as one of the package, not of its modules
    modules = _modules()
    graph = {
        name: {t for t in _imports(path) if t in modules and t != name}
        for name, path in modules.items()
        if not path.name == "__init__.py"
    }
    cycles = []

    def visit(node: str, stack: list[str], done: set[str]) -> None:
        for nxt in sorted(graph.get(node, ())):
            if nxt in stack:
                cycles.append(" -> ".join([*stack[stack.index(nxt) :], nxt]))
            elif nxt not in done:
                visit(nxt, [*stack, nxt], done)
        done.add(node)

    done: set[str] = set()
    for name in sorted(graph):
        if name not in done:
            visit(name, [name], done)
    assert cycles == []
