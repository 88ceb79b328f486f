"""End to end: train-align on a tiny synthetic buffer -> checkpoint, metrics, curve, TorchScript."""

import json

import numpy as np
import pytest
import torch

from rarbot import constants as C
from rarbot.align.export import load_exported, sha256_file
from rarbot.testing.align_scenes import write_alignment_buffer

SIZE = 32


@pytest.fixture(scope="module")
def buffer(tmp_path_factory):
    path = tmp_path_factory.mktemp("align") / "buf"
    write_alignment_buffer(path, num_train=3, num_intra=1, num_observations=24, size=SIZE)
    return path


@pytest.mark.slow
def test_train_export_and_reload_through_the_cli(buffer, tmp_path):
    from rarbot.cli import main

    cfg = tmp_path / "align_tiny.yaml"
    cfg.write_text(f"""name: tiny
image_size: {SIZE}
model: {{backbone: resnet18-frozen, feature_pool: 1, depth_size: 4, hidden: [64]}}
train: {{epochs: 25, batch_size: 16, patience: 30}}
""")
    out = tmp_path / "models" / "tiny"
    with pytest.warns(UserWarning, match="RANDOM"):
        assert (
            main(
                [
                    "train-align",
                    "--buffer",
                    str(buffer),
                    "--config",
                    str(cfg),
                    "--out",
                    str(out),
                    "--quiet",
                ]
            )
            == 0
        )
    metrics = json.loads((out / "metrics.json").read_text())
    man = json.loads((out / C.MODEL_MANIFEST_NAME).read_text())
    assert (out / "learning_curve.png").stat().st_size > 1000
    assert (
        man["kind"] == "alignment"
        and man["weights_random"] is True
        and metrics["weights_random"] is True
    )
    assert man["sha256"] == sha256_file(out / C.MODEL_ARTIFACT_NAME)
    assert (
        man["image_size"] == [SIZE, SIZE]
        and [i["dtype"] for i in man["inputs"]] == ["uint8", "float32"] * 2
    )
    assert metrics["pairs"]["val_object"] == 24 and metrics["pairs"]["val_pose"] > 0
    # it learned: held-out pose error well below predicting the mean displacement
    labels = np.array(metrics["label_stats"]["std"])
    chance_mm = 1000 * np.linalg.norm(labels[:3])
    assert metrics["val_pose"]["trans_mm_median"] < 0.6 * chance_mm
    # the features were cached on disk and are reused
    assert list((out / "features_cache").rglob("*.npz"))

    ts, _ = load_exported(out)
    from rarbot.align.checkpoint import load_checkpoint
    from rarbot.align.export import example_inputs

    net, _, _ = load_checkpoint(out)
    x = example_inputs(SIZE, batch=2, seed=5)
    with torch.no_grad():
        assert float((net(*x) - ts(*x)).abs().max()) <= 1e-5

    # export-align re-exports the checkpoint with the same behaviour
    out2 = tmp_path / "models" / "tiny2"
    assert main(["export-align", "--checkpoint", str(out), "--out", str(out2)]) == 0
    ts2, man2 = load_exported(out2)
    with torch.no_grad():
        assert float((ts(*x) - ts2(*x)).abs().max()) <= 1e-5
    assert man2["config_hash"] == man["config_hash"]


@pytest.mark.slow
def test_compact_cnn_with_augmentation_learns_what_an_untrained_one_does_not(buffer, tmp_path):
    """The compact CNN with augmentation, trained 12 epochs on the fixed tiny buffer, against the
    same network and data with lr 0 (its weights stay at their initialisation): the trained one
    must reach losses and a held-out pose error that the untrained one does not (measured:
    validation loss 0.14 against 0.69, 18 mm against 42 mm; predicting the mean displacement
    gives 43 mm). A training step that does not update, a loss on the wrong targets or a
    validation on the wrong pairs fails here."""
    from rarbot.align.config import AlignConfig
    from rarbot.align.train import train_alignment

    def config(name: str, epochs: int, **train) -> AlignConfig:
        return AlignConfig.from_dict(
            {
                "name": name,
                "image_size": SIZE,
                "augment": {"enabled": True},
                "model": {"backbone": "compact-cnn", "compact_channels": [8, 16], "hidden": [32]},
                "train": {"epochs": epochs, "batch_size": 16, "patience": 100, **train},
            }
        )

    untrained = train_alignment(buffer, config("u", 2, lr=0.0), tmp_path / "u", progress=False)
    trained = train_alignment(buffer, config("t", 12), tmp_path / "t", progress=False)
    u, t = untrained.metrics, trained.metrics
    assert t["epochs_run"] == 12 and len(t["history"]) == 12 and trained.manifest.is_file()
    assert t["pairs"] == u["pairs"]  # the same pairs, so the two are comparable
    assert t["history"][-1]["train_loss"] < 0.6 * u["history"][-1]["train_loss"]
    assert t["best_val_loss"] < 0.5 * u["best_val_loss"]
    chance_mm = 1000 * np.linalg.norm(np.array(t["label_stats"]["std"])[:3])
    assert u["val_pose"]["trans_mm_median"] > 0.8 * chance_mm  # untrained: about chance
    assert t["val_pose"]["trans_mm_median"] < 0.6 * chance_mm
    assert t["val_pose"]["trans_mm_median"] < 0.6 * u["val_pose"]["trans_mm_median"]
    assert t["val_pose"]["n"] == u["val_pose"]["n"] > 0


