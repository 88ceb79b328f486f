"""Algorithm 1 by real motion, on any robot: ``rarbot collect --robot R --memory DIR --demo NAME``.

From the taught bottleneck b^W the arm moves to each sampled pose p_i (rarbot's pose sampler,
``_core.sample_collection_poses``), lets the arm settle, observes, and labels the observation
with the pose *measured* after capture, d^E_i = displacement_in_end_effector(p_i measured, b^W):
a real arm stops near, not at, its target. Every `chunk` observations are written to
``<memory>/staging/<NAME>/chunk_*.npz`` (atomically), so a crash or Ctrl-C loses at most the
chunk in progress and ``--resume`` continues from the next pose of the same plan. Every
`check_every` poses the arm goes back to b^W and registers the live view against the taught one
(the runtime's registration): an object that moved beyond the threshold stops the collection
with a message, since every later label would be wrong. At the end the arm returns to b^W and
the taught demonstration is replaced in the memory (one manifest write) by the same
demonstration with the collected observations.

The sampling region comes from the driver's Info (workspace box, camera model) and the taught
bottleneck's depth image (the viewed surface lies the median centre depth below the camera),
so no calibration beyond what the driver states is needed; the yaws stay within the turn the
driver states it reaches (RobotInfo.max_yaw_turn: a Franka's last joint)."""

from __future__ import annotations

import json
import math
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rarbot import _core
from rarbot import constants as C
from rarbot.buffer.atomic import atomic_path
from rarbot.teach.session import ATTRS_CAMERA, ATTRS_COLLECTION, TeachError, find_demo

PLAN_NAME = "plan.json"
CHUNK_PREFIX = "chunk_"


class CollectError(RuntimeError):
    """Collection cannot go on; staged chunks are kept for --resume."""


class ObjectMoved(CollectError):
    """The bottleneck view no longer matches the taught one."""


