"""The package's layers (docs/architecture.md): every module imports deepig modules only
from layers below its own, at module level (no function-local deepig imports)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "python" / "deepig"

#: Bottom to top; a module may import any module of a lower layer (docs/architecture.md).
LAYERS: list[set[str]] = [
    {"_core", "_checks", "tensorboard"},
    {"gp"},
    {"config"},
    {"datasets"},
    {"vector", "envs.parallel", "policy"},
    {"envs", "planners", "shipped", "torch_compat", "adapters", "curves", "video"},
    {"adapters.gym", "adapters.sb3", "adapters.rllib", "adapters.torchrl"},
    {"evaluate", "train"},
    {"plots", "distributed"},
    {"experiments", "tune"},
    {"demo"},
    {"cli"},
    {"__init__"},
]
LAYER = {name: i for i, layer in enumerate(LAYERS) for name in layer}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__" and len(parts) > 1:
        parts.pop()
    return ".".join(parts)


def _imports(tree: ast.Module) -> tuple[set[str], list[tuple[int, str]]]:
    """(deepig modules imported at module level, (line, module) of nested imports)."""
    top: set[str] = set()
    nested: list[tuple[int, str]] = []
    module_level = set()
    for node in tree.body:
        module_level.add(node)
        if isinstance(node, (ast.If, ast.Try)):
            module_level.update(ast.walk(node))
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("deepig"):
            sub = node.module.split(".", 1)[1] if "." in node.module else ""
            names = [sub] if sub else [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name.split(".", 1)[1] for a in node.names if a.name.startswith("deepig.")]
        for name in names:
            if node in module_level:
                top.add(name)
            else:
                nested.append((node.lineno, name))
    return top, nested


MODULES = sorted(PACKAGE.rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=lambda p: _module_name(p) or "__init__")
def test_module_imports_only_lower_layers(path: Path) -> None:
    name = _module_name(path) or "__init__"
    if path.name == "__init__.py" and path.parent == PACKAGE:
        name = "__init__"
    assert name in LAYER, f"{name} has no layer in tests/test_layers.py (docs/architecture.md)"
    top, nested = _imports(ast.parse(path.read_text()))
    assert not nested, f"{name}: function-local deepig imports {nested}"
    for imported in top:
        assert imported in LAYER, f"{name} imports {imported}, which has no layer"
        assert LAYER[imported] < LAYER[name] or (
            imported.startswith(name + ".") or name == "__init__"
        ), (
            f"{name} (layer {LAYER[name]}) imports {imported} (layer {LAYER[imported]}): "
            "imports go only downward"
        )
