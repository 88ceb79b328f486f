"""The gRPC robot server (rarbot.robots.serve) against the simulated arm, through a Python client
made from the generated stubs, on loopback only: replies match the driver's own values, bad
requests and driver errors are clear statuses, Stop interrupts a move, the dead-man stops the
arm of a client that dies or freezes (measured), and `rarbot robot serve` starts and stops."""

from __future__ import annotations

import logging
import math
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

core = pytest.importorskip("rarbot._core")
grpc = pytest.importorskip("grpc")
if not hasattr(core, "SimRobot"):
    pytest.skip("rarbot._core built without the simulator", allow_module_level=True)

from rarbot.robots import PROTOCOL_VERSION, RobotServer, serve  # noqa: E402
from rarbot.robots.proto import robot_pb2 as pb  # noqa: E402
from rarbot.robots.proto import robot_pb2_grpc as pb_grpc  # noqa: E402
from rarbot.robots.sim_driver import make_sim_driver  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
OBJECT = "box_train_0"  # a catalog object
LONG_DEADMAN_MS = 60_000  # tests that are not about the dead-man never trip it
SLOW_SPEED = 0.0005  # m/s: a 0.2 m move takes 400 s of simulated time (seconds of wall time)
RPC_TIMEOUT = 30.0


def sim(seed: int = 3, **kwargs):
    return make_sim_driver(OBJECT, seed=seed, **kwargs)


class Client:
    """A channel and stubs to a server on 127.0.0.1."""

    def __init__(self, port: int) -> None:
        self.channel = grpc.insecure_channel(f"127.0.0.1:{port}")
        grpc.channel_ready_future(self.channel).result(timeout=RPC_TIMEOUT)
        self.robot = pb_grpc.RobotStub(self.channel)
        self.sim = pb_grpc.SimControlStub(self.channel)

    def close(self) -> None:
        self.channel.close()


@pytest.fixture
def served():
    """(server, client, driver) around a SimRobot; stopped afterwards."""
    made: list[tuple[RobotServer, Client]] = []

    def start(driver, **kwargs):
        kwargs.setdefault("deadman_ms", LONG_DEADMAN_MS)
        server = serve(driver, "127.0.0.1:0", **kwargs)
        client = Client(server.port)
        made.append((server, client))
        return server, client

    yield start
    for server, client in made:
        client.close()
        server.stop(grace=0.5)


def pose_tuple(p) -> tuple[float, float, float, float]:
    return (p.x, p.y, p.z, p.theta)


def assert_version(reply) -> None:
    assert (reply.version.major, reply.version.minor) == PROTOCOL_VERSION == (1, 3)


def rpc_error(call, *args, **kwargs) -> grpc.RpcError:
    with pytest.raises(grpc.RpcError) as info:
        call(*args, timeout=RPC_TIMEOUT, **kwargs)
    return info.value


def test_info_observe_ee_pose_match_the_driver(served):
    driver = sim()
    server, client = served(driver, deadman_ms=250)
    assert server.address == f"127.0.0.1:{server.port}" and server.port > 0
    assert server.episode_control

    info = client.robot.Info(pb.Empty(), timeout=RPC_TIMEOUT)
    assert_version(info)
    mine = driver.info()
    assert info.driver == mine.driver == "sim"
    assert (info.image_height, info.image_width) == (mine.image_height, mine.image_width)
    assert info.HasField("camera") and mine.camera is not None
    assert (info.camera.fx, info.camera.cy, info.camera.offset_x_m) == (
        mine.camera.fx,
        mine.camera.cy,
        mine.camera.offset_x_m,
    )
    assert info.HasField("workspace_min") and info.HasField("workspace_max")
    assert (info.workspace_min.x, info.workspace_min.y, info.workspace_min.z) == tuple(
        mine.workspace_min
    )
    assert (info.workspace_max.x, info.workspace_max.y, info.workspace_max.z) == tuple(
        mine.workspace_max
    )
    assert info.max_linear_speed == mine.max_linear_speed
    assert info.max_yaw_turn == mine.max_yaw_turn == 0  # the simulated hand turns freely
    assert list(info.capabilities) == list(mine.capabilities)
    assert "episode_control" in info.capabilities
    assert info.deadman_ms == 250

    reply = client.robot.Observe(pb.Empty(), timeout=RPC_TIMEOUT)
    assert_version(reply)
    image = driver.observe()
    assert (reply.height, reply.width) == (image.height, image.width) == (128, 128)
    assert reply.rgb == image.rgb.tobytes()
    depth = np.frombuffer(reply.depth, dtype="<f4").reshape(reply.height, reply.width)
    np.testing.assert_array_equal(depth, image.depth)
    assert pose_tuple(reply.pose_at_capture) == pose_tuple(driver.ee_pose())
    assert reply.robot_time_s == driver.now()

    pose = client.robot.EePose(pb.Empty(), timeout=RPC_TIMEOUT)
    assert_version(pose)
    assert pose_tuple(pose.pose) == pose_tuple(driver.ee_pose())
    assert client.robot.Now(pb.Empty(), timeout=RPC_TIMEOUT).robot_time_s == driver.now()
    for call in (client.robot.Connect, client.robot.Disconnect, client.robot.Heartbeat):
        assert_version(call(pb.Empty(), timeout=RPC_TIMEOUT))


