"""Retrieval, alignment and replay (Algorithm 2), or a baseline, on any robot, from Python: the
front end of the C++ runtime for users who live in Python, with rarbot-deploy's settings:
`rarbot deploy --robot R --buffer DIR --align-model DIR --encoder-model DIR [--episodes N]`;
`--method vinn|bc|bc-guapo` with `--policy-model` / `--k` as `rarbot eval` and rarbot-deploy
take them (the episodes are run by rarbot.eval.protocol.make_episode_runner, as `rarbot eval`'s).

A simulator (episode control) resets each episode's scene from the seed and judges the task;
on a real arm, each episode starts where the arm is, after Enter (--no-prompt: at once)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rarbot import constants as C
from rarbot.robots.open import add_robot_arguments, open_robot, spec_from_args

# EvalConfig's fields as this verb's flags, for its refusals
_FLAGS = {
    "EvalConfig.align_model": "--align-model",
    "EvalConfig.encoder_model": "--encoder-model",
    "EvalConfig.policy_model": "--policy-model",
    "EvalConfig.vinn_k": "--k",
    "EvalConfig.max_policy_steps": "--max-steps",
    "EvalConfig.method": "--method",
}


def _flag_names(message: str) -> str:
    for field, flag in _FLAGS.items():
        message = message.replace(field, flag)
    return message


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser)
    parser.add_argument(
        "--method",
        default=C.EVAL_METHOD_RAR,
        choices=list(C.EVAL_METHODS),
        help="rar: --align-model + --encoder-model; vinn: --encoder-model (the buffer's frame "
        "features); bc: --policy-model; bc-guapo: --align-model (not goal-conditioned) + "
        "--policy-model",
    )
    parser.add_argument("--buffer", "--memory", dest="buffer", type=Path, required=True)
    parser.add_argument("--align-model", type=Path, default=None, help="rar, bc-guapo")
    parser.add_argument("--encoder-model", type=Path, default=None, help="rar, vinn")
    parser.add_argument("--policy-model", type=Path, default=None, help="bc, bc-guapo")
    parser.add_argument("--k", type=int, default=5, help="vinn: nearest frames averaged")
    parser.add_argument(
        "--max-steps", type=int, default=None, help="policy steps per episode (default: the C++)"
    )
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0, help="base seed of the scene placements")
    parser.add_argument("--retrieve", choices=("every", "once"), default="every")
    parser.add_argument("--max-iterations", type=int, default=None)
    parser.add_argument("--gain", type=float, default=None)
    parser.add_argument("--time-limit", type=float, default=None, help="alignment time limit (s)")
    parser.add_argument("--refine", action="store_true", help="registration after the network")
    parser.add_argument(
        "--follow-height",
        action=argparse.BooleanOptionalAction,
        default=None,
        help=C.FOLLOW_HEIGHT_HELP,
    )
    parser.add_argument(
        "--retrieval-state", choices=C.RETRIEVAL_STATES, default=None, help=C.RETRIEVAL_STATE_HELP
    )
    parser.add_argument("--threads", type=int, default=0, help="LibTorch intra-op threads")
    parser.add_argument(
        "--settle",
        type=float,
        default=None,
        help="simulator: s before judging (default: the runtime's)",
    )
    parser.add_argument("--out", type=Path, default=None, help="results JSON")
    parser.add_argument("--records", type=Path, default=None, help="episode records, JSON lines")
    parser.add_argument(
        "--no-prompt", action="store_true", help="real arm: no Enter between episodes"
    )
    parser.add_argument(
        "--allow-demos-without-features",
        action="store_true",
        help="leave the buffer's demos that lack the encoder's features out of retrieval "
        "(named in a warning) instead of refusing the buffer",
    )


def main(args: argparse.Namespace) -> int:
    from rarbot.buffer.atomic import atomic_path
    from rarbot.eval.protocol import EvalConfig, episode_seed, make_episode_runner
    from rarbot.runtime import RuntimeSettings

    settings = RuntimeSettings()
    settings.intra_op_threads = args.threads
    settings.index.allow_demos_without_features = args.allow_demos_without_features
    settings.align.retrieve_every_iteration = args.retrieve == "every"
    settings.align.refine = args.refine
    if args.follow_height is not None:
        settings.align.height = args.follow_height
    if args.retrieval_state is not None:
        settings.align.state.filter = args.retrieval_state
    if args.max_iterations is not None:
        settings.align.max_iterations = args.max_iterations
    if args.gain is not None:
        settings.align.gain = args.gain
    if args.time_limit is not None:
        settings.align.time_limit_s = args.time_limit
    if args.episodes < 1:
        print(f"rarbot deploy: --episodes: expected >= 1, got {args.episodes}", file=sys.stderr)
        return 2
    spec = spec_from_args(args)
    try:
        spec.apply_deadlines(settings.deadlines)  # the runtime's guard, as the gRPC client's
    except ValueError as exc:
        print(f"rarbot deploy: {exc}", file=sys.stderr)
        return 2
    config = EvalConfig(
        buffer=args.buffer,
        align_model=args.align_model,
        encoder_model=args.encoder_model,
        method=args.method,
        policy_model=args.policy_model,
        vinn_k=args.k,
        seed=args.seed,
        catalog_seed=args.catalog_seed,  # the runtime checks the memory's against it
        settle_s=args.settle,
        runtime=settings,
    )
    if args.max_steps is not None:
        config.max_policy_steps = args.max_steps
    try:
        config.validate()  # what the method needs and refuses, naming the flag's field
        run, _ = make_episode_runner(config)
        robot = open_robot(spec)
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"rarbot deploy: {_flag_names(str(exc))}", file=sys.stderr)
        return 2
    judged = robot.has_episode_control()
    records = open(args.records, "w") if args.records else None
    rows = []
    try:
        for e in range(args.episodes):
            if not judged and not args.no_prompt:
                input(f"[{e + 1}/{args.episodes}] place the object, then press Enter: ")
            seed = episode_seed(args.seed, e)
            record = run(robot, e, seed, None)  # no catalog spec: the goal is retrieved
            extra = record.get("extra", {})
            success = bool(extra["task_success"]) if judged else record["outcome"] == "success"
            rows.append(
                {
                    "episode": e,
                    "seed": seed,
                    "success": success,
                    "outcome": record["outcome"],
                    "reason": record["reason"],
                    "retrieved": record["retrieved"]["object"],
                    "iterations": len(record["iterations"]),
                    "policy_steps": len(record.get("policy_steps", [])),
                    "task_detail": extra.get("task_detail", ""),
                }
            )
            if records:
                records.write(json.dumps(record) + "\n")
                records.flush()
            steps = f"{len(record['iterations'])} its"
            if record.get("policy_steps"):
                steps += f" {len(record['policy_steps'])} steps"
            print(
                f"[{e + 1}/{args.episodes}] {'SUCCESS' if success else 'FAIL   '} "
                f"{record['outcome']:<16} retrieved {record['retrieved']['object']:<16} "
                f"{steps}  {extra.get('task_detail', '')}",
                flush=True,
            )
            if record["outcome"] == "interrupted":
                break
    except KeyboardInterrupt:
        robot.stop()
        return 130
    finally:
        robot.stop()
        robot.disconnect()
        if records:
            records.close()
    successes = sum(r["success"] for r in rows)
    print(f"rarbot deploy: {successes}/{len(rows)} episodes succeeded", flush=True)
    if args.out:
        doc = {
            "format": "rarbot.results",
            "method": args.method,
            "robot": args.robot,
            "buffer": str(args.buffer),
            "episodes": rows,
            "successes": successes,
            "success_rate": successes / max(len(rows), 1),
            "seed": args.seed,
        }
        try:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(args.out) as tmp:
                tmp.write_text(json.dumps(doc, indent=1))
        except OSError as exc:
            print(f"rarbot deploy: --out {args.out}: {exc}", file=sys.stderr)
            return 2
    return 0
