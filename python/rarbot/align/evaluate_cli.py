"""Closed-loop alignment in simulation (Algorithm 2 with the oracle goal, run by the C++
runtime's ServoLoop): success within 5 mm / 2 degrees of b^W (of its nearest equivalent, for a
rotationally symmetric object)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from rarbot import _core

    parser.add_argument("--model", required=True, help="models/<name> (manifest.json + model.ts)")
    parser.add_argument("--buffer", required=True, help="memory buffer with the demonstrations")
    parser.add_argument(
        "--encoder-model",
        required=True,
        help="the encoder whose features the buffer holds: the runtime loads the buffer as its "
        "memory through them (the goal is given, nothing is retrieved)",
    )
    parser.add_argument("--splits", nargs="+", default=["train", "intra"])
    parser.add_argument("--trials", type=int, default=10, help="episodes (placements) per object")
    parser.add_argument(
        "--seed", type=int, default=1000, help="base seed of the placements (episode_seed)"
    )
    parser.add_argument("--catalog-seed", type=int, default=0, help="must match the buffer's")
    parser.add_argument(
        "--max-iterations",
        type=int,
        default=_core.AlignConfig().max_iterations,
        help="default: the C++ runtime's (AlignConfig)",
    )
    parser.add_argument(
        "--objects",
        nargs="*",
        default=None,
        help="only these object ids or classes of the buffer, or user spec .json files / "
        "directories (a user object's scenes need its spec; default: all)",
    )
    parser.add_argument(
        "--refine",
        action="store_true",
        help="after the network's stop, refine by image registration (the runtime's "
        "AlignConfig.refine); the summary also gives the network's own success on the same trials",
    )
    parser.add_argument("--threads", type=int, default=0, help="LibTorch intra-op threads")
    parser.add_argument(
        "--out",
        help="write the summary JSON here, the error plot next to it (.png) and the runtime's "
        "episode records (.jsonl)",
    )


def main(args: argparse.Namespace) -> int:
    from rarbot.align.evaluate import evaluate_in_sim

    out = Path(args.out) if args.out else None
    if out:
        out.parent.mkdir(parents=True, exist_ok=True)
    try:
        res = evaluate_in_sim(
            args.model,
            args.buffer,
            encoder_model=args.encoder_model,
            splits=tuple(args.splits),
            trials=args.trials,
            seed=args.seed,
            max_iterations=args.max_iterations,
            objects=tuple(args.objects) if args.objects else None,
            refine=args.refine,
            catalog_seed=args.catalog_seed,
            records_path=out.with_suffix(".jsonl") if out else None,
            threads=args.threads,
        )
    except (ValueError, OSError, IndexError, RuntimeError) as exc:  # a flag, artefact, object
        print(f"rarbot eval-align: {exc}", file=sys.stderr)
        return 2
    print(json.dumps({k: v for k, v in res.items() if k != "trials"}, indent=2))
    if out:
        from rarbot.align.plots import plot_closed_loop

        out.write_text(json.dumps(res, indent=2) + "\n")
        plot_closed_loop(res, out.with_suffix(".png"))
        print(f"wrote {out}, {out.with_suffix('.png')} and {out.with_suffix('.jsonl')}")
    return 0
