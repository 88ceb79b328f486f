"""The exporters' AOTInductor option (rarbot.retrieval.export_aoti) without compiling (a compile
takes 30-45 s; the C++ test AotiBackend.* loads a real package): the
manifest's `backend` names the package with its hash, a package that differs from eager beyond
the tolerance is refused and removed, torch.export traces the aligner's checks, and the servo-step
backend benchmark finds the demo's models or fails naming them."""

from __future__ import annotations

import json

import pytest
import torch

from rarbot import constants as C
from rarbot.align.config import AlignConfig
from rarbot.align.model import build_network
from rarbot.bench import servo_step_bench
from rarbot.retrieval import export_aoti
from rarbot.weights.hashing import sha256_file


class Doubler(torch.nn.Module):
    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return 2 * x


def fake_package(monkeypatch, error: float) -> list:
    """compile_package writes bytes; the loaded 'package' is eager plus `error`."""
    calls = []

    def compile_package(module, inputs, path, threads=None):
        calls.append(threads)
        path.write_bytes(b"package")
        return 0.5

    monkeypatch.setattr(export_aoti, "compile_package", compile_package)
    monkeypatch.setattr(export_aoti, "load_package", lambda p: lambda *x: Doubler()(*x) + error)
    return calls


def model_dir(tmp_path):
    (tmp_path / C.MODEL_MANIFEST_NAME).write_text(json.dumps({"artifact": "model.ts"}))
    return tmp_path


def test_backend_names_the_package_and_its_hash(tmp_path, monkeypatch):
    calls = fake_package(monkeypatch, 1e-6)
    d = model_dir(tmp_path)
    package = export_aoti.add_aoti_package(Doubler(), d, [(torch.ones(1, 3),)], threads=2)
    man = json.loads((d / C.MODEL_MANIFEST_NAME).read_text())
    backend = man[export_aoti.BACKEND_FIELD]
    assert (backend["format"], backend["artifact"]) == ("aoti", "model.pt2")
    assert backend["sha256"] == sha256_file(package)
    assert (backend["batch"], backend["threads"]) == (1, 2)
    assert backend["parity_max_abs_err"] == pytest.approx(1e-6, rel=0.1)
    assert man["artifact"] == "model.ts"  # the TorchScript stays the artefact
    assert calls == [2]


def test_a_package_beyond_the_tolerance_is_refused_and_removed(tmp_path, monkeypatch):
    fake_package(monkeypatch, 1e-2)
    d = model_dir(tmp_path)
    with pytest.raises(RuntimeError, match="parity failed"):
        export_aoti.add_aoti_package(Doubler(), d, [(torch.ones(1, 3),)])
    assert not (d / "model.pt2").exists()
    assert export_aoti.BACKEND_FIELD not in json.loads((d / C.MODEL_MANIFEST_NAME).read_text())


def test_torch_export_traces_the_aligner_and_keeps_its_check_elsewhere():
    cfg = AlignConfig.from_dict(
        {"name": "t", "image_size": 32, "model": {"backbone": "compact-cnn", "hidden": [8]}}
    )
    net, _ = build_network(cfg)
    from rarbot.align.export import example_inputs

    inputs = example_inputs(32, batch=1)
    program = export_aoti.export_program(net, inputs)
    with torch.no_grad():
        assert torch.allclose(program.module()(*inputs), net.eval()(*inputs), atol=1e-6)
    # the eager module still refuses non-finite depth once the export is done
    bad = list(inputs)
    bad[1] = bad[1].clone()
    bad[1][0, 0, 0] = float("nan")
    with pytest.raises(RuntimeError, match="NaN or Inf"):
        net(*bad)


def test_servo_step_bench_fails_naming_the_models_it_needs(tmp_path, capsys):
    assert servo_step_bench.main(["--models", str(tmp_path), "--out", str(tmp_path / "o")]) == 1
    out = capsys.readouterr().out
    assert str(tmp_path) in out and "align/checkpoint.pt" in out
    # the demo's layout, models/enc_<encoder>, is found as well as models/encoder
    for sub in ("align", "enc_x"):
        (tmp_path / sub).mkdir()
    for f in ("align/checkpoint.pt", "align/manifest.json", "enc_x/manifest.json"):
        (tmp_path / f).write_text("{}")
    assert servo_step_bench.find_models(tmp_path, "x") == (tmp_path / "enc_x", tmp_path / "align")
