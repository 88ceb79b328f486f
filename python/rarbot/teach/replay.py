"""``rarbot replay``: the person's check that teaching worked: move to the taught bottleneck and
replay the demonstration open loop, through the runtime's own replay phase (every twist checked
against the safety limits), then, on a simulator, the task's verdict."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rarbot import _core
from rarbot import constants as C
from rarbot.teach.session import TeachError, find_demo


def replay_demo(
    robot: Any,
    memory_dir: str | Path,
    demo: str,
    reset_seed: int | None = None,
    settle_s: float = 2.5,
) -> dict:
    """Replays `demo` (a demo name or object name) from its bottleneck; returns a record with
    the outcome and, when the robot has episode control, the task's verdict."""
    memory = Path(memory_dir)
    if not (memory / C.MANIFEST_NAME).exists():
        raise TeachError(f"{memory}: no memory here")
    buffer = _core.MemoryBuffer.open(memory)
    name = find_demo(buffer, demo)
    if name is None:
        raise TeachError(f"{memory}: no demonstration '{demo}'")
    d = buffer.load(name, observations=False)
    episode = robot.has_episode_control()
    if reset_seed is not None:
        if not episode:
            raise TeachError("replay: --reset-seed needs a simulator (episode control)")
        robot.reset_episode(reset_seed)
    b = _core.Pose4(*[float(v) for v in d.bottleneck_pose])
    record: dict[str, Any] = {
        "demo": name,
        "object": d.object_id,
        "task": d.task,
        "steps": int(len(d.traj_twist)),
        "dt": float(d.dt),
    }
    moved = robot.move_to(b)
    if not moved.ok:
        robot.stop()
        record.update(outcome="robot_failure", detail=f"moving to the bottleneck: {moved.reason}")
    else:
        record.update(
            _core.replay_trajectory(
                robot, np.asarray(d.traj_twist), np.asarray(d.traj_gripper), float(d.dt)
            )
        )
    if episode:
        verdict = robot.judge_episode(True, settle_s)
        record.update(
            task_success=bool(verdict.success),
            task_progress=verdict.progress,
            task_detail=verdict.detail,
        )
    return record
