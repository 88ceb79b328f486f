"""Open-loop replay table: record each training object's scripted demonstration, replay it from
b^W for new object poses: `rarbot sim replay [--poses 10] [--objects NAME ...]`."""

from __future__ import annotations

import argparse
import json
import sys
import time

from tqdm import tqdm

from rarbot import _core
from rarbot import constants as C
from rarbot.sim.catalog import catalog_objects, resolve_objects


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--poses", type=int, default=10, help="new object poses per object")
    parser.add_argument(
        "--objects", nargs="*", default=None, help=f"{C.OBJECTS_HELP} (default: --split)"
    )
    parser.add_argument("--split", default="train")
    parser.add_argument("--catalog-seed", type=int, default=0)
    parser.add_argument("--json", default=None, help="also write the table as JSON")


def main(args: argparse.Namespace) -> int:
    if args.objects:
        specs = resolve_objects(args.objects, args.catalog_seed)
    else:
        specs = catalog_objects(args.catalog_seed, args.split)
    rows = []
    total_ok = total = 0
    for spec in tqdm(specs, desc="replay"):
        t0 = time.perf_counter()
        r = _core.sim_measure_replay(spec, args.poses)
        ok = sum(r["success"])
        total_ok += ok
        total += len(r["success"])
        rows.append(
            {
                "object": spec.name,
                "task": spec.task,
                "demo_success": r["demo_success"],
                "replay_success": ok,
                "poses": len(r["success"]),
                "seconds": time.perf_counter() - t0,
                "failures": [d for s, d in zip(r["success"], r["detail"], strict=True) if not s],
            }
        )
    print("| object | task | demo | replay success | wall s |\n|---|---|---|---|---|")
    for row in rows:
        print(
            f"| {row['object']} | {row['task']} | {'ok' if row['demo_success'] else 'FAIL'} | "
            f"{row['replay_success']}/{row['poses']} | {row['seconds']:.1f} |"
        )
    print(f"| **all** | | | {total_ok}/{total} ({100.0 * total_ok / max(total, 1):.0f}%) | |")
    for row in rows:
        for f in row["failures"]:
            print(f"  {row['object']}: {f}", file=sys.stderr)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0
