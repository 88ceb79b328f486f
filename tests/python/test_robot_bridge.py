"""The three ways rarbot-deploy drives the simulated arm: in process, over gRPC (the arm served by
`rarbot robot serve` in a child process, loopback only) and through the reference plugin. One
episode must give the same record all three ways (every prediction, every command, the
simulated time, the task's verdict): a bridge that dropped a call, changed a unit or a frame, or
reset another scene would differ. Then what happens when the served arm goes away, and the
refusals a real arm meets (no workspace box, another protocol version, an oversized reply)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest

from deploy_artefacts import make_deploy_artefacts
from rarbot import _core
from test_deploy import artefact_args, deploy_binary

ROOT = Path(__file__).resolve().parents[2]
OBJECT = "mug_train_0"
SERVE_TIMEOUT_S = 60


def sim_plugin() -> Path | None:
    """The simulator plugin of the same build as the rarbot-deploy under test (another build's,
    e.g. build/asan's, would not load into it)."""
    path = deploy_binary().parents[2] / "plugins" / "librarbot_sim_robot.so"
    return path if path.is_file() else None


pytestmark = [
    pytest.mark.skipif(deploy_binary() is None, reason="rarbot-deploy not built (make build)"),
]


@contextmanager
def served_sim(*extra: str, obj: str = OBJECT):
    """`rarbot robot serve --driver sim` on a free loopback port; yields (process, address)."""
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "rarbot.cli",
            "robot",
            "serve",
            "--driver",
            "sim",
            "--object",
            obj,
            "--address",
            "127.0.0.1:0",
            *extra,
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    address = None
    deadline = time.monotonic() + SERVE_TIMEOUT_S
    try:
        while time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            if "listening on " in line:
                address = line.split("listening on ", 1)[1].split()[0]
                break
        if address is None:
            proc.kill()
            raise AssertionError(f"the server did not start: {proc.stderr.read()}")
        yield proc, address
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def deploy(tmp_path: Path, robot: list[str], name: str, *extra: str, timeout=300):
    out, records = tmp_path / f"{name}.json", tmp_path / f"{name}.jsonl"
    proc = subprocess.run(
        [
            str(deploy_binary()),
            *artefact_args(tmp_path),
            "--out",
            str(out),
            "--records",
            str(records),
            *robot,
            *extra,
        ],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    return proc, out, records


def comparable(record: dict) -> dict:
    """A record without what is allowed to differ: wall-clock timings."""
    r = json.loads(json.dumps(record))
    r.pop("timing", None)
    for key in [k for k in r if k.endswith("_s") and not k.endswith("robot_s")]:
        r.pop(key)
    for it in r.get("iterations", []):
        for key in [k for k in it if k.endswith("_ms")]:
            it.pop(key)
    return r


@pytest.fixture(scope="module")
def artefacts(tmp_path_factory):
    path = tmp_path_factory.mktemp("bridge")
    make_deploy_artefacts(path, 128, "mug_00")
    return path


@pytest.mark.slow
def test_one_episode_is_the_same_in_process_over_grpc_and_through_the_plugin(artefacts, tmp_path):
    for name in ("buffer", "align", "encoder"):
        (tmp_path / name).symlink_to(artefacts / name)
    episodes = ["--episodes", "2", "--max-iterations", "4", "--seed", "5"]
    runs = {}
    proc, out, records = deploy(tmp_path, ["--robot", "sim", "--objects", OBJECT], "sim", *episodes)
    assert proc.returncode == 0, proc.stderr + proc.stdout
    runs["sim"] = records
    with served_sim() as (_, address):
        proc, out, records = deploy(tmp_path, ["--robot", f"grpc://{address}"], "grpc", *episodes)
        assert proc.returncode == 0, proc.stderr + proc.stdout
        runs["grpc"] = records
    plugin = sim_plugin()
    assert plugin is not None, "the sim plugin is built with rarbot-deploy (make build)"
    config = tmp_path / "plugin.json"
    config.write_text(json.dumps({"object": OBJECT}))
    proc, out, records = deploy(
        tmp_path,
        ["--robot", f"plugin:{plugin}", "--robot-config", str(config)],
        "plugin",
        *episodes,
    )
    assert proc.returncode == 0, proc.stderr + proc.stdout
    runs["plugin"] = records

    read = {k: [json.loads(line) for line in v.read_text().splitlines()] for k, v in runs.items()}
    assert [len(v) for v in read.values()] == [2, 2, 2]
    for name in ("grpc", "plugin"):
        for ours, theirs in zip(read["sim"], read[name], strict=True):
            assert comparable(ours) == comparable(theirs), name
    first = read["sim"][0]
    # Not vacuous: the arm moved (simulated time passed, commands were sent) and the simulator
    # judged the task.
    assert first["object"] == OBJECT and first["iterations"]
    assert first["align_robot_s"] > 0 and "task_detail" in first["extra"]
    # The scene seeds are --seed 5's, runtime::EpisodeSeed(5, k), whichever robot ran them.
    assert {tuple(r["seed"] for r in v) for v in read.values()} == {(5, 1000008)}
    # The two episodes are different scenes (the seed reached the remote simulator).
    assert comparable(read["grpc"][0])["iterations"] != comparable(read["grpc"][1])["iterations"]


@pytest.mark.slow
def test_rarbot_deploy_from_python_runs_the_episodes_rarbot_deploy_runs(artefacts, tmp_path):
    """`rarbot deploy` (the Python front end) is the same C++ runtime with the same settings: the
    same episodes, record for record, in process and over gRPC."""
    for name in ("buffer", "align", "encoder"):
        (tmp_path / name).symlink_to(artefacts / name)
    episodes = ["--episodes", "2", "--max-iterations", "4", "--seed", "5"]
    proc, _, cpp_records = deploy(
        tmp_path, ["--robot", "sim", "--objects", OBJECT], "cpp", *episodes
    )
    assert proc.returncode == 0, proc.stderr + proc.stdout
    runs = {}
    with served_sim() as (_, address):
        for name, robot in (
            ("sim", ["--robot", "sim", "--object", OBJECT]),
            ("grpc", ["--robot", f"grpc://{address}"]),
        ):
            records, out = tmp_path / f"py-{name}.jsonl", tmp_path / f"py-{name}.json"
            proc = subprocess.run(
                [
                    sys.executable,
                    "-m",
                    "rarbot.cli",
                    "deploy",
                    *artefact_args(tmp_path),
                    *robot,
                    *episodes,
                    "--records",
                    str(records),
                    "--out",
                    str(out),
                ],
                capture_output=True,
                text=True,
                timeout=300,
            )
            assert proc.returncode == 0, proc.stderr + proc.stdout
            runs[name] = records
            result = json.loads(out.read_text())
            assert len(result["episodes"]) == 2 and result["successes"] == sum(
                e["success"] for e in result["episodes"]
            )
    cpp = [json.loads(line) for line in cpp_records.read_text().splitlines()]
    for name, path in runs.items():
        ours = [json.loads(line) for line in path.read_text().splitlines()]
        assert len(ours) == 2
        for a, b in zip(cpp, ours, strict=True):
            assert comparable(a) == comparable(b), name


@pytest.mark.slow
def test_server_killed_mid_run_ends_the_run_with_robot_failure_and_keeps_the_records(
    artefacts, tmp_path
):
    for name in ("buffer", "align", "encoder"):
        (tmp_path / name).symlink_to(artefacts / name)
    records = tmp_path / "run.jsonl"
    with served_sim() as (server, address):
        deploy_proc = subprocess.Popen(
            [
                str(deploy_binary()),
                *artefact_args(tmp_path),
                "--robot",
                f"grpc://{address}",
                "--episodes",
                "50",
                "--max-iterations",
                "30",
                "--out",
                str(tmp_path / "run.json"),
                "--records",
                str(records),
            ],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not (
            records.exists() and records.read_text().count("\n") >= 1
        ):
            time.sleep(0.05)
        assert records.exists(), "no episode finished before the kill"
        server.kill()
        killed = time.monotonic()
        try:
            stdout, stderr = deploy_proc.communicate(timeout=60)
        finally:
            deploy_proc.kill()
        ended = time.monotonic() - killed
    assert deploy_proc.returncode == 3, stderr + stdout
    assert "lost" in stderr and ("UNAVAILABLE" in stderr or "DEADLINE" in stderr), stderr
    # Within the client's deadlines (a query's 2 s, the connection's backoff): not a hang.
    assert ended < 15, ended
    lines = records.read_text().splitlines()
    parsed = [json.loads(line) for line in lines]  # every record intact
    assert parsed[-1]["outcome"] in ("robot_failure", "watchdog"), parsed[-1]
    assert all(p["outcome"] != "robot_failure" for p in parsed[:-1])
    results = json.loads((tmp_path / "run.json").read_text())
    assert len(results["episodes"]) == len(parsed) and results["stopped"]


class NoWorkspaceArm(_core.Robot):
    """A Python driver that states nothing about itself (a real arm's first driver)."""

    def __init__(self):
        super().__init__()
        self.pose = _core.Pose4(0.0, 0.0, 0.4, 0.0)

    def observe(self):
        return _core.RgbdImage(np.zeros((128, 128, 3), np.uint8), np.full((128, 128), 0.5))

    def ee_pose(self):
        return self.pose

    def move_to(self, target):
        self.pose = target
        return _core.MoveResult.success()

    def apply_twist(self, twist, dt):
        return _core.MoveResult.success()

    def set_gripper(self, command):
        pass

    def stop(self):
        pass


def test_a_robot_without_a_workspace_box_is_refused(artefacts, tmp_path):
    from rarbot.robots import serve

    for name in ("buffer", "align", "encoder"):
        (tmp_path / name).symlink_to(artefacts / name)
    with serve(NoWorkspaceArm(), "127.0.0.1:0") as server:
        proc, out, _ = deploy(tmp_path, ["--robot", f"grpc://{server.address}"], "nows")
        assert proc.returncode == 2, proc.stderr + proc.stdout
        assert "--workspace" in proc.stderr and "no workspace box" in proc.stderr
        proc, out, records = deploy(
            tmp_path,
            ["--robot", f"grpc://{server.address}", "--workspace", "-1", "-1", "0", "1", "1", "1"],
            "ws",
            "--episodes",
            "1",
            "--max-iterations",
            "2",
        )
        assert proc.returncode == 0, proc.stderr + proc.stdout
        record = json.loads(records.read_text().splitlines()[0])
        # A real arm has no simulator's verdict: the runtime's outcome decides. This arm's view
        # is the demonstration's bottleneck view (the stand-in aligner predicts no motion), so
        # the episode aligns at once and replays the demonstration.
        assert "task_success" not in record["extra"]
        assert record["outcome"] == "success" and record["replay_steps"] > 0
        assert json.loads(out.read_text())["episodes"][0]["success"] is True


def test_refinement_without_a_camera_model_is_refused_naming_the_options(artefacts, tmp_path):
    from rarbot.robots import serve

    for name in ("buffer", "align", "encoder"):
        (tmp_path / name).symlink_to(artefacts / name)
    with serve(NoWorkspaceArm(), "127.0.0.1:0") as server:
        box = ["--workspace", "-1", "-1", "0", "1", "1", "1"]
        proc, _, _ = deploy(
            tmp_path, ["--robot", f"grpc://{server.address}", *box], "r", "--refine"
        )
    assert proc.returncode == 2
    assert "--fovy" in proc.stderr and "--camera-xy" in proc.stderr


def test_client_refuses_a_server_of_another_major_version(monkeypatch):
    import rarbot.robots.server as server_module
    from rarbot.robots import serve

    monkeypatch.setattr(server_module, "PROTOCOL_MAJOR", 2)
    monkeypatch.setattr(server_module, "PROTOCOL_MINOR", 3)
    with serve(NoWorkspaceArm(), "127.0.0.1:0") as server:
        with pytest.raises(RuntimeError) as err:
            _core.GrpcRobot(server.address)
    assert "2.3" in str(err.value) and "1.3" in str(err.value)


def test_an_oversized_observation_is_refused_naming_the_method():
    from rarbot.robots import serve

    with serve(NoWorkspaceArm(), "127.0.0.1:0") as server:
        options = _core.GrpcRobotOptions()
        options.max_message_bytes = 16 * 1024  # a 128x128 RGB-D image is 114 KiB
        robot = _core.GrpcRobot(server.address, options)
        with pytest.raises(RuntimeError) as err:
            robot.observe()
    assert "Observe" in str(err.value) and "RESOURCE_EXHAUSTED" in str(err.value)


class NanDepthArm(NoWorkspaceArm):
    def observe(self):
        depth = np.full((128, 128), 0.5)
        depth[3, 7] = np.nan
        return _core.RgbdImage(np.zeros((128, 128, 3), np.uint8), depth)


def test_nan_depth_from_a_remote_driver_is_refused_naming_the_pixel():
    from rarbot.robots import serve

    with serve(NanDepthArm(), "127.0.0.1:0") as server:
        robot = _core.GrpcRobot(server.address)
        with pytest.raises((ValueError, RuntimeError)) as err:
            robot.observe()
    assert "depth[3, 7]" in str(err.value), str(err.value)


def test_remote_robot_from_python_is_a_robot_and_heartbeats():
    from rarbot.robots import connect, serve

    with serve(NoWorkspaceArm(), "127.0.0.1:0", deadman_ms=100) as server:
        robot = connect(f"grpc://{server.address}")
        assert isinstance(robot, _core.Robot)
        assert robot.info().driver  # the Python driver's default self-description
        assert robot.move_by(_core.Pose4(0.01, 0.0, 0.0, 0.0)).ok
        p = robot.ee_pose()
        assert abs(p.x - 0.01) < 1e-12 and abs(p.z - 0.4) < 1e-12
        before = robot.heartbeats
        time.sleep(0.3)
        assert robot.heartbeats >= before + 5  # every 25 ms: a quarter of the dead-man period
    with pytest.raises(ValueError, match="grpc://HOST:PORT"):
        connect("tcp://127.0.0.1:1")


def test_no_server_is_a_clear_error_within_the_connect_timeout():
    options = _core.GrpcRobotOptions()
    options.connect_timeout_s = 0.5
    t0 = time.monotonic()
    with pytest.raises(RuntimeError, match="no server answered"):
        _core.GrpcRobot("127.0.0.1:9", options)
    assert time.monotonic() - t0 < 3


def test_stop_from_another_thread_interrupts_a_remote_blocking_move():
    from rarbot.robots import serve
    from rarbot.robots.sim_driver import make_sim_driver

    driver = make_sim_driver(OBJECT, max_linear_speed=0.02)  # 0.25 m takes 12 s simulated
    with serve(driver, "127.0.0.1:0") as server:
        robot = _core.GrpcRobot(server.address)
        start = robot.ee_pose()
        far = _core.Pose4(start.x, start.y, start.z - 0.25, start.theta)
        result = {}
        mover = threading.Thread(target=lambda: result.update(r=robot.move_to(far)))
        mover.start()
        time.sleep(0.2)
        robot.stop()
        mover.join(timeout=10)
    assert not mover.is_alive()
    assert not result["r"].ok and "stopped" in result["r"].reason


class HoldingArm(NoWorkspaceArm):
    """A driver that senses its gripper (as franky's Gripper.is_grasped / width)."""

    def __init__(self, state):
        super().__init__()
        self.state = state

    def info(self):
        i = _core.RobotInfo()
        i.capabilities = ["gripper", "gripper_state"]
        return i

    def gripper_state(self):
        return self.state


def test_the_gripper_state_crosses_the_bridge_and_an_unsensing_driver_reports_unknown():
    from rarbot.robots import serve

    with serve(HoldingArm(_core.GripperState(True, True, 0.0597)), "127.0.0.1:0") as server:
        g = _core.GrpcRobot(server.address).gripper_state()
    assert (g.known, g.holding) == (True, True) and abs(g.width_m - 0.0597) < 1e-12
    # A driver that measures no width: NaN crosses as NaN.
    with serve(HoldingArm(_core.GripperState(True, False)), "127.0.0.1:0") as server:
        g = _core.GrpcRobot(server.address).gripper_state()
    assert (g.known, g.holding) == (True, False) and np.isnan(g.width_m)
    # No capability: the client does not ask, and the state is unknown (retrieval unfiltered).
    with serve(NoWorkspaceArm(), "127.0.0.1:0") as server:
        assert not _core.GrpcRobot(server.address).gripper_state().known
    with pytest.raises(ValueError, match="width_m: expected >= 0 metres or NaN"):
        _core.GripperState(True, True, -0.01)


class StatingArm(NoWorkspaceArm):
    """A driver that states its limits, the wrist's yaw turn among them (as the Franka's)."""

    def info(self):
        i = _core.RobotInfo()
        i.driver = "stating"
        i.max_linear_speed, i.max_angular_speed, i.max_linear_accel = 0.3, 0.9, 4.5
        i.max_yaw_turn = 2.6473
        return i


def test_the_drivers_limits_cross_the_bridge_and_a_server_before_1_3_states_no_yaw_turn(
    monkeypatch,
):
    import rarbot.robots.server as server_module
    from rarbot.robots import serve

    with serve(StatingArm(), "127.0.0.1:0") as server:
        info = _core.GrpcRobot(server.address).info()
    assert info.driver == "stating"
    assert (info.max_linear_speed, info.max_angular_speed, info.max_linear_accel) == (0.3, 0.9, 4.5)
    assert info.max_yaw_turn == 2.6473
    # What collection makes of it on the client's side: the far yaws within the stated turn.
    assert _core.limit_to_robot(_core.PoseSampler(), info).far_yaw_range == 2.6473
    # A 1.2 server has no such field, and proto3 does not send a 0: both read as 0 = not stated,
    # and the client of 1.3 accepts the older minor version.
    monkeypatch.setattr(server_module, "PROTOCOL_MINOR", 2)
    with serve(NoWorkspaceArm(), "127.0.0.1:0") as server:
        info = _core.GrpcRobot(server.address).info()
    assert info.max_yaw_turn == 0
    assert _core.limit_to_robot(_core.PoseSampler(), info).far_yaw_range == 3.14159


def test_the_simulator_senses_what_its_gripper_holds():
    from rarbot.sim.world import SimSetup, make_robot

    pour = make_robot("mug_train_0", seed=None, setup=SimSetup())
    pour.reset_episode(1)  # a pour starts with the cup in the hand
    g = pour.gripper_state()
    assert g.known and g.holding and 0.03 < g.width_m < 0.085, g
    grasp = make_robot("can_train_0", seed=None, setup=SimSetup())
    grasp.reset_episode(1)
    assert not grasp.gripper_state().holding  # open
    grasp.set_gripper(1.0)  # closed on nothing: the pads meet
    g = grasp.gripper_state()
    assert not g.holding and g.width_m < 0.003, g


class SlowMoveArm(NoWorkspaceArm):
    """move_to takes 0.6 s: past a 0.3 s motion deadline, within the default 60 s."""

    def move_to(self, target):
        time.sleep(0.6)
        return super().move_to(target)


def test_the_verbs_deadline_flags_reach_the_grpc_client_and_the_runtimes_guard():
    import argparse

    from rarbot.robots import serve
    from rarbot.robots.open import add_robot_arguments, open_robot, spec_from_args
    from rarbot.runtime import RuntimeSettings

    parser = argparse.ArgumentParser()
    add_robot_arguments(parser)
    with serve(SlowMoveArm(), "127.0.0.1:0") as server:
        url = f"grpc://{server.address}"
        args = parser.parse_args(
            ["--robot", url, "--motion-deadline", "0.3", "--twist-margin", "2"]
        )
        spec = spec_from_args(args)
        robot = open_robot(spec)
        result = robot.move_to(_core.Pose4(0.01, 0.0, 0.4, 0.0))
        assert not result.ok and result.timed_out, result.reason  # the client gave up at 0.3 s
        assert (
            open_robot(spec_from_args(parser.parse_args(["--robot", url])))
            .move_to(_core.Pose4(0.02, 0.0, 0.4, 0.0))
            .ok
        )  # the default deadline waits for it
    settings = RuntimeSettings()
    spec.apply_deadlines(settings.deadlines)
    core = settings.to_core().deadlines
    assert (core.motion_s, core.twist_margin_s, core.query_s) == (0.3, 2.0, 2.0)
    bad = spec_from_args(parser.parse_args(["--robot", "grpc://x:1", "--query-deadline", "0"]))
    with pytest.raises(ValueError, match=r"--query-deadline: expected seconds > 0, got 0"):
        bad.grpc_options()
