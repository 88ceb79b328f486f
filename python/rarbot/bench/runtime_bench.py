"""One servo step (encode / retrieve / align / command) in the C++ runtime vs the same step in
Python with PyTorch eager: same models, same inputs, same 1000-row feature matrix, one intra-op
thread each, measured in the same run. Two model sets:

- demo: what `make demo` deploys (out/demo/models/align: the compact-CNN aligner,
  out/demo/models/encoder: the contrastive RGB-D encoder), eager from their checkpoints
  (checkpoint.pt, encoder.pt), C++ from their TorchScript exports; skipped when absent.
- resnet18: random-weight ResNet-18 stand-ins (rarbot.runtime.standin_models), the compute of
  a full-size aligner.

The C++ figures come from rarbot_runtime_bench --models DIR (BM_ServoStep)."""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from rarbot.runtime.standin_models import STANDIN_SIZE, export_resnet18_standins

ROWS = 1000
PHASES = ("encode", "retrieve", "align", "command")
DEMO_MODELS = Path("out/demo/models")


class PyRobot:
    """The Python counterpart of the C++ bench robot: a camera copy and a no-op move."""

    def __init__(self, rgb: np.ndarray, depth: np.ndarray):
        self.rgb, self.depth, self.pose = rgb, depth, np.array([0.4, 0.0, 0.3, 0.0])

    def observe(self):
        return self.rgb.copy(), self.depth.copy()

    def move_by(self, d: np.ndarray) -> bool:
        return bool(np.all(np.isfinite(d)))


@torch.inference_mode()
def python_step_ms(enc, ali, dim: int, size: int, steps: int) -> dict[str, float]:
    """Median ms per phase of `steps` servo steps after 3 warm-up steps."""
    rng = np.random.default_rng(7)
    rgb = rng.integers(0, 256, (size, size, 3), dtype=np.uint8)
    depth = (0.3 + 0.001 * rng.integers(0, 100, (size, size))).astype(np.float32)
    robot = PyRobot(rgb, depth)
    feats = torch.nn.functional.normalize(torch.randn(ROWS, dim), dim=1)
    goals = [
        (
            torch.from_numpy(rng.integers(0, 256, (1, size, size, 3), dtype=np.uint8)),
            torch.from_numpy(np.full((1, size, size), 0.3, np.float32)),
        )
        for _ in range(10)
    ]
    times: dict[str, list[float]] = {k: [] for k in PHASES}
    for i in range(steps + 3):
        t0 = time.perf_counter()
        r, d = robot.observe()
        rt, dt = torch.from_numpy(r)[None], torch.from_numpy(d)[None]
        q = enc(rt, dt)[0]
        t1 = time.perf_counter()
        demo = int(torch.argmax(feats @ q)) % 10
        t2 = time.perf_counter()
        disp = ali(rt, dt, *goals[demo])[0].numpy().astype(np.float64)
        t3 = time.perf_counter()
        robot.move_by(disp)
        t4 = time.perf_counter()
        if i >= 3:
            for k, a, b in zip(PHASES, (t0, t1, t2, t3), (t1, t2, t3, t4), strict=True):
                times[k].append(1e3 * (b - a))
    return {k: statistics.median(v) for k, v in times.items()}


def cpp_step_ms(binary: Path, models: Path) -> dict[str, float]:
    out = subprocess.run(
        [
            str(binary),
            "--models",
            str(models),
            "--benchmark_filter=BM_ServoStep",
            "--benchmark_format=json",
            "--benchmark_min_time=1x",
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    b = json.loads(out)["benchmarks"][0]
    allocs = ("allocs_step", "allocs_runtime", "allocs_encode", "allocs_align", "allocs_robot")
    return {k: b[f"{k}_ms"] for k in PHASES} | {k: b[k] for k in allocs}


def find_binary(build_dirs: list[Path]) -> Path | None:
    for d in build_dirs:
        p = d / "cpp" / "bench" / "rarbot_runtime_bench"
        if p.is_file():
            return p
    return None


def demo_eager(models: Path):
    """(encoder, aligner, dim, image size) in eager PyTorch from the demo's checkpoints."""
    from rarbot.align.checkpoint import load_checkpoint
    from rarbot.retrieval.encoders.contrastive import contrastive_rgbd

    ali, cfg, _ = load_checkpoint(models / "align")
    enc = contrastive_rgbd(weights=models / "encoder").eval()  # the module that was exported
    return enc, ali.eval(), enc.dim, cfg.image_size


def measure(enc, ali, dim: int, size: int, models: Path, binary: Path | None, args):
    """Python and C++ alternately, args.rounds times each (the machine's load drifts; the two
    see the same drift), then the median of each phase over the rounds."""
    pys, cpps = [], []
    for _ in range(args.rounds):
        pys.append(python_step_ms(enc, ali, dim, size, args.steps))
        if binary:
            cpps.append(cpp_step_ms(binary, models))

    def median(runs: list[dict]) -> dict:
        return {k: statistics.median(r[k] for r in runs) for k in runs[0]}

    return median(pys), (median(cpps) if cpps else None)


def report(name: str, py: dict, cpp: dict | None) -> dict:
    print(
        f"\n[{name}] {'phase':10s} {'python eager ms':>16s} {'C++ runtime ms':>15s} {'speed-up':>9s}"
    )
    rows = {}
    for k in PHASES:
        c = cpp[k] if cpp else float("nan")
        rows[k] = {"python_ms": py[k], "cpp_ms": c}
        print(
            f"[{name}] {k:10s} {py[k]:16.3f} {c:15.3f} {py[k] / c if cpp else float('nan'):8.2f}x"
        )
    tp = sum(py[k] for k in PHASES)
    tc = sum(cpp[k] for k in PHASES) if cpp else float("nan")
    print(f"[{name}] {'step':10s} {tp:16.3f} {tc:15.3f} {tp / tc:8.2f}x")
    if cpp:
        print(
            f"[{name}] C++ heap allocations per step: "
            + ", ".join(f"{k}={cpp[k]:.0f}" for k in cpp if k.startswith("allocs"))
        )
    return {"phases": rows, "step_python_ms": tp, "step_cpp_ms": tc, "speedup": tp / tc}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    parser.add_argument("--build-dir", type=Path, action="append", default=None)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--rounds", type=int, default=3, help="Python / C++ alternations")
    parser.add_argument("--demo-models", type=Path, default=DEMO_MODELS)
    args = parser.parse_args(argv)
    binary = find_binary(args.build_dir or [Path("build/cpp"), Path("build/runtime")])
    if binary is None:
        print("rarbot_runtime_bench not built: C++ column missing (make build)")
    torch.set_num_threads(1)
    results = {}
    demo = args.demo_models
    if (demo / "align" / "checkpoint.pt").is_file() and (demo / "encoder" / "encoder.pt").is_file():
        enc, ali, dim, size = demo_eager(demo)
        py, cpp = measure(enc, ali, dim, size, demo, binary, args)
        results["demo"] = report("demo", py, cpp) | {"models": str(demo)}
    else:
        print(
            f"[demo] {demo}/align/checkpoint.pt or encoder/encoder.pt missing (make demo): skipped"
        )
    with tempfile.TemporaryDirectory() as tmp:
        enc, ali = export_resnet18_standins(Path(tmp))
        py, cpp = measure(enc, ali, enc.net.fc.out_features, STANDIN_SIZE, Path(tmp), binary, args)
        results["resnet18"] = report("resnet18", py, cpp)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "runtime_bench.json").write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
