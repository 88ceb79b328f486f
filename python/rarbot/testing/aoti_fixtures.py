"""An AOTInductor fixture for the C++ backend test (tests/cpp/models/runner_test.cc): the tiny
encoder of parity_fixtures (same seed, same weights) exported to TorchScript with an
AOTInductor package beside it, named by its manifest's `backend`, plus a batch-1 input and the
TorchScript and eager outputs for it:

    python -m rarbot.testing.aoti_fixtures OUT_DIR

writes OUT_DIR/encoder/ (model.ts, model.pt2, manifest.json), OUT_DIR/encoder_{rgb.u8,
depth.f32, eager.f32, ts.f32} and OUT_DIR/fixtures.json (max errors, compile seconds).

Compiling takes 30-45 s on two shared cores (a C++ compile of the generated kernels), which is
why the C++ test that needs it is the slowest gtest of `make test` (and left out of the
sanitizer run)."""

from __future__ import annotations

import json
import sys
import time
import warnings
from pathlib import Path

import torch

from rarbot.align.export import example_inputs
from rarbot.retrieval.export_aoti import add_aoti_package, load_package
from rarbot.testing.parity_fixtures import SIZE, write_tiny_encoder


def main(argv: list[str]) -> int:
    if len(argv) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    out = Path(argv[0])
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)
    warnings.simplefilter("ignore")
    enc, ts = write_tiny_encoder(out / "encoder")
    rgb, depth, _, _ = example_inputs(SIZE, batch=1, seed=3)
    other = example_inputs(SIZE, batch=1, seed=4)[:2]
    t0 = time.perf_counter()
    add_aoti_package(enc, out / "encoder", [(rgb, depth), other])
    seconds = time.perf_counter() - t0
    runner = load_package(out / "encoder" / "model.pt2")
    with torch.no_grad():
        e, t, a = enc(rgb, depth), ts(rgb, depth), runner(rgb, depth)
    for name, x in {"rgb": rgb, "depth": depth, "eager": e, "ts": t}.items():
        ext = "u8" if x.dtype == torch.uint8 else "f32"
        (out / f"encoder_{name}.{ext}").write_bytes(x.contiguous().numpy().tobytes())
    summary = {
        "compile_s": seconds,
        "aoti_vs_eager": float((a - e).abs().max()),
        "aoti_vs_ts": float((a - t).abs().max()),
    }
    (out / "fixtures.json").write_text(json.dumps(summary, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