@pytest.mark.slow
def test_bf16_training_learns_as_fp32_does_and_exports_float32(buffer, tmp_path, monkeypatch):
    """train.precision bf16: the training steps (and the per-epoch validation) autocast to
    bfloat16, the weights, the final metrics and the export stay float32, and it learns as the
    fp32 run does. Run as if the CPU had native bfloat16, so that the autocast path is tested
    on every machine (emulated where it has not: slower, the same numbers)."""
    from rarbot.align import train as train_module
    from rarbot.align.config import AlignConfig
    from rarbot.align.train import train_alignment

    monkeypatch.setattr(train_module, "native_bf16", lambda: True)
    runs = {}
    for precision in ("fp32", "bf16"):
        cfg = AlignConfig.from_dict(
            {
                "name": precision,
                "image_size": SIZE,
                "model": {"backbone": "compact-cnn", "compact_channels": [8, 16], "hidden": [32]},
                "train": {"epochs": 6, "batch_size": 16, "patience": 100, "precision": precision},
            }
        )
        runs[precision] = train_alignment(buffer, cfg, tmp_path / precision, progress=False)
    loss = {k: [h["val_pose_loss"] for h in r.metrics["history"]] for k, r in runs.items()}
    assert loss["bf16"][-1] < 0.7 * loss["bf16"][0]  # it learns
    assert loss["bf16"][-1] < 1.5 * loss["fp32"][-1]  # about as well as fp32
    module, man = load_exported(tmp_path / "bf16")
    assert man["config"]["train"]["precision"] == "bf16"
    assert runs["bf16"].metrics["precision"] == "bf16"
    assert runs["fp32"].metrics["precision"] == "fp32"
    assert all(p.dtype == torch.float32 for p in module.parameters())
    x = [torch.zeros((1, SIZE, SIZE, 3), dtype=torch.uint8), torch.full((1, SIZE, SIZE), 0.3)]
    assert module(x[0], x[1], x[0], x[1]).dtype == torch.float32


def test_bf16_without_native_bfloat16_trains_in_fp32_and_says_so(buffer, tmp_path, monkeypatch):
    """Emulated bfloat16 is ~16x slower per step than fp32 (rarbot.bench.align_train_bench), so
    on a CPU without it train.precision bf16 warns and trains in fp32, and the metrics and the
    manifest record the precision that ran: the same weights as an fp32 run of the same config."""
    from rarbot.align import train as train_module
    from rarbot.align.config import AlignConfig
    from rarbot.align.train import train_alignment

    monkeypatch.setattr(train_module, "native_bf16", lambda: False)

    def config(precision):
        return AlignConfig.from_dict(
            {
                "name": "emulated",
                "image_size": SIZE,
                "model": {"backbone": "compact-cnn", "compact_channels": [8], "hidden": [16]},
                "train": {"epochs": 2, "batch_size": 16, "patience": 100, "precision": precision},
            }
        )

    runs = {"fp32": train_alignment(buffer, config("fp32"), tmp_path / "fp32", progress=False)}
    with pytest.warns(UserWarning, match="no native bfloat16.*training in fp32"):
        runs["bf16"] = train_alignment(buffer, config("bf16"), tmp_path / "bf16", progress=False)
    assert runs["bf16"].metrics["precision"] == "fp32"
    _, man = load_exported(tmp_path / "bf16")
    assert man["config"]["train"]["precision"] == "bf16"  # what was asked
    assert man["metrics"]["precision"] == "fp32"  # what ran
    h = {k: [e["train_loss"] for e in r.metrics["history"]] for k, r in runs.items()}
    np.testing.assert_allclose(h["bf16"], h["fp32"], rtol=1e-4)


