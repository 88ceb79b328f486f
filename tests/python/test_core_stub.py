"""python/rarbot/_core.pyi lists exactly the public names of the rarbot._core extension (type
checkers and IDEs read the stub; a name bound without a stub entry, or a stale entry, fails)."""

import ast
from pathlib import Path

from rarbot import _core

STUB = Path(__file__).resolve().parents[2] / "python" / "rarbot" / "_core.pyi"


def _stub_names() -> tuple[set[str], set[str]]:
    """(classes, functions and annotated names; type aliases, which exist in the stub only)."""
    tree = ast.parse(STUB.read_text())
    names, aliases = set(), set()
    for node in tree.body:
        if isinstance(node, ast.ClassDef | ast.FunctionDef):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
        elif isinstance(node, ast.Assign):
            aliases.update(t.id for t in node.targets if isinstance(t, ast.Name))
    return names, aliases


def test_stub_matches_the_extension():
    names, aliases = _stub_names()
    module = {n for n in dir(_core) if not n.startswith("__")}
    stub = {n for n in names if not n.startswith("__")}
    assert module - stub - aliases == set(), "bound but missing from _core.pyi"
    assert stub - module == set(), "in _core.pyi but not bound"
