"""Official encoder weights: `rarbot weights list`, `rarbot weights fetch NAME`."""

from __future__ import annotations

import argparse

from rarbot.weights.fetch import fetch
from rarbot.weights.registry import WEIGHTS, WeightsError, local_path, weights_dir


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True)
    sub.add_parser("list", help="the known official files and whether each is present")
    p = sub.add_parser("fetch", help="download an official file and check its sha256")
    p.add_argument("name", choices=sorted(WEIGHTS))
    p.add_argument("--force", action="store_true", help="download again even if present")
    p.add_argument("--url", default=None, help="a mirror to download from instead")
    p.add_argument("--no-progress", action="store_true")


def main(args: argparse.Namespace) -> int:
    if args.action == "list":
        print(f"weights directory: {weights_dir()}")
        for name, w in sorted(WEIGHTS.items()):
            present = "present" if local_path(name).is_file() else "missing"
            digest = w.sha256 or (f"{w.sha256_prefix}..." if w.sha256_prefix else "unpublished")
            print(f"  {name:<15} {present:<8} {w.filename:<34} sha256 {digest}\n  {'':<15} {w.url}")
        return 0
    try:
        fetch(args.name, force=args.force, progress=not args.no_progress, url=args.url)
    except WeightsError as exc:
        print(f"error: {exc}")
        return 1
    return 0
