"""The two networks of the servo step (the retrieval encoder and the aligner, as `rarbot demo`
exports them) through every way a user could run them, in one run on the same inputs:

- eager: the Python modules (the aligner from its checkpoint.pt, the encoder from the registry
  as its manifest names it, checked to be the exported weights);
- torchscript: the model.ts artefact loaded as the C++ runtime loads it (torch.jit.load, the
  profiling executor, no freezing);
- frozen: the same artefact through torch.jit.freeze + torch.jit.optimize_for_inference;
- aoti: an AOTInductor package (torch.export + torch._inductor.aoti_compile_and_package),
  compiled once and cached under --cache keyed by the artefact's sha256 and the torch version;
- onnxruntime: the eager module exported to ONNX, run by PyPI onnxruntime on the CPU (the
  external reference; requirements/bench.txt);
- cpp, cpp-aoti: the C++ runtime's own models (EncoderModel::Encode, AlignmentModel::Predict
  through rarbot._core, the input copy and checks included), on the TorchScript artefact and on
  a manifest naming the AOTI package as its `backend` (what `rarbot export-* --aoti` writes):
  the C++ step's networks, timed in the same alternating rounds as the others.

Per network and intra-op thread count (1 and 2): p50 / p99 latency of batch-1 forwards,
max |output - eager| (parity), FLOPs per forward (torch.utils.flop_counter, eager) and the
achieved FLOP rate as a fraction of a 512^3 fp32 matmul's measured in the same run. Backends
alternate in rounds so they share the machine's drift. Then the C++ runtime's own servo step
(rarbot_runtime_bench BM_ServoStep on the same model directories) beside Python eager's
encode + align, from the same run.

`--profile` prints torch.profiler's top operators of each backend's encoder forward."""

from __future__ import annotations

import argparse
import json
import statistics
import time
import warnings
from collections.abc import Callable
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import torch
from torch.utils.flop_counter import FlopCounterMode

from rarbot import constants as C
from rarbot.bench.cpu import matmul_gflops, print_cpu
from rarbot.bench.runtime_bench import cpp_step_ms, demo_eager, find_binary

BACKENDS = ("eager", "torchscript", "frozen", "aoti", "onnxruntime", "cpp", "cpp-aoti")
DEMO_MODELS = Path("out/demo/models")
QUICK_MODELS = Path("out/demo-quick/models")
DEFAULT_CACHE = Path("out/bench/compiled")
MATMUL_N = 512


@dataclass
class Net:
    """One network of the step: its eager module, TorchScript artefact and batch-1 inputs."""

    name: str
    eager: torch.nn.Module
    model_dir: Path
    inputs: tuple[torch.Tensor, ...]
    flops: float = 0.0
    runners: dict[str, Callable] = field(default_factory=dict)
    outputs: dict[str, torch.Tensor] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)
    packages: dict[int, Path] = field(default_factory=dict)  # threads -> AOTI package

    @property
    def artifact(self) -> Path:
        man = json.loads((self.model_dir / C.MODEL_MANIFEST_NAME).read_text())
        return self.model_dir / man["artifact"]

    @property
    def sha256(self) -> str:
        return json.loads((self.model_dir / C.MODEL_MANIFEST_NAME).read_text())["sha256"]


def find_models(models: Path | None, encoder: str) -> tuple[Path, Path]:
    """(encoder dir, align dir): under `models` when given, else make demo's models when both
    are there, else make demo-quick's. The encoder directory is models/encoder or, as
    `rarbot demo` names it, models/enc_<encoder>."""
    candidates = [models] if models is not None else [DEMO_MODELS, QUICK_MODELS]
    for root in candidates:
        align = root / "align"
        for enc in (root / "encoder", root / f"enc_{encoder}"):
            need = [
                align / "checkpoint.pt",
                align / C.MODEL_MANIFEST_NAME,
                enc / C.MODEL_MANIFEST_NAME,
            ]
            if all(p.is_file() for p in need):
                return enc, align
    raise FileNotFoundError(
        "no servo-step models under "
        + " or ".join(str(c) for c in candidates)
        + f" (expected align/checkpoint.pt, align/manifest.json and encoder/ or enc_{encoder}/"
        " manifest.json: run `make demo` or `make demo-quick`, or pass --models)"
    )


