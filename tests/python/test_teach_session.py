"""`rarbot teach` on the simulated arm in this process: the scripted hand plays the person
through teach mode, the readings become the demonstration, and the demonstration replays the
task from its bottleneck (the simulator's verdict). Then what must never happen: a memory
changed by an interrupted or refused teaching, a tilted bottleneck, a driver without teach
mode taken for one."""

from __future__ import annotations

import json
import math
import threading

import numpy as np
import pytest

from rarbot import _core
from rarbot.robots.sim_driver import make_sim_driver
from rarbot.robots.sim_hand import play_hand
from rarbot.teach import ScriptedPerson, TeachConfig, TeachError, replay_demo, teach
from rarbot.teach.session import TeachAborted

OBJECT, SCENE = "can_train_0", 3


def scripted(robot):
    return ScriptedPerson(lambda phase: play_hand(robot, phase), log=lambda _: None)


def memory_files(path):
    return sorted(
        (p.relative_to(path).as_posix(), p.read_bytes()) for p in path.rglob("*") if p.is_file()
    )


def test_taught_demonstration_replays_the_task(tmp_path):
    robot = make_sim_driver(OBJECT, seed=SCENE)
    assert robot.info().has("teach_mode")
    memory = tmp_path / "memory"
    plot = tmp_path / "taught.png"
    config = TeachConfig(name="can", task="grasp", rotational_symmetry=0)  # a can: continuous
    name, taught = teach(robot, memory, config, scripted(robot), plot)
    assert taught.ok, taught.problems
    assert taught.fidelity.max_position_m < 0.001
    assert math.degrees(taught.fidelity.max_rotation_rad) < 0.5
    assert len(taught.recording) > 40  # read at 20 Hz over the whole demonstration
    assert plot.stat().st_size > 10_000
    buffer = _core.MemoryBuffer.open(memory, verify_checksums=True)
    [entry] = buffer.entries
    assert (entry["name"], entry["object_id"], entry["task"]) == (name, "can", "grasp")
    assert entry["num_observations"] == 1  # the bottleneck; collection replaces it
    demo = buffer.load(name)
    assert demo.traj_twist.shape == (len(taught.trajectory), 6)
    assert demo.dt == pytest.approx(0.05)
    assert demo.traj_gripper.max() == 1.0  # the grasp closed the gripper
    assert "camera_model" in demo.attributes and demo.attributes["taught"]["driver"] == "sim"
    # The bottleneck is where the hand put the arm: the simulator's b^W for this placement.
    robot.reset_episode(SCENE)
    from rarbot.sim.world import bottleneck_world_pose

    true_b = bottleneck_world_pose(robot.world)
    assert np.allclose(demo.bottleneck_pose[:3], [true_b.x, true_b.y, true_b.z], atol=0.004)
    # Its symmetry axis defaults to the point under the camera at the bottleneck: the can's.
    assert demo.attributes["rotational_symmetry"] == 0
    obj = robot.world.object_pose()
    assert np.hypot(*(np.asarray(demo.attributes["placement"][:2]) - [obj.x, obj.y])) < 0.02
    record = replay_demo(robot, memory, "can", reset_seed=SCENE)
    assert record["outcome"] == "success", record
    assert record["task_success"], record["task_detail"]
    assert record["replay_steps"] == len(taught.trajectory)
    json.dumps(record)


class _InterruptingPerson(ScriptedPerson):
    def start_demonstration(self, done: threading.Event) -> None:
        raise KeyboardInterrupt


def test_interrupted_or_quit_teaching_leaves_the_memory_as_it_was(tmp_path):
    robot = make_sim_driver(OBJECT, seed=SCENE)
    memory = tmp_path / "memory"
    teach(robot, memory, TeachConfig(name="first", task="grasp"), scripted(robot))
    before = memory_files(memory)
    robot.reset_episode(SCENE)
    with pytest.raises(KeyboardInterrupt):
        teach(
            robot,
            memory,
            TeachConfig(name="second", task="grasp"),
            _InterruptingPerson(lambda phase: play_hand(robot, phase, realtime_factor=0)),
        )
    assert memory_files(memory) == before
    assert robot.move_to(robot.ee_pose()).ok, "teach mode must be off after an interruption"

    class Quitter(ScriptedPerson):
        def review(self, taught):
            return "quit"

    robot.reset_episode(SCENE)
    with pytest.raises(TeachAborted):
        teach(
            robot,
            memory,
            TeachConfig(name="third", task="grasp"),
            Quitter(lambda phase: play_hand(robot, phase), log=lambda _: None),
        )
    assert memory_files(memory) == before
    with pytest.raises(TeachError, match="taught already"):
        teach(robot, memory, TeachConfig(name="first", task="grasp"), scripted(robot))


class _PythonArm(_core.Robot):
    """A driver written in Python (as a user would), without teach mode."""

    def __init__(self, tilt_deg: float = 0.0) -> None:
        super().__init__()
        self.pose = np.asarray(_core.end_effector_to_se3(_core.Pose4(0, 0, 0.3, 0))) @ np.asarray(
            _core.exp_se3([0, 0, 0, math.radians(tilt_deg), 0, 0])
        )
        self.t = 0.0

    def info(self):
        i = _core.RobotInfo()
        i.driver = "python-arm"
        return i

    def observe(self):
        return _core.RgbdImage(np.zeros((8, 8, 3), np.uint8), np.ones((8, 8), np.float32))

    def ee_pose(self):
        return _core.end_effector_from_se3(self.pose)

    def move_to(self, target):
        return _core.MoveResult(True, "")

    def apply_twist(self, twist, dt):
        return _core.MoveResult(True, "")

    def set_gripper(self, command):
        pass

    def stop(self):
        pass


class _TeachableArm(_PythonArm):
    """The same with teach mode (a Python driver offers it by defining these two)."""

    def set_teach_mode(self, on):
        pass

    def read_teach(self):
        self.t += 0.05
        return _core.TeachSample(self.pose, 0.0, self.t, False)


def test_drivers_without_teach_mode_and_tilted_bottlenecks_are_refused(tmp_path):
    with pytest.raises(TeachError, match="no teach mode.*teach_mode"):
        teach(_PythonArm(), tmp_path / "m", TeachConfig(name="x", task="grasp"), scripted(None))
    assert not (tmp_path / "m").exists()
    arm = _TeachableArm(tilt_deg=12.0)
    assert arm.has_teach_control()
    with pytest.raises(TeachError, match=r"tilted 12\.0 deg"):
        teach(
            arm,
            tmp_path / "m",
            TeachConfig(name="x", task="grasp"),
            ScriptedPerson(lambda phase: None, log=lambda _: None),
        )
    with pytest.raises(ValueError, match="split"):
        TeachConfig(name="x", task="grasp", split="test").validate()