def test_move_by_and_gripper_like_the_driver_in_process(served):
    driver, twin = sim(seed=4), sim(seed=4)
    _, client = served(driver)
    d = pb.Pose4(x=0.03, y=-0.02, z=-0.05, theta=0.3)
    reply = client.robot.MoveBy(pb.MoveByRequest(displacement_ee=d), timeout=RPC_TIMEOUT)
    assert_version(reply)
    mine = twin.move_by(core.Pose4(0.03, -0.02, -0.05, 0.3))
    assert reply.result.ok and mine.ok, (reply.result.reason, mine.reason)
    assert pose_tuple(driver.ee_pose()) == pose_tuple(twin.ee_pose())  # the same physics

    client.robot.SetGripper(pb.GripperRequest(command=1.0), timeout=RPC_TIMEOUT)
    twin.set_gripper(1.0)
    assert driver.world.gripper_opening == twin.world.gripper_opening

    target = pb.Pose4(x=0.05, y=0.02, z=driver.world.table_height + 0.5, theta=-0.2)
    reply = client.robot.MoveTo(pb.MoveToRequest(target_world=target), timeout=RPC_TIMEOUT)
    mine = twin.move_to(core.Pose4(0.05, 0.02, twin.world.table_height + 0.5, -0.2))
    assert reply.result.ok == mine.ok
    assert pose_tuple(driver.ee_pose()) == pose_tuple(twin.ee_pose())
    assert reply.result.HasField("executed_pose") == (mine.executed_pose is not None)
    if mine.executed_pose is not None:
        assert pose_tuple(reply.result.executed_pose) == pose_tuple(mine.executed_pose)
    client.robot.Observe(pb.Empty(), timeout=RPC_TIMEOUT)  # the renderer after a move

    far = pb.Pose4(x=3.0, y=0.0, z=0.3, theta=0.0)  # a refusal is a result, not an error
    reply = client.robot.MoveTo(pb.MoveToRequest(target_world=far), timeout=RPC_TIMEOUT)
    assert not reply.result.ok and "outside the workspace" in reply.result.reason


def test_stream_twists_integrate_like_apply_twist(served):
    driver, twin = sim(seed=5), sim(seed=5)
    _, client = served(driver)
    rng = np.random.default_rng(0)
    twists = [rng.uniform(-0.05, 0.05, size=6) * (1, 1, 1, 0, 0, 10) for _ in range(25)]
    requests = [
        pb.TwistRequest(twist_ee=pb.Twist(vx=t[0], vy=t[1], vz=t[2], wz=t[5]), dt=0.02)
        for t in twists
    ]
    reply = client.robot.StreamTwists(iter(requests), timeout=RPC_TIMEOUT)
    assert_version(reply)
    assert reply.result.ok, reply.result.reason
    assert reply.applied == len(twists)
    for t in twists:
        r = twin.apply_twist(core.Twist(v=t[:3], w=t[3:]), 0.02)
        assert r.ok, r.reason
    assert pose_tuple(driver.ee_pose()) == pose_tuple(twin.ee_pose())

    # The first failure ends the stream: the third twist leaves the workspace.
    up = pb.TwistRequest(twist_ee=pb.Twist(vz=5.0), dt=0.2)
    small = pb.TwistRequest(twist_ee=pb.Twist(vx=0.01), dt=0.02)
    reply = client.robot.StreamTwists(iter([small, small, up, small]), timeout=RPC_TIMEOUT)
    assert not reply.result.ok and reply.result.reason
    assert reply.applied == 2

    one = client.robot.ApplyTwist(small, timeout=RPC_TIMEOUT)
    assert one.result.ok, one.result.reason


