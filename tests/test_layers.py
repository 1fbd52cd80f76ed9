"""The pipeline reads left to right: a stage imports only the stages to its left, and the
package's folders import each other without cycles."""

import ast
from pathlib import Path

import gpjax_pump as gp

PACKAGE = Path(gp.__file__).resolve().parent

# Stage of each top-level module or folder of the package, left to right. A module may import
# from its own stage or any stage with a smaller number.
STAGES = {
    "_config": 0, "_version": 0, "cache": 0, "units": 0, "edges": 0, "exported": 0,
    "pump": 1, "fluid": 1,
    "geometry": 2, "bearings": 2,
    "hydraulics": 3, "line": 3,
    "mechanics": 4,
    "coupling": 5,
    "solver": 6,
    "maps": 7, "bench": 7, "ripple": 7, "calibration": 8, "design": 8,
    "plots": 9,
    "cli": 10,
}  # fmt: skip


def _unit(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0].removesuffix(".py")


def _targets(path: Path):
    """The top-level units of the package that ``path`` imports (absolute or relative)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = path.relative_to(PACKAGE).parent.parts
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)]
                parts = [*base, *((node.module or "").split(".") if node.module else [])]
            elif (node.module or "").startswith("gpjax_pump"):
                parts = node.module.split(".")[1:]
            else:
                continue
            if parts:
                yield parts[0], node.lineno
            else:  # "from .. import x": x is a unit of the package
                for a in node.names:
                    yield a.name, node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("gpjax_pump."):
                    yield a.name.split(".")[1], node.lineno


def _modules():
    return [
        p for p in sorted(PACKAGE.rglob("*.py")) if p.name != "__init__.py" or p.parent != PACKAGE
    ]


def test_every_unit_of_the_package_has_a_stage():
    units = {_unit(p) for p in _modules()}
    assert units <= set(STAGES), units - set(STAGES)


def test_no_stage_imports_a_stage_to_its_right():
    bad = []
    for path in _modules():
        me = _unit(path)
        for target, line in _targets(path):
            if target in STAGES and STAGES[target] > STAGES[me]:
                bad.append(f"{path.relative_to(PACKAGE)}:{line} imports {target}")
    assert bad == []


def test_no_import_cycle_between_folders():
    graph: dict[str, set[str]] = {}
    for path in _modules():
        me = _unit(path)
        for target, _ in _targets(path):
            if target in STAGES and target != me:
                graph.setdefault(me, set()).add(target)

    def reaches(a, b, seen=()):
        return any(
            n == b or (n not in seen and reaches(n, b, (*seen, n))) for n in graph.get(a, ())
        )

    cycles = sorted(f"{a} <-> {b}" for a in graph for b in graph[a] if reaches(b, a))
    assert cycles == []
