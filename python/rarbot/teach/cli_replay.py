"""Replay a taught demonstration open loop from its bottleneck (the check that teaching worked):
`rarbot replay --robot R --memory DIR --demo NAME [--reset-seed N]`."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from rarbot.robots.open import add_robot_arguments, open_robot, spec_from_args


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_robot_arguments(parser)
    parser.add_argument("--memory", required=True, type=Path)
    parser.add_argument("--demo", required=True, help="demo name (demo_00003) or object name")
    parser.add_argument(
        "--reset-seed",
        type=int,
        default=None,
        help="simulator: reset the scene from this seed first",
    )
    parser.add_argument(
        "--settle", type=float, default=2.5, help="simulator: physics s before judging"
    )
    parser.add_argument("--json", type=Path, default=None, help="write the replay record here")


def main(args: argparse.Namespace) -> int:
    from rarbot.teach.replay import replay_demo
    from rarbot.teach.session import TeachError

    try:
        robot = open_robot(spec_from_args(args))
    except (ValueError, RuntimeError, OSError) as exc:
        print(f"rarbot replay: {exc}", file=sys.stderr)
        return 2
    try:
        record = replay_demo(robot, args.memory, args.demo, args.reset_seed, args.settle)
    except KeyboardInterrupt:
        robot.stop()
        return 130
    except (TeachError, ValueError, RuntimeError, OSError) as exc:
        robot.stop()
        print(f"rarbot replay: {exc}", file=sys.stderr)
        return 2
    finally:
        robot.disconnect()
    if args.json:
        args.json.write_text(json.dumps(record, indent=1))
    verdict = ""
    if "task_success" in record:
        verdict = (
            f", task {'SUCCESS' if record['task_success'] else 'FAIL'} ({record['task_detail']})"
        )
    print(
        f"rarbot replay: {record['demo']} ({record['object']}, {record['task']}): "
        f"{record['outcome']}, {record.get('replay_steps', 0)}/{record['steps']} steps{verdict}"
        + (f"; {record['detail']}" if record.get("detail") else ""),
        flush=True,
    )
    ok = record["outcome"] == "success" and record.get("task_success", True)
    return 0 if ok else 1