def test_bad_requests_are_invalid_argument_naming_the_field(served):
    driver = sim()
    _, client = served(driver)
    before = pose_tuple(driver.ee_pose())
    nan = float("nan")
    cases = [
        (
            client.robot.MoveTo,
            pb.MoveToRequest(target_world=pb.Pose4(x=nan, z=0.5)),
            "MoveTo: target_world.x",
        ),
        (client.robot.MoveTo, pb.MoveToRequest(), "MoveTo: target_world: missing"),
        (
            client.robot.MoveBy,
            pb.MoveByRequest(displacement_ee=pb.Pose4(theta=math.inf)),
            "MoveBy: displacement_ee.theta",
        ),
        (
            client.robot.ApplyTwist,
            pb.TwistRequest(twist_ee=pb.Twist(vx=0.01), dt=0.0),
            "ApplyTwist: dt",
        ),
        (
            client.robot.ApplyTwist,
            pb.TwistRequest(twist_ee=pb.Twist(wz=nan), dt=0.1),
            "ApplyTwist: twist_ee.wz",
        ),
        (client.robot.ApplyTwist, pb.TwistRequest(dt=0.1), "ApplyTwist: twist_ee: missing"),
        (client.robot.SetGripper, pb.GripperRequest(command=2.0), "SetGripper: command"),
        (client.robot.SetGripper, pb.GripperRequest(command=nan), "SetGripper: command"),
        (
            client.sim.TaskOutcome,
            pb.JudgeRequest(settle=True, settle_s=-1),
            "TaskOutcome: settle_s",
        ),
    ]
    for call, request, expected in cases:
        error = rpc_error(call, request)
        assert error.code() == grpc.StatusCode.INVALID_ARGUMENT, (expected, error)
        assert expected in error.details(), error.details()
    good = pb.TwistRequest(twist_ee=pb.Twist(vx=0.01), dt=0.02)
    bad = pb.TwistRequest(twist_ee=pb.Twist(vy=nan), dt=0.02)
    error = rpc_error(client.robot.StreamTwists, iter([good, bad, good]))
    assert error.code() == grpc.StatusCode.INVALID_ARGUMENT
    assert "StreamTwists: twist 1: twist_ee.vy" in error.details()
    # Nothing but the one good twist moved the arm.
    assert abs(driver.ee_pose().x - before[0]) < 0.01


class PythonDriver(core.Robot):
    """A driver written in Python (the trampoline), with a camera that can fail."""

    def __init__(self) -> None:
        super().__init__()
        self.pose = core.Pose4(0.0, 0.0, 0.5, 0.0)
        self.broken = False
        self.stops = 0

    def observe(self):
        if self.broken:
            raise RuntimeError("camera unplugged")
        rgb = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)
        return core.RgbdImage(rgb, np.full((4, 6), 0.5, dtype=np.float32))

    def ee_pose(self):
        return self.pose

    def move_to(self, target_world):
        self.pose = target_world
        return core.MoveResult.success()

    def apply_twist(self, twist_ee, dt):
        raise ValueError("velocity control not wired")

    def set_gripper(self, command):
        pass

    def stop(self):
        self.stops += 1


