"""Memory-buffer throughput: append and load of 128x128 RGB-D demonstrations with h5py
(rarbot.buffer) and C++ (rarbot._core.MemoryBuffer), each beside the reference that does the same
I/O without the format, measured in the same run:

- loads beside a raw sequential read of the same file's bytes (page cache warm for both, so the
  ratio is the cost of the format, checksums and copies, not of the disk);
- appends (write + fsync + sha256 + rename + directory fsync + manifest) beside a write + fsync
  of the same file's bytes into a new file (both wait for the disk, so the ratio is the cost of
  the format, the checksum and the manifest over a durable raw write).

    python -m rarbot.bench.buffer_bench [--observations 64] [--repeats 5] [--out out/bench]
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from rarbot.bench.cpu import print_cpu
from rarbot.buffer import Demonstration, MemoryBuffer

READ_REF = "raw sequential read (reference for loads)"
WRITE_REF = "write + fsync of the same bytes (reference for appends)"


def _demo(n: int, size: int) -> Demonstration:
    rng = np.random.default_rng(0)
    ramp = np.arange(size, dtype=np.uint8)[None, None, :, None]
    rgb = (
        np.broadcast_to(ramp, (n, size, size, 3))
        + rng.integers(0, 8, (n, size, size, 3), dtype=np.uint8)
    ).astype(np.uint8)
    depth = (
        (0.3 + 0.001 * np.arange(size, dtype=np.float32))[None, None, :]
        .repeat(size, 1)
        .repeat(n, 0)
    )
    return Demonstration(
        object_id="bench",
        object_class="mug",
        task="grasp",
        split="train",
        bottleneck_pose=np.zeros(4),
        bottleneck_rgb=rgb[0].copy(),
        bottleneck_depth=depth[0].copy(),
        obs_rgb=rgb,
        obs_depth=np.ascontiguousarray(depth, dtype=np.float32),
        obs_pose=np.zeros((n, 4)),
        obs_label=np.zeros((n, 4)),
        traj_twist=np.zeros((100, 6)),
        traj_gripper=np.full(100, 0.5),
    )


def _best(fn, repeats: int) -> float:
    """Fastest of `repeats` wall-clock runs (the machine is shared; the minimum is the least noisy)."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def _raw_read(path: Path) -> None:
    block = bytearray(1 << 20)
    with open(path, "rb", buffering=0) as f:
        while f.readinto(block):
            pass


def _write_fsync(data: bytes, path: Path) -> None:
    with open(path, "wb", buffering=0) as f:
        f.write(data)
        os.fsync(f.fileno())


def run(observations: int = 64, size: int = 128, repeats: int = 5) -> dict:
    cpu = print_cpu("buffer_bench")
    demo = _demo(observations, size)
    payload = (
        demo.obs_rgb.nbytes + demo.obs_depth.nbytes + demo.obs_pose.nbytes + demo.obs_label.nbytes
    )
    root = Path(tempfile.mkdtemp(prefix="rarbot-buffer-bench-"))
    rows: dict[str, float] = {}  # name -> seconds per demonstration
    try:
        py = MemoryBuffer.create(root / "py")
        rows["h5py append (durable: fsync+sha256+manifest)"] = _best(
            lambda: py.append(demo), repeats
        )
        name = py.names()[0]
        plain = py.append(demo, checksum=False)
        gz = py.append(demo, gzip_level=1)
        file = py.path / py.entry(name).file
        rows[READ_REF] = _best(lambda: _raw_read(file), repeats * 4)
        data, counter = file.read_bytes(), itertools.count()
        rows[WRITE_REF] = _best(
            lambda: _write_fsync(data, root / f"write-fsync-{next(counter)}.bin"), repeats
        )
        rows["h5py load"] = _best(lambda: py.load(name), repeats)
        rows["h5py load, no checksum"] = _best(lambda: py.load(plain), repeats)
        rows["h5py load, gzip 1"] = _best(lambda: py.load(gz), repeats)
        rows["h5py iter_observations(batch=16)"] = _best(
            lambda: list(py.iter_observations(name, 16)), repeats
        )
        try:
            from rarbot import _core

            core_cls = _core.MemoryBuffer if _core is not None else None
        except ImportError:
            core_cls = None
        if core_cls is not None:
            cc = core_cls.create(root / "cpp")
            rows["C++ append (durable)"] = _best(lambda: cc.append(demo), repeats)
            cname = cc.names()[0]
            rows["C++ load (into numpy)"] = _best(lambda: cc.load(cname), repeats)
            cplain = cc.append(demo, checksum=False)
            rows["C++ load, no checksum"] = _best(lambda: cc.load(cplain), repeats)
        file_mb = file.stat().st_size / 1e6
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(
        f"buffer: {observations} observations of {size}x{size} RGB-D per demonstration, "
        f"payload {payload / 1e6:.1f} MB, file {file_mb:.1f} MB; best of {repeats} wall-clock runs"
    )
    print(
        f"  {'operation':56s} {'ms':>8s} {'obs/s':>9s} {'MB/s':>8s} {'x reference':>11s}  reference"
    )
    result = {
        "cpu": cpu,
        "observations": observations,
        "size": size,
        "payload_bytes": payload,
        "rows": {},
    }
    for label, sec in rows.items():
        ref_label = WRITE_REF if ("append" in label or label == WRITE_REF) else READ_REF
        ratio = rows[ref_label] / sec
        mbps = payload / sec / 1e6
        print(
            f"  {label:56s} {sec * 1e3:8.2f} {observations / sec:9.0f} {mbps:8.0f} {ratio:11.3f}  "
            + ("write + fsync" if ref_label == WRITE_REF else "raw read")
        )
        result["rows"][label] = {
            "seconds": sec,
            "obs_per_s": observations / sec,
            "mb_per_s": mbps,
            "reference": ref_label,
            "ratio_to_reference": ratio,
        }
    return result


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        prog="python -m rarbot.bench.buffer_bench", description=__doc__
    )
    parser.add_argument("--observations", type=int, default=64)
    parser.add_argument("--size", type=int, default=128)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    result = run(args.observations, args.size, args.repeats)
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "buffer_bench.json").write_text(json.dumps(result, indent=1))
    return result


if __name__ == "__main__":
    main()