def load_nets(enc_dir: Path, align_dir: Path, encoder: str) -> list[Net]:
    from rarbot.align.export import example_inputs

    enc, ali, _, size = demo_eager(enc_dir, align_dir)
    inputs = example_inputs(size, batch=1, seed=3)
    return [
        Net("encoder", enc.eval(), enc_dir, inputs[:2]),
        Net("aligner", ali.eval(), align_dir, inputs),
    ]


def count_flops(net: Net) -> float:
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        net.eager(*net.inputs)
    return float(counter.get_total_flops())


@contextmanager
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # TorchScript's deprecation, the tracer's shape asserts
        yield


def torchscript_runner(net: Net) -> Callable:
    with _quiet():
        return torch.jit.load(str(net.artifact), map_location="cpu").eval()


def frozen_runner(net: Net) -> Callable:
    with _quiet():
        m = torch.jit.load(str(net.artifact), map_location="cpu").eval()
        return torch.jit.optimize_for_inference(torch.jit.freeze(m))


def cache_path(cache: Path, net: Net, suffix: str, threads: int = 0) -> Path:
    """One compiled file per (network artefact, torch version, input shapes[, threads], the
    package configuration)."""
    from rarbot.retrieval.export_aoti import PACKAGE_CONFIGS

    shapes = "_".join("x".join(map(str, t.shape)) for t in net.inputs)
    flavour = "nolibtorch" if not PACKAGE_CONFIGS["aot_inductor.link_libtorch"] else "libtorch"
    tag = f"{net.sha256[:16]}-torch{torch.__version__.split('+')[0]}-{shapes}-{flavour}"
    return cache / f"{net.name}-{tag}{f'-t{threads}' if threads else ''}{suffix}"


def aoti_runner(net: Net, cache: Path, threads: int) -> Callable:
    """The package compiled for `threads` (AOTInductor fixes its kernels' OpenMP threads)."""
    from rarbot.retrieval.export_aoti import compile_package  # what the exporters' --aoti runs

    path = cache_path(cache, net, ".pt2", threads)
    if not path.is_file():
        cache.mkdir(parents=True, exist_ok=True)
        seconds = compile_package(net.eager, net.inputs, path, threads)
        net.notes[f"aoti_compile_s_t{threads}"] = f"{seconds:.1f}"
        print(f"[servo_step_bench] compiled {path} in {seconds:.1f} s", flush=True)
    else:
        net.notes[f"aoti_compile_s_t{threads}"] = "cached"
    net.packages[threads] = path
    from rarbot.retrieval.export_aoti import load_package

    return load_package(path)


def cpp_runner(net: Net, model_dir: Path, threads: int) -> Callable:
    """The runtime's model (C++, through rarbot._core) on batch-1 copies of the inputs."""
    import numpy as np

    from rarbot import _core

    images = [
        _core.RgbdImage(net.inputs[i][0].numpy(), net.inputs[i + 1][0].numpy())
        for i in range(0, len(net.inputs), 2)
    ]
    if net.name == "encoder":
        model = _core.EncoderModel.load(model_dir, threads=threads)

        def run(*_):
            return torch.from_numpy(model.encode(images[0]))[None]
    else:
        model = _core.AlignmentModel.load(model_dir, threads=threads)

        def run(*_):
            d = model.predict(images[0], images[1])
            return torch.from_numpy(np.asarray(d.to_numpy(), dtype=np.float32))[None]

    net.notes[f"cpp_backend_{model_dir.name}"] = getattr(model, "backend", "unknown")
    return run


