"""The simulator from Python: World / Renderer / SimRobot bindings, numpy images, determinism,
SimRobot as a rarbot._core.Robot, the scripted episode CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest

core = pytest.importorskip("rarbot._core")
if not hasattr(core, "World"):
    pytest.skip("rarbot._core built without the simulator", allow_module_level=True)

from rarbot.sim import SimSetup, make_robot, make_world  # noqa: E402


def box_spec(name: str = "py_box") -> core.ObjectSpec:
    spec = core.ObjectSpec()
    spec.name = name
    spec.object_class = "box"
    spec.task = "grasp"
    spec.split = "train"
    spec.mjcf_body = '<geom name="object_geom" type="box" size="0.025 0.025 0.04" pos="0 0 0.04" mass="0.15" rgba="0.8 0.2 0.2 1"/>'
    spec.bottleneck_in_object = core.Pose4(0.0, 0.0, 0.20, 0.0)
    return spec


def test_world_observation_is_numpy_rgbd():
    robot = make_robot(box_spec(), seed=1)
    rgb, depth = robot.observe_arrays()
    assert rgb.shape == (128, 128, 3) and rgb.dtype == np.uint8
    assert depth.shape == (128, 128) and depth.dtype == np.float32
    assert rgb.std() > 1.0
    # The empty table around the box is 0.70 m below the camera.
    assert abs(float(np.median(depth)) - 0.70) < 5e-3
    image = robot.observe()  # the Robot interface's RgbdImage
    np.testing.assert_array_equal(image.rgb, rgb)


def test_same_seed_same_first_observation():
    a = make_robot(box_spec(), seed=5).observe_arrays()
    b = make_robot(box_spec(), seed=5).observe_arrays()
    c = make_robot(box_spec(), seed=6).observe_arrays()
    assert a[0].tobytes() == b[0].tobytes() and a[1].tobytes() == b[1].tobytes()
    assert a[0].tobytes() != c[0].tobytes()


def test_sim_robot_is_a_robot_and_moves():
    robot = make_robot(box_spec(), seed=2)
    assert isinstance(robot, core.Robot)
    th = robot.world.table_height
    target = core.Pose4(0.05, -0.05, th + 0.35, 0.4)
    result = robot.move_to(target)
    assert result.ok, result.reason
    pose = robot.ee_pose()
    assert abs(pose.x - 0.05) < 4e-3 and abs(pose.z - (th + 0.35)) < 4e-3
    assert abs(core.wrap_angle(pose.theta - 0.4)) < 0.02
    bad = robot.move_to(core.Pose4(3.0, 0.0, 0.3, 0.0))
    assert not bad.ok and "outside the workspace" in bad.reason
    twist = core.Twist(np.array([0.02, 0.0, 0.0]), np.array([0.0, 0.0, 0.2]))
    assert robot.apply_twist(twist, 0.1).ok
    # C++ drives it through the Robot base with the GIL released, from another thread.
    summary = core._drive_robot_for_test(robot, 2)
    assert summary["observations"] == 2


def test_object_pose_and_state_queries():
    world = make_world(box_spec(), seed=3)
    p = world.placement
    o = world.object_pose()
    assert abs(o.x - p.x) < 2e-3 and abs(o.y - p.y) < 2e-3
    assert world.in_contact("object", "table")
    T = world.body_pose("object")
    assert T.shape == (4, 4)
    lo, hi = world.workspace()
    assert lo[2] == pytest.approx(world.table_height)
    with pytest.raises(IndexError, match="no_such"):
        world.body_pose("no_such")


def test_bad_mjcf_and_bad_backend_are_clear():
    spec = box_spec("broken")
    spec.mjcf_body = '<geom type="box" size="oops"/>'
    with pytest.raises(RuntimeError, match="broken.*does not compile"):
        core.World(spec)
    with pytest.raises(ValueError, match="egl"):
        SimSetup(backend="glx")
    world = core.World(None)
    with pytest.raises(ValueError, match="'egl' or 'osmesa'"):
        core.Renderer(world, "glx")


_DUMP_FRAME = """
import sys, numpy as np
from rarbot import _core
spec = _core.ObjectSpec(); spec.name = "py_box"
spec.mjcf_body = '<geom type="box" size="0.025 0.025 0.04" pos="0 0 0.04" mass="0.15" rgba="0.8 0.2 0.2 1"/>'
world = _core.World(spec); world.reset(4)
try:
    rgb, depth = _core.Renderer(world).render_wrist(world)
except RuntimeError as exc:
    print(exc, file=sys.stderr); sys.exit(3)
np.savez(sys.argv[1], rgb=rgb, depth=depth)
"""


def _frame_in_child(backend: str, path):
    import os
    import subprocess
    import sys

    env = dict(os.environ, RARBOT_GL=backend)
    proc = subprocess.run(
        [sys.executable, "-c", _DUMP_FRAME, str(path)],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
    )
    if proc.returncode != 0:
        return None, proc.stderr
    data = np.load(str(path) + ".npz" if not str(path).endswith(".npz") else path)
    return (data["rgb"], data["depth"]), ""


def test_osmesa_and_egl_agree(tmp_path):
    # One OpenGL back-end per process (MuJoCo's GL function table is global): render in children.
    egl, err = _frame_in_child("egl", tmp_path / "egl.npz")
    assert egl is not None, err
    osmesa, err = _frame_in_child("osmesa", tmp_path / "osmesa.npz")
    if osmesa is None:
        if "cannot load the library" in err:
            pytest.skip(f"libOSMesa is not installed: {err.strip()}")
        pytest.fail(err)
    assert (np.abs(egl[0].astype(int) - osmesa[0].astype(int)) > 2).mean() < 0.01
    assert np.abs(egl[1] - osmesa[1]).max() < 1e-3


def test_second_backend_in_one_process_is_a_clear_error():
    world = core.World(box_spec())
    core.Renderer(world, "egl")
    with pytest.raises(RuntimeError, match="one back-end per process"):
        core.Renderer(world, "osmesa")


def test_third_person_render_and_video(tmp_path):
    robot = make_robot(box_spec(), seed=0)
    rgb, depth = robot.renderer.render_third_person(robot.world)
    assert rgb.shape == (240, 320, 3)
    video = core.VideoRecorder(str(tmp_path / "frames"), 30.0)
    robot.record(video, 10.0)
    robot.wait(0.5)
    robot.record(None)
    video.close()
    assert video.frames == 5
    assert len(list((tmp_path / "frames").glob("frame_*.png"))) == 5


def test_scripted_episode_cli_writes_an_mp4(tmp_path, capsys):
    from rarbot.sim.episode import run_scripted_episode

    out = tmp_path / "episode.mp4"
    summary = run_scripted_episode(box_spec(), seed=1, video=out, fps=10.0, hold_s=0.2)
    assert summary.reached_bottleneck, summary.failure
    assert summary.bottleneck_error_m < 5e-3
    assert out.stat().st_size > 1000 and summary.frames > 5
    assert math.isfinite(summary.sim_time_s)
