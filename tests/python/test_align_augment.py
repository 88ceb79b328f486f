"""Alignment training augmentation: background swap keeps the object, goal-swap pairs are labelled
with the true relative displacement."""

import numpy as np
import pytest
import torch

from rarbot.align.augment import augment_batch, background_mask, background_swap
from rarbot.align.config import AlignConfig
from rarbot.align.evaluate import apply_displacement, displacement_in_ee
from rarbot.align.frames import poses_from_labels, relative_labels
from rarbot.align.goal_swap import GoalSwapSampler


def scene(b=4, size=16, seed=0):
    """Tables at depth 0.3 with a raised square 'object' (depth 0.2) and random table colours."""
    g = torch.Generator().manual_seed(seed)
    rgb = torch.randint(0, 256, (b, size, size, 3), dtype=torch.uint8, generator=g)
    depth = torch.full((b, size, size), 0.3)
    depth[:, 4:8, 4:8] = 0.2
    depth[:, :, -2:] = 1.05  # floor beyond the table edge
    rgb[:, 4:8, 4:8] = torch.tensor([255, 0, 0], dtype=torch.uint8)
    return rgb, depth, torch.full((b,), 0.3)


def test_background_mask_is_table_and_floor_and_empty_when_unknown():
    _, depth, table = scene()
    m = background_mask(depth, table)
    assert not m[:, 4:8, 4:8].any() and m[:, 0, 0].all() and m[:, :, -1].all()
    table[1] = float("nan")
    assert not background_mask(depth, table)[1].any()


def test_background_swap_keeps_the_object_and_changes_the_table():
    rgb, depth, table = scene(b=6)
    g = torch.Generator().manual_seed(1)
    r2, d2 = background_swap(rgb, depth, table, 1.0, g)
    assert torch.equal(r2[:, 4:8, 4:8], rgb[:, 4:8, 4:8])
    assert torch.equal(d2[:, 4:8, 4:8], depth[:, 4:8, 4:8])
    bg = background_mask(depth, table)
    assert (r2 != rgb).any(-1)[bg].float().mean() > 0.5  # the table texture is not kept
    # background depth stays at the table or beyond it (the floor keeps its offset)
    assert torch.all(d2[bg] >= 0.3 - 1e-6)
    assert r2.dtype == torch.uint8 and d2.dtype == torch.float32


def test_background_swap_probability_zero_is_identity():
    rgb, depth, table = scene()
    r2, d2 = background_swap(rgb, depth, table, 0.0, torch.Generator().manual_seed(0))
    assert torch.equal(r2, rgb) and torch.equal(d2, depth)


def test_augment_batch_shifts_live_and_goal_together():
    cfg = AlignConfig.from_dict(
        {"augment": {"enabled": True, "color_jitter": 0.0, "depth_noise_m": 0.0, "max_shift_px": 3}}
    )
    rgb, depth, table = scene()
    out = augment_batch(
        (rgb, depth, rgb.clone(), depth.clone()), table, table, cfg, torch.Generator()
    )
    assert torch.equal(out[0], out[2]) and torch.equal(out[1], out[3])


def test_poses_from_labels_invert_the_label_definition():
    rng = np.random.default_rng(0)
    labels = np.column_stack([rng.normal(0, 0.1, (40, 3)), rng.uniform(-3, 3, 40)])
    p = poses_from_labels(labels)
    b = np.zeros(4)
    for pi, di in zip(p, labels, strict=True):
        assert np.allclose(displacement_in_ee(pi, b), di, atol=1e-12)
    q = rng.normal(0, 0.1, (40, 4))
    rel = relative_labels(p, q)
    for pi, qi, r in zip(p, q, rel, strict=True):
        assert np.allclose(apply_displacement(pi, r)[:3], qi[:3], atol=1e-12)


def test_goal_swap_pairs_are_near_and_correctly_labelled():
    from rarbot.align.dataset import AlignDemo

    rng = np.random.default_rng(1)
    n = 200
    labels = np.column_stack([rng.uniform(-0.15, 0.15, (n, 3)), rng.uniform(-1, 1, n)])
    img = np.zeros((n, 8, 8, 3), np.uint8)
    demo = AlignDemo(
        "d",
        "o",
        "c",
        "train",
        img[0],
        np.zeros((8, 8), np.float32),
        img,
        np.zeros((n, 8, 8), np.float32),
        labels,
    )
    rows = np.column_stack([np.zeros(n, int), np.arange(n)])
    s = GoalSwapSampler.build([demo], rows, radius_m=0.08, k=5)
    assert len(s.goals[0]) > 0
    d, live, goal, rel = s.sample(np.zeros(50, int), np.random.default_rng(2))
    assert np.all(np.linalg.norm(labels[goal, :3], axis=1) < 0.08)
    p = poses_from_labels(labels)
    assert np.allclose(rel, relative_labels(p[live], p[goal]))
    assert np.median(np.linalg.norm(rel[:, :3], axis=1)) < np.median(
        np.linalg.norm(labels[:, :3], axis=1)
    )


def test_config_rejects_bad_fractions():
    with pytest.raises(ValueError, match="goal_swap_fraction"):
        AlignConfig.from_dict({"data": {"goal_swap_fraction": 1.5}})
    with pytest.raises(ValueError, match="input_size"):
        AlignConfig.from_dict({"image_size": 64, "model": {"input_size": 128}})