def test_python_driver_and_driver_errors_are_internal_naming_the_method(served):
    driver = PythonDriver()
    server, client = served(driver)
    assert not server.episode_control
    info = client.robot.Info(pb.Empty(), timeout=RPC_TIMEOUT)
    assert not info.HasField("camera") and not info.HasField("workspace_min")

    reply = client.robot.Observe(pb.Empty(), timeout=RPC_TIMEOUT)
    assert (reply.height, reply.width) == (4, 6)
    assert reply.rgb == bytes(range(72))
    target = pb.Pose4(x=0.1, y=0.2, z=0.3, theta=0.4)
    moved = client.robot.MoveTo(pb.MoveToRequest(target_world=target), timeout=RPC_TIMEOUT)
    assert moved.result.ok and not moved.result.HasField("executed_pose")
    assert pose_tuple(driver.pose) == (0.1, 0.2, 0.3, 0.4)

    driver.broken = True
    error = rpc_error(client.robot.Observe, pb.Empty())
    assert error.code() == grpc.StatusCode.INTERNAL
    assert "Observe" in error.details() and "camera unplugged" in error.details()

    stops = driver.stops
    error = rpc_error(client.robot.ApplyTwist, pb.TwistRequest(twist_ee=pb.Twist(), dt=0.1))
    assert error.code() == grpc.StatusCode.INTERNAL
    assert "ApplyTwist" in error.details() and "velocity control not wired" in error.details()
    assert driver.stops == stops + 1  # a motion that raised: the arm is stopped

    error = rpc_error(client.sim.Reset, pb.ResetRequest(seed=1))
    assert error.code() == grpc.StatusCode.UNIMPLEMENTED  # no SimControl for a real arm


def test_sim_control_resets_and_judges_like_the_driver(served):
    driver, twin = sim(seed=0), sim(seed=0)
    _, client = served(driver)
    assert_version(client.sim.Reset(pb.ResetRequest(seed=7), timeout=RPC_TIMEOUT))
    twin.reset_episode(7)
    assert pose_tuple(driver.world.object_pose()) == pose_tuple(twin.world.object_pose())
    reply = client.sim.TaskOutcome(pb.JudgeRequest(settle=True, settle_s=0.2), timeout=RPC_TIMEOUT)
    assert_version(reply)
    mine = twin.judge_episode(True, 0.2)
    assert (reply.success, reply.progress, reply.detail) == (
        mine.success,
        mine.progress,
        mine.detail,
    )
    assert (reply.object, reply.split, reply.task) == (OBJECT, "train", "grasp")
    assert not reply.success


def test_teach_mode_and_the_scripted_hand_over_the_wire(served):
    driver, twin = sim(seed=2), sim(seed=2)
    server, client = served(driver)
    info = client.robot.Info(pb.Empty(), timeout=RPC_TIMEOUT)
    assert "teach_mode" in info.capabilities
    # The hand is ignored outside teach mode, and motion is refused inside it.
    idle = client.sim.Hand(pb.HandRequest(phase="bottleneck"), timeout=RPC_TIMEOUT)
    assert not idle.result.ok and "teach mode is off" in idle.result.reason
    assert_version(client.robot.SetTeachMode(pb.TeachModeRequest(on=True), timeout=RPC_TIMEOUT))
    target = pb.Pose4(x=0.0, y=0.0, z=1.1, theta=0.0)
    moved = client.robot.MoveTo(pb.MoveToRequest(target_world=target), timeout=RPC_TIMEOUT)
    assert not moved.result.ok and "teach mode" in moved.result.reason
    reply = client.sim.Hand(
        pb.HandRequest(phase="bottleneck", realtime_factor=50), timeout=RPC_TIMEOUT
    )
    assert reply.result.ok and reply.steps > 10 and reply.seconds > 0.5
    read = client.robot.ReadTeach(pb.Empty(), timeout=RPC_TIMEOUT)
    assert_version(read)
    # The same hand in process gives the same pose: the wire carries the full SE(3) pose.
    twin.set_teach_mode(True)
    from rarbot.robots.sim_hand import play_hand

    assert play_hand(twin, "bottleneck", realtime_factor=0).result.ok
    mine = twin.read_teach()
    t = read.pose_world
    got = np.array([t.x, t.y, t.z])
    assert np.allclose(got, mine.pose[:3, 3], atol=1e-9)
    q = np.array([t.qw, t.qx, t.qy, t.qz])
    assert abs(np.linalg.norm(q) - 1) < 1e-12
    w, x, y, z = q  # the rotation the quaternion carries is the driver's
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    assert np.allclose(R, mine.pose[:3, :3], atol=1e-9)
    assert (read.robot_time_s, read.gripper) == (mine.robot_time_s, mine.gripper)
    bad = rpc_error(client.sim.Hand, pb.HandRequest(phase="wave"))
    assert bad.code() == grpc.StatusCode.INVALID_ARGUMENT and "phase" in bad.details()
    # The C++ client reads the same, and turns teach mode off again.
    robot = core.GrpcRobot(f"127.0.0.1:{server.port}")
    assert robot.has_teach_control()
    cpp = robot.read_teach()
    assert np.allclose(cpp.pose, mine.pose, atol=1e-9) and cpp.robot_time_s == mine.robot_time_s
    robot.set_teach_mode(False)
    assert robot.move_to(robot.ee_pose()).ok


