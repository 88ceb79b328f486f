"""Every experiment end to end at a tiny size, through the real verbs (collection in MuJoCo,
training, TorchScript export, the C++ runtime's episodes): the files and figures exist with one
row per method and object, the methods ran as what they claim (policy steps, oracle goals), the
artefacts are shared between experiments, a rerun resumes instead of redoing, and episodes on a
local Ray with 2 workers give the same records as in this process."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from rarbot.experiments.config import ExperimentConfig
from rarbot.experiments.engine import read_rows, run_shards, shards_of
from rarbot.experiments.runner import MODULES, run_experiment

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("experiments")
    (root / "align.yaml").write_text(
        "name: tiny\nimage_size: 128\nmodel: {backbone: compact-cnn, input_size: 32, "
        "compact_channels: [8, 16], hidden: [32]}\ntrain: {epochs: 1, batch_size: 16}\n"
    )
    (root / "bc.yaml").write_text(
        "name: bc_tiny\nimage_size: 128\ninput_size: 32\nchannels: [8, 16]\nhidden: 32\n"
        "steps: 10\nbatch_size: 16\n"
    )
    (root / "guapo.yaml").write_text(
        "name: guapo_tiny\nalign:\n  image_size: 128\n  model: {backbone: compact-cnn, "
        "goal_conditioned: false, input_size: 32, compact_channels: [8, 16], hidden: [32]}\n"
        "  data: {goal_swap_fraction: 0.0}\n  train: {epochs: 1, batch_size: 16}\n"
        "policy: {image_size: 128, input_size: 32, channels: [8, 16], hidden: 32, steps: 10, "
        "batch_size: 16, segment: trajectory}\n"
    )
    return root


def tiny(root: Path, **fields) -> ExperimentConfig:
    base = dict(
        train_objects=["can_train_0"],
        test_objects=["can_train_0", "can_intra_0"],
        observations=6,
        episodes=1,
        max_policy_steps=12,
        encoder="colour_shape",
        align_config=str(root / "align.yaml"),
        bc_config=str(root / "bc.yaml"),
        guapo_config=str(root / "guapo.yaml"),
        workers=1,
    )
    return ExperimentConfig.from_dict(base | fields, source="tiny")


def results_csv(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


def test_general_objects_tiny_and_its_resume(root):
    cfg = tiny(root, name="general-objects", methods=["rar", "bc", "vinn", "bc-guapo"], workers=2)
    paths = run_experiment(cfg, root / "results", progress=False)
    entries = results_csv(paths["csv"])
    assert {(e["label"], e["object"]) for e in entries} == {
        (m, o) for m in ("rar", "bc", "vinn", "bc-guapo") for o in ("can_train_0", "can_intra_0")
    }
    rows = read_rows(root / "results" / "general-objects" / "episodes.jsonl")
    assert len(rows) == 8
    for r in rows:
        assert r["split"] == ("train" if r["object"] == "can_train_0" else "intra")
    md = paths["report"].read_text()
    assert all(f"| {m} |" in md for m in ("rar", "bc", "vinn", "bc-guapo"))
    assert paths["figure"].read_bytes()[:8] == PNG
    # a rerun records nothing new and keeps the rows
    state = json.loads((root / "results" / "general-objects" / "experiment.json").read_text())
    run_experiment(cfg, root / "results", progress=False)
    state = json.loads((root / "results" / "general-objects" / "experiment.json").read_text())
    assert state["runs"][-1]["shards_run"] == 0
    assert len(read_rows(root / "results" / "general-objects" / "episodes.jsonl")) == 8


def test_data_scaling_tiny_reuses_the_one_demonstration_memory(root):
    mem1 = next((root / "results" / ".artefacts").glob("mem-can_train_0-d1-*/buffer"), None)
    stamp = mem1 / "manifest.json" if mem1 else None
    before = stamp.stat().st_mtime_ns if stamp else None
    cfg = tiny(root, name="data-scaling", methods=["rar", "bc"], demos_per_object=[1, 2])
    paths = run_experiment(cfg, root / "results", progress=False)
    entries = results_csv(paths["csv"])
    assert {(e["label"], e["demos"]) for e in entries if e["split"] == "all"} == {
        ("rar", "1"), ("rar", "2"), ("bc", "1"), ("bc", "2")
    }  # fmt: skip
    if before is not None:
        assert stamp.stat().st_mtime_ns == before  # general-objects' memory, not recollected
    [mem2] = (root / "results" / ".artefacts").glob("mem-can_train_0-d2-*/buffer")
    from rarbot.buffer import MemoryBuffer

    assert len(MemoryBuffer.open(mem2).entries) == 2  # two placements, two demonstrations
    assert paths["figure"].read_bytes()[:8] == PNG


def test_replay_vs_policy_tiny(root):
    cfg = tiny(
        root,
        name="replay-vs-policy",
        methods=["replay-oracle", "bc-guapo"],
        tasks=["grasp_can"],
        demos_per_object=[1, 2],
        test_objects="protocol",  # unused: each task tests its own unseen object
    )
    paths = run_experiment(cfg, root / "results", progress=False)
    rows = read_rows(root / "results" / "replay-vs-policy" / "episodes.jsonl")
    assert sorted(r["label"] for r in rows) == ["bc-guapo-1", "bc-guapo-2", "replay-oracle"]
    assert {r["object"] for r in rows} == {"can_intra_0"}
    oracle = next(r for r in rows if r["label"] == "replay-oracle")
    assert oracle["goal"] == "oracle" and oracle["retrieved"] == "can_train_0"
    md = paths["report"].read_text()
    assert "| paper: replay-oracle | 0.8 |" in md and "| bc-guapo-2 |" in md


def test_retrieval_backbones_tiny(root):
    cfg = tiny(
        root,
        name="retrieval-backbones",
        test_objects=["can_intra_0"],
        query_observations=3,
        encoders=["colour_shape"],
    )
    paths = run_experiment(cfg, root / "results", progress=False)
    entries = results_csv(paths["csv"])
    intra = [e for e in entries if e["split"] == "intra" and e["criterion"] == "class"]
    assert intra and intra[0]["encoder"] == "colour_shape" and int(intra[0]["n"]) == 3
    # one training object: every query of its class retrieves it
    assert float(intra[0]["accuracy"]) == 1.0
    assert paths["figure"].read_bytes()[:8] == PNG and "colour_shape" in paths["report"].read_text()


def test_local_ray_with_two_workers_gives_the_same_records(root):
    import importlib

    cfg = tiny(root, name="general-objects", methods=["rar"], workers=2)
    from rarbot.experiments.artefacts import Artefacts

    variants = importlib.import_module(MODULES["general-objects"]).plan(
        cfg, Artefacts(root / "results")
    )
    shards = shards_of(variants)
    here = root / "here.jsonl"
    on_ray = root / "ray.jsonl"
    assert run_shards(shards, here, workers=1, progress=False) == 2
    assert run_shards(shards, on_ray, workers=2, ray_address="", progress=False) == 2
    key = lambda r: r["object"]  # noqa: E731
    a, b = sorted(read_rows(here), key=key), sorted(read_rows(on_ray), key=key)
    fields = ("object", "scene_seed", "success", "outcome", "reason", "iterations", "retrieved")
    assert [{k: r[k] for k in fields} for r in a] == [{k: r[k] for k in fields} for r in b]
