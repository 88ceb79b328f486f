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
from rarbot.sim.catalog import catalog_objects


@dataclass(frozen=True)
class CollectConfig:
    observations: int = 1000
    seed: int = 0
    catalog_seed: int = 0
    # the wrist observation before each demonstration step (trajectory/rgb, depth), which the
    # baselines BC and VINN learn from; off reproduces the files written before they existed
    frames: bool = True


def collect(
    specs: list, out: str | Path, config: CollectConfig = CollectConfig(), progress: bool = True
) -> list[dict]:
    """Collects every object (one demonstration each) into the buffer at `out`."""
    results = []
    for spec in specs:
        with tqdm(
            total=config.observations, desc=spec.name, unit="obs", disable=not progress, leave=True
        ) as bar:

            def on_progress(done: int, total: int) -> None:
                bar.update(done - bar.n)

            t0 = time.perf_counter()
            r = _core.sim_collect_object_to_buffer(
                spec, str(out), config.observations, config.seed, on_progress, config.frames
            )
            r["object"] = spec.name
            r["total_seconds"] = time.perf_counter() - t0
            bar.set_postfix_str(f"demo {'ok' if r['demo_success'] else 'FAILED'}")
        results.append(r)
    return results


def main(args: argparse.Namespace) -> int:
    """The kinematic path of `rarbot collect` (its flags: rarbot.teach.cli_collect)."""
    try:
        if args.objects:
            catalog = _core.Catalog.procedural(args.catalog_seed)
            specs = [
                _core.load_user_object(n) if n.endswith(".json") else catalog.get(n)
                for n in args.objects
            ]
        else:
            specs = catalog_objects(args.catalog_seed, args.split)
        results = collect(
            specs,
            args.out,
            CollectConfig(args.observations, args.seed, args.catalog_seed, args.frames),
        )
    except (IndexError, KeyError, ValueError, RuntimeError, OSError) as exc:
        print(f"rarbot collect: {exc}", file=sys.stderr)
        return 2
    for r in results:
        rate = args.observations / max(r["collect_seconds"], 1e-9)
        print(
            f"{r['object']:24s} {r['demo']}  {args.observations} obs in {r['collect_seconds']:.2f} s "
            f"({rate:.0f} obs/s), demo {r['demo_seconds']:.2f} s, total {r['total_seconds']:.1f} s, demo {'ok' if r['demo_success'] else 'FAILED: ' + r['demo_detail']}"
        )
    failed = [r for r in results if not r["demo_success"]]
    return 1 if failed else 0
