"""Closed-loop alignment in simulation (`rarbot eval-align`): Algorithm 2's alignment with the
correct bottleneck observation, run by the C++ runtime, measured against the true bottleneck.

Every trial is one episode of the evaluation protocol (rarbot.eval.protocol: run_protocol's
loop, its seeds `episode_seed`, make_episode_runner's Runtime) with the oracle goal (the memory's
demonstration of the object in view, `oracle_goal`; nothing is retrieved) and
RuntimeConfig.replay off: the C++ ServoLoop servos to that demonstration's bottleneck image (its
stop rule, time limit, workspace and observation checks, registration refinement) and the
episode ends there. The figures are the runtime's by construction; this module only measures
the simulator's true end-effector pose against the scene's true bottleneck b^W afterwards.
"""

from __future__ import annotations

import json
import os
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from rarbot import _core
from rarbot import constants as C
from rarbot.align.frames import relative_labels
from rarbot.align.symmetry import symmetric_error

# The runtime's alignment defaults (servo_loop.h), read from the C++ struct.
_ALIGN = _core.AlignConfig()
# Outcome of an episode that stopped by the servo loop's rule (replay off: nothing follows).
_ALIGNED = "success"


def displacement_in_ee(p: np.ndarray, b: np.ndarray) -> np.ndarray:
    """d^E (geometry.h): R_z(theta_p)^T (b_xyz - p_xyz), wrap(theta_b - theta_p); one pose."""
    return relative_labels(np.asarray(p, float)[None], np.asarray(b, float)[None])[0]


def apply_displacement(p: np.ndarray, d: np.ndarray) -> np.ndarray:
    """p moved by d^E (the C++ ApplyDisplacement, through the bindings); one pose."""
    return np.asarray(
        _core.apply_displacements(np.asarray(p, np.float64), np.asarray(d, np.float64)),
        dtype=np.float64,
    )


def within_bar(trans_mm: float, rot_deg: float) -> bool:
    """The success bar: within the stop rule's 5 mm and 2 degrees. A Python bool: numpy's does
    not go into the --out JSON (a trial within the bar used to end eval-align in a TypeError)."""
    return bool(
        trans_mm < _ALIGN.stop_translation_m * 1000
        and rot_deg < np.degrees(_ALIGN.stop_rotation_rad)
    )


@dataclass
class TrialResult:
    """One trial: what the runtime's episode record says, and the error the simulator shows."""

    episode: int  # the protocol's episode index (its seed: episode_seed(seed, episode))
    object: str
    split: str
    seed: int
    goal_demo: str  # the oracle goal: the memory's demonstration of this object
    outcome: str  # the record's: "success" (the loop's stop rule), "align_max_iterations", ...
    reason: str
    aligned: bool  # the servo loop stopped by its rule (not a limit, not a failure)
    iterations: int  # the record's iterations (the network's and the registration's)
    trans_mm: float  # to the nearest equivalent of b^W (b^W itself without symmetry)
    rot_deg: float
    success: bool  # within 5 mm and 2 degrees of it
    raw_trans_mm: float  # to b^W itself, whatever the object's symmetry
    raw_rot_deg: float
    symmetry: int  # the simulated object's rotational_symmetry
    final_pose: list[float]  # (x, y, z, theta) world, the simulator's end-effector at the end
    bottleneck: list[float]  # b^W, world: the goal demonstration's b^O on the object's pose
    # The registration refinement: the steps it executed, how it ended (the record's
    # refinement), and the error where the network had stopped (without the refinement).
    refine_steps: int = 0
    refinement: str = ""
    network_trans_mm: float = float("nan")
    network_rot_deg: float = float("nan")


def summarise(results: list[TrialResult]) -> dict:
    t = np.array([r.trans_mm for r in results])
    r = np.array([r.rot_deg for r in results])
    n = np.array([r.iterations for r in results])
    return {
        "trials": len(results),
        "success_rate": float(np.mean([x.success for x in results])),
        # within 5 mm whatever the yaw: rotationally symmetric objects (a plain can) show no yaw
        "success_translation_rate": float(np.mean(t < _ALIGN.stop_translation_m * 1000)),
        # stopped by the loop's rule (the rest hit max_iterations, the time limit or a check)
        "aligned_rate": float(np.mean([x.aligned for x in results])),
        "outcomes": dict(Counter(x.outcome for x in results)),
        "trans_mm_median": float(np.median(t)),
        "trans_mm_p95": float(np.percentile(t, 95)),
        "rot_deg_median": float(np.median(r)),
        "rot_deg_p95": float(np.percentile(r, 95)),
        "iterations_mean": float(n.mean()),
        "iterations_median": float(np.median(n)),
        "iterations_max": int(n.max()),
        # the same trials measured to b^W itself (differs for symmetric objects only)
        "raw_success_rate": float(
            np.mean([within_bar(x.raw_trans_mm, x.raw_rot_deg) for x in results])
        ),
        "raw_trans_mm_median": float(np.nanmedian([x.raw_trans_mm for x in results])),
        # the same trials where the network stopped, before any registration refinement
        "network_success_rate": float(
            np.mean([within_bar(x.network_trans_mm, x.network_rot_deg) for x in results])
        ),
        "refine_steps_mean": float(np.mean([x.refine_steps for x in results])),
    }


