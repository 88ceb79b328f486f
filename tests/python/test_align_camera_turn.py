"""Camera-turn augmentation: a live image turned about its centre is the view the simulator
renders from the pose the turn implies, and the relabelled target leads to the bottleneck."""

import numpy as np
import pytest
import torch

from rarbot.align.augment import random_turns, turn_images
from rarbot.align.evaluate import apply_displacement
from rarbot.align.frames import poses_from_labels, relative_labels, turn_about_camera


def test_turn_about_camera_keeps_the_camera_and_turns_the_yaw():
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.normal(0, 0.1, (20, 3)), rng.uniform(-3, 3, 20)])
    cam = np.array([0.0, -0.07])
    alpha = rng.uniform(-3, 3, 20)
    q = turn_about_camera(p, alpha, cam)

    def camera(poses):
        c, s = np.cos(poses[:, 3]), np.sin(poses[:, 3])
        return poses[:, :2] + np.column_stack([c * cam[0] - s * cam[1], s * cam[0] + c * cam[1]])

    assert np.allclose(camera(q), camera(p), atol=1e-12)
    assert np.allclose(np.cos(q[:, 3] - p[:, 3]), np.cos(alpha)) and np.allclose(q[:, 2], p[:, 2])


def test_turn_by_zero_is_the_identity_and_corners_become_table():
    rgb = torch.randint(0, 256, (2, 16, 16, 3), dtype=torch.uint8)
    depth = torch.rand(2, 16, 16) * 0.1 + 0.2
    r, d = turn_images(rgb, depth, torch.zeros(2), torch.full((2,), 0.4))
    assert torch.equal(r, rgb) and torch.allclose(d, depth)
    _, d = turn_images(rgb, depth, torch.full((2,), np.pi / 4), torch.full((2,), 0.4))
    assert torch.all(d[:, 0, 0] == 0.4) and torch.all(d[:, 8, 8] < 0.31)
    assert torch.all(random_turns(50, 0.0, torch.Generator()) == 0)
    assert (
        random_turns(400, 0.5, torch.Generator().manual_seed(0)) != 0
    ).float().mean() == pytest.approx(0.5, abs=0.1)


@pytest.fixture(scope="module")
def mug_views():
    from rarbot import _core
    from rarbot.geometry import Pose4, end_effector_to_se3
    from rarbot.sim.world import bottleneck_world_pose

    cfg = _core.WorldConfig()
    cfg.settle_time = 0.02
    world = _core.World(_core.Catalog.procedural(0).get("mug_train_0"), cfg)
    world.reset(3)
    renderer = _core.Renderer(world)
    camera_xy = np.asarray(_core.wrist_camera_position(Pose4(0, 0, 0, 0), cfg))[:2]
    b = np.asarray(bottleneck_world_pose(world).to_numpy())
    p = b + np.array([0.01, -0.015, 0.03, 0.2])

    def view(pose):
        world.teleport_gripper(np.asarray(end_effector_to_se3(Pose4(*pose))))
        rgb, depth = renderer.render_wrist(world)
        return torch.from_numpy(np.array(rgb))[None], torch.from_numpy(np.array(depth))[None]

    return view, p, b, camera_xy


def _inner_disc(h):
    yy, xx = np.mgrid[:h, :h] - (h - 1) / 2
    return torch.from_numpy(np.hypot(yy, xx) < 0.45 * h)


@pytest.mark.parametrize("alpha", [0.7, -2.2])
def test_turned_image_is_the_rendered_view_from_the_turned_pose(mug_views, alpha):
    view, p, _, camera_xy = mug_views
    rgb, depth = view(p)
    q = turn_about_camera(p[None], np.array([alpha]), camera_xy)[0]
    rgb_q, depth_q = view(q)
    table = torch.tensor([float(depth.max())])
    disc = _inner_disc(depth.shape[1])

    def depth_error(sign):
        _, d = turn_images(rgb, depth, torch.tensor([sign * alpha]), table)
        return float((d[0] - depth_q[0]).abs()[disc].mean())

    right, wrong = depth_error(1.0), depth_error(-1.0)
    print(
        f"alpha {alpha}: depth error {right * 1000:.2f} mm turned the right way, {wrong * 1000:.1f} mm the wrong way"
    )
    assert right < 0.002, right  # metres, mean over the inner disc (edges resample)
    assert wrong > 5 * right
    r, _ = turn_images(rgb, depth, torch.tensor([alpha]), table)
    assert float((r[0].float() - rgb_q[0].float()).abs()[disc].mean()) < 12  # of 255


def test_turned_label_leads_to_the_bottleneck(mug_views):
    _, p, b, camera_xy = mug_views
    label = relative_labels(p[None], b[None])
    p_b = poses_from_labels(label)  # p in the frame of b
    q_b = turn_about_camera(p_b, np.array([1.3]), camera_xy)
    new = relative_labels(q_b, np.zeros((1, 4)))[0]
    q_world = turn_about_camera(p[None], np.array([1.3]), camera_xy)[0]
    assert np.allclose(apply_displacement(q_world, new), b, atol=1e-9)


