"""Camera-frame targets (model.camera_frame): the heads learn the wrist camera's displacement,
the module returns the end-effector's."""

import numpy as np
import pytest
import torch

from rarbot.align.config import AlignConfig
from rarbot.align.dataset import AlignDataError, common_camera_xy
from rarbot.align.export import example_inputs, script_network
from rarbot.align.frames import (
    camera_positions,
    end_effector_to_camera,
    relative_labels,
    turn_about_camera,
)
from rarbot.align.model import build_network, camera_to_end_effector

CAMERA = np.array([0.01, -0.07])


def test_camera_displacement_is_the_move_of_the_camera():
    g = np.random.default_rng(0)
    p = np.column_stack([g.normal(0, 0.1, (30, 3)), g.uniform(-np.pi, np.pi, 30)])
    q = np.column_stack([g.normal(0, 0.1, (30, 3)), g.uniform(-np.pi, np.pi, 30)])
    d_ee = relative_labels(p, q)
    d_cam = end_effector_to_camera(d_ee, CAMERA)
    # the camera poses (camera position, same yaw and height) related by d_cam
    cam_p = np.column_stack([camera_positions(p, CAMERA), p[:, 2:]])
    cam_q = np.column_stack([camera_positions(q, CAMERA), q[:, 2:]])
    assert np.allclose(d_cam, relative_labels(cam_p, cam_q), atol=1e-12)
    # a turn about the camera's axis moves the camera nowhere
    turned = turn_about_camera(p, np.full(30, 0.7), CAMERA)
    assert np.allclose(
        end_effector_to_camera(relative_labels(p, turned), CAMERA)[:, :3], 0, atol=1e-12
    )
    back = camera_to_end_effector(torch.from_numpy(d_cam), torch.from_numpy(CAMERA)).numpy()
    assert np.allclose(back, d_ee, atol=1e-12)


def test_module_returns_end_effector_displacement_in_torchscript():
    cfg = AlignConfig.from_dict(
        {
            "image_size": 32,
            "model": {
                "backbone": "compact-cnn",
                "hidden": [16],
                "compact_channels": [8, 8],
                "camera_frame": True,
                "reverse_average": True,
            },
        }
    )
    net, _ = build_network(cfg)
    net.label_std.copy_(torch.tensor([0.1, 0.1, 0.1, 1.0]))
    net.camera_xy.copy_(torch.tensor(CAMERA, dtype=torch.float32))
    net.eval()
    ts = script_network(net)
    x = example_inputs(32, batch=3)
    with torch.no_grad():
        raw = net.decode_outputs(net.forward_normalised(*x))
        a, b = net(*x), ts(*x)
        net.reverse_average = False
        plain = net(*x)
    assert float((a - b).abs().max()) <= 1e-5
    expected = camera_to_end_effector(raw, net.camera_xy)
    assert float((plain - expected).abs().max()) <= 1e-6
    assert float((plain - raw)[:, :2].abs().max()) > 1e-4  # the offset mattered


def test_camera_offset_must_be_recorded_and_shared():
    class Demo:
        def __init__(self, name, xy):
            self.name, self.camera_xy = name, None if xy is None else np.asarray(xy, float)

    assert np.allclose(common_camera_xy([Demo("a", CAMERA), Demo("b", CAMERA)]), CAMERA)
    with pytest.raises(AlignDataError, match=r"'b'.*wrist_camera_in_yaw_frame.*\[x, y, z\]"):
        common_camera_xy([Demo("a", CAMERA), Demo("b", None)])
    with pytest.raises(AlignDataError, match=r"'b'.*expected the same offset as 'a'"):
        common_camera_xy([Demo("a", CAMERA), Demo("b", [0.0, -0.05])])