def test_teach_calls_on_a_driver_without_teach_mode_are_failed_precondition(served):
    _, client = served(PythonDriver())
    error = rpc_error(client.robot.SetTeachMode, pb.TeachModeRequest(on=True))
    assert error.code() == grpc.StatusCode.FAILED_PRECONDITION
    assert "teach mode" in error.details() and "SetTeachMode" in error.details()
    error = rpc_error(client.robot.ReadTeach, pb.Empty())
    assert error.code() == grpc.StatusCode.FAILED_PRECONDITION


def test_message_size_limit_is_enforced(served):
    _, client = served(sim(), max_message_bytes=16 * 1024)  # one 128x128 frame is 256 KiB
    error = rpc_error(client.robot.Observe, pb.Empty())
    assert error.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert client.robot.EePose(pb.Empty(), timeout=RPC_TIMEOUT).HasField("pose")


def far_target(driver) -> pb.Pose4:
    p = driver.ee_pose()
    return pb.Pose4(x=p.x + 0.1, y=p.y - 0.05, z=p.z - 0.15, theta=p.theta)


def wait_until(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.002)


def test_stop_interrupts_a_long_move_from_another_thread(served):
    driver = sim(max_linear_speed=SLOW_SPEED)
    server, client = served(driver)
    replies: list = []
    mover = threading.Thread(
        target=lambda: replies.append(
            client.robot.MoveTo(pb.MoveToRequest(target_world=far_target(driver)), timeout=60)
        )
    )
    start = pose_tuple(driver.ee_pose())
    mover.start()
    wait_until(lambda: server.moving, 10, "the move to start")
    time.sleep(0.2)
    assert mover.is_alive(), "the slow move ended by itself"
    t0 = time.monotonic()
    assert_version(client.robot.Stop(pb.Empty(), timeout=RPC_TIMEOUT))
    mover.join(timeout=10)
    elapsed = time.monotonic() - t0
    assert not mover.is_alive()
    assert not replies[0].result.ok and replies[0].result.reason == "stopped"
    assert elapsed < 1.0, f"Stop took {elapsed:.3f} s to end the move"
    assert [s.reason for s in server.stops] == ["stop_call"]
    moved = np.subtract(pose_tuple(driver.ee_pose()), start)
    assert 0 < np.linalg.norm(moved[:3]) < 0.05  # it moved, slowly, then stopped


def test_cancelled_move_stops_the_arm(served):
    driver = sim(max_linear_speed=SLOW_SPEED)
    server, client = served(driver)
    future = client.robot.MoveTo.future(pb.MoveToRequest(target_world=far_target(driver)))
    wait_until(lambda: server.moving, 10, "the move to start")
    t0 = time.monotonic()
    future.cancel()
    wait_until(lambda: server.stops, 5, "a stop after the cancel")
    stop = server.stops[0]
    assert stop.reason == "cancelled" and stop.method == "MoveTo"
    assert stop.time - t0 < 0.2
    wait_until(lambda: not server.moving, 5, "the move to end")


def test_waiting_calls_never_take_the_threads_stop_needs(served):
    driver = sim(max_linear_speed=SLOW_SPEED)
    server, client = served(driver, max_workers=3)  # one call may hold or wait for the driver
    future = client.robot.MoveTo.future(pb.MoveToRequest(target_world=far_target(driver)))
    wait_until(lambda: server.moving, 10, "the move to start")
    error = rpc_error(client.robot.Observe, pb.Empty())
    assert error.code() == grpc.StatusCode.RESOURCE_EXHAUSTED
    assert "Observe: server busy" in error.details()
    assert_version(client.robot.Heartbeat(pb.Empty(), timeout=RPC_TIMEOUT))
    assert_version(client.robot.Stop(pb.Empty(), timeout=RPC_TIMEOUT))
    assert future.result(timeout=10).result.reason == "stopped"
    assert client.robot.Observe(pb.Empty(), timeout=RPC_TIMEOUT).height == 128


