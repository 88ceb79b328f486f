"""Self-supervised collection (Algorithm 1) into a memory buffer:
`rarbot collect --split train --out BUFFER [--observations 1000] [--objects ...] [--seed 0]`."""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from tqdm import tqdm

from rarbot import _core
from rarbot.sim.catalog import catalog_objects, resolve_objects


@dataclass(frozen=True)
class CollectConfig:
    observations: int = 1000
    seed: int = 0
    catalog_seed: int = 0
    # the wrist observation before each demonstration step (trajectory/rgb, depth), which the
    # baselines BC and VINN learn from; off reproduces the files written before they existed
    frames: bool = True
    # N demonstrations of each object, each from its own placement (placement k of --seed:
    # k = 0 is the reset with --seed itself, what N = 1 collects; k > 0 a seed mixed from both)
    # with its own `observations` autonomous observations. The buffer names them in append order
    # (demo_00000, demo_00001, ...: an object's N demos consecutively, sharing its object_id);
    # attributes_json records placement_index k and the placement's seed.
    demos_per_object: int = 1
    # the approach from the episode's start pose to b^W (approach/: twists, gripper and wrist
    # frames), which the baselines need; only with frames
    approach: bool = True


def collect(
    specs: list, out: str | Path, config: CollectConfig = CollectConfig(), progress: bool = True
) -> list[dict]:
    """Collects every object (config.demos_per_object demonstrations each, one per placement)
    into the buffer at `out`."""
    if config.demos_per_object < 1:
        raise ValueError(
            f"demos_per_object: expected an integer >= 1, got {config.demos_per_object}"
        )
    results = []
    for spec in specs:
        for placement in range(config.demos_per_object):
            desc = spec.name if config.demos_per_object == 1 else f"{spec.name} #{placement}"
            with tqdm(
                total=config.observations, desc=desc, unit="obs", disable=not progress, leave=True
            ) as bar:

                def on_progress(done: int, total: int, bar=bar) -> None:
                    bar.update(done - bar.n)

                t0 = time.perf_counter()
                r = _core.sim_collect_object_to_buffer(
                    spec,
                    str(out),
                    config.observations,
                    config.seed,
                    on_progress,
                    config.frames,
                    placement=placement,
                    approach=config.approach,
                )
                r["object"] = spec.name
                r["placement"] = placement
                r["total_seconds"] = time.perf_counter() - t0
                bar.set_postfix_str(f"demo {'ok' if r['demo_success'] else 'FAILED'}")
            results.append(r)
    return results


def main(args: argparse.Namespace) -> int:
    """The kinematic path of `rarbot collect` (its flags: rarbot.teach.cli_collect)."""
    try:
        if args.objects:
            specs = resolve_objects(args.objects, args.catalog_seed)
        else:
            specs = catalog_objects(args.catalog_seed, args.split)
        results = collect(
            specs,
            args.out,
            CollectConfig(
                args.observations,
                args.seed,
                args.catalog_seed,
                args.frames,
                demos_per_object=getattr(args, "demos_per_object", 1),
            ),
        )
    except (IndexError, KeyError, ValueError, RuntimeError, OSError) as exc:
        print(f"rarbot collect: {exc}", file=sys.stderr)
        return 2
    for r in results:
        rate = args.observations / max(r["collect_seconds"], 1e-9)
        print(
            f"{r['object']:24s} {r['demo']}  placement {r['placement']}  {args.observations} obs in "
            f"{r['collect_seconds']:.2f} s ({rate:.0f} obs/s), approach {r['approach_steps']} "
            f"steps {r['approach_seconds']:.2f} s, demo {r['demo_seconds']:.2f} s, total "
            f"{r['total_seconds']:.1f} s, demo "
            f"{'ok' if r['demo_success'] else 'FAILED: ' + r['demo_detail']}"
        )
    failed = [r for r in results if not r["demo_success"]]
    return 1 if failed else 0
