"""Closed-loop alignment (paper Algorithm 2 with the correct bottleneck observation): from a start
pose, repeatedly predict d^E = f_theta(o_live, o_b) and move by it, until ||d_xyz|| < gamma (5 mm)
or an iteration limit; then measure the true error to b^W.

The environment is any object with `observe() -> (rgb u8[H,W,3], depth f32[H,W])`, `pose() ->
(x, y, z, theta)` world and `move_to(pose4)`. SyntheticAlignEnv (rarbot.align.synthetic
renderer) is built in; the MuJoCo scene adapter belongs with rarbot.sim once its bindings exist.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from rarbot import _core
from rarbot import constants as C
from rarbot.align.frames import relative_labels, wrap_angle
from rarbot.align.symmetry import symmetric_error

# The runtime's alignment defaults (servo_loop.h), read from the C++ struct.
_ALIGN = _core.AlignConfig()


class AlignEnv(Protocol):
    def observe(self) -> tuple[np.ndarray, np.ndarray]: ...
    def pose(self) -> np.ndarray: ...
    def move_to(self, pose: np.ndarray) -> None: ...


def displacement_in_ee(p: np.ndarray, b: np.ndarray) -> np.ndarray:
    """d^E (geometry.h): R_z(theta_p)^T (b_xyz - p_xyz), wrap(theta_b - theta_p); one pose."""
    return relative_labels(np.asarray(p, float)[None], np.asarray(b, float)[None])[0]


def within_bar(trans_mm: float, rot_deg: float) -> bool:
    """The success bar: within the stop rule's 5 mm and 2 degrees."""
    return trans_mm < _ALIGN.stop_translation_m * 1000 and rot_deg < np.degrees(
        _ALIGN.stop_rotation_rad
    )


def apply_displacement(p: np.ndarray, d: np.ndarray) -> np.ndarray:
    c, s = np.cos(p[3]), np.sin(p[3])
    return np.array(
        [
            p[0] + c * d[0] - s * d[1],
            p[1] + s * d[0] + c * d[1],
            p[2] + d[2],
            wrap_angle(p[3] + d[3]),
        ]
    )


@dataclass
class TrialResult:
    iterations: int
    trans_mm: float  # to the nearest equivalent of b^W (b^W itself without symmetry)
    rot_deg: float
    success: bool  # within 5 mm and 2 degrees of it
    raw_trans_mm: float = float("nan")  # to b^W itself, whatever the object's symmetry
    raw_rot_deg: float = float("nan")
    # with registration refinement: how many steps it executed, how it ended, and the error
    # where the network had stopped (the same trial without the refinement)
    refine_steps: int = 0
    refinement: str = ""
    network_trans_mm: float = float("nan")
    network_rot_deg: float = float("nan")


Predictor = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def torchscript_predictor(module) -> Predictor:
    import torch

    def predict(rgb, depth, goal_rgb, goal_depth):
        with torch.no_grad():
            out = module(
                torch.from_numpy(rgb[None]),
                torch.from_numpy(depth[None]),
                torch.from_numpy(goal_rgb[None]),
                torch.from_numpy(goal_depth[None]),
            )
        return out[0].double().numpy()

    return predict


def align_closed_loop(
    predict: Predictor,
    env: AlignEnv,
    goal_rgb: np.ndarray,
    goal_depth: np.ndarray,
    bottleneck: np.ndarray,
    max_iterations: int = _ALIGN.max_iterations,
    stop_m: float = _ALIGN.stop_translation_m,
    stop_rad: float = _ALIGN.stop_rotation_rad,
    settle: int = _ALIGN.rotation_settle_iterations,
    gain: float = _ALIGN.gain,
    max_step_m: float = _ALIGN.max_step_m,
    max_step_rad: float = _ALIGN.max_step_rad,
    symmetry: int = 1,
    axis: np.ndarray | None = None,
    refine=None,
) -> TrialResult:
    """Moves and stops like the C++ servo loop (cpp/src/runtime/servo_loop.cc, ClipStep in
    safety.cc): executes gain * d with its translation clipped to max_step_m and its rotation
    to max_step_rad; stops once the prediction is within stop_m AND stop_rad, or within stop_m
    for `settle` iterations in a row (0: never), after making that last move; or after
    max_iterations. The error is measured to the equivalent of the
    bottleneck nearest to the final pose (rarbot.align.symmetry; object axis `axis` (x, y) in
    the world), which is the bottleneck itself when symmetry is 1.

    `refine`: a rarbot._core.RegistrationConfig; when enabled, after the network's stop (not
    after max_iterations), registration steps as the C++ ServoLoop::Refine takes them
    (refine_by_registration), within the same max_iterations."""
    it = 0
    translated_in_a_row = 0
    converged = False
    while it < max_iterations:
        rgb, depth = env.observe()
        d = predict(rgb, depth, goal_rgb, goal_depth)
        if not np.all(np.isfinite(d)):
            raise ValueError(f"alignment network returned non-finite displacement {d}")
        step = clip_step(gain * np.asarray(d, dtype=np.float64), max_step_m, max_step_rad)
        env.move_to(apply_displacement(env.pose(), step))
        it += 1
        translated = bool(np.linalg.norm(d[:3]) < stop_m)
        translated_in_a_row = translated_in_a_row + 1 if translated else 0
        settled = settle > 0 and translated_in_a_row >= settle
        if translated and (abs(d[3]) < stop_rad or settled):
            converged = True
            break
    network_err = symmetric_error(env.pose(), bottleneck, axis, symmetry)
    steps, how = 0, ""
    if refine is not None and refine.enabled and converged:
        steps, how = refine_by_registration(
            env,
            goal_rgb,
            goal_depth,
            refine,
            symmetry != 0,
            max_iterations - it,
            max_step_m,
            max_step_rad,
        )
    final = env.pose()
    raw = displacement_in_ee(final, bottleneck)
    err = symmetric_error(final, bottleneck, axis, symmetry)
    t = float(np.linalg.norm(err[:3]) * 1000)
    r = float(abs(np.degrees(err[3])))
    return TrialResult(
        it + steps,
        t,
        r,
        within_bar(t, r),
        float(np.linalg.norm(raw[:3]) * 1000),
        float(abs(np.degrees(raw[3]))),
        steps,
        how,
        float(np.linalg.norm(network_err[:3]) * 1000),
        float(abs(np.degrees(network_err[3]))),
    )


