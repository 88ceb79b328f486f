"""An AOTInductor package beside a TorchScript export (encoder or aligner): torch.export of the
eager module at batch 1 (the servo step's), torch._inductor.aoti_compile_and_package to
<dir>/model.pt2, parity against eager checked, and the manifest's optional `backend` field
naming it (`rarbot export-encoder --aoti`, `rarbot export-align --aoti`). The C++ runtime then runs batch-1 forwards through
torch::inductor::AOTIModelPackageLoader and keeps the TorchScript artefact (`artifact`) for
batches and for Python (docs/architecture.md, docs/benchmarks.md "The servo step: backends").

Compiling needs a C++ compiler and takes tens of seconds (the make-demo encoder ~35 s on two
shared cores)."""

from __future__ import annotations

import ctypes
import json
import os
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import torch

from rarbot import constants as C
from rarbot.weights.hashing import sha256_file

AOTI_FORMAT = "aoti"
AOTI_ARTIFACT_NAME = "model.pt2"
BACKEND_FIELD = "backend"  # the manifest's field; C++: ModelManifest::backend
# Max |AOTI - eager| accepted at export: measured 3e-7 (encoder) and ~1e-6 (aligner) on the
# make-demo models, the float reassociation of fused kernels; TorchScript's export allows 1e-5.
AOTI_PARITY_TOL = 1e-4
# The package's kernels link no torch library (aot_inductor.link_libtorch False): by default
# they would need libtorch.so, which the CPU-only runtime does not link (it links torch_cpu +
# c10) and dlopen cannot find; unlinked, they take the aoti_torch_* symbols from the process's
# libtorch_cpu, which the loader makes global first (load_package here, runner.cc in C++).
PACKAGE_CONFIGS = {"aot_inductor.link_libtorch": False}


def load_package(path: str | Path):
    """torch._inductor.aoti_load_package, libtorch_cpu's symbols made global first (Python loads
    torch's libraries locally; the package's kernels resolve against them)."""
    lib = Path(torch.__file__).parent / "lib" / "libtorch_cpu.so"
    if lib.is_file():
        ctypes.CDLL(str(lib), mode=os.RTLD_GLOBAL | os.RTLD_NOLOAD | os.RTLD_NOW)
    return torch._inductor.aoti_load_package(str(path))


@contextmanager
def shape_checks_only() -> Iterator[None]:
    """The aligner's input check without its data-dependent part (`if not isfinite(depth).all()`
    raises), which torch.export cannot trace: the exported graph is specialised to the example's
    shapes and dtypes instead, and the C++ runtime checks that depth is finite before every
    forward (models_internal::CheckImage)."""
    import rarbot.align.model as model

    original = model._check_inputs
    model._check_inputs = lambda *args: None
    try:
        yield
    finally:
        model._check_inputs = original


def export_program(module: torch.nn.Module, inputs: tuple[torch.Tensor, ...]):
    """torch.export of the eval-mode module at the inputs' (static) shapes."""
    module = module.eval()
    with shape_checks_only(), torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return torch.export.export(module, tuple(inputs), strict=False)


def compile_package(
    module: torch.nn.Module,
    inputs: tuple[torch.Tensor, ...],
    path: str | Path,
    threads: int | None = None,
) -> float:
    """Writes the AOTInductor package of `module` at `inputs`' shapes to `path`; returns the
    seconds the export and compile took. `threads`: the OpenMP threads of the generated kernels,
    which AOTInductor fixes at compile time (`#pragma omp parallel num_threads(N)`; default
    torch's current intra-op threads); the ATen kernels it calls use the runtime's setting."""
    path = Path(path)
    t0 = time.perf_counter()
    program = export_program(module, inputs)
    tmp = path.with_name(path.name + ".tmp.pt2")
    configs = dict(PACKAGE_CONFIGS) | ({"cpp.threads": int(threads)} if threads else {})
    torch._inductor.aoti_compile_and_package(
        program, package_path=str(tmp), inductor_configs=configs
    )
    tmp.replace(path)
    return time.perf_counter() - t0


@torch.no_grad()
def package_parity(module: torch.nn.Module, package: str | Path, inputs_list) -> float:
    """max |package(x) - module(x)| over the inputs."""
    runner = load_package(package)
    err = 0.0
    for inputs in inputs_list:
        ref = module.eval()(*inputs)
        out = runner(*inputs)
        out = out[0] if isinstance(out, (list, tuple)) else out
        err = max(err, float((out - ref).abs().max()))
    return err


def add_aoti_package(
    module: torch.nn.Module,
    model_dir: str | Path,
    inputs_list,
    threads: int = 1,
    tol: float = AOTI_PARITY_TOL,
) -> Path:
    """Compiles `module` beside the TorchScript export in model_dir (whose manifest.json must
    exist) and names the package in the manifest's `backend`. `inputs_list`: batch-1 input
    tuples, the first compiled, all checked; `threads`: the kernels' threads (the runtime's
    intra_op_threads; 1, the servo step's default, measured in docs/benchmarks.md). Raises
    RuntimeError beyond `tol`."""
    model_dir = Path(model_dir)
    man_path = model_dir / C.MODEL_MANIFEST_NAME
    manifest = json.loads(man_path.read_text())
    package = model_dir / AOTI_ARTIFACT_NAME
    seconds = compile_package(module, inputs_list[0], package, threads)
    err = package_parity(module, package, inputs_list)
    if not err <= tol:
        package.unlink()
        raise RuntimeError(
            f"{package}: AOTInductor parity failed: max |aoti - eager| = {err:.3g} > {tol}"
        )
    manifest[BACKEND_FIELD] = {
        "format": AOTI_FORMAT,
        "artifact": AOTI_ARTIFACT_NAME,
        "sha256": sha256_file(package),
        "batch": int(inputs_list[0][0].shape[0]),
        "threads": int(threads),
        "parity_max_abs_err": err,
        "torch": torch.__version__,
        "compile_s": round(seconds, 1),
    }
    man_path.write_text(json.dumps(manifest, indent=2) + "\n")
    return package
