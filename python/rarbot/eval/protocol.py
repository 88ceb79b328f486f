"""The paper's evaluation protocol (Sec. IV) on the simulated catalog: every object of the chosen
split(s), N episodes each from reproducible placements, run by the C++ runtime."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from rarbot import constants as C
from rarbot.runtime import RuntimeSettings, load_runtime


@dataclass
class EvalConfig:
    buffer: Path
    align_model: Path
    encoder_model: Path
    method: str = C.EVAL_METHOD_RAR
    split: str = C.SPLIT_ALL
    objects: list[str] = field(default_factory=list)  # explicit names override split
    episodes: int = C.EVAL_EPISODES_PER_OBJECT
    seed: int = 0
    catalog_seed: int = 0
    # None: the C++ defaults, SimRobotConfig().workspace_margin and JudgedEpisodeOptions'
    # settle_s (physics after a completed episode before the task is judged)
    workspace_margin: float | None = None
    settle_s: float | None = None
    runtime: RuntimeSettings = field(default_factory=RuntimeSettings)

    def validate(self) -> None:
        if self.method != C.EVAL_METHOD_RAR:
            raise ValueError(
                f"EvalConfig.method: expected {C.EVAL_METHOD_RAR!r}, got {self.method!r}"
            )
        if self.split != C.SPLIT_ALL and self.split not in C.SPLITS:
            raise ValueError(
                f"EvalConfig.split: expected one of {(C.SPLIT_ALL, *C.SPLITS)}, got {self.split!r}"
            )
        if self.episodes < 1:
            raise ValueError(f"EvalConfig.episodes: expected >= 1, got {self.episodes}")


def episode_seed(base: int, index: int) -> int:
    """The scene seed of the run's `index`-th episode (rarbot-deploy uses the same formula)."""
    return base + 1000003 * index


def select_objects(catalog, split: str, names: list[str]):
    if names:
        return [catalog.get(n) for n in names]
    if split == C.SPLIT_ALL:
        return list(catalog.objects())
    return list(catalog.split(split))


def run_protocol(
    config: EvalConfig, records_path: Path | None = None, progress: bool = True
) -> list[dict]:
    """Runs every episode; returns one row per episode (also written as JSON lines if asked)."""
    from tqdm import tqdm

    from rarbot import _core

    config.validate()
    runtime = load_runtime(config.buffer, config.align_model, config.encoder_model, config.runtime)
    runtime.check_catalog_seed(config.catalog_seed)  # the scenes come from this catalog
    catalog = _core.Catalog.procedural(config.catalog_seed)
    specs = select_objects(catalog, config.split, config.objects)
    rows: list[dict] = []
    records = open(records_path, "w") if records_path else None
    bar = tqdm(total=len(specs) * config.episodes, disable=not progress, unit="ep")
    try:
        index = 0
        for spec in specs:
            world = _core.World(spec)
            robot_config = _core.SimRobotConfig()
            if config.workspace_margin is not None:
                robot_config.workspace_margin = config.workspace_margin
            robot = _core.SimRobot(world, config=robot_config)
            for _ in range(config.episodes):
                seed = episode_seed(config.seed, index)
                # C++: the scene reset from the seed, the workspace box from the robot, the
                # catalog's physical task predicate monitored after every command and after a
                # settle period (paper protocol).
                record = runtime.run_judged_episode(robot, index, seed, settle_s=config.settle_s)
                success = bool(record["extra"]["task_success"])
                if records:
                    records.write(json.dumps(record) + "\n")
                    records.flush()
                rows.append(
                    {
                        "episode": index,
                        "object": spec.name,
                        "class": spec.object_class,
                        "split": spec.split,
                        "task": spec.task,
                        "seed": seed,
                        "success": success,
                        "task_detail": record["extra"]["task_detail"],
                        "outcome": record["outcome"],
                        "reason": record["reason"],
                        "retrieved": record["retrieved"]["object"],
                        "similarity": record["retrieved"]["similarity"],
                        "iterations": len(record["iterations"]),
                    }
                )
                bar.set_postfix_str(f"{spec.name} {'ok' if success else record['outcome']}")
                bar.update(1)
                index += 1
                if record["outcome"] == "interrupted":
                    raise KeyboardInterrupt
    finally:
        bar.close()
        if records:
            records.close()
    return rows
