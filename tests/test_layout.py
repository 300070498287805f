"""The dependency arrows of the design: storage imports no world and no collector, the worlds import
neither, and nothing inside the library imports the command-line programs."""

import ast
from pathlib import Path

import pytest

LIBRARY = Path(__file__).parents[1] / "point_lerobot"
FORBIDDEN = {
    "data": ("point_lerobot.envs", "point_lerobot.collectors", "collect"),
    "envs": ("point_lerobot.data", "point_lerobot.collectors", "collect"),
    "collectors": ("collect",),
}


def imported_modules(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


@pytest.mark.parametrize("part", FORBIDDEN)
def test_imports_point_one_way(part):
    for path in (LIBRARY / part).rglob("*.py"):
        for name in imported_modules(path):
            bad = [f for f in FORBIDDEN[part] if name == f or name.startswith(f + ".")]
            assert not bad, f"{path.relative_to(LIBRARY.parent)} imports {name}"
