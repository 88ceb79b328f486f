"""The installed extension finds the torch it runs with (issue 22: `pip wheel .` into a fresh
venv): `pip install .` / `pip wheel .` build in a temporary environment whose torch is deleted
afterwards, so the installed rarbot/_core must look for libtorch_cpu.so beside itself
(site-packages/torch/lib), never at the build's absolute path. CMake's install step is what
scikit-build-core runs; it is run here on the one build tree, for the extension's component."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BUILD = ROOT / "build" / "cpp"


def test_installed_extension_finds_torch_relative_to_itself(tmp_path):
    cmake = ROOT / ".venv" / "bin" / "cmake"
    subprocess.run(
        [str(cmake), "--install", str(BUILD), "--component", "python", "--prefix", str(tmp_path)],
        check=True,
        capture_output=True,
        timeout=120,
    )
    (so,) = (tmp_path / "rarbot").glob("_core*.so")
    dynamic = subprocess.run(
        ["readelf", "-d", str(so)], check=True, capture_output=True, text=True
    ).stdout
    paths = re.findall(r"R(?:UN)?PATH\)\s+Library r(?:un)?path: \[(.*)\]", dynamic)
    assert paths, dynamic
    entries = [p for entry in paths for p in entry.split(":")]
    assert "$ORIGIN/../torch/lib" in entries
    absolute = [p for p in entries if p.startswith("/")]
    assert absolute == [], f"an installed module with build-machine paths: {absolute}"
    assert "libtorch_cpu.so" in dynamic


def test_a_verb_says_why_the_extension_did_not_load(monkeypatch):
    import pytest

    import rarbot
    from rarbot.cli import main

    monkeypatch.setattr(rarbot, "_core", None)
    monkeypatch.setattr(
        rarbot,
        "_core_import_error",
        ImportError("libtorch_cpu.so: cannot open shared object file"),
        raising=False,
    )
    with pytest.raises(SystemExit, match=r"rarbot._core did not load: libtorch_cpu.so: cannot"):
        main(["sim", "catalog", "--help"])
