"""Imports run one way: down the layers of docs/design.md, never up or sideways."""

import ast
from pathlib import Path

import padl

# low to high; a module may import only from lower layers (and from its own package)
LAYERS = [
    {"errors"},
    {"config", "cache", "checkpoint", "data"},
    {"character"},
    {"motion"},
    {"sim"},
    {"env", "embedding", "viz"},
    {"rl"},
    {"bench"},
    {"control"},
    {"eval"},
    {"cli"},
    {"__main__"},
]
RANK = {name: i for i, layer in enumerate(LAYERS) for name in layer}
ROOT = Path(padl.__file__).parent


def _package(path: Path, root: Path = ROOT) -> str:
    """The top-level part of padl a source file belongs to (padl/rl/x.py -> rl, padl/cache.py -> cache)."""
    parts = path.relative_to(root).parts
    return parts[0] if len(parts) > 1 else path.stem


def imports(path: Path) -> list[tuple[int, str]]:
    """(line, padl part) of every padl import in the file, at the top or inside a function."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names = [node.module]
        else:
            continue
        found += [(node.lineno, n.split(".")[1]) for n in names if n.startswith("padl.")]
    return found


def upward_imports(root: Path = ROOT) -> list[str]:
    bad = []
    for path in sorted(root.rglob("*.py")):
        own = _package(path, root)
        for line, target in imports(path):
            if target != own and RANK[target] >= RANK[own]:
                bad.append(f"{path.relative_to(root)}:{line}: {own} imports {target}")
    return bad


def test_every_part_of_the_package_has_a_layer():
    parts = {_package(p) for p in ROOT.rglob("*.py")} - {"__init__"}
    assert parts <= set(RANK), parts - set(RANK)


def test_no_import_runs_up_or_across_the_layers():
    assert upward_imports() == []


def test_the_check_finds_an_upward_import(tmp_path):
    (tmp_path / "sim").mkdir()
    (tmp_path / "sim" / "x.py").write_text("def f():\n    from padl.rl.trainer import train\n")
    (tmp_path / "sim" / "y.py").write_text("from padl.character.layout import BODY_NAMES\n")
    assert upward_imports(tmp_path) == ["sim/x.py:2: sim imports rl"]
