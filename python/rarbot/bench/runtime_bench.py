"""One servo step (encode / retrieve / align / command) in the C++ runtime vs the same step in
Python with PyTorch eager: same models, same inputs, same 1000-row feature matrix, one intra-op
thread each, measured in the same run. Two model sets:

- demo: what `make demo` deploys (out/demo/models/align: the compact-CNN aligner,
  out/demo/models/enc_imagenet_effnet_lite0: the retrieval encoder, as `rarbot demo` names it),
  eager from the aligner's checkpoint.pt and the encoder the manifest names, C++ from their
  TorchScript exports. A missing model file fails the benchmark with its path (run `make demo`
  first, or pass --no-demo to measure the stand-ins alone).
- resnet18: random-weight ResNet-18 stand-ins (rarbot.testing.standin_models), the compute of
  a full-size aligner.

The C++ figures come from rarbot_runtime_bench --encoder-model DIR --align-model DIR
(BM_ServoStep); a missing binary fails the benchmark too."""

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

from rarbot import constants as C
from rarbot.bench.cpu import print_cpu
from rarbot.demo import DemoConfig
from rarbot.testing.standin_models import STANDIN_SIZE, export_resnet18_standins

ROWS = 1000
PHASES = ("encode", "retrieve", "align", "command")
DEMO_MODELS = Path("out/demo/models")
DEMO_ENCODER = DemoConfig.encoder  # make demo's retrieval encoder; its models/enc_<name>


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


def cpp_step_ms(binary: Path, encoder: Path, align: Path, threads: int = 1) -> dict[str, float]:
    out = subprocess.run(
        [
            str(binary),
            "--encoder-model",
            str(encoder),
            "--align-model",
            str(align),
            "--threads",
            str(threads),
            "--benchmark_filter=BM_ServoStep",
            "--benchmark_format=json",
            "--benchmark_min_time=0.01",  # one iteration: 20 servo steps (libbenchmark 1.7: seconds)
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    b = json.loads(out)["benchmarks"][0]
    if (
        b.get("label", "analytic") == "analytic"
    ):  # a binary that ignored the model flags ran analytic ones
        raise RuntimeError(f"{binary} ran {b.get('label')!r} models, not {encoder} and {align}")
    allocs = ("allocs_step", "allocs_runtime", "allocs_encode", "allocs_align", "allocs_robot")
    return {k: b[f"{k}_ms"] for k in PHASES} | {k: b[k] for k in allocs} | {"label": b["label"]}


def find_binary(build_dirs: list[Path]) -> Path | None:
    for d in build_dirs:
        p = d / "cpp" / "bench" / "rarbot_runtime_bench"
        if p.is_file():
            return p
    return None


def demo_paths(models: Path, encoder: str) -> tuple[Path, Path]:
    """(encoder dir, align dir) of the models `make demo` writes under `models`."""
    return models / f"enc_{encoder}", models / "align"


def missing_demo_files(enc_dir: Path, align_dir: Path) -> list[Path]:
    """The files of the demo's models this benchmark needs that are not there."""
    need = [align_dir / "checkpoint.pt"]
    need += [d / n for d in (align_dir, enc_dir) for n in (C.MODEL_ARTIFACT_NAME, "manifest.json")]
    return [p for p in need if not p.is_file()]


def demo_eager(enc_dir: Path, align_dir: Path):
    """(encoder, aligner, dim, image size) in eager PyTorch: the aligner from its checkpoint, the
    encoder rebuilt from the registry as its manifest names it (with the encoder.pt of a
    buffer-trained one), checked to be the one that was exported (same weights hash)."""
    from rarbot.align.checkpoint import load_checkpoint
    from rarbot.retrieval.registry import build_encoder

    ali, cfg, _ = load_checkpoint(align_dir)
    exported = json.loads((enc_dir / "manifest.json").read_text())["encoder"]
    weights = enc_dir / "encoder.pt"
    enc = build_encoder(exported["name"], weights=weights if weights.is_file() else None).eval()
    if enc.weights_hash != exported["weights_hash"]:
        raise RuntimeError(
            f"{enc_dir}: the eager {exported['name']} has weights {enc.weights_hash}, the export "
            f"{exported['weights_hash']}: not the same model"
        )
    return enc, ali.eval(), enc.dim, cfg.image_size


def measure(enc, ali, dim: int, size: int, models: tuple[Path, Path], binary: Path, args):
    """Python and C++ alternately, args.rounds times each (the machine's load drifts; the two
    see the same drift), then the median of each phase over the rounds."""
    pys, cpps = [], []
    for _ in range(args.rounds):
        pys.append(python_step_ms(enc, ali, dim, size, args.steps))
        cpps.append(cpp_step_ms(binary, *models))

    def median(runs: list[dict]) -> dict:
        return {k: statistics.median(r[k] for r in runs) for k in runs[0] if k != "label"}

    return median(pys), median(cpps)


def report(name: str, py: dict, cpp: dict) -> dict:
    print(
        f"\n[{name}] {'phase':10s} {'python eager ms':>16s} {'C++ runtime ms':>15s} {'speed-up':>9s}"
    )
    rows = {}
    for k in PHASES:
        rows[k] = {"python_ms": py[k], "cpp_ms": cpp[k]}
        print(f"[{name}] {k:10s} {py[k]:16.3f} {cpp[k]:15.3f} {py[k] / cpp[k]:8.2f}x")
    tp, tc = sum(py[k] for k in PHASES), sum(cpp[k] for k in PHASES)
    print(f"[{name}] {'step':10s} {tp:16.3f} {tc:15.3f} {tp / tc:8.2f}x")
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
    parser.add_argument(
        "--demo-encoder", default=DEMO_ENCODER, help="the demo's retrieval encoder (registry name)"
    )
    parser.add_argument(
        "--no-demo", action="store_true", help="measure the ResNet-18 stand-ins only"
    )
    args = parser.parse_args(argv)
    cpu = print_cpu("runtime_bench")
    build_dirs = args.build_dir or [Path("build/cpp"), Path("build/runtime")]
    binary = find_binary(build_dirs)
    if binary is None:
        print(
            "[runtime_bench] FAILED: rarbot_runtime_bench not found under "
            + ", ".join(str(d / "cpp" / "bench") for d in build_dirs)
            + " (make build)"
        )
        return 1
    enc_dir, align_dir = demo_paths(args.demo_models, args.demo_encoder)
    if not args.no_demo and (missing := missing_demo_files(enc_dir, align_dir)):
        print(
            "[runtime_bench] FAILED: the make-demo models are missing: "
            + ", ".join(str(p) for p in missing)
            + " (run `make demo`, or pass --no-demo)"
        )
        return 1
    torch.set_num_threads(1)
    results: dict = {"cpu": cpu}
    if not args.no_demo:
        enc, ali, dim, size = demo_eager(enc_dir, align_dir)
        py, cpp = measure(enc, ali, dim, size, (enc_dir, align_dir), binary, args)
        results["demo"] = report("demo", py, cpp) | {
            "encoder_model": str(enc_dir),
            "align_model": str(align_dir),
        }
    with tempfile.TemporaryDirectory() as tmp:
        enc, ali = export_resnet18_standins(Path(tmp))
        models = (Path(tmp) / "encoder", Path(tmp) / "align")
        py, cpp = measure(enc, ali, enc.net.fc.out_features, STANDIN_SIZE, models, binary, args)
        results["resnet18"] = report("resnet18", py, cpp)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "runtime_bench.json").write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
