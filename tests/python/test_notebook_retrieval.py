"""notebooks/retrieval_accuracy.ipynb runs headless on tiny buffers without a failing cell."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

from rarbot.testing.retrieval_scenes import make_retrieval_pair

NOTEBOOK = Path(__file__).resolve().parents[2] / "notebooks" / "retrieval_accuracy.ipynb"


@pytest.mark.slow
def test_retrieval_notebook_executes(tmp_path, monkeypatch):
    make_retrieval_pair(tmp_path, train_instances=2, query_instances=1, size=32, num_observations=3)
    monkeypatch.setenv("RARBOT_NB_MEMORY", str(tmp_path / "memory"))
    monkeypatch.setenv("RARBOT_NB_QUERIES", str(tmp_path / "queries"))
    monkeypatch.setenv("RARBOT_NB_ENCODERS", "colour_shape,dino_vits16")
    monkeypatch.setenv("RARBOT_NB_TINY", "1")
    monkeypatch.setenv("RARBOT_NB_OUT", str(tmp_path / "out"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    ).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert any("image/png" in o.get("data", {}) for o in outputs)
    assert (tmp_path / "out" / "retrieval_accuracy.csv").is_file()
    text = "".join(o.get("text", "") for o in outputs)
    assert "colour_shape" in text and "dino_vits16" in text
