"""The picture a person checks before keeping a taught demonstration: the path of the hand
(recorded readings and the replay's integral over them) and the replay's twist and gripper
profiles."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rarbot.teach.trajectory import TaughtTrajectory, TeachRecording, integrate


def plot_taught(
    recording: TeachRecording, trajectory: TaughtTrajectory, path: str | Path, title: str = ""
) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    replay = integrate(trajectory)
    rec_xyz = recording.poses[:, :3, 3]
    rep_xyz = replay[:, :3, 3]
    t_rec = recording.times - recording.times[0]
    t = np.arange(len(trajectory)) * trajectory.dt
    fig = plt.figure(figsize=(13, 4.2))
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    ax.plot(*rec_xyz.T, ".", ms=3, color="0.5", label="recorded readings")
    ax.plot(*rep_xyz.T, "-", color="C0", label="replay (integrated twists)")
    ax.scatter(*rep_xyz[0], color="C2", s=40, label="bottleneck")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(loc="upper left", fontsize=7)
    ax = fig.add_subplot(1, 3, 2)
    for i, name in enumerate(("vx", "vy", "vz")):
        ax.plot(t, trajectory.twists[:, i], label=name)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("linear velocity, end-effector frame (m/s)")
    ax.legend(fontsize=7)
    ax = fig.add_subplot(1, 3, 3)
    for i, name in enumerate(("wx", "wy", "wz")):
        ax.plot(t, trajectory.twists[:, 3 + i], label=name)
    ax.plot(t, trajectory.gripper, "k--", label="gripper (0 open, 1 closed)")
    ax.plot(t_rec, recording.gripper, "k.", ms=2)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("angular velocity (rad/s), gripper")
    ax.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
