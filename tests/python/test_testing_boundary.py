"""rarbot.testing holds the helpers of tests and benchmarks: library code never imports it, and
nothing imports the paths the helpers had before they moved there (issue #20, item 7)."""

from __future__ import annotations

import ast
import importlib
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "python" / "rarbot"
# may import rarbot.testing: the package itself and the benchmarks
ALLOWED = ("testing", "bench")
# where the helpers lived before
OLD_PATHS = (
    "rarbot.align.synthetic",
    "rarbot.align.fixtures",
    "rarbot.buffer.synthetic",
    "rarbot.retrieval.synthetic",
    "rarbot.runtime.standin_models",
)
HELPERS = ("align_scenes", "retrieval_scenes", "random_demos", "parity_fixtures", "standin_models")


def _module_name(path: Path, package_root: Path) -> str:
    if not path.is_relative_to(package_root):  # a test or a script: no package of its own
        return path.stem
    rel = path.relative_to(package_root.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imported_modules(path: Path, package_root: Path = PACKAGE) -> list[tuple[int, str]]:
    """(line, module) of every import in `path`: absolute, relative (resolved against the
    file's package), `from X import name` as X.name too, and importlib.import_module("...")."""
    tree = ast.parse(path.read_text(), filename=str(path))
    is_pkg = path.name == "__init__.py"
    name = _module_name(path, package_root)
    package = name if is_pkg else name.rpartition(".")[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            found.append((node.lineno, base))
            found += [(node.lineno, f"{base}.{a.name}") for a in node.names]
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", None))
            in ("import_module", "__import__")
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            found.append((node.lineno, node.args[0].value))
    return found


def _imports(mod: str, target: str) -> bool:
    return mod == target or mod.startswith(target + ".")


def library_sources() -> list[Path]:
    return sorted(
        p
        for p in PACKAGE.rglob("*.py")
        if p.relative_to(PACKAGE).parts[0] not in ALLOWED and "__pycache__" not in p.parts
    )


def test_the_scanner_sees_every_import_form(tmp_path):
    # a scanner that misses a form would let a violation through: check it on each form
    pkg = tmp_path / "rarbot" / "align"
    pkg.mkdir(parents=True)
    src = pkg / "x.py"
    src.write_text(
        "import rarbot.testing.align_scenes\n"
        "from rarbot import testing\n"
        "from ..testing import random_demos\n"
        "def f():\n"
        "    import importlib\n"
        "    return importlib.import_module('rarbot.testing.standin_models')\n"
    )
    found = imported_modules(src, tmp_path / "rarbot")
    hits = sorted({ln for ln, m in found if _imports(m, "rarbot.testing")})
    assert hits == [1, 2, 3, 6]


def test_library_code_never_imports_rarbot_testing():
    sources = library_sources()
    assert len(sources) > 50, "the scan found too few sources: wrong root?"
    offenders = [
        f"{p.relative_to(ROOT)}:{line} imports {mod}"
        for p in sources
        for line, mod in imported_modules(p)
        if _imports(mod, "rarbot.testing")
    ]
    assert not offenders, (
        "library code imports the test helpers (only tests and rarbot.bench may):\n"
        + "\n".join(offenders)
    )


# Files left out of the check while they still import an old path (none: eval-align runs the
# C++ ServoLoop, and its Python environments are gone).
STALE: set[str] = set()


def test_nothing_imports_the_helpers_old_paths():
    files = [
        *PACKAGE.rglob("*.py"),
        *(ROOT / "tests").rglob("*.py"),
        *(ROOT / "scripts").rglob("*.py"),
    ]
    offenders = [
        f"{p.relative_to(ROOT)}:{line} imports {mod}"
        for p in files
        if str(p.relative_to(ROOT)) not in STALE and "__pycache__" not in p.parts
        for line, mod in imported_modules(p)
        if any(_imports(mod, old) for old in OLD_PATHS)
    ]
    # notebooks and the C++ fixture generator name modules in text, not in Python imports
    for p in [*(ROOT / "notebooks").glob("*.ipynb"), *(ROOT / "tests" / "cpp").rglob("*.h")]:
        text = p.read_text() if p.suffix != ".ipynb" else json.dumps(json.loads(p.read_text()))
        offenders += [f"{p.relative_to(ROOT)} names {old}" for old in OLD_PATHS if old in text]
    assert not offenders, "imports of moved modules (now under rarbot.testing):\n" + "\n".join(
        offenders
    )


@pytest.mark.parametrize("old", OLD_PATHS)
def test_old_paths_are_gone(old):
    # the source, not an import: an editable install keeps a map of the files it was built with
    path = PACKAGE.parent / (old.replace(".", "/") + ".py")
    assert not path.exists(), f"{path} should have moved to rarbot/testing/"


@pytest.mark.parametrize("name", HELPERS)
def test_helpers_import(name):
    importlib.import_module(f"rarbot.testing.{name}")