def test_manifest_that_does_not_match_the_artefact(tmp_path):
    from rarbot.align.config import AlignConfig
    from rarbot.align.export import export_network
    from rarbot.align.model import build_network

    cfg = AlignConfig.from_dict(
        {
            "image_size": SIZE,
            "model": {"backbone": "compact-cnn", "compact_channels": [4], "hidden": [8]},
        }
    )
    net, info = build_network(cfg)
    export_network(net, cfg, info, tmp_path / "m")
    load_exported(tmp_path / "m")
    with open(tmp_path / "m" / C.MODEL_ARTIFACT_NAME, "ab") as f:
        f.write(b"x")
    with pytest.raises(ValueError, match="field 'sha256'"):
        load_exported(tmp_path / "m")
    man = json.loads((tmp_path / "m" / C.MODEL_MANIFEST_NAME).read_text())
    man["kind"] = "encoder"
    (tmp_path / "m" / C.MODEL_MANIFEST_NAME).write_text(json.dumps(man))
    with pytest.raises(ValueError, match="field 'kind'"):
        load_exported(tmp_path / "m")


@pytest.mark.slow
def test_demo_recipe_coarse_fine_goal_swap_and_time_budget(buffer, tmp_path):
    """The align_demo recipe in miniature: pooled input, coarse + fine heads, goal swap, and a
    wall-clock budget that ends the epochs (the LR reaches ~0 within it)."""
    from rarbot.align.config import AlignConfig
    from rarbot.align.train import train_alignment

    cfg = AlignConfig.from_dict(
        {
            "name": "d",
            "image_size": SIZE,
            "augment": {"enabled": True, "background_swap": 0.5, "max_shift_px": 0},
            "data": {"goal_swap_fraction": 0.3},
            "model": {
                "backbone": "compact-cnn",
                "compact_channels": [8, 16],
                "hidden": [32],
                "input_size": 16,
                "fine_radius_m": 0.05,
                "fine_switch_m": 0.03,
            },
            "train": {
                "epochs": 1000,
                "batch_size": 16,
                "time_budget_s": 3.0,
                "fine_rotation_weight": 10.0,
                "patience": 1000,
            },
        }
    )
    res = train_alignment(buffer, cfg, tmp_path / "d", progress=False)
    h = res.metrics["history"]
    assert 1 <= len(h) < 1000 and h[-1]["lr"] < 0.05 * cfg.train.lr
    module, man = load_exported(tmp_path / "d")
    assert man["config"]["model"]["fine_radius_m"] == 0.05
    x = [torch.from_numpy(np.zeros((1, SIZE, SIZE, 3), np.uint8)), torch.full((1, SIZE, SIZE), 0.3)]
    assert module(x[0], x[1], x[0], x[1]).shape == (1, 4)


def test_cross_object_goals_show_another_objects_bottleneck_with_the_live_objects_label(
    buffer, tmp_path
):
    """data.cross_object_goal_fraction: a share of the bottleneck-goal pairs takes another
    training object's bottleneck (same task) as the goal; the labels stay the live object's."""
    from rarbot.align.config import AlignConfig
    from rarbot.align.train import AlignmentRun, load_demos, pair_index

    def batch(fraction: float):
        cfg = AlignConfig.from_dict(
            {
                "name": "x",
                "image_size": SIZE,
                "data": {"cross_object_goal_fraction": fraction},
                "model": {"backbone": "compact-cnn", "compact_channels": [8], "hidden": [8]},
                "train": {"batch_size": 32},
            }
        )
        demos = load_demos(buffer, cfg, False)
        run = AlignmentRun(cfg, demos, pair_index(demos, cfg), tmp_path, False, 0.0)
        sel = np.arange(32)
        (_, _, rg, _), _, lab, _, _, demo_i = run.compact_train_batch(sel)
        own = np.stack([run.img_demos[i].goal_rgb for i in demo_i])
        return run, rg.numpy(), own, lab, demo_i

    run, rg, own, lab, demo_i = batch(0.5)
    foreign = [k for k in range(len(demo_i)) if not np.array_equal(rg[k], own[k])]
    assert len(foreign) == 16  # half the batch, every row's goal being o_b here
    goals = {i: run.img_demos[i].goal_rgb for i in range(len(run.img_demos))}
    for k in foreign:  # another training object's bottleneck, never the row's own
        match = [i for i, g in goals.items() if np.array_equal(rg[k], g)]
        assert match and match[0] != demo_i[k]
        assert run.img_demos[match[0]].task == run.img_demos[demo_i[k]].task
    _, rg0, own0, lab0, demo_i0 = batch(0.0)
    assert np.array_equal(rg0, own0)
    np.testing.assert_array_equal(demo_i0, demo_i)
    np.testing.assert_allclose(lab0, lab)  # the label is the live object's own bottleneck
    with pytest.raises(ValueError, match="cross_object_goal_fraction"):
        AlignConfig.from_dict({"name": "y", "data": {"cross_object_goal_fraction": 1.5}})
