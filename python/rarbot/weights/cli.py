"""Official encoder weights: `rarbot weights list`, `rarbot weights fetch NAME [--relock]`,
`rarbot weights verify [NAME ...]`."""

from __future__ import annotations

import argparse

from rarbot.weights import lock
from rarbot.weights.fetch import fetch
from rarbot.weights.registry import WEIGHTS, WeightsError, local_path, weights_dir


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", required=True)
    sub.add_parser("list", help="the known official files, whether each is present, how checked")
    p = sub.add_parser("fetch", help="download an official file and check its sha256")
    p.add_argument("name", choices=sorted(WEIGHTS))
    p.add_argument("--force", action="store_true", help="download again even if present")
    p.add_argument(
        "--relock",
        action="store_true",
        help="accept the file (on disk, or downloaded with --force) as the new one: record its "
        "sha256 in the weights lock in place of the old (files with a full published sha256 "
        "must still match it)",
    )
    p.add_argument("--url", default=None, help="a mirror to download from instead")
    p.add_argument("--no-progress", action="store_true")
    v = sub.add_parser("verify", help="check present files against published digests and the lock")
    v.add_argument("names", nargs="*", metavar="NAME", help="default: every present file")


def _list() -> int:
    print(f"weights directory: {weights_dir()}\nlock: {lock.lock_path()}")
    entries = lock.read_lock()
    for name, w in sorted(WEIGHTS.items()):
        present = "present" if local_path(name).is_file() else "missing"
        if w.sha256:
            digest = f"published sha256 {w.sha256}"
        elif w.sha256_prefix:
            digest = f"published sha256 prefix {w.sha256_prefix}... + lock"
        else:
            digest = "unpublished sha256: lock"
        e = entries.get(name)
        if lock.is_locked(w):
            digest += f" ({e.sha256[:16]}... {e.recorded_at})" if e else " (not yet recorded)"
        print(f"  {name:<15} {present:<8} {w.filename:<34} {digest}\n  {'':<15} {w.url}")
    return 0


def _verify(names: list[str]) -> int:
    names = names or [n for n in sorted(WEIGHTS) if local_path(n).is_file()]
    failed = 0
    for name in names:
        if name not in WEIGHTS:
            print(f"{name}: unknown; known: {', '.join(sorted(WEIGHTS))}")
            failed += 1
        elif not local_path(name).is_file():
            print(f"{name}: missing ({local_path(name)})")
            failed += 1
        else:
            failed += not _verify_one(name)
    return 1 if failed else 0


def _verify_one(name: str) -> bool:
    try:
        digest = lock.verify(name)
    except WeightsError as exc:
        print(f"{name}: FAILED: {exc}")
        return False
    print(f"{name}: ok, sha256 {digest} ({lock.check_kind(WEIGHTS[name])})")
    return True


def main(args: argparse.Namespace) -> int:
    try:
        if args.action == "list":
            return _list()
        if args.action == "verify":
            return _verify(args.names)
        fetch(
            args.name,
            force=args.force,
            progress=not args.no_progress,
            url=args.url,
            relock=args.relock,
        )
    except WeightsError as exc:
        print(f"error: {exc}")
        return 1
    return 0