CHILD_CLIENT = textwrap.dedent(
    """
    import sys, threading, time
    import grpc
    from rarbot.robots.proto import robot_pb2 as pb, robot_pb2_grpc as pb_grpc

    port, x, y, z, theta = sys.argv[1:]
    channel = grpc.insecure_channel("127.0.0.1:" + port)
    stub = pb_grpc.RobotStub(channel)

    def beat():
        while True:
            stub.Heartbeat(pb.Empty(), timeout=5)
            time.sleep(0.04)

    threading.Thread(target=beat, daemon=True).start()
    target = pb.Pose4(x=float(x), y=float(y), z=float(z), theta=float(theta))
    print("moving", flush=True)
    reply = stub.MoveTo(pb.MoveToRequest(target_world=target), timeout=120)
    print("done", reply.result.ok, reply.result.reason, flush=True)
    """
)


def start_child_mover(server: RobotServer, driver) -> subprocess.Popen:
    t = far_target(driver)
    child = subprocess.Popen(
        [
            sys.executable,
            "-c",
            CHILD_CLIENT,
            str(server.port),
            str(t.x),
            str(t.y),
            str(t.z),
            str(t.theta),
        ],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        wait_until(lambda: server.moving or child.poll() is not None, 60, "the child's move")
        assert child.poll() is None, child.communicate()[1]
        # Heartbeats alone keep a long move going: 4 dead-man periods without a stop.
        time.sleep(4 * server.deadman_ms / 1000)
        assert server.moving and not server.stops, server.stops
    except BaseException:
        child.kill()
        child.wait()
        raise
    return child


@pytest.mark.parametrize("how", ["SIGKILL", "SIGSTOP"])
def test_deadman_stops_the_arm_of_a_client_that_dies_or_freezes(served, how, caplog):
    """SIGKILL: the connection drops (the cancelled call or the dead-man stops the arm).
    SIGSTOP: the connection stays open and silent; only the dead-man can stop the arm."""
    caplog.set_level(logging.WARNING, logger="rarbot.robots.server")
    driver = sim(max_linear_speed=SLOW_SPEED)
    server, _ = served(driver, deadman_ms=200)
    child = start_child_mover(server, driver)
    try:
        t_signal = time.monotonic()
        os.kill(child.pid, getattr(signal, how))
        wait_until(lambda: server.stops, 5, "the arm to be stopped")
        stop = server.stops[0]
        reaction_ms = (stop.time - t_signal) * 1000
        print(f"{how}: {stop.reason} stop {reaction_ms:.1f} ms after the signal")
        assert reaction_ms <= server.deadman_ms + 50, server.stops
        if how == "SIGSTOP":
            assert stop.reason == "deadman"
            silence_ms = (stop.time - server.last_call) * 1000  # the child's last heartbeat
            print(f"{how}: dead-man stop {silence_ms:.1f} ms after the last call")
            assert server.deadman_ms <= silence_ms <= server.deadman_ms + 50
            assert server.last_deadman_stop == stop.time
            assert any("dead-man: no call for" in r.getMessage() for r in caplog.records)
        else:
            assert stop.reason in ("cancelled", "deadman")
        wait_until(lambda: not server.moving, 5, "the move to end")
        still = pose_tuple(driver.ee_pose())
        time.sleep(0.1)
        assert pose_tuple(driver.ee_pose()) == still  # stopped, not moving on
    finally:
        child.kill()
        child.wait()
        for stream in (child.stdout, child.stderr):
            stream.close()


def test_deadman_stops_a_latched_twist(served, caplog):
    caplog.set_level(logging.WARNING, logger="rarbot.robots.server")
    server, client = served(sim(), deadman_ms=100)
    twist = pb.TwistRequest(twist_ee=pb.Twist(vx=0.01), dt=0.02)
    t0 = time.monotonic()
    client.robot.ApplyTwist(twist, timeout=RPC_TIMEOUT)
    assert server.moving  # a velocity command: moving until the next command
    wait_until(lambda: server.last_deadman_stop is not None, 5, "the dead-man")
    assert server.last_deadman_stop - t0 >= 0.1
    assert not server.moving
    assert "dead-man: no call for" in caplog.text
    client.robot.Stop(pb.Empty(), timeout=RPC_TIMEOUT)
    client.robot.MoveBy(pb.MoveByRequest(displacement_ee=pb.Pose4(z=-0.01)), timeout=RPC_TIMEOUT)
    assert not server.moving  # a position move ends at rest


def test_the_cpp_client_drives_the_server_like_the_driver_in_process(served):
    """rarbot.robots.connect (the C++ GrpcRobot) against this server: the same numbers as the
    same calls on an identical SimRobot in process."""
    if not hasattr(core, "GrpcRobot"):
        pytest.skip("rarbot._core built without the gRPC client (RARBOT_WITH_GRPC=OFF)")
    from rarbot.robots import connect

    driver, twin = sim(seed=6), sim(seed=6)
    server, _ = served(driver, deadman_ms=200)
    remote = connect(f"grpc://127.0.0.1:{server.port}")
    assert isinstance(remote, core.Robot)
    assert remote.info().driver == "sim" and remote.has_episode_control()
    image, mine = remote.observe(), twin.observe()
    np.testing.assert_array_equal(image.rgb, mine.rgb)
    np.testing.assert_array_equal(image.depth, mine.depth)
    d = core.Pose4(0.02, 0.0, -0.05, 0.2)
    assert remote.move_by(d).ok and twin.move_by(d).ok
    twists = [core.Twist(v=(0.01, 0.0, 0.0), w=(0.0, 0.0, 0.1))] * 20
    result, applied = remote.stream_twists(twists, 0.02)
    assert result.ok and applied == len(twists)
    for t in twists:
        assert twin.apply_twist(t, 0.02).ok
    assert pose_tuple(remote.ee_pose()) == pose_tuple(twin.ee_pose())
    time.sleep(0.4)  # twice the dead-man: the client's heartbeats keep it quiet
    assert not server.stops
    remote.stop()
    assert [s.reason for s in server.stops] == ["stop_call"]


def test_serve_refuses_bad_arguments():
    with pytest.raises(TypeError, match="rarbot._core.Robot"):
        serve(object(), "127.0.0.1:0")
    driver = PythonDriver()
    with pytest.raises(ValueError, match="HOST:PORT"):
        serve(driver, "localhost")
    with pytest.raises(ValueError, match="deadman_ms"):
        serve(driver, "127.0.0.1:0", deadman_ms=0)
    with pytest.raises(ValueError, match="max_workers"):
        serve(driver, "127.0.0.1:0", max_workers=2)
    with serve(driver, "127.0.0.1:0") as first:
        with pytest.raises(OSError, match=f"127.0.0.1:{first.port}"):
            serve(driver, f"127.0.0.1:{first.port}")
    assert first.stops[-1].reason == "shutdown"


def read_line(stream, timeout: float) -> str:
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.append(stream.readline()), daemon=True)
    reader.start()
    reader.join(timeout)
    return lines[0] if lines else ""


