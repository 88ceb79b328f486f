"""The simulator's hand in teach mode: what a person does with a real arm, played by a script.

A real arm in teach mode is moved by a person's hand; the simulated arm is moved by this hand:
the scripted expert's poses (``_core.sim_scripted_hand``), fed one 50 ms step at a time
through ``SimRobot.hand_step`` at the pace a person would move (``realtime_factor`` 1), so that
``rarbot teach`` records the simulator exactly as it records a person, at its own rate, through
the same teach-mode calls. Phases: ``bottleneck`` (reach the bottleneck pose), ``demonstrate``
(perform the task from there)."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

HAND_PHASES = ("bottleneck", "demonstrate")


@dataclass(frozen=True)
class HandResult:
    result: Any  # _core.MoveResult: the first failed step, or ok
    steps: int  # hand steps played
    seconds: float  # robot time the hand took


def play_hand(
    robot: Any,
    phase: str,
    *,
    lock: Any = None,
    realtime_factor: float = 1.0,
    should_stop: Callable[[], bool] | None = None,
    on_step: Callable[[], None] | None = None,
) -> HandResult:
    """Plays the scripted hand's `phase` on a SimRobot in teach mode. `lock` (a
    threading.Lock) is held per step only, so a reader polls in between; realtime_factor:
    1 moves as fast as a person would, f > 1 f times faster, 0 as fast as the machine can."""
    from rarbot import _core

    if phase not in HAND_PHASES:
        raise ValueError(f"play_hand: phase: expected one of {HAND_PHASES}, got {phase!r}")
    guard = lock if lock is not None else contextlib.nullcontext()
    with guard:
        poses, gripper, dt = _core.sim_scripted_hand(robot, phase)
        t_start = robot.now()
    wall0 = time.monotonic()
    result = _core.MoveResult(True, "")
    steps = 0
    for i in range(len(poses)):
        if should_stop is not None and should_stop():
            result = _core.MoveResult(False, f"hand stopped after {i} of {len(poses)} steps")
            break
        with guard:
            r = robot.hand_step(poses[i], float(gripper[i]), dt)
        if on_step is not None:
            on_step()
        if not r.ok:
            result = _core.MoveResult(False, f"hand step {i}: {r.reason}")
            break
        steps += 1
        delay = (
            wall0 + (i + 1) * dt / realtime_factor - time.monotonic() if realtime_factor > 0 else 0
        )
        # Behind schedule (a slow machine, a video being recorded) the hand still pauses a
        # moment between steps: the reader waits on the same lock and must get its turn.
        time.sleep(max(delay, 0.002))
    with guard:
        seconds = robot.now() - t_start
    return HandResult(result, steps, seconds)
