"""Teaching and collection on any robot (issue 16), measured on the simulated arm:

1. Teaching fidelity: the simulator's scripted hand teaches the task through teach mode (at a
   person's pace, read at 20 Hz), the taught demonstration is replayed open loop from the
   bottleneck of the same placement, and the simulator judges the task. Per object, over
   `--placements` placements, in process (--robot sim) and over gRPC (`rarbot robot serve` in a
   child process, loopback). The reference is the scripted expert's own demonstration, which
   replays at 10/10 on these objects.
2. Collection rate (observations per second): real motion over gRPC, real motion in process
   (move_to, settle 0.2 s, observe, measured pose) and the simulator's kinematic path (the
   gripper pose set directly, `rarbot collect --out`), same object, same machine, same run.

    python -m rarbot.bench.teach_bench [--quick] [--objects A B] [--placements 10] [--json PATH]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

from rarbot.bench.cpu import print_cpu
from rarbot.robots.child import served_in_child
from rarbot.teach.cli_teach import scripted_hand

DEFAULT_OBJECTS = ("can_train_0", "mug_train_0")


def _sim_args(obj: str, seed: int) -> list[str]:
    return ["--driver", "sim", "--object", obj, "--seed", str(seed)]


def teach_and_replay(obj: str, seed: int, mode: str, workdir: Path) -> dict:
    """Teaches `obj` at placement `seed` with the scripted hand, replays it, judges it."""
    from rarbot import _core
    from rarbot.robots.sim_driver import make_sim_driver
    from rarbot.robots.sim_hand import play_hand
    from rarbot.teach import ScriptedPerson, TeachAborted, TeachConfig, replay_demo, teach

    memory = workdir / f"{mode}-{obj}-{seed}"
    with contextlib.ExitStack() as stack:
        if mode == "in_process":
            robot = make_sim_driver(obj, seed=seed)
            hand = lambda phase: play_hand(robot, phase)  # noqa: E731
        else:
            address = stack.enter_context(served_in_child(*_sim_args(obj, seed)))
            robot = _core.GrpcRobot(address)
            hand = scripted_hand(robot, f"grpc://{address}", 1.0)
        t0 = time.monotonic()
        person = ScriptedPerson(
            hand, log=lambda _: None, reset=lambda: robot.reset_episode(seed), attempts=3
        )
        try:
            _, taught = teach(robot, memory, TeachConfig(name=obj, task="task"), person)
        except TeachAborted:
            last = person.reviewed[-1]
            return {
                "object": obj,
                "seed": seed,
                "mode": mode,
                "success": False,
                "detail": "taught badly 3 times: " + "; ".join(last.problems),
                "fidelity_mm": last.fidelity.max_position_m * 1000,
                "readings": len(last.recording),
                "steps": len(last.trajectory),
                "teach_s": time.monotonic() - t0,
                "attempts": len(person.reviewed),
            }
        teach_s = time.monotonic() - t0
        record = replay_demo(robot, memory, obj, reset_seed=seed)
        return {
            "object": obj,
            "seed": seed,
            "mode": mode,
            "success": bool(record.get("task_success")),
            "detail": record.get("task_detail", record.get("detail", "")),
            "fidelity_mm": taught.fidelity.max_position_m * 1000,
            "readings": len(taught.recording),
            "steps": len(taught.trajectory),
            "teach_s": teach_s,
            "attempts": len(person.reviewed),
        }


def collection_rates(obj: str, observations: int, workdir: Path) -> dict:
    from rarbot import _core
    from rarbot.robots.sim_driver import make_sim_driver
    from rarbot.robots.sim_hand import play_hand
    from rarbot.teach import CollectConfig, ScriptedPerson, TeachConfig, collect_by_motion, teach

    taught = workdir / "taught"
    robot = make_sim_driver(obj, seed=0)
    teach(
        robot,
        taught,
        TeachConfig(name=obj, task="task"),
        ScriptedPerson(lambda p: play_hand(robot, p, realtime_factor=4), log=lambda _: None),
    )
    cfg = CollectConfig(observations=observations, check_every=0, chunk=50)
    out = {}
    for mode in ("grpc", "in_process"):
        memory = workdir / f"collect-{mode}"
        shutil.copytree(taught, memory)
        with contextlib.ExitStack() as stack:
            if mode == "grpc":
                r = _core.GrpcRobot(stack.enter_context(served_in_child(*_sim_args(obj, 0))))
            else:
                r = make_sim_driver(obj, seed=0)
            report = collect_by_motion(r, memory, obj, cfg)
            out[mode] = report.observations / report.seconds
    spec = _core.catalog_object(obj)
    res = _core.sim_collect_object_to_buffer(
        spec, str(workdir / "kinematic"), observations, 0, None
    )
    out["kinematic"] = observations / res["collect_seconds"]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rarbot.bench.teach_bench",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--objects", nargs="*", default=list(DEFAULT_OBJECTS))
    parser.add_argument("--placements", type=int, default=10)
    parser.add_argument("--observations", type=int, default=200, help="collection rate run")
    parser.add_argument("--quick", action="store_true", help="one object, 2 placements, 50 obs")
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--out", type=Path, default=None, help="directory for teach_bench.json")
    args = parser.parse_args(argv)
    if args.quick:
        args.objects, args.placements, args.observations = args.objects[:1], 2, 50
    cpu = print_cpu("teach_bench")
    rows = []
    with tempfile.TemporaryDirectory(prefix="rarbot-teach-bench-") as tmp:
        work = Path(tmp)
        for obj in args.objects:
            for mode in ("in_process", "grpc"):
                for seed in range(args.placements):
                    row = teach_and_replay(obj, seed, mode, work)
                    rows.append(row)
                    print(
                        f"[teach_bench] {obj:20s} {mode:10s} placement {seed}: "
                        f"{'SUCCESS' if row['success'] else 'FAIL'}  replay vs readings "
                        f"{row['fidelity_mm']:.3f} mm, {row['steps']} steps, taught in "
                        f"{row['teach_s']:.1f} s  {row['detail']}",
                        flush=True,
                    )
        rates = collection_rates(args.objects[0], args.observations, work)
    print("\n[teach_bench] teaching fidelity (taught through teach mode, replayed, judged)")
    summary = {}
    for obj in args.objects:
        for mode in ("in_process", "grpc"):
            sel = [r for r in rows if r["object"] == obj and r["mode"] == mode]
            ok = sum(r["success"] for r in sel)
            summary[f"{obj}/{mode}"] = f"{ok}/{len(sel)}"
            print(
                f"  {obj:20s} {mode:10s} {ok}/{len(sel)}  worst replay vs readings "
                f"{max(r['fidelity_mm'] for r in sel):.3f} mm"
            )
    print(
        f"[teach_bench] collection of {args.observations} observations of {args.objects[0]} "
        f"(obs/s): over gRPC {rates['grpc']:.2f}, in process {rates['in_process']:.2f} "
        f"(gRPC / in process {rates['grpc'] / rates['in_process']:.2f}), kinematic "
        f"{rates['kinematic']:.0f} (motion in process / kinematic "
        f"{rates['in_process'] / rates['kinematic']:.4f})",
        flush=True,
    )
    doc = {
        "cpu": cpu,
        "rows": rows,
        "summary": summary,
        "collection_obs_per_s": rates,
        "command": "python -m rarbot.bench.teach_bench " + " ".join(argv or []),
    }
    for path in [args.json, args.out / "teach_bench.json" if args.out else None]:
        if path:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(doc, indent=1))
    return 0 if all(r["success"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