def test_cli_serves_answers_info_and_exits_0_on_sigterm():
    proc = subprocess.Popen(
        [sys.executable, "-m", "rarbot.cli", "robot", "serve", "--driver", "sim"]
        + ["--object", OBJECT, "--address", "127.0.0.1:0", "--deadman-ms", "200"],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        line = read_line(proc.stdout, 120)
        prefix = "rarbot robot serve: listening on 127.0.0.1:"
        assert line.startswith(prefix), (line, proc.poll())
        port = int(line[len(prefix) :].split()[0])
        assert line.rstrip().endswith(f"(driver sim, object {OBJECT})")
        client = Client(port)
        try:
            info = client.robot.Info(pb.Empty(), timeout=RPC_TIMEOUT)
            assert info.driver == "sim" and info.deadman_ms == 200
            outcome = client.sim.TaskOutcome(pb.JudgeRequest(), timeout=RPC_TIMEOUT)
            assert outcome.object == OBJECT
        finally:
            client.close()
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        assert "SIGTERM: stopped, arm stopped" in out
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()


def test_cli_names_an_unknown_object_or_a_bad_address():
    from rarbot import cli

    with pytest.raises(SystemExit, match="--object no_such_object: unknown object"):
        cli.main(["robot", "serve", "--driver", "sim", "--object", "no_such_object"])
    with pytest.raises(SystemExit, match="--address nohost: .*HOST:PORT"):
        cli.main(["robot", "serve", "--driver", "sim", "--object", OBJECT, "--address", "nohost"])
