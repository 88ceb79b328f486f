"""The CPU every benchmark prints beside its figures (lscpu's "Model name"), and the same-run
reference of compute-bound figures: a dense fp32 matmul's FLOP rate."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path


def cpu_model() -> str:
    """lscpu's "Model name" (/proc/cpuinfo's "model name" when lscpu is missing)."""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in out.splitlines():
            if line.strip().startswith("Model name:"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown CPU"


def print_cpu(tag: str) -> str:
    """Prints `[tag] CPU: <model>` and returns the model (for the bench's JSON)."""
    model = cpu_model()
    print(f"[{tag}] CPU: {model}", flush=True)
    return model


def seconds_per_call(fn, min_time: float) -> float:
    """Seconds per call: one warm-up, then as many calls as fit in min_time (at least 2)."""
    fn()
    n, t0 = 0, time.perf_counter()
    while True:
        fn()
        n += 1
        dt = time.perf_counter() - t0
        if n >= 2 and dt >= min_time:
            return dt / n


def matmul_gflops(n: int = 1024, min_time: float = 0.5) -> float:
    """GFLOP/s of torch.mm on two n x n fp32 matrices at torch's current intra-op threads."""
    import torch

    a, b = torch.randn(n, n), torch.randn(n, n)
    with torch.no_grad():
        return 2 * n**3 / seconds_per_call(lambda: torch.mm(a, b), min_time) / 1e9