def test_bad_camera_attribute_and_config_are_named():
    from rarbot import constants as C
    from rarbot.align.config import AlignConfig
    from rarbot.align.dataset import AlignDataError, wrist_camera_xy

    class Demo:
        attributes = {C.ATTRS_WRIST_CAMERA_IN_YAW_FRAME: [0.0, "x", 0.1]}

    with pytest.raises(AlignDataError, match="demo_3.h5.*wrist_camera_in_yaw_frame.*x, y, z"):
        wrist_camera_xy(Demo(), "demo_3.h5")
    Demo.attributes = {}
    assert wrist_camera_xy(Demo(), "d") is None  # no camera turns for this demonstration
    with pytest.raises(ValueError, match="augment.camera_turn"):
        AlignConfig.from_dict({"augment": {"camera_turn": 2}})


def symmetric_buffer(path, symmetries):
    """A tiny synthetic buffer (two training demonstrations, then intra-class ones) whose
    demonstrations carry the attributes the simulator's collection writes, with these
    rotational symmetries."""
    from rarbot import constants as C
    from rarbot.buffer import MemoryBuffer
    from rarbot.testing.align_scenes import alignment_demonstration

    buf = MemoryBuffer.create(path)
    for i, order in enumerate(symmetries):
        d = alignment_demonstration(i, 24, 32, "train" if i < 2 else "intra")
        d.attributes.update(
            {
                C.ATTRS_ROTATIONAL_SYMMETRY: order,
                C.ATTRS_PLACEMENT: [0.5, 0.07, 0.3],
                C.ATTRS_WRIST_CAMERA_IN_YAW_FRAME: [0.0, -0.07, 0.0],
            }
        )
        buf.append(d)
    return path


def test_free_symmetric_yaw_leaves_the_turn_outputs_of_symmetric_objects_untrained(tmp_path):
    """train.free_symmetric_yaw: pairs of continuously symmetric objects carry no (sin, cos)
    loss. Trained on such objects only (no weight decay), the weights of the head's sin and cos
    outputs stay at their initial values while those of x, y, z move."""
    from rarbot.align.checkpoint import CHECKPOINT_NAME, load_checkpoint
    from rarbot.align.config import AlignConfig
    from rarbot.align.model import build_network
    from rarbot.align.train import train_alignment

    d = {
        "name": "free",
        "image_size": 32,
        "model": {
            "backbone": "compact-cnn",
            "compact_channels": [8],
            "hidden": [16],
            "input_size": 16,
            "camera_frame": True,
        },
        "train": {"epochs": 1, "batch_size": 8, "weight_decay": 0.0, "free_symmetric_yaw": True},
    }
    symmetric_buffer(tmp_path / "buf", [0, 0, 0])
    res = train_alignment(tmp_path / "buf", AlignConfig.from_dict(d), tmp_path / "m", False)
    trained = load_checkpoint(res.out_dir / CHECKPOINT_NAME)[0].head[-1]
    initial = build_network(AlignConfig.from_dict(d))[0].head[-1]
    for p, p0 in ((trained.weight, initial.weight), (trained.bias, initial.bias)):
        assert torch.equal(p[3:], p0[3:])  # sin, cos: no gradient
        assert not torch.equal(p[:3], p0[:3])  # x, y, z: trained
    d["model"]["camera_frame"] = False
    with pytest.raises(ValueError, match="train.free_symmetric_yaw: needs model.camera_frame"):
        AlignConfig.from_dict(d).validate()


@pytest.mark.parametrize(
    "more, model_more",
    [
        ({}, {}),
        ({"lateral_scale": 1.0, "recolour": 0.5}, {}),
        ({"reverse_pairs": 0.5, "recolour": 0.5}, {"reverse_average": True}),
        ({"recolour": 0.5}, {"reverse_average": True, "camera_frame": True}),
    ],
    ids=["turns", "turns+stretch+recolour", "turns+reversed", "turns+camera-frame"],
)
def test_training_with_camera_turns_on_a_symmetric_buffer(tmp_path, more, model_more):
    """Camera turns (and lateral stretches, recolouring, reversed pairs) with symmetric targets through
    train_alignment (tiny synthetic buffer whose demonstrations carry the attributes the
    simulator's collection writes)."""
    from rarbot.align.config import AlignConfig
    from rarbot.align.train import train_alignment

    symmetric_buffer(tmp_path / "buf", [0, 1, 1])
    cfg = AlignConfig.from_dict(
        {
            "name": "t",
            "image_size": 32,
            "augment": {
                "enabled": True,
                "camera_turn": 1.0,
                "background_swap": 0.5,
                "max_shift_px": 0,
                **more,
            },
            "data": {"goal_swap_fraction": 0.3, "goal_swap_radius_m": 0.2},
            "model": {
                "backbone": "compact-cnn",
                "compact_channels": [8],
                "hidden": [16],
                "input_size": 16,
                **model_more,
            },
            "train": {"epochs": 2, "batch_size": 8},
        }
    )
    res = train_alignment(tmp_path / "buf", cfg, tmp_path / "t", progress=False)
    assert len(res.metrics["history"]) == 2
    assert np.isfinite(res.metrics["history"][-1]["train_loss"])
    if model_more.get("reverse_average"):  # the export runs every pair both ways
        from rarbot.align.export import load_exported

        module, _ = load_exported(res.out_dir)
        assert bool(module.reverse_average)
        if model_more.get("camera_frame"):  # the buffer's camera offset, stored in the module
            assert np.allclose(module.camera_xy.numpy(), [0.0, -0.07])
