"""Export a trained alignment checkpoint as TorchScript + manifest.json (models/<name>)."""

from __future__ import annotations

import argparse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--checkpoint", required=True, help="checkpoint.pt or the directory holding it"
    )
    parser.add_argument("--out", required=True, help="output model directory, e.g. models/<name>")
    parser.add_argument("--name", help="model name in the manifest (default: the config's name)")
    add_aoti_arguments(parser)


def add_aoti_arguments(parser: argparse.ArgumentParser) -> None:
    """--aoti / --aoti-threads, shared with rarbot export-encoder."""
    parser.add_argument(
        "--aoti",
        action="store_true",
        help="also compile an AOTInductor package (model.pt2, batch 1) that the C++ runtime "
        "runs instead of the TorchScript (manifest field 'backend'; needs a C++ compiler, tens "
        "of seconds; docs/benchmarks.md 'The servo step: backends')",
    )
    parser.add_argument(
        "--aoti-threads",
        type=int,
        default=1,
        help="threads the package's kernels are compiled for (the runtime's intra_op_threads)",
    )


def main(args: argparse.Namespace) -> int:
    from rarbot.align.export import export_checkpoint

    path = export_checkpoint(
        args.checkpoint, args.out, args.name, aoti=args.aoti, aoti_threads=args.aoti_threads
    )
    print(f"exported {path}")
    return 0