def clip_step(step: np.ndarray, max_step_m: float, max_step_rad: float) -> np.ndarray:
    """ClipStep (safety.cc): the translation scaled down to max_step_m, the turn clipped."""
    step = np.array(step, dtype=np.float64)
    n = float(np.linalg.norm(step[:3]))
    if n > max_step_m:
        step[:3] *= max_step_m / n
    step[3] = float(np.clip(step[3], -max_step_rad, max_step_rad))
    return step


def refine_by_registration(
    env: AlignEnv,
    goal_rgb: np.ndarray,
    goal_depth: np.ndarray,
    config,
    rotate: bool,
    budget: int,
    max_step_m: float = _ALIGN.max_step_m,
    max_step_rad: float = _ALIGN.max_step_rad,
) -> tuple[int, str]:
    """The C++ ServoLoop::Refine on `env`: register the live view to the goal
    (rarbot._core.register_to_goal, the runtime's own code), execute gain * d, until the
    registration is within its stop thresholds, is not trusted (the pose stays), would take the
    arm beyond the trust limits of where the network stopped, or config.max_iterations /
    `budget` steps. Returns (steps executed, how it ended)."""
    from rarbot import _core

    goal = _core.RgbdImage(goal_rgb, goal_depth)
    moved = np.zeros(4)  # the steps so far, in the yaw frame where the network stopped
    for k in range(config.max_iterations):
        if k >= budget:
            return k, "stopped at max_iterations"
        rgb, depth = env.observe()
        reg = _core.register_to_goal(_core.RgbdImage(rgb, depth), goal, config, rotate)
        if not reg.ok:
            return k, f"registration not trusted at step {k}: {reg.reason}"
        d = np.asarray(reg.displacement.to_numpy(), dtype=np.float64)
        if (
            np.linalg.norm(d[:3]) < config.stop_translation_m
            and abs(d[3]) < config.stop_rotation_rad
        ):
            return k, f"converged after {k} steps"
        step = clip_step(config.gain * d, max_step_m, max_step_rad)
        nxt = apply_displacement(moved, step)
        if (
            np.linalg.norm(nxt[:3]) > config.max_translation_m
            or abs(nxt[3]) > config.max_rotation_rad
        ):
            return k, (
                f"stopped at step {k}: the refinement would leave max_translation_m / "
                "max_rotation_rad of where the network stopped"
            )
        env.move_to(apply_displacement(env.pose(), step))
        moved = nxt
    return config.max_iterations, "stopped at refine.max_iterations"


