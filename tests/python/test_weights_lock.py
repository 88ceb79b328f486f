"""The weights lock: files without a full published sha256 are recorded at first use and checked
at every load; files with one are checked against it (issue #20, item 6). Small synthetic files
under the official names in a temporary weights directory (no downloads)."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from datetime import datetime

import pytest
import torch

from rarbot.cli import main as cli_main
from rarbot.weights import lock, registry
from rarbot.weights.lock import WeightsDigestError
from rarbot.weights.registry import WeightsError

A, B = b"official weights, first copy" * 100, b"another file in its place" * 100


def _sha(b: bytes) -> str:
    return hashlib.sha256(b).hexdigest()


@pytest.fixture
def wdir(tmp_path, monkeypatch):
    monkeypatch.setenv("RARBOT_WEIGHTS_DIR", str(tmp_path))
    return tmp_path


def _place(name: str, data: bytes):
    path = registry.local_path(name)
    path.write_bytes(data)
    return path


def test_which_files_are_checked_how():
    kinds = {n: lock.check_kind(w) for n, w in registry.WEIGHTS.items()}
    assert kinds == {
        "clip_vitb32": "published sha256",
        "imagenet_rn50": "published prefix + lock",
        "dino_vits16": "lock",
        "dino_vits8": "lock",
        "dino_vitb16": "lock",
        "dinov2_vits14": "lock",
        "r3m_rn50": "lock",
    }


def test_first_use_of_a_placed_file_records_it(wdir):
    path = _place("dino_vits16", A)
    assert not lock.lock_path().exists()
    assert registry.resolve("dino_vits16") == path
    raw = json.loads((wdir / "weights.lock.json").read_text())
    assert set(raw) == {"dino_vits16"}
    e = raw["dino_vits16"]
    assert e["file"] == "dino_deitsmall16_pretrain.pth" and e["sha256"] == _sha(A)
    assert e["source"] == lock.SOURCE_FOUND
    assert datetime.fromisoformat(e["recorded_at"]).tzinfo is not None
    # a second load checks against the record and leaves it as it is
    assert registry.resolve("dino_vits16") == path
    assert json.loads((wdir / "weights.lock.json").read_text()) == raw


def test_a_changed_file_is_refused_at_load_and_relock_accepts_it(wdir, capsys):
    path = _place("r3m_rn50", A)
    registry.resolve("r3m_rn50")
    path.write_bytes(B)
    with pytest.raises(WeightsDigestError) as err:
        registry.resolve("r3m_rn50")
    msg = str(err.value)
    assert str(path) in msg and _sha(A) in msg and _sha(B) in msg
    assert "rarbot weights fetch r3m_rn50 --relock" in msg and "--force" in msg
    assert (err.value.expected, err.value.actual) == (_sha(A), _sha(B))
    assert cli_main(["weights", "verify"]) == 1
    assert "r3m_rn50: FAILED" in capsys.readouterr().out

    assert cli_main(["weights", "fetch", "r3m_rn50", "--relock"]) == 0  # no download: on disk
    assert registry.resolve("r3m_rn50") == path
    e = lock.read_lock()["r3m_rn50"]
    assert e.sha256 == _sha(B) and e.source == lock.SOURCE_RELOCK
    assert cli_main(["weights", "verify", "r3m_rn50"]) == 0


def test_entries_of_other_files_are_kept(wdir):
    _place("dino_vits16", A)
    _place("dinov2_vits14", B)
    registry.resolve("dino_vits16")
    registry.resolve("dinov2_vits14")
    got = lock.read_lock()
    assert got["dino_vits16"].sha256 == _sha(A) and got["dinov2_vits14"].sha256 == _sha(B)
    assert [p.name for p in wdir.iterdir() if p.name.startswith(".")] == []  # no temp left


def test_published_digest_is_checked_at_every_load_and_relock_cannot_override(wdir, capsys):
    path = _place("clip_vitb32", A)  # not OpenAI's file
    w = registry.get_weights_file("clip_vitb32")
    with pytest.raises(WeightsDigestError) as err:
        registry.resolve("clip_vitb32")
    assert str(path) in str(err.value) and w.sha256 in str(err.value) and _sha(A) in str(err.value)
    assert cli_main(["weights", "fetch", "clip_vitb32", "--relock"]) == 1
    assert "not the published" in capsys.readouterr().out
    assert not lock.lock_path().exists()  # a published digest is not locked


def test_published_prefix_then_lock(wdir, monkeypatch):
    # no file can be made to start with torchvision's real prefix: publish the test file's own
    w = registry.get_weights_file("imagenet_rn50")
    monkeypatch.setitem(registry.WEIGHTS, w.name, dataclasses.replace(w, sha256_prefix=_sha(A)[:8]))
    path = _place("imagenet_rn50", A)
    registry.resolve("imagenet_rn50")
    assert lock.read_lock()["imagenet_rn50"].sha256 == _sha(A)
    path.write_bytes(B)
    with pytest.raises(WeightsDigestError, match="does not start with the published prefix"):
        registry.resolve("imagenet_rn50")
    # a prefix every file has: what catches the change is the lock
    monkeypatch.setitem(registry.WEIGHTS, w.name, dataclasses.replace(w, sha256_prefix=""))
    with pytest.raises(WeightsDigestError, match="recorded for 'imagenet_rn50'"):
        registry.resolve("imagenet_rn50")


def test_changed_default_resnet50_is_an_error_not_random_weights(wdir, monkeypatch):
    from rarbot.align.backbones import build_backbone, default_resnet50_weights

    w = registry.get_weights_file("imagenet_rn50")
    monkeypatch.setitem(registry.WEIGHTS, w.name, dataclasses.replace(w, sha256_prefix=""))
    assert default_resnet50_weights() is None  # not fetched: no default, random init
    path = _place("imagenet_rn50", A)
    lock.record("imagenet_rn50", _sha(B), "test")
    with pytest.raises(WeightsDigestError) as err:  # what build_backbone takes by default
        default_resnet50_weights()
    assert str(path) in str(err.value)
    with pytest.raises(WeightsDigestError):  # the same file passed by its path
        build_backbone("resnet18-frozen", str(path), seed=0)


def test_official_encoder_weights_are_checked_at_every_load(wdir):
    from rarbot.retrieval.encoders import dino as dino_enc
    from rarbot.retrieval.registry import build_encoder

    torch.manual_seed(0)
    sd = dino_enc.build_vit("vit_small_patch16_224", 224, tiny=True).state_dict()
    path = registry.local_path("dino_vits16")
    torch.save(sd, path)
    enc = build_encoder("dino_vits16", weights="official", tiny=True)
    assert enc.weights_hash == lock.read_lock()["dino_vits16"].sha256
    sd["norm.weight"] = sd["norm.weight"] + 1.0  # another checkpoint of the same architecture
    torch.save(sd, path)
    with pytest.raises(WeightsDigestError, match="--relock"):
        build_encoder("dino_vits16", weights="official", tiny=True)
    with pytest.raises(WeightsDigestError):  # the official file passed by its path
        build_encoder("dino_vits16", weights=path, tiny=True)
    other = wdir / "elsewhere" / "mine.pth"  # a user's own file: not the official one
    other.parent.mkdir()
    torch.save(sd, other)
    assert build_encoder("dino_vits16", weights=other, tiny=True).weights_hash != enc.weights_hash


@pytest.mark.parametrize(
    "text, says",
    [
        ("{not json", "not a readable weights lock"),
        ('["dino_vits16"]', "JSON object"),
        ('{"dino_vits16": {"file": "x", "sha256": 3}}', "entry 'dino_vits16'"),
    ],
)
def test_malformed_lock_names_the_file(wdir, text, says):
    _place("dino_vits16", A)
    (wdir / "weights.lock.json").write_text(text)
    with pytest.raises(WeightsError, match=says) as err:
        registry.resolve("dino_vits16")
    assert str(wdir / "weights.lock.json") in str(err.value)


def test_list_says_how_each_file_is_checked(wdir, capsys):
    _place("dino_vits16", A)
    registry.resolve("dino_vits16")
    assert cli_main(["weights", "list"]) == 0
    out = capsys.readouterr().out
    assert str(wdir / "weights.lock.json") in out
    lines = {ln.split()[0]: ln for ln in out.splitlines() if ln.startswith("  ") and ln.split()}
    assert "lock (" + _sha(A)[:16] in lines["dino_vits16"]
    assert "not yet recorded" in lines["dino_vits8"]
    assert "published sha256 40d36571" in lines["clip_vitb32"]
    assert "prefix 0676ba61" in lines["imagenet_rn50"]
