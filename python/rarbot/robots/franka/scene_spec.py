"""What the FR3 scene process needs from rarbot, computed in a rarbot process: the catalog or
user object's MJCF fragments, the table, the wrist camera, the start pose, the workspace and
the object placements rarbot's own simulator draws for seeds 0..N-1 (so episode k of the FR3
scene places the object where episode k of ``rarbot robot serve --driver sim`` does).

The scene process itself never imports rarbot (franky-sim's MuJoCo and the one ``_core``
links must not meet in one process): this module writes a JSON file that it reads."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

# The FR3's base in rarbot's world (table top z = 0, table centred on the origin), metres.
# x: the base stands 0.55 m behind the table centre (the table's half extent is 0.24 m, so the
# base clears its edge); z: on a 0.13 m pedestal, so that franky-sim's home configuration puts
# rarbot's end-effector origin (0.05 m above the TCP, see FrankaGeometry) near the start
# height 0.70 m and the lowest grasps (TCP at the table) stay 0.13 m below the base, well
# inside the arm's reach.
DEFAULT_BASE_IN_WORLD = (-0.55, 0.0, 0.13, 0.0)
DEFAULT_PLACEMENT_SEEDS = 200
GRASP_TASKS = ("grasp",)


@dataclass
class SceneSpec:
    """The JSON the scene process reads (``rarbot robot franka-sim`` writes it)."""

    object_name: str
    object_task: str
    object_split: str
    mjcf_body: str
    mjcf_assets: str
    free_joint: bool
    table_half_x: float
    table_half_y: float
    table_height: float
    camera_height: int
    camera_width: int
    camera_fovy_deg: float
    camera_offset_in_e: tuple[float, float, float]
    start_pose: tuple[float, float, float, float]
    workspace_min: tuple[float, float, float]
    workspace_max: tuple[float, float, float]
    settle_time_s: float
    base_in_world: tuple[float, float, float, float] = DEFAULT_BASE_IN_WORLD
    # placements[seed] = (x, y, theta) of the object frame on the table, from rarbot's World.
    placements: list[tuple[float, float, float]] = field(default_factory=list)
    lift_height_m: float = 0.10
    hold_time_s: float = 2.0
    # Placements of further seeds (str(seed) -> (x, y, theta)), also from rarbot's World: the
    # episode seeds of a deployment (base + 1000003 k) lie far past `placements`.
    seed_placements: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    # The object's bottleneck (x, y, z, yaw in the object frame) and its grasp (the catalog's
    # grasp_x, grasp_y, grasp_z, grasp_yaw, lift_height, hold_time): the scripted hand's plan.
    bottleneck_in_object: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    grasp: dict[str, float] = field(default_factory=dict)

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=1)


def build_scene_spec(
    object_name_or_spec: str,
    catalog_seed: int = 0,
    placement_seeds: int = DEFAULT_PLACEMENT_SEEDS,
    base_in_world: tuple[float, float, float, float] = DEFAULT_BASE_IN_WORLD,
    extra_seeds: tuple[int, ...] = (),
) -> SceneSpec:
    """The scene of `object_name_or_spec` (a catalog name or a user spec .json). Raises
    ValueError naming the object when its task is not a grasp (the FR3 scene judges grasps
    only: a pour needs the particles and the held object in the hand, and the others their
    task's predicate over the scene's state)."""
    from rarbot import _core

    if object_name_or_spec.endswith(".json"):
        spec = _core.load_user_object(object_name_or_spec)
    else:
        spec = _core.catalog_object(object_name_or_spec, catalog_seed)
    if spec.task not in GRASP_TASKS:
        raise ValueError(
            f"object {spec.name!r} has task {spec.task!r}: the FR3 scene judges {GRASP_TASKS} "
            f"only (pick a grasp object, e.g. can_train_0, cup_train_0, box_train_0)"
        )
    if spec.held_body or spec.mjcf_world:
        raise ValueError(
            f"object {spec.name!r}: held_body / mjcf_world are not supported by the FR3 scene "
            f"(expected a single object body)"
        )
    world = _core.World(spec, _core.WorldConfig(), catalog_seed)
    config = world.config
    start = world.start_pose()
    lo, hi = world.workspace()
    hx, hy = world.table_half_extents
    placements = []
    for seed in range(placement_seeds):
        p = world.reset(seed)
        placements.append((float(p.x), float(p.y), float(p.theta)))
    seed_placements = {}
    for seed in extra_seeds:
        p = world.reset(int(seed))
        seed_placements[str(int(seed))] = (float(p.x), float(p.y), float(p.theta))
    params = dict(spec.params)
    grasp_keys = ("grasp_x", "grasp_y", "grasp_z", "grasp_yaw", "lift_height", "hold_time")
    b = spec.bottleneck_in_object
    offset = [float(v) for v in config.wrist_camera_offset]
    return SceneSpec(
        object_name=spec.name,
        object_task=spec.task,
        object_split=spec.split,
        mjcf_body=spec.mjcf_body,
        mjcf_assets=spec.mjcf_assets,
        free_joint=bool(spec.free_joint),
        table_half_x=float(hx),
        table_half_y=float(hy),
        table_height=float(world.table_height),
        camera_height=int(config.wrist_camera.height),
        camera_width=int(config.wrist_camera.width),
        camera_fovy_deg=float(config.wrist_camera.fovy_deg),
        camera_offset_in_e=(offset[0], offset[1], offset[2]),
        start_pose=(float(start.x), float(start.y), float(start.z), float(start.theta)),
        workspace_min=tuple(float(v) for v in lo),  # type: ignore[arg-type]
        workspace_max=tuple(float(v) for v in hi),  # type: ignore[arg-type]
        settle_time_s=float(config.settle_time),
        base_in_world=base_in_world,
        placements=placements,
        seed_placements=seed_placements,
        bottleneck_in_object=(float(b.x), float(b.y), float(b.z), float(b.theta)),
        grasp={k: float(params[k]) for k in grasp_keys if k in params},
    )


def write_scene_spec(spec: SceneSpec, path: Path) -> None:
    path.write_text(spec.to_json())


def load_scene_spec(path: Path) -> dict[str, Any]:
    """The JSON as a dict (the scene process reads it with json alone)."""
    data = json.loads(Path(path).read_text())
    for key in ("object_name", "mjcf_body", "start_pose", "base_in_world"):
        if key not in data:
            raise ValueError(f"{path}: {key}: missing (expected a SceneSpec written by rarbot)")
    if not all(math.isfinite(v) for v in data["base_in_world"]):
        raise ValueError(f"{path}: base_in_world: expected 4 finite numbers")
    return data
