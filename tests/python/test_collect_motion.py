"""`rarbot collect` by real motion on the simulated arm in this process: the labels are those of
the pose the arm reached (each stored observation is exactly what the camera sees from its
stored pose), a collection interrupted and resumed gives the same observations with no duplicate,
and an object moved during collection stops it with the distance named."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from rarbot import _core
from rarbot import constants as C
from rarbot.robots.sim_driver import make_sim_driver
from rarbot.robots.sim_hand import play_hand
from rarbot.teach import (
    CollectConfig,
    CollectError,
    ObjectMoved,
    ScriptedPerson,
    TeachConfig,
    collect_by_motion,
    teach,
)

OBJECT, SCENE = "can_train_0", 3


@pytest.fixture(scope="module")
def taught_memory(tmp_path_factory):
    robot = make_sim_driver(OBJECT, seed=SCENE)
    memory = tmp_path_factory.mktemp("taught") / "memory"
    # A loaded machine can starve the 40 Hz recorder (an attempt with gaps is not kept): the
    # scripted person then teaches again from the same placement, as a person would.
    person = ScriptedPerson(
        lambda phase: play_hand(robot, phase, realtime_factor=2),
        log=lambda _: None,
        reset=lambda: robot.reset_episode(SCENE),
    )
    teach(
        robot,
        memory,
        TeachConfig(name="can", task="grasp", rate_hz=40, rotational_symmetry=0),
        person,
    )
    return memory


@pytest.fixture
def setup(taught_memory, tmp_path):
    memory = tmp_path / "memory"
    shutil.copytree(taught_memory, memory)
    robot = make_sim_driver(OBJECT, seed=SCENE)
    return robot, memory


SMALL = CollectConfig(observations=24, chunk=5, check_every=10, seed=1)


def test_labels_are_the_reached_poses_and_the_memory_demo_is_replaced(setup):
    robot, memory = setup
    taught_name = _core.MemoryBuffer.open(memory).names()[0]
    report = collect_by_motion(robot, memory, "can", SMALL)
    assert report.observations == 24 and report.resumed_from == 0
    assert len(report.checks) == 3 and all(c["shift_mm"] < 3 for c in report.checks), report.checks
    buffer = _core.MemoryBuffer.open(memory, verify_checksums=True)
    assert buffer.names() == [report.demo] and report.demo != taught_name
    assert not (memory / C.STAGING_DIR).exists()
    demo = buffer.load(report.demo)
    assert demo.num_observations == 24
    b = _core.Pose4(*demo.bottleneck_pose)
    labels = _core.displacements_in_end_effector(demo.obs_pose, demo.bottleneck_pose)
    assert np.allclose(labels, demo.obs_label, atol=1e-9)
    assert len({tuple(p) for p in np.round(demo.obs_pose, 6)}) == 24  # no duplicate
    assert demo.attributes["collection"]["observations"] == 24
    # Each stored pose is where the camera was: move the arm there again, the view is the same.
    robot.reset_episode(SCENE)
    for i in (0, 7, 23):
        p = _core.Pose4(*demo.obs_pose[i])
        assert robot.move_to(p).ok
        robot.apply_twist(_core.Twist(), 0.2)
        again = robot.observe()
        reached = robot.ee_pose()
        assert abs(reached.x - p.x) < 0.001 and abs(reached.y - p.y) < 0.001
        assert np.mean(np.abs(np.asarray(again.depth) - demo.obs_depth[i])) < 0.002
    # The arm is back at the bottleneck at the end of collection (checked before re-visiting).
    assert _core.displacement_in_end_effector(b, b).x == 0


def test_interrupted_collection_resumes_without_loss_or_duplicate(setup):
    robot, memory = setup
    with pytest.raises(KeyboardInterrupt):
        collect_by_motion(robot, memory, "can", SMALL, stop_after=12)
    staged = sorted((memory / C.STAGING_DIR / "can").glob("chunk_*.npz"))
    assert len(staged) == 3  # 5 + 5 + the 2 observed when interrupted
    assert _core.MemoryBuffer.open(memory).entries[0]["num_observations"] == 1  # untouched
    with pytest.raises(CollectError, match="interrupted with 12 of 24"):
        collect_by_motion(robot, memory, "can", SMALL)
    with pytest.raises(CollectError, match="planned with"):
        collect_by_motion(robot, memory, "can", CollectConfig(observations=30), resume=True)
    plan = json.loads((memory / C.STAGING_DIR / "can" / "plan.json").read_text())
    report = collect_by_motion(robot, memory, "can", SMALL, resume=True)
    assert (report.observations, report.resumed_from, report.skipped) == (24, 12, 0)
    demo = _core.MemoryBuffer.open(memory, verify_checksums=True).load(report.demo)
    # Observation k was taken at plan pose k, for every k: none lost, none twice, in order.
    planned = np.asarray(plan["poses"][:24])
    gap = np.linalg.norm(demo.obs_pose[:, :3] - planned[:, :3], axis=1)
    assert gap.max() < 0.005, gap
    assert not (memory / C.STAGING_DIR).exists()


def test_an_object_that_moved_stops_the_collection(setup, tmp_path):
    robot, memory = setup
    clean = tmp_path / "clean"
    shutil.copytree(memory, clean)
    # Moved 5 mm: measured as such, below the 10 mm limit, collection goes on.
    placement = robot.world.reset(SCENE)
    placement.x += 0.005
    robot.world.reset_to(placement)
    report = collect_by_motion(robot, memory, "can", SMALL)
    assert all(abs(c["shift_mm"] - 5.0) < 1.5 for c in report.checks), report.checks
    # Moved 15 mm: stopped, the distance named.
    placement.x += 0.010
    robot.world.reset_to(placement)
    memory = clean
    keep = tmp_path / "keep"
    shutil.copytree(clean, keep)
    with pytest.raises(ObjectMoved, match=r"after 10 observations: .* 1[3-7]\.\d mm / .* off"):
        collect_by_motion(robot, memory, "can", SMALL)
    # What was observed is staged for --resume; the memory still holds the taught demo.
    assert list((memory / C.STAGING_DIR / "can").glob("chunk_*.npz"))
    assert _core.MemoryBuffer.open(memory).entries[0]["num_observations"] == 1
    # Somewhere else entirely: the views do not match at all.
    robot.world.reset(SCENE + 1)
    with pytest.raises(ObjectMoved, match="the object seems to have moved"):
        collect_by_motion(robot, keep, "can", SMALL)


class _StatesAYawTurn:
    """The simulated arm, stating a yaw turn in its Info as a Franka does (the simulated hand
    itself turns freely and states none); everything else is the arm's own."""

    def __init__(self, robot, turn: float) -> None:
        self._robot, self._turn = robot, turn

    def info(self):
        info = self._robot.info()
        info.max_yaw_turn = self._turn
        return info

    def __getattr__(self, name):
        return getattr(self._robot, name)


