"""The packages depend only downward (README, "Layout"): read from the code's own imports, every
one of them, the lazy ones inside functions too.

- `controller` imports nothing of ours;
- `sea_modules` imports nothing of ours;
- `sim` imports only `sea_modules.protocol` (the frame table both ends share);
- `tools` is where the packages meet, and nothing of the four imports it.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OURS = ("controller", "sea_modules", "sim", "tools")
ALLOWED = {"controller": (), "sea_modules": (), "sim": ("sea_modules.protocol",),
           "tools": ("controller", "sea_modules", "sim")}


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) for every absolute import in a file; relative ones stay in the package."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module))
    return out


def violations(root: Path) -> list[str]:
    """Every import in the four packages under `root` that goes against the layering."""
    found = []
    for package, allowed in ALLOWED.items():
        for path in sorted((root / package).rglob("*.py")):
            for line, module in imports(path):
                top = module.split(".")[0]
                if top not in OURS or top == package:
                    continue
                if not any(module == a or module.startswith(a + ".") for a in allowed):
                    found.append(f"{path.relative_to(root)}:{line} imports {module}")
    return found


def test_the_packages_depend_only_downward():
    assert violations(ROOT) == []


def test_the_rule_catches_a_forbidden_import(tmp_path):
    """The check itself can fail: a tree with one import of each forbidden kind."""
    files = {"controller/a.py": "import numpy\nfrom sim.physics.planar import world\n",
             "sea_modules/b.py": "def f():\n    from tools.cli import main\n",
             "sim/c.py": "from sea_modules.protocol import FEEDBACK\nfrom sea_modules.bus import open_bus\n",
             "sim/d.py": "import controller.linalg\n",
             "tools/e.py": "from sim.world.progress import measure\nfrom controller import registry\n"}
    for name, text in files.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    assert violations(tmp_path) == ["controller/a.py:2 imports sim.physics.planar",
                                    "sea_modules/b.py:2 imports tools.cli",
                                    "sim/c.py:2 imports sea_modules.bus",
                                    "sim/d.py:1 imports controller.linalg"]


MAX_FILE, MAX_FUNCTION = 400, 60
WAIVER = "# long because:"  # a comment on a file's first line or a def's line that says why


def sizes(root: Path) -> list[str]:
    """Files over MAX_FILE lines and functions over MAX_FUNCTION in the four packages."""
    found = []
    for package in OURS:
        for path in sorted((root / package).rglob("*.py")):
            text = path.read_text()
            lines = text.splitlines()
            if len(lines) > MAX_FILE and WAIVER not in lines[0]:
                found.append(f"{path.relative_to(root)}: {len(lines)} lines")
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    length = node.end_lineno - node.lineno + 1
                    if length > MAX_FUNCTION and WAIVER not in lines[node.lineno - 1]:
                        found.append(f"{path.relative_to(root)}:{node.lineno} {node.name}: "
                                     f"{length} lines")
    return found


def test_files_and_functions_stay_small():
    assert sizes(ROOT) == []
