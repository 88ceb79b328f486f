"""Convex collision parts (CoACD) of the mesh of user object specs, for concave or open meshes.

`rarbot sim decompose SPEC.json [SPEC2.json ...] [--threshold 0.05] [--max-parts N]`.

Writes each part as an OBJ into `<spec stem>.parts/` beside the spec, with a parts.json
manifest, and sets the spec's "collision_parts" to it (docs/objects.md#concave-meshes)."""

from __future__ import annotations

import argparse
import sys

from rarbot.sim.decompose import DEFAULT_THRESHOLD, DecomposeError, check_options, decompose_spec


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("specs", nargs="+", metavar="SPEC", help="user object spec .json files")
    parser.add_argument(
        "--threshold",
        type=float,
        default=DEFAULT_THRESHOLD,
        help="CoACD concavity threshold, 0.01..1: lower gives more, tighter parts "
        f"(default {DEFAULT_THRESHOLD})",
    )
    parser.add_argument(
        "--max-parts", type=int, default=None, help="at most this many parts (default: no limit)"
    )


def main(args: argparse.Namespace) -> int:
    try:
        check_options(args.threshold, args.max_parts)
    except DecomposeError as exc:
        print(f"rarbot sim {exc}", file=sys.stderr)
        return 2
    failed = 0
    for i, spec in enumerate(args.specs, 1):
        print(f"[{i}/{len(args.specs)}] {spec}: decomposing ...", flush=True)
        try:
            result = decompose_spec(spec, threshold=args.threshold, max_parts=args.max_parts)
        except (DecomposeError, OSError) as exc:
            print(
                f"rarbot sim {exc}"
                if isinstance(exc, DecomposeError)
                else f"rarbot sim decompose: {spec}: {exc}",
                file=sys.stderr,
            )
            failed += 1
            continue
        print(f"[{i}/{len(args.specs)}] {result.summary()}")
        print(f"  {result.change or f'{spec}: collision_parts already {result.parts_dir.name}'}")
    return 2 if failed else 0