def onnx_runner(net: Net, cache: Path, threads: int) -> Callable:
    import onnxruntime as ort

    from rarbot.retrieval.export_aoti import shape_checks_only

    path = cache_path(cache, net, ".onnx")
    if not path.is_file():
        cache.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp.onnx")
        with _quiet(), shape_checks_only(), torch.no_grad():
            # the TorchScript-based exporter: the dynamo one needs the graph of torch.export
            # plus onnxscript's rewrites and gives the same ONNX operators for these networks
            torch.onnx.export(
                net.eager,
                net.inputs,
                str(tmp),
                dynamo=False,
                input_names=[f"in{i}" for i in range(len(net.inputs))],
            )
        tmp.replace(path)
    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    session = ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])
    # the exporter drops inputs a network does not read (the encoder's depth)
    names = {i.name for i in session.get_inputs()}
    feed = {f"in{i}": t.numpy() for i, t in enumerate(net.inputs) if f"in{i}" in names}

    def run(*_):
        return torch.from_numpy(session.run(None, feed)[0])

    return run


def build_runners(net: Net, backends: list[str], cache: Path, threads: int) -> None:
    net.runners = {}
    for b in backends:
        try:
            if b == "eager":
                net.runners[b] = net.eager
            elif b == "torchscript":
                net.runners[b] = torchscript_runner(net)
            elif b == "frozen":
                net.runners[b] = frozen_runner(net)
            elif b == "aoti":
                net.runners[b] = aoti_runner(net, cache, threads)
            elif b == "onnxruntime":
                net.runners[b] = onnx_runner(net, cache, threads)
            elif b == "cpp":
                net.runners[b] = cpp_runner(net, net.model_dir, threads)
            elif b == "cpp-aoti":
                if threads not in net.packages:
                    aoti_runner(net, cache, threads)
                model_dir = aoti_model_dir(net, threads, cache / "model-dirs")
                net.runners[b] = cpp_runner(net, model_dir, threads)
        except Exception as exc:  # a backend that cannot take this network is a finding
            net.notes[b] = f"unavailable: {type(exc).__name__}: {str(exc).splitlines()[0][:200]}"
            print(f"[servo_step_bench] {net.name} {b}: {net.notes[b]}", flush=True)


def time_calls(fn: Callable, inputs, n: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn(*inputs)
        out.append(1e3 * (time.perf_counter() - t0))
    return out


def percentile(v: list[float], q: float) -> float:
    s = sorted(v)
    return s[min(len(s) - 1, int(round(q * (len(s) - 1))))]


@torch.inference_mode()
def measure(nets: list[Net], threads: int, rounds: int, iters: int) -> tuple[dict, float]:
    """Alternating rounds of every backend of every network at `threads` intra-op threads;
    returns per network and backend the latencies' p50, p99 and parity, and the matmul rate."""
    torch.set_num_threads(threads)
    rates = [matmul_gflops(MATMUL_N, min_time=0.3)]
    lat: dict[tuple[str, str], list[float]] = {}
    for net in nets:
        ref = net.eager(*net.inputs)
        for b, fn in net.runners.items():
            out = [fn(*net.inputs) for _ in range(3)][-1]  # warm-up: the profiling executor's runs
            out = out[0] if isinstance(out, (list, tuple)) else out
            net.outputs[b] = out
            net.notes[f"parity_{b}"] = f"{float((out - ref).abs().max()):.3g}"
            lat[(net.name, b)] = []
    for _ in range(rounds):
        for net in nets:
            for b, fn in net.runners.items():
                lat[(net.name, b)] += time_calls(fn, net.inputs, iters)
    rates.append(matmul_gflops(MATMUL_N, min_time=0.3))
    rate = max(rates)  # the less disturbed of the two: a conservative fraction
    rows: dict = {}
    for net in nets:
        for b in net.runners:
            v = lat[(net.name, b)]
            p50 = statistics.median(v)
            rows.setdefault(net.name, {})[b] = {
                "p50_ms": p50,
                "p99_ms": percentile(v, 0.99),
                "samples": len(v),
                "max_abs_diff_to_eager": float(net.notes[f"parity_{b}"]),
                "gflops": net.flops / (p50 / 1e3) / 1e9,
                "fraction_of_matmul": net.flops / (p50 / 1e3) / 1e9 / rate,
            }
    return rows, rate


def print_table(rows: dict, threads: int, rate: float, nets: list[Net]) -> None:
    print(
        f"\n[servo_step_bench] {threads} thread(s); {MATMUL_N}^3 fp32 matmul: {rate:.1f} GFLOP/s "
        "(same run, best of before and after)"
    )
    print(
        f"{'network':<9} {'backend':<12} {'p50 ms':>8} {'p99 ms':>8} {'x eager':>8} "
        f"{'max|d|':>9} {'GFLOP/s':>8} {'x matmul':>8}"
    )
    for net in nets:
        r = rows.get(net.name, {})
        eager = r.get("eager", {}).get("p50_ms")
        for b, x in r.items():
            speed = f"{eager / x['p50_ms']:8.2f}" if eager else f"{'-':>8}"
            print(
                f"{net.name:<9} {b:<12} {x['p50_ms']:8.2f} {x['p99_ms']:8.2f} {speed} "
                f"{x['max_abs_diff_to_eager']:9.2g} {x['gflops']:8.2f} {x['fraction_of_matmul']:8.2f}"
            )


@torch.inference_mode()
def profile(nets: list[Net], top: int) -> dict:
    """torch.profiler's top operators (self CPU time) of each backend's forwards, 10 calls."""
    from torch.profiler import ProfilerActivity
    from torch.profiler import profile as torch_profile

    tables = {}
    for net in nets:
        for b, fn in net.runners.items():
            if b in ("onnxruntime", "cpp", "cpp-aoti"):
                continue  # not torch operators (ONNX Runtime), or the same as torchscript / aoti
            with torch_profile(activities=[ProfilerActivity.CPU]) as prof:
                for _ in range(10):
                    fn(*net.inputs)
            table = prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=top)
            print(f"\n[servo_step_bench] profile: {net.name} {b} (10 forwards)\n{table}")
            tables[f"{net.name}/{b}"] = table
    return tables