def summarise(results: list[TrialResult]) -> dict:
    t = np.array([r.trans_mm for r in results])
    r = np.array([r.rot_deg for r in results])
    n = np.array([r.iterations for r in results])
    return {
        "trials": len(results),
        "success_rate": float(np.mean([x.success for x in results])),
        # within 5 mm whatever the yaw: rotationally symmetric objects (a plain can) show no yaw
        "success_translation_rate": float(np.mean(t < _ALIGN.stop_translation_m * 1000)),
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


class SyntheticAlignEnv:
    """The synthetic renderer as an environment: the image is a function of d^E(pose -> b)."""

    def __init__(self, bottleneck: np.ndarray, start: np.ndarray, size: int, seed: int = 0):
        from rarbot.align.synthetic import render

        self._render = render
        self.b = np.asarray(bottleneck, float)
        self.p = np.asarray(start, float)
        self.size = size
        self.seed = seed
        self.steps = 0

    def observe(self):
        self.steps += 1
        return self._render(displacement_in_ee(self.p, self.b), self.size, self.seed + self.steps)

    def pose(self):
        return self.p.copy()

    def move_to(self, pose):
        self.p = np.asarray(pose, float)


class SimAlignEnv:
    """A rarbot._core.SimRobot as an alignment environment (moves through the controller)."""

    def __init__(self, robot):
        from rarbot import _core

        self._core = _core
        self.robot = robot
        self.failures: list[str] = []

    def observe(self):
        return self.robot.observe_arrays()

    def pose(self) -> np.ndarray:
        return np.asarray(self.robot.ee_pose().to_numpy(), dtype=np.float64)

    def move_to(self, pose: np.ndarray) -> None:
        r = self.robot.move_to(self._core.Pose4.from_numpy(np.asarray(pose, dtype=np.float64)))
        if not r.ok:
            self.failures.append(r.reason)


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


def evaluate_in_sim(
    model_dir: str,
    buffer: str,
    splits: tuple[str, ...] = ("train", "intra"),
    trials: int = 10,
    seed: int = 1000,
    max_iterations: int = _ALIGN.max_iterations,
    progress: bool = True,
    objects: tuple[str, ...] | None = None,
    refine: bool = False,
) -> dict:
    """Algorithm 2 with the demonstration's own bottleneck observation o_b: for each demonstration
    of the buffer in `splits`, `trials` fresh object placements (seeds unseen in collection), the
    arm starting at the world's start pose (70 cm above the table). `objects`: only the
    demonstrations of these object ids or classes (None: all). `refine`: registration
    refinement after the network's stop, with the runtime's default RegistrationConfig."""
    from tqdm import tqdm

    from rarbot import _core
    from rarbot.align.export import load_exported
    from rarbot.buffer import MemoryBuffer
    from rarbot.sim.world import bottleneck_world_pose, make_robot

    module, manifest = load_exported(model_dir)
    predict = torchscript_predictor(module)
    refine_config = _core.RegistrationConfig()  # the runtime's defaults
    refine_config.enabled = refine
    buf = MemoryBuffer.open(buffer)
    per_split: dict[str, list[TrialResult]] = {s: [] for s in splits}
    per_object: dict[str, list[TrialResult]] = {}
    records: list[dict] = []
    entries = [e for e in buf.entries if e.split in splits]
    if objects:
        entries = [e for e in entries if e.object_id in objects or e.object_class in objects]
    if not entries:
        raise ValueError(
            f"{buffer}: no demonstrations with split in {splits}"
            + (f" and object id or class in {objects}" if objects else "")
        )
    bar = tqdm(total=len(entries) * trials, desc="align in sim", disable=not progress)
    for e in entries:
        demo = buf.load(e.name, observations=False)
        b_obj = demo_bottleneck_in_object(demo)
        for k in range(trials):
            robot = make_robot(e.object_id, seed + k)
            obj = np.asarray(robot.world.object_pose().to_numpy(), dtype=np.float64)
            if b_obj is None:
                b = np.asarray(bottleneck_world_pose(robot.world).to_numpy(), dtype=np.float64)
            else:
                b = apply_displacement(obj, b_obj)
            env = SimAlignEnv(robot)
            # the simulated object itself says which bottlenecks are equivalent (its spec), so
            # buffers collected before demonstrations recorded the symmetry are measured alike
            axis = obj[:2]
            order = robot.world.object.rotational_symmetry
            res = align_closed_loop(
                predict,
                env,
                demo.bottleneck_rgb,
                demo.bottleneck_depth,
                b,
                max_iterations,
                symmetry=order,
                axis=axis,
                refine=refine_config,
            )
            per_split[e.split].append(res)
            per_object.setdefault(e.object_id, []).append(res)
            records.append(
                {
                    "object": e.object_id,
                    "split": e.split,
                    "seed": seed + k,
                    "symmetry": int(order),
                    **{
                        f: round(float(v), 3)
                        for f, v in vars(res).items()
                        if f not in ("success", "refinement")
                    },
                    "success": bool(res.success),
                    "refinement": res.refinement,
                }
            )
            bar.update(1)
    bar.close()
    out = {
        "model": manifest.get("name"),
        "backbone": manifest.get("backbone"),
        "weights_random": manifest.get("weights_random"),
        "trials_per_demo": trials,
        "refine": bool(refine),
    }
    for s, res in per_split.items():
        if res:
            out[s] = summarise(res)
    out["per_object_success"] = {
        k: float(np.mean([r.success for r in v])) for k, v in per_object.items()
    }
    out["trials"] = records
    return out