def demo_bottleneck_in_object(demo) -> np.ndarray | None:
    """b^O as this demonstration recorded it: its bottleneck pose relative to the object's
    placement at collection (attribute 'placement' = x, y, yaw), or None when not recorded. The
    goal image o_b was taken there, so that is the pose to reach even if the catalog's
    bottleneck_in_object has changed since the buffer was collected."""
    placement = (getattr(demo, "attributes", None) or {}).get(C.ATTRS_PLACEMENT)
    if placement is None or len(placement) != 3:
        return None
    x, y, yaw = (float(v) for v in placement)
    return displacement_in_ee(np.array([x, y, 0.0, yaw]), np.asarray(demo.bottleneck_pose, float))


def true_bottleneck(world, b_obj: np.ndarray | None) -> np.ndarray:
    """b^W of the scene: b^O (the demonstration's, else the catalog's) applied to the object's
    pose in the simulator."""
    obj = np.asarray(world.object_pose().to_numpy(), dtype=np.float64)
    if b_obj is None:
        b_obj = np.asarray(world.object.bottleneck_in_object.to_numpy(), dtype=np.float64)
    return apply_displacement(obj, b_obj)


def _undo(q: np.ndarray, d: np.ndarray) -> np.ndarray:
    """p such that apply_displacement(p, d) = q."""
    c, s = np.cos(-d[3]), np.sin(-d[3])
    inverse = np.array([-(c * d[0] - s * d[1]), -(s * d[0] + c * d[1]), -d[2], -d[3]])
    return apply_displacement(q, inverse)


def network_stop_pose(final: np.ndarray, record: dict) -> tuple[np.ndarray, int]:
    """(where the network had stopped, refinement steps executed): the final pose with the
    record's executed registration steps undone, last first. An aligned record executed every
    registration step it commands (a step beyond the trust limits is recorded as zero, one
    that failed ends the episode unaligned); the simulator reaches each within its
    position_tolerance."""
    if not record["aligned"]:
        return final, 0
    steps = [
        np.asarray(it["commanded"], dtype=np.float64)
        for it in record["iterations"]
        if it.get("registration") and any(it["commanded"])
    ]
    pose = final
    for d in reversed(steps):
        pose = _undo(pose, d)
    return pose, len(steps)


def _errors(pose: np.ndarray, b: np.ndarray, axis: np.ndarray, order: int) -> tuple[float, float]:
    err = symmetric_error(pose, b, axis, order)
    return float(np.linalg.norm(err[:3]) * 1000), float(abs(np.degrees(err[3])))


def measure_trial(record: dict, robot, goal_demo: str, b_obj: np.ndarray | None) -> TrialResult:
    """The trial of one judged episode: `record` (the runtime's) measured on `robot` (the
    SimRobot, as the episode left it); `b_obj` the goal demonstration's b^O (None: the
    catalog's). The error is to the bottleneck nearest to
    the final pose among its equivalents (rarbot.align.symmetry: the simulated object's spec
    says which are), which is b^W itself without symmetry."""
    world = robot.world
    b = true_bottleneck(world, b_obj)
    axis = np.asarray(world.object_pose().to_numpy(), dtype=np.float64)[:2]
    order = int(world.object.rotational_symmetry)
    final = np.asarray(robot.ee_pose().to_numpy(), dtype=np.float64)
    network, steps = network_stop_pose(final, record)
    t, r = _errors(final, b, axis, order)
    raw = displacement_in_ee(final, b)
    nt, nr = _errors(network, b, axis, order)
    return TrialResult(
        episode=int(record["episode"]),
        object=record["object"],
        split=record["extra"].get("split", ""),  # absent when the verdict failed
        seed=int(record["seed"]),
        goal_demo=goal_demo,
        outcome=record["outcome"],
        reason=record["reason"],
        aligned=bool(record["aligned"]),
        iterations=len(record["iterations"]),
        trans_mm=t,
        rot_deg=r,
        success=within_bar(t, r),
        raw_trans_mm=float(np.linalg.norm(raw[:3]) * 1000),
        raw_rot_deg=float(abs(np.degrees(raw[3]))),
        symmetry=order,
        final_pose=[float(v) for v in final],
        bottleneck=[float(v) for v in b],
        refine_steps=steps,
        refinement=record.get("refinement", ""),
        network_trans_mm=nt,
        network_rot_deg=nr,
    )


def _trial_dict(t: TrialResult) -> dict:
    def rounded(v):
        if isinstance(v, list):
            return [round(x, 6) for x in v]  # poses: to the micrometre
        return round(v, 3) if isinstance(v, float) else v

    return {k: rounded(v) for k, v in asdict(t).items()}


