"""Taught trajectories: readings at irregular robot times become end-effector twists whose
integral reproduces the readings; the fidelity check catches what a broken conversion would get
wrong (twists in the base frame, a lost reading, a jump), and the gripper command of each step
is the one in force at its end."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rarbot import _core
from rarbot.teach.trajectory import (
    TaughtTrajectory,
    TeachRecording,
    fidelity,
    integrate,
    resample,
    tilt_from_down,
    trajectory_from_recording,
)


def screw_path(times: np.ndarray) -> np.ndarray:
    """A smooth hand motion: a lift, a turn about the approach axis and a tilt (a pour)."""
    start = np.asarray(_core.end_effector_to_se3(_core.Pose4(0.1, -0.05, 0.35, 0.3)))
    out = []
    for t in times:
        xi = np.array(
            [0.04 * math.sin(t), 0.02 * t, -0.05 * t, 0.3 * t, 0.1 * math.sin(2 * t), 0.5 * t]
        )
        out.append(start @ np.asarray(_core.exp_se3(xi)))
    return np.stack(out)


def recording(times, gripper=None) -> TeachRecording:
    times = np.asarray(times, dtype=np.float64)
    g = np.zeros(len(times)) if gripper is None else np.asarray(gripper, dtype=np.float64)
    return TeachRecording(times, screw_path(times - times[0]), g)


def test_irregular_readings_give_twists_that_reproduce_them():
    rng = np.random.default_rng(0)
    times = 10.0 + np.cumsum(rng.uniform(0.035, 0.065, 80))  # a 20 Hz reader with jitter
    rec = recording(times)
    traj = trajectory_from_recording(rec, 0.05)
    assert traj.twists.shape == (len(traj), 6)
    assert len(traj) == int(math.floor(rec.duration / 0.05 + 1e-9))
    fid = fidelity(rec, traj)
    assert fid.readings >= len(rec) - 1
    assert fid.within(0.001, math.radians(0.5)), fid
    assert fid.max_position_m < 2e-4  # screw interpolation of a screw-ish path: far inside
    # The twists are in the end-effector frame: integrating from the first pose lands on the
    # last grid pose exactly.
    end = integrate(traj)[-1]
    assert np.allclose(end, traj.poses[-1], atol=1e-9)


def test_base_frame_twists_fail_the_fidelity_check():
    rec = recording(np.arange(0, 3.0, 0.05))
    good = trajectory_from_recording(rec, 0.05)
    # The classic mistake: world-frame (base) velocities replayed as end-effector twists.
    wrong = []
    for k in range(len(good)):
        T0, T1 = good.poses[k], good.poses[k + 1]
        v_world = (T1[:3, 3] - T0[:3, 3]) / 0.05
        wrong.append(np.concatenate([v_world, good.twists[k, 3:]]))
    bad = TaughtTrajectory(np.stack(wrong), good.gripper, 0.05, good.poses)
    assert fidelity(rec, good).within(0.001, math.radians(0.5))
    assert not fidelity(rec, bad).within(0.001, math.radians(0.5))


def test_a_jump_between_readings_fails_the_fidelity_check():
    times = np.arange(0, 2.0, 0.05)
    rec = recording(times)
    poses = rec.poses.copy()
    poses[20:, :3, 3] += [0.0, 0.0, 0.02]  # the arm "teleported" 2 cm between two readings
    jumped = TeachRecording(times, poses, rec.gripper)
    # Readings on the grid are reproduced whatever happened between them (the jump becomes one
    # fast step, which the speed check of teaching reports); a reader off the grid sees it.
    on_grid = trajectory_from_recording(jumped, 0.05)
    assert fidelity(jumped, on_grid).within(0.001, math.radians(0.5))
    assert np.linalg.norm(on_grid.twists[:, :3], axis=1).max() > 0.39  # 2 cm in 50 ms
    shifted = TeachRecording(times + 0.021 * (np.arange(len(times)) % 2), poses, rec.gripper)
    assert not fidelity(shifted, trajectory_from_recording(shifted, 0.1)).within(
        0.001, math.radians(0.5)
    )


def test_gripper_of_a_step_is_the_reading_at_its_end():
    times = np.arange(0, 1.0001, 0.05)
    g = np.zeros(len(times))
    g[8:] = 1.0  # closed from the 9th reading on (t = 0.40 s)
    poses, grip = resample(recording(times, g), 0.05)
    assert len(poses) == 21 and len(grip) == 20
    assert grip[6] == 0.0  # step 0.30 -> 0.35
    assert grip[7] == 1.0  # step 0.35 -> 0.40 leads to the closed reading
    assert grip[-1] == 1.0


def test_bad_recordings_are_refused_with_the_reason():
    with pytest.raises(ValueError, match="at least 2 readings"):
        trajectory_from_recording(recording([0.0]), 0.05)
    with pytest.raises(ValueError, match="times must increase"):
        trajectory_from_recording(recording([0.0, 0.1, 0.1, 0.2]), 0.05)
    with pytest.raises(ValueError, match="shorter than one step"):
        trajectory_from_recording(recording([0.0, 0.01]), 0.05)
    with pytest.raises(ValueError, match="dt"):
        trajectory_from_recording(recording([0.0, 0.1]), 0.0)


def test_tilt_from_down():
    down = np.asarray(_core.end_effector_to_se3(_core.Pose4(0, 0, 0.3, 1.2)))
    assert tilt_from_down(down) == pytest.approx(0.0, abs=1e-9)
    tilt = down @ np.asarray(_core.exp_se3([0, 0, 0, math.radians(12), 0, 0]))
    assert math.degrees(tilt_from_down(tilt)) == pytest.approx(12.0, abs=1e-6)
