"""Lateral-scale and recolour augmentation: images magnified about their centres are the views
the simulator renders of a world stretched horizontally, from the poses frames.stretch_laterally
gives; recolouring paints the object alike in live and goal and leaves the background."""

import json

import numpy as np
import pytest
import torch

from rarbot.align.augment import random_scales, recolour_objects, zoom_images
from rarbot.align.frames import camera_positions, stretch_laterally


def test_stretch_multiplies_the_camera_position_and_keeps_height_and_yaw():
    rng = np.random.default_rng(0)
    p = np.column_stack([rng.normal(0, 0.1, (20, 3)), rng.uniform(-3, 3, 20)])
    cam = np.array([0.01, -0.07])
    k = rng.uniform(0.7, 1.4, 20)
    q = stretch_laterally(p, k, cam)
    assert np.allclose(camera_positions(q, cam), k[:, None] * camera_positions(p, cam))
    assert np.array_equal(q[:, 2:], p[:, 2:])
    assert np.allclose(stretch_laterally(p, np.ones(20), cam), p)


def test_zoom_by_one_is_the_identity_and_shrinking_fills_table():
    rgb = torch.randint(0, 256, (2, 16, 16, 3), dtype=torch.uint8)
    depth = torch.rand(2, 16, 16) * 0.1 + 0.2
    r, d = zoom_images(rgb, depth, torch.ones(2), torch.full((2,), 0.4))
    assert torch.equal(r, rgb) and torch.allclose(d, depth)
    _, d = zoom_images(rgb, depth, torch.full((2,), 0.5), torch.full((2,), 0.4))
    assert torch.all(d[:, 0, 0] == 0.4) and torch.all(d[:, 8, 8] < 0.31)
    assert torch.all(random_scales(50, 0.0, 1.3, torch.Generator()) == 1)
    k = random_scales(400, 1.0, 1.3, torch.Generator().manual_seed(0))
    assert float(k.min()) >= 1 / 1.3 - 1e-6 and float(k.max()) <= 1.3 + 1e-6
    assert float(k.log().mean()) == pytest.approx(0.0, abs=0.03)  # as often wider as narrower


# An asymmetric block object (a base and a tower off its centre), given in an MJCF fragment so
# that the test can build it stretched: x and y of sizes and positions times k, heights kept.
def _block_object(tmp_path, k):
    geoms = [((0.0, 0.0, 0.02), (0.04, 0.025, 0.02)), ((0.022, 0.01, 0.05), (0.012, 0.01, 0.01))]
    body = "".join(
        f'<geom name="g{i}" type="box" pos="{k * x} {k * y} {z}" size="{k * a} {k * b} {c}" '
        f'rgba="0.8 {0.2 + 0.5 * i} 0.3 1"/>\n'
        for i, ((x, y, z), (a, b, c)) in enumerate(geoms)
    )
    (tmp_path / f"block_{k}.xml").write_text(body)
    spec = {
        "name": "block",
        "class": "box",
        "task": "grasp",
        "mjcf": f"block_{k}.xml",
        "free": False,
        "bottleneck": [0.0, 0.0, 0.2, 0.0],
        # a grasp across the block's narrow side (user specs are refused when their grasp
        # would not fit the gripper; docs/objects.md)
        "params": {"grasp_x": 0.0, "grasp_y": 0.0, "grasp_z": 0.02, "grasp_yaw": 1.5707963},
    }
    path = tmp_path / f"block_{k}.json"
    path.write_text(json.dumps(spec))
    return path


@pytest.fixture(scope="module")
def block_views(tmp_path_factory):
    from rarbot import _core
    from rarbot.geometry import Pose4, end_effector_to_se3

    tmp = tmp_path_factory.mktemp("blocks")
    cfg = _core.WorldConfig()
    cfg.settle_time = 0.02
    camera_xy = np.asarray(_core.wrist_camera_position(Pose4(0, 0, 0, 0), cfg))[:2]
    worlds = {}

    def view(k, pose):
        if k not in worlds:
            world = _core.World(_core.load_user_object(str(_block_object(tmp, k))), cfg)
            world.reset(3)
            place = world.placement
            place.x, place.y, place.theta = 0.02, -0.03, 0.6
            world.reset_to(place)
            worlds[k] = (world, _core.Renderer(world))
        world, renderer = worlds[k]
        world.teleport_gripper(np.asarray(end_effector_to_se3(Pose4(*pose))))
        rgb, depth = renderer.render_wrist(world)
        return torch.from_numpy(np.array(rgb))[None], torch.from_numpy(np.array(depth))[None]

    origin = np.array([0.02, -0.03, 0.0, 0.0])  # the stretch is about the object's vertical axis
    p = np.array([-0.03, 0.03, 0.22, 0.9])  # the camera near the object, yawed

    def stretched(k):
        return stretch_laterally((p - origin)[None], np.array([k]), camera_xy)[0] + origin

    return view, p, stretched


@pytest.mark.parametrize("k", [1.25, 0.85])
def test_zoomed_image_is_the_rendered_view_of_the_stretched_world(block_views, k):
    view, p, stretched = block_views
    rgb, depth = view(1.0, p)
    _, depth_k = view(k, stretched(k))
    h = depth.shape[1]
    yy, xx = np.mgrid[:h, :h] - (h - 1) / 2
    disc = torch.from_numpy(np.hypot(yy, xx) < 0.4 * h)  # inside the view after shrinking by 0.85
    table = torch.tensor([float(depth.max())])

    def depth_error(zoom):
        _, d = zoom_images(rgb, depth, torch.tensor([zoom]), table)
        return float((d[0] - depth_k[0]).abs()[disc].mean())

    right, unzoomed, inverse = depth_error(k), depth_error(1.0), depth_error(1 / k)
    print(
        f"k {k}: depth error {right * 1000:.2f} mm zoomed by k, {unzoomed * 1000:.1f} mm "
        f"not zoomed, {inverse * 1000:.1f} mm zoomed by 1/k"
    )
    assert right < 0.002, right  # metres, mean over the disc (edges resample)
    assert unzoomed > 3 * right and inverse > 3 * right


def test_recolour_paints_object_pixels_alike_in_both_images():
    gen = torch.Generator().manual_seed(0)
    rgb = torch.randint(0, 256, (4, 8, 8, 3), dtype=torch.uint8)
    mask = torch.zeros(4, 8, 8, dtype=torch.bool)
    mask[:, 2:6, 2:6] = True
    live, goal = recolour_objects(rgb, mask, rgb.clone(), mask, 1.0, gen)
    assert torch.equal(live, goal)  # the same colour map in both images of a pair
    assert torch.equal(live[~mask], rgb[~mask])  # the background is left as it was
    assert not torch.equal(live[mask], rgb[mask])
    same, _ = recolour_objects(rgb, mask, rgb, mask, 0.0, gen)
    assert torch.equal(same, rgb)


def test_bad_scale_config_is_named():
    from rarbot.align.config import AlignConfig

    with pytest.raises(ValueError, match="augment.lateral_scale"):
        AlignConfig.from_dict({"augment": {"lateral_scale": 1.5}})
    with pytest.raises(ValueError, match="augment.max_lateral_scale"):
        AlignConfig.from_dict({"augment": {"max_lateral_scale": 0.5}})
    with pytest.raises(ValueError, match="augment.recolour"):
        AlignConfig.from_dict({"augment": {"recolour": -0.1}})
