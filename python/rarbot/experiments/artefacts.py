"""What an experiment's methods learn from, built by the `rarbot` verbs and shared between
experiments: a memory per (training objects, demonstrations per object, observations, seed),
the models trained on it per training config, the exported encoders. Everything lives under
`<results>/.artefacts/`, keyed by what produced it, so general-objects' models are
data-scaling's 1-demonstration models and a second experiment trains nothing twice."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

from rarbot.pipeline import RARBOT, run_stage
from rarbot.weights.hashing import sha256_file

TAG = "experiment"


def _digest(*parts: object) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True, default=str).encode()).hexdigest()[:12]


def _config_digest(path: str | Path) -> str:
    """A training config's content (a changed recipe retrains; its path alone would not)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"training config {p} not found")
    return sha256_file(p)[:12]


@dataclass(frozen=True)
class MemorySpec:
    objects: tuple[str, ...]
    demos_per_object: int
    observations: int
    seed: int

    def key(self) -> str:
        head = self.objects[0] if len(self.objects) == 1 else f"{len(self.objects)}obj"
        return f"mem-{head}-d{self.demos_per_object}-s{self.seed}-{_digest(self)}"


class Artefacts:
    """Builds (once) and returns the paths of the memory and models a method needs."""

    def __init__(self, root: Path, force: bool = False):
        self.root = Path(root) / ".artefacts"
        self.force = force

    def memory(self, spec: MemorySpec) -> Path:
        buf = self.root / spec.key() / "buffer"
        argv = RARBOT + ["collect", "--objects", *spec.objects, "--out", str(buf)]
        argv += ["--observations", str(spec.observations), "--seed", str(spec.seed)]
        if spec.demos_per_object > 1:
            argv += ["--demos-per-object", str(spec.demos_per_object)]
        run_stage(TAG, f"collect {spec.key()}", argv, buf / "manifest.json", self.force)
        return buf

    def encoder(self, name: str) -> Path:
        out = self.root / "encoders" / name
        argv = RARBOT + ["export-encoder", "--encoder", name, "--out", str(out)]
        run_stage(TAG, f"export-encoder {name}", argv, out / "manifest.json", self.force)
        return out

    def features(self, buffer: Path, encoder: str, frames: bool) -> None:
        """The encoder's features of every stored observation (the method's retrieval index),
        and with `frames` of every demonstration frame (VINN's memory)."""
        marker = buffer.parent / f".features-{encoder}{'-frames' if frames else ''}"
        argv = RARBOT + ["extract-features", "--buffer", str(buffer), "--encoder", encoder]
        if not frames:
            argv.append("--no-frames")
        run_stage(TAG, f"extract-features {encoder} {buffer.parent.name}", argv, marker, self.force)
        marker.touch()

    def aligner(self, buffer: Path, config: str) -> Path:
        out = buffer.parent / f"align-{_config_digest(config)}"
        argv = RARBOT + ["train-align", "--buffer", str(buffer), "--config", config]
        argv += ["--out", str(out)]
        run_stage(TAG, f"train-align {buffer.parent.name}", argv, out / "manifest.json", self.force)
        return out

    def bc(self, buffer: Path, config: str) -> Path:
        out = buffer.parent / f"bc-{_config_digest(config)}"
        argv = RARBOT + ["train-bc", "--buffer", str(buffer), "--config", config, "--out", str(out)]
        run_stage(TAG, f"train-bc {buffer.parent.name}", argv, out / "manifest.json", self.force)
        return out

    def guapo(self, buffer: Path, config: str) -> tuple[Path, Path]:
        """BC-GUAPO: its non-goal-conditioned aligner and its last-inch policy."""
        out = buffer.parent / f"guapo-{_config_digest(config)}"
        argv = RARBOT + ["train-guapo", "--buffer", str(buffer), "--config", config]
        argv += ["--out", str(out)]
        marker = out / "policy" / "manifest.json"
        run_stage(TAG, f"train-guapo {buffer.parent.name}", argv, marker, self.force)
        return out / "align", out / "policy"
