"""TorchScript export of the whole f_theta (preprocessing + network + de-normalisation) with its
manifest (docs/architecture.md), checked for parity against the eager module before it is written."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import torch

from rarbot import constants as C
from rarbot.align.config import AlignConfig
from rarbot.weights.hashing import sha256_file

PARITY_TOL = 1e-5


def example_inputs(image_size: int, batch: int = 2, seed: int = 0) -> tuple[torch.Tensor, ...]:
    g = torch.Generator().manual_seed(seed)
    s = image_size
    rgb = lambda: torch.randint(0, 256, (batch, s, s, 3), dtype=torch.uint8, generator=g)  # noqa: E731
    depth = lambda: 0.2 + 0.6 * torch.rand((batch, s, s), generator=g)  # noqa: E731
    return rgb(), depth(), rgb(), depth()


def script_network(net: torch.nn.Module) -> torch.jit.ScriptModule:
    net.eval()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)  # TorchScript deprecation notice (2.14)
        warnings.simplefilter("ignore", DeprecationWarning)
        return torch.jit.script(net)


def manifest_dict(name: str, sha256: str, cfg: AlignConfig, info: dict, metrics: dict) -> dict:
    s = cfg.image_size
    return {
        "format": "rarbot.model",
        "kind": C.MODEL_KIND_ALIGNMENT,
        "name": name,
        "artifact": C.MODEL_ARTIFACT_NAME,
        "sha256": sha256,
        "config_hash": cfg.hash(),
        "image_size": [s, s],
        "inputs": [
            {"name": "rgb_live", "dtype": "uint8", "shape": ["B", s, s, 3]},
            {"name": "depth_live", "dtype": "float32", "shape": ["B", s, s]},
            {"name": "rgb_goal", "dtype": "uint8", "shape": ["B", s, s, 3]},
            {"name": "depth_goal", "dtype": "float32", "shape": ["B", s, s]},
        ],
        "outputs": [
            {
                "name": "displacement",
                "dtype": "float32",
                "shape": ["B", 4],
                "units": ["m", "m", "m", "rad"],
                "frame": "yaw frame of the live end-effector pose",
            }
        ],
        # absent = true (manifests written before the option); C++: ModelManifest
        "goal_conditioned": bool(cfg.model.goal_conditioned),
        "backbone": info.get("backbone", cfg.model.backbone),
        "weights_random": bool(info.get("weights_random", False)),
        "weights_hash": info.get("weights_hash"),
        "metrics": metrics,
        "config": cfg.to_dict(),
    }


def export_network(
    net: torch.nn.Module,
    cfg: AlignConfig,
    info: dict,
    out_dir: str | Path,
    name: str | None = None,
    metrics: dict | None = None,
    aoti: bool = False,
    aoti_threads: int = 1,
) -> Path:
    """Writes <out>/model.ts and <out>/manifest.json; returns the manifest path. aoti: also an
    AOTInductor package for batch 1, <out>/model.pt2, named by the manifest's `backend`
    (rarbot.retrieval.export_aoti; compiled for `aoti_threads` threads, tens of seconds)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    net.eval()
    ts = script_network(net)
    inputs = example_inputs(cfg.image_size)
    with torch.no_grad():
        eager = net(*inputs)
        scripted = ts(*inputs)
    err = float((eager - scripted).abs().max())
    if not err <= PARITY_TOL:
        raise RuntimeError(
            f"TorchScript parity failed: max |eager - scripted| = {err:.3g} > {PARITY_TOL}"
        )
    artifact = out / C.MODEL_ARTIFACT_NAME
    tmp = artifact.with_suffix(".ts.tmp")
    ts.save(str(tmp))
    tmp.replace(artifact)
    # the saved file must load back and agree too
    with torch.no_grad():
        reloaded = torch.jit.load(str(artifact))(*inputs)
    err2 = float((eager - reloaded).abs().max())
    if not err2 <= PARITY_TOL:
        raise RuntimeError(f"{artifact}: reloaded TorchScript differs from eager by {err2:.3g}")
    man = manifest_dict(name or cfg.name, sha256_file(artifact), cfg, info, metrics or {})
    man["parity_max_abs_err"] = max(err, err2)
    path = out / C.MODEL_MANIFEST_NAME
    path.write_text(json.dumps(man, indent=2, sort_keys=False, default=_json_default) + "\n")
    if aoti:
        from rarbot.retrieval.export_aoti import add_aoti_package

        s = cfg.image_size
        checks = [example_inputs(s, batch=1, seed=k) for k in (0, 1)]
        add_aoti_package(net, out, checks, threads=aoti_threads)
    return path


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o).__name__)


def export_checkpoint(
    checkpoint: str | Path,
    out_dir: str | Path,
    name: str | None = None,
    aoti: bool = False,
    aoti_threads: int = 1,
) -> Path:
    from rarbot.align.checkpoint import load_checkpoint

    net, cfg, bundle = load_checkpoint(checkpoint)
    return export_network(
        net,
        cfg,
        bundle.get("info", {}),
        out_dir,
        name,
        bundle.get("metrics", {}),
        aoti=aoti,
        aoti_threads=aoti_threads,
    )


def load_exported(
    model_dir: str | Path, goal_conditioned: bool | None = None
) -> tuple[torch.jit.ScriptModule, dict]:
    """Loads models/<name> (manifest.json + model.ts) after checking kind, sha256 and
    goal_conditioned (a bool; absent = true), which must equal `goal_conditioned` when given
    (the method needs a goal-conditioned aligner, BC-GUAPO one without a goal)."""
    d = Path(model_dir)
    mpath = d / C.MODEL_MANIFEST_NAME
    try:
        man = json.loads(mpath.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise OSError(f"{mpath}: cannot read the model manifest: {e}") from e
    for key in ("format", "kind", "artifact", "sha256", "image_size"):
        if key not in man:
            raise ValueError(f"{mpath}: field '{key}': missing")
    if man["kind"] != C.MODEL_KIND_ALIGNMENT:
        raise ValueError(
            f"{mpath}: field 'kind': expected {C.MODEL_KIND_ALIGNMENT!r}, got {man['kind']!r}"
        )
    conditioned = man.get("goal_conditioned", True)
    if not isinstance(conditioned, bool):
        raise ValueError(
            f"{mpath}: field 'goal_conditioned': expected true or false, got {conditioned!r}"
        )
    if goal_conditioned is not None and conditioned != goal_conditioned:
        raise ValueError(
            f"{mpath}: field 'goal_conditioned': expected {str(goal_conditioned).lower()} "
            f"({'the method retrieves a goal' if goal_conditioned else 'BC-GUAPO has no goal'}), "
            f"got {str(conditioned).lower()}"
        )
    artifact = d / man["artifact"]
    if not artifact.is_file():
        raise FileNotFoundError(f"{mpath}: field 'artifact': {artifact} does not exist")
    digest = sha256_file(artifact)
    if digest != man["sha256"]:
        raise ValueError(
            f"{mpath}: field 'sha256': expected {man['sha256']} (manifest), {artifact} hashes to {digest}"
        )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        return torch.jit.load(str(artifact)), man
