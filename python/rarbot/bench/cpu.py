"""The CPU model every benchmark prints beside its figures (lscpu's "Model name")."""

from __future__ import annotations

import subprocess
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
