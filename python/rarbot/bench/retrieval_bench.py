"""Feature-extraction throughput of each retrieval encoder on this CPU.

Per encoder: images/s on 128x128 RGB-D input (preprocessing included), the FLOPs per image
(torch.utils.flop_counter.FlopCounterMode), the achieved GFLOP/s, and that as a fraction of this
machine's dense fp32 matmul GFLOP/s measured in the same run (the reference: shared machines
are noisy, only same-run ratios compare)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

from rarbot.bench.cpu import matmul_gflops, print_cpu, seconds_per_call
from rarbot.retrieval.export import example_inputs
from rarbot.retrieval.registry import available_encoders, build_encoder

DEFAULT = "colour_shape,contrastive_rgbd,imagenet_effnet_lite0,dino_vits16,dino_vits8,dinov2_vits14,clip_vitb32,r3m_rn50,imagenet_rn50,dino_vitb16"


@torch.no_grad()
def bench_encoder(name: str, batch: int, min_time: float) -> dict:
    enc = build_encoder(name)
    rgb, depth = example_inputs(batch)
    with FlopCounterMode(display=False) as counter:
        enc(rgb, depth)
    flops = counter.get_total_flops() / batch
    sec = seconds_per_call(lambda: enc(rgb, depth), min_time)
    return {
        "encoder": name,
        "dim": enc.dim,
        "batch": batch,
        "images_per_s": batch / sec,
        "gflop_per_image": flops / 1e9,
        "achieved_gflops": flops * batch / sec / 1e9,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m rarbot.bench.retrieval_bench", description=__doc__)
    p.add_argument("--encoders", default=DEFAULT)
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--min-time", type=float, default=1.0)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args(argv)
    names = [n for n in args.encoders.split(",") if n]
    unknown = set(names) - set(available_encoders())
    if unknown:
        raise SystemExit(
            f"unknown encoders {sorted(unknown)}; available: {', '.join(available_encoders())}"
        )
    cpu = print_cpu("retrieval_bench")
    ref = matmul_gflops()
    print(
        f"reference: dense fp32 matmul 1024^3 = {ref:.1f} GFLOP/s, {torch.get_num_threads()} threads"
    )
    print(
        f"{'encoder':<17} {'dim':>5} {'img/s':>8} {'GFLOP/img':>10} {'GFLOP/s':>8} {'vs matmul':>9}"
    )
    rows = []
    for name in names:
        r = bench_encoder(name, args.batch, args.min_time)
        r["ratio_vs_matmul"] = r["achieved_gflops"] / ref if r["gflop_per_image"] > 0 else 0.0
        rows.append(r)
        print(
            f"{name:<17} {r['dim']:>5} {r['images_per_s']:>8.1f} {r['gflop_per_image']:>10.3f} "
            f"{r['achieved_gflops']:>8.1f} {r['ratio_vs_matmul']:>9.2f}",
            flush=True,
        )
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "retrieval_bench.json").write_text(
            json.dumps({"cpu": cpu, "matmul_gflops": ref, "results": rows}, indent=2)
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