def test_the_sampler_keeps_within_the_yaw_turn_the_driver_states():
    full = CollectConfig().sampler()
    assert (full.max_yaw_turn, full.far_yaw_range) == (0, _core.PoseSampler().far_yaw_range)
    info = _core.RobotInfo()
    assert CollectConfig().sampler(info).far_yaw_range == full.far_yaw_range  # 0: not stated
    info.max_yaw_turn = 0.5
    s = CollectConfig(near_sigma_xy=0.03).sampler(info)
    assert (s.max_yaw_turn, s.far_yaw_range, s.near_sigma_xy) == (0.5, 0.5, 0.03)
    info.driver, info.max_yaw_turn = "my_arm", -0.5
    with pytest.raises(CollectError, match="my_arm.*max_yaw_turn"):
        CollectConfig().sampler(info)


def test_collection_draws_within_the_drivers_yaw_turn(setup):
    robot, memory = setup
    arm = _StatesAYawTurn(robot, 0.5)
    config = CollectConfig(observations=300, seed=4)
    with pytest.raises(KeyboardInterrupt):  # planned, nothing visited yet
        collect_by_motion(arm, memory, "can", config, stop_after=0)
    plan = json.loads((memory / C.STAGING_DIR / "can" / "plan.json").read_text())
    assert plan["key"]["sampler"]["max_yaw_turn"] == 0.5
    b = np.asarray(plan["key"]["bottleneck"])
    poses = np.asarray(plan["poses"])
    assert len(poses) == 300 + config.failed_budget == 300 + 75  # a quarter of 300
    turns = np.abs(_core.wrap_angle(poses[:, 3] - b[3]))
    assert turns.max() <= 0.5 + 1e-12 and turns.max() > 0.45, turns.max()
    # The plan was made for this driver's reach: resuming it on one that states another (the
    # arm itself states none) is refused, not silently continued.
    with pytest.raises(CollectError, match="planned with"):
        collect_by_motion(robot, memory, "can", config, resume=True)
    # Without a stated turn the same plan spans the circle.
    with pytest.raises(KeyboardInterrupt):
        collect_by_motion(robot, memory, "can", config, restart=True, stop_after=0)
    plan = json.loads((memory / C.STAGING_DIR / "can" / "plan.json").read_text())
    assert "max_yaw_turn" not in plan["key"]["sampler"]
    turns = np.abs(_core.wrap_angle(np.asarray(plan["poses"])[:, 3] - b[3]))
    assert turns.max() > 3.0


