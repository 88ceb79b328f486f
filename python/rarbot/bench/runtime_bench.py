"""One servo step (encode / retrieve / align / command) in the C++ runtime vs the same step in
Python with PyTorch eager: same models (a ResNet-18 encoder and a ResNet-18 alignment network,
random weights, 128x128 RGB-D), same inputs, same 1000-row feature matrix, one intra-op thread
each, measured in the same run. The C++ figures come from rarbot_runtime_bench --models."""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import torchvision

SIZE, DIM, ROWS = 128, 256, 1000


class Encoder(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.net = torchvision.models.resnet18(num_classes=DIM)
        self.net.conv1 = torch.nn.Conv2d(4, 64, 7, 2, 3, bias=False)

    def forward(self, rgb: torch.Tensor, depth: torch.Tensor) -> torch.Tensor:
        x = torch.cat([rgb.permute(0, 3, 1, 2).float() / 255.0, depth.unsqueeze(1)], dim=1)
        return torch.nn.functional.normalize(self.net(x), dim=1)


class Aligner(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.net = torchvision.models.resnet18(num_classes=4)
        self.net.conv1 = torch.nn.Conv2d(8, 64, 7, 2, 3, bias=False)

    def forward(
        self,
        rgb_live: torch.Tensor,
        depth_live: torch.Tensor,
        rgb_goal: torch.Tensor,
        depth_goal: torch.Tensor,
    ) -> torch.Tensor:
        x = torch.cat(
            [
                rgb_live.permute(0, 3, 1, 2).float() / 255.0,
                depth_live.unsqueeze(1),
                rgb_goal.permute(0, 3, 1, 2).float() / 255.0,
                depth_goal.unsqueeze(1),
            ],
            dim=1,
        )
        return self.net(x) * 0.01


def _export(module: torch.nn.Module, out: Path, kind: str, inputs, outputs, encoder=None) -> None:
    out.mkdir(parents=True, exist_ok=True)
    torch.jit.script(module.eval()).save(str(out / "model.ts"))
    m = {
        "format": "rarbot.model",
        "kind": kind,
        "name": out.name,
        "artifact": "model.ts",
        "sha256": hashlib.sha256((out / "model.ts").read_bytes()).hexdigest(),
        "config_hash": "bench",
        "image_size": [SIZE, SIZE],
        "inputs": inputs,
        "outputs": outputs,
    }
    if encoder:
        m["encoder"] = encoder
    (out / "manifest.json").write_text(json.dumps(m))


def export_models(root: Path) -> tuple[Encoder, Aligner]:
    torch.manual_seed(0)
    enc, ali = Encoder().eval(), Aligner().eval()
    s = lambda n, d, shape: {"name": n, "dtype": d, "shape": shape}  # noqa: E731
    rgb, dep = ["B", SIZE, SIZE, 3], ["B", SIZE, SIZE]
    _export(
        enc,
        root / "encoder",
        "encoder",
        [s("rgb", "uint8", rgb), s("depth", "float32", dep)],
        [s("features", "float32", ["B", DIM])],
        {"name": "bench_rn18", "weights_hash": "0" * 16, "dim": DIM},
    )
    _export(
        ali,
        root / "align",
        "alignment",
        [
            s("rgb_live", "uint8", rgb),
            s("depth_live", "float32", dep),
            s("rgb_goal", "uint8", rgb),
            s("depth_goal", "float32", dep),
        ],
        [s("displacement", "float32", ["B", 4])],
    )
    return enc, ali


class PyRobot:
    """The Python counterpart of the C++ bench robot: a camera copy and a no-op move."""

    def __init__(self, rgb: np.ndarray, depth: np.ndarray):
        self.rgb, self.depth, self.pose = rgb, depth, np.array([0.4, 0.0, 0.3, 0.0])

    def observe(self):
        return self.rgb.copy(), self.depth.copy()

    def move_by(self, d: np.ndarray) -> bool:
        return bool(np.all(np.isfinite(d)))


@torch.inference_mode()
def python_step_ms(enc: Encoder, ali: Aligner, steps: int) -> dict[str, float]:
    rng = np.random.default_rng(7)
    rgb = rng.integers(0, 256, (SIZE, SIZE, 3), dtype=np.uint8)
    depth = (0.3 + 0.001 * rng.integers(0, 100, (SIZE, SIZE))).astype(np.float32)
    robot = PyRobot(rgb, depth)
    feats = torch.nn.functional.normalize(torch.randn(ROWS, DIM), dim=1)
    goals = [
        (
            torch.from_numpy(rng.integers(0, 256, (1, SIZE, SIZE, 3), dtype=np.uint8)),
            torch.from_numpy(np.full((1, SIZE, SIZE), 0.3, np.float32)),
        )
        for _ in range(10)
    ]
    times: dict[str, list[float]] = {"encode": [], "retrieve": [], "align": [], "command": []}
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
            for k, a, b in (
                ("encode", t0, t1),
                ("retrieve", t1, t2),
                ("align", t2, t3),
                ("command", t3, t4),
            ):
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
    return {k: b[f"{k}_ms"] for k in ("encode", "retrieve", "align", "command")} | {
        "allocs_step": b["allocs_step"],
        "allocs_runtime": b["allocs_runtime"],
        "allocs_encode": b["allocs_encode"],
        "allocs_align": b["allocs_align"],
        "allocs_robot": b["allocs_robot"],
    }


def find_binary(build_dirs: list[Path]) -> Path | None:
    for d in build_dirs:
        p = d / "cpp" / "bench" / "rarbot_runtime_bench"
        if p.is_file():
            return p
    return None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    parser.add_argument("--build-dir", type=Path, action="append", default=None)
    parser.add_argument("--steps", type=int, default=10)
    args = parser.parse_args(argv)
    binary = find_binary(args.build_dir or [Path("build/cpp"), Path("build/runtime")])
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        enc, ali = export_models(Path(tmp))
        py = python_step_ms(enc, ali, args.steps)
        cpp = cpp_step_ms(binary, Path(tmp)) if binary else None
    print(f"{'phase':10s} {'python eager ms':>16s} {'C++ runtime ms':>15s} {'speed-up':>9s}")
    rows = {}
    for k in ("encode", "retrieve", "align", "command"):
        c = cpp[k] if cpp else float("nan")
        rows[k] = {"python_ms": py[k], "cpp_ms": c}
        print(f"{k:10s} {py[k]:16.3f} {c:15.3f} {py[k] / c if cpp else float('nan'):8.2f}x")
    tp, tc = sum(py.values()), sum(cpp[k] for k in rows) if cpp else float("nan")
    print(f"{'step':10s} {tp:16.3f} {tc:15.3f} {tp / tc:8.2f}x")
    if cpp:
        print(
            "C++ heap allocations per step: "
            + ", ".join(f"{k}={cpp[k]:.0f}" for k in cpp if k.startswith("allocs"))
        )
    else:
        print("rarbot_runtime_bench not built: C++ column missing (make build)")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "runtime_bench.json").write_text(
        json.dumps({"phases": rows, "cpp": cpp, "python": py}, indent=2)
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
