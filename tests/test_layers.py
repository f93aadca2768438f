"""The layering the package promises: math modules never import Drake's systems framework.

(import-linter checks the layer order and cycles in CI; this checks the one rule it cannot
express for an external package: ``pydrake.systems`` stays out of model/, control/, sensing/.)
"""

import ast
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "tiltrotor_drake"
MATH_FILES = sorted(p for layer in ("model", "control", "sensing") for p in (PACKAGE / layer).rglob("*.py"))


def _imported_modules(path: pathlib.Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_math_modules_do_not_import_drake_systems():
    assert len(MATH_FILES) > 10
    bad = {str(path.relative_to(PACKAGE)): sorted(m for m in _imported_modules(path)
                                                  if m == "pydrake.systems" or m.startswith("pydrake.systems."))
           for path in MATH_FILES}
    bad = {k: v for k, v in bad.items() if v}
    assert not bad, f"Drake systems belong in systems/: {bad}"