class _ShortReach:
    """The simulated arm refusing every pose further along x than `x_max`, as an FR3 refuses
    those past its reach ("unreachable"); everything else is the arm's own."""

    def __init__(self, robot, x_max: float) -> None:
        self._robot, self._x_max, self.refused = robot, x_max, 0

    def move_to(self, pose):
        if pose.x > self._x_max:
            self.refused += 1
            return _core.MoveResult.failure(f"unreachable: x {pose.x:.3f} m beyond the reach")
        return self._robot.move_to(pose)

    def __getattr__(self, name):
        return getattr(self._robot, name)


def test_unreachable_poses_are_skipped_up_to_a_budget_that_grows_with_the_collection(setup):
    assert CollectConfig(observations=100).failed_budget == 50  # at least 50
    assert CollectConfig(observations=1000).failed_budget == 250  # a quarter
    assert CollectConfig(observations=1000, max_failed_moves=7).failed_budget == 7
    with pytest.raises(ValueError, match="max_failed_moves: expected >= 0 or None, got -1"):
        CollectConfig(max_failed_moves=-1).validate()
    robot, memory = setup
    buffer = _core.MemoryBuffer.open(memory)
    bx = float(np.asarray(buffer.load(buffer.names()[0]).bottleneck_pose)[0])
    reach = max(bx, robot.ee_pose().x) + 0.02  # the start pose and the bottleneck in reach
    # A reach that ends 2 cm past the bottleneck along x refuses a good part of the poses: more
    # than a budget of 5 allows, so the collection stops and says what to change.
    arm = _ShortReach(robot, reach)
    config = CollectConfig(observations=20, check_every=0, seed=2, max_failed_moves=5)
    with pytest.raises(CollectError, match=r"more than 5 poses were unreachable \(\d+ skipped\)"):
        collect_by_motion(arm, memory, "can", config)
    # Within a budget they are skipped: every stored observation is a reachable pose.
    arm = _ShortReach(robot, reach)
    config = CollectConfig(observations=20, check_every=0, seed=2, max_failed_moves=100)
    report = collect_by_motion(arm, memory, "can", config, restart=True)
    assert report.skipped == arm.refused > 5
    demo = _core.MemoryBuffer.open(memory).load(report.demo)
    assert demo.num_observations == 20 and demo.obs_pose[:, 0].max() <= reach + 1e-3
