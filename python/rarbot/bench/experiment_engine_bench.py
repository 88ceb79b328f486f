"""The experiments' episode engine (rarbot.experiments.engine): episodes per second of the same
shards run by 1 process, by a local pool of 2 processes and by a local Ray with 2 actors, in one
run (only same-run ratios compare on shared machines), and what Ray costs on top: its start and
the per-shard overhead against the pool.

    python -m rarbot.bench.experiment_engine_bench [--config CFG] [--quick] [--out DIR]

The shards are the method's (rar) on the config's test objects, with the memory and models the
experiment builds (shared with `rarbot experiment` under --root/.artefacts; by default a small
general-objects configuration is built first, a few minutes)."""

from __future__ import annotations

import argparse
import importlib
import json
import tempfile
import time
from pathlib import Path

from rarbot.bench.cpu import print_cpu
from rarbot.experiments.artefacts import Artefacts
from rarbot.experiments.config import ExperimentConfig
from rarbot.experiments.engine import read_rows, run_shards, shards_of

TAG = "experiment-engine"
DEFAULT = {
    "name": "general-objects",
    "train_objects": ["can_train_0", "box_train_0"],
    "test_objects": ["can_train_0", "box_train_0", "can_intra_0", "box_intra_0"],
    "methods": ["rar"],
    "observations": 100,
    "encoder": "imagenet_effnet_lite0",
    "align_config": "training/configs/align_demo_quick.yaml",
}


def time_engine(shards, path: Path, **kw) -> tuple[float, int]:
    t0 = time.monotonic()
    run_shards(shards, path, progress=False, **kw)
    return time.monotonic() - t0, len(read_rows(path))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m rarbot.bench.experiment_engine_bench")
    p.add_argument("--config", type=Path, default=None, help="an experiment config (rar only)")
    p.add_argument("--quick", action="store_true", help="2 episodes per object")
    p.add_argument(
        "--episodes",
        type=int,
        default=6,
        help="per object (a worker's start, about 10 s of imports and loading, must be small "
        "against its shards for the parallel figures to mean anything)",
    )
    p.add_argument("--root", type=Path, default=Path("out/bench/experiments"))
    p.add_argument("--out", type=Path, default=Path("out/bench"))
    args = p.parse_args(argv)
    cpu = print_cpu(TAG)
    cfg = (
        ExperimentConfig.load(args.config)
        if args.config
        else ExperimentConfig.from_dict(dict(DEFAULT), source="experiment_engine_bench")
    )
    cfg.methods = ["rar"]
    cfg.episodes = 2 if args.quick else args.episodes
    module = importlib.import_module("rarbot.experiments.general_objects")
    shards = shards_of(module.plan(cfg, Artefacts(args.root)))
    results = {"cpu": cpu, "shards": len(shards), "episodes_per_shard": cfg.episodes}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for name, kw in (
            ("1 process", {"workers": 1}),
            ("pool x2", {"workers": 2}),
            ("ray x2", {"workers": 2, "ray_address": ""}),
        ):
            wall, n = time_engine(shards, tmp / f"{name.replace(' ', '_')}.jsonl", **kw)
            results[name] = {"wall_s": wall, "episodes": n, "episodes_per_s": n / wall}
        import ray

        t0 = time.monotonic()
        ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
        ray.shutdown()
        results["ray_start_stop_s"] = time.monotonic() - t0
    ref = results["1 process"]["episodes_per_s"]
    print(f"[{TAG}] {results['shards']} shards x {cfg.episodes} episodes ({cfg.test_objects})")
    for name in ("1 process", "pool x2", "ray x2"):
        r = results[name]
        print(
            f"[{TAG}] {name:<10} {r['episodes']:3d} episodes in {r['wall_s']:6.1f} s: "
            f"{r['episodes_per_s']:.3f} episodes/s = {r['episodes_per_s'] / ref:.2f}x 1 process"
        )
    pool, on_ray = results["pool x2"]["wall_s"], results["ray x2"]["wall_s"]
    print(
        f"[{TAG}] Ray's overhead over the pool: {on_ray - pool:+.1f} s in all "
        f"({(on_ray - pool) / results['shards']:+.2f} s per shard); a local Ray's start and "
        f"stop alone: {results['ray_start_stop_s']:.1f} s"
    )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "experiment_engine_bench.json").write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
