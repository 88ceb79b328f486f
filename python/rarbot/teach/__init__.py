"""rarbot.teach: the paper's workflow on any robot: a person teaches one demonstration
(``teach``), the robot collects its own training observations by real motion (``collect``),
and the demonstration replays from its bottleneck (``replay``). Every verb takes the same
``--robot sim|grpc://HOST:PORT|plugin:PATH.so`` (rarbot.robots.open)."""

from rarbot.teach.collect import CollectConfig, CollectError, ObjectMoved, collect_by_motion
from rarbot.teach.replay import replay_demo
from rarbot.teach.session import (
    ScriptedPerson,
    TeachAborted,
    TeachConfig,
    TeachError,
    TerminalPerson,
    teach,
)
from rarbot.teach.trajectory import (
    TaughtTrajectory,
    TeachRecording,
    fidelity,
    trajectory_from_recording,
)

__all__ = [
    "CollectConfig",
    "CollectError",
    "ObjectMoved",
    "ScriptedPerson",
    "TaughtTrajectory",
    "TeachAborted",
    "TeachConfig",
    "TeachError",
    "TeachRecording",
    "TerminalPerson",
    "collect_by_motion",
    "fidelity",
    "replay_demo",
    "teach",
    "trajectory_from_recording",
]