def aoti_model_dir(net: Net, threads: int, root: Path) -> Path:
    """A model directory for the C++ runtime: the TorchScript export's manifest naming the cached
    package as its `backend` (what `rarbot export-* --aoti` writes), the files linked."""
    from rarbot.retrieval.export_aoti import AOTI_ARTIFACT_NAME, AOTI_FORMAT, BACKEND_FIELD
    from rarbot.weights.hashing import sha256_file

    out = root / f"{net.name}-t{threads}"
    out.mkdir(parents=True, exist_ok=True)
    man = json.loads((net.model_dir / C.MODEL_MANIFEST_NAME).read_text())
    for name, src in ((man["artifact"], net.artifact), (AOTI_ARTIFACT_NAME, net.packages[threads])):
        (out / name).unlink(missing_ok=True)
        (out / name).symlink_to(src.resolve())
    man[BACKEND_FIELD] = {
        "format": AOTI_FORMAT,
        "artifact": AOTI_ARTIFACT_NAME,
        "sha256": sha256_file(net.packages[threads]),
        "batch": 1,
        "threads": threads,
    }
    (out / C.MODEL_MANIFEST_NAME).write_text(json.dumps(man, indent=2))
    return out


def cpp_step(binary: Path, enc_dir: Path, align_dir: Path, threads: int) -> dict | None:
    try:
        return cpp_step_ms(binary, enc_dir, align_dir, threads=threads)
    except Exception as exc:
        print(f"[servo_step_bench] C++ step failed: {exc!r}")
        return None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m rarbot.bench.servo_step_bench", description=__doc__)
    p.add_argument("--models", type=Path, default=None, help="DIR with align/ and encoder/")
    p.add_argument("--encoder", default="imagenet_effnet_lite0", help="for models/enc_<encoder>")
    p.add_argument("--threads", default="1,2")
    p.add_argument("--backends", default=",".join(BACKENDS))
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--iters", type=int, default=10, help="forwards per backend per round")
    p.add_argument("--cache", type=Path, default=DEFAULT_CACHE, help="compiled AOTI/ONNX files")
    p.add_argument("--build-dir", type=Path, action="append", default=None)
    p.add_argument("--profile", action="store_true")
    p.add_argument("--out", type=Path, default=Path("out/bench"))
    args = p.parse_args(argv)
    cpu = print_cpu("servo_step_bench")
    try:
        enc_dir, align_dir = find_models(args.models, args.encoder)
    except FileNotFoundError as exc:
        print(f"[servo_step_bench] FAILED: {exc}")
        return 1
    print(f"[servo_step_bench] models: {enc_dir}, {align_dir}", flush=True)
    backends = [b for b in args.backends.split(",") if b]
    if unknown := sorted(set(backends) - set(BACKENDS)):
        raise SystemExit(f"--backends: unknown {unknown}; expected some of {', '.join(BACKENDS)}")
    nets = load_nets(enc_dir, align_dir, args.encoder)
    for net in nets:
        net.flops = count_flops(net)
    results: dict = {
        "cpu": cpu,
        "torch": torch.__version__,
        "models": [str(enc_dir), str(align_dir)],
        "gflop_per_forward": {n.name: n.flops / 1e9 for n in nets},
        "threads": {},
    }
    binary = find_binary(args.build_dir or [Path("build/cpp")])
    for threads in [int(t) for t in args.threads.split(",") if t]:
        torch.set_num_threads(threads)
        for net in nets:
            build_runners(net, backends, args.cache, threads)
        rows, rate = measure(nets, threads, args.rounds, args.iters)
        print_table(rows, threads, rate, nets)
        entry = {"matmul_gflops": rate, "networks": rows}
        if {"eager", "cpp", "cpp-aoti"} <= set(rows.get("encoder", {})):
            nets_ms = {
                b: rows["encoder"][b]["p50_ms"] + rows["aligner"][b]["p50_ms"]
                for b in ("eager", "cpp", "cpp-aoti")
            }
            best = sum(min(rows[n][b]["p50_ms"] for b in ("cpp", "cpp-aoti")) for n in rows)
            nets_ms["cpp-best-per-model"] = best
            entry["step_networks_ms"] = nets_ms
            print(
                f"[servo_step_bench] the step's two networks, p50 sums: Python eager "
                f"{nets_ms['eager']:.2f} ms; C++ runtime TorchScript {nets_ms['cpp']:.2f} ms "
                f"({nets_ms['eager'] / nets_ms['cpp']:.2f}x), AOTI {nets_ms['cpp-aoti']:.2f} ms "
                f"({nets_ms['eager'] / nets_ms['cpp-aoti']:.2f}x), the faster per model "
                f"{best:.2f} ms ({nets_ms['eager'] / best:.2f}x)",
                flush=True,
            )
        if binary is not None and "eager" in rows.get("encoder", {}):
            py = rows["encoder"]["eager"]["p50_ms"] + rows["aligner"]["eager"]["p50_ms"]
            dirs = {"torchscript": (enc_dir, align_dir)}
            if all(threads in n.packages for n in nets):
                root = args.cache / "model-dirs"
                dirs["aoti"] = tuple(aoti_model_dir(n, threads, root) for n in nets)
            for kind, (e_dir, a_dir) in dirs.items():
                cpp = cpp_step(binary, e_dir, a_dir, threads)
                if cpp is None:
                    continue
                net_ms = cpp["encode"] + cpp["align"]
                entry[f"cpp_step_{kind}"] = cpp | {
                    "python_eager_nets_ms": py,
                    "speedup_vs_python_eager": py / net_ms,
                }
                print(
                    f"[servo_step_bench] rarbot_runtime_bench BM_ServoStep ({cpp['label']}, "
                    f"{threads} thread(s), run after the rounds): encode {cpp['encode']:.2f} + "
                    f"align {cpp['align']:.2f} ms = {net_ms:.2f} ms (whole step "
                    f"{sum(cpp[k] for k in ('encode', 'retrieve', 'align', 'command')):.2f} ms) vs "
                    f"the rounds' Python eager {py:.2f} ms: {py / net_ms:.2f}x; allocations per "
                    f"step: encode {cpp['allocs_encode']:.0f}, align {cpp['allocs_align']:.0f}",
                    flush=True,
                )
        elif binary is None:
            print("[servo_step_bench] rarbot_runtime_bench not found: no C++ step (make build)")
        results["threads"][str(threads)] = entry
    results["notes"] = {n.name: n.notes for n in nets}
    if args.profile:
        torch.set_num_threads(1)
        results["profile"] = profile(nets, 12)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "servo_step_bench.json").write_text(json.dumps(results, indent=2))
    print(f"[servo_step_bench] results in {args.out / 'servo_step_bench.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
