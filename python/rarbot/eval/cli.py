"""Evaluate a method on the simulated catalog with the paper's protocol (C++ runtime)."""

from __future__ import annotations

import argparse
from pathlib import Path

from rarbot import constants as C
from rarbot.eval.parallel import add_ray_argument
from rarbot.eval.protocol import EvalConfig, run_protocol
from rarbot.eval.report import per_group, plot_success, write_tables


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--method",
        default=C.EVAL_METHOD_RAR,
        choices=list(C.EVAL_METHODS),
        help="rar: --align-model + --encoder-model; vinn: --encoder-model; bc: --policy-model; "
        "bc-guapo: --align-model (not goal-conditioned) + --policy-model",
    )
    parser.add_argument(
        "--goal",
        default=C.EVAL_GOAL_RETRIEVED,
        choices=list(C.EVAL_GOALS),
        help="rar: the goal retrieved, or the oracle's (the memory's demo of the same object, "
        "else of the same task)",
    )
    parser.add_argument("--split", default=C.SPLIT_ALL, choices=[C.SPLIT_ALL, *C.SPLITS])
    parser.add_argument(
        "--objects", nargs="*", default=[], help=f"{C.OBJECTS_HELP} (override --split)"
    )
    parser.add_argument("--buffer", type=Path, required=True)
    parser.add_argument("--align-model", type=Path, default=None)
    parser.add_argument("--encoder-model", type=Path, default=None)
    parser.add_argument("--policy-model", type=Path, default=None, help="bc, bc-guapo")
    parser.add_argument("--k", type=int, default=5, help="vinn: nearest frames averaged")
    parser.add_argument(
        "--max-steps", type=int, default=None, help="policy steps per episode (default: the C++)"
    )
    parser.add_argument(
        "--demos-per-object",
        type=int,
        default=None,
        help="the first N demos of each object in the memory (0: all; default: the C++, 1)",
    )
    parser.add_argument(
        "--episodes", type=int, default=C.EVAL_EPISODES_PER_OBJECT, help="episodes per object"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--catalog-seed", type=int, default=0)
    parser.add_argument(
        "--retrieve-once", action="store_true", help="retrieve once instead of every iteration"
    )
    parser.add_argument(
        "--retrieval-state", choices=C.RETRIEVAL_STATES, default=None, help=C.RETRIEVAL_STATE_HELP
    )
    parser.add_argument(
        "--follow-height",
        action=argparse.BooleanOptionalAction,
        default=None,
        help=C.FOLLOW_HEIGHT_HELP,
    )
    parser.add_argument("--out", type=Path, default=Path("out/eval"))
    parser.add_argument(
        "--workers", type=int, default=1, help="episode workers: local processes, or Ray actors"
    )
    add_ray_argument(parser, "--out, the memory and the models")
    parser.add_argument(
        "--fresh",
        action="store_true",
        help="start over: by default a rerun into the same --out resumes the objects already "
        "recorded there by the same configuration",
    )


def main(args: argparse.Namespace) -> int:
    cfg = EvalConfig(
        buffer=args.buffer,
        align_model=args.align_model,
        encoder_model=args.encoder_model,
        method=args.method,
        policy_model=args.policy_model,
        vinn_k=args.k,
        goal=args.goal,
        split=args.split,
        objects=list(args.objects),
        episodes=args.episodes,
        seed=args.seed,
        catalog_seed=args.catalog_seed,
    )
    cfg.runtime.align.retrieve_every_iteration = not args.retrieve_once
    if args.retrieval_state is not None:
        cfg.runtime.align.state.filter = args.retrieval_state
    if args.follow_height is not None:
        cfg.runtime.align.height = args.follow_height
    if args.max_steps is not None:
        cfg.max_policy_steps = args.max_steps
    if args.demos_per_object is not None:
        cfg.runtime.demos_per_object = args.demos_per_object
    if args.workers < 1:
        raise SystemExit(f"rarbot eval: --workers: expected >= 1, got {args.workers}")
    if args.workers > 1 or args.ray is not None:
        cfg.runtime.intra_op_threads = 1  # the workers are the parallelism
    try:
        cfg.validate()
    except ValueError as exc:  # a wrong flag combination: say which, without a traceback
        raise SystemExit(f"rarbot eval: {exc}") from None
    args.out.mkdir(parents=True, exist_ok=True)
    try:
        rows = run_protocol(
            cfg,
            records_path=args.out / C.EVAL_RECORDS_FILE,
            workers=args.workers,
            ray_address=args.ray,
            resume=not args.fresh,
        )
    except ValueError as exc:  # a records file of another run: which field differs
        raise SystemExit(f"rarbot eval: {exc}") from None
    paths = write_tables(rows, args.out)
    png = plot_success(rows, args.out / "success_per_object.png")
    for split, mean in per_group(rows, "split").items():
        print(f"{C.SPLIT_LABELS.get(split, split):12s} {100 * mean:5.1f}%")
    print(f"wrote {paths['markdown']}, {paths['objects_csv']}, {png}")
    return 0
