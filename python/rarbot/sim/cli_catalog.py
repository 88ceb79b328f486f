"""List the object catalog or draw its contact sheet: `rarbot sim catalog [--out catalog.png]`;
`rarbot sim catalog --objects my_objects/ --out mine.png` does the same for a user's specs."""

from __future__ import annotations

import argparse
import sys

from rarbot import constants as C
from rarbot.sim.catalog import ContactSheetConfig, catalog_objects, contact_sheet, resolve_objects


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", default=None, help="write a PNG contact sheet of all objects here")
    parser.add_argument(
        "--split", choices=("train", "intra", "inter"), default=None, help="list one split only"
    )
    parser.add_argument(
        "--objects", nargs="*", default=None, help=f"{C.OBJECTS_HELP} (default: the catalog)"
    )
    parser.add_argument("--catalog-seed", type=int, default=0)
    parser.add_argument("--seed", type=int, default=0, help="object placement seed of the pictures")


def main(args: argparse.Namespace) -> int:
    try:
        if args.objects:
            specs = resolve_objects(args.objects, args.catalog_seed)
            if args.split:
                specs = [s for s in specs if s.split == args.split]
        else:
            specs = catalog_objects(args.catalog_seed, args.split)
        for spec in specs:
            b = spec.bottleneck_in_object
            print(
                f"{spec.name:24s} {spec.object_class:12s} {spec.task:13s} {spec.split:6s} "
                f"b^O=({b.x:+.3f}, {b.y:+.3f}, {b.z:.3f}, {b.theta:+.2f})"
            )
        if args.out:
            path = contact_sheet(
                args.out,
                ContactSheetConfig(catalog_seed=args.catalog_seed, placement_seed=args.seed),
                objects=specs if args.objects or args.split else None,
            )
            print(f"wrote {path}")
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"rarbot sim catalog: {exc}", file=sys.stderr)
        return 2
    return 0
