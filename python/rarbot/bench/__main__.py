"""Runs every benchmark: the Google Benchmark binaries of the C++ build, then the Python ones.

Each benchmark prints its own figures beside a reference measured in the same run (the
machines are shared and noisy, so only same-run ratios are comparable) and the CPU model it ran
on (lscpu's "Model name"). Results are also written as JSON under --out. A benchmark that fails
(an exception, or a non-zero return: a missing binary or model) is named at the end and makes
the exit status non-zero.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

from rarbot.bench.cpu import print_cpu


def run_cpp(build_dir: Path, out: Path, min_time: str) -> list[str]:
    failed = []
    bench_dir = build_dir / "cpp" / "bench"
    binaries = sorted(p for p in bench_dir.glob("rarbot_*_bench") if p.is_file())
    if not binaries:
        print(f"[bench] FAILED: no C++ benchmark binaries under {bench_dir} (run `make build`)")
        failed.append(str(bench_dir))
    for binary in binaries:
        print(f"\n=== {binary.name} ===", flush=True)
        cmd = [
            str(binary),
            f"--benchmark_min_time={min_time}",
            f"--benchmark_out={out / (binary.name + '.json')}",
            "--benchmark_out_format=json",
        ]
        if subprocess.run(cmd).returncode != 0:
            failed.append(binary.name)
    return failed


def run_python(out: Path, only: str | None) -> list[str]:
    failed = []
    import rarbot.bench as pkg

    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda i: i.name):
        if not info.name.endswith("_bench") or (only and only not in info.name):
            continue
        print(f"\n=== rarbot.bench.{info.name} ===", flush=True)
        module = importlib.import_module(f"rarbot.bench.{info.name}")
        try:
            rc = module.main(["--out", str(out)])
        except Exception as exc:  # report and go on: one broken bench must not hide the others
            print(f"[bench] {info.name} failed: {exc!r}")
            failed.append(info.name)
            continue
        if isinstance(rc, int) and rc != 0:  # main() returns an exit status or its results
            print(f"[bench] {info.name} failed: exit status {rc}")
            failed.append(info.name)
    return failed


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m rarbot.bench", description=__doc__)
    parser.add_argument("--build-dir", type=Path, default=Path("build/cpp"))
    parser.add_argument("--out", type=Path, default=Path("out/bench"))
    parser.add_argument("--only", default=None, help="substring of the benchmarks to run")
    parser.add_argument(
        "--min-time",
        default="0.2",
        help="Google Benchmark --benchmark_min_time (seconds; Debian libbenchmark 1.7 wants a plain number)",
    )
    parser.add_argument("--skip-cpp", action="store_true")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    print_cpu("bench")
    failed = [] if args.skip_cpp else run_cpp(args.build_dir, args.out, args.min_time)
    failed += run_python(args.out, args.only)
    print(f"\n[bench] results in {args.out}" + (f"; FAILED: {', '.join(failed)}" if failed else ""))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
