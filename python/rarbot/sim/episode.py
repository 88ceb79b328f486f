"""A scripted episode in the simulated world, recorded to video: reset, show the object from the
start pose, move to the bottleneck pose b^W, look, and return. It shows the scene, the cameras
and the controller without any learned component."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

from rarbot.sim.world import ObjectLike, SimSetup, bottleneck_world_pose, make_robot


@dataclass
class EpisodeSummary:
    object: str
    seed: int
    placement: tuple[float, float, float]  # (x, y, theta) of the object on the table
    bottleneck: tuple[float, float, float, float]  # b^W
    reached_bottleneck: bool
    bottleneck_error_m: float
    failure: str
    frames: int
    sim_time_s: float
    video: str

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2)


def run_scripted_episode(
    obj: ObjectLike,
    seed: int = 0,
    video: str | Path | None = None,
    setup: SimSetup | None = None,
    fps: float | None = None,  # None: rarbot._core.VideoConfig().fps
    hold_s: float = 0.7,
) -> EpisodeSummary:
    """Runs the scripted episode; writes `video` (.mp4, or a directory for PNG frames) if given."""
    from rarbot import _core

    robot = make_robot(obj, seed, setup)
    world = robot.world
    recorder = None
    if video is not None:
        fps = _core.VideoConfig().fps if fps is None else fps
        recorder = _core.VideoRecorder(str(video), fps)
        robot.record(recorder, fps)
        recorder.capture(world, robot.renderer)
    start = robot.ee_pose()
    robot.wait(hold_s)  # the object, seen from 70 cm
    failure = ""
    reached = False
    error = float("nan")
    bottleneck = start
    if world.has_object:
        bottleneck = bottleneck_world_pose(world)
        result = robot.move_to(bottleneck)
        reached = bool(result.ok)
        failure = "" if result.ok else result.reason
        pose = robot.ee_pose()
        error = (
            (pose.x - bottleneck.x) ** 2
            + (pose.y - bottleneck.y) ** 2
            + (pose.z - bottleneck.z) ** 2
        ) ** 0.5
        robot.wait(hold_s)  # the bottleneck view
        if not world.has_held:  # a held object (cup, bread, cap) stays in the gripper
            robot.set_gripper(1.0)
            robot.set_gripper(0.0)
        back = robot.move_to(start)
        if not back.ok and not failure:
            failure = back.reason
    robot.wait(0.3)
    frames = 0
    if recorder is not None:
        robot.record(None)
        recorder.close()
        frames = recorder.frames
    p = world.placement
    return EpisodeSummary(
        object=world.object.name,
        seed=seed,
        placement=(p.x, p.y, p.theta),
        bottleneck=(bottleneck.x, bottleneck.y, bottleneck.z, bottleneck.theta),
        reached_bottleneck=reached,
        bottleneck_error_m=error,
        failure=failure,
        frames=frames,
        sim_time_s=world.time,
        video=str(video) if video is not None else "",
    )