@dataclass(frozen=True)
class CollectConfig:
    observations: int = 1000  # I
    seed: int = 0  # the visited poses
    chunk: int = 50  # observations per staged file (lost at most on a crash)
    settle_s: float = 0.2  # still time after each motion before observing
    check_every: int = 100  # poses between returns to b^W to check the object (0: end only)
    moved_threshold_m: float = 0.01  # the registered bottleneck view may shift this much
    moved_threshold_deg: float = 5.0
    # Unreachable poses are skipped; more than this many stops the collection. None: a quarter
    # of the observations, at least 50 (failed_budget): the FR3 skips 12-20 % of the planned
    # poses at its reach, so a fixed 50 stopped every FR3 collection of a few hundred or more.
    max_failed_moves: int | None = None
    near_sigma_xy: float = 0.04  # PoseSampler: spread of the near poses (m), --radius
    max_height: float = 0.70  # PoseSampler: far poses up to this above the viewed surface (m)
    near_fraction: float = 0.5
    # Travel sideways no lower than the bottleneck (up, across, down): a straight line between
    # two low poses can sweep the hand, or an object it holds, through the object (measured:
    # a held cup knocked the mug 37 mm within 250 poses of the pour scene).
    safe_transit: bool = True

    def validate(self) -> CollectConfig:
        def need(ok: bool, field_: str, expected: str, got: Any) -> None:
            if not ok:
                raise ValueError(f"collect: {field_}: expected {expected}, got {got!r}")

        need(self.observations >= 1, "observations", ">= 1", self.observations)
        need(self.chunk >= 1, "chunk", ">= 1", self.chunk)
        need(self.settle_s >= 0, "settle_s", ">= 0 s", self.settle_s)
        need(self.check_every >= 0, "check_every", ">= 0", self.check_every)
        need(
            self.max_failed_moves is None or self.max_failed_moves >= 0,
            "max_failed_moves",
            ">= 0 or None",
            self.max_failed_moves,
        )
        need(self.near_sigma_xy > 0, "near_sigma_xy (--radius)", "> 0 m", self.near_sigma_xy)
        need(self.max_height > 0, "max_height", "> 0 m", self.max_height)
        need(0 <= self.near_fraction <= 1, "near_fraction", "in [0, 1]", self.near_fraction)
        return self

    @property
    def failed_budget(self) -> int:
        """How many unreachable poses a collection may skip before it stops."""
        if self.max_failed_moves is not None:
            return self.max_failed_moves
        return max(50, -(-self.observations // 4))

    def sampler(self, info: Any = None) -> Any:
        """The pose sampler; with the driver's Info, within the yaw turn it states it reaches
        (RobotInfo.max_yaw_turn, e.g. a Franka's last joint): poses it would refuse are not
        drawn, instead of being skipped against max_failed_moves."""
        s = _core.PoseSampler()
        s.near_sigma_xy = self.near_sigma_xy
        s.max_height = self.max_height
        s.near_fraction = self.near_fraction
        if info is not None:
            try:
                s = _core.limit_to_robot(s, info)
            except ValueError as exc:
                raise CollectError(str(exc)) from exc
        return s


@dataclass
class CollectReport:
    demo: str  # the memory's new name of the demonstration
    object_id: str
    observations: int
    skipped: int
    resumed_from: int  # observations already staged when this run started
    seconds: float  # this run's wall time
    observations_per_second: float
    max_settle_error_mm: float  # measured vs commanded pose, largest
    checks: list[dict] = field(default_factory=list)  # object-moved checks


def _pose(p: Any) -> list[float]:
    return [p.x, p.y, p.z, p.theta]


def sampling_region(
    info: Any, bottleneck_pose: Any, bottleneck_depth: np.ndarray, camera: Any, max_height: float
) -> Any:
    """The region the poses are drawn in, from the driver's Info and the taught view."""
    if info.workspace_min is None or info.workspace_max is None:
        raise CollectError(
            f"driver '{info.driver}' states no workspace box: collection needs one to know "
            "where the arm may go (serve the driver with its workspace)"
        )
    if camera is None:
        raise CollectError(
            f"driver '{info.driver}' states no camera model: collection needs the field of "
            "view to keep the object in sight (give the driver its camera intrinsics)"
        )
    lo, hi = info.workspace_min, info.workspace_max
    h, w = bottleneck_depth.shape
    centre = bottleneck_depth[h * 2 // 5 : h * 3 // 5, w * 2 // 5 : w * 3 // 5]
    centre = centre[np.isfinite(centre) & (centre > 0)]
    if centre.size == 0:
        raise CollectError("the taught bottleneck view has no valid depth at its centre")
    surface_z = bottleneck_pose.z - float(np.median(centre))
    r = _core.SamplingRegion()
    r.x_min, r.x_max = float(lo[0]), float(hi[0])
    r.y_min, r.y_max = float(lo[1]), float(hi[1])
    r.z_max = min(float(hi[2]), surface_z + max_height)
    r.camera_in_yaw_frame = np.array([camera.offset_x_m, camera.offset_y_m, 0.0])
    r.tan_half_fovy = (camera.height / 2.0) / camera.fy
    r.view_surface_z = surface_z
    return r


def _camera_of(info: Any, attributes: dict) -> Any:
    if info.camera is not None:
        return info.camera
    cam = attributes.get(ATTRS_CAMERA)
    if cam:
        return _core.CameraModel(**cam)
    return None


class _Staging:
    """<memory>/staging/<object>/: the plan and the chunks of one collection."""

    def __init__(self, memory: Path, object_id: str) -> None:
        self.dir = memory / C.STAGING_DIR / object_id

    @property
    def plan_path(self) -> Path:
        return self.dir / PLAN_NAME

    def exists(self) -> bool:
        return self.plan_path.exists()

    def read_plan(self) -> dict:
        try:
            return json.loads(self.plan_path.read_text())
        except (OSError, ValueError) as exc:
            raise CollectError(f"{self.plan_path}: unreadable collection plan ({exc})") from exc

    def write_plan(self, plan: dict) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        with atomic_path(self.plan_path) as tmp:
            tmp.write_text(json.dumps(plan, indent=1))

    def chunks(self) -> list[Path]:
        return sorted(self.dir.glob(f"{CHUNK_PREFIX}*.npz"))

    def write_chunk(self, first: int, arrays: dict) -> Path:
        final = self.dir / f"{CHUNK_PREFIX}{first:06d}.npz"
        with atomic_path(final) as tmp:
            with open(tmp, "wb") as f:
                np.savez(f, **arrays)
        return final

    def load(self) -> tuple[dict, int]:
        """Every staged observation (arrays concatenated in plan order) and the next plan index.
        Refuses overlapping chunks (a duplicate) naming the files."""
        parts: dict[str, list] = {}
        next_index = 0
        seen: dict[int, Path] = {}
        for path in self.chunks():
            try:
                with np.load(path) as z:
                    data = {k: z[k] for k in z.files}
            except (OSError, ValueError) as exc:
                raise CollectError(
                    f"{path}: unreadable chunk ({exc}); delete it to redo it"
                ) from exc
            for i in data["index"].tolist():
                if i in seen:
                    raise CollectError(f"{path}: pose {i} is also in {seen[i]} (a duplicate)")
                seen[i] = path
            for k, v in data.items():
                parts.setdefault(k, []).append(v)
            next_index = max(next_index, int(data["end"]))
        merged = {k: np.concatenate([np.atleast_1d(a) for a in v]) for k, v in parts.items()}
        if merged:
            order = np.argsort(merged["index"], kind="stable")
            for k in ("index", "rgb", "depth", "pose", "commanded", "label"):
                merged[k] = merged[k][order]
        return merged, next_index

    def remove(self) -> None:
        shutil.rmtree(self.dir, ignore_errors=True)
        try:
            self.dir.parent.rmdir()  # staging/ itself when empty
        except OSError:
            pass


def _transit(robot: Any, target: Any, b: Any) -> Any:
    """Up to the bottleneck's height (if lower), across, then down to `target`."""
    here = robot.ee_pose()
    clear = max(b.z, here.z, target.z)
    for via in (
        _core.Pose4(here.x, here.y, clear, here.theta),
        _core.Pose4(target.x, target.y, clear, target.theta),
    ):
        if abs(via.z - here.z) > 1e-3 or math.dist((via.x, via.y), (here.x, here.y)) > 1e-3:
            r = robot.move_to(via)
            if not r.ok:
                return r
            here = via
    return robot.move_to(target)


def _settle(robot: Any, seconds: float) -> None:
    if seconds > 0:
        r = robot.apply_twist(_core.Twist(), seconds)
        if not r.ok:
            raise CollectError(f"holding still for {seconds} s failed: {r.reason}")


def _check_object(
    robot: Any, b: Any, goal: Any, config: CollectConfig, where: str, rotate: bool = True
) -> dict:
    """Back to b^W, register the live view to the taught one; raises ObjectMoved. rotate=False
    for a continuously symmetric object, whose view says nothing about its rotation."""
    r = robot.move_to(b)
    if not r.ok:
        raise CollectError(f"{where}: moving back to the bottleneck failed: {r.reason}")
    _settle(robot, config.settle_s)
    live = robot.observe()
    reg = _core.register_to_goal(live, goal, rotate=rotate)
    d = reg.displacement
    shift = math.hypot(d.x, d.y)
    check = {
        "where": where,
        "ok": bool(reg.ok),
        "shift_mm": shift * 1000,
        "dz_mm": d.z * 1000,
        "rotation_deg": math.degrees(d.theta),
        "correlation": reg.correlation,
        "reason": reg.reason,
    }
    limits = f"limits {config.moved_threshold_m * 1000:.0f} mm / {config.moved_threshold_deg} deg"
    advice = (
        "Put the object back where it was taught and run again with --resume, or teach it again."
    )
    if not reg.ok:
        why = (reg.reason or "no match").splitlines()[0][:160]
        raise ObjectMoved(
            f"{where}: the object seems to have moved: the bottleneck view no longer matches the "
            f"taught one (registration failed: {why}; correlation {reg.correlation:.2f}). {advice}"
        )
    turned = rotate and abs(math.degrees(d.theta)) > config.moved_threshold_deg
    if shift > config.moved_threshold_m or turned:
        raise ObjectMoved(
            f"{where}: the object seems to have moved: the bottleneck view is "
            f"{shift * 1000:.1f} mm / {math.degrees(d.theta):.1f} deg off the taught one "
            f"({limits}; correlation {reg.correlation:.2f}). {advice}"
        )
    return check


def collect_by_motion(
    robot: Any,
    memory_dir: str | Path,
    demo: str,
    config: CollectConfig,
    resume: bool = False,
    restart: bool = False,
    progress: Callable[[int, int], None] | None = None,
    stop_after: int | None = None,
) -> CollectReport:
    """Collects `config.observations` for the taught demonstration `demo` (a demo name or an
    object name) and replaces it in the memory. stop_after: stop (as if interrupted) once this
    many observations are staged (tests)."""
    config.validate()
    memory = Path(memory_dir)
    if not (memory / C.MANIFEST_NAME).exists():
        raise CollectError(f"{memory}: no memory here (teach a demonstration first)")
    buffer = _core.MemoryBuffer.open(memory)
    try:
        name = find_demo(buffer, demo)
    except TeachError as exc:
        raise CollectError(str(exc)) from exc
    if name is None:
        known = sorted({e["object_id"] for e in buffer.entries})
        raise CollectError(f"{memory}: no demonstration '{demo}' (taught: {known})")
    taught = buffer.load(name, observations=False)
    object_id = taught.object_id
    staging = _Staging(memory, object_id)
    info = robot.info()
    b = _core.Pose4(*[float(v) for v in taught.bottleneck_pose])
    goal = _core.RgbdImage(taught.bottleneck_rgb, taught.bottleneck_depth)
    rotate = int(taught.attributes.get(C.ATTRS_ROTATIONAL_SYMMETRY, 1)) != 0

    sampler = config.sampler(info)
    plan_key = {
        "observations": config.observations,
        "seed": config.seed,
        "sampler": {
            "near_sigma_xy": config.near_sigma_xy,
            "max_height": config.max_height,
            "near_fraction": config.near_fraction,
        },
        "bottleneck": _pose(b),
    }
    if sampler.max_yaw_turn > 0:
        # Only when the driver states one: a plan staged before drivers stated it still
        # resumes on a driver that does not.
        plan_key["sampler"]["max_yaw_turn"] = sampler.max_yaw_turn
    if staging.exists() and restart:
        staging.remove()
    if staging.exists():
        plan = staging.read_plan()
        if not resume:
            staged, _ = staging.load()
            raise CollectError(
                f"{staging.dir}: a collection of '{object_id}' was interrupted with "
                f"{len(staged.get('index', []))} of {plan['observations']} observations staged; "
                "--resume to continue it or --restart to discard it"
            )
        if plan["key"] != plan_key:
            raise CollectError(
                f"{staging.plan_path}: the staged collection was planned with {plan['key']}, this "
                f"run asks for {plan_key}; --restart to discard the staged one"
            )
        poses = [_core.Pose4(*p) for p in plan["poses"]]
    else:
        region = sampling_region(
            info, b, taught.bottleneck_depth, _camera_of(info, taught.attributes), config.max_height
        )
        # Extra poses stand in for those the arm cannot reach.
        poses = _core.sample_collection_poses(
            region, b, config.observations + config.failed_budget, config.seed, sampler
        )
        plan = {
            "key": plan_key,
            "observations": config.observations,
            "demo": name,
            "object_id": object_id,
            "driver": info.driver,
            "region": {
                k: getattr(region, k)
                for k in (
                    "x_min",
                    "x_max",
                    "y_min",
                    "y_max",
                    "z_max",
                    "tan_half_fovy",
                    "view_surface_z",
                )
            },
            "poses": [_pose(p) for p in poses],
        }
        staging.write_plan(plan)

    staged, next_index = staging.load()
    done = len(staged.get("index", []))
    skipped = int(sum(np.size(s) for s in [staged.get("skipped", np.zeros(0))]))
    resumed_from = done
    if progress:
        progress(done, config.observations)
    t0 = time.monotonic()
    buf: dict[str, list] = {k: [] for k in ("index", "rgb", "depth", "pose", "commanded", "label")}
    buf_skipped: list[int] = []
    first = next_index
    max_err = 0.0
    checks: list[dict] = []

    def flush(end: int) -> None:
        nonlocal first
        if not buf["index"] and not buf_skipped:
            return
        arrays = {
            "index": np.asarray(buf["index"], dtype=np.int64),
            "rgb": np.stack(buf["rgb"]) if buf["rgb"] else np.zeros((0, *goal_shape, 3), np.uint8),
            "depth": np.stack(buf["depth"])
            if buf["depth"]
            else np.zeros((0, *goal_shape), np.float32),
            "pose": np.asarray(buf["pose"], dtype=np.float64).reshape(-1, 4),
            "commanded": np.asarray(buf["commanded"], dtype=np.float64).reshape(-1, 4),
            "label": np.asarray(buf["label"], dtype=np.float64).reshape(-1, 4),
            "skipped": np.asarray(buf_skipped, dtype=np.int64),
            "end": np.asarray(end, dtype=np.int64),
        }
        staging.write_chunk(first, arrays)
        for v in buf.values():
            v.clear()
        buf_skipped.clear()
        first = end

    goal_shape = taught.bottleneck_depth.shape
    i = next_index
    try:
        while done < config.observations:
            if stop_after is not None and done >= stop_after:
                flush(i)
                raise KeyboardInterrupt("stop_after")
            if i >= len(poses):
                raise CollectError(
                    f"more than {config.failed_budget} poses were unreachable ({skipped} "
                    f"skipped); {done} of {config.observations} observations collected (raise "
                    f"--max-failed-moves, or lower --max-height / --radius to stay in reach)"
                )
            target = poses[i]
            r = _transit(robot, target, b) if config.safe_transit else robot.move_to(target)
            if r.timed_out:
                raise CollectError(f"pose {i}: the robot did not answer: {r.reason}")
            if not r.ok:
                skipped += 1
                buf_skipped.append(i)
                i += 1
                continue
            _settle(robot, config.settle_s)
            image = robot.observe()
            _core.check_observation(image, f"observation at pose {i}")
            measured = robot.ee_pose()
            label = _core.displacement_in_end_effector(measured, b)
            max_err = max(max_err, math.dist(_pose(measured)[:3], _pose(target)[:3]))
            buf["index"].append(i)
            buf["rgb"].append(np.asarray(image.rgb, dtype=np.uint8))
            buf["depth"].append(np.asarray(image.depth, dtype=np.float32))
            buf["pose"].append(_pose(measured))
            buf["commanded"].append(_pose(target))
            buf["label"].append(_pose(label))
            done += 1
            i += 1
            if progress:
                progress(done, config.observations)
            if len(buf["index"]) >= config.chunk:
                flush(i)
            if config.check_every and done % config.check_every == 0 and done < config.observations:
                flush(i)
                checks.append(
                    _check_object(robot, b, goal, config, f"after {done} observations", rotate)
                )
        flush(i)
        checks.append(_check_object(robot, b, goal, config, "at the end", rotate))
    except BaseException:
        try:
            flush(i)  # what was observed is kept for --resume
        finally:
            robot.stop()
        raise

    staged, _ = staging.load()
    n = len(staged["index"])
    if n != config.observations:
        raise CollectError(
            f"{staging.dir}: {n} observations staged, expected {config.observations}"
        )
    from rarbot.buffer import Demonstration

    seconds = time.monotonic() - t0
    attrs = dict(taught.attributes)
    attrs[ATTRS_COLLECTION] = {
        "method": "real motion (move_to, settle, observe, label from the measured pose)",
        "driver": info.driver,
        "observations": n,
        "seed": config.seed,
        "skipped_poses": skipped,
        "settle_s": config.settle_s,
        "max_settle_error_mm": max_err * 1000,
        "object_checks": checks,
    }
    full = Demonstration(
        object_id=taught.object_id,
        object_class=taught.object_class,
        task=taught.task,
        split=taught.split,
        bottleneck_pose=np.asarray(taught.bottleneck_pose, dtype=np.float64),
        bottleneck_rgb=taught.bottleneck_rgb,
        bottleneck_depth=taught.bottleneck_depth,
        obs_rgb=np.ascontiguousarray(staged["rgb"]),
        obs_depth=np.ascontiguousarray(staged["depth"]),
        obs_pose=np.ascontiguousarray(staged["pose"]),
        obs_label=np.ascontiguousarray(staged["label"]),
        traj_twist=taught.traj_twist,
        traj_gripper=taught.traj_gripper,
        dt=taught.dt,
        attributes=attrs,
    ).validate()
    new_name = buffer.replace(name, full)
    staging.remove()
    return CollectReport(
        demo=new_name,
        object_id=object_id,
        observations=n,
        skipped=skipped,
        resumed_from=resumed_from,
        seconds=seconds,
        observations_per_second=(n - resumed_from) / max(seconds, 1e-9),
        max_settle_error_mm=max_err * 1000,
        checks=checks,
    )


def report_dict(report: CollectReport) -> dict:
    return asdict(report)