def evaluate_in_sim(
    model_dir: str | Path,
    buffer: str | Path,
    *,
    encoder_model: str | Path,
    splits: tuple[str, ...] = ("train", "intra"),
    trials: int = 10,
    seed: int = 1000,
    max_iterations: int = _ALIGN.max_iterations,
    progress: bool = True,
    objects: tuple[str, ...] | None = None,
    refine: bool = False,
    catalog_seed: int = 0,
    records_path: str | Path | None = None,
    threads: int = 0,
) -> dict:
    """The alignment of `model_dir` on every object with a demonstration in the buffer's
    `splits` (`objects`: only these object ids or classes), `trials` episodes each: the
    protocol's scenes (seeds episode_seed(seed, episode), unseen in collection with the default
    1000), the arm starting at the scene's start pose (70 cm above the table), the goal the
    object's own demonstration (the runtime's memory: its first demo of the object). The
    Runtime loads the buffer as a memory through `encoder_model`'s features (a goal-conditioned
    aligner's runtime needs them; nothing is retrieved). `refine`: registration refinement after
    the network's stop (the runtime's RegistrationConfig defaults). `records_path`: the
    runtime's episode records, JSON lines. Returns the summaries per split, the success per
    object and every trial (TrialResult fields)."""
    from rarbot.buffer import MemoryBuffer
    from rarbot.eval.protocol import EvalConfig, make_episode_runner, run_protocol

    buf = MemoryBuffer.open(buffer)
    entries = [e for e in buf.entries if e.split in splits]
    # `objects`: object ids or classes of the buffer, and user spec files / directories (the
    # scenes of a user object need its spec; the buffer records only its name).
    user: dict[str, str] = {}  # object id -> its spec file
    if objects:
        from rarbot.sim.catalog import expand_object_items

        for item in expand_object_items(list(objects)):
            if item.endswith(".json") or os.sep in item:
                user[_core.load_user_object(item).name] = item
        entries = [
            e
            for e in entries
            if e.object_id in objects or e.object_class in objects or e.object_id in user
        ]
    if not entries:
        raise ValueError(
            f"{buffer}: no demonstrations with split in {splits}"
            + (f" and object id or class in {objects}" if objects else "")
        )
    if trials < 1:
        raise ValueError(f"evaluate_in_sim: trials: expected >= 1, got {trials}")
    config = EvalConfig(
        buffer=Path(buffer),
        align_model=Path(model_dir),
        encoder_model=Path(encoder_model),
        method=C.EVAL_METHOD_RAR,
        goal=C.EVAL_GOAL_ORACLE,
        objects=list(dict.fromkeys(user.get(e.object_id, e.object_id) for e in entries)),
        episodes=trials,
        seed=seed,
        catalog_seed=catalog_seed,
        settle_s=0.0,  # the episode ends aligned: nothing to settle before measuring
    )
    config.runtime.replay = False
    config.runtime.align.max_iterations = max_iterations
    config.runtime.align.refine = refine
    config.runtime.intra_op_threads = threads
    config.validate()
    run, goal_of = make_episode_runner(config)
    # Each object's goal must be its own demonstration (the oracle rule's fallback, another
    # object of the task, would measure the wrong bottleneck image).
    from rarbot.sim.catalog import resolve_objects

    goals: dict[str, tuple[str, np.ndarray | None]] = {}
    for spec in resolve_objects(config.objects, catalog_seed):
        name = spec.name
        goal = goal_of(spec)
        if buf.entry(goal).object_id != name:
            raise ValueError(
                f"{buffer}: the runtime's memory holds no demonstration of {name} (its oracle "
                f"goal would be {goal} of {buf.entry(goal).object_id}); expected the object's "
                "own demonstration with the encoder's features"
            )
        goals[name] = (goal, demo_bottleneck_in_object(buf.load(goal, observations=False)))
    results: list[TrialResult] = []

    def run_and_measure(robot, index, episode_seed, spec):
        record = run(robot, index, episode_seed, spec)
        results.append(measure_trial(record, robot, *goals[spec.name]))
        return record

    rows = run_protocol(
        config,
        records_path=Path(records_path) if records_path else None,
        progress=progress,
        runner=(run_and_measure, goal_of),
    )
    for row, t in zip(rows, results, strict=True):  # the protocol's rows and the trials agree
        if (row["episode"], row["seed"], row["iterations"]) != (t.episode, t.seed, t.iterations):
            raise RuntimeError(f"evaluate_in_sim: trial {t} does not match protocol row {row}")
    manifest = json.loads((Path(model_dir) / C.MODEL_MANIFEST_NAME).read_text())
    out = {
        "model": manifest.get("name"),
        "backbone": manifest.get("backbone"),
        "weights_random": manifest.get("weights_random"),
        "goal": C.EVAL_GOAL_ORACLE,
        "trials_per_object": trials,
        "seed": seed,
        "max_iterations": max_iterations,
        "refine": bool(refine),
    }
    for s in splits:
        in_split = [t for t in results if t.split == s]
        if in_split:
            out[s] = summarise(in_split)
    per_object: dict[str, list[bool]] = {}
    for t in results:
        per_object.setdefault(t.object, []).append(t.success)
    out["per_object_success"] = {k: float(np.mean(v)) for k, v in per_object.items()}
    out["trials"] = [_trial_dict(t) for t in results]
    return out
