"""A taught trajectory: the poses a person's hand went through, as the replay's twists.

The recorder reads the arm at its own rate and the driver answers when it answers, so the
readings come at irregular robot times. They are resampled on the demonstration's uniform grid
(screw interpolation between readings: the motion between two readings is taken to be the
constant twist that joins them), and each grid step becomes the end-effector-frame twist
``xi_k = log(T_k^-1 T_{k+1}) / dt`` (the project's SE(3) log, as the scripted demonstrations
use). Integrating the twists from the first pose then reproduces the grid poses exactly; the
fidelity check measures how far that integral lies from the *recorded* readings (1 mm and
0.5 degrees by default), which a wrong frame, a lost reading or a jump would break."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rarbot import _core


@dataclass(frozen=True)
class TeachRecording:
    """What the recorder read: robot times (s, increasing), poses T_WE (N, 4, 4), gripper (N,)."""

    times: np.ndarray
    poses: np.ndarray
    gripper: np.ndarray
    buttons: int = 0  # readings with the confirm button pressed

    def __len__(self) -> int:
        return int(self.times.shape[0])

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0]) if len(self) else 0.0

    def largest_gap(self) -> float:
        return float(np.max(np.diff(self.times))) if len(self) > 1 else 0.0


@dataclass(frozen=True)
class TaughtTrajectory:
    """The replay: twists (T, 6) in the end-effector frame and gripper (T,) per dt step, from
    poses[0]; poses (T + 1, 4, 4) are the grid poses the twists join."""

    twists: np.ndarray
    gripper: np.ndarray
    dt: float
    poses: np.ndarray

    def __len__(self) -> int:
        return int(self.twists.shape[0])


@dataclass(frozen=True)
class Fidelity:
    """Largest distance between the integrated twists and the recorded readings."""

    max_position_m: float
    max_rotation_rad: float
    readings: int

    def within(self, position_m: float, rotation_rad: float) -> bool:
        return self.max_position_m <= position_m and self.max_rotation_rad <= rotation_rad

    def __str__(self) -> str:
        return (
            f"{self.max_position_m * 1000:.3f} mm, {math.degrees(self.max_rotation_rad):.3f} deg "
            f"over {self.readings} readings"
        )


def _interpolate(T0: np.ndarray, T1: np.ndarray, a: float) -> np.ndarray:
    return T0 @ _core.exp_se3(a * _core.log_se3(np.linalg.inv(T0) @ T1))


def _check(recording: TeachRecording, dt: float) -> None:
    n = len(recording)
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"taught trajectory: dt: expected > 0 s, got {dt}")
    if n < 2:
        raise ValueError(f"taught trajectory: expected at least 2 readings, got {n}")
    if recording.poses.shape != (n, 4, 4) or recording.gripper.shape != (n,):
        raise ValueError(
            f"taught trajectory: expected poses (N, 4, 4) and gripper (N,) for N = {n} readings, "
            f"got {recording.poses.shape} and {recording.gripper.shape}"
        )
    steps = np.diff(recording.times)
    if not np.all(steps > 0):
        i = int(np.argmin(steps))
        raise ValueError(
            f"taught trajectory: robot times must increase; reading {i + 1} is at "
            f"{recording.times[i + 1]:.6f} s after {recording.times[i]:.6f} s"
        )


def resample(recording: TeachRecording, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Poses (K + 1, 4, 4) on the grid t0 + k dt within the recording, and the gripper command
    during each of the K steps (the reading at or before the step's end: a gripper command
    takes effect over the step that leads to it)."""
    _check(recording, dt)
    t = recording.times - recording.times[0]
    k_last = int(math.floor(t[-1] / dt + 1e-9))
    grid = np.arange(k_last + 1) * dt
    poses = np.empty((k_last + 1, 4, 4))
    j = 0
    for k, tk in enumerate(grid):
        while j + 1 < len(t) - 1 and t[j + 1] <= tk:
            j += 1
        a = (tk - t[j]) / (t[j + 1] - t[j])
        poses[k] = _interpolate(recording.poses[j], recording.poses[j + 1], min(max(a, 0.0), 1.0))
    idx = np.searchsorted(t, grid[1:] + 1e-12, side="right") - 1
    gripper = recording.gripper[np.clip(idx, 0, len(t) - 1)].astype(np.float64)
    return poses, gripper


def trajectory_from_recording(recording: TeachRecording, dt: float) -> TaughtTrajectory:
    """The replay trajectory (twists in the end-effector frame) of a recording."""
    poses, gripper = resample(recording, dt)
    if len(poses) < 2:
        raise ValueError(
            f"taught trajectory: the recording lasts {recording.duration:.3f} s, shorter than one "
            f"step of {dt} s"
        )
    twists = np.stack(
        [_core.log_se3(np.linalg.inv(poses[k]) @ poses[k + 1]) / dt for k in range(len(poses) - 1)]
    )
    return TaughtTrajectory(twists, np.clip(gripper, 0.0, 1.0), dt, poses)


def integrate(trajectory: TaughtTrajectory, start: np.ndarray | None = None) -> np.ndarray:
    """Poses (T + 1, 4, 4) of replaying the twists from `start` (default: the first pose)."""
    T = np.array(trajectory.poses[0] if start is None else start, dtype=np.float64)
    out = [T]
    for xi in trajectory.twists:
        T = _core.integrate_twist(T, _core.Twist(xi[:3], xi[3:]), trajectory.dt)
        out.append(T)
    return np.stack(out)


def fidelity(recording: TeachRecording, trajectory: TaughtTrajectory) -> Fidelity:
    """Integrates the twists and compares with every reading inside the grid's span."""
    integrated = integrate(trajectory)
    t = recording.times - recording.times[0]
    dt = trajectory.dt
    span = dt * len(trajectory)
    worst_p = worst_r = 0.0
    count = 0
    for ti, Ti in zip(t, recording.poses, strict=True):
        if ti > span + 1e-9:
            break
        k = min(int(math.floor(ti / dt + 1e-9)), len(trajectory) - 1)
        a = (ti - k * dt) / dt
        T = _interpolate(integrated[k], integrated[k + 1], min(max(a, 0.0), 1.0))
        worst_p = max(worst_p, float(np.linalg.norm(T[:3, 3] - Ti[:3, 3])))
        R = T[:3, :3].T @ Ti[:3, :3]
        worst_r = max(worst_r, math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2))))
        count += 1
    return Fidelity(worst_p, worst_r, count)


def tilt_from_down(pose: np.ndarray) -> float:
    """Angle (rad) between the end-effector's approach axis (its z, which points down in the
    gripper-down convention T_WE = yaw_frame @ gripper_down) and straight down: a bottleneck is
    a 4-DoF pose, so the hand must point down there."""
    approach = np.asarray(pose, dtype=np.float64)[:3, 2]
    c = -approach[2] / max(float(np.linalg.norm(approach)), 1e-12)
    return float(math.acos(max(-1.0, min(1.0, c))))
