"""The benchmarks compare like with like and say where they ran: buffer appends beside a write +
fsync of the same bytes, loads beside a raw read, the retrieval scan beside a read-only pass over
the same feature bytes, every benchmark naming the CPU model; the servo-step benchmark fails,
naming the paths, when the models `make demo` writes are missing, and `python -m rarbot.bench`
counts that as a failure. The C++ binaries are those of `make build` (build/cpp; another build
directory with RARBOT_BENCH_BUILD=DIR)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from rarbot.bench import __main__ as bench_main
from rarbot.bench import buffer_bench, runtime_bench
from rarbot.bench.cpu import cpu_model

ROOT = Path(__file__).resolve().parents[2]
BENCH_DIR = Path(os.environ.get("RARBOT_BENCH_BUILD", ROOT / "build" / "cpp")) / "cpp" / "bench"


def bench_binary(name: str) -> Path:
    path = BENCH_DIR / name
    assert path.is_file(), f"{path} not built (make build)"
    return path


def test_cpu_model_is_lscpus_model_name():
    model = cpu_model()
    assert model and model != "unknown CPU"
    if shutil.which("lscpu"):
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        names = [ln.split(":", 1)[1].strip() for ln in out.splitlines() if "Model name:" in ln]
        assert model == names[0]


def test_buffer_bench_compares_appends_with_a_durable_write_and_loads_with_a_read(capsys):
    result = buffer_bench.run(observations=4, size=32, repeats=1)
    assert result["cpu"] == cpu_model()
    assert f"CPU: {cpu_model()}" in capsys.readouterr().out
    rows = result["rows"]
    assert rows[buffer_bench.WRITE_REF]["ratio_to_reference"] == 1.0
    assert rows[buffer_bench.READ_REF]["ratio_to_reference"] == 1.0
    appends = [k for k in rows if "append" in k]
    loads = [k for k in rows if "load" in k or "iter_observations" in k]
    assert appends and loads
    assert all(rows[k]["reference"] == buffer_bench.WRITE_REF for k in appends)
    assert all(rows[k]["reference"] == buffer_bench.READ_REF for k in loads)
    for row in rows.values():
        ref = rows[row["reference"]]["seconds"]
        assert row["ratio_to_reference"] == pytest.approx(ref / row["seconds"])


def fake_build_dir(tmp_path: Path) -> Path:
    """A build directory whose rarbot_runtime_bench exists (the checks before running it)."""
    binary = tmp_path / "build" / "cpp" / "bench" / "rarbot_runtime_bench"
    binary.parent.mkdir(parents=True)
    binary.write_text("#!/bin/sh\nexit 99\n")
    return tmp_path / "build"


def test_servo_step_bench_fails_naming_each_missing_demo_model(tmp_path, capsys):
    models = tmp_path / "demo" / "models"
    (models / "align").mkdir(parents=True)
    (models / "align" / "checkpoint.pt").write_bytes(b"x")
    argv = ["--out", str(tmp_path / "out"), "--build-dir", str(fake_build_dir(tmp_path))]
    assert runtime_bench.main([*argv, "--demo-models", str(models)]) == 1
    out = capsys.readouterr().out
    assert "FAILED: the make-demo models are missing" in out
    missing = [
        models / "align" / "model.ts",
        models / "align" / "manifest.json",
        models / f"enc_{runtime_bench.DEMO_ENCODER}" / "model.ts",
        models / f"enc_{runtime_bench.DEMO_ENCODER}" / "manifest.json",
    ]
    assert all(str(p) in out for p in missing), out
    assert str(models / "align" / "checkpoint.pt") not in out
    # what `rarbot demo` writes: models/align and models/enc_<its default encoder>
    enc_dir, align_dir = runtime_bench.demo_paths(models, runtime_bench.DEMO_ENCODER)
    assert (enc_dir.name, align_dir.name) == ("enc_imagenet_effnet_lite0", "align")
    for p in missing:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"x")
    assert runtime_bench.missing_demo_files(enc_dir, align_dir) == []


def test_servo_step_bench_fails_without_its_binary(tmp_path, capsys):
    argv = ["--out", str(tmp_path / "out"), "--build-dir", str(tmp_path / "nothing"), "--no-demo"]
    assert runtime_bench.main(argv) == 1
    assert "rarbot_runtime_bench not found under" in capsys.readouterr().out


def test_bench_runner_counts_a_non_zero_return_as_a_failure(tmp_path, monkeypatch):
    monkeypatch.setattr(runtime_bench, "DEMO_MODELS", tmp_path / "no-demo-here")
    monkeypatch.setattr(runtime_bench, "find_binary", lambda dirs: tmp_path / "binary")
    assert bench_main.run_python(tmp_path / "out", "runtime_bench") == ["runtime_bench"]


def run_bench(name: str, *args: str) -> str:
    proc = subprocess.run(
        [str(bench_binary(name)), *args], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout + proc.stderr


@pytest.mark.parametrize(
    "name", ["rarbot_geometry_bench", "rarbot_buffer_bench", "rarbot_runtime_bench"]
)
def test_cpp_benches_name_the_cpu_model(name, tmp_path):
    out = tmp_path / "bench.json"
    run_bench(
        name,
        "--benchmark_filter=BM_(ExpSE3|LoadWithoutObservations/real_time|Retrieve/1000)$",
        "--benchmark_min_time=0.01",
        f"--benchmark_out={out}",
        "--benchmark_out_format=json",
    )
    assert json.loads(out.read_text())["context"]["cpu_model"] == cpu_model()


def test_cpp_buffer_bench_has_the_write_fsync_reference_for_appends():
    listed = run_bench("rarbot_buffer_bench", "--benchmark_list_tests=true").split()
    assert "BM_WriteFsync/iterations:8/real_time" in listed
    assert "BM_Append/iterations:8/real_time" in listed
    out = run_bench("rarbot_buffer_bench", "--benchmark_filter=BM_(WriteFsync|Append)")
    # the summary puts each append beside the write + fsync reference
    assert any(
        ln.strip().startswith("BM_Append") and "x BM_WriteFsync" in ln for ln in out.splitlines()
    ), out


def test_cpp_retrieval_scan_is_compared_with_a_read_pass_over_its_bytes(tmp_path):
    out = tmp_path / "bench.json"
    run_bench(
        "rarbot_runtime_bench",
        "--benchmark_filter=BM_Retrieve/10000$",
        "--benchmark_min_time=0.05",
        f"--benchmark_out={out}",
        "--benchmark_out_format=json",
    )
    (row,) = json.loads(out.read_text())["benchmarks"]
    assert row["read_pass_us"] > 0 and row["read_Bps"] > 0
    assert row["read_Bps"] == pytest.approx(10000 * 256 * 4 / (1e-6 * row["read_pass_us"]))
    # a search reads every byte the pass reads (and writes the scores): no faster than it
    assert row["x_read_pass"] > 0.9
