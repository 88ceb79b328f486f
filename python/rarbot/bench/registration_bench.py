"""The runtime's registration refinement (rarbot._core.register_to_goal: ECC on 128 px wrist
views) against the alignment network's forward pass on the same pair, measured in the same run
with one thread each: what one refinement step adds to a servo step. The views are real renders
of the simulator (the training teapot at its bottleneck, and 1 cm / 6 degrees from it)."""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from rarbot.align.config import AlignConfig
from rarbot.align.export import script_network
from rarbot.align.model import build_network
from rarbot.bench.cpu import print_cpu

DEFAULT_CONFIG = "training/configs/align_compact.yaml"


def _ms(fn, n: int) -> float:
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return 1000 * (time.perf_counter() - t0) / n


def views(obj: str = "teapot_train_0"):
    """(live, goal) rarbot._core.RgbdImage pair near the bottleneck of `obj`, rendered by the
    simulated arm moved through its controller (the C++ geometry applies the offset)."""
    from rarbot import _core
    from rarbot.sim.world import bottleneck_world_pose, make_robot

    robot = make_robot(obj, 5)
    b = bottleneck_world_pose(robot.world)

    def observe_at(pose) -> _core.RgbdImage:
        moved = robot.move_to(pose)
        if not moved.ok:
            raise RuntimeError(f"{obj}: the arm could not reach {pose}: {moved.reason}")
        return _core.RgbdImage(*robot.observe_arrays())

    goal = observe_at(b)
    offset = _core.Pose4(0.008, -0.006, 0.004, float(np.radians(6)))
    return observe_at(_core.apply_displacement(b, offset)), goal


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m rarbot.bench.registration_bench", description=__doc__
    )
    p.add_argument("--config", default=DEFAULT_CONFIG)
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--steps", type=int, default=20, help="calls per round and method")
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args(argv)
    from rarbot import _core

    cpu = print_cpu("registration_bench")
    torch.set_num_threads(1)
    live, goal = views()
    config = _core.RegistrationConfig()
    net = script_network(build_network(AlignConfig.load(args.config))[0].eval())
    inputs = [
        torch.from_numpy(live.rgb[None]),
        torch.from_numpy(live.depth[None]),
        torch.from_numpy(goal.rgb[None]),
        torch.from_numpy(goal.depth[None]),
    ]

    def network() -> None:
        with torch.inference_mode():
            net(*inputs)

    def register() -> None:
        _core.register_to_goal(live, goal, config)

    fns = {"network": network, "registration": register}
    for fn in fns.values():
        _ms(fn, 3)  # warm-up
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(args.rounds):  # alternating rounds: the machines are shared and noisy
        for k, fn in fns.items():
            times[k].append(_ms(fn, args.steps))
    ms = {k: statistics.median(v) for k, v in times.items()}
    r = _core.register_to_goal(live, goal, config)
    print(f"registration of a 128 px pair: {r}")
    print(f"reference: alignment network forward ({args.config}) {ms['network']:.2f} ms")
    print(
        f"registration {ms['registration']:.2f} ms: "
        f"{ms['registration'] / ms['network']:.2f}x the network's time"
    )
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "registration_bench.json").write_text(json.dumps({"cpu": cpu, "ms": ms}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
