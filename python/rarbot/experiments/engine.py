"""Runs an experiment's episodes: every (variant, test object) is a shard of N episodes, run by
the C++ runtime through `rarbot.eval.protocol` in worker processes, locally or on Ray.

- Seeds: episode e of the object at rank r of a variant's test list has the scene seed
  `episode_seed(episode_seed(1000 + seed, r * N), e)` (rarbot-deploy's formula, applied to the
  shard's base; the 1000 keeps test placements apart from the collection's), whatever worker
  runs it: results do not depend on how the shards are spread.
- Records: the driver process appends each finished shard's rows to `episodes.jsonl` at once,
  so an interrupted run loses at most the shards in flight and a rerun skips every shard
  already recorded.
- Workers: rarbot.eval.parallel's (here, a local pool of `workers` processes, or Ray actors with
  `ray_address`). Each worker loads a variant's memory and models once and keeps them for the
  variant's next shards."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path

from rarbot.eval.parallel import execute
from rarbot.eval.resume import append_lines

EPISODES_FILE = "episodes.jsonl"
TEST_SEED_OFFSET = 1000


@dataclass(frozen=True)
class Variant:
    """One configuration of one method, evaluated on its test objects."""

    label: str  # the figure's and table's name, e.g. "vinn (k=5)"
    method: str  # experiments.config.METHODS
    demos: int  # demonstrations per training object it learnt from
    seed: int
    buffer: str
    align_model: str = ""
    encoder_model: str = ""
    policy_model: str = ""
    vinn_k: int = 5
    task: str = ""  # replay-vs-policy: the task trained and tested in isolation
    objects: tuple[str, ...] = ()
    episodes: int = 10
    max_policy_steps: int = 400

    def key(self) -> tuple:
        return (self.label, self.demos, self.seed, self.task)


@dataclass(frozen=True)
class Shard:
    variant: Variant
    object: str
    rank: int  # the object's position in the variant's test list (its seeds)

    def key(self) -> tuple:
        return (*self.variant.key(), self.object)


def shards_of(variants: Iterable[Variant]) -> list[Shard]:
    return [Shard(v, obj, r) for v in variants for r, obj in enumerate(v.objects)]


def row_key(row: dict) -> tuple:
    return (row["label"], row["demos"], row["seed"], row["trained_task"], row["object"])


def read_rows(path: Path) -> list[dict]:
    """The recorded rows; a line cut short by a kill is dropped (its shard reruns)."""
    if not path.exists():
        return []
    rows = []
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return rows


def pending(shards: list[Shard], rows: list[dict]) -> list[Shard]:
    """Shards without all their episodes recorded (a shard's rows are written together)."""
    counts: dict[tuple, int] = {}
    for r in rows:
        counts[row_key(r)] = counts.get(row_key(r), 0) + 1
    return [s for s in shards if counts.get(s.key(), 0) < s.variant.episodes]


# ---- the worker side ----


def _eval_config(v: Variant, obj: str, rank: int):
    from rarbot.eval.protocol import EvalConfig, episode_seed

    method = "rar" if v.method == "replay-oracle" else v.method
    opt = lambda p: Path(p) if p else None  # noqa: E731
    cfg = EvalConfig(
        buffer=Path(v.buffer),
        align_model=opt(v.align_model),
        encoder_model=opt(v.encoder_model),
        method=method,
        policy_model=opt(v.policy_model),
        vinn_k=v.vinn_k,
        goal="oracle" if v.method == "replay-oracle" else "retrieved",
        max_policy_steps=v.max_policy_steps,
        objects=[obj],
        episodes=v.episodes,
        seed=episode_seed(TEST_SEED_OFFSET + v.seed, rank * v.episodes),
    )
    cfg.runtime.intra_op_threads = 1
    return cfg


_RUNNERS: dict[tuple, object] = {}  # this worker's loaded variants (memory and models)


def run_shard(shard: Shard) -> list[dict]:
    """Runs one shard's episodes in this process; rows carry the variant's fields (the
    variant's task is `trained_task`: a row's `task` is the catalog object's)."""
    from rarbot.eval.protocol import make_episode_runner, run_protocol

    v = shard.variant
    cfg = _eval_config(v, shard.object, shard.rank)
    runner = _RUNNERS.get(v.key())
    if runner is None:
        cfg.validate()
        runner = _RUNNERS[v.key()] = make_episode_runner(cfg)
    t0 = time.monotonic()
    rows = run_protocol(cfg, progress=False, runner=runner)
    extra = {"label": v.label, "method": v.method, "demos": v.demos, "seed": v.seed}
    # the shard's wall time (its episodes, not the loading) for each variant's cost per episode
    extra |= {"trained_task": v.task, "rank": shard.rank}
    extra["shard_wall_s"] = round(time.monotonic() - t0, 2)
    # the row's "seed" is the scene's; "seed" here is the variant's (collection, training)
    return [
        {**{k: v for k, v in row.items() if k != "seed"}, "scene_seed": row["seed"], **extra}
        for row in rows
    ]


# ---- the driver side ----


def run_shards(
    shards: list[Shard],
    episodes_path: Path,
    workers: int = 2,
    ray_address: str | None = None,
    on_rows: Callable[[list[dict]], None] | None = None,
    progress: bool = True,
) -> int:
    """Runs the shards not yet in `episodes_path`; returns how many ran."""
    from tqdm import tqdm

    todo = pending(shards, read_rows(episodes_path))
    if not todo:
        return 0
    episodes_path.parent.mkdir(parents=True, exist_ok=True)
    total = sum(s.variant.episodes for s in todo)
    bar = tqdm(total=total, unit="ep", disable=not progress, desc=episodes_path.parent.name)
    with open(episodes_path, "a") as out:

        def record(rows: list[dict]) -> None:
            append_lines(out, rows)
            ok = sum(bool(r["success"]) for r in rows)
            if rows:
                bar.set_postfix_str(f"{rows[0]['label']} {rows[0]['object']} {ok}/{len(rows)}")
            bar.update(len(rows))
            if on_rows:
                on_rows(rows)

        try:
            execute(todo, run_shard, record, workers, ray_address)
        finally:
            bar.close()
    return len(todo)


def variant_dict(v: Variant) -> dict:
    d = asdict(v)
    d["objects"] = list(v.objects)
    return d
